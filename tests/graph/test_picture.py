"""The graph picture (Agg backend, no display)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from fvvgraph.graph.model import MotionGraph
from fvvgraph.graph.picture import draw_graph
from fvvgraph.graph.prune import prune_graph


def test_picture_is_written(three_clips: MotionGraph, tmp_path: Path) -> None:
    import matplotlib.image as mpimg

    path = tmp_path / "graph.png"
    fig = draw_graph(prune_graph(three_clips), path, by="frames")
    image = mpimg.imread(path)
    assert image.shape[0] > 100 and image.shape[1] > 500
    assert np.std(image[..., :3]) > 0.05  # not a blank canvas
    assert [t.get_text() for t in fig.axes[0].get_yticklabels()] == ["stand_01", "walk_01",
                                                                    "stop_01"]


def test_default_picture_bundles_transitions_by_label(three_clips: MotionGraph,
                                                      tmp_path: Path) -> None:
    import pytest

    from fvvgraph.errors import InputError

    graph = prune_graph(three_clips)
    fig = draw_graph(graph, tmp_path / "labels.png")
    texts = [t.get_text() for t in fig.axes[0].texts]
    boxes = [t for t in texts if "frames," in t]
    assert sorted(t.split("\n")[0] for t in boxes) == sorted(graph.labels)
    # every transition is counted once, in a bundle between boxes or inside one
    counted = 0
    for t in texts:
        for part in t.split("\n"):
            part = part.removeprefix("within: ")
            if part[:1].isdigit() and "mm" in part:
                counted += int(part.split(":")[0])
    assert counted == graph.n_transitions
    assert (tmp_path / "labels.png").stat().st_size > 5000
    draw_graph(graph, tmp_path / "clips.png", by="clip")
    with pytest.raises(InputError, match="'by' must be one of"):
        draw_graph(graph, by="hairball")
