"""The virtual studio's "reconstruction": per-frame meshes of the avatar in clothes, re-meshed.

A studio's reconstruction delivers one mesh per frame, made afresh each frame from the cameras:
its vertices and triangles have nothing to do with the last frame's. :func:`reconstruct_takes`
makes such meshes for the frames a plan pays for, from the takes' skeletons:

1. the avatar (:mod:`fvvgraph.studio.avatar`) is skinned over the frame's pose, with the skirt's
   spring-lagged secondary motion (:mod:`fvvgraph.studio.secondary`, simulated over the take
   from :data:`SKIRT_WARM_UP` seconds before the frames wanted, so the hem swings as it did on
   the day) where asked;
2. the posed surface is voxelised at ``pitch`` in a grid fixed in the world: points sampled on
   it mark the voxels it passes through, the voxels enclosed by them are filled (a visual hull
   fills what cameras cannot see into, as here), and the occupancy is smoothed by a Gaussian of
   one voxel;
3. the smoothed occupancy's half level is extracted by *surface nets*: one vertex per grid cell
   the surface crosses (the mean of its edges' crossings), a quad per crossed grid edge, split
   into two triangles; the level lies one to two voxels outside the surface (the voxels it
   passes through, and the dilation that closes them), so each vertex is then moved in along its
   normal to a quarter voxel outside the surface points beside it (a sheet such as the skirt
   keeps half a voxel of thickness). At the default pitch (16 mm) the avatar in a skirt comes
   out with 30–40k triangles a frame, a studio's resolution.

Like a studio's, the reconstruction closes narrow gaps: where two parts of the surface come
within :data:`CLOSED_GAP` voxels (an arm swinging past the torso, the skirt's hem on a thigh),
the dilation that closes the voxels' surface joins them with a web.

Colours are per vertex, from what the surface point beside it wears
(:func:`~fvvgraph.studio.avatar.clothing_colours`, the skirt in :data:`SKIRT_COLOUR`). The
re-meshed surface stands within :data:`REMESH_TOLERANCE` voxels of the posed avatar's (over
95 % of a convex surface's area, over half of a body's, whose webs lie farther), which is the
tolerance the surface-distance tests hold it to.

The performer is skinned at the avatar's height (1.72 m) and the mesh scaled back by
``1 / avatar.scale``, so it stands exactly where the take's skeleton stands, in the take's own
size. Same takes, frames and seed ⇒ the same files, byte for byte.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from fvvgraph.clip import Clip
from fvvgraph.errors import InputError
from fvvgraph.studio.avatar import Avatar

__all__ = ["CLOSED_GAP", "DEFAULT_PITCH", "REMESH_TOLERANCE", "SKIRT_COLOUR", "SKIRT_WARM_UP",
           "Reconstruction", "posed_surface", "reconstruct_takes", "remesh", "surface_nets",
           "surface_sampler"]

#: Voxel size of the re-meshing, metres (before scaling back to the take's size).
DEFAULT_PITCH = 0.016
#: How far the re-meshed surface may stand from the posed avatar's over 95 % of its area, in
#: voxels: a quarter voxel by construction, plus the surface nets' own wobble (a sphere comes
#: out at 0.27 voxels at its 95th percentile), more at creases the smoothing rounds.
REMESH_TOLERANCE = 0.5
#: Gaps narrower than this many voxels are closed (webbed) by the re-meshing.
CLOSED_GAP = 2.0
#: Seconds of the take the skirt is simulated over before the frames wanted: its slowest ring
#: (the hem, about 0.7 Hz at damping 0.25) loses all but 2 % of where it started in 4 s, so the
#: hem swings as it did on the day without simulating the whole take.
SKIRT_WARM_UP = 4.0
#: The skirt's fabric, RGB in [0, 1].
SKIRT_COLOUR = (0.62, 0.16, 0.22)

#: Voxel offsets within two of a voxel, nearest first (a re-meshed vertex lies within about
#: one and a half voxels of the points it was made from).
_NEIGHBOURS = sorted((np.array((i, j, k)) for i in range(-2, 3) for j in range(-2, 3)
                      for k in range(-2, 3)), key=lambda o: (int(o @ o), tuple(o)))
_SAMPLE_SPACING = 0.5  # surface sample spacing, voxels: no voxel the surface crosses is missed
_SHEET = 0.25  # half a sheet's thickness, voxels


def _skirt_faces(rings: int, around: int) -> np.ndarray:
    r, a = np.meshgrid(np.arange(rings - 1), np.arange(around), indexing="ij")
    v0 = r * around + a
    v1 = r * around + (a + 1) % around
    v2 = v0 + around
    v3 = v1 + around
    quads = np.stack([v0, v2, v3, v1], axis=-1).reshape(-1, 4)
    return np.concatenate([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]])


def posed_surface(avatar: Avatar, positions: np.ndarray, skirt: np.ndarray | None = None,
                  skirt_around: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The avatar posed on ``positions (F, J, 3)`` (scaled), with the skirt's vertices.

    Returns
    -------
    vertices : (F, V', 3) float64, metres
    faces : (T', 3) int64
    colours : (V', 3) float32, RGB in [0, 1]
    """
    from fvvgraph.studio.avatar import clothing_colours
    from fvvgraph.studio.skinning import skin

    body = skin(avatar, positions)
    colours = clothing_colours(avatar)
    faces = np.asarray(avatar.faces, dtype=np.int64)
    if skirt is None:
        return body, faces, colours
    rings = skirt.shape[1] // skirt_around
    skirt_faces = _skirt_faces(rings, skirt_around) + body.shape[1]
    return (np.concatenate([body, skirt], axis=1), np.concatenate([faces, skirt_faces]),
            np.concatenate([colours, np.tile(np.array(SKIRT_COLOUR, dtype=np.float32),
                                              (skirt.shape[1], 1))]))


