"""2D keypoints per camera: the multi-view container and OpenPose JSON files.

OpenPose writes one JSON file per frame per camera::

    {"version": 1.3, "people": [{"person_id": [-1], "pose_keypoints_2d": [x0, y0, c0, x1, ...]}]}

with ``c = 0`` (and ``x = y = 0``) for a keypoint it did not find. Versions 1.0 and 1.1 call the
field ``pose_keypoints`` and have no ``person_id``; ``person_id`` is ignored anyway (it is -1
unless OpenPose's tracker ran), the performer is found by :mod:`fvvgraph.io._performer`.

File names are OpenPose's ``<name>_000000000012_keypoints.json`` or Pose2Sim's
``cam01.0012.json``: the frame number is the last run of digits in the name.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fvvgraph._io import atomic_path
from fvvgraph.cameras import CameraSet
from fvvgraph.errors import InputError
from fvvgraph.io._openpose import read_camera_people, resolve_layout
from fvvgraph.io._performer import chain, choose_across_cameras, track_people
from fvvgraph.skeleton import SkeletonLayout

__all__ = [
    "MultiViewKeypoints",
    "read_openpose_camera",
    "read_openpose_views",
    "write_multiview",
    "write_openpose_camera",
    "write_openpose_frame",
]

PathLike = str | os.PathLike[str]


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
    frame_numbers : (F,) int64 or None
        The source's number of each frame (from the file names), when read from files.
    """

    camera_names: tuple[str, ...]
    points: np.ndarray
    confidence: np.ndarray
    layout: SkeletonLayout
    take: str = "take"
    fps: float | None = None
    frame_numbers: np.ndarray | None = None

    def __post_init__(self) -> None:
        pts = np.asarray(self.points, dtype=np.float64)
        conf = np.asarray(self.confidence, dtype=np.float64)
        C = len(self.camera_names)
        if pts.ndim != 4 or pts.shape[0] != C or pts.shape[3] != 2:
            raise InputError(
                f"take '{self.take}': 'points' must be (C={C}, F, J, 2), got {pts.shape}"
            )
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
        if self.frame_numbers is not None:
            numbers = np.asarray(self.frame_numbers, dtype=np.int64).reshape(-1)
            if numbers.shape != (pts.shape[1],):
                raise InputError(
                    f"take '{self.take}': 'frame_numbers' must have {pts.shape[1]} entries, "
                    f"got {numbers.size}"
                )
            numbers.flags.writeable = False
            object.__setattr__(self, "frame_numbers", numbers)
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


def _layout_arg(layout: str | SkeletonLayout | None) -> SkeletonLayout | None:
    if layout is None or isinstance(layout, SkeletonLayout):
        return layout
    from fvvgraph.skeleton import get_layout

    return get_layout(layout)


