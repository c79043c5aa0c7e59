//! Sampling across mip levels: the GLSL sampler against the CPU reference's values and
//! bounds ([`crate::reference::lod`]), and the driver's `VkSampler` against the spec's bounds.
//!
//! The matrix is representative, not the cross product (each case JITs its own pipelines, and
//! CI has 2 cores): every mip mode with every LOD source once on RGBA8 bilinear with
//! fixed-point weights (the bit-exact integer path); each filter (nearest, bilinear, hermite,
//! bicubic) once; each wrap mode once, on the mode most sensitive to it (mip linear, where
//! two levels of different sizes wrap differently); each float format once; bias, clamps,
//! `mipmapPrecisionBits` quantisation and anisotropy (2, 4, 16; volumes 4, 16) on the
//! gradient source.
//! Textures are NPOT (37x23: odd extents at every level down to 1x1) and POT (64x64).
//!
//! Points: random coordinates and LODs over and beyond the chain, plus LODs exactly at
//! levels (integers), at mip-nearest's rounding boundaries (half-integers), at the
//! quantisation grid's ties (`k/2^b + 2^-(b+1)`), coordinates exactly on texel edges and
//! centres of the levels selected, and gradients exactly `2^k` texels per pixel (lambda an
//! integer), magnified (`lambda < 0`), anisotropic at 1:1..32:1 in both orientations, and
//! zero.

use anyhow::Result;

use super::sampler::{display_range, SampleRows};
use super::{Case, CaseResult};
use crate::gpu::ops::sample::{self as op, Backend, Coords, Lod, LodPoints};
use crate::gpu::{DeviceInfo, Gpu};
use crate::pair::lod::LodColumns;
use crate::pair::lod::{samples, DriverBound};
use crate::params::lod::{LodParams, Mipmap, SOURCE_EXPLICIT, SOURCE_GRADIENTS};
use crate::params::mip::full_levels;
use crate::params::sampler::{Convention, Filter, Origin, SamplerParams, Wrap};
use crate::reference::lod::{chain, volume_chain, Freedom, LodInput, LodReference};
use crate::reference::sampler::{Coord, Sample, TexelSource};
use crate::texture::{Format, Rng, Texture2D, Volume};

/// A uniform integer below `n` (n >= 1).
fn below(rng: &mut Rng, n: u64) -> u64 {
    rng.next_u64() % n.max(1)
}

/// One LOD case's description.
#[derive(Clone, Copy, Debug)]
pub struct LodCase {
    /// 2 (a 2D texture) or 3 (a volume).
    pub dims: usize,
    /// Texture size (2D: depth 1).
    pub size: [u32; 3],
    /// Texel format.
    pub format: Format,
    /// Sampler (filter, wraps, sub-texel bits).
    pub sampler: SamplerParams,
    /// LOD description (`levels` is set from the size).
    pub lod: LodParams,
}

impl LodCase {
    /// The case's registry name.
    pub fn name(&self) -> String {
        let size: Vec<String> = self.size[..self.dims]
            .iter()
            .map(|n| n.to_string())
            .collect();
        format!(
            "lod/{}/{}/{}/{}",
            size.join("x"),
            self.format.name(),
            self.sampler.label(self.dims),
            self.lod.label()
        )
    }
}

