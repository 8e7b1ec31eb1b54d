"""Reading the MakeHuman base body's files (private to :mod:`fvvgraph.studio.person`).

The files (CC0 1.0) come from the ``makehuman`` sample (:func:`fvvgraph.samples.makehuman_body`):
``3dobjs/base.obj`` (hm08 topology, quads, decimetres, Y up, facing +Z, the performer's left at
+X), the ``game_engine`` rig (bone heads in Blender's axes: metres, Z up, facing -Y) and its skin
weights (one list of ``[vertex, weight]`` per bone, vertex indices into the whole OBJ).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fvvgraph.errors import InputError, input_error

#: OBJ groups drawn: the skin and the two eyeballs (the helpers — tights, skirt, hair proxy,
#: teeth, tongue, lashes — and the joint cubes are fitting aids, not surfaces).
DRAWN_GROUPS = ("body", "helper-l-eye", "helper-r-eye")
#: The OBJ's unit in metres.
_OBJ_METRES = 0.1


@dataclass(frozen=True, eq=False)
class MakeHumanBody:
    """The base body as read: only the drawn groups' vertices, re-indexed.

    Attributes
    ----------
    vertices : (V, 3) float64, metres, Y up, facing +Z
    faces : (T, 3) int64, counter-clockwise from outside
    uv : (V, 2) float64, texture coordinates (one of a seam vertex's)
    group : (V,) int64, index into :data:`DRAWN_GROUPS`
    bone_heads : dict of str to (3,) float64, metres, the OBJ's axes
    bone_parents : dict of str to str ('' for the root)
    weights : (V, B) float64, rows summing to 1, columns in ``bone_names`` order
    bone_names : tuple of str
    """

    vertices: np.ndarray
    faces: np.ndarray
    uv: np.ndarray
    group: np.ndarray
    bone_heads: dict[str, np.ndarray]
    bone_parents: dict[str, str]
    weights: np.ndarray
    bone_names: tuple[str, ...]


def _read_obj(path: Path) -> tuple[np.ndarray, np.ndarray, list[list[tuple[int, int]]], list[str]]:
    vertices, uvs, faces, groups = [], [], [], []
    group = ""
    with open(path, encoding="utf-8") as fh:
        for line in fh:
            if line.startswith("v "):
                vertices.append([float(x) for x in line.split()[1:4]])
            elif line.startswith("vt "):
                uvs.append([float(x) for x in line.split()[1:3]])
            elif line.startswith("g "):
                group = line.split()[1]
            elif line.startswith("f "):
                corners = []
                for item in line.split()[1:]:
                    parts = item.split("/")
                    corners.append((int(parts[0]) - 1, int(parts[1]) - 1 if len(parts) > 1
                                    and parts[1] else -1))
                faces.append(corners)
                groups.append(group)
    if not vertices or not faces:
        raise input_error(path, "expected an OBJ mesh with 'v' and 'f' lines")
    return np.array(vertices), np.array(uvs) if uvs else np.zeros((0, 2)), faces, groups


def read_makehuman(folder: str | Path) -> MakeHumanBody:
    """Read the base body, its ``game_engine`` rig and weights from the sample's ``folder``."""
    folder = Path(folder)
    obj = folder / "3dobjs" / "base.obj"
    rig_path = folder / "rigs" / "standard" / "rig.game_engine.json"
    weights_path = folder / "rigs" / "standard" / "weights.game_engine.json"
    for p in (obj, rig_path, weights_path):
        if not p.is_file():
            raise InputError(f"{p}: missing from the MakeHuman sample folder {folder}")
    v_all, uv_all, faces, groups = _read_obj(obj)
    keep_faces = [f for f, g in zip(faces, groups, strict=True) if g in DRAWN_GROUPS]
    face_group = [DRAWN_GROUPS.index(g) for g in groups if g in DRAWN_GROUPS]
    used = np.unique([c[0] for f in keep_faces for c in f])
    remap = np.full(len(v_all), -1, dtype=np.int64)
    remap[used] = np.arange(len(used))
    uv = np.zeros((len(used), 2))
    group = np.zeros(len(used), dtype=np.int64)
    tris = []
    for f, g in zip(keep_faces, face_group, strict=True):
        idx = [int(remap[c[0]]) for c in f]
        for c in f:
            if c[1] >= 0 and c[1] < len(uv_all):
                uv[remap[c[0]]] = uv_all[c[1]]
            group[remap[c[0]]] = g
        for k in range(1, len(idx) - 1):  # a fan over the quad
            tri = (idx[0], idx[k], idx[k + 1])
            if len(set(tri)) == 3:
                tris.append(tri)
    try:
        rig = json.loads(rig_path.read_text(encoding="utf-8"))
        weights_doc = json.loads(weights_path.read_text(encoding="utf-8"))["weights"]
    except (ValueError, KeyError) as exc:
        raise InputError(f"{rig_path.parent}: the rig or its weights are not the expected "
                         f"JSON: {exc}") from exc
    names = tuple(sorted(rig))
    heads = {}
    for name in names:
        x, y, z = rig[name]["head"]["default_position"]
        heads[name] = np.array([x, z, -y], dtype=np.float64)  # Blender's Z-up, -Y forward
    parents = {name: str(rig[name].get("parent", "")) for name in names}
    W = np.zeros((len(used), len(names)))
    for b, name in enumerate(names):
        for vertex, w in weights_doc.get(name, []):
            r = remap[int(vertex)]
            if r >= 0:
                W[r, b] += float(w)
    total = W.sum(axis=1, keepdims=True)
    if np.any(total <= 0):
        raise InputError(f"{weights_path}: {int((total <= 0).sum())} drawn vertices have no "
                         "weight")
    return MakeHumanBody(
        vertices=v_all[used] * _OBJ_METRES, faces=np.array(tris, dtype=np.int64), uv=uv,
        group=group, bone_heads=heads, bone_parents=parents, weights=W / total,
        bone_names=names)


def read_mask(path: str | Path, uv: np.ndarray) -> np.ndarray:
    """A greyscale region mask (MakeHuman's ``textures/*.jpg``) sampled at ``uv (V, 2)``: (V,)
    in [0, 1]."""
    from PIL import Image

    with Image.open(path) as im:
        grey = np.asarray(im.convert("L"), dtype=np.float64) / 255.0
    h, w = grey.shape
    cols = np.clip(np.round(uv[:, 0] * (w - 1)).astype(int), 0, w - 1)
    rows = np.clip(np.round((1.0 - uv[:, 1]) * (h - 1)).astype(int), 0, h - 1)
    return grey[rows, cols]
