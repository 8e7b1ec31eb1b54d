"""Build a motion graph from match points (Kovar, Gleicher & Pighin 2002, adapted to skeletons).

A match ``(a, i, b, j)`` says clip ``a``'s frame ``i`` looks like clip ``b``'s frame ``j`` once
``b`` is moved by the floor transform ``T`` (``T(b[j]) ≈ a[i]``, see ``docs/formats.md``). It gives
two transitions, played as cuts to the frame *after* the matched pose:

* ``a → b``: play ``a`` up to frame ``i``, continue with ``b[j + 1]``, carried by ``T``;
* ``b → a``: play ``b`` up to frame ``j``, continue with ``a[i + 1]``, carried by ``T⁻¹``.

Both directions cut clip ``a`` at ``i + 1`` and clip ``b`` at ``j + 1``, so each clip is split at
those frames into nodes ``[start, stop)``; consecutive nodes of a clip are joined by continuation
edges, and so are clips cut back to back from one take (``ClipInfo.take``/``take_start``). A
direction whose target frame would be past the clip's end is dropped. A clip matched with itself
gives a forward jump and a backward loop. When several matches join the same two nodes the
cheapest is kept.

:func:`build_graph`, what ``fvvgraph build`` runs, adds what a designer needs on top of that
split (:func:`build_graph_arrays` is the split alone):

* **the cut check** — every match point measured on the clips (the target's first pose against
  the pose the source would have played next, with the one floor transform of the edge:
  :func:`~fvvgraph.graph.cuts.match_jumps`), those jumping more than ``max_jump_mm`` dropped;
* **no node shorter than** ``min_node_seconds`` — cuts closer are merged, lowest jump first, a
  moved cut fitted and measured again (:func:`~fvvgraph.graph.cutpoints.merge_cuts_measured`);
* after pruning, the takes and labels the check left out, each with the best cut that would
  have joined it (``parameters["build"]["left_out"]``, :func:`left_out`).
"""

from __future__ import annotations

import dataclasses
import logging
import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, fields
from typing import Any

import networkx as nx
import numpy as np

from fvvgraph.canonical_math import cos_sin
from fvvgraph.errors import InputError
from fvvgraph.graph._matches import MatchTable
from fvvgraph.graph.model import CONTINUATION, TRANSITION, ClipInfo, MotionGraph, node_id

__all__ = ["DEFAULT_BLEND_SECONDS", "DEFAULT_MAX_JUMP_MM", "DEFAULT_MIN_NODE_SECONDS",
           "BuildSettings", "build_graph", "build_graph_arrays", "build_graph_table", "left_out",
           "take_neighbours"]

log = logging.getLogger(__name__)

#: Cross-fade after a cut, seconds (Kovar et al. blend over about a third of a second; FVV meshes
#: of the paper were cut without blending, so players may ignore it).
DEFAULT_BLEND_SECONDS = 0.3
#: Shortest node, seconds: about a blend, so a blend never runs into the next cut and a walk
#: shows each piece of motion long enough to read (:mod:`fvvgraph.graph.cutpoints`).
DEFAULT_MIN_NODE_SECONDS = 0.3
#: The cut check: no transition whose jump at the cut (:mod:`fvvgraph.graph.cuts`, the target's
#: first pose against the pose the source would have played next, with the edge's one floor
#: transform) exceeds this, millimetres per joint over the joints the detector scored (the
#: preset's ``joints``: the layout's, or the canonical body joints of the ``body`` preset, the
#: same cut on every skeleton). The paper's score aligns every frame pair on its own, so it
#: cannot see two clips whose roots move apart (a forward step matching a backward one); on the
#: two real takes, match points scoring under 25 mm per joint still jump up to 58 mm at the
#: cut. Kept at or below 30 mm: the cuts' median is 22 mm, below the natural frame-to-frame
#: motion of walking (about 17-24 mm per joint per frame).
DEFAULT_MAX_JUMP_MM = 30.0


def take_neighbours(clips: Sequence[ClipInfo]) -> list[tuple[int, int]]:
    """Clip index pairs ``(p, q)`` where ``q`` starts in the same take right where ``p`` ends."""
    starts = {(c.take, c.take_start): k for k, c in enumerate(clips) if c.take}
    return [(k, starts[(c.take, c.take_start + c.frames)]) for k, c in enumerate(clips)
            if c.take and (c.take, c.take_start + c.frames) in starts]


