"""Prune a motion graph to a strongly connected core and report what was cut, and why.

A player walking a graph forever must never get stuck: every node must reach every other. As in
Kovar, Gleicher & Pighin (2002, §3.3) the graph is cut down to one strongly connected component
(SCC); that removes dead ends, sinks and frames nothing leads back to in one step.

Modes
    ``'largest'``
        The SCC with the most frames.
    ``'labels'``
        Label-aware: the SCC holding the most of the required labels (then the most frames), so a
        larger component made of only one kind of motion cannot push out the only ``stop`` clip.
        Each kept label's frames stay mutually reachable and reachable from every kept node;
        labels no single component can keep together are reported in ``labels_lost``.

A component of one node with no edge to itself cannot be played (a walk there is stuck), so any
component with a cycle is preferred to it, however many frames the lone node holds.

Every dropped frame range is reported per clip with its reason relative to the kept component:
``dead end`` (it can be reached but never returns), ``lead-in`` (it leads into the component but
cannot be reached from it) or ``disconnected`` (neither).
"""

from __future__ import annotations

import logging
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import networkx as nx
import numpy as np

from fvvgraph.errors import GraphError, InputError
from fvvgraph.graph.model import GraphArrays, MotionGraph, graph_arrays

__all__ = ["PRUNE_MODES", "ClipCut", "CutRange", "PruneReport", "prune_graph"]

log = logging.getLogger(__name__)

PRUNE_MODES = ("largest", "labels")
DEAD_END = "dead end"
LEAD_IN = "lead-in"
DISCONNECTED = "disconnected"


@dataclass(frozen=True)
class CutRange:
    """Frames ``[start, stop)`` of a clip that pruning removed, and why."""

    start: int
    stop: int
    reason: str


@dataclass(frozen=True)
class ClipCut:
    """What pruning did to one clip: ``frames`` captured, ``kept`` in the graph, ``cuts``."""

    clip: str
    frames: int
    kept: int
    cuts: tuple[CutRange, ...] = ()

    @property
    def lost(self) -> int:
        return self.frames - self.kept


@dataclass(frozen=True)
class PruneReport:
    """Summary of a pruning (stored in graph.json)."""

    mode: str
    labels: tuple[str, ...]
    labels_lost: tuple[str, ...]
    components: int
    component_frames: tuple[int, ...]
    captured_frames: int
    frames_before: int
    frames_after: int
    nodes_before: int
    nodes_after: int
    transitions_before: int
    transitions_after: int
    clips: tuple[ClipCut, ...]

    @property
    def kept_share(self) -> float:
        """Share of captured frames the pruned graph keeps."""
        return self.frames_after / self.captured_frames if self.captured_frames else 0.0

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["labels"] = list(self.labels)
        d["labels_lost"] = list(self.labels_lost)
        d["component_frames"] = list(self.component_frames)
        d["clips"] = [{"clip": c.clip, "frames": c.frames, "kept": c.kept,
                       "cuts": [[r.start, r.stop, r.reason] for r in c.cuts]} for c in self.clips]
        return d

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> PruneReport:
        clips = tuple(ClipCut(c["clip"], c["frames"], c["kept"],
                              tuple(CutRange(int(s), int(e), str(r)) for s, e, r in c["cuts"]))
                      for c in d["clips"])
        return cls(str(d["mode"]), tuple(d["labels"]), tuple(d["labels_lost"]),
                   int(d["components"]), tuple(d["component_frames"]), int(d["captured_frames"]),
                   int(d["frames_before"]), int(d["frames_after"]), int(d["nodes_before"]),
                   int(d["nodes_after"]), int(d["transitions_before"]),
                   int(d["transitions_after"]), clips)

    def format(self) -> str:
        """Readable text: what was kept and each clip's losses."""
        lines = [f"pruning ({self.mode}): kept {self.frames_after} of {self.captured_frames} "
                 f"captured frames ({100 * self.kept_share:.1f}%), {self.nodes_after} of "
                 f"{self.nodes_before} nodes, {self.transitions_after} of "
                 f"{self.transitions_before} transitions; {self.components} components before"]
        if self.labels_lost:
            lines.append(f"  labels lost: {', '.join(self.labels_lost)}")
        for c in self.clips:
            if c.cuts:
                cuts = ", ".join(f"[{r.start}, {r.stop}) {r.reason}" for r in c.cuts)
                lines.append(f"  {c.clip}: lost {c.lost} of {c.frames} frames: {cuts}")
        return "\n".join(lines)


def _reach(arrays: GraphArrays, seeds: np.ndarray, *, reverse: bool) -> np.ndarray:
    """``(N,) bool``: nodes reachable from (or, reversed, reaching) any seed."""
    from scipy.sparse import csr_array
    from scipy.sparse.csgraph import breadth_first_order

    n = len(arrays.nodes)
    # A virtual node n linked to every seed turns a multi-source search into one BFS.
    src = np.concatenate([arrays.dst if reverse else arrays.src, np.full(len(seeds), n)])
    dst = np.concatenate([arrays.src if reverse else arrays.dst, seeds])
    adj = csr_array((np.ones(len(src)), (src, dst)), shape=(n + 1, n + 1))
    order = breadth_first_order(adj, n, directed=True, return_predecessors=False)
    out = np.zeros(n + 1, dtype=bool)
    out[order] = True
    return out[:n]


