"""Mesh sequences as a studio delivers them: one mesh file per reconstructed frame, per take.

Layout (documented in ``docs/formats.md``)::

    MESHES/<take>/<anything><frame>.ply | .obj      e.g. MESHES/test/frame_000120.ply

The frame number is the last run of digits in the file name and counts frames of the **take**.
Meshes are in metres, Y up, in the world of the take's skeleton. A PLY may carry per-vertex
colours (``red green blue`` as ``uchar``) and normals (``nx ny nz``); an OBJ is read through
trimesh (vertex colours where it has them).

:func:`read_mesh` reads the binary little-endian PLY that :func:`write_mesh` writes (vertex
``float x y z [nx ny nz] [uchar red green blue [alpha]]``, face ``list uchar int``, triangles)
with one ``numpy.frombuffer`` per element, which is what lets the player stream 50k-triangle
frames from disk at its frame rate; any other PLY or OBJ goes through trimesh.
"""

from __future__ import annotations

import os
import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from fvvgraph._io import atomic_path
from fvvgraph.errors import InputError, input_error

__all__ = ["MESH_SUFFIXES", "MISSING_MODES", "MeshData", "MeshFrames", "check_mesh_frames",
           "format_frames", "mesh_frames", "read_mesh", "vertex_normals", "write_mesh"]

#: Mesh file suffixes read.
MESH_SUFFIXES = (".obj", ".ply")
#: What to do with frames that are needed and have no mesh.
MISSING_MODES = ("error", "skip")


@dataclass(frozen=True, eq=False)
class MeshData:
    """One frame's mesh.

    Parameters
    ----------
    vertices : (V, 3) float32, metres
    faces : (T, 3) uint32
        Triangles, counter-clockwise seen from outside.
    colours : (V, 3) uint8 or None
        Per-vertex RGB.
    normals : (V, 3) float32 or None
        Unit vertex normals as stored in the file (:attr:`shading_normals` computes them when
        absent).
    """

    vertices: np.ndarray
    faces: np.ndarray
    colours: np.ndarray | None = None
    normals: np.ndarray | None = None

    @property
    def n_triangles(self) -> int:
        return int(self.faces.shape[0])

    @property
    def nbytes(self) -> int:
        """Bytes the arrays hold (what a frame costs a cache)."""
        return sum(a.nbytes for a in (self.vertices, self.faces, self.colours, self.normals)
                   if a is not None)

    @cached_property
    def shading_normals(self) -> np.ndarray:
        """``(V, 3) float32`` unit normals: the file's, or area-weighted from the faces."""
        if self.normals is not None:
            return self.normals
        return vertex_normals(self.vertices, self.faces)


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
        Take frames that must have a mesh.
    missing : {'error', 'skip'}
        ``'error'`` raises :class:`InputError` naming the take and listing the missing frames;
        ``'skip'`` returns them.
    what : str
        Who needs the frames, for the message.
    """
    if missing not in MISSING_MODES:
        raise InputError(f"missing meshes: expected one of {list(MISSING_MODES)}, got {missing!r}")
    absent = sorted(set(int(f) for f in needed) - set(index.files))
    if absent and missing == "error":
        raise input_error(index.folder, f"take '{index.take}': no mesh for take frames "
                          f"{format_frames(absent)} ({len(absent)} frames needed by {what}; "
                          f".obj/.ply named by frame)")
    return absent


def vertex_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Area-weighted unit vertex normals.

    Parameters
    ----------
    vertices : (V, 3) float, metres
    faces : (T, 3) int

    Returns
    -------
    (V, 3) float32; a vertex on no triangle gets ``(0, 1, 0)``.
    """
    v = np.asarray(vertices, dtype=np.float32)
    f = np.asarray(faces, dtype=np.int64)
    n = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])  # length: twice the area
    out = np.zeros((len(v), 3), dtype=np.float32)
    for axis in range(3):
        w = np.repeat(n[:, axis], 3)
        out[:, axis] = np.bincount(f.reshape(-1), weights=w, minlength=len(v))
    length = np.linalg.norm(out, axis=1)
    ok = length > 0
    out[ok] /= length[ok, None]
    out[~ok] = (0.0, 1.0, 0.0)
    return out


