// Mip chain generation: one level from the one before, the exact box over each output texel's
// area, separable per axis (src/params/mip.rs has the rules, src/reference/mip.rs the CPU twin).
//
// Specialised by #define (src/gpu/ops/mip.rs picks them per step):
//   FORMAT  0 rgba8, 1 rgba8-srgb, 2 r32f, 3 rgba32f, 4 r8 (the codes of texture::Format)
//   TAPS_X, TAPS_Y, TAPS_Z  taps per axis: 1 (extent 1), 2 (even extent), 3 (odd extent)
//   WIDE    1: unorm sums in u64 (when 255 P + P/2 does not fit a u32; see below)
//   TX      outputs per invocation along x (not r8)
//   VEC4    1: the power-of-two RGBA8 fast path (below), VG groups of 4 outputs per invocation
//   FUSE2   1 (with VEC4): two levels per dispatch, the second from the first in registers
//   NARROW  1 (with VEC4): 8 x 8 workgroups for rows of fewer than 64 invocations
//   SRC_IMAGE 1 (with FUSE2): the source level is a packed storage image (below)
//
// Levels live in storage buffers, tightly packed like the texture's bytes (x fastest, then y,
// then z). Buffers rather than storage images: RGBA8_SRGB cannot be a storage image, an R8 or
// RGBA8 storage image read needs a format qualifier per format, and buffers let a level be
// split into bands that each fit maxStorageBufferRange. (One exception: a FUSE2 chain's base,
// read from a packed storage image, SRC_IMAGE.)
//
// Unorm arithmetic (rgba8, r8, and the alpha of rgba8-srgb) is exact: with integer numerators
// wx, wy, wz (each axis's weights sum to its denominator Dx, Dy, Dz: 1, 2 or the odd extent) an
// output is S = sum wx*wy*wz*v over the taps, S <= 255 P with P = Dx*Dy*Dz, and the result is
// (S + P/2) / P in integers: the exact box rounded to nearest, ties up. The host takes the u32
// path only when 255 P + P/2 <= 2^32 - 1 (every 2D level of sides up to 4096, volumes up to
// 255^3), so no intermediate overflows; otherwise WIDE accumulates in u64 (255 * 4095^3 <
// 2^44): uint64_t with shaderInt64, else (INT64 0, common/int64.glsl) the same integers in
// pairs of 32-bit words, divided by an 8-step long division (the quotient is at most 255).
// No floating point touches these values.
//
// Float arithmetic (r32f, rgba32f, the colour of rgba8-srgb) is f32, no fp64: nested sums per
// axis, sum_k fz_k (sum_j fy_j (sum_i fx_i v)), with f = float(num) * rcp and rcp = 1/D rounded
// on the host. The bound it meets is derived in reference::mip::f32_roundings.
#version 460
#extension GL_GOOGLE_include_directive : require
#include "common/int64.glsl"
#ifndef WIDE
#define WIDE 0
#endif
#ifndef VEC4
#define VEC4 0
#endif
#ifndef FUSE2
#define FUSE2 0
#endif
#if WIDE && INT64
#extension GL_EXT_shader_explicit_arithmetic_types_int64 : require
#endif
#if VEC4 && FUSE2 && INT64 && !WIDE
#extension GL_EXT_shader_explicit_arithmetic_types_int64 : require
#endif
// WIDE sums in 32-bit word pairs.
#define WIDE32 (WIDE && !INT64)

#ifndef FORMAT
#define FORMAT 0
#endif
#ifndef TAPS_X
#define TAPS_X 2
#endif
#ifndef TAPS_Y
#define TAPS_Y 2
#endif
#ifndef TAPS_Z
#define TAPS_Z 1
#endif
#ifndef WIDE
#define WIDE 0
#endif
#ifndef TX
#define TX 1
#endif
#ifndef VEC4
#define VEC4 0
#endif
#ifndef VG
#define VG 1
#endif
#ifndef FUSE2
#define FUSE2 0
#endif
#ifndef NARROW
#define NARROW 0
#endif
#ifndef SRC_IMAGE
#define SRC_IMAGE 0
#endif

