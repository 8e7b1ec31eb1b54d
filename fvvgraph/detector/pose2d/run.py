"""From camera videos or image folders to per-camera BODY_25 keypoints of the performer.

:class:`PoseEstimator` runs one frame of every camera at a time: cameras that are following the
performer run on a crop around last frame's keypoints; the others (first frame, track lost) are
bootstrapped from a whole-image pass. Crops of all cameras go to the model as one batch (the
model's batch axis made symbolic by :mod:`~fvvgraph.detector.pose2d.derive`). What to run, at
which precision and input size, is a :class:`PoseSettings`; :func:`estimate_keypoints` drives an
estimator over whole videos, decoding each camera's video in a thread of its own; writing a
capture folder is :func:`fvvgraph.detector.pose2d.capture.estimate_capture`.
"""

from __future__ import annotations

import contextlib
import logging
import os
import queue
import threading
from collections.abc import Callable, Generator, Iterator, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from fvvgraph.detector.pose2d.adapters import Detection, PoseAdapter
from fvvgraph.detector.pose2d.choose import make_adapter
from fvvgraph.detector.pose2d.crops import Crop
from fvvgraph.detector.pose2d.derive import PRECISIONS, derive_model
from fvvgraph.detector.pose2d.session import open_session
from fvvgraph.detector.pose2d.sources import FrameSource, discover_sources, prefetch
from fvvgraph.detector.pose2d.tracking import Track, pick_performer
from fvvgraph.errors import InputError, input_error
from fvvgraph.skeleton import BODY_25

__all__ = [
    "BOOTSTRAPS",
    "BOOTSTRAP_MODEL",
    "BUNDLED_MODELS",
    "DEFAULT_INPUT_SIZE",
    "DEFAULT_LANES",
    "DEFAULT_MAX_BATCH",
    "DEFAULT_MODEL",
    "DEFAULT_PRECISION",
    "DEFAULT_THREADS",
    "CameraKeypoints",
    "PoseEstimator",
    "PoseSettings",
    "bundled_model",
    "estimate_keypoints",
    "iter_keypoints",
]

log = logging.getLogger(__name__)

_MODELS_DIR = Path(__file__).resolve().parents[2] / "models"
#: Models shipped in ``fvvgraph/models`` (see its README for their licence and layouts).
BUNDLED_MODELS: dict[str, str] = {
    "tfpose_mobilenet_thin": "tfpose_mobilenet_thin.onnx",
    "pose_landmark_lite": "pose_landmark_lite.onnx",
    "pose_landmark_full": "pose_landmark_full.onnx",
}
#: The model used when none is given: BlazePose GHUM full, the one of the table of
#: ``benchmarks/bench_pose2d.py`` that sees the feet (heels, toes) within the speed asked for
#: (see docs/pose2d.md for the table and why).
DEFAULT_MODEL = "pose_landmark_full"
#: The bottom-up model a top-down one bootstraps from (it finds the performer in a whole image).
BOOTSTRAP_MODEL = "tfpose_mobilenet_thin"
#: How a top-down model finds the performer when it has no track: with the bundled bottom-up
#: model ('paf'), or from the whole image padded square ('whole-image'); 'auto' is 'paf'.
BOOTSTRAPS: tuple[str, ...] = ("auto", "paf", "whole-image")
#: Precision by default. ``benchmarks/bench_pose2d.py`` measures the table that chose it: the
#: int8 variant of the default model is faster but misses the accuracy figures (median px and
#: cm to the shipped OpenPose keypoints), so it is there to ask for, not the default.
DEFAULT_PRECISION = "float32"
#: ``(width, height)`` of the crop around a tracked performer fed to a size-free bottom-up model,
#: pixels; portrait, as a standing performer is. Chosen from the same table.
DEFAULT_INPUT_SIZE: tuple[int, int] = (240, 320)
#: Most crops per model call (memory grows with the batch; speed stops growing well before).
DEFAULT_MAX_BATCH = 8
#: Camera groups estimated at once (see :class:`PoseSettings`), and the intra-op threads of
#: each model call by default: together one thread per core of a 2-core machine.
DEFAULT_LANES = 2
DEFAULT_THREADS = 1


