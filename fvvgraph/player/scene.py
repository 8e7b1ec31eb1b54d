"""Pure scene state for the player: what to draw and from where, with no OpenGL in sight.

A :class:`Scene` holds one pose (world joint positions), the layout's bones and colours, a
:class:`ViewCamera` and the HUD's lines; the renderer turns it into an image. The camera's matrices
and :meth:`ViewCamera.project` are the ones the renderer uses, so tests can check where a joint
lands on screen.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property, lru_cache

import numpy as np

from fvvgraph.cameras import look_at
from fvvgraph.errors import InputError
from fvvgraph.player.geometry import vertex_normals
from fvvgraph.skeleton import SkeletonLayout

__all__ = [
    "MODES",
    "SIDE_COLOURS",
    "BodyMesh",
    "Scene",
    "ViewCamera",
    "bone_colours",
    "joint_colours",
    "joint_side",
    "make_scene",
    "orbit_camera",
]

#: Drawing modes: joints and bones, a capsule per bone, or a posed body mesh.
MODES = ("skeleton", "proxy", "mesh")

#: RGB in [0, 1] by side of the performer: left blue, right orange, centre light grey.
SIDE_COLOURS: dict[str, tuple[float, float, float]] = {
    "L": (0.25, 0.55, 1.0),
    "R": (1.0, 0.45, 0.2),
    "C": (0.85, 0.85, 0.82),
}


@dataclass(frozen=True, eq=False)
class BodyMesh:
    """A posed body mesh for the ``'mesh'`` mode: its vertices change from frame to frame, its
    faces and colours do not (the renderer keeps them on the GPU while the same ``faces`` array
    comes back). Its :attr:`normals` are computed once however many views draw it.

    Parameters
    ----------
    vertices : (V, 3) float, metres
        World positions this frame (Y up).
    faces : (T, 3) int
        Triangles, counter-clockwise seen from outside.
    colours : (V, 3) float, RGB in [0, 1]
    """

    vertices: np.ndarray
    faces: np.ndarray
    colours: np.ndarray

    def __post_init__(self) -> None:
        vertices = np.asarray(self.vertices, dtype=np.float64)
        faces, colours = np.asarray(self.faces), np.asarray(self.colours)
        if vertices.ndim != 2 or vertices.shape[1] != 3 or not np.isfinite(vertices).all():
            raise InputError(f"scene: mesh 'vertices' must be (V, 3) and finite, got "
                             f"{vertices.shape}")
        n = vertices.shape[0]
        if (faces.ndim != 2 or faces.shape[1] != 3 or not np.issubdtype(faces.dtype, np.integer)
                or (faces.size and (faces.min() < 0 or faces.max() >= n))):
            raise InputError(f"scene: mesh 'faces' must be (T, 3) integers indexing {n} "
                             f"vertices, got {faces.shape} {faces.dtype}")
        if colours.shape != (n, 3):
            raise InputError(f"scene: mesh 'colours' must be ({n}, 3), got {colours.shape}")
        object.__setattr__(self, "vertices", vertices)

    @cached_property
    def normals(self) -> np.ndarray:
        """``(V, 3) float32`` unit vertex normals (:func:`~.geometry.vertex_normals`)."""
        return vertex_normals(self.vertices, self.faces)


@dataclass(frozen=True)
class ViewCamera:
    """A perspective camera looking at a point (OpenGL convention: it looks down its own -Z).

    Parameters
    ----------
    eye : (3,) float, metres
        Eye position in the world.
    target : (3,) float, metres
        Point it looks at.
    fov_y : float, degrees
        Vertical field of view.
    near, far : float, metres
        Clipping distances.
    """

    eye: tuple[float, float, float]
    target: tuple[float, float, float]
    fov_y: float = 45.0
    near: float = 0.05
    far: float = 200.0

    def __post_init__(self) -> None:
        eye = tuple(float(v) for v in self.eye)
        target = tuple(float(v) for v in self.target)
        if len(eye) != 3 or len(target) != 3:
            raise InputError(f"camera: 'eye' and 'target' must have 3 values, got {eye}, {target}")
        if not all(math.isfinite(v) for v in (*eye, *target)):
            raise InputError(f"camera: 'eye' and 'target' must be finite, got {eye}, {target}")
        if max(abs(e - t) for e, t in zip(eye, target, strict=True)) < 1e-9:
            raise InputError(f"camera: 'eye' and 'target' must differ, both are {eye}")
        if not 1.0 <= self.fov_y <= 170.0:
            raise InputError(f"camera: 'fov_y' must be in [1, 170] degrees, got {self.fov_y}")
        if not 0 < self.near < self.far:
            raise InputError(f"camera: need 0 < near < far, got near={self.near}, far={self.far}")
        object.__setattr__(self, "eye", eye)
        object.__setattr__(self, "target", target)

    def view_matrix(self) -> np.ndarray:
        """``(4, 4) float64`` world → camera (row-major; ``x_cam = V @ [x, 1]``).

        The rotation is the camera model's :func:`~fvvgraph.cameras.look_at` (OpenCV: x right,
        y down, z forward) turned into OpenGL's (y up, looking down -z). Looking straight down
        or up, any horizontal up will do.
        """
        eye = np.asarray(self.eye)
        forward = np.asarray(self.target) - eye
        forward /= np.linalg.norm(forward)
        up = np.array([0.0, 1.0, 0.0])
        if abs(forward @ up) > 0.999:
            up = np.array([0.0, 0.0, -1.0])
        view = np.eye(4)
        view[:3, :3] = np.diag([1.0, -1.0, -1.0]) @ look_at(eye, np.asarray(self.target), up)
        view[:3, 3] = -view[:3, :3] @ eye
        return view

    def projection_matrix(self, aspect: float) -> np.ndarray:
        """``(4, 4) float64`` camera → clip space for ``aspect = width / height``."""
        f = 1.0 / math.tan(math.radians(self.fov_y) / 2.0)
        n, fa = self.near, self.far
        proj = np.zeros((4, 4))
        proj[0, 0] = f / aspect
        proj[1, 1] = f
        proj[2, 2] = (fa + n) / (n - fa)
        proj[2, 3] = 2.0 * fa * n / (n - fa)
        proj[3, 2] = -1.0
        return proj

    def view_projection(self, size: tuple[int, int]) -> np.ndarray:
        """``(4, 4) float64`` world → clip space for a ``(width, height)`` pixel image."""
        width, height = size
        return self.projection_matrix(width / height) @ self.view_matrix()

    def project(self, points: np.ndarray, size: tuple[int, int]) -> np.ndarray:
        """World points to pixel coordinates in an image of ``size = (width, height)``.

        Parameters
        ----------
        points : (..., 3) float, metres

        Returns
        -------
        (..., 2) float, pixels: x right, y down, ``(0, 0)`` the centre of the top-left pixel
        (as :mod:`fvvgraph.conventions` states). Points behind the camera come out NaN.
        """
        pts = np.asarray(points, dtype=np.float64)
        homog = np.concatenate([pts, np.ones((*pts.shape[:-1], 1))], axis=-1)
        clip = homog @ self.view_projection(size).T
        w = clip[..., 3]
        with np.errstate(divide="ignore", invalid="ignore"):
            ndc = clip[..., :2] / w[..., None]
        width, height = size
        uv = np.stack([(ndc[..., 0] + 1.0) * 0.5 * width - 0.5,
                       (1.0 - ndc[..., 1]) * 0.5 * height - 0.5], axis=-1)
        uv[w <= 0] = np.nan
        return uv


def orbit_camera(target: Sequence[float], azimuth: float, *, distance: float = 4.0,
                 elevation: float = 0.25, fov_y: float = 45.0) -> ViewCamera:
    """A camera on a circle around ``target``.

    Parameters
    ----------
    target : (3,) float, metres
        Point looked at (e.g. the performer's root at chest height).
    azimuth : float, radians
        Where on the circle, about +Y; 0 puts the camera on the target's +Z side.
    distance : float, metres
        Horizontal distance to the target.
    elevation : float, radians
        Angle above the horizontal.
    """
    tx, ty, tz = (float(v) for v in target)
    horizontal = distance * math.cos(elevation)
    eye = (tx + horizontal * math.sin(azimuth), ty + distance * math.sin(elevation),
           tz + horizontal * math.cos(azimuth))
    return ViewCamera(eye=eye, target=(tx, ty, tz), fov_y=fov_y)


def joint_side(layout: SkeletonLayout, joint: int) -> str:
    """``'L'``, ``'R'`` or ``'C'`` for a joint (:meth:`SkeletonLayout.side`)."""
    return layout.side(joint)


@lru_cache(maxsize=16)
def joint_colours(layout: SkeletonLayout) -> np.ndarray:
    """``(J, 3) float32`` RGB in [0, 1] per joint, by side (:data:`SIDE_COLOURS`); read-only."""
    colours = np.array([SIDE_COLOURS[joint_side(layout, j)] for j in range(layout.n_joints)],
                       dtype=np.float32).reshape(-1, 3)
    colours.flags.writeable = False
    return colours


def bone_colours(layout: SkeletonLayout) -> np.ndarray:
    """``(B, 3) float32`` RGB per bone: the side of its end joint (limbs take their side)."""
    return np.array([SIDE_COLOURS[joint_side(layout, end)] for _, end in layout.bones],
                    dtype=np.float32).reshape(-1, 3)


@dataclass(frozen=True, eq=False)
class Scene:
    """One frame to draw.

    Parameters
    ----------
    joints : (J, 3) float64, metres
        World joint positions (Y up); NaN joints and the bones touching them are not drawn.
    layout : SkeletonLayout
        What the joints are and which bones join them.
    camera : ViewCamera
    mode : {'skeleton', 'proxy', 'mesh'}
        Joint spheres and bone sticks, one lit capsule per bone, or ``body``.
    hud : tuple of str
        Text lines drawn top-left; empty for none.
    grid_origin : (2,) float, metres
        Floor point ``(x, z)`` the ground grid is centred on (snapped to the grid spacing by the
        renderer so the grid does not slide with it).
    joint_radius, bone_radius : float, metres
        Sizes in skeleton mode.
    body : BodyMesh, optional
        What the ``'mesh'`` mode draws (required there, refused elsewhere).
    backdrop : (3,) float, optional
        RGB in [0, 1]: a plain backdrop of this colour and no floor grid, as a studio's walls
        (default: the player's dark background and grid).
    """

    joints: np.ndarray
    layout: SkeletonLayout
    camera: ViewCamera
    mode: str = "skeleton"
    hud: tuple[str, ...] = ()
    grid_origin: tuple[float, float] = (0.0, 0.0)
    joint_radius: float = 0.035
    bone_radius: float = 0.015
    colours: np.ndarray = field(default_factory=lambda: np.empty((0, 3), dtype=np.float32))
    body: BodyMesh | None = None
    backdrop: tuple[float, float, float] | None = None

    def __post_init__(self) -> None:
        joints = np.array(self.joints, dtype=np.float64)
        if joints.shape != (self.layout.n_joints, 3):
            raise InputError(
                f"scene: 'joints' must be ({self.layout.n_joints}, 3) for layout "
                f"'{self.layout.name}', got {joints.shape}"
            )
        if self.mode not in MODES:
            raise InputError(f"scene: 'mode' must be one of {list(MODES)}, got {self.mode!r}")
        if (self.mode == "mesh") != (self.body is not None):
            raise InputError("scene: a 'body' mesh is drawn by the 'mesh' mode, and only by it")
        if self.backdrop is not None:
            backdrop = tuple(float(v) for v in self.backdrop)
            if len(backdrop) != 3 or not all(0.0 <= v <= 1.0 for v in backdrop):
                raise InputError(f"scene: 'backdrop' must be 3 values in [0, 1], got "
                                 f"{self.backdrop!r}")
            object.__setattr__(self, "backdrop", backdrop)
        if not (self.joint_radius > 0 and self.bone_radius > 0):
            raise InputError("scene: 'joint_radius' and 'bone_radius' must be positive")
        joints.flags.writeable = False
        colours = np.asarray(self.colours, dtype=np.float32).reshape(-1, 3)
        if colours.size == 0:
            colours = joint_colours(self.layout)  # shared and read-only
        elif colours.shape != (self.layout.n_joints, 3):
            raise InputError(
                f"scene: 'colours' must be ({self.layout.n_joints}, 3), got {colours.shape}"
            )
        else:
            colours = colours.copy()
            colours.flags.writeable = False
        object.__setattr__(self, "joints", joints)
        object.__setattr__(self, "colours", colours)
        object.__setattr__(self, "hud", tuple(str(line) for line in self.hud))
        object.__setattr__(self, "grid_origin",
                           (float(self.grid_origin[0]), float(self.grid_origin[1])))


def make_scene(joints: np.ndarray, layout: SkeletonLayout, camera: ViewCamera | None = None, *,
               mode: str = "skeleton", hud: Sequence[str] = (), body: BodyMesh | None = None,
               backdrop: tuple[float, float, float] | None = None) -> Scene:
    """A scene of one pose; without ``camera``, one at 4 m in front of the pose's centre.

    Parameters
    ----------
    joints : (J, 3) float, metres
    layout : SkeletonLayout
    camera : ViewCamera, optional
    mode : {'skeleton', 'proxy', 'mesh'}
    hud : sequence of str
    body : BodyMesh, optional
        The ``'mesh'`` mode's posed mesh.
    backdrop : (3,) float, optional
        A plain backdrop colour instead of the dark background and grid.
    """
    pts = np.asarray(joints, dtype=np.float64)
    centre = np.nanmean(pts, axis=0) if np.isfinite(pts).any() else np.array([0.0, 1.0, 0.0])
    if camera is None:
        camera = orbit_camera((centre[0], max(centre[1], 0.5), centre[2]), 0.0)
    return Scene(joints=pts, layout=layout, camera=camera, mode=mode, hud=tuple(hud),
                 grid_origin=(float(centre[0]), float(centre[2])), body=body, backdrop=backdrop)
