"""Match points: thresholds, local minima, the reference definition, matches.json v1."""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from fvvgraph.clip import Clip
from fvvgraph.detector.matching.align import apply_yaw
from fvvgraph.detector.matching.decision import SCORE_DECIMALS
from fvvgraph.detector.matching.distance import frame_distances
from fvvgraph.detector.matching.matchpoints import (
    MatchSet,
    Threshold,
    candidate_mask,
    filtered_matrices,
    find_match_points,
    local_minima_mask,
    matches_table,
    n_frame_pairs,
    read_matches,
    write_matches,
)
from fvvgraph.detector.presets import PRESETS, Preset, get_preset
from fvvgraph.errors import FormatVersionError, InputError
from fvvgraph.skeleton import SkeletonLayout

LAYOUT = SkeletonLayout("test", tuple(f"j{k}" for k in range(6)), (-1, 0, 1, 2, 1, 0))
PERIOD = 24


def _cyclic(rng: np.random.Generator, frames: int, name: str, phase: float = 0.0,
            noise: float = 0.0) -> Clip:
    """A 'walk cycle': each joint swings with period PERIOD frames, plus optional noise."""
    base = rng.normal(size=(6, 3)) * 0.3 + [0.0, 1.0, 0.0]
    amp = rng.normal(size=(6, 3)) * 0.15
    t = 2 * np.pi * (np.arange(frames) / PERIOD + phase)
    pos = base[None] + np.sin(t)[:, None, None] * amp[None]
    pos = pos + rng.normal(size=pos.shape) * noise
    return Clip(pos, np.ones(pos.shape[:2]), 30.0, name, LAYOUT, labels=("walk",))


@pytest.mark.parametrize(
    ("spec", "kind", "value", "metres_22"),
    [
        ("1.2", "metres", 1.2, 1.2),
        ("0.8m", "metres", 0.8, 0.8),
        (2, "metres", 2.0, 2.0),
        ("45mm", "mm", 45.0, 0.99),
        ("45 mm", "mm", 45.0, 0.99),
        ("q0.05", "quantile", 0.05, None),
        ("5%", "quantile", 0.05, None),
        ("Q1e-2", "quantile", 0.01, None),
    ],
    ids=["metres", "metres-m", "number", "mm", "mm-space", "quantile", "percent", "exp"],
)
def test_threshold_specs(spec: object, kind: str, value: float, metres_22: float | None) -> None:
    thr = Threshold.parse(spec)  # type: ignore[arg-type]
    assert (thr.kind, thr.value) == (kind, pytest.approx(value))
    if metres_22 is not None:
        assert thr.metres(22) == pytest.approx(metres_22)


@pytest.mark.parametrize("spec", ["abc", "-1", "0", "q1.5", "150%", "12 cm", ""],
                         ids=["word", "negative", "zero", "q-over-1", "percent-over", "cm",
                              "empty"])
def test_bad_threshold_specs_show_the_syntax(spec: str) -> None:
    with pytest.raises(InputError, match="threshold") as info:
        Threshold.parse(spec)
    assert "\n" not in str(info.value)


def test_quantile_resolves_over_candidates(rng: np.random.Generator) -> None:
    parts = [rng.uniform(size=50), rng.uniform(size=(4, 5))]
    thr = Threshold.parse("q0.3")
    assert thr.metres(6, parts) == np.quantile(np.concatenate([parts[0], parts[1].ravel()]), 0.3)
    assert np.isnan(thr.metres(6, []))


def _brute_minima(s: np.ndarray) -> np.ndarray:
    rows, cols = s.shape
    out = np.zeros(s.shape, dtype=bool)
    for i in range(rows):
        for j in range(cols):
            if np.isnan(s[i, j]):
                continue
            out[i, j] = all(
                np.isnan(s[i + di, j + dj]) or s[i, j] <= s[i + di, j + dj]
                for di in (-1, 0, 1) for dj in (-1, 0, 1)
                if 0 <= i + di < rows and 0 <= j + dj < cols
            )
    return out


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), rows=st.integers(1, 9), cols=st.integers(1, 9))
def test_local_minima_equal_brute_force(seed: int, rows: int, cols: int) -> None:
    rng = np.random.default_rng(seed)
    s = rng.integers(0, 4, size=(rows, cols)).astype(float)  # small integers: many ties
    s[rng.random(s.shape) < 0.2] = np.nan
    assert np.array_equal(local_minima_mask(s), _brute_minima(s))


def test_candidate_mask_excludes_the_trivial_band() -> None:
    s = np.zeros((5, 5))
    s[0, 4] = np.nan
    mask = candidate_mask(s, same_clip=True, self_exclusion=1)
    assert [tuple(x) for x in np.argwhere(mask)] == [(0, 2), (0, 3), (1, 3), (1, 4), (2, 4)]
    assert candidate_mask(s, same_clip=False, self_exclusion=1).sum() == 24


