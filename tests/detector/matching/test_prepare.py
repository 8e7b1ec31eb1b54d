"""What a detection runs on: one frame rate, the preset's durations in frames at it, and the
canonical body joints for a preset scoring them."""

from __future__ import annotations

import numpy as np
import pytest

from fvvgraph.clip import Clip
from fvvgraph.detector.matching.prepare import body_clip, common_fps, detection_clips
from fvvgraph.detector.presets import PRESETS, Duration, frames_at, get_preset
from fvvgraph.errors import InputError
from fvvgraph.skeleton import BODY_25, BODY_JOINTS, SkeletonLayout


def _clip(name: str, fps: float, layout: SkeletonLayout = BODY_25, frames: int = 20) -> Clip:
    rng = np.random.default_rng(len(name))
    return Clip(rng.normal(size=(frames, layout.n_joints, 3)),
                np.ones((frames, layout.n_joints)), fps, name, layout)


def test_clips_of_different_rates_are_refused_naming_both() -> None:
    with pytest.raises(InputError, match=r"clip 'fast' is at 120 fps and clip 'slow' at 30 fps"):
        detection_clips([_clip("slow", 30), _clip("fast", 120)], "default")
    # A frame time written with fewer digits is the same rate.
    assert common_fps([_clip("a", 30.0), _clip("b", 1 / 0.033333)]) == 30.0


@pytest.mark.parametrize("fps, window, exclusion, thinning",
                         [(24, 2, 8, 7), (30, 2, 10, 9), (60, 4, 20, 18), (120, 8, 40, 36)],
                         ids=lambda x: str(x))
def test_durations_are_seconds_counted_at_the_clips_rate(fps, window, exclusion,
                                                         thinning) -> None:
    _, p = detection_clips([_clip("a", fps)], "default")
    assert (p.window, p.self_exclusion, p.thinning, p.fps) == (window, exclusion, thinning, fps)
    assert p.to_dict()["window"] == window and p.to_dict()["window_seconds"] == 2 / 30


def test_the_paper_preset_is_the_papers_two_frames_at_30_fps() -> None:
    paper = get_preset("paper")
    assert (paper.window, paper.self_exclusion, paper.fps) == (2, 10, 30.0)
    assert paper.joints == "layout" and paper == PRESETS["paper"].at_fps(30.0)
    # 1/15 s: 4 frames at 60 fps, and 1.6 frames rounded to 2 at 24 fps.
    assert paper.at_fps(60).window == 4 and paper.at_fps(24).window == 2
    clips, p = detection_clips([_clip("a", 30)], "paper")
    assert clips[0].n_joints == 25 and p == paper


def test_the_body_preset_scores_the_body_joints_of_any_layout() -> None:
    assert detection_clips([_clip("a", 30)], "default")[0][0].n_joints == 25
    clips, p = detection_clips([_clip("a", 30)], "body")
    assert p.joints == "body" and clips[0].layout.joints == BODY_JOINTS
    index = [BODY_25.index(n) for n in BODY_JOINTS]
    np.testing.assert_array_equal(clips[0].positions, _clip("a", 30).positions[:, index])
    stick = SkeletonLayout("stick", ("Hips", "Head", "Tail"), (-1, 0, 0))
    assert body_clip(_clip("s", 30, stick)).layout is stick


@pytest.mark.parametrize("text, fps, frames", [("0.3s", 120, 36), ("0.3s", 30, 9), ("9", 120, 9),
                                               ("9f", 60, 9), ("2 frames", 30, 2),
                                               ("0.05s", 30, 2)], ids=str)
def test_durations_are_written_in_seconds_or_frames(text, fps, frames) -> None:
    assert Duration.parse(text).frames(fps) == frames


@pytest.mark.parametrize("text", ["-1", "0.3", "3 sec", "s", ""], ids=repr)
def test_a_malformed_duration_says_what_was_expected(text) -> None:
    with pytest.raises(InputError, match=r"--window: expected seconds \('0.3s'\) or frames|"
                                         r"--window: a number of frames must be whole"):
        Duration.parse(text, "--window")


def test_seconds_round_to_the_nearest_frame() -> None:
    assert frames_at(2 / 30, 30) == 2 and frames_at(0.3, 120) == 36
    assert frames_at(0.05, 30) == 2 and frames_at(0.049, 30) == 1  # 1.5 rounds up
