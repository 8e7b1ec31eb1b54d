"""The proxy body for exports: the player's capsules (:mod:`fvvgraph.proxy_body`), bound to joints.

Game engines and many DCCs import only polygon meshes (no implicit capsules), so the body the
preview draws — one closed capsule per bone, radius by the bone's joint names — is posed at the
:class:`~fvvgraph.export.rig.Rig`'s rest and merged into one mesh. The capsule of the bone
``joint → child`` is bound with weight 1 to ``joint`` — the joint whose rotation aims the bone —
so it follows the bone's direction; its length is the rest length (bone lengths of triangulated
skeletons vary from frame to frame; the joints themselves are exact, and the preview stretches
its capsules to them).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fvvgraph.errors import InputError
from fvvgraph.export.rig import Rig
from fvvgraph.proxy_body import ProxyBody, bone_radius, capsule, pose_body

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


def proxy_mesh(rig: Rig, *, radius: float | None = None, sections: int = 8) -> ProxyMesh:
    """The proxy body along every bone of ``rig`` at rest, merged into one rigidly bound mesh.

    Parameters
    ----------
    rig : Rig
    radius : float, metres, optional
        One capsule radius for every bone; default the body's radius per bone
        (:func:`~fvvgraph.proxy_body.bone_radius`).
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
    rest = rig.rest_positions
    names = [rig.layout.joints[i] for i in rig.order]
    bones = [(p, c) for p, c in rig.bones() if np.linalg.norm(rest[c] - rest[p]) >= 1e-3]
    vertices, faces, normals, joints = [], [], [], []
    base = 0
    if bones:
        radii = [radius if radius is not None else bone_radius(names[p], names[c])
                 for p, c in bones]
        body = ProxyBody.from_capsules([capsule(float(r), sections) for r in radii],
                                       np.asarray(radii))
        starts = np.stack([rest[p] for p, _ in bones])
        ends = np.stack([rest[c] for _, c in bones])
        posed, posed_normals = pose_body(body, starts, ends)
        owner = np.array([p for p, _ in bones], dtype=np.int64)[body.bone.astype(np.int64)]
        return ProxyMesh(posed, body.faces.astype(np.int64), posed_normals, owner)
    for k in range(rig.n_joints):
        sphere = trimesh.creation.icosphere(subdivisions=1, radius=radius or 0.03)
        sphere.apply_translation(rest[k])
        vertices.append(np.asarray(sphere.vertices, dtype=np.float64))
        faces.append(np.asarray(sphere.faces, dtype=np.int64) + base)
        normals.append(np.asarray(sphere.vertex_normals, dtype=np.float64))
        joints.append(np.full(len(sphere.vertices), k, dtype=np.int64))
        base += len(sphere.vertices)
    return ProxyMesh(np.concatenate(vertices), np.concatenate(faces), np.concatenate(normals),
                     np.concatenate(joints))
