//! Mip chains on both sides: the GLSL chain (`shaders/mip.comp`) or the driver's
//! `vkCmdBlitImage` chain against the CPU reference, each level with the bound that relates
//! them; the shared step of the mip cases, `texmap mip`, the benchmarks and the demo.
//!
//! Tolerances, per format (each level checked on its own):
//! - rgba8, r8: exact. Both sides compute the same integers (`params::mip`), so the GPU chain
//!   equals the reference chain level for level.
//! - rgba8-srgb: 1 LSB on colour, exact alpha, each level against the reference's step from the
//!   GPU's previous level (the same input, so differences do not compound down the chain).
//!   Why 1 LSB: the GPU's linear sum differs from the f64 one by at most `gamma_m` relative
//!   (m <= 10 roundings, see [`crate::reference::mip::f32_roundings`], plus the table's rounding:
//!   about 1e-6), and `pow` in f32 adds a few ulp of relative error; the encoded value is thus
//!   within about 1e-5 of the f64 encoding, far less than half an LSB (1/510). Rounding both to
//!   the nearest code can then differ by one code only, and only where the f64 value lies
//!   within 1e-5 of a half-code boundary.
//! - r32f, rgba32f: each output within `gamma_m * sum|w v| + u |r| + 2^-120` of the f64
//!   reference `r` of the step from the GPU's previous level: `gamma_m` for the f32 weighted
//!   sum (derivation at [`crate::reference::mip::f32_roundings`]), `u |r|` for the reference's own
//!   rounding to f32, and 2^-120 for flushed denormals (Vulkan lets a device flush them).
//! - the driver's blit: on power-of-two extents 1 LSB (8-bit) or the f32 bound with the rounding
//!   count doubled; on odd extents a different filter, its difference reported and only a sanity
//!   bound checked.

use anyhow::{ensure, Result};

use crate::compare::checks::CaseResult;
use crate::compare::{Field, Tolerance};
use crate::gpu::ops::mip as op;
use crate::gpu::ops::sample2d::vk_format;
use crate::gpu::Gpu;
use crate::params::mip::Level;
use crate::reference::mip as reference;
use crate::texture::{Format, Texture2D, Volume};

/// A level as a field: one row per (y, z); 8-bit formats as their codes (0..=255, sRGB codes
/// not decoded), so 1 LSB is 1 and differences are exact integers; floats as their values.
pub fn level_field(l: &Level) -> Field {
    let f = Field::new(
        l.size[0],
        l.size[1] * l.size[2],
        l.format.channels() as u32,
        l.channels(),
    );
    if l.format.is_8bit() {
        f.with_range(0.0, 255.0)
    } else {
        f
    }
}

/// One LSB of an 8-bit code (fields hold codes).
fn one_lsb(why: &str) -> Tolerance {
    Tolerance::Lsb {
        units: 1.0,
        quantum: 1.0,
        why: why.into(),
    }
}

/// The tolerance for level `k` of `format` and the reference it is held to: the reference
/// chain's level for unorm formats (exact), else the reference's step from `prev` (the
/// backend's own previous level).
pub fn level_check(prev: &Level, reference_chain_level: &Level) -> (Level, Tolerance) {
    let f = prev.format;
    if f.is_unorm8() {
        return (reference_chain_level.clone(), Tolerance::Exact);
    }
    let r = reference::downsample(prev);
    if f == Format::Rgba8Srgb {
        return (
            r,
            one_lsb(
                "sRGB decode, average, encode in f32 vs f64: the f32 error is far below \
                 half an LSB, so the rounded codes differ by at most one (alpha is exact)",
            ),
        );
    }
    let m = reference::f32_roundings(prev.size);
    float_step_bounds(
        prev,
        m,
        format!(
            "f32 weighted sum: gamma_{m} * sum|w v| + u|r| + 2^-120 (f32 roundings per term, \
             reference rounding, flushed denormals)"
        ),
    )
}

