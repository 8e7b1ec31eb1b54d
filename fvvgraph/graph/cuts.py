"""Every transition measured at the cut, from the clips themselves (not the detector's score).

For a transition ``u → v`` (source clip ``A``, last frame played ``i = u.stop - 1``; target clip
``B``, first frame played ``j + 1 = v.start``; floor transform ``T`` of the edge; blend ``n``
frames):

``jump_mm``
    Mean joint distance, millimetres, between the pose the source would have played
    :data:`CUT_LEAD_SECONDS` after its last frame, ``A[i + k]``, and the target's pose at that
    time moved by the edge's transform, ``T(B[j + k])`` (``k`` that lead in frames: 1 at 30 fps,
    4 at 120 fps, so that one limit is the same cut at every frame rate): the pop a hard cut
    shows, and what a blend has to hide.
``velocity_jump``
    Mean joint distance between the two velocities at the cut over that lead,
    ``(A[i + k] - A[i]) / (k / fps)`` and ``R_T (B[j + k] - B[j]) / (k / fps)``, in metres per
    second: what makes a blend look like a push.
``added_acceleration``
    Peak over the blend of the mean joint acceleration of what is played (``A[i - 1]``, ``A[i]``,
    the ``n`` blended frames, then the target) minus the same peak of the source clip played on,
    metres per second squared: how hard the blend yanks the body.
``sliding_cm``
    Foot sliding over the transition as shown, centimetres: a foot joint is *planted* in a clip
    frame when it is within ``CONTACT_HEIGHT`` of that clip's floor (the lowest 2 % of its
    heights) and moves slower than ``CONTACT_SPEED`` horizontally; in the blend it is planted
    where the clips' plant flags, weighted like the poses, reach one half. The horizontal travel
    of the shown joint between consecutive planted frames, from the last source frame through
    the blend and the foot lock's carry-on to the first target frame played unchanged, is
    summed; the worst foot joint counts.

Distances (``jump_mm``, ``velocity_jump``, ``added_acceleration``) are taken on the joints the
graph's cut check used (``parameters["build"]["cut_joints"]``, the detector's: every joint of the
layout, or the canonical body joints of :func:`fvvgraph.skeleton.body_joints` — twelve limb joints
mapped from any layout, so that a limit in mm per joint is the same cut on every skeleton); foot
sliding on the foot joints.

What is measured is :func:`fvvgraph.graph.blend.transition_sequence` — root-aligned blend and foot
lock, the frames the player shows and the exports bake. Past a clip's last frame the source's
last velocity is carried on for the jump, and the last frame held in the blend.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from fvvgraph.canonical_math import cos_sin, norm3, ordered_sum
from fvvgraph.clip import Clip
from fvvgraph.errors import InputError
from fvvgraph.graph.blend import (
    CONTACT_HEIGHT,
    CONTACT_SPEED,
    FOOT_JOINTS,
    TransitionSequence,
    foot_contacts,
)
from fvvgraph.graph.model import TRANSITION, MotionGraph
from fvvgraph.graph.roots import RootTransform
from fvvgraph.graph.transition import Contacts, edge_transition
from fvvgraph.skeleton import body_joints

# Match points measured at once by library_jumps: (n, J, 3) temporaries of a few MB.
_CHUNK = 16384

#: How long after the cut its jump is measured, seconds: one frame of the paper's 30 fps, the
#: rate the 30 mm limit was judged at; at another rate the same time (:func:`lead_frames`).
CUT_LEAD_SECONDS = 1.0 / 30.0


def lead_frames(fps: float) -> int:
    """:data:`CUT_LEAD_SECONDS` in whole frames at ``fps`` (at least one)."""
    from fvvgraph.detector.presets import frames_at

    return max(1, frames_at(CUT_LEAD_SECONDS, fps))

__all__ = [
    "CONTACT_HEIGHT",
    "CONTACT_SPEED",
    "CUT_LEAD_SECONDS",
    "FOOT_JOINTS",
    "CutTable",
    "OnlyThrough",
    "cut_columns",
    "cut_jumps",
    "cut_positions",
    "cut_summary",
    "foot_contacts",
    "lead_frames",
    "library_jumps",
    "match_jump",
    "match_jumps",
    "measure_cuts",
    "reachable_only_through",
]

@dataclass(frozen=True, eq=False)
class CutTable:
    """The transitions of a graph measured at the cut (T transitions, in ``graph.nx`` order).

    Attributes
    ----------
    source, target : tuple of str, length T
        Node ids of each transition.
    blend : (T,) int, frames
    jump_mm : (T,) float, millimetres per joint
    velocity_jump : (T,) float, metres per second per joint
    added_acceleration : (T,) float, metres per second squared
    sliding_cm : (T,) float, centimetres (NaN when the layout has no foot joints)
    joints : dict or None
        The joints the distances were taken on (:func:`cut_joints`; None: no clip).
    """

    source: tuple[str, ...]
    target: tuple[str, ...]
    blend: np.ndarray
    jump_mm: np.ndarray
    velocity_jump: np.ndarray
    added_acceleration: np.ndarray
    sliding_cm: np.ndarray
    joints: dict[str, Any] | None = None

    def __len__(self) -> int:
        return len(self.source)

    def index(self) -> dict[tuple[str, str], int]:
        """``{(source, target): row}``."""
        return {e: k for k, e in enumerate(zip(self.source, self.target, strict=True))}


def _frames(positions: np.ndarray, frames: np.ndarray) -> np.ndarray:
    """``positions[frames]``, carrying the last velocity on past the end."""
    last = positions.shape[0] - 1
    inside = np.minimum(frames, last)
    out = positions[inside].copy()
    beyond = frames - inside
    if last >= 1 and beyond.any():
        step = positions[last] - positions[last - 1]
        out += beyond[:, None, None] * step
    return out


def _acc_peak(seq: np.ndarray, fps: float) -> float:
    acc = (seq[2:] - 2.0 * seq[1:-1] + seq[:-2]) * fps * fps
    norms = np.linalg.norm(acc, axis=-1)
    per_frame = np.nanmean(norms, axis=-1)
    return float(np.nanmax(per_frame)) if per_frame.size else 0.0


def _measure_one(src: Clip, i: int, dst: Clip, j1: int, transform: RootTransform,
                 seq: TransitionSequence, body: list[int]) -> tuple[float, float, float, float]:
    fps = src.fps
    lead = lead_frames(fps)
    played_src = _frames(src.positions[:, body], np.arange(i - 1, i + 2))  # A[i-1] … A[i+1]
    if i == 0:
        played_src[0] = played_src[1]
    ahead = _frames(src.positions[:, body], np.array([i, i + lead]))    # A[i], A[i+k]
    tgt = transform.apply(_frames(dst.positions[:, body],
                                  np.array([j1 - 1, j1 - 1 + lead])))   # B[j], B[j+k]
    jump = float(_mean_distance(ahead[1], tgt[1])) * 1000.0
    vel = float(_mean_distance(ahead[1] - ahead[0], tgt[1] - tgt[0])) * fps / lead
    # Played: A[i-1], then A[i], the frames the transition changes, the first one played on.
    shown = np.concatenate([played_src[:1], seq.poses[:, body]])
    natural = _frames(src.positions[:, body], np.arange(i - 1, i + seq.frames + 2))
    if i == 0:
        natural[0] = natural[1]
    added = _acc_peak(shown, fps) - _acc_peak(natural, fps)
    if not seq.planted.shape[1]:
        return jump, vel, added, float("nan")
    joints = np.array([src.layout.index(n) for n in FOOT_JOINTS if n in src.layout.joints])
    feet = seq.poses[:, joints, :]
    step = np.hypot(*(np.diff(feet[..., [0, 2]], axis=0).transpose(2, 0, 1)))
    both = seq.planted[1:] & seq.planted[:-1]  # the plant flags the lock held
    slide = np.where(both, step, 0.0).sum(axis=0)
    return jump, vel, added, float(np.max(slide)) * 100.0


def _checked(graph: MotionGraph, clips: Mapping[str, Clip] | Sequence[Clip],
             edges: Sequence[tuple[str, str]] | None
             ) -> tuple[Sequence[tuple[str, str]], Mapping[str, Clip]]:
    """The edges to measure (default: every transition) and the clips they use, checked
    against the graph's clip table."""
    from fvvgraph.graph.frames import check_clips

    if edges is None:
        edges = [(u, v) for u, v, k in graph.nx.edges(data="kind") if k == TRANSITION]
    g = graph.nx
    used = dict.fromkeys(g.nodes[n]["clip"] for e in edges for n in e)
    given = dict(clips) if isinstance(clips, Mapping) else {c.name: c for c in clips}
    # The clips the cuts play on into (by continuations), where given, are checked too.
    used.update(dict.fromkeys(c for _, c in g.nodes(data="clip") if c in given))
    return edges, check_clips(graph, given, used)


