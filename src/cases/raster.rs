//! Cases for the rasterizer: GPU (`raster.comp` + `raster_resolve.comp`) against the CPU
//! reference on the same setup records. Coverage, ids and depth are compared bit for bit (the
//! same integers and the same correctly rounded f32 steps); uv, normals and colours within
//! bounds derived from the f32 arithmetic. The analytic scenes (a plane and a sphere in
//! perspective) hold the reference itself against ray casting.

use std::f64::consts::PI;

use anyhow::Result;

use super::{Case, CaseResult};
use crate::compare::{Field, Tolerance};
use crate::mesh::Mesh;
use crate::params::noise::BaseNoise;
use crate::params::raster::{
    setup, Interpolation, Mapping, Projection, RasterParams, RasterTri, Scene, SolidNoise,
};
use crate::params::sampler::Filter;
use crate::reference::noise::NoiseTables;
use crate::reference::raster::{self as cpu, Frame, Shading};
use crate::reference::sampler::F32_U as U;
use crate::texture::{Format, Rng, Texture2D};

use crate::pair::raster::{
    params_for, receding_plane, render_lod, run_scene, run_scene_driver, run_scene_lod,
    run_scene_with, white,
};

/// A mesh of screen-space triangles (positions in pixels, `z` the depth), uv from position.
pub fn screen_mesh(tris: &[[[f64; 3]; 3]], w: u32, h: u32) -> Mesh {
    let mut m = Mesh::default();
    for t in tris {
        let base = m.positions.len() as u32;
        for p in t {
            m.positions.push(p.map(|c| c as f32));
            m.normals.push([0.0, 0.0, 1.0]);
            m.uvs
                .push([(p[0] / w as f64) as f32, (p[1] / h as f64) as f32]);
        }
        m.indices.push([base, base + 1, base + 2]);
    }
    m
}

