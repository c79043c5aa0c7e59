//! Probes of a driver's `VkSampler` where the spec leaves the implementation freedom, measured
//! with texmap itself: the figures of the README's Drivers table.
//!
//! - `probes/mip-lerp/driver/<format>`: the weight of the blend between two mip levels. A
//!   two-level chain, level 0 all 0 and level 1 all 1, sampled with `textureLod` at every
//!   `lambda = i / 8192` in `[0, 1]`: the result is the weight itself, so its steps give the
//!   weight's grid and its offsets from `lambda` the rounding. Held to the spec's
//!   `mipmapPrecisionBits` (the weight resolves to at least that many bits).
//! - `probes/aniso/driver/rgba8`: anisotropic footprints at ratios 1 to 8 and five angles on a
//!   texture of distinct texels; the driver's result (maximum anisotropy 16) against the box
//!   integral of level 0 over the footprint's parallelogram, beside isotropic trilinear's
//!   distance for scale. The spec does not bound anisotropic filtering: the verdict is only that
//!   every value is a weighted average of texels (inside the texture's range); the distances are
//!   the case's notes.
//! - `probes/large-coords/<wrap>/<filter>/rgba8`: repeat and mirrored-repeat at `|u|` up to
//!   100000 (positions below 2^21, inside the sampler's position limit and lavapipe's 8.8
//!   path's 2^23), judged against the reference's bounds at the device's sub-texel bits as
//!   every driver case is. SwiftShader's 16-bit path forms `u * 65536` as a 32-bit integer
//!   before it takes the fraction, which overflows at `|u| >= 32768`.

use anyhow::{Context, Result};

use super::{Case, CaseResult};
use crate::compare::{Field, Tolerance};
use crate::gpu::ops::sample::{self as op, Backend, Coords, Lod, LodPoints, Output};
use crate::gpu::Gpu;
use crate::pair::sample as pair;
use crate::params::lod::{LodParams, Mipmap, SOURCE_EXPLICIT, SOURCE_GRADIENTS};
use crate::params::sampler::{Convention, Filter, Origin, SamplerParams, Wrap};
use crate::reference::sampler::sample_values;
use crate::texture::{Format, Texture2D};

/// The mip-lerp probe's `lambda` grid: `1 / LERP_STEPS` apart, finer than any weight grid a
/// driver is known to use (16 bits would show as steps of 1 here).
const LERP_STEPS: u32 = 8192;

/// The fine sweep's step: `2^-21` levels.
const FINE_STEP: f64 = 1.0 / 2_097_152.0;

/// The magnitudes the large-coordinate probe places its points at, either side of `2^15`.
const MAGNITUDES: [f64; 10] = [
    0.0, 1000.0, 32000.0, 32768.0, 40000.0, 65536.0, 100000.0, -32769.0, -40000.0, -100000.0,
];

/// Points per magnitude.
const PER_MAGNITUDE: usize = 32;

/// Every probe case.
pub fn cases() -> Vec<Case> {
    let mut cases = Vec::new();
    for format in [Format::Rgba8, Format::Rgba32f] {
        cases.push(Case::new(
            format!("probes/mip-lerp/driver/{format}"),
            move |gpu| mip_lerp_case(gpu, format),
        ));
    }
    cases.push(Case::new("probes/aniso/driver/rgba8", aniso_case));
    for wrap in [Wrap::Repeat, Wrap::MirroredRepeat] {
        for filter in [Filter::Nearest, Filter::Linear] {
            cases.push(Case::new(
                format!(
                    "probes/large-coords/{}/{}/rgba8",
                    wrap.name(),
                    filter.name(2)
                ),
                move |gpu| large_coords_case(gpu, wrap, filter),
            ));
        }
    }
    cases
}

/// A small deterministic generator of numbers in `[0, 1)` (the cases' points are fixed).
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

fn field(rows: impl Iterator<Item = [f64; 4]>) -> Field {
    let data: Vec<f64> = rows.flatten().collect();
    Field::new((data.len() / 4) as u32, 1, 4, data)
}

