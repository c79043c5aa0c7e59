#version 460
// The rasterizer's visibility pass: one invocation per (triangle record, 64x64 tile) pair of
// the host's work list, over the pixels of the record's bounding box within the tile (no
// invocation loops more than 4096 times: lavapipe ends any loop after 65535 iterations), integer edge functions with the top-left rule (src/params/raster.rs), the depth
// from the record's plane in precise f32 steps, and atomicMin of the 64-bit key depth | record
// into the visibility buffer (lavapipe has 64-bit buffer atomics, not image atomics). The CPU
// twin is reference::raster::visibility.
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_shader_atomic_int64 : require

layout(local_size_x = 64) in;

#define SAMPLER_TYPES_ONLY
#include "common/sampler.glsl"
#undef SAMPLER_TYPES_ONLY
#include "common/raster.glsl"

layout(set = 0, binding = 1, std430) buffer Vis { uint64_t vis[]; };
// (record, tile y << 16 | tile x) per invocation.
layout(set = 0, binding = 2, std430) readonly buffer Work { uvec2 work[]; };

#define TILE 64

void main() {
    uint local = (gl_WorkGroupID.y * gl_NumWorkGroups.x + gl_WorkGroupID.x) * 64u
        + gl_LocalInvocationIndex;
    if (local >= pc.work_count) return;
    uint r = min(work[local].x, pc.tri_count - 1u);
    int tx = int(work[local].y & 0xffffu) * TILE, ty = int(work[local].y >> 16) * TILE;
    i64vec2 v0 = vertex(r, 0u), v1 = vertex(r, 1u), v2 = vertex(r, 2u);
    // Edge i is opposite vertex i; a covered centre has every E > 0, or E = 0 on a top-left
    // edge: E + bias > 0 with bias 1 there, 0 elsewhere.
    int64_t b0 = top_left(v1, v2) ? 1l : 0l;
    int64_t b1 = top_left(v2, v0) ? 1l : 0l;
    int64_t b2 = top_left(v0, v1) ? 1l : 0l;
    // The box lies within the screen (host-clamped); clamp again so no input reads or
    // writes outside the buffers.
    int x0 = max(max(tris[r].bbox[0], 0), tx), y0 = max(max(tris[r].bbox[1], 0), ty);
    int x1 = min(min(tris[r].bbox[2], int(pc.width) - 1), tx + TILE - 1);
    int y1 = min(min(tris[r].bbox[3], int(pc.height) - 1), ty + TILE - 1);
    if (x0 > x1 || y0 > y1) return;
    float z0 = tris[r].zplane[0], zx = tris[r].zplane[1], zy = tris[r].zplane[2];
    // Steps of each edge function per pixel: E(p + (256, 0)) = E(p) - 256 dy.
    i64vec3 step_x = -ONE * i64vec3(v2.y - v1.y, v0.y - v2.y, v1.y - v0.y);
    i64vec3 step_y = ONE * i64vec3(v2.x - v1.x, v0.x - v2.x, v1.x - v0.x);
    i64vec2 p = centre(x0, y0);
    i64vec3 row = i64vec3(edge_fn(v1, v2, p), edge_fn(v2, v0, p), edge_fn(v0, v1, p))
        + i64vec3(b0, b1, b2);
    for (int py = y0; py <= y1; ++py) {
        i64vec3 e = row;
        precise float dy = float(int64_t(py) * ONE + ONE / 2l - v0.y);
        for (int px = x0; px <= x1; ++px) {
            if (e.x > 0l && e.y > 0l && e.z > 0l) {
                precise float dx = float(int64_t(px) * ONE + ONE / 2l - v0.x);
                precise float z = (z0 + zx * dx) + zy * dy;
                // Also maps NaN and -0.0 to +0.0, so the key's bits order as depths do.
                z = z > 0.0 ? min(z, 1.0) : 0.0;
                // The far plane: depth 1.0 fails the depth test, as the driver's LESS against
                // its 1.0 clear (RasterTri::drawn_depth).
                if (z < 1.0) {
                    uint64_t key = (uint64_t(floatBitsToUint(z)) << 32) | uint64_t(r);
                    atomicMin(vis[uint(py) * pc.width + uint(px)], key);
                }
            }
            e += step_x;
        }
        row += step_y;
    }
}
