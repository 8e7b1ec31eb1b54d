"""Offscreen playback: cut and blend seen in the pixels, MP4 and PNG previews, determinism."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from _figures import FPS, read_video, tiny_graph

from fvvgraph.errors import InputError
from fvvgraph.player.offscreen import render_frames, write_mp4, write_preview
from fvvgraph.player.renderer import Renderer
from fvvgraph.player.scene import Scene
from fvvgraph.player.session import Player, make_player
from fvvgraph.skeleton import BODY_25

SIZE = (240, 180)
WRISTS = [BODY_25.index("LWrist"), BODY_25.index("RWrist")]


def _cut_player(transition: str) -> Player:
    graph, clips = tiny_graph()
    player = make_player(graph, clips, start="walk_01:11-41", random=False, goals=["cheer"],
                         transition=transition, hud=False)
    for _ in range(300):
        player.update(1.0 / FPS)
        if player.playback.current.state.clip == "cheer_01":
            return player
    raise AssertionError("the walk never cut to cheer_01")


def _mask(renderer: Renderer, scene: Scene) -> np.ndarray:
    empty = Scene(np.full_like(scene.joints, np.nan), scene.layout, scene.camera,
                  grid_origin=scene.grid_origin)
    diff = np.abs(renderer.render(scene).astype(int) - renderer.render(empty).astype(int))
    return diff.max(axis=2) > 24


def _drawn_at(mask: np.ndarray, uv: np.ndarray, radius: int = 2) -> list[bool]:
    out = []
    for x, y in np.round(uv).astype(int):
        out.append(bool(mask[max(y - radius, 0):y + radius + 1,
                             max(x - radius, 0):x + radius + 1].any()))
    return out


def test_after_a_cut_the_pixels_show_the_target_pose(renderer: Renderer) -> None:
    player = _cut_player("cut")
    scene = player.scene()
    state = player.playback.current.state
    mask = _mask(renderer, scene)
    target = scene.camera.project(state.positions_world[WRISTS], SIZE)  # hands up
    source = scene.camera.project(state.blend_positions_world[WRISTS], SIZE)  # hands down
    assert np.linalg.norm(target - source, axis=1).min() > 15  # far enough apart to tell
    assert _drawn_at(mask, target) == [True, True]
    assert _drawn_at(mask, source, radius=1) == [False, False]


def test_a_blend_frame_is_drawn_between_the_poses(renderer: Renderer) -> None:
    player = _cut_player("blend")
    scene = player.scene()
    state = player.playback.current.state
    mask = _mask(renderer, scene)
    cam = scene.camera
    target = cam.project(state.positions_world[WRISTS], SIZE)
    source = cam.project(state.blend_positions_world[WRISTS], SIZE)
    mixed = cam.project(player.playback.current.positions[WRISTS], SIZE)
    assert _drawn_at(mask, mixed) == [True, True]
    assert _drawn_at(mask, target, radius=1) == [False, False]
    assert _drawn_at(mask, source, radius=1) == [False, False]
    # on screen too the blended hands sit between the hands of the two poses
    lo, hi = np.minimum(target[:, 1], source[:, 1]), np.maximum(target[:, 1], source[:, 1])
    assert ((mixed[:, 1] > lo + 3) & (mixed[:, 1] < hi - 3)).all()


def test_same_seed_renders_the_same_frames(gl_context: object) -> None:
    graph, clips = tiny_graph()
    runs = [np.stack(list(render_frames(make_player(graph, clips, rng=11, transition="blend"),
                                        45, size=(96, 64), ctx=gl_context)))  # type: ignore[arg-type]
            for _ in range(2)]
    assert runs[0].shape == (45, 64, 96, 3)
    assert np.array_equal(runs[0], runs[1])
    assert not np.array_equal(runs[0][0], runs[0][-1])  # it moved


def test_mp4_has_the_frames_and_size_asked_for(tmp_path: Path, gl_context: object) -> None:
    graph, clips = tiny_graph()
    out = write_preview(make_player(graph, clips, rng=2), tmp_path / "preview.mp4", frames=24,
                        size=(160, 120), ctx=gl_context)  # type: ignore[arg-type]
    frames, size, fps = read_video(out)
    assert (frames, size) == (24, (160, 120))
    assert fps == pytest.approx(FPS)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["preview.mp4"]  # no temporary left


def test_png_is_the_last_frame(tmp_path: Path, gl_context: object) -> None:
    from PIL import Image

    graph, clips = tiny_graph()
    out = write_preview(make_player(graph, clips, rng=4), tmp_path / "still.png", frames=10,
                        size=(120, 90), ctx=gl_context)  # type: ignore[arg-type]
    still = np.asarray(Image.open(out).convert("RGB"))
    frames = list(render_frames(make_player(graph, clips, rng=4), 10, size=(120, 90),
                                ctx=gl_context))  # type: ignore[arg-type]
    assert np.array_equal(still, frames[-1])


@pytest.mark.parametrize(("name", "size", "match"), [
    ("preview.gif", (64, 48), "'.mp4', '.png'"),
    ("preview.mp4", (65, 48), "even width and height")], ids=["suffix", "odd-size"])
def test_bad_previews_are_refused_before_rendering(tmp_path: Path, name: str,
                                                   size: tuple[int, int], match: str) -> None:
    graph, clips = tiny_graph()
    with pytest.raises(InputError, match=match):
        write_preview(make_player(graph, clips), tmp_path / name, frames=3, size=size)
    assert list(tmp_path.iterdir()) == []


def test_a_failing_video_leaves_nothing_behind(tmp_path: Path) -> None:
    def frames() -> Iterator[np.ndarray]:
        yield np.zeros((32, 32, 3), dtype=np.uint8)
        yield np.zeros((16, 16, 3), dtype=np.uint8)

    with pytest.raises(InputError, match="frame 1 is 16x16"):
        write_mp4(tmp_path / "broken.mp4", frames(), 30.0)
    assert list(tmp_path.iterdir()) == []
