"""``fvvgraph evaluate``: a small run end to end, determinism, bad input."""

from __future__ import annotations

import json

import pytest

from fvvgraph.cli import main

_SMALL = ["--length-scale", "0.35", "--cameras", "8", "--noise-levels", "0", "20"]


@pytest.fixture(scope="module")
def report(tmp_path_factory, mocap_takes):
    out = tmp_path_factory.mktemp("report")
    assert main(["evaluate", "--out", str(out), *_SMALL, "--seed", "3"]) == 0
    return out


@pytest.mark.slow
def test_report_files_and_metrics(report):
    names = {p.name for p in report.iterdir()}
    assert {
        "metrics.json",
        "table1.md",
        "table1.html",
        "fig4_heatmaps.png",
        "fig5_window_sweep.png",
        "fig6_roc.png",
        "auc_vs_noise.png",
        "auc_vs_window.png",
    } <= names
    metrics = json.loads((report / "metrics.json").read_text())
    assert metrics["format"] == "fvvgraph.evaluation" and metrics["version"] == 2
    assert metrics["seed"] == 3 and metrics["parameters"]["n_cameras"] == 8
    for preset in ("paper", "default"):
        entry = metrics["presets"][preset]
        assert 0.5 < entry["self_auc_mean"] <= 1.0
        assert 0.5 < entry["all_pairs_auc_mean"] <= 1.0
        assert [r["window"] for r in entry["window_sweep"]] == [0, 1, 2, 3, 4]
        assert [r["noise_px"] for r in entry["noise_sweep"]] == [0.0, 20.0]
    assert "paper" in (report / "table1.md").read_text()
    assert (report / "fig4_heatmaps.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.slow
def test_same_seed_same_metrics(report, tmp_path):
    assert main(["evaluate", "--out", str(tmp_path), *_SMALL, "--seed", "3"]) == 0
    assert (tmp_path / "metrics.json").read_bytes() == (report / "metrics.json").read_bytes()


@pytest.mark.slow
def test_a_skirt_moves_the_ground_truth_not_the_detections(report, tmp_path):
    """Secondary motion and gross outliers are options of the same run: the skirt changes the
    ground truth (its maxima) and leaves the skeleton-only scores' inputs alone."""
    assert main(["evaluate", "--out", str(tmp_path), *_SMALL, "--seed", "3",
                 "--secondary", "skirt", "--outliers", "0.2"]) == 0
    plain = json.loads((report / "metrics.json").read_text())
    skirt = json.loads((tmp_path / "metrics.json").read_text())
    assert skirt["parameters"]["secondary"] == "skirt"
    studio = skirt["studio"]
    assert studio["secondary"]["kind"] == "skirt" and studio["secondary"]["vertices"] > 0
    assert studio["detection"]["outlier"] == 0.2
    assert studio["ground_truth_max"] != plain["studio"]["ground_truth_max"]
    assert studio["avatar"] == plain["studio"]["avatar"]
    text = (tmp_path / "table1.md").read_text()
    assert "spring-lagged skirt" in text and "gross outliers at 20 %" in text


@pytest.mark.slow
def test_render_and_camera_sweep_write_their_frames_and_tables(tmp_path, mocap_takes,
                                                               makehuman_body):
    """A tiny run of both: 4 rendered cameras, a sweep over 2 and 4 of them; the frames with
    keypoints, the sweep's table and figure, and the same sweep for the same seed."""
    args = ["--length-scale", "0.35", "--cameras", "4", "--noise-levels", "0", "--render", "4",
            "--render-model", "pose_landmark_lite", "--cameras-sweep", "2", "4"]
    assert main(["evaluate", "--out", str(tmp_path / "a"), *args]) == 0
    names = {p.name for p in (tmp_path / "a").iterdir()}
    assert {"rendered_keypoints.png", "camera_sweep.md", "camera_sweep.json",
            "camera_sweep.png"} <= names
    sweep = json.loads((tmp_path / "a" / "camera_sweep.json").read_text())
    assert sweep["counts"] == [2, 4] and len(sweep["rendered_cameras"]) == 4
    rows = {(r["spread"], r["cameras"], r["preset"], r["mode"]) for r in sweep["rows"]}
    # 'one side' holds half the ring: 2 of 4 cameras, not 4
    assert ("one side", 2, "default", "rendered") in rows
    assert ("one side", 4, "default", "rendered") not in rows
    assert ("even", 4, "paper", "simulated") in rows
    metrics = json.loads((tmp_path / "a" / "metrics.json").read_text())
    render = metrics["render_and_detect"]
    assert render["pose_model"] == "pose_landmark_lite" and len(render["cameras"]) == 4
    assert "front, a side and a back" in (tmp_path / "a" / "table1.md").read_text()
    assert main(["evaluate", "--out", str(tmp_path / "b"), *args]) == 0
    assert (tmp_path / "b" / "camera_sweep.json").read_bytes() == \
        (tmp_path / "a" / "camera_sweep.json").read_bytes()


@pytest.mark.parametrize(
    "args", [["--noise", "loud"], ["--cameras", "1"], ["--outliers", "1.5"],
             ["--secondary", "cape"], ["--cameras-sweep", "1"],
             ["--cameras", "8", "--cameras-sweep", "4", "16"]],
    ids=["noise-word", "one-camera", "outliers", "secondary", "sweep-one", "sweep-too-many"]
)
def test_bad_input_exits_2(tmp_path, capsys, args):
    assert main(["evaluate", "--out", str(tmp_path), *args]) == 2
    assert "error" in capsys.readouterr().err
