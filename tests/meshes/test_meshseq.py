"""Mesh files as a studio delivers them: the fast binary PLY, trimesh for the rest, bad files."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import trimesh
from numpy.testing import assert_allclose, assert_array_equal

from fvvgraph.errors import InputError
from fvvgraph.io.meshseq import (
    check_mesh_frames,
    mesh_frames,
    read_mesh,
    vertex_normals,
    write_mesh,
)


@pytest.fixture
def sphere() -> trimesh.Trimesh:
    return trimesh.creation.icosphere(subdivisions=2, radius=0.4)


def test_written_ply_reads_back_exactly(sphere: trimesh.Trimesh, tmp_path: Path) -> None:
    colours = (np.arange(len(sphere.vertices) * 3) % 251).reshape(-1, 3).astype(np.uint8)
    normals = vertex_normals(sphere.vertices, sphere.faces)
    path = write_mesh(tmp_path / "frame_000007.ply", sphere.vertices, sphere.faces,
                      colours=colours, normals=normals)
    mesh = read_mesh(path)
    assert_array_equal(mesh.vertices, sphere.vertices.astype(np.float32))
    assert_array_equal(mesh.faces, sphere.faces)
    assert_array_equal(mesh.colours, colours)
    assert_array_equal(mesh.normals, normals)
    # trimesh reads the same file to the same surface
    other = trimesh.load(path, process=False)
    assert_allclose(other.vertices, mesh.vertices)


def test_normals_point_out_of_a_sphere(sphere: trimesh.Trimesh) -> None:
    n = vertex_normals(sphere.vertices, sphere.faces)
    assert_allclose(np.linalg.norm(n, axis=1), 1.0, rtol=1e-5)
    assert (np.einsum("ij,ij->i", n, sphere.vertices) > 0).all()


@pytest.mark.parametrize("suffix", ["obj", "ply"], ids=["obj", "ascii-ply"])
def test_other_files_go_through_trimesh(sphere: trimesh.Trimesh, tmp_path: Path,
                                        suffix: str) -> None:
    path = tmp_path / f"frame_3.{suffix}"
    if suffix == "ply":
        path.write_bytes(trimesh.exchange.ply.export_ply(sphere, encoding="ascii"))
    else:
        sphere.export(path)
    mesh = read_mesh(path)
    assert mesh.n_triangles == len(sphere.faces)
    assert_allclose(np.sort(mesh.vertices, axis=0), np.sort(sphere.vertices, axis=0), atol=1e-6)


def test_a_truncated_ply_names_the_file(sphere: trimesh.Trimesh, tmp_path: Path) -> None:
    path = write_mesh(tmp_path / "f_1.ply", sphere.vertices, sphere.faces)
    path.write_bytes(path.read_bytes()[:-20])
    with pytest.raises(InputError, match=r"f_1\.ply: truncated PLY"):
        read_mesh(path)


def test_faces_past_the_vertices_are_refused(tmp_path: Path) -> None:
    path = write_mesh(tmp_path / "f_2.ply", np.zeros((3, 3)), np.array([[0, 1, 5]]))
    with pytest.raises(InputError, match=r"f_2\.ply: a face indexes vertex 5 of 3"):
        read_mesh(path)


def test_index_by_take_frame_and_missing_frames_named(sphere: trimesh.Trimesh,
                                                      tmp_path: Path) -> None:
    for f in (10, 11, 13):
        write_mesh(tmp_path / "walk" / f"frame_{f:06d}.ply", sphere.vertices, sphere.faces)
    index = mesh_frames(tmp_path, "walk")
    assert sorted(index.files) == [10, 11, 13]
    assert check_mesh_frames(index, range(10, 15), missing="skip") == [12, 14]
    with pytest.raises(InputError, match=r"take 'walk': no mesh for take frames 12, 14"):
        check_mesh_frames(index, range(10, 15))
    (tmp_path / "walk" / "copy_11.ply").write_bytes(b"")
    with pytest.raises(InputError, match="frame 11 has two meshes"):
        mesh_frames(tmp_path, "walk")
