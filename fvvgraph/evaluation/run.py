"""The paper's evaluation (Section 5.1, Table 1, Figures 4–6) on real mocap in the virtual studio.

:func:`evaluate` runs, in order:

1. the paper's six kinds of motion cut from the real takes (:mod:`fvvgraph.studio.motions`);
2. the skinned proxy avatar built on the first take's first frame (a T-pose) and scaled to
   1.72 m; every clip staged in the rig, skinned and ray-cast for visibility
   (:mod:`fvvgraph.studio.scene`);
3. simulated OpenPose detections written as a capture folder (OpenPose JSON + calibration TOML)
   and **read back with** :func:`fvvgraph.io.capture.open_capture`, as a real shoot;
4. per preset: triangulation (the preset's method and confidence cutoff), static scores
   (:func:`fvvgraph.detector.matching.distance.frame_distances`) and the temporal filter (the
   preset's window);
5. the temporal ground truth of every clip pair (:mod:`fvvgraph.evaluation.groundtruth`), each
   pair's matrix normalised by its own maximum (``normalisation="pair"``; the AUCs under the global
   normalisation are computed beside), similar below 0.3;
6. AUC per clip pair (:mod:`fvvgraph.evaluation.roc`), its mean over the self pairs and over all
   pairs (self pairs included, as the paper's 0.972 is), the window sweep t = 0..4 and the
   AUC against 2D noise (detections simulated in memory for the sweep: same readers' arrays).
"""

from __future__ import annotations

import logging
import tempfile
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from fvvgraph.errors import InputError
from fvvgraph.evaluation.config import EvaluationConfig
from fvvgraph.evaluation.measures import (
    Pair,
    joint_error_mm,
    mean_auc,
    pair_aucs,
    pair_scores,
    round6,
    triangulate,
)

__all__ = ["Evaluation", "evaluate"]

log = logging.getLogger(__name__)


@dataclass(frozen=True, eq=False)
class Evaluation:
    """What :func:`evaluate` measured (``pairs`` index ``clips``; ``a <= b``)."""

    config: EvaluationConfig
    clips: list[str]
    frames: list[int]
    motions: list[dict[str, Any]]
    pairs: list[Pair]
    ground_truth: dict[Pair, np.ndarray]  # normalised, (Fa, Fb)
    gt_scale: dict[Pair, float]
    static: dict[str, dict[Pair, np.ndarray]]  # preset -> pair -> S_s
    scores: dict[str, dict[Pair, np.ndarray]]  # preset -> pair -> S_w (the preset's window)
    auc: dict[str, dict[Pair, float | None]]
    auc_other_normalisation: dict[str, dict[Pair, float | None]]
    window_sweep: dict[str, list[dict[str, Any]]]
    noise_sweep: dict[str, list[dict[str, Any]]]
    triangulation: dict[str, dict[str, Any]]
    studio: dict[str, Any]
    #: preset -> pair -> 95 % bootstrap interval of the AUC (None: not enough defined replicates)
    auc_interval: dict[str, dict[Pair, tuple[float, float] | None]] = field(default_factory=dict)
    #: preset -> {"self_auc_mean", "all_pairs_auc_mean"} -> 95 % interval
    mean_interval: dict[str, dict[str, tuple[float, float] | None]] = field(
        default_factory=dict)
    #: the render-and-detect comparison (empty unless ``config.render``)
    render: dict[str, Any] = field(default_factory=dict)
    #: rendered frames from a front, a side and a back camera with their keypoints
    #: (:class:`fvvgraph.evaluation.render.Snapshot`; empty unless ``config.render``)
    snapshots: list[Any] = field(default_factory=list)
    #: the camera sweep (:func:`fvvgraph.evaluation.sweep.camera_sweep`; empty unless asked)
    camera_sweep: dict[str, Any] = field(default_factory=dict)
    #: the pose model's wall time per rendered camera image, seconds (measured on this machine:
    #: not part of ``metrics.json``, which the seed alone decides)
    seconds_per_image: float | None = None


