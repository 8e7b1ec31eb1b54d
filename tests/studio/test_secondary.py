"""The spring-lagged skirt: rigid at the waistband, lagging at the hem, at the body's density."""

from __future__ import annotations

import numpy as np
import pytest

from fvvgraph.errors import InputError
from fvvgraph.studio.secondary import Skirt, skirt_rest_vertices, skirt_vertices
from fvvgraph.studio.skinning import joint_transforms


def _moved(avatar, frames: int, step: np.ndarray, stop_at: int) -> np.ndarray:  # type: ignore[no-untyped-def]
    """The bind pose carried along ``step`` metres a frame, then held still from ``stop_at``."""
    shift = np.minimum(np.arange(frames), stop_at)[:, None, None] * step[None, None, :]
    return avatar.bind_positions[None] + shift


def test_the_skirt_keeps_the_bodys_vertex_density(avatar) -> None:  # type: ignore[no-untyped-def]
    rest, ring = skirt_rest_vertices(avatar)
    assert ring.min() == 0 and ring.max() == Skirt().rings - 1
    assert np.bincount(ring).min() == np.bincount(ring).max()  # every ring as many around
    # hangs from above the hips to the knees
    hips_y = avatar.bind_positions[avatar.layout.index("LeftUpLeg"), 1]
    knee_y = avatar.bind_positions[avatar.layout.index("LeftLeg"), 1]
    assert rest[ring == 0, 1].min() > hips_y
    assert rest[ring == ring.max(), 1].max() == pytest.approx(knee_y, abs=0.02)


def test_a_still_pose_hangs_at_rest_and_the_waistband_is_rigid(avatar) -> None:  # type: ignore[no-untyped-def]
    still = np.repeat(avatar.bind_positions[None], 10, axis=0)
    skirt = skirt_vertices(avatar, still, fps=30.0)
    rest, ring = skirt_rest_vertices(avatar)
    np.testing.assert_allclose(skirt, np.broadcast_to(rest, skirt.shape), atol=1e-12)

    walking = _moved(avatar, 40, np.array([0.04, 0.0, 0.0]), stop_at=20)
    skirt = skirt_vertices(avatar, walking, fps=30.0)
    h = avatar.layout.index("Hips")
    Q = joint_transforms(avatar, walking)[:, h]
    rigid = np.einsum("fab,vb->fva", Q, rest - avatar.bind_positions[h]) + walking[:, h][:, None]
    np.testing.assert_allclose(skirt[:, ring == 0], rigid[:, ring == 0], atol=1e-9)


def test_the_hem_lags_behind_a_start_and_swings_past_a_stop(avatar) -> None:  # type: ignore[no-untyped-def]
    frames, stop = 60, 20
    walking = _moved(avatar, frames, np.array([0.04, 0.0, 0.0]), stop_at=stop)  # 1.2 m/s
    skirt = skirt_vertices(avatar, walking, fps=30.0)
    rest, ring = skirt_rest_vertices(avatar)
    hem = ring == ring.max()
    offset = skirt[:, hem, 0].mean(axis=1) - (rest[hem, 0].mean() + walking[:, 0, 0]
                                               - avatar.bind_positions[0, 0])
    assert offset[10] < -0.01  # behind the body while it walks
    assert offset[stop + 8] > 0.01  # swings on past the stop
    assert abs(offset[-1]) < abs(offset[stop + 8])  # and settles
    # the hem lags more than the ring under the waistband
    near = ring == 1
    offset_near = skirt[:, near, 0].mean(axis=1) - (rest[near, 0].mean() + walking[:, 0, 0]
                                                    - avatar.bind_positions[0, 0])
    assert abs(offset_near[10]) < abs(offset[10])
    again = skirt_vertices(avatar, walking, fps=30.0)
    assert np.array_equal(skirt, again)


def test_bad_skirts_are_named(avatar) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(InputError, match="'rings' must be at least 2"):
        Skirt(rings=1)
    with pytest.raises(InputError, match="'damping' must be >= 0"):
        Skirt(damping=-1.0)
    with pytest.raises(InputError, match="fps must be > 0"):
        skirt_vertices(avatar, avatar.bind_positions[None], fps=0.0)
