//! `texmap sample` and `texmap volume` across mip levels: `--mipmap nearest|linear`, a points
//! file with a LOD or gradients per point, or `--anisotropy`. One run loop
//! (`run_levels`) serves both image types. The chain is the box chain of `texmap mip`
//! ([`crate::reference::lod::chain`]), computed once and given to every backend, so the
//! comparison is of the sampling alone (the chain has its own checks).

use anyhow::{ensure, Context, Result};

use super::sampling::JobOutput;
use super::{CliCtx, Outcome, SamplerBackend as B};
use crate::compare::{compare, Field, Tolerance};
use crate::gpu::ops::sample::{self as op, Backend, Coords, Lod};
use crate::pair::lod::{samples, DriverBound};
use crate::params::lod::{LodParams, Mipmap, SOURCE_EXPLICIT, SOURCE_GRADIENTS};
use crate::params::mip::full_levels;
use crate::params::sampler::SamplerParams;
use crate::reference::lod::{Freedom, LodInput, LodReference};
use crate::reference::sampler::{Coord, Precision, TexelSource};
use crate::texture::{write_png, Format};

/// The LOD flags of `texmap sample`.
#[derive(Debug, clap::Args)]
pub struct LodArgs {
    /// Mip filter: none (the base level only, the default), nearest or linear. The other LOD
    /// flags but --anisotropy need nearest or linear (with none they are refused by name).
    #[arg(long, default_value = "none")]
    pub mipmap: String,
    /// Levels of the chain (default: the full chain, down to 1x1); needs --mipmap nearest or
    /// linear.
    #[arg(long)]
    pub levels: Option<u32>,
    /// LOD bias, added to lambda (finite, at most 16 in magnitude; default 0); needs --mipmap
    /// nearest or linear.
    #[arg(long, allow_hyphen_values = true)]
    pub lod_bias: Option<f32>,
    /// Lowest LOD (minLod; default 0); needs --mipmap nearest or linear.
    #[arg(long, allow_hyphen_values = true)]
    pub min_lod: Option<f32>,
    /// Highest LOD (maxLod; default: the chain's last level); needs --mipmap nearest or linear.
    #[arg(long, allow_hyphen_values = true)]
    pub max_lod: Option<f32>,
    /// delta in N fraction bits, rounded to nearest (mipmapPrecisionBits, lavapipe's is 4;
    /// default 0: unquantised); needs --mipmap nearest or linear.
    #[arg(long)]
    pub mip_bits: Option<u32>,
    /// Maximum anisotropy N (1..16): up to N probes along the footprint's major axis, as many
    /// as its ratio of axes rounded up (with --mipmap none, on the base level).
    #[arg(long, default_value_t = 1)]
    pub anisotropy: u32,
}

impl LodArgs {
    /// Whether any flag asks for sampling across levels.
    pub fn wanted(&self) -> bool {
        // Any LOD flag given (a NaN bias included: refused, not ignored).
        self.mipmap != "none" || self.anisotropy != 1 || !self.level_flags().is_empty()
    }

    /// The flags given that act on the choice of level, as written (`--lod-bias 1`): with
    /// `--mipmap none` they would change nothing.
    fn level_flags(&self) -> Vec<String> {
        let mut v = Vec::new();
        if let Some(n) = self.levels {
            v.push(format!("--levels {n}"));
        }
        for (name, x) in [
            ("--lod-bias", self.lod_bias),
            ("--min-lod", self.min_lod),
            ("--max-lod", self.max_lod),
        ] {
            if let Some(x) = x {
                v.push(format!("{name} {x}"));
            }
        }
        if let Some(n) = self.mip_bits {
            v.push(format!("--mip-bits {n}"));
        }
        v
    }

