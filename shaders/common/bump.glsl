// Bump mapping (Blinn 1978) and tangent-space normal maps: the BUMP variant of
// shaders/raster_resolve.comp, included by common/raster_shade.glsl after unit_normal. The
// arithmetic is documented in src/params/bump.rs; the CPU twin is src/reference/bump.rs (the
// texel-space position in the same f32 steps, the rest in f64, held to bump::normal_bound).

layout(set = 0, binding = 13) uniform texture2D bump_map;
// Three per record (the records' vertex order): xyz interpolated like the normal, w the
// record's bitangent sign (+-1, the same on its three).
layout(set = 0, binding = 14, std430) readonly buffer Tangents { vec4 tangents[]; };
// Mirror of BumpBlock (src/params/bump.rs).
layout(set = 0, binding = 15, std430) readonly buffer BumpBlock {
    uint kind;
    uint width;
    uint height;
    uint flip;
    float scale;
    uint pad0;
    uint pad1;
    uint pad2;
} bump;

#define BUMP_HEIGHT 1u

// The pixel's interpolated tangent (xyz) and sign (w), set by the resolve pass before shade().
vec4 bump_tangent;

// Texel (x, y), repeat-wrapped (x >= -2n: the taps stay within two texels of the map), as
// t / 255 correctly rounded (the fetch's 8-bit code, then the exact quotient).
vec4 bump_texel(int x, int y) {
    uint ux = uint(x + 2 * int(bump.width)) % bump.width;
    uint uy = uint(y + 2 * int(bump.height)) % bump.height;
    uvec4 t = uvec4(round(texelFetch(bump_map, ivec2(ux, uy), 0) * 255.0));
    return unorm8_quotient(t, 0u);
}

// One axis's texel-space position of normalised coordinate s on n texels, the sampler's f32
// steps (texel centres): its fraction times n (flipped: n less that), less 1/2; j the texel
// at or below it, a the exact fraction above j.
void bump_axis(float s, uint n, bool flip, out int j, out float a) {
    float nf = float(n);
    float fs = floor(s);
    precise float f = s - fs;
    precise float r0 = f * nf;
    precise float r = flip ? nf - r0 : r0;
    precise float p = r - 0.5;
    float i0 = floor(p);
    precise float frac = p - i0;
    a = frac;
    j = int(i0);
}

// a + w (b - a): exactly a where b = a.
vec4 bump_lerp(vec4 a, vec4 b, float w) {
    precise vec4 r = a + w * (b - a);
    return r;
}

// The bilinear value with first texel (x, y) and fractions a.
vec4 bump_bilinear(int x, int y, vec2 a) {
    vec4 r0 = bump_lerp(bump_texel(x, y), bump_texel(x + 1, y), a.x);
    vec4 r1 = bump_lerp(bump_texel(x, y + 1), bump_texel(x + 1, y + 1), a.x);
    return bump_lerp(r0, r1, a.y);
}

// The shading normal from the unit normal n at sampled coordinate uv.
vec3 bump_normal(vec3 n, vec2 uv) {
    // A non-finite coordinate (an overflowing --uv-scale) reads no map: unperturbed.
    if (any(isnan(uv)) || any(isinf(uv))) return n;
    int jx, jy;
    float ax, ay;
    bump_axis(uv.x, bump.width, false, jx, ax);
    bump_axis(uv.y, bump.height, bump.flip != 0u, jy, ay);
    vec2 a = vec2(ax, ay);
    float gx = 0.0, gy = 0.0;
    if (bump.kind == BUMP_HEIGHT) {
        // Central differences of the bilinear height one texel either side (the offsets are
        // whole texels, so the fractions are the same).
        precise float dx = (bump_bilinear(jx + 1, jy, a).r - bump_bilinear(jx - 1, jy, a).r) * 0.5;
        precise float dy = (bump_bilinear(jx, jy + 1, a).r - bump_bilinear(jx, jy - 1, a).r) * 0.5;
        gx = dx;
        // Rows run against +v under the lower-left origin.
        gy = bump.flip != 0u ? -dy : dy;
        // A zero gradient (a constant map) is the unperturbed path, bit for bit.
        if (gx == 0.0 && gy == 0.0) return n;
    }
    // The tangent made orthogonal to n (Gram-Schmidt), and the bitangent.
    vec3 t = bump_tangent.xyz;
    precise float nt = dot(n, t);
    precise vec3 tp = t - n * nt;
    float l2 = dot(tp, tp);
    // No tangent frame (the tangent along the normal): unperturbed.
    if (!(l2 > 0.0)) return n;
    precise vec3 T = tp * inversesqrt(l2);
    precise vec3 B = bump_tangent.w * cross(n, T);
    if (bump.kind == BUMP_HEIGHT) {
        precise vec3 d = (bump.scale * gx) * T + (bump.scale * gy) * B;
        precise vec3 m = n - d;
        return unit_normal(m);
    }
    vec3 c = bump_bilinear(jx, jy, a).rgb;
    precise vec3 x = c * 2.0 - 1.0;
    precise vec3 m = T * (x.x * bump.scale) + B * (x.y * bump.scale) + n * x.z;
    return unit_normal(m);
}