def _same_taps_minimum(static: np.ndarray, i: int, j: int, window: int) -> bool:
    """Whether (i, j) is a minimum when every neighbour is averaged over (i, j)'s own taps."""
    rows, cols = static.shape
    taps = [t for t in range(-window, window + 1) if 0 <= i + t < rows and 0 <= j + t < cols]

    def mean(r: int, c: int) -> float:
        values = [static[r + t, c + t] for t in taps
                  if 0 <= r + t < rows and 0 <= c + t < cols and not np.isnan(static[r + t, c + t])]
        return float(np.mean(values)) if values else np.nan

    centre = mean(i, j)
    return all(not mean(i + di, j + dj) < centre
               for di in (-1, 0, 1) for dj in (-1, 0, 1)
               if (di or dj) and 0 <= i + di < rows and 0 <= j + dj < cols)


def _reference(clips: list[Clip], preset: Preset, cut: float) -> list[tuple[int, int, int, int]]:
    """The module docstring's definition, cell by cell, then the preset's thinning: cheapest
    first per pair, a cell dropped when a kept one is closer than the spacing in both frames."""
    out = []
    t = preset.window
    scores = {}
    for a, b, s in filtered_matrices(clips, preset):
        static = frame_distances(clips[a], clips[a] if a == b else clips[b], preset)
        minima = _brute_minima(s)
        rows, cols = s.shape
        for i in range(rows):
            for j in range(cols):
                if np.isnan(s[i, j]) or (a == b and j - i <= preset.self_exclusion):
                    continue
                if s[i, j] > cut:
                    continue
                if preset.local_minima:
                    if not minima[i, j]:
                        continue
                    cut_short = min(i, j) < t or i + t >= rows or j + t >= cols
                    if cut_short and not _same_taps_minimum(static, i, j, t):
                        continue
                out.append((a, b, i, j))
                scores[(a, b, i, j)] = np.round(s[i, j], SCORE_DECIMALS)  # as written
    if preset.thinning <= 1:
        return out
    kept: list[tuple[int, int, int, int]] = []
    for cell in sorted(out, key=lambda c: (scores[c], c)):
        sp = preset.thinning
        if not any(k[:2] == cell[:2] and (
                (abs(k[2] - cell[2]) < sp and abs(k[3] - cell[3]) < sp)
                or (cell[0] == cell[1] and abs(k[2] - cell[3]) < sp and abs(k[3] - cell[2]) < sp))
                for k in kept):
            kept.append(cell)
    return sorted(kept)


@pytest.mark.parametrize("preset", ["paper", "default"], ids=["paper", "default"])
def test_match_points_follow_the_definition(preset: str, rng: np.random.Generator) -> None:
    clips = [_cyclic(rng, 80, "walk_01", noise=0.01), _cyclic(rng, 60, "walk_02", 0.3, 0.01)]
    clips[1] = clips[1].with_(positions=clips[0].positions[:60] + rng.normal(size=(60, 6, 3))
                              * 0.01)
    ms = find_match_points(clips, preset, threshold="q0.1")
    cut = ms.parameters["threshold"]["metres"]
    cols = ms.matches
    got = list(zip(cols["a"].tolist(), cols["b"].tolist(), cols["i"].tolist(),
                   cols["j"].tolist(), strict=True))
    assert got == _reference(clips, get_preset(preset), cut)
    assert got == sorted(got) and len(got) > 0
    assert [p.count for p in ms.pairs] == [sum(1 for g in got if g[:2] == ab)
                                           for ab in [(0, 0), (0, 1), (1, 1)]]


