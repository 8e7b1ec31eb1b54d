"""Left/right kept straight over a take: injected swaps undone, true sides left alone."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_array_equal

from fvvgraph.detector.triangulation.continuity import exchange_pairs, repair_swaps
from fvvgraph.errors import InputError
from fvvgraph.skeleton import BODY_25
from tests.detector.triangulation._rigs import performer


def _swapped_share(positions: np.ndarray, truth: np.ndarray) -> float:
    """Of the twin pairs seen, the share nearer the other side's truth (the evaluation's test)."""
    mirror = np.asarray(BODY_25.mirror)
    left = np.flatnonzero(mirror > np.arange(len(mirror)))
    right = mirror[left]
    own = (np.linalg.norm(positions[:, left] - truth[:, left], axis=-1)
           + np.linalg.norm(positions[:, right] - truth[:, right], axis=-1))
    twin = (np.linalg.norm(positions[:, left] - truth[:, right], axis=-1)
            + np.linalg.norm(positions[:, right] - truth[:, left], axis=-1))
    seen = np.isfinite(own) & np.isfinite(twin)
    return float((twin[seen] < own[seen]).mean())


def _exchange(positions: np.ndarray, frames: np.ndarray, joint: str) -> np.ndarray:
    out = positions.copy()
    a = BODY_25.index(joint)
    b = BODY_25.mirror[a]
    out[frames, a], out[frames, b] = positions[frames, b], positions[frames, a]
    return out


def test_true_sides_are_left_alone() -> None:
    truth = performer(90, rng=3)
    repaired, repair = repair_swaps(truth, BODY_25)
    assert not repair.swapped.any()
    assert_array_equal(repaired, truth)


@pytest.mark.parametrize("joint", ["LKnee", "LAnkle", "LWrist", "LHip", "LShoulder", "LEar"])
def test_a_jump_to_the_other_side_is_undone(joint: str) -> None:
    truth = performer(90, rng=3)
    crossed = _exchange(truth, np.r_[20, 21, 50:58], joint)
    repaired, repair = repair_swaps(crossed, BODY_25)
    assert_array_equal(repaired, truth)
    assert repair.swapped.sum() == 2 * 10


def test_a_take_crossed_throughout_is_put_back_by_the_body_itself() -> None:
    # No jump to see: the hips and shoulders are on the wrong side of the body in every frame,
    # and each leg's knee then belongs with the other hip.
    truth = performer(40, rng=5)
    crossed = truth[:, BODY_25.mirror]
    repaired, repair = repair_swaps(crossed, BODY_25)
    assert _swapped_share(repaired, truth) == 0.0
    assert repair.fraction == 1.0


def test_missing_frames_and_joints_are_carried_over() -> None:
    truth = performer(60, rng=2)
    crossed = _exchange(truth, np.r_[30:34], "LAnkle")
    crossed[28:30] = np.nan  # a gap just before the jump
    crossed[:, BODY_25.index("Nose")] = np.nan
    repaired, _ = repair_swaps(crossed, BODY_25)
    assert _swapped_share(repaired, truth) == 0.0
    assert np.isnan(repaired[28:30]).all()


def test_exchange_pairs_follows_the_repair() -> None:
    truth = performer(30, rng=1)
    crossed = _exchange(truth, np.r_[10:12], "LKnee")
    _, repair = repair_swaps(crossed, BODY_25)
    labels = np.broadcast_to(np.arange(25), (2, 30, 25))
    moved = exchange_pairs(labels, repair, frame_axis=1)
    knee, twin = BODY_25.index("LKnee"), BODY_25.index("RKnee")
    assert (moved[:, 10:12, knee] == twin).all() and (moved[:, 10:12, twin] == knee).all()
    assert (moved[:, :10] == labels[:, :10]).all()


def test_bad_shape_is_named() -> None:
    with pytest.raises(InputError, match=r"positions must be \(F, 25, 3\) for layout 'BODY_25'"):
        repair_swaps(np.zeros((4, 24, 3)), BODY_25)


@pytest.mark.slow
def test_the_studio_with_injected_swaps(mocap_takes: list[Path]) -> None:
    """Simulated detections of a real walk, whole-body swaps in 30 % of the camera-frames: the
    cameras' consensus undoes most; keeping the sides over the take undoes a good part of the
    rest (here 15-17 % of the pairs left crossed by the consensus, 9 % after)."""
    from fvvgraph.detector.triangulation.robust import triangulate_robust
    from fvvgraph.io.bvh import read_bvh
    from fvvgraph.studio.avatar import build_avatar
    from fvvgraph.studio.detections import DetectionNoise, simulate_detections
    from fvvgraph.studio.rig import cylinder_rig
    from fvvgraph.studio.scene import stage_clips

    take = read_bvh(mocap_takes[0])
    avatar = build_avatar(take.layout, take.positions[0], resolution=10)
    rig = cylinder_rig(8)
    (staged,) = stage_clips([take.slice(2200, 2290)], avatar, rig)
    kp = simulate_detections(staged.landmarks, rig, staged.visible, DetectionNoise(swap=0.3),
                             rng=1)
    cams = rig.ordered(kp.camera_names)
    shares = {}
    for keep in (False, True):
        tri = triangulate_robust(kp.points, kp.confidence, cams, layout=BODY_25,
                                 keep_sides=keep)
        shares[keep] = _swapped_share(tri.positions, staged.landmarks)
    assert shares[False] > 0.08  # what the consensus alone leaves
    assert shares[True] < 0.7 * shares[False]
