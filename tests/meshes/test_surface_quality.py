"""Every transition checked at the cut on its surfaces, beside the skeleton's jump."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from fvvgraph.cli import main
from fvvgraph.clip import Clip
from fvvgraph.graph.meshes import bind_meshes
from fvvgraph.graph.model import MotionGraph
from fvvgraph.graph.roots import RootTransform
from fvvgraph.graph.surface_quality import measure_surface_cuts
from fvvgraph.io.meshseq import read_mesh, write_mesh

pytestmark = pytest.mark.network


def test_every_transition_is_measured_at_its_cut(graph: MotionGraph, clips: dict[str, Clip],
                                                 meshes: Path) -> None:
    cuts = measure_surface_cuts(graph, clips, bind_meshes(graph, meshes, clips))
    assert len(cuts) == 3 and cuts.measured.all()
    row = cuts.source.index("walk_a:45-90")
    # a1 ends the clip: the source's next frame is its last (clip frame 89, take frame 1089)
    assert cuts.source_frame[row] == ("test", 1089) and cuts.target_frame[row] == ("test", 2000)
    assert (cuts.surface_mean_mm > 0).all() and (cuts.surface_p95_mm >= cuts.surface_mean_mm).all()


def test_the_target_mesh_laid_on_the_source_measures_zero(graph: MotionGraph,
                                                          clips: dict[str, Clip], meshes: Path,
                                                          tmp_path: Path) -> None:
    """Replace the target's mesh by the source's next one moved by the edge's inverse: the floor
    transform lays it back exactly (to float32 rounding)."""
    root = tmp_path / "m"
    shutil.copytree(meshes, root)
    u, v = "walk_b:40-90", "walk_a:0-45"
    edge = graph.edge(u, v)
    source = read_mesh(root / "test" / "frame_002089.ply")
    back = RootTransform(edge.yaw, *edge.offset).inverse().apply(source.vertices)
    write_mesh(root / "test" / "frame_001000.ply", back, source.faces)
    cuts = measure_surface_cuts(graph, clips, bind_meshes(graph, root, clips), edges=[(u, v)])
    assert cuts.surface_p95_mm[0] < 1e-3


def test_a_known_rise_gives_at_most_that_rise(graph: MotionGraph, clips: dict[str, Clip],
                                              meshes: Path, tmp_path: Path) -> None:
    """The same lay-back, lifted 40 mm: no point is farther than 40 mm (the soles and the
    crown are that far), a wall is nearer."""
    root = tmp_path / "m"
    shutil.copytree(meshes, root)
    u, v = "walk_b:40-90", "walk_a:0-45"
    edge = graph.edge(u, v)
    source = read_mesh(root / "test" / "frame_002089.ply")
    back = RootTransform(edge.yaw, *edge.offset).inverse().apply(source.vertices)
    # within the alignment tolerance, so it is measured rather than refused
    write_mesh(root / "test" / "frame_001000.ply", back + np.array([0.0, 0.04, 0.0]), source.faces)
    cuts = measure_surface_cuts(graph, clips, bind_meshes(graph, root, clips), edges=[(u, v)])
    assert 20.0 < cuts.surface_p95_mm[0] <= 40.0 + 0.01
    assert cuts.surface_mean_mm[0] < cuts.surface_p95_mm[0]


def test_quality_reports_surfaces_and_gates_them(graph_files: Path, meshes: Path,
                                                 tmp_path: Path,
                                                 capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "q.json"
    assert main(["quality", str(graph_files), "--meshes", str(meshes), "--json", str(out),
                 "--require", "surface[max]<=1000", "--require", "kept>=0"]) == 0
    text = capsys.readouterr().out
    assert "at the cut on the surfaces (3 transitions" in text
    assert "all 2 requirement(s) hold" in text
    figures = json.loads(out.read_text())["figures"]["surface"]
    assert figures["measured"] == 3 and len(figures["per_transition"]["surface_p95_mm"]) == 3
    worst = max(figures["per_transition"]["surface_p95_mm"])
    assert main(["quality", str(graph_files), "--meshes", str(meshes),
                 "--require", f"surface[max]<={worst / 2:.3f}"]) == 3
    assert f"surface[max] is {worst:g}"[:18] in capsys.readouterr().err


def test_flags_where_surface_and_skeleton_disagree(graph: MotionGraph, clips: dict[str, Clip],
                                                   meshes: Path) -> None:
    bound = bind_meshes(graph, meshes, clips)
    cuts = measure_surface_cuts(graph, clips, bound)
    # limits between the two figures of one transition flag it, either way round
    k = 0
    low, high = sorted((cuts.jump_mm[k], cuts.surface_p95_mm[k]))
    middle = (low + high) / 2
    flagged = measure_surface_cuts(graph, clips, bound, jump_limit_mm=middle,
                                   surface_limit_mm=middle).flagged
    assert flagged[k]
    quiet = measure_surface_cuts(graph, clips, bound, jump_limit_mm=10 * high,
                                 surface_limit_mm=10 * high).flagged
    assert not quiet.any()


def test_a_surface_requirement_needs_meshes(graph_files: Path,
                                            capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["quality", str(graph_files), "--require", "surface<=30"]) == 2
    assert "give --meshes DIR" in capsys.readouterr().err
    assert main(["quality", str(graph_files), "--meshes", "x", "--require",
                 "surface_flagged[max]<=0"]) == 2
    assert "takes no [statistic]" in capsys.readouterr().err


def test_the_figures_are_the_same_every_run(graph: MotionGraph, clips: dict[str, Clip],
                                            meshes: Path) -> None:
    bound = bind_meshes(graph, meshes, clips)
    a = measure_surface_cuts(graph, clips, bound)
    b = measure_surface_cuts(graph, clips, bound)
    assert np.array_equal(a.surface_p95_mm, b.surface_p95_mm)
