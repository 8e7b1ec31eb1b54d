"""Per-block steps of the robust triangulation
(:mod:`fvvgraph.detector.triangulation.robust.solve`).

A block is a run of frames, all joints, flattened to ``n = frames x joints`` points. Its
observations (:class:`Views`) go through two steps, each writing its frames' slice of the shared
output arrays (so blocks can run in parallel threads):

* :func:`consensus_block` — camera-pair consensus under the fixed gate, one reweighted
  least-squares pass, and every observation's ray error there (what the noise-aware gate is
  estimated from, :mod:`~fvvgraph.detector.triangulation.robust.gate`);
* :func:`refine_block` — with the take's gate: left/right swap test, reweighted least squares,
  optional Levenberg–Marquardt, and the diagnostics.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from fvvgraph.cameras import CameraRig
from fvvgraph.detector.triangulation.robust.consensus import best_pair_candidates, detect_swaps
from fvvgraph.detector.triangulation.robust.rays import dot_centers, ray_errors_sq
from fvvgraph.detector.triangulation.robust.refine import irls_errors, lm_refine, uncertainty

__all__ = ["REASONS", "Views", "consensus_block", "refine_block", "views"]

#: Codes of the ``reasons`` output, by index: why a joint has no position.
REASONS = ("ok", "no_views", "one_view", "no_parallax", "no_consensus")
_OK, _NO_VIEWS, _ONE_VIEW, _NO_PARALLAX, _NO_CONSENSUS = range(len(REASONS))

#: A consensus supported by less than this share of the observations' confidence is retried.
_RETRY_SUPPORT = 0.5


@dataclass(frozen=True, eq=False)
class Views:
    """One block's observations, flattened to ``n = frames x joints`` points."""

    shape: tuple[int, int, int]  # (C, Fb, J)
    pix: np.ndarray  # (C, n, 2) raw pixels, NaN where not observed
    dirs: np.ndarray  # (C, n, 3) unit rays, zeros where not valid
    valid: np.ndarray  # (C, n) bool
    w_conf: np.ndarray  # (C, n) confidence, 0 where not valid
    dir_dot_center: np.ndarray  # (C, n) metres: dirs · camera centre


def views(pts: np.ndarray, conf: np.ndarray, observed: np.ndarray, rig: CameraRig, *,
          undistort: bool) -> Views:
    """A block's observations as rays.

    Parameters
    ----------
    pts : (C, Fb, J, 2) float, pixels
        Raw (distorted) 2D joints.
    conf : (C, Fb, J) float in [0, 1]
    observed : (C, Fb, J) bool
        Observations taking part (above the confidence cutoff, finite).
    rig : CameraRig
        The cameras, stacked.
    undistort : bool
        Remove lens distortion before casting rays.
    """
    C, Fb, J = observed.shape
    n = Fb * J
    pix = np.where(observed[..., None], pts, np.nan).reshape(C, n, 2)
    valid = observed.reshape(C, n)
    with np.errstate(invalid="ignore"):
        dirs = rig.rays(pix, undistort=undistort)
    # Undistortion can fail far outside the image (NaN): such an observation takes no part.
    valid = valid & np.isfinite(dirs).all(axis=-1)
    dirs = np.where(valid[..., None], dirs, 0.0)
    return Views((C, Fb, J), pix, dirs, valid, np.where(valid, conf.reshape(C, n), 0.0),
                  dot_centers(dirs, rig.centers))


def consensus_block(v: Views, rig: CameraRig, out: dict[str, np.ndarray], frames: slice, *,
                    gate: np.ndarray, seeds: int, min_parallax_deg: float) -> None:
    """Consensus points of ``frames`` and every observation's error after one IRLS pass.

    Writes ``out["positions"] (F, J, 3)`` (the consensus, metres), ``out["has_pair"] (F, J)``
    and ``out["residual"] (C, F, J)`` (ray errors, pixels, NaN where not valid) for ``frames``.
    ``gate`` is the fixed gate, ``(C,)`` pixels.
    """
    C, Fb, J = v.shape
    X0, has_pair, support, seeded = best_pair_candidates(
        v.dirs, v.w_conf, v.valid, rig, gate_px=gate, seeds=seeds,
        min_parallax_deg=min_parallax_deg, dir_dot_center=v.dir_dot_center)
    # Seeds can all be outliers or swapped (likelier the more there are): where the winner
    # explains less than half of the confidence, try again with the next most confident cameras.
    weak = (support < _RETRY_SUPPORT * v.w_conf.sum(axis=0)) & (v.valid.sum(axis=0) > seeds)
    if weak.any():
        X1, pair1, support1, _ = best_pair_candidates(
            v.dirs[:, weak], v.w_conf[:, weak], v.valid[:, weak], rig, gate_px=gate,
            seeds=seeds, min_parallax_deg=min_parallax_deg, exclude=seeded[:, weak],
            dir_dot_center=v.dir_dot_center[:, weak])
        better = support1 > support[weak]
        X0[weak] = np.where(better[:, None], X1, X0[weak])
        has_pair[weak] |= pair1
    # The noise is measured at a least-squares point, not at the consensus pair's midpoint:
    # that fits its own two cameras exactly, which biases a small rig's per-camera statistics.
    _, err2, _ = irls_errors(X0, v.dirs, v.w_conf, v.valid, rig, gate_px=gate,
                             scale_px=gate / 4.0, iterations=1, dir_dot_center=v.dir_dot_center)
    with np.errstate(invalid="ignore"):
        err = np.where(v.valid & np.isfinite(err2), np.sqrt(err2), np.nan)
    out["positions"][frames] = X0.reshape(Fb, J, 3)
    out["has_pair"][frames] = has_pair.reshape(Fb, J)
    out["residual"][:, frames] = err.reshape(C, Fb, J)


