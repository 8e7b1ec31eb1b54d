"""Distances between two skeletons of the same take, joint by joint, matched by name.

For checking a triangulation against a peer's (Pose2Sim's TRC markers) or 2D-model output
against shipped keypoints' triangulation.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from fvvgraph.clip import Clip
from fvvgraph.errors import InputError

__all__ = ["POSE2SIM_MARKER_NAMES", "JointDistances", "joint_distances"]

#: Pose2Sim's TRC marker names for BODY_25B points whose fvvgraph names differ.
POSE2SIM_MARKER_NAMES = {"Neck": "UpperNeck", "Head": "HeadTop"}


@dataclass(frozen=True, eq=False)
class JointDistances:
    """Per frame and shared joint distances, metres (NaN where either skeleton lacks the joint)."""

    joints: tuple[str, ...]
    distances: np.ndarray  # (F, K)

    @property
    def median(self) -> float:
        return float(np.nanmedian(self.distances))

    @property
    def mean(self) -> float:
        return float(np.nanmean(self.distances))

    def per_joint_median(self) -> dict[str, float]:
        """Median distance of each shared joint (NaN for a joint never in both)."""
        return {joint: float(np.nanmedian(col)) if np.isfinite(col).any() else float("nan")
                for joint, col in zip(self.joints, self.distances.T, strict=True)}


def joint_distances(clip: Clip, reference: Clip, *,
                    aliases: Mapping[str, str] | None = None) -> JointDistances:
    """Distances from ``clip``'s joints to ``reference``'s joints of the same name.

    Parameters
    ----------
    clip, reference : Clip
        Same frames (``F`` equal) in the same world frame.
    aliases : mapping, optional
        ``reference`` joint name → ``clip`` joint name where they differ
        (:data:`POSE2SIM_MARKER_NAMES` for Pose2Sim's TRC).
    """
    if clip.n_frames != reference.n_frames:
        raise InputError(f"clip '{clip.name}' has {clip.n_frames} frames, reference "
                         f"'{reference.name}' {reference.n_frames}: cannot compare frame by frame")
    names = {aliases.get(n, n) if aliases else n: k for k, n in enumerate(reference.layout.joints)}
    shared = [(i, names[n], n) for i, n in enumerate(clip.layout.joints) if n in names]
    if not shared:
        raise InputError(f"clip '{clip.name}' and reference '{reference.name}' share no joint name")
    ours = [i for i, _, _ in shared]
    theirs = [k for _, k, _ in shared]
    d = np.linalg.norm(clip.positions[:, ours] - reference.positions[:, theirs], axis=-1)
    return JointDistances(tuple(n for _, _, n in shared), d)
