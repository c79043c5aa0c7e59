// The GLSL sampler for 2D textures and volumes: texel-space position, wrap, weights and the
// filter sum, reading texels through functions the including shader provides. The arithmetic
// is the one documented in src/params/sampler.rs (positions and weights in f64, so the integer
// path is bit exact; filtering in f32 otherwise).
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

// Texel-space positions are clamped to +-2^40 so that wrapping in f64 stays exact.
const double POSITION_LIMIT = 1099511627776.0lf;

// The taps of one axis: wrapped indices (-1: the border), float and fixed-point weights.
struct Taps {
    ivec4 idx;
    vec4 w;
    ivec4 k;
};

// The wrapped indices of `count` consecutive taps first..first+count-1 (first integral,
// |first| <= 2^40 + 2) on n texels; -1 is the border. Repeat and mirrored repeat reduce the first
// tap in f64 (floor(i / n) is exact for |i| <= 2^40; the fix-ups cover a division off by an ulp)
// and step the rest in integers, so each axis divides once.
ivec4 wrap_taps(double first, int count, uint n, uint mode) {
    precise double dn = double(n);
    int ni = int(n);
    ivec4 r = ivec4(-1);
    if (mode == WRAP_REPEAT || mode == WRAP_MIRRORED_REPEAT) {
        bool mirrored = mode == WRAP_MIRRORED_REPEAT;
        precise double period = mirrored ? 2.0lf * dn : dn;
        precise double t = first - period * floor(first / period);
        if (t >= period) t -= period;
        if (t < 0.0lf) t += period;
        int pi = int(period);
        int ti = clamp(int(t), 0, pi - 1);
        for (int k = 0; k < 4; ++k) {
            if (k < count) {
                // Mirrored: (n - 1) - mirror(t - n), i.e. t below n, 2n - 1 - t above.
                r[k] = mirrored && ti >= ni ? 2 * ni - 1 - ti : ti;
                ti = ti + 1 == pi ? 0 : ti + 1;
            }
        }
        return r;
    }
    for (int k = 0; k < 4; ++k) {
        if (k < count) {
            precise double i = first + double(k);
            if (mode == WRAP_CLAMP_TO_EDGE) {
                r[k] = int(clamp(i, 0.0lf, dn - 1.0lf));
            } else if (mode == WRAP_CLAMP_TO_BORDER) {
                r[k] = (i < 0.0lf || i >= dn) ? -1 : int(i);
            } else {
                // Mirror clamp to edge: clamp(mirror(i), 0, n - 1).
                precise double m = i >= 0.0lf ? i : -(1.0lf + i);
                r[k] = int(clamp(m, 0.0lf, dn - 1.0lf));
            }
        }
    }
    return r;
}

// Rounds weight w to `bits` fraction bits, half up, as an integer numerator.
int fixed_weight(double w, uint bits) {
    precise double scaled = w * double(1u << bits) + 0.5lf;
    return int(floor(scaled));
}

