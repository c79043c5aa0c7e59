//! CPU reference of the rasterizer: the same integer coverage and f32 depth plane as
//! `shaders/raster.comp` over the records of [`crate::params::raster::setup`], then the resolve
//! (`shaders/raster_resolve.comp`): barycentrics from the same edge functions, attributes and
//! mappings in f64, sampled through the reference sampler. Sampling across mip levels
//! ([`Shading::Lod`]) takes the sampled coordinate's screen-space gradients from the
//! barycentrics' analytic derivatives ([`weight_grads`], [`coord_grads`]), the same formulas the
//! resolve pass evaluates in f32, held to [`grad_error`].

use std::f64::consts::PI;

use anyhow::Result;

use super::lod::{Freedom, LodInput, LodReference};
use super::noise::NoiseTables;
use super::sampler::{Precision, Reference};
use crate::params::lod::LodParams;
use crate::params::noise::NoiseKind;
use crate::params::raster::{
    wire_pixels, Interpolation, Mapping, RasterParams, RasterTri, SolidNoise, GRAD_ULPS,
    INTERP_ULPS, ONE,
};
use crate::texture::{Texture2D, Volume};

/// The visibility key where nothing is covered.
pub const EMPTY: u64 = u64::MAX;
const U: f64 = 1.0 / 16_777_216.0;

/// The depth | record key of record `r` at depth `z`: smaller depth wins, then the lower
/// record (records are in triangle order, so the lower triangle index).
pub fn key(z: f32, r: u32) -> u64 {
    (z.to_bits() as u64) << 32 | r as u64
}

/// The visibility buffer (`width * height` keys, row 0 first): per pixel the least key among
/// the records covering its centre where the depth test passes ([`RasterTri::drawn_depth`]:
/// depth 1.0 is not drawn), [`EMPTY`] where none does.
pub fn visibility(tris: &[RasterTri], width: u32, height: u32) -> Vec<u64> {
    let mut vis = vec![EMPTY; width as usize * height as usize];
    for (r, t) in tris.iter().enumerate() {
        let [x0, y0, x1, y1] = t.bbox;
        for py in y0.max(0)..=y1.min(height as i32 - 1) {
            for px in x0.max(0)..=x1.min(width as i32 - 1) {
                if !t.covers(px, py) {
                    continue;
                }
                if let Some(z) = t.drawn_depth(px, py) {
                    let i = py as usize * width as usize + px as usize;
                    vis[i] = vis[i].min(key(z, r as u32));
                }
            }
        }
    }
    vis
}

/// How many records cover each pixel centre, testing every record at every pixel (no
/// bounding boxes): the brute-force check of the fill rule's "exactly once".
pub fn coverage_counts(tris: &[RasterTri], width: u32, height: u32) -> Vec<u32> {
    let mut n = vec![0u32; width as usize * height as usize];
    for t in tris {
        for py in 0..height as i32 {
            for px in 0..width as i32 {
                if t.covers(px, py) {
                    n[py as usize * width as usize + px as usize] += 1;
                }
            }
        }
    }
    n
}

/// The interpolation weights of record `t` at pixel `(px, py)` (sum 1).
pub fn weights(t: &RasterTri, px: i32, py: i32, interp: Interpolation) -> [f64; 3] {
    let e = t.edges(px, py);
    let a = t.area() as f64;
    let b = e.map(|e| e as f64 / a);
    match interp {
        Interpolation::Affine => b,
        Interpolation::Perspective => {
            let p = [0, 1, 2].map(|i| b[i] * t.q[i] as f64);
            let s = p[0] + p[1] + p[2];
            p.map(|x| x / s)
        }
    }
}

