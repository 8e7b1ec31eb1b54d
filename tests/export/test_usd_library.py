"""The USD graph library: clip layers, value-clip walks, flattened walks, graph prims, variants."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from pxr import Sdf, Usd

from fvvgraph.clip import Clip
from fvvgraph.errors import GraphError, InputError
from fvvgraph.export._usd_common import validate_stage
from fvvgraph.export.rig import make_rig
from fvvgraph.export.usd_library import UsdLibrary, write_usd_library
from fvvgraph.export.usd_skel import read_usd_joints
from fvvgraph.graph.frames import walk_frames
from fvvgraph.graph.model import MotionGraph
from fvvgraph.graph.walk import Walk


@pytest.fixture(scope="module")
def library(graph: MotionGraph, graph_clips: dict[str, Clip], walk: Walk,
            tmp_path_factory: pytest.TempPathFactory) -> UsdLibrary:
    out = tmp_path_factory.mktemp("usd") / "library"
    return write_usd_library(out, graph, graph_clips, walks={"demo": walk}, display=True)


def test_every_layer_validates(library: UsdLibrary) -> None:
    layers = sorted(library.root.parent.rglob("*.usda"))
    assert len(layers) >= 10
    for layer in layers:
        assert validate_stage(layer) == [], layer


@pytest.mark.parametrize("which", ["walks", "flat"], ids=["value-clips", "flattened"])
def test_walk_round_trips_the_blended_frames(library: UsdLibrary, graph: MotionGraph,
                                             graph_clips: dict[str, Clip], walk: Walk,
                                             which: str) -> None:
    frames = walk_frames(graph, walk, graph_clips)
    expected = make_rig(list(graph_clips.values())).to_export(frames.blended())
    got, _ = read_usd_joints(getattr(library, which)["demo"])
    assert got.shape == expected.shape
    present = np.isfinite(expected[..., 0])
    assert np.abs(got - expected)[present].max() < 1e-5
    assert (frames.blend_weight > 0).sum() >= 6 + 50, "the walk should cross two blend windows"


def test_every_walk_frame_resolves_to_its_source_clip_and_frame(
        library: UsdLibrary, graph: MotionGraph, graph_clips: dict[str, Clip], walk: Walk) -> None:
    frames = walk_frames(graph, walk, graph_clips)
    stage = Usd.Stage.Open(str(library.walks["demo"]))
    anim = stage.GetPrimAtPath("/Character/Anim")
    clip, frame, weight = (anim.GetAttribute(f"fvvgraph:{n}")
                           for n in ("sourceClip", "sourceFrame", "blendWeight"))
    for t in range(len(frames)):
        assert clip.Get(t) == graph.clips[int(frames.clip[t])].name, t
        assert frame.Get(t) == int(frames.frame[t]), t
        assert weight.Get(t) == pytest.approx(frames.blend_weight[t], abs=1e-6), t
        source = anim.GetAttribute("translations").GetResolveInfo(t).GetSource()
        assert source == Usd.ResolveInfoSourceValueClips
    # clip layers, edge blend layers, and the walk's own layer for the blend that outruns b0
    layers = Usd.ClipsAPI(anim).GetClipAssetPaths()
    assert {Path(p.path).parent.name for p in layers} == {"clips", "transitions", ""}


def test_walk_layer_copies_no_clip_data(library: UsdLibrary) -> None:
    layer = Sdf.Layer.FindOrOpen(str(library.walks["demo"]))
    anim = layer.GetPrimAtPath("/Character/Anim")
    assert anim.specifier == Sdf.SpecifierOver
    assert "translations" not in anim.attributes
    assert layer.GetPrimAtPath("/Character/Skeleton") is None


def test_graph_prims_and_clip_variants(library: UsdLibrary, graph: MotionGraph,
                                       walk: Walk) -> None:
    taken = set(zip(walk.nodes[:-1], walk.nodes[1:], strict=True))
    baked = {(u, v) for u, v in taken if graph.edge(u, v).is_transition and graph.edge(u, v).blend}
    assert baked and set(library.transitions) == baked  # only the walk's transitions are baked
    stage = Usd.Stage.Open(str(library.root))
    nodes = stage.GetPrimAtPath("/Library/Graph/Nodes").GetChildren()
    edges = stage.GetPrimAtPath("/Library/Graph/Transitions").GetChildren()
    assert len(nodes) == graph.nx.number_of_nodes() and len(edges) == graph.nx.number_of_edges()
    by_id = {p.GetAttribute("fvvgraph:id").Get(): p for p in nodes}
    for prim in edges:
        u, v = (prim.GetAttribute(f"fvvgraph:{k}").Get() for k in ("source", "target"))
        e = graph.edge(u, v)
        assert prim.GetAttribute("fvvgraph:cost").Get() == pytest.approx(e.cost)
        assert prim.GetAttribute("fvvgraph:blend").Get() == e.blend
        assert prim.GetRelationship("fvvgraph:to").GetTargets() == [by_id[v].GetPath()]
        assert prim.HasAttribute("fvvgraph:blendLayer") == ((u, v) in baked)
    node = by_id["walk_b:40-120"]
    assert (node.GetAttribute("fvvgraph:start").Get(), node.GetAttribute("fvvgraph:stop").Get()) \
        == (40, 120)
    variants = stage.GetPrimAtPath("/Library/Character").GetVariantSets().GetVariantSet("clip")
    assert variants.GetVariantNames() == ["walk_a", "walk_b"]
    for name in ("walk_a", "walk_b"):
        variants.SetVariantSelection(name)
        anim = stage.GetPrimAtPath("/Library/Character/Anim")
        assert anim.GetAttribute("fvvgraph:sourceClip").Get(0) == name


def test_the_same_library_is_the_same_bytes_wherever_written(
        library: UsdLibrary, graph: MotionGraph, graph_clips: dict[str, Clip], walk: Walk,
        tmp_path: Path) -> None:
    """Every layer, the flattened walks too (whose documentation once named the temporary
    folder they were written in), is byte for byte the same in another folder."""
    again = write_usd_library(tmp_path / "elsewhere" / "library", graph, graph_clips,
                              walks={"demo": walk}, display=True)
    first, second = library.root.parent, again.root.parent
    files = sorted(p.relative_to(first) for p in first.rglob("*") if p.is_file())
    assert files == sorted(p.relative_to(second) for p in second.rglob("*") if p.is_file())
    assert any(p.name.endswith("_flat.usda") for p in files)
    for rel in files:
        assert (first / rel).read_bytes() == (second / rel).read_bytes(), rel


def test_walk_off_the_graph_writes_nothing(graph: MotionGraph, graph_clips: dict[str, Clip],
                                           tmp_path: Path) -> None:
    bad = Walk(("walk_a:0-60", "walk_a:0-999"))
    with pytest.raises(GraphError, match="walk_a:0-999"):
        write_usd_library(tmp_path / "lib", graph, graph_clips, walks={"bad": bad})
    no_edge = Walk(("walk_b:0-40", "walk_a:0-60"))
    with pytest.raises(GraphError, match="no edge"):
        write_usd_library(tmp_path / "lib", graph, graph_clips, walks={"bad": no_edge})
    assert list(tmp_path.iterdir()) == []


def test_an_existing_library_is_replaced_only_when_complete(
        graph: MotionGraph, graph_clips: dict[str, Clip], tmp_path: Path,
        monkeypatch: pytest.MonkeyPatch) -> None:
    out = tmp_path / "lib"
    write_usd_library(out, graph, graph_clips, proxy=False)
    before = sorted(p.relative_to(out) for p in out.rglob("*"))
    import fvvgraph.export.usd_library as module

    def broken(*args: object, **kwargs: object) -> None:
        raise OSError("disk full")

    monkeypatch.setattr(module, "_library_layer", broken)
    with pytest.raises(OSError, match="disk full"):
        write_usd_library(out, graph, graph_clips)
    assert sorted(p.relative_to(out) for p in out.rglob("*")) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["lib"]


def test_missing_clip_is_named(graph: MotionGraph, graph_clips: dict[str, Clip],
                               tmp_path: Path) -> None:
    with pytest.raises(InputError, match="'walk_b' is used by the graph but was not given"):
        write_usd_library(tmp_path / "lib", graph, {"walk_a": graph_clips["walk_a"]})


def test_every_transition_can_be_baked(graph: MotionGraph, graph_clips: dict[str, Clip],
                                       tmp_path: Path) -> None:
    lib = write_usd_library(tmp_path / "all", graph, graph_clips, blends="all")
    every = {(u, v) for u, v, d in graph.nx.edges(data=True)
             if d["kind"] == "transition" and d["blend"] > 0}
    assert set(lib.transitions) == every
    assert all(validate_stage(path) == [] for path in lib.transitions.values())
    with pytest.raises(InputError, match="blends"):
        write_usd_library(tmp_path / "bad", graph, graph_clips, blends="some")
