"""``plan(graph, labels, ...)``: the cheapest frames to reconstruct, verified on the result.

The steps: the candidates (:mod:`~fvvgraph.graph.planning.problem`); an empty candidate set is
explained (:mod:`~fvvgraph.graph.planning.diagnose`) and raised as
:class:`~fvvgraph.errors.InfeasiblePlanError`; the exact MILP
(:mod:`~fvvgraph.graph.planning.milp`) when the problem is small enough and solves in time, else
the heuristic (:mod:`~fvvgraph.graph.planning.heuristic`) with the MILP's lower bound; the planned
graph (planned nodes, every allowed edge between them); every constraint measured on it by
:func:`fvvgraph.graph.quality.graph_quality` with the requirements ``fvvgraph quality`` would
check, so a plan that fails its own verification is never returned.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any

import networkx as nx
import numpy as np

from fvvgraph.errors import GraphError, InfeasiblePlanError, InputError
from fvvgraph.graph.budget import Budget, CostRates, frame_budget
from fvvgraph.graph.model import MotionGraph
from fvvgraph.graph.planning.constraints import PlanConstraints
from fvvgraph.graph.planning.problem import PlanProblem, hold_frames, make_problem

__all__ = ["BOUNDS", "METHODS", "Check", "Plan", "SolverReport", "plan", "planned_graph",
           "quality_requirements"]

log = logging.getLogger(__name__)

#: Values of :func:`plan`'s ``method``.
METHODS = ("auto", "milp", "heuristic")
#: Candidates above which ``method='auto'`` goes straight to the heuristic (the MILP's bound is
#: still computed within the time left).
AUTO_MILP_NODES = 3000
# Seconds of the time limit (at most a tenth of it) kept for measuring the plan on its graph.
_RESERVE = 15.0


@dataclass(frozen=True)
class Check:
    """One constraint measured on the planned graph."""

    constraint: str
    requirement: str
    measured: str
    holds: bool


@dataclass(frozen=True)
class SolverReport:
    """How the plan was found. Frames at the graph's rate; ``gap`` = (plan − bound) / plan."""

    method: str
    status: str
    frames: int
    lower_bound_frames: float
    gap: float
    seconds: float
    rounds: int
    cuts: int
    variables: int
    rows: int
    candidates: int
    candidate_edges: int
    graph_nodes: int
    removed: Mapping[str, int]
    #: What gives ``lower_bound_frames`` (:data:`BOUNDS`).
    lower_bound_by: str = "label minimum"


#: Where a plan's lower bound comes from, weakest first: the asked labels' frames alone; the LP
#: relaxation of the MILP (every integrality dropped, no connectivity cuts: a relaxation, so
#: its optimum bounds every plan); HiGHS's dual bound of the MILP after branching within the
#: time given; the exact solver's optimum.
BOUNDS = ("label minimum", "lp relaxation", "milp dual bound", "optimal plan")


@dataclass(frozen=True)
class Plan:
    """A reconstruction plan: the planned graph, what it costs, every constraint checked."""

    constraints: PlanConstraints
    graph: MotionGraph
    nodes: tuple[str, ...]
    budget: Budget
    checks: tuple[Check, ...]
    requirements: tuple[str, ...]
    in_a_row_seconds: Mapping[str, float]
    solver: SolverReport

    @property
    def holds(self) -> bool:
        return all(c.holds for c in self.checks)

    @property
    def frames(self) -> int:
        return self.budget.used_frames

    @property
    def share(self) -> float:
        return self.budget.used_frames / self.budget.captured_frames

    def quality_command(self, graph_path: str = "graph.json") -> str:
        """The ``fvvgraph quality`` command that checks the plan's constraints again."""
        jump = self.constraints.max_jump_mm
        return ("fvvgraph quality " + graph_path + f" --jump-limit {jump:g} "
                + " ".join(f"--require '{r}'" for r in self.requirements))

    def format(self, *, timing: bool = True) -> str:
        """The plan for people (``timing=False``: without the solver's seconds, for files)."""
        b = self.budget
        s = self.solver
        ranges = sum(len(t.ranges) for t in b.takes)
        lines = [f"plan: reconstruct {b.used_frames:,} of {b.captured_frames:,} captured frames "
                 f"({100 * self.share:.1f}%; {b.used_seconds:.1f} s of {b.captured_seconds:.1f} "
                 f"s) in {len(self.nodes)} nodes, {ranges} ranges (handles of {b.handles} "
                 f"frames)"]
        lines += b.range_lines()
        lines.append(b.cost.format())
        lines.append("constraints, measured on the planned graph:")
        for c in self.checks:
            lines.append(f"  {c.constraint:<34} {c.measured:<30} "
                         f"{'holds' if c.holds else 'FAILS'}")
        rows = ", ".join(f"{k} {'for ever' if math.isinf(v) else f'{v:.1f} s'}"
                         for k, v in self.in_a_row_seconds.items())
        lines.append(f"longest a walk shows each label in a row: {rows}")
        bound = (f"lower bound {s.lower_bound_frames:,.0f} frames ({s.lower_bound_by}), gap "
                 f"{100 * s.gap:.2f}%")
        took = f"{s.seconds:.1f} s, " if timing else ""
        lines.append(f"solver: {s.method}, {s.status}, {bound}; {took}"
                     f"{s.rounds} solve(s), {s.cuts} connectivity cuts; {s.candidates} of "
                     f"{s.graph_nodes} nodes could be planned")
        return "\n".join(lines)