/// The reference's f32 step from `prev` with per-value bounds `gamma_m * sum|w v| + u|r| +
/// 2^-120`: `m` roundings per term, the reference's own rounding to f32, flushed denormals.
fn float_step_bounds(prev: &Level, m: u32, why: String) -> (Level, Tolerance) {
    let r = reference::downsample(prev);
    let mag = reference::float_magnitude(prev);
    let gamma = reference::gamma_f32(m);
    let u = 2f64.powi(-24);
    let vals = level_field(&r);
    let eps: Vec<f64> = mag
        .iter()
        .zip(&vals.data)
        .map(|(a, v)| gamma * a + u * v.abs() + 2f64.powi(-120))
        .collect();
    let field = |sign: f64| {
        Field::new(
            vals.width,
            vals.height,
            vals.channels,
            vals.data
                .iter()
                .zip(&eps)
                .map(|(v, e)| v + sign * e)
                .collect(),
        )
    };
    let (lo, hi) = (field(-1.0), field(1.0));
    (r, Tolerance::Bounds { lo, hi, why })
}

/// Checks every level after the base of `levels` (from `backend`) against the reference chain
/// `expected` under [`level_check`]'s tolerances.
pub fn check_chain(
    r: &mut CaseResult,
    backend: &str,
    levels: &[Level],
    expected: &[Level],
) -> Result<()> {
    ensure!(
        levels.len() == expected.len(),
        "{backend}: {} levels, reference {}",
        levels.len(),
        expected.len()
    );
    for k in 1..levels.len() {
        let (want, tol) = level_check(&levels[k - 1], &expected[k]);
        let s = levels[k].size;
        let what = if levels[k].format.is_unorm8() {
            format!(
                "level {k} {}x{}x{}: {backend} vs CPU reference chain (integer box: bit for bit)",
                s[0], s[1], s[2]
            )
        } else {
            format!(
                "level {k} {}x{}x{}: {backend} vs CPU reference step from the same level {}",
                s[0],
                s[1],
                s[2],
                k - 1
            )
        };
        r.check(&what, level_field(&levels[k]), level_field(&want), &tol)?;
    }
    Ok(())
}

/// Max and mean absolute difference in LSB (8-bit) or absolute units (float) of each level
/// after the base, against the reference's step from the same previous level.
pub fn difference_report(levels: &[Level]) -> Vec<(u32, f64, f64)> {
    (1..levels.len())
        .map(|k| {
            let r = reference::downsample(&levels[k - 1]);
            let (a, b) = (levels[k].channels(), r.channels());
            let d: Vec<f64> = a.iter().zip(&b).map(|(x, y)| (x - y).abs()).collect();
            let max = d.iter().copied().fold(0.0, f64::max);
            let mean = d.iter().sum::<f64>() / d.len().max(1) as f64;
            (k as u32, max, mean)
        })
        .collect()
}

/// The driver's chain: `vkCmdBlitImage` with a linear filter, level by level.
pub fn driver_chain(gpu: &Gpu, base: &Level, levels: u32) -> Result<(Vec<Level>, f64)> {
    let chain = gpu.blit_chain(vk_format(base.format), base.size, levels, &base.data)?;
    let ns = chain.run(gpu)?;
    let mut out = vec![base.clone()];
    for k in 1..levels {
        let s = crate::params::mip::level_size(base.size, k);
        out.push(Level::new(s, base.format, chain.read(gpu, k)?)?);
    }
    Ok((out, ns))
}

/// The driver's float blit on a power-of-two step: the GLSL bound of [`level_check`] with the
/// rounding count doubled, since the driver's evaluation order (nested lerps `a + t (b - a)`)
/// is its own: each lerp is one product and two sums where the dot product has one of each.
fn driver_float_tolerance(prev: &Level) -> (Level, Tolerance) {
    let m = 2 * reference::f32_roundings(prev.size);
    float_step_bounds(
        prev,
        m,
        format!("the driver's f32 filter: gamma_{m} * sum|w v| + u|r| + 2^-120"),
    )
}

/// Smallest and largest stored value of a level.
fn value_span(l: &Level) -> (f64, f64) {
    let c = l.channels();
    let lo = c.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = c.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    (lo, hi.max(lo))
}

fn is_pot(size: [u32; 3]) -> bool {
    size.iter().all(|n| n.is_power_of_two())
}

