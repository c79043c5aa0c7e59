#version 460
// The GLSL 2D sampler: reads texels itself (texelFetch of raw words) and samples them either at a
// list of points or over a grid of output pixels (params: src/params/sample2d.rs). Specialised
// per mode by #defines (FILTER, WRAP_U, WRAP_V, CONVENTION, ORIGIN, SUBTEXEL_BITS, FORMAT,
// MODE, SPI); see shaders/common/sampler.glsl for the sampling itself.
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_samplerless_texture_functions : require

#ifndef SPI
// Samples per invocation: lavapipe pays a fixed cost per invocation, so each does several.
#define SPI 4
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
    uvec2 pad0;
    vec2 grid_origin;
    vec2 grid_dx;
    vec2 grid_dy;
    vec2 pad1;
} pc;

// The texture's bytes as raw words: R32_UINT for 4-byte formats (one texel a word, as stored),
// R32G32B32A32_UINT for rgba32f. An image, not a buffer: storage buffers stop at 128 MiB.
layout(set = 0, binding = 0) uniform utexture2D texels;
// sRGB code -> linear value, rounded to f32 (bound for every format; read only for sRGB).
layout(set = 0, binding = 1, std430) readonly buffer SrgbTable { float srgb_table[]; };
// Points mode: normalised (u, v) per sample.
layout(set = 0, binding = 2, std430) readonly buffer Points { vec2 points[]; };
// One linear RGBA result per sample.
layout(set = 0, binding = 3, std430) buffer Results { vec4 results[]; };

#define SMP pc.smp
#define TEX_SIZE uvec3(pc.size, 1u)
#ifdef FORMAT
#define TEX_FORMAT FORMAT
#else
#define TEX_FORMAT (pc.format)
#endif
#ifndef MODE
#define MODE (pc.mode)
#endif

uvec4 texel_words(ivec3 i) {
    // Indices arrive wrapped; clamping again keeps every read inside the image.
    return texelFetch(texels, clamp(i.xy, ivec2(0), ivec2(pc.size) - 1), 0);
}

vec4 fetch_texel(ivec3 i) {
    uvec4 words = texel_words(i);
    uint f = uint(TEX_FORMAT);
    if (f == FORMAT_RGBA8) {
        return unpackUnorm4x8(words.x);
    }
    if (f == FORMAT_RGBA8_SRGB) {
        uint t = words.x;
        return vec4(srgb_table[t & 255u], srgb_table[(t >> 8) & 255u],
                    srgb_table[(t >> 16) & 255u], unpackUnorm4x8(t).w);
    }
    if (f == FORMAT_R32F) {
        return vec4(uintBitsToFloat(words.x), 0.0, 0.0, 1.0);
    }
    return uintBitsToFloat(words);
}

uvec4 fetch_unorm8(ivec3 i) {
    uint t = texel_words(i).x;
    return uvec4(t & 255u, (t >> 8) & 255u, (t >> 16) & 255u, t >> 24);
}

#include "common/sampler.glsl"

// Sample i of this dispatch; pad0.x is the index of its first sample in the whole grid (large
// outputs are split into dispatches whose results fit one storage buffer).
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
        results[i] = sample_texture(vec3(sample_coord(i), 0.0));
    }
}
