"""Real mocap: the detector tells walking from standing on the demo's clips."""

from __future__ import annotations

import pytest

from fvvgraph.demo.mocap import select_clips
from fvvgraph.detector.matching.matchpoints import find_match_points
from fvvgraph.detector.segment import segment_take
from fvvgraph.io.mocap import read_bvh

#: The best walk↔walk match must score at most this fraction of the best stand↔walk one. A walk
#: repeats its poses every gait cycle (~1 s), so some pair of walking frames agrees to within a
#: few millimetres per joint; a standing pose, even the one closest to a stride, still differs by
#: the arm swing and the legs' spread — several centimetres per joint. Half leaves room for
#: segmentation and noise while still failing a detector that cannot tell the two apart.
MARGIN = 0.5


@pytest.mark.parametrize("preset", ["paper", "default"])
def test_walks_match_walks_far_better_than_standing(mocap_takes, preset: str) -> None:
    clips = select_clips([c for p in mocap_takes for c in segment_take(read_bvh(p))], 4)
    chosen = [c for c in clips if c.labels[0] in ("walk", "stand")]
    labels = [c.labels[0] for c in chosen]
    assert labels.count("walk") >= 4 and labels.count("stand") >= 4
    matches = find_match_points(chosen, preset)
    best: dict[tuple[str, ...], float] = {}
    for pair in matches.pairs:
        if pair.best is not None:
            kinds = tuple(sorted((labels[pair.a], labels[pair.b])))
            best[kinds] = min(best.get(kinds, float("inf")), pair.best.score_per_joint_mm)
    walk_walk, stand_walk = best[("walk", "walk")], best[("stand", "walk")]
    assert walk_walk <= MARGIN * stand_walk, (
        f"best walk-walk {walk_walk:.1f} mm/joint vs stand-walk {stand_walk:.1f} mm/joint")
