//! The command line: one file per subcommand, each with `Args` and `run`.
//!
//! Exit codes: 0 success, 1 a failed comparison or run, 2 bad usage (clap's own).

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
pub mod sample;
pub mod shaders;
pub mod volume;
pub mod watch;

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};

use crate::gpu::{Gpu, GpuOptions};

/// Options accepted before or after any subcommand.
#[derive(Debug, Clone, clap::Args)]
pub struct GlobalArgs {
    /// Use the first Vulkan device whose name contains this (case-insensitive).
    #[arg(long, global = true, env = "TEXMAP_DEVICE", value_name = "SUBSTRING")]
    pub device: Option<String>,
    /// Enable the Khronos validation layer; any validation error fails the command.
    /// `TEXMAP_VALIDATION`: 1/true/yes/on enable it, 0/false/no/off or empty do not.
    #[arg(long, global = true, env = "TEXMAP_VALIDATION",
          action = clap::ArgAction::SetTrue,
          value_parser = clap::builder::FalseyValueParser::new())]
    pub validation: bool,
    /// Load shaders from DIR (laid out like shaders/) instead of the embedded copies.
    #[arg(long, global = true, env = "TEXMAP_SHADER_DIR", value_name = "DIR")]
    pub shader_dir: Option<PathBuf>,
    /// Seconds a GPU submission may take before it is an error (default 120).
    #[arg(long, global = true, env = "TEXMAP_TIMEOUT", value_name = "SECS",
          value_parser = parse_timeout)]
    pub timeout: Option<std::time::Duration>,
    /// Microseconds a wait polls its fence, yielding between polls, before it blocks (default
    /// 100; 0 blocks at once).
    #[arg(long, global = true, env = "TEXMAP_FENCE_POLL_US", value_name = "US")]
    pub fence_poll_us: Option<u64>,
    /// Host memory a command may plan to use, e.g. `8G` or `512M` (default: half of physical
    /// memory). Requests are sized before anything is allocated and refused beyond it.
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
    about = "Texture mapping in GLSL compute shaders on Vulkan, held pixel by pixel against a CPU reference"
)]
struct Cli {
    #[command(flatten)]
    global: GlobalArgs,
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Device, driver, limits and features that matter, and every shader's reflected bindings.
    Info(info::Args),
    /// Compile and validate every shader and print its reflected layout.
    Shaders(shaders::Args),
    /// Compare two image files.
    Compare(compare::Args),
    /// Run the registered conformance cases.
    Conformance(conformance::Args),
    /// Watch the shader folder and rerun the matching cases on every save.
    Watch(watch::Args),
    /// Run the benchmarks, each against its anchor.
    Bench(bench::Args),
    /// Write every figure (GPU and CPU side by side) and an index.html.
    Demo(demo::Args),
    /// Perlin's improved noise, the seed's gradient noise, fBm, turbulence, marble, wood,
    /// clouds: an image, a volume or points, on the GPU or the CPU; optionally baked.
    Noise(noise::Args),
    /// Rasterize a mesh (GLSL compute or the CPU reference), textured through the sampler.
    Render(Box<render::Args>),
    /// Sample a 2D texture (GLSL sampler, CPU reference or VkSampler): a view or points.
    Sample(sample::Args),
    /// Sample a volume texture (GLSL sampler, CPU reference or 3D VkSampler): points or a slice.
    Volume(volume::Args),
    /// A mip chain (GLSL compute, CPU reference or vkCmdBlitImage): levels written, verdicts.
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
        let gpu = Gpu::new(&self.gpu_options()).context("cannot open the GPU")?;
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
        est.check(what, gpu.map(|g| crate::budget::device_of(g.info())))?;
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

/// An argument clap accepted but the command refuses (an unknown filter name, a size of zero):
/// bad usage, exit 2 like clap's own errors.
#[derive(Debug, thiserror::Error)]
#[error("{0:#}")]
pub struct UsageError(pub anyhow::Error);

/// Marks an argument-checking error as bad usage (exit 2).
pub fn usage(e: anyhow::Error) -> anyhow::Error {
    anyhow::Error::new(UsageError(e))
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
];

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

/// Entry point of the `texmap` binary.
pub fn main() -> ExitCode {
    for k in ENV_VARS {
        if std::env::var_os(k).is_some_and(|v| v.is_empty()) {
            // Edition 2021, so not `unsafe`; still done first, before any thread exists.
            std::env::remove_var(k);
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
    let result = match &cli.command {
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
    };
    match result {
        Ok(Outcome::Success) => ExitCode::SUCCESS,
        Ok(Outcome::Failure) => ExitCode::from(1),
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
