"""Every transition checked at the cut on the reconstructed surfaces, beside the skeleton's jump.

For a transition ``u → v`` the skeleton's jump (:mod:`fvvgraph.graph.cuts`) compares the pose
the source would have played next, ``A[i + 1]`` (``i + 1 = u.stop``), with the target's first
pose moved by the edge's floor transform, ``T(B[j + 1])`` (``j + 1 = v.start``). The surface
check compares the same two frames' meshes: the mesh of ``A[i + 1]`` against the mesh of
``B[j + 1]`` moved by ``T``, by the symmetric surface distance of :mod:`fvvgraph.graph.surface`
(mean and 95th percentile over both surfaces, millimetres, on a fixed seeded sample).

Clothing, hair and cloth move where the skeleton does not, so the two can disagree: a
transition is *flagged* when one passes its limit and the other does not — the skeleton's jump
at most ``jump_limit_mm`` per joint, the surface's 95th percentile at most
``surface_limit_mm``, by default :data:`SURFACE_PER_JUMP` times the jump limit: a body's
surface that follows its skeleton parts at its 95th percentile by 1.0–1.6 times the skeleton's
mean joint jump (limbs move more than the mean joint; measured on the virtual studio's
undressed avatar at the 23 cuts of the demo's plan), so a cut past that limit that the skeleton
passes is one the skeleton-only detector cannot see — the skirt's hem swinging on, in the demo.
The opposite is a pose difference the surface hides.

Requirements read like :func:`fvvgraph.graph.quality.parse_requirement`'s, on the metrics of
:data:`SURFACE_METRICS`: ``surface[p95]<=30`` (the worst transition's 95th percentile by
default), ``surface_mean[max]<=15``, ``surface_flagged==0``.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from fvvgraph.clip import Clip
from fvvgraph.errors import InputError
from fvvgraph.graph.meshes import BoundMeshes
from fvvgraph.graph.model import TRANSITION, MotionGraph
from fvvgraph.graph.roots import RootTransform
from fvvgraph.graph.surface import surface_distance

__all__ = [
    "SURFACE_METRICS",
    "SURFACE_PER_JUMP",
    "SurfaceCuts",
    "check_surface_requirements",
    "is_surface_requirement",
    "measure_surface_cuts",
    "parse_surface_requirement",
]

#: Requirement metrics on the surfaces: description, and whether it takes a [statistic].
SURFACE_METRICS: dict[str, tuple[str, bool]] = {
    "surface": ("surface distance at the cut, 95th percentile over the surface, mm "
                "[min|median|p95|max|mean] over transitions (default max)", True),
    "surface_mean": ("surface distance at the cut, mean over the surface (Chamfer), mm "
                     "[min|median|p95|max|mean] over transitions (default max)", True),
    "surface_flagged": ("transitions where surface and skeleton disagree", False),
}
_STATS = ("min", "median", "p95", "max", "mean")
#: The surface limit per millimetre of the skeleton's jump limit (see the module docstring).
SURFACE_PER_JUMP = 1.5
_REQ = re.compile(r"^\s*([a-z_]+)\s*(?:\[\s*([^\]]*?)\s*\])?\s*(>=|<=|==|=|>|<)\s*(.+?)\s*$")
_OPS: dict[str, Callable[[float, float], bool]] = {
    ">=": lambda a, b: a >= b, "<=": lambda a, b: a <= b, ">": lambda a, b: a > b,
    "<": lambda a, b: a < b, "==": lambda a, b: a == b, "=": lambda a, b: a == b}


@dataclass(frozen=True, eq=False)
class SurfaceCuts:
    """The transitions measured at the cut on their meshes (T rows, in measurement order).

    Attributes
    ----------
    source, target : tuple of str
        Node ids.
    source_frame, target_frame : tuple of (take, take frame)
        The two meshes compared: the source's next frame, the target's first.
    jump_mm : (T,) float, millimetres per joint
        The skeleton's jump (:func:`fvvgraph.graph.cuts.cut_jumps`).
    surface_mean_mm, surface_p95_mm : (T,) float, millimetres
        NaN where a mesh was missing (skipped).
    jump_limit_mm, surface_limit_mm : float
    samples, seed : int
        Points per surface and their seed.
    """

    source: tuple[str, ...]
    target: tuple[str, ...]
    source_frame: tuple[tuple[str, int], ...]
    target_frame: tuple[tuple[str, int], ...]
    jump_mm: np.ndarray
    surface_mean_mm: np.ndarray
    surface_p95_mm: np.ndarray
    jump_limit_mm: float
    surface_limit_mm: float
    samples: int
    seed: int

    def __len__(self) -> int:
        return len(self.source)

    @property
    def measured(self) -> np.ndarray:
        """``(T,) bool``: both meshes were there."""
        return np.isfinite(self.surface_p95_mm)

    @property
    def skeleton_passes(self) -> np.ndarray:
        return self.jump_mm <= self.jump_limit_mm

    @property
    def surface_passes(self) -> np.ndarray:
        return self.surface_p95_mm <= self.surface_limit_mm

    @property
    def flagged(self) -> np.ndarray:
        """``(T,) bool``: surface and skeleton disagree (measured rows only)."""
        return self.measured & (self.skeleton_passes != self.surface_passes)

    def statistic(self, column: str, key: str) -> float | None:
        values = getattr(self, column)[self.measured]
        if not values.size:
            return None
        if key == "p95":
            return float(np.percentile(values, 95))
        reduce: dict[str, Callable[[np.ndarray], Any]] = {
            "min": np.min, "median": np.median, "max": np.max, "mean": np.mean}
        return float(reduce[key](values))

    def to_dict(self) -> dict[str, Any]:
        def column(a: np.ndarray) -> list[float | None]:
            return [None if not math.isfinite(x) else round(float(x), 3) for x in a]

        return {
            "jump_limit_mm": self.jump_limit_mm, "surface_limit_mm": self.surface_limit_mm,
            "samples": self.samples, "seed": self.seed, "transitions": len(self),
            "measured": int(self.measured.sum()), "flagged": int(self.flagged.sum()),
            "skeleton_passes_surface_fails": int((self.flagged & self.skeleton_passes).sum()),
            "summary": {c: {k: self.statistic(c, k) for k in _STATS}
                        for c in ("surface_mean_mm", "surface_p95_mm")},
            "per_transition": {
                "source": list(self.source), "target": list(self.target),
                "source_mesh": [list(x) for x in self.source_frame],
                "target_mesh": [list(x) for x in self.target_frame],
                "jump_mm": column(self.jump_mm),
                "surface_mean_mm": column(self.surface_mean_mm),
                "surface_p95_mm": column(self.surface_p95_mm),
                "flagged": [bool(x) for x in self.flagged]},
        }

    def format(self) -> str:
        lines = [f"at the cut on the surfaces ({len(self)} transitions, {self.samples} points a "
                 f"surface; flagged where the skeleton's jump <= {self.jump_limit_mm:g} mm and "
                 f"the surface's p95 <= {self.surface_limit_mm:g} mm disagree):"]
        for c, name in (("surface_mean_mm", "surface distance, mean"),
                        ("surface_p95_mm", "surface distance, p95")):
            vals = " / ".join("-" if (x := self.statistic(c, k)) is None else f"{x:.3g}"
                              for k in ("min", "median", "p95", "max"))
            lines.append(f"  {name:<26} {vals} mm (min / median / p95 / max)")
        unmeasured = int((~self.measured).sum())
        if unmeasured:
            lines.append(f"  {unmeasured} transition(s) not measured: a mesh was missing")
        flagged = np.flatnonzero(self.flagged)
        lines.append(f"  flagged: {len(flagged)} of {int(self.measured.sum())} "
                     f"({int((self.flagged & self.skeleton_passes).sum())} the skeleton passes "
                     "and the surface fails)")
        lines.append(f"  {'transition':<44} {'skeleton':>9} {'surface':>8} {'p95':>7}")
        for k in range(len(self)):
            mark = " <- flagged" if self.flagged[k] else ""
            sm, sp = self.surface_mean_mm[k], self.surface_p95_mm[k]
            surf = "-" if not math.isfinite(sm) else f"{sm:.1f}"
            p95 = "-" if not math.isfinite(sp) else f"{sp:.1f}"
            edge = f"{self.source[k]} -> {self.target[k]}"
            lines.append(f"  {edge:<44} {self.jump_mm[k]:>6.1f} mm {surf:>5} mm {p95:>4} mm"
                         f"{mark}")
        return "\n".join(lines)


def measure_surface_cuts(graph: MotionGraph, clips: Mapping[str, Clip] | Sequence[Clip],
                         meshes: BoundMeshes, *, edges: Sequence[tuple[str, str]] | None = None,
                         jump_limit_mm: float = 30.0, surface_limit_mm: float | None = None,
                         samples: int = 4000, seed: int = 0,
                         progress: Callable[[int], None] | None = None) -> SurfaceCuts:
    """Measure every transition (or ``edges``) at the cut on its two meshes.

    Parameters
    ----------
    graph : MotionGraph
    clips : mapping of name to Clip, or sequence of Clip
    meshes : BoundMeshes
        :func:`fvvgraph.graph.meshes.bind_meshes` of the graph.
    edges : sequence of (source, target), optional
        Default: every transition, in ``graph.nx`` order.
    jump_limit_mm : float, millimetres per joint
    surface_limit_mm : float, millimetres, optional
        Default: :data:`SURFACE_PER_JUMP` × ``jump_limit_mm``.
    samples : int
        Points per surface.
    seed : int
        Seeds the surface samples (the same points for the same mesh, every transition).
    progress : callable, optional
        Called with 1 per transition measured.
    """
    from fvvgraph.graph.cuts import cut_jumps

    limit = float(SURFACE_PER_JUMP * jump_limit_mm if surface_limit_mm is None
                  else surface_limit_mm)
    if not (jump_limit_mm > 0 and limit > 0):
        raise InputError(f"surface cuts: limits must be positive mm, got jump {jump_limit_mm!r}"
                         f" and surface {surface_limit_mm!r}")
    if meshes.graph is not graph:
        raise InputError("surface cuts: the meshes were bound to another graph")
    if edges is None:
        edges = [(u, v) for u, v, k in graph.nx.edges(data="kind") if k == TRANSITION]
    edges = list(edges)
    jumps = (cut_jumps(graph, clips, edges) if edges else np.zeros(0))
    g = graph.nx
    tick = progress or (lambda n: None)
    cache: dict[str, Any] = {}

    def mesh(clip: str, frame: int) -> Any:
        path = meshes.path(clip, frame)
        if path is None:
            return None
        key = str(path)
        if key not in cache:
            if len(cache) > 64:
                cache.pop(next(iter(cache)))
            cache[key] = meshes.read(clip, frame)
        return cache[key]

    mean, p95, src, dst = [], [], [], []
    for u, v in edges:
        edge = graph.edge(u, v)
        du, dv = g.nodes[u], g.nodes[v]
        a_clip, b_clip = str(du["clip"]), str(dv["clip"])
        a_frame = min(int(du["stop"]), graph.clip(a_clip).frames - 1)
        b_frame = int(dv["start"])
        src.append(meshes.take_frame(a_clip, a_frame))
        dst.append(meshes.take_frame(b_clip, b_frame))
        a, b = mesh(a_clip, a_frame), mesh(b_clip, b_frame)
        if a is None or b is None:
            mean.append(math.nan)
            p95.append(math.nan)
        else:
            moved = RootTransform(edge.yaw, *edge.offset).apply(b.vertices)
            d = surface_distance(a.vertices, a.faces, moved, b.faces, samples=samples,
                                 seed=seed)
            mean.append(d.mean_mm)
            p95.append(d.p95_mm)
        tick(1)
    return SurfaceCuts(tuple(u for u, _ in edges), tuple(v for _, v in edges), tuple(src),
                       tuple(dst), np.asarray(jumps, dtype=np.float64),
                       np.array(mean, dtype=np.float64), np.array(p95, dtype=np.float64),
                       float(jump_limit_mm), limit, int(samples), int(seed))


def is_surface_requirement(text: str) -> bool:
    """Whether a requirement's metric is one of :data:`SURFACE_METRICS`."""
    m = _REQ.match(text)
    return m is not None and m.group(1) in SURFACE_METRICS


