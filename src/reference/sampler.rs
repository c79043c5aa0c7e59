//! The CPU reference sampler for 2D textures and volumes, written from the Vulkan spec
//! (chapter Textures) and the seed's formulas: texel-space position, wrap, weights, and for
//! every sample the interval `[lo, hi]` a correct implementation may return (the Khronos CTS
//! `tcuTexLookupVerifier` approach).
//!
//! The arithmetic the result is defined by is in [`crate::params::sampler`]: positions and
//! weights are the GLSL sampler's f32 steps, performed here as the same Rust f32 operations in
//! the same order (Rust never fuses a multiply-add), so both sides tap the same texels with the
//! same weights. Filter sums are f64; RGBA8 unorm texels with nearest or fixed-point weights are
//! summed as integers times dyadic weights (exact in f64) and divided by 255 once, so the value
//! is the exact rational result rounded once.
//!
//! The bounds start from the exact position `s * n` (f64) instead, widened by the
//! implementation's coordinate error, and take their f32 slack from the texels they read: one
//! huge or infinite texel widens only the samples that can reach it. A bound that is not
//! finite is an error of the harness ([`Reference::checked_sample`]), never a pass.

use anyhow::{ensure, Result};

use crate::params::sampler::{Convention, Filter, Origin, SamplerParams, Wrap, MAX_SUBTEXEL_BITS};
use crate::texture::{Format, ImageData, Texture2D, Volume};

/// Unit roundoff of f32 (half an ulp of 1).
pub const F32_U: f64 = 1.0 / 16_777_216.0;

/// Texel access for the reference sampler, the same for 2D textures (z = 0) and volumes.
/// Its dimensionality and format are [`ImageData`]'s.
pub trait TexelSource: ImageData {
    /// Size in texels (2D: depth 1).
    fn size(&self) -> [u32; 3];
    /// Texel as linear normalised RGBA (missing channels g = b = 0, a = 1).
    fn texel(&self, i: [u32; 3]) -> [f64; 4];
    /// Texel as 8-bit integers, for unorm8 formats.
    fn texel_unorm8(&self, i: [u32; 3]) -> Option<[u32; 4]>;
}

impl TexelSource for Texture2D {
    fn size(&self) -> [u32; 3] {
        [self.width, self.height, 1]
    }
    fn texel(&self, i: [u32; 3]) -> [f64; 4] {
        Texture2D::texel(self, i[0], i[1])
    }
    fn texel_unorm8(&self, i: [u32; 3]) -> Option<[u32; 4]> {
        Texture2D::texel_unorm8(self, i[0], i[1])
    }
}

impl TexelSource for Volume {
    fn size(&self) -> [u32; 3] {
        self.size
    }
    fn texel(&self, i: [u32; 3]) -> [f64; 4] {
        Volume::texel(self, i[0], i[1], i[2])
    }
    fn texel_unorm8(&self, i: [u32; 3]) -> Option<[u32; 4]> {
        Volume::texel_unorm8(self, i[0], i[1], i[2])
    }
}

/// A sample coordinate of either image type: `(u, v)` of a 2D image (w = 0) or `(u, v, w)`.
pub trait Coord: Copy {
    /// The coordinate as the reference samples it.
    fn uvw(self) -> [f32; 3];
}

impl Coord for [f32; 2] {
    fn uvw(self) -> [f32; 3] {
        [self[0], self[1], 0.0]
    }
}

impl Coord for [f32; 3] {
    fn uvw(self) -> [f32; 3] {
        self
    }
}

/// Reference values of `src` (its own dimensionality) sampled with `params` at `points`.
pub fn sample_values<T: TexelSource, C: Coord>(
    src: &T,
    params: &SamplerParams,
    points: &[C],
) -> Result<Vec<[f64; 4]>> {
    let r = Reference::new(src, src.dims(), params)?;
    Ok(points.iter().map(|p| r.value(p.uvw())).collect())
}

/// Reference values with the bounds of `prec` at `points`; a non-finite bound is an error.
pub fn sample_with_bounds<T: TexelSource, C: Coord>(
    src: &T,
    params: &SamplerParams,
    points: &[C],
    prec: &Precision,
) -> Result<Vec<Sample>> {
    let r = Reference::new(src, src.dims(), params)?;
    points
        .iter()
        .map(|p| r.checked_sample(p.uvw(), prec))
        .collect()
}

/// One sample: the reference value and the interval a correct implementation may return.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    /// The value of the arithmetic in [`crate::params::sampler`] (f32 positions and weights,
    /// the filter sum exact, rounded once to f64).
    pub value: [f64; 4],
    /// Lower bound per channel (`+inf` everywhere, an empty interval, when a bound was not
    /// finite: see [`Reference::checked_sample`]).
    pub lo: [f64; 4],
    /// Upper bound per channel (`-inf` everywhere when a bound was not finite).
    pub hi: [f64; 4],
    /// The largest magnitude among the texels the value's taps read (weight 0 included: the
    /// GPU reads them too): the scale of the f32 filtering error ([`f32_sum_error`]).
    pub tap_max_abs: f64,
}

impl Sample {
    /// The largest `|gpu - value|` an f32 evaluation of this sample's sum may have
    /// ([`f32_sum_error`] of the taps this sample reads).
    pub fn sum_error(&self, filter: Filter, dims: usize) -> f64 {
        f32_sum_error(filter, dims) * self.tap_max_abs
    }
}

/// What an implementation is allowed to get wrong, for [`Reference::bounds`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Precision {
    /// Error of the texel-space position in f32 ulps of `max(|x|, n)` (an f32 sampler computes
    /// `u * n - 0.5` in two roundings: 1 ulp each at most).
    pub coord_ulps: f64,
    /// The implementation's sub-texel precision: weights may be any neighbouring value on a
    /// `2^-bits` grid (0: exact weights).
    pub subtexel_bits: u32,
    /// Absolute slack on the result (result quantisation, decode error), normalised units.
    pub value_abs: f64,
    /// Slack relative to the largest magnitude among the texels the bounds read (arithmetic
    /// rounding).
    pub value_rel: f64,
}

impl Precision {
    /// The GLSL sampler ([`crate::params::sampler`]'s arithmetic), storing f32 results: its
    /// position error (at most 4 roundings of values up to `n`, 2 ulps of `max(|x|, n)`), its
    /// weights (N-bit: either neighbour on the grid; exact: f32-evaluated, see
    /// [`f32_weight_error`]) and its f32 filter sum ([`f32_sum_error`]).
    pub fn f32_sampler(params: &SamplerParams, dims: usize) -> Self {
        let filter = params.filter().unwrap_or(Filter::Linear);
        let weights = if params.subtexel_bits == 0 {
            // Per axis, its weights' error times the texel magnitude and the other axes'
            // weights (L1 norm each).
            dims as f64 * f32_weight_error(filter) * l1_norm(filter).powi(dims as i32 - 1)
        } else {
            // Fixed-point weights are exact dyadic numbers; their rounding is in the bounds.
            0.0
        };
        Self {
            coord_ulps: 2.0,
            subtexel_bits: params.subtexel_bits,
            value_abs: 0.0,
            value_rel: f32_sum_error(filter, dims) + weights * F32_U,
        }
    }
}