/// A `w` x `h` texture of one value in every channel (alpha 1).
fn constant(w: u32, h: u32, format: Format, v: f64) -> Result<Texture2D> {
    let texel: Vec<u8> = match format {
        Format::Rgba8 => {
            let b = (v * 255.0).round() as u8;
            vec![b, b, b, 255]
        }
        Format::Rgba32f => [v as f32, v as f32, v as f32, 1.0]
            .iter()
            .flat_map(|c| c.to_le_bytes())
            .collect(),
        f => anyhow::bail!("mip-lerp probe: format {f} is not probed"),
    };
    Texture2D::new(w, h, format, texel.repeat((w * h) as usize))
}

/// What the steps of a measured weight `w(lambda)` say: its grid and its rounding.
#[derive(Debug, Clone, PartialEq)]
pub struct LerpGrid {
    /// Distinct weights seen.
    pub distinct: usize,
    /// The most common step between successive distinct weights.
    pub step: f64,
    /// The least and greatest `w - lambda`.
    pub offset: (f64, f64),
    /// Whether `w` never decreases as `lambda` grows.
    pub monotonic: bool,
}

impl LerpGrid {
    /// The grid of the weights `w[i]` measured at `lambda[i]` (increasing).
    pub fn measure(lambda: &[f64], w: &[f64]) -> LerpGrid {
        let mut distinct: Vec<f64> = w.to_vec();
        distinct.sort_by(f64::total_cmp);
        distinct.dedup();
        // The most common step (a weight grid has one; the output's rounding may add others).
        let mut steps: Vec<f64> = distinct.windows(2).map(|p| p[1] - p[0]).collect();
        steps.sort_by(f64::total_cmp);
        let mut best = (0usize, f64::NAN);
        let mut i = 0;
        while i < steps.len() {
            // Steps within a part in 10^6 of each other are one step (f32 noise).
            let j = steps[i..]
                .iter()
                .position(|s| *s > steps[i] * (1.0 + 1e-6))
                .map_or(steps.len(), |k| i + k);
            if j - i > best.0 {
                best = (j - i, steps[i]);
            }
            i = j;
        }
        let offsets = w.iter().zip(lambda).map(|(&v, &l)| v - l);
        LerpGrid {
            distinct: distinct.len(),
            step: best.1,
            offset: offsets.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), d| {
                (lo.min(d), hi.max(d))
            }),
            monotonic: w.windows(2).all(|p| p[1] >= p[0]),
        }
    }

    /// The weight's bits: `log2(1 / step)`, to the nearest tenth.
    pub fn bits(&self) -> f64 {
        (-self.step.log2() * 10.0).round() / 10.0
    }

    /// How the weight rounds `lambda` onto its grid, in words (offsets in steps of the grid).
    pub fn rounding(&self) -> String {
        let (lo, hi) = (self.offset.0 / self.step, self.offset.1 / self.step);
        // f32 noise in the value, a hundredth of a step.
        let tiny = 1e-2;
        if self.distinct as u32 > LERP_STEPS {
            "continuous (finer than the probe's grid)".into()
        } else if hi <= tiny {
            format!("truncated: w <= lambda, by up to {:.2} steps", -lo)
        } else if lo >= -tiny {
            format!("rounded up: w >= lambda, by up to {hi:.2} steps")
        } else if lo >= -0.5 - tiny && hi <= 0.5 + tiny {
            "rounded to nearest".into()
        } else {
            format!("w - lambda in [{lo:.2}, {hi:.2}] steps")
        }
    }
}

