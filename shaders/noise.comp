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
#define SPI 1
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
    uint pad0;
    uint pad1;
} pc;

#include "common/noise.glsl"

layout(std430, set = 0, binding = 2) writeonly buffer Out { float values[]; };
#if POINTS
// Noise coordinates (xyz; z = 0 in 2D), already scaled by the host.
layout(std430, set = 0, binding = 3) readonly buffer Points { vec4 points[]; };
#endif

void main() {
#if POINTS
    uint n = min(min(pc.count, uint(points.length())), uint(values.length()));
    uint first = (gl_GlobalInvocationID.y * gl_NumWorkGroups.x * 64u + gl_GlobalInvocationID.x) * SPI;
    for (uint s = 0u; s < SPI; ++s) {
        uint idx = first + s;
        if (idx >= n) return;
        values[idx] = noise_value(points[idx].xyz);
    }
#else
    uint j = gl_GlobalInvocationID.y;
    uint k = gl_GlobalInvocationID.z;
    if (j >= pc.height || k >= pc.depth) return;
    // Sample positions origin + (index + 0.5) * step, each operation rounded (precise).
    precise float y = pc.origin.y + (float(j) + 0.5) * pc.step.y;
    precise float z = pc.origin.z + (float(k) + 0.5) * pc.step.z;
    uint row = (k * pc.height + j) * pc.width;
    uint n = uint(values.length());
    uint i0 = gl_GlobalInvocationID.x * SPI;
    for (uint s = 0u; s < SPI; ++s) {
        uint i = i0 + s;
        if (i >= pc.width || row + i >= n) return;
        precise float x = pc.origin.x + (float(i) + 0.5) * pc.step.x;
#if DIMS == 2
        values[row + i] = noise_value(vec3(x, y, 0.0));
#else
        values[row + i] = noise_value(vec3(x, y, z));
#endif
    }
#endif
}
