"""FVV mesh sequences in USD: reconstructed per-frame meshes whose topology changes every frame.

Input folder layout: :mod:`fvvgraph.io.meshseq` (one folder per captured take, one mesh file per
reconstructed frame, named by take frame; a clip cut from a take at ``take_start`` uses take
frame ``take_start + clip frame``).

Each clip becomes a layer ``/Character/FVV`` (a ``Mesh``) with ``points``,
``faceVertexCounts``, ``faceVertexIndices`` and ``extent`` time-sampled at the clip frames it
needs, so the topology may change from frame to frame; walks sequence these layers with the same
value clips as the skeleton (blend frames show the incoming clip's mesh: FVV meshes of
different topology are cut, not blended — as in the paper).
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import numpy as np

from fvvgraph.io.meshseq import (
    MESH_SUFFIXES,
    MISSING_MODES,
    MeshFrames,
    check_mesh_frames,
    format_frames,
    mesh_frames,
    read_mesh,
)

__all__ = ["MESH_SUFFIXES", "MISSING_MODES", "MeshFrames", "author_mesh_samples",
           "check_mesh_frames", "format_frames", "mesh_frames"]


def author_mesh_samples(stage: Any, prim_path: str, index: MeshFrames,
                        clip_frames: Iterable[int], take_start: int = 0) -> int:
    """Define a ``Mesh`` at ``prim_path`` sampled at each clip frame that has a mesh file.

    Clip frame ``f`` (time code ``f``) shows take frame ``take_start + f``; a file's vertex
    colours become ``primvars:displayColor`` (vertex interpolation) at the same time. Returns the
    number of frames authored.
    """
    from pxr import Sdf, UsdGeom, Vt

    prim = UsdGeom.Mesh.Define(stage, prim_path)
    prim.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
    points, counts, indices = (prim.CreatePointsAttr(), prim.CreateFaceVertexCountsAttr(),
                               prim.CreateFaceVertexIndicesAttr())
    extent = prim.CreateExtentAttr()
    colour = None
    n = 0
    for f in sorted(set(int(x) for x in clip_frames)):
        path = index.files.get(take_start + f)
        if path is None:
            continue
        mesh = read_mesh(path)
        v, tri = mesh.vertices, mesh.faces.astype(np.int64)
        time = float(f)
        if mesh.colours is not None:
            if colour is None:
                colour = UsdGeom.PrimvarsAPI(prim).CreatePrimvar(
                    "displayColor", Sdf.ValueTypeNames.Color3fArray, UsdGeom.Tokens.vertex)
            colour.Set(Vt.Vec3fArray.FromNumpy(mesh.colours.astype(np.float32) / 255.0), time)
        points.Set(Vt.Vec3fArray.FromNumpy(v.astype(np.float32)), time)
        counts.Set(Vt.IntArray.FromNumpy(np.full(len(tri), 3, dtype=np.int32)), time)
        indices.Set(Vt.IntArray.FromNumpy(tri.reshape(-1).astype(np.int32)), time)
        extent.Set(Vt.Vec3fArray.FromNumpy(np.stack([v.min(0), v.max(0)]).astype(np.float32)),
                   time)
        n += 1
    return n
