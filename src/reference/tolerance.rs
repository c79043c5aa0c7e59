//! The tolerance policy for the driver's own sampler (`VkSampler`), beside the reference whose
//! bounds it widens: what the Vulkan spec lets a driver return, and which of lavapipe's paths a
//! mode takes; and the rasterizer's bounds (the GLSL's normals and Lambert factor, the
//! driver's depth and uv). The case registry, the command line and the demo all take them from
//! here (the rasterizer's through `pair::raster`); what is particular to one driver is its
//! `compare::DriverPolicy`.

use super::sampler::{f32_filter_error, Precision, Sample, F32_U};
use crate::params::raster::{Interpolation, Mapping, RasterTri, INTERP_ULPS};
use crate::params::sampler::{Filter, SamplerParams, Wrap};
use crate::texture::Format;

/// Which path lavapipe's own sampler takes for this mode over `dims` axes: its AoS 8.8
/// fixed-point path for 8-bit unorm with repeat or clamp-to-edge on every axis, float32 otherwise.
pub fn lavapipe_path(params: &SamplerParams, format: Format, dims: usize) -> &'static str {
    let fixed_wraps =
        (0..dims).all(|a| matches!(params.wrap(a), Ok(Wrap::Repeat) | Ok(Wrap::ClampToEdge)));
    if format.is_unorm8() && fixed_wraps {
        "8.8 fixed point"
    } else {
        "float32"
    }
}

/// What the driver may return over `dims` axes, and why: f32 coordinates (2 ulps of the texel
/// position), weights on the device's `device_bits` sub-texel grid, f32 filtering; for 8-bit
/// unorm formats, the truncation of fixed-point filtering (one LSB per lerp stage, one stage per
/// axis); for sRGB, the decode's half code step.
pub fn driver_precision(
    params: &SamplerParams,
    format: Format,
    device_bits: u32,
    dims: usize,
) -> (Precision, String) {
    let filter = params.filter().unwrap_or(Filter::Linear);
    let mut prec = Precision {
        coord_ulps: 2.0,
        subtexel_bits: device_bits,
        value_abs: 0.0,
        value_rel: f32_filter_error(filter, dims),
    };
    let mut why = format!(
        "f32 coordinates (2 ulps of the texel position), weights on the device's \
         {device_bits}-bit sub-texel grid (either neighbour), f32 filtering ({:.1} ulps)",
        f32_filter_error(filter, dims) / F32_U
    );
    if format.is_unorm8() && filter != Filter::Nearest {
        prec.value_abs = dims as f64 / 255.0;
        why.push_str(&format!(
            "; 8-bit unorm filtered in 8-bit fixed point: each of the {dims} lerp stages may \
             truncate by up to 1 LSB ({dims}/255)"
        ));
    }
    if format == Format::Rgba8Srgb {
        prec.value_abs = 0.5 / 255.0;
        why.push_str(
            "; sRGB decode within half an 8-bit code step (0.5/255), the format's own precision",
        );
    }
    (prec, why)
}

/// Per sample, the lowest and the highest value allowed (`lo`, `hi`).
pub type SampleBounds = (Vec<[f64; 4]>, Vec<[f64; 4]>);

/// The GLSL sampler's f32 value against the reference's, sample by sample: each within
/// [`Sample::sum_error`] (the f32 filtering error over the texels that sample's taps read, never
/// the whole texture's largest texel). `(lo, hi)` per sample, or an error naming the first sample
/// whose taps read a non-finite texel (no value check is possible there).
pub fn value_bounds(
    samples: &[Sample],
    filter: Filter,
    dims: usize,
) -> Result<SampleBounds, String> {
    let mut lo = Vec::with_capacity(samples.len());
    let mut hi = Vec::with_capacity(samples.len());
    for (i, s) in samples.iter().enumerate() {
        let eps = s.sum_error(filter, dims);
        if !eps.is_finite() {
            return Err(format!(
                "sample {i} reads a texel that is not finite: no value check is possible"
            ));
        }
        lo.push(s.value.map(|c| c - eps));
        hi.push(s.value.map(|c| c + eps));
    }
    Ok((lo, hi))
}

