"""Skeleton layouts: joint names, parents and the bones to draw.

Joint names are shared across layouts wherever the anatomical point is the same, so joints can be
matched by name between layouts (``Nose``, ``LShoulder`` …). Points that only look alike keep
different names: OpenPose BODY_25's ``Neck`` is the middle of the shoulders, while BODY_25B's
keypoint 17 is higher up the neck (``UpperNeck``); BODY_25B's 18 and HALPE's 17 are the top of the
head (``HeadTop``). Left and right are the performer's own; names start with ``L``/``R``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property, lru_cache
from typing import Any

from fvvgraph.errors import InputError

__all__ = [
    "BODY_25",
    "BODY_25B",
    "BODY_JOINTS",
    "BUILTIN_LAYOUTS",
    "COCO_17",
    "HALPE_26",
    "BodyJoints",
    "SkeletonLayout",
    "body_joints",
    "get_layout",
]


@dataclass(frozen=True)
class SkeletonLayout:
    """The joints of a skeleton and how they connect.

    Parameters
    ----------
    name : str
        Layout name (``"BODY_25"``, or a BVH file's stem for BVH-derived layouts).
    joints : tuple of str, length J
        Joint names, in the order of the joint axis of every array using this layout.
    parents : tuple of int, length J
        Index of each joint's parent, ``-1`` for the root(s). Parents need not come before
        children (BODY_25's order does not); use :attr:`topological_order` where that matters.
    bones : tuple of (int, int)
        Joint pairs drawn as bones. Defaults to the parent→child edges.
    """

    name: str
    joints: tuple[str, ...]
    parents: tuple[int, ...]
    bones: tuple[tuple[int, int], ...] = field(default=())

    def __post_init__(self) -> None:
        joints = tuple(str(j) for j in self.joints)
        parents = tuple(int(p) for p in self.parents)
        where = f"layout '{self.name}'"
        if len(parents) != len(joints):
            raise InputError(
                f"{where}: 'parents' must have one entry per joint ({len(joints)}), "
                f"got {len(parents)}"
            )
        if len(set(joints)) != len(joints):
            dupes = sorted({j for j in joints if joints.count(j) > 1})
            raise InputError(f"{where}: joint names must be unique, repeated: {dupes}")
        for j, p in enumerate(parents):
            if p < -1 or p >= len(joints) or p == j:
                raise InputError(f"{where}: joint '{joints[j]}' has invalid parent index {p}")
        bones = self.bones or tuple((p, j) for j, p in enumerate(parents) if p >= 0)
        bones = tuple((int(a), int(b)) for a, b in bones)
        for a, b in bones:
            if not (0 <= a < len(joints) and 0 <= b < len(joints)):
                raise InputError(f"{where}: bone ({a}, {b}) refers to a joint out of range")
        object.__setattr__(self, "joints", joints)
        object.__setattr__(self, "parents", parents)
        object.__setattr__(self, "bones", bones)
        self.topological_order  # noqa: B018 - raises on cycles

    @property
    def n_joints(self) -> int:
        """Number of joints J."""
        return len(self.joints)

    def __len__(self) -> int:
        return len(self.joints)

    def index(self, joint: str) -> int:
        """Index of the joint called ``joint``; raises :class:`InputError` listing the names."""
        try:
            return self._index[joint]
        except KeyError:
            raise InputError(
                f"layout '{self.name}': no joint named {joint!r}; joints are {list(self.joints)}"
            ) from None

    @cached_property
    def _index(self) -> dict[str, int]:
        return {name: i for i, name in enumerate(self.joints)}

    @cached_property
    def topological_order(self) -> tuple[int, ...]:
        """Joint indices ordered so that every parent comes before its children."""
        children: dict[int, list[int]] = {}
        for j, p in enumerate(self.parents):
            children.setdefault(p, []).append(j)
        order: list[int] = []
        stack = list(reversed(children.get(-1, [])))
        while stack:
            j = stack.pop()
            order.append(j)
            stack.extend(reversed(children.get(j, [])))
        if len(order) != len(self.joints):
            raise InputError(f"layout '{self.name}': 'parents' contains a cycle")
        return tuple(order)

    def side(self, joint: int) -> str:
        """``'L'``, ``'R'`` or ``'C'`` (centre) for joint index ``joint``, from its name.

        Understands OpenPose-style ``LWrist``, BVH-style ``LeftArm`` / ``RightUpLeg`` and
        ``l_hip`` / ``r_hip``.
        """
        return _side_and_rest(self.joints[joint])[0]

    @cached_property
    def mirror(self) -> tuple[int, ...]:
        """Permutation swapping each left joint with its right twin (centre joints stay)."""
        perm = list(range(len(self.joints)))
        for j, name in enumerate(self.joints):
            side, prefix, rest = _side_and_rest(name)
            if side != "C":
                twin = _TWIN_PREFIX[prefix] + rest
                if twin in self._index:
                    perm[j] = self._index[twin]
        return tuple(perm)

    def common_joints(self, other: SkeletonLayout) -> list[tuple[int, int]]:
        """Pairs ``(i, k)`` with ``self.joints[i] == other.joints[k]``, in this layout's order."""
        return [(i, other._index[n]) for i, n in enumerate(self.joints) if n in other._index]

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready description (round-trips through :meth:`from_dict`)."""
        return {
            "name": self.name,
            "joints": list(self.joints),
            "parents": list(self.parents),
            "bones": [list(b) for b in self.bones],
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], source: str = "layout") -> SkeletonLayout:
        """Build a layout from :meth:`to_dict`'s output; bad fields raise :class:`InputError`."""
        try:
            return cls(
                name=str(data["name"]),
                joints=tuple(data["joints"]),
                parents=tuple(data["parents"]),
                bones=tuple((int(b[0]), int(b[1])) for b in data.get("bones", ())),
            )
        except (KeyError, TypeError, ValueError, OverflowError) as exc:
            raise InputError(
                f"{source}: expected a layout with 'name', 'joints', 'parents' (integers)"
            ) from exc

    def subset(self, joints: Sequence[str], name: str | None = None) -> SkeletonLayout:
        """A layout of only ``joints`` (parents re-linked to the nearest kept ancestor)."""
        keep = [self.index(j) for j in joints]
        new_index = {old: new for new, old in enumerate(keep)}
        parents = []
        for old in keep:
            p = self.parents[old]
            while p >= 0 and p not in new_index:
                p = self.parents[p]
            parents.append(new_index.get(p, -1))
        bones = tuple(
            (new_index[a], new_index[b]) for a, b in self.bones if a in new_index and b in new_index
        )
        return SkeletonLayout(name or f"{self.name}_subset", tuple(joints), tuple(parents), bones)


_TWIN_PREFIX = {"L": "R", "R": "L", "Left": "Right", "Right": "Left", "left": "right",
                "right": "left", "l_": "r_", "r_": "l_", "L_": "R_", "R_": "L_"}


def _side_and_rest(name: str) -> tuple[str, str, str]:
    """``(side, prefix, rest)``: ``("L", "Left", "Arm")`` for ``LeftArm``, ``("C", "", name)``."""
    for prefix in ("Left", "Right", "left", "right"):
        if name.startswith(prefix) and len(name) > len(prefix):
            return prefix[0].upper(), prefix, name[len(prefix):]
    for prefix in ("l_", "r_", "L_", "R_"):
        if name.startswith(prefix) and len(name) > 2:
            return prefix[0].upper(), prefix, name[2:]
    if len(name) > 1 and name[0] in "LR" and name[1].isupper():
        return name[0], name[0], name[1:]
    return "C", "", name


def _layout(
    name: str,
    spec: Sequence[tuple[str, str | None]],
    extra_bones: Sequence[tuple[str, str]] = (),
    skip_bones: Sequence[tuple[str, str]] = (),
) -> SkeletonLayout:
    joints = tuple(j for j, _ in spec)
    index = {j: i for i, j in enumerate(joints)}
    parents = tuple(-1 if p is None else index[p] for _, p in spec)
    skip = {(index[a], index[b]) for a, b in skip_bones}
    bones = [(p, j) for j, p in enumerate(parents) if p >= 0 and (p, j) not in skip]
    bones += [(index[a], index[b]) for a, b in extra_bones]
    return SkeletonLayout(name, joints, parents, tuple(bones))


#: OpenPose BODY_25 (the paper's layout). Root: MidHip.
BODY_25 = _layout(
    "BODY_25",
    [
        ("Nose", "Neck"),
        ("Neck", "MidHip"),
        ("RShoulder", "Neck"),
        ("RElbow", "RShoulder"),
        ("RWrist", "RElbow"),
        ("LShoulder", "Neck"),
        ("LElbow", "LShoulder"),
        ("LWrist", "LElbow"),
        ("MidHip", None),
        ("RHip", "MidHip"),
        ("RKnee", "RHip"),
        ("RAnkle", "RKnee"),
        ("LHip", "MidHip"),
        ("LKnee", "LHip"),
        ("LAnkle", "LKnee"),
        ("REye", "Nose"),
        ("LEye", "Nose"),
        ("REar", "REye"),
        ("LEar", "LEye"),
        ("LBigToe", "LAnkle"),
        ("LSmallToe", "LBigToe"),
        ("LHeel", "LAnkle"),
        ("RBigToe", "RAnkle"),
        ("RSmallToe", "RBigToe"),
        ("RHeel", "RAnkle"),
    ],
)

#: OpenPose BODY_25B (experimental model; the Pose2Sim demo's layout). No mid-hip keypoint, so the
#: tree hangs from the upper neck and the hips' parent is the neck (drawn as torso sides instead).
BODY_25B = _layout(
    "BODY_25B",
    [
        ("Nose", "UpperNeck"),
        ("LEye", "Nose"),
        ("REye", "Nose"),
        ("LEar", "LEye"),
        ("REar", "REye"),
        ("LShoulder", "UpperNeck"),
        ("RShoulder", "UpperNeck"),
        ("LElbow", "LShoulder"),
        ("RElbow", "RShoulder"),
        ("LWrist", "LElbow"),
        ("RWrist", "RElbow"),
        ("LHip", "UpperNeck"),
        ("RHip", "UpperNeck"),
        ("LKnee", "LHip"),
        ("RKnee", "RHip"),
        ("LAnkle", "LKnee"),
        ("RAnkle", "RKnee"),
        ("UpperNeck", None),
        ("HeadTop", "UpperNeck"),
        ("LBigToe", "LAnkle"),
        ("LSmallToe", "LBigToe"),
        ("LHeel", "LAnkle"),
        ("RBigToe", "RAnkle"),
        ("RSmallToe", "RBigToe"),
        ("RHeel", "RAnkle"),
    ],
    extra_bones=[("LShoulder", "LHip"), ("RShoulder", "RHip"), ("LHip", "RHip")],
    skip_bones=[("UpperNeck", "LHip"), ("UpperNeck", "RHip")],
)

#: COCO keypoints (17). No neck or mid-hip: the tree hangs from the nose.
COCO_17 = _layout(
    "COCO_17",
    [
        ("Nose", None),
        ("LEye", "Nose"),
        ("REye", "Nose"),
        ("LEar", "LEye"),
        ("REar", "REye"),
        ("LShoulder", "Nose"),
        ("RShoulder", "Nose"),
        ("LElbow", "LShoulder"),
        ("RElbow", "RShoulder"),
        ("LWrist", "LElbow"),
        ("RWrist", "RElbow"),
        ("LHip", "LShoulder"),
        ("RHip", "RShoulder"),
        ("LKnee", "LHip"),
        ("RKnee", "RHip"),
        ("LAnkle", "LKnee"),
        ("RAnkle", "RKnee"),
    ],
    extra_bones=[("LShoulder", "RShoulder"), ("LHip", "RHip")],
    skip_bones=[("Nose", "LShoulder"), ("Nose", "RShoulder")],
)

#: HALPE body (26): COCO's 17 plus head top, neck, mid-hip and feet. Root: MidHip.
HALPE_26 = _layout(
    "HALPE_26",
    [
        ("Nose", "Neck"),
        ("LEye", "Nose"),
        ("REye", "Nose"),
        ("LEar", "LEye"),
        ("REar", "REye"),
        ("LShoulder", "Neck"),
        ("RShoulder", "Neck"),
        ("LElbow", "LShoulder"),
        ("RElbow", "RShoulder"),
        ("LWrist", "LElbow"),
        ("RWrist", "RElbow"),
        ("LHip", "MidHip"),
        ("RHip", "MidHip"),
        ("LKnee", "LHip"),
        ("RKnee", "RHip"),
        ("LAnkle", "LKnee"),
        ("RAnkle", "RKnee"),
        ("HeadTop", "Neck"),
        ("Neck", "MidHip"),
        ("MidHip", None),
        ("LBigToe", "LAnkle"),
        ("RBigToe", "RAnkle"),
        ("LSmallToe", "LBigToe"),
        ("RSmallToe", "RBigToe"),
        ("LHeel", "LAnkle"),
        ("RHeel", "RAnkle"),
    ],
)

#: The built-in layouts by name.
BUILTIN_LAYOUTS: dict[str, SkeletonLayout] = {
    layout.name: layout for layout in (BODY_25, BODY_25B, COCO_17, HALPE_26)
}


def get_layout(name: str) -> SkeletonLayout:
    """A built-in layout by name (case-insensitive); raises listing the valid names."""
    for key, layout in BUILTIN_LAYOUTS.items():
        if key.lower() == name.strip().lower():
            return layout
    raise InputError(f"unknown layout {name!r}; expected one of {sorted(BUILTIN_LAYOUTS)}")


#: The canonical body-joint set: the distances that decide cuts (the default preset's scores
#: and thresholds, the build's cut check, ``quality``) are taken on these joints only, so that
#: "30 mm per joint" means the same pose difference on every skeleton. Twelve limb joints every
#: body layout has with one anatomical meaning (a head, neck or spine point differs from one
#: layout to the next: BVH's ``Head`` is the skull's base, OpenPose's ``Nose`` the face); the
#: torso's lean is still seen through the shoulders against the hips. ``docs/joints.md`` lists
#: the mapping from every layout.
BODY_JOINTS = ("LShoulder", "RShoulder", "LElbow", "RElbow", "LWrist", "RWrist",
               "LHip", "RHip", "LKnee", "RKnee", "LAnkle", "RAnkle")

# Other names of each canonical joint (left side; the right side swaps Left/left/L/l),
# compared case-insensitively after any namespace prefix ("mixamorig:LeftArm" -> "LeftArm").
# BVH (LAFAN, the sample takes, CMU, Mixamo, MotionBuilder): the bone whose head is the joint;
# Blender (Rigify, the Blender BVH exporter): the same with ".L"; Unreal's mannequin: "_l";
# DeepMimic: "left_shoulder" ...
_BODY_ALIASES = {
    "LShoulder": ("LeftArm", "LeftUpperArm", "upper_arm.L", "upperarm.L", "upperarm_l",
                  "left_shoulder", "l_shoulder"),
    "LElbow": ("LeftForeArm", "LeftLowerArm", "forearm.L", "lowerarm_l", "left_elbow",
               "l_elbow"),
    "LWrist": ("LeftHand", "hand.L", "hand_l", "left_wrist", "l_wrist"),
    "LHip": ("LeftUpLeg", "LeftUpperLeg", "LeftThigh", "thigh.L", "thigh_l", "left_hip",
             "l_hip"),
    "LKnee": ("LeftLeg", "LeftLowerLeg", "LeftShin", "shin.L", "calf_l", "left_knee", "l_knee"),
    "LAnkle": ("LeftFoot", "foot.L", "foot_l", "left_ankle", "l_ankle"),
}


def _right(name: str) -> str:
    for left, right in (("Left", "Right"), ("left_", "right_"), ("l_", "r_"), (".L", ".R"),
                        ("_l", "_r")):
        if left in name:
            return name.replace(left, right)
    return "R" + name[1:]


def _aliases(canonical: str) -> tuple[str, ...]:
    if canonical.startswith("L"):
        return (canonical, *_BODY_ALIASES[canonical])
    left = "L" + canonical[1:]
    return (canonical, *(_right(a) for a in _BODY_ALIASES[left]))


@dataclass(frozen=True)
class BodyJoints:
    """The joints of a layout that body distances are taken on (:func:`body_joints`).

    Attributes
    ----------
    indices : tuple of int
        Joint indices into the layout, in :data:`BODY_JOINTS` order (or the layout's order when
        ``complete`` is False and no canonical joint was found).
    names : tuple of str
        The layout's names of those joints.
    canonical : tuple of str
        Their canonical names (:data:`BODY_JOINTS`; the layout's names when none was found).
    complete : bool
        Every canonical joint was found: distances mean the same as on any other layout.
    note : str
        One line saying which set is used and, when not complete, what is missing.
    """

    indices: tuple[int, ...]
    names: tuple[str, ...]
    canonical: tuple[str, ...]
    complete: bool
    note: str

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready record (graph and match files keep it beside the figures)."""
        return {"joints": list(self.names), "complete": self.complete, "note": self.note}


#: Fewer canonical joints found than this: the layout is not a body the canonical set can be
#: read on, and distances are taken on all its joints (said in the note).
MIN_BODY_JOINTS = 3


def body_joints(layout: SkeletonLayout) -> BodyJoints:
    """The canonical body joints of ``layout`` (:data:`BODY_JOINTS`), mapped by name.

    A layout with every canonical joint gives them in canonical order (``complete``). A layout
    lacking some gives the ones it has, and its note names the missing ones: distances on it
    are comparable with other layouts' only over those joints. A layout with fewer than
    :data:`MIN_BODY_JOINTS` of them (not a human body: test sticks, marker sets) is measured on
    all its own joints, and the note says so.
    """
    return _body_joints(layout.name, layout.joints)


@lru_cache(maxsize=64)
def _body_joints(name: str, joints: tuple[str, ...]) -> BodyJoints:
    def key(n: str) -> str:
        return n.rsplit(":", 1)[-1].lower()

    index: dict[str, int] = {}
    for k, n in enumerate(joints):
        index.setdefault(key(n), k)
    found: list[tuple[str, int]] = []
    missing = []
    for wanted in BODY_JOINTS:
        hit = next((index[key(a)] for a in _aliases(wanted) if key(a) in index), None)
        if hit is None:
            missing.append(wanted)
        else:
            found.append((wanted, hit))
    if len(found) < MIN_BODY_JOINTS:
        return BodyJoints(tuple(range(len(joints))), joints, joints, False,
                          f"layout '{name}' has {len(found)} of the {len(BODY_JOINTS)} canonical "
                          f"body joints: distances are taken on its own {len(joints)} joints")
    idx = tuple(k for _, k in found)
    names = tuple(joints[k] for k in idx)
    canonical = tuple(c for c, _ in found)
    if not missing:
        return BodyJoints(idx, names, canonical, True,
                          f"the {len(BODY_JOINTS)} canonical body joints")
    return BodyJoints(idx, names, canonical, False,
                      f"layout '{name}' lacks {', '.join(missing)}: distances are taken on "
                      f"{len(found)} of the {len(BODY_JOINTS)} canonical body joints")
