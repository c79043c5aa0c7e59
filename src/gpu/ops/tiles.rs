//! Grid tiles (`GRID_TILES` in `shaders/common/sampler.glsl`), shared by the 2D and the volume
//! sampler: on an axis-aligned output grid, one invocation samples a tile of `TILE_X` x
//! `TILE_Y` outputs whose taps come from one footprint of `FOOT_X` x `FOOT_Y` texels, fetched
//! and wrapped once. Here the host proves, per axis, how many distinct first taps a tile's
//! samples can have, and so how large the footprint must be.

use crate::params::sampler::{Filter, POSITION_LIMIT};

/// Most distinct first taps per axis a tile may have (the shader selects among them).
pub const MAX_OFFSETS: u32 = 4;
/// Most footprint texels per axis (`FOOT_MAX` in the shader).
pub const MAX_FOOT: u32 = 8;

/// One axis of an output grid: sample `p` (0-based) reads coordinate
/// `s = origin + step * (p + 0.5)`, evaluated in f32 (the 2D grid adds `0 * (q + 0.5)` for the
/// other axis: an exact zero), on a texture axis of `texels` texels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GridAxis {
    /// Coordinate at output position 0.
    pub origin: f32,
    /// Coordinate step per output sample.
    pub step: f32,
    /// Output samples along the axis.
    pub count: u32,
    /// Texels along the texture's axis.
    pub texels: u32,
}

impl GridAxis {
    /// An upper bound on the number of distinct first taps (floor of the texel-space position,
    /// less 0.5 or not) among any `len` consecutive samples, or `None` where positions could
    /// be clamped or the coordinates are not finite.
    pub fn distinct_first_taps(&self, len: u32) -> Option<u32> {
        if self.count >= 1 << 22 || !self.origin.is_finite() || !self.step.is_finite() {
            return None;
        }
        let (o, st, n) = (self.origin as f64, self.step as f64, self.texels as f64);
        let mag = o.abs() + st.abs() * (self.count as f64 - 0.5);
        // Every position below POSITION_LIMIT: the shader's unwrapped first taps (32-bit
        // integers, period counts clamped far beyond) are exact, so the footprint's offsets
        // are differences of true first taps.
        if mag * n >= POSITION_LIMIT {
            return None;
        }
        let len = len.min(self.count).max(1);
        if len == 1 || st == 0.0 {
            return Some(1);
        }
        let reach = (len - 1) as f64 * st.abs() * n;
        let span = if self.exact(mag) {
            reach
        } else {
            // Each coordinate is off by at most two f32 roundings (2^-24 relative of mag),
            // which the texel scale n multiplies. The shader's first tap is then
            // K n + floor(p), K = floor(s) exact, p within four f32 roundings (f * n, the
            // flip n - r, r - 0.5, and alpha's p - i0, which moves the position alike) of
            // values at most n: 4 n 2^-24 per sample. Both ends of the run.
            let u = f32::EPSILON as f64 / 2.0;
            let err = 2.0 * mag * u;
            (reach + 2.0 * err * n + 2.0 * 4.0 * n * u) * (1.0 + 1e-9) + 1e-9
        };
        // Positions within `span` of each other have at most ceil(span) + 1 distinct floors.
        let d = span.ceil() + 1.0;
        (d <= u32::MAX as f64).then_some(d as u32)
    }

    /// Per sample k of a tile of `len` (at most 4) along this axis, how many footprint texels
    /// from the footprint's start its taps can reach (`foot` where nothing narrower is proven).
    /// The shader's first taps are monotone along an axis (every step of the position is a
    /// rounded monotone operation, and a period boundary never steps back): increasing where
    /// the step is positive and the axis not flipped, so the tile's lowest first tap is sample
    /// 0's and sample k's offset from it is at most `distinct_first_taps(k + 1) - 1`;
    /// decreasing the other way round, from the last sample.
    pub fn reach(&self, len: u32, foot: u32, taps: u32, flip: bool) -> [u32; 4] {
        let increasing = (self.step >= 0.0) != flip;
        let mut r = [foot; 4];
        for (k, r) in r.iter_mut().enumerate().take(len.min(4) as usize) {
            let run = if increasing {
                k as u32 + 1
            } else {
                len - k as u32
            };
            if let Some(d) = self.distinct_first_taps(run) {
                *r = (d - 1 + taps).min(foot);
            }
        }
        r
    }

