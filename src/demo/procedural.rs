//! Demo figures of the procedural textures.

use std::path::Path;

use anyhow::Result;

use super::{compared_panels, Figure};
use crate::compare::compare;
use crate::gpu::Gpu;
use crate::pair::procedural as pair;
use crate::params::procedural::ProceduralParams;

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
        let run = pair::run(gpu, &p)?;
        let (gpu_field, cpu_field, stats) = (run.gpu, run.reference, run.stats);
        let cmp = compare(
            "GPU vs CPU, bit for bit (integer arithmetic)",
            &gpu_field,
            &cpu_field,
            &pair::TOLERANCE,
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
