"""Every reader against bad numbers: huge integers (past C's and int64's), NaN and infinities,
negative counts and fractions put into every numeric field of every format fvvgraph reads, and
deeply nested documents. A reader may accept a value or refuse it; the only exceptions it may
raise are fvvgraph's own (an InputError names the file: exit status 2 at the command line).

The files are real: an excerpt of a sample take run through segment, detect (a matches.json of
version 1 and an on-set library's version 2), build, walk and plan in this process, and the
Pose2Sim fixture's calibrations, OpenPose JSON and capture folder. Each numeric field is
mutated where it first and last occurs (every element of a list of numbers is the same field).
"""

from __future__ import annotations

import json
import re
import shutil
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from fvvgraph.cli import main
from fvvgraph.errors import FvvGraphError

from .test_units_real import rescaled_bvh

pytestmark = [pytest.mark.network, pytest.mark.slow]

DATA = Path(__file__).parent.parent / "data" / "pose2sim"

#: What each numeric field is replaced with (text, so JSON can hold what Python cannot write).
BAD_NUMBERS = ("123456789012345678901234567890", "-123456789012345678901234567890",
               "9223372036854775808", "-1", "2.5", "NaN", "-Infinity", "1e999", "-1e999")
#: Nesting deeper than any reader should follow.
DEEP = 100_000


def _bvh_tokens(text: str) -> Iterator[tuple[int, int]]:
    """Spans of the numbers of a BVH file: every header number, the first and last frame's."""
    lines = text.splitlines(keepends=True)
    motion = next(k for k, line in enumerate(lines) if line.strip() == "MOTION")
    frames = [k for k in range(motion + 3, len(lines)) if lines[k].strip()]
    yield from _number_spans(lines, set(range(motion + 3)), {frames[0], frames[-1]})


def _number_spans(lines: list[str], every: set[int], some: set[int]) -> Iterator[tuple[int, int]]:
    """Spans of the numbers on the lines ``every``, and of the first three and the last on the
    lines ``some`` (the columns of a row of values are one field each, read alike)."""
    start = 0
    for k, line in enumerate(lines):
        if k in every or k in some:
            spans = [(start + m.start(), start + m.end()) for m in
                     re.finditer(r"(?<![\w.])-?\d+(?:\.\d*)?(?:[eE][-+]?\d+)?", line)]
            yield from spans if k in every else [*spans[:3], *spans[-1:]]
        start += len(line)


def _table_tokens(text: str, first_row: int) -> Iterator[tuple[int, int]]:
    """Numbers of a text table: every line before ``first_row``, the first and last row."""
    lines = text.splitlines(keepends=True)
    rows = [k for k in range(first_row, len(lines)) if lines[k].strip()]
    yield from _number_spans(lines, set(range(first_row)), {rows[0], rows[-1]})


def _text_mutants(text: str, spans: Iterator[tuple[int, int]]) -> Iterator[tuple[str, str]]:
    for a, b in spans:
        for bad in BAD_NUMBERS:
            bad = {"NaN": "nan", "-Infinity": "-inf"}.get(bad, bad)
            yield f"chars {a}-{b} {text[a:b]!r} -> {bad}", text[:a] + bad + text[b:]


def _json_paths(value: Any, path: tuple[Any, ...] = ()) -> Iterator[tuple[Any, ...]]:
    """Paths to the numbers of a JSON document; in a list only its first and last items."""
    if isinstance(value, bool) or value is None or isinstance(value, str):
        return
    if isinstance(value, int | float):
        yield path
    elif isinstance(value, dict):
        for key, item in value.items():
            yield from _json_paths(item, (*path, key))
    elif isinstance(value, list):
        for k in sorted({0, len(value) - 1}) if value else ():
            yield from _json_paths(value[k], (*path, k))


_MARK = "__fuzzed_number__"


def _json_mutants(text: str) -> Iterator[tuple[str, str]]:
    document = json.loads(text)
    for path in _json_paths(document):
        copy = json.loads(text)
        target = copy
        for key in path[:-1]:
            target = target[key]
        target[path[-1]] = _MARK
        dumped = json.dumps(copy)
        for bad in BAD_NUMBERS:
            yield f"{'.'.join(map(str, path))} -> {bad}", dumped.replace(f'"{_MARK}"', bad)
    for key in (k for k, v in document.items() if isinstance(v, dict | list)):
        deep = dict(document, **{key: "__deep__"})
        yield f"{key} nested {DEEP} deep", json.dumps(deep).replace(
            '"__deep__"', "[" * DEEP + "]" * DEEP)
    yield f"the document nested {DEEP} deep", "[" * DEEP + "]" * DEEP


