"""2D keypoints per camera: the multi-view container and OpenPose JSON files.

OpenPose writes one JSON file per frame per camera::

    {"version": 1.3, "people": [{"person_id": [-1], "pose_keypoints_2d": [x0, y0, c0, x1, ...]}]}

with ``c = 0`` (and ``x = y = 0``) for a keypoint it did not find.
"""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fvvgraph._io import atomic_path
from fvvgraph.errors import InputError
from fvvgraph.skeleton import SkeletonLayout

__all__ = ["MultiViewKeypoints", "write_openpose_camera", "write_openpose_frame"]


@dataclass(frozen=True, eq=False)
class MultiViewKeypoints:
    """2D keypoints of one performer seen by several cameras over a take.

    Parameters
    ----------
    camera_names : tuple of str, length C
        Names of the cameras (as the keypoint folders call them).
    points : (C, F, J, 2) float64, pixels
        Keypoint positions; NaN where missing.
    confidence : (C, F, J) float64 in [0, 1]
        0 where missing.
    layout : SkeletonLayout
    take : str
        Name of the take.
    fps : float or None
        Frame rate if the source states it (OpenPose JSON does not).
    """

    camera_names: tuple[str, ...]
    points: np.ndarray
    confidence: np.ndarray
    layout: SkeletonLayout
    take: str = "take"
    fps: float | None = None

    def __post_init__(self) -> None:
        pts = np.asarray(self.points, dtype=np.float64)
        conf = np.asarray(self.confidence, dtype=np.float64)
        C = len(self.camera_names)
        if pts.ndim != 4 or pts.shape[0] != C or pts.shape[3] != 2:
            raise InputError(f"take '{self.take}': 'points' must be (C={C}, F, J, 2), got {pts.shape}")
        if conf.shape != pts.shape[:3]:
            raise InputError(
                f"take '{self.take}': 'confidence' must be {pts.shape[:3]}, got {conf.shape}"
            )
        if pts.shape[2] != self.layout.n_joints:
            raise InputError(
                f"take '{self.take}': {pts.shape[2]} keypoints but layout "
                f"'{self.layout.name}' has {self.layout.n_joints}"
            )
        missing = np.isnan(pts).any(axis=-1) | (conf <= 0)
        pts = pts.copy()
        pts[missing] = np.nan
        conf = np.where(missing, 0.0, conf)
        object.__setattr__(self, "camera_names", tuple(self.camera_names))
        object.__setattr__(self, "points", pts)
        object.__setattr__(self, "confidence", conf)

    @property
    def n_cameras(self) -> int:
        return len(self.camera_names)

    @property
    def n_frames(self) -> int:
        return int(self.points.shape[1])


def _frame_document(points: np.ndarray, confidence: np.ndarray) -> dict[str, object]:
    """OpenPose 1.3 document for one frame; no person when every confidence is 0."""
    people = []
    if np.any(confidence > 0):
        flat = np.zeros((points.shape[0], 3))
        ok = confidence > 0
        flat[ok, :2] = points[ok]
        flat[ok, 2] = confidence[ok]
        people.append({
            "person_id": [-1],
            "pose_keypoints_2d": [round(float(v), 4) for v in flat.reshape(-1)],
            "face_keypoints_2d": [], "hand_left_keypoints_2d": [], "hand_right_keypoints_2d": [],
            "pose_keypoints_3d": [], "face_keypoints_3d": [], "hand_left_keypoints_3d": [],
            "hand_right_keypoints_3d": [],
        })
    return {"version": 1.3, "people": people}


def write_openpose_frame(path: str | os.PathLike[str], points: np.ndarray,
                         confidence: np.ndarray) -> Path:
    """Write one frame of one person, ``points (J, 2)`` px and ``confidence (J,)``, atomically."""
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(_frame_document(points, confidence), separators=(",", ":")))
    return Path(path)


def write_openpose_camera(
    folder: str | os.PathLike[str],
    points: np.ndarray,
    confidence: np.ndarray,
    *,
    prefix: str,
    start_frame: int = 0,
) -> list[Path]:
    """Write a camera's keypoints as OpenPose JSON, one file per frame.

    Parameters
    ----------
    folder : path
        The camera's keypoint folder (created if missing).
    points : (F, J, 2) float, pixels
        NaN where missing.
    confidence : (F, J) float
        0 where missing; a frame whose confidences are all 0 is written with no person.
    prefix : str
        File name prefix; files are ``<prefix>_<frame:012d>_keypoints.json`` as OpenPose names them.
    start_frame : int
        Number of the first frame.
    """
    pts = np.asarray(points, dtype=np.float64)
    conf = np.where(np.isnan(pts).any(axis=-1), 0.0, np.asarray(confidence, dtype=np.float64))
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for f in range(pts.shape[0]):
        path = out / f"{prefix}_{start_frame + f:012d}_keypoints.json"
        written.append(write_openpose_frame(path, pts[f], conf[f]))
    return written


def write_multiview(folder: str | os.PathLike[str], keypoints: MultiViewKeypoints,
                    camera_names: Sequence[str] | None = None) -> list[Path]:
    """Write every camera of ``keypoints`` into ``folder/<camera>/`` (the capture layout)."""
    names = list(camera_names or keypoints.camera_names)
    folders = []
    for c, cam in enumerate(names):
        write_openpose_camera(Path(folder) / cam, keypoints.points[c], keypoints.confidence[c],
                              prefix=f"{keypoints.take}_{cam}")
        folders.append(Path(folder) / cam)
    return folders
