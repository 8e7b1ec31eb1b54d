"""The calibration world -> fvvgraph's Y-up world: named axes, auto with snapping."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from fvvgraph.cameras import Camera
from fvvgraph.detector.triangulation.world import (
    UP_CHOICES,
    estimate_up,
    to_fvvgraph,
    world_transform,
)
from fvvgraph.errors import InputError
from tests.detector.triangulation._rigs import ring_rig

AXES = {"x": [1, 0, 0], "y": [0, 1, 0], "z": [0, 0, 1], "-x": [-1, 0, 0], "-y": [0, -1, 0],
        "-z": [0, 0, -1]}


@pytest.mark.parametrize("axis", list(AXES), ids=list(AXES))
def test_named_axis_becomes_plus_y_with_a_proper_rotation(axis):
    tr = world_transform(axis)
    assert_allclose(tr.matrix @ np.array(AXES[axis], dtype=float), [0, 1, 0], atol=1e-12)
    assert_allclose(tr.matrix @ tr.matrix.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(tr.matrix) == pytest.approx(1.0)
    assert tr.up == axis


def test_z_up_is_the_trc_permutation():
    p = np.array([[1.0, 2.0, 3.0]])
    assert_allclose(to_fvvgraph(p, world_transform("z")), [[2.0, 3.0, 1.0]])
    assert "(X, Y, Z) = (y, z, x)" in world_transform("z").describe()


@pytest.mark.parametrize("up", ["y", "z"], ids=["y-up", "z-up"])
def test_auto_snaps_to_the_rig_axis(up):
    tr = world_transform("auto", ring_rig(8, up=up))
    assert tr.up == up and tr.requested == "auto"
    assert_allclose(tr.matrix, world_transform(up).matrix)


def _tilted(cams: list[Camera], degrees: float) -> list[Camera]:
    a = np.radians(degrees)
    tilt = np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])
    # World points p' = tilt p: a camera keeps its view when R' = R tilt.T, t' = t.
    return [Camera(c.name, c.K, c.R @ tilt.T, c.t, c.dist, c.size) for c in cams]


def test_auto_snaps_within_15_degrees_and_rotates_minimally_beyond():
    cams = ring_rig(12)
    assert world_transform("auto", _tilted(cams, 10.0)).up == "y"
    tilted = _tilted(cams, 30.0)
    tr = world_transform("auto", tilted)
    assert tr.up == "estimated"
    assert_allclose(tr.matrix @ estimate_up(tilted), [0, 1, 0], atol=1e-12)
    assert np.linalg.det(tr.matrix) == pytest.approx(1.0)
    a = np.radians(30.0)
    # the ring's cameras are upright (tilted a little towards the centre): ~ the tilted Y axis
    assert_allclose(estimate_up(tilted), [0, np.cos(a), np.sin(a)], atol=0.05)


def test_bad_up_lists_the_choices():
    with pytest.raises(InputError, match=r"expected one of \['auto', 'x'"):
        world_transform("up")
    assert len(UP_CHOICES) == 7


def test_cameras_that_disagree_on_up_are_refused():
    cams = ring_rig(2)
    flip = np.diag([-1.0, -1.0, 1.0])  # roll the second camera upside down
    upside_down = Camera("c2", cams[0].K, flip @ cams[0].R, flip @ cams[0].t, size=cams[0].size)
    with pytest.raises(InputError, match="cancel out"):
        world_transform("auto", [cams[0], upside_down])
