//! The command line: one file per subcommand, each with `Args` and `run`.
//!
//! Exit codes: 0 success, 1 a failed comparison or run (a full standard output or disk
//! included), 2 bad usage (clap's own, and [`UsageError`]), 141 standard output closed by its
//! reader (SIGPIPE's status).

// First: its macros (`outln!`, `out!`) are in scope in the modules declared after it.
#[macro_use]
pub mod out;

pub mod across;
pub mod bench;
pub mod compare;
pub mod conformance;
pub mod demo;
pub mod golden;
pub mod info;
pub mod lod;
pub mod mip;
pub mod noise;
pub mod render;
pub mod render_bump;
pub mod render_scene;
pub mod sample;
pub mod sampling;
pub mod shaders;
pub mod volume;
pub mod watch;

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;
use clap::{Parser, Subcommand};

use crate::gpu::{Gpu, GpuOptions};

/// Options accepted before or after any subcommand.
#[derive(Debug, Clone, clap::Args)]
pub struct GlobalArgs {
    /// Use the Vulkan device whose name or driver name contains this (case-insensitive; a whole
    /// name wins among several), or `#N` for device N of `texmap info` (e.g. `swiftshader`,
    /// `llvmpipe`). No such device, or several, is exit 2 listing them. `conformance` also takes
    /// `all` or a comma list, running on each device in turn; so do `sample --compare` and
    /// `volume --compare`, holding each device's VkSampler against the reference and the others.
    #[arg(long, global = true, env = "TEXMAP_DEVICE", value_name = "SUBSTRING")]
    pub device: Option<String>,
    /// Enable the Khronos validation layer; any validation error fails the command, and a
    /// missing layer is an error. `TEXMAP_VALIDATION`: 1/true/yes/on enable it, 0/false/no/off
    /// or empty do not; any other value is refused (exit 2).
    #[arg(long, global = true, env = "TEXMAP_VALIDATION",
          action = clap::ArgAction::SetTrue,
          value_parser = clap::builder::FalseyValueParser::new())]
    pub validation: bool,
    /// Load shaders from DIR (laid out like shaders/) instead of the embedded copies: edit GLSL
    /// and rerun without rebuilding Rust.
    #[arg(long, global = true, env = "TEXMAP_SHADER_DIR", value_name = "DIR")]
    pub shader_dir: Option<PathBuf>,
    /// Seconds a GPU submission may take before it is an error (default 120).
    #[arg(long, global = true, env = "TEXMAP_TIMEOUT", value_name = "SECS",
          value_parser = parse_timeout)]
    pub timeout: Option<std::time::Duration>,
    /// Microseconds a wait polls its fence, yielding between polls, before it blocks (default
    /// 100; 0 blocks at once): a blocked thread's wake-up costs more than a small dispatch on a
    /// shared machine.
    #[arg(long, global = true, env = "TEXMAP_FENCE_POLL_US", value_name = "US")]
    pub fence_poll_us: Option<u64>,
    /// Host memory a command may plan to use, e.g. `8G` or `512M` (default: half of physical
    /// memory). Every request is sized, host and device together on a CPU device, before
    /// anything is allocated, and refused with the numbers beyond it or the device's heap.
    #[arg(long, global = true, env = "TEXMAP_MEMORY_LIMIT", value_name = "SIZE",
          value_parser = parse_memory_limit)]
    pub memory_limit: Option<u64>,
    /// More log output (-v info, -vv debug).
    #[arg(short, long, global = true, action = clap::ArgAction::Count)]
    pub verbose: u8,
}

fn parse_timeout(s: &str) -> Result<std::time::Duration, String> {
    let v: f64 = s
        .trim()
        .parse()
        .map_err(|_| format!("{s:?} is not a number of seconds"))?;
    if !(v.is_finite() && v > 0.0 && v <= 1e6) {
        return Err(format!("{s:?}: expected seconds in (0, 1e6]"));
    }
    Ok(std::time::Duration::from_secs_f64(v))
}

fn parse_memory_limit(s: &str) -> Result<u64, String> {
    crate::budget::parse_size(s)
}

/// Most repetitions `render --runs` and `bench --runs` take: a timing's median settles long
/// before, and a count near `u32::MAX` would run until killed.
pub const MAX_RUNS: u32 = 1000;

/// Most extra tries `conformance --flake-retries` takes: a flake that fails 100 times in a row
/// is a failure, and the count stays far from wrapping `1 + retries`.
pub const MAX_FLAKE_RETRIES: u32 = 100;

