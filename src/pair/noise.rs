//! Noise on both sides: the GPU field or points and the f64 reference at the GPU's own f32
//! coordinates, each sample with its bound (`reference::noise::gpu_error_bound`), and the
//! fields and tolerance the harness compares.

use anyhow::Result;

use crate::compare::checks::CaseResult;
use crate::compare::{Field, Tolerance};
use crate::gpu::ops::noise::{noise_grid, noise_points, GpuNoiseTables};
use crate::gpu::{Gpu, SubmitStats};
use crate::params::noise::{BakeParams, NoiseKind, NoiseParams};
use crate::reference::bake as ref_bake;
use crate::reference::noise::{gpu_error_bound, grid_point, grid_point_f32, NoiseTables};

/// Where the per-sample bounds come from (the `why` of every noise tolerance).
pub const BOUND_WHY: &str = "running error bound of the shader's f32 operations in their order \
     (Vulkan: add/sub/mul correctly rounded, div 2.5 ulp, sqrt 5 ulp) at its own f32 \
     coordinates, plus the noise's Lipschitz constant (improved 6.625 per axis, gradient 5.5; \
     2D 4.75 / 4) times the rounding of the coordinates, octave by octave; the simplex base, \
     defined at the f32 coordinates, is its f32 reference there (0, but for the subnormal \
     results a flushing device may zero), the fractal sums over it the same running bound";

/// The value range a kind is drawn over ([`NoiseParams::display_range`]).
pub fn display_range(p: &NoiseParams) -> (f64, f64) {
    p.display_range()
}

/// A GPU grid evaluation next to its reference and per-sample bounds.
pub struct GridRun {
    /// GPU values.
    pub gpu: Vec<f64>,
    /// Reference values.
    pub reference: Vec<f64>,
    /// Per-sample bound on |gpu - reference|.
    pub bound: Vec<f64>,
    /// The GPU dispatch's cost.
    pub stats: SubmitStats,
}

impl GridRun {
    /// The run of `params` from the GPU's `values` and the reference's values and bounds, wood
    /// unwrapped to the reference's period ([`unwrap_wood`]).
    fn new(
        params: &NoiseParams,
        values: &[f32],
        reference: Vec<f64>,
        bound: Vec<f64>,
        stats: SubmitStats,
    ) -> Self {
        let mut gpu: Vec<f64> = values.iter().map(|&v| v as f64).collect();
        unwrap_wood(params, &mut gpu, &reference, &bound);
        Self {
            gpu,
            reference,
            bound,
            stats,
        }
    }

    /// The values a command writes: the GPU's where it ran on the GPU (`on_gpu`), wood folded
    /// back to `[0, 1)` (it was unwrapped to the reference's period for the comparison), else
    /// the reference's.
    pub fn output(self, params: &NoiseParams, on_gpu: bool) -> Vec<f64> {
        if !on_gpu {
            return self.reference;
        }
        let wood = params.kind == NoiseKind::Wood as u32;
        self.gpu
            .iter()
            .map(|&v| if wood { v.rem_euclid(1.0) } else { v })
            .collect()
    }

    /// The largest |gpu - reference| / bound (how much of the bound is used).
    pub fn worst_ratio(&self) -> f64 {
        (0..self.gpu.len())
            .map(|i| (self.gpu[i] - self.reference[i]).abs() / self.bound[i].max(1e-300))
            .fold(0.0, f64::max)
    }
}

/// Wood is a phase modulo 1: where the reference lies within its bound of a ring boundary (0 or
/// 1), rounding may put the GPU value on the other side of it, so the GPU value is moved to the
/// reference's period (`r + wrap(g - r)`) and compares as the tiny difference it is. Nowhere
/// else: a wood that drops its `fract` (values off by whole rings) must fail.
pub fn unwrap_wood(params: &NoiseParams, gpu: &mut [f64], reference: &[f64], bound: &[f64]) {
    if params.kind == NoiseKind::Wood as u32 {
        for ((g, r), b) in gpu.iter_mut().zip(reference).zip(bound) {
            let near_boundary = *r <= *b || *r >= 1.0 - *b;
            if near_boundary && g.is_finite() {
                let d = *g - r;
                *g = r + (d - d.round());
            }
        }
    }
}

