"""From camera videos or image folders to per-camera BODY_25 keypoints of the performer.

:class:`PoseEstimator` runs one frame of every camera at a time: cameras that are following the
performer run on a crop around last frame's keypoints; the others (first frame, track lost) are
bootstrapped from a whole-image pass. Crops of all cameras go to the model as one batch when its
batch axis is dynamic. :func:`estimate_keypoints` drives it over whole videos; writing a capture
folder is :func:`fvvgraph.detector.pose2d.capture.estimate_capture`.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fvvgraph.detector.pose2d.adapters import Detection, PoseAdapter, make_adapter
from fvvgraph.detector.pose2d.crops import Crop
from fvvgraph.detector.pose2d.session import open_session
from fvvgraph.detector.pose2d.sources import FrameSource, discover_sources
from fvvgraph.detector.pose2d.tracking import Track, pick_performer
from fvvgraph.errors import InputError, input_error
from fvvgraph.skeleton import BODY_25

__all__ = [
    "BOOTSTRAPS",
    "BUNDLED_MODELS",
    "DEFAULT_MODEL",
    "CameraKeypoints",
    "PoseEstimator",
    "bundled_model",
    "estimate_keypoints",
]

log = logging.getLogger(__name__)

_MODELS_DIR = Path(__file__).resolve().parents[2] / "models"
#: Models shipped in ``fvvgraph/models`` (see its README for their licence and layouts).
BUNDLED_MODELS: dict[str, str] = {
    "tfpose_mobilenet_thin": "tfpose_mobilenet_thin.onnx",
    "pose_landmark_lite": "pose_landmark_lite.onnx",
}
#: The model used when none is given.
DEFAULT_MODEL = "tfpose_mobilenet_thin"
#: How a top-down model finds the performer when it has no track: with the bundled bottom-up
#: model ('paf'), or from the whole image padded square ('whole-image'); 'auto' is 'paf'.
BOOTSTRAPS: tuple[str, ...] = ("auto", "paf", "whole-image")


def bundled_model(name: str = DEFAULT_MODEL) -> Path:
    """Path of a bundled model by name (``'tfpose_mobilenet_thin'``, ``'pose_landmark_lite'``)."""
    key = name.removesuffix(".onnx")
    if key not in BUNDLED_MODELS:
        raise InputError(
            f"unknown bundled model {name!r}; expected one of {sorted(BUNDLED_MODELS)}"
        )
    return _MODELS_DIR / BUNDLED_MODELS[key]


def _resolve_model(model: str | os.PathLike[str] | None) -> Path:
    if model is None:
        return bundled_model()
    named = isinstance(model, str) and model.removesuffix(".onnx") in BUNDLED_MODELS
    if named and not Path(model).exists():
        return bundled_model(str(model))
    return Path(model)


@dataclass(frozen=True, eq=False)
class CameraKeypoints:
    """The performer's BODY_25 keypoints as one camera saw them.

    Parameters
    ----------
    name : str
        Camera name (video stem or image folder name).
    points : (F, 25, 2) float64, pixels
        Full-resolution image coordinates; NaN where missing.
    confidence : (F, 25) float64 in [0, 1]
        0 where missing; a frame with no performer is all 0.
    source : FrameSource
        Where the frames came from (path, size, fps).
    """

    name: str
    points: np.ndarray
    confidence: np.ndarray
    source: FrameSource

    @property
    def n_frames(self) -> int:
        return int(self.points.shape[0])


class PoseEstimator:
    """A pose model (and, for a top-down model, its bootstrap model) ready to run.

    Parameters
    ----------
    model : path or bundled model name, optional
        The ONNX model; default :data:`DEFAULT_MODEL`.
    adapter : {'auto', 'paf', 'blazepose'}
        How to read the model; ``'auto'`` detects it from the model's inputs and outputs.
    bootstrap : {'auto', 'paf', 'whole-image'}
        How a top-down model finds the performer without a track (ignored for bottom-up models).
    providers : sequence of str, optional
        onnxruntime execution providers; default the best available.
    threads : int or None
        Intra-op threads of the CPU provider.
    batched : bool, optional
        Run the cameras of a frame in one call (needs a dynamic batch axis) or one by one;
        default: one call when the model allows it.
    """

    def __init__(
        self,
        model: str | os.PathLike[str] | None = None,
        *,
        adapter: str = "auto",
        bootstrap: str = "auto",
        providers: Sequence[str] | None = None,
        threads: int | None = 2,
        batched: bool | None = None,
    ) -> None:
        if bootstrap not in BOOTSTRAPS:
            raise InputError(f"unknown bootstrap {bootstrap!r}; expected one of {list(BOOTSTRAPS)}")
        self.batched = batched
        self.model_path = _resolve_model(model)
        self.adapter: PoseAdapter = make_adapter(
            open_session(self.model_path, providers=providers, threads=threads), adapter
        )
        self.finder: PoseAdapter | None = None  # bottom-up model that bootstraps a top-down one
        self.bootstrap = "self" if self.adapter.kind == "bottom-up" else bootstrap
        if self.bootstrap in ("auto", "paf"):
            self.bootstrap = "paf"
            self.finder = make_adapter(
                open_session(bundled_model("tfpose_mobilenet_thin"), providers=providers,
                             threads=threads), "paf",
            )

    @property
    def providers(self) -> tuple[str, ...]:
        return self.adapter.session.providers

    def _run(self, adapter: PoseAdapter, images: list[np.ndarray],
             crops: list[Crop]) -> list[list[Detection]]:
        if not images:
            return []
        batch = np.stack([adapter.prepare(im, cr) for im, cr in zip(images, crops, strict=True)])
        outputs = adapter.session.run(batch, batched=self.batched)
        return [adapter.decode({k: v[i] for k, v in outputs.items()}, crop)
                for i, crop in enumerate(crops)]

    def _track_crop(self, track: Track) -> Crop | None:
        if track.next_crop is not None:
            return track.next_crop
        if track.points is None or track.confidence is None:
            return None
        return self.adapter.crop_for(track.points, track.confidence)

    def _bootstrap(self, images: list[np.ndarray]) -> list[Detection | None]:
        """Find the performer afresh in each image (no history)."""
        sizes = [(im.shape[1], im.shape[0]) for im in images]
        finder = self.adapter if self.bootstrap == "self" else self.finder
        if finder is not None:
            found = self._run(finder, images, [finder.whole_image(s) for s in sizes])
            seeds: list[Detection | None] = []
            for people, size in zip(found, sizes, strict=True):
                k = pick_performer(people, size)
                seeds.append(None if k is None else people[k])
        else:  # top-down with no finder: the whole image, then the crop the model asks for
            first = self._run(self.adapter, images, [self.adapter.whole_image(s) for s in sizes])
            seeds = [people[0] if people else None for people in first]
        # Refine: a crop around the seed sees the performer larger than the whole image did.
        crops: dict[int, Crop] = {}
        for n, seed in enumerate(seeds):
            if seed is not None:
                crop = seed.next_crop or self.adapter.crop_for(seed.points, seed.confidence)
                if crop is not None:
                    crops[n] = crop
        refined = self._run(self.adapter, [images[n] for n in crops], list(crops.values()))
        # A bottom-up seed is a real (if coarse) detection; a top-down one from the whole image
        # is only a hint of where to look.
        bottom_up = self.adapter.kind == "bottom-up"
        result: list[Detection | None] = list(seeds) if bottom_up else [None] * len(images)
        for n, people in zip(crops, refined, strict=True):
            seed = seeds[n]
            if bottom_up and seed is not None:
                k = pick_performer(people, sizes[n], (seed.points, seed.confidence))
                if k is not None:
                    result[n] = people[k]
            elif people:
                result[n] = people[0]
        return result

    def estimate_frame(self, images: Sequence[np.ndarray], tracks: Sequence[Track]
                       ) -> list[Detection | None]:
        """The performer in one frame of each camera, updating each camera's track.

        Parameters
        ----------
        images : sequence of (H, W, 3) uint8, RGB
            One image per camera.
        tracks : sequence of Track
            Each camera's state, updated in place.

        Returns
        -------
        list of Detection or None (no performer found), one per camera.
        """
        images = list(images)
        result: list[Detection | None] = [None] * len(images)
        tracked = [(n, crop) for n, t in enumerate(tracks) if (crop := self._track_crop(t))]
        found = self._run(self.adapter, [images[n] for n, _ in tracked], [c for _, c in tracked])
        for (n, _), people in zip(tracked, found, strict=True):
            size = (images[n].shape[1], images[n].shape[0])
            if self.adapter.kind == "bottom-up":
                k = pick_performer(people, size, tracks[n].previous)
                result[n] = None if k is None else people[k]
            elif people:
                result[n] = people[0]
        lost = [n for n in range(len(images)) if result[n] is None]
        if lost:
            for n, det in zip(lost, self._bootstrap([images[n] for n in lost]), strict=True):
                result[n] = det
        for track, det in zip(tracks, result, strict=True):
            track.update(det)
        return result


def estimate_keypoints(
    inputs: Sequence[str | os.PathLike[str] | FrameSource],
    *,
    estimator: PoseEstimator | None = None,
    model: str | os.PathLike[str] | None = None,
    adapter: str = "auto",
    bootstrap: str = "auto",
    providers: Sequence[str] | None = None,
    threads: int | None = 2,
    max_frames: int | None = None,
    progress: Callable[[int], None] | None = None,
) -> list[CameraKeypoints]:
    """Estimate the performer's BODY_25 keypoints in every frame of every camera.

    Parameters
    ----------
    inputs : sequence of path or FrameSource
        Videos, image folders, or folders holding them (see
        :func:`~fvvgraph.detector.pose2d.sources.discover_sources`).
    estimator : PoseEstimator, optional
        A ready estimator (then ``model`` … ``threads`` are ignored); reusing one saves loading.
    model, adapter, bootstrap, providers, threads
        See :class:`PoseEstimator`.
    max_frames : int, optional
        Stop after this many frames per camera.
    progress : callable, optional
        Called with the number of camera-frames just done.

    Returns
    -------
    list of CameraKeypoints, in the order of the cameras found.

    Raises
    ------
    InputError
        A missing or unreadable video, image or model, or a model no adapter fits.
    """
    if max_frames is not None and max_frames < 1:
        raise InputError(f"max_frames must be at least 1, got {max_frames}")
    cameras = discover_sources(inputs)
    est = estimator or PoseEstimator(model, adapter=adapter, bootstrap=bootstrap,
                                     providers=providers, threads=threads)
    streams = [cam.frames(max_frames) for cam in cameras]
    tracks = [Track() for _ in cameras]
    points: list[list[np.ndarray]] = [[] for _ in cameras]
    conf: list[list[np.ndarray]] = [[] for _ in cameras]
    live = list(range(len(cameras)))
    J = BODY_25.n_joints
    while live:
        frames = {n: next(streams[n], None) for n in live}
        images = {n: im for n, im in frames.items() if im is not None}
        live = list(images)
        if not live:
            break
        dets = est.estimate_frame([images[n] for n in live], [tracks[n] for n in live])
        for n, det in zip(live, dets, strict=True):
            points[n].append(det.points if det is not None else np.full((J, 2), np.nan))
            conf[n].append(det.confidence if det is not None else np.zeros(J))
        if progress is not None:
            progress(len(live))
    out = []
    for n, cam in enumerate(cameras):
        if not points[n]:
            raise input_error(cam.path, "no frames to read")
        out.append(CameraKeypoints(cam.name, np.stack(points[n]), np.stack(conf[n]), cam))
    return out
