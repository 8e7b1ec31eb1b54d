"""BVH motion capture files → :class:`~fvvgraph.clip.Clip` of joint positions (forward kinematics).

Conventions followed (those of the exporters and readers in common use):

* A joint's transform is ``T(offset) · R1 · R2 · R3`` where ``R1..R3`` are its rotation channels
  in the order the ``CHANNELS`` line declares them (any order, any subset; degrees). So
  ``Zrotation Yrotation Xrotation`` gives ``Rz @ Ry @ Rx``.
* Position channels, on any joint, *replace* the matching component of the joint's ``OFFSET``
  (the root of a typical file repeats its first frame's position as its offset).
* Positions keep the file's axes (BVH files are Y up by convention); only units are converted.
* ``Frame Time`` gives the fps; it snaps to the nearest common rate (an integer, or
  24000/1001, 30000/1001, 60000/1001) whose frame time, printed to the file's decimals, is the
  file's text (``0.033333`` → 30 fps exactly, not 30.0003).
* The file's unit is given, or picked so that the performer is human-sized
  (:func:`fvvgraph.io.units.choose_units`).

Lenient where Blender's importer is (checked against Blender 4.2's ``import_anim.bvh``): every
non-blank line after ``Frame Time`` is a frame, whatever ``Frames`` says (a mismatch is read
with one warning naming the file); blank lines, a missing final newline, CRLF or CR line ends
and tabs are read as any whitespace. Strict where the file is wrong: a value that is not a
finite number, or a frame line whose value count is not the hierarchy's channel count, is an
:class:`~fvvgraph.errors.InputError` naming the file and the line.
"""

from __future__ import annotations

import io
import logging
import os
import re
from collections.abc import Callable
from dataclasses import dataclass
from itertools import chain
from pathlib import Path
from typing import Any

import numpy as np

from fvvgraph import _compiled
from fvvgraph.canonical_math import cos_sin_degrees
from fvvgraph.clip import Clip
from fvvgraph.conventions import LENGTH_UNITS
from fvvgraph.errors import InputError, input_error
from fvvgraph.io.units import check_units, choose_units
from fvvgraph.skeleton import SkeletonLayout

__all__ = ["BVH_UNITS", "read_bvh", "read_bvh_layout"]

log = logging.getLogger(__name__)

#: Metres per file unit for each ``units`` value of :func:`read_bvh` (besides ``'auto'``).
BVH_UNITS = LENGTH_UNITS
_AXES = {"X": 0, "Y": 1, "Z": 2}
_CHANNELS = {f"{a}{kind}" for a in "XYZ" for kind in ("position", "rotation")}
_COMMON_RATES = [float(r) for r in range(1, 241)] + [24000 / 1001, 30000 / 1001, 60000 / 1001]

PathLike = str | os.PathLike[str]


@dataclass
class _Joint:
    name: str
    parent: int
    offset: np.ndarray
    channels: tuple[str, ...]
    column: int  # index of the first channel in a MOTION line
    end_site: bool = False


@dataclass
class _Hierarchy:
    joints: list[_Joint]
    n_channels: int
    motion_line: int  # 0-based index of the MOTION line