@dataclass(frozen=True)
class BuildSettings:
    """How a motion graph is built from match points (checked once, here).

    Parameters
    ----------
    max_cost : float or None, metres
        Drop matches scoring above this (None keeps every match given).
    blend_seconds : float, seconds
        Cross-fade after each cut, capped by the source frames left after the cut.
    min_node_seconds : float, seconds
        No node shorter than this (rounded to each clip's frames): match points that would cut a
        clip closer are merged, cheapest first (:func:`~fvvgraph.graph.cutpoints.merge_cuts`);
        0 keeps every match point.
    max_jump_mm : float or None, millimetres per joint
        The cut check: drop match points jumping more at the cut (None: no check).
    """

    max_cost: float | None = None
    blend_seconds: float = DEFAULT_BLEND_SECONDS
    min_node_seconds: float = 0.0
    max_jump_mm: float | None = None

    def __post_init__(self) -> None:
        if not np.isfinite(self.blend_seconds) or self.blend_seconds < 0:
            raise InputError(
                f"blend_seconds must be a non-negative number, got {self.blend_seconds!r}")
        if not np.isfinite(self.min_node_seconds) or self.min_node_seconds < 0:
            raise InputError(
                f"min_node_seconds must be a non-negative number, got {self.min_node_seconds!r}")
        if self.max_cost is not None and not (np.isfinite(self.max_cost) and self.max_cost >= 0):
            raise InputError(
                f"max_cost must be a non-negative number of metres, got {self.max_cost!r}")
        if self.max_jump_mm is not None and not (np.isfinite(self.max_jump_mm)
                                                 and self.max_jump_mm > 0):
            raise InputError(f"max_jump_mm must be a positive number of millimetres per joint, "
                             f"got {self.max_jump_mm!r}")


def build_graph_arrays(
    clips: Sequence[ClipInfo], a: Any, i: Any, b: Any, j: Any, score: Any, yaw: Any,
    offset_x: Any, offset_z: Any, *, max_cost: float | None = None,
    blend_seconds: float = DEFAULT_BLEND_SECONDS, min_node_seconds: float = 0.0,
    jump_mm: Any = None,
    max_jump_mm: float | None = None, source: str = "matches",
    detector_parameters: Mapping[str, Any] | None = None,
    progress: Callable[[int], None] | None = None,
) -> MotionGraph:
    """Build the (unpruned) motion graph from match columns.

    Parameters
    ----------
    clips : sequence of ClipInfo, length C
        The clip table; match clip indices refer to it.
    a, b : (M,) int
        Clip indices of each match point.
    i, j : (M,) int, frames
        Frame of clip ``a`` and of clip ``b``; for a clip with itself ``i != j``.
    score : (M,) float, metres summed over joints
        Filtered match score (lower is better); becomes the transition's ``cost``.
    yaw : (M,) float, radians; offset_x, offset_z : (M,) float, metres
        Floor transform carrying ``b[j]`` onto ``a[i]``.
    max_cost, blend_seconds, min_node_seconds, max_jump_mm
        As :class:`BuildSettings` (``min_node_seconds`` 0 by default here: every match point
        kept; :func:`build_graph` applies :data:`DEFAULT_MIN_NODE_SECONDS`).
    jump_mm : (M,) float, millimetres per joint, optional
        Each match point's jump at the cut (:func:`~fvvgraph.graph.cuts.match_jumps`).
    source : str
        Name used in error messages (the matches file).
    detector_parameters : mapping, optional
        The detector's parameters, stored with the graph for provenance.
    progress : callable, optional
        Called with 1 after each of the 3 build stages.

    Returns
    -------
    MotionGraph
        Not pruned: run :func:`fvvgraph.graph.prune.prune_graph` next.
    """
    settings = BuildSettings(max_cost=max_cost, blend_seconds=blend_seconds,
                             min_node_seconds=min_node_seconds, max_jump_mm=max_jump_mm)
    table = MatchTable(tuple(clips), a, i, b, j, score, yaw, offset_x, offset_z,
                       parameters=dict(detector_parameters or {}), source=source)
    return build_graph_table(table, settings, jump_mm=jump_mm, progress=progress)


