"""On set: the verdict on a take, seconds after its skeleton is ready.

A director needs to know, before the performer leaves the volume, whether to shoot another take
and what. :func:`add_take` adds the take's clips to the on-set library (the match library of
:class:`~fvvgraph.detector.matching.engine.library.MatchLibrary` and the plan history of
:mod:`~fvvgraph.graph.planning.onset`, in one folder), builds the graph of everything filmed so
far, plans it, and compares with the library's previous plan. The :class:`Verdict` says:

- the labels the take newly covers (asked labels the graph offers now and did not before);
- the transitions it adds into the existing graph — every transition from or into one of its
  clips — and their quality: the cut check's jump in millimetres per joint;
- the plan's change: frames to reconstruct and their cost, priced as ``fvvgraph budget``
  prices them, and how many of them the new take gives;
- what is still missing, as instructions: a label the graph lacks ("shoot a stop"), a label
  with too little material, a label not reached fast enough from another ("no stop within
  3 s of the walks: shoot a stop from a walk"), or the plan's own reason when none exists;
- or, when the take changed nothing, that it added nothing.

:func:`draw_verdict` makes the picture a director reads at a glance: the takes' timelines with
the planned frames (the new take's highlighted), and the labels as a graph with the new take's
transitions drawn apart.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from fvvgraph.clip import Clip
from fvvgraph.graph.model import MotionGraph, graph_arrays

__all__ = ["AddedTransition", "PlanState", "Verdict", "add_take", "draw_verdict",
           "missing_instructions", "take_verdict"]


@dataclass(frozen=True)
class AddedTransition:
    """A transition from or into a clip of the new take."""

    source: str
    target: str
    source_label: str
    target_label: str
    jump_mm: float | None  # the cut check's jump (None: the graph was built without it)


@dataclass(frozen=True)
class PlanState:
    """The library's plan at one moment: frames and cost, or why there is none."""

    feasible: bool
    frames: int = 0
    cost: float = 0.0
    currency: str = "£"
    frames_by_take: Mapping[str, int] = field(default_factory=dict)
    reason: str | None = None

    @classmethod
    def from_history(cls, entry: Mapping[str, Any]) -> PlanState:
        """The state as :func:`~fvvgraph.graph.planning.onset.update_library` recorded it."""
        frames = {str(k): int(v) for k, v in dict(entry.get("frames") or {}).items()}
        feasible = bool(entry.get("feasible"))
        return cls(feasible, sum(frames.values()), float(entry.get("cost") or 0.0),
                   str(entry.get("currency") or "£"), frames, entry.get("reason"))

    def format(self) -> str:
        if not self.feasible:
            return f"no plan ({self.reason})"
        return f"{self.frames:,} frames, {self.currency}{self.cost:,.0f}"


