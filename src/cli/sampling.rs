//! What `texmap sample` and `texmap volume` share: the sampler and output flags, the view
//! check, and the one run loop (`run_job`) that runs a job on its backends (or, with several
//! devices, `cli::across`) through the sampler pair ([`crate::pair::sample`]), writes the first
//! one's values and prints the pair's verdicts. `cli::lod` runs the same jobs across mip levels.

use std::path::PathBuf;

use anyhow::{ensure, Context, Result};

use super::{usage, CliCtx, Outcome};
use crate::gpu::ops::sample::{self as op, Backend};
use crate::pair::sample::{self as pair, Run};
use crate::params::sampler::{
    parse_border, parse_wraps, Convention, Filter, Origin, SamplerParams, MAX_SUBTEXEL_BITS,
    POSITION_LIMIT,
};
use crate::reference::sampler::{sample_values, Coord, TexelSource};
use crate::texture::{write_png, write_rgba8, Format};

/// The output and backend flags `texmap sample` and `texmap volume` share.
#[derive(Debug, clap::Args)]
pub struct RunArgs {
    /// Output: an image (PNG; JPEG without alpha) for a view or slice, a text file for
    /// --points (default stdout).
    #[arg(short = 'o', long = "output", value_name = "OUT")]
    pub output: Option<PathBuf>,
    /// `--golden FILE.png`, `--update-golden`, `--tolerance`.
    #[command(flatten)]
    pub golden: super::golden::GoldenArgs,
    /// gpu (the GLSL sampler), cpu (the reference) or driver (VkSampler), default gpu. With
    /// --compare, a comma-separated list restricts the comparison to those backends (default:
    /// all three); the output is the first one's.
    #[arg(long, value_enum, value_delimiter = ',')]
    pub backend: Vec<super::SamplerBackend>,
    /// Run every available backend (or those of --backend) on the same input and print the
    /// verdict per pair.
    #[arg(long)]
    pub compare: bool,
    /// With `--compare` and several devices (`--device llvmpipe,swiftshader` or `all`): the
    /// folder for each device's values and images, the reference, and the masks of where
    /// each device fails its bounds and where each pair of devices differs.
    #[arg(long, value_name = "DIR", default_value = "texmap-out/devices")]
    pub evidence: PathBuf,
}

/// The sampler flags `texmap sample` and `texmap volume` share (the filter is each command's).
#[derive(Debug, clap::Args)]
pub struct SamplerArgs {
    /// Wrap mode for every axis, or one per axis (`U,V`; volumes `U,V,W`): repeat,
    /// mirrored-repeat, clamp-to-edge, clamp-to-border, mirror-clamp-to-edge.
    #[arg(long, default_value = "repeat")]
    pub wrap: String,
    /// Texel convention: center (Vulkan) or corner (the seed's formula).
    #[arg(long, default_value = "center")]
    pub texel: String,
    /// uv origin: upper-left (Vulkan) or lower-left (the seed; flips v).
    #[arg(long, default_value = "upper-left")]
    pub origin: String,
    /// Border colour for clamp-to-border: transparent-black, opaque-black, opaque-white or
    /// R,G,B,A (linear).
    #[arg(long, default_value = "transparent-black")]
    pub border: String,
    /// Weights in N fraction bits (0: exact float weights).
    #[arg(long, default_value_t = 0)]
    pub subtexel_bits: u32,
}

impl SamplerArgs {
    /// The sampler description these flags and `filter` ask for, over `dims` axes.
    pub fn params(&self, filter: Filter, dims: usize) -> Result<SamplerParams> {
        let wraps = parse_wraps(&self.wrap, dims).context("--wrap")?;
        let conv: Convention = self.texel.parse().context("--texel")?;
        let origin: Origin = self.origin.parse().context("--origin")?;
        ensure!(
            self.subtexel_bits <= MAX_SUBTEXEL_BITS,
            "--subtexel-bits {}: expected 0 (exact) to {MAX_SUBTEXEL_BITS}",
            self.subtexel_bits
        );
        let p = SamplerParams::new(filter, wraps, conv, origin)
            .with_subtexel_bits(self.subtexel_bits)
            .with_border(parse_border(&self.border).context("--border")?);
        p.validate(dims)?;
        Ok(p)
    }
}