_PLY_TYPES = {"float": "f4", "float32": "f4", "double": "f8", "float64": "f8",
              "uchar": "u1", "uint8": "u1", "char": "i1", "int8": "i1",
              "ushort": "u2", "uint16": "u2", "short": "i2", "int16": "i2",
              "uint": "u4", "uint32": "u4", "int": "i4", "int32": "i4"}


def _fast_ply(path: Path, data: bytes) -> MeshData | None:
    """The binary little-endian triangle PLY read with ``frombuffer``; None for any other."""
    end = data.find(b"end_header\n")
    if not data.startswith(b"ply\n") or end < 0:
        return None
    header = data[:end].decode("ascii", "replace").split("\n")
    if "format binary_little_endian 1.0" not in header:
        return None
    elements: list[tuple[str, int, list[tuple[str, str]]]] = []
    face_list: tuple[str, str] | None = None
    for line in header[1:]:
        words = line.split()
        if not words or words[0] in ("comment", "obj_info", "format"):
            continue
        if words[0] == "element" and len(words) == 3:
            elements.append((words[1], int(words[2]), []))
        elif words[0] == "property" and elements:
            if words[1] == "list" and len(words) == 5 and elements[-1][0] == "face":
                face_list = (_PLY_TYPES.get(words[2], ""), _PLY_TYPES.get(words[3], ""))
            elif len(words) == 3 and words[1] in _PLY_TYPES:
                elements[-1][2].append((words[2], "<" + _PLY_TYPES[words[1]]))
            else:
                return None
    names = [e[0] for e in elements]
    if names != ["vertex", "face"] or elements[1][2] or face_list is None:
        return None
    if face_list[0] not in ("u1", "i1") or face_list[1] not in ("i4", "u4"):
        return None
    n_vertices, n_faces = elements[0][1], elements[1][1]
    vertex_dtype = np.dtype(elements[0][2])
    fields = set(vertex_dtype.names or ())
    if not {"x", "y", "z"} <= fields:
        return None
    face_dtype = np.dtype([("n", face_list[0]), ("i", "<" + face_list[1], 3)])
    offset = end + len(b"end_header\n")
    need = offset + n_vertices * vertex_dtype.itemsize + n_faces * face_dtype.itemsize
    if len(data) < need:
        raise input_error(path, f"truncated PLY: {len(data)} bytes, the header promises {need}")
    vert = np.frombuffer(data, vertex_dtype, n_vertices, offset)
    face = np.frombuffer(data, face_dtype, n_faces, offset + n_vertices * vertex_dtype.itemsize)
    if n_faces and not (face["n"] == 3).all():
        return None  # polygons: trimesh triangulates them
    vertices = np.stack([vert["x"], vert["y"], vert["z"]], axis=1).astype(np.float32)
    colours = (np.stack([vert["red"], vert["green"], vert["blue"]], axis=1).astype(np.uint8)
               if {"red", "green", "blue"} <= fields else None)
    normals = (np.stack([vert["nx"], vert["ny"], vert["nz"]], axis=1).astype(np.float32)
               if {"nx", "ny", "nz"} <= fields else None)
    return MeshData(vertices, face["i"].astype(np.uint32), colours, normals)


def _trimesh_read(path: Path) -> MeshData:
    import trimesh

    try:
        mesh = trimesh.load(path, force="mesh", process=False)
    except Exception as exc:  # trimesh raises many types for a bad file
        raise input_error(path, f"not a readable mesh ({exc})") from exc
    vertices = np.asarray(getattr(mesh, "vertices", np.zeros((0, 3))), dtype=np.float32)
    faces = np.asarray(getattr(mesh, "faces", np.zeros((0, 3))), dtype=np.uint32)
    colours = None
    visual: Any = getattr(mesh, "visual", None)
    if getattr(visual, "kind", None) == "vertex":
        colours = np.asarray(visual.vertex_colors)[:, :3].astype(np.uint8)
    return MeshData(vertices, faces, colours)


