"""FVV mesh sequences: per-frame OBJ/PLY with changing topology, sequenced like the skeleton."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import trimesh
from numpy.testing import assert_allclose
from pxr import Usd

from fvvgraph.clip import Clip
from fvvgraph.errors import InputError
from fvvgraph.export._usd_common import validate_stage
from fvvgraph.export.usd_library import write_usd_library
from fvvgraph.export.usd_meshes import check_mesh_frames, format_frames, mesh_frames
from fvvgraph.graph.frames import walk_frames
from fvvgraph.graph.model import MotionGraph
from fvvgraph.graph.walk import Walk


def _mesh_of(take: Clip, frame: int) -> trimesh.Trimesh:
    """A body-sized blob on the frame's skeleton whose topology depends on the frame."""
    mesh = trimesh.creation.icosphere(subdivisions=1 + frame % 2, radius=0.3 + 0.001 * (frame % 7))
    mesh.apply_scale([1.0, 3.0, 1.0])  # as tall as the performer: it stands where they stand
    mesh.apply_translation(take.positions[frame].mean(axis=0))
    return mesh


@pytest.fixture(scope="module")
def meshes(take: Clip, graph: MotionGraph, tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("fvv")
    folder = root / "test"
    folder.mkdir()
    for clip in graph.clips:
        for f in range(clip.take_start, clip.take_start + clip.frames):
            suffix = "ply" if f % 3 else "obj"
            _mesh_of(take, f).export(folder / f"frame_{f:06d}.{suffix}")
    return root


def test_walk_shows_the_mesh_of_each_frames_take_frame(
        meshes: Path, take: Clip, graph: MotionGraph, graph_clips: dict[str, Clip], walk: Walk,
        tmp_path: Path) -> None:
    lib = write_usd_library(tmp_path / "lib", graph, graph_clips, walks={"demo": walk},
                            meshes=meshes, proxy=False)
    assert lib.missing_meshes == {}
    for path in [lib.walks["demo"], lib.flat["demo"], *lib.meshes.values()]:
        assert validate_stage(path) == [], path
    frames = walk_frames(graph, walk, graph_clips)
    for which in (lib.walks["demo"], lib.flat["demo"]):
        stage = Usd.Stage.Open(str(which))
        fvv = stage.GetPrimAtPath("/Character/FVV")
        counts = set()
        for t in range(0, len(frames), 7):
            clip = graph.clips[int(frames.clip[t])]
            expected = _mesh_of(take, clip.take_start + int(frames.frame[t]))
            points = np.array(fvv.GetAttribute("points").Get(t))
            assert_allclose(points, expected.vertices, atol=1e-6)
            indices = np.array(fvv.GetAttribute("faceVertexIndices").Get(t))
            assert_allclose(indices, expected.faces.reshape(-1))
            counts.add(len(points))
        assert len(counts) == 2, "the topology changes from frame to frame"


@pytest.mark.parametrize("mode", ["error", "skip"])
def test_missing_mesh_frames_are_named(meshes: Path, graph: MotionGraph,
                                       graph_clips: dict[str, Clip], walk: Walk, tmp_path: Path,
                                       mode: str) -> None:
    partial = tmp_path / "partial" / "test"
    partial.mkdir(parents=True)
    for path in (meshes / "test").iterdir():
        frame = int(path.stem.split("_")[-1])
        if not (1010 <= frame <= 1014 or frame == 2100):
            (partial / path.name).symlink_to(path)
    out = tmp_path / "lib"
    if mode == "error":
        with pytest.raises(InputError, match=r"take 'test': no mesh for take frames 1010-1014, "
                                             r"2100 \(6 frames needed by the USD library"):
            write_usd_library(out, graph, graph_clips, walks={"demo": walk},
                              meshes=partial.parent)
        assert not out.exists()
    else:
        lib = write_usd_library(out, graph, graph_clips, walks={"demo": walk},
                                meshes=partial.parent, missing_meshes=mode)
        assert lib.missing_meshes == {"test": (*range(1010, 1015), 2100)}
        assert validate_stage(lib.walks["demo"]) == []


def test_mesh_index_and_messages(tmp_path: Path) -> None:
    folder = tmp_path / "take"
    folder.mkdir()
    trimesh.creation.box().export(folder / "a_0001.obj")
    trimesh.creation.box().export(folder / "b_1.ply")
    with pytest.raises(InputError, match="frame 1 has two meshes"):
        mesh_frames(tmp_path, "take")
    assert format_frames([9, 3, 4, 5]) == "3-5, 9"
    empty = mesh_frames(tmp_path, "absent")
    with pytest.raises(InputError, match="expected one of \\['error', 'skip'\\], got 'ignore'"):
        check_mesh_frames(empty, [1], missing="ignore")
    assert check_mesh_frames(empty, [2, 1], missing="skip") == [1, 2]