// The taps of one axis at normalised coordinate s (finite). Positions and weights in f64.
Taps axis_taps(float s, uint n, uint wrap, bool flip) {
    Taps t;
    t.w = vec4(0.0);
    t.k = ivec4(0);
    precise double dn = double(n);
    precise double ds = double(s);
    precise double x = flip ? dn - ds * dn : ds * dn;
    x = clamp(x, -POSITION_LIMIT, POSITION_LIMIT);
    uint bits = uint(SUBTEXEL_BITS);
    int one = 1 << bits;
    if (uint(FILTER) == FILTER_NEAREST) {
        t.idx = wrap_taps(floor(x), 1, n, wrap);
        t.w.x = 1.0;
        t.k.x = 1;
        return t;
    }
    precise double p = uint(CONVENTION) == 1u ? x : x - 0.5lf;
    double i0 = floor(p);
    precise double a = p - i0;
    if (uint(FILTER) == FILTER_BICUBIC) {
        precise double w0 = ((-0.5lf * a + 1.0lf) * a - 0.5lf) * a;
        precise double w2 = ((-1.5lf * a + 2.0lf) * a + 0.5lf) * a;
        precise double w3 = (0.5lf * a - 0.5lf) * a * a;
        precise double w1 = 1.0lf - w0 - w2 - w3;
        t.idx = wrap_taps(i0 - 1.0lf, 4, n, wrap);
        if (bits > 0u) {
            int k0 = fixed_weight(w0, bits);
            int k2 = fixed_weight(w2, bits);
            int k3 = fixed_weight(w3, bits);
            t.k = ivec4(k0, one - k0 - k2 - k3, k2, k3);
            t.w = vec4(t.k) / float(one);
        } else {
            t.w = vec4(float(w0), float(w1), float(w2), float(w3));
        }
        return t;
    }
    precise double w1 = uint(FILTER) == FILTER_HERMITE ? a * a * (3.0lf - 2.0lf * a) : a;
    t.idx = wrap_taps(i0, 2, n, wrap);
    if (bits > 0u) {
        int k1 = fixed_weight(w1, bits);
        t.k.xy = ivec2(one - k1, k1);
        // Exact: integers over a power of two.
        t.w.xy = vec2(t.k.xy) / float(one);
    } else {
        t.w.xy = vec2(float(1.0lf - w1), float(w1));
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

vec4 sample_finite(vec3 c);

// Samples at normalised coordinate c (2D: c.z unused). Non-finite coordinates return
// transparent black; they are sampled at 0 first, so no branch diverges around the fetches.
vec4 sample_texture(vec3 c) {
    bool bad = any(isnan(c.xy)) || any(isinf(c.xy));
    if (DIMS == 3) bad = bad || isnan(c.z) || isinf(c.z);
    vec4 v = sample_finite(bad ? vec3(0.0) : c);
    return bad ? vec4(0.0) : v;
}

vec4 sample_finite(vec3 c) {
    uvec3 n = TEX_SIZE;
    Taps tx = axis_taps(c.x, n.x, uint(WRAP_U), false);
    Taps ty = axis_taps(c.y, n.y, uint(WRAP_V), uint(ORIGIN) == 1u);
    Taps tz;
    tz.idx = ivec4(0, -1, -1, -1);
    tz.w = vec4(1.0, 0.0, 0.0, 0.0);
    tz.k = ivec4(1, 0, 0, 0);
    if (DIMS == 3) {
        tz = axis_taps(c.z, n.z, uint(WRAP_W), false);
    }
    if (INTEGER_PATH) {
        // Exact integer sums: at most 255 * 2^(DIMS*8) (2D bicubic 1.6 times that, signed),
        // below 2^31 in 2D and 2^32 in 3D.
        uvec4 b = border_unorm8();
        uvec4 acc = uvec4(0u);
        for (int kz = 0; kz < TAPS_Z; ++kz) {
            ivec4 plane = ivec4(0);
            for (int ky = 0; ky < TAPS; ++ky) {
                ivec4 row = ivec4(0);
                for (int kx = 0; kx < TAPS; ++kx) {
                    row += tx.k[kx] * ivec4(tap_unorm8(tx.idx[kx], ty.idx[ky], tz.idx[kz], b));
                }
                plane += ty.k[ky] * row;
            }
            // Signed only in 2D bicubic, where TAPS_Z = 1 and k = 1: the bit pattern carries.
            acc += uint(tz.k[kz]) * uvec4(plane);
        }
        uint bits = uint(SUBTEXEL_BITS) * uint(FILTER != FILTER_NEAREST);
        double scale = 1.0lf / double(1u << (bits * uint(DIMS == 3 ? 3 : 2)));
        // value = (acc / 255) * 2^-(bits * dims). acc / 255 lies at least 2^-32 (relative)
        // from any f32 rounding boundary (its denominator is 255, acc < 2^32); the product with
        // the rounded reciprocal of 255 is within 2^-52, and the power-of-two scale is exact,
        // so the f32 result is the exactly rounded value.
        dvec4 num = DIMS == 3 ? dvec4(acc) : dvec4(ivec4(acc));
        precise dvec4 q = num * (1.0lf / 255.0lf);
        return vec4(q * scale);
    }
    // f32 filtering; contraction to fused multiply-adds only lowers the error, which
    // f32_filter_error (src/reference/sampler.rs) bounds for separate roundings.
    vec4 border = border_texel();
    vec4 acc = vec4(0.0);
    for (int kz = 0; kz < TAPS_Z; ++kz) {
        vec4 plane = vec4(0.0);
        for (int ky = 0; ky < TAPS; ++ky) {
            vec4 row = vec4(0.0);
            for (int kx = 0; kx < TAPS; ++kx) {
                row += tx.w[kx] * tap_texel(tx.idx[kx], ty.idx[ky], tz.idx[kz], border);
            }
            plane += ty.w[ky] * row;
        }
        acc += tz.w[kz] * plane;
    }
    return acc;
}
#endif