def _toml_mutants(text: str) -> Iterator[tuple[str, str]]:
    spans = [(m.start(), m.end()) for m in
             re.finditer(r"(?<![\w.\"'])-?\d+(?:\.\d*)?(?:[eE][-+]?\d+)?(?![\w\"'])", text)]
    # every number of a short table; of a long one (cameras alike), a spread of them
    step = max(1, len(spans) // 30)
    for a, b in spans[::step]:
        for bad in BAD_NUMBERS:
            bad = {"NaN": "nan", "-Infinity": "-inf", "1e999": "inf", "-1e999": "-inf"}.get(
                bad, bad)
            yield f"chars {a}-{b} {text[a:b]!r} -> {bad}", text[:a] + bad + text[b:]
    yield f"an array nested {DEEP} deep", text + "\ndeep = " + "[" * DEEP + "]" * DEEP + "\n"


def _yaml_xml_mutants(text: str, deep: str) -> Iterator[tuple[str, str]]:
    spans = [(m.start(), m.end()) for m in
             re.finditer(r"(?<![\w.])-?\d+(?:\.\d*)?(?:[eE][-+]?\d+)?(?![\w])", text)]
    # a spread of them (a camera's matrices repeat for every camera; YAML reads slowly)
    step = max(1, len(spans) // 16)
    for a, b in spans[::step]:
        for bad in BAD_NUMBERS:
            yield f"chars {a}-{b} {text[a:b]!r} -> {bad}", text[:a] + bad + text[b:]
    yield f"nested {DEEP // 100} deep", deep


def _npz_mutants(path: Path) -> Iterator[tuple[str, dict[str, np.ndarray]]]:
    """A clip .npz with each number of its meta JSON mutated, and its arrays made non-finite."""
    with np.load(path, allow_pickle=False) as data:
        arrays = {k: data[k] for k in data.files}
    meta = str(arrays["meta"])
    for what, text in _json_mutants(meta):
        yield f"meta {what}", {**arrays, "meta": np.array(text)}
    for key in ("positions", "confidence"):
        for bad in (np.nan, np.inf, -np.inf):
            array = arrays[key].copy()
            array.flat[0] = bad
            yield f"{key}[0] -> {bad}", {**arrays, key: array}


@pytest.fixture(scope="module")
def inputs(mocap_takes: list[Path], tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """One real file of every kind fvvgraph reads."""
    root = tmp_path_factory.mktemp("fuzz")
    take = rescaled_bvh(mocap_takes[0], root / "take.bvh", 1.0, 900)

    def run(*args: Any) -> None:
        assert main([str(a) for a in args]) == 0

    from fvvgraph.io import read_bvh, write_trc

    # the take's first 2 s for the mocap readers' own mutants (each read in full)
    short = rescaled_bvh(mocap_takes[0], root / "short" / "take.bvh", 1.0, 60)
    write_trc(root / "short" / "take.trc", read_bvh(short), units="mm")
    run("segment", take, "--out", root / "clips")
    run("detect", take, "--out", root / "matches.json")
    run("detect", take, "--library", root / "library", "--threshold", "40mm",
        "--out", root / "library.json")
    run("build", root / "matches.json", "--out", root / "graph.json")
    run("walk", root / "graph.json", "--random", "120", "--out", root / "walk.json")
    run("plan", root / "graph.json", "--labels", "take", "--out", root / "plan")
    (root / "labels.toml").write_text('[clips]\ntake = ["walk", "idle"]\n\n[patterns]\n'
                                      '"take*" = ["long"]\n')
    capture = root / "capture"
    for cam in ("cam1_json", "cam3_json"):
        shutil.copytree(DATA / cam, capture / "keypoints" / cam)
    shutil.copy(DATA / "Calib_qualisys.toml", capture / "calibration.toml")
    (capture / "capture.toml").write_text('fps = 60\nlayout = "BODY_25B"\n')
    return {"root": root, "take": short, "capture": capture}


def _readers(inputs: dict[str, Path]) -> dict[str, tuple[Path, Callable[[Path], Any]]]:
    """Each format: the file to mutate and how fvvgraph reads it (a copy in the same place)."""
    from fvvgraph.clip import load_clip
    from fvvgraph.graph.io import read_graph, read_walk
    from fvvgraph.graph.planning.files import read_plan
    from fvvgraph.io import (
        open_capture,
        read_bvh,
        read_calibration,
        read_matches,
        read_openpose_camera,
        read_trc,
    )
    from fvvgraph.labels import read_labels

    root, capture = inputs["root"], inputs["capture"]
    graph = read_graph(root / "graph.json")
    clip = sorted((root / "clips").glob("*.npz"))[0]

    def capture_take(path: Path) -> Any:
        opened = open_capture(path.parent.parent.parent if path.suffix == ".json"
                              else path.parent)
        return [opened.read_take(t) for t in opened.take_names]

    return {
        "bvh": (inputs["take"], read_bvh),
        "trc": (inputs["take"].with_suffix(".trc"), read_trc),
        "clip.npz": (clip, load_clip),
        "matches.json v1": (root / "matches.json", read_matches),
        "matches.json v2": (root / "library.json", read_matches),
        "graph.json": (root / "graph.json", read_graph),
        "walk.json": (root / "walk.json", lambda p: read_walk(p, graph)),
        "plan.json": (root / "plan" / "plan.json", read_plan),
        "labels.toml": (root / "labels.toml", read_labels),
        "calibration.toml": (capture / "calibration.toml", read_calibration),
        "calibration.xml": (DATA / "calibration.xml", read_calibration),
        "intri.yml": (DATA / "intri.yml", read_calibration),
        "extri.yml": (DATA / "extri.yml", read_calibration),
        "openpose.json": (capture / "keypoints" / "cam1_json" / "cam01.0036.json",
                          lambda p: read_openpose_camera(p.parent)),
        "capture.toml": (capture / "capture.toml", capture_take),
        "capture keypoints": (capture / "keypoints" / "cam3_json" / "cam03.0037.json",
                              capture_take),
    }


FORMATS = ["bvh", "trc", "clip.npz", "matches.json v1", "matches.json v2", "graph.json",
           "walk.json", "plan.json", "labels.toml", "calibration.toml", "calibration.xml",
           "intri.yml", "extri.yml", "openpose.json", "capture.toml", "capture keypoints"]


def _mutants(kind: str, path: Path) -> Iterator[tuple[str, Any]]:
    if kind == "clip.npz":
        yield from _npz_mutants(path)
        return
    text = path.read_text()
    if kind == "bvh":
        yield from _text_mutants(text, _bvh_tokens(text))
    elif kind == "trc":
        yield from _text_mutants(text, _table_tokens(text, 5))
    elif kind.endswith(".toml"):
        yield from _toml_mutants(text)
    elif kind.endswith(".yml"):
        yield from _yaml_xml_mutants(text, "%YAML:1.0\n---\nnames: " + "[" * (DEEP // 100)
                                     + "]" * (DEEP // 100) + "\n")
    elif kind.endswith(".xml"):
        yield from _yaml_xml_mutants(
            text, '<?xml version="1.0"?>\n<opencv_storage>' + "<a>" * (DEEP // 100)
            + "</a>" * (DEEP // 100) + "</opencv_storage>\n")
    else:
        yield from _json_mutants(text)


@pytest.mark.parametrize("kind", FORMATS)
def test_bad_numbers_raise_only_fvvgraph_s_errors(inputs: dict[str, Path], kind: str,
                                                  tmp_path: Path) -> None:
    path, read = _readers(inputs)[kind]
    original = path.read_bytes()
    read(path)  # the file as it is reads
    tried = refused = 0
    if path.is_relative_to(DATA):  # the committed fixture stays as it is: mutate a copy
        for partner in DATA.glob(f"*{path.suffix}"):  # EasyMocap's intri/extri read together
            shutil.copy(partner, tmp_path / partner.name)
        path = tmp_path / path.name
    try:
        for what, mutant in _mutants(kind, path):
            if isinstance(mutant, dict):
                with open(path, "wb") as fh:
                    np.savez(fh, **mutant)
            else:
                path.write_text(mutant)
            tried += 1
            try:
                read(path)
            except FvvGraphError as exc:
                refused += 1
                assert str(path.name) in str(exc) or str(path.parent.name) in str(exc), (
                    f"{kind}: {what}: the error does not name the file: {exc}")
            except Exception as exc:
                pytest.fail(f"{kind}: {what}: {type(exc).__name__}: {exc}"[:600])
    finally:
        path.write_bytes(original)
    assert tried >= 1 and refused >= 1, (tried, refused)