/// The mip-lerp probe on `format`: see the module's notes.
fn mip_lerp_case(gpu: &Gpu, format: Format) -> Result<CaseResult> {
    let mut r = CaseResult::new();
    let levels = [constant(4, 4, format, 0.0)?, constant(2, 2, format, 1.0)?];
    let gt = op::upload_chain(gpu, &levels, true)?;
    let params = SamplerParams::new(
        Filter::Nearest,
        [Wrap::Repeat; 3],
        Convention::Center,
        Origin::UpperLeft,
    );
    // The whole level, 2^-13 apart, then a window of 2^-8 levels at 2^-21 (exact in f32):
    // the first shows a coarse grid's rounding, the second grids of up to 20 bits.
    let n = LERP_STEPS as usize + 1;
    let mut lods: Vec<f32> = (0..n).map(|i| i as f32 / LERP_STEPS as f32).collect();
    lods.extend((0..n).map(|i| 0.25 + i as f32 * FINE_STEP as f32));
    let pts = vec![[0.5f32, 0.5]; lods.len()];
    let lod = Lod {
        params: LodParams::new(Mipmap::Linear, 2, SOURCE_EXPLICIT),
        points: LodPoints::Lod(&lods),
    };
    let prepared = op::prepare_lod(
        gpu,
        &gt,
        &params,
        Some(&lod),
        Coords::Points2(&pts),
        Backend::Driver,
        Output::F32,
        true,
    )?;
    prepared.run(gpu)?;
    let values = prepared.read(gpu)?;
    let w: Vec<f64> = values.iter().map(|v| v[0] as f64).collect();
    let l: Vec<f64> = lods.iter().map(|&x| x as f64).collect();
    let coarse = LerpGrid::measure(&l[..n], &w[..n]);
    let fine = LerpGrid::measure(&l[n..], &w[n..]);
    // A grid coarser than the probe's shows on the whole level; a finer one in the window.
    let g = if coarse.distinct < n { &coarse } else { &fine };
    let info = gpu.info();
    let spec_bits = info.mipmap_precision_bits;
    r.note(format!(
        "mip lerp weight ({format}, textureLod, level 0 all 0 and level 1 all 1): {} bits \
         (step {:.6e}), {}; w - lambda in [{:.3e}, {:.3e}]; {} distinct weights over lambda \
         in [0, 1] at 2^-13, {} over [0.25, 0.25 + 2^-8] at 2^-21; monotonic {}; the device \
         reports mipmapPrecisionBits {spec_bits}",
        g.bits(),
        g.step,
        g.rounding(),
        g.offset.0,
        g.offset.1,
        coarse.distinct,
        fine.distinct,
        coarse.monotonic && fine.monotonic
    ));
    // The spec: the blend resolves lambda's fraction to 2^-mipmapPrecisionBits at least, so
    // the weight's step is at most that (and it never steps back).
    let one = |x: f64| Field::new(1, 1, 1, vec![x]);
    r.check(
        "mip lerp weight step within 2^-mipmapPrecisionBits",
        one(g.step),
        one(0.0),
        &Tolerance::Abs {
            eps: (-(spec_bits as f64)).exp2(),
            why: format!(
                "the spec's mipmapPrecisionBits ({spec_bits}): the weight between two levels \
                 resolves lambda to at least that many bits"
            ),
        },
    )?;
    r.check(
        "mip lerp weight never decreases",
        one(if coarse.monotonic && fine.monotonic {
            1.0
        } else {
            0.0
        }),
        one(1.0),
        &Tolerance::Exact,
    )?;
    Ok(r)
}

/// The box integral of `tex`'s bilinear reconstruction over the parallelogram
/// `p + s gx + t gy`, `s, t` in `[-1/2, 1/2]`, by the midpoint rule on `k` x `k` subsamples.
fn box_integral(
    tex: &Texture2D,
    params: &SamplerParams,
    p: [f64; 2],
    gx: [f64; 2],
    gy: [f64; 2],
    k: usize,
) -> Result<[f64; 4]> {
    let mut sub = Vec::with_capacity(k * k);
    for j in 0..k {
        for i in 0..k {
            let (s, t) = (
                (i as f64 + 0.5) / k as f64 - 0.5,
                (j as f64 + 0.5) / k as f64 - 0.5,
            );
            sub.push([
                (p[0] + s * gx[0] + t * gy[0]) as f32,
                (p[1] + s * gx[1] + t * gy[1]) as f32,
            ]);
        }
    }
    let v = sample_values(tex, params, &sub)?;
    let mut sum = [0.0f64; 4];
    for x in &v {
        for c in 0..4 {
            sum[c] += x[c];
        }
    }
    Ok(sum.map(|s| s / v.len() as f64))
}

