#version 460
// The GLSL volume (3D) sampler: reads voxels itself (texelFetch, no sampler) and samples them at
// a list of points or over an axis-aligned output grid (params: src/params/volume.rs).
// Specialised per mode by #defines (FILTER, WRAP_U/V/W, CONVENTION, ORIGIN, SUBTEXEL_BITS,
// FORMAT, MODE, SPI, GRID_BLOCKS); see shaders/common/sampler.glsl for the sampling itself.
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_samplerless_texture_functions : require
#extension GL_EXT_control_flow_attributes : require

#ifndef SPI
// Samples per invocation (the host sets it): lavapipe pays a fixed cost per invocation.
#define SPI 2
#endif
#define LOCAL_SIZE 64
layout(local_size_x = LOCAL_SIZE) in;

#define DIMS 3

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
    uint grid_slices;
    uvec3 grid_size;
    uint pad1;
    vec3 grid_origin;
    float pad2;
    vec3 grid_step;
    float pad3;
} pc;

// The volume in its own format (R8/RGBA8 unorm, R32F, RGBA32F), read with texelFetch.
layout(set = 0, binding = 0) uniform texture3D texels;
// Points mode: normalised (u, v, w, unused) per sample.
layout(set = 0, binding = 1, std430) readonly buffer Points { vec4 points[]; };
#ifdef OUT_UNORM8
// Packed RGBA8 results (the benchmark: a quarter of the store traffic).
layout(set = 0, binding = 2, std430) buffer Results { uint results[]; };
#define STORE(i, v) results[i] = packUnorm4x8(v)
#else
// One linear RGBA f32 result per sample.
layout(set = 0, binding = 2, std430) buffer Results { vec4 results[]; };
#define STORE(i, v) results[i] = (v)
#endif

#define SMP pc.smp
#define TEX_SIZE (pc.size)
#ifdef FORMAT
#define TEX_FORMAT FORMAT
#else
#define TEX_FORMAT (pc.format)
#endif
#ifndef MODE
#define MODE (pc.mode)
#endif

vec4 fetch_texel(ivec3 i) {
    // Indices arrive wrapped; clamping again keeps every read inside the image. R8 and R32F
    // read (r, 0, 0, 1) as Vulkan converts them.
    return texelFetch(texels, clamp(i, ivec3(0), ivec3(pc.size) - 1), 0);
}

// 8-bit codes of a unorm8 voxel: the fetched value is within an ulp of t / 255.
uvec4 fetch_unorm8(ivec3 i) {
    return uvec4(round(fetch_texel(i) * 255.0));
}

#include "common/sampler.glsl"

// Grid mode: voxel p of the whole grid; slices are split over dispatches (grid_base is this
// dispatch's first slice) so that results fit one storage buffer.
vec3 grid_coord(uvec3 p) {
    precise vec3 f = vec3(p) + 0.5;
    precise vec3 uvw = pc.grid_origin + pc.grid_step * f;
    return uvw;
}

#ifdef GRID_BLOCKS
void main() {
    // Grid blocks (the host checks the footprint): 2x2x2 output voxels per invocation, columns
    // 2c, 2c + 1 of rows 2r, 2r + 1 of slices 2s, 2s + 1 of this dispatch. Voxels past the
    // edge repeat the last column, row or slice (the footprint holds) and skip the store.
    uvec3 p0 = uvec3((gl_WorkGroupID.x * uint(LOCAL_SIZE) + gl_LocalInvocationIndex) * 2u,
                     gl_WorkGroupID.y * 2u, gl_WorkGroupID.z * 2u);
    uvec3 last = uvec3(pc.grid_size.xy, pc.grid_slices) - 1u;
    uvec3 lo = min(p0, last);
    uvec3 hi = min(p0 + 1u, last);
    uint idx[8];
    bool live[8];
    [[unroll]] for (uint s = 0u; s < 8u; ++s) {
        uvec3 q = uvec3(s & 1u, (s >> 1u) & 1u, s >> 2u);
        uvec3 p = p0 + q;
        live[s] = all(lessThanEqual(p, last));
        p = min(p, last);
        idx[s] = (p.z * pc.grid_size.y + p.y) * pc.grid_size.x + p.x;
    }
    // grid_coord works per axis: the block's coordinates are those of lo and hi.
    uvec3 base = uvec3(0u, 0u, pc.grid_base);
    vec4 v[8];
    sample_block_axes(grid_coord(lo + base), grid_coord(hi + base), v);
    [[unroll]] for (uint s = 0u; s < 8u; ++s) {
        if (live[s]) {
            STORE(idx[s], v[s]);
        }
    }
}
#else
void main() {
    // Points: a flat index over a 2D grid of workgroups. Grid: one workgroup row per output
    // row and slice, so no invocation divides. Invocations past the end sample a valid index and
    // skip the store: no branch diverges around the sampling.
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
        vec4 v = sample_texture(uvw);
        if (live) {
            STORE(i, v);
        }
    }
}
#endif
