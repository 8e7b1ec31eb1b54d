"""Which landmarks each camera sees: rays from the camera to the landmark, cast on the avatar.

A landmark is **hidden** in a camera when the avatar's mesh lies between the camera centre and
the landmark. Joint landmarks sit inside the body, so the pieces that contain the joint (the
limb around an elbow, the pelvis around a hip) never hide it — only other parts of the body do,
which is when OpenPose loses a joint: an arm behind the torso, the far leg behind the near one.
Surface landmarks (nose, eyes, ears, toes, heels) lie on the mesh, so every piece may hide them
and a ``tolerance`` lets the ray end just short of the surface they are on (the back of the head
hides the nose; the nose does not hide itself).

Rays are culled per body piece by the piece's bounding sphere, then tested against the piece's
triangles (Möller–Trumbore; see :mod:`fvvgraph.studio._raycast`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from fvvgraph.cameras import Camera, CameraSet
from fvvgraph.errors import InputError
from fvvgraph.studio._raycast import first_hit, segment_sphere_overlap
from fvvgraph.studio.avatar import Avatar

__all__ = ["visibility"]


def visibility(
    avatar: Avatar,
    meshes: np.ndarray,
    landmarks: np.ndarray,
    cameras: Sequence[Camera] | CameraSet,
    *,
    tolerance: float = 0.01,
    progress: Callable[[int], None] | None = None,
) -> np.ndarray:
    """Whether each landmark is unobstructed from each camera, frame by frame.

    Parameters
    ----------
    avatar : Avatar
    meshes : (F, V, 3) float, metres
        The avatar's posed vertices (:func:`~fvvgraph.studio.avatar.skin`).
    landmarks : (F, L, 3) float, metres
        The landmarks (:func:`~fvvgraph.studio.avatar.landmark_positions`).
    cameras : C cameras
    tolerance : float, metres
        A hit closer than this to the landmark does not hide it.
    progress : callable, optional
        Called with 1 after each frame.

    Returns
    -------
    (C, F, L) bool: True where the landmark is visible (in front of the camera and unobstructed;
    whether it falls inside the image is the detector simulation's business).
    """
    cams = list(cameras.values()) if isinstance(cameras, CameraSet) else list(cameras)
    verts = np.asarray(meshes, dtype=np.float64)
    lms = np.asarray(landmarks, dtype=np.float64)
    if verts.ndim != 3 or verts.shape[1:] != (avatar.n_vertices, 3):
        raise InputError(
            f"visibility: 'meshes' must be (F, {avatar.n_vertices}, 3), got {verts.shape}"
        )
    if lms.ndim != 3 or lms.shape[0] != verts.shape[0] or lms.shape[2] != 3:
        raise InputError(
            f"visibility: 'landmarks' must be (F={verts.shape[0]}, L, 3), got {lms.shape}"
        )
    if not (tolerance >= 0):
        raise InputError(f"visibility: 'tolerance' must be >= 0 metres, got {tolerance!r}")
    C, F, L = len(cams), lms.shape[0], lms.shape[1]
    home = np.asarray(avatar.landmark_home)
    if home.shape[0] != L:
        raise InputError(f"visibility: avatar has {home.shape[0]} landmarks, 'landmarks' has {L}")
    centers = np.stack([cam.center for cam in cams])  # (C, 3)
    in_front = np.stack([cam.to_camera(lms)[..., 2] > 0 for cam in cams])  # (C, F, L)
    part_faces = avatar.part_faces()
    faces = avatar.faces
    visible = np.ones((C, F, L), dtype=bool)
    origins = np.repeat(centers, L, axis=0)  # ray r = (camera r // L, landmark r % L)
    lm_index = np.tile(np.arange(L), C)
    for f in range(F):
        ends = np.tile(lms[f], (C, 1))
        direction = ends - origins
        length = np.linalg.norm(direction, axis=1)
        # stop the segment `tolerance` short of the landmark
        with np.errstate(invalid="ignore", divide="ignore"):
            t_stop = np.where(length > 0, 1.0 - tolerance / length, 0.0)
        hidden = np.zeros(C * L, dtype=bool)
        for p, fidx in enumerate(part_faces):
            if fidx.size == 0:
                continue
            tri = verts[f][faces[fidx]]
            pts = tri.reshape(-1, 3)
            center = pts.mean(axis=0)
            radius = float(np.sqrt(((pts - center) ** 2).sum(axis=1).max()))
            cand = ~hidden & ~home[lm_index, p]
            cand &= segment_sphere_overlap(origins, ends, center, radius)
            rows = np.flatnonzero(cand)
            if rows.size == 0:
                continue
            t = first_hit(origins[rows], direction[rows], tri)
            hidden[rows[t < t_stop[rows]]] = True
        visible[:, f, :] = ~hidden.reshape(C, L)
        if progress is not None:
            progress(1)
    return visible & in_front
