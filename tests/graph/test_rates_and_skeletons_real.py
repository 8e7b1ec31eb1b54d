"""A real take at 30, 60 and 120 fps, and on other skeletons: the graph in seconds and millimetres.

The first 30 s of the sample take ``test.bvh`` (LAFAN-like, 30 fps), segmented once at 30 fps;
the same clips at 60 and 120 fps are the take resampled (:func:`fvvgraph.clip.resample_clip`)
and cut at the same times. Graphs are compared before pruning: which component pruning keeps
is a global choice that a single borderline cut flips (on 30 s of takes a handful of cuts hold
the labels together), so it says nothing about the frame rate.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from fvvgraph.clip import Clip, resample_clip
from fvvgraph.graph import build_graph, graph_quality, matchset_table

pytestmark = [pytest.mark.network, pytest.mark.slow]

#: 30 s of the take at 30 fps.
FRAMES_30 = 900


@pytest.fixture(scope="module")
def take(mocap_takes: list[Path]) -> Clip:
    from fvvgraph.io.mocap import read_bvh

    return read_bvh(mocap_takes[0]).slice(0, FRAMES_30, name="take")


@pytest.fixture(scope="module")
def segmented(take: Clip) -> list[Clip]:
    from fvvgraph.detector.segment import segment_take

    return segment_take(take)


def _at(take: Clip, segmented: list[Clip], fps: float) -> list[Clip]:
    """The 30 fps clips at ``fps``: the take resampled, cut at the same times."""
    if fps == take.fps:
        return segmented
    whole = resample_clip(take, fps)
    ratio = fps / take.fps
    return [whole.slice(round(c.take_start * ratio),
                        min(round((c.take_start + c.n_frames) * ratio), whole.n_frames),
                        name=c.name, labels=c.labels) for c in segmented]


def _detect_and_build(clips: list[Clip], preset: str = "default", prune: str | None = None):
    from fvvgraph.detector.matching.engine import find_match_points_fast
    from fvvgraph.detector.matching.prepare import detection_clips

    matches = find_match_points_fast(*detection_clips(clips, preset))
    return matches, build_graph(matchset_table(matches), clips=clips, prune=prune)


@pytest.fixture(scope="module")
def by_rate(take: Clip, segmented: list[Clip]) -> dict[float, tuple]:
    out = {}
    for fps in (30.0, 60.0, 120.0):
        clips = _at(take, segmented, fps)
        matches, graph = _detect_and_build(clips)
        out[fps] = (clips, matches, graph, graph_quality(graph, clips=clips))
    return out


@pytest.mark.parametrize("fps", [60.0, 120.0], ids=lambda f: f"{f:g}fps")
def test_match_points_are_the_same_dips_in_seconds_and_millimetres(by_rate, fps) -> None:
    _, low, _, _ = by_rate[30.0]
    _, high, _, _ = by_rate[fps]
    lo, hi = low.matches, high.matches
    ratio = fps / 30.0
    n_joints = low.clips[0].joints
    twins, gaps = 0, []
    for k in range(lo["a"].size):
        near = ((hi["a"] == lo["a"][k]) & (hi["b"] == lo["b"][k])
                & (np.abs(hi["i"] / ratio - lo["i"][k]) <= 1.5)
                & (np.abs(hi["j"] / ratio - lo["j"][k]) <= 1.5))
        if near.any():
            twins += 1
            gaps.append(np.min(np.abs(hi["score"][near] - lo["score"][k])) / n_joints * 1000)
    # A dip's minimum lies within half a frame of the 30 fps grid and within an eighth of a
    # frame of the 120 fps one, so twins lie within 1.5 frames at 30 fps; thinning keeps one
    # per 0.3 s at both rates. Nine in ten (a dip whose minimum the coarse grid straddles can
    # be thinned to its other side).
    assert twins >= 0.9 * lo["a"].size
    # A twin scores within 5 mm per joint (a sixth of what a joint moves in one 30 fps frame
    # of walking, 26-39 mm), typically within 1 mm: the filtered score is flat at its minimum.
    assert max(gaps) <= 5.0 and np.median(gaps) <= 1.0


@pytest.mark.parametrize("fps", [60.0, 120.0], ids=lambda f: f"{f:g}fps")
def test_graph_in_seconds_and_millimetres_matches_the_30_fps_one(by_rate, fps) -> None:
    q30 = by_rate[30.0][3]
    clips, _, graph, q = by_rate[fps]
    assert q.captured_frames / fps == pytest.approx(q30.captured_frames / 30.0, abs=0.1)
    # Nodes are cut where match points pass the cut check; on a finer grid a dip's cut can land
    # an eighth of a frame from its best frame instead of half a frame, so the check passes
    # cuts the 30 fps grid missed: the finer rate may add nodes, not take them away (at most a
    # quarter more on 31 nodes).
    assert q30.nodes <= q.nodes <= 1.25 * q30.nodes
    assert q.transitions >= q30.transitions
    # Every duration is the same in seconds: the shortest node (0.3 s, a frame of rounding)
    # and each blend (0.3 s, or what is left of the source clip).
    assert q.node_frames_min / fps >= 0.3 - 1.0 / fps
    frames = {c.name: c.n_frames for c in clips}
    for u, _, d in graph.nx.edges(data=True):
        if d["kind"] == "transition":
            left = frames[graph.nx.nodes[u]["clip"]] - graph.nx.nodes[u]["stop"]
            assert d["blend"] == min(round(0.3 * fps), left)
    # The jumps at the cut in millimetres: every cut within the 30 mm check, and the quantiles
    # within 3 mm (a tenth of the limit) of the 30 fps graph's: the cuts the finer grid adds
    # are the ones the 30 fps grid missed by less than a frame, close to the limit.
    for key in ("median", "p95", "max"):
        assert q.cuts["jump_mm"][key] == pytest.approx(q30.cuts["jump_mm"][key], abs=3.0)
    assert q.cuts["jump_mm"]["max"] <= 30.0


def _with_fingers_and_toes(clip: Clip, order: np.ndarray | None = None) -> Clip:
    """``clip`` with three moving finger joints per hand and a toe-tip per foot (CMU-like
    extras), its joints optionally reordered."""
    from fvvgraph.skeleton import SkeletonLayout

    layout = clip.layout
    t = np.arange(clip.n_frames) / clip.fps
    names, parents, extra = list(layout.joints), list(layout.parents), []
    for side in ("Left", "Right"):
        for parent, child, amp in ((f"{side}Hand", f"{side}HandIndex1", 0.08),
                                   (f"{side}Hand", f"{side}HandThumb1", 0.05),
                                   (f"{side}Hand", f"{side}HandPinky1", 0.07),
                                   (f"{side}Toe", f"{side}ToeTip", 0.04)):
            p = clip.positions[:, layout.index(parent)]
            wiggle = amp * np.stack([np.cos(7 * t), np.sin(5 * t), np.sin(3 * t)], axis=1)
            extra.append(p + wiggle)
            names.append(child)
            parents.append(layout.index(parent))
    positions = np.concatenate([clip.positions, np.stack(extra, axis=1)], axis=1)
    order = np.arange(len(names)) if order is None else order
    inverse = np.argsort(order)
    wide = SkeletonLayout("cmu_like", tuple(names[k] for k in order),
                          tuple(-1 if parents[k] < 0 else int(inverse[parents[k]])
                                for k in order))
    return clip.with_(positions=positions[:, order],
                      confidence=np.ones(positions.shape[:2])[:, order], layout=wide, extras={})


def _cuts(graph) -> list[tuple]:
    return sorted((u, v, round(d["cost_per_joint_mm"], 6), d["blend"])
                  for u, v, d in graph.nx.edges(data=True) if d["kind"] == "transition")


def test_one_limit_is_the_same_cut_on_a_skeleton_with_fingers_and_toes(segmented) -> None:
    rng = np.random.default_rng(3)
    order = rng.permutation(segmented[0].n_joints + 8)
    wide = [_with_fingers_and_toes(c, order) for c in segmented]
    _, body = _detect_and_build(segmented, "body", prune="labels")
    _, body_wide = _detect_and_build(wide, "body", prune="labels")
    # The same cut decisions: the same nodes, transitions, transforms and jumps.
    assert sorted(body.nx.nodes) == sorted(body_wide.nx.nodes)
    assert _cuts(body) == _cuts(body_wide) and body.n_transitions > 0
    jumps = graph_quality(body, clips=segmented).cuts["jump_mm"]
    assert graph_quality(body_wide, clips=wide).cuts["jump_mm"] == jumps
    # Averaged over the file's joints, the fingers and toes move the scores and the cuts.
    layout_matches, _ = _detect_and_build(segmented, "default")
    layout_wide, _ = _detect_and_build(wide, "default")
    assert (layout_matches.n_matches, list(layout_matches.matches["i"])) != \
        (layout_wide.n_matches, list(layout_wide.matches["i"]))
