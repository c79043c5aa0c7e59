//! Noise benchmarks, each against its anchors in the same run (interleaved): improved noise (3D,
//! one octave), 8-octave fBm and 8-octave turbulence over a 2048x2048 slice, and one octave at
//! incoherent random points, against the fastest CPU libraries on all cores (`simdnoise` 3,
//! AVX2 simplex "gradient" noise chosen at run time; `fastnoise-lite` 1 Perlin, scalar), the
//! `noise` crate (f64, one thread) and the project's own CPU reference; and sampling a baked
//! volume back against evaluating the noise directly.
//!
//! GPU figures are the dispatch's timestamp interval (no upload, no readback); CPU figures are
//! host time, each row labelled with its thread count (one band of rows per thread, with
//! `std::thread::scope`). The dependencies are built optimised even in the dev profile
//! (`[profile.dev.package."*"]` opt-level 2), so the peers' rows are fair in a dev build too.
//! Every sample of a row is at the same coordinates on both sides; the peers have their own
//! noise functions (simplex for `simdnoise`), permutations and gradients, except in the
//! simplex-base rows, where the GPU evaluates `simdnoise`'s very function (its `simplex_3d`
//! times 32, bit for bit; `reference::noise::simplex`).

use anyhow::Result;
use fastnoise_lite::{FastNoiseLite, FractalType, NoiseType as FastType};
use noise::{Fbm, MultiFractal, NoiseFn, Perlin};
use simdnoise::NoiseBuilder;

use super::{measure, measure_interleaved, time_secs, BenchOpts, BenchRow, Stats};
use crate::gpu::ops::bake as gpu_bake;
use crate::gpu::ops::noise::{
    grid_buffer, noise_grid_into, GpuNoiseTables, GridOut, SAMPLES_PER_INVOCATION,
};
use crate::gpu::Gpu;
use crate::params::noise::{BaseNoise, NoiseKind, NoiseParams};
use crate::reference::bake::bake_params;
use crate::reference::noise::{evaluate, grid_point, NoiseTables};

