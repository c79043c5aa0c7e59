//! What the 2D and the volume registries share: GPU results row by row against the CPU
//! reference's values and `[lo, hi]` bounds, the checks made of them, the driver samples
//! that cannot be compared (and why), and the one matrix case both run ([`matrix_case`]).

use anyhow::{ensure, Result};

use super::CaseResult;
use crate::compare::{Field, Tolerance};
use crate::gpu::ops::sample::{self as op, Backend, Coords};
use crate::gpu::Gpu;
use crate::pair::sample::{self as pair, DriverBound};
use crate::params::sampler::{Convention, Filter, SamplerParams};
use crate::reference::sampler::{f32_sum_error, Coord, Reference, Sample, TexelSource, F32_U};
use crate::texture::Format;

/// Samples per row of the comparison images (the evidence shows points as rows of 32).
pub(super) const ROW: usize = 32;
/// Texel positions from which lavapipe's 8.8 fixed-point coordinates overflow (2^23).
pub(super) const FIXED_POINT_POSITION_LIMIT: f64 = 8_388_608.0;

/// Rows of RGBA values as a field of ROW columns, padded to whole rows with the first entry.
pub(super) fn field_of(rows: &[[f64; 4]], range: (f64, f64)) -> Field {
    let mut rows = rows.to_vec();
    let fill = rows.first().copied().unwrap_or([0.0; 4]);
    while rows.is_empty() || rows.len() % ROW != 0 {
        rows.push(fill);
    }
    let data: Vec<f64> = rows.iter().flatten().copied().collect();
    Field::new(ROW as u32, (rows.len() / ROW) as u32, 4, data).with_range(range.0, range.1)
}

/// The value range the evidence images show for `format`.
pub(super) fn display_range(format: Format) -> (f64, f64) {
    if format.is_8bit() {
        (0.0, 1.0)
    } else {
        (-0.5, 1.5)
    }
}

/// GPU results with the reference's sample at the same coordinate.
#[derive(Default)]
pub(super) struct SampleRows {
    gpu: Vec<[f64; 4]>,
    value: Vec<[f64; 4]>,
    lo: Vec<[f64; 4]>,
    hi: Vec<[f64; 4]>,
    /// Per sample, the largest magnitude among the texels its taps read.
    scale: Vec<f64>,
}

impl SampleRows {
    /// Appends one GPU result and its reference sample.
    pub fn push(&mut self, gpu: [f32; 4], s: &Sample) {
        self.gpu.push(gpu.map(|c| c as f64));
        self.value.push(s.value);
        self.lo.push(s.lo);
        self.hi.push(s.hi);
        self.scale.push(s.tap_max_abs);
    }

    /// Checks every result inside its bounds. A bound that is not finite is an error of the
    /// harness (it would pass anything, or nothing), not a verdict.
    pub fn check_bounds(
        &self,
        r: &mut CaseResult,
        name: &str,
        range: (f64, f64),
        why: String,
    ) -> Result<()> {
        if let Some(i) = (0..self.lo.len())
            .find(|&i| self.lo[i].iter().chain(&self.hi[i]).any(|b| !b.is_finite()))
        {
            anyhow::bail!(
                "{name}: sample {i} has bounds [{:?}, {:?}] that are not finite: no verdict",
                self.lo[i],
                self.hi[i]
            );
        }
        r.check(
            name,
            field_of(&self.gpu, range),
            field_of(&self.value, range),
            &Tolerance::Bounds {
                lo: field_of(&self.lo, range),
                hi: field_of(&self.hi, range),
                why,
            },
        )
    }

