//! `texmap mip`: a mip chain of a 2D texture or a volume with the GLSL compute chain, the CPU
//! reference or the driver's `vkCmdBlitImage` chain; writes the levels and, with `--compare`,
//! the verdict per backend pair.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};

use super::{usage, CliCtx, Outcome};
use crate::compare::checks::CaseResult;
use crate::gpu::ops::mip as op;
use crate::pair::mip::{check_chain, check_driver, driver_chain};
use crate::params::mip::{chain_sizes, full_levels, Level};
use crate::reference::mip as reference;
use crate::texture::{parse_dims, Format, Texture2D, Volume};

/// Arguments of `texmap mip`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// An image file (PNG, JPEG), a raw volume (with `--dims WxHxD`), or `procedural:NAME`
    /// (2D: checker, uv-grid, texel-grid; with `--dims WxHxD`: checker, sphere, rgb-cube,
    /// random).
    pub input: String,
    /// Size: `WxH` for a procedural texture, `WxHxD` for a volume (raw or procedural).
    #[arg(long)]
    pub dims: Option<String>,
    /// Texel format: rgba8, rgba8-srgb, r32f, rgba32f, r8 (volumes).
    #[arg(long, default_value = "rgba8")]
    pub format: String,
    /// Number of levels, base included (default: the full chain down to 1x1(x1)); more than the
    /// full chain is an error naming the maximum.
    #[arg(long)]
    pub levels: Option<u32>,
    /// Output folder: level-K.png (2D 8-bit) and chain.png, or level-K.raw (volumes, floats; x
    /// fastest, then y, then z, little endian).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// gpu (GLSL compute), cpu (the reference) or driver (vkCmdBlitImage, linear filter),
    /// default gpu. With --compare, a comma-separated list restricts the comparison to those
    /// backends (default: all three); the levels written are the first one's.
    #[arg(long, value_enum, value_delimiter = ',')]
    pub backend: Vec<super::SamplerBackend>,
    /// Run every backend (or those of --backend) and print each one's verdict against the CPU
    /// reference (computed as the judge even when cpu is not listed).
    #[arg(long)]
    pub compare: bool,
}

/// The base level the arguments describe, before it is built: its extent, whether the input is
/// a volume (raw or procedural), and the `--dims` given.
fn base_size(args: &Args, format: Format) -> Result<([u32; 3], bool)> {
    let dims = match &args.dims {
        None => None,
        Some(s) => Some(match s.split('x').count() {
            2 => {
                let d = parse_dims(s, 2).context("--dims").map_err(usage)?;
                [d[0], d[1], 1]
            }
            _ => {
                let d = parse_dims(s, 3).context("--dims").map_err(usage)?;
                [d[0], d[1], d[2]]
            }
        }),
    };
    let volume = format == Format::R8
        || dims.is_some_and(|d| d[2] > 1)
        || (!args.input.starts_with("procedural:") && args.input.ends_with(".raw"));
    if volume {
        let d = dims.ok_or_else(|| usage(anyhow::anyhow!("a volume needs --dims WxHxD")))?;
        super::check_volume_format(format)?;
        crate::texture::check_extent("--dims", &d, crate::texture::CPU_MAX_3D).map_err(usage)?;
        return Ok((d, true));
    }
    let (w, h) = match (args.input.strip_prefix("procedural:"), dims) {
        (Some(_), Some(d)) => {
            crate::texture::check_extent("--dims", &d[..2], crate::texture::CPU_MAX_2D)
                .map_err(usage)?;
            (d[0], d[1])
        }
        (Some(_), None) => Texture2D::planned_size(&args.input)?,
        (None, Some(_)) => {
            return Err(usage(anyhow::anyhow!(
                "--dims {}: for procedural inputs and raw volumes; the image file {} has its \
                 own size",
                args.dims.as_deref().unwrap_or(""),
                args.input
            )))
        }
        (None, None) => Texture2D::planned_size(&args.input)?,
    };
    Ok(([w, h, 1], false))
}

/// Builds the base level of `size` (from [`base_size`]); the texels move into the level.
fn base_level(args: &Args, format: Format, size: [u32; 3], volume: bool) -> Result<Level> {
    if volume {
        let v = super::open_spec(&args.input, || Volume::open(&args.input, size, format))?;
        return Ok(Level {
            size: v.size,
            format: v.format,
            data: v.data,
        });
    }
    let tex = match (args.input.strip_prefix("procedural:"), &args.dims) {
        (Some(name), Some(_)) => {
            Texture2D::procedural(&format!("{name}:{}x{}", size[0], size[1]), format)
                .map_err(usage)?
        }
        (Some(name), None) => Texture2D::procedural(name, format).map_err(usage)?,
        _ => Texture2D::load(Path::new(&args.input), format)?,
    };
    Ok(Level {
        size: [tex.width, tex.height, 1],
        format: tex.format,
        data: tex.data,
    })
}

