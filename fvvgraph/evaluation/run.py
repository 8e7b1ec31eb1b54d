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
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from fvvgraph.errors import InputError
from fvvgraph.studio.noise import PAPER_NOISE_PX

__all__ = ["Evaluation", "EvaluationConfig", "evaluate", "mean_auc", "pair_aucs"]

log = logging.getLogger(__name__)

Pair = tuple[int, int]


@dataclass(frozen=True)
class EvaluationConfig:
    """Every parameter of an evaluation.

    Parameters
    ----------
    presets : tuple of str
        Detector presets evaluated (:func:`fvvgraph.detector.presets.get_preset`).
    seed : int
        Seeds the simulated detections (one stream per clip).
    n_cameras : int
        Cameras of the cylinder rig (ignored with ``rig``).
    rig : str or None
        A calibration file to use as the rig instead of the cylinder.
    noise_px : float, pixels
        2D noise at the rig's reference apparent height (default: measured on the Pose2Sim trial,
        :data:`fvvgraph.studio.noise.PAPER_NOISE_PX`).
    kinds : tuple of str
        Motion kinds (:data:`fvvgraph.studio.motions.MOTION_KINDS`).
    length_scale : float
        Clip lengths are the paper's times this (tests use less than 1).
    windows : tuple of int
        Temporal windows of the sweep (Figure 5).
    noise_levels : tuple of float or None
        2D noise levels of the AUC-vs-noise sweep (default 0, ½, 1, 2 and 4 times ``noise_px``).
    sweep_clip : str
        Clip whose self-similarity the window sweep draws.
    avatar_resolution : int
        Capsule resolution of the avatar.
    takes : tuple of str or None
        BVH files of the mocap (default: the fetched sample takes).
    normalisation : {'pair', 'global'}
        Ground-truth normalisation (:func:`fvvgraph.evaluation.groundtruth.normalise`).
    detection : dict
        Other :class:`fvvgraph.studio.detections.DetectionNoise` fields (rates); by default
        ``error_model="bundled"``: 2D errors with the structure measured on real detections
        (:mod:`fvvgraph.studio.error_model`), not independent noise.
    bootstrap_seeds : int
        Detection seeds beside ``seed`` whose scores the AUC intervals draw on
        (:mod:`fvvgraph.evaluation.bootstrap`).
    bootstrap : int
        Bootstrap replicates of the intervals (0: no intervals).
    render : int
        Render and detect (:mod:`fvvgraph.evaluation.render`) from this many of the rig's
        cameras, evenly spread (0: not at all), for the clips ``render_kinds``, and compare the
        AUCs with simulated detections of the same subset.
    render_kinds : tuple of str
        Clips of the render subset.
    secondary : {'skirt'} or None
        Secondary motion added to the ground-truth mesh (:mod:`fvvgraph.studio.secondary`): a
        spring-lagged skirt that moves the mesh but not the skeleton the detections come from.
    """

    presets: tuple[str, ...] = ("paper", "default")
    seed: int = 0
    n_cameras: int = 50
    rig: str | None = None
    noise_px: float = PAPER_NOISE_PX
    kinds: tuple[str, ...] = (
        "walk_forward",
        "start_walking",
        "stop_walking",
        "jump",
        "turn_180",
        "walk_arc",
    )
    length_scale: float = 1.0
    windows: tuple[int, ...] = (0, 1, 2, 3, 4)
    noise_levels: tuple[float, ...] | None = None
    sweep_clip: str = "walk_forward"
    avatar_resolution: int = 14
    takes: tuple[str, ...] | None = None
    normalisation: str = "global"
    detection: dict[str, Any] = field(default_factory=lambda: {"error_model": "bundled"})
    bootstrap_seeds: int = 2
    bootstrap: int = 200
    render: int = 0
    render_kinds: tuple[str, ...] = ("walk_forward", "start_walking", "stop_walking")
    secondary: str | None = None

    def __post_init__(self) -> None:
        from fvvgraph.detector.presets import get_preset
        from fvvgraph.studio.secondary import SECONDARY_KINDS

        if self.secondary is not None and self.secondary not in SECONDARY_KINDS:
            raise InputError(f"evaluate: 'secondary' must be one of {list(SECONDARY_KINDS)} or "
                             f"None, got {self.secondary!r}")

        for name in self.presets:
            get_preset(name)
        if not self.presets:
            raise InputError("evaluate: 'presets' must name at least one preset")
        if not (self.noise_px >= 0):
            raise InputError(f"evaluate: 'noise' must be >= 0 pixels, got {self.noise_px!r}")
        if not (0 < self.length_scale <= 4):
            raise InputError(
                f"evaluate: 'length_scale' must be in (0, 4], got {self.length_scale!r}"
            )
        from fvvgraph.evaluation.groundtruth import NORMALISATIONS

        if self.normalisation not in NORMALISATIONS:
            raise InputError(
                f"evaluate: 'normalisation' must be one of {list(NORMALISATIONS)}, "
                f"got {self.normalisation!r}"
            )
        if self.render == 1 or self.render < 0:
            raise InputError(f"evaluate: 'render' must be 0 or at least 2 cameras, "
                             f"got {self.render!r}")
        for name in ("bootstrap_seeds", "bootstrap"):
            value = getattr(self, name)
            if int(value) != value or value < 0:
                raise InputError(f"evaluate: {name!r} must be an integer >= 0, got {value!r}")
        if any(int(w) != w or w < 0 for w in self.windows):
            raise InputError(f"evaluate: 'windows' must be integers >= 0, got {self.windows!r}")

    def noise_sweep(self) -> tuple[float, ...]:
        """The noise levels of the sweep, pixels."""
        if self.noise_levels is not None:
            return tuple(float(x) for x in self.noise_levels)
        base = self.noise_px if self.noise_px > 0 else 4.0
        return tuple(round(f * base, 3) for f in (0.0, 0.5, 1.0, 2.0, 4.0))

    def to_dict(self) -> dict[str, Any]:
        from dataclasses import asdict

        out = asdict(self)
        out["noise_levels"] = list(self.noise_sweep())
        return out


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


