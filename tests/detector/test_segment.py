"""Segmenting takes into stand / start / walk / stop / turn clips (the locomotion rules)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from fvvgraph.clip import Clip
from fvvgraph.detector.segment import WALKING_LABELS, segment_frames, segment_take
from fvvgraph.errors import InputError
from fvvgraph.skeleton import SkeletonLayout

FPS = 30.0
LAYOUT = SkeletonLayout("stick", ("Hips", "LHip", "RHip", "Head"), (-1, 0, 0, 0))


def _clip_from_path(speed: np.ndarray, yaw_rate_deg: np.ndarray, name: str = "take") -> Clip:
    """A stick figure whose root moves at ``speed`` (m/s) facing its heading (turning at a rate)."""
    heading = np.cumsum(np.radians(yaw_rate_deg)) / FPS
    facing = np.stack([np.sin(heading), np.zeros_like(heading), np.cos(heading)], axis=1)
    root = np.cumsum(facing * speed[:, None] / FPS, axis=0) + np.array([0.0, 0.9, 0.0])
    left = np.cross([0.0, 1.0, 0.0], facing)  # the performer's left when facing `facing`
    head = root + np.array([0.0, 0.8, 0.0])
    pos = np.stack([root, root + 0.1 * left, root - 0.1 * left, head], axis=1)
    return Clip(pos, np.ones(pos.shape[:2]), FPS, name, LAYOUT)


def _scripted_take() -> tuple[Clip, list[tuple[str, float, float]]]:
    """Stand 2 s, start (0 → 1 m/s in 1 s), walk 3 s, turn 90°, walk 3 s, stop, stand 2 s."""
    script = [
        ("stand", 2.0, 0.0),
        ("start", 1.0, None),
        ("walk", 3.0, 1.0),
        ("turn", 1.0, 1.0),
        ("walk", 3.0, 1.0),
        ("stop", 1.0, None),
        ("stand", 2.0, 0.0),
    ]
    speed, rate = [], []
    for label, seconds, v in script:
        n = round(seconds * FPS)
        if label == "start":
            speed.append(np.linspace(0.0, 1.0, n))
        elif label == "stop":
            speed.append(np.linspace(1.0, 0.0, n))
        else:
            speed.append(np.full(n, v))
        rate.append(np.full(n, 90.0 / seconds if label == "turn" else 0.0))
    expected = [(label, seconds, 0.0) for label, seconds, _ in script]
    return _clip_from_path(np.concatenate(speed), np.concatenate(rate)), expected


def test_scripted_take_gives_the_scripted_labels_in_order() -> None:
    clip, script = _scripted_take()
    segments = segment_frames(clip)
    labels = [s.label for s in segments]
    assert labels == [label for label, _, _ in script]
    # boundaries land within 0.35 s of the scripted ones (speed thresholds and smoothing move them)
    scripted_bounds = np.cumsum([round(seconds * FPS) for _, seconds, _ in script])[:-1]
    found_bounds = [s.stop for s in segments[:-1]]
    np.testing.assert_allclose(found_bounds, scripted_bounds, atol=0.35 * FPS)


def test_segments_cover_the_take_contiguously() -> None:
    clip, _ = _scripted_take()
    segments = segment_frames(clip)
    assert segments[0].start == 0 and segments[-1].stop == clip.n_frames
    assert all(a.stop == b.start for a, b in itertools.pairwise(segments))


def test_turn_in_place_is_a_turn_and_slow_sway_is_not() -> None:
    n = round(6 * FPS)
    rate = np.zeros(n)
    rate[60:120] = 90.0  # 180 degrees in 2 s while standing
    clip = _clip_from_path(np.zeros(n), rate)
    assert [s.label for s in segment_frames(clip)] == ["stand", "turn", "stand"]
    sway = _clip_from_path(np.zeros(n), 20.0 * np.sin(np.linspace(0, 12 * np.pi, n)))
    assert [s.label for s in segment_frames(sway)] == ["stand"]


def test_clips_are_named_and_labelled_per_kind() -> None:
    clip, _ = _scripted_take()
    clips = segment_take(clip, take="t1")
    assert [c.name for c in clips] == [
        "t1_stand_01",
        "t1_start_01",
        "t1_walk_01",
        "t1_turn_01",
        "t1_walk_02",
        "t1_stop_01",
        "t1_stand_02",
    ]
    assert all(c.labels == (c.name.split("_")[1],) for c in clips)
    assert sum(c.n_frames for c in clips) == clip.n_frames


def test_a_joint_missing_everywhere_is_refused() -> None:
    clip, _ = _scripted_take()
    pos = clip.positions.copy()
    pos[:, 1] = np.nan
    with pytest.raises(InputError, match="missing in every frame"):
        segment_frames(clip.with_(positions=pos))


def test_real_takes_hold_every_walking_kind(mocap_takes) -> None:
    from fvvgraph.detector.segment import body_signals
    from fvvgraph.io.mocap import read_bvh

    for path in mocap_takes:
        take = read_bvh(path)
        clips = segment_take(take)
        kinds = {c.labels[0] for c in clips}
        assert kinds >= set(WALKING_LABELS), (path.name, kinds)
        assert sum(c.n_frames for c in clips) == take.n_frames
        # test2.bvh holds one hop and one squat among its walks (both feet 15 cm off the
        # floor with the hips 17 cm above standing; the hips down to half their height)
        body = body_signals(take)
        assert body is not None
        for clip in clips:
            frames = slice(clip.take_start, clip.take_start + clip.n_frames)
            if clip.labels[0] == "jump":
                assert body.clearance[frames].max() > 0.15
            if clip.labels[0] == "crouch":
                assert body.root_height[frames].min() < 0.6 * body.standing_root
        assert kinds - set(WALKING_LABELS) <= {"jump", "crouch"}, (path.name, kinds)


def test_ranges_override_the_rules_where_they_cover() -> None:
    from fvvgraph.labels import LabelRange

    clip, _ = _scripted_take()  # stand 0-2 s, start, walk 3-6 s, turn, walk, stop, stand
    rules = segment_frames(clip)
    walk = next(s for s in rules if s.label == "walk")
    # a range ending 3 frames short of the walk's end: the 3 frames left join a longer piece
    ranges = [LabelRange("t1", ("wave hello", "greeting"), walk.start, walk.stop - 3, "frames"),
              LabelRange("t1", ("dance",), 0.5, 1.0)]
    clips = segment_take(clip, take="t1", ranges=ranges)
    by_name = {c.name: c for c in clips}
    wave = by_name["t1_wave_hello_01"]
    assert (wave.take_start, wave.n_frames) == (walk.start, walk.n_frames - 3)
    assert wave.labels == ("wave hello", "greeting")
    dance = by_name["t1_dance_01"]
    assert (dance.take_start, dance.n_frames, dance.labels) == (15, 15, ("dance",))
    starts = [(c.take_start, c.n_frames) for c in clips]
    assert starts[0][0] == 0 and sum(n for _, n in starts) == clip.n_frames
    assert all(a + n == b for (a, n), (b, _) in itertools.pairwise(starts))
    ruled = [c for c in clips if c.name not in ("t1_wave_hello_01", "t1_dance_01")]
    assert all(c.n_frames >= 0.4 * FPS for c in ruled)
    only = segment_take(clip, take="t1", ranges=ranges, ranges_only=True)
    assert [c.name for c in only] == ["t1_dance_01", "t1_wave_hello_01"]


def test_overlapping_ranges_in_two_units_are_refused() -> None:
    from fvvgraph.labels import LabelRange

    clip, _ = _scripted_take()
    ranges = [LabelRange("t1", ("a",), 1.0, 2.0, where="labels.toml: [[ranges]] 1"),
              LabelRange("t1", ("b",), 50, 70, "frames", where="labels.toml: [[ranges]] 2")]
    with pytest.raises(InputError, match=r"\[\[ranges\]\] 2: frames \[50, …\) overlap "
                                         r"\[\[ranges\]\] 1 \[30, 60\)"):
        segment_take(clip, ranges=ranges)