def measure_cuts(graph: MotionGraph, clips: Mapping[str, Clip] | Sequence[Clip],
                 edges: Sequence[tuple[str, str]] | None = None) -> CutTable:
    """Measure the transitions of ``graph`` (or only ``edges``) on their clips.

    Parameters
    ----------
    graph : MotionGraph
    clips : mapping of name to Clip, or sequence of Clip
        The clips the transitions use (:func:`fvvgraph.graph.frames.load_clips`); frames and
        joints must match the graph's clip table.
    edges : sequence of (source, target) node ids, optional
        Default: every transition, in ``graph.nx`` order.

    Returns
    -------
    CutTable
    """
    edges, table = _checked(graph, clips, edges)
    g = graph.nx
    contacts = Contacts(table)
    out: list[tuple[float, float, float, float]] = []
    blends = []
    layout = _layout_of(table.values())
    joints = None if layout is None else cut_joints(layout, _graph_joints(graph))
    body = [] if layout is None or joints is None else [layout.index(n) for n in joints["joints"]]
    for u, v in edges:
        edge = graph.edge(u, v)
        if not edge.is_transition:
            raise InputError(f"measure_cuts: {u!r} -> {v!r} is not a transition")
        du, dv = g.nodes[u], g.nodes[v]
        seq = edge_transition(graph, u, v, table, contacts=contacts)
        out.append(_measure_one(table[du["clip"]], int(du["stop"]) - 1, table[dv["clip"]],
                                int(dv["start"]), RootTransform(edge.yaw, *edge.offset), seq,
                                body))
        blends.append(edge.blend)
    arr = np.array(out, dtype=np.float64).reshape(-1, 4)
    return CutTable(tuple(u for u, _ in edges), tuple(v for _, v in edges),
                    np.array(blends, dtype=np.int64), arr[:, 0], arr[:, 1], arr[:, 2],
                    arr[:, 3], joints)


