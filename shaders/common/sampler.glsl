// The GLSL sampler for 2D textures and volumes: texel-space position, wrap, weights and the
// filter sum, reading texels through functions the including shader provides. The arithmetic
// is the one documented in src/params/sampler.rs: f32 and integers only (no fp64), positions and
// weights in correctly rounded f32 steps marked `precise` that the CPU reference mirrors, so
// the integer path is bit exact; filtering in f32 otherwise.
//
// Included twice: first with SAMPLER_TYPES_ONLY defined (the SamplerDesc struct and constants,
// for the push-constant block), then without, after the push-constant block (the functions).
// The including shader defines, before the second #include:
//   DIMS                      2 or 3
//   SMP                       an expression of type SamplerDesc (the push-constant member)
//   TEX_SIZE                  a uvec3 expression, the texture size (z = 1 in 2D)
//   TEX_FORMAT                format code (src/texture.rs), a define for specialisation
//   vec4  fetch_texel(ivec3)  linear RGBA of an in-range texel
//   uvec4 fetch_unorm8(ivec3) 8-bit codes of an in-range texel (unorm8 formats)
// FILTER, WRAP_U, WRAP_V, WRAP_W, CONVENTION, ORIGIN, SUBTEXEL_BITS may be #defined to
// specialise; any left undefined is read from SMP at run time.

#ifndef SAMPLER_GLSL_TYPES
#define SAMPLER_GLSL_TYPES
// Mirror of SamplerParams (src/params/sampler.rs), 48 bytes.
struct SamplerDesc {
    vec4 border;
    uint filter_mode;
    uint convention;
    uint origin;
    uint subtexel_bits;
    uvec4 wrap;
};

#define FILTER_NEAREST 0u
#define FILTER_LINEAR 1u
#define FILTER_HERMITE 2u
#define FILTER_BICUBIC 3u
#define WRAP_REPEAT 0u
#define WRAP_MIRRORED_REPEAT 1u
#define WRAP_CLAMP_TO_EDGE 2u
#define WRAP_CLAMP_TO_BORDER 3u
#define WRAP_MIRROR_CLAMP_TO_EDGE 4u
#define FORMAT_RGBA8 0u
#define FORMAT_RGBA8_SRGB 1u
#define FORMAT_R32F 2u
#define FORMAT_RGBA32F 3u
#define FORMAT_R8 4u

// acc / (255 * 2^shift) correctly rounded to f32, per channel (acc <= 255 * 2^24, shift <= 24),
// from integers alone: acc is normalised to A = acc << sh in [2^31, 2^32); below 255 * 2^24,
// A / 255 lies in [2^23, 2^24), where f32 has integer steps, so its rounding is
// M = (A + 127) / 255 (an integer division by a constant; never a tie: 2A is even, 255 times
// an odd number is not); from 255 * 2^24 up (A even there) the steps are 2, and A / 2 takes its
// place. M converts exactly, and the power-of-two scale is exact. For the unorm8 integer path
// and the sRGB alpha (t / 255).
vec4 unorm8_quotient(uvec4 acc, uint shift) {
    // 31 - the top bit's index (31 for acc = 0, which gives 0), through the signed findMSB.
    uvec4 sh = uvec4(30 - findMSB(ivec4(acc >> 1u)));
    uvec4 a = acc << sh;
    uvec4 hb = uvec4(greaterThanEqual(a, uvec4(4278190080u)));
    uvec4 m = ((a >> hb) + 127u) / 255u;
    ivec4 e = 127 + ivec4(hb) - ivec4(sh) - int(shift);
    precise vec4 v = vec4(m) * uintBitsToFloat(uvec4(e) << 23);
    return v;
}
#endif

#if !defined(SAMPLER_TYPES_ONLY) && !defined(SAMPLER_GLSL_FUNCTIONS)
#define SAMPLER_GLSL_FUNCTIONS

#ifndef FILTER
#define FILTER (SMP.filter_mode)
#endif
#ifndef WRAP_U
#define WRAP_U (SMP.wrap.x)
#endif
#ifndef WRAP_V
#define WRAP_V (SMP.wrap.y)
#endif
#ifndef WRAP_W
#define WRAP_W (SMP.wrap.z)
#endif
#ifndef CONVENTION
#define CONVENTION (SMP.convention)
#endif
#ifndef ORIGIN
#define ORIGIN (SMP.origin)
#endif
#ifndef SUBTEXEL_BITS
#define SUBTEXEL_BITS (SMP.subtexel_bits)
#endif