@dataclass(frozen=True, eq=False)
class _Studio:
    """The staged motions: clips cut from the takes, posed on the avatar, seen by the rig."""

    takes: list[Any]
    motions: list[Any]
    clips: list[Any]
    avatar: Any
    cameras: Any
    staged: list[Any]

    @property
    def names(self) -> list[str]:
        return [s.name for s in self.staged]

    @property
    def pairs(self) -> list[Pair]:
        n = len(self.staged)
        return [(a, b) for a in range(n) for b in range(a, n)]


@dataclass(frozen=True, eq=False)
class _PresetResult:
    """One preset's part of an :class:`Evaluation`."""

    static: dict[Pair, np.ndarray]
    scores: dict[Pair, np.ndarray]
    auc: dict[Pair, float | None]
    auc_other: dict[Pair, float | None]
    windows: list[dict[str, Any]]
    triangulation: dict[str, Any]
    auc_interval: dict[Pair, tuple[float, float] | None]
    mean_interval: dict[str, tuple[float, float] | None]


def _stage(cfg: EvaluationConfig, tick: Callable[[str, int], None]) -> _Studio:
    from fvvgraph.studio.avatar import build_avatar
    from fvvgraph.studio.motions import PAPER_LENGTHS, cut_motions, find_motions, load_takes
    from fvvgraph.studio.rig import cylinder_rig, load_rig
    from fvvgraph.studio.scene import stage_clips

    takes = load_takes(list(cfg.takes) if cfg.takes else None)
    lengths = {k: max(8, round(v * cfg.length_scale)) for k, v in PAPER_LENGTHS.items()}
    motions = find_motions(takes, cfg.kinds, lengths=lengths)
    if not motions:
        raise InputError("evaluate: none of the motion kinds was found in the takes")
    clips = cut_motions(takes, motions)
    avatar = build_avatar(takes[0].layout, takes[0].positions[0], resolution=cfg.avatar_resolution)
    cameras = load_rig(cfg.rig) if cfg.rig else cylinder_rig(cfg.n_cameras)
    staged = stage_clips(clips, avatar, cameras, progress=lambda n: tick("stage", n))
    if cfg.secondary == "skirt":
        staged = [_with_skirt(s, avatar) for s in staged]
    return _Studio(takes, motions, clips, avatar, cameras, staged)


def _with_skirt(staged: Any, avatar: Any) -> Any:
    """The staged clip with the skirt's vertices appended to its ground-truth mesh."""
    from fvvgraph.studio.scene import StagedClip
    from fvvgraph.studio.secondary import skirt_vertices

    clip = staged.clip  # already scaled and centred
    skirt = skirt_vertices(avatar, clip.positions, clip.fps)
    return StagedClip(clip, np.concatenate([staged.meshes, skirt], axis=1), staged.landmarks,
                      staged.visible)


def _ground_truth(studio: _Studio, normalisation: str, tick: Callable[[str, int], None]
                  ) -> tuple[dict[Pair, np.ndarray], dict[Pair, float], dict[Pair, np.ndarray]]:
    """The normalised ground truth, its scale per pair, and the other normalisation's (reported
    beside, never used to choose anything)."""
    from fvvgraph.evaluation.groundtruth import ground_truth_distances, normalise

    raw = {}
    for a, b in studio.pairs:
        raw[(a, b)] = ground_truth_distances(studio.staged[a].meshes, studio.staged[b].meshes)
        tick("ground truth", 1)
    gt, gt_scale = normalise(raw, normalisation)
    gt_other, _ = normalise(raw, "global" if normalisation == "pair" else "pair")
    return gt, gt_scale, gt_other


def _read_back(studio: _Studio, detections: Any, capture_dir: str | Path | None,
               tick: Callable[[str, int], None]) -> tuple[list[Any], Any]:
    """Write the simulated capture folder and read it back as a user's capture would be."""
    from fvvgraph.io.capture import open_capture
    from fvvgraph.studio.capture import write_capture

    with tempfile.TemporaryDirectory(prefix="fvvgraph-studio-") as tmp:
        folder = Path(capture_dir) if capture_dir is not None else Path(tmp) / "capture"
        write_capture(folder, studio.cameras, detections, fps=studio.clips[0].fps,
                      progress=lambda n: tick("capture", n))
        capture = open_capture(folder)
        return [capture.read_take(name, layout="BODY_25") for name in studio.names], \
            capture.cameras


