//! Demo figures of scene files (`texmap render FILE`): a textured glTF model drawn with its
//! own sampler, a multi-material OBJ, and the Stanford bunny with a solid noise texture, each
//! GPU beside the CPU reference with the error mask of its colour check.
//!
//! The assets come from Debian packages that `tools/setup.sh` installs; a missing one is an
//! error naming the package (the figures are not faked with stand-ins).

use std::path::Path;

use anyhow::{bail, Context, Result};

use super::{compared_panels, Figure};
use crate::compare::checks::CaseResult;
use crate::compare::{Comparison, Field};
use crate::gpu::Gpu;
use crate::pair::raster::{params_for, run_scene_lod, run_scene_with, white};
use crate::params::lod::{LodParams, Mipmap, SOURCE_GRADIENTS};
use crate::params::raster::{Interpolation, Mapping, Scene, SolidNoise};
use crate::reference::noise::NoiseTables;
use crate::reference::raster::{Frame, Shading};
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
    let mut used = vec![false; file.materials.len()];
    for &m in &file.material {
        used[m as usize] = true;
    }
    let mut acc = Composition::new();
    for (mi, mat) in file.materials.iter().enumerate() {
        if !used[mi] {
            continue;
        }
        let (r, frame, ms) = material_pass(gpu, file, &scene, mat)?;
        acc.add(file, name, mi, &r, &frame, ms)?;
    }
    Ok(acc.finish(name))
}

/// One material's full frame as `texmap render` draws it: its texture (white for none),
/// sampler and mip filter, Lambert light unless unlit; the checks, the reference's frame and
/// the GPU milliseconds.
fn material_pass(
    gpu: &Gpu,
    file: &SceneFile,
    scene: &Scene,
    mat: &crate::scene::Material,
) -> Result<(CaseResult, Frame, f64)> {
    let mut p = params_for(scene, Mapping::Uv, Interpolation::Perspective);
    p.sampler = mat.sampler;
    p.light = (!mat.unlit) as u32;
    let white_tex = white();
    let tex = mat.texture.as_ref().unwrap_or(&white_tex);
    Ok(if mat.mipmap != Mipmap::None && mat.texture.is_some() {
        let levels = 32 - tex.width.max(tex.height).leading_zeros();
        let lod = LodParams::new(mat.mipmap, levels, SOURCE_GRADIENTS);
        let (r, _, frame, g) = run_scene_lod(gpu, &file.mesh, scene, &p, tex, &lod)?;
        (r, frame, g.raster_ms + g.resolve_ms)
    } else {
        let (r, _, frame, ms) =
            run_scene_with(gpu, &file.mesh, scene, &p, Shading::Texture(Some(tex)))?;
        (r, frame, ms)
    })
}

/// The passes composed so far: each pixel's colours, mask and excess from the pass of its
/// material (the background from the first), the statistics over all passes.
struct Composition {
    gpu_c: Vec<f64>,
    cpu_c: Vec<f64>,
    mask: Vec<bool>,
    excess: Vec<f64>,
    all_passed: bool,
    rmse: f64,
    psnr: f64,
    gpu_ms: f64,
    max_abs: Vec<f64>,
    tolerances: Vec<String>,
    first_failure: Option<(usize, usize, f64, f64)>,
    passes: usize,
}

impl Composition {
    fn new() -> Self {
        let n = (SIZE * SIZE) as usize;
        Self {
            gpu_c: vec![0.0; n * 4],
            cpu_c: vec![0.0; n * 4],
            mask: vec![false; n],
            excess: vec![0.0; n],
            all_passed: true,
            rmse: 0.0,
            psnr: f64::INFINITY,
            gpu_ms: 0.0,
            max_abs: vec![0.0; 4],
            tolerances: Vec::new(),
            first_failure: None,
            passes: 0,
        }
    }

