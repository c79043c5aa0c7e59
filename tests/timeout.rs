//! A dispatch that runs past the fence timeout is an error, not a hang, and the device refuses
//! further work instead of reusing a command buffer that may still run. Its own test binary: the
//! device it poisons is not shared.

use std::time::{Duration, Instant};

use texmap::gpu::{Binding, BufferDesc, Gpu, GpuError, GpuOptions};

#[test]
fn a_runaway_dispatch_times_out() {
    let gpu = Gpu::new(&GpuOptions {
        timeout: Duration::from_millis(1000),
        ..GpuOptions::from_env()
    })
    .expect("a Vulkan device (run tools/setup.sh)");
    let kernel = gpu.kernel("spin", &[]).unwrap();
    let out = gpu
        .create_buffer(&BufferDesc::storage("spin out", 64))
        .unwrap();
    // Warm up the JIT with a short run so the timed run measures execution only.
    gpu.dispatch(
        &kernel,
        &[Binding::Buffer(0, &out)],
        &1u32.to_ne_bytes(),
        [1, 1, 1],
    )
    .unwrap();
    let start = Instant::now();
    // 65535 x 16 x 64 invocations of 60000 dependent steps (4e12): minutes on lavapipe and
    // seconds on a large GPU, far over the 1 s timeout.
    let e = gpu
        .dispatch(
            &kernel,
            &[Binding::Buffer(0, &out)],
            &60_000u32.to_ne_bytes(),
            [65_535, 16, 1],
        )
        .unwrap_err();
    assert!(matches!(e, GpuError::Timeout { .. }), "{e}");
    assert!(e.to_string().contains("spin"), "names what hung: {e}");
    assert!(
        start.elapsed() < Duration::from_secs(4),
        "returned promptly"
    );
    let again = gpu.fence_round_trip().unwrap_err();
    assert!(matches!(again, GpuError::Poisoned), "{again}");
    // Leak the device: dropping it would wait for the runaway dispatch; process exit ends it.
    std::mem::forget(gpu);
}
