//! The CPU reference for sampling across mip levels ([`crate::params::lod`]): each level is
//! sampled by the shared reference sampler ([`super::sampler`]), the level selection and the
//! combination of levels and anisotropic probes are the shader's f32 steps, and the bounds
//! cover what the spec leaves free.
//!
//! Two kinds of bounds:
//! - [`Freedom::Glsl`]: the GLSL sampler's own approximation (the ideal `rho`, f32 squares
//!   mirrored exactly), free only in its `log2` ([`LOG2_ERROR`]): `lambda` within that of the
//!   exact value. Where that freedom cannot change the selection, the value is bit exact on
//!   the integer path (unorm8 with nearest or fixed-point weights; see
//!   [`LodSample::candidates`]).
//! - [`Freedom::Spec`]: any conformant `VkSampler`: `rho_x` anywhere in the spec's
//!   `[max(|m_ux|, |m_vx|), sqrt(2) (|m_ux| + |m_vx|)]` (y alike), `lambda` within
//!   `lambda_slack`, `delta` within `2^-mipmapPrecisionBits`, and nearest level selection
//!   either of the spec's two roundings.
//!
//! Given a `lambda` interval, the bounds are the hull over the levels it can select of each
//! level's own bounds (the per-level sampler's, [`Reference::bounds`]); for mip linear, the
//! combination `(1 - delta) lo_k + delta lo_{k+1}` (and `hi` alike) at both ends of each
//! pair's `delta` interval (the combination is linear in `delta`, so its extremes are
//! there), plus the f32 slack of the combination and of the probes' mean.

use anyhow::{ensure, Result};

use super::sampler::{Coord, Precision, Reference, TexelSource, F32_U};
use crate::params::lod::{
    combine, footprint, footprint_p, lambda_of, rcp_table, select, LodParams, Mipmap, Selection,
    LOG2_ERROR, SOURCE_GRADIENTS,
};
use crate::params::mip::{level_size, Level};
use crate::params::sampler::{Filter, SamplerParams};
use crate::texture::{Texture2D, Volume};

/// The LOD input of one sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LodInput {
    /// An explicit `lod` (`textureLod`).
    Lod(f32),
    /// Gradients `(du/dx, dv/dx, du/dy, dv/dy)`, normalised units per pixel (`textureGrad`).
    Grad([f32; 4]),
    /// A volume's gradients `(du/dx, dv/dx, dw/dx, du/dy, dv/dy, dw/dy)`.
    Grad3([f32; 6]),
}

impl LodInput {
    /// Whether the input holds a NaN (undefined for a `VkSampler`; black for the GLSL).
    pub fn is_nan(&self) -> bool {
        match self {
            LodInput::Lod(l) => l.is_nan(),
            LodInput::Grad(g) => g.iter().any(|c| c.is_nan()),
            LodInput::Grad3(g) => g.iter().any(|c| c.is_nan()),
        }
    }

    /// The gradients as `(d/dx, d/dy)` triples (2D: w components 0), if any.
    pub fn gradients(&self) -> Option<([f32; 3], [f32; 3])> {
        match *self {
            LodInput::Lod(_) => None,
            LodInput::Grad(g) => Some(grad_pair(g)),
            LodInput::Grad3(g) => Some(([g[0], g[1], g[2]], [g[3], g[4], g[5]])),
        }
    }
}

/// 2D gradients `(du/dx, dv/dx, du/dy, dv/dy)` as `(d/dx, d/dy)` triples, w components 0.
pub fn grad_pair(g: [f32; 4]) -> ([f32; 3], [f32; 3]) {
    ([g[0], g[1], 0.0], [g[2], g[3], 0.0])
}

/// Per probe, the hull of the bounds of every level selection taken so far.
struct Hull {
    lo: Vec<[f64; 4]>,
    hi: Vec<[f64; 4]>,
}

impl Hull {
    /// An empty hull of `probes` probes.
    fn new(probes: usize) -> Self {
        Hull {
            lo: vec![[f64::INFINITY; 4]; probes],
            hi: vec![[f64::NEG_INFINITY; 4]; probes],
        }
    }