/// What `texmap mip` needs, in bytes, for a base of `size` with `levels` levels on `backends`
/// (`png`: 2D 8-bit output), counted from the code's buffers:
/// - host: the base level (and, for an image file, its decoding at 32 bytes a pixel, as
///   [`crate::texture::open_image`] counts it); each backend's chain held whole (the CPU's,
///   the GPU's read back, the driver's read back) and the GPU op's padded copy of the base;
///   with `--compare`, one level's comparison at a time (level 1, the largest compared: the two
///   fields, the bounds and the reference step, 8 fields of f64 per channel, 16 bytes a texel
///   more for the mask, excess and magnitudes); writing PNGs, a level's image copy and
///   chain.png (twice the base's width);
/// - device: per GPU backend the whole chain, a staging copy of the base and one of the chain
///   read back.
fn estimate(
    size: [u32; 3],
    format: Format,
    levels: u32,
    backends: &[&str],
    compare: bool,
    image_file: bool,
    png: bool,
) -> Result<crate::budget::Estimate> {
    use crate::texture::texel_bytes_of;
    let sizes = chain_sizes(size, levels)
        .context("--levels")
        .map_err(usage)?;
    let base = texel_bytes_of(&size, format);
    let chain = sizes
        .iter()
        .fold(0u64, |n, s| n.saturating_add(texel_bytes_of(s, format)));
    let n = |k: usize| k as u64;
    let gpu_backends = n(backends.iter().filter(|b| **b != "cpu").count());
    let mut host = base
        .saturating_add(chain.saturating_mul(n(backends.len())))
        .saturating_add(if backends.contains(&"gpu") { base } else { 0 });
    if image_file {
        host = host.saturating_add(texel_bytes_of(&size[..2], Format::R8).saturating_mul(32));
    }
    if compare {
        let l1 = sizes.get(1).copied().unwrap_or(size);
        let texels = texel_bytes_of(&l1, Format::R8);
        // 8-bit: the two fields, the reference step and a sanity bound's (4); floats: the
        // fields, the bounds, the values, errors and magnitudes (8).
        let fields = if format.is_8bit() { 4 } else { 8 };
        let per = fields * 8 * format.channels() as u64 + 16;
        host = host.saturating_add(texels.saturating_mul(per));
    }
    if png {
        host = host.saturating_add(base.saturating_mul(3));
    }
    // The device's levels: an RGBA8 chain on images has rows padded to whole groups of four
    // texels (up to 4x a one-texel-wide level's bytes).
    let padded = |s: &[u32; 3]| {
        let mut s = *s;
        if format == Format::Rgba8 {
            s[0] = s[0].div_ceil(4).saturating_mul(4);
        }
        texel_bytes_of(&s, format)
    };
    let device_chain = sizes.iter().fold(0u64, |n, s| n.saturating_add(padded(s)));
    let device =
        gpu_backends.saturating_mul(device_chain.saturating_mul(2).saturating_add(padded(&size)));
    Ok(crate::budget::Estimate { host, device })
}

fn extent_text(l: &Level, volume: bool) -> String {
    let [w, h, d] = l.size;
    if volume {
        format!("{w}x{h}x{d}")
    } else {
        format!("{w}x{h}")
    }
}

/// Writes the levels: PNGs and a side-by-side chain.png for 2D 8-bit formats, raw files else.
pub fn write_levels(out: &Path, levels: &[Level], volume: bool) -> Result<()> {
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let png = !volume && matches!(levels[0].format, Format::Rgba8 | Format::Rgba8Srgb);
    for (k, l) in levels.iter().enumerate() {
        if png {
            let img = image::RgbaImage::from_raw(l.size[0], l.size[1], l.data.clone())
                .context("level bytes")?;
            let p = out.join(format!("level-{k}.png"));
            crate::texture::save_image(&img, &p)?;
        } else {
            let p = out.join(format!("level-{k}.raw"));
            std::fs::write(&p, &l.data).with_context(|| format!("cannot write {}", p.display()))?;
        }
    }
    if png {
        let p = out.join("chain.png");
        crate::texture::save_image(&reference::chain_image(levels), &p)?;
    }
    Ok(())
}

