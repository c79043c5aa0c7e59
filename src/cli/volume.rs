//! `texmap volume`: sample a volume texture (raw file or procedural) with the GLSL sampler, the
//! CPU reference or the driver's 3D `VkSampler`, at a list of points or over a slice. The run
//! itself is `texmap sample`'s (`cli::sampling::run_job`): this entry point reads a volume
//! and its points or slice.

use std::path::PathBuf;

use anyhow::{bail, ensure, Context, Result};

use super::lod::{check_point_lods, read_lod_points, LevelsJob};
use super::sampling::{lod_columns, read_points_f32, run_job, Job, JobOutput};
use super::{usage, CliCtx, Outcome, SamplerBackend as B};
use crate::gpu::ops::sample::{Coords, Lod};
use crate::pair::lod::LodColumns;
use crate::params::sampler::{Filter, SamplerParams};
use crate::params::volume::VolumeGrid;
use crate::reference::lod::volume_chain;
use crate::texture::{parse_dims, parse_size2, Format, Volume};

/// Arguments of `texmap volume`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// A raw voxel file (x fastest, then y, then z) or `procedural:checker|sphere|rgb-cube|random`.
    pub input: String,
    /// Volume size WxHxD (the raw file must hold exactly this many voxels).
    #[arg(long)]
    pub dims: String,
    /// Voxel format: r8, rgba8, r32f, rgba32f.
    #[arg(long, default_value = "r8")]
    pub format: String,
    /// nearest, trilinear or hermite.
    #[arg(long, default_value = "trilinear")]
    pub filter: String,
    #[command(flatten)]
    pub sampler: super::sampling::SamplerArgs,
    /// Sample at the `u v w` triples of FILE (or `u v w lod`, or `u v w dudx dvdx dwdx dudy
    /// dvdy dwdy` across levels); prints `r g b a` per point (to -o if given).
    #[arg(long, value_name = "FILE")]
    pub points: Option<PathBuf>,
    /// A slice through voxel layer K of an axis: `z=K` (or `x=K`, `y=K`), written to -o.
    #[arg(long, value_name = "AXIS=K")]
    pub slice: Option<String>,
    /// Slice image size WxH (default: the volume's size along the slice's two axes).
    #[arg(long)]
    pub size: Option<String>,
    /// `-o`, `--golden`, `--backend`, `--compare`.
    #[command(flatten)]
    pub run: super::sampling::RunArgs,
    /// Across levels (points only): `--mipmap`, `--levels`, `--lod-bias`, `--min-lod`,
    /// `--max-lod`, `--mip-bits`, `--anisotropy`.
    #[command(flatten)]
    pub lod: super::lod::LodArgs,
}

fn sampler_params(args: &Args) -> Result<SamplerParams> {
    let filter: Filter = args.filter.parse().context("--filter")?;
    ensure!(
        filter != Filter::Bicubic,
        "--filter bicubic is 2D only; volumes have nearest, trilinear, hermite"
    );
    args.sampler.params(filter, 3)
}

/// Parses `z=K` (x, y, z) into the axis and the voxel layer, `K` within the volume's
/// `0..=D-1` along that axis (`dims`).
fn parse_slice(s: &str, dims: [u32; 3]) -> Result<(usize, f64)> {
    let (axis, k) = s
        .split_once('=')
        .with_context(|| format!("--slice {s:?}: expected AXIS=K, e.g. z=3"))?;
    let axis = match axis.trim() {
        "x" => 0,
        "y" => 1,
        "z" => 2,
        a => bail!("--slice {s:?}: axis {a:?} is not x, y or z"),
    };
    let k: f64 = k
        .trim()
        .parse()
        .map_err(|_| anyhow::anyhow!("--slice {s:?}: {k:?} is not a number"))?;
    let last = dims[axis] - 1;
    ensure!(
        k.is_finite() && (0.0..=last as f64).contains(&k),
        "--slice {s:?}: layer {k} is outside the volume; {} has {} layers, K in 0..={last}",
        ["x", "y", "z"][axis],
        dims[axis]
    );
    Ok((axis, k))
}

