"""A plan for graphs too large to solve exactly in the time given: shrink a feasible set.

1. Start from a feasible set: a strongly connected part of the candidates, run through the
   candidates' fixpoint (:func:`~fvvgraph.graph.planning.problem.fixpoint`) on its own until it is
   one component that holds every constraint (the cheapest such part).
2. Drop whole takes, then whole clips, then single nodes, largest saving first: without them,
   the fixpoint removes whatever can no longer respond or stay connected; the result is kept
   when it is still one feasible component and cheaper. Passes over the nodes repeat until
   none saves anything. (Takes and clips first: a day of footage repeats itself, and one
   trial that drops a take saves what hundreds of single-node trials would.)

Every set it keeps is feasible (the fixpoint only keeps nodes meeting every constraint, and one
component is strongly connected), so the plan is valid; how far from optimal it is, the MILP's
lower bound says (:mod:`~fvvgraph.graph.planning.milp`).
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from fvvgraph.graph.planning.problem import PlanProblem, fixpoint

__all__ = ["feasible_core", "shrink_plan"]


def _components(problem: PlanProblem, alive: np.ndarray) -> list[np.ndarray]:
    from scipy.sparse import csr_array
    from scipy.sparse.csgraph import connected_components

    n = problem.n
    s, t = problem.subgraph_edges(alive)
    _, comp = connected_components(csr_array((np.ones(len(s)), (s, t)), shape=(n, n)),
                                   directed=True, connection="strong")
    return [alive & (comp == c) for c in np.unique(comp[alive]).tolist()]


def feasible_core(problem: PlanProblem, alive: np.ndarray) -> np.ndarray | None:
    """The cheapest single strongly connected feasible set inside ``alive (N,) bool``, or None."""
    has = list(problem.has.values())
    best: np.ndarray | None = None
    pending = [alive]
    while pending:
        mask, _ = fixpoint(problem.n, problem.src, problem.dst, problem.length, has,
                           problem.hold, problem.response, alive=pending.pop())
        if not mask.any():
            continue
        parts = _components(problem, mask)
        if len(parts) == 1:
            if best is None or problem.pieces.seconds_of(mask) < problem.pieces.seconds_of(best):
                best = mask
            continue
        pending += parts
    return best


def shrink_plan(problem: PlanProblem, *, time_limit: float = 60.0,
                start: np.ndarray | None = None,
                progress: Callable[[int], None] | None = None) -> np.ndarray | None:
    """A feasible plan (``(N,) bool``) found by the module's heuristic within ``time_limit``
    seconds (the last feasible set when time runs out), or None when there is none."""
    started = time.perf_counter()
    chosen = feasible_core(problem, np.ones(problem.n, dtype=bool) if start is None else start)
    if chosen is None:
        return None
    pieces = problem.pieces
    graph = problem.graph
    takes = np.array([graph.clips[c].take_name for c in problem.clip.tolist()], dtype=object)
    for key in (takes, problem.clip):
        for value in sorted(set(key.tolist()), key=str):
            if time.perf_counter() - started >= time_limit:
                break
            group = (key == value) & chosen
            if not group.any() or group.sum() == chosen.sum():
                continue
            core = feasible_core(problem, chosen & ~group)
            if core is not None and pieces.seconds_of(core) < pieces.seconds_of(chosen) - 1e-12:
                chosen = core
            if progress is not None:
                progress(1)
    improved = True
    while improved and time.perf_counter() - started < time_limit:
        improved = False
        cost = pieces.seconds_of(chosen)
        members = np.flatnonzero(chosen)
        saving = np.empty(len(members))
        for k, i in enumerate(members.tolist()):
            trial = chosen.copy()
            trial[i] = False
            saving[k] = cost - pieces.seconds_of(trial)
        for i in members[np.argsort(-saving, kind="stable")].tolist():
            if time.perf_counter() - started >= time_limit:
                break
            if not chosen[i]:
                continue
            trial = chosen.copy()
            trial[i] = False
            core = feasible_core(problem, trial)
            if core is not None and pieces.seconds_of(core) < pieces.seconds_of(chosen) - 1e-12:
                chosen = core
                improved = True
            if progress is not None:
                progress(1)
    return chosen
