#version 460
// The rasterizer's visibility pass: one invocation per (triangle record, 64x64 tile) pair of
// the host's work list, or per 16x16 sub-tile where the record's box within the tile is large
// (ops::raster::for_each_work: the lanes of a large triangle share its pixels), over the pixels
// of the record's bounding box within it (no invocation loops more than 4096 times: lavapipe
// ends any loop after 65535 iterations), integer edge functions with the top-left rule
// (src/params/raster.rs), the depth
// from the record's plane in precise f32 steps, and atomicMin of the 64-bit key depth | record
// into the visibility buffer (lavapipe has 64-bit buffer atomics, not image atomics). The CPU
// twin is reference::raster::visibility.
//
// Without 64-bit buffer atomics (INT64_ATOMICS 0, common/int64.glsl) the same buffer is 32-bit
// words, pixel i's key as words 2i (record) and 2i + 1 (depth bits): the bytes of the u64 key.
// Two dispatches of this shader make the key's minimum: RASTER_PASS 1 atomicMin of the depth
// word, then RASTER_PASS 2 atomicMin of the record word by the fragments whose depth equals the
// stored one: min(depth), then the least record at that depth, which is the u64 minimum.
// RASTER_PASS 0 is the single 64-bit pass.
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
#define RASTER_EDGES
#define TRI_PAIRS

layout(local_size_x = 64) in;

#define SAMPLER_TYPES_ONLY
#include "common/sampler.glsl"
#undef SAMPLER_TYPES_ONLY
#include "common/raster.glsl"

// The default: the one pass where the device has the atomics, else the depth pass.
#ifndef RASTER_PASS
#if INT64_ATOMICS
#define RASTER_PASS 0
#else
#define RASTER_PASS 1
#endif
#endif
#if RASTER_PASS == 0
#if !INT64_ATOMICS
#error "RASTER_PASS 0 needs 64-bit buffer atomics: run passes 1 and 2"
#endif
#extension GL_EXT_shader_atomic_int64 : require
layout(set = 0, binding = 1, std430) buffer Vis { uint64_t vis[]; };
#else
layout(set = 0, binding = 1, std430) buffer Vis { uint vis[]; };
#endif
// (record | SUB_FLAG for a sub-tile, tile y << 16 | tile x in SUB units) per invocation.
layout(set = 0, binding = 2, std430) readonly buffer Work { uvec2 work[]; };

#define TILE 64
#define SUB 16
#define SUB_FLAG 0x80000000u

// A covered centre (px, py) of record r (cover, below): its depth, then this pass's atomic.
void fragment(uint r, int px, int py, int ax, float dy, vec3 zp) {
    float z;
    if (!fragment_depth(px, ax, dy, zp, z)) return;
    uint pixel = uint(py) * pc.width + uint(px);
#if RASTER_PASS == 0
    uint64_t key = (uint64_t(floatBitsToUint(z)) << 32) | uint64_t(r);
    atomicMin(vis[pixel], key);
#elif RASTER_PASS == 1
    atomicMin(vis[2u * pixel + 1u], floatBitsToUint(z));
#else
    // The depth word is final (pass 1 ended before this dispatch began).
    if (vis[2u * pixel + 1u] == floatBitsToUint(z)) {
        atomicMin(vis[2u * pixel], r);
    }
#endif
}

#if INT64
// The covered columns of a row, exactly: edge c is E(k) = e[c] + k s[c] at column x0 + k (bias
// included), covered where E(k) > 0. An f32 quotient finds each bound within one column (its
// error is below half a column wherever the bound lies within 2^20 columns; beyond that the
// clamp keeps it outside the row), and exact i64 tests at the bound and its neighbour settle
// it: the same columns the per-pixel test covers. Returns (lo, hi), empty where lo > hi.
ivec2 row_span(i64vec3 e, i64vec3 s, int last) {
    int lo = 0, hi = last;
    [[unroll]] for (int c = 0; c < 3; ++c) {
        int64_t ec = e[c], sc = s[c];
        if (sc == 0l) {
            if (ec <= 0l) hi = -1;
            continue;
        }
        // The root of E: k = -e / s, clamped to columns where the f32 error stays below one.
        float q = clamp(float(-ec) / float(sc), -2.0, 1048576.0);
        if (sc > 0l) {
            // The least k with E(k) > 0: floor(q) + 1, moved by one where the tests say so.
            int k = int(floor(q)) + 1;
            if (ec + sc * int64_t(k) <= 0l) k += 1;
            if (ec + sc * int64_t(k - 1) > 0l) k -= 1;
            lo = max(lo, k);
        } else {
            // The greatest k with E(k) > 0: ceil(q) - 1, moved likewise.
            int k = int(ceil(q)) - 1;
            if (ec + sc * int64_t(k) <= 0l) k -= 1;
            if (ec + sc * int64_t(k + 1) > 0l) k += 1;
            hi = min(hi, k);
        }
    }
    return ivec2(lo, hi);
}
#endif

#if !INT64
// E(p) of edge a -> b in int: exact where every difference is below 2^15 in magnitude.
int edge_fn32(ivec2 a, ivec2 b, ivec2 p) {
    return (b.x - a.x) * (p.y - a.y) - (b.y - a.y) * (p.x - a.x);
}
#endif

