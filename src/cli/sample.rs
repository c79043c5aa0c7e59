//! `texmap sample`: sample a 2D texture with the GLSL sampler, the CPU reference or the
//! driver's `VkSampler`, over a transformed view (an image) or at a list of points.

use std::path::PathBuf;

use anyhow::{bail, ensure, Context, Result};

use super::lod::{check_point_lods, read_lod_points, LevelsJob};
use super::sampling::{
    check_view, lod_columns, read_points_f32, run_job, Job, JobOutput, RunArgs, SamplerArgs,
};
use super::{usage, CliCtx, Outcome, SamplerBackend as B};
use crate::gpu::ops::sample::{Coords, Lod, LodPoints};
use crate::pair::lod::LodColumns;
use crate::params::lod::SOURCE_GRADIENTS;
use crate::params::sample2d::GridTransform;
use crate::params::sampler::{Filter, Origin, SamplerParams};
use crate::reference::lod::{chain, LodInput};
use crate::reference::sample2d::grid_points;
use crate::texture::{parse_size2, Format, Texture2D};

/// Arguments of `texmap sample`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// An image file (PNG, JPEG) or `procedural:checker|uv-grid|texel-grid[:WxH]`.
    pub input: String,
    /// nearest, bilinear, hermite or bicubic.
    #[arg(long, default_value = "bilinear")]
    pub filter: String,
    #[command(flatten)]
    pub sampler: SamplerArgs,
    /// Texel format: rgba8, rgba8-srgb, r32f, rgba32f.
    #[arg(long, default_value = "rgba8")]
    pub format: String,
    /// Output size WxH (default: the texture's size).
    #[arg(long)]
    pub size: Option<String>,
    /// uv units across the output (2 shows the uv square twice over).
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
    pub scale: f64,
    /// Shift of the view's centre in uv, `U,V` (negative values work without `=`).
    #[arg(long, default_value = "0,0", allow_hyphen_values = true)]
    pub offset: String,
    /// Rotation of the view in degrees.
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub rotate: f64,
    /// Sample at the `u v` pairs of FILE (one a line, `#` comments) instead of a view; prints
    /// `r g b a` per point (to -o if given).
    #[arg(long, value_name = "FILE")]
    pub points: Option<PathBuf>,
    /// `-o`, `--golden`, `--backend`, `--compare`.
    #[command(flatten)]
    pub run: RunArgs,
    #[command(flatten)]
    pub lod: super::lod::LodArgs,
}

/// Host and device bytes per sample of a run (estimates, generous): what the backends, the
/// comparison's reference samples, bounds and fields hold at once.
fn bytes_per_sample(backends: &[super::SamplerBackend], compare: bool, unorm8: bool) -> (u64, u64) {
    use super::SamplerBackend::*;
    let gpu_runs = backends.iter().filter(|b| **b != Cpu).count() as u64;
    let per_result = if unorm8 { 4 } else { 16 };
    // Device: each GPU backend's results; host: their copies, the PNG's bytes.
    let (mut host, device) = (gpu_runs * per_result + 4, gpu_runs * per_result);
    if backends.contains(&Cpu) || compare {
        // Coordinates (8), the reference's f64 RGBA and its f32 copy (48).
        host += 56;
    }
    if compare {
        // Reference samples with bounds (96 per precision, two precisions) and the f64 fields
        // of each pair's comparison (about a dozen of 32 bytes).
        host += 2 * 96 + 12 * 32;
    }
    (host, device)
}

fn parse_offset(s: &str) -> Result<[f64; 2]> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    ensure!(parts.len() == 2, "--offset {s:?}: expected U,V");
    let mut out = [0.0f64; 2];
    for (o, p) in out.iter_mut().zip(&parts) {
        *o = p
            .parse()
            .map_err(|_| anyhow::anyhow!("--offset {s:?}: {p:?} is not a number"))?;
        ensure!(o.is_finite(), "--offset {s:?}: {p:?} is not finite");
    }
    Ok(out)
}

/// The sampler description the flags ask for.
fn sampler_params(args: &Args) -> Result<SamplerParams> {
    let filter: Filter = args.filter.parse().context("--filter")?;
    args.sampler.params(filter, 2)
}

