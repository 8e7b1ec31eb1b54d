"""The motion graph: a ``networkx.DiGraph`` of clip frame ranges plus the clip table it refers to.

Nodes
    One node per frame range ``[start, stop)`` of a clip, between consecutive *cut points*
    (frames where some transition leaves or enters). Node ids are ``"<clip>:<start>-<stop>"``
    (stable across builds, pruning and files). Attributes: ``clip`` (name), ``start``, ``stop``,
    ``labels`` (tuple).

Edges
    ``kind`` is ``"continuation"`` (the next node of the same clip, cost 0) or ``"transition"``.
    A transition ``u → v`` plays ``u`` to its last frame ``u.stop - 1``, then ``v.start`` — the
    match point said clip ``u``'s frame ``u.stop - 1`` looks like ``v``'s frame ``v.start - 1``,
    so the cut continues with the frame that *follows* the matched pose. Attributes: ``cost``
    (the match score, metres summed over joints), ``cost_per_joint_mm``, ``yaw`` (radians about
    +Y) and ``offset`` ``(x, z)`` metres — the floor transform ``T(p) = R_y(yaw) p + (x, 0, z)``
    carrying the target clip into the source clip's space — and ``blend`` (frames of cross-fade
    after the cut; 0 = cut).

Algorithms are functions taking a :class:`MotionGraph` (networkx's style); ``graph.nx`` is an
ordinary ``DiGraph`` users may run their own algorithms on.
"""

from __future__ import annotations

import copy
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import networkx as nx
import numpy as np

from fvvgraph.errors import GraphError, InputError

__all__ = [
    "CONTINUATION",
    "TRANSITION",
    "ClipInfo",
    "Edge",
    "GraphArrays",
    "MotionGraph",
    "graph_arrays",
    "node_id",
]

CONTINUATION = "continuation"
TRANSITION = "transition"


def node_id(clip: str, start: int, stop: int) -> str:
    """The id of the node covering frames ``[start, stop)`` of ``clip``: ``"walk_01:40-62"``."""
    return f"{clip}:{start}-{stop}"


@dataclass(frozen=True)
class ClipInfo:
    """One clip of the graph's clip table.

    Parameters
    ----------
    name : str
        Unique clip name.
    frames : int
        Number of captured frames F (all of them, kept or not).
    fps : float
        Frames per second.
    labels : tuple of str
        Labels of every frame of the clip.
    path : str
        Where the clip's file is (absolute in memory, relative to graph.json on disk); ``""`` if
        unknown.
    joints : int
        Number of joints J (0 if unknown); turns costs into millimetres per joint.
    layout : str
        Skeleton layout name (``""`` if unknown).
    take : str
        The captured take the clip was cut from (``""``: the clip is a take of its own).
    take_start : int
        Frame of the take where the clip starts (budgets merge clips of one take).
    units : str
        The length unit the clip's file was read in (``.bvh``, ``.trc``; a key of
        :data:`~fvvgraph.conventions.LENGTH_UNITS`), so that it is read again in that unit;
        ``""`` if not recorded.
    units_note : str
        Why that unit (the reader's one line: given, stated by the file, or by height).
    """

    name: str
    frames: int
    fps: float
    labels: tuple[str, ...] = ()
    path: str = ""
    joints: int = 0
    layout: str = ""
    take: str = ""
    take_start: int = 0
    units: str = ""
    units_note: str = ""

    def __post_init__(self) -> None:
        where = f"clip '{self.name}'"
        if not self.name:
            raise InputError("clip: 'name' must be a non-empty string")
        if int(self.frames) != self.frames or self.frames < 1:
            raise InputError(f"{where}: 'frames' must be a positive integer, got {self.frames!r}")
        if not np.isfinite(self.fps) or self.fps <= 0:
            raise InputError(f"{where}: 'fps' must be a positive number, got {self.fps!r}")
        if int(self.joints) != self.joints or self.joints < 0:
            raise InputError(
                f"{where}: 'joints' must be a non-negative integer, got {self.joints!r}")
        if int(self.take_start) != self.take_start or self.take_start < 0:
            raise InputError(
                f"{where}: 'take_start' must be a non-negative integer, got {self.take_start!r}")
        object.__setattr__(self, "frames", int(self.frames))
        object.__setattr__(self, "fps", float(self.fps))
        object.__setattr__(self, "joints", int(self.joints))
        object.__setattr__(self, "take_start", int(self.take_start))
        object.__setattr__(self, "labels", tuple(str(x) for x in self.labels))

    @property
    def take_name(self) -> str:
        """The take this clip belongs to (its own name when it is a take of its own)."""
        return self.take or self.name