@dataclass(frozen=True)
class Verdict:
    """What a take brought to the library (see the module docstring)."""

    takes: tuple[str, ...]
    frames: int
    asked: tuple[str, ...]
    labels_new: tuple[str, ...]
    labels_gained: tuple[str, ...]
    transitions: tuple[AddedTransition, ...]
    before: PlanState | None
    after: PlanState
    instructions: tuple[str, ...]

    @property
    def adds_nothing(self) -> bool:
        """No new label, no transition into the graph, no change to the plan."""
        # Frames, not money: every take filmed adds its capture and 2D costs to the budget.
        same_plan = self.before is not None and (
            self.before.feasible == self.after.feasible
            and _planned(self.before) == _planned(self.after))
        return not self.labels_gained and not self.transitions and same_plan

    @property
    def planned_from_new(self) -> int:
        """Frames of the plan taken from the takes the new clips belong to."""
        return sum(self.after.frames_by_take.get(t, 0) for t in self.takes)

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["adds_nothing"] = self.adds_nothing
        d["planned_from_new"] = self.planned_from_new
        return d

    def format(self, *, per_label_pair: bool = True) -> str:
        """The verdict for people (``per_label_pair=False``: the transitions' count and jumps
        only, not a line per pair of labels)."""
        lines = [f"take {', '.join(self.takes)} ({self.frames:,} frames)"]
        if self.adds_nothing:
            lines.append("verdict: it adds nothing — no new label, no transition into the "
                         "graph, the plan unchanged")
        if self.labels_new:
            lines.append(f"labels newly covered: {', '.join(self.labels_new)}")
        other = [x for x in self.labels_gained if x not in self.labels_new]
        if other:
            lines.append(f"labels the graph gained (not asked): {', '.join(other)}")
        if self.transitions:
            jumps = [t.jump_mm for t in self.transitions if t.jump_mm is not None]
            fig = (f"; jump at the cut median {np.median(jumps):.1f}, max {max(jumps):.1f} mm "
                   f"per joint" if jumps else "")
            lines.append(f"transitions into the graph: {len(self.transitions)}{fig}")
            pairs: dict[tuple[str, str], list[float | None]] = {}
            for t in self.transitions:
                pairs.setdefault((t.source_label, t.target_label), []).append(t.jump_mm)
            for (a, b), js in sorted(pairs.items()) if per_label_pair else ():
                known = [j for j in js if j is not None]
                best = f", best {min(known):.1f} mm" if known else ""
                lines.append(f"  {a} -> {b}: {len(js)}{best}")
        elif not self.adds_nothing:
            lines.append("transitions into the graph: none")
        before = "nothing filmed before" if self.before is None else self.before.format()
        lines.append(f"plan: {before} -> {self.after.format()}")
        if self.after.feasible:
            lines.append(f"  {self.planned_from_new:,} of the planned frames come from this "
                         f"take")
            if self.before is not None and self.before.feasible:
                delta = self.after.cost - self.before.cost
                c = self.after.currency
                lines.append("  " + (f"{c}{-delta:,.0f} saved" if delta < 0 else
                                     f"{c}{delta:,.0f} more" if delta > 0 else
                                     "the same cost"))
        if self.instructions:
            lines.append("still missing:")
            lines += [f"  - {x}" for x in self.instructions]
        else:
            lines.append("nothing missing: every asked label is planned within the limits")
        return "\n".join(lines)


def _planned(state: PlanState) -> dict[str, int]:
    return {take: n for take, n in state.frames_by_take.items() if n}


def _node_label(graph: MotionGraph, node: str) -> str:
    labels = graph.nx.nodes[node]["labels"]
    return labels[0] if labels else "(none)"


def _added_transitions(graph: MotionGraph, added: set[str],
                       clips: Any) -> tuple[AddedTransition, ...]:
    from fvvgraph.graph.cuts import cut_jumps

    edges = []
    for u, v, d in graph.nx.edges(data=True):
        if d["kind"] != "transition":
            continue
        if graph.nx.nodes[u]["clip"] in added or graph.nx.nodes[v]["clip"] in added:
            edges.append((u, v))
    edges.sort()
    jumps = cut_jumps(graph, clips, edges) if clips is not None and edges else None
    return tuple(AddedTransition(u, v, _node_label(graph, u), _node_label(graph, v),
                                 None if jumps is None else round(float(jumps[k]), 2))
                 for k, (u, v) in enumerate(edges))


def _seconds(frames: float, fps: float) -> str:
    return "never" if math.isinf(frames) else f"{frames / fps:.1f} s"


