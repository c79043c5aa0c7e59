#version 460
// The rasterizer's resolve pass: one invocation per pixel. Reads the visibility key, recomputes
// the record's edge functions at the pixel centre (exact integers), turns them into affine or
// perspective-correct barycentrics (f32), interpolates uv, normal and object-space position,
// applies the mapping, samples the texture through the GLSL sampler (base level), or with
// SOLID_NOISE evaluates 3D noise (SOLID_VOLUME: samples a volume) at the scaled object-space
// position, and lights. With LOD: the sampled coordinate's screen-space gradients from the
// barycentrics' analytic derivatives (below), and the chain sampled at them (common/lod.glsl).
// The CPU twin is reference::raster::resolve; the error bound is INTERP_ULPS
// (src/params/raster.rs). With COLOR_ONLY defined (ops::raster::Outputs::Color) only the
// colour is written, and the normal read only for the light. With BUMP (common/bump.glsl) a
// height or normal map perturbs the normal, which is what the normal output holds. With
// VERTEX_COLOR the sample is multiplied by the interpolated vertex colour (glTF COLOR_0).
// With COLOR_RGBA8 as well (ops::raster::Outputs::Rgba8) the colour is stored as one packed
// word of 8-bit codes, write_png's (src/texture.rs) exactly, and uncovered pixels are left as
// they are: the host filled the buffer with the background's word (one store per pixel, not
// four, each a loop over the lanes on lavapipe), so only the spans some record's box touches
// run (lavapipe runs every instruction of a vector of lanes even when none is covered). With
// BINNED as well (ops::raster::Route) there is no visibility pass: main below walks the host's
// bins of 8x8 tiles, makes each pixel's key in registers and resolves it.
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_samplerless_texture_functions : require
#extension GL_EXT_control_flow_attributes : require

// Rows of 64: each workgroup reads and writes 64 consecutive pixels of the buffers (one page
// where an 8x8 block touches eight); the packed frame's, 64 / SPAN spans of SPAN pixels.
layout(local_size_x = 64) in;

#ifdef SOLID_VOLUME
// A volume texture at the scaled object-space position (mapping 4): the 3D sampler.
#define DIMS 3
#else
#define DIMS 2
#endif
#define SAMPLER_TYPES_ONLY
#include "common/sampler.glsl"
#undef SAMPLER_TYPES_ONLY
#define RASTER_EDGES
#define TRI_PAIRS
#include "common/raster.glsl"

layout(set = 0, binding = 4, std430) writeonly buffer Ids { uint ids[]; };
layout(set = 0, binding = 5, std430) writeonly buffer Depth { float depths[]; };
#if INT64
// The vec2 and vec4 outputs as 64-bit words (their bits, low word first): half the stores, each
// a loop over the SIMD lanes on lavapipe, as the records' loads (common/raster.glsl).
layout(set = 0, binding = 6, std430) writeonly buffer Uvs { uint64_t uvs[]; };
layout(set = 0, binding = 7, std430) writeonly buffer Normals { uint64_t normals[]; };
#ifndef COLOR_RGBA8
layout(set = 0, binding = 8, std430) writeonly buffer Colors { uint64_t colors[]; };
#endif

void store_uv(uint i, vec2 v) {
    uvs[i] = packUint2x32(floatBitsToUint(v));
}

void store_vec4(uint i, vec4 v, bool normal) {
    uint64_t lo = packUint2x32(floatBitsToUint(v.xy)), hi = packUint2x32(floatBitsToUint(v.zw));
    if (normal) {
        normals[2u * i] = lo;
        normals[2u * i + 1u] = hi;
    }
#ifndef COLOR_RGBA8
    else {
        colors[2u * i] = lo;
        colors[2u * i + 1u] = hi;
    }
#endif
}
#else
layout(set = 0, binding = 6, std430) writeonly buffer Uvs { vec2 uvs[]; };
layout(set = 0, binding = 7, std430) writeonly buffer Normals { vec4 normals[]; };
#ifndef COLOR_RGBA8
layout(set = 0, binding = 8, std430) writeonly buffer Colors { vec4 colors[]; };
#endif