/// The backends of `texmap sample` and `texmap volume`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum SamplerBackend {
    /// The GLSL sampler.
    Gpu,
    /// The CPU reference.
    Cpu,
    /// The driver's `VkSampler`.
    Driver,
}

impl SamplerBackend {
    /// The command-line name.
    pub fn name(self) -> &'static str {
        match self {
            SamplerBackend::Gpu => "gpu",
            SamplerBackend::Cpu => "cpu",
            SamplerBackend::Driver => "driver",
        }
    }
}

/// The backends of `texmap noise`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum NoiseBackend {
    /// `noise.comp` on the GPU.
    Gpu,
    /// The f64 CPU reference.
    Cpu,
}

/// The backends a sampling command runs: with `--compare`, the given ones (at least two) or
/// all three; without, exactly one (default gpu).
pub fn sampler_backends(given: &[SamplerBackend], compare: bool) -> Result<Vec<SamplerBackend>> {
    use SamplerBackend::*;
    if compare {
        if given.is_empty() {
            return Ok(vec![Gpu, Cpu, Driver]);
        }
        let mut v: Vec<SamplerBackend> = Vec::new();
        for b in given {
            if !v.contains(b) {
                v.push(*b);
            }
        }
        if v.len() < 2 {
            return Err(usage(anyhow::anyhow!(
                "--compare with --backend {}: give at least two backends to compare \
                 (e.g. --backend gpu,driver), or none for all three",
                v[0].name()
            )));
        }
        return Ok(v);
    }
    match given {
        [] => Ok(vec![Gpu]),
        [b] => Ok(vec![*b]),
        _ => Err(usage(anyhow::anyhow!(
            "several backends need --compare; without it give one --backend"
        ))),
    }
}

#[derive(Debug, Parser)]
#[command(
    name = "texmap",
    version,
    about = "Texture mapping in GLSL compute shaders on Vulkan, held pixel by pixel against a CPU reference",
    after_help = "Environment only: TEXMAP_TIMESTAMPS=1 records GPU timestamps for every dispatch \
                  (off by default: on lavapipe they cost more than the dispatch); \
                  TEXMAP_DISABLE_FEATURES=shaderFloat64,... opens the device without those \
                  optional features; TEXMAP_MAX_WORKGROUP_INVOCATIONS=128 reports at most that many \
                  workgroup invocations (Vulkan's minimum), to try a smaller device. An empty \
                  variable means unset.\n\
                  Exit status: 0 success, 1 a failed comparison or run, 2 bad usage, 141 standard output closed \
                  by its reader."
)]
struct Cli {
    #[command(flatten)]
    global: GlobalArgs,
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Every Vulkan device (which one a run picks, why one is unusable), the opened device's
    /// driver, limits and features, and every shader's reflected bindings.
    Info(info::Args),
    /// Compile and validate every shader and print its reflected layout.
    ///
    /// Each shader is also checked against the device's limits and features; exit 1 with
    /// `file:line` on a compile error, a shader over a limit or needing a missing feature, or a
    /// --shader-dir that lacks a shader.
    Shaders(shaders::Args),
    /// Compare two image files.
    Compare(compare::Args),
    /// Run the registered conformance cases.
    ///
    /// A line per case (a progress bar on a terminal), a summary, and report.txt, report.json
    /// and the evidence of failures in the report folder. `--device all` (or a comma list of
    /// devices) runs the suite on each device in turn into one report; a device that cannot run
    /// is that device's named failure. Exit 0 when every case met its expectation, 1
    /// otherwise, 2 for bad usage (a malformed expectations line is named by file and line).
    Conformance(conformance::Args),
    /// Watch the shader folder and rerun the matching cases on every save.
    ///
    /// The folder is --shader-dir (default ./shaders). On every save it recompiles what changed
    /// and reruns the matching cases, printing the summary and the first failure with its
    /// evidence; a compile error prints `file:line: message` and keeps watching. Ctrl-C ends
    /// it (exit 0).
    Watch(watch::Args),
    /// Run the benchmarks, each against its anchor.
    Bench(bench::Args),
    /// Write every figure (GPU and CPU side by side) and an index.html.
    ///
    /// Each figure is written three times (GPU, CPU reference, error mask) with its verdict and
    /// GPU time; overview.png tiles the GPU side of every figure, each tile labelled with the
    /// figure's id and verdict. Exit 1 when a figure's comparison fails.
    Demo(demo::Args),
    /// Perlin's improved noise, the seed's gradient noise, simplex noise, fBm, turbulence,
    /// marble, wood, clouds: an image, a volume or points, on the GPU or the CPU; optionally
    /// baked.
    Noise(noise::Args),
    /// Rasterize a mesh (GLSL compute, the CPU reference or the driver's graphics pipeline),
    /// textured through the sampler.
    Render(Box<render::Args>),
    /// Sample a 2D texture (GLSL sampler, CPU reference or VkSampler): a view or points.
    Sample(sample::Args),
    /// Sample a volume texture (GLSL sampler, CPU reference or 3D VkSampler): points or a slice.
    Volume(volume::Args),
    /// A mip chain (GLSL compute, CPU reference or vkCmdBlitImage): levels written, verdicts.
    ///
    /// Each level is the exact box filter of the one before; prints `level K WxH[xD]` per
    /// level, and with --compare the verdict per backend pair.
    Mip(mip::Args),
}