/// The slice the flags ask for, checked before anything is allocated: its axis, its index
/// along it and the output's size.
fn slice_flags(args: &Args, dims: [u32; 3]) -> Result<Option<(usize, f64, u32, u32)>> {
    Ok(match &args.slice {
        Some(s) => {
            let (axis, k) = parse_slice(s, dims).map_err(usage)?;
            let (w, h) = match &args.size {
                Some(s) => parse_size2(s)
                    .with_context(|| format!("--size {s}"))
                    .map_err(usage)?,
                None => match axis {
                    0 => (dims[1], dims[2]),
                    1 => (dims[0], dims[2]),
                    _ => (dims[0], dims[1]),
                },
            };
            crate::texture::check_extent("--size", &[w, h], crate::texture::CPU_MAX_2D)
                .map_err(usage)?;
            match &args.run.output {
                Some(out) => crate::texture::check_image_output(out).map_err(usage)?,
                None if !args.run.compare => {
                    return Err(usage(anyhow::anyhow!("--slice needs -o OUT.png")))
                }
                None => {}
            }
            Some((axis, k, w, h))
        }
        None => None,
    })
}

/// Runs `texmap volume`.
pub fn run(args: &Args, ctx: &CliCtx) -> Result<Outcome> {
    let params = sampler_params(args).map_err(usage)?;
    let format: Format = args.format.parse().context("--format").map_err(usage)?;
    super::check_volume_format(format)?;
    let d = parse_dims(&args.dims, 3).context("--dims").map_err(usage)?;
    let dims = [d[0], d[1], d[2]];
    crate::texture::check_extent("--dims", &dims, crate::texture::CPU_MAX_3D).map_err(usage)?;
    // Across levels: LOD flags, or a points file with a LOD or gradients per line.
    let levels = args.lod.wanted() || lod_columns(args.points.as_deref(), 3)?;
    // Several devices: each one's 3D VkSampler at the same points (`cli::across`).
    let across = super::across::level0_targets(&args.run, "volume", "`u v w`", levels, ctx)?;
    if levels {
        if args.slice.is_some() && args.points.is_some() {
            return Err(usage(anyhow::anyhow!(
                "give exactly one of --points FILE and --slice AXIS=K"
            )));
        }
        return run_across_levels(args, &params, format, dims, ctx);
    }
    let backends = match across {
        Some(_) => vec![B::Driver],
        None => super::sampler_backends(&args.run.backend, args.run.compare)?,
    };
    if args.points.is_some() == args.slice.is_some() {
        return Err(usage(anyhow::anyhow!(
            "give exactly one of --points FILE and --slice AXIS=K"
        )));
    }
    // The slice's arguments are checked before anything is allocated.
    let slice = slice_flags(args, dims)?;
    let points_file = match &args.points {
        Some(file) => Some(read_points_f32::<3>(file)?),
        None => None,
    };
    let samples = match (&points_file, slice) {
        (Some(p), _) => p.len() as u64,
        (None, Some((_, _, w, h))) => w as u64 * h as u64,
        _ => 0,
    };
    let one_device = across.is_none();
    let gpu = open_checked(args, &backends, format, dims, samples, one_device, ctx)?;
    let vol = super::open_spec(&args.input, || Volume::open(&args.input, dims, format))?;
    let needs_points = args.run.compare || backends.contains(&B::Cpu);
    let (points, image) = coordinates(points_file, slice, dims, needs_points);
    let output = args.run.output.as_deref();
    let (coords, out) = match image {
        Some((width, height, grid)) => (
            Coords::Grid3(grid),
            JobOutput::Image {
                width,
                height,
                path: output,
            },
        ),
        None => (Coords::Points3(&points), JobOutput::Points(output)),
    };
    let job = Job {
        image: &vol,
        params,
        coords,
        points: &points,
        out,
        compare: args.run.compare,
        unorm8: false,
        evidence: &args.run.evidence,
    };
    let gpu = gpu.as_ref();
    run_job(&job, across.as_deref(), &backends, gpu, ctx)
}

/// A slice `(w, h, grid)` where there is one.
type SliceGrid = Option<(u32, u32, VolumeGrid)>;

/// The run's points and slice: the points file's, or the slice's grid (its points listed where
/// the reference or a comparison `needs_points`).
fn coordinates(
    points_file: Option<Vec<[f32; 3]>>,
    slice: Option<(usize, f64, u32, u32)>,
    dims: [u32; 3],
    needs_points: bool,
) -> (Vec<[f32; 3]>, SliceGrid) {
    match (points_file, slice) {
        (Some(pts), _) => (pts, None),
        (None, Some((axis, k, w, h))) => {
            let at = ((k + 0.5) / dims[axis] as f64) as f32;
            let (grid, _) = VolumeGrid::slice(axis, at, w, h);
            let pts = if needs_points {
                grid.points()
            } else {
                Vec::new()
            };
            (pts, Some((w, h, grid)))
        }
        _ => unreachable!("checked above: points or a slice"),
    }
}

