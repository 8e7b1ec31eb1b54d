"""Real data: Pose2Sim's balancing trial (4 cameras, BODY_25B, 60 fps) against its own TRC.

Pose2Sim's TRC is its triangulation of the same JSON, in OpenSim axes: TRC (X, Y, Z) = (y, z, x) of
the Z-up calibration world — exactly fvvgraph's transform for ``up = "z"``, which ``"auto"`` finds.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from fvvgraph.detector.triangulation.triangulate import triangulate_keypoints
from fvvgraph.detector.triangulation.world import to_fvvgraph, world_transform
from fvvgraph.io.capture import open_capture
from fvvgraph.io.keypoints import MultiViewKeypoints
from fvvgraph.io.trc import read_trc
from fvvgraph.skeleton import BODY_25B

_TRC_NAMES = {"Neck": "UpperNeck", "Head": "HeadTop"}


@pytest.fixture(scope="module")
def trial(pose2sim_demo: Path):
    capture = open_capture(pose2sim_demo)
    keypoints = capture.read_take(capture.take_names[0], "BODY_25B")
    trc = read_trc(pose2sim_demo / "opensim" / "Balancing_for_IK.trc")
    return capture, keypoints, trc


def _distance_to_trc(positions: np.ndarray, trc) -> np.ndarray:
    ours = [BODY_25B.index(_TRC_NAMES.get(name, name)) for name in trc.layout.joints]
    return np.linalg.norm(positions[:, ours] - trc.positions, axis=-1)


def _plain_dlt(keypoints: MultiViewKeypoints, cameras) -> tuple[np.ndarray, np.ndarray]:
    """The peer: homogeneous DLT over every detection (no cutoff, no undistortion), and its mean
    reprojection error per joint."""
    P = np.stack([cam.projection for cam in cameras])  # (C, 3, 4)
    seen = keypoints.confidence > 0
    pts = np.nan_to_num(keypoints.points)
    rows_x = pts[..., 0, None] * P[:, None, None, 2] - P[:, None, None, 0]
    rows_y = pts[..., 1, None] * P[:, None, None, 2] - P[:, None, None, 1]
    A = np.concatenate([rows_x * seen[..., None], rows_y * seen[..., None]])  # (2C, F, J, 4)
    A = A.transpose(1, 2, 0, 3)
    X = np.linalg.svd(A)[2][..., -1, :]
    X = X[..., :3] / X[..., 3:]
    X[seen.sum(axis=0) < 2] = np.nan
    err = np.stack([np.linalg.norm(cam.project(X, distort=False) - keypoints.points[c], axis=-1)
                    for c, cam in enumerate(cameras)])
    err = np.where(seen, err, np.nan)
    with np.errstate(invalid="ignore"):
        return X, np.nanmean(err, axis=0)


def test_auto_up_finds_the_trc_axes(trial):
    capture, keypoints, _ = trial
    tr = world_transform("auto", capture.cameras.ordered(keypoints.camera_names))
    assert tr.up == "z"


def test_paper_lands_within_3cm_of_pose2sim_and_robust_closer(trial):
    capture, keypoints, trc = trial
    cams = capture.cameras.ordered(keypoints.camera_names)
    up = world_transform("auto", cams)
    distances = {}
    for method, options in (("paper", {}), ("robust", {"layout": BODY_25B})):
        clip, _ = triangulate_keypoints(keypoints, capture.cameras, method=method, fps=60.0,
                                        **options)
        distances[method] = _distance_to_trc(to_fvvgraph(clip.positions, up), trc)
    paper, robust = (np.nanmedian(distances[m]) for m in ("paper", "robust"))
    assert paper <= 0.03, f"paper median {100 * paper:.1f} cm from Pose2Sim's TRC"
    assert robust <= paper, f"robust {100 * robust:.1f} cm vs paper {100 * paper:.1f} cm"
    assert np.nanmean(distances["robust"]) < np.nanmean(distances["paper"])
    # and far more joints: the paper's cutoff of 0.5 drops many two-camera joints
    assert np.isnan(distances["robust"]).sum() < np.isnan(distances["paper"]).sum()


def test_robust_reprojects_better_than_a_plain_dlt(trial):
    capture, keypoints, _ = trial
    cams = capture.cameras.ordered(keypoints.camera_names)
    _, dlt_err = _plain_dlt(keypoints, cams)
    _, tri = triangulate_keypoints(keypoints, capture.cameras, method="robust", fps=60.0,
                                   layout=BODY_25B)
    dlt_mean, robust_mean = np.nanmean(dlt_err), np.nanmean(tri.reprojection_px)
    assert 10.0 < dlt_mean < 20.0  # the ~14 px the data notes report for this peer
    assert robust_mean < 0.8 * dlt_mean, f"robust {robust_mean:.1f} px vs DLT {dlt_mean:.1f} px"
    # the robust point also fits *all* observations (inliers or not) better in the median
    all_obs = tri.residual_px[tri.observed]
    assert np.nanmedian(all_obs) < np.nanmedian(dlt_err)
