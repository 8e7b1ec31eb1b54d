"""The foot lock at a cut: planted feet held, legs solved by two-bone IK, the same frames for the
quality measure, walks, the player and the USD edge layers."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from fvvgraph.clip import Clip
from fvvgraph.graph.blend import (
    FOOT_LOCK_SECONDS,
    _two_bone,
    blend_poses,
    blend_weights,
    foot_chains,
    foot_contacts,
    lock_feet,
)
from fvvgraph.graph.build import build_graph_arrays
from fvvgraph.graph.controller import Controller
from fvvgraph.graph.cuts import measure_cuts
from fvvgraph.graph.frames import walk_frames
from fvvgraph.graph.model import ClipInfo, MotionGraph
from fvvgraph.graph.roots import RootTransform
from fvvgraph.graph.transition import edge_transition
from fvvgraph.graph.walk import Walk
from fvvgraph.skeleton import BODY_25

FPS = 30.0
THIGH = SHIN = 0.48
_UPPER = {"MidHip": (0.0, 0.0, 0.0), "Neck": (0.0, 0.5, 0.0), "Nose": (0.0, 0.65, 0.06),
          "RShoulder": (-0.2, 0.48, 0.0), "LShoulder": (0.2, 0.48, 0.0),
          "RElbow": (-0.22, 0.2, 0.0), "LElbow": (0.22, 0.2, 0.0),
          "RWrist": (-0.24, -0.05, 0.0), "LWrist": (0.24, -0.05, 0.0),
          "REye": (-0.03, 0.7, 0.05), "LEye": (0.03, 0.7, 0.05),
          "REar": (-0.07, 0.68, 0.0), "LEar": (0.07, 0.68, 0.0),
          "RHip": (-0.1, 0.0, 0.0), "LHip": (0.1, 0.0, 0.0)}


def gait(frames: int, *, name: str, shift: float = 0.0, speed: float = 1.0) -> Clip:
    """BODY_25 walking along +Z, one step cycle a second: each foot stands still on the floor for
    half a cycle and swings forward for the other half (the left foot lands at t = 0); knees by
    two-bone IK, so bone lengths are exact. ``shift`` moves the whole clip along +X, metres."""
    t = np.arange(frames) / FPS
    pos = np.zeros((frames, 25, 3))
    root = np.stack([np.full_like(t, shift), np.full_like(t, 0.95), speed * t], axis=1)
    for joint, offset in _UPPER.items():
        pos[:, BODY_25.index(joint)] = root + offset
    for side, phase in (("L", 0.0), ("R", 0.5)):
        p = t + phase
        cycle, within = np.floor(p), p - np.floor(p)
        stand_z = speed * (cycle - phase + 0.25)
        swing = np.clip((within - 0.5) / 0.5, 0.0, 1.0)
        z = stand_z + speed * swing * swing * (3 - 2 * swing)
        y = 0.08 + np.where(within >= 0.5, 0.06 * np.sin(np.pi * swing), 0.0)
        x = shift + (0.1 if side == "L" else -0.1)
        ankle = np.stack([np.full_like(t, x), y, z], axis=1)
        hip = pos[:, BODY_25.index(f"{side}Hip")]
        forward, back = np.array([0.0, -1.0, 0.2]), np.array([0.0, -1.0, -0.2])
        bent = hip + THIGH * forward / np.linalg.norm(forward)  # the knee bends forward
        knee, ankle = _two_bone(hip, bent, bent + SHIN * back / np.linalg.norm(back), ankle)
        pos[:, BODY_25.index(f"{side}Knee")] = knee
        pos[:, BODY_25.index(f"{side}Ankle")] = ankle
        for joint, offset in (("BigToe", (0.0, -0.06, 0.15)), ("SmallToe", (0.04, -0.06, 0.13)),
                              ("Heel", (0.0, -0.06, -0.05))):
            pos[:, BODY_25.index(f"{side}{joint}")] = ankle + offset
    return Clip(pos, np.ones(pos.shape[:2]), FPS, name, BODY_25, ("walk",))


def misplaced_cut(cut: int = 33) -> tuple[MotionGraph, dict[str, Clip], str, str]:
    """Two copies of one gait, the second 3 cm to the side, joined at the same frame with an
    identity floor transform: a cut whose every joint (planted feet too) jumps 3 cm."""
    a, b = gait(120, name="a"), gait(120, name="b", shift=0.03)
    infos = [ClipInfo(c.name, c.n_frames, FPS, c.labels, joints=25, layout="BODY_25")
             for c in (a, b)]
    graph = build_graph_arrays(infos, [0], [cut - 1], [1], [cut - 1], [0.5], [0.0], [0.0],
                               [0.0], blend_seconds=0.3)
    return graph, {"a": a, "b": b}, f"a:0-{cut}", f"b:{cut}-120"


def test_a_misplaced_cut_slides_planted_feet_only_without_the_lock() -> None:
    graph, clips, u, v = misplaced_cut()
    joints, planted = foot_contacts(clips["a"])
    assert planted[33, list(joints).index(BODY_25.index("LAnkle"))]  # left foot down at the cut
    # the root-aligned cross-fade alone drags the left foot the whole 3 cm while it stands
    blend = graph.edge(u, v).blend
    mixed = blend_poses(clips["b"].positions[33:33 + blend], clips["a"].positions[33:33 + blend],
                        blend_weights(blend), BODY_25)
    left = BODY_25.index("LAnkle")
    plain = np.hypot(*(mixed[-1, left, [0, 2]] - clips["a"].positions[32, left, [0, 2]]))
    assert plain == pytest.approx(0.03, abs=0.005)
    table = measure_cuts(graph, clips)
    assert table.sliding_cm[0] < 0.2  # held: the 3 cm go while the foot is in the air
    assert table.jump_mm[0] == pytest.approx(30.0, abs=1e-6)


def test_the_lock_keeps_the_legs_and_lets_go_only_in_the_air() -> None:
    graph, clips, u, v = misplaced_cut()
    seq = edge_transition(graph, u, v, clips)
    shown = seq.poses
    assert seq.frames > graph.edge(u, v).blend  # carried on past the blend
    assert seq.frames <= graph.edge(u, v).blend + round(FOOT_LOCK_SECONDS * FPS)
    for chain in foot_chains(BODY_25):
        assert_allclose(np.linalg.norm(shown[:, chain.knee] - shown[:, chain.hip], axis=1),
                        THIGH, atol=1e-9)
        assert_allclose(np.linalg.norm(shown[:, chain.ankle] - shown[:, chain.knee], axis=1),
                        SHIN, atol=1e-9)
    # both ends join frames played unchanged
    assert_allclose(shown[0], clips["a"].positions[32])
    assert_allclose(shown[-1], clips["b"].positions[33 + seq.frames])


def test_a_stretch_planted_from_end_to_end_is_let_go_evenly() -> None:
    """A foot that never lifts cannot be held: it moves evenly from where it was to where the
    target has it (the figure quality counts), never in a jump."""
    poses = np.repeat(gait(1, name="g").positions, 12, axis=0)
    poses[6:] += np.array([0.03, 0.0, 0.0])
    joints, _ = foot_contacts(gait(60, name="g"))
    planted = np.ones((12, joints.size), dtype=bool)
    out = lock_feet(poses, planted, BODY_25)
    ankle = BODY_25.index("LAnkle")
    steps = np.diff(out[:, ankle, 0])
    assert_allclose(steps, 0.03 / 11, atol=1e-9)


@settings(max_examples=60, deadline=None)
@given(st.floats(-0.3, 0.3), st.floats(-0.3, 0.3), st.floats(0.3, 1.2))
def test_two_bone_ik_keeps_lengths_and_reaches(dx: float, dz: float, drop: float) -> None:
    hip = np.array([[0.0, 1.0, 0.0]])
    knee = np.array([[0.0, 0.55, 0.1]])
    ankle = np.array([[0.0, 0.1, 0.0]])
    target = np.array([[dx, 1.0 - drop, dz]])
    new_knee, new_ankle = _two_bone(hip, knee, ankle, target)
    l1, l2 = np.linalg.norm(knee - hip), np.linalg.norm(ankle - knee)
    assert np.linalg.norm(new_knee - hip) == pytest.approx(l1, abs=1e-9)
    assert np.linalg.norm(new_ankle - new_knee) == pytest.approx(l2, abs=1e-9)
    if np.linalg.norm(target - hip) < l1 + l2 - 1e-5:
        assert_allclose(new_ankle, target, atol=1e-9)


def test_walks_the_player_and_the_edge_show_the_same_frames() -> None:
    graph, clips, u, v = misplaced_cut()
    # a way back from b's end, so the controller has somewhere to go after the walk
    graph.nx.add_edge(v, u, **dict(graph.nx.edges[u, v]))
    walk = Walk((u, v), "custom", {}, 120)
    frames = walk_frames(graph, walk, clips, start=RootTransform(0.4, 1.0, -2.0))
    seq = edge_transition(graph, u, v, clips)
    assert frames.span_index is not None and frames.span_chained is not None
    span = np.flatnonzero(frames.span_index >= 0)
    assert span.size == seq.frames and not frames.span_chained.any()
    # the walk's placement is a floor motion: the edge's frames moved by it
    assert_allclose(frames.blended()[span], RootTransform(0.4, 1.0, -2.0).apply(seq.shown),
                    atol=1e-9)
    ctl = Controller(graph, clips, walk=walk, start_transform=RootTransform(0.4, 1.0, -2.0))
    states = [ctl.step() for _ in range(len(frames) - 1)]
    played = np.stack([s.shown_world for s in states])
    assert_allclose(played, frames.blended()[:len(states)], atol=1e-12)


def test_a_cut_inside_a_transitions_frames_blends_from_what_was_shown() -> None:
    """Two cuts 12 frames apart (closer than the first one's blend and foot lock): the second
    blends from the first's frames, so nothing pops at it."""
    a, b, c = gait(120, name="a"), gait(120, name="b", shift=0.03), gait(120, name="c")
    infos = [ClipInfo(x.name, x.n_frames, FPS, x.labels, joints=25, layout="BODY_25")
             for x in (a, b, c)]
    graph = build_graph_arrays(infos, [0, 1], [32, 44], [1, 2], [32, 44], [0.5, 0.5],
                               [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], blend_seconds=0.3)
    clips = {"a": a, "b": b, "c": c}
    walk = Walk(("a:0-33", "b:33-45", "c:45-120"), "custom", {}, 120)
    frames = walk_frames(graph, walk, clips)
    assert frames.span_chained is not None and frames.span_chained[45]
    shown = frames.blended()
    step = np.linalg.norm(np.diff(shown, axis=0), axis=2).mean(axis=1)
    natural = np.linalg.norm(np.diff(a.positions, axis=0), axis=2).mean(axis=1)
    assert step[44] < 1.5 * natural.max()  # no jump at the second cut
