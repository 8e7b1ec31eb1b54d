"""Secondary motion on the avatar: a spring-lagged skirt that moves the mesh, not the skeleton.

The paper's own future work (§7): clothing and hair move with a lag of their own, so two frames
with the same skeleton can have different meshes, and the skeleton-only detector cannot see it.
:func:`skirt_vertices` hangs a skirt from the hips: rings of vertices from just above the hip
joints down to the knees, flaring out. Each vertex is pulled towards where a skirt rigidly
attached to the hips would hold it by a damped spring, stiffer at the waistband (which is
rigid) and softer towards the hem, so the hem swings behind turns, starts and stops. The
vertices join the ground-truth mesh with a density equal to the body's (vertices per square
metre), so the skirt weighs in the paper's mean-over-vertices distance as its area does.

The skirt changes the ground truth only: the simulated detections come from the skeleton, and
the cloth is taken as too thin to hide a joint from a camera (its occlusion is not modelled).

The integration is semi-implicit Euler with a fixed number of substeps per frame, elementwise
IEEE arithmetic only, so the same clip gives the same vertices on any CPU.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from fvvgraph.errors import InputError
from fvvgraph.studio.avatar import Avatar

__all__ = ["SECONDARY_KINDS", "Skirt", "skirt_rest_vertices", "skirt_vertices"]

#: Secondary motions :func:`fvvgraph.evaluation.run.evaluate` knows (``None``: none).
SECONDARY_KINDS = ("skirt",)


@dataclass(frozen=True)
class Skirt:
    """How the skirt hangs and swings.

    Parameters
    ----------
    rings : int
        Rings of vertices from the waistband (ring 0, rigid) to the hem.
    above_hips : float, metres
        Height of the waistband above the hip joints.
    flare : float
        Hem radius over waistband radius.
    waist_margin : float, metres
        Waistband radius beyond the hip joints' half-width (the flesh around them).
    frequency : float, Hz
        Natural frequency of the ring just below the waistband; ring ``k`` has
        ``frequency / k`` (a hem of a knee-length skirt swings at about 1 Hz).
    damping : float
        Damping ratio of every ring's spring (1: critically damped).
    substeps : int
        Integration steps per frame.
    """

    rings: int = 6
    above_hips: float = 0.06
    flare: float = 1.35
    waist_margin: float = 0.06
    frequency: float = 4.0
    damping: float = 0.25
    substeps: int = 8

    def __post_init__(self) -> None:
        if self.rings < 2:
            raise InputError(f"skirt: 'rings' must be at least 2, got {self.rings}")
        if self.substeps < 1:
            raise InputError(f"skirt: 'substeps' must be at least 1, got {self.substeps}")
        for name in ("frequency", "flare"):
            if not getattr(self, name) > 0:
                raise InputError(f"skirt: {name!r} must be > 0, got {getattr(self, name)!r}")
        if not self.damping >= 0:
            raise InputError(f"skirt: 'damping' must be >= 0, got {self.damping!r}")

    def to_dict(self) -> dict[str, Any]:
        return {"kind": "skirt", **asdict(self)}


def _body_area(avatar: Avatar) -> float:
    """The bind-pose mesh's area, m² (elementwise products and an exactly rounded sum, so the
    skirt's vertex count is the same on every CPU)."""
    v = avatar.vertices[avatar.faces]
    n = np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])
    return 0.5 * math.fsum(np.sqrt(n[:, 0] * n[:, 0] + n[:, 1] * n[:, 1] + n[:, 2] * n[:, 2]))


