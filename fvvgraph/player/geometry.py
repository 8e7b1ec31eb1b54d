"""Meshes the player draws, built once with trimesh: joint spheres, bone sticks, capsules, grid.

Every mesh is returned as plain arrays ready for a vertex buffer; nothing here touches OpenGL.
Shapes are in a bone's *local* frame, whose +Y runs from the bone's start joint to its end joint,
so the renderer only uploads per-frame bone endpoints (skeleton) or bone matrices (proxy).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from fvvgraph.errors import InputError
from fvvgraph.proxy_body import ProxyBody, bone_radii, proxy_body

#: The player draws the one proxy body (former names kept).
ProxyMesh = ProxyBody
proxy_mesh = proxy_body

__all__ = [
    "ProxyMesh",
    "TriangleMesh",
    "bone_radii",
    "grid_lines",
    "proxy_mesh",
    "sphere_mesh",
    "stick_mesh",
    "vertex_normals",
]


@dataclass(frozen=True, eq=False)
class TriangleMesh:
    """An indexed triangle mesh.

    Parameters
    ----------
    vertices : (V, 3) float32
    normals : (V, 3) float32, unit length
    faces : (T, 3) uint32, counter-clockwise seen from outside
    """

    vertices: np.ndarray
    normals: np.ndarray
    faces: np.ndarray

    @property
    def n_triangles(self) -> int:
        return int(self.faces.shape[0])


def _float32(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.float32)


def vertex_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Unit normals of a posed mesh, each the area-weighted mean of its faces' (a vertex on no
    face, or on faces of no area, gets +Y).

    Parameters
    ----------
    vertices : (V, 3) float, metres
    faces : (T, 3) int, counter-clockwise seen from outside

    Returns
    -------
    (V, 3) float32
    """
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    # the cross product's length is twice the face's area: summing it weights by area
    face = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    out = np.zeros_like(v)
    for k in range(3):
        np.add.at(out, f[:, k], face)
    length = np.linalg.norm(out, axis=1, keepdims=True)
    out = np.divide(out, length, out=np.tile([0.0, 1.0, 0.0], (len(v), 1)), where=length > 0)
    return _float32(out)


@lru_cache(maxsize=4)
def sphere_mesh(subdivisions: int = 1) -> TriangleMesh:
    """Unit icosphere (radius 1, centred at the origin): 80 triangles at ``subdivisions=1``."""
    import trimesh

    if not 0 <= subdivisions <= 4:
        raise InputError(f"sphere 'subdivisions' must be 0..4, got {subdivisions}")
    mesh = trimesh.creation.icosphere(subdivisions=subdivisions, radius=1.0)
    verts = _float32(mesh.vertices)
    return TriangleMesh(verts, verts.copy(), np.ascontiguousarray(mesh.faces, dtype=np.uint32))


@lru_cache(maxsize=4)
def stick_mesh(sections: int = 8) -> TriangleMesh:
    """Open unit cylinder along +Y from ``y = 0`` to ``y = 1``, radius 1 (a bone stick).

    Caps are left out: the joint spheres cover the ends.
    """
    if sections < 3:
        raise InputError(f"stick 'sections' must be at least 3, got {sections}")
    angle = np.linspace(0.0, 2.0 * np.pi, sections, endpoint=False)
    ring = np.stack([np.cos(angle), np.zeros_like(angle), -np.sin(angle)], axis=1)
    verts = np.concatenate([ring, ring + np.array([0.0, 1.0, 0.0])])
    normals = np.concatenate([ring, ring])
    i = np.arange(sections)
    j = (i + 1) % sections
    top = i + sections
    faces = np.concatenate([
        np.stack([i, j, j + sections], axis=1),
        np.stack([i, j + sections, top], axis=1),
    ])
    return TriangleMesh(_float32(verts), _float32(normals), faces.astype(np.uint32))


@lru_cache(maxsize=4)
def grid_lines(half_extent: float = 10.0, spacing: float = 0.5) -> np.ndarray:
    """Floor grid as line segments in the XZ plane (``y = 0``), centred at the origin.

    Returns
    -------
    (2 * L, 3) float32, metres: consecutive pairs of points are the ends of one line.
    """
    if spacing <= 0 or half_extent <= 0:
        raise InputError(
            f"grid 'spacing' and 'half_extent' must be positive, got {spacing} and {half_extent}"
        )
    n = round(half_extent / spacing)
    ticks = np.arange(-n, n + 1) * spacing
    e = n * spacing
    lines = []
    for t in ticks:
        lines += [(t, 0.0, -e), (t, 0.0, e), (-e, 0.0, t), (e, 0.0, t)]
    return _float32(np.array(lines))
