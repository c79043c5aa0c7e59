//! Shared test set-up: one GPU per test binary, validation on, and a canary that fails the test
//! on any validation error.

#![allow(dead_code)]

use std::sync::OnceLock;

use texmap::gpu::{Gpu, GpuOptions};

/// The test binary's GPU (lavapipe on CI), opened once with the validation layer.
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

/// Fails if the validation layer reported errors since the last call.
pub fn assert_no_validation_errors(gpu: &Gpu) {
    let errors = gpu.take_validation_errors();
    assert!(
        errors.is_empty(),
        "validation errors:\n{}",
        errors.join("\n")
    );
}