def quality_requirements(constraints: PlanConstraints, hold_frames_: int,
                         with_clips: bool) -> tuple[str, ...]:
    """The ``fvvgraph quality --require`` texts that state ``constraints``."""
    reqs = ["components==1", "reachable=" + ",".join(constraints.labels)]
    reqs += [f"label_frames[{lab}]>={hold_frames_}" for lab in constraints.labels]
    reqs += [f"response_s[{lab}]<={constraints.response_seconds:g}"
             for lab in constraints.labels]
    if with_clips:
        reqs.append(f"jump[max]<={constraints.max_jump_mm:g}")
    return tuple(reqs)


def planned_graph(problem: PlanProblem, chosen: np.ndarray, *,
                  source: str | None = None) -> MotionGraph:
    """The planned nodes of ``problem`` and every allowed edge between them, as a graph."""
    g = problem.graph.nx
    keep = [problem.nodes[i] for i in np.flatnonzero(chosen).tolist()]
    sub = nx.DiGraph()
    sub.add_nodes_from((v, dict(g.nodes[v])) for v in keep)
    s, t = problem.subgraph_edges(chosen)
    for a, b in zip(s.tolist(), t.tolist(), strict=True):
        u, v = problem.nodes[a], problem.nodes[b]
        sub.add_edge(u, v, **dict(g.edges[u, v]))
    parameters = dict(problem.graph.parameters)
    parameters["plan"] = {"source": source, **problem.constraints.to_dict(),
                          "jump_measure": problem.jump_measure}
    return problem.graph.replace(sub, parameters=parameters)


def _checks(p: PlanProblem, graph: MotionGraph, clips: Any,
            budget: Budget) -> tuple[tuple[Check, ...], tuple[str, ...]]:
    from fvvgraph.graph.quality import check_requirements, graph_quality

    c = p.constraints
    jump = float(c.max_jump_mm or 0.0)
    report = graph_quality(graph, list(c.labels), clips=clips, jump_limit_mm=jump)
    reqs = quality_requirements(c, p.hold, clips is not None)
    failures = check_requirements(report, reqs)
    checks = [Check("strongly connected", "one component",
                    f"{report.components} component(s)", report.components == 1)]
    for q in report.labels:
        checks.append(Check(f"label '{q.label}' frames", f">= {p.hold} ({c.min_label_seconds:g} s)",
                            f"{q.frames} ({q.frames / p.fps:.1f} s)", q.frames >= p.hold))
    for q in report.labels:
        worst = q.response_worst / report.fps
        checks.append(Check(f"response to '{q.label}'", f"<= {c.response_seconds:g} s",
                            f"{worst:.2f} s (mean {q.response_mean / report.fps:.2f} s)",
                            worst <= c.response_seconds and q.reachable_share == 1.0))
    if report.cuts is not None:
        got = report.cuts["jump_mm"]["max"]
        checks.append(Check("jump at the cut", f"<= {jump:g} mm per joint",
                            "no transitions" if got is None else f"max {got:.1f} mm",
                            got is None or got <= jump + 1e-9))
    else:
        per_joint = [float(d or 0.0) for _, _, d in graph.nx.edges(data="cost_per_joint_mm")]
        got = max(per_joint, default=0.0)
        checks.append(Check("transition score", f"<= {jump:g} mm per joint",
                            f"max {got:.1f} mm (no clips: the detector's score)",
                            got <= jump + 1e-9))
    if c.budget is not None:
        cur = budget.cost.currency
        checks.append(Check("budget", f"<= {cur}{c.budget:,.0f}", f"{cur}{budget.cost.total:,.0f}",
                            budget.cost.total <= c.budget + 1e-6))
    if failures and all(ch.holds for ch in checks):
        checks.append(Check("fvvgraph quality", "every requirement", "; ".join(failures), False))
    return tuple(checks), reqs