#define TAPS (uint(FILTER) == FILTER_NEAREST ? 1 : (uint(FILTER) == FILTER_BICUBIC ? 4 : 2))
// Loop bounds are compile-time constants whenever FILTER is defined, so the loops unroll: a
// texel fetch inside a loop that does not is a masked fetch, lavapipe's slow path.
#define TAPS_Z (DIMS == 3 ? TAPS : 1)
#define IS_UNORM8 (uint(TEX_FORMAT) == FORMAT_RGBA8 || uint(TEX_FORMAT) == FORMAT_R8)
// Integer accumulation: unorm8 texels with nearest or fixed-point weights.
#define INTEGER_PATH (IS_UNORM8 && (uint(FILTER) == FILTER_NEAREST || uint(SUBTEXEL_BITS) > 0u))

// No fp64 anywhere: positions, wrapping and weights are f32 and integer arithmetic whose every
// rounded step is a correctly rounded f32 add, sub or mul (Vulkan: round to nearest even),
// marked `precise` so that none is contracted into a fused multiply-add, and mirrored step by
// step in src/reference/sampler.rs. No division and no transcendental function (not correctly
// rounded in Vulkan) takes part.

// The grid tiles and blocks compare unwrapped first taps as ints: the host uses them only where
// every texel-space position is below TILE_POSITION_LIMIT (src/params/sampler.rs, 2^22) in
// magnitude; period counts are clamped so that converting them to int stays defined.
const float TILE_PERIODS = 4194304.0;
// Above any first tap: no finite sample yet (grid blocks and tiles).
const int FIRST_NONE = 0x7fffffff;

// The taps of one axis: wrapped indices (-1: the border), float and fixed-point weights.
struct Taps {
    ivec4 idx;
    vec4 w;
    ivec4 k;
    // The first tap's index before wrapping, K * n + j (grid blocks and tiles only).
    int first;
    // The same index with the period count K reduced to what the wrap mode reads of it
    // (period_offset): the input of wrap_taps.
    int base;
};

// i mod period for i in [-2 period, 5 period), without a division (an integer division is a
// scalar loop on lavapipe).
int reduce_period(int i, int period) {
    i += i < 0 ? period : 0;
    i += i < 0 ? period : 0;
    [[unroll]] for (int k = 0; k < 4; ++k) {
        i -= i >= period ? period : 0;
    }
    return i;
}

// What wrap mode `mode` reads of the period count K (an integral float), as a whole number of
// periods: repeat nothing; mirrored repeat its parity (exact in f32 at any magnitude: above 2^24
// every float is even); the clamps K clamped to +-16: every tap (indices K n - 2 .. K n + n + 7)
// of a position 16 or more periods out clamps, or reads the border, as there.
int period_offset(float K, uint mode) {
    if (mode == WRAP_REPEAT) {
        return 0;
    }
    if (mode == WRAP_MIRRORED_REPEAT) {
        precise float half_k = floor(K * 0.5);
        precise float parity = K - 2.0 * half_k;
        return int(parity);
    }
    return int(clamp(K, -16.0, 16.0));
}

// The wrapped indices of `count` consecutive taps base..base+count-1 on n texels; -1 is the
// border. `base` is a first tap with its period count reduced (Taps.base: in [-2, 2n] for
// the periodic modes, so one reduce_period serves; the taps after it step in integers).
ivec4 wrap_taps(int base, int count, uint n, uint mode) {
    int ni = int(n);
    ivec4 r = ivec4(-1);
    if (mode == WRAP_REPEAT || mode == WRAP_MIRRORED_REPEAT) {
        bool mirrored = mode == WRAP_MIRRORED_REPEAT;
        int period = mirrored ? 2 * ni : ni;
        int ti = reduce_period(base, period);
        for (int k = 0; k < 4; ++k) {
            if (k < count) {
                // Mirrored: (n - 1) - mirror(t - n), i.e. t below n, 2n - 1 - t above.
                r[k] = mirrored && ti >= ni ? 2 * ni - 1 - ti : ti;
                ti = ti + 1 == period ? 0 : ti + 1;
            }
        }
        return r;
    }
    for (int k = 0; k < 4; ++k) {
        if (k < count) {
            int i = base + k;
            if (mode == WRAP_CLAMP_TO_EDGE) {
                r[k] = clamp(i, 0, ni - 1);
            } else if (mode == WRAP_CLAMP_TO_BORDER) {
                r[k] = (i < 0 || i >= ni) ? -1 : i;
            } else {
                // Mirror clamp to edge: clamp(mirror(i), 0, n - 1).
                int m = i >= 0 ? i : -(1 + i);
                r[k] = clamp(m, 0, ni - 1);
            }
        }
    }
    return r;
}

