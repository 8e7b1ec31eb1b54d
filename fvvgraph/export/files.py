"""Export from files: graph.json (+ walk.json) → USD library, GLB or Godot state machine.

This is what ``fvvgraph export`` and the demo call; the graph JSON stays the authoritative file.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from fvvgraph.clip import Clip
from fvvgraph.errors import InputError
from fvvgraph.graph.model import MotionGraph
from fvvgraph.graph.walk import Walk

__all__ = ["EXPORT_KINDS", "export_files", "walk_clip"]

#: Valid values of ``kind``.
EXPORT_KINDS = ("usd", "gltf", "godot")


def walk_clip(graph: MotionGraph, walk: Walk, clips: dict[str, Clip], name: str) -> Clip:
    """A walk played into one clip: world positions, cross-faded in blend windows.

    ``positions (N, J, 3)`` metres from :meth:`~fvvgraph.graph.frames.WalkFrames.blended`; the
    layout is the first clip's.
    """
    from fvvgraph.graph.frames import walk_frames

    frames = walk_frames(graph, walk, clips)
    first = clips[graph.clips[int(frames.clip[0])].name]
    conf = np.where(np.isnan(frames.blended()[..., 0]), 0.0, 1.0)
    return Clip(frames.blended(), conf, frames.fps, name, first.layout, source=f"walk {name}")


def export_files(kind: str, graph_path: str | os.PathLike[str], out: str | os.PathLike[str], *,
                 walks: Sequence[str | os.PathLike[str]] = (),
                 meshes: str | os.PathLike[str] | None = None, missing_meshes: str = "error",
                 proxy: bool = True, display: bool = False, library: str = "",
                 blends: str = "walks", units: str | None = None,
                 progress: Callable[[int], None] | None = None) -> list[Path]:
    """Export ``graph_path`` (and walks) as ``kind``; returns the main files written.

    Parameters
    ----------
    kind : {'usd', 'gltf', 'godot'}
        ``'usd'``: the library folder ``out``
        (:func:`~fvvgraph.export.usd_library.write_usd_library`);
        ``'gltf'``: the GLB ``out`` (:func:`~fvvgraph.export.gltf.write_glb`), walks as extra
        animations; ``'godot'``: the ``.tres`` ``out``
        (:func:`~fvvgraph.export.godot.write_godot_state_machine`), ``Start`` leading to the first
        walk's first node.
    graph_path : path-like
        graph.json; its clips are read from the paths its clip table gives.
    walks : sequence of path-like
        walk.json files (named after their stems); a walk through nodes or edges the graph lacks
        raises :class:`~fvvgraph.errors.GraphError` before anything is written.
    meshes, missing_meshes, proxy, display, blends
        As for :func:`~fvvgraph.export.usd_library.write_usd_library` (``blends`` is USD
        only); with ``meshes``, ``'gltf'`` writes the meshes' flipbook GLB instead
        (:func:`~fvvgraph.export.gltf_meshes.write_mesh_glb`, no walks).
    library : str
        Godot only: the ``AnimationLibrary`` name.
    units : str, optional
        The length unit of the clips' ``.bvh``/``.trc`` files (default: the unit the graph
        records for each, see :func:`~fvvgraph.graph.frames.load_clips`).
    """
    from fvvgraph.graph.io import read_graph, read_walk

    if kind not in EXPORT_KINDS:
        raise InputError(f"export: kind must be one of {list(EXPORT_KINDS)}, got {kind!r}")
    if meshes is not None and kind == "godot":
        raise InputError("export godot: --meshes is used by 'usd' and 'gltf'")
    graph = read_graph(graph_path)
    named: dict[str, Walk] = {}
    for path in walks:
        stem = Path(path).stem
        if stem in named:
            raise InputError(f"{path}: two walks are named {stem!r}; rename one file")
        named[stem] = read_walk(path, graph)
    if kind == "godot":
        from fvvgraph.export.godot import write_godot_state_machine

        start = next(iter(named.values())).nodes[0] if named else None
        return [write_godot_state_machine(out, graph, library=library, start=start)]
    from fvvgraph.graph.frames import load_clips
    from fvvgraph.graph.walk import walk_segments

    used = dict.fromkeys([d for _, d in graph.nx.nodes(data="clip")]
                         + [c for w in named.values() for c, _, _ in walk_segments(graph, w)])
    clips = load_clips(graph, used, units=units)
    if kind == "gltf" and meshes is not None:
        from fvvgraph.export.gltf_meshes import write_mesh_glb
        from fvvgraph.graph.meshes import bind_meshes

        if named:
            raise InputError("export gltf --meshes: the GLB holds one flipbook animation per "
                             "segment, which an engine plays in a walk's order; leave out "
                             "--walk")
        bound = bind_meshes(graph, meshes, clips, missing=missing_meshes, what="the GLB")
        return [write_mesh_glb(out, graph, bound, progress=progress)]
    if kind == "gltf":
        from fvvgraph.export.gltf import write_glb

        sequences = {name: walk_clip(graph, w, clips, name) for name, w in named.items()}
        return [write_glb(out, list(clips.values()), graph=graph, walks=sequences, proxy=proxy)]
    from fvvgraph.export.usd_library import write_usd_library

    lib = write_usd_library(out, graph, clips, walks=named, meshes=meshes,
                            missing_meshes=missing_meshes, proxy=proxy, display=display,
                            blends=blends, progress=progress)
    return [lib.root, *lib.walks.values(), *lib.flat.values()]
