//! CPU reference for the noise feature, in f64, written from the spec.
//!
//! - [`improved`]: Ken Perlin's improved noise (2002), bit for bit his Java reference for seed 0
//!   (`noise(3.14, 42, 7) = 0.13691995878400012`).
//! - [`gradient`]: the seed's gradient-noise sum (Shirley's solid noise):
//!   `n(p) = sum over the 8 corners of w(u) w(v) w(w) (G . (u, v, w))`,
//!   `w(t) = 2|t|^3 - 3|t|^2 + 1`, `G = G[phi(i + phi(j + phi(k)))]`, 256 random unit gradients.
//! - fractal kinds ([`NoiseKind`]): fBm `sum_{i<N} gain^i n(lac^i p)`, turbulence
//!   `sum_{i<N} gain^i |n(lac^i p)|` (gain 1/2, lacunarity 2: the seed's `sum |n(2^i p)| / 2^i`),
//!   marble `sin(k p.x + a T(p))`, wood `frac(k |p.xy| + a T(p))`, clouds
//!   `smoothstep(lo, hi, fbm(p))`.
//! - [`simplex`]: 3D simplex noise with a table-free integer hash, `simdnoise` 3's "gradient"
//!   noise times 32, bit for bit; defined by its f32 operations (see [`BaseNoise::Simplex`]).
//! - 2D (`dims == 2`) is the plane `z = 0` of the 3D function, evaluated with four corners
//!   (equal to the 3D formula at `z = 0`, see the tests).
//! - Non-finite coordinates give 0.0 (on the GPU too): no hang, no out-of-range index.
//!
//! The second half, [`Tracked`] and [`gpu_error_bound`], is the error model of the GPU's f32
//! evaluation: the same operations in the same order, each carrying a bound on how far an f32
//! evaluation can be from the exact value. The tests hold the GPU to that bound.

use std::ops::{Add, Mul, Neg, Sub};

use crate::params::noise::{BaseNoise, NoiseKind, NoiseParams};

/// Ken Perlin's permutation (improved noise reference, 2002).
pub const PERLIN_PERMUTATION: [u8; 256] = [
    151, 160, 137, 91, 90, 15, 131, 13, 201, 95, 96, 53, 194, 233, 7, 225, 140, 36, 103, 30, 69,
    142, 8, 99, 37, 240, 21, 10, 23, 190, 6, 148, 247, 120, 234, 75, 0, 26, 197, 62, 94, 252, 219,
    203, 117, 35, 11, 32, 57, 177, 33, 88, 237, 149, 56, 87, 174, 20, 125, 136, 171, 168, 68, 175,
    74, 165, 71, 134, 139, 48, 27, 166, 77, 146, 158, 231, 83, 111, 229, 122, 60, 211, 133, 230,
    220, 105, 92, 41, 55, 46, 245, 40, 244, 102, 143, 54, 65, 25, 63, 161, 1, 216, 80, 73, 209, 76,
    132, 187, 208, 89, 18, 169, 200, 196, 135, 130, 116, 188, 159, 86, 164, 100, 109, 198, 173,
    186, 3, 64, 52, 217, 226, 250, 124, 123, 5, 202, 38, 147, 118, 126, 255, 82, 85, 212, 207, 206,
    59, 227, 47, 16, 58, 17, 182, 189, 28, 42, 223, 183, 170, 213, 119, 248, 152, 2, 44, 154, 163,
    70, 221, 153, 101, 155, 167, 43, 172, 9, 129, 22, 39, 253, 19, 98, 108, 110, 79, 113, 224, 232,
    178, 185, 112, 104, 218, 246, 97, 228, 251, 34, 242, 193, 238, 210, 144, 12, 191, 179, 162,
    241, 81, 51, 145, 235, 249, 14, 239, 107, 49, 192, 214, 31, 181, 199, 106, 157, 184, 84, 204,
    176, 115, 121, 50, 45, 127, 4, 150, 254, 138, 236, 205, 93, 222, 114, 67, 29, 24, 72, 243, 141,
    128, 195, 78, 66, 215, 61, 156, 180,
];

/// SplitMix64 (Steele, Lea, Flood 2014): the deterministic generator behind seeded tables.
struct SplitMix64(u64);

impl SplitMix64 {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [-1, 1) with 53 random bits.
    fn signed_unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }
}

/// The permutation for a seed: seed 0 is Perlin's table, any other seed a Fisher-Yates
/// shuffle of 0..=255 driven by SplitMix64 seeded with the seed.
pub fn permutation(seed: u32) -> [u8; 256] {
    if seed == 0 {
        return PERLIN_PERMUTATION;
    }
    let mut p: [u8; 256] = std::array::from_fn(|i| i as u8);
    let mut rng = SplitMix64(seed as u64);
    for i in (1..256).rev() {
        let j = (rng.next() % (i as u64 + 1)) as usize;
        p.swap(i, j);
    }
    p
}

/// The 256 unit gradients of the seed's gradient noise for a seed: uniform directions by
/// rejection from the unit ball (SplitMix64 seeded with `seed ^ 0x5EED_6AD5`), normalised, then
/// rounded to f32 so that the GPU and the reference use the very same vectors.
pub fn gradients(seed: u32) -> [[f32; 3]; 256] {
    let mut rng = SplitMix64((seed ^ 0x5EED_6AD5) as u64);
    std::array::from_fn(|_| loop {
        let v = [rng.signed_unit(), rng.signed_unit(), rng.signed_unit()];
        let r2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
        if r2 > 1e-4 && r2 <= 1.0 {
            let r = r2.sqrt();
            break [(v[0] / r) as f32, (v[1] / r) as f32, (v[2] / r) as f32];
        }
    })
}

/// The lookup tables of one seed: the doubled permutation and the gradients.
#[derive(Clone, Debug)]
pub struct NoiseTables {
    /// The seed the tables were made from.
    pub seed: u32,
    /// The permutation repeated twice (512 entries), as in Perlin's reference.
    pub perm: [u8; 512],
    /// Unit gradients of the seed's gradient noise (f32-exact values).
    pub grads: [[f32; 3]; 256],
}

impl NoiseTables {
    /// The tables for `seed` (see [`permutation`] and [`gradients`]).
    pub fn new(seed: u32) -> NoiseTables {
        let p = permutation(seed);
        NoiseTables {
            seed,
            perm: std::array::from_fn(|i| p[i & 255]),
            grads: gradients(seed),
        }
    }

    /// The doubled permutation as `u32`, the layout of the shaders' `Perm` buffer.
    pub fn perm_u32(&self) -> Vec<u32> {
        self.perm.iter().map(|&v| v as u32).collect()
    }

    /// The gradients as `vec4` (w = 0), the layout of the shaders' `Grads` buffer.
    pub fn grads_vec4(&self) -> Vec<[f32; 4]> {
        self.grads.iter().map(|g| [g[0], g[1], g[2], 0.0]).collect()
    }

    fn p(&self, i: usize) -> usize {
        self.perm[i] as usize
    }
}

/// Arithmetic the noise is written in once: plain `f64` (the reference) or [`Tracked`] (the
/// f32 error model). Constants passed to [`Real::lit`] are what the shader writes as literals.
pub trait Real:
    Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + Neg<Output = Self>
{
    /// A constant (the shader holds it as the nearest f32).
    fn lit(v: f64) -> Self;
    /// The exact value.
    fn value(self) -> f64;
    /// `|x|`.
    fn abs(self) -> Self;
    /// `x / y`.
    fn div(self, y: Self) -> Self;
    /// `sqrt(x)`, `x >= 0`.
    fn sqrt(self) -> Self;
    /// `clamp(x, 0, 1)`.
    fn clamp01(self) -> Self;
    /// `sin(x)`, x in radians (the shader range-reduces to turns first).
    fn sin(self) -> Self;
    /// `x - floor(x)`, a value modulo 1.
    fn fract(self) -> Self;
    /// Perlin's `lerp(t, a, b) = a + t (b - a)` (not GLSL's `mix`, which rounds differently).
    fn lerp(t: Self, a: Self, b: Self) -> Self {
        a + t * (b - a)
    }
}

