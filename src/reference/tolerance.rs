//! The tolerance policy for the driver's own sampler (`VkSampler`), beside the reference whose
//! bounds it widens: what the Vulkan spec lets a driver return, and which of lavapipe's paths a
//! mode takes. The case registry, the command line and the demo all take it from here.

use super::sampler::{f32_filter_error, Precision, Sample, F32_U};
use crate::params::sampler::{Filter, SamplerParams, Wrap};
use crate::texture::Format;

/// Which path lavapipe's own sampler takes for this mode over `dims` axes: its AoS 8.8
/// fixed-point path for 8-bit unorm with repeat or clamp-to-edge on every axis, float32 otherwise.
pub fn lavapipe_path(params: &SamplerParams, format: Format, dims: usize) -> &'static str {
    let fixed_wraps =
        (0..dims).all(|a| matches!(params.wrap(a), Ok(Wrap::Repeat) | Ok(Wrap::ClampToEdge)));
    if format.is_unorm8() && fixed_wraps {
        "8.8 fixed point"
    } else {
        "float32"
    }
}

/// `VkDriverId` of Mesa's lavapipe (`VK_DRIVER_ID_MESA_LLVMPIPE`).
pub const DRIVER_ID_LAVAPIPE: u32 = 13;
/// `VkDriverId` of Google's SwiftShader (`VK_DRIVER_ID_GOOGLE_SWIFTSHADER`).
pub const DRIVER_ID_SWIFTSHADER: u32 = 10;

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

/// The part of the driver-oracle bounds that models one implementation's arithmetic rather than
/// the spec, in one place and chosen by the device's `VkDriverId`: each field says what it
/// models and why. Everything else in a driver bound comes from the spec and the device's
/// reported limits (`subTexelPrecisionBits`, `mipmapPrecisionBits`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DriverPolicy {
    /// The implementation this policy was derived for (`lavapipe`, `SwiftShader`), or
    /// `lavapipe's, for an unknown driver`.
    pub name: &'static str,
    /// Error allowed in `lambda` beyond the spec's `rho` freedom, in levels (the driver's own
    /// `log2` and LOD arithmetic).
    pub lambda_slack: f64,
    /// Why [`lambda_slack`](Self::lambda_slack) is what it is.
    pub lambda_why: &'static str,
    driver: Driver,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Driver {
    Lavapipe,
    SwiftShader,
}

impl DriverPolicy {
    /// The policy for the driver `driver_id` (`VkPhysicalDeviceDriverProperties::driverID`).
    /// lavapipe and SwiftShader have their own; any other driver gets lavapipe's, the only
    /// implementation measured against every bound so far, and says so in its name.
    pub fn for_driver_id(driver_id: u32) -> Self {
        match driver_id {
            DRIVER_ID_SWIFTSHADER => Self {
                name: "SwiftShader",
                lambda_slack: SWIFTSHADER_LAMBDA_SLACK,
                lambda_why: "SwiftShader's log2sqrt, a chord of log2 over each octave of \
                             rho^4: up to 0.0215 levels low",
                driver: Driver::SwiftShader,
            },
            id => Self {
                name: if id == DRIVER_ID_LAVAPIPE {
                    "lavapipe"
                } else {
                    "lavapipe's, for an unknown driver"
                },
                lambda_slack: LAVAPIPE_LAMBDA_SLACK,
                lambda_why: "lavapipe's polynomial log2, LOD in 8-bit fixed point on its 8.8 \
                             path",
                driver: Driver::Lavapipe,
            },
        }
    }

    /// The path the driver's sampler takes for this mode over `dims` axes, for notes:
    /// lavapipe's [`lavapipe_path`]; SwiftShader's `16-bit fixed point` (8-bit formats without
    /// a border on any axis: `sampleFilter`, SamplerCore.cpp) or `float32` (`sampleFloatFilter`).
    pub fn sampler_path(
        &self,
        params: &SamplerParams,
        format: Format,
        dims: usize,
    ) -> &'static str {
        match self.driver {
            Driver::Lavapipe => lavapipe_path(params, format, dims),
            Driver::SwiftShader if self.swiftshader_16bit(params, format, dims) => {
                "16-bit fixed point"
            }
            Driver::SwiftShader => "float32",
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
        self.driver == Driver::Lavapipe && lavapipe_path(params, format, dims) == "8.8 fixed point"
    }

