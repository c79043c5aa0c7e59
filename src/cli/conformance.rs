//! `texmap conformance`: the registered cases, selected by filter, shard and expectations, a line
//! each (or a progress bar on a terminal), a summary, and the reports: `report.txt`,
//! `report.json`, `--junit FILE`, `--html` (`index.html`), with the evidence of failures. With
//! `--device all` (or a comma list) the suite runs on each device in turn into one report.

use std::io::IsTerminal;
use std::path::PathBuf;

use anyhow::{anyhow, Context, Result};

use super::{usage, CliCtx, Outcome};
use crate::cases;
use crate::conformance::{self, DeviceRun, Expectations, RunOptions, Shard, Summary, Verdict};
use crate::gpu::GpuOptions;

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
    /// Write JUnit XML here (a testsuite per device, a testcase per case with its time and the
    /// device's label first in its classname; the failing check and its evidence files; skipped).
    #[arg(long, value_name = "FILE")]
    pub junit: Option<PathBuf>,
    /// Write index.html into the report folder: a verdict and time column per device, rows sort
    /// by name, verdict or time, and each failure shows its GPU image, reference, error mask and
    /// heatmap.
    #[arg(long)]
    pub html: bool,
    /// Write report.json, report.txt and the evidence of failures here.
    #[arg(long, value_name = "DIR", default_value = "texmap-out/conformance")]
    pub report: PathBuf,
    /// Print every check of passing cases too.
    #[arg(long)]
    pub details: bool,
}

