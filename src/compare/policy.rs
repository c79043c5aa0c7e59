//! What a Vulkan driver's fixed-function results are held to, per driver: the bounds on its
//! rasterizer's depth and attribute interpolation and on its sampler's LOD, in one place.
//!
//! Vulkan leaves the precision of interpolation and of the LOD computation to the
//! implementation, so these are counts of a known implementation's arithmetic, not spec
//! guarantees. The policy is chosen by the device's `VkDriverId` ([`DriverPolicy::for_driver`]):
//! lavapipe and SwiftShader have their own; any other driver gets
//! [`DriverPolicy::spec_fallback`], derived from the spec's minimum limits and its
//! per-operation precision, looser than any known one.
//! The policy is plain data so a report can print it and a test can hold a driver to it.

/// `VK_DRIVER_ID_MESA_LLVMPIPE` (lavapipe), as a raw `VkDriverId`.
pub const DRIVER_ID_MESA_LLVMPIPE: u32 = 13;
/// `VK_DRIVER_ID_GOOGLE_SWIFTSHADER`, as a raw `VkDriverId`.
pub const DRIVER_ID_GOOGLE_SWIFTSHADER: u32 = 10;

use crate::params::sampler::{SamplerParams, Wrap};
use crate::reference::tolerance::lavapipe_path;
use crate::texture::Format;

/// lavapipe's freedom in `lambda` beyond `rho`'s approximation: its polynomial `log2` and its
/// LOD in 8-bit fixed point on the 8.8 path, one 256th of a level.
pub const LAVAPIPE_LAMBDA_SLACK: f64 = 1.0 / 256.0;

/// SwiftShader's freedom in `lambda` beyond `rho`'s approximation. Its `computeLod2D` and
/// `computeLod3D` (src/Pipeline/SamplerCore.cpp) take `log2sqrt(rho^2)`: `rho^2` squared again,
/// its f32 bits read as an integer less the exponent bias, times `2^-25`. That is
/// `(e + m) / 4` for `rho^4 = 2^e (1 + m)`: the chord of `log2(1 + m)`, below it by up to
/// `-log2(ln 2) - 1/ln 2 + 1 = 0.0861` at `1 + m = 1/ln 2`, so `lambda` up to
/// `0.0861 / 4 = 0.0215` levels low, never high. The integer (about 2^30) rounds to f32 by up to
/// 64 units, `64 * 2^-25 = 2e-6` levels, and the squares by 2^-24 relative each, less still:
/// 0.0216 in all, rounded up to 0.022.
pub const SWIFTSHADER_LAMBDA_SLACK: f64 = 0.022;

/// `u = 2^-24`, the unit roundoff of f32.
const U: f64 = 1.0 / 16_777_216.0;

/// Which filtering path a driver's sampler takes, so that the bounds and the notes can name it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SamplerPaths {
    /// lavapipe: its AoS 8.8 fixed-point path for 8-bit unorm with repeat or clamp-to-edge on
    /// every axis (`reference::tolerance::lavapipe_path`), float32 otherwise; it blends two mip
    /// levels in 8-bit fixed point on the 8.8 path.
    Lavapipe,
    /// SwiftShader: 16-bit fixed point for 8-bit formats without a border on any axis
    /// (`sampleFilter`, SamplerCore.cpp; cube, compare, gather and unnormalized coordinates,
    /// which texmap does not use, need f32 too), `sampleFloatFilter` in f32 otherwise.
    SwiftShader,
    /// A driver whose paths are not known: it may blend the levels in the format's 8 bits on
    /// any path.
    Unknown,
}

