//! Conformance cases for volume (3D) sampling: nearest, trilinear and Hermite x all five wrap
//! modes (the same on all axes, plus mixed triples) x centre and corner convention x formats
//! r8, rgba8, r32f, rgba32f x exact and 8-bit weights, on sizes 1x1x1, 3x7x5, 16x16x16 and
//! 63x63x63, at sub-texel-grid, random, edge and extreme coordinates. The GLSL sampler is held
//! against the CPU bounds and value, the driver's 3D `VkSampler` against the bounds for the
//! device's own sub-texel precision.

use super::sampler::{next_down, next_up, pad_rows, sized_matrix_case, EXTREMES};
use super::Case;
use crate::gpu::ops::volume::Backend;
use crate::params::sampler::{Convention, Filter, Origin, SamplerParams, Wrap};
use crate::texture::{Format, Rng, Volume};

/// The sizes of issue 4's volume matrix.
pub const SIZES: [[u32; 3]; 4] = [[1, 1, 1], [3, 7, 5], [16, 16, 16], [63, 63, 63]];
/// The seeds of input `k` of a matrix case: `base + k * step + format` (`(base, step)`).
const SEEDS: (u64, u64) = (0x7010, 31);
/// The volume formats.
pub const FORMATS: [Format; 4] = [Format::R8, Format::Rgba8, Format::R32f, Format::Rgba32f];

/// Coordinates for a volume of `size`: sub-texel grid, random in [-3, 4]^3, texel edges (on
/// and one ulp either side), extremes; padded to whole rows.
pub fn coordinates(size: [u32; 3], conv: Convention, seed: u64) -> Vec<[f32; 3]> {
    let mut rng = Rng::new(seed);
    let n = size.map(|s| s as f64);
    let centre = if conv == Convention::Center { 0.5 } else { 0.0 };
    let axis = |a: usize, i: usize, m: usize| -> f32 {
        let t = -0.5 + 2.0 * i as f64 / (m - 1) as f64;
        let k = (t * n[a] * 256.0).round() + (i as f64 * 37.0 + a as f64 * 11.0) % 256.0;
        ((k / 256.0 + centre) / n[a]) as f32
    };
    let mut pts = Vec::new();
    for k in 0..4 {
        for j in 0..8 {
            for i in 0..8 {
                pts.push([axis(0, i, 8), axis(1, j, 8), axis(2, k, 4)]);
            }
        }
    }
    for _ in 0..256 {
        pts.push([0, 1, 2].map(|_| rng.range(-3.0, 4.0) as f32));
    }
    for a in 0..3 {
        for _ in 0..12 {
            let k = rng.range(-n[a], 2.0 * n[a]).floor();
            let half = if rng.unit() < 0.5 { 0.0 } else { centre };
            let u = ((k + half) / n[a]) as f32;
            for e in [u, next_down(u), next_up(u)] {
                let mut p = [0, 1, 2].map(|_| rng.range(-0.5, 1.5) as f32);
                p[a] = e;
                pts.push(p);
            }
        }
    }
    // All but the negative tiny value (the volume matrix never had it; its cases stay as
    // they are).
    for &e in EXTREMES
        .iter()
        .filter(|e| e.to_bits() != (-1e-30f32).to_bits())
    {
        pts.push([e, 0.37, 0.52]);
        pts.push([0.61, e, 0.44]);
        pts.push([0.29, 0.73, e]);
        pts.push([e, e, e]);
    }
    pad_rows(pts, [0.5; 3])
}

/// The matrix case `volume/{group}{label}/{format}` of `p` on `backend`: every size, its
/// random volume and [`coordinates`].
fn case(group: &str, p: SamplerParams, format: Format, backend: Backend) -> Case {
    let name = format!("volume/{group}{}/{}", p.label(3), format.name());
    Case::new(name, move |gpu| {
        let random = |size, format, seed| Volume::random(size, format, seed);
        sized_matrix_case(gpu, &p, format, backend, &SIZES, SEEDS, random, coordinates)
    })
}

/// Every case of the volume registry.
pub fn cases() -> Vec<Case> {
    let mut cases = Vec::new();
    for filter in [Filter::Nearest, Filter::Linear, Filter::Hermite] {
        for wrap in Wrap::ALL {
            for conv in [Convention::Center, Convention::Corner] {
                for format in FORMATS {
                    for bits in [0u32, 8] {
                        let p = SamplerParams::new(filter, [wrap; 3], conv, Origin::UpperLeft)
                            .with_subtexel_bits(bits)
                            .with_border([1.0, 1.0, 1.0, 1.0]);
                        cases.push(case("", p, format, Backend::GlslGeneric));
                    }
                }
            }
        }
    }
    // Mixed wraps per axis, and the lower-left origin (v flipped).
    let mixed = [
        [Wrap::Repeat, Wrap::ClampToEdge, Wrap::MirroredRepeat],
        [Wrap::ClampToBorder, Wrap::Repeat, Wrap::ClampToEdge],
        [Wrap::MirrorClampToEdge, Wrap::ClampToBorder, Wrap::Repeat],
        [
            Wrap::MirroredRepeat,
            Wrap::MirrorClampToEdge,
            Wrap::ClampToBorder,
        ],
    ];
    for w in mixed {
        for format in [Format::Rgba8, Format::R32f] {
            let p = SamplerParams::new(Filter::Linear, w, Convention::Center, Origin::UpperLeft)
                .with_border([0.0, 0.0, 0.0, 1.0]);
            cases.push(case("", p, format, Backend::GlslGeneric));
        }
    }
    for filter in [Filter::Nearest, Filter::Linear, Filter::Hermite] {
        let p = SamplerParams::new(
            filter,
            [Wrap::Repeat; 3],
            Convention::Center,
            Origin::LowerLeft,
        );
        cases.push(case("", p, Format::Rgba8, Backend::GlslGeneric));
    }
    // Fully specialised kernels on a slice of the matrix.
    for filter in [Filter::Nearest, Filter::Linear, Filter::Hermite] {
        for wrap in Wrap::ALL {
            for (conv, bits, format) in [
                (Convention::Center, 0, Format::Rgba8),
                (Convention::Corner, 8, Format::R8),
            ] {
                let p = SamplerParams::new(filter, [wrap; 3], conv, Origin::UpperLeft)
                    .with_subtexel_bits(bits)
                    .with_border([1.0, 1.0, 1.0, 1.0]);
                cases.push(case("specialised/", p, format, Backend::Glsl));
            }
        }
    }
    cases
}
