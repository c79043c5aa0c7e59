//! Sampling at level 0 on both sides: the GLSL sampler or the driver's `VkSampler`
//! ([`crate::gpu::ops::sample`]) and the CPU reference ([`crate::reference::sampler`]) on the
//! same image, sampler and points, with the bounds that relate them. The shared step of
//! `texmap sample` and `texmap volume` (one device or several), the 2D and volume cases, the
//! probes and the demo.
//!
//! One sampler serves 2D textures and volumes (as the op does), so one file holds both pairs:
//! the volume entry points are the same functions given a [`crate::texture::Volume`] and
//! `[f32; 3]` points ([`run`], [`on_device`], [`glsl_samples`], [`DriverBound::new`] with `dims` 3,
//! [`DriverBound::samples`], [`verdicts`]).
//!
//! Bounds, each with its derivation beside the reference:
//! - GLSL sampler inside the reference's bounds: [`glsl_precision`] (f32 coordinates, the
//!   sampler's own weights, f32 filtering; [`Precision::f32_sampler`]).
//! - GLSL sampler against the reference's value: bit for bit on the integer path (unorm8 texels,
//!   dyadic weights: the same rational rounded once on both sides), else within the f32
//!   filtering error of each sample's own taps ([`value_bounds`]).
//! - The driver's `VkSampler` inside the reference's bounds for the device's own
//!   `subTexelPrecisionBits` ([`DriverBound`]: [`driver_precision`], the spec's freedom, with
//!   the device's [`DriverPolicy`] naming its path).
//! - The driver against the GLSL sampler: both inside the driver's interval, so at most its
//!   width apart ([`driver_vs_glsl`]).

use anyhow::Result;

use crate::compare::{compare, Comparison, DriverPolicy, Field, Tolerance};
use crate::gpu::ops::sample::{self as op, Backend, Coords, GpuImage, Output};
use crate::gpu::{DeviceInfo, Gpu};
use crate::params::sampler::SamplerParams;
use crate::reference::sampler::{
    sample_with_bounds, Coord, Precision, Reference, Sample, TexelSource,
};
use crate::reference::tolerance::{driver_precision, value_bounds, value_bounds_why};
use crate::texture::Format;

/// Why the GLSL sampler's bounds ([`glsl_precision`]) are what they are, as checks print it.
pub const GLSL_WHY: &str = "f32 coordinates, the sampler's weights, f32 filtering";

/// The precision the GLSL sampler is held to over `dims` axes: f32 coordinates, its own
/// weights (N-bit: either neighbour on the grid), f32 filtering.
pub fn glsl_precision(params: &SamplerParams, dims: usize) -> Precision {
    Precision::f32_sampler(params, dims)
}

/// The reference's samples of `image` at `points` under the GLSL sampler's bounds.
pub fn glsl_samples<T: TexelSource, C: Coord>(
    image: &T,
    params: &SamplerParams,
    points: &[C],
) -> Result<Vec<Sample>> {
    sample_with_bounds(image, params, points, &glsl_precision(params, image.dims()))
}

/// What the driver's `VkSampler` is held to on one device: the spec's freedom at the device's
/// `subTexelPrecisionBits` ([`driver_precision`]), why, and the device's policy (which path
/// the driver takes).
pub struct DriverBound {
    /// The precision the driver's samples are held to.
    pub prec: Precision,
    /// Why `prec` is what it is.
    pub why: String,
    /// The device's `subTexelPrecisionBits`.
    pub bits: u32,
    /// The device's policy.
    pub policy: DriverPolicy,
}

impl DriverBound {
    /// The bound for `params` on a `format` image of `dims` axes on the device `info`
    /// describes.
    pub fn new(info: &DeviceInfo, params: &SamplerParams, format: Format, dims: usize) -> Self {
        let bits = info.sub_texel_precision_bits;
        let (prec, why) = driver_precision(params, format, bits, dims);
        Self {
            prec,
            why,
            bits,
            policy: DriverPolicy::for_driver(info.driver_id),
        }
    }

    /// The reference's samples of `image` at `points` under this bound.
    pub fn samples<T: TexelSource, C: Coord>(
        &self,
        image: &T,
        params: &SamplerParams,
        points: &[C],
    ) -> Result<Vec<Sample>> {
        sample_with_bounds(image, params, points, &self.prec)
    }

