#version 460
// The GLSL 2D sampler: reads texels itself (texelFetch, no sampler) and samples them either at a
// list of points or over a grid of output pixels (params: src/params/sample2d.rs). Specialised
// per mode by #defines (FILTER, WRAP_U, WRAP_V, CONVENTION, ORIGIN, SUBTEXEL_BITS, FORMAT,
// MODE, SPI, GRID_BLOCKS, GRID_TILES); see shaders/common/sampler.glsl for the sampling itself.
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_samplerless_texture_functions : require
#extension GL_EXT_control_flow_attributes : require

#ifndef SPI
// Samples per invocation (the host sets it): lavapipe pays a fixed cost per invocation.
#define SPI 2
#endif
#define LOCAL_SIZE 64
layout(local_size_x = LOCAL_SIZE) in;

#define DIMS 2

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

// The texture in its own format (sRGB viewed as R8G8B8A8_UNORM, so its codes arrive undecoded),
// read with texelFetch: lavapipe fetches unorm8 and float images far faster than integer ones.
layout(set = 0, binding = 0) uniform texture2D texels;
// sRGB code -> linear value, rounded to f32 (bound for every format; read only for sRGB).
layout(set = 0, binding = 1, std430) readonly buffer SrgbTable { float srgb_table[]; };
// Points mode: normalised (u, v) per sample.
layout(set = 0, binding = 2, std430) readonly buffer Points { vec2 points[]; };
#define RESULTS_BINDING 3
#include "common/results.glsl"

#define SMP pc.smp
#ifdef LOD
// The level being sampled (sample_level sets them): the sampler reads TEX_SIZE and fetches
// through texel_at.
uvec2 lvl_size;
int lvl;
#define TEX_SIZE uvec3(lvl_size, 1u)
#else
#define TEX_SIZE uvec3(pc.size, 1u)
#endif
#ifdef FORMAT
#define TEX_FORMAT FORMAT
#else
#define TEX_FORMAT (pc.format)
#endif
#ifndef MODE
#define MODE (pc.mode)
#endif

vec4 texel_at(ivec3 i) {
    // Indices arrive wrapped; clamping again keeps every read inside the image.
#ifdef LOD
    return texelFetch(texels, clamp(i.xy, ivec2(0), ivec2(lvl_size) - 1), lvl);
#else
    return texelFetch(texels, clamp(i.xy, ivec2(0), ivec2(pc.size) - 1), 0);
#endif
}

// 8-bit codes of a unorm8 texel: the fetched value is within an ulp of t / 255.
uvec4 fetch_unorm8(ivec3 i) {
    return uvec4(round(texel_at(i) * 255.0));
}

vec4 fetch_texel(ivec3 i) {
    if (uint(TEX_FORMAT) == FORMAT_RGBA8_SRGB) {
        uvec4 t = fetch_unorm8(i);
        // Alpha is linear: t / 255 correctly rounded (integers, no division in f32).
        return vec4(srgb_table[t.r], srgb_table[t.g], srgb_table[t.b],
                    unorm8_quotient(uvec4(t.a), 0u).x);
    }
    // R32F reads (r, 0, 0, 1) as Vulkan converts it.
    return texel_at(i);
}

#include "common/sampler.glsl"

#ifdef LOD
#include "common/lod.glsl"
#endif

#ifdef PLAIN_PROBE
// Benchmark probe only (texmap bench): the plainest f32 bilinear, repeat by fract, none of the
// sampler description, to show what four texelFetches cost on the device.
vec4 plain_bilinear(vec2 c) {
    vec2 p = fract(c) * vec2(pc.size) - 0.5;
    vec2 f = floor(p);
    vec2 a = p - f;
    ivec2 last = ivec2(pc.size) - 1;
    ivec2 i0 = clamp(ivec2(f), ivec2(0), last);
    ivec2 i1 = clamp(ivec2(f) + 1, ivec2(0), last);
    vec4 t00 = texelFetch(texels, i0, 0);
    vec4 t10 = texelFetch(texels, ivec2(i1.x, i0.y), 0);
    vec4 t01 = texelFetch(texels, ivec2(i0.x, i1.y), 0);
    vec4 t11 = texelFetch(texels, i1, 0);
    return mix(mix(t00, t10, a.x), mix(t01, t11, a.x), a.y);
}
#define SAMPLE(uv) plain_bilinear(uv)
#else
#define SAMPLE(uv) sample_texture(vec3(uv, 0.0))
#endif

// Grid mode: pixel (col, row) of the whole grid; rows are split over dispatches (grid_base is
// this dispatch's first row) so that results fit one storage buffer.
vec2 grid_coord(uint col, uint row) {
    precise float fx = float(col) + 0.5;
    precise float fy = float(row) + 0.5;
    precise vec2 uv = (pc.grid_origin + pc.grid_dx * fx) + pc.grid_dy * fy;
    return uv;
}

