"""Render and detect: the rendered images map back to the calibrated cameras' pixels, and the
bundled pose model runs on them."""

from __future__ import annotations

import numpy as np
import pytest

from fvvgraph.cameras import Camera, CameraSet, look_at
from fvvgraph.errors import InputError
from fvvgraph.evaluation.render import render_and_detect, view_camera_of
from fvvgraph.studio.rig import cylinder_rig


def test_rendered_pixels_map_to_the_calibrated_camera() -> None:
    cam = next(iter(cylinder_rig(12).values()))
    view, A = view_camera_of(cam, (1024, 1024))
    rng = np.random.default_rng(0)
    points = rng.normal([0.0, 1.0, 0.0], 0.4, (50, 3))
    mapped = view.project(points, (1024, 1024)) @ A[:, :2].T + A[:, 2]
    np.testing.assert_allclose(mapped, cam.project(points, distort=False), atol=1e-6)


def test_a_rolled_camera_is_refused() -> None:
    centre = np.array([0.0, 1.0, 4.0])
    quarter_turn = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    R = quarter_turn @ look_at(centre, np.zeros(3))  # rolled about its optical axis
    K = np.array([[1000.0, 0, 500], [0, 1000, 500], [0, 0, 1]])
    rolled = Camera("c", K, R, -R @ centre, size=(1000, 1000))
    with pytest.raises(InputError, match="rolled"):
        view_camera_of(rolled, (500, 500))


@pytest.mark.slow
def test_the_pose_model_runs_on_rendered_frames(mocap_takes, makehuman_body) -> None:  # type: ignore[no-untyped-def]
    from fvvgraph.studio.avatar import build_avatar
    from fvvgraph.studio.motions import cut_motions, find_motions, load_takes
    from fvvgraph.studio.person import build_person
    from fvvgraph.studio.scene import stage_clips

    takes = load_takes([str(p) for p in mocap_takes[:1]])
    motion = find_motions(takes, ("walk_forward",), share_poses=False)
    clip = cut_motions(takes, motion)[0].slice(0, 3)
    cams = CameraSet(list(cylinder_rig(4).values()))
    avatar = build_avatar(takes[0].layout, takes[0].positions[0], resolution=6)
    staged = stage_clips([clip], avatar, cams)
    person = build_person(avatar, makehuman_body)
    found_all = render_and_detect(staged, cams, person, camera_names=cams.names, scale=0.25,
                                  snapshot=(0, 1))
    (kp,) = found_all.keypoints
    assert kp.points.shape == (4, 3, 25, 2)
    # the snapshot: frame 1 from the front, side and back cameras, in that order
    assert [s.view for s in found_all.snapshots] == ["front", "side", "back"]
    assert all(s.frame == 1 and s.image.shape == (512, 512, 3) for s in found_all.snapshots)
    found = kp.confidence > 0
    assert found.any()
    # what the model finds lies near where the joints are, in the calibrated pixels
    truth = np.stack([c.project(staged[0].landmarks) for c in cams.values()])
    err = np.linalg.norm(kp.points - truth, axis=-1)[found]
    assert np.median(err) < 0.1 * 2048
