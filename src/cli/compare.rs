//! `texmap compare A B`: the harness on two image files.

use std::path::PathBuf;

use anyhow::{bail, Context, Result};

use super::{CliCtx, Outcome};
use crate::compare::{compare, heatmap_image, image_bits, mask_image, Field, Tolerance};

/// Arguments of `texmap compare`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// First image (e.g. the GPU result).
    pub a: PathBuf,
    /// Second image (e.g. the reference).
    pub b: PathBuf,
    /// Write the error mask here (and the heatmap beside it as NAME-heatmap.png).
    #[arg(long, value_name = "OUT.png")]
    pub diff: Option<PathBuf>,
    /// `exact`, `lsb:N` (N steps of the files' least significant bit: 1/255 for 8-bit files,
    /// 1/65535 for 16-bit ones) or `abs:EPS` (in normalised units). Files are compared at their
    /// own bit depth.
    #[arg(long, default_value = "exact")]
    pub tolerance: String,
}

/// Parses `exact`, `lsb:N`, `abs:EPS` (LSBs of 8-bit values).
pub fn parse_tolerance(s: &str) -> Result<Tolerance> {
    parse_tolerance_bits(s, 8)
}

/// Parses `exact`, `lsb:N`, `abs:EPS`, an LSB being one step of `bits`-bit values. A NaN,
/// infinite or negative allowance is refused: it would judge nothing.
pub fn parse_tolerance_bits(s: &str, bits: u32) -> Result<Tolerance> {
    let tol = parse_tolerance_inner(s, bits)?;
    if let Some(why) = tol.invalid() {
        bail!("tolerance {s:?}: {why}");
    }
    if let Tolerance::Abs { eps, .. } | Tolerance::Lsb { units: eps, .. } = &tol {
        if eps.is_infinite() {
            bail!("tolerance {s:?}: an infinite allowance judges nothing");
        }
    }
    Ok(tol)
}

fn parse_tolerance_inner(s: &str, bits: u32) -> Result<Tolerance> {
    let why = "given on the command line".to_string();
    if s == "exact" {
        return Ok(Tolerance::Exact);
    }
    if let Some(n) = s.strip_prefix("lsb:") {
        let units: f64 = n
            .parse()
            .with_context(|| format!("tolerance {s:?}: {n:?} is not a number"))?;
        // The quotient t/255 is rounded, so N steps measured in f64 can exceed N/255 by an ulp.
        return Ok(Tolerance::Lsb {
            units: units * (1.0 + 1e-12),
            quantum: 1.0 / ((1u64 << bits.min(16)) - 1) as f64,
            why,
        });
    }
    if let Some(e) = s.strip_prefix("abs:") {
        let eps: f64 = e
            .parse()
            .with_context(|| format!("tolerance {s:?}: {e:?} is not a number"))?;
        return Ok(Tolerance::Abs { eps, why });
    }
    bail!("unknown tolerance {s:?} (use exact, lsb:N or abs:EPS)")
}

fn load(path: &std::path::Path) -> Result<(Field, u32)> {
    let img = crate::texture::open_image(path)?;
    Ok((Field::from_image(&img), image_bits(&img)))
}

/// Runs `texmap compare`.
pub fn run(args: &Args, _ctx: &CliCtx) -> Result<Outcome> {
    // Checked before the files are read (bad usage first), then again at the files' depth.
    parse_tolerance(&args.tolerance).map_err(super::usage)?;
    let ((a, abits), (b, bbits)) = (load(&args.a)?, load(&args.b)?);
    let tol = parse_tolerance_bits(&args.tolerance, abits.max(bbits)).map_err(super::usage)?;
    let what = format!("{} vs {}", args.a.display(), args.b.display());
    let cmp = compare(&what, &a, &b, &tol)?;
    outln!("{cmp}")?;
    if let Some(out) = &args.diff {
        crate::texture::save_image(&mask_image(&cmp), out)?;
        let stem = out.file_stem().and_then(|s| s.to_str()).unwrap_or("diff");
        let heat = out.with_file_name(format!("{stem}-heatmap.png"));
        crate::texture::save_image(&heatmap_image(&cmp), &heat)?;
    }
    Ok(if cmp.passed {
        Outcome::Success
    } else {
        Outcome::Failure
    })
}
