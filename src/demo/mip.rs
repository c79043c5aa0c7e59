//! Demo figures of mip chain generation: a photograph's pyramid (the NASA world map when
//! installed, else a procedural texture), sRGB-correct against naive averaging on a fine
//! black and white grating, and the chain of a noise volume as slices.

use std::path::Path;

use anyhow::{Context, Result};

use super::{compared_image_panels, Figure, Panel};
use crate::compare::{compare, Comparison, Field, Tolerance};
use crate::gpu::ops::mip as op;
use crate::gpu::Gpu;
use crate::pair::mip::reference_steps;
use crate::params::mip::{full_levels, Level};
use crate::reference::mip as reference;
use crate::reference::mip::chain_image;
use crate::reference::noise::{improved, NoiseTables};
use crate::texture::{Format, Texture2D, Volume};

const EARTH: &str = "/usr/share/xplanet/images/earth.jpg";

fn save(out: &Path, file: &str, label: &str, img: &image::RgbaImage) -> Result<Panel> {
    let p = out.join(file);
    crate::texture::save_image(img, &p)?;
    Ok(Panel {
        label: label.into(),
        file: file.into(),
    })
}

/// Compares two side-by-side chain sheets within 1 LSB (sRGB: decode, average, encode in f32).
fn compare_sheets(
    what: &str,
    gpu: &image::RgbaImage,
    cpu: &image::RgbaImage,
) -> Result<Comparison> {
    let f = |i: &image::RgbaImage| Field::from_rgba8(i.width(), i.height(), i.as_raw());
    Ok(compare(
        what,
        &f(gpu),
        &f(cpu),
        &Tolerance::Lsb {
            units: 1.0 + 1e-12,
            quantum: 1.0 / 255.0,
            why: "each level against the reference's step from the same level; sRGB in f32 is \
                  within 1 LSB of f64 (alpha and unorm exact)"
                .into(),
        },
    )?)
}

fn pyramid(gpu: &Gpu, out: &Path) -> Result<Figure> {
    let (tex, source) = match Texture2D::load(Path::new(EARTH), Format::Rgba8Srgb) {
        Ok(t) => (
            t,
            "the NASA Visible Earth map (xplanet-images; credit NASA)",
        ),
        Err(_) => (
            Texture2D::procedural("uv-grid:1024x512", Format::Rgba8Srgb)?,
            "a procedural uv-grid (install xplanet-images for the NASA world map)",
        ),
    };
    let base = Level::from_texture(&tex);
    let levels = full_levels(base.size);
    let (got, ns) = op::generate(gpu, &base, levels)?;
    let (g, c) = (chain_image(&got), chain_image(&reference_steps(&got)));
    let cmp = compare_sheets(
        "GLSL sRGB chain vs the CPU reference, level by level",
        &g,
        &c,
    )?;
    let title = format!(
        "A photograph's mip pyramid: {levels} levels, {}x{} down to 1x1",
        base.size[0], base.size[1]
    );
    let caption = format!(
        "{source}, as RGBA8 sRGB, every level the exact box of the level before it \
         (decoded to linear light, averaged, encoded), one GLSL dispatch per level."
    );
    let label = "GPU (GLSL compute), levels side by side";
    sheet_figure(
        out,
        "mip-pyramid",
        label,
        [&g, &c],
        cmp,
        [title, caption],
        ns,
    )
}

/// A figure of a GPU sheet against the CPU's: the compared panels under `id` (the GPU's
/// labelled `label`), `cmp`, `[title, caption]` and the GPU time `ns`.
fn sheet_figure(
    out: &Path,
    id: &str,
    label: &str,
    [gpu, cpu]: [&image::RgbaImage; 2],
    cmp: Comparison,
    [title, caption]: [String; 2],
    ns: f64,
) -> Result<Figure> {
    let panels = compared_image_panels(out, id, label, gpu, cpu, &cmp)?;
    Ok(Figure {
        id: id.into(),
        title,
        caption,
        panels,
        comparison: Some(cmp),
        gpu_ms: Some(ns * 1e-6),
    })
}

/// Upscales a level by an integer factor (nearest), for display.
fn magnify(l: &Level, f: u32) -> image::RgbaImage {
    image::RgbaImage::from_fn(l.size[0] * f, l.size[1] * f, |x, y| {
        let o = (((y / f) * l.size[0] + x / f) * 4) as usize;
        image::Rgba(l.data[o..o + 4].try_into().unwrap())
    })
}

