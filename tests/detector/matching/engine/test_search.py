"""The engine against the direct path: identical MatchSets, on synthetic and real data."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fvvgraph import _compiled
from fvvgraph.clip import Clip
from fvvgraph.detector.matching.engine import dispatch, search, tiles
from fvvgraph.detector.matching.engine.dispatch import find_match_points_fast
from fvvgraph.detector.matching.engine.search import run_engine
from fvvgraph.detector.matching.matchpoints import find_match_points
from fvvgraph.detector.presets import get_preset
from fvvgraph.errors import InputError
from fvvgraph.skeleton import SkeletonLayout

from ._clips import LAYOUT, assert_same_matchset, walk

FLOOR = replace(get_preset("default"), name="floor-test", alignment="floor",
                self_exclusion_seconds=3 / 30)
SUM = replace(get_preset("paper"), name="sum-test", missing_joints="sum", window_seconds=1 / 30)


@pytest.mark.parametrize("side", [tiles.TILE, 48], ids=["tile", "small-tiles"])
@pytest.mark.parametrize("kernel", ["c", "numpy"])
@pytest.mark.parametrize("threshold", [None, "0.4", "40mm", "q0.3", "q0", "q1"],
                         ids=["preset", "metres", "mm", "q0.3", "q0", "q1"])
@pytest.mark.parametrize("preset", ["paper", "default", FLOOR, SUM],
                         ids=["paper", "default", "floor", "sum"])
@pytest.mark.parametrize("missing", [0.0, 0.15], ids=["complete", "missing"])
def test_identical_to_direct(rng: np.random.Generator, kernel: str, threshold: str | None,
                             preset: object, missing: float, side: int,
                             monkeypatch: pytest.MonkeyPatch,
                             request: pytest.FixtureRequest) -> None:
    """The engine's match points are the direct path's, on the C kernels and on numpy's."""
    monkeypatch.setattr(tiles, "TILE", side)  # small tiles: cells on many tile boundaries
    if kernel == "c":
        request.getfixturevalue("c_kernels")  # skipped without them
    clips = [walk(rng, 130, "a", missing=missing), walk(rng, 70, "b", missing=missing),
             walk(rng, 12, "c", missing=missing)]
    direct = find_match_points(clips, preset, threshold=threshold)  # type: ignore[arg-type]
    fast = find_match_points_fast(clips, preset, threshold=threshold,  # type: ignore[arg-type]
                                  kernel=kernel)
    assert direct.n_matches > 0 or threshold == "q0"
    assert_same_matchset(direct, fast)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**32 - 1), frames=st.lists(st.integers(1, 90), min_size=1,
                                                       max_size=3),
       window=st.integers(0, 3), q=st.sampled_from(["q0.05", "q0.5", "0.3"]),
       preset=st.sampled_from(["paper", "default"]), missing=st.sampled_from([0.0, 0.3]))
def test_identical_property(seed: int, frames: list[int], window: int, q: str, preset: str,
                            missing: float) -> None:
    rng = np.random.default_rng(seed)
    clips = [walk(rng, f, f"c{k}", missing=missing, yaw=float(rng.uniform(-3, 3)))
             for k, f in enumerate(frames)]
    clips = [c for c in clips if not np.isnan(c.positions).all()]
    if not clips:
        return
    direct = find_match_points(clips, preset, window=window, threshold=q)
    fast = find_match_points_fast(clips, preset, window=window, threshold=q)
    assert_same_matchset(direct, fast)


def test_sampled_quantile_and_a_missed_interval(rng: np.random.Generator,
                                                monkeypatch: pytest.MonkeyPatch) -> None:
    """Above the small size the threshold interval comes from a sample; one that misses the
    quantile is detected and the pass rerun wider, still exact."""
    clips = [walk(rng, 700, "a"), walk(rng, 500, "b")]
    monkeypatch.setattr(search, "_SMALL", 10_000)
    direct = find_match_points(clips, "default", threshold="q0.05")
    result = run_engine(clips, "default", threshold="q0.05")
    assert result.stats.passes == 1 and np.isfinite(result.stats.threshold_interval).all()
    assert 0 < result.stats.band < result.stats.cells / 5
    assert_same_matchset(direct, result.matchset)

    real = search.quantile_interval
    calls = []

    def too_high(sample: np.ndarray, q: float, *, z: float) -> tuple[float, float]:
        low, high = real(sample, q, z=z)
        calls.append(z)
        return (high, high + 1.0) if len(calls) == 1 else (low, high)

    monkeypatch.setattr(search, "quantile_interval", too_high)
    missed = run_engine(clips, "default", threshold="q0.05")
    assert missed.stats.passes == 2
    assert_same_matchset(direct, missed.matchset)


