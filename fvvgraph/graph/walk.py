"""Walks on a motion graph: random (seeded) and goal-directed (cheapest way through labels).

A :class:`Walk` is a sequence of node ids, each played whole (``[start, stop)``), consecutive nodes
joined by an edge. Goal-directed walks minimise

    ``cost_weight × transition cost (metres) + length_weight × seconds played``

summed over the nodes entered: with the defaults, one metre of summed joint error costs as much as
one second of extra motion, so a clean transition is worth a short detour. The path is found with
Dijkstra over *(node, labels reached so far)*, so a sequence (``stand → walk → stop``) is optimal
as a whole, not leg by leg.

Random walks (and the interactive controller's random mode) follow a **dwell policy**
(:class:`DwellPolicy`) so that playing the graph looks like acting, not channel-surfing:

* after a transition it chose, the walk stays in its clip for at least ``min_dwell_seconds``
  (it takes a transition earlier only where the clip offers no continuation; such forced cuts,
  a clip's end looping back, do not restart the clock);
* once it may leave, every way out is drawn with a weight: a continuation weighs 1, a transition
  ``exp(-cost_per_joint_mm / quality_scale_mm)`` (a 10 mm cut weighs 0.37, a 30 mm one 0.05), so
  clean cuts are taken far more often than poor ones and no cut is ever forbidden.

Goal-directed walks (:func:`plan_walk`) keep to the same minimum dwell and are the cheapest walks
that do (the dwell is part of the search state); the interactive controller serves a label
request at once, without the dwell, since responsiveness is what a player asks of it.
"""

from __future__ import annotations

import heapq
import logging
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from fvvgraph.errors import GraphError, InputError, NoPathError
from fvvgraph.graph.model import MotionGraph, graph_arrays

__all__ = ["UNIFORM", "DwellPolicy", "Planner", "Walk", "check_walk", "choose_successor",
           "plan_walk", "random_walk", "walk_segments"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Walk:
    """A walk: ``nodes`` played in order, optionally cut to its first ``frames`` frames.

    ``kind`` is ``'random'``, ``'goal'`` or ``'custom'``; ``parameters`` says how it was made
    (seed, labels, weights) and is written to walk.json.
    """

    nodes: tuple[str, ...]
    kind: str = "custom"
    parameters: Mapping[str, Any] = field(default_factory=dict)
    frames: int | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "nodes", tuple(str(n) for n in self.nodes))
        if not self.nodes:
            raise InputError("walk: 'nodes' is empty; a walk has at least one node")
        if self.frames is not None and (int(self.frames) != self.frames or self.frames < 1):
            raise InputError(f"walk: 'frames' must be a positive integer, got {self.frames!r}")

    def __len__(self) -> int:
        return len(self.nodes)


def check_walk(graph: MotionGraph, walk: Walk) -> None:
    """Raise :class:`GraphError` naming the first node or step of ``walk`` the graph lacks."""
    for node in walk.nodes:
        graph.check_node(node)
    for k, (u, v) in enumerate(zip(walk.nodes[:-1], walk.nodes[1:], strict=True)):
        if not graph.nx.has_edge(u, v):
            raise GraphError(f"walk step {k}: no edge from node {u!r} to node {v!r}")
    total = sum(graph.node_frames(n) for n in walk.nodes)
    if walk.frames is not None and walk.frames > total:
        raise GraphError(f"walk: 'frames' is {walk.frames} but its nodes hold {total} frames")


def walk_segments(graph: MotionGraph, walk: Walk) -> list[tuple[str, int, int]]:
    """``(clip, start, stop)`` of each step, the last one cut short if ``walk.frames`` says so."""
    out = []
    left = walk.frames
    for node in walk.nodes:
        d = graph.nx.nodes[node]
        start, stop = int(d["start"]), int(d["stop"])
        if left is not None:
            stop = min(stop, start + left)
            left -= stop - start
        out.append((str(d["clip"]), start, stop))
        if left is not None and left <= 0:
            break
    return out


def _rng(rng: np.random.Generator | int | None) -> np.random.Generator:
    return rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)


