"""Top-down adapter for BlazePose landmark models (MediaPipe's ``pose_landmark_*``).

The landmark model sees a square crop centred on the hips, rotated so the body is upright, and
regresses 33 body landmarks plus the two auxiliary "alignment" landmarks MediaPipe uses to place
the next frame's crop (the hips' centre and a point on the circle around the body). Its person
detector is not part of it: the first crop comes from a bottom-up model or the whole image.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import ClassVar, Literal

import numpy as np

from fvvgraph.detector.pose2d.adapters import AdapterBase, Detection, image_input
from fvvgraph.detector.pose2d.crops import Crop, warp_crop
from fvvgraph.detector.pose2d.layouts import BLAZEPOSE_TO_BODY_25, LayoutMapping
from fvvgraph.detector.pose2d.session import ModelSession, output_by_size
from fvvgraph.errors import input_error
from fvvgraph.skeleton import BODY_25

__all__ = ["BlazePoseAdapter", "roi_from_alignment"]

_LANDMARKS = 39  # 33 body + 2 alignment + 4 more MediaPipe keeps for its own smoothing
_VALUES = 5  # x, y, z, visibility, presence
_BODY = 33
_MID_HIP, _NECK = BODY_25.index("MidHip"), BODY_25.index("Neck")


def _sigmoid(x: np.ndarray) -> np.ndarray:
    return 0.5 * (1.0 + np.tanh(0.5 * np.asarray(x, dtype=np.float64)))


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
    input_size : (int, int), optional
        ``(width, height)``: needed only by a model with symbolic image axes.
    """

    name: ClassVar[str] = "blazepose"
    kind: ClassVar[Literal["bottom-up", "top-down"]] = "top-down"
    mapping: ClassVar[LayoutMapping] = BLAZEPOSE_TO_BODY_25

    def __init__(self, session: ModelSession, *, presence_threshold: float = 0.5,
                 scale: float = 1.25, input_size: tuple[int, int] | None = None) -> None:
        self.session = session
        self.presence_threshold = float(presence_threshold)
        self.scale = float(scale)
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
        pts = crop.points_to_image(lm[:, :2], self.input_size)
        conf = np.clip(_sigmoid(lm[:_BODY, 3]) * presence, 0.0, 1.0)
        p25, c25 = self.mapping.apply(pts[:_BODY], conf)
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
