"""A player session: clock + playback + camera + drawing options, turned into a Scene per redraw.

The window and the offscreen writer both drive a :class:`Player`: they pass it the time since the
last redraw (real time in the window, exactly one frame's worth offscreen) and keys by name, and
draw the :class:`~fvvgraph.player.scene.Scene` it returns. Everything here is deterministic: the
camera moves with animation time, never wall-clock time.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from fvvgraph.errors import InputError
from fvvgraph.player.clock import Clock
from fvvgraph.player.playback import Playback, check_playable, root_point
from fvvgraph.player.scene import MODES, Scene, ViewCamera, orbit_camera

if TYPE_CHECKING:
    import moderngl

    from fvvgraph.clip import Clip
    from fvvgraph.graph.model import MotionGraph
    from fvvgraph.player.renderer import Renderer

__all__ = ["CAMERAS", "KEYS", "Player", "make_player"]

#: ViewCamera behaviours: follow the character at a fixed bearing, or circle it.
CAMERAS = ("follow", "orbit")

#: Key names a :class:`Player` understands and what they do.
KEYS: dict[str, str] = {
    "1-9": "request the label bound to the digit (the HUD lists them)",
    "0": "cancel the request",
    "r": "toggle the random walk (used while nothing is requested)",
    "space": "pause / play",
    ".": "step one frame",
    "+": "faster",
    "-": "slower",
    "c": "cut or blend at transitions",
    "p": "skeleton or proxy meshes",
    "o": "follow or orbit camera",
    "h": "show or hide the HUD",
}

# Why these: a 1.8 m performer fills about half the height of a 45° view at 4 m, leaving room to
# see where they are heading; the follow lag (seconds of animation) takes out the step-by-step
# sway of the root without losing the character on a turn.
_FOLLOW_LAG = 0.35
_FOLLOW_AZIMUTH = math.radians(30.0)
_ORBIT_PERIOD = 12.0


class Player:
    """Everything the player shows, advanced by elapsed time and keys.

    Parameters
    ----------
    playback : Playback
    fps : float
        Animation frames per second at speed 1 (the clips').
    mode : {'skeleton', 'proxy'}
    camera : {'follow', 'orbit'}
    speed : float
        Playback speed, a multiple of real time.
    distance : float, metres
        ViewCamera distance from the character.
    hud : bool
        Draw the HUD text.
    """

    def __init__(self, playback: Playback, fps: float, *, mode: str = "skeleton",
                 camera: str = "follow", speed: float = 1.0, distance: float = 4.0,
                 hud: bool = True) -> None:
        if mode not in MODES:
            raise InputError(f"player: 'mode' must be one of {list(MODES)}, got {mode!r}")
        if camera not in CAMERAS:
            raise InputError(f"player: 'camera' must be one of {list(CAMERAS)}, got {camera!r}")
        if not distance > 0:
            raise InputError(f"player: camera 'distance' must be positive, got {distance!r}")
        self.playback = playback
        self.clock = Clock(fps, speed)
        self.mode = mode
        self.camera_mode = camera
        self.distance = float(distance)
        self.show_hud = bool(hud)
        #: A one-line message for the HUD (e.g. why a request could not be planned).
        self.notice = ""
        self.animation_seconds = 0.0
        first = self._root_target()
        self._target: np.ndarray = first if first is not None else np.array([0.0, 1.0, 0.0])

    @property
    def fps(self) -> float:
        return self.clock.fps

    def _root_target(self) -> np.ndarray | None:
        pose = self.playback.current.positions
        root = root_point(pose, self.playback.layout)
        if not np.isfinite(root).all():
            return None
        finite = pose[np.isfinite(pose).all(axis=1)]
        # Look at the middle of the body's height, not the floor.
        height = 0.5 * (finite[:, 1].min() + finite[:, 1].max()) if len(finite) else 1.0
        return np.array([root[0], height, root[2]])

    def update(self, seconds: float, *, fps: float | None = None) -> Scene:
        """Advance by ``seconds`` of real time and return the scene to draw.

        ``fps`` is the measured redraw rate shown in the HUD (None offscreen).
        """
        frames = self.clock.tick(seconds)
        if frames:
            self.playback.advance(frames)
            dt = frames / self.clock.fps
            self.animation_seconds += dt
            target = self._root_target()
            if target is not None:
                alpha = 1.0 - math.exp(-dt / _FOLLOW_LAG)
                self._target = self._target + alpha * (target - self._target)
        return self.scene(fps=fps)

    def camera(self) -> ViewCamera:
        """The camera for the frame on show."""
        azimuth = _FOLLOW_AZIMUTH
        if self.camera_mode == "orbit":
            azimuth += 2.0 * math.pi * self.animation_seconds / _ORBIT_PERIOD
        return orbit_camera(tuple(self._target), azimuth, distance=self.distance)

    def scene(self, *, fps: float | None = None) -> Scene:
        """The scene of the frame on show."""
        hud: tuple[str, ...] = ()
        if self.show_hud:
            hud = self.playback.hud_lines(speed=self.clock.speed, playing=self.clock.playing,
                                          fps=fps, mode=self.mode, camera=self.camera_mode)
            if self.notice:
                hud = (*hud, self.notice)
        return Scene(joints=self.playback.current.positions, layout=self.playback.layout,
                     camera=self.camera(), mode=self.mode, hud=hud,
                     grid_origin=(float(self._target[0]), float(self._target[2])))

    def press(self, key: str) -> bool:
        """Act on a key by name (see :data:`KEYS`); returns whether the key means something.

        A digit whose label cannot be reached from here raises :class:`NoPathError`.
        """
        if key.isdigit() and len(key) == 1:
            return self.playback.request_key(key) is not None or key == "0"
        actions: dict[str, Callable[[], object]] = {
            "r": self.playback.toggle_random,
            "space": self.clock.toggle,
            ".": self.clock.step,
            "+": self.clock.faster,
            "-": self.clock.slower,
            "c": self.playback.toggle_transition,
            "p": self._toggle_mode,
            "o": self._toggle_camera,
            "h": self._toggle_hud,
        }
        action = actions.get(key)
        if action is None:
            return False
        action()
        return True

    def renderer(self, ctx: moderngl.Context, size: tuple[int, int], *,
                 samples: int = 0) -> Renderer:
        """A renderer for this player's scenes (the window and the offscreen writer use it)."""
        from fvvgraph.player.renderer import Renderer

        return Renderer(ctx, size, samples=samples)

    def close(self) -> None:
        """Release what the player holds beyond the drawing (nothing here; readers in
        subclasses)."""

    def _toggle_mode(self) -> None:
        self.mode = "proxy" if self.mode == "skeleton" else "skeleton"

    def _toggle_camera(self) -> None:
        self.camera_mode = "orbit" if self.camera_mode == "follow" else "follow"

    def _toggle_hud(self) -> None:
        self.show_hud = not self.show_hud


def make_player(graph: MotionGraph, clips: Mapping[str, Clip] | Sequence[Clip], *,
                rng: np.random.Generator | int | None = None, start: str | None = None,
                random: bool = True, transition: str = "cut", goals: Sequence[str] = (),
                mode: str = "skeleton", camera: str = "follow", speed: float = 1.0,
                hud: bool = True, source: str = "graph", walk: Any = None) -> Player:
    """A :class:`Player` over ``graph`` (checked playable) with its clips.

    Parameters
    ----------
    graph : MotionGraph
        A pruned graph; one with no nodes or with dead ends raises :class:`GraphError`.
    clips : mapping of name to Clip, or sequence of Clip
        The clips the graph uses (``fvvgraph.graph.frames.load_clips(graph)``).
    rng : Generator, int or None
        Seeds the random walk: same graph, clips, seed and keys ⇒ the same frames.
    start : str, optional
        First node (default: the graph's first).
    random : bool
        Start with the random walk on.
    transition : {'cut', 'blend'}
    goals : sequence of str
        Labels to request in turn (a goal-directed walk).
    mode, camera, speed, hud
        As for :class:`Player`.
    source : str
        Name of the graph in error messages (its file).
    walk : Walk, optional
        A walk to play first (e.g. :func:`~fvvgraph.graph.walk.plan_walk`'s), node by node.
    """
    from fvvgraph.graph.controller import Controller

    check_playable(graph, source)
    controller = Controller(graph, clips, rng=rng, start=start, random=random, walk=walk)
    table = dict(clips) if isinstance(clips, Mapping) else {c.name: c for c in clips}
    first = table[str(graph.nx.nodes[controller.node]["clip"])]
    playback = Playback(controller, first.layout, transition=transition, goals=goals)
    return Player(playback, first.fps, mode=mode, camera=camera, speed=speed, hud=hud)
