"""Cut long mocap takes into labelled clips, by documented rules and by the designer's ranges.

The paper filmed short takes of single actions ("start walking", "walking", "stop walking",
"walk arc"); real sessions are long takes that mix them, and studios shoot more than walking.
:func:`segment_frames` labels every frame of a take with rules a designer can read, each in
seconds, metres per second and body proportions (leg lengths), so it holds at any frame rate
and body size; their thresholds are :class:`SegmentParameters`:

* :mod:`~.locomotion` — **stand**, **start**, **walk**, **stop**, **turn**, by root speed and
  heading;
* :mod:`~.pace` — **run** (walks past Froude number 0.5) and **idle** (stands whose body moves);
* :mod:`~.posture` — **crouch**, **floor**, **getup**, **getdown**, by root and trunk height;
* :mod:`~.flight` — **jump**, a flight phase lifting the root.

Later rules win where they disagree: locomotion, then pace, posture and flight (a jump from a
crouch is a jump; a getup overrides the crouch it passes through). The body rules need legs
(a hip-knee-ankle chain, :mod:`~.body`); without them only the locomotion rules apply.
Segments shorter than ``min_clip_s`` then join their longer neighbour, and segments longer than
``max_clip_s`` are split into equal parts.

:func:`segment_take` cuts the clips, named ``<take>_<label>_<nn>`` (numbered per label in time
order). Ranges of a ``labels.toml`` (:class:`~fvvgraph.labels.LabelRange`) override the rules
where they cover the take; with ``ranges_only`` only they make clips.
"""

from __future__ import annotations

import itertools
import logging
import re
from collections.abc import Sequence

import numpy as np

from fvvgraph.clip import Clip
from fvvgraph.detector.segment.body import BodySignals, body_signals
from fvvgraph.detector.segment.flight import label_jumps
from fvvgraph.detector.segment.locomotion import locomotion_labels, root_motion
from fvvgraph.detector.segment.pace import label_idle, label_running
from fvvgraph.detector.segment.parameters import SegmentParameters
from fvvgraph.detector.segment.posture import label_posture
from fvvgraph.detector.segment.segments import Segment, merge_short, split_long, to_segments
from fvvgraph.errors import input_error
from fvvgraph.labels import LabelRange

__all__ = [
    "BODY_LABELS",
    "SEGMENT_LABELS",
    "WALKING_LABELS",
    "BodySignals",
    "Segment",
    "SegmentParameters",
    "body_signals",
    "frame_labels",
    "root_motion",
    "segment_frames",
    "segment_take",
]

log = logging.getLogger(__name__)

#: The locomotion rules' labels, in the order of a typical take.
WALKING_LABELS = ("stand", "start", "walk", "stop", "turn")
#: The body rules' labels.
BODY_LABELS = ("run", "idle", "crouch", "jump", "floor", "getup", "getdown")
#: Every label :func:`segment_frames` gives.
SEGMENT_LABELS = WALKING_LABELS + BODY_LABELS

_UNSAFE = re.compile(r"[^A-Za-z0-9_.-]+")


def frame_labels(clip: Clip, params: SegmentParameters | None = None) -> np.ndarray:
    """``(F,)`` labels of every frame by the rules (before short segments are merged)."""
    p = params or SegmentParameters()
    speed, turn_rate = root_motion(clip, p)
    labels = locomotion_labels(clip, speed, turn_rate, p)
    body = body_signals(clip, p)
    if body is None:
        log.info("clip '%s': no hip-knee-ankle chain in layout '%s'; only the locomotion rules "
                 "apply", clip.name, clip.layout.name)
        return labels
    label_running(labels, speed, body, clip.fps, p)
    label_idle(labels, body, clip.fps, p)
    label_posture(labels, body, clip.fps, p)
    label_jumps(labels, body, clip.fps, p)
    return labels


