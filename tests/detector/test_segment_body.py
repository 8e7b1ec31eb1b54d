"""The body rules of segmentation (run, idle, crouch, jump, floor, getup, getdown) on procedural
figures with known answers, at several frame rates and body sizes, and on real DeepMimic clips."""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
import pytest

from fvvgraph.clip import Clip
from fvvgraph.detector.segment import (
    WALKING_LABELS,
    body_signals,
    segment_frames,
    segment_take,
)
from fvvgraph.detector.segment.body import GRAVITY
from fvvgraph.skeleton import SkeletonLayout

FIGURE = SkeletonLayout(
    "figure",
    ("Hips", "LeftUpLeg", "LeftLeg", "LeftFoot", "RightUpLeg", "RightLeg", "RightFoot", "Spine",
     "Head", "LeftHand", "RightHand"),
    (-1, 0, 1, 2, 0, 4, 5, 0, 7, 7, 7),
)
ANKLE = 0.08  # ankle height above the floor, leg lengths


@dataclass
class Script:
    """Per-frame controls of a figure (see ``figure``) and the labels it should get."""

    labels: list[tuple[str, float]]  # (expected label, seconds), in order
    speed: np.ndarray  # (F,) root floor speed, m/s
    height: np.ndarray  # (F,) root height above the floor, m
    lying: np.ndarray  # (F,) 0 upright ... 1 lying face down
    gesture: np.ndarray  # (F,) 0 still arms ... 1 arms circling


def figure(script: Script, fps: float, leg: float) -> Clip:
    """A stick figure of leg length ``leg`` (m) playing ``script``: the feet stay on the floor
    while the legs can reach it, the knees bend forward (two-bone IK), lying tips the trunk
    forward and the legs back, gestures sway the trunk and circle the hands round the chest."""
    F = script.speed.size
    t = np.arange(F) / fps
    facing = np.array([0.0, 0.0, 1.0])
    up = np.array([0.0, 1.0, 0.0])
    left = np.array([1.0, 0.0, 0.0])
    root = np.zeros((F, 3))
    root[:, 2] = np.cumsum(script.speed) / fps
    root[:, 1] = script.height
    theta = script.lying * np.pi / 2
    trunk = np.cos(theta)[:, None] * up + np.sin(theta)[:, None] * facing
    legs = -np.cos(theta)[:, None] * up - np.sin(theta)[:, None] * facing
    pos = np.zeros((F, FIGURE.n_joints, 3))
    pos[:, 0] = root
    for side, (hip_j, knee_j, foot_j) in ((1.0, (1, 2, 3)), (-1.0, (4, 5, 6))):
        hip = root + side * 0.1 * leg * left
        foot = hip + 0.98 * leg * legs
        foot[:, 1] = np.maximum(foot[:, 1], ANKLE * leg)
        d = np.linalg.norm(foot - hip, axis=1)
        bend = np.sqrt(np.maximum((leg / 2) ** 2 - (d / 2) ** 2, 0.0))
        knee = (hip + foot) / 2 + bend[:, None] * facing
        pos[:, hip_j], pos[:, knee_j], pos[:, foot_j] = hip, knee, foot
    sway = script.gesture[:, None] * 0.15 * leg * np.sin(2 * np.pi * 0.6 * t)[:, None] * left
    chest = root + 0.5 * leg * trunk + sway
    pos[:, 7] = chest
    pos[:, 8] = root + 0.9 * leg * trunk + 1.5 * sway
    phase = 2 * np.pi * 1.5 * t
    circle = 0.6 * leg * (np.cos(phase)[:, None] * facing + np.sin(phase)[:, None] * up)
    rest = -0.4 * leg * trunk
    for j, side in ((9, 1.0), (10, -1.0)):
        hand = rest + script.gesture[:, None] * (circle - rest)
        pos[:, j] = chest + side * 0.2 * leg * left + hand
    return Clip(pos, np.ones(pos.shape[:2]), fps, "figure", FIGURE)


def _script(parts: list[tuple[str, float, dict]], fps: float, leg: float) -> Script:
    """Concatenate parts ``(label, seconds, controls)``; a control is a constant or a pair
    ``(from, to)`` ramped smoothly over the part. Heights are in leg lengths."""
    stand = (1.0 + ANKLE) * leg * 0.98
    cols: dict[str, list[np.ndarray]] = {"speed": [], "height": [], "lying": [], "gesture": []}
    for _, seconds, controls in parts:
        n = round(seconds * fps)
        s = 0.5 - 0.5 * np.cos(np.linspace(0, np.pi, n))
        for key in cols:
            value = controls.get(key, {"height": 1.0}.get(key, 0.0))
            a, b = value if isinstance(value, tuple) else (value, value)
            ramp = a + (b - a) * s
            cols[key].append(ramp * stand if key == "height" else ramp)
    arrays = {k: np.concatenate(v) for k, v in cols.items()}
    return Script([(label, seconds) for label, seconds, _ in parts], **arrays)