def _parse_hierarchy(path: Path, lines: list[str]) -> _Hierarchy:
    motion = next((n for n, line in enumerate(lines) if line.strip() == "MOTION"), len(lines))
    tokens = [(tok, n) for n, line in enumerate(lines[: motion + 1]) for tok in line.split()]
    joints: list[_Joint] = []
    stack: list[int] = []  # open joints, innermost last
    column = 0
    i = 0

    def fail(message: str, at: int) -> Exception:
        line = tokens[at][1] + 1 if at < len(tokens) else len(lines)
        return input_error(path, f"line {line}: {message}")

    def numbers(at: int, count: int, what: str) -> np.ndarray:
        try:
            values = np.array([float(tokens[at + k][0]) for k in range(count)])
        except (ValueError, IndexError):
            raise fail(f"{what} needs {count} numbers", at) from None
        if not np.isfinite(values).all():
            raise fail(f"{what} needs {count} finite numbers, got "
                       f"{[tokens[at + k][0] for k in range(count)]}", at)
        return values

    if not tokens or tokens[0][0] != "HIERARCHY":
        raise input_error(path, "line 1: expected 'HIERARCHY' (not a BVH file?)")
    i = 1
    while i < len(tokens):
        tok = tokens[i][0]
        if tok == "MOTION":
            if stack:
                raise fail(f"joint '{joints[stack[-1]].name}' is not closed before MOTION", i)
            if not joints:
                raise fail("no ROOT joint before MOTION", i)
            return _Hierarchy(joints, column, tokens[i][1])
        if tok in ("ROOT", "JOINT") or (tok == "End" and i + 1 < len(tokens)
                                          and tokens[i + 1][0] == "Site"):
            end = tok == "End"
            if tok == "ROOT" and stack:
                raise fail("ROOT inside another joint", i)
            if tok == "JOINT" and not stack:
                raise fail("JOINT outside any ROOT", i)
            if end and not stack:
                raise fail("End Site outside any joint", i)
            name = "" if end else (tokens[i + 1][0] if i + 1 < len(tokens) else "")
            if not end and not name:
                raise fail(f"{tok} needs a name", i)
            if i + 2 >= len(tokens) or tokens[i + 2][0] != "{":
                raise fail(f"expected '{{' after {tok} {name}".rstrip(), i)
            if i + 3 >= len(tokens) or tokens[i + 3][0] != "OFFSET":
                raise fail(f"expected OFFSET in {tok} {name}".rstrip(), i + 3)
            offset = numbers(i + 4, 3, "OFFSET")
            i += 7
            channels: tuple[str, ...] = ()
            if not end and i < len(tokens) and tokens[i][0] == "CHANNELS":
                try:
                    count = int(tokens[i + 1][0])
                except (ValueError, IndexError):
                    raise fail("CHANNELS needs a count", i) from None
                channels = tuple(t for t, _ in tokens[i + 2 : i + 2 + count])
                bad = [c for c in channels if c not in _CHANNELS]
                if len(channels) != count or bad:
                    raise fail(f"CHANNELS of '{name}': expected {count} of "
                               f"{sorted(_CHANNELS)}, got {list(channels)}", i)
                i += 2 + count
            parent = stack[-1] if stack else -1
            if end:
                name = f"{joints[parent].name}_End"
            joints.append(_Joint(name, parent, offset, channels, column, end))
            column += len(channels)
            stack.append(len(joints) - 1)
            continue
        if tok == "}":
            if not stack:
                raise fail("unbalanced '}'", i)
            stack.pop()
            i += 1
            continue
        raise fail(f"unexpected {tok!r} in HIERARCHY", i)
    raise input_error(path, "no MOTION section")


def _compiled_kernel(name: str) -> Callable[..., Any] | None:
    """The C extension's kernel ``name`` (``motion_values``, ``forward_kinematics``: the numpy
    path's values bit for bit, ten times faster or more), or None on numpy's kernels
    (:mod:`fvvgraph._compiled`)."""
    ext = _compiled.extension()
    return None if ext is None else getattr(ext, name)


def _read_lines(path: Path) -> list[str]:
    try:
        return Path(path).read_text(encoding="utf-8", errors="replace").splitlines()
    except FileNotFoundError as exc:
        raise input_error(path, "file not found") from exc
    except OSError as exc:
        raise input_error(path, f"cannot read ({exc.strerror or exc})") from exc


def _layout(hierarchy: _Hierarchy, name: str, include_end_sites: bool) -> tuple[SkeletonLayout,
                                                                                  list[int]]:
    """The layout and, for each of its joints, the index into ``hierarchy.joints``."""
    keep = [j for j, jt in enumerate(hierarchy.joints) if include_end_sites or not jt.end_site]
    new = {old: k for k, old in enumerate(keep)}
    names = [hierarchy.joints[j].name for j in keep]
    # an End Site named like a real joint (rare) gets a numbered name
    for k, n in enumerate(names):
        if names.count(n) > 1 and hierarchy.joints[keep[k]].end_site:
            names[k] = f"{n}{k}"
    parents = [new.get(hierarchy.joints[j].parent, -1) for j in keep]
    return SkeletonLayout(name, tuple(names), tuple(parents)), keep


def read_bvh_layout(path: PathLike, *, include_end_sites: bool = False) -> SkeletonLayout:
    """The skeleton of a BVH file (joints in file order, parents from the hierarchy).

    The layout is named after the file stem; End Sites, if included, are ``<parent>_End``.
    """
    p = Path(path)
    lines = _read_lines(p)
    return _layout(_parse_hierarchy(p, lines), p.stem, include_end_sites)[0]


def _motion(path: Path, lines: list[str], hierarchy: _Hierarchy) -> tuple[np.ndarray, float, str]:
    """``(F, n_channels)`` channel values, the frame time (s) and its text."""
    n_frames, frame_time, frame_text, at = _motion_header(path, lines, hierarchy)
    return _values(path, lines, at, n_frames, hierarchy.n_channels), frame_time, frame_text


