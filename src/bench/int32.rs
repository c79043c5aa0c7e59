//! Benchmarks of the 32-bit shader variants (shaders/common/int64.glsl: no `shaderInt64`, no
//! 64-bit atomics) against the 64-bit ones the device runs by default, in the same run: the
//! rasterizer's colour frame (its visibility pass two 32-bit atomic passes instead of one 64-bit
//! pass) and the odd RGBA8 mip chain (the tiled fused step's magic division by `umulExtended`
//! instead of a u64 multiply). The 32-bit variants run on a second `Gpu` of the same device
//! opened with [`INT64_FEATURES`] disabled; each pair's outputs are compared byte for byte after
//! the timing, and a difference fails the benchmark.

use anyhow::{ensure, Result};

use super::{measure_interleaved, BenchOpts, BenchRow};
use crate::gpu::ops::mip::{self as mip_op, MipOptions};
use crate::gpu::ops::raster as raster_op;
use crate::gpu::{Gpu, Int64Variant, INT64_FEATURES};
use crate::mesh::Mesh;
use crate::pair::mip::random_base;
use crate::pair::raster::params_for;
use crate::params::mip::full_levels;
use crate::params::raster::{setup, Interpolation, Mapping, Scene};
use crate::texture::{Format, Texture2D};

/// What the anchors of these rows run.
const ANCHOR: &str = "the same, 64-bit variant (INT64=1 INT64_ATOMICS=1)";

/// The printed names: the raster row, the mip row.
pub fn names(opts: &BenchOpts) -> [String; 2] {
    let (s, r, side) = super::raster::sizes(opts);
    let odd = super::mip::odd_size(opts);
    [
        format!("raster sphere:{s},{r} {side}^2 colour out, 32-bit variant (INT64=0)"),
        format!(
            "mip chain RGBA8 {}x{} (odd), GLSL, 32-bit variant (INT64=0)",
            odd[0], odd[1]
        ),
    ]
}

/// The rows, where the device runs a 64-bit variant to compare with (none otherwise).
pub fn benches(gpu: &Gpu, opts: &BenchOpts) -> Result<Vec<BenchRow>> {
    let [raster_name, mip_name] = names(opts);
    if !opts.wants(&raster_name) && !opts.wants(&mip_name) {
        return Ok(Vec::new());
    }
    if gpu.info().int64_variant() == Int64Variant::NARROW {
        log::info!(
            "{}: runs the 32-bit variants already; no 64-bit rows to compare with",
            gpu.info().name
        );
        return Ok(Vec::new());
    }
    let narrow = gpu.reopen_without(&INT64_FEATURES)?;
    ensure!(
        narrow.info().int64_variant() == Int64Variant::NARROW,
        "the second device still runs a 64-bit variant: {:?}",
        narrow.info().int64_variant()
    );
    let mut rows = Vec::new();
    if opts.wants(&raster_name) {
        rows.extend(raster_rows(gpu, &narrow, opts, &raster_name)?);
    }
    if opts.wants(&mip_name) {
        rows.extend(mip_rows(gpu, &narrow, opts, &mip_name)?);
    }
    Ok(rows)
}

/// The raster benchmark's colour frame on both devices (host wall time, timestamps off as in
/// [`super::raster`]).
fn raster_rows(gpu: &Gpu, narrow: &Gpu, opts: &BenchOpts, name: &str) -> Result<Vec<BenchRow>> {
    let (seg, rings, side) = super::raster::sizes(opts);
    let mesh = Mesh::sphere(seg, rings)?;
    let scene = Scene::new(side, side);
    let mut params = params_for(&scene, Mapping::Uv, Interpolation::Perspective);
    params.sampler.origin = crate::params::sampler::ORIGIN_UPPER_LEFT;
    let tex = Texture2D::procedural("uv-grid:1024x512", Format::Rgba8)?;
    let tris = setup(&mesh, &scene)?;
    let stamps = (gpu.timestamps(), narrow.timestamps());
    gpu.set_timestamps(false);
    narrow.set_timestamps(false);
    let run = || -> Result<Vec<BenchRow>> {
        let wtex = raster_op::upload_texture(gpu, &tex)?;
        let ntex = raster_op::upload_texture(narrow, &tex)?;
        let wide = raster_op::prepare_with(gpu, &tris, &params, &wtex, raster_op::Outputs::Color)?;
        let thin =
            raster_op::prepare_with(narrow, &tris, &params, &ntex, raster_op::Outputs::Color)?;
        let mut passes = (Vec::new(), Vec::new());
        let s = measure_interleaved(
            opts.runs.max(5),
            &mut [
                &mut || {
                    let (a, b) = wide.run(gpu, &wtex)?;
                    passes.0.push(a);
                    Ok(a + b)
                },
                &mut || {
                    let (a, b) = thin.run(narrow, &ntex)?;
                    passes.1.push(a);
                    Ok(a + b)
                },
            ],
        )?;
        let (w, n) = (wide.read(gpu, 0.0, 0.0)?, thin.read(narrow, 0.0, 0.0)?);
        ensure!(
            w.vis == n.vis,
            "{name}: the 32-bit visibility keys differ from the 64-bit ones"
        );
        ensure!(
            w.color == n.color,
            "{name}: the 32-bit colours differ from the 64-bit ones"
        );
        let probe = |v: &[f64]| super::Stats::of(&v[1..]);
        Ok(vec![
            BenchRow::ms(name.to_string(), s[1], ANCHOR, s[0], None),
            BenchRow::ms(
                "  probe: clear + visibility passes (two 32-bit atomicMin passes)".into(),
                probe(&passes.1),
                "clear + visibility pass, one 64-bit atomicMin",
                probe(&passes.0),
                None,
            ),
        ])
    };
    let rows = run();
    gpu.set_timestamps(stamps.0);
    narrow.set_timestamps(stamps.1);
    rows
}

/// The odd RGBA8 chain (GPU time summed over the dispatches) on both devices.
fn mip_rows(gpu: &Gpu, narrow: &Gpu, opts: &BenchOpts, name: &str) -> Result<Vec<BenchRow>> {
    let odd = super::mip::odd_size(opts);
    let base = random_base([odd[0], odd[1], 1], Format::Rgba8)?;
    let levels = full_levels(base.size);
    narrow.set_timestamps(gpu.timestamps());
    let wide = mip_op::prepare(gpu, &base, levels, &MipOptions::default())?;
    let thin = mip_op::prepare(narrow, &base, levels, &MipOptions::default())?;
    let s = measure_interleaved(
        opts.runs.max(5),
        &mut [&mut || Ok(wide.run(gpu)? * 1e-6), &mut || {
            Ok(thin.run(narrow)? * 1e-6)
        }],
    )?;
    ensure!(
        wide.read(gpu)? == thin.read(narrow)?,
        "{name}: the 32-bit chain differs from the 64-bit one"
    );
    Ok(vec![BenchRow::ms(
        name.to_string(),
        s[1],
        ANCHOR,
        s[0],
        None,
    )])
}
