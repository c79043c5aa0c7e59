#version 460
// The GLSL volume (3D) sampler: reads voxels itself (texelFetch, no sampler) and samples them at
// a list of points or over an axis-aligned output grid (params: src/params/volume.rs).
// Specialised per mode by #defines (FILTER, WRAP_U/V/W, CONVENTION, ORIGIN, SUBTEXEL_BITS,
// FORMAT, MODE, SPI, GRID_TILES; LOD, MIPMAP, LOD_SOURCE across levels: common/lod.glsl); see shaders/common/sampler.glsl for the sampling itself.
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
    uint grid_pitch;
    vec3 grid_origin;
    float pad2;
    vec3 grid_step;
    float pad3;
} pc;

// The volume in its own format (R8/RGBA8 unorm, R32F, RGBA32F), read with texelFetch.
layout(set = 0, binding = 0) uniform texture3D texels;
// The sampler's table buffer (src/gpu/ops/sample.rs binds every image type's alike): sRGB
// decoding (unused: volumes have no sRGB format), then a LOD run's tables.
layout(set = 0, binding = 1, std430) readonly buffer SrgbTable { float srgb_table[]; };
// Points mode: normalised (u, v, w, unused) per sample.
layout(set = 0, binding = 2, std430) readonly buffer Points { vec4 points[]; };
#define RESULTS_BINDING 3
#include "common/results.glsl"

#define SMP pc.smp
#ifdef LOD
// The level being sampled (common/lod.glsl's sample_level sets them): the sampler reads
// TEX_SIZE and fetches through fetch_texel.
uvec3 lvl_size;
int lvl;
#define TEX_SIZE (lvl_size)
#else
#define TEX_SIZE (pc.size)
#endif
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
#ifdef LOD
    return texelFetch(texels, clamp(i, ivec3(0), ivec3(lvl_size) - 1), lvl);
#else
    return texelFetch(texels, clamp(i, ivec3(0), ivec3(pc.size) - 1), 0);
#endif
}

// 8-bit codes of a unorm8 voxel: the fetched value is within an ulp of t / 255.
uvec4 fetch_unorm8(ivec3 i) {
    return uvec4(round(fetch_texel(i) * 255.0));
}

#include "common/sampler.glsl"

#ifdef LOD
#include "common/lod.glsl"
#endif

// Grid mode: voxel p of the whole grid; slices are split over dispatches (grid_base is this
// dispatch's first slice) so that results fit one storage buffer.
vec3 grid_coord(uvec3 p) {
    precise vec3 f = vec3(p) + 0.5;
    precise vec3 uvw = pc.grid_origin + pc.grid_step * f;
    return uvw;
}

#ifdef GRID_TILES
void main() {
    // Grid tiles (the host proves the footprint): TILE_X x TILE_Y output voxels of one slice
    // per invocation. Columns past the width repeat the last one: a tile that ends past it
    // writes them into the row pitch's padding, one that starts past it skips the store. Rows
    // past the end repeat the last one and skip the store.
    uint col0 = (gl_WorkGroupID.x * uint(LOCAL_SIZE) + gl_LocalInvocationIndex) * uint(TILE_X);
    uint row0 = gl_WorkGroupID.y * uint(TILE_Y);
    uint slice = gl_WorkGroupID.z;
    uvec3 last = pc.grid_size - 1u;
    // grid_coord works per axis: each column's u, row's v and the slice's w.
    uvec3 p0 = min(uvec3(col0, row0, slice + pc.grid_base), last);
    float u[TILE_X];
    float v[TILE_Y];
    [[unroll]] for (uint c = 0u; c < uint(TILE_X); ++c) {
        u[c] = grid_coord(uvec3(min(col0 + c, last.x), p0.yz)).x;
    }
    [[unroll]] for (uint r = 0u; r < uint(TILE_Y); ++r) {
        v[r] = grid_coord(uvec3(p0.x, min(row0 + r, last.y), p0.z)).y;
    }
    vec4 res[TILE_N];
#ifdef STORE_FLOOR
    // Benchmark probe only: the tiles' coordinates and stores without the sampling, the
    // ceiling of any sampler that stores this way.
    [[unroll]] for (uint s = 0u; s < uint(TILE_N); ++s) {
        res[s] = vec4(u[s % uint(TILE_X)], v[s / uint(TILE_X)], grid_coord(p0).z, 1.0);
    }
#else
    sample_tile(u, v, grid_coord(p0).z, res);
#endif
    [[unroll]] for (uint r = 0u; r < uint(TILE_Y); ++r) {
        vec4 line[TILE_X];
        [[unroll]] for (uint c = 0u; c < uint(TILE_X); ++c) {
            line[c] = res[r * uint(TILE_X) + c];
        }
        if (row0 + r <= last.y && col0 <= last.x) {
            store_tile_row((slice * pc.grid_size.y + row0 + r) * pc.grid_pitch + col0, line);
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
        // Across levels: an explicit lod, or the gradients d(uvw)/dx, d(uvw)/dy.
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
            // (u, v, w, -), (du/dx, dv/dx, dw/dx, -), (du/dy, dv/dy, dw/dy, -) per sample.
            uvw = points[3u * i].xyz;
            gx = points[3u * i + 1u].xyz;
            gy = points[3u * i + 2u].xyz;
#else
            // (u, v, w, lod) per sample (lod read across levels only).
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
#ifdef LOD
        vec4 v = sample_lod(uvw, lod, gx, gy);
#else
        vec4 v = sample_texture(uvw);
#endif
        if (live) {
            store_result(i, v);
        }
    }
}
#endif