    /// Widens probe `p`'s hull to `[l, h]`.
    fn take(&mut self, p: usize, l: [f64; 4], h: [f64; 4]) {
        for c in 0..4 {
            self.lo[p][c] = self.lo[p][c].min(l[c]);
            self.hi[p][c] = self.hi[p][c].max(h[c]);
        }
    }

    /// Widens every probe's hull to its bounds on one level.
    fn take_level(&mut self, bounds: Vec<([f64; 4], [f64; 4])>) {
        for (p, b) in bounds.into_iter().enumerate() {
            self.take(p, b.0, b.1);
        }
    }

    /// The probes' mean and the f32 slack: the combination's three roundings and the mean's
    /// n - 1 adds and one multiply, each at most an f32 unit of the largest magnitude
    /// involved.
    fn mean(&self) -> ([f64; 4], [f64; 4]) {
        let (lo, hi) = (&self.lo, &self.hi);
        let n = lo.len() as f64;
        let mut out_lo = [0.0; 4];
        let mut out_hi = [0.0; 4];
        for c in 0..4 {
            out_lo[c] = lo.iter().map(|b| b[c]).sum::<f64>() / n;
            out_hi[c] = hi.iter().map(|b| b[c]).sum::<f64>() / n;
        }
        let mag = out_lo
            .iter()
            .chain(&out_hi)
            .chain(lo.iter().flatten())
            .chain(hi.iter().flatten())
            .fold(0f64, |m, v| m.max(v.abs()));
        let slack = (4.0 + 2.0 * n) * F32_U * mag;
        for c in 0..4 {
            out_lo[c] -= slack;
            out_hi[c] += slack;
        }
        (out_lo, out_hi)
    }
}

/// What an implementation may choose in the LOD computation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Freedom {
    /// The GLSL sampler ([`crate::params::lod`]): its `log2` error only.
    Glsl,
    /// Any conformant `VkSampler`.
    Spec {
        /// Error allowed in `lambda` beyond `rho`'s approximation (the device's `log2`).
        lambda_slack: f64,
        /// The device's `mipmapPrecisionBits` (0: `delta` exact).
        mip_bits: u32,
    },
}

/// One LOD sample: its value, the candidates the GLSL may return, and the bounds.
#[derive(Clone, Debug, PartialEq)]
pub struct LodSample {
    /// The value at the exact `lambda` (rounded to f32), mirrored f32 combination.
    pub value: [f32; 4],
    /// The values the GLSL sampler may return, one per selection its `log2` freedom reaches
    /// (bit exact on the integer path).
    pub candidates: Vec<[f32; 4]>,
    /// Lower bound per channel.
    pub lo: [f64; 4],
    /// Upper bound per channel.
    pub hi: [f64; 4],
}

/// Converts a mip level to a 2D texture.
pub fn level_texture(l: &Level) -> Result<Texture2D> {
    Texture2D::new(l.size[0], l.size[1], l.format, l.data.clone())
}

/// The chain of `tex` with `levels` levels (the box chain of [`super::mip`]; the same bytes
/// the GPU sampler is given).
pub fn chain(tex: &Texture2D, levels: u32) -> Result<Vec<Texture2D>> {
    let sizes = crate::params::mip::chain_sizes([tex.width, tex.height, 1], levels)?;
    ensure!(sizes.len() == levels as usize, "chain of {levels} levels");
    super::mip::chain(&Level::from_texture(tex), levels)
        .iter()
        .map(level_texture)
        .collect()
}

/// The chain of `vol` with `levels` levels (the box chain of [`super::mip`]), as for
/// [`chain`].
pub fn volume_chain(vol: &Volume, levels: u32) -> Result<Vec<Volume>> {
    let sizes = crate::params::mip::chain_sizes(vol.size, levels)?;
    ensure!(sizes.len() == levels as usize, "chain of {levels} levels");
    super::mip::chain(&Level::from_volume(vol), levels)
        .into_iter()
        .map(|l| Volume::new(l.size, l.format, l.data))
        .collect()
}

/// The reference for one chain (of 2D textures or of volumes), one sampler and one LOD
/// description.
pub struct LodReference<'a, T: TexelSource = Texture2D> {
    levels: Vec<Reference<'a, T>>,
    base: Reference<'a, T>,
    lod: LodParams,
    size: [u32; 3],
    dims: usize,
    rcp: Vec<f32>,
    filter: Filter,
}

