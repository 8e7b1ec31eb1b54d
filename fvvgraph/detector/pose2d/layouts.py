"""Keypoint layouts of the pose models and their mapping onto OpenPose BODY_25, by joint name.

Models rarely speak BODY_25. Each model layout here names its keypoints with the names of
:data:`fvvgraph.skeleton.BODY_25` wherever the anatomical point is the same, so the mapping is a
lookup by name; a few BODY_25 joints are derived, the rest stay missing (confidence 0).

============  ======================================  ======================================
BODY_25       from COCO-18 (tf-pose, OpenPose COCO)   from BlazePose-33
============  ======================================  ======================================
Nose … LEar   same name (Neck is COCO-18's own)       same name
Neck          Neck                                    mean of LShoulder, RShoulder
MidHip        mean of LHip, RHip                      mean of LHip, RHip
LBigToe       missing                                 LFootIndex (tip of the foot)
LSmallToe     missing                                 derived from the 3D landmarks (1)
LHeel         missing                                 LHeel
(R side)      as the L side                           as the L side
============  ======================================  ======================================

A derived joint exists only when both of its sources do; its confidence is the smaller of theirs.

(1) Not a lookup: BlazePose has no little toe. The BlazePose adapter places it from the heel,
foot index, ankle and knee with the model's depth
(:func:`~fvvgraph.detector.pose2d.blazepose.small_toes`,
anatomical proportions), so this mapping alone leaves it missing.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fvvgraph.skeleton import BODY_25, SkeletonLayout

__all__ = [
    "BLAZEPOSE_33_JOINTS",
    "BLAZEPOSE_TO_BODY_25",
    "COCO_18_JOINTS",
    "COCO_18_TO_BODY_25",
    "LayoutMapping",
]

#: Keypoints of the OpenPose COCO model (tf-pose's output order, background channel excluded).
COCO_18_JOINTS: tuple[str, ...] = (
    "Nose", "Neck", "RShoulder", "RElbow", "RWrist", "LShoulder", "LElbow", "LWrist",
    "RHip", "RKnee", "RAnkle", "LHip", "LKnee", "LAnkle", "REye", "LEye", "REar", "LEar",
)

#: The 33 BlazePose body landmarks, left and right being the performer's own.
BLAZEPOSE_33_JOINTS: tuple[str, ...] = (
    "Nose", "LEyeInner", "LEye", "LEyeOuter", "REyeInner", "REye", "REyeOuter", "LEar", "REar",
    "MouthLeft", "MouthRight", "LShoulder", "RShoulder", "LElbow", "RElbow", "LWrist", "RWrist",
    "LPinky", "RPinky", "LIndex", "RIndex", "LThumb", "RThumb", "LHip", "RHip", "LKnee", "RKnee",
    "LAnkle", "RAnkle", "LHeel", "RHeel", "LFootIndex", "RFootIndex",
)


@dataclass(frozen=True)
class LayoutMapping:
    """How a model's keypoints become the joints of a target layout.

    Parameters
    ----------
    source : tuple of str, length S
        The model's keypoint names.
    target : SkeletonLayout
        The layout written out (BODY_25).
    renamed : tuple of (str, str)
        ``(target joint, source keypoint)`` pairs whose names differ; joints of equal name are
        copied without being listed.
    midpoints : tuple of (str, str, str)
        ``(target joint, source a, source b)``: the target joint is the mean of ``a`` and ``b``.
    """

    source: tuple[str, ...]
    target: SkeletonLayout
    renamed: tuple[tuple[str, str], ...] = ()
    midpoints: tuple[tuple[str, str, str], ...] = ()

    def copies(self) -> list[tuple[int, int]]:
        """``(target index, source index)`` of every directly copied joint."""
        src = {name: i for i, name in enumerate(self.source)}
        pairs = [(t, src[name]) for t, name in enumerate(self.target.joints) if name in src]
        derived = {name for name, *_ in self.midpoints}
        pairs = [(t, s) for t, s in pairs if self.target.joints[t] not in derived]
        pairs += [(self.target.index(t), src[s]) for t, s in self.renamed]
        return sorted(pairs)

    def missing(self) -> list[str]:
        """Target joints this mapping never fills (always confidence 0)."""
        filled = {t for t, _ in self.copies()} | {
            self.target.index(name) for name, *_ in self.midpoints
        }
        return [name for i, name in enumerate(self.target.joints) if i not in filled]

    def apply(self, points: np.ndarray, confidence: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Map keypoints of the source layout onto the target layout.

        Parameters
        ----------
        points : (..., S, 2) float, pixels
        confidence : (..., S) float in [0, 1]
            0 where a keypoint was not found.

        Returns
        -------
        points : (..., J, 2) float64, pixels, NaN where missing
        confidence : (..., J) float64, 0 where missing
        """
        pts = np.asarray(points, dtype=np.float64)
        conf = np.asarray(confidence, dtype=np.float64)
        lead = pts.shape[:-2]
        J = self.target.n_joints
        out_p = np.full((*lead, J, 2), np.nan)
        out_c = np.zeros((*lead, J))
        for t, s in self.copies():
            out_p[..., t, :] = pts[..., s, :]
            out_c[..., t] = conf[..., s]
        src = {name: i for i, name in enumerate(self.source)}
        for name, a, b in self.midpoints:
            t, ia, ib = self.target.index(name), src[a], src[b]
            out_p[..., t, :] = (pts[..., ia, :] + pts[..., ib, :]) / 2.0
            out_c[..., t] = np.minimum(conf[..., ia], conf[..., ib])
        lost = (out_c <= 0) | ~np.isfinite(out_p).all(axis=-1)
        out_p[lost] = np.nan
        out_c[lost] = 0.0
        return out_p, out_c


#: COCO-18 → BODY_25: every joint but the feet; MidHip from the hips.
COCO_18_TO_BODY_25 = LayoutMapping(
    COCO_18_JOINTS, BODY_25, midpoints=(("MidHip", "LHip", "RHip"),),
)

#: BlazePose-33 → BODY_25: Neck and MidHip are midpoints, the big toes are the foot-index tips.
BLAZEPOSE_TO_BODY_25 = LayoutMapping(
    BLAZEPOSE_33_JOINTS, BODY_25,
    renamed=(("LBigToe", "LFootIndex"), ("RBigToe", "RFootIndex")),
    midpoints=(("Neck", "LShoulder", "RShoulder"), ("MidHip", "LHip", "RHip")),
)
