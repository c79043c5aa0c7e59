//! Conformance cases for 2D sampling: every filter x wrap mode x convention x origin x format x
//! weight precision, on sizes 1x1, 3x7, 31x55, 127x99 and 256x256, at coordinates on the
//! sub-texel grid, random ones in [-3, 4], points on and next to texel edges, and extreme
//! values (+-1e6, +-3e38, tiny, NaN, infinities). Each case holds the GLSL sampler against the
//! CPU reference's bounds and value and, where the driver has the mode, the driver's
//! `VkSampler` against the bounds for the device's own sub-texel precision.
//!
//! The matrix runs the GLSL sampler in its generic form (wrap, convention, origin and bits read
//! at run time: one pipeline per filter and format, which bounds JIT time); the
//! `sample2d/specialised/` cases run the same checks on fully specialised kernels (what the
//! command line and the benchmark use) for a slice of the matrix.

use anyhow::Result;

use super::sampler::{next_down, next_up, pad_rows, sized_matrix_case, EXTREMES};
use super::{Case, CaseResult};
use crate::compare::{Field, Tolerance};
use crate::gpu::ops::sample2d::{self as op, Backend, Coords};
use crate::gpu::Gpu;
use crate::pair::sample as pair;
use crate::params::sample2d::GridTransform;
use crate::params::sampler::{Convention, Filter, Origin, SamplerParams, Wrap};
use crate::reference::sample2d::grid_points;
use crate::reference::sampler::{f32_sum_error, F32_U};
use crate::texture::{Format, Rng, Texture2D};

/// The sizes of issue 3's matrix.
pub const SIZES: [(u32, u32); 5] = [(1, 1), (3, 7), (31, 55), (127, 99), (256, 256)];
/// The seeds of input `k` of a matrix case: `base + k * step + format` (`(base, step)`).
const SEEDS: (u64, u64) = (0x5A17, 101);
/// The formats of issue 3's matrix.
pub const FORMATS: [Format; 4] = [
    Format::Rgba8,
    Format::Rgba8Srgb,
    Format::R32f,
    Format::Rgba32f,
];

/// Coordinates for a texture of `size` texels: grid (sub-texel grid), random, edges, extremes.
pub fn coordinate_sets(
    size: (u32, u32),
    conv: Convention,
    seed: u64,
) -> Vec<(&'static str, Vec<[f32; 2]>)> {
    let mut rng = Rng::new(seed);
    let n = [size.0 as f64, size.1 as f64];
    let centre = if conv == Convention::Center { 0.5 } else { 0.0 };
    // Sub-texel grid: filter positions p = k / 256 over [-n/2, 3n/2], 16 per axis, each
    // nudged to a different fraction so all weights are visited.
    let axis = |a: usize, i: usize| -> f32 {
        let t = -0.5 + 2.0 * i as f64 / 15.0;
        let k = (t * n[a] * 256.0).round() + (i as f64 * 37.0) % 256.0;
        ((k / 256.0 + centre) / n[a]) as f32
    };
    let grid: Vec<[f32; 2]> = (0..16)
        .flat_map(|j| (0..16).map(move |i| (i, j)))
        .map(|(i, j)| [axis(0, i), axis(1, j)])
        .collect();
    let random: Vec<[f32; 2]> = (0..256)
        .map(|_| [rng.range(-3.0, 4.0) as f32, rng.range(-3.0, 4.0) as f32])
        .collect();
    // Texel edges: nearest switches at integers x = k, linear filters at p = k.
    let mut edges = Vec::new();
    for (a, &na) in n.iter().enumerate() {
        for _ in 0..16 {
            let k = (rng.range(-na, 2.0 * na)).floor();
            let half = if rng.unit() < 0.5 { 0.0 } else { centre };
            let u = ((k + half) / na) as f32;
            for e in [u, next_down(u), next_up(u)] {
                let other = rng.range(-0.5, 1.5) as f32;
                edges.push(if a == 0 { [e, other] } else { [other, e] });
            }
        }
    }
    let mut extreme = Vec::new();
    for &e in &EXTREMES {
        extreme.push([e, 0.37]);
        extreme.push([0.61, e]);
        extreme.push([e, e]);
    }
    vec![
        ("grid", grid),
        ("random", random),
        ("edges", edges),
        ("extreme", extreme),
    ]
}

