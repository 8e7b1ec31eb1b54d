"""The paper's six kinds of motion, cut from real mocap takes by rules over root speed and heading.

The paper animated its avatar with six Mixamo clips (Section 5.1): walk forward (45 frames),
start walking (71), stop walking (72), jump (57), turn 180 degrees (24) and walk in a circle (67).
Here they are found in the long real takes of :func:`fvvgraph.samples.mocap_takes` (30 fps) with
windows of the paper's lengths, from the root's floor speed ``s`` (m/s) and the body's turn rate
``r`` (degrees/s, + = left) of :func:`fvvgraph.detector.segment.root_motion`:

``walk_forward``
    ``s >= 0.6`` in every frame, ``|r| <= 30`` in every frame; the straightest (least summed
    ``|r|``) such window.
``start_walking``
    still (``s < 0.15``) through its first 0.5 s, walking (``s >= 0.6``) through its last 0.5 s,
    turning ``<= 30`` degrees in all; the straightest.
``stop_walking``
    the mirror image: walking through the first 0.5 s, still through the last 0.5 s.
``jump``
    centred on a flight phase: both feet (every foot and toe joint) at least 8 cm above the take's
    floor (its 5th-percentile lowest-foot height) for 3 frames or more; the highest flight.
``turn_180``
    the window whose total turn is closest to 180 degrees (at least 135); if the takes have none,
    ``turn_90`` instead: closest to 90 degrees (at least 60).
``walk_arc``
    ``s >= 0.6`` and ``|r| >= 15`` with one sign in every frame, total turn 60–200 degrees; the
    steadiest (least variance of ``r``). The paper's "walking in a circle".

A kind the takes do not hold is left out (and :func:`find_motions` says which were found), never
replaced by something else. Windows are searched in every take; ties go to the earliest.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from fvvgraph.clip import Clip
from fvvgraph.errors import InputError

__all__ = ["MOTION_KINDS", "PAPER_LENGTHS", "Motion", "cut_motions", "find_motions", "load_takes"]

#: Kinds searched, in the paper's order (Figure 4, Table 1).
MOTION_KINDS = ("walk_forward", "start_walking", "stop_walking", "jump", "turn_180", "walk_arc")
#: The paper's clip lengths, frames at 30 fps (``turn_90`` stands in for ``turn_180``).
PAPER_LENGTHS = {
    "walk_forward": 45,
    "start_walking": 71,
    "stop_walking": 72,
    "jump": 57,
    "turn_180": 24,
    "turn_90": 24,
    "walk_arc": 67,
}

_WALK = 0.6
_STILL = 0.15
_FOOT_JOINTS = ("LeftFoot", "LeftToe", "RightFoot", "RightToe")


@dataclass(frozen=True)
class Motion:
    """A window ``[start, stop)`` of take number ``take`` holding one kind of motion.

    ``measure`` is what the rule measured: degrees turned for turns and arcs, metres of flight
    for a jump, summed ``|turn rate|`` (degrees) for straight walks.
    """

    kind: str
    take: int
    take_name: str
    start: int
    stop: int
    measure: float

    def to_dict(self) -> dict[str, object]:
        return {
            "kind": self.kind,
            "take": self.take_name,
            "start": self.start,
            "stop": self.stop,
            "frames": self.stop - self.start,
            "measure": round(self.measure, 3),
        }


def load_takes(paths: Sequence[str] | None = None) -> list[Clip]:
    """The real walking takes (default: :func:`fvvgraph.samples.mocap_takes`) as clips."""
    from fvvgraph.io.bvh import read_bvh

    if paths is None:
        from fvvgraph.samples import mocap_takes

        paths = [str(p) for p in mocap_takes()]
    return [read_bvh(p) for p in paths]


def _windows(x: np.ndarray, width: int) -> np.ndarray:
    return np.lib.stride_tricks.sliding_window_view(x, width)


def _pick(score: np.ndarray, ok: np.ndarray) -> int | None:
    if not ok.any():
        return None
    return int(np.flatnonzero(ok)[np.argmin(score[ok])])


def _search(kind: str, clip: Clip, width: int) -> tuple[int, float, float] | None:
    """Best window start of ``kind`` in ``clip``: (start, rank key, measure), or None."""
    from fvvgraph.detector.segment import root_motion

    if clip.n_frames < width:
        return None
    speed, rate = root_motion(clip)
    sw, rw = _windows(speed, width), _windows(rate, width)
    turned = rw.sum(axis=1) / clip.fps  # degrees
    bend = np.abs(rw).sum(axis=1) / clip.fps
    edge = max(1, round(0.5 * clip.fps))
    if kind == "walk_forward":
        ok = (sw.min(axis=1) >= _WALK) & (np.abs(rw).max(axis=1) <= 30)
        k = _pick(bend, ok)
        return None if k is None else (k, float(bend[k]), float(bend[k]))
    if kind in ("start_walking", "stop_walking"):
        first, last = sw[:, :edge], sw[:, -edge:]
        if kind == "start_walking":
            ok = (first.max(axis=1) < _STILL) & (last.min(axis=1) >= _WALK)
        else:
            ok = (first.min(axis=1) >= _WALK) & (last.max(axis=1) < _STILL)
        ok &= np.abs(turned) <= 30
        k = _pick(bend, ok)
        return None if k is None else (k, float(bend[k]), float(bend[k]))
    if kind in ("turn_180", "turn_90"):
        goal, least = (180.0, 135.0) if kind == "turn_180" else (90.0, 60.0)
        miss = np.abs(np.abs(turned) - goal)
        k = _pick(miss, np.abs(turned) >= least)
        return None if k is None else (k, float(miss[k]), float(turned[k]))
    if kind == "walk_arc":
        same_sign = (rw.min(axis=1) >= 15) | (rw.max(axis=1) <= -15)
        ok = (
            (sw.min(axis=1) >= _WALK) & same_sign & (np.abs(turned) >= 60) & (np.abs(turned) <= 200)
        )
        var = rw.var(axis=1)
        k = _pick(var, ok)
        return None if k is None else (k, float(var[k]), float(turned[k]))
    if kind == "jump":
        return _search_jump(clip, width)
    raise InputError(f"motion kind: expected one of {[*MOTION_KINDS, 'turn_90']}, got {kind!r}")


def _search_jump(clip: Clip, width: int) -> tuple[int, float, float] | None:
    joints = [clip.layout.joints.index(j) for j in _FOOT_JOINTS if j in clip.layout.joints]
    if len(joints) < 2:
        return None
    lowest = np.nanmin(clip.positions[:, joints, 1], axis=1)
    floor = float(np.nanpercentile(lowest, 5))
    flying = lowest - floor >= 0.08
    padded = np.concatenate([[False], flying, [False]])
    edges = np.flatnonzero(padded[1:] != padded[:-1])
    best: tuple[int, float, float] | None = None
    for a, b in zip(edges[::2], edges[1::2], strict=True):
        if b - a < 3:
            continue
        height = float((lowest[a:b] - floor).max())
        start = int(np.clip((a + b) // 2 - width // 2, 0, clip.n_frames - width))
        if best is None or -height < best[1]:
            best = (start, -height, height)
    return best


def find_motions(
    takes: Sequence[Clip],
    kinds: Sequence[str] = MOTION_KINDS,
    *,
    lengths: Mapping[str, int] | None = None,
) -> list[Motion]:
    """Find one window of each kind in the takes (rules in the module docstring).

    Parameters
    ----------
    takes : sequence of Clip
        Real takes of the mocap rig, metres, Y up.
    kinds : sequence of str
        From :data:`MOTION_KINDS`.
    lengths : mapping of kind to frames, optional
        Window lengths (default :data:`PAPER_LENGTHS`).

    Returns
    -------
    list of Motion, in the order of ``kinds``; kinds not found are absent.
    """
    if not takes:
        raise InputError("find_motions: no takes given")
    sizes = {**PAPER_LENGTHS, **(lengths or {})}
    found = []
    for kind in kinds:
        if kind not in MOTION_KINDS:
            raise InputError(f"motion kind: expected one of {list(MOTION_KINDS)}, got {kind!r}")
        tries = [kind, "turn_90"] if kind == "turn_180" else [kind]
        for name in tries:
            width = int(sizes[name])
            if width < 3:
                raise InputError(f"motion lengths: {name!r} must be >= 3 frames, got {width}")
            best: tuple[float, int, int, float] | None = None
            for t, clip in enumerate(takes):
                hit = _search(name, clip, width)
                if hit is not None and (best is None or hit[1] < best[0]):
                    best = (hit[1], t, hit[0], hit[2])
            if best is not None:
                _, t, start, measure = best
                found.append(Motion(name, t, takes[t].name, start, start + width, measure))
                break
    return found


def cut_motions(takes: Sequence[Clip], motions: Sequence[Motion]) -> list[Clip]:
    """The clips of ``motions``, named after their kind and labelled with it."""
    return [takes[m.take].slice(m.start, m.stop, name=m.kind, labels=(m.kind,)) for m in motions]
