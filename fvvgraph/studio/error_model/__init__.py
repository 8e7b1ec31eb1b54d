"""A 2D error model of OpenPose estimated from real detections, and its simulation.

Independent per-camera, per-frame Gaussian noise averages out over fifty cameras, so a detector
evaluated with it looks better than it will be. Real detections err systematically. This package
measures how, on a real capture with several calibrated cameras (the Pose2Sim balancing trial's
shipped OpenPose JSON, or the bundled pose model's keypoints on its videos), and simulates errors
with the same structure.

**Measuring** (:func:`measure_errors`). A camera's detection is compared with the joint
triangulated from the *other* cameras only (leave one camera out, the paper's ray intersection),
reprojected into it: the reference never contains the detection it judges. Each error is divided
by the performer's apparent height in that camera and frame (the extent of the reprojected
reference joints over :data:`~fvvgraph.studio.noise.KEYPOINT_EXTENT_FRACTION`, taken from the
frames that show the whole body and carried to the others by the performer's depth), so it
carries to any rig. Each observation has a *view*: the angle between the performer's facing (the
normal of the hips' line and the spine, from the reference) and the direction to the camera —
``front`` below 60°, ``back`` above 120°, ``side`` between. Measured:

* per joint and view: the bias (median error, image x and y) and the spread (1.4826 × the median
  absolute deviation per coordinate, so gross errors do not inflate it);
* per view: the rate at which a left/right pair of joints is seen the wrong way round (each
  detection closer to its twin's reference than to its own), and the rate of each pair by view
  (confusions differ by pair — on the trial's videos the bundled pose model confused shoulders
  and elbows, never hips or ankles — and a confused limb moves far more than a confused eye);
  how long a confusion lasts: the chance that a pair seen the wrong way round is still so in
  the next frame;
* the correlation of errors along a bone (parent and child joint, same camera and frame), over
  time (lag one frame, same camera and joint) and between cameras (same joint and frame, errors
  expressed in 3D as offsets of the ray at the reference point, pairs of cameras less than 90°
  apart in view).

**Simulating** (:meth:`ErrorModel.sample`). Errors are Gaussian with the measured bias and
spread of the joint and view, correlated along the kinematic tree (``e_child = rho_bone e_parent
+ sqrt(1 - rho_bone²) z``), over time (first-order autoregressive with ``rho_time``) and, between
cameras, through a shared 3D offset of weight ``rho_camera``; left/right pairs are swapped at the
measured rate of their pair and view (of the view, where the pair was seen too seldom), as a
two-state chain over frames that holds a swap with the measured persistence (independent frames
for a model that measured none).

Parameters are written to a versioned JSON file with their provenance
(:func:`write_error_model`, :func:`read_error_model`); the one fitted on the trial ships as
:data:`BUNDLED_ERROR_MODEL`.

The modules, in the order the work goes: :mod:`~.geometry` (views, apparent heights, left/right
pairs, the kinematic tree), :mod:`~.measure`, :mod:`~.model` (the fitted model and its
simulation), :mod:`~.fit`, :mod:`~.simulate`, :mod:`~.calibrate`, :mod:`~.capture` (all of it on
a real capture folder) and :mod:`~.files`.
"""

from __future__ import annotations

from fvvgraph.studio.error_model.calibrate import calibrate_error_model
from fvvgraph.studio.error_model.capture import compare_with_capture, fit_capture_error_model
from fvvgraph.studio.error_model.files import (
    BUNDLED_ERROR_MODEL,
    bundled_error_model,
    read_error_model,
    write_error_model,
)
from fvvgraph.studio.error_model.fit import fit_error_model
from fvvgraph.studio.error_model.geometry import (
    VIEWS,
    camera_views,
    left_right_pairs,
    pair_name,
    view_of,
)
from fvvgraph.studio.error_model.measure import ErrorSample, measure_errors
from fvvgraph.studio.error_model.model import ERROR_MODEL_FORMAT, ErrorModel
from fvvgraph.studio.error_model.simulate import simulate_points, simulated_sample

__all__ = [
    "BUNDLED_ERROR_MODEL",
    "ERROR_MODEL_FORMAT",
    "VIEWS",
    "ErrorModel",
    "ErrorSample",
    "bundled_error_model",
    "calibrate_error_model",
    "camera_views",
    "compare_with_capture",
    "fit_capture_error_model",
    "fit_error_model",
    "left_right_pairs",
    "measure_errors",
    "pair_name",
    "read_error_model",
    "simulate_points",
    "simulated_sample",
    "view_of",
    "write_error_model",
]