/// The derivatives per pixel `(d/dx, d/dy)` of record `t`'s interpolation weights at pixel
/// `(px, py)`. Screen-space barycentrics `b_i = e_i / area` are linear in the pixel position:
/// `db_i/dx = -(b_y - a_y) ONE / area`, `db_i/dy = (b_x - a_x) ONE / area` for edge `a -> b`
/// opposite vertex `i`. Perspective-correct weights `B_i = q_i b_i / s`, `s = sum q_j b_j`,
/// have `dB_i = (q_i db_i - B_i ds) / s`, `ds = sum q_j db_j`.
pub fn weight_grads(t: &RasterTri, px: i32, py: i32, interp: Interpolation) -> [[f64; 3]; 2] {
    let a = t.area() as f64;
    let v = t.v.map(|c| [c[0] as f64, c[1] as f64]);
    let one = ONE as f64;
    let edge = |i: usize| (v[(i + 1) % 3], v[(i + 2) % 3]);
    let dbx: [f64; 3] = std::array::from_fn(|i| (edge(i).0[1] - edge(i).1[1]) * one / a);
    let dby: [f64; 3] = std::array::from_fn(|i| (edge(i).1[0] - edge(i).0[0]) * one / a);
    match interp {
        Interpolation::Affine => [dbx, dby],
        Interpolation::Perspective => {
            let e = t.edges(px, py);
            let b = e.map(|e| e as f64 / a);
            let q = t.q.map(|q| q as f64);
            let s: f64 = (0..3).map(|i| q[i] * b[i]).sum();
            let bp: [f64; 3] = std::array::from_fn(|i| q[i] * b[i] / s);
            let d = |db: [f64; 3]| -> [f64; 3] {
                let ds: f64 = (0..3).map(|j| q[j] * db[j]).sum();
                std::array::from_fn(|i| (q[i] * db[i] - bp[i] * ds) / s)
            };
            [d(dbx), d(dby)]
        }
    }
}

/// The per-weight magnitudes `M_i` the f32 weight derivatives' error is relative to, per axis:
/// `|db_i|` (affine), `(|q_i db_i| + B_i sum_j |q_j db_j|) / s` (perspective).
fn weight_grad_magnitudes(t: &RasterTri, px: i32, py: i32, interp: Interpolation) -> [[f64; 3]; 2] {
    let [dbx, dby] = weight_grads(t, px, py, Interpolation::Affine);
    match interp {
        Interpolation::Affine => [dbx.map(f64::abs), dby.map(f64::abs)],
        Interpolation::Perspective => {
            let a = t.area() as f64;
            let b = t.edges(px, py).map(|e| e as f64 / a);
            let q = t.q.map(|q| q as f64);
            let s: f64 = (0..3).map(|i| q[i] * b[i]).sum();
            let m = |db: [f64; 3]| -> [f64; 3] {
                let sum: f64 = (0..3).map(|j| (q[j] * db[j]).abs()).sum();
                std::array::from_fn(|i| ((q[i] * db[i]).abs() + q[i] * b[i] / s * sum) / s)
            };
            [m(dbx), m(dby)]
        }
    }
}

/// One axis's gradient of the mapping's `(u, v)` (before the uv scale) by the chain rule: from
/// the interpolated uv's gradient `duv` (mapping uv) or the position `p` and its gradient `d`.
/// `d phi = (x dy - y dx) / (x^2 + y^2)` is continuous across phi's seam; the latitude
/// `atan2(z, r)` has `(r dz - z dr) / (r^2 + z^2)`, `dr = (x dx + y dy) / r`; on the axis the
/// angular terms are 0 (as in `raster_shade.glsl`'s `map_grad1`).
pub fn map_grad(mapping: Mapping, duv: [f64; 2], p: [f64; 3], d: [f64; 3]) -> [f64; 2] {
    let r2 = p[0] * p[0] + p[1] * p[1];
    let dphi = if r2 > 0.0 {
        (p[0] * d[1] - p[1] * d[0]) / (2.0 * PI * r2)
    } else {
        0.0
    };
    match mapping {
        Mapping::Uv => duv,
        Mapping::Planar | Mapping::Solid => [d[0] * 0.5, d[1] * 0.5],
        Mapping::Cylinder => [dphi, d[2] * 0.5],
        Mapping::Sphere => {
            let rxy = r2.sqrt();
            let dr = if rxy > 0.0 {
                (p[0] * d[0] + p[1] * d[1]) / rxy
            } else {
                0.0
            };
            let rr = r2 + p[2] * p[2];
            let dv = if rr > 0.0 {
                (rxy * d[2] - p[2] * dr) / (PI * rr)
            } else {
                0.0
            };
            [dphi, dv]
        }
    }
}

