"""The player session: following and orbiting cameras, and the window's no-display message."""

from __future__ import annotations

import math

import numpy as np
import pytest
from _figures import FPS, tiny_graph

from fvvgraph.errors import GLUnavailableError
from fvvgraph.player.playback import root_point
from fvvgraph.player.session import make_player
from fvvgraph.player.window import run_window
from fvvgraph.skeleton import BODY_25


def test_follow_camera_keeps_the_walking_character_in_view() -> None:
    graph, clips = tiny_graph()
    player = make_player(graph, clips, start="walk_01:11-41", random=False)
    for _ in range(240):
        scene = player.update(1.0 / FPS)
    root = root_point(scene.joints, BODY_25)
    target = np.array(scene.camera.target)
    assert math.hypot(*(target - root)[[0, 2]]) < 0.5  # the lag is a fraction of a second
    uv = scene.camera.project(scene.joints, (320, 180))
    assert (np.abs(uv[:, 0] - 160) < 80).all()
    assert scene.grid_origin == pytest.approx((target[0], target[2]))


def test_orbit_camera_circles_with_animation_time() -> None:
    graph, clips = tiny_graph()
    player = make_player(graph, clips, start="cheer_01:6-31", random=False, camera="orbit")
    first = player.scene().camera
    for _ in range(180):  # 6 s of animation: half of the 12 s orbit
        player.update(1.0 / FPS)
    later = player.scene().camera
    before = np.subtract(first.eye, first.target)[[0, 2]]
    after = np.subtract(later.eye, later.target)[[0, 2]]
    turn = math.atan2(before[0] * after[1] - before[1] * after[0], before @ after)
    assert abs(turn) == pytest.approx(math.pi, abs=0.05)
    player.press("space")
    paused = player.update(5.0).camera
    assert paused == later  # no animation time, no orbit


def test_a_window_without_display_points_to_offscreen(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    graph, clips = tiny_graph()
    with pytest.raises(GLUnavailableError, match=r"no display.*--offscreen --frames N --out"):
        run_window(make_player(graph, clips))
