//! Scene files through `texmap render`: Debian's `assimp-testmodels` (installed by
//! `tools/setup.sh`, read in place under /usr/share/assimp/models, not copied) and small OBJ
//! scenes written here. Valid files render with every backend compared (ids bit for bit,
//! colours within the sampler's bounds); broken files fail with the file and the problem named,
//! exit 1 or 2, no panic. Frames are small (CI time).

mod common;

use std::path::{Path, PathBuf};
use std::process::Output;

use common::{output_text, texmap};

const MODELS: &str = "/usr/share/assimp/models/glTF2";

fn model(rel: &str) -> String {
    let p = Path::new(MODELS).join(rel);
    assert!(
        p.is_file(),
        "{}: missing: run `bash tools/setup.sh` (it installs assimp-testmodels)",
        p.display()
    );
    p.display().to_string()
}

fn temp(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("texmap-scene-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Renders `file` with every backend compared; returns the output text.
fn render_compare(file: &str, extra: &[&str]) -> String {
    let out = temp("out").join(format!(
        "{}.png",
        Path::new(file).file_stem().unwrap().to_string_lossy()
    ));
    let mut args = vec![
        "render",
        file,
        "--size",
        "24x24",
        "--compare",
        "-o",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let o = texmap(&args);
    let text = output_text(&o);
    assert_eq!(o.status.code(), Some(0), "{file}: {text}");
    assert!(text.contains("gpu vs cpu"), "{file}: no comparison: {text}");
    assert!(!text.contains("panicked"), "{file}: {text}");
    assert!(out.is_file(), "{file}: no image");
    text
}

fn assert_clean_failure(o: &Output, file: &str, needle: &str) {
    let text = output_text(o);
    assert!(
        matches!(o.status.code(), Some(1 | 2)),
        "{file}: exit {:?}: {text}",
        o.status.code()
    );
    assert!(
        text.contains(file),
        "{file}: the error does not name the file: {text}"
    );
    assert!(
        text.contains(needle),
        "{file}: expected {needle:?} in: {text}"
    );
    assert!(!text.contains("panicked"), "{file}: panic: {text}");
}

#[test]
fn khronos_samples_render() {
    for f in [
        "BoxTextured-glTF/BoxTextured.gltf",
        "BoxTextured-glTF-Binary/BoxTextured.glb",
        "BoxTextured-glTF-Embedded/BoxTextured.gltf",
        "BoxTexcoords-glTF/boxTexcoords.gltf",
    ] {
        let t = render_compare(&model(f), &[]);
        assert!(t.contains("automatic framing"), "{f}: {t}");
    }
}

#[test]
fn cylinder_engine_renders_every_material() {
    let f = model("2CylinderEngine-glTF-Binary/2CylinderEngine.glb");
    let t = render_compare(&f, &["--backend", "gpu,cpu"]);
    assert!(t.contains("materials ("), "{t}");
}

#[test]
fn cameras_from_the_file() {
    let f = model("cameras/Cameras.gltf");
    let t = render_compare(&f, &[]);
    assert!(t.contains("camera \"camera 0\""), "{t}");
    let t = render_compare(&f, &["--camera", "1"]);
    assert!(t.contains("camera \"camera 1\""), "{t}");
    let o = texmap(&["render", &f, "--camera", "2", "-o", "/tmp/x.png"]);
    assert_clean_failure(&o, &f, "has 2 cameras");
}

/// The asset generator's primitive modes: strips, fans and lists render, with and without
/// indices; points and lines are refused by name, and a file holding nothing else says so.
#[test]
fn primitive_modes() {
    for n in 0..=12 {
        let f = model(&format!(
            "glTF-Asset-Generator/Mesh_PrimitiveMode/Mesh_PrimitiveMode_{n:02}.gltf"
        ));
        match n {
            4 | 5 | 6 | 11 | 12 => {
                render_compare(&f, &["--backend", "gpu,cpu"]);
            }
            _ => {
                let o = texmap(&["render", &f, "--size", "8x8", "-o", "/tmp/x.png"]);
                assert_clean_failure(&o, &f, "every primitive");
                let mode = match n {
                    0 | 7 => "POINTS",
                    1 | 8 => "LINES",
                    2 | 9 => "LINE_LOOP",
                    _ => "LINE_STRIP",
                };
                assert!(output_text(&o).contains(mode), "{f}: {}", output_text(&o));
            }
        }
    }
}

#[test]
fn broken_files_are_refused() {
    for (f, needle) in [
        ("IndexOutOfRange/IndexOutOfRange.gltf", "out of range"),
        (
            "MissingBin/BoxTextured.gltf",
            "cannot read a file it refers to",
        ),
        (
            "BoxWithInfinites-glTF-Binary/BoxWithInfinites.glb",
            "POSITION",
        ),
        ("TestNoRootNode/NoScene.gltf", "scene: Index out of bounds"),
        (
            "TestNoRootNode/SceneWithoutNodes.gltf",
            "missing field `nodes`",
        ),
        ("SchemaFailures/sceneWrongType.gltf", "\"hello\""),
        ("IncorrectVertexArrays/Cube.gltf", "invalid glTF"),
        ("RecursiveNodes/RecursiveNodes.gltf", "cycle"),
    ] {
        let f = model(f);
        let o = texmap(&["render", &f, "--size", "8x8", "-o", "/tmp/x.png"]);
        assert_clean_failure(&o, &f, needle);
    }
    // An attribute naming an accessor the file lacks: the gltf crate's validator panics on it
    // (gltf-json 1.4), which must end as an error naming the file, not a crash.
    let d = temp("dangling");
    let f = d.join("dangling.gltf");
    std::fs::write(
        &f,
        r#"{"asset":{"version":"2.0"},"meshes":[{"primitives":[{"attributes":{"POSITION":7}}]}]}"#,
    )
    .unwrap();
    let f = f.to_str().unwrap();
    let o = texmap(&["render", f, "--size", "8x8", "-o", "/tmp/x.png"]);
    assert_clean_failure(&o, f, "not valid glTF");
    // The scene file itself missing is said so, not as a file it refers to.
    let missing = d.join("missing.glb");
    let missing = missing.to_str().unwrap();
    let o = texmap(&["render", missing, "--size", "8x8", "-o", "/tmp/x.png"]);
    assert_clean_failure(&o, missing, "cannot read it: No such file");
    assert!(
        !output_text(&o).contains("refers to"),
        "{}",
        output_text(&o)
    );
}

/// Writes a 4x4 PNG of one colour.
fn png(path: &Path, rgba: [u8; 4]) {
    image::RgbaImage::from_pixel(4, 4, image::Rgba(rgba))
        .save(path)
        .unwrap();
}

/// Two `usemtl` groups side by side, each with its own texture (one clamped, one repeated):
/// every pixel of a group shows its own texture's colour only, on every backend, and `Kd`
/// tints its group.
#[test]
fn multi_material_obj() {
    let d = temp("mtl");
    std::fs::create_dir_all(d.join("tex")).unwrap();
    png(&d.join("tex/red.png"), [255, 0, 0, 255]);
    png(&d.join("tex/green.png"), [0, 255, 0, 255]);
    std::fs::write(
        d.join("two.mtl"),
        "newmtl left side\nKd 1 1 1\nmap_Kd -clamp on tex/red.png\n\n\
         newmtl right\nKd 0.5 0.5 0.5\nmap_Kd tex/green.png\n",
    )
    .unwrap();
    // Two quads in z = 0 facing +z, uv beyond [0, 1] so the wraps matter.
    std::fs::write(
        d.join("two.obj"),
        "mtllib two.mtl\n\
         v -1 -0.5 0\nv 0 -0.5 0\nv 0 0.5 0\nv -1 0.5 0\n\
         v 0 -0.5 0\nv 1 -0.5 0\nv 1 0.5 0\nv 0 0.5 0\n\
         vt -1 -1\nvt 2 -1\nvt 2 2\nvt -1 2\n\
         usemtl left side\nf 1/1 2/2 3/3 4/4\n\
         usemtl right\nf 5/1 6/2 7/3 8/4\n",
    )
    .unwrap();
    let obj = d.join("two.obj");
    let obj = obj.to_str().unwrap();
    let t = render_compare(obj, &["--eye", "0,0,3", "--target", "0,0,0"]);
    assert!(t.contains("material 1 (left side)"), "{t}");
    assert!(t.contains("material 2 (right)"), "{t}");
    for backend in ["gpu", "cpu", "driver"] {
        let ids = d.join(format!("ids-{backend}.raw"));
        let col = d.join(format!("col-{backend}.raw"));
        for (what, out) in [("id", &ids), ("color", &col)] {
            let o = texmap(&[
                "render",
                obj,
                "--size",
                "24x24",
                "--eye",
                "0,0,3",
                "--target",
                "0,0,0",
                "--backend",
                backend,
                "--output",
                what,
                "-o",
                out.to_str().unwrap(),
            ]);
            assert_eq!(o.status.code(), Some(0), "{}", output_text(&o));
        }
        let ids = words(&ids, u32::from_le_bytes);
        let col = words(&col, f32::from_le_bytes);
        let (mut left, mut right) = (0, 0);
        for (i, &id) in ids.iter().enumerate() {
            let c = &col[i * 4..i * 4 + 4];
            match id {
                0 => continue,
                // Triangles 1, 2: the left quad (red, Kd 1); 3, 4: the right (green, Kd 0.5).
                1 | 2 => {
                    left += 1;
                    near(c, [1.0, 0.0, 0.0, 1.0], backend, i);
                }
                _ => {
                    right += 1;
                    near(c, [0.0, 0.5, 0.0, 1.0], backend, i);
                }
            }
        }
        assert!(
            left > 20 && right > 20,
            "{backend}: {left} left, {right} right"
        );
    }
}

/// Within a few f32 ulps: a constant texture's filter weights sum to 1 only so closely.
fn near(c: &[f32], want: [f32; 4], backend: &str, i: usize) {
    assert!(
        c.iter().zip(want).all(|(a, b)| (a - b).abs() < 1e-5),
        "{backend}: pixel {i}: {c:?}, expected {want:?} (another material's texel?)"
    );
}

/// An OBJ whose MTL library is missing renders white with a warning; a texture that cannot
/// be read names the MTL file and the image.
#[test]
fn obj_material_errors() {
    let d = temp("mtl-bad");
    std::fs::write(
        d.join("a.obj"),
        "mtllib nowhere.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl x\nf 1 2 3\n",
    )
    .unwrap();
    let a = d.join("a.obj");
    let o = texmap(&[
        "render",
        a.to_str().unwrap(),
        "--size",
        "8x8",
        "--backend",
        "cpu",
        "-o",
        d.join("a.png").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", output_text(&o));
    std::fs::write(d.join("b.mtl"), "newmtl x\nmap_Kd missing.png\n").unwrap();
    std::fs::write(
        d.join("b.obj"),
        "mtllib b.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl x\nf 1 2 3\n",
    )
    .unwrap();
    let o = texmap(&[
        "render",
        d.join("b.obj").to_str().unwrap(),
        "--size",
        "8x8",
        "--backend",
        "cpu",
        "-o",
        d.join("b.png").to_str().unwrap(),
    ]);
    assert_clean_failure(&o, "b.mtl", "missing.png");
}

/// Writes the two-quad glTF's buffer and images into `d`; returns its JSON.
fn quads_gltf(d: &Path) -> String {
    png(&d.join("red.png"), [255, 0, 0, 255]);
    png(&d.join("blue.png"), [0, 0, 255, 255]);
    let pos: [[f32; 3]; 8] = [
        [-1.0, -0.5, 0.0],
        [0.0, -0.5, 0.0],
        [0.0, 0.5, 0.0],
        [-1.0, 0.5, 0.0],
        [0.0, -0.5, 0.0],
        [1.0, -0.5, 0.0],
        [1.0, 0.5, 0.0],
        [0.0, 0.5, 0.0],
    ];
    let uv: [[f32; 2]; 8] = [
        [-1.0, 2.0],
        [2.0, 2.0],
        [2.0, -1.0],
        [-1.0, -1.0],
        [-1.0, 2.0],
        [2.0, 2.0],
        [2.0, -1.0],
        [-1.0, -1.0],
    ];
    let idx: [u16; 12] = [0, 1, 2, 0, 2, 3, 4, 5, 6, 4, 6, 7];
    let mut bin = Vec::new();
    pos.iter()
        .flatten()
        .for_each(|x| bin.extend(x.to_le_bytes()));
    uv.iter()
        .flatten()
        .for_each(|x| bin.extend(x.to_le_bytes()));
    idx.iter().for_each(|x| bin.extend(x.to_le_bytes()));
    std::fs::write(d.join("quads.bin"), &bin).unwrap();
    format!(
        r#"{{"asset": {{"version": "2.0"}}, "scene": 0, "scenes": [{{"nodes": [0]}}],
        "nodes": [{{"mesh": 0}}],
        "meshes": [{{"primitives": [
            {{"attributes": {{"POSITION": 0, "TEXCOORD_0": 1}}, "indices": 2, "material": 0}},
            {{"attributes": {{"POSITION": 0, "TEXCOORD_0": 1}}, "indices": 3, "material": 1}}]}}],
        "materials": [
            {{"name": "red", "pbrMetallicRoughness": {{"baseColorTexture": {{"index": 0}}}}}},
            {{"name": "blue", "pbrMetallicRoughness": {{"baseColorTexture": {{"index": 1}},
              "baseColorFactor": [1, 1, 0.5, 1]}}}}],
        "textures": [{{"source": 0, "sampler": 0}}, {{"source": 1, "sampler": 1}}],
        "images": [{{"uri": "red.png"}}, {{"uri": "blue.png"}}],
        "samplers": [{{"magFilter": 9728, "minFilter": 9728, "wrapS": 33071, "wrapT": 33071}},
                     {{"magFilter": 9729, "minFilter": 9729, "wrapS": 33648, "wrapT": 33648}}],
        "buffers": [{{"uri": "quads.bin", "byteLength": {len}}}],
        "bufferViews": [{{"buffer": 0, "byteOffset": 0, "byteLength": 96}},
                        {{"buffer": 0, "byteOffset": 96, "byteLength": 64}},
                        {{"buffer": 0, "byteOffset": 160, "byteLength": 24}}],
        "accessors": [
            {{"bufferView": 0, "componentType": 5126, "count": 8, "type": "VEC3",
              "min": [-1, -0.5, 0], "max": [1, 0.5, 0]}},
            {{"bufferView": 1, "componentType": 5126, "count": 8, "type": "VEC2"}},
            {{"bufferView": 2, "byteOffset": 0, "componentType": 5123, "count": 6, "type": "SCALAR"}},
            {{"bufferView": 2, "byteOffset": 12, "componentType": 5123, "count": 6, "type": "SCALAR"}}]
        }}"#,
        len = bin.len()
    )
}

/// A glTF of two quads side by side with external buffer and images: each material with its
/// own texture and sampler (nearest clamp-to-edge beside linear mirrored-repeat, uv beyond
/// [0, 1]) and base colour; every pixel shows its own material's texture only, on every
/// backend.
#[test]
fn gltf_two_materials_external_files() {
    let d = temp("gltf2");
    let json = quads_gltf(&d);
    let file = d.join("quads.gltf");
    std::fs::write(&file, json).unwrap();
    let file = file.to_str().unwrap();
    let view = ["--eye", "0,0,3", "--target", "0,0,0", "--light", "none"];
    let t = render_compare(file, &view);
    assert!(
        t.contains("material 0 (red)") && t.contains("material 1 (blue)"),
        "{t}"
    );
    for backend in ["gpu", "cpu", "driver"] {
        let (ids, col) = (d.join("ids.raw"), d.join("col.raw"));
        for (what, out) in [("id", &ids), ("color", &col)] {
            let mut args = vec!["render", file, "--size", "24x24", "--backend", backend];
            args.extend_from_slice(&view);
            args.extend_from_slice(&["--output", what, "-o", out.to_str().unwrap()]);
            let o = texmap(&args);
            assert_eq!(o.status.code(), Some(0), "{}", output_text(&o));
        }
        let ids = words(&ids, u32::from_le_bytes);
        let col = words(&col, f32::from_le_bytes);
        let (mut red, mut blue) = (0, 0);
        for (i, &id) in ids.iter().enumerate() {
            let c = &col[i * 4..i * 4 + 4];
            match id {
                0 => {}
                1 | 2 => {
                    red += 1;
                    near(c, [1.0, 0.0, 0.0, 1.0], backend, i);
                }
                _ => {
                    blue += 1;
                    near(c, [0.0, 0.0, 0.5, 1.0], backend, i);
                }
            }
        }
        assert!(red > 20 && blue > 20, "{backend}: {red} red, {blue} blue");
    }
}

/// A raw file's little-endian 4-byte words.
fn words<T>(path: &Path, f: impl Fn([u8; 4]) -> T) -> Vec<T> {
    std::fs::read(path)
        .unwrap()
        .chunks_exact(4)
        .map(|b| f(b.try_into().unwrap()))
        .collect()
}

/// Accessors that reach beyond their views or buffers are refused by attribute and accessor
/// (the reader's "nothing" is not an absent attribute), as is a buffer shorter than declared.
#[test]
fn gltf_accessors_beyond_their_data() {
    let d = temp("gltf-bad");
    let json = quads_gltf(&d);
    for (tag, from, to, needle) in [
        (
            "count",
            r#""count": 8, "type": "VEC3""#,
            r#""count": 800, "type": "VEC3""#,
            "POSITION: accessor 0 (800 elements)",
        ),
        (
            "view",
            r#""byteLength": 96}"#,
            r#""byteLength": 960}"#,
            "POSITION: accessor 0",
        ),
        (
            "indices",
            r#""byteOffset": 12, "componentType": 5123, "count": 6"#,
            r#""byteOffset": 12, "componentType": 5123, "count": 60"#,
            "indices: accessor 3",
        ),
        (
            "buffer",
            r#""byteLength": 184"#,
            r#""byteLength": 1840"#,
            "expected 1840 bytes",
        ),
    ] {
        assert!(json.contains(from), "{tag}");
        let f = d.join(format!("{tag}.gltf"));
        std::fs::write(&f, json.replace(from, to)).unwrap();
        let f = f.to_str().unwrap();
        let o = texmap(&[
            "render",
            f,
            "--size",
            "8x8",
            "--backend",
            "cpu",
            "-o",
            "/tmp/x.png",
        ]);
        assert_clean_failure(&o, f, needle);
    }
}

/// A scene is sized before it is read: over the budget it is refused with the numbers.
#[test]
fn scene_load_within_the_budget() {
    let f = model("BoxTextured-glTF/BoxTextured.gltf");
    let o = texmap(&["--memory-limit", "1000", "render", &f, "-o", "/tmp/x.png"]);
    assert_clean_failure(&o, &f, "more than the host memory budget");
}

/// assimp's OBJ files with MTL libraries (spaces in material names, `mtllib` after `g`, empty
/// materials, concave polygons, textures in JPEG) render with their materials, every backend
/// compared.
#[test]
fn assimp_obj_with_materials() {
    for f in [
        "box_mat_with_spaces",
        "concave_polygon",
        "cube_mtllib_after_g",
        "cube_usemtl",
        "empty_mat",
        "regr01",
        "regr_3429812",
        "space_in_material_name",
        "spider",
    ] {
        let p = Path::new(MODELS).join(format!("../OBJ/{f}.obj"));
        assert!(
            p.is_file(),
            "{}: missing: run `bash tools/setup.sh`",
            p.display()
        );
        let t = render_compare(p.to_str().unwrap(), &[]);
        assert!(t.contains("automatic framing"), "{f}: {t}");
    }
}

/// `render --golden` on scene files: a glTF model and a multi-material OBJ each write their
/// golden, the same render passes against it exactly (ids bit for bit and the same backend:
/// the same bytes), and another view of the model fails with the mask and heatmap written.
#[test]
fn golden_images_of_scene_files() {
    let d = temp("golden");
    let spider = Path::new(MODELS).join("../OBJ/spider.obj");
    for (tag, file) in [
        ("box", model("BoxTextured-glTF-Binary/BoxTextured.glb")),
        ("spider", spider.display().to_string()),
    ] {
        let out = d.join(format!("{tag}.png"));
        let golden = d.join(format!("goldens/{tag}.png"));
        let render = |extra: &[&str]| {
            let mut a = vec![
                "render",
                file.as_str(),
                "--size",
                "32x32",
                "-o",
                out.to_str().unwrap(),
                "--golden",
                golden.to_str().unwrap(),
            ];
            a.extend_from_slice(extra);
            texmap(&a)
        };
        let r = render(&["--update-golden"]);
        assert_eq!(r.status.code(), Some(0), "{tag}: {}", output_text(&r));
        assert!(golden.is_file(), "{tag}: the golden is written");
        let r = render(&[]);
        let text = output_text(&r);
        assert_eq!(r.status.code(), Some(0), "{tag}: {text}");
        assert!(
            text.contains("vs golden") && text.contains("PASS"),
            "{tag}: {text}"
        );
        let r = render(&["--eye", "0,0,-6", "--target", "0,0,0", "--up", "0,1,0"]);
        let text = output_text(&r);
        assert_eq!(r.status.code(), Some(1), "{tag}: another view: {text}");
        assert!(text.contains("FAIL"), "{tag}: {text}");
        let stem = d.join(tag);
        for suffix in ["-mask.png", "-heatmap.png"] {
            let p = format!("{}{suffix}", stem.display());
            assert!(Path::new(&p).is_file(), "{tag}: {p}");
        }
    }
    std::fs::remove_dir_all(&d).ok();
}
