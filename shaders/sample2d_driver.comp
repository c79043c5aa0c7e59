#version 460
// The driver oracle for 2D sampling: the same samples as shaders/sample2d.comp, through the
// driver's own VkSampler (textureLod on sampler2D(tex, smp) at level 0). Filter, wrap and
// border live in the VkSampler; the push constants are Sample2dParams for the coordinates.
#extension GL_GOOGLE_include_directive : require

#ifndef SPI
#define SPI 4
#endif
#define LOCAL_SIZE 64
layout(local_size_x = LOCAL_SIZE) in;

#define SAMPLER_TYPES_ONLY
#include "common/sampler.glsl"
#undef SAMPLER_TYPES_ONLY

layout(push_constant, std430) uniform Params {
    SamplerDesc smp;
    uvec2 size;
    uint format;
    uint count;
    uint mode;
    uint grid_width;
    uvec2 pad0;
    vec2 grid_origin;
    vec2 grid_dx;
    vec2 grid_dy;
    vec2 pad1;
} pc;

// Separate image and sampler (naga's SPIR-V reader drops combined image samplers).
layout(set = 0, binding = 0) uniform texture2D tex;
layout(set = 0, binding = 1) uniform sampler smp;
layout(set = 0, binding = 2, std430) readonly buffer Points { vec2 points[]; };
layout(set = 0, binding = 3, std430) buffer Results { vec4 results[]; };

#ifndef MODE
#define MODE (pc.mode)
#endif

vec2 sample_coord(uint i) {
    if (uint(MODE) == 0u) {
        return points[i];
    }
    i += pc.pad0.x;
    uint w = max(pc.grid_width, 1u);
    precise float fx = float(i % w) + 0.5;
    precise float fy = float(i / w) + 0.5;
    precise vec2 uv = (pc.grid_origin + pc.grid_dx * fx) + pc.grid_dy * fy;
    return uv;
}

void main() {
    uint group = gl_WorkGroupID.y * gl_NumWorkGroups.x + gl_WorkGroupID.x;
    for (uint k = 0u; k < uint(SPI); ++k) {
        uint i = (group * uint(SPI) + k) * uint(LOCAL_SIZE) + gl_LocalInvocationIndex;
        if (i >= pc.count) {
            return;
        }
        results[i] = textureLod(sampler2D(tex, smp), sample_coord(i), 0.0);
    }
}
