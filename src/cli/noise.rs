//! `texmap noise`: evaluate a noise kind over an image or volume, or at a list of points, on the
//! GPU or with the CPU reference; optionally bake it into a volume and sample that back.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{bail, ensure, Context, Result};

use super::{CliCtx, Outcome};
use crate::compare::{compare, field_image, Field, Tolerance};
use crate::gpu::ops::bake as gpu_bake;
use crate::gpu::ops::noise::{noise_grid, noise_points, GpuNoiseTables};
use crate::pair::noise::colour_field;
use crate::pair::noise::{fields, run_grid, run_points};
use crate::params::noise::{BaseNoise, NoiseKind, NoiseParams, MAX_OCTAVES};
use crate::reference::bake as ref_bake;
use crate::reference::noise::{evaluate, evaluate_grid, NoiseTables};
use crate::texture::parse_dims;

/// Arguments of `texmap noise`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// perlin (improved noise 2002), gradient (the seed's sum, Shirley), simplex (simplex
    /// noise with an integer hash, no tables: simdnoise's), fbm, turbulence, marble, wood or
    /// clouds.
    #[arg(long, default_value = "perlin")]
    pub kind: String,
    /// The noise the fractal kinds sum: perlin (the default), gradient or simplex.
    #[arg(long)]
    pub base: Option<String>,
    /// 2 (the plane z = 0, four lattice corners) or 3.
    #[arg(long, default_value_t = 3)]
    pub dims: u32,
    /// Output size WxH, or WxHxD for a volume (--dims 3).
    #[arg(long, default_value = "512x512")]
    pub size: String,
    /// Noise units across the image's width (grid), or the factor applied to --points
    /// coordinates. Default 8 for a grid, 1 for points.
    #[arg(long, allow_hyphen_values = true)]
    pub scale: Option<f64>,
    /// Noise coordinates of the grid's corner, `X,Y` (default 0,0; wood: centred on the rings'
    /// axis).
    #[arg(long, allow_hyphen_values = true)]
    pub offset: Option<String>,
    /// Octaves of the fractal kinds (1..=16, default 5).
    #[arg(long)]
    pub octaves: Option<u32>,
    /// Amplitude ratio between octaves of the fractal kinds (default 0.5).
    #[arg(long, allow_hyphen_values = true)]
    pub gain: Option<f32>,
    /// Frequency ratio between octaves of the fractal kinds (default 2).
    #[arg(long)]
    pub lacunarity: Option<f32>,
    /// 0: Perlin's permutation; any other seed: a deterministic shuffle.
    #[arg(long, default_value_t = 0)]
    pub seed: u32,
    /// The slice z = Z of a 3D noise (the first slice of a volume); needs --dims 3.
    #[arg(long, allow_hyphen_values = true)]
    pub z: Option<f32>,
    /// Marble's stripe / wood's ring frequency k (default: marble 4, wood 3).
    #[arg(long, allow_hyphen_values = true)]
    pub frequency: Option<f32>,
    /// Marble's / wood's turbulence amplitude a (default: marble 4, wood 0.5).
    #[arg(long, allow_hyphen_values = true)]
    pub amplitude: Option<f32>,
    /// Clouds: fBm at or below this is clear sky (default -0.1).
    #[arg(long, allow_hyphen_values = true)]
    pub cloud_lo: Option<f32>,
    /// Clouds: fBm at or above this is full cloud (default 0.5).
    #[arg(long, allow_hyphen_values = true)]
    pub cloud_hi: Option<f32>,
    /// Evaluate at the `x y z` lines of FILE (`x y` with --dims 2) times --scale instead of a
    /// grid; prints one value a line (17 significant digits on the CPU, 9 on the GPU).
    #[arg(long, value_name = "FILE")]
    pub points: Option<PathBuf>,
    /// OUT.png (grey or the kind's colour ramp; a volume's slices side by side), OUT.raw
    /// (little-endian f32, x fastest), or a text file for --points (default stdout).
    #[arg(short = 'o', long = "output", value_name = "OUT")]
    pub output: Option<PathBuf>,
    /// `--golden FILE.png`, `--update-golden`, `--tolerance`.
    #[command(flatten)]
    pub golden: super::golden::GoldenArgs,
    /// gpu (noise.comp) or cpu (the f64 reference). With --compare both run; this one's
    /// values are written.
    #[arg(long, value_enum, default_value = "gpu")]
    pub backend: super::NoiseBackend,
    /// Run both backends and compare them under the derived per-sample bound.
    #[arg(long)]
    pub compare: bool,
    /// Bake the noise into a WxHxD volume covering the output and sample it back trilinearly,
    /// on the chosen backend: on the GPU it also reports the volume's memory and the speed-up
    /// against direct evaluation; with --compare the GPU's bake is held to the CPU's.
    #[arg(long, value_name = "WxHxD")]
    pub bake: Option<String>,
}

