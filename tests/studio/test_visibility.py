"""Occlusion of landmarks by the avatar's own body."""

from __future__ import annotations

import numpy as np
import pytest

from fvvgraph.cameras import Camera
from fvvgraph.skeleton import BODY_25
from fvvgraph.studio._raycast import first_hit
from fvvgraph.studio.rig import look_at
from fvvgraph.studio.skinning import landmark_positions, skin
from fvvgraph.studio.visibility import visibility


def _camera(name: str, center: np.ndarray, target: np.ndarray) -> Camera:
    R = look_at(center, target)
    K = np.array([[1000.0, 0, 500], [0, 1000.0, 500], [0, 0, 1]])
    return Camera(name, K, R, -R @ center, size=(1000, 1000))


def _bind(avatar):
    pose = avatar.bind_positions[None]
    return skin(avatar, pose), landmark_positions(avatar, pose)


def _axes(avatar):
    lay = avatar.layout
    P = avatar.bind_positions
    lateral = P[lay.index("LeftUpLeg")] - P[lay.index("RightUpLeg")]
    lateral[1] = 0
    lateral /= np.linalg.norm(lateral)
    return lateral, np.cross(lateral, [0.0, 1.0, 0.0])


def test_front_and_back_cameras_see_the_nose_differently(avatar):
    meshes, lms = _bind(avatar)
    _, forward = _axes(avatar)
    nose = lms[0, BODY_25.index("Nose")]
    front = _camera("front", nose + 3 * forward, nose)
    back = _camera("back", nose - 3 * forward, nose)
    vis = visibility(avatar, meshes, lms, [front, back])
    assert vis.shape == (2, 1, 25)
    n = BODY_25.index("Nose")
    assert vis[0, 0, n] and not vis[1, 0, n]
    # the ears: each seen from its own side only
    lateral, _ = _axes(avatar)
    ear = lms[0, BODY_25.index("LEar")]
    left = _camera("left", ear + 3 * lateral, ear)
    vis = visibility(avatar, meshes, lms, [left])
    assert vis[0, 0, BODY_25.index("LEar")] and not vis[0, 0, BODY_25.index("REar")]


def test_the_far_wrist_hides_behind_the_body_in_a_t_pose(avatar):
    meshes, lms = _bind(avatar)
    lateral, _ = _axes(avatar)
    wrist_l, wrist_r = lms[0, BODY_25.index("LWrist")], lms[0, BODY_25.index("RWrist")]
    middle = 0.5 * (wrist_l + wrist_r)
    cam = _camera("side", middle + 4 * lateral, middle)
    vis = visibility(avatar, meshes, lms, [cam])[0, 0]
    assert vis[BODY_25.index("LWrist")]
    assert not vis[BODY_25.index("RWrist")]
    # joints inside their own limb are not hidden by that limb
    assert vis[BODY_25.index("LElbow")]


def test_points_behind_the_camera_are_not_visible(avatar):
    meshes, lms = _bind(avatar)
    _, forward = _axes(avatar)
    center = lms[0, BODY_25.index("Neck")] + 3 * forward
    away = _camera("away", center, center + forward)
    assert not visibility(avatar, meshes, lms, [away]).any()


def test_ray_triangle_hit_parameter():
    tri = np.array([[[0.0, 0, 1], [1, 0, 1], [0, 1, 1]]])
    t = first_hit(
        np.array([[0.2, 0.2, 0.0], [2.0, 2.0, 0.0]]),
        np.array([[0.0, 0.0, 2.0], [0.0, 0.0, 2.0]]),
        tri,
    )
    assert t[0] == pytest.approx(0.5)
    assert np.isinf(t[1])
