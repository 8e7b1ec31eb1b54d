"""Fixtures of the virtual studio: the real mocap take and the avatar built on it."""

from __future__ import annotations

import pytest


@pytest.fixture(scope="session")
def take(mocap_takes):
    from fvvgraph.io.bvh import read_bvh

    return read_bvh(mocap_takes[0])


@pytest.fixture(scope="session")
def avatar(take):
    from fvvgraph.studio.avatar import build_avatar

    return build_avatar(take.layout, take.positions[0], resolution=10)


@pytest.fixture(scope="session")
def walk(take, avatar):
    """24 walking frames of the real take, scaled and centred on the origin, metres."""
    import numpy as np

    from fvvgraph.studio.skinning import scale_positions

    pos = scale_positions(take.positions[2242:2266], avatar.scale)
    root = pos[:, 0]
    return pos - np.array([root[:, 0].mean(), 0.0, root[:, 2].mean()])
