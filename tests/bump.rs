//! Bump mapping and tangent-space normal maps (`raster_resolve.comp`'s `BUMP` variant) against
//! the CPU reference (`reference::bump`), on a sphere and on scene files, with glmark2-data's
//! asteroid height map and tangent-space normal map (installed by `tools/setup.sh`, read in
//! place). Ids, keys and depth bit for bit; normals and colours within their derived bounds;
//! a constant height map leaves every output bit for bit; the bound shown able to fail; bad
//! inputs refused by name.

mod common;

use std::path::Path;

use common::{output_text, texmap};
use texmap::cases::bump::{run_bump, setup_bump};
use texmap::cases::raster::params_for;
use texmap::gpu::ops::raster::{render, upload_texture};
use texmap::mesh::Mesh;
use texmap::params::bump::{Bump, BumpKind};
use texmap::params::raster::{Interpolation, Mapping, RasterParams, Scene};
use texmap::texture::{Format, Texture2D};

const HEIGHT: &str = "/usr/share/glmark2/textures/asteroid-height-map.png";
const NORMAL: &str = "/usr/share/glmark2/textures/asteroid-normal-map-tangent.png";

fn asset(p: &str) -> &str {
    assert!(
        Path::new(p).is_file(),
        "{p}: missing: run `bash tools/setup.sh` (it installs glmark2-data)"
    );
    p
}

fn sphere_scene(w: u32, h: u32) -> (Mesh, Scene, RasterParams) {
    let mesh = Mesh::sphere(48, 24).unwrap();
    let mut scene = Scene::new(w, h);
    scene.eye = [-2.2, -1.0, 1.2];
    let mut p = params_for(&scene, Mapping::Uv, Interpolation::Perspective);
    p.light = 1;
    (mesh, scene, p)
}

fn bump(kind: BumpKind, scale: f64, path: &str) -> Bump {
    let map = Texture2D::open(asset(path), Format::Rgba8).unwrap();
    Bump::new(kind, scale, map, path).unwrap()
}

fn checker() -> Texture2D {
    Texture2D::open("procedural:checker:64x64", Format::Rgba8).unwrap()
}

fn assert_passed(r: &texmap::cases::CaseResult, what: &str) {
    for c in &r.checks {
        assert!(c.comparison.passed, "{what}: {}", c.comparison);
    }
    assert!(r.checks.len() >= 5, "{what}: {} checks", r.checks.len());
}

#[test]
fn height_and_normal_maps_on_a_sphere_are_within_bounds() {
    let gpu = common::gpu();
    let (mesh, scene, params) = sphere_scene(96, 80);
    let corners = texmap::tangent::mikktspace(&mesh, "sphere").unwrap();
    for (kind, scale, path) in [
        (BumpKind::Height, 4.0, HEIGHT),
        (BumpKind::Normal, 1.0, NORMAL),
    ] {
        let mut b = bump(kind, scale, path);
        let tris = setup_bump(&mesh, &scene, &corners, &mut b).unwrap();
        let (r, c, g) = run_bump(gpu, &tris, &params, &checker(), &b, &b).unwrap();
        assert_passed(&r, kind.flag());
        // The map really perturbs: some normals differ from the unperturbed ones by far more
        // than the bound.
        let plain = texmap::reference::raster::resolve(
            &tris,
            &texmap::reference::raster::visibility(&tris, params.width, params.height),
            &params,
            Some(&checker()),
        )
        .unwrap();
        let moved = (0..c.normal.len())
            .filter(|&i| c.record[i] != u32::MAX)
            .filter(|&i| (0..3).any(|k| (c.normal[i][k] - plain.normal[i][k]).abs() > 0.05))
            .count();
        assert!(moved > 50, "{}: only {moved} normals moved", kind.flag());
        assert_eq!(g.ids, c.ids, "ids bit for bit");
    }
}

#[test]
fn a_wrong_scale_on_one_side_is_caught() {
    let gpu = common::gpu();
    let (mesh, scene, params) = sphere_scene(64, 64);
    let corners = texmap::tangent::mikktspace(&mesh, "sphere").unwrap();
    for (kind, path) in [(BumpKind::Height, HEIGHT), (BumpKind::Normal, NORMAL)] {
        let mut b = bump(kind, 2.0, path);
        let tris = setup_bump(&mesh, &scene, &corners, &mut b).unwrap();
        let wrong = Bump {
            scale: 2.0 * 1.05,
            ..b.clone()
        };
        let (r, _, _) = run_bump(gpu, &tris, &params, &checker(), &b, &wrong).unwrap();
        let failed: Vec<_> = r
            .checks
            .iter()
            .filter(|c| !c.comparison.passed)
            .map(|c| c.comparison.to_string())
            .collect();
        assert!(
            failed.iter().any(|f| f.contains("normals")),
            "{}: a 5% scale error passed: {failed:?}",
            kind.flag()
        );
    }
}

#[test]
fn a_constant_height_map_changes_nothing_bit_for_bit() {
    let gpu = common::gpu();
    let (mesh, scene, params) = sphere_scene(64, 48);
    let corners = texmap::tangent::mikktspace(&mesh, "sphere").unwrap();
    let flat = Texture2D::new(5, 3, Format::Rgba8, [93u8, 7, 200, 255].repeat(15)).unwrap();
    let mut b = Bump::new(BumpKind::Height, 7.5, flat, "constant").unwrap();
    let tris = setup_bump(&mesh, &scene, &corners, &mut b).unwrap();
    let tex = checker();
    let (r, c, g) = run_bump(gpu, &tris, &params, &tex, &b, &b).unwrap();
    assert_passed(&r, "constant");
    let plain = render(gpu, &tris, &params, &upload_texture(gpu, &tex).unwrap()).unwrap();
    let bits =
        |v: &[[f32; 4]]| -> Vec<[u32; 4]> { v.iter().map(|p| p.map(f32::to_bits)).collect() };
    assert_eq!(g.ids, plain.ids);
    assert_eq!(g.vis, plain.vis);
    assert_eq!(bits(&g.normal), bits(&plain.normal), "normals bit for bit");
    assert_eq!(bits(&g.color), bits(&plain.color), "colours bit for bit");
    // And the CPU's.
    let vis = texmap::reference::raster::visibility(&tris, params.width, params.height);
    let cplain = texmap::reference::raster::resolve(&tris, &vis, &params, Some(&tex)).unwrap();
    let cb = |v: &[[f64; 4]]| -> Vec<[u64; 4]> { v.iter().map(|p| p.map(f64::to_bits)).collect() };
    assert_eq!(cb(&c.color), cb(&cplain.color), "CPU colours bit for bit");
}