/// The weights' L1 norm per axis: 1 for non-negative weights, at most 5/4 for Catmull-Rom.
fn l1_norm(filter: Filter) -> f64 {
    if filter == Filter::Bicubic {
        1.25
    } else {
        1.0
    }
}

/// Relative error bound (times the largest texel magnitude) of a driver's f32 filtering with
/// weights and texels rounded to f32: a separable sum of m taps per axis costs (m + 2)
/// roundings per axis stage (texel or weight rounding, m products and sums), scaled by the
/// weights' L1 norm per axis. Three roundings are added: the final store, and a
/// unorm-to-float texel conversion that is not correctly rounded (lavapipe's is within 1.25
/// ulps: two roundings' worth). The bound the `VkSampler` oracle is held to.
pub fn f32_filter_error(filter: Filter, dims: usize) -> f64 {
    let m = filter.taps() as f64;
    let stages = dims as f64 * (m + 2.0) + 3.0;
    stages * F32_U * l1_norm(filter).powi(dims as i32)
}

/// Relative error bound (times the largest magnitude among the taps) of the GLSL sampler's f32
/// filter sum against the reference's, given the same f32 weights (the reference mirrors them)
/// and texels: each axis stage is a dot product of m terms whose inputs carry the previous
/// stages' errors, so (Higham's gamma_m per stage) at most `dims * m` roundings of the L1-scaled
/// magnitude; plus the unorm-to-float texel conversion, within 1.25 ulps (2.5 roundings) on
/// lavapipe, rounded up to 3. A fused multiply-add in place of a product and a sum only lowers
/// the count.
pub fn f32_sum_error(filter: Filter, dims: usize) -> f64 {
    let m = filter.taps() as f64;
    (dims as f64 * m + 3.0) * F32_U * l1_norm(filter).powi(dims as i32) * (1.0 + 1e-6)
}

/// Error bound of the GLSL sampler's f32 weights of one axis against the exact weights at the
/// same alpha: the sum over taps of `|w_f32 - w|`, in units of [`F32_U`] (each rounding of a
/// value `v` costs at most `u |v|`, and every intermediate is at most 2 in magnitude):
/// - nearest: 0 (weight 1);
/// - linear: `1 - alpha` is one rounding of a value at most 1: 1;
/// - hermite: `h = (a a)(3 - 2a)` takes 3 roundings, at most `3u h`; `1 - h` inherits it and
///   adds one of `1 - h`: `6 h + (1 - h) <= 7`;
/// - bicubic: `w0` 4 roundings (at most 3u: each error is damped by the later factors of
///   `a <= 1`), `w2` 5 (6.4u), `w3` 3 (0.9u), `w1 = 1 - w0 - w2 - w3` inherits their 10.3u
///   and adds 3 roundings of values up to 1.1 (3.3u): 24 in all.
///
/// `f32_weight_error_is_an_upper_bound` checks these against the exact weights.
pub fn f32_weight_error(filter: Filter) -> f64 {
    match filter {
        Filter::Nearest => 0.0,
        Filter::Linear => 1.0,
        Filter::Hermite => 7.0,
        Filter::Bicubic => 24.0,
    }
}

/// Wraps texel index `i` on an axis of `n` texels; `None` is the border.
pub fn wrap_index(i: i64, n: u32, wrap: Wrap) -> Option<u32> {
    let n = n as i64;
    let mirror = |k: i64| if k >= 0 { k } else { -(1 + k) };
    let r = match wrap {
        Wrap::Repeat => i.rem_euclid(n),
        Wrap::MirroredRepeat => (n - 1) - mirror(i.rem_euclid(2 * n) - n),
        Wrap::ClampToEdge => i.clamp(0, n - 1),
        Wrap::ClampToBorder => {
            if i < 0 || i >= n {
                return None;
            }
            i
        }
        Wrap::MirrorClampToEdge => mirror(i).clamp(0, n - 1),
    };
    Some(r as u32)
}

/// The exact texel-space position `s * n` of normalised coordinate `s` on an axis of `n`
/// texels, flipped for the lower-left origin (`(1 - s) * n`), in f64 (exact: 24 bits times at
/// most 15), for the bounds.
pub fn texel_position(s: f32, n: u32, flip: bool) -> f64 {
    let n = n as f64;
    if flip {
        n - s as f64 * n
    } else {
        s as f64 * n
    }
}

/// The GLSL sampler's position of normalised coordinate `s` on an axis of `n` texels, as its
/// f32 steps compute it: the period count `K` (an integral f32) and the position within the
/// period `r` in `[0, n]`; the texel-space position is `K n + r` (see
/// [`crate::params::sampler`]).
pub fn split_position(s: f32, n: u32, flip: bool) -> (f32, f32) {
    let nf = n as f32;
    let k = s.floor();
    // Exact: a float less its floor.
    let f = s - k;
    let r = f * nf;
    if flip {
        (-k, nf - r)
    } else {
        (k, r)
    }
}

/// What `wrap` reads of the period count `k` (integral), as a whole number of periods: repeat
/// nothing, mirrored repeat its parity (exact f32 steps at any magnitude), the clamps `k`
/// clamped to +-16 (every tap 16 or more periods out clamps, or reads the border, as there).
/// `wrap_index` of the index with `k` so reduced equals that of the exact index.
pub fn period_offset(k: f32, wrap: Wrap) -> i64 {
    match wrap {
        Wrap::Repeat => 0,
        Wrap::MirroredRepeat => {
            let half = (k * 0.5).floor();
            (k - 2.0 * half) as i64
        }
        _ => k.clamp(-16.0, 16.0) as i64,
    }
}

/// Catmull-Rom weights at fraction `a` for taps `i0 - 1 .. i0 + 2`, evaluated exactly (f64
/// here is exact to far below the bounds' scale), for the bounds.
pub fn catmull_rom(a: f64) -> [f64; 4] {
    let w0 = ((-0.5 * a + 1.0) * a - 0.5) * a;
    let w2 = ((-1.5 * a + 2.0) * a + 0.5) * a;
    let w3 = (0.5 * a - 0.5) * a * a;
    let w1 = 1.0 - w0 - w2 - w3;
    [w0, w1, w2, w3]
}

/// The GLSL sampler's Catmull-Rom weights: [`catmull_rom`]'s steps in f32, in its order.
pub fn catmull_rom_f32(a: f32) -> [f32; 4] {
    let w0 = ((-0.5 * a + 1.0) * a - 0.5) * a;
    let w2 = ((-1.5 * a + 2.0) * a + 0.5) * a;
    let w3 = (0.5 * a - 0.5) * a * a;
    let w1 = 1.0 - w0 - w2 - w3;
    [w0, w1, w2, w3]
}

/// The seed's Hermite weight `3a^2 - 2a^3`, evaluated exactly, for the bounds.
pub fn hermite(a: f64) -> f64 {
    a * a * (3.0 - 2.0 * a)
}