def test_walk_cycles_match_one_period_apart(rng: np.random.Generator) -> None:
    clip = _cyclic(rng, 120, "walk_01", noise=0.002)
    ms = find_match_points([clip], "default", threshold="q0.02")
    gaps = ms.matches["j"] - ms.matches["i"]
    assert ms.n_matches > 0
    assert (np.abs((gaps + PERIOD // 2) % PERIOD - PERIOD // 2) <= 1).all()
    assert (gaps > get_preset("default").self_exclusion).all()


def test_matches_carry_the_transform_from_b_to_a(rng: np.random.Generator) -> None:
    walk = _cyclic(rng, 50, "walk_01", noise=0.003)
    moved = walk.with_(name="walk_02",
                       positions=apply_yaw(walk.positions, 1.3, np.array([2.0, 0.0, -1.0])))
    ms = find_match_points([walk, moved], "default", threshold="1.0")
    sel = (ms.matches["a"] == 0) & (ms.matches["b"] == 1)
    i, j = ms.matches["i"][sel], ms.matches["j"][sel]
    assert (i == j).any()
    offsets = np.stack([ms.matches["offset_x"][sel], np.zeros(sel.sum()),
                        ms.matches["offset_z"][sel]], axis=1)
    carried = apply_yaw(moved.positions[j], ms.matches["yaw"][sel], offsets)
    same = i == j
    assert_allclose(carried[same], walk.positions[i[same]], atol=1e-9)
    best = ms.pair(0, 1).best
    assert best is not None and best.score < 1e-9 and best.i == best.j


def test_best_is_lowest_outside_the_band(rng: np.random.Generator) -> None:
    clip = _cyclic(rng, 60, "walk_01", noise=0.01)
    ms = find_match_points([clip], "paper")
    (_, _, s), = filtered_matrices([clip], "paper")
    band = candidate_mask(s, True, get_preset("paper").self_exclusion)
    best = ms.pairs[0].best
    assert best is not None
    lowest = np.unravel_index(np.argmin(np.where(band, s, np.inf)), s.shape)
    assert (best.i, best.j) == lowest
    assert best.score == np.round(s[lowest], SCORE_DECIMALS)  # to 10 µm
    assert best.j - best.i > 10
    assert_allclose(best.score_per_joint_mm, best.score / 6 * 1000)


def test_parameters_record_every_setting(rng: np.random.Generator) -> None:
    ms = find_match_points([_cyclic(rng, 40, "walk_01")], "paper", window=3, threshold="45mm")
    params = dict(ms.parameters)
    assert params["preset"] == "paper" and params["window"] == 3
    assert params["threshold"] == {"spec": "45mm", "kind": "mm", "value": 45.0,
                                   "metres": pytest.approx(0.27)}
    for key in ("confidence_cutoff", "triangulation", "alignment", "local_minima",
                "self_exclusion", "missing_joints"):
        assert key in params


def test_progress_total(rng: np.random.Generator) -> None:
    clips = [_cyclic(rng, 30, "a"), _cyclic(rng, 20, "b")]
    seen: list[int] = []
    find_match_points(clips, progress=seen.append)
    assert sum(seen) == n_frame_pairs(clips) == 30 * 30 + 30 * 20 + 20 * 20


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"window": -2}, "window: expected an integer >= 0"),
        ({"threshold": "lots"}, "threshold: expected"),
        ({"preset": "fast"}, r"preset: expected one of \['body', 'default', 'paper'\]"),
    ],
    ids=["window", "threshold", "preset"],
)
def test_bad_options_raise(kwargs: dict, message: str, rng: np.random.Generator) -> None:
    with pytest.raises(InputError, match=message):
        find_match_points([_cyclic(rng, 20, "a")], **kwargs)


def test_duplicate_names_raise(rng: np.random.Generator) -> None:
    with pytest.raises(InputError, match=r"unique; repeated: \['walk'\]"):
        find_match_points([_cyclic(rng, 20, "walk"), _cyclic(rng, 20, "walk")])
    with pytest.raises(InputError, match="no clips"):
        find_match_points([])


def _matchset(rng: np.random.Generator) -> MatchSet:
    clips = [_cyclic(rng, 70, "walk_01", noise=0.01), _cyclic(rng, 8, "stop_01")]
    return find_match_points(clips, "default", threshold="q0.2")


def test_write_read_round_trip(tmp_path: Path, rng: np.random.Generator) -> None:
    ms = _matchset(rng)
    out = tmp_path / "out" / "matches.json"
    write_matches(out, ms, [tmp_path / "clips" / "walk_01.npz", None])
    doc = json.loads(out.read_text())
    assert (doc["format"], doc["version"]) == ("fvvgraph.matches", 1)
    assert doc["clips"][0]["path"] == "../clips/walk_01.npz"
    assert doc["pairs"][2]["best"] is None  # 8 frames: nothing outside the trivial band
    back = read_matches(out)
    assert back.clips[0].path == (tmp_path / "clips" / "walk_01.npz").as_posix()
    assert back.clips[1].path is None
    assert [dataclasses.replace(c, path=None) for c in back.clips] == [
        dataclasses.replace(c, path=None) for c in ms.clips]
    assert back.pairs == ms.pairs
    assert dict(back.parameters) == json.loads(json.dumps(dict(ms.parameters)))
    for name, column in ms.matches.items():
        assert np.array_equal(back.matches[name], column), name
        assert back.matches[name].dtype == column.dtype


