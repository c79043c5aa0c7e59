#version 460
// What an application draws a textured mesh with, the rasterizer benchmark's anchor: an indexed
// triangle list from one buffer of the mesh's unique vertices (position and uv interleaved),
// one clip matrix, uv the only varying (src/gpu/ops/raster_app.rs).

layout(location = 0) in vec3 a_pos;
layout(location = 1) in vec2 a_uv;

layout(location = 0) out vec2 v_uv;

layout(push_constant) uniform Push {
    // Object space to clip space (Scene::clip_matrix), columns.
    mat4 clip;
} pc;

void main() {
    gl_Position = pc.clip * vec4(a_pos, 1.0);
    v_uv = a_uv;
}