/// The benchmark slice (issue 12's): `n x n` samples at frequency 1/64, one noise unit per 64
/// samples (32x32 units at n = 2048), at z = 0.37; both sides sample the same coordinates.
fn slice(kind: NoiseKind, octaves: u32, n: u32) -> NoiseParams {
    let s = 1.0 / 64.0;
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

/// One thread's rate over `pts` (Msamp/s).
fn cpu_once(pts: &[[f64; 3]], f: &dyn Fn([f64; 3]) -> f64) -> Result<f64> {
    let mut acc = 0.0;
    let secs = time_secs(|| {
        for &p in pts {
            acc += f(p);
        }
        Ok(())
    })?;
    std::hint::black_box(acc);
    Ok(msamps(pts.len() as u64, secs))
}

/// Threads the all-core rows use.
fn threads() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// Rate of `band(first_row, rows)` over `rows` rows of `width` samples, split into one band
/// per thread (Msamp/s). `band` returns its values' sum, so nothing is optimised away.
fn bands_rate(rows: u32, width: u32, band: &(dyn Fn(u32, u32) -> f64 + Sync)) -> Result<f64> {
    let t = threads() as u32;
    let secs = time_secs(|| {
        let sum: f64 = std::thread::scope(|s| {
            let hs: Vec<_> = (0..t)
                .map(|i| {
                    let (a, b) = (rows * i / t, rows * (i + 1) / t);
                    s.spawn(move || if b > a { band(a, b - a) } else { 0.0 })
                })
                .collect();
            hs.into_iter().map(|h| h.join().unwrap()).sum()
        });
        std::hint::black_box(sum);
        Ok(())
    })?;
    Ok(msamps(rows as u64 * width as u64, secs))
}

/// The slice's rows `[first, first + rows)` of `simdnoise` noise, as its builders generate
/// them: sample `i` at `(start + i) * freq`, so the start is the pixel centre in steps.
fn simd_band(p: &NoiseParams, kind: SimdKind, first: u32, rows: u32) -> f64 {
    let step = p.step[0];
    let (x, y, z) = (0.5, first as f32 + 0.5, p.origin[2] / step);
    let (w, h) = (p.width as usize, rows as usize);
    let v = match kind {
        SimdKind::Gradient => {
            NoiseBuilder::gradient_3d_offset(x, w, y, h, z, 1)
                .with_freq(step)
                .generate()
                .0
        }
        SimdKind::Fbm => {
            NoiseBuilder::fbm_3d_offset(x, w, y, h, z, 1)
                .with_freq(step)
                .with_octaves(p.octaves as u8)
                .with_gain(p.gain)
                .with_lacunarity(p.lacunarity)
                .generate()
                .0
        }
        SimdKind::Turbulence => {
            NoiseBuilder::turbulence_3d_offset(x, w, y, h, z, 1)
                .with_freq(step)
                .with_octaves(p.octaves as u8)
                .with_gain(p.gain)
                .with_lacunarity(p.lacunarity)
                .generate()
                .0
        }
    };
    v[0] as f64 + v[v.len() - 1] as f64
}

#[derive(Clone, Copy)]
enum SimdKind {
    Gradient,
    Fbm,
    Turbulence,
}

/// `fastnoise-lite` Perlin (frequency 1: the coordinates are the slice's), fBm of `octaves`
/// when more than one.
fn fast_perlin(p: &NoiseParams, fbm: bool) -> FastNoiseLite {
    let mut f = FastNoiseLite::with_seed(0);
    f.set_noise_type(Some(FastType::Perlin));
    f.set_frequency(Some(1.0));
    if fbm {
        f.set_fractal_type(Some(FractalType::FBm));
        f.set_fractal_octaves(Some(p.octaves as i32));
        f.set_fractal_gain(Some(p.gain));
        f.set_fractal_lacunarity(Some(p.lacunarity));
    }
    f
}

/// The slice's rows `[first, first + rows)` at every `stride`-th row through `f`.
fn fast_band(p: &NoiseParams, first: u32, rows: u32, f: &dyn Fn(f32, f32, f32) -> f32) -> f64 {
    let mut acc = 0.0f32;
    for j in first..first + rows {
        let y = p.origin[1] + (j as f32 + 0.5) * p.step[1];
        for i in 0..p.width {
            let x = p.origin[0] + (i as f32 + 0.5) * p.step[0];
            acc += f(x, y, p.origin[2]);
        }
    }
    acc as f64
}

/// Turbulence by hand from one-octave `fastnoise-lite` Perlin (it has no turbulence fractal):
/// `sum gain^i |n(lac^i p)|`, as texmap's.
fn fast_turbulence(n: &FastNoiseLite, p: &NoiseParams, x: f32, y: f32, z: f32) -> f32 {
    let (mut sum, mut amp, mut freq) = (0.0, 1.0, 1.0);
    for _ in 0..p.octaves {
        sum += amp * n.get_noise_3d(x * freq, y * freq, z * freq).abs();
        amp *= p.gain;
        freq *= p.lacunarity;
    }
    sum
}

/// `simdnoise` at arbitrary points, 8 at a time through its AVX2 function (None without AVX2).
fn simd_points(pts: &[[f32; 3]]) -> Option<f64> {
    if !is_x86_feature_detected!("avx2") {
        return None;
    }
    // SAFETY: AVX2 is present (checked above).
    Some(unsafe { simd_points_avx2(pts) })
}

#[target_feature(enable = "avx2")]
unsafe fn simd_points_avx2(pts: &[[f32; 3]]) -> f64 {
    use std::arch::x86_64::{_mm256_loadu_ps, _mm256_storeu_ps};
    let mut acc = [0.0f32; 8];
    for c in pts.chunks_exact(8) {
        let (mut x, mut y, mut z) = ([0.0f32; 8], [0.0f32; 8], [0.0f32; 8]);
        for (k, p) in c.iter().enumerate() {
            (x[k], y[k], z[k]) = (p[0], p[1], p[2]);
        }
        // SAFETY: the arrays hold 8 f32 each; AVX2 is enabled for this function.
        unsafe {
            let v = simdnoise::avx2::simplex_3d(
                _mm256_loadu_ps(x.as_ptr()),
                _mm256_loadu_ps(y.as_ptr()),
                _mm256_loadu_ps(z.as_ptr()),
                0,
            );
            let mut o = [0.0f32; 8];
            _mm256_storeu_ps(o.as_mut_ptr(), v);
            for k in 0..8 {
                acc[k] += o[k];
            }
        }
    }
    acc.iter().map(|&a| a as f64).sum()
}

/// Rate of `f` over `pts` split into one chunk per thread (Msamp/s).
fn points_rate(pts: &[[f32; 3]], f: &(dyn Fn(&[[f32; 3]]) -> f64 + Sync)) -> Result<f64> {
    let t = threads();
    let per = pts.len().div_ceil(t).next_multiple_of(8);
    let secs = time_secs(|| {
        let sum: f64 = std::thread::scope(|s| {
            let hs: Vec<_> = pts.chunks(per).map(|c| s.spawn(move || f(c))).collect();
            hs.into_iter().map(|h| h.join().unwrap()).sum()
        });
        std::hint::black_box(sum);
        Ok(())
    })?;
    Ok(msamps(pts.len() as u64, secs))
}

/// The GPU's rate at `pts` (Msamp/s): the dispatches alone, as [`gpu_once`].
fn gpu_points_once(
    gpu: &Gpu,
    gt: &GpuNoiseTables,
    p: &NoiseParams,
    pts: &[[f32; 3]],
) -> Result<f64> {
    let (_, s) = crate::gpu::ops::noise::noise_points(gpu, gt, p, pts)?;
    Ok(msamps(
        pts.len() as u64,
        s.gpu_ns.unwrap_or(s.wall.as_nanos() as f64) / 1e9,
    ))
}

/// The GPU's rate over the slice `p` into `out` (Msamp/s).
fn gpu_once(gpu: &Gpu, gt: &GpuNoiseTables, p: &NoiseParams, out: &GridOut) -> Result<f64> {
    let s = noise_grid_into(gpu, gt, p, out, SAMPLES_PER_INVOCATION)?;
    Ok(msamps(
        p.sample_count(),
        s.gpu_ns.unwrap_or(s.wall.as_nanos() as f64) / 1e9,
    ))
}

/// The printed names of the noise benchmarks: perlin, fBm, turbulence, points, bake, then
/// the simplex base's 1 octave, fBm, turbulence and points (the same function as `simdnoise`'s).
pub fn names(opts: &BenchOpts) -> [String; 9] {
    let n = if opts.quick { 512 } else { 2048 };
    let count = (n as usize * n as usize) / 4;
    let v: u64 = if opts.quick { 64 } else { 128 };
    [
        format!("noise perlin 3D 1 octave {n}^2 (GPU)"),
        format!("noise fbm 3D 8 octaves {n}^2 (GPU)"),
        format!("noise turbulence 3D 8 octaves {n}^2 (GPU)"),
        format!("noise perlin 3D at {count} random points (GPU)"),
        format!(
            "noise bake: sample {v}^3 fBm volume ({} MiB) {n}^2",
            (v * v * v * 4) >> 20
        ),
        format!("noise simplex 3D 1 octave {n}^2 (GPU)"),
        format!("noise simplex-base fbm 3D 8 octaves {n}^2 (GPU)"),
        format!("noise simplex-base turbulence 3D 8 octaves {n}^2 (GPU)"),
        format!("noise simplex 3D at {count} random points (GPU)"),
    ]
}

/// `p` on the simplex base (its single-octave kind for a single-octave `p`).
fn on_simplex(p: &NoiseParams) -> NoiseParams {
    let kind = if p.kind == NoiseKind::Perlin as u32 {
        NoiseKind::Simplex as u32
    } else {
        p.kind
    };
    NoiseParams {
        kind,
        base: BaseNoise::Simplex as u32,
        ..*p
    }
}

/// What every group of noise benchmarks shares: the device, the options, the tables on both
/// sides, the slice's side, the runs, and the f64 anchors' coordinates.
struct Setup<'a> {
    gpu: &'a Gpu,
    opts: &'a BenchOpts,
    t: NoiseTables,
    gt: GpuNoiseTables,
    n: u32,
    runs: usize,
    /// Every `stride`-th row of the 1-octave slice: the one-thread f64 anchors evaluate every
    /// 8th row (quick: every 2nd), fastnoise-lite's fractal sums a quarter of the rows: same
    /// coordinates, fewer of them.
    pts: Vec<[f64; 3]>,
}

