"""The rendered performer: the MakeHuman body, dressed, driven by the mocap skeleton.

A pose model trained on photographs must read the rendered performer as a person, and tell its
front from its back and its left from its right. The capsule avatar (:mod:`fvvgraph.studio.avatar`)
stays the ground-truth mesh the paper's measures are taken on; this body is what the cameras
see in the render-and-detect mode (:mod:`fvvgraph.evaluation.render`).

**Body.** MakeHuman's base mesh (CC0 1.0, the ``makehuman`` sample): skin, eyeballs, a face with
nose, lips and ears modelled. Its ``game_engine`` rig's bones are retargeted onto the mocap
rig's joints (:data:`RETARGET`): each mocap joint sits at the head of one bone, and a bone's
skin weights go to the mocap joint that drives it (fingers to the hand, the rig's root to the
hips).

**Posing.** The body is scaled uniformly to the skeleton's size; each frame's joint rotations come
from positions alone as the avatar's do
(:func:`fvvgraph.studio.skinning.rotations_from_positions`), each bone but the pelvis and the feet
is stretched along itself to the skeleton's bone length, and the mesh is linear-blend skinned, so
every joint of the skeleton lies on its bone's head in the mesh.

**Dress** (:data:`OUTFIT`): hair over the scalp and the back of the head, dark brows, red lips,
white eyeballs with dark irises; a blue short-sleeved shirt whose *left* sleeve is red and whose
front carries a white patch on the performer's *right* chest; dark trousers; brown shoes (bare
forearms show where the elbows bend). Left
and right differ, and so do front (face, patch) and back (hair, plain shirt).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from fvvgraph.errors import InputError
from fvvgraph.skeleton import BODY_25, SkeletonLayout
from fvvgraph.studio.avatar import BODY25_SOURCES, REQUIRED_JOINTS, Avatar

if TYPE_CHECKING:
    from fvvgraph.studio._makehuman import MakeHumanBody

__all__ = ["OUTFIT", "RETARGET", "Person", "build_person", "person_landmarks", "pose_person"]

#: Mocap joint -> the MakeHuman ``game_engine`` bone whose head it is.
RETARGET: dict[str, str] = {
    "Hips": "pelvis", "Spine": "spine_01", "Spine1": "spine_02", "Spine2": "spine_03",
    "Neck": "neck_01", "Head": "head",
    **{f"{side}{joint}": f"{bone}_{s}" for side, s in (("Left", "l"), ("Right", "r"))
       for joint, bone in (("UpLeg", "thigh"), ("Leg", "calf"), ("Foot", "foot"),
                           ("Toe", "ball"), ("Shoulder", "clavicle"), ("Arm", "upperarm"),
                           ("ForeArm", "lowerarm"), ("Hand", "hand"))},
}

#: What the performer wears, RGB in [0, 1].
OUTFIT: dict[str, tuple[float, float, float]] = {
    "skin": (0.80, 0.58, 0.46),
    "hair": (0.10, 0.07, 0.05),
    "brows": (0.16, 0.10, 0.07),
    "lips": (0.62, 0.28, 0.28),
    "sclera": (0.92, 0.92, 0.90),
    "iris": (0.15, 0.10, 0.07),
    "shirt": (0.18, 0.32, 0.62),
    "left_sleeve": (0.78, 0.14, 0.12),
    "patch": (0.95, 0.95, 0.92),
    "trousers": (0.16, 0.16, 0.20),
    "shoes": (0.40, 0.26, 0.14),
}

#: How far a bone may stretch or shrink to the skeleton's bone length (the body's proportions
#: differ from the mocap performer's by less than this; beyond it the mesh would tear).
_STRETCH = (0.7, 1.45)
#: The hairline, metres from the eyes' centre: the hair starts this far above the eyes, covers
#: the head behind this depth behind them, down to this far below them (the nape).
_HAIRLINE = (0.045, 0.1, 0.06)


@dataclass(frozen=True, eq=False)
class Person:
    """The dressed MakeHuman body bound to a mocap skeleton.

    Attributes
    ----------
    layout : SkeletonLayout
        The mocap rig's.
    rest_joints : (J, 3) float64, metres
        Where each mocap joint sits on the rest body (after scaling).
    vertices : (V, 3) float64, metres
        The rest body (A-pose, standing on y = 0, facing +Z).
    faces : (T, 3) int64
    weights : (V, J) float64
        Skin weights per mocap joint, rows summing to 1.
    main_child : (J,) int64
        The child whose direction sets each joint's rotation (the avatar's); -1 for leaves.
    stretches : (J,) bool
        Joints whose bone stretches to the skeleton's length (not the root, not the leaves).
    colours : (V, 3) float32, RGB in [0, 1]
    landmark_vertex : (25,) int64
        For BODY_25's surface landmarks (eyes, ears, nose, toes, heels) the vertex that is it;
        -1 for the landmarks made of joints.
    scale : float
        Factor the MakeHuman body was scaled by.
    """

    layout: SkeletonLayout
    rest_joints: np.ndarray
    vertices: np.ndarray
    faces: np.ndarray
    weights: np.ndarray
    main_child: np.ndarray
    stretches: np.ndarray
    colours: np.ndarray
    landmark_vertex: np.ndarray
    scale: float

    @property
    def n_vertices(self) -> int:
        return int(self.vertices.shape[0])


def build_person(avatar: Avatar, folder: str | Path | None = None) -> Person:
    """The MakeHuman body bound to ``avatar``'s skeleton and sized to its bind pose.

    Parameters
    ----------
    avatar : Avatar
        Gives the mocap layout, the bind pose the size is taken from and the joints' main
        children.
    folder : path, optional
        The MakeHuman sample folder (default: fetched, :func:`fvvgraph.samples.makehuman_body`).
    """
    from fvvgraph.studio._makehuman import read_makehuman

    if folder is None:
        from fvvgraph.samples import makehuman_body

        folder = makehuman_body()
    body = read_makehuman(folder)
    layout = avatar.layout
    missing = [b for b in RETARGET.values() if b not in body.bone_heads]
    if missing:
        raise InputError(f"{folder}: the game_engine rig lacks the bones {missing}")
    idx = {name: layout.index(name) for name in REQUIRED_JOINTS}
    rest = np.zeros((layout.n_joints, 3))
    for j in layout.topological_order:
        name = layout.joints[j]
        if name in RETARGET:
            rest[j] = body.bone_heads[RETARGET[name]]
        else:  # a joint the body has no bone for: the skeleton's own offset from its parent
            p = layout.parents[j]
            rest[j] = rest[p] + (avatar.bind_positions[j] - avatar.bind_positions[p]) \
                if p >= 0 else body.bone_heads["pelvis"]
    weights = np.zeros((len(body.vertices), layout.n_joints))
    for b, bone in enumerate(body.bone_names):
        weights[:, layout.index(_driver(bone, body.bone_parents))] += body.weights[:, b]
    # the size: the summed lengths of the bones both skeletons have
    bones = [(j, int(avatar.main_child[j])) for j in idx.values() if avatar.main_child[j] >= 0]
    length = sum(float(np.linalg.norm(avatar.bind_positions[c] - avatar.bind_positions[j]))
                 for j, c in bones)
    rest_length = sum(float(np.linalg.norm(rest[c] - rest[j])) for j, c in bones)
    scale = length / rest_length
    floor = float(body.vertices[:, 1].min())
    origin = np.array([rest[idx["Hips"], 0], floor, rest[idx["Hips"], 2]])
    vertices = (body.vertices - origin) * scale
    rest = (rest - origin) * scale
    leaves = avatar.main_child < 0
    stretches = ~leaves
    # the hips' bone is the pelvis; the feet keep the shoe's length (the mocap's toe joint is
    # not the body's ball of the foot: stretching to it lengthens the feet by a quarter)
    for name in ("Hips", "LeftFoot", "RightFoot"):
        stretches[idx[name]] = False
    colours = _dress(body, vertices, weights, layout, folder)
    landmarks = _landmark_vertices(vertices, weights, layout, body.group)
    for arr in (rest, vertices, weights, stretches, colours, landmarks):
        arr.flags.writeable = False
    return Person(layout=layout, rest_joints=rest, vertices=vertices, faces=body.faces,
                  weights=weights, main_child=np.asarray(avatar.main_child),
                  stretches=stretches, colours=colours, landmark_vertex=landmarks,
                  scale=float(scale))


def _driver(bone: str, parents: dict[str, str]) -> str:
    """The mocap joint driving a MakeHuman bone: its own, or its nearest mapped ancestor's."""
    by_bone = {b: j for j, b in RETARGET.items()}
    b = bone
    while b and b not in by_bone:
        b = parents.get(b, "")
    return by_bone.get(b, "Hips")  # the rig's root rides on the hips


