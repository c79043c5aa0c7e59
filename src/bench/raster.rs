//! Benchmark: the compute rasterizer (`raster.comp` + `raster_resolve.comp`) against what an
//! application would draw the same scene with, in the same run. The anchor
//! ([`crate::gpu::ops::raster_app`]) is an indexed draw from a buffer of the mesh's unique
//! vertices, uv the only varying, the driver's `VkSampler`, RGBA8 colour and depth, and the
//! scene's culling in the pipeline; the compute frame writes colours alone, packed as RGBA8
//! codes (`Outputs::Rgba8`, the 8-bit codes a PNG of the float colours holds), and culls in its
//! setup. Three scenes: the 131k-triangle sphere and a sphere of about 1M tiny
//! triangles (`sphere:1024,490`), each with culling off and with back faces culled on both
//! sides, and a cube of 12 large ones. Rows:
//! - GPU only: the frame's submissions, host wall time from recording to the fence (the mesh
//!   already on the device on both sides, the compute frame's setup records too);
//! - whole frame: mesh in host memory to image in host memory (the compute frame's host setup,
//!   its buffers and the readback; the anchor's vertex and index upload and readback);
//! - the compute frame with every output against the driver oracle (`raster_driver.*`: the
//!   project's sampler, colour, id, uv and normal attachments), whose frame is compared with
//!   the compute frame (`pair::raster::check_driver`): a failed comparison fails the benchmark;
//! - the packed frame's two routes against each other (`op::Route`: binned, visibility and
//!   resolve in one pass, and two passes), and probes: the two-pass frame's passes.
//!
//! Every anchor's coverage is checked against the compute frame's
//! ([`raster_app::coverage_differences`]) so a mis-set anchor (a flipped y, the wrong winding)
//! fails the benchmark instead of winning it.

use std::time::Instant;

use anyhow::{ensure, Result};

use super::{measure_interleaved, BenchOpts, BenchRow, Stats};
use crate::compare::checks::CaseResult;
use crate::compare::DriverPolicy;
use crate::gpu::ops::raster::{self as op, RasterTexture};
use crate::gpu::ops::{raster_app, raster_driver};
use crate::gpu::Gpu;
use crate::mesh::Mesh;
use crate::pair::raster::{check_driver, params_for};
use crate::params::raster::{
    setup, setup_with_bits, Cull, Interpolation, Mapping, RasterParams, RasterTri, Scene,
};
use crate::texture::{rgba8_mismatches, Format, Texture2D};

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

/// Every row of the three scenes. Timestamps are off here: on lavapipe they did not bracket
/// this work (a compute frame of ~150 ms wall read 0.05-3 ms between its timestamps once a draw
/// had run in the process), so both sides are host wall time from recording to the fence of
/// one submission (the compute frame's passes apart by barriers: `Prepared::run_frame`); the
/// probes time the passes as submissions of their own.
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

/// The anchor's row name.
const APP: &str = "driver, indexed unique vertices, uv only, VkSampler, RGBA8+depth";

/// The colour frame's parameters for `scene` (uv mapping, the `VkSampler`'s upper-left origin:
/// the mesh's uv then map the texture upside down, the same on both sides).
fn colour_params(scene: &Scene) -> RasterParams {
    let mut params = params_for(scene, Mapping::Uv, Interpolation::Perspective);
    params.sampler.origin = crate::params::sampler::ORIGIN_UPPER_LEFT;
    params
}

/// One scene's pair: the compute colour frame against the application-style pipeline, GPU only
/// and whole frame, after checking that both cover the same pixels.
fn pair(
    gpu: &Gpu,
    opts: &BenchOpts,
    gtex: &RasterTexture,
    mesh: &Mesh,
    scene: &Scene,
    label: &str,
) -> Result<[Stats; 4]> {
    let params = colour_params(scene);
    let tris = setup(mesh, scene)?;
    let colour = op::prepare_with(gpu, &tris, &params, gtex, op::Outputs::Rgba8)?;
    let mut app = raster_app::prepare(gpu, scene, &params.sampler, gtex, params.background)?;
    app.upload(gpu, mesh)?;
    check_coverage(gpu, &tris, &params, gtex, &app, label)?;
    let whole_compute = || -> Result<f64> {
        let t = Instant::now();
        let tris = setup(mesh, scene)?;
        let f = op::prepare_with(gpu, &tris, &params, gtex, op::Outputs::Rgba8)?;
        f.run_frame(gpu, gtex)?;
        std::hint::black_box(f.read_rgba8(gpu)?);
        Ok(t.elapsed().as_secs_f64() * 1e3)
    };
    let mut whole_app = raster_app::prepare(gpu, scene, &params.sampler, gtex, params.background)?;
    let s = measure_interleaved(
        opts.runs.max(5),
        &mut [
            &mut || colour.run_frame(gpu, gtex).map_err(Into::into),
            &mut || Ok(app.run(gpu, gtex)?),
            &mut || whole_compute(),
            &mut || {
                let t = Instant::now();
                whole_app.upload(gpu, mesh)?;
                whole_app.run(gpu, gtex)?;
                std::hint::black_box(whole_app.read(gpu)?);
                Ok(t.elapsed().as_secs_f64() * 1e3)
            },
        ],
    )?;
    Ok([s[0], s[1], s[2], s[3]])
}

