"""Clip: validation, slicing (with the take it came from) and the versioned .npz file."""

from __future__ import annotations

import json

import numpy as np
import pytest
from numpy.testing import assert_array_equal

from fvvgraph.clip import Clip, load_clip, save_clip
from fvvgraph.errors import FormatVersionError, InputError
from fvvgraph.skeleton import BODY_25


def _clip(rng: np.random.Generator, frames: int = 12, **kwargs: object) -> Clip:
    pos = rng.normal(size=(frames, 25, 3))
    return Clip(pos, np.full((frames, 25), 0.9), 30.0, kwargs.pop("name", "walk_01"), BODY_25,
                **kwargs)  # type: ignore[arg-type]


def test_missing_joints_get_zero_confidence_and_arrays_are_read_only(rng) -> None:
    pos = rng.normal(size=(4, 25, 3))
    pos[1, 3, 2] = np.nan
    clip = Clip(pos, np.ones((4, 25)), 30, "x", BODY_25)
    assert np.isnan(clip.positions[1, 3]).all() and clip.confidence[1, 3] == 0
    assert clip.valid_mask().sum() == 4 * 25 - 1
    with pytest.raises(ValueError, match="read-only"):
        clip.positions[0, 0, 0] = 1.0


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"positions": np.zeros((0, 25, 3)), "confidence": np.zeros((0, 25))}, "0 frames"),
        ({"positions": np.zeros((3, 24, 3)), "confidence": np.zeros((3, 24))}, "24 joints"),
        ({"positions": np.zeros((3, 25, 2))}, r"\(F, J, 3\)"),
        ({"confidence": np.zeros((3, 24))}, "'confidence'"),
        ({"fps": 0.0}, "'fps'"),
        ({"take_start": -1}, "'take_start'"),
    ],
    ids=["empty", "joint-count", "not-3d", "confidence-shape", "fps", "take-start"],
)
def test_bad_fields_name_the_clip_and_field(change: dict, message: str) -> None:
    fields = {"positions": np.zeros((3, 25, 3)), "confidence": np.ones((3, 25)), "fps": 30.0,
              "name": "walk_01", "layout": BODY_25, **change}
    with pytest.raises(InputError, match=message) as info:
        Clip(**fields)
    assert "clip 'walk_01'" in str(info.value)


@pytest.mark.parametrize("change", [{"fps": 0.0}, {"take_start": -1}, {"fps": float("nan")}])
def test_a_copy_is_checked_again(rng, change: dict) -> None:
    clip = _clip(rng)
    with pytest.raises(InputError, match=f"clip 'walk_01': '{next(iter(change))}'"):
        clip.with_(**change)


def test_a_copy_with_new_labels_shares_the_checked_arrays(rng) -> None:
    clip = _clip(rng, extras={"n_cameras": np.arange(12)})
    copy = clip.with_(labels=["walk", 3], name=7, take_start=np.int64(2))
    assert (copy.labels, copy.name, copy.take_start) == (("walk", "3"), "7", 2)
    assert type(copy.take_start) is int and copy.positions is clip.positions
    assert copy.extras is clip.extras and clip.labels == ()
    # New arrays are checked (and copied read-only) as a new clip's are.
    pos = np.array(clip.positions)
    pos[0, 0, 1] = np.nan
    moved = clip.with_(positions=pos)
    assert np.isnan(moved.positions[0, 0]).all() and moved.confidence[0, 0] == 0
    assert moved.positions is not pos and not moved.positions.flags.writeable
    with pytest.raises(InputError, match="24 joints"):
        clip.with_(positions=np.zeros((12, 24, 3)))
    with pytest.raises(TypeError, match="bogus"):
        clip.with_(bogus=1)


def test_slices_remember_their_take_and_where_in_it(rng) -> None:
    take = _clip(rng, 40, name="take_a")
    part = take.slice(10, 30, name="walk_01", labels=("walk",))
    inner = part.slice(5, 8)
    assert (part.take, part.take_start, part.labels) == ("take_a", 10, ("walk",))
    assert (inner.take, inner.take_start, inner.n_frames) == ("take_a", 15, 3)
    assert_array_equal(inner.positions, take.positions[15:18])
    with pytest.raises(InputError, match=r"\[30, 50\) is outside \[0, 20\)"):
        part.slice(30, 50)


def test_npz_round_trip_keeps_every_field(rng, tmp_path) -> None:
    n_cameras = np.arange(12 * 25).reshape(12, 25)
    clip = _clip(rng, labels=("walk", "loop"), extras={"n_cameras": n_cameras},
                 source="test.bvh[3:15]", take="test", take_start=3)
    back = load_clip(save_clip(clip, tmp_path / "c.npz"))
    assert_array_equal(back.positions, clip.positions)
    assert_array_equal(back.confidence, clip.confidence)
    assert_array_equal(back.extras["n_cameras"], clip.extras["n_cameras"])
    assert (back.name, back.fps, back.labels, back.layout.joints, back.source, back.take,
            back.take_start) == (clip.name, clip.fps, clip.labels, clip.layout.joints,
                                 clip.source, "test", 3)


def test_a_clip_file_of_another_version_is_refused(rng, tmp_path) -> None:
    path = save_clip(_clip(rng), tmp_path / "c.npz")
    with np.load(path, allow_pickle=False) as data:
        arrays = {k: data[k] for k in data.files}
    meta = json.loads(str(arrays["meta"]))
    meta["version"] = 99
    arrays["meta"] = np.array(json.dumps(meta))
    np.savez(tmp_path / "v99.npz", **arrays)
    with pytest.raises(FormatVersionError, match=r"'version'.*got 99"):
        load_clip(tmp_path / "v99.npz")
    with pytest.raises(InputError, match=r"not a readable \.npz"):
        (tmp_path / "junk.npz").write_bytes(b"not a zip")
        load_clip(tmp_path / "junk.npz")


def test_resampling_keeps_the_motion_in_time(rng) -> None:
    from fvvgraph.clip import resample_clip

    t = np.arange(31) / 30.0
    pos = np.zeros((31, 25, 3))
    pos[..., 0] = (1.0 + 0.5 * t)[:, None]   # linear in time: interpolation is exact
    pos[5, 3] = np.nan
    clip = Clip(pos, np.full((31, 25), 0.8), 30.0, "walk", BODY_25, take="take", take_start=7)
    up = resample_clip(clip, 120)
    assert up.n_frames == 121 and up.fps == 120.0 and up.take_start == 28
    np.testing.assert_allclose(up.positions[::4], clip.positions, rtol=0, atol=1e-12)
    np.testing.assert_allclose(up.positions[1:, 0, 0], 1.0 + 0.5 * np.arange(1, 121) / 120,
                               rtol=1e-12)
    # A missing joint is missing on both sides of its frame; the frame itself stays missing.
    assert np.isnan(up.positions[17:24, 3]).all() and not np.isnan(up.positions[16, 3]).any()
    down = resample_clip(up, 30)
    np.testing.assert_allclose(down.positions, clip.positions, rtol=0, atol=1e-12)
    assert resample_clip(clip, 24).n_frames == 25  # 1 s of motion at 24 fps
    with pytest.raises(InputError, match="fps must be a positive number"):
        resample_clip(clip, 0)
