//! Benchmark: the GLSL bilinear sampler against the driver's `VkSampler` on the same texture
//! and the same samples (a 2x magnified view), in the same run.
//!
//! The figure of merit compares the two samplers under one harness: both group their samples
//! in tiles of the same size and store them the same way (packed RGBA8, pixel pairs in 64-bit
//! words), so the ratio is the samplers' own. Further rows show the driver in the harness the
//! issue's probe used (four samples per invocation, one 32-bit store each), the plain
//! texelFetch probe in it, and the store floor: the tiles' stores with no sampling at all, the
//! ceiling of any sampler that stores this way.

use anyhow::Result;

use super::{measure_interleaved, BenchOpts, BenchRow};
use crate::gpu::ops::sample2d::{self as op, Backend, Coords, Output};
use crate::gpu::Gpu;
use crate::params::sample2d::GridTransform;
use crate::params::sampler::{Convention, Filter, Origin, SamplerParams, Wrap};
use crate::texture::{Format, Texture2D};

fn sizes(opts: &BenchOpts) -> (u32, u32) {
    if opts.quick {
        (1024, 2048)
    } else {
        (2048, 4096)
    }
}

/// The benchmark's printed name.
pub fn name(opts: &BenchOpts) -> String {
    let (tsize, out) = sizes(opts);
    format!("sample2d bilinear RGBA8 {tsize}^2 -> {out}^2 samples")
}