def build_graph_table(table: MatchTable, settings: BuildSettings | None = None, *,
                      jump_mm: Any = None,
                      progress: Callable[[int], None] | None = None) -> MotionGraph:
    """:func:`build_graph_arrays` of a :class:`~fvvgraph.graph._matches.MatchTable`.

    ``jump_mm (M,)``: each match point's jump at the cut, needed by ``settings.max_jump_mm``.
    """
    settings = settings or BuildSettings()
    if not table.clips:
        raise InputError(f"{table.source}: 'clips' is empty; a graph needs at least one clip")
    table = table.checked()
    m = len(table)
    keep = (np.ones(m, dtype=bool) if settings.max_cost is None
            else table.score <= settings.max_cost)
    if settings.max_jump_mm is not None:
        if jump_mm is None:
            raise InputError("max_jump_mm needs each match point's jump_mm (measured on the "
                             "clips); pass max_jump_mm=None to build without the cut check")
        jumps = np.asarray(jump_mm, dtype=np.float64)
        if jumps.shape != (m,):
            raise InputError(f"jump_mm must have one entry per match point ({m}), got shape "
                             f"{jumps.shape}")
        keep &= jumps <= settings.max_jump_mm  # NaN (no joint to compare) fails the check
    checked = int(keep.sum())
    table = table.select(keep)
    from fvvgraph.graph.cutpoints import merge_cuts

    frames = np.array([c.frames for c in table.clips], dtype=np.int64)
    fps = np.array([c.fps for c in table.clips])
    min_frames = np.round(settings.min_node_seconds * fps).astype(np.int64)
    merged = merge_cuts(frames, table.a, table.i, table.b, table.j, table.score, min_frames)
    table = table.select(merged)
    edges = _Edges.both_directions(table, frames)
    if progress:
        progress(1)
    nodes = _Nodes.cut(frames, edges)
    edges = edges.between_nodes(nodes)
    if progress:
        progress(1)
    g = _assemble(table.clips, frames, nodes, edges, settings.blend_seconds, fps)
    if progress:
        progress(1)
    parameters: dict[str, Any] = {
        "build": {"source": os.path.basename(table.source), "max_cost": settings.max_cost,
                  "blend_seconds": float(settings.blend_seconds),
                  "min_node_seconds": float(settings.min_node_seconds),
                  "max_jump_mm": (None if settings.max_jump_mm is None
                                  else float(settings.max_jump_mm)),
                  "matches": int(m), "matches_checked": checked,
                  "matches_used": int(merged.sum()),
                  "cut": "plays source frame i, then target j+1"},
    }
    if table.parameters:
        parameters["detector"] = dict(table.parameters)
    log.debug("built %d nodes, %d edges from %d matches", g.number_of_nodes(),
              g.number_of_edges(), m)
    return MotionGraph(g, table.clips, parameters)


@dataclass(frozen=True, eq=False)
class _Edges:
    """Directed transitions as columns: play ``src_clip`` up to ``src_end``, continue with
    ``dst_clip`` from ``dst_start``, the target moved by ``(yaw, ox, oz)``."""

    src_clip: np.ndarray
    src_end: np.ndarray
    dst_clip: np.ndarray
    dst_start: np.ndarray
    cost: np.ndarray
    yaw: np.ndarray
    ox: np.ndarray
    oz: np.ndarray
    u: np.ndarray | None = None  # source node index, once cut into nodes
    v: np.ndarray | None = None  # target node index

    def select(self, keep: np.ndarray) -> _Edges:
        picked: dict[str, Any] = {f.name: getattr(self, f.name) for f in fields(self)}
        out: dict[str, Any] = {k: None if v is None else v[keep] for k, v in picked.items()}
        return _Edges(**out)

    @classmethod
    def both_directions(cls, table: MatchTable, frames: np.ndarray) -> _Edges:
        """Both directions of every match: forward carries b onto a with T, reverse with T⁻¹
        (in canonical arithmetic: graph.json must not depend on the CPU's cos and sin
        kernels); a direction whose target frame is past its clip's end is dropped."""
        a, i, b, j = table.a, table.i, table.b, table.j
        ox, oz = table.offset_x, table.offset_z
        c, s = cos_sin(table.yaw)
        edges = cls(
            src_clip=np.concatenate([a, b]), src_end=np.concatenate([i + 1, j + 1]),
            dst_clip=np.concatenate([b, a]), dst_start=np.concatenate([j + 1, i + 1]),
            cost=np.concatenate([table.score, table.score]),
            yaw=np.concatenate([table.yaw, -table.yaw]),
            ox=np.concatenate([ox, -(c * ox - s * oz)]),
            oz=np.concatenate([oz, -(s * ox + c * oz)]))
        return edges.select(edges.dst_start < frames[edges.dst_clip])

    def between_nodes(self, nodes: _Nodes) -> _Edges:
        """The edges as node pairs, one per pair: the cheapest match wins (ties: the first in
        match order)."""
        u = np.searchsorted(nodes.stops_k, nodes.base[self.src_clip] + self.src_end)
        v = np.searchsorted(nodes.starts_k, nodes.base[self.dst_clip] + self.dst_start)
        order = np.lexsort((np.arange(len(u)), self.cost, v, u))
        u, v = u[order], v[order]
        first = np.ones(len(u), dtype=bool)
        first[1:] = (u[1:] != u[:-1]) | (v[1:] != v[:-1])
        picked = self.select(order[first])
        return dataclasses.replace(picked, u=u[first], v=v[first])