def _window_row(static: dict[Pair, np.ndarray], gt: dict[Pair, np.ndarray], window: int,
                sweep: Pair) -> dict[str, Any]:
    from fvvgraph.detector.matching.temporal import temporal_filter

    filtered = {p: temporal_filter(m, window) for p, m in static.items()}
    per_pair = pair_aucs(gt, filtered)
    return {
        "window": int(window),
        "self_auc_mean": round6(mean_auc(per_pair, self_only=True)),
        "all_pairs_auc_mean": round6(mean_auc(per_pair, self_only=False)),
        "sweep_clip_auc": round6(per_pair[sweep]),
        **_false_matches(filtered[sweep], gt[sweep]),
    }


def _evaluate_preset(name: str, keypoints: list[Any], cameras: Any, studio: _Studio,
                     gt: dict[Pair, np.ndarray], gt_other: dict[Pair, np.ndarray],
                     cfg: EvaluationConfig, sweep: Pair, noise: Any) -> _PresetResult:
    from fvvgraph.detector.matching.temporal import temporal_filter
    from fvvgraph.detector.presets import get_preset
    from fvvgraph.evaluation.bootstrap import auc_intervals
    from fvvgraph.studio.scene import detect

    preset = get_preset(name)
    tri = triangulate(keypoints, cameras, preset)
    static = pair_scores(tri, studio.pairs, preset)
    scores = {p: temporal_filter(m, preset.window) for p, m in static.items()}
    by_seed = [scores]
    for k in range(1, cfg.bootstrap_seeds + 1):
        kps = detect(studio.staged, studio.cameras, noise, cfg.seed + k)
        by_seed.append({p: temporal_filter(m, preset.window) for p, m in
                        pair_scores(triangulate(kps, studio.cameras, preset), studio.pairs,
                                preset).items()})
    per_pair, means = (auc_intervals(by_seed, gt, np.random.default_rng(cfg.seed),
                                     cfg.bootstrap) if cfg.bootstrap else ({}, {}))
    return _PresetResult(
        static=static, scores=scores, auc=pair_aucs(gt, scores),
        auc_other=pair_aucs(gt_other, scores),
        windows=[_window_row(static, gt, t, sweep) for t in cfg.windows],
        triangulation=joint_error_mm(tri, [s.landmarks for s in studio.staged]),
        auc_interval=per_pair, mean_interval=means,
    )


def _noise_sweep(studio: _Studio, noise: Any, gt: dict[Pair, np.ndarray], cfg: EvaluationConfig,
                 tick: Callable[[str, int], None]) -> dict[str, list[dict[str, Any]]]:
    """AUCs and joint errors per preset as the 2D noise grows (detections straight from the
    studio: the capture folder round trip is tested once, in the main run)."""
    from fvvgraph.detector.matching.temporal import temporal_filter
    from fvvgraph.detector.presets import get_preset
    from fvvgraph.studio.scene import detect

    rows: dict[str, list[dict[str, Any]]] = {name: [] for name in cfg.presets}
    for level in cfg.noise_sweep():
        kps = detect(studio.staged, studio.cameras, replace(noise, sigma_px=level), cfg.seed)
        for name in cfg.presets:
            preset = get_preset(name)
            tri = triangulate(kps, studio.cameras, preset)
            sw = {p: temporal_filter(m, preset.window)
                  for p, m in pair_scores(tri, studio.pairs, preset).items()}
            per_pair = pair_aucs(gt, sw)
            rows[name].append({
                "noise_px": float(level),
                "self_auc_mean": round6(mean_auc(per_pair, self_only=True)),
                "all_pairs_auc_mean": round6(mean_auc(per_pair, self_only=False)),
                **joint_error_mm(tri, [s.landmarks for s in studio.staged]),
            })
        tick("noise", 1)
    return rows


