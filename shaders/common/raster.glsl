// Shared by shaders/raster.comp and shaders/raster_resolve.comp: the push constants (mirror of
// RasterParams, src/params/raster.rs), the triangle records (RasterTri) and their integer edge
// functions. Include after common/sampler.glsl's SAMPLER_TYPES_ONLY pass.
#extension GL_ARB_gpu_shader_int64 : require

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

const int64_t ONE = 256l;
const uint64_t EMPTY = 0xffffffffffffffffUL;

// E(p) of edge a -> b: (bx - ax)(py - ay) - (by - ay)(px - ax), exact in 64 bits (|E| < 2^50).
int64_t edge_fn(i64vec2 a, i64vec2 b, i64vec2 p) {
    return (b.x - a.x) * (p.y - a.y) - (b.y - a.y) * (p.x - a.x);
}

// Top edge (dy = 0, dx > 0: interior below, y down) or left edge (dy < 0).
bool top_left(i64vec2 a, i64vec2 b) {
    return (b.y == a.y && b.x > a.x) || b.y < a.y;
}

i64vec2 vertex(uint r, uint i) {
    return i64vec2(tris[r].v[2u * i], tris[r].v[2u * i + 1u]);
}

// Pixel centre (px + 0.5, py + 0.5) in fixed point.
i64vec2 centre(int px, int py) {
    return i64vec2(int64_t(px) * ONE + ONE / 2l, int64_t(py) * ONE + ONE / 2l);
}
