//! GPU operations, one per feature: upload, bind, dispatch, read back. No feature logic lives
//! here beyond what the shader needs to be driven.
//!
//! Ops return [`OpError`], typed as [`GpuError`] is, so a caller can tell
//! a refused request or a mode the driver lacks from a failure of the device.

/// `ensure_op!(op, condition, "format", args...)`: returns [`OpError::Invalid`] for `op` when the
/// condition does not hold (the typed counterpart of `anyhow::ensure!`).
macro_rules! ensure_op {
    ($op:expr, $cond:expr, $($fmt:tt)+) => {
        if !$cond {
            return Err($crate::gpu::ops::OpError::invalid($op, format!($($fmt)+)));
        }
    };
}

pub mod bake;
mod chunks;
pub mod mip;
pub mod noise;
pub mod procedural;
pub mod raster;
pub mod raster_app;
pub mod raster_driver;
pub mod sample;
pub mod sample2d;
pub mod tiles;
pub mod volume;

use crate::gpu::{GpuError, Int64Variant};

/// One specialisation of a shader that an op can request: the shader's name (as
/// [`crate::shader::compile`] takes it) and its `#define`s.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
pub struct ShaderVariant {
    /// `sample2d`, `raster_driver.frag`, ...
    pub shader: String,
    /// The defines, in the order the op passes them.
    pub defines: Vec<(String, String)>,
}

impl ShaderVariant {
    /// The 64-bit variant its defines select (every feature where they name none: the shaders'
    /// defaults).
    pub fn int64(&self) -> Int64Variant {
        let on = |name: &str| {
            self.defines
                .iter()
                .find(|(k, _)| k == name)
                .is_none_or(|(_, v)| v != "0")
        };
        Int64Variant {
            int64: on("INT64"),
            atomics: on("INT64") && on("INT64_ATOMICS"),
        }
    }
}

/// The shaders whose workgroup size the ops choose from the device's limits when they create
/// the pipeline: `procedural` (`DeviceInfo::local_side_2d`) and `mip_fused` (`mip::fused_tile`).
/// A variant of another size is compiled by `texmap shaders`, not held to this device's limits.
pub const DEVICE_SIZED: &[&str] = &["procedural", "mip_fused"];

