"""Posture rules: **crouch**, **floor**, **getup** and **getdown**, by root and trunk height.

Heights are above the floor, in leg lengths ``L`` (:mod:`~fvvgraph.detector.segment.body`).

* **floor** (lying, sitting on the floor, crawling, on hands and knees): the root lower than
  ``floor_root`` ``L``, or the trunk's highest joint lower than ``floor_trunk`` ``L``.
* **crouch** (crouching, squatting, kneeling up, sitting on a seat — a skeleton does not show the
  seat): not on the floor, and the root lower than ``crouch_root`` times its standing height.
* **getup**: the rise from the floor to standing height (neither floor nor crouch): from the
  last frame of the floor run whose trunk is within ``getup_margin`` ``L`` of the run's lowest
  (sitting up and getting the feet under belong to the getup) to the first standing frame, if
  that lasts ``getup_max_s`` or less; **getdown** the descent from the last standing frame to
  the first floor frame so low, likewise. They replace what the other rules said of those
  frames; longer stretches keep their crouch.

Runs of floor or crouch shorter than ``min_run_s`` are ignored.
"""

from __future__ import annotations

import numpy as np

from fvvgraph.detector.segment.body import BodySignals
from fvvgraph.detector.segment.parameters import SegmentParameters
from fvvgraph.detector.segment.segments import runs

__all__ = ["label_posture"]


def _long_runs(mask: np.ndarray, min_frames: float) -> np.ndarray:
    out = np.zeros_like(mask)
    for a, b in runs(mask):
        if b - a >= min_frames:
            out[a:b] = True
    return out


def label_posture(labels: np.ndarray, body: BodySignals, fps: float,
                  params: SegmentParameters) -> None:
    """Relabel, in place, the frames of ``labels (F,)`` that are on the floor, crouched or in
    between (see the module docstring)."""
    p = params
    min_frames = p.min_run_s * fps
    floor = _long_runs((body.root_height < p.floor_root) | (body.trunk_height < p.floor_trunk),
                       min_frames)
    low = body.root_height < p.crouch_root * body.standing_root
    crouch = _long_runs(low & ~floor, min_frames)
    labels[crouch] = "crouch"
    labels[floor] = "floor"
    standing = ~floor & ~low
    max_frames = p.getup_max_s * fps
    trunk = body.trunk_height
    for a, b in runs(floor):
        lowest = trunk[a:b].min()
        after = np.flatnonzero(standing[b:])
        if b < floor.size and after.size:
            stop = b + int(after[0])
            start = a + int(np.flatnonzero(trunk[a:b] <= lowest + p.getup_margin)[-1]) + 1
            if stop - start <= max_frames:
                labels[start:stop] = "getup"
        before = np.flatnonzero(standing[:a])
        if a > 0 and before.size:
            start = int(before[-1]) + 1
            stop = a + int(np.flatnonzero(trunk[a:b] <= lowest + p.getup_margin)[0])
            if stop - start <= max_frames:
                labels[start:stop] = "getdown"
