//! GPU `raster.comp` + `raster_resolve.comp` against the CPU reference, and the fill rule
//! held against a brute-force check; each check shown able to fail.

mod common;

use texmap::cases::raster::{params_for, tiling, white};
use texmap::compare::{compare, Field, Tolerance};
use texmap::gpu::ops::raster::{render, upload_texture};
use texmap::params::raster::{setup, Interpolation, Mapping, Projection, RasterTri, Scene};
use texmap::reference::raster::{coverage_counts, key, EMPTY};

#[test]
fn registry_cases_pass() {
    texmap::cases::assert_cases_pass(common::gpu(), "raster/");
}

/// The visibility keys with a deliberately wrong fill rule: `inclusive` covers a centre on any
/// edge (no top-left rule), otherwise none.
fn wrong_rule(tris: &[RasterTri], w: u32, h: u32, inclusive: bool) -> Vec<u64> {
    let mut vis = vec![EMPTY; (w * h) as usize];
    for (r, t) in tris.iter().enumerate() {
        for py in 0..h as i32 {
            for px in 0..w as i32 {
                let e = t.edges(px, py);
                let inside = if inclusive { e.iter().all(|&e| e >= 0) } else { e.iter().all(|&e| e > 0) };
                if inside {
                    let i = (py as u32 * w + px as u32) as usize;
                    vis[i] = vis[i].min(key(t.depth(px, py), r as u32));
                }
            }
        }
    }
    vis
}

#[test]
fn a_wrong_fill_rule_is_caught() {
    let gpu = common::gpu();
    let (w, h) = (61, 47);
    let mesh = tiling(w, h, 9, 7, 11, true);
    let mut scene = Scene::new(w, h);
    scene.projection = Projection::Screen;
    let tris = setup(&mesh, &scene).unwrap();
    // The brute-force count fails for a rule without the top-left tie-break.
    let mut doubled = 0;
    let mut holes = 0;
    for py in 0..h as i32 {
        for px in 0..w as i32 {
            let n_incl = tris.iter().filter(|t| t.edges(px, py).iter().all(|&e| e >= 0)).count();
            let n_excl = tris.iter().filter(|t| t.edges(px, py).iter().all(|&e| e > 0)).count();
            doubled += (n_incl > 1) as u32;
            holes += (n_excl == 0) as u32;
        }
    }
    assert!(doubled > 0 && holes > 0, "the tiling must put centres on edges: {doubled} {holes}");
    assert!(coverage_counts(&tris, w, h).iter().all(|&c| c == 1));
    // The GPU against a reference with a wrong rule: the exact comparison fails.
    let p = params_for(&scene, Mapping::Uv, Interpolation::Affine);
    let tex = upload_texture(gpu, &white()).unwrap();
    let g = render(gpu, &tris, &p, &tex).unwrap();
    let keys = |v: &[u64]| Field::new(w, h, 1, v.iter().map(|&k| k as f64).collect());
    for inclusive in [true, false] {
        let wrong = wrong_rule(&tris, w, h, inclusive);
        let c = compare("gpu vs wrong rule", &keys(&g.vis), &keys(&wrong), &Tolerance::Exact).unwrap();
        assert!(!c.passed && c.over > 0, "{c}");
    }
    common::assert_no_validation_errors(gpu);
}

#[test]
fn depth_ties_go_to_the_lower_triangle() {
    // Two identical triangles at the same depth: every covered pixel shows triangle 0.
    let gpu = common::gpu();
    let t = [[2.0, 2.0, 0.5], [30.0, 4.0, 0.5], [10.0, 20.0, 0.5]];
    let mesh = texmap::cases::raster::screen_mesh(&[t, t], 32, 24);
    let mut scene = Scene::new(32, 24);
    scene.projection = Projection::Screen;
    let tris = setup(&mesh, &scene).unwrap();
    let p = params_for(&scene, Mapping::Uv, Interpolation::Affine);
    let tex = upload_texture(gpu, &white()).unwrap();
    let g = render(gpu, &tris, &p, &tex).unwrap();
    assert!(g.ids.iter().any(|&i| i == 1));
    assert!(g.ids.iter().all(|&i| i <= 1), "triangle 1 (id 2) must lose every tie");
    common::assert_no_validation_errors(gpu);
}

#[test]
fn everything_culled_renders_the_background() {
    let gpu = common::gpu();
    let mut scene = Scene::new(16, 16);
    scene.eye = [0.0, 0.0, -3.0];
    scene.up = [0.0, 1.0, 0.0];
    scene.cull = texmap::params::raster::Cull::Back;
    // The plane faces +z; seen from -z it is a back face.
    let tris = setup(&texmap::mesh::Mesh::plane(), &scene).unwrap();
    assert!(tris.is_empty());
    let p = params_for(&scene, Mapping::Uv, Interpolation::Perspective);
    let tex = upload_texture(gpu, &white()).unwrap();
    let g = render(gpu, &tris, &p, &tex).unwrap();
    assert!(g.ids.iter().all(|&i| i == 0) && g.depth.iter().all(|&d| d == 1.0));
    common::assert_no_validation_errors(gpu);
}
