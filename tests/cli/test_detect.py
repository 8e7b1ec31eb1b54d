"""``fvvgraph detect``: through ``fvvgraph.cli.main``, files in and out."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from fvvgraph._io import save_npz
from fvvgraph.cli import main
from fvvgraph.clip import Clip, save_clip
from fvvgraph.detector.matching.matchpoints import read_matches
from fvvgraph.skeleton import SkeletonLayout

LAYOUT = SkeletonLayout("test", tuple(f"j{k}" for k in range(5)), (-1, 0, 1, 2, 0))


def _walk(rng: np.random.Generator, frames: int, name: str) -> Clip:
    base = rng.normal(size=(5, 3)) * 0.3 + [0.0, 1.0, 0.0]
    swing = rng.normal(size=(5, 3)) * 0.1
    t = 2 * np.pi * np.arange(frames) / 20
    pos = base + np.sin(t)[:, None, None] * swing + rng.normal(size=(frames, 5, 3)) * 0.005
    return Clip(pos, np.ones((frames, 5)), 30.0, name, LAYOUT)


@pytest.fixture
def clip_files(tmp_path: Path, rng: np.random.Generator) -> list[Path]:
    paths = []
    for name, frames in (("walk_01", 60), ("stop_02", 45)):
        paths.append(save_clip(_walk(rng, frames, name), tmp_path / "clips" / f"{name}.npz"))
    return paths


def test_detect_writes_matches_and_heatmaps(tmp_path: Path, clip_files: list[Path],
                                            capsys: pytest.CaptureFixture[str]) -> None:
    labels = tmp_path / "labels.toml"
    labels.write_text('[clips]\nwalk_01 = ["walk", "loop"]\n')
    out = tmp_path / "out" / "matches.json"
    status = main(["detect", *map(str, clip_files), "--out", str(out), "--preset", "paper",
                   "--window", "1", "--threshold", "q0.1", "--heatmaps", str(tmp_path / "maps"),
                   "--labels", str(labels)])
    assert status == 0
    ms = read_matches(out)
    assert ms.clip_names == ["walk_01", "stop_02"]
    assert ms.clips[0].labels == ("walk", "loop")
    assert ms.clips[1].labels == ("stop",)  # not in the file: name without its number
    assert ms.clips[0].path == clip_files[0].as_posix()
    assert json.loads(out.read_text())["clips"][0]["path"] == "../clips/walk_01.npz"
    assert ms.parameters["preset"] == "paper" and ms.parameters["window"] == 1
    assert ms.n_matches > 0
    maps = sorted(p.name for p in (tmp_path / "maps").iterdir())
    assert maps == ["stop_02__stop_02.png", "walk_01__stop_02.png", "walk_01__walk_01.png"]
    assert (tmp_path / "maps" / maps[0]).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    printed = capsys.readouterr().out
    assert "3 pairs of 2 clips" in printed and "mm/joint" in printed
    assert f"{ms.n_matches} match points" in printed


def test_help_documents_presets_and_threshold_syntax(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as info:
        main(["detect", "--help"])
    assert info.value.code == 0
    text = " ".join(capsys.readouterr().out.split())
    from fvvgraph.detector.presets import PRESETS

    for preset in PRESETS.values():
        assert " ".join(preset.description.split()) in text
    assert "'45mm' = mean millimetres per joint" in text and "'5%'" in text


def _empty_clip(path: Path) -> Path:
    meta = {"format": "fvvgraph.clip", "version": 1, "name": "empty", "fps": 30.0, "labels": [],
            "source": "", "layout": LAYOUT.to_dict()}
    return save_npz(path, {"meta": np.array(json.dumps(meta)), "positions": np.zeros((0, 5, 3)),
                           "confidence": np.zeros((0, 5))})


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda p: save_clip(Clip(np.full((10, 5, 3), np.nan), np.zeros((10, 5)), 30.0, "ghost",
                                  LAYOUT), p / "ghost.npz"),
         "clip 'ghost': every joint of every frame is missing"),
        (lambda p: _empty_clip(p / "empty.npz"), "0 frames"),
        (lambda p: p / "absent.npz", "absent.npz: file not found"),
    ],
    ids=["all-nan", "empty", "missing-file"],
)
def test_bad_clip_exits_2_and_writes_nothing(tmp_path: Path, clip_files: list[Path],
                                             make: Callable[[Path], Path], message: str,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    bad = make(tmp_path)
    out = tmp_path / "matches.json"
    status = main(["detect", str(clip_files[0]), str(bad), "--out", str(out),
                   "--heatmaps", str(tmp_path / "maps")])
    assert status == 2
    err = capsys.readouterr().err.strip()
    assert message in err and "\n" not in err
    assert not out.exists() and not (tmp_path / "maps").exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".matches")]


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--threshold", "many"], "threshold: expected"),
        (["--window", "-1"], "--window: expected seconds ('0.3s') or frames"),
    ],
    ids=["threshold", "window"],
)
def test_bad_options_exit_2(tmp_path: Path, clip_files: list[Path], extra: list[str],
                            message: str, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "m.json"
    assert main(["detect", *map(str, clip_files), "--out", str(out), *extra]) == 2
    assert message in capsys.readouterr().err
    assert not out.exists()


def test_duplicate_clip_names_are_named(tmp_path: Path, clip_files: list[Path],
                                        capsys: pytest.CaptureFixture[str]) -> None:
    copy = tmp_path / "again" / "walk_01.npz"
    copy.parent.mkdir()
    copy.write_bytes(clip_files[0].read_bytes())
    out = tmp_path / "m.json"
    assert main(["detect", str(clip_files[0]), str(copy), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "repeated: 'walk_01' from" in err and str(copy) in err
    assert not out.exists()


def test_unknown_preset_is_a_usage_error(tmp_path: Path, clip_files: list[Path]) -> None:
    with pytest.raises(SystemExit) as info:
        main(["detect", str(clip_files[0]), "--out", str(tmp_path / "m.json"), "--preset", "x"])
    assert info.value.code == 2


def test_only_the_command_asked_for_is_set_up() -> None:
    from fvvgraph.cli import _requested

    assert _requested(["-v", "detect", "x.npz"]) == "detect"
    assert _requested(["--help"]) is None
    assert _requested(["nope"]) is None  # the full parser says which commands exist


def test_a_small_clip_never_loads_the_engine(clip_files: list[Path], tmp_path: Path) -> None:
    """Below the direct path's size, on numpy's kernels, the command reads, matches and writes
    without importing the engine's search: a fresh process pays no more than ``--exact-dense``
    would."""
    import os
    import subprocess
    import sys

    script = ("import sys; from fvvgraph.cli import main; "
              f"code = main(['detect', {str(clip_files[0])!r}, '--out', "
              f"{str(tmp_path / 'm.json')!r}]); "
              "print(code, 'fvvgraph.detector.matching.engine.search' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                         check=True, env={**os.environ, "FVVGRAPH_KERNELS": "numpy"},
                         ).stdout.split()
    assert out[-2:] == ["0", "False"]
    assert read_matches(tmp_path / "m.json").n_matches > 0
