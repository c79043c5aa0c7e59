//! `texmap volume`'s entry to the one sampling op ([`super::sample`]): 3D coordinates (points
//! or an axis-aligned grid) and the volume upload. Everything else is the shared op's,
//! re-exported under the names volume callers know.

use super::sample::{self as op, GridPath};
pub use super::sample::{
    prepare, prepare_probe, prepare_with, sample, Backend, GpuVolume, Output, Prepared, Probe,
    DRIVER_SAMPLES_PER_INVOCATION, DRIVER_TILE, SAMPLES_PER_INVOCATION,
};
use super::tiles::TilePlan;
use super::{OpError, OpResult};
use crate::gpu::{DeviceInfo, Gpu};
use crate::params::sampler::SamplerParams;
use crate::params::volume::VolumeGrid;
use crate::texture::Volume;

/// Where the samples of a volume are taken.
#[derive(Clone, Copy, Debug)]
pub enum Coords<'a> {
    /// One sample per normalised (u, v, w).
    Points(&'a [[f32; 3]]),
    /// An axis-aligned grid.
    Grid(VolumeGrid),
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
            Coords::Points(p) => op::Coords::Points3(p),
            Coords::Grid(g) => op::Coords::Grid3(g),
        }
    }
}

/// Uploads `vol` as a 3D image, checking its size against the device's 3D limit.
pub fn upload(gpu: &Gpu, vol: &Volume) -> OpResult<GpuVolume> {
    op::upload_chain(gpu, std::slice::from_ref(vol), false)
}

/// Why the driver's 3D `VkSampler` cannot run `params`, if it cannot.
pub fn driver_unsupported(params: &SamplerParams, info: &DeviceInfo) -> Option<OpError> {
    op::driver_unsupported(params, 3, info)
}

/// The GLSL sampler's grid tiles for `coords` on a `size` volume, if they serve: TILE_X x
/// TILE_Y voxels of one slice per invocation sharing their taps and one footprint.
pub fn grid_tiles(params: &SamplerParams, size: [u32; 3], coords: &Coords) -> Option<TilePlan> {
    match op::grid_path(params, size, coords) {
        GridPath::Tiles(t) => Some(t),
        _ => None,
    }
}
