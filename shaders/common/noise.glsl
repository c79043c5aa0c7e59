// Noise functions shared by shaders/noise.comp: Perlin's improved noise (2002), the seed's
// gradient-noise sum (Shirley), fractal sums and the kinds built on them.
// The CPU reference is src/reference/noise.rs; the operations here follow it one for one and are
// `precise` (no fused multiply-add), so its error model (`Tracked`) applies and an f32 evaluation
// of the same operations reproduces these bits.
//
// Needs before inclusion: BASE (0 improved, 1 gradient, 2 simplex; NOISE_SEED), DIMS (2 or 3), KIND (0..6), SPI,
// FAST_OCTAVES and SLOW (see noise_values), and the push constant block `pc` (NoiseParams).
// A shader that has other push constants or bindings (raster_resolve.comp's solid noise) names
// a block with NoiseParams' fields as NOISE_PC, the noise's dimensions as NOISE_DIMS, and the
// bindings of the tables as NOISE_HASH_BINDING, NOISE_PAIRS_BINDING, NOISE_GRADS_BINDING.
#ifndef NOISE_PC
#define NOISE_PC pc
#endif
#ifndef NOISE_DIMS
#define NOISE_DIMS DIMS
#endif
#ifndef NOISE_HASH_BINDING
#define NOISE_HASH_BINDING 0
#endif
#ifndef NOISE_PAIRS_BINDING
#define NOISE_PAIRS_BINDING 4
#endif
#ifndef NOISE_GRADS_BINDING
#define NOISE_GRADS_BINDING 1
#endif

// Hash tables derived from the permutation P by the host (src/gpu/ops/noise.rs), so that one
// sample needs 3 lookups instead of Perlin's 14. All indices are taken mod 256, as P is
// periodic in the doubled table. The 256 x 256 table is an RGBA8 uint storage image, texel
// (z, a) holding 4 bytes: lavapipe fetches texels as one vector gather, buffer loads lane by
// lane; read with imageLoad, the codes as they are (no round), measured faster than the
// unorm sampled image's texelFetch (ops/noise.rs).
//   BASE 0: pairs[i] = P(i) | P(i+1) << 8 (uniform), hash (z, a) = (P(P(a)+z), P(P(a)+z+1),
//           P(P(a+1)+z), P(P(a+1)+z+1)).
//   BASE 1: hash (z, y), byte 2 dj + dk = P(y + dj + P(z + dk)); pgrads[i] = G[P(i)].
//   BASE 2 (simplex) reads no tables: its hash is integer arithmetic on the lattice point.
#if BASE != 2
layout(set = 0, binding = NOISE_HASH_BINDING, rgba8ui) readonly uniform uimage2D hash_bytes;
#endif
#if BASE == 0
layout(std140, set = 0, binding = NOISE_PAIRS_BINDING) uniform Pairs { uvec4 pairs[64]; };
uint PP(uint i) { i &= 255u; return pairs[i >> 2][i & 3u]; }
#elif BASE == 1
layout(std140, set = 0, binding = NOISE_GRADS_BINDING) uniform Grads { vec4 pgrads[256]; };
#endif
#if BASE != 2
// The 4 bytes of hash (z, a).
uvec4 H(uint a, uint z) {
    return imageLoad(hash_bytes, ivec2(z & 255u, a & 255u));
}
#endif

// floor(x) mod 256 for an integral f32, with no int conversion of a large value (undefined in
// GLSL): every step is exact for any finite f32.
uint lattice(float fl) {
    precise float m = fl - 256.0 * floor(fl * 0.00390625);
    return uint(m) & 255u;
}

// Non-finite coordinates give 0.0: tested on the bits, which no optimiser folds away.
bool finite1(float x) { return (floatBitsToUint(x) & 0x7f800000u) != 0x7f800000u; }

// Whether the coordinates the noise reads (x, y; and z in 3D) are finite.
bool finite_p(vec3 p) {
#if NOISE_DIMS == 2
    return finite1(p.x) && finite1(p.y);
#else
    return finite1(p.x) && finite1(p.y) && finite1(p.z);
#endif
}

float fade(float t) {
    precise float r = t * t * t * (t * (t * 6.0 - 15.0) + 10.0);
    return r;
}

