"""Camera frames from videos (PyAV) or image folders, one source per camera.

A camera is named after its video's stem (``cam01.mp4`` → ``cam01``) or its image folder
(``images/cam01/``). PyAV is imported inside functions only.
"""

from __future__ import annotations

import os
import queue
import re
import threading
from collections.abc import Generator, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np

from fvvgraph.conventions import normalise_camera_name
from fvvgraph.errors import InputError, input_error

__all__ = [
    "IMAGE_SUFFIXES",
    "VIDEO_SUFFIXES",
    "FrameSource",
    "discover_sources",
    "open_source",
    "prefetch",
]

VIDEO_SUFFIXES = (".mp4", ".mov", ".avi", ".mkv", ".m4v", ".webm", ".mpg", ".mpeg", ".ts")
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".webp")


def _frame_key(path: Path) -> tuple[int, str]:
    """Order images by their frame number (the last run of digits), then by name."""
    digits = re.findall(r"\d+", path.stem)
    return (int(digits[-1]) if digits else -1, path.name)


def _av_errors() -> tuple[type[BaseException], ...]:
    import av

    return (av.FFmpegError, OSError, ValueError)


@dataclass(frozen=True)
class FrameSource:
    """The frames of one camera.

    Parameters
    ----------
    name : str
        Camera name (video stem or image folder name).
    path : Path
        The video file or the image folder.
    kind : {'video', 'images'}
    size : (width, height) int, pixels
    n_frames : int or None
        Number of frames if the container states it.
    fps : float or None
        Frame rate if the container states it (image folders: None).
    files : tuple of Path
        The image files in frame order (image folders only).
    """

    name: str
    path: Path
    kind: Literal["video", "images"]
    size: tuple[int, int]
    n_frames: int | None
    fps: float | None = None
    files: tuple[Path, ...] = ()

    def frames(self, max_frames: int | None = None) -> Iterator[np.ndarray]:
        """Yield frames as ``(H, W, 3) uint8`` RGB arrays, in order.

        Raises
        ------
        InputError
            A frame cannot be decoded, a frame's size differs, or a video stops before the
            number of frames its header states (a truncated or corrupt file); the message names
            the file and the frame.
        """
        if self.kind == "images":
            yield from self._images(max_frames)
        else:
            yield from self._video(max_frames)

    def _images(self, max_frames: int | None) -> Iterator[np.ndarray]:
        for n, path in enumerate(self.files):
            if max_frames is not None and n >= max_frames:
                return
            image = _read_image(path)
            if (image.shape[1], image.shape[0]) != self.size:
                raise input_error(
                    path, f"image is {image.shape[1]}x{image.shape[0]}, but the camera's first "
                    f"image is {self.size[0]}x{self.size[1]}",
                )
            yield image

    def _video(self, max_frames: int | None) -> Iterator[np.ndarray]:
        import av

        errors = _av_errors()
        n = 0
        try:
            with av.open(str(self.path)) as container:
                stream = container.streams.video[0]
                stream.thread_type = "AUTO"  # frame threads: decoding is a fifth of the work
                for frame in container.decode(stream):
                    if max_frames is not None and n >= max_frames:
                        return
                    yield frame.to_ndarray(format="rgb24")
                    n += 1
        except errors as exc:
            raise input_error(self.path, f"cannot decode frame {n} ({exc})") from exc
        if self.n_frames and n < self.n_frames and (max_frames is None or n < max_frames):
            raise input_error(
                self.path, f"video ended after {n} of the {self.n_frames} frames its header "
                "states (truncated or corrupt)",
            )


def _read_image(path: Path) -> np.ndarray:
    import av

    errors: tuple[type[BaseException], ...] = (StopIteration, *_av_errors())
    try:
        with av.open(str(path)) as container:
            frame = next(container.decode(video=0))
            return frame.to_ndarray(format="rgb24")
    except errors as exc:
        raise input_error(path, f"cannot read as an image ({exc})") from exc


def _open_video(path: Path, name: str) -> FrameSource:
    import av

    try:
        with av.open(str(path)) as container:
            if not container.streams.video:
                raise input_error(path, "holds no video stream")
            stream = container.streams.video[0]
            size = (int(stream.codec_context.width), int(stream.codec_context.height))
            n_frames = int(stream.frames) or None
            fps = float(stream.average_rate) if stream.average_rate else None
    except InputError:
        raise
    except _av_errors() as exc:
        raise input_error(path, f"not a readable video ({exc})") from exc
    if size[0] <= 0 or size[1] <= 0:
        raise input_error(path, f"video stream has no frame size (got {size[0]}x{size[1]})")
    return FrameSource(name, path, "video", size, n_frames, fps)