def _motion_header(path: Path, lines: list[str],
                   hierarchy: _Hierarchy) -> tuple[int, float, str, int]:
    """``Frames`` and ``Frame Time`` after MOTION: the frame count, the frame time (s), its
    text, and the index of the line after it."""
    at = hierarchy.motion_line + 1
    header: dict[str, str] = {}
    for key in ("Frames", "Frame Time"):
        while at < len(lines) and not lines[at].strip():
            at += 1
        # any whitespace, any case, as Blender's importer splits and compares them
        pattern = key.replace(" ", r"\s+")
        m = re.match(rf"\s*{pattern}\s*:\s*(\S+)\s*$", lines[at] if at < len(lines) else "",
                     re.IGNORECASE)
        if m is None:
            raise input_error(path, f"line {at + 1}: expected '{key}: <number>' after MOTION")
        header[key] = m.group(1)
        at += 1
    try:
        n_frames = int(header["Frames"])
        frame_time = float(header["Frame Time"])
    except ValueError:
        raise input_error(path, f"line {at - 1}: 'Frames' must be an integer and 'Frame Time' "
                          f"a number, got {header}"[:300]) from None
    if n_frames < 0:
        raise input_error(path, f"line {at - 1}: 'Frames' must be a count >= 0, got {n_frames}")
    if not (np.isfinite(frame_time) and frame_time > 0):
        raise input_error(path, f"'Frame Time' must be a positive number, got {frame_time}")
    return n_frames, frame_time, header["Frame Time"], at


def _compiled_read(path: Path) -> tuple[_Hierarchy, np.ndarray, float, str] | None:
    """The hierarchy, channel values, frame time and its text read with the compiled parser:
    the file's bytes, the lines decoded only up to ``Frame Time``, the numbers parsed straight
    from the bytes after it. ``None`` (the general reader then reads the file and names any
    error) when the kernel is not there or anything is irregular: numbers it leaves to numpy's
    parser, a header it cannot find, any error in the hierarchy or the MOTION header."""
    kernel = _compiled_kernel("motion_values")
    if kernel is None:
        return None
    try:
        raw = path.read_bytes()
    except OSError:
        return None  # the general reader names it
    motion = raw.find(b"MOTION")
    mark = raw.find(b"Frame Time", motion) if motion >= 0 else -1
    ends = [k for k in (raw.find(b"\n", mark), raw.find(b"\r", mark)) if k >= 0] \
        if mark >= 0 else []
    if not ends:
        return None
    cut = min(ends) + 1
    if raw[cut - 1:cut + 1] == b"\r\n":
        cut += 1
    if cut >= len(raw):
        return None
    # Decoded and split as _read_lines does: the same lines, so the same hierarchy and header.
    lines = raw[:cut].decode("utf-8", errors="replace").splitlines()
    try:
        hierarchy = _parse_hierarchy(path, lines)
        n_frames, frame_time, frame_text, at = _motion_header(path, lines, hierarchy)
    except InputError:
        return None
    if at != len(lines):
        return None
    # 'Frames' is only a claim (the lines decide, see the module docstring): a count the bytes
    # left cannot hold, each value at least a digit and a separator, goes to the general reader.
    if not 0 < n_frames * max(1, hierarchy.n_channels) <= (len(raw) - cut + 1) // 2:
        return None
    values = np.empty((n_frames, hierarchy.n_channels))
    if kernel(np.frombuffer(raw, dtype=np.uint8, offset=cut), n_frames, hierarchy.n_channels,
              values) != 0:
        return None
    return hierarchy, values, frame_time, frame_text


