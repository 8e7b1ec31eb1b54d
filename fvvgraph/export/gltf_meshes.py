"""The reconstructed character as a GLB an engine or a web viewer plays: a flipbook per segment.

Every graph node is a *segment* (a clip's frames ``[start, stop)``) and every frame of it a mesh
of its own topology, so nothing can be skinned or morphed. The file (glTF 2.0 binary, metres,
Y up, seconds) holds:

``nodes[0]`` ``"FVV"``
    The scene root. ``extras.fvvgraph``::

        {"format": "fvvgraph.gltf_meshes", "version": 1, "units": "metres, Y up, seconds",
         "fps": 30.0,
         "segments": [{"node": graph node id, "clip", "take", "take_frames": [first, stop),
                       "frames": n, "gltf_node": i, "animation": k, "missing": [take frames]}],
         "graph": {"clips", "nodes", "transitions"}}

    (``graph`` as :func:`fvvgraph.export._graph_doc.graph_document`: the transitions, their
    floor transforms and blends, for the engine's state machine.)
one node per segment, ``"segment <graph node id>"``
    A child of the root whose children are the segment's frames, one node each
    (``"<take> <take frame>"``) with its mesh: ``POSITION``, ``NORMAL`` and ``COLOR_0``
    (normalised ``uchar`` RGBA) and ``uint16`` or ``uint32`` indices. Every frame node's rest
    scale is 0: nothing shows until an animation plays.
one animation per segment, ``"segment <graph node id>"``
    A ``scale`` channel (``STEP``) per frame node, 1 from ``k / fps`` to ``(k + 1) / fps``
    seconds and 0 before and after: playing the animation shows the segment's frames in turn.
    An engine's state machine plays the segment animations the graph's edges allow.

Why a flipbook of scale keys and not ``KHR_node_visibility`` animated through
``KHR_animation_pointer``: both are recent extensions that Blender 4.2's importer, the web
viewers built on three.js before r168, and Godot 4.2 ignore (each would show every frame at
once), while a STEP scale channel is core glTF 2.0 that every importer plays. The cost is one
small key track per frame; the meshes dominate the size.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from fvvgraph.errors import InputError, input_error
from fvvgraph.export.gltf import (
    _ARRAY_BUFFER,
    _ELEMENT_ARRAY_BUFFER,
    _FLOAT,
    _UBYTE,
    _UINT,
    _USHORT,
    _Buffer,
    _glb_bytes,
)
from fvvgraph.graph.meshes import BoundMeshes
from fvvgraph.graph.model import MotionGraph

__all__ = ["GLTF_MESHES_FORMAT", "GLTF_MESHES_VERSION", "write_mesh_glb"]

GLTF_MESHES_FORMAT = "fvvgraph.gltf_meshes"
GLTF_MESHES_VERSION = 1


def _frame_mesh(buf: _Buffer, mesh: Any) -> dict[str, Any]:
    """A glTF mesh of one reconstructed frame."""
    vertices = np.asarray(mesh.vertices, dtype=np.float32)
    colours = np.full((len(vertices), 4), 255, dtype=np.uint8)
    if mesh.colours is not None:
        colours[:, :3] = mesh.colours
    attributes = {
        "POSITION": buf.add(vertices, "VEC3", _FLOAT, target=_ARRAY_BUFFER, minmax=True),
        "NORMAL": buf.add(mesh.shading_normals, "VEC3", _FLOAT, target=_ARRAY_BUFFER),
        "COLOR_0": buf.add(colours, "VEC4", _UBYTE, target=_ARRAY_BUFFER, normalized=True),
    }
    index_type = _USHORT if len(vertices) <= 65535 else _UINT
    indices = buf.add(mesh.faces.reshape(-1), "SCALAR", index_type,
                      target=_ELEMENT_ARRAY_BUFFER)
    return {"primitives": [{"attributes": attributes, "indices": indices, "mode": 4}]}


def write_mesh_glb(path: str | os.PathLike[str], graph: MotionGraph, meshes: BoundMeshes, *,
                   progress: Callable[[int], None] | None = None) -> Path:
    """Write the graph's segments as mesh flipbooks (layout in the module docstring).

    Parameters
    ----------
    path : path-like
        Output ``.glb``, written atomically.
    graph : MotionGraph
    meshes : BoundMeshes
        :func:`fvvgraph.graph.meshes.bind_meshes` of ``graph``; frames it skipped as missing
        are left out of their segments (and listed in ``missing``).
    progress : callable, optional
        Called with 1 per frame written.
    """
    from fvvgraph._io import atomic_write_bytes
    from fvvgraph.export._graph_doc import graph_document

    target = Path(path)
    if target.suffix.lower() != ".glb":
        raise input_error(target, f"expected a .glb file, got {target.suffix!r}")
    if meshes.graph is not graph:
        raise InputError(f"{target}: the meshes were bound to another graph")
    if graph.nx.number_of_nodes() == 0:
        raise InputError(f"{target}: the graph has no nodes; nothing to export")
    tick = progress or (lambda n: None)
    buf = _Buffer()
    nodes: list[dict[str, Any]] = [{"name": "FVV", "children": []}]
    gltf_meshes: list[dict[str, Any]] = []
    animations: list[dict[str, Any]] = []
    segments = []
    fps = None
    for node_id, data in sorted(graph.nx.nodes(data=True)):
        clip = str(data["clip"])
        info = graph.clip(clip)
        fps = info.fps if fps is None else fps
        if info.fps != fps:
            raise InputError(f"{target}: clips mix {fps:g} and {info.fps:g} fps; a GLB's "
                             "segments share one time base")
        segment = len(nodes)
        nodes.append({"name": f"segment {node_id}", "children": []})
        nodes[0]["children"].append(segment)
        channels, samplers, absent = [], [], []
        shown = 0
        for frame in range(int(data["start"]), int(data["stop"])):
            take, take_frame = meshes.take_frame(clip, frame)
            if meshes.path(clip, frame) is None:
                absent.append(take_frame)
                continue
            gltf_meshes.append(_frame_mesh(buf, meshes.read(clip, frame)))
            nodes[segment]["children"].append(len(nodes))
            nodes.append({"name": f"{take} {take_frame}", "mesh": len(gltf_meshes) - 1,
                          "scale": [0.0, 0.0, 0.0]})
            k = shown
            times = ([0.0] if k else []) + [k / fps, (k + 1) / fps]
            scales = ([0.0] if k else []) + [1.0, 0.0]
            sampler = {"input": buf.add(np.array(times), "SCALAR", _FLOAT, minmax=True),
                       "output": buf.add(np.repeat(np.array(scales)[:, None], 3, axis=1),
                                         "VEC3", _FLOAT),
                       "interpolation": "STEP"}
            samplers.append(sampler)
            channels.append({"sampler": len(samplers) - 1,
                             "target": {"node": len(nodes) - 1, "path": "scale"}})
            shown += 1
            tick(1)
        if channels:
            animations.append({"name": f"segment {node_id}", "channels": channels,
                               "samplers": samplers})
        segments.append({"node": node_id, "clip": clip, "take": info.take_name,
                         "take_frames": [info.take_start + int(data["start"]),
                                         info.take_start + int(data["stop"])],
                         "frames": shown, "gltf_node": segment,
                         "animation": len(animations) - 1 if channels else None,
                         "missing": absent})
    extras = {"format": GLTF_MESHES_FORMAT, "version": GLTF_MESHES_VERSION,
              "units": "metres, Y up, seconds", "fps": fps, "segments": segments,
              "graph": graph_document(graph)}
    nodes[0]["extras"] = {"fvvgraph": extras}
    doc: dict[str, Any] = {
        "asset": {"version": "2.0", "generator": "fvvgraph"},
        "scene": 0, "scenes": [{"nodes": [0]}], "nodes": nodes, "meshes": gltf_meshes,
        "animations": animations, "accessors": buf.accessors, "bufferViews": buf.views,
        "buffers": [{"byteLength": len(buf.data)}],
    }
    if not animations:
        del doc["animations"]
    blob = bytes(buf.data) + b"\0" * (-len(buf.data) % 4)
    doc["buffers"][0]["byteLength"] = len(blob)
    return atomic_write_bytes(target, _glb_bytes(doc, blob))