@dataclass(frozen=True, eq=False)
class _Nodes:
    """Nodes ``[start, stop)`` of the clips, cut at every transition's source end and target
    start; cut points are keys ``base[clip] + frame`` so one sorted array holds every clip."""

    base: np.ndarray     # (C,) key of each clip's frame 0
    ends: np.ndarray     # (C,) key of each clip's end
    starts_k: np.ndarray
    stops_k: np.ndarray
    clip: np.ndarray
    start: np.ndarray
    stop: np.ndarray

    @classmethod
    def cut(cls, frames: np.ndarray, edges: _Edges) -> _Nodes:
        base = np.concatenate([[0], np.cumsum(frames + 1)[:-1]])
        ends = base + frames
        keys = np.unique(np.concatenate([base, ends, base[edges.src_clip] + edges.src_end,
                                         base[edges.dst_clip] + edges.dst_start]))
        is_end = np.isin(keys, ends)
        starts_k = keys[:-1][~is_end[:-1]]
        stops_k = keys[1:][~is_end[:-1]]
        clip = np.searchsorted(base, starts_k, side="right") - 1
        return cls(base, ends, starts_k, stops_k, clip, starts_k - base[clip],
                   stops_k - base[clip])


def _assemble(clips: Sequence[ClipInfo], frames: np.ndarray, nodes: _Nodes, edges: _Edges,
              blend_seconds: float, fps: np.ndarray) -> nx.DiGraph:
    """The networkx graph: nodes, continuations (within a clip, and between clips cut back to
    back from one take) and transitions, added in a fixed order."""
    assert edges.u is not None and edges.v is not None
    src_c, src_e = edges.src_clip, edges.src_end
    blend = np.minimum(np.round(blend_seconds * fps[src_c]).astype(np.int64),
                       frames[src_c] - src_e)
    joints = np.array([cl.joints for cl in clips], dtype=np.float64)
    per_joint = np.where(joints[src_c] > 0,
                         edges.cost / np.maximum(joints[src_c], 1) * 1000.0, np.nan)
    g = nx.DiGraph()
    names = [cl.name for cl in clips]
    node_clip, node_start, node_stop = nodes.clip, nodes.start, nodes.stop
    ids = [node_id(names[cl], st, sp) for cl, st, sp in
           zip(node_clip.tolist(), node_start.tolist(), node_stop.tolist(), strict=True)]
    g.add_nodes_from(
        (nid, {"clip": names[cl], "start": st, "stop": sp, "labels": clips[cl].labels})
        for nid, cl, st, sp in zip(ids, node_clip.tolist(), node_start.tolist(),
                                   node_stop.tolist(), strict=True))
    cont = np.flatnonzero(node_stop[:-1] < frames[node_clip[:-1]])
    # Clips cut from one take back to back also continue into each other (same coordinates).
    take_u, take_v = [], []
    for p, q in take_neighbours(clips):
        take_u.append(np.searchsorted(nodes.stops_k, nodes.ends[p]))
        take_v.append(np.searchsorted(nodes.starts_k, nodes.base[q]))
    all_u = np.concatenate([cont, np.array(take_u, dtype=np.int64), edges.u])
    all_v = np.concatenate([cont + 1, np.array(take_v, dtype=np.int64), edges.v])
    n_cont = len(cont) + len(take_u)
    for k in np.lexsort((all_v, all_u)).tolist():
        if k < n_cont:
            g.add_edge(ids[all_u[k]], ids[all_v[k]], kind=CONTINUATION, cost=0.0,
                       cost_per_joint_mm=0.0, yaw=0.0, offset=(0.0, 0.0), blend=0)
        else:
            t = k - n_cont
            pj = float(per_joint[t])
            g.add_edge(ids[all_u[k]], ids[all_v[k]], kind=TRANSITION, cost=float(edges.cost[t]),
                       cost_per_joint_mm=None if np.isnan(pj) else pj, yaw=float(edges.yaw[t]),
                       offset=(float(edges.ox[t]), float(edges.oz[t])), blend=int(blend[t]))
    return g


