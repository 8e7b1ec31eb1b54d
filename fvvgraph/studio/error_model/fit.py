"""Fitting an :class:`~fvvgraph.studio.error_model.model.ErrorModel` to measured errors: robust
bias and spread per joint and view, swap rates per view and pair, and the three correlations.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from fvvgraph.studio.error_model.geometry import VIEWS, bone_parents, left_right_pairs, pair_name
from fvvgraph.studio.error_model.measure import ErrorSample, correlation, median_centred
from fvvgraph.studio.error_model.model import ErrorModel

__all__ = ["fit_error_model"]


#: 1.4826 × the median absolute deviation estimates a Gaussian's standard deviation.
_MAD = 1.4826


def fit_error_model(sample: ErrorSample, provenance: dict[str, Any] | None = None) -> ErrorModel:
    """Fit an :class:`ErrorModel` to measured errors (what is measured: the package docstring)."""
    rel, layout = sample.relative, sample.layout
    C, F, J = rel.shape[:3]
    camera_offsets = sample.camera_offsets()
    rel = rel - camera_offsets[:, None, None, :]
    view = np.broadcast_to(sample.view[..., None], (C, F, J))
    pairs = left_right_pairs(layout)
    paired = np.zeros(J, dtype=bool)
    for a, b in pairs:
        paired[a] = paired[b] = True
    # swaps are their own phenomenon: keep them out of bias and spread
    clean = np.where(sample.swapped[..., None], np.nan, rel)
    bias: dict[str, dict[str, tuple[float, float]]] = {}
    spread: dict[str, dict[str, tuple[float, float]]] = {}
    for j, name in enumerate(layout.joints):
        everywhere = clean[:, :, j].reshape(-1, 2)
        if np.isfinite(everywhere).all(axis=1).sum() < 10:
            continue  # never measured: the model gives it the median joint
        bias[name], spread[name] = {}, {}
        for k, v in enumerate(VIEWS):
            x = clean[:, :, j][view[:, :, j] == k]
            if np.isfinite(x).all(axis=1).sum() < 10:
                x = everywhere  # too few observations in this view: the joint's overall figures
            x = x[np.isfinite(x).all(axis=1)]
            med = np.median(x, axis=0)
            mad = _MAD * np.median(np.abs(x - med), axis=0)
            bias[name][v] = (round(float(med[0]), 6), round(float(med[1]), 6))
            spread[name][v] = (round(float(mad[0]), 6), round(float(mad[1]), 6))
    seen = np.isfinite(rel).all(axis=-1)
    swap_rate = {}
    for k, v in enumerate(VIEWS):
        sel = (view == k) & paired[None, None] & seen
        swap_rate[v] = round(float(sample.swapped[sel].mean()) if sel.any() else 0.0, 6)
    swap_pairs: dict[str, dict[str, float]] = {}
    held, swapped_then = 0, 0
    for a, b in pairs:
        both = seen[..., a] & seen[..., b]  # (C, F): the pair judged in that frame
        pair_swapped = sample.swapped[..., a] & both
        rates = {}
        for k, v in enumerate(VIEWS):
            sel = both & (sample.view == k)
            # too few observations: the view's rate over every pair
            rates[v] = (round(float(pair_swapped[sel].mean()), 6) if sel.sum() >= 10
                        else swap_rate[v])
        swap_pairs[pair_name(layout.joints[a], layout.joints[b])] = rates
        then = pair_swapped[:, :-1] & both[:, 1:]
        swapped_then += int(then.sum())
        held += int((then & pair_swapped[:, 1:]).sum())
    centred = median_centred(clean.reshape(C, F * J, 2)).reshape(C, F, J, 2)
    parent = bone_parents(layout)
    bone = [correlation(centred[:, :, j], centred[:, :, parent[j]]) for j in range(J)
            if parent[j] >= 0]
    time = correlation(centred[:, 1:], centred[:, :-1])
    offsets = np.where(sample.swapped[..., None], np.nan, sample.ray_offset)
    camera = []
    for a in range(C):
        for b in range(a + 1, C):
            near = np.abs(sample.view[a] - sample.view[b]) <= 1
            value = correlation(offsets[a][near], offsets[b][near])
            if value is not None:
                camera.append(value)
    return ErrorModel(
        bias=bias, spread=spread, swap_rate=swap_rate, swap_pairs=swap_pairs,
        # persistence needs swaps seen twice over: with fewer, frames are drawn independently
        swap_persistence=round(held / swapped_then, 6) if swapped_then >= 10 else None,
        rho_bone=round(float(np.median([b for b in bone if b is not None])) if bone else 0.0, 6),
        rho_time=round(time or 0.0, 6),
        rho_camera=round(max(0.0, float(np.median(camera))) if camera else 0.0, 6),
        provenance={**(provenance or {}),
                    "camera_offsets_removed": [[round(float(v), 6) for v in o]
                                               for o in camera_offsets],
                    "views_measured": {v: int((sample.view == k).sum())
                                       for k, v in enumerate(VIEWS)}},
    )
