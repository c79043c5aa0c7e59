//! GPU `procedural.comp` against the CPU reference, bit for bit.

mod common;

use texmap::compare::{compare, Field, Tolerance};
use texmap::gpu::ops::procedural::procedural;
use texmap::params::procedural::ProceduralParams;

#[test]
fn registry_cases_pass() {
    texmap::cases::assert_cases_pass(common::gpu(), "procedural/");
}

#[test]
fn a_changed_parameter_is_detected() {
    // The comparison must be able to fail: the GPU grid against a reference with one line moved.
    let gpu = common::gpu();
    let p = ProceduralParams::uv_grid(96, 48);
    let (texels, stats) = procedural(gpu, &p).unwrap();
    let mut q = p;
    q.cells_x += 1;
    let wrong = texmap::reference::procedural::procedural(&q);
    let c = compare(
        "gpu vs wrong reference",
        &Field::from_packed_rgba8(96, 48, &texels),
        &Field::from_packed_rgba8(96, 48, &wrong),
        &Tolerance::Exact,
    )
    .unwrap();
    assert!(!c.passed && c.over > 0, "{c}");
    // Timestamps are opt-in (GpuOptions::timestamps): reported exactly when asked for.
    assert_eq!(
        stats.gpu_ns.is_some(),
        gpu.timestamps(),
        "timestamps as asked"
    );
    common::assert_no_validation_errors(gpu);
}

#[test]
fn bad_parameters_are_refused_before_dispatch() {
    let gpu = common::gpu();
    let mut p = ProceduralParams::checkerboard(0, 4, 2);
    let e = procedural(gpu, &p).unwrap_err();
    assert!(e.to_string().contains("size 0x4"), "{e}");
    p = ProceduralParams::checkerboard(100_000, 4, 2);
    assert!(procedural(gpu, &p).is_err());
    common::assert_no_validation_errors(gpu);
}

/// A texture 16384 wide (the widest allowed) whose texels exceed one storage-buffer binding
/// (16384 x 2100 x 4 bytes > lavapipe's 128 MiB) runs in row runs that each fit one, bit for bit.
#[test]
fn largest_width_over_one_binding_is_split() {
    let gpu = common::gpu();
    let (w, h) = (texmap::params::procedural::MAX_PROCEDURAL_SIZE, 2100);
    assert!(w as u64 * h as u64 * 4 > gpu.info().max_storage_buffer_range as u64);
    for p in [
        ProceduralParams::checkerboard(w, h, 64),
        ProceduralParams::uv_grid(w, h),
    ] {
        let (texels, _) = procedural(gpu, &p).unwrap();
        common::assert_no_validation_errors(gpu);
        let want = texmap::reference::procedural::procedural(&p);
        assert_eq!(texels.len(), want.len());
        let wrong = texels.iter().zip(&want).filter(|(a, b)| a != b).count();
        assert_eq!(wrong, 0, "{wrong} texels differ");
    }
}
