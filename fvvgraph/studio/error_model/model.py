"""The fitted error model and its simulation: Gaussian errors with each joint's and view's bias
and spread, correlated along the kinematic tree, over time and between cameras, and left/right
pairs swapped as a two-state chain over frames.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from fvvgraph.skeleton import SkeletonLayout
from fvvgraph.studio.error_model.geometry import (
    BACK_ABOVE_DEG,
    FRONT_BELOW_DEG,
    VIEWS,
    bone_parents,
    left_right_pairs,
    pair_name,
    tree_order,
)

__all__ = ["ERROR_MODEL_FORMAT", "ERROR_MODEL_VERSION", "ErrorModel"]


ERROR_MODEL_FORMAT = "fvvgraph.error_model"
ERROR_MODEL_VERSION = 1


@dataclass(frozen=True)
class ErrorModel:
    """The fitted structure of 2D detection errors (see :mod:`fvvgraph.studio.error_model`).

    Parameters
    ----------
    bias : dict joint -> view -> (x, y)
        Median relative error (fraction of the apparent height).
    spread : dict joint -> view -> (x, y)
        Robust standard deviation of the relative error, per coordinate.
    swap_rate : dict view -> float
        Probability that a left/right pair is seen the wrong way round, per pair, camera, frame.
    rho_bone, rho_time, rho_camera : float
        Correlations along a bone, over one frame, and between cameras.
    provenance : dict
        What it was fitted on and how.
    swap_pairs : dict pair -> view -> float
        The swap rate of each left/right pair (named by :func:`pair_name`, ``"LHip|RHip"``) by
        view; pairs it lacks take ``swap_rate``.
    swap_persistence : float, optional
        Probability that a swapped pair is still swapped in the next frame (None: frames drawn
        independently).
    """

    bias: dict[str, dict[str, tuple[float, float]]]
    spread: dict[str, dict[str, tuple[float, float]]]
    swap_rate: dict[str, float]
    rho_bone: float
    rho_time: float
    rho_camera: float
    provenance: dict[str, Any] = field(default_factory=dict)
    swap_pairs: dict[str, dict[str, float]] = field(default_factory=dict)
    swap_persistence: float | None = None

    def pair_rates(self, layout: SkeletonLayout) -> np.ndarray:
        """``(P, 3 views)`` swap rate of each of ``layout``'s left/right pairs."""
        names = layout.joints
        out = np.empty((len(left_right_pairs(layout)), len(VIEWS)))
        for k, (a, b) in enumerate(left_right_pairs(layout)):
            rates = self.swap_pairs.get(pair_name(names[a], names[b]), self.swap_rate)
            out[k] = [rates[v] for v in VIEWS]
        return out

    def _table(self, table: dict[str, dict[str, tuple[float, float]]],
               layout: SkeletonLayout) -> np.ndarray:
        """``(J, 3 views, 2)`` for ``layout``; joints the model lacks take the median joint."""
        known = np.array([[table[j][v] for v in VIEWS] for j in sorted(table)])
        fallback = np.median(known, axis=0)
        out = np.empty((layout.n_joints, len(VIEWS), 2))
        for k, name in enumerate(layout.joints):
            out[k] = [table[name][v] for v in VIEWS] if name in table else fallback
        return out

    def sample(self, view: np.ndarray, height_px: np.ndarray, layout: SkeletonLayout,
               rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """Draw errors for ``C`` cameras, ``F`` frames of ``layout``.

        Parameters
        ----------
        view : (C, F) int
            View index per camera and frame (-1 taken as side).
        height_px : (C, F) float
            Apparent height of the performer, pixels.
        layout : SkeletonLayout
        rng : numpy.random.Generator

        Returns
        -------
        errors : (C, F, J, 2) float, pixels
        swap : (C, F, P) bool
            Which of ``layout``'s left/right pairs (:meth:`left_right_pairs`) are swapped.
        """
        C, F = view.shape
        J = layout.n_joints
        v = np.where(view < 0, 1, view)
        bias = self._table(self.bias, layout)[:, v]      # (J, C, F, 2)
        spread = self._table(self.spread, layout)[:, v]
        # unit Gaussian field correlated between cameras (shared part), over time and along bones
        shared = rng.standard_normal((F, J, 2))
        own = rng.standard_normal((C, F, J, 2))
        rc = float(np.clip(self.rho_camera, 0.0, 0.99))
        z = np.sqrt(rc) * shared[None] + np.sqrt(1.0 - rc) * own
        rt = float(np.clip(self.rho_time, 0.0, 0.99))
        for f in range(1, F):
            z[:, f] = rt * z[:, f - 1] + np.sqrt(1.0 - rt * rt) * z[:, f]
        rb = float(np.clip(self.rho_bone, 0.0, 0.99))
        parent = bone_parents(layout)
        for j in tree_order(layout):
            if parent[j] >= 0:
                z[:, :, j] = rb * z[:, :, parent[j]] + np.sqrt(1.0 - rb * rb) * z[:, :, j]
        rel = np.moveaxis(bias, 0, 2) + np.moveaxis(spread, 0, 2) * z
        errors = rel * height_px[..., None, None]
        rate = np.moveaxis(self.pair_rates(layout)[:, v], 0, -1)  # (C, F, P)
        draw = rng.random(rate.shape)
        if self.swap_persistence is None:
            return errors, draw < rate
        # A two-state chain per camera and pair whose share of swapped frames stays ``rate``:
        # a swap holds with probability ``hold`` and begins with ``(1 - hold) rate / (1 - rate)``.
        hold = float(np.clip(self.swap_persistence, 0.0, 1.0))
        with np.errstate(divide="ignore", invalid="ignore"):
            begin = np.clip(np.where(rate < 1.0, (1.0 - hold) * rate / (1.0 - rate), 1.0),
                            0.0, 1.0)
        swap = np.empty(rate.shape, dtype=bool)
        swap[:, 0] = draw[:, 0] < rate[:, 0]
        for f in range(1, F):
            swap[:, f] = draw[:, f] < np.where(swap[:, f - 1], hold, begin[:, f])
        return errors, swap

    def to_dict(self) -> dict[str, Any]:
        return {
            "format": ERROR_MODEL_FORMAT, "version": ERROR_MODEL_VERSION,
            "views": {"front": f"< {FRONT_BELOW_DEG:g} deg", "back": f"> {BACK_ABOVE_DEG:g} deg",
                      "side": "between"},
            "bias": {j: {v: list(xy) for v, xy in d.items()} for j, d in self.bias.items()},
            "spread": {j: {v: list(xy) for v, xy in d.items()} for j, d in self.spread.items()},
            "swap_rate": self.swap_rate, "rho_bone": self.rho_bone, "rho_time": self.rho_time,
            "rho_camera": self.rho_camera, "provenance": self.provenance,
            **({"swap_pairs": self.swap_pairs} if self.swap_pairs else {}),
            **({"swap_persistence": self.swap_persistence}
               if self.swap_persistence is not None else {}),
        }
