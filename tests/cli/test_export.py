"""``fvvgraph export usd|gltf|godot``: through ``fvvgraph.cli.main``, files in and out."""

from __future__ import annotations

import json
from pathlib import Path

import networkx as nx
import numpy as np
import pytest

from fvvgraph.cli import main
from fvvgraph.clip import Clip, save_clip
from fvvgraph.graph.io import write_graph, write_walk
from fvvgraph.graph.model import CONTINUATION, TRANSITION, ClipInfo, MotionGraph
from fvvgraph.graph.walk import Walk
from fvvgraph.skeleton import SkeletonLayout

LAYOUT = SkeletonLayout("stick", ("Hips", "Spine", "Head", "LLeg", "RLeg"), (-1, 0, 1, 0, 0))


@pytest.fixture
def files(tmp_path: Path, rng: np.random.Generator) -> tuple[Path, Path]:
    base = np.array([[0, 1, 0], [0, 1.4, 0], [0, 1.7, 0], [-0.1, 0.1, 0], [0.1, 0.1, 0.0]])
    infos = []
    for name, frames in (("walk_01", 40), ("stop_02", 30)):
        pos = base + rng.normal(scale=0.02, size=(frames, 5, 3))
        path = save_clip(Clip(pos, np.ones((frames, 5)), 30.0, name, LAYOUT),
                         tmp_path / "clips" / f"{name}.npz")
        infos.append(ClipInfo(name, frames, 30.0, (name[:4],), str(path), 5, "stick"))
    g = nx.DiGraph()
    for clip, a, b in (("walk_01", 0, 20), ("walk_01", 20, 40), ("stop_02", 0, 30)):
        g.add_node(f"{clip}:{a}-{b}", clip=clip, start=a, stop=b, labels=(clip[:4],))
    common = {"cost_per_joint_mm": 1.0, "yaw": 0.3, "offset": (0.2, -0.1)}
    g.add_edge("walk_01:0-20", "walk_01:20-40", kind=CONTINUATION, cost=0.0, blend=0,
               cost_per_joint_mm=0.0, yaw=0.0, offset=(0.0, 0.0))
    g.add_edge("walk_01:20-40", "stop_02:0-30", kind=TRANSITION, cost=0.1, blend=5, **common)
    g.add_edge("stop_02:0-30", "walk_01:0-20", kind=TRANSITION, cost=0.2, blend=0, **common)
    graph = MotionGraph(g, infos)
    graph_path = write_graph(graph, tmp_path / "graph.json")
    walk = Walk(("walk_01:0-20", "walk_01:20-40", "stop_02:0-30", "walk_01:0-20"))
    walk_path = write_walk(walk, tmp_path / "walk.json", graph, graph_path=graph_path)
    return graph_path, walk_path


def test_export_usd_gltf_godot(files: tuple[Path, Path], tmp_path: Path,
                               capsys: pytest.CaptureFixture[str]) -> None:
    from fvvgraph.export import validate_stage

    graph_path, walk_path = files
    out = tmp_path / "usd"
    assert main(["export", "usd", str(graph_path), "--walk", str(walk_path), "--out", str(out),
                 "--display"]) == 0
    assert "walks/walk.usda" in capsys.readouterr().out
    for layer in ("library.usda", "walks/walk.usda", "walks/walk_flat.usda"):
        assert validate_stage(out / layer) == []
    glb = tmp_path / "graph.glb"
    assert main(["export", "gltf", str(graph_path), "--walk", str(walk_path), "--out",
                 str(glb)]) == 0
    import pygltflib

    assert [a.name for a in pygltflib.GLTF2().load(str(glb)).animations] == [
        "walk_01", "stop_02", "walk_walk"]
    tres = tmp_path / "graph.tres"
    assert main(["export", "godot", str(graph_path), "--walk", str(walk_path), "--out",
                 str(tres), "--library", "fvv"]) == 0
    assert 'transitions = ["Start", "walk_01_0-20"' in tres.read_text()


def test_bad_walk_and_unwritable_output_exit_2(files: tuple[Path, Path], tmp_path: Path,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    graph_path, walk_path = files
    doc = json.loads(walk_path.read_text())
    doc["steps"][1]["node"] = "walk_01:20-99"
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(doc))
    out = tmp_path / "out"
    assert main(["export", "usd", str(graph_path), "--walk", str(bad), "--out", str(out)]) == 2
    assert "walk_01:20-99" in capsys.readouterr().err
    assert not out.exists()
    blocker = tmp_path / "blocker"
    blocker.write_text("")
    for kind, name in (("usd", "lib"), ("gltf", "x.glb"), ("godot", "x.tres")):
        assert main(["export", kind, str(graph_path), "--out", str(blocker / name)]) == 2
        assert "blocker" in capsys.readouterr().err
    assert main(["export", "godot", str(graph_path), "--meshes", str(tmp_path),
                 "--out", str(tmp_path / "x.tres")]) == 2
    assert "--meshes is used by 'usd' and 'gltf'" in capsys.readouterr().err
    assert main(["export", "gltf", str(graph_path), "--meshes", str(tmp_path),
                 "--out", str(tmp_path / "x.glb")]) == 2  # a folder without the take's meshes
    assert "no mesh for take frames 0-39" in capsys.readouterr().err
    assert not (tmp_path / "x.glb").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "bad.json", "blocker", "clips", "graph.json", "walk.json"]
