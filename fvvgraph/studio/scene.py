"""Put real mocap clips into the virtual studio: scaled, centred, skinned, seen by the rig.

:func:`stage_clips` turns clips of the mocap rig into :class:`StagedClip` — the performer scaled to
the avatar's height, its floor path centred in the capture volume, the ground-truth mesh per frame,
the BODY_25 landmarks and which of them each camera sees. :func:`detect` then simulates OpenPose
on them with one independent random stream per clip (spawned from the seed), so a clip's
detections do not depend on which other clips are evaluated with it.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from fvvgraph.cameras import CameraSet
from fvvgraph.clip import Clip
from fvvgraph.io.keypoints import MultiViewKeypoints
from fvvgraph.studio.avatar import Avatar
from fvvgraph.studio.detections import DetectionNoise, simulate_detections
from fvvgraph.studio.skinning import landmark_positions, scale_positions, skin
from fvvgraph.studio.visibility import visibility

__all__ = ["StagedClip", "clip_seeds", "detect", "stage_clips"]


@dataclass(frozen=True, eq=False)
class StagedClip:
    """One clip in the studio.

    Parameters
    ----------
    clip : Clip
        The mocap clip as staged (scaled, centred), metres.
    meshes : (F, V, 3) float64, metres
        Ground-truth avatar mesh per frame.
    landmarks : (F, 25, 3) float64, metres
        True BODY_25 landmarks.
    visible : (C, F, 25) bool
        Landmarks unobstructed from each camera.
    """

    clip: Clip
    meshes: np.ndarray
    landmarks: np.ndarray
    visible: np.ndarray

    @property
    def name(self) -> str:
        return self.clip.name


def stage_clips(
    clips: Sequence[Clip],
    avatar: Avatar,
    cameras: CameraSet,
    *,
    progress: Callable[[int], None] | None = None,
) -> list[StagedClip]:
    """Scale each clip by ``avatar.scale``, centre its root's floor path, skin and test visibility.

    Centring: the midpoint of the root's x and z ranges goes to the origin (the rig's axis), so
    the performer stays inside the capture volume; nothing is rotated.

    ``progress`` is called with 1 per frame staged.
    """
    staged = []
    for clip in clips:
        pos = scale_positions(clip.positions, avatar.scale)
        root = pos[:, clip.layout.topological_order[0]]
        shift = np.zeros(3)
        shift[[0, 2]] = (
            np.nanmin(root[:, [0, 2]], axis=0) + np.nanmax(root[:, [0, 2]], axis=0)
        ) / 2
        pos = pos - shift
        moved = clip.with_(positions=pos, source=f"{clip.source or clip.name} (staged)")
        meshes = skin(avatar, pos)
        lms = landmark_positions(avatar, pos)
        vis = visibility(avatar, meshes, lms, cameras, progress=progress)
        staged.append(StagedClip(moved, meshes, lms, vis))
    return staged


def clip_seeds(seed: int, n: int) -> list[np.random.SeedSequence]:
    """``n`` independent seed sequences spawned from ``seed`` (one per clip, in clip order)."""
    return np.random.SeedSequence(int(seed)).spawn(n)


def detect(
    staged: Sequence[StagedClip], cameras: CameraSet, noise: DetectionNoise, seed: int
) -> list[MultiViewKeypoints]:
    """Simulated OpenPose keypoints of every staged clip (take name = clip name)."""
    seeds = clip_seeds(seed, len(staged))
    return [
        simulate_detections(
            s.landmarks,
            cameras,
            s.visible,
            noise,
            rng=np.random.default_rng(seeds[k]),
            take=s.name,
            fps=s.clip.fps,
        )
        for k, s in enumerate(staged)
    ]
