"""Root transforms: where a walk puts each clip in the world, so the character walks on.

A root transform is a rigid floor motion ``W(p) = R_y(yaw) p + (x, 0, z)`` (yaw in radians about
+Y, counter-clockwise seen from above; metres). A walk starts with the identity (the first clip
stays where it was captured). Crossing a transition whose edge carries ``T`` (the transform that
lays the target clip over the source clip) composes ``W ← W ∘ T``: the target clip's matched
frame lands on the source clip's, and the character continues from there instead of snapping
back to where the target clip was captured.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from fvvgraph.canonical_math import cos_sin

__all__ = ["IDENTITY", "RootTransform"]


@dataclass(frozen=True)
class RootTransform:
    """``W(p) = R_y(yaw) p + (x, 0, z)``.

    Parameters
    ----------
    yaw : float, radians about +Y
    x, z : float, metres
    """

    yaw: float = 0.0
    x: float = 0.0
    z: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "yaw", float(self.yaw))
        object.__setattr__(self, "x", float(self.x))
        object.__setattr__(self, "z", float(self.z))

    def _cos_sin(self) -> tuple[float, float]:
        # Canonical (fvvgraph.canonical_math): where a walk puts a clip must not depend on the
        # CPU's cos and sin kernels.
        c, s = cos_sin(np.asarray(self.yaw))
        return float(c), float(s)

    def compose(self, other: RootTransform) -> RootTransform:
        """``self ∘ other``: apply ``other`` first, then ``self``."""
        c, s = self._cos_sin()
        # R_y(yaw) (x, 0, z) = (c x + s z, 0, -s x + c z)
        return RootTransform(self.yaw + other.yaw,
                             c * other.x + s * other.z + self.x,
                             -s * other.x + c * other.z + self.z)

    def inverse(self) -> RootTransform:
        """``W⁻¹`` with ``W ∘ W⁻¹ = identity``."""
        c, s = self._cos_sin()
        # R_y(-yaw) (-x, 0, -z)
        return RootTransform(-self.yaw, -(c * self.x - s * self.z), -(s * self.x + c * self.z))

    def matrix(self) -> np.ndarray:
        """``(4, 4) float64`` homogeneous matrix (column vectors)."""
        c, s = self._cos_sin()
        return np.array([[c, 0.0, s, self.x], [0.0, 1.0, 0.0, 0.0], [-s, 0.0, c, self.z],
                         [0.0, 0.0, 0.0, 1.0]])

    def apply(self, points: npt.ArrayLike) -> np.ndarray:
        """Transform ``points : (..., 3) float, metres`` (NaN stays NaN)."""
        p = np.asarray(points, dtype=np.float64)
        c, s = self._cos_sin()
        out = np.empty(p.shape, dtype=np.float64)
        out[..., 0] = c * p[..., 0] + s * p[..., 2] + self.x
        out[..., 1] = p[..., 1]
        out[..., 2] = -s * p[..., 0] + c * p[..., 2] + self.z
        return out

    def as_tuple(self) -> tuple[float, float, float]:
        """``(yaw, x, z)``."""
        return (self.yaw, self.x, self.z)


#: The transform that leaves everything where it is.
IDENTITY = RootTransform()
