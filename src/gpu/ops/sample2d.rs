//! `texmap sample`'s entry to the one sampling op ([`super::sample`]): 2D coordinates (points
//! or a view) and the 2D upload. Everything else is the shared op's, re-exported under the
//! names 2D callers know.

use super::sample::{self as op, GpuImage};
pub use super::sample::{
    fetch_format, prepare, prepare_lod, prepare_probe, prepare_with, sample, sample_lod,
    upload_chain, vk_format, vk_sampler_info, Backend, GpuTexture2D, GridPath, Lod, LodPoints,
    Output, Prepared, Probe, DRIVER_SAMPLES_PER_INVOCATION, DRIVER_TILE, SAMPLES_PER_INVOCATION,
};
use super::OpResult;
use crate::gpu::{DeviceInfo, Gpu};
use crate::params::lod::LodParams;
use crate::params::sampler::SamplerParams;
use crate::texture::Texture2D;

/// Where the samples of a 2D image are taken.
#[derive(Clone, Copy, Debug)]
pub enum Coords<'a> {
    /// One sample per normalised (u, v).
    Points(&'a [[f32; 2]]),
    /// A `width` x `height` grid: `uv = (origin + dx * (px + 0.5)) + dy * (py + 0.5)`.
    Grid {
        /// Output width.
        width: u32,
        /// Output height.
        height: u32,
        /// `[origin, dx, dy]` (see [`crate::params::sample2d::GridTransform::to_params`]).
        transform: [[f32; 2]; 3],
    },
}

impl Coords<'_> {
    /// Number of samples.
    pub fn count(&self) -> usize {
        op::Coords::from(self).count()
    }
}

impl<'a> From<&Coords<'a>> for op::Coords<'a> {
    fn from(c: &Coords<'a>) -> Self {
        match *c {
            Coords::Points(p) => op::Coords::Points2(p),
            Coords::Grid {
                width,
                height,
                transform,
            } => op::Coords::View {
                width,
                height,
                transform,
            },
        }
    }
}

/// Uploads `tex` (with `driver`, also the sRGB image the driver oracle samples). Sizes are
/// checked against the device's 2D limit.
pub fn upload(gpu: &Gpu, tex: &Texture2D, driver: bool) -> OpResult<GpuImage> {
    upload_chain(gpu, std::slice::from_ref(tex), driver)
}

/// Why the driver's `VkSampler` cannot run `params` on a 2D image, if it cannot.
pub fn driver_unsupported(params: &SamplerParams, info: &DeviceInfo) -> Option<super::OpError> {
    op::driver_unsupported(params, 2, info)
}

/// The path the GLSL sampler takes for `coords` on a `size` texture.
pub fn grid_path(params: &SamplerParams, size: [u32; 2], coords: &Coords) -> GridPath {
    op::grid_path(params, [size[0], size[1], 1], coords)
}

/// The GLSL sampler's path for a view sampled across levels ([`op::lod_tile_path`]).
pub fn lod_tile_path(
    params: &SamplerParams,
    lod: &LodParams,
    size: [u32; 2],
    coords: &Coords,
) -> GridPath {
    op::lod_tile_path(params, lod, [size[0], size[1], 1], coords)
}

/// The `VkSamplerCreateInfo` of a 2D sampler across levels ([`op::vk_sampler_info_lod`]).
pub fn vk_sampler_info_lod(
    params: &SamplerParams,
    lod: &LodParams,
) -> OpResult<ash::vk::SamplerCreateInfo<'static>> {
    op::vk_sampler_info_lod(params, 2, lod)
}