/// What every subcommand gets: the global options and a way to open the GPU.
pub struct CliCtx {
    /// The global options.
    pub global: GlobalArgs,
}

impl CliCtx {
    /// The GPU options the global flags ask for.
    pub fn gpu_options(&self) -> GpuOptions {
        let d = GpuOptions::default();
        GpuOptions {
            validation: self.global.validation,
            device: self.global.device.clone(),
            shader_dir: self.global.shader_dir.clone(),
            timeout: self.global.timeout.unwrap_or(d.timeout),
            // Checked at start-up (`main`): a documented word or unset.
            timestamps: std::env::var("TEXMAP_TIMESTAMPS")
                .ok()
                .and_then(|v| crate::gpu::parse_flag(&v))
                .unwrap_or(false),
            fence_poll: self
                .global
                .fence_poll_us
                .map_or(d.fence_poll, std::time::Duration::from_micros),
            ..d
        }
    }

    /// Opens the GPU. With `--validation`, a missing validation layer is an error (the run
    /// could not keep its promise that validation errors fail it).
    pub fn gpu(&self) -> Result<Gpu> {
        self.gpu_on(self.global.device.as_deref())
    }

    /// [`gpu`](Self::gpu) on the device `device` picks instead of `--device`'s (`None`: the
    /// default device).
    pub fn gpu_on(&self, device: Option<&str>) -> Result<Gpu> {
        let opts = GpuOptions {
            device: device.map(str::to_string),
            ..self.gpu_options()
        };
        let gpu = match Gpu::new(&opts) {
            Ok(g) => g,
            // No device of that name, or several: bad usage, with the devices listed.
            Err(e @ crate::gpu::GpuError::DeviceChoice(_)) => return Err(usage(e.into())),
            // Before any device is touched: a feature list the host refuses (an unknown or a
            // required name in TEXMAP_DISABLE_FEATURES) is bad usage.
            Err(e @ crate::gpu::GpuError::Invalid(_)) => return Err(env_error(e)),
            Err(e) => return Err(anyhow::Error::new(e).context("cannot open the GPU")),
        };
        if self.global.validation && !gpu.validation_enabled() {
            anyhow::bail!(
                "--validation (TEXMAP_VALIDATION) was asked for, but the Khronos validation \
                 layer VK_LAYER_KHRONOS_validation is not installed (or VK_EXT_debug_utils is \
                 missing); install it with tools/setup.sh (Debian: apt-get install \
                 vulkan-validationlayers), or run without --validation"
            );
        }
        Ok(gpu)
    }

    /// Checks `est` against the host budget and, with a GPU, the device's heap.
    pub fn check_memory(
        &self,
        what: &str,
        est: crate::budget::Estimate,
        gpu: Option<&Gpu>,
    ) -> Result<()> {
        est.check(what, gpu.map(|g| g.info().memory_side()))?;
        Ok(())
    }

    /// The shader set the global flags select.
    pub fn shader_set(&self) -> crate::shader::ShaderSet {
        crate::shader::ShaderSet::from_option(self.global.shader_dir.as_deref())
    }

    /// With `--validation`: fails when the layer reported errors.
    pub fn check_validation(&self, gpu: &Gpu) -> Result<()> {
        let errors = gpu.take_validation_errors();
        if errors.is_empty() {
            return Ok(());
        }
        anyhow::bail!(
            "{} validation errors:\n  {}",
            errors.len(),
            errors.join("\n  ")
        )
    }
}

