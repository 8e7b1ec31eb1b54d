"""The two real takes, default preset: the graph a designer gets, measured at the cut."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from fvvgraph.graph import build_graph, graph_quality, matchset_table, random_walk

pytestmark = [pytest.mark.network, pytest.mark.slow]


@pytest.fixture(scope="module")
def designer_graph(mocap_takes: list[Path]):
    from fvvgraph.detector.matching.engine import find_match_points_fast
    from fvvgraph.detector.segment import segment_take
    from fvvgraph.io.mocap import read_clip_file

    clips = [c for p in mocap_takes[:2] for c in segment_take(read_clip_file(p))]
    matches = find_match_points_fast(clips, "default")
    table = {c.name: c for c in clips}
    graph = build_graph(matchset_table(matches), clips=clips, prune="labels")
    return graph, table


def _jumps_by_hand(graph, clips) -> np.ndarray:
    """A[i + 1] against T(B[j + 1]) for every transition, written out independently."""
    out = []
    for u, v, d in graph.nx.edges(data=True):
        if d["kind"] != "transition":
            continue
        a = clips[graph.nx.nodes[u]["clip"]].positions
        b = clips[graph.nx.nodes[v]["clip"]].positions
        nxt = graph.nx.nodes[u]["stop"]
        pa = a[nxt] if nxt < len(a) else 2 * a[-1] - a[-2]
        pb = b[graph.nx.nodes[v]["start"]]
        c, s = np.cos(d["yaw"]), np.sin(d["yaw"])
        moved = np.stack([c * pb[:, 0] + s * pb[:, 2] + d["offset"][0], pb[:, 1],
                          -s * pb[:, 0] + c * pb[:, 2] + d["offset"][1]], axis=1)
        out.append(np.linalg.norm(pa - moved, axis=1).mean() * 1000)
    return np.array(out)


def test_jumps_at_the_cut(designer_graph) -> None:
    graph, clips = designer_graph
    report = graph_quality(graph, clips=clips)
    jumps = _jumps_by_hand(graph, clips)
    assert report.cuts is not None
    np.testing.assert_allclose(np.median(jumps), report.cuts["jump_mm"]["median"], rtol=1e-9)
    assert jumps.max() <= 40 and np.percentile(jumps, 95) <= 30 and np.median(jumps) <= 25


def test_nodes_components_labels(designer_graph) -> None:
    graph, _ = designer_graph
    report = graph_quality(graph)
    assert report.node_frames_min >= 8 and report.nodes <= 1500
    assert report.components == 1 and report.kept >= 0.6
    assert {q.label for q in report.labels} == {"stand", "start", "walk", "turn", "stop"}
    assert all(q.reachable_share == 1.0 for q in report.labels)


def test_random_walk_dwells(designer_graph) -> None:
    graph, _ = designer_graph
    walk = random_walk(graph, 1800, rng=1)
    cuts = sum(1 for u, v in zip(walk.nodes[:-1], walk.nodes[1:], strict=True)
               if graph.edge(u, v).is_transition)
    assert 60.0 / max(cuts, 1) >= 1.5


@pytest.mark.xfail(strict=True, reason="measured 30.0 s worst response (stand; 25.9 s stop), and "
                   "out of reach on these takes: a graph cutting at every frame pair whose cut "
                   "jumps at most 30 mm per joint still leaves stand 20.2 s away (9.8 s at "
                   "40 mm; test_no_graph_of_such_cuts_responds_within_3_s)")
def test_worst_response_within_3_s(designer_graph) -> None:
    graph, _ = designer_graph
    report = graph_quality(graph)
    assert max(q.response_worst for q in report.labels) / report.fps <= 3.0


def _cuts_within(positions: np.ndarray, limit_mm: float, rows: int = 32,
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Every frame pair ``(i, j)`` of one take whose cut ``i -> j + 1`` jumps at most
    ``limit_mm`` per joint: ``A[i + 1]`` against ``T(B[j + 1])``, ``T`` the yaw-only Kabsch fit
    of frame ``j`` onto frame ``i`` with centroid offset on the floor (the build's cut check,
    written out densely in plain numpy)."""
    f = positions.shape[0] - 1  # the last frame has no next frame to compare
    centre = positions.mean(axis=1)
    q = positions - centre[:, None, :]
    src, dst = [], []
    for s in range(0, f, rows):
        e = min(f, s + rows)
        p = q[s:e]
        c = np.einsum("ak,bk->ab", p[..., 0], q[:f, :, 0]) + np.einsum(
            "ak,bk->ab", p[..., 2], q[:f, :, 2])
        sn = np.einsum("ak,bk->ab", p[..., 0], q[:f, :, 2]) - np.einsum(
            "ak,bk->ab", p[..., 2], q[:f, :, 0])
        yaw = np.arctan2(sn, c)
        cy, sy = np.cos(yaw)[..., None], np.sin(yaw)[..., None]
        nb = positions[1:f + 1] - centre[:f, None, :]  # B[j + 1] about B[j]'s centroid
        mx = cy * nb[None, ..., 0] + sy * nb[None, ..., 2] + centre[s:e, None, None, 0]
        mz = -sy * nb[None, ..., 0] + cy * nb[None, ..., 2] + centre[s:e, None, None, 2]
        na = positions[s + 1:e + 1][:, None]
        jump = np.sqrt((na[..., 0] - mx) ** 2 + (na[..., 1] - positions[None, 1:f + 1, :, 1]) ** 2
                       + (na[..., 2] - mz) ** 2).mean(axis=-1) * 1000.0
        i, j = np.nonzero(jump <= limit_mm)
        # Cuts within the detector's self-exclusion (10 frames) only replay or skip a moment of
        # the same motion: no match point is ever made there.
        far = np.abs(i + s - j) > 10
        src.append(i[far] + s)
        dst.append(j[far])
    return np.concatenate(src), np.concatenate(dst)


