//! The sampler description shared by 2D and 3D sampling, by the GLSL sampler
//! (`shaders/common/sampler.glsl`, as push constants and as `#define`s) and by the CPU
//! reference (`src/reference/sampler.rs`).
//!
//! # Arithmetic both sides agree on
//!
//! f32 and integers only (no fp64: absent on many GPUs, 1/64 rate on consumer NVIDIA ones).
//! Every rounded step is an f32 add, subtract or multiply, which Vulkan rounds correctly (round
//! to nearest even); the shader marks them `precise` (no contraction into a fused multiply-add)
//! and the reference performs the same f32 operations in the same order, so both get the same
//! bits. No division or transcendental function (2.5 ulps and worse in Vulkan) takes part.
//!
//! Position, per axis, from the f32 coordinate `s` on `n` texels: `s` splits exactly into
//! `K = floor(s)` and `f = s - K` (exact); `r = f * n` (one rounding; `r` in `[0, n]`). With
//! the lower-left origin the v axis reads `(1 - t) * n`, that is `K = -floor(t)` and
//! `r = n - f * n` (one more rounding). The texel-space position is `K * n + r`: the period
//! count `K` is exact at any magnitude, and `r` is within two roundings of a value at most
//! `n`, however large `|s|` is. There is no position limit: beyond `|s| = 2^24` an f32 has no
//! fraction bits, `f = 0`, and the position `K * n` is exact. The centre convention filters at
//! `p = r - 0.5`, the corner convention (the seed's formula) at `p = r`; `i0 = floor(p)`,
//! `alpha = p - i0`; the first tap is `K * n + i0` (`i0 - 1` for bicubic). Nearest reads texel
//! `K * n + floor(r)` in both conventions (the seed's `i = floor(u * nx)`). In all, `alpha`'s
//! position is off the exact `s * n` by at most 4 roundings of values at most `n` (2 ulps of
//! `n`).
//!
//! Wrapping works on the integer index: what a wrap mode reads of `K` is reduced first (repeat:
//! nothing; mirrored repeat: its parity, exact in f32; the clamps: `K` clamped to +-16 periods,
//! beyond which every tap clamps, or reads the border, alike), then the index is wrapped with
//! integer adds and compares (no division).
//!
//! Weights, per axis, from `alpha`, in f32, written exactly as evaluated (left to right, each
//! operation rounded, no fused multiply-add):
//! - linear: `(1 - alpha, alpha)`;
//! - hermite (the seed's `3a^2 - 2a^3`): `h = alpha * alpha * (3 - 2 * alpha)`, `(1 - h, h)`;
//! - bicubic (Catmull-Rom, taps `i0 - 1 .. i0 + 2`):
//!   `w0 = ((-0.5 * a + 1) * a - 0.5) * a`, `w2 = ((-1.5 * a + 2) * a + 0.5) * a`,
//!   `w3 = (0.5 * a - 0.5) * a * a`, `w1 = 1 - w0 - w2 - w3`.
//!
//! With `subtexel_bits = N > 0` the weights are fixed point: `k = floor(w * 2^N + 0.5)` for
//! every weight but one (linear/hermite round the second tap's weight and give the first
//! `2^N - k1`; bicubic rounds `w0`, `w2`, `w3` and gives `w1` the rest), so they sum to exactly
//! one. For linear filtering this is rounding `alpha` to N bits (half up), what a device with
//! `subTexelPrecisionBits = N` does. Unorm8 texels are then summed as integers and normalised
//! once: the result is `acc / (255 * 2^(N * dims))` correctly rounded to f32, computed from
//! integers alone on the GPU.
//!
//! Non-finite coordinates (NaN, +-inf on any axis) return transparent black `(0, 0, 0, 0)` in
//! every mode, without reading a texel.

use std::fmt;
use std::str::FromStr;

use anyhow::{bail, Result};
use bytemuck::{Pod, Zeroable};

/// The grid tiles and blocks compare unwrapped first-tap indices as 32-bit integers: the host
/// uses them only where every texel-space position is below this (2^22) in magnitude. Per
/// sample there is no limit (see the module docs).
pub const POSITION_LIMIT: f64 = 4_194_304.0;