    /// The description for a `size` base level of `dims` axes (2D: depth 1) and LOD
    /// `source`, checked (usage errors).
    pub fn params(&self, size: [u32; 3], dims: usize, source: u32) -> Result<LodParams> {
        let mipmap: Mipmap = self.mipmap.parse().context("--mipmap")?;
        let full = full_levels(size);
        let levels = self.levels.unwrap_or(full);
        ensure!(levels >= 1, "--levels 0: at least 1 level");
        let extent: Vec<String> = size[..dims].iter().map(|n| n.to_string()).collect();
        ensure!(
            levels <= full,
            "--levels {levels}: a {} {} has at most {full} levels",
            extent.join("x"),
            if dims == 3 { "volume" } else { "texture" }
        );
        ensure!(
            (1..=crate::params::lod::MAX_ANISOTROPY).contains(&self.anisotropy),
            "--anisotropy {}: expected 1 to {}",
            self.anisotropy,
            crate::params::lod::MAX_ANISOTROPY
        );
        for (name, v) in [
            ("--lod-bias", self.lod_bias),
            ("--min-lod", self.min_lod),
            ("--max-lod", self.max_lod),
        ] {
            if let Some(v) = v {
                ensure!(v.is_finite(), "{name} {v}: must be finite");
            }
        }
        let mut p = LodParams::new(mipmap, levels, source).with_anisotropy(self.anisotropy);
        p.bias = self.lod_bias.unwrap_or(0.0);
        p.min_lod = self.min_lod.unwrap_or(0.0);
        p.max_lod = self.max_lod.unwrap_or((levels - 1) as f32);
        p.mip_bits = self.mip_bits.unwrap_or(0);
        p.validate()?;
        // Checked after the values, so a bad value is named as such first.
        let ignored = self.level_flags();
        ensure!(
            mipmap != Mipmap::None || ignored.is_empty(),
            "{}: {} nothing with --mipmap none (the default: the base level only); give \
             --mipmap nearest or linear",
            ignored.join(", "),
            if ignored.len() == 1 {
                "changes"
            } else {
                "change"
            }
        );
        Ok(p)
    }
}

/// A points file: coordinates (2D: w = 0), the LOD input per point and its source.
pub type LodPointsFile = (Vec<[f32; 3]>, Vec<LodInput>, u32);

/// Reads a points file of an image of `dims` axes: per line `u v` (`u v w`), `u v lod`
/// (`u v w lod`) or `u v dudx dvdx dudy dvdy` (`u v w dudx dvdx dwdx dudy dvdy dwdy`); the
/// first line decides, every line must have as many (a line that has not is named). Without
/// a LOD column the LOD is 0 (the base level).
pub fn read_lod_points(path: &std::path::Path, dims: usize) -> Result<LodPointsFile> {
    let (plain, lod, grad) = if dims == 3 { (3, 4, 9) } else { (2, 3, 6) };
    let rows = crate::points::read_points_any(path, &[plain, lod, grad])?;
    ensure!(!rows.is_empty(), "{}: no points", path.display());
    let cols = rows[0].len();
    let f = |r: &[f64]| -> Vec<f32> { r.iter().map(|&c| c as f32).collect() };
    let uvw = rows
        .iter()
        .map(|r| {
            [
                r[0] as f32,
                r[1] as f32,
                if dims == 3 { r[2] as f32 } else { 0.0 },
            ]
        })
        .collect();
    let ins = rows.iter().map(|r| {
        let t = f(&r[dims..]);
        match (dims, t.len()) {
            (_, 0) => LodInput::Lod(0.0),
            (_, 1) => LodInput::Lod(t[0]),
            (2, _) => LodInput::Grad([t[0], t[1], t[2], t[3]]),
            _ => LodInput::Grad3([t[0], t[1], t[2], t[3], t[4], t[5]]),
        }
    });
    let source = if cols == grad {
        SOURCE_GRADIENTS
    } else {
        SOURCE_EXPLICIT
    };
    Ok((uvw, ins.collect(), source))
}

/// A points file's LOD or gradients per point choose a level: with `--mipmap none` and no
/// anisotropy (which probes along the gradients) they would change nothing.
pub(super) fn check_point_lods(file: &std::path::Path, lod: &LodParams) -> Result<()> {
    ensure!(
        lod.mipmap != Mipmap::None as u32 || lod.anisotropy > 1,
        "{}: a LOD or gradients per point change nothing with --mipmap none (the default: the \
         base level only); give --mipmap nearest or linear, or coordinates alone for the base \
         level",
        file.display()
    );
    Ok(())
}

