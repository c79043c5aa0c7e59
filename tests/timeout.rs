//! A dispatch that runs past the fence timeout is an error, not a hang; the device is then lost:
//! it refuses further work without touching anything the runaway dispatch may still use, and
//! every object dropped afterwards (buffer, kernel, the `Gpu` itself) is leaked, not destroyed.
//! Runs with the validation layer, which reports any destroy or reset of an object in use
//! (VUID-vkDestroyBuffer-buffer-00922, VUID-vkResetDescriptorPool-descriptorPool-00313,
//! VUID-vkDestroyPipeline-pipeline-00765). Its own test binary: the device it loses is not shared.

use std::time::{Duration, Instant};

use texmap::gpu::{Binding, BufferDesc, Gpu, GpuError, GpuOptions, LostCause};

#[test]
fn a_runaway_dispatch_times_out_and_nothing_it_uses_is_freed() {
    let gpu = Gpu::new(&GpuOptions {
        timeout: Duration::from_millis(1000),
        validation: true,
        ..GpuOptions::from_env()
    })
    .expect("a Vulkan device (run tools/setup.sh)");
    assert!(
        gpu.validation_enabled(),
        "this test needs VK_LAYER_KHRONOS_validation: run tools/setup.sh"
    );
    // Kept past the Gpu, so messages the layer emits while it is dropped are seen too.
    let sink = gpu.validation_sink();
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
    assert!(gpu.lost().is_none());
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
    assert!(
        matches!(gpu.lost(), Some(LostCause::Timeout { ref what, .. }) if what == "spin"),
        "{:?}",
        gpu.lost()
    );

    // A second dispatch of the same kernel is refused before its descriptor pool is reset (the
    // runaway dispatch still uses the set in it).
    let again = gpu
        .dispatch(
            &kernel,
            &[Binding::Buffer(0, &out)],
            &1u32.to_ne_bytes(),
            [1, 1, 1],
        )
        .unwrap_err();
    assert!(matches!(again, GpuError::Lost { .. }), "{again}");
    assert!(
        again.to_string().contains("spin") && again.to_string().contains("lost"),
        "names the lost submission: {again}"
    );
    let round_trip = gpu.fence_round_trip().unwrap_err();
    assert!(matches!(round_trip, GpuError::Lost { .. }), "{round_trip}");
    assert!(
        gpu.create_buffer(&BufferDesc::storage("after", 64))
            .is_err(),
        "no new objects on a lost device"
    );
    let before_drop = gpu.take_validation_errors();
    assert!(
        before_drop.is_empty(),
        "validation errors before drop:\n{}",
        before_drop.join("\n")
    );

    // Dropped normally: each drop must leak, not destroy, and must not wait for the runaway
    // dispatch (which would take minutes).
    let dropping = Instant::now();
    drop(out);
    drop(kernel);
    drop(gpu);
    assert!(
        dropping.elapsed() < Duration::from_secs(2),
        "drops did not wait for the runaway dispatch"
    );
    let during_drop = sink.take_errors();
    assert!(
        during_drop.is_empty(),
        "validation errors while dropping:\n{}",
        during_drop.join("\n")
    );
}