def pose_person(person: Person, positions: np.ndarray, *, chunk: int = 32) -> np.ndarray:
    """The body's mesh over poses of its skeleton (linear-blend skinning, bones stretched).

    Parameters
    ----------
    positions : (F, J, 3) float, metres
        Poses of the mocap skeleton as staged (scaled by the avatar's scale), no NaN.
    chunk : int
        Frames per block (bounds memory).

    Returns
    -------
    (F, V, 3) float64, metres; faces are :attr:`Person.faces`.
    """
    from fvvgraph.studio.skinning import rotations_from_positions

    pos = np.asarray(positions, dtype=np.float64)
    J = person.layout.n_joints
    if pos.ndim != 3 or pos.shape[1:] != (J, 3) or not np.isfinite(pos).all():
        raise InputError(f"person: 'positions' must be finite (F, {J}, 3), got {pos.shape}")
    main = person.main_child
    child = np.where(main >= 0, main, np.arange(J))
    d_rest = person.rest_joints[child] - person.rest_joints
    rest_len = np.linalg.norm(d_rest, axis=-1)
    unit = d_rest / np.where(rest_len > 0, rest_len, 1.0)[:, None]
    out = np.empty((pos.shape[0], person.n_vertices, 3))
    x = np.hstack([person.vertices, np.ones((person.n_vertices, 1))])
    for start in range(0, pos.shape[0], chunk):
        p = pos[start:start + chunk]
        Q = rotations_from_positions(person.layout, main, person.rest_joints, p)
        cur_len = np.linalg.norm(p[:, child] - p, axis=-1)
        s = np.where(person.stretches, cur_len / np.where(rest_len > 0, rest_len, 1.0), 1.0)
        s = np.clip(s, *_STRETCH)
        # S_j = I + (s_j - 1) u_j u_j^T stretches along the rest bone; A_j = Q_j S_j
        S = np.eye(3) + (s - 1.0)[..., None, None] * np.einsum("ja,jb->jab", unit, unit)
        A = Q @ S
        b = p - np.einsum("fjab,jb->fja", A, person.rest_joints)
        M = np.concatenate([A, b[..., None]], axis=-1)  # (f, J, 3, 4)
        blended = (person.weights @ M.transpose(1, 0, 2, 3).reshape(J, -1)).reshape(
            person.n_vertices, -1, 3, 4)
        out[start:start + chunk] = np.einsum("vfab,vb->fva", blended, x)
    return out


