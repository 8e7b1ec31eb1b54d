"""The proxy body: one capsule per bone, the same in the player's preview and in every export.

Proxies stand in for the reconstructed performer while the graph is designed: thick enough to
judge silhouettes and contacts, cheap enough to draw every frame. The body is built once per
layout (trimesh capsules, a radius per bone from its joints' names) in each bone's local frame,
+Y from the bone's start joint to its end joint: the player poses it per frame on the GPU, the
exports pose it at rest (:func:`pose_body`) and bind each capsule to the joint that aims it.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from fvvgraph.errors import InputError
from fvvgraph.skeleton import SkeletonLayout

__all__ = [
    "ProxyBody",
    "bone_frames",
    "bone_radii",
    "bone_radius",
    "capsule",
    "pose_body",
    "proxy_body",
]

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



@dataclass(frozen=True, eq=False)
class ProxyBody:
    """All capsules of a layout's bones in one mesh; each vertex knows its bone and its end.

    A vertex's world position is ``start[b] + end_weight * (end[b] - start[b]) + R[b] @ offset``
    where ``R[b]`` turns local +Y onto the bone's direction: caps stay round whatever the
    bone's length, so one mesh serves every frame.

    Parameters
    ----------
    offsets : (V, 3) float64, metres
        Vertex position relative to the centre of its cap, in the bone's local frame.
    normals : (V, 3) float64
        Local-frame normals.
    bone : (V,) float64
        Index of the vertex's bone in ``layout.bones`` (float for the vertex buffer).
    end_weight : (V,) float64 in {0, 1}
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

    @classmethod
    def from_capsules(cls, parts: list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]],
                      radii: np.ndarray) -> ProxyBody:
        """One body from :func:`capsule` parts, bone ``b`` being ``parts[b]``."""
        offsets, normals, ends, bones, faces = [], [], [], [], []
        base = 0
        for b, (off, nrm, end, fc) in enumerate(parts):
            offsets.append(off)
            normals.append(nrm)
            ends.append(end)
            bones.append(np.full(len(off), b, dtype=np.float64))
            faces.append(fc + base)
            base += len(off)
        return cls(
            offsets=np.ascontiguousarray(np.concatenate(offsets)),
            normals=np.ascontiguousarray(np.concatenate(normals)),
            bone=np.ascontiguousarray(np.concatenate(bones)),
            end_weight=np.ascontiguousarray(np.concatenate(ends)),
            faces=np.concatenate(faces).astype(np.uint32),
            radii=np.asarray(radii, dtype=np.float64),
        )


def capsule(radius: float, count: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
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


def bone_radius(start: str, end: str, scale: float = 1.0) -> float:
    """Capsule radius, metres, of the bone from joint ``start`` to joint ``end`` (by name).

    A bone takes the radius its *end* joint's name calls for (the shin ends at the ankle, the
    thigh at the knee); failing that, its start joint's; names no rule knows get 0.04 m.
    """
    for name in (end, start):
        for keys, radius in _RADIUS_RULES:
            if any(k.lower() in name.lower() for k in keys):
                return radius * float(scale)
    return 0.04 * float(scale)


def bone_radii(layout: SkeletonLayout, scale: float = 1.0) -> np.ndarray:
    """:func:`bone_radius` of every bone of ``layout``, ``(B,) float64`` metres."""
    return np.array([bone_radius(layout.joints[s], layout.joints[e], scale)
                     for s, e in layout.bones], dtype=np.float64)


def bone_frames(directions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Local axes ``(x, y, z)`` of bones whose unit directions are ``directions (..., 3)``.

    ``y`` is the direction; ``x = y × ref`` (normalised) with ``ref`` +Z, or +X for a bone within
    about 26° of Z; ``z = x × y``. A zero direction gives zero axes. The player's proxy shader
    and :func:`pose_body` both use these frames, so the preview and the exports draw one body.
    """
    d = np.asarray(directions, dtype=np.float64)
    ref = np.where(np.abs(d[..., 2:3]) < 0.9, [0.0, 0.0, 1.0], [1.0, 0.0, 0.0])
    u = np.cross(d, ref)
    norm = np.linalg.norm(u, axis=-1, keepdims=True)
    u = np.divide(u, norm, out=np.zeros_like(u), where=norm > 0)
    return u, d, np.cross(u, d)


def pose_body(body: ProxyBody, starts: np.ndarray,
              ends: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World vertices and normals of ``body`` with its bones from ``starts`` to ``ends (B, 3)``.

    Caps stay round and sit on the joints; a bone shorter than 1 mm keeps +Y as its axis.
    """
    starts = np.asarray(starts, dtype=np.float64)
    ends = np.asarray(ends, dtype=np.float64)
    axis = ends - starts
    length = np.linalg.norm(axis, axis=1, keepdims=True)
    unit = np.where(length > 1e-3, axis / np.maximum(length, 1e-300), (0.0, 1.0, 0.0))
    x_axis, y_axis, z_axis = (a[body.bone.astype(np.int64)] for a in bone_frames(unit))
    bone = body.bone.astype(np.int64)

    def to_world(local: np.ndarray) -> np.ndarray:
        local = local.astype(np.float64)
        return (x_axis * local[:, 0:1] + y_axis * local[:, 1:2] + z_axis * local[:, 2:3])

    w = body.end_weight.astype(np.float64)[:, None]
    vertices = starts[bone] + w * axis[bone] + to_world(body.offsets)
    normals = to_world(body.normals)
    return vertices, normals / np.linalg.norm(normals, axis=1, keepdims=True)


def proxy_body(layout: SkeletonLayout, *, scale: float = 1.0, count: int = 8) -> ProxyBody:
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
    return _proxy_body_cached(layout, float(scale), int(count))


@lru_cache(maxsize=8)
def _proxy_body_cached(layout: SkeletonLayout, scale: float, count: int) -> ProxyBody:
    radii = bone_radii(layout, scale)
    return ProxyBody.from_capsules([capsule(float(r), count) for r in radii], radii)
