"""Write the virtual studio's takes as a capture folder, in the layout real captures use.

::

    CAPTURE/
      calibration.toml                 the rig (Pose2Sim TOML)
      capture.toml                     up = "y", fps, layout = "BODY_25"
      keypoints/<take>/<camera>/<take>_<camera>_<frame:012d>_keypoints.json   OpenPose JSON

so the evaluation reads its detections back through
:func:`fvvgraph.io.capture.open_capture`, the same readers as a real shoot.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from pathlib import Path

from fvvgraph._io import atomic_write_text
from fvvgraph.cameras import Camera, CameraSet
from fvvgraph.errors import InputError
from fvvgraph.io.keypoints import MultiViewKeypoints, write_openpose_camera

__all__ = ["write_capture"]


def write_capture(
    folder: str | os.PathLike[str],
    cameras: Sequence[Camera] | CameraSet,
    takes: Sequence[MultiViewKeypoints],
    *,
    fps: float = 30.0,
    progress: Callable[[int], None] | None = None,
) -> Path:
    """Write a capture folder of several takes.

    Parameters
    ----------
    folder : path
        Created if missing; must not already hold ``keypoints/`` (nothing is overwritten).
    cameras : the rig
    takes : sequence of MultiViewKeypoints
        One per take, each with every camera of the rig; take names must be unique.
    fps : float
        Frame rate recorded in ``capture.toml``.
    progress : callable, optional
        Called with 1 after each camera of each take.

    Returns
    -------
    Path of the capture folder.
    """
    from fvvgraph.io.calibration import write_calibration_toml

    root = Path(folder)
    cams = list(cameras.values()) if isinstance(cameras, CameraSet) else list(cameras)
    names = [t.take for t in takes]
    if len(set(names)) != len(names):
        raise InputError(f"write_capture: take names must be unique, got {names}")
    if (root / "keypoints").exists():
        raise InputError(f"{root}: already holds keypoints/; choose an empty folder")
    known = {cam.name for cam in cams}
    for take in takes:
        extra = [c for c in take.camera_names if c not in known]
        if extra:
            raise InputError(
                f"write_capture: take '{take.take}': cameras {extra} are not in the rig"
            )
    root.mkdir(parents=True, exist_ok=True)
    write_calibration_toml(root / "calibration.toml", cams)
    atomic_write_text(
        root / "capture.toml",
        f'# written by fvvgraph.studio\nup = "y"\nfps = {float(fps)!r}\nlayout = "BODY_25"\n',
    )
    for take in takes:
        for c, cam in enumerate(take.camera_names):
            write_openpose_camera(
                root / "keypoints" / take.take / cam,
                take.points[c],
                take.confidence[c],
                prefix=f"{take.take}_{cam}",
            )
            if progress is not None:
                progress(1)
    return root
