"""A Dask client for the stages that can run on a cluster (the match engine, 2D pose)."""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from typing import Any

from fvvgraph.errors import InputError

__all__ = ["dask_client", "distributed_module"]


def distributed_module() -> Any:
    """``dask.distributed``, or an :class:`InputError` saying which extra to install."""
    try:
        import distributed
    except ImportError as exc:  # pragma: no cover - the extra is installed in the dev env
        raise InputError("--scheduler needs Dask: pip install 'fvvgraph[scale]'") from exc
    return distributed


@contextlib.contextmanager
def dask_client(scheduler: Any) -> Iterator[Any]:
    """A client of ``scheduler``: an address (``tcp://host:port``; connected here and closed
    on exit, an unreachable one raising :class:`InputError`) or a client (left open)."""
    distributed = distributed_module()
    if not isinstance(scheduler, str):
        yield scheduler
        return
    try:
        client = distributed.Client(scheduler, timeout="10s")
    except (OSError, TimeoutError, ValueError) as exc:
        raise InputError(f"scheduler {scheduler!r}: cannot connect ({exc})") from exc
    try:
        yield client
    finally:
        client.close()