#if VEC4 && NARROW
// 8 x 8 for levels whose rows are narrower than 64 invocations (a 256^3 volume's rows are 16):
// one SIMD vector of lavapipe across a row and 8 rows, so whole vectors stay busy. (Wide 2D
// levels run faster with 64 x 1: measured, about 2x.)
layout(local_size_x = 8, local_size_y = 8, local_size_z = 1) in;
#else
layout(local_size_x = 64, local_size_y = 1, local_size_z = 1) in;
#endif

// Mirrors MipParams (src/params/mip.rs).
layout(push_constant) uniform Params {
    uvec4 src;  // source extent, format code
    uvec4 dst;  // destination extent, first destination row of the band (outer axis)
    vec4 rcp;   // 1/Dx, 1/Dy, 1/Dz (f32, correctly rounded), unused
    uvec4 band; // source texel offset, destination texel offset, band rows, outer axis
} p;

#if VEC4 && FUSE2 && INT64
// FUSE2 with shaderInt64: eight source texels per u64vec4 element (the source width is a
// multiple of 16), four destination texels per u64vec2. lavapipe loads and stores a buffer
// lane by lane with a branch per component, so 64-bit components halve those per texel:
// measured on the 4096^2 chain, process CPU time 30 -> 19-21 ms. The same words as uvec4s.
#define WORDS64 1
#if !SRC_IMAGE
layout(set = 0, binding = 0) readonly buffer Src { u64vec4 texels[]; } src;
#endif
layout(set = 0, binding = 1) writeonly buffer Dst { u64vec2 texels[]; } dst;
layout(set = 0, binding = 2) writeonly buffer Dst2 { u64vec2 texels[]; } dst2;
#elif VEC4
// Four RGBA8 texels per element; the source width is a multiple of 8 (the host checks), so
// every source and destination row starts on an element.
#if !SRC_IMAGE
layout(set = 0, binding = 0) readonly buffer Src { uvec4 texels[]; } src;
#endif
layout(set = 0, binding = 1) writeonly buffer Dst { uvec4 texels[]; } dst;
#if FUSE2
// The level after dst (its width a multiple of 4 as well).
layout(set = 0, binding = 2) writeonly buffer Dst2 { uvec4 texels[]; } dst2;
#endif
#elif FORMAT == 2
layout(set = 0, binding = 0) readonly buffer Src { float texels[]; } src;
layout(set = 0, binding = 1) writeonly buffer Dst { float texels[]; } dst;
#elif FORMAT == 3
layout(set = 0, binding = 0) readonly buffer Src { vec4 texels[]; } src;
layout(set = 0, binding = 1) writeonly buffer Dst { vec4 texels[]; } dst;
#else
// Packed RGBA8 texels (red in the low byte), or R8 bytes four to a word.
layout(set = 0, binding = 0) readonly buffer Src { uint texels[]; } src;
layout(set = 0, binding = 1) writeonly buffer Dst { uint texels[]; } dst;
#endif
#if VEC4 && FUSE2 && SRC_IMAGE
// The source level (the chain's base) as packed texels: R32G32B32A32_UINT, texel q of a row
// holding RGBA8 texels 4q .. 4q+3, the level's bytes unchanged (FUSE2's widths are multiples
// of 16). lavapipe fetches an image texel as one vector load a lane, its lanes' loads
// independent, where a buffer's loads go lane by lane through one register: measured on
// FUSE2's first step (alternating in one process), 4096^2 6.9-8.4 ms against 12.7-14.8 from
// the buffer, 256^3 14.0-14.3 against 21.8-22.1.
#if TAPS_Z == 2
layout(set = 0, binding = 0, rgba32ui) readonly uniform uimage3D src_image;
#else
layout(set = 0, binding = 0, rgba32ui) readonly uniform uimage2D src_image;
#endif
#endif
#if FORMAT == 1
// The decoded value of every sRGB code (texture::srgb_decode_table, f64 rounded to f32).
layout(set = 0, binding = 2) readonly buffer Srgb { float decode[]; } srgb;
#endif

