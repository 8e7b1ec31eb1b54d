"""The skinned proxy avatar over the real mocap skeleton."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from fvvgraph.detector.matching.align import apply_yaw
from fvvgraph.errors import InputError
from fvvgraph.skeleton import BODY_25, SkeletonLayout
from fvvgraph.studio.avatar import PERFORMER_HEIGHT, build_avatar
from fvvgraph.studio.skinning import landmark_positions, skin


def test_mesh_is_one_fixed_topology_at_the_papers_height(avatar):
    assert 2000 <= avatar.n_vertices <= 6000
    assert avatar.faces.max() < avatar.n_vertices
    assert avatar.vertices[:, 1].max() == pytest.approx(PERFORMER_HEIGHT)
    assert_allclose(avatar.weights.sum(axis=1), 1.0)
    assert (avatar.weights >= 0).all()
    mesh = avatar.to_trimesh()
    assert len(mesh.faces) == avatar.n_faces


def test_bind_pose_skins_to_the_bind_mesh(avatar):
    assert_allclose(skin(avatar, avatar.bind_positions[None])[0], avatar.vertices, atol=1e-12)


def test_topology_and_bone_distances_hold_in_motion(avatar, walk):
    meshes = skin(avatar, walk)
    assert meshes.shape == (len(walk), avatar.n_vertices, 3)
    # each piece rides on its bones: vertex-to-piece-centre distances barely change
    for p in range(len(avatar.part_names)):
        rows = avatar.part == p
        rest = np.linalg.norm(avatar.vertices[rows] - avatar.vertices[rows].mean(0), axis=1)
        moved = np.linalg.norm(meshes[:, rows] - meshes[:, rows].mean(1, keepdims=True), axis=2)
        assert np.abs(moved - rest).max() < 0.06, avatar.part_names[p]


def test_joints_blend_smoothly(avatar):
    knee = avatar.layout.index("LeftLeg")
    thigh = avatar.layout.index("LeftUpLeg")
    rows = avatar.part == avatar.part_names.index("LeftThigh")
    w = avatar.weights[rows]
    # near the knee the thigh's vertices share their weight with the shin, smoothly
    blended = (w[:, knee] > 0.2) & (w[:, thigh] > 0.2)
    assert blended.any()
    # ... and the share falls off with the distance from the knee
    d = np.linalg.norm(avatar.vertices[rows] - avatar.bind_positions[knee], axis=1)
    r = avatar.part_radius[avatar.part_names.index("LeftThigh")]
    assert w[d < 1.1 * r, knee].min() > 0.25
    assert w[d > 3 * r, knee].max() < 0.02


@settings(max_examples=10, deadline=None)
@given(yaw=st.floats(-np.pi, np.pi), dx=st.floats(-2, 2), dz=st.floats(-2, 2))
def test_moving_the_skeleton_rigidly_moves_the_mesh_rigidly(avatar, walk, yaw, dx, dz):
    offset = np.array([dx, 0.0, dz])
    moved = apply_yaw(walk[:3], yaw, offset)
    assert_allclose(skin(avatar, moved), apply_yaw(skin(avatar, walk[:3]), yaw, offset), atol=1e-9)
    assert_allclose(
        landmark_positions(avatar, moved),
        apply_yaw(landmark_positions(avatar, walk[:3]), yaw, offset),
        atol=1e-9,
    )


def test_landmarks_follow_the_documented_joints(avatar, walk):
    lms = landmark_positions(avatar, walk)
    lay = avatar.layout
    assert lms.shape == (len(walk), BODY_25.n_joints, 3)
    assert_allclose(lms[:, BODY_25.index("RElbow")], walk[:, lay.index("RightForeArm")])
    neck = 0.5 * (walk[:, lay.index("LeftArm")] + walk[:, lay.index("RightArm")])
    assert_allclose(lms[:, BODY_25.index("Neck")], neck)
    # the nose sits on the head's surface, in front of the head joint
    head = walk[:, lay.index("Head")]
    assert (np.linalg.norm(lms[:, BODY_25.index("Nose")] - head, axis=1) < 0.2).all()
    # toes and heels are below their ankles
    for name, ankle in (("LBigToe", "LAnkle"), ("RHeel", "RAnkle")):
        assert (lms[:, BODY_25.index(name), 1] < lms[:, BODY_25.index(ankle), 1]).all()


def test_a_rig_without_the_mocap_names_is_refused():
    layout = SkeletonLayout("tiny", ("a", "b"), (-1, 0))
    with pytest.raises(InputError, match="missing"):
        build_avatar(layout, np.zeros((2, 3)))


def test_missing_joints_cannot_be_skinned(avatar, walk):
    bad = walk[:2].copy()
    bad[0, 3] = np.nan
    with pytest.raises(InputError, match="missing"):
        skin(avatar, bad)
