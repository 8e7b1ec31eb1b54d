"""Heatmaps: a PNG with the expected size, darker where scores are lower, big matrices pooled."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from fvvgraph.errors import InputError
from fvvgraph.plots import _colormap, _min_pool, plot_score_heatmap


def test_writes_a_png(tmp_path: Path, rng: np.random.Generator) -> None:
    from matplotlib.image import imread

    scores = rng.uniform(size=(40, 30))
    scores[3, 4] = np.nan
    out = plot_score_heatmap(scores, tmp_path / "h.png", title="walk vs stop", xlabel="stop",
                             ylabel="walk", matches=np.array([[1, 2], [10, 20]]), dpi=50)
    image = imread(out)
    assert image.shape[:2] == (300, 350)  # 7 x 6 inches at 50 dpi
    assert image[..., :3].std() > 0.05  # not blank
    assert [p.name for p in tmp_path.iterdir()] == ["h.png"]  # no temporary left


def test_lower_scores_are_darker() -> None:
    cmap = _colormap()
    low, high = np.array(cmap(0.0)[:3]), np.array(cmap(1.0)[:3])
    assert low.sum() < 0.3 < 2.0 < high.sum()


def test_min_pool_keeps_the_dips(rng: np.random.Generator) -> None:
    m = rng.uniform(size=(7, 5))
    m[0, 0] = np.nan
    m[6, 4] = -1.0
    pooled = _min_pool(m, 3)
    assert pooled.shape == (3, 2)
    assert pooled[2, 1] == -1.0
    assert_allclose(pooled[0, 0], np.nanmin(m[:3, :3]))
    assert np.isnan(_min_pool(np.full((2, 2), np.nan), 2)).all()


def test_large_matrix_is_pooled(tmp_path: Path) -> None:
    big = np.add.outer(np.arange(2500.0), np.arange(1300.0))
    out = plot_score_heatmap(big, tmp_path / "big.png", title="t", xlabel="x", ylabel="y", dpi=40)
    assert out.read_bytes()[:4] == b"\x89PNG"


@pytest.mark.parametrize(("matrix", "matches"), [(np.zeros(3), None), (np.zeros((0, 4)), None),
                                                 (np.zeros((3, 3)), np.zeros((2, 3)))],
                         ids=["1d", "empty", "matches-shape"])
def test_bad_input_raises(tmp_path: Path, matrix: np.ndarray, matches: np.ndarray | None) -> None:
    with pytest.raises(InputError, match="heatmap 't'"):
        plot_score_heatmap(matrix, tmp_path / "x.png", title="t", xlabel="x", ylabel="y",
                           matches=matches)
    assert not (tmp_path / "x.png").exists()
