"""GLSL 3.30 core sources of the player's programs (kept apart so the renderer reads as Python)."""

from __future__ import annotations

__all__ = ["GRID", "HUD", "MAX_BONES", "MESH", "PROXY", "SPHERES", "STICKS"]

#: Bones a proxy mesh may have (the uniform block holds one 64-byte matrix each: 8 KiB).
MAX_BONES = 128

_SHADE = """
vec3 shade(vec3 n, vec3 colour) {
    // A key light from above-front and a weak fill from behind: enough to read limb depth.
    vec3 key = normalize(vec3(0.4, 0.9, 0.55));
    vec3 fill = normalize(vec3(-0.5, 0.3, -0.6));
    float k = max(dot(n, key), 0.0);
    float f = max(dot(n, fill), 0.0);
    return colour * (0.28 + 0.62 * k + 0.18 * f);
}
"""

_FRAGMENT = """
#version 330
in vec3 v_normal;
in vec3 v_colour;
out vec4 f_colour;
""" + _SHADE + """
void main() {
    f_colour = vec4(shade(normalize(v_normal), v_colour), 1.0);
}
"""

SPHERES = {
    "vertex_shader": """
#version 330
uniform mat4 u_vp;
in vec3 in_pos;
in vec3 in_normal;
in vec3 in_center;
in float in_radius;
in vec3 in_colour;
out vec3 v_normal;
out vec3 v_colour;
void main() {
    v_normal = in_normal;
    v_colour = in_colour;
    gl_Position = u_vp * vec4(in_center + in_radius * in_pos, 1.0);
}
""",
    "fragment_shader": _FRAGMENT,
}

STICKS = {
    "vertex_shader": """
#version 330
uniform mat4 u_vp;
in vec3 in_pos;      // unit cylinder: y in [0, 1] along the bone, radius 1
in vec3 in_normal;
in vec3 in_start;
in vec3 in_end;
in float in_radius;
in vec3 in_colour;
out vec3 v_normal;
out vec3 v_colour;
void main() {
    vec3 axis = in_end - in_start;
    float len = length(axis);
    vec3 dir = len > 1e-9 ? axis / len : vec3(0.0, 1.0, 0.0);
    vec3 ref = abs(dir.z) < 0.9 ? vec3(0.0, 0.0, 1.0) : vec3(1.0, 0.0, 0.0);
    vec3 u = normalize(cross(dir, ref));
    vec3 w = cross(u, dir);
    vec3 world = in_start + dir * (in_pos.y * len) + (u * in_pos.x + w * in_pos.z) * in_radius;
    v_normal = u * in_normal.x + w * in_normal.z;
    v_colour = in_colour;
    gl_Position = u_vp * vec4(world, 1.0);
}
""",
    "fragment_shader": _FRAGMENT,
}

PROXY = {
    "vertex_shader": f"""
#version 330
uniform mat4 u_vp;
layout(std140) uniform Bones {{
    // columns: local x, the bone's direction (w: its length), local z, its start joint
    mat4 u_bone[{MAX_BONES}];
}};
in vec3 in_offset;
in vec3 in_normal;
in float in_bone;
in float in_end;
in vec3 in_colour;
out vec3 v_normal;
out vec3 v_colour;
void main() {{
    mat4 m = u_bone[int(in_bone + 0.5)];
    vec3 world = (m * vec4(in_offset, 1.0)).xyz + in_end * m[1].w * m[1].xyz;
    v_normal = mat3(m) * in_normal;
    v_colour = in_colour;
    gl_Position = u_vp * vec4(world, 1.0);
}}
""",
    "fragment_shader": _FRAGMENT,
}

MESH = {
    "vertex_shader": """
#version 330
uniform mat4 u_vp;
in vec3 in_pos;
in vec3 in_normal;
in vec3 in_colour;
out vec3 v_normal;
out vec3 v_colour;
void main() {
    v_normal = in_normal;
    v_colour = in_colour;
    gl_Position = u_vp * vec4(in_pos, 1.0);
}
""",
    "fragment_shader": _FRAGMENT,
}

GRID = {
    "vertex_shader": """
#version 330
uniform mat4 u_vp;
uniform vec3 u_offset;
in vec3 in_pos;
out vec2 v_floor;
void main() {
    v_floor = in_pos.xz;  // the distance is taken per fragment: a line's ends are both far out
    gl_Position = u_vp * vec4(in_pos + u_offset, 1.0);
}
""",
    "fragment_shader": """
#version 330
uniform vec3 u_colour;
uniform vec3 u_background;
uniform vec2 u_fade;        // distances from the grid's centre where fading starts and ends
in vec2 v_floor;
out vec4 f_colour;
void main() {
    // Fading into the background hides the far lines' moire and the grid's edge.
    float fade = smoothstep(u_fade.x, u_fade.y, length(v_floor));
    f_colour = vec4(mix(u_colour, u_background, fade), 1.0);
}
""",
}

HUD = {
    "vertex_shader": """
#version 330
uniform vec2 u_viewport;    // framebuffer size, pixels
uniform vec2 u_atlas;       // atlas size, pixels
uniform vec2 u_cell;        // glyph cell size, pixels
uniform float u_columns;
in vec2 in_corner;          // unit quad corner, (0, 0) top-left
in vec4 in_rect;            // x, y (top-left, y down), width, height in pixels
in float in_glyph;          // atlas index, or -1 for the backdrop panel
out vec2 v_uv;
out float v_glyph;
void main() {
    vec2 px = in_rect.xy + in_corner * in_rect.zw;
    gl_Position = vec4(px.x / u_viewport.x * 2.0 - 1.0, 1.0 - px.y / u_viewport.y * 2.0, 0.0, 1.0);
    float g = max(in_glyph, 0.0);
    vec2 cell = vec2(mod(g, u_columns), floor(g / u_columns));
    v_uv = (cell * u_cell + in_corner * u_cell) / u_atlas;
    v_glyph = in_glyph;
}
""",
    "fragment_shader": """
#version 330
uniform sampler2D u_texture;
uniform vec3 u_text;
uniform vec4 u_panel;
in vec2 v_uv;
in float v_glyph;
out vec4 f_colour;
void main() {
    if (v_glyph < -0.5) {
        f_colour = u_panel;
    } else {
        f_colour = vec4(u_text, texture(u_texture, v_uv).r);
    }
}
""",
}