def build_graph(
    matches: str | os.PathLike[str] | Any, *, labels: Any = None, prune: str | None = "largest",
    required_labels: Sequence[str] | None = None, max_cost: float | None = None,
    blend_seconds: float = DEFAULT_BLEND_SECONDS,
    min_node_seconds: float = DEFAULT_MIN_NODE_SECONDS,
    max_jump_mm: float | None = DEFAULT_MAX_JUMP_MM, clips: Any = None,
    progress: Callable[[int], None] | None = None,
) -> MotionGraph:
    """Read match points and build (and by default prune) the motion graph.

    Parameters
    ----------
    matches : path, MatchSet or MatchTable
        ``matches.json`` (format ``fvvgraph.matches`` v1), the detector's ``MatchSet``, or a
        :class:`~fvvgraph.graph._matches.MatchTable`.
    labels : path, LabelTable, mapping or None
        A ``labels.toml`` (see ``docs/formats.md``) or ``{clip name: [labels]}`` overriding the
        labels the matches file gives; clips left without labels take their name's label.
    prune : {'largest', 'labels', None}
        Pruning mode of :func:`~fvvgraph.graph.prune.prune_graph` (None: keep everything).
    required_labels : sequence of str, optional
        Labels the ``'labels'`` mode must keep (default: all).
    max_cost, blend_seconds, min_node_seconds, max_jump_mm, progress
        As for :func:`build_graph_arrays`; the cut check's jumps are measured on the clips.
    clips : mapping of name to Clip, or sequence of Clip, optional
        The clips, for the cut check; default: read from the paths the matches give (a clip
        that cannot be read raises :class:`InputError`; ``max_jump_mm=None`` skips the check).
    """
    from fvvgraph.graph._labels import apply_labels
    from fvvgraph.graph._matches import matchset_table, read_matches_table
    from fvvgraph.graph.prune import prune_graph

    if isinstance(matches, MatchTable):
        table = matches
    elif isinstance(matches, str | os.PathLike):
        table = read_matches_table(matches)
    else:
        table = matchset_table(matches)
    table = dataclasses.replace(table, clips=tuple(apply_labels(table.clips, labels)))
    settings = BuildSettings(max_cost=max_cost, blend_seconds=blend_seconds,
                             min_node_seconds=min_node_seconds, max_jump_mm=max_jump_mm)
    if max_jump_mm is None:
        graph = build_graph_table(table, settings, progress=progress)
    else:
        graph, measured = _build_checked(table, clips, settings, progress)
    if prune is None:
        return graph
    pruned = prune_graph(graph, prune, labels=required_labels)
    if max_jump_mm is not None:
        pruned.parameters["build"]["left_out"] = left_out(pruned, *measured)
    return pruned


