"""Cylinder rigs of inward-facing cameras."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from fvvgraph.errors import InputError
from fvvgraph.studio.rig import apparent_height_px, cylinder_rig, look_at


@pytest.mark.parametrize("n", [2, 7, 50], ids=["two", "seven", "fifty"])
def test_every_camera_looks_at_the_target(n):
    rig = cylinder_rig(n, target=(0.0, 1.0, 0.0))
    assert len(rig) == n
    for cam in rig.values():
        assert_allclose(cam.project(np.array([0.0, 1.0, 0.0])), [1023.5, 1023.5], atol=1e-6)
        assert cam.size == (2048, 2048)
        assert_allclose(np.hypot(cam.center[0], cam.center[2]), 4.0)


def test_field_of_view_and_rings():
    rig = cylinder_rig(6, heights=(0.5, 2.5), fov_deg=60.0, target=(0.0, 0.5, 0.0))
    cams = list(rig.values())
    assert [round(c.center[1], 6) for c in cams] == [0.5, 2.5] * 3
    first = cams[0]
    # a point 30 degrees off axis, horizontally, lands on the image's edge
    direction = first.R.T @ np.array([np.tan(np.radians(30)), 0.0, 1.0])
    edge = first.project(first.center + 2.0 * direction)
    assert_allclose(edge[0], 1023.5 + 1024.0, atol=1e-6)
    assert list(rig) == ["cam01", "cam02", "cam03", "cam04", "cam05", "cam06"]


def test_apparent_height_halves_at_twice_the_distance():
    rig = cylinder_rig(4, heights=(1.0,), target=(0.0, 1.0, 0.0))
    cam = next(iter(rig.values()))
    near = cam.center + 0.5 * (np.array([0.0, 1.0, 0.0]) - cam.center)
    h = apparent_height_px([cam], np.stack([near, np.array([0.0, 1.0, 0.0])]), 1.72)
    assert_allclose(h[0, 0], 2 * h[0, 1])


def test_look_at_is_a_rotation():
    R = look_at(np.array([3.0, 2.0, 1.0]), np.zeros(3))
    assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0)


@pytest.mark.parametrize(
    "kwargs",
    [{"n_cameras": 1}, {"radius": 0.0}, {"fov_deg": 180.0}, {"heights": ()}, {"size": 8}],
    ids=["one-camera", "radius", "fov", "no-rings", "tiny-sensor"],
)
def test_bad_rigs_raise(kwargs):
    args = {"n_cameras": 8, **kwargs}
    with pytest.raises(InputError, match="cylinder_rig"):
        cylinder_rig(**args)