    /// The driver's path for `params` on a `format` image of `dims` axes, as the notes say it:
    /// `policy (path)`.
    pub fn path(&self, params: &SamplerParams, format: Format, dims: usize) -> String {
        format!(
            "driver path ({}): {}",
            self.policy.name,
            self.policy.sampler_path(params, format, dims)
        )
    }
}

/// Runs `backend` on `image` (uploaded with `op::upload_chain`) with `params` at `coords`:
/// its values and GPU milliseconds.
pub fn run(
    gpu: &Gpu,
    image: &GpuImage,
    params: &SamplerParams,
    coords: Coords,
    backend: Backend,
) -> Result<(Vec<[f32; 4]>, f64)> {
    let prepared = op::prepare(gpu, image, params, coords, backend, Output::F32)?;
    let ms = prepared.run(gpu)? * 1e-6;
    Ok((prepared.read(gpu)?, ms))
}

/// [`run`], its values stored as unorm8 codes (an 8-bit image output: 4 bytes a sample).
pub fn run_unorm8(
    gpu: &Gpu,
    image: &GpuImage,
    params: &SamplerParams,
    coords: Coords,
    backend: Backend,
) -> Result<(Vec<[u8; 4]>, f64)> {
    let prepared = op::prepare(gpu, image, params, coords, backend, Output::Unorm8)?;
    let ms = prepared.run(gpu)? * 1e-6;
    Ok((prepared.read_unorm8(gpu)?, ms))
}

/// The driver's `VkSampler` on one device: `image` uploaded for it and sampled with `params`
/// at `coords`, with the reference's samples at `points` under the device's [`DriverBound`].
pub fn on_device<T: TexelSource, C: Coord>(
    gpu: &Gpu,
    image: &T,
    params: &SamplerParams,
    coords: Coords,
    points: &[C],
) -> Result<(Vec<[f32; 4]>, Vec<Sample>, DriverBound)> {
    let gt = op::upload_chain(gpu, std::slice::from_ref(image), true)?;
    let (values, _) = run(gpu, &gt, params, coords, Backend::Driver)?;
    let bound = DriverBound::new(gpu.info(), params, image.format(), image.dims());
    let samples = bound.samples(image, params, points)?;
    Ok((values, samples, bound))
}

/// One backend's values at every point, by its name (`gpu`, `cpu`, `driver`).
pub struct Run {
    /// The backend's name.
    pub name: &'static str,
    /// Its values, one per point.
    pub values: Vec<[f32; 4]>,
}

/// Rows of RGBA as a field of one row.
pub fn row_field(rows: impl Iterator<Item = [f64; 4]>) -> Field {
    let data: Vec<f64> = rows.flatten().collect();
    Field::new((data.len() / 4) as u32, 1, 4, data)
}

fn values_field(values: &[[f32; 4]]) -> Field {
    row_field(values.iter().map(|v| v.map(|c| c as f64)))
}

/// The points whose coordinates are NaN or infinite: where the driver's result is undefined
/// (the Vulkan spec), so its pairs leave them out.
pub fn undefined_points<C: Coord>(points: &[C]) -> Vec<usize> {
    (0..points.len())
        .filter(|&i| !points[i].uvw().iter().all(|c| c.is_finite()))
        .collect()
}

fn bounds(s: &[Sample], why: String) -> Tolerance {
    Tolerance::Bounds {
        lo: row_field(s.iter().map(|s| s.lo)),
        hi: row_field(s.iter().map(|s| s.hi)),
        why,
    }
}

/// The GLSL sampler's values `g` against the reference's samples `s` (its own bounds): inside
/// the bounds, and against the value (bit for bit on the integer path, else [`value_bounds`]).
fn glsl_checks<T: TexelSource>(
    image: &T,
    params: &SamplerParams,
    g: &Run,
    s: &[Sample],
) -> Result<[Comparison; 2]> {
    let dims = image.dims();
    let ref_field = row_field(s.iter().map(|s| s.value));
    let inside = compare(
        "gpu vs cpu (bounds)",
        &values_field(&g.values),
        &ref_field,
        &bounds(s, GLSL_WHY.into()),
    )?;
    let integer = Reference::new(image, dims, params)?.is_integer_path();
    let (reference, tol) = if integer {
        let rounded = row_field(s.iter().map(|s| s.value.map(|c| c as f32 as f64)));
        (rounded, Tolerance::Exact)
    } else {
        let filter = params.filter()?;
        let (lo, hi) = value_bounds(s, filter, dims)
            .map_err(|e| anyhow::anyhow!("gpu vs cpu (value): {e}"))?;
        let tol = Tolerance::Bounds {
            lo: row_field(lo.into_iter()),
            hi: row_field(hi.into_iter()),
            why: value_bounds_why(filter, dims),
        };
        (ref_field, tol)
    };
    let value = compare(
        "gpu vs cpu (value)",
        &values_field(&g.values),
        &reference,
        &tol,
    )?;
    Ok([inside, value])
}

