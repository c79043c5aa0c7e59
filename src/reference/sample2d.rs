//! CPU reference for 2D sampling: the shared reference sampler ([`super::sampler`]) applied to a
//! [`Texture2D`] at a list of points or over an output grid.

use anyhow::Result;

use super::sampler::{Precision, Reference, Sample};
use crate::params::sample2d::Sample2dParams;
use crate::params::sampler::SamplerParams;
use crate::texture::Texture2D;

/// The grid's sample coordinates, computed exactly as the shader does (f32, in order).
pub fn grid_points(width: u32, height: u32, transform: [[f32; 2]; 3]) -> Vec<[f32; 2]> {
    let p = Sample2dParams {
        grid_width: width,
        grid_origin: transform[0],
        grid_dx: transform[1],
        grid_dy: transform[2],
        ..bytemuck::Zeroable::zeroed()
    };
    (0..width * height).map(|i| p.grid_uv(i)).collect()
}

/// Reference values at `points`.
pub fn sample_values(
    tex: &Texture2D,
    params: &SamplerParams,
    points: &[[f32; 2]],
) -> Result<Vec<[f64; 4]>> {
    let r = Reference::new(tex, 2, params)?;
    Ok(points.iter().map(|p| r.value([p[0], p[1], 0.0])).collect())
}

/// Reference values and their bounds under `prec` at `points`; an error where a bound is not
/// finite ([`Reference::checked_sample`]).
pub fn sample_with_bounds(
    tex: &Texture2D,
    params: &SamplerParams,
    points: &[[f32; 2]],
    prec: &Precision,
) -> Result<Vec<Sample>> {
    let r = Reference::new(tex, 2, params)?;
    points
        .iter()
        .map(|p| r.checked_sample([p[0], p[1], 0.0], prec))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::sample2d::GridTransform;
    use crate::params::sampler::{Convention, Filter, Origin, Wrap};
    use crate::texture::Format;

    #[test]
    fn identity_grid_of_texture_size_reproduces_the_texture() {
        let tex = Texture2D::random(5, 3, Format::Rgba8, 11).unwrap();
        for origin in [Origin::UpperLeft, Origin::LowerLeft] {
            let p = SamplerParams::new(
                Filter::Nearest,
                [Wrap::Repeat; 3],
                Convention::Center,
                origin,
            );
            let t = GridTransform::default().to_params(5, 3, origin == Origin::LowerLeft);
            let pts = grid_points(5, 3, t);
            let v = sample_values(&tex, &p, &pts).unwrap();
            for (i, s) in v.iter().enumerate() {
                assert_eq!(*s, tex.texel(i as u32 % 5, i as u32 / 5), "{origin} {i}");
            }
            // Bilinear at texel centres is the texel too, up to the f32 rounding of the grid's
            // coordinates (a few 1e-7 texels, times a texel difference of at most 1).
            let lin = SamplerParams { filter: 1, ..p };
            let v = sample_values(&tex, &lin, &pts).unwrap();
            for (i, s) in v.iter().enumerate() {
                let t = tex.texel(i as u32 % 5, i as u32 / 5);
                for c in 0..4 {
                    assert!((s[c] - t[c]).abs() < 1e-5, "{origin} {i}: {s:?} vs {t:?}");
                }
            }
        }
    }
}
