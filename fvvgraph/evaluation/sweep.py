"""How many cameras a studio needs: the paper's stated future work, measured.

"The impact that the number and spread of RGB cameras employed has on 3D skeleton and match
point identification accuracy" (the paper, Section 6): for each camera count of the sweep,
spread evenly around the rig or over one half of it (the cameras facing one side of the
volume), the joint error, left/right swaps and AUCs of rendered and of simulated detections,
and the 2D cost per captured frame — the pose model's time per camera image times the cameras,
and the paper's OpenPose rate (about 8 images a second per GPU).

The performer is rendered and detected once per camera of the largest count
(:func:`fvvgraph.evaluation.compare.render_subset`); every smaller subset is a selection of
those cameras' keypoints, so a sweep costs one render of its largest rig, and a camera's
keypoints are the same in every subset that holds it (each camera keeps its own track).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from fvvgraph.evaluation.measures import Pair

__all__ = ["OPENPOSE_IMAGES_PER_GPU_SECOND", "SPREADS", "camera_sweep", "ring_order",
           "stable_from", "sweep_picks"]

#: OpenPose's throughput the paper's cost model assumes, camera images per second per GPU.
OPENPOSE_IMAGES_PER_GPU_SECOND = 8.0
#: How a subset's cameras are spread: around the whole rig, or over the half facing one side.
SPREADS: tuple[str, ...] = ("even", "one side")


def ring_order(cameras: Sequence[Any]) -> np.ndarray:
    """Indices of ``cameras`` sorted by azimuth about the vertical axis through their centroid."""
    centres = np.array([c.center for c in cameras])
    rel = centres - centres.mean(axis=0)
    return np.argsort(np.arctan2(rel[:, 0], rel[:, 2]), kind="stable")


def sweep_picks(ring: np.ndarray, n: int, spread: str) -> np.ndarray | None:
    """``n`` rig indices out of ``ring`` (rig indices in azimuth order).

    ``'even'``: evenly around the ring; ``'one side'``: evenly over its first half (None when
    the half holds fewer than ``n``).
    """
    if spread == "even":
        pool = ring
    elif spread == "one side":
        pool = ring[: len(ring) // 2]
    else:
        raise ValueError(f"spread must be one of {SPREADS}, got {spread!r}")
    if n > len(pool):
        return None
    return np.sort(pool[np.linspace(0, len(pool), n, endpoint=False).astype(np.int64)])


def stable_from(rows: Sequence[dict[str, Any]], key: str, tolerance: float = 0.01) -> int | None:
    """The smallest camera count from which ``key`` stays within ``tolerance`` of its value at
    the largest count (rows of one spread and preset, any order; None if undefined)."""
    ordered = sorted((r for r in rows if r.get(key) is not None), key=lambda r: r["cameras"])
    if not ordered:
        return None
    top = ordered[-1][key]
    found = ordered[-1]["cameras"]
    for row in reversed(ordered):
        if abs(row[key] - top) > tolerance:
            break
        found = row["cameras"]
    return int(found)


def camera_sweep(studio: Any, gt: dict[Pair, np.ndarray], presets: Sequence[str],
                 counts: Sequence[int], rendered: Any, noise: Any, seed: int) -> dict[str, Any]:
    """The sweep's rows, its stability summary and its cost.

    Parameters
    ----------
    studio : the evaluation's staged studio
    gt : the ground truth per clip pair
    presets : detector presets measured
    counts : camera counts
    rendered : RenderedSubset
        Rendered and detected from (at least) every camera the sweep picks.
    noise : DetectionNoise
        The simulated detections' model.
    seed : int
    """
    from fvvgraph.evaluation.compare import compare_modes, simulate_subset

    cameras = list(studio.cameras.values())
    ring = np.asarray([i for i in ring_order(cameras) if i in set(rendered.picks.tolist())])
    rows: list[dict[str, Any]] = []
    truth_sim = [studio.staged[k].landmarks for k in rendered.chosen]
    for spread in SPREADS:
        for n in sorted(set(int(c) for c in counts)):
            picks = sweep_picks(ring, n, spread)
            if picks is None:
                continue
            simulated = simulate_subset(studio, rendered.chosen, picks, noise, seed)
            modes = {"rendered": (rendered.detections.keypoints, rendered.truth),
                     "simulated": (simulated, truth_sim)}
            measured = compare_modes(studio, gt, presets, rendered.chosen, picks, modes)
            for preset, per_mode in measured.items():
                for mode, d in per_mode.items():
                    rows.append({"spread": spread, "cameras": n, "preset": preset,
                                 "mode": mode,
                                 **{k: v for k, v in d.items() if k != "pairs"}})
    stable = {}
    for spread in SPREADS:
        for preset in presets:
            sub = [r for r in rows if r["spread"] == spread and r["preset"] == preset
                   and r["mode"] == "rendered"]
            if sub:
                stable[f"{spread}|{preset}"] = {
                    "largest": max(r["cameras"] for r in sub),
                    "self_auc_within_0.01_from": stable_from(sub, "self_auc_mean"),
                    "all_pairs_auc_within_0.01_from": stable_from(sub, "all_pairs_auc_mean"),
                }
    return {"counts": sorted(set(int(c) for c in counts)), "spreads": list(SPREADS),
            "clips": [studio.names[k] for k in rendered.chosen],
            "rendered_cameras": [cameras[i].name for i in rendered.picks],
            "rows": rows, "stable": stable,
            "openpose_images_per_gpu_second": OPENPOSE_IMAGES_PER_GPU_SECOND}