@dataclass(frozen=True)
class DwellPolicy:
    """How walks choose their way (see the module docstring).

    Parameters
    ----------
    min_dwell_seconds : float, seconds
        Time in a clip after a transition before another may be taken (0: none).
    quality_scale_mm : float, millimetres per joint
        A transition's weight is ``exp(-cost_per_joint_mm / quality_scale_mm)``; ``inf`` weighs
        every way out alike.
    p_transition : float in [0, 1], optional
        Where leaving is allowed and both kinds exist, the chance of a transition rather than the
        continuation (drawn first; the transitions are then weighted among themselves).
    """

    min_dwell_seconds: float = 1.0
    quality_scale_mm: float = 10.0
    p_transition: float | None = None

    def __post_init__(self) -> None:
        if not (np.isfinite(self.min_dwell_seconds) and self.min_dwell_seconds >= 0):
            raise InputError(f"walk policy: 'min_dwell_seconds' must be a number >= 0, got "
                             f"{self.min_dwell_seconds!r}")
        if not self.quality_scale_mm > 0:
            raise InputError(f"walk policy: 'quality_scale_mm' must be > 0, got "
                             f"{self.quality_scale_mm!r}")
        if self.p_transition is not None and not 0.0 <= self.p_transition <= 1.0:
            raise InputError(f"walk policy: 'p_transition' must be in [0, 1], got "
                             f"{self.p_transition!r}")

    def to_dict(self) -> dict[str, Any]:
        return {"min_dwell_seconds": self.min_dwell_seconds,
                "quality_scale_mm": self.quality_scale_mm, "p_transition": self.p_transition}


#: Uniform over the ways out, no dwell: a plain random walk over the graph's edges.
UNIFORM = DwellPolicy(0.0, float("inf"))


def choose_successor(graph: MotionGraph, node: str, succ: Sequence[str], dwelt_seconds: float,
                     policy: DwellPolicy, gen: np.random.Generator) -> tuple[str, bool]:
    """Draw the next node among ``succ`` (in graph order) by ``policy``, ``dwelt_seconds`` after
    the last chosen transition; also whether this step is a chosen transition (a transition
    taken where the clip could have continued), which restarts the dwell clock."""
    g = graph.nx
    cont = [s for s in succ if g.edges[node, s]["kind"] != "transition"]
    trans = [s for s in succ if s not in cont]
    if cont and dwelt_seconds < policy.min_dwell_seconds:
        pool = cont
    elif cont and trans and policy.p_transition is not None:
        pool = trans if gen.random() < policy.p_transition else cont
    else:
        pool = list(succ)
    if len(pool) == 1:
        return pool[0], bool(cont) and pool[0] not in cont
    weights = np.array([1.0 if s in cont else math.exp(
        -float(g.edges[node, s].get("cost_per_joint_mm") or 0.0) / policy.quality_scale_mm)
        for s in pool])
    if not weights.sum() > 0:
        weights = np.ones(len(pool))
    pick = pool[int(gen.choice(len(pool), p=weights / weights.sum()))]
    return pick, bool(cont) and pick not in cont


def random_walk(graph: MotionGraph, frames: int, *, rng: np.random.Generator | int | None = None,
                start: str | None = None, p_transition: float | None = None,
                policy: DwellPolicy | None = None) -> Walk:
    """A random walk of ``frames`` frames (whole nodes, the last one cut to length).

    Parameters
    ----------
    graph : MotionGraph
        Pruned, so no node is a dead end (one raises :class:`GraphError` naming it).
    frames : int
        Frames to play.
    rng : Generator, int or None
        Same graph and seed ⇒ same walk.
    start : str, optional
        First node (default: one drawn with ``rng``).
    p_transition : float in [0, 1], optional
        Shorthand for the policy's ``p_transition``.
    policy : DwellPolicy, optional
        How the way out of each node is chosen (default :class:`DwellPolicy` ``()``: 1 s in a
        clip after each transition, transitions weighted by their cost).
    """
    if int(frames) != frames or frames < 1:
        raise InputError(f"random walk: 'frames' must be a positive integer, got {frames!r}")
    if p_transition is not None and not 0.0 <= p_transition <= 1.0:
        raise InputError(f"random walk: 'p_transition' must be in [0, 1], got {p_transition!r}")
    gen = _rng(rng)
    nodes = list(graph.nx.nodes)
    if not nodes:
        raise GraphError("cannot walk an empty graph")
    order = {n: k for k, n in enumerate(nodes)}
    node = graph.check_node(start) if start is not None else nodes[int(gen.integers(len(nodes)))]
    policy = policy or DwellPolicy()
    if p_transition is not None:
        policy = DwellPolicy(policy.min_dwell_seconds, policy.quality_scale_mm, p_transition)
    walk = [node]
    played = graph.node_frames(node)
    fps = graph.clip(graph.nx.nodes[node]["clip"]).fps
    dwelt = played / fps
    while played < frames:
        succ = sorted(graph.nx.successors(node), key=order.__getitem__)
        if not succ:
            raise GraphError(f"random walk: node {node!r} has no way out (prune the graph first)")
        nxt, chosen = choose_successor(graph, node, succ, dwelt, policy, gen)
        if chosen:
            dwelt = 0.0
        node = nxt
        walk.append(node)
        n = graph.node_frames(node)
        played += n
        dwelt += n / graph.clip(graph.nx.nodes[node]["clip"]).fps
    seed = rng if isinstance(rng, int) else None
    return Walk(tuple(walk), "random", {"seed": seed, "frames": int(frames),
                                        "policy": policy.to_dict()}, int(frames))


