#version 460
// The rasterizer's resolve pass: one invocation per pixel. Reads the visibility key, recomputes
// the record's edge functions at the pixel centre (exact integers), turns them into affine or
// perspective-correct barycentrics (f32), interpolates uv, normal and object-space position,
// applies the mapping, samples the texture through the GLSL sampler (base level), or with
// SOLID_NOISE evaluates 3D noise (SOLID_VOLUME: samples a volume) at the scaled object-space
// position, and lights.
// The CPU twin is reference::raster::resolve; the error bound is INTERP_ULPS
// (src/params/raster.rs).
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_samplerless_texture_functions : require
#extension GL_EXT_control_flow_attributes : require

layout(local_size_x = 8, local_size_y = 8) in;

#ifdef SOLID_VOLUME
// A volume texture at the scaled object-space position (mapping 4): the 3D sampler.
#define DIMS 3
#else
#define DIMS 2
#endif
#define SAMPLER_TYPES_ONLY
#include "common/sampler.glsl"
#undef SAMPLER_TYPES_ONLY
#include "common/raster.glsl"

layout(set = 0, binding = 1, std430) readonly buffer Vis { uint64_t vis[]; };
#ifdef SOLID_VOLUME
layout(set = 0, binding = 2) uniform texture3D texels;
#else
layout(set = 0, binding = 2) uniform texture2D texels;
#endif
layout(set = 0, binding = 3, std430) readonly buffer SrgbTable { float srgb_table[]; };
layout(set = 0, binding = 4, std430) writeonly buffer Ids { uint ids[]; };
layout(set = 0, binding = 5, std430) writeonly buffer Depth { float depths[]; };
layout(set = 0, binding = 6, std430) writeonly buffer Uvs { vec2 uvs[]; };
layout(set = 0, binding = 7, std430) writeonly buffer Normals { vec4 normals[]; };
layout(set = 0, binding = 8, std430) writeonly buffer Colors { vec4 colors[]; };

#define SMP pc.smp
#ifdef SOLID_VOLUME
#define TEX_SIZE uvec3(textureSize(texels, 0))
#else
#define TEX_SIZE uvec3(pc.tex_w, pc.tex_h, 1u)
#endif
#ifdef FORMAT
#define TEX_FORMAT FORMAT
#else
#define TEX_FORMAT (pc.format)
#endif

vec4 texel_at(ivec3 i) {
#ifdef SOLID_VOLUME
    return texelFetch(texels, clamp(i, ivec3(0), ivec3(TEX_SIZE) - 1), 0);
#else
    return texelFetch(texels, clamp(i.xy, ivec2(0), ivec2(pc.tex_w, pc.tex_h) - 1), 0);
#endif
}

uvec4 fetch_unorm8(ivec3 i) {
    return uvec4(round(texel_at(i) * 255.0));
}

vec4 fetch_texel(ivec3 i) {
    if (uint(TEX_FORMAT) == FORMAT_RGBA8_SRGB) {
        uvec4 t = fetch_unorm8(i);
        return vec4(srgb_table[t.r], srgb_table[t.g], srgb_table[t.b],
                    unorm8_quotient(uvec4(t.a), 0u).x);
    }
    return texel_at(i);
}

#include "common/sampler.glsl"

#ifdef SOLID_NOISE
// Solid noise (mapping 4 with a noise texture): the kind KIND of common/noise.glsl at the scaled
// object-space position, one sample per invocation, then a two-colour ramp. The block mirrors
// SolidNoise (src/params/raster.rs): NoiseParams' fields, then the ramp.
layout(std140, set = 0, binding = 11) uniform SolidNoise {
    uint kind;
    uint base;
    uint dims;
    uint octaves;
    uint width;
    uint height;
    uint depth;
    uint count;
    vec4 origin;
    vec4 step;
    float gain;
    float lacunarity;
    float frequency;
    float amplitude;
    float cloud_lo;
    float cloud_hi;
    uint row_base;
    uint store_base;
    vec4 range; // x: the value at ramp 0, y: 1 / (the range's width)
    vec4 dark;  // the colour at ramp 0
    vec4 light; // the colour at ramp 1
} solid;
#define NOISE_PC solid
#define NOISE_DIMS 3
#define NOISE_HASH_BINDING 9
#define NOISE_PAIRS_BINDING 10
#define NOISE_GRADS_BINDING 10
#define SPI 1
#define FAST_OCTAVES 0
#define SLOW 1
#include "common/noise.glsl"

