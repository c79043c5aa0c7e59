//! CPU reference for sampling a baked noise volume back (`shaders/bake.comp`): a trilinear fetch
//! over `f32` voxels (x fastest), texel centres at `index + 0.5`, clamp-to-edge, Perlin's lerp.
//!
//! The volume is the noise evaluated on a 3D grid (`reference::noise::evaluate_grid`): voxel
//! `(i, j, k)` holds the noise at `origin + (index + 0.5) * step`. A sample at noise position
//! `p` reads the voxel coordinate `t = (p - origin) * inv_step - 0.5` per axis.

use crate::params::noise::{BakeParams, NoiseParams};
use crate::reference::noise::{Real, Tracked};

/// The bake parameters that sample back the volume baked with `volume` (a 3D grid), at the
/// output grid `out_size` / `out_origin` / `out_step` (`out_size[3] > 0`: points mode).
pub fn bake_params(
    volume: &NoiseParams,
    out_size: [u32; 4],
    out_origin: [f32; 3],
    out_step: [f32; 3],
) -> BakeParams {
    let inv = |s: f32| {
        if s != 0.0 {
            (1.0 / s as f64) as f32
        } else {
            0.0
        }
    };
    BakeParams {
        vol_size: [volume.width, volume.height, volume.depth, 0],
        vol_origin: [volume.origin[0], volume.origin[1], volume.origin[2], 0.0],
        vol_inv_step: [
            inv(volume.step[0]),
            inv(volume.step[1]),
            inv(volume.step[2]),
            0.0,
        ],
        out_size,
        out_origin: [out_origin[0], out_origin[1], out_origin[2], 0.0],
        out_step: [out_step[0], out_step[1], out_step[2], 0.0],
    }
}

/// Exact voxel coordinates of noise position `p`, clamped to `[-1, size]` (clamping there
/// changes no sampled value: beyond it both neighbours clamp to the edge voxel).
pub fn voxel_coord(params: &BakeParams, p: [f64; 3]) -> [f64; 3] {
    std::array::from_fn(|a| {
        let t = (p[a] - params.vol_origin[a] as f64) * params.vol_inv_step[a] as f64 - 0.5;
        t.clamp(-1.0, params.vol_size[a] as f64)
    })
}

/// The voxel coordinates the shader computes from its f32 position (each operation rounded,
/// `precise`), clamped as above.
pub fn voxel_coord_f32(params: &BakeParams, p: [f32; 3]) -> [f32; 3] {
    std::array::from_fn(|a| {
        let t = (p[a] - params.vol_origin[a]) * params.vol_inv_step[a] - 0.5;
        t.clamp(-1.0, params.vol_size[a] as f32)
    })
}

/// Sample positions of the output grid: exact, and as the shader computes them in f32.
pub fn out_point(params: &BakeParams, i: u32, j: u32, k: u32) -> ([f64; 3], [f32; 3]) {
    let idx = [i, j, k];
    let exact = std::array::from_fn(|a| {
        params.out_origin[a] as f64 + (idx[a] as f64 + 0.5) * params.out_step[a] as f64
    });
    let f =
        std::array::from_fn(|a| params.out_origin[a] + (idx[a] as f32 + 0.5) * params.out_step[a]);
    (exact, f)
}

/// Trilinear interpolation at voxel coordinates `t` (already clamped), reading voxel values
/// through `voxel(index)`. The lerp order is the shader's: x, then y, then z.
pub fn interpolate<R: Real>(size: [u32; 3], voxel: &dyn Fn(usize) -> R, t: [f64; 3]) -> R {
    let fl = t.map(f64::floor);
    let f: [R; 3] = std::array::from_fn(|a| R::lit(t[a]) - R::lit(fl[a]));
    let idx = |a: usize, d: i64| (fl[a] as i64 + d).clamp(0, size[a] as i64 - 1) as usize;
    let at = |dx: i64, dy: i64, dz: i64| {
        voxel((idx(2, dz) * size[1] as usize + idx(1, dy)) * size[0] as usize + idx(0, dx))
    };
    let c00 = R::lerp(f[0], at(0, 0, 0), at(1, 0, 0));
    let c10 = R::lerp(f[0], at(0, 1, 0), at(1, 1, 0));
    let c01 = R::lerp(f[0], at(0, 0, 1), at(1, 0, 1));
    let c11 = R::lerp(f[0], at(0, 1, 1), at(1, 1, 1));
    R::lerp(f[2], R::lerp(f[1], c00, c10), R::lerp(f[1], c01, c11))
}

/// The sampled value at noise position `p` (f64). Non-finite positions give 0.0.
pub fn sample(params: &BakeParams, voxels: &[f64], p: [f64; 3]) -> f64 {
    if !p.iter().all(|c| c.is_finite()) {
        return 0.0;
    }
    let size = [params.vol_size[0], params.vol_size[1], params.vol_size[2]];
    interpolate(size, &|i| voxels[i], voxel_coord(params, p))
}

