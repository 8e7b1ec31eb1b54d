"""Which path a match-point run takes: the engine, or the direct path for small work.

:func:`find_match_points_fast` is the engine's entry point for users (the command line, the
demo). With the C kernels installed the engine takes every run; without them (numpy's kernels:
:mod:`fvvgraph._compiled`) small work takes the direct path, whose one matrix product is faster
there than the engine's tiles, and the engine's numpy path takes the rest (its memory stays
bounded by the tiles). Both give the same match points (see
:mod:`fvvgraph.detector.matching.decision`).
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Sequence
from typing import Any

from fvvgraph import _compiled
from fvvgraph.clip import Clip
from fvvgraph.detector.matching.matchpoints import Threshold, find_match_points, n_frame_pairs
from fvvgraph.detector.presets import Preset
from fvvgraph.io.matchfile import MatchSet

__all__ = ["DIRECT_PAIRS", "find_match_points_fast"]

log = logging.getLogger(__name__)

#: Frame pairs up to which ``kernel="auto"`` takes the direct path on numpy's kernels.
DIRECT_PAIRS = 4_000_000


def find_match_points_fast(
    clips: Sequence[Clip],
    preset: str | Preset = "paper",
    *,
    window: int | None = None,
    threshold: str | float | Threshold | None = None,
    progress: Callable[[int], None] | None = None,
    workers: int = 2,
    kernel: str = "auto",
    scheduler: Any = None,
) -> MatchSet:
    """The match points of :func:`~fvvgraph.detector.matching.matchpoints.find_match_points`, fast.

    Parameters
    ----------
    clips, preset, window, threshold
        As for :func:`~fvvgraph.detector.matching.matchpoints.find_match_points`.
    progress : callable, optional
        Called with frame pairs covered (``n_frame_pairs(clips)`` in all).
    workers : int
        Threads scoring tiles (default 2: this machine's cores).
    kernel : {'auto', 'c', 'numpy'}
        ``'auto'``: the C kernels if installed; else the engine's numpy path, or below
        :data:`DIRECT_PAIRS` frame pairs the direct path
        (:func:`~fvvgraph.detector.matching.matchpoints.find_match_points`).
    scheduler : str or distributed.Client, optional
        A Dask scheduler address (``tcp://host:port``) or client: tiles run on its workers.

    Returns
    -------
    MatchSet
        Equal to the direct path's (see the module docstring for score tolerances).
    """
    if scheduler is None and kernel == "auto" and n_frame_pairs(clips) <= DIRECT_PAIRS \
            and _compiled.extension() is None:
        log.info("%d frame pairs: the direct path", n_frame_pairs(clips))
        return find_match_points(clips, preset, window=window, threshold=threshold,
                                 progress=progress)
    from fvvgraph.detector.matching.engine import search

    runner = None
    if scheduler is not None:
        from fvvgraph.detector.matching.engine.distributed import dask_runner

        runner = dask_runner(scheduler)
    return search.run_engine(clips, preset, window=window, threshold=threshold, progress=progress,
                      workers=workers, kernel=kernel, runner=runner).matchset
