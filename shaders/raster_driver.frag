#version 460
// The rasterizer's driver oracle, fragment stage: the driver's interpolated uv, normal and
// object-space position shaded exactly as shaders/raster_resolve.comp shades its own
// (common/raster_shade.glsl: mapping, the project's GLSL sampler, Lambert), so that what differs
// from the compute path is the driver's coverage, depth and interpolation alone. Writes the
// colour, the id k+1, the sampled uv and the unit normal; the depth is the driver's. With
// VK_SAMPLER defined: the colour alone, sampled through a VkSampler (the benchmark's lean
// pipeline).
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_samplerless_texture_functions : require
#extension GL_EXT_control_flow_attributes : require

#define DIMS 2
#define SAMPLER_TYPES_ONLY
#include "common/sampler.glsl"
#undef SAMPLER_TYPES_ONLY
#include "common/raster.glsl"
#include "common/raster_shade.glsl"

layout(location = 0) in vec2 v_uv;
layout(location = 1) in vec3 v_normal;
layout(location = 2) in vec3 v_pos;
layout(location = 3) flat in uint v_id;

layout(location = 0) out vec4 o_color;
#ifdef VK_SAMPLER
// The driver's own sampler instead of the project's (the benchmark's lean pipeline: one RGBA8
// colour attachment and the depth, what an application would draw).
layout(set = 0, binding = 4) uniform sampler vk_sampler;

void main() {
    vec2 uv = map_uv(v_uv, v_pos) * pc.light_dir.w;
    o_color = lit(texture(sampler2D(texels, vk_sampler), uv), unit_normal(v_normal));
}
#else
layout(location = 1) out uint o_id;
layout(location = 2) out vec2 o_uv;
layout(location = 3) out vec4 o_normal;

void main() {
    vec2 uv = v_uv;
    vec3 n = v_normal;
    o_color = shade(uv, n, v_pos);
    o_id = v_id;
    o_uv = uv;
    o_normal = vec4(n, 0.0);
}
#endif
