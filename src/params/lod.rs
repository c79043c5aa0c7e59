//! Level-of-detail sampling across mip levels (`shaders/common/lod.glsl`, included by
//! `sample2d.comp` and `volume.comp` with `LOD` defined; the drivers `sample2d_driver.comp` and
//! `volume_driver.comp`; `src/reference/lod.rs`): the LOD description both sides share, and the
//! f32 steps of level selection, written once here and mirrored in GLSL, for 2D images and
//! volumes alike.
//!
//! # The arithmetic (Vulkan, chapter Textures, "Scale Factor and Level of Detail")
//!
//! The LOD source is an explicit `lod` per sample (`textureLod`: `lambda_base = lod`) or the
//! gradients `(du/dx, dv/dx, du/dy, dv/dy)` in normalised units per pixel (`textureGrad`).
//! From gradients, in correctly rounded f32 steps marked `precise` in GLSL:
//! `m_ux = du/dx * w`, `m_vx = dv/dx * h` (and y alike), `Px = m_ux^2 + m_vx^2`,
//! `Py = m_uy^2 + m_vy^2` (a volume adds `+ m_wx^2`, `+ m_wy^2`, in that order: the spec's 3D
//! `rho`, [`footprint_p`]). The sampler uses the spec's *ideal* `rho = sqrt(P)` (no `max` or
//! sum approximation) without taking a square root: `lambda = 0.5 * log2(P)`, so the only
//! inexact step is `log2`, which Vulkan bounds (3 ulp, or 2^-21 absolute in [0.5, 2]).
//! Anisotropy `N` (1..16; 2D images and volumes alike): `Pmax = max(Px, Py)`, `Pmin = min`; the probe count is
//! `ceil(eta)`, `eta = min(rho_max / rho_min, N)`, found without a division as the least `k`
//! with `k^2 * Pmin >= Pmax` (at most `N`); `lambda = 0.5 * log2(max(Pmin, Pmax / N^2))`,
//! i.e. `log2(rho_max / eta)` (`1 / N^2` is an f32 the host computes). `P = 0` gives
//! `lambda = -64` (magnified).
//!
//! Then `l = clamp(lambda + bias, min_lod, max_lod)`, `d = clamp(l, 0, levels - 1)` (f32,
//! exact but for the add). Mip nearest reads level `floor(d + 0.5)` (the spec allows it and
//! `ceil(d + 0.5) - 1`); mip linear reads `floor(d)` and the next (clamped to the chain) with
//! `delta = d - floor(d)` (exact), kept to `mip_bits` fraction bits
//! (`floor(delta * 2^b + 0.5) * 2^-b`; 0: unquantised), and combines the two levels' values as
//! `a * (1 - delta) + b * delta` in f32. `--mipmap none` reads level 0 only.
//!
//! Anisotropic probes lie along the major axis's gradient `g` (x's when `Px >= Py`): probe
//! `i = 1..=k` at `uv + g * (i * r(k + 1) - 0.5)` (f32, `r(j)` the f32 of `1 / j` from a table
//! the host supplies, so both sides use the same bits), each sampled at `lambda` as above, and
//! the result is `(sum of probes, in order) * r(k)`: the spec's
//! `1/N sum tau(u(x - 1/2 + i/(N+1)), ...)`.
//!
//! A NaN LOD (or gradient) gives transparent black, like a NaN coordinate.

use anyhow::{bail, ensure, Result};
use bytemuck::{Pod, Zeroable};

/// `--mipmap none`: the base level only.
pub const MIPMAP_NONE: u32 = 0;
/// `--mipmap nearest`: the nearest level.
pub const MIPMAP_NEAREST: u32 = 1;
/// `--mipmap linear`: the two nearest levels, weighted by `delta`.
pub const MIPMAP_LINEAR: u32 = 2;

/// LOD from an explicit value per sample (`textureLod`).
pub const SOURCE_EXPLICIT: u32 = 0;
/// LOD from gradients per sample (`textureGrad`; a grid view's are its steps).
pub const SOURCE_GRADIENTS: u32 = 1;