def _studio_summary(studio: _Studio, noise: Any, cfg: EvaluationConfig,
                    gt_scale: dict[Pair, float]) -> dict[str, Any]:
    from fvvgraph.studio.detections import reference_height_px

    names, avatar = studio.names, studio.avatar
    return {
        "avatar": {
            "vertices": avatar.n_vertices,
            "faces": avatar.n_faces,
            "height_m": avatar.height,
            "scale": round(avatar.scale, 6),
            "bind_pose": f"{studio.takes[0].name} frame 0",
        },
        "rig": {
            "cameras": len(studio.cameras),
            "source": cfg.rig or "cylinder",
            "reference_height_px": round(reference_height_px(studio.cameras), 3),
        },
        "detection": noise.to_dict(),
        "visible_fraction": round(
            float(np.mean(np.concatenate([s.visible.ravel() for s in studio.staged]))), 6
        ),
        **({"secondary": _secondary_summary(avatar)} if cfg.secondary == "skirt" else {}),
        "ground_truth_max": {
            f"{names[a]}|{names[b]}": round(v, 9) for (a, b), v in gt_scale.items()
        },
        **({"error_model": _error_model_check()}
           if cfg.detection.get("error_model") == "bundled" else {}),
    }


def _secondary_summary(avatar: Any) -> dict[str, Any]:
    from fvvgraph.studio.secondary import Skirt, skirt_rest_vertices

    rest, _ = skirt_rest_vertices(avatar)
    return {**Skirt().to_dict(), "vertices": int(rest.shape[0]),
            "effect": "ground-truth mesh only; the skeleton and the detections are unchanged"}


def _error_model_check() -> dict[str, Any]:
    """The bundled error model against the real detections it was fitted on (the figure)."""
    from fvvgraph.samples import pose2sim_demo
    from fvvgraph.studio.error_model import bundled_error_model, compare_with_capture

    return compare_with_capture(bundled_error_model(), pose2sim_demo())


def evaluate(
    config: EvaluationConfig | None = None,
    *,
    capture_dir: str | Path | None = None,
    progress: Callable[[str, int], None] | None = None,
) -> Evaluation:
    """Run the virtual-studio evaluation (module docstring).

    Parameters
    ----------
    config : EvaluationConfig, optional
    capture_dir : path, optional
        Where to write the simulated capture folder (kept); default a temporary folder.
    progress : callable, optional
        ``progress(stage, n)``: ``n`` steps of ``stage`` done (``"stage"`` counts frames).

    Returns
    -------
    Evaluation
    """
    from fvvgraph.studio.detections import DetectionNoise
    from fvvgraph.studio.scene import detect

    cfg = config or EvaluationConfig()
    tick = progress or (lambda stage, n: None)
    studio = _stage(cfg, tick)
    gt, gt_scale, gt_other = _ground_truth(studio, cfg.normalisation, tick)
    noise = DetectionNoise(sigma_px=cfg.noise_px, **cfg.detection)
    detections = detect(studio.staged, studio.cameras, noise, cfg.seed)
    read_back, rig_read = _read_back(studio, detections, capture_dir, tick)
    rendered = _rendered(studio, cfg, tick)
    render = _render_comparison(studio, gt, noise, cfg, rendered) if cfg.render else {}
    sweep = {}
    if cfg.camera_sweep:
        from fvvgraph.evaluation.sweep import camera_sweep

        sweep = camera_sweep(studio, gt, cfg.presets, cfg.camera_sweep, rendered, noise,
                             cfg.seed)
    names = studio.names
    sweep_index = names.index(cfg.sweep_clip) if cfg.sweep_clip in names else 0
    results = {}
    for name in cfg.presets:
        results[name] = _evaluate_preset(name, read_back, rig_read, studio, gt, gt_other, cfg,
                                         (sweep_index, sweep_index), noise)
        tick("preset", 1)
    return Evaluation(
        config=cfg,
        clips=names,
        frames=[s.clip.n_frames for s in studio.staged],
        motions=[m.to_dict() for m in studio.motions],
        pairs=studio.pairs,
        ground_truth=gt,
        gt_scale=gt_scale,
        static={name: r.static for name, r in results.items()},
        scores={name: r.scores for name, r in results.items()},
        auc={name: r.auc for name, r in results.items()},
        auc_other_normalisation={name: r.auc_other for name, r in results.items()},
        window_sweep={name: r.windows for name, r in results.items()},
        noise_sweep=_noise_sweep(studio, noise, gt, cfg, tick),
        triangulation={name: r.triangulation for name, r in results.items()},
        studio=_studio_summary(studio, noise, cfg, gt_scale),
        auc_interval={name: r.auc_interval for name, r in results.items()},
        mean_interval={name: r.mean_interval for name, r in results.items()},
        render=render,
        camera_sweep=sweep,
        snapshots=rendered.detections.snapshots if rendered is not None else [],
        seconds_per_image=rendered.seconds_per_image if rendered is not None else None,
    )


