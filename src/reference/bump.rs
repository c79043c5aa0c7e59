//! CPU twin of `shaders/common/bump.glsl`: the shading normal perturbed by a height map
//! (Blinn 1978) or a tangent-space normal map ([`crate::params::bump`] defines both). The
//! texel-space position is the shader's f32 steps (correctly rounded products and
//! differences, exact floors: the same texels and fractions on both sides); the bilinear
//! values, the gradient, the tangent frame and the perturbation are f64. [`normal_bound`]
//! bounds the GPU's f32 normal around this one.

use anyhow::Result;

use super::raster::{self as cpu, Frame, Shading};
use crate::params::bump::{Bump, BumpKind};
use crate::params::raster::{RasterParams, RasterTri, INTERP_ULPS};
use crate::params::sampler::ORIGIN_LOWER_LEFT;

const U: f64 = 1.0 / 16_777_216.0;

/// The shader's texel-space position on one axis: the first texel `j` and the fraction `a`
/// (`bump_axis`: the fraction of `s` times `n`, flipped, less 1/2, in f32).
pub fn axis(s: f32, n: u32, flip: bool) -> (i64, f32) {
    let nf = n as f32;
    let f = s - s.floor();
    let r0 = f * nf;
    let r = if flip { nf - r0 } else { r0 };
    let p = r - 0.5;
    let i0 = p.floor();
    (i0 as i64, p - i0)
}

/// Channels of texel `(x, y)`, repeat-wrapped, as the shader reads them (`t / 255` in f32).
fn texel(b: &Bump, x: i64, y: i64) -> [f64; 4] {
    let (w, h) = (b.map.width as i64, b.map.height as i64);
    let (x, y) = (x.rem_euclid(w) as u32, y.rem_euclid(h) as u32);
    std::array::from_fn(|c| b.texel(x, y, c) as f64)
}

fn lerp(a: [f64; 4], b: [f64; 4], w: f64) -> [f64; 4] {
    std::array::from_fn(|c| a[c] + w * (b[c] - a[c]))
}

/// The bilinear value with first texel `(x, y)` and fractions `a`, in f64.
fn bilinear(b: &Bump, x: i64, y: i64, a: [f32; 2]) -> [f64; 4] {
    let (ax, ay) = (a[0] as f64, a[1] as f64);
    let r0 = lerp(texel(b, x, y), texel(b, x + 1, y), ax);
    let r1 = lerp(texel(b, x, y + 1), texel(b, x + 1, y + 1), ax);
    lerp(r0, r1, ay)
}

/// The first texels and fractions at the sampled coordinate `uv`.
fn position(b: &Bump, uv: [f32; 2], flip: bool) -> (i64, i64, [f32; 2]) {
    let (jx, ax) = axis(uv[0], b.map.width, false);
    let (jy, ay) = axis(uv[1], b.map.height, flip);
    (jx, jy, [ax, ay])
}