class Planner:
    """Goal-directed search over a graph, set up once and reused (the controller keeps one).

    Parameters
    ----------
    graph : MotionGraph
    cost_weight : float, per metre of transition cost
    length_weight : float, per second played
    """

    def __init__(self, graph: MotionGraph, *, cost_weight: float = 1.0,
                 length_weight: float = 1.0) -> None:
        for name, w in (("cost_weight", cost_weight), ("length_weight", length_weight)):
            if not np.isfinite(w) or w < 0:
                raise InputError(f"{name} must be a non-negative number, got {w!r}")
        if cost_weight == 0 and length_weight == 0:
            raise InputError("cost_weight and length_weight cannot both be 0")
        self.graph = graph
        self.cost_weight = float(cost_weight)
        self.length_weight = float(length_weight)
        arrays = graph_arrays(graph)
        self.nodes = arrays.nodes
        self.index = arrays.index
        fps = np.array([c.fps for c in graph.clips])
        self.seconds = arrays.length / fps[arrays.clip]
        order = np.argsort(arrays.src, kind="stable")
        self.indptr = np.searchsorted(arrays.src[order], np.arange(len(self.nodes) + 1))
        self.succ = arrays.dst[order]
        self.edge_w = cost_weight * arrays.cost[order] + length_weight * self.seconds[self.succ]
        self.frames = arrays.length
        self.is_transition = arrays.transition[order]
        self.has_continuation = np.zeros(len(self.nodes), dtype=bool)
        self.has_continuation[arrays.src[~arrays.transition]] = True
        self._labels = [graph.nx.nodes[n]["labels"] for n in self.nodes]

    def has_label(self, label: str) -> np.ndarray:
        """``(N,) bool``: nodes carrying ``label``."""
        return np.array([label in labs for labs in self._labels], dtype=bool)

    def plan(self, labels: Sequence[str], start: str | None = None, *, hold: int = 1,
             include_start: bool = True, min_dwell: int = 0,
             dwelt: int | None = None) -> list[str]:
        """Cheapest node sequence from ``start`` through nodes carrying ``labels`` in order.

        Each label but the last must be shown for ``hold`` consecutive frames (nodes carrying it)
        before the next one counts; a walk leaving a label too early must reach it again. The
        walk ends with the node that reaches the last label. ``start=None``
        lets the walk begin wherever it is cheapest. With ``include_start=False`` the start
        node's own labels do not count (to leave a label and come back to it). Returns node
        ids from the start to the node completing the last label.

        ``min_dwell`` (frames) applies the dwell policy (:class:`DwellPolicy`): a transition
        may be chosen only ``min_dwell`` frames after the last chosen one (forced ones, from a
        node without a continuation, are always allowed and do not restart the clock);
        ``dwelt`` is how long the start node's clip has been playing since (default: free to
        leave). The walk is the cheapest *among walks obeying the policy*: the search runs over
        (node, labels reached, hold, dwell) with the dwell capped at ``min_dwell``.
        """
        seq = [self.graph.check_label(x) for x in labels]
        if not seq:
            raise InputError("plan: give at least one label")
        if int(hold) != hold or hold < 1:
            raise InputError(f"plan: 'hold' must be a positive number of frames, got {hold!r}")
        if int(min_dwell) != min_dwell or min_dwell < 0:
            raise InputError(f"plan: 'min_dwell' must be a whole number of frames >= 0, got "
                             f"{min_dwell!r}")
        dwell_cap = int(min_dwell)
        has = [self.has_label(x) for x in seq]
        k_goal = len(seq)
        frames = self.frames

        # State (v, k, h): labels seq[:k] entered, the last of them shown for h frames (capped
        # at hold); seq[k - 1] is done once h == hold.
        def enter(k: int, h: int, v: int) -> tuple[int, int]:
            n = int(frames[v])
            if k and h < hold:
                if has[k - 1][v]:
                    return k, min(h + n, hold)
                k, h = k - 1, hold  # left seq[k - 1] too early: it must be entered again
            while k < k_goal and (k == 0 or h >= hold) and has[k][v]:
                k, h = k + 1, min(n, hold)
            return k, h

        State = tuple[int, int, int, int]
        heap: list[tuple[float, int, int, int, int, int]] = []
        dist: dict[State, float] = {}
        prev: dict[State, State | None] = {}
        if start is None:
            starts = [(self.length_weight * float(self.seconds[v]), v)
                      for v in range(len(self.nodes))]
        else:
            starts = [(0.0, self.index[self.graph.check_node(start)])]
        counter = 0
        w0 = dwell_cap if dwelt is None else min(int(dwelt), dwell_cap)
        for d0, v in starts:
            k, h = enter(0, hold, v) if include_start else (0, hold)
            st = (v, k, h, w0 if start is not None else dwell_cap)
            dist[st] = d0
            prev[st] = None
            heapq.heappush(heap, (d0, counter, *st))
            counter += 1
        goal: State | None = None
        while heap:
            d, _, u, k, h, w = heapq.heappop(heap)
            if d > dist[(u, k, h, w)]:
                continue
            if k == k_goal:
                goal = (u, k, h, w)
                break
            free = not self.has_continuation[u]
            for e in range(self.indptr[u], self.indptr[u + 1]):
                v = int(self.succ[e])
                if self.is_transition[e] and not free:
                    if w < dwell_cap:
                        continue  # the policy keeps the walk in its clip a while longer
                    nw = min(int(frames[v]), dwell_cap)
                else:
                    nw = min(w + int(frames[v]), dwell_cap)
                nxt = (v, *enter(k, h, v), nw)
                nd = d + float(self.edge_w[e])
                if nd < dist.get(nxt, np.inf):
                    dist[nxt] = nd
                    prev[nxt] = (u, k, h, w)
                    heapq.heappush(heap, (nd, counter, *nxt))
                    counter += 1
        if goal is None:
            best_k = max(k for _, k, _, _ in dist)
            best_k = min(best_k, k_goal - 1)
            where = f"from node {start!r}" if start is not None else "from any node"
            stuck = f" (after reaching {' → '.join(seq[:best_k])})" if best_k else ""
            held = f" (each label before it held {hold} frames)" if hold > 1 and best_k else ""
            raise NoPathError(f"no path {where} to label {seq[best_k]!r}{held}{stuck}")
        path = []
        state: State | None = goal
        while state is not None:
            path.append(self.nodes[state[0]])
            state = prev[state]
        return path[::-1]


