"""Headless context creation and its failure messages; lazy imports."""

from __future__ import annotations

import subprocess
import sys

import pytest

from fvvgraph.errors import GLUnavailableError, InputError
from fvvgraph.player import context


def test_the_egl_context_is_opengl_33_core(gl_context: object) -> None:
    assert gl_context.version_code >= 330  # type: ignore[attr-defined]


def test_unknown_backend_lists_the_valid_ones() -> None:
    with pytest.raises(InputError, match=r"\['egl', 'x11'\]"):
        context.create_context("wgl")


def test_a_missing_driver_says_what_to_install(monkeypatch: pytest.MonkeyPatch) -> None:
    import moderngl

    def no_driver(**kwargs: object) -> None:
        raise Exception("libEGL.so: cannot open shared object file")  # as glcontext words it

    monkeypatch.setattr(moderngl, "create_standalone_context", no_driver)
    with pytest.raises(GLUnavailableError, match=r"EGL \(libEGL.so: cannot open.*apt-get install "
                                                 r"libegl1 libgl1 libgl1-mesa-dri"):
        context.create_context()


def test_an_old_driver_is_refused(monkeypatch: pytest.MonkeyPatch) -> None:
    import moderngl

    class Old:
        version_code = 310
        released = False

        def release(self) -> None:
            Old.released = True

    monkeypatch.setattr(moderngl, "create_standalone_context", lambda **kw: Old())
    with pytest.raises(GLUnavailableError, match=r"offers version 3\.1, the player needs 3\.3"):
        context.create_context()
    assert Old.released


def test_without_moderngl_the_message_names_the_package(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "moderngl", None)
    with pytest.raises(GLUnavailableError, match=r"pip install moderngl"):
        context.create_context()


def test_importing_the_player_loads_no_gl() -> None:
    code = ("import sys, fvvgraph, fvvgraph.player, fvvgraph.player.session, "
            "fvvgraph.player.renderer, fvvgraph.player.offscreen, fvvgraph.player.window, "
            "fvvgraph.cli.play; "
            "bad = [m for m in ('moderngl', 'moderngl_window', 'pyglet', 'imageio_ffmpeg') "
            "if m in sys.modules]; print(bad); sys.exit(1 if bad else 0)")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            check=False)
    assert result.returncode == 0, result.stdout + result.stderr