#if WIDE32
#define UACC uvec2
#elif WIDE
#define UACC uint64_t
#define UACC4 u64vec4
#else
#define UACC uint
#define UACC4 uvec4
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

// The denominator product P; a constant (1, 2, 4 or 8: a shift) when no axis is odd.
#if TAPS_X == 3
#define DEN_X p.src.x
#else
#define DEN_X uint(TAPS_X)
#endif
#if TAPS_Y == 3
#define DEN_Y p.src.y
#else
#define DEN_Y uint(TAPS_Y)
#endif
#if TAPS_Z == 3
#define DEN_Z p.src.z
#else
#define DEN_Z uint(TAPS_Z)
#endif

#if WIDE32
// (s + den/2) / den for S <= 255 P (den = P): the quotient is at most 255, so eight restoring
// steps of the long division find it, the same integer as the u64 division.
uint round_div(uvec2 s, uvec2 den) {
    uvec2 n = w64_add(s, w64_shr1(den));
    uint q = 0u;
    for (int b = 7; b >= 0; b--) {
        uvec2 d = w64_shl(den, uint(b));
        if (w64_ule(d, n)) {
            n = w64_sub(n, d);
            q |= 1u << uint(b);
        }
    }
    return q;
}

// The denominator product P = a b c (below 2^37).
uvec2 den_product(uint a, uint b, uint c) {
    return w64_umul32(w64_umul(a, b), c);
}

// s += w v: the weight w = wjk wx (u64 as in the uint64_t path), v a value (at most 255).
void acc_mad(inout uvec2 s, uint wjk, uint wx, uint v) {
    s = w64_add(s, w64_umul32(w64_umul(wjk, wx), v));
}
#else
uint round_div(UACC s, UACC den) {
    return uint((s + den / UACC(2)) / den);
}
#endif

uvec4 bytes4(uint v) {
    return uvec4(v & 255u, (v >> 8) & 255u, (v >> 16) & 255u, v >> 24);
}

#if VEC4
// Power-of-two RGBA8 steps (every axis 1 or even: P = 2, 4 or 8, a shift), SWAR: v & 0x00FF00FF
// holds a texel's red and blue in 16-bit lanes, (v >> 8) & 0x00FF00FF its green and alpha. A
// sum of 8 texels plus P/2 is at most 8 * 255 + 4 < 2^16, so lanes never carry into each
// other, and (sum + P/2) >> log2(P) is the same integer as the generic path. Four texels per
// load and store: lavapipe accesses buffers lane by lane, one access per load instruction.
const uint SHIFT = uint(TAPS_X - 1 + TAPS_Y - 1 + TAPS_Z - 1);
const uint HALF = (1u << SHIFT) >> 1;
uvec4 lo_lanes(uvec4 v) { return v & 0x00FF00FFu; }
uvec4 hi_lanes(uvec4 v) { return (v >> 8) & 0x00FF00FFu; }

#if FUSE2
#if WORDS64
// Four packed texels as two 64-bit words (x low).
#define STORE4(v) u64vec2(pack64((v).xy), pack64((v).zw))
#else
#define STORE4(v) (v)
#endif
// Adds the pair sums of inputs 8g .. 8g+7 of one row (a: 0..3, b: 4..7) to outputs 4g .. 4g+3.
void acc_pair(uvec4 a, uvec4 b, inout uvec4 lo, inout uvec4 hi) {
    uvec4 even = uvec4(a.x, a.z, b.x, b.z), odd = uvec4(a.y, a.w, b.y, b.w);
    lo += lo_lanes(even) + lo_lanes(odd);
    hi += hi_lanes(even) + hi_lanes(odd);
}

uvec4 finish(uvec4 lo, uvec4 hi) {
    return ((lo >> SHIFT) & 0x00FF00FFu) | (((hi >> SHIFT) & 0x00FF00FFu) << 8);
}