// 2^e, exactly (e in [-126, 127]): multiplying by it is exact, where a division by a power of
// two is only 2.5 ulps in Vulkan.
float exp2_exact(int e) {
    return uintBitsToFloat(uint(127 + e) << 23);
}

// Rounds weight w to `bits` fraction bits, half up, as an integer numerator. w * 2^bits is
// exact, and adding 0.5 never rounds across an integer, so this is floor(w 2^bits + 1/2).
int fixed_weight(float w, uint bits) {
    precise float scaled = w * exp2_exact(int(bits)) + 0.5;
    return int(floor(scaled));
}

// The taps of one axis at normalised coordinate s (finite), in f32 and integers (the
// arithmetic of src/params/sampler.rs): s splits exactly into its integer part and fraction f;
// the position is K * n + r with K = floor(s) (-floor(s) flipped) and r = f * n (n - f * n
// flipped) rounded once in f32, so r keeps its precision at any |s|.
Taps axis_taps(float s, uint n, uint wrap, bool flip) {
    Taps t;
    t.w = vec4(0.0);
    t.k = ivec4(0);
    float nf = float(n);
    float fs = floor(s);
    precise float f = s - fs;
    precise float r0 = f * nf;
    precise float r = flip ? nf - r0 : r0;
    float K = flip ? -fs : fs;
    int offset = period_offset(K, wrap) * int(n);
    int whole = int(clamp(K, -TILE_PERIODS, TILE_PERIODS)) * int(n);
    uint bits = uint(SUBTEXEL_BITS);
    int one = 1 << bits;
    if (uint(FILTER) == FILTER_NEAREST) {
        int j = int(floor(r));
        t.first = whole + j;
        t.base = offset + j;
        t.idx = wrap_taps(t.base, 1, n, wrap);
        t.w.x = 1.0;
        t.k.x = 1;
        return t;
    }
    precise float p = uint(CONVENTION) == 1u ? r : r - 0.5;
    float i0 = floor(p);
    precise float a = p - i0;
    int j = int(i0);
    if (uint(FILTER) == FILTER_BICUBIC) {
        precise float w0 = ((-0.5 * a + 1.0) * a - 0.5) * a;
        precise float w2 = ((-1.5 * a + 2.0) * a + 0.5) * a;
        precise float w3 = (0.5 * a - 0.5) * a * a;
        precise float w1 = 1.0 - w0 - w2 - w3;
        t.first = whole + j - 1;
        t.base = offset + j - 1;
        t.idx = wrap_taps(t.base, 4, n, wrap);
        if (bits > 0u) {
            int k0 = fixed_weight(w0, bits);
            int k2 = fixed_weight(w2, bits);
            int k3 = fixed_weight(w3, bits);
            t.k = ivec4(k0, one - k0 - k2 - k3, k2, k3);
            // Exact: integers times a power of two.
            t.w = vec4(t.k) * exp2_exact(-int(bits));
        } else {
            t.w = vec4(w0, w1, w2, w3);
        }
        return t;
    }
    precise float w1 = uint(FILTER) == FILTER_HERMITE ? a * a * (3.0 - 2.0 * a) : a;
    precise float w0 = 1.0 - w1;
    t.first = whole + j;
    t.base = offset + j;
    t.idx = wrap_taps(t.base, 2, n, wrap);
    if (bits > 0u) {
        int k1 = fixed_weight(w1, bits);
        t.k.xy = ivec2(one - k1, k1);
        t.w.xy = vec2(t.k.xy) * exp2_exact(-int(bits));
    } else {
        t.w.xy = vec2(w0, w1);
    }
    return t;
}

// The border colour as a texel of the format reads: missing channels replaced (g = b = 0,
// a = 1), unorm8 formats quantised to their 8 bits.
uvec4 border_unorm8() {
    uvec4 q = uvec4(round(clamp(SMP.border, 0.0, 1.0) * 255.0));
    return uint(TEX_FORMAT) == FORMAT_R8 ? uvec4(q.x, 0u, 0u, 255u) : q;
}