/// The sampled coordinate's gradients `(du/dx, dv/dx, du/dy, dv/dy)` at pixel `(px, py)` of
/// record `t`: the weights' derivatives ([`weight_grads`]) applied to the attribute the
/// mapping reads, through the mapping ([`map_grad`]), times the uv scale.
pub fn coord_grads(t: &RasterTri, px: i32, py: i32, params: &RasterParams) -> [f64; 4] {
    let (mapping, interp) = (mapping_of(params), interpolation_of(params));
    let scale = params.light_dir[3] as f64;
    let pos = lerp3(weights(t, px, py, interp), t.pos);
    let [gx, gy] = weight_grads(t, px, py, interp).map(|db| {
        let duv = lerp3(db, t.uv);
        let dp = lerp3(db, t.pos);
        map_grad(mapping, duv, pos, dp)
    });
    [gx[0], gx[1], gy[0], gy[1]].map(|g| g * scale)
}

/// The largest `|gpu - reference|` of each of [`coord_grads`]' four values. The attribute's
/// gradient `sum dB_i f_i` is held to [`GRAD_ULPS`] `u sum M_i |f_i|` (`M_i` the magnitude the
/// weights' derivatives round against). Through a mapping, to first order: the gradient's
/// error times the mapping's (linear) coefficients, plus the change of those coefficients over
/// the position's own bound ([`INTERP_ULPS`]: evaluated at the bound, doubled for second-order
/// terms), plus the mapping's f32 steps (16 units of the sum of its terms' magnitudes: products,
/// sums, `sqrt` and divisions at 2.5 ulp); then the uv scale's product.
pub fn grad_error(t: &RasterTri, px: i32, py: i32, params: &RasterParams) -> [f64; 4] {
    let (mapping, interp) = (mapping_of(params), interpolation_of(params));
    let scale = params.light_dir[3] as f64;
    let pos = lerp3(weights(t, px, py, interp), t.pos);
    let dp_pos = vmax(t.pos).iter().fold(0.0f64, |m, &c| m.max(c)) * INTERP_ULPS * U;
    let grads = weight_grads(t, px, py, interp);
    let mags = weight_grad_magnitudes(t, px, py, interp);
    let mut out = [0.0; 4];
    for axis in 0..2 {
        let m = mags[axis];
        let uv_abs = t.uv.map(|c| c.map(f32::abs));
        let pos_abs = t.pos.map(|c| c.map(f32::abs));
        let e_uv = lerp3(m, uv_abs).map(|x| GRAD_ULPS * U * x);
        let e_pos = lerp3(m, pos_abs).map(|x| GRAD_ULPS * U * x);
        let duv = lerp3(grads[axis], t.uv);
        let d = lerp3(grads[axis], t.pos);
        let g0 = map_grad(mapping, duv, pos, d);
        let e: [f64; 2] = match mapping {
            Mapping::Uv => e_uv,
            _ => {
                let unit = |a: usize| -> [f64; 3] { std::array::from_fn(|k| f64::from(k == a)) };
                let mut e = [0.0; 2];
                for a in 0..3 {
                    let col = map_grad(mapping, [0.0; 2], pos, unit(a));
                    let mut moved = pos;
                    moved[a] += dp_pos;
                    let shifted = map_grad(mapping, duv, moved, d);
                    for c in 0..2 {
                        e[c] += col[c].abs() * (e_pos[a] + 16.0 * U * d[a].abs())
                            + 2.0 * (shifted[c] - g0[c]).abs();
                    }
                }
                e
            }
        };
        for c in 0..2 {
            let g = g0[c] * scale;
            let v = e[c] * scale.abs() + U * g.abs();
            out[2 * axis + c] = if v.is_finite() { v } else { f64::INFINITY };
        }
    }
    out
}

fn lerp3<const N: usize>(w: [f64; 3], a: [[f32; N]; 3]) -> [f64; N] {
    std::array::from_fn(|c| (0..3).map(|i| w[i] * a[i][c] as f64).sum())
}

/// Largest magnitude per component among the three vertices.
fn vmax<const N: usize>(a: [[f32; N]; 3]) -> [f64; N] {
    std::array::from_fn(|c| (0..3).fold(0.0, |m, i| f64::max(m, (a[i][c] as f64).abs())))
}

/// `phi` in [0, 2pi).
fn phi(x: f64, y: f64) -> f64 {
    let p = y.atan2(x);
    if p < 0.0 {
        p + 2.0 * PI
    } else {
        p
    }
}