/// Largest supported fixed-point weight precision: integer accumulation of RGBA8 texels stays
/// at most 255 * 2^24 (3D), what the GPU's exact normalisation takes.
pub const MAX_SUBTEXEL_BITS: u32 = 8;

/// Filter codes (`SamplerParams::filter`, the GLSL `FILTER` define).
pub const FILTER_NEAREST: u32 = 0;
/// Bilinear in 2D, trilinear in 3D.
pub const FILTER_LINEAR: u32 = 1;
/// The seed's Hermite weights `3a^2 - 2a^3`.
pub const FILTER_HERMITE: u32 = 2;
/// Catmull-Rom bicubic, 4 taps per axis (2D only).
pub const FILTER_BICUBIC: u32 = 3;

/// Wrap codes (`SamplerParams::wrap`, the GLSL `WRAP_U/V/W` defines), Vulkan's order.
pub const WRAP_REPEAT: u32 = 0;
/// `VK_SAMPLER_ADDRESS_MODE_MIRRORED_REPEAT`.
pub const WRAP_MIRRORED_REPEAT: u32 = 1;
/// `VK_SAMPLER_ADDRESS_MODE_CLAMP_TO_EDGE`.
pub const WRAP_CLAMP_TO_EDGE: u32 = 2;
/// `VK_SAMPLER_ADDRESS_MODE_CLAMP_TO_BORDER`.
pub const WRAP_CLAMP_TO_BORDER: u32 = 3;
/// `VK_SAMPLER_ADDRESS_MODE_MIRROR_CLAMP_TO_EDGE`.
pub const WRAP_MIRROR_CLAMP_TO_EDGE: u32 = 4;

/// Texel convention codes: texel centres at half-integers (Vulkan).
pub const CONVENTION_CENTER: u32 = 0;
/// The seed's bilinear formula: texel `i` at its corner, `alpha = frac(u * n)`.
pub const CONVENTION_CORNER: u32 = 1;

/// Origin codes: v = 0 is the first row in memory (Vulkan, the top row of an image file).
pub const ORIGIN_UPPER_LEFT: u32 = 0;
/// The seed: (0, 0) is the lower-left corner of the image.
pub const ORIGIN_LOWER_LEFT: u32 = 1;

/// The sampler description: 48 bytes, std430 / push-constant compatible.
///
/// GLSL mirror (`shaders/common/sampler.glsl`): `vec4 border; uint filter, convention, origin,
/// subtexel_bits; uvec4 wrap;`.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct SamplerParams {
    /// Border colour for clamp-to-border, linear RGBA (never sRGB-decoded).
    pub border: [f32; 4],
    /// One of the `FILTER_*` codes.
    pub filter: u32,
    /// One of the `CONVENTION_*` codes.
    pub convention: u32,
    /// One of the `ORIGIN_*` codes.
    pub origin: u32,
    /// 0: exact float weights; 1..=8: weights in that many fraction bits.
    pub subtexel_bits: u32,
    /// Wrap code per axis u, v, w (the fourth is padding, kept 0).
    pub wrap: [u32; 4],
}

const _: () = assert!(std::mem::size_of::<SamplerParams>() == 48);

impl Default for SamplerParams {
    fn default() -> Self {
        Self {
            border: [0.0; 4],
            filter: FILTER_LINEAR,
            convention: CONVENTION_CENTER,
            origin: ORIGIN_UPPER_LEFT,
            subtexel_bits: 0,
            wrap: [WRAP_REPEAT; 4],
        }
    }
}

impl SamplerParams {
    /// Builds a sampler description from typed parts (border transparent black).
    pub fn new(filter: Filter, wrap: [Wrap; 3], convention: Convention, origin: Origin) -> Self {
        Self {
            border: [0.0; 4],
            filter: filter as u32,
            convention: convention as u32,
            origin: origin as u32,
            subtexel_bits: 0,
            wrap: [wrap[0] as u32, wrap[1] as u32, wrap[2] as u32, 0],
        }
    }

    /// Returns a copy with `N`-bit fixed-point weights (0 = exact).
    pub fn with_subtexel_bits(mut self, bits: u32) -> Self {
        self.subtexel_bits = bits;
        self
    }