impl Real for f64 {
    fn lit(v: f64) -> f64 {
        v
    }
    fn value(self) -> f64 {
        self
    }
    fn abs(self) -> f64 {
        f64::abs(self)
    }
    fn div(self, y: f64) -> f64 {
        self / y
    }
    fn sqrt(self) -> f64 {
        f64::sqrt(self)
    }
    fn clamp01(self) -> f64 {
        self.clamp(0.0, 1.0)
    }
    fn sin(self) -> f64 {
        f64::sin(self)
    }
    fn fract(self) -> f64 {
        self - self.floor()
    }
}

/// Perlin's `fade(t) = t^3 (t (6t - 15) + 10)`, his evaluation order.
fn fade<R: Real>(t: R) -> R {
    t * t * t * (t * (t * R::lit(6.0) - R::lit(15.0)) + R::lit(10.0))
}

/// Perlin's `lerp(t, a, b) = a + t (b - a)`.
fn lerp<R: Real>(t: R, a: R, b: R) -> R {
    R::lerp(t, a, b)
}

/// Perlin's `grad`: the dot product with one of 12 edge gradients, picked by the low 4 bits.
fn grad<R: Real>(hash: usize, x: R, y: R, z: R) -> R {
    let h = hash & 15;
    let u = if h < 8 { x } else { y };
    let v = if h < 4 {
        y
    } else if h == 12 || h == 14 {
        x
    } else {
        z
    };
    (if h & 1 == 0 { u } else { -u }) + (if h & 2 == 0 { v } else { -v })
}

/// `floor(x) mod 256`, the lattice index Perlin writes as `(int)floor(x) & 255` (identical
/// for |x| < 2^31; this form has no integer overflow for larger |x|).
fn lattice(x: f64) -> usize {
    x.floor().rem_euclid(256.0) as usize
}

/// Whether every coordinate is finite (non-finite input gives 0.0 on both sides).
fn finite<R: Real>(p: &[R]) -> bool {
    p.iter().all(|c| c.value().is_finite())
}

/// Perlin's improved noise at `(x, y, z)` with the tables' permutation. Non-finite input: 0.0.
pub fn improved<R: Real>(t: &NoiseTables, x: R, y: R, z: R) -> R {
    if !finite(&[x, y, z]) {
        return R::lit(0.0);
    }
    let (fx, fy, fz) = (x.value().floor(), y.value().floor(), z.value().floor());
    let (xi, yi, zi) = (lattice(fx), lattice(fy), lattice(fz));
    let (x, y, z) = (x - R::lit(fx), y - R::lit(fy), z - R::lit(fz));
    let (u, v, w) = (fade(x), fade(y), fade(z));
    let one = R::lit(1.0);
    let a = t.p(xi) + yi;
    let aa = t.p(a) + zi;
    let ab = t.p(a + 1) + zi;
    let b = t.p(xi + 1) + yi;
    let ba = t.p(b) + zi;
    let bb = t.p(b + 1) + zi;
    lerp(
        w,
        lerp(
            v,
            lerp(u, grad(t.p(aa), x, y, z), grad(t.p(ba), x - one, y, z)),
            lerp(
                u,
                grad(t.p(ab), x, y - one, z),
                grad(t.p(bb), x - one, y - one, z),
            ),
        ),
        lerp(
            v,
            lerp(
                u,
                grad(t.p(aa + 1), x, y, z - one),
                grad(t.p(ba + 1), x - one, y, z - one),
            ),
            lerp(
                u,
                grad(t.p(ab + 1), x, y - one, z - one),
                grad(t.p(bb + 1), x - one, y - one, z - one),
            ),
        ),
    )
}

/// Improved noise on the plane z = 0 with four corners (equal to `improved(x, y, 0)`, the
/// sign of a zero aside: at z = 0 the z-lerp returns its first operand exactly).
pub fn improved2<R: Real>(t: &NoiseTables, x: R, y: R) -> R {
    if !finite(&[x, y]) {
        return R::lit(0.0);
    }
    let (fx, fy) = (x.value().floor(), y.value().floor());
    let (xi, yi) = (lattice(fx), lattice(fy));
    let (x, y) = (x - R::lit(fx), y - R::lit(fy));
    let (u, v) = (fade(x), fade(y));
    let (one, z) = (R::lit(1.0), R::lit(0.0));
    let a = t.p(xi) + yi;
    let b = t.p(xi + 1) + yi;
    let (aa, ab, ba, bb) = (t.p(a), t.p(a + 1), t.p(b), t.p(b + 1));
    lerp(
        v,
        lerp(u, grad(t.p(aa), x, y, z), grad(t.p(ba), x - one, y, z)),
        lerp(
            u,
            grad(t.p(ab), x, y - one, z),
            grad(t.p(bb), x - one, y - one, z),
        ),
    )
}

/// The seed's weight `w(t) = 2|t|^3 - 3|t|^2 + 1` (for |t| <= 1).
fn shirley_weight<R: Real>(t: R) -> R {
    let a = t.abs();
    let a2 = a * a;
    R::lit(2.0) * (a2 * a) - R::lit(3.0) * a2 + R::lit(1.0)
}

/// One corner term `w(u) w(v) w(w) (G . (u, v, w))`.
fn shirley_corner<R: Real>(g: &[f32; 3], u: R, v: R, w: R) -> R {
    let weight = shirley_weight(u) * shirley_weight(v) * shirley_weight(w);
    let dot = R::lit(g[0] as f64) * u + R::lit(g[1] as f64) * v + R::lit(g[2] as f64) * w;
    weight * dot
}

/// The seed's gradient-noise sum (Shirley's solid noise) at `(x, y, z)`. Non-finite: 0.0.
/// Corners are summed in the order i, then j, then k, each from floor to floor + 1.
pub fn gradient<R: Real>(t: &NoiseTables, x: R, y: R, z: R) -> R {
    if !finite(&[x, y, z]) {
        return R::lit(0.0);
    }
    let (fx, fy, fz) = (x.value().floor(), y.value().floor(), z.value().floor());
    let (xi, yi, zi) = (lattice(fx), lattice(fy), lattice(fz));
    let (x, y, z) = (x - R::lit(fx), y - R::lit(fy), z - R::lit(fz));
    let mut sum = R::lit(0.0);
    for di in 0..2 {
        let u = x - R::lit(di as f64);
        for dj in 0..2 {
            let v = y - R::lit(dj as f64);
            for dk in 0..2 {
                let w = z - R::lit(dk as f64);
                let h = t.p(xi + di + t.p(yi + dj + t.p(zi + dk)));
                sum = sum + shirley_corner(&t.grads[h], u, v, w);
            }
        }
    }
    sum
}

