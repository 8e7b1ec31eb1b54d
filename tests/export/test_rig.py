"""The export rig: joint order map, rest pose, rotations from bone directions, exact translation."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose
from scipy.spatial.transform import Rotation

from fvvgraph.clip import Clip
from fvvgraph.errors import InputError
from fvvgraph.export.rig import forward_kinematics, make_rig, solve_pose
from fvvgraph.skeleton import BODY_25, BODY_25B, SkeletonLayout


def _exact(rig, positions):  # type: ignore[no-untyped-def]
    pose = solve_pose(rig, positions)
    fk = forward_kinematics(rig, pose.rotations, pose.translations)
    return pose, fk, rig.to_export(positions)


def test_body25_order_runs_parent_before_child_and_maps_back() -> None:
    rig = make_rig(Clip(np.random.default_rng(1).normal(size=(3, 25, 3)), np.ones((3, 25)), 30,
                        "c", BODY_25))
    assert all(p < k for k, p in enumerate(rig.parents))
    assert rig.joint_paths[0] == "MidHip"
    assert rig.joint_paths[rig.inverse[BODY_25.index("RAnkle")]] == "MidHip/RHip/RKnee/RAnkle"
    x = np.arange(25 * 3, dtype=float).reshape(1, 25, 3)
    assert_allclose(rig.to_layout(rig.to_export(x)), x)
    # BODY_25's own order is not parent-before-child: the map is not the identity
    assert list(rig.order) != list(range(25))


def test_real_take_round_trips_exactly(take: Clip) -> None:
    clip = take.slice(0, 600)
    rig = make_rig(clip)
    pose, fk, expected = _exact(rig, clip.positions)
    assert_allclose(fk, expected, atol=1e-9)
    assert not pose.filled.any()


def test_noisy_triangulated_skeleton_round_trips_where_present(triangulated: Clip) -> None:
    rig = make_rig(triangulated)
    pose, fk, expected = _exact(rig, triangulated.positions)
    present = np.isfinite(expected[..., 0])
    assert (~present).any(), "the real trial should have missing joints"
    assert_allclose(fk[present], expected[present], atol=1e-9)
    assert_allclose(pose.filled, ~present)
    lengths = np.linalg.norm(expected[:, 1:] - expected[:, rig.parents[1:]], axis=-1)
    assert np.nanstd(lengths, axis=0).max() > 0.005, "bone lengths of real triangulation vary"


def test_missing_joint_holds_its_rest_local_transform(triangulated: Clip) -> None:
    rig = make_rig(triangulated)
    pose = solve_pose(rig, triangulated.positions)
    f, k = np.argwhere(pose.filled[:, 1:])[0]
    k += 1
    assert_allclose(pose.translations[f, k], rig.rest_offsets[k], atol=1e-12)
    assert_allclose(np.abs(pose.rotations[f, k]), [0, 0, 0, 1], atol=1e-9)


def test_rotations_are_continuous_in_time_on_a_real_walk(take: Clip) -> None:
    clip = take.slice(1000, 1600)
    pose = solve_pose(make_rig(clip), clip.positions)
    dots = np.abs(np.einsum("fji,fji->fj", pose.rotations[1:], pose.rotations[:-1]))
    step = 2 * np.degrees(np.arccos(np.clip(dots, -1, 1)))
    # 30 fps walking: no joint turns more than ~25 degrees between frames (no twist flips)
    assert step.max() < 25.0
    assert (np.einsum("fji,fji->fj", pose.rotations[1:], pose.rotations[:-1]) >= 0).all()


def test_single_child_rotation_aims_the_rest_bone_at_the_posed_bone(take: Clip) -> None:
    clip = take.slice(1200, 1210)
    rig = make_rig(clip)
    pose = solve_pose(rig, clip.positions)
    world_R: list[Rotation] = []
    for k in range(rig.n_joints):
        local = Rotation.from_quat(pose.rotations[:, k])
        p = rig.parents[k]
        world_R.append(local if p < 0 else world_R[p] * local)
    kids = rig.children
    for k, ch in enumerate(kids):
        if len(ch) == 1:
            c = ch[0]
            rest = rig.rest_offsets[c] / np.linalg.norm(rig.rest_offsets[c])
            posed = pose.positions[:, c] - pose.positions[:, k]
            posed /= np.linalg.norm(posed, axis=1, keepdims=True)
            assert_allclose(world_R[k].apply(rest), posed, atol=1e-9)


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), yaw=st.floats(-np.pi, np.pi),
       missing=st.floats(0.0, 0.3))
def test_any_skeleton_round_trips_and_a_yaw_only_turns_the_root(seed: int, yaw: float,
                                                                 missing: float) -> None:
    rng = np.random.default_rng(seed)
    pos = rng.normal(size=(6, 25, 3)) * 0.3
    pos[rng.random((6, 25)) < missing] = np.nan
    clip = Clip(pos, np.ones((6, 25)), 30, "r", BODY_25)
    rig = make_rig(clip)
    pose, fk, expected = _exact(rig, clip.positions)
    ok = np.isfinite(expected)
    assert_allclose(fk[ok], expected[ok], atol=1e-9)
    # rotating the whole clip about +Y rotates the root frame only: locals below are unchanged
    # (where the root and the two children defining its frame are present)
    R = Rotation.from_euler("y", yaw)
    turned = R.apply(pos.reshape(-1, 3)).reshape(pos.shape)
    turned_pose = solve_pose(rig, turned)
    a, b = rig.frame_children[0]
    assume(a >= 0)
    root_ok = ~pose.filled[:, 0] & ~pose.filled[:, a] & ~pose.filled[:, b]
    below = np.abs(np.einsum("fji,fji->fj", turned_pose.rotations[:, 1:], pose.rotations[:, 1:]))
    assert_allclose(below[root_ok], 1.0, atol=1e-6)


def test_several_roots_and_layout_mismatch() -> None:
    two = SkeletonLayout("two", ("A", "B", "C", "D"), (-1, 0, -1, 2))
    pos = np.random.default_rng(3).normal(size=(4, 4, 3))
    rig = make_rig(Clip(pos, np.ones((4, 4)), 30, "t", two))
    _, fk, expected = _exact(rig, pos)
    assert_allclose(fk, expected, atol=1e-12)
    other = Clip(np.zeros((2, 25, 3)), np.ones((2, 25)), 30, "b25b", BODY_25B)
    body = Clip(np.zeros((2, 25, 3)), np.ones((2, 25)), 30, "b25", BODY_25)
    with pytest.raises(InputError, match="differs from the rig"):
        make_rig([body, other])
    with pytest.raises(InputError, match=r"expected \(F, 4, 3\)"):
        solve_pose(rig, np.zeros((2, 5, 3)))
