//! Cases for the noise feature: every kind in 2D and 3D on both bases against the f64 reference
//! under per-sample bounds derived from the f32 arithmetic (`reference::noise::gpu_error_bound`),
//! coordinates up to 1e4, Perlin's known values, non-finite input, an f32 emulation bit for bit,
//! and a baked volume sampled back.

use std::ops::{Add, Mul, Neg, Sub};

use anyhow::{ensure, Result};

use super::{Case, CaseResult};
use crate::compare::{Field, Tolerance};
use crate::gpu::ops::bake as gpu_bake;
use crate::gpu::ops::noise::{noise_grid, noise_points, GpuNoiseTables};
use crate::gpu::Gpu;
use crate::pair::noise::{
    bake_checks, bake_volume_params, fields, run_grid, run_points, CaseRng, GridRun,
};
use crate::params::noise::{BakeParams, BaseNoise, NoiseKind, NoiseParams};
use crate::reference::bake as ref_bake;
use crate::reference::noise::{base_noise, evaluate, grid_point_f32, kind_base, NoiseTables, Real};

/// The documented value of every kind at a non-finite coordinate is 0.0: `values` held to it
/// exactly (a NaN fails: it is not the documented value).
pub fn documented_zero_check(r: &mut CaseResult, what: &str, values: &[f32]) -> Result<()> {
    let n = values.len() as u32;
    r.check(
        what,
        Field::new(n, 1, 1, values.iter().map(|&x| x as f64).collect()),
        Field::new(n, 1, 1, vec![0.0; values.len()]),
        &Tolerance::Exact,
    )?;
    Ok(())
}

/// Records the comparison of a run and a note on how much of the bound it used.
fn check_run(
    r: &mut CaseResult,
    what: &str,
    params: &NoiseParams,
    run: &GridRun,
    w: u32,
    h: u32,
) -> Result<()> {
    let (g, c, tol) = fields(params, run, w, h);
    r.check(what, g, c, &tol)?;
    let max_bound = run.bound.iter().cloned().fold(0.0, f64::max);
    r.note(format!(
        "largest bound {max_bound:.3e}; the GPU used at most {:.1} % of its bound",
        100.0 * run.worst_ratio()
    ));
    Ok(())
}

/// An f32 evaluation of the reference's operations in their order: the shader's arithmetic
/// (Vulkan requires correctly rounded add, sub and mul; the shader forbids fusion with
/// `precise`), so for the single-octave kinds it must reproduce the GPU bit for bit.
#[derive(Clone, Copy, Debug)]
pub struct F32(pub f32);

/// The arithmetic of an f32 newtype for [`Real`], operation for operation, each rounded to f32;
/// `lerp = |t, a, b| ...` replaces Perlin's lerp.
macro_rules! f32_real {
    ($name:ident $(, lerp = $lerp:expr)?) => {
        impl Add for $name {
            type Output = $name;
            fn add(self, o: $name) -> $name {
                $name(self.0 + o.0)
            }
        }
        impl Sub for $name {
            type Output = $name;
            fn sub(self, o: $name) -> $name {
                $name(self.0 - o.0)
            }
        }
        impl Mul for $name {
            type Output = $name;
            fn mul(self, o: $name) -> $name {
                $name(self.0 * o.0)
            }
        }
        impl Neg for $name {
            type Output = $name;
            fn neg(self) -> $name {
                $name(-self.0)
            }
        }
        impl Real for $name {
            fn lit(v: f64) -> $name {
                $name(v as f32)
            }
            fn value(self) -> f64 {
                self.0 as f64
            }
            fn abs(self) -> $name {
                $name(self.0.abs())
            }
            fn div(self, y: $name) -> $name {
                $name(self.0 / y.0)
            }
            fn sqrt(self) -> $name {
                $name(self.0.sqrt())
            }
            fn clamp01(self) -> $name {
                $name(self.0.clamp(0.0, 1.0))
            }
            fn sin(self) -> $name {
                $name(self.0.sin())
            }
            fn fract(self) -> $name {
                $name(self.0 - self.0.floor())
            }
            $(
                fn lerp(t: $name, a: $name, b: $name) -> $name {
                    let f: fn(f32, f32, f32) -> f32 = $lerp;
                    $name(f(t.0, a.0, b.0))
                }
            )?
        }
    };
}

f32_real!(F32);

