"""The flight rule: **jump**, by root height, clearance and vertical speed.

Heights are above the floor in leg lengths ``L``, vertical speeds in ``sqrt(g L)``
(:mod:`~fvvgraph.detector.segment.body`), so the rule reads a child's hop as it reads an adult's.

A *flight* is a run of frames lasting ``min_flight_s`` or more whose lowest joint is more than
``jump_clearance`` ``L`` above the floor (both feet off the ground) and in which the root rises
at least ``jump_rise`` ``L`` above its standing height (a run's flight phase does not lift the
root that far). The **jump** is the flight with its take-off and landing: before the flight,
frames while the root rises faster than ``jump_settle`` (the push-off) and before them while it
sinks faster (the counter-movement); after it, frames while the root sinks faster than
``jump_settle`` (the fall and the landing's give) and then while it rises again (recovery), each
side within ``jump_reach_s``.
"""

from __future__ import annotations

import numpy as np

from fvvgraph.detector.segment.body import BodySignals
from fvvgraph.detector.segment.parameters import SegmentParameters
from fvvgraph.detector.segment.segments import runs

__all__ = ["label_jumps"]


def _grow(v: np.ndarray, at: int, step: int, signs: tuple[int, int], settle: float,
          limit: int) -> int:
    """Move from frame ``at`` by ``step`` while ``v`` has the first sign beyond ``settle``, then
    the second, at most ``limit`` frames; returns the last frame reached."""
    end = at
    for sign in signs:
        while 0 <= end + step < v.size and abs(end + step - at) <= limit and \
                sign * v[end + step] > settle:
            end += step
    return end


def label_jumps(labels: np.ndarray, body: BodySignals, fps: float,
                params: SegmentParameters) -> None:
    """Relabel, in place, the frames of ``labels (F,)`` that make a jump."""
    p = params
    airborne = body.clearance > p.jump_clearance
    high = body.root_height > body.standing_root + p.jump_rise
    limit = max(1, round(p.jump_reach_s * fps))
    v = body.vertical_speed
    for a, b in runs(airborne):
        if b - a < p.min_flight_s * fps or not high[a:b].any():
            continue
        first = _grow(v, a, -1, (1, -1), p.jump_settle, limit)
        last = _grow(v, b - 1, 1, (-1, 1), p.jump_settle, limit)
        labels[first : last + 1] = "jump"
