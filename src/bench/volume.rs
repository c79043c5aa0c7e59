//! Benchmark: the GLSL trilinear volume sampler against the driver's 3D `VkSampler` on the
//! same volume and the same samples (a 2x magnified resampling grid), in the same run.

use anyhow::Result;

use super::{BenchOpts, BenchRow, Stats};
use crate::gpu::ops::sample2d::Output;
use crate::gpu::ops::volume::{self as op, Backend, Coords};
use crate::gpu::Gpu;
use crate::params::sampler::{Convention, Filter, Origin, SamplerParams, Wrap};
use crate::params::volume::VolumeGrid;
use crate::texture::{Format, Volume};

/// GLSL trilinear vs 3D VkSampler trilinear, Msamples/s of GPU time.
pub fn benches(gpu: &Gpu, opts: &BenchOpts) -> Result<Vec<BenchRow>> {
    let (vsize, out) = if opts.quick {
        (64, [128, 128, 64])
    } else {
        (128, [256, 256, 128])
    };
    let name = format!(
        "volume trilinear RGBA8 {vsize}^3 -> {}x{}x{} samples",
        out[0], out[1], out[2]
    );
    if !opts.wants(&name) && !opts.wants("volume") {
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
    // Both store packed RGBA8, as the 2D benchmark.
    let glsl = op::prepare(gpu, &gv, &params, &coords, Backend::Glsl, Output::Unorm8)?;
    let driver = op::prepare(gpu, &gv, &params, &coords, Backend::Driver, Output::Unorm8)?;
    let samples = glsl.count() as f64;
    let msamp = |p: &op::Prepared| -> Result<f64> { Ok(samples / (p.run(gpu)? * 1e-9) / 1e6) };
    msamp(&glsl)?;
    msamp(&driver)?;
    // Interleaved, so that the shared machine's load swings hit both alike.
    let (mut g, mut d) = (Vec::new(), Vec::new());
    for _ in 0..opts.runs.max(5) {
        g.push(msamp(&glsl)?);
        d.push(msamp(&driver)?);
    }
    Ok(vec![BenchRow {
        name,
        unit: "Msamp/s".into(),
        higher_is_better: true,
        value: Stats::of(&g),
        anchor_name: "driver 3D VkSampler (textureLod)".into(),
        anchor: Stats::of(&d),
        goal: Some(1.5),
    }])
}
