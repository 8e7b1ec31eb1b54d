"""Demo step: the reconstruction plan on the two real takes, then the planned graph walked,
previewed and exported like any other.

The graph step's graph keeps cuts of at most 30 mm per joint; on these takes no subset of it
responds to every label within 3 s (the plan says how fast it could, and that is recorded).
The plan is made on the same match points built with cuts up to the ``default`` preset's own
40 mm threshold: stand / start / walk / turn / stop, 2 s of each, any of them within 3 s.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from fvvgraph._io import atomic_write_text
from fvvgraph.demo.summary import Section, Table, facts

__all__ = ["LABELS", "MAX_JUMP_MM", "section", "step"]

LABELS = ("stand", "start", "walk", "turn", "stop")
#: Jump limit of the planned graph's transitions: the default preset's threshold.
MAX_JUMP_MM = 40.0


def step(out: Path, context: dict[str, Any], progress: Any) -> dict[str, Any]:
    from fvvgraph.errors import InfeasiblePlanError
    from fvvgraph.export.files import export_files
    from fvvgraph.graph import (
        build_graph,
        frame_budget,
        load_clips,
        plan,
        plan_walk,
        walk_segments,
        write_graph,
        write_plan,
        write_walk,
    )
    from fvvgraph.player.offscreen import write_preview
    from fvvgraph.player.session import make_player

    folder = out / "plan"
    default = context["graph"]["graph"]
    with progress("plan (30 mm graph)", None):
        try:
            plan(default, LABELS, min_label=2.0, response=3.0, clips=load_clips(default))
            on_default = "feasible"
        except InfeasiblePlanError as exc:
            on_default = str(exc)
    with progress("graph for the plan (40 mm cuts)", None) as advance:
        graph = build_graph(context["mocap"].matches_path, prune="labels",
                            max_jump_mm=MAX_JUMP_MM, progress=advance)
    source = write_graph(graph, folder / "graph40.json")
    clips = load_clips(graph)
    with progress("plan", None) as advance:
        result = plan(graph, LABELS, min_label=2.0, response=3.0, max_jump_mm=MAX_JUMP_MM,
                      clips=clips, source=str(source), progress=advance)
    written = write_plan(result, folder / "plan", graph_path=source, source=graph)
    everything = frame_budget(graph)
    planned = result.graph
    walk = plan_walk(planned, list(LABELS), hold=30)
    walk_path = write_walk(walk, folder / "walk_planned.json", planned,
                           graph_path=written["graph"])
    frames = sum(b - a for _, a, b in walk_segments(planned, walk))
    used = {d for _, d in planned.nx.nodes(data="clip")}
    context["plan"] = {"graph": planned, "graph_path": written["graph"], "walk": walk,
                       "walk_path": walk_path, "clips": {n: clips[n] for n in sorted(used)}}
    player = make_player(planned, {n: clips[n] for n in sorted(used)}, rng=0, walk=walk,
                         mode="proxy", transition="blend")
    with progress("render planned walk", frames) as advance:
        preview = write_preview(player, folder / "preview_planned.mp4", frames=frames,
                                progress=advance)
    exports = {}
    for kind, target in (("usd", folder / "export" / "usd"),
                         ("gltf", folder / "export" / "planned.glb"),
                         ("godot", folder / "export" / "planned.tres")):
        with progress(f"export planned {kind}", None) as adv:
            exports[kind] = [str(f) for f in export_files(kind, written["graph"], target,
                                                          walks=[walk_path], progress=adv)]
    tres = Path(exports["godot"][0])
    usd_bytes = sum(p.stat().st_size for p in (folder / "export" / "usd").rglob("*")
                    if p.is_file())
    saving = (f"the plan reconstructs {result.frames:,} of {result.budget.captured_frames:,} "
              f"captured frames ({100 * result.share:.1f}%): "
              f"{result.budget.cost.currency}{result.budget.cost.total:,.0f} instead of "
              f"{everything.cost.currency}{everything.cost.total:,.0f} for every frame of the "
              f"graph and {result.budget.cost.currency}{result.budget.cost.everything:,.0f} "
              f"for everything captured ({result.budget.cost.saving_factor:.1f}x cheaper)")
    atomic_write_text(folder / "saving.txt", saving + "\n\non the 30 mm graph: " + on_default
                      + "\n")
    s = result.solver
    return {
        "plan": str(written["plan"]), "timeline": str(written["timeline"]),
        "on_the_30mm_graph": on_default,
        "frames": result.frames, "captured_frames": result.budget.captured_frames,
        "share": round(result.share, 4), "cost": round(result.budget.cost.total),
        "cost_every_graph_frame": round(everything.cost.total),
        "cost_everything": round(result.budget.cost.everything),
        "saving_factor": round(result.budget.cost.saving_factor, 1),
        "solver": {"method": s.method, "status": s.status, "gap": s.gap,
                   "seconds": round(s.seconds, 1)},
        "checks": {c.constraint: c.measured for c in result.checks},
        "walk": str(walk_path), "walk_frames": frames, "preview": str(preview),
        "exports": exports, "godot_bytes": tres.stat().st_size, "usd_bytes": usd_bytes,
        "saving": saving,
    }


def section(result: dict[str, Any]) -> Section:
    """The report's section of :func:`step`."""
    solver = result["solver"]
    return Section(
        "The capture plan",
        f"The smallest set of frames to reconstruct that still answers every label in time: "
        f"{result['saving']}. On the default 30 mm graph: {result['on_the_30mm_graph']}.",
        tables=[
            facts({"frames to reconstruct": result["frames"],
                   "captured frames": result["captured_frames"],
                   "cost of the plan": result["cost"],
                   "cost of every graph frame": result["cost_every_graph_frame"],
                   "cost of everything captured": result["cost_everything"],
                   "solver": f"{solver['method']}, {solver['status']}, gap {solver['gap']}, "
                             f"{solver['seconds']} s"}, ("", "value")),
            Table(("constraint", "measured on the planned graph"),
                  list(result["checks"].items())),
        ],
        pictures=[("the plan's timeline", Path(result["timeline"])),
                  ("the planned walk, rendered (video)", result["preview"])],
        files=[("plan", result["plan"]), ("planned walk", result["walk"]),
               *[(f"export ({kind})", f) for kind, files in result["exports"].items()
                 for f in files]])
