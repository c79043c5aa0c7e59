//! `texmap shaders`: compile and reflect every shader, and check each against the device's
//! limits and features when there is a device.

use anyhow::Result;

use super::{CliCtx, Outcome};
use crate::shader::{self, Reflection};

/// Arguments of `texmap shaders`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Write every compiled variant (name, defines) here as SPIR-V, plus `--lang`, with an
    /// index `variants.txt` listing each file, or naga's reason it has none.
    #[arg(long, value_name = "DIR")]
    pub emit: Option<std::path::PathBuf>,
    /// The language written beside the SPIR-V, translated by naga.
    #[arg(long, value_enum, default_value = "spv", requires = "emit")]
    pub lang: crate::shader::emit::Lang,
    /// Also run the conformance cases matching PATTERN first, so the variants they compile (the
    /// defines each op specialises with) are emitted too.
    #[arg(long, value_name = "PATTERN", requires = "emit")]
    pub cases: Option<String>,
}

/// ` (variant K=V K=V)` for a variant's defines, empty without any: appended to a message
/// about one variant.
pub fn variant_suffix(defines: &[(String, String)]) -> String {
    if defines.is_empty() {
        return String::new();
    }
    let d: Vec<String> = defines.iter().map(|(k, v)| format!("{k}={v}")).collect();
    format!(" (variant {})", d.join(" "))
}

/// Prints one shader's reflected interface.
pub fn print_reflection(name: &str, r: &Reflection) -> Result<()> {
    let [x, y, z] = r.workgroup_size;
    let file = shader::stage_of(name).0;
    if r.stage == "compute" {
        outln!(
            "{file}: local_size {x}x{y}x{z}, push constants {} bytes, shared memory {} bytes",
            r.push_constant_size,
            r.shared_memory_bytes
        )?;
    } else {
        outln!(
            "{file}: {} stage, push constants {} bytes",
            r.stage,
            r.push_constant_size
        )?;
    }
    outln!("    capabilities {}", r.capabilities.join(" "))?;
    for b in &r.bindings {
        outln!(
            "    set {} binding {} {:<14} {:?}",
            b.set,
            b.binding,
            b.name.as_deref().unwrap_or("?"),
            b.kind
        )?;
    }
    if let Some(v) = &r.naga_validation {
        outln!("    naga validator (informational): {v}")?;
    }
    Ok(())
}

/// Problems found, variants compiled, variants checked against the device.
#[derive(Default)]
struct Tally {
    failed: usize,
    compiled: usize,
    checked: usize,
}

/// Compiles `name` plainly (`plain`: the device's 64-bit defines, for compute stages), prints
/// its reflection and checks it against `gpu`; then every variant the ops can request of it:
/// an error in an `#if` branch the plain compile skips is found here, not when a run first
/// takes that branch. Each in every 64-bit variant (ShaderVariant::int64); checked against the
/// device where the device runs that variant (a 32-bit one runs everywhere).
fn check_shader(
    set: &shader::ShaderSet,
    name: &str,
    plain: &[(String, String)],
    variants: &[crate::gpu::ops::ShaderVariant],
    gpu: Option<&crate::gpu::Gpu>,
    tally: &mut Tally,
) -> Result<()> {
    let file = || set.display_path(&shader::stage_of(name).0);
    // Graphics stages use no 64-bit integers and take no such defines.
    let plain: &[(String, String)] = if shader::stage_of(name).0.ends_with(".comp") {
        plain
    } else {
        &[]
    };
    match shader::compile(set, name, plain) {
        Ok(c) => {
            print_reflection(name, &c.reflection)?;
            let sized = gpu.is_some_and(|g| sized_by_device(name, &c, g));
            if let Some(Err(e)) = gpu.filter(|_| !sized).map(|g| g.check_shader(&c)) {
                eprintln!("{}: {e}", file());
                tally.failed += 1;
            }
        }
        Err(e) => {
            eprintln!("{e}");
            tally.failed += 1;
            return Ok(());
        }
    }
    let device_int64 = gpu.map(|g| g.info().int64_variant());
    // The workgroup side the device takes (`Gpu::kernel` adds it): a variant of another side is
    // compiled, not held to this device's limits.
    let device_side = gpu.map(|g| g.info().local_side_2d().to_string());
    for v in variants.iter().filter(|v| v.shader == name) {
        tally.compiled += 1;
        match shader::compile(set, name, &v.defines) {
            Ok(c) => {
                let gpu = gpu
                    .filter(|_| device_int64.is_some_and(|d| v.int64().runs_on(d)))
                    .filter(|g| !sized_by_device(name, &c, g))
                    .filter(|_| {
                        v.defines.iter().all(|(k, s)| {
                            k != crate::gpu::LOCAL_SIDE_2D || Some(s) == device_side.as_ref()
                        })
                    });
                tally.checked += usize::from(gpu.is_some());
                if let Some(Err(e)) = gpu.map(|g| g.check_shader(&c)) {
                    eprintln!("{}: {e}{}", file(), variant_suffix(&v.defines));
                    tally.failed += 1;
                }
            }
            Err(e) => {
                eprintln!("{e}{}", variant_suffix(&v.defines));
                tally.failed += 1;
            }
        }
    }
    Ok(())
}