void store_uv(uint i, vec2 v) {
    uvs[i] = v;
}

void store_vec4(uint i, vec4 v, bool normal) {
    if (normal) {
        normals[i] = v;
    }
#ifndef COLOR_RGBA8
    else {
        colors[i] = v;
    }
#endif
}
#endif
#ifdef COLOR_RGBA8
layout(set = 0, binding = 8, std430) writeonly buffer Colors { uint colors8[]; };

// write_png's codes, round(clamp(v, 0, 1) * 255) in f64 with ties away from zero and NaN as 0,
// exactly in f32 (an f32 product rounds, and can land on a tie from either side): v splits
// into h, its 12 leading bits, and l = v - h, so A = 255 h and B = 255 l are exact (20 bits
// each) and v * 255 = A + B; f = A + 0.5 is exact wherever a tie is near (A >= 0.25: 21 bits),
// and the code is floor(f) plus one where B reaches the next integer: B >= floor(f) + 1 - f,
// an exact difference (Sterbenz). `precise`: no reassociation of any step.
uvec4 unorm8(vec4 c) {
    precise vec4 v = clamp(c, 0.0, 1.0);
    precise vec4 h = uintBitsToFloat(floatBitsToUint(v) & 0xfffff000u);
    precise vec4 l = v - h;
    precise vec4 a = h * 255.0;
    precise vec4 b = l * 255.0;
    precise vec4 f = a + 0.5;
    precise vec4 t = floor(f);
    precise vec4 d = (t + 1.0) - f;
    uvec4 code = uvec4(t) + uvec4(greaterThanEqual(b, d));
    return mix(code, uvec4(0u), isnan(c));
}

// The four codes, red in the low byte (write_png's byte order read as a little-endian word).
uint pack_rgba8(vec4 c) {
    uvec4 k = unorm8(c);
    return k.r | (k.g << 8) | (k.b << 16) | (k.a << 24);
}
#endif
#if defined(LOD) && !defined(COLOR_ONLY)
// (du/dx, dv/dx, du/dy, dv/dy) of the sampled coordinate, NaN where nothing is covered.
layout(set = 0, binding = 12, std430) writeonly buffer Grads { vec4 grads[]; };
#endif

// The interpolation: a constant where the host defines it, as MAPPING and LIGHT
// (common/raster_shade.glsl).
#ifndef INTERPOLATION
#define INTERPOLATION (pc.interpolation)
#endif

#include "common/raster_shade.glsl"