/// Runs `texmap conformance`: the expectations checked, the cases selected (or listed), the
/// suite run on each target device, the reports written.
pub fn run(args: &Args, ctx: &CliCtx) -> Result<Outcome> {
    let filter = args.filter.as_deref().unwrap_or("");
    let expectations = match &args.expectations {
        Some(p) => Expectations::load(p).map_err(|e| super::usage(e.into()))?,
        None => Expectations::default(),
    };
    if let Some(path) = &args.expectations {
        check_rules(&expectations, path, args.strict)?;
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
    let targets = targets(ctx)?;
    std::fs::create_dir_all(&args.report)
        .with_context(|| format!("cannot create report folder {}", args.report.display()))?;
    let opts = RunOptions {
        expectations,
        flake_retries: args.flake_retries,
    };
    let several = targets.is_some();
    let targets = targets.unwrap_or_else(|| vec![Target::default()]);
    let mut runs = Vec::new();
    let mut validation = Vec::new();
    for t in &targets {
        run_target(
            t,
            several,
            args,
            ctx,
            &list,
            &opts,
            &mut runs,
            &mut validation,
        )?;
    }
    let summary = Summary::total(&runs.iter().map(|r| r.summary).collect::<Vec<_>>());
    write_reports(args, filter, &runs, &summary, several)?;
    if !validation.is_empty() {
        anyhow::bail!(
            "{} validation errors:\n  {}",
            validation.len(),
            validation.join("\n  ")
        );
    }
    Ok(if summary.ok(args.strict) {
        Outcome::Success
    } else {
        Outcome::Failure
    })
}

/// Warns of (with `strict`, refuses) the rules of the expectations file `path` that match no
/// case: against every registered case, not the filtered ones, since a baseline serves the
/// whole suite.
fn check_rules(expectations: &Expectations, path: &std::path::Path, strict: bool) -> Result<()> {
    let all = cases::all();
    let names: Vec<&str> = all.iter().map(|c| c.name.as_str()).collect();
    let unmatched = expectations.unmatched(&names);
    for r in &unmatched {
        let expect = format!("{:?}", r.expect).to_lowercase();
        eprintln!(
            "{}: {}:{}: rule {:?} ({expect}) matches no case",
            if strict { "error" } else { "warning" },
            path.display(),
            r.line,
            r.pattern,
        );
    }
    if strict && !unmatched.is_empty() {
        anyhow::bail!(
            "{} rule(s) of {} match no case (--strict); `texmap conformance --list` names \
             every case",
            unmatched.len(),
            path.display()
        );
    }
    Ok(())
}

/// Runs `list` on the target `t` (one of `several` or the only one), adding its run to
/// `runs` and what the validation layer said to `validation`.
#[allow(clippy::too_many_arguments)]
fn run_target(
    t: &Target,
    several: bool,
    args: &Args,
    ctx: &CliCtx,
    list: &[cases::Case],
    opts: &RunOptions,
    runs: &mut Vec<DeviceRun>,
    validation: &mut Vec<String>,
) -> Result<()> {
    // One device: the one `--device` names (`gpu_on(None)` would open the default).
    let spec = t.spec.clone().or_else(|| ctx.global.device.clone());
    let mut gpu = match ctx.gpu_on(spec.as_deref()) {
        Ok(g) => g,
        // One device of several that cannot run is that device's named failure; alone, it
        // is the command's error, as for every other command.
        Err(e) if several => {
            let label = t.label.clone().unwrap_or_default();
            let msg = format!("{e:#}");
            outln!("FAIL {label}: cannot run on this device: {msg}")?;
            runs.push(DeviceRun::failed(
                label,
                spec.unwrap_or_default(),
                t.info.clone(),
                msg,
            ));
            return Ok(());
        }
        Err(e) => return Err(e),
    };
    let label = t
        .label
        .clone()
        .unwrap_or_else(|| crate::gpu::slug(&gpu.info().driver_name));
    if several {
        outln!("== {label}: {}", gpu.info().name)?;
    }
    let evidence = if several {
        args.report.join("evidence").join(&label)
    } else {
        args.report.join("evidence")
    };
    let outcomes = run_on(&mut gpu, ctx, spec.as_deref(), list, opts, &evidence, args)?;
    // With --validation, what the layer said fails the command (as `check_validation`).
    validation.extend(gpu.take_validation_errors().into_iter().map(|e| {
        if several {
            format!("{label}: {e}")
        } else {
            e
        }
    }));
    runs.push(DeviceRun::ran(
        label,
        spec.unwrap_or_default(),
        gpu.info().clone(),
        outcomes,
    ));
    Ok(())
}

/// Prints the summary and writes `report.txt`, `report.json`, `--junit` and `--html` of
/// `runs` (`several` devices, or one).
fn write_reports(
    args: &Args,
    filter: &str,
    runs: &[DeviceRun],
    summary: &Summary,
    several: bool,
) -> Result<()> {
    let suffix = format!(
        "{}{}",
        if filter.is_empty() {
            String::new()
        } else {
            format!(", filter {filter:?}")
        },
        args.shard
            .map(|s| format!(", shard {}/{}", s.index, s.count))
            .unwrap_or_default()
    );
    let names: Vec<String> = runs.iter().map(|r| r.title()).collect();
    let title = format!("texmap conformance on {}{suffix}", names.join(", "));
    let line = summary.line();
    if several {
        for r in runs {
            outln!("{}: {}", r.label, r.summary.line())?;
        }
    }
    outln!("{line}")?;
    let write = |path: PathBuf, contents: String| {
        std::fs::write(&path, contents).with_context(|| format!("cannot write {}", path.display()))
    };
    write(
        args.report.join("report.txt"),
        report_text(&title, runs, &line, several),
    )?;
    let shard = args.shard.map(|s| format!("{}/{}", s.index, s.count));
    let json = if several {
        serde_json::json!({
            "devices": runs,
            "filter": filter,
            "shard": shard,
            "summary": summary,
        })
    } else {
        let r = &runs[0];
        serde_json::json!({
            "device": r.device,
            "filter": filter,
            "shard": shard,
            "summary": summary,
            "cases": r.cases,
        })
    };
    write(
        args.report.join("report.json"),
        serde_json::to_string_pretty(&json)?,
    )?;
    if let Some(path) = &args.junit {
        write(
            path.clone(),
            conformance::junit::document(runs, &suffix, args.strict),
        )?;
    }
    if args.html {
        let page = conformance::html::page(&title, runs, args.strict, &args.report);
        write(args.report.join("index.html"), page)?;
        outln!("report: {}", args.report.join("index.html").display())?;
    } else if !summary.ok(args.strict) {
        outln!("report and evidence: {}", args.report.display())?;
    }
    Ok(())
}

/// `report.txt`: the title, per device (of `several`) its summary, a line per case (with its
/// report where it has one), and the summary `line`.
fn report_text(title: &str, runs: &[DeviceRun], line: &str, several: bool) -> String {
    let mut text = vec![title.to_string()];
    for r in runs {
        if several {
            text.push(format!(
                "== {} ({}): {}",
                r.label,
                r.title(),
                r.summary.line()
            ));
        }
        text.extend(r.cases.iter().map(|o| match &o.report {
            Some(rep) => format!("{}\n    {}", o.line(), rep.text().replace('\n', "\n    ")),
            None => o.line(),
        }));
    }
    text.push(line.to_string());
    text.join("\n") + "\n"
}

/// One device a run covers.
#[derive(Debug, Clone, Default)]
struct Target {
    /// What to open it by (`#N`, a `--device` item); `None`: `--device` as given (the default
    /// device without one).
    spec: Option<String>,
    /// Its report label, decided before it is opened (several devices only).
    label: Option<String>,
    /// Its listing, for a device that then cannot be opened.
    info: Option<crate::gpu::DeviceInfo>,
}

/// `--device` for a conformance run: one device (or none given), every device, or a list.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum DeviceSpec {
    /// The one device `--device` picks (or the default).
    One,
    /// `all`: every device the loader reports, usable or not.
    All,
    /// `a,b`: each item picks one device as `--device` would.
    List(Vec<String>),
}

