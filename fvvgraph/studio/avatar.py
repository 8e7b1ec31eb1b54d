"""A skinned proxy avatar with fixed topology: the virtual studio's ground-truth mesh.

The paper animated a rigged avatar with mocap and compared its meshes vertex by vertex
(Section 4.1). Here the avatar is built over the real mocap skeleton (the 22-joint LAFAN-like rig of
:func:`fvvgraph.samples.mocap_takes`): one body piece per bone — capsules for the limbs, flattened
capsules for the torso, a head, hands and feet — made with :func:`trimesh.creation.capsule` and
concatenated into ONE mesh whose vertex count and faces never change (fixed topology).

Skinning is linear-blend (LBS). Mocap clips carry joint positions only, so each joint's rotation
is recovered from positions: the root's from the hips' left-right axis and the spine, every other
joint's as the *swing* (minimal rotation) that carries its bind-pose bone direction, as rotated by
its parent, onto its current direction. Twist about a bone therefore follows the parent, which
suits capsules (round cross-sections); leaf joints (head, hands, toes) ride rigidly on their
parent. A vertex's weights are a Gaussian of its distance to the bone segments of its piece and of
the adjacent joints, ``w_j ∝ exp(-d_j² / 2σ²)`` with ``σ = blend × piece radius``, so elbows and
knees bend smoothly instead of creasing.

The performer is scaled uniformly (about the origin, so the floor stays at ``y = 0``) until the
bind-pose mesh is ``height`` metres tall (1.72 m as in the paper): :attr:`Avatar.scale` is the
factor to apply to every clip animated with it. Skinning itself is in
:mod:`fvvgraph.studio.skinning`.

BODY_25 landmarks (:data:`BODY25_SOURCES`) — what the simulated OpenPose detects:

===================  ==========================================================================
BODY_25 joint        source on the avatar
===================  ==========================================================================
Neck                 midpoint of ``LeftArm`` and ``RightArm`` (OpenPose's neck is between the
                     shoulders)
R/LShoulder          ``RightArm`` / ``LeftArm`` (the shoulder joints; ``*Shoulder`` are clavicles)
R/LElbow, R/LWrist   ``*ForeArm``, ``*Hand``
MidHip               midpoint of ``LeftUpLeg`` and ``RightUpLeg``
R/LHip, Knee, Ankle  ``*UpLeg``, ``*Leg``, ``*Foot``
Nose, R/LEye, R/LEar points on the head's surface (front, front-upper ±35°, sides), riding on the
                     head
R/LBigToe, SmallToe  points on the toe piece's surface (front-medial, front-lateral)
R/LHeel              point on the back of the foot piece
===================  ==========================================================================
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from fvvgraph.errors import InputError
from fvvgraph.skeleton import BODY_25, SkeletonLayout
from fvvgraph.studio._body import (
    _body_axes,
    _inside,
    _Piece,
    _piece_mesh,
    _pieces,
    _segment_distance,
    _surface_direction,
)
from fvvgraph.studio._raycast import first_hit

__all__ = ["BODY25_SOURCES", "CLOTHING", "PERFORMER_HEIGHT", "REQUIRED_JOINTS", "Avatar",
           "build_avatar", "clothing_colours"]

#: The paper's performer height, metres.
PERFORMER_HEIGHT = 1.72

#: Joints the avatar needs, by name (the mocap rig's).
REQUIRED_JOINTS = (
    "Hips",
    "LeftUpLeg",
    "LeftLeg",
    "LeftFoot",
    "LeftToe",
    "RightUpLeg",
    "RightLeg",
    "RightFoot",
    "RightToe",
    "Spine",
    "Spine1",
    "Spine2",
    "Neck",
    "Head",
    "LeftShoulder",
    "LeftArm",
    "LeftForeArm",
    "LeftHand",
    "RightShoulder",
    "RightArm",
    "RightForeArm",
    "RightHand",
)

#: Where each BODY_25 landmark comes from: ``("joint", name)``, ``("mid", a, b)`` or
#: ``("surface", piece, joint)``.
BODY25_SOURCES: dict[str, tuple[str, ...]] = {
    "Nose": ("surface", "head", "Head"),
    "Neck": ("mid", "LeftArm", "RightArm"),
    "RShoulder": ("joint", "RightArm"),
    "RElbow": ("joint", "RightForeArm"),
    "RWrist": ("joint", "RightHand"),
    "LShoulder": ("joint", "LeftArm"),
    "LElbow": ("joint", "LeftForeArm"),
    "LWrist": ("joint", "LeftHand"),
    "MidHip": ("mid", "LeftUpLeg", "RightUpLeg"),
    "RHip": ("joint", "RightUpLeg"),
    "RKnee": ("joint", "RightLeg"),
    "RAnkle": ("joint", "RightFoot"),
    "LHip": ("joint", "LeftUpLeg"),
    "LKnee": ("joint", "LeftLeg"),
    "LAnkle": ("joint", "LeftFoot"),
    "REye": ("surface", "head", "Head"),
    "LEye": ("surface", "head", "Head"),
    "REar": ("surface", "head", "Head"),
    "LEar": ("surface", "head", "Head"),
    "LBigToe": ("surface", "LeftToes", "LeftToe"),
    "LSmallToe": ("surface", "LeftToes", "LeftToe"),
    "LHeel": ("surface", "LeftFootPiece", "LeftFoot"),
    "RBigToe": ("surface", "RightToes", "RightToe"),
    "RSmallToe": ("surface", "RightToes", "RightToe"),
    "RHeel": ("surface", "RightFootPiece", "RightFoot"),
}


@dataclass(frozen=True, eq=False)
class Avatar:
    """A fixed-topology body mesh bound to a skeleton.

    Parameters
    ----------
    layout : SkeletonLayout
        The skeleton's layout (the mocap rig's J joints).
    bind_positions : (J, 3) float64, metres
        Joint positions of the bind pose (already scaled by :attr:`scale`).
    vertices : (V, 3) float64, metres
        Bind-pose mesh.
    faces : (T, 3) int64
        Triangles (indices into ``vertices``); the same for every frame.
    weights : (V, J) float64
        LBS weights, each row summing to 1.
    part : (V,) int64
        Body piece of each vertex (index into ``part_names``).
    part_names : tuple of str
    part_radius : (P,) float64, metres
        Radius of each piece (for visibility tolerances).
    main_child : (J,) int64
        Child whose direction sets each joint's rotation; -1 for leaves.
    landmark_layout : SkeletonLayout
        BODY_25.
    landmark_joints : (L, J) float64
        Landmarks made of joints: ``p_l = Σ_j landmark_joints[l, j] p_j``; rows of surface
        landmarks are 0.
    landmark_joint : (L,) int64
        For surface landmarks, the joint they ride on; -1 for joint landmarks.
    landmark_point : (L, 3) float64, metres
        Bind-pose position of each surface landmark.
    landmark_home : (L, P) bool
        Pieces that contain each landmark (they never hide it).
    scale : float
        Factor the source skeleton was multiplied by to make the performer ``height`` tall.
    height : float, metres
    """

    layout: SkeletonLayout
    bind_positions: np.ndarray
    vertices: np.ndarray
    faces: np.ndarray
    weights: np.ndarray
    part: np.ndarray
    part_names: tuple[str, ...]
    part_radius: np.ndarray
    main_child: np.ndarray
    landmark_layout: SkeletonLayout
    landmark_joints: np.ndarray
    landmark_joint: np.ndarray
    landmark_point: np.ndarray
    landmark_home: np.ndarray
    scale: float
    height: float

    @property
    def n_vertices(self) -> int:
        return int(self.vertices.shape[0])

    @property
    def n_faces(self) -> int:
        return int(self.faces.shape[0])

    def part_faces(self) -> list[np.ndarray]:
        """Face indices of each body piece, in ``part_names`` order."""
        face_part = self.part[self.faces[:, 0]]
        return [np.flatnonzero(face_part == p) for p in range(len(self.part_names))]

    def to_trimesh(self, vertices: np.ndarray | None = None) -> Any:
        """A :class:`trimesh.Trimesh` of the bind pose (or of posed ``vertices (V, 3)``)."""
        import trimesh

        verts = self.vertices if vertices is None else np.asarray(vertices, dtype=np.float64)
        return trimesh.Trimesh(vertices=verts, faces=self.faces, process=False)


#: What the performer wears, RGB in [0, 1], by the body piece's name: a bare face, neck, forearms
#: and hands, hair over the back and top of the head, a shirt, trousers and shoes. A pose model
#: trained on photographs of people finds twice the joints on a body in clothes as on the
#: player's left-blue/right-orange capsules, and the hair tells it a back from a front: on a
#: bald head it saw 45 % of the left/right pairs the wrong way round in 2D, 33 % with hair
#: (measured on 8 studio cameras of a walk).
CLOTHING: dict[str, tuple[float, float, float]] = {
    "skin": (0.85, 0.64, 0.52),
    "hair": (0.12, 0.08, 0.05),
    "shirt": (0.20, 0.35, 0.60),
    "trousers": (0.18, 0.18, 0.22),
    "shoes": (0.35, 0.25, 0.18),
}


def _garment(piece: str) -> str:
    if piece in ("head", "neck") or "LowerArm" in piece or "Hand" in piece:
        return "skin"
    if piece in ("chest", "abdomen") or "Shoulder" in piece or "UpperArm" in piece:
        return "shirt"
    if piece == "pelvis" or "Thigh" in piece or "Shin" in piece:
        return "trousers"
    return "shoes"  # feet and toes


#: The head's hairline: a head vertex is hair where its direction from the head's centre points
#: back (below this cosine with the face's forward direction) or up (above this height cosine).
_HAIR_BEHIND, _HAIR_ABOVE = -0.1, 0.55


def clothing_colours(avatar: Avatar) -> np.ndarray:
    """``(V, 3) float32``: each vertex coloured by what its body piece wears (:data:`CLOTHING`),
    the head's back and top as hair (the hairline taken in the bind pose, from the nose
    landmark's direction)."""
    per_piece = np.array([CLOTHING[_garment(name)] for name in avatar.part_names],
                         dtype=np.float32)
    colours = per_piece[avatar.part]
    if "head" in avatar.part_names and "Nose" in avatar.landmark_layout.joints:
        head = np.flatnonzero(avatar.part == avatar.part_names.index("head"))
        points = avatar.vertices[head]
        centre = points.mean(axis=0)
        forward = avatar.landmark_point[avatar.landmark_layout.joints.index("Nose")] - centre
        forward[1] = 0.0
        if np.linalg.norm(forward) > 0:
            forward /= np.linalg.norm(forward)
            out = points - centre
            out /= np.linalg.norm(out, axis=1, keepdims=True)
            hair = (out @ forward < _HAIR_BEHIND) | (out[:, 1] > _HAIR_ABOVE)
            colours[head[hair]] = CLOTHING["hair"]
    return colours


