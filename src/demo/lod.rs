//! Demo figure of sampling across mip levels: a checkerboard ground plane receding to the
//! horizon, sampled without mips (aliasing), with trilinear filtering and with 16x
//! anisotropic filtering, next to the exact box integral of each pixel's footprint.
//!
//! Every pixel has its own gradients (the plane's analytic derivatives), so the footprint's
//! anisotropy grows from about 2:1 at the bottom to 16:1 at the top. The three GPU images are
//! held to the CPU reference's bounds; each one's RMS distance to the box integral says how
//! close its filter gets to the ideal.

use std::path::Path;

use anyhow::Result;

use super::{compared_image_panels, save_field, Figure};
use crate::compare::{compare, field_image, Field, Tolerance};
use crate::gpu::ops::sample2d::{self as op, Backend, Coords, GpuTexture2D, Lod, LodPoints};
use crate::gpu::Gpu;
use crate::pair::lod::samples;
use crate::pair::sample as pair;
use crate::params::lod::{LodParams, Mipmap, SOURCE_GRADIENTS};
use crate::params::mip::full_levels;
use crate::params::sampler::{Convention, Filter, Origin, SamplerParams, Wrap};
use crate::reference::lod::{chain, grad_pair, Freedom, LodInput, LodReference};
use crate::texture::{Format, Texture2D};

/// Output width and height of one view.
const W: u32 = 256;
const H: u32 = 128;
/// Focal length in pixels (a 90-degree horizontal field of view).
const F: f64 = W as f64 / 2.0;
/// Pixels between the horizon and the image's top row: the top row's footprint is
/// `F / (HORIZON_GAP + 1/2)`, about 15 times longer (along v) than wide.
const HORIZON_GAP: f64 = F / 16.0;
/// The camera's height over the plane, in texture tiles.
const EYE_HEIGHT: f64 = 0.5;

/// One filter of the figure.
struct Mode {
    name: &'static str,
    mipmap: Mipmap,
    anisotropy: u32,
}

const MODES: [Mode; 3] = [
    Mode {
        name: "no mips",
        mipmap: Mipmap::None,
        anisotropy: 1,
    },
    Mode {
        name: "trilinear",
        mipmap: Mipmap::Linear,
        anisotropy: 1,
    },
    Mode {
        name: "16x anisotropic",
        mipmap: Mipmap::Linear,
        anisotropy: 16,
    },
];

/// The receding plane: per pixel (row-major, `W x H`) its uv and its gradients
/// `(du/dx, dv/dx, du/dy, dv/dy)` in texture units per pixel. A pinhole camera at height
/// `EYE_HEIGHT` looks along the plane; pixel row `py` sees the plane at depth
/// `z = EYE_HEIGHT F / (py + 1/2 + HORIZON_GAP)`, lateral position `x = sx z / F`.
pub fn receding_plane() -> (Vec<[f32; 2]>, Vec<[f32; 4]>) {
    let mut pts = Vec::with_capacity((W * H) as usize);
    let mut grads = Vec::with_capacity((W * H) as usize);
    for py in 0..H {
        let sy = py as f64 + 0.5 + HORIZON_GAP;
        let z = EYE_HEIGHT * F / sy;
        let dz_dy = -z / sy;
        for px in 0..W {
            let sx = px as f64 + 0.5 - W as f64 / 2.0;
            let u = sx * z / F;
            // v grows away from the eye, upwards on screen.
            pts.push([u as f32, z as f32]);
            grads.push([(z / F) as f32, 0.0, (sx * dz_dy / F) as f32, dz_dy as f32]);
        }
    }
    (pts, grads)
}

/// The GLSL sampler across levels on the plane's points and gradients: results and GPU
/// milliseconds (the figure's only GPU call, kept in one place).
fn gpu_sample(
    gpu: &Gpu,
    gt: &GpuTexture2D,
    params: &SamplerParams,
    lod: LodParams,
    pts: &[[f32; 2]],
    grads: &[[f32; 4]],
) -> Result<(Vec<[f32; 4]>, f64)> {
    let run = Lod {
        params: lod,
        points: LodPoints::Grad(grads),
    };
    Ok(op::sample_lod(
        gpu,
        gt,
        params,
        &run,
        &Coords::Points(pts),
        Backend::Glsl,
    )?)
}