def surface_sampler(vertices: np.ndarray, faces: np.ndarray, spacing: float,
                    rng: np.random.Generator) -> Any:
    """A fixed set of surface points of a fixed-topology mesh, as a sparse matrix.

    Points are drawn uniformly over each triangle, as many as its area at ``vertices`` (the
    bind pose) over ``spacing²`` plus one; ``sampler @ posed_vertices`` puts them on any pose
    of the same mesh (each point keeps its triangle and barycentric coordinates), so a
    sequence is sampled by one sparse product a frame. The mesh's own vertices come first.

    Returns
    -------
    scipy.sparse.csr_matrix of shape (V + N, V)
    """
    from scipy import sparse

    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    tri = v[f]
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    count = np.ceil(area / (spacing * spacing)).astype(np.int64) + 1
    which = np.repeat(np.arange(len(f)), count)
    u, w = rng.random((2, len(which)))
    flip = u + w > 1.0
    u[flip], w[flip] = 1.0 - u[flip], 1.0 - w[flip]
    n = len(which)
    rows = np.concatenate([np.arange(len(v)), np.repeat(np.arange(n) + len(v), 3)])
    cols = np.concatenate([np.arange(len(v)), f[which].reshape(-1)])
    vals = np.concatenate([np.ones(len(v)), np.stack([1.0 - u - w, u, w], axis=1).reshape(-1)])
    return sparse.csr_matrix((vals, (rows, cols)), shape=(len(v) + n, len(v)))


