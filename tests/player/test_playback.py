"""Playback over the graph controller: cut and blend, root motion, requests, goals, keys."""

from __future__ import annotations

import math

import networkx as nx
import numpy as np
import pytest
from _figures import FPS, pose, tiny_graph, walk_clip
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from fvvgraph.errors import GraphError, InputError
from fvvgraph.graph.blend import FOOT_LOCK_SECONDS
from fvvgraph.graph.model import ClipInfo, MotionGraph
from fvvgraph.graph.roots import RootTransform
from fvvgraph.player.playback import blend_poses, check_playable, facing_yaw
from fvvgraph.player.session import Player, make_player
from fvvgraph.skeleton import BODY_25


def _bone_lengths(p: np.ndarray) -> np.ndarray:
    bones = np.array(BODY_25.bones)
    return np.linalg.norm(p[bones[:, 0]] - p[bones[:, 1]], axis=1)


def _play_until_clip(player: Player, clip: str, limit: int = 300) -> None:
    for _ in range(limit):
        player.update(1.0 / FPS)
        if player.playback.current.state.clip == clip:
            return
    raise AssertionError(f"never reached clip {clip!r}")


def test_facing_of_the_test_figure_is_zero_and_turns_with_it() -> None:
    assert facing_yaw(pose(), BODY_25) == pytest.approx(0.0)
    turned = RootTransform(0.7, 0.0, 0.0).apply(pose())
    assert facing_yaw(turned, BODY_25) == pytest.approx(0.7)


def test_blend_weights_zero_and_one_give_either_pose() -> None:
    a, b = pose(False), RootTransform(0.4, 0.2, -0.1).apply(pose(True))
    assert_allclose(blend_poses(a, b, 0.0, BODY_25), a, atol=1e-12)
    assert_allclose(blend_poses(a, b, 1.0, BODY_25), b, atol=1e-12)


def test_blend_of_opposite_facings_keeps_limbs_whole() -> None:
    """Mixing joint positions of poses facing apart would fold the body; root alignment doesn't."""
    a = pose()
    b = RootTransform(math.pi * 0.9, 0.0, 0.0).apply(pose())
    mixed = blend_poses(a, b, 0.5, BODY_25)
    assert_allclose(_bone_lengths(mixed), _bone_lengths(a), rtol=1e-6)
    naive = 0.5 * (a + b)
    assert _bone_lengths(naive).min() < 0.5 * _bone_lengths(a).min()
    assert facing_yaw(mixed, BODY_25) == pytest.approx(math.pi * 0.45)


@settings(max_examples=40, deadline=None)
@given(yaw=st.floats(-math.pi, math.pi), x=st.floats(-5, 5), z=st.floats(-5, 5),
       turn=st.floats(-2.5, 2.5), weight=st.floats(0, 1))
def test_blend_commutes_with_moving_both_poses(yaw: float, x: float, z: float, turn: float,
                                               weight: float) -> None:
    a = pose(False)
    b = RootTransform(turn, 0.3, 0.1).apply(pose(True))
    move = RootTransform(yaw, x, z)
    assert_allclose(blend_poses(move.apply(a), move.apply(b), weight, BODY_25),
                    move.apply(blend_poses(a, b, weight, BODY_25)), atol=1e-9)


def test_blend_keeps_the_incoming_joint_where_the_outgoing_one_is_missing() -> None:
    a, b = pose(False), pose(True)
    b[BODY_25.index("LWrist")] = np.nan
    out = blend_poses(a, b, 0.5, BODY_25)
    assert_allclose(out[BODY_25.index("LWrist")], a[BODY_25.index("LWrist")])
    with pytest.raises(InputError, match="weight"):
        blend_poses(a, b, 1.5, BODY_25)


def test_a_cut_shows_the_target_clips_frame() -> None:
    graph, clips = tiny_graph()
    player = make_player(graph, clips, start="walk_01:11-41", random=False, goals=["cheer"])
    _play_until_clip(player, "cheer_01")
    shown = player.playback.current
    st_ = shown.state
    assert not shown.blending and st_.blend_weight > 0  # a blend was offered; cut ignores it
    assert_allclose(shown.positions, st_.transform.apply(clips["cheer_01"].positions[st_.frame]))


def test_a_blend_frame_lies_between_the_two_poses() -> None:
    graph, clips = tiny_graph()
    player = make_player(graph, clips, start="walk_01:11-41", random=False, goals=["cheer"],
                         transition="blend")
    _play_until_clip(player, "cheer_01")
    shown = player.playback.current
    st_ = shown.state
    assert shown.blending and 0 < st_.blend_weight < 1
    incoming, outgoing = st_.positions_world, st_.blend_positions_world
    wrist = BODY_25.index("LWrist")
    lo, hi = sorted((incoming[wrist, 1], outgoing[wrist, 1]))
    assert lo + 0.05 < shown.positions[wrist, 1] < hi - 0.05
    gap = np.linalg.norm(incoming - outgoing, axis=1).sum()
    assert np.linalg.norm(shown.positions - incoming, axis=1).sum() < gap
    assert np.linalg.norm(shown.positions - outgoing, axis=1).sum() < gap
    # the blend fades out (the foot lock may carry on a little): wherever no transition changes
    # a frame, the target is shown as captured
    played = [player.playback.advance(1) for _ in range(90)]
    plain = [f for f in played if f.state.transition_frame < 0]
    assert plain and not any(f.blending for f in plain)
    for f in plain:
        assert_allclose(f.positions, f.state.positions_world)
    carried = [f.state.transition_frame for f in played if f.state.transition_frame >= 0]
    assert max(carried) < edge_frames_bound(graph)