/// Parses `--device` for a conformance run: `all` (any case), or a comma list of device names
/// (each non-empty; `all` cannot be one of them).
pub fn parse_device_spec(spec: Option<&str>) -> Result<DeviceSpec, String> {
    let Some(s) = spec else {
        return Ok(DeviceSpec::One);
    };
    if s.trim().eq_ignore_ascii_case("all") {
        return Ok(DeviceSpec::All);
    }
    if !s.contains(',') {
        return Ok(DeviceSpec::One);
    }
    let items: Vec<String> = s.split(',').map(|i| i.trim().to_string()).collect();
    if items.iter().any(String::is_empty) {
        return Err(format!(
            "--device {s:?}: an empty item in the list; give device names separated by commas, \
             e.g. llvmpipe,swiftshader"
        ));
    }
    if items.iter().any(|i| i.eq_ignore_ascii_case("all")) {
        return Err(format!(
            "--device {s:?}: `all` already means every device; give it alone"
        ));
    }
    Ok(DeviceSpec::List(items))
}

/// The devices `--device` lists (`all` or a comma list) as indices into the loader's list,
/// each named once (`None`: one device, as `--device` picks it). Each item of a list must name
/// exactly one device (else bad usage, listing the devices). Shared by the runs over several
/// devices: `conformance` and `sample`/`volume --compare`.
pub(super) fn picked_devices(
    ctx: &CliCtx,
) -> Result<Option<(Vec<crate::gpu::DeviceEntry>, Vec<usize>)>> {
    let spec = parse_device_spec(ctx.global.device.as_deref()).map_err(|e| usage(anyhow!(e)))?;
    if spec == DeviceSpec::One {
        return Ok(None);
    }
    let entries = crate::gpu::Gpu::list_devices(&GpuOptions {
        device: None,
        ..ctx.gpu_options()
    })
    .context("cannot list the Vulkan devices")?;
    let mut picked: Vec<usize> = Vec::new();
    match spec {
        DeviceSpec::One => unreachable!("handled above"),
        DeviceSpec::All => picked.extend(entries.iter().map(|e| e.index)),
        DeviceSpec::List(items) => {
            for item in items {
                let i =
                    crate::gpu::Gpu::match_device(&entries, &item).map_err(|e| usage(e.into()))?;
                if !picked.contains(&i) {
                    picked.push(i);
                }
            }
        }
    }
    Ok(Some((entries, picked)))
}

/// The devices of a run over several (`None`: one device, as `--device` picks it). Each item of
/// a list must name exactly one device (else bad usage, before anything runs); a device that
/// texmap cannot use is still a target, so that it is reported as that device's failure.
fn targets(ctx: &CliCtx) -> Result<Option<Vec<Target>>> {
    let Some((entries, picked)) = picked_devices(ctx)? else {
        return Ok(None);
    };
    if picked.is_empty() {
        anyhow::bail!("--device all: the Vulkan loader reports no device; tools/setup.sh installs lavapipe and SwiftShader");
    }
    let labels = conformance::unique_labels(picked.iter().map(|&i| entries[i].slug()).collect());
    Ok(Some(
        picked
            .into_iter()
            .zip(labels)
            .map(|(i, label)| Target {
                spec: Some(format!("#{i}")),
                label: Some(label),
                info: entries[i].info.clone(),
            })
            .collect(),
    ))
}

/// The suite on one open device; after a loss or a panic, `reopen` opens the same device again.
fn run_on(
    gpu: &mut crate::gpu::Gpu,
    ctx: &CliCtx,
    spec: Option<&str>,
    list: &[cases::Case],
    opts: &RunOptions,
    evidence: &std::path::Path,
    args: &Args,
) -> Result<Vec<conformance::Outcome>> {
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
    let mut reopen = || ctx.gpu_on(spec);
    let outcomes = conformance::run(gpu, &mut reopen, list, opts, evidence, |o| {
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
    Ok(outcomes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn device_specs() {
        assert_eq!(parse_device_spec(None), Ok(DeviceSpec::One));
        assert_eq!(parse_device_spec(Some("llvmpipe")), Ok(DeviceSpec::One));
        assert_eq!(parse_device_spec(Some("ALL")), Ok(DeviceSpec::All));
        assert_eq!(
            parse_device_spec(Some("llvmpipe, swiftshader")),
            Ok(DeviceSpec::List(vec![
                "llvmpipe".into(),
                "swiftshader".into()
            ]))
        );
        let e = parse_device_spec(Some("llvmpipe,,x")).unwrap_err();
        assert!(e.contains("empty item"), "{e}");
        let e = parse_device_spec(Some("all,llvmpipe")).unwrap_err();
        assert!(e.contains("give it alone"), "{e}");
    }
}
