"""A picture of a motion graph: one row per clip, kept frames as bars, transitions as lines.

Clip timelines read better than a force layout for motion graphs: where a clip was cut, which
frames pruning dropped and how clips connect are all visible at once. Uses matplotlib's Agg
backend only (no display needed); matplotlib is imported inside the function.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from fvvgraph.graph.model import TRANSITION, MotionGraph
from fvvgraph.plots import new_figure, save_figure

__all__ = ["draw_graph"]


def draw_graph(graph: MotionGraph, path: str | os.PathLike[str] | None = None, *,
               title: str | None = None, dpi: int = 110) -> Any:
    """Draw ``graph``; save it to ``path`` (PNG/SVG/PDF, atomically) if given.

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