vec4 border_texel() {
    if (IS_UNORM8) {
        return vec4(border_unorm8()) / 255.0;
    }
    if (uint(TEX_FORMAT) == FORMAT_R32F) {
        return vec4(SMP.border.x, 0.0, 0.0, 1.0);
    }
    return SMP.border;
}

// Every tap fetches (at index 0 for a border tap) and selects: fetches under a divergent
// branch take lavapipe's slow path, an unconditional one does not.
vec4 tap_texel(int x, int y, int z, vec4 border) {
    vec4 t = fetch_texel(ivec3(max(x, 0), max(y, 0), max(z, 0)));
    return (x < 0 || y < 0 || z < 0) ? border : t;
}

uvec4 tap_unorm8(int x, int y, int z, uvec4 border) {
    uvec4 t = fetch_unorm8(ivec3(max(x, 0), max(y, 0), max(z, 0)));
    return (x < 0 || y < 0 || z < 0) ? border : t;
}

// The filter sums, one text for every path (the grid blocks' included) so that each compiles
// to the same arithmetic: TEXEL is the tap (kx, ky, kz)'s texel.
// Exact integer sums: at most 255 * 2^(DIMS*8) (2D bicubic 1.6 times that, signed), below 2^31
// in 2D and 2^32 in 3D. Signed only in 2D bicubic, where TAPS_Z = 1 and k = 1: the bit
// pattern carries.
#define SUM_INTEGER(ACC, TX, TY, TZ, TEXEL)                                            \
    ACC = uvec4(0u);                                                                 \
    for (int kz = 0; kz < TAPS_Z; ++kz) {                                            \
        ivec4 plane = ivec4(0);                                                      \
        for (int ky = 0; ky < TAPS; ++ky) {                                          \
            ivec4 row = ivec4(0);                                                    \
            for (int kx = 0; kx < TAPS; ++kx) {                                      \
                row += TX.k[kx] * ivec4(TEXEL);                                      \
            }                                                                        \
            plane += TY.k[ky] * row;                                                 \
        }                                                                            \
        ACC += uint(TZ.k[kz]) * uvec4(plane);                                        \
    }
// f32 filtering; contraction to fused multiply-adds only lowers the error, which
// f32_sum_error (src/reference/sampler.rs) bounds for separate roundings. The weights and texels
// are the same on every path (tiles and blocks included), and so is the order of the sums.
#define SUM_F32(ACC, TX, TY, TZ, TEXEL)                                                \
    ACC = vec4(0.0);                                                                 \
    for (int kz = 0; kz < TAPS_Z; ++kz) {                                            \
        vec4 plane = vec4(0.0);                                                      \
        for (int ky = 0; ky < TAPS; ++ky) {                                          \
            vec4 row = vec4(0.0);                                                    \
            for (int kx = 0; kx < TAPS; ++kx) {                                      \
                row += TX.w[kx] * TEXEL;                                             \
            }                                                                        \
            plane += TY.w[ky] * row;                                                 \
        }                                                                            \
        ACC += TZ.w[kz] * plane;                                                     \
    }

// The sampled value of an integer sum: acc / (255 * 2^(bits * dims)), correctly rounded
// (unorm8_quotient). 2D sums are signed (bicubic's negative lobes, |acc| < 2^31): the
// magnitude is rounded, the sign restored exactly.
vec4 integer_value(uvec4 acc) {
    uint bits = uint(SUBTEXEL_BITS) * uint(FILTER != FILTER_NEAREST);
    uint shift = bits * uint(DIMS == 3 ? 3 : 2);
    if (DIMS == 3) {
        return unorm8_quotient(acc, shift);
    }
    ivec4 sacc = ivec4(acc);
    vec4 m = unorm8_quotient(uvec4(abs(sacc)), shift);
    return mix(m, -m, lessThan(sacc, ivec4(0)));
}

// The z taps of a 2D texture: one tap, index 0, weight 1.
Taps flat_taps() {
    Taps t;
    t.idx = ivec4(0, -1, -1, -1);
    t.w = vec4(1.0, 0.0, 0.0, 0.0);
    t.k = ivec4(1, 0, 0, 0);
    t.first = 0;
    t.base = 0;
    return t;
}

bool non_finite(vec3 c) {
    bool bad = any(isnan(c.xy)) || any(isinf(c.xy));
    if (DIMS == 3) bad = bad || isnan(c.z) || isinf(c.z);
    return bad;
}

vec4 sample_finite(vec3 c);