def _in_a_row(p: PlanProblem, chosen: np.ndarray) -> dict[str, float]:
    s, t = p.subgraph_edges(chosen)
    return {lab: hold_frames(p.n, s, t, p.length, has & chosen) / p.fps
            for lab, has in p.has.items()}


def plan(graph: MotionGraph, labels: Sequence[str], *, min_label: float = 2.0,
         response: float = 3.0, max_jump_mm: float | None = None, budget: float | None = None,
         rates: CostRates | None = None, handles: int | None = None, clips: Any = None,
         method: str = "auto", time_limit: float = 300.0, source: str | None = None,
         progress: Callable[[int], None] | None = None) -> Plan:
    """The cheapest set of frame ranges of ``graph`` that still makes the character whole.

    Parameters
    ----------
    graph : MotionGraph
        Usually the pruned graph of ``fvvgraph build``.
    labels : sequence of str
        Labels the character must offer.
    min_label : float, seconds
        Frames of each label the plan must hold, together.
    response : float, seconds
        Worst time from any planned frame to the first frame of each label.
    max_jump_mm : float, millimetres per joint, optional
        Transitions jumping more at the cut are not used (default: the graph's cut-check limit).
    budget : float, currency, optional
        The plan's total cost may not exceed it.
    rates : CostRates, optional
        Prices (default: the paper's).
    handles : int, frames, optional
        Frames reconstructed each side of each range (default: the graph's longest blend).
    clips : mapping of name to Clip, or sequence of Clip, optional
        The graph's clips: jumps are then measured at the cut and verified (``jump[max]``);
        without them the detector's score per joint stands in.
    method : {'auto', 'milp', 'heuristic'}
        ``'auto'``: the exact MILP up to :data:`AUTO_MILP_NODES` candidates, the heuristic
        (with the MILP's bound in the time left) beyond it or when the MILP runs out of time.
    time_limit : float, seconds
        For the whole search.
    source : str, optional
        Where ``graph`` came from (written into the planned graph's parameters).
    progress : callable, optional
        Called with 1 after each solve or heuristic step.

    Returns
    -------
    Plan

    Raises
    ------
    InfeasiblePlanError
        When no plan meets the constraints; the message names the constraint and what would
        make it feasible.
    """
    if method not in METHODS:
        raise InputError(f"plan: 'method' must be one of {list(METHODS)}, got {method!r}")
    if not (math.isfinite(time_limit) and time_limit > 0):
        raise InputError(f"plan: 'time_limit' must be > 0 seconds, got {time_limit!r}")
    started = time.perf_counter()
    # Measuring the plan on its graph comes after the search, within the same time.
    deadline = started + time_limit - min(_RESERVE, 0.1 * time_limit)

    def left() -> float:
        return deadline - time.perf_counter()

    constraints = PlanConstraints(tuple(labels), min_label, response, max_jump_mm, budget,
                                  rates or CostRates(), handles)
    problem = make_problem(graph, constraints, clips)
    if problem.n == 0:
        from fvvgraph.graph.planning.diagnose import diagnose

        raise InfeasiblePlanError(diagnose(problem))
    from fvvgraph.graph.planning.heuristic import shrink_plan
    from fvvgraph.graph.planning.milp import lp_bound, solve_milp

    chosen = None
    status = "time limit"
    lower, lower_by = 0.0, BOUNDS[0]
    stats = (0, 0, 0, 0)
    used = "milp"
    if method == "heuristic" or (method == "auto" and problem.n > AUTO_MILP_NODES):
        used = "heuristic"
        # Beyond the exact range, pointer rows only: a weaker relaxation, built in seconds.
        cap = 0 if problem.n > AUTO_MILP_NODES else 200
        # The LP relaxation first (a bound however the MILP fares), then the plan, then
        # branching for a better bound in the time left.
        relaxed = lp_bound(problem, time_limit=max(left() / 4, 1.0), path_cap=cap)
        if relaxed > 0:
            lower, lower_by = relaxed, BOUNDS[1]
        chosen = shrink_plan(problem, time_limit=max(left() / 2, 1.0), progress=progress)
        bound = solve_milp(problem, time_limit=max(left(), 1.0), path_cap=cap,
                           progress=progress)
        if bound.lower_bound > lower:
            lower, lower_by = bound.lower_bound, BOUNDS[2]
        stats = (bound.rounds, bound.cuts, bound.variables, bound.rows)
        if bound.chosen is not None and (chosen is None or problem.pieces.seconds_of(
                bound.chosen) <= problem.pieces.seconds_of(chosen)):
            chosen, used = bound.chosen, "milp"
        status = "optimal" if bound.status == "optimal" else "heuristic"
        if bound.status == "infeasible":
            chosen = None
    else:
        # The exact solver first, leaving the heuristic a share of the time should it not
        # finish (--method milp: all of it).
        share = 1.0 if method == "milp" else 0.75
        # The LP relaxation first: HiGHS, stopped by the time limit, may report a dual bound
        # below the LP's, or none at all on a large problem, while the LP alone solves in a
        # fraction of the time the MILP is given.
        relaxed = lp_bound(problem, time_limit=max(left() / 3, 1.0)) if method == "auto" \
            else 0.0
        result = solve_milp(problem, time_limit=max(left() * share, 1.0), progress=progress)
        lower = result.lower_bound
        lower_by = BOUNDS[3] if result.status == "optimal" else BOUNDS[2]
        if relaxed > lower and result.status != "optimal":
            lower, lower_by = relaxed, BOUNDS[1]
        stats = (result.rounds, result.cuts, result.variables, result.rows)
        chosen, status = result.chosen, result.status
        if result.status == "time limit" and method == "auto":
            used = "heuristic"
            chosen = shrink_plan(problem, time_limit=max(1.0, left()), progress=progress)
            status = "heuristic"
    if chosen is None and status == "time limit":
        raise GraphError(f"plan: the exact solver found no plan within {time_limit:g} s "
                         f"({problem.n} candidate nodes); allow more time (--time-limit) or "
                         "use --method auto or heuristic")
    if chosen is None and constraints.budget is not None:
        # Perhaps only the budget is in the way: find the cheapest plan without it.
        free = replace(problem, constraints=replace(problem.constraints, budget=None))
        unbounded = solve_milp(free, time_limit=max(1.0, time_limit / 4)).chosen
        if unbounded is None:
            unbounded = shrink_plan(free, time_limit=max(1.0, time_limit / 4))
        if unbounded is not None:
            raise InfeasiblePlanError(_budget_check(problem, unbounded) or "budget: no plan fits")
    if chosen is None:
        from fvvgraph.graph.planning.diagnose import diagnose

        raise InfeasiblePlanError(diagnose(problem))
    cost_budget = _budget_check(problem, chosen)
    if cost_budget is not None:
        raise InfeasiblePlanError(cost_budget)
    planned = planned_graph(problem, chosen, source=source)
    budget_ = frame_budget(planned, handles=problem.constraints.handles,
                           rates=problem.constraints.rates)
    checks, reqs = _checks(problem, planned, clips, budget_)
    frames = budget_.used_frames
    fps = problem.fps
    solved = math.ceil(lower * fps - 1e-6) if lower > 0 else 0.0
    if solved <= _label_bound(problem):
        lower_by = BOUNDS[0]
    lower_frames = min(float(frames), max(_label_bound(problem), solved))
    gap = (frames - lower_frames) / frames if frames else 0.0
    if status == "optimal":
        gap = max(0.0, gap)
    report = SolverReport(used if status != "optimal" else "milp", status, frames, lower_frames,
                          gap, time.perf_counter() - started, *stats, problem.n,
                          len(problem.src), graph.nx.number_of_nodes(), dict(problem.removed),
                          lower_by)
    result_plan = Plan(problem.constraints, planned, tuple(planned.nx.nodes), budget_, checks,
                       reqs, _in_a_row(problem, chosen), report)
    if not result_plan.holds:
        failed = "; ".join(f"{c.constraint}: {c.measured}" for c in checks if not c.holds)
        raise RuntimeError(f"the plan failed its own verification ({failed}): a bug in the "
                           "planner, please report it")
    return result_plan


