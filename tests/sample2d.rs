//! 2D sampling: the registry's conformance matrix (GLSL sampler vs CPU bounds and value, driver
//! `VkSampler` vs CPU bounds), and checks that the comparisons can fail, that failures leave
//! evidence, and that bad input is refused.

mod common;

use texmap::cases::{run_case, Case, CaseResult};
use texmap::compare::{compare, Field, Tolerance};
use texmap::gpu::ops::sample2d::{sample, upload, Backend, Coords};
use texmap::params::sampler::{Convention, Filter, Origin, SamplerParams, Wrap};
use texmap::reference::sample2d::sample_values;
use texmap::texture::{Format, Rng, Texture2D};

#[test]
fn registry_cases_pass() {
    texmap::cases::assert_cases_pass(common::gpu(), "sample2d/");
}

fn random_points(n: usize, seed: u64) -> Vec<[f32; 2]> {
    let mut rng = Rng::new(seed);
    (0..n)
        .map(|_| [rng.range(-3.0, 4.0) as f32, rng.range(-3.0, 4.0) as f32])
        .collect()
}

use common::field;

/// The bounds check rejects a result made with another wrap mode or texel convention.
#[test]
fn bounds_reject_a_wrong_mode() {
    let gpu = common::gpu();
    let tex = Texture2D::random(31, 55, Format::Rgba8, 1).unwrap();
    let pts = random_points(512, 2);
    let right = SamplerParams::new(
        Filter::Linear,
        [Wrap::Repeat; 3],
        Convention::Center,
        Origin::UpperLeft,
    );
    let variants = [
        SamplerParams {
            wrap: [Wrap::MirroredRepeat as u32; 4],
            ..right
        },
        SamplerParams {
            convention: Convention::Corner as u32,
            ..right
        },
        SamplerParams {
            origin: Origin::LowerLeft as u32,
            ..right
        },
    ];
    common::assert_wrong_modes_fail(gpu, &tex, &right, &variants, &pts);
    common::assert_no_validation_errors(gpu);
}

/// The exact check sees a one-sub-texel-step difference of the fixed-point weights.
#[test]
fn exact_check_sees_one_weight_step() {
    let gpu = common::gpu();
    let tex = Texture2D::random(16, 16, Format::Rgba8, 3).unwrap();
    let gt = upload(gpu, &tex, false).unwrap();
    let p = SamplerParams::new(
        Filter::Linear,
        [Wrap::Repeat; 3],
        Convention::Center,
        Origin::UpperLeft,
    )
    .with_subtexel_bits(8);
    // Shift every coordinate by one 1/256 texel step.
    let pts: Vec<[f32; 2]> = (0..256).map(|i| [(i as f32 + 0.5) / 256.0, 0.3]).collect();
    let shifted: Vec<[f32; 2]> = pts.iter().map(|p| [p[0] + 1.0 / 4096.0, p[1]]).collect();
    let (values, _) = sample(gpu, &gt, &p, &Coords::Points(&shifted), Backend::Glsl).unwrap();
    let want = sample_values(&tex, &p, &pts).unwrap();
    let c = compare(
        "shifted GLSL vs CPU, exact",
        &field(values.iter().map(|v| v.map(|c| c as f64))),
        &field(want.iter().map(|v| v.map(|c| c as f32 as f64))),
        &Tolerance::Exact,
    )
    .unwrap();
    assert!(!c.passed, "{c}");
    common::assert_no_validation_errors(gpu);
}

