#version 460
// The driver oracle for 2D sampling: the same samples as shaders/sample2d.comp, through the
// driver's own VkSampler (textureLod on sampler2D(tex, smp) at level 0). Filter, wrap and
// border live in the VkSampler; the push constants are Sample2dParams for the coordinates.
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
    uvec2 size;
    uint format;
    uint count;
    uint mode;
    uint grid_width;
    uint grid_base;
    uint pad0;
    vec2 grid_origin;
    vec2 grid_dx;
    vec2 grid_dy;
    vec2 pad1;
} pc;

// Separate image and sampler (naga's SPIR-V reader drops combined image samplers).
layout(set = 0, binding = 0) uniform texture2D tex;
layout(set = 0, binding = 1) uniform sampler smp;
layout(set = 0, binding = 2, std430) readonly buffer Points { vec2 points[]; };
#ifdef OUT_UNORM8
// Packed RGBA8 results (views and the benchmark: a quarter of the store traffic).
layout(set = 0, binding = 3, std430) buffer Results { uint results[]; };
#define STORE(i, v) results[i] = packUnorm4x8(v)
#else
// One linear RGBA f32 result per sample.
layout(set = 0, binding = 3, std430) buffer Results { vec4 results[]; };
#define STORE(i, v) results[i] = (v)
#endif

#ifndef MODE
#define MODE (pc.mode)
#endif

// Grid mode: pixel (col, row) of the whole grid; rows are split over dispatches (grid_base is
// this dispatch's first row) so that results fit one storage buffer.
vec2 grid_coord(uint col, uint row) {
    precise float fx = float(col) + 0.5;
    precise float fy = float(row) + 0.5;
    precise vec2 uv = (pc.grid_origin + pc.grid_dx * fx) + pc.grid_dy * fy;
    return uv;
}

void main() {
    // Points: a flat index over a 2D grid of workgroups. Grid: one workgroup row per output row,
    // so no invocation divides (integer division is a scalar loop on lavapipe). Invocations past
    // the end sample a valid index and skip the store: no branch diverges around the sampling.
    uint lane = gl_LocalInvocationIndex;
    for (uint k = 0u; k < uint(SPI); ++k) {
        uint i;
        vec2 uv;
        bool live;
        if (uint(MODE) == 0u) {
            uint group = gl_WorkGroupID.y * gl_NumWorkGroups.x + gl_WorkGroupID.x;
            i = (group * uint(SPI) + k) * uint(LOCAL_SIZE) + lane;
            live = i < pc.count;
            i = min(i, pc.count - 1u);
            uv = points[i];
        } else {
            uint col = (gl_WorkGroupID.x * uint(SPI) + k) * uint(LOCAL_SIZE) + lane;
            live = col < pc.grid_width;
            col = min(col, pc.grid_width - 1u);
            i = gl_WorkGroupID.y * pc.grid_width + col;
            uv = grid_coord(col, gl_WorkGroupID.y + pc.grid_base);
        }
        vec4 v = textureLod(sampler2D(tex, smp), uv, 0.0);
        if (live) {
            STORE(i, v);
        }
    }
}
