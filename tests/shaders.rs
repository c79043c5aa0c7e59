//! The shader toolchain without a device: every embedded shader compiles and reflects, a broken
//! shader is reported with its file and line, and `--shader-dir` sources replace the embedded ones.

mod common;

use texmap::shader::{compile, ResourceKind, ShaderError, ShaderSet};

#[test]
fn every_embedded_shader_compiles_and_reflects() {
    let set = ShaderSet::Embedded;
    let names = set.compute_shaders().unwrap();
    assert!(names.contains(&"procedural".to_string()), "{names:?}");
    for name in names {
        let c = compile(&set, &name, &[]).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(
            c.reflection.workgroup_size.iter().all(|&s| s >= 1),
            "{name}"
        );
    }
}

#[test]
fn graphics_shaders_compile_with_their_stage() {
    let set = ShaderSet::Embedded;
    let names = set.graphics_shaders().unwrap();
    assert!(
        names.contains(&"raster_driver.vert".to_string())
            && names.contains(&"raster_driver.frag".to_string()),
        "{names:?}"
    );
    for name in names {
        let c = compile(&set, &name, &[]).unwrap_or_else(|e| panic!("{name}: {e}"));
        let want = if name.ends_with(".vert") {
            "vertex"
        } else {
            "fragment"
        };
        assert_eq!(c.reflection.stage, want, "{name}");
        assert_eq!(c.reflection.workgroup_size, [0, 0, 0], "{name}");
        // The oracle's stages read the same push constants (RasterParams); the application-style
        // anchor's vertex stage one clip matrix, its fragment stage none.
        let push = match name.as_str() {
            "raster_app.vert" => 64,
            "raster_app.frag" => 0,
            _ => 128,
        };
        assert_eq!(c.reflection.push_constant_size, push, "{name}");
    }
    let v = compile(&set, "raster_driver.vert", &[]).unwrap();
    assert!(
        v.reflection.bindings.iter().any(|b| b.binding == 0),
        "the vertex stage pulls the records from binding 0"
    );
}

#[test]
fn reflection_reads_the_interface() {
    let c = compile(&ShaderSet::Embedded, "procedural", &[]).unwrap();
    let r = &c.reflection;
    assert_eq!(r.workgroup_size, [16, 16, 1]);
    assert_eq!(
        r.push_constant_size as usize,
        std::mem::size_of::<texmap::params::procedural::ProceduralParams>()
    );
    assert_eq!(r.bindings.len(), 1);
    assert_eq!((r.bindings[0].set, r.bindings[0].binding), (0, 0));
    assert!(matches!(
        r.bindings[0].kind,
        ResourceKind::StorageBuffer {
            read_only: false,
            min_size: 4
        }
    ));
}