def _layout_of(clips: Any) -> Any:
    """The one joint layout of ``clips`` (None for no clip)."""
    found = {c.layout.joints: c.layout for c in clips}
    if len(found) > 1:
        names = sorted(layout.name for layout in found.values())
        raise InputError(f"clips: the distances of one graph are taken on one joint set; the "
                         f"clips have different layouts {names}")
    return next(iter(found.values())) if found else None


#: Valid joint sets of :func:`cut_positions` (a preset's ``joints``).
JOINT_SETS = ("layout", "body")


def cut_joints(layout: Any, joints: str) -> dict[str, Any]:
    """The record of the joints cuts are measured on: ``{"set", "joints", "complete", "note"}``
    (``graph.json``'s ``parameters["build"]["cut_joints"]``)."""
    if joints not in JOINT_SETS:
        raise InputError(f"joints: expected one of {list(JOINT_SETS)}, got {joints!r}")
    if joints == "body":
        return {"set": "body", **body_joints(layout).to_dict()}
    return {"set": "layout", "joints": list(layout.joints), "complete": False,
            "note": f"the {layout.n_joints} joints of layout '{layout.name}'"}


def cut_positions(clips: Sequence[Clip], joints: str) -> tuple[list[np.ndarray], dict[str, Any]]:
    """Each clip's positions on the joints cuts are measured on, ``(F_c, J_cut, 3)`` float64
    metres, and their record (:func:`cut_joints`; the clips share a layout).

    ``joints``: ``'layout'`` (every joint) or ``'body'`` (the canonical body joints).
    """
    layout = _layout_of(clips)
    if layout is None:
        raise InputError("clips: no clip given")
    record = cut_joints(layout, joints)
    idx = [layout.index(n) for n in record["joints"]]
    return [np.asarray(c.positions, dtype=np.float64)[:, idx] for c in clips], record


