//! Demo figures of scene files (`texmap render FILE`): a textured glTF model drawn with its
//! own sampler, a multi-material OBJ, and the Stanford bunny with a solid noise texture, each
//! GPU beside the CPU reference with the error mask of its colour check.
//!
//! The assets come from Debian packages that `tools/setup.sh` installs; a missing one is an
//! error naming the package (the figures are not faked with stand-ins).

use std::path::Path;

use anyhow::{bail, Context, Result};

use super::{compared_panels, Figure};
use crate::compare::{Comparison, Field};
use crate::gpu::Gpu;
use crate::pair::raster::{params_for, run_scene_lod, run_scene_with, white};
use crate::params::lod::{LodParams, Mipmap, SOURCE_GRADIENTS};
use crate::params::raster::{Interpolation, Mapping, Scene, SolidNoise};
use crate::reference::noise::NoiseTables;
use crate::reference::raster::Shading;
use crate::scene::SceneFile;

/// `assimp-testmodels`' Khronos sample: one texture with its own sampler
/// (`NEAREST_MIPMAP_LINEAR` minification, `MIRRORED_REPEAT` across, `CLAMP_TO_EDGE` down).
const BOX_TEXTURED: &str = "/usr/share/assimp/models/glTF2/BoxTextured-glTF/BoxTextured.gltf";
/// `assimp-testmodels`' spider: an OBJ with an MTL library of several textured materials.
const SPIDER: &str = "/usr/share/assimp/models/OBJ/spider.obj";
/// `glmark2-data`'s Stanford bunny (69666 triangles).
const BUNNY: &str = "/usr/share/glmark2/models/bunny.obj";

/// The frame of every scene figure: small, so the demo stays quick on lavapipe.
const SIZE: u32 = 256;

/// `path`, or an error naming the Debian package that installs it.
fn asset<'a>(path: &'a str, package: &str) -> Result<&'a Path> {
    let p = Path::new(path);
    if !p.is_file() {
        bail!("{path}: missing: install the Debian package {package} (bash tools/setup.sh)");
    }
    Ok(p)
}

/// The scene of `file` from its first camera, else its automatic framing.
fn camera_scene(file: &SceneFile) -> Scene {
    let cam = file
        .cameras
        .first()
        .cloned()
        .unwrap_or_else(|| file.framing(1.0));
    cam.scene(SIZE, SIZE)
}

/// One composed frame of a scene file: GPU and CPU colours and the colour check's mask, each
/// pixel from the pass of the material its visible triangle belongs to (as `texmap render`
/// composes them).
struct Composed {
    gpu: Field,
    cpu: Field,
    comparison: Comparison,
    gpu_ms: f64,
    passes: usize,
}

