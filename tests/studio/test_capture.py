"""A studio capture folder reads back through the real readers."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from fvvgraph.errors import InputError
from fvvgraph.io.capture import open_capture
from fvvgraph.studio.capture import write_capture
from fvvgraph.studio.detections import simulate_detections
from fvvgraph.studio.rig import cylinder_rig


def _take(rig, name, frames=3, seed=0):
    rng = np.random.default_rng(seed)
    lms = np.column_stack(
        [rng.uniform(-0.2, 0.2, 25), rng.uniform(0.1, 1.7, 25), rng.uniform(-0.1, 0.1, 25)]
    )[None].repeat(frames, axis=0)
    vis = rng.random((len(rig), frames, 25)) > 0.2
    return simulate_detections(lms, rig, vis, rng=seed, take=name)


def test_round_trip_through_open_capture(tmp_path):
    rig = cylinder_rig(4)
    takes = [_take(rig, "walk_forward"), _take(rig, "jump", seed=1)]
    folder = write_capture(tmp_path / "capture", rig, takes)
    capture = open_capture(folder)
    assert sorted(capture.take_names) == ["jump", "walk_forward"]
    assert capture.up == "y" and capture.layout == "BODY_25"
    for take in takes:
        back = capture.read_take(take.take)
        assert back.camera_names == take.camera_names
        assert_array_equal(np.isnan(back.points), np.isnan(take.points))
        assert_allclose(back.points, take.points, atol=1e-4, equal_nan=True)
        assert_allclose(back.confidence, take.confidence, atol=1e-4)
    for cam in rig.values():
        assert_allclose(capture.cameras[cam.name].K, cam.K)
        assert_allclose(capture.cameras[cam.name].R, cam.R, atol=1e-9)


def test_existing_keypoints_are_not_overwritten(tmp_path):
    rig = cylinder_rig(3)
    write_capture(tmp_path, rig, [_take(rig, "a")])
    with pytest.raises(InputError, match="already holds"):
        write_capture(tmp_path, rig, [_take(rig, "a")])


def test_duplicate_take_names_are_refused(tmp_path):
    rig = cylinder_rig(3)
    with pytest.raises(InputError, match="unique"):
        write_capture(tmp_path, rig, [_take(rig, "a"), _take(rig, "a")])
