//! Demo figures of the noise feature: the seed's Abb. 10 (noise functions at several
//! frequencies), Abb. 11 (their sum, a Perlin function, as a mountain profile and a height
//! field), Abb. 12 (solid noise on a sphere), turbulence / marble / wood / cloud sheets, and
//! slices through a baked noise volume and a trilinearly magnified small one. Every figure
//! shows GPU and CPU side by side with the comparison under the derived bounds.

use std::path::Path;

use anyhow::Result;
use image::{Rgba, RgbaImage};

use super::{compared_panels, Figure, Panel};
use crate::compare::{compare, mask_image, Comparison, Field, Tolerance};
use crate::gpu::ops::bake as gpu_bake;
use crate::gpu::ops::noise::GpuNoiseTables;
use crate::gpu::Gpu;
use crate::pair::noise::{
    bake_volume_params, colour_field, display_range, fields, lerp3, reference_grid, run_grid,
    run_points,
};
use crate::params::noise::{BaseNoise, NoiseKind, NoiseParams};
use crate::reference::bake as ref_bake;
use crate::reference::noise::NoiseTables;

fn save(img: &RgbaImage, out: &Path, file: &str, label: &str) -> Result<Panel> {
    let path = out.join(file);
    crate::texture::save_image(img, &path)?;
    Ok(Panel {
        label: label.into(),
        file: file.into(),
    })
}

fn sheet(
    gpu: &Gpu,
    out: &Path,
    id: &str,
    title: &str,
    caption: &str,
    p: NoiseParams,
    seed: u32,
) -> Result<Figure> {
    let t = NoiseTables::new(seed);
    let gt = GpuNoiseTables::upload(gpu, &t)?;
    let run = run_grid(gpu, &t, &gt, &p)?;
    let (g, r, tol) = fields(&p, &run, p.width, p.height);
    let cmp = compare("GPU noise.comp vs f64 reference", &g, &r, &tol)?;
    let wood = p.kind == NoiseKind::Wood as u32;
    let fold = |v: &Vec<f64>| -> Vec<f64> {
        v.iter()
            .map(|&x| if wood { x.rem_euclid(1.0) } else { x })
            .collect()
    };
    let gc = colour_field(&p, &fold(&run.gpu), p.width, p.height);
    let rc = colour_field(&p, &fold(&run.reference), p.width, p.height);
    Ok(Figure {
        id: id.into(),
        title: title.into(),
        caption: caption.into(),
        panels: compared_panels(out, id, &gc, &rc, &cmp)?,
        comparison: Some(cmp),
        gpu_ms: run.stats.gpu_ns.map(|n| n / 1e6),
    })
}

fn grid(kind: NoiseKind, w: u32, h: u32, scale: f32, octaves: u32) -> NoiseParams {
    let s = scale / w as f32;
    NoiseParams {
        kind: kind as u32,
        octaves,
        dims: 2,
        width: w,
        height: h,
        step: [s, s, 0.0, 0.0],
        ..NoiseParams::default()
    }
}

/// Plots rows of 1D samples as curves (`filled`: the last row as a mountain silhouette).
fn plot(rows: &[Vec<f64>], amps: &[f64], w: u32, h: u32, filled: bool) -> RgbaImage {
    let mut img = RgbaImage::from_pixel(w, h, Rgba([255, 255, 255, 255]));
    let colours = [
        [200, 40, 40],
        [40, 120, 200],
        [40, 160, 60],
        [150, 60, 170],
        [200, 140, 20],
    ];
    let band = h as f64 / rows.len() as f64;
    for (r, row) in rows.iter().enumerate() {
        let mid = band * (r as f64 + 0.5);
        let to_y = |v: f64| (mid - v / amps[r] * band * 0.45).round() as i64;
        let c = colours[r % colours.len()];
        let mut prev: Option<i64> = None;
        for (x, &v) in row.iter().enumerate().take(w as usize) {
            let y = to_y(v);
            if filled && r == rows.len() - 1 {
                for yy in y.max(0)..((band * (r as f64 + 1.0)) as i64).min(h as i64) {
                    img.put_pixel(x as u32, yy as u32, Rgba([110, 90, 70, 255]));
                }
            }
            let (a, b) = match prev {
                Some(p) => (p.min(y), p.max(y)),
                None => (y, y),
            };
            for yy in a.max(0)..=b.min(h as i64 - 1) {
                img.put_pixel(x as u32, yy as u32, Rgba([c[0], c[1], c[2], 255]));
            }
            prev = Some(y);
        }
    }
    img
}