/// A view's output size (if given) and offset.
type ViewArgs = (Option<(u32, u32)>, [f64; 2]);

/// The view's size (if given) and offset, checked.
fn view_args(args: &Args) -> Result<ViewArgs> {
    ensure!(
        args.scale.is_finite() && args.scale != 0.0,
        "--scale {}: must be finite and non-zero",
        args.scale
    );
    ensure!(
        args.rotate.is_finite(),
        "--rotate {}: not finite",
        args.rotate
    );
    let size = match &args.size {
        Some(s) => Some(parse_size2(s).with_context(|| format!("--size {s}"))?),
        None => None,
    };
    if let Some((w, h)) = size {
        crate::texture::check_extent("--size", &[w, h], crate::texture::CPU_MAX_2D)?;
    }
    Ok((size, parse_offset(&args.offset)?))
}

/// Runs `texmap sample`.
pub fn run(args: &Args, ctx: &CliCtx) -> Result<Outcome> {
    let params = sampler_params(args).map_err(usage)?;
    let format: Format = args.format.parse().context("--format").map_err(usage)?;
    if format == Format::R8 {
        return Err(usage(anyhow::anyhow!("--format r8 is for volumes only")));
    }
    // Across levels: LOD flags, or a points file with a LOD or gradients per line.
    let levels = args.lod.wanted() || lod_columns(args.points.as_deref(), 2)?;
    // Several devices: each one's VkSampler at the same points (`cli::across`).
    let across = super::across::level0_targets(&args.run, "sample", "`u v`", levels, ctx)?;
    if levels {
        return run_levels(args, &params, format, ctx);
    }
    let backends = match across {
        Some(_) => vec![B::Driver],
        None => super::sampler_backends(&args.run.backend, args.run.compare)?,
    };
    let plan = Plan::new(args, &backends, format, across.is_none(), ctx)?;
    let tex = super::open_spec(&args.input, || Texture2D::open(&args.input, format))?;
    let (w, h) = plan.size;
    let view_transform = plan.transform(args, &params, &tex)?;
    // The coordinates as a list: the CPU reference and the comparison need them; the GPU
    // backends make a view's themselves.
    let points: Vec<[f32; 2]> = match (plan.points, view_transform) {
        (Some(p), _) => p,
        (None, Some(t)) if args.run.compare || backends.contains(&B::Cpu) => grid_points(w, h, t),
        _ => Vec::new(),
    };
    let (coords, out) = match view_transform {
        Some(t) => (
            Coords::View {
                width: w,
                height: h,
                transform: t,
            },
            JobOutput::Image {
                width: w,
                height: h,
                path: args.run.output.as_deref(),
            },
        ),
        None => (
            Coords::Points2(&points),
            JobOutput::Points(args.run.output.as_deref()),
        ),
    };
    let job = Job {
        image: &tex,
        params,
        coords,
        points: &points,
        out,
        compare: args.run.compare,
        unorm8: plan.unorm8,
        evidence: &args.run.evidence,
    };
    let gpu = plan.gpu.as_ref();
    run_job(&job, across.as_deref(), &backends, gpu, ctx)
}

/// A level-0 run of `texmap sample` as planned before the texture is read: the view's
/// arguments or the points file's points, the output's size, whether GPU results are stored as
/// unorm8, and the GPU (where one device runs a GPU backend); the memory it needs checked.
struct Plan {
    view: Option<ViewArgs>,
    points: Option<Vec<[f32; 2]>>,
    size: (u32, u32),
    unorm8: bool,
    gpu: Option<crate::gpu::Gpu>,
}

