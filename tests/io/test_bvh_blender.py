"""The BVH reader's leniency against Blender's: each variant of one file that
tests/io/test_bvh.py reads leniently, imported by Blender 4.2 (``bpy.ops.import_anim.bvh``),
gives as many frames there as here."""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path

import pytest

from fvvgraph.io.bvh import read_bvh

from .test_bvh import LENIENT, TINY

pytestmark = [pytest.mark.blender, pytest.mark.slow]

#: Blender's Python module (bpy 4.2) in a venv of its own (``make bpy``); FVVGRAPH_BPY_PYTHON
#: names it.
BPY_PYTHON = Path(os.environ.get("FVVGRAPH_BPY_PYTHON",
                                 Path(__file__).resolve().parents[2] / ".bpy-venv/bin/python"))

_SCRIPT = """
import json, sys
import bpy
counts = {}
for path in sys.argv[sys.argv.index("--") + 1:]:
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.import_anim.bvh(filepath=path)
    action = bpy.context.selected_objects[0].animation_data.action
    counts[path] = max(len(curve.keyframe_points) for curve in action.fcurves)
print("RESULT" + json.dumps(counts))
"""


def test_blender_reads_as_many_frames_as_fvvgraph(tmp_path: Path) -> None:
    if not BPY_PYTHON.exists():  # a failure with the way out, never a silent skip
        pytest.fail(f"no Blender Python at {BPY_PYTHON}: run `make bpy` (or set "
                    "FVVGRAPH_BPY_PYTHON), or deselect with -m 'not blender'")
    paths = []
    for variant, (edit, _) in LENIENT.items():
        path = tmp_path / f"{variant}.bvh"
        path.write_bytes(edit(TINY).encode())
        paths.append(path)
    script = tmp_path / "count.py"
    script.write_text(_SCRIPT)
    done = subprocess.run([str(BPY_PYTHON), str(script), "--", *map(str, paths)],
                          capture_output=True, text=True, check=False, timeout=600)
    assert done.returncode == 0, done.stderr
    line = next(x for x in done.stdout.splitlines() if x.startswith("RESULT"))
    blender = json.loads(line[len("RESULT"):])
    ours = {str(p): read_bvh(p, units="cm").n_frames for p in paths}
    assert blender == ours
