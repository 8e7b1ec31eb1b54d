"""The rendered performer: the MakeHuman body stands where the mocap skeleton stands, its face,
hair and dress are where a pose model looks for them, and it renders the same every time."""

from __future__ import annotations

import numpy as np
import pytest

from fvvgraph.errors import InputError
from fvvgraph.skeleton import BODY_25


@pytest.fixture(scope="module")
def person(avatar, makehuman_body):
    from fvvgraph.studio.person import build_person

    return build_person(avatar, makehuman_body)


def _segment_distance(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    ab = b - a
    t = np.clip((points - a) @ ab / (ab @ ab), 0.0, 1.0)
    return np.linalg.norm(points - (a + t[:, None] * ab), axis=1)


def test_the_posed_body_stands_where_its_skeleton_stands(person, walk) -> None:
    from fvvgraph.studio.person import pose_person

    meshes = pose_person(person, walk)
    layout = person.layout
    dominant = np.argmax(person.weights, axis=1)
    checked = 0
    for j, child in enumerate(person.main_child):
        rows = np.flatnonzero(dominant == j)
        if child < 0 or layout.parents[j] < 0 or rows.size < 50:
            continue
        # each vertex keeps its distance to the bone it rides on: the flesh follows the bone
        rest = _segment_distance(person.vertices[rows], person.rest_joints[j],
                                 person.rest_joints[child])
        for f in (0, len(walk) // 2, len(walk) - 1):
            posed = _segment_distance(meshes[f, rows], walk[f, j], walk[f, child])
            assert np.median(np.abs(posed - rest)) < 0.012, layout.joints[j]
            assert np.max(posed) < 0.25, layout.joints[j]
        checked += 1
    assert checked >= 14
    # the body's height and floor are the skeleton's: head above the Head joint, soles on the
    # floor the toes stand on
    head, toe = layout.index("Head"), layout.index("LeftToe")
    assert np.all(meshes[:, :, 1].max(axis=1) > walk[:, head, 1])
    assert np.all(meshes[:, :, 1].min(axis=1) < walk[:, toe, 1] + 0.05)


def test_its_face_is_in_front_and_its_left_on_the_left(person, avatar, walk) -> None:
    from fvvgraph.studio._body import _body_axes
    from fvvgraph.studio.avatar import REQUIRED_JOINTS
    from fvvgraph.studio.person import person_landmarks, pose_person
    from fvvgraph.studio.skinning import landmark_positions

    lms = person_landmarks(person, walk, pose_person(person, walk))
    capsule = landmark_positions(avatar, walk)
    idx = {n: person.layout.index(n) for n in REQUIRED_JOINTS}
    lateral, _, forward = _body_axes(walk, idx)
    head = walk[:, idx["Head"]]
    for name in ("Nose", "LEye", "REye"):
        k = BODY_25.index(name)
        assert np.all(np.sum((lms[:, k] - head) * forward, axis=1) > 0.03), name
    for left, right in (("LEye", "REye"), ("LEar", "REar")):
        gap = lms[:, BODY_25.index(left)] - lms[:, BODY_25.index(right)]
        assert np.all(np.sum(gap * lateral, axis=1) > 0.02), left
    for side, name in (("L", "Left"), ("R", "Right")):
        ankle = lms[:, BODY_25.index(f"{side}Ankle")]
        along = walk[:, idx[f"{name}Toe"]] - walk[:, idx[f"{name}Foot"]]
        for point, ahead in (("BigToe", True), ("SmallToe", True), ("Heel", False)):
            rel = lms[:, BODY_25.index(side + point)] - ankle
            assert np.all(np.linalg.norm(rel, axis=1) < 0.25), side + point
            assert np.all((np.sum(rel * along, axis=1) > 0) == ahead), side + point
    # the surface landmarks lie near the capsule avatar's: the same person, another body
    near = np.linalg.norm(lms - capsule, axis=-1)
    assert np.median(near) < 0.05


def test_bad_poses_are_refused(person) -> None:
    from fvvgraph.studio.person import pose_person

    bad = np.zeros((2, person.layout.n_joints, 3))
    bad[1, 3] = np.nan
    with pytest.raises(InputError, match="positions"):
        pose_person(person, bad)


def test_front_and_back_differ_and_renders_repeat(person, avatar) -> None:
    """Standing upright (the take's first frame), the camera in front sees a face (skin below
    the hair), the one behind sees hair; the same frame renders to the same bytes."""
    from fvvgraph.evaluation.render import STUDIO_BACKDROP, snapshot_views, view_camera_of
    from fvvgraph.player.context import create_context
    from fvvgraph.player.renderer import Renderer
    from fvvgraph.player.scene import BodyMesh, make_scene
    from fvvgraph.studio.person import OUTFIT, pose_person
    from fvvgraph.studio.rig import cylinder_rig

    cams = list(cylinder_rig(12).values())
    frame = avatar.bind_positions[None]
    mesh = pose_person(person, frame)[0]
    views = snapshot_views(frame[0], person.layout, cams)
    size = (384, 384)
    context = create_context()
    try:
        with Renderer(context, size) as renderer:
            def draw(k: int) -> np.ndarray:
                view, _ = view_camera_of(cams[k], size)
                return renderer.render(make_scene(
                    frame[0], person.layout, view, mode="mesh",
                    body=BodyMesh(mesh, person.faces, person.colours),
                    backdrop=STUDIO_BACKDROP))

            front, back = draw(views["front"]), draw(views["back"])
            again = draw(views["front"])
    finally:
        context.release()
    assert np.array_equal(front, again)

    def skin_share(image: np.ndarray) -> float:
        """Of the top eighth of the silhouette (the head), the share of skin-coloured pixels:
        the skin's hue, brighter than the darkest shading of skin (hair is darker)."""
        fg = np.abs(image.astype(int) - image[0, 0].astype(int)).sum(axis=2) > 24
        rows = np.flatnonzero(fg.any(axis=1))
        top = rows.min() + int(0.12 * (rows.max() - rows.min()))
        head = image[rows.min():top][fg[rows.min():top]].astype(float) / 255.0
        skin = np.array(OUTFIT["skin"])
        chroma = head / np.maximum(head.sum(axis=1, keepdims=True), 1e-6)
        hue = np.linalg.norm(chroma - skin / skin.sum(), axis=1) < 0.05
        return float(np.mean(hue & (head.mean(axis=1) > 0.25 * skin.mean())))

    assert skin_share(front) > 0.4
    assert skin_share(back) < 0.5 * skin_share(front)
