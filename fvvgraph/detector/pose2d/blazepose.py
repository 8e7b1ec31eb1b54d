"""Top-down adapter for BlazePose landmark models (MediaPipe's ``pose_landmark_*``).

The landmark model sees a square crop centred on the hips, rotated so the body is upright, and
regresses 33 body landmarks plus the two auxiliary "alignment" landmarks MediaPipe uses to place
the next frame's crop (the hips' centre and a point on the circle around the body). Its person
detector is not part of it: the first crop comes from a bottom-up model or the whole image.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import ClassVar, Literal

import numpy as np

from fvvgraph.detector.pose2d.adapters import AdapterBase, Detection, image_input
from fvvgraph.detector.pose2d.crops import Crop, warp_crop
from fvvgraph.detector.pose2d.layouts import (
    BLAZEPOSE_33_JOINTS,
    BLAZEPOSE_TO_BODY_25,
    LayoutMapping,
)
from fvvgraph.detector.pose2d.session import ModelSession, output_by_size
from fvvgraph.errors import InputError, input_error
from fvvgraph.skeleton import BODY_25

__all__ = [
    "SMALL_TOE_BACK",
    "SMALL_TOE_SIDE",
    "BlazePoseAdapter",
    "refine_from_heatmaps",
    "roi_from_alignment",
    "small_toes",
]

_LANDMARKS = 39  # 33 body + 2 alignment + 4 more MediaPipe keeps for its own smoothing
_VALUES = 5  # x, y, z, visibility, presence
_BODY = 33
_MID_HIP, _NECK = BODY_25.index("MidHip"), BODY_25.index("Neck")
#: Where the little toe's tip lies on a foot of length L (heel to second toe, BlazePose's foot
#: index): L x SMALL_TOE_SIDE towards the outside and L x SMALL_TOE_BACK towards the heel of the
#: foot index (a foot is about 0.38 L wide at the toes' roots and the fifth toe ends about a
#: fifth of L short of the second). Anatomical proportions, not fitted to any capture.
SMALL_TOE_SIDE, SMALL_TOE_BACK = 0.25, 0.2
_B = {name: i for i, name in enumerate(BLAZEPOSE_33_JOINTS)}


def small_toes(landmarks: np.ndarray) -> np.ndarray:
    """Both little-toe tips from BlazePose's 3D landmarks (``x, y, z`` in one scale).

    The foot's outward direction is the normal of the plane of the foot (heel → foot index) and
    the shin (ankle → knee), oriented like the performer's own left (left hip − right hip) for
    the left foot and the other way for the right; the toe sits :data:`SMALL_TOE_SIDE` foot
    lengths that way and :data:`SMALL_TOE_BACK` back from the foot index, and is projected by
    dropping ``z`` (the crop is orthographic enough over a foot).

    Parameters
    ----------
    landmarks : (33, 3) float
        BlazePose's ``x, y, z`` (model-input pixels).

    Returns
    -------
    (2, 2) float64: the left and the right little toe, ``(x, y)`` in the landmarks' pixels; NaN
    where the foot is degenerate (heel on the foot index, shin along the foot).
    """
    lm = np.asarray(landmarks, dtype=np.float64)
    left = lm[_B["LHip"]] - lm[_B["RHip"]]
    out = np.full((2, 2), np.nan)
    for k, side in enumerate("LR"):
        heel, tip = lm[_B[f"{side}Heel"]], lm[_B[f"{side}FootIndex"]]
        shin = lm[_B[f"{side}Knee"]] - lm[_B[f"{side}Ankle"]]
        forward = tip - heel
        length = float(np.linalg.norm(forward))
        outward = np.cross(forward, shin)
        norm = float(np.linalg.norm(outward))
        if not (length > 0 and norm > 1e-6 * length * max(float(np.linalg.norm(shin)), 1.0)):
            continue
        outward /= norm
        if (outward @ left) * (1.0 if side == "L" else -1.0) < 0:
            outward = -outward
        toe = tip + length * SMALL_TOE_SIDE * outward - SMALL_TOE_BACK * forward
        out[k] = toe[:2]
    return out


def _sigmoid(x: np.ndarray) -> np.ndarray:
    return 0.5 * (1.0 + np.tanh(0.5 * np.asarray(x, dtype=np.float64)))


def refine_from_heatmaps(points: np.ndarray, heatmaps: np.ndarray, stride: float, *,
                         kernel: int = 7, min_peak: float = 0.5) -> np.ndarray:
    """Regressed landmarks moved to the centroid of their heatmap near them (MediaPipe's step).

    The landmark model regresses coordinates and also gives a coarse heatmap per landmark; the
    mean cell position, weighted by the heatmap's probabilities in a ``kernel x kernel`` window
    around the cell of the regressed point, is closer to the joint than the regression where the
    heatmap is sure of itself (its largest probability in the window at least ``min_peak``).

    Parameters
    ----------
    points : (L, 2) float, model-input pixels (continuous: a pixel spans ``[i, i + 1)``)
        Regressed landmarks.
    heatmaps : (L', h, w) float, logits, L' >= L
        The model's heatmaps, channel ``k`` for landmark ``k``.
    stride : float
        Model-input pixels per heatmap cell.
    kernel : int
        Odd window side, cells.
    min_peak : float
        Least largest probability in the window for the point to be moved.

    Returns
    -------
    (L, 2) float64, model-input pixels: refined where the heatmap was sure, else unchanged.
    Cell ``c`` stands for input coordinate ``c * stride``, the convention the regression
    follows (on the trial's crops the two agree to a tenth of a cell on average).
    """
    pts = np.asarray(points, dtype=np.float64).copy()
    _, h, w = heatmaps.shape
    half = kernel // 2
    cells = np.floor(pts / stride)
    inside = np.isfinite(cells).all(axis=1)
    inside &= (cells[:, 0] >= 0) & (cells[:, 0] < w) & (cells[:, 1] >= 0) & (cells[:, 1] < h)
    offsets = np.arange(-half, half + 1)
    for k in np.flatnonzero(inside):
        cx, cy = int(cells[k, 0]), int(cells[k, 1])
        cols = cx + offsets
        rows = cy + offsets
        cols = cols[(cols >= 0) & (cols < w)]
        rows = rows[(rows >= 0) & (rows < h)]
        prob = _sigmoid(heatmaps[k][np.ix_(rows, cols)])
        total = float(prob.sum())
        if prob.max() < min_peak or not total > 0:
            continue
        pts[k, 0] = stride * float((prob.sum(axis=0) * cols).sum()) / total
        pts[k, 1] = stride * float((prob.sum(axis=1) * rows).sum()) / total
    return pts


def roi_from_alignment(centre: np.ndarray, top: np.ndarray, scale: float = 1.25) -> Crop:
    """MediaPipe's crop from its two alignment points.

    Parameters
    ----------
    centre : (2,) float, pixels
        Centre of the body (the hips' midpoint).
    top : (2,) float, pixels
        A point on the circle around the body, straight "up" along the body.
    scale : float
        Enlargement of the circle's square (MediaPipe: 1.25).

    Returns
    -------
    Crop, square, rotated so the centre→top direction points up in the crop.
    """
    c = np.asarray(centre, dtype=np.float64)
    t = np.asarray(top, dtype=np.float64)
    # Angle of centre→top measured from straight up, clockwise on screen (y points down).
    angle = float(np.pi / 2 - np.arctan2(-(t[1] - c[1]), t[0] - c[0]))
    angle = float((angle + np.pi) % (2 * np.pi) - np.pi)
    side = max(2.0 * float(np.linalg.norm(t - c)) * scale, 1.0)
    return Crop((float(c[0]), float(c[1])), side, side, angle)


@dataclass(frozen=True)
class _HeatmapOutput:
    name: str
    channels_last: bool


def _heatmap_output(session: ModelSession, input_side: int) -> _HeatmapOutput | None:
    """The output holding one heatmap per landmark (``(39, h, w)`` or ``(h, w, 39)``), if any."""
    for out in session.outputs:
        if len(out.shape) != 4 or not all(out.shape[1:]):
            continue
        _, d1, d2, d3 = (int(d or 0) for d in out.shape)
        if d1 == _LANDMARKS and d2 == d3 and d2 < input_side:
            return _HeatmapOutput(out.name, False)
        if d3 == _LANDMARKS and d1 == d2 and d1 < input_side:
            return _HeatmapOutput(out.name, True)
    return None


class BlazePoseAdapter(AdapterBase):
    """BlazePose-33 landmark regression from a square crop around one person.

    The model takes one square image, NCHW or NHWC, **RGB in [0, 1]**; it gives one output of
    ``39 x 5`` values (x, y in input pixels, z, visibility logit, presence logit) and one output
    of a single value, the person presence probability.

    Parameters
    ----------
    session : ModelSession
    presence_threshold : float
        Below this presence the crop holds no person (the track is lost; MediaPipe uses 0.5).
    scale : float
        Enlargement of the crop around the body's circle.
    refine_kernel : int
        Window side (heatmap cells) of :func:`refine_from_heatmaps`, applied when the model has
        a heatmap output; 0: keep the regressed landmarks.
    input_size : (int, int), optional
        ``(width, height)``: needed only by a model with symbolic image axes.
    """

    name: ClassVar[str] = "blazepose"
    kind: ClassVar[Literal["bottom-up", "top-down"]] = "top-down"
    mapping: ClassVar[LayoutMapping] = BLAZEPOSE_TO_BODY_25

    def __init__(self, session: ModelSession, *, presence_threshold: float = 0.5,
                 scale: float = 1.25, refine_kernel: int = 7,
                 input_size: tuple[int, int] | None = None) -> None:
        self.session = session
        self.presence_threshold = float(presence_threshold)
        self.scale = float(scale)
        if refine_kernel < 0 or (refine_kernel and refine_kernel % 2 == 0):
            raise InputError(f"refine_kernel must be 0 or odd, got {refine_kernel}")
        self.refine_kernel = int(refine_kernel)
        _, self._channels_last, self._h, self._w = image_input(session, size=input_size)
        landmarks = output_by_size(session, _LANDMARKS * _VALUES)
        presence = output_by_size(session, 1)
        if landmarks is None or presence is None:
            outs = ", ".join(o.describe() for o in session.outputs)
            raise input_error(
                session.path,
                f"expected BlazePose landmarks ({_LANDMARKS}x{_VALUES} = "
                f"{_LANDMARKS * _VALUES} values) and a presence score (1 value), got {outs}",
                field="outputs",
            )
        if self._w != self._h:
            raise input_error(session.path, f"expected a square image, got {self._w}x{self._h}",
                              field=f"input '{session.inputs[0].name}'")
        self._landmarks, self._presence = landmarks.name, presence.name
        self._heatmaps = _heatmap_output(session, self._w) if self.refine_kernel else None

    def prepare(self, image: np.ndarray, crop: Crop) -> np.ndarray:
        """``(3, h, w)`` or ``(h, w, 3)`` float32 RGB [0, 1] sample of ``crop``."""
        x = warp_crop(image, crop, (self._w, self._h)) * np.float32(1.0 / 255.0)
        return x if self._channels_last else np.transpose(x, (2, 0, 1))

    def decode(self, outputs: Mapping[str, np.ndarray], crop: Crop) -> list[Detection]:
        """The one person of the crop, or nothing when its presence is below the threshold."""
        presence = float(np.asarray(outputs[self._presence]).reshape(-1)[0])
        if not 0.0 <= presence <= 1.0:  # an export that left the score as a logit
            presence = float(_sigmoid(np.array(presence)))
        if not presence >= self.presence_threshold:
            return []
        lm = np.asarray(outputs[self._landmarks], dtype=np.float64).reshape(_LANDMARKS, _VALUES)
        xy = lm[:, :2]
        if self._heatmaps is not None:
            hm = np.asarray(outputs[self._heatmaps.name])
            if self._heatmaps.channels_last:
                hm = np.moveaxis(hm, -1, 0)
            xy = np.vstack([refine_from_heatmaps(xy[:_BODY], hm, self._w / hm.shape[-1],
                                                 kernel=self.refine_kernel), xy[_BODY:]])
        # The model's coordinates are continuous (pixel i spans [i, i + 1)); crops map pixel
        # centres.
        pts = crop.points_to_image(xy - 0.5, self.input_size)
        conf = np.clip(_sigmoid(lm[:_BODY, 3]) * presence, 0.0, 1.0)
        p25, c25 = self.mapping.apply(pts[:_BODY], conf)
        toes = crop.points_to_image(small_toes(np.column_stack([xy[:_BODY], lm[:_BODY, 2]]))
                                    - 0.5, self.input_size)
        for k, side in enumerate("LR"):
            sources = [_B[f"{side}{n}"] for n in ("Heel", "FootIndex", "Ankle", "Knee")]
            c = float(conf[sources].min())
            if np.isfinite(toes[k]).all() and c > 0:
                p25[BODY_25.index(f"{side}SmallToe")] = toes[k]
                c25[BODY_25.index(f"{side}SmallToe")] = c
        next_crop = roi_from_alignment(pts[_BODY], pts[_BODY + 1], self.scale)
        return [Detection(p25, c25, presence, next_crop)]

    def crop_for(self, points: np.ndarray, confidence: np.ndarray) -> Crop | None:
        """A crop from BODY_25 keypoints (e.g. a bottom-up model's), as MediaPipe's detector would.

        Centre on the mid-hip, radius the farthest keypoint plus 15 % (the head top and hands
        lie beyond the outermost keypoints), rotated along mid-hip → neck.
        """
        pts = np.asarray(points, dtype=np.float64)
        ok = (np.asarray(confidence) > 0) & np.isfinite(pts).all(axis=-1)
        if ok.sum() < 2:
            return None
        if ok[_MID_HIP]:
            centre = pts[_MID_HIP]
        else:
            centre = (pts[ok].min(axis=0) + pts[ok].max(axis=0)) / 2.0
        radius = 1.15 * float(np.max(np.linalg.norm(pts[ok] - centre, axis=1)))
        if ok[_MID_HIP] and ok[_NECK]:
            up = pts[_NECK] - pts[_MID_HIP]
            up = up / max(float(np.linalg.norm(up)), 1e-9)
        else:
            up = np.array([0.0, -1.0])
        return roi_from_alignment(centre, centre + radius * up, self.scale)

    def whole_image(self, image_size: tuple[int, int]) -> Crop:
        """A square around the whole image (padded), for want of a person detector."""
        w, h = image_size
        side = float(max(w, h))
        return Crop(((w - 1) / 2.0, (h - 1) / 2.0), side, side)