// Samples at normalised coordinate c (2D: c.z unused). Non-finite coordinates return
// transparent black; they are sampled at 0 first, so no branch diverges around the fetches.
vec4 sample_texture(vec3 c) {
    bool bad = non_finite(c);
    vec4 v = sample_finite(bad ? vec3(0.0) : c);
    return bad ? vec4(0.0) : v;
}

vec4 sample_finite(vec3 c) {
    uvec3 n = TEX_SIZE;
    Taps tx = axis_taps(c.x, n.x, uint(WRAP_U), false);
    Taps ty = axis_taps(c.y, n.y, uint(WRAP_V), uint(ORIGIN) == 1u);
    Taps tz = flat_taps();
    if (DIMS == 3) {
        tz = axis_taps(c.z, n.z, uint(WRAP_W), false);
    }
    if (INTEGER_PATH) {
        uvec4 b = border_unorm8();
        uvec4 acc;
        SUM_INTEGER(acc, tx, ty, tz, tap_unorm8(tx.idx[kx], ty.idx[ky], tz.idx[kz], b));
        return integer_value(acc);
    }
    vec4 border = border_texel();
    vec4 acc;
    SUM_F32(acc, tx, ty, tz, tap_texel(tx.idx[kx], ty.idx[ky], tz.idx[kz], border));
    return acc;
}

#ifdef GRID_BLOCKS
// Grid blocks (rotated 2D views): 4 samples (2x2) every pair of which lies within one texel
// per axis (the host checks it), so each sample's first tap is the block's lowest or one more.
// The block fetches its 3x3 texels once, each index wrapped once, and gives each sample its
// 2x2 by selects. Positions, weights and sums are sample_finite's, so the results are
// identical. 2D, filters with 2 taps per axis only (linear, hermite).
#define BLOCK_N 4

// The footprint, border taps already replaced (unorm8 codes as exact floats on the integer
// path).
struct Footprint {
    vec4 t[3][3];
};

// Entry k (0 or 1, a constant) of a sample's taps at offset o (0 or 1) in a footprint axis.
#define PICK(o, k, a, b, c) ((k) == 0 ? ((o) == 0 ? (a) : (b)) : ((o) == 0 ? (b) : (c)))

// One sample of the block: its taps and the footprint's lowest first taps m.
vec4 block_sample(Taps tx, Taps ty, ivec2 m, Footprint f) {
    int ox = clamp(tx.first - m.x, 0, 1);
    int oy = clamp(ty.first - m.y, 0, 1);
    Taps tz = flat_taps();
    // Selects on values (an index computed at run time would put the arrays in memory);
    // t[kz][ky][kx] as the filter sums read it, kz = 0.
    vec4 t[1][2][2];
    [[unroll]] for (int ky = 0; ky < 2; ++ky) {
        vec4 r[3];
        [[unroll]] for (int x = 0; x < 3; ++x) {
            r[x] = PICK(oy, ky, f.t[0][x], f.t[1][x], f.t[2][x]);
        }
        [[unroll]] for (int kx = 0; kx < 2; ++kx) {
            t[0][ky][kx] = PICK(ox, kx, r[0], r[1], r[2]);
        }
    }
    if (INTEGER_PATH) {
        uvec4 acc;
        SUM_INTEGER(acc, tx, ty, tz, uvec4(t[kz][ky][kx]));
        return integer_value(acc);
    }
    vec4 acc;
    SUM_F32(acc, tx, ty, tz, t[kz][ky][kx]);
    return acc;
}

// The block's footprint: the lowest first taps m (over finite samples; mb, the same taps with
// their period counts reduced) and the texels.
Footprint block_footprint(inout ivec2 m, ivec2 mb) {
    uvec3 n = TEX_SIZE;
    bool none = m.x == FIRST_NONE;
    m = none ? ivec2(0) : m;
    mb = none ? ivec2(0) : mb;
    ivec4 ix = wrap_taps(mb.x, 3, n.x, uint(WRAP_U));
    ivec4 iy = wrap_taps(mb.y, 3, n.y, uint(WRAP_V));
    vec4 border = INTEGER_PATH ? vec4(border_unorm8()) : border_texel();
    Footprint f;
    [[unroll]] for (int y = 0; y < 3; ++y) {
        [[unroll]] for (int x = 0; x < 3; ++x) {
            ivec3 i = ivec3(ix[x], iy[y], 0);
            ivec3 at = max(i, ivec3(0));
            vec4 t = INTEGER_PATH ? vec4(fetch_unorm8(at)) : fetch_texel(at);
            f.t[y][x] = any(lessThan(i, ivec3(0))) ? border : t;
        }
    }
    return f;
}