def _check_layout(layout: SkeletonLayout) -> dict[str, int]:
    missing = [name for name in REQUIRED_JOINTS if name not in layout.joints]
    if missing:
        raise InputError(
            f"layout '{layout.name}': the avatar needs the mocap rig's joints; missing {missing}"
        )
    return {name: layout.index(name) for name in REQUIRED_JOINTS}


def _main_children(layout: SkeletonLayout, idx: dict[str, int]) -> np.ndarray:
    main = np.full(layout.n_joints, -1, dtype=np.int64)
    for j, p in enumerate(layout.parents):
        if p >= 0 and main[p] < 0:
            main[p] = j
    # where a joint branches, its rotation follows the spine (hips) or the neck (chest)
    main[idx["Hips"]] = idx["Spine"]
    main[idx["Spine2"]] = idx["Neck"]
    return main


def build_avatar(
    layout: SkeletonLayout,
    bind_positions: np.ndarray,
    *,
    height: float = PERFORMER_HEIGHT,
    resolution: int = 14,
    blend: float = 0.6,
) -> Avatar:
    """Build the proxy avatar over a skeleton's bind pose and scale it to ``height``.

    Parameters
    ----------
    layout : SkeletonLayout
        Must have :data:`REQUIRED_JOINTS` (the mocap rig's names).
    bind_positions : (J, 3) float, metres
        A pose of the skeleton to build the mesh on (the mocap's first frame, a T-pose, is ideal).
    height : float, metres
        Height of the bind-pose mesh after scaling.
    resolution : int
        Segments around and along each capsule (vertex count grows as its square).
    blend : float
        Width of the weight falloff across a joint, as a fraction of the piece radius.

    Returns
    -------
    Avatar
    """
    idx = _check_layout(layout)
    P = np.array(bind_positions, dtype=np.float64)
    if P.shape != (layout.n_joints, 3) or not np.isfinite(P).all():
        raise InputError(
            f"build_avatar: 'bind_positions' must be finite ({layout.n_joints}, 3), got {P.shape}"
        )
    if not (height > 0) or not (resolution >= 4) or not (blend > 0):
        raise InputError("build_avatar: 'height', 'blend' must be > 0 and 'resolution' >= 4")
    stature = float(P[idx["Head"], 1] - min(P[idx["LeftToe"], 1], P[idx["RightToe"], 1]))
    if not stature > 0:
        raise InputError("build_avatar: the bind pose's head is not above its toes (is +Y up?)")
    floor = min(P[idx["LeftToe"], 1], P[idx["RightToe"], 1])
    P = P - np.array([P[idx["Hips"], 0], floor, P[idx["Hips"], 2]])  # stand on the origin
    pieces = _pieces(P, idx, stature)
    meshes = [_piece_mesh(pc, resolution) for pc in pieces]
    verts_all = np.concatenate([v for v, _ in meshes])
    # height is measured from the floor the toes stand on (the soles' capsules dip below it)
    scale = height / float(verts_all[:, 1].max())
    P = P * scale
    pieces = [
        _Piece(
            pc.name,
            pc.start * scale,
            pc.end * scale,
            pc.radius * scale,
            pc.ref,
            pc.scale_u,
            pc.scale_w,
            pc.joints,
        )
        for pc in pieces
    ]
    main = _main_children(layout, idx)

    vertices, faces, part = [], [], []
    offset = 0
    for p, (v, f) in enumerate(meshes):
        vertices.append(v * scale)
        faces.append(f + offset)
        part.append(np.full(len(v), p, dtype=np.int64))
        offset += len(v)
    V = np.concatenate(vertices)
    T = np.concatenate(faces)
    part_arr = np.concatenate(part)
    weights = _weights(layout, P, main, pieces, V, part_arr, blend)
    lm = _landmarks(layout, idx, P, pieces, V, T, part_arr)
    radius = np.array([pc.radius for pc in pieces])
    for arr in (P, V, T, part_arr, weights, radius, main, *lm):
        arr.flags.writeable = False
    return Avatar(
        layout=layout,
        bind_positions=P,
        vertices=V,
        faces=T,
        weights=weights,
        part=part_arr,
        part_names=tuple(pc.name for pc in pieces),
        part_radius=radius,
        main_child=main,
        landmark_layout=BODY_25,
        landmark_joints=lm[0],
        landmark_joint=lm[1],
        landmark_point=lm[2],
        landmark_home=lm[3],
        scale=float(scale),
        height=float(height),
    )


