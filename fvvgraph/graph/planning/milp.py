"""The exact plan: a mixed-integer program solved by HiGHS (``scipy.optimize.milp``).

Variables, over the candidates of :func:`~fvvgraph.graph.planning.problem.make_problem`:

* ``x[i]`` binary — node ``i`` is planned;
* ``y[k]`` in [0, 1] — cost piece ``k`` is reconstructed: ``y[k] >= x[i]`` for every node
  covering it; the objective is ``sum seconds[k] y[k]`` (exactly what the budget counts, handles
  and overlaps included);
* ``z[e]`` in [0, 1] — allowed edge ``e`` is in the planned graph: ``z[e] <= x[u], z[e] <= x[v]``
  (the planned graph keeps every allowed edge between planned nodes: edges cost nothing);
* per asked label ``L``: ``p[L, e]`` binary — the edge a planned node ``u`` without ``L`` takes
  on its fastest way to ``L`` (``sum_e p[L, e] = x[u]``, ``p[L, e] <= x[v]``), and ``d[L, u]`` in
  ``[0, R]`` — frames from ``u``'s start to ``L``: ``d[L, u] >= len(u) + d[L, v] - M (1 - p[L, e])``
  (``d = 0`` on nodes with ``L``). A pointer chain only ever lengthens, so it ends on ``L``
  within ``R`` frames: the response constraint, exactly. Only edges on some way to ``L`` within
  ``R`` (in the candidate graph) get a pointer.

Label frames are a knapsack row per label (``sum len(i) x[i] >= hold``), the budget one row on
the pieces. Strong connectivity is added lazily: the solution's strongly connected components
are found, and for each component ``S`` and planned nodes ``i`` in ``S``, ``j`` outside it,
``sum z[edges leaving S] >= x[i] + x[j] - 1`` (and the same entering ``S``) — a plan with
both ``i`` and ``j`` needs a way out of and into ``S``. Solving again until the solution is one
component gives the optimum of the full problem: every cut is valid for every plan.

Ties between plans of equal cost are broken towards nodes earlier in the graph by a
perturbation of the objective smaller than a frame in total, so the plan does not depend on
the solver's path. HiGHS's dual bound of the last solve is a lower bound on every plan's cost
(a solve with fewer cuts relaxes the problem): when time runs out it is reported with the
heuristic's plan (:mod:`~fvvgraph.graph.planning.heuristic`).
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from fvvgraph.graph.planning.problem import PlanProblem, response_frames

__all__ = ["MilpResult", "lp_bound", "solve_milp"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class MilpResult:
    """What the exact solver found.

    ``chosen (N,) bool`` or None (no plan found in time, or none exists); ``status``
    ``'optimal' | 'infeasible' | 'time limit'``; ``lower_bound`` seconds (a bound on every plan);
    ``rounds`` solves, ``cuts`` connectivity rows added; ``variables``/``rows`` of the last
    model.
    """

    chosen: np.ndarray | None
    status: str
    lower_bound: float
    seconds: float
    rounds: int
    cuts: int
    variables: int
    rows: int


class _Rows:
    """Sparse constraint rows ``lo <= A v <= hi`` built row by row."""

    def __init__(self) -> None:
        self.r: list[int] = []
        self.c: list[int] = []
        self.v: list[float] = []
        self.lo: list[float] = []
        self.hi: list[float] = []

    def add(self, cols: list[int] | np.ndarray, vals: list[float] | np.ndarray, lo: float,
            hi: float) -> None:
        k = len(self.lo)
        index = np.asarray(cols, dtype=np.int64)
        self.r += [k] * len(index)
        self.c += index.tolist()
        self.v += np.asarray(vals, dtype=np.float64).tolist()
        self.lo.append(lo)
        self.hi.append(hi)

    def matrix(self, n_vars: int) -> Any:
        from scipy.optimize import LinearConstraint
        from scipy.sparse import csr_array

        a = csr_array((self.v, (self.r, self.c)), shape=(len(self.lo), n_vars))
        return LinearConstraint(a, np.array(self.lo), np.array(self.hi))


def _response_paths(problem: PlanProblem, has: np.ndarray, worst: np.ndarray,
                    cap: int) -> dict[int, list[tuple[int, ...]]]:
    """Per node without the label: the minimal sets of further nodes along which it reaches the
    label within R frames (simple paths, supersets dropped); nodes with more than ``cap`` such
    paths are left out (they get pointer rows instead)."""
    n = problem.n
    r = problem.response
    length = problem.length
    succ: list[list[int]] = [[] for _ in range(n)]
    for a, b in zip(problem.src.tolist(), problem.dst.tolist(), strict=True):
        succ[a].append(b)
    out: dict[int, list[tuple[int, ...]]] = {}
    for u in np.flatnonzero(~has).tolist():
        found: set[frozenset[int]] = set()
        stack: list[tuple[int, tuple[int, ...], int]] = [(u, (u,), int(length[u]))]
        overflow = False
        while stack and not overflow:
            w, path, acc = stack.pop()
            for v in succ[w]:
                if v in path:
                    continue
                if has[v]:
                    found.add(frozenset((*path[1:], v)))
                elif acc + worst[v] <= r:
                    stack.append((v, (*path, v), acc + int(length[v])))
            overflow = len(found) > cap or len(stack) > 50 * cap
        if overflow:
            continue
        minimal: list[frozenset[int]] = []
        for f in sorted(found, key=lambda f: (len(f), sorted(f))):
            if not any(m <= f for m in minimal):
                minimal.append(f)
        out[u] = [tuple(sorted(f)) for f in minimal]
    return out


def _pointer_rows(problem: PlanProblem, has: np.ndarray, worst: np.ndarray, nodes: list[int],
                  rows: _Rows, cost: list[np.ndarray], integ: list[np.ndarray],
                  upper: list[np.ndarray], nxt: int) -> int:
    """Pointer and distance rows (module docstring) for ``nodes``; returns the next column."""
    if not nodes:
        return nxt
    n = problem.n
    length = problem.length.astype(np.float64)
    r = float(problem.response)
    wanted = np.zeros(n, dtype=bool)
    wanted[nodes] = True
    d_nodes = np.flatnonzero(~has)  # distances of every node without the label
    d_col = {u: nxt + j for j, u in enumerate(d_nodes.tolist())}
    nxt += len(d_col)
    cost.append(np.zeros(len(d_col)))
    integ.append(np.zeros(len(d_col)))
    upper.append(np.full(len(d_col), r))
    # Pointers only along edges on a way to the label within R frames; a node outside
    # ``nodes`` that a pointer reaches must point on too, so the pointer set is closed.
    closed = wanted.copy()
    frontier = list(nodes)
    while frontier:
        u = frontier.pop()
        for ee in np.flatnonzero(problem.src == u).tolist():
            v = int(problem.dst[ee])
            if not has[v] and not closed[v] and length[u] + worst[v] <= r:
                closed[v] = True
                frontier.append(v)
    p_edges = [ee for ee, (u, v) in enumerate(zip(problem.src.tolist(), problem.dst.tolist(),
                                                  strict=True))
               if closed[u] and length[u] + worst[v] <= r]
    p_col = {ee: nxt + j for j, ee in enumerate(p_edges)}
    nxt += len(p_col)
    cost.append(np.zeros(len(p_col)))
    integ.append(np.ones(len(p_col)))
    upper.append(np.ones(len(p_col)))
    out: dict[int, list[int]] = {u: [] for u in np.flatnonzero(closed).tolist()}
    for ee in p_edges:
        u, v = int(problem.src[ee]), int(problem.dst[ee])
        out[u].append(p_col[ee])
        rows.add([p_col[ee], v], [1.0, -1.0], -math.inf, 0.0)
        if has[v]:  # d[u] >= len(u) p
            rows.add([d_col[u], p_col[ee]], [1.0, -length[u]], 0.0, math.inf)
        else:       # d[u] - d[v] - M p >= len(u) - M
            big = length[u] + r
            rows.add([d_col[u], d_col[v], p_col[ee]], [1.0, -1.0, -big], length[u] - big,
                     math.inf)
    for u, cols_u in out.items():
        rows.add([*cols_u, u], [1.0] * len(cols_u) + [-1.0], 0.0, 0.0)
    return nxt


def _model(problem: PlanProblem, path_cap: int) -> tuple[
        np.ndarray, np.ndarray, np.ndarray, _Rows, int, int, float]:
    """Objective, integrality, upper bounds, rows; where ``z`` starts; how many ``x``; the
    largest tie-break a plan can carry (seconds)."""
    n = problem.n
    pieces = problem.pieces
    k = len(pieces.frames)
    e = len(problem.src)
    length = problem.length.astype(np.float64)
    x0, y0, z0 = 0, n, n + k
    nxt = z0 + e
    rows = _Rows()
    cost = [np.zeros(n), pieces.seconds.astype(np.float64), np.zeros(e)]
    integ = [np.ones(n), np.zeros(k), np.zeros(e)]
    upper = [np.ones(n), np.ones(k), np.ones(e)]
    for kk, i in zip(pieces.piece.tolist(), pieces.node.tolist(), strict=True):
        rows.add([y0 + kk, x0 + i], [1.0, -1.0], 0.0, math.inf)
    for ee, (u, v) in enumerate(zip(problem.src.tolist(), problem.dst.tolist(), strict=True)):
        rows.add([z0 + ee, x0 + u], [1.0, -1.0], -math.inf, 0.0)
        rows.add([z0 + ee, x0 + v], [1.0, -1.0], -math.inf, 0.0)
    # Every planned node has a way in and a way out (the cheapest connectivity rows).
    for ends in (problem.src, problem.dst):
        order = np.argsort(ends, kind="stable")
        bounds = np.searchsorted(ends[order], np.arange(n + 1))
        for u in range(n):
            edges = order[bounds[u]:bounds[u + 1]]
            rows.add(np.concatenate([z0 + edges, [x0 + u]]),
                     np.concatenate([np.ones(len(edges)), [-1.0]]), 0.0, math.inf)
    for has in problem.has.values():
        cols = np.flatnonzero(has)
        rows.add(x0 + cols, length[cols], float(problem.hold), math.inf)
        worst = response_frames(n, problem.src, problem.dst, problem.length, has)
        fast = _response_paths(problem, has, worst, path_cap)
        for u, paths in fast.items():
            # x[u] <= sum q[path], q[path] <= x[v] for v on it: one way planned whole.
            q_cols = list(range(nxt, nxt + len(paths)))
            nxt += len(paths)
            cost.append(np.zeros(len(paths)))
            integ.append(np.zeros(len(paths)))
            upper.append(np.ones(len(paths)))
            rows.add([*q_cols, x0 + int(u)], [1.0] * len(q_cols) + [-1.0], 0.0, math.inf)
            for col, path in zip(q_cols, paths, strict=True):
                for v in path:
                    rows.add([col, x0 + v], [1.0, -1.0], -math.inf, 0.0)
        slow = [u for u in np.flatnonzero(~has).tolist() if u not in fast]
        nxt = _pointer_rows(problem, has, worst, slow, rows, cost, integ, upper, nxt)
    budget = _budget_seconds(problem)
    if budget is not None:
        rows.add(y0 + np.arange(k), pieces.seconds, -math.inf, budget)
    c = np.concatenate(cost)
    # Tie-break: node i costs (i + 1) * eps more, all of them together under 0.4 frame.
    eps = 0.4 / problem.fps / max(1.0, n * (n + 1) / 2.0)
    c[x0:x0 + n] += eps * (np.arange(n) + 1.0)
    return c, np.concatenate(integ), np.concatenate(upper), rows, z0, n, eps * n * (n + 1) / 2.0


def _budget_seconds(problem: PlanProblem) -> float | None:
    """Seconds of reconstruction the budget leaves after pose estimation (fixed by capture)."""
    from fvvgraph.graph.budget import cost_estimate

    budget = problem.constraints.budget
    if budget is None:
        return None
    graph = problem.graph
    captured_seconds = sum(c.frames / c.fps for c in graph.clips)
    rates = problem.constraints.rates
    fixed = cost_estimate(captured_seconds, 0.0, graph.captured_frames, rates).pose_estimation
    return max(0.0, (budget - fixed) / rates.per_minute_reconstruction * 60.0) \
        if rates.per_minute_reconstruction > 0 else math.inf


def _components(problem: PlanProblem, chosen: np.ndarray) -> list[np.ndarray]:
    from scipy.sparse import csr_array
    from scipy.sparse.csgraph import connected_components

    n = problem.n
    s, t = problem.subgraph_edges(chosen)
    _, comp = connected_components(csr_array((np.ones(len(s)), (s, t)), shape=(n, n)),
                                   directed=True, connection="strong")
    return [np.flatnonzero(chosen & (comp == c)) for c in np.unique(comp[chosen]).tolist()]


def lp_bound(problem: PlanProblem, *, time_limit: float = 60.0, path_cap: int = 200) -> float:
    """A lower bound (seconds) on every plan's cost: the optimum of the MILP's LP relaxation.

    The model of :func:`solve_milp` with every integrality dropped and no connectivity cut is
    a relaxation of the plan problem, so its optimum (less the tie-break's largest share)
    bounds every plan from below; one LP solve, in far less time than branching takes on a
    large graph. 0 when HiGHS does not finish it within ``time_limit``.
    """
    from scipy.optimize import Bounds, milp

    if problem.n == 0:
        return 0.0
    c, _, upper, rows, _, _, tie = _model(problem, path_cap)
    res = milp(c, integrality=np.zeros(len(c)), bounds=Bounds(np.zeros(len(c)), upper),
               constraints=rows.matrix(len(c)),
               options={"time_limit": max(time_limit, 0.1), "disp": False})
    if res.status != 0 or res.fun is None or not np.isfinite(res.fun):
        return 0.0
    # HiGHS's optimum is feasible to its tolerance: a little below is still a bound.
    return max(0.0, float(res.fun) - tie - 1e-6 * max(1.0, abs(float(res.fun))))


def solve_milp(problem: PlanProblem, *, time_limit: float = 300.0, path_cap: int = 200,
               progress: Callable[[int], None] | None = None) -> MilpResult:
    """Solve ``problem`` exactly within ``time_limit`` seconds (see the module docstring)."""
    from scipy.optimize import Bounds, milp

    started = time.perf_counter()
    n = problem.n
    if n == 0:
        return MilpResult(None, "infeasible", math.inf, 0.0, 0, 0, 0, 0)
    c, integ, upper, rows, z0, nx_, tie = _model(problem, path_cap)
    bounds = Bounds(np.zeros(len(c)), upper)
    rounds = cuts = 0
    lower = 0.0
    while True:
        left = time_limit - (time.perf_counter() - started)
        if left <= 0:
            return MilpResult(None, "time limit", lower, time.perf_counter() - started, rounds,
                              cuts, len(c), len(rows.lo))
        res = milp(c, integrality=integ, bounds=bounds, constraints=rows.matrix(len(c)),
                   options={"time_limit": left, "mip_rel_gap": 0.0, "disp": False})
        rounds += 1
        if progress is not None:
            progress(1)
        if res.status == 2:
            return MilpResult(None, "infeasible", math.inf, time.perf_counter() - started,
                              rounds, cuts, len(c), len(rows.lo))
        bound = getattr(res, "mip_dual_bound", None)
        if bound is not None and np.isfinite(bound):
            lower = max(lower, float(bound) - tie)
        if res.x is None or res.status != 0:
            return MilpResult(None, "time limit", lower, time.perf_counter() - started, rounds,
                              cuts, len(c), len(rows.lo))
        chosen = np.asarray(res.x[:nx_]) > 0.5
        parts = _components(problem, chosen)
        log.debug("plan: solve %d: %d nodes, %d components", rounds, int(chosen.sum()),
                  len(parts))
        if len(parts) == 1:
            lower = max(lower, problem.pieces.seconds_of(chosen) * (1.0 - 1e-12) - 1e-9)
            return MilpResult(chosen, "optimal", lower, time.perf_counter() - started, rounds,
                              cuts, len(c), len(rows.lo))
        src, dst = problem.src, problem.dst
        for a, part in enumerate(parts):
            inside = np.zeros(n, dtype=bool)
            inside[part] = True
            leaving = np.flatnonzero(inside[src] & ~inside[dst])
            entering = np.flatnonzero(~inside[src] & inside[dst])
            i = int(part[0])
            for b, other in enumerate(parts):
                if a == b:
                    continue
                j = int(other[0])
                for edges in (leaving, entering):
                    rows.add(np.concatenate([z0 + edges, [i, j]]),
                             np.concatenate([np.ones(len(edges)), [-1.0, -1.0]]), -1.0,
                             math.inf)
                    cuts += 1