    /// Returns a copy with the given border colour.
    pub fn with_border(mut self, border: [f32; 4]) -> Self {
        self.border = border;
        self
    }

    /// The filter, or an error for an unknown code.
    pub fn filter(&self) -> Result<Filter> {
        Filter::from_code(self.filter)
    }

    /// The wrap mode of `axis` (0 = u, 1 = v, 2 = w).
    pub fn wrap(&self, axis: usize) -> Result<Wrap> {
        Wrap::from_code(self.wrap[axis])
    }

    /// The texel convention.
    pub fn convention(&self) -> Result<Convention> {
        match self.convention {
            CONVENTION_CENTER => Ok(Convention::Center),
            CONVENTION_CORNER => Ok(Convention::Corner),
            c => bail!("unknown texel convention code {c}"),
        }
    }

    /// The uv origin.
    pub fn origin(&self) -> Result<Origin> {
        match self.origin {
            ORIGIN_UPPER_LEFT => Ok(Origin::UpperLeft),
            ORIGIN_LOWER_LEFT => Ok(Origin::LowerLeft),
            c => bail!("unknown origin code {c}"),
        }
    }

    /// Checks every code and the sub-texel bits for a sampler of `dims` axes (2 or 3).
    pub fn validate(&self, dims: usize) -> Result<()> {
        let filter = self.filter()?;
        if dims == 3 && filter == Filter::Bicubic {
            bail!("filter bicubic is 2D only (3D has nearest, trilinear, hermite)");
        }
        for axis in 0..dims {
            self.wrap(axis)?;
        }
        self.convention()?;
        self.origin()?;
        if self.subtexel_bits > MAX_SUBTEXEL_BITS {
            bail!(
                "sub-texel bits {} out of range: 0 (exact) or 1..={MAX_SUBTEXEL_BITS}",
                self.subtexel_bits
            );
        }
        if self.border.iter().any(|c| !c.is_finite()) {
            bail!("border colour {:?} is not finite", self.border);
        }
        Ok(())
    }

    /// `#define`s that specialise the GLSL sampler to this description (all but the border).
    pub fn defines(&self, dims: usize) -> Vec<(String, String)> {
        let mut d = vec![
            ("FILTER".to_string(), self.filter.to_string()),
            ("CONVENTION".to_string(), self.convention.to_string()),
            ("ORIGIN".to_string(), self.origin.to_string()),
            ("SUBTEXEL_BITS".to_string(), self.subtexel_bits.to_string()),
        ];
        for (axis, name) in ["WRAP_U", "WRAP_V", "WRAP_W"].iter().enumerate().take(dims) {
            d.push((name.to_string(), self.wrap[axis].to_string()));
        }
        d
    }

    /// A short label such as `bilinear/repeat,clamp-to-edge/center/upper-left/exact`.
    pub fn label(&self, dims: usize) -> String {
        let filter = self
            .filter()
            .map(|f| f.name(dims).to_string())
            .unwrap_or_else(|_| format!("filter{}", self.filter));
        let wraps: Vec<String> = (0..dims)
            .map(|a| {
                self.wrap(a)
                    .map(|w| w.to_string())
                    .unwrap_or_else(|_| format!("wrap{}", self.wrap[a]))
            })
            .collect();
        let conv = self.convention().map(|c| c.to_string()).unwrap_or_default();
        let origin = self.origin().map(|o| o.to_string()).unwrap_or_default();
        let bits = if self.subtexel_bits == 0 {
            "exact".to_string()
        } else {
            format!("{}bit", self.subtexel_bits)
        };
        format!("{filter}/{}/{conv}/{origin}/{bits}", wraps.join(","))
    }
}

/// Texture filter.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Filter {
    /// Nearest texel, `i = floor(u * n)`.
    Nearest = 0,
    /// Bilinear (2D) / trilinear (3D).
    Linear = 1,
    /// Hermite (smoothstep) weights.
    Hermite = 2,
    /// Catmull-Rom bicubic (2D only).
    Bicubic = 3,
}

impl Filter {
    /// All filters, in code order.
    pub const ALL: [Filter; 4] = [
        Filter::Nearest,
        Filter::Linear,
        Filter::Hermite,
        Filter::Bicubic,
    ];

