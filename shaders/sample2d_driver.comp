#version 460
// The driver oracle for 2D sampling: the same samples as shaders/sample2d.comp, through the
// driver's own VkSampler (textureLod on sampler2D(tex, smp) at level 0). Filter, wrap and
// border live in the VkSampler; the push constants are Sample2dParams for the coordinates.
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
    uvec2 size;
    uint format;
    uint count;
    uint mode;
    uint grid_width;
    uint grid_base;
    uint grid_rows;
    vec2 grid_origin;
    vec2 grid_dx;
    vec2 grid_dy;
    uint grid_pitch;
    uint pad1;
} pc;

// Separate image and sampler (naga's SPIR-V reader drops combined image samplers).
layout(set = 0, binding = 0) uniform texture2D tex;
layout(set = 0, binding = 1) uniform sampler smp;
layout(set = 0, binding = 2, std430) readonly buffer Points { vec2 points[]; };
#define RESULTS_BINDING 3
#include "common/results.glsl"

#ifndef MODE
#define MODE (pc.mode)
#endif

// The driver's lookup: textureLod at level 0 (no LOD), at an explicit LOD, or textureGrad
// (compute shaders have no implicit derivatives). Bias, clamps, mip and anisotropic
// filtering live in the VkSampler.
#if defined(LOD) && LOD_SOURCE == 0
#define LOOKUP(uv, lodin) textureLod(sampler2D(tex, smp), uv, (lodin).x)
#elif defined(LOD)
#define LOOKUP(uv, lodin) textureGrad(sampler2D(tex, smp), uv, (lodin).xy, (lodin).zw)
#else
#define LOOKUP(uv, lodin) textureLod(sampler2D(tex, smp), uv, 0.0)
#endif

// Grid mode: pixel (col, row) of the whole grid; rows are split over dispatches (grid_base is
// this dispatch's first row) so that results fit one storage buffer.
vec2 grid_coord(uint col, uint row) {
    precise float fx = float(col) + 0.5;
    precise float fy = float(row) + 0.5;
    precise vec2 uv = (pc.grid_origin + pc.grid_dx * fx) + pc.grid_dy * fy;
    return uv;
}

#ifdef GRID_TILES
void main() {
    // Grid tiles: TILE_X x TILE_Y pixels per invocation, stored as the GLSL sampler's tiles
    // are (the same store cost on both sides of the benchmark).
    uint col0 = (gl_WorkGroupID.x * uint(LOCAL_SIZE) + gl_LocalInvocationIndex) * uint(TILE_X);
    uint row0 = gl_WorkGroupID.y * uint(TILE_Y);
    vec4 res[TILE_X * TILE_Y];
    [[unroll]] for (uint s = 0u; s < uint(TILE_X * TILE_Y); ++s) {
        uint row = min(row0 + s / uint(TILE_X), pc.grid_rows - 1u);
        uint col = min(col0 + s % uint(TILE_X), pc.grid_width - 1u);
        res[s] = LOOKUP(grid_coord(col, row + pc.grid_base), vec4(pc.grid_dx, pc.grid_dy));
    }
    [[unroll]] for (uint r = 0u; r < uint(TILE_Y); ++r) {
        vec4 line[TILE_X];
        [[unroll]] for (uint c = 0u; c < uint(TILE_X); ++c) {
            line[c] = res[r * uint(TILE_X) + c];
        }
        if (row0 + r < pc.grid_rows && col0 < pc.grid_width) {
            store_tile_row((row0 + r) * pc.grid_pitch + col0, line);
        }
    }
}
#else
void main() {
    // Points: a flat index over a 2D grid of workgroups. Grid: one workgroup row per output row,
    // so no invocation divides (integer division is a scalar loop on lavapipe). Invocations past
    // the end sample a valid index and skip the store: no branch diverges around the sampling.
    uint lane = gl_LocalInvocationIndex;
    for (uint k = 0u; k < uint(SPI); ++k) {
        uint i;
        vec2 uv;
        vec4 lodin = vec4(0.0);
        bool live;
        if (uint(MODE) == 0u) {
            uint group = gl_WorkGroupID.y * gl_NumWorkGroups.x + gl_WorkGroupID.x;
            i = (group * uint(SPI) + k) * uint(LOCAL_SIZE) + lane;
            live = i < pc.count;
            i = min(i, pc.count - 1u);
#if defined(LOD) && LOD_SOURCE == 0
            uv = points[2u * i];
            lodin = vec4(points[2u * i + 1u], 0.0, 0.0);
#elif defined(LOD)
            uv = points[3u * i];
            lodin = vec4(points[3u * i + 1u], points[3u * i + 2u]);
#else
            uv = points[i];
#endif
        } else {
            uint col = (gl_WorkGroupID.x * uint(SPI) + k) * uint(LOCAL_SIZE) + lane;
            live = col < pc.grid_width;
            col = min(col, pc.grid_width - 1u);
            i = gl_WorkGroupID.y * pc.grid_width + col;
            uv = grid_coord(col, gl_WorkGroupID.y + pc.grid_base);
            lodin = vec4(pc.grid_dx, pc.grid_dy);
        }
        vec4 v = LOOKUP(uv, lodin);
        if (live) {
            store_result(i, v);
        }
    }
}
#endif
