"""COCO-18 and BlazePose-33 onto BODY_25, by joint name."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from fvvgraph.detector.pose2d.layouts import (
    BLAZEPOSE_33_JOINTS,
    BLAZEPOSE_TO_BODY_25,
    COCO_18_JOINTS,
    COCO_18_TO_BODY_25,
    LayoutMapping,
)
from fvvgraph.skeleton import BODY_25


def _numbered(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Keypoint k at (k, 100 + k) with confidence (k + 1) / (n + 1): each is recognisable."""
    k = np.arange(n, dtype=float)
    return np.column_stack([k, 100 + k]), (k + 1) / (n + 1)


@pytest.mark.parametrize("mapping", [COCO_18_TO_BODY_25, BLAZEPOSE_TO_BODY_25],
                         ids=["coco18", "blazepose33"])
def test_same_names_are_copied(mapping: LayoutMapping) -> None:
    pts, conf = _numbered(len(mapping.source))
    out, out_c = mapping.apply(pts, conf)
    assert out.shape == (25, 2) and out_c.shape == (25,)
    derived = {name for name, *_ in mapping.midpoints}
    for t, name in enumerate(BODY_25.joints):
        if name in mapping.source and name not in derived:
            s = mapping.source.index(name)
            assert_allclose(out[t], pts[s], err_msg=name)
            assert out_c[t] == conf[s]


def test_coco18_mapping_table() -> None:
    assert COCO_18_TO_BODY_25.missing() == [
        "LBigToe", "LSmallToe", "LHeel", "RBigToe", "RSmallToe", "RHeel"]
    pts, conf = _numbered(18)
    out, out_c = COCO_18_TO_BODY_25.apply(pts, conf)
    lhip, rhip = COCO_18_JOINTS.index("LHip"), COCO_18_JOINTS.index("RHip")
    mid = BODY_25.index("MidHip")
    assert_allclose(out[mid], (pts[lhip] + pts[rhip]) / 2)
    assert out_c[mid] == min(conf[lhip], conf[rhip])
    assert np.isnan(out[BODY_25.index("LHeel")]).all() and out_c[BODY_25.index("LHeel")] == 0


def test_blazepose_mapping_table() -> None:
    assert BLAZEPOSE_TO_BODY_25.missing() == ["LSmallToe", "RSmallToe"]
    pts, conf = _numbered(33)
    out, _ = BLAZEPOSE_TO_BODY_25.apply(pts, conf)
    assert_allclose(out[BODY_25.index("LBigToe")], pts[BLAZEPOSE_33_JOINTS.index("LFootIndex")])
    assert_allclose(out[BODY_25.index("RHeel")], pts[BLAZEPOSE_33_JOINTS.index("RHeel")])
    ls, rs = BLAZEPOSE_33_JOINTS.index("LShoulder"), BLAZEPOSE_33_JOINTS.index("RShoulder")
    assert_allclose(out[BODY_25.index("Neck")], (pts[ls] + pts[rs]) / 2)


def test_derived_joint_needs_both_sources_and_batches_work() -> None:
    pts, conf = _numbered(18)
    conf = np.tile(conf, (4, 1))
    conf[2, COCO_18_JOINTS.index("LHip")] = 0.0
    out, out_c = COCO_18_TO_BODY_25.apply(np.tile(pts, (4, 1, 1)), conf)
    assert out.shape == (4, 25, 2)
    mid = BODY_25.index("MidHip")
    assert_array_equal(out_c[:, mid] > 0, [True, True, False, True])
    assert np.isnan(out[2, mid]).all()
    assert np.isnan(out[2, BODY_25.index("LHip")]).all()