/// Fails where the anchor's coverage (depth below the clear value) or depth departs from the
/// compute frame's (a record's id, its depth) at more pixels than the snapping explains
/// ([`raster_app::coverage_differences`]); logs the count.
fn check_coverage(
    gpu: &Gpu,
    tris: &[RasterTri],
    params: &RasterParams,
    gtex: &RasterTexture,
    app: &raster_app::AppPipeline,
    label: &str,
) -> Result<()> {
    let full = op::prepare(gpu, tris, params, gtex)?;
    let (a, b) = full.run(gpu, gtex)?;
    let g = full.read(gpu, a, b)?;
    app.run(gpu, gtex)?;
    let depth = app.read_depth(gpu)?;
    let differ = raster_app::differences(&g.ids, &g.depth, &depth);
    let (expected, limit) =
        raster_app::coverage_differences(tris, gpu.info().sub_pixel_precision_bits);
    let covered = g.ids.iter().filter(|&&id| id != 0).count();
    log::info!(
        "{label}: the anchor's coverage differs from the compute frame's at {differ} of {covered} \
         covered pixels of {} (snapping explains about {expected:.0}, at most {limit})",
        g.ids.len()
    );
    ensure!(
        differ as u64 <= limit,
        "{label}: the application-style anchor covers {differ} pixels differently from the \
         compute frame ({covered} covered), over the {limit} the two snappings explain: the \
         anchor is not drawing the same scene"
    );
    Ok(())
}

fn run(gpu: &Gpu, opts: &BenchOpts, name: &str) -> Result<Vec<BenchRow>> {
    let (seg, rings, side) = sizes(opts);
    let mesh = Mesh::sphere(seg, rings)?;
    let scene = Scene::new(side, side);
    let params = colour_params(&scene);
    let tex = Texture2D::procedural("uv-grid:1024x512", Format::Rgba8)?;
    let gtex = op::upload_texture(gpu, &tex)?;
    let mut rows = Vec::new();
    let pair_rows = |rows: &mut Vec<BenchRow>, label: &str, s: [Stats; 4], goal| {
        rows.push(BenchRow::ms(label.to_string(), s[0], APP, s[1], goal));
        rows.push(BenchRow::ms(
            "  whole frame: mesh in memory to image in memory, setup included".into(),
            s[2],
            "the same driver draw, vertex upload and readback included",
            s[3],
            None,
        ));
    };
    let s = pair(gpu, opts, &gtex, &mesh, &scene, name)?;
    pair_rows(&mut rows, name, s, Some(1.0));
    let mut culled = scene;
    culled.cull = Cull::Back;
    let label = "  back faces culled on both sides";
    let s = pair(gpu, opts, &gtex, &mesh, &culled, label)?;
    pair_rows(&mut rows, label, s, Some(1.0));
    // About 1M triangles, 877k records after culling and clipping (the records live in an
    // image of texels, not one storage buffer, so lavapipe's 128 MiB range does not bound them).
    let (tseg, trings) = if opts.quick { (256, 130) } else { (1024, 490) };
    let tiny = Mesh::sphere(tseg, trings)?;
    let label = format!(
        "  tiny triangles: sphere:{tseg},{trings} ({}k tris)",
        (tiny.triangles() + 500) / 1000
    );
    let s = pair(gpu, opts, &gtex, &tiny, &scene, &label)?;
    pair_rows(&mut rows, &label, s, Some(1.0));
    let label = "  tiny triangles, back faces culled on both sides";
    let s = pair(gpu, opts, &gtex, &tiny, &culled, label)?;
    pair_rows(&mut rows, label, s, Some(1.0));
    // The cube seen obliquely, three faces in view: few, large triangles.
    let mut near = scene;
    near.eye = [-3.0, 1.2, 0.9];
    let label = "  large triangles: cube (12 tris), eye (-3, 1.2, 0.9)";
    let s = pair(gpu, opts, &gtex, &Mesh::cube(), &near, label)?;
    pair_rows(&mut rows, label, s, Some(1.0));
    rows.extend(oracle_rows(
        gpu, opts, &mesh, &scene, &params, &tex, &gtex, name,
    )?);
    Ok(rows)
}

