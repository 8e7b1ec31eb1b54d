"""The player: walk a motion graph interactively (moderngl window) or offscreen (EGL).

Layers, each usable alone:

* :mod:`~fvvgraph.player.scene` — pure scene state (pose, layout, camera, HUD lines);
* :mod:`~fvvgraph.player.geometry` — spheres, sticks, proxy capsules, grid (trimesh, built once);
* :mod:`~fvvgraph.player.renderer` — moderngl: a scene in, an image out;
* :mod:`~fvvgraph.player.context` — an EGL standalone context or a clear ``GLUnavailableError``;
* :mod:`~fvvgraph.player.clock`, :mod:`~fvvgraph.player.playback`,
  :mod:`~fvvgraph.player.session` — time, the graph controller with cut/blend, keys and camera;
* :mod:`~fvvgraph.player.window` and :mod:`~fvvgraph.player.offscreen` — the two front ends.

Names are imported lazily: ``import fvvgraph.player`` loads neither moderngl nor pyglet.
"""

from __future__ import annotations

from fvvgraph._lazy import lazy_exports

_LAZY = {
    "ViewCamera": "fvvgraph.player.scene",
    "Scene": "fvvgraph.player.scene",
    "make_scene": "fvvgraph.player.scene",
    "orbit_camera": "fvvgraph.player.scene",
    "proxy_mesh": "fvvgraph.player.geometry",
    "Renderer": "fvvgraph.player.renderer",
    "create_context": "fvvgraph.player.context",
    "Clock": "fvvgraph.player.clock",
    "Playback": "fvvgraph.player.playback",
    "blend_poses": "fvvgraph.player.playback",
    "Player": "fvvgraph.player.session",
    "make_player": "fvvgraph.player.session",
    "render_frames": "fvvgraph.player.offscreen",
    "write_preview": "fvvgraph.player.offscreen",
    "run_window": "fvvgraph.player.window",
}

__all__ = sorted(_LAZY)


__getattr__, __dir__ = lazy_exports(__name__, _LAZY)
