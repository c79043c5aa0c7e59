//! Demo figures of the procedural textures.

use std::path::Path;

use anyhow::Result;

use super::{compared_panels, Figure};
use crate::compare::{compare, Field, Tolerance};
use crate::gpu::{ops, Gpu};
use crate::params::procedural::ProceduralParams;
use crate::reference;

/// The uv grid (the seed's world-map stand-in, Abb. 7) and a checkerboard.
pub fn figures(gpu: &Gpu, out: &Path) -> Result<Vec<Figure>> {
    let items = [
        (
            "procedural-uv-grid",
            "Abb. 7 stand-in: a latitude/longitude grid texture",
            "Meridians and parallels every 15 degrees, prime meridian and equator in red, made by \
             procedural.comp and by the CPU reference from the same integer definition.",
            ProceduralParams::uv_grid(1024, 512),
        ),
        (
            "procedural-checkerboard",
            "Checkerboard texture",
            "8x8 squares, 256x256 texels, GPU and CPU.",
            ProceduralParams::checkerboard(256, 256, 8),
        ),
    ];
    let mut figures = Vec::new();
    for (id, title, caption, p) in items {
        let (texels, stats) = ops::procedural::procedural(gpu, &p)?;
        let gpu_field = Field::from_packed_rgba8(p.width, p.height, &texels);
        let cpu_field =
            Field::from_packed_rgba8(p.width, p.height, &reference::procedural::procedural(&p));
        let cmp = compare(
            "GPU vs CPU, bit for bit (integer arithmetic)",
            &gpu_field,
            &cpu_field,
            &Tolerance::Exact,
        )?;
        figures.push(Figure {
            id: id.into(),
            title: title.into(),
            caption: caption.into(),
            panels: compared_panels(out, id, &gpu_field, &cpu_field, &cmp)?,
            comparison: Some(cmp),
            gpu_ms: stats.gpu_ns.map(|n| n / 1e6),
        });
    }
    Ok(figures)
}