impl<'a, T: TexelSource> LodReference<'a, T> {
    /// Prepares sampling `chain` (level 0 first, each the next's parent) with `params` and
    /// `lod` (whose `levels` must be the chain's length).
    pub fn new(chain: &'a [T], params: &SamplerParams, lod: &LodParams) -> Result<Self> {
        lod.validate()?;
        ensure!(
            lod.levels as usize == chain.len() && !chain.is_empty(),
            "LOD description has {} levels, the chain {}",
            lod.levels,
            chain.len()
        );
        let (dims, size) = (chain[0].dims(), chain[0].size());
        for (k, t) in chain.iter().enumerate() {
            let s = level_size(size, k as u32);
            ensure!(t.size() == s, "level {k} is {:?}, not {s:?}", t.size());
        }
        let levels = chain
            .iter()
            .map(|t| Reference::new(t, dims, params))
            .collect::<Result<Vec<_>>>()?;
        let nearest = SamplerParams {
            filter: Filter::Nearest as u32,
            subtexel_bits: 0,
            ..*params
        };
        Ok(Self {
            levels,
            base: Reference::new(&chain[0], dims, &nearest)?,
            lod: *lod,
            size,
            dims,
            rcp: rcp_table(),
            filter: params.filter()?,
        })
    }

    /// Whether values are bit exact per level (the integer path).
    pub fn is_integer_path(&self) -> bool {
        self.levels[0].is_integer_path()
    }

    /// The probes (positions) of a sample and the f32 `q` its lambda comes from (explicit:
    /// none).
    fn probes(&self, uv: [f32; 3], input: LodInput) -> (Vec<[f32; 3]>, Option<f32>) {
        let Some((gx, gy)) = input.gradients() else {
            return (vec![uv], None);
        };
        if self.lod.anisotropy == 1 {
            // The GLSL's isotropic branch samples at uv itself.
            let (px, py) = footprint_p(gx, gy, self.size, self.dims);
            return (vec![uv], Some(px.max(py)));
        }
        let f = footprint(gx, gy, self.size, self.dims, &self.lod);
        let k = f.probes;
        let step = self.rcp[(k + 1) as usize];
        let pts = (1..=k)
            .map(|i| {
                let t = i as f32 * step - 0.5;
                std::array::from_fn(|a| uv[a] + f.major[a] * t)
            })
            .collect();
        (pts, Some(f.q))
    }

    /// The f32 value for one selection at `probes`, in the shader's order.
    fn value_at(&self, probes: &[[f32; 3]], s: Selection) -> [f32; 4] {
        let lv = |k: u32, p: [f32; 3]| -> [f32; 4] {
            self.levels[k as usize].value(p).map(|c| c as f32)
        };
        let mut acc = [0f32; 4];
        for &p in probes {
            let a = lv(s.level, p);
            let v = if self.lod.mipmap().ok() == Some(Mipmap::Linear) {
                combine(a, lv(s.next, p), s.delta)
            } else {
                a
            };
            for c in 0..4 {
                acc[c] += v[c];
            }
        }
        if probes.len() > 1 {
            let r = self.rcp[probes.len()];
            acc = acc.map(|c| c * r);
        }
        acc
    }

    /// The exact `lambda` (before bias) of a sample, and the GLSL's interval of it.
    fn glsl_lambda(&self, q: Option<f32>, input: LodInput) -> (f64, f64, f64) {
        match (input, q) {
            (LodInput::Lod(l), _) => (l as f64, l as f64, l as f64),
            (_, Some(q)) => {
                let l = lambda_of(q);
                if q > 0.0 {
                    (l, l - LOG2_ERROR, l + LOG2_ERROR)
                } else {
                    (l, l, l)
                }
            }
            _ => unreachable!("gradients always give q"),
        }
    }

