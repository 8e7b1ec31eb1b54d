"""The C kernels' constants (fvvgraph/_c/constants.h) are the Python side's, double for double."""

from __future__ import annotations

import re
from pathlib import Path

from fvvgraph.canonical_math import _COS, _DEG, _SIN
from fvvgraph.detector.matching.canonical import DEGENERATE_RATIO
from fvvgraph.detector.matching.engine.screen_layout import PRUNED, SCREEN_CHUNK

HEADER = Path(__file__).resolve().parents[1] / "fvvgraph" / "_c" / "constants.h"


def _defined(text: str, name: str) -> str:
    found = re.search(rf"^#define {name} (\S+)$", text, re.MULTILINE)
    assert found is not None, f"{HEADER.name}: no #define {name}"
    return found.group(1)


def _array(text: str, name: str) -> list[float]:
    found = re.search(rf"static const double {name}\[\] = \{{([^}}]*)\}};", text)
    assert found is not None, f"{HEADER.name}: no array {name}"
    return [float(v) for v in found.group(1).split(",")]


def test_the_c_constants_are_the_python_ones() -> None:
    text = HEADER.read_text(encoding="utf-8")
    assert int(_defined(text, "FVV_CHUNK")) == SCREEN_CHUNK
    assert float(_defined(text, "FVV_PRUNED")) == PRUNED
    assert float(_defined(text, "FVV_DEGENERATE_RATIO")) == DEGENERATE_RATIO
    assert int(_defined(text, "FVV_SERIES")) == len(_COS) == len(_SIN)
    assert _array(text, "FVV_COS") == list(_COS)
    assert _array(text, "FVV_SIN") == list(_SIN)
    found = re.search(r"static const double FVV_DEG = (\S+);", text)
    assert found is not None and float(found.group(1)) == _DEG