/// Largest `--anisotropy` (Vulkan's usual `maxSamplerAnisotropy`, lavapipe's).
pub const MAX_ANISOTROPY: u32 = 16;
/// Largest `--mip-bits` (`mipmapPrecisionBits`); 0 keeps `delta` unquantised.
pub const MAX_MIP_BITS: u32 = 8;
/// Largest `|--lod-bias|` (lavapipe's `maxSamplerLodBias`; the spec's minimum is 2).
pub const MAX_LOD_BIAS: f32 = 16.0;
/// `lambda` where `P = 0` (no footprint): magnified.
pub const LAMBDA_ZERO: f32 = -64.0;
/// Index of `r(0)` in the sampler-table buffer (after the 256 sRGB entries): `r(j)` is the
/// f32 of `1 / j` for `j` in `1..=MAX_ANISOTROPY + 1` (`r(0) = 0`).
pub const RCP_TABLE_OFFSET: usize = 256;

/// The LOD description: 12 words of the sampler's table buffer (the push constants are full).
///
/// GLSL mirror (`shaders/common/lod.glsl`, `LOD_WORD`): `uint mipmap, levels, source, mip_bits, anisotropy,
/// pad0, pad1, pad2; float bias, min_lod, max_lod, inv_aniso2;`.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct LodParams {
    /// One of the `MIPMAP_*` codes.
    pub mipmap: u32,
    /// Levels in the chain (at least 1).
    pub levels: u32,
    /// `SOURCE_EXPLICIT` or `SOURCE_GRADIENTS`.
    pub source: u32,
    /// `delta`'s fraction bits (`mipmapPrecisionBits`; 0: unquantised).
    pub mip_bits: u32,
    /// Maximum anisotropy `N` (1: isotropic).
    pub anisotropy: u32,
    /// Padding, kept 0.
    pub pad: [u32; 3],
    /// LOD bias (`mipLodBias`), added to `lambda`.
    pub bias: f32,
    /// `minLod`.
    pub min_lod: f32,
    /// `maxLod` (clamped to the chain by `d`'s clamp as well).
    pub max_lod: f32,
    /// The f32 of `1 / N^2`.
    pub inv_aniso2: f32,
}

const _: () = assert!(std::mem::size_of::<LodParams>() == 48);

impl Default for LodParams {
    fn default() -> Self {
        Self {
            mipmap: MIPMAP_NONE,
            levels: 1,
            source: SOURCE_EXPLICIT,
            mip_bits: 0,
            anisotropy: 1,
            pad: [0; 3],
            bias: 0.0,
            min_lod: 0.0,
            max_lod: 1000.0,
            inv_aniso2: 1.0,
        }
    }
}

/// The mip filter.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Mipmap {
    /// The base level only.
    None = 0,
    /// The nearest level.
    Nearest = 1,
    /// Linear between the two nearest levels.
    Linear = 2,
}

impl std::str::FromStr for Mipmap {
    type Err = anyhow::Error;
    fn from_str(s: &str) -> Result<Self> {
        Ok(match s {
            "none" => Mipmap::None,
            "nearest" => Mipmap::Nearest,
            "linear" => Mipmap::Linear,
            _ => bail!("unknown mipmap mode {s:?}: expected none, nearest or linear"),
        })
    }
}

impl std::fmt::Display for Mipmap {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Mipmap::None => "none",
            Mipmap::Nearest => "nearest",
            Mipmap::Linear => "linear",
        })
    }
}

impl LodParams {
    /// A description for `levels` levels with `mipmap`, the LOD from `source`.
    pub fn new(mipmap: Mipmap, levels: u32, source: u32) -> Self {
        Self {
            mipmap: mipmap as u32,
            levels,
            source,
            ..Self::default()
        }
    }

    /// Returns a copy with anisotropy `n` (and its `1 / n^2`).
    pub fn with_anisotropy(mut self, n: u32) -> Self {
        self.anisotropy = n;
        self.inv_aniso2 = (1.0 / (n as f64 * n as f64)) as f32;
        self
    }