def missing_instructions(graph: MotionGraph, labels: Sequence[str], *, min_label: float,
                         response: float, plan: PlanState,
                         takes: Sequence[str] | None = None) -> tuple[str, ...]:
    """What the director should shoot next, as sentences (empty: nothing is missing).

    Parameters
    ----------
    graph : MotionGraph
        Everything filmed so far.
    labels : sequence of str
        The labels the character must offer.
    min_label, response : float, seconds
        As for :func:`~fvvgraph.graph.planning.solve.plan`.
    plan : PlanState
        The plan found (or why none was).
    takes : sequence of str, optional
        The takes to report if the cut check left them out of the graph (default: all).
    """
    from scipy.sparse.csgraph import dijkstra

    fps = graph.clips[0].fps if graph.clips else 30.0
    out: list[str] = []
    have = set(graph.labels)
    for label in labels:
        if label not in have:
            out.append(f"no '{label}' in the graph: shoot a {label}")
    arrays = graph_arrays(graph)
    n = len(arrays.nodes)
    length = arrays.length.astype(np.float64)
    node_labels = [set(graph.nx.nodes[v]["labels"]) for v in arrays.nodes]
    # Frames from a node's first frame to the first frame of a labelled node, along the graph
    # (the response a player gives when asked at the node's start); a label pair is missing
    # when no node of the one reaches the other in time, which no plan can mend.
    rev = arrays.adjacency(length[arrays.src], transpose=True) if n else None
    for label in labels:
        if label not in have:
            continue
        has = np.array([label in x for x in node_labels], dtype=bool)
        seconds = float(length[has].sum()) / fps
        if seconds < min_label:
            out.append(f"only {seconds:.1f} s of '{label}' (the plan needs {min_label:g} s): "
                       f"shoot more {label}")
        reach = dijkstra(rev, directed=True, indices=np.flatnonzero(has), min_only=True) \
            if n else np.zeros(0)
        for other in labels:
            if other == label or other not in have:
                continue
            from_other = np.array([other in x for x in node_labels], dtype=bool) & ~has
            if not from_other.any():
                continue
            # The best any plan could do from this label: its quickest node.
            best = float(np.min(reach[from_other]))
            if best / fps > response:
                out.append(f"no '{label}' reachable within {response:g} s of any {other} "
                           f"(quickest {_seconds(best, fps)}): shoot a {label} from a "
                           f"{other}")
    for x in graph.parameters.get("build", {}).get("left_out") or ():
        if x["kind"] != "take" or (takes is not None and x["name"] not in takes):
            continue
        best = x.get("best")
        limit = graph.parameters["build"].get("max_jump_mm")
        how = ("no match point joins it to the rest" if best is None else
               f"its best cut into the rest jumps {best['jump_mm']:.1f} mm per joint, over "
               f"the {limit:g} mm limit")
        out.append(f"take {x['name']} joins the graph nowhere ({how}), so none of its "
                   f"frames can be planned: shoot it again, starting or ending in a pose the "
                   f"library holds")
    if not plan.feasible and plan.reason and not out:
        out.append(f"no plan yet: {plan.reason}")
    return tuple(out)


def take_verdict(graph: MotionGraph, added: Sequence[str], labels: Sequence[str], *,
                 before: PlanState | None, before_labels: Sequence[str], after: PlanState,
                 min_label: float, response: float, clips: Any = None) -> Verdict:
    """Compare the library after a take with its previous state.

    Parameters
    ----------
    graph : MotionGraph
        The library's graph with the new takes.
    added : sequence of str
        The names of the clips just added (of one take or several; a take may also come in
        parts, its clips added at different times).
    labels : sequence of str
        The asked labels.
    before : PlanState or None
        The previous plan (None: the library was empty).
    before_labels : sequence of str
        The previous graph's labels.
    after : PlanState
        The plan with the new takes.
    clips : mapping of name to Clip, optional
        The graph's clips: the new transitions' jumps are measured at the cut (else None).
    """
    new = set(added)
    takes = tuple(dict.fromkeys(c.take_name for c in graph.clips if c.name in new))
    frames = sum(c.frames for c in graph.clips if c.name in new)
    had = set(before_labels)
    gained = tuple(x for x in graph.labels if x not in had)
    newly = tuple(x for x in labels if x in graph.labels and x not in had)
    return Verdict(takes, int(frames), tuple(labels), newly, gained,
                   _added_transitions(graph, new, clips), before, after,
                   missing_instructions(graph, labels, min_label=min_label, response=response,
                                        plan=after, takes=takes))


