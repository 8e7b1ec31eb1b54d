"""Capsule proxy meshes: real triangle capsules per bone, rigidly bound to the bone's joint."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from fvvgraph.clip import Clip
from fvvgraph.errors import InputError
from fvvgraph.export.proxy import proxy_mesh
from fvvgraph.export.rig import make_rig


def _segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    ab = b - a
    t = np.clip(((p - a) @ ab) / (ab @ ab), 0.0, 1.0)
    return np.linalg.norm(p - (a + t[:, None] * ab), axis=1)


def test_one_closed_capsule_per_bone_around_its_bone(take: Clip) -> None:
    rig = make_rig(take.slice(0, 10))
    mesh = proxy_mesh(rig, sections=6)
    bones = rig.bones()
    assert len(np.unique(mesh.joints)) == len({p for p, _ in bones})
    whole = trimesh.Trimesh(mesh.vertices, mesh.faces, process=False)
    parts = whole.split(only_watertight=False)
    assert len(parts) == len(bones)
    assert all(part.is_watertight and part.volume > 0 for part in parts)
    # every vertex lies one capsule radius from a bone of the joint it is bound to
    rest = rig.rest_positions
    for parent in np.unique(mesh.joints):
        verts = mesh.vertices[mesh.joints == parent]
        d = np.min([_segment_distance(verts, rest[p], rest[c]) for p, c in bones if p == parent],
                   axis=0)
        lengths = [np.linalg.norm(rest[c] - rest[p]) for p, c in bones if p == parent]
        assert d.max() <= 0.06 + 1e-9
        assert d.min() >= min(0.012, 0.15 * min(lengths)) * 0.9
    assert np.allclose(np.linalg.norm(mesh.normals, axis=1), 1.0)


@pytest.mark.parametrize(("radius", "sections", "message"),
                         [(0.0, 8, "'radius'"), (float("nan"), 8, "'radius'"), (None, 2, "'sections'")],
                         ids=["zero-radius", "nan-radius", "two-sections"])
def test_bad_parameters_are_named(take: Clip, radius: float | None, sections: int,
                                  message: str) -> None:
    with pytest.raises(InputError, match=message):
        proxy_mesh(make_rig(take.slice(0, 2)), radius=radius, sections=sections)