impl Plan {
    /// The plan for `args` on `backends` with `format` texels; `one_device`: not across
    /// devices (the GPU is opened here).
    fn new(
        args: &Args,
        backends: &[B],
        format: Format,
        one_device: bool,
        ctx: &CliCtx,
    ) -> Result<Self> {
        if let Some(out) = &args.run.output {
            if args.points.is_none() {
                crate::texture::check_image_output(out).map_err(usage)?;
            }
        }
        // The view's arguments are checked before anything is read or allocated.
        let view = match &args.points {
            Some(_) => None,
            None => Some(view_args(args).map_err(usage)?),
        };
        if view.is_some() && args.run.output.is_none() && !args.run.compare {
            return Err(usage(anyhow::anyhow!(
                "a view needs -o OUT.png (or --points FILE, or --compare)"
            )));
        }
        let (tw, th) = super::open_spec(&args.input, || Texture2D::planned_size(&args.input))?;
        let tex_bytes = tw as u64 * th as u64 * format.texel_bytes() as u64;
        let points = match &args.points {
            Some(file) => Some(read_points_f32::<2>(file)?),
            None => None,
        };
        let (w, h) = match (&points, &view) {
            (Some(p), _) => (p.len() as u32, 1),
            (None, Some((Some(s), _))) => *s,
            (None, _) => (tw, th),
        };
        let samples = w as u64 * h as u64;
        // A view on the GPU alone to an 8-bit file: results stored as unorm8 (4 bytes a sample).
        let unorm8 = view.is_some()
            && !args.run.compare
            && format == Format::Rgba8
            && backends.iter().all(|b| *b != B::Cpu);
        let (host_per, mut device_per) = bytes_per_sample(backends, args.run.compare, unorm8);
        if args.points.is_some() {
            // The GPU backends' uploaded coordinates.
            device_per += 8 * backends.iter().filter(|b| **b != B::Cpu).count() as u64;
        }
        let needs_gpu = one_device && backends.iter().any(|b| *b != B::Cpu);
        let gpu = if needs_gpu { Some(ctx.gpu()?) } else { None };
        ctx.check_memory(
            &format!("sample {}x{} of a {tw}x{th} texture", w, h),
            crate::budget::Estimate {
                host: samples * host_per + 2 * tex_bytes,
                device: samples * device_per + 2 * tex_bytes,
            },
            gpu.as_ref(),
        )?;
        Ok(Self {
            view,
            points,
            size: (w, h),
            unorm8,
            gpu,
        })
    }

    /// The view's transform over `tex` (checked: usage errors), for a view.
    fn transform(
        &self,
        args: &Args,
        params: &SamplerParams,
        tex: &Texture2D,
    ) -> Result<Option<[[f32; 2]; 3]>> {
        let Some((_, offset)) = &self.view else {
            return Ok(None);
        };
        let (w, h) = self.size;
        let v = GridTransform {
            scale: args.scale,
            offset: *offset,
            rotate_deg: args.rotate,
        };
        let t = v.to_params(w, h, params.origin == Origin::LowerLeft as u32);
        check_view(&t, w, h, [tex.width, tex.height]).map_err(usage)?;
        Ok(Some(t))
    }
}

/// A view's points across levels (`--size`, `--scale`, `--offset`, `--rotate` checked, usage
/// errors), each with the view's constant gradients, and the view's size and transform.
fn levels_view(args: &Args, tex: &Texture2D, lower_left: bool) -> Result<LevelsView> {
    let size = [tex.width, tex.height];
    if args.run.output.is_none() && !args.run.compare {
        return Err(usage(anyhow::anyhow!(
            "a view needs -o OUT.png (or --points FILE, or --compare)"
        )));
    }
    if let Some(out) = &args.run.output {
        crate::texture::check_image_output(out).map_err(usage)?;
    }
    if !(args.scale.is_finite() && args.scale != 0.0 && args.rotate.is_finite()) {
        return Err(usage(anyhow::anyhow!(
            "--scale {} --rotate {}: must be finite (scale non-zero)",
            args.scale,
            args.rotate
        )));
    }
    let (w, h) = match &args.size {
        Some(s) => parse_size2(s)
            .with_context(|| format!("--size {s}"))
            .map_err(usage)?,
        None => (tex.width, tex.height),
    };
    let offset = parse_pair(&args.offset).map_err(usage)?;
    let t = GridTransform {
        scale: args.scale,
        offset,
        rotate_deg: args.rotate,
    }
    .to_params(w, h, lower_left);
    check_view(&t, w, h, size).map_err(usage)?;
    // A view's gradients: its steps per pixel (constant over the view).
    let g = [t[1][0], t[1][1], t[2][0], t[2][1]];
    let p = grid_points(w, h, t);
    let n = p.len();
    Ok((
        p,
        vec![LodInput::Grad(g); n],
        SOURCE_GRADIENTS,
        Some((w, h, t)),
    ))
}