def test_block_bound_skips_tiles_that_cannot_match(rng: np.random.Generator,
                                                   monkeypatch: pytest.MonkeyPatch) -> None:
    """A crouch against a take that crouches then stretches: the tiles of the stretch are
    skipped (worse than cells the pair's probes already found), results identical."""
    monkeypatch.setattr(tiles, "TILE", 128)
    crouch = walk(rng, 300, "crouch")
    pos = np.concatenate([crouch.positions[:260], crouch.positions * [1.0, 3.0, 1.0]])
    clips = [crouch, crouch.with_(name="both", positions=pos, confidence=np.ones(pos.shape[:2]))]
    result = run_engine(clips, "default", threshold="30mm")
    assert result.stats.tiles_skipped >= 2
    assert_same_matchset(find_match_points(clips, "default", threshold="30mm"),
                         result.matchset)


def test_progress_counts_every_frame_pair(rng: np.random.Generator) -> None:
    clips = [walk(rng, 300, "a"), walk(rng, 270, "b")]
    seen: list[int] = []
    find_match_points_fast(clips, "default", progress=seen.append)
    assert sum(seen) == 300 * 300 + 300 * 270 + 270 * 270


def test_threads_and_seeds_do_not_change_the_result(rng: np.random.Generator,
                                                    monkeypatch: pytest.MonkeyPatch) -> None:
    clips = [walk(rng, 400, "a"), walk(rng, 300, "b")]
    monkeypatch.setattr(search, "_SMALL", 1000)
    one = run_engine(clips, "default", workers=1, rng=1).matchset
    two = run_engine(clips, "default", workers=2, rng=2).matchset
    assert_same_matchset(one, two)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [({"kernel": "cuda"}, "kernel: expected one of ['auto', 'c', 'numpy'], got 'cuda'"),
     ({"workers": 0}, "workers: expected an integer >= 1"),
     ({"window": -1}, "window: expected an integer >= 0"),
     ({"threshold": "lots"}, "threshold: expected")],
    ids=["kernel", "workers", "window", "threshold"],
)
def test_bad_options_are_refused(rng: np.random.Generator, kwargs: dict[str, object],
                                 message: str) -> None:
    with pytest.raises(InputError, match=message.replace("[", r"\[").replace("]", r"\]")):
        run_engine([walk(rng, 20, "a")], "default", **kwargs)  # type: ignore[arg-type]


def test_clips_with_different_layouts_are_refused(rng: np.random.Generator) -> None:
    other = SkeletonLayout("other6", tuple(f"k{k}" for k in range(6)), (-1, 0, 1, 2, 0, 4))
    clips = [walk(rng, 20, "a"), walk(rng, 20, "b", layout=other)]
    with pytest.raises(InputError, match=r"clip 'b': layout 'other6' .* differs from clip 'a'"):
        run_engine(clips)
    with pytest.raises(InputError, match="names must be unique"):
        run_engine([clips[0], clips[0]])


@pytest.mark.slow
@pytest.mark.network
@pytest.mark.parametrize("preset", ["paper", "default"])
def test_identical_on_the_demo_clips_of_the_real_takes(mocap_takes: list[object],
                                                       preset: str) -> None:
    """All pairs of the demo's clips (segmented real takes, 4 per label and take)."""
    from fvvgraph.demo.mocap import select_clips
    from fvvgraph.detector.segment import segment_take
    from fvvgraph.io.mocap import read_bvh

    segmented = [c for path in mocap_takes for c in segment_take(read_bvh(path))]  # type: ignore[arg-type]
    clips = select_clips(segmented, 4)
    assert len(clips) >= 20
    direct = find_match_points(clips, preset)
    fast = run_engine(clips, preset)
    assert fast.stats.band > 0 and direct.n_matches > 100
    assert_same_matchset(direct, fast.matchset)