/// One octave of the base noise evaluated in f32 at an f32 point (see [`F32`]).
pub fn base_noise_f32(t: &NoiseTables, base: BaseNoise, dims: u32, p: [f32; 3]) -> f32 {
    base_noise(t, base, dims, p.map(F32)).0
}

fn grid_params(kind: NoiseKind, base: BaseNoise, dims: u32, w: u32, h: u32) -> NoiseParams {
    let step = 6.0 / w as f32;
    NoiseParams {
        kind: kind as u32,
        base: base as u32,
        dims,
        octaves: if kind.is_fractal() { 5 } else { 1 },
        width: w,
        height: h,
        depth: 1,
        origin: [-3.3, -2.1, 0.7, 0.0],
        step: [step, step, 0.0, 0.0],
        ..NoiseParams::default()
    }
}

/// The grid of the grid cases, `w` x `h`.
const GRID: (u32, u32) = (64, 48);

/// Every noise case, in the registry's order: each group's builder.
pub fn cases() -> Vec<Case> {
    let mut cases = Vec::new();
    cases.extend(kind_cases());
    cases.extend(magnitude_cases());
    cases.extend(input_cases());
    cases.extend(exact_and_bake_cases());
    cases
}

/// `p`'s grid with the tables of `seed` on the GPU and the reference, checked as `what`
/// ([`check_run`]) into `r`.
fn check_grid(gpu: &Gpu, r: &mut CaseResult, seed: u32, p: &NoiseParams, what: &str) -> Result<()> {
    let t = NoiseTables::new(seed);
    let gt = GpuNoiseTables::upload(gpu, &t)?;
    let run = run_grid(gpu, &t, &gt, p)?;
    check_run(r, what, p, &run, p.width, p.height)
}

/// A case of [`check_grid`] alone.
fn grid_case(gpu: &Gpu, seed: u32, p: &NoiseParams, what: &str) -> Result<CaseResult> {
    let mut r = CaseResult::new();
    check_grid(gpu, &mut r, seed, p, what)?;
    Ok(r)
}

/// Every kind, 2D and 3D, on both bases.
fn kind_cases() -> Vec<Case> {
    let mut cases = Vec::new();
    let (w, h) = GRID;
    // Every kind, 2D and 3D, on both bases (the single-octave kinds are their own base).
    for kind in NoiseKind::ALL {
        let bases = kind.bases();
        for &base in bases {
            for dims in [2u32, 3] {
                let seed = if dims == 3 && base == BaseNoise::Improved {
                    0
                } else {
                    7
                };
                let p = grid_params(kind, base, dims, w, h);
                let name = if kind.is_fractal() {
                    format!(
                        "noise/{}/{}-base/{dims}d/seed{seed}",
                        kind.name(),
                        base.name()
                    )
                } else {
                    format!("noise/{}/{dims}d/seed{seed}", kind.name())
                };
                cases.push(Case::new(name, move |gpu| {
                    grid_case(gpu, seed, &p, "GPU noise.comp vs f64 reference")
                }));
            }
        }
    }

    cases
}