// Samples the block at normalised coordinates c into v.
void sample_block(vec3 c[BLOCK_N], out vec4 v[BLOCK_N]) {
    uvec3 n = TEX_SIZE;
    Taps tx[BLOCK_N];
    Taps ty[BLOCK_N];
    bool bad[BLOCK_N];
    ivec2 m = ivec2(FIRST_NONE);
    ivec2 mb = ivec2(0);
    [[unroll]] for (int s = 0; s < BLOCK_N; ++s) {
        bad[s] = non_finite(c[s]);
        vec3 cs = bad[s] ? vec3(0.0) : c[s];
        tx[s] = axis_taps(cs.x, n.x, uint(WRAP_U), false);
        ty[s] = axis_taps(cs.y, n.y, uint(WRAP_V), uint(ORIGIN) == 1u);
        // The lowest first taps, and their reduced form for wrapping the footprint.
        bvec2 lower = bvec2(!bad[s] && tx[s].first < m.x, !bad[s] && ty[s].first < m.y);
        m = mix(m, ivec2(tx[s].first, ty[s].first), lower);
        mb = mix(mb, ivec2(tx[s].base, ty[s].base), lower);
    }
    Footprint f = block_footprint(m, mb);
    [[unroll]] for (int s = 0; s < BLOCK_N; ++s) {
        vec4 r = block_sample(tx[s], ty[s], m, f);
        v[s] = bad[s] ? vec4(0.0) : r;
    }
}
#endif

#ifdef GRID_TILES
// Grid tiles, for axis-aligned grids (u from the column alone, v from the row, w from the
// slice): TILE_X x TILE_Y samples (one slice in 3D) share their taps per axis and one
// footprint of FOOT_X x FOOT_Y (x FOOT_Z) texels, each fetched and wrapped once. The host
// proves that a tile's first taps along an axis take at most FOOT - TAPS + 1 values, so each
// sample's taps lie in the footprint. Positions, weights and the order of every sum are
// sample_finite's: results are identical.
#define OFFS_X (FOOT_X - TAPS + 1)
#define OFFS_Y (FOOT_Y - TAPS + 1)
#define FOOT_Z TAPS_Z
#define TILE_N (TILE_X * TILE_Y)
// Whether any axis may read the border (a constant where the wraps are specialised).
#define HAS_BORDER (uint(WRAP_U) == WRAP_CLAMP_TO_BORDER || uint(WRAP_V) == WRAP_CLAMP_TO_BORDER \
    || (DIMS == 3 && uint(WRAP_W) == WRAP_CLAMP_TO_BORDER))
#define FOOT_MAX 8
// Dense sums: each output sums every footprint texel of its axis, weight 0 off its taps, in
// place of selecting its taps (vector selects cost more than the extra multiply-adds). Exact
// for finite texels, so unorm8 formats only: a zero-weighted product is +-0, which leaves every
// partial sum as it was (sums that start at +0 never reach -0), fused or not, and the taps'
// products are added in the same order. Float formats may hold infinities (0 * inf is NaN).
#ifndef TILE_DENSE
#define TILE_DENSE (IS_UNORM8)
#endif
// Per tile column (row), how many footprint texels from the start its taps can reach (the
// host proves it: src/gpu/ops/tiles.rs, GridAxis::reach); the dense sums skip the rest, whose
// weights are 0.
#ifdef REACH_X
const int reach_x[TILE_X] = int[](REACH_X);
#define TILE_REACH_X(c) reach_x[c]
#else
#define TILE_REACH_X(c) FOOT_X
#endif
#ifdef REACH_Y
const int reach_y[TILE_Y] = int[](REACH_Y);
#define TILE_REACH_Y(r) reach_y[r]
#else
#define TILE_REACH_Y(r) FOOT_Y
#endif

// Wrapped indices of the footprint taps base..base+count-1 (count <= 8; base reduced as
// Taps.base). The periodic modes start the second four from base reduced, plus 4: within
// reduce_period's range.
void wrap_run(int base, int count, uint n, uint mode, out int r[FOOT_MAX]) {
    ivec4 a = wrap_taps(base, min(count, 4), n, mode);
    int period = mode == WRAP_MIRRORED_REPEAT ? 2 * int(n) : int(n);
    bool periodic = mode == WRAP_REPEAT || mode == WRAP_MIRRORED_REPEAT;
    int next = periodic ? reduce_period(base, period) + 4 : base + 4;
    ivec4 b = wrap_taps(next, max(count - 4, 0), n, mode);
    [[unroll]] for (int k = 0; k < 4; ++k) {
        r[k] = a[k];
        r[k + 4] = b[k];
    }
}