// Perlin's lerp, a + t (b - a); GLSL's mix rounds differently.
float plerp(float t, float a, float b) {
    precise float r = a + t * (b - a);
    return r;
}

float grad(uint hash, float x, float y, float z) {
    uint h = hash & 15u;
    float u = h < 8u ? x : y;
    float v = h < 4u ? y : ((h == 12u || h == 14u) ? x : z);
    // The signs by flipping the sign bits (what a negation does), not selects: fewer steps.
    float su = uintBitsToFloat(floatBitsToUint(u) ^ ((h & 1u) << 31));
    float sv = uintBitsToFloat(floatBitsToUint(v) ^ ((h & 2u) << 30));
    precise float r = su + sv;
    return r;
}

#if BASE == 2
// Simplex noise with an integer hash (src/reference/noise.rs `simplex`): simdnoise 3's
// simplex_3d (FastNoise SIMD's) times 32, operation for operation, so that it matches the
// reference (and simdnoise) bit for bit on a device that keeps subnormals.
#ifndef NOISE_SEED
#define NOISE_SEED 0u
#endif
// SIMPLEX_SAFE: the host proved every octave's coordinates finite, below 2^29 in magnitude
// and 0 or normal (src/gpu/ops/noise.rs, simplex_safe), so the checks below are no-ops and
// are left out (12 % of fBm's time on lavapipe).
#ifndef SIMPLEX_SAFE
#define SIMPLEX_SAFE 0
#endif

// An integral float as x86's cvtps_epi32 converts it (INT_MIN out of range): GLSL leaves
// out-of-range conversions undefined.
int simplex_int(float f) {
#if SIMPLEX_SAFE
    return int(f);
#else
    return abs(f) < 2147483648.0 ? int(f) : int(0x80000000u);
#endif
}

// The corner's gradient dotted with (x, y, z): hash bits pick u, v and their signs (sign-bit
// flips, as simdnoise's xors). int products wrap (GLSL: the low 32 bits), >> extends the sign.
float simplex_grad(ivec3 c, float x, float y, float z) {
    int h = c.x ^ int(NOISE_SEED); // a uint literal: int() keeps its bits
    h ^= c.y;
    h ^= c.z;
    h = h * h * 60493 * h;
    h ^= h >> 13;
    int h13 = h & 13;
    float u = h13 < 8 ? x : y;
    float v = h13 < 2 ? y : (h13 == 12 ? x : z);
    float su = uintBitsToFloat(floatBitsToUint(u) ^ (uint(h) << 31));
    float sv = uintBitsToFloat(floatBitsToUint(v) ^ (uint(h & 2) << 30));
    precise float r = su + sv;
    return r;
}

// One corner's term (t^2)^2 (g . q), t = 0.6 - |q|^2, where t >= 0 (else 0).
float simplex_term(ivec3 c, vec3 q) {
    precise float t = uintBitsToFloat(0x3f19999au) - q.x * q.x - q.y * q.y - q.z * q.z; // f32(0.6)
    precise float t2 = t * t;
    precise float v = (t2 * t2) * simplex_grad(c, q.x, q.y, q.z);
    return t >= 0.0 ? v : 0.0;
}