    /// The mip filter.
    pub fn mipmap(&self) -> Result<Mipmap> {
        Ok(match self.mipmap {
            MIPMAP_NONE => Mipmap::None,
            MIPMAP_NEAREST => Mipmap::Nearest,
            MIPMAP_LINEAR => Mipmap::Linear,
            c => bail!("unknown mipmap code {c}"),
        })
    }

    /// Checks every field: levels at least 1, anisotropy 1..=16, finite bias (at most
    /// [`MAX_LOD_BIAS`]) and clamps (NaN or infinite clamps are refused: `maxLod` beyond the
    /// chain is a large finite number).
    pub fn validate(&self) -> Result<()> {
        self.mipmap()?;
        ensure!(self.levels >= 1, "levels {}: at least 1", self.levels);
        ensure!(
            (1..=MAX_ANISOTROPY).contains(&self.anisotropy),
            "anisotropy {}: expected 1 to {MAX_ANISOTROPY}",
            self.anisotropy
        );
        ensure!(
            self.source == SOURCE_EXPLICIT || self.source == SOURCE_GRADIENTS,
            "unknown LOD source code {}",
            self.source
        );
        ensure!(
            self.mip_bits <= MAX_MIP_BITS,
            "mip bits {}: expected 0 (unquantised) to {MAX_MIP_BITS}",
            self.mip_bits
        );
        ensure!(
            self.bias.is_finite() && self.bias.abs() <= MAX_LOD_BIAS,
            "LOD bias {}: must be finite and at most {MAX_LOD_BIAS} in magnitude",
            self.bias
        );
        ensure!(
            self.min_lod.is_finite() && self.max_lod.is_finite(),
            "LOD clamp [{}, {}]: must be finite",
            self.min_lod,
            self.max_lod
        );
        ensure!(
            self.min_lod <= self.max_lod,
            "min LOD {} above max LOD {}",
            self.min_lod,
            self.max_lod
        );
        ensure!(
            self.anisotropy == 1 || self.source == SOURCE_GRADIENTS,
            "anisotropy needs gradients (an explicit LOD has no footprint)"
        );
        Ok(())
    }

    /// `#define`s that specialise the GLSL sampler (all but the numbers).
    pub fn defines(&self) -> Vec<(String, String)> {
        let mut d = vec![
            ("LOD".to_string(), "1".to_string()),
            ("MIPMAP".to_string(), self.mipmap.to_string()),
            ("LOD_SOURCE".to_string(), self.source.to_string()),
            ("MIP_BITS".to_string(), self.mip_bits.to_string()),
        ];
        if self.anisotropy > 1 {
            d.push(("ANISO".to_string(), self.anisotropy.to_string()));
        }
        d
    }

    /// A short label such as `linear/grad/aniso4/bias0.5/4bit`.
    pub fn label(&self) -> String {
        let m = self.mipmap().map(|m| m.to_string()).unwrap_or_default();
        let s = if self.source == SOURCE_GRADIENTS {
            "grad"
        } else {
            "lod"
        };
        let mut l = format!("mip-{m}/{s}");
        if self.anisotropy > 1 {
            l += &format!("/aniso{}", self.anisotropy);
        }
        if self.bias != 0.0 {
            l += &format!("/bias{}", self.bias);
        }
        if self.min_lod != 0.0 || self.max_lod < self.levels as f32 {
            l += &format!("/clamp{},{}", self.min_lod, self.max_lod);
        }
        if self.mip_bits > 0 {
            l += &format!("/{}bit", self.mip_bits);
        }
        l
    }
}

/// `r(j)`: the f32 of `1 / j` (`r(0) = 0`), for `j` in `0..=MAX_ANISOTROPY + 1`.
pub fn rcp_table() -> Vec<f32> {
    (0..=MAX_ANISOTROPY + 1)
        .map(|j| if j == 0 { 0.0 } else { (1.0 / j as f64) as f32 })
        .collect()
}

/// The footprint of one gradient sample, in f32 as the shader computes it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Footprint {
    /// `max(Px, Py)`.
    pub p_max: f32,
    /// `min(Px, Py)`.
    pub p_min: f32,
    /// The argument of `log2`: `max(Pmin, Pmax / N^2)` (`Pmax` when isotropic).
    pub q: f32,
    /// Probes along the major axis (1 when isotropic).
    pub probes: u32,
    /// The major axis's gradient in normalised units (2D: w component 0).
    pub major: [f32; 3],
}