/// Renders every used material of `file` as `texmap render` does (one full frame per
/// material with its texture, sampler and mip filter, Lambert light unless unlit) and composes
/// the passes by the CPU's ids (equal to the GPU's bit for bit, which each pass checks).
///
/// The composed verdict passes only if every pass passed all its checks; its mask, excess and
/// failure counts are taken per pixel from the pass of that pixel's material (the background
/// from the first pass), its RMSE is the largest and its PSNR the smallest of the passes'.
fn compose(gpu: &Gpu, file: &SceneFile, name: &str) -> Result<Composed> {
    let scene = camera_scene(file);
    let n = (SIZE * SIZE) as usize;
    let (mut gpu_c, mut cpu_c) = (vec![0.0; n * 4], vec![0.0; n * 4]);
    let mut mask = vec![false; n];
    let mut excess = vec![0.0; n];
    let (mut all_passed, mut rmse, mut psnr, mut gpu_ms) = (true, 0.0f64, f64::INFINITY, 0.0);
    let (mut max_abs, mut tolerances) = (vec![0.0f64; 4], Vec::<String>::new());
    let mut first_failure = None;
    let mut used = vec![false; file.materials.len()];
    for &m in &file.material {
        used[m as usize] = true;
    }
    let mut passes = 0;
    for (mi, mat) in file.materials.iter().enumerate() {
        if !used[mi] {
            continue;
        }
        let mut p = params_for(&scene, Mapping::Uv, Interpolation::Perspective);
        p.sampler = mat.sampler;
        p.light = (!mat.unlit) as u32;
        let white_tex = white();
        let tex = mat.texture.as_ref().unwrap_or(&white_tex);
        let (r, frame, ms) = if mat.mipmap != Mipmap::None && mat.texture.is_some() {
            let levels = 32 - tex.width.max(tex.height).leading_zeros();
            let lod = LodParams::new(mat.mipmap, levels, SOURCE_GRADIENTS);
            let (r, _, frame, g) = run_scene_lod(gpu, &file.mesh, &scene, &p, tex, &lod)?;
            (r, frame, g.raster_ms + g.resolve_ms)
        } else {
            let (r, _, frame, ms) =
                run_scene_with(gpu, &file.mesh, &scene, &p, Shading::Texture(Some(tex)))?;
            (r, frame, ms)
        };
        passes += 1;
        gpu_ms += ms;
        all_passed &= r.checks.iter().all(|c| c.comparison.passed);
        let colour = r
            .checks
            .iter()
            .find(|c| c.comparison.what.starts_with("colour"))
            .with_context(|| format!("{name}: material {mi} ({}): no colour check", mat.name))?;
        let c = &colour.comparison;
        rmse = rmse.max(c.rmse);
        psnr = psnr.min(c.psnr);
        for (m, &a) in max_abs.iter_mut().zip(&c.max_abs) {
            *m = m.max(a);
        }
        if !tolerances.contains(&c.tolerance) {
            tolerances.push(c.tolerance.clone());
        }
        let k = mat.base_color;
        for i in 0..n {
            let id = frame.ids[i];
            let mine = if id == 0 {
                passes == 1
            } else {
                file.material[(id - 1) as usize] as usize == mi
            };
            if !mine {
                continue;
            }
            // The material's base colour times its sample, on both sides alike.
            let f = if id == 0 { [1.0; 4] } else { k.map(f64::from) };
            for ch in 0..4 {
                gpu_c[i * 4 + ch] = colour.gpu.data[i * 4 + ch] * f[ch];
                cpu_c[i * 4 + ch] = frame.color[i][ch] * f[ch];
            }
            mask[i] = c.mask.get(i).copied().unwrap_or(false);
            excess[i] = c.excess.get(i).copied().unwrap_or(0.0);
            if mask[i] && first_failure.is_none() {
                first_failure = c.first_failure;
            }
        }
    }
    // The textures are sRGB and the colours linear: shown encoded, as `texmap render` writes
    // them (the check was made on the linear values).
    for c in gpu_c.chunks_exact_mut(4).chain(cpu_c.chunks_exact_mut(4)) {
        for v in &mut c[..3] {
            *v = crate::texture::linear_to_srgb(*v);
        }
    }
    let over = mask.iter().filter(|&&b| b).count();
    let comparison = Comparison {
        what: format!("colour of {name}, {passes} material passes composed (GPU vs CPU)"),
        tolerance: tolerances.join("; "),
        passed: all_passed && over == 0,
        pixels: n,
        over,
        max_abs,
        rmse,
        psnr,
        mask,
        excess,
        width: SIZE,
        height: SIZE,
        first_failure,
    };
    Ok(Composed {
        gpu: Field::new(SIZE, SIZE, 4, gpu_c),
        cpu: Field::new(SIZE, SIZE, 4, cpu_c),
        comparison,
        gpu_ms,
        passes,
    })
}

