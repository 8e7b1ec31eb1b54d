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
                   "out of reach on these takes: even a graph cutting at every frame pair whose "
                   "cut jumps at most 40 mm per joint lets only 51.6 % of the frames reach every "
                   "label within 3 s, against the 60 % the graph must keep "
                   "(test_no_graph_of_such_cuts_keeps_60_percent_within_3_s)")
def test_worst_response_within_3_s(designer_graph) -> None:
    graph, _ = designer_graph
    report = graph_quality(graph)
    assert max(q.response_worst for q in report.labels) / report.fps <= 3.0


def _cuts_between(a: np.ndarray, b: np.ndarray, limit_mm: float, *, same: bool,
                  rows: int = 32) -> tuple[np.ndarray, np.ndarray]:
    """Every frame pair ``(i, j)`` whose cut ``A[i] -> B[j + 1]`` jumps at most ``limit_mm`` per
    joint: ``A[i + 1]`` against ``T(B[j + 1])``, ``T`` the yaw-only Kabsch fit of ``B[j]`` onto
    ``A[i]`` with centroid offset on the floor (the build's cut check, written out densely in
    plain numpy). ``same``: ``a`` and ``b`` are one take."""
    fa, fb = a.shape[0] - 1, b.shape[0] - 1  # a last frame has no next frame to compare
    ca, cb = a.mean(axis=1), b.mean(axis=1)
    qa, qb = a - ca[:, None, :], b[:fb] - cb[:fb, None, :]
    nb = b[1:fb + 1] - cb[:fb, None, :]  # B[j + 1] about B[j]'s centroid
    src, dst = [], []
    for s in range(0, fa, rows):
        e = min(fa, s + rows)
        p = qa[s:e]
        c = np.einsum("ak,bk->ab", p[..., 0], qb[..., 0]) + np.einsum(
            "ak,bk->ab", p[..., 2], qb[..., 2])
        sn = np.einsum("ak,bk->ab", p[..., 0], qb[..., 2]) - np.einsum(
            "ak,bk->ab", p[..., 2], qb[..., 0])
        yaw = np.arctan2(sn, c)
        cy, sy = np.cos(yaw)[..., None], np.sin(yaw)[..., None]
        mx = cy * nb[None, ..., 0] + sy * nb[None, ..., 2] + ca[s:e, None, None, 0]
        mz = -sy * nb[None, ..., 0] + cy * nb[None, ..., 2] + ca[s:e, None, None, 2]
        na = a[s + 1:e + 1][:, None]
        jump = np.sqrt((na[..., 0] - mx) ** 2 + (na[..., 1] - b[None, 1:fb + 1, :, 1]) ** 2
                       + (na[..., 2] - mz) ** 2).mean(axis=-1) * 1000.0
        i, j = np.nonzero(jump <= limit_mm)
        i = i + s
        if same:
            # The detector makes no match point within its self-exclusion (10 take frames, the
            # presets' default, across the clips of one take too): such cuts only replay or
            # skip a moment of the same motion.
            far = np.abs(i - j) > 10
            i, j = i[far], j[far]
        src.append(i)
        dst.append(j)
    return np.concatenate(src), np.concatenate(dst)


def test_no_graph_of_such_cuts_keeps_60_percent_within_3_s(mocap_takes: list[Path]) -> None:
    """The bound behind the 3 s response. Both takes, every frame a node, every frame pair the
    detector may match (within a take more than 10 frames apart, and across the takes) whose
    cut jumps at most 40 mm per joint a transition — the cap on any transition — with no
    shortest node and no thinning: the most responsive graph such cuts allow. Pruning only
    removes frames and transitions, which never shortens a way to a label, so a graph of such
    cuts can keep with a 3 s response only frames that respond within 3 s here. Fewer than
    60 % of the frames do: the takes' walks differ in style from one another and reach a stop
    only through their own ends."""
    from scipy.sparse import csr_array
    from scipy.sparse.csgraph import dijkstra

    from fvvgraph.detector.segment import WALKING_LABELS, segment_take
    from fvvgraph.io.mocap import read_clip_file

    takes = [read_clip_file(p) for p in mocap_takes[:2]]
    first = np.cumsum([0] + [t.n_frames for t in takes])
    n = int(first[-1])
    labels = np.empty(n, dtype=object)
    for k, take in enumerate(takes):
        for clip in segment_take(take):
            at = first[k] + clip.take_start
            labels[at:at + clip.n_frames] = clip.labels[0]
    src = [np.arange(first[k], first[k + 1] - 1) for k in range(len(takes))]
    dst = [np.arange(first[k] + 1, first[k + 1]) for k in range(len(takes))]
    for ka, ta in enumerate(takes):
        for kb, tb in enumerate(takes):
            i, j = _cuts_between(ta.positions, tb.positions, 40.0, same=ka == kb)
            src.append(i + first[ka])
            dst.append(j + 1 + first[kb])
    s, d = np.concatenate(src), np.concatenate(dst)
    frames = csr_array((np.ones(len(s)), (s, d)), shape=(n, n))
    # frames from each frame to the nearest frame of each walking label (the plan's; test2's
    # one hop and one squat are labelled jump and crouch), one frame per step or cut
    worst = np.zeros(n)
    assert set(labels.tolist()) >= set(WALKING_LABELS)
    for label in WALKING_LABELS:
        seeds = np.flatnonzero(labels == label)
        worst = np.maximum(worst, dijkstra(frames.T, directed=True, indices=seeds,
                                           min_only=True))
    within = float(np.mean(worst <= 3.0 * takes[0].fps))
    assert 0.3 < within < 0.6, within  # measured 0.516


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