/// The reference over `params`' grid (x fastest, then y, then z) and each sample's bound
/// against the GPU's evaluation at its own f32 coordinates.
pub fn reference_grid(params: &NoiseParams, tables: &NoiseTables) -> (Vec<f64>, Vec<f64>) {
    let n = params.sample_count() as usize;
    let (mut reference, mut bound) = (Vec::with_capacity(n), Vec::with_capacity(n));
    for k in 0..params.depth {
        for j in 0..params.height {
            for i in 0..params.width {
                let exact = grid_point(params, i, j, k);
                let (r, b) =
                    gpu_error_bound(params, tables, exact, grid_point_f32(params, i, j, k));
                reference.push(r);
                bound.push(b);
            }
        }
    }
    (reference, bound)
}

/// Runs `params` over its grid on the GPU and the reference, with bounds.
pub fn run_grid(
    gpu: &Gpu,
    tables: &NoiseTables,
    gpu_tables: &GpuNoiseTables,
    params: &NoiseParams,
) -> Result<GridRun> {
    let (values, stats) = noise_grid(gpu, gpu_tables, params)?;
    let (reference, bound) = reference_grid(params, tables);
    Ok(GridRun::new(params, &values, reference, bound, stats))
}

/// Runs `params`' kind at `points` (f64 noise coordinates) on the GPU (f32-rounded points)
/// and the reference, with bounds.
pub fn run_points(
    gpu: &Gpu,
    tables: &NoiseTables,
    gpu_tables: &GpuNoiseTables,
    params: &NoiseParams,
    points: &[[f64; 3]],
) -> Result<GridRun> {
    let p32: Vec<[f32; 3]> = points.iter().map(|p| p.map(|c| c as f32)).collect();
    let (values, stats) = noise_points(gpu, gpu_tables, params, &p32)?;
    let (mut reference, mut bound) = (Vec::new(), Vec::new());
    for (p, q) in points.iter().zip(&p32) {
        let (r, b) = gpu_error_bound(params, tables, *p, *q);
        reference.push(r);
        bound.push(b);
    }
    Ok(GridRun::new(params, &values, reference, bound, stats))
}

/// The GPU and reference fields of a run (shaped `w x h`, one channel) and its tolerance.
pub fn fields(params: &NoiseParams, run: &GridRun, w: u32, h: u32) -> (Field, Field, Tolerance) {
    let (lo, hi) = display_range(params);
    let field = |d: Vec<f64>| Field::new(w, h, 1, d).with_range(lo, hi);
    let tol = Tolerance::Bounds {
        lo: field(
            run.reference
                .iter()
                .zip(&run.bound)
                .map(|(r, b)| r - b)
                .collect(),
        ),
        hi: field(
            run.reference
                .iter()
                .zip(&run.bound)
                .map(|(r, b)| r + b)
                .collect(),
        ),
        why: BOUND_WHY.to_string(),
    };
    (field(run.gpu.clone()), field(run.reference.clone()), tol)
}

/// The volume the bake cases use: fBm on a 24x20x16 grid.
pub fn bake_volume_params(w: u32, h: u32, d: u32, kind: NoiseKind) -> NoiseParams {
    let step = 4.0 / w as f32;
    NoiseParams {
        kind: kind as u32,
        octaves: if kind.is_fractal() { 4 } else { 1 },
        dims: 3,
        width: w,
        height: h,
        depth: d,
        origin: [-1.5, 0.25, -0.75, 0.0],
        step: [step, step, step, 0.0],
        ..NoiseParams::default()
    }
}

