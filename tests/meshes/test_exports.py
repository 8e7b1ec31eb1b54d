"""Exports with the meshes: the USD library and walks (validated), the flipbook GLB (the Khronos
validator, Blender 4.2)."""

from __future__ import annotations

import json
import os
import shutil
import struct
import subprocess
from pathlib import Path

import numpy as np
import pytest

from fvvgraph.cli import main
from fvvgraph.clip import Clip
from fvvgraph.graph.meshes import bind_meshes
from fvvgraph.graph.model import MotionGraph
from fvvgraph.graph.walk import Walk
from fvvgraph.io.meshseq import read_mesh

pytestmark = pytest.mark.network

#: The Khronos glTF validator, installed with ``npm install gltf-validator`` in this folder
#: (outside the repository); FVVGRAPH_GLTF_VALIDATOR names another.
VALIDATOR = Path(os.environ.get("FVVGRAPH_GLTF_VALIDATOR",
                                Path.home() / ".cache/fvvgraph-tools/gltf-validator"))
BPY_PYTHON = Path(os.environ.get("FVVGRAPH_BPY_PYTHON",
                                 Path(__file__).resolve().parents[2] / ".bpy-venv/bin/python"))

_VALIDATE = """
const fs = require('fs');
const validator = require(process.argv[2] + '/node_modules/gltf-validator');
const data = new Uint8Array(fs.readFileSync(process.argv[3]));
validator.validateBytes(data, {maxIssues: 100}).then(
    (report) => console.log(JSON.stringify(report.issues)),
    (error) => { console.error(error); process.exit(1); });
"""


def _walk(graph: MotionGraph) -> Walk:
    from fvvgraph.graph.walk import random_walk

    return random_walk(graph, 200, rng=5)


def _glb_json(path: Path) -> dict:  # type: ignore[type-arg]
    data = path.read_bytes()
    length = struct.unpack_from("<I", data, 12)[0]
    return json.loads(data[20:20 + length])