/// Checks that the view's coordinates are representable: finite in f32, and within the
/// sampler's position limit over a `size` texture (else every sample would be transparent
/// black, silently).
pub(super) fn check_view(t: &[[f32; 2]; 3], w: u32, h: u32, size: [u32; 2]) -> Result<()> {
    let [o, dx, dy] = t;
    for y in [0.0, h as f64] {
        for x in [0.0, w as f64] {
            for a in 0..2 {
                let uv = o[a] as f64 + dx[a] as f64 * x + dy[a] as f64 * y;
                ensure!(
                    uv.is_finite() && (uv * size[a] as f64).abs() <= POSITION_LIMIT,
                    "the view reaches uv {uv:e} on axis {}, beyond what the sampler resolves \
                     (|uv x texture size| <= {POSITION_LIMIT:e}, coordinates finite in f32); \
                     choose a smaller --offset/--scale",
                    ["u", "v"][a]
                );
            }
        }
    }
    Ok(())
}

/// Writes sampled values a line each (`r g b a` as [`decimal`]s) to `output`, or to standard
/// output when there is none and `quiet` is false (under `--compare` the verdicts are the output).
pub fn write_point_values(
    output: Option<&std::path::Path>,
    quiet: bool,
    values: &[[f32; 4]],
) -> Result<()> {
    let mut text = String::new();
    for v in values {
        let cols: Vec<String> = v.iter().map(|&c| decimal(c)).collect();
        text.push_str(&cols.join(" "));
        text.push('\n');
    }
    match output {
        Some(path) => std::fs::write(path, &text)
            .with_context(|| format!("cannot write {}", path.display()))?,
        None if !quiet => super::out::write_bytes(text.as_bytes())?,
        None => {}
    }
    Ok(())
}

/// A number with at least 9 significant digits, as a decimal.
pub fn decimal(v: f32) -> String {
    if v.is_nan() {
        return "nan".into();
    }
    if v.is_infinite() {
        return if v > 0.0 { "inf".into() } else { "-inf".into() };
    }
    if v == 0.0 {
        return "0.00000000".into();
    }
    let mag = (v.abs() as f64).log10().floor() as i32;
    let decimals = (8 - mag).clamp(0, 60) as usize;
    format!("{v:.decimals$}")
}

/// The coordinates of a points file of `N` columns as f32, refused where it holds none (the
/// file's syntax errors are usage errors, [`super::points_error`]).
pub(super) fn read_points_f32<const N: usize>(file: &std::path::Path) -> Result<Vec<[f32; N]>> {
    let pts = crate::points::read_points(file, N).map_err(super::points_error)?;
    if pts.is_empty() {
        return Err(usage(anyhow::anyhow!("{}: no points", file.display())));
    }
    Ok(pts
        .iter()
        .map(|p| std::array::from_fn(|i| p[i] as f32))
        .collect())
}

/// One sampling run of `texmap sample` or `texmap volume`: the image, its sampler, the
/// coordinates (as the GPU takes them, and as a list where the reference or a comparison
/// needs one) and where the output goes.
pub(super) struct Job<'a, T, C> {
    /// A 2D texture or a volume.
    pub image: &'a T,
    /// The sampler description.
    pub params: SamplerParams,
    /// The coordinates as the GPU backends take them.
    pub coords: op::Coords<'a>,
    /// Every sample's coordinate (empty where only GPU backends run a grid).
    pub points: &'a [C],
    /// Where the first backend's values go.
    pub out: JobOutput<'a>,
    /// Print the verdict per pair of backends.
    pub compare: bool,
    /// GPU results stored as unorm8 (an 8-bit image output from GPU backends alone).
    pub unorm8: bool,
    /// Where a cross-device run's evidence goes.
    pub evidence: &'a std::path::Path,
}