/// The gradient-noise sum on the plane z = 0 with four corners (equal to `gradient(x, y, 0)`:
/// the k + 1 corners have weight w(-1) = 0 exactly).
pub fn gradient2<R: Real>(t: &NoiseTables, x: R, y: R) -> R {
    if !finite(&[x, y]) {
        return R::lit(0.0);
    }
    let (fx, fy) = (x.value().floor(), y.value().floor());
    let (xi, yi) = (lattice(fx), lattice(fy));
    let (x, y) = (x - R::lit(fx), y - R::lit(fy));
    let z = R::lit(0.0);
    let mut sum = R::lit(0.0);
    for di in 0..2 {
        let u = x - R::lit(di as f64);
        for dj in 0..2 {
            let v = y - R::lit(dj as f64);
            let h = t.p(xi + di + t.p(yi + dj + t.p(0)));
            sum = sum + shirley_corner(&t.grads[h], u, v, z);
        }
    }
    sum
}

/// `simdnoise`'s lattice primes, x, y, z.
const SIMPLEX_PRIMES: [i32; 3] = [1619, 31337, 6791];
/// The skew and unskew factors of the 3D simplex lattice, as f32 constants.
const SIMPLEX_F3: f32 = 1.0 / 3.0;
const SIMPLEX_G3: f32 = 1.0 / 6.0;

/// An integral f32 as x86's `cvtps_epi32` converts it: out of the i32 range, `i32::MIN`.
fn simplex_int(f: f32) -> i32 {
    if f.abs() < 2_147_483_648.0 {
        f as i32
    } else {
        i32::MIN
    }
}

/// The f32 arithmetic of [`simplex_eval`]: IEEE (subnormals kept), or a flush-to-zero device's
/// (every subnormal result becomes a zero of its sign).
#[derive(Clone, Copy)]
struct F32Ops {
    flush: bool,
}

impl F32Ops {
    fn r(self, v: f32) -> f32 {
        if self.flush && v != 0.0 && v.abs() < f32::MIN_POSITIVE {
            0.0f32.copysign(v)
        } else {
            v
        }
    }
    fn add(self, a: f32, b: f32) -> f32 {
        self.r(a + b)
    }
    fn sub(self, a: f32, b: f32) -> f32 {
        self.r(a - b)
    }
    fn mul(self, a: f32, b: f32) -> f32 {
        self.r(a * b)
    }
}

/// `simdnoise`'s `grad3d`: an integer hash of the corner (its primed lattice coordinates and
/// the seed), whose bits pick one of 12 edge gradients (u, v and their signs).
fn simplex_grad(o: F32Ops, seed: i32, c: [i32; 3], x: f32, y: f32, z: f32) -> f32 {
    let mut h = c[0] ^ seed;
    h ^= c[1];
    h ^= c[2];
    h = h.wrapping_mul(h).wrapping_mul(60493).wrapping_mul(h);
    h ^= h >> 13;
    let h13 = h & 13;
    let u = if h13 < 8 { x } else { y };
    let v = if h13 < 2 {
        y
    } else if h13 == 12 {
        x
    } else {
        z
    };
    let su = f32::from_bits(u.to_bits() ^ ((h as u32) << 31));
    let sv = f32::from_bits(v.to_bits() ^ (((h & 2) as u32) << 30));
    o.add(su, sv)
}

/// [`simplex`] with the arithmetic `o`: `simdnoise`'s `simplex_3d` operation for operation.
fn simplex_eval(seed: i32, p: [f32; 3], o: F32Ops) -> f32 {
    if !p.iter().all(|c| c.is_finite()) {
        return 0.0;
    }
    // Subnormal coordinates read as +0 on both sides (the shader too), so that a device
    // that flushes its inputs agrees.
    let [x, y, z] = p.map(|c| if c.abs() < f32::MIN_POSITIVE { 0.0 } else { c });
    let f = o.mul(SIMPLEX_F3, o.add(o.add(x, y), z));
    let (xs, ys, zs) = (
        o.add(x, f).floor(),
        o.add(y, f).floor(),
        o.add(z, f).floor(),
    );
    let [px, py, pz] = SIMPLEX_PRIMES;
    let i = simplex_int(xs).wrapping_mul(px);
    let j = simplex_int(ys).wrapping_mul(py);
    let k = simplex_int(zs).wrapping_mul(pz);
    let g = o.mul(SIMPLEX_G3, o.add(o.add(xs, ys), zs));
    let x0 = o.sub(x, o.sub(xs, g));
    let y0 = o.sub(y, o.sub(ys, g));
    let z0 = o.sub(z, o.sub(zs, g));
    // The simplex: the order of x0, y0, z0 picks the second and third corners.
    let (xy, yz, xz) = (x0 >= y0, y0 >= z0, x0 >= z0);
    let c1 = [xy && xz, !xy && yz, !xz && !yz];
    let c2 = [xy || xz, !xy || yz, !(xz && yz)];
    let one = |b: bool| if b { 1.0f32 } else { 0.0 };
    let prime = |b: bool, p: i32| if b { p } else { 0 };
    let corner = |d: [bool; 3], off: f32| {
        [
            o.add(o.sub(x0, one(d[0])), off),
            o.add(o.sub(y0, one(d[1])), off),
            o.add(o.sub(z0, one(d[2])), off),
        ]
    };
    let q1 = corner(c1, SIMPLEX_G3);
    let q2 = corner(c2, SIMPLEX_F3);
    let g33 = 3.0f32 / 6.0 - 1.0;
    let q3 = [o.add(x0, g33), o.add(y0, g33), o.add(z0, g33)];
    let lattice = |d: [bool; 3]| {
        [
            i.wrapping_add(prime(d[0], px)),
            j.wrapping_add(prime(d[1], py)),
            k.wrapping_add(prime(d[2], pz)),
        ]
    };
    // One corner's term (t^2)^2 (g . d) with t = 0.6 - |d|^2, and whether t >= 0.
    let term = |c: [i32; 3], q: [f32; 3]| {
        let t = o.sub(
            o.sub(o.sub(0.6, o.mul(q[0], q[0])), o.mul(q[1], q[1])),
            o.mul(q[2], q[2]),
        );
        let t2 = o.mul(t, t);
        let v = o.mul(o.mul(t2, t2), simplex_grad(o, seed, c, q[0], q[1], q[2]));
        if t >= 0.0 {
            v
        } else {
            0.0
        }
    };
    let v0 = term([i, j, k], [x0, y0, z0]);
    let v1 = term(lattice(c1), q1);
    let v2 = term(lattice(c2), q2);
    let v3 = term(lattice([true; 3]), q3);
    let sum = o.add(o.add(o.add(v3, v2), v1), v0);
    o.mul(sum, 32.0)
}

/// 3D simplex noise at the f32 point `p` with the hash seed `seed`: `simdnoise` 3's
/// `simplex_3d(x, y, z, seed)` times 32 (exact, a power of two), bit for bit, with IEEE
/// subnormals. Non-finite coordinates give 0, subnormal ones read as 0.
pub fn simplex(seed: i32, p: [f32; 3]) -> f32 {
    simplex_eval(seed, p, F32Ops { flush: false })
}

/// How far a device that flushes subnormal results to zero (lavapipe does; Vulkan allows it)
/// can be from [`simplex`] at `p`: the two evaluations' difference, 0 unless an intermediate
/// result is subnormal.
pub fn simplex_flush_slack(seed: i32, p: [f32; 3]) -> f64 {
    let ftz = simplex_eval(seed, p, F32Ops { flush: true });
    (simplex(seed, p) as f64 - ftz as f64).abs()
}

/// The simplex hash seed of a table seed (its bits).
pub fn simplex_seed(t: &NoiseTables) -> i32 {
    t.seed as i32
}

/// The point a `dims`-dimensional simplex noise reads at `p` (z = 0 in 2D).
fn simplex_point(dims: u32, p: [f32; 3]) -> [f32; 3] {
    [p[0], p[1], if dims == 2 { 0.0 } else { p[2] }]
}

