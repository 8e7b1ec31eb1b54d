"""Writing a capture folder from camera videos: the input of ``fvvgraph triangulate``.

::

    CAPTURE/
      keypoints/<camera>/<camera>_<frame:012d>_keypoints.json   OpenPose 1.3, BODY_25
      calibration.toml        the calibration given, copied byte for byte
      capture.toml            fps and layout, unless one is already there
      pose2d.json             what produced the keypoints (format fvvgraph.pose2d, version 1)

Each camera's keypoints are written into a hidden temporary folder and renamed into place once
complete, so a failure (a corrupt video, a full disk) leaves no camera half-written. All cameras
are estimated before the first one is written.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from fvvgraph._io import atomic_write_bytes, atomic_write_text, sha256_file, write_json
from fvvgraph.detector.keypoints import write_openpose_camera
from fvvgraph.detector.pose2d.run import CameraKeypoints, PoseEstimator, estimate_keypoints
from fvvgraph.detector.pose2d.sources import FrameSource
from fvvgraph.errors import input_error
from fvvgraph.skeleton import BODY_25

__all__ = ["POSE2D_FORMAT", "POSE2D_VERSION", "estimate_capture", "write_capture"]

POSE2D_FORMAT = "fvvgraph.pose2d"
POSE2D_VERSION = 1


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
    calib_bytes = None
    if calibration is not None:
        calib = Path(calibration)
        try:
            calib_bytes = calib.read_bytes()
        except OSError as exc:
            reason = exc.strerror or exc
            raise input_error(calib, f"cannot read the calibration ({reason})") from exc
    if root.exists() and not root.is_dir():
        raise input_error(root, "the capture folder is a file")
    for cam in cameras:
        _write_camera(root / "keypoints", cam)
    if calib_bytes is not None and calibration is not None:
        atomic_write_bytes(root / f"calibration{Path(calibration).suffix or '.toml'}", calib_bytes)
    fps = next((c.source.fps for c in cameras if c.source.fps), None)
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
            {
                "name": c.name,
                "source": str(c.source.path),
                "frames": c.n_frames,
                "fps": c.source.fps,
                "size": list(c.source.size),
                "frames_with_person": int(np.count_nonzero(c.confidence.max(axis=1) > 0)),
            }
            for c in cameras
        ],
    }
    write_json(root / "pose2d.json", document)
    return root


def estimate_capture(
    inputs: Sequence[str | os.PathLike[str] | FrameSource],
    out: str | os.PathLike[str],
    *,
    calibration: str | os.PathLike[str] | None = None,
    model: str | os.PathLike[str] | None = None,
    adapter: str = "auto",
    bootstrap: str = "auto",
    providers: Sequence[str] | None = None,
    threads: int | None = 2,
    max_frames: int | None = None,
    progress: Callable[[int], None] | None = None,
) -> Path:
    """Estimate 2D keypoints in camera videos or image folders and write a capture folder.

    Parameters
    ----------
    inputs : sequence of path or FrameSource
        One video or image folder per camera, or folders holding them.
    out : path
        The capture folder to write (see :func:`write_capture`).
    calibration : path, optional
        Calibration copied into the capture unchanged, so it is ready for ``fvvgraph triangulate``.
    model, adapter, bootstrap, providers, threads
        See :class:`~fvvgraph.detector.pose2d.run.PoseEstimator`.
    max_frames : int, optional
        Stop after this many frames per camera.
    progress : callable, optional
        Called with the number of camera-frames just done.

    Returns
    -------
    Path of the capture folder.
    """
    if calibration is not None and not Path(calibration).is_file():
        raise input_error(calibration, "calibration file not found")
    estimator = PoseEstimator(model, adapter=adapter, bootstrap=bootstrap, providers=providers,
                              threads=threads)
    cameras = estimate_keypoints(inputs, estimator=estimator, max_frames=max_frames,
                                 progress=progress)
    provenance: dict[str, object] = {
        "model": {"file": estimator.model_path.name, "sha256": sha256_file(estimator.model_path)},
        "adapter": estimator.adapter.name,
        "bootstrap": estimator.bootstrap,
        "providers": list(estimator.providers),
        "threads": threads,
    }
    return write_capture(out, cameras, calibration=calibration, provenance=provenance)
