"""DeepMimic motion files (``humanoid3d_*.txt``): the humanoid's joint rotations, as positions.

A DeepMimic motion file is JSON: ``{"Loop": "wrap" | "none", "Frames": [[...], ...]}``, one row
of 44 numbers per frame for the 13-joint humanoid (metres, Y up, the character facing +X with
its right side towards +Z)::

    duration (s) of the frame,
    root position x y z,  root rotation w x y z,
    chest w x y z,  neck w x y z,
    right_hip w x y z,  right_knee angle (rad),  right_ankle w x y z,
    right_shoulder w x y z,  right_elbow angle (rad),
    left_hip w x y z,  left_knee angle,  left_ankle w x y z,
    left_shoulder w x y z,  left_elbow angle

Quaternions are local (child relative to parent) and scalar-first; knees and elbows are hinges
about their parent's Z axis. Positions come by forward kinematics over :data:`DEEPMIMIC_OFFSETS`,
the joint origins of the humanoid (its URDF, ``pybullet_data/humanoid/humanoid.urdf``, is drawn
four times larger and loaded at scale 0.25; the offsets here are the URDF's times 0.25, which a
test checks against the file). Each output joint is a joint origin, plus the two wrists (fixed
joints at the end of the forearms); a frame's position is the parent's position plus the
parent's world rotation applied to the joint's offset.

The frame rate is 1 / the first frame's duration, snapped to a whole number of frames per second
within 0.05 % (the files store 0.016666 or 0.033332 for 60 and 30 fps; 29.97 stays 29.97). A
frame lasting a whole number of frames (within a tenth of a frame) is followed by missing
frames: they are filled by linear interpolation of the positions, with confidence 0, and a
warning names the file; any other duration is refused, since a clip has one frame rate. The
last frame's duration is 0 in some files and is not used.
"""

from __future__ import annotations

import logging
import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from fvvgraph._io import read_json
from fvvgraph.canonical_math import cos_sin, matmul3
from fvvgraph.clip import Clip
from fvvgraph.errors import input_error
from fvvgraph.skeleton import SkeletonLayout

__all__ = ["DEEPMIMIC_LAYOUT", "DEEPMIMIC_OFFSETS", "read_deepmimic"]

log = logging.getLogger(__name__)

# (joint, parent, kind) in the order the frame row stores them; the wrists are not in the row.
_JOINTS: tuple[tuple[str, str | None, str], ...] = (
    ("root", None, "root"),
    ("chest", "root", "ball"),
    ("neck", "chest", "ball"),
    ("right_hip", "root", "ball"),
    ("right_knee", "right_hip", "hinge"),
    ("right_ankle", "right_knee", "ball"),
    ("right_shoulder", "chest", "ball"),
    ("right_elbow", "right_shoulder", "hinge"),
    ("left_hip", "root", "ball"),
    ("left_knee", "left_hip", "hinge"),
    ("left_ankle", "left_knee", "ball"),
    ("left_shoulder", "chest", "ball"),
    ("left_elbow", "left_shoulder", "hinge"),
    ("right_wrist", "right_elbow", "fixed"),
    ("left_wrist", "left_elbow", "fixed"),
)

#: Offset of each joint from its parent in the parent's frame, metres (the humanoid URDF's
#: joint origins times its loading scale 0.25).
DEEPMIMIC_OFFSETS: dict[str, tuple[float, float, float]] = {
    "root": (0.0, 0.0, 0.0),
    "chest": (0.0, 0.236151, 0.0),
    "neck": (0.0, 0.223894, 0.0),
    "right_hip": (0.0, 0.0, 0.084887),
    "right_knee": (0.0, -0.421546, 0.0),
    "right_ankle": (0.0, -0.40987, 0.0),
    "right_shoulder": (-0.02405, 0.2435, 0.18311),
    "right_elbow": (0.0, -0.274788, 0.0),
    "left_hip": (0.0, 0.0, -0.084887),
    "left_knee": (0.0, -0.421546, 0.0),
    "left_ankle": (0.0, -0.40987, 0.0),
    "left_shoulder": (-0.02405, 0.2435, -0.18311),
    "left_elbow": (0.0, -0.274788, 0.0),
    "right_wrist": (0.0, -0.258947, 0.0),
    "left_wrist": (0.0, -0.258947, 0.0),
}