/// The GLSL sampler's Hermite weight: [`hermite`]'s steps in f32, in its order.
pub fn hermite_f32(a: f32) -> f32 {
    a * a * (3.0 - 2.0 * a)
}

/// Rounds weight `w` to `bits` fraction bits (half up), as an integer numerator: the GLSL
/// sampler's f32 steps (`w * 2^bits` is exact, and adding 0.5 never rounds across an integer).
fn fixed(w: f32, bits: u32) -> f64 {
    (w * (1u32 << bits) as f32 + 0.5).floor() as f64
}

/// The taps of one axis: wrapped indices and weights.
#[derive(Clone, Copy, Debug)]
struct Taps {
    idx: [Option<u32>; 4],
    w: [f64; 4],
    count: usize,
}

/// Catmull-Rom's four weight intervals for a fraction in `[a_lo, a_hi]`: the extremes at the
/// ends and the critical points inside, widened by the fixed-point rounding of `grid`.
fn bicubic_weights(a_lo: f64, a_hi: f64, grid: f64) -> ([f64; 4], [f64; 4]) {
    let mut pts = vec![a_lo, a_hi];
    for crit in [1.0 / 3.0, 2.0 / 3.0] {
        if crit > a_lo && crit < a_hi {
            pts.push(crit);
        }
    }
    let mut w_lo = [f64::INFINITY; 4];
    let mut w_hi = [f64::NEG_INFINITY; 4];
    for &a in &pts {
        let w = catmull_rom(a);
        for k in 0..4 {
            w_lo[k] = w_lo[k].min(w[k]);
            w_hi[k] = w_hi[k].max(w[k]);
        }
    }
    // Fixed-point: three weights rounded, the fourth takes their sum's error.
    for k in 0..4 {
        w_lo[k] -= 2.0 * grid;
        w_hi[k] += 2.0 * grid;
    }
    (w_lo, w_hi)
}

/// A candidate for the bounds on one axis: a first tap and the interval of its fraction.
#[derive(Clone, Copy, Debug)]
struct Candidate {
    idx: [Option<u32>; 4],
    count: usize,
    /// Per-tap weight intervals (2-tap filters use only tap 1's and derive tap 0 = 1 - w1).
    w_lo: [f64; 4],
    w_hi: [f64; 4],
}

/// Bounds bookkeeping for one axis.
enum AxisBounds {
    /// Few enough candidate positions to evaluate each.
    Resolved(Vec<Candidate>),
    /// The position is too uncertain: any texel in `support` may contribute.
    Unresolved(Vec<Option<u32>>),
}

/// The reference sampler for one texture and one sampler description.
pub struct Reference<'a, T: TexelSource> {
    src: &'a T,
    dims: usize,
    size: [u32; 3],
    filter: Filter,
    wraps: [Wrap; 3],
    flip_v: bool,
    corner: bool,
    bits: u32,
    /// Border colour as the format reads it (missing channels replaced, unorm8 quantised).
    border: [f64; 4],
    border_unorm8: Option<[u32; 4]>,
    /// Exact integer path: unorm8 texels with nearest or fixed-point weights.
    integer: bool,
    /// Per channel min and max over every texel (and the border if any axis can reach it).
    global: ([f64; 4], [f64; 4]),
    max_abs: f64,
}

impl<'a, T: TexelSource> Reference<'a, T> {
    /// Prepares sampling `src` (of `dims` axes, 2 or 3) with `params`.
    pub fn new(src: &'a T, dims: usize, params: &SamplerParams) -> Result<Self> {
        ensure!(
            dims == 2 || dims == 3,
            "sampler dims must be 2 or 3, not {dims}"
        );
        params.validate(dims)?;
        let size = src.size();
        ensure!(
            size.iter().all(|&n| n >= 1),
            "texture size {size:?} has a zero side"
        );
        let format = src.format();
        let filter = params.filter()?;
        let mut wraps = [Wrap::Repeat; 3];
        for (a, w) in wraps.iter_mut().enumerate().take(dims) {
            *w = params.wrap(a)?;
        }
        let b = params.border.map(|c| c as f64);
        let (border, border_unorm8) = match format {
            Format::Rgba8 => {
                let q = b.map(|c| (c.clamp(0.0, 1.0) * 255.0).round() as u32);
                (q.map(|t| t as f64 / 255.0), Some(q))
            }
            Format::R8 => {
                let t = (b[0].clamp(0.0, 1.0) * 255.0).round() as u32;
                ([t as f64 / 255.0, 0.0, 0.0, 1.0], Some([t, 0, 0, 255]))
            }
            Format::R32f => ([b[0], 0.0, 0.0, 1.0], None),
            Format::Rgba8Srgb | Format::Rgba32f => (b, None),
        };
        let integer = format.is_unorm8() && (filter == Filter::Nearest || params.subtexel_bits > 0);
        let mut lo = [f64::INFINITY; 4];
        let mut hi = [f64::NEG_INFINITY; 4];
        let mut max_abs: f64 = 0.0;
        let mut take = |t: [f64; 4]| {
            for c in 0..4 {
                lo[c] = lo[c].min(t[c]);
                hi[c] = hi[c].max(t[c]);
                max_abs = max_abs.max(t[c].abs());
            }
        };
        for z in 0..size[2] {
            for y in 0..size[1] {
                for x in 0..size[0] {
                    take(src.texel([x, y, z]));
                }
            }
        }
        if wraps[..dims].contains(&Wrap::ClampToBorder) {
            take(border);
        }
        Ok(Self {
            src,
            dims,
            size,
            filter,
            wraps,
            flip_v: params.origin()? == Origin::LowerLeft,
            corner: params.convention()? == Convention::Corner,
            bits: params.subtexel_bits.min(MAX_SUBTEXEL_BITS),
            border,
            border_unorm8,
            integer,
            global: (lo, hi),
            max_abs,
        })
    }

    /// Largest absolute value a tap can contribute (texels and, if reachable, the border).
    pub fn max_abs(&self) -> f64 {
        self.max_abs
    }

    /// Whether values come from the exact integer path (bit-exact comparisons apply).
    pub fn is_integer_path(&self) -> bool {
        self.integer
    }

    /// The exact texel-space position (the bounds' centre).
    fn position(&self, axis: usize, s: f32) -> f64 {
        texel_position(s, self.size[axis], axis == 1 && self.flip_v)
    }

    fn wrap(&self, axis: usize, i: i64) -> Option<u32> {
        wrap_index(i, self.size[axis], self.wraps[axis])
    }