/// The bounds a driver's graphics pipeline and `VkSampler` are held to.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DriverPolicy {
    /// Which policy this is, for reports.
    pub name: &'static str,
    /// Units of `u` in the driver's depth bound against the compute plane, times the plane's
    /// magnitude over the record (`reference::tolerance::driver_depth_bound`).
    pub depth_ulps: f64,
    /// Units of `u` in the driver's uv bound, times each attribute plane's magnitude
    /// (`reference::tolerance::driver_uv_error`).
    pub uv_ulps: f64,
    /// Units of `u` the Lambert factor of the driver's interpolated normal may be off by (its
    /// fragment stage's dot product and the product by the colour).
    pub lambert_ulps: f64,
    /// Levels the driver's `lambda` may be off beyond `rho`'s freedom (its `log2` and LOD
    /// arithmetic); `delta` is free within `2^-mipmapPrecisionBits` separately.
    pub lambda_slack: f64,
    /// Why [`Self::lambda_slack`] is what it is, for notes.
    pub lambda_why: &'static str,
    /// How much more than its filtering bounds a mip-linear sample may be off where the driver
    /// blends the two levels in fixed point ([`Self::mip_lerp_slack`]).
    pub mip_lerp: f64,
    /// Which sampler paths the driver has.
    pub paths: SamplerPaths,
}

impl DriverPolicy {
    /// lavapipe (Mesa llvmpipe), counted from its code.
    ///
    /// - `depth_ulps` 32: the compute plane, 2 products and 2 sums (4u); the driver's inputs,
    ///   each vertex depth from the same plane in the same 4 steps (4u), times `w` and divided
    ///   by it again (LLVM's correctly rounded division: 2u); the driver's own plane from three
    ///   vertex depths: differences, the setup's products and the division by the area (about
    ///   8u of the setup's own terms, which cancel in a sliver); its evaluation at the centre,
    ///   from vertex 0 or from the framebuffer's origin (4u). 22u, rounded up to 32.
    /// - `uv_ulps` 32: the driver interpolates `P = sum b_i f_i q_i` and `Q = sum b_i q_i` and
    ///   divides. Its vertex inputs: `1/q` in the vertex stage (2.5 ulp), `x w` (1u), its own
    ///   `1/w` (2.5 ulp) and `f 1/w` (1u), about 11u; the setup about 8u (as for depth); the
    ///   evaluation 4u. 23u, rounded up to 32.
    /// - `lambert_ulps` 6: the dot product (5 roundings of terms at most 1) and the product by
    ///   the colour (1).
    /// - `lambda_slack` 1/256: a polynomial `log2`, and the LOD in 8-bit fixed point on its 8.8
    ///   path.
    /// - `mip_lerp_slack` 2/255 on the 8.8 path: it lerps the two levels in 8-bit fixed point
    ///   too (each level's value and the blend truncated once more).
    pub const LAVAPIPE: DriverPolicy = DriverPolicy {
        name: "lavapipe (MESA_LLVMPIPE)",
        depth_ulps: 32.0,
        uv_ulps: 32.0,
        lambert_ulps: 6.0,
        lambda_slack: LAVAPIPE_LAMBDA_SLACK,
        lambda_why: "lavapipe's polynomial log2, LOD in 8-bit fixed point on its 8.8 path",
        mip_lerp: 2.0 / 255.0,
        paths: SamplerPaths::Lavapipe,
    };