/// The GPU where one device (`one_device`) runs a GPU backend of `backends`, opened, and the
/// memory a run of `samples` samples of a `dims` volume of `format` needs, checked.
fn open_checked(
    args: &Args,
    backends: &[B],
    format: Format,
    dims: [u32; 3],
    samples: u64,
    one_device: bool,
    ctx: &CliCtx,
) -> Result<Option<crate::gpu::Gpu>> {
    let vol_bytes = dims.iter().map(|&s| s as u64).product::<u64>() * format.texel_bytes() as u64;
    let gpu_runs = backends.iter().filter(|b| **b != B::Cpu).count() as u64;
    // Per sample: each GPU backend's f32 results (device and host), the coordinates and the
    // reference's values for the CPU or a comparison, the comparison's bounds and fields.
    let mut host_per = gpu_runs * 16 + 4;
    if args.run.compare || backends.contains(&B::Cpu) {
        host_per += 12 + 48;
    }
    if args.run.compare {
        host_per += 2 * 96 + 12 * 32;
    }
    let gpu = if one_device && backends.iter().any(|b| *b != B::Cpu) {
        Some(ctx.gpu()?)
    } else {
        None
    };
    ctx.check_memory(
        &format!(
            "volume {}x{}x{} {format} with {samples} samples",
            dims[0], dims[1], dims[2]
        ),
        crate::budget::Estimate {
            host: vol_bytes + samples * host_per,
            // Each GPU backend's f32 results, and its coordinates where it samples points
            // (a points file, or a slice too large for one binding).
            device: if gpu.is_some() {
                vol_bytes + samples * gpu_runs * 32
            } else {
                0
            },
        },
        gpu.as_ref(),
    )?;
    Ok(gpu)
}

/// Runs `texmap volume` across levels: a points file of `u v w lod` or
/// `u v w dudx dvdx dwdx dudy dvdy dwdy` per line (or `u v w`: level 0) with the LOD flags.
/// The chain is the box chain of `texmap mip --dims WxHxD`.
fn run_across_levels(
    args: &Args,
    params: &SamplerParams,
    format: Format,
    dims: [u32; 3],
    ctx: &CliCtx,
) -> Result<Outcome> {
    let backends = super::sampler_backends(&args.run.backend, args.run.compare)?;
    let Some(file) = &args.points else {
        return Err(usage(anyhow::anyhow!(
            "a volume is sampled across levels at points only: give --points FILE (`u v w lod` \
             or `u v w dudx dvdx dwdx dudy dvdy dwdy` per line) instead of --slice"
        )));
    };
    // Sized before anything is read or allocated: the chain (at most 8/7 of the base) on each
    // side, and per sample the inputs, every backend's results and the comparison's.
    let vol_bytes = dims.iter().map(|&n| n as u64).product::<u64>() * format.texel_bytes() as u64;
    let samples = std::fs::metadata(file).map(|m| m.len() / 6).unwrap_or(0);
    let gpu_needed = backends.iter().any(|b| *b != B::Cpu);
    ctx.check_memory(
        &format!(
            "volume {}x{}x{} {format} across levels",
            dims[0], dims[1], dims[2]
        ),
        crate::budget::Estimate {
            host: samples * 1024 + 4 * vol_bytes,
            device: if gpu_needed {
                samples * 64 + 4 * vol_bytes
            } else {
                0
            },
        },
        None,
    )?;
    let (pts, ins, source) = read_lod_points(file, 3).map_err(usage)?;
    let lod = args.lod.params(dims, 3, source).map_err(usage)?;
    check_point_lods(file, &lod).map_err(usage)?;
    let vol = super::open_spec(&args.input, || Volume::open(&args.input, dims, format))?;
    let levels = volume_chain(&vol, lod.levels)?;
    let columns = LodColumns::new(&ins);
    let lp = columns.points(source, 3);
    super::lod::run_levels(
        &LevelsJob {
            levels: &levels,
            params,
            lod: Lod {
                params: lod,
                points: lp,
            },
            coords: Coords::Points3(&pts),
            points: &pts,
            inputs: &ins,
            out: JobOutput::Points(args.run.output.as_deref()),
            compare: args.run.compare,
        },
        &backends,
        ctx,
    )
}