    /// Checks the GLSL sampler's results against the reference's values: bit for bit on the
    /// integer path, else each within the f32 filtering error of a `dims`-axis `filter` over
    /// the texels that sample's taps read ([`f32_sum_error`]).
    pub fn check_values(
        &self,
        r: &mut CaseResult,
        glsl: &str,
        range: (f64, f64),
        integer: bool,
        filter: Filter,
        dims: usize,
    ) -> Result<()> {
        if integer {
            // The same f32 positions and weights on both sides, unorm8 texels times dyadic
            // weights summed as integers, divided once: the f32 result is the exact rational
            // rounded once, on both sides.
            let rounded: Vec<[f64; 4]> = self
                .value
                .iter()
                .map(|v| v.map(|c| c as f32 as f64))
                .collect();
            return r.check(
                &format!("{glsl} = CPU value (integer path, bit for bit)"),
                field_of(&self.gpu, range),
                field_of(&rounded, range),
                &Tolerance::Exact,
            );
        }
        let rel = f32_sum_error(filter, dims);
        let mut lo = Vec::with_capacity(self.value.len());
        let mut hi = Vec::with_capacity(self.value.len());
        for (v, &scale) in self.value.iter().zip(&self.scale) {
            let eps = rel * scale;
            ensure!(
                eps.is_finite(),
                "{glsl}: a sample reads a texel that is not finite: no value check is possible"
            );
            lo.push(v.map(|c| c - eps));
            hi.push(v.map(|c| c + eps));
        }
        r.check(
            &format!("{glsl} = CPU value (f32 filtering)"),
            field_of(&self.gpu, range),
            field_of(&self.value, range),
            &Tolerance::Bounds {
                lo: field_of(&lo, range),
                hi: field_of(&hi, range),
                why: format!(
                    "the same f32 positions and weights on both sides; texels and the sum in \
                     f32: {:.1} ulps of the largest texel magnitude among each sample's taps",
                    rel / F32_U
                ),
            },
        )
    }
}

/// Driver samples left out of the comparison, counted by reason.
#[derive(Default)]
pub(super) struct DriverSkips {
    non_finite: usize,
    f32_overflow: usize,
    fixed_overflow: usize,
}

impl DriverSkips {
    /// Whether the driver's sample at normalised `p` on axes of `size` texels can be held to
    /// the bounds; counts it if not. `fixed`: the driver takes lavapipe's 8.8 fixed-point path.
    pub fn admit(&mut self, p: &[f32], size: &[u32], fixed: bool) -> bool {
        if p.iter().any(|c| !c.is_finite()) {
            self.non_finite += 1;
            return false;
        }
        let big = p
            .iter()
            .zip(size)
            .map(|(&c, &n)| (c as f64 * n as f64).abs())
            .fold(0.0, f64::max);
        if big > f32::MAX as f64 {
            self.f32_overflow += 1;
            return false;
        }
        if fixed && big >= FIXED_POINT_POSITION_LIMIT {
            self.fixed_overflow += 1;
            return false;
        }
        true
    }

    /// Notes what was left out and why.
    pub fn note(&self, r: &mut CaseResult) {
        r.note(format!(
            "driver: {} non-finite samples not compared (undefined in Vulkan; lavapipe returns \
             NaN or a texel)",
            self.non_finite
        ));
        if self.f32_overflow > 0 {
            r.note(format!(
                "driver: {} samples whose texel position u * n overflows f32 not compared (the \
                 driver computes it in f32: infinity, then NaN or an arbitrary texel)",
                self.f32_overflow
            ));
        }
        if self.fixed_overflow > 0 {
            r.note(format!(
                "driver: {} samples with |texel position| >= 2^23 not compared: lavapipe's 8.8 \
                 fixed-point coordinates overflow there (returns unrelated texels)",
                self.fixed_overflow
            ));
        }
    }
}