fn parse_pair(s: &str, what: &str) -> Result<[f32; 2]> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    ensure!(parts.len() == 2, "{what} {s:?}: expected X,Y");
    let mut out = [0.0f32; 2];
    for (o, p) in out.iter_mut().zip(&parts) {
        *o = p
            .parse()
            .map_err(|_| anyhow::anyhow!("{what} {s:?}: {p:?} is not a number"))?;
        ensure!(o.is_finite(), "{what} {s:?}: {p:?} is not finite");
    }
    Ok(out)
}

/// A flag `kind` does not read would change nothing: refused by name.
fn check_flags_read(args: &Args, kind: NoiseKind) -> Result<()> {
    let given = |name: &str, on: bool| on.then(|| name.to_string());
    let fractal = kind.is_fractal();
    let stripes = matches!(kind, NoiseKind::Marble | NoiseKind::Wood);
    let ignored: Vec<String> = [
        given("--base", args.base.is_some() && !fractal),
        given("--octaves", args.octaves.is_some() && !fractal),
        given("--gain", args.gain.is_some() && !fractal),
        given("--lacunarity", args.lacunarity.is_some() && !fractal),
        given("--frequency", args.frequency.is_some() && !stripes),
        given("--amplitude", args.amplitude.is_some() && !stripes),
        given(
            "--cloud-lo",
            args.cloud_lo.is_some() && kind != NoiseKind::Clouds,
        ),
        given(
            "--cloud-hi",
            args.cloud_hi.is_some() && kind != NoiseKind::Clouds,
        ),
    ]
    .into_iter()
    .flatten()
    .collect();
    ensure!(
        ignored.is_empty(),
        "{}: not read by --kind {} (--base, --octaves, --gain and --lacunarity are for the \
         fractal kinds fbm, turbulence, marble, wood and clouds; --frequency and --amplitude \
         for marble and wood; --cloud-lo and --cloud-hi for clouds)",
        ignored.join(", "),
        kind.name()
    );
    Ok(())
}

/// The grid of `--size`, `--scale`, `--offset` and `--z` into `p` (wood centred on its rings'
/// axis by default).
fn set_grid(args: &Args, kind: NoiseKind, p: &mut NoiseParams) -> Result<()> {
    let dims = if args.size.matches('x').count() == 2 {
        parse_dims(&args.size, 3)?
    } else {
        parse_dims(&args.size, 2)?
    };
    ensure!(
        dims.len() == 2 || args.dims == 3,
        "--size {}: a volume needs --dims 3",
        args.size
    );
    let scale = args.scale.unwrap_or(8.0);
    ensure!(
        scale.is_finite() && scale > 0.0,
        "--scale {scale}: expected a positive number"
    );
    let step = (scale / dims[0] as f64) as f32;
    let off = match &args.offset {
        Some(o) => parse_pair(o, "--offset")?,
        None if kind == NoiseKind::Wood => {
            let half = -(scale / 2.0) as f32;
            [half, half * dims[1] as f32 / dims[0] as f32]
        }
        None => [0.0, 0.0],
    };
    let z = args.z.unwrap_or(0.0);
    ensure!(z.is_finite(), "--z {z}: not finite");
    p.width = dims[0];
    p.height = dims[1];
    p.depth = dims.get(2).copied().unwrap_or(1);
    p.origin = [off[0], off[1], z, 0.0];
    // A slice sits at z = Z exactly; a volume's voxel centres start half a step above.
    p.step = [step, step, if p.depth > 1 { step } else { 0.0 }, 0.0];
    Ok(())
}

