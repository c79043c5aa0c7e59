//! `texmap compare A B`: the harness on two image files.

use std::path::PathBuf;

use anyhow::{bail, Context, Result};

use super::{CliCtx, Outcome};
use crate::compare::{compare, heatmap_image, mask_image, Field, Tolerance};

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
    /// `exact`, `lsb:N` (N steps of 1/255) or `abs:EPS` (in normalised units).
    #[arg(long, default_value = "exact")]
    pub tolerance: String,
}

/// Parses `exact`, `lsb:N`, `abs:EPS`.
pub fn parse_tolerance(s: &str) -> Result<Tolerance> {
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
            quantum: 1.0 / 255.0,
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

fn load(path: &PathBuf) -> Result<Field> {
    let img =
        image::open(path).with_context(|| format!("{}: not a readable image", path.display()))?;
    Ok(Field::from_image(&img))
}

/// Runs `texmap compare`.
pub fn run(args: &Args, _ctx: &CliCtx) -> Result<Outcome> {
    let tol = parse_tolerance(&args.tolerance).map_err(super::usage)?;
    let (a, b) = (load(&args.a)?, load(&args.b)?);
    let what = format!("{} vs {}", args.a.display(), args.b.display());
    let cmp = compare(&what, &a, &b, &tol)?;
    println!("{cmp}");
    if let Some(out) = &args.diff {
        mask_image(&cmp)
            .save(out)
            .with_context(|| format!("cannot write {}", out.display()))?;
        let stem = out.file_stem().and_then(|s| s.to_str()).unwrap_or("diff");
        let heat = out.with_file_name(format!("{stem}-heatmap.png"));
        heatmap_image(&cmp)
            .save(&heat)
            .with_context(|| format!("cannot write {}", heat.display()))?;
    }
    Ok(if cmp.passed {
        Outcome::Success
    } else {
        Outcome::Failure
    })
}
