"""Offscreen rendering (EGL): the figure lands where its joints project; modes, HUD, determinism."""

from __future__ import annotations

import numpy as np
import pytest
from _figures import pose

from fvvgraph.errors import InputError
from fvvgraph.player.renderer import Renderer
from fvvgraph.player.scene import Scene, ViewCamera
from fvvgraph.skeleton import BODY_25, COCO_17, SkeletonLayout

SIZE = (240, 180)
CAMERA = ViewCamera(eye=(0.8, 1.3, 3.6), target=(0.0, 1.0, 0.0))


def _scene(joints: np.ndarray, mode: str = "skeleton", hud: tuple[str, ...] = (),
           layout: SkeletonLayout = BODY_25) -> Scene:
    return Scene(joints, layout, CAMERA, mode=mode, hud=hud)


def _figure_mask(renderer: Renderer, scene: Scene) -> np.ndarray:
    """Pixels where the figure is: the frame differs from the same scene with no joints."""
    empty = Scene(np.full_like(scene.joints, np.nan), scene.layout, scene.camera, mode=scene.mode,
                  grid_origin=scene.grid_origin)
    diff = np.abs(renderer.render(scene).astype(int) - renderer.render(empty).astype(int))
    return diff.max(axis=2) > 24


def _near(mask: np.ndarray, uv: np.ndarray, radius: int) -> np.ndarray:
    """For each pixel position, whether the mask has a pixel within ``radius``."""
    out = []
    for x, y in np.round(uv).astype(int):
        window = mask[max(y - radius, 0):y + radius + 1, max(x - radius, 0):x + radius + 1]
        out.append(bool(window.any()))
    return np.array(out)


def test_every_joint_is_drawn_where_it_projects(renderer: Renderer) -> None:
    scene = _scene(pose())
    mask = _figure_mask(renderer, scene)
    uv = CAMERA.project(scene.joints, SIZE)
    assert _near(mask, uv, 2).all()
    ys, xs = np.nonzero(mask)
    # nothing drawn far from the skeleton: the mask's box hugs the projected joints
    assert xs.min() >= uv[:, 0].min() - 6 and xs.max() <= uv[:, 0].max() + 6
    assert ys.min() >= uv[:, 1].min() - 6 and ys.max() <= uv[:, 1].max() + 6


def test_sides_have_their_colours(renderer: Renderer) -> None:
    image = renderer.render(_scene(pose()))
    uv = np.round(CAMERA.project(pose(), SIZE)).astype(int)
    lx, ly = uv[BODY_25.index("LWrist")]
    rx, ry = uv[BODY_25.index("RWrist")]
    left, right = image[ly, lx].astype(int), image[ry, rx].astype(int)
    assert left[2] > left[0] + 40  # blue
    assert right[0] > right[2] + 40  # orange


def test_proxy_capsules_cover_more_than_the_skeleton(renderer: Renderer) -> None:
    skeleton = _figure_mask(renderer, _scene(pose(), "skeleton"))
    proxy = _figure_mask(renderer, _scene(pose(), "proxy"))
    assert proxy.sum() > 1.8 * skeleton.sum()
    # the skeleton lies inside the proxy's silhouette (a pixel of slack for the sticks' edges)
    grown = proxy.copy()
    grown[1:] |= proxy[:-1]
    grown[:-1] |= proxy[1:]
    grown[:, 1:] |= proxy[:, :-1]
    grown[:, :-1] |= proxy[:, 1:]
    assert (skeleton & grown).sum() >= 0.95 * skeleton.sum()


def test_proxy_thigh_is_as_wide_as_its_capsule(renderer: Renderer) -> None:
    camera = ViewCamera(eye=(0.0, 0.8, 3.0), target=(0.0, 0.8, 0.0))
    joints = np.full((BODY_25.n_joints, 3), np.nan)
    joints[BODY_25.index("LHip")] = (0.0, 1.0, 0.0)
    joints[BODY_25.index("LKnee")] = (0.0, 0.55, 0.0)
    scene = Scene(joints, BODY_25, camera, mode="proxy")
    mask = _figure_mask(renderer, scene)
    mid = np.round(camera.project(np.array([0.0, 0.775, 0.0]), SIZE)).astype(int)
    width_px = mask[mid[1]].sum()
    edge = camera.project(np.array([[0.065, 0.775, 0.0], [-0.065, 0.775, 0.0]]), SIZE)
    expected = abs(edge[0, 0] - edge[1, 0])  # thigh radius 0.065 m seen from 3 m
    assert width_px == pytest.approx(expected, abs=2.5)


