"""A library folder shared by several writers: concurrent adds all land, a crash loses nothing."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from fvvgraph.cli import main
from fvvgraph.clip import load_clip, save_clip
from fvvgraph.detector.matching.engine import library
from fvvgraph.detector.matching.engine.library import MatchLibrary

from ._clips import assert_same_matchset, walk

_TAKES = (("walk_a", 900), ("walk_b", 700), ("walk_c", 800))


@pytest.fixture(scope="module")
def take_files(tmp_path_factory: pytest.TempPathFactory) -> list[Path]:
    folder = tmp_path_factory.mktemp("takes")
    rng = np.random.default_rng(5)
    return [save_clip(walk(rng, frames, name), folder / f"{name}.npz")
            for name, frames in _TAKES]


def _added_one_after_another(folder: Path, paths: list[Path]) -> MatchLibrary:
    lib = MatchLibrary.create(folder, "default", threshold="45mm")
    for path in paths:
        lib.add(load_clip(path))
    return lib


@pytest.mark.slow  # three processes start and import the engine, three times over
@pytest.mark.parametrize("attempt", range(3))
def test_three_processes_adding_at_once_all_land(tmp_path: Path, take_files: list[Path],
                                                 attempt: int) -> None:
    lib = tmp_path / "lib"
    runs = [subprocess.Popen(
        [sys.executable, "-m", "fvvgraph", "detect", str(path), "--library", str(lib),
         "--threshold", "45mm", "--out", str(tmp_path / f"{path.stem}.json")],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for path in take_files]
    results = [(run.wait(timeout=300), run.stderr.read() if run.stderr else "") for run in runs]
    for run in runs:
        for stream in (run.stdout, run.stderr):
            if stream:
                stream.close()
    assert [code for code, _ in results] == [0, 0, 0], results
    shared = MatchLibrary.open(lib)
    assert sorted(shared.names) == sorted(name for name, _ in _TAKES)
    # The order the adds took the lock in is the library's; added one after another in that
    # order, the same takes give the same match points, bit for bit.
    order = [next(p for p in take_files if p.stem == name) for name in shared.names]
    for path in order:
        assert main(["detect", str(path), "--library", str(tmp_path / "alone"),
                     "--threshold", "45mm", "--out", str(tmp_path / "alone.json")]) == 0
    assert_same_matchset(MatchLibrary.open(tmp_path / "alone").matchset(), shared.matchset())
    # The last process to finish wrote the matches of every take.
    last = json.loads((tmp_path / f"{order[-1].stem}.json").read_text())
    assert [c["name"] for c in last["clips"]] == shared.names


@pytest.mark.parametrize("fail_at", range(4), ids=["clip", "features", "matches", "commit"])
def test_an_add_that_dies_leaves_the_library_as_it_was(
        tmp_path: Path, take_files: list[Path], monkeypatch: pytest.MonkeyPatch,
        fail_at: int) -> None:
    folder = tmp_path / "lib"
    lib = _added_one_after_another(folder, take_files[:1])
    before = (folder / "library.json").read_bytes()
    writes = {"n": 0}
    real_save_clip, real_save_npz, real_write_json = (
        library.save_clip, library.save_npz, library.write_json)

    def dying(real):  # type: ignore[no-untyped-def]
        def write(*args, **kwargs):  # type: ignore[no-untyped-def]
            if writes["n"] == fail_at:
                raise KeyboardInterrupt("the operator's machine went down")
            writes["n"] += 1
            return real(*args, **kwargs)
        return write

    monkeypatch.setattr(library, "save_clip", dying(real_save_clip))
    monkeypatch.setattr(library, "save_npz", dying(real_save_npz))
    monkeypatch.setattr(library, "write_json", dying(real_write_json))
    with pytest.raises(KeyboardInterrupt):
        lib.add(load_clip(take_files[1]))
    monkeypatch.undo()
    assert (folder / "library.json").read_bytes() == before
    again = MatchLibrary.open(folder)
    assert again.names == ["walk_a"]
    again.add([load_clip(p) for p in take_files[1:]])
    alone = _added_one_after_another(tmp_path / "alone", take_files)
    assert_same_matchset(alone.matchset(), MatchLibrary.open(folder).matchset())


def test_a_library_changed_under_a_session_is_seen(tmp_path: Path,
                                                   take_files: list[Path]) -> None:
    folder = tmp_path / "lib"
    first = _added_one_after_another(folder, take_files[:1])
    second = MatchLibrary.open(folder)
    second.add(load_clip(take_files[1]))
    # ``first`` read the library before ``second`` added: its add sees that take, not a gap.
    first.add(load_clip(take_files[2]))
    assert MatchLibrary.open(folder).names == [name for name, _ in _TAKES]
    alone = _added_one_after_another(tmp_path / "alone", take_files)
    assert_same_matchset(alone.matchset(), MatchLibrary.open(folder).matchset())
