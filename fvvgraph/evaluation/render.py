"""Render and detect: the paper's own pipeline on the virtual studio, for a subset of it.

The paper rendered its animated character from each camera and ran OpenPose on the images. Here
each staged clip's skeleton drives the dressed MakeHuman body (:mod:`fvvgraph.studio.person`),
drawn against a plain studio backdrop from each chosen camera's exact viewpoint, offscreen through
EGL, and the package's ONNX pose model (:mod:`fvvgraph.detector.pose2d`) finds the 2D joints in the
images, one track per camera as on a real capture. The keypoints come back in the calibrated
camera's pixels, ready to triangulate and evaluate like the simulated ones: the pose model's errors
on them are real errors of a real detector on a rendered person, which is what this mode is for —
to check the simulated error model against them.

The ground truth stays the capsule avatar's mesh (:mod:`fvvgraph.studio.avatar`), the same for
rendered and simulated detections; secondary motion (a skirt on the ground-truth mesh) is not
drawn.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from fvvgraph.cameras import Camera, CameraSet
from fvvgraph.errors import InputError
from fvvgraph.io.keypoints import MultiViewKeypoints

__all__ = ["STUDIO_BACKDROP", "RenderedDetections", "Snapshot", "render_and_detect",
           "snapshot_views", "view_camera_of"]

#: The backdrop the performer is rendered against, RGB in [0, 1]: a capture volume's neutral grey.
STUDIO_BACKDROP = (0.6, 0.6, 0.6)


def view_camera_of(camera: Camera, size: tuple[int, int]) -> tuple[Any, np.ndarray]:
    """The player's camera seeing what ``camera`` sees, and the map back to its pixels.

    Returns the :class:`~fvvgraph.player.scene.ViewCamera` and ``(2, 3)`` affine ``A`` taking a
    rendered image's pixel ``(u, v, 1)`` to the calibrated camera's pixel. Needs an upright
    camera (no roll: the player's look-at keeps +Y up), square pixels and no skew.
    """
    from fvvgraph.cameras import look_at
    from fvvgraph.player.scene import ViewCamera

    K = camera.K
    if abs(K[0, 1]) > 1e-9 or abs(K[0, 0] - K[1, 1]) > 1e-6 * K[0, 0]:
        raise InputError(f"render: camera '{camera.name}' needs square pixels and no skew")
    forward = camera.R[2]
    upright = look_at(camera.center, camera.center + forward)
    if not np.allclose(upright, camera.R, atol=1e-6):
        raise InputError(f"render: camera '{camera.name}' is rolled; the renderer keeps +Y up")
    height = camera.size[1] if camera.size[1] > 0 else 2.0 * K[1, 2]
    fov = float(np.degrees(2.0 * np.arctan(0.5 * height / K[1, 1])))
    view = ViewCamera(eye=tuple(camera.center), target=tuple(camera.center + forward),
                      fov_y=fov, near=0.05, far=100.0)
    # both are pinholes with the same rotation and focal length: pixels map by scale and shift
    probe = camera.center + forward * 4.0 + camera.R[0] * np.array([[-0.5], [0.5]]) \
        + camera.R[1] * np.array([[0.3], [-0.4]])
    rendered = view.project(probe, size)
    calibrated = camera.project(probe, distort=False)
    scale = (calibrated[1] - calibrated[0]) / (rendered[1] - rendered[0])
    shift = calibrated[0] - scale * rendered[0]
    return view, np.array([[scale[0], 0.0, shift[0]], [0.0, scale[1], shift[1]]])


@dataclass(frozen=True, eq=False)
class Snapshot:
    """One rendered image kept for the report, with what the pose model found on it.

    Attributes
    ----------
    clip : str
    frame : int
    camera : str
    view : str
        Where the camera stands relative to the performer: ``'front'``, ``'side'`` or ``'back'``.
    image : (H, W, 3) uint8, RGB
    points : (25, 2) float64, pixels of ``image``; NaN where not found
    confidence : (25,) float64
    """

    clip: str
    frame: int
    camera: str
    view: str
    image: np.ndarray
    points: np.ndarray
    confidence: np.ndarray


@dataclass(frozen=True, eq=False)
class RenderedDetections:
    """What :func:`render_and_detect` found: keypoints per clip and the images kept."""

    keypoints: list[MultiViewKeypoints]
    snapshots: list[Snapshot]
    #: wall time spent in the pose model (not in rendering), seconds: measured, never a result
    model_seconds: float = 0.0


def snapshot_views(positions: np.ndarray, layout: Any, cameras: Sequence[Camera]
                   ) -> dict[str, int]:
    """The cameras seeing a pose from the front, the side and the back.

    Parameters
    ----------
    positions : (J, 3) float, metres
        One pose of the mocap skeleton (:data:`fvvgraph.studio.avatar.REQUIRED_JOINTS`).
    cameras : sequence of Camera

    Returns
    -------
    ``{'front': k, 'side': k, 'back': k}``, indices into ``cameras``: the camera whose direction
    from the hips is nearest the body's forward direction, nearest its perpendicular, nearest
    its opposite.
    """
    from fvvgraph.studio._body import _body_axes
    from fvvgraph.studio.avatar import REQUIRED_JOINTS

    idx = {name: layout.index(name) for name in REQUIRED_JOINTS}
    _, _, forward = _body_axes(np.asarray(positions, dtype=np.float64), idx)
    hips = positions[idx["Hips"]]
    to_cam = np.array([c.center - hips for c in cameras])
    to_cam[:, 1] = 0.0
    cosine = to_cam @ forward / np.linalg.norm(to_cam, axis=1)
    return {"front": int(np.argmax(cosine)), "side": int(np.argmin(np.abs(cosine))),
            "back": int(np.argmin(cosine))}


def render_and_detect(staged: Sequence[Any], cameras: CameraSet, person: Any, *,
                      camera_names: Sequence[str], scale: float = 0.5, estimator: Any = None,
                      snapshot: tuple[int, int] | None = None,
                      progress: Callable[[int], None] | None = None) -> RenderedDetections:
    """2D keypoints of ``staged`` clips found by the pose model in rendered images.

    Parameters
    ----------
    staged : sequence of StagedClip
    cameras : CameraSet
        The studio's rig.
    person : Person
        The performer drawn (:func:`fvvgraph.studio.person.build_person`), posed on each
        staged clip's skeleton.
    camera_names : sequence of str
        The cameras to render from (a subset keeps it to minutes).
    scale : float
        Rendered image size over the camera's (0.5: 1024 px for the studio's 2048 px).
    estimator : PoseEstimator, optional
        Default the package's default model with its default settings.
    snapshot : (clip index, frame), optional
        Keep that frame's images from the front, side and back cameras
        (:func:`snapshot_views`) with their keypoints.
    progress : callable, optional
        Called with 1 per clip frame done (all cameras).

    Returns
    -------
    RenderedDetections: one MultiViewKeypoints per clip, BODY_25, in the calibrated cameras'
    pixels, and the snapshots.
    """
    from fvvgraph.detector.pose2d.run import PoseEstimator
    from fvvgraph.detector.pose2d.tracking import Track
    from fvvgraph.player.context import create_context
    from fvvgraph.player.renderer import Renderer
    from fvvgraph.player.scene import BodyMesh, make_scene
    from fvvgraph.skeleton import BODY_25
    from fvvgraph.studio.person import pose_person

    if not 0.05 <= scale <= 1.0:
        raise InputError(f"render: 'scale' must be in [0.05, 1], got {scale!r}")
    cams = cameras.ordered(list(camera_names))
    sizes = {(round(c.size[0] * scale), round(c.size[1] * scale)) for c in cams}
    if len(sizes) != 1:
        raise InputError("render: the cameras rendered from must share one image size")
    size = sizes.pop()
    views = [view_camera_of(c, size) for c in cams]
    est = estimator or PoseEstimator()
    out, kept = [], []
    model_seconds = 0.0
    context = create_context()
    try:
        with Renderer(context, size) as renderer:
            for k, s in enumerate(staged):
                clip = s.clip
                wanted: dict[int, str] = {}
                if snapshot is not None and snapshot[0] == k:
                    wanted = {c: view for view, c in snapshot_views(
                        clip.positions[snapshot[1]], clip.layout, cams).items()}
                meshes = pose_person(person, clip.positions)
                tracks = [Track() for _ in cams]
                points = np.full((len(cams), clip.n_frames, BODY_25.n_joints, 2), np.nan)
                confidence = np.zeros((len(cams), clip.n_frames, BODY_25.n_joints))
                for f in range(clip.n_frames):
                    body = BodyMesh(meshes[f], person.faces, person.colours)
                    images = [renderer.render(make_scene(clip.positions[f], clip.layout, view,
                                                         mode="mesh", body=body,
                                                         backdrop=STUDIO_BACKDROP))
                              for view, _ in views]
                    started = time.perf_counter()
                    detections = est.estimate_frame(images, tracks)
                    model_seconds += time.perf_counter() - started
                    for c, det in enumerate(detections):
                        pts = np.full((BODY_25.n_joints, 2), np.nan)
                        conf = np.zeros(BODY_25.n_joints)
                        if det is not None:
                            pts, conf = det.points, det.confidence
                            A = views[c][1]
                            uv = pts @ A[:, :2].T + A[:, 2]
                            points[c, f] = np.where(np.isfinite(pts), uv, np.nan)
                            confidence[c, f] = conf
                        if snapshot is not None and f == snapshot[1] and c in wanted:
                            kept.append(Snapshot(clip=s.name, frame=f, camera=cams[c].name,
                                                 view=wanted[c], image=images[c], points=pts,
                                                 confidence=conf))
                    if progress is not None:
                        progress(1)
                out.append(MultiViewKeypoints(
                    camera_names=tuple(c.name for c in cams), points=points,
                    confidence=confidence, layout=BODY_25, take=s.name, fps=clip.fps))
    finally:
        context.release()
    order = {"front": 0, "side": 1, "back": 2}
    return RenderedDetections(out, sorted(kept, key=lambda sn: order[sn.view]), model_seconds)
