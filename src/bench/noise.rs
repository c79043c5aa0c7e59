//! Noise benchmarks, each against its anchor in the same run: improved noise (3D, one octave)
//! and 8-octave fBm over a 2048x2048 slice against the `noise` crate (f64, one thread) and the
//! project's own CPU reference; the same at incoherent random points; and sampling a baked
//! volume back against evaluating the noise directly.
//!
//! GPU figures are the dispatch's timestamp interval (no upload, no readback); CPU figures are
//! host time on one thread. Every sample is the same function of the same coordinates on both
//! sides of a row, except the `noise` crate, which has its own permutation and gradients.

use anyhow::Result;
use noise::{Fbm, MultiFractal, NoiseFn, Perlin};

use super::{measure, time_secs, BenchOpts, BenchRow, Stats};
use crate::gpu::ops::bake as gpu_bake;
use crate::gpu::ops::noise::{
    grid_buffer, noise_grid_into, GpuNoiseTables, SAMPLES_PER_INVOCATION,
};
use crate::gpu::Gpu;
use crate::params::noise::{NoiseKind, NoiseParams};
use crate::reference::bake::bake_params;
use crate::reference::noise::{evaluate, grid_point, NoiseTables};

/// The benchmark slice: `n x n` samples over 8x8 noise units at z = 0.37 (256 samples per
/// lattice cell along a row).
fn slice(kind: NoiseKind, octaves: u32, n: u32) -> NoiseParams {
    let s = 8.0 / n as f32;
    NoiseParams {
        kind: kind as u32,
        octaves,
        dims: 3,
        width: n,
        height: n,
        depth: 1,
        origin: [0.0, 0.0, 0.37, 0.0],
        step: [s, s, 0.0, 0.0],
        ..NoiseParams::default()
    }
}

fn msamps(samples: u64, secs: f64) -> f64 {
    samples as f64 / secs / 1e6
}

fn gpu_grid(gpu: &Gpu, gt: &GpuNoiseTables, p: &NoiseParams, runs: usize) -> Result<Stats> {
    let out = grid_buffer(gpu, p, "bench noise")?;
    measure(runs, || {
        let s = noise_grid_into(gpu, gt, p, &out, SAMPLES_PER_INVOCATION)?;
        Ok(msamps(
            p.sample_count(),
            s.gpu_ns.unwrap_or(s.wall.as_nanos() as f64) / 1e9,
        ))
    })
}

/// Rows of `step`-strided samples of the slice on the CPU (a sub-grid, so the anchor runs in a
/// reasonable time; throughput is per sample).
fn cpu_rows(p: &NoiseParams, stride: u32) -> Vec<[f64; 3]> {
    let mut pts = Vec::new();
    for j in (0..p.height).step_by(stride as usize) {
        for i in 0..p.width {
            pts.push(grid_point(p, i, j, 0));
        }
    }
    pts
}

fn cpu_rate(runs: usize, pts: &[[f64; 3]], f: &dyn Fn([f64; 3]) -> f64) -> Result<Stats> {
    measure(runs, || {
        let mut acc = 0.0;
        let secs = time_secs(|| {
            for &p in pts {
                acc += f(p);
            }
            Ok(())
        })?;
        std::hint::black_box(acc);
        Ok(msamps(pts.len() as u64, secs))
    })
}

/// The printed names of the noise benchmarks: perlin, fBm, points, bake.
pub fn names(opts: &BenchOpts) -> [String; 4] {
    let n = if opts.quick { 512 } else { 2048 };
    let count = (n as usize * n as usize) / 4;
    let v: u64 = if opts.quick { 64 } else { 128 };
    [
        format!("noise perlin 3D 1 octave {n}^2 (GPU)"),
        format!("noise fbm 3D 8 octaves {n}^2 (GPU)"),
        format!("noise perlin 3D at {count} random points (GPU)"),
        format!(
            "noise bake: sample {v}^3 fBm volume ({} MiB) {n}^2",
            (v * v * v * 4) >> 20
        ),
    ]
}