// Source texels 8g .. 8g+7 of row `row` of slice `slice` (0 in 2D), as 0..3 and 4..7.
void load8(uint row, uint slice, uint g, out uvec4 a, out uvec4 b) {
#if SRC_IMAGE && TAPS_Z == 2
    ivec3 q = ivec3(2u * g, row, slice);
    a = imageLoad(src_image, q);
    b = imageLoad(src_image, q + ivec3(1, 0, 0));
#elif SRC_IMAGE
    ivec2 q = ivec2(2u * g, row);
    a = imageLoad(src_image, q);
    b = imageLoad(src_image, q + ivec2(1, 0));
#else
    uint i = (slice * p.src.y + row) * (p.src.x >> 3) + g;
#if WORDS64
    u64vec4 w = src.texels[i];
    a = uvec4(unpack32(w.x), unpack32(w.y));
    b = uvec4(unpack32(w.z), unpack32(w.w));
#else
    a = src.texels[2u * i];
    b = src.texels[2u * i + 1u];
#endif
#endif
}

#if TAPS_Z == 1
void main() {
    // Two levels: rows 2Y, 2Y+1 of the first, elements g0 .. g0+VG-1 (VG even), and row Y of
    // the second, elements g0/2 .., from the first's rounded values as they are made: the
    // same integers as two separate steps. The four source rows' texels of element g are
    // loaded together, then those of g + 1: a lane's g opens its cache lines (g + 1 shares
    // them), and lavapipe loads lane by lane, so misses overlap only where their loads are
    // near in the program. Measured on the 4096^2 chain (alternating with the former order,
    // loads between stores, in one process): 7.9-8.3 ms against 9.1-9.5; the same in the
    // 32-bit variant; volumes keep that order (this one measured 3% slower there).
    uint g0 = gl_GlobalInvocationID.x * uint(VG);
    uint Y = gl_GlobalInvocationID.y;
    uvec2 l2 = uvec2(p.dst.x / 2u, p.dst.y / 2u);
    if (Y >= l2.y) return;
    uint dw = p.dst.x >> 2; // elements a first-level row
    for (uint t = 0u; t < uint(VG); t += 2u) {
        uint g = g0 + t;
        if (4u * g >= p.dst.x) return;
        uvec4 v[4]; // first level: row 2Y + j1, element g + h at 2 j1 + h
        for (uint h = 0u; h < 2u; h++) {
            uvec4 a[4], b[4];
            for (uint r = 0u; r < 4u; r++) load8(4u * Y + r, 0u, g + h, a[r], b[r]);
            for (uint j1 = 0u; j1 < 2u; j1++) {
                uvec4 lo = uvec4(HALF | (HALF << 16)), hi = lo;
                acc_pair(a[2u * j1], b[2u * j1], lo, hi);
                acc_pair(a[2u * j1 + 1u], b[2u * j1 + 1u], lo, hi);
                v[2u * j1 + h] = finish(lo, hi);
                dst.texels[(2u * Y + j1) * dw + g + h] = STORE4(v[2u * j1 + h]);
            }
        }
        uvec4 lo2 = uvec4(HALF | (HALF << 16)), hi2 = lo2;
        acc_pair(v[0], v[1], lo2, hi2);
        acc_pair(v[2], v[3], lo2, hi2);
        dst2.texels[Y * (l2.x >> 2) + g / 2u] = STORE4(finish(lo2, hi2));
    }
}
#else
// Element g of row y1, slice z1 of the first level (from 2 rows x TAPS_Z slices of the
// source), stored and returned.
uvec4 first_level(uint y1, uint z1, uint g) {
    uvec4 lo = uvec4(HALF | (HALF << 16)), hi = lo;
    for (uint k = 0u; k < uint(TAPS_Z); k++) {
        for (uint j = 0u; j < 2u; j++) {
            uvec4 a, b;
            load8(2u * y1 + j, axis_first(z1, TAPS_Z) + k, g, a, b);
            acc_pair(a, b, lo, hi);
        }
    }
    uvec4 v = finish(lo, hi);
    dst.texels[(z1 * p.dst.y + y1) * (p.dst.x >> 2) + g] = STORE4(v);
    return v;
}

