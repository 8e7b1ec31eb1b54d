"""The reconstruction budget and the paper's cost model."""

from __future__ import annotations

import pytest
from numpy.testing import assert_allclose

from fvvgraph.errors import InputError
from fvvgraph.graph.budget import CostRates, cost_estimate, frame_budget
from fvvgraph.graph.build import build_graph_arrays
from fvvgraph.graph.model import ClipInfo, MotionGraph
from fvvgraph.graph.prune import prune_graph
from fvvgraph.graph.walk import Walk


def test_paper_worked_example() -> None:
    # §7.2: 11 clips totalling ~45 s (1350 frames at 30 fps); the final output uses 7 s.
    est = cost_estimate(45.0, 7.0, 1350)
    assert_allclose(est.reconstruction, 700.0)
    assert_allclose(est.pose_minutes, 1350 / 8 / 60)  # 2.8 minutes
    assert_allclose(est.pose_estimation, 28.125)
    assert round(est.total) == 728
    assert_allclose(est.everything, 4500.0)
    assert round(est.saving_factor, 1) == 6.2
    assert est.format() == ("cost: £728 (£700 reconstruction + £28 for 2.8 min of pose "
                            "estimation) against £4,500 for reconstructing everything: 6.2x "
                            "cheaper")


def test_paper_example_through_a_graph() -> None:
    # The eleven shots §5.2 lists sum to 1058 frames (35.3 s), not the 45 s / 1350 frames of the
    # §7.2 example; the example's figures are reproduced here with the second treadmill clip
    # lengthened by the 292 frames that make up the difference.
    frames = [250, 362 + 292, 47, 54, 52, 87, 63, 30, 36, 40, 37]
    assert sum(frames) == 1350
    clips = [ClipInfo(f"take_{k:02d}", f, 30.0, ("x",)) for k, f in enumerate(frames)]
    g = build_graph_arrays(clips, [0], [99], [1], [149], [0.1], [0.0], [0.0], [0.0],
                           blend_seconds=0.0)
    walk = Walk(("take_00:0-100", "take_01:150-654"), frames=210)
    b = frame_budget(g, [walk])
    assert (b.used_frames, b.captured_frames) == (210, 1350)
    assert_allclose((b.used_seconds, b.captured_seconds), (7.0, 45.0))
    assert round(b.cost.total) == 728 and round(b.cost.saving_factor, 1) == 6.2
    ranges = {t.take: t.ranges for t in b.takes}
    assert ranges["take_00"] == ((0, 100),) and ranges["take_01"] == ((150, 260),)


def test_handles_merge_and_takes(three_clips: MotionGraph) -> None:
    g = prune_graph(three_clips)
    b = frame_budget(g, handles=6)
    ranges = {t.take: t.ranges for t in b.takes}
    assert ranges == {"stand_01": ((5, 47),), "walk_01": ((5, 77),), "stop_01": ((0, 50),)}
    assert frame_budget(g).handles == 9  # the graph's longest blend (0.3 s)
    # clips cut from one take merge in take frame numbers
    clips = [ClipInfo("t_a", 10, 30.0, take="t", take_start=0),
             ClipInfo("t_b", 10, 30.0, take="t", take_start=10)]
    g2 = build_graph_arrays(clips, [0], [8], [1], [1], [0.1], [0.0], [0.0], [0.0])
    t = frame_budget(g2, handles=0).takes
    assert [(x.take, x.ranges, x.captured_frames) for x in t] == [("t", ((0, 20),), 20)]


def test_rates_are_configurable_and_checked() -> None:
    rates = CostRates(per_minute_reconstruction=3000, render_farm_per_minute=20,
                      render_nodes=25, cameras=50, currency="$")
    est = cost_estimate(60.0, 6.0, 1800, rates)
    assert_allclose(est.reconstruction, 300.0)
    assert_allclose(est.pose_minutes, 1800 / 8 * 2 / 60)  # two passes of 25 nodes
    assert est.format().startswith("cost: $")
    with pytest.raises(InputError, match="'pose_fps_per_gpu' must be a positive number"):
        CostRates(pose_fps_per_gpu=0)
    with pytest.raises(InputError, match="'handles' must be a non-negative integer"):
        frame_budget(build_graph_arrays([ClipInfo("a", 5, 30.0)], [], [], [], [], [], [], [],
                                        []), handles=-1)
