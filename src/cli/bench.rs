//! `texmap bench`: every benchmark against its anchor, in one run.

use anyhow::Result;

use super::{CliCtx, Outcome};
use crate::bench::{self, BenchOpts};

/// Arguments of `texmap bench`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Repetitions per measurement (5 to 1000).
    #[arg(long, default_value_t = 7,
          value_parser = clap::value_parser!(u32).range(5..=super::MAX_RUNS as i64))]
    pub runs: u32,
    /// Smaller problem sizes.
    #[arg(long)]
    pub quick: bool,
    /// Only benchmarks whose printed name contains this (case-insensitive); one that matches
    /// none is an error listing the names.
    #[arg(long)]
    pub filter: Option<String>,
    /// Print JSON at the end.
    #[arg(long)]
    pub json: bool,
}

/// Runs `texmap bench`.
pub fn run(args: &Args, ctx: &CliCtx) -> Result<Outcome> {
    let opts = BenchOpts {
        runs: args.runs as usize,
        quick: args.quick,
        filter: args.filter.clone(),
    };
    let names = bench::names(&opts);
    if let Some(f) = &args.filter {
        if !names.iter().any(|n| opts.wants(n)) {
            return Err(super::usage(anyhow::anyhow!(
                "--filter {f:?} matches no benchmark; the benchmarks are:\n  {}",
                names.join("\n  ")
            )));
        }
    }
    let gpu = ctx.gpu()?;
    // Ratios depend on the CPU model: the header names the machine, as the JSON does.
    let machine = bench::Machine::probe(&gpu);
    outln!(
        "texmap bench: {} (median [min..max] of {} runs; ratios are the figure of merit)",
        machine.text(),
        opts.runs
    )?;
    let rows = bench::run(&gpu, &opts, |row| outln!("{}", row.text()))?;
    if args.json {
        let report = serde_json::json!({ "machine": machine, "rows": rows });
        outln!("{}", serde_json::to_string_pretty(&report)?)?;
    }
    ctx.check_validation(&gpu)?;
    Ok(Outcome::Success)
}
