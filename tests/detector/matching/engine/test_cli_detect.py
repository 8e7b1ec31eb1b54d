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
    np.testing.assert_array_equal(grown.matches["j"], direct.matches["j"])


@pytest.mark.parametrize(
    ("extra", "message"),
    [(["--library", "LIB", "--threshold", "q0.05"], "'q0.05' is a quantile"),
     (["--library", "LIB", "--threshold", "1.0", "--exact-dense"], "--library: cannot"),
     pytest.param(["--scheduler", "tcp://127.0.0.1:9"],
                  "scheduler 'tcp://127.0.0.1:9': cannot connect",
                  marks=pytest.mark.slow),  # waits for the connection to time out
     (["--workers", "0"], "--workers: expected an integer >= 1")],
    ids=["library-quantile", "library-dense", "scheduler", "workers"],
)
def test_bad_engine_options_exit_2(tmp_path: Path, clip_files: list[Path], extra: list[str],
                                   message: str, capsys: pytest.CaptureFixture[str]) -> None:
    extra = [str(tmp_path / "lib") if e == "LIB" else e for e in extra]
    out = tmp_path / "m.json"
    assert main(["detect", *map(str, clip_files), "--out", str(out), *extra]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and "\n" not in err
    assert not out.exists()