/// Abb. 10 and 11: single noise functions n(2^i x) / 2^i along a line, and their sum.
fn abb10_11(gpu: &Gpu, out: &Path) -> Result<Vec<Figure>> {
    let t = NoiseTables::new(0);
    let gt = GpuNoiseTables::upload(gpu, &t)?;
    Ok(vec![abb10(gpu, &t, &gt, out)?, abb11(gpu, &t, &gt, out)?])
}

/// The samples along the line of Abb. 10 and 11.
const LINE: u32 = 512;
/// The octaves of Abb. 10 and 11.
const OCTAVES: u32 = 5;

/// Octave `i`'s amplitude, `1 / 2^i`.
fn amplitude(i: u32) -> f64 {
    0.5f64.powi(i as i32)
}

/// The error-mask panel of figure `id`.
fn mask_panel(c: &Comparison, out: &Path, id: &str) -> Result<Panel> {
    save(
        &mask_image(c),
        out,
        &format!("{id}-mask.png"),
        "error mask (green: within tolerance)",
    )
}

/// Abb. 10: improved noise along a line at several frequencies, each octave scaled to its
/// band.
fn abb10(gpu: &Gpu, t: &NoiseTables, gt: &GpuNoiseTables, out: &Path) -> Result<Figure> {
    let (w, octaves) = (LINE, OCTAVES);
    let p1 = NoiseParams {
        dims: 2,
        ..NoiseParams::default()
    };
    let mut pts = Vec::new();
    for i in 0..octaves {
        let f = 2f64.powi(i as i32);
        for x in 0..w {
            pts.push([
                (x as f64 + 0.5) / w as f64 * 4.0 * f,
                0.37 + i as f64 * 11.0,
                0.0,
            ]);
        }
    }
    let run = run_points(gpu, t, gt, &p1, &pts)?;
    let (g, r, tol) = fields(&p1, &run, w, octaves);
    let cmp = compare("GPU 2D improved noise vs f64 reference", &g, &r, &tol)?;
    let rows = |v: &[f64]| -> Vec<Vec<f64>> {
        (0..octaves)
            .map(|i| {
                let i = i as usize;
                v[i * w as usize..(i + 1) * w as usize]
                    .iter()
                    .map(|x| x * amplitude(i as u32))
                    .collect()
            })
            .collect()
    };
    let amps: Vec<f64> = (0..octaves).map(amplitude).collect();
    let id = "noise-abb10-octaves";
    Ok(Figure {
        id: id.into(),
        title: "Abb. 10: noise functions at several frequencies".into(),
        caption: format!(
            "Improved noise along a line, n(2^i x) / 2^i for i = 0..{} (top to bottom), each \
             scaled to its band. The seed sums such functions into a Perlin function (Abb. 11).",
            octaves - 1
        ),
        panels: vec![
            save(
                &plot(&rows(&run.gpu), &amps, w, 400, false),
                out,
                &format!("{id}-gpu.png"),
                "GPU (GLSL compute)",
            )?,
            save(
                &plot(&rows(&run.reference), &amps, w, 400, false),
                out,
                &format!("{id}-cpu.png"),
                "CPU reference",
            )?,
            mask_panel(&cmp, out, id)?,
        ],
        comparison: Some(cmp),
        gpu_ms: run.stats.gpu_ns.map(|n| n / 1e6),
    })
}