def _values(path: Path, lines: list[str], at: int, n_frames: int,
            C: int) -> np.ndarray:
    """The MOTION lines from ``at`` on as ``(n_frames, C)`` values, or the error naming the
    line."""
    if not any(line.strip() for line in lines[at:]):
        raise input_error(path, f"'Frames' says {n_frames} but the MOTION section has no frame "
                          "lines; a clip needs at least one frame")
    try:  # fast path: numpy's C parser; any irregularity falls through to the line checks
        values = np.loadtxt(io.StringIO("\n".join(lines[at:])), dtype=np.float64, ndmin=2,
                            comments=None)
    except ValueError:
        values = np.zeros((0, 0))
    if values.shape == (n_frames, C) and np.isfinite(values).all():
        return values
    rows = [(n, line.split()) for n, line in enumerate(lines[at:], start=at) if line.strip()]
    for n, row in rows:
        if len(row) != C:
            raise input_error(
                path, f"line {n + 1} (MOTION frame {n - at + 1}): expected {C} channel values as "
                f"the hierarchy declares, got {len(row)}"
            )
    try:
        values = np.array(list(chain.from_iterable(r for _, r in rows)), dtype=np.float64)
        finite = bool(np.isfinite(values).all())
    except ValueError:
        finite = False
    if not finite:
        for n, row in rows:
            try:
                ok = bool(np.isfinite(np.array(row, dtype=np.float64)).all())
            except ValueError:
                ok = False
            if not ok:
                raise input_error(path, f"line {n + 1}: channel values must be finite numbers, "
                                  f"got {' '.join(row)[:80]!r}")
    if len(rows) != n_frames:
        # As Blender's importer does: every frame line is a frame, whatever 'Frames' says.
        log.warning("%s: 'Frames' says %d but the MOTION section has %d frame lines; read "
                    "all %d (as Blender does)", path, n_frames, len(rows), len(rows))
    return values.reshape(len(rows), C)


def _fps(frame_time: float, text: str) -> float:
    decimals = len(text.split(".")[1]) if "." in text and "e" not in text.lower() else None
    if decimals is not None and decimals > 17:  # more than a double holds: the exact rate
        decimals = None
    exact = 1.0 / frame_time
    if decimals is not None:
        printed = f"{frame_time:.{decimals}f}"
        fits = [r for r in _COMMON_RATES if f"{1.0 / r:.{decimals}f}" == printed]
        if fits:  # with few decimals several fit ("0.04": 23..27): take the nearest
            return min(fits, key=lambda r: abs(r - exact))
    return exact


def _axis_rotation(axis: str, c: np.ndarray, s: np.ndarray) -> np.ndarray:
    """``(3, 3, F)`` rotations about the X, Y or Z axis of cosines ``c`` and sines ``s (F,)``."""
    out = np.zeros((3, 3, c.size))
    a = _AXES[axis]
    b, d = (a + 1) % 3, (a + 2) % 3
    out[a, a] = 1.0
    out[b, b] = c
    out[d, d] = c
    out[b, d] = -s
    out[d, b] = s
    return out


