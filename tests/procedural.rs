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
    assert!(stats.gpu_ns.is_some(), "timestamps are reported");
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