/// Abb. 11: the octaves' sum (fBm along the line of Abb. 10) as a mountain profile, and as a
/// height field.
fn abb11(gpu: &Gpu, t: &NoiseTables, gt: &GpuNoiseTables, out: &Path) -> Result<Figure> {
    let (w, octaves) = (LINE, OCTAVES);
    let fbm = NoiseParams {
        kind: NoiseKind::Fbm as u32,
        octaves,
        dims: 2,
        ..NoiseParams::default()
    };
    let line: Vec<[f64; 3]> = (0..w)
        .map(|x| [(x as f64 + 0.5) / w as f64 * 4.0, 0.37, 0.0])
        .collect();
    let prof = run_points(gpu, t, gt, &fbm, &line)?;
    let (g, r, tol) = fields(&fbm, &prof, w, 1);
    let cmp = compare("GPU fBm profile vs f64 reference", &g, &r, &tol)?;
    let id = "noise-abb11-perlin-function";
    let hf = grid(NoiseKind::Fbm, 256, 256, 4.0, octaves);
    let hrun = run_grid(gpu, t, gt, &hf)?;
    let (hg, hr, htol) = fields(&hf, &hrun, 256, 256);
    let hcmp = compare("GPU fBm height field vs f64 reference", &hg, &hr, &htol)?;
    let amp_sum: f64 = (0..octaves).map(amplitude).sum();
    let profile = |v: &Vec<f64>| plot(std::slice::from_ref(v), &[amp_sum * 0.6], w, 200, true);
    Ok(Figure {
        id: id.into(),
        title: "Abb. 11: a Perlin function (the sum of the octaves) as a mountain profile".into(),
        caption: format!(
            "fBm, sum over i < {octaves} of n(2^i x) / 2^i, along the line of Abb. 10 (a \
             mountain range), and over the plane as a height field. Height field: {hcmp}"
        ),
        panels: vec![
            save(
                &profile(&prof.gpu),
                out,
                &format!("{id}-gpu.png"),
                "GPU profile",
            )?,
            save(
                &profile(&prof.reference),
                out,
                &format!("{id}-cpu.png"),
                "CPU profile",
            )?,
            mask_panel(&cmp, out, id)?,
            super::save_field(
                out,
                &format!("{id}-height-gpu.png"),
                "GPU height field",
                &hg,
            )?,
            super::save_field(
                out,
                &format!("{id}-height-cpu.png"),
                "CPU height field",
                &hr,
            )?,
        ],
        comparison: Some(cmp),
        gpu_ms: prof.stats.gpu_ns.map(|n| n / 1e6),
    })
}

/// Abb. 12: solid noise on a sphere: 3D fBm evaluated at the visible sphere's surface points
/// (an orthographic view), shaded by a light from the upper left.
fn abb12(gpu: &Gpu, out: &Path) -> Result<Figure> {
    let n = 256u32;
    let t = NoiseTables::new(0);
    let gt = GpuNoiseTables::upload(gpu, &t)?;
    let p = NoiseParams {
        kind: NoiseKind::Fbm as u32,
        octaves: 5,
        ..NoiseParams::default()
    };
    let mut pts = Vec::new();
    let mut normals = Vec::new();
    for y in 0..n {
        for x in 0..n {
            let u = (x as f64 + 0.5) / n as f64 * 2.0 - 1.0;
            let v = 1.0 - (y as f64 + 0.5) / n as f64 * 2.0;
            let r2 = u * u + v * v;
            let nz = if r2 < 1.0 {
                (1.0 - r2).sqrt()
            } else {
                f64::NAN
            };
            normals.push([u, v, nz]);
            pts.push(if r2 < 1.0 {
                [u * 3.0, v * 3.0, nz * 3.0]
            } else {
                [f64::NAN; 3]
            });
        }
    }
    let run = run_points(gpu, &t, &gt, &p, &pts)?;
    let (g, r, tol) = fields(&p, &run, n, n);
    let cmp = compare("GPU fBm on the sphere vs f64 reference", &g, &r, &tol)?;
    let shade = |vals: &[f64]| -> RgbaImage {
        let mut img = RgbaImage::from_pixel(n, n, Rgba([30, 30, 40, 255]));
        let l = [-0.5f64, 0.6, 0.62];
        for (i, (v, nrm)) in vals.iter().zip(&normals).enumerate() {
            if nrm[2].is_nan() {
                continue;
            }
            let lam = (nrm[0] * l[0] + nrm[1] * l[1] + nrm[2] * l[2]).max(0.0) * 0.85 + 0.15;
            let c = lerp3([0.25, 0.35, 0.75], [0.95, 0.85, 0.6], (v + 1.0) / 2.0);
            let px = c.map(|ch| (ch * lam * 255.0).clamp(0.0, 255.0) as u8);
            img.put_pixel(i as u32 % n, i as u32 / n, Rgba([px[0], px[1], px[2], 255]));
        }
        img
    };
    let id = "noise-abb12-sphere";
    Ok(Figure {
        id: id.into(),
        title: "Abb. 12: a Perlin function on a sphere (solid texture)".into(),
        caption: "3D fBm (5 octaves) evaluated at each visible surface point of a sphere of \
                  radius 3 noise units: the object-space position is the texture coordinate, \
                  no parametrisation, no seam. Outside the sphere the points are NaN, which \
                  both sides map to 0."
            .into(),
        panels: vec![
            save(
                &shade(&run.gpu),
                out,
                &format!("{id}-gpu.png"),
                "GPU (GLSL compute)",
            )?,
            save(
                &shade(&run.reference),
                out,
                &format!("{id}-cpu.png"),
                "CPU reference",
            )?,
            save(
                &mask_image(&cmp),
                out,
                &format!("{id}-mask.png"),
                "error mask",
            )?,
        ],
        comparison: Some(cmp),
        gpu_ms: run.stats.gpu_ns.map(|n| n / 1e6),
    })
}