def _label_bound(problem: PlanProblem) -> float:
    """Frames every plan reconstructs at least: the label minimum of each asked label, summed
    when no node carries two asked labels (else the largest one)."""
    has = np.array(list(problem.has.values()))
    if has.size == 0:
        return 0.0
    disjoint = bool(np.all(has.sum(axis=0) <= 1))
    return float(problem.hold * (len(has) if disjoint else 1))


def _budget_check(problem: PlanProblem, chosen: np.ndarray) -> str | None:
    """The reason a budget rules the plan out (None when it does not)."""
    c = problem.constraints
    if c.budget is None:
        return None
    from fvvgraph.graph.budget import cost_estimate

    g = problem.graph
    seconds = problem.pieces.seconds_of(chosen)
    est = cost_estimate(sum(x.frames / x.fps for x in g.clips), seconds, g.captured_frames,
                        c.rates)
    if est.total <= c.budget + 1e-6:
        return None
    cur = c.rates.currency
    return (f"budget: the cheapest plan meeting the other constraints costs {cur}{est.total:,.0f} "
            f"(reconstruction {cur}{est.reconstruction:,.0f} + pose estimation "
            f"{cur}{est.pose_estimation:,.0f}), more than {cur}{c.budget:,.0f} (--budget "
            f"{cur}{math.ceil(est.total):,} would be feasible)")


