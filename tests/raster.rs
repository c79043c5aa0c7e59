//! GPU `raster.comp` + `raster_resolve.comp` against the CPU reference, the driver's graphics
//! pipeline (`raster_driver.vert` + `.frag`) against both, and the fill rule held against a
//! brute-force check; each check shown able to fail.

mod common;

use texmap::cases::raster::tiling;
use texmap::cases::CaseResult;
use texmap::compare::{compare, DriverPolicy, Field, Tolerance};
use texmap::gpu::ops::raster::{
    prepare_routed, prepare_with, render, upload_texture, Outputs, Route,
};
use texmap::gpu::ops::raster_driver;
use texmap::gpu::ops::OpError;
use texmap::pair::raster::{check_driver, params_for, white};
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
                let inside = if inclusive {
                    e.iter().all(|&e| e >= 0)
                } else {
                    e.iter().all(|&e| e > 0)
                };
                if inside {
                    let i = (py as u32 * w + px as u32) as usize;
                    vis[i] = vis[i].min(key(t.depth(px, py), r as u32));
                }
            }
        }
    }
    vis
}

/// A 61x47 screen-space tiling (9x7 quads) with its vertices on pixel centres, set up.
fn centre_tiling(seed: u64) -> (u32, u32, Scene, Vec<RasterTri>) {
    let (w, h) = (61, 47);
    let mut scene = Scene::new(w, h);
    scene.projection = Projection::Screen;
    let tris = setup(&tiling(w, h, 9, 7, seed, true), &scene).unwrap();
    (w, h, scene, tris)
}

#[test]
fn a_wrong_fill_rule_is_caught() {
    let gpu = common::gpu();
    let (w, h, scene, tris) = centre_tiling(11);
    // The brute-force count fails for a rule without the top-left tie-break.
    let mut doubled = 0;
    let mut holes = 0;
    for py in 0..h as i32 {
        for px in 0..w as i32 {
            let n_incl = tris
                .iter()
                .filter(|t| t.edges(px, py).iter().all(|&e| e >= 0))
                .count();
            let n_excl = tris
                .iter()
                .filter(|t| t.edges(px, py).iter().all(|&e| e > 0))
                .count();
            doubled += (n_incl > 1) as u32;
            holes += (n_excl == 0) as u32;
        }
    }
    assert!(
        doubled > 0 && holes > 0,
        "the tiling must put centres on edges: {doubled} {holes}"
    );
    assert!(coverage_counts(&tris, w, h).iter().all(|&c| c == 1));
    // The GPU against a reference with a wrong rule: the exact comparison fails.
    let p = params_for(&scene, Mapping::Uv, Interpolation::Affine);
    let tex = upload_texture(gpu, &white()).unwrap();
    let g = render(gpu, &tris, &p, &tex).unwrap();
    let keys = |v: &[u64]| Field::new(w, h, 1, v.iter().map(|&k| k as f64).collect());
    for inclusive in [true, false] {
        let wrong = wrong_rule(&tris, w, h, inclusive);
        let c = compare(
            "gpu vs wrong rule",
            &keys(&g.vis),
            &keys(&wrong),
            &Tolerance::Exact,
        )
        .unwrap();
        assert!(!c.passed && c.over > 0, "{c}");
    }
    common::assert_no_validation_errors(gpu);
}

#[test]
fn driver_tiling_covers_every_centre_once_and_a_changed_id_is_caught() {
    let gpu = common::gpu();
    let (w, _, scene, tris) = centre_tiling(12);
    let p = params_for(&scene, Mapping::Uv, Interpolation::Affine);
    let tex = upload_texture(gpu, &white()).unwrap();
    let d = raster_driver::render(gpu, &tris, &p, &tex).unwrap();
    // The driver's own rasterizer: every centre of the tiling covered (no holes), and the
    // same ids as the compute path (no overlaps to be ambiguous about).
    assert!(
        d.ids.iter().all(|&i| i != 0),
        "a hole in the driver's tiling"
    );
    let g = render(gpu, &tris, &p, &tex).unwrap();
    assert_eq!(d.ids, g.ids, "driver and compute ids differ on a tiling");
    let policy = DriverPolicy::for_driver(gpu.info().driver_id);
    let mut r = CaseResult::new();
    let diff = check_driver(&mut r, &policy, &tris, &p, &white(), &d, &g, "compute").unwrap();
    assert!(r.checks.iter().all(|c| c.comparison.passed));
    assert_eq!((diff.coverage, diff.ids), (0, 0));
    // One pixel showing its neighbour's triangle fails the id check.
    let mut bad = d;
    let i = (20 * w + 30) as usize;
    bad.ids[i] = if bad.ids[i] == 1 { 2 } else { 1 };
    let mut r = CaseResult::new();
    let diff = check_driver(&mut r, &policy, &tris, &p, &white(), &bad, &g, "compute").unwrap();
    assert_eq!(diff.ids, 1);
    assert!(r
        .checks
        .iter()
        .any(|c| c.comparison.what.starts_with("ids") && !c.comparison.passed));
    common::assert_no_validation_errors(gpu);
}

