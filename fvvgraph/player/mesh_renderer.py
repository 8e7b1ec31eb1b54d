"""Drawing a :class:`MeshScene`: one streamed mesh, or a dissolve.

A reconstructed frame goes to the GPU as it came from the file — positions, normals and
``uchar`` colours in the take's world, and its triangles — into buffers that are reused from
frame to frame (grown when a frame is bigger); the walk's root transform is a uniform the vertex
shader applies, so the CPU touches no vertex. The floor grid and the HUD are the
:class:`~fvvgraph.player.renderer.Renderer`'s.

Mid-dissolve the frame is drawn twice — floor, outgoing mesh, HUD; floor, incoming mesh, HUD —
into two offscreen colour textures, and a full-screen pass mixes them pixel by pixel,
``w × outgoing + (1 − w) × incoming``, into the target: the floor, the HUD and the background
are the same in both and come out unchanged; only the character dissolves.
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING, Any

import numpy as np

from fvvgraph.errors import InputError
from fvvgraph.io.meshseq import MeshData
from fvvgraph.player import _shaders
from fvvgraph.player.renderer import BACKGROUND, Renderer
from fvvgraph.player.scene import Scene

if TYPE_CHECKING:
    import moderngl

__all__ = ["MeshRenderer", "MeshScene"]

_STREAMED = {
    "vertex_shader": """