def test_identical_on_a_library_of_many_small_clips(mocap_takes: list[object]) -> None:
    """A segmented library, as the hour benchmark's: a few seconds a clip, the real takes'
    clips and turned, moved copies of them, a thousand pairs and more, most of them screened
    whole and every pair's best settled in one canonical call (the default preset's absolute
    threshold); and a quantile over the same pairs."""
    from fvvgraph.detector.segment import segment_take
    from fvvgraph.io.mocap import read_bvh

    segmented = [c for path in mocap_takes for c in segment_take(read_bvh(path))]  # type: ignore[arg-type]
    clips = list(segmented[:30])
    for k, clip in enumerate(segmented[:22]):
        yaw = 0.7 * k + 0.3
        rot = np.array([[np.cos(yaw), 0.0, np.sin(yaw)], [0.0, 1.0, 0.0],
                        [-np.sin(yaw), 0.0, np.cos(yaw)]])
        clips.append(clip.with_(positions=clip.positions @ rot.T + [1.5 * k, 0.0, -0.8 * k],
                                name=f"{clip.name}_copy", take=f"{clip.take}_copy", extras={}))
    sizes = np.array([c.n_frames for c in clips])
    small = np.multiply.outer(sizes, sizes)[np.triu_indices(len(clips))] <= search._WHOLE_CELLS
    assert small.sum() > 1000
    direct = find_match_points(clips, "default")
    fast = run_engine(clips, "default")
    assert direct.n_matches > 100 and all(p.best is not None for p in direct.pairs)
    assert_same_matchset(direct, fast.matchset)
    assert_same_matchset(find_match_points(clips, "default", threshold="q0.01"),
                         run_engine(clips, "default", threshold="q0.01").matchset)


@pytest.mark.network
def test_identical_on_a_real_take_and_its_turned_copy(mocap_takes: list[object],
                                                      monkeypatch: pytest.MonkeyPatch) -> None:
    """A turned and moved copy scores ~1e-15 along its diagonal: near-tied neighbours by the
    hundred, each settled canonically (the library benchmark's situation)."""
    from fvvgraph.detector.matching import decision
    from fvvgraph.io.mocap import read_bvh

    # Two separate takes (not one timeline), as the benchmark's copies of whole takes are.
    take = read_bvh(mocap_takes[0]).slice(0, 400, name="take").with_(  # type: ignore[arg-type]
        take="", take_start=0)
    yaw = 1.1
    rot = np.array([[np.cos(yaw), 0.0, np.sin(yaw)], [0.0, 1.0, 0.0],
                    [-np.sin(yaw), 0.0, np.cos(yaw)]])
    copy = take.with_(positions=take.positions @ rot.T + [1.5, 0.0, -0.8], name="copy")
    settled: list[int] = []
    real = decision._tied_neighbours

    def counting(*args: object) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        settled.append(len(args[1]))  # type: ignore[arg-type]
        return real(*args)  # type: ignore[arg-type]

    monkeypatch.setattr(decision, "_tied_neighbours", counting)
    direct = find_match_points([take, copy], "default", threshold="2.1355")
    fast = find_match_points_fast([take, copy], "default", threshold="2.1355")
    assert sum(settled) > 100
    assert_same_matchset(direct, fast)


@pytest.mark.parametrize("kernel", ["c", "numpy"])
@pytest.mark.parametrize("preset", ["paper", "default"])
def test_identical_where_the_yaw_is_ill_conditioned(rng: np.random.Generator, preset: str,
                                                    kernel: str,
                                                    request: pytest.FixtureRequest) -> None:
    """A '+'-shaped pose against its mirror image: the yaw moments A and B cancel (every yaw
    fits as well), so the yaw is whatever rounding makes it; the C kernels find those cells and
    score them exactly, numpy's score every cell exactly."""
    if kernel == "c":
        request.getfixturevalue("c_kernels")  # skipped without them
    plus = np.array([[0.3, 1.0, 0.0], [-0.3, 1.0, 0.0], [0.0, 1.0, 0.3], [0.0, 1.0, -0.3],
                     [0.0, 0.5, 0.0], [0.0, 1.5, 0.0]])
    frames = 40
    wobble = rng.normal(size=(frames, 6, 3)) * 1e-9
    a = plus + wobble
    b = plus * [1.0, 1.0, -1.0] + wobble[::-1]
    b[:, 0, 0] += np.linspace(0, 0.05, frames)  # some frames far from degenerate
    clips = [Clip(a, np.ones((frames, 6)), 30.0, "plus", LAYOUT),
             Clip(b, np.ones((frames, 6)), 30.0, "mirror", LAYOUT)]
    # q1 with the paper preset: every cell is a match, so every score is compared.
    threshold = "q1" if preset == "paper" else "q0.3"
    direct = find_match_points(clips, preset, threshold=threshold)
    fast = run_engine(clips, preset, threshold=threshold, kernel=kernel)
    if kernel == "c":
        assert fast.stats.exact_cells > 0  # the degenerate cells were found and rescored
    assert_same_matchset(direct, fast.matchset)