def add_take(folder: str | os.PathLike[str], clips: Sequence[Clip], labels: Sequence[str], *,
             preset: str = "default", threshold: str = "40mm", min_label: float = 2.0,
             response: float = 3.0, max_jump_mm: float | None = None,
             time_limit: float = 20.0, rates: Any = None) -> tuple[Verdict, MotionGraph, Any]:
    """Add a take's clips to the on-set library in ``folder`` and judge it.

    Parameters
    ----------
    folder : path
        The on-set library (created on the first take).
    clips : sequence of Clip
        The new take's clips (one take, or several filmed together).
    labels : sequence of str
        The labels the character must offer.
    preset, threshold : str
        The match library's, when it is created (an existing one keeps its own).
    min_label, response : float, seconds
        The plan's constraints.
    max_jump_mm : float, millimetres per joint, optional
        The cut check of the graph and the plan (default: the threshold's millimetres).
    time_limit : float, seconds
        For the plan's search.

    Returns
    -------
    (Verdict, MotionGraph, Plan or None)
        The verdict, the library's graph, and its plan (None when there is none).
    """
    from fvvgraph._io import exclusive_lock
    from fvvgraph.detector.matching.engine.library import MatchLibrary
    from fvvgraph.errors import InfeasiblePlanError, InputError
    from fvvgraph.graph.build import build_graph
    from fvvgraph.graph.planning.onset import last_run, update_library
    from fvvgraph.graph.planning.solve import plan

    root = Path(folder)
    if not clips:
        raise InputError("on set: no clips given")
    library = MatchLibrary.open_or_create(root, preset, threshold=threshold)
    library.add(list(clips))
    matchset = library.matchset()
    # The cut check's limit: the library's threshold where it is per joint (a threshold in
    # metres summed over joints has no per-joint reading, so the graph is built without it).
    kept = library.threshold
    limit = max_jump_mm if max_jump_mm is not None else kept.value if kept.kind == "mm" else None
    loaded = {c.name: c for c in library.clips()}
    graph = build_graph(matchset, prune="labels", max_jump_mm=limit, clips=loaded)
    found = None
    with exclusive_lock(root / ".plans.lock", holder="another process planning"):
        previous = last_run(root)
        try:
            found = plan(graph, [x for x in labels if x in graph.labels] or list(labels),
                         min_label=min_label, response=response, max_jump_mm=limit,
                         rates=rates, time_limit=time_limit, clips=loaded)
            missing = [x for x in labels if x not in graph.labels]
            if missing:
                raise InfeasiblePlanError(f"the graph has no {', '.join(map(repr, missing))}")
            record = update_library(root, graph, labels, found)
        except InfeasiblePlanError as exc:
            record = update_library(root, graph, labels, None, reason=str(exc))
            found = None
    after = PlanState.from_history(record["entry"])
    before = None if previous is None else PlanState.from_history(previous)
    verdict = take_verdict(graph, [c.name for c in clips], labels, before=before,
                           before_labels=() if previous is None else previous["labels"],
                           after=after, min_label=min_label, response=response,
                           clips=loaded)
    return verdict, graph, found