def _jump_script(fps: float, leg: float) -> Script:
    """Stand 2 s, dip 0.3 s, a ballistic flight whose apex lifts the root 0.35 leg lengths, land
    and give 0.3 s, recover 0.3 s, stand 2 s."""
    base = _script([("stand", 2.0, {}), ("jump", 0.3, {"height": (1.0, 0.8)})], fps, leg)
    stand = (1.0 + ANKLE) * leg * 0.98
    # push off from the dip to standing height at v0, fly to an apex 0.35 leg above standing
    v0 = np.sqrt(2 * GRAVITY * 0.35 * leg)
    n_push = round(0.15 * fps)
    push = np.linspace(0.8 * stand, stand, n_push, endpoint=False)
    t_fly = 2 * v0 / GRAVITY
    tf = np.arange(round(t_fly * fps)) / fps
    fly = stand + v0 * tf - 0.5 * GRAVITY * tf ** 2
    land = _script([("jump", 0.3, {"height": (1.0, 0.8)}), ("jump", 0.3, {"height": (0.8, 1.0)}),
                    ("stand", 2.0, {})], fps, leg)
    height = np.concatenate([base.height, push, fly, land.height])
    F = height.size
    z = np.zeros(F)
    flight = (2.3 + n_push / fps + t_fly / 2)
    return Script([("stand", 2.0), ("jump", flight - 2.0 + t_fly / 2 + 0.6), ("stand", 2.0)],
                  z, height, z, z)


def _scripts(fps: float, leg: float) -> dict[str, Script]:
    run = 3.5 * np.sqrt(leg / 0.85)  # the same Froude number at every size
    return {
        "run": _script([("stand", 2.0, {}), ("start", 1.0, {"speed": (0.0, run)}),
                        ("run", 3.0, {"speed": run}), ("stop", 1.0, {"speed": (run, 0.0)}),
                        ("stand", 2.0, {})], fps, leg),
        "jump": _jump_script(fps, leg),
        "crouch": _script([("stand", 2.0, {}), ("crouch", 3.4, {}), ("stand", 2.0, {})], fps,
                          leg),
        "floor": _script([("stand", 2.0, {}), ("getdown", 1.5, {"height": (1.0, 0.15),
                                                                 "lying": (0.0, 1.0)}),
                          ("floor", 3.0, {"height": 0.15, "lying": 1.0}),
                          ("getup", 1.5, {"height": (0.15, 1.0), "lying": (1.0, 0.0)}),
                          ("stand", 2.0, {})], fps, leg),
        "idle": _script([("stand", 2.0, {}), ("idle", 3.0, {"gesture": 1.0}),
                         ("stand", 2.0, {})], fps, leg),
    }


def _crouch_heights(script: Script, fps: float) -> Script:
    """The crouch script's middle part: down to half height in 0.7 s, hold 2 s, up in 0.7 s."""
    n0, n_down, n_hold = round(2 * fps), round(0.7 * fps), round(2.0 * fps)
    h = script.height.copy()
    stand = h[0]
    s = 0.5 - 0.5 * np.cos(np.linspace(0, np.pi, n_down))
    h[n0:n0 + n_down] = stand * (1 - 0.5 * s)
    h[n0 + n_down:n0 + n_down + n_hold] = 0.5 * stand
    h[n0 + n_down + n_hold:n0 + 2 * n_down + n_hold] = stand * (0.5 + 0.5 * s)
    return Script(script.labels, script.speed, h, script.lying, script.gesture)


#: Where the scripted boundary may land from the found one, seconds: thresholds sit partway
#: along each ramp (a crouch begins where the root is 30 % down, a start when the speed passes
#: 0.15 m/s) and the signals are smoothed over 0.1 to 0.3 s.
TOLERANCE_S = {"run": 0.6, "jump": 0.45, "crouch": 0.5, "floor": 0.8, "idle": 0.35}


@pytest.mark.parametrize("fps", [24.0, 30.0, 60.0, 120.0], ids=lambda f: f"{f:g}fps")
@pytest.mark.parametrize("leg", [0.5, 0.85, 1.0], ids=["child", "adult", "tall"])
@pytest.mark.parametrize("kind", sorted(TOLERANCE_S))
def test_a_scripted_motion_gives_its_labels_at_any_rate_and_size(kind: str, fps: float,
                                                                 leg: float) -> None:
    script = _scripts(fps, leg)[kind]
    if kind == "crouch":
        script = _crouch_heights(script, fps)
    clip = figure(script, fps, leg)
    segments = segment_frames(clip)
    assert [s.label for s in segments] == [label for label, _ in script.labels]
    bounds = np.cumsum([seconds for _, seconds in script.labels])[:-1]
    found = [s.stop / fps for s in segments[:-1]]
    np.testing.assert_allclose(found, bounds, atol=TOLERANCE_S[kind])