def test_small_work_takes_the_direct_path_on_numpy_s_kernels(
        rng: np.random.Generator, monkeypatch: pytest.MonkeyPatch) -> None:
    """Without the C extension small work takes the direct path, to the engine's result."""
    clips = [walk(rng, 60, "a"), walk(rng, 50, "b", missing=0.05)]
    engine = find_match_points_fast(clips, "default", kernel="numpy")
    monkeypatch.setattr(_compiled, "extension", lambda: None)
    monkeypatch.setattr(search, "run_engine", None)  # the engine must not run
    assert_same_matchset(engine, find_match_points_fast(clips, "default"))


def test_small_work_takes_the_engine_on_the_c_kernels(
        rng: np.random.Generator, monkeypatch: pytest.MonkeyPatch, c_kernels: ModuleType) -> None:
    """With the C extension the engine takes small work too, to the direct path's result."""
    clips = [walk(rng, 60, "a"), walk(rng, 50, "b", missing=0.05)]
    direct = find_match_points(clips, "default")
    monkeypatch.setattr(dispatch, "find_match_points", None)  # the direct path must not run
    assert_same_matchset(direct, find_match_points_fast(clips, "default"))


def test_the_c_kernel_is_refused_where_the_extension_is_not_in_use(
        rng: np.random.Generator, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(_compiled, "extension", lambda: None)
    with pytest.raises(InputError, match="kernel 'c': the C extension is not in use here"):
        run_engine([walk(rng, 40, "a")], "default", kernel="c")


def test_identical_on_the_real_takes_at_40mm(mocap_takes: list[object],
                                             monkeypatch: pytest.MonkeyPatch,
                                             c_kernels: ModuleType) -> None:
    """The default preset's absolute threshold on real takes: the pivot and per-cell bounds
    rule out most cells and whole tiles (some tiles on the edge of the matrix, pivots not at
    tile corners), and the result is the direct path's."""
    from fvvgraph.io.mocap import read_bvh

    monkeypatch.setattr(tiles, "TILE", 200)
    a, b = (read_bvh(path) for path in mocap_takes[:2])  # type: ignore[arg-type]
    clips = [a.slice(900, 1800, name="a"), b.slice(300, 1003, name="b")]
    direct = find_match_points(clips, "default")
    fast = run_engine(clips, "default", kernel="c")
    assert direct.parameters["threshold"]["spec"] == "40mm" and direct.n_matches > 20
    assert fast.stats.tiles_skipped > 0
    assert_same_matchset(direct, fast.matchset)


def test_a_short_take_without_matches_finds_its_best_in_the_pass(
        rng: np.random.Generator, c_kernels: ModuleType) -> None:
    """A take with no cell below the threshold against the others (an on-set add): a guided
    probe bounds its best before the pass, so no pair runs again, and every best is the
    direct path's."""
    clips = [walk(rng, 260, "a"), walk(rng, 200, "b"), walk(rng, 60, "take")]
    direct = find_match_points(clips, "default", threshold="2mm")
    fast = run_engine(clips, "default", threshold="2mm", kernel="c")
    assert any(p.count == 0 and p.best is not None for p in direct.pairs)
    assert fast.stats.best_reruns == 0
    assert_same_matchset(direct, fast.matchset)


def test_small_work_on_numpy_s_kernels_never_imports_the_engine() -> None:
    """A short clip in a fresh process on numpy's kernels: the direct path, without paying for
    the engine's imports."""
    import os
    import subprocess
    import sys

    code = (
        "import sys\n"
        "import numpy as np\n"
        "from fvvgraph.detector.matching.engine import find_match_points_fast\n"
        "from tests.detector.matching.engine._clips import walk\n"
        "find_match_points_fast([walk(np.random.default_rng(0), 80, 'a')], 'default')\n"
        "print('fvvgraph.detector.matching.engine.search' in sys.modules)\n")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=True, cwd=str(Path(__file__).parents[4]),
                          env={**os.environ, "FVVGRAPH_KERNELS": "numpy"})
    assert done.stdout.strip() == "False"