/// All sets concatenated and padded (with the centre of the texture) to whole rows.
fn all_points(size: (u32, u32), conv: Convention, seed: u64) -> Vec<[f32; 2]> {
    let pts: Vec<[f32; 2]> = coordinate_sets(size, conv, seed)
        .into_iter()
        .flat_map(|(_, p)| p)
        .collect();
    pad_rows(pts, [0.5, 0.5])
}

fn short(f: Format) -> &'static str {
    f.name()
}

/// Every case of the 2D sampling registry.
pub fn cases() -> Vec<Case> {
    [
        full_matrix(),
        mixed_wraps(),
        custom_border(),
        specialised(),
        views(),
    ]
    .into_iter()
    .flatten()
    .collect()
}

/// The matrix case `sample2d/{group}{label}/{format}` of `p` on `backend`: every size, its
/// random texture and all coordinate sets, GLSL (generic or specialised) and driver.
fn case(group: &str, p: SamplerParams, format: Format, backend: Backend) -> Case {
    let name = format!("sample2d/{group}{}/{}", p.label(2), short(format));
    Case::new(name, move |gpu| {
        let random = |(w, h), format, seed| Texture2D::random(w, h, format, seed);
        sized_matrix_case(gpu, &p, format, backend, &SIZES, SEEDS, random, all_points)
    })
}

/// The full matrix, same wrap on both axes.
fn full_matrix() -> Vec<Case> {
    let mut cases = Vec::new();
    for filter in Filter::ALL {
        for wrap in Wrap::ALL {
            for conv in [Convention::Center, Convention::Corner] {
                for origin in [Origin::UpperLeft, Origin::LowerLeft] {
                    for format in FORMATS {
                        for bits in [0u32, 8] {
                            let p = SamplerParams::new(filter, [wrap; 3], conv, origin)
                                .with_subtexel_bits(bits)
                                .with_border([1.0, 1.0, 1.0, 1.0]);
                            cases.push(case("", p, format, Backend::GlslGeneric));
                        }
                    }
                }
            }
        }
    }
    cases
}

/// Mixed wraps per axis (bilinear, RGBA8 and R32F: both driver paths).
fn mixed_wraps() -> Vec<Case> {
    let mut cases = Vec::new();
    for wu in Wrap::ALL {
        for wv in Wrap::ALL {
            if wu == wv {
                continue;
            }
            for format in [Format::Rgba8, Format::R32f] {
                let p = SamplerParams::new(
                    Filter::Linear,
                    [wu, wv, wv],
                    Convention::Center,
                    Origin::UpperLeft,
                )
                .with_border([0.0, 0.0, 0.0, 1.0]);
                cases.push(case("", p, format, Backend::GlslGeneric));
            }
        }
    }
    cases
}

/// A custom border colour (the GLSL sampler has it, the driver needs an extension).
fn custom_border() -> Vec<Case> {
    let mut cases = Vec::new();
    for filter in [Filter::Nearest, Filter::Linear, Filter::Bicubic] {
        for format in FORMATS {
            let p = SamplerParams::new(
                filter,
                [Wrap::ClampToBorder; 3],
                Convention::Center,
                Origin::UpperLeft,
            )
            .with_border([0.25, 0.5, 0.75, 0.5]);
            cases.push(case("custom-border/", p, format, Backend::GlslGeneric));
        }
    }
    cases
}

/// Fully specialised kernels: the same matrix slice, GLSL specialised vs the CPU.
fn specialised() -> Vec<Case> {
    let mut cases = Vec::new();
    for filter in Filter::ALL {
        for wrap in Wrap::ALL {
            for (conv, origin, bits, format) in [
                (Convention::Center, Origin::UpperLeft, 0, Format::Rgba8),
                (Convention::Corner, Origin::LowerLeft, 8, Format::Rgba8),
                (Convention::Center, Origin::LowerLeft, 0, Format::Rgba32f),
            ] {
                let p = SamplerParams::new(filter, [wrap; 3], conv, origin)
                    .with_subtexel_bits(bits)
                    .with_border([1.0, 1.0, 1.0, 1.0]);
                cases.push(case("specialised/", p, format, Backend::Glsl));
            }
        }
    }
    cases
}

