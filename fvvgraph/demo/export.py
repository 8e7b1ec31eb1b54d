"""Demo step: the graph and its walk exported as a USD library, a GLB and a Godot state machine."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from fvvgraph.demo.summary import Section

__all__ = ["section", "step"]


def step(out: Path, context: dict[str, Any], progress: Any) -> dict[str, Any]:
    from fvvgraph.export.files import export_files

    graph_path = context["graph"]["graph_path"]
    walk_path = context["graph"]["walk_path"]
    folder = out / "export"
    written = {}
    for kind, target in (("usd", folder / "usd"), ("gltf", folder / "motion_graph.glb"),
                         ("godot", folder / "motion_graph.tres")):
        with progress(f"export {kind}", None) as advance:
            files = export_files(kind, graph_path, target, walks=[walk_path], progress=advance)
        written[kind] = [str(f) for f in files]
    return {"files": written}


def section(result: dict[str, Any]) -> Section:
    """The report's section of :func:`step`."""
    return Section(
        "Exports",
        "The graph and the goal walk for a game engine or a DCC tool: a USD library, a glTF "
        "binary and a Godot animation tree.",
        files=[(kind, f) for kind, files in result["files"].items() for f in files])
