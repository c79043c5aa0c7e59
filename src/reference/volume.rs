//! CPU reference for volume sampling: the shared reference sampler ([`super::sampler`]) applied
//! to a volume at a list of (u, v, w) points ([`sample_values`], [`sample_with_bounds`], one entry for
//! every image type).

pub use super::sampler::{sample_values, sample_with_bounds};

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::sampler::SamplerParams;
    use crate::params::sampler::{Convention, Filter, Origin, Wrap};
    use crate::params::volume::VolumeGrid;
    use crate::texture::Format;
    use crate::texture::Volume;

    #[test]
    fn trilinear_at_voxel_centres_is_the_voxel_and_halfway_is_the_mean() {
        let vol = Volume::random([3, 4, 5], Format::R32f, 2).unwrap();
        let p = SamplerParams::new(
            Filter::Linear,
            [Wrap::ClampToEdge; 3],
            Convention::Center,
            Origin::UpperLeft,
        );
        let pts = VolumeGrid::unit([3, 4, 5]).points();
        let v = sample_values(&vol, &p, &pts).unwrap();
        for (i, s) in v.iter().enumerate() {
            let (x, y, z) = (i as u32 % 3, (i as u32 / 3) % 4, i as u32 / 12);
            assert!((s[0] - vol.texel(x, y, z)[0]).abs() < 1e-6, "{i}");
        }
        // Halfway between voxels (0,0,0) and (1,1,1): the mean of the 8 corners.
        let mid = [1.0 / 3.0, 1.0 / 4.0, 1.0 / 5.0].map(|c: f64| c as f32);
        let got = sample_values(&vol, &p, &[mid]).unwrap()[0][0];
        let mut mean = 0.0;
        for z in 0..2 {
            for y in 0..2 {
                for x in 0..2 {
                    mean += vol.texel(x, y, z)[0] / 8.0;
                }
            }
        }
        assert!((got - mean).abs() < 1e-6, "{got} vs {mean}");
    }

    #[test]
    fn bicubic_is_refused_in_3d() {
        let vol = Volume::random([2, 2, 2], Format::R8, 2).unwrap();
        let p = SamplerParams::new(
            Filter::Bicubic,
            [Wrap::Repeat; 3],
            Convention::Center,
            Origin::UpperLeft,
        );
        assert!(sample_values(&vol, &p, &[[0.5; 3]]).is_err());
    }
}