@dataclass(frozen=True)
class Edge:
    """One edge of the graph, as the walk, controller and exporters see it."""

    source: str
    target: str
    kind: str
    cost: float
    cost_per_joint_mm: float | None
    yaw: float
    offset: tuple[float, float]
    blend: int

    @property
    def is_transition(self) -> bool:
        return self.kind == TRANSITION


class MotionGraph:
    """A motion graph: ``nx`` (the ``DiGraph``), the clip table and how it was made.

    Parameters
    ----------
    graph : networkx.DiGraph
        Nodes and edges as described in the module docstring.
    clips : sequence of ClipInfo
        Every clip that went into the build (also those pruning removed entirely).
    parameters : mapping
        Every build and prune parameter (``{"build": {...}, "prune": {...}, "detector": {...}}``).
    prune_report : PruneReport or None
        What pruning cut, if the graph was pruned.
    """

    def __init__(self, graph: nx.DiGraph, clips: Iterable[ClipInfo],
                 parameters: Mapping[str, Any] | None = None, prune_report: Any = None) -> None:
        self.nx = graph
        self.clips: tuple[ClipInfo, ...] = tuple(clips)
        self.parameters: dict[str, Any] = copy.deepcopy(dict(parameters or {}))
        self.prune_report = prune_report
        self._clip_index = {c.name: k for k, c in enumerate(self.clips)}
        if len(self._clip_index) != len(self.clips):
            names = [c.name for c in self.clips]
            dupes = sorted({n for n in names if names.count(n) > 1})
            raise InputError(f"clips: names must be unique, repeated: {dupes}")

    def __repr__(self) -> str:
        return (f"MotionGraph({self.nx.number_of_nodes()} nodes, {self.n_transitions} transitions, "
                f"{self.n_frames} of {self.captured_frames} frames, labels={list(self.labels)})")

    # -- clips ---------------------------------------------------------------------------------
    def clip(self, name: str) -> ClipInfo:
        """The clip called ``name``; an unknown name raises :class:`InputError` listing some."""
        return self.clips[self.clip_index(name)]

    def clip_index(self, name: str) -> int:
        try:
            return self._clip_index[name]
        except KeyError:
            known = sorted(self._clip_index)
            shown = ", ".join(known[:10]) + (" …" if len(known) > 10 else "")
            raise InputError(f"no clip named {name!r} in the graph; clips are {shown}") from None

    @property
    def captured_frames(self) -> int:
        """Frames of every clip in the clip table (what reconstructing everything would cost)."""
        return sum(c.frames for c in self.clips)

    # -- nodes and edges -------------------------------------------------------------------------
    @property
    def n_frames(self) -> int:
        """Frames the graph's nodes cover."""
        return sum(d["stop"] - d["start"] for _, d in self.nx.nodes(data=True))

    @property
    def n_transitions(self) -> int:
        return sum(1 for _, _, k in self.nx.edges(data="kind") if k == TRANSITION)

    def check_node(self, node: str) -> str:
        """Return ``node`` if it is in the graph, else raise :class:`GraphError` naming it."""
        if node not in self.nx:
            nodes = list(self.nx.nodes)
            raise GraphError(
                f"no node {node!r} in the graph (it has {len(nodes)} nodes, e.g. "
                f"{', '.join(map(repr, nodes[:3]))})")
        return node

    def node_frames(self, node: str) -> int:
        """Length of ``node`` in frames."""
        data = self.nx.nodes[node]
        return int(data["stop"] - data["start"])

    def edge(self, source: str, target: str) -> Edge:
        """The edge ``source → target``; a missing edge raises :class:`GraphError` naming both."""
        try:
            d = self.nx.edges[source, target]
        except KeyError:
            raise GraphError(f"no edge from node {source!r} to node {target!r}") from None
        return Edge(source, target, d["kind"], float(d["cost"]), d.get("cost_per_joint_mm"),
                    float(d["yaw"]), (float(d["offset"][0]), float(d["offset"][1])),
                    int(d["blend"]))

    # -- labels ----------------------------------------------------------------------------------
    @property
    def labels(self) -> tuple[str, ...]:
        """Every label some node of the graph carries, sorted."""
        found: set[str] = set()
        for _, labels in self.nx.nodes(data="labels"):
            found.update(labels)
        return tuple(sorted(found))

    def check_label(self, label: str) -> str:
        """Return ``label`` if some node has it, else raise :class:`InputError` listing labels."""
        if label not in self.labels:
            raise InputError(
                f"label {label!r}: no node of the graph has it; the graph's labels are "
                f"{list(self.labels)}")
        return label

    def nodes_with_label(self, label: str) -> list[str]:
        """Nodes carrying ``label``, in graph order (unknown labels raise :class:`InputError`)."""
        self.check_label(label)
        return [n for n, labels in self.nx.nodes(data="labels") if label in labels]

    def replace(self, graph: nx.DiGraph | None = None, *,
                parameters: Mapping[str, Any] | None = None,
                prune_report: Any = None) -> MotionGraph:
        """A new graph sharing the clip table, with some parts replaced."""
        return MotionGraph(self.nx if graph is None else graph, self.clips,
                           self.parameters if parameters is None else parameters,
                           self.prune_report if prune_report is None else prune_report)