    /// The spec's interval of `lambda` (before bias) for gradients `(gx, gy)` (isotropic):
    /// `rho_x` in `[max(|m_ux|, |m_vx|, |m_wx|), sqrt(2) (|m_ux| + |m_vx| + |m_wx|)]`, y alike
    /// (2D: `m_w = 0`).
    fn spec_lambda(&self, (gx, gy): ([f32; 3], [f32; 3]), slack: f64) -> (f64, f64) {
        let m = |g: [f32; 3]| -> [f64; 3] {
            std::array::from_fn(|a| (g[a] as f64 * self.size[a] as f64).abs())
        };
        let (mx, my) = (m(gx), m(gy));
        let max = |v: [f64; 3]| v[0].max(v[1]).max(v[2]);
        let sum = |v: [f64; 3]| v[0] + v[1] + v[2];
        let lo = max(mx).max(max(my));
        let hi = std::f64::consts::SQRT_2 * sum(mx).max(sum(my));
        let l = |r: f64| {
            if r > 0.0 {
                r.log2()
            } else {
                crate::params::lod::LAMBDA_ZERO as f64
            }
        };
        (l(lo) - slack, l(hi) + slack)
    }

    /// The sample at `uv` with `input`, its GLSL candidates and the bounds under `freedom`
    /// and `prec` (the per-level sampler's precision). NaN LOD input or coordinates: black.
    pub fn sample<C: Coord>(
        &self,
        uv: C,
        input: LodInput,
        freedom: Freedom,
        prec: &Precision,
    ) -> LodSample {
        let uv = uv.uvw();
        let nan_input = input.is_nan();
        if nan_input || !uv.iter().all(|c| c.is_finite()) {
            return LodSample {
                value: [0.0; 4],
                candidates: vec![[0.0; 4]],
                lo: [0.0; 4],
                hi: [0.0; 4],
            };
        }
        let (probes, q) = self.probes(uv, input);
        let (exact, glo, ghi) = self.glsl_lambda(q, input);
        let value = self.value_at(&probes, select(exact as f32, &self.lod));
        // The selections the GLSL's lambda interval reaches: its ends and, between them, a
        // selection boundary at most (the interval is 2^-13 wide).
        let mut sels: Vec<Selection> = Vec::new();
        for l in [glo, exact, ghi] {
            for lf in [l as f32, next_down(l as f32), next_up(l as f32)] {
                if (lf as f64) < glo - 1e-12 || (lf as f64) > ghi + 1e-12 {
                    continue;
                }
                let s = select(lf, &self.lod);
                if !sels.contains(&s) {
                    sels.push(s);
                }
            }
        }
        // With gradients and an unquantised delta, log2's freedom moves delta continuously:
        // no value is pinned, the bounds alone apply.
        let free_delta = self.lod.source == SOURCE_GRADIENTS
            && self.lod.mipmap().ok() == Some(Mipmap::Linear)
            && self.lod.mip_bits == 0;
        let candidates = if free_delta {
            Vec::new()
        } else {
            sels.iter().map(|&s| self.value_at(&probes, s)).collect()
        };
        let (lam_lo, lam_hi, bits, both_roundings) = match (freedom, input) {
            (Freedom::Glsl, _) => (glo, ghi, self.lod.mip_bits, false),
            (
                Freedom::Spec {
                    lambda_slack,
                    mip_bits,
                },
                LodInput::Lod(l),
            ) => (
                l as f64 - lambda_slack,
                l as f64 + lambda_slack,
                mip_bits,
                true,
            ),
            (
                Freedom::Spec {
                    lambda_slack,
                    mip_bits,
                },
                LodInput::Grad(_) | LodInput::Grad3(_),
            ) => {
                let g = input.gradients().unwrap_or_default();
                let (a, b) = self.spec_lambda(g, lambda_slack);
                (a, b, mip_bits, true)
            }
        };
        let (lo, hi) = self.bounds(&probes, lam_lo, lam_hi, bits, both_roundings, freedom, prec);
        LodSample {
            value,
            candidates,
            lo,
            hi,
        }
    }