/// A view across levels ([`levels_view`]): its points, their LOD inputs, the LOD source, and
/// the view's size and transform.
type LevelsView = (
    Vec<[f32; 2]>,
    Vec<LodInput>,
    u32,
    Option<(u32, u32, [[f32; 2]; 3])>,
);

/// Runs `texmap sample` across levels ([`super::lod::run_levels`]).
fn run_levels(
    args: &Args,
    params: &SamplerParams,
    format: Format,
    ctx: &CliCtx,
) -> Result<Outcome> {
    let backends = super::sampler_backends(&args.run.backend, args.run.compare)?;
    // Sized before anything is read or allocated: the chain (at most 4/3 of the base) on
    // each side, and per sample the inputs, every backend's results and the comparison's.
    let (tw, th) = super::open_spec(&args.input, || Texture2D::planned_size(&args.input))?;
    let tex_bytes = tw as u64 * th as u64 * format.texel_bytes() as u64;
    let samples = match (&args.points, &args.size) {
        (Some(f), _) => std::fs::metadata(f).map(|m| m.len() / 4).unwrap_or(0),
        (None, Some(s)) => parse_size2(s)
            .map(|(w, h)| w as u64 * h as u64)
            .unwrap_or(0),
        (None, None) => tw as u64 * th as u64,
    };
    let gpu_needed = backends.iter().any(|b| *b != B::Cpu);
    let estimate = crate::budget::Estimate {
        host: samples * 1024 + 4 * tex_bytes,
        device: if gpu_needed {
            samples * 64 + 4 * tex_bytes
        } else {
            0
        },
    };
    ctx.check_memory(
        &format!("sample across levels of a {tw}x{th} texture"),
        estimate,
        None,
    )?;
    let tex = super::open_spec(&args.input, || Texture2D::open(&args.input, format))?;
    let size = [tex.width, tex.height];
    let lower_left = params.origin == Origin::LowerLeft as u32;
    let (pts, ins, source, grid) = match &args.points {
        Some(file) => {
            let (p, i, s) = read_lod_points(file, 2).map_err(usage)?;
            (p.iter().map(|p| [p[0], p[1]]).collect(), i, s, None)
        }
        None => levels_view(args, &tex, lower_left)?,
    };
    let lod = args
        .lod
        .params([size[0], size[1], 1], 2, source)
        .map_err(usage)?;
    if let Some(file) = &args.points {
        check_point_lods(file, &lod).map_err(usage)?;
    }
    let levels = chain(&tex, lod.levels)?;
    let columns = LodColumns::new(&ins);
    let (coords, lp) = match grid {
        Some((w, h, t)) => (
            Coords::View {
                width: w,
                height: h,
                transform: t,
            },
            LodPoints::View,
        ),
        None => (Coords::Points2(&pts), columns.points(source, 2)),
    };
    let run = Lod {
        params: lod,
        points: lp,
    };
    let out = match grid {
        None => JobOutput::Points(args.run.output.as_deref()),
        Some((w, h, _)) => JobOutput::Image {
            width: w,
            height: h,
            path: args.run.output.as_deref(),
        },
    };
    super::lod::run_levels(
        &LevelsJob {
            levels: &levels,
            params,
            lod: run,
            coords,
            points: &pts,
            inputs: &ins,
            out,
            compare: args.run.compare,
        },
        &backends,
        ctx,
    )
}

fn parse_pair(s: &str) -> Result<[f64; 2]> {
    let parts: Vec<&str> = s.split(',').collect();
    if parts.len() != 2 {
        bail!("--offset {s}: expected U,V");
    }
    let a: f64 = parts[0].trim().parse().context("--offset")?;
    let b: f64 = parts[1].trim().parse().context("--offset")?;
    Ok([a, b])
}