/// A failing case writes the GPU image, the reference, the mask and the heatmap.
#[test]
fn a_failing_case_leaves_evidence() {
    let gpu = common::gpu();
    let case = Case::new("sample2d-selftest/failing", |gpu| {
        let tex = Texture2D::random(8, 8, Format::R32f, 4)?;
        let gt = upload(gpu, &tex, false)?;
        let p = SamplerParams::default();
        let pts = random_points(64, 5);
        let (v, _) = sample(gpu, &gt, &p, &Coords::Points(&pts), Backend::Glsl)?;
        let mut r = CaseResult::new();
        let gpu_field = field(v.iter().map(|v| v.map(|c| c as f64 + 0.01)));
        let ref_field = field(sample_values(&tex, &p, &pts)?.into_iter());
        r.check(
            "offset result",
            gpu_field,
            ref_field,
            &Tolerance::Abs {
                eps: 1e-6,
                why: "test".into(),
            },
        )?;
        Ok(r)
    });
    let dir = std::env::temp_dir().join(format!("texmap-evidence-test-{}", std::process::id()));
    let report = run_case(gpu, &case, &dir);
    assert!(!report.passed);
    assert_eq!(report.evidence.len(), 1, "{}", report.text());
    for f in ["gpu.png", "reference.png", "mask.png", "heatmap.png"] {
        assert!(report.evidence[0].join(f).exists(), "{f} missing");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// NaN and infinite coordinates read transparent black on the GPU, as documented.
#[test]
fn non_finite_coordinates_are_transparent_black() {
    let gpu = common::gpu();
    let tex = Texture2D::procedural("checker:3x7", Format::Rgba8).unwrap();
    let gt = upload(gpu, &tex, false).unwrap();
    let pts = [
        [f32::NAN, 0.5],
        [0.5, f32::INFINITY],
        [f32::NEG_INFINITY, f32::NAN],
    ];
    for filter in Filter::ALL {
        for wrap in Wrap::ALL {
            let p = SamplerParams::new(filter, [wrap; 3], Convention::Center, Origin::UpperLeft)
                .with_border([1.0; 4]);
            let (v, _) = sample(gpu, &gt, &p, &Coords::Points(&pts), Backend::Glsl).unwrap();
            assert!(v.iter().all(|s| *s == [0.0; 4]), "{}: {v:?}", p.label(2));
        }
    }
    common::assert_no_validation_errors(gpu);
}

/// Sizes beyond the device, empty point lists and bad codes are errors, not panics.
#[test]
fn bad_input_is_refused() {
    let gpu = common::gpu();
    let limit = gpu.info().max_image_dimension_2d;
    let wide = Texture2D::new(
        limit + 1,
        1,
        Format::R32f,
        vec![0; (limit as usize + 1) * 4],
    );
    match wide {
        Ok(t) => {
            let e = upload(gpu, &t, false)
                .err()
                .expect("over-limit upload refused");
            assert!(format!("{e:#}").contains("exceeds the limit"), "{e:#}");
        }
        Err(e) => assert!(e.to_string().contains("exceeds"), "{e}"),
    }
    let tex = Texture2D::procedural("texel-grid", Format::Rgba8).unwrap();
    let gt = upload(gpu, &tex, false).unwrap();
    let p = SamplerParams::default();
    assert!(sample(gpu, &gt, &p, &Coords::Points(&[]), Backend::Glsl).is_err());
    let bad = SamplerParams { filter: 9, ..p };
    assert!(sample(
        gpu,
        &gt,
        &bad,
        &Coords::Points(&[[0.5, 0.5]]),
        Backend::Glsl
    )
    .is_err());
    let hermite = SamplerParams {
        filter: Filter::Hermite as u32,
        ..p
    };
    let e = sample(
        gpu,
        &gt,
        &hermite,
        &Coords::Points(&[[0.5, 0.5]]),
        Backend::Driver,
    )
    .expect_err("driver has no hermite");
    assert!(e.to_string().contains("no hermite"), "{e}");
    common::assert_no_validation_errors(gpu);
}

/// The shared-footprint paths return exactly what the per-pixel path does: grid tiles
/// (axis-aligned views: TILE_X x TILE_Y pixels sharing their taps and one footprint) and grid
/// blocks (rotated views: 2x2 pixels sharing a 3x3 footprint), on the benchmark's view and on
/// several others, stored as f32 and as packed RGBA8 (the tiles store pixel pairs).
#[test]
fn grid_tiles_and_blocks_match_per_pixel_bit_for_bit() {
    use texmap::gpu::ops::sample2d::{grid_path, prepare_with, GridPath, Output};
    use texmap::params::sample2d::GridTransform;
    let gpu = common::gpu();
    let linear = |wrap: Wrap| {
        SamplerParams::new(
            Filter::Linear,
            [wrap; 3],
            Convention::Center,
            Origin::UpperLeft,
        )
    };
    let view = |scale: f64, offset: [f64; 2], rotate_deg: f64| GridTransform {
        scale,
        offset,
        rotate_deg,
    };
    // (texture size, format, sampler, output size, view)
    let cases = [
        // The benchmark's configuration, at its quick size.
        (
            [1024, 1024],
            Format::Rgba8,
            linear(Wrap::Repeat),
            [2048, 2048],
            GridTransform::default(),
        ),
        (
            [61, 47],
            Format::Rgba8,
            linear(Wrap::ClampToEdge),
            [301, 257],
            view(1.7, [0.31, -0.2], 33.0),
        ),
        (
            [64, 64],
            Format::Rgba8,
            SamplerParams {
                subtexel_bits: 8,
                ..linear(Wrap::MirroredRepeat)
            },
            [255, 330],
            view(2.5, [-3.1, 7.25], -71.0),
        ),
        (
            [37, 80],
            Format::Rgba8Srgb,
            SamplerParams {
                border: [0.25, 0.5, 1.0, 0.75],
                ..linear(Wrap::ClampToBorder)
            },
            [129, 311],
            view(1.3, [0.4, 0.1], 12.0),
        ),
        (
            [50, 33],
            Format::R32f,
            SamplerParams {
                filter: Filter::Hermite as u32,
                convention: Convention::Corner as u32,
                origin: Origin::LowerLeft as u32,
                ..linear(Wrap::MirrorClampToEdge)
            },
            [117, 99],
            view(0.9, [0.05, 0.6], 145.0),
        ),
        (
            [40, 40],
            Format::Rgba32f,
            linear(Wrap::Repeat),
            [200, 163],
            view(-3.0, [1000.25, -250.5], 5.0),
        ),
        // Axis-aligned, lower-left origin (the per-axis taps path).
        (
            [45, 29],
            Format::Rgba8,
            SamplerParams {
                filter: Filter::Hermite as u32,
                subtexel_bits: 6,
                origin: Origin::LowerLeft as u32,
                border: [1.0, 0.0, 0.5, 1.0],
                ..linear(Wrap::ClampToBorder)
            },
            [133, 71],
            view(0.8, [0.1, -0.05], 0.0),
        ),
        // Axis-aligned bicubic, nearest and 1:1, odd widths (padded rows).
        (
            [33, 21],
            Format::Rgba8,
            SamplerParams {
                filter: Filter::Bicubic as u32,
                ..linear(Wrap::Repeat)
            },
            [97, 61],
            view(1.0, [0.37, -0.2], 0.0),
        ),
        (
            [16, 16],
            Format::Rgba8Srgb,
            SamplerParams {
                filter: Filter::Bicubic as u32,
                subtexel_bits: 8,
                ..linear(Wrap::MirroredRepeat)
            },
            [75, 50],
            view(-2.0, [0.5, 0.5], 0.0),
        ),
        (
            [23, 17],
            Format::Rgba8,
            SamplerParams {
                filter: Filter::Nearest as u32,
                ..linear(Wrap::MirrorClampToEdge)
            },
            [23, 17],
            GridTransform::default(),
        ),
        (
            [64, 32],
            Format::Rgba32f,
            linear(Wrap::ClampToEdge),
            [31, 31],
            view(1.0, [0.0, 0.0], 0.0),
        ),
    ];
    for (i, (size, format, params, out, t)) in cases.into_iter().enumerate() {
        let tex = Texture2D::random(size[0], size[1], format, 100 + i as u64).unwrap();
        let gt = upload(gpu, &tex, false).unwrap();
        let lower_left = params.origin == Origin::LowerLeft as u32;
        let coords = Coords::Grid {
            width: out[0],
            height: out[1],
            transform: t.to_params(out[0], out[1], lower_left),
        };
        let path = grid_path(&params, size, &coords);
        if t.rotate_deg == 0.0 {
            assert!(matches!(path, GridPath::Tiles(_)), "case {i}: {path:?}");
        } else {
            assert_eq!(path, GridPath::Blocks, "case {i}");
        }
        let outputs = [Output::F32, Output::Unorm8];
        for (backend, output) in [Backend::Glsl, Backend::GlslGeneric]
            .into_iter()
            .flat_map(|b| outputs.map(|o| (b, o)))
        {
            let run = |blocks| {
                let p = prepare_with(gpu, &gt, &params, &coords, backend, output, blocks).unwrap();
                p.run(gpu).unwrap();
                p.read(gpu).unwrap()
            };
            let (a, b) = (run(true), run(false));
            assert_eq!(a.len(), b.len());
            for (k, (x, y)) in a.iter().zip(&b).enumerate() {
                assert_eq!(
                    x.map(f32::to_bits),
                    y.map(f32::to_bits),
                    "case {i} {backend:?} {output:?} sample {k}: {x:?} vs {y:?}"
                );
            }
        }
    }
    // Strongly minified views keep the per-pixel path; rotated bicubic too.
    let coords = Coords::Grid {
        width: 100,
        height: 100,
        transform: view(9.0, [0.0, 0.0], 0.0).to_params(100, 100, false),
    };
    assert_eq!(
        grid_path(&linear(Wrap::Repeat), [64, 64], &coords),
        GridPath::PerSample
    );
    let coords = Coords::Grid {
        width: 256,
        height: 256,
        transform: view(1.0, [0.0, 0.0], 30.0).to_params(256, 256, false),
    };
    let bicubic = SamplerParams {
        filter: Filter::Bicubic as u32,
        ..linear(Wrap::Repeat)
    };
    assert_eq!(
        grid_path(&linear(Wrap::Repeat), [64, 64], &coords),
        GridPath::Blocks
    );
    assert_eq!(grid_path(&bicubic, [64, 64], &coords), GridPath::PerSample);
}

/// A grid too large for one storage-buffer binding is split over dispatches of whole tile
/// rows, its rows padded to whole tiles: the GLSL tiles and the driver's tile harness return
/// exactly what the per-pixel paths do, in order, every pixel once.
#[test]
fn tiles_split_over_dispatches_match_per_pixel() {
    use texmap::gpu::ops::sample2d::{grid_path, prepare_with, GridPath, Output};
    use texmap::params::sample2d::GridTransform;
    let gpu = common::gpu();
    let tex = Texture2D::random(300, 200, Format::Rgba8, 77).unwrap();
    let gt = upload(gpu, &tex, true).unwrap();
    let params = SamplerParams::new(
        Filter::Linear,
        [Wrap::Repeat; 3],
        Convention::Center,
        Origin::UpperLeft,
    );
    // 4099 x 1030 = 4.2 M results: more than one dispatch holds (4 M), a width of no whole
    // tiles.
    let (w, h) = (4099u32, 1030u32);
    let coords = Coords::Grid {
        width: w,
        height: h,
        transform: GridTransform::default().to_params(w, h, false),
    };
    assert!(matches!(
        grid_path(&params, [300, 200], &coords),
        GridPath::Tiles(_)
    ));
    for backend in [Backend::Glsl, Backend::Driver] {
        let run = |tiles| {
            let p =
                prepare_with(gpu, &gt, &params, &coords, backend, Output::Unorm8, tiles).unwrap();
            p.run(gpu).unwrap();
            p.read(gpu).unwrap()
        };
        let (a, b) = (run(true), run(false));
        assert_eq!(a.len(), (w * h) as usize);
        assert_eq!(b.len(), a.len());
        let first = a.iter().zip(&b).position(|(x, y)| x != y);
        assert_eq!(first, None, "{backend:?}: first difference");
    }
    common::assert_no_validation_errors(gpu);
}

#[test]
fn the_rgba8_driver_bound_counts_the_sub_texel_grid_once() {
    // 2x1 RGBA8: black, then white; bilinear, clamp-to-edge, texel centres. At u = 0.5 + 1/1024
    // the filter position is 0.5 + 1/512, half a step of the 8-bit sub-texel grid: the driver
    // may weight the white texel 128/256 or 129/256, then truncate each of its two lerp stages
    // by up to 1 LSB. So [128/256 - 2/255, 129/256 + 2/255], plus f32 slack.
    let tex = Texture2D::new(2, 1, Format::Rgba8, vec![0, 0, 0, 255, 255, 255, 255, 255]).unwrap();
    let p = SamplerParams::new(
        Filter::Linear,
        [Wrap::ClampToEdge; 3],
        Convention::Center,
        Origin::UpperLeft,
    );
    let (prec, _) = texmap::reference::tolerance::driver_precision(&p, Format::Rgba8, 8, 2);
    let r = texmap::reference::sampler::Reference::new(&tex, 2, &p).unwrap();
    let c = [0.5 + 1.0 / 1024.0, 0.5, 0.0];
    let s = r.checked_sample(c, &prec).unwrap();
    let lsb = 1.0 / 255.0;
    let (lo, hi) = (128.0 / 256.0 - 2.0 * lsb, 129.0 / 256.0 + 2.0 * lsb);
    let verdict = |v: f64| {
        let f = |x: f64| Field::new(1, 1, 4, vec![x, x, x, 1.0]);
        let tol = Tolerance::Bounds {
            lo: Field::new(1, 1, 4, s.lo.to_vec()),
            hi: Field::new(1, 1, 4, s.hi.to_vec()),
            why: "driver".into(),
        };
        compare("driver", &f(v), &f(s.value[0]), &tol)
            .unwrap()
            .passed
    };
    assert!(verdict(lo) && verdict(hi), "{s:?}");
    // One LSB beyond either end fails. Counting the grid twice (in the position and again in
    // the weight) put the upper bound at 0.5 + 3/512 + 1/256 + 2/255 = 0.5176: hi + 1 LSB
    // (0.5157) passed.
    assert!(!verdict(hi + lsb), "{s:?}");
    assert!(!verdict(lo - lsb), "{s:?}");
    assert!(s.hi[0] < 0.5176 - lsb, "{s:?}");
}

#[test]
fn large_coordinates_agree_with_the_reference_in_f32() {
    // Coordinates from 1e2 to past 2^24 (where an f32 has no fraction bits), in texture
    // units, on a texture whose size is not a power of two: the f32 positions (period count
    // and fraction split exactly) tap the reference's texels with its weights, bit for bit on
    // the integer path, and inside the bounds everywhere.
    let gpu = common::gpu();
    let mut rng = Rng::new(11);
    let mut pts = Vec::new();
    for mag in [1e2, 1e4, 1e5, 1e7, 16_777_216.0, 1e9, 1e20] {
        for _ in 0..32 {
            let sign = |r: &mut Rng| if r.unit() < 0.5 { -1.0 } else { 1.0 };
            let u = sign(&mut rng) * mag * (1.0 + rng.unit());
            let v = sign(&mut rng) * mag * (1.0 + rng.unit());
            pts.push([u as f32, v as f32]);
        }
    }
    for format in [Format::Rgba8, Format::Rgba32f] {
        let tex = Texture2D::random(61, 47, format, 5).unwrap();
        common::assert_glsl_matches_reference(gpu, &tex, &Filter::ALL, &pts);
    }
    common::assert_no_validation_errors(gpu);
}
