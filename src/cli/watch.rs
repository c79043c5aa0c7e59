//! `texmap watch`: the shader developer's loop. Watches the shader folder; on every save (saves
//! within a short interval are one) it recompiles what changed and reruns the matching cases,
//! printing the summary and the first failing check with its evidence. A compile error prints
//! `file:line: message` and keeps watching. Ctrl-C ends it with exit 0.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{mpsc, Arc};
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use notify::Watcher;

use super::{usage, CliCtx, Outcome};
use crate::cases;
use crate::conformance::{self, RunOptions, Summary, Verdict};
use crate::shader::{self, ShaderSet};

/// Saves closer together than this are one rerun (editors write a file in several steps).
const SETTLE: Duration = Duration::from_millis(300);

/// Arguments of `texmap watch`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Only cases whose name contains PATTERN (`*` matches anything).
    #[arg(long, value_name = "PATTERN")]
    pub filter: Option<String>,
    /// Evidence of failures goes here.
    #[arg(long, value_name = "DIR", default_value = "texmap-out/watch")]
    pub report: PathBuf,
}

/// Whether `path` is a file the shaders are made of: a stage (`.comp`, `.vert`, `.frag`) or an
/// include (`.glsl`).
fn is_shader_source(path: &Path) -> bool {
    path.extension()
        .is_some_and(|e| e == "comp" || e == "vert" || e == "frag" || e == "glsl")
}

/// Compiles what changed: the saved stage files (`.comp` by name, `.vert` and `.frag` with their
/// extension), or every shader when an include (`.glsl`) changed or nothing specific did (the
/// first run); each in every variant the ops request ([`crate::gpu::ops::variants`]). Prints
/// each error as `file:line: message`, and each shader texmap runs that the folder lacks. True
/// when all compiled and none is missing: otherwise the cases would only fail for it.
fn compile_changed(set: &ShaderSet, changed: &[PathBuf]) -> Result<bool> {
    shader::forget_compiled();
    let mut ok = true;
    for missing in set.missing_shaders()? {
        outln!(
            "{}: missing (texmap runs it)",
            set.display_path(&shader::stage_of(&missing).0)
        )?;
        ok = false;
    }
    let stages: Vec<String> = changed
        .iter()
        .filter(|p| p.extension().is_some_and(|e| e != "glsl"))
        .filter_map(|p| {
            let file = p.file_name()?.to_string_lossy().into_owned();
            Some(match file.strip_suffix(".comp") {
                Some(stem) => stem.to_string(),
                None => file,
            })
        })
        .collect();
    let names = if stages.is_empty() || stages.len() < changed.len() {
        let mut all = set.compute_shaders()?;
        all.extend(set.graphics_shaders()?);
        all
    } else {
        stages
    };
    let variants = crate::gpu::ops::variants();
    for name in names {
        // A deleted file: reported as missing above (or not one texmap runs).
        if set.source(&shader::stage_of(&name).0).is_err() {
            continue;
        }
        let mut defines: Vec<&Vec<(String, String)>> = variants
            .iter()
            .filter(|v| v.shader == name)
            .map(|v| &v.defines)
            .collect();
        let none = Vec::new();
        if defines.is_empty() {
            defines.push(&none);
        }
        for d in defines {
            if let Err(e) = shader::compile(set, &name, d) {
                outln!("{e}{}", super::shaders::variant_suffix(d))?;
                ok = false;
                break;
            }
        }
    }
    Ok(ok)
}

/// One rerun: a fresh device (its pipeline cache would hold the old shaders), the matching
/// cases, the summary and the first failure.
fn rerun(ctx: &CliCtx, filter: &str, report: &Path) -> Result<()> {
    let mut gpu = ctx.gpu()?;
    let list = cases::matching(filter);
    let start = Instant::now();
    let mut reopen = || ctx.gpu();
    let outcomes = conformance::run(
        &mut gpu,
        &mut reopen,
        &list,
        &RunOptions::default(),
        report,
        |_| {},
    );
    let summary = Summary::of(&outcomes);
    outln!(
        "{} in {:.1} s",
        summary.line(),
        start.elapsed().as_secs_f64()
    )?;
    if let Some(o) = outcomes.iter().find(|o| o.verdict == Verdict::Fail) {
        outln!("first failure: {}", o.name)?;
        if let Some(m) = o.failure_message() {
            outln!("    {m}")?;
        }
        if let Some(dir) = o.report.as_ref().and_then(|r| r.evidence.first()) {
            outln!("    evidence: {}", dir.display())?;
        }
    }
    Ok(())
}

