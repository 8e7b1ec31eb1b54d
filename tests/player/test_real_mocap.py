"""The player on real motion capture (bvhtools' sample take, 22 joints, BVH names)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from fvvgraph.clip import Clip
from fvvgraph.player.renderer import Renderer
from fvvgraph.player.scene import Scene, make_scene

SIZE = (240, 180)


@pytest.fixture(scope="module")
def walking(mocap_takes: list[Path]) -> Clip:
    from fvvgraph.io.mocap import read_clip_file

    return read_clip_file(mocap_takes[0]).slice(600, 660, name="walking")


def _mask(renderer: Renderer, scene: Scene) -> np.ndarray:
    empty = Scene(np.full_like(scene.joints, np.nan), scene.layout, scene.camera, mode=scene.mode,
                  grid_origin=scene.grid_origin)
    diff = np.abs(renderer.render(scene).astype(int) - renderer.render(empty).astype(int))
    return diff.max(axis=2) > 24


@pytest.mark.parametrize("frame", [0, 30, 59], ids=["f0", "f30", "f59"])
def test_real_poses_are_drawn_where_their_joints_project(renderer: Renderer, walking: Clip,
                                                         frame: int) -> None:
    scene = make_scene(walking.positions[frame], walking.layout)
    mask = _mask(renderer, scene)
    uv = np.round(scene.camera.project(scene.joints, SIZE)).astype(int)
    hits = [mask[max(y - 2, 0):y + 3, max(x - 2, 0):x + 3].any() for x, y in uv]
    assert all(hits)
    proxy = _mask(renderer, make_scene(walking.positions[frame], walking.layout, mode="proxy"))
    assert proxy.sum() > 1.8 * mask.sum()


def test_bvh_sides_are_coloured(renderer: Renderer, walking: Clip) -> None:
    scene = make_scene(walking.positions[0], walking.layout, mode="proxy")
    image = renderer.render(scene).astype(int)
    blue = (image[..., 2] > image[..., 0] + 40).sum()
    orange = (image[..., 0] > image[..., 2] + 40).sum()
    assert blue > 50 and orange > 50
