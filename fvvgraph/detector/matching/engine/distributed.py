"""The engine's tiles on a Dask cluster: same tiles, same function, same merge, same result.

Tiles are independent, so scaling out only changes who runs them: the tile function (with the
pairs' features) is scattered once to every worker, tiles go out in batches, and results come
back in plan order to be merged exactly as the local thread pool's are. Pass a scheduler
address (``tcp://host:8786``) or an existing ``distributed.Client``.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from typing import Any

from fvvgraph._dask import dask_client, distributed_module

__all__ = ["BATCH", "dask_runner"]

#: Tiles per Dask task: enough work (~0.2 s) to hide the scheduler's per-task overhead.
BATCH = 16


def _run_batch(fn: Callable[[Any], Any], tiles: Sequence[Any]) -> list[Any]:
    return [fn(tile) for tile in tiles]


def dask_runner(scheduler: Any, *, batch: int = BATCH) -> Callable[..., Iterator[Any]]:
    """A ``runner`` for :func:`~fvvgraph.detector.matching.engine.search.run_engine` that uses Dask.

    ``scheduler`` is an address string (a client is opened and closed around each run) or a
    ``distributed.Client`` (left open). An unreachable address raises :class:`InputError`.
    """
    distributed_module()  # fail now, not at the first tile, without Dask

    def run(fn: Callable[[Any], Any], tiles: Sequence[Any]) -> Iterator[Any]:
        with dask_client(scheduler) as client:
            [remote] = client.scatter([fn], broadcast=True)
            futures = [client.submit(_run_batch, remote, list(tiles[k:k + batch]), pure=False)
                       for k in range(0, len(tiles), batch)]
            for future in futures:
                yield from future.result()
                future.release()

    return run