/// The params the arguments describe (grid size filled in for a grid).
fn params(args: &Args) -> Result<NoiseParams> {
    let kind = NoiseKind::from_name(&args.kind).with_context(|| {
        format!(
            "--kind {:?}: expected perlin, gradient, simplex, fbm, turbulence, marble, wood \
             or clouds",
            args.kind
        )
    })?;
    let base = match args.base.as_deref().unwrap_or("perlin") {
        "perlin" | "improved" => BaseNoise::Improved,
        "gradient" => BaseNoise::Gradient,
        "simplex" => BaseNoise::Simplex,
        other => bail!("--base {other:?}: expected perlin, gradient or simplex"),
    };
    check_flags_read(args, kind)?;
    let fractal = kind.is_fractal();
    let octaves = args.octaves.unwrap_or(5);
    ensure!(
        args.dims == 2 || args.dims == 3,
        "--dims {}: expected 2 or 3",
        args.dims
    );
    ensure!(
        args.z.is_none() || args.dims == 3,
        "--z needs --dims 3 (a 2D noise is the plane z = 0)"
    );
    ensure!(
        (1..=MAX_OCTAVES).contains(&octaves),
        "--octaves {octaves}: expected 1..={MAX_OCTAVES}"
    );
    let mut p = NoiseParams {
        kind: kind as u32,
        base: base as u32,
        dims: args.dims,
        octaves: if fractal { octaves } else { 1 },
        gain: args.gain.unwrap_or(0.5),
        lacunarity: args.lacunarity.unwrap_or(2.0),
        frequency: args
            .frequency
            .unwrap_or(if kind == NoiseKind::Wood { 3.0 } else { 4.0 }),
        amplitude: args
            .amplitude
            .unwrap_or(if kind == NoiseKind::Wood { 0.5 } else { 4.0 }),
        cloud_lo: args.cloud_lo.unwrap_or(-0.1),
        cloud_hi: args.cloud_hi.unwrap_or(0.5),
        ..NoiseParams::default()
    };
    if args.points.is_none() {
        set_grid(args, kind, &mut p)?;
    }
    p.validate().context("noise parameters")?;
    Ok(p)
}

/// Host bytes per grid sample (estimates): the f64 values, the PNG's tiled copy, colours and
/// pixels; with --compare the GPU values, the reference, its bounds and the fields.
const HOST_BYTES_PER_SAMPLE: u64 = 64;
const COMPARE_BYTES_PER_SAMPLE: u64 = 96;

/// The grid's output file and its extension (`png` or `raw`), checked (usage errors).
fn grid_output(args: &Args) -> Result<(&PathBuf, String)> {
    let usage = super::usage;
    let output = args
        .output
        .as_ref()
        .context("-o OUT.png or OUT.raw is required for a grid (or give --points)")
        .map_err(usage)?;
    let ext = output
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    if !(ext == "png" || ext == "raw") || output.is_dir() {
        return Err(usage(anyhow::anyhow!(
            "-o {}: expected a .png or .raw file",
            output.display()
        )));
    }
    Ok((output, ext))
}