fn field(rows: &[[f64; 4]], w: u32, h: u32) -> Field {
    Field::new(w, h, 4, rows.iter().flatten().copied().collect())
}

/// One run across levels of `texmap sample` or `texmap volume`: the chain (of 2D textures or
/// volumes), the sampler and LOD description, the coordinates and LOD inputs, the output.
pub(super) struct LevelsJob<'a, T, C> {
    /// The chain, level 0 first.
    pub levels: &'a [T],
    /// The sampler description.
    pub params: &'a SamplerParams,
    /// The LOD description and the GPU's per-sample input.
    pub lod: Lod<'a>,
    /// The coordinates as the GPU backends take them.
    pub coords: Coords<'a>,
    /// Every sample's coordinate.
    pub points: &'a [C],
    /// Every sample's LOD input, as the reference takes it.
    pub inputs: &'a [LodInput],
    /// Where the first backend's values go.
    pub out: JobOutput<'a>,
    /// Print the verdict per backend.
    pub compare: bool,
}

/// Runs `job` on `backends`: the output is the first backend's; with `--compare`, each GPU
/// backend against the CPU bounds (the GLSL's log2 freedom; the spec's for the driver).
pub(super) fn run_levels<T: TexelSource, C: Coord>(
    job: &LevelsJob<T, C>,
    backends: &[B],
    ctx: &CliCtx,
) -> Result<Outcome> {
    let (params, lod, pts) = (job.params, job.lod.params, job.points);
    let (dims, format) = (job.levels[0].dims(), job.levels[0].format());
    let reference = LodReference::new(job.levels, params, &lod)?;
    let needs_gpu = backends.iter().any(|b| *b != B::Cpu);
    let gpu = if needs_gpu { Some(ctx.gpu()?) } else { None };
    let gt = match &gpu {
        Some(g) => Some(op::upload_chain(
            g,
            job.levels,
            backends.contains(&B::Driver),
        )?),
        None => None,
    };
    let prec = crate::pair::sample::glsl_precision(params, dims);
    let (runs, skipped) = run_backends(
        job,
        backends,
        &reference,
        gpu.as_ref().zip(gt.as_ref()),
        &prec,
    )?;
    let (name0, main) = runs.first().context("no backend ran")?;
    log::debug!("output from {name0}");
    let (w, h) = match job.out {
        JobOutput::Points(path) => {
            super::sampling::write_point_values(path, job.compare, main)?;
            (pts.len() as u32, 1)
        }
        JobOutput::Image {
            width,
            height,
            path,
        } => {
            if let Some(out) = path {
                write_png(out, width, height, main, format == Format::Rgba8Srgb)?;
            }
            (width, height)
        }
    };
    let outcome = if job.compare {
        let run = Verdicts {
            reference: &reference,
            prec: &prec,
            gpu: gpu.as_ref(),
            shape: (w, h),
        };
        run.print(job, &runs, &skipped)?
    } else {
        Outcome::Success
    };
    if let Some(g) = &gpu {
        ctx.check_validation(g)?;
    }
    Ok(outcome)
}

/// What `--compare` holds a run's backends to: the reference, its per-level precision, the
/// device (for the driver's bounds) and the output's shape.
struct Verdicts<'r, 'a, T: TexelSource> {
    reference: &'r LodReference<'a, T>,
    prec: &'r Precision,
    gpu: Option<&'r crate::gpu::Gpu>,
    shape: (u32, u32),
}

