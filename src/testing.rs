//! Test support for crates that hold their own GPU results against texmap's (and for texmap's
//! own tests): one shared GPU per test binary with the validation layer on, and the canary that
//! turns validation messages into a test failure.

use std::sync::OnceLock;

use crate::gpu::{Gpu, GpuOptions};

/// The test binary's GPU (lavapipe on CI), opened once with the validation layer, from the
/// `TEXMAP_*` environment otherwise.
///
/// Panics, failing the test, when there is no Vulkan device: a GPU test never passes silently.
pub fn gpu() -> &'static Gpu {
    static GPU: OnceLock<Gpu> = OnceLock::new();
    GPU.get_or_init(|| {
        let mut opts = GpuOptions::from_env();
        opts.validation = true;
        match Gpu::new(&opts) {
            Ok(gpu) => {
                if !gpu.validation_enabled() {
                    eprintln!(
                        "warning: VK_LAYER_KHRONOS_validation is not installed; GPU tests run \
                         without it (run tools/setup.sh)"
                    );
                }
                gpu
            }
            Err(e) => panic!(
                "GPU tests need a Vulkan device and found none: {e}\n\
                 Install Mesa lavapipe and the loader with `tools/setup.sh` \
                 (Debian: apt-get install mesa-vulkan-drivers libvulkan1 vulkan-validationlayers)"
            ),
        }
    })
}

/// Fails (panics) if the validation layer reported errors since the last call.
pub fn assert_no_validation_errors(gpu: &Gpu) {
    let errors = gpu.take_validation_errors();
    assert!(
        errors.is_empty(),
        "validation errors:\n{}",
        errors.join("\n")
    );
}

/// A fresh, empty temporary folder for one test (`tag` and the process id in its name).
pub fn temp_dir(tag: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("texmap-test-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}
