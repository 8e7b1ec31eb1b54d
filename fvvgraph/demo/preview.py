"""Demo step: render the goal-directed walk offscreen (EGL), as a video and a still."""

from __future__ import annotations

from pathlib import Path
from typing import Any

__all__ = ["PREVIEW_FRAMES", "step"]

#: Frames of the preview video (10 s at 30 fps).
PREVIEW_FRAMES = 300


def step(out: Path, context: dict[str, Any], progress: Any) -> dict[str, Any]:
    from fvvgraph.demo.graph import WALK_LABELS
    from fvvgraph.graph import load_clips
    from fvvgraph.player.offscreen import write_preview
    from fvvgraph.player.session import make_player

    graph = context["graph"]["graph"]
    clips = load_clips(graph)
    folder = out / "preview"
    written = {}
    for mode, name, frames in (("proxy", "preview.mp4", PREVIEW_FRAMES),
                               ("proxy", "still.png", 150), ("skeleton", "skeleton.png", 150)):
        # the same seed each time: every render of this step shows the same walk
        player = make_player(graph, clips, rng=0, goals=list(WALK_LABELS), mode=mode,
                             transition="blend")
        with progress(f"render {name}", frames) as advance:
            written[name] = str(write_preview(player, folder / name, frames=frames,
                                              progress=advance))
    return {"files": written, "frames": PREVIEW_FRAMES, "size": "1280x720"}