/// The fractal maximum, a grid far from the origin and random points at growing magnitudes.
fn magnitude_cases() -> Vec<Case> {
    let mut cases = Vec::new();
    // The fractal maximum: 16 octaves, a lacunarity and gain with inexact f32 powers.
    cases.push(Case::new("noise/fbm/16-octaves-odd-lacunarity", |gpu| {
        let mut p = grid_params(NoiseKind::Fbm, BaseNoise::Improved, 3, 48, 32);
        p.octaves = 16;
        p.lacunarity = 2.13;
        p.gain = 0.57;
        grid_case(gpu, 0, &p, "16-octave fBm, GPU vs f64 reference")
    }));

    // A grid far from the origin: coordinates near 1e4.
    cases.push(Case::new("noise/perlin/grid-at-1e4", |gpu| {
        let mut p = grid_params(NoiseKind::Perlin, BaseNoise::Improved, 3, 64, 32);
        p.origin = [1.0e4, -1.0e4, 5.0e3, 0.0];
        grid_case(gpu, 0, &p, "improved noise near 1e4, GPU vs f64")
    }));

    // Random points at growing magnitudes: the bound grows with |x| (input rounding).
    for (base, kind) in [
        (BaseNoise::Improved, NoiseKind::Perlin),
        (BaseNoise::Gradient, NoiseKind::Gradient),
        (BaseNoise::Improved, NoiseKind::Turbulence),
        (BaseNoise::Simplex, NoiseKind::Simplex),
    ] {
        for dims in [2u32, 3] {
            let name = format!("noise/{}/points-up-to-1e4/{dims}d", kind.name());
            cases.push(Case::new(name, move |gpu| {
                let mut p = grid_params(kind, base, dims, 1, 1);
                p.octaves = if kind.is_fractal() { 4 } else { 1 };
                let t = NoiseTables::new(3);
                let gt = GpuNoiseTables::upload(gpu, &t)?;
                let mut r = CaseResult::new();
                for (m, seed) in [(1.0, 1u64), (100.0, 2), (1.0e4, 3)] {
                    let mut rng = CaseRng::new(seed);
                    let pts: Vec<[f64; 3]> = (0..1500)
                        .map(|_| {
                            let mut q = [0.0; 3].map(|_| rng.signed() * m);
                            if dims == 2 {
                                q[2] = 0.0;
                            }
                            q
                        })
                        .collect();
                    let run = run_points(gpu, &t, &gt, &p, &pts)?;
                    check_run(
                        &mut r,
                        &format!("|x| <= {m:e}: GPU vs f64 reference"),
                        &p,
                        &run,
                        pts.len() as u32,
                        1,
                    )?;
                }
                Ok(r)
            }));
        }
    }

    cases
}

/// Known values and the inputs that need care: simplex edge inputs, seed extremes, non-finite coordinates.
fn input_cases() -> Vec<Case> {
    let mut cases = vec![Case::new("noise/perlin/known-values", known_values)];
    // The simplex base where its input checks matter (`SIMPLEX_SAFE` off): subnormal and
    // signed-zero coordinates (read as +0), magnitudes past i32 (converted to i32::MIN, as
    // x86 does), terms of about 1e-39 near the origin, beside ordinary points.
    for kind in [NoiseKind::Simplex, NoiseKind::Fbm] {
        let name = format!("noise/{}/simplex-unsafe-coordinates", kind.name());
        cases.push(Case::new(name, move |gpu| {
            simplex_unsafe_coordinates(gpu, kind)
        }));
    }
    // The simplex hash seed is the table seed's bits as an i32: the extremes too.
    cases.push(Case::new("noise/simplex/seed-extremes", seed_extremes));
    // Non-finite coordinates: 0.0 exactly, every kind.
    cases.push(Case::new("noise/non-finite-is-zero", non_finite_is_zero));
    cases
}

/// Perlin's known values (their coordinates rounded to f32 on the way to the GPU).
fn known_values(gpu: &Gpu) -> Result<CaseResult> {
    let p = grid_params(NoiseKind::Perlin, BaseNoise::Improved, 3, 1, 1);
    let t = NoiseTables::new(0);
    let gt = GpuNoiseTables::upload(gpu, &t)?;
    // 3.14 is Perlin's test point, not pi.
    #[allow(clippy::approx_constant)]
    let pts = [[3.14, 42.0, 7.0], [-4.2, 10.0, 6.0], [0.5, 0.5, 0.5]];
    let run = run_points(gpu, &t, &gt, &p, &pts)?;
    let mut r = CaseResult::new();
    check_run(
        &mut r,
        "noise(3.14, 42, 7) etc., GPU vs f64",
        &p,
        &run,
        3,
        1,
    )?;
    r.note(format!(
        "GPU {:?} vs reference {:?}",
        run.gpu, run.reference
    ));
    Ok(r)
}