// Pixel i = (px, py) of the frame from its visibility key's words (record, depth bits; every
// bit set where no fragment landed): the outputs the defines ask for.
void resolve_pixel(uint i, uint px, uint py, uvec2 words) {
    float nan = uintBitsToFloat(0x7fc00000u);
    // Every bit set: no fragment.
    if (all(equal(words, uvec2(0xffffffffu)))) {
#ifndef COLOR_ONLY
        ids[i] = 0u;
        depths[i] = 1.0;
        store_uv(i, vec2(nan));
        store_vec4(i, vec4(nan), true);
#endif
#if defined(LOD) && !defined(COLOR_ONLY)
        grads[i] = vec4(nan);
#endif
#ifndef COLOR_RGBA8
        store_vec4(i, pc.background, false);
#endif
        return;
    }
    uint r = min(words.x, pc.tri_count - 1u);
    // The texels the pixel needs, each fetched once, one cache line (ops::raster::TEXEL_WORDS):
    // the vertices (texel 0, texel 1's xy), q (texel 1's zw, texel 2's x), uv (texel 2's yzw,
    // texel 3's xyz).
    uvec4 t0 = tri_texel(r, 0u), t1 = tri_texel(r, 1u);
    FIX2 v0 = FIX2(ivec2(t0.xy)), v1 = FIX2(ivec2(t0.zw)), v2 = FIX2(ivec2(t1.xy));
    FIX2 p = centre(int(px), int(py));
    EDGE e0 = edge_fn(v1, v2, p), e1 = edge_fn(v2, v0, p), e2 = edge_fn(v0, v1, p);
#if INT64
    EDGE sum = e0 + e1 + e2;
#else
    EDGE sum = w64_add(w64_add(e0, e1), e2);
#endif
    float area = edge_float(sum);
    vec3 q = vec3(1.0);
    vec2 t[3];
    uvec4 t2 = uvec4(0u), t3 = uvec4(0u);
    if (uint(INTERPOLATION) == 0u || uint(MAPPING) == 0u) {
        t2 = tri_texel(r, 2u);
    }
    if (uint(MAPPING) == 0u) {
        t3 = tri_texel(r, 3u);
    }
    if (uint(INTERPOLATION) == 0u) {
        q = uintBitsToFloat(uvec3(t1.zw, t2.x));
    }
    if (uint(MAPPING) == 0u) {
        t[0] = uintBitsToFloat(t2.yz);
        t[1] = uintBitsToFloat(uvec2(t2.w, t3.x));
        t[2] = uintBitsToFloat(t3.yz);
    }
    vec3 tp[3];
    if (uint(MAPPING) != 0u) {
        tri_pos(r, tp);
    }
    vec3 b = vec3(edge_float(e0), edge_float(e1), edge_float(e2)) / area;
#ifdef LOD
    // d(b_i)/dx, d(b_i)/dy per pixel of the screen-space barycentrics b_i = e_i / area: edge
    // i's coefficients (exact integers) times ONE (a pixel in fixed point) over the area.
    vec3 dbx = (vec3(float(v1.y - v2.y), float(v2.y - v0.y), float(v0.y - v1.y)) * 256.0) / area;
    vec3 dby = (vec3(float(v2.x - v1.x), float(v0.x - v2.x), float(v1.x - v0.x)) * 256.0) / area;
    if (uint(INTERPOLATION) == 0u) {
        // B_i = q_i b_i / s, s = sum q_j b_j: dB_i = (q_i db_i - B_i ds) / s.
        vec3 w = b * q;
        float s = w.x + w.y + w.z;
        vec3 bp = w / s;
        vec3 qx = q * dbx, qy = q * dby;
        float sx = qx.x + qx.y + qx.z, sy = qy.x + qy.y + qy.z;
        dbx = (qx - bp * sx) / s;
        dby = (qy - bp * sy) / s;
    }
#endif
    if (uint(INTERPOLATION) == 0u) {
        vec3 w = b * q;
        b = w / (w.x + w.y + w.z);
    }
    // Only what is used is read from the record: the uv mapping reads the texture coordinates,
    // the others the position; the normal is read for the light and the normal output (the
    // sums are the same expressions in the same order either way).
    vec2 uv = vec2(0.0);
    vec3 n = vec3(0.0), pos = vec3(0.0);
    if (uint(MAPPING) == 0u) {
        [[unroll]] for (uint k = 0u; k < 3u; ++k) {
            uv += b[k] * t[k];
        }
    } else {
        [[unroll]] for (uint k = 0u; k < 3u; ++k) {
            pos += b[k] * tp[k];
        }
    }
#ifdef COLOR_ONLY
    if (uint(LIGHT) != 0u)
#endif
    {
        vec3 tn[3];
        tri_normal(r, tn);
        [[unroll]] for (uint k = 0u; k < 3u; ++k) {
            n += b[k] * tn[k];
        }
    }
#ifdef BUMP
    // The tangent interpolated like the normal; the record's sign.
    bump_tangent = vec4(0.0);
    [[unroll]] for (uint k = 0u; k < 3u; ++k) {
        bump_tangent.xyz += b[k] * tangents[3u * r + k].xyz;
    }
    bump_tangent.w = tangents[3u * r].w;
#endif
#ifdef VERTEX_COLOR
    // c0 + b1 (c1 - c0) + b2 (c2 - c0): equal corners give exactly c0 (a white COLOR_0 is 1.0).
    {
        vec4 c0 = vertex_colors[3u * r];
        precise vec4 vc = c0 + b[1] * (vertex_colors[3u * r + 1u] - c0)
            + b[2] * (vertex_colors[3u * r + 2u] - c0);
        vertex_color = vc;
    }
#endif
#ifdef LOD
    // The attributes' gradients by the same weights' derivatives, through the mapping, times
    // the uv scale.
    vec4 duv = vec4(0.0);
    vec3 dpx = vec3(0.0), dpy = vec3(0.0);
    if (uint(MAPPING) == 0u) {
        [[unroll]] for (uint k = 0u; k < 3u; ++k) {
            duv += vec4(dbx[k] * t[k], dby[k] * t[k]);
        }
    } else {
        [[unroll]] for (uint k = 0u; k < 3u; ++k) {
            dpx += dbx[k] * tp[k];
            dpy += dby[k] * tp[k];
        }
    }
    lod_grad = map_grad(duv, pos, dpx, dpy) * pc.light_dir.w;
#ifndef COLOR_ONLY
    grads[i] = lod_grad;
#endif
#endif
    vec4 c = shade(uv, n, pos);
#ifndef COLOR_ONLY
    ids[i] = tri_id(r) + 1u;
    depths[i] = uintBitsToFloat(words.y);
    store_uv(i, uv);
    store_vec4(i, vec4(n, 0.0), true);
#endif
#ifdef COLOR_RGBA8
    colors8[i] = pack_rgba8(c);
#else
    store_vec4(i, c, false);
#endif
}

