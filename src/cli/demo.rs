//! `texmap demo`: the main job.

use std::path::PathBuf;

use anyhow::Result;

use super::{CliCtx, Outcome};

/// Arguments of `texmap demo`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Output folder for the figures and index.html.
    #[arg(long, default_value = "texmap-out/demo")]
    pub out: PathBuf,
}

/// Runs `texmap demo`.
pub fn run(args: &Args, ctx: &CliCtx) -> Result<Outcome> {
    let gpu = ctx.gpu()?;
    // The figures report GPU milliseconds.
    gpu.set_timestamps(true);
    let figures = crate::demo::run(&gpu, &args.out)?;
    outln!(
        "{:<34} {:<7} {:>9}  {}",
        "figure",
        "verdict",
        "GPU ms",
        "max |GPU - CPU|"
    )?;
    let mut failed = 0;
    for f in &figures {
        let (verdict, err) = match &f.comparison {
            Some(c) => {
                if !c.passed {
                    failed += 1;
                }
                let m = c.max_abs.iter().copied().fold(0.0f64, f64::max);
                (if c.passed { "PASS" } else { "FAIL" }, format!("{m:.3e}"))
            }
            None => ("-", "-".into()),
        };
        let ms = f
            .gpu_ms
            .map(|m| format!("{m:.2}"))
            .unwrap_or_else(|| "-".into());
        outln!("{:<34} {:<7} {:>9}  {}", f.id, verdict, ms, err)?;
    }
    outln!(
        "{} figures, {} failed; open {}",
        figures.len(),
        failed,
        args.out.join("index.html").display()
    )?;
    ctx.check_validation(&gpu)?;
    Ok(if failed == 0 {
        Outcome::Success
    } else {
        Outcome::Failure
    })
}
