"""Root transforms and walks played into world positions."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from fvvgraph.errors import InputError
from fvvgraph.graph.build import build_graph_arrays
from fvvgraph.graph.frames import blend_weights, walk_frames
from fvvgraph.graph.model import ClipInfo
from fvvgraph.graph.prune import prune_graph
from fvvgraph.graph.roots import IDENTITY, RootTransform
from fvvgraph.graph.walk import Walk

finite = st.floats(-10, 10, allow_nan=False)


@settings(max_examples=60, deadline=None)
@given(a=st.tuples(finite, finite, finite), b=st.tuples(finite, finite, finite),
       p=st.tuples(finite, finite, finite))
def test_compose_and_inverse(a: tuple, b: tuple, p: tuple) -> None:
    ta, tb = RootTransform(*a), RootTransform(*b)
    point = np.array(p)
    assert_allclose(ta.compose(tb).apply(point), ta.apply(tb.apply(point)), atol=1e-9)
    assert_allclose(ta.compose(ta.inverse()).apply(point), point, atol=1e-9)
    assert_allclose(ta.matrix() @ np.append(point, 1.0), np.append(ta.apply(point), 1.0),
                    atol=1e-9)


def test_yaw_follows_the_conventions() -> None:
    # a quarter turn takes +X towards -Z (conventions.py)
    assert_allclose(RootTransform(np.pi / 2).apply([1.0, 0.0, 0.0]), [0.0, 0.0, -1.0], atol=1e-12)


def _two_walkers(make_walking_clip):
    """b is a copy of a's motion captured elsewhere: T(b[j]) = a[i] exactly for i = j + 20."""
    yaw, off = 0.7, (2.0, -1.0)
    a = make_walking_clip("a", 60, labels=("walk",))
    b_local = make_walking_clip("b", 60, phase=20.0, labels=("walk",))
    # place b in the world with W = T⁻¹, so that T carries it back onto a
    t = RootTransform(yaw, *off)
    b = b_local.with_(positions=t.inverse().apply(b_local.positions))
    # b[j] = T⁻¹(a-motion at j + 20) minus the root advance... a at i == b_local at i - 20
    clips = [ClipInfo("a", 60, 30.0, ("walk",), joints=4), ClipInfo("b", 60, 30.0, ("walk",),
                                                                       joints=4)]
    g = build_graph_arrays(clips, [0, 0], [30, 50], [1, 1], [10, 30], [0.01, 0.01], [yaw, yaw],
                           [off[0], off[0]], [off[1], off[1]])
    return g, {"a": a, "b": b}


def test_transition_continues_where_the_source_left_off(make_walking_clip) -> None:
    g, clips = _two_walkers(make_walking_clip)
    walk = Walk(("a:0-31", "b:11-31"))
    frames = walk_frames(g, walk, clips)
    assert len(frames) == 31 + 20
    assert list(frames.frame[29:33]) == [29, 30, 11, 12]
    # after the cut the character is exactly where a's own next frame would have been
    assert_allclose(frames.positions[31], clips["a"].positions[31], atol=1e-9)
    assert_allclose(frames.positions[31:], clips["a"].positions[31:51], atol=1e-9)
    assert_allclose(frames.transform[40], (0.7, 2.0, -1.0))
    # blend window (0.3 s): the outgoing clip's frames 31.. at weights 9/10 … 1/10
    assert_allclose(frames.blend_weight[31:40], blend_weights(9))
    assert frames.blend_weight[40] == 0 and np.isnan(frames.blend_positions[40]).all()
    assert_allclose(frames.blend_positions[31:40], clips["a"].positions[31:40], atol=1e-9)
    assert_allclose(frames.blended(), frames.positions, atol=1e-9)  # identical motion


def test_start_transform_and_clip_checks(make_walking_clip) -> None:
    g, clips = _two_walkers(make_walking_clip)
    start = RootTransform(1.0, 3.0, 4.0)
    frames = walk_frames(g, Walk(("a:0-31",)), clips, start=start)
    assert_allclose(frames.positions, start.apply(clips["a"].positions[:31]))
    with pytest.raises(InputError, match="clip 'b' is used by the graph but was not given"):
        walk_frames(g, Walk(("a:0-31", "b:11-31")), {"a": clips["a"]})
    short = clips["a"].slice(0, 50, name="a")
    with pytest.raises(InputError, match="clip 'a': has 50 frames but the graph says 60"):
        walk_frames(g, Walk(("a:0-31",)), {"a": short})


def test_identity_walk_of_one_clip(make_walking_clip) -> None:
    clip = make_walking_clip("w_01", 40, labels=("walk",))
    g = prune_graph(build_graph_arrays([ClipInfo("w_01", 40, 30.0, ("walk",))], [0], [5], [0],
                                       [35], [0.0], [0.0], [0.0], [0.0]))
    walk = Walk(tuple(g.nx.nodes))
    frames = walk_frames(g, walk, [clip], start=IDENTITY)
    assert_allclose(frames.positions, clip.positions[frames.frame])