/// `kind` on the simplex base at coordinates its input checks exist for.
fn simplex_unsafe_coordinates(gpu: &Gpu, kind: NoiseKind) -> Result<CaseResult> {
    let mut p = grid_params(kind, BaseNoise::Simplex, 3, 1, 1);
    p.octaves = if kind.is_fractal() { 3 } else { 1 };
    let t = NoiseTables::new(9);
    let gt = GpuNoiseTables::upload(gpu, &t)?;
    let mut pts: Vec<[f64; 3]> = vec![
        [1.0e-40, -1.0e-41, 0.0],
        [-0.0, 0.0, -0.0],
        [3.0e-38, 3.0e-38, 3.0e-38],
        [-2.0e-38, 1.5e-38, 2.5e-38],
        [3.0e9, -3.0e9, 1.0e20],
        [-2.5e9, 0.75, 1.0e12],
        [6.0e8, 1.0, -7.0e8],
    ];
    let mut rng = CaseRng::new(12);
    pts.extend((0..200).map(|_| [0.0; 3].map(|_| rng.signed() * 50.0)));
    let p32: Vec<[f32; 3]> = pts.iter().map(|q| q.map(|c| c as f32)).collect();
    ensure!(
        !crate::gpu::ops::noise::simplex_safe(&p, Some(&p32), 8),
        "these points must take the checked path"
    );
    let run = run_points(gpu, &t, &gt, &p, &pts)?;
    let mut r = CaseResult::new();
    check_run(
        &mut r,
        "GPU simplex (checked path) vs the f32 reference: bit for bit, or a \
         flushing device's subnormal difference",
        &p,
        &run,
        pts.len() as u32,
        1,
    )?;
    Ok(r)
}

/// The simplex grid at the extreme table seeds.
fn seed_extremes(gpu: &Gpu) -> Result<CaseResult> {
    let mut r = CaseResult::new();
    for seed in [0x8000_0000u32, u32::MAX, 1] {
        let p = grid_params(NoiseKind::Simplex, BaseNoise::Simplex, 3, 32, 16);
        let what = format!("seed {seed:#x} ({}): GPU vs f32 reference", seed as i32);
        check_grid(gpu, &mut r, seed, &p, &what)?;
    }
    Ok(r)
}

/// Every kind, 2D and 3D, at NaN and infinite coordinates: the documented 0.0, on the GPU and
/// in the reference.
fn non_finite_is_zero(gpu: &Gpu) -> Result<CaseResult> {
    let t = NoiseTables::new(0);
    let gt = GpuNoiseTables::upload(gpu, &t)?;
    let bad = [f32::NAN, f32::INFINITY, f32::NEG_INFINITY];
    let mut pts = Vec::new();
    for &b in &bad {
        pts.extend([[b, 0.3, 0.2], [0.3, b, 0.2], [0.3, 0.2, b], [b, b, b]]);
    }
    let mut r = CaseResult::new();
    for kind in NoiseKind::ALL {
        for dims in [2u32, 3] {
            let mut p = grid_params(kind, kind_base_of(kind), dims, 1, 1);
            p.octaves = if kind.is_fractal() { 3 } else { 1 };
            // In 2D the z coordinate is not read: only points with a bad x or y count.
            let pts: Vec<[f32; 3]> = if dims == 2 {
                pts.iter()
                    .filter(|q| !q[0].is_finite() || !q[1].is_finite())
                    .copied()
                    .collect()
            } else {
                pts.clone()
            };
            let (v, _) = noise_points(gpu, &gt, &p, &pts)?;
            // The reference is held to the documented value too.
            let cpu: Vec<f32> = pts
                .iter()
                .map(|q| evaluate(&p, &t, q.map(|c| c as f64)) as f32)
                .collect();
            documented_zero_check(
                &mut r,
                &format!(
                    "{} {dims}D at NaN/inf (GPU): documented value 0.0",
                    kind.name()
                ),
                &v,
            )?;
            documented_zero_check(
                &mut r,
                &format!(
                    "{} {dims}D at NaN/inf (CPU): documented value 0.0",
                    kind.name()
                ),
                &cpu,
            )?;
        }
    }
    Ok(r)
}