    /// SwiftShader (Subzero), from its code where texmap's cases showed a difference, the
    /// spec's minimums elsewhere.
    ///
    /// - `depth_ulps` 32, counted from its code (src/Pipeline/VertexRoutine.cpp,
    ///   SetupRoutine.cpp, PixelRoutine.cpp, src/Device/QuadRasterizer.cpp): each vertex depth
    ///   from the compute plane's 4 steps (4u), divided by `w` as `pos.z * (1.0f / w)` (two
    ///   correctly rounded steps, 2u); the setup's differences `z1 - z0`, `z2 - z0` (1u), the
    ///   area `x1 y2 - x2 y1` from positions on the 1/16 grid (exact as floats; two products and
    ///   a difference, 3u, which cancel in a sliver as lavapipe's do), `depthRange / area` (1u),
    ///   `A = (y2 z1 - y1 z2) D` and `B` likewise (4u), `C = z0 range + near` (2u); the
    ///   evaluation `C + y B` then `mulAdd(x, A, .)` at the pixel centre relative to vertex 0
    ///   (4u, fused or not). 21u in all, rounded up to the next power of two as lavapipe's 22u
    ///   is: 32.
    /// - `uv_ulps` 64 and `lambert_ulps` 6: [`Self::spec_fallback`]'s. Its perspective divide
    ///   takes `reciprocal(w)`, an approximate reciprocal refined by Newton-Raphson whose error
    ///   texmap has not counted, so the attribute bound stays the spec's.
    /// - `lambda_slack` [`SWIFTSHADER_LAMBDA_SLACK`]: its `log2sqrt` chord, up to 0.0215
    ///   levels low.
    /// - `mip_lerp` 4/65280 on its 16-bit path: it weights each level by a 16-bit fraction of
    ///   `lambda` (`utri`, and `~utri` for the other, which sum to 65535/65536) and truncates
    ///   each product (`MulHigh`): 1/65536 of the value plus a unit of 2^-16 per level, under
    ///   3/65280 on the 0xFF00 scale of 1.0, rounded up to 4; on its f32 path the lerp is f32,
    ///   inside the per-level f32 slack.
    pub const SWIFTSHADER: DriverPolicy = DriverPolicy {
        name: "SwiftShader (GOOGLE_SWIFTSHADER)",
        depth_ulps: 32.0,
        uv_ulps: 64.0,
        lambert_ulps: 6.0,
        lambda_slack: SWIFTSHADER_LAMBDA_SLACK,
        lambda_why: "SwiftShader's log2sqrt, a chord of log2 over each octave of rho^4: up to \
                     0.0215 levels low",
        mip_lerp: 4.0 / 65280.0,
        paths: SamplerPaths::SwiftShader,
    };

    /// The policy for a driver texmap has not counted, derived from what the spec requires of
    /// any implementation (its minimum limits and the SPIR-V precision table), not from a
    /// driver's code.
    ///
    /// - `depth_ulps` 64: lavapipe's setup structure with each step at the spec's precision:
    ///   division and reciprocal 2.5 ulp (5u) where lavapipe's are correctly rounded, so the
    ///   driver's inputs (the plane's 4u, times `w`, divided by it) 10u and the setup 12u: the
    ///   compute plane 4u + 10u + 12u + the evaluation 4u = 30u; twice that first-order count
    ///   for second-order terms and an evaluation order not known (lavapipe's known order needs
    ///   only its count rounded up), up to the next power of two: 64.
    /// - `uv_ulps` 64: likewise, the vertex inputs 12u, the setup 12u, the evaluation 4u: 28u,
    ///   doubled and rounded up to 64.
    /// - `lambert_ulps` 6: the spec's products and sums are correctly rounded, so the dot
    ///   product and the colour product cost what they cost anywhere (6 roundings).
    /// - `lambda_slack` 1/16: the spec requires a driver to resolve the mip blend to
    ///   `2^-mipmapPrecisionBits` only, at least 4 bits; a driver computing `lambda` in that
    ///   fixed point rounds it by up to one step of the minimum, 2^-4 levels.
    /// - `mip_lerp_slack` 2/255 on every path: a driver may blend the levels in the format's
    ///   8 bits on any path (its paths are not known): each level's filtered value and the
    ///   blend rounded once more, two 8-bit steps.
    pub fn spec_fallback() -> DriverPolicy {
        /// The spec's minimum `mipmapPrecisionBits`.
        const MIN_MIPMAP_PRECISION_BITS: i32 = 4;
        /// The SPIR-V precision of `1/x` and `x/y`: 2.5 ulp, in units of `u`.
        const DIVISION_U: f64 = 5.0;
        let plane = 4.0; // 2 products, 2 sums
        let inputs_depth = 4.0 + 1.0 + DIVISION_U; // the plane, times w, divided by w
        let setup = 8.0 - 1.0 + DIVISION_U; // lavapipe's 8u with its 1u division at 2.5 ulp
        let evaluation = 4.0;
        let inputs_uv = DIVISION_U + 1.0 + DIVISION_U + 1.0; // 1/q, x w, 1/w, f/w
                                                             // Twice the first-order count, up to the next power of two.
        let round = |count: f64| (2.0 * count).log2().ceil().exp2();
        DriverPolicy {
            name: "unknown driver (the spec's minimums)",
            depth_ulps: round(plane + inputs_depth + setup + evaluation),
            uv_ulps: round(inputs_uv + setup + evaluation),
            lambert_ulps: 6.0,
            lambda_slack: (-MIN_MIPMAP_PRECISION_BITS as f64).exp2(),
            lambda_why: "the spec's least mipmapPrecisionBits (4): one step of 2^-4 levels",
            mip_lerp: 2.0 / 255.0,
            paths: SamplerPaths::Unknown,
        }
    }

