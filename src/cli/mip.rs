//! `texmap mip`: a mip chain of a 2D texture or a volume with the GLSL compute chain, the CPU
//! reference or the driver's `vkCmdBlitImage` chain; writes the levels and, with `--compare`,
//! the verdict per backend pair.

use std::path::{Path, PathBuf};

use anyhow::{bail, ensure, Context, Result};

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
    /// gpu (GLSL compute), cpu (the reference) or driver (vkCmdBlitImage, linear filter).
    #[arg(long, default_value = "gpu")]
    pub backend: String,
    /// Run every backend and print the verdict per pair.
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
        return Ok(Level::from_volume(&Volume::open(&args.input, d, format)?));
    }
    let tex = match (args.input.strip_prefix("procedural:"), dims) {
        (Some(name), Some(d)) => {
            Texture2D::procedural(&format!("{name}:{}x{}", d[0], d[1]), format)?
        }
        (Some(name), None) => Texture2D::procedural(name, format)?,
        (None, Some(_)) => {
            bail!("--dims is for procedural inputs and raw volumes; an image file has its own size")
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
            img.save(&p)
                .with_context(|| format!("cannot write {}", p.display()))?;
        } else {
            let p = out.join(format!("level-{k}.raw"));
            std::fs::write(&p, &l.data).with_context(|| format!("cannot write {}", p.display()))?;
        }
    }
    if png {
        let p = out.join("chain.png");
        chain_image(levels)
            .save(&p)
            .with_context(|| format!("cannot write {}", p.display()))?;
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
    let format: Format = args.format.parse().context("--format").map_err(usage)?;
    ensure!(
        matches!(args.backend.as_str(), "gpu" | "cpu" | "driver"),
        usage(anyhow::anyhow!(
            "--backend {:?}: expected gpu, cpu or driver",
            args.backend
        ))
    );
    let base = base_level(args, format)?;
    let volume = base.size[2] > 1 || format == Format::R8;
    let levels = args.levels.unwrap_or_else(|| full_levels(base.size));
    chain_sizes(base.size, levels)
        .context("--levels")
        .map_err(usage)?;
    let backends: Vec<&str> = if args.compare {
        vec!["gpu", "cpu", "driver"]
    } else {
        vec![args.backend.as_str()]
    };
    let gpu = if backends.iter().any(|b| *b != "cpu") {
        Some(ctx.gpu()?)
    } else {
        None
    };
    let mut runs: Vec<(&str, Vec<Level>)> = Vec::new();
    for b in &backends {
        let chain = match *b {
            "gpu" => {
                let (l, ns) = op::generate(gpu.as_ref().unwrap(), &base, levels)?;
                log::info!("GLSL mip chain: {:.3} ms GPU time", ns * 1e-6);
                l
            }
            "driver" => {
                let (l, ns) = driver_chain(gpu.as_ref().unwrap(), &base, levels)?;
                log::info!("vkCmdBlitImage chain: {:.3} ms GPU time", ns * 1e-6);
                l
            }
            _ => reference::chain(&base, levels),
        };
        runs.push((b, chain));
    }
    let main = &runs
        .iter()
        .find(|r| r.0 == args.backend)
        .context("the chosen backend did not run")?
        .1;
    write_levels(&args.out, main, volume)?;
    for (k, l) in main.iter().enumerate() {
        println!("level {k} {}", extent_text(l, volume));
    }
    let mut outcome = Outcome::Success;
    if args.compare {
        let cpu = &runs.iter().find(|r| r.0 == "cpu").unwrap().1;
        let mut pairs = Vec::new();
        for (name, chain) in &runs {
            let mut r = CaseResult::new();
            match *name {
                "gpu" => check_chain(&mut r, "GPU mip.comp", chain, cpu)?,
                "driver" => check_driver(&mut r, chain)?,
                _ => continue,
            }
            pairs.push((*name, r));
        }
        for (name, r) in pairs {
            let ok = r.checks.iter().all(|c| c.comparison.passed);
            println!("{name} vs cpu: {}", if ok { "PASS" } else { "FAIL" });
            for c in &r.checks {
                println!("  {}", c.comparison);
            }
            for n in &r.notes {
                println!("  note: {n}");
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