/// The probe's footprints: the minor axis 2 texels, the major 2 r texels, at five angles,
/// `PER` random points each.
const RATIOS: [u32; 4] = [1, 2, 4, 8];
const ANGLES: [f64; 5] = [0.0, 30.0, 45.0, 60.0, 90.0];
const PER: usize = 8;

/// The anisotropy probe's points on a `size` texture: each point, its gradients and its
/// footprint's ratio of axes, with the f32 coordinates and gradients the driver gets.
struct Footprints {
    pts: Vec<[f64; 2]>,
    grads: Vec<([f64; 2], [f64; 2])>,
    keys: Vec<u32>,
    pts32: Vec<[f32; 2]>,
    g32: Vec<[f32; 4]>,
}

impl Footprints {
    fn new(size: u32) -> Self {
        let mut rng = Lcg(0x5eed_a150);
        let (mut pts, mut grads, mut keys) = (Vec::new(), Vec::new(), Vec::new());
        for &ratio in &RATIOS {
            for &deg in &ANGLES {
                let a = deg.to_radians();
                let minor = 2.0 / size as f64;
                let major = minor * ratio as f64;
                let gx = [major * a.cos(), major * a.sin()];
                let gy = [-minor * a.sin(), minor * a.cos()];
                for _ in 0..PER {
                    pts.push([rng.next(), rng.next()]);
                    grads.push((gx, gy));
                    keys.push(ratio);
                }
            }
        }
        let pts32 = pts.iter().map(|p| [p[0] as f32, p[1] as f32]).collect();
        let g32 = grads
            .iter()
            .map(|(x, y)| [x[0] as f32, x[1] as f32, y[0] as f32, y[1] as f32])
            .collect();
        Self {
            pts,
            grads,
            keys,
            pts32,
            g32,
        }
    }

    /// The box integral of level 0 over each footprint, at the f32 coordinates the driver
    /// gets.
    fn boxes(&self, tex: &Texture2D, params: &SamplerParams) -> Result<Vec<[f64; 4]>> {
        let mut boxes = Vec::with_capacity(self.pts.len());
        for (p, (gx, gy)) in self.pts.iter().zip(&self.grads) {
            let p = [p[0] as f32 as f64, p[1] as f32 as f64];
            boxes.push(box_integral(tex, params, p, *gx, *gy, 48)?);
        }
        Ok(boxes)
    }

    /// Per ratio, the largest and mean distance (over RGB) of `vals` to the `boxes`.
    fn stats(&self, ratio: u32, vals: &[[f32; 4]], boxes: &[[f64; 4]]) -> (f64, f64) {
        let dist = |v: &[f32; 4], b: &[f64; 4]| {
            (0..3)
                .map(|c| (v[c] as f64 - b[c]).abs())
                .fold(0.0, f64::max)
        };
        let d: Vec<f64> = (0..self.pts.len())
            .filter(|&i| self.keys[i] == ratio)
            .map(|i| dist(&vals[i], &boxes[i]))
            .collect();
        let max = d.iter().copied().fold(0.0, f64::max);
        (max, d.iter().sum::<f64>() / d.len() as f64)
    }
}