/// Every sample of the output grid, x fastest.
pub fn sample_grid(params: &BakeParams, voxels: &[f64]) -> Vec<f64> {
    let s = params.out_size;
    let mut out = Vec::with_capacity(params.sample_count() as usize);
    for k in 0..s[2] {
        for j in 0..s[1] {
            for i in 0..s[0] {
                out.push(sample(params, voxels, out_point(params, i, j, k).0));
            }
        }
    }
    out
}

/// Largest difference between neighbouring voxels along any axis: the per-axis Lipschitz
/// constant of the trilinear interpolant in voxel units (clamp-to-edge adds only flat parts).
pub fn lipschitz(size: [u32; 3], voxels: &[f64]) -> f64 {
    let (w, h, d) = (size[0] as usize, size[1] as usize, size[2] as usize);
    let mut l = 0.0f64;
    for k in 0..d {
        for j in 0..h {
            for i in 0..w {
                let v = voxels[(k * h + j) * w + i];
                if i + 1 < w {
                    l = l.max((voxels[(k * h + j) * w + i + 1] - v).abs());
                }
                if j + 1 < h {
                    l = l.max((voxels[(k * h + j + 1) * w + i] - v).abs());
                }
                if k + 1 < d {
                    l = l.max((voxels[((k + 1) * h + j) * w + i] - v).abs());
                }
            }
        }
    }
    l
}

/// The bound on |GPU sample - [`sample`]| at one position, the GPU working from its f32
/// position `gpu` and voxels within `voxel_err` of `voxels`: the running error of the lerps at
/// the shader's own voxel coordinate, plus `lipschitz * |t - t_gpu|_1` for the coordinate's
/// rounding. Returns `(reference value, bound)`.
pub fn gpu_error_bound(
    params: &BakeParams,
    voxels: &[f64],
    voxel_err: &dyn Fn(usize) -> f64,
    lip: f64,
    exact: [f64; 3],
    gpu: [f32; 3],
) -> (f64, f64) {
    if !exact.iter().all(|c| c.is_finite()) {
        return (0.0, 0.0);
    }
    let v = sample(params, voxels, exact);
    if !gpu.iter().all(|c| c.is_finite()) {
        return (v, f64::INFINITY);
    }
    let size = [params.vol_size[0], params.vol_size[1], params.vol_size[2]];
    let tg = voxel_coord_f32(params, gpu);
    let te = voxel_coord(params, exact);
    let at_gpu = interpolate(
        size,
        &|i| Tracked {
            v: voxels[i],
            e: voxel_err(i),
        },
        tg.map(|c| c as f64),
    );
    let shift: f64 = (0..3).map(|a| (te[a] - tg[a] as f64).abs()).sum();
    (v, at_gpu.e + lip * shift)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::noise::NoiseKind;
    use crate::reference::noise::{evaluate_grid, NoiseTables};

    fn volume() -> NoiseParams {
        NoiseParams {
            kind: NoiseKind::Perlin as u32,
            width: 5,
            height: 4,
            depth: 3,
            step: [0.5, 0.5, 0.5, 0.0],
            origin: [0.25, -1.0, 2.0, 0.0],
            ..NoiseParams::default()
        }
    }

    #[test]
    fn voxel_centres_return_the_voxels() {
        let v = volume();
        let vox = evaluate_grid(&v, &NoiseTables::new(0));
        let b = bake_params(&v, [5, 4, 3, 0], [0.25, -1.0, 2.0], [0.5, 0.5, 0.5]);
        let got = sample_grid(&b, &vox);
        assert_eq!(
            got, vox,
            "sampling at the bake grid returns the baked values"
        );
    }

    #[test]
    fn between_centres_it_interpolates_and_clamps() {
        let v = volume();
        let vox: Vec<f64> = (0..60).map(|i| i as f64).collect();
        let b = bake_params(&v, [1, 1, 1, 0], [0.0; 3], [1.0; 3]);
        // Halfway between voxels 0 and 1 along x: centre of voxel 0 is at 0.25 + 0.25 = 0.5.
        let p = [0.75, -0.75, 2.25];
        assert_eq!(sample(&b, &vox, p), 0.5);
        // Far outside: the corner voxel (clamp-to-edge), also for huge and infinite coordinates.
        assert_eq!(sample(&b, &vox, [-1e30, -1e30, -1e30]), 0.0);
        assert_eq!(sample(&b, &vox, [1e30, 1e30, 1e30]), 59.0);
        assert_eq!(sample(&b, &vox, [f64::INFINITY, 0.0, 0.0]), 0.0);
    }

    #[test]
    fn lipschitz_is_the_largest_step() {
        let vox: Vec<f64> = (0..8).map(|i| if i == 5 { 3.0 } else { 0.0 }).collect();
        assert_eq!(lipschitz([2, 2, 2], &vox), 3.0);
    }
}