def _graph_joints(graph: MotionGraph) -> str:
    """The joint set the graph's cut check used (``'layout'`` for graphs built before it was
    recorded)."""
    record = (graph.parameters.get("build") or {}).get("cut_joints") or {}
    return str(record.get("set", "layout"))


def cut_jumps(graph: MotionGraph, clips: Mapping[str, Clip] | Sequence[Clip],
              edges: Sequence[tuple[str, str]] | None = None) -> np.ndarray:
    """The ``jump_mm`` column of :func:`measure_cuts` alone, the same bits, without playing
    the transitions (their blends and foot locks, which the other columns need and which are
    most of the cost of measuring a large graph's transitions).

    Parameters and the clips checked are :func:`measure_cuts`'s (the same joints); returns
    ``(E,) float``, millimetres per joint, one per edge in ``edges`` order.
    """
    edges, table = _checked(graph, clips, edges)
    g = graph.nx
    names = list(dict.fromkeys(g.nodes[n]["clip"] for e in edges for n in e))
    if not edges:
        return np.empty(0)
    index = {name: k for k, name in enumerate(names)}
    positions, _ = cut_positions([table[name] for name in names], _graph_joints(graph))
    count = np.array([len(p) for p in positions], dtype=np.int64)
    start = np.concatenate([[0], np.cumsum(count)[:-1]]).astype(np.int64)
    a, i, b, j = (np.empty(len(edges), np.int64) for _ in range(4))
    yaw, ox, oz = (np.empty(len(edges)) for _ in range(3))
    lead = np.array([lead_frames(table[name].fps) for name in names], dtype=np.int64)
    for k, (u, v) in enumerate(edges):
        d = g.edges[u, v]
        if d["kind"] != TRANSITION:
            raise InputError(f"cut_jumps: {u!r} -> {v!r} is not a transition")
        du, dv = g.nodes[u], g.nodes[v]
        # Played: the source's frame stop (its last frame is stop - 1), the target's start.
        a[k], i[k] = index[du["clip"]], int(du["stop"]) - 1
        b[k], j[k] = index[dv["clip"]], int(dv["start"]) - 1
        yaw[k], ox[k], oz[k] = float(d["yaw"]), float(d["offset"][0]), float(d["offset"][1])
    return library_jumps(np.concatenate(positions), start, count, a, i, b, j, yaw, ox, oz,
                         lead=lead)


def cut_columns(table: CutTable) -> dict[str, Any]:
    """JSON-ready columns of ``table``."""
    def col(x: np.ndarray) -> list[float | None]:
        return [None if not np.isfinite(v) else round(float(v), 3) for v in x]

    return {"source": list(table.source), "target": list(table.target),
            "blend": table.blend.tolist(), "jump_mm": col(table.jump_mm),
            "velocity_jump": col(table.velocity_jump),
            "added_acceleration": col(table.added_acceleration),
            "sliding_cm": col(table.sliding_cm)}


def match_jump(pa: np.ndarray, pb: np.ndarray, i: int, j: int, yaw: float, offset_x: float,
               offset_z: float, *, lead: int = 1) -> float:
    """:func:`match_jumps` of one match point between clip positions ``pa`` and ``pb``."""
    return float(match_jumps([pa, pb], [0], [i], [1], [j], [yaw], [offset_x], [offset_z],
                             lead=[lead, lead])[0])


