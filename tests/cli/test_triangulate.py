"""``fvvgraph triangulate``: capture -> <take>.npz + summary; bad input -> exit 2, no files."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from fvvgraph.cli import main
from fvvgraph.clip import load_clip
from fvvgraph.io.calibration import write_calibration_toml
from fvvgraph.io.keypoints import MultiViewKeypoints, write_multiview
from fvvgraph.skeleton import BODY_25
from tests.detector.triangulation._rigs import observe, performer, ring_rig

FRAMES = 20


def _source(path: Path) -> str:
    """The ``source`` recorded in a clip file (``load_clip`` reports the file path instead)."""
    with np.load(path, allow_pickle=False) as data:
        return str(json.loads(str(data["meta"]))["source"])


@pytest.fixture(scope="module")
def capture(tmp_path_factory) -> tuple[Path, np.ndarray]:
    """A Z-up 12-camera capture with two takes, 10% outliers and 5% swaps; truth is Y up."""
    root = tmp_path_factory.mktemp("capture")
    cams = ring_rig(12, up="z", rng=5)
    write_calibration_toml(root / "calibration.toml", cams)
    truth = performer(FRAMES, rng=5)
    for k, take in enumerate(("walk_01", "walk_02")):
        det = observe(cams, truth, outlier_rate=0.1, swap_rate=0.05, rng=k, up="z")
        kp = MultiViewKeypoints(tuple(c.name for c in cams), det.points, det.confidence, BODY_25,
                                take=take)
        write_multiview(root / "keypoints" / take, kp)
    return root, truth


@pytest.mark.parametrize("method", ["robust", "paper"], ids=["robust", "paper"])
def test_writes_a_clip_and_summary_per_take(capture, tmp_path, capsys, method):
    root, truth = capture
    out = tmp_path / "out"
    status = main(["triangulate", str(root), "--out", str(out), "--method", method,
                   "--layout", "BODY_25", "--fps", "29.97", "--max-gap", "3"])
    assert status == 0
    printed = capsys.readouterr().out
    for take in ("walk_01", "walk_02"):
        clip = load_clip(out / f"{take}.npz")
        assert clip.fps == pytest.approx(29.97) and clip.name == take
        assert clip.labels == ("walk",)
        assert "up auto -> z" in _source(out / f"{take}.npz")
        error = np.nanmedian(np.linalg.norm(clip.positions - truth, axis=-1))
        # back in fvvgraph's Y-up world (wrong axes would be metres off); the paper suffers outliers
        assert error < (0.01 if method == "robust" else 0.5)
        assert "filled" in clip.extras and "n_cameras" in clip.extras
        doc = json.loads((out / f"{take}.summary.json").read_text())
        assert doc["format"] == "fvvgraph.triangulation_summary" and doc["method"] == method
        assert doc["world"]["up"] == "z"
        assert f"take '{take}': {method} triangulation" in printed
    if method == "robust":
        assert "uncertainty_m" in load_clip(out / "walk_01.npz").extras


def test_default_method_comes_from_the_default_preset(capture, tmp_path, capsys):
    from fvvgraph.detector.presets import get_preset

    root, _ = capture
    assert main(["triangulate", str(root), "--out", str(tmp_path), "--layout", "BODY_25",
                 "--take", "walk_02"]) == 0
    method = get_preset("default").triangulation
    assert f"{method} triangulation" in capsys.readouterr().out
    assert sorted(p.name for p in tmp_path.iterdir()) == ["walk_02.npz", "walk_02.summary.json"]


def test_lowpass_and_up_override(capture, tmp_path):
    root, truth = capture
    assert main(["triangulate", str(root), "--out", str(tmp_path), "--method", "robust",
                 "--layout", "BODY_25", "--take", "walk_01", "--up", "y",
                 "--lowpass", "6.5"]) == 0
    clip = load_clip(tmp_path / "walk_01.npz")
    source = _source(tmp_path / "walk_01.npz")
    assert "low-pass 6.5 Hz" in source and "up y" in source
    # the world was left Z up as asked: Y of the clip is the truth's Z (x, y, z) -> (y, z, x)
    assert np.nanmedian(np.abs(clip.positions[..., 1] - truth[..., 0])) < 0.03


@pytest.mark.parametrize(
    ("extra", "message"),
    [(["--lowpass", "20"], "--lowpass: expected a cutoff in (0, 15"),
     (["--take", "jump"], "no take 'jump'"),
     (["--max-gap", "-1"], "--max-gap: expected an integer >= 0"),
     (["--method", "paper", "--refine"], "--refine: only the 'robust' method")],
    ids=["lowpass", "take", "max-gap", "refine"],
)
def test_bad_options_exit_2_and_write_nothing(capture, tmp_path, capsys, extra, message):
    root, _ = capture
    out = tmp_path / "out"
    assert main(["triangulate", str(root), "--out", str(out), "--layout", "BODY_25",
                 *extra]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1
    assert not out.exists()


def test_keypoint_camera_missing_from_calibration_exits_2(tmp_path, capsys):
    broken = tmp_path / "broken"
    broken.mkdir()
    cams = ring_rig(12, up="z", rng=5)
    write_calibration_toml(broken / "calibration.toml", cams[:11])
    det = observe(cams, performer(3), rng=0, up="z")
    write_multiview(broken / "keypoints", MultiViewKeypoints(
        tuple(c.name for c in cams), det.points, det.confidence, BODY_25, take="t"))
    out = tmp_path / "out"
    assert main(["triangulate", str(broken), "--out", str(out), "--layout", "BODY_25"]) == 2
    assert "cam12" in capsys.readouterr().err
    assert not out.exists()


def test_missing_capture_exits_2(tmp_path, capsys):
    assert main(["triangulate", str(tmp_path / "nope"), "--out", str(tmp_path / "o")]) == 2
    assert "capture folder not found" in capsys.readouterr().err