#ifdef BINNED
// The binned frame (ops::raster::bin_tiles, the packed frame where the device has shaderInt64):
// visibility and resolve in one pass, one SIMD vector of 8 lanes an 8x8 tile, each lane a
// column of it. The vector walks the records whose boxes touch its tile (the host's bins), so a
// record is fetched once for 64 pixels; each lane keeps its 8 keys in registers (the minimum,
// as the visibility pass's atomicMin makes it: the same keys, reference::raster::visibility),
// then resolves them row by row. No key goes through memory, no atomic runs.
#if !INT64
#error "BINNED needs shaderInt64: the two-pass frame runs without it"
#endif
// Per dispatched tile (tile y << 16 | tile x, its first entry in `bins`); the tile after the
// last holds the end. Padding tiles (BIN_NONE) have no entries.
layout(set = 0, binding = 19, std430) readonly buffer Tiles { uvec2 tiles[]; };
layout(set = 0, binding = 20, std430) readonly buffer Bins { uint bins[]; };
#define BIN_NONE 0xffffffffu
#define BIN_TILE 8

// Record r at column px of the tile's rows ty..ty + 7: each covered centre's key, kept where it
// is the least (the visibility pass's coverage, depth and key, pixel by pixel: raster.comp's
// cover and fragment).
void cover_column(uint r, int px, int ty, inout uint64_t keys[BIN_TILE]) {
    uvec4 t0 = tri_texel(r, 0u), t1 = tri_texel(r, 1u);
    vec3 zp = uintBitsToFloat(tri_texel(r, 5u).xyz);
    FIX2 v0 = FIX2(ivec2(t0.xy)), v1 = FIX2(ivec2(t0.zw)), v2 = FIX2(ivec2(t1.xy));
    // The top-left rule as raster.comp's: E + bias > 0, bias 1 on a top or left edge.
    i64vec3 bias = i64vec3(top_left(v1, v2) ? 1l : 0l, top_left(v2, v0) ? 1l : 0l,
                           top_left(v0, v1) ? 1l : 0l);
    FIX2 p = centre(px, ty);
    i64vec3 e = i64vec3(edge_fn(v1, v2, p), edge_fn(v2, v0, p), edge_fn(v0, v1, p)) + bias;
    i64vec3 step_y = int64_t(ONE) * i64vec3(v2.x - v1.x, v0.x - v2.x, v1.x - v0.x);
    // fragment_depth's steps: (z0 + zx dx) + zy dy, the first sum the same at every row.
    precise float dx = float(px * ONE + ONE / 2 - int(v0.x));
    precise float zrow = zp.x + zp.y * dx;
    [[unroll]] for (int k = 0; k < BIN_TILE; ++k) {
        precise float dy = float((ty + k) * ONE + ONE / 2 - int(v0.y));
        precise float zr = zrow + zp.z * dy;
        float z = zr > 0.0 ? min(zr, 1.0) : 0.0;
        bool hit = e.x > 0l && e.y > 0l && e.z > 0l && z < 1.0;
        uint64_t key = (uint64_t(floatBitsToUint(z)) << 32) | uint64_t(r);
        keys[k] = hit ? min(keys[k], key) : keys[k];
        e += step_y;
    }
}

