// Mip chain generation on RGBA8 storage images: one level from the one before, the exact
// integer box of shaders/mip.comp (src/params/mip.rs has the rules, src/reference/mip.rs the
// CPU twin), for the RGBA8 chains FUSE2 does not take (odd extents, 2D and 3D; see
// src/gpu/ops/mip.rs). Each invocation makes four outputs along x, one texel of the packed
// level below.
//
// Why images: lavapipe loads a storage buffer lane by lane, each component behind its own
// branch, and shared memory the same way, while imageLoad is a vector gather, unpacked by
// vector code. The levels are packed: R32G32B32A32_UINT texels, each four RGBA8 texels' words
// (texel 4 q + i of a row in component i of packed texel q, the RGBA8 bytes unchanged), rows
// padded with zero words to whole packed texels. A gather then fetches four texels a lane:
// three of them make a row's footprint of four outputs, where unpacked texels took five loads
// for two (on the 4095x3071 chain most of the time was the loads).
//
// Specialised by #define (the host picks them per step):
//   DIM             2 or 3: uimage2D or uimage3D
//   TAPS_X/Y/Z      taps per axis: 1 (extent 1), 2 (even extent), 3 (odd extent)
//
// Integers only, as mip.comp's u32 path: the host takes this path only when 255 P + P/2 fits
// a u32 for the base level's denominator product P (later levels' are smaller). With weights
// wx, wy, wz, S = sum_k sum_j wy_j wz_k (sum_i wx_i v) is the same integer as the sum of
// wx wy wz v, and no partial sum exceeds S <= 255 P. The result is (S + P/2) / P, the exact
// box rounded to nearest, ties up: by the host's magic multiplier where an axis is odd
// (params::mip::Divider, as mip_fused.comp), else P is a constant power of two.
#version 460
#extension GL_GOOGLE_include_directive : require
#include "common/int64.glsl"
#if INT64
#extension GL_EXT_shader_explicit_arithmetic_types_int64 : require
#endif

// Defaults (the odd 2D case) so the file compiles on its own (`texmap shaders`).
#ifndef DIM
#define DIM 2
#endif
#ifndef TAPS_X
#define TAPS_X 3
#endif
#ifndef TAPS_Y
#define TAPS_Y 3
#endif
#ifndef TAPS_Z
#define TAPS_Z 1
#endif

// Two of lavapipe's 8-lane vectors along x, 4 rows. Measured on the 4095x3071 chain of
// unpacked texels in process CPU time: 16 x 4: 38-40 ms, 32 x 2: 38-40, 8 x 8: 42-43, 8 x 4:
// 44-49, 64 x 1: 39-59, 8 x 16: 61-80; packed, 16 x 4, 32 x 2, 64 x 1 and 8 x 8 within the
// noise of one another in wall time (19-23 ms).
layout(local_size_x = 16, local_size_y = 4, local_size_z = 1) in;

// Mirrors MipParams (src/params/mip.rs), from MipParams::fused: band.xy is this step's divider.
layout(push_constant) uniform Params {
    uvec4 src;
    uvec4 dst;
    vec4 rcp;
    uvec4 band;
} p;

#if DIM == 3
layout(set = 0, binding = 0, rgba32ui) uniform readonly uimage3D src;
layout(set = 0, binding = 1, rgba32ui) uniform writeonly uimage3D dst;
#define AT(x, y, z) ivec3(x, y, z)
#else
layout(set = 0, binding = 0, rgba32ui) uniform readonly uimage2D src;
layout(set = 0, binding = 1, rgba32ui) uniform writeonly uimage2D dst;
#define AT(x, y, z) ivec2(x, y)
#endif

// Integer weight numerators of output o along an axis of extent d with `taps` taps.
uvec3 axis_num(uint o, uint d, uint taps) {
    if (taps == 1u) return uvec3(1u, 0u, 0u);
    if (taps == 2u) return uvec3(1u, 1u, 0u);
    uint n = d >> 1;
    return uvec3(n - o, n, o + 1u);
}

// First input of output o along an axis with `taps` taps.
uint axis_first(uint o, uint taps) {
    return taps == 1u ? 0u : 2u * o;
}

#define ODD (TAPS_X == 3 || TAPS_Y == 3 || TAPS_Z == 3)

