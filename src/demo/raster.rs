//! Demo figures of the rasterizer: the seed's cylinder (Abb. 1), grid sphere (Abb. 7),
//! wireframe (Abb. 8) and globe (Abb. 9), affine against perspective-correct interpolation on
//! a checkerboard plane, solid noise on the sphere (Abb. 12, and marble), and the receding
//! checkerboard plane without mipmaps, trilinear and 16x anisotropic at the analytic gradients.

use std::path::Path;

use anyhow::Result;

use super::{compared_panels, Figure};
use crate::compare::checks::CaseResult;
use crate::compare::Field;
use crate::gpu::Gpu;
use crate::mesh::Mesh;
use crate::pair::raster::{
    params_for, receding_plane, render_lod, run_scene_lod, run_scene_with, white,
};
use crate::params::lod::Mipmap;
use crate::params::procedural::ProceduralParams;
use crate::params::raster::{Cull, Interpolation, Mapping, Scene, SolidNoise};
use crate::reference::lod::{chain, grad_pair, LodReference};
use crate::reference::noise::NoiseTables;
use crate::reference::raster::Shading;
use crate::texture::{Format, Texture2D};

/// The NASA world map of Debian's `xplanet-images`, when installed.
const EARTH: &str = "/usr/share/xplanet/images/earth.jpg";

struct Item {
    id: &'static str,
    title: &'static str,
    caption: String,
    mesh: Mesh,
    scene: Scene,
    mapping: Mapping,
    interp: Interpolation,
    light: bool,
    wire: bool,
    tex: Texture2D,
    /// A solid noise texture and the scale of the object-space position (replaces `tex`).
    noise: Option<(SolidNoise, f32)>,
}

impl Item {
    /// The lit sphere:128,64 seen from `scene` in solid `noise` at the object-space position
    /// times `scale`.
    fn noise_sphere(
        id: &'static str,
        title: &'static str,
        caption: &str,
        scene: Scene,
        noise: SolidNoise,
        scale: f32,
    ) -> Result<Item> {
        Ok(Item {
            id,
            title,
            caption: caption.into(),
            mesh: Mesh::sphere(128, 64)?,
            scene,
            mapping: Mapping::Solid,
            interp: Interpolation::Perspective,
            light: true,
            wire: false,
            tex: white(),
            noise: Some((noise, scale)),
        })
    }
}

/// The figure's verdict: the first failing check of the frame, else its colour check (the
/// raster, scene and bump figures show its GPU side).
pub(super) fn verdict<'r>(
    r: &'r CaseResult,
    id: &str,
) -> Result<&'r crate::compare::checks::Check> {
    r.checks
        .iter()
        .find(|c| !c.comparison.passed)
        .or_else(|| {
            r.checks
                .iter()
                .find(|c| c.comparison.what.starts_with("colour"))
        })
        .ok_or_else(|| anyhow::anyhow!("{id}: no colour check"))
}

