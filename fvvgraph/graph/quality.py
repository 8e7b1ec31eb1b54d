"""Graph quality: the numbers a content CI checks before anyone pays for reconstruction.

``graph_quality(graph)`` measures (frames at each clip's own rate):

* ``kept``: share of captured frames the graph keeps; ``components`` and their sizes (frames);
* per label: frames, share of nodes it is reachable from, and the frames to *respond* to a
  request — from the frame showing when the request arrives to the first frame carrying the label,
  taking the shortest way (worst case and mean over every frame of the graph);
* transition cost distribution (metres summed over joints, and mm per joint);
* branching (mean out-degree, share of nodes offering a choice) and the longest stretch a player
  must sit through without any choice; the shortest node;
* with the clips, every transition measured at the cut, independently of the detector's score,
  on the joints of the build's cut check (:mod:`fvvgraph.graph.cuts`: jump in mm per joint,
  velocity jump, the blend's added acceleration, foot sliding during the blend), their
  quantiles, and which takes and labels the graph holds only through transitions jumping more
  than a limit (with the best such one).

Requirements (``--require`` at the command line, :func:`assert_graph_quality` in pytest) read
``METRIC[LABEL] OP VALUE`` — see :func:`parse_requirement`.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from fvvgraph.errors import InputError
from fvvgraph.graph.build import DEFAULT_MAX_JUMP_MM
from fvvgraph.graph.model import MotionGraph, graph_arrays

__all__ = [
    "METRICS",
    "LabelQuality",
    "QualityReport",
    "Requirement",
    "assert_graph_quality",
    "check_requirements",
    "graph_quality",
    "parse_requirement",
]


@dataclass(frozen=True)
class LabelQuality:
    """Quality figures of one label (response times in frames)."""

    label: str
    frames: int
    reachable_share: float
    response_worst: float
    response_mean: float


@dataclass(frozen=True)
class QualityReport:
    """The figures of :func:`graph_quality` (``.format()`` for people, ``.to_dict()`` for files)."""

    captured_frames: int
    kept_frames: int
    kept: float
    nodes: int
    transitions: int
    components: int
    component_frames: tuple[int, ...]
    labels: tuple[LabelQuality, ...]
    cost_quantiles: Mapping[str, float]
    cost_per_joint_mm_median: float | None
    branching: float
    choice_share: float
    longest_stretch: float
    longest_stretch_node: str | None
    fps: float = 30.0
    node_frames_min: int = 0
    cuts: Mapping[str, Mapping[str, float | None]] | None = None
    jump_limit_mm: float | None = None
    only_through: tuple[Any, ...] = ()
    left_out: tuple[Mapping[str, Any], ...] = ()
    cut_table: Any = None  # the CutTable of every transition (Python API; "per_transition" in JSON)
    cut_joints: str | None = None  # the joints the cut figures are measured on (one line)

    def label(self, name: str) -> LabelQuality:
        for q in self.labels:
            if q.label == name:
                return q
        raise InputError(f"label {name!r}: no node of the graph has it; the graph's labels are "
                         f"{[q.label for q in self.labels]}")

    def to_dict(self) -> dict[str, Any]:
        from dataclasses import replace

        from fvvgraph.graph.cuts import cut_columns

        d = asdict(replace(self, cut_table=None))  # the table's arrays go out as columns
        d.pop("cut_table")
        d["per_transition"] = None if self.cut_table is None else cut_columns(self.cut_table)
        d["component_frames"] = list(self.component_frames)
        d["labels"] = [asdict(q) for q in self.labels]
        d["cost_quantiles"] = dict(self.cost_quantiles)
        for key in ("longest_stretch",):
            d[key] = None if math.isinf(d[key]) else d[key]
        for q in d["labels"]:
            for key in ("response_worst", "response_mean"):
                q[key] = None if math.isinf(q[key]) else q[key]
        d["cuts"] = None if self.cuts is None else {k: dict(v) for k, v in self.cuts.items()}
        d["only_through"] = [asdict(x) for x in self.only_through]
        return d

    def format(self) -> str:
        q = self.cost_quantiles
        lines = [
            f"kept {self.kept_frames} of {self.captured_frames} captured frames "
            f"({100 * self.kept:.1f}%) in {self.nodes} nodes, {self.transitions} transitions",
            f"components: {self.components} (frames: "
            f"{', '.join(map(str, self.component_frames[:8]))})",
            f"branching: {self.branching:.2f} edges per node, {100 * self.choice_share:.1f}% of "
            f"nodes offer a choice; longest stretch without a choice: {self.longest_stretch:g} "
            f"frames (from {self.longest_stretch_node})",
        ]
        if q:
            mm = self.cost_per_joint_mm_median
            lines.append("transition cost (m, summed over joints): " + ", ".join(
                f"{k} {v:.3g}" for k, v in q.items())
                + (f"; median {mm:.1f} mm per joint" if mm is not None else ""))
        lines.append(f"shortest node: {self.node_frames_min} frames")
        if self.cuts is not None:
            on = f", on {self.cut_joints}" if self.cut_joints else ""
            lines.append(f"at the cut (measured on the clips{on}; min / median / p95 / max):")
            for key, name, unit in (("jump_mm", "jump", "mm per joint"),
                                    ("velocity_jump", "velocity jump", "m/s per joint"),
                                    ("added_acceleration", "added acceleration", "m/s^2"),
                                    ("sliding_cm", "foot sliding (blend, lock)", "cm")):
                fig = self.cuts[key]
                vals = " / ".join("-" if fig[k] is None else f"{fig[k]:.3g}"
                                  for k in ("min", "median", "p95", "max"))
                lines.append(f"  {name:<26} {vals} {unit}")
            for x in self.left_out:
                best = x.get("best")
                how = ("no match point joins it" if best is None else
                       f"the best cut that would join it jumps {best['jump_mm']:.1f} mm per "
                       f"joint: {best['clip_a']}[{best['frame_a']}] ~ "
                       f"{best['clip_b']}[{best['frame_b']}]")
                lines.append(f"{x['kind']} {x['name']} ({x['frames']} frames) is not in the "
                             f"graph: {how}")
            if self.only_through:
                lines.append(f"held only by transitions jumping more than "
                             f"{self.jump_limit_mm:g} mm per joint:")
                for x in self.only_through:
                    best = ("" if x.best_jump_mm is None else
                            f"; best {x.best_source} -> {x.best_target} jumps "
                            f"{x.best_jump_mm:.1f} mm")
                    lines.append(f"  {x.kind} {x.name}: {x.frames_cut_off} of {x.frames} "
                                 f"frames{best}")
            else:
                lines.append(f"every take and label in the graph is held by transitions "
                             f"jumping at most {self.jump_limit_mm:g} mm per joint")
        lines.append("labels (response in frames, worst / mean):")
        for lq in self.labels:
            lines.append(f"  {lq.label:<16} {lq.frames:>7} frames, reachable from "
                         f"{100 * lq.reachable_share:5.1f}% of nodes, response "
                         f"{lq.response_worst:g} / {lq.response_mean:.1f} "
                         f"({lq.response_worst / self.fps:.1f} s / "
                         f"{lq.response_mean / self.fps:.1f} s)")
        return "\n".join(lines)


def _response(arrays: Any, has: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per node: frames from the node's start to the first frame of a labelled node (E), and the
    minimum of E over its successors (D). Unreachable: inf."""
    from scipy.sparse.csgraph import dijkstra

    length = arrays.length.astype(np.float64)
    sources = np.flatnonzero(has)
    n = len(length)
    if sources.size == 0:
        return np.full(n, np.inf), np.full(n, np.inf)
    # E(u) = len(u) + min over successors E(v): shortest paths on reversed edges weighted len(u).
    rev = arrays.adjacency(length[arrays.src], transpose=True)
    e = dijkstra(rev, directed=True, indices=sources, min_only=True)
    e[has] = 0.0
    d = np.full(n, np.inf)
    np.minimum.at(d, arrays.src, e[arrays.dst])
    return e, d


