"""The interactive window: moderngl-window's pyglet backend around a :class:`Player`.

The window only measures time, turns key presses into the player's key names and draws the
scenes the player returns; all behaviour lives in :mod:`fvvgraph.player.session`.
"""

from __future__ import annotations

import logging
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from fvvgraph.errors import FvvGraphError, GLUnavailableError, InputError
from fvvgraph.player.context import DRIVER_HINT, display_available

if TYPE_CHECKING:
    from fvvgraph.player.session import Player

__all__ = ["NO_DISPLAY_HINT", "WindowResult", "key_names", "run_window"]

log = logging.getLogger(__name__)

#: What to do instead when there is no display.
NO_DISPLAY_HINT = ("render offscreen instead: fvvgraph play GRAPH --offscreen --frames N "
                   "--out preview.mp4")
# A stall (window dragged, machine busy) must not fast-forward the animation by seconds.
_MAX_STEP = 0.25


@dataclass(frozen=True)
class WindowResult:
    """How a window session ended.

    Attributes
    ----------
    frames : int
        Redraws.
    seconds : float
        Wall-clock time the window was open.
    reason : {'closed', 'until', 'timeout'}
        The user closed it (Esc or the close button), ``until`` returned True, or
        ``max_seconds`` ran out.
    """

    frames: int
    seconds: float
    reason: str


def key_names(keys: Any) -> dict[int, str]:
    """Map a moderngl-window key namespace (``window.keys``) to :data:`~.session.KEYS` names."""
    names: dict[int, str] = {}
    for k in range(10):
        names[getattr(keys, f"NUMBER_{k}")] = str(k)
        if hasattr(keys, f"NUMPAD_{k}"):
            names[getattr(keys, f"NUMPAD_{k}")] = str(k)
    for letter in "rcpoh":
        names[getattr(keys, letter.upper())] = letter
    names[keys.SPACE] = "space"
    names[keys.PERIOD] = "."
    names[keys.RIGHT] = "."
    names[keys.EQUAL] = "+"  # the '+' key without shift on most layouts
    names[keys.MINUS] = "-"
    return names


def _open(size: tuple[int, int], title: str, vsync: bool) -> Any:
    if not display_available():
        raise GLUnavailableError(f"no display to open a window on (DISPLAY is not set); "
                                 f"{NO_DISPLAY_HINT}")
    try:
        with warnings.catch_warnings():
            # moderngl-window imports PyGLM as `glm`, which PyGLM flags as pending deprecation:
            # a dependency's own business, not something to show fvvgraph's users.
            warnings.filterwarnings("ignore", category=PendingDeprecationWarning,
                                    message=".*PyGLM.*")
            from moderngl_window.context.pyglet import Window
    except ImportError as exc:
        raise GLUnavailableError(
            f"the window needs moderngl-window and pyglet ({exc}); install fvvgraph's 'player' "
            f"extra, or {NO_DISPLAY_HINT}") from exc
    try:
        return Window(title=title, size=size, gl_version=(3, 3), vsync=vsync, resizable=True,
                      samples=0, cursor=True)
    except Exception as exc:  # pyglet raises its own types for a missing display or GLX
        detail = " ".join(str(exc).split()) or type(exc).__name__
        raise GLUnavailableError(f"cannot open an OpenGL 3.3 window ({detail}); {DRIVER_HINT}; "
                                 f"or {NO_DISPLAY_HINT}") from exc


def run_window(player: Player, *, size: tuple[int, int] = (1280, 720),
               title: str = "fvvgraph player", vsync: bool = True,
               max_seconds: float | None = None,
               until: Callable[[Player], bool] | None = None,
               on_open: Callable[[Any], None] | None = None) -> WindowResult:
    """Open a window and play until it is closed (Esc), ``until(player)`` holds or time runs out.

    Parameters
    ----------
    player : Player
    size : (width, height) int, pixels
    title : str
    vsync : bool
        Wait for the display's refresh (off to measure how fast it can draw).
    max_seconds : float, optional
        Close after this much wall-clock time.
    until : callable, optional
        Checked after each redraw; True closes the window.
    on_open : callable, optional
        Called with the moderngl-window window once it is open (tests, embedding).

    Raises
    ------
    GLUnavailableError
        No display, no moderngl-window/pyglet, or no OpenGL 3.3 driver; the message suggests
        rendering offscreen.
    """
    width, height = (int(v) for v in size)
    if width < 16 or height < 16:
        raise InputError(f"window size must be at least 16x16, got {width}x{height}")
    wnd = _open((width, height), title, vsync)
    names = key_names(wnd.keys)

    def on_key(key: Any, action: Any, modifiers: Any) -> None:
        if action != wnd.keys.ACTION_PRESS or key not in names:
            return
        try:
            player.press(names[key])
            player.notice = ""
        except FvvGraphError as exc:  # an unreachable label: say so on screen, keep playing
            player.notice = f"! {exc}"

    wnd.key_event_func = on_key
    if on_open is not None:
        on_open(wnd)
    renderer = player.renderer(wnd.ctx, (width, height))
    start = last = time.perf_counter()
    frames, fps, reason = 0, None, "closed"
    try:
        while not wnd.is_closing:
            now = time.perf_counter()
            dt, last = min(now - last, _MAX_STEP), now
            if dt > 0:
                fps = 1.0 / dt if fps is None else 0.9 * fps + 0.1 / dt
            scene = player.update(dt, fps=fps)
            renderer.draw(scene, wnd.fbo, wnd.buffer_size)
            wnd.swap_buffers()
            frames += 1
            if until is not None and until(player):
                reason = "until"
                break
            if max_seconds is not None and now - start >= max_seconds:
                reason = "timeout"
                break
    finally:
        renderer.release()
        wnd.close()
        wnd.destroy()
    return WindowResult(frames, time.perf_counter() - start, reason)
