// Mip chain generation, two levels per dispatch for any extents (odd, even, unit; 2D and 3D):
// the tiled fused step of src/gpu/ops/mip.rs. Each workgroup makes a tile of level k+2 (TILE_X
// x TILE_Y x TILE_Z outputs): first the level k+1 texels that tile reads, from level k in
// global memory, into shared memory, rounded exactly as the one-level step (shaders/mip.comp)
// rounds them, and writes those it owns; then, after a barrier, the tile of level k+2 from
// shared memory. The second level is computed from the rounded first-level integers, so the
// result is bit for bit two separate steps (and src/reference/mip.rs).
//
// Specialised by #define (the host picks them per step):
//   RGBA8 only (packed, red in the low byte): other formats stay on mip.comp's per-level path
//   (R8 packs four texels to a word, which tiles would share; floats are not fused).
//   TAPS1_X/Y/Z  taps per axis of the first step (from level k): 1, 2 or 3 (see mip.comp)
//   TAPS2_X/Y/Z  taps per axis of the second step (from level k+1)
//   TILE_X/Y/Z   level k+2 outputs per workgroup per axis (the local size)
//
// The odd 3-tap footprint of output o is inputs 2o .. 2o+2, so a tile of T outputs reads 2T+1
// inputs: neighbouring tiles share one level k+1 texel per odd axis, which both compute (the
// same integers) and only its owner writes. Owner of level k+1 index i along an axis: the tile
// of output min(i / 2, E2 - 1), E2 the level k+2 extent (every index is read by some output:
// even extents pair up, odd 2n+1 ends at 2n = 2 (E2 - 1) + 2, unit extents at 0).
//
// Integers only: the host takes this path only when 255 P + P/2 fits a u32 for level k's
// denominator product P (level k+1's is no larger), as mip.comp's u32 path.
#version 460
#extension GL_GOOGLE_include_directive : require
#include "common/int64.glsl"
#if INT64
#extension GL_EXT_shader_explicit_arithmetic_types_int64 : require
#endif

// Defaults (the odd 3-tap case on x and y) so the file compiles on its own (`texmap shaders`).
#ifndef TAPS1_X
#define TAPS1_X 3
#endif
#ifndef TAPS1_Y
#define TAPS1_Y 3
#endif
#ifndef TAPS1_Z
#define TAPS1_Z 1
#endif
#ifndef TAPS2_X
#define TAPS2_X 3
#endif
#ifndef TAPS2_Y
#define TAPS2_Y 3
#endif
#ifndef TAPS2_Z
#define TAPS2_Z 1
#endif
#ifndef TILE_X
#define TILE_X 16
#endif
#ifndef TILE_Y
#define TILE_Y 16
#endif
#ifndef TILE_Z
#define TILE_Z 1
#endif

layout(local_size_x = TILE_X, local_size_y = TILE_Y, local_size_z = TILE_Z) in;

// Mirrors MipParams (src/params/mip.rs): src = level k, dst = level k+1.
// band: the Dividers of both steps' denominator products (MipParams::fused).
layout(push_constant) uniform Params {
    uvec4 src;
    uvec4 dst;
    vec4 rcp;
    uvec4 band;
} p;

layout(set = 0, binding = 0) readonly buffer Src { uint texels[]; } src;
layout(set = 0, binding = 1) writeonly buffer Mid { uint texels[]; } mid;
layout(set = 0, binding = 2) writeonly buffer Dst { uint texels[]; } dst;

// Level k+1 tile extent per axis: 2T (+1 where the second step's axis is odd), 1 for one tap.
#define SPAN(T, TAPS) ((TAPS) == 1 ? 1 : 2 * (T) + ((TAPS) == 3 ? 1 : 0))
const uint MX = SPAN(TILE_X, TAPS2_X);
const uint MY = SPAN(TILE_Y, TAPS2_Y);
const uint MZ = SPAN(TILE_Z, TAPS2_Z);
shared uint tile[MX * MY * MZ];

uvec3 axis_num(uint o, uint d, uint taps) {
    if (taps == 1u) return uvec3(1u, 0u, 0u);
    if (taps == 2u) return uvec3(1u, 1u, 0u);
    uint n = d >> 1;
    return uvec3(n - o, n, o + 1u);
}

uint axis_first(uint o, uint taps) {
    return taps == 1u ? 0u : 2u * o;
}

uint den(uint d, uint taps) {
    return taps == 3u ? d : taps;
}

uvec4 bytes4(uint v) {
    return uvec4(v & 255u, (v >> 8) & 255u, (v >> 16) & 255u, v >> 24);
}