fn temp_dir(tag: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("texmap-test-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(d.join("common")).unwrap();
    d
}

#[test]
fn a_compile_error_names_file_and_line() {
    let dir = temp_dir("broken");
    std::fs::write(
        dir.join("broken.comp"),
        "#version 460\nlayout(local_size_x = 1) in;\nvoid main() {\n  undeclared_thing = 1;\n}\n",
    )
    .unwrap();
    let e = compile(&ShaderSet::Dir(dir.clone()), "broken", &[]).unwrap_err();
    assert!(matches!(e, ShaderError::Compile { .. }), "{e:?}");
    let text = e.to_string();
    // Named where it is on disk, not under the embedded shaders' path.
    let on_disk = format!("{}:4:", dir.join("broken.comp").display());
    assert!(text.starts_with(&on_disk), "{text}");
    assert!(text.contains("undeclared_thing"), "{text}");
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn includes_and_defines_come_from_the_shader_dir() {
    let dir = temp_dir("include");
    std::fs::write(
        dir.join("common/value.glsl"),
        "uint the_value() { return VALUE; }\n",
    )
    .unwrap();
    std::fs::write(
        dir.join("inc.comp"),
        "#version 460\n#extension GL_GOOGLE_include_directive : require\n#include \"common/value.glsl\"\n\
         layout(local_size_x = 8) in;\nlayout(set = 0, binding = 2) buffer B { uint v[]; } b;\n\
         void main() { b.v[gl_GlobalInvocationID.x] = the_value(); }\n",
    )
    .unwrap();
    let set = ShaderSet::Dir(dir.clone());
    let c = compile(&set, "inc", &[("VALUE".into(), "7u".into())]).unwrap();
    assert_eq!(c.reflection.workgroup_size, [8, 1, 1]);
    assert_eq!(c.reflection.bindings[0].binding, 2);
    // Without the define the include does not compile: the error points into the include.
    let e = compile(&set, "inc", &[]).unwrap_err().to_string();
    assert!(
        e.contains("common/value.glsl") || e.contains("VALUE"),
        "{e}"
    );
    // A missing include is named.
    std::fs::write(
        dir.join("missing.comp"),
        "#version 460\n#extension GL_GOOGLE_include_directive : require\n#include \"common/nope.glsl\"\nlayout(local_size_x = 1) in;\nvoid main() {}\n",
    )
    .unwrap();
    let e = compile(&set, "missing", &[]).unwrap_err().to_string();
    assert!(e.contains("nope.glsl"), "{e}");
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn an_unknown_shader_is_named() {
    let e = compile(&ShaderSet::Embedded, "no_such_shader", &[]).unwrap_err();
    assert!(e.to_string().contains("no_such_shader.comp"), "{e}");
}

/// A copy of the repository's `shaders/` in a temp dir, to break one file of.
fn copy_of_shaders(tag: &str) -> std::path::PathBuf {
    common::copy_of_shaders(&common::temp_dir(&format!("shaders-{tag}")))
}

/// `texmap shaders --shader-dir DIR`: (exit code, stderr).
fn shaders_cli(dir: &std::path::Path) -> (Option<i32>, String) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_texmap"))
        .args(["shaders", "--validation", "--shader-dir"])
        .arg(dir)
        .env_remove("TEXMAP_DISABLE_FEATURES")
        .output()
        .expect("texmap runs");
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn texmap_shaders_passes_an_intact_copy() {
    let dir = copy_of_shaders("intact");
    let (code, err) = shaders_cli(&dir);
    assert_eq!(code, Some(0), "{err}");
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn texmap_shaders_fails_on_an_empty_or_incomplete_shader_dir() {
    let empty = temp_dir("empty-cli");
    std::fs::remove_dir_all(empty.join("common")).ok();
    let (code, err) = shaders_cli(&empty);
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains("no compute shaders"), "{err}");

    let dir = copy_of_shaders("missing");
    std::fs::remove_file(dir.join("procedural.comp")).unwrap();
    let (code, err) = shaders_cli(&dir);
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains("procedural.comp") && err.contains("missing"),
        "{err}"
    );
    std::fs::remove_dir_all(dir).ok();
    std::fs::remove_dir_all(empty).ok();
}

#[test]
fn texmap_shaders_names_the_on_disk_file_of_a_compile_error() {
    let dir = copy_of_shaders("broken-cli");
    let path = dir.join("empty.comp");
    std::fs::write(
        &path,
        "#version 460\nlayout(local_size_x = 1) in;\nvoid main() { nope = 1; }\n",
    )
    .unwrap();
    let (code, err) = shaders_cli(&dir);
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains(&format!("{}:3:", path.display())), "{err}");
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn texmap_shaders_fails_on_a_shader_over_the_device_limits() {
    let dir = copy_of_shaders("limits-cli");
    // 64 KiB of shared memory: over lavapipe's 32 KiB (and the 48 KiB most GPUs have).
    std::fs::write(
        dir.join("empty.comp"),
        "#version 460\nlayout(local_size_x = 64) in;\nshared uint big[16384];\n\
         layout(set = 0, binding = 0) buffer Out { uint v[]; } o;\n\
         void main() { big[gl_LocalInvocationID.x] = 1u; barrier(); \
         o.v[gl_LocalInvocationID.x] = big[16383u - gl_LocalInvocationID.x]; }\n",
    )
    .unwrap();
    // 132 bytes of push constants: over lavapipe's 128 (the minimum Vulkan allows).
    let push = std::fs::read_to_string(dir.join("spin.comp"))
        .unwrap()
        .replace("uint steps; }", "uint steps; uint pad[32]; }");
    std::fs::write(dir.join("spin.comp"), push).unwrap();
    let (code, err) = shaders_cli(&dir);
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains("empty.comp") && err.contains("maxComputeSharedMemorySize"),
        "{err}"
    );
    assert!(
        err.contains("spin.comp") && err.contains("maxPushConstantsSize"),
        "{err}"
    );
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn texmap_shaders_fails_on_a_shader_needing_a_disabled_feature() {
    // What a device without fp64 (Intel Arc, Apple, most mobile GPUs) would say.
    let dir = copy_of_shaders("f64-cli");
    std::fs::write(
        dir.join("f64.comp"),
        "#version 460\nlayout(local_size_x = 1) in;\n\
         layout(set = 0, binding = 0) buffer Out { double v[]; } o;\n\
         void main() { o.v[0] = double(gl_GlobalInvocationID.x) * 1.5lf; }\n",
    )
    .unwrap();
    let (code, err) = shaders_cli(&dir);
    assert_eq!(code, Some(0), "fp64 enabled: {err}");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_texmap"))
        .args(["shaders", "--validation", "--shader-dir"])
        .arg(&dir)
        .env("TEXMAP_DISABLE_FEATURES", "shaderFloat64")
        .output()
        .expect("texmap runs");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("f64.comp") && err.contains("Float64") && err.contains("shaderFloat64"),
        "{err}"
    );
    std::fs::remove_dir_all(dir).ok();
}

/// `texmap shaders --emit DIR --lang L [--cases P]`: every variant the host compiled, as
/// SPIR-V and the language, each listed in `variants.txt` with its file or naga's reason.
#[test]
fn texmap_shaders_emits_every_compiled_variant() {
    let run = |args: &[&str]| {
        std::process::Command::new(env!("CARGO_BIN_EXE_texmap"))
            .arg("shaders")
            .args(args)
            .env_remove("TEXMAP_SHADER_DIR")
            .output()
            .expect("texmap runs")
    };
    let o = run(&["--lang", "wgsl"]);
    assert_eq!(o.status.code(), Some(2), "--lang needs --emit");
    for lang in ["wgsl", "msl", "hlsl"] {
        let dir = temp_dir(&format!("emit-{lang}"));
        let o = run(&[
            "--emit",
            dir.to_str().unwrap(),
            "--lang",
            lang,
            "--cases",
            "procedural/checkerboard/1x1",
        ]);
        let out = String::from_utf8_lossy(&o.stdout).into_owned();
        assert!(
            o.status.success(),
            "{out}{}",
            String::from_utf8_lossy(&o.stderr)
        );
        let err = String::from_utf8_lossy(&o.stderr);
        // What naga cannot translate is a note on stdout, never an error log line.
        assert!(!err.contains("ERROR"), "{lang}: {err}");
        let index = std::fs::read_to_string(dir.join("variants.txt")).unwrap();
        let spvs: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|e| e == "spv"))
            .collect();
        assert_eq!(
            index.lines().count(),
            spvs.len(),
            "one index line per variant:\n{index}"
        );
        assert!(
            index.contains("procedural\t"),
            "the case's variant is there:\n{index}"
        );
        for spv in &spvs {
            let words = std::fs::read(spv).unwrap();
            assert_eq!(
                &words[..4],
                &0x0723_0203u32.to_le_bytes(),
                "{} is SPIR-V",
                spv.display()
            );
        }
        for line in index.lines() {
            let last = line.rsplit('\t').next().unwrap();
            if let Some(why) = last.strip_prefix("not translated: ") {
                assert!(!why.is_empty(), "a reason: {line}");
                assert!(
                    out.lines()
                        .any(|l| l.starts_with("note: ") && l.ends_with(why)),
                    "a note on stdout too: {line}\n{out}"
                );
            } else {
                let text = std::fs::read_to_string(dir.join(last)).unwrap();
                assert!(
                    text.contains("main"),
                    "{last} holds a translation of main:\n{text}"
                );
            }
        }
    }
}