def left_out(graph: MotionGraph, a: np.ndarray, i: np.ndarray, b: np.ndarray, j: np.ndarray,
             jump_mm: np.ndarray) -> list[dict[str, Any]]:
    """Takes and labels of the clip table with no frame in ``graph``, each with the best match
    point (lowest jump at the cut) that would have joined it to the frames the graph keeps.

    Parameters
    ----------
    graph : MotionGraph
        Built and pruned.
    a, i, b, j : (M,) int
        Every match point measured (clip indices into ``graph.clips`` and frames).
    jump_mm : (M,) float, millimetres per joint

    Returns
    -------
    list of dict
        ``{"kind": "take"|"label", "name", "frames", "best": {"clip_a", "frame_a", "clip_b",
        "frame_b", "jump_mm"} or None}``, takes first, by name.
    """
    clips = graph.clips
    kept_ranges: dict[int, list[tuple[int, int]]] = {}
    for _, d in graph.nx.nodes(data=True):
        kept_ranges.setdefault(graph.clip_index(d["clip"]), []).append(
            (int(d["start"]), int(d["stop"])))
    # Nodes as keys clip * span + frame, sorted: a frame is kept when the last node starting
    # at or before it has not stopped yet (nodes of a clip do not overlap).
    span = max((c.frames for c in clips), default=0) + 1
    ranges = sorted((c * span + st, c * span + sp) for c, rs in kept_ranges.items()
                    for st, sp in rs)
    starts = np.array([r[0] for r in ranges], dtype=np.int64)
    stops = np.array([r[1] for r in ranges], dtype=np.int64)

    def kept(clip: np.ndarray, frame: np.ndarray) -> np.ndarray:
        key = np.asarray(clip, dtype=np.int64) * span + np.asarray(frame, dtype=np.int64)
        at = np.searchsorted(starts, key, side="right") - 1
        return np.asarray((at >= 0) & (key < stops[np.maximum(at, 0)])) if starts.size \
            else np.zeros(key.shape[0], dtype=bool)

    in_a, in_b = kept(a, i), kept(b, j)
    groups: dict[tuple[str, str], set[int]] = {}
    for k, c in enumerate(clips):
        groups.setdefault(("take", c.take_name), set()).add(k)
        for lab in c.labels:
            groups.setdefault(("label", lab), set()).add(k)
    out = []
    for (kind, name), members in sorted(groups.items()):
        if any(k in kept_ranges for k in members):
            continue
        idx = np.array(sorted(members))
        # one end in the group, the other on frames the graph keeps
        joins = (np.isin(a, idx) & in_b) | (np.isin(b, idx) & in_a)
        cand = np.flatnonzero(joins & np.isfinite(jump_mm))
        best = None
        if cand.size:
            k = int(cand[np.lexsort((j[cand], i[cand], b[cand], a[cand], jump_mm[cand]))[0]])
            best = {"clip_a": clips[a[k]].name, "frame_a": int(i[k]),
                    "clip_b": clips[b[k]].name, "frame_b": int(j[k]),
                    "jump_mm": round(float(jump_mm[k]), 2)}
        out.append({"kind": kind, "name": name,
                    "frames": int(sum(clips[k].frames for k in members)), "best": best})
    return out


def _build_checked(table: MatchTable, clips: Any, settings: BuildSettings,
                   progress: Callable[[int], None] | None,
                   ) -> tuple[MotionGraph, tuple[np.ndarray, ...]]:
    """The build with the cut check: every match point measured on the clips, cuts merged with
    moved ones measured again (:func:`~fvvgraph.graph.cutpoints.merge_cuts_measured`). Also
    returns every match point as measured, ``(a, i, b, j, jump_mm)``, for :func:`left_out`."""
    from fvvgraph.graph.cutpoints import merge_cuts_measured
    from fvvgraph.graph.cuts import cut_positions, library_jumps

    assert settings.max_jump_mm is not None
    clip_list = _clips_of(table.clips, table, clips)
    # Measured (and moved match points fitted again) on the joints the detector scored.
    measured_on, joints = cut_positions(clip_list, str(table.parameters.get("joints", "layout")))
    # Checked before the clips are indexed with them.
    checked = table.checked()
    m = len(checked)
    if settings.max_cost is not None:
        checked = checked.select(checked.score <= settings.max_cost)
    a, b = checked.a, checked.b
    remeasure = _Remeasure(measured_on, [c.fps for c in table.clips], a, b,
                           floor=str(table.parameters.get("alignment", "centroid")) == "floor")
    jumps = library_jumps(remeasure.frames, remeasure.start, remeasure.count, a, checked.i, b,
                          checked.j, checked.yaw, checked.offset_x, checked.offset_z,
                          lead=remeasure.lead)
    frames = np.array([c.frames for c in table.clips], dtype=np.int64)
    fps = np.array([c.fps for c in table.clips])
    min_frames = np.round(settings.min_node_seconds * fps).astype(np.int64)
    keep, new_i, new_j, moved = merge_cuts_measured(
        frames, a, checked.i, b, checked.j, jumps, min_frames, settings.max_jump_mm, remeasure,
        prefetch=remeasure.prefetch)
    measured = (a.copy(), checked.i.copy(), b.copy(), checked.j.copy(), jumps.copy())
    yaw, ox, oz = checked.yaw.copy(), checked.offset_x.copy(), checked.offset_z.copy()
    for k, (y, x, z) in moved.items():
        yaw[k], ox[k], oz[k] = y, x, z
        jumps[k] = remeasure(k, int(new_i[k]), int(new_j[k]))[0]
    merged = checked.with_columns(i=new_i, j=new_j, yaw=yaw, offset_x=ox,
                                  offset_z=oz).select(keep)
    graph = build_graph_table(
        merged, dataclasses.replace(settings, max_cost=None, min_node_seconds=0.0),
        jump_mm=jumps[keep], progress=progress)
    graph.parameters["build"].update(
        cut_joints=joints,
        max_cost=settings.max_cost, min_node_seconds=float(settings.min_node_seconds),
        matches=int(m), matches_passing=int(np.sum(jumps <= settings.max_jump_mm)),
        matches_used=int(keep.sum()), matches_moved=len(moved))
    return graph, measured


