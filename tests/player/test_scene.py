"""Scene state and the camera: matrices, projection, validation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from _figures import pose
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from fvvgraph.errors import InputError
from fvvgraph.player.scene import (
    SIDE_COLOURS,
    Scene,
    ViewCamera,
    joint_colours,
    joint_side,
    make_scene,
    orbit_camera,
)
from fvvgraph.skeleton import BODY_25, SkeletonLayout


def test_target_projects_to_the_image_centre() -> None:
    cam = ViewCamera(eye=(1.0, 2.0, 5.0), target=(0.0, 1.0, 0.0))
    uv = cam.project(np.array([0.0, 1.0, 0.0]), (200, 100))
    assert_allclose(uv, [99.5, 49.5], atol=1e-9)


def test_projection_axes_follow_the_conventions() -> None:
    """Seen from +Z, +X is to the right and +Y up (pixel y grows downwards)."""
    cam = ViewCamera(eye=(0.0, 1.0, 4.0), target=(0.0, 1.0, 0.0))
    centre, right, up = cam.project(np.array([[0, 1, 0], [0.5, 1, 0], [0, 1.5, 0]]), (100, 100))
    assert right[0] > centre[0] and right[1] == pytest.approx(centre[1])
    assert up[1] < centre[1] and up[0] == pytest.approx(centre[0])
    behind = cam.project(np.array([0.0, 1.0, 10.0]), (100, 100))
    assert np.isnan(behind).all()


@settings(max_examples=30, deadline=None)
@given(azimuth=st.floats(-math.pi, math.pi), elevation=st.floats(-1.2, 1.2),
       distance=st.floats(0.5, 20.0))
def test_view_matrix_is_rigid_and_puts_the_eye_at_the_origin(azimuth: float, elevation: float,
                                                             distance: float) -> None:
    cam = orbit_camera((0.3, 1.0, -2.0), azimuth, distance=distance, elevation=elevation)
    view = cam.view_matrix()
    assert_allclose(view[:3, :3] @ view[:3, :3].T, np.eye(3), atol=1e-9)
    assert_allclose(view @ [*cam.eye, 1.0], [0.0, 0.0, 0.0, 1.0], atol=1e-9)
    target_cam = view @ [*cam.target, 1.0]
    assert target_cam[2] < 0  # OpenGL cameras look down -Z
    assert_allclose(np.linalg.norm(np.subtract(cam.eye, cam.target)), distance, rtol=1e-9)


def test_camera_looking_straight_down_still_has_an_up() -> None:
    view = ViewCamera(eye=(0.0, 5.0, 0.0), target=(0.0, 0.0, 0.0)).view_matrix()
    assert np.isfinite(view).all()


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"eye": (0, 0, 0), "target": (0, 0, 0)}, "must differ"),
    ({"eye": (0, 0, 1), "target": (0, 0, 0), "fov_y": 0.0}, "fov_y"),
    ({"eye": (0, 0, 1), "target": (0, 0, 0), "near": 2.0, "far": 1.0}, "near"),
    ({"eye": (0, np.nan, 1), "target": (0, 0, 0)}, "finite"),
], ids=["same-point", "fov", "near-far", "nan"])
def test_bad_cameras_are_refused(kwargs: dict, match: str) -> None:
    with pytest.raises(InputError, match=match):
        ViewCamera(**kwargs)


def test_scene_checks_its_pose_and_mode() -> None:
    cam = orbit_camera((0, 1, 0), 0.0)
    with pytest.raises(InputError, match=r"\(25, 3\)"):
        Scene(np.zeros((24, 3)), BODY_25, cam)
    with pytest.raises(InputError, match="'skeleton', 'proxy'"):
        Scene(pose(), BODY_25, cam, mode="wireframe")


def test_make_scene_frames_the_pose_and_colours_by_side() -> None:
    scene = make_scene(pose(), BODY_25, hud=["hello"])
    uv = scene.camera.project(scene.joints, (320, 240))
    assert ((uv > 0) & (uv < [320, 240])).all()
    colours = joint_colours(BODY_25)
    left, right = BODY_25.index("LWrist"), BODY_25.index("RWrist")
    assert colours[left, 2] > colours[left, 0] and colours[right, 0] > colours[right, 2]
    assert scene.hud == ("hello",)
    assert not scene.joints.flags.writeable


def test_bvh_style_names_get_their_sides() -> None:
    layout = SkeletonLayout("bvh", ("Hips", "LeftUpLeg", "RightUpLeg", "Spine", "l_hand"),
                            (-1, 0, 0, 0, 3))
    assert [joint_side(layout, j) for j in range(5)] == ["C", "L", "R", "C", "L"]
    assert_allclose(joint_colours(layout)[1], SIDE_COLOURS["L"])
