//! Volume sampling: the registry's conformance matrix (GLSL sampler vs CPU bounds and value,
//! driver 3D `VkSampler` vs CPU bounds), and checks that the comparison can fail and bad input
//! is refused.

mod common;

use texmap::compare::{compare, Field, Tolerance};
use texmap::gpu::ops::volume::{sample, upload, Backend, Coords};
use texmap::params::sampler::{Convention, Filter, Origin, SamplerParams, Wrap};
use texmap::reference::sampler::Precision;
use texmap::reference::volume::sample_with_bounds;
use texmap::texture::{Format, Rng, Volume};

#[test]
fn registry_cases_pass() {
    texmap::cases::assert_cases_pass(common::gpu(), "volume/");
}

fn field(rows: impl Iterator<Item = [f64; 4]>) -> Field {
    let data: Vec<f64> = rows.flatten().collect();
    let n = data.len() as u32 / 4;
    Field::new(n, 1, 4, data)
}

/// The bounds reject a result sampled with another wrap on one axis or the corner convention.
#[test]
fn bounds_reject_a_wrong_mode() {
    let gpu = common::gpu();
    let vol = Volume::random([7, 5, 6], Format::Rgba8, 8).unwrap();
    let gv = upload(gpu, &vol).unwrap();
    let mut rng = Rng::new(3);
    let pts: Vec<[f32; 3]> = (0..512)
        .map(|_| [0, 1, 2].map(|_| rng.range(-2.0, 3.0) as f32))
        .collect();
    let right = SamplerParams::new(
        Filter::Linear,
        [Wrap::Repeat; 3],
        Convention::Center,
        Origin::UpperLeft,
    );
    let mut wrong_w = right;
    wrong_w.wrap[2] = Wrap::ClampToEdge as u32;
    let wrong_conv = SamplerParams {
        convention: Convention::Corner as u32,
        ..right
    };
    for wrong in [wrong_w, wrong_conv] {
        let (v, _) = sample(gpu, &gv, &wrong, &Coords::Points(&pts), Backend::Glsl).unwrap();
        let s = sample_with_bounds(&vol, &right, &pts, &Precision::f32_sampler(&right, 3)).unwrap();
        let c = compare(
            "wrong mode vs right bounds",
            &field(v.iter().map(|v| v.map(|c| c as f64))),
            &field(s.iter().map(|s| s.value)),
            &Tolerance::Bounds {
                lo: field(s.iter().map(|s| s.lo)),
                hi: field(s.iter().map(|s| s.hi)),
                why: "test".into(),
            },
        )
        .unwrap();
        assert!(
            !c.passed && c.over > 100,
            "{} undetected: {c}",
            wrong.label(3)
        );
    }
    common::assert_no_validation_errors(gpu);
}

/// Over-limit and mismatched volumes, bicubic in 3D and empty point lists are errors.
#[test]
fn bad_input_is_refused() {
    let gpu = common::gpu();
    let limit = gpu.info().max_image_dimension_3d;
    let big = Volume::new([limit + 1, 1, 1], Format::R8, vec![0; limit as usize + 1]);
    match big {
        Ok(v) => {
            let e = upload(gpu, &v).err().expect("over-limit volume refused");
            assert!(format!("{e:#}").contains("exceeds the limit"), "{e:#}");
        }
        Err(e) => assert!(e.to_string().contains("exceeds"), "{e}"),
    }
    assert!(Volume::new([2, 2, 2], Format::R8, vec![0; 7]).is_err());
    let vol = Volume::procedural("sphere", [4, 4, 4], Format::R8).unwrap();
    let gv = upload(gpu, &vol).unwrap();
    let cubic = SamplerParams {
        filter: Filter::Bicubic as u32,
        ..SamplerParams::default()
    };
    assert!(sample(
        gpu,
        &gv,
        &cubic,
        &Coords::Points(&[[0.5; 3]]),
        Backend::Glsl
    )
    .is_err());
    let p = SamplerParams::default();
    assert!(sample(gpu, &gv, &p, &Coords::Points(&[]), Backend::Glsl).is_err());
    // NaN and infinity: the documented transparent black.
    let (v, _) = sample(
        gpu,
        &gv,
        &p,
        &Coords::Points(&[[f32::NAN, 0.5, 0.5], [0.5, 0.5, f32::INFINITY]]),
        Backend::Glsl,
    )
    .unwrap();
    assert_eq!(v, vec![[0.0; 4]; 2]);
    common::assert_no_validation_errors(gpu);
}
