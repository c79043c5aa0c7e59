//! CPU reference for 2D sampling: the shared reference sampler ([`super::sampler`]) applied to a
//! 2D texture at a list of points ([`sample_values`], [`sample_with_bounds`], one entry for
//! every image type) or over an output grid ([`grid_points`]).

pub use super::sampler::{sample_values, sample_with_bounds};
use crate::params::sample2d::Sample2dParams;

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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::sample2d::GridTransform;
    use crate::params::sampler::SamplerParams;
    use crate::params::sampler::{Convention, Filter, Origin, Wrap};
    use crate::texture::Format;
    use crate::texture::Texture2D;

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
