"""Units on the real takes: an excerpt of a sample take rescaled into every unit and read with
``--units auto`` gives the same clips, graph.json (up to the recorded unit) and ``quality``
figures as the centimetre take it came from; the Blender rig reads as metres; a take no unit
makes human is refused at the command line with the height each unit gives."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from numpy.testing import assert_allclose

from fvvgraph.cli import main
from fvvgraph.clip import load_clip
from fvvgraph.conventions import LENGTH_UNITS
from fvvgraph.io.bvh import read_bvh

pytestmark = [pytest.mark.network]

#: Frames of the excerpt: 30 s of walking, starts, stops and turns at 30 fps.
EXCERPT = 900


def rescaled_bvh(source: Path, out: Path, factor: float, frames: int | None = None) -> Path:
    """``source`` with every length (OFFSETs, position channels) times ``factor``, its first
    ``frames`` frames, written with the shortest text that reads back the same double."""
    lines = source.read_text().splitlines()
    motion = lines.index("MOTION")
    position_columns: list[int] = []
    column = 0
    head = []
    for line in lines[:motion + 1]:
        words = line.split()
        if words[:1] == ["OFFSET"]:
            indent = line[: len(line) - len(line.lstrip())]
            line = indent + "OFFSET " + " ".join(repr(float(w) * factor) for w in words[1:4])
        elif words[:1] == ["CHANNELS"]:
            for name in words[2:]:
                if name.endswith("position"):
                    position_columns.append(column)
                column += 1
        head.append(line)
    rows = [line for line in lines[motion + 3:] if line.strip()][:frames]
    body = []
    for row in rows:
        values = row.split()
        for c in position_columns:
            values[c] = repr(float(values[c]) * factor)
        body.append(" ".join(values))
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join([*head, f"Frames: {len(body)}", lines[motion + 2], *body]) + "\n")
    return out


def _run(capsys: pytest.CaptureFixture[str], *args: str | Path) -> str:
    capsys.readouterr()
    code = main([str(a) for a in args])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    return captured.out


def _without_units(document: dict[str, Any]) -> dict[str, Any]:
    for clip in document["clips"]:
        clip.pop("units"), clip.pop("units_note")
    return document


def _close(a: Any, b: Any, where: str = "") -> None:
    """The same JSON but for floats, which agree to 1e-9 (the rescaled text rounds at 1e-16)."""
    if isinstance(a, float) or isinstance(b, float):
        assert math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-12), (where, a, b)
    elif isinstance(a, dict):
        assert a.keys() == b.keys(), where
        for key in a:
            _close(a[key], b[key], f"{where}.{key}")
    elif isinstance(a, list):
        assert len(a) == len(b), where
        for k, (x, y) in enumerate(zip(a, b, strict=True)):
            _close(x, y, f"{where}[{k}]")
    else:
        assert a == b, (where, a, b)


@pytest.fixture(scope="module")
def centimetre_pipeline(mocap_takes: list[Path], tmp_path_factory: pytest.TempPathFactory
                        ) -> dict[str, Path]:
    """The excerpt as the sample take has it (cm) and in every other unit, one folder each."""
    root = tmp_path_factory.mktemp("units")
    return {unit: rescaled_bvh(mocap_takes[0], root / unit / "take.bvh",
                               LENGTH_UNITS["cm"] / LENGTH_UNITS[unit], EXCERPT)
            for unit in LENGTH_UNITS}


#: Each unit's pipeline, run once (the centimetre take's is every test's reference).
_RUNS: dict[Path, tuple[str, list[Any], dict[str, Any], str]] = {}


def _pipeline(take: Path, unit: str, capsys: pytest.CaptureFixture[str],
              caplog: pytest.LogCaptureFixture) -> tuple[str, list[Any], dict[str, Any], str]:
    """segment, detect, build and quality on ``take`` as a user runs them (``--units`` left
    at auto): their printouts (the take's folder written ``<folder>``), clips and graph."""
    if take in _RUNS:
        return _RUNS[take]
    folder = take.parent
    caplog.clear()
    segmented = _run(capsys, "segment", take, "--out", folder / "clips")
    said = [r.getMessage() for r in caplog.records if r.name == "fvvgraph.io.units"]
    assert len(said) == 1
    match = re.fullmatch(rf"{re.escape(str(take))}: units auto: standing height (\S+) file "
                         rf"units \(standing frames\) is 1.60 m in {unit}, the only unit of "
                         rf"{', '.join(LENGTH_UNITS)} giving 1.2 to 2.2 m", said[0])
    assert match is not None, said[0]
    assert math.isclose(float(match.group(1)) * LENGTH_UNITS[unit], 1.599, rel_tol=1e-3)
    clips = [load_clip(c) for c in sorted((folder / "clips").glob("*.npz"))]
    _run(capsys, "detect", take, "--out", folder / "matches.json")
    _run(capsys, "build", folder / "matches.json", "--out", folder / "graph.json")
    quality = _run(capsys, "quality", folder / "graph.json")
    graph = json.loads((folder / "graph.json").read_text())
    # the take's unit recorded where its path is, and used again by build and quality
    assert [(c["units"], c["path"]) for c in graph["clips"]] == [(unit, "take.bvh")]
    _RUNS[take] = (segmented.replace(str(folder), "<folder>"), clips, graph,
                   quality.replace(str(folder), "<folder>"))
    return _RUNS[take]


@pytest.mark.slow
@pytest.mark.parametrize("unit", [u for u in LENGTH_UNITS if u != "cm"])
def test_a_take_in_any_unit_gives_the_centimetre_take_s_clips_graph_and_quality(
        centimetre_pipeline: dict[str, Path], unit: str,
        capsys: pytest.CaptureFixture[str], caplog: pytest.LogCaptureFixture) -> None:
    cm = _pipeline(centimetre_pipeline["cm"], "cm", capsys, caplog)
    other = _pipeline(centimetre_pipeline[unit], unit, capsys, caplog)
    assert other[0] == cm[0]  # segment's summary: the same clips with the same labels
    assert len(cm[1]) > 5 and [c.name for c in other[1]] == [c.name for c in cm[1]]
    for a, b in zip(other[1], cm[1], strict=True):
        assert a.labels == b.labels and a.take_start == b.take_start
        assert (a.file_units, b.file_units) == (unit, "cm")
        assert_allclose(a.positions, b.positions, rtol=1e-12, atol=1e-12)
    _close(_without_units(json.loads(json.dumps(other[2]))),
           _without_units(json.loads(json.dumps(cm[2]))))
    assert len(cm[2]["edges"]) > 20
    assert other[3] == cm[3]  # quality's figures, as printed


def test_the_blender_rig_reads_as_metres(mocap_takes: list[Path]) -> None:
    path = mocap_takes[0].parent / "test3.bvh"
    clip = read_bvh(path)
    assert clip.file_units == "m" and clip.fps == 24.0 and clip.n_frames == 3089
    assert clip.units_note.startswith("auto: standing height 1.345 file units")
    assert_allclose(np.nanmax(clip.positions[..., 1]) - np.nanmin(clip.positions[..., 1]),
                    1.33, atol=0.05)


@pytest.mark.slow
def test_a_take_no_unit_makes_human_is_refused_at_the_command_line(
        mocap_takes: list[Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # the take shrunk to a doll 16 file units tall: 16 m, 16 cm, 1.6 cm, 41 cm, 4.9 m or 0.9 m
    take = rescaled_bvh(mocap_takes[0], tmp_path / "doll.bvh", 0.1, 600)
    for command in (["segment", take, "--out", tmp_path / "clips"],
                    ["detect", take, "--out", tmp_path / "matches.json"]):
        assert main([str(a) for a in command]) == 2
        err = capsys.readouterr().err.strip()
        head = f"fvvgraph {command[0]}: error: {take}: units: no unit makes the performer " \
               "1.2 to 2.2 m tall (standing frames "
        assert err.startswith(head), err
        for what in ("standing frames", "rest pose"):
            # the height each unit would give, from the file units measured
            match = re.search(rf"{what} (\S+) file units: (.*?)[;)]", err)
            assert match is not None, err
            height = float(match.group(1))
            assert 10 < height < 20  # the doll's 16 units, shrunk from 160 cm
            given = [part.split() for part in match.group(2).split(", ")]
            assert [u for u, _, _ in given] == list(LENGTH_UNITS)
            for u, metres, _ in given:
                assert math.isclose(float(metres), height * LENGTH_UNITS[u], rel_tol=0.01)
        assert "give the file's unit (--units" in err and "\n" not in err
    assert not (tmp_path / "clips").exists() and not (tmp_path / "matches.json").exists()
    # given once, to detect, it is recorded, and build's cut check and quality read the take
    # again in it (auto would refuse the file, as above)
    assert main(["detect", str(take), "--units", "inch", "--out",
                 str(tmp_path / "matches.json")]) == 0
    assert main(["build", str(tmp_path / "matches.json"), "--out",
                 str(tmp_path / "graph.json")]) == 0
    graph = json.loads((tmp_path / "graph.json").read_text())
    assert [(c["path"], c["units"], c["units_note"]) for c in graph["clips"]] == [
        ("doll.bvh", "inch", "given as inch")]
    assert main(["quality", str(tmp_path / "graph.json")]) == 0
    assert "at the cut (measured on the clips" in capsys.readouterr().out