_NAMES = tuple(j for j, _, _ in _JOINTS)

#: The joints :func:`read_deepmimic` outputs, in this order.
DEEPMIMIC_LAYOUT = SkeletonLayout(
    "deepmimic_humanoid3d", _NAMES,
    tuple(-1 if p is None else _NAMES.index(p) for _, p, _ in _JOINTS),
)

_WIDTH = {"root": 7, "ball": 4, "hinge": 1, "fixed": 0}
#: Numbers per frame row: the duration, then every joint's values.
ROW_LENGTH = 1 + sum(_WIDTH[k] for _, _, k in _JOINTS)


def _quaternion_matrices(q: np.ndarray) -> np.ndarray:
    """``(F, 3, 3)`` rotations of scalar-first quaternions ``(F, 4)`` (normalised here)."""
    q = q / np.sqrt(q[:, 0] * q[:, 0] + q[:, 1] * q[:, 1] + q[:, 2] * q[:, 2]
                    + q[:, 3] * q[:, 3])[:, None]
    w, x, y, z = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    m = np.empty((q.shape[0], 3, 3))
    m[:, 0, 0] = 1 - 2 * (y * y + z * z)
    m[:, 0, 1] = 2 * (x * y - w * z)
    m[:, 0, 2] = 2 * (x * z + w * y)
    m[:, 1, 0] = 2 * (x * y + w * z)
    m[:, 1, 1] = 1 - 2 * (x * x + z * z)
    m[:, 1, 2] = 2 * (y * z - w * x)
    m[:, 2, 0] = 2 * (x * z - w * y)
    m[:, 2, 1] = 2 * (y * z + w * x)
    m[:, 2, 2] = 1 - 2 * (x * x + y * y)
    return m


def _hinge_matrices(angle: np.ndarray) -> np.ndarray:
    """``(F, 3, 3)`` rotations about Z by ``angle (F,)`` radians."""
    c, s = cos_sin(angle)
    m = np.zeros((angle.shape[0], 3, 3))
    m[:, 0, 0], m[:, 0, 1], m[:, 1, 0], m[:, 1, 1], m[:, 2, 2] = c, -s, s, c, 1.0
    return m


def _frames(path: Path, document: Any) -> np.ndarray:
    """The ``(F, 44)`` frame rows, checked."""
    if not isinstance(document, dict) or "Frames" not in document:
        raise input_error(path, "expected a DeepMimic motion: a JSON object with 'Frames'")
    rows = document["Frames"]
    if not isinstance(rows, list) or not rows:
        raise input_error(path, "must be a non-empty list of frame rows", field="'Frames'")
    for k, row in enumerate(rows):
        if not isinstance(row, list) or len(row) != ROW_LENGTH:
            got = f"{len(row)} values" if isinstance(row, list) else type(row).__name__
            raise input_error(path, f"must hold {ROW_LENGTH} numbers (the 13-joint humanoid), "
                              f"got {got}", field=f"'Frames'[{k}]")
        bad = [v for v in row if not (type(v) is float and math.isfinite(v))
               and not (type(v) is int and abs(v) < 2**53)]
        if bad:
            raise input_error(path, f"must hold finite numbers, got {bad[0]!r}",
                              field=f"'Frames'[{k}]")
    return np.array(rows, dtype=np.float64)


