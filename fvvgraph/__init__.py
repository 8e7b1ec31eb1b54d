"""fvvgraph: motion graphs for free-viewpoint video characters, built from skeletons.

The public API is imported lazily, so ``import fvvgraph`` is fast and needs no GL driver,
onnxruntime or USD. Beneath everything: :mod:`fvvgraph.skeleton`, :mod:`fvvgraph.clip` and
:mod:`fvvgraph.cameras` (the camera model), and :mod:`fvvgraph.io` (the file formats). Stages
(each a subpackage, in pipeline order): :mod:`fvvgraph.detector` (2D pose, triangulation,
matching), :mod:`fvvgraph.graph` (motion graph), :mod:`fvvgraph.player` (moderngl player),
:mod:`fvvgraph.export` (USD, glTF, Godot); then :mod:`fvvgraph.studio` (a virtual capture
studio) and :mod:`fvvgraph.evaluation` (the paper's evaluation, which drives the studio).
"""

from __future__ import annotations

import importlib
from typing import Any

__version__ = "0.1.0"

# name -> module that defines it
_LAZY = {
    "Clip": "fvvgraph.clip",
    "load_clip": "fvvgraph.clip",
    "save_clip": "fvvgraph.clip",
    "SkeletonLayout": "fvvgraph.skeleton",
    "BODY_25": "fvvgraph.skeleton",
    "BODY_25B": "fvvgraph.skeleton",
    "COCO_17": "fvvgraph.skeleton",
    "HALPE_26": "fvvgraph.skeleton",
    "get_layout": "fvvgraph.skeleton",
    "FvvGraphError": "fvvgraph.errors",
    "InputError": "fvvgraph.errors",
    "GraphError": "fvvgraph.errors",
    "NoPathError": "fvvgraph.errors",
}
_SUBPACKAGES = ("io", "detector", "graph", "player", "export", "studio", "evaluation",
                "cameras", "conventions", "errors")

__all__ = ["__version__", *sorted(_LAZY), *_SUBPACKAGES]


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    if name in _SUBPACKAGES:
        return importlib.import_module(f"fvvgraph.{name}")
    raise AttributeError(f"module 'fvvgraph' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(__all__)