/// Where a [`Job`]'s values go.
pub(super) enum JobOutput<'a> {
    /// `r g b a` per point, to the file or (unless comparing) standard output.
    Points(Option<&'a std::path::Path>),
    /// A `width` x `height` image, to the file if there is one.
    Image {
        /// Width.
        width: u32,
        /// Height.
        height: u32,
        /// The image file.
        path: Option<&'a std::path::Path>,
    },
}

/// Runs `job` on every device of `targets` (`cli::across`).
fn run_across<T, C>(
    job: &Job<T, C>,
    targets: &[super::across::Target],
    ctx: &CliCtx,
) -> Result<Outcome>
where
    T: TexelSource,
    C: Coord + std::fmt::Debug,
{
    let (width, height, is_points) = match job.out {
        JobOutput::Points(_) => (job.points.len() as u32, 1, true),
        JobOutput::Image { width, height, .. } => (width, height, false),
    };
    let a = super::across::Across {
        image: job.image,
        params: job.params,
        coords: job.coords,
        points: job.points,
        width,
        height,
        is_points,
        evidence: job.evidence,
    };
    super::across::run(&a, targets, ctx)
}

/// Whether the points file `file` (if any) has other than `n` columns: a LOD or gradients per
/// line, a run across levels.
pub(super) fn lod_columns(file: Option<&std::path::Path>, n: usize) -> Result<bool> {
    Ok(match file {
        Some(file) => crate::points::first_columns(file)? != Some(n),
        None => false,
    })
}

/// Runs `job` on every device of `across` ([`run_across`]) or, on one device, on `backends`
/// (the one run loop of `texmap sample` and `texmap volume`): the output is the first
/// backend's; with `--compare`, the verdict per pair.
pub(super) fn run_job<T, C>(
    job: &Job<T, C>,
    across: Option<&[super::across::Target]>,
    backends: &[super::SamplerBackend],
    gpu: Option<&crate::gpu::Gpu>,
    ctx: &CliCtx,
) -> Result<Outcome>
where
    T: TexelSource,
    C: Coord + std::fmt::Debug,
{
    if let Some(targets) = across {
        return run_across(job, targets, ctx);
    }
    let (runs, bytes8, skipped) = run_backends(job, backends, gpu)?;
    // The output is the first backend's (the one given, or gpu).
    let main = runs.first().context("no backend ran")?;
    write_output(job, main, bytes8)?;
    let mut outcome = Outcome::Success;
    if job.compare {
        for s in &skipped {
            outln!("skipped: {s}")?;
        }
        let info = gpu.map(|g| g.info());
        let verdicts = pair::verdicts(job.image, &job.params, job.points, &runs, info)?;
        let bad = pair::undefined_points(job.points);
        if let (false, Some(d)) = (bad.is_empty(), runs.iter().find(|r| r.name == "driver")) {
            // The driver's result at a NaN or infinite coordinate is undefined by the Vulkan
            // spec: those points are reported apart (counted, listed), not judged.
            outln!(
                "{}",
                undefined_points_note(job.points, job.image.dims(), &bad, d)
            )?;
        }
        for c in verdicts {
            outln!("{c}")?;
            if !c.passed {
                outcome = Outcome::Failure;
            }
        }
    }
    if let Some(g) = gpu {
        ctx.check_validation(g)?;
    }
    Ok(outcome)
}

/// What [`run_backends`] returns: every backend's run in order, the first GPU run's unorm8
/// codes (an 8-bit image output), and the backends skipped under `--compare` with why.
type BackendRuns = (Vec<Run>, Option<Vec<[u8; 4]>>, Vec<String>);