/// Runs `texmap watch` until Ctrl-C.
pub fn run(args: &Args, ctx: &CliCtx) -> Result<Outcome> {
    let dir = match &ctx.global.shader_dir {
        Some(d) => d.clone(),
        None if Path::new("shaders").is_dir() => PathBuf::from("shaders"),
        None => {
            return Err(usage(anyhow::anyhow!(
            "watch needs --shader-dir DIR (no ./shaders here; the embedded shaders never change)"
        )))
        }
    };
    if !dir.is_dir() {
        return Err(usage(anyhow::anyhow!(
            "shader folder {} is not a directory",
            dir.display()
        )));
    }
    let set = ShaderSet::Dir(dir.clone());
    let any = |names: Result<Vec<String>, _>| names.map(|n| !n.is_empty()).unwrap_or(false);
    if !any(set.compute_shaders()) && !any(set.graphics_shaders()) {
        return Err(usage(anyhow::anyhow!(
            "shader folder {} has no shaders (*.comp, *.vert, *.frag): give a copy of shaders/",
            dir.display()
        )));
    }
    // Events name absolute paths: shown relative to the folder.
    let dir = std::fs::canonicalize(&dir).unwrap_or(dir);
    let ctx = CliCtx {
        global: super::GlobalArgs {
            shader_dir: Some(dir.clone()),
            ..ctx.global.clone()
        },
    };
    let filter = args.filter.clone().unwrap_or_default();
    if cases::matching(&filter).is_empty() {
        return Err(usage(anyhow::anyhow!("no case matches {filter:?}")));
    }
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    ctrlc::set_handler(move || flag.store(true, Ordering::SeqCst))
        .context("cannot install the Ctrl-C handler")?;
    let (tx, rx) = mpsc::channel();
    let mut watcher = notify::recommended_watcher(move |ev: notify::Result<notify::Event>| {
        if let Ok(ev) = ev {
            if ev.kind.is_modify() || ev.kind.is_create() || ev.kind.is_remove() {
                let _ = tx.send(ev.paths);
            }
        }
    })
    .context("cannot start the file watcher")?;
    watcher
        .watch(&dir, notify::RecursiveMode::Recursive)
        .with_context(|| format!("cannot watch {}", dir.display()))?;
    let set = ctx.shader_set();
    let cycle = |changed: &[PathBuf]| -> Result<()> {
        if compile_changed(&set, changed)? {
            rerun(&ctx, &filter, &args.report)?;
        } else {
            outln!("not run: a shader does not compile or is missing")?;
        }
        outln!("watching {} (Ctrl-C to stop)", dir.display())?;
        Ok(())
    };
    if let Err(e) = cycle(&[]) {
        outln!("error: {e:#}")?;
    }
    while !stop.load(Ordering::SeqCst) {
        let Ok(mut changed) = rx.recv_timeout(Duration::from_millis(100)) else {
            continue;
        };
        // Collect the rest of this save.
        while let Ok(more) = rx.recv_timeout(SETTLE) {
            changed.extend(more);
        }
        changed.retain(|p| is_shader_source(p));
        if changed.is_empty() {
            continue;
        }
        changed.sort();
        changed.dedup();
        let names: Vec<String> = changed
            .iter()
            .map(|p| p.strip_prefix(&dir).unwrap_or(p).display().to_string())
            .collect();
        outln!("changed: {}", names.join(", "))?;
        if let Err(e) = cycle(&changed) {
            // A device or I/O error of one rerun: say it and keep watching.
            outln!("error: {e:#}")?;
        }
    }
    outln!("stopped")?;
    Ok(Outcome::Success)
}