/// Bit for bit against an f32 evaluation, and the bake.
fn exact_and_bake_cases() -> Vec<Case> {
    let mut cases = Vec::new();
    // Bit for bit against an f32 evaluation of the same operations.
    for (base, dims) in [
        (BaseNoise::Improved, 3u32),
        (BaseNoise::Improved, 2),
        (BaseNoise::Gradient, 3),
        (BaseNoise::Gradient, 2),
        (BaseNoise::Simplex, 3),
        (BaseNoise::Simplex, 2),
    ] {
        let name = format!("noise/{}/f32-bits/{dims}d", base.name());
        cases.push(Case::new(name, move |gpu| {
            let kind = match base {
                BaseNoise::Improved => NoiseKind::Perlin,
                BaseNoise::Gradient => NoiseKind::Gradient,
                BaseNoise::Simplex => NoiseKind::Simplex,
            };
            let mut p = grid_params(kind, base, dims, 64, 32);
            p.origin = [-40.3, 17.9, -3.1, 0.0];
            p.step = [0.37, 0.41, 0.0, 0.0];
            let t = NoiseTables::new(11);
            let gt = GpuNoiseTables::upload(gpu, &t)?;
            let (v, _) = noise_grid(gpu, &gt, &p)?;
            let mut want = Vec::new();
            for j in 0..p.height {
                for i in 0..p.width {
                    let q = grid_point_f32(&p, i, j, 0);
                    want.push(base_noise_f32(&t, base, dims, q) as f64);
                }
            }
            let mut r = CaseResult::new();
            r.check(
                "GPU vs an f32 evaluation of the same operations in the same order \
                 (correctly rounded add/sub/mul, no fusion: bit for bit)",
                Field::new(64, 32, 1, v.iter().map(|&x| x as f64).collect()).with_range(-1.0, 1.0),
                Field::new(64, 32, 1, want).with_range(-1.0, 1.0),
                &Tolerance::Exact,
            )?;
            Ok(r)
        }));
    }

    cases.push(Case::new("noise/bake/trilinear", |gpu| {
        bake_case(gpu, false)
    }));
    cases.push(Case::new("noise/bake/points", |gpu| bake_case(gpu, true)));
    cases
}

fn kind_base_of(kind: NoiseKind) -> BaseNoise {
    if kind == NoiseKind::Gradient {
        BaseNoise::Gradient
    } else {
        BaseNoise::Improved
    }
}

