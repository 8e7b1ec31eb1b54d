"""Meshes bound to the graph: every planned frame has its mesh, standing on its skeleton."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from fvvgraph.cli import main
from fvvgraph.clip import Clip
from fvvgraph.errors import InputError
from fvvgraph.graph.meshes import bind_meshes, needed_take_frames
from fvvgraph.graph.model import MotionGraph
from fvvgraph.io.meshseq import read_mesh, write_mesh

pytestmark = pytest.mark.network


def _copy(meshes: Path, to: Path) -> Path:
    shutil.copytree(meshes, to)
    return to


def test_every_planned_frame_is_bound(graph: MotionGraph, clips: dict[str, Clip],
                                      meshes: Path) -> None:
    bound = bind_meshes(graph, meshes, clips)
    need = needed_take_frames(graph)["test"]
    # the nodes' frames and the blends' handles past them (8 frames, the longest blend)
    assert set(range(1000, 1090)) | set(range(2000, 2090)) <= set(need)
    assert bound.frames == len(need) and bound.missing == {}
    assert bound.path("walk_b", 3) == meshes / "test" / "frame_002003.ply"


def test_a_missing_frame_names_take_and_frame(graph: MotionGraph, clips: dict[str, Clip],
                                              meshes: Path, graph_files: Path, tmp_path: Path,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    root = _copy(meshes, tmp_path / "m")
    (root / "test" / "frame_002017.ply").unlink()
    with pytest.raises(InputError, match=r"take 'test': no mesh for take frames 2017 "):
        bind_meshes(graph, root, clips)
    bound = bind_meshes(graph, root, clips, missing="skip")
    assert bound.missing == {"test": (2017,)}
    out = tmp_path / "q.json"
    status = main(["quality", str(graph_files), "--meshes", str(root), "--json", str(out)])
    assert status == 2
    assert "take 'test': no mesh for take frames 2017 " in capsys.readouterr().err
    assert not out.exists()  # nothing written


@pytest.mark.parametrize("how", ["shifted", "centimetres"], ids=["shifted", "centimetres"])
def test_a_misaligned_mesh_is_refused_with_the_offset(graph: MotionGraph,
                                                      clips: dict[str, Clip], meshes: Path,
                                                      tmp_path: Path, how: str) -> None:
    root = _copy(meshes, tmp_path / "m")
    path = root / "test" / "frame_001030.ply"
    mesh = read_mesh(path)
    moved = (mesh.vertices + np.array([0.75, 0.0, 0.0]) if how == "shifted"
             else mesh.vertices * 100.0)
    write_mesh(path, moved, mesh.faces)
    expected = (r"frame_001030\.ply: take 'test' frame 1030: the mesh stands 0\.7\d m from its "
                r"skeleton \(centroid offset x=\+0\.7\d\d "
                if how == "shifted" else r"frame_001030\.ply: take 'test' frame 1030: the mesh")
    with pytest.raises(InputError, match=expected):
        bind_meshes(graph, root, clips)


def test_meshes_of_another_graph_are_refused(graph: MotionGraph, clips: dict[str, Clip],
                                             meshes: Path) -> None:
    from fvvgraph.graph.surface_quality import measure_surface_cuts

    bound = bind_meshes(graph, meshes, clips)
    other = MotionGraph(graph.nx.copy(), list(graph.clips))
    with pytest.raises(InputError, match="bound to another graph"):
        measure_surface_cuts(other, clips, bound)
