"""Crops of a camera image fed to a pose model, and the affine maps between the two.

A :class:`Crop` is a rectangle of the full image (centre, size, rotation) that is warped onto the
model's fixed input size. Keypoints found in model-input pixels are mapped back to full-image pixels
with the same affine map, so every coordinate leaving this subpackage is in full-resolution pixels
(OpenCV convention: ``(0, 0)`` is the centre of the top-left pixel).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Crop", "crop_around_points", "full_image_crop", "warp_crop"]


@dataclass(frozen=True)
class Crop:
    """A possibly rotated rectangle of an image.

    Parameters
    ----------
    center : (2,) float, pixels
        Centre of the rectangle in the full image.
    width, height : float, pixels
        Size of the rectangle in the full image.
    angle : float, radians
        Rotation of the rectangle: its "up" direction is the image's up rotated by ``angle``
        clockwise on screen (MediaPipe's convention), 0 for an axis-aligned crop.
    """

    center: tuple[float, float]
    width: float
    height: float
    angle: float = 0.0

    def to_input(self, out_size: tuple[int, int]) -> np.ndarray:
        """``(2, 3)`` affine map from full-image pixels to pixels of a ``(w, h)`` model input."""
        out_w, out_h = out_size
        c, s = np.cos(self.angle), np.sin(self.angle)
        # Rotate the image by -angle about the crop centre, then scale the rectangle onto the input.
        rot = np.array([[c, s], [-s, c]])
        scale = np.diag([out_w / self.width, out_h / self.height])
        linear = scale @ rot
        centre_out = np.array([(out_w - 1) / 2.0, (out_h - 1) / 2.0])
        offset = centre_out - linear @ np.asarray(self.center, dtype=np.float64)
        return np.hstack([linear, offset[:, None]])

    def to_image(self, out_size: tuple[int, int]) -> np.ndarray:
        """``(2, 3)`` affine map from model-input pixels back to full-image pixels."""
        forward = np.vstack([self.to_input(out_size), [0.0, 0.0, 1.0]])
        return np.linalg.inv(forward)[:2]

    def points_to_image(self, points: np.ndarray, out_size: tuple[int, int]) -> np.ndarray:
        """Map ``(..., 2)`` model-input pixels to full-image pixels."""
        M = self.to_image(out_size)
        pts = np.asarray(points, dtype=np.float64)
        return pts @ M[:, :2].T + M[:, 2]


def full_image_crop(image_size: tuple[int, int], aspect: float) -> Crop:
    """The smallest crop of aspect ``aspect`` (width / height) holding the whole image, centred.

    Parts of the crop outside the image are padded (letterboxing), never stretched.
    """
    w, h = image_size
    if w / h > aspect:
        cw, ch = float(w), w / aspect
    else:
        cw, ch = h * aspect, float(h)
    return Crop(((w - 1) / 2.0, (h - 1) / 2.0), cw, ch)


def crop_around_points(
    points: np.ndarray,
    confidence: np.ndarray,
    aspect: float,
    *,
    margin: float = 0.25,
    min_size: float = 64.0,
) -> Crop | None:
    """An axis-aligned crop of aspect ``aspect`` around the confident keypoints of one person.

    Parameters
    ----------
    points : (J, 2) float, pixels
    confidence : (J,) float
        Keypoints with confidence 0 (or NaN positions) are ignored.
    aspect : float
        Width / height of the crop (the model input's).
    margin : float
        Fraction of the keypoints' bounding box added on every side: the head top, hands and feet
        lie beyond the outermost keypoints, and the person moves between frames.
    min_size : float, pixels
        Smallest crop height, so that a person seen only by two joints does not zoom in absurdly.

    Returns
    -------
    Crop or None when fewer than two keypoints are usable.
    """
    pts = np.asarray(points, dtype=np.float64)
    ok = (np.asarray(confidence) > 0) & np.isfinite(pts).all(axis=-1)
    if ok.sum() < 2:
        return None
    lo, hi = pts[ok].min(axis=0), pts[ok].max(axis=0)
    centre = (lo + hi) / 2.0
    w, h = (hi - lo) * (1.0 + 2.0 * margin)
    h = max(h, w / aspect, min_size)
    return Crop((float(centre[0]), float(centre[1])), h * aspect, h)


def _box_sum(image: np.ndarray, factor: int) -> np.ndarray:
    """Sum of each ``factor x factor`` block (a cheap anti-alias filter before a strong shrink).

    Strided additions rather than a reshape-and-reduce: several times faster on video frames.
    """
    h = (image.shape[0] // factor) * factor
    w = (image.shape[1] // factor) * factor
    dtype: type[np.generic] = np.uint16 if factor <= 16 and image.dtype == np.uint8 else np.uint32
    if image.dtype.kind == "f":
        dtype = np.float32
    rows: np.ndarray = image[0:h:factor].astype(dtype)
    for i in range(1, factor):
        rows += image[i:h:factor]
    out: np.ndarray = rows[:, 0:w:factor].copy()
    for i in range(1, factor):
        out += rows[:, i:w:factor]
    return out


def warp_crop(image: np.ndarray, crop: Crop, out_size: tuple[int, int]) -> np.ndarray:
    """Resample ``crop`` of ``image`` onto a ``(w, h)`` grid (bilinear; outside is black).

    A crop much larger than the output is first box-filtered by an integer factor, so the
    bilinear taps do not skip pixels (aliasing).

    Parameters
    ----------
    image : (H, W, 3) uint8 or float
    crop : Crop
    out_size : (int, int)
        Width and height of the output, pixels.

    Returns
    -------
    (h, w, 3) float32, the image's value range.
    """
    out_w, out_h = out_size
    M = crop.to_image(out_size)
    pitch = max(crop.width / out_w, crop.height / out_h)
    factor = int(pitch // 2) if pitch >= 4 else 1
    # Only the part of the image under the crop is touched.
    corners = np.array([[0, 0, 1], [out_w - 1, 0, 1], [0, out_h - 1, 1], [out_w - 1, out_h - 1, 1]])
    xy = corners @ M.T
    x_lo = int(max(0.0, np.floor(xy[:, 0].min()) - 1) // factor) * factor
    y_lo = int(max(0.0, np.floor(xy[:, 1].min()) - 1) // factor) * factor
    x_hi = int(min(image.shape[1], max(0.0, np.ceil(xy[:, 0].max())) + 2 + factor))
    y_hi = int(min(image.shape[0], max(0.0, np.ceil(xy[:, 1].max())) + 2 + factor))
    if x_hi - x_lo < factor + 1 or y_hi - y_lo < factor + 1:  # the crop misses the image
        return np.zeros((out_h, out_w, image.shape[2]), dtype=np.float32)
    src: np.ndarray = image[y_lo:y_hi, x_lo:x_hi]
    gain = 1.0
    if factor > 1:
        src = _box_sum(src, factor)
        gain = 1.0 / factor**2
    # Pixel centres of the reduced region: x_small = (x - x_lo - (factor - 1) / 2) / factor.
    M = M / factor
    M[0, 2] -= (x_lo + (factor - 1) / 2.0) / factor
    M[1, 2] -= (y_lo + (factor - 1) / 2.0) / factor
    if M[0, 1] == 0.0 and M[1, 0] == 0.0:
        out = _bilinear_separable(src, M[0, 0] * np.arange(out_w) + M[0, 2],
                                  M[1, 1] * np.arange(out_h) + M[1, 2])
    else:
        gx, gy = np.meshgrid(np.arange(out_w, dtype=np.float64),
                             np.arange(out_h, dtype=np.float64))
        out = _bilinear(src, M[0, 0] * gx + M[0, 1] * gy + M[0, 2],
                        M[1, 0] * gx + M[1, 1] * gy + M[1, 2])
    if gain != 1.0:
        out *= np.float32(gain)
    return out


def _taps(coords: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Indices and weights of the two neighbours of each coordinate; weight 0 outside ``[0, n)``."""
    i0 = np.floor(coords).astype(np.intp)
    f = coords - i0
    w0 = np.where((i0 >= 0) & (i0 < n), 1.0 - f, 0.0).astype(np.float32)
    w1 = np.where((i0 + 1 >= 0) & (i0 + 1 < n), f, 0.0).astype(np.float32)
    return np.clip(i0, 0, n - 1), np.clip(i0 + 1, 0, n - 1), w0, w1


def _bilinear_separable(src: np.ndarray, sx: np.ndarray, sy: np.ndarray) -> np.ndarray:
    """Bilinear resampling on an axis-aligned grid: rows first, then columns (no rotation)."""
    h, w = src.shape[:2]
    y0, y1, wy0, wy1 = _taps(sy, h)
    x0, x1, wx0, wx1 = _taps(sx, w)
    # Only the source columns the grid touches are interpolated along y.
    lo, hi = int(min(x0.min(), x1.min())), int(max(x0.max(), x1.max())) + 1
    band = src[:, lo:hi]
    rows = (band[y0].astype(np.float32) * wy0[:, None, None]
            + band[y1].astype(np.float32) * wy1[:, None, None])
    return rows[:, x0 - lo] * wx0[None, :, None] + rows[:, x1 - lo] * wx1[None, :, None]


def _bilinear(src: np.ndarray, sx: np.ndarray, sy: np.ndarray) -> np.ndarray:
    """Bilinear samples of ``src (h, w, C)`` at ``(sx, sy)``; zero outside the image."""
    h, w, C = src.shape
    # A one-pixel black border makes every tap valid: outside points land on it.
    padded = np.zeros((h + 2, w + 2, C), dtype=np.float32)
    padded[1:-1, 1:-1] = src
    x = np.clip(sx + 1.0, 0.0, w + 0.999)
    y = np.clip(sy + 1.0, 0.0, h + 0.999)
    x0 = x.astype(np.intp)
    y0 = y.astype(np.intp)
    fx = (x - x0).astype(np.float32)[..., None]
    fy = (y - y0).astype(np.float32)[..., None]
    flat = padded.reshape(-1, C)
    i = y0 * (w + 2) + x0
    top = flat[i] * (1 - fx) + flat[i + 1] * fx
    bottom = flat[i + w + 2] * (1 - fx) + flat[i + w + 3] * fx
    return top * (1 - fy) + bottom * fy
