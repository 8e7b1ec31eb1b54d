"""The reconstruction budget: which frames must be reconstructed, and what that costs.

The frames a graph (or a set of walks) plays are gathered per captured take, widened by
``handles`` frames on each side (the cross-fades of transitions read frames just past a cut),
clipped to the clips and merged where they touch. The cost model is the paper's (§7.2):

* reconstructing content costs ``per_minute_reconstruction`` per minute of it (£6000);
* finding match points first needs 2D pose estimation on every captured frame of every camera:
  with one render node per camera stream, the farm works ``captured frames / pose_fps_per_gpu``
  seconds (``ceil(cameras / render_nodes)`` times that with fewer nodes than cameras) at
  ``render_farm_per_minute`` (£10 per minute for the farm).

The paper's example — 45 s captured (1350 frames at 30 fps), 7 s used — gives
£6000 × 7/60 = £700, plus 1350 / 8 = 168.75 s ≈ 2.8 min of farm time at £10/min ≈ £28: £728 against
£6000 × 45/60 = £4500 for reconstructing everything, 6.2 times cheaper.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import asdict, dataclass

from fvvgraph.errors import InputError
from fvvgraph.graph.model import MotionGraph
from fvvgraph.graph.walk import Walk, check_walk, walk_segments

__all__ = ["Budget", "CostEstimate", "CostRates", "TakeRanges", "cost_estimate", "frame_budget"]


@dataclass(frozen=True)
class CostRates:
    """Rates of the cost model (defaults: the paper's §7.2, 2020 prices).

    Parameters
    ----------
    per_minute_reconstruction : currency per minute of reconstructed content
    render_farm_per_minute : currency per minute of the render farm running pose estimation
    pose_fps_per_gpu : frames per second one node runs 2D pose estimation at
    render_nodes : nodes of the farm (one camera stream each)
    cameras : camera streams per captured frame
    currency : symbol used when formatting
    """

    per_minute_reconstruction: float = 6000.0
    render_farm_per_minute: float = 10.0
    pose_fps_per_gpu: float = 8.0
    render_nodes: int = 50
    cameras: int = 50
    currency: str = "£"

    def __post_init__(self) -> None:
        for name in ("per_minute_reconstruction", "render_farm_per_minute"):
            value = getattr(self, name)
            if not math.isfinite(value) or value < 0:
                raise InputError(
                    f"cost rates: '{name}' must be a non-negative number, got {value!r}")
        for name in ("pose_fps_per_gpu", "render_nodes", "cameras"):
            value = getattr(self, name)
            if not math.isfinite(value) or value <= 0:
                raise InputError(f"cost rates: '{name}' must be a positive number, got {value!r}")


@dataclass(frozen=True)
class CostEstimate:
    """What reconstructing the used frames costs, against reconstructing everything captured."""

    reconstruction: float
    pose_estimation: float
    pose_minutes: float
    total: float
    everything: float
    saving_factor: float
    currency: str

    def format(self) -> str:
        c = self.currency
        return (f"cost: {c}{self.total:,.0f} ({c}{self.reconstruction:,.0f} reconstruction + "
                f"{c}{self.pose_estimation:,.0f} for {self.pose_minutes:.1f} min of pose "
                f"estimation) against {c}{self.everything:,.0f} for reconstructing everything: "
                f"{self.saving_factor:.1f}x cheaper")


def cost_estimate(captured_seconds: float, used_seconds: float, captured_frames: int,
                  rates: CostRates | None = None) -> CostEstimate:
    """The paper's cost model (see the module docstring).

    Parameters
    ----------
    captured_seconds : float, seconds of everything captured
    used_seconds : float, seconds that must be reconstructed
    captured_frames : int, frames pose estimation runs over (per camera)
    rates : CostRates, optional
    """
    r = rates or CostRates()
    if captured_seconds < 0 or used_seconds < 0 or captured_frames < 0:
        raise InputError("cost_estimate: seconds and frames must be non-negative")
    reconstruction = r.per_minute_reconstruction * used_seconds / 60.0
    passes = math.ceil(r.cameras / r.render_nodes)
    pose_minutes = captured_frames / r.pose_fps_per_gpu * passes / 60.0
    pose = pose_minutes * r.render_farm_per_minute
    total = reconstruction + pose
    everything = r.per_minute_reconstruction * captured_seconds / 60.0
    return CostEstimate(reconstruction, pose, pose_minutes, total, everything,
                        everything / total if total > 0 else math.inf, r.currency)


@dataclass(frozen=True)
class TakeRanges:
    """Frame ranges ``[start, stop)`` of one take (take frame numbers) to reconstruct."""

    take: str
    fps: float
    captured_frames: int
    ranges: tuple[tuple[int, int], ...]

    @property
    def frames(self) -> int:
        return sum(b - a for a, b in self.ranges)

    @property
    def seconds(self) -> float:
        return self.frames / self.fps


@dataclass(frozen=True)
class Budget:
    """Frames to reconstruct per take, seconds, and the cost."""

    takes: tuple[TakeRanges, ...]
    handles: int
    captured_frames: int
    captured_seconds: float
    used_frames: int
    used_seconds: float
    cost: CostEstimate
    source: str

    def to_dict(self) -> dict[str, object]:
        return {
            "source": self.source, "handles": self.handles,
            "captured_frames": self.captured_frames, "captured_seconds": self.captured_seconds,
            "used_frames": self.used_frames, "used_seconds": self.used_seconds,
            "takes": [{"take": t.take, "fps": t.fps, "captured_frames": t.captured_frames,
                       "frames": t.frames, "seconds": t.seconds,
                       "ranges": [list(r) for r in t.ranges]} for t in self.takes],
            "cost": asdict(self.cost),
        }

    def format(self) -> str:
        lines = [f"reconstruct {self.used_frames} of {self.captured_frames} captured frames "
                 f"({self.used_seconds:.1f} s of {self.captured_seconds:.1f} s; {self.source}, "
                 f"handles of {self.handles} frames)"]
        lines += self.range_lines()
        lines.append(self.cost.format())
        return "\n".join(lines)

    def range_lines(self) -> list[str]:
        """A line per take with frames to reconstruct: how many, and their ranges."""
        return [f"  {t.take}: {t.frames} frames ({t.seconds:.1f} s): "
                + ", ".join(f"{a}-{b}" for a, b in t.ranges) for t in self.takes if t.ranges]


def _merge(ranges: list[tuple[int, int]]) -> tuple[tuple[int, int], ...]:
    out: list[tuple[int, int]] = []
    for a, b in sorted(ranges):
        if out and a <= out[-1][1]:
            out[-1] = (out[-1][0], max(out[-1][1], b))
        else:
            out.append((a, b))
    return tuple(out)


def frame_budget(graph: MotionGraph, walks: Iterable[Walk] | None = None, *,
                 handles: int | None = None, rates: CostRates | None = None) -> Budget:
    """Frames to reconstruct for ``graph`` (every node) or only what ``walks`` play.

    Parameters
    ----------
    graph : MotionGraph
    walks : iterable of Walk, optional
        Budget only these sequences (checked against the graph).
    handles : int, frames, optional
        Extra frames each side of every used range; default: the graph's longest blend.
    rates : CostRates, optional
    """
    if handles is None:
        handles = max((int(b) for _, _, b in graph.nx.edges(data="blend")), default=0)
    if int(handles) != handles or handles < 0:
        raise InputError(f"budget: 'handles' must be a non-negative integer, got {handles!r}")
    used: list[tuple[str, int, int]] = []
    if walks is None:
        used = [(d["clip"], int(d["start"]), int(d["stop"])) for _, d in graph.nx.nodes(data=True)]
        source = "every frame of the graph"
    else:
        walks = list(walks)
        for w in walks:
            check_walk(graph, w)
            used += walk_segments(graph, w)
        source = f"{len(walks)} walk(s)"
    per_take: dict[str, list[tuple[int, int]]] = {}
    extent: dict[str, tuple[float, int]] = {}
    for clip in graph.clips:
        per_take.setdefault(clip.take_name, [])
        fps, frames = extent.get(clip.take_name, (clip.fps, 0))
        if fps != clip.fps:
            raise InputError(f"clip '{clip.name}': take '{clip.take_name}' mixes {fps:g} and "
                             f"{clip.fps:g} fps")
        extent[clip.take_name] = (fps, frames + clip.frames)
    for name, start, stop in used:
        clip = graph.clip(name)
        lo = clip.take_start + max(0, start - handles)
        hi = clip.take_start + min(clip.frames, stop + handles)
        per_take[clip.take_name].append((lo, hi))
    takes = tuple(TakeRanges(t, extent[t][0], extent[t][1], _merge(r))
                  for t, r in per_take.items())
    captured_frames = graph.captured_frames
    captured_seconds = sum(c.frames / c.fps for c in graph.clips)
    used_frames = sum(t.frames for t in takes)
    used_seconds = sum(t.seconds for t in takes)
    return Budget(takes, int(handles), captured_frames, captured_seconds, used_frames,
                  used_seconds, cost_estimate(captured_seconds, used_seconds, captured_frames,
                                              rates), source)