    /// The filter with this code.
    pub fn from_code(code: u32) -> Result<Self> {
        Self::ALL
            .get(code as usize)
            .copied()
            .ok_or_else(|| anyhow::anyhow!("unknown filter code {code}"))
    }

    /// Its name for a sampler of `dims` axes (`bilinear` in 2D, `trilinear` in 3D).
    pub fn name(self, dims: usize) -> &'static str {
        match self {
            Filter::Nearest => "nearest",
            Filter::Linear if dims == 3 => "trilinear",
            Filter::Linear => "bilinear",
            Filter::Hermite => "hermite",
            Filter::Bicubic => "bicubic",
        }
    }

    /// Taps per axis.
    pub fn taps(self) -> usize {
        match self {
            Filter::Nearest => 1,
            Filter::Linear | Filter::Hermite => 2,
            Filter::Bicubic => 4,
        }
    }
}

impl FromStr for Filter {
    type Err = anyhow::Error;
    fn from_str(s: &str) -> Result<Self> {
        Ok(match s {
            "nearest" => Filter::Nearest,
            "bilinear" | "trilinear" | "linear" => Filter::Linear,
            "hermite" => Filter::Hermite,
            "bicubic" | "catmull-rom" => Filter::Bicubic,
            _ => bail!(
                "unknown filter {s:?}: expected nearest, bilinear (trilinear), hermite or bicubic"
            ),
        })
    }
}

/// Wrap (address) mode of one axis.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Wrap {
    /// `i mod n`.
    Repeat = 0,
    /// `(n - 1) - mirror((i mod 2n) - n)`.
    MirroredRepeat = 1,
    /// `clamp(i, 0, n - 1)`.
    ClampToEdge = 2,
    /// Outside `[0, n)` reads the border colour.
    ClampToBorder = 3,
    /// `clamp(mirror(i), 0, n - 1)`.
    MirrorClampToEdge = 4,
}

impl Wrap {
    /// All wrap modes, in code order.
    pub const ALL: [Wrap; 5] = [
        Wrap::Repeat,
        Wrap::MirroredRepeat,
        Wrap::ClampToEdge,
        Wrap::ClampToBorder,
        Wrap::MirrorClampToEdge,
    ];

    /// The wrap mode with this code.
    pub fn from_code(code: u32) -> Result<Self> {
        Self::ALL
            .get(code as usize)
            .copied()
            .ok_or_else(|| anyhow::anyhow!("unknown wrap code {code}"))
    }

    /// The command-line name.
    pub fn name(self) -> &'static str {
        match self {
            Wrap::Repeat => "repeat",
            Wrap::MirroredRepeat => "mirrored-repeat",
            Wrap::ClampToEdge => "clamp-to-edge",
            Wrap::ClampToBorder => "clamp-to-border",
            Wrap::MirrorClampToEdge => "mirror-clamp-to-edge",
        }
    }
}

impl fmt::Display for Wrap {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Wrap {
    type Err = anyhow::Error;
    fn from_str(s: &str) -> Result<Self> {
        Self::ALL
            .iter()
            .copied()
            .find(|w| w.name() == s)
            .ok_or_else(|| {
                anyhow::anyhow!(
                    "unknown wrap mode {s:?}: expected repeat, mirrored-repeat, clamp-to-edge, \
                     clamp-to-border or mirror-clamp-to-edge"
                )
            })
    }
}

/// Parses `W` or `W,W[,W]` into one wrap mode per axis (a single mode applies to all axes).
pub fn parse_wraps(s: &str, dims: usize) -> Result<[Wrap; 3]> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    let modes: Vec<Wrap> = parts.iter().map(|p| p.parse()).collect::<Result<_>>()?;
    match modes.len() {
        1 => Ok([modes[0]; 3]),
        n if n == dims => {
            let mut out = [modes[0]; 3];
            out[..n].copy_from_slice(&modes);
            Ok(out)
        }
        n => bail!("--wrap {s:?}: expected 1 or {dims} comma-separated modes, found {n}"),
    }
}

