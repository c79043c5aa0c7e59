//! The evidence a comparison leaves: the GPU image, the reference image, an error mask (green
//! within tolerance, red over it, as the CTS draws it) and a heatmap of the error.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use image::{Rgba, RgbaImage};

use super::{Comparison, Field};

/// Files written for one comparison.
#[derive(Debug, Clone)]
pub struct Evidence {
    /// The folder holding them.
    pub dir: PathBuf,
    /// GPU result.
    pub gpu: PathBuf,
    /// CPU reference.
    pub reference: PathBuf,
    /// Error mask.
    pub mask: PathBuf,
    /// Error heatmap.
    pub heatmap: PathBuf,
}

/// Display size of `n` pixels laid out `w x h`: lists of points become near-square images.
fn display_dims(w: u32, h: u32) -> (u32, u32) {
    if h == 1 && w > 64 {
        let side = (w as f64).sqrt().ceil() as u32;
        (side, w.div_ceil(side))
    } else {
        (w, h)
    }
}

fn to_u8(v: f64, (lo, hi): (f64, f64)) -> u8 {
    let t = (v - lo) / (hi - lo);
    (t.clamp(0.0, 1.0) * 255.0).round() as u8
}

/// Draws a field: 1 channel grey, 2 as red/green, 3 RGB, 4 RGBA; NaN magenta.
pub fn field_image(f: &Field) -> RgbaImage {
    let (w, h) = display_dims(f.width, f.height);
    let mut img = RgbaImage::new(w, h);
    let ch = f.channels as usize;
    for i in 0..f.pixels() {
        let (x, y) = ((i as u32) % w, (i as u32) / w);
        let v: Vec<f64> = (0..ch).map(|c| f.at(i, c)).collect();
        let px = if v.iter().any(|x| x.is_nan()) {
            Rgba([255, 0, 255, 255])
        } else {
            let q = |c: usize| to_u8(v[c], f.range);
            match ch {
                1 => Rgba([q(0), q(0), q(0), 255]),
                2 => Rgba([q(0), q(1), 0, 255]),
                3 => Rgba([q(0), q(1), q(2), 255]),
                _ => Rgba([q(0), q(1), q(2), q(3)]),
            }
        };
        img.put_pixel(x, y, px);
    }
    img
}

fn heat(t: f64) -> Rgba<u8> {
    // black -> red -> yellow -> white
    let t = t.clamp(0.0, 1.0) * 3.0;
    let c = |x: f64| (x.clamp(0.0, 1.0) * 255.0).round() as u8;
    Rgba([c(t), c(t - 1.0), c(t - 2.0), 255])
}

/// The error mask of `cmp`: green within tolerance, red over it.
pub fn mask_image(cmp: &Comparison) -> RgbaImage {
    let (w, h) = display_dims(cmp.width, cmp.height);
    let mut img = RgbaImage::from_pixel(w, h, Rgba([0, 0, 0, 255]));
    for (i, &bad) in cmp.mask.iter().enumerate() {
        let px = if bad {
            Rgba([255, 0, 0, 255])
        } else {
            Rgba([0, 255, 0, 255])
        };
        img.put_pixel(i as u32 % w, i as u32 / w, px);
    }
    img
}

/// Heatmap of how far each pixel exceeds its tolerance, scaled to the worst pixel.
pub fn heatmap_image(cmp: &Comparison) -> RgbaImage {
    let (w, h) = display_dims(cmp.width, cmp.height);
    let finite_max = cmp
        .excess
        .iter()
        .copied()
        .filter(|e| e.is_finite())
        .fold(0.0f64, f64::max);
    let mut img = RgbaImage::from_pixel(w, h, Rgba([0, 0, 0, 255]));
    for (i, &e) in cmp.excess.iter().enumerate() {
        let t = if !e.is_finite() {
            1.0
        } else if finite_max > 0.0 {
            e / finite_max
        } else {
            0.0
        };
        img.put_pixel(i as u32 % w, i as u32 / w, heat(t));
    }
    img
}

/// Writes gpu.png, reference.png, mask.png, heatmap.png and comparison.txt into `dir`.
pub fn write_evidence(
    dir: &Path,
    cmp: &Comparison,
    gpu: &Field,
    reference: &Field,
) -> Result<Evidence> {
    std::fs::create_dir_all(dir)
        .with_context(|| format!("cannot create evidence folder {}", dir.display()))?;
    let ev = Evidence {
        dir: dir.to_path_buf(),
        gpu: dir.join("gpu.png"),
        reference: dir.join("reference.png"),
        mask: dir.join("mask.png"),
        heatmap: dir.join("heatmap.png"),
    };
    let save = |img: RgbaImage, p: &Path| crate::texture::save_image(&img, p);
    save(field_image(gpu), &ev.gpu)?;
    save(field_image(reference), &ev.reference)?;
    save(mask_image(cmp), &ev.mask)?;
    save(heatmap_image(cmp), &ev.heatmap)?;
    std::fs::write(dir.join("comparison.txt"), format!("{cmp}\n"))
        .with_context(|| format!("cannot write {}", dir.join("comparison.txt").display()))?;
    Ok(ev)
}
