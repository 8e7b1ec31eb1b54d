"""The on-set library: adding takes one by one gives the direct result over all of them."""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

import numpy as np
import pytest

from fvvgraph.detector.matching.engine import library
from fvvgraph.detector.matching.engine.library import MatchLibrary
from fvvgraph.detector.matching.matchpoints import find_match_points
from fvvgraph.errors import FormatVersionError, InputError
from fvvgraph.skeleton import SkeletonLayout

from ._clips import assert_same_matchset, walk


@pytest.mark.parametrize("preset", ["paper", "default"])
def test_incremental_equals_direct(tmp_path: Path, rng: np.random.Generator,
                                   preset: str) -> None:
    clips = [walk(rng, f, f"take{k}", missing=0.05 * k) for k, f in enumerate((90, 60, 75))]
    lib = MatchLibrary.create(tmp_path / "lib", preset, threshold="45mm")
    first = lib.add(clips[:2])
    assert [(p.a, p.b) for p in first.pairs] == [(0, 0), (0, 1), (1, 1)]
    again = MatchLibrary.open(tmp_path / "lib")
    new = again.add(clips[2])
    assert [(p.a, p.b) for p in new.pairs] == [(0, 2), (1, 2), (2, 2)]
    assert again.names == ["take0", "take1", "take2"]
    stored = again.features()
    np.testing.assert_array_equal(stored[1].coords, first and lib.features()[1].coords)
    assert_same_matchset(find_match_points(clips, preset, threshold="45mm"),
                         MatchLibrary.open(tmp_path / "lib").matchset())


def test_wrong_inputs_are_refused(tmp_path: Path, rng: np.random.Generator) -> None:
    with pytest.raises(InputError, match=re.escape("'q0.05' is a quantile")):
        MatchLibrary.create(tmp_path / "q", "default", threshold="q0.05")
    lib = MatchLibrary.create(tmp_path / "lib", "default", threshold="1.0")
    lib.add(walk(rng, 40, "a"))
    other = SkeletonLayout("other6", tuple(f"k{k}" for k in range(6)), (-1, 0, 1, 2, 0, 4))
    before = (tmp_path / "lib" / "library.json").read_text()
    with pytest.raises(InputError, match=r"clip 'b': layout 'other6' .* differs from the "
                                         r"library's 'test6'"):
        lib.add(walk(rng, 40, "b", layout=other))
    with pytest.raises(InputError, match="'a' is already in the library"):
        lib.add(walk(rng, 40, "a"))
    assert (tmp_path / "lib" / "library.json").read_text() == before
    with pytest.raises(InputError, match="a library exists here already"):
        MatchLibrary.create(tmp_path / "lib", "default", threshold="1.0")


def test_a_library_of_another_version_is_refused(tmp_path: Path,
                                                 rng: np.random.Generator) -> None:
    lib = MatchLibrary.create(tmp_path / "lib", "default", threshold="1.0")
    lib.add(walk(rng, 30, "a"))
    path = tmp_path / "lib" / "library.json"
    doc = json.loads(path.read_text())
    doc["version"] = 3
    path.write_text(json.dumps(doc))
    with pytest.raises(FormatVersionError, match=re.escape(
            "library.json: 'version': this fvvgraph reads version 2 of 'fvvgraph.library', "
            "got 3")):
        MatchLibrary.open(tmp_path / "lib")
    doc["version"] = 1  # decided on machine-dependent scores: says what to do
    path.write_text(json.dumps(doc))
    with pytest.raises(FormatVersionError, match="detect its takes into a new library"):
        MatchLibrary.open(tmp_path / "lib")


def test_a_later_add_reads_back_nothing_it_holds(tmp_path: Path, rng: np.random.Generator,
                                                  monkeypatch: pytest.MonkeyPatch) -> None:
    clips = [walk(rng, f, f"take{k}", missing=0.05 * k) for k, f in enumerate((70, 50, 60))]
    folder = tmp_path / "lib"
    MatchLibrary.create(folder, "default", threshold="45mm").add(clips[:2])
    fresh = MatchLibrary.open(folder).add(clips[2])
    shutil.rmtree(folder)
    lib = MatchLibrary.create(folder, "default", threshold="45mm")
    lib.add(clips[:2])
    read: list[str] = []

    def counting_load(path: Path) -> object:
        read.append(Path(path).name)
        return real_load(path)

    real_load = library.load_clip
    monkeypatch.setattr(library, "load_clip", counting_load)
    kept = lib.add(clips[2])
    assert read == []
    # The held takes are what reading them back gives: the same result, clip paths too.
    assert [c.path for c in kept.clips[:2]] == [str(p) for p in lib.clip_paths()[:2]]
    assert_same_matchset(fresh, kept)


def test_stored_pivot_radii_are_read_back_not_recomputed(
        tmp_path: Path, rng: np.random.Generator, monkeypatch: pytest.MonkeyPatch) -> None:
    """A take's pivot radii are stored with its features and read back as computed; a store
    without them (an older library) has them computed, with the same result."""
    from fvvgraph.detector.matching.engine import bounds

    lib = MatchLibrary.create(tmp_path / "lib", "default", threshold="0.3")
    lib.add([walk(rng, 90, "a"), walk(rng, 70, "b")])
    computed = [bounds._pivot_features(f, lib.window, None).radii for f in lib.features()]
    monkeypatch.setattr(bounds, "_pivot_radii", None)  # must not be called
    again = MatchLibrary.open(tmp_path / "lib")
    for f, want in zip(again.features(), computed, strict=True):
        np.testing.assert_array_equal(f.derived[("pivots", lib.window)].radii, want)
    monkeypatch.undo()
    for entry in again._doc["clips"]:  # an older take: no radii stored
        path = tmp_path / "lib" / entry["features"]
        data = dict(np.load(path))
        del data["pivot_radii"]
        np.savez(path, **data)
    older = MatchLibrary.open(tmp_path / "lib")
    for f, want in zip(older.features(), computed, strict=True):
        assert ("pivots", lib.window) not in f.derived
        np.testing.assert_array_equal(bounds.pivot_features(f, lib.window).radii, want)
