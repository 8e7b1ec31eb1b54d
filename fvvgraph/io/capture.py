"""Capture folders: calibration + per-camera OpenPose keypoints of one or several takes.

The layout is specified in ``docs/formats.md``::

    CAPTURE/
      calibration.toml | .yaml | .yml | .xml   (or one *.toml with camera tables, or a
                                              calibration/ folder holding one, or intri.yml +
                                              extri.yml)
      capture.toml      optional: up, fps, layout
      labels.toml       optional
      keypoints/<camera>/*.json               one take (named after the CAPTURE folder)
      keypoints/<take>/<camera>/*.json        several takes

Pose2Sim's own layout, ``pose/cam1_json/*.json`` beside ``calibration/Calib_*.toml``, is read
as is (``pose/`` stands in for ``keypoints/``).

Cameras are matched by :func:`~fvvgraph.conventions.normalise_camera_name`, never by order. A
keypoint folder whose camera is not in the calibration is an error naming it; a calibrated
camera without keypoints in a take is skipped for that take, with one warning per
:func:`open_capture` listing all such cameras.
"""

from __future__ import annotations

import logging
import math
import os
import tomllib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

from fvvgraph._io import read_toml
from fvvgraph.cameras import CameraSet
from fvvgraph.conventions import DEFAULT_FPS, UP_CHOICES
from fvvgraph.errors import InputError, input_error
from fvvgraph.io.calibration import CALIBRATION_SUFFIXES, read_calibration
from fvvgraph.io.keypoints import MultiViewKeypoints, read_openpose_views
from fvvgraph.labels import LabelTable, read_labels
from fvvgraph.skeleton import SkeletonLayout, get_layout

__all__ = ["Capture", "open_capture"]

log = logging.getLogger(__name__)

#: Valid values of ``up`` in ``capture.toml`` (the calibration world's up axis).
_CAPTURE_KEYS = ("up", "fps", "layout")
_KEYPOINT_DIRS = ("keypoints", "pose")
_NOT_CALIBRATION = {"capture.toml", "labels.toml", "config.toml", "pyproject.toml"}

PathLike = str | os.PathLike[str]


@dataclass(frozen=True, eq=False)
class Capture:
    """A capture folder, opened: calibration, takes and settings.

    Parameters
    ----------
    root : Path
        The capture folder.
    cameras : CameraSet
        The calibration.
    takes : mapping of take name to (mapping of camera name to keypoint folder)
        Camera names are the calibration's, in calibration order; a take lists only the
        cameras that have keypoints in it.
    up : str
        One of :data:`UP_CHOICES`: the calibration world's up axis (``"auto"`` lets
        triangulation decide).
    fps : float
        Frame rate of the takes (``capture.toml``; 30 when not stated).
    layout : str or None
        Keypoint layout name from ``capture.toml`` (None: guessed from the files).
    labels : LabelTable
        From ``labels.toml`` (empty when there is none).
    calibration_path : Path or None
        The calibration file read.
    """

    root: Path
    cameras: CameraSet
    takes: Mapping[str, Mapping[str, Path]]
    up: str = "auto"
    fps: float = DEFAULT_FPS
    layout: str | None = None
    labels: LabelTable = field(default_factory=LabelTable)
    calibration_path: Path | None = None

    def __post_init__(self) -> None:
        takes = {str(t): MappingProxyType(dict(cams)) for t, cams in dict(self.takes).items()}
        object.__setattr__(self, "takes", MappingProxyType(takes))

    @property
    def take_names(self) -> list[str]:
        """Names of the takes (sorted by folder name)."""
        return list(self.takes)

    def read_take(
        self,
        take: str,
        layout: str | SkeletonLayout | None = None,
        *,
        progress: Callable[[int], None] | None = None,
    ) -> MultiViewKeypoints:
        """The 2D keypoints of one take, all its cameras on one frame axis, one performer.

        Parameters
        ----------
        take : str
            A name from :attr:`takes`.
        layout : str or SkeletonLayout, optional
            Overrides ``capture.toml``'s ``layout``; with neither, guessed from the files.
        progress : callable, optional
            Called with 1 after each keypoint file read.

        Returns
        -------
        MultiViewKeypoints
            Cameras named and ordered as in the calibration; ``fps`` is the capture's. The
            performer is chosen with the calibration (see
            :func:`~fvvgraph.io.keypoints.read_openpose_views`).
        """
        if take not in self.takes:
            raise input_error(self.root, f"no take {take!r}; takes are {self.take_names}")
        folders = self.takes[take]
        return read_openpose_views(
            folders, layout if layout is not None else self.layout, cameras=self.cameras,
            take=take, fps=self.fps, progress=progress,
        )


