// Shared by shaders/raster_resolve.comp and shaders/raster_driver.frag: the texture's bindings,
// the texel fetch the project's sampler (common/sampler.glsl) reads through, the mappings and
// the shading of one pixel from its interpolated attributes. Include after common/raster.glsl,
// with DIMS (2, or 3 with SOLID_VOLUME) and the SAMPLER_TYPES_ONLY pass of common/sampler.glsl
// done. SOLID_NOISE (3D noise) and SOLID_VOLUME (a volume) are the solid mapping's textures,
// compute only: the driver oracle refuses the solid mapping. LOD (the defines of
// LodParams::defines, gradients as the source) samples a 2D chain through common/lod.glsl at
// the gradients `lod_grad` the resolve pass computes analytically (compute only: the oracle
// refuses LOD modes). VERTEX_COLOR (compute only) multiplies the sample by the pixel's vertex
// colour.

// The mapping and the light: the push constants', or constants where the including shader
// defines MAPPING and LIGHT (the compute resolve: ops::raster::resolve_defines), so the
// branches of the modes not drawn vanish at compile time (position mappings stay run-time).
#ifndef MAPPING
#define MAPPING (pc.mapping)
#endif
#ifndef LIGHT
#define LIGHT (pc.light)
#endif

#ifdef SOLID_VOLUME
layout(set = 0, binding = 2) uniform texture3D texels;
#else
layout(set = 0, binding = 2) uniform texture2D texels;
#endif
layout(set = 0, binding = 3, std430) readonly buffer SrgbTable { float srgb_table[]; };

#define SMP pc.smp
#ifdef LOD
// The level being sampled (set_level sets them) and the pixel's gradients
// (du/dx, dv/dx, du/dy, dv/dy) of the sampled coordinate.
uvec2 lvl_size;
int lvl;
vec4 lod_grad;
#define TEX_SIZE uvec3(lvl_size, 1u)
#elif defined(SOLID_VOLUME)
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
#ifdef LOD
    return texelFetch(texels, clamp(i.xy, ivec2(0), ivec2(lvl_size) - 1), lvl);
#elif defined(SOLID_VOLUME)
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

#ifdef LOD
#define LOD_BASE_SIZE uvec2(pc.tex_w, pc.tex_h)
#include "common/lod.glsl"
#endif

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
    if (uint(MAPPING) == 1u) {
        float rxy = length(p.xy);
        float lat = (p.z == 0.0 && rxy == 0.0) ? 0.0 : atan(p.z, rxy);
        return vec2(wrapped_phi(p.xy) * (1.0 / TWO_PI), 0.5 + lat * (1.0 / PI));
    }
    if (uint(MAPPING) == 2u) return vec2(wrapped_phi(p.xy) * (1.0 / TWO_PI), (p.z + 1.0) * 0.5);
    if (uint(MAPPING) == 3u) return (p.xy + 1.0) * 0.5;
    if (uint(MAPPING) == 4u) return p.xy;
    return uv;
}

#ifdef LOD
// The mapping's screen-space gradients (du/dx, dv/dx, du/dy, dv/dy), before the uv scale, by
// the chain rule from the interpolated uv's gradients `duv` (mapping uv) or the position `p`
// and its gradients `dpx`, `dpy`. phi = atan2(y, x) has the continuous derivative
// (x dy - y dx) / (x^2 + y^2), so phi's seam needs nothing; the latitude atan2(z, r) has
// (r dz - z dr) / (r^2 + z^2) with dr = (x dx + y dy) / r. On the axis (r = 0) the angular
// terms are 0. The reference's map_grad is the same formula in f64.
vec2 phi_grad(vec3 p, vec3 d, float r2) {
    return vec2(r2 > 0.0 ? (p.x * d.y - p.y * d.x) / (TWO_PI * r2) : 0.0, 0.0);
}

vec2 map_grad1(vec2 duv, vec3 p, vec3 d) {
    if (uint(MAPPING) == 0u) return duv;
    if (uint(MAPPING) == 3u) return d.xy * 0.5;
    float r2 = p.x * p.x + p.y * p.y;
    vec2 g = phi_grad(p, d, r2);
    if (uint(MAPPING) == 2u) return vec2(g.x, d.z * 0.5);
    float rxy = sqrt(r2);
    float dr = rxy > 0.0 ? (p.x * d.x + p.y * d.y) / rxy : 0.0;
    float rr = r2 + p.z * p.z;
    g.y = rr > 0.0 ? (rxy * d.z - p.z * dr) / (PI * rr) : 0.0;
    return g;
}

vec4 map_grad(vec4 duv, vec3 p, vec3 dpx, vec3 dpy) {
    return vec4(map_grad1(duv.xy, p, dpx), map_grad1(duv.zw, p, dpy));
}
#endif

// The unit normal (+z where the interpolated one vanishes).
vec3 unit_normal(vec3 n) {
    float l2 = dot(n, n);
    return l2 > 0.0 ? n * inversesqrt(l2) : vec3(0.0, 0.0, 1.0);
}

#ifdef BUMP
// Bump and normal maps perturb the shading normal (compute only: the oracle refuses them).
#include "common/bump.glsl"
#endif

#ifdef VERTEX_COLOR
// glTF COLOR_0 (compute only: the oracle refuses it), three per record in the records' vertex
// order (src/params/vertex_color.rs); the resolve pass sets vertex_color before shade().
layout(set = 0, binding = 16, std430) readonly buffer VertexColors { vec4 vertex_colors[]; };
vec4 vertex_color;
#endif

// The Lambert factor of unit normal n applied to colour c (none without light).
vec4 lit(vec4 c, vec3 n) {
    if (uint(LIGHT) != 0u) {
        c.rgb *= max(dot(n, pc.light_dir.xyz), 0.0);
    }
    return c;
}

// The pixel's colour from its interpolated uv, normal and object-space position: the mapping
// and the uv scale (uv becomes the sampled coordinate), the unit normal, the sample through the
// project's sampler and the Lambert factor.
vec4 shade(inout vec2 uv, inout vec3 n, vec3 pos) {
    uv = map_uv(uv, pos) * pc.light_dir.w;
    n = unit_normal(n);
#ifdef BUMP
    n = bump_normal(n, uv);
#endif
#ifdef SOLID_NOISE
    precise vec3 q = pos * pc.light_dir.w;
    vec4 c = solid_colour(q);
#elif defined(SOLID_VOLUME)
    precise vec3 q = pos * pc.light_dir.w;
    vec4 c = sample_texture(q);
#elif defined(LOD)
    vec4 c = sample_lod(uv, 0.0, lod_grad.xy, lod_grad.zw);
#else
    vec4 c = sample_texture(vec3(uv, 0.0));
#endif
#ifdef VERTEX_COLOR
    // The sample times the vertex colour, then lit (the reference's order); times exactly 1.0
    // (a white COLOR_0) is the identity.
    precise vec4 cv = c * vertex_color;
    c = cv;
#endif
    return lit(c, n);
}