impl Setup<'_> {
    /// `s` labelled with the CPU thread count.
    fn th(&self, s: &str) -> String {
        let nt = threads();
        format!("{s}, {nt} thread{}", if nt == 1 { "" } else { "s" })
    }
}

/// An anchor row of a group: its name, its place among the group's measurements, its goal.
type Anchor = (String, usize, Option<f64>);

/// The rows of a group measured in `s` (the GPU first, the simplex base's GPU figure last):
/// the simplex base's row `simplex` (its name, against measurement 1 with its anchor's name
/// and goal) and the Perlin rows of `name` against each of `anchors`, the ones `opts` wants.
fn push_group(
    rows: &mut Vec<BenchRow>,
    opts: &BenchOpts,
    s: &[Stats],
    simplex: Option<(&str, String, Option<f64>)>,
    name: &str,
    anchors: Vec<Anchor>,
) {
    let (g, gs) = (s[0], s[s.len() - 1]);
    if let Some((s_name, anchor, goal)) = simplex {
        if opts.wants(s_name) {
            rows.push(BenchRow::msamp(s_name.to_string(), gs, &anchor, s[1], goal));
        }
    }
    if opts.wants(name) {
        for (anchor, i, goal) in anchors {
            rows.push(BenchRow::msamp(name.to_string(), g, &anchor, s[i], goal));
        }
    }
}