/// Every shader variant the ops can request, each op's list made by the same functions that
/// make its defines when it runs, so the list cannot drift from the ops: every value of every
/// switch at least once (not every combination). `texmap shaders` and `texmap watch` compile
/// them all, so an error inside an `#if` branch is found before a run takes that branch. A
/// shader no op specialises appears without other defines. Every variant ends with the 64-bit
/// defines `Gpu::kernel` appends (`INT64`, `INT64_ATOMICS`), once per 64-bit variant that can
/// run it ([`ShaderVariant::int64`]).
///
/// Why per switch and not the reachable combinations: they are not a set one could compile.
/// The 2D GLSL sampler alone reaches 4 filters x 5 wraps on each of 2 axes x 2 conventions x
/// 2 origins x 9 sub-texel widths x 2 modes x 2 outputs x 4 formats = 57,600 define sets
/// before its grid paths (tile, footprint and reach extents), mipmap modes, LOD sources and
/// anisotropy multiply them again (the volume sampler: 5^3 wraps), and the simplex noise base
/// carries its seed as a define (`NOISE_SEED`, any u32), so the set is unbounded; deduplicating
/// by SPIR-V hash would still compile each first. Each value of each switch once (about 200
/// variants) reaches every `#if` branch a value opens; what it misses is an error only a
/// combination of two branches makes.
pub fn variants() -> Vec<ShaderVariant> {
    let mut all: Vec<(&'static str, Vec<(String, String)>)> =
        vec![("empty", Vec::new()), ("spin", Vec::new())];
    all.extend(procedural::variants());
    all.extend(bake::variants());
    all.extend(mip::variants());
    all.extend(noise::variants());
    all.extend(raster::variants());
    all.extend(raster_app::variants());
    all.extend(raster_driver::variants());
    all.extend(sample::variants());
    // Each in the 64-bit variants `Gpu::kernel` can append: every feature, none, and (where it
    // differs: the rasterizer's passes) 64-bit integers without 64-bit atomics.
    let mut out = Vec::new();
    for (shader, defines) in all {
        let pass = defines
            .iter()
            .find(|(k, _)| k == "RASTER_PASS")
            .map(|(_, v)| v.clone());
        let mut sets = vec![Int64Variant::WIDE, Int64Variant::NARROW];
        if pass.is_some() {
            sets.push(Int64Variant {
                int64: true,
                atomics: false,
            });
        }
        // The binned frame runs only with 64-bit integers (`raster::binned`).
        let binned = defines.iter().any(|(k, _)| k == "BINNED");
        for set in sets {
            if binned && !set.int64 {
                continue;
            }
            if let Some(p) = &pass {
                if !raster::raster_passes(set)
                    .iter()
                    .any(|q| q.to_string() == *p)
                {
                    continue;
                }
            }
            let mut d = defines.clone();
            d.extend(set.defines());
            out.push(ShaderVariant {
                shader: shader.to_string(),
                defines: d,
            });
        }
    }
    out.sort();
    out.dedup();
    out
}

/// Why an op did not run or did not finish.
#[derive(Debug, thiserror::Error)]
pub enum OpError {
    /// The host or the device failed (or refused a binding, a limit, a capability).
    #[error(transparent)]
    Gpu(#[from] GpuError),
    /// The op's parameters are refused before anything is allocated.
    #[error("{op}: {message}")]
    Invalid {
        /// The op (`procedural`, `noise grid`, ...).
        op: &'static str,
        /// What is wrong, with the numbers.
        message: String,
    },
    /// The request does not fit the device's limits even when split into chunks.
    #[error("{op}: {message}")]
    TooLarge {
        /// The op.
        op: &'static str,
        /// The request and the limit, with the numbers.
        message: String,
    },
    /// The driver's own path (`VkSampler`, `vkCmdBlitImage`) has no such mode on this device.
    #[error("the driver on {device} has no {mode}")]
    DriverUnsupported {
        /// The device's name.
        device: String,
        /// The mode it lacks (`hermite filter`, `mirror-clamp-to-edge`, ...).
        mode: String,
    },
}

/// `Result` of an op.
pub type OpResult<T> = Result<T, OpError>;

/// Refuses an image extent (`dims` 2 or 3 sides) over the device's `maxImageDimension2D` /
/// `maxImageDimension3D` (2048 3D on SwiftShader) as [`OpError::TooLarge`] naming the side, the
/// numbers, the limit and the device, before anything is allocated.
pub(crate) fn check_image_extent(
    gpu: &crate::gpu::Gpu,
    op: &'static str,
    what: &str,
    extent: &[u32],
    dims: usize,
) -> OpResult<()> {
    let info = gpu.info();
    let (limit, name) = if dims == 3 {
        (info.max_image_dimension_3d, "maxImageDimension3D")
    } else {
        (info.max_image_dimension_2d, "maxImageDimension2D")
    };
    crate::texture::check_extent(what, &extent[..dims.min(extent.len())], limit)
        .map_err(|e| OpError::too_large(op, format!("{e} (the {name} of {})", info.name)))
}

impl OpError {
    /// An [`OpError::Invalid`] for `op`.
    pub fn invalid(op: &'static str, message: impl Into<String>) -> Self {
        OpError::Invalid {
            op,
            message: message.into(),
        }
    }

    /// Parameters that failed their own validation, as [`OpError::Invalid`] for `op`.
    pub fn params(op: &'static str, e: impl std::fmt::Display) -> Self {
        OpError::invalid(op, e.to_string())
    }

    /// An [`OpError::TooLarge`] for `op`.
    pub fn too_large(op: &'static str, message: impl Into<String>) -> Self {
        OpError::TooLarge {
            op,
            message: message.into(),
        }
    }
}
