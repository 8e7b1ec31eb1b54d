"""Every parameter of an evaluation, in one frozen object (:class:`EvaluationConfig`).

The defaults are the paper's setting on the virtual studio: 50 cameras, the six motions at the
paper's lengths, simulated detections with the error model measured on real OpenPose keypoints.
The render-and-detect comparison (``render``) and the camera sweep (``camera_sweep``) are off
unless asked for; :data:`RENDER_CAMERAS`, :data:`RENDER_KINDS` and :data:`SWEEP_CAMERAS` are
what the command line asks for when given no number.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from fvvgraph.errors import InputError
from fvvgraph.studio.noise import PAPER_NOISE_PX

__all__ = ["RENDER_CAMERAS", "RENDER_KINDS", "SWEEP_CAMERAS", "EvaluationConfig"]

#: Cameras rendered from when ``--render`` is given no number.
RENDER_CAMERAS = 8
#: The clips rendered: walk forward, start walking, stop walking (the paper's walking family).
RENDER_KINDS: tuple[str, ...] = ("walk_forward", "start_walking", "stop_walking")
#: Camera counts of ``--cameras-sweep`` (the paper's studio has about 50).
SWEEP_CAMERAS: tuple[int, ...] = (4, 8, 16, 24, 50)


@dataclass(frozen=True)
class EvaluationConfig:
    """Every parameter of an evaluation, grouped as the run uses them.

    What is judged
    --------------
    presets : tuple of str
        Detector presets evaluated (:func:`fvvgraph.detector.presets.get_preset`).
    normalisation : {'pair', 'global'}
        Ground-truth normalisation (:func:`fvvgraph.evaluation.groundtruth.normalise`).

    The studio
    ----------
    takes : tuple of str or None
        BVH files of the mocap (default: the fetched sample takes).
    kinds : tuple of str
        Motion kinds (:data:`fvvgraph.studio.motions.MOTION_KINDS`).
    length_scale : float
        Clip lengths are the paper's times this (tests use less than 1).
    n_cameras : int
        Cameras of the cylinder rig (ignored with ``rig``).
    rig : str or None
        A calibration file to use as the rig instead of the cylinder.
    avatar_resolution : int
        Capsule resolution of the avatar.
    secondary : {'skirt'} or None
        Secondary motion added to the ground-truth mesh (:mod:`fvvgraph.studio.secondary`): a
        spring-lagged skirt that moves the mesh but not the skeleton the detections come from.

    The simulated detections
    ------------------------
    seed : int
        Seeds the simulated detections (one stream per clip).
    noise_px : float, pixels
        2D noise at the rig's reference apparent height (default: measured on the Pose2Sim trial,
        :data:`fvvgraph.studio.noise.PAPER_NOISE_PX`).
    detection : dict
        Other :class:`fvvgraph.studio.detections.DetectionNoise` fields (rates); by default
        ``error_model="bundled"``: 2D errors with the structure measured on real detections
        (:mod:`fvvgraph.studio.error_model`), not independent noise.
    bootstrap_seeds : int
        Detection seeds beside ``seed`` whose scores the AUC intervals draw on
        (:mod:`fvvgraph.evaluation.bootstrap`).
    bootstrap : int
        Bootstrap replicates of the intervals (0: no intervals).

    The sweeps
    ----------
    windows : tuple of int
        Temporal windows of the sweep (Figure 5).
    sweep_clip : str
        Clip whose self-similarity the window sweep draws.
    noise_levels : tuple of float or None
        2D noise levels of the AUC-vs-noise sweep (default 0, ½, 1, 2 and 4 times ``noise_px``).

    Rendering and detecting
    -----------------------
    render : int
        Render and detect (:mod:`fvvgraph.evaluation.render`) from this many of the rig's
        cameras, evenly spread (0: not at all), for the clips ``render_kinds``, and compare the
        AUCs with simulated detections of the same subset.
    render_kinds : tuple of str
        Clips rendered (by the render comparison and the camera sweep).
    render_model : str or None
        Pose model run on the rendered images (a bundled model's name or an ONNX file;
        default the package's default model).
    render_scale : float
        Rendered image size over the camera's.
    camera_sweep : tuple of int
        Camera counts of the camera sweep (:mod:`fvvgraph.evaluation.sweep`; empty: no sweep),
        each taken evenly around the rig and on one side of it, out of the largest count's
        cameras rendered once.
    """

    # what is judged
    presets: tuple[str, ...] = ("paper", "default")
    normalisation: str = "global"
    # the studio
    takes: tuple[str, ...] | None = None
    kinds: tuple[str, ...] = ("walk_forward", "start_walking", "stop_walking", "jump",
                              "turn_180", "walk_arc")
    length_scale: float = 1.0
    n_cameras: int = 50
    rig: str | None = None
    avatar_resolution: int = 14
    secondary: str | None = None
    # the simulated detections
    seed: int = 0
    noise_px: float = PAPER_NOISE_PX
    detection: dict[str, Any] = field(default_factory=lambda: {"error_model": "bundled"})
    bootstrap_seeds: int = 2
    bootstrap: int = 200
    # the sweeps
    windows: tuple[int, ...] = (0, 1, 2, 3, 4)
    sweep_clip: str = "walk_forward"
    noise_levels: tuple[float, ...] | None = None
    # rendering and detecting
    render: int = 0
    render_kinds: tuple[str, ...] = RENDER_KINDS
    render_model: str | None = None
    render_scale: float = 0.5
    camera_sweep: tuple[int, ...] = ()

    def __post_init__(self) -> None:
        self._check_judged()
        self._check_studio()
        self._check_detections()
        self._check_rendering()

    def _check_judged(self) -> None:
        from fvvgraph.detector.presets import get_preset
        from fvvgraph.evaluation.groundtruth import NORMALISATIONS

        if not self.presets:
            raise InputError("evaluate: 'presets' must name at least one preset")
        for name in self.presets:
            get_preset(name)
        if self.normalisation not in NORMALISATIONS:
            raise InputError(f"evaluate: 'normalisation' must be one of "
                             f"{list(NORMALISATIONS)}, got {self.normalisation!r}")

    def _check_studio(self) -> None:
        from fvvgraph.studio.secondary import SECONDARY_KINDS

        if not (0 < self.length_scale <= 4):
            raise InputError(
                f"evaluate: 'length_scale' must be in (0, 4], got {self.length_scale!r}")
        if self.secondary is not None and self.secondary not in SECONDARY_KINDS:
            raise InputError(f"evaluate: 'secondary' must be one of {list(SECONDARY_KINDS)} or "
                             f"None, got {self.secondary!r}")

    def _check_detections(self) -> None:
        if not (self.noise_px >= 0):
            raise InputError(f"evaluate: 'noise' must be >= 0 pixels, got {self.noise_px!r}")
        for name in ("bootstrap_seeds", "bootstrap"):
            value = getattr(self, name)
            if int(value) != value or value < 0:
                raise InputError(f"evaluate: {name!r} must be an integer >= 0, got {value!r}")
        if any(int(w) != w or w < 0 for w in self.windows):
            raise InputError(f"evaluate: 'windows' must be integers >= 0, got {self.windows!r}")

    def _check_rendering(self) -> None:
        if self.render == 1 or self.render < 0:
            raise InputError(f"evaluate: 'render' must be 0 or at least 2 cameras, "
                             f"got {self.render!r}")
        if not 0.05 <= self.render_scale <= 1.0:
            raise InputError(f"evaluate: 'render_scale' must be in [0.05, 1], got "
                             f"{self.render_scale!r}")
        if any(int(n) != n or n < 2 for n in self.camera_sweep):
            raise InputError(f"evaluate: 'camera_sweep' must be camera counts >= 2, got "
                             f"{self.camera_sweep!r}")
        largest = max((*self.camera_sweep, self.render))
        if self.rig is None and largest > self.n_cameras:
            raise InputError(f"evaluate: 'render'/'camera_sweep' ask for {largest} cameras; "
                             f"the rig has {self.n_cameras}")

    def noise_sweep(self) -> tuple[float, ...]:
        """The noise levels of the sweep, pixels."""
        if self.noise_levels is not None:
            return tuple(float(x) for x in self.noise_levels)
        base = self.noise_px if self.noise_px > 0 else 4.0
        return tuple(round(f * base, 3) for f in (0.0, 0.5, 1.0, 2.0, 4.0))

    def to_dict(self) -> dict[str, Any]:
        """Every parameter as JSON-ready values (the noise levels resolved)."""
        from dataclasses import asdict

        out = asdict(self)
        out["noise_levels"] = list(self.noise_sweep())
        return out
