//! Demo figures of bump mapping (the seed's chapter on it): a sphere lit by `--light lambert`
//! with glmark2-data's asteroid height map (`--bump`, Blinn 1978) beside the same sphere
//! without it, each GPU beside the CPU reference with the error mask of its checks.

use std::path::Path;

use anyhow::{bail, Result};

use super::{compared_panels, Figure};
use crate::compare::Field;
use crate::gpu::Gpu;
use crate::mesh::Mesh;
use crate::pair::bump::{run_bump, setup_bump};
use crate::pair::raster::{params_for, run_scene_with, white};
use crate::params::bump::{Bump, BumpKind};
use crate::params::raster::{Interpolation, Mapping, Scene};
use crate::reference::raster::Shading;
use crate::texture::{Format, Texture2D};

/// glmark2-data's asteroid height map (1024x1024, grey).
const HEIGHT: &str = "/usr/share/glmark2/textures/asteroid-height-map.png";
/// The bump scale: a height step of 1 stands 16 texel widths high.
const SCALE: f64 = 16.0;
/// The frame (small, so the demo stays quick on lavapipe).
const SIZE: u32 = 256;

/// The plain and the bump-mapped sphere.
pub fn figures(gpu: &Gpu, out: &Path) -> Result<Vec<Figure>> {
    if !Path::new(HEIGHT).is_file() {
        bail!("{HEIGHT}: missing: install the Debian package glmark2-data (bash tools/setup.sh)");
    }
    let mesh = Mesh::sphere(96, 48)?;
    let mut scene = Scene::new(SIZE, SIZE);
    scene.eye = [1.2, -2.4, 0.8];
    let mut p = params_for(&scene, Mapping::Uv, Interpolation::Perspective);
    p.light = 1;
    // The map is an atlas whose islands fill its lower-left half: uv times 1/2 reads them.
    p.light_dir[3] = 0.5;
    let tex = white();
    let mut figures = Vec::new();
    // Without bumps: the interpolated normal.
    let (r, _, frame, ms) = run_scene_with(gpu, &mesh, &scene, &p, Shading::Texture(Some(&tex)))?;
    figures.push(figure(
        out,
        "bump-sphere-plain",
        "A sphere without bump mapping",
        format!(
            "sphere:96,48, untextured, --light lambert --uv-scale 0.5, {SIZE}x{SIZE}: the \
             interpolated normal, the reference beside the GPU for the bump-mapped figure next to it."
        ),
        &r,
        &frame.color,
        ms,
    )?);
    // With the asteroid's height map.
    let map = Texture2D::open(HEIGHT, Format::Rgba8)?;
    let mut b = Bump::new(BumpKind::Height, SCALE, map, HEIGHT)?;
    let corners = crate::tangent::mikktspace(&mesh, "sphere")?;
    let tris = setup_bump(&mesh, &scene, &corners, &mut b)?;
    let (r, frame, g) = run_bump(gpu, &tris, &p, &tex, &b, &b)?;
    figures.push(figure(
        out,
        "bump-sphere-height",
        "The same sphere bump-mapped (Blinn 1978)",
        format!(
            "--bump asteroid-height-map.png --bump-scale {SCALE} (glmark2-data): the normal \
             perturbed by the height map's gradient (central differences of the bilinear \
             height one texel either side) in the MikkTSpace tangent frame, N' = normalize(N - \
             S (dh/du T + dh/dv B)), lit by --light lambert; ids bit for bit, normals within \
             bump::normal_bound, colours within the sampler's bounds times the Lambert factor."
        ),
        &r,
        &frame.color,
        g.raster_ms + g.resolve_ms,
    )?);
    Ok(figures)
}

/// A figure of the colour check (or the first failed check) of `r`, the CPU's colours beside.
fn figure(
    out: &Path,
    id: &str,
    title: &str,
    caption: String,
    r: &crate::compare::checks::CaseResult,
    cpu: &[[f64; 4]],
    ms: f64,
) -> Result<Figure> {
    let shown = super::raster::verdict(r, id)?;
    let cpu = Field::new(SIZE, SIZE, 4, cpu.iter().flatten().copied().collect());
    let all = r.checks.iter().all(|c| c.comparison.passed);
    let mut comparison = shown.comparison.clone();
    comparison.passed &= all;
    Ok(Figure {
        id: id.into(),
        title: title.into(),
        caption,
        panels: compared_panels(out, id, &shown.gpu, &cpu, &comparison)?,
        comparison: Some(comparison),
        gpu_ms: Some(ms),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Both figures are made and pass, with their three panels written.
    #[test]
    fn bump_figures_pass() {
        super::super::scene::assert_made_and_pass("bump-demo", 2, figures);
    }
}