def match_jumps(positions: Sequence[np.ndarray], a: npt.ArrayLike, i: npt.ArrayLike,
                b: npt.ArrayLike, j: npt.ArrayLike, yaw: npt.ArrayLike, offset_x: npt.ArrayLike,
                offset_z: npt.ArrayLike, *, lead: npt.ArrayLike | None = None) -> np.ndarray:
    """The jump at the cut (mm per joint, as ``jump_mm`` above) of match points, both directions
    being the same distance: ``A[i + k]`` against ``T(B[j + k])`` (past a clip's end, its last
    velocity carried on; ``k = lead[clip]``, :func:`lead_frames`, default 1).

    Parameters
    ----------
    positions : sequence of (F_c, J, 3) float, metres
        Each clip's positions, indexed by the clip indices ``a`` and ``b``.
    a, i, b, j : (M,) int
    yaw, offset_x, offset_z : (M,) float, radians and metres
        Floor transform carrying ``b[j]`` onto ``a[i]``.

    Returns
    -------
    (M,) float, millimetres per joint (NaN where every joint is missing).
    """
    frames = np.concatenate([np.asarray(p, dtype=np.float64) for p in positions])
    count = np.array([len(p) for p in positions], dtype=np.int64)
    start = np.concatenate([[0], np.cumsum(count)[:-1]]).astype(np.int64)
    return library_jumps(frames, start, count, np.asarray(a), np.asarray(i), np.asarray(b),
                         np.asarray(j), np.asarray(yaw), np.asarray(offset_x),
                         np.asarray(offset_z), lead=lead)


def library_jumps(frames: np.ndarray, start: np.ndarray, count: np.ndarray, a: np.ndarray,
                  i: np.ndarray, b: np.ndarray, j: np.ndarray, yaw: np.ndarray,
                  offset_x: np.ndarray, offset_z: np.ndarray, *,
                  lead: npt.ArrayLike | None = None) -> np.ndarray:
    """:func:`match_jump` of many match points at once, each the bits of its own call.

    Parameters
    ----------
    frames : (F, J, 3) float, metres
        Every clip's positions one after the other.
    start, count : (C,) int
        Where each clip starts in ``frames``, and its frames.
    a, i, b, j : (M,) int
        Clip indices and frames of each match point.
    yaw, offset_x, offset_z : (M,) float, radians and metres
    lead : (C,) int, frames, optional
        Each clip's :func:`lead_frames` (default 1: the next frame).

    Returns
    -------
    (M,) float, millimetres per joint (NaN where every joint is missing).
    """
    a, i, b, j = (np.asarray(x, dtype=np.int64) for x in (a, i, b, j))
    yaw, ox, oz = (np.asarray(x, dtype=np.float64) for x in (yaw, offset_x, offset_z))
    ahead = (np.ones(np.shape(count), dtype=np.int64) if lead is None
             else np.asarray(lead, dtype=np.int64))

    def played(clip: np.ndarray, f: np.ndarray) -> np.ndarray:
        # _frames of one point: the last velocity carried on only past the clip's end.
        last = count[clip] - 1
        inside = np.minimum(f, last)
        out = frames[start[clip] + inside].copy()
        beyond = f - inside
        on = np.flatnonzero((last >= 1) & (beyond > 0))
        if on.size:
            end = start[clip[on]] + last[on]
            out[on] += beyond[on][:, None, None] * (frames[end] - frames[end - 1])
        return out

    out = np.empty(a.shape[0])
    # In chunks: memory stays bounded however many match points (every value elementwise, so
    # the chunking changes no bit).
    for k in range(0, a.shape[0], _CHUNK):
        sl = slice(k, k + _CHUNK)
        pa, pb = played(a[sl], i[sl] + ahead[a[sl]]), played(b[sl], j[sl] + ahead[b[sl]])
        c, s = cos_sin(yaw[sl])
        c, s = c[:, None], s[:, None]
        moved = np.empty_like(pb)
        moved[..., 0] = c * pb[..., 0] + s * pb[..., 2] + ox[sl, None]
        moved[..., 1] = pb[..., 1]
        moved[..., 2] = -s * pb[..., 0] + c * pb[..., 2] + oz[sl, None]
        out[sl] = _mean_distance(pa, moved) * 1000.0
    return out