    /// The taps of `axis` at normalised coordinate `s` (finite), as the GLSL sampler computes
    /// them: f32 position and weights step by step, fixed-point weights from those.
    fn taps(&self, axis: usize, s: f32) -> Taps {
        let mut t = Taps {
            idx: [None; 4],
            w: [0.0; 4],
            count: self.filter.taps(),
        };
        let n = self.size[axis];
        let (k, r) = split_position(s, n, axis == 1 && self.flip_v);
        let base = period_offset(k, self.wraps[axis]) * n as i64;
        if self.filter == Filter::Nearest {
            t.idx[0] = self.wrap(axis, base + r.floor() as i64);
            t.w[0] = 1.0;
            return t;
        }
        let p = if self.corner { r } else { r - 0.5 };
        let i0 = p.floor();
        let a = p - i0;
        let i0 = base + i0 as i64;
        let one = (1u32 << self.bits) as f64;
        match self.filter {
            Filter::Linear | Filter::Hermite => {
                let w1 = if self.filter == Filter::Hermite {
                    hermite_f32(a)
                } else {
                    a
                };
                let w = if self.bits > 0 {
                    let k1 = fixed(w1, self.bits);
                    [(one - k1) / one, k1 / one]
                } else {
                    [(1.0 - w1) as f64, w1 as f64]
                };
                t.idx[0] = self.wrap(axis, i0);
                t.idx[1] = self.wrap(axis, i0 + 1);
                t.w[..2].copy_from_slice(&w);
            }
            Filter::Bicubic => {
                let w = catmull_rom_f32(a);
                for k in 0..4 {
                    t.idx[k] = self.wrap(axis, i0 - 1 + k as i64);
                }
                t.w = if self.bits > 0 {
                    let k0 = fixed(w[0], self.bits);
                    let k2 = fixed(w[2], self.bits);
                    let k3 = fixed(w[3], self.bits);
                    [k0, one - k0 - k2 - k3, k2, k3].map(|k| k / one)
                } else {
                    w.map(|c| c as f64)
                };
            }
            Filter::Nearest => unreachable!(),
        }
        t
    }

    fn fetch(&self, i: [Option<u32>; 3]) -> [f64; 4] {
        match (i[0], i[1], i[2]) {
            (Some(x), Some(y), Some(z)) => self.src.texel([x, y, z]),
            _ => self.border,
        }
    }

    fn fetch_unorm8(&self, i: [Option<u32>; 3]) -> [f64; 4] {
        let t = match (i[0], i[1], i[2]) {
            (Some(x), Some(y), Some(z)) => self.src.texel_unorm8([x, y, z]),
            _ => self.border_unorm8,
        };
        t.unwrap_or([0; 4]).map(|c| c as f64)
    }

    fn axis_taps_3(&self, coord: [f32; 3]) -> [Taps; 3] {
        let single = Taps {
            idx: [Some(0), None, None, None],
            w: [1.0, 0.0, 0.0, 0.0],
            count: 1,
        };
        let mut t = [single; 3];
        for (a, ta) in t.iter_mut().enumerate().take(self.dims) {
            *ta = self.taps(a, coord[a]);
        }
        t
    }

    /// The reference value at normalised coordinate `coord` (2D uses x, y).
    pub fn value(&self, coord: [f32; 3]) -> [f64; 4] {
        self.value_and_scale(coord).0
    }

    /// The value, and the largest magnitude among the texels its taps read (weight 0 too).
    fn value_and_scale(&self, coord: [f32; 3]) -> ([f64; 4], f64) {
        if coord[..self.dims].iter().any(|c| !c.is_finite()) {
            return ([0.0; 4], 0.0);
        }
        let t = self.axis_taps_3(coord);
        let mut acc = [0.0f64; 4];
        let mut scale: f64 = 0.0;
        for kz in 0..t[2].count {
            for ky in 0..t[1].count {
                for kx in 0..t[0].count {
                    let i = [t[0].idx[kx], t[1].idx[ky], t[2].idx[kz]];
                    let texel = self.fetch(i);
                    scale = texel.iter().fold(scale, |m, c| m.max(c.abs()));
                    let w = t[0].w[kx] * t[1].w[ky] * t[2].w[kz];
                    if w == 0.0 {
                        continue;
                    }
                    let texel = if self.integer {
                        self.fetch_unorm8(i)
                    } else {
                        texel
                    };
                    for c in 0..4 {
                        acc[c] += w * texel[c];
                    }
                }
            }
        }
        if self.integer {
            // Dyadic weights times integers: `acc` is exact; one rounding here. acc / 255 lies
            // at least 2^-33 (relative) from any f32 rounding boundary and is never one (acc
            // <= 255 * 2^24), so rounding this f64 to f32 gives the exactly rounded f32 value,
            // what the GPU computes from integers (what the bit-exact checks compare).
            (acc.map(|v| v / 255.0), scale)
        } else {
            (acc, scale)
        }
    }

    /// The candidates of one axis for a position known to within `delta` texels, with weights
    /// on a `2^-bits` grid (0: exact).
    fn axis_bounds(&self, axis: usize, x: f64, delta: f64, bits: u32) -> AxisBounds {
        let n = self.size[axis];
        let grid = if bits > 0 {
            1.0 / (1u32 << bits) as f64
        } else {
            0.0
        };
        let (lo, hi) = self.position_interval(axis, x, delta, bits);
        let (f_lo, f_hi) = (lo.floor(), hi.floor());
        if f_hi - f_lo > 3.0 {
            return AxisBounds::Unresolved(self.axis_support(axis, n, f_lo, f_hi));
        }
        let mut cands = Vec::new();
        let mut i0 = f_lo;
        while i0 <= f_hi {
            let a_lo = (lo.max(i0) - i0).clamp(0.0, 1.0);
            let a_hi = (hi.min(i0 + 1.0) - i0).clamp(0.0, 1.0);
            cands.push(self.candidate(axis, i0 as i64, [a_lo, a_hi], bits, grid));
            i0 += 1.0;
        }
        AxisBounds::Resolved(cands)
    }

    /// The interval of axis `axis`'s texel-space position `x` known to within `delta` texels:
    /// the filter's half-texel shift, the sub-texel grid's rounding (`bits`) and, for the
    /// clamping wraps, the clamp to n + 8 texels.
    fn position_interval(&self, axis: usize, x: f64, delta: f64, bits: u32) -> (f64, f64) {
        let n = self.size[axis];
        let wrap = self.wraps[axis];
        let p = if self.filter != Filter::Nearest && !self.corner {
            x - 0.5
        } else {
            x
        };
        let (mut lo, mut hi) = (p - delta, p + delta);
        // The sub-texel grid counts once. Nearest and linear: the position itself is on the
        // grid, either neighbour of where the coordinate put it (rounding alpha to N bits, or
        // quantising the position before splitting it, as lavapipe's 8.8 fixed point does:
        // the same taps and weights), and linear's weight is then the position's fraction,
        // with no second rounding. Hermite and bicubic round the weights computed from an
        // unrounded alpha instead (below).
        if bits > 0 && matches!(self.filter, Filter::Nearest | Filter::Linear) {
            let g = (1u32 << bits) as f64;
            lo = (lo * g).floor() / g;
            hi = (hi * g).ceil() / g;
        }
        if !matches!(wrap, Wrap::Repeat | Wrap::MirroredRepeat) {
            // Beyond n + 8 texels from the texture every tap clamps (or borders) alike.
            let lim = n as f64 + 8.0;
            lo = lo.clamp(-lim, lim);
            hi = hi.clamp(-lim, lim);
        }
        (lo, hi)
    }