def test_no_graph_of_such_cuts_responds_within_3_s(mocap_takes: list[Path]) -> None:
    """The bound behind the 3 s response: take ``test`` (the part the graph keeps), every frame
    a node, every frame pair more than 10 frames apart whose cut jumps at most 30 mm per joint a
    transition, no shortest node, no thinning — the most responsive graph such cuts allow. Some
    frame still needs more than 3 s to reach a ``stand``, because the take's walks differ in
    style from one another and reach a stop only through their own ends."""
    from scipy.sparse import csr_array
    from scipy.sparse.csgraph import dijkstra

    from fvvgraph.detector.segment import segment_take
    from fvvgraph.io.mocap import read_clip_file

    take = read_clip_file(mocap_takes[0])
    labels = np.empty(take.n_frames, dtype=object)
    for clip in segment_take(take):
        labels[clip.take_start:clip.take_start + clip.n_frames] = clip.labels[0]
    i, j = _cuts_within(take.positions, 30.0)
    n = take.n_frames
    ok = j + 1 < n
    src = np.concatenate([np.arange(n - 1), i[ok]])
    dst = np.concatenate([np.arange(1, n), j[ok] + 1])
    frames = csr_array((np.ones(len(src)), (src, dst)), shape=(n, n))
    stand = np.flatnonzero(labels == "stand")
    # frames from each frame to the nearest stand frame, one frame per step or cut
    to_stand = dijkstra(frames.T, directed=True, indices=stand, min_only=True)
    worst_s = float(to_stand.max()) / take.fps
    assert np.isfinite(worst_s) and worst_s > 3.0


def test_foot_sliding_median_within_2_cm(designer_graph) -> None:
    graph, clips = designer_graph
    report = graph_quality(graph, clips=clips)
    assert report.cuts is not None and report.cuts["sliding_cm"]["median"] <= 2.0


def test_a_take_split_with_one_clip_turned_and_moved_builds_one_scc(
        mocap_takes: list[Path]) -> None:
    """Clips of one take as separate recordings (no shared timeline), one of them turned and
    moved on the floor: transitions carry their own floor transforms and the cut check measures
    with them, so the graph is the same as without the move."""
    import networkx as nx

    from fvvgraph.detector.matching.engine import find_match_points_fast
    from fvvgraph.graph.roots import RootTransform
    from fvvgraph.io.mocap import read_clip_file

    take = read_clip_file(mocap_takes[0])
    parts = [take.slice(k * 600, (k + 1) * 600, name=f"part_{k}").with_(
        labels=("walk",), take="", take_start=0) for k in range(4)]
    moved = list(parts)
    moved[2] = parts[2].with_(positions=RootTransform(1.1, 3.0, -2.0).apply(parts[2].positions))

    def graph_of(clips):
        matches = find_match_points_fast(clips, "default")
        return build_graph(matchset_table(matches), clips=clips)

    plain, turned = graph_of(parts), graph_of(moved)
    assert nx.is_strongly_connected(turned.nx)
    assert "part_2" in {d["clip"] for _, d in turned.nx.nodes(data=True)}  # the moved clip
    assert sorted(turned.nx.nodes) == sorted(plain.nx.nodes)
    assert turned.n_transitions == plain.n_transitions