/// Each GPU backend's chain of `levels` levels of `base`, in order: the first backend's kept
/// (the one written), and with `compare` each one checked against the reference chain `cpu`
/// as soon as it is made (verdicts only: one level's fields at a time).
#[allow(clippy::type_complexity)]
fn run_backends(
    gpu: Option<&crate::gpu::Gpu>,
    backends: &[super::SamplerBackend],
    compare: bool,
    base: &Level,
    levels: u32,
    cpu: Option<&Vec<Level>>,
) -> Result<(Option<Vec<Level>>, Vec<(&'static str, CaseResult)>)> {
    use super::SamplerBackend as B;
    let mut main = None;
    let mut verdicts = Vec::new();
    for &b in backends.iter().filter(|b| **b != B::Cpu) {
        let g = gpu.context("a GPU for the GPU backends")?;
        let chain = match b {
            B::Gpu => {
                let (l, ns) = op::generate(g, base, levels).map_err(super::op_error)?;
                log::info!("GLSL mip chain: {:.3} ms GPU time", ns * 1e-6);
                l
            }
            B::Driver => {
                let (l, ns) = driver_chain(g, base, levels).map_err(super::classify)?;
                log::info!("vkCmdBlitImage chain: {:.3} ms GPU time", ns * 1e-6);
                l
            }
            B::Cpu => unreachable!("the reference ran before the loop"),
        };
        if compare {
            let mut r = CaseResult::lean();
            match b {
                B::Gpu => check_chain(
                    &mut r,
                    "GPU mip.comp",
                    &chain,
                    cpu.context("the reference did not run")?,
                )?,
                _ => check_driver(&mut r, &chain)?,
            }
            verdicts.push((b.name(), r));
        }
        if b == backends[0] {
            main = Some(chain);
        }
    }
    Ok((main, verdicts))
}

/// Prints each backend's verdict against the reference with its checks and notes; a failure
/// of any is the command's.
fn print_verdicts(verdicts: Vec<(&str, CaseResult)>) -> Result<Outcome> {
    let mut outcome = Outcome::Success;
    for (name, r) in verdicts {
        let ok = r.checks.iter().all(|c| c.comparison.passed);
        outln!("{name} vs cpu: {}", if ok { "PASS" } else { "FAIL" })?;
        for c in &r.checks {
            outln!("  {}", c.comparison)?;
        }
        for n in &r.notes {
            outln!("  note: {n}")?;
        }
        if !ok {
            outcome = Outcome::Failure;
        }
    }
    Ok(outcome)
}

/// Runs `texmap mip`. Everything is sized before the base level is built: its extent against
/// the CPU's and the device's limits (usage errors), the whole job against the memory budget.
pub fn run(args: &Args, ctx: &CliCtx) -> Result<Outcome> {
    use super::SamplerBackend as B;
    let format: Format = args.format.parse().context("--format").map_err(usage)?;
    let backends = super::sampler_backends(&args.backend, args.compare)?;
    let (size, volume_input) = base_size(args, format)?;
    let volume = size[2] > 1 || format == Format::R8;
    let levels = args.levels.unwrap_or_else(|| full_levels(size));
    chain_sizes(size, levels)
        .context("--levels")
        .map_err(usage)?;
    let gpu = if backends.iter().any(|b| *b != B::Cpu) {
        Some(ctx.gpu()?)
    } else {
        None
    };
    if let Some(g) = &gpu {
        let (limit, which) = if size[2] == 1 {
            (g.info().max_image_dimension_2d, "maxImageDimension2D")
        } else {
            (g.info().max_image_dimension_3d, "maxImageDimension3D")
        };
        crate::texture::check_extent(
            &format!("{} ({which} of {})", args.input, g.info().name),
            &size,
            limit,
        )
        .map_err(usage)?;
    }
    // The output is the first backend's; under --compare the reference judges every other
    // backend, whether or not cpu is listed, so it runs first and each other chain is checked
    // as soon as it is made and kept only when it is the one written.
    let first = backends[0];
    let mut names: Vec<&str> = backends.iter().map(|b| b.name()).collect();
    if args.compare && !backends.contains(&B::Cpu) {
        names.push("cpu");
    }
    let png = !volume && matches!(format, Format::Rgba8 | Format::Rgba8Srgb);
    let image_file = !volume_input && !args.input.starts_with("procedural:");
    let [w, h, d] = size;
    ctx.check_memory(
        &format!(
            "mip {} ({w}x{h}x{d} {format}, {levels} levels, {})",
            args.input,
            names.join("+")
        ),
        estimate(size, format, levels, &names, args.compare, image_file, png)?,
        gpu.as_ref(),
    )?;
    let base = base_level(args, format, size, volume_input)?;
    let cpu = (args.compare || first == B::Cpu).then(|| reference::chain(&base, levels));
    let (main, verdicts) = run_backends(
        gpu.as_ref(),
        &backends,
        args.compare,
        &base,
        levels,
        cpu.as_ref(),
    )?;
    let main = match (first, &main) {
        (B::Cpu, _) => cpu.as_ref().context("the reference did not run")?,
        (_, Some(m)) => m,
        _ => anyhow::bail!("the chosen backend did not run"),
    };
    write_levels(&args.out, main, volume)?;
    for (k, l) in main.iter().enumerate() {
        outln!("level {k} {}", extent_text(l, volume))?;
    }
    let outcome = print_verdicts(verdicts)?;
    if let Some(g) = &gpu {
        ctx.check_validation(g)?;
    }
    Ok(outcome)
}