/// [`simplex`] at the f32 point `p` of a `dims`-dimensional noise (z = 0 in 2D).
pub fn simplex_at(t: &NoiseTables, dims: u32, p: [f32; 3]) -> f32 {
    simplex(simplex_seed(t), simplex_point(dims, p))
}

/// One octave of the base noise at `p` (z ignored when `dims == 2`). The simplex base is
/// evaluated at `p` rounded to f32 (its definition; see [`BaseNoise::Simplex`]).
pub fn base_noise<R: Real>(t: &NoiseTables, base: BaseNoise, dims: u32, p: [R; 3]) -> R {
    match (base, dims) {
        (BaseNoise::Improved, 2) => improved2(t, p[0], p[1]),
        (BaseNoise::Improved, _) => improved(t, p[0], p[1], p[2]),
        (BaseNoise::Gradient, 2) => gradient2(t, p[0], p[1]),
        (BaseNoise::Gradient, _) => gradient(t, p[0], p[1], p[2]),
        (BaseNoise::Simplex, _) => R::lit(simplex_at(t, dims, p.map(|c| c.value() as f32)) as f64),
    }
}

/// The base a kind sums: Perlin and Gradient are their own base, fractal kinds read `base`.
pub fn kind_base(params: &NoiseParams) -> anyhow::Result<BaseNoise> {
    Ok(match params.noise_kind()? {
        NoiseKind::Perlin => BaseNoise::Improved,
        NoiseKind::Gradient => BaseNoise::Gradient,
        NoiseKind::Simplex => BaseNoise::Simplex,
        _ => params.base_noise()?,
    })
}

/// Combines octaves into the kind's value. `octave(i)` returns `(gain^i, n(lac^i p))`;
/// `px`, `py` are the (unscaled) coordinates marble and wood read.
fn combine<R: Real>(
    params: &NoiseParams,
    kind: NoiseKind,
    px: R,
    py: R,
    mut octave: impl FnMut(u32) -> (R, R),
) -> R {
    let octaves = params.effective_octaves();
    let fractal = |octave: &mut dyn FnMut(u32) -> (R, R), absolute: bool| {
        let mut sum = R::lit(0.0);
        for i in 0..octaves {
            let (amp, n) = octave(i);
            sum = sum + amp * if absolute { n.abs() } else { n };
        }
        sum
    };
    match kind {
        NoiseKind::Perlin | NoiseKind::Gradient | NoiseKind::Simplex => octave(0).1,
        NoiseKind::Fbm => fractal(&mut octave, false),
        NoiseKind::Turbulence => fractal(&mut octave, true),
        NoiseKind::Marble => {
            let t = fractal(&mut octave, true);
            (R::lit(params.frequency as f64) * px + R::lit(params.amplitude as f64) * t).sin()
        }
        NoiseKind::Wood => {
            let t = fractal(&mut octave, true);
            let r = (px * px + py * py).sqrt();
            (R::lit(params.frequency as f64) * r + R::lit(params.amplitude as f64) * t).fract()
        }
        NoiseKind::Clouds => {
            let f = fractal(&mut octave, false);
            let lo = R::lit(params.cloud_lo as f64);
            let hi = R::lit(params.cloud_hi as f64);
            let s = (f - lo).div(hi - lo).clamp01();
            s * s * (R::lit(3.0) - R::lit(2.0) * s)
        }
    }
}

/// The coordinates a noise of `dims` dimensions reads (z is ignored in 2D).
fn axes(dims: u32) -> usize {
    if dims == 2 {
        2
    } else {
        3
    }
}

/// The noise value of `params`' kind at noise coordinates `p` (f64 throughout).
/// Coordinates that are not all finite (x, y, and z in 3D) give 0.0. `params` must pass [`NoiseParams::validate`].
pub fn evaluate(params: &NoiseParams, t: &NoiseTables, p: [f64; 3]) -> f64 {
    let (Ok(kind), Ok(base)) = (params.noise_kind(), kind_base(params)) else {
        return 0.0;
    };
    if !p[..axes(params.dims)].iter().all(|c| c.is_finite()) {
        return 0.0;
    }
    let (gain, lac) = (params.gain as f64, params.lacunarity as f64);
    let freqs = params.shader_frequencies();
    combine(params, kind, p[0], p[1], |i| {
        let n = if base == BaseNoise::Simplex {
            // At the shader's f32 octave point: p in f32 times the f32 frequency.
            let q = p.map(|c| c as f32 * freqs[i as usize]);
            simplex_at(t, params.dims, q) as f64
        } else {
            let f = lac.powi(i as i32);
            base_noise(t, base, params.dims, [p[0] * f, p[1] * f, p[2] * f])
        };
        (gain.powi(i as i32), n)
    })
}

/// Exact noise coordinates of grid sample `(i, j, k)`: `origin + (index + 0.5) * step`.
pub fn grid_point(params: &NoiseParams, i: u32, j: u32, k: u32) -> [f64; 3] {
    let o = params.origin.map(|v| v as f64);
    let s = params.step.map(|v| v as f64);
    [
        o[0] + (i as f64 + 0.5) * s[0],
        o[1] + (j as f64 + 0.5) * s[1],
        o[2] + (k as f64 + 0.5) * s[2],
    ]
}

/// The coordinates the shader computes for grid sample `(i, j, k)`: the same formula in f32,
/// each operation rounded (the shader marks it `precise`, so nothing is fused).
pub fn grid_point_f32(params: &NoiseParams, i: u32, j: u32, k: u32) -> [f32; 3] {
    let o = params.origin;
    let s = params.step;
    [
        o[0] + (i as f32 + 0.5) * s[0],
        o[1] + (j as f32 + 0.5) * s[1],
        o[2] + (k as f32 + 0.5) * s[2],
    ]
}

/// Every grid sample, x fastest, then y, then z (the GPU output's layout).
pub fn evaluate_grid(params: &NoiseParams, t: &NoiseTables) -> Vec<f64> {
    let mut out = Vec::with_capacity(params.sample_count() as usize);
    for k in 0..params.depth {
        for j in 0..params.height {
            for i in 0..params.width {
                // The simplex base is defined at the shader's f32 grid points.
                let p = if kind_base(params).ok() == Some(BaseNoise::Simplex) {
                    grid_point_f32(params, i, j, k).map(|c| c as f64)
                } else {
                    grid_point(params, i, j, k)
                };
                out.push(evaluate(params, t, p));
            }
        }
    }
    out
}

// ---------------------------------------------------------------------------------------------
// The error model of the GPU's f32 evaluation.
// ---------------------------------------------------------------------------------------------

/// Unit roundoff of f32 round-to-nearest, plus the f64 reference's own (2^-50 covers it).
const U: f64 = 1.0 / 16_777_216.0 + 1.0 / 1_125_899_906_842_624.0;
/// Absolute slack per operation for f32 subnormals flushed to zero (lavapipe may flush).
const TINY: f64 = 2.4e-38;

/// A value with a bound on its f32 evaluation error: `v` is the exact value, and an f32
/// evaluation of the same operations in the same order (each correctly rounded, or fused,
/// which only rounds less) lies within `e` of it. Running error analysis (Wilkinson):
/// `fl(a op b) = (a op b)(1 + d)`, `|d| <= 2^-24`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tracked {
    /// Exact value.
    pub v: f64,
    /// Bound on |f32 evaluation - v|.
    pub e: f64,
}

impl Tracked {
    /// A value the GPU holds exactly.
    pub fn exact(v: f64) -> Tracked {
        Tracked { v, e: 0.0 }
    }

