"""Demo step: the loop on the plan — the studio reconstructs the planned frames, the player plays
the planned goal walk over those meshes, every planned cut is measured on the surfaces, and the
USD library and a GLB carry the meshes.

The performer wears the studio's spring-lagged skirt. To show what the surfaces see that the
skeleton cannot, the frames at the cuts are also reconstructed without it and measured the same
way: the cuts flagged with the skirt and not without are the skirt's.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

from fvvgraph._io import atomic_write_text, write_json
from fvvgraph.demo.summary import Section, Table

__all__ = ["STILL_FRAME", "WORKERS", "section", "step"]

#: Processes re-meshing frames (the files are the same for any number).
WORKERS = 2
#: Frame of the planned walk the still shows (3 s in; taken from the video's frames).
STILL_FRAME = 90


def _bytes(path: Path) -> int:
    return (sum(p.stat().st_size for p in path.rglob("*") if p.is_file()) if path.is_dir()
            else path.stat().st_size)


def step(out: Path, context: dict[str, Any], progress: Any) -> dict[str, Any]:
    from fvvgraph.demo.plan import MAX_JUMP_MM
    from fvvgraph.export.files import export_files
    from fvvgraph.graph import walk_segments
    from fvvgraph.graph.meshes import bind_meshes, needed_take_frames
    from fvvgraph.graph.surface_quality import measure_surface_cuts
    from fvvgraph.io.bvh import read_bvh
    from fvvgraph.player.meshes import make_mesh_player
    from fvvgraph.player.offscreen import render_frames, write_mp4, write_png
    from fvvgraph.samples import mocap_takes
    from fvvgraph.studio.reconstruct import reconstruct_takes

    plan = context["plan"]
    graph, clips, walk = plan["graph"], plan["clips"], plan["walk"]
    folder = out / "meshes"
    root = folder / "MESHES"
    takes = {t.name: t for t in (read_bvh(p) for p in mocap_takes())}
    needed = needed_take_frames(graph)
    with progress("studio reconstruction", sum(len(v) for v in needed.values())) as advance:
        made = reconstruct_takes(takes, needed, root, skirt=True, workers=WORKERS,
                                 progress=advance)
    with progress("checking meshes", made.frames) as advance:
        bound = bind_meshes(graph, root, clips, progress=advance)

    walk_frames = sum(b - a for _, a, b in walk_segments(graph, walk))
    player = make_mesh_player(graph, clips, bound, rng=0, walk=walk, transition="blend")
    still: list[Any] = []

    def keep_still(images: Iterator[Any]) -> Iterator[Any]:
        for k, image in enumerate(images):
            if k == min(STILL_FRAME, walk_frames - 1):
                still.append(image)
            yield image

    try:
        with progress("render preview_meshes.mp4", walk_frames) as advance:
            video = write_mp4(folder / "preview_meshes.mp4",
                              keep_still(render_frames(player, walk_frames, progress=advance)),
                              player.fps)
    finally:
        player.close()
    previews = {"preview_meshes.mp4": str(video),
                "still_meshes.png": str(write_png(folder / "still_meshes.png", still[0]))}

    with progress("surfaces at the cuts", None) as advance:
        dressed = measure_surface_cuts(graph, clips, bound, jump_limit_mm=MAX_JUMP_MM,
                                       progress=advance)
        at_cuts: dict[str, set[int]] = {}
        for take, f in dressed.source_frame + dressed.target_frame:
            at_cuts.setdefault(take, set()).add(f)
        bare_need = {t: sorted(v) for t, v in at_cuts.items()}
        bare_root = folder / "MESHES_without_skirt"
        reconstruct_takes(takes, bare_need, bare_root, workers=WORKERS)
        bare = measure_surface_cuts(graph, clips, bind_meshes(graph, bare_root, clips,
                                                              needed=bare_need),
                                    jump_limit_mm=MAX_JUMP_MM)
    report = (dressed.format() + "\n\nthe same cuts without the skirt:\n" + bare.format()
              + "\n")
    atomic_write_text(folder / "quality_meshes.txt", report)
    write_json(folder / "quality_meshes.json", {"format": "fvvgraph.demo_surface", "version": 1,
                                                "with_skirt": dressed.to_dict(),
                                                "without_skirt": bare.to_dict()})
    skirt_only = [f"{u} -> {v}" for k, (u, v) in enumerate(zip(dressed.source, dressed.target,
                                                               strict=True))
                  if dressed.flagged[k] and dressed.skeleton_passes[k] and not bare.flagged[k]]

    exports = {}
    for kind, target in (("usd", folder / "usd"), ("gltf", folder / "planned_meshes.glb")):
        walks = [plan["walk_path"]] if kind == "usd" else []
        with progress(f"export {kind} with meshes", None) as advance:
            exports[kind] = [str(p) for p in export_files(kind, plan["graph_path"], target,
                                                          walks=walks, meshes=root,
                                                          progress=advance)]
    return {
        "meshes": str(root), "frames": made.frames, "takes": sorted(made.files),
        "triangles": {"min": int(made.triangles.min()), "max": int(made.triangles.max()),
                      "mean": round(float(made.triangles.mean()))},
        "mesh_bytes": made.bytes, "skirt": list(made.secondary),
        "previews": previews, "walk_frames": walk_frames,
        "quality_report": str(folder / "quality_meshes.txt"),
        "surface_at_cuts": {
            "transitions": len(dressed), "jump_limit_mm": dressed.jump_limit_mm,
            "surface_limit_mm": dressed.surface_limit_mm,
            "flagged": int(dressed.flagged.sum()),
            "flagged_without_skirt": int(bare.flagged.sum()),
            "skeleton_passes_skirt_fails": skirt_only,
            "p95_mm": {k: None if (x := dressed.statistic("surface_p95_mm", k)) is None
                       else round(x, 1) for k in ("min", "median", "max")}},
        "exports": exports,
        "usd_bytes": _bytes(folder / "usd"), "glb_bytes": _bytes(folder / "planned_meshes.glb"),
    }


def section(result: dict[str, Any]) -> Section:
    """The report's section of :func:`step`."""
    cuts = result["surface_at_cuts"]
    tri = result["triangles"]
    p95 = cuts["p95_mm"]
    return Section(
        "The reconstructed character",
        f"The virtual studio reconstructs the plan's {result['frames']:,} frames as a studio "
        f"delivers them (the avatar in a skirt, re-meshed every frame: {tri['min']:,} to "
        f"{tri['max']:,} triangles, a new topology each frame, vertex colours), and the planned "
        f"walk plays over them. Every cut is measured on the surfaces beside the skeleton's "
        f"jump: {cuts['flagged']} of {cuts['transitions']} cuts are flagged where the skirt "
        f"moves and the skeleton passes ({cuts['flagged_without_skirt']} without the skirt).",
        tables=[Table(("at the planned cuts", "value"), [
            ("skeleton jump limit, mm per joint", cuts["jump_limit_mm"]),
            ("surface limit (95th percentile), mm", cuts["surface_limit_mm"]),
            ("surface distance p95, min / median / max, mm",
             f"{p95['min']} / {p95['median']} / {p95['max']}"),
            ("flagged: the skeleton passes, the skirt does not",
             ", ".join(cuts["skeleton_passes_skirt_fails"]) or "none"),
            ("meshes on disk, MB", round(result["mesh_bytes"] / 2**20)),
            ("USD with the meshes, MB", round(result["usd_bytes"] / 2**20)),
            ("GLB with the meshes, MB", round(result["glb_bytes"] / 2**20)),
        ])],
        pictures=[("the planned walk over the meshes"
                   + (" (video)" if name.endswith(".mp4") else ", a frame"), path)
                  for name, path in result["previews"].items()],
        files=[("surface quality report", result["quality_report"]),
               *[(f"export ({kind})", f) for kind, files in result["exports"].items()
                 for f in ([files] if isinstance(files, str) else files)]])