/// Points (2D: w = 0) and LOD inputs of a case (see the module docs).
pub fn case_points(c: &LodCase, seed: u64) -> (Vec<[f32; 3]>, Vec<LodInput>) {
    let mut rng = Rng::new(seed);
    let levels = c.lod.levels as f64;
    let [w, h, d] = c.size.map(|n| n as f64);
    let vol = c.dims == 3;
    let mut pts = Vec::new();
    let mut ins = Vec::new();
    let uv = |rng: &mut Rng, k: i32| -> [f32; 3] {
        // Random, or exactly on a texel edge / centre of level k (when k >= 0).
        let n = |e: f64| (e / 2f64.powi(k.max(0))).floor().max(1.0);
        let (lw, lh, ld) = (n(w), n(h), n(d));
        let kind = below(rng, 3);
        let axis = |rng: &mut Rng, l: f64| -> f32 {
            match kind {
                0 => rng.range(-1.5, 2.5) as f32,
                1 => ((below(rng, l as u64 * 3) as f64 - l) / l) as f32,
                _ => ((below(rng, l as u64) as f64 + 0.5) / l) as f32,
            }
        };
        let (u, v) = (axis(rng, lw), axis(rng, lh));
        [u, v, if vol { axis(rng, ld) } else { 0.0 }]
    };
    if c.lod.source == SOURCE_EXPLICIT {
        let bits = c.lod.mip_bits.max(4);
        let q = (1u32 << bits) as f64;
        for i in 0..768 {
            let k = below(&mut rng, c.lod.levels as u64 + 1) as i32;
            let lod = match i % 6 {
                0 => rng.range(-1.0, levels + 1.0),
                1 => k as f64,
                2 => k as f64 + 0.5,
                3 => k as f64 + (below(&mut rng, q as u64) as f64 + 0.5) / q,
                4 => k as f64 + below(&mut rng, q as u64) as f64 / q,
                _ => rng.range(0.0, levels),
            } - c.lod.bias as f64;
            pts.push(uv(&mut rng, k));
            ins.push(LodInput::Lod(lod as f32));
        }
    } else {
        for i in 0..768 {
            let k = below(&mut rng, c.lod.levels as u64 + 1) as i32;
            // Texels per pixel along the major axis: 2^k exactly, or random, or magnified.
            let t = match i % 4 {
                0 => 2f64.powi(k),
                1 => 2f64.powf(rng.range(-2.0, levels + 0.5)),
                2 => rng.range(0.0, 0.9),
                _ => 2f64.powf(rng.range(0.0, levels)),
            };
            let ratio = match i % 5 {
                0 => 1.0,
                1 => 2.0,
                2 => rng.range(1.0, 6.0),
                3 => 1.0 / rng.range(1.0, 32.0),
                _ => 16.0 * rng.range(1.0, 2.0),
            };
            let angle = if i % 3 == 0 {
                0.0
            } else {
                rng.range(0.0, std::f64::consts::TAU)
            };
            let (s, co) = angle.sin_cos();
            let (ma, mi) = (t, t / ratio);
            // Pixel x along the angle, pixel y across it, in texels; then normalised. A
            // volume tilts that plane out of z = 0 by a second angle (0 a third of the time:
            // lambda exactly log2 of 2^k).
            let tilt = if vol && i % 3 != 0 {
                rng.range(-1.5, 1.5)
            } else {
                0.0
            };
            let (ts, tc) = f64::sin_cos(tilt);
            let gx = [ma * co * tc / w, ma * s * tc / h, ma * ts / d];
            let gy = [-mi * s / w, mi * co / h, 0.0];
            let f = |v: f64| if i == 7 { 0.0 } else { v as f32 };
            pts.push(uv(&mut rng, k));
            ins.push(if vol {
                LodInput::Grad3([gx[0], gx[1], gx[2], gy[0], gy[1], gy[2]].map(f))
            } else {
                LodInput::Grad([gx[0], gx[1], gy[0], gy[1]].map(f))
            });
        }
    }
    (pts, ins)
}

/// Runs one case on `backend` (the registry uses the specialised GLSL sampler), with the
/// driver as a third opinion where it has the modes.
pub fn run_case(gpu: &Gpu, c: &LodCase, backend: Backend, driver: bool) -> Result<CaseResult> {
    let (pts, ins) = case_points(
        c,
        0x5EED + c.lod.mipmap as u64 * 7 + c.lod.anisotropy as u64,
    );
    let columns = LodColumns::new(&ins);
    let lp = columns.points(c.lod.source, c.dims);
    if c.dims == 3 {
        let base = Volume::random(c.size, c.format, 0x30D + c.size[0] as u64)?;
        let levels = volume_chain(&base, c.lod.levels)?;
        return run_levels(gpu, c, backend, driver, &levels, &pts, &ins, lp);
    }
    let base = Texture2D::random(c.size[0], c.size[1], c.format, 0x10D + c.size[0] as u64)?;
    let levels = chain(&base, c.lod.levels)?;
    let pts2: Vec<[f32; 2]> = pts.iter().map(|p| [p[0], p[1]]).collect();
    run_levels(gpu, c, backend, driver, &levels, &pts2, &ins, lp)
}