def _joint_segments(P: np.ndarray, main: np.ndarray, parents: tuple[int, ...]) -> np.ndarray:
    """``(J, 2, 3)``: the bone each joint's rotation drives (a leaf extends its parent's bone)."""
    seg = np.empty((len(P), 2, 3))
    for j in range(len(P)):
        if main[j] >= 0:
            seg[j] = (P[j], P[main[j]])
        else:
            p = parents[j]
            seg[j] = (P[j], P[j] + 0.5 * (P[j] - P[p]))
    return seg


def _weights(
    layout: SkeletonLayout,
    P: np.ndarray,
    main: np.ndarray,
    pieces: list[_Piece],
    V: np.ndarray,
    part: np.ndarray,
    blend: float,
) -> np.ndarray:
    seg = _joint_segments(P, main, layout.parents)
    children: dict[int, list[int]] = {}
    for j, p in enumerate(layout.parents):
        children.setdefault(p, []).append(j)
    W = np.zeros((len(V), layout.n_joints))
    for p, pc in enumerate(pieces):
        rows = np.flatnonzero(part == p)
        allowed = set(pc.joints)
        for j in pc.joints:
            if layout.parents[j] >= 0:
                allowed.add(layout.parents[j])
            allowed.update(children.get(j, []))
        cand = sorted(allowed)
        d = np.stack([_segment_distance(V[rows], seg[j, 0], seg[j, 1]) for j in cand], axis=1)
        sigma = blend * pc.radius
        logits = -(d**2) / (2 * sigma**2)
        logits -= logits.max(axis=1, keepdims=True)
        w = np.exp(logits)
        W[np.ix_(rows, np.asarray(cand, dtype=np.int64))] = w / w.sum(axis=1, keepdims=True)
    return W