/// GLSL bilinear vs VkSampler bilinear, Msamples/s of GPU time.
pub fn benches(gpu: &Gpu, opts: &BenchOpts) -> Result<Vec<BenchRow>> {
    let (tsize, out) = sizes(opts);
    let name = name(opts);
    if !opts.wants(&name) {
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
    harness_rows(
        gpu,
        opts,
        name,
        &gt,
        &params,
        crate::gpu::ops::sample::Coords::from(&coords),
        "driver VkSampler",
    )
}

/// The rows of the samplers' one harness, for either image type: the GLSL sampler (`Glsl`,
/// tiles) vs the driver oracle (`vk` names it) in the same tiles and stores, the same vs the
/// driver's one-sample harness, the plain texelFetch probe (2D RGBA8), and the store floor.
pub(super) fn harness_rows(
    gpu: &Gpu,
    opts: &BenchOpts,
    name: String,
    img: &op::GpuTexture2D,
    params: &SamplerParams,
    coords: crate::gpu::ops::sample::Coords,
    vk: &str,
) -> Result<Vec<BenchRow>> {
    let prep =
        |backend, tiles| op::prepare_with(gpu, img, params, coords, backend, Output::Unorm8, tiles);
    let probe = |p, tiles| op::prepare_probe(gpu, img, params, coords, p, Output::Unorm8, tiles);
    let glsl = prep(Backend::Glsl, true)?;
    let driver = prep(Backend::Driver, true)?;
    let driver_single = prep(Backend::Driver, false)?;
    let floor = probe(op::Probe::StoreFloor, true)?;
    let plain = if img.info.dims == 2 {
        Some(probe(op::Probe::PlainTexelFetch, false)?)
    } else {
        None
    };
    let samples = glsl.count() as f64;
    let msamp = |p: &op::Prepared| -> Result<f64> { Ok(samples / (p.run(gpu)? * 1e-9) / 1e6) };
    type Run<'a> = Box<dyn FnMut() -> Result<f64> + 'a>;
    let mut fs: Vec<Run> = vec![
        Box::new(|| msamp(&glsl)),
        Box::new(|| msamp(&driver)),
        Box::new(|| msamp(&driver_single)),
        Box::new(|| msamp(&floor)),
    ];
    if let Some(p) = &plain {
        fs.push(Box::new(move || msamp(p)));
    }
    let mut runs: Vec<&mut dyn FnMut() -> Result<f64>> =
        fs.iter_mut().map(|f| f.as_mut() as _).collect();
    let s = measure_interleaved(opts.runs.max(5), &mut runs)?;
    let row = BenchRow::msamp;
    let same = format!("{vk}, same tiles+stores");
    let single = format!("{vk}, 4/invocation, u32");
    let mut rows = vec![
        row(name, s[0], &same, s[1], Some(1.5)),
        row(
            "  the same, vs the issue's driver harness".into(),
            s[0],
            &single,
            s[2],
            None,
        ),
    ];
    if plain.is_some() {
        rows.push(row(
            "  probe: plain 4-texelFetch bilinear, 4/invocation, u32".into(),
            s[4],
            &single,
            s[2],
            None,
        ));
    }
    rows.push(row(
        "  probe: store floor (tiles' stores, no sampling)".into(),
        s[3],
        &same,
        s[1],
        None,
    ));
    Ok(rows)
}

/// The trilinear benchmark's texture size and output size.
fn trilinear_sizes(opts: &BenchOpts) -> (u32, u32) {
    if opts.quick {
        (1024, 512)
    } else {
        (2048, 1024)
    }
}

/// The trilinear benchmark's printed name.
pub fn trilinear_name(opts: &BenchOpts) -> String {
    let (tsize, out) = trilinear_sizes(opts);
    format!("sample2d trilinear (mip linear) RGBA8 {tsize}^2 chain -> {out}^2, lambda 1.5")
}

/// GLSL trilinear (bilinear within levels, mip linear) against the driver's `VkSampler` on a
/// minified view (2.83 texels per pixel: lambda 1.5, halfway between levels 1 and 2), the
/// same chain and samples, under one harness: both in grid tiles storing packed RGBA8 (the
/// GLSL's tiles share taps per level, both levels' footprints proven by the host). A further
/// row has the driver one sample at a time.
pub fn trilinear_benches(gpu: &Gpu, opts: &BenchOpts) -> Result<Vec<BenchRow>> {
    use crate::gpu::ops::sample2d::{Lod, LodPoints};
    use crate::params::lod::{LodParams, Mipmap, SOURCE_GRADIENTS};
    let (tsize, out) = trilinear_sizes(opts);
    let name = trilinear_name(opts);
    if !opts.wants(&name) {
        return Ok(Vec::new());
    }
    let tex = Texture2D::random(tsize, tsize, Format::Rgba8, 0x7A1)?;
    let levels = crate::params::mip::full_levels([tsize, tsize, 1]);
    let chain = crate::reference::lod::chain(&tex, levels)?;
    let gt = op::upload_chain(gpu, &chain, true)?;
    let params = SamplerParams::new(
        Filter::Linear,
        [Wrap::Repeat; 3],
        Convention::Center,
        Origin::UpperLeft,
    );
    let view = GridTransform {
        scale: std::f64::consts::SQRT_2 * out as f64 / tsize as f64 * 2.0,
        ..GridTransform::default()
    };
    let coords = Coords::Grid {
        width: out,
        height: out,
        transform: view.to_params(out, out, false),
    };
    let lod = Lod {
        params: LodParams::new(Mipmap::Linear, levels, SOURCE_GRADIENTS),
        points: LodPoints::View,
    };
    let prep = |backend, tiles| {
        op::prepare_lod(
            gpu,
            &gt,
            &params,
            Some(&lod),
            &coords,
            backend,
            Output::Unorm8,
            tiles,
        )
    };
    let glsl = prep(Backend::Glsl, true)?;
    let driver_single = prep(Backend::Driver, false)?;
    let driver_tiles = prep(Backend::Driver, true)?;
    let samples = glsl.count() as f64;
    let msamp = |p: &op::Prepared| -> Result<f64> { Ok(samples / (p.run(gpu)? * 1e-9) / 1e6) };
    let s = measure_interleaved(
        opts.runs.max(5),
        &mut [
            &mut || msamp(&glsl),
            &mut || msamp(&driver_single),
            &mut || msamp(&driver_tiles),
        ],
    )?;
    let row = BenchRow::msamp;
    Ok(vec![
        row(
            name,
            s[0],
            "driver VkSampler textureGrad, same tiles+stores",
            s[2],
            Some(1.0),
        ),
        row(
            "  the same, vs the driver one sample at a time".into(),
            s[0],
            "driver VkSampler textureGrad, 4/invocation",
            s[1],
            None,
        ),
    ])
}