def bundled_model(name: str = DEFAULT_MODEL) -> Path:
    """Path of a bundled model by name (a key of :data:`BUNDLED_MODELS`)."""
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


@dataclass(frozen=True)
class PoseSettings:
    """Everything that decides what the pose front end computes (and how fast).

    Two runs with equal settings on the same videos write the same keypoint bytes; the settings
    (with the model's sha256) are what a capture's manifest records to tell whether a camera
    already written can be kept.

    Parameters
    ----------
    model : str
        A bundled model name or an ``.onnx`` path; default :data:`DEFAULT_MODEL`.
    adapter : {'auto', 'paf', 'blazepose'}
        How to read the model; ``'auto'`` detects it from the model's inputs and outputs.
    bootstrap : {'auto', 'paf', 'whole-image'}
        How a top-down model finds the performer without a track (ignored for bottom-up models).
    precision : {'float32', 'int8'}
        ``'float32'``: the model's own weights; ``'int8'``: the model statically quantised from
        its shipped calibration table (:mod:`~fvvgraph.detector.pose2d.derive`).
    input_size : (int, int) or None
        ``(width, height)`` of a tracked crop for a size-free bottom-up model, pixels (multiples
        of 8); ``None``: the model's own size. Whole-image passes always run at the model's own
        size. Ignored by fixed-size models.
    threads : int or None
        Intra-op threads of the CPU provider (``None``: onnxruntime chooses).
    providers : tuple of str or None
        onnxruntime execution providers; ``None``: the best available.
    max_batch : int
        Most crops per model call.
    lanes : int
        Camera groups estimated at once, each in a thread of its own, all sharing the one model
        session (onnxruntime runs concurrent calls safely). Two lanes of single-threaded model
        calls keep both cores of a 2-core machine busier than one lane of two-threaded calls:
        the model's layers are too small to split well across threads, and one lane's cropping
        and decoding overlaps the other's model call (``benchmarks/bench_pose2d.py`` measures
        both).
    flush_denormals : bool
        Run model calls with denormal floats flushed to zero (x86-64; see
        :mod:`~fvvgraph.detector.pose2d.denormals`): about a quarter faster on real images. On
        the trial's frames the keypoints are the same bits as with IEEE arithmetic; as nothing
        guarantees that for every model and image, it counts as a setting that decides them.
    """

    model: str = DEFAULT_MODEL
    adapter: str = "auto"
    bootstrap: str = "auto"
    precision: str = DEFAULT_PRECISION
    input_size: tuple[int, int] | None = DEFAULT_INPUT_SIZE
    threads: int | None = DEFAULT_THREADS
    providers: tuple[str, ...] | None = field(default=None)

    max_batch: int = DEFAULT_MAX_BATCH
    lanes: int = DEFAULT_LANES
    flush_denormals: bool = True

    def __post_init__(self) -> None:
        if self.bootstrap not in BOOTSTRAPS:
            raise InputError(f"unknown bootstrap {self.bootstrap!r}; expected one of "
                             f"{list(BOOTSTRAPS)}")
        if self.precision not in PRECISIONS:
            raise InputError(f"unknown precision {self.precision!r}; expected one of "
                             f"{list(PRECISIONS)}")
        if self.max_batch < 1:
            raise InputError(f"max_batch must be at least 1, got {self.max_batch}")
        if self.lanes < 1:
            raise InputError(f"lanes must be at least 1, got {self.lanes}")
        if self.input_size is not None:
            size = tuple(int(v) for v in self.input_size)
            if len(size) != 2 or size[0] % 8 or size[1] % 8 or min(size) < 32:
                raise InputError(f"input size must be two multiples of 8 pixels, at least 32, "
                                 f"got {self.input_size}")
            object.__setattr__(self, "input_size", size)
        if self.providers is not None:
            object.__setattr__(self, "providers", tuple(self.providers))

    def results_key(self) -> dict[str, Any]:
        """The settings that change the keypoints (threads, providers, batch and lanes do not on
        CPU)."""
        key = asdict(self)
        for speed_only in ("threads", "providers", "max_batch", "lanes"):
            key.pop(speed_only)
        key["input_size"] = list(self.input_size) if self.input_size else None
        return key


