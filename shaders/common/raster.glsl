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
// The records as RGBA32UI texels (TRI_PAIRS, the compute passes; ops::raster::record_texels:
// 12 a record in rows of 16384): lavapipe fetches a texel's 16 bytes for each lane at once,
// where a storage buffer's per-invocation load loops over the SIMD lanes for every component.
// A storage image, not a sampled one: lavapipe's texelFetch of an integer sampled image
// gathers from the image's level tables lane by lane at every fetch, imageLoad does not
// (measured on the culled 131k sphere's binned frame, alternating in one process: 11.1-12.8
// ms against 14.7-17.7; unorm and float sampled images measure no slower than storage ones).
// The same bits as Tri's fields in the order of ops::raster::TEXEL_WORDS: what the resolve
// reads first (vertices, q, uv, id) in texels 0-3, the box in texel 4, the depth plane and the
// edges in 5, the normals and positions in 6-10; in two planes, every record's texels 0-3 (one
// 64-byte line each, neighbours adjacent), then every record's texels 4-11.
layout(set = 0, binding = 17, rgba32ui) readonly uniform uimage2D tri_texels;

// Words 4j..4j + 3 of record r (j a constant at every call, so the choice of plane folds).
uvec4 tri_texel(uint r, uint j) {
    uint t = j < 4u ? 4u * r + j : 4u * pc.tri_count + 8u * r + (j - 4u);
    return imageLoad(tri_texels, ivec2(t & 16383u, t >> 14));
}

// normal (texel 6, texel 7, texel 8's x).
void tri_normal(uint r, out vec3 n[3]) {
    uvec4 a = tri_texel(r, 6u), b = tri_texel(r, 7u), c = tri_texel(r, 8u);
    n[0] = uintBitsToFloat(a.xyz);
    n[1] = uintBitsToFloat(uvec3(a.w, b.xy));
    n[2] = uintBitsToFloat(uvec3(b.zw, c.x));
}

// pos (texel 8's yzw, texel 9, texel 10's xy).
void tri_pos(uint r, out vec3 p[3]) {
    uvec4 a = tri_texel(r, 8u), b = tri_texel(r, 9u), c = tri_texel(r, 10u);
    p[0] = uintBitsToFloat(a.yzw);
    p[1] = uintBitsToFloat(b.xyz);
    p[2] = uintBitsToFloat(uvec3(b.w, c.xy));
}

// id (texel 3's w).
uint tri_id(uint r) {
    return tri_texel(r, 3u).w;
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

// Pixel centre (px + 0.5, py + 0.5) in fixed point.
FIX2 centre(int px, int py) {
    return FIX2(px, py) * FIX2(ONE) + FIX2(ONE / 2);
}

// The depth at a covered centre of column px from the record's plane zp in precise f32 steps
// (dy computed once per row, ax the first vertex's x), clamped to [0, 1]; false at the far
// plane: depth 1.0 fails the depth test, as the driver's LESS against its 1.0 clear
// (RasterTri::drawn_depth).
bool fragment_depth(int px, int ax, float dy, vec3 zp, out float z) {
    float z0 = zp.x, zx = zp.y, zy = zp.z;
    // Below 2^24: exact in int, and the same float as the 64-bit difference.
    precise float dx = float(px * ONE + ONE / 2 - ax);
    precise float zr = (z0 + zx * dx) + zy * dy;
    // Also maps NaN and -0.0 to +0.0, so the key's bits order as depths do.
    z = zr > 0.0 ? min(zr, 1.0) : 0.0;
    return z < 1.0;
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
