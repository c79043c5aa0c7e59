// 64-bit integers with or without shaderInt64. Gpu::kernel (src/gpu/mod.rs) defines, from the
// device's enabled features:
//   INT64          1: int64_t / uint64_t (shaderInt64); 0: pairs of 32-bit words (below)
//   INT64_ATOMICS  1: 64-bit buffer atomics (shaderInt64 and shaderBufferInt64Atomics)
// Compiled on its own (no defines: `texmap shaders`' plain pass) both default to 1.
//
// The 32-bit words: a uvec2 holds one 64-bit two's-complement integer, x the low word, y the
// high one (the little-endian layout of a uint64_t in a buffer). Every function below is exact:
// the same integer, bit for bit, as the int64_t expression it replaces.
#ifndef TEXMAP_INT64_GLSL
#define TEXMAP_INT64_GLSL

#ifndef INT64
#define INT64 1
#endif
#ifndef INT64_ATOMICS
#define INT64_ATOMICS INT64
#endif
#if INT64_ATOMICS && !INT64
#error "INT64_ATOMICS needs INT64"
#endif

// No umulExtended/imulExtended/uaddCarry/usubBorrow: naga's SPIR-V reader (the reflection of
// every pipeline, src/shader) has no UMulExtended, SMulExtended, IAddCarry or ISubBorrow, so
// the products are four 16 x 16-bit ones and the carries comparisons.

// a * b, both unsigned 32-bit: the exact 64-bit product. Each partial product is below 2^32 and
// mid below 3 * 2^16, so no step wraps.
uvec2 w64_umul(uint a, uint b) {
    uint a0 = a & 0xffffu, a1 = a >> 16, b0 = b & 0xffffu, b1 = b >> 16;
    uint p00 = a0 * b0, p01 = a0 * b1, p10 = a1 * b0, p11 = a1 * b1;
    uint mid = (p00 >> 16) + (p01 & 0xffffu) + (p10 & 0xffffu);
    return uvec2((p00 & 0xffffu) | (mid << 16), p11 + (p01 >> 16) + (p10 >> 16) + (mid >> 16));
}

// a * b, both signed 32-bit: the exact 64-bit product. The unsigned product of the two's
// complement words, its high word less b where a < 0 and less a where b < 0 (modulo 2^32).
uvec2 w64_imul(int a, int b) {
    uvec2 u = w64_umul(uint(a), uint(b));
    u.y -= (a < 0 ? uint(b) : 0u) + (b < 0 ? uint(a) : 0u);
    return u;
}

// a * b modulo 2^64 (exact while the product fits, as uint64_t's).
uvec2 w64_umul32(uvec2 a, uint b) {
    uvec2 lo = w64_umul(a.x, b);
    return uvec2(lo.x, lo.y + a.y * b);
}

uvec2 w64_add(uvec2 a, uvec2 b) {
    uint lo = a.x + b.x;
    return uvec2(lo, a.y + b.y + (lo < a.x ? 1u : 0u));
}

uvec2 w64_sub(uvec2 a, uvec2 b) {
    return uvec2(a.x - b.x, a.y - b.y - (a.x < b.x ? 1u : 0u));
}

// Signed a > 0.
bool w64_gt0(uvec2 a) {
    return int(a.y) > 0 || (a.y == 0u && a.x != 0u);
}

// Unsigned a <= b.
bool w64_ule(uvec2 a, uvec2 b) {
    return a.y < b.y || (a.y == b.y && a.x <= b.x);
}

// Unsigned a >> 1.
uvec2 w64_shr1(uvec2 a) {
    return uvec2((a.x >> 1) | (a.y << 31), a.y >> 1);
}

// Unsigned a << s, s in 0..31.
uvec2 w64_shl(uvec2 a, uint s) {
    return s == 0u ? a : uvec2(a.x << s, (a.y << s) | (a.x >> (32u - s)));
}

// float(int64_t a): one rounding to nearest, as the 64-bit conversion. A magnitude above 32
// bits is shifted right by s into a word whose top bit is set, the bits shifted out kept as a
// sticky bit 0 (below the 8 bits the conversion drops, so it only breaks ties), then scaled
// back by 2^s exactly.
float w64_to_float(uvec2 a) {
    bool neg = int(a.y) < 0;
    uvec2 m = neg ? w64_sub(uvec2(0u), a) : a;
    float f;
    if (m.y == 0u) {
        f = float(m.x);
    } else {
        int s = findMSB(m.y) + 1;
        uint top = s == 32 ? m.y : (m.y << uint(32 - s)) | (m.x >> uint(s));
        uint lost = s == 32 ? m.x : m.x & ((1u << uint(s)) - 1u);
        f = ldexp(float(top | (lost != 0u ? 1u : 0u)), s);
    }
    return neg ? -f : f;
}

#endif