/// The driver's values `d` against the GLSL sampler's `g`: both inside the driver's CPU
/// interval (`ds`) means they differ by at most its width.
pub fn driver_vs_glsl(d: &Run, g: &Run, ds: &[Sample]) -> Result<Comparison> {
    let gf = values_field(&g.values);
    let width: Vec<f64> = ds
        .iter()
        .flat_map(|s| (0..4).map(move |c| s.hi[c] - s.lo[c]))
        .collect();
    let shifted = |sign: f64| {
        Field::new(
            gf.width,
            1,
            4,
            gf.data
                .iter()
                .zip(&width)
                .map(|(v, w)| v + sign * w)
                .collect(),
        )
    };
    Ok(compare(
        "driver vs gpu",
        &values_field(&d.values),
        &gf,
        &Tolerance::Bounds {
            lo: shifted(-1.0),
            hi: shifted(1.0),
            why: "within the width of the driver's CPU interval of the GPU value".into(),
        },
    )?)
}

/// The verdict per pair of the backends that ran (`runs`, by name) on `image` at `points`:
/// GPU vs CPU (bounds and value), driver vs CPU (bounds at the device's sub-texel bits, `info`
/// the device), GPU vs driver. The driver's pairs leave out [`undefined_points`].
pub fn verdicts<T: TexelSource, C: Coord>(
    image: &T,
    params: &SamplerParams,
    points: &[C],
    runs: &[Run],
    info: Option<&DeviceInfo>,
) -> Result<Vec<Comparison>> {
    let get = |n: &str| runs.iter().find(|r| r.name == n);
    let mut out = Vec::new();
    let s = glsl_samples(image, params, points)?;
    if let Some(g) = get("gpu") {
        out.extend(glsl_checks(image, params, g, &s)?);
    }
    if let (Some(d), Some(info)) = (get("driver"), info) {
        let kept: Vec<usize> = (0..points.len())
            .filter(|&i| points[i].uvw().iter().all(|c| c.is_finite()))
            .collect();
        let subset = |r: &Run| Run {
            name: r.name,
            values: kept.iter().map(|&i| r.values[i]).collect(),
        };
        let (d, g) = (&subset(d), get("gpu").map(subset));
        let driver_points: Vec<C> = kept.iter().map(|&i| points[i]).collect();
        let bound = DriverBound::new(info, params, image.format(), image.dims());
        let ds = bound.samples(image, params, &driver_points)?;
        out.push(compare(
            "driver vs cpu (bounds)",
            &values_field(&d.values),
            &row_field(ds.iter().map(|s| s.value)),
            &bounds(&ds, bound.why),
        )?);
        if let Some(g) = &g {
            out.push(driver_vs_glsl(d, g, &ds)?);
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(lo: f64, hi: f64) -> Sample {
        Sample {
            value: [(lo + hi) / 2.0; 4],
            lo: [lo; 4],
            hi: [hi; 4],
            tap_max_abs: hi,
        }
    }

    #[test]
    fn undefined_points_are_those_with_a_nan_or_infinite_coordinate() {
        let pts = [
            [0.5f32, 0.5],
            [f32::NAN, 0.0],
            [0.0, f32::INFINITY],
            [1e30, -1e30],
        ];
        assert_eq!(undefined_points(&pts), vec![1, 2]);
        let pts3 = [[0.5f32, 0.5, f32::NEG_INFINITY], [0.0; 3]];
        assert_eq!(undefined_points(&pts3), vec![0]);
    }

    #[test]
    fn driver_and_glsl_agree_within_the_width_of_the_drivers_interval() {
        // The interval [0.25, 0.5] is 0.25 wide: the driver 0.2 from the GLSL value passes,
        // 0.3 fails.
        let ds = [sample(0.25, 0.5)];
        let run = |v: f32, name| Run {
            name,
            values: vec![[v; 4]],
        };
        let g = run(0.3, "gpu");
        assert!(driver_vs_glsl(&run(0.5, "driver"), &g, &ds).unwrap().passed);
        assert!(!driver_vs_glsl(&run(0.6, "driver"), &g, &ds).unwrap().passed);
    }
}
