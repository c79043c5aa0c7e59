//! `texmap demo`: every figure the project can make, GPU and CPU side by side with their
//! comparison, plus an `index.html` that shows them.
//!
//! A feature adds `pub fn figures(gpu: &Gpu, out: &Path) -> Result<Vec<Figure>>` in
//! `src/demo/<feature>.rs` (writing its PNGs into `out`) and one line to [`run`].

pub mod bump;
pub mod lod;
pub mod mip;
pub mod noise;
pub mod overview;
pub mod procedural;
pub mod raster;
pub mod sample2d;
pub mod scene;
pub mod volume;

use std::path::Path;

use anyhow::{Context, Result};

use crate::compare::{Comparison, Field};
use crate::gpu::Gpu;

/// One image of a figure.
#[derive(Debug, Clone)]
pub struct Panel {
    /// Caption under the image ("GPU", "CPU reference", "error mask").
    pub label: String,
    /// File name relative to the output folder.
    pub file: String,
}

/// One figure of the demo.
#[derive(Debug, Clone)]
pub struct Figure {
    /// Short id, also the file-name prefix (`procedural-uv-grid`).
    pub id: String,
    /// Title ("Abb. 7: a latitude/longitude grid texture").
    pub title: String,
    /// What it shows and how it was made.
    pub caption: String,
    /// Its images, left to right.
    pub panels: Vec<Panel>,
    /// GPU vs CPU verdict, when the figure has one.
    pub comparison: Option<Comparison>,
    /// GPU time of the op that made it, in milliseconds.
    pub gpu_ms: Option<f64>,
}

/// Saves `field` as `out/<file>` and returns its panel.
pub fn save_field(out: &Path, file: &str, label: &str, field: &Field) -> Result<Panel> {
    let path = out.join(file);
    crate::texture::save_image(&crate::compare::field_image(field), &path)?;
    Ok(Panel {
        label: label.to_string(),
        file: file.to_string(),
    })
}

/// The standard trio for a compared figure: GPU, CPU reference and error mask, saved as
/// `<id>-gpu.png`, `<id>-cpu.png`, `<id>-mask.png`.
pub fn compared_panels(
    out: &Path,
    id: &str,
    gpu: &Field,
    reference: &Field,
    cmp: &Comparison,
) -> Result<Vec<Panel>> {
    compared_image_panels(
        out,
        id,
        "GPU (GLSL compute)",
        &crate::compare::field_image(gpu),
        &crate::compare::field_image(reference),
        cmp,
    )
}

/// [`compared_panels`] for figures drawn as images (sheets of levels, slices), with the GPU
/// panel's label.
pub fn compared_image_panels(
    out: &Path,
    id: &str,
    gpu_label: &str,
    gpu: &image::RgbaImage,
    reference: &image::RgbaImage,
    cmp: &Comparison,
) -> Result<Vec<Panel>> {
    let save = |file: String, label: &str, img: &image::RgbaImage| -> Result<Panel> {
        let path = out.join(&file);
        crate::texture::save_image(img, &path)?;
        Ok(Panel {
            label: label.to_string(),
            file,
        })
    };
    Ok(vec![
        save(format!("{id}-gpu.png"), gpu_label, gpu)?,
        save(format!("{id}-cpu.png"), "CPU reference", reference)?,
        save(
            format!("{id}-mask.png"),
            "error mask (green: within tolerance)",
            &crate::compare::mask_image(cmp),
        )?,
    ])
}

/// Makes every figure into `out`, writes `out/index.html`, and returns the figures.
pub fn run(gpu: &Gpu, out: &Path) -> Result<Vec<Figure>> {
    std::fs::create_dir_all(out)
        .with_context(|| format!("cannot create output folder {}", out.display()))?;
    let mut figures = Vec::new();
    figures.extend(procedural::figures(gpu, out).context("procedural figures")?);
    figures.extend(sample2d::figures(gpu, out).context("sample2d figures")?);
    figures.extend(volume::figures(gpu, out).context("volume figures")?);
    figures.extend(noise::figures(gpu, out).context("noise figures")?);
    figures.extend(mip::figures(gpu, out).context("mip figures")?);
    figures.extend(lod::figures(gpu, out).context("LOD figures")?);
    figures.extend(raster::figures(gpu, out).context("raster figures")?);
    figures.extend(scene::figures(gpu, out).context("scene figures")?);
    figures.extend(bump::figures(gpu, out).context("bump figures")?);
    write_index(gpu, out, &figures)?;
    overview::write(out, &figures)?;
    Ok(figures)
}

