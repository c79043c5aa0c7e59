//! A downstream project's golden-image test: render on the GPU (lavapipe in CI) with texmap as a
//! library and hold the result against a PNG checked in beside this file. A project depending on
//! texmap takes it as `texmap = { version = "0.1", default-features = false }` (the host, the
//! ops, the references and the harness, without the command line).
//!
//! Run as a test by `cargo test` (`test = true` in Cargo.toml). `TEXMAP_UPDATE_GOLDEN=1 cargo
//! test --example golden` rewrites the goldens; a failure leaves the GPU image, the golden, the
//! error mask and the heatmap in `target/texmap-evidence/example-golden/`.

use std::path::{Path, PathBuf};

use texmap::compare::{compare, write_evidence, Field, Tolerance};
use texmap::gpu::ops::procedural::procedural;
use texmap::gpu::{Gpu, GpuOptions};
use texmap::params::procedural::ProceduralParams;

fn golden_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/golden")
}

/// Renders `params` on `gpu` and compares it with `examples/golden/NAME.png`, bit for bit: the
/// procedural textures are integer arithmetic, so every conformant device gives the same bytes.
fn check_golden(gpu: &Gpu, name: &str, params: &ProceduralParams) -> Result<(), String> {
    let (texels, _) = procedural(gpu, params).map_err(|e| format!("{name}: {e}"))?;
    let bytes: Vec<u8> = bytemuck::cast_slice(&texels).to_vec();
    let path = golden_dir().join(format!("{name}.png"));
    if std::env::var("TEXMAP_UPDATE_GOLDEN").is_ok_and(|v| v == "1") {
        image::RgbaImage::from_raw(params.width, params.height, bytes)
            .ok_or("image size")?
            .save(&path)
            .map_err(|e| format!("{}: {e}", path.display()))?;
        return Ok(());
    }
    let golden = image::open(&path).map_err(|e| format!("golden {}: {e}", path.display()))?;
    let gpu_field = Field::from_rgba8(params.width, params.height, &bytes);
    let cmp = compare(
        &format!("GPU {name} vs golden {}", path.display()),
        &gpu_field,
        &Field::from_image(&golden),
        &Tolerance::Exact,
    )
    .map_err(|e| e.to_string())?;
    if cmp.passed {
        return Ok(());
    }
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("target/texmap-evidence/example-golden")
        .join(name);
    let ev = write_evidence(&dir, &cmp, &gpu_field, &Field::from_image(&golden))
        .map_err(|e| format!("{e:#}"))?;
    Err(format!("{cmp}\nevidence: {}", ev.dir.display()))
}

/// The goldens this example holds: name and texture.
fn goldens() -> [(&'static str, ProceduralParams); 2] {
    [
        (
            "checkerboard-96x64",
            ProceduralParams::checkerboard(96, 64, 8),
        ),
        ("uv-grid-128x64", ProceduralParams::uv_grid(128, 64)),
    ]
}

/// `cargo run --example golden`: the same check once, exit 1 on a mismatch.
fn main() {
    let gpu = match Gpu::new(&GpuOptions::from_env()) {
        Ok(g) => g,
        Err(e) => {
            eprintln!("no Vulkan device ({e}): install lavapipe (Debian: mesa-vulkan-drivers)");
            std::process::exit(1);
        }
    };
    for (name, params) in goldens() {
        match check_golden(&gpu, name, &params) {
            Ok(()) => println!("{name}: matches its golden"),
            Err(e) => {
                eprintln!("{e}");
                std::process::exit(1);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn procedural_textures_match_their_goldens() {
        // The library's test support: one GPU with the validation layer on.
        let gpu = texmap::testing::gpu();
        for (name, params) in goldens() {
            check_golden(gpu, name, &params).unwrap();
        }
        // The check can fail: a different texture is not the golden (not while rewriting).
        if std::env::var("TEXMAP_UPDATE_GOLDEN").is_err() {
            let wrong = ProceduralParams::checkerboard(96, 64, 4);
            assert!(check_golden(gpu, "checkerboard-96x64", &wrong).is_err());
        }
        texmap::testing::assert_no_validation_errors(gpu);
    }
}