/// The height gradient `(g_x, g_y)` in texel units at `uv` (central differences of the
/// bilinear red channel one texel either side; `g_y` along +v).
pub fn gradient(b: &Bump, uv: [f32; 2], flip: bool) -> [f64; 2] {
    let (jx, jy, a) = position(b, uv, flip);
    let h = |x, y| bilinear(b, x, y, a)[0];
    let gx = (h(jx + 1, jy) - h(jx - 1, jy)) * 0.5;
    let gy = (h(jx, jy + 1) - h(jx, jy - 1)) * 0.5;
    [gx, if flip { -gy } else { gy }]
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn unit(m: [f64; 3]) -> [f64; 3] {
    let l = dot(m, m).sqrt();
    if l > 0.0 {
        m.map(|c| c / l)
    } else {
        [0.0, 0.0, 1.0]
    }
}

/// The orthonormal tangent frame `(T, B)` of unit normal `n` from tangent `t` and sign `s`
/// (`None`: `t` along `n`).
fn frame(n: [f64; 3], t: [f64; 3], s: f64) -> Option<([f64; 3], [f64; 3])> {
    let nt = dot(n, t);
    let tp: [f64; 3] = std::array::from_fn(|k| t[k] - n[k] * nt);
    let l = dot(tp, tp).sqrt();
    // NaN too.
    if l.is_nan() || l <= 0.0 {
        return None;
    }
    let tt = tp.map(|c| c / l);
    Some((tt, cross(n, tt).map(|c| s * c)))
}

/// The shading normal from unit normal `n`, interpolated tangent `t` with sign `s`, at the
/// sampled coordinate `uv` (`flip`: the lower-left origin), as the shader's `bump_normal`.
pub fn perturb(b: &Bump, n: [f64; 3], t: [f64; 3], s: f64, uv: [f32; 2], flip: bool) -> [f64; 3] {
    // A non-finite coordinate reads no map (as the shader).
    if !(uv[0].is_finite() && uv[1].is_finite()) {
        return n;
    }
    let scale = b.scale as f64;
    match b.kind {
        BumpKind::Height => {
            let g = gradient(b, uv, flip);
            if g == [0.0, 0.0] {
                return n;
            }
            let Some((tt, bb)) = frame(n, t, s) else {
                return n;
            };
            unit(std::array::from_fn(|k| {
                n[k] - (scale * g[0] * tt[k] + scale * g[1] * bb[k])
            }))
        }
        BumpKind::Normal => {
            let Some((tt, bb)) = frame(n, t, s) else {
                return n;
            };
            let (jx, jy, a) = position(b, uv, flip);
            let c = bilinear(b, jx, jy, a);
            let x = [0, 1, 2].map(|k| 2.0 * c[k] - 1.0);
            unit(std::array::from_fn(|k| {
                tt[k] * x[0] * scale + bb[k] * x[1] * scale + n[k] * x[2]
            }))
        }
    }
}

/// Whether `params` reads the map with rows flipped (the colour sampler's lower-left origin).
pub fn flip_of(params: &RasterParams) -> bool {
    params.sampler.origin == ORIGIN_LOWER_LEFT
}

/// Record `t`'s (index `r`) tangent at weights `wts`: `xyz` interpolated, the record's sign.
fn tangent_at(b: &Bump, r: usize, wts: [f64; 3]) -> ([f64; 3], f64) {
    let tg = &b.tangents[3 * r..3 * r + 3];
    let t = std::array::from_fn(|k| (0..3).map(|j| wts[j] * tg[j][k] as f64).sum());
    (t, tg[0][3] as f64)
}

/// [`cpu::resolve_with`] with `bump` perturbing the normal: the frame unlit, then per covered
/// pixel the shading normal ([`perturb`] at the frame's own uv, as f32), which the normal
/// output holds, and the colour times its Lambert factor; then the wireframe.
pub fn resolve(
    tris: &[RasterTri],
    vis: &[u64],
    params: &RasterParams,
    shading: Shading,
    bump: &Bump,
) -> Result<Frame> {
    let mut f = cpu::resolve_with(tris, vis, &cpu::unlit(params), shading)?;
    let flip = flip_of(params);
    let tangents = (bump.tangents.len(), "tangents");
    cpu::shade_covered(&mut f, tris, params, tangents, |f, i, r, wts| {
        let (tg, s) = tangent_at(bump, r, wts);
        let uv = f.uv[i].map(|c| c as f32);
        let n = perturb(bump, f.normal[i], tg, s, uv, flip);
        let l = cpu::lambert(params, n);
        f.normal[i] = n;
        let c = f.color[i];
        f.color[i] = [c[0] * l, c[1] * l, c[2] * l, c[3]];
    })?;
    Ok(f)
}

/// The largest texel value of the map's channels `0..k`: the bilinear values' magnitude.
fn texel_max(b: &Bump, k: usize) -> f64 {
    b.map
        .data
        .chunks_exact(4)
        .flat_map(|t| t[..k].iter().map(|&c| c as f64 / 255.0))
        .fold(0.0, f64::max)
}

/// The map-wide constants of [`normal_bound`]: the largest height (red) and colour (RGB)
/// texel values.
#[derive(Debug, Clone, Copy)]
pub struct BoundInputs {
    height_max: f64,
    rgb_max: f64,
}

impl BoundInputs {
    /// Of `bump`'s map.
    pub fn new(bump: &Bump) -> Self {
        Self {
            height_max: texel_max(bump, 1),
            rgb_max: texel_max(bump, 3),
        }
    }
}

/// The reference's shading normal at pixel `(px, py)` of record `r` and the GPU's
/// f32 uv `uv` there, with the bound on `|gpu - reference|` of each of its components, a
/// Euclidean bound carried through the shader's steps (`e_v` the bound on vector `v`, `u`
/// = 2^-24; products, sums and `inversesqrt` at Vulkan's precisions: 1 rounding, 1 rounding,
/// 2 ulp):
/// - the unit normal: the raster checks' per-component bound (interpolation over `|n|`, 6u)
///   times sqrt 3; the tangent: [`INTERP_ULPS`] `u` times its largest vertex component, sqrt 3;
/// - `n . t`: `e_n |t| + e_t + 5u |n| |t|`; `t - n (n . t)`: `e_t + e_n |n| |t| + e_nt + 3u`;
///   normalised (`T`): `2 e / |t_perp| + 8u`; `B = s cross(n, T)`: `e_n (1 + e_T) + e_T + 6u`;
/// - heights: the bilinear sum of f32 lerps over the same fractions, 12u of the largest
///   height each; the central difference 16u; the normal map's `2 c - 1`: `2 e_c + 3u`;
/// - the perturbed `m`: each term's error times the other factor's magnitude, plus 8u of the
///   sum of the terms' magnitudes; normalised: `2 e_m / |m| + e_n + 8u`.
///
/// A frame whose `|t_perp|` or `|m|` does not exceed its own bound is capped at 2 (the
/// largest distance of two unit vectors): the shader may take its unperturbed fallback there.
#[allow(clippy::too_many_arguments)]
pub fn normal_bound(
    tris: &[RasterTri],
    params: &RasterParams,
    bump: &Bump,
    inputs: BoundInputs,
    r: usize,
    px: i32,
    py: i32,
    uv: [f32; 2],
) -> ([f64; 3], f64) {
    let t = &tris[r];
    let mode = cpu::interpolation_of(params);
    let flip = flip_of(params);
    let wts = cpu::weights(t, px, py, mode);
    let m: [f64; 3] = std::array::from_fn(|k| (0..3).map(|j| wts[j] * t.normal[j][k] as f64).sum());
    let len = dot(m, m).sqrt();
    let n = unit(m);
    let nmax = t
        .normal
        .iter()
        .flatten()
        .fold(0.0f64, |a, &b| a.max((b as f64).abs()));
    let e_nc = 2.0 * INTERP_ULPS * U * nmax * 3f64.sqrt() / len + 6.0 * U;
    let (tg, s) = tangent_at(bump, r, wts);
    let reference = perturb(bump, n, tg, s, uv, flip);
    let cap = |e: f64| if e.is_finite() { e.min(2.0) } else { 2.0 };
    if !(e_nc.is_finite() && e_nc < 1.0) {
        return (reference, 2.0);
    }
    let sq3 = 3f64.sqrt();
    let e_n = e_nc * sq3;
    let nn = 1.0 + e_n;
    let tmax = bump.tangents[3 * r..3 * r + 3]
        .iter()
        .flat_map(|v| v[..3].iter())
        .fold(0.0f64, |a, &b| a.max((b as f64).abs()));
    let e_t = INTERP_ULPS * U * tmax * sq3;
    let tt = dot(tg, tg).sqrt() + e_t;
    let e_nt = e_n * tt + e_t + 5.0 * U * nn * tt;
    let e_tp = e_t + e_n * nn * tt + e_nt + 3.0 * U * nn * nn * tt;
    let nt = dot(n, tg);
    let tp: [f64; 3] = std::array::from_fn(|k| tg[k] - n[k] * nt);
    let ltp = dot(tp, tp).sqrt();
    if ltp.is_nan() || ltp <= e_tp {
        return (reference, 2.0);
    }
    let e_tt = 2.0 * e_tp / ltp + 8.0 * U;
    let e_b = e_n * (1.0 + e_tt) + e_tt + 6.0 * U;
    let (t_n, b_n) = (1.0 + e_tt, nn * (1.0 + e_tt));
    let scale = (bump.scale as f64).abs();
    let Some((ft, fb)) = frame(n, tg, s) else {
        return (reference, 2.0);
    };
    let (m, e_m) = match bump.kind {
        BumpKind::Height => {
            let g = gradient(bump, uv, flip);
            let e_g = 16.0 * U * inputs.height_max;
            let (ga, gb) = (g[0].abs() + e_g, g[1].abs() + e_g);
            let e_d = scale * (e_g * t_n + g[0].abs() * e_tt + e_g * b_n + g[1].abs() * e_b)
                + 8.0 * U * scale * (ga * t_n + gb * b_n);
            let sc = bump.scale as f64;
            let m: [f64; 3] =
                std::array::from_fn(|k| n[k] - (sc * g[0] * ft[k] + sc * g[1] * fb[k]));
            let dn = scale * (ga * t_n + gb * b_n);
            (m, e_n + e_d + 8.0 * U * (nn + dn))
        }
        BumpKind::Normal => {
            let (jx, jy, a) = position(bump, uv, flip);
            let c = bilinear(bump, jx, jy, a);
            let e_c = 12.0 * U * inputs.rgb_max;
            let e_x = 2.0 * e_c + 3.0 * U;
            let x = [0, 1, 2].map(|k| 2.0 * c[k] - 1.0);
            let xa = x.map(|v| v.abs() + e_x);
            let e = scale * (e_x * t_n + x[0].abs() * e_tt + e_x * b_n + x[1].abs() * e_b)
                + e_x * nn
                + x[2].abs() * e_n
                + 8.0 * U * (scale * (xa[0] * t_n + xa[1] * b_n) + xa[2] * nn);
            let sc = bump.scale as f64;
            let m: [f64; 3] =
                std::array::from_fn(|k| ft[k] * x[0] * sc + fb[k] * x[1] * sc + n[k] * x[2]);
            (m, e)
        }
    };
    let lm = dot(m, m).sqrt();
    if lm.is_nan() || lm <= e_m {
        return (reference, 2.0);
    }
    (reference, cap(2.0 * e_m / lm + e_n + 8.0 * U))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::texture::{Format, Texture2D};

    fn map(w: u32, h: u32, f: impl Fn(u32, u32) -> u8) -> Bump {
        let mut data = Vec::new();
        for y in 0..h {
            for x in 0..w {
                let v = f(x, y);
                data.extend([v, v, v, 255]);
            }
        }
        let t = Texture2D::new(w, h, Format::Rgba8, data).unwrap();
        Bump::new(BumpKind::Height, 2.0, t, "test").unwrap()
    }

    #[test]
    fn a_constant_map_leaves_the_normal() {
        let b = map(8, 8, |_, _| 77);
        let n = unit([0.3, -0.2, 0.9]);
        for uv in [[0.1f32, 0.2], [0.93, 0.01], [-3.7, 12.25]] {
            assert_eq!(perturb(&b, n, [1.0, 0.0, 0.0], 1.0, uv, true), n);
        }
    }

    #[test]
    fn a_ramp_tilts_against_its_slope() {
        // h = x / 255 per texel: g_x = 1/255 per texel everywhere inside.
        let b = map(16, 4, |x, _| (x * 10) as u8);
        let g = gradient(&b, [0.5, 0.5], false);
        // The texels are f32 quotients: within their rounding of 10 / 255.
        assert!((g[0] - 10.0 / 255.0).abs() < 1e-7 && g[1] == 0.0, "{g:?}");
        let n = perturb(&b, [0.0, 0.0, 1.0], [1.0, 0.0, 0.0], 1.0, [0.5, 0.5], false);
        assert!(n[0] < 0.0 && n[1] == 0.0 && n[2] > 0.0, "{n:?}");
    }

    #[test]
    fn axis_matches_the_texel_centres() {
        assert_eq!(axis(0.5, 4, false), (1, 0.5));
        assert_eq!(axis(0.0, 4, false), (-1, 0.5));
        // Flipped: v = 1 is position n (row 0's top edge, one period on).
        assert_eq!(axis(1.0, 4, true), (3, 0.5));
    }
}