def edge_frames_bound(graph: MotionGraph) -> int:
    """More frames than any transition of ``graph`` changes (its blend and the foot lock)."""
    return max(d["blend"] for _, _, d in graph.nx.edges(data=True)) + round(
        FOOT_LOCK_SECONDS * FPS) + 1


def test_root_motion_accumulates_across_loops() -> None:
    graph, clips = tiny_graph()
    player = make_player(graph, clips, start="walk_01:11-41", random=False)
    for _ in range(200):
        player.update(1.0 / FPS)
    reach = np.nanmax(clips["walk_01"].positions[..., 2])
    assert player.playback.current.state.clip == "walk_01"
    assert player.playback.current.positions[BODY_25.index("MidHip"), 2] > reach + 2.0


def test_goals_are_requested_in_turn() -> None:
    graph, clips = tiny_graph()
    player = make_player(graph, clips, start="walk_01:11-41", random=False,
                         goals=["cheer", "walk"])
    seen = []
    for _ in range(400):
        player.update(1.0 / FPS)
        st_ = player.playback.current.state
        if st_.reached and (not seen or seen[-1] != st_.requested):
            seen.append(st_.requested)
    assert seen == ["cheer", "walk"]
    assert player.playback.goals == ()


def test_same_seed_same_frames() -> None:
    graph, clips = tiny_graph()

    def run(seed: int) -> np.ndarray:
        # 20 s: the dwell policy holds each clip 1 s after a cut, so seeds part later
        player = make_player(graph, clips, rng=seed)
        return np.stack([player.update(1.0 / FPS).joints for _ in range(600)])

    assert np.array_equal(run(5), run(5))
    assert not all(np.array_equal(run(5), run(s)) for s in (6, 7, 8))


def test_keys_drive_the_player() -> None:
    graph, clips = tiny_graph()
    player = make_player(graph, clips, random=False)
    assert player.playback.label_keys == {"1": "cheer", "2": "walk"}
    assert player.press("1") and player.playback.controller.requested == "cheer"
    assert player.press("0") and player.playback.controller.requested is None
    assert not player.press("7")  # no label on that key
    assert player.press("r") and player.playback.controller.random
    assert player.press("c") and player.playback.transition == "blend"
    assert player.press("p") and player.mode == "proxy"
    assert player.press("o") and player.camera_mode == "orbit"
    assert player.press("space") and not player.clock.playing
    frame = player.playback.current.state.step
    player.update(1.0)
    assert player.playback.current.state.step == frame  # paused
    assert player.press(".")
    player.update(0.0)
    assert player.playback.current.state.step == frame + 1
    assert player.press("+") and player.clock.speed == 1.5
    assert player.press("h") and player.scene().hud == ()
    assert not player.press("q")


def test_hud_says_clip_frame_next_transition_request_and_keys() -> None:
    graph, clips = tiny_graph()
    player = make_player(graph, clips, start="walk_01:11-41", random=False, goals=["cheer"])
    text = "\n".join(player.scene().hud)
    assert "clip walk_01  frame 11" in text
    assert "next: cut to cheer_01:31-51 in 30 f" in text
    assert "request: cheer (on the way)" in text
    assert "1 cheer  2 walk" in text and "R random" in text


def test_unplayable_graphs_say_why() -> None:
    walk = walk_clip()
    info = ClipInfo(walk.name, walk.n_frames, walk.fps, walk.labels)
    with pytest.raises(GraphError, match="no playable component: the graph has no nodes"):
        check_playable(MotionGraph(nx.DiGraph(), [info]), "graph.json")
    g = nx.DiGraph()
    g.add_node("walk_01:0-60", clip="walk_01", start=0, stop=60, labels=("walk",))
    with pytest.raises(GraphError, match="'walk_01:0-60' has no way out"):
        make_player(MotionGraph(g, [info]), [walk], source="graph.json")


def test_bad_options_are_refused() -> None:
    graph, clips = tiny_graph()
    with pytest.raises(InputError, match="'cut', 'blend'"):
        make_player(graph, clips, transition="dissolve")
    with pytest.raises(InputError, match="'follow', 'orbit'"):
        make_player(graph, clips, camera="crane")
    with pytest.raises(InputError, match="label 'dance'"):
        make_player(graph, clips, goals=["dance"])


def test_number_keys_take_the_first_nine_labels_of_the_graph() -> None:
    graph, clips = tiny_graph()
    free = {"walk": ("walk", "jump", "wave hello", "getup", "crouch", "run"),
            "cheer": ("cheer", "idle", "floor", "look/around", "stand")}
    for _node, data in graph.nx.nodes(data=True):
        data["labels"] = free[data["labels"][0]]
    player = make_player(graph, clips, random=False)
    nine = sorted(free["walk"] + free["cheer"])[:9]
    assert player.playback.label_keys == {str(k + 1): lab for k, lab in enumerate(nine)}
    assert player.press("9") and player.playback.controller.requested == nine[8]
    hud = player.playback.hud_lines(speed=1.0, playing=True, fps=None, mode="skeleton",
                                    camera="follow")
    keys = next(line for line in hud if line.startswith("keys:"))
    assert f"9 {nine[8]}" in keys and "walk" not in keys
