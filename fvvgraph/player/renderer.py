"""The moderngl renderer: a :class:`~fvvgraph.player.scene.Scene` in, an image out.

Skeleton mode draws instanced joint spheres and bone sticks (one draw call each); proxy mode
draws every bone's capsule from one vertex buffer built once per layout, with only the bone
matrices (a uniform block) changing per frame; mesh mode draws a posed body mesh whose faces and
colours stay on the GPU while only its vertices and normals are uploaded per frame. A ground grid
(or a plain backdrop) and the HUD (text from a glyph atlas texture) complete the frame. MSAA is
off by default: llvmpipe pays for every sample.
"""

from __future__ import annotations

import logging
from typing import TYPE_CHECKING, Any

import numpy as np

from fvvgraph.errors import InputError
from fvvgraph.player import _shaders
from fvvgraph.player.geometry import grid_lines, proxy_mesh, sphere_mesh, stick_mesh
from fvvgraph.player.hud import glyph_atlas, layout_text
from fvvgraph.player.scene import BodyMesh, Scene, bone_colours
from fvvgraph.proxy_body import bone_frames
from fvvgraph.skeleton import SkeletonLayout

if TYPE_CHECKING:
    import moderngl

__all__ = ["BACKGROUND", "GRID_SPACING", "Renderer", "bone_matrices"]

log = logging.getLogger(__name__)

#: Clear colour, RGB in [0, 1].
BACKGROUND = (0.11, 0.12, 0.14)
#: Ground grid spacing, metres.
GRID_SPACING = 0.5
_GRID_COLOUR = (0.32, 0.34, 0.38)
_MAX_SIZE = 8192


def bone_matrices(joints: np.ndarray, bones: np.ndarray) -> np.ndarray:
    """Per-bone frames for the proxy shader, laid out as std140 ``mat4`` (column-major).

    Parameters
    ----------
    joints : (J, 3) float, metres
    bones : (B, 2) int
        Start and end joint of each bone.

    Returns
    -------
    (B, 4, 4) float32 indexed ``[bone, column, row]``: columns are the local x axis, the bone's
    unit direction with its length in ``w``, the local z axis, and the start joint (``w = 1``).
    A bone with a missing (NaN) or coincident joint is all zeros, which collapses its capsule.
    """
    start = joints[bones[:, 0]]
    axis = joints[bones[:, 1]] - start
    length = np.linalg.norm(axis, axis=1)
    ok = np.isfinite(length) & (length > 1e-9)
    direction = np.zeros_like(axis)
    direction[ok] = axis[ok] / length[ok, None]
    u, direction, w = bone_frames(direction)
    out = np.zeros((len(bones), 4, 4), dtype=np.float32)
    out[:, 0, :3] = u
    out[:, 1, :3] = direction
    out[:, 1, 3] = np.where(ok, length, 0.0)
    out[:, 2, :3] = w
    out[:, 3, :3] = np.where(ok[:, None], start, 0.0)
    out[:, 3, 3] = 1.0
    out[~ok] = 0.0
    return out


class _LayoutBuffers:
    """GPU resources of one layout: proxy capsules (static) and skeleton instance buffers."""

    def __init__(self, ctx: moderngl.Context, programs: dict[str, Any],
                 static: dict[str, Any], layout: SkeletonLayout) -> None:
        self.bones = np.array(layout.bones, dtype=np.int64).reshape(-1, 2)
        if len(self.bones) > _shaders.MAX_BONES:
            raise InputError(
                f"layout '{layout.name}': the player draws at most {_shaders.MAX_BONES} bones, "
                f"got {len(self.bones)}"
            )
        proxy = proxy_mesh(layout)
        colours = bone_colours(layout)[proxy.bone.astype(np.int64)]
        vertex = np.hstack([proxy.offsets, proxy.normals, proxy.bone[:, None],
                            proxy.end_weight[:, None], colours]).astype(np.float32)
        self.proxy_vbo = ctx.buffer(vertex.tobytes())
        self.proxy_ibo = ctx.buffer(proxy.faces.tobytes())
        self.proxy_vao = ctx.vertex_array(
            programs["proxy"],
            [(self.proxy_vbo, "3f 3f 1f 1f 3f", "in_offset", "in_normal", "in_bone", "in_end",
              "in_colour")],
            index_buffer=self.proxy_ibo, index_element_size=4,
        )
        self.ubo = ctx.buffer(reserve=_shaders.MAX_BONES * 64, dynamic=True)
        J, B = layout.n_joints, max(len(self.bones), 1)
        self.sphere_inst = ctx.buffer(reserve=J * 7 * 4, dynamic=True)
        self.stick_inst = ctx.buffer(reserve=B * 10 * 4, dynamic=True)
        self.sphere_vao = ctx.vertex_array(
            programs["spheres"],
            [(static["sphere_vbo"], "3f 3f", "in_pos", "in_normal"),
             (self.sphere_inst, "3f 1f 3f/i", "in_center", "in_radius", "in_colour")],
            index_buffer=static["sphere_ibo"], index_element_size=4,
        )
        self.stick_vao = ctx.vertex_array(
            programs["sticks"],
            [(static["stick_vbo"], "3f 3f", "in_pos", "in_normal"),
             (self.stick_inst, "3f 3f 1f 3f/i", "in_start", "in_end", "in_radius", "in_colour")],
            index_buffer=static["stick_ibo"], index_element_size=4,
        )

    def release(self) -> None:
        for obj in (self.proxy_vao, self.sphere_vao, self.stick_vao, self.proxy_vbo,
                    self.proxy_ibo, self.ubo, self.sphere_inst, self.stick_inst):
            obj.release()


