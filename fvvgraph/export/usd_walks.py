"""Walks as USD layers that sequence the clip layers with value clips, plus baked blend layers.

A walk layer (``walks/<walk>.usda``) references the library's ``rig.usda`` and copies no clip
data: ``/Character`` carries the walk's root transform (``xformOp:transform``, one sample per
frame: the accumulated floor transform of :func:`fvvgraph.graph.frames.walk_frames`), and
``/Character/Anim`` (plus ``/Character/Display`` and ``/Character/FVV`` when present) carry
value-clip metadata whose ``times`` map each stage frame ``t`` to a frame of a clip layer, with a
jump discontinuity at every cut. In the frames a transition changes (its blend, then the foot
lock's carry-on), frames come from the edge's baked layer (``transitions/edge_<n>.usda``: the
edge's own transition as :meth:`WalkFrames.blended` shows it, in the incoming clip's own space);
changed frames no edge layer covers (a cut taken while an earlier transition's frames were still
on show) are baked into ``walks/<walk>_blend.usda``. FVV meshes are never blended: the
``FVV`` clip set follows the incoming clip's frames.

Every clip-like layer carries ``fvvgraph:sourceClip`` (string), ``fvvgraph:sourceFrame`` (int,
the clip frame shown) and ``fvvgraph:blendWeight`` (float, the outgoing clip's weight) on
``/Character/Anim``, so each stage frame tells which clip and frame it resolves to.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from fvvgraph.clip import Clip
from fvvgraph.export.rig import Rig, solve_pose
from fvvgraph.export.usd_skel import ANIM, ROOT, author_animation, author_display
from fvvgraph.graph.frames import WalkFrames, blend_weights
from fvvgraph.graph.model import MotionGraph
from fvvgraph.graph.roots import RootTransform
from fvvgraph.graph.transition import edge_transition
from fvvgraph.graph.walk import Walk

__all__ = ["Run", "blend_frame_weights", "blend_frames", "frame_runs", "walk_sources"]


@dataclass(frozen=True)
class Run:
    """Stage frames ``[stage_start, stage_start + length)`` showing frames of one layer."""

    layer: str
    stage_start: int
    clip_start: int
    length: int


def blend_frames(graph: MotionGraph, u: str, v: str, clips: Mapping[str, Clip]) -> np.ndarray:
    """``(n, J, 3)`` metres: the frames the cut ``u → v`` changes, in ``v``'s clip space.

    The edge's own transition (:func:`fvvgraph.graph.transition.edge_transition`: the
    root-aligned cross-fade over the blend, planted feet locked over it and the foot lock's
    carry-on), carried into ``v``'s space by the inverse edge transform. Equals
    :meth:`WalkFrames.blended` up to the walk's root transform wherever the walk cut from a
    frame played as captured (the blend and the lock commute with floor motions).
    """
    edge = graph.edge(u, v)
    seq = edge_transition(graph, u, v, clips)
    return RootTransform(edge.yaw, *edge.offset).inverse().apply(seq.shown)


def blend_frame_weights(graph: MotionGraph, u: str, v: str, frames: int) -> np.ndarray:
    """``(frames,)``: the source's weight in each frame :func:`blend_frames` gives (0 past the
    blend, where only the foot lock changes the target)."""
    w = np.zeros(frames)
    b = min(graph.edge(u, v).blend, frames)
    w[:b] = blend_weights(graph.edge(u, v).blend)[:b]
    return w


def walk_sources(graph: MotionGraph, walk: Walk, frames: WalkFrames,
                 edge_layers: Mapping[tuple[str, str], str], clip_layers: Mapping[str, str],
                 extra_layer: str) -> tuple[list[tuple[str, int]], list[int]]:
    """Per stage frame, the ``(layer, clip time)`` it shows, and the frames needing ``extra_layer``.

    Frames outside blend windows show their clip's layer at their clip frame; blend frames show
    their edge's layer when it has one covering them, else the extra layer (in order).
    """
    n = len(frames)
    out: list[tuple[str, int]] = []
    extra: list[int] = []
    span_step = frames.span_step if frames.span_step is not None else np.full(n, -1)
    span_index = frames.span_index if frames.span_index is not None else np.full(n, -1)
    chained = (frames.span_chained if frames.span_chained is not None
               else np.zeros(n, dtype=bool))
    for t in range(n):
        name = graph.clips[int(frames.clip[t])].name
        k = int(span_step[t])
        if k < 0:
            out.append((clip_layers[name], int(frames.frame[t])))
            continue
        key = (walk.nodes[k - 1], walk.nodes[k])
        if key in edge_layers and not chained[t]:
            # The walk shows the edge's own frames (as baked) when it cut from captured frames.
            out.append((edge_layers[key], int(span_index[t])))
        else:
            out.append((extra_layer, len(extra)))
            extra.append(t)
    return out, extra


def frame_runs(sources: Sequence[tuple[str, int]]) -> list[Run]:
    """Group consecutive stage frames playing consecutive frames of one layer."""
    runs: list[Run] = []
    for t, (layer, ct) in enumerate(sources):
        last = runs[-1] if runs else None
        if last and last.layer == layer and last.clip_start + last.length == ct:
            runs[-1] = Run(layer, last.stage_start, last.clip_start, last.length + 1)
        else:
            runs.append(Run(layer, t, ct, 1))
    return runs


def set_value_clips(prim: Any, runs: Sequence[Run], *, prim_path: str, manifest: str,
                    clip_set: str = "default") -> None:
    """Author value-clip metadata sequencing ``runs`` on ``prim`` (jump at every new run)."""
    from pxr import Sdf, Usd

    layers = list(dict.fromkeys(r.layer for r in runs))
    index = {layer: k for k, layer in enumerate(layers)}
    api = Usd.ClipsAPI(prim)
    api.SetClipAssetPaths([Sdf.AssetPath(p) for p in layers], clip_set)
    api.SetClipPrimPath(prim_path, clip_set)
    api.SetClipManifestAssetPath(Sdf.AssetPath(manifest), clip_set)
    api.SetClipActive([(float(r.stage_start), float(index[r.layer])) for r in runs], clip_set)
    times: list[tuple[float, float]] = []
    for k, r in enumerate(runs):
        times.append((float(r.stage_start), float(r.clip_start)))
        if k + 1 < len(runs):
            # ends where the next run starts: two entries at one stage time make a jump
            times.append((float(r.stage_start + r.length), float(r.clip_start + r.length)))
        elif r.length > 1:
            times.append((float(r.stage_start + r.length - 1), float(r.clip_start + r.length - 1)))
    api.SetClipTimes(times, clip_set)


def author_walk_root(stage: Any, frames: WalkFrames) -> None:
    """The walk's accumulated root transform on ``/Character``, one sample per frame."""
    from pxr import Gf, UsdGeom

    op = UsdGeom.Xformable(stage.GetPrimAtPath(ROOT)).AddTransformOp()
    for t in range(len(frames)):
        m = RootTransform(*frames.transform[t]).matrix()
        op.Set(Gf.Matrix4d(m.T.tolist()), float(t))  # Gf matrices are row-vector


