#version 460
// The driver oracle for volume sampling: the same samples as shaders/volume.comp, through the
// driver's own 3D VkSampler (textureLod on sampler3D(tex, smp) at level 0). Filter, wraps and
// border live in the VkSampler; the push constants are VolumeParams for the coordinates.
#extension GL_GOOGLE_include_directive : require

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
    uint pad1;
    vec3 grid_origin;
    float pad2;
    vec3 grid_step;
    float pad3;
} pc;

// Separate image and sampler (naga's SPIR-V reader drops combined image samplers).
layout(set = 0, binding = 0) uniform texture3D tex;
layout(set = 0, binding = 1) uniform sampler smp;
layout(set = 0, binding = 2, std430) readonly buffer Points { vec4 points[]; };
#ifdef OUT_UNORM8
layout(set = 0, binding = 3, std430) buffer Results { uint results[]; };
#define STORE(i, v) results[i] = packUnorm4x8(v)
#else
layout(set = 0, binding = 3, std430) buffer Results { vec4 results[]; };
#define STORE(i, v) results[i] = (v)
#endif

#ifndef MODE
#define MODE (pc.mode)
#endif

vec3 grid_coord(uvec3 p) {
    precise vec3 f = vec3(p) + 0.5;
    precise vec3 uvw = pc.grid_origin + pc.grid_step * f;
    return uvw;
}

void main() {
    uint lane = gl_LocalInvocationIndex;
    for (uint k = 0u; k < uint(SPI); ++k) {
        uint i;
        vec3 uvw;
        bool live;
        if (uint(MODE) == 0u) {
            uint group = gl_WorkGroupID.y * gl_NumWorkGroups.x + gl_WorkGroupID.x;
            i = (group * uint(SPI) + k) * uint(LOCAL_SIZE) + lane;
            live = i < pc.count;
            i = min(i, pc.count - 1u);
            uvw = points[i].xyz;
        } else {
            uint col = (gl_WorkGroupID.x * uint(SPI) + k) * uint(LOCAL_SIZE) + lane;
            live = col < pc.grid_size.x;
            col = min(col, pc.grid_size.x - 1u);
            uvec3 p = uvec3(col, gl_WorkGroupID.y, gl_WorkGroupID.z + pc.grid_base);
            i = (gl_WorkGroupID.z * pc.grid_size.y + gl_WorkGroupID.y) * pc.grid_size.x + col;
            uvw = grid_coord(p);
        }
        vec4 v = textureLod(sampler3D(tex, smp), uvw, 0.0);
        if (live) {
            STORE(i, v);
        }
    }
}