def test_missing_joints_and_their_bones_are_left_out(renderer: Renderer) -> None:
    joints = pose()
    wrist = BODY_25.index("LWrist")
    uv = CAMERA.project(joints, SIZE)
    joints[wrist] = np.nan
    for mode in ("skeleton", "proxy"):
        mask = _figure_mask(renderer, _scene(joints, mode))
        assert not _near(mask, uv[wrist:wrist + 1], 1)[0], mode
        assert _near(mask, uv[BODY_25.index("LElbow"):BODY_25.index("LElbow") + 1], 2)[0], mode


def test_hud_draws_text_top_left_only(renderer: Renderer) -> None:
    plain = renderer.render(_scene(pose()))
    with_hud = renderer.render(_scene(pose(), hud=("clip walk_01 frame 12", "next: cut")))
    changed = np.abs(plain.astype(int) - with_hud.astype(int)).max(axis=2) > 0
    ys, xs = np.nonzero(changed)
    assert changed.sum() > 200
    assert xs.max() < SIZE[0] * 0.75 and ys.max() < SIZE[1] * 0.3
    # the text itself is bright on the dark panel
    assert with_hud[changed].max() > 200


def test_renders_are_identical_run_to_run(renderer: Renderer) -> None:
    scene = _scene(pose(True), "proxy", hud=("same",))
    assert np.array_equal(renderer.render(scene), renderer.render(scene))


def test_msaa_and_layout_switches(gl_context: object) -> None:
    with Renderer(gl_context, SIZE, samples=4) as msaa:  # type: ignore[arg-type]
        a = msaa.render(_scene(pose()))
        coco = pose()[[BODY_25.index(n) for n in COCO_17.joints]]
        b = msaa.render(_scene(coco, layout=COCO_17))
    assert a.shape == b.shape == (SIZE[1], SIZE[0], 3)
    assert not np.array_equal(a, b)


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"size": (0, 10)}, "size"), ({"size": (10, 10), "samples": 3}, "samples")],
    ids=["size", "samples"])
def test_bad_renderer_settings_are_refused(gl_context: object, kwargs: dict, match: str) -> None:
    with pytest.raises(InputError, match=match):
        Renderer(gl_context, **kwargs)  # type: ignore[arg-type]


def test_ground_grid_is_drawn_under_the_figure_and_fades_away(renderer: Renderer) -> None:
    from fvvgraph.player.renderer import BACKGROUND

    empty = renderer.render(_scene(np.full((BODY_25.n_joints, 3), np.nan)))
    background = np.round(np.array(BACKGROUND) * 255)
    lines = np.abs(empty.astype(int) - background).max(axis=2) > 12
    feet = np.round(CAMERA.project(np.array([0.0, 0.0, 0.0]), SIZE)).astype(int)
    near = lines[feet[1] - 20:feet[1] + 20, feet[0] - 30:feet[0] + 30]
    assert near.mean() > 0.05  # grid lines around the figure's feet
    horizon = CAMERA.project(np.array([0.0, 0.0, -40.0]), SIZE)[1]
    assert not lines[: int(horizon) - 2].any()  # nothing above the far floor


def _box(centre: tuple[float, float, float], half: float) -> tuple[np.ndarray, np.ndarray]:
    """A cube's 8 corners and 12 triangles, counter-clockwise seen from outside (trimesh's)."""
    import trimesh

    box = trimesh.creation.box(extents=(2 * half,) * 3)
    return np.asarray(box.vertices) + np.asarray(centre), np.asarray(box.faces)