    /// The policy for the driver with raw `VkDriverId` `driver_id`
    /// (`gpu::DeviceInfo::driver_id`): lavapipe's and SwiftShader's for them, else
    /// [`Self::spec_fallback`].
    pub fn for_driver(driver_id: u32) -> DriverPolicy {
        match driver_id {
            DRIVER_ID_MESA_LLVMPIPE => Self::LAVAPIPE,
            DRIVER_ID_GOOGLE_SWIFTSHADER => Self::SWIFTSHADER,
            _ => Self::spec_fallback(),
        }
    }

    /// The path the driver's sampler takes for this mode over `dims` axes, for notes.
    pub fn sampler_path(
        &self,
        params: &SamplerParams,
        format: Format,
        dims: usize,
    ) -> &'static str {
        match self.paths {
            SamplerPaths::Lavapipe => lavapipe_path(params, format, dims),
            SamplerPaths::SwiftShader if swiftshader_16bit(params, format, dims) => {
                "16-bit fixed point"
            }
            SamplerPaths::SwiftShader => "float32",
            SamplerPaths::Unknown => "unknown",
        }
    }

    /// Whether lavapipe's 8.8 fixed-point path, whose texel positions overflow at 2^23
    /// (`FIXED_POINT_POSITION_LIMIT` of the cases), samples this mode.
    pub fn lavapipe_fixed_point(
        &self,
        params: &SamplerParams,
        format: Format,
        dims: usize,
    ) -> bool {
        self.paths == SamplerPaths::Lavapipe
            && lavapipe_path(params, format, dims) == "8.8 fixed point"
    }

    /// The extra error of the driver's blend of two mip levels (`mipmapMode` linear) over the
    /// per-level bounds, and why; `None` where the blend is f32 (inside the per-level f32
    /// slack).
    pub fn mip_lerp_slack(
        &self,
        params: &SamplerParams,
        format: Format,
        dims: usize,
    ) -> Option<(f64, &'static str)> {
        match self.paths {
            SamplerPaths::Lavapipe => self.lavapipe_fixed_point(params, format, dims).then_some((
                self.mip_lerp,
                "the mip lerp in 8-bit fixed point, lavapipe's 8.8 path",
            )),
            SamplerPaths::SwiftShader => swiftshader_16bit(params, format, dims).then_some((
                self.mip_lerp,
                "the mip lerp in 16-bit fixed point, SwiftShader's 16-bit path",
            )),
            SamplerPaths::Unknown => Some((
                self.mip_lerp,
                "the mip lerp possibly in 8-bit fixed point (an unknown driver)",
            )),
        }
    }

    /// The depth bound's factor: [`Self::depth_ulps`] `u`.
    pub fn depth_k(&self) -> f64 {
        self.depth_ulps * U
    }

    /// The uv bound's factor: [`Self::uv_ulps`] `u`.
    pub fn uv_k(&self) -> f64 {
        self.uv_ulps * U
    }

    /// The Lambert factor's bound: [`Self::lambert_ulps`] `u`.
    pub fn lambert_k(&self) -> f64 {
        self.lambert_ulps * U
    }
}

