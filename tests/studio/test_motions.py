"""The paper's kinds of motion found in the real takes by their rules."""

from __future__ import annotations

import numpy as np
import pytest

from fvvgraph.detector.segment import root_motion
from fvvgraph.errors import InputError
from fvvgraph.studio.motions import (
    MOTION_KINDS,
    PAPER_LENGTHS,
    cut_motions,
    find_motions,
    load_takes,
)


@pytest.fixture(scope="module")
def takes(mocap_takes):
    return load_takes([str(p) for p in mocap_takes])


@pytest.fixture(scope="module")
def motions(takes):
    return find_motions(takes)


def test_all_six_kinds_are_found_with_the_papers_lengths(motions):
    assert [m.kind for m in motions] == list(MOTION_KINDS)
    for m in motions:
        assert m.stop - m.start == PAPER_LENGTHS[m.kind]


def test_clips_obey_their_rules(takes, motions):
    clips = {c.name: c for c in cut_motions(takes, motions)}
    by_kind = {m.kind: m for m in motions}
    motion = {t: root_motion(take) for t, take in enumerate(takes)}

    def window(kind):  # speed and turn rate measured on the whole take, as the rules do
        m = by_kind[kind]
        speed, rate = motion[m.take]
        return speed[m.start : m.stop], rate[m.start : m.stop]

    speed, rate = window("walk_forward")
    assert speed.min() >= 0.6 and np.abs(rate).max() <= 30
    speed, _ = window("start_walking")
    assert speed[:15].max() < 0.15 and speed[-15:].min() >= 0.6
    speed, _ = window("stop_walking")
    assert speed[:15].min() >= 0.6 and speed[-15:].max() < 0.15
    turn = next(m for m in motions if m.kind == "turn_180")
    assert abs(turn.measure) >= 135
    arc = next(m for m in motions if m.kind == "walk_arc")
    assert 60 <= abs(arc.measure) <= 200
    jump = clips["jump"]
    feet = [jump.layout.index(j) for j in ("LeftToe", "RightToe", "LeftFoot", "RightFoot")]
    assert np.min(jump.positions[:, feet, 1], axis=1).max() > 0.1  # both feet off the floor


def test_shorter_windows_and_unknown_kinds(takes):
    short = find_motions(takes, ("walk_forward",), lengths={"walk_forward": 20})
    assert short[0].stop - short[0].start == 20
    with pytest.raises(InputError, match="motion kind"):
        find_motions(takes, ("moonwalk",))