def _landmarks(
    layout: SkeletonLayout,
    idx: dict[str, int],
    P: np.ndarray,
    pieces: list[_Piece],
    V: np.ndarray,
    T: np.ndarray,
    part: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    names = [pc.name for pc in pieces]
    lat, up, fwd = _body_axes(P, idx)
    L = BODY_25.n_joints
    joints_w = np.zeros((L, layout.n_joints))
    joint_of = np.full(L, -1, dtype=np.int64)
    point = np.zeros((L, 3))
    face_part = part[T[:, 0]]
    for k, name in enumerate(BODY_25.joints):
        src = BODY25_SOURCES[name]
        if src[0] == "joint":
            joints_w[k, idx[src[1]]] = 1.0
            point[k] = P[idx[src[1]]]
        elif src[0] == "mid":
            joints_w[k, [idx[src[1]], idx[src[2]]]] = 0.5
            point[k] = 0.5 * (P[idx[src[1]]] + P[idx[src[2]]])
        else:
            piece = pieces[names.index(src[1])]
            joint_of[k] = idx[src[2]]
            center = 0.5 * (piece.start + piece.end)
            direction = _surface_direction(name, lat, up, fwd, piece)
            tri = V[T[face_part == names.index(src[1])]]
            far = 4.0 * piece.radius + float(np.linalg.norm(piece.end - piece.start))
            t = first_hit(center[None], (direction * far)[None], tri)[0]
            if not np.isfinite(t):  # cannot happen for a closed convex piece; keep the centre
                t = 0.0
            point[k] = center + t * far * direction
    home = np.zeros((L, len(pieces)), dtype=bool)
    for p, pc in enumerate(pieces):
        # surface points are never inside a piece: any piece may hide them
        home[:, p] = _inside(pc, point) & (joint_of < 0)
    return joints_w, joint_of, point, home