    /// The hull of what a `lambda` in `[lam_lo, lam_hi]` can give at `probes`.
    #[allow(clippy::too_many_arguments)]
    fn bounds(
        &self,
        probes: &[[f32; 3]],
        lam_lo: f64,
        lam_hi: f64,
        bits: u32,
        both_roundings: bool,
        freedom: Freedom,
        prec: &Precision,
    ) -> ([f64; 4], [f64; 4]) {
        let top = (self.lod.levels - 1) as f64;
        let (d_lo, d_hi) = self.level_interval(lam_lo, lam_hi, top);
        // Per level and probe: the per-level sampler's bounds.
        let level_bounds = |k: usize| -> Vec<([f64; 4], [f64; 4])> {
            probes
                .iter()
                .map(|p| self.levels[k].bounds(*p, prec))
                .collect()
        };
        let mut hull = Hull::new(probes.len());
        match self.lod.mipmap().unwrap_or(Mipmap::None) {
            Mipmap::None => hull.take_level(level_bounds(0)),
            Mipmap::Nearest => {
                // floor(d + 0.5) and, for a VkSampler, ceil(d + 0.5) - 1 too.
                let k_lo = if both_roundings {
                    ((d_lo + 0.5).ceil() - 1.0).max(0.0)
                } else {
                    (d_lo + 0.5).floor()
                } as usize;
                let k_hi = ((d_hi + 0.5).floor().min(top)) as usize;
                for k in k_lo..=k_hi {
                    hull.take_level(level_bounds(k));
                }
            }
            Mipmap::Linear => {
                // delta within half a step of its quantisation grid (the GLSL rounds to
                // nearest), a whole step for a device that may truncate.
                let qe = match (bits, freedom) {
                    (0, _) => 0.0,
                    (b, Freedom::Glsl) => 0.5 / (1u32 << b) as f64,
                    (b, Freedom::Spec { .. }) => 1.0 / (1u32 << b) as f64,
                };
                let (a, b) = ((d_lo - qe).max(0.0), (d_hi + qe).min(top));
                self.linear_hull(&mut hull, a, b, &level_bounds);
            }
        }
        hull.mean()
    }

    /// The interval of the level `d` (lambda plus the bias, clamped to the LOD range and the
    /// levels `0..=top`) for a lambda in `[lam_lo, lam_hi]`. The selection's f32 steps are
    /// monotonic in lambda; the bias add rounds once.
    fn level_interval(&self, lam_lo: f64, lam_hi: f64, top: f64) -> (f64, f64) {
        let lod = &self.lod;
        let d = |l: f64, dir: f64| {
            let b = l + lod.bias as f64;
            let b = b + dir * (b.abs() * 2.0 * F32_U + 1e-12);
            b.clamp(lod.min_lod as f64, lod.max_lod as f64)
                .clamp(0.0, top)
        };
        (d(lam_lo, -1.0), d(lam_hi, 1.0))
    }

    /// Linear mip filtering with the level `d` in `[a, b]`: per level pair `k`, `k + 1` the
    /// blend of their bounds (`level_bounds`) at both ends of the fraction's interval, into
    /// `hull`.
    fn linear_hull(
        &self,
        hull: &mut Hull,
        a: f64,
        b: f64,
        level_bounds: &dyn Fn(usize) -> Vec<([f64; 4], [f64; 4])>,
    ) {
        let mut k = a.floor();
        while k <= b.floor() {
            let ku = k as usize;
            let first = level_bounds(ku);
            let next = if ku + 1 < self.levels.len() {
                level_bounds(ku + 1)
            } else {
                first.clone()
            };
            let e0 = (a.max(k) - k).clamp(0.0, 1.0);
            let e1 = (b.min(k + 1.0) - k).clamp(0.0, 1.0);
            for e in [e0, e1] {
                for p in 0..first.len() {
                    let l: [f64; 4] =
                        std::array::from_fn(|c| (1.0 - e) * first[p].0[c] + e * next[p].0[c]);
                    let h: [f64; 4] =
                        std::array::from_fn(|c| (1.0 - e) * first[p].1[c] + e * next[p].1[c]);
                    hull.take(p, l, h);
                }
            }
            k += 1.0;
        }
    }

