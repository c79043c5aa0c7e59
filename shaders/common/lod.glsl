// Sampling across levels, for every image type (DIMS 2 or 3): the f32 steps of
// src/params/lod.rs, each rounded step `precise` and mirrored in src/reference/lod.rs; log2 is
// the one inexact step (its Vulkan error bound is in the reference's lambda interval).
//
// The including shader declares `pc.size` (uvec2 or uvec3; or defines LOD_BASE_SIZE, the base
// level's size), `srgb_table` (the table buffer),
// the globals `lvl` and `lvl_size` its texel fetch reads, and `sample_texture(vec3)`.
// Anisotropy (ANISO) follows one model in 2D and 3D: Px, Py from footprint_p, the major
// gradient an LCOORD.
#if DIMS == 2
#define LCOORD vec2
#define LSIZE uvec2
#define LCOORD3(c) vec3(c, 0.0)
#else
#define LCOORD vec3
#define LSIZE uvec3
#define LCOORD3(c) (c)
#endif

#ifndef LOD_BASE_SIZE
#define LOD_BASE_SIZE pc.size
#endif

#ifndef MIP_BITS
#define MIP_BITS floatBitsToUint(LOD_WORD(3u))
#endif

// The table buffer of a LOD run: 256 sRGB entries, r(j) = f32(1 / j) for j in 0..=17, then
// LodParams (src/params/lod.rs) as 12 words (the push constants are full: 128 bytes).
float rcp_table(uint j) {
    return srgb_table[256u + j];
}
#define LOD_WORD(k) (srgb_table[274u + (k)])
#define LOD_LEVELS floatBitsToUint(LOD_WORD(1u))
#define LOD_BIAS LOD_WORD(8u)
#define LOD_MIN LOD_WORD(9u)
#define LOD_MAX LOD_WORD(10u)
#define LOD_INV_ANISO2 LOD_WORD(11u)

void set_level(uint level) {
    lvl = int(level);
    lvl_size = max(LOD_BASE_SIZE >> level, LSIZE(1u));
}

vec4 sample_level(LCOORD uv, uint level) {
    set_level(level);
    return sample_texture(LCOORD3(uv));
}

struct Selection {
    uint level;
    uint next;
    float delta;
};

Selection select_levels(float lambda) {
    Selection s;
    float top = float(LOD_LEVELS - 1u);
    precise float lb = lambda + LOD_BIAS;
    float d = clamp(clamp(lb, LOD_MIN, LOD_MAX), 0.0, top);
    s.level = 0u;
    s.next = 0u;
    s.delta = 0.0;
    if (uint(MIPMAP) == 1u) {
        precise float h = d + 0.5;
        s.level = uint(floor(h));
        s.next = s.level;
    } else if (uint(MIPMAP) == 2u) {
        float hi = floor(d);
        precise float delta = d - hi;
        if (uint(MIP_BITS) > 0u) {
            precise float scaled = delta * exp2_exact(int(MIP_BITS)) + 0.5;
            delta = floor(scaled) * exp2_exact(-int(MIP_BITS));
        }
        s.level = uint(hi);
        s.next = min(s.level + 1u, LOD_LEVELS - 1u);
        s.delta = delta;
    }
    return s;
}

// One probe at the selected levels: a * (1 - delta) + b * delta for mip linear.
vec4 sample_selected(LCOORD uv, Selection s) {
    vec4 a = sample_level(uv, s.level);
    if (uint(MIPMAP) == 2u) {
        vec4 b = sample_level(uv, s.next);
        precise float wa = 1.0 - s.delta;
        precise vec4 v = a * wa + b * s.delta;
        return v;
    }
    return a;
}

// The squared footprint lengths (Px, Py) of gradients gx = d(uv)/dx, gy = d(uv)/dy in texels
// of the base level: Px = m_ux^2 + m_vx^2 (+ m_wx^2 in 3D), in that order.
vec2 footprint_p(LCOORD gx, LCOORD gy) {
    LCOORD sz = LCOORD(LOD_BASE_SIZE);
    precise LCOORD mx = gx * sz;
    precise LCOORD my = gy * sz;
    precise float px = mx.x * mx.x + mx.y * mx.y;
    precise float py = my.x * my.x + my.y * my.y;
#if DIMS == 3
    precise float px3 = px + mx.z * mx.z;
    precise float py3 = py + my.z * my.z;
    return vec2(px3, py3);
#else
    return vec2(px, py);
#endif
}

// Isotropic lambda from gradients: 0.5 log2(max(Px, Py)).
float grad_lambda(LCOORD gx, LCOORD gy) {
    vec2 p = footprint_p(gx, gy);
    float q = max(p.x, p.y);
    return q > 0.0 ? 0.5 * log2(q) : -64.0;
}

// Samples at uv with an explicit lod (LOD_SOURCE 0) or gradients gx, gy (LOD_SOURCE 1).
// A NaN input gives transparent black.
vec4 sample_lod(LCOORD uv, float lod, LCOORD gx, LCOORD gy) {
#if LOD_SOURCE == 0
    bool bad = isnan(lod);
    Selection s = select_levels(bad ? 0.0 : lod);
    vec4 v = sample_selected(uv, s);
#else
    bool bad = any(isnan(gx)) || any(isnan(gy));
    gx = bad ? LCOORD(0.0) : gx;
    gy = bad ? LCOORD(0.0) : gy;
#if !defined(ANISO)
    Selection s = select_levels(grad_lambda(gx, gy));
    vec4 v = sample_selected(uv, s);
#else
    vec2 p = footprint_p(gx, gy);
    float px = p.x;
    float py = p.y;
    bool x_major = px >= py;
    float pmax = x_major ? px : py;
    float pmin = x_major ? py : px;
    LCOORD major = x_major ? gx : gy;
    // ceil(eta): the least k with k^2 Pmin >= Pmax, at most ANISO (no division).
    uint probes = 1u;
    for (uint k = 1u; k < uint(ANISO); ++k) {
        precise float t = float(k * k) * pmin;
        probes = t < pmax ? k + 1u : probes;
    }
    precise float qa = pmax * LOD_INV_ANISO2;
    float q = max(pmin, qa);
    float lambda = q > 0.0 ? 0.5 * log2(q) : -64.0;
    Selection s = select_levels(lambda);
    precise float step = rcp_table(probes + 1u);
    precise vec4 acc = vec4(0.0);
    for (uint i = 1u; i <= probes; ++i) {
        precise float t = float(i) * step - 0.5;
        precise LCOORD c = uv + major * t;
        acc += sample_selected(c, s);
    }
    precise vec4 v = acc * rcp_table(probes);
#endif
#endif
    return bad ? vec4(0.0) : v;
}