def refine_block(v: Views, rig: CameraRig, out: dict[str, np.ndarray], frames: slice, *,
                 gate: np.ndarray, scale: np.ndarray, noise: np.ndarray,
                 mirror: Sequence[int] | None, iterations: int, undistort: bool,
                 refine: bool) -> None:
    """Swap test, reweighted least squares and diagnostics of ``frames``, into ``out``.

    Starts from ``out["positions"]`` (the consensus of :func:`consensus_block`) and overwrites
    it; fills ``reproj``, ``unc``, ``reasons``, ``used``, ``swapped`` and ``residual`` (now the
    reprojection errors, pixels). ``gate``, ``scale`` (Cauchy) and ``noise`` (the take's 2D sigma)
    are ``(C,)`` pixels.
    """
    C, Fb, J = v.shape
    n = Fb * J
    X0 = out["positions"][frames].reshape(n, 3)
    has_pair = out["has_pair"][frames].reshape(n)
    pix, dirs, valid, w_conf, do = v.pix, v.dirs, v.valid, v.w_conf, v.dir_dot_center
    swapped = np.zeros((C, Fb, J), dtype=bool)
    if mirror is not None:
        swapped = detect_swaps(X0.reshape(Fb, J, 3), dirs.reshape(C, Fb, J, 3),
                               valid.reshape(C, Fb, J), rig, mirror, gate_px=gate,
                               noise_px=noise)
        if swapped.any():
            # Exchange the swapped observations with their twins' (a few per cent of them).
            c_idx, f_idx, j_idx = np.nonzero(swapped)
            cols = f_idx * J + j_idx
            twins = f_idx * J + np.asarray(mirror)[j_idx]

            def exchange(a: np.ndarray) -> np.ndarray:
                b = a.copy()
                b[c_idx, cols] = a[c_idx, twins]
                return b

            pix, dirs, do = exchange(pix), exchange(dirs), exchange(do)
            valid, w_conf = exchange(valid), exchange(w_conf)

    X, err2, solvable = irls_errors(X0, dirs, w_conf, valid, rig, gate_px=gate, scale_px=scale,
                                    iterations=iterations, dir_dot_center=do)
    if refine:
        inl = valid & (err2 < (gate ** 2)[:, None])
        w = np.where(inl, w_conf / (1.0 + err2 / (scale ** 2)[:, None]), 0.0)
        X = lm_refine(X, pix, w, rig)
        err2, _ = ray_errors_sq(np.nan_to_num(X), dirs, do, rig)
    have = np.isfinite(X[:, 0])
    used = valid & (err2 < (gate ** 2)[:, None]) & have[None, :]

    diff = rig.project(np.nan_to_num(X), distort=undistort) - pix
    residual = np.hypot(diff[..., 0], diff[..., 1])
    residual = np.where(valid & have[None, :], residual, np.nan)
    n_used = used.sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        reproj = np.where(used, residual, 0.0).sum(axis=0) / n_used
    reproj = np.where(have & (n_used > 0), reproj, np.nan)
    unc = uncertainty(X, np.where(used[..., None], dirs, 0.0), used, residual, rig)

    n_valid = valid.sum(axis=0)
    reasons = np.full(n, _OK, dtype=np.uint8)
    missing = ~have
    reasons[missing & (n_valid == 0)] = _NO_VIEWS
    reasons[missing & (n_valid == 1)] = _ONE_VIEW
    several = missing & (n_valid >= 2)
    reasons[several & ~has_pair] = _NO_PARALLAX
    reasons[several & has_pair & ~solvable] = _NO_CONSENSUS
    # Two or more agreeing cameras whose final normal matrix is singular: rays collinear after all.
    reasons[several & has_pair & solvable] = _NO_PARALLAX

    out["positions"][frames] = X.reshape(Fb, J, 3)
    out["reproj"][frames] = reproj.reshape(Fb, J)
    out["unc"][frames] = unc.reshape(Fb, J)
    out["reasons"][frames] = reasons.reshape(Fb, J)
    out["used"][:, frames] = used.reshape(C, Fb, J)
    out["swapped"][:, frames] = swapped
    out["residual"][:, frames] = residual.reshape(C, Fb, J)