/// The scene-file figures: BoxTextured (glTF), the spider (OBJ + MTL), the noise bunny.
pub fn figures(gpu: &Gpu, out: &Path) -> Result<Vec<Figure>> {
    let mut figures = Vec::new();
    for (id, title, path, package, what) in [
        (
            "scene-gltf-box-textured",
            "A textured glTF model with its own sampler",
            BOX_TEXTURED,
            "assimp-testmodels",
            "Khronos' BoxTextured.gltf (assimp-testmodels), as `texmap render` draws it: the \
             file's sampler (minFilter NEAREST_MIPMAP_LINEAR: nearest texels within a level, \
             linear between levels; wrapS MIRRORED_REPEAT, wrapT CLAMP_TO_EDGE) onto texmap's \
             filter, mip filter and wraps, the baseColorTexture in sRGB, from the automatic \
             framing (the file has no camera).",
        ),
        (
            "scene-obj-spider",
            "A multi-material OBJ: the spider with its MTL textures",
            SPIDER,
            "assimp-testmodels",
            "spider.obj (assimp-testmodels) with its MTL library: every usemtl group drawn \
             with its own map_Kd texture and Kd colour, one full frame per material composed \
             by triangle id, so no texel crosses from one material into another.",
        ),
    ] {
        let file = SceneFile::load(asset(path, package)?)?;
        let c = compose(gpu, &file, path)?;
        figures.push(Figure {
            id: id.into(),
            title: title.into(),
            caption: format!(
                "{what} {} triangles, {} materials drawn, {SIZE}x{SIZE}, shown sRGB-encoded as \
                 `texmap render` writes it. Mask: each pixel's linear colour within the reference \
                 sampler's bounds for its material's pass.",
                file.mesh.triangles(),
                c.passes
            ),
            panels: compared_panels(out, id, &c.gpu, &c.cpu, &c.comparison)?,
            comparison: Some(c.comparison),
            gpu_ms: Some(c.gpu_ms),
        });
    }
    figures.push(bunny(gpu, out)?);
    Ok(figures)
}

/// The Stanford bunny with solid marble noise at its object-space position, Lambert light.
fn bunny(gpu: &Gpu, out: &Path) -> Result<Figure> {
    let id = "scene-bunny-noise";
    let file = SceneFile::load(asset(BUNNY, "glmark2-data")?)?;
    let scene = camera_scene(&file);
    let mut p = params_for(&scene, Mapping::Solid, Interpolation::Perspective);
    p.light = 1;
    // The bunny is about 2 units across: 4 noise units over it show the veins.
    p.light_dir[3] = 2.0;
    let solid = SolidNoise::parse("noise:marble")?;
    let tables = NoiseTables::new(0);
    let shading = Shading::Noise {
        solid: &solid,
        tables: &tables,
    };
    let (r, _, frame, ms) = run_scene_with(gpu, &file.mesh, &scene, &p, shading)?;
    let colour = r
        .checks
        .iter()
        .find(|c| !c.comparison.passed)
        .or_else(|| {
            r.checks
                .iter()
                .find(|c| c.comparison.what.starts_with("colour"))
        })
        .context("bunny: no colour check")?;
    let cpu = Field::new(
        SIZE,
        SIZE,
        4,
        frame.color.iter().flatten().copied().collect(),
    );
    Ok(Figure {
        id: id.into(),
        title: "The Stanford bunny with a solid noise texture".into(),
        caption: format!(
            "bunny.obj from glmark2-data ({} triangles), --texture noise:marble --mapping solid \
             --uv-scale 2: the marble of the object-space position per pixel in the resolve \
             pass, no parametrisation needed; Lambert light, automatic framing, {SIZE}x{SIZE}.",
            file.mesh.triangles()
        ),
        panels: compared_panels(out, id, &colour.gpu, &cpu, &colour.comparison)?,
        comparison: Some(colour.comparison.clone()),
        gpu_ms: Some(ms),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every scene figure is made and passes, with its three panels written.
    #[test]
    fn scene_figures_pass() {
        let gpu = texmap::testing::gpu();
        let out = texmap::testing::temp_dir("scene-demo");
        let figs = figures(gpu, &out).unwrap();
        super::super::assert_figures_pass(gpu, &figs, 3, &out);
    }
}