fn bake_case(gpu: &Gpu, points: bool) -> Result<CaseResult> {
    let vp = bake_volume_params(24, 20, 16, NoiseKind::Fbm);
    let t = NoiseTables::new(0);
    let gt = GpuNoiseTables::upload(gpu, &t)?;
    let vol = gpu_bake::bake(gpu, &gt, &vp)?;
    let gpu_vox: Vec<f64> = gpu_bake::read_voxels(gpu, &vol)?
        .iter()
        .map(|&v| v as f64)
        .collect();
    let size = [vp.width, vp.height, vp.depth];
    // Samples: a grid that magnifies the volume 2.5x and overhangs it by a voxel (clamp), or
    // random points in and around it plus non-finite ones.
    let (bp, exact, f32p): (BakeParams, Vec<[f64; 3]>, Vec<[f32; 3]>) = if points {
        let bp = ref_bake::bake_params(&vp, [0, 0, 0, 1], [0.0; 3], [0.0; 3]);
        let mut rng = CaseRng::new(9);
        let mut e: Vec<[f64; 3]> = (0..3000)
            .map(|_| {
                let u = [0.0; 3].map(|_| rng.signed() * 0.6 + 0.5);
                std::array::from_fn(|a| {
                    vp.origin[a] as f64 + u[a] * (size[a] as f64 * vp.step[a] as f64)
                })
            })
            .collect();
        e.extend([
            [f64::NAN, 0.0, 0.0],
            [0.0, f64::INFINITY, 0.0],
            [1e30, -1e30, 0.5],
        ]);
        let f = e.iter().map(|p| p.map(|c| c as f32)).collect();
        (bp, e, f)
    } else {
        let (ow, oh, od) = (60u32, 50u32, 3u32);
        let s = vp.step[0] / 2.5;
        let origin = [
            vp.origin[0] - vp.step[0],
            vp.origin[1] - vp.step[1],
            vp.origin[2] + 0.3,
        ];
        let bp = ref_bake::bake_params(&vp, [ow, oh, od, 0], origin, [s, s, 5.0 * s]);
        let (mut e, mut f) = (Vec::new(), Vec::new());
        for k in 0..od {
            for j in 0..oh {
                for i in 0..ow {
                    let (a, b) = ref_bake::out_point(&bp, i, j, k);
                    e.push(a);
                    f.push(b);
                }
            }
        }
        (bp, e, f)
    };
    let values: Vec<f64> = if points {
        gpu_bake::sample_points(gpu, &vol, &bp, &f32p)?.0
    } else {
        gpu_bake::sample_grid(gpu, &vol, &bp)?.0
    }
    .iter()
    .map(|&v| v as f64)
    .collect();
    let n = values.len() as u32;
    let (w, h) = if points { (n, 1) } else { (60, n / 60) };
    let mut r = bake_checks(&vp, &t, &gpu_vox, &bp, &exact, &f32p, values, w, h)?;
    r.note(format!(
        "volume {}x{}x{} = {} KiB of f32 voxels",
        vp.width,
        vp.height,
        vp.depth,
        vp.sample_count() * 4 / 1024
    ));
    let _ = kind_base(&vp)?;
    Ok(r)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gpu::SubmitStats;
    use crate::pair::noise::unwrap_wood;
    use crate::reference::noise::improved;
    use crate::reference::noise::{gpu_error_bound, grid_point};

    /// A `mix` in place of Perlin's `lerp` changes f32 bits at many points, so the bit-for-bit
    /// cases would catch that substitution in the shader.
    #[test]
    fn mix_instead_of_lerp_changes_f32_bits() {
        let t = NoiseTables::new(0);
        let mut rng = CaseRng::new(4);
        let mut differ = 0;
        for _ in 0..2000 {
            let p = [0.0; 3].map(|_| (rng.signed() * 50.0) as f32);
            let lerp = improved(&t, F32(p[0]), F32(p[1]), F32(p[2])).0;
            let mixed = improved(&t, Mix(p[0]), Mix(p[1]), Mix(p[2])).0;
            differ += (lerp.to_bits() != mixed.to_bits()) as u32;
        }
        assert!(differ > 200, "only {differ} of 2000 differ");
    }

    /// F32 with GLSL's `mix(a, b, t) = a (1 - t) + b t` as its lerp.
    #[derive(Clone, Copy)]
    struct Mix(f32);
    f32_real!(Mix, lerp = |t, a, b| a * (1.0 - t) + b * t);

    #[test]
    fn wood_unwrap_moves_to_the_reference_period() {
        let p = NoiseParams {
            kind: NoiseKind::Wood as u32,
            ..NoiseParams::default()
        };
        let mut g = vec![0.999_999_9, 0.5];
        unwrap_wood(&p, &mut g, &[0.000_000_1, 0.5], &[1e-6, 1e-6]);
        assert!((g[0] - -0.000_000_1).abs() < 1e-12 && g[1] == 0.5, "{g:?}");
    }

    /// A wood without its `fract` returns the phase with its whole rings: off by an integer
    /// from the reference away from the ring boundaries. The wood check must reject it.
    #[test]
    fn wood_without_fract_fails_its_check() {
        let t = NoiseTables::new(0);
        let p = NoiseParams {
            kind: NoiseKind::Wood as u32,
            width: 32,
            height: 32,
            origin: [-4.0, -4.0, 0.3, 0.0],
            step: [0.25, 0.25, 0.0, 0.0],
            frequency: 3.0,
            amplitude: 0.5,
            ..NoiseParams::default()
        };
        let (mut reference, mut bound, mut wrong) = (Vec::new(), Vec::new(), Vec::new());
        for j in 0..p.height {
            for i in 0..p.width {
                let exact = grid_point(&p, i, j, 0);
                let (r, b) = gpu_error_bound(&p, &t, exact, grid_point_f32(&p, i, j, 0));
                // The unreduced phase k * (distance + a * noise): the wood value plus its rings.
                let rings = (3.0 * (exact[0].hypot(exact[1]))).floor().max(1.0);
                reference.push(r);
                bound.push(b);
                wrong.push(r + rings);
            }
        }
        let mut g = wrong.clone();
        unwrap_wood(&p, &mut g, &reference, &bound);
        let run = GridRun {
            gpu: g,
            reference,
            bound,
            stats: SubmitStats {
                gpu_ns: None,
                wall: std::time::Duration::ZERO,
            },
        };
        let (g, r, tol) = fields(&p, &run, p.width, p.height);
        let c = crate::compare::compare("wood without fract", &g, &r, &tol).unwrap();
        assert!(!c.passed && c.over > c.pixels / 2, "{c}");
    }

    /// A NaN at a non-finite coordinate is not the documented 0.0.
    #[test]
    fn nan_is_not_the_documented_zero() {
        let mut r = CaseResult::new();
        documented_zero_check(&mut r, "t", &[0.0, f32::NAN]).unwrap();
        assert!(!r.checks[0].comparison.passed);
        let mut r = CaseResult::new();
        documented_zero_check(&mut r, "t", &[0.0, 0.0]).unwrap();
        assert!(r.checks[0].comparison.passed);
    }
}
