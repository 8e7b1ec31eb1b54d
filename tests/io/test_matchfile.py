"""matches.json version 2: the match columns in named .npz files, checked on read."""

from __future__ import annotations

import hashlib
import json
import re
from pathlib import Path

import numpy as np
import pytest

from fvvgraph._io import save_npz
from fvvgraph.errors import InputError
from fvvgraph.io.matchfile import (
    MATCH_COLUMNS,
    BestMatch,
    ColumnFile,
    MatchedClip,
    MatchSet,
    PairSummary,
    read_column_file,
    read_matches,
    write_matches,
)


def _matchset() -> MatchSet:
    clips = tuple(MatchedClip(f"c{k}", 100, 30.0, 4, "test", ("walk",)) for k in range(2))
    cols = {"a": [0, 0, 0, 1], "i": [3, 5, 7, 2], "b": [0, 1, 1, 1], "j": [20, 8, 9, 40],
            "score": [0.1, 0.2, 0.15, 0.3], "yaw": [0.5, -1.0, 2.0, 0.25],
            "offset_x": [0.1, 0.2, 0.3, 0.4], "offset_z": [-0.1, -0.2, -0.3, -0.4]}
    pairs = (PairSummary(0, 0, 1, BestMatch(3, 20, 0.1, 25.0)),
             PairSummary(0, 1, 2, BestMatch(7, 9, 0.15, 37.5)),
             PairSummary(1, 1, 1, BestMatch(2, 40, 0.3, 75.0)))
    return MatchSet(clips, {"preset": "default", "window": 2}, pairs, cols)


def _parts(folder: Path, ms: MatchSet) -> list[Path]:
    """The columns split by b, as a library stores them, rows shuffled within a file."""
    paths = []
    for b in (1, 0):
        sel = np.flatnonzero(ms.matches["b"] == b)[::-1]
        paths.append(save_npz(folder / f"part{b}.npz",
                              {**{n: ms.matches[n][sel] for n in MATCH_COLUMNS},
                               "other": np.arange(3)}, compress=False))
    return paths


def test_version_2_reads_back_what_version_1_holds(tmp_path: Path) -> None:
    ms = _matchset()
    v1 = write_matches(tmp_path / "v1.json", ms, [None, None])
    v2 = write_matches(tmp_path / "out" / "v2.json", ms, [None, None],
                       column_files=_parts(tmp_path, ms))
    doc = json.loads(v2.read_text())
    assert doc["version"] == 2
    assert [f["path"] for f in doc["matches"]["files"]] == ["../part1.npz", "../part0.npz"]
    assert [f["rows"] for f in doc["matches"]["files"]] == [3, 1]
    one, two = read_matches(v1), read_matches(v2)
    assert one.pairs == two.pairs and one.clips == two.clips
    for name in MATCH_COLUMNS:
        np.testing.assert_array_equal(one.matches[name], two.matches[name])
        assert two.matches[name].dtype == ms.matches[name].dtype
    assert json.loads(v1.read_text())["version"] == 1


def test_column_files_must_hold_the_match_set(tmp_path: Path) -> None:
    ms = _matchset()
    parts = _parts(tmp_path, ms)
    with pytest.raises(InputError, match="hold 1 match points, not the match set's 4"):
        write_matches(tmp_path / "m.json", ms, [None, None], column_files=parts[1:])
    assert not (tmp_path / "m.json").exists()


@pytest.mark.parametrize("damage", ["changed", "missing", "rows", "count"])
def test_version_2_refuses_files_that_do_not_match(tmp_path: Path, damage: str) -> None:
    ms = _matchset()
    parts = _parts(tmp_path, ms)
    out = write_matches(tmp_path / "m.json", ms, [None, None], column_files=parts)
    doc = json.loads(out.read_text())
    expected = {"changed": "part1.npz: sha256: the file changed",
                "missing": "part0.npz: column file not found",
                "rows": "rows: expected 2 rows, got 3", "count": "pair (0, 1): 'count' 5"}
    if damage == "changed":
        save_npz(parts[0], {n: ms.matches[n][1:] for n in MATCH_COLUMNS}, compress=False)
    elif damage == "missing":
        parts[1].unlink()
    elif damage == "rows":
        doc["matches"]["files"][0]["rows"] = 2
    else:
        doc["pairs"][1]["count"] = 5
    out.write_text(json.dumps(doc))
    with pytest.raises(InputError, match=re.escape(expected[damage])):
        read_matches(out)


def test_column_files_read_by_the_caller_are_named_alike(tmp_path: Path) -> None:
    ms = _matchset()
    parts = _parts(tmp_path, ms)
    read = [read_column_file(p, also=("other",)) for p in parts]
    assert read[0][1] == ColumnFile(parts[0], 3, hashlib.sha256(parts[0].read_bytes()).hexdigest())
    np.testing.assert_array_equal(read[0][0]["other"], np.arange(3))
    by_path = write_matches(tmp_path / "p.json", ms, [None, None], column_files=parts)
    by_entry = write_matches(tmp_path / "e.json", ms, [None, None],
                             column_files=[file for _, file in read])
    assert by_path.read_bytes() == by_entry.read_bytes()
    with pytest.raises(InputError, match="hold 3 match points, not the match set's 4"):
        write_matches(tmp_path / "x.json", ms, [None, None], column_files=[read[0][1]])