def skirt_rest_vertices(avatar: Avatar, skirt: Skirt = Skirt()) -> tuple[np.ndarray, np.ndarray]:
    """The skirt on the avatar's bind pose, and the ring of each vertex.

    Returns
    -------
    vertices : (S, 3) float64, metres
        Rings from the waistband down to the knees, as many around as keeps the body's vertex
        density over the skirt's area.
    ring : (S,) int64
        0 for the waistband, ``rings - 1`` for the hem.
    """
    idx = {n: avatar.layout.index(n) for n in ("Hips", "LeftUpLeg", "RightUpLeg", "LeftLeg",
                                                 "RightLeg")}
    bind = avatar.bind_positions
    hips = bind[idx["Hips"]]
    half_width = 0.5 * float(np.linalg.norm(bind[idx["LeftUpLeg"]] - bind[idx["RightUpLeg"]]))
    top_y = float(0.5 * (bind[idx["LeftUpLeg"], 1] + bind[idx["RightUpLeg"], 1])) + skirt.above_hips
    hem_y = float(0.5 * (bind[idx["LeftLeg"], 1] + bind[idx["RightLeg"], 1]))
    r_top = half_width + skirt.waist_margin
    r_hem = r_top * skirt.flare
    slant = float(np.hypot(top_y - hem_y, r_hem - r_top))
    area = np.pi * (r_top + r_hem) * slant
    density = avatar.n_vertices / _body_area(avatar)
    around = max(8, round(density * area / skirt.rings))
    t = np.linspace(0.0, 1.0, skirt.rings)
    angle = 2.0 * np.pi * np.arange(around) / around
    radius = r_top + (r_hem - r_top) * t
    y = top_y + (hem_y - top_y) * t
    verts = np.empty((skirt.rings, around, 3))
    verts[..., 0] = hips[0] + radius[:, None] * np.cos(angle)[None, :]
    verts[..., 1] = y[:, None]
    verts[..., 2] = hips[2] + radius[:, None] * np.sin(angle)[None, :]
    ring = np.repeat(np.arange(skirt.rings), around)
    return verts.reshape(-1, 3), ring


def skirt_vertices(avatar: Avatar, positions: np.ndarray, fps: float,
                   skirt: Skirt = Skirt()) -> np.ndarray:
    """The skirt's vertices over a clip: spring-lagged behind a skirt rigid with the hips.

    Parameters
    ----------
    avatar : Avatar
    positions : (F, J, 3) float, metres
        The avatar's skeleton over the clip (scaled, as :func:`~fvvgraph.studio.skinning.skin`
        takes it).
    fps : float
        Frames per second of the clip (the springs' time base).
    skirt : Skirt

    Returns
    -------
    (F, S, 3) float64, metres; frame 0 hangs at rest on the hips.
    """
    from fvvgraph.studio.skinning import joint_transforms

    if not fps > 0:
        raise InputError(f"skirt: fps must be > 0, got {fps!r}")
    rest, ring = skirt_rest_vertices(avatar, skirt)
    pos = np.asarray(positions, dtype=np.float64)
    h = avatar.layout.index("Hips")
    Q = joint_transforms(avatar, pos)[:, h]  # (F, 3, 3)
    local = rest - avatar.bind_positions[h]
    # where a skirt sewn rigidly to the hips would be: Q (x - bind) + p, written out per
    # component so that no BLAS kernel decides the bits
    target = (Q[:, None, :, 0] * local[None, :, 0, None]
              + Q[:, None, :, 1] * local[None, :, 1, None]
              + Q[:, None, :, 2] * local[None, :, 2, None]) + pos[:, h][:, None, :]
    F = target.shape[0]
    omega = 2.0 * np.pi * skirt.frequency / np.maximum(ring, 1)  # (S,) rad/s
    free = ring > 0
    k = (omega**2)[:, None]
    c = (2.0 * skirt.damping * omega)[:, None]
    dt = 1.0 / (fps * skirt.substeps)
    out = np.empty_like(target)
    x = target[0].copy()
    v = np.zeros_like(x)
    out[0] = x
    for f in range(1, F):
        a_target, b_target = target[f - 1], target[f]
        target_v = (b_target - a_target) * fps
        for s in range(1, skirt.substeps + 1):
            goal = a_target + (b_target - a_target) * (s / skirt.substeps)
            acc = k * (goal - x) - c * (v - target_v)
            v = v + acc * dt
            x = x + v * dt
        x[~free] = b_target[~free]
        v[~free] = target_v[~free]
        out[f] = x
    return out
