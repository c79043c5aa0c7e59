//! CPU twin of the resolve pass's `VERTEX_COLOR` variant ([`crate::params::vertex_color`]):
//! the frame's sample times the pixel's interpolated vertex colour, then the Lambert factor of
//! its (possibly bump-perturbed) normal, in the shader's order, in f64. [`color_bound`] bounds
//! the GPU's f32 vertex colour around this one; the colour check
//! ([`crate::pair::raster::check_frame_colors`]) carries it through the product.

use anyhow::Result;

use super::raster::{self as cpu, Frame, Shading, F32_MIN_NORMAL};
use crate::params::bump::Bump;
use crate::params::raster::{RasterParams, RasterTri, INTERP_ULPS};
use crate::params::vertex_color::VertexColors;

const U: f64 = 1.0 / 16_777_216.0;

/// Record `r`'s colour at weights `wts` (`c0 + w1 (c1 - c0) + w2 (c2 - c0)`, the shader's form,
/// in f64).
pub fn color_at(colors: &VertexColors, r: usize, wts: [f64; 3]) -> [f64; 4] {
    let c = &colors.colors[3 * r..3 * r + 3];
    std::array::from_fn(|k| {
        let c0 = c[0][k] as f64;
        c0 + wts[1] * (c[1][k] as f64 - c0) + wts[2] * (c[2][k] as f64 - c0)
    })
}

/// The bound on `|gpu - reference|` of each channel of record `r`'s interpolated colour: with
/// `M` the largest `|c_j|` and `D` the largest `|c_j - c0|` of the channel, the GPU's
/// `c0 + b1 (c1 - c0) + b2 (c2 - c0)` has weights within 15u of theirs each
/// ([`INTERP_ULPS`]' perspective count), the differences and products one rounding each
/// (17u of `b_i |d_i|`, `b1 + b2 <= 1`), and two sums of partial results at most `M + D`
/// (2u): `17u D + 2u (M + D) <= INTERP_ULPS u (M + D)`, the slack covering second-order terms.
/// Plus what flushing subnormal products and sums to zero can cost (4 of `2^-126`).
pub fn color_bound(colors: &VertexColors, r: usize) -> [f64; 4] {
    let c = &colors.colors[3 * r..3 * r + 3];
    std::array::from_fn(|k| {
        let m = c.iter().fold(0.0f64, |a, v| a.max((v[k] as f64).abs()));
        let d = (1..3).fold(0.0f64, |a, j| {
            a.max((c[j][k] as f64 - c[0][k] as f64).abs())
        });
        INTERP_ULPS * U * (m + d) + 4.0 * F32_MIN_NORMAL
    })
}

/// [`cpu::resolve_with`] (or [`super::bump::resolve`] with `bump`) with `colors`: the frame
/// unlit, then per covered pixel its colour times the record's vertex colour ([`color_at`] at
/// the pixel's weights), times the Lambert factor of the frame's normal; then the wireframe.
pub fn resolve(
    tris: &[RasterTri],
    vis: &[u64],
    params: &RasterParams,
    shading: Shading,
    bump: Option<&Bump>,
    colors: &VertexColors,
) -> Result<Frame> {
    let unlit = cpu::unlit(params);
    let mut f = match bump {
        Some(b) => super::bump::resolve(tris, vis, &unlit, shading, b)?,
        None => cpu::resolve_with(tris, vis, &unlit, shading)?,
    };
    let per_record = (colors.colors.len(), "vertex colours");
    cpu::shade_covered(&mut f, tris, params, per_record, |f, i, r, wts| {
        let v = color_at(colors, r, wts);
        let l = cpu::lambert(params, f.normal[i]);
        let c = f.color[i];
        f.color[i] = [
            c[0] * v[0] * l,
            c[1] * v[1] * l,
            c[2] * v[2] * l,
            c[3] * v[3],
        ];
    })?;
    Ok(f)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Equal corners interpolate to exactly themselves (the white identity), with no bound
    /// beyond the flush term's.
    #[test]
    fn equal_corners_are_exact() {
        let colors = VertexColors {
            colors: vec![[1.0, 0.5, 0.25, 1.0]; 3].into(),
        };
        for w in [[0.2, 0.3, 0.5], [1.0 / 3.0, 1.0 / 3.0, 1.0 / 3.0]] {
            assert_eq!(color_at(&colors, 0, w), [1.0, 0.5, 0.25, 1.0]);
        }
        let b = color_bound(&colors, 0);
        assert!((b[0] - INTERP_ULPS * U - 4.0 * F32_MIN_NORMAL).abs() < 1e-20);
    }
}
