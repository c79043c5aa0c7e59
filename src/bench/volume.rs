//! Benchmark: the GLSL trilinear volume sampler against the driver's 3D `VkSampler` on the
//! same volume and the same samples (a 2x magnified resampling grid), in the same run, under
//! one harness as the 2D benchmark (src/bench/sample2d.rs), plus the driver in its one-sample
//! harness and the store floor.

use anyhow::Result;

use super::{measure_interleaved, BenchOpts, BenchRow};
use crate::gpu::ops::sample2d::Output;
use crate::gpu::ops::volume::{self as op, Backend, Coords};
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
    let prep = |backend, tiles| {
        op::prepare_with(gpu, &gv, &params, &coords, backend, Output::Unorm8, tiles)
    };
    let glsl = prep(Backend::Glsl, true)?;
    let driver = prep(Backend::Driver, true)?;
    let driver_single = prep(Backend::Driver, false)?;
    let floor = op::prepare_probe(
        gpu,
        &gv,
        &params,
        &coords,
        op::Probe::StoreFloor,
        Output::Unorm8,
        true,
    )?;
    let samples = glsl.count() as f64;
    let msamp = |p: &op::Prepared| -> Result<f64> { Ok(samples / (p.run(gpu)? * 1e-9) / 1e6) };
    let s = measure_interleaved(
        opts.runs.max(5),
        &mut [
            &mut || msamp(&glsl),
            &mut || msamp(&driver),
            &mut || msamp(&driver_single),
            &mut || msamp(&floor),
        ],
    )?;
    let row = BenchRow::msamp;
    let same = "driver 3D VkSampler, same tiles+stores";
    Ok(vec![
        row(name, s[0], same, s[1], Some(1.5)),
        row(
            "  the same, vs the issue's driver harness".into(),
            s[0],
            "driver 3D VkSampler, 4/invocation, u32",
            s[2],
            None,
        ),
        row(
            "  probe: store floor (tiles' stores, no sampling)".into(),
            s[3],
            same,
            s[1],
            None,
        ),
    ])
}