/// What the figure measured: per mode, the RMS distance of the GPU image (RGB) to the box
/// integral, and the comparison of all three against the CPU bounds.
pub struct Minified {
    /// `(mode name, GPU RMS, CPU RMS)` to the box integral, in `MODES` order.
    #[cfg_attr(not(test), allow(dead_code))] // the tests hold the modes' order to it
    pub rms: Vec<(&'static str, f64, f64)>,
    /// The figure.
    pub figure: Figure,
}

/// The RMS distance over RGB of `values` to `reference`.
pub(crate) fn rms(values: &[[f64; 4]], reference: &[[f64; 4]]) -> f64 {
    let s: f64 = values
        .iter()
        .zip(reference)
        .map(|(a, b)| (0..3).map(|c| (a[c] - b[c]).powi(2)).sum::<f64>())
        .sum();
    (s / (3 * values.len()) as f64).sqrt()
}

/// The three views stacked top to bottom with a gap, on the GPU and the reference, with the
/// reference's bounds; the box integral of each pixel's footprint; per mode the RMS distances.
struct Views {
    gpu: Vec<f64>,
    cpu: Vec<f64>,
    lo: Vec<f64>,
    hi: Vec<f64>,
    boxes: Vec<[f64; 4]>,
    rms: Vec<(&'static str, f64, f64)>,
    gpu_ms: f64,
}

/// Pixel rows between two stacked views.
const GAP: u32 = 4;
/// The height of the stacked views.
const SHEET_H: u32 = 3 * H + 2 * GAP;

/// Samples the receding plane in every mode of [`MODES`] on the GPU and the reference.
fn views(gpu: &Gpu, chain: &[Texture2D], params: &SamplerParams) -> Result<Views> {
    let levels = chain.len() as u32;
    let gt = op::upload_chain(gpu, chain, false)?;
    let prec = pair::glsl_precision(params, 2);
    let (pts, grads) = receding_plane();
    let ins: Vec<LodInput> = grads.iter().map(|g| LodInput::Grad(*g)).collect();
    let blank = || vec![0.0f64; (W * SHEET_H * 4) as usize];
    let mut v = Views {
        gpu: blank(),
        cpu: blank(),
        lo: blank(),
        hi: blank(),
        boxes: Vec::new(),
        rms: Vec::new(),
        gpu_ms: 0.0,
    };
    for (k, mode) in MODES.iter().enumerate() {
        let mut lod =
            LodParams::new(mode.mipmap, levels, SOURCE_GRADIENTS).with_anisotropy(mode.anisotropy);
        lod.max_lod = (levels - 1) as f32;
        let (values, ms) = gpu_sample(gpu, &gt, params, lod, &pts, &grads)?;
        v.gpu_ms += ms;
        let reference = LodReference::new(chain, params, &lod)?;
        if v.boxes.is_empty() {
            v.boxes = pts
                .iter()
                .zip(&grads)
                .map(|(p, gr)| reference.box_integral(*p, grad_pair(*gr)))
                .collect();
        }
        let samples = samples(&reference, &pts, &ins, Freedom::Glsl, &prec);
        let got: Vec<[f64; 4]> = values.iter().map(|v| v.map(|x| x as f64)).collect();
        let cpu: Vec<[f64; 4]> = samples.iter().map(|s| s.value.map(|x| x as f64)).collect();
        v.rms
            .push((mode.name, rms(&got, &v.boxes), rms(&cpu, &v.boxes)));
        let o = (k as u32 * (H + GAP) * W * 4) as usize;
        for i in 0..pts.len() {
            for ch in 0..4 {
                v.gpu[o + 4 * i + ch] = got[i][ch];
                v.cpu[o + 4 * i + ch] = cpu[i][ch];
                v.lo[o + 4 * i + ch] = samples[i].lo[ch];
                v.hi[o + 4 * i + ch] = samples[i].hi[ch];
            }
        }
    }
    Ok(v)
}

/// The minified checkerboard figure (written into `out`) and its RMS distances.
pub fn minified_checkerboard(gpu: &Gpu, out: &Path) -> Result<Minified> {
    // 64x64 texels, 8x8 cells of 8 texels: the plane's far rows span 32 texels along v per
    // pixel, 4 cells.
    let tex = Texture2D::procedural("checker:64x64", Format::Rgba8)?;
    let levels = full_levels([tex.width, tex.height, 1]);
    let chain = chain(&tex, levels)?;
    let params = SamplerParams::new(
        Filter::Linear,
        [Wrap::Repeat; 3],
        Convention::Center,
        Origin::UpperLeft,
    )
    .with_subtexel_bits(8);
    let Views {
        gpu: g,
        cpu: c,
        lo,
        hi,
        boxes,
        rms: rms_rows,
        gpu_ms,
    } = views(gpu, &chain, &params)?;
    let f = |d| Field::new(W, SHEET_H, 4, d);
    let cmp = compare(
        "GLSL sampler across levels (none, trilinear, 16x anisotropic) inside the CPU bounds",
        &f(g.clone()),
        &f(c.clone()),
        &Tolerance::Bounds {
            lo: f(lo),
            hi: f(hi),
            why: "the level(s) the GLSL's lambda selects within its log2 error, each level's \
                  bounds (f32 coordinates, the sampler's weights, f32 filtering), delta at \
                  both ends, f32 slack of the level and probe combination"
                .into(),
        },
    )?;
    let id = "lod-minified-checkerboard";
    let listing = rms_rows
        .iter()
        .map(|(name, r, _)| format!("{name} {r:.4}"))
        .collect::<Vec<_>>()
        .join(", ");
    for (name, r, rc) in &rms_rows {
        log::info!("{id}: {name}: rms to the box integral GPU {r:.5}, CPU {rc:.5}");
    }
    let mut panels = compared_image_panels(
        out,
        id,
        &format!("GPU, top to bottom: {listing} (RMS to the box integral)"),
        &field_image(&f(g)),
        &field_image(&f(c)),
        &cmp,
    )?;
    let bx = Field::new(W, H, 4, boxes.iter().flatten().copied().collect());
    panels.push(save_field(
        out,
        &format!("{id}-box.png"),
        "the exact box integral of each pixel's footprint (dense supersampling)",
        &bx,
    )?);
    let figure = Figure {
        id: id.into(),
        title: "A minified checkerboard: no mips, trilinear, 16x anisotropic, and the box integral"
            .into(),
        caption: format!(
            "A 64x64 checkerboard (8x8 cells) on a ground plane receding to the horizon, {W}x{H} \
             per view, each pixel with its own analytic gradients (magnified and \
             isotropic at the bottom, 15:1 and 56 texels long at the top). Without mips the far rows alias into moire; trilinear \
             picks the level of the footprint's longer side and blurs to grey; 16x anisotropic \
             takes up to 16 probes along it at the shorter side's level. RMS distance (RGB) \
             to the box integral, GPU: {listing}."
        ),
        panels,
        comparison: Some(cmp),
        gpu_ms: Some(gpu_ms),
    };
    Ok(Minified {
        rms: rms_rows,
        figure,
    })
}

/// The LOD figures.
pub fn figures(gpu: &Gpu, out: &Path) -> Result<Vec<Figure>> {
    Ok(vec![minified_checkerboard(gpu, out)?.figure])
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The demo's minified checkerboard: all three filters inside the CPU bounds, the GPU's RMS
    /// distance to the box integral equal to the reference's, and 16x anisotropic closer to the box
    /// integral than trilinear, which is closer than no mips at all (aliasing).
    #[test]
    fn demo_minified_checkerboard_passes_and_anisotropic_gets_closest() {
        let gpu = texmap::testing::gpu();
        let out = std::env::temp_dir().join(format!("texmap-lod-demo-{}", std::process::id()));
        std::fs::create_dir_all(&out).unwrap();
        let m = minified_checkerboard(gpu, &out).unwrap();
        let c = m.figure.comparison.as_ref().unwrap();
        assert!(c.passed, "{c}");
        for p in &m.figure.panels {
            assert!(out.join(&p.file).exists(), "{}", p.file);
        }
        eprintln!("rms to the box integral (mode, gpu, cpu): {:?}", m.rms);
        let [none, tri, aniso] = [m.rms[0].1, m.rms[1].1, m.rms[2].1];
        for (name, g, cpu) in &m.rms {
            assert!((g - cpu).abs() < 1e-3, "{name}: gpu {g} cpu {cpu}");
        }
        assert!(aniso < tri && tri < none, "{:?}", m.rms);
        std::fs::remove_dir_all(&out).unwrap();
        texmap::testing::assert_no_validation_errors(gpu);
    }
}