class _MeshBuffers:
    """GPU resources of one body mesh topology: faces and colours (static), vertices and
    normals (written per frame)."""

    def __init__(self, ctx: moderngl.Context, program: Any, body: BodyMesh) -> None:
        self.faces = body.faces  # the identity the cache is keyed on, kept alive
        self.colours = body.colours
        self.n_vertices = int(body.vertices.shape[0])
        self.ibo = ctx.buffer(np.ascontiguousarray(body.faces, dtype=np.uint32).tobytes())
        self.cbo = ctx.buffer(np.ascontiguousarray(body.colours, dtype=np.float32).tobytes())
        self.vbo = ctx.buffer(reserve=self.n_vertices * 6 * 4, dynamic=True)
        self.vao = ctx.vertex_array(
            program,
            [(self.vbo, "3f 3f", "in_pos", "in_normal"), (self.cbo, "3f", "in_colour")],
            index_buffer=self.ibo, index_element_size=4,
        )

    def matches(self, body: BodyMesh) -> bool:
        return (body.faces is self.faces and body.colours is self.colours
                and body.vertices.shape[0] == self.n_vertices)

    def release(self) -> None:
        for obj in (self.vao, self.vbo, self.cbo, self.ibo):
            obj.release()


class Renderer:
    """Draws scenes with a moderngl context into an offscreen framebuffer (or a window's).

    Parameters
    ----------
    ctx : moderngl.Context
        OpenGL 3.3 core context (see :func:`fvvgraph.player.context.create_context`).
    size : (width, height) int, pixels
        Size of the offscreen image.
    samples : int
        MSAA samples of the offscreen framebuffer; 0 (default) for none.
    hud_size : int, optional
        HUD font size in pixels; default ``max(10, height // 40)``.

    Examples
    --------
    >>> with Renderer(create_context(), (320, 240)) as r:   # doctest: +SKIP
    ...     image = r.render(make_scene(pose, BODY_25))        # (240, 320, 3) uint8
    """

    def __init__(self, ctx: moderngl.Context, size: tuple[int, int] = (1280, 720), *,
                 samples: int = 0, hud_size: int | None = None) -> None:
        width, height = (int(v) for v in size)
        if not (1 <= width <= _MAX_SIZE and 1 <= height <= _MAX_SIZE):
            raise InputError(f"image size must be 1..{_MAX_SIZE} px a side, got {width}x{height}")
        if samples not in (0, 2, 4, 8):
            raise InputError(f"'samples' must be one of [0, 2, 4, 8], got {samples}")
        self.ctx = ctx
        self.size = (width, height)
        self._programs: dict[str, Any] = {  # Any: moderngl types uniforms as a union
            name: ctx.program(vertex_shader=src["vertex_shader"],
                              fragment_shader=src["fragment_shader"])
            for name, src in (("spheres", _shaders.SPHERES), ("sticks", _shaders.STICKS),
                              ("proxy", _shaders.PROXY), ("mesh", _shaders.MESH),
                              ("grid", _shaders.GRID), ("hud", _shaders.HUD))
        }
        self._programs["proxy"]["Bones"].binding = 0
        sphere, stick = sphere_mesh(1), stick_mesh(8)
        self._static: dict[str, Any] = {
            "sphere_vbo": ctx.buffer(np.hstack([sphere.vertices, sphere.normals]).tobytes()),
            "sphere_ibo": ctx.buffer(sphere.faces.tobytes()),
            "stick_vbo": ctx.buffer(np.hstack([stick.vertices, stick.normals]).tobytes()),
            "stick_ibo": ctx.buffer(stick.faces.tobytes()),
            "sphere_count": sphere.faces.size,
            "stick_count": stick.faces.size,
        }
        self._grid_vbo = ctx.buffer(grid_lines(12.0, GRID_SPACING).tobytes())
        self._grid_vao = ctx.vertex_array(self._programs["grid"],
                                          [(self._grid_vbo, "3f", "in_pos")])
        self._layouts: dict[SkeletonLayout, _LayoutBuffers] = {}
        self._mesh: _MeshBuffers | None = None
        self._hud_size = hud_size or max(10, height // 40)
        atlas = glyph_atlas(self._hud_size)
        self._atlas = atlas
        self._atlas_tex = ctx.texture(atlas.image.shape[::-1], 1, atlas.image.tobytes(),
                                      alignment=1)
        # Glyph cells map one texel to one pixel: nearest keeps them crisp and never bleeds.
        self._atlas_tex.filter = (ctx.NEAREST, ctx.NEAREST)
        self._hud_corner = ctx.buffer(np.array([0, 0, 1, 0, 0, 1, 1, 1], dtype=np.float32))
        self._hud_inst = ctx.buffer(reserve=4096 * 5 * 4, dynamic=True)
        self._hud_vao = ctx.vertex_array(
            self._programs["hud"],
            [(self._hud_corner, "2f", "in_corner"),
             (self._hud_inst, "4f 1f/i", "in_rect", "in_glyph")],
        )
        self._samples = samples
        # Made on the first offscreen draw: a window draws into its own framebuffer.
        self._fbo: Any = None
        self._resolve: Any = None

    # -- resources -----------------------------------------------------------------------------

    def _offscreen(self) -> Any:
        if self._fbo is None:
            self._fbo, self._resolve = self._make_framebuffers(self._samples)
        return self._fbo

    def _make_framebuffers(self, samples: int) -> tuple[Any, Any]:
        ctx, size = self.ctx, self.size
        colour = ctx.renderbuffer(size, 4, samples=samples)
        depth = ctx.depth_renderbuffer(size, samples=samples)
        fbo = ctx.framebuffer(color_attachments=[colour], depth_attachment=depth)
        if samples == 0:
            return fbo, fbo
        resolve = ctx.framebuffer(color_attachments=[ctx.renderbuffer(size, 4)])
        return fbo, resolve

    def _buffers(self, layout: SkeletonLayout) -> _LayoutBuffers:
        buffers = self._layouts.get(layout)
        if buffers is None:
            buffers = _LayoutBuffers(self.ctx, self._programs, self._static, layout)
            self._layouts[layout] = buffers
        return buffers

    def release(self) -> None:
        """Free every GPU resource (the context itself stays the caller's)."""
        for buffers in self._layouts.values():
            buffers.release()
        self._layouts.clear()
        if self._mesh is not None:
            self._mesh.release()
            self._mesh = None
        for name in ("sphere_vbo", "sphere_ibo", "stick_vbo", "stick_ibo"):
            self._static[name].release()
        resources: tuple[Any, ...] = (self._grid_vao, self._grid_vbo, self._hud_vao,
                                      self._hud_corner, self._hud_inst, self._atlas_tex,
                                      *self._programs.values())
        for obj in resources:
            obj.release()
        fbos = [self._fbo] if self._resolve is self._fbo else [self._fbo, self._resolve]
        for fbo in (f for f in fbos if f is not None):
            for attachment in (*fbo.color_attachments, fbo.depth_attachment):
                if attachment is not None:
                    attachment.release()
            fbo.release()

    def __enter__(self) -> Renderer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()

    # -- drawing -------------------------------------------------------------------------------

    def render(self, scene: Scene) -> np.ndarray:
        """Draw ``scene`` offscreen and return the image, ``(H, W, 3) uint8``, row 0 at the top."""
        self.draw(scene)
        return self.read()

    def read(self) -> np.ndarray:
        """The last frame drawn offscreen, ``(H, W, 3) uint8``, row 0 at the top."""
        self._offscreen()
        if self._resolve is not self._fbo:
            self.ctx.copy_framebuffer(self._resolve, self._fbo)
        width, height = self.size
        data = self._resolve.read(components=3, alignment=1)
        return np.frombuffer(data, dtype=np.uint8).reshape(height, width, 3)[::-1].copy()

    def draw(self, scene: Scene, framebuffer: moderngl.Framebuffer | None = None,
             size: tuple[int, int] | None = None) -> None:
        """Draw ``scene`` into ``framebuffer`` (a window's, of ``size`` pixels), or offscreen."""
        ctx = self.ctx
        fbo = framebuffer if framebuffer is not None else self._offscreen()
        fbo.use()
        if size is None:
            size = (fbo.size[0], fbo.size[1]) if framebuffer is not None else self.size
        width, height = size
        ctx.viewport = (0, 0, width, height)
        ctx.clear(*(scene.backdrop or BACKGROUND), 1.0, depth=1.0)
        vp = scene.camera.view_projection((width, height)).T.astype(np.float32).tobytes()
        ctx.enable(ctx.DEPTH_TEST | ctx.CULL_FACE)
        ctx.disable(ctx.BLEND)
        if scene.backdrop is None:
            self._draw_grid(scene, vp)
        buffers = self._buffers(scene.layout)
        if scene.mode == "proxy":
            self._draw_proxy(scene, buffers, vp)
        elif scene.mode == "mesh":
            assert scene.body is not None  # the scene checks it
            self._draw_mesh(scene.body, vp)
        else:
            self._draw_skeleton(scene, buffers, vp)
        if scene.hud:
            self._draw_hud(scene.hud, (width, height))

    def _draw_grid(self, scene: Scene, vp: bytes) -> None:
        prog = self._programs["grid"]
        prog["u_vp"].write(vp)
        # Snapping to the spacing keeps the lines fixed on the floor as the origin follows.
        ox, oz = (round(v / GRID_SPACING) * GRID_SPACING for v in scene.grid_origin)
        prog["u_offset"].value = (ox, 0.0, oz)
        prog["u_colour"].value = _GRID_COLOUR
        prog["u_background"].value = BACKGROUND
        prog["u_fade"].value = (3.0, 9.0)
        self._grid_vao.render(self.ctx.LINES)

    def _draw_skeleton(self, scene: Scene, buffers: _LayoutBuffers, vp: bytes) -> None:
        joints = scene.joints
        ok = np.isfinite(joints).all(axis=1)
        if ok.any():
            inst = np.hstack([joints[ok], np.full((int(ok.sum()), 1), scene.joint_radius),
                              scene.colours[ok]]).astype(np.float32)
            buffers.sphere_inst.write(inst.tobytes())
            self._programs["spheres"]["u_vp"].write(vp)
            buffers.sphere_vao.render(instances=len(inst))
        bones = buffers.bones
        if len(bones):
            keep = ok[bones[:, 0]] & ok[bones[:, 1]]
            if keep.any():
                b = bones[keep]
                inst = np.hstack([joints[b[:, 0]], joints[b[:, 1]],
                                  np.full((len(b), 1), scene.bone_radius),
                                  scene.colours[b[:, 1]]]).astype(np.float32)
                buffers.stick_inst.write(inst.tobytes())
                self._programs["sticks"]["u_vp"].write(vp)
                buffers.stick_vao.render(instances=len(inst))

    def _draw_proxy(self, scene: Scene, buffers: _LayoutBuffers, vp: bytes) -> None:
        if not len(buffers.bones):
            return
        buffers.ubo.write(bone_matrices(scene.joints, buffers.bones).tobytes())
        buffers.ubo.bind_to_uniform_block(0)
        self._programs["proxy"]["u_vp"].write(vp)
        buffers.proxy_vao.render()

    def _draw_mesh(self, body: BodyMesh, vp: bytes) -> None:
        if self._mesh is None or not self._mesh.matches(body):
            if self._mesh is not None:
                self._mesh.release()
            self._mesh = _MeshBuffers(self.ctx, self._programs["mesh"], body)
        self._mesh.vbo.write(np.hstack([body.vertices.astype(np.float32), body.normals]).tobytes())
        self._programs["mesh"]["u_vp"].write(vp)
        self._mesh.vao.render()

    def _draw_hud(self, lines: tuple[str, ...], size: tuple[int, int]) -> None:
        ctx, atlas = self.ctx, self._atlas
        glyphs, panel = layout_text(lines, atlas)
        cw, ch = atlas.cell
        rects = np.empty((len(glyphs) + 1, 5), dtype=np.float32)
        rects[0] = (*panel, -1.0)
        rects[1:, 0:2] = glyphs[:, 0:2]
        rects[1:, 2:4] = (cw, ch)
        rects[1:, 4] = glyphs[:, 2]
        rects = rects[:4096]
        self._hud_inst.write(rects.tobytes())
        prog = self._programs["hud"]
        prog["u_viewport"].value = (float(size[0]), float(size[1]))
        prog["u_atlas"].value = (float(atlas.image.shape[1]), float(atlas.image.shape[0]))
        prog["u_cell"].value = (float(cw), float(ch))
        prog["u_columns"].value = float(atlas.columns)
        prog["u_text"].value = (0.95, 0.95, 0.9)
        prog["u_panel"].value = (0.0, 0.0, 0.0, 0.55)
        prog["u_texture"].value = 0
        self._atlas_tex.use(0)
        ctx.disable(ctx.DEPTH_TEST | ctx.CULL_FACE)
        ctx.enable(ctx.BLEND)
        ctx.blend_func = ctx.SRC_ALPHA, ctx.ONE_MINUS_SRC_ALPHA
        self._hud_vao.render(ctx.TRIANGLE_STRIP, instances=len(rects))
        ctx.disable(ctx.BLEND)