def _longest_stretch(arrays: Any, outdeg: np.ndarray) -> tuple[float, int | None]:
    """Frames from a node's start until the next node offering a choice ends (inf on a loop)."""
    n = len(outdeg)
    only = np.full(n, -1, dtype=np.int64)
    single = outdeg == 1
    only[arrays.src[single[arrays.src]]] = arrays.dst[single[arrays.src]]
    stretch = np.full(n, np.nan)
    length = arrays.length.astype(np.float64)
    for s in range(n):
        chain: list[int] = []
        seen: set[int] = set()
        u = s
        while np.isnan(stretch[u]) and only[u] >= 0 and u not in seen:
            chain.append(u)
            seen.add(u)
            u = int(only[u])
        if np.isnan(stretch[u]):
            # u offers a choice (or none at all), or closes a loop with no choice anywhere.
            stretch[u] = np.inf if u in seen else length[u]
            if u in seen:
                chain.remove(u)
        acc = stretch[u]
        for v in reversed(chain):
            acc = acc + length[v]
            stretch[v] = acc
    if n == 0:
        return 0.0, None
    best = int(np.argmax(stretch))
    return float(stretch[best]), best


#: Jump at the cut, mm per joint (the joints of the build's cut check), above which a transition
#: counts as one a designer would not ship: the build's cut check.
DEFAULT_JUMP_LIMIT_MM = DEFAULT_MAX_JUMP_MM