class _Remeasure:
    """A moved match point's floor transform fitted again and its jump at the cut,
    ``(k, i', j') -> (jump_mm, yaw, offset_x, offset_z)``, canonically (the refitted transform
    is written to graph.json), remembered by the frames it joins (many match points of one dip
    move onto the same kept cut); :meth:`prefetch` measures many at once (each value
    elementwise, so the bits one call gives).

    ``measured`` are the clips' positions on the joints jumps are measured (and transforms
    fitted) on, each ``(F_c, J, 3)``, metres; ``fps`` their frame rates (the jump's lead).
    """

    def __init__(self, measured: Sequence[np.ndarray], fps: Sequence[float], a: np.ndarray,
                 b: np.ndarray, *, floor: bool) -> None:
        from fvvgraph.graph.cuts import lead_frames

        self.frames = np.concatenate([np.asarray(p, dtype=np.float64) for p in measured])
        self.lead = np.array([lead_frames(f) for f in fps], dtype=np.int64)
        self.count = np.array([len(p) for p in measured], dtype=np.int64)
        self.start = np.concatenate([[0], np.cumsum(self.count)[:-1]]).astype(np.int64)
        self.a, self.b, self.floor = a, b, floor
        self.known: dict[tuple[int, int, int, int], tuple[float, float, float, float]] = {}

    def _key(self, k: int, i2: int, j2: int) -> tuple[int, int, int, int]:
        return int(self.a[k]), int(i2), int(self.b[k]), int(j2)

    def prefetch(self, asked: list[tuple[int, int, int]]) -> None:
        from fvvgraph.detector.matching.canonical import canonical_transforms
        from fvvgraph.graph.cuts import library_jumps

        todo = [key for key in dict.fromkeys(self._key(*x) for x in asked)
                if key not in self.known]
        if not todo:
            return
        ca, i2, cb, j2 = (np.array(col, dtype=np.int64) for col in zip(*todo, strict=True))
        yaw, offset = canonical_transforms(self.frames, self.frames, self.start[ca] + i2,
                                           self.start[cb] + j2, floor=self.floor)
        jumps = library_jumps(self.frames, self.start, self.count, ca, i2, cb, j2, yaw,
                              offset[:, 0], offset[:, 2], lead=self.lead)
        for key, jump, y, ox, oz in zip(todo, jumps.tolist(), yaw.tolist(),
                                        offset[:, 0].tolist(), offset[:, 2].tolist(),
                                        strict=True):
            self.known[key] = (jump, y, ox, oz)

    def __call__(self, k: int, i2: int, j2: int) -> tuple[float, float, float, float]:
        key = self._key(k, i2, j2)
        if key not in self.known:
            self.prefetch([(k, i2, j2)])
        return self.known[key]


def _clips_of(infos: Sequence[ClipInfo], table: Any, clips: Any) -> list[Any]:
    """Each clip of the table, from ``clips`` or the clips' files, its frames checked."""
    given = {} if clips is None else (dict(clips) if isinstance(clips, Mapping)
                                      else {c.name: c for c in clips})
    out = []
    for info in infos:
        clip = given.get(info.name)
        if clip is None:
            clip = _read_clip(info, table.source)
        if clip.n_frames != info.frames:
            raise InputError(f"clip '{info.name}': has {clip.n_frames} frames but "
                             f"{table.source} says {info.frames}")
        out.append(clip)
    return out


def _read_clip(info: ClipInfo, source: str) -> Any:
    from fvvgraph.graph.frames import read_clip

    if not info.path:
        raise InputError(f"{source}: clip '{info.name}' has no path; the cut check measures "
                         "each transition on the clips (build with max_jump_mm=None, "
                         "--max-jump none, to skip it)")
    return read_clip(info.path, info.name, units=info.units or "auto")
