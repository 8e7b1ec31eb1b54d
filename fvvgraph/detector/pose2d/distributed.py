"""Cameras on a Dask cluster: the same estimator, one camera group per task, the same bytes.

A camera's keypoints depend only on its own frames (its own track; every sample of a batch gets
what it would get alone), so cameras are independent tasks. Each worker process opens its own
onnxruntime session once, on its first task, and keeps it for the tasks after (a session is
neither shared between processes nor shipped over the network). Workers read the videos from
the path they are given, so the videos must be reachable at the same path on every worker (a
shared file system); keypoints come back to the client, which writes each camera as its task
finishes (:func:`~fvvgraph.detector.pose2d.capture.estimate_capture`). Pass a scheduler
address (``tcp://host:8786``) or an existing ``distributed.Client``.
"""

from __future__ import annotations

import threading
from collections.abc import Iterator, Sequence
from typing import Any

from fvvgraph._dask import dask_client, distributed_module
from fvvgraph.detector.pose2d.run import (
    CameraKeypoints,
    PoseEstimator,
    PoseSettings,
    iter_keypoints,
)
from fvvgraph.detector.pose2d.sources import FrameSource
from fvvgraph.errors import InputError

__all__ = ["dask_cameras"]

_LOCK = threading.Lock()
_ESTIMATORS: dict[PoseSettings, PoseEstimator] = {}


def _estimator(settings: PoseSettings) -> PoseEstimator:
    """This worker process's estimator for ``settings``, opened on first use."""
    with _LOCK:
        est = _ESTIMATORS.get(settings)
        if est is None:
            est = _ESTIMATORS[settings] = PoseEstimator(settings=settings)
        return est


def _run_group(settings: PoseSettings, cameras: Sequence[FrameSource],
               max_frames: int | None) -> tuple[list[CameraKeypoints], dict[str, Any]]:
    est = _estimator(settings)
    with _LOCK:  # one estimator per process; Dask may run tasks on several threads
        found = list(iter_keypoints(cameras, est, group=len(cameras), max_frames=max_frames))
    return found, est.describe()


def dask_cameras(
    scheduler: Any,
    cameras: Sequence[FrameSource],
    settings: PoseSettings,
    *,
    group: int = 1,
    max_frames: int | None = None,
    seen: dict[str, Any] | None = None,
) -> Iterator[CameraKeypoints]:
    """Estimate ``cameras`` as Dask tasks of ``group`` cameras; yield each camera as it finishes.

    Parameters
    ----------
    scheduler : str or distributed.Client
        An address string (a client is opened and closed around the run) or a client (left open).
    cameras : sequence of FrameSource
    settings : PoseSettings
    group : int
        Cameras per task (their crops batched on the worker).
    max_frames : int, optional
    seen : dict, optional
        Filled with what the workers ran (adapter, bootstrap, providers).

    Raises
    ------
    InputError
        Dask is not installed, the scheduler cannot be reached, or a worker raised one (a bad
        video or model: the message names it).
    """
    distributed = distributed_module()
    if group < 1:
        raise InputError(f"group must be at least 1, got {group}")
    with dask_client(scheduler) as client:
        futures = [
            client.submit(_run_group, settings, list(cameras[k:k + group]), max_frames,
                          pure=False, key=f"pose2d-{cameras[k].name}-{k}")
            for k in range(0, len(cameras), group)
        ]
        providers: set[tuple[str, ...]] = set()
        for future in distributed.as_completed(futures):
            found, info = future.result()
            future.release()
            providers.add(tuple(info["providers"]))
            if seen is not None:
                seen.update(info)
            yield from found
        if seen is not None and len(providers) > 1:
            seen["providers"] = sorted({p for ps in providers for p in ps})

