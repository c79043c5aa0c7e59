#version 460
// The rasterizer's driver oracle, vertex stage: the driver's own graphics pipeline draws the
// same setup records as shaders/raster.comp (src/params/raster.rs), three vertices per record
// pulled by gl_VertexIndex (a non-indexed triangle list, so record r is primitive r). Positions
// are the snapped fixed-point vertices over a power-of-two scale S (the viewport spans
// [-S, S] pixels per axis, src/gpu/ops/raster_driver.rs), exact in f32, so the driver snaps
// them back to the same 1/256 grid; w = 1/q for perspective-correct attributes (x w / w moves
// a vertex by far less than half a grid step). The depth at each vertex is the record's plane
// there. The mesh triangle's id travels flat (gl_PrimitiveID would need the geometryShader
// feature in the fragment stage).
#extension GL_GOOGLE_include_directive : require

#define SAMPLER_TYPES_ONLY
#include "common/sampler.glsl"
#undef SAMPLER_TYPES_ONLY
#include "common/raster.glsl"

layout(location = 0) out vec2 v_uv;
layout(location = 1) out vec3 v_normal;
layout(location = 2) out vec3 v_pos;
layout(location = 3) flat out uint v_id;

// The viewport's half side S, a power of two (the host's raster_driver::view_scale, which
// makes the viewport and this define from one value).
// The host always defines it; the default lets the stage compile alone (the no-define pass
// of `texmap shaders`).
#ifndef VIEW_SCALE
#define VIEW_SCALE 2u
#endif
float view_scale() {
    return float(VIEW_SCALE);
}

void main() {
    uint r = min(uint(gl_VertexIndex) / 3u, pc.tri_count - 1u);
    uint k = uint(gl_VertexIndex) % 3u;
    ivec2 v = ivec2(tris[r].v[2u * k], tris[r].v[2u * k + 1u]);
    vec2 ndc = vec2(v) / (float(ONE) * view_scale());
    precise float dx = float(v.x - tris[r].v[0]);
    precise float dy = float(v.y - tris[r].v[1]);
    precise float z = (tris[r].zplane[0] + tris[r].zplane[1] * dx) + tris[r].zplane[2] * dy;
    z = clamp(z, 0.0, 1.0);
    // Affine: w = 1 makes the driver's interpolation screen-linear.
    float w = pc.interpolation == 0u ? 1.0 / tris[r].q[k] : 1.0;
    gl_Position = vec4(ndc * w, z * w, w);
    v_uv = vec2(tris[r].uv[2u * k], tris[r].uv[2u * k + 1u]);
    v_normal = vec3(tris[r].normal[3u * k], tris[r].normal[3u * k + 1u], tris[r].normal[3u * k + 2u]);
    v_pos = vec3(tris[r].pos[3u * k], tris[r].pos[3u * k + 1u], tris[r].pos[3u * k + 2u]);
    v_id = tris[r].id + 1u;
}