def _corrupt(tmp_path: Path, rng: np.random.Generator, change: Callable[[Any], object]) -> Path:
    path = tmp_path / "matches.json"
    write_matches(path, _matchset(rng), [None, None])
    doc = json.loads(path.read_text())
    change(doc)
    path.write_text(json.dumps(doc))
    return path


@pytest.mark.parametrize(
    ("change", "error", "message"),
    [
        (lambda d: d.update(version=3), FormatVersionError, "'version'.*got 3"),
        (lambda d: d.update(format="fvvgraph.graph"), FormatVersionError, "'format'"),
        (lambda d: d["clips"][0].pop("frames"), InputError, r"clips\[0\]\.frames: missing"),
        (lambda d: d["matches"]["i"].__setitem__(0, "x"), InputError,
         r"matches\.matches\.i: expected a list of integers"),
        (lambda d: d["matches"]["yaw"].pop(), InputError, "one length"),
        (lambda d: d["matches"]["b"].__setitem__(0, 7), InputError, r"indices in \[0, 2\)"),
        (lambda d: d["pairs"][0].update(a=5), InputError, r"pairs\[0\]"),
        (lambda d: d["pairs"][0]["best"].update(score="low"), InputError,
         r"pairs\[0\]\.best\.score: expected int/float"),
    ],
    ids=["version", "format", "missing-field", "bad-int", "ragged", "index", "pair", "best"],
)
def test_read_rejects_bad_files(tmp_path: Path, rng: np.random.Generator,
                                change: Callable[[Any], object], error: type[Exception],
                                message: str) -> None:
    path = _corrupt(tmp_path, rng, change)
    with pytest.raises(error, match=message) as info:
        read_matches(path)
    assert str(path) in str(info.value) and "\n" not in str(info.value)


def test_failed_write_leaves_the_old_file(tmp_path: Path, rng: np.random.Generator) -> None:
    path = tmp_path / "matches.json"
    path.write_text("old")
    with pytest.raises(InputError, match="1 clip paths for 2 clips"):
        write_matches(path, _matchset(rng), [None])
    assert path.read_text() == "old"
    assert list(tmp_path.iterdir()) == [path]


def test_matches_table(rng: np.random.Generator) -> None:
    ms = _matchset(rng)
    table = matches_table(ms, ["walk_01", "stop_01"], ["walk_01", 1])
    lines = table.splitlines()
    assert lines[0] == "| clip | walk_01 | stop_01 |"
    best = ms.pair(0, 0).best
    assert best is not None
    assert f"{best.score:.3f} m ({best.score_per_joint_mm:.1f} mm)" in lines[2]
    assert lines[3].endswith("| – |")
    with pytest.raises(InputError, match=r"no clip 'run'; clips are \['walk_01', 'stop_01'\]"):
        matches_table(ms, ["run"], [0])


def test_presets_are_complete() -> None:
    assert set(PRESETS) == {"paper", "default", "body"}
    paper = get_preset("paper")
    assert (paper.confidence_cutoff, paper.triangulation, paper.alignment, paper.window) == (
        0.5, "paper", "centroid", 2)
    assert not paper.local_minima and PRESETS["default"].local_minima
    assert get_preset(paper) is paper
    with pytest.raises(InputError, match="'missing_joints' must be one of"):
        Preset("x", "x", missing_joints="drop")
    with pytest.raises(InputError, match="'window_seconds' must be a number of seconds >= 0"):
        Preset("x", "x", window_seconds=-1)
    with pytest.raises(InputError, match="'joints' must be one of"):
        Preset("x", "x", joints="hands")


def test_clips_cut_from_one_take_do_not_match_their_own_continuity(rng) -> None:
    """Neighbours in a take meet at their shared boundary: that is the recording, not a match."""
    from fvvgraph.detector.matching.matchpoints import take_offset

    steps = np.cumsum(rng.normal(scale=0.05, size=(60, 25, 3)), axis=0)
    from fvvgraph.skeleton import BODY_25

    take = Clip(steps, np.ones((60, 25)), 30.0, "take", BODY_25)
    first, second = take.slice(0, 30, name="first"), take.slice(30, 60, name="second")
    assert take_offset(first, second) == 30 and take_offset(first, first) is None
    other = second.with_(name="other", take="another_take")
    assert take_offset(first, other) is None
    scores = np.ones((30, 30))
    band = candidate_mask(scores, False, 10, take_offset(first, second))
    i, j = np.nonzero(~band)
    assert (np.abs(i - (j + 30)) <= 10).all() and (~band).sum() == sum(range(1, 11))
    matches = find_match_points([first, second], "paper", threshold="1e9")
    cross = matches.matches["a"] != matches.matches["b"]
    take_gap = np.abs(matches.matches["i"][cross] - (matches.matches["j"][cross] + 30))
    assert take_gap.min() > 10