    /// Material `mi`'s pass (its checks `r`, the reference's `frame`, `ms` on the GPU) onto
    /// the pixels that show it; an error naming the scene `name` and the material when the
    /// pass has no colour check.
    fn add(
        &mut self,
        file: &SceneFile,
        name: &str,
        mi: usize,
        r: &CaseResult,
        frame: &Frame,
        ms: f64,
    ) -> Result<()> {
        self.passes += 1;
        self.gpu_ms += ms;
        self.all_passed &= r.checks.iter().all(|c| c.comparison.passed);
        let colour = r
            .checks
            .iter()
            .find(|c| c.comparison.what.starts_with("colour"))
            .with_context(|| {
                let m = &file.materials[mi].name;
                format!("{name}: material {mi} ({m}): no colour check")
            })?;
        let c = &colour.comparison;
        self.rmse = self.rmse.max(c.rmse);
        self.psnr = self.psnr.min(c.psnr);
        for (m, &a) in self.max_abs.iter_mut().zip(&c.max_abs) {
            *m = m.max(a);
        }
        if !self.tolerances.contains(&c.tolerance) {
            self.tolerances.push(c.tolerance.clone());
        }
        let k = file.materials[mi].base_color;
        for i in 0..self.mask.len() {
            let id = frame.ids[i];
            let mine = if id == 0 {
                self.passes == 1
            } else {
                file.material[(id - 1) as usize] as usize == mi
            };
            if !mine {
                continue;
            }
            // The material's base colour times its sample, on both sides alike.
            let f = if id == 0 { [1.0; 4] } else { k.map(f64::from) };
            for (ch, &fc) in f.iter().enumerate() {
                self.gpu_c[i * 4 + ch] = colour.gpu.data[i * 4 + ch] * fc;
                self.cpu_c[i * 4 + ch] = frame.color[i][ch] * fc;
            }
            self.mask[i] = c.mask.get(i).copied().unwrap_or(false);
            self.excess[i] = c.excess.get(i).copied().unwrap_or(0.0);
            if self.mask[i] && self.first_failure.is_none() {
                self.first_failure = c.first_failure;
            }
        }
        Ok(())
    }

    /// The composed frame of `name`, its colours sRGB-encoded for display.
    fn finish(mut self, name: &str) -> Composed {
        // The textures are sRGB and the colours linear: shown encoded, as `texmap render`
        // writes them (the check was made on the linear values).
        for c in self
            .gpu_c
            .chunks_exact_mut(4)
            .chain(self.cpu_c.chunks_exact_mut(4))
        {
            for v in &mut c[..3] {
                *v = crate::texture::linear_to_srgb(*v);
            }
        }
        let passes = self.passes;
        let mut comparison = Comparison {
            max_abs: self.max_abs,
            rmse: self.rmse,
            psnr: self.psnr,
            first_failure: self.first_failure,
            ..Comparison::from_mask(
                format!("colour of {name}, {passes} material passes composed (GPU vs CPU)"),
                self.tolerances.join("; "),
                self.mask,
                self.excess,
                (SIZE, SIZE),
            )
        };
        comparison.passed &= self.all_passed;
        Composed {
            gpu: Field::new(SIZE, SIZE, 4, self.gpu_c),
            cpu: Field::new(SIZE, SIZE, 4, self.cpu_c),
            comparison,
            gpu_ms: self.gpu_ms,
            passes,
        }
    }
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
    let colour = super::raster::verdict(&r, "bunny")?;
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

/// `figures` made on the test device into a fresh folder `dir`: `n` of them, each passing
/// with its three panels written ([`super::assert_figures_pass`]).
#[cfg(test)]
pub(super) fn assert_made_and_pass(
    dir: &str,
    n: usize,
    figures: impl Fn(&Gpu, &Path) -> Result<Vec<Figure>>,
) {
    let gpu = texmap::testing::gpu();
    let out = texmap::testing::temp_dir(dir);
    let figs = figures(gpu, &out).unwrap();
    super::assert_figures_pass(gpu, &figs, n, &out);
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every scene figure is made and passes, with its three panels written.
    #[test]
    fn scene_figures_pass() {
        assert_made_and_pass("scene-demo", 3, figures);
    }
}