def person_landmarks(person: Person, positions: np.ndarray, meshes: np.ndarray) -> np.ndarray:
    """BODY_25 landmarks of the posed body: ``(F, 25, 3)`` metres.

    The landmarks made of joints (shoulders, elbows, hips, …) are the skeleton's, as the
    avatar's are; the surface ones (eyes, ears, nose, toes, heels) are the body's own vertices
    in ``meshes (F, V, 3)`` (from :func:`pose_person`).
    """
    layout = person.layout
    pos = np.asarray(positions, dtype=np.float64)
    out = np.zeros((pos.shape[0], BODY_25.n_joints, 3))
    for k, name in enumerate(BODY_25.joints):
        src = BODY25_SOURCES[name]
        if person.landmark_vertex[k] >= 0:
            out[:, k] = meshes[:, person.landmark_vertex[k]]
        elif src[0] == "joint":
            out[:, k] = pos[:, layout.index(src[1])]
        else:
            out[:, k] = 0.5 * (pos[:, layout.index(src[1])] + pos[:, layout.index(src[2])])
    return out


def _side(name: str) -> str:
    return "left" if name.startswith("Left") else "right" if name.startswith("Right") else ""


def _dress(body: MakeHumanBody, vertices: np.ndarray, weights: np.ndarray,
           layout: SkeletonLayout, folder: str | Path) -> np.ndarray:
    """``(V, 3) float32`` colours of :data:`OUTFIT` by the driving joint and the rest shape."""
    from fvvgraph.studio._makehuman import read_mask

    uv, group = body.uv, body.group
    names = [layout.joints[j] for j in np.argmax(weights, axis=1)]
    x, y, z = vertices.T
    eye_l, eye_r = (vertices[group == g].mean(axis=0) for g in (1, 2))
    eye_y, eye_z = 0.5 * (eye_l[1] + eye_r[1]), 0.5 * (eye_l[2] + eye_r[2])
    hips = np.mean([vertices[[n == "LeftUpLeg" for n in names]][:, 1].max(),
                    vertices[[n == "RightUpLeg" for n in names]][:, 1].max()])
    belt = hips + 0.02
    ankle = max(vertices[[n == "LeftFoot" for n in names]][:, 1].max(), 0.0)
    colour = np.empty((len(vertices), 3))
    for v, name in enumerate(names):
        base = name.removeprefix("Left").removeprefix("Right")
        if group[v] > 0:
            colour[v] = OUTFIT["sclera"]
        elif base in ("Foot", "Toe") or (base == "Leg" and y[v] < ankle * 0.8):
            colour[v] = OUTFIT["shoes"]
        elif base in ("UpLeg", "Leg") or (base in ("Hips", "Spine") and y[v] < belt):
            colour[v] = OUTFIT["trousers"]
        elif base in ("Hips", "Spine", "Spine1", "Spine2", "Shoulder", "Arm"):
            colour[v] = OUTFIT["left_sleeve"] if _side(name) == "left" and base == "Arm" \
                else OUTFIT["shirt"]
        else:
            colour[v] = OUTFIT["skin"]
    skin = group == 0
    head = np.array([n in ("Head", "Neck") for n in names]) & skin
    # hair: the scalp above the forehead and the back of the head down to the nape
    hair = head & ((y > eye_y + _HAIRLINE[0]) | ((z < eye_z - _HAIRLINE[1])
                                                  & (y > eye_y - _HAIRLINE[2])))
    colour[hair] = OUTFIT["hair"]
    # brows: a band just above each eye, on the front of the face
    for eye in (eye_l, eye_r):
        brow = head & (np.abs(x - eye[0]) < 0.028) & (y > eye[1] + 0.014) \
            & (y < eye[1] + 0.026) & (z > eye[2] - 0.01)
        colour[brow] = OUTFIT["brows"]
    lips = read_mask(Path(folder) / "textures" / "mpfb_lips.jpg", uv) > 0.5
    colour[lips & head] = OUTFIT["lips"]
    # the irises: the front cap of each eyeball
    for g in (1, 2):
        ball = group == g
        front = vertices[ball, 2].max()
        colour[ball & (z > front - 0.004)] = OUTFIT["iris"]
    # the patch: the performer's right chest, on the front of the shirt
    chest = (np.asarray([n in ("Spine1", "Spine2") for n in names]) & skin
             & (x < -0.04) & (x > -0.13) & (z > np.median(z[head]) - 0.05))
    top = vertices[chest, 1].max() if chest.any() else 0.0
    colour[chest & (y > top - 0.12) & (y < top - 0.04)] = OUTFIT["patch"]
    return colour.astype(np.float32)