float simplex_noise(vec3 p) {
    // Subnormal coordinates read as +0 (the reference too): a flushing device agrees.
#if SIMPLEX_SAFE
    vec3 a = p;
#else
    vec3 a = mix(p, vec3(0.0), lessThan(abs(p), vec3(1.17549435e-38)));
#endif
    float x = a.x, y = a.y, z = a.z;
    float F3 = uintBitsToFloat(0x3eaaaaabu); // f32(1/3)
    float G3 = uintBitsToFloat(0x3e2aaaabu); // f32(1/6)
    precise float f = F3 * (x + y + z);
    precise float sx = x + f;
    precise float sy = y + f;
    precise float sz = z + f;
    float xs = floor(sx), ys = floor(sy), zs = floor(sz);
    const ivec3 P = ivec3(1619, 31337, 6791); // simdnoise's primes, x, y, z
    ivec3 ijk = ivec3(simplex_int(xs), simplex_int(ys), simplex_int(zs)) * P;
    precise float g = G3 * (xs + ys + zs);
    precise vec3 d0 = vec3(x, y, z) - (vec3(xs, ys, zs) - g);
    bool xy = d0.x >= d0.y, yz = d0.y >= d0.z, xz = d0.x >= d0.z;
    bvec3 c1 = bvec3(xy && xz, !xy && yz, !xz && !yz);
    bvec3 c2 = bvec3(xy || xz, !xy || yz, !(xz && yz));
    precise vec3 d1 = (d0 - vec3(c1)) + G3;
    precise vec3 d2 = (d0 - vec3(c2)) + F3;
    precise vec3 d3 = d0 + (-0.5);
    float v0 = simplex_term(ijk, d0);
    // Selects, not ivec3(c1) * P: lavapipe multiplies (0.94x -> 1.10x of simdnoise, fBm).
    float v1 = simplex_term(ijk + mix(ivec3(0), P, c1), d1);
    float v2 = simplex_term(ijk + mix(ivec3(0), P, c2), d2);
    float v3 = simplex_term(ijk + P, d3);
    precise float sum = v3 + v2 + v1 + v0;
    precise float r = sum * 32.0;
    return r;
}

// One octave of the base noise at p (0 for non-finite coordinates; z = 0 in 2D).
float base_noise(vec3 p) {
#if NOISE_DIMS == 2
    p.z = 0.0;
#endif
#if SIMPLEX_SAFE
    return simplex_noise(p);
#else
    return finite_p(p) ? simplex_noise(p) : 0.0;
#endif
}
#else
// The lattice cell's corner data: improved noise needs the 8 corner hashes, the seed's noise the
// 8 corner gradients. Corner order: x, then y, then z low/high.
#if BASE == 0
struct Corners { uvec4 lo; uvec4 hi; };
#else
struct Corners { vec4 g[8]; };
#endif

Corners corners(vec3 fl) {
    Corners c;
#if BASE == 0
    uint X = lattice(fl.x), Y = lattice(fl.y);
    uint px = PP(X);
    uint A = (px & 255u) + Y, B = (px >> 8) + Y;
#if NOISE_DIMS == 2
    uvec4 ha = H(A, 0u), hb = H(B, 0u);
    // (P(P(A)), P(P(B)), P(P(A+1)), P(P(B+1)))
    c.lo = uvec4(ha.x, hb.x, ha.z, hb.z);
    c.hi = c.lo;
#else
    uint Z = lattice(fl.z);
    uvec4 ha = H(A, Z), hb = H(B, Z);
    // (P(AA), P(BA), P(AB), P(BB)) and the same at +1, AA = P(A)+Z, AB = P(A+1)+Z, ...
    c.lo = uvec4(ha.x, hb.x, ha.z, hb.z);
    c.hi = uvec4(ha.y, hb.y, ha.w, hb.w);
#endif
#else
    uint X = lattice(fl.x), Y = lattice(fl.y);
#if NOISE_DIMS == 2
    uvec4 hy = H(Y, 0u);
    for (uint di = 0u; di < 2u; ++di)
        for (uint dj = 0u; dj < 2u; ++dj)
            c.g[di * 2u + dj] = pgrads[(X + di + hy[2u * dj]) & 255u];
#else
    uvec4 hy = H(Y, lattice(fl.z));
    for (uint di = 0u; di < 2u; ++di)
        for (uint dj = 0u; dj < 2u; ++dj)
            for (uint dk = 0u; dk < 2u; ++dk)
                c.g[di * 4u + dj * 2u + dk] = pgrads[(X + di + hy[2u * dj + dk]) & 255u];
#endif
#endif
    return c;
}

#if BASE == 1
// The seed's weight w(t) = 2|t|^3 - 3|t|^2 + 1.
float sweight(float t) {
    float a = abs(t);
    precise float a2 = a * a;
    precise float r = 2.0 * (a2 * a) - 3.0 * a2 + 1.0;
    return r;
}

float scorner(vec4 gr, float u, float v, float w) {
    precise float weight = sweight(u) * sweight(v) * sweight(w);
    precise float d = gr.x * u + gr.y * v + gr.z * w;
    precise float r = weight * d;
    return r;
}
#endif