/// The texture coordinates a mapping gives (before the uv scale).
pub fn map_uv(mapping: Mapping, uv: [f64; 2], pos: [f64; 3]) -> [f64; 2] {
    match mapping {
        Mapping::Uv => uv,
        Mapping::Sphere => {
            let rxy = pos[0].hypot(pos[1]);
            [
                phi(pos[0], pos[1]) / (2.0 * PI),
                0.5 + pos[2].atan2(rxy) / PI,
            ]
        }
        Mapping::Cylinder => [phi(pos[0], pos[1]) / (2.0 * PI), (pos[2] + 1.0) * 0.5],
        Mapping::Planar => [(pos[0] + 1.0) * 0.5, (pos[1] + 1.0) * 0.5],
        Mapping::Solid => [pos[0], pos[1]],
    }
}

/// Vulkan's precision of `atan` (4096 ulp), as an absolute error for results up to pi in
/// magnitude (ulp 2^-22 there).
const ATAN_ABS: f64 = 4096.0 / 4_194_304.0;

/// The largest `|gpu - reference|` of `(u, v)` (before the scale) at one pixel: the f32
/// interpolation error of the attribute it reads ([`INTERP_ULPS`] times the largest vertex
/// magnitude), carried through the mapping's formula, plus the mapping's own f32 steps
/// (`atan` at Vulkan's 4096 ulp, products and sums at one rounding each).
pub fn uv_error(t: &RasterTri, mapping: Mapping, pos: [f64; 3]) -> [f64; 2] {
    let d_uv = vmax(t.uv).map(|m| INTERP_ULPS * U * m);
    let dp = vmax(t.pos).iter().fold(0.0f64, |m, &c| m.max(c)) * INTERP_ULPS * U;
    uv_error_with(mapping, pos, d_uv, dp)
}

/// [`uv_error`] for given interpolation errors: `d_uv` of the interpolated uv per component,
/// `dp` of each component of the interpolated position `pos`, carried through the mapping's
/// formula, plus the mapping's own f32 steps.
pub fn uv_error_with(mapping: Mapping, pos: [f64; 3], d_uv: [f64; 2], dp: f64) -> [f64; 2] {
    match mapping {
        Mapping::Uv => d_uv,
        Mapping::Solid => [dp, dp],
        Mapping::Planar => [0, 1].map(|c| (dp + 2.0 * U * (pos[c].abs() + 1.0)) * 0.5),
        Mapping::Sphere | Mapping::Cylinder => {
            let rxy = pos[0].hypot(pos[1]);
            // atan2(y, x) moves by at most |d(x, y)| / r; then the wrap (+2pi) and the scale
            // by 1/2pi round once each.
            let dphi =
                (2f64.sqrt() * dp / rxy + ATAN_ABS + 2.0 * U * 2.0 * PI) / (2.0 * PI) + 2.0 * U;
            let du = if dphi.is_finite() { dphi.min(1.0) } else { 1.0 };
            let dv = if mapping == Mapping::Sphere {
                // atan2(z, |xy|): |xy| through sqrt (about 4 roundings), the angle moves by
                // |d(z, r)| / |p|.
                let r = (rxy * rxy + pos[2] * pos[2]).sqrt();
                let dr = dp * 2f64.sqrt() + 4.0 * U * rxy;
                let dth = ((dp + dr) / r + ATAN_ABS) / PI + 3.0 * U;
                if dth.is_finite() {
                    dth.min(1.0)
                } else {
                    1.0
                }
            } else {
                (dp + 2.0 * U * (pos[2].abs() + 1.0)) * 0.5
            };
            [du, dv]
        }
    }
}

/// The resolved frame, row 0 first.
#[derive(Debug, Clone)]
pub struct Frame {
    /// Width.
    pub width: u32,
    /// Height.
    pub height: u32,
    /// `k + 1` of the visible mesh triangle, 0 where nothing is covered.
    pub ids: Vec<u32>,
    /// Depth in [0, 1], 1 where nothing is covered.
    pub depth: Vec<f32>,
    /// The mapping's `(u, v)` times the uv scale, NaN where nothing is covered.
    pub uv: Vec<[f64; 2]>,
    /// The interpolated normal, normalised; NaN where nothing is covered.
    pub normal: Vec<[f64; 3]>,
    /// Linear RGBA.
    pub color: Vec<[f64; 4]>,
    /// The visible record per pixel (`u32::MAX`: none).
    pub record: Vec<u32>,
    /// [`coord_grads`] per pixel (NaN where nothing is covered); empty unless the shading
    /// samples across levels ([`Shading::Lod`]).
    pub grad: Vec<[f64; 4]>,
}