def _scores(clips: Sequence[Any], pairs: Sequence[Pair], preset: Any) -> dict[Pair, np.ndarray]:
    from fvvgraph.detector.matching.distance import frame_distances

    return {
        (a, b): frame_distances(clips[a], clips[a] if a == b else clips[b], preset)
        for a, b in pairs
    }


def _triangulate(keypoints: Sequence[Any], cameras: Any, preset: Any) -> list[Any]:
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


def _joint_error_mm(clips: Sequence[Any], staged: Sequence[Any]) -> dict[str, Any]:
    errors = np.concatenate(
        [
            np.linalg.norm(c.positions - s.landmarks, axis=-1).ravel()
            for c, s in zip(clips, staged, strict=True)
        ]
    )
    ok = np.isfinite(errors)
    return {
        "mean_joint_error_mm": round(float(errors[ok].mean()) * 1000, 3) if ok.any() else None,
        "median_joint_error_mm": round(float(np.median(errors[ok])) * 1000, 3)
        if ok.any()
        else None,
        "missing_joint_fraction": round(float(1 - ok.mean()), 6),
        "left_right_swapped_fraction": _swapped_share(clips, staged),
    }


def _swapped_share(clips: Sequence[Any], staged: Sequence[Any]) -> float | None:
    """Of the left/right joint pairs both triangulated, the share seen the wrong way round:
    each joint nearer its twin's true landmark than its own. A walk's self-similarity rests on
    which leg is forward, so a swapped pair reverses the very phase the detector scores."""
    swapped, total = 0, 0
    for c, s in zip(clips, staged, strict=True):
        mirror = np.asarray(c.layout.mirror)
        left = np.flatnonzero(mirror > np.arange(len(mirror)))
        right = mirror[left]
        p, t = c.positions, s.landmarks
        own = np.linalg.norm(p[:, left] - t[:, left], axis=-1) + np.linalg.norm(
            p[:, right] - t[:, right], axis=-1)
        twin = np.linalg.norm(p[:, left] - t[:, right], axis=-1) + np.linalg.norm(
            p[:, right] - t[:, left], axis=-1)
        seen = np.isfinite(own) & np.isfinite(twin)
        swapped += int((twin[seen] < own[seen]).sum())
        total += int(seen.sum())
    return round(swapped / total, 6) if total else None