def _open_model(path: Path, adapter: str, precision: str, settings: PoseSettings,
                input_size: tuple[int, int] | None) -> tuple[PoseAdapter, PoseAdapter | None, Path]:
    """The adapter for tracked crops, a whole-image adapter at the model's own size (bottom-up
    models), and the model file actually run."""
    try:
        derived = derive_model(path, precision)
    except InputError:
        if precision != "float32":
            raise
        # A model whose rewritten axes do not reproduce it bit for bit is run as exported,
        # one sample per call.
        log.warning("%s: running with its fixed batch of 1", path.name)
        session = open_session(path, providers=settings.providers, threads=settings.threads,
                               flush_denormals=settings.flush_denormals)
        return make_adapter(session, adapter), None, path
    session = open_session(derived.path, providers=settings.providers, threads=settings.threads,
                           flush_denormals=settings.flush_denormals)
    size = (input_size or derived.native_size) if derived.size_free else None
    tracked = make_adapter(session, adapter, input_size=size)
    whole = None
    if derived.size_free and tracked.kind == "bottom-up":
        whole = make_adapter(session, tracked.name, input_size=derived.native_size)
    return tracked, whole, derived.path


class PoseEstimator:
    """A pose model (and, for a top-down model, its bootstrap model) ready to run.

    Parameters
    ----------
    settings : PoseSettings, optional
        What to run (default :class:`PoseSettings()`); the keywords below override its fields.
    model, adapter, bootstrap, precision, input_size, providers, threads, max_batch, lanes, \
    flush_denormals
        See :class:`PoseSettings`.
    batched : bool, optional
        Run the crops of a frame in one call (needs a dynamic batch axis) or one by one;
        default: one call when the model allows it.
    """

    def __init__(
        self,
        model: str | os.PathLike[str] | None = None,
        *,
        settings: PoseSettings | None = None,
        batched: bool | None = None,
        **overrides: Any,
    ) -> None:
        base = settings or PoseSettings()
        if model is not None:
            overrides["model"] = str(model)
        unknown = set(overrides) - set(asdict(base))
        if unknown:
            raise TypeError(f"unknown PoseEstimator options: {sorted(unknown)}")
        if "providers" in overrides and overrides["providers"] is not None:
            overrides["providers"] = tuple(overrides["providers"])
        self.settings = PoseSettings(**{**asdict(base), **overrides})
        st = self.settings
        self.batched = batched
        self.source_model = _resolve_model(st.model)
        self.adapter, whole, self.model_path = _open_model(
            self.source_model, st.adapter, st.precision, st, st.input_size)
        self.finder: PoseAdapter | None = None  # finds the performer in a whole image
        self.bootstrap = "self" if self.adapter.kind == "bottom-up" else st.bootstrap
        if self.adapter.kind == "bottom-up":
            self.finder = whole
        elif self.bootstrap in ("auto", "paf"):
            self.bootstrap = "paf"
            self.finder, whole_paf, _ = _open_model(
                bundled_model(BOOTSTRAP_MODEL), "paf", st.precision, st, None)
            self.finder = whole_paf or self.finder

    def describe(self) -> dict[str, Any]:
        """What this estimator runs: adapter, bootstrap, model file, execution providers."""
        return {"adapter": self.adapter.name, "bootstrap": self.bootstrap,
                "model_file": self.model_path.name, "providers": list(self.providers)}

    @property
    def providers(self) -> tuple[str, ...]:
        return self.adapter.session.providers

    def _run(self, adapter: PoseAdapter, images: list[np.ndarray],
             crops: list[Crop]) -> list[list[Detection]]:
        found: list[list[Detection]] = []
        step = self.settings.max_batch
        for k in range(0, len(images), step):
            part = crops[k:k + step]
            batch = np.stack([adapter.prepare(im, cr)
                              for im, cr in zip(images[k:k + step], part, strict=True)])
            outputs = adapter.session.run(batch, batched=self.batched)
            found += [adapter.decode({name: v[i] for name, v in outputs.items()}, crop)
                      for i, crop in enumerate(part)]
        return found

    def _track_crop(self, track: Track) -> Crop | None:
        if track.next_crop is not None:
            return track.next_crop
        if track.points is None or track.confidence is None:
            return None
        return self.adapter.crop_for(track.points, track.confidence)

    def _bootstrap(self, images: list[np.ndarray]) -> list[Detection | None]:
        """Find the performer afresh in each image (no history)."""
        sizes = [(im.shape[1], im.shape[0]) for im in images]
        finder = self.finder
        if finder is None and self.bootstrap == "self":
            finder = self.adapter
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