/// The compute frame with every output against the driver oracle, the packed frame's routes
/// against each other, and the two-pass frame's passes as probes.
#[allow(clippy::too_many_arguments)]
fn oracle_rows(
    gpu: &Gpu,
    opts: &BenchOpts,
    mesh: &Mesh,
    scene: &Scene,
    params: &RasterParams,
    tex: &Texture2D,
    gtex: &RasterTexture,
    name: &str,
) -> Result<Vec<BenchRow>> {
    // The oracle's records snap to the device's sub-pixel grid (SwiftShader's 1/16), as the
    // raster cases' do, so its ids and coverage compare exactly; lavapipe's is texmap's 1/256.
    let bits = crate::pair::raster::oracle_sub_pixel_bits(gpu);
    let tris = setup_with_bits(mesh, scene, bits)?;
    let compute = op::prepare(gpu, &tris, params, gtex)?;
    let colour = op::prepare_routed(
        gpu,
        &tris,
        params,
        gtex,
        op::Outputs::Rgba8,
        op::Route::TwoPass,
    )?;
    let binned = op::prepare_with(gpu, &tris, params, gtex, op::Outputs::Rgba8)?;
    let driver = raster_driver::prepare(gpu, &tris, params, gtex)?;
    let mut passes = Vec::new();
    let s = measure_interleaved(
        opts.runs.max(5),
        &mut [
            &mut || {
                let (a, b) = compute.run(gpu, gtex)?;
                Ok(a + b)
            },
            &mut || Ok(driver.run(gpu, gtex)?),
            &mut || {
                let (a, b) = colour.run(gpu, gtex)?;
                passes.push((a, b));
                Ok(a + b)
            },
            &mut || {
                let (a, b) = binned.run(gpu, gtex)?;
                Ok(a + b)
            },
        ],
    )?;
    // The last run of each left its frame: compare them.
    let g = compute.read(gpu, 0.0, 0.0)?;
    // Exact: the packed codes are write_png's quantisation of the same float colours.
    for (frame, route) in [(&colour, "two-pass"), (&binned, "binned")] {
        let differ = rgba8_mismatches(&frame.read_rgba8(gpu)?, &g.color);
        ensure!(
            differ == 0,
            "{name}: the {route} packed colour frame differs from the full one's quantised \
             colours at {differ} of {} pixels",
            g.color.len()
        );
    }
    let d = driver.read(gpu, 0.0)?;
    let mut r = CaseResult::new();
    let policy = DriverPolicy::for_driver(gpu.info().driver_id);
    let diff = check_driver(&mut r, &policy, &tris, params, tex, &d, &g, "compute")?;
    for note in &r.notes {
        log::info!("{name}: {note}");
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
        Stats::of(&v)
    };
    let colour_frame = "the two-pass colour frame, whole";
    let route = if binned.binned() {
        "binned: visibility and resolve in one pass"
    } else {
        "auto route, two-pass here"
    };
    Ok(vec![
        BenchRow::ms(
            "  every output (id, depth, uv, normal, colour)".into(),
            s[0],
            &format!(
                "driver oracle, records pulled, GLSL sampler, 4 outputs (ids differ: {} px)",
                diff.ids
            ),
            s[1],
            None,
        ),
        BenchRow::ms(
            format!("  colour frame, {route}"),
            s[3],
            "the two-pass colour frame (visibility, then resolve)",
            s[2],
            None,
        ),
        BenchRow::ms(
            "  probe: two-pass colour frame's visibility pass (atomicMin)".into(),
            stats(|p| p.0),
            colour_frame,
            s[2],
            None,
        ),
        BenchRow::ms(
            "  probe: two-pass colour frame's resolve pass".into(),
            stats(|p| p.1),
            colour_frame,
            s[2],
            None,
        ),
    ])
}
