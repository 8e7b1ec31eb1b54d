"""Why no plan exists, and what would make one: the constraint to relax, and by how much.

The candidates' fixpoint (:func:`~fvvgraph.graph.planning.problem.fixpoint`) is monotone in every
limit — a larger jump limit, a smaller label minimum or a slower response only keeps more
nodes — so the least limit that leaves candidates is found by bisection, one constraint at a
time in the order a designer would relax them: transitions first (which labels the allowed
cuts cannot join, and the jump that would), then the label minimum, then the response.
An empty fixpoint is a proof that no plan exists; the figure given is the least value for
which candidates exist (a plan then exists unless strong connectivity and response together
still exclude one, which the solver reports).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

from fvvgraph.graph.planning.problem import PlanProblem, WholeGraph, fixpoint

__all__ = ["diagnose"]


def _alive(whole: WholeGraph, max_jump: float, hold: int, response: float,
           has: tuple[np.ndarray, ...] | None = None) -> np.ndarray:
    keep = whole.jump <= max_jump + 1e-9
    mask, _ = fixpoint(len(whole.nodes), whole.src[keep], whole.dst[keep], whole.length,
                       whole.has if has is None else has, hold, response)
    return mask


def _feasible(whole: WholeGraph, max_jump: float, hold: int, response: float,
              has: tuple[np.ndarray, ...] | None = None) -> bool:
    """Whether candidates exist under these limits."""
    return bool(_alive(whole, max_jump, hold, response, has).any())


def _least(values: Sequence[float], ok: Callable[[float], bool]) -> float | None:
    """The smallest of sorted ``values`` with ``ok(value)`` true (monotone), or None."""
    lo, hi = 0, len(values)
    if hi == 0 or not ok(values[-1]):
        return None
    while lo < hi:
        mid = (lo + hi) // 2
        if ok(values[mid]):
            hi = mid
        else:
            lo = mid + 1
    return values[lo]


def _labels_joined(whole: WholeGraph, max_jump: float, labels: tuple[str, ...]) -> list[str]:
    """Asked labels outside the best strongly connected part the allowed edges make."""
    from scipy.sparse import csr_array
    from scipy.sparse.csgraph import connected_components

    n = len(whole.nodes)
    keep = whole.jump <= max_jump + 1e-9
    s, t = whole.src[keep], whole.dst[keep]
    _, comp = connected_components(csr_array((np.ones(len(s)), (s, t)), shape=(n, n)),
                                   directed=True, connection="strong")
    best: list[str] = list(labels)
    for c in np.unique(comp).tolist():
        members = comp == c
        missing = [lab for lab, h in zip(labels, whole.has, strict=True) if not (h & members).any()]
        if len(missing) < len(best):
            best = missing
    return best


def diagnose(problem: PlanProblem) -> str:
    """A sentence saying which constraint leaves no plan and what would make it feasible."""
    whole = problem.whole
    c = problem.constraints
    fps = problem.fps
    labels = c.labels
    jump = float(c.max_jump_mm or 0.0)
    hold, response = problem.hold, problem.response
    free = math.inf
    if not _feasible(whole, free, 0, free):
        missing = _labels_joined(whole, free, labels)
        return (f"no strongly connected part of the graph holds every asked label, even with "
                f"every transition of the graph: {', '.join(map(repr, missing))} cannot be "
                f"joined to the rest; capture more takes, or plan without them")
    if not _feasible(whole, jump, 0, free):
        missing = _labels_joined(whole, jump, labels)
        jumps = sorted({float(x) for x in whole.jump.tolist() if x > jump})
        best = _least(jumps, lambda j: _feasible(whole, j, 0, free))
        what = " and ".join(map(repr, missing)) or "the asked labels"
        tail = (f": best {best:.1f} mm (--max-jump {math.ceil(best * 10) / 10:g}mm would be "
                f"feasible)" if best is not None else "")
        return (f"{what} {'is' if len(missing) == 1 else 'are'} reachable only through "
                f"transitions above {jump:g} mm per joint{tail}")
    if not _feasible(whole, jump, hold, free):
        # The most of each label one strongly connected part offers.
        cap = int(whole.length.sum())
        most = _least([float(h) for h in range(cap + 1)],
                      lambda h: not _feasible(whole, jump, int(h) + 1, free))
        worst = [lab for lab, h in zip(labels, whole.has, strict=True)
                 if not _feasible(whole, jump, hold, free, (h,))] or list(labels)
        most_s = (most or 0) / fps
        return (f"label {', '.join(map(repr, worst))}: no strongly connected part of the graph "
                f"holds {c.min_label_seconds:g} s of it; the most any plan can hold of every "
                f"label is {most_s:.2f} s (--min-label {math.floor(most_s * 100) / 100:g}s "
                f"would be feasible)")
    if not _feasible(whole, jump, hold, response):
        cap = int(whole.length.sum())
        least = _least([float(r) for r in range(cap + 1)],
                       lambda r: _feasible(whole, jump, hold, r))
        alone = [lab for lab, h in zip(labels, whole.has, strict=True)
                 if not _feasible(whole, jump, hold, response, (h,))]
        which = (f"no plan reaches {' or '.join(map(repr, alone))} within "
                 f"{c.response_seconds:g} s from everywhere" if alone else
                 f"no plan reaches every asked label within {c.response_seconds:g} s from "
                 f"everywhere")
        fastest = (least or 0.0) / fps
        more = ""
        if np.any(whole.jump > jump) and _feasible(whole, free, hold, response):
            jumps = sorted({float(x) for x in whole.jump.tolist() if x > jump})
            best = _least(jumps, lambda j: _feasible(whole, j, hold, response))
            if best is not None:
                more = f", or --max-jump {math.ceil(best * 10) / 10:g}mm"
        return (f"response: {which}; the fastest response any plan can give to every label "
                f"with transitions up to {jump:g} mm per joint is {fastest:.2f} s (--response "
                f"{math.ceil(fastest * 100) / 100:g}s would be feasible{more})")
    return ("strong connectivity and response together admit no plan, though each constraint "
            "alone does: relax --response or --max-jump")
