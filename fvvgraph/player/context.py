"""Headless OpenGL: an EGL standalone context, or a clear :class:`GLUnavailableError`."""

from __future__ import annotations

import logging
import os
from typing import TYPE_CHECKING

from fvvgraph.errors import GLUnavailableError, InputError

if TYPE_CHECKING:
    import moderngl

__all__ = ["BACKENDS", "DRIVER_HINT", "GL_VERSION", "create_context", "display_available"]

log = logging.getLogger(__name__)

#: The OpenGL core version every program of the player needs.
GL_VERSION = 330
#: Standalone backends: ``egl`` needs no display (servers, CI); ``x11`` a running X server.
BACKENDS = ("egl", "x11")
#: What to install when no driver opens (Debian / Ubuntu package names).
DRIVER_HINT = ("install Mesa's OpenGL and EGL drivers "
               "(Debian/Ubuntu: apt-get install libegl1 libgl1 libgl1-mesa-dri)")


def display_available() -> bool:
    """Whether a window could be opened: an X (``DISPLAY``) or Wayland display is set."""
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def create_context(backend: str = "egl", *, require: int = GL_VERSION) -> moderngl.Context:
    """A standalone (windowless) moderngl context, OpenGL ``require`` core or newer.

    Parameters
    ----------
    backend : {'egl', 'x11'}
        ``'egl'`` works without a display (Mesa llvmpipe renders on the CPU).
    require : int
        Minimum OpenGL version code (330 for 3.3).

    Raises
    ------
    GLUnavailableError
        moderngl is not installed, no driver could be loaded, or the driver is too old; the
        message says which and what to install.
    """
    if backend not in BACKENDS:
        raise InputError(f"GL 'backend' must be one of {list(BACKENDS)}, got {backend!r}")
    try:
        import moderngl
    except ImportError as exc:
        raise GLUnavailableError(
            f"the player needs moderngl, which is not installed here ({exc}): "
            "pip install moderngl"
        ) from exc
    try:
        # moderngl's stub types `backend` wrongly (as a settings dict); it takes the name.
        ctx = moderngl.create_standalone_context(
            require=require, backend=backend)  # type: ignore[arg-type]
    except Exception as exc:  # glcontext raises bare Exceptions whose text names the library
        detail = " ".join(str(exc).split()) or type(exc).__name__
        raise GLUnavailableError(
            f"cannot create an OpenGL {require // 100}.{require % 100 // 10} context with "
            f"{backend.upper()} ({detail}); {DRIVER_HINT}"
        ) from exc
    if ctx.version_code < require:
        version = ctx.version_code
        ctx.release()
        raise GLUnavailableError(
            f"the OpenGL driver offers version {version // 100}.{version % 100 // 10}, the player "
            f"needs {require // 100}.{require % 100 // 10}; {DRIVER_HINT}"
        )
    log.debug("GL context: %s, version %d", ctx.info.get("GL_RENDERER"), ctx.version_code)
    return ctx
