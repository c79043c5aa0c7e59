//! `texmap mip`: a mip chain of a 2D texture or a volume with the GLSL compute chain, the CPU
//! reference or the driver's `vkCmdBlitImage` chain; writes the levels and, with `--compare`,
//! the verdict per backend pair.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};

use super::{usage, CliCtx, Outcome};
use crate::cases::mip::{check_chain, check_driver, driver_chain};
use crate::cases::CaseResult;
use crate::gpu::ops::mip as op;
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

/// Loads the base level the arguments describe.
fn base_level(args: &Args, format: Format) -> Result<Level> {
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
        let vol = super::open_spec(&args.input, || Volume::open(&args.input, d, format))?;
        return Ok(Level::from_volume(&vol));
    }
    let tex = match (args.input.strip_prefix("procedural:"), dims) {
        (Some(name), Some(d)) => {
            crate::texture::check_extent("--dims", &d[..2], crate::texture::CPU_MAX_2D)
                .map_err(usage)?;
            Texture2D::procedural(&format!("{name}:{}x{}", d[0], d[1]), format).map_err(usage)?
        }
        (Some(name), None) => Texture2D::procedural(name, format).map_err(usage)?,
        (None, Some(_)) => {
            return Err(usage(anyhow::anyhow!(
                "--dims {}: for procedural inputs and raw volumes; the image file {} has its \
                 own size",
                args.dims.as_deref().unwrap_or(""),
                args.input
            )))
        }
        (None, None) => Texture2D::load(Path::new(&args.input), format)?,
    };
    Ok(Level::from_texture(&tex))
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
        crate::texture::save_image(&chain_image(levels), &p)?;
    }
    Ok(())
}

/// The levels of a 2D RGBA8 chain side by side, top-aligned, 2 transparent pixels apart.
pub fn chain_image(levels: &[Level]) -> image::RgbaImage {
    let gap = 2;
    let width: u32 = levels.iter().map(|l| l.size[0] + gap).sum::<u32>() - gap;
    let mut img = image::RgbaImage::new(width, levels[0].size[1]);
    let mut x0 = 0;
    for l in levels {
        for y in 0..l.size[1] {
            for x in 0..l.size[0] {
                let o = ((y * l.size[0] + x) * 4) as usize;
                img.put_pixel(x0 + x, y, image::Rgba(l.data[o..o + 4].try_into().unwrap()));
            }
        }
        x0 += l.size[0] + gap;
    }
    img
}

/// Runs `texmap mip`.
pub fn run(args: &Args, ctx: &CliCtx) -> Result<Outcome> {
    use super::SamplerBackend as B;
    let format: Format = args.format.parse().context("--format").map_err(usage)?;
    let backends = super::sampler_backends(&args.backend, args.compare)?;
    let base = base_level(args, format)?;
    let volume = base.size[2] > 1 || format == Format::R8;
    let levels = args.levels.unwrap_or_else(|| full_levels(base.size));
    chain_sizes(base.size, levels)
        .context("--levels")
        .map_err(usage)?;
    let gpu = if backends.iter().any(|b| *b != B::Cpu) {
        Some(ctx.gpu()?)
    } else {
        None
    };
    let mut runs: Vec<(B, Vec<Level>)> = Vec::new();
    for &b in &backends {
        let chain = match b {
            B::Gpu => {
                let (l, ns) =
                    op::generate(gpu.as_ref().unwrap(), &base, levels).map_err(super::op_error)?;
                log::info!("GLSL mip chain: {:.3} ms GPU time", ns * 1e-6);
                l
            }
            B::Driver => {
                let (l, ns) =
                    driver_chain(gpu.as_ref().unwrap(), &base, levels).map_err(super::classify)?;
                log::info!("vkCmdBlitImage chain: {:.3} ms GPU time", ns * 1e-6);
                l
            }
            B::Cpu => reference::chain(&base, levels),
        };
        runs.push((b, chain));
    }
    // The output is the first backend's (the one given, or gpu).
    let main = &runs.first().context("no backend ran")?.1;
    write_levels(&args.out, main, volume)?;
    for (k, l) in main.iter().enumerate() {
        outln!("level {k} {}", extent_text(l, volume))?;
    }
    let mut outcome = Outcome::Success;
    if args.compare {
        // The reference judges every other backend, whether or not cpu is listed.
        let own;
        let cpu = match runs.iter().find(|r| r.0 == B::Cpu) {
            Some(r) => &r.1,
            None => {
                own = reference::chain(&base, levels);
                &own
            }
        };
        let mut pairs = Vec::new();
        for (b, chain) in &runs {
            let mut r = CaseResult::new();
            match b {
                B::Gpu => check_chain(&mut r, "GPU mip.comp", chain, cpu)?,
                B::Driver => check_driver(&mut r, chain)?,
                B::Cpu => continue,
            }
            pairs.push((b.name(), r));
        }
        for (name, r) in pairs {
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
    }
    if let Some(g) = &gpu {
        ctx.check_validation(g)?;
    }
    Ok(outcome)
}