def graph_quality(graph: MotionGraph, labels: Sequence[str] | None = None, *,
                  clips: Any = None,
                  jump_limit_mm: float = DEFAULT_JUMP_LIMIT_MM) -> QualityReport:
    """Measure ``graph`` (see the module docstring); ``labels`` defaults to all of them.

    Parameters
    ----------
    graph : MotionGraph
    labels : sequence of str, optional
    clips : mapping of name to Clip, or sequence of Clip, optional
        The graph's clips (:func:`fvvgraph.graph.frames.load_clips`): with them every
        transition is measured at the cut; without, those figures are None.
    jump_limit_mm : float, millimetres per joint
        Which takes and labels the graph holds only through transitions jumping more.
    """
    from scipy.sparse.csgraph import connected_components

    names = tuple(graph.labels) if labels is None else tuple(graph.check_label(x) for x in labels)
    arrays = graph_arrays(graph)
    n = len(arrays.nodes)
    length = arrays.length
    total = int(length.sum())
    if n:
        n_comp, comp = connected_components(arrays.adjacency(), directed=True, connection="strong")
        comp_frames = np.sort(np.bincount(comp, weights=length))[::-1].astype(np.int64)
    else:
        n_comp, comp_frames = 0, np.zeros(0, dtype=np.int64)
    node_labels = [graph.nx.nodes[v]["labels"] for v in arrays.nodes]
    per_label = []
    for name in names:
        has = np.array([name in lab for lab in node_labels], dtype=bool)
        _, d = _response(arrays, has)
        # Request at frame k of a node of length L: L-1-k frames left, then D, then the response
        # frame itself. Worst at k = 0, mean over k: D + (L+1)/2. Labelled frames respond at 0.
        worst = np.where(has, 0.0, length + d)
        mean = np.where(has, 0.0, d + (length + 1) / 2.0)
        reach = float(np.mean(has | np.isfinite(d))) if n else 0.0
        per_label.append(LabelQuality(
            name, int(length[has].sum()), reach, float(worst.max()) if n else math.inf,
            float(np.sum(mean * length) / total) if total else math.inf))
    costs = arrays.cost[arrays.transition]
    quantiles: dict[str, float] = {}
    if costs.size:
        for key, p in (("min", 0), ("p05", 5), ("p25", 25), ("median", 50), ("p75", 75),
                       ("p95", 95), ("max", 100)):
            quantiles[key] = float(np.percentile(costs, p))
        quantiles["mean"] = float(costs.mean())
    per_joint = [d for _, _, d in graph.nx.edges(data="cost_per_joint_mm")]
    per_joint_t = [x for x, t in zip(per_joint, arrays.transition.tolist(), strict=True)
                   if t and x is not None]
    outdeg = np.bincount(arrays.src, minlength=n)
    stretch, stretch_node = _longest_stretch(arrays, outdeg)
    cuts = None
    only: tuple[Any, ...] = ()
    if clips is not None:
        from fvvgraph.graph.cuts import cut_summary, measure_cuts, reachable_only_through

        table = measure_cuts(graph, clips)
        cuts = cut_summary(table)
        only = tuple(reachable_only_through(graph, table, jump_limit_mm))
    else:
        table = None
    used = {graph.nx.nodes[v]["clip"] for v in arrays.nodes}
    fps = max((c.fps for c in graph.clips if c.name in used), default=30.0)
    left = tuple(graph.parameters.get("build", {}).get("left_out") or ())
    return QualityReport(
        captured_frames=graph.captured_frames, kept_frames=total,
        kept=total / graph.captured_frames if graph.captured_frames else 0.0, nodes=n,
        transitions=int(arrays.transition.sum()), components=int(n_comp),
        component_frames=tuple(int(x) for x in comp_frames[:20]), labels=tuple(per_label),
        cost_quantiles=quantiles,
        cost_per_joint_mm_median=float(np.median(per_joint_t)) if per_joint_t else None,
        branching=float(outdeg.mean()) if n else 0.0,
        choice_share=float(np.mean(outdeg >= 2)) if n else 0.0, longest_stretch=stretch,
        longest_stretch_node=arrays.nodes[stretch_node] if stretch_node is not None else None,
        fps=fps, node_frames_min=int(length.min()) if n else 0, cuts=cuts,
        jump_limit_mm=float(jump_limit_mm) if clips is not None else None, only_through=only,
        left_out=left, cut_table=table,
        cut_joints=None if table is None or table.joints is None else table.joints["note"])


