"""Writing a capture folder from camera videos: the input of ``fvvgraph triangulate``.

::

    CAPTURE/
      keypoints/<camera>/<camera>_<frame:012d>_keypoints.json   OpenPose 1.3, BODY_25
      pose2d-cameras/<camera>.json   how each camera was made, and the sha256 of each of its files
      calibration.toml        the calibration given, copied byte for byte
      capture.toml            fps and layout, unless one is already there
      pose2d.json             what produced the keypoints (format fvvgraph.pose2d, version 1)

Cameras are written one by one as they finish: each camera's keypoints go into a hidden temporary
folder renamed into place once complete, then its manifest (``pose2d-cameras/<camera>.json``,
format ``fvvgraph.pose2d-camera``) is written atomically. A run that is interrupted (killed, a
full disk, a corrupt video) leaves every camera either complete or absent; a rerun with the same
settings keeps each camera whose manifest matches the settings, the model, the video's sha256
and the bytes of every keypoint file, and estimates only the others.
"""

from __future__ import annotations

import logging
import os
import shutil
import tempfile
from collections.abc import Callable, Iterable, Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from fvvgraph._io import atomic_write_bytes, atomic_write_text, sha256_file, write_json
from fvvgraph.detector.pose2d.derive import DERIVE_RECIPE
from fvvgraph.detector.pose2d.run import (
    CameraKeypoints,
    PoseEstimator,
    PoseSettings,
    _resolve_model,
    iter_keypoints,
)
from fvvgraph.detector.pose2d.sources import FrameSource, discover_sources
from fvvgraph.errors import input_error
from fvvgraph.io.keypoints import write_openpose_camera
from fvvgraph.skeleton import BODY_25

__all__ = [
    "CAMERA_FORMAT",
    "POSE2D_FORMAT",
    "POSE2D_VERSION",
    "camera_key",
    "completed_cameras",
    "estimate_capture",
    "write_camera",
    "write_capture",
]

log = logging.getLogger(__name__)

POSE2D_FORMAT = "fvvgraph.pose2d"
POSE2D_VERSION = 1
CAMERA_FORMAT = "fvvgraph.pose2d-camera"
_MANIFESTS = "pose2d-cameras"


def camera_key(source: FrameSource, settings: PoseSettings, model_sha256: str,
               max_frames: int | None) -> dict[str, Any]:
    """What a camera's keypoints depend on: video bytes, model bytes, settings, code version."""
    from fvvgraph import __version__
    from fvvgraph.detector.pose2d.derive import calibration_table

    video = source.path
    digest = sha256_file(video) if video.is_file() else _folder_digest(source.files)
    table = calibration_table(_resolve_model(settings.model))
    uses_table = settings.precision == "int8" and table.is_file()
    return {"camera": source.name, "source": video.name, "source_sha256": digest,
            "max_frames": max_frames, "model_sha256": model_sha256,
            "calibration_sha256": sha256_file(table) if uses_table else None,
            "settings": settings.results_key(), "recipe": DERIVE_RECIPE,
            "generator": f"fvvgraph {__version__}"}


def _folder_digest(files: Iterable[Path]) -> str:
    import hashlib

    digest = hashlib.sha256()
    for f in files:
        digest.update(f.name.encode() + b"\0" + sha256_file(f).encode() + b"\0")
    return digest.hexdigest()


def _clean_leftovers(root: Path) -> None:
    """Remove the hidden temporary folders a killed run left in ``keypoints/``."""
    if root.is_dir():
        for p in root.iterdir():
            if p.name.startswith(".") and p.is_dir():
                shutil.rmtree(p, ignore_errors=True)


def write_camera(out: str | os.PathLike[str], cam: CameraKeypoints,
                 key: dict[str, Any] | None = None) -> Path:
    """Write one camera's keypoints into ``out/keypoints/<camera>/`` atomically, then its manifest.

    Returns the camera folder. The manifest records ``key`` (see :func:`camera_key`), the frame
    count and the sha256 of every file written.
    """
    root = Path(out)
    manifest = root / _MANIFESTS / f"{cam.name}.json"
    manifest.unlink(missing_ok=True)  # the folder below is about to change
    target = _write_camera(root / "keypoints", cam)
    files = {p.name: sha256_file(p) for p in sorted(target.iterdir())}
    write_json(manifest, {
        "format": CAMERA_FORMAT, "version": 1, "key": key or {}, "frames": cam.n_frames,
        "fps": cam.source.fps, "size": list(cam.source.size), "source": str(cam.source.path),
        "frames_with_person": int(np.count_nonzero(cam.confidence.max(axis=1) > 0)),
        "files": files,
    })
    return target


