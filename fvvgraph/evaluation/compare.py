"""Rendered against simulated detections of one subset of cameras and clips.

The same ground truth, triangulation and scores for both: what differs is where the 2D
keypoints come from — a pose model on images of the drawn performer
(:mod:`fvvgraph.evaluation.render`), or the error model on the avatar's landmarks
(:mod:`fvvgraph.studio.detections`). Joint errors and left/right swaps of each are taken against
its own truth: the drawn body's landmarks (:func:`fvvgraph.studio.person.person_landmarks`) for
the rendered ones, the avatar's for the simulated ones (the two differ only in the surface
points: eyes, ears, nose, toes, heels).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from fvvgraph.errors import InputError
from fvvgraph.evaluation.measures import (
    Pair,
    joint_error_mm,
    mean_auc,
    pair_aucs,
    pair_scores,
    round6,
    triangulate,
)

__all__ = ["RenderedSubset", "compare_modes", "even_picks", "render_subset", "simulate_subset"]


def even_picks(n_rig: int, n: int) -> np.ndarray:
    """Indices of ``n`` cameras spread evenly around a rig of ``n_rig`` (cameras in ring
    order)."""
    return np.linspace(0, n_rig, n, endpoint=False).astype(np.int64)


@dataclass(frozen=True, eq=False)
class RenderedSubset:
    """The render subset's clips and what the pose model found on them.

    Attributes
    ----------
    chosen : list of int
        Indices of the rendered clips among the staged ones.
    picks : (C,) int
        Indices of the rendered cameras in the rig.
    detections : RenderedDetections
    truth : list of (F, 25, 3) float64
        The drawn body's landmarks per rendered clip, metres.
    seconds_per_image : float
        Wall time of the pose model per camera image, rendering excluded (measured, not part
        of any result).
    """

    chosen: list[int]
    picks: np.ndarray
    detections: Any
    truth: list[np.ndarray]
    seconds_per_image: float


def render_subset(studio: Any, kinds: Sequence[str], picks: np.ndarray, *,
                  model: str | None = None, scale: float = 0.5,
                  progress: Callable[[int], None] | None = None) -> RenderedSubset:
    """Render the clips ``kinds`` from the rig's cameras ``picks`` and run the pose model.

    The snapshot (front, side and back) is the middle frame of the first rendered clip.
    """
    from fvvgraph.detector.pose2d.run import PoseEstimator
    from fvvgraph.evaluation.render import render_and_detect
    from fvvgraph.studio.person import build_person, person_landmarks, pose_person

    names = studio.names
    chosen = [k for k, n in enumerate(names) if n in kinds]
    if not chosen:
        raise InputError(f"evaluate: none of the render clips {list(kinds)} was staged")
    all_cams = list(studio.cameras.values())
    names_picked = [all_cams[i].name for i in picks]
    person = build_person(studio.avatar)
    staged = [studio.staged[k] for k in chosen]
    estimator = PoseEstimator(model) if model else PoseEstimator()
    found = render_and_detect(staged, studio.cameras, person, camera_names=names_picked,
                              scale=scale, estimator=estimator,
                              snapshot=(0, staged[0].clip.n_frames // 2), progress=progress)
    truth = [person_landmarks(person, s.clip.positions, pose_person(person, s.clip.positions))
             for s in staged]
    images = len(picks) * sum(s.clip.n_frames for s in staged)
    return RenderedSubset(chosen, np.asarray(picks), found, truth,
                          found.model_seconds / max(images, 1))


def simulate_subset(studio: Any, chosen: Sequence[int], picks: np.ndarray, noise: Any,
                    seed: int) -> list[Any]:
    """Simulated detections of the clips ``chosen`` seen by the cameras ``picks`` (each clip's
    own random stream, as in the full run)."""
    from fvvgraph.cameras import CameraSet
    from fvvgraph.studio.detections import simulate_detections
    from fvvgraph.studio.scene import clip_seeds

    all_cams = list(studio.cameras.values())
    cams = CameraSet([all_cams[i] for i in picks], source="subset")
    seeds = clip_seeds(seed, len(studio.staged))
    return [simulate_detections(studio.staged[k].landmarks, cams, studio.staged[k].visible[picks],
                                noise, rng=np.random.default_rng(seeds[k]),
                                take=studio.staged[k].name, fps=studio.staged[k].clip.fps)
            for k in chosen]


def _select(keypoints: Any, camera_names: Sequence[str]) -> Any:
    """The keypoints of some of the cameras only."""
    from fvvgraph.io.keypoints import MultiViewKeypoints

    rows = [keypoints.camera_names.index(n) for n in camera_names]
    return MultiViewKeypoints(camera_names=tuple(camera_names), points=keypoints.points[rows],
                              confidence=keypoints.confidence[rows], layout=keypoints.layout,
                              take=keypoints.take, fps=keypoints.fps)


def compare_modes(studio: Any, gt: dict[Pair, np.ndarray], presets: Sequence[str],
                  chosen: Sequence[int], picks: np.ndarray,
                  modes: dict[str, tuple[list[Any], list[np.ndarray]]]) -> dict[str, Any]:
    """Per preset and mode: mean AUCs, per-pair AUCs, joint errors and swaps.

    Parameters
    ----------
    modes : dict
        ``mode -> (keypoints per chosen clip, true landmarks per chosen clip)``; keypoints of
        more cameras than ``picks`` are cut down to them.
    """
    from fvvgraph.cameras import CameraSet
    from fvvgraph.detector.matching.temporal import temporal_filter
    from fvvgraph.detector.presets import get_preset

    all_cams = list(studio.cameras.values())
    cams = CameraSet([all_cams[i] for i in picks], source="subset")
    names = studio.names
    index = {k: i for i, k in enumerate(chosen)}
    pairs = [(a, b) for a in chosen for b in chosen if a <= b]
    sub_gt = {p: gt[p] for p in pairs}
    out: dict[str, Any] = {}
    for name in presets:
        preset = get_preset(name)
        per_mode = {}
        for mode, (keypoints, truth) in modes.items():
            kps = [_select(kp, cams.names) for kp in keypoints]
            tri = triangulate(kps, cams, preset)
            full: list[Any] = [None] * len(studio.staged)
            for k in chosen:
                full[k] = tri[index[k]]
            scores = {p: temporal_filter(m, preset.window)
                      for p, m in pair_scores(full, pairs, preset).items()}
            aucs = pair_aucs(sub_gt, scores)
            per_mode[mode] = {
                "self_auc_mean": round6(mean_auc(aucs, self_only=True)),
                "all_pairs_auc_mean": round6(mean_auc(aucs, self_only=False)),
                "pairs": {f"{names[a]}|{names[b]}": round6(v) for (a, b), v in aucs.items()},
                "found_2d_fraction": round(float(np.mean(
                    [(kp.confidence > 0).mean() for kp in kps])), 6),
                **joint_error_mm(tri, truth),
            }
        out[name] = per_mode
    return out
