//! The command line on bad input: one clear line naming the input and the problem, a non-zero
//! exit, never a panic.

use std::process::{Command, Output};

fn texmap(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_texmap"))
        .args(args)
        .env_remove("TEXMAP_DEVICE")
        .env_remove("TEXMAP_SHADER_DIR")
        .output()
        .expect("texmap runs")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn assert_clean_failure(o: &Output, code: i32, needle: &str) {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(code), "stderr: {err}");
    assert!(err.contains(needle), "expected {needle:?} in: {err}");
    assert!(!err.contains("panicked"), "panic: {err}");
}

fn temp(tag: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("texmap-cli-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn compare_missing_and_non_image_files() {
    let d = temp("compare");
    let o = texmap(&["compare", "/no/such/a.png", "/no/such/b.png"]);
    assert_clean_failure(&o, 1, "/no/such/a.png");
    let txt = d.join("not-an-image.png");
    std::fs::write(&txt, "hello").unwrap();
    let o = texmap(&["compare", txt.to_str().unwrap(), txt.to_str().unwrap()]);
    assert_clean_failure(&o, 1, "not a readable image");
}

#[test]
fn compare_exit_codes_follow_the_verdict() {
    let d = temp("verdict");
    let a = d.join("a.png");
    let b = d.join("b.png");
    let mut img = image::RgbaImage::from_pixel(4, 4, image::Rgba([10, 20, 30, 255]));
    img.save(&a).unwrap();
    img.put_pixel(1, 2, image::Rgba([11, 20, 30, 255]));
    img.save(&b).unwrap();
    let (a, b) = (a.to_str().unwrap(), b.to_str().unwrap());
    assert_eq!(texmap(&["compare", a, a]).status.code(), Some(0));
    let diff = d.join("diff.png");
    let o = texmap(&["compare", a, b, "--diff", diff.to_str().unwrap()]);
    assert_eq!(
        o.status.code(),
        Some(1),
        "a 1-LSB difference fails the exact default"
    );
    let mask = image::open(&diff).unwrap().to_rgba8();
    assert_eq!(mask.get_pixel(1, 2).0, [255, 0, 0, 255]);
    assert_eq!(mask.get_pixel(0, 0).0, [0, 255, 0, 255]);
    assert!(d.join("diff-heatmap.png").exists());
    assert_eq!(
        texmap(&["compare", a, b, "--tolerance", "lsb:1"])
            .status
            .code(),
        Some(0)
    );
    let o = texmap(&["compare", a, b, "--tolerance", "fuzzy"]);
    assert_clean_failure(&o, 2, "unknown tolerance");
}

#[test]
fn usage_errors_exit_2() {
    let o = texmap(&["no-such-command"]);
    assert_eq!(o.status.code(), Some(2));
    let o = texmap(&["bench", "--runs", "2"]);
    assert_eq!(o.status.code(), Some(2), "fewer than 5 runs is bad usage");
}

#[test]
fn refused_argument_values_exit_2_and_name_the_argument() {
    let o = texmap(&[
        "noise",
        "--kind",
        "wut",
        "--size",
        "8x8",
        "-o",
        "/tmp/never.png",
    ]);
    assert_clean_failure(&o, 2, "--kind \"wut\"");
    let o = texmap(&[
        "noise",
        "--kind",
        "fbm",
        "--octaves",
        "40",
        "--size",
        "8x8",
        "-o",
        "/tmp/never.png",
    ]);
    assert_clean_failure(&o, 2, "--octaves 40");
    let o = texmap(&[
        "sample",
        "procedural:checker",
        "--filter",
        "fancy",
        "-o",
        "/tmp/never.png",
    ]);
    assert_clean_failure(&o, 2, "unknown filter \"fancy\"");
    let o = texmap(&[
        "volume",
        "procedural:checker",
        "--dims",
        "0x4x4",
        "--slice",
        "z=0",
        "-o",
        "/tmp/never.png",
    ]);
    assert_clean_failure(&o, 2, "--dims");
}

#[test]
fn a_broken_shader_under_shader_dir_names_file_and_line() {
    let d = temp("shaderdir");
    std::fs::write(
        d.join("bad.comp"),
        "#version 460\nlayout(local_size_x = 1) in;\nvoid main() {\n  int x = ;\n}\n",
    )
    .unwrap();
    let o = texmap(&["--shader-dir", d.to_str().unwrap(), "shaders"]);
    assert_clean_failure(&o, 1, &format!("{}:4:", d.join("bad.comp").display()));
}

#[test]
fn no_matching_device_lists_what_was_passed_over() {
    let o = texmap(&["info", "--device", "no-such-gpu-xyz"]);
    assert_clean_failure(&o, 1, "no usable Vulkan device");
    assert!(stderr(&o).contains("no-such-gpu-xyz"));
}

#[test]
fn no_vulkan_driver_is_a_clear_error() {
    // Point the loader at a driver manifest that does not exist: no device at all.
    let o = Command::new(env!("CARGO_BIN_EXE_texmap"))
        .arg("info")
        .env("VK_ICD_FILENAMES", "/nonexistent/icd.json")
        .env("VK_DRIVER_FILES", "/nonexistent/icd.json")
        .output()
        .unwrap();
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("tools/setup.sh"),
        "says how to install one: {err}"
    );
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn info_and_shaders_run() {
    let o = texmap(&["info", "--json"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(v["device"]["sub_texel_precision_bits"].as_u64().is_some());
    assert!(v["shaders"].as_array().is_some_and(|s| !s.is_empty()));
    let o = texmap(&["shaders"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
}
