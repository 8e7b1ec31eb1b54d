"""Body pieces of the proxy avatar: capsule geometry over the bind skeleton (private)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class _Piece:
    name: str
    start: np.ndarray  # (3,) bind, metres
    end: np.ndarray  # (3,) bind, metres
    radius: float  # metres
    ref: np.ndarray  # (3,) direction the first cross-section axis leans to
    scale_u: float  # cross-section scale along ref
    scale_w: float  # cross-section scale along axis x ref
    joints: tuple[int, ...]  # joints whose transforms the piece follows


def _unit(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.where(n > 0, n, 1.0)


def _body_axes(P: np.ndarray, idx: dict[str, int]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Lateral (performer's left), up and forward unit vectors of a pose ``(..., J, 3)``."""
    lateral = _unit(P[..., idx["LeftUpLeg"], :] - P[..., idx["RightUpLeg"], :])
    up = P[..., idx["Spine1"], :] - P[..., idx["Hips"], :]
    up = _unit(up - np.sum(up * lateral, axis=-1, keepdims=True) * lateral)
    forward = np.cross(lateral, up)
    return lateral, up, forward


def _pieces(P: np.ndarray, idx: dict[str, int], h: float) -> list[_Piece]:
    """Body pieces of the bind pose ``P (J, 3)``; sizes are fractions of the stature proxy ``h``."""
    lat, up, fwd = _body_axes(P, idx)
    pieces: list[_Piece] = []

    def add(
        name: str,
        a: np.ndarray,
        b: np.ndarray,
        r: float,
        joints: tuple[str, ...],
        ref: np.ndarray = lat,
        su: float = 1.0,
        sw: float = 1.0,
    ) -> None:
        pieces.append(
            _Piece(
                name,
                np.asarray(a, float),
                np.asarray(b, float),
                r * h,
                ref,
                su,
                sw,
                tuple(idx[j] for j in joints),
            )
        )

    J = {name: P[i] for name, i in idx.items()}
    head_dir = _unit(J["Head"] - J["Neck"])
    head_c = J["Head"] + 0.035 * h * head_dir
    add(
        "head",
        head_c - 0.012 * h * head_dir,
        head_c + 0.012 * h * head_dir,
        0.062,
        ("Head",),
        su=0.85,
    )
    add("neck", J["Neck"], J["Head"], 0.032, ("Neck",))
    chest_top = J["Neck"] - 0.05 * h * up
    add("chest", J["Spine1"], chest_top, 0.095, ("Spine1", "Spine2"), su=1.2, sw=0.72)
    add(
        "abdomen",
        J["Hips"] + 0.02 * h * up,
        J["Spine1"],
        0.085,
        ("Spine", "Spine1"),
        su=1.1,
        sw=0.75,
    )
    add(
        "pelvis",
        J["RightUpLeg"] + 0.01 * h * up,
        J["LeftUpLeg"] + 0.01 * h * up,
        0.066,
        ("Hips",),
        ref=fwd,
        su=0.95,
    )
    for side in ("Left", "Right"):
        s = {
            k: J[f"{side}{k}"]
            for k in ("Shoulder", "Arm", "ForeArm", "Hand", "UpLeg", "Leg", "Foot", "Toe")
        }
        add(f"{side}ShoulderCap", s["Shoulder"], s["Arm"], 0.034, (f"{side}Shoulder",))
        add(f"{side}UpperArm", s["Arm"], s["ForeArm"], 0.030, (f"{side}Arm",))
        add(f"{side}LowerArm", s["ForeArm"], s["Hand"], 0.024, (f"{side}ForeArm",))
        hand_dir = _unit(s["Hand"] - s["ForeArm"])
        add(
            f"{side}HandPiece",
            s["Hand"] + 0.01 * h * hand_dir,
            s["Hand"] + 0.055 * h * hand_dir,
            0.022,
            (f"{side}Hand",),
            ref=fwd,
            su=0.6,
        )
        add(f"{side}Thigh", s["UpLeg"], s["Leg"], 0.045, (f"{side}UpLeg",))
        add(f"{side}Shin", s["Leg"], s["Foot"], 0.033, (f"{side}Leg",))
        foot_dir = s["Toe"] - s["Foot"]
        foot_dir = _unit(foot_dir - np.dot(foot_dir, up) * up)
        add(
            f"{side}FootPiece",
            s["Foot"] - 0.025 * h * foot_dir,
            s["Toe"],
            0.026,
            (f"{side}Foot",),
            ref=up,
            su=0.8,
        )
        add(
            f"{side}Toes",
            s["Toe"],
            s["Toe"] + 0.03 * h * foot_dir,
            0.021,
            (f"{side}Toe",),
            ref=up,
            su=0.7,
        )
    return pieces


def _piece_mesh(piece: _Piece, resolution: int) -> tuple[np.ndarray, np.ndarray]:
    import trimesh

    a, u, w, length = _piece_axes(piece)
    capsule = trimesh.creation.capsule(
        height=max(length, 1e-6), radius=piece.radius, count=[resolution, resolution]
    )
    local = np.asarray(capsule.vertices, dtype=np.float64)  # axis along z, centred
    local = local * np.array([piece.scale_u, piece.scale_w, 1.0])
    verts = (piece.start + piece.end) / 2 + local @ np.stack([u, w, a])
    return verts, np.asarray(capsule.faces, dtype=np.int64)


def _segment_distance(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    d = b - a
    denom = float(np.dot(d, d))
    s = np.clip((points - a) @ d / denom, 0.0, 1.0) if denom > 0 else np.zeros(len(points))
    return np.linalg.norm(points - (a + s[:, None] * d), axis=1)


def _piece_axes(piece: _Piece) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    axis = piece.end - piece.start
    length = float(np.linalg.norm(axis))
    a = axis / length if length > 0 else np.array([0.0, 1.0, 0.0])
    u = piece.ref - np.dot(piece.ref, a) * a
    if np.linalg.norm(u) < 1e-6:  # ref along the axis: any perpendicular will do
        u = np.cross(a, [1.0, 0.0, 0.0] if abs(a[0]) < 0.9 else [0.0, 0.0, 1.0])
    u = _unit(u)
    return a, u, np.cross(a, u), length


def _inside(piece: _Piece, points: np.ndarray) -> np.ndarray:
    """``(N,) bool``: points strictly inside the (cross-section scaled) capsule."""
    a, u, w, length = _piece_axes(piece)
    rel = points - (piece.start + piece.end) / 2
    local = np.stack([rel @ u / piece.scale_u, rel @ w / piece.scale_w, rel @ a], axis=-1)
    along = np.clip(local[:, 2], -length / 2, length / 2)
    local[:, 2] -= along
    return np.linalg.norm(local, axis=1) < piece.radius * 0.999


def _surface_direction(
    name: str, lat: np.ndarray, up: np.ndarray, fwd: np.ndarray, piece: _Piece
) -> np.ndarray:
    side = 1.0 if name.startswith("L") else -1.0  # performer's left is +lateral
    if name == "Nose":
        return _unit(fwd - 0.15 * up)
    if name.endswith("Eye"):
        return _unit(fwd + 0.15 * up + side * 0.35 * lat)
    if name.endswith("Ear"):
        return _unit(side * lat - 0.1 * fwd)
    foot = _unit(piece.end - piece.start)
    if name.endswith("BigToe"):
        return _unit(foot - side * 0.5 * lat)  # medial: towards the other foot
    if name.endswith("SmallToe"):
        return _unit(foot + side * 0.6 * lat)
    return _unit(-foot - 0.5 * up)  # heel: back and down