    /// SwiftShader filters 8-bit unorm and sRGB in 16-bit fixed point unless a border (or a
    /// mode texmap does not use: cube, compare, gather, unnormalized coordinates) needs f32.
    fn swiftshader_16bit(&self, params: &SamplerParams, format: Format, dims: usize) -> bool {
        let border = (0..dims).any(|a| matches!(params.wrap(a), Ok(Wrap::ClampToBorder)));
        format.is_8bit() && !border
    }

    /// Extra error of the driver's lerp between two mip levels (`mipmapMode` linear), over the
    /// per-level bounds, and why; `None` when the lerp is f32 or finer than the per-level
    /// bounds already allow.
    ///
    /// lavapipe: its 8.8 path ([`lavapipe_path`]) lerps the levels in 8-bit fixed point, 2/255
    /// (the weight's truncation and the product's). SwiftShader's 16-bit path (8-bit unorm and
    /// sRGB, no border on any axis: `sampleFilter`, SamplerCore.cpp) weights each level by a
    /// 16-bit fraction of `lambda` (`utri`, and `~utri` for the other, which sum to 65535/65536)
    /// and truncates each product (`MulHigh`): 1/65536 of the value plus a unit of 2^-16 per
    /// level, under 3/65280 on the 0xFF00 scale of 1.0, returned as 4/65280; on its f32 path
    /// (`sampleFloatFilter`) the lerp is f32, inside the per-level f32 slack.
    pub fn mip_lerp_slack(
        &self,
        params: &SamplerParams,
        format: Format,
        dims: usize,
    ) -> Option<(f64, &'static str)> {
        match self.driver {
            Driver::Lavapipe => (lavapipe_path(params, format, dims) == "8.8 fixed point")
                .then_some((
                    2.0 / 255.0,
                    "the mip lerp in 8-bit fixed point (2/255 more)",
                )),
            Driver::SwiftShader => self.swiftshader_16bit(params, format, dims).then_some((
                4.0 / 65280.0,
                "the mip lerp in 16-bit fixed point, SwiftShader's 16-bit path (4/65280 more)",
            )),
        }
    }
}

/// What the driver may return over `dims` axes, and why: f32 coordinates (2 ulps of the texel
/// position), weights on the device's `device_bits` sub-texel grid, f32 filtering; for 8-bit
/// unorm formats, the truncation of fixed-point filtering (one LSB per lerp stage, one stage per
/// axis); for sRGB, the decode's half code step.
pub fn driver_precision(
    params: &SamplerParams,
    format: Format,
    device_bits: u32,
    dims: usize,
) -> (Precision, String) {
    let filter = params.filter().unwrap_or(Filter::Linear);
    let mut prec = Precision {
        coord_ulps: 2.0,
        subtexel_bits: device_bits,
        value_abs: 0.0,
        value_rel: f32_filter_error(filter, dims),
    };
    let mut why = format!(
        "f32 coordinates (2 ulps of the texel position), weights on the device's \
         {device_bits}-bit sub-texel grid (either neighbour), f32 filtering ({:.1} ulps)",
        f32_filter_error(filter, dims) / F32_U
    );
    if format.is_unorm8() && filter != Filter::Nearest {
        prec.value_abs = dims as f64 / 255.0;
        why.push_str(&format!(
            "; 8-bit unorm filtered in 8-bit fixed point: each of the {dims} lerp stages may \
             truncate by up to 1 LSB ({dims}/255)"
        ));
    }
    if format == Format::Rgba8Srgb {
        prec.value_abs = 0.5 / 255.0;
        why.push_str(
            "; sRGB decode within half an 8-bit code step (0.5/255), the format's own precision",
        );
    }
    (prec, why)
}

