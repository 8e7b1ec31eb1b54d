"""Pictures of a motion graph a designer can read.

:func:`draw_graph` draws one box per label (``by='label'``, the default) or per clip
(``by='clip'``, clips of a take in a row in time order), each saying the frames and nodes it
holds; the transitions between two boxes are *bundled* into one arrow whose width grows with their
number and whose label gives the count and the best / median jump (mm per joint, measured at the
cut when the clips are given, else the detector's score per joint). Transitions within a box are
summed up inside it. ``by='frames'`` draws the per-node timeline (one row per clip, every
transition a line): the detail, only on request. Uses matplotlib's Agg backend only (no display
needed); matplotlib is imported inside the functions.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from fvvgraph.graph.model import TRANSITION, MotionGraph
from fvvgraph.plots import new_figure, save_figure

__all__ = ["PICTURE_KINDS", "draw_graph", "draw_timeline"]

#: Values of :func:`draw_graph`'s ``by``.
PICTURE_KINDS = ("label", "clip", "frames")
#: Labels the segmenter gives, placed round the circle in the order a take plays them.
_ACTING_ORDER = ("stand", "start", "walk", "turn", "stop")
#: Clip boxes per row with ``by='clip'``.
_PER_ROW = 12


def draw_graph(graph: MotionGraph, path: str | os.PathLike[str] | None = None, *,
               by: str = "label", clips: Any = None, title: str | None = None,
               dpi: int = 110) -> Any:
    """Draw ``graph`` (see the module docstring); save it to ``path`` (PNG/SVG/PDF, atomically)
    if given.

    Parameters
    ----------
    graph : MotionGraph
    path : path, optional
    by : {'label', 'clip', 'frames'}
        One box per label, one box per clip, or the per-node timeline.
    clips : mapping of name to Clip, or sequence of Clip, optional
        With them the bundles give the jump measured at the cut (:mod:`fvvgraph.graph.cuts`).
    title : str, optional
    dpi : int

    Returns the ``matplotlib.figure.Figure``.
    """
    from fvvgraph.errors import InputError

    if by not in PICTURE_KINDS:
        raise InputError(f"picture: 'by' must be one of {list(PICTURE_KINDS)}, got {by!r}")
    if by == "frames":
        return draw_timeline(graph, path, title=title, dpi=dpi)
    return _draw_boxes(graph, path, by=by, clips=clips, title=title, dpi=dpi)


def _jumps(graph: MotionGraph, clips: Any) -> dict[tuple[str, str], float]:
    edges = [(u, v) for u, v, k in graph.nx.edges(data="kind") if k == TRANSITION]
    if clips is not None:
        from fvvgraph.graph.cuts import measure_cuts

        table = measure_cuts(graph, clips, edges)
        return dict(zip(edges, table.jump_mm.tolist(), strict=True))
    out = {}
    for u, v in edges:
        x = graph.nx.edges[u, v].get("cost_per_joint_mm")
        out[(u, v)] = float("nan") if x is None else float(x)
    return out


def _draw_boxes(graph: MotionGraph, path: str | os.PathLike[str] | None, *, by: str,
                clips: Any, title: str | None, dpi: int) -> Any:
    from matplotlib import colormaps
    from matplotlib.patches import FancyArrowPatch, FancyBboxPatch

    g = graph.nx
    labels = list(graph.labels)
    palette = colormaps["tab10"]
    colour = {lab: palette(k % 10) for k, lab in enumerate(labels)}

    def group(node: str) -> str:
        d = g.nodes[node]
        if by == "label":
            return d["labels"][0] if d["labels"] else "(no label)"
        return str(d["clip"])

    # Boxes and where they go: labels on a circle; clips in rows, one per take, in time order.
    frames: dict[str, int] = {}
    nodes: dict[str, int] = {}
    for v, d in g.nodes(data=True):
        key = group(v)
        frames[key] = frames.get(key, 0) + int(d["stop"] - d["start"])
        nodes[key] = nodes.get(key, 0) + 1
    if by == "label":
        acting = [x for x in _ACTING_ORDER if x in frames]
        keys = acting + [x for x in labels if x in frames and x not in acting]
        keys += sorted(set(frames) - set(keys))
        angle = np.pi / 2 - 2 * np.pi * np.arange(len(keys)) / max(len(keys), 1)
        place = {k: (np.cos(a) * 3.0, np.sin(a) * 2.2) for k, a in zip(keys, angle, strict=True)}
        size, width, height = (10.0, 8.0), 1.5, 0.75
    else:
        rows: dict[str, list[Any]] = {}
        for c in graph.clips:
            if c.name in frames:
                rows.setdefault(c.take_name, []).append(c)
        keys = []
        place = {}
        line = 0.0
        for _, members in sorted(rows.items()):  # a take reads left to right, wrapped
            ordered = sorted(members, key=lambda c: c.take_start)
            for k, c in enumerate(ordered):
                keys.append(c.name)
                place[c.name] = ((k % _PER_ROW) * 1.6, -(line + k // _PER_ROW) * 1.6)
            line += -(-len(ordered) // _PER_ROW) + 0.5
        size = (14.0, max(3.0, 1.05 * line + 1.5))
        width, height = 1.3, 0.62

    jumps = _jumps(graph, clips)
    bundles: dict[tuple[str, str], list[float]] = {}
    for (u, v), jump in jumps.items():
        bundles.setdefault((group(u), group(v)), []).append(jump)
    # Continuations from one box into another: a clip playing on into the next of its take.
    flows: dict[tuple[str, str], int] = {}
    for u, v, kind in g.edges(data="kind"):
        if kind != TRANSITION and group(u) != group(v):
            flows[(group(u), group(v))] = flows.get((group(u), group(v)), 0) + 1

    fig = new_figure(*size, dpi=dpi)
    ax = fig.add_subplot()
    ax.set_axis_off()
    ax.set_aspect("equal")
    what = "jump" if clips is not None else "score"

    def summary(values: list[float]) -> str:
        x = np.asarray(values, dtype=np.float64)
        x = x[np.isfinite(x)]
        if not x.size:
            return f"{len(values)}"
        return f"{len(values)}: {x.min():.0f}/{np.median(x):.0f} mm"

    counts = [len(x) for (a, b), x in bundles.items() if a != b]
    top = max(counts, default=1)
    for (a, b), values in sorted(bundles.items()):
        if a == b:
            continue
        (xa, ya), (xb, yb) = place[a], place[b]
        arrow = FancyArrowPatch((xa, ya), (xb, yb), connectionstyle="arc3,rad=0.18",
                                arrowstyle="-|>", mutation_scale=10,
                                linewidth=0.6 + 3.0 * np.log1p(len(values)) / np.log1p(top),
                                color="0.35", alpha=0.75, shrinkA=22, shrinkB=22, zorder=1)
        ax.add_patch(arrow)
        # the label sits on the arc's bulge, to the right of the direction of travel
        mx, my = (xa + xb) / 2, (ya + yb) / 2
        nx_, ny_ = (yb - ya), -(xb - xa)
        norm = np.hypot(nx_, ny_) or 1.0
        bulge = 0.09 * np.hypot(xb - xa, yb - ya)
        ax.text(mx + nx_ / norm * bulge, my + ny_ / norm * bulge, summary(values),
                fontsize=6 if by == "clip" else 7, ha="center", va="center", zorder=3,
                bbox={"boxstyle": "round,pad=0.15", "fc": "white", "ec": "none", "alpha": 0.8})
    for (a, b), n in sorted(flows.items()):
        (xa, ya), (xb, yb) = place[a], place[b]
        ax.add_patch(FancyArrowPatch((xa, ya), (xb, yb), connectionstyle="arc3,rad=-0.12",
                                     arrowstyle="-|>", mutation_scale=9, linewidth=0.8,
                                     linestyle=(0, (3, 2)), color="tab:blue", alpha=0.6,
                                     shrinkA=22, shrinkB=22, zorder=1))
        if by == "label":  # on the arc's bulge, left of the direction of travel
            nx_, ny_ = -(yb - ya), (xb - xa)
            norm = np.hypot(nx_, ny_) or 1.0
            bulge = 0.06 * np.hypot(xb - xa, yb - ya)
            ax.text((xa + xb) / 2 + nx_ / norm * bulge, (ya + yb) / 2 + ny_ / norm * bulge,
                    f"{n} plays on", fontsize=6, color="tab:blue", ha="center", va="center",
                    zorder=3)
    for key in keys:
        x, y = place[key]
        lab = key if by == "label" else next(
            (c.labels[0] for c in graph.clips if c.name == key and c.labels), key)
        box = FancyBboxPatch((x - width / 2, y - height / 2), width, height,
                             boxstyle="round,pad=0.05", fc=colour.get(lab, (0.7, 0.7, 0.7, 1)),
                             ec="0.2", lw=0.8, alpha=0.9, zorder=2)
        ax.add_patch(box)
        inner = bundles.get((key, key), [])
        text = f"{key}\n{frames[key]} frames, {nodes[key]} nodes"
        if inner:
            text += f"\nwithin: {summary(inner)}"
        ax.text(x, y, text, fontsize=8 if by == "label" else 5, ha="center", va="center",
                zorder=4)
    xs = [p[0] for p in place.values()] or [0.0]
    ys = [p[1] for p in place.values()] or [0.0]
    ax.set_xlim(min(xs) - width, max(xs) + width)
    ax.set_ylim(min(ys) - height * 1.5, max(ys) + height * 1.5)
    ax.set_title(title or (
        f"{g.number_of_nodes()} nodes, {graph.n_transitions} transitions, {graph.n_frames} of "
        f"{graph.captured_frames} frames kept\narrows: transitions bundled by {by} (count: "
        f"best/median {what} per joint); dashed: a clip playing on into the next"), fontsize=9)
    if path is not None:
        save_figure(fig, path)
    return fig


def draw_timeline(graph: MotionGraph, path: str | os.PathLike[str] | None = None, *,
                  title: str | None = None, dpi: int = 110) -> Any:
    """The per-node timeline of ``graph``; save it to ``path`` (PNG/SVG/PDF, atomically).

    Rows are clips (in the clip table's order), x is frames. Grey: captured frames; coloured by
    first label: frames the graph keeps; ticks: node boundaries; lines: transitions from the end
    of the source node to the start of the target node, darker for cheaper ones.

    Returns the ``matplotlib.figure.Figure``.
    """
    from matplotlib.collections import LineCollection

    clips = graph.clips
    rows = {c.name: k for k, c in enumerate(clips)}
    labels = list(graph.labels)
    fig = new_figure(10, max(2.5, 0.28 * len(clips) + 1.2), dpi=dpi)
    ax = fig.add_subplot()
    from matplotlib import colormaps

    palette = colormaps["tab10"]
    colour = {lab: palette(k % 10) for k, lab in enumerate(labels)}
    for k, info in enumerate(clips):
        ax.barh(k, info.frames, left=0, height=0.5, color="0.88", edgecolor="none")
    for _, d in graph.nx.nodes(data=True):
        k = rows[d["clip"]]
        col = colour[d["labels"][0]] if d["labels"] else "0.4"
        ax.barh(k, d["stop"] - d["start"], left=d["start"], height=0.5, color=col,
                edgecolor="white", linewidth=0.3)
    segments, costs = [], []
    for u, v, d in graph.nx.edges(data=True):
        if d["kind"] != TRANSITION:
            continue
        du, dv = graph.nx.nodes[u], graph.nx.nodes[v]
        segments.append([(du["stop"], rows[du["clip"]]), (dv["start"], rows[dv["clip"]])])
        costs.append(d["cost"])
    if segments:
        c = np.asarray(costs)
        span = np.ptp(c) or 1.0
        alpha = 0.15 + 0.6 * (1.0 - (c - c.min()) / span)
        cols = np.zeros((len(c), 4))
        cols[:, 3] = alpha
        ax.add_collection(LineCollection(segments, colors=cols, linewidths=0.6))
    ax.set_yticks(range(len(clips)), [c.name for c in clips], fontsize=7)
    ax.invert_yaxis()
    ax.set_xlabel("frame")
    ax.set_xlim(0, max(c.frames for c in clips))
    for lab in labels:
        ax.barh(np.nan, 0, color=colour[lab], label=lab)
    if labels:
        ax.legend(loc="lower right", fontsize=7, ncols=min(len(labels), 6))
    ax.set_title(title or f"{graph.nx.number_of_nodes()} nodes, {len(segments)} transitions, "
                          f"{graph.n_frames} of {graph.captured_frames} frames kept", fontsize=9)
    fig.tight_layout()
    if path is not None:
        save_figure(fig, path)
    return fig
