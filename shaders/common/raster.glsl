// Shared by shaders/raster.comp and shaders/raster_resolve.comp: the push constants (mirror of
// RasterParams, src/params/raster.rs), the triangle records (RasterTri) and their integer edge
// functions (with RASTER_EDGES defined: the passes that test coverage). Include after
// common/sampler.glsl's SAMPLER_TYPES_ONLY pass.

layout(push_constant, std430) uniform Params {
    SamplerDesc smp;
    uint width;
    uint height;
    uint tri_count;
    uint mapping;
    uint interpolation;
    uint light;
    uint format;
    uint work_count;
    uint tex_w;
    uint tex_h;
    uint wire_color;
    uint wire;
    vec4 background;
    vec4 light_dir;
} pc;

// One record after the host's setup: snapped vertices (1/256 pixel, y down, positive area),
// the inclusive pixel bounding box, the depth plane, the mesh triangle, 1/w and attributes.
// Bit e of edges: edge v[e] -> v[e + 1] is an edge of the mesh triangle (the wireframe's).
// Scalars only, so std430 packs it exactly as the Rust struct (42 words).
struct Tri {
    int v[6];
    int bbox[4];
    float zplane[3];
    uint id;
    float q[3];
    float uv[6];
    float normal[9];
    float pos[9];
    uint edges;
};

layout(set = 0, binding = 0, std430) readonly buffer Tris { Tri tris[]; };

// One pixel in fixed point (1/256 pixel).
const int ONE = 256;

#ifdef RASTER_EDGES
#include "common/int64.glsl"
#if INT64
#extension GL_ARB_gpu_shader_int64 : require
#define FIX2 i64vec2
#define EDGE int64_t
#else
// Positions, pixel centres and their differences stay below 2^24 in magnitude
// (params::raster::MAX_SIZE), so they are exact in int; only the edge functions' products
// (|E| < 2^50) need 64 bits: common/int64.glsl's words.
#define FIX2 ivec2
#define EDGE uvec2
#endif

// E(p) of edge a -> b: (bx - ax)(py - ay) - (by - ay)(px - ax), exact in 64 bits (|E| < 2^50).
EDGE edge_fn(FIX2 a, FIX2 b, FIX2 p) {
#if INT64
    return (b.x - a.x) * (p.y - a.y) - (b.y - a.y) * (p.x - a.x);
#else
    return w64_sub(w64_imul(b.x - a.x, p.y - a.y), w64_imul(b.y - a.y, p.x - a.x));
#endif
}

// Top edge (dy = 0, dx > 0: interior below, y down) or left edge (dy < 0).
bool top_left(FIX2 a, FIX2 b) {
    return (b.y == a.y && b.x > a.x) || b.y < a.y;
}

FIX2 vertex(uint r, uint i) {
    return FIX2(tris[r].v[2u * i], tris[r].v[2u * i + 1u]);
}

// Pixel centre (px + 0.5, py + 0.5) in fixed point.
FIX2 centre(int px, int py) {
    return FIX2(px, py) * FIX2(ONE) + FIX2(ONE / 2);
}

// E as a float: one rounding, as float(int64_t).
float edge_float(EDGE e) {
#if INT64
    return float(e);
#else
    return w64_to_float(e);
#endif
}
#endif