/// The squared footprint lengths `(Px, Py)` of gradients `gx = d(uvw)/dx`, `gy = d(uvw)/dy`
/// on a `size` base level of `dims` axes, in f32 as the shader computes them:
/// `Px = m_ux^2 + m_vx^2`, then `+ m_wx^2` in 3D (the spec's ideal `rho^2`).
pub fn footprint_p(gx: [f32; 3], gy: [f32; 3], size: [u32; 3], dims: usize) -> (f32, f32) {
    let p = |g: [f32; 3]| {
        let m: [f32; 3] = std::array::from_fn(|a| g[a] * size[a] as f32);
        let p2 = m[0] * m[0] + m[1] * m[1];
        if dims == 3 {
            p2 + m[2] * m[2]
        } else {
            p2
        }
    };
    (p(gx), p(gy))
}

/// The footprint of gradients `gx = d(uvw)/dx`, `gy = d(uvw)/dy` (2D: w components 0) on a
/// `size` base level of `dims` axes: `Px`, `Py` from [`footprint_p`], the major axis x's when
/// `Px >= Py`, the probe count and `q` as the module describes, for 2D images and volumes alike.
pub fn footprint(
    gx: [f32; 3],
    gy: [f32; 3],
    size: [u32; 3],
    dims: usize,
    lod: &LodParams,
) -> Footprint {
    let (px, py) = footprint_p(gx, gy, size, dims);
    let x_major = px >= py;
    let (p_max, p_min) = if x_major { (px, py) } else { (py, px) };
    let major = if x_major { gx } else { gy };
    let mut probes = 1;
    let mut q = p_max;
    if lod.anisotropy > 1 {
        for k in 1..lod.anisotropy {
            if ((k * k) as f32) * p_min < p_max {
                probes = k + 1;
            }
        }
        q = p_min.max(p_max * lod.inv_aniso2);
    }
    Footprint {
        p_max,
        p_min,
        q,
        probes,
        major,
    }
}

/// `lambda` of a footprint argument `q` computed exactly (f64 `log2`, the value the GLSL's
/// `0.5 * log2(q)` approximates; `LAMBDA_ZERO` for `q = 0`).
pub fn lambda_of(q: f32) -> f64 {
    if q > 0.0 {
        0.5 * (q as f64).log2()
    } else if q.is_nan() {
        f64::NAN
    } else {
        LAMBDA_ZERO as f64
    }
}

/// The GLSL's `log2` error bound for `lambda = 0.5 * log2(q)`: Vulkan allows 3 ulp of the
/// result outside [0.5, 2] and 2^-21 absolute inside; the halving is exact. Over
/// `|log2 q| < 256` the larger is 3 ulp of 256 (2^-14), taken as the bound everywhere, plus
/// the f32 rounding of the result.
pub const LOG2_ERROR: f64 = 3.0 / 16384.0;

/// Which levels and weight one `lambda` (an f32, as the shader holds it) selects.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Selection {
    /// The first level read.
    pub level: u32,
    /// The second level (mip linear; equal to `level` otherwise or at the end of the chain).
    pub next: u32,
    /// The second level's weight (0 unless mip linear).
    pub delta: f32,
}

/// The level selection of `lambda` under `lod`, in the shader's f32 steps.
pub fn select(lambda: f32, lod: &LodParams) -> Selection {
    let top = (lod.levels - 1) as f32;
    let l = (lambda + lod.bias).clamp(lod.min_lod, lod.max_lod);
    let d = l.clamp(0.0, top);
    match lod.mipmap().unwrap_or(Mipmap::None) {
        Mipmap::None => Selection {
            level: 0,
            next: 0,
            delta: 0.0,
        },
        Mipmap::Nearest => {
            let k = (d + 0.5).floor() as u32;
            Selection {
                level: k,
                next: k,
                delta: 0.0,
            }
        }
        Mipmap::Linear => {
            let hi = d.floor();
            let mut delta = d - hi;
            if lod.mip_bits > 0 {
                let s = (1u32 << lod.mip_bits) as f32;
                delta = (delta * s + 0.5).floor() * (1.0 / s);
            }
            let k = hi as u32;
            Selection {
                level: k,
                next: (k + 1).min(lod.levels - 1),
                delta,
            }
        }
    }
}