def read_mesh(path: str | os.PathLike[str]) -> MeshData:
    """Read one frame's mesh (``.ply`` or ``.obj``).

    Raises :class:`InputError` naming the file when it cannot be read, has no triangles, has
    non-finite vertices or faces indexing past its vertices.
    """
    p = Path(path)
    if p.suffix.lower() not in MESH_SUFFIXES:
        raise input_error(p, f"expected a mesh file ({', '.join(MESH_SUFFIXES)})")
    mesh = None
    if p.suffix.lower() == ".ply":
        try:
            data = p.read_bytes()
        except OSError as exc:
            raise input_error(p, f"cannot read ({exc.strerror or exc})") from exc
        mesh = _fast_ply(p, data)
    if mesh is None:
        mesh = _trimesh_read(p)
    if len(mesh.vertices) == 0 or len(mesh.faces) == 0:
        raise input_error(p, "has no triangles")
    if not np.isfinite(mesh.vertices).all():
        raise input_error(p, "has non-finite vertex coordinates")
    if int(mesh.faces.max()) >= len(mesh.vertices):
        raise input_error(p, f"a face indexes vertex {int(mesh.faces.max())} of "
                          f"{len(mesh.vertices)}")
    return mesh


def write_mesh(path: str | os.PathLike[str], vertices: np.ndarray, faces: np.ndarray, *,
               colours: np.ndarray | None = None, normals: np.ndarray | None = None) -> Path:
    """Write a binary little-endian PLY atomically (the layout :func:`read_mesh` reads fast).

    Parameters
    ----------
    vertices : (V, 3) float, metres (stored as float32)
    faces : (T, 3) int
    colours : (V, 3) uint8, optional
    normals : (V, 3) float, optional (stored as float32)
    """
    v = np.asarray(vertices, dtype="<f4")
    f = np.asarray(faces)
    if v.ndim != 2 or v.shape[1] != 3 or f.ndim != 2 or f.shape[1] != 3:
        raise InputError(f"write_mesh: need (V, 3) vertices and (T, 3) faces, got {v.shape} "
                         f"and {f.shape}")
    fields = [("x", "<f4"), ("y", "<f4"), ("z", "<f4")]
    if normals is not None:
        fields += [("nx", "<f4"), ("ny", "<f4"), ("nz", "<f4")]
    if colours is not None:
        fields += [("red", "u1"), ("green", "u1"), ("blue", "u1")]
    vert = np.empty(len(v), dtype=fields)
    vert["x"], vert["y"], vert["z"] = v.T
    if normals is not None:
        n = np.asarray(normals, dtype="<f4")
        vert["nx"], vert["ny"], vert["nz"] = n.T
    if colours is not None:
        c = np.asarray(colours, dtype=np.uint8)
        vert["red"], vert["green"], vert["blue"] = c.T
    face = np.empty(len(f), dtype=[("n", "u1"), ("i", "<i4", 3)])
    face["n"] = 3
    face["i"] = f
    names = {"<f4": "float", "u1": "uchar"}
    header = ["ply", "format binary_little_endian 1.0", f"element vertex {len(v)}"]
    header += [f"property {names[t]} {name}" for name, t in fields]
    header += [f"element face {len(f)}", "property list uchar int vertex_indices",
               "end_header", ""]
    target = Path(path)
    with atomic_path(target) as tmp, open(tmp, "wb") as fh:
        fh.write("\n".join(header).encode("ascii"))
        fh.write(vert.tobytes())
        fh.write(face.tobytes())
    return target
