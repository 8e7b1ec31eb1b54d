"""Which path a match-point run takes: the engine, or the direct path for small work.

:func:`find_match_points_fast` is the engine's entry point for users (the command line, the
demo): it imports the engine (:mod:`~fvvgraph.detector.matching.engine.search`) only when the engine
runs, so that a short clip, which the direct path has done before the compiled kernels would
even be ready, pays for neither. Where the kernels are ready at once (readied in this process,
or built ahead of time on this machine: loaded in milliseconds) the engine takes small work
too: ``fvvgraph detect`` on a 455-frame clip took 0.21 and 0.27 s there against the direct
path's 0.30 and 0.32 s (medians of two benchmark runs).
"""

from __future__ import annotations

import logging
import sys
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from fvvgraph.clip import Clip
from fvvgraph.detector.matching.matchpoints import Threshold, find_match_points, n_frame_pairs
from fvvgraph.detector.presets import Preset
from fvvgraph.io.matchfile import MatchSet

__all__ = ["DIRECT_PAIRS", "find_match_points_fast"]

log = logging.getLogger(__name__)

#: Frame pairs up to which ``kernel="auto"`` takes the direct path in a process whose compiled
#: kernels are not ready yet: it scores ~3.4 M pairs/s, and readying the kernels (importing
#: numba, loading them from its cache) costs ~1.5 s, in which the engine would do the rest.
DIRECT_PAIRS = 4_000_000


def _kernels_ready(clips: Sequence[Clip]) -> bool:
    """Whether the compiled kernels the clips need are ready at once (then the engine is the
    faster): readied in this process, or built ahead of time on this machine."""
    from fvvgraph.detector.matching.engine import _aot
    from fvvgraph.detector.matching.engine.kernel import PART_KERNELS, run_parts

    parts = run_parts(not any(np.isnan(c.positions).any() for c in clips))
    search = sys.modules.get("fvvgraph.detector.matching.engine.search")
    if search is not None and all(part in search._warmed for part in parts):
        return True
    return _aot.built(name for part in parts for name in PART_KERNELS[part])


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
    kernel : {'auto', 'numba', 'numpy'}
        ``'auto'``: the compiled kernel if numba is installed, else the engine's numpy path;
        and below :data:`DIRECT_PAIRS` frame pairs, unless the compiled kernels are ready at
        once (readied in this process, or built ahead of time on this machine), the direct path
        (:func:`~fvvgraph.detector.matching.matchpoints.find_match_points`), which is done by then.
    scheduler : str or distributed.Client, optional
        A Dask scheduler address (``tcp://host:port``) or client: tiles run on its workers.

    Returns
    -------
    MatchSet
        Equal to the direct path's (see the module docstring for score tolerances).
    """
    if scheduler is None and kernel == "auto" and n_frame_pairs(clips) <= DIRECT_PAIRS \
            and not _kernels_ready(clips):
        # Small work: the direct path is done before the compiled kernels would be ready (the
        # same result by construction, see fvvgraph.detector.matching.decision).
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
