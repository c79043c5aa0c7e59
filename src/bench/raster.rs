//! Benchmark: the compute rasterizer (`raster.comp` + `raster_resolve.comp`) against the
//! driver's graphics pipeline (`raster_driver.vert` + `.frag`) on the same setup records and
//! the same texture, in the same run: a textured sphere with depth. Two pairs, each writing the
//! same outputs: the compute frame with colours alone (`Outputs::Color`) against the lean
//! pipeline an application would draw with (the driver's `VkSampler`, one RGBA8 colour
//! attachment and the depth), and the compute frame with every output against the oracle
//! pipeline (the project's sampler; colour, id, uv and normal attachments). The oracle's frame is
//! compared with the compute frame (ids, coverage, depth, colour: `cases::raster::check_driver`)
//! after the timing, and a failed comparison fails the benchmark; the lean frame's largest
//! colour difference from the compute frame is logged.

use anyhow::{ensure, Result};

use super::{measure_interleaved, BenchOpts, BenchRow};
use crate::cases::raster::{check_driver, params_for};
use crate::cases::CaseResult;
use crate::gpu::ops::raster as op;
use crate::gpu::ops::raster_driver::{self, Sampling};
use crate::gpu::Gpu;
use crate::mesh::Mesh;
use crate::params::raster::{setup, Interpolation, Mapping, Scene};
use crate::texture::{Format, Texture2D};

/// `(segments, rings, side)`: `sphere:362,182` has `362 * (2 * 182 - 2) = 131044` triangles
/// (the 131k, facets about square), drawn at 1024x1024.
pub(super) fn sizes(opts: &BenchOpts) -> (u32, u32, u32) {
    if opts.quick {
        (128, 65, 256)
    } else {
        (362, 182, 1024)
    }
}

/// The benchmark's printed name.
pub fn name(opts: &BenchOpts) -> String {
    let (s, r, side) = sizes(opts);
    let tris = s * (2 * r - 2);
    format!(
        "raster sphere:{s},{r} ({}k tris) {side}^2 textured+depth, colour out",
        (tris + 500) / 1000
    )
}

/// Compute frames (clear, visibility, resolve) against the driver's draws (clears and draw),
/// interleaved, in host wall time from recording to the fence, summed over the frame's
/// submissions (the compute frame's three cost it two extra fence round trips, ~0.2 ms); the
/// visibility and resolve passes alone as probes. Timestamps are off here: on lavapipe they
/// did not bracket this work (a compute frame of ~150 ms wall read 0.05-3 ms between its
/// timestamps once a draw had run in the process).
pub fn benches(gpu: &Gpu, opts: &BenchOpts) -> Result<Vec<BenchRow>> {
    let name = name(opts);
    if !opts.wants(&name) {
        return Ok(Vec::new());
    }
    let timestamps = gpu.timestamps();
    gpu.set_timestamps(false);
    let rows = run(gpu, opts, &name);
    gpu.set_timestamps(timestamps);
    rows
}

fn run(gpu: &Gpu, opts: &BenchOpts, name: &str) -> Result<Vec<BenchRow>> {
    let (seg, rings, side) = sizes(opts);
    let mesh = Mesh::sphere(seg, rings)?;
    let scene = Scene::new(side, side);
    let mut params = params_for(&scene, Mapping::Uv, Interpolation::Perspective);
    // The VkSampler's origin (the mesh's uv then map the texture upside down: the same on all).
    params.sampler.origin = crate::params::sampler::ORIGIN_UPPER_LEFT;
    let tex = Texture2D::procedural("uv-grid:1024x512", Format::Rgba8)?;
    let tris = setup(&mesh, &scene)?;
    let gtex = op::upload_texture(gpu, &tex)?;
    let compute = op::prepare(gpu, &tris, &params, &gtex)?;
    let colour = op::prepare_with(gpu, &tris, &params, &gtex, op::Outputs::Color)?;
    let driver = raster_driver::prepare(gpu, &tris, &params, &gtex)?;
    let lean = raster_driver::prepare_with(gpu, &tris, &params, &gtex, Sampling::VkSampler)?;
    let mut passes = Vec::new();
    let s = measure_interleaved(
        opts.runs.max(5),
        &mut [
            &mut || {
                let (a, b) = colour.run(gpu, &gtex)?;
                passes.push((a, b));
                Ok(a + b)
            },
            &mut || Ok(lean.run(gpu, &gtex)?),
            &mut || {
                let (a, b) = compute.run(gpu, &gtex)?;
                Ok(a + b)
            },
            &mut || Ok(driver.run(gpu, &gtex)?),
        ],
    )?;
    // The last run of each left its frame: compare them.
    let g = compute.read(gpu, 0.0, 0.0)?;
    let gc = colour.read(gpu, 0.0, 0.0)?;
    ensure!(
        gc.color == g.color,
        "{name}: the colour-only resolve differs from the full one"
    );
    let d = driver.read(gpu, 0.0)?;
    let mut r = CaseResult::new();
    let diff = check_driver(&mut r, &tris, &params, &tex, &d, &g, "compute")?;
    for note in &r.notes {
        log::info!("{name}: {note}");
    }
    if let Some(px) = lean.read_unorm8(gpu)? {
        let max = px
            .iter()
            .zip(&g.color)
            .flat_map(|(l, c)| (0..4).map(move |k| (l[k] as f64 / 255.0 - c[k] as f64).abs()))
            .fold(0.0f64, f64::max);
        log::info!(
            "{name}: lean pipeline (VkSampler, RGBA8) vs compute colour: max |d| {max:.4} \
             (the driver's 8-bit sampler path and RGBA8 rounding, reported)"
        );
    }
    let failed: Vec<String> = r
        .checks
        .iter()
        .filter(|c| !c.comparison.passed)
        .map(|c| c.comparison.to_string())
        .collect();
    ensure!(
        failed.is_empty(),
        "{name}: the driver's frame differs from the compute frame:\n{}",
        failed.join("\n")
    );
    let stats = |f: fn(&(f64, f64)) -> f64| {
        // Skip the warm-up run.
        let v: Vec<f64> = passes.iter().skip(1).map(f).collect();
        super::Stats::of(&v)
    };
    let anchor = "driver pipeline, VkSampler, RGBA8+depth";
    Ok(vec![
        BenchRow::ms(name.to_string(), s[0], anchor, s[1], Some(1.0)),
        BenchRow::ms(
            "  every output (id, depth, uv, normal, colour)".into(),
            s[2],
            &format!(
                "driver oracle, GLSL sampler, 4 outputs (ids differ: {} px)",
                diff.ids
            ),
            s[3],
            None,
        ),
        BenchRow::ms(
            "  probe: colour frame's clear + visibility pass (atomicMin)".into(),
            stats(|p| p.0),
            anchor,
            s[1],
            None,
        ),
        BenchRow::ms(
            "  probe: colour frame's resolve pass".into(),
            stats(|p| p.1),
            anchor,
            s[1],
            None,
        ),
    ])
}