#: metric -> (description, whether it takes a [label])
METRICS: dict[str, tuple[str, bool]] = {
    "kept": ("share of captured frames kept (0..1)", False),
    "frames": ("frames kept", False),
    "components": ("strongly connected components", False),
    "transitions": ("number of transitions", False),
    "branching": ("mean out-degree", False),
    "choice": ("share of nodes offering a choice (0..1)", False),
    "stretch": ("longest stretch without a choice, frames", False),
    "cost": ("transition cost quantile, metres: cost[median], cost[p95], cost[max] …", True),
    "response": ("worst frames to respond to a request: response[walk] (no label: every label)",
                 True),
    "mean_response": ("mean frames to respond: mean_response[walk]", True),
    "reachable": ("labels reachable from every node: reachable=walk,stop", False),
    "label_frames": ("frames carrying a label: label_frames[stop]", True),
    "nodes": ("number of nodes", False),
    "min_node": ("frames of the shortest node", False),
    "response_s": ("worst seconds to respond: response_s[walk] (no label: every label)", True),
    "jump": ("jump at the cut, mm per joint: jump[max], jump[p95], jump[median] … (clips)", True),
    "velocity_jump": ("velocity jump at the cut, m/s per joint: velocity_jump[p95] (clips)",
                      True),
    "acceleration": ("acceleration the blend adds, m/s^2: acceleration[median] (clips)", True),
    "sliding": ("foot sliding during the blend, cm: sliding[median] (clips)", True),
    "only_through": ("takes and labels held only by transitions above the jump limit, or left "
                     "out by the build's cut check (clips)", False),
}
_CUT_METRICS = {"jump": "jump_mm", "velocity_jump": "velocity_jump",
                "acceleration": "added_acceleration", "sliding": "sliding_cm"}

_OPS = {">=": np.greater_equal, "<=": np.less_equal, ">": np.greater, "<": np.less,
        "==": np.equal, "=": np.equal}
_REQ = re.compile(r"^\s*([a-z_]+)\s*(?:\[\s*([^\]]*?)\s*\])?\s*(>=|<=|==|=|>|<)\s*(.+?)\s*$")


@dataclass(frozen=True)
class Requirement:
    """One requirement: ``metric[label] op value`` (``value`` a number, or labels for reachable)."""

    metric: str
    label: str | None
    op: str
    value: float | tuple[str, ...]
    text: str


def parse_requirement(text: str) -> Requirement:
    """Parse ``METRIC[LABEL] OP VALUE``, e.g. ``kept>=0.5``, ``response[walk]<=90``,
    ``cost[p95]<=1.5``, ``components==1``, ``reachable=walk,stop``.

    Metrics are the keys of :data:`METRICS`; operators ``>= <= > < == =``. A malformed text
    raises :class:`InputError` saying what was expected.
    """
    m = _REQ.match(text)
    if not m:
        raise InputError(f"requirement {text!r}: expected METRIC[LABEL]OP VALUE such as "
                         "'kept>=0.5' or 'response[walk]<=90'")
    metric, label, op, raw = m.groups()
    if metric not in METRICS:
        raise InputError(f"requirement {text!r}: unknown metric {metric!r}; metrics are "
                         f"{sorted(METRICS)}")
    if label and not METRICS[metric][1]:
        raise InputError(f"requirement {text!r}: metric {metric!r} takes no [label]")
    if metric == "reachable":
        if op not in ("=", "=="):
            raise InputError(f"requirement {text!r}: 'reachable' takes '=' and a list of labels")
        labels = tuple(x.strip() for x in raw.split(",") if x.strip())
        if not labels:
            raise InputError(f"requirement {text!r}: 'reachable' needs at least one label")
        return Requirement(metric, None, "=", labels, text)
    if metric in _CUT_METRICS and label not in (None, "min", "median", "p95", "max", "mean"):
        raise InputError(f"requirement {text!r}: {metric} takes [min|median|p95|max|mean]")
    if metric == "cost" and label not in (None, "min", "p05", "p25", "median", "p75", "p95",
                                          "max", "mean"):
        raise InputError(f"requirement {text!r}: cost takes [min|p05|p25|median|p75|p95|max|mean]")
    if metric == "label_frames" and not label:
        raise InputError(f"requirement {text!r}: label_frames needs a [label]")
    try:
        value = float(raw)
    except ValueError:
        raise InputError(f"requirement {text!r}: value {raw!r} is not a number") from None
    return Requirement(metric, label or None, op, value, text)