def prune_graph(graph: MotionGraph, mode: str = "largest", *,
                labels: Sequence[str] | None = None) -> MotionGraph:
    """Keep one strongly connected component (see the module docstring).

    Parameters
    ----------
    graph : MotionGraph
    mode : {'largest', 'labels'}
    labels : sequence of str, optional
        Labels the ``'labels'`` mode must keep (default: every label of the graph). An unknown
        label raises :class:`InputError` listing the graph's labels.

    Returns
    -------
    MotionGraph
        A new graph with ``prune_report`` and ``parameters["prune"]`` set; node ids unchanged.
    """
    from scipy.sparse.csgraph import connected_components

    if mode not in PRUNE_MODES:
        raise InputError(f"prune mode must be one of {list(PRUNE_MODES)}, got {mode!r}")
    if labels is not None and mode != "labels":
        raise InputError("prune: 'labels' only applies to mode 'labels'")
    required = tuple(graph.labels) if labels is None else tuple(labels)
    for label in required:
        graph.check_label(label)
    arrays = graph_arrays(graph)
    n = len(arrays.nodes)
    if n == 0:
        raise GraphError("cannot prune an empty graph")
    length = arrays.length
    n_comp, comp = connected_components(arrays.adjacency(), directed=True, connection="strong")
    comp_frames = np.bincount(comp, weights=length, minlength=n_comp).astype(np.int64)
    first_node = np.full(n_comp, n, dtype=np.int64)
    np.minimum.at(first_node, comp, np.arange(n))
    # A lone node with no edge to itself is a component nobody can play in (a walk entering it
    # is stuck): any component with a cycle comes first.
    size = np.bincount(comp, minlength=n_comp)
    loop = np.zeros(n_comp, dtype=bool)
    loop[comp[arrays.src[arrays.src == arrays.dst]]] = True
    playable = (size > 1) | loop
    if mode == "labels":
        node_labels = [graph.nx.nodes[v]["labels"] for v in arrays.nodes]
        held = np.zeros(n_comp, dtype=np.int64)
        for label in required:
            has = np.zeros(n_comp, dtype=bool)
            has[comp[[label in lab for lab in node_labels]]] = True
            held += has  # count of required labels each component holds
        order = np.lexsort((first_node, -comp_frames, -held, ~playable))
    else:
        order = np.lexsort((first_node, -comp_frames, ~playable))
    best = order[0]
    kept = comp == best
    kept_idx = np.flatnonzero(kept)
    reach_from = _reach(arrays, kept_idx, reverse=False)
    reach_to = _reach(arrays, kept_idx, reverse=True)
    reason = np.where(reach_from & reach_to, "", np.where(
        reach_from, DEAD_END, np.where(reach_to, LEAD_IN, DISCONNECTED)))

    kept_labels: set[str] = set()
    for k in kept_idx.tolist():
        kept_labels.update(graph.nx.nodes[arrays.nodes[k]]["labels"])
    lost_labels = tuple(x for x in required if x not in kept_labels) if mode == "labels" else ()
    if lost_labels:
        log.warning("pruning lost label(s) %s: no strongly connected component holds them with "
                    "the others", ", ".join(lost_labels))

    clip_cuts = []
    for ci, info in enumerate(graph.clips):
        idx = np.flatnonzero(arrays.clip == ci)
        idx = idx[np.argsort(arrays.start[idx])]
        ranges: list[CutRange] = []
        covered = 0
        for k in idx.tolist():
            st, sp = int(arrays.start[k]), int(arrays.stop[k])
            if kept[k]:
                covered += sp - st
                continue
            why = str(reason[k])
            if ranges and ranges[-1].stop == st and ranges[-1].reason == why:
                ranges[-1] = CutRange(ranges[-1].start, sp, why)
            else:
                ranges.append(CutRange(st, sp, why))
        clip_cuts.append(ClipCut(info.name, info.frames, covered, tuple(ranges)))

    # Rebuilt in the original order: networkx's subgraph views iterate a set, whose order would
    # change with Python's string hashing and break stable files.
    keep = {arrays.nodes[k] for k in kept_idx.tolist()}
    sub = nx.DiGraph()
    sub.add_nodes_from((n, dict(d)) for n, d in graph.nx.nodes(data=True) if n in keep)
    sub.add_edges_from((u, v, dict(d)) for u, v, d in graph.nx.edges(data=True)
                       if u in keep and v in keep)
    report = PruneReport(
        mode=mode, labels=required if mode == "labels" else (), labels_lost=lost_labels,
        components=int(n_comp),
        component_frames=tuple(int(x) for x in np.sort(comp_frames)[::-1][:20]),
        captured_frames=graph.captured_frames, frames_before=int(length.sum()),
        frames_after=int(length[kept].sum()), nodes_before=n, nodes_after=int(kept.sum()),
        transitions_before=int(arrays.transition.sum()),
        transitions_after=sum(1 for _, _, k in sub.edges(data="kind") if k == "transition"),
        clips=tuple(clip_cuts))
    parameters = dict(graph.parameters)
    parameters["prune"] = {"mode": mode, "labels": list(required) if mode == "labels" else None}
    return MotionGraph(sub, graph.clips, parameters, report)