def draw_verdict(verdict: Verdict, graph: MotionGraph, plan: Any,
                 path: str | os.PathLike[str]) -> Path:
    """One picture of the verdict: the takes' timelines with the planned frames (the new
    take's in its own colour) above, the labels as a graph with the take's transitions
    drawn apart below, and the verdict's lines beside."""
    from fvvgraph.plots import new_figure, save_figure

    takes: dict[str, int] = {}
    for c in graph.clips:
        takes[c.take_name] = max(takes.get(c.take_name, 0), c.take_start + c.frames)
    planned: dict[str, list[tuple[int, int]]] = {}
    if plan is not None:
        for t in plan.budget.takes:
            planned[t.take] = [tuple(r) for r in t.ranges]
    fig = new_figure(13, 8, layout="constrained")
    grid = fig.add_gridspec(2, 2, height_ratios=(1, 1.6), width_ratios=(1.6, 1))
    ax = fig.add_subplot(grid[0, :])
    names = list(takes)
    new = set(verdict.takes)
    fps = graph.clips[0].fps if graph.clips else 30.0
    for row, name in enumerate(names):
        y = len(names) - 1 - row
        ax.broken_barh([(0, takes[name] / fps)], (y - 0.3, 0.6), color="#dddddd")
        colour = "#d62728" if name in new else "#1f77b4"
        spans = [(a / fps, (b - a) / fps) for a, b in planned.get(name, [])]
        if spans:
            ax.broken_barh(spans, (y - 0.3, 0.6), color=colour)
    ax.set_yticks(range(len(names)), [n + (" (new)" if n in new else "") for n in names][::-1])
    ax.set_xlabel("seconds of the take (grey: captured; colour: planned for reconstruction)")
    ax.set_title(f"plan: {verdict.before.format() if verdict.before else 'first take'} -> "
                 f"{verdict.after.format()}")
    gx = fig.add_subplot(grid[1, 0])
    labels = list(graph.labels)
    angle = np.linspace(0, 2 * np.pi, len(labels), endpoint=False) if labels else np.zeros(0)
    where = {x: (math.cos(a), math.sin(a)) for x, a in zip(labels, angle, strict=True)}
    counts: dict[tuple[str, str], list[int]] = {}
    for u, v, d in graph.nx.edges(data=True):
        if d["kind"] != "transition":
            continue
        key = (_node_label(graph, u), _node_label(graph, v))
        counts.setdefault(key, [0, 0])[0] += 1
    for added in verdict.transitions:
        counts.setdefault((added.source_label, added.target_label), [0, 0])[1] += 1
    for (a, b), (total, fresh) in counts.items():
        if a not in where or b not in where:
            continue
        (x0, y0), (x1, y1) = where[a], where[b]
        colour = "#d62728" if fresh else "#999999"
        text = f"+{fresh}" if fresh else f"{total}"
        if a == b:
            gx.annotate("", (x0 * 1.22 + 0.06, y0 * 1.22), (x0 * 1.22 - 0.06, y0 * 1.22),
                        arrowprops={"arrowstyle": "->", "color": colour,
                                    "connectionstyle": "arc3,rad=-1.8"})
            gx.text(x0 * 1.42, y0 * 1.42, text, color=colour, fontsize=8, ha="center",
                    va="center")
            continue
        bend = 0.15
        gx.annotate("", (x1 * 0.88, y1 * 0.88), (x0 * 0.88, y0 * 0.88),
                    arrowprops={"arrowstyle": "->", "color": colour, "lw": 1.8 if fresh else 1,
                                "connectionstyle": f"arc3,rad={bend}"})
        # The label at the arc's middle: the chord's midpoint moved along its normal (each
        # direction of a pair bends to its own side).
        dx, dy = (x1 - x0) * 0.88, (y1 - y0) * 0.88
        mx, my = (x0 + x1) * 0.44 + bend * 0.5 * dy, (y0 + y1) * 0.44 - bend * 0.5 * dx
        gx.text(mx, my, text, color=colour, fontsize=8, ha="center", va="center",
                bbox={"boxstyle": "round,pad=0.1", "fc": "white", "ec": "none", "alpha": 0.8})
    for x, (px, py) in where.items():
        gained = x in verdict.labels_gained
        gx.text(px, py, x, ha="center", va="center", fontsize=11,
                bbox={"boxstyle": "round", "fc": "#ffd9d9" if gained else "#e8f0fb",
                      "ec": "#d62728" if gained else "#1f77b4"})
    gx.set_xlim(-1.7, 1.7)
    gx.set_ylim(-1.5, 1.5)
    gx.set_aspect("equal")
    gx.axis("off")
    gx.set_title("labels and transitions between them (red +N: this take's; grey: before)")
    tx = fig.add_subplot(grid[1, 1])
    tx.axis("off")
    text = verdict.format(per_label_pair=False)
    tx.text(0, 1, "\n".join(_wrap(line, 58) for line in text.splitlines()), va="top",
            family="monospace", fontsize=7.5)
    return save_figure(fig, path)


def _wrap(line: str, width: int) -> str:
    import textwrap

    indent = len(line) - len(line.lstrip())
    return "\n".join(textwrap.wrap(line, width, subsequent_indent=" " * (indent + 2))) or line