void main() {
    uint group = gl_WorkGroupID.y * gl_NumWorkGroups.x + gl_WorkGroupID.x;
    uint t = group * (64u / BIN_TILE) + gl_LocalInvocationID.x / BIN_TILE;
    uvec2 tile = tiles[t];
    uint first = tile.y, end = tiles[t + 1u].y;
    int px = int(tile.x & 0xffffu) * BIN_TILE + int(gl_LocalInvocationID.x % BIN_TILE);
    int ty = int(tile.x >> 16) * BIN_TILE;
    uint64_t keys[BIN_TILE];
    [[unroll]] for (int k = 0; k < BIN_TILE; ++k) keys[k] = ~0UL;
    // At most MAX_BIN entries (the host's bound, below lavapipe's 65535 iterations of a loop).
    for (uint j = first; j < end; ++j) {
        cover_column(min(bins[j], pc.tri_count - 1u), px, ty, keys);
    }
    [[unroll]] for (int k = 0; k < BIN_TILE; ++k) {
        int py = ty + k;
        if (tile.x != BIN_NONE && uint(px) < pc.width && uint(py) < pc.height) {
            uvec2 words = uvec2(uint(keys[k] & 0xffffffffUL), uint(keys[k] >> 32));
            resolve_pixel(uint(py) * pc.width + uint(px), uint(px), uint(py), words);
        }
    }
}
#else
// The key (depth bits << 32 | record); without shaderInt64 its two words, record first. With
// CLEAR_KEYS (the packed frame, whose keys are not read back) each key read is cleared (every
// bit set) for the next frame, so only its preparation fills the buffer
// (ops::raster::Prepared::prepare_fills).
#ifdef CLEAR_KEYS
#define VIS_ACCESS
#else
#define VIS_ACCESS readonly
#endif
#if INT64
layout(set = 0, binding = 1, std430) VIS_ACCESS buffer Vis { uint64_t vis[]; };
#else
layout(set = 0, binding = 1, std430) VIS_ACCESS buffer Vis { uvec2 vis[]; };
#endif
#ifdef COLOR_RGBA8
// The SPAN-pixel spans any record's box touches (y << 16 | x / SPAN), 64 / SPAN a workgroup;
// the grid's extra entries are SPAN_NONE (ops::raster::resolve_spans).
layout(set = 0, binding = 18, std430) readonly buffer Spans { uint spans[]; };
#define SPAN_NONE 0xffffffffu
#endif

void main() {
#ifdef COLOR_RGBA8
    // 64 / SPAN spans a workgroup, one a vector of SPAN lanes.
    uint group = gl_WorkGroupID.y * gl_NumWorkGroups.x + gl_WorkGroupID.x;
    uint span = spans[group * (64u / SPAN) + gl_LocalInvocationID.x / SPAN];
    if (span == SPAN_NONE) return;
    uint px = (span & 0xffffu) * SPAN + gl_LocalInvocationID.x % SPAN, py = span >> 16;
#else
    uint px = gl_GlobalInvocationID.x, py = gl_GlobalInvocationID.y;
#endif
    if (px >= pc.width || py >= pc.height) return;
    uint i = py * pc.width + px;
#if INT64
    uint64_t key = vis[i];
    uvec2 words = uvec2(uint(key & 0xffffffffUL), uint(key >> 32));
#ifdef CLEAR_KEYS
    vis[i] = ~0UL;
#endif
#else
    uvec2 words = vis[i];
#ifdef CLEAR_KEYS
    vis[i] = uvec2(~0u);
#endif
#endif
    resolve_pixel(i, px, py, words);
}
#endif