// One octave inside the cell whose corners are `c`, at offset f = p - floor(p).
float in_cell(Corners c, vec3 f) {
#if BASE == 0
    precise vec3 g = f - 1.0;
    float u = fade(f.x), v = fade(f.y);
#if NOISE_DIMS == 2
    return plerp(v, plerp(u, grad(c.lo.x, f.x, f.y, 0.0), grad(c.lo.y, g.x, f.y, 0.0)),
                    plerp(u, grad(c.lo.z, f.x, g.y, 0.0), grad(c.lo.w, g.x, g.y, 0.0)));
#else
    float w = fade(f.z);
    return plerp(w,
        plerp(v, plerp(u, grad(c.lo.x, f.x, f.y, f.z), grad(c.lo.y, g.x, f.y, f.z)),
                 plerp(u, grad(c.lo.z, f.x, g.y, f.z), grad(c.lo.w, g.x, g.y, f.z))),
        plerp(v, plerp(u, grad(c.hi.x, f.x, f.y, g.z), grad(c.hi.y, g.x, f.y, g.z)),
                 plerp(u, grad(c.hi.z, f.x, g.y, g.z), grad(c.hi.w, g.x, g.y, g.z))));
#endif
#else
    // Sum over the corners, i then j then k, as the reference.
    precise float sum = 0.0;
    for (uint di = 0u; di < 2u; ++di) {
        precise float u = f.x - float(di);
        for (uint dj = 0u; dj < 2u; ++dj) {
            precise float v = f.y - float(dj);
#if NOISE_DIMS == 2
            sum = sum + scorner(c.g[di * 2u + dj], u, v, 0.0);
#else
            for (uint dk = 0u; dk < 2u; ++dk) {
                precise float w = f.z - float(dk);
                sum = sum + scorner(c.g[di * 4u + dj * 2u + dk], u, v, w);
            }
#endif
        }
    }
    return sum;
#endif
}

// One octave of the base noise at p (0 for non-finite coordinates).
float base_noise(vec3 p) {
    bool ok = finite_p(p);
    vec3 fl = ok ? floor(p) : vec3(0.0);
    precise vec3 f = p - fl;
    float v = in_cell(corners(fl), f);
    return ok ? v : 0.0;
}
#endif

#if BASE == 0
// Perlin's grad(hash, x, y, z) of a corner whose y and z are fixed (a row's): x's coefficient
// sx (+-1, or 0 when the gradient ignores x) and the rest c, so that grad is c when sx = 0 and
// otherwise sx * x + c, bit for bit: sx * x is exact (a negation), and the one rounded add has
// the operands grad adds (h < 8: +-x + +-(y or z); h = 12, 14: +-y + +-x; else +-y + +-z,
// computed here once as grad computes it).
void grad_yz(uint hash, float y, float z, out float sx, out float c) {
    uint h = hash & 15u;
    float s1 = (h & 1u) == 0u ? 1.0 : -1.0;
    float s2 = (h & 2u) == 0u ? 1.0 : -1.0;
    // Selects, no branches (lavapipe runs every side of a branch with masked lanes, 7 % of
    // fBm's time here): the products by +-1 are exact, the sum t rounds once, as grad's.
    float sy = s1 * y;
    precise float t = sy + s2 * z;
    bool lo = h < 8u, yx = h == 12u || h == 14u;
    sx = lo ? s1 : (yx ? s2 : 0.0);
    c = lo ? s2 * (h < 4u ? y : z) : (yx ? sy : t);
}