def _measure(report: QualityReport, req: Requirement) -> list[tuple[str, float]]:
    m = req.metric
    simple = {"kept": report.kept, "frames": report.kept_frames, "components": report.components,
              "transitions": report.transitions, "branching": report.branching,
              "choice": report.choice_share, "stretch": report.longest_stretch,
              "nodes": report.nodes, "min_node": report.node_frames_min}
    if m in simple:
        return [(m, float(simple[m]))]
    if m in _CUT_METRICS or m == "only_through":
        if report.cuts is None:
            raise InputError(f"requirement {req.text!r}: {m} is measured on the clips, and "
                             "the graph was measured without them")
        if m == "only_through":
            return [(m, float(len(report.only_through) + len(report.left_out)))]
        key = req.label or "max"
        got = report.cuts[_CUT_METRICS[m]][key]
        if got is None:
            why = (" (the clips' layout has no foot joints)" if m == "sliding"
                   else " (the graph has no transitions)")
            raise InputError(f"requirement {req.text!r}: {m} could not be measured{why}")
        return [(f"{m}[{key}]", float(got))]
    if m == "cost":
        key = req.label or "max"
        return [(f"cost[{key}]", report.cost_quantiles.get(key, 0.0))]
    labels = [report.label(req.label)] if req.label else list(report.labels)
    if m == "response_s":
        return [(f"{m}[{q.label}]", q.response_worst / report.fps) for q in labels]
    field = {"response": "response_worst", "mean_response": "response_mean",
             "label_frames": "frames"}[m]
    return [(f"{m}[{q.label}]", float(getattr(q, field))) for q in labels]


def check_requirements(report: QualityReport,
                       requirements: Sequence[Requirement | str]) -> list[str]:
    """The failures (readable lines, empty when every requirement holds)."""
    failures = []
    for item in requirements:
        req = parse_requirement(item) if isinstance(item, str) else item
        if req.metric == "reachable":
            for name in req.value if isinstance(req.value, tuple) else ():
                share = report.label(name).reachable_share
                if share < 1.0:
                    failures.append(f"{req.text}: label {name!r} is reachable from only "
                                    f"{100 * share:.1f}% of nodes")
            continue
        for what, got in _measure(report, req):
            if not bool(_OPS[req.op](got, req.value)):
                failures.append(f"{req.text}: {what} is {got:g}")
    return failures


def assert_graph_quality(graph: MotionGraph, *, min_kept: float | None = None,
                         max_response_frames: float | Mapping[str, float] | None = None,
                         labels: Sequence[str] | None = None, max_components: int | None = None,
                         max_stretch_frames: float | None = None,
                         min_branching: float | None = None, max_cost: float | None = None,
                         require: Sequence[str] = ()) -> QualityReport:
    """Assert quality requirements in a pytest test; fails with the readable report.

    Parameters
    ----------
    min_kept : share of captured frames the graph must keep (0..1)
    max_response_frames : frames, one bound for every label in ``labels`` or ``{label: frames}``
    labels : labels that must be reachable from every node (default for responses: all labels)
    max_components, max_stretch_frames, min_branching : bounds on those figures
    max_cost : metres, bound on the most expensive transition
    require : further requirement strings (:func:`parse_requirement`)

    Returns the report when everything holds.
    """
    reqs: list[Requirement | str] = []
    if min_kept is not None:
        reqs.append(f"kept>={min_kept}")
    if labels:
        reqs.append("reachable=" + ",".join(labels))
    if isinstance(max_response_frames, Mapping):
        reqs += [f"response[{k}]<={v}" for k, v in max_response_frames.items()]
    elif max_response_frames is not None:
        reqs += ([f"response[{x}]<={max_response_frames}" for x in labels] if labels
                 else [f"response<={max_response_frames}"])
    if max_components is not None:
        reqs.append(f"components<={max_components}")
    if max_stretch_frames is not None:
        reqs.append(f"stretch<={max_stretch_frames}")
    if min_branching is not None:
        reqs.append(f"branching>={min_branching}")
    if max_cost is not None:
        reqs.append(f"cost[max]<={max_cost}")
    reqs += list(require)
    parsed = [parse_requirement(r) if isinstance(r, str) else r for r in reqs]
    report = graph_quality(graph)
    failures = check_requirements(report, parsed)
    if failures:
        raise AssertionError("motion graph quality requirements failed:\n  "
                             + "\n  ".join(failures) + "\n" + report.format())
    return report
