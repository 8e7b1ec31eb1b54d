"""Fixtures of the 2D pose front end: estimators for the bundled models, a few real frames."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from fvvgraph.detector.pose2d import CameraKeypoints, PoseEstimator, estimate_keypoints

#: Frames per camera the real-data tests run on (the models are slow on this CPU).
FRAMES = 3
MODELS = ("tfpose_mobilenet_thin", "pose_landmark_full")


@pytest.fixture(scope="session")
def write_png() -> Callable[[Path, np.ndarray], None]:
    """A function writing an ``(H, W, 3) uint8`` RGB image as PNG (with PyAV)."""
    av = pytest.importorskip("av")

    def write(path: Path, image: np.ndarray) -> None:
        with av.open(str(path), "w", format="image2") as out:
            stream = out.add_stream("png")
            stream.width, stream.height = image.shape[1], image.shape[0]
            stream.pix_fmt = "rgb24"
            for packet in stream.encode(av.VideoFrame.from_ndarray(image, format="rgb24")):
                out.mux(packet)
            for packet in stream.encode():
                out.mux(packet)

    return write


@pytest.fixture(scope="session")
def estimators() -> dict[str, PoseEstimator]:
    return {name: PoseEstimator(name, threads=2) for name in MODELS}


@pytest.fixture(scope="session")
def videos(pose2sim_videos: Path) -> list[Path]:
    return [pose2sim_videos / f"cam0{c}.mp4" for c in range(1, 5)]


@pytest.fixture(scope="session")
def estimates(estimators: dict[str, PoseEstimator],
              videos: list[Path]) -> dict[str, list[CameraKeypoints]]:
    """The first frames of the four balancing-trial videos, per bundled model."""
    return {name: estimate_keypoints(videos, estimator=est, max_frames=FRAMES)
            for name, est in estimators.items()}


@pytest.fixture(scope="session")
def first_frames(videos: list[Path]) -> list[np.ndarray]:
    """Frame 0 of each video, ``(H, W, 3) uint8`` RGB."""
    from fvvgraph.detector.pose2d import open_source

    return [next(open_source(v).frames(1)) for v in videos]
