"""The thresholds of every segmentation rule: seconds, metres per second, degrees per second, and
body proportions (leg lengths, the Froude number), so a rule holds at any frame rate and body size.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["SegmentParameters"]


@dataclass(frozen=True)
class SegmentParameters:
    """Thresholds of :func:`~fvvgraph.detector.segment.segment_frames`.

    Locomotion (m/s, degrees/s, seconds): ``stand_speed``, ``walk_speed``, ``turn_rate``,
    ``min_turn_deg``, ``min_turn_s``, ``min_run_s``, ``steady_fraction``, ``smooth_s``,
    ``heading_smooth_s``; clips: ``min_clip_s``, ``max_clip_s``.

    Body rules, in leg lengths ``L`` (hip to knee to ankle, measured on the clip) and seconds:

    run_froude : float
        A walk is a **run** where ``speed² / (g L)`` (the Froude number) exceeds this; people
        change from walking to running near 0.5 at any size.
    jump_rise : float
        A **jump** lifts the root at least this many ``L`` above its standing height ...
    jump_clearance : float
        ... while the lowest joint is this many ``L`` above the floor (a flight phase) ...
    min_flight_s : float
        ... for at least this long.
    jump_settle : float
        Take-off and landing last while the root's vertical speed exceeds this many
        ``sqrt(g L)`` (the speed of a fall from height ``L / 2``, scaled), up to ``jump_reach_s``
        before and after the flight.
    jump_reach_s : float
    crouch_root : float
        **crouch** (crouching, squatting, sitting, kneeling up): the root below this fraction
        of its standing height above the floor.
    floor_root, floor_trunk : float
        **floor** (lying, sitting on the floor, crawling): the root below ``floor_root`` ``L``
        above the floor, or every joint of the trunk below ``floor_trunk`` ``L``.
    getup_margin, getup_max_s : float
        **getup** / **getdown**: from the last floor frame whose trunk is within
        ``getup_margin`` ``L`` of the floor run's lowest to the first frame standing (root back
        above ``crouch_root``), if that lasts at most ``getup_max_s``; the reverse to the floor.
    idle_body_speed : float
        **idle** (standing in place while the body moves: shifting weight, gesturing): a stand
        whose joints move, relative to the root, faster than this many ``L`` per second on
        average ...
    min_idle_s : float
        ... for at least this long.
    body_smooth_s : float
        Gaussian smoothing of the body signals (heights, vertical and joint speeds).
    """

    stand_speed: float = 0.15
    walk_speed: float = 0.5
    turn_rate: float = 60.0
    min_turn_deg: float = 60.0
    min_turn_s: float = 0.3
    min_run_s: float = 0.4
    steady_fraction: float = 0.8
    min_clip_s: float = 0.4
    max_clip_s: float = 10.0
    smooth_s: float = 0.2
    heading_smooth_s: float = 0.3
    run_froude: float = 0.5
    jump_rise: float = 0.15
    jump_clearance: float = 0.1
    min_flight_s: float = 0.1
    jump_settle: float = 0.05
    jump_reach_s: float = 0.5
    crouch_root: float = 0.7
    floor_root: float = 0.25
    floor_trunk: float = 0.9
    getup_margin: float = 0.15
    getup_max_s: float = 4.0
    idle_body_speed: float = 0.6
    min_idle_s: float = 1.0
    body_smooth_s: float = 0.1
