//! Benchmark: the GLSL trilinear volume sampler against the driver's 3D `VkSampler` on the
//! same volume and the same samples (a 2x magnified resampling grid), in the same run, under
//! one harness as the 2D benchmark (src/bench/sample2d.rs), plus the driver in its one-sample
//! harness and the store floor.

use anyhow::Result;

use super::{BenchOpts, BenchRow};
use crate::gpu::ops::volume::{self as op, Coords};
use crate::gpu::Gpu;
use crate::params::sampler::{Convention, Filter, Origin, SamplerParams, Wrap};
use crate::params::volume::VolumeGrid;
use crate::texture::{Format, Volume};

fn sizes(opts: &BenchOpts) -> (u32, [u32; 3]) {
    if opts.quick {
        (64, [128, 128, 64])
    } else {
        (128, [256, 256, 128])
    }
}

/// The benchmark's printed name.
pub fn name(opts: &BenchOpts) -> String {
    let (vsize, out) = sizes(opts);
    format!(
        "volume trilinear RGBA8 {vsize}^3 -> {}x{}x{} samples",
        out[0], out[1], out[2]
    )
}

/// GLSL trilinear vs 3D VkSampler trilinear, Msamples/s of GPU time.
pub fn benches(gpu: &Gpu, opts: &BenchOpts) -> Result<Vec<BenchRow>> {
    let (vsize, out) = sizes(opts);
    let name = name(opts);
    if !opts.wants(&name) {
        return Ok(Vec::new());
    }
    let vol = Volume::random([vsize; 3], Format::Rgba8, 0xB3D)?;
    let gv = op::upload(gpu, &vol)?;
    let params = SamplerParams::new(
        Filter::Linear,
        [Wrap::Repeat; 3],
        Convention::Center,
        Origin::UpperLeft,
    );
    let coords = Coords::Grid(VolumeGrid::unit(out));
    super::sample2d::harness_rows(
        gpu,
        opts,
        name,
        &gv,
        &params,
        crate::gpu::ops::sample::Coords::from(&coords),
        "driver 3D VkSampler",
    )
}