def surface_nets(field: np.ndarray, origin: np.ndarray, pitch: float
                 ) -> tuple[np.ndarray, np.ndarray]:
    """The zero level of ``field`` as a triangle mesh (naive surface nets).

    Parameters
    ----------
    field : (X, Y, Z) float
        Positive inside; every border voxel must be outside (negative).
    origin : (3,) float, metres
        World position of voxel ``(0, 0, 0)``.
    pitch : float, metres

    Returns
    -------
    vertices : (V, 3) float64, metres
        One per grid cell the level crosses: the mean of its edges' crossings.
    faces : (T, 3) int64
        Two triangles per crossed grid edge, counter-clockwise seen from outside.
    """
    f = np.asarray(field, dtype=np.float64)
    inside = f > 0
    cells = np.array(f.shape) - 1
    n_cells = int(np.prod(cells))
    around, crossings, edge_cells = [], [], []
    for axis in range(3):
        lo = [slice(None)] * 3
        hi = [slice(None)] * 3
        lo[axis], hi[axis] = slice(0, -1), slice(1, None)
        crossed = inside[tuple(lo)] != inside[tuple(hi)]
        idx = np.argwhere(crossed)  # (E, 3) the lower end of each crossed edge
        a, b = f[tuple(lo)][crossed], f[tuple(hi)][crossed]
        point = idx.astype(np.float64)
        point[:, axis] += a / (a - b)
        # the four cells sharing the edge: the edge's lower end minus 0/1 on the other axes
        others = [k for k in range(3) if k != axis]
        ring = np.repeat(idx[:, None, :], 4, axis=1)
        ring[:, 1:3, others[0]] -= 1
        ring[:, 2:4, others[1]] -= 1
        flat = np.ravel_multi_index(ring.reshape(-1, 3).T, cells).reshape(-1, 4)
        around.append(flat.reshape(-1))
        crossings.append(np.repeat(point, 4, axis=0))
        # the quad winds counter-clockwise seen from outside: inside at the lower end means the
        # outward normal points along +axis; (z, x) is the right-handed pair about y
        up = inside[tuple(lo)][crossed] != (axis == 1)
        edge_cells.append(np.where(up[:, None], flat, flat[:, ::-1]))
    cell_of = np.concatenate(around)
    point_of = np.concatenate(crossings)
    counts = np.bincount(cell_of, minlength=n_cells).astype(np.float64)
    sums = np.stack([np.bincount(cell_of, weights=point_of[:, d], minlength=n_cells)
                     for d in range(3)], axis=1)
    active = np.flatnonzero(counts)
    vertex_of = np.full(n_cells, -1, dtype=np.int64)
    vertex_of[active] = np.arange(len(active))
    vertices = sums[active] / counts[active, None]
    vertices = np.asarray(origin, dtype=np.float64) + vertices * pitch
    quads = vertex_of[np.concatenate(edge_cells)]
    faces = np.concatenate([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]])
    return vertices, faces


