"""Drawing a :class:`~fvvgraph.player.meshes.MeshScene`: one mesh, or a dissolve between two.

Outside a dissolve this is the :class:`~fvvgraph.player.renderer.Renderer`'s ``'mesh'`` mode.
Mid-dissolve, the frame is drawn twice — once with the outgoing mesh, once with the incoming —
into two offscreen colour textures, and a full-screen pass mixes them pixel by pixel,
``outgoing_weight × outgoing + (1 − outgoing_weight) × incoming``, into the target: the floor,
the HUD and the background are the same in both and come out unchanged, only the character
dissolves.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from fvvgraph.player.renderer import Renderer
from fvvgraph.player.scene import Scene

if TYPE_CHECKING:
    import moderngl

__all__ = ["MeshRenderer"]

_COMPOSITE = {
    "vertex_shader": """
#version 330
in vec2 in_corner;
out vec2 v_uv;
void main() {
    v_uv = in_corner * 0.5 + 0.5;
    gl_Position = vec4(in_corner, 0.0, 1.0);
}
""",
    "fragment_shader": """
#version 330
uniform sampler2D u_outgoing;
uniform sampler2D u_incoming;
uniform float u_weight;
in vec2 v_uv;
out vec4 f_colour;
void main() {
    f_colour = mix(texture(u_incoming, v_uv), texture(u_outgoing, v_uv), u_weight);
}
""",
}


class MeshRenderer(Renderer):
    """A :class:`Renderer` that also draws dissolves between meshes of different topology."""

    def __init__(self, ctx: moderngl.Context, size: tuple[int, int] = (1280, 720), *,
                 samples: int = 0, hud_size: int | None = None) -> None:
        super().__init__(ctx, size, samples=samples, hud_size=hud_size)
        self._composite: Any = ctx.program(vertex_shader=_COMPOSITE["vertex_shader"],
                                           fragment_shader=_COMPOSITE["fragment_shader"])
        corners = np.array([-1, -1, 1, -1, -1, 1, 1, 1], dtype=np.float32)
        self._quad_vbo = ctx.buffer(corners.tobytes())
        self._quad = ctx.vertex_array(self._composite, [(self._quad_vbo, "2f", "in_corner")])
        self._layers: dict[tuple[int, int], tuple[Any, Any]] = {}

    def _layer_pair(self, size: tuple[int, int]) -> tuple[Any, Any]:
        pair = self._layers.get(size)
        if pair is None:
            made = []
            for _ in range(2):
                colour = self.ctx.texture(size, 4)
                colour.filter = (self.ctx.NEAREST, self.ctx.NEAREST)
                depth = self.ctx.depth_renderbuffer(size)
                made.append(self.ctx.framebuffer(color_attachments=[colour],
                                                 depth_attachment=depth))
            pair = (made[0], made[1])
            self._layers[size] = pair
        return pair

    def draw(self, scene: Scene, framebuffer: moderngl.Framebuffer | None = None,
             size: tuple[int, int] | None = None) -> None:
        outgoing = getattr(scene, "outgoing", None)
        if outgoing is None or not hasattr(scene, "drawn"):
            super().draw(scene, framebuffer, size)
            return
        target = framebuffer if framebuffer is not None else self._offscreen()
        if size is None:
            size = (target.size[0], target.size[1]) if framebuffer is not None else self.size
        size = (int(size[0]), int(size[1]))
        out_fbo, in_fbo = self._layer_pair(size)
        assert scene.body is not None  # a MeshScene always has its incoming body
        super().draw(scene.drawn(outgoing), out_fbo, size)
        super().draw(scene.drawn(scene.body), in_fbo, size)
        target.use()
        ctx = self.ctx
        ctx.viewport = (0, 0, size[0], size[1])
        ctx.disable(ctx.DEPTH_TEST | ctx.CULL_FACE | ctx.BLEND)
        out_fbo.color_attachments[0].use(0)
        in_fbo.color_attachments[0].use(1)
        self._composite["u_outgoing"].value = 0
        self._composite["u_incoming"].value = 1
        self._composite["u_weight"].value = float(getattr(scene, "outgoing_weight", 0.0))
        self._quad.render(ctx.TRIANGLE_STRIP)

    def release(self) -> None:
        for pair in self._layers.values():
            for fbo in pair:
                for attachment in (*fbo.color_attachments, fbo.depth_attachment):
                    attachment.release()
                fbo.release()
        self._layers.clear()
        for obj in (self._quad, self._quad_vbo, self._composite):
            obj.release()
        super().release()