@dataclass(frozen=True, eq=False)
class GraphArrays:
    """The graph as flat arrays (node order = ``graph.nx`` order), for vectorised algorithms.

    ``clip (N,) int`` indexes ``graph.clips``; ``start, stop, length (N,) int`` frames;
    ``src, dst (E,) int`` node indices; ``cost (E,) float`` metres; ``transition (E,) bool``.
    """

    nodes: tuple[str, ...]
    index: Mapping[str, int]
    clip: np.ndarray
    start: np.ndarray
    stop: np.ndarray
    src: np.ndarray
    dst: np.ndarray
    cost: np.ndarray
    transition: np.ndarray

    @property
    def length(self) -> np.ndarray:
        return self.stop - self.start

    def adjacency(self, weights: np.ndarray | None = None, *, transpose: bool = False) -> Any:
        """``scipy.sparse.csr_array`` (N, N) of the edges (weights default to 1)."""
        from scipy.sparse import csr_array

        n = len(self.nodes)
        w = np.ones(len(self.src)) if weights is None else np.asarray(weights, dtype=np.float64)
        rows, cols = (self.dst, self.src) if transpose else (self.src, self.dst)
        return csr_array((w, (rows, cols)), shape=(n, n))


def graph_arrays(graph: MotionGraph) -> GraphArrays:
    """Flatten ``graph`` into :class:`GraphArrays`."""
    g = graph.nx
    nodes = tuple(g.nodes)
    index = {n: k for k, n in enumerate(nodes)}
    n = len(nodes)
    clip = np.empty(n, dtype=np.int64)
    start = np.empty(n, dtype=np.int64)
    stop = np.empty(n, dtype=np.int64)
    for k, (_, d) in enumerate(g.nodes(data=True)):
        clip[k] = graph.clip_index(d["clip"])
        start[k] = d["start"]
        stop[k] = d["stop"]
    m = g.number_of_edges()
    src = np.empty(m, dtype=np.int64)
    dst = np.empty(m, dtype=np.int64)
    cost = np.empty(m, dtype=np.float64)
    transition = np.empty(m, dtype=bool)
    for k, (u, v, d) in enumerate(g.edges(data=True)):
        src[k] = index[u]
        dst[k] = index[v]
        cost[k] = d["cost"]
        transition[k] = d["kind"] == TRANSITION
    return GraphArrays(nodes, index, clip, start, stop, src, dst, cost, transition)
