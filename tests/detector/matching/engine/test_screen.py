"""The single-precision screen: its error bound holds, and a screened tile reports what the
double kernel's tile reports."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from fvvgraph.detector.matching.distance import frame_distances
from fvvgraph.detector.matching.engine.features import frame_features
from fvvgraph.detector.matching.engine.screen import screen_tolerance
from fvvgraph.detector.matching.engine.tiles import (
    PairJob,
    Settings,
    Tile,
    TileResult,
    process_tile,
)
from fvvgraph.detector.matching.temporal import temporal_filter

from ._clips import walk


@pytest.fixture(scope="module")
def real_takes(mocap_takes):  # type: ignore[no-untyped-def]
    from fvvgraph.io.mocap import read_bvh

    return [read_bvh(path) for path in mocap_takes]


def _screened_static(kernels, fa, fb):  # type: ignore[no-untyped-def]
    out = np.empty((fa.n_frames, fb.n_frames), np.float32)
    degenerate = np.zeros(out.shape, dtype=bool)
    need = np.ones((fa.n_frames, fb.chunks[0].shape[0]), dtype=bool)
    kernels.block32(fa.coords, fa.coords32, fa.radius_norm, 0, fa.n_frames, fb.chunks, 0,
                    fb.n_frames, need, out, degenerate)
    return out.astype(np.float64), degenerate


@pytest.mark.parametrize("alignment", ["centroid", "floor"])
def test_screen_error_is_well_inside_its_bound(real_takes, alignment: str,  # type: ignore[no-untyped-def]
                                               c_kernels) -> None:  # type: ignore[no-untyped-def]
    a, b = real_takes[0].positions[1000:1400], real_takes[1].positions[500:900]
    fa, fb = frame_features(a, alignment), frame_features(b, alignment)
    screened, degenerate = _screened_static(c_kernels, fa, fb)
    direct = frame_distances(a, b, alignment=alignment)
    tol = screen_tolerance(fa.extent(), fb.extent(), fa.n_joints)
    error = np.abs(screened - direct)[~degenerate]
    # The bound is four times the worst case of the analysis; the real error is far below.
    assert error.max() <= tol / 4
    assert error.max() > 0  # float32 really is in use


def _compare(ref: TileResult, got: TileResult, job: PairJob, s: Settings) -> None:
    """``got`` (screened) against ``ref`` (double kernel). With ``job.skip_above = -inf`` the
    screen may rule out cells above ``s.high``: its best is then checked only if it is below."""
    assert got.n_candidates == ref.n_candidates
    # The band is reported at the screen's precision: a superset of the double kernel's, whose
    # extra cells lie within the screen's margin of its ends; values within that margin.
    margin = job.screen_tol
    assert got.n_below <= ref.n_below
    assert np.isin(ref.band_cells, got.band_cells).all()
    extra = ~np.isin(got.band_cells, ref.band_cells)
    edge = np.minimum(np.abs(got.band_values - s.low), np.abs(got.band_values - s.high))
    assert (edge[extra] <= margin).all()
    common = dict(zip(got.band_cells.tolist(), got.band_values.tolist(), strict=True))
    for cell, value in zip(ref.band_cells.tolist(), ref.band_values.tolist(), strict=True):
        assert abs(common[cell] - value) <= margin
    assert got.n_below + got.band_cells.size >= ref.n_below + ref.band_cells.size
    best_known = job.skip_above > -np.inf or ref.best_value <= s.high
    pairs = [("match_cells", "match_values")] + ([("best_cells", "best_values")] if best_known
                                                 else [])
    for cells, values in pairs:
        r_order, g_order = np.argsort(getattr(ref, cells)), np.argsort(getattr(got, cells))
        np.testing.assert_array_equal(getattr(got, cells)[g_order], getattr(ref, cells)[r_order])
        np.testing.assert_allclose(getattr(got, values)[g_order],
                                   getattr(ref, values)[r_order], rtol=1e-12, atol=1e-15)
    order_r, order_g = np.argsort(ref.match_cells), np.argsort(got.match_cells)
    np.testing.assert_array_equal(got.match_ties[order_g], ref.match_ties[order_r])
    if best_known:
        np.testing.assert_allclose(got.best_value, ref.best_value, rtol=1e-12, atol=1e-15)
    else:
        assert got.best_value >= ref.best_value


@pytest.mark.parametrize("prune", [False, True], ids=["keep-best", "prune"])
@pytest.mark.parametrize("local_minima", [True, False])
@pytest.mark.parametrize("quantile_band", [False, True])
def test_screened_tile_reports_what_the_double_kernel_does(real_takes, local_minima: bool,  # type: ignore[no-untyped-def]
                                                           quantile_band: bool,
                                                           prune: bool,
                                                           c_kernels) -> None:
    fa, fb = frame_features(real_takes[0]), frame_features(real_takes[1])
    screened = PairJob.make(0, 1, fa, fb, "c")
    double = replace(screened, screen_tol=np.inf)
    if prune:  # the engine's first pass: cells above the band may be ruled out
        screened = replace(screened, skip_above=-np.inf)
    sample = temporal_filter(frame_distances(real_takes[0].positions[2000:2300],
                                             real_takes[1].positions[1000:1300]), 2)
    low, high = np.quantile(sample, [0.02, 0.08]) if quantile_band else [np.quantile(
        sample, 0.05)] * 2
    s = Settings(window=2, self_exclusion=30, local_minima=local_minima, rescale=True,
                 floor=False, low=float(low), high=float(high))
    for tile in (Tile(0, 2000, 2256, 1000, 1256), Tile(0, 0, 256, 0, 256),
                 Tile(0, 7168, fa.n_frames, 3840, fb.n_frames)):
        ref, got = process_tile(double, tile, s), process_tile(screened, tile, s)
        assert ref.n_candidates > 0
        _compare(ref, got, screened, s)


@pytest.mark.parametrize("local_minima", [True, False])
@pytest.mark.parametrize("kind", ["same", "offset"])
def test_screened_tile_across_the_trivial_band(real_takes, kind: str,  # type: ignore[no-untyped-def]
                                              local_minima: bool, c_kernels) -> None:
    """A clip against itself, and two clips of one take, on tiles across their trivial band:
    the cells near it (frames a few apart: nearly all below the threshold) are ruled out
    unless a candidate or a candidate's neighbour, and the tile still reports what the
    double kernel does, its local minima at the band's edge among them."""
    take = real_takes[0]
    if kind == "same":
        fa = fb = frame_features(take)
        screened = PairJob.make(0, 0, fa, fb, "c")
        tiles = (Tile(0, 2000, 2256, 2000, 2256), Tile(0, 2000, 2256, 2200, 2456))
    else:  # frames [0, 3000) against [1000, 4000) of the same take
        fa, fb = frame_features(take.positions[:3000]), frame_features(take.positions[1000:4000])
        screened = PairJob.make(0, 1, fa, fb, "c", take_offset=1000)
        tiles = (Tile(0, 2000, 2256, 900, 1156), Tile(0, 1100, 1356, 0, 256))
    double = replace(screened, screen_tol=np.inf)
    screened = replace(screened, skip_above=-np.inf)
    s = Settings(window=2, self_exclusion=10, local_minima=local_minima, rescale=True,
                 floor=False, low=0.88, high=0.88)
    for tile in tiles:
        ref, got = process_tile(double, tile, s), process_tile(screened, tile, s)
        assert ref.n_candidates > 0 and ref.match_cells.size > 0
        _compare(ref, got, screened, s)


