"""Meshes built once: outward winding, proxy capsules per bone, round caps at any bone length."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from fvvgraph.errors import InputError
from fvvgraph.player.geometry import (
    TriangleMesh,
    bone_radii,
    grid_lines,
    proxy_mesh,
    sphere_mesh,
    stick_mesh,
)
from fvvgraph.player.renderer import bone_matrices
from fvvgraph.skeleton import BODY_25, COCO_17, SkeletonLayout


def _outward_fraction(vertices: np.ndarray, faces: np.ndarray, centres: np.ndarray) -> float:
    tri = vertices[faces]
    normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    return float(np.mean(np.einsum("ij,ij->i", normal, tri.mean(axis=1) - centres) > 0))


@pytest.mark.parametrize("mesh", [sphere_mesh(1), sphere_mesh(2)], ids=["ico1", "ico2"])
def test_sphere_is_unit_and_wound_outwards(mesh: TriangleMesh) -> None:
    assert_allclose(np.linalg.norm(mesh.vertices, axis=1), 1.0, rtol=1e-6)
    assert _outward_fraction(mesh.vertices, mesh.faces, np.zeros(3)) == 1.0


def test_stick_spans_zero_to_one_and_faces_outwards() -> None:
    mesh = stick_mesh(8)
    assert mesh.n_triangles == 16
    assert_allclose(sorted(set(mesh.vertices[:, 1].round(6))), [0.0, 1.0])
    centres = mesh.vertices[mesh.faces].mean(axis=1) * [0.0, 1.0, 0.0]
    assert _outward_fraction(mesh.vertices, mesh.faces, centres) == 1.0


def test_proxy_mesh_has_one_capsule_per_bone() -> None:
    mesh = proxy_mesh(BODY_25)
    bones = mesh.bone.astype(int)
    assert sorted(set(bones)) == list(range(len(BODY_25.bones)))
    assert set(mesh.end_weight.tolist()) == {0.0, 1.0}
    per_bone = np.bincount(bones)
    assert (per_bone == per_bone[0]).all()
    # every offset lies on its cap's sphere
    assert_allclose(np.linalg.norm(mesh.offsets, axis=1), mesh.radii[bones], rtol=1e-5)
    assert mesh.faces.max() < len(mesh.offsets)
    assert proxy_mesh(BODY_25) is proxy_mesh(BODY_25)  # built once


def test_bone_radii_follow_joint_names() -> None:
    radii = dict(zip([(BODY_25.joints[a], BODY_25.joints[b]) for a, b in BODY_25.bones],
                     bone_radii(BODY_25), strict=True))
    assert radii[("MidHip", "Neck")] > radii[("LHip", "LKnee")] > radii[("LElbow", "LWrist")]
    assert radii[("LAnkle", "LBigToe")] == pytest.approx(0.03)
    unknown = SkeletonLayout("odd", ("a", "b"), (-1, 0))
    assert_allclose(bone_radii(unknown), [0.04])


def test_proxy_of_a_layout_without_bones_is_refused() -> None:
    with pytest.raises(InputError, match="no bones"):
        proxy_mesh(SkeletonLayout("dot", ("a",), (-1,)))


@settings(max_examples=40, deadline=None)
@given(start=st.lists(st.floats(-3, 3), min_size=3, max_size=3),
       axis=st.lists(st.floats(-1, 1), min_size=3, max_size=3).filter(
           lambda v: float(np.linalg.norm(v)) > 0.05))
def test_capsule_surface_keeps_its_radius_for_any_bone(start: list[float], axis: list[float]
                                                       ) -> None:
    """Placed by its bone matrix, every capsule vertex is one radius from the bone segment."""
    layout = SkeletonLayout("one", ("LHip", "LKnee"), (-1, 0))
    mesh = proxy_mesh(layout)
    joints = np.array([start, np.add(start, axis)])
    m = bone_matrices(joints, np.array([[0, 1]]))[0].astype(np.float64)  # [column, row]
    world = (mesh.offsets @ m[:3, :3] + m[3, :3]
             + mesh.end_weight[:, None] * m[1, 3] * m[1, :3])
    a, b = joints
    t = np.clip((world - a) @ (b - a) / np.dot(b - a, b - a), 0.0, 1.0)
    dist = np.linalg.norm(world - (a + t[:, None] * (b - a)), axis=1)
    assert_allclose(dist, mesh.radii[0], rtol=1e-3, atol=1e-5)


def test_bone_matrices_collapse_missing_bones() -> None:
    joints = np.array([[0.0, 0.0, 0.0], [np.nan, 0.0, 0.0], [0.0, 1.0, 0.0]])
    m = bone_matrices(joints, np.array([[0, 1], [0, 2]]))
    assert (m[0] == 0).all()
    assert_allclose(m[1, 1], [0.0, 1.0, 0.0, 1.0])  # direction +Y, length 1
    assert_allclose(np.linalg.det(m[1, :3, :3].astype(float)), 1.0, rtol=1e-6)


def test_grid_lines_are_on_the_floor() -> None:
    lines = grid_lines(2.0, 0.5)
    assert lines.shape == (2 * 2 * 9, 3)
    assert (lines[:, 1] == 0).all()
    assert np.abs(lines[:, [0, 2]]).max() == pytest.approx(2.0)
    with pytest.raises(InputError, match="spacing"):
        grid_lines(2.0, 0.0)


def test_layouts_without_hips_still_get_proxies() -> None:
    mesh = proxy_mesh(COCO_17)
    assert sorted(set(mesh.bone.astype(int))) == list(range(len(COCO_17.bones)))


def test_capsules_are_wound_outwards() -> None:
    layout = SkeletonLayout("one", ("LHip", "LKnee"), (-1, 0))
    mesh = proxy_mesh(layout)
    world = mesh.offsets + mesh.end_weight[:, None] * [0.0, 0.7, 0.0]  # a 0.7 m bone along +Y
    tri_y = world[mesh.faces].mean(axis=1)[:, 1]
    centres = np.zeros((len(mesh.faces), 3))
    centres[:, 1] = np.clip(tri_y, 0.0, 0.7)
    assert _outward_fraction(world, mesh.faces, centres) == 1.0


def test_vertex_normals_point_out_of_a_closed_mesh() -> None:
    import trimesh

    from fvvgraph.player.geometry import vertex_normals

    sphere = trimesh.creation.icosphere(subdivisions=2, radius=0.3)
    centre = np.array([0.5, 1.0, -0.2])
    normals = vertex_normals(sphere.vertices + centre, sphere.faces)
    radial = sphere.vertices / np.linalg.norm(sphere.vertices, axis=1, keepdims=True)
    assert normals.dtype == np.float32
    np.testing.assert_allclose(np.linalg.norm(normals, axis=1), 1.0, atol=1e-6)
    assert np.min(np.sum(normals * radial, axis=1)) > 0.98
    # a vertex on no face gets a unit normal all the same
    lone = vertex_normals(np.vstack([sphere.vertices, [[9.0, 9.0, 9.0]]]), sphere.faces)
    np.testing.assert_allclose(lone[-1], [0.0, 1.0, 0.0])