fn html_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// The paragraph naming the device the figures were made on: name, type, Vulkan version, driver
/// (name, ID, version text) and the conformance version it claims, so two pages from two
/// devices (`--device swiftshader`) are told apart.
fn device_line(d: &crate::gpu::DeviceInfo) -> String {
    format!(
        "<p id=\"device\">Device: <b>{}</b> ({}, Vulkan {}); driver <b>{}</b> {} ({}, \
         driverVersion {:#x}); conformance version {}.</p>\n",
        html_escape(&d.name),
        html_escape(&d.device_type),
        html_escape(&d.api_version),
        html_escape(&d.driver_name),
        html_escape(&d.driver_info),
        html_escape(&d.driver_id_name),
        d.driver_version,
        html_escape(&d.conformance_version),
    )
}

fn write_index(gpu: &Gpu, out: &Path, figures: &[Figure]) -> Result<()> {
    let mut h = String::new();
    h.push_str("<!doctype html>\n<html><head><meta charset=\"utf-8\"><title>texmap demo</title>\n");
    h.push_str(
        "<style>body{font-family:sans-serif;max-width:1400px;margin:auto;background:#fafafa}\
         figure{display:inline-block;margin:4px;text-align:center}\
         img{image-rendering:pixelated;max-width:420px;max-height:420px;border:1px solid #ccc;background:#888}\
         .pass{color:#070}.fail{color:#b00}section{margin:2em 0;padding:1em;background:#fff}\
         table{border-collapse:collapse}td,th{border:1px solid #ccc;padding:2px 8px}</style></head><body>\n",
    );
    h.push_str(&format!(
        "<h1>texmap demo</h1><p>GLSL compute shaders on <b>{}</b> ({}) next to the CPU reference in Rust.</p>\n",
        html_escape(&gpu.info().name),
        html_escape(&gpu.info().driver)
    ));
    h.push_str(&device_line(gpu.info()));
    h.push_str("<table><tr><th>figure</th><th>verdict</th><th>GPU ms</th></tr>\n");
    for f in figures {
        let verdict = match &f.comparison {
            Some(c) if c.passed => "<span class=pass>PASS</span>".to_string(),
            Some(_) => "<span class=fail>FAIL</span>".to_string(),
            None => "-".to_string(),
        };
        let ms = f
            .gpu_ms
            .map(|m| format!("{m:.2}"))
            .unwrap_or_else(|| "-".into());
        h.push_str(&format!(
            "<tr><td><a href=\"#{id}\">{t}</a></td><td>{verdict}</td><td>{ms}</td></tr>\n",
            id = html_escape(&f.id),
            t = html_escape(&f.title)
        ));
    }
    h.push_str("</table>\n");
    for f in figures {
        h.push_str(&format!(
            "<section id=\"{}\"><h2>{}</h2><p>{}</p>\n",
            html_escape(&f.id),
            html_escape(&f.title),
            html_escape(&f.caption)
        ));
        for p in &f.panels {
            h.push_str(&format!(
                "<figure><img src=\"{}\" alt=\"{}\"><figcaption>{}</figcaption></figure>\n",
                html_escape(&p.file),
                html_escape(&p.label),
                html_escape(&p.label)
            ));
        }
        if let Some(c) = &f.comparison {
            h.push_str(&format!(
                "<p><code>{}</code></p>\n",
                html_escape(&c.to_string())
            ));
        }
        h.push_str("</section>\n");
    }
    h.push_str("</body></html>\n");
    let path = out.join("index.html");
    std::fs::write(&path, h).with_context(|| format!("cannot write {}", path.display()))
}

/// Test helper: `figs` are `n` figures, each passing its comparison with its three panels
/// (GPU, CPU, mask) written under `out`; then `out` is removed and the device's validation
/// canary read.
#[cfg(test)]
pub(crate) fn assert_figures_pass(gpu: &Gpu, figs: &[Figure], n: usize, out: &Path) {
    assert_eq!(figs.len(), n);
    for f in figs {
        let c = f.comparison.as_ref().unwrap();
        assert!(c.passed, "{}: {c}", f.id);
        assert_eq!(f.panels.len(), 3, "{}", f.id);
        for p in &f.panels {
            assert!(out.join(&p.file).exists(), "{}", p.file);
        }
    }
    std::fs::remove_dir_all(out).ok();
    texmap::testing::assert_no_validation_errors(gpu);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_index_names_the_device_its_driver_and_version() {
        let gpu = texmap::testing::gpu();
        let out = std::env::temp_dir().join(format!("texmap-demo-index-{}", std::process::id()));
        std::fs::create_dir_all(&out).unwrap();
        write_index(gpu, &out, &[]).unwrap();
        let page = std::fs::read_to_string(out.join("index.html")).unwrap();
        let line = page
            .lines()
            .find(|l| l.starts_with("<p id=\"device\">"))
            .expect("a device paragraph");
        let d = gpu.info();
        for want in [
            &d.name,
            &d.driver_name,
            &d.driver_id_name,
            &d.api_version,
            &d.conformance_version,
        ] {
            assert!(
                !want.is_empty() && line.contains(&html_escape(want)),
                "{want}: {line}"
            );
        }
        std::fs::remove_dir_all(&out).unwrap();
        texmap::testing::assert_no_validation_errors(gpu);
    }
}
