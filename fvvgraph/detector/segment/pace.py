"""Pace rules: **run** among walks, **idle** among stands.

* **run**: walk frames (rule 2 of :mod:`~fvvgraph.detector.segment.locomotion`) whose Froude
  number ``speed² / (g L)`` exceeds ``run_froude`` (0.5, where people change from walking to
  running at any size), in runs of ``min_run_s`` or more. Starts and stops around a run keep
  their labels.
* **idle**: stand frames whose joints move relative to the root faster than
  ``idle_body_speed`` leg lengths per second on average (weight shifts, gestures, fidgets), in
  runs of ``min_idle_s`` or more; a stand holds still.
"""

from __future__ import annotations

import numpy as np

from fvvgraph.detector.segment.body import GRAVITY, BodySignals
from fvvgraph.detector.segment.parameters import SegmentParameters
from fvvgraph.detector.segment.segments import runs

__all__ = ["label_idle", "label_running"]


def label_running(labels: np.ndarray, speed: np.ndarray, body: BodySignals, fps: float,
                    params: SegmentParameters) -> None:
    """Relabel, in place, walk frames of ``labels (F,)`` that are fast enough to be a run.

    ``speed (F,)`` is the root's floor speed in m/s."""
    froude = speed * speed / (GRAVITY * body.leg_length)
    fast = (labels == "walk") & (froude > params.run_froude)
    for a, b in runs(fast):
        if b - a >= params.min_run_s * fps:
            labels[a:b] = "run"


def label_idle(labels: np.ndarray, body: BodySignals, fps: float,
               params: SegmentParameters) -> None:
    """Relabel, in place, stand frames of ``labels (F,)`` where the body moves: idle."""
    moving = (labels == "stand") & (body.body_speed > params.idle_body_speed)
    for a, b in runs(moving):
        if b - a >= params.min_idle_s * fps:
            labels[a:b] = "idle"