/// A syntax error inside an `#if` branch that only a define enables: the plain compile passes
/// it, `texmap shaders` compiles every variant the ops request and names the file, line and
/// variant.
#[test]
fn texmap_shaders_compiles_every_variant_the_ops_request() {
    let dir = copy_of_shaders("variant-cli");
    let path = dir.join("mip.comp");
    let src = std::fs::read_to_string(&path).unwrap();
    // The first `#if WIDE` branch, taken only by the wide sums of 8-bit formats (in their 64-bit
    // variant: the 32-bit one takes WIDE32's).
    let branch = "#if WIDE && INT64\n";
    let at = src.find(branch).expect("mip.comp has an #if WIDE branch") + branch.len();
    let line = src[..at].lines().count() + 1;
    let broken = format!("{}    nope wide;\n{}", &src[..at], &src[at..]);
    std::fs::write(&path, broken).unwrap();
    let set = ShaderSet::Dir(dir.clone());
    compile(&set, "mip", &[]).expect("the plain compile skips the branch");
    let (code, err) = shaders_cli(&dir);
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains(&format!("{}:{line}:", path.display())) && err.contains("WIDE=1"),
        "{err}"
    );
    std::fs::remove_dir_all(dir).ok();
}

/// The variant list is the ops' own: each shader it names exists, every variant compiles, and
/// each op's switches are there.
#[test]
fn every_variant_the_ops_request_compiles() {
    let variants = texmap::gpu::ops::variants();
    let set = ShaderSet::Embedded;
    for v in &variants {
        compile(&set, &v.shader, &v.defines)
            .unwrap_or_else(|e| panic!("{} {:?}: {e}", v.shader, v.defines));
    }
    let has = |shader: &str, key: &str, value: &str| {
        variants.iter().any(|v| {
            v.shader == shader && v.defines.iter().any(|(k, val)| k == key && val == value)
        })
    };
    assert!(has("mip", "WIDE", "1") && has("mip", "FUSE2", "1"));
    assert!(has("sample2d", "FILTER", "3") && has("volume", "LOD", "1"));
    assert!(has("noise", "SIMPLEX_SAFE", "1") && has("noise", "POINTS", "1"));
    assert!(has("raster_resolve", "SOLID_NOISE", "1") && has("raster_resolve", "BINNED", "1"));
    assert!(has("raster_driver.frag", "VK_SAMPLER", "1"));
    assert!(has("bake", "POINTS", "1"));
}