/// A device option the host refuses before any device is touched (`GpuError::Invalid`): bad
/// usage, named by its variable (`TEXMAP_MAX_WORKGROUP_INVOCATIONS` names itself; anything else
/// is `TEXMAP_DISABLE_FEATURES`'s).
pub fn env_error(e: crate::gpu::GpuError) -> anyhow::Error {
    if e.to_string().contains("TEXMAP_MAX_WORKGROUP_INVOCATIONS") {
        usage(anyhow::Error::new(e))
    } else {
        usage(anyhow::Error::new(e).context("TEXMAP_DISABLE_FEATURES"))
    }
}

/// An argument clap accepted but the command refuses (an unknown filter name, a size of zero):
/// bad usage, exit 2 like clap's own errors.
#[derive(Debug, thiserror::Error)]
#[error("{0:#}")]
pub struct UsageError(pub anyhow::Error);

/// Marks an argument-checking error as bad usage (exit 2).
pub fn usage(e: anyhow::Error) -> anyhow::Error {
    anyhow::Error::new(UsageError(e))
}

/// Opens an input `spec` with `open`: a `procedural:NAME` spec is an argument, so its refusal
/// (an unknown name, a bad size, a format it does not offer) is bad usage (exit 2); a file's
/// failure stays a runtime one (exit 1).
pub fn open_spec<T>(spec: &str, open: impl FnOnce() -> Result<T>) -> Result<T> {
    let r = open();
    if spec.starts_with("procedural:") {
        r.map_err(usage)
    } else {
        r
    }
}

/// A points file's error: its text's faults ([`crate::points::PointsSyntax`]: a line's count of
/// numbers, a word that is not a number) are bad usage; a file that cannot be read is not.
pub fn points_error(e: anyhow::Error) -> anyhow::Error {
    if e.is::<crate::points::PointsSyntax>() {
        usage(e)
    } else {
        e
    }
}

/// An op's error, classified: a request refused before any work (parameters, a size over a
/// limit, a mode the driver lacks, a request the host refuses) is bad usage (exit 2); a failure
/// of the device or the host (a lost device, a Vulkan error, memory) is a runtime failure.
pub fn op_error(e: crate::gpu::ops::OpError) -> anyhow::Error {
    classify(e.into())
}

/// [`op_error`] of an `anyhow` error that may hold an op's error (anything else is kept).
pub fn classify(e: anyhow::Error) -> anyhow::Error {
    use crate::gpu::{ops::OpError, GpuError};
    let refused = matches!(
        e.downcast_ref::<OpError>(),
        Some(
            OpError::Invalid { .. }
                | OpError::TooLarge { .. }
                | OpError::DriverUnsupported { .. }
                | OpError::Gpu(GpuError::Invalid(_))
        )
    );
    if refused {
        usage(e)
    } else {
        e
    }
}

/// Refuses `rgba8-srgb` for a volume before anything is read: volumes have no sRGB format.
pub fn check_volume_format(format: crate::texture::Format) -> Result<()> {
    if format == crate::texture::Format::Rgba8Srgb {
        return Err(usage(anyhow::anyhow!(
            "--format rgba8-srgb: volumes have no sRGB format (r8, rgba8, r32f, rgba32f)"
        )));
    }
    Ok(())
}

/// How a command ended when it did not fail with an error.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    /// Exit 0.
    Success,
    /// Exit 1: a comparison failed (the command has said which).
    Failure,
}

/// The environment variables the README documents: an empty one means unset, as it does in a
/// shell (`TEXMAP_DEVICE= texmap ...`), so clap never sees an empty value.
pub const ENV_VARS: &[&str] = &[
    "TEXMAP_DEVICE",
    "TEXMAP_VALIDATION",
    "TEXMAP_SHADER_DIR",
    "TEXMAP_TIMEOUT",
    "TEXMAP_MEMORY_LIMIT",
    "TEXMAP_TIMESTAMPS",
    "TEXMAP_FENCE_POLL_US",
    "TEXMAP_DISABLE_FEATURES",
    "TEXMAP_MAX_WORKGROUP_INVOCATIONS",
];

/// The boolean variables among [`ENV_VARS`] (see [`crate::gpu::parse_flag`]).
pub const BOOL_ENV_VARS: &[&str] = &["TEXMAP_VALIDATION", "TEXMAP_TIMESTAMPS"];

/// Runs an image-writing command with its `--golden` check before (the flags) and after (the
/// comparison).
fn with_golden(
    g: &golden::GoldenArgs,
    output: Option<&std::path::Path>,
    run: impl FnOnce() -> Result<Outcome>,
) -> Result<Outcome> {
    g.validate(output)?;
    let outcome = run()?;
    g.finish(output, outcome)
}