#version 330
uniform mat4 u_vp;
uniform mat4 u_model;
in vec3 in_pos;
in vec3 in_normal;
in vec3 in_colour;
out vec3 v_normal;
out vec3 v_colour;
void main() {
    v_normal = mat3(u_model) * in_normal;
    v_colour = in_colour;
    gl_Position = u_vp * (u_model * vec4(in_pos, 1.0));
}
""",
    "fragment_shader": _shaders._FRAGMENT,
}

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


@dataclasses.dataclass(frozen=True, eq=False)
class MeshScene(Scene):
    """A :class:`Scene` whose character is a reconstructed mesh, possibly mid-dissolve.

    A :class:`MeshRenderer` draws ``mesh`` where the skeleton
    would be (a plain :class:`~fvvgraph.player.renderer.Renderer` draws the skeleton).

    Parameters
    ----------
    mesh : MeshData
        The frame's mesh, in its take's world, as read.
    model : (4, 4) float
        The walk's root transform of the frame (column vectors).
    outgoing : MeshData, optional
        The source clip's mesh during a transition's dissolve.
    outgoing_model : (4, 4) float, optional
    outgoing_weight : float in [0, 1]
        The outgoing mesh's share of each pixel (the controller's blend weight).
    """

    mesh: MeshData | None = None
    model: np.ndarray = dataclasses.field(default_factory=lambda: np.eye(4))
    outgoing: MeshData | None = None
    outgoing_model: np.ndarray | None = None
    outgoing_weight: float = 0.0

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.mesh is None:
            raise InputError("mesh scene: 'mesh' is required")
        if (self.outgoing is None) != (self.outgoing_model is None):
            raise InputError("mesh scene: 'outgoing' and 'outgoing_model' come together")
        if not 0.0 <= self.outgoing_weight <= 1.0:
            raise InputError(f"mesh scene: 'outgoing_weight' must be in [0, 1], got "
                             f"{self.outgoing_weight!r}")


class _Streamed:
    """GPU buffers one streamed mesh is written into each frame (grown, never shrunk)."""

    def __init__(self, ctx: moderngl.Context, program: Any) -> None:
        self.ctx, self.program = ctx, program
        self.vertices = self.triangles = 0
        self.buffers: list[Any] = []
        self.vao: Any = None

    def _grow(self, vertices: int, triangles: int) -> None:
        self.release()
        self.vertices, self.triangles = int(vertices * 1.25) + 16, int(triangles * 1.25) + 16
        ctx = self.ctx
        pos = ctx.buffer(reserve=self.vertices * 12, dynamic=True)
        nrm = ctx.buffer(reserve=self.vertices * 12, dynamic=True)
        col = ctx.buffer(reserve=self.vertices * 4, dynamic=True)
        ibo = ctx.buffer(reserve=self.triangles * 12, dynamic=True)
        self.buffers = [pos, nrm, col, ibo]
        self.vao = ctx.vertex_array(
            self.program,
            [(pos, "3f", "in_pos"), (nrm, "3f", "in_normal"), (col, "3f1 x", "in_colour")],
            index_buffer=ibo, index_element_size=4)

    def draw(self, mesh: MeshData, model: np.ndarray) -> None:
        n, t = len(mesh.vertices), mesh.n_triangles
        if n > self.vertices or t > self.triangles:
            self._grow(n, t)
        pos, nrm, col, ibo = self.buffers
        pos.write(np.ascontiguousarray(mesh.vertices, dtype=np.float32))
        nrm.write(np.ascontiguousarray(mesh.shading_normals, dtype=np.float32))
        colours = np.empty((n, 4), dtype=np.uint8)
        colours[:, :3] = 204 if mesh.colours is None else mesh.colours
        colours[:, 3] = 255
        col.write(colours)
        ibo.write(np.ascontiguousarray(mesh.faces, dtype=np.uint32))
        self.program["u_model"].write(np.ascontiguousarray(model.T, dtype=np.float32))
        self.vao.render(vertices=3 * t)

    def release(self) -> None:
        if self.vao is not None:
            self.vao.release()
        for b in self.buffers:
            b.release()
        self.buffers, self.vao = [], None


class MeshRenderer(Renderer):
    """A :class:`Renderer` that also draws :class:`~fvvgraph.player.meshes.MeshScene`."""

    def __init__(self, ctx: moderngl.Context, size: tuple[int, int] = (1280, 720), *,
                 samples: int = 0, hud_size: int | None = None) -> None:
        super().__init__(ctx, size, samples=samples, hud_size=hud_size)
        self._streamed_program: Any = ctx.program(
            vertex_shader=_STREAMED["vertex_shader"],
            fragment_shader=_STREAMED["fragment_shader"])
        self._slots = (_Streamed(ctx, self._streamed_program),
                       _Streamed(ctx, self._streamed_program))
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
        if not isinstance(scene, MeshScene):
            super().draw(scene, framebuffer, size)
            return
        target = framebuffer if framebuffer is not None else self._offscreen()
        if size is None:
            size = (target.size[0], target.size[1]) if framebuffer is not None else self.size
        size = (int(size[0]), int(size[1]))
        assert scene.mesh is not None  # a MeshScene checks it
        if scene.outgoing is None:
            self._draw_layer(scene, scene.mesh, scene.model, self._slots[0], target, size)
            return
        out_fbo, in_fbo = self._layer_pair(size)
        assert scene.outgoing_model is not None  # set with the outgoing mesh
        self._draw_layer(scene, scene.outgoing, scene.outgoing_model, self._slots[1], out_fbo,
                         size)
        self._draw_layer(scene, scene.mesh, scene.model, self._slots[0], in_fbo, size)
        target.use()
        ctx = self.ctx
        ctx.viewport = (0, 0, size[0], size[1])
        ctx.disable(ctx.DEPTH_TEST | ctx.CULL_FACE | ctx.BLEND)
        out_fbo.color_attachments[0].use(0)
        in_fbo.color_attachments[0].use(1)
        self._composite["u_outgoing"].value = 0
        self._composite["u_incoming"].value = 1
        self._composite["u_weight"].value = float(scene.outgoing_weight)
        self._quad.render(ctx.TRIANGLE_STRIP)

    def _draw_layer(self, scene: MeshScene, mesh: MeshData, model: np.ndarray, slot: _Streamed,
                    fbo: Any, size: tuple[int, int]) -> None:
        ctx = self.ctx
        fbo.use()
        ctx.viewport = (0, 0, size[0], size[1])
        ctx.clear(*(scene.backdrop or BACKGROUND), 1.0, depth=1.0)
        vp = scene.camera.view_projection(size).T.astype(np.float32).tobytes()
        ctx.enable(ctx.DEPTH_TEST | ctx.CULL_FACE)
        ctx.disable(ctx.BLEND)
        if scene.backdrop is None:
            self._draw_grid(scene, vp)
        self._streamed_program["u_vp"].write(vp)
        slot.draw(mesh, model)
        if scene.hud:
            self._draw_hud(scene.hud, size)

    def release(self) -> None:
        for pair in self._layers.values():
            for fbo in pair:
                for attachment in (*fbo.color_attachments, fbo.depth_attachment):
                    attachment.release()
                fbo.release()
        self._layers.clear()
        for slot in self._slots:
            slot.release()
        for obj in (self._quad, self._quad_vbo, self._composite, self._streamed_program):
            obj.release()
        super().release()