    /// Every texel of axis `axis` (`n` texels) that first taps from `f_lo` to `f_hi` can reach,
    /// when there are too many candidates to evaluate each.
    fn axis_support(&self, axis: usize, n: u32, f_lo: f64, f_hi: f64) -> Vec<Option<u32>> {
        let wrap = self.wraps[axis];
        let mut support: Vec<Option<u32>> = Vec::new();
        if f_hi - f_lo >= 2.0 * n as f64 + 4.0 {
            support.extend((0..n).map(Some));
            if wrap == Wrap::ClampToBorder {
                support.push(None);
            }
        } else {
            let first = f_lo as i64 - 1;
            for i in first..=f_hi as i64 + 2 {
                let w = self.wrap(axis, i);
                if !support.contains(&w) {
                    support.push(w);
                }
            }
        }
        support
    }

    /// The candidate of first tap `i` on axis `axis` whose fraction lies in `[a_lo, a_hi]`:
    /// its taps and their weight intervals on a `2^-bits` grid (`grid` = 2^-bits, 0: exact).
    fn candidate(
        &self,
        axis: usize,
        i: i64,
        [a_lo, a_hi]: [f64; 2],
        bits: u32,
        grid: f64,
    ) -> Candidate {
        let mut c = Candidate {
            idx: [None; 4],
            count: self.filter.taps(),
            w_lo: [1.0; 4],
            w_hi: [1.0; 4],
        };
        match self.filter {
            Filter::Nearest => c.idx[0] = self.wrap(axis, i),
            Filter::Linear => {
                c.idx[0] = self.wrap(axis, i);
                c.idx[1] = self.wrap(axis, i + 1);
                // On the grid already where there is one (position_interval).
                c.w_lo[1] = a_lo;
                c.w_hi[1] = a_hi;
            }
            Filter::Hermite => {
                c.idx[0] = self.wrap(axis, i);
                c.idx[1] = self.wrap(axis, i + 1);
                // The weight rounded to the grid: either neighbour.
                let (h_lo, h_hi) = (hermite(a_lo), hermite(a_hi));
                (c.w_lo[1], c.w_hi[1]) = if bits > 0 {
                    let g = (1u32 << bits) as f64;
                    ((h_lo * g).floor() / g, (h_hi * g).ceil() / g)
                } else {
                    (h_lo, h_hi)
                };
            }
            Filter::Bicubic => {
                for k in 0..4 {
                    c.idx[k] = self.wrap(axis, i - 1 + k as i64);
                }
                (c.w_lo, c.w_hi) = bicubic_weights(a_lo, a_hi, grid);
            }
        }
        c
    }

    /// The interval a correct implementation with `prec` may return at `coord`. Where a bound
    /// is not finite (a tap the sample can reach is huge or infinite), the interval is empty
    /// (`[+inf, -inf]`), which no value satisfies: such a sample cannot pass.
    pub fn bounds(&self, coord: [f32; 3], prec: &Precision) -> ([f64; 4], [f64; 4]) {
        self.finite_bounds(coord, prec)
            .unwrap_or(([f64::INFINITY; 4], [f64::NEG_INFINITY; 4]))
    }

    /// [`Self::bounds`], or an error naming the coordinate where a bound is not finite.
    pub fn finite_bounds(&self, coord: [f32; 3], prec: &Precision) -> Result<([f64; 4], [f64; 4])> {
        let (lo, hi) = self.raw_bounds(coord, prec);
        ensure!(
            lo.iter().chain(&hi).all(|b| b.is_finite()),
            "the bounds at {:?} are not finite ([{lo:?}, {hi:?}]): a texel the sample can reach \
             is infinite, NaN or too large for the f32 slack; no verdict is possible there",
            &coord[..self.dims]
        );
        Ok((lo, hi))
    }

    fn raw_bounds(&self, coord: [f32; 3], prec: &Precision) -> ([f64; 4], [f64; 4]) {
        if coord[..self.dims].iter().any(|c| !c.is_finite()) {
            return ([0.0; 4], [0.0; 4]);
        }
        let mut axes = Vec::with_capacity(self.dims);
        for (a, &s) in coord.iter().enumerate().take(self.dims) {
            let x = self.position(a, s);
            let n = self.size[a] as f64;
            // One f32 ulp of max(|x|, n) is at most 2^-23 of it.
            let delta = prec.coord_ulps * x.abs().max(n) * (2.0 * F32_U);
            axes.push(self.axis_bounds(a, x, delta, prec.subtexel_bits));
        }
        let (mut lo, mut hi, scale) = if axes
            .iter()
            .any(|ax| matches!(ax, AxisBounds::Unresolved(_)))
        {
            self.support_bounds(&axes)
        } else {
            self.candidate_bounds(&axes)
        };
        // The f32 slack scales with the texels these bounds read, not the whole texture's.
        let slack = prec.value_abs + prec.value_rel * scale;
        for c in 0..4 {
            lo[c] -= slack;
            hi[c] += slack;
        }
        (lo, hi)
    }

    /// The value and its bounds (an empty interval where a bound is not finite: see
    /// [`Self::bounds`]; [`Self::checked_sample`] reports it as an error instead).
    pub fn sample(&self, coord: [f32; 3], prec: &Precision) -> Sample {
        let (lo, hi) = self.bounds(coord, prec);
        let (value, tap_max_abs) = self.value_and_scale(coord);
        Sample {
            value,
            lo,
            hi,
            tap_max_abs,
        }
    }

    /// The value and its bounds, or an error where a bound (or the value's error scale) is not
    /// finite: a harness error, never a pass.
    pub fn checked_sample(&self, coord: [f32; 3], prec: &Precision) -> Result<Sample> {
        let (lo, hi) = self.finite_bounds(coord, prec)?;
        let (value, tap_max_abs) = self.value_and_scale(coord);
        ensure!(
            tap_max_abs.is_finite(),
            "a texel the sample at {:?} reads is not finite: no verdict is possible there",
            &coord[..self.dims]
        );
        Ok(Sample {
            value,
            lo,
            hi,
            tap_max_abs,
        })
    }

    /// Bounds from every texel the axes' supports can reach, and the largest magnitude among
    /// them.
    fn support_bounds(&self, axes: &[AxisBounds]) -> ([f64; 4], [f64; 4], f64) {
        let sets: Vec<Vec<Option<u32>>> = axes
            .iter()
            .map(|ax| match ax {
                AxisBounds::Unresolved(s) => s.clone(),
                AxisBounds::Resolved(cands) => {
                    let mut s: Vec<Option<u32>> = Vec::new();
                    for c in cands {
                        for &i in &c.idx[..c.count] {
                            if !s.contains(&i) {
                                s.push(i);
                            }
                        }
                    }
                    s
                }
            })
            .collect();
        let total: usize = sets.iter().map(Vec::len).product();
        let mut scale: f64 = 0.0;
        let (m, big_m) = if total > 4096 {
            // Too many to visit: every texel may contribute (the supports cover most of it).
            scale = self.max_abs;
            self.global
        } else {
            let mut lo = [f64::INFINITY; 4];
            let mut hi = [f64::NEG_INFINITY; 4];
            let zs = if self.dims == 3 {
                sets[2].clone()
            } else {
                vec![Some(0)]
            };
            for &z in &zs {
                for &y in &sets[1] {
                    for &x in &sets[0] {
                        let t = self.fetch([x, y, z]);
                        for c in 0..4 {
                            lo[c] = lo[c].min(t[c]);
                            hi[c] = hi[c].max(t[c]);
                            scale = scale.max(t[c].abs());
                        }
                    }
                }
            }
            (lo, hi)
        };
        if self.filter == Filter::Bicubic {
            // Catmull-Rom's negative lobes: at most 1/8 per axis, 0.28125 in 2D; 0.3 covers
            // fixed-point rounding of the weights.
            let mut lo = m;
            let mut hi = big_m;
            for c in 0..4 {
                let r = big_m[c] - m[c];
                lo[c] -= 0.3 * r;
                hi[c] += 0.3 * r;
            }
            (lo, hi, scale)
        } else {
            (m, big_m, scale)
        }
    }

