"""Atomic, versioned I/O: nothing half-written, foreign files refused, no pickle."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest

from fvvgraph._io import (
    atomic_path,
    load_npz,
    read_versioned_json,
    relative_posix,
    save_npz,
    write_json,
    write_json_columns,
)
from fvvgraph.errors import FormatVersionError, InputError


def test_a_failed_write_leaves_the_old_file_and_no_temporary(tmp_path) -> None:
    target = tmp_path / "out.json"
    write_json(target, {"format": "fvvgraph.x", "version": 1})
    before = target.read_text()
    with pytest.raises(RuntimeError), atomic_path(target) as tmp:
        tmp.write_text("half")
        raise RuntimeError("crash mid-write")
    assert target.read_text() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.json"]


def test_written_files_have_the_usual_mode(tmp_path) -> None:
    path = write_json(tmp_path / "a.json", {"format": "fvvgraph.x", "version": 1})
    mask = os.umask(0o022)
    os.umask(mask)
    assert os.stat(path).st_mode & 0o777 == 0o666 & ~mask


def test_nan_is_refused_in_json(tmp_path) -> None:
    with pytest.raises(ValueError, match="JSON compliant"):
        write_json(tmp_path / "a.json", {"x": float("nan")})
    assert not (tmp_path / "a.json").exists()


@pytest.mark.parametrize(
    ("document", "message"),
    [
        ({"format": "other.x", "version": 1}, "'format'"),
        ({"format": "fvvgraph.x", "version": 7}, "'version'"),
    ],
    ids=["format", "version"],
)
def test_versioned_json_checks_format_and_version(tmp_path, document: dict, message: str) -> None:
    path = write_json(tmp_path / "a.json", document)
    with pytest.raises(FormatVersionError, match=message):
        read_versioned_json(path, "x")


def test_bad_json_names_the_line(tmp_path) -> None:
    (tmp_path / "bad.json").write_text('{"a": 1,\n "b": }')
    with pytest.raises(InputError, match=r"bad.json: not valid JSON \(line 2"):
        read_versioned_json(tmp_path / "bad.json", "x")
    with pytest.raises(InputError, match="file not found"):
        read_versioned_json(tmp_path / "none.json", "x")


def test_npz_round_trip_refuses_objects(tmp_path) -> None:
    arrays = {"a": np.arange(6.0).reshape(2, 3), "s": np.array("text")}
    back = load_npz(save_npz(tmp_path / "a.npz", arrays))
    np.testing.assert_array_equal(back["a"], arrays["a"])
    assert str(back["s"]) == "text"
    with pytest.raises(TypeError, match="pickle"):
        save_npz(tmp_path / "b.npz", {"o": np.array([{}], dtype=object)})
    assert not (tmp_path / "b.npz").exists()


def test_columns_are_written_as_the_json_encoder_would_read_them(tmp_path: Path) -> None:
    document = {"format": "fvvgraph.test", "version": 1, "nested": {"x": [1, 2]}}
    columns = {"i": np.array([3, 1, 2]), "score": np.array([0.1, 1e-20, 2.5, 1 / 3])[:3]}
    write_json_columns(tmp_path / "a.json", document, "matches", columns)
    write_json(tmp_path / "b.json", {**document,
                                     "matches": {k: v.tolist() for k, v in columns.items()}})
    assert json.loads((tmp_path / "a.json").read_text()) == json.loads(
        (tmp_path / "b.json").read_text())
    assert (tmp_path / "a.json").read_text().count("\n") < (tmp_path / "b.json").read_text(
        ).count("\n")
    with pytest.raises(ValueError, match=r"matches\.score: JSON has no NaN"):
        write_json_columns(tmp_path / "c.json", document, "matches",
                           {"score": np.array([np.nan])})
    assert not (tmp_path / "c.json").exists()


@pytest.mark.parametrize("compress", [False, True])
def test_load_npz_maps_what_it_would_read(tmp_path: Path, compress: bool) -> None:
    arrays = {"big": np.arange(30_000, dtype=np.float64).reshape(100, 300),
              "fortran": np.asfortranarray(np.ones((200, 50), np.float32)),
              "small": np.array([1, 2, 3], np.int64), "text": np.array('{"a": 1}'),
              "flags": np.zeros((300, 300), bool)}
    path = save_npz(tmp_path / "a.npz", arrays, compress=compress)
    mapped = load_npz(path, mmap=True)
    assert mapped.keys() == arrays.keys()
    for key, value in arrays.items():
        np.testing.assert_array_equal(mapped[key], value)
        assert mapped[key].dtype == value.dtype and mapped[key].shape == value.shape
    assert str(mapped["text"]) == '{"a": 1}'
    if not compress:  # mapped: read-only views of the file, never written through
        assert not mapped["big"].flags.writeable and not mapped["flags"].flags.writeable
    with pytest.raises(InputError, match=r"not a readable \.npz"):
        load_npz(_truncated(path, tmp_path), mmap=True)


def _truncated(path: Path, folder: Path) -> Path:
    out = folder / "cut.npz"
    out.write_bytes(path.read_bytes()[:100])
    return out


def test_a_relative_path_leads_to_the_file_from_the_folder_however_either_is_named(
        tmp_path: Path) -> None:
    real = tmp_path / "real" / "deep"
    (real / "out").mkdir(parents=True)
    clip = tmp_path / "takes" / "walk.npz"
    clip.parent.mkdir()
    clip.write_bytes(b"x")
    (tmp_path / "link").symlink_to(real / "out")  # the folder, named through a link

    rel = relative_posix(clip, tmp_path / "link")

    assert (tmp_path / "link" / rel).resolve() == clip.resolve()
    assert rel == "../../../takes/walk.npz" and "\\" not in rel
    assert relative_posix(tmp_path / "link" / "graph.json", tmp_path / "link") == "graph.json"
