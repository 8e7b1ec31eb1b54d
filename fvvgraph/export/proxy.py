"""A proxy body for exports: one real capsule mesh per bone, each rigidly bound to one joint.

Game engines and many DCCs import only polygon meshes (no implicit capsules), so every bone of the
:class:`~fvvgraph.export.rig.Rig` becomes a closed triangle capsule (made with trimesh) spanning
the bone at rest, and all capsules are merged into one mesh. A capsule for the bone
``joint → child`` is bound with weight 1 to ``joint`` — the joint whose rotation aims the bone —
so it follows the bone's direction; its length is the rest length (bone lengths of triangulated
skeletons vary from frame to frame; the joints themselves are exact).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fvvgraph.errors import InputError
from fvvgraph.export.rig import Rig

__all__ = ["ProxyMesh", "proxy_mesh"]


@dataclass(frozen=True, eq=False)
class ProxyMesh:
    """A triangle mesh in the rig's rest (bind) space, each vertex bound to one joint.

    Parameters
    ----------
    vertices : (V, 3) float64, metres
        Rest positions (skeleton space, Y up).
    faces : (T, 3) int64
        Counter-clockwise triangles (outward normals, right-handed).
    normals : (V, 3) float64
        Unit vertex normals at rest.
    joints : (V,) int64
        Export joint index each vertex is bound to (weight 1).
    """

    vertices: np.ndarray
    faces: np.ndarray
    normals: np.ndarray
    joints: np.ndarray


def _radius(length: float, radius: float | None) -> float:
    if radius is not None:
        return radius
    # thick enough to read as a limb, never a ball swallowing its neighbours
    return float(np.clip(0.15 * length, 0.012, 0.06))


def proxy_mesh(rig: Rig, *, radius: float | None = None, sections: int = 8) -> ProxyMesh:
    """Capsules along every bone of ``rig`` at rest, merged into one rigidly bound mesh.

    Parameters
    ----------
    rig : Rig
    radius : float, metres, optional
        Capsule radius; default 15 % of each bone's rest length, within [1.2, 6] cm.
    sections : int
        Segments around and along each cap (trimesh's ``count``), at least 3.

    Returns
    -------
    ProxyMesh
        Bones shorter than 1 mm are skipped; a rig without any bone gets a sphere on each joint.
    """
    import trimesh

    if sections < 3:
        raise InputError(f"proxy: 'sections' must be at least 3, got {sections}")
    if radius is not None and not (np.isfinite(radius) and radius > 0):
        raise InputError(f"proxy: 'radius' must be a positive number of metres, got {radius!r}")
    parts: list[trimesh.Trimesh] = []
    owners: list[int] = []
    rest = rig.rest_positions
    for parent, child in rig.bones():
        axis = rest[child] - rest[parent]
        length = float(np.linalg.norm(axis))
        if length < 1e-3:
            continue
        capsule = trimesh.creation.capsule(height=length, radius=_radius(length, radius),
                                           count=[sections, sections])
        # trimesh's capsule lies along +Z centred on the origin: aim it along the bone
        transform = trimesh.geometry.align_vectors([0.0, 0.0, 1.0], axis / length)
        transform[:3, 3] = (rest[parent] + rest[child]) / 2.0
        capsule.apply_transform(transform)
        parts.append(capsule)
        owners.append(parent)
    if not parts:
        for k in range(rig.n_joints):
            sphere = trimesh.creation.icosphere(subdivisions=1, radius=radius or 0.03)
            sphere.apply_translation(rest[k])
            parts.append(sphere)
            owners.append(k)
    vertices, faces, normals, joints = [], [], [], []
    base = 0
    for mesh, owner in zip(parts, owners, strict=True):
        vertices.append(np.asarray(mesh.vertices, dtype=np.float64))
        faces.append(np.asarray(mesh.faces, dtype=np.int64) + base)
        normals.append(np.asarray(mesh.vertex_normals, dtype=np.float64))
        joints.append(np.full(len(mesh.vertices), owner, dtype=np.int64))
        base += len(mesh.vertices)
    return ProxyMesh(np.concatenate(vertices), np.concatenate(faces), np.concatenate(normals),
                     np.concatenate(joints))
