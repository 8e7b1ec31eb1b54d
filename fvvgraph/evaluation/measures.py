"""The measures every part of the evaluation takes: triangulation and scores per preset, AUCs
per clip pair and their means, 3D joint errors and left/right swaps against the landmarks."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

__all__ = ["Pair", "joint_error_mm", "mean_auc", "pair_aucs", "pair_scores", "round6",
           "triangulate"]

Pair = tuple[int, int]


def pair_aucs(
    ground_truth: dict[Pair, np.ndarray], scores: dict[Pair, np.ndarray]
) -> dict[Pair, float | None]:
    """AUC of each pair's scores against its binary ground truth (None where undefined)."""
    from fvvgraph.evaluation.groundtruth import binary_classification
    from fvvgraph.evaluation.roc import auc, pair_cells

    out: dict[Pair, float | None] = {}
    for (a, b), gt in ground_truth.items():
        cells = pair_cells(gt.shape[0], gt.shape[1], a == b)
        out[(a, b)] = auc(scores[(a, b)][cells], binary_classification(gt)[cells])
    return out


def mean_auc(aucs: dict[Pair, float | None], *, self_only: bool) -> float | None:
    """Mean of the defined AUCs over the self pairs (``self_only``) or over all pairs."""
    values = [v for (a, b), v in aucs.items() if v is not None and (a == b or not self_only)]
    return float(np.mean(values)) if values else None


def pair_scores(clips: Sequence[Any], pairs: Sequence[Pair], preset: Any
                ) -> dict[Pair, np.ndarray]:
    """The static score matrix ``S_s`` of each clip pair under ``preset``."""
    from fvvgraph.detector.matching.distance import frame_distances

    return {
        (a, b): frame_distances(clips[a], clips[a] if a == b else clips[b], preset)
        for a, b in pairs
    }


def triangulate(keypoints: Sequence[Any], cameras: Any, preset: Any) -> list[Any]:
    """Each take's keypoints triangulated with the preset's method and confidence cutoff."""
    from fvvgraph.detector.triangulation.triangulate import triangulate_keypoints

    out = []
    for kp in keypoints:
        options: dict[str, Any] = {"cutoff": preset.confidence_cutoff}
        if preset.triangulation == "robust":
            options["layout"] = kp.layout  # its left/right twins: the swap test
        clip, _ = triangulate_keypoints(
            kp, cameras, method=preset.triangulation, name=kp.take, **options
        )
        out.append(clip)
    return out


def joint_error_mm(clips: Sequence[Any], landmarks: Sequence[np.ndarray]) -> dict[str, Any]:
    """Mean and median 3D joint error (mm), the share of joints missing and of left/right pairs
    swapped, of triangulated ``clips`` against the true ``landmarks`` ``(F, 25, 3)`` of each."""
    errors = np.concatenate(
        [
            np.linalg.norm(c.positions - t, axis=-1).ravel()
            for c, t in zip(clips, landmarks, strict=True)
        ]
    )
    ok = np.isfinite(errors)
    return {
        "mean_joint_error_mm": round(float(errors[ok].mean()) * 1000, 3) if ok.any() else None,
        "median_joint_error_mm": round(float(np.median(errors[ok])) * 1000, 3)
        if ok.any()
        else None,
        "missing_joint_fraction": round(float(1 - ok.mean()), 6),
        "left_right_swapped_fraction": swapped_share(clips, landmarks),
    }


def swapped_share(clips: Sequence[Any], landmarks: Sequence[np.ndarray]) -> float | None:
    """Of the left/right joint pairs both triangulated, the share seen the wrong way round:
    each joint nearer its twin's true landmark than its own. A walk's self-similarity rests on
    which leg is forward, so a swapped pair reverses the very phase the detector scores."""
    swapped, total = 0, 0
    for c, t in zip(clips, landmarks, strict=True):
        mirror = np.asarray(c.layout.mirror)
        left = np.flatnonzero(mirror > np.arange(len(mirror)))
        right = mirror[left]
        p = c.positions
        own = np.linalg.norm(p[:, left] - t[:, left], axis=-1) + np.linalg.norm(
            p[:, right] - t[:, right], axis=-1)
        twin = np.linalg.norm(p[:, left] - t[:, right], axis=-1) + np.linalg.norm(
            p[:, right] - t[:, left], axis=-1)
        seen = np.isfinite(own) & np.isfinite(twin)
        swapped += int((twin[seen] < own[seen]).sum())
        total += int(seen.sum())
    return round(swapped / total, 6) if total else None


def round6(value: float | None) -> float | None:
    """``value`` rounded to 6 decimals (None stays None): the figures the report writes."""
    return None if value is None else round(float(value), 6)
