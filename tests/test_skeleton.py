"""Skeleton layouts: the built-ins, name matching across layouts, mirrors and file round trips."""

from __future__ import annotations

import pytest

from fvvgraph.errors import InputError
from fvvgraph.skeleton import (
    BODY_25,
    BODY_25B,
    BUILTIN_LAYOUTS,
    COCO_17,
    HALPE_26,
    SkeletonLayout,
    get_layout,
)

# OpenPose / COCO / Halpe keypoint orders, as their documentation lists them
EXPECTED = {
    "BODY_25": {0: "Nose", 1: "Neck", 8: "MidHip", 11: "RAnkle", 19: "LBigToe", 24: "RHeel"},
    "BODY_25B": {0: "Nose", 1: "LEye", 5: "LShoulder", 12: "RHip", 17: "UpperNeck", 18: "HeadTop"},
    "COCO_17": {0: "Nose", 5: "LShoulder", 16: "RAnkle"},
    "HALPE_26": {17: "HeadTop", 18: "Neck", 19: "MidHip", 25: "RHeel"},
}


@pytest.mark.parametrize("name", sorted(BUILTIN_LAYOUTS), ids=str)
def test_builtin_layouts_follow_their_keypoint_order(name: str) -> None:
    layout = get_layout(name.lower())
    assert layout.n_joints == {"BODY_25": 25, "BODY_25B": 25, "COCO_17": 17, "HALPE_26": 26}[name]
    for index, joint in EXPECTED[name].items():
        assert layout.joints[index] == joint
    order = layout.topological_order
    seen: set[int] = set()
    for j in order:  # parents before children
        assert layout.parents[j] == -1 or layout.parents[j] in seen
        seen.add(j)
    assert sorted(order) == list(range(layout.n_joints))


@pytest.mark.parametrize(
    "layout", [BODY_25, BODY_25B, COCO_17, HALPE_26], ids=lambda layout: layout.name
)
def test_mirror_swaps_left_and_right(layout: SkeletonLayout) -> None:
    for j, m in enumerate(layout.mirror):
        name, twin = layout.joints[j], layout.joints[m]
        if layout.side(j) == "C":
            assert m == j
        else:
            assert twin[0] != name[0] and twin[1:] == name[1:]
            assert layout.mirror[m] == j


def test_common_joints_match_by_name() -> None:
    pairs = BODY_25.common_joints(BODY_25B)
    names = {BODY_25.joints[i] for i, _ in pairs}
    assert "Neck" not in names and "MidHip" not in names  # not the same points in BODY_25B
    assert all(BODY_25.joints[i] == BODY_25B.joints[k] for i, k in pairs)
    assert len(pairs) == 23


def test_dict_round_trip_and_subset() -> None:
    assert SkeletonLayout.from_dict(BODY_25.to_dict()) == BODY_25
    legs = BODY_25.subset(["MidHip", "LHip", "LAnkle"])
    assert legs.parents == (-1, 0, 1)  # LKnee dropped: the ankle hangs from the hip


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"joints": ("a", "b"), "parents": (-1,)}, "one entry per joint"),
        ({"joints": ("a", "a"), "parents": (-1, 0)}, "unique"),
        ({"joints": ("a", "b"), "parents": (1, 0)}, "cycle"),
        ({"joints": ("a", "b"), "parents": (-1, 5)}, "invalid parent"),
    ],
    ids=["length", "duplicate", "cycle", "parent-range"],
)
def test_bad_layouts_are_refused(kwargs: dict, message: str) -> None:
    with pytest.raises(InputError, match=message):
        SkeletonLayout("bad", **kwargs)


def test_unknown_layout_lists_the_valid_ones() -> None:
    with pytest.raises(InputError, match="BODY_25B"):
        get_layout("BODY_99")


def test_bvh_style_names_have_sides_and_twins() -> None:
    joints = ("Hips", "LeftUpLeg", "RightUpLeg", "l_hand", "r_hand", "Lamp")
    layout = SkeletonLayout("lafan", joints, (-1, 0, 0, 0, 0, 0))
    assert [layout.side(j) for j in range(6)] == ["C", "L", "R", "L", "R", "C"]
    assert layout.mirror == (0, 2, 1, 4, 3, 5)