/// The two checks of GPU-baked, GPU-sampled noise `values` at sample positions `exact` (f64)
/// and `f32p` (as the GPU rounds them) of `bp`: the sampler alone (CPU trilinear over the
/// GPU's voxels `gpu_vox`) and end to end (against the f64 bake of `vp`), each under the bound
/// of the shader's lerps plus the voxels' own noise bounds. `w x h` shapes the fields.
#[allow(clippy::too_many_arguments)]
pub fn bake_checks(
    vp: &NoiseParams,
    t: &NoiseTables,
    gpu_vox: &[f64],
    bp: &BakeParams,
    exact: &[[f64; 3]],
    f32p: &[[f32; 3]],
    values: Vec<f64>,
    w: u32,
    h: u32,
) -> Result<CaseResult> {
    // The reference volume and each voxel's bound, as in the noise grid cases.
    let (ref_vox, vox_err) = reference_grid(vp, t);
    let size = [vp.width, vp.height, vp.depth];
    let mut r = CaseResult::new();
    let range = display_range(vp);
    let bounded = |reference: &[f64], bound: &[f64]| Tolerance::Bounds {
        lo: Field::new(
            w,
            h,
            1,
            reference.iter().zip(bound).map(|(r, b)| r - b).collect(),
        ),
        hi: Field::new(
            w,
            h,
            1,
            reference.iter().zip(bound).map(|(r, b)| r + b).collect(),
        ),
        why: "running error bound of the shader's trilinear lerps at its own f32 voxel \
              coordinate, plus the largest neighbour difference times the coordinate's \
              rounding (and, end to end, each voxel's noise bound)"
            .into(),
    };
    // 1. The sampler alone: the same (GPU-baked) voxels on both sides.
    let lip_g = ref_bake::lipschitz(size, gpu_vox);
    let (mut rs, mut bs) = (Vec::new(), Vec::new());
    for (e, f) in exact.iter().zip(f32p) {
        let (v, b) = ref_bake::gpu_error_bound(bp, gpu_vox, &|_| 0.0, lip_g, *e, *f);
        rs.push(v);
        bs.push(b);
    }
    r.check(
        "bake.comp trilinear vs CPU trilinear over the same voxels",
        Field::new(w, h, 1, values.clone()).with_range(range.0, range.1),
        Field::new(w, h, 1, rs.clone()).with_range(range.0, range.1),
        &bounded(&rs, &bs),
    )?;
    // 2. End to end: GPU bake + GPU sampling vs f64 bake + f64 sampling.
    let lip_r = ref_bake::lipschitz(size, &ref_vox);
    let (mut re, mut be) = (Vec::new(), Vec::new());
    for (e, f) in exact.iter().zip(f32p) {
        let (v, b) = ref_bake::gpu_error_bound(bp, &ref_vox, &|i| vox_err[i], lip_r, *e, *f);
        re.push(v);
        be.push(b);
    }
    r.check(
        "GPU bake + sample vs f64 bake + sample",
        Field::new(w, h, 1, values).with_range(range.0, range.1),
        Field::new(w, h, 1, re.clone()).with_range(range.0, range.1),
        &bounded(&re, &be),
    )?;
    Ok(r)
}

/// A small deterministic generator for case inputs (xorshift64*).
pub struct CaseRng(u64);

impl CaseRng {
    /// Seeded generator (seed 0 is remapped).
    pub fn new(seed: u64) -> CaseRng {
        CaseRng(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
    }

    /// Uniform in [-1, 1).
    pub fn signed(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let v = self.0.wrapping_mul(0x2545_F491_4F6C_DD1D);
        (v >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }
}

/// `a + t (b - a)` per channel, `t` clamped to `[0, 1]`: the colour ramps of [`colour_field`].
pub fn lerp3(a: [f64; 3], b: [f64; 3], t: f64) -> [f64; 3] {
    let t = t.clamp(0.0, 1.0);
    [0, 1, 2].map(|i| a[i] + t * (b[i] - a[i]))
}

/// The kind's picture of `values` (`w x h`): grey over the kind's range for the noises and
/// fractal sums, a colour ramp for marble (dark veins in white), wood (light and dark rings)
/// and clouds (blue sky to white).
pub fn colour_field(p: &NoiseParams, values: &[f64], w: u32, h: u32) -> Field {
    let (lo, hi) = display_range(p);
    let ramp = |v: f64| -> Option<[f64; 3]> {
        match NoiseKind::from_u32(p.kind)? {
            NoiseKind::Marble => Some(lerp3(
                [0.22, 0.18, 0.30],
                [0.96, 0.94, 0.90],
                ((v + 1.0) / 2.0).sqrt(),
            )),
            NoiseKind::Wood => Some(lerp3([0.86, 0.64, 0.38], [0.52, 0.30, 0.13], v)),
            NoiseKind::Clouds => Some(lerp3([0.30, 0.50, 0.90], [1.0, 1.0, 1.0], v)),
            _ => None,
        }
    };
    if ramp(0.0).is_none() {
        return Field::new(w, h, 1, values.to_vec()).with_range(lo, hi);
    }
    let data = values
        .iter()
        .flat_map(|&v| ramp(v).unwrap_or([1.0, 0.0, 1.0]))
        .collect();
    Field::new(w, h, 3, data)
}