/// The Lambert factor `max(n . l, 0)` (1 without light).
pub fn lambert(p: &RasterParams, n: [f64; 3]) -> f64 {
    if p.light == 0 {
        return 1.0;
    }
    let l = p.light_dir;
    (n[0] * l[0] as f64 + n[1] * l[1] as f64 + n[2] * l[2] as f64).max(0.0)
}

/// What colours a covered pixel.
#[derive(Clone, Copy)]
pub enum Shading<'a> {
    /// An image texture through the sampler at the mapping's uv (`None`: white).
    Texture(Option<&'a Texture2D>),
    /// A volume through the 3D sampler at the scaled object-space position
    /// ([`Mapping::Solid`]).
    Volume(&'a Volume),
    /// An image texture's mip chain sampled across levels ([`LodReference`]) at the mapping's
    /// uv with the pixel's analytic gradients ([`coord_grads`]).
    Lod {
        /// The chain, level 0 first.
        chain: &'a [Texture2D],
        /// The LOD description (gradients as the source).
        lod: &'a LodParams,
    },
    /// Solid noise at the scaled object-space position ([`Mapping::Solid`]).
    Noise {
        /// The noise and its colour ramp.
        solid: &'a SolidNoise,
        /// The permutation and gradient tables of its seed.
        tables: &'a NoiseTables,
    },
}

/// The largest `|gpu - reference|` per axis of the solid coordinate `q = pos * scale` at one
/// pixel: the interpolated position's bound ([`INTERP_ULPS`] times the largest vertex
/// coordinate) times the scale, plus the product's rounding.
pub fn solid_radius(t: &RasterTri, scale: f64, q: [f64; 3]) -> f64 {
    let dp = vmax(t.pos).iter().fold(0.0f64, |m, &c| m.max(c)) * INTERP_ULPS * U;
    let big = q.iter().fold(0.0f64, |m, &c| m.max(c.abs()));
    dp * scale.abs() * (1.0 + U) + U * (big + dp * scale.abs())
}

/// The colour of solid noise value `v` through the ramp, as the shader's f32 steps would
/// give it from an exact `v` (evaluated in f64).
pub fn ramp(solid: &SolidNoise, v: f64) -> [f64; 4] {
    let t = ((v - solid.range[0] as f64) * solid.range[1] as f64).clamp(0.0, 1.0);
    let (a, b) = (solid.dark, solid.light);
    let c = |k: usize| a[k] as f64 + t * (b[k] as f64 - a[k] as f64);
    [c(0), c(1), c(2), 1.0]
}

/// The solid noise colour at `q` with per-channel `[lo, hi]` bounds on the GPU's, the
/// GPU's f32 coordinates within `radius` of `q`: the noise's bound
/// ([`super::noise::gpu_error_bound_within`]), through the ramp (monotonic in `t`: its ends),
/// plus the ramp's f32 roundings (`t`: a subtraction and a product, 2 units of its magnitude
/// and 1 of `|v - lo|` times `1/(hi - lo)`; the colour: three roundings of at most
/// `|dark| + |light|`). Wood's value is a phase modulo 1: within its bound of a ring boundary
/// the GPU may land on either side, so `t` may be anything there.
pub fn solid_colour(
    solid: &SolidNoise,
    tables: &NoiseTables,
    q: [f64; 3],
    radius: f64,
) -> ([f64; 4], [f64; 4], [f64; 4]) {
    let (v, e) = super::noise::gpu_error_bound_within(&solid.noise, tables, q, radius);
    let (lo, inv) = (solid.range[0] as f64, solid.range[1] as f64);
    let t = |v: f64| (v - lo) * inv;
    let slack = |v: f64| 2.0 * U * t(v).abs() + U * (v - lo).abs() * inv.abs();
    let (mut t_lo, mut t_hi) = (t(v - e) - slack(v - e), t(v + e) + slack(v + e));
    if inv < 0.0 {
        std::mem::swap(&mut t_lo, &mut t_hi);
    }
    if solid.noise.kind == NoiseKind::Wood as u32 && (v <= e || v >= 1.0 - e) {
        (t_lo, t_hi) = (0.0, 1.0);
    }
    let (t_lo, t_hi) = (t_lo.clamp(0.0, 1.0), t_hi.clamp(0.0, 1.0));
    let (a, b) = (solid.dark, solid.light);
    let mut clo = [1.0; 4];
    let mut chi = [1.0; 4];
    for k in 0..3 {
        let (a, b) = (a[k] as f64, b[k] as f64);
        let at = |t: f64| a + t * (b - a);
        let s = 3.0 * U * (a.abs() + b.abs());
        clo[k] = at(t_lo).min(at(t_hi)) - s;
        chi[k] = at(t_lo).max(at(t_hi)) + s;
    }
    (ramp(solid, v), clo, chi)
}

/// Resolves `vis` (from [`visibility`]) through `tris` with `params`, sampling `tex` (a white
/// texel where there is none).
pub fn resolve(
    tris: &[RasterTri],
    vis: &[u64],
    params: &RasterParams,
    tex: Option<&Texture2D>,
) -> Result<Frame> {
    resolve_with(tris, vis, params, Shading::Texture(tex))
}

/// [`resolve`] with `shading`.
pub fn resolve_with(
    tris: &[RasterTri],
    vis: &[u64],
    params: &RasterParams,
    shading: Shading,
) -> Result<Frame> {
    let (w, h) = (params.width, params.height);
    let n = w as usize * h as usize;
    let tex = match shading {
        Shading::Texture(t) => t,
        _ => None,
    };
    let sampler = tex
        .map(|t| Reference::new(t, 2, &params.sampler))
        .transpose()?;
    let volume = match shading {
        Shading::Volume(v) => Some(Reference::new(v, 3, &params.sampler)?),
        _ => None,
    };
    let lod = match shading {
        Shading::Lod { chain, lod } => Some(LodReference::new(chain, &params.sampler, lod)?),
        _ => None,
    };
    let prec = Precision::f32_sampler(&params.sampler, 2);
    let mapping = mapping_of(params);
    let mode = interpolation_of(params);
    let scale = params.light_dir[3] as f64;
    let bg = params.background.map(|c| c as f64);
    let mut f = Frame {
        width: w,
        height: h,
        ids: vec![0; n],
        depth: vec![1.0; n],
        uv: vec![[f64::NAN; 2]; n],
        normal: vec![[f64::NAN; 3]; n],
        color: vec![bg; n],
        record: vec![u32::MAX; n],
        grad: if lod.is_some() {
            vec![[f64::NAN; 4]; n]
        } else {
            Vec::new()
        },
    };
    for (i, &k) in vis.iter().enumerate().take(n) {
        if k == EMPTY {
            continue;
        }
        let r = (k & 0xffff_ffff) as u32;
        let t = &tris[r as usize];
        let (px, py) = ((i % w as usize) as i32, (i / w as usize) as i32);
        let wts = weights(t, px, py, mode);
        let pos = lerp3(wts, t.pos);
        let uv = map_uv(mapping, lerp3(wts, t.uv), pos).map(|c| c * scale);
        let nrm = lerp3(wts, t.normal);
        let len = (nrm[0] * nrm[0] + nrm[1] * nrm[1] + nrm[2] * nrm[2]).sqrt();
        let nrm = if len > 0.0 {
            nrm.map(|c| c / len)
        } else {
            [0.0, 0.0, 1.0]
        };
        let texel = match (&sampler, shading) {
            (_, Shading::Noise { solid, tables }) => {
                let q = pos.map(|c| c * scale);
                ramp(solid, super::noise::evaluate(&solid.noise, tables, q))
            }
            (_, Shading::Volume(_)) => {
                let q = pos.map(|c| (c * scale) as f32);
                volume.as_ref().map_or([1.0; 4], |v| v.value(q))
            }
            (_, Shading::Lod { .. }) => {
                let g = coord_grads(t, px, py, params);
                f.grad[i] = g;
                let input = LodInput::Grad(g.map(|x| x as f32));
                let uv = [uv[0] as f32, uv[1] as f32];
                lod.as_ref()
                    .map_or([1.0; 4], |r| {
                        r.sample(uv, input, Freedom::Glsl, &prec).value
                    })
                    .map(|c| c as f64)
            }
            (Some(s), _) => s.value([uv[0] as f32, uv[1] as f32, 0.0]),
            (None, _) => [1.0; 4],
        };
        let l = lambert(params, nrm);
        f.ids[i] = t.id + 1;
        f.depth[i] = f32::from_bits((k >> 32) as u32);
        f.uv[i] = uv;
        f.normal[i] = nrm;
        f.color[i] = [texel[0] * l, texel[1] * l, texel[2] * l, texel[3]];
        f.record[i] = r;
    }
    if params.wire != 0 {
        wireframe(tris, params, &mut f.color);
    }
    Ok(f)
}

/// How the CPU twins of the resolve pass's variants (bump maps, vertex colours) change a
/// frame after its sample and before its light: `frame` resolved with `params` unlit and
/// without the wireframe ([`unlit`]), then `shade(frame, pixel, record, weights)` at every
/// covered pixel, then the wireframe drawn over it as [`resolve_with`] would. `per_record`
/// values (three a record, `what` naming them) are checked against `tris` first.
pub fn shade_covered(
    frame: &mut Frame,
    tris: &[RasterTri],
    params: &RasterParams,
    (per_record, what): (usize, &str),
    mut shade: impl FnMut(&mut Frame, usize, usize, [f64; 3]),
) -> Result<()> {
    anyhow::ensure!(
        per_record == 3 * tris.len(),
        "{per_record} {what} for {} records (three a record)",
        tris.len()
    );
    let mode = interpolation_of(params);
    for i in 0..frame.record.len() {
        let r = frame.record[i];
        if r == u32::MAX {
            continue;
        }
        let w = frame.width as usize;
        let wts = weights(&tris[r as usize], (i % w) as i32, (i / w) as i32, mode);
        shade(frame, i, r as usize, wts);
    }
    if params.wire != 0 {
        wireframe(tris, params, &mut frame.color);
    }
    Ok(())
}

/// `params` without the light and the wireframe: what [`shade_covered`]'s frame is resolved
/// with.
pub fn unlit(params: &RasterParams) -> RasterParams {
    RasterParams {
        light: 0,
        wire: 0,
        ..*params
    }
}

/// Draws the mesh's edges in the wire colour over `color` (no depth test): every record's
/// edges that lie on its mesh triangle's ([`RasterTri::edges`]), not those clipping adds.
pub fn wireframe(tris: &[RasterTri], params: &RasterParams, color: &mut [[f64; 4]]) {
    // t / 255 rounded to f32, as the shader's exact unorm8 quotient.
    let c = params
        .wire_color
        .to_le_bytes()
        .map(|t| (t as f32 / 255.0) as f64);
    wire_mask(tris, params.width, params.height, |i| color[i] = c);
}

/// Calls `plot` with the index of every on-screen pixel of the wireframe ([`wireframe`]'s
/// pixels; a pixel of several edges once per edge).
pub fn wire_mask(tris: &[RasterTri], width: u32, height: u32, mut plot: impl FnMut(usize)) {
    let (w, h) = (width as i32, height as i32);
    for t in tris {
        for e in 0..3 {
            if (t.edges >> e) & 1 == 0 {
                continue;
            }
            wire_pixels(t.v[e], t.v[(e + 1) % 3], |x, y| {
                if (0..w).contains(&x) && (0..h).contains(&y) {
                    plot((y * w + x) as usize);
                }
            });
        }
    }
}

/// The supersampled colour `color` (a `width x height` sample grid, `ss` samples per image
/// pixel and axis) resolved to the image: per image pixel the mean of its `ss x ss` samples,
/// summed in f64 in row order and divided by their count, rounded once to f32. Applied to
/// whichever backend's frame is written, after the backends are compared on the sample grid.
pub fn resolve_samples(color: &[[f32; 4]], width: u32, height: u32, ss: u32) -> Vec<[f32; 4]> {
    let (iw, ih, ss) = ((width / ss) as usize, (height / ss) as usize, ss as usize);
    let n = (ss * ss) as f64;
    let mut out = Vec::with_capacity(iw * ih);
    for y in 0..ih {
        for x in 0..iw {
            let mut sum = [0.0f64; 4];
            for sy in 0..ss {
                let row = (y * ss + sy) * width as usize + x * ss;
                for c in &color[row..row + ss] {
                    for k in 0..4 {
                        sum[k] += c[k] as f64;
                    }
                }
            }
            out.push(sum.map(|s| (s / n) as f32));
        }
    }
    out
}

/// The interpolation code of `params`.
pub fn interpolation_of(params: &RasterParams) -> Interpolation {
    if params.interpolation == Interpolation::Affine as u32 {
        Interpolation::Affine
    } else {
        Interpolation::Perspective
    }
}

/// The mapping code of `params` as a [`Mapping`].
pub fn mapping_of(params: &RasterParams) -> Mapping {
    match params.mapping {
        1 => Mapping::Sphere,
        2 => Mapping::Cylinder,
        3 => Mapping::Planar,
        4 => Mapping::Solid,
        _ => Mapping::Uv,
    }
}

/// The smallest normal f32, `2^-126`: a GPU may flush any f32 value below it to zero
/// (lavapipe does; Vulkan allows it unless `shaderDenormPreserveFloat32` is asked for).
pub const F32_MIN_NORMAL: f64 = f32::MIN_POSITIVE as f64;

/// What flushing subnormals to zero can cost the uv `v` (scaled by `scale`) of record `t`:
/// a scale below `2^-126` may read as 0, so the GPU may show 0 for any `v` (`|v|`); else the
/// final product may flush (`2^-126`), and so may each of the interpolation's at most 8 inputs
/// and partial results (vertex values, the weighted terms and their sums, each under
/// `2^-126`), divided by the perspective denominator `sum B_i q_i >= min q_i`, then scaled.
pub fn flush_error(t: &RasterTri, mode: Interpolation, scale: f64, v: f64) -> f64 {
    if scale.abs() < F32_MIN_NORMAL {
        return v.abs() + F32_MIN_NORMAL;
    }
    let qmin = match mode {
        Interpolation::Perspective => t.q.iter().fold(1.0f64, |m, &q| m.min(q as f64)),
        Interpolation::Affine => 1.0,
    };
    F32_MIN_NORMAL * (1.0 + 8.0 * scale.abs() / qmin)
}

/// Per-pixel `[lo, hi]` of the GPU's `(u, v)` around the reference's: [`uv_error`] scaled by
/// the uv scale, plus the scaling's rounding and
/// [`flush_error`]. `u` of the periodic mappings is compared on the
/// circle: where the GPU's lies across the seam (more than 1/2 away), the reference's is moved by
/// one period first. Background pixels must be NaN on both.
pub fn uv_bounds(
    tris: &[RasterTri],
    frame: &Frame,
    params: &RasterParams,
    gpu_uv: &[[f32; 2]],
) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let mapping = mapping_of(params);
    let scale = params.light_dir[3] as f64;
    let mode = interpolation_of(params);
    let (mut lo, mut hi, mut centre) = (Vec::new(), Vec::new(), Vec::new());
    for (i, &r) in frame.record.iter().enumerate() {
        if r == u32::MAX {
            for _ in 0..2 {
                lo.push(f64::NAN);
                hi.push(f64::NAN);
                centre.push(f64::NAN);
            }
            continue;
        }
        let t = &tris[r as usize];
        let (px, py) = (
            (i % frame.width as usize) as i32,
            (i / frame.width as usize) as i32,
        );
        let pos = lerp3(weights(t, px, py, mode), t.pos);
        let err = uv_error(t, mapping, pos);
        for (c, &ec) in err.iter().enumerate() {
            let mut v = frame.uv[i][c];
            if c == 0 && matches!(mapping, Mapping::Sphere | Mapping::Cylinder) {
                let g = gpu_uv[i][0] as f64;
                if g - v > 0.5 * scale.abs() {
                    v += scale;
                } else if v - g > 0.5 * scale.abs() {
                    v -= scale;
                }
            }
            let e = ec * scale.abs() + U * v.abs() * 2.0 + flush_error(t, mode, scale, v);
            lo.push(v - e);
            hi.push(v + e);
            centre.push(v);
        }
    }
    (lo, hi, centre)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::raster::ONE;

    fn tri(v: [[i32; 2]; 3], w: i32, h: i32) -> RasterTri {
        RasterTri {
            v,
            bbox: [0, 0, w - 1, h - 1],
            zplane: [0.5, 0.0, 0.0],
            id: 0,
            q: [1.0; 3],
            uv: [[0.0; 2]; 3],
            normal: [[0.0, 0.0, 1.0]; 3],
            pos: [[0.0; 3]; 3],
            edges: 0b111,
        }
    }

    #[test]
    fn a_shared_edge_through_centres_is_covered_once() {
        // Two triangles of a square split along its diagonal, which runs through pixel
        // centres (k + 0.5, k + 0.5); every centre of the 8x8 square exactly once.
        let s = 8 * ONE as i32;
        let a = tri([[0, 0], [s, 0], [s, s]], 8, 8);
        let b = tri([[0, 0], [s, s], [0, s]], 8, 8);
        assert!(a.area() > 0 && b.area() > 0);
        let n = coverage_counts(&[a, b], 8, 8);
        assert!(n.iter().all(|&c| c == 1), "{n:?}");
    }
}