def completed_cameras(out: str | os.PathLike[str],
                      keys: dict[str, dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """The cameras of ``keys`` already complete and valid in the capture ``out``, with manifests.

    Valid: the manifest names the same key, its camera folder holds exactly the files it lists,
    and each file's sha256 matches.
    """
    import json

    root = Path(out)
    done: dict[str, dict[str, Any]] = {}
    for name, key in keys.items():
        path = root / _MANIFESTS / f"{name}.json"
        folder = root / "keypoints" / name
        try:
            manifest = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            continue
        if not isinstance(manifest, dict) or manifest.get("format") != CAMERA_FORMAT \
                or manifest.get("key") != key or not folder.is_dir():
            continue
        files = manifest.get("files", {})
        present = {p.name for p in folder.iterdir()}
        if present != set(files) or any(sha256_file(folder / f) != h for f, h in files.items()):
            log.warning("%s: keypoint files do not match its manifest; estimating it again",
                        folder)
            continue
        done[name] = manifest
    return done


def _write_camera(root: Path, cam: CameraKeypoints) -> Path:
    """Write one camera's folder next to its final place, then swap it in."""
    root.mkdir(parents=True, exist_ok=True)
    target = root / cam.name
    tmp = Path(tempfile.mkdtemp(prefix=f".{cam.name}.", dir=root))
    try:
        write_openpose_camera(tmp, cam.points, cam.confidence, prefix=cam.name)
        if target.exists():
            old = Path(tempfile.mkdtemp(prefix=f".{cam.name}.old.", dir=root))
            os.replace(target, old / cam.name)
            os.replace(tmp, target)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.replace(tmp, target)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return target


def _read_calibration_bytes(calibration: str | os.PathLike[str] | None) -> bytes | None:
    if calibration is None:
        return None
    calib = Path(calibration)
    try:
        return calib.read_bytes()
    except OSError as exc:
        reason = exc.strerror or exc
        raise input_error(calib, f"cannot read the calibration ({reason})") from exc


def _finish(root: Path, manifests: Sequence[dict[str, Any]], names: Sequence[str],
            calibration: str | os.PathLike[str] | None, calib_bytes: bytes | None,
            provenance: dict[str, object] | None) -> None:
    """The capture-wide files, once every camera is written."""
    if calib_bytes is not None and calibration is not None:
        atomic_write_bytes(root / f"calibration{Path(calibration).suffix or '.toml'}", calib_bytes)
    fps = next((m["fps"] for m in manifests if m.get("fps")), None)
    if not (root / "capture.toml").exists():
        lines = ["# written by fvvgraph pose2d", f'layout = "{BODY_25.name}"']
        if fps:
            lines.append(f"fps = {float(fps)!r}")
        atomic_write_text(root / "capture.toml", "\n".join(lines) + "\n")
    from fvvgraph import __version__

    document: dict[str, object] = {
        "format": POSE2D_FORMAT,
        "version": POSE2D_VERSION,
        "generator": f"fvvgraph {__version__}",
        "layout": BODY_25.name,
        **(provenance or {}),
        "cameras": [
            {"name": name, "source": m["source"], "frames": m["frames"], "fps": m["fps"],
             "size": m["size"], "frames_with_person": m["frames_with_person"]}
            for name, m in zip(names, manifests, strict=True)
        ],
    }
    write_json(root / "pose2d.json", document)


def write_capture(
    out: str | os.PathLike[str],
    cameras: Sequence[CameraKeypoints],
    *,
    calibration: str | os.PathLike[str] | None = None,
    provenance: dict[str, object] | None = None,
) -> Path:
    """Write estimated keypoints as a capture folder (layout in this module's docstring).

    Parameters
    ----------
    out : path
        The capture folder (created if needed). Camera folders already there are replaced;
        other files are kept.
    cameras : sequence of CameraKeypoints
    calibration : path, optional
        Calibration file copied unchanged to ``out/calibration<suffix>``.
    provenance : dict, optional
        Extra fields for ``pose2d.json`` (model, adapter …).

    Returns
    -------
    Path of the capture folder.
    """
    root = Path(out)
    calib_bytes = _read_calibration_bytes(calibration)
    if root.exists() and not root.is_dir():
        raise input_error(root, "the capture folder is a file")
    import json

    manifests = []
    for cam in cameras:
        write_camera(root, cam)
        manifests.append(json.loads((root / _MANIFESTS / f"{cam.name}.json").read_text()))
    _finish(root, manifests, [c.name for c in cameras], calibration, calib_bytes, provenance)
    return root


def estimate_capture(
    inputs: Sequence[str | os.PathLike[str] | FrameSource],
    out: str | os.PathLike[str],
    *,
    calibration: str | os.PathLike[str] | None = None,
    settings: PoseSettings | None = None,
    scheduler: Any = None,
    group: int | None = None,
    max_frames: int | None = None,
    progress: Callable[[int], None] | None = None,
    on_camera: Callable[[str, bool], None] | None = None,
    **overrides: Any,
) -> Path:
    """Estimate 2D keypoints in camera videos or image folders and write a capture folder.

    Cameras already complete and valid in ``out`` from a run with the same settings are kept
    (:func:`completed_cameras`); the others are estimated and written one by one as they finish.

    Parameters
    ----------
    inputs : sequence of path or FrameSource
        One video or image folder per camera, or folders holding them.
    out : path
        The capture folder to write (see :func:`write_capture`).
    calibration : path, optional
        Calibration copied into the capture unchanged, so it is ready for ``fvvgraph triangulate``.
    settings : PoseSettings, optional
        What to run; keywords (``model=``, ``precision=``, ``input_size=`` …) override its fields.
    scheduler : str or distributed.Client, optional
        A Dask scheduler address (``tcp://host:8786``) or client: cameras run as Dask tasks, each
        worker with its own onnxruntime session (:mod:`~fvvgraph.detector.pose2d.distributed`).
        The keypoints are the same bytes as a local run's.
    group : int, optional
        Cameras estimated together (their crops batched), locally or per Dask task; default the
        settings' ``max_batch``.
    max_frames : int, optional
        Stop after this many frames per camera.
    progress : callable, optional
        Called with the number of camera-frames just done (local runs; a Dask run reports whole
        cameras).
    on_camera : callable, optional
        Called with ``(camera name, estimated)`` for every camera once it is in place:
        ``estimated`` is False for a camera kept from an earlier run.

    Returns
    -------
    Path of the capture folder.
    """
    if calibration is not None and not Path(calibration).is_file():
        raise input_error(calibration, "calibration file not found")
    if max_frames is not None and max_frames < 1:
        from fvvgraph.errors import InputError

        raise InputError(f"max_frames must be at least 1, got {max_frames}")
    root = Path(out)
    if root.exists() and not root.is_dir():
        raise input_error(root, "the capture folder is a file")
    calib_bytes = _read_calibration_bytes(calibration)
    base = settings or PoseSettings()
    if overrides:
        from dataclasses import asdict

        if "providers" in overrides and overrides["providers"] is not None:
            overrides["providers"] = tuple(overrides["providers"])
        base = PoseSettings(**{**asdict(base), **overrides})
    cameras = discover_sources(inputs)
    model_path = _resolve_model(base.model)
    if not model_path.is_file():
        raise input_error(model_path, "model file not found")
    model_sha = sha256_file(model_path)
    keys = {cam.name: camera_key(cam, base, model_sha, max_frames) for cam in cameras}
    _clean_leftovers(root / "keypoints")
    done = completed_cameras(root, keys)
    for name in done:
        log.info("%s: complete from an earlier run, kept", name)
        if on_camera is not None:
            on_camera(name, False)
    todo = [cam for cam in cameras if cam.name not in done]
    seen: dict[str, Any] = {}  # what the estimators ran with: providers, adapter, bootstrap
    if todo:
        results: Iterator[CameraKeypoints]
        if scheduler is not None:
            from fvvgraph.detector.pose2d.distributed import dask_cameras

            results = dask_cameras(scheduler, todo, base, group=group or 1,
                                   max_frames=max_frames, seen=seen)
        else:
            estimator = PoseEstimator(settings=base)
            seen.update(estimator.describe())
            results = iter_keypoints(todo, estimator, group=group, max_frames=max_frames,
                                     progress=progress)
        import json

        for cam in results:
            write_camera(root, cam, keys[cam.name])
            done[cam.name] = json.loads((root / _MANIFESTS / f"{cam.name}.json").read_text())
            if on_camera is not None:
                on_camera(cam.name, True)
    provenance: dict[str, object] = {
        "model": {"file": model_path.name, "sha256": model_sha},
        "settings": base.results_key(),
        "adapter": seen.get("adapter"),
        "bootstrap": seen.get("bootstrap"),
        "providers": seen.get("providers", []),
        "threads": base.threads,
        "estimated": [c.name for c in todo],
    }
    names = [cam.name for cam in cameras]
    _finish(root, [done[n] for n in names], names, calibration, calib_bytes, provenance)
    return root