def _open_images(folder: Path, name: str) -> FrameSource:
    files = sorted(
        (p for p in folder.iterdir() if p.is_file() and p.suffix.lower() in IMAGE_SUFFIXES),
        key=_frame_key,
    )
    if not files:
        raise input_error(folder, f"no images ({', '.join(IMAGE_SUFFIXES)}) in this folder")
    first = _read_image(files[0])
    return FrameSource(name, folder, "images", (first.shape[1], first.shape[0]), len(files),
                       None, tuple(files))


def open_source(path: str | os.PathLike[str], name: str | None = None) -> FrameSource:
    """One camera from a video file or a folder of images (named after the file or folder)."""
    p = Path(path)
    if not p.exists():
        raise input_error(p, "no such video file or image folder")
    if p.is_dir():
        return _open_images(p, name or p.name)
    if p.suffix.lower() not in VIDEO_SUFFIXES:
        raise input_error(p, f"expected a video ({', '.join(VIDEO_SUFFIXES)}) or an image folder")
    return _open_video(p, name or p.stem)


def _expand(path: Path) -> list[Path]:
    """A path given on the command line → the camera paths it stands for."""
    if not path.is_dir():
        return [path]
    for sub in ("videos", "images"):
        if (path / sub).is_dir():
            return _expand(path / sub)
    entries = sorted(path.iterdir())
    if any(p.is_file() and p.suffix.lower() in IMAGE_SUFFIXES for p in entries):
        return [path]  # the folder itself is one camera's images
    videos = [p for p in entries if p.is_file() and p.suffix.lower() in VIDEO_SUFFIXES]
    folders = [p for p in entries if p.is_dir() and not p.name.startswith(".")]
    if videos or folders:
        return videos + folders
    return [path]


def discover_sources(
    paths: Sequence[str | os.PathLike[str] | FrameSource],
) -> list[FrameSource]:
    """The cameras named by ``paths``: videos, image folders, or folders holding several of them.

    A :class:`FrameSource` is passed through as it is. A folder holding ``videos/`` or
    ``images/`` (a capture folder), video files, or one image folder per camera stands for all
    of them. Cameras whose names are the same once normalised
    (:func:`~fvvgraph.conventions.normalise_camera_name`) are refused.
    """
    if not paths:
        raise InputError("no videos or image folders given")
    sources = [
        src
        for given in paths
        for src in ([given] if isinstance(given, FrameSource)
                    else [open_source(p) for p in _expand(Path(given))])
    ]
    seen: dict[str, FrameSource] = {}
    for src in sources:
        key = normalise_camera_name(src.name)
        if key in seen:
            raise InputError(
                f"{src.path}: camera name '{src.name}' is the same as {seen[key].path}'s once "
                "normalised; rename one"
            )
        seen[key] = src
    return sources


_END = object()


def prefetch(frames: Iterator[np.ndarray], depth: int = 3) -> Generator[np.ndarray, None, None]:
    """Run ``frames`` (a decoding iterator) ahead in a thread of its own, ``depth`` frames deep.

    Video decoding (FFmpeg, which releases the GIL) then overlaps the model instead of waiting
    for it. An error raised while decoding is raised here, at the frame it happened; closing this
    generator early stops the thread and closes ``frames``.
    """
    out: queue.Queue[object] = queue.Queue(maxsize=max(1, depth))
    stop = threading.Event()

    def put(item: object) -> bool:
        while not stop.is_set():
            try:
                out.put(item, timeout=0.1)
                return True
            except queue.Full:
                continue
        return False

    def work() -> None:
        try:
            for frame in frames:
                if not put(frame):
                    break
            else:
                put(_END)
        except BaseException as exc:  # handed to the consumer, raised there
            put(exc)
        finally:
            close = getattr(frames, "close", None)
            if close is not None:
                close()

    thread = threading.Thread(target=work, name="fvvgraph-decode", daemon=True)
    thread.start()
    try:
        while True:
            item = out.get()
            if item is _END:
                return
            if isinstance(item, BaseException):
                raise item
            yield item  # type: ignore[misc]
    finally:
        stop.set()
        thread.join()