def plan_walk(graph: MotionGraph, labels: str | Sequence[str], *, start: str | None = None,
              hold: int = 1, cost_weight: float = 1.0, length_weight: float = 1.0,
              policy: DwellPolicy | None = None) -> Walk:
    """The cheapest walk from ``start`` through nodes carrying ``labels`` in order.

    Parameters
    ----------
    graph : MotionGraph
    labels : str or sequence of str
        One label or a sequence (``["stand", "walk", "stop"]``). An unknown label raises
        :class:`InputError` listing the graph's labels.
    start : str, optional
        Node to start at; default: wherever the walk is cheapest.
    hold : int, frames
        Frames each label but the last must be shown in a row before the next counts (1: just
        reach it).
    cost_weight : float, per metre of transition cost
    length_weight : float, per second played
    policy : DwellPolicy, optional
        Its ``min_dwell_seconds`` holds for the walk too (default :class:`DwellPolicy` ``()``,
        1 s; :data:`UNIFORM` for none); the walk is the cheapest that obeys it.

    Raises
    ------
    NoPathError
        When no walk exists, naming the start node and the label that cannot be reached.
    """
    seq = [labels] if isinstance(labels, str) else list(labels)
    policy = policy or DwellPolicy()
    planner = Planner(graph, cost_weight=cost_weight, length_weight=length_weight)
    fps = max((c.fps for c in graph.clips), default=30.0)
    nodes = planner.plan(seq, start, hold=hold,
                         min_dwell=round(policy.min_dwell_seconds * fps))
    return Walk(tuple(nodes), "goal", {"labels": seq, "start": start, "hold": int(hold),
                                       "cost_weight": cost_weight, "length_weight": length_weight,
                                       "min_dwell_seconds": policy.min_dwell_seconds})
