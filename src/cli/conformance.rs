//! `texmap conformance`: the registered cases, a line each, a summary, a report folder.

use std::path::PathBuf;

use anyhow::{Context, Result};

use super::{CliCtx, Outcome};
use crate::cases;

/// Arguments of `texmap conformance`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Only cases whose name contains PATTERN (`*` matches anything).
    #[arg(long, value_name = "PATTERN")]
    pub filter: Option<String>,
    /// Write report.json, report.txt and the evidence of failures here.
    #[arg(long, value_name = "DIR", default_value = "texmap-out/conformance")]
    pub report: PathBuf,
    /// Print every check of passing cases too.
    #[arg(long)]
    pub details: bool,
}

/// Runs `texmap conformance`.
pub fn run(args: &Args, ctx: &CliCtx) -> Result<Outcome> {
    let gpu = ctx.gpu()?;
    let list = cases::matching(args.filter.as_deref().unwrap_or(""));
    if list.is_empty() {
        anyhow::bail!("no case matches {:?}", args.filter.as_deref().unwrap_or(""));
    }
    std::fs::create_dir_all(&args.report)
        .with_context(|| format!("cannot create report folder {}", args.report.display()))?;
    let evidence = args.report.join("evidence");
    let mut reports = Vec::new();
    for case in &list {
        let r = cases::run_case(&gpu, case, &evidence);
        if r.passed && !args.details {
            println!("PASS {} ({:.1} ms)", r.name, r.duration.as_secs_f64() * 1e3);
        } else {
            println!("{}", r.text());
        }
        reports.push(r);
    }
    let failed = reports.iter().filter(|r| !r.passed).count();
    let summary = format!(
        "{} passed, {} failed ({} cases on {})",
        reports.len() - failed,
        failed,
        reports.len(),
        gpu.info().name
    );
    println!("{summary}");
    let text: Vec<String> = reports.iter().map(|r| r.text()).collect();
    std::fs::write(
        args.report.join("report.txt"),
        format!("{}\n{summary}\n", text.join("\n")),
    )?;
    std::fs::write(
        args.report.join("report.json"),
        serde_json::to_string_pretty(&serde_json::json!({
            "device": gpu.info(),
            "cases": reports,
            "passed": reports.len() - failed,
            "failed": failed,
        }))?,
    )?;
    if failed > 0 {
        println!("report and evidence: {}", args.report.display());
    }
    ctx.check_validation(&gpu)?;
    Ok(if failed == 0 {
        Outcome::Success
    } else {
        Outcome::Failure
    })
}