def _timing(path: Path, durations: np.ndarray) -> tuple[float, np.ndarray]:
    """The clip's fps and each row's frame index at that rate.

    A row lasting a whole multiple of the first row's duration is followed by missing frames
    (pybullet's ``humanoid3d_roll.txt`` has one lasting two frames); any other duration is
    refused.
    """
    used = durations[:-1] if durations.size > 1 else durations
    first = float(used[0])
    if not first > 0:
        raise input_error(path, f"the frame duration must be positive, got {first}",
                          field="'Frames'[0][0]")
    steps = used / first
    whole = np.rint(steps)
    off = np.flatnonzero((whole < 1) | (np.abs(steps - whole) > 0.1))
    if off.size:
        k = int(off[0])
        raise input_error(path, f"frame {k} lasts {used[k]} s, not a whole number of frame 0's "
                          f"{first} s; a clip needs one frame rate", field=f"'Frames'[{k}][0]")
    index = np.concatenate([[0], np.cumsum(whole.astype(np.int64))])[:durations.size]
    fps = 1.0 / first
    whole_fps = float(round(fps))
    return (whole_fps if abs(fps - whole_fps) <= 5e-4 * whole_fps else fps), index


def read_deepmimic(path: str | os.PathLike[str], *, name: str | None = None) -> Clip:
    """Read a DeepMimic humanoid motion file as joint positions.

    Parameters
    ----------
    path : path
        The motion file (JSON; DeepMimic names them ``*.txt``).
    name : str, optional
        Clip name; the file stem by default.

    Returns
    -------
    Clip
        ``positions (F, 15, 3)`` metres, Y up, in :data:`DEEPMIMIC_LAYOUT` (13 joints and the
        two wrists), confidence 1 (0 on frames filled in), fps from the frame duration, no
        labels.

    Raises
    ------
    InputError
        Not JSON, no ``Frames``, a row that is not 44 finite numbers, a non-positive frame
        duration or one that is not a whole number of frames (each naming the file and row).
    """
    p = Path(path)
    rows = _frames(p, read_json(p))
    fps, index = _timing(p, rows[:, 0])
    F = rows.shape[0]
    world_rotation: dict[str, np.ndarray] = {}
    positions = np.empty((F, len(_JOINTS), 3))
    at = 1
    for j, (joint, parent, kind) in enumerate(_JOINTS):
        values = rows[:, at:at + _WIDTH[kind]]
        at += _WIDTH[kind]
        if kind == "root":
            positions[:, j] = values[:, :3]
            world_rotation[joint] = _quaternion_matrices(values[:, 3:7])
            continue
        assert parent is not None  # only the root has none
        offset = np.broadcast_to(np.array(DEEPMIMIC_OFFSETS[joint])[:, None], (F, 3, 1))
        parent_rotation = world_rotation[parent]
        positions[:, j] = positions[:, _NAMES.index(parent)] + matmul3(parent_rotation,
                                                                         offset)[:, :, 0]
        if kind == "fixed":
            world_rotation[joint] = parent_rotation
        else:
            local = (_quaternion_matrices(values) if kind == "ball"
                     else _hinge_matrices(values[:, 0]))
            world_rotation[joint] = matmul3(parent_rotation, local)
    confidence = np.ones((F, len(_JOINTS)))
    if index[-1] + 1 != F:
        log.warning("%s: %d frame(s) missing (a frame lasts several frame durations); filled "
                    "by interpolation with confidence 0", p, index[-1] + 1 - F)
        frames = np.arange(index[-1] + 1)
        flat = positions.reshape(F, -1)
        positions = np.stack([np.interp(frames, index, flat[:, k]) for k in range(flat.shape[1])],
                             axis=1).reshape(frames.size, len(_JOINTS), 3)
        confidence = np.zeros((frames.size, len(_JOINTS)))
        confidence[index] = 1.0
    return Clip(positions=positions, confidence=confidence, fps=fps,
                name=name if name is not None else p.stem, layout=DEEPMIMIC_LAYOUT,
                source=str(p))