/// Every noise benchmark.
pub fn benches(gpu: &Gpu, opts: &BenchOpts) -> Result<Vec<BenchRow>> {
    let [perlin_name, fbm_name, points_name, bake_name] = names(opts);
    let n = if opts.quick { 512 } else { 2048 };
    let runs = opts.runs.max(5);
    // The CPU anchors evaluate every 8th row (quick: every 2nd): same coordinates, fewer rows.
    let stride = if opts.quick { 2 } else { 8 };
    let t = NoiseTables::new(0);
    let gt = GpuNoiseTables::upload(gpu, &t)?;
    let mut rows = Vec::new();
    let row = BenchRow::msamp;

    let one = slice(NoiseKind::Perlin, 1, n);
    let fbm = slice(NoiseKind::Fbm, 8, n);
    let pts = cpu_rows(&one, stride);
    if opts.wants(&perlin_name) {
        let g = gpu_grid(gpu, &gt, &one, runs)?;
        let crate_perlin = Perlin::new(0);
        let c = cpu_rate(runs, &pts, &|p| crate_perlin.get(p))?;
        rows.push(row(
            perlin_name.clone(),
            g,
            "noise crate Perlin (f64, 1 thread)",
            c,
            Some(3.0),
        ));
        let r = cpu_rate(runs, &pts, &|p| evaluate(&one, &t, p))?;
        rows.push(row(
            perlin_name.clone(),
            g,
            "texmap CPU reference (f64, 1 thread)",
            r,
            None,
        ));
    }
    if opts.wants(&fbm_name) {
        let g = gpu_grid(gpu, &gt, &fbm, runs)?;
        let crate_fbm = Fbm::<Perlin>::new(0)
            .set_octaves(8)
            .set_frequency(1.0)
            .set_lacunarity(2.0)
            .set_persistence(0.5);
        let fpts: Vec<[f64; 3]> = pts.iter().step_by(4).copied().collect();
        let c = cpu_rate(runs, &fpts, &|p| crate_fbm.get(p))?;
        rows.push(row(
            fbm_name.clone(),
            g,
            "noise crate Fbm<Perlin> (f64, 1 thread)",
            c,
            Some(8.0),
        ));
        let r = cpu_rate(runs, &fpts, &|p| evaluate(&fbm, &t, p))?;
        rows.push(row(
            fbm_name.clone(),
            g,
            "texmap CPU reference (f64, 1 thread)",
            r,
            None,
        ));
    }
    if opts.wants(&points_name) {
        // Incoherent input: random points, uploaded once; the dispatch alone is timed.
        let count = (n as usize * n as usize) / 4;
        let mut rng = crate::pair::noise::CaseRng::new(5);
        let pts64: Vec<[f64; 3]> = (0..count)
            .map(|_| [0.0; 3].map(|_| rng.signed() * 100.0))
            .collect();
        let p32: Vec<[f32; 3]> = pts64.iter().map(|p| p.map(|c| c as f32)).collect();
        let g = measure(runs, || {
            let (_, s) = crate::gpu::ops::noise::noise_points(gpu, &gt, &one, &p32)?;
            Ok(msamps(
                count as u64,
                s.gpu_ns.unwrap_or(s.wall.as_nanos() as f64) / 1e9,
            ))
        })?;
        let crate_perlin = Perlin::new(0);
        let sub: Vec<[f64; 3]> = pts64.iter().step_by(8).copied().collect();
        let c = cpu_rate(runs, &sub, &|p| crate_perlin.get(p))?;
        rows.push(row(
            points_name.clone(),
            g,
            "noise crate Perlin (f64, 1 thread)",
            c,
            None,
        ));
    }
    if opts.wants(&bake_name) {
        // Sample a 128^3 volume of 8-octave fBm back over the slice vs evaluating it directly.
        let v = if opts.quick { 64 } else { 128 };
        let s = 8.0 / v as f32;
        let vol = NoiseParams {
            width: v,
            height: v,
            depth: v,
            origin: [0.0, 0.0, 0.37 - 4.0, 0.0],
            step: [s, s, s, 0.0],
            ..fbm
        };
        let baked = gpu_bake::bake(gpu, &gt, &vol)?;
        let bp = bake_params(
            &vol,
            [n, n, 1, 0],
            [fbm.origin[0], fbm.origin[1], fbm.origin[2]],
            [fbm.step[0], fbm.step[1], 0.0],
        );
        let out = gpu_bake::out_buffer(gpu, &bp)?;
        let sampled = measure(runs, || {
            let st = gpu_bake::sample_grid_into(gpu, &baked, &bp, &out)?;
            Ok(msamps(
                bp.sample_count(),
                st.gpu_ns.unwrap_or(st.wall.as_nanos() as f64) / 1e9,
            ))
        })?;
        let direct = gpu_grid(gpu, &gt, &fbm, runs)?;
        rows.push(row(
            bake_name.clone(),
            sampled,
            "direct 8-octave fBm (GPU)",
            direct,
            None,
        ));
    }
    Ok(rows)
}