/// Runs each of `backends` on `job` in turn ([`pair::run`] for the GPU ones, the reference for
/// the CPU). The driver where it cannot run the mode is skipped under `--compare`, else a usage
/// error.
fn run_backends<T: TexelSource, C: Coord>(
    job: &Job<T, C>,
    backends: &[super::SamplerBackend],
    gpu: Option<&crate::gpu::Gpu>,
) -> Result<BackendRuns> {
    use super::SamplerBackend as B;
    let params = &job.params;
    let dims = job.image.dims();
    let (mut runs, mut skipped) = (Vec::new(), Vec::new());
    let driver_why = match gpu {
        Some(g) => op::driver_unsupported(params, dims, g.info()).map(|e| e.to_string()),
        None => Some("driver: no GPU opened".to_string()),
    };
    let gt = match gpu {
        Some(g) => Some(op::upload_chain(
            g,
            std::slice::from_ref(job.image),
            backends.contains(&B::Driver) && driver_why.is_none(),
        )?),
        None => None,
    };
    let mut bytes8: Option<Vec<[u8; 4]>> = None;
    for b in backends {
        let backend = match *b {
            B::Cpu => {
                let v = sample_values(job.image, params, job.points)?;
                let values = v.iter().map(|s| s.map(|c| c as f32)).collect();
                runs.push(Run {
                    name: "cpu",
                    values,
                });
                continue;
            }
            B::Gpu => Backend::Glsl,
            B::Driver => Backend::Driver,
        };
        if let (B::Driver, Some(why)) = (b, &driver_why) {
            if job.compare {
                skipped.push(why.clone());
                continue;
            }
            return Err(usage(anyhow::anyhow!("{why}; use --backend gpu or cpu")));
        }
        let (g, gt) = (gpu.unwrap(), gt.as_ref().unwrap());
        let (values, ms) = if job.unorm8 {
            let (codes, ms) = pair::run_unorm8(g, gt, params, job.coords, backend)?;
            bytes8 = Some(codes);
            (Vec::new(), ms)
        } else {
            pair::run(g, gt, params, job.coords, backend)?
        };
        log::info!("{} ({backend:?}, {dims}D): {ms:.3} ms GPU time", b.name());
        runs.push(Run {
            name: b.name(),
            values,
        });
    }
    Ok((runs, bytes8, skipped))
}

/// Writes the first backend's values `main` (or its unorm8 codes `bytes8`) where `job.out`
/// says.
fn write_output<T: TexelSource, C>(
    job: &Job<T, C>,
    main: &Run,
    bytes8: Option<Vec<[u8; 4]>>,
) -> Result<()> {
    match job.out {
        JobOutput::Points(path) => write_point_values(path, job.compare, &main.values)?,
        JobOutput::Image {
            width,
            height,
            path: Some(out),
        } => match bytes8 {
            Some(b) => write_rgba8(out, width, height, bytemuck::cast_vec(b))?,
            None => write_png(
                out,
                width,
                height,
                &main.values,
                job.image.format() == Format::Rgba8Srgb,
            )?,
        },
        JobOutput::Image { path: None, .. } => {}
    }
    Ok(())
}

/// The note on the driver's values `d` at the points `bad` (NaN or infinite coordinates,
/// where `VkSampler`'s result is undefined): counted, the first 20 listed.
fn undefined_points_note<C: Coord>(points: &[C], dims: usize, bad: &[usize], d: &Run) -> String {
    let listed: Vec<String> = bad
        .iter()
        .take(20)
        .map(|&i| {
            let v: Vec<String> = d.values[i].iter().map(|&c| decimal(c)).collect();
            let p: Vec<String> = points[i].uvw()[..dims]
                .iter()
                .map(|c| c.to_string())
                .collect();
            format!("#{i} ({}) -> {}", p.join(", "), v.join(" "))
        })
        .collect();
    format!(
        "driver: {} of {} points have NaN or infinite coordinates, where VkSampler's result \
         is undefined; reported apart, not judged: {}{}",
        bad.len(),
        points.len(),
        listed.join("; "),
        if bad.len() > 20 { "; ..." } else { "" }
    )
}

#[cfg(test)]
mod tests {
    use super::decimal;

    #[test]
    fn decimals_keep_nine_significant_digits() {
        assert_eq!(decimal(0.5), "0.500000000");
        assert_eq!(decimal(1.0 / 255.0), "0.00392156886");
        assert_eq!(decimal(12.5), "12.5000000");
        assert_eq!(decimal(0.0), "0.00000000");
        assert_eq!(decimal(f32::NAN), "nan");
    }
}
