"""Distance between two surfaces of any topology: a symmetric Chamfer distance, point to surface.

Each mesh is sampled at ``n`` points spread uniformly over its area, drawn from a generator
seeded by ``seed`` alone (so the same mesh always gives the same points, and a mesh against
itself gives exactly 0). Each point's distance is to the other *surface* (the closest point on
its triangles), not to the other's samples, so the figure does not depend on how finely either
is sampled or meshed: a re-meshed copy of a surface measures the re-meshing's own deviation.

The closest triangle is searched among the :data:`CANDIDATES` whose centroids are nearest to the
point (a k-d tree over centroids); for a point within a few triangle sizes of the surface that
holds the true closest triangle, and farther away the error is a fraction of a triangle's size
relative to a distance already large.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fvvgraph.errors import InputError

__all__ = ["CANDIDATES", "SurfaceDistance", "point_surface_distances", "sample_surface",
           "surface_distance"]

#: Triangles (nearest by centroid) tested for each point's closest point.
CANDIDATES = 8


@dataclass(frozen=True)
class SurfaceDistance:
    """Symmetric surface distance between two meshes, millimetres.

    Attributes
    ----------
    mean_mm : float
        Mean over both meshes' samples of the distance to the other surface (the symmetric
        Chamfer distance).
    p95_mm : float
        95th percentile over both meshes' samples: where the surfaces part most, over 5 % of
        their area (a skirt's hem, an arm).
    max_mm : float
    """

    mean_mm: float
    p95_mm: float
    max_mm: float


def _check(vertices: np.ndarray, faces: np.ndarray, name: str) -> tuple[np.ndarray, np.ndarray]:
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    if v.ndim != 2 or v.shape[1] != 3 or f.ndim != 2 or f.shape[1] != 3 or not len(f):
        raise InputError(f"surface distance: {name} must be (V, 3) vertices and (T, 3) faces, "
                         f"got {v.shape} and {f.shape}")
    if f.min() < 0 or f.max() >= len(v):
        raise InputError(f"surface distance: {name}'s faces index past its {len(v)} vertices")
    return v, f


def sample_surface(vertices: np.ndarray, faces: np.ndarray, n: int, seed: int = 0) -> np.ndarray:
    """``n`` points uniformly over a mesh's area, ``(n, 3) float64`` metres (seeded by ``seed``).

    Parameters
    ----------
    vertices : (V, 3) float, metres
    faces : (T, 3) int
    n : int
    seed : int
    """
    v, f = _check(vertices, faces, "the mesh")
    tri = v[f]
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    total = area.sum()
    if not total > 0:
        raise InputError("surface distance: the mesh has no area")
    rng = np.random.default_rng(int(seed))
    which = np.searchsorted(np.cumsum(area) / total, rng.random(int(n)), side="right")
    which = np.minimum(which, len(f) - 1)
    u, w = rng.random((2, int(n)))
    flip = u + w > 1.0
    u[flip], w[flip] = 1.0 - u[flip], 1.0 - w[flip]
    t = tri[which]
    return t[:, 0] + u[:, None] * (t[:, 1] - t[:, 0]) + w[:, None] * (t[:, 2] - t[:, 0])


def _segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    ab = b - a
    t = np.einsum("...k,...k->...", p - a, ab) / np.maximum(np.einsum("...k,...k->...", ab, ab),
                                                             1e-300)
    t = np.clip(t, 0.0, 1.0)
    return np.linalg.norm(p - (a + t[..., None] * ab), axis=-1)


def _triangle_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Distance from points to triangles, broadcast over leading axes (all ``(..., 3)``)."""
    n = np.cross(b - a, c - a)
    nn = np.einsum("...k,...k->...", n, n)
    safe = np.maximum(nn, 1e-300)
    d = np.einsum("...k,...k->...", p - a, n)
    q = p - (d / safe)[..., None] * n  # p projected onto the plane
    # inside when q is on the inner side of every edge
    inside = ((np.einsum("...k,...k->...", np.cross(b - a, q - a), n) >= 0)
              & (np.einsum("...k,...k->...", np.cross(c - b, q - b), n) >= 0)
              & (np.einsum("...k,...k->...", np.cross(a - c, q - c), n) >= 0) & (nn > 0))
    plane = np.abs(d) / np.sqrt(safe)
    edges = np.minimum(np.minimum(_segment_distance(p, a, b), _segment_distance(p, b, c)),
                       _segment_distance(p, c, a))
    return np.where(inside, plane, edges)


def point_surface_distances(points: np.ndarray, vertices: np.ndarray, faces: np.ndarray
                            ) -> np.ndarray:
    """Distance from each point to a mesh's surface.

    Parameters
    ----------
    points : (N, 3) float, metres
    vertices : (V, 3) float, metres
    faces : (T, 3) int

    Returns
    -------
    (N,) float64, metres.
    """
    from scipy.spatial import cKDTree

    v, f = _check(vertices, faces, "the mesh")
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    tri = v[f]
    k = min(CANDIDATES, len(f))
    _, near = cKDTree(tri.mean(axis=1)).query(p, k=k)
    near = np.asarray(near).reshape(len(p), k)
    t = tri[near]  # (N, k, 3, 3)
    d = _triangle_distance(p[:, None, :], t[:, :, 0], t[:, :, 1], t[:, :, 2])
    return d.min(axis=1)


def surface_distance(a_vertices: np.ndarray, a_faces: np.ndarray, b_vertices: np.ndarray,
                     b_faces: np.ndarray, *, samples: int = 4000, seed: int = 0
                     ) -> SurfaceDistance:
    """Symmetric Chamfer distance between surfaces ``a`` and ``b`` (any topologies).

    Parameters
    ----------
    a_vertices, b_vertices : (V, 3) float, metres
    a_faces, b_faces : (T, 3) int
    samples : int
        Points drawn on each surface.
    seed : int
        Seeds both surfaces' samples.
    """
    if int(samples) < 1:
        raise InputError(f"surface distance: 'samples' must be positive, got {samples!r}")
    pa = sample_surface(a_vertices, a_faces, samples, seed)
    pb = sample_surface(b_vertices, b_faces, samples, seed)
    d = np.concatenate([point_surface_distances(pa, b_vertices, b_faces),
                        point_surface_distances(pb, a_vertices, a_faces)]) * 1000.0
    return SurfaceDistance(float(d.mean()), float(np.percentile(d, 95)), float(d.max()))
