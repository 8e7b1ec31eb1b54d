"""Denormals flushed inside model calls only: the caller's own arithmetic stays IEEE."""

from __future__ import annotations

import platform
import threading

import numpy as np
import pytest

from fvvgraph.detector.pose2d.denormals import denormals_flushed, flush_supported

X86 = platform.machine().lower() in ("x86_64", "amd64")
TINY = np.float32(1e-39)  # below float32's smallest normal, 1.18e-38


def _ieee() -> bool:
    """Whether this thread computes with IEEE denormals (else they are flushed to zero)."""
    return bool((np.array([TINY]) * np.float32(1.0))[0] != 0)


@pytest.mark.skipif(not X86, reason="the SSE control register exists on x86-64 only")
def test_flushed_inside_the_block_only_and_on_this_thread_only() -> None:
    assert flush_supported()
    assert _ieee()
    seen: dict[str, bool] = {}
    inside = threading.Event()

    def running_beside() -> None:
        inside.wait()
        seen["beside"] = _ieee()

    other = threading.Thread(target=running_beside)
    other.start()
    with denormals_flushed():
        assert not _ieee()
        with denormals_flushed():  # nested: the inner block restores the flushed state
            assert not _ieee()
        assert not _ieee()
        inside.set()
        other.join()
    assert _ieee()
    assert seen["beside"]  # a thread running meanwhile kept IEEE arithmetic
    with denormals_flushed(enabled=False):
        assert _ieee()


def test_running_a_model_leaves_the_caller_ieee() -> None:
    pytest.importorskip("onnxruntime")
    from fvvgraph.detector.pose2d import bundled_model, open_session

    session = open_session(bundled_model("tfpose_mobilenet_thin"), threads=2)
    assert session.flush_denormals == flush_supported()
    assert _ieee()
    shape = session.inputs[0].shape
    x = np.zeros((1, *shape[1:]), dtype=np.float32)  # type: ignore[misc]
    session.run(x)
    assert _ieee()
    seen: dict[str, bool] = {}
    later = threading.Thread(target=lambda: seen.setdefault("later", _ieee()))
    later.start()
    later.join()
    assert seen["later"]


def test_flushing_changes_the_speed_not_the_keypoints(videos) -> None:  # type: ignore[no-untyped-def]
    """The denormals the model meets on real frames are far below the values they are added to:
    flushed or IEEE, on one thread or two, the keypoints of the trial are the same bits."""
    pytest.importorskip("onnxruntime")
    from fvvgraph.detector.pose2d import estimate_keypoints

    flushed = estimate_keypoints(videos, max_frames=3, threads=1)
    for other in (estimate_keypoints(videos, max_frames=3, threads=2, flush_denormals=False),
                  estimate_keypoints(videos, max_frames=3, threads=2, lanes=1)):
        for a, b in zip(flushed, other, strict=True):
            assert np.array_equal(a.points, b.points, equal_nan=True)
            assert np.array_equal(a.confidence, b.confidence)
