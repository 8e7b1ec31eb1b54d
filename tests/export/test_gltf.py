"""GLB export, reloaded with libraries other than the writer: pygltflib and trimesh."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pygltflib
import pytest
import trimesh
from scipy.spatial.transform import Rotation

from fvvgraph.clip import Clip
from fvvgraph.errors import InputError
from fvvgraph.export.gltf import write_glb
from fvvgraph.export.rig import make_rig
from fvvgraph.graph.frames import walk_frames
from fvvgraph.graph.model import MotionGraph
from fvvgraph.graph.walk import Walk

_TYPES = {"SCALAR": 1, "VEC3": 3, "VEC4": 4, "MAT4": 16}
_DTYPES = {5126: "<f4", 5123: "<u2", 5125: "<u4"}


def _accessor(gltf: pygltflib.GLTF2, index: int) -> np.ndarray:
    acc = gltf.accessors[index]
    view = gltf.bufferViews[acc.bufferView]
    blob = gltf.binary_blob()
    n = _TYPES[acc.type]
    data = np.frombuffer(blob, dtype=_DTYPES[acc.componentType], count=acc.count * n,
                         offset=view.byteOffset + (acc.byteOffset or 0))
    return data.reshape(acc.count, n) if n > 1 else data


def _world_joints(gltf: pygltflib.GLTF2, animation: pygltflib.Animation) -> dict[str, np.ndarray]:
    """World positions of every joint node over the animation's keys (our own FK)."""
    values: dict[tuple[int, str], np.ndarray] = {}
    for ch in animation.channels:
        values[(ch.target.node, ch.target.path)] = _accessor(
            gltf, animation.samplers[ch.sampler].output)
    out: dict[str, np.ndarray] = {}

    def visit(node: int, R: Rotation | None, p: np.ndarray | None) -> None:
        n = gltf.nodes[node]
        t = values.get((node, "translation"), np.array([n.translation or [0, 0, 0]]))
        q = values.get((node, "rotation"), np.array([n.rotation or [0, 0, 0, 1]]))
        local = Rotation.from_quat(q.astype(np.float64))
        world_p = t.astype(np.float64) if R is None else p + R.apply(t.astype(np.float64))
        world_R = local if R is None else R * local
        out[n.name] = world_p
        for c in n.children or []:
            visit(c, world_R, world_p)

    for root in gltf.nodes[0].children:
        if gltf.nodes[root].mesh is None:
            visit(root, None, None)
    return out


@pytest.fixture(scope="module")
def glb(graph: MotionGraph, graph_clips: dict[str, Clip], walk: Walk,
        tmp_path_factory: pytest.TempPathFactory) -> Path:
    frames = walk_frames(graph, walk, graph_clips)
    walk_clip = Clip(frames.blended(), np.ones(frames.positions.shape[:2]), frames.fps, "demo",
                     graph_clips["walk_a"].layout)
    return write_glb(tmp_path_factory.mktemp("glb") / "graph.glb", list(graph_clips.values()),
                     graph=graph, walks={"demo": walk_clip})


def test_pygltflib_reads_animations_durations_and_joints(glb: Path, graph: MotionGraph,
                                                         graph_clips: dict[str, Clip]) -> None:
    gltf = pygltflib.GLTF2().load(str(glb))
    names = [a.name for a in gltf.animations]
    assert names == ["walk_a", "walk_b", "walk_demo"]
    for animation, frames in zip(gltf.animations, (150, 120, 410), strict=True):
        times = _accessor(gltf, animation.samplers[0].input)
        assert times.shape == (frames,)
        assert times.max() == pytest.approx((frames - 1) / 30.0)
        assert len(animation.channels) == 2 * 22
    assert len(gltf.skins[0].joints) == 22
    extras = gltf.nodes[0].extras["fvvgraph"]
    assert (extras["format"], extras["version"]) == ("fvvgraph.gltf", 1)
    assert len(extras["graph"]["nodes"]) == graph.nx.number_of_nodes()
    assert len(extras["graph"]["transitions"]) == graph.nx.number_of_edges()
    weights = _accessor(gltf, gltf.meshes[0].primitives[0].attributes.WEIGHTS_0)
    assert (weights[:, 0] == 1).all() and (weights[:, 1:] == 0).all()


def test_animation_keys_reproduce_the_clip_joints(glb: Path, graph_clips: dict[str, Clip]) -> None:
    gltf = pygltflib.GLTF2().load(str(glb))
    clip = graph_clips["walk_b"]
    world = _world_joints(gltf, gltf.animations[1])
    rig = make_rig(list(graph_clips.values()))
    for k, name in enumerate(rig.joint_names):
        expected = clip.positions[:, rig.order[k]]
        assert np.abs(world[name] - expected).max() < 1e-5, name


def test_trimesh_loads_the_scene(glb: Path) -> None:
    scene = trimesh.load(glb)
    assert isinstance(scene, trimesh.Scene)
    (mesh,) = scene.geometry.values()
    gltf = pygltflib.GLTF2().load(str(glb))
    assert len(mesh.vertices) == gltf.accessors[
        gltf.meshes[0].primitives[0].attributes.POSITION].count
    assert {"Character", "Hips", "LeftToe", "Proxy"} <= set(scene.graph.nodes)


def test_bad_outputs(graph_clips: dict[str, Clip], tmp_path: Path) -> None:
    with pytest.raises(InputError, match=r"expected a \.glb file"):
        write_glb(tmp_path / "x.gltf", list(graph_clips.values()))
    with pytest.raises(InputError, match="nothing to export"):
        write_glb(tmp_path / "x.glb", [])
    blocker = tmp_path / "file"
    blocker.write_text("")
    with pytest.raises(InputError, match="file"):
        write_glb(blocker / "x.glb", list(graph_clips.values()))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file"]