/// [`run_case`] on a chain of either image type, its points and LOD inputs.
#[allow(clippy::too_many_arguments)]
fn run_levels<T: TexelSource, C: Coord>(
    gpu: &Gpu,
    c: &LodCase,
    backend: Backend,
    driver: bool,
    levels: &[T],
    pts: &[C],
    ins: &[LodInput],
    lp: LodPoints,
) -> Result<CaseResult>
where
    for<'a> &'a [C]: Into<Coords<'a>>,
{
    let mut r = CaseResult::new();
    let lod = Lod {
        params: c.lod,
        points: lp,
    };
    let run_driver = driver
        && op::driver_unsupported(&c.sampler, c.dims, gpu.info()).is_none()
        && c.sampler.subtexel_bits == 0
        && c.lod.anisotropy == 1;
    let gt = op::upload_chain(gpu, levels, run_driver)?;
    let (values, _) = op::sample_lod(gpu, &gt, &c.sampler, &lod, pts, backend)?;
    let reference = LodReference::new(levels, &c.sampler, &c.lod)?;
    check_glsl(&mut r, c, &reference, pts, ins, &values)?;
    if run_driver {
        let (dv, _) = op::sample_lod(gpu, &gt, &c.sampler, &lod, pts, Backend::Driver)?;
        check_driver(&mut r, c, gpu.info(), &reference, pts, ins, &dv)?;
    } else if driver {
        r.note("driver: not compared (mode the oracle lacks, fixed-point weights, or anisotropy: the spec leaves the probes to the implementation)");
    }
    Ok(r)
}

/// The GLSL sampler's `values` inside the reference's bounds (its own `log2` freedom) and, on
/// the integer path, bit for bit one of each sample's candidate selections.
fn check_glsl<T: TexelSource, C: Coord>(
    r: &mut CaseResult,
    c: &LodCase,
    reference: &LodReference<T>,
    pts: &[C],
    ins: &[LodInput],
    values: &[[f32; 4]],
) -> Result<()> {
    let prec = crate::pair::sample::glsl_precision(&c.sampler, c.dims);
    let mut rows = SampleRows::default();
    let mut exact_rows = SampleRows::default();
    let mut ambiguous = 0usize;
    for (s, v) in samples(reference, pts, ins, Freedom::Glsl, &prec)
        .iter()
        .zip(values)
    {
        rows.push(*v, &as_sample(s.value, s));
        if s.candidates.len() > 1 {
            ambiguous += 1;
        }
        // The candidate the GPU value equals, if any (else the exact lambda's: a failure).
        let pick = s
            .candidates
            .iter()
            .find(|c| **c == *v)
            .copied()
            .unwrap_or(s.value);
        if !s.candidates.is_empty() {
            exact_rows.push(*v, &as_sample(pick, s));
        }
    }
    let range = display_range(c.format);
    rows.check_bounds(
        r,
        "GLSL inside CPU bounds (LOD)",
        range,
        "the level(s) the GLSL's lambda selects within its log2 error (3 ulp of lambda, \
         2^-14 levels), each level's own bounds (f32 coordinates, the sampler's weights, f32 \
         filtering), combined with delta at both ends, plus f32 slack of the level and probe \
         combination"
            .into(),
    )?;
    if reference.is_integer_path() {
        r.note(format!(
            "{ambiguous} of {} samples have a lambda within the GLSL's log2 error of a \
             selection boundary: any of their candidate selections is accepted bit for bit",
            pts.len()
        ));
        exact_rows.check_values(r, "GLSL (LOD)", range, true, c.sampler.filter()?, c.dims)?;
    }
    Ok(())
}

/// The driver's `values` inside the reference's bounds under the spec's freedom and the
/// device's policy ([`DriverBound`]).
fn check_driver<T: TexelSource, C: Coord>(
    r: &mut CaseResult,
    c: &LodCase,
    info: &DeviceInfo,
    reference: &LodReference<T>,
    pts: &[C],
    ins: &[LodInput],
    values: &[[f32; 4]],
) -> Result<()> {
    let bound = DriverBound::new(info, &c.sampler, c.format, c.dims, &c.lod);
    let mut drows = SampleRows::default();
    for (s, v) in bound.samples(reference, pts, ins).iter().zip(values) {
        drows.push(*v, &as_sample(s.value, s));
    }
    let vk = if c.dims == 3 {
        "driver 3D VkSampler"
    } else {
        "driver VkSampler"
    };
    let (policy, mip_bits) = (&bound.policy, info.mipmap_precision_bits);
    drows.check_bounds(
        r,
        &format!("{vk} inside CPU bounds (LOD, the spec's freedom)"),
        display_range(c.format),
        format!(
            "rho anywhere in the spec's [max |m|, sqrt(2) sum |m|] per axis (gradients), \
             lambda within {} levels ({}'s policy: {}), delta within \
             2^-{mip_bits} (mipmapPrecisionBits), either nearest-level rounding; per level: \
             {}",
            policy.lambda_slack, policy.name, policy.lambda_why, bound.why
        ),
    )
}

