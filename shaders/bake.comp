#version 460
// Samples a baked noise volume (f32 voxels in a storage buffer, x fastest) back with a small
// trilinear fetch: texel centres at index + 0.5, clamp-to-edge, Perlin's lerp form. Driven by
// src/gpu/ops/bake.rs; the CPU reference is src/reference/bake.rs.
//
// Defines: POINTS (0 grid of sample positions, 1 points buffer), SPI (samples per invocation).

#ifndef POINTS
#define POINTS 0
#endif
#ifndef SPI
#define SPI 1
#endif

layout(local_size_x = 64, local_size_y = 1, local_size_z = 1) in;

// Mirror of src/params/noise.rs BakeParams (96 bytes).
layout(push_constant) uniform BakeParams {
    uvec4 vol_size;
    vec4 vol_origin;
    vec4 vol_inv_step;
    uvec4 out_size;
    vec4 out_origin;
    vec4 out_step;
} pc;

layout(std430, set = 0, binding = 0) readonly buffer Volume { float voxels[]; };
layout(std430, set = 0, binding = 1) buffer Out { float values[]; };
#if POINTS
layout(std430, set = 0, binding = 2) readonly buffer Points { vec4 points[]; };
#endif

bool finite1(float x) { return (floatBitsToUint(x) & 0x7f800000u) != 0x7f800000u; }

float voxel(ivec3 i, ivec3 size, uint last) {
    ivec3 c = clamp(i, ivec3(0), size - 1);
    uint idx = (uint(c.z) * uint(size.y) + uint(c.y)) * uint(size.x) + uint(c.x);
    return voxels[min(idx, last)];
}

float plerp(float t, float a, float b) {
    precise float r = a + t * (b - a);
    return r;
}

float sample_volume(vec3 p) {
    if (!(finite1(p.x) && finite1(p.y) && finite1(p.z))) return 0.0;
    ivec3 size = ivec3(pc.vol_size.xyz);
    uint last = uint(voxels.length()) - 1u;
    // Voxel coordinate, texel centres at index + 0.5; clamping to [-1, size] changes no value
    // (beyond it both neighbours clamp to the edge voxel) and keeps the int conversion defined.
    precise vec3 t = (p - pc.vol_origin.xyz) * pc.vol_inv_step.xyz - 0.5;
    t = clamp(t, vec3(-1.0), vec3(size));
    vec3 fl = floor(t);
    ivec3 i = ivec3(fl);
    precise vec3 f = t - fl;
    float c00 = plerp(f.x, voxel(i, size, last), voxel(i + ivec3(1, 0, 0), size, last));
    float c10 = plerp(f.x, voxel(i + ivec3(0, 1, 0), size, last), voxel(i + ivec3(1, 1, 0), size, last));
    float c01 = plerp(f.x, voxel(i + ivec3(0, 0, 1), size, last), voxel(i + ivec3(1, 0, 1), size, last));
    float c11 = plerp(f.x, voxel(i + ivec3(0, 1, 1), size, last), voxel(i + ivec3(1, 1, 1), size, last));
    return plerp(f.z, plerp(f.y, c00, c10), plerp(f.y, c01, c11));
}

void main() {
    uint n = uint(values.length());
#if POINTS
    n = min(min(n, pc.out_size.w), uint(points.length()));
    uint first = (gl_GlobalInvocationID.y * gl_NumWorkGroups.x * 64u + gl_GlobalInvocationID.x) * SPI;
    for (uint s = 0u; s < SPI; ++s) {
        uint idx = first + s;
        if (idx >= n) return;
        values[idx] = sample_volume(points[idx].xyz);
    }
#else
    // Large grids are split into runs of rows (vol_size.w is this run's first row, of all
    // slices' rows in order), each stored from the start of its own buffer.
    uint g = pc.vol_size.w + gl_GlobalInvocationID.y;
    uint j = g % pc.out_size.y;
    uint k = g / pc.out_size.y;
    if (k >= pc.out_size.z) return;
    precise float y = pc.out_origin.y + (float(j) + 0.5) * pc.out_step.y;
    precise float z = pc.out_origin.z + (float(k) + 0.5) * pc.out_step.z;
    uint row = gl_GlobalInvocationID.y * pc.out_size.x;
    uint i0 = gl_GlobalInvocationID.x * SPI;
    for (uint s = 0u; s < SPI; ++s) {
        uint i = i0 + s;
        if (i >= pc.out_size.x || row + i >= n) return;
        precise float x = pc.out_origin.x + (float(i) + 0.5) * pc.out_step.x;
        values[row + i] = sample_volume(vec3(x, y, z));
    }
#endif
}
