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
    fig = draw_graph(prune_graph(three_clips), path)
    image = mpimg.imread(path)
    assert image.shape[0] > 100 and image.shape[1] > 500
    assert np.std(image[..., :3]) > 0.05  # not a blank canvas
    assert [t.get_text() for t in fig.axes[0].get_yticklabels()] == ["stand_01", "walk_01",
                                                                    "stop_01"]