/// The driver's `VkSampler` with anisotropy `n`, mip linear from the footprints' gradients,
/// over the chain `gt` of `levels` levels.
fn driver_aniso(
    gpu: &Gpu,
    gt: &op::GpuImage,
    levels: u32,
    params: &SamplerParams,
    fp: &Footprints,
    n: u32,
) -> Result<Vec<[f32; 4]>> {
    let lod = Lod {
        params: LodParams::new(Mipmap::Linear, levels, SOURCE_GRADIENTS).with_anisotropy(n),
        points: LodPoints::Grad(&fp.g32),
    };
    let prepared = op::prepare_lod(
        gpu,
        gt,
        params,
        Some(&lod),
        Coords::Points2(&fp.pts32),
        Backend::Driver,
        Output::F32,
        true,
    )?;
    prepared.run(gpu)?;
    Ok(prepared.read(gpu)?)
}

/// The anisotropy probe: see the module's notes.
fn aniso_case(gpu: &Gpu) -> Result<CaseResult> {
    let mut r = CaseResult::new();
    let size = 64u32;
    // White noise: content at every scale, so a footprint's shape changes its average.
    let mut noise = Lcg(0x0a15_0e5e);
    let tex = Texture2D::from_fn(size, size, Format::Rgba8, |_, _| {
        let mut c = || (noise.next() * 255.0).round() / 255.0;
        [c(), c(), c(), 1.0]
    })?;
    let levels = crate::reference::lod::chain(&tex, 7)?;
    let gt = op::upload_chain(gpu, &levels, true)?;
    let params = SamplerParams::new(
        Filter::Linear,
        [Wrap::Repeat; 3],
        Convention::Center,
        Origin::UpperLeft,
    );
    let info = gpu.info();
    let max_aniso = (info.max_sampler_anisotropy.floor() as u32).clamp(1, 16);
    let fp = Footprints::new(size);
    let boxes = fp.boxes(&tex, &params)?;
    let n_levels = levels.len() as u32;
    let aniso = driver_aniso(gpu, &gt, n_levels, &params, &fp, max_aniso)?;
    let iso = driver_aniso(gpu, &gt, n_levels, &params, &fp, 1)?;
    let mut lines = Vec::new();
    for &ratio in &RATIOS {
        let (am, aa) = fp.stats(ratio, &aniso, &boxes);
        let (im, ia) = fp.stats(ratio, &iso, &boxes);
        lines.push(format!(
            "ratio {ratio}: anisotropic max {am:.4} mean {aa:.4}, isotropic max {im:.4} \
             mean {ia:.4}"
        ));
    }
    r.note(format!(
        "distance to the box integral of level 0 over the footprint (max over RGB, {} angles x \
         {PER} points per ratio, maxAnisotropy {max_aniso}): {}",
        ANGLES.len(),
        lines.join("; ")
    ));
    // Any filter with non-negative weights summing to 1 stays inside the texels' range.
    let (lo, hi) = texel_range(&tex);
    let n = fp.pts.len();
    let rows = |v: [f64; 4]| field(std::iter::repeat_n(v, n));
    r.check(
        "anisotropic values are weighted averages of texels",
        field(aniso.iter().map(|v| v.map(|c| c as f64))),
        field(boxes.iter().copied()),
        &Tolerance::Bounds {
            lo: rows(lo.map(|c| c - 1e-6)),
            hi: rows(hi.map(|c| c + 1e-6)),
            why: "the spec leaves anisotropic filtering to the implementation; any average \
                  of texels with non-negative weights stays inside the texture's range (1e-6 \
                  for f32 rounding)"
                .into(),
        },
    )?;
    Ok(r)
}

/// The least and greatest value of every channel over `tex`'s texels.
fn texel_range(tex: &Texture2D) -> ([f64; 4], [f64; 4]) {
    use crate::reference::sampler::TexelSource;
    let (mut lo, mut hi) = ([f64::INFINITY; 4], [f64::NEG_INFINITY; 4]);
    for y in 0..tex.height {
        for x in 0..tex.width {
            let t = TexelSource::texel(tex, [x, y, 0]);
            for c in 0..4 {
                lo[c] = lo[c].min(t[c]);
                hi[c] = hi[c].max(t[c]);
            }
        }
    }
    (lo, hi)
}