    /// The result of one correctly rounded f32 operation (Vulkan: add, sub, mul) whose exact
    /// result is `v` and whose inputs carry `propagated`. Exact inputs with an f32-representable
    /// result round to that result exactly (e.g. `x - floor(x)`, `t - 1`).
    fn rounded(v: f64, propagated: f64) -> Tracked {
        if propagated == 0.0 && (v as f32) as f64 == v {
            return Tracked { v, e: 0.0 };
        }
        Tracked {
            v,
            e: propagated * (1.0 + U) + U * v.abs() + TINY,
        }
    }
}

impl Add for Tracked {
    type Output = Tracked;
    fn add(self, o: Tracked) -> Tracked {
        Tracked::rounded(self.v + o.v, self.e + o.e)
    }
}

impl Sub for Tracked {
    type Output = Tracked;
    fn sub(self, o: Tracked) -> Tracked {
        Tracked::rounded(self.v - o.v, self.e + o.e)
    }
}

impl Mul for Tracked {
    type Output = Tracked;
    fn mul(self, o: Tracked) -> Tracked {
        let prop = self.v.abs() * o.e + o.v.abs() * self.e + self.e * o.e;
        Tracked::rounded(self.v * o.v, prop)
    }
}

impl Neg for Tracked {
    type Output = Tracked;
    fn neg(self) -> Tracked {
        Tracked {
            v: -self.v,
            e: self.e,
        }
    }
}

/// Vulkan's precision for f32 division: 2.5 ULP (relative 5 * 2^-24).
const DIV_ULP_REL: f64 = 5.0 / 16_777_216.0;
/// Vulkan's precision for f32 `sqrt`: inherited from `1 / inversesqrt` (2 + 2.5 ULP), taken as
/// 5 ULP (relative 10 * 2^-24).
const SQRT_ULP_REL: f64 = 10.0 / 16_777_216.0;

impl Real for Tracked {
    fn lit(v: f64) -> Tracked {
        Tracked {
            v,
            e: (v - (v as f32) as f64).abs(),
        }
    }
    fn value(self) -> f64 {
        self.v
    }
    fn abs(self) -> Tracked {
        Tracked {
            v: self.v.abs(),
            e: self.e,
        }
    }
    fn div(self, y: Tracked) -> Tracked {
        let v = self.v / y.v;
        let denom = y.v.abs() - y.e;
        if denom <= 0.0 {
            return Tracked {
                v,
                e: f64::INFINITY,
            };
        }
        let prop = (self.e + v.abs() * y.e) / denom;
        Tracked {
            v,
            e: prop + DIV_ULP_REL * (v.abs() + prop) + TINY,
        }
    }
    fn sqrt(self) -> Tracked {
        let v = self.v.max(0.0).sqrt();
        let lo = (self.v - self.e).max(0.0).sqrt();
        // |sqrt a - sqrt b| <= |a - b| / (sqrt a + sqrt b) and <= sqrt |a - b|.
        let prop = if v + lo > 0.0 {
            (self.e / (v + lo)).min(self.e.sqrt())
        } else {
            self.e.sqrt()
        };
        Tracked {
            v,
            e: prop + SQRT_ULP_REL * (v + prop) + TINY,
        }
    }
    fn clamp01(self) -> Tracked {
        Tracked {
            v: self.v.clamp(0.0, 1.0),
            e: self.e,
        }
    }
    fn sin(self) -> Tracked {
        // The shader: s = x * f32(1/2pi); r = s - floor(s), folded to a quarter wave, then an
        // odd polynomial. Folding is exact and continuous, so the error in turns is that of s
        // plus the rounding of s - floor(s) (<= u, |r| <= 1); sin(2 pi r) has slope <= 2 pi.
        let s = self * Tracked::lit(1.0 / std::f64::consts::TAU);
        let turns_err = s.e + U;
        Tracked {
            v: self.v.sin(),
            e: std::f64::consts::TAU * turns_err + sin_poly_error(),
        }
    }
    fn lerp(t: Tracked, a: Tracked, b: Tracked) -> Tracked {
        // a^ + t^ (b^ - a^) = a + t (b - a) + (1 - t) ea + t eb + et (b - a) + et (eb - ea):
        // errors propagate like the interpolation itself, not like a sum. Then the roundings
        // of b - a (scaled by t), of t * (b - a), and of the final sum.
        let v = a.v + t.v * (b.v - a.v);
        let prop =
            (1.0 - t.v).abs() * a.e + t.v.abs() * b.e + t.e * (b.v - a.v).abs() + t.e * (a.e + b.e);
        let dmag = (b.v - a.v).abs() + a.e + b.e;
        let tmag = t.v.abs() + t.e;
        let inner = prop + tmag * dmag * U * (2.0 + U);
        Tracked {
            v,
            e: inner * (1.0 + U) + U * v.abs() + 3.0 * TINY,
        }
    }
    fn fract(self) -> Tracked {
        // Modulo 1: floor's jumps are whole turns; x - floor(x) rounds by at most u.
        Tracked {
            v: self.v - self.v.floor(),
            e: self.e + U,
        }
    }
}

/// Coefficients of the shader's `sin(pi/2 * y)` on [-1, 1]: the Taylor series to y^13
/// (`(-1)^k (pi/2)^(2k+1) / (2k+1)!`), highest last. The same values are in `common/noise.glsl`.
pub fn sin_poly_coefficients() -> [f64; 7] {
    let h = std::f64::consts::FRAC_PI_2;
    let mut c = [0.0; 7];
    let mut term = h;
    for (k, ck) in c.iter_mut().enumerate() {
        *ck = term;
        let n = 2 * k as i32 + 2;
        term *= -h * h / (n as f64 * (n + 1) as f64);
    }
    c
}

/// Bound on |shader polynomial (f32) - sin(pi/2 y)| for exact |y| <= 1: the Taylor remainder
/// `(pi/2)^15 / 15!` plus a running error bound of the f32 Horner evaluation, taken at |y| = 1
/// with |coefficients| (every term of that bound grows with |y|).
pub fn sin_poly_error() -> f64 {
    let c = sin_poly_coefficients();
    let h = std::f64::consts::FRAC_PI_2;
    let remainder = h.powi(15) / (1..=15).map(|n| n as f64).product::<f64>();
    let y = Tracked::exact(1.0);
    let y2 = y * y;
    let mut q = Tracked::lit(c[6].abs());
    for ck in c[..6].iter().rev() {
        q = Tracked::lit(ck.abs()) + y2 * q;
    }
    (y * q).e + remainder
}

/// Per-axis Lipschitz constant of one octave of the base noise: a bound on |dn/dx|.
///
/// Improved noise: `dn/dx = fade'(fx) (b1 - b0) + lerp of g_x`, where b0, b1 are the yz-
/// interpolated corner dots on the two x-planes. `|g . d| <= |dx| + |dy| + |dz|`; the weighted
/// sums give `|b1 - b0| <= 1 + 2 * 0.5 + 2 * 0.5 = 3` (2 in the plane z = 0), `fade' <= 1.875`,
/// `|g_x| <= 1`: 1.875 * 3 + 1 = 6.625 (2D: 4.75). The seed's noise: its weights sum to 1,
/// `w' <= 1.5`, `|G| = 1`: 1.5 * 3 + 1 = 5.5 (2D: 4). Times 1 + 1e-6 for the f32 gradients.
pub fn lipschitz(base: BaseNoise, dims: u32) -> f64 {
    let l = match (base, dims) {
        (BaseNoise::Improved, 2) => 4.75,
        (BaseNoise::Improved, _) => 6.625,
        (BaseNoise::Gradient, 2) => 4.0,
        (BaseNoise::Gradient, _) => 5.5,
        // Not continuous (the kernels reach past their simplices): no bound at all.
        (BaseNoise::Simplex, _) => return f64::INFINITY,
    };
    l * (1.0 + 1e-6)
}

