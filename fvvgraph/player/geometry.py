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
from fvvgraph.skeleton import SkeletonLayout

__all__ = [
    "ProxyMesh",
    "TriangleMesh",
    "bone_radii",
    "grid_lines",
    "proxy_mesh",
    "sphere_mesh",
    "stick_mesh",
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


@dataclass(frozen=True, eq=False)
class ProxyMesh:
    """All capsules of a layout's bones in one mesh; each vertex knows its bone and its end.

    A vertex's world position is ``start[b] + end_weight * (end[b] - start[b]) + R[b] @ offset``
    where ``R[b]`` turns local +Y onto the bone's direction: caps stay round whatever the
    bone's length, so one mesh serves every frame.

    Parameters
    ----------
    offsets : (V, 3) float32, metres
        Vertex position relative to the centre of its cap, in the bone's local frame.
    normals : (V, 3) float32
        Local-frame normals.
    bone : (V,) float32
        Index of the vertex's bone in ``layout.bones`` (float for the vertex buffer).
    end_weight : (V,) float32 in {0, 1}
        0 for the cap at the bone's start joint, 1 at its end joint.
    faces : (T, 3) uint32
    radii : (B,) float64, metres
        Capsule radius per bone.
    """

    offsets: np.ndarray
    normals: np.ndarray
    bone: np.ndarray
    end_weight: np.ndarray
    faces: np.ndarray
    radii: np.ndarray

    @property
    def n_triangles(self) -> int:
        return int(self.faces.shape[0])


def _float32(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.float32)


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


def _capsule(radius: float, count: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A zero-length capsule split at its equator: ``(offsets, normals, end_weight, faces)``."""
    import trimesh

    # trimesh builds the capsule along Z, centred, with no vertex on the equator; a quarter turn
    # about X puts it along Y (a proper rotation keeps the outward winding), and pulling each half
    # back onto its own cap centre gives the two round ends.
    half = 0.5
    mesh = trimesh.creation.capsule(height=2 * half, radius=radius, count=[count, count])
    z_up = np.asarray(mesh.vertices, dtype=np.float64)
    v = np.stack([z_up[:, 0], z_up[:, 2], -z_up[:, 1]], axis=1)
    end = (v[:, 1] > 0).astype(np.float64)
    offsets = v.copy()
    offsets[:, 1] -= np.where(end > 0, half, -half)
    normals = offsets / np.linalg.norm(offsets, axis=1, keepdims=True)
    faces = np.asarray(mesh.faces, dtype=np.int64)
    return offsets, normals, end, faces


# Capsule radius of a bone by the name of the joint it ends at, metres, for a rough adult build
# (why: proxies are for judging silhouettes and contacts, so limbs should be about as thick as a
# performer's). Order matters: names are matched by substring, "ForeArm" before "Arm".
_RADIUS_RULES: tuple[tuple[tuple[str, ...], float], ...] = (
    (("Head", "Nose", "Eye", "Ear"), 0.06),
    (("Toe", "Heel"), 0.03),
    (("Wrist", "Hand", "Finger", "Thumb"), 0.035),
    (("Elbow", "ForeArm"), 0.045),
    (("UpLeg",), 0.08),
    (("Knee", "Leg"), 0.065),
    (("Ankle", "Foot"), 0.05),
    (("Shoulder", "Arm", "Collar", "Clavicle"), 0.05),
    (("Hip", "Spine", "Neck", "Chest", "Pelvis"), 0.08),
)


def bone_radii(layout: SkeletonLayout, scale: float = 1.0) -> np.ndarray:
    """Capsule radius per bone of ``layout``, ``(B,) float64`` metres, from its joint names.

    A bone takes the radius its *end* joint's name calls for (the shin ends at the ankle, the
    thigh at the knee); failing that, its start joint's; names no rule knows get 0.04 m.
    """
    radii = np.full(len(layout.bones), 0.04)
    for b, (start, end) in enumerate(layout.bones):
        names = (layout.joints[end], layout.joints[start])
        for keys, radius in _RADIUS_RULES:
            if any(k.lower() in names[0].lower() for k in keys):
                radii[b] = radius
                break
        else:
            for keys, radius in _RADIUS_RULES:
                if any(k.lower() in names[1].lower() for k in keys):
                    radii[b] = radius
                    break
    return radii * float(scale)


def proxy_mesh(layout: SkeletonLayout, *, scale: float = 1.0, count: int = 8) -> ProxyMesh:
    """One capsule per bone of ``layout`` in a single mesh (built once per layout).

    Parameters
    ----------
    layout : SkeletonLayout
    scale : float
        Multiplies every radius of :func:`bone_radii`.
    count : int
        Segments around and along each capsule (8 gives 128 triangles a bone).
    """
    if not layout.bones:
        raise InputError(f"layout '{layout.name}' has no bones to build proxies from")
    return _proxy_mesh_cached(layout, float(scale), int(count))


@lru_cache(maxsize=8)
def _proxy_mesh_cached(layout: SkeletonLayout, scale: float, count: int) -> ProxyMesh:
    radii = bone_radii(layout, scale)
    parts = [_capsule(float(r), count) for r in radii]
    offsets, normals, ends, bones, faces = [], [], [], [], []
    base = 0
    for b, (off, nrm, end, fc) in enumerate(parts):
        offsets.append(off)
        normals.append(nrm)
        ends.append(end)
        bones.append(np.full(len(off), b, dtype=np.float64))
        faces.append(fc + base)
        base += len(off)
    return ProxyMesh(
        offsets=_float32(np.concatenate(offsets)),
        normals=_float32(np.concatenate(normals)),
        bone=_float32(np.concatenate(bones)),
        end_weight=_float32(np.concatenate(ends)),
        faces=np.concatenate(faces).astype(np.uint32),
        radii=radii,
    )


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
