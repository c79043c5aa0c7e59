//! Volume sampling: the registry's conformance matrix (GLSL sampler vs CPU bounds and value,
//! driver 3D `VkSampler` vs CPU bounds), and checks that the comparison can fail and bad input
//! is refused.

mod common;

use texmap::compare::{compare, Tolerance};
use texmap::gpu::ops::volume::{sample, upload, Backend, Coords};
use texmap::params::sampler::{Convention, Filter, Origin, SamplerParams, Wrap};
use texmap::reference::sampler::Precision;
use texmap::reference::volume::sample_with_bounds;
use texmap::texture::{Format, Rng, Volume};

#[test]
fn registry_cases_pass() {
    texmap::cases::assert_cases_pass(common::gpu(), "volume/");
}

use common::field;

/// The bounds reject a result sampled with another wrap on one axis or the corner convention.
#[test]
fn bounds_reject_a_wrong_mode() {
    let gpu = common::gpu();
    let vol = Volume::random([7, 5, 6], Format::Rgba8, 8).unwrap();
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
    common::assert_wrong_modes_fail(gpu, &vol, &right, &[wrong_w, wrong_conv], &pts);
    common::assert_no_validation_errors(gpu);
}

/// Coordinates from 1e2 to past 2^24 on every axis: the GLSL sampler's f32 positions (period
/// count and fraction split exactly) agree with the reference bit for bit on the integer path
/// and lie inside the bounds everywhere.
#[test]
fn large_coordinates_agree_with_the_reference_in_f32() {
    let gpu = common::gpu();
    let mut rng = Rng::new(12);
    let mut pts = Vec::new();
    for mag in [1e2, 1e4, 1e5, 1e7, 16_777_216.0, 1e9, 1e20] {
        for _ in 0..32 {
            pts.push([0, 1, 2].map(|_| {
                let sign = if rng.unit() < 0.5 { -1.0 } else { 1.0 };
                (sign * mag * (1.0 + rng.unit())) as f32
            }));
        }
    }
    for format in [Format::Rgba8, Format::R32f] {
        let vol = Volume::random([13, 7, 11], format, 4).unwrap();
        common::assert_glsl_matches_reference(
            gpu,
            &vol,
            &[Filter::Nearest, Filter::Linear, Filter::Hermite],
            &pts,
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

/// The grid-tile path (TILE_X x TILE_Y voxels of a slice per invocation sharing their taps and
/// one footprint) returns exactly what the per-voxel path does, on the benchmark's grid and on
/// several others, for every filter.
#[test]
fn grid_tiles_match_per_voxel_bit_for_bit() {
    use texmap::gpu::ops::sample2d::Output;
    use texmap::gpu::ops::volume::{grid_tiles, prepare_with};
    use texmap::params::volume::VolumeGrid;
    let gpu = common::gpu();
    let linear = |wrap: Wrap| {
        SamplerParams::new(
            Filter::Linear,
            [wrap; 3],
            Convention::Center,
            Origin::UpperLeft,
        )
    };
    // (volume size, format, sampler, grid)
    let cases = [
        // The benchmark's configuration, at its quick size (z exactly one texel a slice).
        (
            [64, 64, 64],
            Format::Rgba8,
            linear(Wrap::Repeat),
            VolumeGrid::unit([128, 128, 64]),
        ),
        (
            [17, 23, 9],
            Format::Rgba8,
            linear(Wrap::ClampToEdge),
            VolumeGrid {
                size: [41, 37, 19],
                origin: [-0.13, 0.2, -1.7],
                step: [0.031, 0.027, 0.09],
            },
        ),
        (
            [12, 10, 14],
            Format::R8,
            SamplerParams {
                subtexel_bits: 8,
                ..linear(Wrap::MirroredRepeat)
            },
            VolumeGrid {
                size: [33, 30, 31],
                origin: [2.3, -5.1, 0.7],
                step: [0.05, 0.07, -0.06],
            },
        ),
        (
            [9, 11, 13],
            Format::Rgba32f,
            SamplerParams {
                border: [0.25, 0.5, 1.0, 0.75],
                ..linear(Wrap::ClampToBorder)
            },
            VolumeGrid {
                size: [30, 27, 35],
                origin: [-0.2, -0.1, -0.15],
                step: [0.05, 0.05, 0.04],
            },
        ),
        (
            [10, 12, 8],
            Format::R32f,
            SamplerParams {
                filter: Filter::Hermite as u32,
                convention: Convention::Corner as u32,
                origin: Origin::LowerLeft as u32,
                ..linear(Wrap::MirrorClampToEdge)
            },
            VolumeGrid {
                size: [25, 29, 21],
                origin: [-0.3, 0.1, -0.2],
                step: [0.06, 0.05, 0.07],
            },
        ),
        (
            [16, 16, 16],
            Format::Rgba8,
            SamplerParams {
                filter: Filter::Nearest as u32,
                ..linear(Wrap::Repeat)
            },
            VolumeGrid {
                size: [37, 21, 5],
                origin: [-1.3, 0.4, 0.1],
                step: [0.021, -0.033, 0.2],
            },
        ),
        // Unorm8 tiles of 4 x 4 sum densely (zero weights off each voxel's taps, each voxel
        // only its proven reach), here with the border read in every axis, inexact steps and
        // first taps decreasing along both axes (a negative x step, v flipped).
        (
            [11, 9, 7],
            Format::Rgba8,
            SamplerParams {
                filter: Filter::Hermite as u32,
                border: [0.25, 0.5, 1.0, 0.75],
                origin: Origin::LowerLeft as u32,
                ..linear(Wrap::ClampToBorder)
            },
            VolumeGrid {
                size: [30, 26, 9],
                origin: [1.15, -0.1, -0.2],
                step: [-0.043, 0.047, 0.17],
            },
        ),
        // Minified 2x: tiles of 2 x 2 with 3 + 1 footprint texels per axis.
        (
            [32, 32, 8],
            Format::Rgba8,
            linear(Wrap::MirroredRepeat),
            VolumeGrid::unit([16, 16, 4]),
        ),
    ];
    for (i, (size, format, params, grid)) in cases.into_iter().enumerate() {
        let vol = Volume::random(size, format, 200 + i as u64).unwrap();
        let gv = upload(gpu, &vol).unwrap();
        let coords = Coords::Grid(grid);
        assert!(grid_tiles(&params, size, &coords).is_some(), "case {i}");
        for backend in [Backend::Glsl, Backend::GlslGeneric] {
            let run = |blocks| {
                let p =
                    prepare_with(gpu, &gv, &params, &coords, backend, Output::F32, blocks).unwrap();
                p.run(gpu).unwrap();
                p.read(gpu).unwrap()
            };
            let (a, b) = (run(true), run(false));
            assert_eq!(a.len(), b.len());
            for (k, (x, y)) in a.iter().zip(&b).enumerate() {
                assert_eq!(
                    x.map(f32::to_bits),
                    y.map(f32::to_bits),
                    "case {i} {backend:?} sample {k}: {x:?} vs {y:?}"
                );
            }
        }
    }
    // Strongly minified grids keep the per-voxel path; 2x minified ones get small tiles.
    let coords = Coords::Grid(VolumeGrid::unit([16, 16, 16]));
    assert_eq!(
        grid_tiles(&linear(Wrap::Repeat), [128, 128, 16], &coords),
        None
    );
    let t = grid_tiles(&linear(Wrap::Repeat), [32, 32, 16], &coords).unwrap();
    assert_eq!((t.tile, t.foot), ([2, 2], [4, 4]));
    let t = grid_tiles(&linear(Wrap::Repeat), [8, 8, 16], &coords).unwrap();
    // Magnified 2x: 4 voxels span 1.5 texels, 3 first taps, 4 footprint texels per axis.
    assert_eq!((t.tile, t.foot), ([4, 4], [4, 4]));
}

/// A grid too large for one storage-buffer binding is split over dispatches of whole slices,
/// its rows padded to whole tiles: the GLSL tiles and the driver's tile harness return exactly
/// what the per-voxel paths do, in order, every voxel once.
#[test]
fn tiles_split_over_dispatches_match_per_voxel() {
    use texmap::gpu::ops::sample2d::Output;
    use texmap::gpu::ops::volume::{grid_tiles, prepare_with};
    use texmap::params::volume::VolumeGrid;
    let gpu = common::gpu();
    let vol = Volume::random([40, 30, 20], Format::Rgba8, 91).unwrap();
    let gv = upload(gpu, &vol).unwrap();
    let params = SamplerParams::new(
        Filter::Linear,
        [Wrap::MirroredRepeat; 3],
        Convention::Center,
        Origin::UpperLeft,
    );
    // 259 x 130 x 130 = 4.4 M results: more than one dispatch holds (4 M), a width of no
    // whole tiles.
    let grid = VolumeGrid::unit([259, 130, 130]);
    let coords = Coords::Grid(grid);
    assert!(grid_tiles(&params, [40, 30, 20], &coords).is_some());
    for backend in [Backend::Glsl, Backend::Driver] {
        let run = |tiles| {
            let p =
                prepare_with(gpu, &gv, &params, &coords, backend, Output::Unorm8, tiles).unwrap();
            p.run(gpu).unwrap();
            p.read(gpu).unwrap()
        };
        let (a, b) = (run(true), run(false));
        assert_eq!(a.len(), 259 * 130 * 130);
        assert_eq!(b.len(), a.len());
        let first = a.iter().zip(&b).position(|(x, y)| x != y);
        assert_eq!(first, None, "{backend:?}: first difference");
    }
    common::assert_no_validation_errors(gpu);
}

/// The largest slice a volume run takes (4096^2 samples of f32 RGBA: 256 MiB of results, past
/// lavapipe's 128 MiB maxStorageBufferRange) is split into dispatches that each fit one
/// binding: no validation error, and the values are the per-sample ones.
#[test]
fn largest_slice_fits_the_bindings() {
    use texmap::params::volume::VolumeGrid;
    let gpu = common::gpu();
    let vol = Volume::procedural("sphere", [16, 16, 16], Format::Rgba8).unwrap();
    let params = SamplerParams::new(
        Filter::Linear,
        [Wrap::Repeat; 3],
        Convention::Center,
        Origin::UpperLeft,
    );
    let gv = upload(gpu, &vol).unwrap();
    let n = 4096u32;
    let (grid, _) = VolumeGrid::slice(2, 3.5 / 16.0, n, n);
    let bytes = n as u64 * n as u64 * 16;
    assert!(bytes > gpu.info().max_storage_buffer_range as u64);
    let (values, _) = sample(gpu, &gv, &params, &Coords::Grid(grid), Backend::Glsl).unwrap();
    common::assert_no_validation_errors(gpu);
    assert_eq!(values.len(), (n * n) as usize);
    // Every 4099th sample (all rows and columns, every dispatch) within the CPU bounds.
    let idx: Vec<usize> = (0..values.len()).step_by(4099).collect();
    let pts: Vec<[f32; 3]> = idx
        .iter()
        .map(|&i| grid.uvw([(i % n as usize) as u32, (i / n as usize) as u32, 0]))
        .collect();
    let s = sample_with_bounds(&vol, &params, &pts, &Precision::f32_sampler(&params, 3)).unwrap();
    let got = field(idx.iter().map(|&i| values[i].map(|c| c as f64)));
    let c = compare(
        "4096^2 slice vs cpu (bounds)",
        &got,
        &field(s.iter().map(|s| s.value)),
        &Tolerance::Bounds {
            lo: field(s.iter().map(|s| s.lo)),
            hi: field(s.iter().map(|s| s.hi)),
            why: "f32 sampler".into(),
        },
    )
    .unwrap();
    assert!(c.passed, "{c}");
}