/// The grid's job (and its bake into `bake`) sized against the budget before anything is
/// allocated: per sample the values on each side, the comparison's, the bake's voxels.
fn check_grid_memory(
    ctx: &CliCtx,
    args: &Args,
    p: &NoiseParams,
    bake: Option<NoiseParams>,
    gpu: Option<&crate::gpu::Gpu>,
) -> Result<()> {
    let (samples, needs_gpu) = (p.sample_count(), gpu.is_some());
    let voxels = bake.map_or(0, |v| v.sample_count());
    let mut host = samples * HOST_BYTES_PER_SAMPLE;
    let mut device = 0;
    if args.compare {
        host += samples * COMPARE_BYTES_PER_SAMPLE;
    }
    if needs_gpu {
        // The values (and, baking, the direct evaluation it is timed against).
        device += samples * 4 * if bake.is_some() { 2 } else { 1 };
        host += samples * 4;
    }
    if bake.is_some() {
        // f32 voxels on the GPU; f64 voxels and their bounds on the CPU.
        device += voxels * 4;
        host += voxels * 16 + samples * 32;
    }
    ctx.check_memory(
        &format!(
            "noise {}x{}x{}{}",
            p.width,
            p.height,
            p.depth,
            bake.map_or(String::new(), |v| format!(
                " baked into {}x{}x{}",
                v.width, v.height, v.depth
            ))
        ),
        crate::budget::Estimate { host, device },
        gpu,
    )?;
    Ok(())
}

/// The grid's values through a bake into `vol` (the GPU's where it ran on the GPU, else the
/// CPU's), and with `--compare` the bake's checks printed (a failure sets `outcome`).
fn baked_values(
    args: &Args,
    gpu: Option<&crate::gpu::Gpu>,
    p: &NoiseParams,
    vol: &NoiseParams,
    tables: &NoiseTables,
    on_gpu: bool,
    outcome: &mut Outcome,
) -> Result<Vec<f64>> {
    let bp = ref_bake::bake_params(
        vol,
        [p.width, p.height, p.depth, 0],
        [p.origin[0], p.origin[1], p.origin[2]],
        [p.step[0], p.step[1], p.step[2]],
    );
    let cpu = || -> Vec<f64> {
        let voxels = evaluate_grid(vol, tables);
        ref_bake::sample_grid(&bp, &voxels)
    };
    Ok(match gpu {
        Some(gpu) => {
            let (sampled, gpu_vox) = bake_and_sample(gpu, tables, p, vol, &bp)?;
            if args.compare {
                let (mut exact, mut f32p) = (Vec::new(), Vec::new());
                for k in 0..p.depth {
                    for j in 0..p.height {
                        for i in 0..p.width {
                            let (e, f) = ref_bake::out_point(&bp, i, j, k);
                            exact.push(e);
                            f32p.push(f);
                        }
                    }
                }
                let r = crate::pair::noise::bake_checks(
                    vol,
                    tables,
                    &gpu_vox,
                    &bp,
                    &exact,
                    &f32p,
                    sampled.clone(),
                    p.width,
                    p.height * p.depth,
                )?;
                for c in &r.checks {
                    outln!("{}", c.comparison)?;
                    if !c.comparison.passed {
                        *outcome = Outcome::Failure;
                    }
                }
            }
            if on_gpu {
                sampled
            } else {
                cpu()
            }
        }
        None => cpu(),
    })
}

