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

#ifdef TRI_PAIRS
// The records as pairs of words (TRI_PAIRS, the compute passes): with shaderInt64 one 64-bit
// load per pair, since lavapipe loads a per-invocation address lane by lane, one loop of the
// SIMD lanes per component, so halving the components read halves the loops; the same bits as
// Tri's fields (tri_* below name them by word).
#include "common/int64.glsl"
#if INT64
#extension GL_ARB_gpu_shader_int64 : require
layout(set = 0, binding = 0, std430) readonly buffer Tris { uint64_t tri_words[]; };

// Words 2k, 2k + 1 of record r.
uvec2 tri_pair(uint r, uint k) {
    return unpackUint2x32(tri_words[21u * r + k]);
}
#else
layout(set = 0, binding = 0, std430) readonly buffer Tris { uint tri_words[]; };

uvec2 tri_pair(uint r, uint k) {
    return uvec2(tri_words[42u * r + 2u * k], tri_words[42u * r + 2u * k + 1u]);
}
#endif

// bbox (words 6-9).
ivec4 tri_bbox(uint r) {
    return ivec4(tri_pair(r, 3u), tri_pair(r, 4u));
}

// zplane (words 10-12).
vec3 tri_zplane(uint r) {
    return uintBitsToFloat(uvec3(tri_pair(r, 5u), tri_pair(r, 6u).x));
}

// q (words 14-16).
vec3 tri_q(uvec2 p7, uvec2 p8) {
    return uintBitsToFloat(uvec3(p7, p8.x));
}

// uv (words 17-22) from pair 8 and pairs 9-11.
void tri_uv(uint r, uvec2 p8, out vec2 t[3]) {
    uvec2 p9 = tri_pair(r, 9u), p10 = tri_pair(r, 10u), p11 = tri_pair(r, 11u);
    t[0] = uintBitsToFloat(uvec2(p8.y, p9.x));
    t[1] = uintBitsToFloat(uvec2(p9.y, p10.x));
    t[2] = uintBitsToFloat(uvec2(p10.y, p11.x));
}

// normal (words 23-31).
void tri_normal(uint r, out vec3 n[3]) {
    uvec2 a = tri_pair(r, 11u), b = tri_pair(r, 12u), c = tri_pair(r, 13u);
    uvec2 d = tri_pair(r, 14u), e = tri_pair(r, 15u);
    n[0] = uintBitsToFloat(uvec3(a.y, b));
    n[1] = uintBitsToFloat(uvec3(c, d.x));
    n[2] = uintBitsToFloat(uvec3(d.y, e));
}

// pos (words 32-40).
void tri_pos(uint r, out vec3 p[3]) {
    uvec2 a = tri_pair(r, 16u), b = tri_pair(r, 17u), c = tri_pair(r, 18u);
    uvec2 d = tri_pair(r, 19u), e = tri_pair(r, 20u);
    p[0] = uintBitsToFloat(uvec3(a, b.x));
    p[1] = uintBitsToFloat(uvec3(b.y, c));
    p[2] = uintBitsToFloat(uvec3(d, e.x));
}

// id (word 13).
uint tri_id(uint r) {
    return tri_pair(r, 6u).y;
}
#else
layout(set = 0, binding = 0, std430) readonly buffer Tris { Tri tris[]; };
#endif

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
#ifdef TRI_PAIRS
    return FIX2(ivec2(tri_pair(r, i)));
#else
    return FIX2(tris[r].v[2u * i], tris[r].v[2u * i + 1u]);
#endif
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