void main() {
    // Two levels: rows 2Y, 2Y+1 (of slices 2Z, 2Z+1 for volumes) of the first, elements
    // g0 .. g0+VG-1 (VG even), and row Y (slice Z) of the second, elements g0/2 .., from the
    // first's rounded values as they are made: the same integers as two separate steps.
    uint g0 = gl_GlobalInvocationID.x * uint(VG);
    uint Y = gl_GlobalInvocationID.y;
    uint Z = gl_GlobalInvocationID.z;
    uvec3 l2 = uvec3(p.dst.x / 2u, p.dst.y / 2u, TAPS_Z == 2 ? p.dst.z / 2u : 1u);
    if (Y >= l2.y || Z >= l2.z) return;
    for (uint t = 0u; t < uint(VG); t += 2u) {
        uint g = g0 + t;
        if (4u * g >= p.dst.x) return;
        uvec4 lo = uvec4(HALF | (HALF << 16)), hi = lo;
        for (uint k = 0u; k < uint(TAPS_Z); k++) {
            for (uint j = 0u; j < 2u; j++) {
                uint y1 = 2u * Y + j, z1 = TAPS_Z == 2 ? 2u * Z + k : 0u;
                acc_pair(first_level(y1, z1, g), first_level(y1, z1, g + 1u), lo, hi);
            }
        }
        dst2.texels[(Z * l2.y + Y) * (l2.x >> 2) + g / 2u] = STORE4(finish(lo, hi));
    }
}
#endif
#else
void main() {
    // Outputs 4g .. 4g+3 of a row, for VG consecutive groups g: inputs 8g .. 8g+7 of each
    // source row.
    uint g0 = gl_GlobalInvocationID.x * uint(VG);
    uint y = gl_GlobalInvocationID.y;
    uint z = gl_GlobalInvocationID.z;
    if (p.band.w == 1u) {
        if (y >= p.band.z) return;
        y += p.dst.w;
    } else {
        if (z >= p.band.z) return;
        z += p.dst.w;
    }
    if (y >= p.dst.y || z >= p.dst.z) return;
    uint y0 = axis_first(y, TAPS_Y), z0 = axis_first(z, TAPS_Z);
    uint dst_e = ((z * p.dst.y + y) * p.dst.x - p.band.y) >> 2;
    for (uint t = 0u; t < uint(VG); t++) {
        uint g = g0 + t;
        if (4u * g >= p.dst.x) return;
        uvec4 lo = uvec4(HALF | (HALF << 16));
        uvec4 hi = lo;
        for (uint k = 0u; k < uint(TAPS_Z); k++) {
            for (uint j = 0u; j < uint(TAPS_Y); j++) {
                uint e = ((((z0 + k) * p.src.y + (y0 + j)) * p.src.x - p.band.x) >> 2) + 2u * g;
                uvec4 a = src.texels[e];      // inputs 0..3
                uvec4 b = src.texels[e + 1u]; // inputs 4..7
                // Pairs (0,1), (2,3), (4,5), (6,7) go to outputs 0..3.
                uvec4 even = uvec4(a.x, a.z, b.x, b.z);
                uvec4 odd = uvec4(a.y, a.w, b.y, b.w);
                lo += lo_lanes(even) + lo_lanes(odd);
                hi += hi_lanes(even) + hi_lanes(odd);
            }
        }
        dst.texels[dst_e + g] = ((lo >> SHIFT) & 0x00FF00FFu) | (((hi >> SHIFT) & 0x00FF00FFu) << 8);
    }
}
#endif

#elif FORMAT == 4
uint src_byte(uint i) {
    return (src.texels[i >> 2] >> ((i & 3u) * 8u)) & 255u;
}

