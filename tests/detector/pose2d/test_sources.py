"""Camera frames from videos and image folders; corrupt input is named."""

from __future__ import annotations

import shutil
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from fvvgraph.detector.pose2d import discover_sources, open_source
from fvvgraph.errors import InputError

av = pytest.importorskip("av")


def test_image_folder_in_frame_order(tmp_path: Path, write_png: Callable[..., None]) -> None:
    folder = tmp_path / "cam07"
    folder.mkdir()
    for n in (10, 2, 1):  # written out of order; "img_10" sorts before "img_2" by name
        write_png(folder / f"img_{n}.png", np.full((6, 8, 3), n, dtype=np.uint8))
    (folder / "notes.txt").write_text("not an image")
    src = open_source(folder)
    assert (src.name, src.kind, src.size, src.n_frames) == ("cam07", "images", (8, 6), 3)
    assert [int(f[0, 0, 0]) for f in src.frames()] == [1, 2, 10]
    assert len(list(src.frames(max_frames=2))) == 2


def test_image_of_another_size_is_named(tmp_path: Path, write_png: Callable[..., None]) -> None:
    folder = tmp_path / "cam1"
    folder.mkdir()
    write_png(folder / "f0.png", np.zeros((6, 8, 3), dtype=np.uint8))
    write_png(folder / "f1.png", np.zeros((7, 8, 3), dtype=np.uint8))
    with pytest.raises(InputError, match=r"f1\.png: image is 8x7, but the camera's first"):
        list(open_source(folder).frames())


def test_video_header(pose2sim_videos: Path) -> None:
    src = open_source(pose2sim_videos / "cam01.mp4")
    assert (src.name, src.kind, src.size, src.n_frames, src.fps) == (
        "cam01", "video", (1080, 1920), 100, 60.0)
    first = next(src.frames(1))
    assert first.shape == (1920, 1080, 3) and first.dtype == np.uint8


def test_corrupt_videos_are_named(tmp_path: Path, pose2sim_videos: Path) -> None:
    junk = tmp_path / "cam05.mp4"
    junk.write_bytes(b"\x00" * 4096)
    with pytest.raises(InputError, match=r"cam05\.mp4: not a readable video"):
        open_source(junk)
    # The first half of a real video: its header promises 100 frames that never come.
    data = (pose2sim_videos / "cam03.mp4").read_bytes()
    cut = tmp_path / "cam06.mp4"
    cut.write_bytes(data[: len(data) // 2])
    with pytest.raises(InputError, match=r"cam06\.mp4: "):
        list(open_source(cut).frames())


def test_discover_capture_folders(tmp_path: Path, pose2sim_videos: Path) -> None:
    (tmp_path / "videos").mkdir()
    for name in ("cam01.mp4", "cam02.mp4"):
        shutil.copy(pose2sim_videos / name, tmp_path / "videos" / name)
    assert [s.name for s in discover_sources([tmp_path])] == ["cam01", "cam02"]
    (tmp_path / "videos" / "cam_1.mp4").write_bytes((tmp_path / "videos" / "cam01.mp4")
                                                     .read_bytes())
    with pytest.raises(InputError, match=r"'cam_1' is the same as .*cam01\.mp4's once normalised"):
        discover_sources([tmp_path])
    with pytest.raises(InputError, match="no such video file or image folder"):
        discover_sources([tmp_path / "missing.mp4"])
    with pytest.raises(InputError, match="expected a video"):
        discover_sources([tmp_path / "videos" / "cam01.mp4", Path(__file__)])


def test_prefetch_keeps_order_raises_where_decoding_failed_and_stops_early() -> None:
    from fvvgraph.detector.pose2d import prefetch

    closed: list[bool] = []

    def frames(n: int, fail_at: int | None = None):  # type: ignore[no-untyped-def]
        try:
            for k in range(n):
                if k == fail_at:
                    raise InputError(f"cam.mp4: cannot decode frame {k}")
                yield np.full((2, 2, 3), k, dtype=np.uint8)
        finally:
            closed.append(True)

    assert [int(f[0, 0, 0]) for f in prefetch(frames(7), depth=2)] == list(range(7))
    got = []
    with pytest.raises(InputError, match="cannot decode frame 3"):
        for f in prefetch(frames(7, fail_at=3)):
            got.append(int(f[0, 0, 0]))
    assert got == [0, 1, 2]
    early = prefetch(frames(1000), depth=2)
    assert int(next(early)[0, 0, 0]) == 0
    early.close()  # the decoding thread stops and closes its source
    assert closed == [True, True, True]