def _landmark_vertices(vertices: np.ndarray, weights: np.ndarray, layout: SkeletonLayout,
                       group: np.ndarray) -> np.ndarray:
    """The vertex standing for each of BODY_25's surface landmarks (-1: made of joints)."""
    names = np.array([layout.joints[j] for j in np.argmax(weights, axis=1)])
    x, y, z = vertices.T
    out = np.full(BODY_25.n_joints, -1, dtype=np.int64)
    head = np.flatnonzero(np.isin(names, ["Head"]) & (group == 0))
    for side, g in (("L", 1), ("R", 2)):
        ball = np.flatnonzero(group == g)
        centre = vertices[ball].mean(axis=0)
        out[BODY_25.index(f"{side}Eye")] = ball[np.argmin(np.linalg.norm(
            vertices[ball] - (centre + np.array([0.0, 0.0, 0.012])), axis=1))]
        # the ear: the vertex nearest the centre of the ear's shell (what sticks out of the
        # skull level with the eyes and behind them)
        sign = 1.0 if side == "L" else -1.0
        band = head[(np.abs(y[head] - centre[1]) < 0.04) & (z[head] < centre[2] - 0.04)]
        outer = band[sign * x[band] > np.quantile(sign * x[band], 0.9)]
        middle = vertices[outer].mean(axis=0)
        out[BODY_25.index(f"{side}Ear")] = outer[np.argmin(np.linalg.norm(
            vertices[outer] - middle, axis=1))]
        foot = np.flatnonzero(np.isin(names, [f"{'Left' if side == 'L' else 'Right'}Foot",
                                              f"{'Left' if side == 'L' else 'Right'}Toe"]))
        low = foot[y[foot] < 0.06]
        out[BODY_25.index(f"{side}Heel")] = low[np.argmin(z[low])]
        mid = np.median(x[foot])
        medial = low[sign * (x[low] - mid) < 0]
        lateral = low[sign * (x[low] - mid) > 0.01]
        out[BODY_25.index(f"{side}BigToe")] = medial[np.argmax(z[medial])]
        out[BODY_25.index(f"{side}SmallToe")] = lateral[np.argmax(z[lateral])]
    eye_y = vertices[group > 0, 1].mean()
    face = head[(np.abs(x[head]) < 0.01) & (y[head] < eye_y) & (y[head] > eye_y - 0.06)]
    out[BODY_25.index("Nose")] = face[np.argmax(z[face])]
    return out