    /// Bounds over every candidate combination, and the largest magnitude among their texels.
    fn candidate_bounds(&self, axes: &[AxisBounds]) -> ([f64; 4], [f64; 4], f64) {
        let cands: Vec<&Vec<Candidate>> = axes
            .iter()
            .map(|ax| match ax {
                AxisBounds::Resolved(c) => c,
                AxisBounds::Unresolved(_) => unreachable!(),
            })
            .collect();
        let mut lo = [f64::INFINITY; 4];
        let mut hi = [f64::NEG_INFINITY; 4];
        let mut scale: f64 = 0.0;
        let single = vec![Candidate {
            idx: [Some(0), None, None, None],
            count: 1,
            w_lo: [1.0; 4],
            w_hi: [1.0; 4],
        }];
        let zc: &Vec<Candidate> = if self.dims == 3 { cands[2] } else { &single };
        for cz in zc {
            for cy in cands[1] {
                for cx in cands[0] {
                    let (l, h) = if self.filter == Filter::Bicubic {
                        self.interval_sum(cx, cy)
                    } else {
                        self.corner_sum([cx, cy, cz])
                    };
                    for c in 0..4 {
                        lo[c] = lo[c].min(l[c]);
                        hi[c] = hi[c].max(h[c]);
                    }
                    for kz in 0..cz.count {
                        for ky in 0..cy.count {
                            for kx in 0..cx.count {
                                let t = self.fetch([cx.idx[kx], cy.idx[ky], cz.idx[kz]]);
                                scale = t.iter().fold(scale, |m, c| m.max(c.abs()));
                            }
                        }
                    }
                }
            }
        }
        (lo, hi, scale)
    }

    /// Nearest / 2-tap filters: the result is multilinear in each axis' second weight, so its
    /// extremes over a box of weights lie at the box's corners.
    fn corner_sum(&self, c: [&Candidate; 3]) -> ([f64; 4], [f64; 4]) {
        let mut lo = [f64::INFINITY; 4];
        let mut hi = [f64::NEG_INFINITY; 4];
        let corners = |cand: &Candidate| -> Vec<[f64; 2]> {
            if cand.count == 1 {
                vec![[1.0, 0.0]]
            } else {
                vec![
                    [1.0 - cand.w_lo[1], cand.w_lo[1]],
                    [1.0 - cand.w_hi[1], cand.w_hi[1]],
                ]
            }
        };
        let (wx, wy, wz) = (corners(c[0]), corners(c[1]), corners(c[2]));
        for wzc in &wz {
            for wyc in &wy {
                for wxc in &wx {
                    let mut acc = [0.0; 4];
                    // Each tap with its weight, z outermost, x innermost.
                    let taps = |k: usize, w: [f64; 2]| w.into_iter().zip(c[k].idx).take(c[k].count);
                    for (wz_k, iz) in taps(2, *wzc) {
                        for (wy_k, iy) in taps(1, *wyc) {
                            for (wx_k, ix) in taps(0, *wxc) {
                                let w = wx_k * wy_k * wz_k;
                                let t = self.fetch([ix, iy, iz]);
                                for ch in 0..4 {
                                    acc[ch] += w * t[ch];
                                }
                            }
                        }
                    }
                    for ch in 0..4 {
                        lo[ch] = lo[ch].min(acc[ch]);
                        hi[ch] = hi[ch].max(acc[ch]);
                    }
                }
            }
        }
        (lo, hi)
    }