/// 64-bit atomics need a feature per storage class: read from each atomic's pointer.
#[test]
fn int64_atomics_are_classified_by_storage_class() {
    use texmap::shader::spirv::{int64_atomic_storage_classes, storage_class as sc};
    let raster = compile(&ShaderSet::Embedded, "raster", &[]).unwrap();
    assert_eq!(
        int64_atomic_storage_classes(&raster.spirv),
        vec![Some(sc::STORAGE_BUFFER)]
    );
    let dir = temp_dir("shared64");
    std::fs::write(
        dir.join("shared64.comp"),
        "#version 460\n#extension GL_EXT_shader_atomic_int64 : require\n\
         #extension GL_EXT_shader_explicit_arithmetic_types_int64 : require\n\
         layout(local_size_x = 64) in;\n\
         layout(set = 0, binding = 0) buffer Out { uint64_t v[]; } o;\n\
         shared uint64_t s;\n\
         void main() { atomicAdd(s, uint64_t(1)); barrier(); o.v[gl_LocalInvocationID.x] = s; }\n",
    )
    .unwrap();
    let shared = compile(&ShaderSet::Dir(dir.clone()), "shared64", &[]).unwrap();
    assert_eq!(
        int64_atomic_storage_classes(&shared.spirv),
        vec![Some(sc::WORKGROUP)]
    );
    // 32-bit atomics need nothing.
    let procedural = compile(&ShaderSet::Embedded, "procedural", &[]).unwrap();
    assert!(int64_atomic_storage_classes(&procedural.spirv).is_empty());
    std::fs::remove_dir_all(dir).ok();
}

/// `TEXMAP_DISABLE_FEATURES=shaderBufferInt64Atomics`: the rasterizer takes its two 32-bit
/// atomic passes (INT64=1 INT64_ATOMICS=0), so `shaders` and a compared render pass; a kernel
/// that asks for the 64-bit atomics anyway is refused by name before any pipeline, not left to
/// the validation layer (VUID-06278).
#[test]
fn a_disabled_buffer_atomics_feature_takes_the_32_bit_atomic_passes() {
    // A device with shaderInt64 (lavapipe; the shared test device unless it lacks it, as
    // SwiftShader does), so that only the atomics go.
    let device = if common::gpu().info().shader_int64 {
        common::gpu().info().name.clone()
    } else {
        "llvmpipe".to_string()
    };
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_texmap"))
        .args(["shaders", "--validation"])
        .env_remove("TEXMAP_SHADER_DIR")
        .env("TEXMAP_DEVICE", &device)
        .env("TEXMAP_DISABLE_FEATURES", "shaderBufferInt64Atomics")
        .output()
        .expect("texmap runs");
    let err = String::from_utf8_lossy(&out.stderr);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(0), "{err}");
    assert!(stdout.contains("INT64=1 INT64_ATOMICS=0"), "{stdout}");
    let d = temp_dir("atomics-render");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_texmap"))
        .args([
            "--validation",
            "render",
            "cube",
            "--size",
            "16x16",
            "--compare",
            "-o",
        ])
        .arg(d.join("r.png"))
        .env_remove("TEXMAP_SHADER_DIR")
        .env("TEXMAP_DEVICE", &device)
        .env("TEXMAP_DISABLE_FEATURES", "shaderBufferInt64Atomics")
        .output()
        .expect("texmap runs");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{err}");
    std::fs::remove_dir_all(d).ok();
    let gpu = texmap::gpu::Gpu::new(&texmap::gpu::GpuOptions {
        validation: true,
        disable_features: vec!["shaderBufferInt64Atomics".into()],
        device: Some(device.clone()),
        ..texmap::gpu::GpuOptions::from_env()
    })
    .unwrap();
    let e = gpu
        .kernel(
            "raster",
            &[
                ("RASTER_PASS", "0".into()),
                ("INT64", "1".into()),
                ("INT64_ATOMICS", "1".into()),
            ],
        )
        .err()
        .expect("refused")
        .to_string();
    assert!(
        e.contains("shader raster")
            && e.contains("StorageBuffer")
            && e.contains("shaderBufferInt64Atomics")
            && !e.contains("VUID"),
        "{e}"
    );
    assert!(gpu.take_validation_errors().is_empty());
}
