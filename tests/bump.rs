//! Bump mapping and tangent-space normal maps (`raster_resolve.comp`'s `BUMP` variant) against
//! the CPU reference (`reference::bump`), on a sphere and on scene files, with glmark2-data's
//! asteroid height map and tangent-space normal map (installed by `tools/setup.sh`, read in
//! place). Ids, keys and depth bit for bit; normals and colours within their derived bounds;
//! a constant height map leaves every output bit for bit; the bound shown able to fail; bad
//! inputs refused by name.

mod common;

use std::path::Path;

use common::{output_text, texmap};
use texmap::gpu::ops::raster::{render, upload_texture};
use texmap::mesh::Mesh;
use texmap::pair::bump::{run_bump, setup_bump};
use texmap::pair::raster::params_for;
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

fn out_png(tag: &str) -> String {
    let d = std::env::temp_dir().join(format!("texmap-bump-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(format!("{tag}.png")).display().to_string()
}

/// `texmap render ARGS --compare`: exit 0, every check passed, the bump's normal check among
/// them.
fn render_ok(args: &[&str], needle: &str) -> String {
    let out = out_png("ok");
    let mut a = vec!["render"];
    a.extend_from_slice(args);
    a.extend(["--compare", "-o", &out]);
    let o = texmap(&a);
    let text = output_text(&o);
    assert_eq!(o.status.code(), Some(0), "{args:?}: {text}");
    assert!(text.contains(needle), "{args:?}: no {needle:?}: {text}");
    assert!(
        !text.contains("FAIL") && !text.contains("panicked"),
        "{text}"
    );
    assert!(text.contains("driver: skipped"), "{text}");
    text
}

#[test]
fn cli_bump_and_normal_map_on_a_sphere_and_on_scene_files() {
    let size = ["--size", "40x32", "--light", "lambert"];
    let mut a = vec!["sphere:32,16", "--texture", "procedural:checker"];
    a.extend(size);
    a.extend(["--bump", asset(HEIGHT), "--bump-scale", "3"]);
    render_ok(&a, "normals (--bump 3)");
    let mut a = vec!["cylinder:24"];
    a.extend(size);
    a.extend(["--normal-map", asset(NORMAL), "--normal-scale", "0.5"]);
    render_ok(&a, "normals (--normal-map 0.5)");
    // Across mip levels (the colour texture's chain; the map at the base level).
    render_ok(
        &[
            "plane",
            "--eye",
            "0,-4,0.6",
            "--texture",
            "procedural:checker",
            "--uv-scale",
            "4",
            "--mipmap",
            "linear",
            "--size",
            "32x32",
            "--light",
            "lambert",
            "--bump",
            HEIGHT,
        ],
        "uv gradients",
    );
    // A glTF file with --bump, and one whose materials bring their own normalTexture.
    let gltf = "/usr/share/assimp/models/glTF2/BoxTextured-glTF/BoxTextured.gltf";
    render_ok(
        &[
            gltf,
            "--size",
            "32x32",
            "--bump",
            HEIGHT,
            "--bump-scale",
            "8",
        ],
        "normals (--bump 8)",
    );
    // A glTF file whose primitive brings TANGENT (the tangents used as given), and an OBJ scene
    // with its MTL materials.
    let morph = "/usr/share/assimp/models/glTF2/glTF-Sample-Models/AnimatedMorphCube-glTF/AnimatedMorphCube.gltf";
    render_ok(
        &[morph, "--size", "32x32", "--normal-map", NORMAL],
        "normals (--normal-map 1)",
    );
    let spider = "/usr/share/assimp/models/OBJ/spider.obj";
    render_ok(
        &[spider, "--size", "32x32", "--bump", HEIGHT],
        "normals (--bump 1)",
    );
    let coat = "/usr/share/assimp/models/glTF2/ClearCoat-glTF/ClearCoatTest.gltf";
    if Path::new(coat).is_file() {
        let t = render_ok(&[coat, "--size", "32x32"], "normals (--normal-map");
        assert!(t.contains("its normalTexture"), "{t}");
    }
}

fn assert_clean_failure(args: &[&str], needle: &str) {
    let out = out_png("bad");
    let mut a = vec!["render"];
    a.extend_from_slice(args);
    a.extend(["-o", &out]);
    let o = texmap(&a);
    let text = output_text(&o);
    assert!(
        matches!(o.status.code(), Some(1 | 2)),
        "{args:?}: exit {:?}: {text}",
        o.status.code()
    );
    assert!(text.contains(needle), "{args:?}: no {needle:?}: {text}");
    assert!(!text.contains("panicked"), "{text}");
}

#[test]
fn bad_bump_inputs_are_refused_by_name() {
    let dir = std::env::temp_dir().join(format!("texmap-bump-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let corrupt = dir.join("corrupt.png");
    std::fs::write(&corrupt, b"not a png").unwrap();
    let corrupt = corrupt.display().to_string();
    let missing = dir.join("missing.png").display().to_string();
    let s = ["sphere:16,8", "--size", "16x16"];
    let with = |extra: &[&'static str]| -> Vec<&str> {
        let mut v: Vec<&str> = s.to_vec();
        v.extend_from_slice(extra);
        v
    };
    let mut a = with(&["--bump"]);
    a.push(&missing);
    assert_clean_failure(&a, "missing.png");
    let mut a = with(&["--normal-map"]);
    a.push(&corrupt);
    assert_clean_failure(&a, "corrupt.png");
    assert_clean_failure(
        &with(&["--bump", HEIGHT, "--bump-scale", "nan"]),
        "--bump-scale NaN: must be finite",
    );
    assert_clean_failure(
        &with(&["--normal-map", NORMAL, "--normal-scale", "inf"]),
        "--normal-scale inf: must be finite",
    );
    assert_clean_failure(
        &with(&["--bump", HEIGHT, "--backend", "driver"]),
        "does not implement bump",
    );
    assert_clean_failure(
        &with(&["--bump", HEIGHT, "--mapping", "sphere"]),
        "needs --mapping uv",
    );
    // bunny.obj has no texture coordinates.
    let bunny = "/usr/share/glmark2/models/bunny.obj";
    assert_clean_failure(
        &[bunny, "--size", "16x16", "--normal-map", NORMAL],
        "bunny.obj: the mesh has no texture coordinates",
    );
}
