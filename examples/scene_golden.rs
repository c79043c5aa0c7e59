//! A downstream project's golden-image test of a scene file: load a glTF asset with texmap's
//! scene reader, rasterize it on the GPU (lavapipe in CI) through the library API with the
//! file's own texture and sampler, and hold the frame's triangle ids against a 64x64 PNG
//! checked in beside this file (`examples/golden/box-textured-ids-64x64.png`).
//!
//! Why ids and not colours: the rasterizer's coverage and depth are fixed-point integer
//! arithmetic, so every conformant device gives the same ids bit for bit, and the golden is
//! exact; the colours are float filtering, held to the CPU reference's bounds by `texmap
//! render --compare` rather than to one device's bytes. The ids are also checked against the
//! CPU reference's, bit for bit.
//!
//! The asset is Khronos' BoxTextured.glb from Debian's `assimp-testmodels` (installed by
//! `tools/setup.sh`), read in place. Run by `cargo test` (`test = true` in Cargo.toml);
//! `cargo run --example scene_golden` runs the check once;
//! `TEXMAP_UPDATE_GOLDEN=1 cargo test --example scene_golden` rewrites the golden; a failure
//! leaves the GPU image, the golden, the error mask and the heatmap in
//! `target/texmap-evidence/example-scene-golden/`.

use std::path::{Path, PathBuf};

use texmap::compare::{compare, write_evidence, Field, Tolerance};
use texmap::gpu::ops::raster::{render, upload_texture};
use texmap::gpu::{Gpu, GpuOptions};
use texmap::pair::raster::params_for;
use texmap::params::raster::{setup, Interpolation, Mapping, Scene};
use texmap::reference::raster::{resolve_with, visibility, Shading};
use texmap::scene::SceneFile;

/// The asset, from `assimp-testmodels`.
const ASSET: &str = "/usr/share/assimp/models/glTF2/BoxTextured-glTF-Binary/BoxTextured.glb";
/// The frame: small, so the check is quick and the golden tiny.
const SIZE: u32 = 64;

fn golden_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/golden/box-textured-ids-64x64.png")
}

/// An id as a colour, one to one for ids below 2^24: times an odd constant modulo 2^24 (a
/// bijection there), so neighbouring ids get distinct colours; opaque; the background (id 0)
/// is black.
fn id_rgba(id: u32) -> [u8; 4] {
    let [r, g, b, _] = (id.wrapping_mul(0x9E_3779) & 0xFF_FFFF).to_le_bytes();
    [r, g, b, 255]
}

/// The GPU's and the CPU reference's triangle ids of `file` from `eye` (the automatic
/// framing's target and up), the first material's texture and sampler.
fn ids(gpu: &Gpu, file: &SceneFile, eye: Option<[f64; 3]>) -> Result<(Vec<u32>, Vec<u32>), String> {
    let cam = file.framing(1.0);
    let mut scene = Scene::new(SIZE, SIZE);
    scene.eye = eye.unwrap_or(cam.eye);
    scene.target = cam.target;
    scene.up = cam.up;
    scene.projection = cam.projection;
    scene.near = cam.near;
    scene.far = cam.far.unwrap_or(100.0);
    let tris = setup(&file.mesh, &scene).map_err(|e| format!("{ASSET}: {e:#}"))?;
    let mut params = params_for(&scene, Mapping::Uv, Interpolation::Perspective);
    let mat = &file.materials[0];
    params.sampler = mat.sampler;
    let tex = mat
        .texture
        .as_ref()
        .ok_or(format!("{ASSET}: the material has no texture"))?;
    let gtex = upload_texture(gpu, tex).map_err(|e| format!("{ASSET}: {e}"))?;
    let g = render(gpu, &tris, &params, &gtex).map_err(|e| format!("{ASSET}: {e}"))?;
    let vis = visibility(&tris, SIZE, SIZE);
    let c = resolve_with(&tris, &vis, &params, Shading::Texture(Some(tex)))
        .map_err(|e| format!("{ASSET}: {e:#}"))?;
    Ok((g.ids, c.ids))
}

/// Renders the asset's ids and compares them with the golden, bit for bit.
fn check_golden(gpu: &Gpu, eye: Option<[f64; 3]>) -> Result<(), String> {
    let file = SceneFile::load(Path::new(ASSET))
        .map_err(|e| format!("{e:#} (install assimp-testmodels: bash tools/setup.sh)"))?;
    let (gpu_ids, cpu_ids) = ids(gpu, &file, eye)?;
    if gpu_ids != cpu_ids {
        return Err(format!("{ASSET}: GPU ids differ from the CPU reference's"));
    }
    let bytes: Vec<u8> = gpu_ids.iter().flat_map(|&id| id_rgba(id)).collect();
    let path = golden_path();
    if std::env::var("TEXMAP_UPDATE_GOLDEN").is_ok_and(|v| v == "1") {
        image::RgbaImage::from_raw(SIZE, SIZE, bytes)
            .ok_or("image size")?
            .save(&path)
            .map_err(|e| format!("{}: {e}", path.display()))?;
        return Ok(());
    }
    let golden = image::open(&path).map_err(|e| format!("golden {}: {e}", path.display()))?;
    let gpu_field = Field::from_rgba8(SIZE, SIZE, &bytes);
    let cmp = compare(
        &format!("GPU ids of {ASSET} vs golden {}", path.display()),
        &gpu_field,
        &Field::from_image(&golden),
        &Tolerance::Exact,
    )
    .map_err(|e| e.to_string())?;
    if cmp.passed {
        return Ok(());
    }
    let dir =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("target/texmap-evidence/example-scene-golden");
    let ev = write_evidence(&dir, &cmp, &gpu_field, &Field::from_image(&golden))
        .map_err(|e| format!("{e:#}"))?;
    Err(format!("{cmp}\nevidence: {}", ev.dir.display()))
}

/// `cargo run --example scene_golden`: the same check once, exit 1 on a mismatch.
fn main() {
    let gpu = match Gpu::new(&GpuOptions::from_env()) {
        Ok(g) => g,
        Err(e) => {
            eprintln!("no Vulkan device ({e:#}): install lavapipe (Debian: mesa-vulkan-drivers)");
            std::process::exit(1);
        }
    };
    match check_golden(&gpu, None) {
        Ok(()) => println!("{ASSET}: ids match {}", golden_path().display()),
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(1);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_gltf_asset_matches_its_golden() {
        // The library's test support: one GPU with the validation layer on.
        let gpu = texmap::testing::gpu();
        check_golden(gpu, None).unwrap();
        // The check can fail: the box from another side is not the golden.
        if std::env::var("TEXMAP_UPDATE_GOLDEN").is_err() {
            let e = check_golden(gpu, Some([-2.0, -1.5, -2.5])).unwrap_err();
            assert!(e.contains("vs golden") && e.contains("FAIL"), "{e}");
        }
        texmap::testing::assert_no_validation_errors(gpu);
    }
}
