#version 460
// The application-style pipeline's fragment stage: the interpolated uv through the driver's
// VkSampler into one RGBA8 attachment; no light, no mapping switch (raster_app.vert).

layout(set = 0, binding = 0) uniform texture2D tex;
layout(set = 0, binding = 1) uniform sampler smp;

layout(location = 0) in vec2 v_uv;
layout(location = 0) out vec4 o_color;

void main() {
    o_color = texture(sampler2D(tex, smp), v_uv);
}
