"""Surface distance with known answers: the same surface, a known offset, a re-meshed copy."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from numpy.testing import assert_allclose

from fvvgraph.graph.surface import point_surface_distances, sample_surface, surface_distance


@pytest.fixture(scope="module")
def sphere() -> trimesh.Trimesh:
    return trimesh.creation.icosphere(subdivisions=4, radius=0.5)


def test_the_same_surface_is_zero_apart(sphere: trimesh.Trimesh) -> None:
    d = surface_distance(sphere.vertices, sphere.faces, sphere.vertices, sphere.faces)
    assert d.max_mm < 1e-9


def test_the_same_surface_meshed_apart_is_zero_apart() -> None:
    """A plane in two triangulations (2 and 8 triangles): every point lies on the other."""
    square = np.array([[0, 0, 0], [1, 0, 0], [1, 0, 1], [0, 0, 1]], dtype=float)
    two = np.array([[0, 2, 1], [0, 3, 2]])
    grid = np.array([[x, 0, z] for z in (0, 0.5, 1) for x in (0, 0.5, 1)], dtype=float)
    eight = np.array([[0, 3, 1], [1, 3, 4], [1, 4, 2], [2, 4, 5], [3, 6, 4], [4, 6, 7],
                      [4, 7, 5], [5, 7, 8]])
    assert surface_distance(square, two, grid, eight).max_mm < 1e-9


@pytest.mark.parametrize("offset_mm", [5.0, 25.0, 80.0], ids=["5mm", "25mm", "80mm"])
def test_an_offset_along_the_normals_gives_that_offset(sphere: trimesh.Trimesh,
                                                       offset_mm: float) -> None:
    bigger = sphere.vertices * (1.0 + offset_mm / 500.0)
    d = surface_distance(sphere.vertices, sphere.faces, bigger, sphere.faces)
    # the triangles' planes sit a hair inside the vertices' sphere: at most 0.2 % of the offset
    assert_allclose([d.mean_mm, d.p95_mm, d.max_mm], offset_mm, rtol=2e-3)


def test_a_point_off_a_triangle_measures_to_its_nearest_edge() -> None:
    tri = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], dtype=float)
    points = np.array([[0.2, 0.2, 0.3], [2.0, 0.0, 0.0], [-1.0, -1.0, 0.0], [0.5, 0.5, 1.0]])
    d = point_surface_distances(points, tri, np.array([[0, 1, 2]]))
    assert_allclose(d, [0.3, 1.0, np.sqrt(2.0), 1.0])


def test_samples_are_seeded_and_uniform_over_the_area(sphere: trimesh.Trimesh) -> None:
    a = sample_surface(sphere.vertices, sphere.faces, 20000, seed=4)
    assert np.array_equal(a, sample_surface(sphere.vertices, sphere.faces, 20000, seed=4))
    # uniform over a sphere: each half-space holds half the points
    for axis in range(3):
        assert abs(np.mean(a[:, axis] > 0) - 0.5) < 0.02


def test_a_remeshed_copy_stays_within_the_remeshing_tolerance(sphere: trimesh.Trimesh) -> None:
    from fvvgraph.studio.reconstruct import REMESH_TOLERANCE, remesh, surface_sampler

    pitch = 0.02
    sampler = surface_sampler(sphere.vertices, sphere.faces, 0.5 * pitch,
                              np.random.default_rng(1))
    vertices, faces, _ = remesh(sampler @ sphere.vertices, pitch)
    d = surface_distance(sphere.vertices, sphere.faces, vertices, faces)
    assert d.p95_mm <= REMESH_TOLERANCE * pitch * 1000
    assert d.mean_mm > 0.1 * pitch * 1000  # the copy is a different surface, not the same one