#if defined(GRID_TILES)
void main() {
    // Grid tiles (the host proves the footprint): TILE_X x TILE_Y output pixels per
    // invocation. Columns past the width repeat the last one: a tile that ends past it
    // writes them into the row pitch's padding, one that starts past it skips the store. Rows
    // past the end repeat the last one and skip the store.
    uint col0 = (gl_WorkGroupID.x * uint(LOCAL_SIZE) + gl_LocalInvocationIndex) * uint(TILE_X);
    uint row0 = gl_WorkGroupID.y * uint(TILE_Y);
    uint last_row = pc.grid_rows - 1u;
    // u depends on the column alone and v on the row alone (dx.y = dy.x = 0, checked by the
    // host: the other term adds a zero).
    float u[TILE_X];
    float v[TILE_Y];
    [[unroll]] for (uint c = 0u; c < uint(TILE_X); ++c) {
        uint col = min(col0 + c, pc.grid_width - 1u);
        u[c] = grid_coord(col, min(row0, last_row) + pc.grid_base).x;
    }
    [[unroll]] for (uint r = 0u; r < uint(TILE_Y); ++r) {
        v[r] = grid_coord(min(col0, pc.grid_width - 1u), min(row0 + r, last_row) + pc.grid_base).y;
    }
    vec4 res[TILE_N];
#ifdef STORE_FLOOR
    // Benchmark probe only: the tiles' coordinates and stores without the sampling, the
    // ceiling of any sampler that stores this way.
    [[unroll]] for (uint s = 0u; s < uint(TILE_N); ++s) {
        res[s] = vec4(u[s % uint(TILE_X)], v[s / uint(TILE_X)], 0.0, 1.0);
    }
#elif defined(LOD)
    // A view's gradients, so its LOD, are uniform: every sample of the tile reads the same
    // levels (the host proved the footprint at each level the LOD can select).
    Selection s = select_levels(grad_lambda(pc.grid_dx, pc.grid_dy));
    set_level(s.level);
    sample_tile(u, v, 0.0, res);
    if (uint(MIPMAP) == 2u) {
        vec4 res_b[TILE_N];
        set_level(s.next);
        sample_tile(u, v, 0.0, res_b);
        precise float wa = 1.0 - s.delta;
        [[unroll]] for (uint k = 0u; k < uint(TILE_N); ++k) {
            precise vec4 c = res[k] * wa + res_b[k] * s.delta;
            res[k] = c;
        }
    }
#else
    sample_tile(u, v, 0.0, res);
#endif
    [[unroll]] for (uint r = 0u; r < uint(TILE_Y); ++r) {
        vec4 line[TILE_X];
        [[unroll]] for (uint c = 0u; c < uint(TILE_X); ++c) {
            line[c] = res[r * uint(TILE_X) + c];
        }
        if (row0 + r <= last_row && col0 < pc.grid_width) {
            store_tile_row((row0 + r) * pc.grid_pitch + col0, line);
        }
    }
}
#elif defined(GRID_BLOCKS)
void main() {
    // Grid blocks (rotated views; the host checks the footprint): 2x2 output pixels per
    // invocation, columns 2c, 2c + 1 of rows 2r, 2r + 1 of this dispatch. Pixels past the edge
    // repeat the last column or row (the footprint holds) and skip the store.
    uint col0 = (gl_WorkGroupID.x * uint(LOCAL_SIZE) + gl_LocalInvocationIndex) * 2u;
    uint row0 = gl_WorkGroupID.y * 2u;
    uint idx[4];
    bool live[4];
    vec3 c[4];
    [[unroll]] for (uint s = 0u; s < 4u; ++s) {
        uint col = col0 + (s & 1u);
        uint row = row0 + (s >> 1u);
        live[s] = col < pc.grid_width && row < pc.grid_rows;
        col = min(col, pc.grid_width - 1u);
        row = min(row, pc.grid_rows - 1u);
        idx[s] = row * pc.grid_width + col;
        c[s] = vec3(grid_coord(col, row + pc.grid_base), 0.0);
    }
    vec4 v[4];
    sample_block(c, v);
    [[unroll]] for (uint s = 0u; s < 4u; ++s) {
        if (live[s]) {
            store_result(idx[s], v[s]);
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
            // (u, v), (lod, -) per sample.
            uv = points[2u * i];
            lodin = vec4(points[2u * i + 1u], 0.0, 0.0);
#elif defined(LOD)
            // (u, v), (du/dx, dv/dx), (du/dy, dv/dy) per sample.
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
            // A view's gradients are its steps per pixel.
            lodin = vec4(pc.grid_dx, pc.grid_dy);
        }
#ifdef LOD
        vec4 v = sample_lod(uv, lodin.x, lodin.xy, lodin.zw);
#else
        vec4 v = SAMPLE(uv);
#endif
        if (live) {
            store_result(i, v);
        }
    }
}
#endif