/// Views through the uv transform (grid mode): rotated (the GLSL sampler's grid blocks or
/// per-pixel path), and axis-aligned minified and magnified (its grid tiles), in both texel
/// conventions.
fn views() -> Vec<Case> {
    let views = [
        ("view", 2.5, 30.0, &[Convention::Center][..]),
        (
            "view-aligned",
            2.5,
            0.0,
            &[Convention::Center, Convention::Corner][..],
        ),
        (
            "view-magnified",
            0.6,
            0.0,
            &[Convention::Center, Convention::Corner][..],
        ),
    ];
    let mut cases = Vec::new();
    for (kind, scale, rotate_deg, conventions) in views {
        for filter in Filter::ALL {
            for wrap in [Wrap::Repeat, Wrap::MirroredRepeat, Wrap::ClampToBorder] {
                for origin in [Origin::UpperLeft, Origin::LowerLeft] {
                    for &conv in conventions {
                        let p = SamplerParams::new(filter, [wrap; 3], conv, origin)
                            .with_border([0.0, 0.0, 0.0, 1.0]);
                        let name = format!("sample2d/{kind}/{}", p.label(2));
                        let view = GridTransform {
                            scale,
                            offset: [0.1, -0.2],
                            rotate_deg,
                        };
                        cases.push(Case::new(name, move |gpu| view_case(gpu, &p, view)));
                    }
                }
            }
        }
    }
    cases
}

/// A rendered view (grid mode) of a 31x55 texture: GLSL vs CPU, and the driver where it can.
fn view_case(gpu: &Gpu, params: &SamplerParams, view: GridTransform) -> Result<CaseResult> {
    let mut r = CaseResult::new();
    let tex = Texture2D::procedural("uv-grid:31x55", Format::Rgba8)?;
    let (w, h) = (64u32, 48u32);
    let t = view.to_params(w, h, params.origin()? == Origin::LowerLeft);
    let gt = op::upload(gpu, &tex, true)?;
    let coords = Coords::Grid {
        width: w,
        height: h,
        transform: t,
    };
    r.note(format!(
        "GLSL grid path: {:?}",
        op::grid_path(params, [tex.width, tex.height], &coords)
    ));
    let (values, _) = op::sample(gpu, &gt, params, &coords, Backend::Glsl)?;
    let pts = grid_points(w, h, t);
    let samples = pair::glsl_samples(&tex, params, &pts)?;
    let to_field = |rows: Vec<[f64; 4]>| Field::new(w, h, 4, rows.into_iter().flatten().collect());
    let gpu_field = to_field(values.iter().map(|v| v.map(|c| c as f64)).collect());
    let ref_field = to_field(samples.iter().map(|s| s.value).collect());
    r.check(
        "GLSL view inside CPU bounds",
        gpu_field.clone(),
        ref_field.clone(),
        &Tolerance::Bounds {
            lo: to_field(samples.iter().map(|s| s.lo).collect()),
            hi: to_field(samples.iter().map(|s| s.hi).collect()),
            why: pair::GLSL_WHY.into(),
        },
    )?;
    let filter = params.filter()?;
    let err = |sign: f64| {
        to_field(
            samples
                .iter()
                .map(|s| s.value.map(|c| c + sign * s.sum_error(filter, 2)))
                .collect(),
        )
    };
    r.check(
        "GLSL view = CPU value",
        gpu_field,
        ref_field,
        &Tolerance::Bounds {
            lo: err(-1.0),
            hi: err(1.0),
            why: format!(
                "both sample the same f32 grid coordinates with the same f32 positions and \
                 weights; texels and the sum in f32: {:.1} ulps of each sample's largest tap",
                f32_sum_error(filter, 2) / F32_U
            ),
        },
    )?;
    match op::driver_unsupported(params, gpu.info()) {
        Some(why) => r.note(why.to_string()),
        None => {
            let (dv, _) = op::sample(gpu, &gt, params, &coords, Backend::Driver)?;
            let bound = pair::DriverBound::new(gpu.info(), params, Format::Rgba8, 2);
            let ds = bound.samples(&tex, params, &pts)?;
            r.note(bound.path(params, Format::Rgba8, 2));
            r.check(
                "driver view inside CPU bounds",
                to_field(dv.iter().map(|v| v.map(|c| c as f64)).collect()),
                to_field(ds.iter().map(|s| s.value).collect()),
                &Tolerance::Bounds {
                    lo: to_field(ds.iter().map(|s| s.lo).collect()),
                    hi: to_field(ds.iter().map(|s| s.hi).collect()),
                    why: bound.why,
                },
            )?;
        }
    }
    Ok(r)
}