def test_a_body_mesh_is_drawn_where_it_projects_in_its_colours(renderer: Renderer) -> None:
    from fvvgraph.player.scene import BodyMesh

    vertices, faces = _box((0.0, 1.0, 0.0), 0.25)
    colours = np.tile(np.float32([0.9, 0.2, 0.1]), (len(vertices), 1))
    backdrop = (0.6, 0.6, 0.6)
    scene = Scene(pose(), BODY_25, CAMERA, mode="mesh", body=BodyMesh(vertices, faces, colours),
                  backdrop=backdrop)
    image = renderer.render(scene).astype(int)
    grey = np.round(np.array(backdrop) * 255)
    drawn = np.abs(image - grey).max(axis=2) > 12
    uv = CAMERA.project(vertices, SIZE)
    lo, hi = np.floor(uv.min(axis=0)).astype(int), np.ceil(uv.max(axis=0)).astype(int)
    inside = np.zeros_like(drawn)
    inside[lo[1]:hi[1] + 1, lo[0]:hi[0] + 1] = True
    # the box fills its projection's centre, nothing lands outside its bounds, and the backdrop
    # stands plain where the dark background and its grid would be
    centre = np.round(CAMERA.project(np.array([0.0, 1.0, 0.0]), SIZE)).astype(int)
    assert drawn[centre[1] - 3:centre[1] + 4, centre[0] - 3:centre[0] + 4].all()
    assert not (drawn & ~inside).any()
    assert drawn.sum() > 0.5 * inside.sum()
    # lit red: red dominates everywhere it is drawn, and faces turned differently shade apart
    box = image[drawn]
    assert (box[:, 0] > box[:, 1] + 40).all()
    assert len(np.unique(box[:, 0])) >= 2


def test_a_body_mesh_follows_its_vertices_frame_to_frame(renderer: Renderer) -> None:
    from fvvgraph.player.scene import BodyMesh

    vertices, faces = _box((0.0, 1.0, 0.0), 0.2)
    colours = np.full((len(vertices), 3), 0.8, dtype=np.float32)
    frames = []
    for dx in (-0.5, 0.5):  # the same faces and colours: only the vertices are uploaded again
        body = BodyMesh(vertices + np.array([dx, 0.0, 0.0]), faces, colours)
        frames.append(renderer.render(Scene(pose(), BODY_25, CAMERA, mode="mesh", body=body,
                                            backdrop=(0.0, 0.0, 0.0))))
    for image, dx in zip(frames, (-0.5, 0.5), strict=True):
        at = np.round(CAMERA.project(np.array([dx, 1.0, 0.0]), SIZE)).astype(int)
        assert image[at[1], at[0]].max() > 60
    left = np.round(CAMERA.project(np.array([-0.5, 1.0, 0.0]), SIZE)).astype(int)
    assert frames[1][left[1], left[0]].max() == 0


@pytest.mark.parametrize(("change", "match"), [
    ({"mode": "mesh"}, "'body' mesh"),
    ({"body": "box"}, "'body' mesh"),
    ({"backdrop": (0.5, 2.0, 0.5)}, "backdrop"),
    ({"mode": "mesh", "body": "bad faces"}, "faces"),
    ({"mode": "mesh", "body": "bad colours"}, "colours"),
], ids=["mesh-without-body", "body-without-mesh", "backdrop-range", "faces", "colours"])
def test_bad_body_meshes_are_refused(change: dict, match: str) -> None:
    from fvvgraph.player.scene import BodyMesh

    vertices, faces = _box((0.0, 1.0, 0.0), 0.2)
    colours = np.zeros((len(vertices), 3))
    kwargs = dict(change)
    with pytest.raises(InputError, match=match):
        if kwargs.get("body") == "box":
            kwargs["body"] = BodyMesh(vertices, faces, colours)
        elif kwargs.get("body") == "bad faces":
            kwargs["body"] = BodyMesh(vertices, faces + len(vertices), colours)
        elif kwargs.get("body") == "bad colours":
            kwargs["body"] = BodyMesh(vertices, faces, colours[:3])
        Scene(pose(), BODY_25, CAMERA, **kwargs)
