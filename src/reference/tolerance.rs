//! The tolerance policy for the driver's own sampler (`VkSampler`), beside the reference whose
//! bounds it widens: what the Vulkan spec lets a driver return, and which of lavapipe's paths a
//! mode takes. The case registry, the command line and the demo all take it from here.

use super::sampler::{f32_filter_error, Precision, F32_U};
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