/// SwiftShader filters 8-bit unorm and sRGB in 16-bit fixed point unless a border needs f32.
fn swiftshader_16bit(params: &SamplerParams, format: Format, dims: usize) -> bool {
    let border = (0..dims).any(|a| matches!(params.wrap(a), Ok(Wrap::ClampToBorder)));
    format.is_8bit() && !border
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_driver_id_has_its_policy_and_anything_else_falls_back() {
        assert_eq!(DriverPolicy::for_driver(13), DriverPolicy::LAVAPIPE);
        assert_eq!(
            DriverPolicy::for_driver(DRIVER_ID_GOOGLE_SWIFTSHADER),
            DriverPolicy::SWIFTSHADER
        );
        assert_eq!(DriverPolicy::for_driver(0), DriverPolicy::spec_fallback());
        let p = SamplerParams::default();
        let (lvp, ss) = (DriverPolicy::LAVAPIPE, DriverPolicy::SWIFTSHADER);
        assert_eq!(
            lvp.mip_lerp_slack(&p, Format::Rgba8, 2).map(|s| s.0),
            (lavapipe_path(&p, Format::Rgba8, 2) == "8.8 fixed point").then_some(2.0 / 255.0)
        );
        assert_eq!(lvp.mip_lerp_slack(&p, Format::Rgba32f, 2), None);
        assert_eq!(
            ss.mip_lerp_slack(&p, Format::Rgba8, 2).map(|s| s.0),
            Some(4.0 / 65280.0)
        );
        assert_eq!(ss.mip_lerp_slack(&p, Format::Rgba32f, 2), None);
        assert_eq!(ss.sampler_path(&p, Format::Rgba8, 2), "16-bit fixed point");
        assert!(!ss.lavapipe_fixed_point(&p, Format::Rgba8, 2));
    }

    #[test]
    fn the_fallback_is_derived_and_no_tighter_than_any_known_driver() {
        let f = DriverPolicy::spec_fallback();
        // 30u and 28u doubled, up to a power of two.
        assert_eq!((f.depth_ulps, f.uv_ulps), (64.0, 64.0));
        assert_eq!(f.lambda_slack, 1.0 / 16.0);
        let p = SamplerParams::default();
        for l in [DriverPolicy::LAVAPIPE, DriverPolicy::SWIFTSHADER] {
            assert!(f.depth_ulps >= l.depth_ulps && f.uv_ulps >= l.uv_ulps);
            assert!(f.lambert_ulps >= l.lambert_ulps && f.lambda_slack >= l.lambda_slack);
            assert!(f.mip_lerp >= l.mip_lerp);
        }
        assert!(f.mip_lerp_slack(&p, Format::Rgba32f, 2).is_some());
    }

    /// SwiftShader's `log2sqrt` as its Reactor code computes it, in f32.
    fn swiftshader_log2sqrt(rho2: f32) -> f32 {
        let l = rho2 * rho2;
        let l = l.to_bits() as i32 as f32 - 0x3F80_0000_u32 as f32;
        l * f32::from_bits(0x3300_0000)
    }

    #[test]
    fn swiftshader_lambda_slack_covers_its_log2sqrt_and_is_tight() {
        // Every octave alike: a fine sweep over four octaves, from minification to
        // magnification.
        let mut worst: f64 = 0.0;
        let mut high: f64 = 0.0;
        let n = 200_000;
        for i in 0..=n {
            let rho = 2f64.powf(-2.0 + 4.0 * i as f64 / n as f64);
            let got = swiftshader_log2sqrt((rho * rho) as f32) as f64;
            let err = got - rho.log2();
            worst = worst.max(-err);
            high = high.max(err);
        }
        assert!(worst <= SWIFTSHADER_LAMBDA_SLACK, "{worst}");
        assert!(worst > 0.021, "the bound is tight: {worst}");
        assert!(high < 1e-5, "never high but for rounding: {high}");
    }

    #[test]
    fn border_wraps_take_swiftshaders_float_path() {
        let border = SamplerParams {
            wrap: [crate::params::sampler::WRAP_CLAMP_TO_BORDER; 4],
            ..SamplerParams::default()
        };
        let ss = DriverPolicy::SWIFTSHADER;
        assert_eq!(ss.sampler_path(&border, Format::Rgba8, 2), "float32");
        assert_eq!(ss.mip_lerp_slack(&border, Format::Rgba8, 2), None);
    }
}