/// A group over the slice against all four anchors: the Perlin and fBm benchmarks.
struct SliceGroup<'a> {
    /// What the GPU evaluates (the simplex base's twin besides).
    p: NoiseParams,
    /// simdnoise's function, and its name in the rows (`gradient`, `fbm`).
    simd: (SimdKind, &'a str),
    /// fastnoise-lite's fractal sum or single octave, and its name.
    fast: (bool, &'a str),
    /// The noise crate's function, its name and the goal against it.
    crate_noise: (&'a dyn Fn([f64; 3]) -> f64, &'a str, f64),
    /// The CPU sides cover a quarter of the rows (fractal sums), else all.
    quarter: bool,
}

/// The rows of `g` over the slice (and on the simplex base) against simdnoise,
/// fastnoise-lite, the noise crate and the reference.
fn slice_rows(
    x: &Setup,
    g: SliceGroup,
    names: [&String; 2],
    rows: &mut Vec<BenchRow>,
) -> Result<()> {
    let (gpu, gt, t, n) = (x.gpu, &x.gt, &x.t, x.n);
    let p = g.p;
    let on_base = on_simplex(&p);
    let out = grid_buffer(gpu, &p, "bench noise")?;
    let fast = fast_perlin(&p, g.fast.0);
    let (pts, bands): (Vec<[f64; 3]>, u32) = if g.quarter {
        (x.pts.iter().step_by(4).copied().collect(), n / 4)
    } else {
        (x.pts.clone(), n)
    };
    let s = measure_interleaved(
        x.runs,
        &mut [
            &mut || gpu_once(gpu, gt, &p, &out),
            &mut || bands_rate(bands, n, &|a, r| simd_band(&p, g.simd.0, a, r)),
            &mut || {
                bands_rate(bands, n, &|a, r| {
                    fast_band(&p, a, r, &|x, y, z| fast.get_noise_3d(x, y, z))
                })
            },
            &mut || cpu_once(&pts, g.crate_noise.0),
            &mut || cpu_once(&pts, &|q| evaluate(&p, t, q)),
            &mut || gpu_once(gpu, gt, &on_base, &out),
        ],
    )?;
    let simd = g.simd.1;
    let simplex = x.th(&format!("simdnoise {simd} (AVX2, the same function)"));
    push_group(
        rows,
        x.opts,
        &s,
        Some((names[1], simplex, Some(1.0))),
        names[0],
        vec![
            (x.th(&format!("simdnoise {simd} (AVX2)")), 1, Some(1.0)),
            (x.th(g.fast.1), 2, None),
            (g.crate_noise.1.into(), 3, Some(g.crate_noise.2)),
            ("texmap CPU reference (f64, 1 thread)".into(), 4, None),
        ],
    );
    Ok(())
}

/// One octave of Perlin (and the simplex base) over the slice.
fn perlin_rows(x: &Setup, names: [&String; 2], rows: &mut Vec<BenchRow>) -> Result<()> {
    let crate_perlin = Perlin::new(0);
    let group = SliceGroup {
        p: slice(NoiseKind::Perlin, 1, x.n),
        simd: (SimdKind::Gradient, "gradient"),
        fast: (false, "fastnoise-lite Perlin"),
        crate_noise: (
            &|p| crate_perlin.get(p),
            "noise crate Perlin (f64, 1 thread)",
            3.0,
        ),
        quarter: false,
    };
    slice_rows(x, group, names, rows)
}

/// 8-octave fBm (and on the simplex base) over the slice, the CPU sides on a quarter of the
/// rows.
fn fbm_rows(x: &Setup, names: [&String; 2], rows: &mut Vec<BenchRow>) -> Result<()> {
    let crate_fbm = Fbm::<Perlin>::new(0)
        .set_octaves(8)
        .set_frequency(1.0)
        .set_lacunarity(2.0)
        .set_persistence(0.5);
    let group = SliceGroup {
        p: slice(NoiseKind::Fbm, 8, x.n),
        simd: (SimdKind::Fbm, "fbm"),
        fast: (true, "fastnoise-lite Perlin FBm"),
        crate_noise: (
            &|p| crate_fbm.get(p),
            "noise crate Fbm<Perlin> (f64, 1 thread)",
            8.0,
        ),
        quarter: true,
    };
    slice_rows(x, group, names, rows)
}

/// 8-octave turbulence (and on the simplex base) over the slice against simdnoise,
/// fastnoise-lite's |Perlin| summed and the reference (a quarter of the rows).
fn turbulence_rows(x: &Setup, names: [&String; 2], rows: &mut Vec<BenchRow>) -> Result<()> {
    let (gpu, gt, t, n) = (x.gpu, &x.gt, &x.t, x.n);
    let turb = slice(NoiseKind::Turbulence, 8, n);
    let s_turb = on_simplex(&turb);
    let out = grid_buffer(gpu, &turb, "bench noise")?;
    let fast = fast_perlin(&turb, false);
    let fpts: Vec<[f64; 3]> = x.pts.iter().step_by(4).copied().collect();
    let q = n / 4;
    let s = measure_interleaved(
        x.runs,
        &mut [
            &mut || gpu_once(gpu, gt, &turb, &out),
            &mut || bands_rate(q, n, &|a, r| simd_band(&turb, SimdKind::Turbulence, a, r)),
            &mut || {
                bands_rate(q, n, &|a, r| {
                    fast_band(&turb, a, r, &|x, y, z| {
                        fast_turbulence(&fast, &turb, x, y, z)
                    })
                })
            },
            &mut || cpu_once(&fpts, &|p| evaluate(&turb, t, p)),
            &mut || gpu_once(gpu, gt, &s_turb, &out),
        ],
    )?;
    let simplex = x.th("simdnoise turbulence (AVX2, the same function)");
    push_group(
        rows,
        x.opts,
        &s,
        Some((names[1], simplex, None)),
        names[0],
        vec![
            (x.th("simdnoise turbulence (AVX2)"), 1, None),
            (x.th("fastnoise-lite |Perlin| summed"), 2, None),
            ("texmap CPU reference (f64, 1 thread)".into(), 3, None),
        ],
    );
    Ok(())
}

/// One octave at incoherent random points (uploaded once; the dispatch alone is timed), and
/// on the simplex base, against simdnoise (where the CPU has AVX2), fastnoise-lite and the
/// noise crate.
fn points_rows(x: &Setup, names: [&String; 2], rows: &mut Vec<BenchRow>) -> Result<()> {
    let (gpu, gt, n) = (x.gpu, &x.gt, x.n);
    let one = slice(NoiseKind::Perlin, 1, n);
    let s_one = on_simplex(&one);
    let count = (n as usize * n as usize) / 4;
    let mut rng = crate::pair::noise::CaseRng::new(5);
    let pts64: Vec<[f64; 3]> = (0..count)
        .map(|_| [0.0; 3].map(|_| rng.signed() * 100.0))
        .collect();
    let p32: Vec<[f32; 3]> = pts64.iter().map(|p| p.map(|c| c as f32)).collect();
    let crate_perlin = Perlin::new(0);
    let fast = fast_perlin(&one, false);
    let sub: Vec<[f64; 3]> = pts64.iter().step_by(8).copied().collect();
    let has_avx2 = simd_points(&p32[..8]).is_some();
    let s = measure_interleaved(
        x.runs,
        &mut [
            &mut || gpu_points_once(gpu, gt, &one, &p32),
            &mut || {
                if has_avx2 {
                    points_rate(&p32, &|c| simd_points(c).unwrap_or(0.0))
                } else {
                    Ok(f64::NAN)
                }
            },
            &mut || {
                points_rate(&p32, &|c| {
                    c.iter()
                        .map(|p| fast.get_noise_3d(p[0], p[1], p[2]) as f64)
                        .sum()
                })
            },
            &mut || cpu_once(&sub, &|p| crate_perlin.get(p)),
            &mut || gpu_points_once(gpu, gt, &s_one, &p32),
        ],
    )?;
    let simplex = x.th("simdnoise gradient (AVX2, the same function)");
    let mut anchors = vec![
        (x.th("fastnoise-lite Perlin"), 2, None),
        ("noise crate Perlin (f64, 1 thread)".to_string(), 3, None),
    ];
    if has_avx2 {
        anchors.insert(0, (x.th("simdnoise gradient (AVX2)"), 1, None));
    }
    let simplex = has_avx2.then_some((names[1].as_str(), simplex, None));
    push_group(rows, x.opts, &s, simplex, names[0], anchors);
    Ok(())
}

/// Sampling a baked 128^3 (quick: 64^3) volume of 8-octave fBm back over the slice against
/// evaluating it directly.
fn bake_row(x: &Setup, name: &str) -> Result<BenchRow> {
    let (gpu, gt, n, runs) = (x.gpu, &x.gt, x.n, x.runs);
    let fbm = slice(NoiseKind::Fbm, 8, n);
    let v = if x.opts.quick { 64 } else { 128 };
    let s = 8.0 / v as f32;
    let vol = NoiseParams {
        width: v,
        height: v,
        depth: v,
        origin: [0.0, 0.0, 0.37 - 4.0, 0.0],
        step: [s, s, s, 0.0],
        ..fbm
    };
    let baked = gpu_bake::bake(gpu, gt, &vol)?;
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
    let direct = gpu_grid(gpu, gt, &fbm, runs)?;
    Ok(BenchRow::msamp(
        name.to_string(),
        sampled,
        "direct 8-octave fBm (GPU)",
        direct,
        None,
    ))
}

/// Every noise benchmark.
pub fn benches(gpu: &Gpu, opts: &BenchOpts) -> Result<Vec<BenchRow>> {
    let [perlin, fbm, turb, points, bake, s_one, s_fbm, s_turb, s_points] = names(opts);
    let n = if opts.quick { 512 } else { 2048 };
    let stride = if opts.quick { 2 } else { 8 };
    let t = NoiseTables::new(0);
    let gt = GpuNoiseTables::upload(gpu, &t)?;
    let x = Setup {
        gpu,
        opts,
        gt,
        n,
        runs: opts.runs.max(5),
        pts: cpu_rows(&slice(NoiseKind::Perlin, 1, n), stride),
        t,
    };
    let mut rows = Vec::new();
    let wants = |a: &String, b: &String| opts.wants(a) || opts.wants(b);
    if wants(&perlin, &s_one) {
        perlin_rows(&x, [&perlin, &s_one], &mut rows)?;
    }
    if wants(&fbm, &s_fbm) {
        fbm_rows(&x, [&fbm, &s_fbm], &mut rows)?;
    }
    if wants(&turb, &s_turb) {
        turbulence_rows(&x, [&turb, &s_turb], &mut rows)?;
    }
    if wants(&points, &s_points) {
        points_rows(&x, [&points, &s_points], &mut rows)?;
    }
    if opts.wants(&bake) {
        rows.push(bake_row(&x, &bake)?);
    }
    Ok(rows)
}