// n / d per channel by the host's Divider (multiplier m; shifts: s1 | s2 << 8). Without
// shaderInt64 (INT64 0) the high word comes from common/int64.glsl's w64_umul: the same
// integer.
uvec4 div_magic(uvec4 n, uint m, uint shifts) {
#if INT64
    uvec4 t = uvec4((u64vec4(n) * uint64_t(m)) >> 32);
#else
    uvec4 t = uvec4(w64_umul(n.x, m).y, w64_umul(n.y, m).y, w64_umul(n.z, m).y,
                    w64_umul(n.w, m).y);
#endif
    return (t + ((n - t) >> (shifts & 255u))) >> (shifts >> 8);
}

// A texel's word as its four 8-bit codes, and back.
uvec4 texel_codes(uint w) {
    return uvec4(w & 255u, (w >> 8) & 255u, (w >> 16) & 255u, w >> 24);
}

uint texel_word(uvec4 v) {
    return v.r | (v.g << 8) | (v.b << 16) | (v.a << 24);
}

// Packed source texels a row's footprint of four outputs spans: source columns 8 q to 8 q + 8
// for 3 taps, 8 q + 7 for 2, column 0 for 1 (a width of 1).
#if TAPS_X == 3
#define NQ 3
#elif TAPS_X == 2
#define NQ 2
#else
#define NQ 1
#endif

void main() {
    uvec3 g = gl_GlobalInvocationID;
    // Outputs 4 q .. 4 q + 3 of row (y, z): packed texel q.
    uint q = g.x;
    uvec3 o = uvec3(4u * q, g.yz);
    if (any(greaterThanEqual(o, p.dst.xyz))) return;
    uvec3 wy = axis_num(o.y, p.src.y, TAPS_Y);
    uvec3 wz = axis_num(o.z, p.src.z, TAPS_Z);
    uint y0 = axis_first(o.y, TAPS_Y), z0 = axis_first(o.z, TAPS_Z);
    uint x0 = TAPS_X == 1 ? 0u : 2u * q;
    uint last = (p.src.x - 1u) >> 2;
    uint n = p.src.x >> 1;
    uvec4 acc[4];
    for (int u = 0; u < 4; u++) acc[u] = uvec4(0u);
    for (uint k = 0u; k < uint(TAPS_Z); k++) {
        for (uint j = 0u; j < uint(TAPS_Y); j++) {
            uint s[4 * NQ];
            for (int i = 0; i < NQ; i++) {
                // Clamped: packed texels past the row's end hold only columns that outputs past
                // the level's end would read.
                uvec4 t = imageLoad(src, AT(min(x0 + uint(i), last), y0 + j, z0 + k));
                s[4 * i] = t.x;
                s[4 * i + 1] = t.y;
                s[4 * i + 2] = t.z;
                s[4 * i + 3] = t.w;
            }
            uint wjk = wy[j] * wz[k];
            for (int u = 0; u < 4; u++) {
#if TAPS_X == 3
                uint ou = o.x + uint(u);
                acc[u] += wjk * ((n - ou) * texel_codes(s[2 * u]) + n * texel_codes(s[2 * u + 1])
                                 + (ou + 1u) * texel_codes(s[2 * u + 2]));
#elif TAPS_X == 2
                acc[u] += wjk * (texel_codes(s[2 * u]) + texel_codes(s[2 * u + 1]));
#else
                // A width of 1: output 0 alone (the others are padding).
                acc[u] += wjk * texel_codes(s[0]);
#endif
            }
        }
    }
#if ODD
    uint d = (TAPS_X == 3 ? p.src.x : uint(TAPS_X)) * (TAPS_Y == 3 ? p.src.y : uint(TAPS_Y))
           * (TAPS_Z == 3 ? p.src.z : uint(TAPS_Z));
#else
    const uint d = uint(TAPS_X * TAPS_Y * TAPS_Z);
#endif
    // Outputs past the level's end are zero words (the padding).
    uvec4 words = uvec4(0u);
    for (int u = 0; u < 4; u++) {
#if ODD
        uvec4 v = div_magic(acc[u] + d / 2u, p.band.x, p.band.y);
#else
        uvec4 v = (acc[u] + d / 2u) / d;
#endif
        words[u] = o.x + uint(u) < p.dst.x ? texel_word(v) : 0u;
    }
    imageStore(dst, AT(q, o.y, o.z), words);
}