/// One matrix case of either image type: for each input `k` in `0..inputs` (`input(k)`: an
/// image of `format` and its coordinates), the GLSL sampler (`backend`: generic or
/// specialised) against the CPU bounds and value and, for the generic matrix with exact
/// weights, the driver's `VkSampler` against the bounds for the device's own sub-texel
/// precision.
pub(super) fn matrix_case<T, C>(
    gpu: &Gpu,
    params: &SamplerParams,
    format: Format,
    backend: Backend,
    inputs: usize,
    input: impl Fn(usize) -> Result<(T, Vec<C>)>,
) -> Result<CaseResult>
where
    T: TexelSource,
    C: Coord,
    for<'a> &'a [C]: Into<Coords<'a>>,
{
    let mut r = CaseResult::new();
    let filter = params.filter()?;
    let want_driver = params.subtexel_bits == 0 && backend == Backend::GlslGeneric;
    let mut dims = 2;
    let mut driver_why = None;
    let (mut glsl_rows, mut driver_rows) = (SampleRows::default(), SampleRows::default());
    let mut skips = DriverSkips::default();
    let mut integer = false;
    for k in 0..inputs {
        let (image, pts) = input(k)?;
        dims = image.dims();
        driver_why = op::driver_unsupported(params, dims, gpu.info());
        let bound = DriverBound::new(gpu.info(), params, format, dims);
        let fixed = bound.policy.lavapipe_fixed_point(params, format, dims);
        let run_driver = want_driver && driver_why.is_none();
        let gi = op::upload_chain(gpu, std::slice::from_ref(&image), run_driver)?;
        let (values, _) = op::sample(gpu, &gi, params, &pts[..], backend)?;
        let reference = Reference::new(&image, dims, params)?;
        integer = reference.is_integer_path();
        let prec = pair::glsl_precision(params, dims);
        for (p, v) in pts.iter().zip(&values) {
            glsl_rows.push(*v, &reference.checked_sample(p.uvw(), &prec)?);
        }
        if run_driver {
            let (dv, _) = op::sample(gpu, &gi, params, &pts[..], Backend::Driver)?;
            let size = TexelSource::size(&image);
            for (p, v) in pts.iter().zip(&dv) {
                if skips.admit(&p.uvw()[..dims], &size[..dims], fixed) {
                    driver_rows.push(*v, &reference.checked_sample(p.uvw(), &bound.prec)?);
                }
            }
        }
    }
    let range = display_range(format);
    let glsl = match backend {
        Backend::Glsl => "GLSL (specialised)",
        _ => "GLSL",
    };
    glsl_rows.check_bounds(
        &mut r,
        &format!("{glsl} inside CPU bounds"),
        range,
        "f32 coordinates (2 ulps of the texel position), the sampler's own weights (N-bit: \
         either neighbour on the grid), f32 filtering"
            .into(),
    )?;
    glsl_rows.check_values(&mut r, glsl, range, integer, filter, dims)?;
    if want_driver {
        match &driver_why {
            Some(why) => r.note(why.to_string()),
            None => {
                let bound = DriverBound::new(gpu.info(), params, format, dims);
                r.note(bound.path(params, format, dims));
                skips.note(&mut r);
                let vk = if dims == 3 {
                    "driver 3D VkSampler"
                } else {
                    "driver VkSampler"
                };
                driver_rows.check_bounds(
                    &mut r,
                    &format!("{vk} inside CPU bounds ({}-bit sub-texel)", bound.bits),
                    range,
                    bound.why,
                )?;
            }
        }
    }
    Ok(r)
}

/// [`matrix_case`] over a registry's `sizes`: input `k` is `image(sizes[k], format, seed)` at
/// `points(sizes[k], convention, seed)`, with `seed = base + k * step + format` (`seeds`:
/// `(base, step)`, each registry's own, so its textures and points stay what they are).
#[allow(clippy::too_many_arguments)]
pub(super) fn sized_matrix_case<S, T, C>(
    gpu: &Gpu,
    params: &SamplerParams,
    format: Format,
    backend: Backend,
    sizes: &[S],
    seeds: (u64, u64),
    image: impl Fn(S, Format, u64) -> Result<T>,
    points: impl Fn(S, Convention, u64) -> Vec<C>,
) -> Result<CaseResult>
where
    S: Copy,
    T: TexelSource,
    C: Coord,
    for<'a> &'a [C]: Into<Coords<'a>>,
{
    let conv = params.convention()?;
    matrix_case(gpu, params, format, backend, sizes.len(), |k| {
        let size = sizes[k];
        let seed = seeds.0 + k as u64 * seeds.1 + format as u64;
        Ok((image(size, format, seed)?, points(size, conv, seed)))
    })
}

/// Extreme coordinate values the matrices sample at: zero, the unit, large and near-overflow
/// magnitudes, a tiny one either side of zero, NaN and the infinities.
pub(super) const EXTREMES: [f32; 12] = [
    0.0,
    1.0,
    -1.0,
    1e6,
    -1e6,
    3e38,
    -3e38,
    1e-30,
    -1e-30,
    f32::NAN,
    f32::INFINITY,
    f32::NEG_INFINITY,
];