vec4 solid_colour(vec3 q) {
    vec3 p[1];
    p[0] = q;
    float v[1];
    noise_values(p, 1u, v);
    precise float t = (v[0] - solid.range.x) * solid.range.y;
    t = clamp(t, 0.0, 1.0);
    precise vec3 c = solid.dark.rgb + t * (solid.light.rgb - solid.dark.rgb);
    return vec4(c, 1.0);
}
#endif

const float PI = 3.14159265358979323846;
const float TWO_PI = 6.28318530717958647692;

// phi = atan2(y, x) wrapped into [0, 2pi); 0 at the axis (GLSL leaves atan(0, 0) undefined).
float wrapped_phi(vec2 p) {
    if (p.x == 0.0 && p.y == 0.0) return 0.0;
    float phi = atan(p.y, p.x);
    return phi < 0.0 ? phi + TWO_PI : phi;
}

vec2 map_uv(vec2 uv, vec3 p) {
    if (pc.mapping == 1u) {
        float rxy = length(p.xy);
        float lat = (p.z == 0.0 && rxy == 0.0) ? 0.0 : atan(p.z, rxy);
        return vec2(wrapped_phi(p.xy) * (1.0 / TWO_PI), 0.5 + lat * (1.0 / PI));
    }
    if (pc.mapping == 2u) return vec2(wrapped_phi(p.xy) * (1.0 / TWO_PI), (p.z + 1.0) * 0.5);
    if (pc.mapping == 3u) return (p.xy + 1.0) * 0.5;
    if (pc.mapping == 4u) return p.xy;
    return uv;
}

void main() {
    uint px = gl_GlobalInvocationID.x, py = gl_GlobalInvocationID.y;
    if (px >= pc.width || py >= pc.height) return;
    uint i = py * pc.width + px;
    uint64_t key = vis[i];
    float nan = uintBitsToFloat(0x7fc00000u);
    if (key == EMPTY) {
        ids[i] = 0u;
        depths[i] = 1.0;
        uvs[i] = vec2(nan);
        normals[i] = vec4(nan);
        colors[i] = pc.background;
        return;
    }
    uint r = min(uint(key & 0xffffffffUL), pc.tri_count - 1u);
    i64vec2 v0 = vertex(r, 0u), v1 = vertex(r, 1u), v2 = vertex(r, 2u);
    i64vec2 p = centre(int(px), int(py));
    i64vec3 e = i64vec3(edge_fn(v1, v2, p), edge_fn(v2, v0, p), edge_fn(v0, v1, p));
    vec3 b = vec3(e) / float(e.x + e.y + e.z);
    if (pc.interpolation == 0u) {
        vec3 w = b * vec3(tris[r].q[0], tris[r].q[1], tris[r].q[2]);
        b = w / (w.x + w.y + w.z);
    }
    vec2 uv = vec2(0.0);
    vec3 n = vec3(0.0), pos = vec3(0.0);
    [[unroll]] for (uint k = 0u; k < 3u; ++k) {
        uv += b[k] * vec2(tris[r].uv[2u * k], tris[r].uv[2u * k + 1u]);
        n += b[k] * vec3(tris[r].normal[3u * k], tris[r].normal[3u * k + 1u], tris[r].normal[3u * k + 2u]);
        pos += b[k] * vec3(tris[r].pos[3u * k], tris[r].pos[3u * k + 1u], tris[r].pos[3u * k + 2u]);
    }
    uv = map_uv(uv, pos) * pc.light_dir.w;
    float l2 = dot(n, n);
    n = l2 > 0.0 ? n * inversesqrt(l2) : vec3(0.0, 0.0, 1.0);
#ifdef SOLID_NOISE
    precise vec3 q = pos * pc.light_dir.w;
    vec4 c = solid_colour(q);
#elif defined(SOLID_VOLUME)
    precise vec3 q = pos * pc.light_dir.w;
    vec4 c = sample_texture(q);
#else
    vec4 c = sample_texture(vec3(uv, 0.0));
#endif
    if (pc.light != 0u) {
        c.rgb *= max(dot(n, pc.light_dir.xyz), 0.0);
    }
    ids[i] = tris[r].id + 1u;
    depths[i] = uintBitsToFloat(uint(key >> 32));
    uvs[i] = uv;
    normals[i] = vec4(n, 0.0);
    colors[i] = c;
}