/// One octave's value with its bound: the exact noise at `exact`, the shader evaluating at its
/// own f32 point `gpu`. Bound = running error at `gpu` + Lipschitz * |exact - gpu|_1.
fn octave_tracked(
    t: &NoiseTables,
    base: BaseNoise,
    dims: u32,
    exact: [f64; 3],
    gpu: [f32; 3],
) -> Tracked {
    let v = base_noise(t, base, dims, exact);
    let axes = axes(dims);
    if !gpu[..axes].iter().all(|c| c.is_finite()) {
        // The shader returns 0 for what overflowed f32: no accuracy claim there.
        return Tracked {
            v,
            e: if exact[..axes].iter().all(|c| c.is_finite()) {
                f64::INFINITY
            } else {
                0.0
            },
        };
    }
    if base == BaseNoise::Simplex {
        // Defined at the shader's own f32 point: the value there, and a flushing device's
        // slack; nothing for the shift from `exact`.
        return Tracked {
            v: simplex_at(t, dims, gpu) as f64,
            e: simplex_flush_slack(simplex_seed(t), simplex_point(dims, gpu)),
        };
    }
    let at_gpu = base_noise(t, base, dims, gpu.map(|c| Tracked::exact(c as f64)));
    let shift: f64 = (0..axes).map(|a| (exact[a] - gpu[a] as f64).abs()).sum();
    Tracked {
        v,
        e: at_gpu.e + lipschitz(base, dims) * shift,
    }
}

/// The bound on |GPU value - [`evaluate`]| at one sample: the exact coordinates `exact` and the
/// f32 coordinates the shader works from, `gpu` (the f32 rounding of a point, or
/// [`grid_point_f32`]). Follows the shader's operations: octave points `p * f_i` with
/// `f_{i+1} = f_i * lacunarity` and amplitudes `a_{i+1} = a_i * gain` in f32.
/// Returns `(reference value, bound)`.
pub fn gpu_error_bound(
    params: &NoiseParams,
    t: &NoiseTables,
    exact: [f64; 3],
    gpu: [f32; 3],
) -> (f64, f64) {
    bound_near(params, t, exact, gpu, 0.0)
}

/// [`gpu_error_bound`] where the shader's f32 coordinates are not known exactly but lie
/// within `radius` (per axis) of `exact`, as an interpolated position does (the rasterizer's
/// solid noise): the bound at the nominal f32 point, `exact` rounded, moved by up to `radius`
/// plus that rounding (`bound_near`). Returns `(reference value, bound)`.
pub fn gpu_error_bound_within(
    params: &NoiseParams,
    t: &NoiseTables,
    exact: [f64; 3],
    radius: f64,
) -> (f64, f64) {
    let nominal = exact.map(|c| c as f32);
    let rounding = (0..axes(params.dims))
        .map(|c| (exact[c] - nominal[c] as f64).abs())
        .fold(0.0, f64::max);
    bound_near(params, t, exact, nominal, radius + rounding)
}

/// The bound of [`gpu_error_bound`] at the shader's f32 point `gpu`, or, with `moved > 0`, at
/// any f32 point within `moved` (per axis) of it: per octave the Lipschitz constant times the
/// move (times the octave's f32 frequency, plus the product's roundings at both points), and
/// the running error of the evaluation at the larger of `gpu`'s and the sampled maximum
/// ([`ARITH_BOUND_IMPROVED`], [`ARITH_BOUND_GRADIENT`]), which the running error at a point
/// this close does not exceed.
fn bound_near(
    params: &NoiseParams,
    t: &NoiseTables,
    exact: [f64; 3],
    gpu: [f32; 3],
    moved: f64,
) -> (f64, f64) {
    let (Ok(kind), Ok(base)) = (params.noise_kind(), kind_base(params)) else {
        return (0.0, 0.0);
    };
    let axes = axes(params.dims);
    if !exact[..axes].iter().all(|c| c.is_finite()) {
        return (0.0, 0.0);
    }
    let arith = match base {
        BaseNoise::Improved => ARITH_BOUND_IMPROVED,
        BaseNoise::Gradient => ARITH_BOUND_GRADIENT,
        BaseNoise::Simplex => 0.0,
    };
    let (gain, lac) = (params.gain as f64, params.lacunarity as f64);
    let dims = params.dims;
    let (mut f32_freq, mut f32_amp) = (1.0f32, 1.0f32);
    let shifted = |c: usize| Tracked {
        v: exact[c],
        e: (exact[c] - gpu[c] as f64).abs() + moved,
    };
    let out = combine(params, kind, shifted(0), shifted(1), |i| {
        let f = lac.powi(i as i32);
        let ex = [exact[0] * f, exact[1] * f, exact[2] * f];
        // Octave 0 reads the point itself (times 1.0, exact); later ones its f32 product.
        let g = gpu.map(|c| c * f32_freq);
        let mut n = octave_tracked(t, base, dims, ex, g);
        if moved > 0.0 {
            let dg = if i == 0 {
                moved
            } else {
                let big = (0..axes).map(|c| (g[c] as f64).abs()).fold(0.0, f64::max);
                let m = moved * f32_freq as f64;
                m * (1.0 + 2.0 * U) + 2.0 * U * (big + m)
            };
            n.e = n.e.max(arith) + lipschitz(base, dims) * axes as f64 * dg + TINY;
        }
        let a = gain.powi(i as i32);
        let amp = Tracked {
            v: a,
            e: (a - f32_amp as f64).abs(),
        };
        f32_freq *= params.lacunarity;
        f32_amp *= params.gain;
        (amp, n)
    });
    (out.v, out.e)
}

/// A closed-form bound on |GPU - reference| for one octave of the base noise with every
/// coordinate of magnitude <= `max_abs`: each f32 coordinate is off by at most half an ulp,
/// `ulp(M)/2 <= M * 2^-24`, through the Lipschitz constant on each axis, plus the arithmetic
/// (running error bound of the evaluation, at most [`ARITH_BOUND_IMPROVED`] /
/// [`ARITH_BOUND_GRADIENT`], asserted by the tests).
pub fn one_octave_bound(base: BaseNoise, dims: u32, max_abs: f64) -> f64 {
    let axes = if dims == 2 { 2.0 } else { 3.0 };
    let arith = match base {
        BaseNoise::Improved => ARITH_BOUND_IMPROVED,
        BaseNoise::Gradient => ARITH_BOUND_GRADIENT,
        BaseNoise::Simplex => 0.0,
    };
    lipschitz(base, dims) * axes * max_abs * (U - 1.0 / 1_125_899_906_842_624.0) + arith
}

/// Largest running error bound of one f32 improved-noise evaluation at an exact f32 point: the
/// maximum over 1.6e6 random points at magnitudes 0.01 to 1000 is 7.4e-6 (3D; 2D 5.8e-6),
/// taken with 35 % margin. The tests check the bounds they compute against it.
pub const ARITH_BOUND_IMPROVED: f64 = 1e-5;
/// The same for the seed's gradient noise (sampled maximum 4.3e-6).
pub const ARITH_BOUND_GRADIENT: f64 = 6e-6;

#[cfg(test)]
mod tests {
    use super::*;

    fn perlin(x: f64, y: f64, z: f64) -> f64 {
        improved(&NoiseTables::new(0), x, y, z)
    }

