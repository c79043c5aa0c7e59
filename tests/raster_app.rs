//! The application-style pipeline (`raster_app.vert` + `.frag`), the rasterizer benchmark's
//! anchor, against the compute frame of the same mesh and scene: the same pixels covered at the
//! same depths (up to what the two snappings explain), culling included; a wrongly set anchor
//! shown to fail the check; its refusals.

mod common;

use texmap::gpu::ops::raster::{render, upload_texture};
use texmap::gpu::ops::raster_app::{coverage_differences, differences, prepare};
use texmap::gpu::ops::OpError;
use texmap::mesh::Mesh;
use texmap::pair::raster::params_for;
use texmap::params::raster::{setup, Cull, Interpolation, Mapping, Projection, Scene};
use texmap::params::sampler::ORIGIN_UPPER_LEFT;
use texmap::texture::{Format, Texture2D};

/// The anchor's departures from the compute frame and the most the snapping explains.
fn compare(mesh: &Mesh, scene: &Scene, anchor_scene: &Scene) -> (usize, u64, usize) {
    let gpu = common::gpu();
    let tex = Texture2D::procedural("uv-grid:256x128", Format::Rgba8).unwrap();
    let gtex = upload_texture(gpu, &tex).unwrap();
    let mut params = params_for(scene, Mapping::Uv, Interpolation::Perspective);
    params.sampler.origin = ORIGIN_UPPER_LEFT;
    let tris = setup(mesh, scene).unwrap();
    let g = render(gpu, &tris, &params, &gtex).unwrap();
    let mut app = prepare(gpu, anchor_scene, &params.sampler, &gtex, params.background).unwrap();
    app.upload(gpu, mesh).unwrap();
    app.run(gpu, &gtex).unwrap();
    let depth = app.read_depth(gpu).unwrap();
    let colour = app.read(gpu).unwrap();
    assert_eq!(colour.len(), depth.len());
    let (_, limit) = coverage_differences(&tris, gpu.info().sub_pixel_precision_bits);
    let covered = g.ids.iter().filter(|&&id| id != 0).count();
    common::assert_no_validation_errors(gpu);
    (differences(&g.ids, &g.depth, &depth), limit, covered)
}

#[test]
fn the_anchor_draws_the_compute_frames_pixels_culled_or_not() {
    let sphere = Mesh::sphere(64, 33).unwrap();
    let mut scene = Scene::new(160, 120);
    for cull in [Cull::None, Cull::Back] {
        scene.cull = cull;
        let (differ, limit, covered) = compare(&sphere, &scene, &scene);
        assert!(
            covered > 5000,
            "{cull:?}: the sphere covers {covered} pixels"
        );
        assert!(
            differ as u64 <= limit,
            "{cull:?}: {differ} pixels differ, limit {limit}"
        );
    }
    let mut oblique = Scene::new(128, 128);
    oblique.eye = [-3.0, 1.2, 0.9];
    oblique.projection = Projection::Ortho(1.5);
    let (differ, limit, _) = compare(&Mesh::cube(), &oblique, &oblique);
    assert!(
        differ as u64 <= limit,
        "cube: {differ} pixels differ, limit {limit}"
    );
}

#[test]
fn a_wrong_anchor_fails_the_check() {
    let sphere = Mesh::sphere(64, 33).unwrap();
    let mut scene = Scene::new(160, 120);
    scene.cull = Cull::Back;
    // The anchor culling the front faces shows the sphere's inside: its far side's depths.
    let mut front = scene;
    front.cull = Cull::Front;
    let (differ, limit, covered) = compare(&sphere, &scene, &front);
    assert!(
        differ as u64 > limit,
        "front culling: {differ} of {covered} differ, limit {limit}"
    );
    assert!(
        differ > covered / 2,
        "front culling: only {differ} of {covered} differ"
    );
    // Another camera: the picture moves.
    let mut moved = scene;
    moved.eye = [-3.0, 0.3, 0.0];
    let (differ, limit, _) = compare(&sphere, &scene, &moved);
    assert!(
        differ as u64 > limit,
        "moved camera: {differ} differ, limit {limit}"
    );
}

#[test]
fn the_anchor_refuses_what_it_cannot_draw() {
    let gpu = common::gpu();
    let tex = Texture2D::procedural("uv-grid:64x32", Format::Rgba8).unwrap();
    let gtex = upload_texture(gpu, &tex).unwrap();
    let mut scene = Scene::new(64, 64);
    let mut params = params_for(&scene, Mapping::Uv, Interpolation::Perspective);
    params.sampler.origin = ORIGIN_UPPER_LEFT;
    scene.projection = Projection::Screen;
    let e = prepare(gpu, &scene, &params.sampler, &gtex, params.background)
        .err()
        .expect("the screen projection has no camera");
    assert!(e.to_string().contains("screen projection"), "{e}");
    let scene = Scene::new(64, 64);
    let srgb = upload_texture(
        gpu,
        &Texture2D::procedural("uv-grid:64x32", Format::Rgba8Srgb).unwrap(),
    )
    .unwrap();
    let e = prepare(gpu, &scene, &params.sampler, &srgb, params.background)
        .err()
        .expect("sRGB is refused");
    assert!(matches!(e, OpError::DriverUnsupported { .. }), "{e}");
    // An index past the vertices is refused before the device reads it.
    let mut app = prepare(gpu, &scene, &params.sampler, &gtex, params.background).unwrap();
    let mut bad = Mesh::cube();
    bad.indices[3][1] = bad.positions.len() as u32;
    let e = app.upload(gpu, &bad).expect_err("an index out of range");
    assert!(
        e.to_string().contains("index") || e.to_string().contains("vertex"),
        "{e}"
    );
    common::assert_no_validation_errors(gpu);
}
