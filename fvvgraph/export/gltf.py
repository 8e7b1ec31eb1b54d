"""GLB export for game engines: skeleton, skinned capsule proxy, one animation per clip, the graph.

The file (glTF 2.0 binary, metres, Y up, as glTF itself defines) holds:

``nodes[0]`` ``"Character"``
    The scene root. Its ``extras.fvvgraph`` is the graph and how to read the file::

        {"format": "fvvgraph.gltf", "version": 1, "units": "metres, Y up, seconds",
         "layout": "BODY_25", "joints": [joint names, skin order],
         "animations": [{"name", "clip", "frames", "fps", "kind": "clip" | "walk"}],
         "graph": {"clips": [...], "nodes": [...], "transitions": [...]} | null}

    (``graph`` as :func:`fvvgraph.export._graph_doc.graph_document` describes it; the graph JSON
    stays the authoritative file — this is a copy for engines that only see the GLB.)
joint nodes
    One per joint, parent before child, children of ``Character``; rest ``translation`` is the
    rest offset, rest rotation the identity (see :mod:`fvvgraph.export.rig`).
``"Proxy"`` mesh node
    Capsules per bone, ``skin 0``; attributes ``POSITION``, ``NORMAL``, ``JOINTS_0`` (one joint
    per vertex), ``WEIGHTS_0`` ``(1, 0, 0, 0)``; the skin's ``inverseBindMatrices`` undo the rest
    translations.
animations
    One per clip (named after the clip, made engine-safe), then one per walk: for every joint a
    ``translation`` and a ``rotation`` channel (LINEAR), keys at ``frame / fps`` seconds from 0, so
    an animation lasts ``(F - 1) / fps`` seconds.
"""

from __future__ import annotations

import os
import struct
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from fvvgraph.clip import Clip
from fvvgraph.errors import InputError, input_error
from fvvgraph.export.proxy import proxy_mesh
from fvvgraph.export.rig import Rig, make_rig, solve_pose

__all__ = ["GLTF_FORMAT", "GLTF_VERSION", "write_glb"]

GLTF_FORMAT = "fvvgraph.gltf"
GLTF_VERSION = 1

_FLOAT, _UBYTE, _USHORT, _UINT = 5126, 5121, 5123, 5125
_ARRAY_BUFFER, _ELEMENT_ARRAY_BUFFER = 34962, 34963


class _Buffer:
    """Accumulates binary data and the bufferViews/accessors describing it."""

    def __init__(self) -> None:
        self.data = bytearray()
        self.views: list[dict[str, Any]] = []
        self.accessors: list[dict[str, Any]] = []

    def add(self, array: np.ndarray, kind: str, component: int, *, target: int | None = None,
            minmax: bool = False, normalized: bool = False) -> int:
        dtype = {_FLOAT: "<f4", _UBYTE: "u1", _USHORT: "<u2", _UINT: "<u4"}[component]
        arr = np.ascontiguousarray(array, dtype=dtype)
        while len(self.data) % 4:
            self.data.append(0)
        view: dict[str, Any] = {"buffer": 0, "byteOffset": len(self.data),
                                "byteLength": arr.nbytes}
        if target is not None:
            view["target"] = target
        self.data.extend(arr.tobytes())
        self.views.append(view)
        count = arr.shape[0]
        accessor: dict[str, Any] = {"bufferView": len(self.views) - 1, "componentType": component,
                                    "count": int(count), "type": kind}
        if normalized:
            accessor["normalized"] = True
        if minmax:
            flat = arr.reshape(count, -1)
            accessor["min"] = [float(v) for v in flat.min(axis=0)]
            accessor["max"] = [float(v) for v in flat.max(axis=0)]
        self.accessors.append(accessor)
        return len(self.accessors) - 1


def _animation(buf: _Buffer, name: str, rig: Rig, clip: Clip, joint_nodes: list[int]
               ) -> dict[str, Any]:
    pose = solve_pose(rig, clip.positions)
    times = np.arange(clip.n_frames, dtype=np.float64) / clip.fps
    t_acc = buf.add(times.astype(np.float32), "SCALAR", _FLOAT, minmax=True)
    samplers: list[dict[str, Any]] = []
    channels: list[dict[str, Any]] = []
    for k, node in enumerate(joint_nodes):
        for path, values, kind in (("translation", pose.translations[:, k], "VEC3"),
                                   ("rotation", pose.rotations[:, k], "VEC4")):
            out = buf.add(values.astype(np.float32), kind, _FLOAT)
            samplers.append({"input": t_acc, "output": out, "interpolation": "LINEAR"})
            channels.append({"sampler": len(samplers) - 1, "target": {"node": node, "path": path}})
    return {"name": name, "samplers": samplers, "channels": channels}


