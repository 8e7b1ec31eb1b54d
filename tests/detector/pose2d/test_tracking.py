"""Picking the performer and following them."""

from __future__ import annotations

import numpy as np
import pytest

from fvvgraph.detector.pose2d.adapters import Detection
from fvvgraph.detector.pose2d.tracking import Track, person_size, pick_performer


def _person(cx: float, cy: float, height: float, n: int = 25) -> Detection:
    rng = np.random.default_rng(int(cx + cy))
    pts = np.column_stack([cx + (rng.random(n) - 0.5) * height * 0.4,
                           cy + (rng.random(n) - 0.5) * height])
    return Detection(pts, np.full(n, 0.8), 1.0)


SIZE = (1080, 1920)


def test_bystander_at_the_edge_loses_to_the_performer() -> None:
    # Pose2Sim cam01: the performer near the middle, a smaller person at the left edge.
    performer, bystander = _person(420, 750, 800), _person(65, 510, 460)
    assert pick_performer([bystander, performer], SIZE) == 1
    # Even a bystander as large as the performer loses when standing at the edge.
    assert pick_performer([_person(40, 900, 800), performer], SIZE) == 1


def test_larger_central_person_wins() -> None:
    assert pick_performer([_person(540, 960, 300), _person(600, 900, 900)], SIZE) == 1


def test_previous_frame_decides_and_a_jump_is_refused() -> None:
    a, b = _person(300, 900, 700), _person(800, 900, 700)
    assert pick_performer([a, b], SIZE, (b.points + 5.0, b.confidence)) == 1
    far = (b.points + 600.0, b.confidence)
    assert pick_performer([a, b], SIZE, far) is None


def test_nobody() -> None:
    assert pick_performer([], SIZE) is None
    one_joint = Detection(np.array([[1.0, 2.0]]), np.array([0.9]), 1.0)
    assert pick_performer([one_joint], SIZE) is None
    assert person_size(one_joint.points, one_joint.confidence) == 0.0


@pytest.mark.parametrize("found", [True, False], ids=["found", "lost"])
def test_track_update(found: bool) -> None:
    track = Track()
    assert not track.active and track.previous is None
    det = _person(500, 900, 700)
    track.update(det)
    assert track.active
    track.update(det if found else None)
    assert track.active is found


def test_whole_person_beats_a_fragment_of_it() -> None:
    # The decoder may leave a few joints of the performer as a separate "person".
    whole = _person(500, 900, 700)
    fragment = Detection(np.where(np.arange(25)[:, None] < 6, whole.points + 1.0, np.nan),
                         np.where(np.arange(25) < 6, 0.8, 0.0), 0.5)
    noisy = Detection(whole.points + 15.0, whole.confidence, 1.0)
    assert pick_performer([fragment, noisy], SIZE, (whole.points, whole.confidence)) == 1
