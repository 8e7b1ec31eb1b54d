"""``import fvvgraph`` stays light: no GL, ONNX, USD, plotting or cluster libraries until needed."""

from __future__ import annotations

import subprocess
import sys

HEAVY = ("moderngl", "moderngl_window", "onnxruntime", "pxr", "matplotlib", "dask", "av",
         "imageio", "pygltflib")


def test_public_names_resolve_without_heavy_imports() -> None:
    code = f"""
import sys, importlib
import fvvgraph
for package in ("fvvgraph", "fvvgraph.detector", "fvvgraph.graph"):
    module = importlib.import_module(package)
    for name in module.__all__:
        getattr(module, name)
heavy = [m for m in {HEAVY!r} if m in sys.modules]
print(",".join(heavy))
"""
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            check=True)
    assert result.stdout.strip() == "", f"imported at once: {result.stdout.strip()}"


def test_the_command_line_lists_every_command() -> None:
    from fvvgraph.cli import COMMANDS, build_parser

    parser = build_parser()
    actions = [a for a in parser._actions if a.dest == "command"]
    assert sorted(actions[0].choices) == sorted(COMMANDS)