def _matmul3_last(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a @ b`` for 3x3 matrices laid out ``(3, 3, F)`` (``b`` also vectors ``(3, F)``): the
    arithmetic of :func:`fvvgraph.canonical_math.matmul3` (each entry ``a_i0 b_0j + a_i1 b_1j
    + a_i2 b_2j`` in that order, one ufunc call per step), on contiguous rows of frames, which
    numpy runs several times faster than the frames-first layout's strided broadcasts."""
    if b.ndim == 2:
        return a[:, 0] * b[0] + a[:, 1] * b[1] + a[:, 2] * b[2]
    return a[:, 0, None] * b[None, 0] + a[:, 1, None] * b[None, 1] + a[:, 2, None] * b[None, 2]


def _forward_kinematics(hierarchy: _Hierarchy, values: np.ndarray) -> np.ndarray:
    """``(F, n_joints, 3)`` world positions (file units) of every joint and End Site.

    Canonical arithmetic (:mod:`fvvgraph.canonical_math`): the same positions on every machine,
    so that everything computed from a take is too. The frames are the last axis while it
    runs (see :func:`_matmul3_last`); every value is the one the frames-first products give.
    """
    F = values.shape[0]
    n = len(hierarchy.joints)
    compiled = _compiled_kernel("forward_kinematics")
    if compiled is not None:
        width = max([1, *(len(joint.channels) for joint in hierarchy.joints)])
        rotation = np.zeros((n, width), dtype=bool)
        axes = np.zeros((n, width), dtype=np.int64)
        for j, joint in enumerate(hierarchy.joints):
            for k, channel in enumerate(joint.channels):
                rotation[j, k] = channel[1:] == "rotation"
                axes[j, k] = _AXES[channel[0]]
        out = np.empty((F, n, 3))
        compiled(np.array([joint.parent for joint in hierarchy.joints], dtype=np.int64),
                 np.array([joint.offset for joint in hierarchy.joints], dtype=np.float64),
                 np.array([len(joint.channels) for joint in hierarchy.joints], dtype=np.int64),
                 rotation, axes,
                 np.array([joint.column for joint in hierarchy.joints], dtype=np.int64),
                 np.ascontiguousarray(values, dtype=np.float64), out)
        return out
    positions = np.empty((n, 3, F))
    rotations = np.empty((n, 3, 3, F))
    angle_cols = [joint.column + k for joint in hierarchy.joints
                  for k, channel in enumerate(joint.channels) if channel[1:] != "position"]
    # Every angle's cosine and sine in one elementwise pass (the same bits as one at a time).
    cos_all, sin_all = cos_sin_degrees(np.ascontiguousarray(values[:, angle_cols].T))
    trig = {col: k for k, col in enumerate(angle_cols)}
    identity = np.broadcast_to(np.eye(3)[:, :, None], (3, 3, F))
    for j, joint in enumerate(hierarchy.joints):
        local_t = np.empty((3, F))
        local_t[:] = np.asarray(joint.offset, dtype=np.float64)[:, None]
        local_r: np.ndarray | None = None
        # rotations compose in declared order: R = R_first @ R_second @ ... (intrinsic)
        for k, channel in enumerate(joint.channels):
            axis, kind, col = channel[0], channel[1:], joint.column + k
            if kind == "position":
                local_t[_AXES[axis]] = values[:, col]
                continue
            turn = _axis_rotation(axis, cos_all[trig[col]], sin_all[trig[col]])
            local_r = turn if local_r is None else _matmul3_last(local_r, turn)
        if joint.parent < 0:
            positions[j] = local_t
            rotations[j] = identity if local_r is None else local_r
        else:
            parent_r = rotations[joint.parent]
            positions[j] = positions[joint.parent] + _matmul3_last(parent_r, local_t)
            rotations[j] = parent_r if local_r is None else _matmul3_last(parent_r, local_r)
    # Frames first again, C-contiguous (reductions downstream depend on the memory layout).
    return np.ascontiguousarray(positions.transpose(2, 0, 1))


def _rest_pose(hierarchy: _Hierarchy) -> np.ndarray:
    """``(n_joints, 3)`` positions (file units) of the hierarchy's offsets alone: no rotation,
    each position channel at its joint's offset."""
    rest = np.zeros((1, hierarchy.n_channels))
    for joint in hierarchy.joints:
        for k, channel in enumerate(joint.channels):
            if channel[1:] == "position":
                rest[0, joint.column + k] = joint.offset[_AXES[channel[0]]]
    return _forward_kinematics(hierarchy, rest)[0]


def read_bvh(
    path: PathLike,
    *,
    units: str = "auto",
    include_end_sites: bool = False,
    name: str | None = None,
) -> Clip:
    """Read a BVH file as joint positions.

    Parameters
    ----------
    path : path
        The ``.bvh`` file.
    units : {'auto', 'm', 'cm', 'mm', 'inch', 'ft', 'cmu'}
        The file's length unit (:data:`~fvvgraph.conventions.LENGTH_UNITS`; ``cmu`` is the CMU
        database's 1/0.45 inch). ``'auto'`` takes the one unit that makes the performer 1.2 to
        2.2 m tall, measured on the frames (End Sites included), else on the rest pose (see
        :func:`fvvgraph.io.units.choose_units`; the decision is logged at INFO and kept in the
        clip's ``file_units`` and ``units_note``).
    include_end_sites : bool
        Also output End Sites as joints (``<parent>_End``).
    name : str, optional
        Clip name; the file stem by default.

    Returns
    -------
    Clip
        ``positions (F, J, 3)`` metres (the file's axes), confidence 1, fps from ``Frame Time``,
        layout named after the file stem, no labels, ``source`` the path, ``file_units`` the
        unit read.

    Raises
    ------
    InputError
        A malformed hierarchy, a MOTION line whose value count does not match the channels
        the hierarchy declares (naming the line and both counts), a value that is not a finite
        number, 0 frames, unknown ``units``, or ``'auto'`` finding no human-sized unit.
    """
    check_units(units, path)
    p = Path(path)
    read = _compiled_read(p)
    if read is None:
        lines = _read_lines(p)
        hierarchy = _parse_hierarchy(p, lines)
        values, frame_time, frame_text = _motion(p, lines, hierarchy)
    else:
        hierarchy, values, frame_time, frame_text = read
    layout, keep = _layout(hierarchy, p.stem, include_end_sites)
    positions = _forward_kinematics(hierarchy, values)
    rest = _rest_pose(hierarchy) if units == "auto" else None
    choice = choose_units(p, units, positions, rest_pose=rest)
    positions = positions[:, keep] * choice.metres_per_unit
    return Clip(
        positions=positions,
        confidence=np.ones(positions.shape[:2]),
        fps=_fps(frame_time, frame_text),
        name=name if name is not None else p.stem,
        layout=layout,
        source=str(p),
        file_units=choice.unit,
        units_note=choice.note,
    )
