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
fn no_matching_device_is_bad_usage_listing_the_devices() {
    let o = texmap(&["info", "--device", "no-such-gpu-xyz"]);
    assert_clean_failure(&o, 2, "matches no Vulkan device");
    assert!(stderr(&o).contains("no-such-gpu-xyz"));
    assert!(
        stderr(&o).contains("#0 "),
        "lists the devices: {}",
        stderr(&o)
    );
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

fn texmap_env(args: &[&str], env: &[(&str, &str)]) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_texmap"));
    c.args(args)
        .env_remove("TEXMAP_DEVICE")
        .env_remove("TEXMAP_SHADER_DIR")
        .env_remove("TEXMAP_MEMORY_LIMIT");
    for (k, v) in env {
        c.env(k, v);
    }
    c.output().expect("texmap runs")
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// Requests too large for memory are sized before anything is allocated and refused with the
/// numbers: an exit status, never SIGABRT.
#[test]
fn memory_is_sized_before_allocating() {
    let d = temp("memory");
    let out = d.join("o.png");
    let out = out.to_str().unwrap();
    // A 4 GiB image against a 2 GiB budget (on any machine).
    let o = texmap_env(
        &[
            "sample",
            "procedural:checker",
            "--size",
            "32768x32768",
            "-o",
            out,
        ],
        &[("TEXMAP_MEMORY_LIMIT", "2G")],
    );
    assert_clean_failure(&o, 1, "needs about");
    assert!(
        stderr(&o).contains("host memory budget of 2048.0 MiB"),
        "{}",
        stderr(&o)
    );
    // A 64 GiB procedural volume and a 100000^2 CPU noise grid (hundreds of GiB).
    let o = texmap_env(
        &[
            "volume",
            "procedural:sphere",
            "--dims",
            "4096x4096x4096",
            "--slice",
            "z=3",
            "-o",
            out,
        ],
        &[],
    );
    assert_clean_failure(&o, 1, "needs about");
    let o = texmap_env(
        &[
            "noise",
            "--backend",
            "cpu",
            "--size",
            "100000x100000",
            "-o",
            out,
        ],
        &[],
    );
    assert_clean_failure(&o, 1, "needs about");
    assert!(!std::path::Path::new(out).exists(), "nothing written");
    // A points file is sized before it is read.
    let pts = d.join("many.txt");
    std::fs::write(&pts, "0.5 0.5\n".repeat(200_000)).unwrap();
    let o = texmap_env(
        &[
            "sample",
            "procedural:checker",
            "--points",
            pts.to_str().unwrap(),
        ],
        &[("TEXMAP_MEMORY_LIMIT", "64M")],
    );
    assert_clean_failure(&o, 1, "points file");
    assert!(stderr(&o).contains("budget of 64.0 MiB"), "{}", stderr(&o));
}

/// Verdicts that used to pass silently: a NaN tolerance, 16-bit files cut to 8 bits, slices
/// outside the volume, coordinates beyond the sampler's reach, --backend under --compare,
/// a CPU bake labelled as one, a bake that --compare did not compare.
#[test]
fn no_silent_wrong_verdicts() {
    let d = temp("verdicts");
    let (a, b) = (d.join("a16.png"), d.join("b16.png"));
    let mut img = image::ImageBuffer::<image::Rgba<u16>, Vec<u16>>::from_pixel(
        4,
        4,
        image::Rgba([1000, 2000, 3000, 65535]),
    );
    img.save(&a).unwrap();
    // One step of 16 bits: the same 8-bit value, a different 16-bit one.
    img.put_pixel(2, 1, image::Rgba([1001, 2000, 3000, 65535]));
    img.save(&b).unwrap();
    let (a, b) = (a.to_str().unwrap(), b.to_str().unwrap());
    let o = texmap(&["compare", a, b]);
    assert_eq!(
        o.status.code(),
        Some(1),
        "16-bit files that differ: {}",
        stdout(&o)
    );
    assert_eq!(
        texmap(&["compare", a, b, "--tolerance", "lsb:1"])
            .status
            .code(),
        Some(0)
    );
    let o = texmap(&["compare", a, a, "--tolerance", "abs:nan"]);
    assert_clean_failure(&o, 2, "abs:nan");
    let png = d.join("o.png");
    let png = png.to_str().unwrap();
    for k in ["z=-1", "z=16", "z=1e10"] {
        let o = texmap(&[
            "volume",
            "procedural:sphere",
            "--dims",
            "16x16x16",
            "--slice",
            k,
            "-o",
            png,
        ]);
        assert_clean_failure(&o, 2, "K in 0..=15");
    }
    let o = texmap(&[
        "sample",
        "procedural:checker",
        "--size",
        "8x8",
        "--offset",
        "1e300,1e300",
        "-o",
        png,
    ]);
    assert_clean_failure(&o, 2, "beyond what the sampler resolves");
    let o = texmap(&[
        "sample",
        "procedural:checker",
        "--size",
        "8x8",
        "--compare",
        "--backend",
        "gpu",
    ]);
    assert_clean_failure(&o, 2, "at least two backends");
    let o = texmap(&[
        "sample",
        "procedural:checker",
        "--size",
        "8x8",
        "--compare",
        "--backend",
        "gpu,cpu",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(
        stdout(&o).contains("gpu vs cpu") && !stdout(&o).contains("driver"),
        "{}",
        stdout(&o)
    );
    let o = texmap(&[
        "noise",
        "--kind",
        "fbm",
        "--size",
        "24x16",
        "--bake",
        "8x8x4",
        "--backend",
        "cpu",
        "-o",
        png,
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(
        stdout(&o).contains("baked, cpu") && !stdout(&o).contains("bake: baking"),
        "{}",
        stdout(&o)
    );
    let o = texmap(&[
        "noise",
        "--kind",
        "fbm",
        "--size",
        "24x16",
        "--bake",
        "8x8x4",
        "--compare",
        "-o",
        png,
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(
        stdout(&o).contains("GPU bake + sample vs f64 bake + sample: PASS"),
        "{}",
        stdout(&o)
    );
}

/// Errors that used to exit 0: validation asked for without the layer, a benchmark filter
/// that matches nothing.
#[test]
fn errors_do_not_exit_0() {
    let o = texmap_env(
        &["--validation", "info"],
        &[("VK_LAYER_PATH", "/nonexistent")],
    );
    assert_clean_failure(&o, 1, "tools/setup.sh");
    let o = texmap(&["bench", "--filter", "no-such-benchmark"]);
    assert_clean_failure(&o, 2, "matches no benchmark");
    assert!(
        stderr(&o).contains("noise fbm 3D 8 octaves"),
        "{}",
        stderr(&o)
    );
}

/// The driver's result at a NaN or infinite coordinate is undefined: reported apart, not failed.
#[test]
fn non_finite_points_do_not_fail_the_driver() {
    let d = temp("nanpoints");
    let pts = d.join("p.txt");
    std::fs::write(&pts, "0.5 0.5\nnan 0.5\n0.25 inf\n-inf 0.1\n0.3 0.7\n").unwrap();
    let o = texmap(&[
        "sample",
        "procedural:checker",
        "--points",
        pts.to_str().unwrap(),
        "--compare",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}{}", stdout(&o), stderr(&o));
    assert!(
        stdout(&o).contains("3 of 5 points have NaN or infinite coordinates"),
        "{}",
        stdout(&o)
    );
    assert!(
        stdout(&o).contains("driver vs cpu (bounds): PASS"),
        "{}",
        stdout(&o)
    );
}

/// The image decoder's limit is the memory budget, named with its numbers: a valid 12000^2
/// RGBA PNG (576 MB decoded, past the image crate's default 512 MiB) loads.
#[test]
fn image_limits_follow_the_memory_budget() {
    let d = temp("bigpng");
    let big = d.join("big.png");
    image::RgbaImage::from_pixel(12000, 12000, image::Rgba([10, 200, 30, 255]))
        .save(&big)
        .unwrap();
    let out = d.join("o.png");
    let args = [
        "sample",
        big.to_str().unwrap(),
        "--size",
        "4x4",
        "--backend",
        "cpu",
        "-o",
        out.to_str().unwrap(),
    ];
    let o = texmap(&args);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let o = texmap_env(&args, &[("TEXMAP_MEMORY_LIMIT", "256M")]);
    assert_clean_failure(&o, 1, "budget of 256.0 MiB");
    std::fs::remove_file(&big).unwrap();
}

/// Bad usage exits 2 for every command; negative numbers need no `=`; a JPEG of an RGBA result
/// is a real file; a directory is named as one; the fence timeout is settable.
#[test]
fn usage_is_exit_2_and_inputs_are_named() {
    let d = temp("usage");
    let png = d.join("o.png");
    let png = png.to_str().unwrap();
    for args in [
        &["sample", "procedural:checker", "--size", "0x0", "-o", png][..],
        &["sample", "procedural:checker", "--scale", "nan", "-o", png],
        &["sample", "procedural:checker", "--offset", "1", "-o", png],
        &[
            "sample",
            "procedural:checker",
            "--backend",
            "bogus",
            "-o",
            png,
        ],
        &["sample", "procedural:checker", "-o", "/tmp/never.bmp"],
        &[
            "volume",
            "procedural:sphere",
            "--dims",
            "8x8x8",
            "--slice",
            "q3",
            "-o",
            png,
        ],
        &[
            "volume",
            "procedural:sphere",
            "--dims",
            "8x8x8",
            "--slice",
            "z=1",
            "--backend",
            "bogus",
            "-o",
            png,
        ],
        &["noise", "--backend", "cuda", "-o", png],
        &["noise", "--size", "8x8", "-o", "/tmp/never.bmp"],
        &["--timeout", "0", "info"],
        &["--timeout", "soon", "info"],
    ] {
        let o = texmap(args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(!stderr(&o).contains("panicked"), "{}", stderr(&o));
    }
    let o = texmap(&[
        "sample",
        "procedural:checker",
        "--size",
        "8x8",
        "--offset",
        "-0.5,0.25",
        "--rotate",
        "-30",
        "--scale",
        "-2",
        "-o",
        png,
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let jpg = d.join("o.jpg");
    let o = texmap(&[
        "sample",
        "procedural:checker",
        "--size",
        "8x8",
        "-o",
        jpg.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert_eq!(image::open(&jpg).unwrap().width(), 8, "a readable JPEG");
    let o = texmap(&["sample", d.to_str().unwrap(), "-o", png]);
    assert_clean_failure(&o, 1, "is a directory");
    let o = texmap(&[
        "--timeout",
        "0.001",
        "sample",
        "procedural:checker",
        "--size",
        "4096x4096",
        "-o",
        png,
    ]);
    assert_clean_failure(&o, 1, "within 1ms");
    let o = texmap_env(&["info"], &[("TEXMAP_TIMEOUT", "nope")]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
}

/// `--golden`: `--update-golden` writes it, the same render passes, another fails with the
/// mask and heatmap next to the output, and a non-PNG output is bad usage.
#[test]
fn golden_images_for_headless_rendering() {
    let d = temp("golden");
    let (out, golden) = (d.join("out.png"), d.join("goldens/out.png"));
    let (o, g) = (out.to_str().unwrap(), golden.to_str().unwrap());
    let render = |extra: &[&str]| {
        let mut a = vec![
            "sample",
            "procedural:checker",
            "--filter",
            "bilinear",
            "--wrap",
            "repeat",
            "--size",
            "48x32",
            "-o",
            o,
            "--golden",
            g,
        ];
        a.extend_from_slice(extra);
        texmap(&a)
    };
    let r = render(&["--update-golden"]);
    assert!(r.status.success(), "{}", stderr(&r));
    assert!(golden.exists(), "the golden is written");
    let r = render(&[]);
    assert_eq!(r.status.code(), Some(0), "{}", stderr(&r));
    let r = render(&["--scale", "1.5"]);
    assert_eq!(r.status.code(), Some(1), "{}", stderr(&r));
    assert!(d.join("out-mask.png").exists() && d.join("out-heatmap.png").exists());
    let r = render(&["--scale", "1.5", "--tolerance", "abs:1"]);
    assert_eq!(
        r.status.code(),
        Some(0),
        "a tolerance that covers it: {}",
        stderr(&r)
    );
    let jpg = d.join("out.jpg");
    let r = texmap(&[
        "sample",
        "procedural:checker",
        "--filter",
        "nearest",
        "--wrap",
        "repeat",
        "--size",
        "8x8",
        "-o",
        jpg.to_str().unwrap(),
        "--golden",
        g,
    ]);
    assert_clean_failure(&r, 2, "not a .png");
    let r = texmap(&[
        "noise",
        "--size",
        "32x32",
        "-o",
        d.join("n.png").to_str().unwrap(),
        "--golden",
        d.join("n-golden.png").to_str().unwrap(),
        "--update-golden",
    ]);
    assert!(r.status.success(), "{}", stderr(&r));
    let r = texmap(&[
        "noise",
        "--size",
        "32x32",
        "-o",
        d.join("n.png").to_str().unwrap(),
        "--golden",
        d.join("n-golden.png").to_str().unwrap(),
    ]);
    assert!(
        r.status.success(),
        "noise against its golden: {}",
        stderr(&r)
    );
}

/// Sampling across levels: bad LOD flags and points files exit 2 naming the problem; a
/// points file with a LOD per line samples through the GLSL sampler, the reference and the
/// driver, and passes.
#[test]
fn lod_flags_and_points_files() {
    let d = temp("lod");
    let three = d.join("lod.txt");
    std::fs::write(&three, "0.3 0.6 0\n0.3 0.6 1.5\n0.7 0.2 2.25\n").unwrap();
    let p = three.to_str().unwrap();
    let bad: &[(&[&str], &str)] = &[
        (&["--mipmap", "linear", "--levels", "0"], "--levels 0"),
        (&["--mipmap", "linear", "--levels", "99"], "at most"),
        (&["--anisotropy", "17"], "--anisotropy 17"),
        (&["--anisotropy", "0"], "--anisotropy 0"),
        (
            &["--mipmap", "linear", "--lod-bias", "nan"],
            "--lod-bias NaN",
        ),
        (&["--mipmap", "linear", "--max-lod", "inf"], "--max-lod inf"),
        (
            &["--mipmap", "linear", "--min-lod", "-inf"],
            "--min-lod -inf",
        ),
        (&["--mipmap", "cubic"], "unknown mipmap mode"),
    ];
    for (flags, needle) in bad {
        let mut args = vec!["sample", "procedural:checker", "--points", p];
        args.extend_from_slice(flags);
        assert_clean_failure(&texmap(&args), 2, needle);
    }
    let four = d.join("four.txt");
    std::fs::write(&four, "0 0 1\n0 0 1 2\n").unwrap();
    let o = texmap(&[
        "sample",
        "procedural:checker",
        "--points",
        four.to_str().unwrap(),
    ]);
    assert_clean_failure(&o, 2, "four.txt:2: expected 3 numbers, found 4");
    let o = texmap(&[
        "sample",
        "procedural:checker",
        "--mipmap",
        "linear",
        "--points",
        p,
        "--compare",
    ]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(0), "{out}{}", stderr(&o));
    assert!(out.contains("gpu inside CPU bounds (LOD): PASS"), "{out}");
    assert!(
        out.contains("driver inside CPU bounds (LOD): PASS"),
        "{out}"
    );
}

/// `texmap volume` across levels: `u v w lod` and 9-number gradient points against the CPU
/// bounds on both GPU backends; anisotropy 4 on gradients inside them too (the driver's own
/// anisotropic result reported, not judged) with the box-integral figures; bad LOD input
/// (anisotropy with an explicit LOD, NaN bias, a line of the wrong count, a slice) is a usage
/// error naming it.
#[test]
fn volume_lod_flags_and_points_files() {
    let d = temp("vlod");
    let four = d.join("lod.txt");
    std::fs::write(&four, "0.3 0.6 0.5 0\n0.3 0.6 0.2 1.5\n0.7 0.2 0.9 2.25\n").unwrap();
    let nine = d.join("grad.txt");
    std::fs::write(
        &nine,
        "0.5 0.5 0.5 0.25 0 0 0 0.125 0\n0.2 0.3 0.4 0.02 0.01 0.2 0 0.1 0.05\n",
    )
    .unwrap();
    let vol = ["volume", "procedural:sphere", "--dims", "16x16x8"];
    for (file, mipmap) in [(&four, "linear"), (&nine, "nearest")] {
        let mut args = vol.to_vec();
        args.extend(["--points", file.to_str().unwrap(), "--mipmap", mipmap]);
        args.push("--compare");
        let o = texmap(&args);
        let out = stdout(&o);
        assert_eq!(o.status.code(), Some(0), "{out}{}", stderr(&o));
        assert!(out.contains("gpu inside CPU bounds (LOD): PASS"), "{out}");
        assert!(
            out.contains("driver inside CPU bounds (LOD): PASS"),
            "{out}"
        );
    }
    let mut args = vol.to_vec();
    args.extend(["--points", nine.to_str().unwrap(), "--mipmap", "linear"]);
    args.extend(["--anisotropy", "4", "--compare"]);
    let o = texmap(&args);
    let out = stdout(&o);
    assert_eq!(o.status.code(), Some(0), "{out}{}", stderr(&o));
    assert!(out.contains("gpu inside CPU bounds (LOD): PASS"), "{out}");
    assert!(
        out.contains("driver: anisotropic filtering is the implementation's own"),
        "{out}"
    );
    assert!(out.contains("cpu anisotropy 4: "), "{out}");
    let bad_line = d.join("bad.txt");
    std::fs::write(&bad_line, "0.5 0.5 0.5 0\n0.2 0.3 0.4\n").unwrap();
    let p = four.to_str().unwrap();
    let cases: &[(&[&str], &str)] = &[
        (
            &["--points", p, "--mipmap", "linear", "--anisotropy", "4"],
            "anisotropy needs gradients",
        ),
        (
            &["--points", p, "--mipmap", "linear", "--lod-bias", "nan"],
            "--lod-bias NaN",
        ),
        (&["--points", p, "--anisotropy", "17"], "--anisotropy 17"),
        (
            &["--points", bad_line.to_str().unwrap()],
            "bad.txt:2: expected 4 numbers, found 3",
        ),
        (
            &[
                "--slice",
                "z=1",
                "-o",
                "/tmp/never.png",
                "--mipmap",
                "linear",
            ],
            "at points only",
        ),
    ];
    for (flags, needle) in cases {
        let mut args = vol.to_vec();
        args.extend_from_slice(flags);
        assert_clean_failure(&texmap(&args), 2, needle);
    }
}

/// An OBJ file's errors and warnings name FILE:LINE; a directory is named as one.
#[test]
fn render_obj_errors_and_warnings_name_file_and_line() {
    let d = temp("obj");
    let out = d.join("x.png");
    let out = out.to_str().unwrap();
    let broken = d.join("broken.obj");
    std::fs::write(&broken, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/1/1/1 2 3\n").unwrap();
    let o = texmap(&[
        "render",
        broken.to_str().unwrap(),
        "-o",
        out,
        "--backend",
        "cpu",
    ]);
    assert_clean_failure(&o, 2, "broken.obj:4: face corner \"1/1/1/1\"");
    let dir = d.join("dir.obj");
    std::fs::create_dir_all(&dir).unwrap();
    let o = texmap(&[
        "render",
        dir.to_str().unwrap(),
        "-o",
        out,
        "--backend",
        "cpu",
    ]);
    assert_clean_failure(&o, 2, "dir.obj: is a directory, not an OBJ file");
    // Loads (a byte-order mark, a trailing comment), with one warning per kind ignored.
    let odd = d.join("odd.obj");
    std::fs::write(
        &odd,
        "\u{feff}v -1 -1 0 # a corner\nv 1 -1 0\nv 0 1 0\nvt 0.5 0.5\nl 1 2 3\ncurv 0 1 1 2\n\
         f 1/1 2/1 3\n",
    )
    .unwrap();
    let o = texmap(&[
        "render",
        odd.to_str().unwrap(),
        "-o",
        out,
        "--backend",
        "cpu",
        "--size",
        "16x16",
    ]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(0), "{err}");
    for want in [
        "odd.obj:5: lines and polylines",
        "odd.obj:6: unknown statement \"curv\"",
        "odd.obj:7: a face with corners lacking texture coordinates",
    ] {
        assert!(err.contains(want), "expected {want:?} in: {err}");
    }
    std::fs::remove_dir_all(&d).unwrap();
}

/// docs/guide.md quotes every command's `--help` verbatim and every relative link and anchor in
/// the README and docs/ resolves (`tools/check_docs.py` against this build's binary), so the help
/// and the guide cannot drift apart.
#[test]
fn the_guide_quotes_the_help_and_every_doc_link_resolves() {
    let root = env!("CARGO_MANIFEST_DIR");
    let mut c = std::process::Command::new("python3");
    // A set variable shows in the help as its value: the guide quotes the help without them.
    for (k, _) in std::env::vars().filter(|(k, _)| k.starts_with("TEXMAP_")) {
        c.env_remove(k);
    }
    let o = c
        .arg(format!("{root}/tools/check_docs.py"))
        .arg("--texmap")
        .arg(env!("CARGO_BIN_EXE_texmap"))
        .env("COLUMNS", "80")
        .output()
        .expect("python3 runs (tools/setup.sh installs it)");
    assert!(
        o.status.success(),
        "{}{}\nrun `python3 tools/check_docs.py --fix` after changing a command's help",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
}

/// The driver oracle's viewport: a 1x1 frame (a viewport of half side 1 drew nothing) and the
/// default cylinder at 64x64 (records past the frame, clipped by the driver, lost 2 pixels)
/// agree with compute and the CPU on every pixel's coverage and id.
#[test]
fn render_compare_driver_viewport_1x1_and_cylinder() {
    let d = temp("viewport");
    for (mesh, size) in [("sphere", "1x1"), ("cylinder", "64x64")] {
        let png = d.join(format!("{mesh}-{size}.png"));
        let o = texmap(&[
            "render",
            mesh,
            "--size",
            size,
            "--compare",
            "-o",
            png.to_str().unwrap(),
        ]);
        let out = String::from_utf8_lossy(&o.stdout);
        assert_eq!(
            o.status.code(),
            Some(0),
            "{mesh} {size}: {out}{}",
            stderr(&o)
        );
        for other in ["gpu", "cpu"] {
            let want = format!(
                "driver vs {other}: 0 pixels differ in coverage (0 at the far plane), 0 in id"
            );
            assert!(
                out.contains(&want),
                "{mesh} {size}: {want:?} missing in {out}"
            );
        }
    }
}
