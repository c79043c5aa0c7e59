#version 460
// The rasterizer's wireframe pass (after the resolve): one invocation per triangle record,
// those of its edges that are the mesh triangle's (Tri.edges: not the clip plane's edges nor
// the diagonals of a clipped polygon's fan) drawn with the seed's Bresenham / midpoint line in the wire colour over the
// resolved colours, no depth test. Mirrors params::raster::wire_pixels: the pixel holding
// each snapped end point, the walk from the lexicographically smaller end (a shared edge gives
// the same pixels from both triangles), 8-connected, both ends included. Every pixel writes
// the same value, so overlapping edges need no atomics.
#extension GL_GOOGLE_include_directive : require

layout(local_size_x = 64) in;

#define SAMPLER_TYPES_ONLY
#include "common/sampler.glsl"
#undef SAMPLER_TYPES_ONLY
#include "common/raster.glsl"

layout(set = 0, binding = 1, std430) buffer Colors { vec4 colors[]; };

void line(ivec2 a, ivec2 b, vec4 c) {
    if (a.x > b.x || (a.x == b.x && a.y > b.y)) {
        ivec2 t = a;
        a = b;
        b = t;
    }
    ivec2 p = a >> 8, e = b >> 8;
    int dx = abs(e.x - p.x), dy = -abs(e.y - p.y);
    int sx = p.x < e.x ? 1 : -1, sy = p.y < e.y ? 1 : -1;
    int err = dx + dy;
    for (;;) {
        if (p.x >= 0 && p.y >= 0 && p.x < int(pc.width) && p.y < int(pc.height)) {
            colors[uint(p.y) * pc.width + uint(p.x)] = c;
        }
        if (p == e) break;
        int e2 = 2 * err;
        if (e2 >= dy) {
            err += dy;
            p.x += sx;
        }
        if (e2 <= dx) {
            err += dx;
            p.y += sy;
        }
    }
}

void main() {
    uint local = (gl_WorkGroupID.y * gl_NumWorkGroups.x + gl_WorkGroupID.x) * 64u
        + gl_LocalInvocationIndex;
    if (local >= pc.tri_count) return;
    uint r = local;
    vec4 c = unorm8_quotient(uvec4(pc.wire_color, pc.wire_color >> 8, pc.wire_color >> 16,
                                   pc.wire_color >> 24) & 255u, 0u);
    ivec2 v0 = ivec2(tris[r].v[0], tris[r].v[1]);
    ivec2 v1 = ivec2(tris[r].v[2], tris[r].v[3]);
    ivec2 v2 = ivec2(tris[r].v[4], tris[r].v[5]);
    uint edges = tris[r].edges;
    if ((edges & 1u) != 0u) line(v0, v1, c);
    if ((edges & 2u) != 0u) line(v1, v2, c);
    if ((edges & 4u) != 0u) line(v2, v0, c);
}
