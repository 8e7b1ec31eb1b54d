"""Turn a walk into frames: clip, frame, world positions, accumulated root transform, blend.

Across a transition the walk's root transform is composed with the edge's (see
:mod:`fvvgraph.graph.roots`), so the character continues where the previous clip left off.
For ``blend`` frames after a cut, the frames the *source* clip would have played next are given
too (in the source's world placement) with a weight falling linearly from ``B/(B+1)`` to
``1/(B+1)``; :meth:`WalkFrames.blended` gives what a blending player shows — the root-aligned
cross-fade with planted feet locked (:mod:`fvvgraph.graph.transition`), over the blend and the
foot lock's carry-on — and a cutting player shows ``positions``.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fvvgraph.clip import Clip
from fvvgraph.errors import InputError
from fvvgraph.graph.blend import blend_poses, blend_weights
from fvvgraph.graph.model import MotionGraph
from fvvgraph.graph.roots import IDENTITY, RootTransform
from fvvgraph.graph.transition import Contacts, Shown, TransitionSequence, walk_transition
from fvvgraph.graph.walk import Walk, check_walk, walk_segments
from fvvgraph.skeleton import SkeletonLayout

__all__ = ["WalkFrames", "blend_weights", "check_clips", "load_clips", "read_clip",
           "walk_frames"]


@dataclass(frozen=True, eq=False)
class WalkFrames:
    """Per output frame of a walk (N frames, J joints).

    Attributes
    ----------
    clip : (N,) int
        Index into ``graph.clips``.
    frame : (N,) int
        Frame of that clip.
    step : (N,) int
        Index into ``walk.nodes``.
    positions : (N, J, 3) float, metres
        World positions (the clip's frame moved by ``transform``).
    transform : (N, 3) float
        Accumulated root transform ``(yaw radians, x metres, z metres)``.
    blend_weight : (N,) float in [0, 1)
        Weight of the outgoing clip inside a blend window after a cut; 0 elsewhere.
    blend_positions : (N, J, 3) float, metres
        World positions the outgoing clip would have shown; NaN where ``blend_weight`` is 0.
    fps : float
        Frame rate of the walk (its first clip's).
    layout : SkeletonLayout or None
        Joint layout of the clips (root-aligned blending needs it; None mixes joint by joint).
    shown : (N, J, 3) float, metres, or None
        What a blending player shows (:meth:`blended`); None: mixed from the blend columns.
    span_step : (N,) int or None
        For frames a transition changes (its blend and foot lock), the index into
        ``walk.nodes`` of the node it cut to; -1 elsewhere.
    span_index : (N,) int or None
        Frames since that cut (0 at the first frame of the target); -1 elsewhere.
    span_chained : (N,) bool or None
        Whether that cut came while an earlier transition's frames were still on show (the
        walk then blends from what it showed, so its frames differ from the edge's own).
    """

    clip: np.ndarray
    frame: np.ndarray
    step: np.ndarray
    positions: np.ndarray
    transform: np.ndarray
    blend_weight: np.ndarray
    blend_positions: np.ndarray
    fps: float
    layout: SkeletonLayout | None = None
    shown: np.ndarray | None = None
    span_step: np.ndarray | None = None
    span_index: np.ndarray | None = None
    span_chained: np.ndarray | None = None

    def __len__(self) -> int:
        return int(self.frame.shape[0])

    def blended(self) -> np.ndarray:
        """``(N, J, 3)``: what a blending player shows — ``shown`` when the walk was played with
        its clips' layout (root-aligned blends, feet locked: :mod:`fvvgraph.graph.transition`),
        else cross-faded joint by joint inside blend windows (a joint missing in either clip
        keeps the walk's own position)."""
        if self.shown is not None:
            return self.shown.copy()
        out = self.positions.copy()
        inside = self.blend_weight > 0
        if not inside.any():
            return out
        if self.layout is None:
            w = self.blend_weight[inside, None, None]
            mixed = (1.0 - w) * self.positions[inside] + w * self.blend_positions[inside]
            out[inside] = np.where(np.isnan(self.blend_positions[inside]),
                                   self.positions[inside], mixed)
        else:
            out[inside] = blend_poses(self.positions[inside], self.blend_positions[inside],
                                      self.blend_weight[inside], self.layout)
        return out


def check_clips(graph: MotionGraph, clips: Mapping[str, Clip] | Sequence[Clip],
                names: Iterable[str]) -> dict[str, Clip]:
    """Clips by name for ``names``, checked against the graph's clip table (frames, joints)."""
    table = dict(clips) if isinstance(clips, Mapping) else {c.name: c for c in clips}
    out: dict[str, Clip] = {}
    joints = None
    for name in dict.fromkeys(names):
        info = graph.clip(name)
        if name not in table:
            raise InputError(f"clips: clip {name!r} is used by the graph but was not given")
        clip = table[name]
        if clip.n_frames != info.frames:
            raise InputError(f"clip '{name}': has {clip.n_frames} frames but the graph says "
                             f"{info.frames}")
        if joints is not None and clip.n_joints != joints:
            raise InputError(
                f"clip '{name}': has {clip.n_joints} joints, other clips have {joints}")
        joints = clip.n_joints
        out[name] = clip
    return out


def load_clips(graph: MotionGraph, names: Iterable[str] | None = None, *,
               units: str | None = None) -> dict[str, Clip]:
    """Read the clips the graph uses (``.npz``; ``.bvh``/``.trc`` through the detector's reader).

    ``names`` defaults to every clip with a node in the graph. A ``.bvh`` or ``.trc`` file is
    read in ``units`` if given, else in the unit the graph records for it (``'auto'`` if none).
    """
    if names is None:
        names = dict.fromkeys(d for _, d in graph.nx.nodes(data="clip"))
    out = {}
    for name in names:
        info = graph.clip(name)
        if not info.path:
            raise InputError(f"clip '{name}': the graph does not say where its file is")
        out[name] = read_clip(info.path, name, units=units or info.units or "auto")
    return out


def read_clip(path: str | os.PathLike[str], name: str | None = None, *,
              units: str = "auto") -> Clip:
    """Read one clip file (``.npz``, ``.bvh`` or ``.trc``: :mod:`fvvgraph.io`; a ``.bvh`` or
    ``.trc`` in ``units``, see :func:`fvvgraph.io.read_bvh`), renamed to ``name`` if given."""
    from fvvgraph.clip import load_clip
    from fvvgraph.io.mocap import read_clip_file

    path = Path(path)
    clip = (load_clip(path) if path.suffix.lower() == ".npz"
            else read_clip_file(os.fspath(path), units=units))
    if name is not None and clip.name != name:
        clip = clip.with_(name=name)
    return clip


def walk_frames(graph: MotionGraph, walk: Walk, clips: Mapping[str, Clip] | Sequence[Clip], *,
                start: RootTransform = IDENTITY) -> WalkFrames:
    """Play ``walk`` into per-frame world positions (see the module docstring).

    Parameters
    ----------
    graph : MotionGraph
    walk : Walk
        Checked against the graph (:class:`GraphError` names a missing node or edge).
    clips : mapping of name to Clip, or sequence of Clip
        The clips' positions (e.g. :func:`load_clips`); frames and joints must match the graph.
    start : RootTransform
        Where the first clip is put (identity: where it was captured).
    """
    check_walk(graph, walk)
    segments = walk_segments(graph, walk)
    given = dict(clips) if isinstance(clips, Mapping) else {c.name: c for c in clips}
    table = check_clips(graph, given, (s[0] for s in segments))
    # The clips a transition plays on into (by continuations), where given, for the foot lock.
    table.update(check_clips(graph, given, (c for _, c in graph.nx.nodes(data="clip")
                                            if c in given and c not in table)))
    n = sum(stop - st for _, st, stop in segments)
    first = table[segments[0][0]]
    n_joints = first.n_joints
    clip_idx = np.empty(n, dtype=np.int64)
    frame = np.empty(n, dtype=np.int64)
    step = np.empty(n, dtype=np.int64)
    positions = np.empty((n, n_joints, 3))
    transform = np.empty((n, 3))
    weight = np.zeros(n)
    blend_pos = np.full((n, n_joints, 3), np.nan)
    span_step = np.full(n, -1, dtype=np.int64)
    span_index = np.full(n, -1, dtype=np.int64)
    span_chained = np.zeros(n, dtype=bool)
    world = start
    # Active blend: (source clip, next source frame, source placement, weights left)
    blend: tuple[Clip, int, RootTransform, np.ndarray] | None = None
    cuts: list[tuple[int, int, RootTransform]] = []  # (walk frame, step, source placement)
    t = 0
    for k, (name, st, sp) in enumerate(segments):
        clip = table[name]
        if k > 0:
            edge = graph.edge(walk.nodes[k - 1], walk.nodes[k])
            if edge.is_transition:
                prev_name = segments[k - 1][0]
                blend = (table[prev_name], graph.nx.nodes[walk.nodes[k - 1]]["stop"], world,
                         blend_weights(edge.blend)) if edge.blend > 0 else None
                cuts.append((t, k, world))
                world = world.compose(RootTransform(edge.yaw, *edge.offset))
        m = sp - st
        sl = slice(t, t + m)
        clip_idx[sl] = graph.clip_index(name)
        frame[sl] = np.arange(st, sp)
        step[sl] = k
        positions[sl] = world.apply(clip.positions[st:sp])
        transform[sl] = world.as_tuple()
        if blend is not None:
            src, src_next, src_world, w = blend
            b = min(len(w), m)
            # Hold the source's last frame should a hand-edited blend run past its end.
            src_frames = np.minimum(np.arange(src_next, src_next + b), src.n_frames - 1)
            blend_pos[t:t + b] = src_world.apply(src.positions[src_frames])
            weight[t:t + b] = w[:b]
            blend = (src, src_next + b, src_world, w[b:]) if b < len(w) else None
        t += m
    shown = positions.copy()
    if first.layout is not None:
        contacts = Contacts(table)
        active: tuple[int, TransitionSequence] | None = None
        for t, k, src_world in cuts:
            before: Shown | None = None
            if active is not None and t - 1 < active[0] + active[1].frames:
                t0, seq = active  # seq.poses[1 + m] is the walk's frame t0 + m
                before = Shown(seq.poses[t - t0:], seq.planted[t - t0:])
            seq = walk_transition(graph, walk.nodes[k - 1], walk.nodes[k], table,
                                  world=src_world, contacts=contacts, shown=before)
            m = min(seq.frames, n - t)
            shown[t:t + m] = seq.shown[:m]
            span_step[t:t + m] = k
            span_index[t:t + m] = np.arange(m)
            span_chained[t:t + m] = before is not None
            active = (t, seq)
    return WalkFrames(clip_idx, frame, step, positions, transform, weight, blend_pos, first.fps,
                      first.layout, shown if first.layout is not None else None, span_step,
                      span_index, span_chained)