/// The `why` of [`value_bounds`].
pub fn value_bounds_why(filter: Filter, dims: usize) -> String {
    format!(
        "f32 filtering: {:.1} ulps of the largest texel each sample's taps read",
        super::sampler::f32_sum_error(filter, dims) / F32_U
    )
}

// The rasterizer's bounds (the GLSL's Lambert factor and normals; the driver's depth and uv)
// beside the reference's uv and gradient bounds in `reference::raster`; the per-driver counts
// that scale them are `compare::DriverPolicy`'s.

/// Units of `u` the GLSL's Lambert factor may be off by: its dot product (5 roundings of terms
/// at most 1) and the product by the colour (one more).
pub const GLSL_LAMBERT_ULPS: f64 = 6.0;

/// The bound on the GLSL's unit normal at a pixel of record `t` at weights `wts`: the
/// interpolated normal's error (`INTERP_ULPS` u `max|n_i|`) grows by `1/|n|` when normalised,
/// plus inversesqrt (2 ulp) and the product (1 rounding): 6u; at most 2 (any two unit vectors).
pub fn normal_error(t: &RasterTri, wts: [f64; 3]) -> f64 {
    let m: [f64; 3] = std::array::from_fn(|k| (0..3).map(|j| wts[j] * t.normal[j][k] as f64).sum());
    let len = (m[0] * m[0] + m[1] * m[1] + m[2] * m[2]).sqrt();
    let nmax = t
        .normal
        .iter()
        .flatten()
        .fold(0.0f64, |a, &b| a.max((b as f64).abs()));
    let e = 2.0 * INTERP_ULPS * F32_U * nmax * 3f64.sqrt() / len + 6.0 * F32_U;
    if e.is_finite() {
        e.min(2.0)
    } else {
        2.0
    }
}

/// The driver's depth bound for record `t`: `depth_k` (a policy's
/// [`crate::compare::DriverPolicy::depth_k`], its `depth_ulps` `u`)
/// times `|z0| + Ka Ex + Kb Ey`, where `Ka = max(|dz/dx|, (|dz1 dy2| + |dz2 dy1|) / area)` is the
/// larger of the slope and the magnitude of the products a setup from the vertex depths
/// cancels (`Kb` likewise), and `Ex` spans the vertices from vertex 0 and from the origin (the
/// driver may evaluate its plane from either). Vulkan leaves the precision of depth
/// interpolation to the implementation: the policy counts what f32 arithmetic costs.
pub fn driver_depth_bound(t: &RasterTri, depth_k: f64) -> f64 {
    let [z0, a, b] = t.zplane.map(|x| x as f64);
    let d: [[f64; 2]; 3] = std::array::from_fn(|i| [0, 1].map(|k| (t.v[i][k] - t.v[0][k]) as f64));
    let dz: [f64; 3] = std::array::from_fn(|i| a * d[i][0] + b * d[i][1]);
    let area = t.area() as f64;
    let ka = a
        .abs()
        .max(((dz[1] * d[2][1]).abs() + (dz[2] * d[1][1]).abs()) / area);
    let kb = b
        .abs()
        .max(((dz[2] * d[1][0]).abs() + (dz[1] * d[2][0]).abs()) / area);
    let span = |k: usize| {
        (0..3)
            .map(|i| d[i][k].abs() + (t.v[i][k] as f64).abs())
            .fold(0.0, f64::max)
    };
    depth_k * (z0.abs() + ka * span(0) + kb * span(1))
}

/// The magnitude a driver's f32 plane through the vertex values `g` of record `t` rounds
/// against: `max |g_i| + Ka Ex + Kb Ey`, `Ka = (|dg1 dy2| + |dg2 dy1|) / area` the products a
/// setup from vertex values cancels (`Kb` likewise) and `Ex`, `Ey` the vertices' span from
/// vertex 0 and from the origin ([`driver_depth_bound`]'s magnitude for a general plane).
pub fn plane_magnitude(t: &RasterTri, g: [f64; 3]) -> f64 {
    let d: [[f64; 2]; 3] = std::array::from_fn(|i| [0, 1].map(|k| (t.v[i][k] - t.v[0][k]) as f64));
    let dg = [0.0, g[1] - g[0], g[2] - g[0]];
    let area = t.area() as f64;
    let ka = ((dg[1] * d[2][1]).abs() + (dg[2] * d[1][1]).abs()) / area;
    let kb = ((dg[2] * d[1][0]).abs() + (dg[1] * d[2][0]).abs()) / area;
    let span = |k: usize| {
        (0..3)
            .map(|i| d[i][k].abs() + (t.v[i][k] as f64).abs())
            .fold(0.0, f64::max)
    };
    let gmax = g.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    gmax + ka * span(0) + kb * span(1)
}

