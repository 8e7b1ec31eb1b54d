"""The real window under a display (Xvfb in `make test`): keys pressed through it steer the walk."""

from __future__ import annotations

import shutil
import subprocess
import threading
import time
from collections.abc import Callable
from typing import Any

import pytest
from _figures import tiny_graph

from fvvgraph.player.context import display_available
from fvvgraph.player.session import Player, make_player
from fvvgraph.player.window import run_window

pytestmark = pytest.mark.window

TITLE = "fvvgraph window test"


def _xdotool_keys(player: Player, keys: dict[str, Callable[[], bool]], done: threading.Event,
                  errors: list[BaseException]) -> None:
    """Type each key into the window through the X server (XTEST), as a user would, until the
    player shows its effect (a key sent while the window is still mapping can be lost)."""
    try:
        found = subprocess.run(["xdotool", "search", "--sync", "--name", TITLE],
                               capture_output=True, text=True, timeout=20, check=True)
        window = found.stdout.split()[0]
        for key, took_effect in keys.items():
            for _ in range(10):
                # Without a window manager, keyboard focus follows the pointer: put it there.
                subprocess.run(["xdotool", "mousemove", "--window", window, "20", "20",
                                "windowfocus", "--sync", window, "key", key], timeout=20,
                               check=True, capture_output=True)
                deadline = time.monotonic() + 1.0
                while not took_effect() and time.monotonic() < deadline:
                    time.sleep(0.02)
                if took_effect():
                    break
    except BaseException as exc:  # reported by the test, not lost in the thread
        errors.append(exc)
    finally:
        done.set()


@pytest.mark.skipif(not display_available(), reason="needs a display; `make test` runs this "
                                                    "under xvfb-run")
def test_keys_in_the_window_reach_the_requested_label() -> None:
    graph, clips = tiny_graph()
    player = make_player(graph, clips, start="walk_01:11-41", random=False)
    assert player.playback.label_keys["1"] == "cheer"
    sent = threading.Event()
    opened: list[Any] = []
    errors: list[BaseException] = []
    if shutil.which("xdotool"):
        keys = {"p": lambda: player.mode == "proxy",
                "1": lambda: player.playback.controller.requested == "cheer"}
        threading.Thread(target=_xdotool_keys, args=(player, keys, sent, errors),
                         daemon=True).start()

    def until(p: Player) -> bool:
        if not shutil.which("xdotool") and opened and not sent.is_set():
            # No xdotool: dispatch the real pyglet key codes through the window's own events.
            from pyglet.window import key

            for code in (key.P, key._1):
                opened[0]._window.dispatch_event("on_key_press", code, 0)
            sent.set()
        state = p.playback.current.state
        return sent.is_set() and state.requested == "cheer" and state.reached

    result = run_window(player, size=(320, 240), title=TITLE, vsync=False, max_seconds=30,
                        until=until, on_open=opened.append)
    assert not errors, errors
    assert result.reason == "until", result
    assert player.mode == "proxy"
    assert player.playback.current.state.clip == "cheer_01"
    assert result.frames > 10
