"""Offscreen playback: render N frames headless (EGL) to arrays, a PNG still or an MP4.

Each output frame advances the animation by exactly one clip frame (``1 / fps`` of clock time),
so the same graph, clips, seed and options give the same frames on every run and machine speed.
Usable from Python (notebooks) as well as from ``fvvgraph play --offscreen``::

    player = make_player(graph, load_clips(graph), rng=7, goals=["walk", "stop"])
    images = list(render_frames(player, 90, size=(640, 360)))   # 90 x (360, 640, 3) uint8
    write_preview(player, "preview.mp4", frames=300)
"""

from __future__ import annotations

import logging
import os
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from fvvgraph._io import atomic_path
from fvvgraph.errors import InputError
from fvvgraph.player.context import create_context

if TYPE_CHECKING:
    import moderngl

    from fvvgraph.player.session import Player

__all__ = ["PREVIEW_SUFFIXES", "render_frames", "write_mp4", "write_png", "write_preview"]

log = logging.getLogger(__name__)

#: File types :func:`write_preview` writes: every frame as a video, or the last frame as a still.
PREVIEW_SUFFIXES = (".mp4", ".png")


def render_frames(player: Player, frames: int, *, size: tuple[int, int] = (1280, 720),
                  samples: int = 0, ctx: moderngl.Context | None = None,
                  progress: Callable[[int], None] | None = None) -> Iterator[np.ndarray]:
    """Yield ``frames`` images of ``player``: the frame on show, then one clip frame further each.

    Parameters
    ----------
    player : Player
        Advanced as frames are drawn (its clock's speed applies; a paused clock shows one frame).
    frames : int
        Number of images (>= 1).
    size : (width, height) int, pixels
    samples : int
        MSAA samples (0: none).
    ctx : moderngl.Context, optional
        A context to draw with; by default an EGL standalone context made (and released) here.
    progress : callable, optional
        Called with 1 after each frame.

    Yields
    ------
    (H, W, 3) uint8, row 0 at the top.
    """
    if int(frames) != frames or frames < 1:
        raise InputError(f"offscreen: 'frames' must be a positive integer, got {frames!r}")
    own = ctx is None
    context = create_context() if ctx is None else ctx
    try:
        with player.renderer(context, size, samples=samples) as renderer:
            step = 1.0 / player.fps
            for k in range(int(frames)):
                scene = player.scene() if k == 0 else player.update(step)
                yield renderer.render(scene)
                if progress is not None:
                    progress(1)
    finally:
        if own:
            context.release()


def write_png(path: str | os.PathLike[str], image: np.ndarray) -> Path:
    """Write an ``(H, W, 3) uint8`` image as PNG, atomically."""
    from PIL import Image

    arr = _check_image(image)
    with atomic_path(path, suffix=".png") as tmp:
        Image.fromarray(arr, "RGB").save(tmp, format="PNG")
    return Path(path)


def write_mp4(path: str | os.PathLike[str], images: Iterable[np.ndarray], fps: float, *,
              quality: int = 7) -> Path:
    """Encode images (H.264, yuv420p) to an MP4, atomically: nothing is left if encoding fails.

    Parameters
    ----------
    images : iterable of (H, W, 3) uint8
        All the same size, with even width and height (yuv420p needs them).
    fps : float
        Frames per second of the video.
    quality : int
        0 (smallest) … 10 (best), as imageio-ffmpeg's ``quality``.
    """
    import imageio_ffmpeg

    if not fps > 0:
        raise InputError(f"{path}: video 'fps' must be positive, got {fps!r}")
    iterator = iter(images)
    first = _check_image(next(iterator, None), where=str(path))
    height, width = first.shape[:2]
    if width % 2 or height % 2:
        raise InputError(
            f"{path}: MP4 frames must have even width and height, got {width}x{height}")
    count = 0
    with atomic_path(path, suffix=".mp4") as tmp:
        writer = imageio_ffmpeg.write_frames(
            str(tmp), (width, height), fps=float(fps), codec="libx264", quality=quality,
            pix_fmt_out="yuv420p", macro_block_size=1, ffmpeg_log_level="error",
            output_params=["-movflags", "+faststart"])
        writer.send(None)
        try:
            for image in _chain(first, iterator):
                arr = _check_image(image, where=str(path))
                if arr.shape != first.shape:
                    raise InputError(f"{path}: frame {count} is {arr.shape[1]}x{arr.shape[0]}, "
                                     f"the first was {width}x{height}")
                writer.send(np.ascontiguousarray(arr))
                count += 1
        finally:
            writer.close()
    log.info("wrote %d frames to %s", count, path)
    return Path(path)


def _chain(first: np.ndarray, rest: Iterator[np.ndarray]) -> Iterator[np.ndarray]:
    yield first
    yield from rest


def _check_image(image: np.ndarray | None, where: str = "image") -> np.ndarray:
    if image is None:
        raise InputError(f"{where}: no frames to write")
    arr = np.asarray(image)
    if arr.ndim != 3 or arr.shape[2] != 3 or arr.dtype != np.uint8:
        raise InputError(f"{where}: frames must be (H, W, 3) uint8, got {arr.shape} {arr.dtype}")
    return arr


def write_preview(player: Player, path: str | os.PathLike[str], *, frames: int,
                  size: tuple[int, int] = (1280, 720), samples: int = 0,
                  ctx: moderngl.Context | None = None,
                  progress: Callable[[int], None] | None = None) -> Path:
    """Render ``frames`` frames of ``player`` to ``path``: ``.mp4`` (all) or ``.png`` (the last).

    The video plays at the clips' rate; see :func:`render_frames` for the other parameters.
    """
    suffix = Path(path).suffix.lower()
    if suffix not in PREVIEW_SUFFIXES:
        raise InputError(f"{path}: preview must end in one of {list(PREVIEW_SUFFIXES)}, "
                         f"got {suffix or 'no suffix'!r}")
    if suffix == ".mp4" and (size[0] % 2 or size[1] % 2):
        raise InputError(f"{path}: MP4 frames must have even width and height, "
                         f"got {size[0]}x{size[1]}")
    images = render_frames(player, frames, size=size, samples=samples, ctx=ctx, progress=progress)
    if suffix == ".png":
        last = None
        for image in images:
            last = image
        return write_png(path, _check_image(last, where=str(path)))
    return write_mp4(path, images, player.fps)