/// Runs `texmap noise`.
pub fn run(args: &Args, ctx: &CliCtx) -> Result<Outcome> {
    let usage = super::usage;
    let p = params(args).map_err(usage)?;
    let on_gpu = args.backend == super::NoiseBackend::Gpu;
    let tables = NoiseTables::new(args.seed);
    if let Some(path) = &args.points {
        return run_points_file(args, ctx, &p, &tables, on_gpu, path);
    }
    let (output, ext) = grid_output(args)?;
    let bake = match &args.bake {
        Some(spec) => Some(bake_volume(&p, spec).map_err(usage)?),
        None => None,
    };
    let needs_gpu = on_gpu || args.compare;
    let gpu = if needs_gpu { Some(ctx.gpu()?) } else { None };
    check_grid_memory(ctx, args, &p, bake, gpu.as_ref())?;
    let mut outcome = Outcome::Success;
    let values: Vec<f64> = if let Some(vol) = bake {
        baked_values(args, gpu.as_ref(), &p, &vol, &tables, on_gpu, &mut outcome)?
    } else if let (Some(gpu), true) = (&gpu, args.compare) {
        let gt = GpuNoiseTables::upload(gpu, &tables)?;
        let run = run_grid(gpu, &tables, &gt, &p)?;
        let (g, r, tol) = fields(&p, &run, p.width, p.height * p.depth);
        let c = compare("GPU noise.comp vs CPU reference", &g, &r, &tol)?;
        outln!("{c}")?;
        if !c.passed {
            outcome = Outcome::Failure;
        }
        run.output(&p, on_gpu)
    } else if let Some(gpu) = &gpu {
        let gt = GpuNoiseTables::upload(gpu, &tables)?;
        let t = Instant::now();
        let (v, stats) = noise_grid(gpu, &gt, &p)?;
        log::info!(
            "GPU {:.2} ms (wall {:.2} ms)",
            stats.gpu_ns.unwrap_or(f64::NAN) / 1e6,
            t.elapsed().as_secs_f64() * 1e3
        );
        v.iter().map(|&x| x as f64).collect()
    } else {
        evaluate_grid(&p, &tables)
    };
    write_grid(output, &ext, &p, &values)?;
    outln!(
        "wrote {} ({}x{}x{} {} samples{}, {})",
        output.display(),
        p.width,
        p.height,
        p.depth,
        NoiseKind::from_u32(p.kind).map(|k| k.name()).unwrap_or("?"),
        if bake.is_some() { ", baked" } else { "" },
        if on_gpu { "gpu" } else { "cpu" }
    )?;
    if let Some(gpu) = &gpu {
        ctx.check_validation(gpu)?;
    }
    Ok(outcome)
}

/// Writes grid values as PNG (slices side by side) or raw little-endian f32.
fn write_grid(path: &Path, ext: &str, p: &NoiseParams, values: &[f64]) -> Result<()> {
    crate::texture::create_parent(path)?;
    if ext == "raw" {
        let bytes: Vec<u8> = values
            .iter()
            .flat_map(|&v| (v as f32).to_le_bytes())
            .collect();
        return std::fs::write(path, bytes)
            .with_context(|| format!("cannot write {}", path.display()));
    }
    let (w, h, d) = (p.width as usize, p.height as usize, p.depth as usize);
    // Slices side by side: pixel (x, y) of slice k goes to column k * w + x.
    let mut tiled = vec![0.0; values.len()];
    for k in 0..d {
        for y in 0..h {
            for x in 0..w {
                tiled[y * w * d + k * w + x] = values[(k * h + y) * w + x];
            }
        }
    }
    let field = colour_field(p, &tiled, (w * d) as u32, h as u32);
    crate::texture::save_image(&field_image(&field), path)
}

/// The volume `--bake WxHxD` asks for: it spans the output grid's extent (one voxel layer's
/// worth of depth when the output is a slice).
fn bake_volume(p: &NoiseParams, spec: &str) -> Result<NoiseParams> {
    let d = parse_dims(spec, 3).with_context(|| format!("--bake {spec}"))?;
    ensure!(p.dims == 3, "--bake needs --dims 3 (the volume is 3D)");
    let extent = [
        p.step[0] as f64 * p.width as f64,
        p.step[1] as f64 * p.height as f64,
        (p.step[2] as f64 * p.depth as f64).max(p.step[0] as f64 * d[2] as f64),
    ];
    let vstep = [0, 1, 2].map(|a| (extent[a] / d[a] as f64) as f32);
    let z0 = if p.depth > 1 {
        p.origin[2]
    } else {
        p.origin[2] - vstep[2] * d[2] as f32 / 2.0
    };
    let vol = NoiseParams {
        width: d[0],
        height: d[1],
        depth: d[2],
        origin: [p.origin[0], p.origin[1], z0, 0.0],
        step: [vstep[0], vstep[1], vstep[2], 0.0],
        count: 0,
        ..*p
    };
    vol.validate().with_context(|| format!("--bake {spec}"))?;
    Ok(vol)
}

