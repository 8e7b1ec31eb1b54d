"""The clips and preset a detection runs on: one frame rate, and the preset's joints.

:func:`detection_clips` is what ``fvvgraph detect`` (and the demo) run before the matching
functions: it refuses clips of different frame rates (naming both), converts the preset's
durations to frames at the clips' rate (:meth:`~fvvgraph.detector.presets.Preset.at_fps`), and,
for a preset scoring the canonical body joints (``joints="body"``, the default preset), gives
each clip on those joints alone (:func:`body_clip`). The matching functions and the engine score
the joints of the clips they are given, at the frame counts of the preset they are given.
"""

from __future__ import annotations

from collections.abc import Sequence

from fvvgraph.clip import Clip
from fvvgraph.detector.presets import Preset, get_preset
from fvvgraph.errors import InputError
from fvvgraph.skeleton import SkeletonLayout, body_joints

__all__ = ["FPS_TOLERANCE", "body_clip", "body_layout", "common_fps", "detection_clips"]

#: Clips whose frame rates differ by less than this fraction share one rate (a BVH frame time
#: written as 0.033333 or 0.0333333 is 30 fps either way); the first clip's rate is taken.
FPS_TOLERANCE = 1e-3


def common_fps(clips: Sequence[Clip]) -> float:
    """The one frame rate of ``clips``; clips at different rates raise, naming two of them.

    Matching compares frame ``i`` with frame ``j`` and filters along both diagonals at once, so
    the clips must share a rate: resample one (``fvvgraph.clip.resample_clip``) or detect them
    apart.
    """
    if not clips:
        raise InputError("detection: no clips given")
    first = clips[0]
    for c in clips[1:]:
        if abs(c.fps - first.fps) > FPS_TOLERANCE * first.fps:
            raise InputError(
                f"clip '{c.name}' is at {c.fps:g} fps and clip '{first.name}' at {first.fps:g} "
                "fps: clips matched together must share one frame rate (resample them to one "
                "rate, fvvgraph.clip.resample_clip, or detect them apart)")
    return float(first.fps)


def body_layout(layout: SkeletonLayout) -> SkeletonLayout:
    """The layout of :func:`body_clip`'s clips: the canonical names of the body joints found,
    no bones (``layout`` itself when it is no body)."""
    body = body_joints(layout)
    if body.canonical == layout.joints:
        return layout
    name = "body" if body.complete else f"{layout.name}:body"
    return SkeletonLayout(name, body.canonical, (-1,) * len(body.canonical))


def body_clip(clip: Clip) -> Clip:
    """``clip`` on its canonical body joints only (:func:`fvvgraph.skeleton.body_joints`), the
    same clip when its layout is no body; per-joint extras are left out."""
    body = body_joints(clip.layout)
    layout = body_layout(clip.layout)
    if layout is clip.layout:
        return clip
    idx = list(body.indices)
    return clip.with_(positions=clip.positions[:, idx], confidence=clip.confidence[:, idx],
                      layout=layout, extras={})


def detection_clips(clips: Sequence[Clip], preset: str | Preset) -> tuple[list[Clip], Preset]:
    """The clips and preset a detection of ``clips`` with ``preset`` runs on.

    Returns
    -------
    clips : list of Clip
        On the canonical body joints for a ``joints="body"`` preset, else as given.
    preset : Preset
        Its durations in frames at the clips' one frame rate (:func:`common_fps`).
    """
    clips = list(clips)
    p = get_preset(preset).at_fps(common_fps(clips))
    if p.joints == "body":
        clips = [body_clip(c) for c in clips]
    return clips, p