// Record r over the pixels of its box within the span x span square at (tx, ty).
void cover(uint r, int tx, int ty, int span) {
    // The vertices (texel 0, texel 1's xy), the box (texel 4), the depth plane (texel 5's xyz).
    uvec4 t0 = tri_texel(r, 0u), t1 = tri_texel(r, 1u), t4 = tri_texel(r, 4u);
    FIX2 v0 = FIX2(ivec2(t0.xy)), v1 = FIX2(ivec2(t0.zw)), v2 = FIX2(ivec2(t1.xy));
    // Edge i is opposite vertex i; a covered centre has every E > 0, or E = 0 on a top-left
    // edge: E + bias > 0 with bias 1 there, 0 elsewhere.
    int b0 = top_left(v1, v2) ? 1 : 0;
    int b1 = top_left(v2, v0) ? 1 : 0;
    int b2 = top_left(v0, v1) ? 1 : 0;
    // The box lies within the screen (host-clamped); clamp again so no input reads or
    // writes outside the buffers.
    ivec4 bbox = ivec4(t4);
    int x0 = max(max(bbox[0], 0), tx), y0 = max(max(bbox[1], 0), ty);
    int x1 = min(min(bbox[2], int(pc.width) - 1), tx + span - 1);
    int y1 = min(min(bbox[3], int(pc.height) - 1), ty + span - 1);
    if (x0 > x1 || y0 > y1) return;
    vec3 zp = uintBitsToFloat(tri_texel(r, 5u).xyz);
    FIX2 p = centre(x0, y0);
    // Steps of each edge function per pixel: E(p + (256, 0)) = E(p) - 256 dy.
#if INT64
    i64vec3 step_x = -int64_t(ONE) * i64vec3(v2.y - v1.y, v0.y - v2.y, v1.y - v0.y);
    i64vec3 step_y = int64_t(ONE) * i64vec3(v2.x - v1.x, v0.x - v2.x, v1.x - v0.x);
    i64vec3 row = i64vec3(edge_fn(v1, v2, p), edge_fn(v2, v0, p), edge_fn(v0, v1, p))
        + i64vec3(b0, b1, b2);
#else
    // The centres swept (one step past the box included) and the vertices within 2^15 (128
    // pixels) on each axis: every difference below 2^15, each product below 2^30, so every E
    // (bias included) is exact in int, the same integer as the words give, at a fraction of
    // their cost. Most records of a mesh take this path; larger ones the words below.
    ivec2 lo = min(min(min(v0, v1), v2), p);
    ivec2 hi = max(max(max(v0, v1), v2), centre(x1 + 1, y1 + 1));
    if (all(lessThan(hi - lo, ivec2(32768)))) {
        ivec3 sx = -ONE * ivec3(v2.y - v1.y, v0.y - v2.y, v1.y - v0.y);
        ivec3 sy = ONE * ivec3(v2.x - v1.x, v0.x - v2.x, v1.x - v0.x);
        ivec3 row32 = ivec3(edge_fn32(v1, v2, p), edge_fn32(v2, v0, p), edge_fn32(v0, v1, p))
            + ivec3(b0, b1, b2);
        for (int py = y0; py <= y1; ++py) {
            ivec3 e = row32;
            precise float dy = float(py * ONE + ONE / 2 - v0.y);
            for (int px = x0; px <= x1; ++px) {
                if (e.x > 0 && e.y > 0 && e.z > 0) fragment(r, px, py, v0.x, dy, zp);
                e += sx;
            }
            row32 += sy;
        }
        return;
    }
    // 256 |d| < 2^32: the steps need the 64-bit words too.
    uvec2 step_x[3] = uvec2[3](w64_imul(-ONE, v2.y - v1.y), w64_imul(-ONE, v0.y - v2.y),
                               w64_imul(-ONE, v1.y - v0.y));
    uvec2 step_y[3] = uvec2[3](w64_imul(ONE, v2.x - v1.x), w64_imul(ONE, v0.x - v2.x),
                               w64_imul(ONE, v1.x - v0.x));
    uvec2 row[3] = uvec2[3](w64_add(edge_fn(v1, v2, p), uvec2(uint(b0), 0u)),
                            w64_add(edge_fn(v2, v0, p), uvec2(uint(b1), 0u)),
                            w64_add(edge_fn(v0, v1, p), uvec2(uint(b2), 0u)));
#endif
    for (int py = y0; py <= y1; ++py) {
#if INT64
        i64vec3 e = row;
#else
        uvec2 e[3] = row;
#endif
        // Below 2^24: exact in int, and the same float as the 64-bit difference.
        precise float dy = float(py * ONE + ONE / 2 - int(v0.y));
#if INT64
        // Only the covered columns: a vector of lanes loops as long as its longest span.
        ivec2 k = row_span(e, step_x, x1 - x0);
        for (int px = x0 + k.x; px <= x0 + k.y; ++px) {
            fragment(r, px, py, int(v0.x), dy, zp);
        }
#else
        for (int px = x0; px <= x1; ++px) {
            bool inside = w64_gt0(e[0]) && w64_gt0(e[1]) && w64_gt0(e[2]);
            if (inside) fragment(r, px, py, int(v0.x), dy, zp);
            for (uint k = 0u; k < 3u; ++k) e[k] = w64_add(e[k], step_x[k]);
        }
#endif
#if INT64
        row += step_y;
#else
        for (uint k = 0u; k < 3u; ++k) row[k] = w64_add(row[k], step_y[k]);
#endif
    }
}

void main() {
    uint local = (gl_WorkGroupID.y * gl_NumWorkGroups.x + gl_WorkGroupID.x) * 64u
        + gl_LocalInvocationIndex;
    if (local >= pc.work_count) return;
    uvec2 entry = work[local];
    uint r = min(entry.x & ~SUB_FLAG, pc.tri_count - 1u);
    int span = (entry.x & SUB_FLAG) != 0u ? SUB : TILE;
    int tx = int(entry.y & 0xffffu) * SUB, ty = int(entry.y >> 16) * SUB;
    cover(r, tx, ty, span);
}