/// The largest `|driver - reference|` of the mapping's `(u, v)` (before the uv scale) at pixel
/// `(px, py)` of record `t`: each interpolated attribute within `uv_k` (a policy's
/// [`crate::compare::DriverPolicy::uv_k`], its `uv_ulps` `u`) times the magnitude of its perspective-correct f64 value (q_i = 1 in affine mode), carried through the
/// mapping by [`super::raster::uv_error_with`]; and the reference's position there. The driver
/// interpolates two screen-linear planes, `P = sum b_i f_i q_i` and `Q = sum b_i q_i` (`b_i` the
/// screen barycentrics, `q_i = 1/w_i`, 1 in affine mode), and divides: with `|dP| <= K u M_P`
/// and `|dQ| <= K u M_Q` ([`plane_magnitude`]), `|P'/Q' - P/Q| <= (K u M_P + |f| K u M_Q) /
/// (Q - K u M_Q)`, plus the division and the fragment stage's copy (8u of `|f|`).
pub fn driver_uv_error(
    uv_k: f64,
    t: &RasterTri,
    px: i32,
    py: i32,
    mode: Interpolation,
    mapping: Mapping,
) -> ([f64; 2], [f64; 3]) {
    let a = t.area() as f64;
    let b = t.edges(px, py).map(|e| e as f64 / a);
    let q: [f64; 3] = match mode {
        Interpolation::Perspective => t.q.map(|x| x as f64),
        Interpolation::Affine => [1.0; 3],
    };
    let qq: f64 = (0..3).map(|i| b[i] * q[i]).sum();
    let k = uv_k;
    let mq = plane_magnitude(t, q);
    let err = |f: [f64; 3]| -> (f64, f64) {
        let fq: [f64; 3] = std::array::from_fn(|i| f[i] * q[i]);
        let v = (0..3).map(|i| b[i] * fq[i]).sum::<f64>() / qq;
        let den = qq - k * mq;
        let e = (k * plane_magnitude(t, fq) + v.abs() * k * mq) / den + 8.0 * F32_U * v.abs();
        (
            v,
            if den > 0.0 && e.is_finite() {
                e
            } else {
                f64::INFINITY
            },
        )
    };
    let d_uv = [0, 1].map(|c| err(t.uv.map(|x| x[c] as f64)).1);
    let mut pos = [0.0; 3];
    let mut dp = 0.0f64;
    for c in 0..3 {
        let (v, e) = err(t.pos.map(|x| x[c] as f64));
        pos[c] = v;
        dp = dp.max(e);
    }
    (super::raster::uv_error_with(mapping, pos, d_uv, dp), pos)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(v: f64, tap_max_abs: f64) -> Sample {
        Sample {
            value: [v; 4],
            lo: [v; 4],
            hi: [v; 4],
            tap_max_abs,
        }
    }

    #[test]
    fn value_bounds_scale_with_each_samples_own_taps() {
        // One sample next to an HDR texel, one far from it: only the first gets its slack.
        let s = [sample(0.5, 1e6), sample(0.5, 1.0)];
        let (lo, hi) = value_bounds(&s, Filter::Linear, 2).unwrap();
        assert!(hi[0][0] - 0.5 > 0.1, "the HDR sample's slack is large");
        assert!(
            hi[1][0] - 0.5 < 1e-5,
            "the plain sample's slack stays tight"
        );
        assert!(lo[1][0] > 0.5 - 1e-5);
        // A wrong value far from the HDR texel is outside its bound.
        assert!(123.0 > hi[1][0] && -7.0 < lo[1][0]);
    }

    #[test]
    fn a_non_finite_tap_is_an_error_not_a_pass() {
        let s = [sample(0.5, 1.0), sample(0.5, f64::INFINITY)];
        let e = value_bounds(&s, Filter::Linear, 2).unwrap_err();
        assert!(e.contains("sample 1"), "{e}");
    }
}