    /// Bicubic (2D): interval arithmetic over per-tap weight intervals.
    fn interval_sum(&self, cx: &Candidate, cy: &Candidate) -> ([f64; 4], [f64; 4]) {
        let mut lo = [0.0; 4];
        let mut hi = [0.0; 4];
        for ky in 0..4 {
            for kx in 0..4 {
                let prods = [
                    cx.w_lo[kx] * cy.w_lo[ky],
                    cx.w_lo[kx] * cy.w_hi[ky],
                    cx.w_hi[kx] * cy.w_lo[ky],
                    cx.w_hi[kx] * cy.w_hi[ky],
                ];
                let p_lo = prods.iter().copied().fold(f64::INFINITY, f64::min);
                let p_hi = prods.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                let t = self.fetch([cx.idx[kx], cy.idx[ky], Some(0)]);
                for ch in 0..4 {
                    if t[ch] >= 0.0 {
                        lo[ch] += t[ch] * p_lo;
                        hi[ch] += t[ch] * p_hi;
                    } else {
                        lo[ch] += t[ch] * p_hi;
                        hi[ch] += t[ch] * p_lo;
                    }
                }
            }
        }
        (lo, hi)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::sampler::{FILTER_BICUBIC, FILTER_HERMITE, FILTER_NEAREST};

    fn params(filter: u32, wrap: Wrap) -> SamplerParams {
        SamplerParams {
            filter,
            wrap: [wrap as u32; 4],
            ..Default::default()
        }
    }

    #[test]
    fn wrap_modes_follow_the_spec_table() {
        // n = 3, i = -4..=6
        let want: [(Wrap, [i64; 11]); 5] = [
            (Wrap::Repeat, [2, 0, 1, 2, 0, 1, 2, 0, 1, 2, 0]),
            (Wrap::MirroredRepeat, [2, 2, 1, 0, 0, 1, 2, 2, 1, 0, 0]),
            (Wrap::ClampToEdge, [0, 0, 0, 0, 0, 1, 2, 2, 2, 2, 2]),
            (
                Wrap::ClampToBorder,
                [-1, -1, -1, -1, 0, 1, 2, -1, -1, -1, -1],
            ),
            (Wrap::MirrorClampToEdge, [2, 2, 1, 0, 0, 1, 2, 2, 2, 2, 2]),
        ];
        for (wrap, row) in want {
            for (k, &w) in row.iter().enumerate() {
                let got = wrap_index(k as i64 - 4, 3, wrap).map_or(-1, |v| v as i64);
                assert_eq!(got, w, "{wrap} at {}", k as i64 - 4);
            }
        }
    }

    #[test]
    fn bilinear_centre_and_corner_conventions() {
        // 2x1 texture: 0 and 255 in red.
        let tex = Texture2D::new(2, 1, Format::Rgba8, vec![0, 0, 0, 255, 255, 0, 0, 255]).unwrap();
        let p = params(crate::params::sampler::FILTER_LINEAR, Wrap::ClampToEdge);
        let r = Reference::new(&tex, 2, &p).unwrap();
        // Texel centres at u = 0.25, 0.75: halfway is u = 0.5.
        assert_eq!(r.value([0.5, 0.5, 0.0])[0], 0.5);
        assert_eq!(r.value([0.25, 0.5, 0.0])[0], 0.0);
        let mut pc = p;
        pc.convention = crate::params::sampler::CONVENTION_CORNER;
        let rc = Reference::new(&tex, 2, &pc).unwrap();
        // The seed's formula: u' = frac(2u); u = 0.25 is halfway between texels 0 and 1.
        assert_eq!(rc.value([0.25, 0.5, 0.0])[0], 0.5);
        assert_eq!(rc.value([0.0, 0.5, 0.0])[0], 0.0);
    }

    #[test]
    fn lower_left_origin_flips_rows() {
        let tex = Texture2D::new(
            1,
            2,
            Format::R32f,
            [1.0f32, 2.0].map(f32::to_le_bytes).concat(),
        )
        .unwrap();
        let mut p = params(FILTER_NEAREST, Wrap::Repeat);
        assert_eq!(
            Reference::new(&tex, 2, &p).unwrap().value([0.5, 0.25, 0.0])[0],
            1.0
        );
        p.origin = crate::params::sampler::ORIGIN_LOWER_LEFT;
        assert_eq!(
            Reference::new(&tex, 2, &p).unwrap().value([0.5, 0.25, 0.0])[0],
            2.0
        );
    }

    #[test]
    fn fixed_point_weights_sum_to_one_and_round_half_up() {
        let tex = Texture2D::random(5, 5, Format::Rgba8, 3).unwrap();
        for filter in [
            crate::params::sampler::FILTER_LINEAR,
            FILTER_HERMITE,
            FILTER_BICUBIC,
        ] {
            let p = params(filter, Wrap::Repeat).with_subtexel_bits(4);
            let r = Reference::new(&tex, 2, &p).unwrap();
            assert!(r.is_integer_path());
            for k in 0..40 {
                let t = r.taps(0, 0.37 * k as f32 / 5.0);
                let sum: f64 = t.w[..t.count].iter().sum();
                assert_eq!(sum, 1.0);
                for w in &t.w[..t.count] {
                    assert_eq!((w * 16.0).fract(), 0.0);
                }
            }
        }
        // alpha = 0.5 + 1/32 rounds up to 9/16 with 4 bits (4 texels: every step exact).
        let tex4 = Texture2D::random(4, 4, Format::Rgba8, 3).unwrap();
        let p = params(crate::params::sampler::FILTER_LINEAR, Wrap::Repeat).with_subtexel_bits(4);
        let r = Reference::new(&tex4, 2, &p).unwrap();
        let t = r.taps(0, (1.5 + 0.5 + 1.0 / 32.0) / 4.0);
        assert_eq!(t.w[1], 9.0 / 16.0);
    }

    #[test]
    fn value_lies_in_its_own_bounds_and_bounds_are_tight() {
        let tex = Texture2D::random(7, 3, Format::Rgba32f, 9).unwrap();
        let mut rng = crate::texture::Rng::new(1);
        for filter in 0..4 {
            for wrap in Wrap::ALL {
                let p = params(filter, wrap).with_border([0.25, 0.5, 0.75, 1.0]);
                let r = Reference::new(&tex, 2, &p).unwrap();
                let prec = Precision::f32_sampler(&p, 2);
                for _ in 0..200 {
                    let c = [
                        rng.range(-3.0, 4.0) as f32,
                        rng.range(-3.0, 4.0) as f32,
                        0.0,
                    ];
                    let s = r.sample(c, &prec);
                    for ch in 0..4 {
                        assert!(
                            s.lo[ch] <= s.value[ch] && s.value[ch] <= s.hi[ch],
                            "{} {c:?}: {s:?}",
                            p.label(2)
                        );
                        // Ordinary coordinates: the interval is a hair around the value.
                        assert!(s.hi[ch] - s.lo[ch] < 1e-3, "{} {c:?}: {s:?}", p.label(2));
                    }
                }
            }
        }
    }

    #[test]
    fn extreme_and_non_finite_coordinates() {
        let tex = Texture2D::random(31, 55, Format::Rgba8, 5).unwrap();
        for wrap in Wrap::ALL {
            let p = params(crate::params::sampler::FILTER_LINEAR, wrap);
            let r = Reference::new(&tex, 2, &p).unwrap();
            let prec = Precision::f32_sampler(&p, 2);
            for c in [1e6f32, -1e6, 3.0e38, f32::MIN_POSITIVE] {
                let s = r.sample([c, 0.3, 0.0], &prec);
                for ch in 0..4 {
                    assert!(
                        s.lo[ch] <= s.value[ch] && s.value[ch] <= s.hi[ch],
                        "{wrap} {c}"
                    );
                    assert!((0.0..=1.0).contains(&s.value[ch]));
                }
            }
            for c in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
                let s = r.sample([0.5, c, 0.0], &prec);
                assert_eq!(s.value, [0.0; 4]);
                assert_eq!((s.lo, s.hi), ([0.0; 4], [0.0; 4]));
            }
        }
    }

    #[test]
    fn border_follows_format_replacement() {
        let tex = Texture2D::random(2, 2, Format::R32f, 1).unwrap();
        let p = params(FILTER_NEAREST, Wrap::ClampToBorder).with_border([0.5, 0.5, 0.5, 0.5]);
        let r = Reference::new(&tex, 2, &p).unwrap();
        assert_eq!(r.value([-0.5, 0.5, 0.0]), [0.5, 0.0, 0.0, 1.0]);
        let tex = Texture2D::random(2, 2, Format::Rgba8, 1).unwrap();
        let p = params(FILTER_NEAREST, Wrap::ClampToBorder).with_border([0.5, 0.0, 1.0, 1.0]);
        let r = Reference::new(&tex, 2, &p).unwrap();
        assert_eq!(r.value([-0.5, 0.5, 0.0]), [128.0 / 255.0, 0.0, 1.0, 1.0]);
    }

    #[test]
    fn f32_error_bound_grows_with_taps() {
        let b = f32_filter_error(Filter::Linear, 2);
        assert_eq!(b, 11.0 * F32_U);
        assert!(f32_filter_error(Filter::Bicubic, 2) > b);
        assert!(f32_filter_error(Filter::Linear, 3) > b);
        assert!(f32_sum_error(Filter::Linear, 2) < b);
    }