/// Bakes `vol` on the GPU, samples it back at `p`'s grid, and prints the memory, the times
/// and the speed-up against direct evaluation. Returns the samples and the GPU's voxels.
fn bake_and_sample(
    gpu: &crate::gpu::Gpu,
    tables: &NoiseTables,
    p: &NoiseParams,
    vol: &NoiseParams,
    bp: &crate::params::noise::BakeParams,
) -> Result<(Vec<f64>, Vec<f64>)> {
    let d = [vol.width, vol.height, vol.depth];
    let bp = *bp;
    let gt = GpuNoiseTables::upload(gpu, tables)?;
    let baked = gpu_bake::bake(gpu, &gt, vol)?;
    let out = gpu_bake::out_buffer(gpu, &bp)?;
    let direct_out = crate::gpu::ops::noise::grid_buffer(gpu, p, "direct noise")?;
    let (mut sample_ns, mut direct_ns) = (f64::MAX, f64::MAX);
    for _ in 0..3 {
        let s = gpu_bake::sample_grid_into(gpu, &baked, &bp, &out)?;
        sample_ns = sample_ns.min(s.gpu_ns.unwrap_or(s.wall.as_nanos() as f64));
        let s = crate::gpu::ops::noise::noise_grid_into(
            gpu,
            &gt,
            p,
            &direct_out,
            crate::gpu::ops::noise::SAMPLES_PER_INVOCATION,
        )?;
        direct_ns = direct_ns.min(s.gpu_ns.unwrap_or(s.wall.as_nanos() as f64));
    }
    let bake_ns = baked
        .stats
        .gpu_ns
        .unwrap_or(baked.stats.wall.as_nanos() as f64);
    let sampled: Vec<f64> = out.read(gpu)?.iter().map(|&x| x as f64).collect();
    let direct: Vec<f64> = direct_out.read(gpu)?.iter().map(|&x| x as f64).collect();
    let n = sampled.len() as u32;
    let c = compare(
        "baked + trilinear vs direct evaluation (information: interpolation error, no bound)",
        &Field::new(n, 1, 1, sampled.clone()),
        &Field::new(n, 1, 1, direct),
        &Tolerance::Abs {
            eps: f64::INFINITY,
            why: "reported, not judged: trilinear interpolation of a band-limited noise".into(),
        },
    )?;
    outln!(
        "bake: volume {}x{}x{} f32 = {:.2} MiB (a texture of the same size in R8 would be {:.2} MiB)",
        d[0],
        d[1],
        d[2],
        baked.bytes() as f64 / (1 << 20) as f64,
        baked.bytes() as f64 / 4.0 / (1 << 20) as f64
    )?;
    outln!(
        "bake: baking {:.2} ms; sampling {} samples {:.2} ms vs direct evaluation {:.2} ms: \
         speed-up {:.2}x (break-even after {:.1} evaluations of the output)",
        bake_ns / 1e6,
        n,
        sample_ns / 1e6,
        direct_ns / 1e6,
        direct_ns / sample_ns,
        bake_ns / (direct_ns - sample_ns).max(1e-9)
    )?;
    outln!(
        "bake: difference to direct evaluation: max {:.3e}, rmse {:.3e}",
        c.max_abs[0],
        c.rmse
    )?;
    let voxels = gpu_bake::read_voxels(gpu, &baked)?
        .iter()
        .map(|&v| v as f64)
        .collect();
    Ok((sampled, voxels))
}