// One R8 output at destination texel (x, y, z).
uint r8_output(uint x, uint y, uint z) {
    uvec3 wx = axis_num(x, p.src.x, TAPS_X);
    uvec3 wy = axis_num(y, p.src.y, TAPS_Y);
    uvec3 wz = axis_num(z, p.src.z, TAPS_Z);
    uint x0 = axis_first(x, TAPS_X), y0 = axis_first(y, TAPS_Y), z0 = axis_first(z, TAPS_Z);
    UACC s = UACC(0);
    for (uint k = 0u; k < uint(TAPS_Z); k++) {
        for (uint j = 0u; j < uint(TAPS_Y); j++) {
            uint row = ((z0 + k) * p.src.y + (y0 + j)) * p.src.x + x0;
#if WIDE32
            for (uint i = 0u; i < uint(TAPS_X); i++) {
                acc_mad(s, wy[j] * wz[k], wx[i], src_byte(row + i));
            }
#else
            UACC wjk = UACC(wy[j] * wz[k]);
            for (uint i = 0u; i < uint(TAPS_X); i++) {
                s += wjk * UACC(wx[i]) * UACC(src_byte(row + i));
            }
#endif
        }
    }
#if WIDE32
    return round_div(s, den_product(DEN_X, DEN_Y, DEN_Z));
#else
    return round_div(s, UACC(DEN_X) * UACC(DEN_Y) * UACC(DEN_Z));
#endif
}

void main() {
    // One invocation per destination word (four R8 texels in flat order): no two invocations
    // write the same word.
    uint word = gl_GlobalInvocationID.x + gl_GlobalInvocationID.y * gl_NumWorkGroups.x * 64u;
    uint plane = p.dst.x * p.dst.y;
    uint total = plane * p.dst.z;
    if (word * 4u >= total) return;
    uint packed = 0u;
    for (uint b = 0u; b < 4u; b++) {
        uint f = word * 4u + b;
        if (f >= total) break;
        uint z = f / plane;
        uint r = f - z * plane;
        uint y = r / p.dst.x;
        uint x = r - y * p.dst.x;
        packed |= r8_output(x, y, z) << (8u * b);
    }
    dst.texels[word] = packed;
}

#else