/// `--emit DIR`: (with `--cases`, after running the matching cases so their variants are
/// compiled) every compiled variant written into `dir` in `--lang`, the untranslated ones
/// noted.
fn emit(args: &Args, dir: &std::path::Path, gpu: Option<&crate::gpu::Gpu>) -> Result<()> {
    if let Some(pattern) = &args.cases {
        let gpu =
            gpu.ok_or_else(|| anyhow::anyhow!("--cases needs a device to run the cases on"))?;
        let list = crate::cases::matching(pattern);
        if list.is_empty() {
            return Err(super::usage(anyhow::anyhow!("no case matches {pattern:?}")));
        }
        for case in &list {
            // Only the compiled variants matter here; the verdicts are conformance's job.
            let _ = crate::cases::run_case(gpu, case, &std::env::temp_dir().join("texmap-emit"));
        }
    }
    let variants = shader::compiled_variants();
    let written = shader::emit::emit(&variants, dir, args.lang)
        .map_err(|e| anyhow::anyhow!("cannot write into {}: {e}", dir.display()))?;
    let untranslated: Vec<_> = written.iter().filter(|w| w.translation.is_err()).collect();
    outln!(
        "{} variants written to {} ({} not translated to {:?}; index: variants.txt)",
        written.len(),
        dir.display(),
        untranslated.len(),
        args.lang
    )?;
    for w in untranslated {
        let why = w.translation.as_ref().err().unwrap();
        // What naga's back end cannot say in that language: recorded in variants.txt, not
        // a failure of texmap's shaders.
        outln!(
            "note: {} [{}] not translated to {:?}: {}",
            w.name,
            if w.defines.is_empty() {
                "-"
            } else {
                &w.defines
            },
            args.lang,
            why.replace(['\n', '\t'], " ")
        )?;
    }
    Ok(())
}

/// Runs `texmap shaders`: exit 1 when the source set has no shaders or lacks one texmap runs,
/// when a shader does not compile (without defines, or in any variant the ops request), or when one exceeds the device's limits or needs a feature
/// the device does not enable.
pub fn run(args: &Args, ctx: &CliCtx) -> Result<Outcome> {
    if let Some(dir) = args.emit.as_ref().filter(|d| d.exists() && !d.is_dir()) {
        return Err(super::usage(anyhow::anyhow!(
            "--emit {}: is a file; the variants are written into a folder (new or existing)",
            dir.display()
        )));
    }
    let set = ctx.shader_set();
    let mut names = set.compute_shaders()?;
    if names.is_empty() {
        anyhow::bail!(
            "no compute shaders (*.comp) in {}: a --shader-dir must hold a copy of shaders/",
            set.display_path("")
        );
    }
    names.extend(set.graphics_shaders().unwrap_or_default());
    let mut failed = 0;
    for missing in set.missing_shaders()? {
        eprintln!(
            "{}: missing; texmap runs it, and --shader-dir replaces every embedded shader",
            set.display_path(&shader::stage_of(&missing).0)
        );
        failed += 1;
    }
    // The limits and features are the device's: without one, only compilation is checked.
    let gpu = match ctx.gpu() {
        Ok(g) => Some(g),
        Err(e) => {
            eprintln!("warning: no device to check limits and capabilities against: {e:#}");
            None
        }
    };
    let mut tally = Tally {
        failed,
        ..Tally::default()
    };
    let variants = crate::gpu::ops::variants();
    // The plain compile in the device's 64-bit variant (the shaders' defaults, every feature,
    // without a device): what the device can run.
    let plain = gpu
        .as_ref()
        .map(|g| {
            let mut d = g.info().int64_defines();
            d.extend(g.info().workgroup_defines());
            d
        })
        .unwrap_or_default();
    for name in names {
        check_shader(&set, &name, &plain, &variants, gpu.as_ref(), &mut tally)?;
    }
    let Tally {
        failed,
        compiled,
        checked,
    } = tally;
    match &gpu {
        Some(g) => outln!(
            "{compiled} variants the ops request compiled, {checked} checked against {} (those \
             of its 64-bit variant: INT64={} INT64_ATOMICS={}, and the 32-bit ones)",
            g.info().name,
            u8::from(g.info().int64_variant().int64),
            u8::from(g.info().int64_variant().atomics)
        )?,
        None => outln!("{compiled} variants the ops request compiled")?,
    }
    if let (Some(dir), true) = (&args.emit, failed == 0) {
        emit(args, dir, gpu.as_ref())?;
    }
    if let Some(gpu) = &gpu {
        ctx.check_validation(gpu)?;
    }
    Ok(if failed == 0 {
        Outcome::Success
    } else {
        eprintln!("{failed} shader problem(s)");
        Outcome::Failure
    })
}

/// Whether `c` is a workgroup size this device does not run because the op sizes that shader
/// to the device when it creates the pipeline (`procedural`'s `LOCAL_SIDE_2D`, `mip_fused`'s
/// tile from `ops::mip::fused_tile`): compiled, but not held to this device's limits.
fn sized_by_device(name: &str, c: &shader::CompiledShader, gpu: &crate::gpu::Gpu) -> bool {
    let info = gpu.info();
    let wg = c.reflection.workgroup_size;
    let over = wg.iter().map(|&x| x as u64).product::<u64>()
        > info.max_compute_work_group_invocations as u64
        || (0..3).any(|a| wg[a] > info.max_compute_work_group_size[a]);
    over && crate::gpu::ops::DEVICE_SIZED.contains(&name)
}