/// A `--shader-dir` (`TEXMAP_SHADER_DIR`) that is missing or a file is named as such, before a
/// shader is looked for in it.
fn check_shader_dir(g: &GlobalArgs) -> Result<()> {
    let Some(dir) = &g.shader_dir else {
        return Ok(());
    };
    let why = match std::fs::metadata(dir) {
        Ok(m) if m.is_dir() => return Ok(()),
        Ok(_) => "is a file, not a folder".to_string(),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => "no such folder".to_string(),
        Err(e) => format!("cannot read it: {e}"),
    };
    Err(usage(anyhow::anyhow!(
        "--shader-dir {} (TEXMAP_SHADER_DIR): {why}; give a folder laid out like shaders/",
        dir.display()
    )))
}

/// Entry point of the `texmap` binary.
pub fn main() -> ExitCode {
    for k in ENV_VARS {
        if std::env::var_os(k).is_some_and(|v| v.is_empty()) {
            // Edition 2021, so not `unsafe`; still done first, before any thread exists.
            std::env::remove_var(k);
        }
    }
    // Boolean variables take the documented words only: `TEXMAP_VALIDATION=maybe` is refused
    // (clap's `FalseyValueParser` would take it as on).
    for k in BOOL_ENV_VARS {
        if let Some(v) = std::env::var_os(k) {
            if v.to_str().and_then(crate::gpu::parse_flag).is_none() {
                eprintln!(
                    "texmap: error: {k}={:?}: not a boolean; expected {}",
                    v.to_string_lossy(),
                    crate::gpu::FLAG_WORDS
                );
                return ExitCode::from(2);
            }
        }
    }
    let cli = Cli::parse();
    // naga's SPIR-V reader warns about decorations it ignores (NoContraction from `precise`),
    // and its validator logs as an error what it also returns (`shaders --emit --lang msl`
    // prints that as a note): noise for users, shown from -vv on.
    let level = match cli.global.verbose {
        0 => "warn,naga=off",
        1 => "info,naga=off",
        _ => "debug",
    };
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or(level))
        .format_timestamp(None)
        .init();
    if let Some(limit) = cli.global.memory_limit {
        crate::budget::set_host_limit(limit);
    }
    let ctx = CliCtx {
        global: cli.global.clone(),
    };
    let result = check_shader_dir(&cli.global).and_then(|()| match &cli.command {
        Command::Info(a) => info::run(a, &ctx),
        Command::Shaders(a) => shaders::run(a, &ctx),
        Command::Compare(a) => compare::run(a, &ctx),
        Command::Conformance(a) => conformance::run(a, &ctx),
        Command::Watch(a) => watch::run(a, &ctx),
        Command::Bench(a) => bench::run(a, &ctx),
        Command::Demo(a) => demo::run(a, &ctx),
        Command::Noise(a) => with_golden(&a.golden, a.output.as_deref(), || noise::run(a, &ctx)),
        Command::Sample(a) => with_golden(&a.run.golden, a.run.output.as_deref(), || {
            sample::run(a, &ctx)
        }),
        Command::Volume(a) => with_golden(&a.run.golden, a.run.output.as_deref(), || {
            volume::run(a, &ctx)
        }),
        Command::Mip(a) => mip::run(a, &ctx),
        Command::Render(a) => {
            with_golden(&a.golden, Some(a.out.as_path()), || render::run(a, &ctx))
        }
    });
    // What the last `out!` left in stdout's buffer is written now, so its failure is seen.
    let result = result.and_then(|o| out::flush().map(|()| o));
    match result {
        Ok(Outcome::Success) => ExitCode::SUCCESS,
        Ok(Outcome::Failure) => ExitCode::from(1),
        // The reader has gone (`texmap info | head -1`): nothing more to say, to no one. The
        // status is a Unix tool's killed by SIGPIPE (128 + 13), not success: the run was cut
        // short, so a failing comparison piped into `head` must not read as a pass.
        Err(e) if e.is::<out::StdoutClosed>() => ExitCode::from(141),
        Err(e) => {
            eprintln!("texmap: error: {e}");
            for cause in e.chain().skip(1) {
                eprintln!("  caused by: {cause}");
            }
            if e.is::<UsageError>() {
                ExitCode::from(2)
            } else {
                ExitCode::from(1)
            }
        }
    }
}