fn as_sample(value: [f32; 4], s: &crate::reference::lod::LodSample) -> Sample {
    Sample {
        value: value.map(|c| c as f64),
        lo: s.lo,
        hi: s.hi,
        tap_max_abs: 1.0,
    }
}

/// The registry's matrix (see the module docs for how it is chosen).
pub fn matrix() -> Vec<LodCase> {
    let smp = |f: Filter, w: Wrap, bits: u32| {
        SamplerParams::new(f, [w; 3], Convention::Center, Origin::UpperLeft)
            .with_subtexel_bits(bits)
    };
    let mk = |size: (u32, u32), format, sampler, mipmap, source| {
        let levels = full_levels([size.0, size.1, 1]);
        LodCase {
            dims: 2,
            size: [size.0, size.1, 1],
            format,
            sampler,
            lod: LodParams::new(mipmap, levels, source),
        }
    };
    let npot = (37, 23);
    let pot = (64, 64);
    let fixed = smp(Filter::Linear, Wrap::Repeat, 8);
    let mut m = Vec::new();
    // With gradients, delta quantised to lavapipe's 4 bits pins the value (log2's freedom
    // only moves it across a quantisation boundary: both candidates are accepted).
    for mipmap in [Mipmap::None, Mipmap::Nearest, Mipmap::Linear] {
        for source in [SOURCE_EXPLICIT, SOURCE_GRADIENTS] {
            let mut c = mk(npot, Format::Rgba8, fixed, mipmap, source);
            c.lod.mip_bits = if source == SOURCE_GRADIENTS { 4 } else { 0 };
            m.push(c);
        }
    }
    // Float weights on unorm8 and float formats, with the driver as a third opinion.
    for (filter, wrap, format, size) in [
        (Filter::Linear, Wrap::Repeat, Format::Rgba8, pot),
        (Filter::Nearest, Wrap::ClampToEdge, Format::Rgba8, npot),
        (Filter::Linear, Wrap::MirroredRepeat, Format::Rgba32f, npot),
        (Filter::Linear, Wrap::ClampToBorder, Format::R32f, pot),
        (
            Filter::Linear,
            Wrap::MirrorClampToEdge,
            Format::Rgba8Srgb,
            npot,
        ),
        (Filter::Hermite, Wrap::Repeat, Format::Rgba32f, npot),
        (Filter::Bicubic, Wrap::ClampToEdge, Format::Rgba8, npot),
    ] {
        m.push(mk(
            size,
            format,
            smp(filter, wrap, 0),
            Mipmap::Linear,
            SOURCE_EXPLICIT,
        ));
        m.push(mk(
            size,
            format,
            smp(filter, wrap, 0),
            Mipmap::Linear,
            SOURCE_GRADIENTS,
        ));
    }
    // Bias, clamps, quantisation.
    let mut c = mk(npot, Format::Rgba8, fixed, Mipmap::Linear, SOURCE_GRADIENTS);
    c.lod.bias = 0.75;
    c.lod.min_lod = 0.5;
    c.lod.max_lod = 3.25;
    c.lod.mip_bits = 4;
    m.push(c);
    let mut c = mk(
        pot,
        Format::Rgba8,
        smp(Filter::Linear, Wrap::Repeat, 0),
        Mipmap::Nearest,
        SOURCE_EXPLICIT,
    );
    c.lod.bias = -1.5;
    c.lod.max_lod = 4.0;
    m.push(c);
    let mut c = mk(npot, Format::Rgba8, fixed, Mipmap::Linear, SOURCE_EXPLICIT);
    c.lod.mip_bits = 2;
    m.push(c);
    // Anisotropy.
    for (n, format, bits) in [
        (2, Format::Rgba8, 8),
        (4, Format::Rgba32f, 0),
        (16, Format::Rgba8, 8),
    ] {
        m.push(aniso_case(2, [pot.0, pot.1, 1], n, format, bits));
    }
    m.extend(volume_matrix());
    m
}