#[test]
fn colour_only_resolve_writes_the_same_colours() {
    // Outputs::Color skips the other outputs and the reads they need, not the arithmetic of
    // the colour: bit for bit the same, lit and unlit, uv and sphere mappings, at the base
    // level and across levels (the gradients computed, not written).
    let gpu = common::gpu();
    let scene = Scene::new(48, 40);
    let mesh = texmap::mesh::Mesh::sphere(24, 12).unwrap();
    let tris = setup(&mesh, &scene).unwrap();
    let tex =
        texmap::texture::Texture2D::procedural("uv-grid", texmap::texture::Format::Rgba8).unwrap();
    let lod = texmap::pair::raster::render_lod(
        [tex.width, tex.height],
        texmap::params::lod::Mipmap::Linear,
        4,
    );
    let chain = texmap::reference::lod::chain(&tex, lod.levels).unwrap();
    let plain = upload_texture(gpu, &tex).unwrap();
    let mipped = texmap::gpu::ops::raster::upload_texture_lod(gpu, &chain, &lod).unwrap();
    for (mapping, light, gtex) in [
        (Mapping::Uv, 0, &plain),
        (Mapping::Sphere, 1, &plain),
        (Mapping::Sphere, 1, &mipped),
    ] {
        let mut p = params_for(&scene, mapping, Interpolation::Perspective);
        p.light = light;
        let all = render(gpu, &tris, &p, gtex).unwrap();
        let c = prepare_with(gpu, &tris, &p, gtex, Outputs::Color).unwrap();
        let (a, b) = c.run(gpu, gtex).unwrap();
        let colour = c.read(gpu, a, b).unwrap();
        assert!(colour.ids.is_empty() && colour.uv.is_empty() && colour.grad.is_empty());
        assert_eq!(colour.vis, all.vis);
        assert!(
            colour.color == all.color,
            "{mapping:?} light {light}: colours differ"
        );
    }
    common::assert_no_validation_errors(gpu);
}

#[test]
fn driver_refuses_the_wireframe_with_its_typed_error() {
    let gpu = common::gpu();
    let scene = Scene::new(16, 16);
    let mut p = params_for(&scene, Mapping::Uv, Interpolation::Perspective);
    p.wire = 1;
    let tris = setup(&texmap::mesh::Mesh::plane(), &scene).unwrap();
    let tex = upload_texture(gpu, &white()).unwrap();
    match raster_driver::render(gpu, &tris, &p, &tex) {
        Err(OpError::DriverUnsupported { mode, .. }) => assert!(mode.contains("wireframe")),
        Err(e) => panic!("wrong error: {e}"),
        Ok(_) => panic!("the driver drew a Bresenham wireframe"),
    }
}