def _round(value: float | None) -> float | None:
    return None if value is None else round(float(value), 6)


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
        "self_auc_mean": _round(mean_auc(per_pair, self_only=True)),
        "all_pairs_auc_mean": _round(mean_auc(per_pair, self_only=False)),
        "sweep_clip_auc": _round(per_pair[sweep]),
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
    tri = _triangulate(keypoints, cameras, preset)
    static = _scores(tri, studio.pairs, preset)
    scores = {p: temporal_filter(m, preset.window) for p, m in static.items()}
    by_seed = [scores]
    for k in range(1, cfg.bootstrap_seeds + 1):
        kps = detect(studio.staged, studio.cameras, noise, cfg.seed + k)
        by_seed.append({p: temporal_filter(m, preset.window) for p, m in
                        _scores(_triangulate(kps, studio.cameras, preset), studio.pairs,
                                preset).items()})
    per_pair, means = (auc_intervals(by_seed, gt, np.random.default_rng(cfg.seed),
                                     cfg.bootstrap) if cfg.bootstrap else ({}, {}))
    return _PresetResult(
        static=static, scores=scores, auc=pair_aucs(gt, scores),
        auc_other=pair_aucs(gt_other, scores),
        windows=[_window_row(static, gt, t, sweep) for t in cfg.windows],
        triangulation=_joint_error_mm(tri, studio.staged),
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
            tri = _triangulate(kps, studio.cameras, preset)
            sw = {p: temporal_filter(m, preset.window)
                  for p, m in _scores(tri, studio.pairs, preset).items()}
            per_pair = pair_aucs(gt, sw)
            rows[name].append({
                "noise_px": float(level),
                "self_auc_mean": _round(mean_auc(per_pair, self_only=True)),
                "all_pairs_auc_mean": _round(mean_auc(per_pair, self_only=False)),
                **_joint_error_mm(tri, studio.staged),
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
        render=_render_comparison(studio, gt, noise, cfg, tick) if cfg.render else {},
    )


def _render_comparison(studio: _Studio, gt: dict[Pair, np.ndarray], noise: Any,
                       cfg: EvaluationConfig, tick: Callable[[str, int], None]
                       ) -> dict[str, Any]:
    """AUCs of rendered-and-detected keypoints against simulated ones, on one subset of cameras
    and clips (the same ground truth, the same triangulation and scores)."""
    from fvvgraph.cameras import CameraSet
    from fvvgraph.detector.matching.temporal import temporal_filter
    from fvvgraph.detector.presets import get_preset
    from fvvgraph.evaluation.render import render_and_detect
    from fvvgraph.studio.detections import simulate_detections
    from fvvgraph.studio.scene import clip_seeds

    names = studio.names
    chosen = [k for k, n in enumerate(names) if n in cfg.render_kinds]
    if not chosen:
        raise InputError(f"evaluate: none of the render clips {list(cfg.render_kinds)} was staged")
    all_cams = list(studio.cameras.values())
    picks = np.linspace(0, len(all_cams), cfg.render, endpoint=False).astype(int)
    cams = CameraSet([all_cams[i] for i in picks], source="render subset")
    staged = [studio.staged[k] for k in chosen]
    rendered = render_and_detect(staged, cams, studio.avatar, camera_names=cams.names,
                                 progress=lambda n: tick("render", n))
    seeds = clip_seeds(cfg.seed, len(studio.staged))
    simulated = [simulate_detections(s.landmarks, cams, s.visible[picks], noise,
                                     rng=np.random.default_rng(seeds[k]), take=s.name,
                                     fps=s.clip.fps) for k, s in zip(chosen, staged, strict=True)]
    index = {k: i for i, k in enumerate(chosen)}
    pairs = [(a, b) for a in chosen for b in chosen if a <= b]
    sub_gt = {p: gt[p] for p in pairs}
    out: dict[str, Any] = {"cameras": cams.names, "clips": [names[k] for k in chosen],
                           "frames": int(sum(s.clip.n_frames for s in staged)),
                           "detected_fraction": round(float(np.mean(
                               [(kp.confidence > 0).mean() for kp in rendered])), 6),
                           "presets": {}}
    for name in cfg.presets:
        preset = get_preset(name)
        per_mode = {}
        for mode, keypoints in (("rendered", rendered), ("simulated", simulated)):
            tri = _triangulate(keypoints, cams, preset)
            full = [None] * len(studio.staged)
            for k in chosen:
                full[k] = tri[index[k]]
            scores = {(a, b): temporal_filter(m, preset.window)
                      for (a, b), m in _scores(full, pairs, preset).items()}
            aucs = pair_aucs(sub_gt, scores)
            per_mode[mode] = {
                "self_auc_mean": _round(mean_auc(aucs, self_only=True)),
                "all_pairs_auc_mean": _round(mean_auc(aucs, self_only=False)),
                "pairs": {f"{names[a]}|{names[b]}": _round(v) for (a, b), v in aucs.items()},
                **_joint_error_mm(tri, staged),
            }
        out["presets"][name] = per_mode
    return out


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
