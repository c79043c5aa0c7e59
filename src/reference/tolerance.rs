//! The tolerance policy for the driver's own sampler (`VkSampler`), beside the reference whose
//! bounds it widens: what the Vulkan spec lets a driver return, and which of lavapipe's paths a
//! mode takes. The case registry, the command line and the demo all take it from here; what
//! is particular to one driver is its `compare::DriverPolicy`.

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

/// Per sample, the lowest and the highest value allowed (`lo`, `hi`).
pub type SampleBounds = (Vec<[f64; 4]>, Vec<[f64; 4]>);

/// The GLSL sampler's f32 value against the reference's, sample by sample: each within
/// [`Sample::sum_error`] (the f32 filtering error over the texels that sample's taps read, never
/// the whole texture's largest texel). `(lo, hi)` per sample, or an error naming the first sample
/// whose taps read a non-finite texel (no value check is possible there).
pub fn value_bounds(
    samples: &[Sample],
    filter: Filter,
    dims: usize,
) -> Result<SampleBounds, String> {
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

    #[test]
    fn a_non_finite_tap_is_an_error_not_a_pass() {
        let s = [sample(0.5, 1.0), sample(0.5, f64::INFINITY)];
        let e = value_bounds(&s, Filter::Linear, 2).unwrap_err();
        assert!(e.contains("sample 1"), "{e}");
    }
}