def parse_surface_requirement(text: str) -> tuple[str, str | None, str, float]:
    m = _REQ.match(text)
    if not m or m.group(1) not in SURFACE_METRICS:
        raise InputError(f"requirement {text!r}: expected one of {sorted(SURFACE_METRICS)} "
                         "as METRIC[STAT]OP VALUE, e.g. 'surface[max]<=30'")
    metric, stat, op, raw = m.groups()
    if stat and not SURFACE_METRICS[metric][1]:
        raise InputError(f"requirement {text!r}: metric {metric!r} takes no [statistic]")
    if stat and stat not in _STATS:
        raise InputError(f"requirement {text!r}: {metric} takes [{'|'.join(_STATS)}]")
    try:
        value = float(raw)
    except ValueError:
        raise InputError(f"requirement {text!r}: value {raw!r} is not a number") from None
    return metric, stat, op, value


def check_surface_requirements(cuts: SurfaceCuts, requirements: Sequence[str]) -> list[str]:
    """The failures of surface requirements (readable lines; empty when all hold). Malformed
    ones raise :class:`InputError`."""
    failures = []
    for text in requirements:
        metric, stat, op, value = parse_surface_requirement(text)
        if metric == "surface_flagged":
            what, got = metric, float(cuts.flagged.sum())
        else:
            key = stat or "max"
            column = "surface_p95_mm" if metric == "surface" else "surface_mean_mm"
            measured = cuts.statistic(column, key)
            if measured is None:
                raise InputError(f"requirement {text!r}: no transition could be measured on "
                                 "its meshes")
            what, got = f"{metric}[{key}]", measured
        if not _OPS[op](got, value):
            failures.append(f"{text}: {what} is {got:g}")
    return failures
