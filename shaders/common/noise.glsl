// Noise functions shared by shaders/noise.comp: Perlin's improved noise (2002), the seed's
// gradient-noise sum (Shirley), fractal sums and the kinds built on them.
// The CPU reference is src/reference/noise.rs; the operations here follow it one for one and are
// `precise` (no fused multiply-add), so its error model (`Tracked`) applies and an f32 evaluation
// of the same operations reproduces these bits.
//
// Needs before inclusion: BASE (0 improved, 1 gradient), DIMS (2 or 3), KIND (0..6), and the push
// constant block `pc` (NoiseParams).

// Perlin's permutation, doubled to 512 entries (indices masked: never out of bounds).
layout(std430, set = 0, binding = 0) readonly buffer Perm { uint perm[]; };
#if BASE == 1
// The seed's 256 unit gradients (xyz, w unused).
layout(std430, set = 0, binding = 1) readonly buffer Grads { vec4 grads[]; };
#endif

uint P(uint i) { return perm[i & 511u]; }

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
#if DIMS == 2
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
    precise float r = ((h & 1u) == 0u ? u : -u) + ((h & 2u) == 0u ? v : -v);
    return r;
}

float improved3(vec3 p) {
    if (!(finite1(p.x) && finite1(p.y) && finite1(p.z))) return 0.0;
    vec3 fl = floor(p);
    uint X = lattice(fl.x), Y = lattice(fl.y), Z = lattice(fl.z);
    precise vec3 f = p - fl;
    precise vec3 g = f - 1.0;
    float u = fade(f.x), v = fade(f.y), w = fade(f.z);
    uint A = P(X) + Y, AA = P(A) + Z, AB = P(A + 1u) + Z;
    uint B = P(X + 1u) + Y, BA = P(B) + Z, BB = P(B + 1u) + Z;
    return plerp(w,
        plerp(v, plerp(u, grad(P(AA), f.x, f.y, f.z), grad(P(BA), g.x, f.y, f.z)),
                 plerp(u, grad(P(AB), f.x, g.y, f.z), grad(P(BB), g.x, g.y, f.z))),
        plerp(v, plerp(u, grad(P(AA + 1u), f.x, f.y, g.z), grad(P(BA + 1u), g.x, f.y, g.z)),
                 plerp(u, grad(P(AB + 1u), f.x, g.y, g.z), grad(P(BB + 1u), g.x, g.y, g.z))));
}

// The plane z = 0 of improved3, four corners.
float improved2(vec2 p) {
    if (!(finite1(p.x) && finite1(p.y))) return 0.0;
    vec2 fl = floor(p);
    uint X = lattice(fl.x), Y = lattice(fl.y);
    precise vec2 f = p - fl;
    precise vec2 g = f - 1.0;
    float u = fade(f.x), v = fade(f.y);
    uint A = P(X) + Y, B = P(X + 1u) + Y;
    return plerp(v, plerp(u, grad(P(P(A)), f.x, f.y, 0.0), grad(P(P(B)), g.x, f.y, 0.0)),
                    plerp(u, grad(P(P(A + 1u)), f.x, g.y, 0.0), grad(P(P(B + 1u)), g.x, g.y, 0.0)));
}

#if BASE == 1
// The seed's weight w(t) = 2|t|^3 - 3|t|^2 + 1.
float sweight(float t) {
    float a = abs(t);
    precise float a2 = a * a;
    precise float r = 2.0 * (a2 * a) - 3.0 * a2 + 1.0;
    return r;
}

float scorner(uint h, float u, float v, float w) {
    vec3 gr = grads[h & 255u].xyz;
    precise float weight = sweight(u) * sweight(v) * sweight(w);
    precise float d = gr.x * u + gr.y * v + gr.z * w;
    precise float r = weight * d;
    return r;
}

// Sum over the 8 corners, i then j then k, as the reference.
float gradient3(vec3 p) {
    if (!(finite1(p.x) && finite1(p.y) && finite1(p.z))) return 0.0;
    vec3 fl = floor(p);
    uint X = lattice(fl.x), Y = lattice(fl.y), Z = lattice(fl.z);
    precise vec3 f = p - fl;
    precise float sum = 0.0;
    for (uint di = 0u; di < 2u; ++di) {
        precise float u = f.x - float(di);
        for (uint dj = 0u; dj < 2u; ++dj) {
            precise float v = f.y - float(dj);
            for (uint dk = 0u; dk < 2u; ++dk) {
                precise float w = f.z - float(dk);
                uint h = P(X + di + P(Y + dj + P(Z + dk)));
                sum = sum + scorner(h, u, v, w);
            }
        }
    }
    return sum;
}

float gradient2(vec2 p) {
    if (!(finite1(p.x) && finite1(p.y))) return 0.0;
    vec2 fl = floor(p);
    uint X = lattice(fl.x), Y = lattice(fl.y);
    precise vec2 f = p - fl;
    precise float sum = 0.0;
    uint pz = P(0u);
    for (uint di = 0u; di < 2u; ++di) {
        precise float u = f.x - float(di);
        for (uint dj = 0u; dj < 2u; ++dj) {
            precise float v = f.y - float(dj);
            uint h = P(X + di + P(Y + dj + pz));
            sum = sum + scorner(h, u, v, 0.0);
        }
    }
    return sum;
}
#endif

float base_noise(vec3 p) {
#if BASE == 0 && DIMS == 2
    return improved2(p.xy);
#elif BASE == 0
    return improved3(p);
#elif DIMS == 2
    return gradient2(p.xy);
#else
    return gradient3(p);
#endif
}

// sum_{i<N} gain^i n(lac^i p) (|n| when ABSOLUTE), amplitudes and frequencies by repeated f32
// multiplication. The octave count is capped at 16 (the host rejects more).
float fractal(vec3 p, bool absolute) {
    precise float sum = 0.0;
    precise float amp = 1.0;
    precise float freq = 1.0;
    uint n = min(pc.octaves, 16u);
    for (uint i = 0u; i < n; ++i) {
        precise vec3 q = p * freq;
        float v = base_noise(q);
        sum = sum + amp * (absolute ? abs(v) : v);
        amp = amp * pc.gain;
        freq = freq * pc.lacunarity;
    }
    return sum;
}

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

// The value of the kind KIND at noise coordinates p.
float noise_value(vec3 p) {
    if (!finite_p(p)) return 0.0;
#if KIND == 0 || KIND == 1
    return base_noise(p);
#elif KIND == 2
    return fractal(p, false);
#elif KIND == 3
    return fractal(p, true);
#elif KIND == 4
    float t = fractal(p, true);
    precise float phase = pc.frequency * p.x + pc.amplitude * t;
    return sin_reduced(phase);
#elif KIND == 5
    float t = fractal(p, true);
    precise float r2 = p.x * p.x + p.y * p.y;
    float r = sqrt(r2);
    precise float phase = pc.frequency * r + pc.amplitude * t;
    precise float w = phase - floor(phase);
    return w;
#else
    float f = fractal(p, false);
    precise float s = clamp((f - pc.cloud_lo) / (pc.cloud_hi - pc.cloud_lo), 0.0, 1.0);
    precise float c = s * s * (3.0 - 2.0 * s);
    return c;
#endif
}