/// The receding-plane figures and what they measured.
pub struct Receding {
    /// `(mode, GPU RMS, CPU RMS)` of RGB to the box integral of each pixel's footprint, over
    /// the sampled pixels (every 3rd row and column whose footprint spans at most 64 texels).
    #[cfg_attr(not(test), allow(dead_code))] // the tests hold the modes' order to it
    pub rms: Vec<(&'static str, f64, f64)>,
    /// The figures: no mipmaps, trilinear, 16x anisotropic.
    pub figures: Vec<Figure>,
}

/// The receding checkerboard plane ([`receding_plane`]) rasterized three ways, each GPU, CPU
/// and the colour check's mask, and each mode's RMS distance to the box integral of the pixel's
/// footprint over the base level ([`LodReference::box_integral`] at the reference's uv and
/// gradients).
pub fn receding_figures(gpu: &Gpu, out: &Path) -> Result<Receding> {
    let (w, h) = (240, 160);
    let (mesh, scene, p) = receding_plane(w, h);
    let tex = Texture2D::procedural("checker:64x64", Format::Rgba8)?;
    let size = [tex.width, tex.height];
    let modes: [(&str, &str, Mipmap, u32, &str); 3] = [
        ("none", "raster-lod-plane-none", Mipmap::None, 1, "without mipmaps: the base level alone, bilinear; the far rows alias into moire"),
        ("trilinear", "raster-lod-plane-trilinear", Mipmap::Linear, 1, "--mipmap linear: trilinear at lambda = log2(rho_max) from the analytic gradients; the far rows blur to the checker's mean (the footprint's long axis decides)"),
        ("aniso16", "raster-lod-plane-aniso16", Mipmap::Linear, 16, "--mipmap linear --anisotropy 16: up to 16 probes along the footprint's major axis at lambda = log2(rho_max / eta); the squares stay sharp further out"),
    ];
    let mut boxes: Option<(Vec<usize>, Vec<[f64; 4]>)> = None;
    let (mut rms, mut figures) = (Vec::new(), Vec::new());
    for (name, id, mipmap, aniso, what) in modes {
        let lod = render_lod(size, mipmap, aniso);
        let (r, _, frame, g) = run_scene_lod(gpu, &mesh, &scene, &p, &tex, &lod)?;
        let (pixels, bx) = match &boxes {
            Some(b) => b.clone(),
            None => {
                let cpu_chain = chain(&tex, lod.levels)?;
                let refr = LodReference::new(&cpu_chain, &p.sampler, &lod)?;
                let mut pixels = Vec::new();
                let mut bx = Vec::new();
                for y in (0..h as usize).step_by(3) {
                    for x in (0..w as usize).step_by(3) {
                        let i = y * w as usize + x;
                        let gr = frame.grad[i];
                        let span = (gr[0].abs() + gr[2].abs()).max(gr[1].abs() + gr[3].abs())
                            * size[0] as f64;
                        // A NaN span (no gradients) is skipped too.
                        if frame.record[i] == u32::MAX || span.is_nan() || span > 64.0 {
                            continue;
                        }
                        let uv = frame.uv[i].map(|c| c as f32);
                        pixels.push(i);
                        bx.push(refr.box_integral(uv, grad_pair(gr.map(|c| c as f32))));
                    }
                }
                boxes = Some((pixels.clone(), bx.clone()));
                (pixels, bx)
            }
        };
        let gpu_px: Vec<[f64; 4]> = pixels
            .iter()
            .map(|&i| g.color[i].map(|c| c as f64))
            .collect();
        let cpu_px: Vec<[f64; 4]> = pixels.iter().map(|&i| frame.color[i]).collect();
        let (rg, rc) = (super::lod::rms(&gpu_px, &bx), super::lod::rms(&cpu_px, &bx));
        log::info!("{id}: rms to the box integral GPU {rg:.5}, CPU {rc:.5}");
        rms.push((name, rg, rc));
        let colour = verdict(&r, id)?;
        let cpu = Field::new(w, h, 4, frame.color.iter().flatten().copied().collect());
        figures.push(Figure {
            id: id.into(),
            title: format!("A receding checkerboard plane, rasterized, {name}"),
            caption: format!(
                "The plane 16 units wide, 8 tiles of the 64x64 checker per side, from 0.35 above \
                 it; {what}. RMS of RGB to the box integral of each pixel's footprint: GPU \
                 {rg:.4}, CPU {rc:.4} ({} pixels: every 3rd row and column with a footprint of \
                 at most 64 texels). Mask: the colour at the GPU's uv and gradients inside the \
                 LodReference bounds; the gradients are checked apart against the f64 ones.",
                pixels.len()
            ),
            panels: compared_panels(out, id, &colour.gpu, &cpu, &colour.comparison)?,
            comparison: Some(colour.comparison.clone()),
            gpu_ms: Some(g.raster_ms + g.resolve_ms),
        });
    }
    Ok(Receding { rms, figures })
}

/// The rasterizer figures, each GPU, CPU and the mask of the colour check (the verdict is the
/// first failing check of the frame, else the colour check).
pub fn figures(gpu: &Gpu, out: &Path) -> Result<Vec<Figure>> {
    let tables = NoiseTables::new(0);
    let mut figures = items()?
        .into_iter()
        .map(|it| item_figure(gpu, out, it, &tables))
        .collect::<Result<Vec<_>>>()?;
    figures.extend(receding_figures(gpu, out)?.figures);
    Ok(figures)
}

/// The figures' scenes, meshes and textures: a table, one [`Item`] a figure.
fn items() -> Result<Vec<Item>> {
    let size = 320;
    let mut oblique = Scene::new(size, size);
    oblique.eye = [-3.2, 1.4, 1.6];
    oblique.cull = Cull::Back;
    let mut front = Scene::new(size, size);
    front.cull = Cull::Back;
    let (earth, earth_note) = match Texture2D::load(Path::new(EARTH), Format::Rgba8) {
        Ok(t) => (t, "the NASA Visible Earth map from xplanet-images"),
        Err(_) => (
            Texture2D::procedural("uv-grid:1024x512", Format::Rgba8)?,
            "xplanet-images is not installed: the procedural grid stands in for the world map",
        ),
    };
    let mut plane = Scene::new(size, size * 3 / 4);
    plane.eye = [0.35, -1.45, 0.42];
    plane.target = [0.0, 0.2, 0.0];
    let plane_mesh = Mesh::plane();
    let checker = Texture2D::procedural("checker:256x256", Format::Rgba8)?;
    // procedural.comp's latitude/longitude grid (every 15 degrees, prime meridian and equator
    // in red), made by its CPU reference.
    let gp = ProceduralParams::uv_grid(1024, 512);
    let texels = crate::reference::procedural::procedural(&gp);
    let grid = Texture2D::new(
        gp.width,
        gp.height,
        Format::Rgba8,
        bytemuck::cast_slice(&texels).to_vec(),
    )?;
    Ok(vec![
        Item {
            id: "raster-cylinder",
            title: "Abb. 1: a textured cylinder",
            caption: "cylinder:64 with caps, the checkerboard by its uv (u = phi/2pi around, v = \
                      (z+1)/2 up), Lambert light from the camera, back faces culled."
                .into(),
            mesh: Mesh::cylinder(64)?,
            scene: oblique,
            mapping: Mapping::Uv,
            interp: Interpolation::Perspective,
            light: true,
            wire: false,
            tex: checker.clone(),
            noise: None,
        },
        Item {
            id: "raster-grid-sphere",
            title: "Abb. 7: the latitude/longitude grid on the sphere",
            caption: "sphere:128,64 with the seed's sphere mapping per pixel (phi wrapped into \
                      [0, 2pi): no seam), the procedural uv grid, Lambert light."
                .into(),
            mesh: Mesh::sphere(128, 64)?,
            scene: oblique,
            mapping: Mapping::Sphere,
            interp: Interpolation::Perspective,
            light: true,
            wire: false,
            tex: grid.clone(),
            noise: None,
        },
        Item {
            id: "raster-wireframe",
            title: "Abb. 8: the sphere's wireframe",
            caption: "sphere:24,12, every front triangle's edges drawn with the seed's Bresenham \
                      line (8-connected, both ends) over the grid-textured fill."
                .into(),
            mesh: Mesh::sphere(24, 12)?,
            scene: oblique,
            mapping: Mapping::Sphere,
            interp: Interpolation::Perspective,
            light: true,
            wire: true,
            tex: Texture2D::procedural("uv-grid:512x256", Format::Rgba8)?,
            noise: None,
        },
        Item {
            id: "raster-globe",
            title: "Abb. 9: the textured globe",
            caption: format!(
                "sphere:128,64 from the default camera (eye -3,0,0, up +z: the phi = pi \
                 meridian, longitude 0, faces the camera, north up), {earth_note}."
            ),
            mesh: Mesh::sphere(128, 64)?,
            scene: front,
            mapping: Mapping::Sphere,
            interp: Interpolation::Perspective,
            light: false,
            wire: false,
            tex: earth,
            noise: None,
        },
        Item {
            id: "raster-plane-affine",
            title: "Affine (the seed's screen-linear) interpolation on a receding plane",
            caption: "The plane's two triangles with uv interpolated linearly in screen space: \
                      the checkerboard bends along the diagonal."
                .into(),
            mesh: plane_mesh.clone(),
            scene: plane,
            mapping: Mapping::Uv,
            interp: Interpolation::Affine,
            light: false,
            wire: false,
            tex: checker.clone(),
            noise: None,
        },
        Item {
            id: "raster-plane-perspective",
            title: "Perspective-correct interpolation on the same plane",
            caption: "f = sum(b_i f_i / w_i) / sum(b_i / w_i): straight squares receding.".into(),
            mesh: plane_mesh,
            scene: plane,
            mapping: Mapping::Uv,
            interp: Interpolation::Perspective,
            light: false,
            wire: false,
            tex: checker,
            noise: None,
        },
        Item::noise_sphere(
            "raster-abb12-noise-sphere",
            "Abb. 12: Perlin noise on a sphere, rasterized (solid texture)",
            "sphere:128,64 with --texture noise:fbm --mapping solid: 3D fBm (5 octaves of \
             Perlin's improved noise) at the interpolated object-space position times 3 \
             (radius 3 noise units), per pixel in the resolve pass; no parametrisation, no \
             seam, no poles. Lambert light; the ramp of the noise figure's Abb. 12.",
            oblique,
            SolidNoise {
                // The noise figure's mapping of [-1, 1] (fBm's range is wider, rarely used).
                range: [-1.0, 0.5, 0.0, 0.0],
                dark: [0.25, 0.35, 0.75, 1.0],
                light: [0.95, 0.85, 0.6, 1.0],
                ..SolidNoise::parse("noise:fbm")?
            },
            3.0,
        )?,
        Item::noise_sphere(
            "raster-marble-sphere",
            "A marble sphere: solid turbulence through sin",
            "sphere:128,64 with --texture noise:marble --mapping solid --uv-scale 2.5: \
             sin(4x + 4 turbulence(p)) of the object-space position, veins running through \
             the solid, Lambert light.",
            oblique,
            SolidNoise::parse("noise:marble")?,
            2.5,
        )?,
    ])
}

/// One item drawn on the GPU and by the CPU reference, compared, its panels written.
fn item_figure(gpu: &Gpu, out: &Path, it: Item, tables: &NoiseTables) -> Result<Figure> {
    let mut p = params_for(&it.scene, it.mapping, it.interp);
    p.light = it.light as u32;
    if it.wire {
        p.wire = 1;
        p.wire_color = u32::from_le_bytes([255, 255, 255, 255]);
    }
    let shading = match &it.noise {
        Some((solid, scale)) => {
            p.light_dir[3] = *scale;
            Shading::Noise { solid, tables }
        }
        None => Shading::Texture(Some(&it.tex)),
    };
    let (r, _, frame, gpu_ms) = run_scene_with(gpu, &it.mesh, &it.scene, &p, shading)?;
    let colour = verdict(&r, it.id)?;
    let (w, h) = (it.scene.width, it.scene.height);
    let cpu = Field::new(w, h, 4, frame.color.iter().flatten().copied().collect());
    Ok(Figure {
        id: it.id.into(),
        title: it.title.into(),
        caption: it.caption,
        panels: compared_panels(out, it.id, &colour.gpu, &cpu, &colour.comparison)?,
        comparison: Some(colour.comparison.clone()),
        gpu_ms: Some(gpu_ms),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The demo's receding plane rasterized without mipmaps, trilinear and 16x anisotropic: every
    /// frame passes its checks, the GPU's RMS to the box integral equals the reference's within
    /// 1e-3, and 16x anisotropic gets closer to the box integral than trilinear, which gets closer
    /// than no mipmaps (aliasing).
    #[test]
    fn demo_receding_plane_passes_and_anisotropic_gets_closest() {
        let gpu = texmap::testing::gpu();
        let out = texmap::testing::temp_dir("raster-lod-demo");
        let m = receding_figures(gpu, &out).unwrap();
        eprintln!("rms to the box integral (mode, gpu, cpu): {:?}", m.rms);
        for (name, g, cpu) in &m.rms {
            assert!((g - cpu).abs() < 1e-3, "{name}: gpu {g} cpu {cpu}");
        }
        let [none, tri, aniso] = [m.rms[0].1, m.rms[1].1, m.rms[2].1];
        assert!(aniso < tri && tri < none, "{:?}", m.rms);
        super::super::assert_figures_pass(gpu, &m.figures, 3, &out);
    }
}
