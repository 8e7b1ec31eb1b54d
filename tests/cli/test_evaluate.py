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


@pytest.mark.parametrize(
    "args", [["--noise", "loud"], ["--cameras", "1"], ["--outliers", "1.5"],
             ["--secondary", "cape"]], ids=["noise-word", "one-camera", "outliers", "secondary"]
)
def test_bad_input_exits_2(tmp_path, capsys, args):
    assert main(["evaluate", "--out", str(tmp_path), *args]) == 2
    assert "error" in capsys.readouterr().err
