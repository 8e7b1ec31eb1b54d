"""Picking the performer among the people a camera sees, and following them over frames.

A studio camera sees the performer large and near the middle of the picture; crew and bystanders
stand at the edges, smaller or cut off. With no history the performer is the person with the
largest *size x centrality*; afterwards it is the person closest to where the performer was.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from fvvgraph.detector.pose2d.adapters import Detection
from fvvgraph.detector.pose2d.crops import Crop

__all__ = ["Track", "person_size", "pick_performer", "same_person_distance"]


def _usable(points: np.ndarray, confidence: np.ndarray) -> np.ndarray:
    return (np.asarray(confidence) > 0) & np.isfinite(points).all(axis=-1)


def person_size(points: np.ndarray, confidence: np.ndarray) -> float:
    """Diagonal of the box around a person's found keypoints, pixels (0 with fewer than two).

    Parameters
    ----------
    points : (J, 2) float, pixels
    confidence : (J,) float
    """
    ok = _usable(points, confidence)
    if ok.sum() < 2:
        return 0.0
    pts = np.asarray(points)[ok]
    return float(np.linalg.norm(pts.max(axis=0) - pts.min(axis=0)))


def same_person_distance(a: Detection, points: np.ndarray, confidence: np.ndarray) -> float:
    """Median distance between the joints ``a`` shares with a previous pose, over its size.

    Returns ``inf`` when they share fewer than two joints. The median keeps one swapped or
    misplaced joint from hiding a match.
    """
    both = _usable(a.points, a.confidence) & _usable(points, confidence)
    if both.sum() < 2:
        return float("inf")
    size = max(person_size(points, confidence), 1.0)
    d = np.linalg.norm(a.points[both] - np.asarray(points)[both], axis=-1)
    return float(np.median(d) / size)


def pick_performer(
    people: Sequence[Detection],
    image_size: tuple[int, int],
    previous: tuple[np.ndarray, np.ndarray] | None = None,
    *,
    max_jump: float = 0.25,
) -> int | None:
    """Index of the performer among ``people``, or None.

    Parameters
    ----------
    people : sequence of Detection
        Everyone found in one image (full-image pixels).
    image_size : (width, height) int, pixels
    previous : ((J, 2) float, (J,) float), optional
        The performer's keypoints in the previous frame. When given, the performer is, among the
        people closer than ``max_jump`` (a fraction of the performer's size, by
        :func:`same_person_distance`), the one with the most joints within half that distance
        of their previous place (then the closest); nobody if none is that close (the caller
        starts afresh).
    max_jump : float
        A quarter of the body's box diagonal by default: a performer moves far less between
        frames, a bystander beside them is farther away.

    Notes
    -----
    Without ``previous``, each person scores ``size x (1 - 0.75 r)`` with ``size`` from
    :func:`person_size` and ``r`` the distance of the person's box centre from the image centre,
    divided by the half-diagonal. A bystander at the image edge (r near 1) needs to be four
    times the performer's size to win; a cut-off one is smaller too.
    """
    if not people:
        return None
    if previous is not None:
        # Most joints in agreement first: a fragment of the performer (a few joints the decoder
        # could not attach) agrees closely but on fewer joints than the whole person does.
        best, best_key = None, (0, 0.0)
        size = max(person_size(*previous), 1.0)
        for n, p in enumerate(people):
            dist = same_person_distance(p, *previous)
            if not dist < max_jump:
                continue
            both = _usable(p.points, p.confidence) & _usable(*previous)
            gap = np.linalg.norm(p.points[both] - previous[0][both], axis=-1)
            near = gap < 0.5 * max_jump * size
            key = (int(near.sum()), -dist)
            if best is None or key > best_key:
                best, best_key = n, key
        return best
    w, h = image_size
    half_diag = 0.5 * float(np.hypot(w, h))
    scores = []
    for p in people:
        ok = _usable(p.points, p.confidence)
        if ok.sum() < 2:
            scores.append(-1.0)
            continue
        pts = p.points[ok]
        centre = (pts.min(axis=0) + pts.max(axis=0)) / 2.0
        r = min(float(np.hypot(centre[0] - (w - 1) / 2, centre[1] - (h - 1) / 2)) / half_diag, 1.0)
        scores.append(person_size(p.points, p.confidence) * (1.0 - 0.75 * r))
    best = int(np.argmax(scores))
    return best if scores[best] > 0 else None


@dataclass
class Track:
    """What a camera knows about the performer from the previous frame (mutable state).

    Parameters
    ----------
    points : (25, 2) float, pixels, or None
        BODY_25 keypoints in the previous frame; None when the performer is not being tracked.
    confidence : (25,) float or None
    next_crop : Crop or None
        Where a top-down model asked to look next.
    """

    points: np.ndarray | None = None
    confidence: np.ndarray | None = None
    next_crop: Crop | None = None

    @property
    def active(self) -> bool:
        return self.points is not None

    @property
    def previous(self) -> tuple[np.ndarray, np.ndarray] | None:
        if self.points is None or self.confidence is None:
            return None
        return self.points, self.confidence

    def update(self, found: Detection | None) -> None:
        """Follow ``found`` (None: the performer was lost in this frame)."""
        if found is None:
            self.points = self.confidence = self.next_crop = None
        else:
            self.points, self.confidence, self.next_crop = (
                found.points, found.confidence, found.next_crop,
            )