/// A baked volume sampled on slices (GPU bake + bake.comp vs f64 bake + trilinear), next to
/// direct evaluation.
fn baked_slices(
    gpu: &Gpu,
    out: &Path,
    id: &str,
    title: &str,
    vol: NoiseParams,
    out_size: u32,
) -> Result<Figure> {
    let t = NoiseTables::new(0);
    let gt = GpuNoiseTables::upload(gpu, &t)?;
    let baked = gpu_bake::bake(gpu, &gt, &vol)?;
    let extent = vol.step[0] * vol.width as f32;
    let s = extent / out_size as f32;
    let slices = 3u32;
    let zs = vol.step[2] * vol.depth as f32 / slices as f32;
    let bp = ref_bake::bake_params(
        &vol,
        [out_size, out_size, slices, 0],
        [vol.origin[0], vol.origin[1], vol.origin[2]],
        [s, s, zs],
    );
    let (values, stats) = gpu_bake::sample_grid(gpu, &baked, &bp)?;
    let size = [vol.width, vol.height, vol.depth];
    let (ref_vox, vox_err) = reference_grid(&vol, &t);
    let lip = ref_bake::lipschitz(size, &ref_vox);
    let (mut refs, mut bounds) = (Vec::new(), Vec::new());
    // Slices side by side: pixel (x, y) of slice k at column k * out_size + x.
    let mut order = Vec::new();
    for y in 0..out_size {
        for k in 0..slices {
            for x in 0..out_size {
                let (e, f) = ref_bake::out_point(&bp, x, y, k);
                let (v, b) = ref_bake::gpu_error_bound(&bp, &ref_vox, &|i| vox_err[i], lip, e, f);
                refs.push(v);
                bounds.push(b);
                order.push(((k * out_size + y) * out_size + x) as usize);
            }
        }
    }
    let gvals: Vec<f64> = order.iter().map(|&i| values[i] as f64).collect();
    let (w, h) = (out_size * slices, out_size);
    let (lo, hi) = display_range(&vol);
    let fld = |d: Vec<f64>| Field::new(w, h, 1, d).with_range(lo, hi);
    let tol = Tolerance::Bounds {
        lo: fld(refs.iter().zip(&bounds).map(|(r, b)| r - b).collect()),
        hi: fld(refs.iter().zip(&bounds).map(|(r, b)| r + b).collect()),
        why: "noise bound of each voxel, carried through the trilinear lerps, plus their \
              running error and the coordinate's rounding"
            .into(),
    };
    let cmp = compare(
        "GPU bake + bake.comp vs f64 bake + trilinear",
        &fld(gvals.clone()),
        &fld(refs.clone()),
        &tol,
    )?;
    let mut panels = compared_panels(out, id, &fld(gvals), &fld(refs), &cmp)?;
    // Direct evaluation at the same positions, for the eye.
    let mut direct = NoiseParams {
        width: out_size,
        height: out_size,
        depth: slices,
        origin: bp.out_origin,
        step: bp.out_step,
        ..vol
    };
    direct.count = 0;
    let dv = crate::reference::noise::evaluate_grid(&direct, &t);
    let dvals: Vec<f64> = order.iter().map(|&i| dv[i]).collect();
    panels.push(super::save_field(
        out,
        &format!("{id}-direct.png"),
        "direct evaluation (CPU)",
        &fld(dvals),
    )?);
    Ok(Figure {
        id: id.into(),
        title: title.into(),
        caption: format!(
            "A {}x{}x{} f32 volume ({} KiB) baked on the GPU, three slices sampled back at \
             {out_size}x{out_size} with bake.comp's trilinear fetch, against the f64 bake \
             and trilinear reference, and the noise evaluated directly.",
            vol.width,
            vol.height,
            vol.depth,
            vol.sample_count() * 4 / 1024
        ),
        panels,
        comparison: Some(cmp),
        gpu_ms: stats.gpu_ns.map(|n| n / 1e6),
    })
}