def _as_points(people: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(F, J, 3)`` x, y, c → points ``(F, J, 2)`` (NaN where c = 0) and confidence ``(F, J)``."""
    conf = np.clip(people[..., 2], 0.0, 1.0)
    pts = np.where((conf > 0)[..., None], people[..., :2], np.nan)
    return pts, np.where(conf > 0, conf, 0.0)


def read_openpose_camera(
    folder: PathLike,
    layout: str | SkeletonLayout | None = None,
    *,
    expected_joints: int | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Read one camera's OpenPose JSON files: the performer's keypoints in every frame.

    Parameters
    ----------
    folder : path
        Folder of ``*.json`` files, one per frame (frame number = last run of digits in the name).
    layout : str or SkeletonLayout, optional
        What the keypoints are. BODY_25 and BODY_25B both have 25 keypoints, so pass it; without
        it the count decides (17 → COCO_17, 25 → BODY_25, logged, 26 → HALPE_26).
    expected_joints : int, optional
        Keypoints per person every file must have (checked when ``layout`` is None; with a
        layout it must equal the layout's joint count).

    Returns
    -------
    points : (F, J, 2) float64, pixels
        NaN where the keypoint (or the performer) is missing.
    confidence : (F, J) float64 in [0, 1]
        0 where missing.
    frame_numbers : (F,) int64
        The frame number of each row, sorted (from the file names).

    Notes
    -----
    With several people in a file the performer is chosen by tracking and scoring (rules 1, 2
    and 4 of :func:`read_openpose_views`; no calibration here).

    Raises
    ------
    InputError
        Naming the file and the field: truncated or non-JSON file, missing ``people`` or
        ``pose_keypoints_2d``, a keypoint count that does not fit the layout, duplicate frames.
    """
    views = read_openpose_views({"camera": Path(folder)}, layout, expected_joints=expected_joints)
    numbers = views.frame_numbers if views.frame_numbers is not None else np.arange(views.n_frames)
    return views.points[0].copy(), views.confidence[0].copy(), numbers.copy()


def read_openpose_views(
    folders: Mapping[str, PathLike],
    layout: str | SkeletonLayout | None = None,
    *,
    cameras: CameraSet | None = None,
    expected_joints: int | None = None,
    take: str = "take",
    fps: float | None = None,
    progress: Callable[[int], None] | None = None,
) -> MultiViewKeypoints:
    """Read several cameras' OpenPose JSON folders onto one frame axis, one performer.

    Parameters
    ----------
    folders : mapping of camera name to folder
        The keypoint folder of each camera; the names become ``camera_names`` (in this order).
    layout : str or SkeletonLayout, optional
        As in :func:`read_openpose_camera`; a guessed layout holds for every camera.
    cameras : CameraSet, optional
        Calibration of these cameras (matched by name). When given, the performer is the
        person whose keypoints agree across cameras (rule 3 below), not only the biggest.
    expected_joints : int, optional
        As in :func:`read_openpose_camera`.
    take : str
        Name of the take.
    fps : float, optional
        Frame rate to record (OpenPose JSON states none).
    progress : callable, optional
        Called with 1 after each file read.

    Returns
    -------
    MultiViewKeypoints
        ``points (C, F, J, 2)`` px over the union of all cameras' frame numbers (sorted); a frame
        a camera lacks is "no detection" there (NaN, confidence 0). ``frame_numbers`` is set.

    Notes
    -----
    Choosing the performer among several people:

    1. per camera, people are tracked frame to frame (Hungarian assignment on the mean keypoint
       distance over the body size; a jump above half a body size starts a new track; a
       leftover partial skeleton fitting the same track on joints the match lacks, i.e. one
       body OpenPose split in two, is merged into it);
    2. each track scores median body size (px) x frames present x mean confidence; without
       ``cameras`` each camera's best-scoring track is the performer;
    3. with ``cameras``, each camera in turn swaps to the track lying closest (median symmetric
       epipolar distance, px) to the other cameras' choices, until no camera changes;
    4. tracks that continue the chosen one without overlapping it in time (within one body
       size at the join) are appended to it.
    """
    if not folders:
        raise InputError("read_openpose_views: 'folders' is empty; expected one folder per camera")
    resolved = _layout_arg(layout)
    if resolved is not None and expected_joints not in (None, resolved.n_joints):
        raise InputError(
            f"read_openpose_views: 'expected_joints' is {expected_joints} but layout "
            f"'{resolved.name}' has {resolved.n_joints} keypoints"
        )
    expected = 3 * expected_joints if expected_joints else None
    names = [str(n) for n in folders]
    cams = None if cameras is None else cameras.ordered(names)
    read = []
    for name in names:
        cam_people = read_camera_people(Path(folders[name]), resolved, expected, progress)
        if resolved is None and cam_people.n_values:
            resolved = resolve_layout(None, cam_people.n_values, cam_people.folder,
                                      cam_people.people)
            expected = cam_people.n_values
        read.append(cam_people)
    if resolved is None:
        resolved = resolve_layout(None, 0, Path(folders[names[0]]))
    J = resolved.n_joints
    numbers = np.unique(np.concatenate([r.frame_numbers for r in read]))
    index = [np.searchsorted(numbers, r.frame_numbers) for r in read]
    tracks = [track_people([p.reshape(-1, J, 3) for p in r.people]) for r in read]
    choice = choose_across_cameras(tracks, index, len(numbers), J, cams)
    people = np.zeros((len(names), len(numbers), J, 3))
    for c, (ts, k) in enumerate(zip(tracks, choice, strict=True)):
        if k is not None:
            performer = chain(ts[k], ts)
            people[c, index[c]] = performer.points(len(index[c]), J)
    points, confidence = _as_points(people)
    return MultiViewKeypoints(
        camera_names=tuple(names), points=points, confidence=confidence, layout=resolved,
        take=take, fps=fps, frame_numbers=numbers,
    )