def remesh(points: np.ndarray, pitch: float, colours: np.ndarray | None = None
           ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """Re-mesh the surface that dense ``points`` lie on (closed parts filled, open sheets
    thickened) at ``pitch``.

    Parameters
    ----------
    points : (N, 3) float, metres
        Samples of the surface at most about half a voxel apart (:func:`surface_sampler`).
    pitch : float, metres
    colours : (N, C) array, optional
        A colour per point: each new vertex takes the colour of a point in the nearest voxel
        (of those within two) that holds one.

    Returns
    -------
    vertices : (V', 3) float64, metres
    faces : (T', 3) int64
    colours : (V', C) or None
    """
    from scipy import ndimage

    margin = 3  # the dilation's voxel and the smoothing's two
    lo = np.floor(points.min(axis=0) / pitch) - margin  # a grid fixed in the world
    hi = np.floor(points.max(axis=0) / pitch) + margin + 1
    shape = (hi - lo + 1).astype(np.int64)
    cell = np.floor(points / pitch).astype(np.int64) - lo.astype(np.int64)
    shell = np.zeros(tuple(shape), dtype=bool)
    shell[cell[:, 0], cell[:, 1], cell[:, 2]] = True
    shell = ndimage.binary_dilation(shell, structure=ndimage.generate_binary_structure(3, 1))
    outside, _ = ndimage.label(~shell)
    solid = outside != outside[0, 0, 0]
    field = ndimage.gaussian_filter(solid.astype(np.float32), sigma=1.0, truncate=2.0) - 0.5
    field[[0, -1], :, :] = field[:, [0, -1], :] = field[:, :, [0, -1]] = -0.5
    vertices, faces = surface_nets(field, (lo + 0.5) * pitch, pitch)
    holder = np.full(tuple(shape), -1, dtype=np.int64)
    holder[cell[:, 0], cell[:, 1], cell[:, 2]] = np.arange(len(points))
    at = np.floor(vertices / pitch).astype(np.int64) - lo.astype(np.int64)
    found = np.full(len(vertices), -1, dtype=np.int64)
    left = np.arange(len(vertices))
    for offset in _NEIGHBOURS:
        c = np.minimum(np.maximum(at[left] + offset, 0), shape - 1)
        hit = holder[c[:, 0], c[:, 1], c[:, 2]]
        found[left] = hit
        left = left[hit < 0]
        if not len(left):
            break
    found = np.maximum(found, 0)
    # The voxels hold the surface plus a voxel of dilation: the level comes out one to two
    # voxels outside it. Each vertex is moved in along its normal onto the tangent plane of the
    # point found beside it, short of it by a quarter voxel, so a sheet (the skirt) keeps half a
    # voxel of thickness and a body's surface ends within a quarter voxel of where it was.
    from fvvgraph.io.meshseq import vertex_normals

    normals = vertex_normals(vertices, faces).astype(np.float64)
    outside = np.einsum("ij,ij->i", vertices - points[found], normals)
    vertices = vertices - np.maximum(outside - _SHEET * pitch, 0.0)[:, None] * normals
    return vertices, faces, None if colours is None else np.asarray(colours)[found]


@dataclass(frozen=True)
class Reconstruction:
    """What :func:`reconstruct_takes` wrote.

    Attributes
    ----------
    root : Path
        The ``MESHES`` folder.
    files : mapping of take to tuple of Path
    triangles : (N,) int
        Triangles of each mesh written, in write order.
    bytes : int
        Bytes written.
    secondary : tuple of str
        Takes given the skirt.
    """

    root: Path
    files: Mapping[str, tuple[Path, ...]]
    triangles: np.ndarray
    bytes: int
    secondary: tuple[str, ...]

    @property
    def frames(self) -> int:
        return sum(len(v) for v in self.files.values())


def _lagged_skirt(avatar: Avatar, positions: np.ndarray, fps: float, wanted: list[int]
                  ) -> np.ndarray:
    """The skirt at the ``wanted`` frames, each run of them simulated from
    :data:`SKIRT_WARM_UP` seconds before it (the springs forget where they started)."""
    from fvvgraph.studio.secondary import skirt_vertices

    warm = round(SKIRT_WARM_UP * fps)
    runs: list[list[int]] = []
    for f in wanted:
        if runs and f - runs[-1][-1] <= warm:
            runs[-1].append(f)
        else:
            runs.append([f])
    out = []
    for run in runs:
        first = max(0, run[0] - warm)
        lagged = skirt_vertices(avatar, positions[first: run[-1] + 1], fps)
        out.append(lagged[np.asarray(run) - first])
    return np.concatenate(out)


def _write_frame(path: Path, points: np.ndarray, pitch: float, colours: np.ndarray,
                 scale: float) -> tuple[Path, int]:
    from fvvgraph.io.meshseq import vertex_normals, write_mesh

    vertices, faces, vertex_colours = remesh(points, pitch, colours)
    vertices = vertices / scale  # back to the take's own size, on its skeleton
    write_mesh(path, vertices, faces, colours=vertex_colours,
               normals=vertex_normals(vertices, faces))
    return path, len(faces)


def _run(function: Callable[..., Any], jobs: Iterable[tuple[Any, ...]], workers: int
         ) -> Iterable[Any]:
    """``function(*job)`` for each job, in order; in ``workers`` processes when above 1 (each
    frame is independent, so the files are the same either way)."""
    if workers <= 1:
        for job in jobs:
            yield function(*job)
        return
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    # spawned, not forked: the caller may hold threads (a player's reader, a GL driver's)
    with ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn")) as pool:
        pending: list[Any] = []
        for job in jobs:
            pending.append(pool.submit(function, *job))
            if len(pending) >= 2 * workers:
                yield pending.pop(0).result()
        for future in pending:
            yield future.result()


def _colour_bytes(colours: np.ndarray) -> np.ndarray:
    return np.clip(np.rint(np.asarray(colours) * 255.0), 0, 255).astype(np.uint8)


def reconstruct_takes(takes: Mapping[str, Clip], frames: Mapping[str, Iterable[int]],
                      out: str | os.PathLike[str], *, avatar: Avatar | None = None,
                      skirt: Iterable[str] | bool = False, pitch: float = DEFAULT_PITCH,
                      seed: int = 0, workers: int = 1,
                      progress: Callable[[int], None] | None = None) -> Reconstruction:
    """Write the reconstructed meshes of ``frames`` of each take: ``out/<take>/frame_NNNNNN.ply``.

    Parameters
    ----------
    takes : mapping of take name to Clip
        Each captured take whole (its frames are take frames), of the mocap rig's layout.
    frames : mapping of take name to take frames
        What to reconstruct (e.g. :func:`fvvgraph.graph.meshes.needed_take_frames`).
    out : path
        The ``MESHES`` folder (created; the take folders in it are replaced whole, atomically).
    avatar : Avatar, optional
        Default: built on the first take's first frame.
    skirt : bool or iterable of take names
        Give the performer the spring-lagged skirt (all takes, or the named ones).
    pitch : float, metres
        Re-meshing voxel size at the avatar's height.
    seed : int
        Seeds the surface samples (one set per take).
    workers : int
        Processes re-meshing frames at once (the files are the same for any number). They are
        spawned, so above 1 the calling program's main module must be safe to import (its work
        under ``if __name__ == "__main__":``, as ``fvvgraph``'s own are).
    progress : callable, optional
        Called with 1 per mesh written.
    """
    from fvvgraph.export._usd_common import staged_output
    from fvvgraph.studio.avatar import build_avatar
    from fvvgraph.studio.secondary import Skirt, skirt_rest_vertices
    from fvvgraph.studio.skinning import scale_positions

    if not pitch > 0:
        raise InputError(f"reconstruct: 'pitch' must be > 0 metres, got {pitch!r}")
    unknown = sorted(set(frames) - set(takes))
    if unknown:
        raise InputError(f"reconstruct: frames asked of takes {unknown}, which are not given "
                         f"(takes: {sorted(takes)})")
    if avatar is None:
        first = takes[next(iter(takes))]
        avatar = build_avatar(first.layout, first.positions[0])
    dressed = set(takes) if skirt is True else set() if skirt is False else set(skirt)
    tick = progress or (lambda n: None)
    files: dict[str, tuple[Path, ...]] = {}
    triangles: list[int] = []
    written = 0
    root = Path(out)
    root.mkdir(parents=True, exist_ok=True)
    for take_index, (name, wanted) in enumerate(frames.items()):
        clip = takes[name]
        wanted = sorted(set(int(f) for f in wanted))
        if not wanted:
            continue
        if wanted[0] < 0 or wanted[-1] >= clip.n_frames:
            raise InputError(f"reconstruct: take '{name}' has frames 0-{clip.n_frames - 1}, "
                             f"asked for {wanted[0]}-{wanted[-1]}")
        pos = scale_positions(clip.positions[: wanted[-1] + 1], avatar.scale)
        around = 0
        lagged = None
        if name in dressed:
            _, ring = skirt_rest_vertices(avatar, Skirt())
            around = int(np.sum(ring == 0))
            lagged = _lagged_skirt(avatar, pos, clip.fps, wanted)
        verts, faces, colours = posed_surface(avatar, pos[wanted], lagged, around)
        bind, _, _ = posed_surface(avatar, pos[wanted[:1]], None if lagged is None
                                   else lagged[:1], around)
        sampler = surface_sampler(bind[0], faces, _SAMPLE_SPACING * pitch,
                                  np.random.default_rng([int(seed), take_index]))
        point_colours = _colour_bytes(sampler @ colours)
        paths = []
        with staged_output(root / name, folder=True) as work:
            jobs = ((work / f"frame_{f:06d}.ply", sampler @ verts[k], pitch, point_colours,
                     avatar.scale) for k, f in enumerate(wanted))
            for path, count in _run(_write_frame, jobs, workers):
                written += path.stat().st_size
                triangles.append(count)
                paths.append(root / name / path.name)
                tick(1)
        files[name] = tuple(paths)
    return Reconstruction(root, files, np.array(triangles, dtype=np.int64), written,
                          tuple(sorted(dressed & set(frames))))