/// `pts` padded with `fill` to whole rows of [`ROW`].
pub(super) fn pad_rows<C: Copy>(mut pts: Vec<C>, fill: C) -> Vec<C> {
    while pts.len() % ROW != 0 {
        pts.push(fill);
    }
    pts
}

/// The next f32 above `x` (the smallest subnormal above zero).
pub(super) fn next_up(x: f32) -> f32 {
    if x == 0.0 {
        f32::from_bits(1)
    } else if x > 0.0 {
        f32::from_bits(x.to_bits() + 1)
    } else {
        f32::from_bits(x.to_bits() - 1)
    }
}

/// The next f32 below `x`.
pub(super) fn next_down(x: f32) -> f32 {
    -next_up(-x)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::sampler::{Convention, Origin, SamplerParams, Wrap};
    use crate::reference::sampler::{Precision, Reference};
    use crate::texture::Texture2D;

    /// An RGBA32F 8 x 8 texture of 0.25 everywhere but texel (0, 0), which is `odd`.
    fn texture(odd: [f32; 4]) -> Texture2D {
        let data = (0..64)
            .flat_map(|i| if i == 0 { odd } else { [0.25; 4] })
            .flat_map(f32::to_le_bytes)
            .collect();
        Texture2D::new(8, 8, Format::Rgba32f, data).unwrap()
    }

    /// The value check's verdict on `gpu` at the texture's centre.
    fn value_check(tex: &Texture2D, gpu: [f32; 4]) -> Result<bool> {
        let p = SamplerParams::new(
            Filter::Linear,
            [Wrap::Repeat; 3],
            Convention::Center,
            Origin::UpperLeft,
        );
        let r = Reference::new(tex, 2, &p)?;
        let s = r.checked_sample([0.5, 0.5, 0.0], &Precision::f32_sampler(&p, 2))?;
        let mut rows = SampleRows::default();
        rows.push(gpu, &s);
        let mut res = CaseResult::new();
        rows.check_values(&mut res, "GLSL", (0.0, 1.0), false, Filter::Linear, 2)?;
        Ok(res.checks.iter().all(|c| c.comparison.passed))
    }

    #[test]
    fn the_value_check_scales_with_the_samples_own_taps() {
        // An HDR texel elsewhere: its 1e6 once gave +-0.7 of slack everywhere, and a bogus
        // result passed; now the right value passes and a bogus one fails.
        let hdr = texture([1e6, -1e6, 1e6, 1.0]);
        assert!(value_check(&hdr, [0.25; 4]).unwrap());
        assert!(!value_check(&hdr, [123.0, -7.0, 42.0, 0.0]).unwrap());
        assert!(!value_check(&hdr, [0.2501, 0.25, 0.25, 0.25]).unwrap());
        // An infinite texel elsewhere: the same (it made every tolerance infinite).
        let inf = texture([f32::INFINITY, 0.0, 0.0, 1.0]);
        assert!(value_check(&inf, [0.25; 4]).unwrap());
        assert!(!value_check(&inf, [0.2501, 0.25, 0.25, 0.25]).unwrap());
    }

    #[test]
    fn a_bound_that_is_not_finite_is_an_error_not_a_pass() {
        let mut rows = SampleRows::default();
        let s = Sample {
            value: [0.25; 4],
            lo: [f64::NEG_INFINITY; 4],
            hi: [f64::INFINITY; 4],
            tap_max_abs: 0.25,
        };
        rows.push([0.25; 4], &s);
        let mut res = CaseResult::new();
        assert!(rows
            .check_bounds(&mut res, "GLSL", (0.0, 1.0), "test".into())
            .is_err());
        let s = Sample {
            tap_max_abs: f64::INFINITY,
            ..s
        };
        let mut rows = SampleRows::default();
        rows.push([0.25; 4], &s);
        assert!(rows
            .check_values(&mut res, "GLSL", (0.0, 1.0), false, Filter::Linear, 2)
            .is_err());
        assert!(res.checks.is_empty());
    }
}