impl<T: TexelSource> Verdicts<'_, '_, T> {
    /// Prints the skipped backends, each GPU backend's verdict against the CPU bounds, and for
    /// gradients the box-integral report.
    fn print<C: Coord>(
        &self,
        job: &LevelsJob<T, C>,
        runs: &[(&'static str, Vec<[f32; 4]>)],
        skipped: &[String],
    ) -> Result<Outcome> {
        let (params, lod, pts, ins) = (job.params, job.lod.params, job.points, job.inputs);
        let (dims, format) = (job.levels[0].dims(), job.levels[0].format());
        let (reference, prec, (w, h)) = (self.reference, self.prec, self.shape);
        let mut outcome = Outcome::Success;
        for s in skipped {
            outln!("skipped: {s}")?;
        }
        let glsl_samples = samples(reference, pts, ins, Freedom::Glsl, prec);
        let value: Vec<[f64; 4]> = glsl_samples
            .iter()
            .map(|s| s.value.map(|c| c as f64))
            .collect();
        let g = self.gpu;
        for (name, v) in runs {
            let got: Vec<[f64; 4]> = v.iter().map(|s| s.map(|c| c as f64)).collect();
            let (lo, hi, why): (Vec<_>, Vec<_>, String) = match *name {
                "gpu" => (
                    glsl_samples.iter().map(|s| s.lo).collect(),
                    glsl_samples.iter().map(|s| s.hi).collect(),
                    "the GLSL's lambda within its log2 error; each level's bounds".into(),
                ),
                "driver" => match driver_bounds(
                    g.unwrap(),
                    reference,
                    params,
                    &lod,
                    (format, dims),
                    pts,
                    ins,
                    v,
                )? {
                    Some(b) => b,
                    None => continue,
                },
                _ => continue,
            };
            let c = compare(
                &format!("{name} inside CPU bounds (LOD)"),
                &field(&got, w, h),
                &field(&value, w, h),
                &Tolerance::Bounds {
                    lo: field(&lo, w, h),
                    hi: field(&hi, w, h),
                    why,
                },
            )?;
            outln!("{c}")?;
            if !c.passed {
                outcome = Outcome::Failure;
            }
        }
        if lod.source == SOURCE_GRADIENTS {
            box_report(reference, job.levels, params, &lod, pts, ins, runs)?;
        }
        Ok(outcome)
    }
}

/// The bounds the driver's samples `v` are held to (the spec's freedom in `rho`, `lambda` and
/// `delta`, the device's [`crate::compare::DriverPolicy`], each level's driver bounds) and why; samples whose
/// LOD input or coordinate is NaN are reported, not judged. `None`: no verdict (anisotropic
/// filtering, the implementation's own).
#[allow(clippy::too_many_arguments, clippy::type_complexity)]
fn driver_bounds<T: TexelSource, C: Coord>(
    g: &crate::gpu::Gpu,
    reference: &LodReference<T>,
    params: &SamplerParams,
    lod: &LodParams,
    (format, dims): (Format, usize),
    pts: &[C],
    ins: &[LodInput],
    v: &[[f32; 4]],
) -> Result<Option<(Vec<[f64; 4]>, Vec<[f64; 4]>, String)>> {
    let bound = DriverBound::new(g.info(), params, format, dims, lod);
    // A NaN LOD or gradient is undefined for a VkSampler: those samples are
    // reported, not judged (their bounds are the driver's own value).
    let mut s = bound.samples(reference, pts, ins);
    let mut unjudged = 0;
    for (((s, p), i), got) in s.iter_mut().zip(pts).zip(ins).zip(v) {
        if i.is_nan() || !p.uvw().iter().all(|c| c.is_finite()) {
            unjudged += 1;
            s.lo = got.map(|c| c as f64);
            s.hi = s.lo;
        }
    }
    if unjudged > 0 {
        outln!(
            "driver: {unjudged} samples with a NaN LOD, gradient or coordinate \
             (undefined for a VkSampler) are not judged"
        )?;
    }
    if lod.anisotropy > 1 {
        outln!(
            "driver: anisotropic filtering is the implementation's own \
             (the spec leaves its probes open): no verdict, see the box \
             integral figures"
        )?;
        return Ok(None);
    }
    Ok(Some((
        s.iter().map(|s| s.lo).collect(),
        s.iter().map(|s| s.hi).collect(),
        format!(
            "the spec's freedom in rho, lambda and delta; per level: {}",
            bound.why
        ),
    )))
}

/// Each backend's values of `job`, in order, and the reasons of the backends skipped (the
/// driver without a mode, under `--compare`).
#[allow(clippy::type_complexity)]
fn run_backends<T: TexelSource, C: Coord>(
    job: &LevelsJob<T, C>,
    backends: &[B],
    reference: &LodReference<T>,
    gpu: Option<(&crate::gpu::Gpu, &op::GpuImage)>,
    prec: &Precision,
) -> Result<(Vec<(&'static str, Vec<[f32; 4]>)>, Vec<String>)> {
    let (params, pts, ins) = (job.params, job.points, job.inputs);
    let (run, coords) = (&job.lod, job.coords);
    let mut runs: Vec<(&'static str, Vec<[f32; 4]>)> = Vec::new();
    let mut skipped = Vec::new();
    for &b in backends {
        match b {
            B::Cpu => runs.push((
                "cpu",
                pts.iter()
                    .zip(ins)
                    .map(|(p, i)| reference.sample(*p, *i, Freedom::Glsl, prec).value)
                    .collect(),
            )),
            B::Gpu | B::Driver => {
                let (g, gt) = gpu.expect("a GPU for the GPU backends");
                let backend = if b == B::Gpu {
                    Backend::Glsl
                } else {
                    Backend::Driver
                };
                match op::sample_lod(g, gt, params, run, coords, backend) {
                    Ok((v, ms)) => {
                        log::info!("{} (LOD): {ms:.3} ms GPU time", b.name());
                        runs.push((b.name(), v));
                    }
                    Err(e @ crate::gpu::ops::OpError::DriverUnsupported { .. }) if job.compare => {
                        skipped.push(e.to_string())
                    }
                    Err(e) => return Err(super::op_error(e)),
                }
            }
        }
    }
    Ok((runs, skipped))
}

/// Prints each backend's RMS distance to the exact box integral of the footprint, and the
/// CPU reference's at anisotropy 1 (trilinear) and at the run's, so a report shows how much
/// closer anisotropic filtering gets.
fn box_report<T: TexelSource, C: Coord>(
    reference: &LodReference<T>,
    levels: &[T],
    params: &SamplerParams,
    lod: &LodParams,
    pts: &[C],
    ins: &[LodInput],
    runs: &[(&'static str, Vec<[f32; 4]>)],
) -> Result<()> {
    // At most 4096 samples: the box integral supersamples every footprint.
    let step = (pts.len() / 4096).max(1);
    let idx: Vec<usize> = (0..pts.len()).step_by(step).collect();
    let boxes: Vec<[f64; 4]> = idx
        .iter()
        .map(|&i| match ins[i].gradients() {
            Some(g) => reference.box_integral(pts[i], g),
            None => [0.0; 4],
        })
        .collect();
    let rms = |v: &dyn Fn(usize) -> [f64; 4]| -> f64 {
        let mut s = 0.0;
        for (k, &i) in idx.iter().enumerate() {
            let a = v(i);
            for c in 0..3 {
                s += (a[c] - boxes[k][c]).powi(2);
            }
        }
        (s / (3 * idx.len()) as f64).sqrt()
    };
    let prec = crate::pair::sample::glsl_precision(params, 2);
    let tri = LodParams {
        anisotropy: 1,
        inv_aniso2: 1.0,
        ..*lod
    };
    let tri_ref = LodReference::new(levels, params, &tri)?;
    let t = rms(&|i| {
        tri_ref
            .sample(pts[i], ins[i], Freedom::Glsl, &prec)
            .value
            .map(|c| c as f64)
    });
    out!(
        "rms distance to the footprint's box integral ({} samples): cpu anisotropy 1: {t:.5}",
        idx.len()
    )?;
    if lod.anisotropy > 1 {
        let a = rms(&|i| {
            reference
                .sample(pts[i], ins[i], Freedom::Glsl, &prec)
                .value
                .map(|c| c as f64)
        });
        out!(", cpu anisotropy {}: {a:.5}", lod.anisotropy)?;
    }
    for (name, v) in runs {
        if *name != "cpu" {
            let r = rms(&|i| v[i].map(|c| c as f64));
            out!(", {name}: {r:.5}")?;
        }
    }
    outln!()?;
    Ok(())
}