fn run_points_file(
    args: &Args,
    ctx: &CliCtx,
    p: &NoiseParams,
    tables: &NoiseTables,
    on_gpu: bool,
    path: &Path,
) -> Result<Outcome> {
    let usage = |m: &str| Err(super::usage(anyhow::anyhow!("{m}")));
    if args.bake.is_some() {
        return usage("--bake works on a grid, not with --points");
    }
    if args.z.is_some() {
        return usage("--z applies to a grid, not to --points");
    }
    let cols = p.dims as usize;
    let rows = crate::points::read_points(path, cols).map_err(super::points_error)?;
    if rows.is_empty() {
        return Err(super::usage(anyhow::anyhow!(
            "{}: no points",
            path.display()
        )));
    }
    let scale = args.scale.unwrap_or(1.0);
    if !scale.is_finite() {
        return usage(&format!("--scale {scale}: not finite"));
    }
    let pts: Vec<[f64; 3]> = rows
        .iter()
        .map(|r| {
            [
                r[0] * scale,
                r[1] * scale,
                if cols == 3 { r[2] * scale } else { 0.0 },
            ]
        })
        .collect();
    let mut outcome = Outcome::Success;
    let lines: Vec<String> = if on_gpu || args.compare {
        let gpu = ctx.gpu()?;
        let gt = GpuNoiseTables::upload(&gpu, tables)?;
        let values: Vec<f64> = if args.compare {
            let run = run_points(&gpu, tables, &gt, p, &pts)?;
            let (g, r, tol) = fields(p, &run, pts.len() as u32, 1);
            let c = compare("GPU noise.comp vs CPU reference", &g, &r, &tol)?;
            eprintln!("{c}");
            if !c.passed {
                outcome = Outcome::Failure;
            }
            run.output(p, on_gpu)
        } else {
            let p32: Vec<[f32; 3]> = pts.iter().map(|q| q.map(|c| c as f32)).collect();
            let (v, _) = noise_points(&gpu, &gt, p, &p32)?;
            v.iter().map(|&x| x as f64).collect()
        };
        ctx.check_validation(&gpu)?;
        if on_gpu {
            values.iter().map(|v| format!("{v:.8e}")).collect()
        } else {
            values.iter().map(|v| format!("{v:.16e}")).collect()
        }
    } else {
        pts.iter()
            .map(|q| format!("{:.16e}", evaluate(p, tables, *q)))
            .collect()
    };
    let mut text = lines.join("\n");
    text.push('\n');
    match &args.output {
        Some(out) => {
            std::fs::write(out, text).with_context(|| format!("cannot write {}", out.display()))?
        }
        None => super::out::write_bytes(text.as_bytes())?,
    }
    Ok(outcome)
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        args: Args,
    }

    fn parse(argv: &[&str]) -> Result<NoiseParams> {
        let cli = Cli::try_parse_from(std::iter::once("noise").chain(argv.iter().copied()))
            .map_err(|e| anyhow::anyhow!("{e}"))?;
        params(&cli.args)
    }

    #[test]
    fn grid_arguments_make_params() {
        let p = parse(&[
            "--kind",
            "fbm",
            "--size",
            "200x100",
            "--scale",
            "4",
            "--octaves",
            "6",
        ])
        .unwrap();
        assert_eq!((p.width, p.height, p.depth, p.octaves), (200, 100, 1, 6));
        assert_eq!(p.step[0], 0.02);
        let v = parse(&["--size", "8x8x4", "--z", "1.5"]).unwrap();
        assert_eq!((v.depth, v.origin[2], v.step[2]), (4, 1.5, 1.0));
        let w = parse(&["--kind", "wood", "--size", "100x100"]).unwrap();
        assert_eq!((w.origin[0], w.frequency), (-4.0, 3.0));
    }

    #[test]
    fn bad_arguments_name_the_problem() {
        let cases: [(&[&str], &str); 7] = [
            (&["--kind", "worley"], "--kind"),
            (&["--kind", "fbm", "--octaves", "17"], "--octaves 17"),
            (&["--dims", "2", "--z", "1"], "--z needs --dims 3"),
            (
                &["--dims", "2", "--size", "4x4x4"],
                "a volume needs --dims 3",
            ),
            (&["--size", "0x4"], "at least 1"),
            (&["--scale", "-1"], "--scale"),
            (&["--base", "value"], "--base"),
        ];
        for (argv, want) in cases {
            let e = parse(argv).unwrap_err();
            assert!(format!("{e:#}").contains(want), "{argv:?}: {e:#}");
        }
    }
}
