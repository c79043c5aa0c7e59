//! glTF `COLOR_0` (the resolve pass's `VERTEX_COLOR` variant, `reference::vertex_color`):
//! synthetic glTF files written here (`data:` URI buffers) with red, green and blue corners, as
//! float and as normalized unsigned byte, with and without a texture and a `baseColorFactor`,
//! rendered on the GPU and the CPU (ids bit for bit, colours within the derived bound); a
//! white `COLOR_0` changes nothing bit for bit; the bound shown able to fail; malformed
//! `COLOR_0` refused by name.

mod common;

use std::path::{Path, PathBuf};

use common::{output_text, texmap};

fn temp(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("texmap-vcolor-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn base64(data: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::new();
    for c in data.chunks(3) {
        let b = [c[0], *c.get(1).unwrap_or(&0), *c.get(2).unwrap_or(&0)];
        let n = (b[0] as u32) << 16 | (b[1] as u32) << 8 | b[2] as u32;
        for k in 0..4 {
            if k <= c.len() {
                s.push(A[(n >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                s.push('=');
            }
        }
    }
    s
}

/// How the file's `COLOR_0` is stored.
#[derive(Clone, Copy, PartialEq)]
enum Colour {
    None,
    /// VEC3 of FLOAT.
    Float3([[f32; 3]; 4]),
    /// VEC4 of normalized UNSIGNED_BYTE.
    Ubyte4([[u8; 4]; 4]),
}

const RGB: [[f32; 3]; 4] = [
    [1.0, 0.0, 0.0],
    [0.0, 1.0, 0.0],
    [0.0, 0.0, 1.0],
    [1.0, 1.0, 1.0],
];
const RGB8: [[u8; 4]; 4] = [
    [255, 0, 0, 255],
    [0, 255, 0, 200],
    [0, 0, 255, 255],
    [255, 255, 255, 255],
];

/// A quad tilted towards the camera (perspective-correct interpolation matters), with uv,
/// `colour`, and a material with `texture` (a 4x4 checker PNG beside the file) and `factor`.
/// `tweak` edits the JSON (malformed files).
fn quad(d: &Path, name: &str, colour: Colour, texture: bool, factor: Option<[f32; 4]>) -> String {
    let pos: [[f32; 3]; 4] = [
        [-1.0, -1.0, -0.8],
        [1.0, -1.0, -0.8],
        [1.0, 1.0, 0.8],
        [-1.0, 1.0, 0.8],
    ];
    let uv: [[f32; 2]; 4] = [[0.0, 1.0], [1.0, 1.0], [1.0, 0.0], [0.0, 0.0]];
    let idx: [u16; 6] = [0, 1, 2, 0, 2, 3];
    let mut bin = Vec::new();
    pos.iter()
        .flatten()
        .for_each(|x| bin.extend(x.to_le_bytes()));
    uv.iter()
        .flatten()
        .for_each(|x| bin.extend(x.to_le_bytes()));
    idx.iter().for_each(|x| bin.extend(x.to_le_bytes()));
    let colour_at = bin.len();
    let (ctype, cnorm, cdim) = match colour {
        Colour::None => (0, false, ""),
        Colour::Float3(c) => {
            c.iter().flatten().for_each(|x| bin.extend(x.to_le_bytes()));
            (5126, false, "VEC3")
        }
        Colour::Ubyte4(c) => {
            c.iter().flatten().for_each(|&x| bin.push(x));
            (5121, true, "VEC4")
        }
    };
    let (attr, accessor, view) = if colour == Colour::None {
        (String::new(), String::new(), String::new())
    } else {
        (
            r#", "COLOR_0": 3"#.to_string(),
            format!(
                r#", {{"bufferView": 3, "componentType": {ctype}, "normalized": {cnorm}, "count": 4, "type": "{cdim}"}}"#
            ),
            format!(
                r#", {{"buffer": 0, "byteOffset": {colour_at}, "byteLength": {}}}"#,
                bin.len() - colour_at
            ),
        )
    };
    let mut pbr = Vec::new();
    if texture {
        let mut img = image::RgbaImage::new(4, 4);
        for (x, y, p) in img.enumerate_pixels_mut() {
            *p = if (x + y) % 2 == 0 {
                image::Rgba([230, 200, 40, 255])
            } else {
                image::Rgba([60, 90, 250, 255])
            };
        }
        img.save(d.join("checker.png")).unwrap();
        pbr.push(r#""baseColorTexture": {"index": 0}"#.to_string());
    }
    if let Some(f) = factor {
        pbr.push(format!(r#""baseColorFactor": {f:?}"#));
    }
    let textures = if texture {
        r#", "textures": [{"source": 0, "sampler": 0}], "images": [{"uri": "checker.png"}],
        "samplers": [{"magFilter": 9729, "minFilter": 9729}]"#
    } else {
        ""
    };
    let json = format!(
        r#"{{"asset": {{"version": "2.0"}}, "scene": 0, "scenes": [{{"nodes": [0]}}],
        "nodes": [{{"mesh": 0}}],
        "meshes": [{{"primitives": [
            {{"attributes": {{"POSITION": 0, "TEXCOORD_0": 1{attr}}}, "indices": 2, "material": 0}}]}}],
        "materials": [{{"name": "m", "pbrMetallicRoughness": {{{pbr}}}}}]{textures},
        "buffers": [{{"uri": "data:application/octet-stream;base64,{b64}", "byteLength": {len}}}],
        "bufferViews": [{{"buffer": 0, "byteOffset": 0, "byteLength": 48}},
                        {{"buffer": 0, "byteOffset": 48, "byteLength": 32}},
                        {{"buffer": 0, "byteOffset": 80, "byteLength": 12}}{view}],
        "accessors": [
            {{"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3",
              "min": [-1, -1, -0.8], "max": [1, 1, 0.8]}},
            {{"bufferView": 1, "componentType": 5126, "count": 4, "type": "VEC2"}},
            {{"bufferView": 2, "componentType": 5123, "count": 6, "type": "SCALAR"}}{accessor}]
        }}"#,
        pbr = pbr.join(", "),
        b64 = base64(&bin),
        len = bin.len()
    );
    let f = d.join(format!("{name}.gltf"));
    std::fs::write(&f, json).unwrap();
    f.display().to_string()
}

const VIEW: [&str; 6] = [
    "--eye",
    "0.3,-2.5,2",
    "--target",
    "0,0,0",
    "--size",
    "40x32",
];

fn run(args: &[&str]) -> String {
    let o = texmap(args);
    let t = output_text(&o);
    assert_eq!(o.status.code(), Some(0), "{args:?}: {t}");
    assert!(!t.contains("panicked"), "{t}");
    t
}

/// Every combination renders with the GPU and the CPU compared (ids, keys and depth bit for
/// bit, colours within the vertex colour's bound), the driver oracle skipped by name; and the
/// colours really differ from the file without COLOR_0.
#[test]
fn colour_0_renders_within_bounds() {
    let d = temp("bounds");
    for (tag, colour) in [
        ("float", Colour::Float3(RGB)),
        ("ubyte", Colour::Ubyte4(RGB8)),
    ] {
        for texture in [false, true] {
            for factor in [None, Some([0.5, 1.0, 0.25, 1.0])] {
                let name = format!("{tag}-{texture}-{}", factor.is_some());
                let f = quad(&d, &name, colour, texture, factor);
                let out = d.join(format!("{name}.png"));
                let mut args = vec!["render", &f, "--compare", "-o", out.to_str().unwrap()];
                args.extend_from_slice(&VIEW);
                let t = run(&args);
                assert!(t.contains("gpu vs cpu: colour"), "{name}: {t}");
                assert!(
                    t.contains("driver: skipped") && t.contains("COLOR_0"),
                    "{name}: {t}"
                );
                assert!(!t.contains("FAIL"), "{name}: {t}");
            }
        }
    }
}

fn raw(f: &str, backend: &str, what: &str, out: &Path) -> Vec<u8> {
    let mut args = vec![
        "render",
        f,
        "--backend",
        backend,
        "--output",
        what,
        "-o",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(&VIEW);
    run(&args);
    std::fs::read(out).unwrap()
}

/// A white COLOR_0 (float 1.0 and ubyte 255) gives the frame of the file without it, bit for
/// bit, on the GPU and on the CPU, textured and lit; red/green/blue corners do not.
#[test]
fn white_colour_0_is_the_identity() {
    let d = temp("white");
    let plain = quad(&d, "plain", Colour::None, true, Some([0.5, 1.0, 0.25, 1.0]));
    let white_f = quad(
        &d,
        "white-f",
        Colour::Float3([[1.0; 3]; 4]),
        true,
        Some([0.5, 1.0, 0.25, 1.0]),
    );
    let white_b = quad(
        &d,
        "white-b",
        Colour::Ubyte4([[255; 4]; 4]),
        true,
        Some([0.5, 1.0, 0.25, 1.0]),
    );
    let rgb = quad(
        &d,
        "rgb",
        Colour::Float3(RGB),
        true,
        Some([0.5, 1.0, 0.25, 1.0]),
    );
    let o = d.join("o.raw");
    for backend in ["gpu", "cpu"] {
        for what in ["color", "id"] {
            let want = raw(&plain, backend, what, &o);
            assert_eq!(raw(&white_f, backend, what, &o), want, "{backend} {what}");
            assert_eq!(raw(&white_b, backend, what, &o), want, "{backend} {what}");
            let got = raw(&rgb, backend, what, &o);
            if what == "color" {
                assert_ne!(got, want, "{backend}: the colours change the frame");
            } else {
                assert_eq!(got, want, "{backend}: ids do not depend on colours");
            }
        }
    }
}

/// Malformed COLOR_0: a type glTF does not allow (VEC2, non-normalized bytes, shorts as
/// signed), a count that differs from POSITION's, data beyond the buffer: refused, naming
/// the attribute, exit 1, no panic.
#[test]
fn malformed_colour_0_is_refused_by_name() {
    let d = temp("bad");
    let good = quad(&d, "good", Colour::Ubyte4(RGB8), false, None);
    let json = std::fs::read_to_string(&good).unwrap();
    let from = r#""componentType": 5121, "normalized": true, "count": 4, "type": "VEC4""#;
    assert!(json.contains(from));
    for (tag, to, needle) in [
        (
            "vec2",
            r#""componentType": 5121, "normalized": true, "count": 4, "type": "VEC2""#,
            "COLOR_0: accessor 3 is Vec2",
        ),
        (
            "unnormalized",
            r#""componentType": 5121, "normalized": false, "count": 4, "type": "VEC4""#,
            "glTF allows VEC3 or VEC4",
        ),
        (
            "short",
            r#""componentType": 5122, "normalized": true, "count": 2, "type": "VEC4""#,
            "COLOR_0",
        ),
        (
            "count",
            r#""componentType": 5121, "normalized": true, "count": 3, "type": "VEC4""#,
            "COLOR_0 has 3 elements, POSITION 4",
        ),
        (
            "beyond",
            r#""componentType": 5121, "normalized": true, "count": 40, "type": "VEC4""#,
            "COLOR_0",
        ),
    ] {
        let f = d.join(format!("{tag}.gltf"));
        std::fs::write(&f, json.replace(from, to)).unwrap();
        let f = f.to_str().unwrap();
        let o = texmap(&[
            "render",
            f,
            "--backend",
            "cpu",
            "--size",
            "8x8",
            "-o",
            "/tmp/texmap-vcolor-x.png",
        ]);
        let t = output_text(&o);
        assert!(matches!(o.status.code(), Some(1 | 2)), "{tag}: {t}");
        assert!(t.contains(f) && t.contains(needle), "{tag}: {t}");
        assert!(!t.contains("panicked"), "{tag}: {t}");
    }
}

/// `--backend driver` on a file with COLOR_0 is refused by name (the oracle has no vertex
/// colours).
#[test]
fn the_driver_refuses_colour_0_by_name() {
    let d = temp("driver");
    let f = quad(&d, "q", Colour::Float3(RGB), false, None);
    let o = texmap(&[
        "render",
        &f,
        "--backend",
        "driver",
        "-o",
        "/tmp/texmap-vcolor-d.png",
    ]);
    let t = output_text(&o);
    assert_eq!(o.status.code(), Some(2), "{t}");
    assert!(t.contains("COLOR_0") && t.contains("driver oracle"), "{t}");
}

/// The colour check with vertex colours can fail: the reference frame itself (as f32) passes,
/// and the same frame with its colours off by 1e-4 relative (a few hundred ulps, beyond the
/// sampler's, the vertex colour's and the Lambert factor's bounds together) fails.
#[test]
fn the_colour_bound_can_fail() {
    use texmap::pair::raster::{check_frame_colors, params_for};
    use texmap::params::raster::{setup, Interpolation, Mapping, Scene};
    use texmap::reference::raster::{self as cpu, Shading};
    let mesh = texmap::mesh::Mesh::plane();
    let mut scene = Scene::new(32, 24);
    scene.eye = [0.4, -1.5, 2.0];
    let mut params = params_for(&scene, Mapping::Uv, Interpolation::Perspective);
    params.light = 1;
    let tris = setup(&mesh, &scene).unwrap();
    let per_vertex: Vec<[f32; 4]> = (0..mesh.positions.len())
        .map(|i| {
            let c = RGB[i % 4];
            [c[0], c[1], c[2], 1.0]
        })
        .collect();
    let colors =
        texmap::params::vertex_color::VertexColors::for_records(&mesh, &per_vertex, &tris, "plane")
            .unwrap();
    let vis = cpu::visibility(&tris, params.width, params.height);
    let shading = Shading::Texture(None);
    let c = texmap::reference::vertex_color::resolve(&tris, &vis, &params, shading, None, &colors)
        .unwrap();
    assert!(c.record.iter().filter(|&&r| r != u32::MAX).count() > 100);
    let fake = |scale: f64| texmap::gpu::ops::raster::RasterOutput {
        ids: c.ids.clone(),
        depth: c.depth.clone(),
        uv: c.uv.iter().map(|v| v.map(|x| x as f32)).collect(),
        normal: c
            .normal
            .iter()
            .map(|n| [n[0] as f32, n[1] as f32, n[2] as f32, 0.0])
            .collect(),
        color: c
            .color
            .iter()
            .zip(&c.record)
            .map(|(v, &r)| {
                let s = if r == u32::MAX { 1.0 } else { scale };
                v.map(|x| (x * s) as f32)
            })
            .collect(),
        grad: Vec::new(),
        vis: vis.clone(),
        raster_ms: 0.0,
        resolve_ms: 0.0,
    };
    let verdict = |scale: f64| {
        let mut r = texmap::cases::CaseResult::new();
        let g = fake(scale);
        check_frame_colors(&mut r, &tris, &params, shading, None, &colors, &g, &c, &vis).unwrap();
        let colour = r
            .checks
            .iter()
            .find(|k| k.comparison.to_string().contains("colour"))
            .expect("a colour check");
        colour.comparison.passed
    };
    assert!(verdict(1.0), "the reference as f32 is within its own bound");
    assert!(!verdict(1.0 + 1e-4), "colours 1e-4 off must fail");
}

/// glTF `doubleSided` (the scene renderer, not COLOR_0, but on the same synthetic quad): a
/// single-sided material (glTF's default) culls its back faces, so the quad seen from behind
/// leaves only the background, on the GPU and the CPU alike, while the same quad marked
/// `doubleSided` is drawn; from the front both give the same ids bit for bit. `--cull none`
/// is the default and lets the file decide.
#[test]
fn single_sided_materials_cull_their_back_faces() {
    let d = temp("sides");
    let single = quad(&d, "single", Colour::None, false, None);
    let double = d.join("double.gltf");
    let json = std::fs::read_to_string(&single).unwrap();
    let marked = json.replacen(r#""name": "m","#, r#""name": "m", "doubleSided": true,"#, 1);
    assert_ne!(json, marked);
    std::fs::write(&double, marked).unwrap();
    let double = double.display().to_string();
    let ids = |f: &str, eye: &str, backend: &str| -> Vec<u8> {
        let out = d.join("ids.png");
        let mut args = vec!["render", f, "--backend", backend, "--output", "id"];
        args.extend_from_slice(&["-o", out.to_str().unwrap(), "--eye", eye]);
        args.extend_from_slice(&VIEW[2..]);
        run(&args);
        image::open(&out).unwrap().to_rgba8().into_raw()
    };
    let (front, back) = ("0.3,-2.5,2", "0.3,2.5,-2");
    for backend in ["gpu", "cpu"] {
        assert_eq!(
            ids(&single, front, backend),
            ids(&double, front, backend),
            "{backend}: from the front"
        );
        let culled = ids(&single, back, backend);
        assert!(
            culled.chunks(4).all(|p| p == culled[..4].as_ref()),
            "{backend}: not culled"
        );
        let drawn = ids(&double, back, backend);
        assert!(
            drawn.chunks(4).any(|p| p != drawn[..4].as_ref()),
            "{backend}: not drawn"
        );
    }
    // Compared on both sides, from behind: the culled records agree bit for bit.
    let out = d.join("cmp.png");
    let mut args = vec!["render", &single, "--compare", "--eye", back];
    args.extend_from_slice(&["-o", out.to_str().unwrap()]);
    args.extend_from_slice(&VIEW[2..]);
    let t = run(&args);
    assert!(!t.contains("FAIL"), "{t}");
}
