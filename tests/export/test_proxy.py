"""Capsule proxy meshes: real triangle capsules per bone, rigidly bound to the bone's joint."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from fvvgraph.clip import Clip
from fvvgraph.errors import InputError
from fvvgraph.export.proxy import proxy_mesh
from fvvgraph.export.rig import make_rig
from fvvgraph.proxy_body import bone_radius, pose_body, proxy_body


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
    # each capsule is bound to one joint, and all its vertices lie one radius from one of that
    # joint's bones (its axis), the radius the proxy body gives that bone by its joints' names
    labels = trimesh.graph.connected_component_labels(whole.face_adjacency, len(mesh.faces))
    rest = rig.rest_positions
    names = [rig.layout.joints[i] for i in rig.order]
    for label in np.unique(labels):
        vertices = np.unique(mesh.faces[labels == label])
        owner = np.unique(mesh.joints[vertices])
        assert owner.shape == (1,)
        fits = []
        for p, c in bones:
            if p == owner[0]:
                d = _segment_distance(mesh.vertices[vertices], rest[p], rest[c])
                expected = bone_radius(names[p], names[c])
                fits.append(np.abs(d - expected).max())
        assert min(fits) < 1e-9
    assert np.allclose(np.linalg.norm(mesh.normals, axis=1), 1.0)


@pytest.mark.parametrize(("radius", "sections", "message"),
                         [(0.0, 8, "'radius'"), (float("nan"), 8, "'radius'"),
                          (None, 2, "'sections'")],
                         ids=["zero-radius", "nan-radius", "two-sections"])
def test_bad_parameters_are_named(take: Clip, radius: float | None, sections: int,
                                  message: str) -> None:
    with pytest.raises(InputError, match=message):
        proxy_mesh(make_rig(take.slice(0, 2)), radius=radius, sections=sections)


def test_the_export_body_is_the_preview_body_at_rest(take: Clip) -> None:
    """What a designer previews is what the engine receives: the player's capsules, posed at
    the rig's rest, are the exported mesh's vertices."""
    rig = make_rig(take.slice(0, 10))
    exported = proxy_mesh(rig)
    layout = take.layout
    preview = proxy_body(layout)
    rest = rig.to_layout(rig.rest_positions)
    bones = np.asarray(layout.bones)
    posed, _ = pose_body(preview, rest[bones[:, 0]], rest[bones[:, 1]])
    assert exported.vertices.shape == posed.shape
    ordered = lambda v: v[np.lexsort(np.round(v, 9).T)]  # noqa: E731
    np.testing.assert_allclose(ordered(exported.vertices), ordered(posed), atol=1e-6)