def test_screen_settles_ties_of_a_still_pose_and_of_a_copy(  # type: ignore[no-untyped-def]
        rng: np.random.Generator, c_kernels) -> None:
    """A pose held still and a clip against its turned copy: neighbours tie within the screen's
    margin everywhere along the diagonal, and the refinement must settle them as doubles do."""
    moving = walk(rng, 120, "m")
    still = moving.positions.copy()
    still[40:90] = still[40] + rng.normal(size=(50, *still.shape[1:])) * 1e-7
    clip = moving.with_(positions=still, name="still")
    fa = frame_features(clip)
    turned = frame_features(clip.positions @ np.array([[0.0, 0, 1], [0, 1, 0], [-1, 0, 0]]))
    for fb in (fa, turned):
        screened = PairJob.make(0, 0 if fb is fa else 1, fa, fb, "c")
        double = replace(screened, screen_tol=np.inf)
        s = Settings(window=2, self_exclusion=3, local_minima=True, rescale=True, floor=False,
                     low=0.5, high=0.5)
        tile = Tile(0, 0, 120, 0, 120)
        _compare(process_tile(double, tile, s), process_tile(screened, tile, s), screened, s)


@pytest.mark.parametrize("same, offset", [(True, None), (False, None), (False, 7),
                                          (False, -30), (False, 55)])
def test_candidate_count_counts_what_candidate_marks(same: bool, offset: int | None) -> None:
    """The count of a tile the bounds rule out whole, row by row, equals the cell mask's."""
    from fvvgraph.detector.matching.engine.screened import candidate_count

    rng = np.random.default_rng(0)
    fa = frame_features(rng.normal(size=(50, 4, 3)))
    fb = fa if same else frame_features(rng.normal(size=(60, 4, 3)))
    job = PairJob.make(0, 0 if same else 1, fa, fb, "c", offset)
    for tile in (Tile(0, 0, 50, 0, fb.n_frames), Tile(0, 10, 33, 5, 41), Tile(0, 40, 50, 0, 12)):
        ii = np.arange(tile.i0, tile.i1)[:, None]
        jj = np.arange(tile.j0, tile.j1)[None, :]
        mask = np.broadcast_to(job.candidate(ii, jj, 10), (ii.size, jj.size))
        assert candidate_count(job, tile, 10) == int(np.count_nonzero(mask))