/// Where texel `i` sits in texture space.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Convention {
    /// Vulkan: texel centres at `i + 0.5`, `i0 = floor(u * n - 0.5)`.
    Center = 0,
    /// The seed's bilinear formula: `i0 = floor(u * n)`, `alpha = frac(u * n)`.
    Corner = 1,
}

impl fmt::Display for Convention {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Convention::Center => "center",
            Convention::Corner => "corner",
        })
    }
}

impl FromStr for Convention {
    type Err = anyhow::Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "center" | "centre" => Ok(Convention::Center),
            "corner" => Ok(Convention::Corner),
            _ => bail!("unknown texel convention {s:?}: expected center or corner"),
        }
    }
}

/// Where (0, 0) lies in the image.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Origin {
    /// Vulkan: v = 0 is the first row of the image file (its top).
    UpperLeft = 0,
    /// The seed: (0, 0) is the lower-left corner.
    LowerLeft = 1,
}

impl fmt::Display for Origin {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Origin::UpperLeft => "upper-left",
            Origin::LowerLeft => "lower-left",
        })
    }
}

impl FromStr for Origin {
    type Err = anyhow::Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "upper-left" => Ok(Origin::UpperLeft),
            "lower-left" => Ok(Origin::LowerLeft),
            _ => bail!("unknown origin {s:?}: expected upper-left or lower-left"),
        }
    }
}

/// Parses a border colour: `transparent-black`, `opaque-black`, `opaque-white` or `R,G,B,A`.
pub fn parse_border(s: &str) -> Result<[f32; 4]> {
    match s {
        "transparent-black" => return Ok([0.0, 0.0, 0.0, 0.0]),
        "opaque-black" => return Ok([0.0, 0.0, 0.0, 1.0]),
        "opaque-white" => return Ok([1.0, 1.0, 1.0, 1.0]),
        _ => {}
    }
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    if parts.len() != 4 {
        bail!("--border {s:?}: expected transparent-black, opaque-black, opaque-white or R,G,B,A");
    }
    let mut out = [0f32; 4];
    for (o, p) in out.iter_mut().zip(&parts) {
        let v: f32 = p
            .parse()
            .map_err(|_| anyhow::anyhow!("--border {s:?}: {p:?} is not a number"))?;
        if !v.is_finite() {
            bail!("--border {s:?}: {p:?} is not finite");
        }
        *o = v;
    }
    Ok(out)
}

/// The Vulkan predefined border colour equal to `border`, if there is one.
pub fn predefined_border_name(border: [f32; 4]) -> Option<&'static str> {
    match border {
        [0.0, 0.0, 0.0, 0.0] => Some("transparent-black"),
        [0.0, 0.0, 0.0, 1.0] => Some("opaque-black"),
        [1.0, 1.0, 1.0, 1.0] => Some("opaque-white"),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_bad_names_are_named() {
        for w in Wrap::ALL {
            assert_eq!(w.name().parse::<Wrap>().unwrap(), w);
        }
        let err = "wobble".parse::<Wrap>().unwrap_err().to_string();
        assert!(err.contains("wobble"), "{err}");
        assert!("sharp".parse::<Filter>().is_err());
        assert_eq!(
            parse_wraps("repeat,clamp-to-edge", 2).unwrap()[..2],
            [Wrap::Repeat, Wrap::ClampToEdge]
        );
        assert!(parse_wraps("repeat,repeat,repeat", 2).is_err());
        assert_eq!(parse_border("opaque-white").unwrap(), [1.0; 4]);
        assert_eq!(parse_border("0.5,0,1,1").unwrap(), [0.5, 0.0, 1.0, 1.0]);
        assert!(parse_border("0.5,0,1").is_err());
    }

    #[test]
    fn validate_rejects_bad_codes() {
        let mut p = SamplerParams::default();
        assert!(p.validate(2).is_ok());
        p.subtexel_bits = 9;
        assert!(p.validate(2).is_err());
        p.subtexel_bits = 8;
        p.wrap[1] = 7;
        assert!(p.validate(2).is_err());
        let cubic3d = SamplerParams {
            filter: FILTER_BICUBIC,
            ..Default::default()
        };
        assert!(cubic3d.validate(3).is_err());
        assert!(cubic3d.validate(2).is_ok());
    }
}
