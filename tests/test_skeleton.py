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


# Joint names of other skeletons, as their files write them.
CMU_31 = ("Hips", "LHipJoint", "LeftUpLeg", "LeftLeg", "LeftFoot", "LeftToeBase", "RHipJoint",
          "RightUpLeg", "RightLeg", "RightFoot", "RightToeBase", "LowerBack", "Spine", "Spine1",
          "Neck", "Neck1", "Head", "LeftShoulder", "LeftArm", "LeftForeArm", "LeftHand",
          "LeftFingerBase", "LeftHandIndex1", "LThumb", "RightShoulder", "RightArm",
          "RightForeArm", "RightHand", "RightFingerBase", "RightHandIndex1", "RThumb")
DEEPMIMIC_13 = ("root", "chest", "neck", "right_hip", "right_knee", "right_ankle",
                "right_shoulder", "right_elbow", "right_wrist", "left_hip", "left_knee",
                "left_ankle", "left_shoulder", "left_elbow", "left_wrist")
MIXAMO = ("mixamorig:Hips", "mixamorig:LeftUpLeg", "mixamorig:LeftLeg", "mixamorig:LeftFoot",
          "mixamorig:RightUpLeg", "mixamorig:RightLeg", "mixamorig:RightFoot",
          "mixamorig:LeftArm", "mixamorig:LeftForeArm", "mixamorig:LeftHand",
          "mixamorig:RightArm", "mixamorig:RightForeArm", "mixamorig:RightHand")
BLENDER_19 = ("pelvis", "spine", "spine.001", "neck", "face", "shoulder.L", "upper_arm.L",
              "forearm.L", "shoulder.R", "upper_arm.R", "forearm.R", "pelvis.L", "pelvis.R",
              "thigh.L", "shin.L", "foot.L", "thigh.R", "shin.R", "foot.R")


def _flat(name: str, joints: tuple[str, ...]) -> SkeletonLayout:
    return SkeletonLayout(name, joints, (-1,) * len(joints))


@pytest.mark.parametrize("layout", [BODY_25, BODY_25B, COCO_17, HALPE_26, _flat("cmu", CMU_31),
                                    _flat("deepmimic", DEEPMIMIC_13), _flat("mixamo", MIXAMO)],
                         ids=lambda layout: layout.name)
def test_every_body_layout_maps_onto_the_twelve_canonical_joints(layout) -> None:
    from fvvgraph.skeleton import BODY_JOINTS, body_joints

    body = body_joints(layout)
    assert body.complete and body.canonical == BODY_JOINTS
    # Each canonical joint lands on the layout's joint of that side and limb.
    for canonical, name in zip(body.canonical, body.names, strict=True):
        assert _flat("one", (name.rsplit(":", 1)[-1],)).side(0) == canonical[0]
    limb = {"Shoulder": "arm", "Elbow": "forearm", "Wrist": "hand|wrist", "Hip": "upleg|hip",
            "Knee": "leg|knee", "Ankle": "foot|ankle"}
    for canonical, name in zip(body.canonical, body.names, strict=True):
        words = [*limb[canonical[1:]].split("|"), canonical[1:].lower()]
        assert any(w in name.lower() for w in words), (canonical, name)


def test_a_rig_without_hands_is_measured_on_the_ten_joints_it_has_and_says_so() -> None:
    from fvvgraph.skeleton import body_joints

    body = body_joints(_flat("blender", BLENDER_19))
    assert not body.complete and len(body.indices) == 10
    assert "LWrist" not in body.canonical and "lacks LWrist, RWrist" in body.note
    assert body.names[body.canonical.index("LShoulder")] == "upper_arm.L"
    assert body.names[body.canonical.index("RKnee")] == "shin.R"


def test_a_layout_that_is_no_body_keeps_its_own_joints_and_says_so() -> None:
    from fvvgraph.skeleton import body_joints

    stick = _flat("stick", ("Hips", "LHip", "RHip", "Head"))
    body = body_joints(stick)
    assert body.indices == (0, 1, 2, 3) and not body.complete
    assert "2 of the 12 canonical body joints" in body.note and "own 4 joints" in body.note