def test_the_jump_holds_its_flight() -> None:
    fps, leg = 60.0, 0.85
    clip = figure(_jump_script(fps, leg), fps, leg)
    body = body_signals(clip)
    assert body is not None
    jump = next(s for s in segment_frames(clip) if s.label == "jump")
    off_ground = np.flatnonzero(body.clearance > 0.1)
    assert jump.start <= off_ground[0] and off_ground[-1] < jump.stop


def test_a_figure_without_legs_gets_the_locomotion_rules_only() -> None:
    fps, leg = 30.0, 0.85
    clip = figure(_scripts(fps, leg)["floor"], fps, leg)
    trunk_only = clip.layout.subset(["Hips", "Spine", "Head"])
    keep = [clip.layout.index(j) for j in trunk_only.joints]
    clip = clip.with_(positions=clip.positions[:, keep], confidence=clip.confidence[:, keep],
                      layout=trunk_only)
    assert body_signals(clip) is None
    assert {s.label for s in segment_frames(clip)} <= set(WALKING_LABELS)


def test_body_signals_are_in_leg_lengths() -> None:
    fps = 30.0
    small, big = (figure(_scripts(fps, leg)["crouch"], fps, leg) for leg in (0.5, 1.0))
    a, b = body_signals(small), body_signals(big)
    assert a is not None and b is not None
    np.testing.assert_allclose([a.leg_length, b.leg_length], [0.5, 1.0], rtol=1e-9)
    np.testing.assert_allclose(a.root_height, b.root_height, atol=1e-9)
    np.testing.assert_allclose(a.standing_root, b.standing_root, atol=1e-9)


# The real DeepMimic clips (pybullet's): what each holds, by its name and by eye.
REAL = {
    "humanoid3d_run": "run",
    "humanoid3d_jump": "jump",
    "humanoid3d_backflip": "jump",
    "humanoid3d_crawl": "floor",
    "humanoid3d_walk": "walk",
}


@pytest.mark.parametrize(("name", "label"), sorted(REAL.items()), ids=sorted(REAL))
def test_real_clips_are_labelled_what_they_hold(deepmimic_motions, name: str, label: str) -> None:
    from fvvgraph.io.mocap import read_clip_file

    clip = read_clip_file(deepmimic_motions / f"{name}.txt")
    frames: dict[str, int] = {}
    for s in segment_frames(clip):
        frames[s.label] = frames.get(s.label, 0) + s.n_frames
    assert max(frames, key=frames.__getitem__) == label, frames


@pytest.mark.parametrize("name", ["humanoid3d_getup_faceup", "humanoid3d_getup_facedown"])
def test_real_getups_go_from_the_floor_through_getup_to_standing(deepmimic_motions,
                                                                 name: str) -> None:
    from fvvgraph.io.mocap import read_clip_file

    clip = read_clip_file(deepmimic_motions / f"{name}.txt")
    labels = [s.label for s in segment_frames(clip)]
    assert labels[:2] == ["floor", "getup"] and labels[2] in WALKING_LABELS, labels
    assert len(labels) == 3, labels


def test_real_walker_clips_are_walking(deepmimic_motions) -> None:
    from fvvgraph.io.mocap import read_clip_file

    for path in sorted((deepmimic_motions / "walker").glob("*.txt")):
        labels = {s.label for s in segment_frames(read_clip_file(path))}
        assert labels <= {"walk", "turn"}, (path.name, labels)


def test_clips_of_a_real_jump_cover_it(deepmimic_motions) -> None:
    from fvvgraph.io.mocap import read_clip_file

    clip = read_clip_file(deepmimic_motions / "humanoid3d_jump.txt")
    clips = segment_take(clip)
    assert sum(c.n_frames for c in clips) == clip.n_frames
    assert all(a.take_start + a.n_frames == b.take_start
               for a, b in itertools.pairwise(clips))
    assert "humanoid3d_jump_jump_01" in [c.name for c in clips]


def test_segment_and_detect_read_deepmimic_files(deepmimic_motions, tmp_path,
                                                 capsys: pytest.CaptureFixture[str]) -> None:
    from fvvgraph.cli import main

    takes = [str(deepmimic_motions / f"humanoid3d_{n}.txt") for n in ("jump", "run", "walk")]
    out = tmp_path / "clips"
    assert main(["segment", *takes, "--out", str(out), "--labels", "jump", "run", "walk"]) == 0
    assert "humanoid3d_run: 25 frames -> 1 clips (1 run)" in capsys.readouterr().out
    # jump is filmed at 60 fps, run and walk at 30: clips matched together share one rate
    assert main(["detect", *takes[1:], "--out", str(tmp_path / "matches.json")]) == 0
