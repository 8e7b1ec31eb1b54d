"""The studio's reconstruction: re-meshed every frame, dressed, coloured, on its skeleton."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import trimesh

from fvvgraph.clip import Clip
from fvvgraph.errors import InputError
from fvvgraph.graph.meshes import check_alignment
from fvvgraph.graph.surface import surface_distance
from fvvgraph.io.meshseq import read_mesh
from fvvgraph.studio.reconstruct import (
    CLOSED_GAP,
    DEFAULT_PITCH,
    REMESH_TOLERANCE,
    SKIRT_COLOUR,
    posed_surface,
    reconstruct_takes,
)

pytestmark = [pytest.mark.network, pytest.mark.slow]

FRAMES = (2240, 2241, 2262)


@pytest.fixture(scope="module")
def avatar(take: Clip):  # type: ignore[no-untyped-def]
    from fvvgraph.studio.avatar import build_avatar

    return build_avatar(take.layout, take.positions[0])


@pytest.fixture(scope="module")
def delivered(take: Clip, avatar, tmp_path_factory: pytest.TempPathFactory) -> Path:  # type: ignore[no-untyped-def]
    root = tmp_path_factory.mktemp("studio")
    reconstruct_takes({"test": take}, {"test": FRAMES}, root, avatar=avatar, skirt=True)
    return root


def test_a_studios_resolution_and_a_new_topology_every_frame(delivered: Path) -> None:
    meshes = [read_mesh(delivered / "test" / f"frame_{f:06d}.ply") for f in FRAMES]
    for mesh in meshes:
        assert 20_000 <= mesh.n_triangles <= 60_000
        tm = trimesh.Trimesh(mesh.vertices, mesh.faces, process=False)
        assert tm.is_winding_consistent and tm.volume > 0  # wound outwards
        edges = np.sort(tm.edges, axis=1)
        _, shared = np.unique(edges, axis=0, return_counts=True)
        # closed: every edge between two triangles, but where two sheets touch (the skirt on a
        # thigh) surface nets join four at an edge, as a studio's meshing does
        assert (shared % 2 == 0).all() and (shared != 2).mean() < 1e-3
    assert len({m.n_triangles for m in meshes}) == len(meshes)
    skirt = np.array(SKIRT_COLOUR) * 255
    assert (np.abs(meshes[0].colours - skirt).max(axis=1) <= 1).mean() > 0.05  # it wears it


def test_each_mesh_stands_on_its_skeleton(delivered: Path, take: Clip) -> None:
    for f in FRAMES:
        check_alignment(read_mesh(delivered / "test" / f"frame_{f:06d}.ply").vertices,
                        take.positions[f], where=f"frame {f}")


def test_the_remeshed_surface_stays_within_tolerance_of_the_avatar(
        delivered: Path, take: Clip, avatar) -> None:  # type: ignore[no-untyped-def]
    from fvvgraph.studio.reconstruct import _lagged_skirt
    from fvvgraph.studio.secondary import skirt_rest_vertices
    from fvvgraph.studio.skinning import scale_positions

    f = FRAMES[0]
    pos = scale_positions(take.positions[: f + 1], avatar.scale)
    around = int(np.sum(skirt_rest_vertices(avatar)[1] == 0))
    verts, faces, _ = posed_surface(avatar, pos[f:f + 1], _lagged_skirt(avatar, pos, take.fps,
                                                                         [f]), around)
    dressed = verts[0] / avatar.scale
    mesh = read_mesh(delivered / "test" / f"frame_{f:06d}.ply")
    # from the reconstruction to the avatar's pieces: the pieces overlap inside the body (which
    # the reconstruction fills), so the other way has no partner there
    from fvvgraph.graph.surface import point_surface_distances, sample_surface

    on_mesh = sample_surface(mesh.vertices, mesh.faces, 4000, seed=0)
    d = point_surface_distances(on_mesh, dressed, faces) * 1000
    voxel = DEFAULT_PITCH / avatar.scale * 1000
    assert np.median(d) <= REMESH_TOLERANCE * voxel
    # the tail is the webbing the voxels' closing puts across gaps narrower than two voxels
    # (an arm swinging past the torso, the skirt's hem on a thigh)
    assert np.percentile(d, 95) <= CLOSED_GAP * voxel


def test_the_same_takes_give_the_same_bytes(take: Clip, avatar, delivered: Path,  # type: ignore[no-untyped-def]
                                            tmp_path: Path) -> None:
    """Whatever else is asked for, and in two processes."""
    reconstruct_takes({"test": take}, {"test": FRAMES[::2]}, tmp_path, avatar=avatar, skirt=True,
                      workers=2)
    for f in FRAMES[::2]:
        name = f"test/frame_{f:06d}.ply"
        assert (tmp_path / name).read_bytes() == (delivered / name).read_bytes()


def test_the_skirt_moves_the_surface_where_the_skeleton_does_not(
        take: Clip, avatar, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    reconstruct_takes({"test": take}, {"test": FRAMES[:1]}, tmp_path / "bare", avatar=avatar)
    reconstruct_takes({"test": take}, {"test": FRAMES[:1]}, tmp_path / "dressed", avatar=avatar,
                      skirt=True)
    name = f"test/frame_{FRAMES[0]:06d}.ply"
    bare, dressed = read_mesh(tmp_path / "bare" / name), read_mesh(tmp_path / "dressed" / name)
    d = surface_distance(bare.vertices, bare.faces, dressed.vertices, dressed.faces)
    assert d.p95_mm > 30.0


def test_frames_outside_the_take_are_refused(take: Clip, avatar, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(InputError, match=r"take 'test' has frames 0-7183, asked for 7000-7200"):
        reconstruct_takes({"test": take}, {"test": range(7000, 7201)}, tmp_path, avatar=avatar)
    assert not any(tmp_path.iterdir())