/// The oracle samples the base level only: a texture uploaded with its chain is refused with
/// the typed error naming the mode.
#[test]
fn driver_refuses_lod_modes_with_its_typed_error() {
    use texmap::gpu::ops::raster::upload_texture_lod;
    use texmap::pair::raster::render_lod;
    use texmap::params::lod::Mipmap;
    use texmap::texture::{Format, Texture2D};
    let gpu = common::gpu();
    let scene = Scene::new(16, 16);
    let p = params_for(&scene, Mapping::Uv, Interpolation::Perspective);
    let tris = setup(&texmap::mesh::Mesh::plane(), &scene).unwrap();
    let tex = Texture2D::procedural("checker:16x16", Format::Rgba8).unwrap();
    let lod = render_lod([16, 16], Mipmap::Linear, 4);
    let chain = texmap::reference::lod::chain(&tex, lod.levels).unwrap();
    let gtex = upload_texture_lod(gpu, &chain, &lod).unwrap();
    match raster_driver::render(gpu, &tris, &p, &gtex) {
        Err(OpError::DriverUnsupported { mode, .. }) => {
            assert!(
                mode.contains("mip levels") && mode.contains("aniso4"),
                "{mode}"
            )
        }
        Err(e) => panic!("wrong error: {e}"),
        Ok(_) => panic!("the driver sampled across levels"),
    }
    // A chain whose levels do not halve is refused by the upload.
    let mut bad = chain.clone();
    bad.swap(1, 2);
    assert!(upload_texture_lod(gpu, &bad, &lod).is_err());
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
    assert!(g.ids.contains(&1));
    assert!(
        g.ids.iter().all(|&i| i <= 1),
        "triangle 1 (id 2) must lose every tie"
    );
    // The driver's LESS test keeps the first triangle drawn: the same.
    let d = raster_driver::render(gpu, &tris, &p, &tex).unwrap();
    assert_eq!(
        d.ids, g.ids,
        "the driver breaks depth ties as the compute path does"
    );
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

fn texmap(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_texmap"))
        .args(args)
        .output()
        .expect("texmap runs")
}

#[test]
fn render_refuses_bad_input_with_exit_2() {
    let dir = std::env::temp_dir().join(format!("texmap-raster-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad_obj = dir.join("bad.obj");
    std::fs::write(&bad_obj, "v 0 0 0\nv 1 0 0\nf 1 2 3\n").unwrap();
    let nan_obj = dir.join("nan.obj");
    std::fs::write(&nan_obj, "v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
    let empty_obj = dir.join("empty.obj");
    std::fs::write(&empty_obj, "v 0 0 0\n").unwrap();
    let out = dir.join("x.png");
    let out = out.to_str().unwrap();
    let cases: &[(&[&str], &str)] = &[
        (&["sphere", "--size", "0x0"], "at least 1"),
        (&["sphere", "--projection", "perspective:180"], "(0, 180)"),
        (&["sphere", "--eye", "0,0,0"], "equals the target"),
        (&["sphere", "--up", "1,0,0"], "parallel"),
        (&[bad_obj.to_str().unwrap()], "bad.obj:3: vertex index 3"),
        (&[nan_obj.to_str().unwrap()], "nan.obj:2: position"),
        (&[empty_obj.to_str().unwrap()], "empty mesh"),
        (&["sphere", "--size", "20000x20000"], "16384"),
        (
            &["sphere", "--texture", "noise:plaid", "--mapping", "solid"],
            "marble",
        ),
        (&["sphere", "--texture", "noise:marble"], "--mapping solid"),
        (&["sphere", "--mapping", "solid"], "noise:KIND"),
        (
            &["sphere", "--texture", "vol.raw", "--mapping", "solid"],
            "--dims WxHxD",
        ),
        (&["sphere", "--dims", "4x4x4"], "--dims: only for a volume"),
    ];
    for (args, want) in cases {
        let mut a = vec!["render"];
        a.extend_from_slice(args);
        a.extend(["-o", out, "--backend", "cpu"]);
        let o = texmap(&a);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(
            err.contains(want) && !err.contains("panicked"),
            "{args:?}: {err}"
        );
    }
}

/// The raw ids of `sphere:32,16` at 40x30: background in the corner, the sphere in the centre.
fn assert_sphere_ids(raw: &std::path::Path) {
    let ids: Vec<u32> = std::fs::read(raw)
        .unwrap()
        .chunks_exact(4)
        .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        .collect();
    assert_eq!(ids.len(), 40 * 30);
    assert_eq!(ids[0], 0, "the corner is background");
    assert!(ids[15 * 40 + 20] > 0, "the centre is the sphere");
}

#[test]
fn render_compare_passes_and_writes_raw_ids() {
    let dir = std::env::temp_dir().join(format!("texmap-raster-cmp-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let raw = dir.join("ids.raw");
    let o = texmap(&[
        "render",
        "sphere:32,16",
        "--size",
        "40x30",
        "--texture",
        "procedural:uv-grid",
        "--mapping",
        "sphere",
        "--light",
        "lambert",
        "--compare",
        "--output",
        "id",
        "-o",
        raw.to_str().unwrap(),
    ]);
    let text = String::from_utf8_lossy(&o.stdout);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{text}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(text.contains("ids k+1") && !text.contains("FAIL"), "{text}");
    for pair in ["gpu vs cpu:", "driver vs gpu:", "driver vs cpu:"] {
        assert!(text.contains(pair), "{pair} missing: {text}");
    }
    // The driver's uv judged (a verdict line), its difference from the compute uv reported.
    for line in [
        "driver vs cpu: uv: driver vs the reference's f64 uv",
        "(the driver's interpolation, reported)",
    ] {
        assert!(text.contains(line), "{line} missing: {text}");
    }
    assert_sphere_ids(&raw);
}

#[test]
fn render_driver_backend_writes_the_drivers_ids_and_refuses_the_wireframe() {
    let dir = std::env::temp_dir().join(format!("texmap-raster-drv-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let raw = dir.join("ids.raw");
    let args = [
        "render",
        "sphere:32,16",
        "--size",
        "40x30",
        "--backend",
        "driver",
        "--output",
        "id",
        "-o",
        raw.to_str().unwrap(),
    ];
    let o = texmap(&args);
    let text = String::from_utf8_lossy(&o.stdout);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{text}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(
        text.contains("driver: ") && !text.contains("gpu: "),
        "{text}"
    );
    assert_sphere_ids(&raw);
    let mut wire = args.to_vec();
    wire.push("--wireframe");
    let o = texmap(&wire);
    let err = String::from_utf8_lossy(&o.stderr);
    // A mode the oracle never has: bad usage.
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("wireframe") && !err.contains("panicked"),
        "{err}"
    );
    // A frame whose exact viewport (2S, S a power of two) exceeds the device's limit is refused
    // with the numbers (lavapipe: maxViewportDimensions 16384, so 9000 pixels need 32768).
    let mut wide = args.to_vec();
    wide[3] = "9000x8";
    let o = texmap(&wide);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("maxViewportDimensions") && !err.contains("panicked"),
        "{err}"
    );
}

/// A GPU (validation on) whose shaders are a copy with `site` (found `count` times) in `file`
/// replaced by `mutation`, and the copy's folder (`tag`).
fn mutant_gpu(
    tag: &str,
    file: &str,
    site: &str,
    count: usize,
    mutation: &str,
) -> (texmap::gpu::Gpu, std::path::PathBuf) {
    let dir = common::temp_dir(tag);
    let shaders = common::copy_of_shaders(&dir.join("shaders"));
    let f = shaders.join(file);
    let text = std::fs::read_to_string(&f).unwrap();
    assert_eq!(
        text.matches(site).count(),
        count,
        "mutation sites not found"
    );
    std::fs::write(&f, text.replace(site, mutation)).unwrap();
    let gpu = texmap::gpu::Gpu::new(&texmap::gpu::GpuOptions {
        validation: true,
        shader_dir: Some(shaders),
        ..texmap::gpu::GpuOptions::from_env()
    })
    .unwrap();
    (gpu, dir)
}

/// The driver oracle drawn affinely where perspective is asked for (`w = 1` in
/// `raster_driver.vert`, uv off by up to 3.9 on the near-plane crossing) fails the driver's uv
/// check alone, on every perspective driver case with a visible difference: coverage, ids,
/// depth and colour at the driver's own uv still pass. The shipped shader passes the same
/// cases (`registry_cases_pass`).
#[test]
fn an_affine_driver_fails_the_driver_uv_check() {
    let (mutant, dir) = mutant_gpu(
        "raster-driver-affine",
        "raster_driver.vert",
        "1.0 / tris[r].q[k]",
        1,
        "1.0",
    );
    for name in [
        "raster/driver/plane/near-crossing",
        "raster/driver/plane/supersample-4x4",
        "raster/driver/mesh/cube",
    ] {
        let cases = texmap::cases::matching(name);
        assert_eq!(cases.len(), 1, "{name}");
        let rep = texmap::cases::run_case(&mutant, &cases[0], &dir.join("evidence"));
        assert!(rep.error.is_none(), "{name}: {:?}", rep.error);
        assert!(
            !rep.passed && !rep.failures.is_empty(),
            "{name} passed affine"
        );
        for f in &rep.failures {
            assert!(f.contains("uv: driver vs the reference"), "{name}: {f}");
        }
    }
    assert!(mutant.take_validation_errors().is_empty());
    std::fs::remove_dir_all(&dir).ok();
}

/// Solid textures on a sphere (Abb. 12 rasterized): the GPU's marble within the noise bound of
/// the f64 reference and a trilinear RGB-cube volume within the 3D sampler's, and a shader whose
/// solid coordinate is off by 1e-4 relative fails the colour check alone for both (the bounds
/// are far tighter than the textures' change).
#[test]
fn solid_textures_pass_and_a_shifted_coordinate_fails() {
    use texmap::mesh::Mesh;
    use texmap::pair::raster::run_scene_with;
    use texmap::params::raster::SolidNoise;
    use texmap::reference::noise::NoiseTables;
    use texmap::reference::raster::Shading;
    use texmap::texture::{Format, Volume};
    let scene = Scene::new(64, 64);
    let mut p = params_for(&scene, Mapping::Solid, Interpolation::Perspective);
    p.light = 1;
    let solid = SolidNoise::parse("noise:marble").unwrap();
    let tables = NoiseTables::new(0);
    let vol = Volume::procedural("rgb-cube", [16, 16, 16], Format::Rgba8).unwrap();
    let shadings = [
        (
            2.5,
            Shading::Noise {
                solid: &solid,
                tables: &tables,
            },
        ),
        (0.75, Shading::Volume(&vol)),
    ];
    let mesh = Mesh::sphere(40, 20).unwrap();
    let gpu = common::gpu();
    for (scale, shading) in shadings {
        p.light_dir[3] = scale;
        let (r, _, _, _) = run_scene_with(gpu, &mesh, &scene, &p, shading).unwrap();
        for c in &r.checks {
            assert!(c.comparison.passed, "{}", c.comparison);
        }
    }
    common::assert_no_validation_errors(gpu);

    // The shading include shared by the resolve pass and the driver oracle.
    let (mutant, dir) = mutant_gpu(
        "raster-solid-mutant",
        "common/raster_shade.glsl",
        "precise vec3 q = pos * pc.light_dir.w;",
        2,
        "precise vec3 q = pos * (pc.light_dir.w * 1.0001);",
    );
    for (scale, shading) in shadings {
        p.light_dir[3] = scale;
        let (r, _, _, _) = run_scene_with(&mutant, &mesh, &scene, &p, shading).unwrap();
        for c in &r.checks {
            let colour = c.comparison.what.starts_with("colour");
            assert_eq!(c.comparison.passed, !colour, "{}", c.comparison);
        }
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn render_solid_textures_compare() {
    let dir = std::env::temp_dir().join(format!("texmap-raster-solid-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("solid.png");
    let out = out.to_str().unwrap();
    // Turbulence, and a procedural volume (the RGB cube's ramps), through the solid mapping.
    let runs: [(&[&str], &str); 2] = [
        (
            &["--texture", "noise:turbulence", "--uv-scale", "3"],
            "GPU solid noise",
        ),
        (
            &[
                "--texture",
                "procedural:rgb-cube",
                "--dims",
                "8x8x8",
                "--uv-scale",
                "0.5",
            ],
            "GPU solid volume",
        ),
    ];
    for (args, check) in runs {
        let mut a = vec![
            "render",
            "sphere:32,16",
            "--size",
            "48x48",
            "--mapping",
            "solid",
        ];
        a.extend_from_slice(args);
        a.extend(["--compare", "-o", out]);
        let o = texmap(&a);
        let text = String::from_utf8_lossy(&o.stdout);
        assert_eq!(o.status.code(), Some(0), "{text}");
        assert!(text.contains(check) && !text.contains("FAIL"), "{text}");
        let img = image::open(out).unwrap().to_rgba8();
        let c = img.get_pixel(24, 24);
        assert!(
            c[0] > 0 && c[0] < 255,
            "{args:?}: the centre is textured: {c:?}"
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// The reference's analytic gradients against differences of its own uv over the pixels of
/// the same record within two of it (a smooth function there): Richardson's
/// `(4 D1 - D2) / 3` of the central differences over 1 and 2 pixels leaves a fourth-order
/// term, under 1e-3 of the gradient here. On the receding plane (uv mapping, perspective) and
/// a coarse sphere (the chain rule through atan; pairs across phi's seam skipped).
#[test]
fn reference_gradients_match_central_differences() {
    use texmap::mesh::Mesh;
    use texmap::pair::raster::receding_plane;
    use texmap::reference::raster::{coord_grads, resolve, visibility};
    let sphere = {
        let scene = Scene::new(96, 96);
        let p = params_for(&scene, Mapping::Sphere, Interpolation::Perspective);
        (Mesh::sphere(16, 8).unwrap(), scene, p)
    };
    for (name, (mesh, scene, p)) in [("plane", receding_plane(96, 64)), ("sphere", sphere)] {
        let tris = setup(&mesh, &scene).unwrap();
        let (w, h) = (scene.width as i32, scene.height as i32);
        let vis = visibility(&tris, w as u32, h as u32);
        let f = resolve(&tris, &vis, &p, None).unwrap();
        let idx = |x: i32, y: i32| (y * w + x) as usize;
        let (mut compared, mut worst) = (0, 0.0f64);
        for y in 2..h - 2 {
            for x in 2..w - 2 {
                let r = f.record[idx(x, y)];
                let same = (-2..=2)
                    .flat_map(|k| [(x + k, y), (x, y + k)])
                    .all(|(a, b)| f.record[idx(a, b)] == r);
                if r == u32::MAX || !same {
                    continue;
                }
                let g = coord_grads(&tris[r as usize], x, y, &p);
                // (4 D1 - D2) / 3 along (dx, dy), component c.
                let rich = |dx: i32, dy: i32, c: usize| {
                    let uv = |k: i32| f.uv[idx(x + k * dx, y + k * dy)][c];
                    let d1 = (uv(1) - uv(-1)) / 2.0;
                    let d2 = (uv(2) - uv(-2)) / 4.0;
                    ((4.0 * d1 - d2) / 3.0, (uv(2) - uv(-2)).abs())
                };
                let fd = [rich(1, 0, 0), rich(1, 0, 1), rich(0, 1, 0), rich(0, 1, 1)];
                if fd.iter().any(|v| v.1 > 0.5) {
                    continue;
                }
                let scale = g.iter().fold(1e-9f64, |m, v| m.max(v.abs()));
                for k in 0..4 {
                    let rel = (g[k] - fd[k].0).abs() / scale;
                    worst = worst.max(rel);
                    assert!(rel < 1e-3, "{name} ({x}, {y}) {k}: {g:?} vs {fd:?}");
                }
                compared += 1;
            }
        }
        assert!(compared > 500, "{name}: {compared} pixels compared");
        eprintln!("{name}: {compared} pixels, worst relative difference {worst:.2e}");
    }
}

/// A resolve pass whose gradients are off by a factor 1.5 (the uv scale's product in the LOD
/// path edited) fails the gradient check alone: its colour is still held at its own gradients,
/// so the gradient check is what catches a wrong LOD; the same scene passes with the shipped
/// shaders (the registry case).
#[test]
fn a_gradient_off_by_a_factor_is_caught() {
    use texmap::pair::raster::{receding_plane, render_lod, run_scene_lod};
    use texmap::params::lod::Mipmap;
    use texmap::texture::{Format, Texture2D};
    let (mutant, dir) = mutant_gpu(
        "raster-lod-mutant",
        "raster_resolve.comp",
        "lod_grad = map_grad(duv, pos, dpx, dpy) * pc.light_dir.w;",
        1,
        "lod_grad = map_grad(duv, pos, dpx, dpy) * (pc.light_dir.w * 1.5);",
    );
    let (mesh, scene, p) = receding_plane(96, 64);
    let tex = Texture2D::procedural("checker:64x64", Format::Rgba8).unwrap();
    for aniso in [1, 16] {
        let lod = render_lod([64, 64], Mipmap::Linear, aniso);
        let (r, _, _, _) = run_scene_lod(&mutant, &mesh, &scene, &p, &tex, &lod).unwrap();
        for c in &r.checks {
            let grad = c.comparison.what.starts_with("uv gradients");
            assert_eq!(c.comparison.passed, !grad, "{}", c.comparison);
        }
    }
    assert!(mutant.take_validation_errors().is_empty());
    std::fs::remove_dir_all(&dir).ok();
}

/// `texmap render` across levels: `--compare` passes with trilinear and 16x anisotropy (the
/// driver skipped by name), `--mipmap none` writes the same bytes as no LOD flag, the driver
/// backend refuses LOD modes with its typed error (bad usage, exit 2), and bad LOD flags are
/// usage errors.
#[test]
fn render_lod_flags() {
    let dir = common::temp_dir("raster-lod-cli");
    let out = |n: &str| dir.join(n).to_str().unwrap().to_string();
    let base = [
        "render",
        "plane",
        "--size",
        "64x48",
        "--eye",
        "0,-1.5,0.2",
        "--texture",
        "procedural:checker",
        "--uv-scale",
        "4",
    ];
    let run = |extra: &[&str], o: &str| {
        let mut a: Vec<&str> = base.to_vec();
        a.extend_from_slice(extra);
        a.extend(["-o", o]);
        texmap(&a)
    };
    let cmp = out("cmp.png");
    let o = run(
        &["--mipmap", "linear", "--anisotropy", "16", "--compare"],
        &cmp,
    );
    let text = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(0), "{text}");
    assert!(
        text.contains("gpu vs cpu: uv gradients") && text.contains("driver: skipped"),
        "{text}"
    );
    assert!(!text.contains("FAIL"), "{text}");
    let (a, b) = (out("plain.raw"), out("none.raw"));
    assert_eq!(run(&[], &a).status.code(), Some(0));
    assert_eq!(run(&["--mipmap", "none"], &b).status.code(), Some(0));
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
    let o = run(&["--mipmap", "linear", "--backend", "driver"], &cmp);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("mip levels") && !err.contains("panicked"),
        "{err}"
    );
    for (flags, want) in [
        (
            &["--mipmap", "cubic"][..],
            "expected none, nearest or linear",
        ),
        (&["--anisotropy", "17"][..], "--anisotropy 17"),
        (&["--levels", "9"][..], "at most 7 levels"),
        (&["--lod-bias", "nan"][..], "--lod-bias"),
    ] {
        let o = run(flags, &cmp);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{flags:?}: {err}");
        assert!(
            err.contains(want) && !err.contains("panicked"),
            "{flags:?}: {err}"
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}
/// Non-finite mesh attributes are refused by vertex, naming the mesh (they made every covered
/// pixel inf or NaN on both sides: "gpu inf vs reference inf"), and a uv scale below f32's
/// smallest normal, which lavapipe flushes to zero, is within the uv bound's flush-to-zero
/// term rather than a failure.
#[test]
fn render_refuses_non_finite_attributes_and_allows_flushed_uvs() {
    let dir = common::temp_dir("raster-non-finite");
    let obj = dir.join("inf.obj");
    std::fs::write(
        &obj,
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt inf 0\nvt 1 0\nvt 0 1\nf 1/1 2/2 3/3\n",
    )
    .unwrap();
    let out = dir.join("out.png");
    let (obj, out) = (obj.to_str().unwrap(), out.to_str().unwrap());
    let o = texmap(&["render", obj, "--size", "16x16", "--compare", "-o", out]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains(obj) && err.contains("vertex 0") && err.contains("not finite"),
        "{err}"
    );
    let o = texmap(&[
        "render",
        "sphere",
        "--size",
        "32x32",
        "--uv-scale",
        "1e-45",
        "--compare",
        "-o",
        out,
    ]);
    let text = String::from_utf8_lossy(&o.stdout);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{text}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(
        text.contains("gpu vs cpu: uv") && !text.contains("FAIL"),
        "{text}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// The raw little-endian f32 values of `path`.
fn raw_f32(path: &std::path::Path) -> Vec<f32> {
    std::fs::read(path)
        .unwrap()
        .chunks_exact(4)
        .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        .collect()
}

#[test]
fn render_supersampling_writes_the_requested_size_resolved() {
    let dir = std::env::temp_dir().join(format!("texmap-raster-ss-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    // A white strip over x in [0, 1.5] image pixels, the full height and beyond: column 0
    // covered, column 1 half its samples (x + 0.25 / 0.75 at 4 samples, + 1/8 .. 7/8 at 16),
    // columns 2 and 3 background.
    let obj = dir.join("strip.obj");
    std::fs::write(
        &obj,
        "v 0 -1 0.5\nv 1.5 -1 0.5\nv 1.5 5 0.5\nv 0 5 0.5\nf 1 2 3 4\n",
    )
    .unwrap();
    for samples in ["4", "16"] {
        let raw = dir.join(format!("strip-{samples}.raw"));
        let png = dir.join(format!("strip-{samples}.png"));
        for out in [&raw, &png] {
            let o = texmap(&[
                "render",
                obj.to_str().unwrap(),
                "--projection",
                "screen",
                "--size",
                "4x3",
                "--samples",
                samples,
                "--compare",
                "-o",
                out.to_str().unwrap(),
            ]);
            let text = String::from_utf8_lossy(&o.stdout);
            assert_eq!(
                o.status.code(),
                Some(0),
                "{text}{}",
                String::from_utf8_lossy(&o.stderr)
            );
            assert!(
                text.contains("gpu vs cpu") && !text.contains("FAIL"),
                "{text}"
            );
        }
        let v = raw_f32(&raw);
        assert_eq!(
            v.len(),
            4 * 3 * 4,
            "--samples {samples}: a 4x3 RGBA f32 image"
        );
        for y in 0..3 {
            for (x, want) in [1.0f32, 0.5, 0.0, 0.0].into_iter().enumerate() {
                let px = &v[(y * 4 + x) * 4..][..4];
                for c in 0..3 {
                    assert!(
                        (px[c] - want).abs() <= 1e-6,
                        "--samples {samples}: pixel ({x}, {y}) {px:?}, want {want}"
                    );
                }
                assert_eq!(px[3], 1.0, "--samples {samples}: pixel ({x}, {y}) alpha");
            }
        }
        // The PNG's IHDR: width and height big endian at bytes 16 and 20.
        let b = std::fs::read(&png).unwrap();
        let be = |i: usize| u32::from_be_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]]);
        assert_eq!(
            (be(16), be(20)),
            (4, 3),
            "--samples {samples}: the PNG's size"
        );
    }
}

#[test]
fn render_far_plane_is_drawn_by_no_backend() {
    let dir = std::env::temp_dir().join(format!("texmap-raster-far-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    // A screen-space quad at depth exactly 1 (the far plane): the driver's depth test LESS
    // against its 1.0 clear fails, and compute and the CPU skip it the same way.
    let obj = dir.join("far.obj");
    std::fs::write(&obj, "v 2 2 1\nv 30 3 1\nv 29 20 1\nv 1 21 1\nf 1 2 3 4\n").unwrap();
    let raw = dir.join("far.raw");
    let o = texmap(&[
        "render",
        obj.to_str().unwrap(),
        "--projection",
        "screen",
        "--size",
        "32x24",
        "--compare",
        "--output",
        "id",
        "-o",
        raw.to_str().unwrap(),
    ]);
    let text = String::from_utf8_lossy(&o.stdout);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{text}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    for pair in ["gpu vs cpu:", "driver vs gpu:", "driver vs cpu:"] {
        assert!(text.contains(pair), "{pair} missing: {text}");
    }
    assert!(!text.contains("FAIL"), "{text}");
    let ids = std::fs::read(&raw).unwrap();
    assert_eq!(ids.len(), 32 * 24 * 4);
    assert!(ids.iter().all(|&b| b == 0), "nothing is drawn at depth 1");
}

#[test]
fn render_refuses_coordinates_the_setup_cannot_resolve_by_name() {
    let dir = std::env::temp_dir().join(format!("texmap-raster-huge-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    // Edge-on (the plane z = 0 holds the eye) and crossing the near plane.
    for (big, shown) in [("1e20", "1e20"), ("3.4e38", "3.4e38")] {
        let obj = dir.join(format!("edge-{big}.obj"));
        std::fs::write(
            &obj,
            format!("v -{big} -{big} 0\nv {big} -{big} 0\nv 0 {big} 0\nf 1 2 3\n"),
        )
        .unwrap();
        let out = dir.join("x.png");
        let o = texmap(&[
            "render",
            obj.to_str().unwrap(),
            "--up",
            "0,0.6,0.8",
            "--size",
            "64x64",
            "--backend",
            "cpu",
            "-o",
            out.to_str().unwrap(),
        ]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{big}: {err}");
        assert!(
            err.contains("triangle 0") && err.contains(shown) && !err.contains("panicked"),
            "{big}: {err}"
        );
        assert!(!out.exists(), "{big}: nothing written");
    }
}

/// The driver's viewport half side: a power of two at least 2 (a 1x1 frame's `[-1, 1]` drew
/// nothing), at least the frame's side, holding every record vertex (the default cylinder's
/// record at y = 16817/256 px in a 64x64 frame needs 128), and capped at the device's limit
/// (then the frame's own power of two, the records past it clipped by the driver).
#[test]
fn driver_view_scale_holds_every_vertex_and_is_at_least_two() {
    let mut t = <RasterTri as bytemuck::Zeroable>::zeroed();
    assert_eq!(raster_driver::view_scale(1, 1, &[], 8192), 2);
    assert_eq!(raster_driver::view_scale(3, 2, &[], 8192), 4);
    assert_eq!(raster_driver::view_scale(64, 64, &[t], 8192), 64);
    t.v = [[2093, 16817], [2093, -433], [2558, -689]];
    assert_eq!(raster_driver::view_scale(64, 64, &[t], 8192), 128);
    t.v[0] = [-16384 * 256, 0];
    assert_eq!(raster_driver::view_scale(64, 64, &[t], 32768), 16384);
    assert_eq!(raster_driver::view_scale(64, 64, &[t], 4096), 4096);
    assert_eq!(raster_driver::view_scale(16384, 64, &[t], 4096), 16384);
}

/// A 32x32 float texture of the 8-bit quantisation's ties: each `(2k + 1) / 510` rounded to f32
/// and its two f32 neighbours, where an f32 product `v * 255` can round onto the tie from
/// either side, and values beyond [0, 1].
fn tie_texture() -> texmap::texture::Texture2D {
    use texmap::texture::{Format, Texture2D};
    let mut values = vec![-0.25f32, -0.0, 0.0, 1.0, 1.5, f32::MIN_POSITIVE, 1e-30];
    for k in 0..255u32 {
        let t = ((2 * k + 1) as f64 / 510.0) as f32;
        values.extend([
            f32::from_bits(t.to_bits() - 1),
            t,
            f32::from_bits(t.to_bits() + 1),
        ]);
    }
    let data: Vec<u8> = (0..32 * 32 * 4)
        .flat_map(|i| values[(i * 7) % values.len()].to_le_bytes())
        .collect();
    Texture2D::new(32, 32, Format::Rgba32f, data).unwrap()
}

#[test]
fn packed_rgba8_frame_is_the_quantised_float_frame() {
    // Outputs::Rgba8 packs each colour as write_png's 8-bit codes of the same float colour
    // (exact: integer codes, no tolerance), uncovered pixels the background's (filled before
    // the resolve): the sphere lit and unlit, the cube, a plane across levels, an sRGB
    // texture's linear colours, and float textures beyond [0, 1] and on the ties; by both
    // routes (Route: binned where the device has shaderInt64, and two passes), in a frame of
    // whole 8x8 tiles and in one of partial tiles at its right and bottom edges.
    use texmap::gpu::ops::raster::upload_texture_lod;
    use texmap::params::sampler::FILTER_NEAREST;
    use texmap::texture::{rgba8_mismatches, Format, Texture2D};
    let gpu = common::gpu();
    let scene = Scene::new(96, 80);
    let sphere = texmap::mesh::Mesh::sphere(24, 12).unwrap();
    let cube = texmap::mesh::Mesh::cube();
    let plane = texmap::mesh::Mesh::plane();
    let grid = Texture2D::procedural("uv-grid", Format::Rgba8).unwrap();
    let lod = texmap::pair::raster::render_lod(
        [grid.width, grid.height],
        texmap::params::lod::Mipmap::Linear,
        4,
    );
    let chain = texmap::reference::lod::chain(&grid, lod.levels).unwrap();
    let plain = upload_texture(gpu, &grid).unwrap();
    let mipped = upload_texture_lod(gpu, &chain, &lod).unwrap();
    let srgb = upload_texture(gpu, &grid.convert(Format::Rgba8Srgb).unwrap()).unwrap();
    let random =
        upload_texture(gpu, &Texture2D::random(64, 64, Format::Rgba32f, 5).unwrap()).unwrap();
    let ties = upload_texture(gpu, &tie_texture()).unwrap();
    let mut near_ties = 0usize;
    for (what, mesh, mapping, light, gtex, nearest) in [
        ("sphere unlit", &sphere, Mapping::Uv, 0, &plain, false),
        ("sphere lit", &sphere, Mapping::Sphere, 1, &plain, false),
        ("cube lit", &cube, Mapping::Uv, 1, &plain, false),
        (
            "plane across levels",
            &plane,
            Mapping::Uv,
            1,
            &mipped,
            false,
        ),
        (
            "sphere, sRGB texture",
            &sphere,
            Mapping::Uv,
            1,
            &srgb,
            false,
        ),
        (
            "sphere, float texture",
            &sphere,
            Mapping::Uv,
            0,
            &random,
            true,
        ),
        ("cube, the ties", &cube, Mapping::Uv, 0, &ties, true),
        (
            "sphere unlit, partial tiles",
            &sphere,
            Mapping::Uv,
            0,
            &plain,
            false,
        ),
    ] {
        // The plane (z = 0) seen obliquely from in front, so the levels vary across it.
        let mut scene = scene;
        if what.ends_with("partial tiles") {
            scene = Scene::new(101, 75);
        }
        if std::ptr::eq(mesh, &plane) {
            scene.eye = [0.0, -2.5, 1.2];
        }
        let tris = setup(mesh, &scene).unwrap();
        let mut p = params_for(&scene, mapping, Interpolation::Perspective);
        p.light = light;
        p.background = [0.25, 0.5019608, 1.5, f32::NAN];
        if nearest {
            p.sampler.filter = FILTER_NEAREST;
        }
        let all = render(gpu, &tris, &p, gtex).unwrap();
        let covered = all.ids.iter().filter(|&&id| id != 0).count();
        assert!(covered > 100, "{what}: {covered} pixels covered");
        for route in [Route::Auto, Route::TwoPass] {
            let c = prepare_routed(gpu, &tris, &p, gtex, Outputs::Rgba8, route).unwrap();
            // These frames' bins are light: the binned route wherever it can run.
            let int64 = gpu.info().int64_variant().int64;
            assert_eq!(
                c.binned(),
                route == Route::Auto && int64,
                "{what}: {route:?}"
            );
            let (a, b) = c.run(gpu, gtex).unwrap();
            let keys = c.read(gpu, a, b).unwrap();
            assert!(keys.color.is_empty() && keys.vis.is_empty());
            let differ = rgba8_mismatches(&c.read_rgba8(gpu).unwrap(), &all.color);
            assert_eq!(
                differ,
                0,
                "{what}, {route:?}: {differ} of {} pixels differ",
                all.color.len()
            );
            // Again in one submission (the two-pass frame from the keys the first run's
            // resolve cleared): the same.
            c.run_frame(gpu, gtex).unwrap();
            let differ = rgba8_mismatches(&c.read_rgba8(gpu).unwrap(), &all.color);
            assert_eq!(
                differ, 0,
                "{what}, {route:?}, the second frame: {differ} pixels differ"
            );
        }
        // Where the frame is on the ties, an f32 product's rounding would differ: the check
        // above can fail.
        if what == "cube, the ties" {
            near_ties = all
                .color
                .iter()
                .flatten()
                .filter(|&&v| {
                    let naive = (v.clamp(0.0, 1.0) * 255.0 + 0.5).floor() as u32;
                    naive != texmap::texture::unorm8_code(v) as u32
                })
                .count();
        }
    }
    assert!(
        near_ties > 0,
        "no tie in the frame the f32 product rounds wrongly"
    );
    // The wireframe's pass writes float colours, and a float frame has no packed words.
    let tris = setup(&sphere, &scene).unwrap();
    let mut p = params_for(&scene, Mapping::Uv, Interpolation::Perspective);
    p.wire = 1;
    assert!(matches!(
        prepare_with(gpu, &tris, &p, &plain, Outputs::Rgba8),
        Err(OpError::Invalid { .. })
    ));
    p.wire = 0;
    let c = prepare_with(gpu, &tris, &p, &plain, Outputs::Color).unwrap();
    assert!(matches!(c.read_rgba8(gpu), Err(OpError::Invalid { .. })));
    common::assert_no_validation_errors(gpu);
}