def _mean_distance(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Mean joint distance ``(...)`` of poses ``(..., J, 3)`` over the joints present in both
    (NaN if none), in canonical arithmetic: the build keeps or drops a cut on this value, and
    the graph must not depend on the CPU (:mod:`fvvgraph.canonical_math`)."""
    d = norm3(p - q)
    finite = np.isfinite(d)
    total = ordered_sum(np.moveaxis(np.where(finite, d, 0.0), -1, 0))
    count = ordered_sum(np.moveaxis(finite.astype(np.float64), -1, 0))
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(count > 0, total / count, np.nan)


#: Quantiles the summaries give.
QUANTILES = (("min", 0), ("median", 50), ("p95", 95), ("max", 100))


def cut_summary(table: CutTable) -> dict[str, dict[str, float | None]]:
    """``{figure: {min, median, p95, max, mean}}`` of each column of ``table`` (None if empty)."""
    out: dict[str, dict[str, float | None]] = {}
    for name in ("jump_mm", "velocity_jump", "added_acceleration", "sliding_cm"):
        x = np.asarray(getattr(table, name), dtype=np.float64)
        x = x[np.isfinite(x)]
        q: dict[str, float | None] = {k: (float(np.percentile(x, p)) if x.size else None)
                                      for k, p in QUANTILES}
        q["mean"] = float(x.mean()) if x.size else None
        out[name] = q
    return out


@dataclass(frozen=True)
class OnlyThrough:
    """A take or label some of whose frames join the rest only through cuts above a limit."""

    kind: str            # 'take' or 'label'
    name: str
    frames_cut_off: int  # its frames outside the component the good cuts hold together
    frames: int
    best_source: str | None
    best_target: str | None
    best_jump_mm: float | None


def reachable_only_through(graph: MotionGraph, table: CutTable,
                           limit_mm: float) -> list[OnlyThrough]:
    """Takes and labels whose frames are held in the graph only by transitions above
    ``limit_mm``: with only the continuations and the transitions jumping at most the limit, the
    strongly connected component with the most frames leaves them (partly) out. Each comes with
    its best transition above the limit (the lowest jump into or out of its cut-off frames)."""
    from scipy.sparse import csr_array
    from scipy.sparse.csgraph import connected_components

    g = graph.nx
    nodes = list(g.nodes)
    index = {n: k for k, n in enumerate(nodes)}
    if not nodes:
        return []
    jumps = {e: float(x) for e, x in zip(zip(table.source, table.target, strict=True),
                                         table.jump_mm.tolist(), strict=True)}
    src, dst = [], []
    for u, v, kind in g.edges(data="kind"):
        if kind != TRANSITION or jumps.get((u, v), np.inf) <= limit_mm:
            src.append(index[u])
            dst.append(index[v])
    n = len(nodes)
    adj = csr_array((np.ones(len(src)), (src, dst)), shape=(n, n))
    _, comp = connected_components(adj, directed=True, connection="strong")
    length = np.array([g.nodes[v]["stop"] - g.nodes[v]["start"] for v in nodes])
    main = int(np.argmax(np.bincount(comp, weights=length)))
    outside = comp != main
    groups: dict[tuple[str, str], list[int]] = {}
    for k, v in enumerate(nodes):
        d = g.nodes[v]
        groups.setdefault(("take", graph.clip(d["clip"]).take_name), []).append(k)
        for lab in d["labels"]:
            groups.setdefault(("label", lab), []).append(k)
    out = []
    for (kind, name), members in sorted(groups.items()):
        cut_off = [k for k in members if outside[k]]
        if not cut_off:
            continue
        inside = {nodes[k] for k in cut_off}
        best: tuple[float, str, str] | None = None
        for (u, v), jump in sorted(jumps.items()):
            if (jump > limit_mm and (u in inside) != (v in inside)
                    and (best is None or jump < best[0])):
                best = (jump, u, v)
        out.append(OnlyThrough(kind, name, int(length[cut_off].sum()),
                               int(length[members].sum()), best and best[1], best and best[2],
                               best and best[0]))
    return out

