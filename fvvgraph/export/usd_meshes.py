"""FVV mesh sequences in USD: reconstructed per-frame meshes whose topology changes every frame.

Input folder layout (one folder per captured take, one mesh file per reconstructed frame)::

    MESHES/<take>/<anything><frame>.obj | .ply     e.g. MESHES/test/frame_000120.ply

The frame number is the last run of digits in the file name and counts frames of the **take**
(a clip cut from a take at ``take_start`` uses take frame ``take_start + clip frame``; a clip
that is a take of its own uses its own frames). Files are read with trimesh, in metres, in the
same world as the clip's skeleton.

Each clip becomes a layer ``/Character/FVV`` (a ``Mesh``) with ``points``,
``faceVertexCounts``, ``faceVertexIndices`` and ``extent`` time-sampled at the clip frames it
needs, so the topology may change from frame to frame; walks sequence these layers with the same
value clips as the skeleton (blend frames show the incoming clip's mesh: FVV meshes of
different topology are cut, not blended — as in the paper).
"""

from __future__ import annotations

import os
import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from fvvgraph.errors import InputError, input_error

__all__ = ["MESH_SUFFIXES", "MISSING_MODES", "MeshFrames", "author_mesh_samples",
           "check_mesh_frames", "format_frames", "mesh_frames"]

#: Mesh file suffixes read (through trimesh).
MESH_SUFFIXES = (".obj", ".ply")
#: What to do with frames a walk or graph needs that have no mesh.
MISSING_MODES = ("error", "skip")


@dataclass(frozen=True)
class MeshFrames:
    """Mesh files of one take: ``files[take_frame] -> path``."""

    take: str
    folder: Path
    files: Mapping[int, Path]


def mesh_frames(root: str | os.PathLike[str], take: str) -> MeshFrames:
    """Index the mesh files of ``take`` under ``root`` (``root/<take>/*.obj|ply``).

    A missing take folder gives an empty index (every frame then counts as missing); two files
    with the same frame number raise :class:`InputError` naming both.
    """
    folder = Path(root) / take
    files: dict[int, Path] = {}
    if folder.is_dir():
        for path in sorted(folder.iterdir()):
            if path.suffix.lower() not in MESH_SUFFIXES or not path.is_file():
                continue
            digits = re.findall(r"\d+", path.stem)
            if not digits:
                continue
            frame = int(digits[-1])
            if frame in files:
                raise input_error(folder, f"frame {frame} has two meshes: {files[frame].name} "
                                  f"and {path.name}")
            files[frame] = path
    return MeshFrames(take, folder, files)


def format_frames(frames: Iterable[int]) -> str:
    """``[3, 4, 5, 9]`` → ``"3-5, 9"`` (ranges inclusive, for messages)."""
    values = sorted(set(int(f) for f in frames))
    parts: list[str] = []
    k = 0
    while k < len(values):
        j = k
        while j + 1 < len(values) and values[j + 1] == values[j] + 1:
            j += 1
        parts.append(str(values[k]) if j == k else f"{values[k]}-{values[j]}")
        k = j + 1
    return ", ".join(parts)


def check_mesh_frames(index: MeshFrames, needed: Iterable[int], *, missing: str = "error",
                      what: str = "the export") -> list[int]:
    """Take frames of ``needed`` without a mesh; raises unless ``missing == 'skip'``.

    Parameters
    ----------
    index : MeshFrames
    needed : iterable of int
        Take frames the export shows.
    missing : {'error', 'skip'}
        ``'error'`` raises :class:`InputError` listing the missing frames; ``'skip'`` returns them
        (those frames then hold the previous mesh sample).
    what : str
        Who needs the frames, for the message.
    """
    if missing not in MISSING_MODES:
        raise InputError(f"missing meshes: expected one of {list(MISSING_MODES)}, got {missing!r}")
    absent = sorted(set(int(f) for f in needed) - set(index.files))
    if absent and missing == "error":
        raise input_error(index.folder, f"no mesh for take frames {format_frames(absent)} "
                          f"({len(absent)} frames needed by {what}; .obj/.ply named by frame)")
    return absent


def _load(path: Path) -> tuple[np.ndarray, np.ndarray]:
    import trimesh

    try:
        mesh = trimesh.load(path, force="mesh", process=False)
    except Exception as exc:  # trimesh raises many types for a bad file
        raise input_error(path, f"not a readable mesh ({exc})") from exc
    vertices = np.asarray(getattr(mesh, "vertices", np.zeros((0, 3))), dtype=np.float64)
    faces = np.asarray(getattr(mesh, "faces", np.zeros((0, 3))), dtype=np.int64)
    if len(vertices) == 0 or len(faces) == 0:
        raise input_error(path, "has no triangles")
    return vertices, faces


def author_mesh_samples(stage: Any, prim_path: str, index: MeshFrames,
                        clip_frames: Iterable[int], take_start: int = 0) -> int:
    """Define a ``Mesh`` at ``prim_path`` sampled at each clip frame that has a mesh file.

    Clip frame ``f`` (time code ``f``) shows take frame ``take_start + f``. Returns the number of
    frames authored.
    """
    from pxr import UsdGeom, Vt

    mesh = UsdGeom.Mesh.Define(stage, prim_path)
    mesh.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
    points, counts, indices = (mesh.CreatePointsAttr(), mesh.CreateFaceVertexCountsAttr(),
                               mesh.CreateFaceVertexIndicesAttr())
    extent = mesh.CreateExtentAttr()
    n = 0
    for f in sorted(set(int(x) for x in clip_frames)):
        path = index.files.get(take_start + f)
        if path is None:
            continue
        v, tri = _load(path)
        time = float(f)
        points.Set(Vt.Vec3fArray.FromNumpy(v.astype(np.float32)), time)
        counts.Set(Vt.IntArray.FromNumpy(np.full(len(tri), 3, dtype=np.int32)), time)
        indices.Set(Vt.IntArray.FromNumpy(tri.reshape(-1).astype(np.int32)), time)
        extent.Set(Vt.Vec3fArray.FromNumpy(np.stack([v.min(0), v.max(0)]).astype(np.float32)),
                   time)
        n += 1
    return n