// Improved noise at SPI points of one row, (x[s], y, z) with x increasing and all x within two
// cells, floor(x[SPI-1]) <= floor(x[0]) + 1 (the host's FAST_OCTAVES promises it): the same
// values as base_noise, bit for bit (the same operations on the same operands), with the row's
// work done once per invocation. lavapipe runs both sides of every branch (masked lanes), so a
// fetch "only when the cell changes" still costs a fetch per sample; here nothing branches: the
// two cells' three hash texels (H(P(X+1) + Y, Z) is the B side of cell X and the A side of cell
// X+1) and their corners' grad_yz coefficients are computed once, and each sample selects its
// cell's.
void row_noise(float x[SPI], float y, float z, out float r[SPI]) {
#if NOISE_DIMS == 2
    bool okyz = finite1(y);
    float z0 = 0.0;
#else
    bool okyz = finite1(y) && finite1(z);
    float z0 = z;
#endif
    float fly = okyz ? floor(y) : 0.0, flz = okyz ? floor(z0) : 0.0;
    precise float fy = y - fly;
    precise float fz = z0 - flz;
    precise float gy = fy - 1.0;
    precise float gz = fz - 1.0;
    float v = fade(fy), w = fade(fz);
    uint Y = lattice(fly);
#if NOISE_DIMS == 2
    uint Z = 0u;
#else
    uint Z = lattice(flz);
#endif
    float fl0 = floor(x[0]);
    uint X = lattice(fl0);
    uint p0 = PP(X), p1 = PP(X + 1u);
    // Texel channels: x (y low, z low), y (y low, z high), z (y high, z low), w (y high, z high).
    uvec4 h0 = H((p0 & 255u) + Y, Z), h1 = H((p0 >> 8) + Y, Z), h2 = H((p1 >> 8) + Y, Z);
    vec4 sx0, c0, sx1, c1, sx2, c2;
    grad_yz(h0.x, fy, fz, sx0.x, c0.x); grad_yz(h0.y, fy, gz, sx0.y, c0.y);
    grad_yz(h0.z, gy, fz, sx0.z, c0.z); grad_yz(h0.w, gy, gz, sx0.w, c0.w);
    grad_yz(h1.x, fy, fz, sx1.x, c1.x); grad_yz(h1.y, fy, gz, sx1.y, c1.y);
    grad_yz(h1.z, gy, fz, sx1.z, c1.z); grad_yz(h1.w, gy, gz, sx1.w, c1.w);
    grad_yz(h2.x, fy, fz, sx2.x, c2.x); grad_yz(h2.y, fy, gz, sx2.y, c2.y);
    grad_yz(h2.z, gy, fz, sx2.z, c2.z); grad_yz(h2.w, gy, gz, sx2.w, c2.w);
    for (uint s = 0u; s < SPI; ++s) {
        bool ok = okyz && finite1(x[s]);
        float flx = floor(x[s]);
        bool second = flx != fl0;
        // The cell's A side (corners at x offset f) and B side (at f - 1).
        vec4 sxa = second ? sx1 : sx0, ca = second ? c1 : c0;
        vec4 sxb = second ? sx2 : sx1, cb = second ? c2 : c1;
        precise float fx = x[s] - flx;
        precise float gx = fx - 1.0;
        float u = fade(fx);
        precise vec4 ta = sxa * fx + ca;
        precise vec4 tb = sxb * gx + cb;
        vec4 ga = mix(ta, ca, equal(sxa, vec4(0.0)));
        vec4 gb = mix(tb, cb, equal(sxb, vec4(0.0)));
        // plerp(u, A, B) per channel: (y low z low, y low z high, y high z low, y high z high).
        precise vec4 xl = ga + u * (gb - ga);
#if NOISE_DIMS == 2
        float val = plerp(v, xl.x, xl.z);
#else
        float val = plerp(w, plerp(v, xl.x, xl.z), plerp(v, xl.y, xl.w));
#endif
        r[s] = ok ? val : 0.0;
    }
}
#endif

// sin(x) for x in radians: reduced to turns r in [-1/2, 1/2], folded to a quarter wave
// y in [-1, 1] (exact steps), then the Taylor polynomial of sin(pi/2 y) to y^13. GLSL's sin is
// only specified to 2^-11 within [-pi, pi]; this is within 1e-6 everywhere after reduction.
// Constants are the f32 bits of src/reference/noise.rs's sin_poly_coefficients().
float sin_reduced(float x) {
    precise float s = x * uintBitsToFloat(0x3e22f983u);
    precise float r = s - floor(s);
    if (r > 0.5) r = r - 1.0;
    precise float y = 4.0 * r;
    if (y > 1.0) y = 2.0 - y;
    else if (y < -1.0) y = -2.0 - y;
    precise float y2 = y * y;
    precise float q = uintBitsToFloat(0x33747a1au);
    q = uintBitsToFloat(0xb67183a8u) + y2 * q;
    q = uintBitsToFloat(0x39283c1au) + y2 * q;
    q = uintBitsToFloat(0xbb996966u) + y2 * q;
    q = uintBitsToFloat(0x3da335e3u) + y2 * q;
    q = uintBitsToFloat(0xbf255de7u) + y2 * q;
    q = uintBitsToFloat(0x3fc90fdbu) + y2 * q;
    precise float res = y * q;
    return res;
}