uint load_src(uint i) {
    return src.texels[i];
}
// (s + d/2) / d per channel. Where an axis is odd, d varies with the extents: division by the
// host's magic multiplier (params::mip::Divider; lavapipe divides lane by lane, while the u64
// multiply is vector ops: measured 134 -> 123 ms on the 4095x3071 chain). Without shaderInt64
// (INT64 0) the high word comes from common/int64.glsl's w64_umul: the same integer. Otherwise
// d is a constant power of two and the compiler shifts.
uvec4 div_magic(uvec4 n, uint m, uint shifts) {
#if INT64
    uvec4 t = uvec4((u64vec4(n) * uint64_t(m)) >> 32);
#else
    uvec4 t = uvec4(w64_umul(n.x, m).y, w64_umul(n.y, m).y, w64_umul(n.z, m).y,
                    w64_umul(n.w, m).y);
#endif
    return (t + ((n - t) >> (shifts & 255u))) >> (shifts >> 8);
}
uint pack(uvec4 c) {
    return c.x | (c.y << 8) | (c.z << 16) | (c.w << 24);
}
#define ODD1 (TAPS1_X == 3 || TAPS1_Y == 3 || TAPS1_Z == 3)
#define ODD2 (TAPS2_X == 3 || TAPS2_Y == 3 || TAPS2_Z == 3)

// One level k+1 texel at (x, y, z) from level k: the exact integer box, rounded.
uint first_step(uvec3 c, uvec3 s) {
    uvec3 wx = axis_num(c.x, s.x, TAPS1_X);
    uvec3 wy = axis_num(c.y, s.y, TAPS1_Y);
    uvec3 wz = axis_num(c.z, s.z, TAPS1_Z);
    uint x0 = axis_first(c.x, TAPS1_X), y0 = axis_first(c.y, TAPS1_Y);
    uint z0 = axis_first(c.z, TAPS1_Z);
    uvec4 acc = uvec4(0u);
    for (uint k = 0u; k < uint(TAPS1_Z); k++) {
        for (uint j = 0u; j < uint(TAPS1_Y); j++) {
            uint row = ((z0 + k) * s.y + (y0 + j)) * s.x + x0;
            uint wjk = wy[j] * wz[k];
            for (uint i = 0u; i < uint(TAPS1_X); i++) {
                acc += (wjk * wx[i]) * bytes4(load_src(row + i));
            }
        }
    }
    uint d = den(s.x, TAPS1_X) * den(s.y, TAPS1_Y) * den(s.z, TAPS1_Z);
    return pack(ODD1 ? div_magic(acc + d / 2u, p.band.x, p.band.y) : (acc + d / 2u) / d);
}

uint owner(uint i, uint e2, uint t) {
    return min(i >> 1, e2 - 1u) / t;
}

void main() {
    uvec3 s = p.src.xyz, m = p.dst.xyz;
    uvec3 e2 = max(m >> 1, uvec3(1u));
    uvec3 T = uvec3(TILE_X, TILE_Y, TILE_Z);
    uvec3 wg = gl_WorkGroupID;
    // First level k+1 index of this tile per axis.
    uvec3 m0 = uvec3(axis_first(wg.x * T.x, TAPS2_X), axis_first(wg.y * T.y, TAPS2_Y),
                     axis_first(wg.z * T.z, TAPS2_Z));
    uint n = MX * MY * MZ;
    uint lid = gl_LocalInvocationIndex;
    for (uint t = lid; t < n; t += uint(TILE_X * TILE_Y * TILE_Z)) {
        uvec3 l = uvec3(t % MX, (t / MX) % MY, t / (MX * MY));
        uvec3 c = m0 + l;
        if (any(greaterThanEqual(c, m))) continue;
        uint v = first_step(c, s);
        tile[t] = v;
        if (owner(c.x, e2.x, T.x) == wg.x && owner(c.y, e2.y, T.y) == wg.y
            && owner(c.z, e2.z, T.z) == wg.z) {
            mid.texels[(c.z * m.y + c.y) * m.x + c.x] = v;
        }
    }
    barrier();
    uvec3 o = wg * T + gl_LocalInvocationID;
    if (any(greaterThanEqual(o, e2))) return;
    uvec3 wx = axis_num(o.x, m.x, TAPS2_X);
    uvec3 wy = axis_num(o.y, m.y, TAPS2_Y);
    uvec3 wz = axis_num(o.z, m.z, TAPS2_Z);
    uvec3 l0 = uvec3(axis_first(o.x, TAPS2_X), axis_first(o.y, TAPS2_Y),
                     axis_first(o.z, TAPS2_Z)) - m0;
    uvec4 acc = uvec4(0u);
    for (uint k = 0u; k < uint(TAPS2_Z); k++) {
        for (uint j = 0u; j < uint(TAPS2_Y); j++) {
            uint row = ((l0.z + k) * MY + (l0.y + j)) * MX + l0.x;
            uint wjk = wy[j] * wz[k];
            for (uint i = 0u; i < uint(TAPS2_X); i++) {
                acc += (wjk * wx[i]) * bytes4(tile[row + i]);
            }
        }
    }
    uint d = den(m.x, TAPS2_X) * den(m.y, TAPS2_Y) * den(m.z, TAPS2_Z);
    uint v = pack(ODD2 ? div_magic(acc + d / 2u, p.band.z, p.band.w) : (acc + d / 2u) / d);
    dst.texels[(o.z * e2.y + o.y) * e2.x + o.x] = v;
}