def open_capture(path: PathLike) -> Capture:
    """Open a capture folder (layout in the module docstring and ``docs/formats.md``).

    Raises
    ------
    InputError
        No calibration or no keypoints found, a keypoint camera missing from the calibration,
        a bad ``capture.toml`` or ``labels.toml`` field (naming the file and the field).
    """
    root = Path(path)
    if not root.is_dir():
        raise input_error(root, "capture folder not found")
    settings = _read_settings(root / "capture.toml")
    calibration_path = _find_calibration(root)
    cameras = read_calibration(calibration_path)
    takes = _find_takes(root)
    matched: dict[str, dict[str, Path]] = {}
    unused: dict[str, list[str]] = {}
    for take, folders in takes.items():
        by_camera: dict[str, Path] = {}
        for folder in folders:
            if folder.name not in cameras:
                raise input_error(
                    folder, f"camera {folder.name!r} is not in the calibration "
                    f"{calibration_path.name}; calibrated cameras are {cameras.names}"
                )
            name = cameras[folder.name].name
            if name in by_camera:
                raise input_error(
                    folder.parent, f"folders {by_camera[name].name!r} and {folder.name!r} "
                    f"are both camera {name!r}"
                )
            by_camera[name] = folder
        matched[take] = {n: by_camera[n] for n in cameras.names if n in by_camera}
        for n in cameras.names:
            if n not in by_camera:
                unused.setdefault(n, []).append(take)
    if unused:
        log.warning(
            "%s: calibrated camera(s) without keypoints are skipped: %s", root,
            "; ".join(f"{cam} (takes {', '.join(ts)})" for cam, ts in unused.items()),
        )
    labels_path = root / "labels.toml"
    return Capture(
        root=root,
        cameras=cameras,
        takes=matched,
        up=settings["up"],
        fps=settings["fps"],
        layout=settings["layout"],
        labels=read_labels(labels_path) if labels_path.is_file() else LabelTable(),
        calibration_path=calibration_path,
    )


def _read_settings(path: Path) -> dict[str, Any]:
    settings: dict[str, Any] = {"up": "auto", "fps": DEFAULT_FPS, "layout": None}
    if not path.is_file():
        return settings
    document = read_toml(path)
    unknown = sorted(set(document) - set(_CAPTURE_KEYS))
    if unknown:
        # other tools may add their own keys: say so, but do not refuse the capture
        log.warning("%s: ignoring unknown key(s) %s; known keys are %s", path, unknown,
                    list(_CAPTURE_KEYS))
    if "up" in document:
        up = document["up"]
        if not isinstance(up, str) or up.strip().lower() not in UP_CHOICES:
            raise input_error(path, f"'up' must be one of {list(UP_CHOICES)}, got {up!r}")
        settings["up"] = up.strip().lower()
    if "fps" in document:
        fps = document["fps"]
        if isinstance(fps, bool) or not isinstance(fps, int | float) or not (
            math.isfinite(fps) and fps > 0
        ):
            raise input_error(path, f"'fps' must be a positive number, got {fps!r}")
        settings["fps"] = float(fps)
    if "layout" in document:
        layout = document["layout"]
        if not isinstance(layout, str):
            raise input_error(path, f"'layout' must be a layout name, got {layout!r}")
        try:
            settings["layout"] = get_layout(layout).name
        except InputError as exc:
            raise input_error(path, str(exc), field="'layout'") from exc
    return settings


def _calibration_candidates(folder: Path) -> list[Path]:
    named = [folder / f"calibration{s}" for s in CALIBRATION_SUFFIXES]
    found = [p for p in named if p.is_file()]
    if found:
        return found[:1]
    if (folder / "intri.yml").is_file() or (folder / "intri.yaml").is_file():
        return [folder]
    return sorted(
        p for p in folder.glob("*.toml")
        if p.name.lower() not in _NOT_CALIBRATION and _has_camera_tables(p)
    )


def _has_camera_tables(path: Path) -> bool:
    try:
        document = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError, RecursionError):
        return False
    return any(isinstance(t, dict) and "matrix" in t for t in document.values())


def _find_calibration(root: Path) -> Path:
    for folder in (root, root / "calibration"):
        if not folder.is_dir():
            continue
        found = _calibration_candidates(folder)
        if len(found) > 1:
            raise input_error(
                folder, f"several calibration files {[p.name for p in found]}; keep one or "
                "name it calibration.toml"
            )
        if found:
            return found[0]
    raise input_error(
        root, "no calibration found: expected calibration.toml/.yaml/.yml/.xml, a *.toml with "
        "camera tables, or a calibration/ folder holding one"
    )


def _json_folders(folder: Path) -> list[Path]:
    return sorted(
        d for d in folder.iterdir()
        if d.is_dir() and not d.name.startswith(".") and any(d.glob("*.json"))
    )


def _find_takes(root: Path) -> dict[str, list[Path]]:
    base = next((root / d for d in _KEYPOINT_DIRS if (root / d).is_dir()), None)
    if base is None:
        raise input_error(root, f"no keypoint folder: expected {' or '.join(_KEYPOINT_DIRS)}/")
    cameras = _json_folders(base)
    takes = {
        d.name: _json_folders(d) for d in sorted(base.iterdir())
        if d.is_dir() and d not in cameras and not d.name.startswith(".")
    }
    takes = {name: cams for name, cams in takes.items() if cams}
    if cameras and takes:
        raise input_error(
            base, f"mixes camera folders {[c.name for c in cameras]} with take folders "
            f"{sorted(takes)}; use {base.name}/<camera>/ or {base.name}/<take>/<camera>/"
        )
    if cameras:
        return {root.resolve().name: cameras}
    if not takes:
        raise input_error(
            base, "no keypoints: expected <camera>/*.json or <take>/<camera>/*.json folders"
        )
    return takes
