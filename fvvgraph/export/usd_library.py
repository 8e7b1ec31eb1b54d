"""The motion graph as a USD library: clip layers, blend layers, walks, the graph as prims.

``write_usd_library(out, graph, clips, walks=...)`` writes the folder ``out``::

    library.usda              defaultPrim /Library: the graph as prims, a ``clip`` variant set
    rig.usda                  /Character: SkelRoot, Skeleton, Anim (joints only), Proxy mesh
                              (+ Display prims, + an empty FVV Mesh when meshes are exported)
    clips/<clip>.usda         one layer per source clip: references ../rig.usda and holds the
                              clip's animation samples at time codes 0…F-1 (see usd_skel);
                              ``.usdc`` (binary crate) when large (:data:`LARGE_LAYER_SAMPLES`)
    clips/manifest*.usda      value-clip manifests (which attributes the clips provide)
    transitions/edge_<n>.usda baked cross-fade frames of the transitions the walks take
                              (``blends="all"``: of every transition with blend > 0)
    meshes/<clip>.usdc        FVV mesh samples of each clip (with ``meshes=``; usd_meshes)
    walks/<walk>.usda         value clips sequencing the layers above (usd_walks); no copied data
    walks/<walk>_flat.usda    the same walk flattened, every value baked (for tools without clips;
                              ``.usdc`` with the meshes)

``library.usda`` prims (all attributes custom, namespace ``fvvgraph:``):

``/Library/Graph/Nodes/node_<k>`` (typeless prims, like the transitions: data a DCC does not
turn into scene objects)
    ``id`` (string, the graph's node id), ``clip`` (string), ``start``, ``stop`` (int, clip
    frames, half-open), ``labels`` (string[]), ``clipLayer`` (asset).
``/Library/Graph/Transitions/edge_<k>``
    ``source``, ``target`` (string node ids), relationships ``from``, ``to`` (the node prims),
    ``kind`` (token ``continuation``/``transition``), ``cost`` (double, metres summed over
    joints), ``costPerJointMm`` (double, when known), ``blend`` (int frames), ``yaw`` (double,
    radians about +Y), ``offset`` (double2, x z metres), ``blendLayer`` (asset, when baked).
``/Library/Walks/<walk>``
    ``layer``, ``flatLayer`` (asset), ``nodes`` (string[]), ``frames`` (int).
``/Library/Character``
    variant set ``clip``: one variant per clip, each referencing ``clips/<clip>.usda`` — pick a
    variant in any USD viewer to browse the clips.

All layers state Y up, metres, fps and their time range, and carry ``customLayerData``
``{format: "fvvgraph.usd", version: 1, kind: library|rig|clip|blend|fvv_meshes|manifest|walk|
walk_flat}``.
The folder is built in a temporary place and moved into ``out`` when complete.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from fvvgraph.clip import Clip
from fvvgraph.errors import InputError
from fvvgraph.export._graph_doc import engine_names
from fvvgraph.export._usd_common import pxr, stage_metadata, staged_output
from fvvgraph.export.proxy import proxy_mesh
from fvvgraph.export.rig import Rig, make_rig
from fvvgraph.export.usd_meshes import author_mesh_samples
from fvvgraph.export.usd_skel import ANIM, ROOT, author_character, author_display
from fvvgraph.export.usd_walks import (
    author_clip_samples,
    author_walk_root,
    bake_flat,
    blend_frame_weights,
    blend_frames,
    frame_runs,
    set_value_clips,
    walk_sources,
)
from fvvgraph.graph.frames import check_clips, walk_frames
from fvvgraph.graph.model import TRANSITION, MotionGraph
from fvvgraph.graph.roots import RootTransform
from fvvgraph.graph.walk import Walk, check_walk, walk_segments

__all__ = ["BLEND_MODES", "LARGE_LAYER_SAMPLES", "UsdLibrary", "write_usd_library"]

#: Joint samples (frames x joints) above which a clip layer is written as binary ``.usdc``: as
#: text a sample costs about 90 bytes, so this is a layer of about half a megabyte; crate files
#: are several times smaller and load without parsing.
LARGE_LAYER_SAMPLES = 6000

#: Which transitions get baked blend layers (:func:`write_usd_library`'s ``blends``).
BLEND_MODES = ("walks", "all")

_FVV = f"{ROOT}/FVV"
_DISPLAY = f"{ROOT}/Display"


@dataclass(frozen=True)
class UsdLibrary:
    """What :func:`write_usd_library` wrote (final paths)."""

    root: Path
    rig: Path
    clips: Mapping[str, Path]
    transitions: Mapping[tuple[str, str], Path]
    walks: Mapping[str, Path]
    flat: Mapping[str, Path]
    meshes: Mapping[str, Path] = field(default_factory=dict)
    missing_meshes: Mapping[str, tuple[int, ...]] = field(default_factory=dict)


def _new_stage(path: Path, *, reference: str | None) -> Any:
    from pxr import Usd

    stage = Usd.Stage.CreateNew(str(path))
    prim = stage.DefinePrim(ROOT)
    if reference is not None:
        prim.GetReferences().AddReference(reference)
    return stage


def _save(stage: Any) -> None:
    if not stage.GetRootLayer().Save():
        raise OSError(f"usd-core could not write {stage.GetRootLayer().identifier}")


def _rig_layer(path: Path, rig: Rig, *, proxy: bool, display: bool, meshes: bool,
               fps: float) -> None:
    from pxr import UsdGeom

    stage = _new_stage(path, reference=None)
    author_character(stage, rig, proxy=proxy_mesh(rig) if proxy else None)
    if display:
        author_display(stage, rig, np.zeros((0, rig.n_joints, 3)))
    if meshes:
        UsdGeom.Mesh.Define(stage, _FVV).CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
    stage_metadata(stage, fps=fps, n_frames=1, default_prim=ROOT[1:], kind="rig",
                   extra={"layout": rig.layout.to_dict(), "joint_order": rig.order.tolist()})
    _save(stage)


def _sample_layer(path: Path, rig: Rig, positions: np.ndarray, fps: float, kind: str, *,
                  source_clip: str | list[str], source_frames: np.ndarray,
                  blend_weight: np.ndarray | None,
                  display: bool, extra: Mapping[str, Any]) -> None:
    stage = _new_stage(path, reference="../rig.usda")
    author_clip_samples(stage, rig, positions, source_clip=source_clip,
                        source_frames=source_frames, blend_weight=blend_weight, display=display)
    stage_metadata(stage, fps=fps, n_frames=len(positions), default_prim=ROOT[1:], kind=kind,
                   extra=extra)
    _save(stage)


def _manifest(layers: list[Path], prim_path: str, out: Path, fps: float) -> None:
    from pxr import Sdf, Usd

    opened = [Sdf.Layer.FindOrOpen(str(p)) for p in layers]
    manifest = Usd.ClipsAPI.GenerateClipManifestFromLayers(opened, prim_path)
    # a manifest only declares attributes; defining its root prim makes it a valid stage too
    manifest.GetPrimAtPath(ROOT).specifier = Sdf.SpecifierDef
    stage = Usd.Stage.Open(manifest)
    stage_metadata(stage, fps=fps, n_frames=1, default_prim=ROOT[1:], kind="manifest")
    if not manifest.Export(str(out)):
        raise OSError(f"usd-core could not write {out}")


def _needed_frames(graph: MotionGraph, walks: Mapping[str, Walk]) -> dict[str, set[int]]:
    """Clip frames the library shows: every node's, and every walk's."""
    need: dict[str, set[int]] = {}
    for _, d in graph.nx.nodes(data=True):
        need.setdefault(d["clip"], set()).update(range(int(d["start"]), int(d["stop"])))
    for walk in walks.values():
        for clip, start, stop in walk_segments(graph, walk):
            need.setdefault(clip, set()).update(range(start, stop))
    return need


def _graph_prims(stage: Any, graph: MotionGraph, clip_paths: Mapping[str, str],
                 edge_paths: Mapping[tuple[str, str], str]) -> None:
    from pxr import Gf, Sdf, UsdGeom

    UsdGeom.Scope.Define(stage, "/Library/Graph")
    UsdGeom.Scope.Define(stage, "/Library/Graph/Nodes")
    UsdGeom.Scope.Define(stage, "/Library/Graph/Transitions")
    t = Sdf.ValueTypeNames
    layer = stage.GetRootLayer()
    node_prim: dict[str, Sdf.Path] = {}

    # A graph of a day's takes has tens of thousands of transitions: author the specs directly in
    # the layer, in one change block, instead of recomposing the stage after every attribute.
    # Node and transition prims are typeless: data, not scene objects, so a DCC importing the
    # library (Blender makes an empty of every Scope or Xform) does not turn a graph of tens of
    # thousands of transitions into as many objects.
    def scope(path: str) -> Any:
        spec = Sdf.CreatePrimInLayer(layer, path)
        spec.specifier = Sdf.SpecifierDef
        return spec

    def attr(spec: Any, name: str, kind: Any, value: Any) -> None:
        Sdf.AttributeSpec(spec, f"fvvgraph:{name}", kind, declaresCustom=True).default = value

    def rel(spec: Any, name: str, target: Any) -> None:
        Sdf.RelationshipSpec(spec, f"fvvgraph:{name}", custom=True).targetPathList \
            .explicitItems = [target]

    with Sdf.ChangeBlock():
        for k, (n, d) in enumerate(graph.nx.nodes(data=True)):
            spec = scope(f"/Library/Graph/Nodes/node_{k}")
            node_prim[str(n)] = spec.path
            attr(spec, "id", t.String, str(n))
            attr(spec, "clip", t.String, str(d["clip"]))
            attr(spec, "start", t.Int, int(d["start"]))
            attr(spec, "stop", t.Int, int(d["stop"]))
            attr(spec, "labels", t.StringArray, [str(x) for x in d.get("labels", ())])
            attr(spec, "clipLayer", t.Asset, Sdf.AssetPath(clip_paths[str(d["clip"])]))
        for k, (u, v) in enumerate(graph.nx.edges):
            e = graph.edge(u, v)
            spec = scope(f"/Library/Graph/Transitions/edge_{k}")
            attr(spec, "source", t.String, str(u))
            attr(spec, "target", t.String, str(v))
            rel(spec, "from", node_prim[str(u)])
            rel(spec, "to", node_prim[str(v)])
            attr(spec, "kind", t.Token, e.kind)
            attr(spec, "cost", t.Double, float(e.cost))
            if e.cost_per_joint_mm is not None:
                attr(spec, "costPerJointMm", t.Double, float(e.cost_per_joint_mm))
            attr(spec, "blend", t.Int, int(e.blend))
            attr(spec, "yaw", t.Double, float(e.yaw))
            attr(spec, "offset", t.Double2, Gf.Vec2d(*e.offset))
            if (u, v) in edge_paths:
                attr(spec, "blendLayer", t.Asset, Sdf.AssetPath(edge_paths[(u, v)]))


def _library_layer(path: Path, graph: MotionGraph, clip_files: Mapping[str, str],
                   edge_files: Mapping[tuple[str, str], str], walk_files: Mapping[str, str],
                   walks: Mapping[str, Walk], fps: float, n_frames: int, *,
                   fvv: bool = False) -> None:
    from pxr import Sdf, Usd, UsdGeom

    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.Scope.Define(stage, "/Library")
    _graph_prims(stage, graph, clip_files, edge_files)
    if walks:
        UsdGeom.Scope.Define(stage, "/Library/Walks")
    safe = engine_names(walks)
    for name, walk in walks.items():
        prim = UsdGeom.Scope.Define(stage, f"/Library/Walks/{safe[name].replace('-', '_')}")
        p = prim.GetPrim()
        p.CreateAttribute("fvvgraph:layer", Sdf.ValueTypeNames.Asset, custom=True).Set(
            Sdf.AssetPath(walk_files[name]))
        p.CreateAttribute("fvvgraph:flatLayer", Sdf.ValueTypeNames.Asset, custom=True).Set(
            Sdf.AssetPath(_flat_rel(walk_files[name], binary=fvv)))
        p.CreateAttribute("fvvgraph:nodes", Sdf.ValueTypeNames.StringArray, custom=True).Set(
            list(walk.nodes))
        p.CreateAttribute("fvvgraph:frames", Sdf.ValueTypeNames.Int, custom=True).Set(
            sum(b - a for _, a, b in walk_segments(graph, walk)))
    character = stage.DefinePrim("/Library/Character")
    variants = character.GetVariantSets().AddVariantSet("clip")
    for name, rel in clip_files.items():
        variants.AddVariant(_variant_name(name))
        variants.SetVariantSelection(_variant_name(name))
        with variants.GetVariantEditContext():
            character.GetReferences().AddReference(rel)
    variants.SetVariantSelection(_variant_name(next(iter(clip_files))))
    stage_metadata(stage, fps=fps, n_frames=n_frames, default_prim="Library", kind="library",
                   extra={"nodes": graph.nx.number_of_nodes(),
                          "transitions": graph.n_transitions})
    _save(stage)


def _variant_name(clip: str) -> str:
    return engine_names([clip])[clip]


def _flat_rel(walk_rel: str, *, binary: bool) -> str:
    """The flattened copy of a walk layer: ``.usdc`` when it bakes the meshes."""
    return walk_rel.replace(".usda", "_flat.usdc" if binary else "_flat.usda")


def _walk_layers(work: Path, name: str, graph: MotionGraph, walk: Walk, table: Mapping[str, Clip],
                 rig: Rig, clip_rel: Mapping[str, str], edge_rel: Mapping[tuple[str, str], str],
                 mesh_rel: Mapping[str, str], display: bool) -> str:
    frames = walk_frames(graph, walk, table)
    safe = engine_names([name])[name]
    extra_rel = f"{safe}_blend.usda"
    from_walk = {k: f"../{v}" for k, v in clip_rel.items()}
    edges_from_walk = {k: f"../{v}" for k, v in edge_rel.items()}
    sources, extra = walk_sources(graph, walk, frames, edges_from_walk, from_walk, extra_rel)
    if extra:
        blended = frames.blended()
        local = np.stack([RootTransform(*frames.transform[t]).inverse().apply(blended[t])
                          for t in extra])
        names = [graph.clips[int(frames.clip[t])].name for t in extra]
        _sample_layer(work / "walks" / extra_rel, rig, local, frames.fps, "blend",
                      source_clip=names, source_frames=frames.frame[extra],
                      blend_weight=frames.blend_weight[extra], display=display,
                      extra={"walk": name})
    stage = _new_stage(work / "walks" / f"{safe}.usda", reference="../rig.usda")
    author_walk_root(stage, frames)
    runs = frame_runs(sources)
    set_value_clips(stage.OverridePrim(ANIM), runs, prim_path=ANIM,
                    manifest="../clips/manifest.usda")
    if display:
        set_value_clips(stage.OverridePrim(_DISPLAY), runs, prim_path=_DISPLAY,
                        manifest="../clips/manifest_display.usda", clip_set="display")
    if mesh_rel:
        mesh_sources = [(f"../{mesh_rel[graph.clips[int(c)].name]}", int(f))
                        for c, f in zip(frames.clip, frames.frame, strict=True)]
        set_value_clips(stage.OverridePrim(_FVV), frame_runs(mesh_sources), prim_path=_FVV,
                        manifest="../meshes/manifest.usda", clip_set="fvv")
    stage_metadata(stage, fps=frames.fps, n_frames=len(frames), default_prim=ROOT[1:],
                   kind="walk", extra={"walk": name, "nodes": list(walk.nodes)})
    _save(stage)
    flat = work / _flat_rel(f"walks/{safe}.usda", binary=bool(mesh_rel))
    bake_flat(stage, flat)
    from pxr import Usd

    flat_stage = Usd.Stage.Open(str(flat))
    stage_metadata(flat_stage, fps=frames.fps, n_frames=len(frames), default_prim=ROOT[1:],
                   kind="walk_flat", extra={"walk": name, "nodes": list(walk.nodes)})
    _save(flat_stage)
    return f"walks/{safe}.usda"


def write_usd_library(
    out: str | os.PathLike[str], graph: MotionGraph, clips: Mapping[str, Clip], *,
    walks: Mapping[str, Walk] | None = None, meshes: str | os.PathLike[str] | None = None,
    missing_meshes: str = "error", proxy: bool = True, display: bool = False,
    blends: str = "walks", progress: Callable[[int], None] | None = None,
) -> UsdLibrary:
    """Write the graph library folder ``out`` (layout and fields in the module docstring).

    Parameters
    ----------
    out : path-like
        Folder to create (an existing one is replaced only once the new one is complete).
    graph : MotionGraph
    clips : mapping of clip name to Clip
        The clips of the graph's nodes (e.g. :func:`fvvgraph.graph.frames.load_clips`), one layout.
    walks : mapping of name to Walk, optional
        Each becomes ``walks/<name>.usda`` and ``walks/<name>_flat.usda``. A walk through nodes
        or edges the graph lacks raises :class:`~fvvgraph.errors.GraphError` before anything is
        written.
    meshes : path-like, optional
        Root of per-take FVV mesh folders (see :mod:`fvvgraph.export.usd_meshes`).
    missing_meshes : {'error', 'skip'}
        With ``meshes``: frames the graph's nodes or the walks show without a mesh raise
        :class:`InputError` naming them (``'error'``), or are reported in
        :attr:`UsdLibrary.missing_meshes` (``'skip'``).
    proxy, display : bool
        Capsule proxy mesh; display Points and BasisCurves.
    blends : {'walks', 'all'}
        Bake the cross-fade frames of the transitions the walks take (a large graph has tens of
        thousands of transitions: one small layer each would swamp the folder), or of all.
    progress : callable, optional
        Called with 1 after each layer written.
    """
    pxr()
    if blends not in BLEND_MODES:
        raise InputError(f"blends: expected one of {list(BLEND_MODES)}, got {blends!r}")
    walks = dict(walks or {})
    for walk in walks.values():
        check_walk(graph, walk)
    used = list(dict.fromkeys([d for _, d in graph.nx.nodes(data="clip")]
                              + [c for w in walks.values() for c, _, _ in walk_segments(graph, w)]))
    if not used:
        raise InputError("graph: it has no nodes; nothing to export")
    table = check_clips(graph, clips, used)
    tick = progress or (lambda n: None)
    need = _needed_frames(graph, walks)
    indexes = {}
    missing: dict[str, tuple[int, ...]] = {}
    if meshes is not None:
        from fvvgraph.graph.meshes import bind_meshes

        take_frames: dict[str, set[int]] = {}
        for name in used:
            info = graph.clip(name)
            take_frames.setdefault(info.take_name, set()).update(
                info.take_start + f for f in need.get(name, ()))
        bound = bind_meshes(graph, meshes, table, needed=take_frames, missing=missing_meshes,
                            what="the USD library")
        missing = dict(bound.missing)
        indexes = {name: bound.indexes[graph.clip(name).take_name] for name in used}
    rig = make_rig([table[n] for n in used])
    fps = table[used[0]].fps
    safe = engine_names(used)
    clip_rel = {n: f"clips/{safe[n]}.usd"
                   + ("c" if table[n].n_frames * table[n].n_joints > LARGE_LAYER_SAMPLES else "a")
                for n in used}
    taken = {edge for w in walks.values() for edge in zip(w.nodes[:-1], w.nodes[1:], strict=True)}
    edges = [(u, v) for u, v, d in graph.nx.edges(data=True)
             if d["kind"] == TRANSITION and int(d["blend"]) > 0
             and (blends == "all" or (u, v) in taken)]
    edge_rel = {e: f"transitions/edge_{k}.usda" for k, e in enumerate(edges)}
    # a studio's meshes are megabytes a frame: binary crate, as text they would be ten times that
    mesh_rel = {n: f"meshes/{safe[n]}.usdc" for n in used} if meshes is not None else {}
    target = Path(out)
    with staged_output(target, folder=True) as work:
        for sub in ("clips", "transitions", "walks", "meshes"):
            (work / sub).mkdir()
        _rig_layer(work / "rig.usda", rig, proxy=proxy, display=display,
                   meshes=meshes is not None, fps=fps)
        for name in used:
            clip = table[name]
            _sample_layer(work / clip_rel[name], rig, clip.positions, clip.fps, "clip",
                          source_clip=name, source_frames=np.arange(clip.n_frames),
                          blend_weight=None, display=display, extra={"clip": name})
            tick(1)
        for (u, v), rel in edge_rel.items():
            nv = graph.nx.nodes[v]
            pos = blend_frames(graph, u, v, table)
            _sample_layer(work / rel, rig, pos, table[nv["clip"]].fps, "blend",
                          source_clip=str(nv["clip"]),
                          source_frames=np.arange(int(nv["start"]), int(nv["start"]) + len(pos)),
                          blend_weight=blend_frame_weights(graph, u, v, len(pos)),
                          display=display, extra={"from": u, "to": v})
            tick(1)
        layers = [work / p for p in [*clip_rel.values(), *edge_rel.values()]]
        _manifest(layers, ANIM, work / "clips" / "manifest.usda", fps)
        if display:
            _manifest(layers, _DISPLAY, work / "clips" / "manifest_display.usda", fps)
        for name, rel in mesh_rel.items():
            stage = _new_stage(work / rel, reference=None)
            author_mesh_samples(stage, _FVV, indexes[name], sorted(need.get(name, ())),
                                graph.clip(name).take_start)
            stage_metadata(stage, fps=table[name].fps, n_frames=table[name].n_frames,
                           default_prim=ROOT[1:], kind="fvv_meshes",
                           extra={"clip": name, "take": graph.clip(name).take_name})
            _save(stage)
            tick(1)
        if mesh_rel:
            _manifest([work / p for p in mesh_rel.values()], _FVV,
                      work / "meshes" / "manifest.usda", fps)
        walk_rel = {}
        for name, walk in walks.items():
            walk_rel[name] = _walk_layers(work, name, graph, walk, table, rig, clip_rel,
                                          edge_rel, mesh_rel, display)
            tick(1)
        longest = max(table[n].n_frames for n in used)
        _library_layer(work / "library.usda", graph, clip_rel, edge_rel, walk_rel, walks, fps,
                       longest, fvv=bool(mesh_rel))
        for sub in ("clips", "transitions", "walks", "meshes"):
            if not any((work / sub).iterdir()):
                (work / sub).rmdir()
    return UsdLibrary(
        root=target / "library.usda", rig=target / "rig.usda",
        clips={n: target / p for n, p in clip_rel.items()},
        transitions={e: target / p for e, p in edge_rel.items()},
        walks={n: target / p for n, p in walk_rel.items()},
        flat={n: target / _flat_rel(p, binary=bool(mesh_rel)) for n, p in walk_rel.items()},
        meshes={n: target / p for n, p in mesh_rel.items()}, missing_meshes=missing)
