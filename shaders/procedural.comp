// Procedural textures: checkerboard and the lat/long uv grid, integer arithmetic only, so the
// CPU reference (src/reference/procedural.rs) agrees bit for bit. One invocation per texel.
#version 460
#extension GL_GOOGLE_include_directive : require

// The workgroup's side, from the device's limits (DeviceInfo::local_side_2d): 16, or 8 where 256
// invocations exceed maxComputeWorkGroupInvocations. One texel an invocation: no result changes.
#ifndef LOCAL_SIDE_2D
#define LOCAL_SIDE_2D 16
#endif
layout(local_size_x = LOCAL_SIDE_2D, local_size_y = LOCAL_SIDE_2D, local_size_z = 1) in;

// Mirrors ProceduralParams (src/params/procedural.rs).
layout(push_constant) uniform Params {
    uint width;
    uint height;
    uint kind;
    uint cells_x;
    uint cells_y;
    uint line_px;
    uint row_base; // first row of this dispatch (rows split over dispatches)
    uint pad1;
    uint color_a;
    uint color_b;
    uint color_line;
    uint color_accent;
} p;

// Packed RGBA8 texels, row 0 first (the top row of the image file).
layout(set = 0, binding = 0) buffer Out { uint texels[]; } out_texels;

// Index k (0..=n) of the line covering texel i, or -1. Line k sits at position k*size/n and
// covers the `lp` texels ending at it: i*n <= k*size < (i+lp)*n. The window is at most `size`
// long (validated on the host), so it holds at most one multiple of `size`: the largest one.
int line_at(uint i, uint n, uint size, uint lp) {
    uint span = n * lp;
    uint a = i * n + span - 1u;
    return (a % size) < span ? int(a / size) : -1;
}

// Per-channel integer blend a*(d-t)/d + b*t/d, exact.
uint grade(uint a, uint b, uint t, uint d) {
    if (d == 0u) return a;
    uint r = 0u;
    for (uint c = 0u; c < 32u; c += 8u) {
        uint ca = (a >> c) & 255u;
        uint cb = (b >> c) & 255u;
        r |= ((ca * (d - t) + cb * t) / d) << c;
    }
    return r;
}

void main() {
    uint x = gl_GlobalInvocationID.x;
    uint y = gl_GlobalInvocationID.y + p.row_base;
    if (x >= p.width || y >= p.height) return;
    uint color;
    if (p.kind == 0u) {
        uint cx = x * p.cells_x / p.width;
        uint cy = y * p.cells_y / p.height;
        color = ((cx + cy) & 1u) == 0u ? p.color_a : p.color_b;
    } else {
        color = grade(p.color_a, p.color_b, y, p.height - 1u);
        int meridian = line_at(x, p.cells_x, p.width, p.line_px);
        int parallel = line_at(y, p.cells_y, p.height, p.line_px);
        if (meridian >= 0 || parallel >= 0) color = p.color_line;
        bool prime = meridian >= 0 && uint(meridian) * 2u == p.cells_x;
        bool equator = parallel >= 0 && uint(parallel) * 2u == p.cells_y;
        if (prime || equator) color = p.color_accent;
    }
    // Each dispatch stores its own rows from the start of its buffer (sized to them).
    uint i = gl_GlobalInvocationID.y * p.width + x;
    if (i < uint(out_texels.texels.length())) out_texels.texels[i] = color;
}