/// A noise sheet of the figures: its id, title, caption, grid and table seed ([`sheet`]).
struct Sheet {
    id: &'static str,
    title: &'static str,
    caption: &'static str,
    p: NoiseParams,
    seed: u32,
}

/// The sheets of [`figures`], in order: turbulence, marble, wood, clouds, the seed's gradient
/// noise, simplex fBm.
fn sheets() -> Vec<Sheet> {
    let mut turb = grid(NoiseKind::Turbulence, 256, 256, 4.0, 6);
    turb.base = BaseNoise::Improved as u32;
    let mut marble = grid(NoiseKind::Marble, 256, 256, 4.0, 5);
    marble.frequency = 6.0;
    marble.amplitude = 5.0;
    let mut wood = grid(NoiseKind::Wood, 256, 256, 4.0, 3);
    wood.origin = [-2.0, -2.0, 0.0, 0.0];
    wood.frequency = 5.0;
    wood.amplitude = 0.6;
    let clouds = grid(NoiseKind::Clouds, 256, 256, 4.0, 7);
    let mut gradient = grid(NoiseKind::Gradient, 256, 256, 8.0, 1);
    gradient.base = BaseNoise::Gradient as u32;
    let mut simplex = grid(NoiseKind::Fbm, 256, 256, 4.0, 6);
    simplex.base = BaseNoise::Simplex as u32;
    simplex.dims = 3;
    simplex.origin[2] = 0.37;
    vec![
        Sheet {
            id: "noise-turbulence",
            title: "Turbulence: sum |n(2^i p)| / 2^i (the seed's garbled formula, corrected)",
            caption: "Six octaves of |improved noise| over 4x4 noise units, 2D.",
            p: turb,
            seed: 0,
        },
        Sheet {
            id: "noise-marble",
            title: "Marble: sin(k x + a turbulence(p))",
            caption: "k = 6, a = 5, five octaves; the phase is range-reduced to turns before \
                      the shader's own sine polynomial.",
            p: marble,
            seed: 0,
        },
        Sheet {
            id: "noise-wood",
            title: "Wood: rings of frac(k |p.xy| + a turbulence(p))",
            caption: "k = 5, a = 0.6, three octaves, centred on the rings' axis; compared modulo \
                      1.",
            p: wood,
            seed: 0,
        },
        Sheet {
            id: "noise-clouds",
            title: "Clouds: fBm through a soft threshold",
            caption: "Seven octaves of fBm, smoothstep from -0.1 (clear) to 0.5 (full cloud).",
            p: clouds,
            seed: 3,
        },
        Sheet {
            id: "noise-gradient",
            title: "The seed's gradient-noise sum (Shirley's solid noise)",
            caption: "sum over the 4 corners (2D) of w(u) w(v) (G . (u, v)), w(t) = 2|t|^3 - \
                      3|t|^2 + 1, 256 random unit gradients, seed 0.",
            p: gradient,
            seed: 0,
        },
        Sheet {
            id: "noise-simplex-fbm",
            title: "fBm over table-free simplex noise (simdnoise's, bit for bit)",
            caption: "Six octaves of 3D simplex noise at z = 0.37: an integer hash of the \
                      lattice point instead of a permutation table, simdnoise 3's simplex_3d \
                      times 32; the GPU matches its f32 reference octave for octave.",
            p: simplex,
            seed: 0,
        },
    ]
}

/// Every noise figure.
pub fn figures(gpu: &Gpu, out: &Path) -> Result<Vec<Figure>> {
    let mut figs = abb10_11(gpu, out)?;
    figs.push(abb12(gpu, out)?);
    for sh in sheets() {
        figs.push(sheet(gpu, out, sh.id, sh.title, sh.caption, sh.p, sh.seed)?);
    }
    figs.push(baked_slices(
        gpu,
        out,
        "noise-baked-volume",
        "Slices through a baked noise volume",
        bake_volume_params(64, 64, 32, NoiseKind::Fbm),
        192,
    )?);
    figs.push(baked_slices(
        gpu,
        out,
        "noise-magnified-volume",
        "A small volume magnified trilinearly",
        bake_volume_params(8, 8, 8, NoiseKind::Perlin),
        256,
    )?);
    Ok(figs)
}
