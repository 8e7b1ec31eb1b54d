"""``fvvgraph detect`` runs the engine by default; --exact-dense, --library, --scheduler."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from fvvgraph.cli import main
from fvvgraph.clip import save_clip
from fvvgraph.detector.matching.matchpoints import read_matches

from ._clips import walk


@pytest.fixture
def clip_files(tmp_path: Path, rng: np.random.Generator) -> list[Path]:
    return [save_clip(walk(rng, f, name), tmp_path / "clips" / f"{name}.npz")
            for name, f in (("walk_01", 80), ("stop_02", 50))]


def _document(path: Path) -> dict[str, object]:
    doc = json.loads(path.read_text())
    doc["matches"].pop("score")  # kernel scores agree to ~1e-15, not bit for bit
    return doc


@pytest.mark.slow  # pays for compiling the kernels when it runs first
def test_engine_and_exact_dense_write_the_same_matches(tmp_path: Path,
                                                       clip_files: list[Path]) -> None:
    args = [*map(str, clip_files), "--preset", "default", "--threshold", "q0.2"]
    assert main(["detect", *args, "--out", str(tmp_path / "engine.json")]) == 0
    assert main(["detect", *args, "--exact-dense", "--out", str(tmp_path / "dense.json")]) == 0
    engine, dense = read_matches(tmp_path / "engine.json"), read_matches(tmp_path / "dense.json")
    assert engine.n_matches > 0
    np.testing.assert_allclose(engine.matches["score"], dense.matches["score"], rtol=1e-12)
    assert _document(tmp_path / "engine.json") == _document(tmp_path / "dense.json")


def test_library_grows_take_by_take(tmp_path: Path, clip_files: list[Path],
                                    capsys: pytest.CaptureFixture[str]) -> None:
    lib, out = tmp_path / "lib", tmp_path / "m.json"
    for path in clip_files:
        assert main(["detect", str(path), "--library", str(lib), "--threshold", "45mm",
                     "--out", str(out)]) == 0
    assert "3 pairs of 2 clips" in capsys.readouterr().out
    whole = tmp_path / "whole.json"
    assert main(["detect", *map(str, clip_files), "--threshold", "45mm", "--exact-dense",
                 "--out", str(whole)]) == 0
    grown, direct = read_matches(out), read_matches(whole)
    assert grown.pairs == direct.pairs
    for name in ("a", "i", "b", "j", "score", "yaw", "offset_x", "offset_z"):
        np.testing.assert_array_equal(grown.matches[name], direct.matches[name])
    # Version 2 names the library's match files; --self-contained holds the columns, as the
    # direct path's file does, and reads back the same.
    doc = json.loads(out.read_text())
    assert doc["version"] == 2
    assert [f["path"] for f in doc["matches"]["files"]] == ["lib/matches/0000.npz",
                                                            "lib/matches/0001.npz"]
    inline = tmp_path / "inline.json"
    extra = save_clip(walk(np.random.default_rng(5), 40, "turn_03"), tmp_path / "turn_03.npz")
    assert main(["detect", str(extra), "--library", str(lib), "--self-contained",
                 "--out", str(inline)]) == 0
    assert json.loads(inline.read_text())["version"] == 1
    assert main(["build", str(inline), "--out", str(tmp_path / "g1.json")]) == 0
    three = tmp_path / "three.json"
    assert main(["detect", *map(str, clip_files), str(extra), "--threshold", "45mm",
                 "--exact-dense", "--out", str(three)]) == 0
    assert json.loads(inline.read_text())["matches"] == json.loads(three.read_text())["matches"]


def test_a_library_matches_file_refuses_changed_match_files(
        tmp_path: Path, clip_files: list[Path], capsys: pytest.CaptureFixture[str]) -> None:
    lib, out = tmp_path / "lib", tmp_path / "m.json"
    assert main(["detect", *map(str, clip_files), "--library", str(lib), "--threshold", "45mm",
                 "--out", str(out)]) == 0
    assert main(["build", str(out), "--out", str(tmp_path / "graph.json")]) == 0
    capsys.readouterr()
    part = lib / "matches" / "0000.npz"
    part.write_bytes(part.read_bytes()[:-1] + b"x")
    assert main(["build", str(out), "--out", str(tmp_path / "graph2.json")]) == 2
    err = capsys.readouterr().err
    assert "0000.npz" in err and "sha256" in err
    assert not (tmp_path / "graph2.json").exists()


@pytest.mark.parametrize(
    ("extra", "message"),
    [(["--library", "LIB", "--threshold", "q0.05"], "'q0.05' is a quantile"),
     (["--library", "LIB", "--threshold", "1.0", "--exact-dense"], "--library: cannot"),
     (["--self-contained"], "--self-contained: only with --library"),
     pytest.param(["--scheduler", "tcp://127.0.0.1:9"],
                  "scheduler 'tcp://127.0.0.1:9': cannot connect",
                  marks=pytest.mark.slow),  # waits for the connection to time out
     (["--workers", "0"], "--workers: expected an integer >= 1")],
    ids=["library-quantile", "library-dense", "self-contained", "scheduler", "workers"],
)
def test_bad_engine_options_exit_2(tmp_path: Path, clip_files: list[Path], extra: list[str],
                                   message: str, capsys: pytest.CaptureFixture[str]) -> None:
    extra = [str(tmp_path / "lib") if e == "LIB" else e for e in extra]
    out = tmp_path / "m.json"
    assert main(["detect", *map(str, clip_files), "--out", str(out), *extra]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and "\n" not in err
    assert not out.exists()