@pytest.fixture(scope="module")
def glb(graph_files: Path, meshes: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("glb") / "meshes.glb"
    assert main(["export", "gltf", str(graph_files), "--meshes", str(meshes), "--out",
                 str(out)]) == 0
    return out


def test_usd_library_and_walk_carry_the_meshes(graph: MotionGraph, clips: dict[str, Clip],
                                               meshes: Path, tmp_path: Path) -> None:
    from pxr import Usd, UsdGeom

    from fvvgraph.export._usd_common import validate_stage
    from fvvgraph.export.usd_library import write_usd_library
    from fvvgraph.graph.frames import walk_frames

    walk = _walk(graph)
    lib = write_usd_library(tmp_path / "lib", graph, clips, walks={"w": walk}, meshes=meshes)
    for path in [lib.walks["w"], lib.flat["w"], *lib.meshes.values()]:
        assert validate_stage(path) == [], path
    stage = Usd.Stage.Open(str(lib.flat["w"]))
    fvv = UsdGeom.Mesh(stage.GetPrimAtPath("/Character/FVV"))
    frames = walk_frames(graph, walk, clips)
    counts = set()
    for t in range(0, len(frames), 11):
        clip = graph.clips[int(frames.clip[t])].name
        expected = read_mesh(bind_meshes(graph, meshes, clips).path(clip, int(frames.frame[t])))
        points = np.array(fvv.GetPointsAttr().Get(t))
        np.testing.assert_array_equal(points, expected.vertices)
        colour = np.array(UsdGeom.PrimvarsAPI(fvv).GetPrimvar("displayColor").Get(t))
        np.testing.assert_allclose(colour * 255, expected.colours, atol=1e-3)
        counts.add(len(points))
    assert len(counts) > 1  # a new topology every frame


def test_glb_has_a_flipbook_per_segment(glb: Path, graph: MotionGraph) -> None:
    doc = _glb_json(glb)
    extras = doc["nodes"][0]["extras"]["fvvgraph"]
    assert extras["format"] == "fvvgraph.gltf_meshes"
    assert len(extras["segments"]) == graph.nx.number_of_nodes()
    for seg in extras["segments"]:
        d = graph.nx.nodes[seg["node"]]
        assert seg["frames"] == d["stop"] - d["start"]
        node = doc["nodes"][seg["gltf_node"]]
        assert len(node["children"]) == seg["frames"]
        anim = doc["animations"][seg["animation"]]
        assert {c["target"]["node"] for c in anim["channels"]} == set(node["children"])
        # frame k is shown from k / fps on, for one frame
        k = 3
        sampler = anim["samplers"][anim["channels"][k]["sampler"]]
        assert sampler["interpolation"] == "STEP"
        times = doc["accessors"][sampler["input"]]
        assert times["min"] == [0.0] and times["max"][0] == pytest.approx((k + 1) / 30.0)


@pytest.mark.skipif(shutil.which("node") is None
                    or not (VALIDATOR / "node_modules" / "gltf-validator").is_dir(),
                    reason="the Khronos glTF validator is not installed: `npm install "
                           f"gltf-validator` in {VALIDATOR} (or set FVVGRAPH_GLTF_VALIDATOR)")
def test_the_khronos_validator_finds_no_error(glb: Path, tmp_path: Path) -> None:
    script = tmp_path / "validate.js"
    script.write_text(_VALIDATE)
    done = subprocess.run(["node", str(script), str(VALIDATOR), str(glb)], capture_output=True,
                          text=True, timeout=600, check=False)
    assert done.returncode == 0, done.stderr
    issues = json.loads(done.stdout)
    assert issues["numErrors"] == 0 and issues["numWarnings"] == 0, issues["messages"]


_BLENDER = """
import json, os, sys
import bpy
path = sys.argv[sys.argv.index("--") + 1]
bpy.ops.wm.read_factory_settings(use_empty=True)
if path.endswith(".glb"):
    bpy.ops.import_scene.gltf(filepath=path)
else:
    bpy.ops.wm.usd_import(filepath=path)
children = {o.name: len([c for c in o.children if c.type == "MESH"])
            for o in bpy.data.objects if o.name.startswith("segment ")}
meshes = [o for o in bpy.data.objects if o.type == "MESH"]
counts = {}
for o in meshes:
    if o.data.name not in counts:
        counts[o.data.name] = len(o.data.polygons)
print("RESULT" + json.dumps({"segments": children, "actions": len(bpy.data.actions),
                             "meshes": len(meshes), "polygons": sorted(counts.values())[:3],
                             "frame_end": bpy.context.scene.frame_end}))
sys.stdout.flush()
os._exit(0)  # bpy 4.2 as a module can crash tearing down after a glTF import
"""


def _blender(path: Path, tmp_path: Path) -> dict:  # type: ignore[type-arg]
    if not BPY_PYTHON.exists():  # a failure with the way out, never a silent skip
        pytest.fail(f"no Blender Python at {BPY_PYTHON}: run `make bpy` (or set "
                    "FVVGRAPH_BPY_PYTHON), or deselect with -m 'not blender'")
    script = tmp_path / "count.py"
    script.write_text(_BLENDER)
    done = subprocess.run([str(BPY_PYTHON), str(script), "--", str(path)], capture_output=True,
                          text=True, check=False, timeout=900)
    assert done.returncode == 0, done.stderr[-2000:]
    line = next(x for x in done.stdout.splitlines() if x.startswith("RESULT"))
    return json.loads(line[len("RESULT"):])  # type: ignore[no-any-return]


@pytest.mark.blender
def test_blender_imports_the_glb_with_every_segments_frames(glb: Path, graph: MotionGraph,
                                                            tmp_path: Path) -> None:
    got = _blender(glb, tmp_path)
    expected = {f"segment {n}": d["stop"] - d["start"] for n, d in graph.nx.nodes(data=True)}
    assert got["segments"] == expected
    assert got["meshes"] == sum(expected.values())
    assert got["actions"] >= len(expected)


@pytest.mark.blender
def test_blender_imports_the_usd_walk_with_the_meshes(graph: MotionGraph,
                                                      clips: dict[str, Clip], meshes: Path,
                                                      tmp_path: Path) -> None:
    from fvvgraph.export.usd_library import write_usd_library

    lib = write_usd_library(tmp_path / "lib", graph, clips, walks={"w": _walk(graph)},
                            meshes=meshes)
    got = _blender(lib.flat["w"], tmp_path)
    assert got["meshes"] >= 1 and got["polygons"][0] > 1000
    assert got["frame_end"] >= 199
