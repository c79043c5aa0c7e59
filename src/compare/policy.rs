//! What a Vulkan driver's fixed-function results are held to, per driver: the bounds on its
//! rasterizer's depth and attribute interpolation and on its sampler's LOD, in one place.
//!
//! Vulkan leaves the precision of interpolation and of the LOD computation to the
//! implementation, so these are counts of a known implementation's arithmetic, not spec
//! guarantees. The policy is chosen by the device's `VkDriverId` ([`DriverPolicy::for_driver`]):
//! lavapipe has its own; any driver without one gets [`DriverPolicy::spec_fallback`], derived
//! from the spec's minimum limits and its per-operation precision, looser than any known one.
//! The policy is plain data so a report can print it and a test can hold a driver to it.

/// `VK_DRIVER_ID_MESA_LLVMPIPE` (lavapipe), as a raw `VkDriverId`.
pub const DRIVER_ID_MESA_LLVMPIPE: u32 = 13;
/// `VK_DRIVER_ID_GOOGLE_SWIFTSHADER`, as a raw `VkDriverId`.
pub const DRIVER_ID_GOOGLE_SWIFTSHADER: u32 = 10;

/// `u = 2^-24`, the unit roundoff of f32.
const U: f64 = 1.0 / 16_777_216.0;

/// Where a driver blends two mip levels in the format's 8 bits (and so rounds once more than
/// its filtering bounds allow).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MipLerpRounding {
    /// Only on the driver's fixed-point filtering path (8-bit unorm, repeat or clamp-to-edge
    /// wraps: lavapipe's 8.8 path).
    FixedPointPath,
    /// On every path (a driver whose paths are not known).
    Always,
}

/// The bounds a driver's graphics pipeline and `VkSampler` are held to.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DriverPolicy {
    /// Which policy this is, for reports.
    pub name: &'static str,
    /// Units of `u` in the driver's depth bound against the compute plane, times the plane's
    /// magnitude over the record (`cases::raster::driver_depth_bound`).
    pub depth_ulps: f64,
    /// Units of `u` in the driver's uv bound, times each attribute plane's magnitude
    /// (`cases::raster::driver_uv_error`).
    pub uv_ulps: f64,
    /// Units of `u` the Lambert factor of the driver's interpolated normal may be off by (its
    /// fragment stage's dot product and the product by the colour).
    pub lambert_ulps: f64,
    /// Levels the driver's `lambda` may be off beyond `rho`'s freedom (its `log2` and LOD
    /// arithmetic); `delta` is free within `2^-mipmapPrecisionBits` separately.
    pub lambda_slack: f64,
    /// How much more than its filtering bounds a mip-linear sample may be off where the driver
    /// blends the two levels in 8 bits ([`Self::mip_lerp_rounding`]).
    pub mip_lerp_slack: f64,
    /// Where [`Self::mip_lerp_slack`] applies.
    pub mip_lerp_rounding: MipLerpRounding,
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
        lambda_slack: 1.0 / 256.0,
        mip_lerp_slack: 2.0 / 255.0,
        mip_lerp_rounding: MipLerpRounding::FixedPointPath,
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
            mip_lerp_slack: 2.0 / 255.0,
            mip_lerp_rounding: MipLerpRounding::Always,
        }
    }

    /// The policy for the driver with raw `VkDriverId` `driver_id`
    /// (`gpu::DeviceInfo::driver_id`): lavapipe's for lavapipe, else
    /// [`Self::spec_fallback`] (SwiftShader's own is to be derived from its limits).
    pub fn for_driver(driver_id: u32) -> DriverPolicy {
        match driver_id {
            DRIVER_ID_MESA_LLVMPIPE => Self::LAVAPIPE,
            _ => Self::spec_fallback(),
        }
    }

    /// The extra slack of a mip-linear driver sample and why, if any: `fixed_point_path` says
    /// whether the sample takes the driver's 8-bit fixed-point filtering path.
    pub fn mip_lerp(&self, fixed_point_path: bool) -> Option<(f64, &'static str)> {
        match self.mip_lerp_rounding {
            MipLerpRounding::FixedPointPath if !fixed_point_path => None,
            MipLerpRounding::FixedPointPath => {
                Some((self.mip_lerp_slack, "the mip lerp in 8-bit fixed point"))
            }
            MipLerpRounding::Always => Some((
                self.mip_lerp_slack,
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lavapipe_is_chosen_by_its_driver_id_and_anything_else_falls_back() {
        assert_eq!(DriverPolicy::for_driver(13), DriverPolicy::LAVAPIPE);
        assert_eq!(
            DriverPolicy::for_driver(DRIVER_ID_GOOGLE_SWIFTSHADER),
            DriverPolicy::spec_fallback()
        );
        assert_eq!(DriverPolicy::for_driver(0), DriverPolicy::spec_fallback());
    }

    #[test]
    fn the_fallback_is_derived_and_no_tighter_than_lavapipe() {
        let f = DriverPolicy::spec_fallback();
        let l = DriverPolicy::LAVAPIPE;
        // 30u and 28u doubled, up to a power of two.
        assert_eq!((f.depth_ulps, f.uv_ulps), (64.0, 64.0));
        assert_eq!(f.lambda_slack, 1.0 / 16.0);
        assert!(f.depth_ulps >= l.depth_ulps && f.uv_ulps >= l.uv_ulps);
        assert!(f.lambert_ulps >= l.lambert_ulps && f.lambda_slack >= l.lambda_slack);
        assert!(f.mip_lerp(false).is_some() && l.mip_lerp(false).is_none());
        assert_eq!(l.mip_lerp(true).map(|m| m.0), Some(2.0 / 255.0));
    }
}