    #[test]
    fn perlin_table_is_a_permutation() {
        let mut seen = [false; 256];
        for &v in PERLIN_PERMUTATION.iter() {
            assert!(!seen[v as usize], "{v} twice");
            seen[v as usize] = true;
        }
        assert_eq!(&PERLIN_PERMUTATION[..6], &[151, 160, 137, 91, 90, 15]);
        assert_eq!(&PERLIN_PERMUTATION[253..], &[61, 156, 180]);
    }

    // 3.14 is Perlin's test point, not pi.
    #[allow(clippy::approx_constant)]
    #[test]
    fn known_values_bit_for_bit() {
        assert_eq!(
            perlin(3.14, 42.0, 7.0).to_bits(),
            0.13691995878400012f64.to_bits()
        );
        assert_eq!(
            perlin(-4.2, 10.0, 6.0).to_bits(),
            0.14208000000000043f64.to_bits()
        );
        assert_eq!(perlin(0.5, 0.5, 0.5).to_bits(), (-0.25f64).to_bits());
    }

    #[test]
    fn lattice_points_are_zero_and_non_finite_is_zero() {
        for p in [[0.0, 0.0, 0.0], [3.0, -7.0, 250.0], [1e6, 2.0, -3.0]] {
            assert_eq!(perlin(p[0], p[1], p[2]), 0.0);
        }
        let t = NoiseTables::new(0);
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            assert_eq!(improved(&t, bad, 0.5, 0.5), 0.0);
            assert_eq!(gradient(&t, 0.5, bad, 0.5), 0.0);
            assert_eq!(improved2(&t, 0.5, bad), 0.0);
            let p = NoiseParams {
                kind: NoiseKind::Marble as u32,
                octaves: 4,
                ..NoiseParams::default()
            };
            assert_eq!(evaluate(&p, &t, [0.3, 0.2, bad]), 0.0);
        }
    }

    #[test]
    fn lattice_matches_perlins_int_mask_in_int_range() {
        for x in [-1e9f64, -257.5, -1.0, -0.25, 0.0, 0.75, 255.9, 256.0, 1e9] {
            let java = (x.floor() as i64 & 255) as usize;
            assert_eq!(lattice(x), java, "x = {x}");
        }
    }

    #[test]
    fn range_on_random_points() {
        let t = NoiseTables::new(0);
        let mut rng = SplitMix64(7);
        let (mut lo, mut hi) = (0.0f64, 0.0f64);
        for _ in 0..20000 {
            let p = [0; 3].map(|_| rng.signed_unit() * 100.0);
            let n = improved(&t, p[0], p[1], p[2]);
            assert!(n.abs() <= 1.0363538, "{n} at {p:?}");
            lo = lo.min(n);
            hi = hi.max(n);
            let g = gradient(&t, p[0], p[1], p[2]);
            assert!(g.abs() <= 3.0f64.sqrt(), "gradient {g}");
        }
        assert!(lo < -0.7 && hi > 0.7, "[{lo}, {hi}]");
    }

    #[test]
    fn seeds_are_permutations_and_differ() {
        let a = permutation(1);
        let b = permutation(2);
        assert_ne!(a, b);
        assert_ne!(a, PERLIN_PERMUTATION);
        let mut s = a;
        s.sort();
        assert!(s.iter().enumerate().all(|(i, &v)| v as usize == i));
        assert_eq!(permutation(1), a, "deterministic");
        for g in gradients(3) {
            let r = (g[0] as f64).hypot(g[1] as f64).hypot(g[2] as f64);
            assert!((r - 1.0).abs() < 1e-6);
        }
    }

    #[test]
    fn plane_z0_is_the_3d_function() {
        let t = NoiseTables::new(5);
        let mut rng = SplitMix64(11);
        for _ in 0..2000 {
            let (x, y) = (rng.signed_unit() * 50.0, rng.signed_unit() * 50.0);
            assert_eq!(
                improved2(&t, x, y),
                improved(&t, x, y, 0.0),
                "at ({x}, {y})"
            );
            let (a, b) = (gradient2(&t, x, y), gradient(&t, x, y, 0.0));
            assert_eq!(a, b, "at ({x}, {y})");
        }
    }

    #[test]
    fn turbulence_is_the_seeds_corrected_sum() {
        let t = NoiseTables::new(0);
        let p = NoiseParams {
            kind: NoiseKind::Turbulence as u32,
            octaves: 5,
            ..NoiseParams::default()
        };
        let at = [1.3, -2.7, 0.4];
        let want: f64 = (0..5)
            .map(|i| {
                let f = 2f64.powi(i);
                improved(&t, at[0] * f, at[1] * f, at[2] * f).abs() / f
            })
            .sum();
        assert_eq!(evaluate(&p, &t, at), want);
    }

    /// The Lipschitz constants bound the finite differences seen on random points.
    #[test]
    fn lipschitz_bounds_finite_differences() {
        let t = NoiseTables::new(0);
        let mut rng = SplitMix64(3);
        let h = 1e-6;
        for base in [BaseNoise::Improved, BaseNoise::Gradient] {
            let mut seen = 0.0f64;
            for _ in 0..20000 {
                let p = [0; 3].map(|_| rng.signed_unit() * 20.0);
                for axis in 0..3 {
                    let mut q = p;
                    q[axis] += h;
                    let d = (base_noise(&t, base, 3, q) - base_noise(&t, base, 3, p)) / h;
                    seen = seen.max(d.abs());
                }
            }
            assert!(seen <= lipschitz(base, 3), "{base:?}: {seen}");
            assert!(
                seen > lipschitz(base, 3) / 4.0,
                "{base:?}: bound too loose, {seen}"
            );
        }
    }

    /// An f32 emulation of the shader's arithmetic stays within the tracked bound, and the
    /// bound is not vacuous: the f32 error reaches a visible fraction of it.
    #[test]
    fn tracked_bound_holds_for_an_f32_evaluation() {
        #[derive(Clone, Copy)]
        struct F(f32);
        impl Add for F {
            type Output = F;
            fn add(self, o: F) -> F {
                F(self.0 + o.0)
            }
        }
        impl Sub for F {
            type Output = F;
            fn sub(self, o: F) -> F {
                F(self.0 - o.0)
            }
        }
        impl Mul for F {
            type Output = F;
            fn mul(self, o: F) -> F {
                F(self.0 * o.0)
            }
        }
        impl Neg for F {
            type Output = F;
            fn neg(self) -> F {
                F(-self.0)
            }
        }
        impl Real for F {
            fn lit(v: f64) -> F {
                F(v as f32)
            }
            fn value(self) -> f64 {
                self.0 as f64
            }
            fn abs(self) -> F {
                F(self.0.abs())
            }
            fn div(self, y: F) -> F {
                F(self.0 / y.0)
            }
            fn sqrt(self) -> F {
                F(self.0.sqrt())
            }
            fn clamp01(self) -> F {
                F(self.0.clamp(0.0, 1.0))
            }
            fn sin(self) -> F {
                F(self.0.sin())
            }
            fn fract(self) -> F {
                F(self.0 - self.0.floor())
            }
        }
        let t = NoiseTables::new(0);
        let mut rng = SplitMix64(5);
        for base in [BaseNoise::Improved, BaseNoise::Gradient] {
            let (mut worst_ratio, mut worst_e) = (0.0f64, 0.0f64);
            for _ in 0..20000 {
                let p = [0; 3].map(|_| (rng.signed_unit() * 300.0) as f32);
                let f = base_noise(&t, base, 3, p.map(F)).0 as f64;
                let tr = base_noise(&t, base, 3, p.map(|c| Tracked::exact(c as f64)));
                let err = (f - tr.v).abs();
                assert!(err <= tr.e, "{base:?} at {p:?}: {err} > {}", tr.e);
                worst_ratio = worst_ratio.max(err / tr.e);
                worst_e = worst_e.max(tr.e);
            }
            assert!(worst_ratio > 0.02, "{base:?}: bound vacuous, {worst_ratio}");
            let arith = match base {
                BaseNoise::Improved => ARITH_BOUND_IMPROVED,
                BaseNoise::Gradient => ARITH_BOUND_GRADIENT,
                BaseNoise::Simplex => unreachable!("the simplex base has no running bound"),
            };
            assert!(
                worst_e <= arith,
                "{base:?}: running bound {worst_e} > {arith}"
            );
        }
    }

    #[test]
    fn sin_polynomial_error_is_small() {
        let e = sin_poly_error();
        assert!(e < 1e-6, "{e}");
        let c = sin_poly_coefficients();
        for y in [-1.0, -0.3, 0.0, 0.5, 1.0f64] {
            let y2 = y * y;
            let mut q = c[6];
            for ck in c[..6].iter().rev() {
                q = ck + y2 * q;
            }
            let want = (std::f64::consts::FRAC_PI_2 * y).sin();
            assert!((y * q - want).abs() < 1e-9, "y = {y}");
        }
    }

    #[test]
    fn closed_form_bound_grows_with_magnitude() {
        let b1 = one_octave_bound(BaseNoise::Improved, 3, 1.0);
        let b4 = one_octave_bound(BaseNoise::Improved, 3, 1e4);
        assert!(b1 < 2e-5 && b4 > 1e-3 && b4 < 2e-2, "{b1} {b4}");
    }
}