def _rendered(studio: _Studio, cfg: EvaluationConfig, tick: Callable[[str, int], None]
              ) -> Any:
    """Render and detect once from every camera the render comparison and the camera sweep
    use (:func:`fvvgraph.evaluation.compare.render_subset`); None when neither is asked for."""
    from fvvgraph.evaluation.compare import even_picks, render_subset

    n_rig = len(studio.cameras)
    wanted: set[int] = set()
    if cfg.render:
        wanted |= set(even_picks(n_rig, cfg.render).tolist())
    if cfg.camera_sweep:
        wanted |= set(even_picks(n_rig, max(cfg.camera_sweep)).tolist())
    if not wanted:
        return None
    return render_subset(studio, cfg.render_kinds, np.array(sorted(wanted)),
                         model=cfg.render_model, scale=cfg.render_scale,
                         progress=lambda n: tick("render", n))


def _render_comparison(studio: _Studio, gt: dict[Pair, np.ndarray], noise: Any,
                       cfg: EvaluationConfig, rendered: Any) -> dict[str, Any]:
    """AUCs of rendered-and-detected keypoints against simulated ones, on one subset of cameras
    and clips (:mod:`fvvgraph.evaluation.compare`)."""
    from fvvgraph.evaluation.compare import compare_modes, even_picks, simulate_subset

    picks = even_picks(len(studio.cameras), cfg.render)
    chosen = rendered.chosen
    simulated = simulate_subset(studio, chosen, picks, noise, cfg.seed)
    modes = {"rendered": (rendered.detections.keypoints, rendered.truth),
             "simulated": (simulated, [studio.staged[k].landmarks for k in chosen])}
    all_cams = list(studio.cameras.values())
    found = [kp.confidence[np.isin(kp.camera_names, [all_cams[i].name for i in picks])]
             for kp in rendered.detections.keypoints]
    return {"cameras": [all_cams[i].name for i in picks],
            "clips": [studio.names[k] for k in chosen],
            "frames": int(sum(studio.staged[k].clip.n_frames for k in chosen)),
            "pose_model": cfg.render_model or "default",
            "detected_fraction": round(float(np.mean([(c > 0).mean() for c in found])), 6),
            "presets": compare_modes(studio, gt, cfg.presets, chosen, picks, modes)}


def _false_matches(scores: np.ndarray, gt: np.ndarray) -> dict[str, Any]:
    """Opposite-phase matches of a self-similarity (the paper's Figure 5): among the ``n`` cells
    the detector scores lowest, ``n`` being the number of similar cells, how many the ground
    truth calls dissimilar."""
    from fvvgraph.evaluation.groundtruth import binary_classification
    from fvvgraph.evaluation.roc import pair_cells

    cells = pair_cells(gt.shape[0], gt.shape[1], gt.shape[0] == gt.shape[1])
    similar = binary_classification(gt)[cells]
    s = np.where(np.isnan(scores[cells]), np.inf, scores[cells])
    n = int(similar.sum())
    lowest = np.argsort(s, kind="mergesort")[:n]
    return {"similar_cells": n, "false_matches_at_n": int((~similar[lowest]).sum())}