// The kind KIND at the SPI points p[0..n): v[s]. Fractal sums: sum_{i<N} gain^i n(lac^i p)
// (|n| for turbulence, marble, wood), amplitudes and frequencies by repeated f32
// multiplication; the octave count is capped at 16 (the host rejects more).
// With FAST_OCTAVES > 0 (grid mode, improved noise) the points are one row, p[s] = (x_s, y, z)
// with x increasing, and the first FAST_OCTAVES octaves go through row_noise (the same values;
// the host proves each octave's samples within two cells); SLOW says whether octaves follow.
void noise_values(vec3 p[SPI], uint n, out float v[SPI]) {
#if FAST_OCTAVES > 0
    float xs[SPI];
#endif
#if KIND == 0 || KIND == 1 || KIND == 7
#if FAST_OCTAVES > 0
    for (uint s = 0u; s < SPI; ++s) xs[s] = p[s].x;
    row_noise(xs, p[0].y, p[0].z, v);
#else
    for (uint s = 0u; s < SPI; ++s) if (s < n) v[s] = base_noise(p[s]);
#endif
#else
#if KIND == 3 || KIND == 4 || KIND == 5
    const bool absolute = true;
#else
    const bool absolute = false;
#endif
    float sums[SPI];
    for (uint s = 0u; s < SPI; ++s) sums[s] = 0.0;
    precise float amp = 1.0;
    precise float freq = 1.0;
    uint octaves = min(NOISE_PC.octaves, 16u);
    uint i = 0u;
#if FAST_OCTAVES > 0
    for (; i < uint(FAST_OCTAVES); ++i) {
        float b[SPI];
        for (uint s = 0u; s < SPI; ++s) {
            precise float q = p[s].x * freq;
            xs[s] = q;
        }
        precise float qy = p[0].y * freq;
        precise float qz = p[0].z * freq;
        row_noise(xs, qy, qz, b);
        for (uint s = 0u; s < SPI; ++s) {
            precise float t = sums[s] + amp * (absolute ? abs(b[s]) : b[s]);
            sums[s] = t;
        }
        amp = amp * NOISE_PC.gain;
        freq = freq * NOISE_PC.lacunarity;
    }
#endif
#if SLOW
    for (; i < octaves; ++i) {
        for (uint s = 0u; s < SPI; ++s) {
            if (s < n) {
                precise vec3 q = p[s] * freq;
                float b = base_noise(q);
                precise float t = sums[s] + amp * (absolute ? abs(b) : b);
                sums[s] = t;
            }
        }
        amp = amp * NOISE_PC.gain;
        freq = freq * NOISE_PC.lacunarity;
    }
#endif
    for (uint s = 0u; s < SPI; ++s) {
        vec3 q = p[s];
        float t = sums[s];
#if KIND == 2 || KIND == 3
        v[s] = t;
#elif KIND == 4
        precise float phase = NOISE_PC.frequency * q.x + NOISE_PC.amplitude * t;
        v[s] = sin_reduced(phase);
#elif KIND == 5
        precise float r2 = q.x * q.x + q.y * q.y;
        float r = sqrt(r2);
        precise float phase = NOISE_PC.frequency * r + NOISE_PC.amplitude * t;
        precise float w = phase - floor(phase);
        v[s] = w;
#else
        precise float c = clamp((t - NOISE_PC.cloud_lo) / (NOISE_PC.cloud_hi - NOISE_PC.cloud_lo), 0.0, 1.0);
        precise float cl = c * c * (3.0 - 2.0 * c);
        v[s] = cl;
#endif
        if (!finite_p(q)) v[s] = 0.0;
    }
#endif
}