def segment_frames(clip: Clip, params: SegmentParameters | None = None) -> list[Segment]:
    """Label every frame of ``clip`` and return the segments, contiguous and covering the clip."""
    p = params or SegmentParameters()
    min_frames = max(1, round(p.min_clip_s * clip.fps))
    segments = merge_short(to_segments(frame_labels(clip, p)), min_frames)
    return split_long(segments, max(1, round(p.max_clip_s * clip.fps)))


def _range_frames(clip: Clip, ranges: Sequence[LabelRange]) -> list[tuple[int, int, LabelRange]]:
    spans = sorted((*r.frames(clip.fps, clip.n_frames), r) for r in ranges)
    for (a0, b0, r0), (a1, _, r1) in itertools.pairwise(spans):
        if a1 < b0:
            raise input_error(r1.where, f"frames [{a1}, …) overlap {r0.where.split(': ')[-1]} "
                              f"[{a0}, {b0}) of take '{clip.name}'; a frame has one range")
    return spans


def _ruled_pieces(clip: Clip, spans: list[tuple[int, int, LabelRange]],
                  params: SegmentParameters) -> list[Segment]:
    """The rules' segments with the ranges' frames cut out; a piece left shorter than
    ``min_clip_s`` joins the longer rule piece it touches (a range never grows)."""
    covered = np.zeros(clip.n_frames, dtype=bool)
    for a, b, _ in spans:
        covered[a:b] = True
    pieces = []
    for seg in segment_frames(clip, params):
        free = np.flatnonzero(~covered[seg.start:seg.stop]) + seg.start
        if free.size == 0:
            continue
        breaks = np.flatnonzero(np.diff(free) > 1)
        firsts = np.concatenate([[0], breaks + 1])
        lasts = np.concatenate([breaks, [free.size - 1]])
        for lo, hi in zip(firsts, lasts, strict=True):
            pieces.append(Segment(int(free[lo]), int(free[hi]) + 1, seg.label))
    min_frames = max(1, round(params.min_clip_s * clip.fps))
    runs: list[list[Segment]] = []  # pieces that touch, between ranges
    for piece in pieces:
        if runs and runs[-1][-1].stop == piece.start:
            runs[-1].append(piece)
        else:
            runs.append([piece])
    return [s for run in runs for s in merge_short(run, min_frames)]


def segment_take(
    clip: Clip,
    params: SegmentParameters | None = None,
    *,
    take: str | None = None,
    ranges: Sequence[LabelRange] = (),
    ranges_only: bool = False,
) -> list[Clip]:
    """Cut ``clip`` into labelled clips (see the module docstring for the rules).

    Parameters
    ----------
    clip : Clip
        The take.
    params : SegmentParameters, optional
    take : str, optional
        The name the clips start with (default: the clip's name).
    ranges : sequence of LabelRange
        The designer's labelled stretches of this take (in seconds or frames): each becomes one
        clip labelled with the range's labels, named after the first; the rules label the rest.
    ranges_only : bool
        Only the ranges make clips; frames no range covers are left out.

    Returns
    -------
    list of Clip
        Named ``<take>_<label>_<nn>`` (the label with characters other than letters, digits,
        ``_ . -`` replaced by ``_``), in time order; rule clips have ``labels=(label,)``.

    Raises
    ------
    InputError
        A range that leaves the take, holds no frame or overlaps another (naming the entry).
    """
    take = take or clip.name
    p = params or SegmentParameters()
    spans = _range_frames(clip, ranges)
    pieces: list[tuple[int, int, tuple[str, ...]]] = [(a, b, r.labels) for a, b, r in spans]
    if not ranges_only:
        pieces += [(s.start, s.stop, (s.label,)) for s in _ruled_pieces(clip, spans, p)]
    pieces.sort()
    counters: dict[str, int] = {}
    clips = []
    for start, stop, labels in pieces:
        stem = _UNSAFE.sub("_", labels[0]).strip("_") or "label"
        counters[stem] = counters.get(stem, 0) + 1
        name = f"{take}_{stem}_{counters[stem]:02d}"
        clips.append(clip.slice(start, stop, name=name, labels=labels))
    return clips