/// The trilinear combination `a * (1 - delta) + b * delta`, in the shader's f32 steps.
pub fn combine(a: [f32; 4], b: [f32; 4], delta: f32) -> [f32; 4] {
    let wa = 1.0 - delta;
    std::array::from_fn(|c| a[c] * wa + b[c] * delta)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn selection_follows_the_spec() {
        let lod = LodParams::new(Mipmap::Linear, 4, SOURCE_EXPLICIT);
        assert_eq!(
            select(1.25, &lod),
            Selection {
                level: 1,
                next: 2,
                delta: 0.25
            }
        );
        // Clamped to the chain: level 3 alone.
        assert_eq!(
            select(7.0, &lod),
            Selection {
                level: 3,
                next: 3,
                delta: 0.0
            }
        );
        assert_eq!(select(-2.0, &lod).level, 0);
        let q = LodParams { mip_bits: 2, ..lod };
        assert_eq!(select(1.3, &q).delta, 0.25);
        let n = LodParams::new(Mipmap::Nearest, 4, SOURCE_EXPLICIT);
        assert_eq!(select(1.5, &n).level, 2);
        assert_eq!(select(1.49, &n).level, 1);
        let c = LodParams {
            bias: 1.0,
            max_lod: 1.5,
            ..lod
        };
        assert_eq!(
            select(0.25, &c),
            Selection {
                level: 1,
                next: 2,
                delta: 0.25
            }
        );
        assert_eq!(
            select(3.0, &c),
            Selection {
                level: 1,
                next: 2,
                delta: 0.5
            }
        );
    }

    #[test]
    fn anisotropic_footprint_counts_probes_without_division() {
        let lod = LodParams::new(Mipmap::Linear, 8, SOURCE_GRADIENTS).with_anisotropy(4);
        // 3:1 footprint on 64x64: rho 12 and 4 texels, 3 probes at lambda log2(4) = 2.
        let sz = [64, 64, 1];
        let f = footprint([12.0 / 64.0, 0.0, 0.0], [0.0, 4.0 / 64.0, 0.0], sz, 2, &lod);
        assert_eq!(f.probes, 3);
        assert_eq!(lambda_of(f.q), 2.0);
        // 8:1 clamps at 4 probes, lambda log2(rho_max / 4).
        let f = footprint([0.0, 1.0 / 64.0, 0.0], [8.0 / 64.0, 0.0, 0.0], sz, 2, &lod);
        assert_eq!((f.probes, f.major), (4, [8.0 / 64.0, 0.0, 0.0]));
        assert_eq!(lambda_of(f.q), 1.0);
        // A volume: the w terms count. x spans (3, 0, 4) texels (rho 5) on 16x16x32, y one
        // texel along v: 4 probes (5:1 clamped), the major axis x's with its w component.
        let (gx, gy) = ([3.0 / 16.0, 0.0, 4.0 / 32.0], [0.0, 1.0 / 16.0, 0.0]);
        let f = footprint(gx, gy, [16, 16, 32], 3, &lod);
        assert_eq!((f.p_max, f.p_min, f.probes, f.major), (25.0, 1.0, 4, gx));
        // The same gradients read as 2D drop w: 3:1, 3 probes.
        assert_eq!(footprint(gx, gy, [16, 16, 32], 2, &lod).probes, 3);
        assert!(LodParams {
            anisotropy: 17,
            ..lod
        }
        .validate()
        .is_err());
        assert!(LodParams {
            bias: f32::NAN,
            ..lod
        }
        .validate()
        .is_err());
        assert!(LodParams {
            max_lod: f32::INFINITY,
            ..lod
        }
        .validate()
        .is_err());
    }
}
