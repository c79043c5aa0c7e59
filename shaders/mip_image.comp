// Mip chain generation on RGBA8 storage images: one level from the one before, the exact
// integer box of shaders/mip.comp (src/params/mip.rs has the rules, src/reference/mip.rs the
// CPU twin), for the RGBA8 chains FUSE2 does not take (odd extents, 2D and 3D; see
// src/gpu/ops/mip.rs). OX outputs per invocation along x (2 from the host), which share the
// columns between their footprints.
//
// Why images: lavapipe loads a storage buffer lane by lane, each component behind its own
// branch, and shared memory the same way, while imageLoad is a vector gather, unpacked by
// vector code. On the 4095x3071 chain one such dispatch per level costs about a third of the
// CPU time of the buffer chain with its tiled two-level steps (mip_fused.comp), whose 3-tap
// loads were most of its time. The images are R8G8B8A8_UINT (rgba8ui: the codes as integers,
// the bytes of the RGBA8 level unchanged), so no conversion touches a value.
//
// Specialised by #define (the host picks them per step):
//   DIM             2 or 3: uimage2D or uimage3D
//   TAPS_X/Y/Z      taps per axis: 1 (extent 1), 2 (even extent), 3 (odd extent)
//   OX              outputs per invocation along x (1 where the source width is 1)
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

// Two of lavapipe's 8-lane vectors along x, 4 rows. Measured on the 4095x3071 chain in process
// CPU time: 16 x 4: 38-40 ms, 32 x 2: 38-40, 8 x 8: 42-43, 8 x 4: 44-49, 64 x 1: 39-59,
// 8 x 16: 61-80.
layout(local_size_x = 16, local_size_y = 4, local_size_z = 1) in;

// Mirrors MipParams (src/params/mip.rs), from MipParams::fused: band.xy is this step's divider.
layout(push_constant) uniform Params {
    uvec4 src;
    uvec4 dst;
    vec4 rcp;
    uvec4 band;
} p;

#if DIM == 3
layout(set = 0, binding = 0, rgba8ui) uniform readonly uimage3D src;
layout(set = 0, binding = 1, rgba8ui) uniform writeonly uimage3D dst;
#define AT(c) ivec3(c)
#else
layout(set = 0, binding = 0, rgba8ui) uniform readonly uimage2D src;
layout(set = 0, binding = 1, rgba8ui) uniform writeonly uimage2D dst;
#define AT(c) ivec2((c).xy)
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

#ifndef OX
#define OX 2
#endif
// OXN outputs per invocation read NX source columns: 2 OXN + 1 for 3 taps, 2 OXN for 2.
#if TAPS_X == 1
#define NX 1
#define OXN 1
#else
#define OXN OX
#define NX (2 * OX + TAPS_X - 2)
#endif

void main() {
    uvec3 g = gl_GlobalInvocationID;
    uvec3 o = uvec3(g.x * uint(OXN), g.yz);
    if (any(greaterThanEqual(o, p.dst.xyz))) return;
    uvec3 wy = axis_num(o.y, p.src.y, TAPS_Y);
    uvec3 wz = axis_num(o.z, p.src.z, TAPS_Z);
    uvec3 c0 = uvec3(axis_first(o.x, TAPS_X), axis_first(o.y, TAPS_Y), axis_first(o.z, TAPS_Z));
    uint n = p.src.x >> 1;
    uvec4 acc[OXN];
    for (int u = 0; u < OXN; u++) acc[u] = uvec4(0u);
    for (uint k = 0u; k < uint(TAPS_Z); k++) {
        for (uint j = 0u; j < uint(TAPS_Y); j++) {
            uvec4 t[NX];
            for (int i = 0; i < NX; i++) {
                // Clamped: the columns of outputs past the row's end are read but never used.
                uint x = min(c0.x + uint(i), p.src.x - 1u);
                t[i] = imageLoad(src, AT(uvec3(x, c0.y + j, c0.z + k)));
            }
            uint wjk = wy[j] * wz[k];
            for (int u = 0; u < OXN; u++) {
#if TAPS_X == 3
                uint ou = o.x + uint(u);
                acc[u] += wjk * ((n - ou) * t[2 * u] + n * t[2 * u + 1] + (ou + 1u) * t[2 * u + 2]);
#elif TAPS_X == 2
                acc[u] += wjk * (t[2 * u] + t[2 * u + 1]);
#else
                acc[u] += wjk * t[0];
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
    for (int u = 0; u < OXN; u++) {
        if (o.x + uint(u) >= p.dst.x) break;
#if ODD
        uvec4 v = div_magic(acc[u] + d / 2u, p.band.x, p.band.y);
#else
        uvec4 v = (acc[u] + d / 2u) / d;
#endif
        imageStore(dst, AT(o + uvec3(u, 0u, 0u)), v);
    }
}