/// The GLSL sampler's f32 value against the reference's, sample by sample: each within
/// [`Sample::sum_error`] (the f32 filtering error over the texels that sample's taps read, never
/// the whole texture's largest texel). `(lo, hi)` per sample, or an error naming the first sample
/// whose taps read a non-finite texel (no value check is possible there).
pub fn value_bounds(
    samples: &[Sample],
    filter: Filter,
    dims: usize,
) -> Result<(Vec<[f64; 4]>, Vec<[f64; 4]>), String> {
    let mut lo = Vec::with_capacity(samples.len());
    let mut hi = Vec::with_capacity(samples.len());
    for (i, s) in samples.iter().enumerate() {
        let eps = s.sum_error(filter, dims);
        if !eps.is_finite() {
            return Err(format!(
                "sample {i} reads a texel that is not finite: no value check is possible"
            ));
        }
        lo.push(s.value.map(|c| c - eps));
        hi.push(s.value.map(|c| c + eps));
    }
    Ok((lo, hi))
}

/// The `why` of [`value_bounds`].
pub fn value_bounds_why(filter: Filter, dims: usize) -> String {
    format!(
        "f32 filtering: {:.1} ulps of the largest texel each sample's taps read",
        super::sampler::f32_sum_error(filter, dims) / F32_U
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(v: f64, tap_max_abs: f64) -> Sample {
        Sample {
            value: [v; 4],
            lo: [v; 4],
            hi: [v; 4],
            tap_max_abs,
        }
    }

    #[test]
    fn value_bounds_scale_with_each_samples_own_taps() {
        // One sample next to an HDR texel, one far from it: only the first gets its slack.
        let s = [sample(0.5, 1e6), sample(0.5, 1.0)];
        let (lo, hi) = value_bounds(&s, Filter::Linear, 2).unwrap();
        assert!(hi[0][0] - 0.5 > 0.1, "the HDR sample's slack is large");
        assert!(
            hi[1][0] - 0.5 < 1e-5,
            "the plain sample's slack stays tight"
        );
        assert!(lo[1][0] > 0.5 - 1e-5);
        // A wrong value far from the HDR texel is outside its bound.
        assert!(123.0 > hi[1][0] && -7.0 < lo[1][0]);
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
    fn the_policy_follows_the_driver_id() {
        let lvp = DriverPolicy::for_driver_id(DRIVER_ID_LAVAPIPE);
        let ss = DriverPolicy::for_driver_id(DRIVER_ID_SWIFTSHADER);
        let other = DriverPolicy::for_driver_id(1);
        assert_eq!(lvp.name, "lavapipe");
        assert_eq!(lvp.lambda_slack, LAVAPIPE_LAMBDA_SLACK);
        assert_eq!(ss.name, "SwiftShader");
        assert_eq!(ss.lambda_slack, SWIFTSHADER_LAMBDA_SLACK);
        assert!(other.name.contains("unknown driver"), "{}", other.name);
        assert_eq!(other.lambda_slack, LAVAPIPE_LAMBDA_SLACK);
        let p = SamplerParams::default();
        assert_eq!(
            lvp.mip_lerp_slack(&p, Format::Rgba8, 2).map(|s| s.0),
            (lavapipe_path(&p, Format::Rgba8, 2) == "8.8 fixed point").then_some(2.0 / 255.0)
        );
        assert_eq!(
            ss.mip_lerp_slack(&p, Format::Rgba8, 2).map(|s| s.0),
            Some(4.0 / 65280.0)
        );
        assert_eq!(ss.mip_lerp_slack(&p, Format::Rgba32f, 2), None);
        assert_eq!(ss.sampler_path(&p, Format::Rgba8, 2), "16-bit fixed point");
        assert_eq!(ss.sampler_path(&p, Format::Rgba32f, 2), "float32");
        assert!(!ss.lavapipe_fixed_point(&p, Format::Rgba8, 2));
        assert_eq!(
            lvp.sampler_path(&p, Format::Rgba8, 3),
            lavapipe_path(&p, Format::Rgba8, 3)
        );
        let mut border = p;
        border.wrap = [crate::params::sampler::WRAP_CLAMP_TO_BORDER; 4];
        assert_eq!(ss.sampler_path(&border, Format::Rgba8, 2), "float32");
    }

    #[test]
    fn a_non_finite_tap_is_an_error_not_a_pass() {
        let s = [sample(0.5, 1.0), sample(0.5, f64::INFINITY)];
        let e = value_bounds(&s, Filter::Linear, 2).unwrap_err();
        assert!(e.contains("sample 1"), "{e}");
    }
}