// Footprint texel x's weights for a sample whose taps start at footprint offset o (0 off its
// taps): the dense sums' (TILE_DENSE).
void dense_weight(Taps t, int o, int x, out float w, out int k) {
    w = 0.0;
    k = 0;
    [[unroll]] for (int j = 0; j < TAPS; ++j) {
        bool on = x - o == j;
        w = on ? t.w[j] : w;
        k = on ? t.k[j] : k;
    }
}

// The taps of one tile axis at coordinate s (non-finite: sampled at 0, flagged).
Taps tile_axis(float s, uint n, uint wrap, bool flip, inout bool bad) {
    bool b = isnan(s) || isinf(s);
    bad = bad || b;
    return axis_taps(b ? 0.0 : s, n, wrap, flip);
}

// Samples a tile: u[c] is column c's coordinate, v[r] row r's, w the slice's (3D); res[r *
// TILE_X + c] the result.
void sample_tile(float u[TILE_X], float v[TILE_Y], float w, out vec4 res[TILE_N]) {
    uvec3 n = TEX_SIZE;
    Taps tx[TILE_X];
    Taps ty[TILE_Y];
    bool bad_x[TILE_X];
    bool bad_y[TILE_Y];
    bool bad_z = false;
    // The lowest first taps over finite samples, and their reduced form (bx, by) for wrapping
    // the footprint.
    int mx = FIRST_NONE;
    int my = FIRST_NONE;
    int bx = 0;
    int by = 0;
    [[unroll]] for (int c = 0; c < TILE_X; ++c) {
        bad_x[c] = false;
        tx[c] = tile_axis(u[c], n.x, uint(WRAP_U), false, bad_x[c]);
        bool lower = !bad_x[c] && tx[c].first < mx;
        mx = lower ? tx[c].first : mx;
        bx = lower ? tx[c].base : bx;
    }
    [[unroll]] for (int r = 0; r < TILE_Y; ++r) {
        bad_y[r] = false;
        ty[r] = tile_axis(v[r], n.y, uint(WRAP_V), uint(ORIGIN) == 1u, bad_y[r]);
        bool lower = !bad_y[r] && ty[r].first < my;
        my = lower ? ty[r].first : my;
        by = lower ? ty[r].base : by;
    }
    Taps tz = flat_taps();
    if (DIMS == 3) {
        tz = tile_axis(w, n.z, uint(WRAP_W), false, bad_z);
    }
    // An axis with no finite value: all its samples are non-finite; any footprint serves.
    bx = mx == FIRST_NONE ? 0 : bx;
    by = my == FIRST_NONE ? 0 : by;
    mx = mx == FIRST_NONE ? 0 : mx;
    my = my == FIRST_NONE ? 0 : my;
    int ox[TILE_X];
    int oy[TILE_Y];
    [[unroll]] for (int c = 0; c < TILE_X; ++c) {
        ox[c] = clamp(tx[c].first - mx, 0, OFFS_X - 1);
    }
    [[unroll]] for (int r = 0; r < TILE_Y; ++r) {
        oy[r] = clamp(ty[r].first - my, 0, OFFS_Y - 1);
    }
    // Dense weights (TILE_DENSE): footprint texel x's weight in column c, 0 off its taps.
    float wx_d[TILE_X][FOOT_X];
    int kx_d[TILE_X][FOOT_X];
    float wy_d[TILE_Y][FOOT_Y];
    int ky_d[TILE_Y][FOOT_Y];
    [[unroll]] for (int c = 0; c < TILE_X; ++c) {
        [[unroll]] for (int x = 0; x < FOOT_X; ++x) {
            dense_weight(tx[c], ox[c], x, wx_d[c][x], kx_d[c][x]);
        }
    }
    [[unroll]] for (int r = 0; r < TILE_Y; ++r) {
        [[unroll]] for (int y = 0; y < FOOT_Y; ++y) {
            dense_weight(ty[r], oy[r], y, wy_d[r][y], ky_d[r][y]);
        }
    }
    int ix[FOOT_MAX];
    int iy[FOOT_MAX];
    wrap_run(bx, FOOT_X, n.x, uint(WRAP_U), ix);
    wrap_run(by, FOOT_Y, n.y, uint(WRAP_V), iy);
    ivec4 iz = tz.idx;
    vec4 border = INTEGER_PATH ? vec4(border_unorm8()) : border_texel();
    // Per footprint slice and row, each tile column's x sum (SUM_F32 / SUM_INTEGER's `row`),
    // then per tile row its y sum (`plane`), then the z sum.
    vec4 rows_f[FOOT_Z][FOOT_Y][TILE_X];
    ivec4 rows_i[FOOT_Z][FOOT_Y][TILE_X];
    [[unroll]] for (int z = 0; z < FOOT_Z; ++z) {
        [[unroll]] for (int y = 0; y < FOOT_Y; ++y) {
            vec4 f[FOOT_X];
            [[unroll]] for (int x = 0; x < FOOT_X; ++x) {
                ivec3 i = ivec3(ix[x], iy[y], iz[z]);
                // Only clamp-to-border wraps give -1 (the border).
                ivec3 at = HAS_BORDER ? max(i, ivec3(0)) : i;
                vec4 t = INTEGER_PATH ? vec4(fetch_unorm8(at)) : fetch_texel(at);
                f[x] = HAS_BORDER && any(lessThan(i, ivec3(0))) ? border : t;
            }
            [[unroll]] for (int c = 0; c < TILE_X; ++c) {
                vec4 row_f = vec4(0.0);
                ivec4 row_i = ivec4(0);
                if (TILE_DENSE) {
                    [[unroll]] for (int x = 0; x < FOOT_X; ++x) {
                        if (x >= TILE_REACH_X(c)) {
                            // Past this column's reach (a constant after unrolling).
                        } else if (INTEGER_PATH) {
                            row_i += kx_d[c][x] * ivec4(f[x]);
                        } else {
                            row_f += wx_d[c][x] * f[x];
                        }
                    }
                } else {
                    [[unroll]] for (int kx = 0; kx < TAPS; ++kx) {
                        // Selects on values: an index computed at run time would put f in
                        // memory.
                        vec4 t = f[kx];
                        [[unroll]] for (int j = 1; j < OFFS_X; ++j) {
                            t = ox[c] == j ? f[j + kx] : t;
                        }
                        if (INTEGER_PATH) {
                            row_i += tx[c].k[kx] * ivec4(t);
                        } else {
                            row_f += tx[c].w[kx] * t;
                        }
                    }
                }
                rows_f[z][y][c] = row_f;
                rows_i[z][y][c] = row_i;
            }
        }
    }
    [[unroll]] for (int r = 0; r < TILE_Y; ++r) {
        [[unroll]] for (int c = 0; c < TILE_X; ++c) {
            vec4 acc_f = vec4(0.0);
            uvec4 acc_i = uvec4(0u);
            [[unroll]] for (int kz = 0; kz < TAPS_Z; ++kz) {
                vec4 plane_f = vec4(0.0);
                ivec4 plane_i = ivec4(0);
                if (TILE_DENSE) {
                    [[unroll]] for (int y = 0; y < FOOT_Y; ++y) {
                        if (y >= TILE_REACH_Y(r)) {
                        } else if (INTEGER_PATH) {
                            plane_i += ky_d[r][y] * rows_i[kz][y][c];
                        } else {
                            plane_f += wy_d[r][y] * rows_f[kz][y][c];
                        }
                    }
                } else {
                    [[unroll]] for (int ky = 0; ky < TAPS; ++ky) {
                        vec4 rf = rows_f[kz][ky][c];
                        ivec4 ri = rows_i[kz][ky][c];
                        [[unroll]] for (int j = 1; j < OFFS_Y; ++j) {
                            rf = oy[r] == j ? rows_f[kz][j + ky][c] : rf;
                            ri = oy[r] == j ? rows_i[kz][j + ky][c] : ri;
                        }
                        if (INTEGER_PATH) {
                            plane_i += ty[r].k[ky] * ri;
                        } else {
                            plane_f += ty[r].w[ky] * rf;
                        }
                    }
                }
                if (INTEGER_PATH) {
                    acc_i += uint(tz.k[kz]) * uvec4(plane_i);
                } else {
                    acc_f += tz.w[kz] * plane_f;
                }
            }
            vec4 value = INTEGER_PATH ? integer_value(acc_i) : acc_f;
            res[r * TILE_X + c] = bad_x[c] || bad_y[r] || bad_z ? vec4(0.0) : value;
        }
    }
}
#endif
#endif