def _estimate_group(est: PoseEstimator, cameras: Sequence[FrameSource], max_frames: int | None,
                    progress: Callable[[int], None] | None) -> Iterator[CameraKeypoints]:
    """Cameras advanced frame by frame together (their crops batched); each yielded once done."""
    streams: list[Generator[np.ndarray, None, None]] = [
        prefetch(cam.frames(max_frames)) for cam in cameras]
    try:
        tracks = [Track() for _ in cameras]
        points: list[list[np.ndarray]] = [[] for _ in cameras]
        conf: list[list[np.ndarray]] = [[] for _ in cameras]
        live = list(range(len(cameras)))
        J = BODY_25.n_joints
        while live:
            frames = {n: next(streams[n], None) for n in live}
            for n in [n for n, im in frames.items() if im is None]:
                if not points[n]:
                    raise input_error(cameras[n].path, "no frames to read")
                yield CameraKeypoints(cameras[n].name, np.stack(points[n]), np.stack(conf[n]),
                                      cameras[n])
            live = [n for n in live if frames[n] is not None]
            if not live:
                break
            dets = est.estimate_frame([frames[n] for n in live],  # type: ignore[misc]
                                      [tracks[n] for n in live])
            for n, det in zip(live, dets, strict=True):
                points[n].append(det.points if det is not None else np.full((J, 2), np.nan))
                conf[n].append(det.confidence if det is not None else np.zeros(J))
            if progress is not None:
                progress(len(live))
    finally:
        for stream in streams:
            stream.close()