void main() {
    uint gx = gl_GlobalInvocationID.x * uint(TX);
    uint y = gl_GlobalInvocationID.y;
    uint z = gl_GlobalInvocationID.z;
    uint band_rows = p.band.z;
    if (p.band.w == 1u) {
        if (y >= band_rows) return;
        y += p.dst.w;
    } else {
        if (z >= band_rows) return;
        z += p.dst.w;
    }
    if (gx >= p.dst.x || y >= p.dst.y || z >= p.dst.z) return;
    uvec3 wy = axis_num(y, p.src.y, TAPS_Y);
    uvec3 wz = axis_num(z, p.src.z, TAPS_Z);
    uint y0 = axis_first(y, TAPS_Y), z0 = axis_first(z, TAPS_Z);
    uint dst_row = (z * p.dst.y + y) * p.dst.x - p.band.y;
#if (FORMAT == 0 || FORMAT == 1) && WIDE32
    UACC den = den_product(DEN_X, DEN_Y, DEN_Z);
#elif FORMAT == 0 || FORMAT == 1
    UACC den = UACC(DEN_X) * UACC(DEN_Y) * UACC(DEN_Z);
#endif
    for (uint t = 0u; t < uint(TX); t++) {
        uint x = gx + t;
        if (x >= p.dst.x) break;
        uvec3 wx = axis_num(x, p.src.x, TAPS_X);
        uint x0 = axis_first(x, TAPS_X);
#if FORMAT == 0 && WIDE32
        uvec2 s[4] = uvec2[4](uvec2(0u), uvec2(0u), uvec2(0u), uvec2(0u));
        for (uint k = 0u; k < uint(TAPS_Z); k++) {
            for (uint j = 0u; j < uint(TAPS_Y); j++) {
                uint row = ((z0 + k) * p.src.y + (y0 + j)) * p.src.x + x0 - p.band.x;
                for (uint i = 0u; i < uint(TAPS_X); i++) {
                    uvec4 v = bytes4(src.texels[row + i]);
                    for (uint ch = 0u; ch < 4u; ch++) {
                        acc_mad(s[ch], wy[j] * wz[k], wx[i], v[ch]);
                    }
                }
            }
        }
        uvec4 c = uvec4(round_div(s[0], den), round_div(s[1], den), round_div(s[2], den),
                        round_div(s[3], den));
        dst.texels[dst_row + x] = c.x | (c.y << 8) | (c.z << 16) | (c.w << 24);
#elif FORMAT == 0
        UACC4 s = UACC4(0);
        for (uint k = 0u; k < uint(TAPS_Z); k++) {
            for (uint j = 0u; j < uint(TAPS_Y); j++) {
                uint row = ((z0 + k) * p.src.y + (y0 + j)) * p.src.x + x0 - p.band.x;
                UACC wjk = UACC(wy[j] * wz[k]);
                for (uint i = 0u; i < uint(TAPS_X); i++) {
                    s += (wjk * UACC(wx[i])) * UACC4(bytes4(src.texels[row + i]));
                }
            }
        }
        uvec4 c = uvec4(round_div(s.x, den), round_div(s.y, den), round_div(s.z, den),
                        round_div(s.w, den));
        dst.texels[dst_row + x] = c.x | (c.y << 8) | (c.z << 16) | (c.w << 24);
#elif FORMAT == 1
        // Colour: linear light in f32; alpha: the exact integer path.
        vec3 lz = vec3(0.0);
        UACC alpha = UACC(0);
        for (uint k = 0u; k < uint(TAPS_Z); k++) {
            vec3 ly = vec3(0.0);
            for (uint j = 0u; j < uint(TAPS_Y); j++) {
                uint row = ((z0 + k) * p.src.y + (y0 + j)) * p.src.x + x0 - p.band.x;
#if !WIDE32
                UACC wjk = UACC(wy[j] * wz[k]);
#endif
                vec3 lx = vec3(0.0);
                for (uint i = 0u; i < uint(TAPS_X); i++) {
                    uint v = src.texels[row + i];
                    vec3 lin = vec3(srgb.decode[v & 255u], srgb.decode[(v >> 8) & 255u],
                                    srgb.decode[(v >> 16) & 255u]);
                    lx += TAPS_X == 1 ? lin : (float(wx[i]) * p.rcp.x) * lin;
#if WIDE32
                    acc_mad(alpha, wy[j] * wz[k], wx[i], v >> 24);
#else
                    alpha += (wjk * UACC(wx[i])) * UACC(v >> 24);
#endif
                }
                ly += TAPS_Y == 1 ? lx : (float(wy[j]) * p.rcp.y) * lx;
            }
            lz += TAPS_Z == 1 ? ly : (float(wz[k]) * p.rcp.z) * ly;
        }
        // sRGB encode (IEC 61966-2-1) and round to nearest; pow's error is far below half an
        // LSB (see cases::mip), so the code is within 1 LSB of the f64 reference.
        vec3 l = clamp(lz, 0.0, 1.0);
        vec3 e = mix(1.055 * pow(l, vec3(1.0 / 2.4)) - 0.055, 12.92 * l,
                     lessThanEqual(l, vec3(0.0031308)));
        uvec3 code = uvec3(clamp(e, 0.0, 1.0) * 255.0 + 0.5);
        dst.texels[dst_row + x] = code.x | (code.y << 8) | (code.z << 16)
                                | (round_div(alpha, den) << 24);
#else
#if FORMAT == 2
#define FVEC float
#else
#define FVEC vec4
#endif
        FVEC sz = FVEC(0.0);
        for (uint k = 0u; k < uint(TAPS_Z); k++) {
            FVEC sy = FVEC(0.0);
            for (uint j = 0u; j < uint(TAPS_Y); j++) {
                uint row = ((z0 + k) * p.src.y + (y0 + j)) * p.src.x + x0 - p.band.x;
                FVEC sx = FVEC(0.0);
                for (uint i = 0u; i < uint(TAPS_X); i++) {
                    FVEC v = src.texels[row + i];
                    sx += TAPS_X == 1 ? v : (float(wx[i]) * p.rcp.x) * v;
                }
                sy += TAPS_Y == 1 ? sx : (float(wy[j]) * p.rcp.y) * sx;
            }
            sz += TAPS_Z == 1 ? sy : (float(wz[k]) * p.rcp.z) * sy;
        }
        dst.texels[dst_row + x] = sz;
#endif
    }
}
#endif