/// A `cols x rows` grid of quads over the screen, vertices jittered (shared between the
/// triangles, so the tiling has no gaps or overlaps in exact arithmetic), each quad split in
/// two; `on_centres` puts the vertices on pixel centres instead, so many edges run through
/// centres.
pub fn tiling(w: u32, h: u32, cols: u32, rows: u32, seed: u64, on_centres: bool) -> Mesh {
    let mut rng = Rng::new(seed);
    let mut v = vec![[0.0f64; 3]; ((cols + 1) * (rows + 1)) as usize];
    for j in 0..=rows {
        for i in 0..=cols {
            let mut x = i as f64 * w as f64 / cols as f64;
            let mut y = j as f64 * h as f64 / rows as f64;
            if i > 0 && i < cols {
                x += rng.range(-0.4, 0.4) * w as f64 / cols as f64;
            }
            if j > 0 && j < rows {
                y += rng.range(-0.4, 0.4) * h as f64 / rows as f64;
            }
            if on_centres {
                x = x.floor() + 0.5;
                y = y.floor() + 0.5;
            }
            v[(j * (cols + 1) + i) as usize] = [x, y, rng.range(0.0, 1.0)];
        }
    }
    let at = |i: u32, j: u32| v[(j * (cols + 1) + i) as usize];
    let mut tris = Vec::new();
    for j in 0..rows {
        for i in 0..cols {
            let (a, b, c, d) = (at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
            if (i + j) % 2 == 0 {
                tris.push([a, b, c]);
                tris.push([a, c, d]);
            } else {
                tris.push([a, b, d]);
                tris.push([b, c, d]);
            }
        }
    }
    screen_mesh(&tris, w, h)
}

fn random_tris(w: u32, h: u32, n: usize, seed: u64, kind: &str) -> Mesh {
    let mut rng = Rng::new(seed);
    let (fw, fh) = (w as f64, h as f64);
    let mut tris = Vec::new();
    for _ in 0..n {
        let mut p = || -> [f64; 3] {
            let (x, y) = (
                rng.range(-0.2 * fw, 1.2 * fw),
                rng.range(-0.2 * fh, 1.2 * fh),
            );
            match kind {
                // On the 1/256 grid already, many on pixel centres or pixel corners.
                "centres" => [x.floor() + 0.5, y.floor() + 0.5, rng.unit()],
                "grid" => [(x * 4.0).round() / 4.0, (y * 4.0).round() / 4.0, rng.unit()],
                _ => [x, y, rng.unit()],
            }
        };
        let a = p();
        let mut b = p();
        let mut c = p();
        if kind == "slivers" {
            // Nearly collinear: c close to the line a-b.
            let t = rng.unit();
            c = [
                a[0] + t * (b[0] - a[0]) + rng.range(-0.3, 0.3),
                a[1] + t * (b[1] - a[1]) + rng.range(-0.3, 0.3),
                c[2],
            ];
        }
        if kind == "huge" {
            b = [b[0] * 300.0 - 1e4, b[1] * 200.0, b[2]];
            c = [c[0] * -250.0, c[1] * 400.0 + 2e4, c[2]];
        }
        tris.push([a, b, c]);
    }
    screen_mesh(&tris, w, h)
}

fn screen_scene(w: u32, h: u32) -> Scene {
    let mut s = Scene::new(w, h);
    s.projection = Projection::Screen;
    s
}

/// The reference's `uv` on a plane in perspective against the analytic ray-plane hit: the
/// plane `z = 0`, `uv = ((x + 1) / 2, (y + 1) / 2)`, pixel centres cast with the issue's
/// camera formula. Bound: the snapping moves each vertex by at most 2^-9 pixel per axis; to
/// first order that shifts the interpolated value by at most its screen gradient times 2^-9
/// per axis, taken as the largest gradient over the frame, doubled for the projective
/// variation across the triangle, plus the f32 attributes' rounding.
pub fn plane_vs_analytic(r: &mut CaseResult, scene: &Scene, c: &Frame) -> Result<()> {
    let (w, h) = (scene.width, scene.height);
    let Projection::Perspective(fov) = scene.projection else {
        anyhow::bail!("the analytic plane needs a perspective camera");
    };
    let [rt, up, f] = scene.frame()?;
    let t = (fov.to_radians() / 2.0).tan();
    let hit = |px: f64, py: f64| -> Option<[f64; 2]> {
        let sx = (2.0 * px / w as f64 - 1.0) * t * w as f64 / h as f64;
        let sy = (1.0 - 2.0 * py / h as f64) * t;
        let d: [f64; 3] = std::array::from_fn(|k| f[k] + sx * rt[k] + sy * up[k]);
        let s = -scene.eye[2] / d[2];
        (s > 0.0).then(|| {
            let x = scene.eye[0] + s * d[0];
            let y = scene.eye[1] + s * d[1];
            [(x + 1.0) / 2.0, (y + 1.0) / 2.0]
        })
    };
    let mut grad: f64 = 0.0;
    for i in 0..w as usize * h as usize {
        if c.ids[i] == 0 {
            continue;
        }
        let (px, py) = ((i % w as usize) as f64 + 0.5, (i / w as usize) as f64 + 0.5);
        if let (Some(a), Some(b), Some(d)) = (hit(px, py), hit(px + 1.0, py), hit(px, py + 1.0)) {
            grad = grad
                .max((b[0] - a[0]).abs().max((b[1] - a[1]).abs()))
                .max((d[0] - a[0]).abs().max((d[1] - a[1]).abs()));
        }
    }
    let eps = 2.0 * 2.0 * grad / 512.0 + 4.0 * U;
    let (mut got, mut want) = (Vec::new(), Vec::new());
    for i in 0..w as usize * h as usize {
        let (px, py) = ((i % w as usize) as f64 + 0.5, (i / w as usize) as f64 + 0.5);
        match (c.ids[i], hit(px, py)) {
            (0, _) | (_, None) => {
                got.extend([0.0; 2]);
                want.extend([0.0; 2]);
            }
            (_, Some(a)) => {
                got.extend(c.uv[i]);
                want.extend(a);
            }
        }
    }
    r.check(
        "uv: CPU reference (perspective-correct) vs analytic ray-plane hit",
        Field::new(w, h, 2, got),
        Field::new(w, h, 2, want),
        &Tolerance::Abs { eps, why: format!("snapping 2^-9 px times 2x the largest uv gradient {grad:.3e}/px, plus f32 attributes") },
    )?;
    Ok(())
}

/// The reference's sphere mapping on `sphere:SEG,RINGS` against the analytic ray-sphere hit,
/// where the surface faces the camera (incidence below 60 degrees) and away from the poles and
/// the seam. Bound: the facets lie between radius `cos(a)` (`a` the larger angular step) and
/// 1, so along a ray at incidence `alpha` the facet hit's direction differs from the sphere's
/// by at most `(1 - cos a) tan(alpha)`, doubled for the facet's tilt; phi moves by that over
/// `sin(theta)`, latitude by that; plus the snapping (2^-9 px times the angle a pixel spans at
/// the hit distance).
pub fn sphere_vs_analytic(
    r: &mut CaseResult,
    scene: &Scene,
    c: &Frame,
    seg: u32,
    rings: u32,
) -> Result<()> {
    let (w, h) = (scene.width, scene.height);
    let Projection::Perspective(fov) = scene.projection else {
        anyhow::bail!("the analytic sphere needs a perspective camera");
    };
    let [rt, up, f] = scene.frame()?;
    let t = (fov.to_radians() / 2.0).tan();
    let step = (2.0 * PI / seg as f64).max(PI / rings as f64);
    let facet = 2.0 * (1.0 - step.cos()) * 3f64.sqrt();
    let e = scene.eye;
    let (mut got, mut want, mut eps_lo, mut eps_hi) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut compared = 0usize;
    for i in 0..w as usize * h as usize {
        let (px, py) = ((i % w as usize) as f64 + 0.5, (i / w as usize) as f64 + 0.5);
        let sx = (2.0 * px / w as f64 - 1.0) * t * w as f64 / h as f64;
        let sy = (1.0 - 2.0 * py / h as f64) * t;
        let d: [f64; 3] = std::array::from_fn(|k| f[k] + sx * rt[k] + sy * up[k]);
        let dd = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
        let b = e[0] * d[0] + e[1] * d[1] + e[2] * d[2];
        let cc = e[0] * e[0] + e[1] * e[1] + e[2] * e[2] - 1.0;
        let disc = b * b - dd * cc;
        let mut push = |g: [f64; 2], a: [f64; 2], eps: [f64; 2]| {
            got.extend(g);
            want.extend(a);
            eps_lo.extend([a[0] - eps[0], a[1] - eps[1]]);
            eps_hi.extend([a[0] + eps[0], a[1] + eps[1]]);
        };
        if c.ids[i] == 0 || disc <= 0.0 {
            push([0.0; 2], [0.0; 2], [0.0; 2]);
            continue;
        }
        let s = (-b - disc.sqrt()) / dd;
        let p: [f64; 3] = std::array::from_fn(|k| e[k] + s * d[k]);
        let cos_a = -(p[0] * d[0] + p[1] * d[1] + p[2] * d[2]) / dd.sqrt();
        let rxy = p[0].hypot(p[1]);
        let a = cpu::map_uv(Mapping::Sphere, [0.0; 2], p);
        let dist = s * dd.sqrt();
        let px_angle = 2.0 * t / h as f64 * dist / cos_a.max(0.5);
        let ang = facet * (1.0 - cos_a * cos_a).sqrt() / cos_a.max(0.5) + 2.0 * px_angle / 512.0;
        let eps = [ang / rxy / (2.0 * PI), ang / PI];
        if cos_a < 0.5 || rxy < 0.2 || a[0] < eps[0] || a[0] > 1.0 - eps[0] {
            push([0.0; 2], [0.0; 2], [0.0; 2]);
            continue;
        }
        compared += 1;
        push(c.uv[i], a, eps);
    }
    anyhow::ensure!(compared > 0, "no pixel of the sphere was compared");
    let fld = |d: Vec<f64>| Field::new(w, h, 2, d);
    r.check(
        "uv: CPU reference sphere mapping vs analytic ray-sphere hit",
        fld(got),
        fld(want.clone()),
        &Tolerance::Bounds {
            lo: fld(eps_lo),
            hi: fld(eps_hi),
            why: "facet-to-sphere distance at the incidence, plus snapping".into(),
        },
    )?;
    r.note(format!(
        "{compared} sphere pixels compared with the analytic hit"
    ));
    Ok(())
}

/// A plane 8 units wide seen from just above it, so that it crosses the near plane: the mesh,
/// the scene and planar-mapped parameters.
fn near_crossing() -> (Mesh, Scene, RasterParams) {
    let mut mesh = Mesh::plane();
    for v in &mut mesh.positions {
        v[0] *= 8.0;
        v[1] *= 8.0;
    }
    let mut scene = Scene::new(80, 60);
    scene.eye = [0.0, -1.0, 0.4];
    scene.target = [0.0, 1.0, 0.0];
    let p = params_for(&scene, Mapping::Planar, Interpolation::Perspective);
    (mesh, scene, p)
}

/// The rasterizer cases, in the registry's order: each group's builder, then the far plane's
/// and the wireframe's and setup's.
pub fn cases() -> Vec<Case> {
    let mut cases = Vec::new();
    cases.extend(lod_cases());
    cases.extend(screen_cases());
    cases.extend(scene_cases());
    cases.extend(solid_cases());
    cases.extend(wire_and_driver_cases());
    cases.extend(far_plane_cases());
    cases.extend(wire_and_setup_cases());
    cases
}

/// Sampling across mip levels (the LOD cases): the analytic gradients through each mapping's chain rule.
fn lod_cases() -> Vec<Case> {
    use crate::params::lod::Mipmap;
    let mut cases = Vec::new();
    // Sampling across mip levels at the analytic gradients: the receding plane trilinear and
    // 16x anisotropic, mip nearest with nearest texels (the integer path), and the lit sphere
    // trilinear (the chain rule through atan, across phi's seam).
    for (name, mipmap, filter, aniso) in [
        ("plane-trilinear", Mipmap::Linear, Filter::Linear, 1),
        ("plane-aniso16", Mipmap::Linear, Filter::Linear, 16),
        ("plane-mip-nearest", Mipmap::Nearest, Filter::Nearest, 1),
    ] {
        cases.push(Case::new(format!("raster/lod/{name}"), move |gpu| {
            let (mesh, scene, mut p) = receding_plane(96, 64);
            p.sampler.filter = filter as u32;
            let tex = Texture2D::procedural("checker:64x64", Format::Rgba8)?;
            let lod = render_lod([64, 64], mipmap, aniso);
            Ok(run_scene_lod(gpu, &mesh, &scene, &p, &tex, &lod)?.0)
        }));
    }
    // The other mappings' chain rules and the affine weights' derivatives: the plane by its
    // position (planar) and affine, the cylinder around z (phi's seam in view).
    for (name, mapping, interp) in [
        ("plane-planar", Mapping::Planar, Interpolation::Perspective),
        ("plane-affine", Mapping::Uv, Interpolation::Affine),
    ] {
        cases.push(Case::new(format!("raster/lod/{name}"), move |gpu| {
            let (mesh, scene, mut p) = receding_plane(96, 64);
            p.mapping = mapping as u32;
            p.interpolation = interp as u32;
            let tex = Texture2D::procedural("checker:64x64", Format::Rgba8)?;
            let lod = render_lod([64, 64], Mipmap::Linear, 4);
            Ok(run_scene_lod(gpu, &mesh, &scene, &p, &tex, &lod)?.0)
        }));
    }
    cases.push(Case::new("raster/lod/cylinder-trilinear", |gpu| {
        let mut scene = Scene::new(80, 64);
        scene.eye = [2.6, 0.4, 1.2];
        let mut p = params_for(&scene, Mapping::Cylinder, Interpolation::Perspective);
        p.light_dir[3] = 4.0;
        let tex = Texture2D::procedural("checker:64x64", Format::Rgba8)?;
        let lod = render_lod([64, 64], Mipmap::Linear, 1);
        Ok(run_scene_lod(gpu, &Mesh::cylinder(48)?, &scene, &p, &tex, &lod)?.0)
    }));
    cases.push(Case::new("raster/lod/sphere-trilinear", |gpu| {
        let scene = Scene::new(80, 80);
        let mut p = params_for(&scene, Mapping::Sphere, Interpolation::Perspective);
        p.light = 1;
        let tex = Texture2D::procedural("uv-grid:128x64", Format::Rgba8)?;
        let lod = render_lod([128, 64], Mipmap::Linear, 1);
        Ok(run_scene_lod(gpu, &Mesh::sphere(64, 32)?, &scene, &p, &tex, &lod)?.0)
    }));
    cases
}

/// Screen-space triangles: random, large, jittered and centred tilings.
fn screen_cases() -> Vec<Case> {
    let mut cases = Vec::new();
    for (kind, n, seed) in [
        ("random", 300usize, 1u64),
        ("centres", 300, 2),
        ("grid", 300, 3),
        ("slivers", 200, 4),
        ("huge", 6, 5),
    ] {
        // Compute against the CPU; then all three, the driver against the compute frame.
        for driver in [false, true] {
            let name = if driver { "raster/driver" } else { "raster" };
            cases.push(Case::new(format!("{name}/screen/{kind}"), move |gpu| {
                let (w, h) = (67, 45);
                let mesh = random_tris(w, h, n, seed, kind);
                let scene = screen_scene(w, h);
                let p = params_for(&scene, Mapping::Uv, Interpolation::Affine);
                let tex = Texture2D::random(8, 8, Format::Rgba8, seed)?;
                Ok(if driver {
                    run_scene_driver(gpu, &mesh, &scene, &p, &tex)?.0
                } else {
                    run_scene(gpu, &mesh, &scene, &p, &tex)?.0
                })
            }));
        }
    }
    // Triangles covering far more than 65535 pixels each: lavapipe ends any shader loop after
    // 65535 iterations, so one invocation per triangle over its whole box would stop early.
    cases.push(Case::new("raster/screen/large-frame", |gpu| {
        let (w, h) = (420, 330);
        let t = [
            [[-50.0, -20.0, 0.3], [500.0, 10.0, 0.7], [30.0, 400.0, 0.5]],
            [
                [410.0, 320.0, 0.2],
                [-30.0, 300.5, 0.9],
                [400.5, -40.0, 0.4],
            ],
        ];
        let mesh = screen_mesh(&t, w, h);
        let scene = screen_scene(w, h);
        let p = params_for(&scene, Mapping::Uv, Interpolation::Affine);
        Ok(run_scene(gpu, &mesh, &scene, &p, &white())?.0)
    }));
    for (name, centres) in [("jittered", false), ("centres", true)] {
        cases.push(Case::new(format!("raster/tiling/{name}"), move |gpu| {
            let (w, h) = (61, 47);
            let mesh = tiling(w, h, 9, 7, 11, centres);
            let scene = screen_scene(w, h);
            let p = params_for(&scene, Mapping::Uv, Interpolation::Affine);
            let (mut r, tris, _, _) = run_scene(gpu, &mesh, &scene, &p, &white())?;
            // Brute force, every record at every pixel: each centre covered exactly once.
            let counts = cpu::coverage_counts(&tris, w, h);
            r.check(
                "coverage count per pixel centre, brute force on the CPU: exactly one (top-left rule)",
                Field::new(w, h, 1, counts.iter().map(|&c| c as f64).collect()).with_range(0.0, 2.0),
                Field::new(w, h, 1, vec![1.0; counts.len()]).with_range(0.0, 2.0),
                &Tolerance::Exact,
            )?;
            Ok(r)
        }));
        cases.push(Case::new(
            format!("raster/driver/tiling/{name}"),
            move |gpu| {
                let (w, h) = (61, 47);
                let mesh = tiling(w, h, 9, 7, 11, centres);
                let scene = screen_scene(w, h);
                let p = params_for(&scene, Mapping::Uv, Interpolation::Affine);
                let (mut r, diff) = run_scene_driver(gpu, &mesh, &scene, &p, &white())?;
                // A tiling has no overlaps: every id must agree, none is depth-ambiguous.
                r.check(
                "tiling: pixels whose id differs between driver and compute (none: no overlaps)",
                Field::new(1, 1, 1, vec![diff.ids as f64]),
                Field::new(1, 1, 1, vec![0.0]),
                &Tolerance::Exact,
            )?;
                Ok(r)
            },
        ));
    }
    cases
}

/// Scenes: the plane (perspective, supersampled, crossing the near plane), the analytic sphere.
fn scene_cases() -> Vec<Case> {
    let mut cases = Vec::new();
    cases.push(Case::new("raster/plane/perspective", |gpu| {
        let mut scene = Scene::new(96, 64);
        scene.eye = [0.3, -2.2, 1.1];
        let p = params_for(&scene, Mapping::Uv, Interpolation::Perspective);
        let tex = Texture2D::procedural("checker:64x64", Format::Rgba8)?;
        let (mut r, _, c, _) = run_scene(gpu, &Mesh::plane(), &scene, &p, &tex)?;
        plane_vs_analytic(&mut r, &scene, &c)?;
        Ok(r)
    }));
    cases.push(Case::new("raster/plane/supersample-4x4", |gpu| {
        // --samples 16: positions snapped to 1/256 of an image pixel (multiples of 4 in the
        // grid's fixed point).
        let scene = supersampled_plane_scene();
        let p = params_for(&scene, Mapping::Uv, Interpolation::Perspective);
        let tex = Texture2D::procedural("checker", Format::Rgba8)?;
        let (r, tris, _, _) = run_scene(gpu, &Mesh::plane(), &scene, &p, &tex)?;
        anyhow::ensure!(
            tris.iter().flat_map(|t| t.v).flatten().all(|c| c % 4 == 0),
            "supersampled vertices must lie on the image's 1/256 grid"
        );
        Ok(r)
    }));
    cases.push(Case::new("raster/driver/plane/supersample-4x4", |gpu| {
        // The driver's viewport scale is a power of two above the sample grid.
        let scene = supersampled_plane_scene();
        let p = params_for(&scene, Mapping::Uv, Interpolation::Perspective);
        let tex = Texture2D::procedural("checker", Format::Rgba8)?;
        Ok(run_scene_driver(gpu, &Mesh::plane(), &scene, &p, &tex)?.0)
    }));
    cases.push(Case::new("raster/plane/near-crossing", |gpu| {
        let (mesh, scene, p) = near_crossing();
        let (r, tris, _, _) = run_scene(
            gpu,
            &mesh,
            &scene,
            &p,
            &Texture2D::procedural("checker", Format::Rgba8)?,
        )?;
        // Clipped vertices on the near plane have w = near: 1/w = 20.
        let on_near = tris
            .iter()
            .flat_map(|t| t.q)
            .filter(|&q| (q - 1.0 / scene.near as f32).abs() < 1e-3)
            .count();
        anyhow::ensure!(
            on_near > 0,
            "no record has a vertex on the near plane: nothing was clipped"
        );
        Ok(r)
    }));
    cases.push(Case::new("raster/sphere/analytic", |gpu| {
        let scene = Scene::new(96, 96);
        let mut p = params_for(&scene, Mapping::Sphere, Interpolation::Perspective);
        p.light = 1;
        let tex = Texture2D::procedural("uv-grid", Format::Rgba8)?;
        let (mut r, _, c, _) = run_scene(gpu, &Mesh::sphere(128, 64)?, &scene, &p, &tex)?;
        sphere_vs_analytic(&mut r, &scene, &c, 128, 64)?;
        Ok(r)
    }));
    cases
}

/// Solid textures on the sphere: noise and volumes by the object-space position.
fn solid_cases() -> Vec<Case> {
    let mut cases = Vec::new();
    // Solid noise on a sphere (Abb. 12 rasterized): the object-space position times the scale
    // into 3D noise, per pixel in the resolve pass; improved-noise marble lit, and fBm of the
    // seed's gradient noise (the other table layout).
    for (kind, base, light) in [
        ("marble", BaseNoise::Improved, true),
        ("fbm", BaseNoise::Gradient, false),
    ] {
        cases.push(Case::new(
            format!("raster/solid/{kind}-{}", base.name()),
            move |gpu| {
                let scene = Scene::new(72, 72);
                let mut p = params_for(&scene, Mapping::Solid, Interpolation::Perspective);
                p.light = light as u32;
                p.light_dir[3] = 2.5;
                let mut solid = SolidNoise::parse(&format!("noise:{kind}"))?;
                solid.noise.base = base as u32;
                let tables = NoiseTables::new(0);
                let shading = Shading::Noise {
                    solid: &solid,
                    tables: &tables,
                };
                Ok(run_scene_with(gpu, &Mesh::sphere(48, 24)?, &scene, &p, shading)?.0)
            },
        ));
    }
    // A volume by the solid mapping: the sphere cut out of an RGB cube (trilinear, repeat) and
    // a nearest-sampled checker volume (texel boundaries inside the position's bound).
    for (name, filter) in [("rgb-cube", Filter::Linear), ("checker", Filter::Nearest)] {
        cases.push(Case::new(
            format!("raster/solid/volume-{name}"),
            move |gpu| {
                let scene = Scene::new(64, 64);
                let mut p = params_for(&scene, Mapping::Solid, Interpolation::Perspective);
                p.sampler.filter = filter as u32;
                p.light = 1;
                p.light_dir[3] = 0.75;
                let vol = crate::texture::Volume::procedural(name, [16, 12, 8], Format::Rgba8)?;
                Ok(run_scene_with(
                    gpu,
                    &Mesh::sphere(40, 20)?,
                    &scene,
                    &p,
                    Shading::Volume(&vol),
                )?
                .0)
            },
        ));
    }
    cases
}

/// The wireframe sphere and the driver oracle's scenes, viewport and meshes.
fn wire_and_driver_cases() -> Vec<Case> {
    let mut cases = Vec::new();
    cases.push(Case::new("raster/wireframe/sphere", |gpu| {
        let scene = Scene::new(80, 80);
        let mut p = params_for(&scene, Mapping::Sphere, Interpolation::Perspective);
        p.wire = 1;
        p.wire_color = u32::from_le_bytes([255, 255, 0, 255]);
        let tex = Texture2D::procedural("uv-grid", Format::Rgba8)?;
        let (mut r, _, c, _) = run_scene(gpu, &Mesh::sphere(16, 8)?, &scene, &p, &tex)?;
        let wire = c
            .color
            .iter()
            .filter(|v| **v == [1.0, 1.0, 0.0, 1.0])
            .count();
        anyhow::ensure!(wire > 100, "only {wire} wireframe pixels");
        r.note(format!("{wire} wireframe pixels"));
        Ok(r)
    }));
    cases.push(Case::new("raster/driver/sphere", |gpu| {
        let scene = Scene::new(96, 96);
        let mut p = params_for(&scene, Mapping::Sphere, Interpolation::Perspective);
        p.light = 1;
        let tex = Texture2D::procedural("uv-grid", Format::Rgba8)?;
        Ok(run_scene_driver(gpu, &Mesh::sphere(128, 64)?, &scene, &p, &tex)?.0)
    }));
    // The driver oracle's viewport (raster_driver::view_scale): a 1-pixel frame, where a
    // viewport of half side 1 drew nothing, and the default cylinder, whose records reach past
    // the frame's side (the driver clipped them at [-S, S] and its re-snapped clip vertices lost
    // 2 pixels at 64x64 and 128x128). Every pixel's coverage and id agree, none excused.
    for (mesh, w, h) in [
        ("sphere", 1, 1),
        ("cylinder", 64, 64),
        ("cylinder", 128, 128),
    ] {
        cases.push(Case::new(
            format!("raster/driver/viewport/{mesh}/{w}x{h}"),
            move |gpu| {
                let scene = Scene::new(w, h);
                let p = params_for(&scene, Mapping::Uv, Interpolation::Perspective);
                let mesh = Mesh::open(mesh)?;
                let (mut r, diff) = run_scene_driver(gpu, &mesh, &scene, &p, &white())?;
                r.check(
                    "viewport: pixels whose coverage or id differs between driver and compute \
                     (none: every record inside the viewport, no ties excused)",
                    Field::new(2, 1, 1, vec![diff.coverage as f64, diff.ids as f64]),
                    Field::new(2, 1, 1, vec![0.0; 2]),
                    &Tolerance::Exact,
                )?;
                Ok(r)
            },
        ));
    }
    cases.push(Case::new("raster/driver/plane/near-crossing", |gpu| {
        let (mesh, scene, p) = near_crossing();
        let tex = Texture2D::procedural("checker", Format::Rgba8)?;
        Ok(run_scene_driver(gpu, &mesh, &scene, &p, &tex)?.0)
    }));
    for (mesh, proj) in [
        ("cylinder:24", "perspective:50"),
        ("torus:24,12", "ortho:1.6"),
        ("cube", "perspective"),
    ] {
        for driver in [false, true] {
            let name = if driver { "raster/driver" } else { "raster" };
            cases.push(Case::new(format!("{name}/mesh/{mesh}"), move |gpu| {
                let mut scene = Scene::new(72, 56);
                scene.eye = [-2.5, 1.8, 1.4];
                scene.projection = proj.parse()?;
                scene.cull = crate::params::raster::Cull::Back;
                let mut p = params_for(&scene, Mapping::Uv, Interpolation::Perspective);
                p.light = 1;
                let tex = Texture2D::procedural("uv-grid:64x32", Format::Rgba8)?;
                let mesh = Mesh::open(mesh)?;
                Ok(if driver {
                    run_scene_driver(gpu, &mesh, &scene, &p, &tex)?.0
                } else {
                    run_scene(gpu, &mesh, &scene, &p, &tex)?.0
                })
            }));
        }
    }
    cases
}

/// Screen-space triangles at the far plane: one wholly at depth 1 (not drawn), one rising to 1
/// across the frame (its depth rounds to 1.0 near that edge), and one in front at 0.5.
fn far_plane_screen() -> (Mesh, Scene) {
    let (w, h) = (67, 45);
    let t = [
        [[-5.0, -3.0, 1.0], [70.0, 2.0, 1.0], [20.0, 50.0, 1.0]],
        [[60.5, -4.0, 0.9], [64.0, 49.0, 1.0], [-8.0, 20.25, 1.0]],
        [[10.0, 10.0, 0.5], [40.0, 12.0, 0.5], [25.0, 40.0, 0.5]],
    ];
    (screen_mesh(&t, w, h), screen_scene(w, h))
}

/// The plane of [`near_crossing`] seen far enough that the far plane (4 units) clips it: its
/// depth reaches 1 along the clipped edge.
fn far_crossing() -> (Mesh, Scene, RasterParams) {
    let (mesh, mut scene, _) = near_crossing();
    scene.far = 4.0;
    let p = params_for(&scene, Mapping::Planar, Interpolation::Perspective);
    (mesh, scene, p)
}

/// The far plane's rule on all three backends: depth 1.0 is not drawn (the driver's depth
/// cleared to 1.0 with `LESS`; compute and CPU skip the key).
fn far_plane_cases() -> Vec<Case> {
    let mut cases = Vec::new();
    for driver in [false, true] {
        let name = if driver { "raster/driver" } else { "raster" };
        cases.push(Case::new(format!("{name}/far/screen-z1"), move |gpu| {
            let (mesh, scene) = far_plane_screen();
            let p = params_for(&scene, Mapping::Uv, Interpolation::Affine);
            let tex = Texture2D::random(8, 8, Format::Rgba8, 7)?;
            if driver {
                return Ok(run_scene_driver(gpu, &mesh, &scene, &p, &tex)?.0);
            }
            let (mut r, tris, c, _) = run_scene(gpu, &mesh, &scene, &p, &tex)?;
            let at_one = c.ids.iter().filter(|&&id| id == 1).count();
            let covered = (0..c.ids.len())
                .filter(|&i| {
                    let (px, py) = ((i % 67) as i32, (i / 67) as i32);
                    tris.iter().any(|t| t.id == 0 && t.covers(px, py))
                })
                .count();
            anyhow::ensure!(covered > 1000, "the z = 1 triangle covers {covered} pixels");
            r.check(
                "pixels showing the triangle at depth 1 (far plane: none drawn)",
                Field::new(1, 1, 1, vec![at_one as f64]),
                Field::new(1, 1, 1, vec![0.0]),
                &Tolerance::Exact,
            )?;
            let rising = c.ids.iter().filter(|&&id| id == 2).count();
            anyhow::ensure!(rising > 0, "the rising triangle is not drawn at all");
            r.note(format!(
                "the z = 1 triangle covers {covered} pixel centres, drawn at none; the rising one drawn at {rising}"
            ));
            Ok(r)
        }));
        cases.push(Case::new(format!("{name}/far/clipped-plane"), move |gpu| {
            let (mesh, scene, p) = far_crossing();
            let tex = Texture2D::procedural("checker", Format::Rgba8)?;
            if driver {
                return Ok(run_scene_driver(gpu, &mesh, &scene, &p, &tex)?.0);
            }
            let (mut r, tris, c, _) = run_scene(gpu, &mesh, &scene, &p, &tex)?;
            // Clipped vertices on the far plane have w = far: 1/w = 1/4.
            let on_far = tris
                .iter()
                .flat_map(|t| t.q)
                .filter(|&q| (q - 0.25).abs() < 1e-6)
                .count();
            anyhow::ensure!(on_far > 0, "no record has a vertex on the far plane");
            let deepest = c
                .depth
                .iter()
                .zip(&c.ids)
                .filter(|(_, &id)| id != 0)
                .fold(0.0f32, |m, (&z, _)| m.max(z));
            r.note(format!(
                "{on_far} record vertices on the far plane; deepest drawn depth {deepest:e}"
            ));
            Ok(r)
        }));
    }
    cases
}

/// Wireframe over clipped triangles, and the setup's refusal of coordinates it cannot resolve.
fn wire_and_setup_cases() -> Vec<Case> {
    let mut cases = Vec::new();
    cases.push(Case::new("raster/wireframe/near-crossing", |gpu| {
        // A triangle below the eye reaching behind it: the near plane cuts it into a
        // quadrilateral, drawn as a fan of two records whose diagonal crosses the frame: only
        // the mesh's edges are drawn, not the diagonal nor the near plane's edge.
        let scene = Scene::new(48, 48);
        let mesh = Mesh {
            positions: vec![[-10.0, 0.0, -0.5], [3.0, -3.0, -0.5], [3.0, 3.0, -0.5]],
            normals: vec![[0.0, 0.0, 1.0]; 3],
            uvs: vec![[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]],
            indices: vec![[0, 1, 2]],
        };
        let mut p = params_for(&scene, Mapping::Uv, Interpolation::Perspective);
        p.wire = 1;
        p.wire_color = u32::from_le_bytes([255, 0, 255, 255]);
        let tex = Texture2D::procedural("checker", Format::Rgba8)?;
        let (mut r, tris, c, _) = run_scene(gpu, &mesh, &scene, &p, &tex)?;
        let (w, h) = (p.width, p.height);
        let mut mesh_edge = vec![false; c.color.len()];
        cpu::wire_mask(&tris, w, h, |i| mesh_edge[i] = true);
        let all: Vec<RasterTri> = tris
            .iter()
            .map(|t| RasterTri { edges: 0b111, ..*t })
            .collect();
        let mut diagonal = vec![false; c.color.len()];
        cpu::wire_mask(&all, w, h, |i| diagonal[i] = !mesh_edge[i]);
        let n_diag = diagonal.iter().filter(|&&d| d).count();
        anyhow::ensure!(
            n_diag > 10,
            "the clipped fans' added edges cover only {n_diag} pixels"
        );
        let wire = [1.0, 0.0, 1.0, 1.0];
        let drawn = (0..c.color.len())
            .filter(|&i| diagonal[i] && c.color[i] == wire)
            .count();
        r.check(
            "pixels only on edges clipping added (fan diagonals, the clip plane's), in the wire colour: none",
            Field::new(1, 1, 1, vec![drawn as f64]),
            Field::new(1, 1, 1, vec![0.0]),
            &Tolerance::Exact,
        )?;
        let on_edges = c.color.iter().filter(|&&v| v == wire).count();
        r.note(format!(
            "{on_edges} wireframe pixels; {n_diag} pixels of added edges left undrawn"
        ));
        Ok(r)
    }));
    cases.push(Case::new("raster/setup/huge-coordinates", |gpu| {
        // A triangle in the plane z = 0 through the eye (edge-on) under a tilted up vector,
        // crossing the near plane: at 1e20 and 3.4e38 the f64 clipping leaves the near
        // plane's vertices thousands of pixels off (a spurious band once drawn), so the setup
        // refuses it by triangle and coordinate; at 10 it is drawn, GPU against the CPU.
        let mut r = CaseResult::new();
        let mut scene = Scene::new(64, 64);
        scene.up = [0.0, 0.6, 0.8];
        let edge_on = |big: f32| Mesh {
            positions: vec![[-big, -big, 0.0], [big, -big, 0.0], [0.0, big, 0.0]],
            normals: vec![[0.0, 0.0, 1.0]; 3],
            uvs: vec![[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]],
            indices: vec![[0, 1, 2]],
        };
        for big in [1e20f32, 3.4e38] {
            let e = match setup(&edge_on(big), &scene) {
                Ok(t) => anyhow::bail!("coordinates of {big:e}: set up into {} records", t.len()),
                Err(e) => e.to_string(),
            };
            anyhow::ensure!(
                e.contains("triangle 0") && e.contains(&format!("{big:e}")),
                "coordinates of {big:e}: the refusal names neither the triangle nor the value: {e}"
            );
            r.note(format!("{big:e}: {e}"));
        }
        let p = params_for(&scene, Mapping::Uv, Interpolation::Perspective);
        let (r2, tris, _, _) = run_scene(gpu, &edge_on(10.0), &scene, &p, &white())?;
        r.checks.extend(r2.checks);
        r.notes.extend(r2.notes);
        r.note(format!("at 10: {} records", tris.len()));
        Ok(r)
    }));
    cases
}

/// The supersampled plane of the `supersample-4x4` cases: a 40x30 image whose sample grid is 4x
/// the image per axis (`--samples 16`), seen obliquely.
fn supersampled_plane_scene() -> Scene {
    let mut scene = Scene::new(4 * 40, 4 * 30);
    scene.supersample = 4;
    scene.eye = [0.35, -1.45, 0.42];
    scene.target = [0.0, 0.2, 0.0];
    scene
}