    /// Whether every coordinate and every step of the shader's position is exact in f32: all
    /// values lie on the grid of q, half the step's lowest set bit (p + 0.5 is a multiple of
    /// 0.5), with q <= 0.5 (so the fraction s - floor(s), the offset 0.5 and the texel
    /// indices are on it too); coordinates below 2^24 q, and the position within its period
    /// (f * n, n - f * n, less 0.5: at most n in magnitude) too.
    fn exact(&self, mag: f64) -> bool {
        let bits = self.step.abs().to_bits();
        let e = ((bits >> 23) & 0xff) as i32;
        if e == 0 {
            return false;
        }
        let m = (bits & 0x7f_ffff) | 0x80_0000;
        let q = 2f64.powi(e - 150 + m.trailing_zeros() as i32 - 1);
        let (o, n) = (self.origin as f64, self.texels as f64);
        q <= 0.5 && (o / q).fract() == 0.0 && mag < 16_777_216.0 * q && n + 1.0 < 16_777_216.0 * q
    }
}

/// A tile shape and its footprint, as the shader's `TILE_X`, `TILE_Y`, `FOOT_X`, `FOOT_Y`
/// (the z footprint is the filter's taps: one slice per tile).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TilePlan {
    /// Samples per tile along x and y.
    pub tile: [u32; 2],
    /// Footprint texels along x and y.
    pub foot: [u32; 2],
    /// Per axis and tile sample, the footprint texels its taps can reach from the start
    /// ([`GridAxis::reach`]); all `foot` where not proven (the shader then sums them all).
    pub reach: [[u32; 4]; 2],
}

impl TilePlan {
    /// Tiles that only group samples, with no footprint (the driver oracle's: the same store
    /// path as the GLSL sampler's tiles).
    pub fn grouping(tile: [u32; 2]) -> Self {
        TilePlan {
            tile,
            foot: [0, 0],
            reach: [[0; 4]; 2],
        }
    }

    /// The shader defines: the tile shape, and the footprint where there is one.
    pub fn defines(&self) -> Vec<(&'static str, String)> {
        let mut d = vec![
            ("GRID_TILES", "1".into()),
            ("TILE_X", self.tile[0].to_string()),
            ("TILE_Y", self.tile[1].to_string()),
        ];
        if self.foot != [0, 0] {
            d.push(("FOOT_X", self.foot[0].to_string()));
            d.push(("FOOT_Y", self.foot[1].to_string()));
            for (a, name) in ["REACH_X", "REACH_Y"].into_iter().enumerate() {
                let r = &self.reach[a][..self.tile[a] as usize];
                if r.iter().any(|&r| r < self.foot[a]) {
                    let list: Vec<String> = r.iter().map(u32::to_string).collect();
                    d.push((name, list.join(",")));
                }
            }
        }
        d
    }
}

/// The largest tile (x from `x_lens`, y from `y_lens`, each tried in order) whose footprint
/// the arithmetic proves, for `filter` on axes `x`, `y` (and a finite `z` for volumes), or
/// `None`. Tiles are at least two samples wide: results are stored in pairs.
pub fn plan(
    filter: Filter,
    x: GridAxis,
    y: GridAxis,
    z: Option<GridAxis>,
    x_lens: &[u32],
    y_lens: &[u32],
) -> Option<TilePlan> {
    if let Some(z) = z {
        z.distinct_first_taps(1)?;
    }
    let taps = filter.taps() as u32;
    let fit = |axis: GridAxis, lens: &[u32]| {
        lens.iter().find_map(|&len| {
            let d = axis.distinct_first_taps(len)?;
            (d <= MAX_OFFSETS && d + taps - 1 <= MAX_FOOT).then_some((len, d + taps - 1))
        })
    };
    let (tx, fx) = fit(x, x_lens)?;
    let (ty, fy) = fit(y, y_lens)?;
    (tx >= 2 && tx % 2 == 0).then_some(TilePlan {
        tile: [tx, ty],
        foot: [fx, fy],
        reach: [[fx; 4], [fy; 4]],
    })
}