/// The volumes of the matrix: NPOT 5x4x3 and 13x6x5 (odd extents, levels that reach 1 on one
/// axis before the others) and POT 32x32x32; mip nearest and linear, explicit LOD and
/// gradients (the spec's 3D rho), on the bit-exact integer path (RGBA8, 8-bit weights) and
/// with float weights (the driver's 3D VkSampler as a third opinion); bias, clamps and
/// quantisation once; anisotropy 4 and 16.
fn volume_matrix() -> Vec<LodCase> {
    let smp = |f: Filter, w: Wrap, bits: u32| {
        SamplerParams::new(f, [w; 3], Convention::Center, Origin::UpperLeft)
            .with_subtexel_bits(bits)
    };
    let mk = |size: [u32; 3], format, sampler, mipmap, source| LodCase {
        dims: 3,
        size,
        format,
        sampler,
        lod: LodParams::new(mipmap, full_levels(size), source),
    };
    let fixed = smp(Filter::Linear, Wrap::Repeat, 8);
    let mut m = Vec::new();
    for mipmap in [Mipmap::Nearest, Mipmap::Linear] {
        for source in [SOURCE_EXPLICIT, SOURCE_GRADIENTS] {
            let mut c = mk([5, 4, 3], Format::Rgba8, fixed, mipmap, source);
            c.lod.mip_bits = if source == SOURCE_GRADIENTS { 4 } else { 0 };
            m.push(c);
        }
    }
    // Float weights (the driver's 3D VkSampler as a third opinion): size, format, filter,
    // wrap, mip filter, LOD source.
    use Filter::{Linear, Nearest};
    use Format::{R32f, Rgba32f, Rgba8};
    use Mipmap::{Linear as MipLinear, Nearest as MipNearest};
    #[rustfmt::skip]
    let float_weights = [
        ([13, 6, 5], R32f, Linear, Wrap::MirroredRepeat, MipLinear, SOURCE_EXPLICIT),
        ([13, 6, 5], R32f, Linear, Wrap::MirroredRepeat, MipLinear, SOURCE_GRADIENTS),
        ([32, 32, 32], Rgba8, Linear, Wrap::Repeat, MipNearest, SOURCE_EXPLICIT),
        ([32, 32, 32], Rgba32f, Linear, Wrap::ClampToEdge, MipLinear, SOURCE_GRADIENTS),
        ([13, 6, 5], Rgba8, Nearest, Wrap::ClampToBorder, MipLinear, SOURCE_EXPLICIT),
    ];
    for (size, format, filter, wrap, mipmap, source) in float_weights {
        m.push(mk(size, format, smp(filter, wrap, 0), mipmap, source));
    }
    let mut c = mk(
        [13, 6, 5],
        Format::Rgba8,
        fixed,
        Mipmap::Linear,
        SOURCE_GRADIENTS,
    );
    c.lod.bias = 0.75;
    c.lod.min_lod = 0.5;
    c.lod.max_lod = 2.25;
    c.lod.mip_bits = 4;
    m.push(c);
    // Anisotropy over the 3D footprint (the w terms in Px, Py and the major axis): NPOT on
    // the integer path, POT with float weights.
    for (size, n, format, bits) in [
        ([13, 6, 5], 4, Format::Rgba8, 8),
        ([32, 32, 32], 16, Format::Rgba32f, 0),
    ] {
        m.push(aniso_case(3, size, n, format, bits));
    }
    m
}

/// An anisotropy-`n` case of `dims` axes: mip linear from gradients, bilinear (trilinear in
/// 3D) with repeat wraps and `bits` sub-texel bits; fixed-point weights also quantise delta
/// to 4 bits (lavapipe's `mipmapPrecisionBits`).
fn aniso_case(dims: usize, size: [u32; 3], n: u32, format: Format, bits: u32) -> LodCase {
    let sampler = SamplerParams::new(
        Filter::Linear,
        [Wrap::Repeat; 3],
        Convention::Center,
        Origin::UpperLeft,
    )
    .with_subtexel_bits(bits);
    let mut lod =
        LodParams::new(Mipmap::Linear, full_levels(size), SOURCE_GRADIENTS).with_anisotropy(n);
    lod.mip_bits = if bits > 0 { 4 } else { 0 };
    LodCase {
        dims,
        size,
        format,
        sampler,
        lod,
    }
}

/// Every case of the LOD registry.
pub fn cases() -> Vec<Case> {
    matrix()
        .into_iter()
        .map(|c| Case::new(c.name(), move |gpu| run_case(gpu, &c, Backend::Glsl, true)))
        .collect()
}