/// A random base level (seeded by its size).
pub fn random_base(size: [u32; 3], format: Format) -> Result<Level> {
    let seed = 0x3A1F ^ (size[0] as u64) << 20 ^ (size[1] as u64) << 8 ^ size[2] as u64;
    Ok(if size[2] == 1 && format != Format::R8 {
        Level::from_texture(&Texture2D::random(size[0], size[1], format, seed)?)
    } else {
        Level::from_volume(&Volume::random(size, format, seed)?)
    })
}

/// Checks the driver's chain `got` (level 0 is the base): on power-of-two extents each level
/// within 1 LSB (8-bit) or the driver's f32 bound of the reference's step from the driver's own
/// previous level; on other extents the difference as notes and only a sanity bound.
pub fn check_driver(r: &mut CaseResult, got: &[Level]) -> Result<()> {
    if is_pot(got[0].size) {
        // A power-of-two step is the 2x2(x2) box: the blit's linear filter samples exactly
        // between texel centres, each level checked against the reference's step from the
        // driver's own previous level.
        for k in 1..got.len() {
            let (want, tol) = if got[0].format.is_8bit() {
                (
                    reference::downsample(&got[k - 1]),
                    one_lsb(
                        "a power-of-two blit is the 2x2 box; the driver rounds its own way (1 LSB)",
                    ),
                )
            } else {
                driver_float_tolerance(&got[k - 1])
            };
            let s = got[k].size;
            r.check(
                &format!(
                    "level {k} {}x{}x{}: vkCmdBlitImage vs CPU reference step from the same level",
                    s[0], s[1], s[2]
                ),
                level_field(&got[k]),
                level_field(&want),
                &tol,
            )?;
        }
    } else {
        let unit = if got[0].format.is_8bit() { " LSB" } else { "" };
        for (k, max, mean) in difference_report(got) {
            r.note(format!(
                "level {k}: vkCmdBlitImage vs the exact box from the same level: max {max:.3e}{unit}, \
                 mean {mean:.3e}{unit} (a different filter on odd extents: no verdict)"
            ));
        }
        // Only a sanity check: every value inside the range the inputs span.
        let (lo, hi) = value_span(&got[0]);
        for k in 1..got.len() {
            r.check(
                &format!("level {k}: vkCmdBlitImage vs CPU reference step (odd extents: a sanity bound, not a verdict on the filter)"),
                level_field(&got[k]),
                level_field(&reference::downsample(&got[k - 1])),
                &Tolerance::Abs {
                    eps: hi - lo,
                    why: "two weighted averages of the same inputs differ by at most their span".into(),
                },
            )?;
        }
    }
    Ok(())
}

/// The GLSL chain of `levels` levels of `base` checked against the reference chain (the mip
/// cases' run); a 1-level chain, with nothing to downsample, checks the base's round trip.
pub fn run_glsl(gpu: &Gpu, base: &Level, levels: u32) -> Result<CaseResult> {
    let expected = reference::chain(base, levels);
    let (got, _) = op::generate(gpu, base, levels)?;
    let mut r = CaseResult::new();
    check_chain(&mut r, "GPU mip.comp", &got, &expected)?;
    if levels == 1 {
        r.note("a 1-level chain: nothing to downsample, the base level round-trips");
        r.check(
            "level 0: GPU round trip",
            level_field(&got[0]),
            level_field(base),
            &Tolerance::Exact,
        )?;
    }
    Ok(r)
}

/// The driver's chain of `levels` levels of `base` under [`check_driver`].
pub fn run_driver(gpu: &Gpu, base: &Level, levels: u32) -> Result<CaseResult> {
    let (got, _) = driver_chain(gpu, base, levels)?;
    let mut r = CaseResult::new();
    check_driver(&mut r, &got)?;
    Ok(r)
}

/// The reference's step from each level of `levels` but the last (level 0 as it is): what
/// each level after the base is held to, as one chain to show beside the GPU's.
pub fn reference_steps(levels: &[Level]) -> Vec<Level> {
    let mut out = vec![levels[0].clone()];
    out.extend(levels.windows(2).map(|w| reference::downsample(&w[0])));
    out
}