/// The large-coordinate probe: see the module's notes.
fn large_coords_case(gpu: &Gpu, wrap: Wrap, filter: Filter) -> Result<CaseResult> {
    let mut r = CaseResult::new();
    let tex = Texture2D::procedural("texel-grid:16x4", Format::Rgba8)?;
    let params = SamplerParams::new(filter, [wrap; 3], Convention::Center, Origin::UpperLeft);
    let mut rng = Lcg(0x1a76e);
    let mut pts: Vec<[f32; 2]> = Vec::new();
    for m in MAGNITUDES {
        for _ in 0..PER_MAGNITUDE {
            pts.push([(m + rng.next()) as f32, rng.next() as f32]);
        }
    }
    if let Some(why) = op::driver_unsupported(&params, 2, gpu.info()) {
        anyhow::bail!("{why}");
    }
    let gt = op::upload_chain(gpu, std::slice::from_ref(&tex), true)?;
    let coords = Coords::Points2(&pts);
    let (values, _) = pair::run(gpu, &gt, &params, coords, Backend::Driver)?;
    let bound = pair::DriverBound::new(gpu.info(), &params, Format::Rgba8, 2);
    let s = bound
        .samples(&tex, &params, &pts)
        .context("the reference's bounds")?;
    let why = bound.why.clone();
    r.note(bound.path(&params, Format::Rgba8, 2));
    // Per magnitude, how many samples leave their bounds: where a failure starts.
    let outside = |i: usize| {
        (0..4).any(|c| {
            let v = values[i][c] as f64;
            !(v >= s[i].lo[c] && v <= s[i].hi[c])
        })
    };
    let per: Vec<String> = MAGNITUDES
        .iter()
        .enumerate()
        .map(|(k, m)| {
            let n = (k * PER_MAGNITUDE..(k + 1) * PER_MAGNITUDE)
                .filter(|&i| outside(i))
                .count();
            format!("|u| ~ {m}: {n}")
        })
        .collect();
    r.note(format!(
        "samples outside their bounds of {PER_MAGNITUDE} per magnitude: {}",
        per.join(", ")
    ));
    r.check(
        "driver at large coordinates inside CPU bounds",
        field(values.iter().map(|v| v.map(|c| c as f64))),
        field(s.iter().map(|s| s.value)),
        &Tolerance::Bounds {
            lo: field(s.iter().map(|s| s.lo)),
            hi: field(s.iter().map(|s| s.hi)),
            why,
        },
    )?;
    Ok(r)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_weight_grid_is_measured_with_its_rounding() {
        let n = LERP_STEPS as usize;
        let lambda = |i: usize| i as f64 / n as f64;
        // 6 bits, truncated.
        let w: Vec<f64> = (0..=n).map(|i| (lambda(i) * 64.0).floor() / 64.0).collect();
        let g = LerpGrid::measure(&(0..=n).map(lambda).collect::<Vec<_>>(), &w);
        assert_eq!((g.distinct, g.bits()), (65, 6.0));
        assert!(
            g.rounding()
                .starts_with("truncated: w <= lambda, by up to 0.99"),
            "{}",
            g.rounding()
        );
        assert!(g.monotonic);
        // 8 bits, to nearest.
        let w: Vec<f64> = (0..=n)
            .map(|i| (lambda(i) * 256.0).round() / 256.0)
            .collect();
        let g = LerpGrid::measure(&(0..=n).map(lambda).collect::<Vec<_>>(), &w);
        assert_eq!(
            (g.bits(), g.rounding().as_str()),
            (8.0, "rounded to nearest")
        );
        // Exact weights: finer than the probe.
        let w: Vec<f64> = (0..=n).map(lambda).collect();
        let g = LerpGrid::measure(&(0..=n).map(lambda).collect::<Vec<_>>(), &w);
        assert_eq!(g.rounding(), "continuous (finer than the probe's grid)");
        assert_eq!(g.bits(), 13.0);
    }
}