#[cfg(test)]
mod shader_constants {
    use super::*;

    /// The shader's sine polynomial and 1/(2 pi) are these very f32 values (bit patterns in
    /// `shaders/common/noise.glsl`).
    #[test]
    fn shader_holds_the_reference_constants() {
        let src = include_str!("../../shaders/common/noise.glsl");
        let mut bits: Vec<u32> = sin_poly_coefficients()
            .iter()
            .map(|&c| (c as f32).to_bits())
            .collect();
        bits.push(((1.0 / std::f64::consts::TAU) as f32).to_bits());
        // The simplex base's 1/3, 1/6 and 0.6.
        bits.extend([SIMPLEX_F3, SIMPLEX_G3, 0.6f32].map(f32::to_bits));
        for b in bits {
            let lit = format!("uintBitsToFloat(0x{b:08x}u)");
            assert!(src.contains(&lit), "shader lacks {lit}");
        }
    }
}

#[cfg(test)]
mod simplex_tests {
    use super::*;

    /// Points over several scales (including negative and lattice-aligned ones).
    fn points(n: usize, scale: f64, seed: u64) -> Vec<[f32; 3]> {
        let mut rng = SplitMix64(seed);
        let mut v: Vec<[f32; 3]> = (0..n)
            .map(|_| [0; 3].map(|_| (rng.signed_unit() * scale) as f32))
            .collect();
        v.extend([[0.0, 0.0, 0.0], [1.0, -2.0, 3.0], [-0.5, 0.25, 7.0]]);
        v
    }

    /// The reference is `simdnoise`'s simplex_3d times 32, bit for bit: its scalar path (its
    /// integer conversion saturates, so |p| < 2^31 there) and, where the CPU has it, its AVX2
    /// path, which this project's benchmark runs against.
    #[cfg(feature = "cli")]
    #[test]
    fn simplex_is_simdnoise_times_32_bit_for_bit() {
        for seed in [0i32, 1, 1337, -5] {
            for (scale, s) in [(2.0, 1u64), (300.0, 2), (1.0e5, 3)] {
                for p in points(4000, scale, s) {
                    // SAFETY: the scalar path has no target-feature requirement.
                    let want = unsafe { simdnoise::scalar::simplex_3d(p[0], p[1], p[2], seed) };
                    let got = simplex(seed, p);
                    assert_eq!(
                        got.to_bits(),
                        (want * 32.0).to_bits(),
                        "seed {seed} at {p:?}"
                    );
                }
            }
        }
        #[cfg(target_arch = "x86_64")]
        if is_x86_feature_detected!("avx2") {
            use std::arch::x86_64::{_mm256_loadu_ps, _mm256_storeu_ps};
            let pts = points(4096, 1.0e3, 9);
            for chunk in pts.chunks_exact(8) {
                let lane = |a: usize| -> [f32; 8] { std::array::from_fn(|l| chunk[l][a]) };
                let (xs, ys, zs) = (lane(0), lane(1), lane(2));
                let mut out = [0.0f32; 8];
                // SAFETY: AVX2 is present (detected above); the loads and the store are of
                // 8-float arrays.
                unsafe {
                    let v = simdnoise::avx2::simplex_3d(
                        _mm256_loadu_ps(xs.as_ptr()),
                        _mm256_loadu_ps(ys.as_ptr()),
                        _mm256_loadu_ps(zs.as_ptr()),
                        42,
                    );
                    _mm256_storeu_ps(out.as_mut_ptr(), v);
                }
                for (p, w) in chunk.iter().zip(out) {
                    assert_eq!(simplex(42, *p).to_bits(), (w * 32.0).to_bits(), "{p:?}");
                }
            }
        }
    }

    /// The seed changes the field, its range is about [-1, 1], and non-finite input gives 0.
    #[test]
    fn simplex_range_seed_and_non_finite() {
        let pts = points(20000, 50.0, 4);
        let (mut lo, mut hi, mut differ) = (0.0f32, 0.0f32, 0);
        for p in &pts {
            let v = simplex(3, *p);
            lo = lo.min(v);
            hi = hi.max(v);
            differ += usize::from(v != simplex(4, *p));
        }
        assert!(lo > -1.1 && hi < 1.1 && lo < -0.6 && hi > 0.6, "{lo} {hi}");
        assert!(differ > pts.len() * 9 / 10, "{differ}");
        for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
            assert_eq!(simplex(0, [bad, 1.0, 2.0]), 0.0);
            assert_eq!(simplex(0, [1.0, 2.0, bad]), 0.0);
        }
        // Huge but finite coordinates convert to i32::MIN, as x86 does: no panic.
        assert!(simplex(0, [3.0e9, -3.0e9, 1.0e20]).is_finite());
    }

    /// A flushing device differs only where an intermediate is subnormal: nowhere on ordinary
    /// points, and near the origin (a corner term of about 1e-39) by a subnormal-sized amount.
    #[test]
    fn simplex_flush_slack_is_zero_but_for_subnormals() {
        for p in points(5000, 100.0, 5) {
            assert_eq!(simplex_flush_slack(7, p), 0.0, "{p:?}");
        }
        let near = [3.0e-38f32; 3];
        let slack = simplex_flush_slack(7, near);
        assert!(slack > 0.0 && slack < 2f64.powi(-100), "{slack}");
        // Subnormal coordinates read as zero.
        assert_eq!(simplex(7, [1.0e-40, -1.0e-41, 0.0]), simplex(7, [0.0; 3]));
    }

    /// The 2D noise is the plane z = 0, whatever z a point carries.
    #[test]
    fn simplex_2d_is_the_plane_z0() {
        let t = NoiseTables::new(5);
        for p in points(500, 20.0, 6) {
            assert_eq!(simplex_at(&t, 2, p), simplex(5, [p[0], p[1], 0.0]));
        }
    }
}