impl TilePlan {
    /// The plan with its reaches proven on axes `x`, `y` (`flip_y`: v flipped, the lower-left
    /// origin) for a `taps`-tap filter.
    pub fn with_reach(mut self, x: GridAxis, y: GridAxis, flip_y: bool, taps: u32) -> Self {
        self.reach = [
            x.reach(self.tile[0], self.foot[0], taps, false),
            y.reach(self.tile[1], self.foot[1], taps, flip_y),
        ];
        self
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn axis(origin: f32, step: f32, count: u32, texels: u32) -> GridAxis {
        GridAxis {
            origin,
            step,
            count,
            texels,
        }
    }

    #[test]
    fn magnified_2x_exact_grid_spans_two_texels_in_four_samples() {
        // Steps of half a texel, exactly: 4 samples span 1.5 texels, 3 distinct floors.
        let a = axis(0.0, 1.0 / 4096.0, 4096, 2048);
        assert_eq!(a.distinct_first_taps(4), Some(3));
        assert_eq!(a.distinct_first_taps(2), Some(2));
        assert_eq!(a.distinct_first_taps(1), Some(1));
        // One texel per sample: 4 samples, 4 floors.
        let b = axis(0.0, 1.0 / 64.0, 64, 64);
        assert_eq!(b.distinct_first_taps(4), Some(4));
    }

    #[test]
    fn inexact_steps_get_one_more() {
        // 1/3 is not exact: the span 3 * (1/3) * 3 = 3 (plus rounding) may reach 5 floors.
        let a = axis(0.1, 1.0 / 3.0, 100, 3);
        assert_eq!(a.distinct_first_taps(4), Some(5));
    }

    #[test]
    fn refuses_what_it_cannot_prove() {
        assert_eq!(axis(f32::NAN, 0.1, 8, 8).distinct_first_taps(2), None);
        assert_eq!(axis(0.0, f32::INFINITY, 8, 8).distinct_first_taps(2), None);
        assert_eq!(axis(1e30, 0.1, 8, 8).distinct_first_taps(2), None);
        // Minified 8x: too many offsets for a tile of 2.
        let p = plan(
            Filter::Linear,
            axis(0.0, 1.0 / 64.0, 64, 512),
            axis(0.0, 1.0 / 64.0, 64, 512),
            None,
            &[4, 2],
            &[4, 2, 1],
        );
        assert_eq!(p, None);
    }

    #[test]
    fn plans_the_largest_tile_that_fits() {
        let a = axis(0.0, 1.0 / 4096.0, 4096, 2048);
        let p = plan(Filter::Linear, a, a, None, &[4, 2], &[4, 2, 1]).unwrap();
        assert_eq!(p.tile, [4, 4]);
        assert_eq!(p.foot, [4, 4]);
        let p = plan(Filter::Bicubic, a, a, None, &[4, 2], &[4, 2, 1]).unwrap();
        assert_eq!(p.foot, [6, 6]);
        // 1:1 along y: 4 rows give 4 offsets, 4 + 1 taps.
        let b = axis(0.0, 1.0 / 2048.0, 2048, 2048);
        let p = plan(Filter::Linear, a, b, None, &[4, 2], &[4, 2, 1]).unwrap();
        assert_eq!(p.tile, [4, 4]);
        assert_eq!(p.foot, [4, 5]);
    }

    #[test]
    fn reach_follows_the_axis_direction() {
        // Magnified 2x, exact: sample k's offset from sample 0 is at most 0, 1, 1, 2.
        let a = axis(0.0, 1.0 / 64.0, 64, 32);
        assert_eq!(a.reach(4, 4, 2, false), [2, 3, 3, 4]);
        // Flipped (or a negative step): the lowest first tap is the last sample's.
        assert_eq!(a.reach(4, 4, 2, true), [4, 3, 3, 2]);
        let b = axis(1.0, -1.0 / 64.0, 64, 32);
        assert_eq!(b.reach(4, 4, 2, false), [4, 3, 3, 2]);
        // Samples past the tile keep the whole footprint.
        assert_eq!(a.reach(2, 3, 2, false), [2, 3, 3, 3]);
    }
}