    /// The exact box integral of the pixel footprint (the parallelogram
    /// `uvw + a g_x + b g_y`, `a, b` in `[-1/2, 1/2]`; 2D: `w` fixed) over the base level, by
    /// dense supersampling (`s x s` nearest samples, `s` four per texel the footprint spans
    /// along its widest axis, 16 to 512): the ideal a minifying filter approximates.
    pub fn box_integral<C: Coord>(&self, uv: C, (gx, gy): ([f32; 3], [f32; 3])) -> [f64; 4] {
        let uvw = uv.uvw();
        let span = (0..self.dims)
            .map(|a| {
                let n = self.size[a] as f64;
                (gx[a] as f64 * n).abs() + (gy[a] as f64 * n).abs()
            })
            .fold(0f64, f64::max);
        let s = ((span * 4.0).ceil() as usize).clamp(16, 512);
        let mut acc = [0f64; 4];
        for j in 0..s {
            let b = (j as f64 + 0.5) / s as f64 - 0.5;
            for i in 0..s {
                let a = (i as f64 + 0.5) / s as f64 - 0.5;
                let p: [f32; 3] = std::array::from_fn(|c| {
                    if c < self.dims {
                        (uvw[c] as f64 + a * gx[c] as f64 + b * gy[c] as f64) as f32
                    } else {
                        uvw[c]
                    }
                });
                let t = self.base.value(p);
                for c in 0..4 {
                    acc[c] += t[c];
                }
            }
        }
        acc.map(|c| c / (s * s) as f64)
    }

    /// The filter of the levels.
    pub fn filter(&self) -> Filter {
        self.filter
    }

    /// Whether the LOD comes from gradients.
    pub fn uses_gradients(&self) -> bool {
        self.lod.source == SOURCE_GRADIENTS
    }
}

fn next_up(x: f32) -> f32 {
    if x.is_finite() {
        f32::from_bits(if x >= 0.0 {
            x.to_bits() + 1
        } else {
            x.to_bits() - 1
        })
    } else {
        x
    }
}

fn next_down(x: f32) -> f32 {
    -next_up(-x)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::lod::{SOURCE_EXPLICIT, SOURCE_GRADIENTS};
    use crate::params::sampler::{Convention, Origin, Wrap};
    use crate::texture::Format;

    fn setup(mipmap: Mipmap, source: u32) -> (Vec<Texture2D>, SamplerParams, LodParams) {
        let tex = Texture2D::random(16, 8, Format::Rgba8, 3).unwrap();
        let chain = chain(&tex, 5).unwrap();
        let p = SamplerParams::new(
            Filter::Linear,
            [Wrap::Repeat; 3],
            Convention::Center,
            Origin::UpperLeft,
        )
        .with_subtexel_bits(8);
        (chain, p, LodParams::new(mipmap, 5, source))
    }

    #[test]
    fn explicit_lod_at_a_level_is_that_level() {
        let (chain, p, lod) = setup(Mipmap::Linear, SOURCE_EXPLICIT);
        let r = LodReference::new(&chain, &p, &lod).unwrap();
        let prec = Precision::f32_sampler(&p, 2);
        let one = Reference::new(&chain[2], 2, &p).unwrap();
        let s = r.sample([0.3, 0.6], LodInput::Lod(2.0), Freedom::Glsl, &prec);
        let want = one.value([0.3, 0.6, 0.0]).map(|c| c as f32);
        assert_eq!(s.value, want);
        assert_eq!(s.candidates, vec![want]);
        // Level 2's bounds hold it, level 1's value lies outside them for this texture.
        let l1 = Reference::new(&chain[1], 2, &p)
            .unwrap()
            .value([0.3, 0.6, 0.0]);
        assert!(
            (0..4).any(|c| l1[c] < s.lo[c] || l1[c] > s.hi[c]),
            "{l1:?} {s:?}"
        );
    }

    #[test]
    fn gradients_pick_the_level_of_the_footprint() {
        let (chain, p, lod) = setup(Mipmap::Nearest, SOURCE_GRADIENTS);
        let r = LodReference::new(&chain, &p, &lod).unwrap();
        let prec = Precision::f32_sampler(&p, 2);
        // 4 texels per pixel along u on 16 wide: lambda 2.
        let s = r.sample(
            [0.3, 0.6],
            LodInput::Grad([0.25, 0.0, 0.0, 0.125]),
            Freedom::Glsl,
            &prec,
        );
        let want = Reference::new(&chain[2], 2, &p)
            .unwrap()
            .value([0.3, 0.6, 0.0])
            .map(|c| c as f32);
        assert_eq!(s.value, want);
    }
}
