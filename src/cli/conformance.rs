//! `texmap conformance`: the registered cases, selected by filter, shard and expectations, a line
//! each (or a progress bar on a terminal), a summary, and the reports: `report.txt`,
//! `report.json`, `--junit FILE`, `--html` (`index.html`), with the evidence of failures.

use std::io::IsTerminal;
use std::path::PathBuf;

use anyhow::{Context, Result};

use super::{CliCtx, Outcome};
use crate::cases;
use crate::conformance::{self, Expectations, RunOptions, Shard, Summary, Verdict};

/// Arguments of `texmap conformance`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Only cases whose name contains PATTERN (`*` matches anything).
    #[arg(long, value_name = "PATTERN")]
    pub filter: Option<String>,
    /// Print the matching case names (after --shard and skips), one a line, and run nothing.
    #[arg(long)]
    pub list: bool,
    /// Run the K-th of N deterministic shares of the matching cases (1-based): case i of the
    /// matching list runs when i mod N = K - 1, so the N shards partition it on any machine.
    #[arg(long, value_name = "K/N")]
    pub shard: Option<Shard>,
    /// A baseline: one `PATTERN fail|flake|skip  # reason` a line (PATTERN a glob over the whole
    /// case name; the first matching rule decides). An expected failure does not fail the run,
    /// a flake is retried, a skip is not run; an expected failure that passes is reported.
    #[arg(long, value_name = "FILE")]
    pub expectations: Option<PathBuf>,
    /// Extra tries for a case the expectations mark as a flake (0 to 100); it passes if any try
    /// passes.
    #[arg(long, value_name = "N", default_value_t = 2,
          value_parser = clap::value_parser!(u32).range(0..=super::MAX_FLAKE_RETRIES as i64))]
    pub flake_retries: u32,
    /// An unexpected pass (a case expected to fail that passes) fails the run, and so does an
    /// expectations rule that matches no case (without it, a warning).
    #[arg(long)]
    pub strict: bool,
    /// Write JUnit XML here (a testcase per case with its time; the failing check and its
    /// evidence files; skipped).
    #[arg(long, value_name = "FILE")]
    pub junit: Option<PathBuf>,
    /// Write index.html into the report folder: rows sort by name, verdict or time, and each
    /// failure shows its GPU image, reference, error mask and heatmap.
    #[arg(long)]
    pub html: bool,
    /// Write report.json, report.txt and the evidence of failures here.
    #[arg(long, value_name = "DIR", default_value = "texmap-out/conformance")]
    pub report: PathBuf,
    /// Print every check of passing cases too.
    #[arg(long)]
    pub details: bool,
}

