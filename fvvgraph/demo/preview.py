"""Demo step: render the demo's goal walk offscreen (EGL), as a video and stills.

The video plays the walk the graph step planned (stand → start → walk → turn → stop, each held),
node by node with root-aligned blends (planted feet locked) at its transitions, from its first
frame to its last.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from fvvgraph.demo.summary import Section

__all__ = ["STILL_FRAME", "section", "step"]

#: Frame of the goal walk the stills show (5 s in).
STILL_FRAME = 150


def step(out: Path, context: dict[str, Any], progress: Any) -> dict[str, Any]:
    from fvvgraph.graph import load_clips, walk_segments
    from fvvgraph.player.offscreen import write_preview
    from fvvgraph.player.session import make_player

    graph = context["graph"]["graph"]
    walk = context["graph"]["walk"]
    clips = load_clips(graph)
    folder = out / "preview"
    written = {}
    walk_frames = sum(b - a for _, a, b in walk_segments(graph, walk))
    for mode, name, frames in (("proxy", "preview.mp4", walk_frames),
                               ("proxy", "still.png", STILL_FRAME),
                               ("skeleton", "skeleton.png", STILL_FRAME)):
        player = make_player(graph, clips, rng=0, walk=walk, mode=mode, transition="blend")
        with progress(f"render {name}", frames) as advance:
            written[name] = str(write_preview(player, folder / name, frames=frames,
                                              progress=advance))
    fps = graph.clip(walk_segments(graph, walk)[0][0]).fps
    return {"files": written, "frames": walk_frames, "walk_seconds": round(walk_frames / fps, 1),
            "size": "1280x720"}


def section(result: dict[str, Any]) -> Section:
    """The report's section of :func:`step`."""
    files = result["files"]
    return Section(
        "Playing the goal walk",
        f"The goal walk rendered offscreen at {result['size']}: {result['frames']} frames, "
        f"{result['walk_seconds']} s.",
        pictures=[("the proxy body, 5 s in", files["still.png"]),
                  ("the skeleton, 5 s in", files["skeleton.png"]),
                  ("the whole walk (video)", files["preview.mp4"])])
