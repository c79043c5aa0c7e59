//! Benchmark: the GLSL bilinear sampler against the driver's `VkSampler` on the same texture
//! and the same samples (a 2x magnified view), in the same run.

use anyhow::Result;

use super::{BenchOpts, BenchRow, Stats};
use crate::gpu::ops::sample2d::{self as op, Backend, Coords};
use crate::gpu::Gpu;
use crate::params::sample2d::GridTransform;
use crate::params::sampler::{Convention, Filter, Origin, SamplerParams, Wrap};
use crate::texture::{Format, Texture2D};

/// GLSL bilinear vs VkSampler bilinear, Msamples/s of GPU time.
pub fn benches(gpu: &Gpu, opts: &BenchOpts) -> Result<Vec<BenchRow>> {
    let name_of = |t: u32, s: u32| format!("sample2d bilinear RGBA8 {t}^2 -> {s}^2 samples");
    let (tsize, out) = if opts.quick {
        (1024, 2048)
    } else {
        (2048, 4096)
    };
    let name = name_of(tsize, out);
    if !opts.wants(&name) && !opts.wants("sample2d") {
        return Ok(Vec::new());
    }
    let tex = Texture2D::random(tsize, tsize, Format::Rgba8, 0xBE7C)?;
    let gt = op::upload(gpu, &tex, true)?;
    let params = SamplerParams::new(
        Filter::Linear,
        [Wrap::Repeat; 3],
        Convention::Center,
        Origin::UpperLeft,
    );
    let coords = Coords::Grid {
        width: out,
        height: out,
        transform: GridTransform::default().to_params(out, out, false),
    };
    // Both store packed RGBA8, so the store traffic (16 bytes a sample as f32) does not mask
    // the samplers' own cost.
    let glsl = op::prepare(
        gpu,
        &gt,
        &params,
        &coords,
        Backend::Glsl,
        op::Output::Unorm8,
    )?;
    let driver = op::prepare(
        gpu,
        &gt,
        &params,
        &coords,
        Backend::Driver,
        op::Output::Unorm8,
    )?;
    let probe = op::prepare(
        gpu,
        &gt,
        &params,
        &coords,
        Backend::PlainProbe,
        op::Output::Unorm8,
    )?;
    let samples = glsl.count() as f64;
    let msamp = |p: &op::Prepared| -> Result<f64> { Ok(samples / (p.run(gpu)? * 1e-9) / 1e6) };
    // Interleaved, so that the shared machine's load swings hit both alike.
    msamp(&glsl)?;
    msamp(&driver)?;
    msamp(&probe)?;
    let (mut g, mut d, mut p) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..opts.runs.max(5) {
        g.push(msamp(&glsl)?);
        d.push(msamp(&driver)?);
        p.push(msamp(&probe)?);
    }
    let anchor = Stats::of(&d);
    Ok(vec![
        BenchRow {
            name,
            unit: "Msamp/s".into(),
            higher_is_better: true,
            value: Stats::of(&g),
            anchor_name: "driver VkSampler (textureLod)".into(),
            anchor,
            goal: Some(1.5),
        },
        BenchRow {
            name: format!("  probe: plain 4-texelFetch bilinear {tsize}^2 -> {out}^2"),
            unit: "Msamp/s".into(),
            higher_is_better: true,
            value: Stats::of(&p),
            anchor_name: "driver VkSampler (textureLod)".into(),
            anchor,
            goal: None,
        },
    ])
}
