#version 460
// The driver oracle for volume sampling: the same samples as shaders/volume.comp, through the
// driver's own 3D VkSampler (textureLod on sampler3D(tex, smp) at level 0). Filter, wraps and
// border live in the VkSampler; the push constants are VolumeParams for the coordinates.
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require

#ifndef SPI
// Samples per invocation (the host sets it): lavapipe pays a fixed cost per invocation.
#define SPI 4
#endif
#define LOCAL_SIZE 64
layout(local_size_x = LOCAL_SIZE) in;

#define SAMPLER_TYPES_ONLY
#include "common/sampler.glsl"
#undef SAMPLER_TYPES_ONLY

layout(push_constant, std430) uniform Params {
    SamplerDesc smp;
    uvec3 size;
    uint format;
    uint count;
    uint mode;
    uint grid_base;
    uint pad0;
    uvec3 grid_size;
    uint grid_pitch;
    vec3 grid_origin;
    float pad2;
    vec3 grid_step;
    float pad3;
} pc;

// Separate image and sampler (naga's SPIR-V reader drops combined image samplers).
layout(set = 0, binding = 0) uniform texture3D tex;
layout(set = 0, binding = 1) uniform sampler smp;
layout(set = 0, binding = 2, std430) readonly buffer Points { vec4 points[]; };
#define RESULTS_BINDING 3
#include "common/results.glsl"

#ifndef MODE
#define MODE (pc.mode)
#endif

// The driver's lookup: textureLod at level 0 (no LOD), at an explicit LOD, or textureGrad.
// Bias, clamps and the mip filter live in the VkSampler.
#if defined(LOD) && LOD_SOURCE == 1
#define LOOKUP(uvw, lod, gx, gy) textureGrad(sampler3D(tex, smp), uvw, gx, gy)
#elif defined(LOD)
#define LOOKUP(uvw, lod, gx, gy) textureLod(sampler3D(tex, smp), uvw, lod)
#else
#define LOOKUP(uvw, lod, gx, gy) textureLod(sampler3D(tex, smp), uvw, 0.0)
#endif

vec3 grid_coord(uvec3 p) {
    precise vec3 f = vec3(p) + 0.5;
    precise vec3 uvw = pc.grid_origin + pc.grid_step * f;
    return uvw;
}

#ifdef GRID_TILES
void main() {
    // Grid tiles: TILE_X x TILE_Y voxels of one slice per invocation, stored as the GLSL
    // sampler's tiles are (the same store cost on both sides of the benchmark).
    uint col0 = (gl_WorkGroupID.x * uint(LOCAL_SIZE) + gl_LocalInvocationIndex) * uint(TILE_X);
    uint row0 = gl_WorkGroupID.y * uint(TILE_Y);
    uint slice = gl_WorkGroupID.z;
    uvec3 last = pc.grid_size - 1u;
    [[unroll]] for (uint r = 0u; r < uint(TILE_Y); ++r) {
        vec4 line[TILE_X];
        [[unroll]] for (uint c = 0u; c < uint(TILE_X); ++c) {
            uvec3 p = min(uvec3(col0 + c, row0 + r, slice + pc.grid_base), last);
            line[c] = textureLod(sampler3D(tex, smp), grid_coord(p), 0.0);
        }
        if (row0 + r <= last.y && col0 <= last.x) {
            store_tile_row((slice * pc.grid_size.y + row0 + r) * pc.grid_pitch + col0, line);
        }
    }
}
#else
void main() {
    uint lane = gl_LocalInvocationIndex;
    for (uint k = 0u; k < uint(SPI); ++k) {
        uint i;
        vec3 uvw;
        float lod = 0.0;
        vec3 gx = vec3(0.0);
        vec3 gy = vec3(0.0);
        bool live;
        if (uint(MODE) == 0u) {
            uint group = gl_WorkGroupID.y * gl_NumWorkGroups.x + gl_WorkGroupID.x;
            i = (group * uint(SPI) + k) * uint(LOCAL_SIZE) + lane;
            live = i < pc.count;
            i = min(i, pc.count - 1u);
#if defined(LOD) && LOD_SOURCE == 1
            uvw = points[3u * i].xyz;
            gx = points[3u * i + 1u].xyz;
            gy = points[3u * i + 2u].xyz;
#else
            uvw = points[i].xyz;
            lod = points[i].w;
#endif
        } else {
            uint col = (gl_WorkGroupID.x * uint(SPI) + k) * uint(LOCAL_SIZE) + lane;
            live = col < pc.grid_size.x;
            col = min(col, pc.grid_size.x - 1u);
            uvec3 p = uvec3(col, gl_WorkGroupID.y, gl_WorkGroupID.z + pc.grid_base);
            i = (gl_WorkGroupID.z * pc.grid_size.y + gl_WorkGroupID.y) * pc.grid_size.x + col;
            uvw = grid_coord(p);
        }
        vec4 v = LOOKUP(uvw, lod, gx, gy);
        if (live) {
            store_result(i, v);
        }
    }
}
#endif
