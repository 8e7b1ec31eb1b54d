"""Synthetic camera rigs and detections for triangulation tests and benchmarks.

A ring of inward-facing pinhole cameras around a BODY_25 performer who sways and walks slowly;
detections are the exact projections plus Gaussian pixel noise, a share of gross outliers (uniform
over the image, with confidences as high as the good ones, so a confidence cutoff cannot remove
them) and a share of left/right swaps (a camera reporting a pair of joints the wrong way round).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fvvgraph.cameras import Camera
from fvvgraph.skeleton import BODY_25, SkeletonLayout

__all__ = ["Detections", "look_at_camera", "observe", "performer", "ring_rig"]

# A standing BODY_25 performer, metres, Y up, facing +Z (the performer's left is +X).
_TEMPLATE = {
    "Nose": (0.0, 1.62, 0.10), "Neck": (0.0, 1.45, 0.0), "RShoulder": (-0.19, 1.43, 0.0),
    "RElbow": (-0.24, 1.15, 0.02), "RWrist": (-0.26, 0.90, 0.08), "LShoulder": (0.19, 1.43, 0.0),
    "LElbow": (0.24, 1.15, 0.02), "LWrist": (0.26, 0.90, 0.08), "MidHip": (0.0, 0.95, 0.0),
    "RHip": (-0.10, 0.93, 0.0), "RKnee": (-0.11, 0.50, 0.03), "RAnkle": (-0.12, 0.08, 0.0),
    "LHip": (0.10, 0.93, 0.0), "LKnee": (0.11, 0.50, 0.03), "LAnkle": (0.12, 0.08, 0.0),
    "REye": (-0.035, 1.66, 0.08), "LEye": (0.035, 1.66, 0.08), "REar": (-0.075, 1.64, 0.0),
    "LEar": (0.075, 1.64, 0.0), "LBigToe": (0.13, 0.02, 0.17), "LSmallToe": (0.17, 0.02, 0.14),
    "LHeel": (0.12, 0.03, -0.05), "RBigToe": (-0.13, 0.02, 0.17),
    "RSmallToe": (-0.17, 0.02, 0.14), "RHeel": (-0.12, 0.03, -0.05),
}


# Y-up rig coordinates -> a world whose up is "y" or "z" (for z: (x, y, z) -> (z, x, y)).
_TO_WORLD = {"y": np.eye(3), "z": np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])}


def look_at_camera(name: str, position: np.ndarray, target: np.ndarray, up: np.ndarray, *,
                   focal: float, size: tuple[int, int],
                   dist: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0, 0.0)) -> Camera:
    """A pinhole camera at ``position`` (metres) looking at ``target``, image-up along ``up``."""
    forward = target - position
    forward = forward / np.linalg.norm(forward)
    down = -(up - (up @ forward) * forward)
    down = down / np.linalg.norm(down)
    right = np.cross(down, forward)
    R = np.stack([right, down, forward])
    K = np.array([[focal, 0.0, size[0] / 2.0], [0.0, focal, size[1] / 2.0], [0.0, 0.0, 1.0]])
    return Camera(name, K, R, -R @ position, np.asarray(dist, dtype=np.float64), size)


def ring_rig(n_cameras: int = 50, *, radius: float = 4.0, size: tuple[int, int] = (2048, 2048),
             focal: float = 1400.0, up: str = "y", rng: np.random.Generator | int | None = 0,
             dist: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0, 0.0)) -> list[Camera]:
    """``n_cameras`` cameras on a ring of ``radius`` metres, heights 0.4–2.6 m, facing the centre.

    ``up`` names the world's up axis (``"y"``: fvvgraph's convention, ``"z"``: Qualisys/Pose2Sim):
    the rig is built Y-up and its world rotated so that up becomes that axis.
    """
    gen = np.random.default_rng(rng)
    to_world = _TO_WORLD[up]
    cams = []
    for c in range(n_cameras):
        angle = 2 * np.pi * c / n_cameras + gen.uniform(-0.02, 0.02)
        height = 0.4 + 2.2 * ((c * 7) % n_cameras) / max(n_cameras - 1, 1)
        position = np.array([radius * np.cos(angle), height, radius * np.sin(angle)])
        target = np.array([0.0, 0.9, 0.0]) + gen.normal(0.0, 0.05, 3)
        cams.append(look_at_camera(
            f"cam{c + 1:02d}", to_world @ position, to_world @ target,
            to_world @ np.array([0.0, 1.0, 0.0]), focal=focal, size=size, dist=dist,
        ))
    return cams


def performer(n_frames: int, *, fps: float = 30.0, rng: np.random.Generator | int | None = 0,
              layout: SkeletonLayout = BODY_25) -> np.ndarray:
    """``(F, J, 3)`` metres, Y up: a BODY_25 performer swaying, moving limbs, drifting slowly."""
    gen = np.random.default_rng(rng)
    template = np.array([_TEMPLATE[name] for name in layout.joints])
    t = np.arange(n_frames)[:, None] / fps
    phase = gen.uniform(0, 2 * np.pi, (1, layout.n_joints))
    wobble = 0.04 * np.stack([np.sin(2.1 * t + phase), 0.5 * np.sin(1.3 * t + 2 * phase),
                              np.cos(1.7 * t + phase)], axis=-1)
    drift = np.concatenate([0.3 * np.sin(0.4 * t), 0 * t, 0.3 * np.cos(0.3 * t) - 0.3], axis=-1)
    return template[None] + wobble + drift[:, None, :]


@dataclass(frozen=True)
class Detections:
    """Synthetic 2D detections: ``points (C, F, J, 2)`` px, ``confidence (C, F, J)``, and the truth
    of what was corrupted: ``outlier (C, F, J)`` and ``swapped (C, F, J)`` (both joints marked)."""

    points: np.ndarray
    confidence: np.ndarray
    outlier: np.ndarray
    swapped: np.ndarray


def observe(cameras: list[Camera], positions: np.ndarray, *, noise_px: float = 2.0,
            outlier_rate: float = 0.0, swap_rate: float = 0.0,
            rng: np.random.Generator | int | None = 0, layout: SkeletonLayout = BODY_25,
            up: str = "y") -> Detections:
    """Project ``positions (F, J, 3)`` (metres, Y up; turned to the rig's ``up``), corrupt them."""
    gen = np.random.default_rng(rng)
    to_world = _TO_WORLD[up]
    world = positions @ to_world.T
    pts = np.stack([cam.project(world) for cam in cameras])
    C, F, J = pts.shape[:3]
    pts = pts + gen.normal(0.0, noise_px, pts.shape)
    conf = gen.uniform(0.6, 1.0, (C, F, J))
    swapped = np.zeros((C, F, J), dtype=bool)
    pairs = [(j, m) for j, m in enumerate(layout.mirror) if m > j]
    for j, m in pairs:
        hit = gen.random((C, F)) < swap_rate
        pts[hit, j], pts[hit, m] = pts[hit, m].copy(), pts[hit, j].copy()
        swapped[hit, j] = swapped[hit, m] = True
    outlier = gen.random((C, F, J)) < outlier_rate
    sizes = np.array([cam.size for cam in cameras], dtype=np.float64)[:, None, None, :]
    junk = gen.uniform(0.0, 1.0, pts.shape) * sizes
    pts = np.where(outlier[..., None], junk, pts)
    return Detections(pts, conf, outlier, swapped & ~outlier)
