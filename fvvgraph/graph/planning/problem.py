"""The planning problem on a graph: which nodes and transitions a plan may use at all, what
each frame range costs, and the graph measures every part of the planner shares.

A node can only be planned if, within the transitions allowed (jump at the cut at most the
limit), it reaches every asked label within the response time and lies in a strongly connected
part that holds enough frames of every label. Removing the nodes that fail this and repeating until
nothing changes (a fixpoint) leaves the *candidates*: every feasible plan is a subset of them,
so the solver works on a graph often much smaller than the input, and an empty fixpoint
proves, constraint by constraint, that no plan exists (:func:`fixpoint` is monotone in each
limit, which is what :mod:`~fvvgraph.graph.planning.diagnose` searches over).

Cost is exact: a planned node ``[start, stop)`` of a clip reconstructs
``[start - handles, stop + handles)`` clipped to the clip, and overlapping ranges are paid once.
The clip's frame line is cut at every such boundary into *pieces*; a piece is paid when any
planned node covering it is (:class:`CostPieces`), as :func:`fvvgraph.graph.budget.frame_budget`
counts.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from fvvgraph.errors import InputError
from fvvgraph.graph.model import MotionGraph, graph_arrays
from fvvgraph.graph.planning.constraints import PlanConstraints, default_max_jump

__all__ = ["CostPieces", "PlanProblem", "WholeGraph", "fixpoint", "hold_frames", "make_problem",
           "response_frames", "transition_jumps"]

def response_frames(n: int, src: np.ndarray, dst: np.ndarray, length: np.ndarray,
                    has: np.ndarray) -> np.ndarray:
    """Worst frames from a node's first frame to the first frame carrying a label.

    Parameters
    ----------
    n : int, nodes
    src, dst : (E,) int, edges
    length : (N,) int, frames of each node
    has : (N,) bool, nodes carrying the label

    Returns
    -------
    (N,) float, frames: 0 on labelled nodes, ``length[u] + E(v)`` through the best successor
    ``v`` otherwise, where ``E(v)`` is the frames from ``v``'s start to the label; inf when the
    label cannot be reached (as :func:`fvvgraph.graph.quality.graph_quality` measures).
    """
    from scipy.sparse import csr_array
    from scipy.sparse.csgraph import dijkstra

    lengths = length.astype(np.float64)
    if not has.any() or n == 0:
        return np.full(n, np.inf)
    # E(u) = len(u) + min E(v) over successors: Dijkstra from the labelled nodes on reversed
    # edges weighted by the source's length (labelled nodes cost 0 to stand on).
    w = lengths[src]
    rev = csr_array((w, (dst, src)), shape=(n, n))
    e = dijkstra(rev, directed=True, indices=np.flatnonzero(has), min_only=True)
    e[has] = 0.0
    d = np.full(n, np.inf)
    if len(src):
        np.minimum.at(d, src, e[dst])
    return np.where(has, 0.0, lengths + d)


def hold_frames(n: int, src: np.ndarray, dst: np.ndarray, length: np.ndarray,
                has: np.ndarray) -> float:
    """Longest run of frames a walk can show through labelled nodes only (inf on a loop)."""
    from scipy.sparse import csr_array
    from scipy.sparse.csgraph import connected_components

    nodes = np.flatnonzero(has)
    if nodes.size == 0:
        return 0.0
    keep = has[src] & has[dst]
    s, t = src[keep], dst[keep]
    if np.any(s == t):
        return math.inf
    _, comp = connected_components(csr_array((np.ones(len(s)), (s, t)), shape=(n, n)),
                                   directed=True, connection="strong")
    sizes = np.bincount(comp[nodes], minlength=comp.max() + 1)
    if np.any(sizes > 1):
        return math.inf
    # A DAG: longest path by node length, in topological order (Kahn).
    indeg = np.bincount(t, minlength=n)
    succ: dict[int, list[int]] = {}
    for a, b in zip(s.tolist(), t.tolist(), strict=True):
        succ.setdefault(a, []).append(b)
    best = np.where(has, length.astype(np.float64), 0.0)
    queue = [int(v) for v in nodes if indeg[v] == 0]
    while queue:
        u = queue.pop()
        for v in succ.get(u, ()):
            best[v] = max(best[v], best[u] + length[v])
            indeg[v] -= 1
            if indeg[v] == 0:
                queue.append(v)
    return float(best[nodes].max())


def transition_jumps(graph: MotionGraph, clips: Any) -> tuple[np.ndarray, str]:
    """Per edge of ``graph`` (``graph.nx`` order): the jump in mm per joint (0 for
    continuations), measured at the cut on ``clips`` when given (``'cut'``), else the detector's
    score per joint (``'score'``)."""
    arrays = graph_arrays(graph)
    jumps = np.zeros(len(arrays.src))
    edges = list(graph.nx.edges(data=True))
    if clips is not None:
        from fvvgraph.graph.cuts import cut_jumps

        cuts = [(k, (u, v)) for k, (u, v, d) in enumerate(edges) if d["kind"] == "transition"]
        if cuts:
            jumps[[k for k, _ in cuts]] = cut_jumps(graph, clips, [e for _, e in cuts])
        return jumps, "cut"
    for k, (u, v, d) in enumerate(edges):
        if d["kind"] != "transition":
            continue
        per_joint = d.get("cost_per_joint_mm")
        if per_joint is None:
            joints = graph.clip(graph.nx.nodes[u]["clip"]).joints
            if not joints:
                raise InputError(f"edge {u!r} -> {v!r}: no 'cost_per_joint_mm' and the clip "
                                 "table gives no joint count, so its jump cannot be judged")
            per_joint = float(d["cost"]) / joints * 1000.0
        jumps[k] = float(per_joint)
    return jumps, "score"


@dataclass(frozen=True, eq=False)
class CostPieces:
    """Pieces of the clips' frame lines a plan pays for.

    ``seconds (K,)``: each piece's duration; ``frames (K,) int``; ``piece, node (P,) int``: piece
    ``piece[p]`` is paid when candidate ``node[p]`` is planned.
    """

    seconds: np.ndarray
    frames: np.ndarray
    piece: np.ndarray
    node: np.ndarray

    def frames_of(self, chosen: np.ndarray) -> int:
        """Frames a plan choosing ``chosen (N,) bool`` reconstructs."""
        paid = np.zeros(len(self.frames), dtype=bool)
        paid[self.piece[chosen[self.node]]] = True
        return int(self.frames[paid].sum())

    def seconds_of(self, chosen: np.ndarray) -> float:
        paid = np.zeros(len(self.frames), dtype=bool)
        paid[self.piece[chosen[self.node]]] = True
        return float(self.seconds[paid].sum())


def _pieces(graph: MotionGraph, clip: np.ndarray, start: np.ndarray, stop: np.ndarray,
            handles: int) -> CostPieces:
    seconds: list[float] = []
    frames: list[int] = []
    piece: list[int] = []
    node: list[int] = []
    for c in np.unique(clip).tolist():
        info = graph.clips[c]
        members = np.flatnonzero(clip == c)
        lo = np.maximum(0, start[members] - handles)
        hi = np.minimum(info.frames, stop[members] + handles)
        cuts = np.unique(np.concatenate([lo, hi]))
        for a, b in zip(cuts[:-1].tolist(), cuts[1:].tolist(), strict=True):
            covering = members[(lo <= a) & (hi >= b)]
            if covering.size == 0:
                continue
            k = len(frames)
            frames.append(b - a)
            seconds.append((b - a) / info.fps)
            piece += [k] * len(covering)
            node += covering.tolist()
    return CostPieces(np.array(seconds), np.array(frames, dtype=np.int64),
                      np.array(piece, dtype=np.int64), np.array(node, dtype=np.int64))


@dataclass(frozen=True, eq=False)
class WholeGraph:
    """The input graph as arrays, every edge with its jump (what the diagnosis searches over).

    ``length, has[k] (N,)``; ``src, dst (E,) int``; ``jump (E,)`` mm per joint (0 for
    continuations).
    """

    nodes: tuple[str, ...]
    length: np.ndarray
    has: tuple[np.ndarray, ...]
    src: np.ndarray
    dst: np.ndarray
    jump: np.ndarray


@dataclass(frozen=True, eq=False)
class PlanProblem:
    """The candidates of a plan and everything the solvers read (see the module docstring).

    Arrays over candidates ``(N,)``: ``length`` frames, ``clip`` index into ``graph.clips``,
    ``start``/``stop`` frames; ``has[label] (N,) bool``. Allowed edges among candidates
    ``src, dst (E,) int`` with their ``jump (E,)`` mm per joint; ``hold`` and ``response`` are
    the constraints in frames at ``fps``.
    """

    graph: MotionGraph
    constraints: PlanConstraints
    fps: float
    hold: int
    response: int
    jump_measure: str
    nodes: tuple[str, ...]
    length: np.ndarray
    clip: np.ndarray
    start: np.ndarray
    stop: np.ndarray
    has: Mapping[str, np.ndarray]
    src: np.ndarray
    dst: np.ndarray
    jump: np.ndarray
    pieces: CostPieces
    removed: Mapping[str, int]
    whole: WholeGraph

    @property
    def n(self) -> int:
        return len(self.nodes)

    def subgraph_edges(self, chosen: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        keep = chosen[self.src] & chosen[self.dst]
        return self.src[keep], self.dst[keep]


def _strong_components(n: int, src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    from scipy.sparse import csr_array
    from scipy.sparse.csgraph import connected_components

    if n == 0:
        return np.zeros(0, dtype=np.int64)
    _, comp = connected_components(csr_array((np.ones(len(src)), (src, dst)), shape=(n, n)),
                                   directed=True, connection="strong")
    return comp


def fixpoint(n: int, src: np.ndarray, dst: np.ndarray, length: np.ndarray,
             has: Sequence[np.ndarray], hold: int, response: float,
             alive: np.ndarray | None = None) -> tuple[np.ndarray, dict[str, int]]:
    """Nodes that may belong to some plan (see the module docstring).

    Returns the ``(N,) bool`` mask and how many nodes each rule removed (``'response'``,
    ``'component'``).
    """
    alive = np.ones(n, dtype=bool) if alive is None else alive.copy()
    removed = {"response": 0, "component": 0}
    while True:
        before = int(alive.sum())
        keep = alive[src] & alive[dst]
        s, t = src[keep], dst[keep]
        for lab in has:
            ok = response_frames(n, s, t, length, lab & alive) <= response
            removed["response"] += int((alive & ~ok).sum())
            alive &= ok
        keep = alive[src] & alive[dst]
        s, t = src[keep], dst[keep]
        comp = _strong_components(n, s, t)
        good = np.zeros(n, dtype=bool)
        for c in np.unique(comp[alive]).tolist():
            members = alive & (comp == c)
            inner = members[s] & members[t]
            if not inner.any():
                continue  # a single node with no loop of its own: no walk stays in it
            if all((lab & members).any() and int(length[lab & members].sum()) >= hold
                   for lab in has):
                good |= members
        removed["component"] += int((alive & ~good).sum())
        alive &= good
        if int(alive.sum()) == before:
            return alive, removed


def make_problem(graph: MotionGraph, constraints: PlanConstraints,
                 clips: Any = None) -> PlanProblem:
    """The candidates of ``graph`` under ``constraints`` (a label no node carries raises
    :class:`~fvvgraph.errors.InfeasiblePlanError` listing the graph's labels)."""
    from fvvgraph.errors import InfeasiblePlanError

    missing = [lab for lab in constraints.labels if lab not in graph.labels]
    if missing:
        raise InfeasiblePlanError(
            f"label {', '.join(map(repr, missing))}: no node of the graph carries it (the "
            f"graph's labels are {list(graph.labels)}): capture it, or plan without it")
    max_jump = (constraints.max_jump_mm if constraints.max_jump_mm is not None
                else default_max_jump(graph.parameters))
    handles = constraints.handles
    if handles is None:
        handles = max((int(b) for _, _, b in graph.nx.edges(data="blend")), default=0)
    from dataclasses import replace

    constraints = replace(constraints, max_jump_mm=float(max_jump), handles=int(handles))
    arrays = graph_arrays(graph)
    used = {graph.nx.nodes[v]["clip"] for v in arrays.nodes}
    fps = max((c.fps for c in graph.clips if c.name in used), default=30.0)
    hold = math.ceil(constraints.min_label_seconds * fps - 1e-9)
    response = math.floor(constraints.response_seconds * fps + 1e-9)
    jumps, measure = transition_jumps(graph, clips)
    allowed = ~arrays.transition | (jumps <= max_jump + 1e-9)
    n_all = len(arrays.nodes)
    src, dst = arrays.src[allowed], arrays.dst[allowed]
    length = arrays.length
    labels_of = [graph.nx.nodes[v]["labels"] for v in arrays.nodes]
    has_all = [np.array([lab in ls for ls in labels_of], dtype=bool)
               for lab in constraints.labels]
    alive, removed = fixpoint(n_all, src, dst, length, has_all, hold, response)
    removed = {"transitions_above_limit": int((~allowed).sum()), **removed}
    idx = np.flatnonzero(alive)
    remap = np.full(n_all, -1, dtype=np.int64)
    remap[idx] = np.arange(len(idx))
    keep = alive[src] & alive[dst]
    e_src, e_dst = remap[src[keep]], remap[dst[keep]]
    e_jump = jumps[allowed][keep]
    has = {lab: h[idx] for lab, h in zip(constraints.labels, has_all, strict=True)}
    pieces = _pieces(graph, arrays.clip[idx], arrays.start[idx], arrays.stop[idx], handles)
    return PlanProblem(graph, constraints, float(fps), int(hold), int(response), measure,
                       tuple(arrays.nodes[k] for k in idx.tolist()), length[idx],
                       arrays.clip[idx], arrays.start[idx], arrays.stop[idx], has, e_src, e_dst,
                       e_jump, pieces, removed,
                       WholeGraph(arrays.nodes, length, tuple(has_all), arrays.src, arrays.dst,
                                  jumps))
