"""Segments (half-open frame ranges with a label) and the run arithmetic every rule shares."""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

__all__ = ["Segment", "label_runs", "merge_short", "runs", "split_long", "to_segments"]


@dataclass(frozen=True)
class Segment:
    """Frames ``[start, stop)`` of a take and their label."""

    start: int
    stop: int
    label: str

    @property
    def n_frames(self) -> int:
        return self.stop - self.start


def runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """Half-open ``[start, stop)`` runs of True in a 1D bool array."""
    padded = np.concatenate([[False], mask, [False]])
    edges = np.flatnonzero(padded[1:] != padded[:-1])
    return [(int(a), int(b)) for a, b in zip(edges[::2], edges[1::2], strict=True)]


def label_runs(labels: np.ndarray) -> list[tuple[int, int]]:
    """Half-open runs of equal values in a 1D array, covering it."""
    change = np.flatnonzero(labels[1:] != labels[:-1]) + 1
    bounds = np.concatenate([[0], change, [labels.size]])
    return [(int(a), int(b)) for a, b in itertools.pairwise(bounds)]


def to_segments(labels: np.ndarray) -> list[Segment]:
    """The segments of a per-frame label array ``(F,)`` of str."""
    return [Segment(a, b, str(labels[a])) for a, b in label_runs(labels)]


def merge_short(segments: list[Segment], min_frames: int) -> list[Segment]:
    """Join segments shorter than ``min_frames`` to their longer neighbour, shortest first."""
    segs = list(segments)
    while len(segs) > 1:
        k = min(range(len(segs)), key=lambda i: (segs[i].n_frames, i))
        if segs[k].n_frames >= min_frames:
            break
        left = segs[k - 1] if k > 0 else None
        right = segs[k + 1] if k + 1 < len(segs) else None
        if right is None or (left is not None and left.n_frames >= right.n_frames):
            assert left is not None  # one neighbour exists while len(segs) > 1
            segs[k - 1 : k + 1] = [Segment(left.start, segs[k].stop, left.label)]
        else:
            segs[k : k + 2] = [Segment(segs[k].start, right.stop, right.label)]
        # neighbours that now share a label become one segment
        merged: list[Segment] = []
        for s in segs:
            if merged and merged[-1].label == s.label:
                merged[-1] = Segment(merged[-1].start, s.stop, s.label)
            else:
                merged.append(s)
        segs = merged
    return segs


def split_long(segments: list[Segment], max_frames: int) -> list[Segment]:
    """Split segments longer than ``max_frames`` into equal parts."""
    out: list[Segment] = []
    for s in segments:
        parts = -(-s.n_frames // max_frames)
        bounds = np.linspace(s.start, s.stop, parts + 1).round().astype(int)
        out += [Segment(int(a), int(b), s.label) for a, b in itertools.pairwise(bounds)]
    return out
