//! Parameters of 2D sampling (`shaders/sample2d.comp`, `shaders/sample2d_driver.comp`,
//! `src/reference/sample2d.rs`): the sampler, the texture's size and format, and either a
//! point count or an output grid with its uv transform.
//!
//! # The grid's coordinates
//!
//! Output pixel `(px, py)` (row 0 at the top) samples
//! `uv = (origin + dx * (px + 0.5)) + dy * (py + 0.5)`, evaluated in f32 in exactly that order
//! with no fused multiply-add (`precise` in GLSL), on both sides: the grid is an input, and both
//! sides must sample the same points. The host folds scale, offset, rotation and the origin
//! convention into `origin`, `dx`, `dy` ([`GridTransform::to_params`]).

use bytemuck::{Pod, Zeroable};

use super::sampler::SamplerParams;

/// Sample at the coordinates of a points buffer.
pub const MODE_POINTS: u32 = 0;
/// Sample over a grid of output pixels through the uv transform.
pub const MODE_GRID: u32 = 1;

/// 2D sampling parameters, 112 bytes of push constants.
///
/// GLSL mirror (`shaders/sample2d.comp`): `Sampler smp; uvec2 size; uint format, count;
/// uint mode, grid_width, grid_base, grid_rows; vec2 grid_origin, grid_dx, grid_dy; uint grid_pitch, pad1;`.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct Sample2dParams {
    /// The sampler description.
    pub sampler: SamplerParams,
    /// Texture width and height in texels.
    pub size: [u32; 2],
    /// Texel format code (`texture::Format as u32`).
    pub format: u32,
    /// Number of samples (points, or grid width times height).
    pub count: u32,
    /// `MODE_POINTS` or `MODE_GRID`.
    pub mode: u32,
    /// Grid width in pixels (grid mode).
    pub grid_width: u32,
    /// Grid mode: this dispatch's first output row (outputs larger than one storage buffer
    /// are split into several dispatches of whole rows).
    pub grid_base: u32,
    /// Grid mode: the number of rows in this dispatch (read by the grid-block and tile paths).
    pub grid_rows: u32,
    /// uv at output position (0, 0) (the top-left corner of pixel 0).
    pub grid_origin: [f32; 2],
    /// uv step per output pixel along x.
    pub grid_dx: [f32; 2],
    /// uv step per output pixel along y.
    pub grid_dy: [f32; 2],
    /// Grid tiles: results per output row in the results buffer (the width rounded up to
    /// whole tiles); 0 otherwise (rows are `grid_width` long).
    pub grid_pitch: u32,
    /// Padding, kept 0.
    pub pad1: u32,
}

const _: () = assert!(std::mem::size_of::<Sample2dParams>() == 112);

impl Sample2dParams {
    /// The uv coordinate of grid sample `index` of the whole grid (f32 arithmetic, as the
    /// shader does it).
    pub fn grid_uv(&self, index: u32) -> [f32; 2] {
        let w = self.grid_width.max(1);
        let fx = (index % w) as f32 + 0.5;
        let fy = (index / w) as f32 + 0.5;
        let mut uv = [0f32; 2];
        for (c, out) in uv.iter_mut().enumerate() {
            let a = self.grid_dx[c] * fx;
            let b = self.grid_origin[c] + a;
            let d = self.grid_dy[c] * fy;
            *out = b + d;
        }
        uv
    }
}

/// A view of the uv plane: `scale` (uv units across the output), `offset`, `rotate` (degrees,
/// counter-clockwise about the view centre), in the sampler's origin convention.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GridTransform {
    /// uv units spanned by the output (1: the unit square fills the image).
    pub scale: f64,
    /// uv at the view's centre minus (0.5, 0.5).
    pub offset: [f64; 2],
    /// Rotation in degrees.
    pub rotate_deg: f64,
}

impl Default for GridTransform {
    fn default() -> Self {
        Self {
            scale: 1.0,
            offset: [0.0, 0.0],
            rotate_deg: 0.0,
        }
    }
}

impl GridTransform {
    /// The affine map for a `width` x `height` output: `(origin, dx, dy)` in f32. With the
    /// lower-left origin the output's bottom row shows v near 0, so the image is upright in
    /// both conventions.
    pub fn to_params(&self, width: u32, height: u32, lower_left: bool) -> [[f32; 2]; 3] {
        let (s, c) = self.rotate_deg.to_radians().sin_cos();
        // Image-space unit step per pixel, then centre, scale, rotate, offset.
        let ex = [self.scale / width as f64, 0.0];
        let ey = [0.0, self.scale / height as f64];
        let rot = |v: [f64; 2]| [c * v[0] - s * v[1], s * v[0] + c * v[1]];
        let mut dx = rot(ex);
        let mut dy = rot(ey);
        // The view centre maps to (0.5, 0.5) + offset; origin is the image's top-left corner.
        let half = rot([-0.5 * self.scale, -0.5 * self.scale]);
        let mut origin = [
            0.5 + self.offset[0] + half[0],
            0.5 + self.offset[1] + half[1],
        ];
        if lower_left {
            // v_ll = 1 - v_ul: negate the v components and reflect the origin.
            origin[1] = 1.0 - origin[1];
            dx[1] = -dx[1];
            dy[1] = -dy[1];
        }
        let f = |v: [f64; 2]| [v[0] as f32, v[1] as f32];
        [f(origin), f(dx), f(dy)]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn identity_view_samples_pixel_centres() {
        let [o, dx, dy] = GridTransform::default().to_params(4, 2, false);
        let p = Sample2dParams {
            grid_width: 4,
            grid_origin: o,
            grid_dx: dx,
            grid_dy: dy,
            ..Zeroable::zeroed()
        };
        assert_eq!(p.grid_uv(0), [0.125, 0.25]);
        assert_eq!(p.grid_uv(7), [0.875, 0.75]);
        let [o, dx, dy] = GridTransform::default().to_params(4, 2, true);
        let q = Sample2dParams {
            grid_origin: o,
            grid_dx: dx,
            grid_dy: dy,
            ..p
        };
        // Lower-left: the top row shows v = 0.75.
        assert_eq!(q.grid_uv(0), [0.125, 0.75]);
    }
}