/// Runs `texmap conformance`.
pub fn run(args: &Args, ctx: &CliCtx) -> Result<Outcome> {
    let filter = args.filter.as_deref().unwrap_or("");
    let expectations = match &args.expectations {
        Some(p) => Expectations::load(p).map_err(|e| super::usage(e.into()))?,
        None => Expectations::default(),
    };
    if let Some(path) = &args.expectations {
        // Against every registered case, not the filtered ones: a baseline serves the whole suite.
        let all = cases::all();
        let names: Vec<&str> = all.iter().map(|c| c.name.as_str()).collect();
        let unmatched = expectations.unmatched(&names);
        for r in &unmatched {
            let expect = format!("{:?}", r.expect).to_lowercase();
            eprintln!(
                "{}: {}:{}: rule {:?} ({expect}) matches no case",
                if args.strict { "error" } else { "warning" },
                path.display(),
                r.line,
                r.pattern,
            );
        }
        if args.strict && !unmatched.is_empty() {
            anyhow::bail!(
                "{} rule(s) of {} match no case (--strict); `texmap conformance --list` names \
                 every case",
                unmatched.len(),
                path.display()
            );
        }
    }
    let mut list = cases::matching(filter);
    if list.is_empty() {
        return Err(super::usage(anyhow::anyhow!(
            "--filter {filter:?} matches no case"
        )));
    }
    if let Some(shard) = args.shard {
        list = shard.select(list);
    }
    if args.list {
        let skipped = |name: &str| {
            expectations
                .rule_for(name)
                .is_some_and(|r| r.expect == conformance::Expect::Skip)
        };
        for c in list.iter().filter(|c| !skipped(&c.name)) {
            outln!("{}", c.name)?;
        }
        return Ok(Outcome::Success);
    }
    let mut gpu = ctx.gpu()?;
    std::fs::create_dir_all(&args.report)
        .with_context(|| format!("cannot create report folder {}", args.report.display()))?;
    let evidence = args.report.join("evidence");
    let opts = RunOptions {
        expectations,
        flake_retries: args.flake_retries,
    };
    let bar = std::io::stdout().is_terminal().then(|| {
        let b = indicatif::ProgressBar::new(list.len() as u64);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{bar:40} {pos}/{len} cases, {elapsed} elapsed, ~{eta} left  {msg}",
            )
            .expect("a valid template"),
        );
        b
    });
    let details = args.details;
    // The runner's callback returns nothing: the first failed write to stdout is kept and
    // returned once the run ends.
    let mut out_err: Option<anyhow::Error> = None;
    let mut reopen = || ctx.gpu();
    let outcomes = conformance::run(&mut gpu, &mut reopen, &list, &opts, &evidence, |o| {
        let quiet = o.verdict != Verdict::Fail && !details;
        let text = match (&o.report, quiet) {
            (Some(r), false) => format!("{}\n    {}", o.line(), r.text().replace('\n', "\n    ")),
            _ => o.line(),
        };
        match &bar {
            Some(b) => {
                if !quiet {
                    b.println(text);
                }
                b.set_message(o.name.clone());
                b.inc(1);
            }
            None => {
                if out_err.is_none() {
                    out_err = outln!("{text}").err();
                }
            }
        }
    });
    if let Some(e) = out_err {
        return Err(e);
    }
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    let summary = Summary::of(&outcomes);
    let title = format!(
        "texmap conformance on {}{}{}",
        gpu.info().name,
        if filter.is_empty() {
            String::new()
        } else {
            format!(", filter {filter:?}")
        },
        args.shard
            .map(|s| format!(", shard {}/{}", s.index, s.count))
            .unwrap_or_default()
    );
    let line = summary.line();
    outln!("{line}")?;
    let text: Vec<String> = outcomes
        .iter()
        .map(|o| match &o.report {
            Some(r) => format!("{}\n    {}", o.line(), r.text().replace('\n', "\n    ")),
            None => o.line(),
        })
        .collect();
    let write = |path: PathBuf, contents: String| {
        std::fs::write(&path, contents).with_context(|| format!("cannot write {}", path.display()))
    };
    write(
        args.report.join("report.txt"),
        format!("{title}\n{}\n{line}\n", text.join("\n")),
    )?;
    write(
        args.report.join("report.json"),
        serde_json::to_string_pretty(&serde_json::json!({
            "device": gpu.info(),
            "filter": filter,
            "shard": args.shard.map(|s| format!("{}/{}", s.index, s.count)),
            "summary": summary,
            "cases": outcomes,
        }))?,
    )?;
    if let Some(path) = &args.junit {
        write(
            path.clone(),
            conformance::junit::document(&title, &outcomes, args.strict),
        )?;
    }
    if args.html {
        let page = conformance::html::page(&title, &outcomes, args.strict, &args.report);
        write(args.report.join("index.html"), page)?;
        outln!("report: {}", args.report.join("index.html").display())?;
    } else if !summary.ok(args.strict) {
        outln!("report and evidence: {}", args.report.display())?;
    }
    ctx.check_validation(&gpu)?;
    Ok(if summary.ok(args.strict) {
        Outcome::Success
    } else {
        Outcome::Failure
    })
}
