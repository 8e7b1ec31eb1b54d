"""The paper's kinds of motion found in the real takes by their rules."""

from __future__ import annotations

import numpy as np
import pytest

from fvvgraph.detector.segment import root_motion
from fvvgraph.errors import InputError
from fvvgraph.evaluation.groundtruth import binary_classification, ground_truth_distances, normalise
from fvvgraph.studio.avatar import build_avatar
from fvvgraph.studio.motions import (
    MOTION_KINDS,
    PAPER_LENGTHS,
    cut_motions,
    find_motions,
    load_takes,
)
from fvvgraph.studio.skinning import scale_positions, skin


@pytest.fixture(scope="module")
def takes(mocap_takes):
    return load_takes([str(p) for p in mocap_takes])


@pytest.fixture(scope="module")
def motions(takes):
    return find_motions(takes)


def test_all_six_kinds_are_found_with_the_papers_lengths(motions):
    # These takes' one half turn within 0.8 s is a pivot on the spot: a walking quarter turn,
    # sharing poses with the other clips, stands in and says so by its name.
    assert [m.kind for m in motions] == [
        "turn_90" if k == "turn_180" else k for k in MOTION_KINDS]
    for m in motions:
        assert m.stop - m.start == PAPER_LENGTHS[m.kind]


def test_without_sharing_poses_the_half_turn_is_kept(takes):
    (turn,) = find_motions(takes, ("turn_180",), share_poses=False)
    assert turn.kind == "turn_180" and abs(turn.measure) >= 135


@pytest.mark.slow
def test_most_pairs_of_different_clips_have_similar_and_dissimilar_frames(takes, motions):
    """The paper's Table 1 coverage, from the ground truth alone: at least 10 of the 15 pairs of
    different clips hold frames similar (normalised ground truth < 0.3) and frames not."""
    clips = cut_motions(takes, motions)
    avatar = build_avatar(takes[0].layout, takes[0].positions[0], resolution=8)
    meshes = [skin(avatar, scale_positions(c.positions, avatar.scale)) for c in clips]
    raw = {(a, b): ground_truth_distances(meshes[a], meshes[b])
           for a in range(len(clips)) for b in range(a, len(clips))}
    gt, _ = normalise(raw, "global")
    defined = [(a, b) for (a, b), g in gt.items()
               if a != b and 0 < binary_classification(g).sum() < g.size]
    assert len(defined) >= 10, [(clips[a].name, clips[b].name) for a, b in defined]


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
    turn = next(m for m in motions if m.kind == "turn_90")
    speed, _ = window("turn_90")
    assert abs(turn.measure) >= 60 and speed.min() >= 0.6  # a turn while walking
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