def _document(rig: Rig, clips: Sequence[Clip], walks: Mapping[str, Clip], proxy: bool,
              graph_doc: Mapping[str, Any] | None) -> tuple[dict[str, Any], bytes]:
    from fvvgraph.export._graph_doc import engine_names

    buf = _Buffer()
    nodes: list[dict[str, Any]] = [{"name": "Character", "children": []}]
    joint_nodes: list[int] = []
    offsets = rig.rest_offsets
    for k, name in enumerate(rig.joint_names):
        node: dict[str, Any] = {"name": name, "translation": [float(v) for v in offsets[k]]}
        nodes.append(node)
        joint_nodes.append(len(nodes) - 1)
        parent = int(rig.parents[k])
        owner = nodes[0] if parent < 0 else nodes[joint_nodes[parent]]
        owner.setdefault("children", []).append(len(nodes) - 1)
    inverse_bind = np.broadcast_to(np.eye(4), (rig.n_joints, 4, 4)).copy()
    inverse_bind[:, :3, 3] = -rig.rest_positions
    # glTF matrices are column-major: transpose before flattening the row-major numpy matrices
    ibm = buf.add(np.swapaxes(inverse_bind, 1, 2).reshape(rig.n_joints, 16), "MAT4", _FLOAT)
    skins = [{"name": "Skeleton", "joints": joint_nodes, "inverseBindMatrices": ibm,
              "skeleton": joint_nodes[0]}]
    meshes: list[dict[str, Any]] = []
    if proxy:
        mesh = proxy_mesh(rig)
        n = len(mesh.vertices)
        joints4 = np.zeros((n, 4), dtype=np.uint16)
        joints4[:, 0] = mesh.joints
        weights4 = np.zeros((n, 4), dtype=np.float32)
        weights4[:, 0] = 1.0
        attrs = {
            "POSITION": buf.add(mesh.vertices.astype(np.float32), "VEC3", _FLOAT,
                                target=_ARRAY_BUFFER, minmax=True),
            "NORMAL": buf.add(mesh.normals.astype(np.float32), "VEC3", _FLOAT,
                              target=_ARRAY_BUFFER),
            "JOINTS_0": buf.add(joints4, "VEC4", _USHORT, target=_ARRAY_BUFFER),
            "WEIGHTS_0": buf.add(weights4, "VEC4", _FLOAT, target=_ARRAY_BUFFER),
        }
        indices = buf.add(mesh.faces.reshape(-1).astype(np.uint32), "SCALAR", _UINT,
                          target=_ELEMENT_ARRAY_BUFFER)
        meshes.append({"name": "Proxy", "primitives": [
            {"attributes": attrs, "indices": indices, "mode": 4}]})
        nodes.append({"name": "Proxy", "mesh": 0, "skin": 0})
        nodes[0]["children"].append(len(nodes) - 1)

    names = engine_names([c.name for c in clips] + [f"walk_{w}" for w in walks])
    animations, listing = [], []
    for clip, kind, key in [(c, "clip", c.name) for c in clips] + [
            (c, "walk", f"walk_{w}") for w, c in walks.items()]:
        animations.append(_animation(buf, names[key], rig, clip, joint_nodes))
        listing.append({"name": names[key], "clip": clip.name, "frames": clip.n_frames,
                        "fps": clip.fps, "kind": kind})
    from fvvgraph import __version__

    nodes[0]["extras"] = {"fvvgraph": {
        "format": GLTF_FORMAT, "version": GLTF_VERSION, "units": "metres, Y up, seconds",
        "layout": rig.layout.name, "joints": list(rig.joint_names), "animations": listing,
        "graph": None if graph_doc is None else dict(graph_doc)}}
    while len(buf.data) % 4:
        buf.data.append(0)
    doc: dict[str, Any] = {
        "asset": {"version": "2.0", "generator": f"fvvgraph {__version__}"},
        "scene": 0, "scenes": [{"name": "fvvgraph", "nodes": [0]}], "nodes": nodes,
        "skins": skins, "buffers": [{"byteLength": len(buf.data)}], "bufferViews": buf.views,
        "accessors": buf.accessors,
    }
    if meshes:
        doc["meshes"] = meshes
    if animations:
        doc["animations"] = animations
    return doc, bytes(buf.data)


def _glb_bytes(doc: Mapping[str, Any], blob: bytes) -> bytes:
    import json

    text = json.dumps(doc, separators=(",", ":"), allow_nan=False).encode("utf-8")
    text += b" " * (-len(text) % 4)
    total = 12 + 8 + len(text) + 8 + len(blob)
    return (struct.pack("<4sII", b"glTF", 2, total) + struct.pack("<I4s", len(text), b"JSON")
            + text + struct.pack("<I4s", len(blob), b"BIN\x00") + blob)


def write_glb(path: str | os.PathLike[str], clips: Sequence[Clip], *,
              graph: Any = None, walks: Mapping[str, Clip] | None = None, rig: Rig | None = None,
              proxy: bool = True) -> Path:
    """Write a GLB with the clips' skeleton, proxy, one animation per clip and the graph.

    Parameters
    ----------
    path : path-like
        Output ``.glb``; written atomically (an unwritable place raises :class:`InputError`).
    clips : sequence of Clip
        Clips sharing one layout, each becoming an animation named after it.
    graph : MotionGraph, optional
        Stored in the root node's ``extras``.
    walks : mapping of str to Clip, optional
        Sequences (e.g. :func:`fvvgraph.export.files.walk_clip` output) added as animations
        ``walk_<name>``.
    rig : Rig, optional
        Defaults to :func:`~fvvgraph.export.rig.make_rig` of the clips.
    proxy : bool
        Add the skinned capsule mesh.
    """
    from fvvgraph._io import atomic_write_bytes

    target = Path(path)
    if target.suffix.lower() != ".glb":
        raise input_error(target, f"expected a .glb file, got {target.suffix!r}")
    walks = dict(walks or {})
    if not clips and not walks:
        raise InputError(f"{target}: nothing to export: no clips and no walks")
    rig = rig or make_rig(list(clips) + list(walks.values()))
    graph_doc = None
    if graph is not None:
        from fvvgraph.export._graph_doc import graph_document

        graph_doc = graph_document(graph)
    doc, blob = _document(rig, list(clips), walks, proxy, graph_doc)
    return atomic_write_bytes(target, _glb_bytes(doc, blob))
