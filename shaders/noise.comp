#version 460
// Evaluates one noise kind over a grid or at a list of points (src/gpu/ops/noise.rs drives it,
// src/reference/noise.rs is the CPU reference).
//
// Specialised by defines: KIND (NoiseKind, 0..7), BASE (0 improved, 1 gradient, 2 simplex, with
// NOISE_SEED and SIMPLEX_SAFE), DIMS (2, 3),
// POINTS (0 grid, 1 points buffer), SPI (samples per invocation, consecutive along x: past
// lavapipe's per-invocation floor of about 125 M invocations/s), FAST_OCTAVES and SLOW.
#extension GL_GOOGLE_include_directive : require

#ifndef KIND
#define KIND 0
#endif
#ifndef BASE
#define BASE 0
#endif
#ifndef DIMS
#define DIMS 3
#endif
#ifndef POINTS
#define POINTS 0
#endif
#ifndef SPI
#define SPI 8
#endif
// SLICE: the grid has depth 1 (the host's promise), so a row index is its y.
#ifndef SLICE
#define SLICE 0
#endif

// FAST_OCTAVES: leading octaves whose grid rows share their lattice work (common/noise.glsl,
// row_noise; the host proves them within two cells per invocation, grid mode only); SLOW:
// whether octaves follow them.
#ifndef FAST_OCTAVES
#define FAST_OCTAVES 0
#endif
#ifndef SLOW
#define SLOW 1
#endif

layout(local_size_x = 64, local_size_y = 1, local_size_z = 1) in;

// Mirror of src/params/noise.rs NoiseParams (96 bytes).
layout(push_constant) uniform NoiseParams {
    uint kind;
    uint base;
    uint dims;
    uint octaves;
    uint width;
    uint height;
    uint depth;
    uint count;
    vec4 origin;
    vec4 step;
    float gain;
    float lacunarity;
    float frequency;
    float amplitude;
    float cloud_lo;
    float cloud_hi;
    uint row_base;   // grid: first grid row of this dispatch (rows of all slices in order)
    uint store_base; // grid: the grid row stored at values[0]
} pc;

#include "common/noise.glsl"

// Stored as vec4s where a whole aligned group of 4 fits (lavapipe stores lane by lane: 4 floats
// per store instead of 1); the host pads each output buffer to 16 bytes.
layout(std430, set = 0, binding = 2) buffer Out { vec4 values4[]; };

// ALIGNED (the host's promise: every invocation stores SPI values from a multiple of 4, SPI a
// multiple of 4) leaves the vec4 path alone: lavapipe would run the other side masked too.
#ifndef ALIGNED
#define ALIGNED 0
#endif

void store(uint first, uint m, float v[SPI]) {
#if ALIGNED
    for (uint q = 0u; q < SPI / 4u; ++q)
        values4[(first >> 2) + q] = vec4(v[4u * q], v[4u * q + 1u], v[4u * q + 2u], v[4u * q + 3u]);
#else
    if (m == SPI && (first & 3u) == 0u && SPI % 4 == 0) {
        for (uint q = 0u; q < SPI / 4u; ++q)
            values4[(first >> 2) + q] = vec4(v[4u * q], v[4u * q + 1u], v[4u * q + 2u], v[4u * q + 3u]);
    } else {
        for (uint s = 0u; s < SPI; ++s)
            if (s < m) values4[(first + s) >> 2][(first + s) & 3u] = v[s];
    }
#endif
}
#if POINTS
// Noise coordinates (xyz; z = 0 in 2D), already scaled by the host.
layout(std430, set = 0, binding = 3) readonly buffer Points { vec4 points[]; };
#endif

void main() {
    vec3 p[SPI];
    float v[SPI];
    uint n = uint(values4.length()) * 4u;
#if POINTS
    n = min(min(n, pc.count), uint(points.length()));
    uint first = (gl_GlobalInvocationID.y * gl_NumWorkGroups.x * 64u + gl_GlobalInvocationID.x) * SPI;
    if (first >= n) return;
    uint m = min(SPI, n - first);
    for (uint s = 0u; s < SPI; ++s) p[s] = points[first + min(s, m - 1u)].xyz;
    noise_values(p, ALIGNED != 0 ? SPI : m, v);
    store(first, m, v);
#else
    // Large grids are split into runs of rows, one dispatch each (src/gpu/ops/noise.rs).
    uint g = pc.row_base + gl_GlobalInvocationID.y;
#if SLICE
    // One slice (depth 1): no division, which lavapipe does lane by lane.
    uint j = g;
    uint k = 0u;
#else
    uint j = g % pc.height;
    uint k = g / pc.height;
#endif
    uint i0 = gl_GlobalInvocationID.x * SPI;
    if (k >= pc.depth || i0 >= pc.width || g < pc.store_base) return;
    uint row = (g - pc.store_base) * pc.width;
    if (row + i0 >= n) return;
    uint m = min(min(SPI, pc.width - i0), n - (row + i0));
    // Sample positions origin + (index + 0.5) * step, each operation rounded (precise).
    precise float y = pc.origin.y + (float(j) + 0.5) * pc.step.y;
    precise float z = pc.origin.z + (float(k) + 0.5) * pc.step.z;
    for (uint s = 0u; s < SPI; ++s) {
        precise float x = pc.origin.x + (float(i0 + s) + 0.5) * pc.step.x;
#if DIMS == 2
        p[s] = vec3(x, y, 0.0);
#else
        p[s] = vec3(x, y, z);
#endif
    }
    // ALIGNED: every invocation is whole (m == SPI), which lets the compiler drop the checks.
    noise_values(p, ALIGNED != 0 ? SPI : m, v);
    store(row + i0, m, v);
#endif
}