def iter_keypoints(
    cameras: Sequence[FrameSource],
    estimator: PoseEstimator,
    *,
    group: int | None = None,
    lanes: int | None = None,
    max_frames: int | None = None,
    progress: Callable[[int], None] | None = None,
) -> Iterator[CameraKeypoints]:
    """Each camera's keypoints as soon as it is done, ``group`` cameras at a time in each of
    ``lanes`` threads.

    A camera's result does not depend on which cameras share its group, nor on the lanes (each
    camera has its own track; the model gives every sample of a batch what it gives it alone, on
    any thread), so groups and lanes only trade memory and how soon the first camera is done
    against speed. Default lanes: the estimator's ``lanes``; default group: the estimator's
    ``max_batch``, or fewer so that every lane has cameras.
    """
    n_lanes = estimator.settings.lanes if lanes is None else lanes
    if n_lanes < 1:
        raise InputError(f"lanes must be at least 1, got {n_lanes}")
    size = group or min(estimator.settings.max_batch, -(-len(cameras) // n_lanes) or 1)
    if size < 1:
        raise InputError(f"group must be at least 1, got {size}")
    groups = [cameras[k:k + size] for k in range(0, len(cameras), size)]
    if n_lanes == 1 or len(groups) == 1:
        for cams in groups:
            yield from _estimate_group(estimator, cams, max_frames, progress)
        return
    yield from _run_lanes(estimator, groups, min(n_lanes, len(groups)), max_frames, progress)


def _run_lanes(estimator: PoseEstimator, groups: list[Sequence[FrameSource]], n_lanes: int,
               max_frames: int | None, progress: Callable[[int], None] | None
               ) -> Iterator[CameraKeypoints]:
    """Groups estimated by ``n_lanes`` threads; each camera yielded (on the caller's thread) as
    it is done. The first error stops the other lanes before their next frame and is raised."""
    done: queue.Queue[tuple[str, Any]] = queue.Queue(maxsize=2 * n_lanes)
    todo: queue.Queue[Sequence[FrameSource]] = queue.Queue()
    for cams in groups:
        todo.put(cams)
    stop = threading.Event()
    lock = threading.Lock()

    def counted(n: int) -> None:
        if stop.is_set():
            raise _Stopped
        if progress is not None:
            with lock:
                progress(n)

    def lane() -> None:
        try:
            while not stop.is_set():
                try:
                    cams = todo.get_nowait()
                except queue.Empty:
                    return
                for cam in _estimate_group(estimator, cams, max_frames, counted):
                    _put(done, ("camera", cam), stop)
        except _Stopped:
            pass
        except BaseException as exc:  # handed to the caller, who raises it
            stop.set()
            _put(done, ("error", exc), None)
        finally:
            _put(done, ("lane done", None), None)

    threads = [threading.Thread(target=lane, name=f"pose2d-lane-{k}", daemon=True)
               for k in range(n_lanes)]
    for t in threads:
        t.start()
    running = n_lanes
    try:
        while running:
            kind, value = done.get()
            if kind == "camera":
                yield value
            elif kind == "error":
                raise value
            else:
                running -= 1
    finally:
        stop.set()
        while any(t.is_alive() for t in threads):  # let lanes blocked on a full queue finish
            with contextlib.suppress(queue.Empty):
                done.get(timeout=0.05)
        for t in threads:
            t.join()


class _Stopped(Exception):
    """Raised inside a lane when another lane failed or the caller stopped reading."""


def _put(q: queue.Queue[tuple[str, Any]], item: tuple[str, Any],
         stop: threading.Event | None) -> None:
    """Put without blocking forever: a lane gives up once ``stop`` is set."""
    while True:
        try:
            q.put(item, timeout=0.05)
            return
        except queue.Full:
            if stop is not None and stop.is_set():
                raise _Stopped from None


def estimate_keypoints(
    inputs: Sequence[str | os.PathLike[str] | FrameSource],
    *,
    estimator: PoseEstimator | None = None,
    settings: PoseSettings | None = None,
    max_frames: int | None = None,
    progress: Callable[[int], None] | None = None,
    **overrides: Any,
) -> list[CameraKeypoints]:
    """Estimate the performer's BODY_25 keypoints in every frame of every camera.

    Parameters
    ----------
    inputs : sequence of path or FrameSource
        Videos, image folders, or folders holding them (see
        :func:`~fvvgraph.detector.pose2d.sources.discover_sources`).
    estimator : PoseEstimator, optional
        A ready estimator (then ``settings`` and the keywords are ignored); reusing one saves
        loading.
    settings : PoseSettings, optional
        What to run; keywords (``model=``, ``precision=`` …) override its fields.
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
    est = estimator or PoseEstimator(settings=settings, **overrides)
    done = {c.name: c for c in iter_keypoints(cameras, est, max_frames=max_frames,
                                              progress=progress)}
    return [done[cam.name] for cam in cameras]