def author_clip_samples(stage: Any, rig: Rig, positions: np.ndarray, *,
                        source_clip: str | Sequence[str], source_frames: np.ndarray,
                        blend_weight: np.ndarray | None = None,
                        display: bool = False) -> None:
    """Animation (and display) samples of ``positions`` (F, J, 3) layout order at times 0…F-1.

    ``source_clip`` is one name for every frame, or one per frame.
    """
    from pxr import Sdf

    pose = solve_pose(rig, positions)
    per_frame = not isinstance(source_clip, str)
    author_animation(stage, pose, source_clip=None if per_frame else str(source_clip),
                     source_frames=source_frames)
    if per_frame:
        clip_attr = stage.GetPrimAtPath(ANIM).CreateAttribute(
            "fvvgraph:sourceClip", Sdf.ValueTypeNames.String, custom=True)
        for f, name in enumerate(source_clip):
            clip_attr.Set(str(name), float(f))
    weight = stage.GetPrimAtPath(ANIM).CreateAttribute("fvvgraph:blendWeight",
                                                       Sdf.ValueTypeNames.Float, custom=True)
    if blend_weight is None:
        weight.Set(0.0, 0.0)
    else:
        for f, w in enumerate(blend_weight):
            weight.Set(float(w), float(f))
    if display:
        author_display(stage, rig, pose.positions)


def bake_flat(stage: Any, out: Path) -> None:
    """Write ``stage`` flattened, with every value-clip value baked into time samples."""
    from pxr import Usd

    layer = stage.Flatten()
    # Flatten names the root layer's whole path in the documentation: in a library being
    # written that is its temporary folder, which would change the bytes from run to run.
    layer.documentation = ("Generated from Composed Stage of root layer "
                           f"{Path(stage.GetRootLayer().realPath).name}")
    flat = Usd.Stage.Open(layer)
    start, end = int(stage.GetStartTimeCode()), int(stage.GetEndTimeCode())
    for prim in stage.Traverse():
        for attr in prim.GetAttributes():
            info = attr.GetResolveInfo(Usd.TimeCode(start))
            if info.GetSource() != Usd.ResolveInfoSourceValueClips:
                continue
            target = flat.GetPrimAtPath(prim.GetPath()).CreateAttribute(
                attr.GetName(), attr.GetTypeName(), attr.IsCustom())
            for t in range(start, end + 1):
                value = attr.Get(float(t))
                if value is not None:
                    target.Set(value, float(t))
    if not flat.GetRootLayer().Export(str(out)):
        raise OSError(f"usd-core could not write {out}")