    /// The largest sum over taps of |f32 weight - exact weight|, in units of F32_U, seen on
    /// alphas in [0, 1) (every 2^-16, and random ones).
    fn worst_weight_error(filter: Filter) -> f64 {
        let mut rng = crate::texture::Rng::new(7);
        let alphas = (0..65_536)
            .map(|k| k as f32 / 65_536.0)
            .chain((0..200_000).map(|_| rng.unit() as f32))
            .filter(|a| *a < 1.0);
        let mut worst: f64 = 0.0;
        for a in alphas {
            let err = match filter {
                Filter::Nearest => 0.0,
                Filter::Linear => ((1.0 - a) as f64 - (1.0 - a as f64)).abs(),
                Filter::Hermite => {
                    let h = hermite_f32(a) as f64;
                    let e = hermite(a as f64);
                    (h - e).abs() + ((1.0 - hermite_f32(a)) as f64 - (1.0 - e)).abs()
                }
                Filter::Bicubic => {
                    let w = catmull_rom_f32(a);
                    let e = catmull_rom(a as f64);
                    (0..4).map(|k| (w[k] as f64 - e[k]).abs()).sum()
                }
            };
            worst = worst.max(err / F32_U);
        }
        worst
    }

    #[test]
    fn f32_weight_error_is_an_upper_bound() {
        for filter in Filter::ALL {
            let worst = worst_weight_error(filter);
            eprintln!(
                "{filter:?}: worst {worst:.2} ulps, bound {}",
                f32_weight_error(filter)
            );
            assert!(
                worst <= f32_weight_error(filter),
                "{filter:?}: {worst} ulps over the bound {}",
                f32_weight_error(filter)
            );
        }
        // The check can fail: a bound below what the arithmetic does is caught.
        assert!(worst_weight_error(Filter::Bicubic) > 1.0);
        assert!(worst_weight_error(Filter::Hermite) > 0.5);
    }

    #[test]
    fn mirrored_positions_split_exactly_and_wrap_on_the_integer_index() {
        // K n + r is the position however large s is, r within one rounding.
        for (s, n) in [
            (0.3f32, 7u32),
            (-2.75, 4),
            (1e4, 2048),
            (-1e6, 31),
            (3e38, 55),
        ] {
            let (k, r) = split_position(s, n, false);
            assert_eq!(k, s.floor());
            assert!((0.0..=n as f32).contains(&r), "{s} {n}: {r}");
            let exact = (s as f64 - s.floor() as f64) * n as f64;
            assert!((r as f64 - exact).abs() <= n as f64 * F32_U, "{s} {n}");
            let (kf, rf) = split_position(s, n, true);
            assert_eq!((kf, rf), (-k, n as f32 - r));
        }
        // The reduced period count wraps like the exact index, for every mode, even where the
        // exact index overflows any integer.
        for wrap in Wrap::ALL {
            for n in [1u32, 2, 3, 5] {
                for k in -40i64..40 {
                    for j in -2i64..=n as i64 + 7 {
                        let exact = wrap_index(k * n as i64 + j, n, wrap);
                        let reduced = period_offset(k as f32, wrap) * n as i64 + j;
                        assert_eq!(wrap_index(reduced, n, wrap), exact, "{wrap} {n} {k} {j}");
                    }
                }
            }
            // 2^100 periods: even; 2^100 + 2^77 (the next float) too.
            let huge = 2f32.powi(100);
            let p = period_offset(huge, wrap);
            assert!(p.abs() <= 16, "{wrap}: {p}");
        }
    }

    /// An RGBA32F `w` x `h` texture of `base` everywhere but texel (0, 0), which is `odd`.
    fn texture_with_one(w: u32, h: u32, base: [f32; 4], odd: [f32; 4]) -> Texture2D {
        let mut data = Vec::new();
        for i in 0..w * h {
            let t = if i == 0 { odd } else { base };
            data.extend(t.iter().flat_map(|c| c.to_le_bytes()));
        }
        Texture2D::new(w, h, Format::Rgba32f, data).unwrap()
    }

    /// Whether `value` lies in the reference's bounds at `coord` (the harness's own compare).
    fn passes(
        r: &Reference<Texture2D>,
        p: &SamplerParams,
        coord: [f32; 3],
        value: [f64; 4],
    ) -> bool {
        let prec = Precision::f32_sampler(p, 2);
        let (lo, hi) = r.bounds(coord, &prec);
        let f = |v: [f64; 4]| crate::compare::Field::new(1, 1, 4, v.to_vec());
        let tol = crate::compare::Tolerance::Bounds {
            lo: f(lo),
            hi: f(hi),
            why: "test".into(),
        };
        crate::compare::compare("t", &f(value), &f(r.value(coord)), &tol)
            .unwrap()
            .passed
    }

    #[test]
    fn an_infinite_texel_far_away_leaves_the_bounds_tight() {
        let base = [0.25, 0.5, 0.75, 1.0];
        let tex = texture_with_one(16, 16, base, [f32::INFINITY, 0.0, 0.0, 1.0]);
        for filter in Filter::ALL {
            let p = params(filter as u32, Wrap::ClampToEdge);
            let r = Reference::new(&tex, 2, &p).unwrap();
            let prec = Precision::f32_sampler(&p, 2);
            let c = [0.5, 0.5, 0.0];
            let s = r.checked_sample(c, &prec).unwrap();
            assert!(s.hi[0] - s.lo[0] < 1e-4, "{filter:?}: {s:?}");
            assert!(passes(&r, &p, c, s.value), "{filter:?}");
            // A wrong value is rejected (with the whole texture's maximum, +inf, it passed).
            assert!(!passes(&r, &p, c, [0.26, 0.5, 0.75, 1.0]), "{filter:?}");
            // A sample that can reach the infinite texel has no verdict: an error, and bounds
            // that nothing satisfies.
            let near = [0.5 / 16.0, 0.5 / 16.0, 0.0];
            let e = r.checked_sample(near, &prec).unwrap_err().to_string();
            assert!(e.contains("not finite"), "{e}");
            assert!(!passes(&r, &p, near, r.value(near)), "{filter:?}");
            assert!(!passes(&r, &p, near, [f64::INFINITY, 0.0, 0.0, 1.0]));
        }
    }

    #[test]
    fn an_hdr_texel_elsewhere_does_not_widen_the_bounds() {
        let tex = texture_with_one(16, 16, [0.25, 0.5, 0.75, 1.0], [1e6, -1e6, 1e6, 1.0]);
        for filter in Filter::ALL {
            let p = params(filter as u32, Wrap::Repeat);
            let r = Reference::new(&tex, 2, &p).unwrap();
            let c = [0.5, 0.5, 0.0];
            // With the whole texture's 1e6 the slack was +-0.66: this passed.
            assert!(!passes(&r, &p, c, [123.0, -7.0, 42.0, 0.0]), "{filter:?}");
            assert!(!passes(&r, &p, c, [0.26, 0.5, 0.75, 1.0]), "{filter:?}");
            assert!(passes(&r, &p, c, r.value(c)), "{filter:?}");
            // Next to the HDR texel the slack is its own (and the value is far off 0.25).
            let s = r
                .checked_sample([0.0, 0.0, 0.0], &Precision::f32_sampler(&p, 2))
                .unwrap();
            if filter != Filter::Nearest {
                assert!(s.hi[0] - s.lo[0] > 1.0, "{filter:?}: {s:?}");
            }
        }
    }
}
