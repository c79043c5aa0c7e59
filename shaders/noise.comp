#version 460
// Evaluates one noise kind over a grid or at a list of points (src/gpu/ops/noise.rs drives it,
// src/reference/noise.rs is the CPU reference).
//
// Specialised by defines: KIND (NoiseKind, 0..6), BASE (0 improved, 1 gradient), DIMS (2, 3),
// POINTS (0 grid, 1 points buffer), SPI (samples per invocation, consecutive along x: past
// lavapipe's per-invocation floor of about 125 M invocations/s).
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

layout(std430, set = 0, binding = 2) buffer Out { float values[]; };
#if POINTS
// Noise coordinates (xyz; z = 0 in 2D), already scaled by the host.
layout(std430, set = 0, binding = 3) readonly buffer Points { vec4 points[]; };
#endif

void main() {
    vec3 p[SPI];
    float v[SPI];
    uint n = uint(values.length());
#if POINTS
    n = min(min(n, pc.count), uint(points.length()));
    uint first = (gl_GlobalInvocationID.y * gl_NumWorkGroups.x * 64u + gl_GlobalInvocationID.x) * SPI;
    if (first >= n) return;
    uint m = min(SPI, n - first);
    for (uint s = 0u; s < SPI; ++s) p[s] = points[first + min(s, m - 1u)].xyz;
    noise_values(p, m, v);
    for (uint s = 0u; s < SPI; ++s) if (s < m) values[first + s] = v[s];
#else
    // Large grids are split into runs of rows, one dispatch each (src/gpu/ops/noise.rs).
    uint g = pc.row_base + gl_GlobalInvocationID.y;
    uint j = g % pc.height;
    uint k = g / pc.height;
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
    noise_values(p, m, v);
    for (uint s = 0u; s < SPI; ++s) if (s < m) values[row + i0 + s] = v[s];
#endif
}