fn grating(gpu: &Gpu, out: &Path) -> Result<Figure> {
    // One-texel black and white stripes: every level after the base is a uniform grey, linear
    // 0.5 (code 188) when averaged in linear light, code 128 (linear 0.22) when averaged naively.
    let (w, h) = (128, 64);
    let tex = Texture2D::from_fn(w, h, Format::Rgba8Srgb, |x, _| {
        let v = (x % 2) as f64;
        [v, v, v, 1.0]
    })?;
    let srgb = Level::from_texture(&tex);
    let naive = Level {
        format: Format::Rgba8,
        ..srgb.clone()
    };
    let (s, ns) = op::generate(gpu, &srgb, 3)?;
    let (n, _) = op::generate(gpu, &naive, 3)?;
    let want = reference::downsample(&s[0]);
    let f = |l: &Level| Field::from_rgba8(l.size[0], l.size[1], &l.data);
    let cmp = compare(
        "GLSL sRGB level 1 of the grating vs the CPU reference",
        &f(&s[1]),
        &f(&want),
        &Tolerance::Lsb {
            units: 1.0 + 1e-12,
            quantum: 1.0 / 255.0,
            why: "sRGB decode, average, encode in f32: within 1 LSB of f64".into(),
        },
    )?;
    let id = "mip-srgb-grating";
    let panels = vec![
        save(
            out,
            &format!("{id}-base.png"),
            "level 0: one-texel black/white stripes",
            &magnify(&s[0], 1),
        )?,
        save(
            out,
            &format!("{id}-srgb.png"),
            &format!("level 1, sRGB-correct (code {}), 2x", s[1].data[0]),
            &magnify(&s[1], 2),
        )?,
        save(
            out,
            &format!("{id}-naive.png"),
            &format!(
                "level 1, naive average of the codes (code {}), 2x",
                n[1].data[0]
            ),
            &magnify(&n[1], 2),
        )?,
    ];
    Ok(Figure {
        id: id.into(),
        title: "sRGB-correct against naive averaging on a fine grating".into(),
        caption: "Seen from a distance the stripes are half as bright as white in linear light: \
                  the sRGB-correct level (decode, average, encode) keeps that; averaging the \
                  stored codes gives code 128, linear 0.22, and the pyramid visibly darkens."
            .into(),
        panels,
        comparison: Some(cmp),
        gpu_ms: Some(ns * 1e-6),
    })
}

fn noise_volume(gpu: &Gpu, out: &Path) -> Result<Figure> {
    let n = 64u32;
    let t = NoiseTables::new(0);
    let vol = Volume::from_fn([n; 3], Format::R8, |x, y, z| {
        let s = 8.0 / n as f64;
        let v = improved(&t, x as f64 * s, y as f64 * s, z as f64 * s);
        let v = (0.5 + 0.6 * v).clamp(0.0, 1.0);
        [v, v, v, 1.0]
    })?;
    let base = Level::from_volume(&vol);
    let levels = full_levels(base.size);
    let (got, ns) = op::generate(gpu, &base, levels)?;
    let expected = reference::chain(&base, levels);
    // The middle z slice of every level, magnified to the base's size, side by side.
    let sheet = |chain: &[Level]| {
        let gap = 2;
        let mut img = image::RgbaImage::new(levels * (n + gap) - gap, n);
        for (k, l) in chain.iter().enumerate() {
            let [w, h, d] = l.size;
            let (zf, f) = (d / 2, n / w);
            for y in 0..n {
                for x in 0..n {
                    let v =
                        l.data[((zf * h + (y / f).min(h - 1)) * w + (x / f).min(w - 1)) as usize];
                    img.put_pixel(k as u32 * (n + gap) + x, y, image::Rgba([v, v, v, 255]));
                }
            }
        }
        img
    };
    let (g, c) = (sheet(&got), sheet(&expected));
    let f = |i: &image::RgbaImage| Field::from_rgba8(i.width(), i.height(), i.as_raw());
    let cmp = compare(
        "GLSL r8 volume chain vs the CPU reference chain (integer box: bit for bit)",
        &f(&g),
        &f(&c),
        &Tolerance::Exact,
    )?;
    let title = format!("The 3D chain of a {n}^3 noise volume, {levels} levels");
    let caption = "Perlin's improved noise baked into an R8 volume; every level halves all three \
                   axes with the exact 2x2x2 box in integers; the middle slice of each level."
        .to_string();
    let label = "GPU: middle z slice of each level, magnified";
    sheet_figure(
        out,
        "mip-noise-volume",
        label,
        [&g, &c],
        cmp,
        [title, caption],
        ns,
    )
}

/// The mip figures.
pub fn figures(gpu: &Gpu, out: &Path) -> Result<Vec<Figure>> {
    Ok(vec![
        pyramid(gpu, out).context("pyramid")?,
        grating(gpu, out).context("grating")?,
        noise_volume(gpu, out).context("noise volume")?,
    ])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn demo_figures_pass_their_comparisons() {
        let gpu = texmap::testing::gpu();
        let out = std::env::temp_dir().join(format!("texmap-mip-demo-{}", std::process::id()));
        std::fs::create_dir_all(&out).unwrap();
        let figures = figures(gpu, &out).unwrap();
        for f in &figures {
            let c = f.comparison.as_ref().unwrap();
            assert!(c.passed, "{}: {c}", f.id);
            for p in &f.panels {
                assert!(out.join(&p.file).exists(), "{}", p.file);
            }
        }
        std::fs::remove_dir_all(&out).unwrap();
        texmap::testing::assert_no_validation_errors(gpu);
    }
}
