//! The command line's outputs and exit codes (issue 18, items 1, 6 and 7): a closed stdout ends
//! quietly, a full stdout or disk is an error naming what could not be written, a golden is
//! never truncated, usage errors exit 2 and runtime failures 1, and flags that would change
//! nothing are refused by name. Tiny sizes and the CPU backends wherever the GPU is not the
//! point, so the file runs in seconds.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

fn cmd(args: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_texmap"));
    c.args(args)
        .env_remove("TEXMAP_DEVICE")
        .env_remove("TEXMAP_SHADER_DIR")
        .env_remove("TEXMAP_MEMORY_LIMIT")
        .env_remove("TEXMAP_TIMESTAMPS")
        .env_remove("TEXMAP_DISABLE_FEATURES");
    c
}

fn texmap(args: &[&str]) -> Output {
    cmd(args).output().expect("texmap runs")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

#[track_caller]
fn assert_exit(o: &Output, code: i32, needle: &str) {
    let err = stderr(o);
    assert_eq!(
        o.status.code(),
        Some(code),
        "stdout: {}\nstderr: {err}",
        stdout(o)
    );
    assert!(err.contains(needle), "expected {needle:?} in: {err}");
    assert!(!err.contains("panicked"), "panic: {err}");
}

fn temp(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("texmap-io-{tag}-{}", std::process::id()));
    std::fs::remove_dir_all(&d).ok();
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// A `NAME` in `dir` that is a link to /dev/full: every write to it fails with ENOSPC, as on
/// a full disk.
fn full(dir: &Path, name: &str) -> PathBuf {
    let p = dir.join(name);
    std::os::unix::fs::symlink("/dev/full", &p).unwrap();
    p
}

fn points(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// `texmap info | head -c 0`: the reader is gone before the first line; texmap stops quietly
/// (exit 141, a Unix tool's status when SIGPIPE ends it; nothing on stderr) where `println!`
/// panicked with exit 101. Likewise a command
/// without a GPU (`noise --points` on the CPU).
#[test]
fn a_closed_stdout_ends_quietly() {
    let d = temp("epipe");
    // 20000 points print 460 KB, past any pipe's buffer (64 KiB on Linux): the write must meet
    // the closed end even where texmap runs before the reader is dropped.
    let p = points(&d, "p.txt", &"0.5 0.25 0.125\n".repeat(20000));
    for args in [
        &["info"][..],
        &["info", "--json"],
        &["noise", "--points", s(&p), "--backend", "cpu"],
    ] {
        let mut child = cmd(args)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        drop(child.stdout.take());
        let o = child.wait_with_output().unwrap();
        assert_eq!(o.status.code(), Some(141), "{args:?}: {}", stderr(&o));
        assert_eq!(stderr(&o), "", "{args:?}");
    }
}

/// `texmap info >/dev/full`: an error naming standard output, exit 1.
#[test]
fn a_full_stdout_is_an_error() {
    let d = temp("full-stdout");
    let p = points(&d, "p.txt", "0.5 0.25 0.125\n");
    for args in [
        &["info"][..],
        &["noise", "--points", s(&p), "--backend", "cpu"],
    ] {
        let o = cmd(args)
            .stdout(
                std::fs::OpenOptions::new()
                    .write(true)
                    .open("/dev/full")
                    .unwrap(),
            )
            .output()
            .unwrap();
        assert_exit(&o, 1, "cannot write to standard output");
        assert!(stderr(&o).contains("No space left"), "{}", stderr(&o));
    }
}

/// Every PNG writer flushes and checks what it wrote: on a full disk it fails naming the file
/// and never says "wrote".
#[test]
fn a_png_on_a_full_disk_is_an_error_naming_it() {
    let d = temp("full-png");
    let o = full(&d, "o.png");
    let runs: Vec<(Vec<&str>, PathBuf)> = vec![
        (
            vec![
                "render",
                "plane",
                "--size",
                "8x8",
                "--backend",
                "cpu",
                "-o",
                s(&o),
            ],
            o.clone(),
        ),
        (
            vec![
                "sample",
                "procedural:checker:8x8",
                "--backend",
                "cpu",
                "-o",
                s(&o),
            ],
            o.clone(),
        ),
        (
            vec![
                "volume",
                "procedural:sphere",
                "--dims",
                "4x4x4",
                "--slice",
                "z=1",
                "--backend",
                "cpu",
                "-o",
                s(&o),
            ],
            o.clone(),
        ),
        (
            vec!["noise", "--size", "8x8", "--backend", "cpu", "-o", s(&o)],
            o.clone(),
        ),
    ];
    for (args, path) in &runs {
        let r = texmap(args);
        assert_exit(&r, 1, &format!("cannot write {}", path.display()));
        assert!(!stdout(&r).contains("wrote"), "{args:?}: {}", stdout(&r));
    }
    // mip: a level and the side-by-side chain.
    for name in ["level-1.png", "chain.png"] {
        let dir = d.join(format!("mip-{name}"));
        std::fs::create_dir_all(&dir).unwrap();
        let f = full(&dir, name);
        let r = texmap(&[
            "mip",
            "procedural:checker",
            "--dims",
            "8x8",
            "--backend",
            "cpu",
            "--out",
            s(&dir),
        ]);
        assert_exit(&r, 1, &format!("cannot write {}", f.display()));
    }
    // compare --diff: the mask, then its heatmap.
    let a = d.join("a.png");
    let b = d.join("b.png");
    let mut img = image::RgbaImage::from_pixel(4, 4, image::Rgba([10, 20, 30, 255]));
    img.save(&a).unwrap();
    img.put_pixel(1, 2, image::Rgba([11, 20, 30, 255]));
    img.save(&b).unwrap();
    let r = texmap(&["compare", s(&a), s(&b), "--diff", s(&o)]);
    assert_exit(&r, 1, &format!("cannot write {}", o.display()));
    let heat = full(&d, "diff-heatmap.png");
    let r = texmap(&["compare", s(&a), s(&b), "--diff", s(&d.join("diff.png"))]);
    assert_exit(&r, 1, &format!("cannot write {}", heat.display()));
}

/// `-o X.png --golden X.png --update-golden` leaves the golden whole (it was truncated to 0
/// bytes); without `--update-golden` the same path is refused: the output would replace the
/// golden it is compared with.
#[test]
fn a_golden_that_is_the_output() {
    let d = temp("golden");
    let x = d.join("x.png");
    let base = [
        "sample",
        "procedural:checker:8x8",
        "--backend",
        "cpu",
        "-o",
        s(&x),
        "--golden",
        s(&x),
    ];
    let mut args = base.to_vec();
    args.push("--update-golden");
    let o = texmap(&args);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let img = image::open(&x)
        .expect("the golden is a whole PNG")
        .to_rgba8();
    assert_eq!(img.dimensions(), (8, 8));
    let o = texmap(&base);
    assert_exit(&o, 2, "is the output");
    assert!(image::open(&x).is_ok(), "the golden is untouched");
    // A golden elsewhere is written through a temporary file and renamed: no leftovers.
    let g = d.join("g").join("golden.png");
    let mut args = vec![
        "sample",
        "procedural:checker:8x8",
        "--backend",
        "cpu",
        "-o",
        s(&x),
    ];
    args.extend(["--golden", s(&g), "--update-golden"]);
    assert_eq!(texmap(&args).status.code(), Some(0));
    let names: Vec<_> = std::fs::read_dir(g.parent().unwrap())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names, ["golden.png"], "{names:?}");
}

/// Usage errors exit 2 and name the input, wherever the command finds them.
#[test]
fn usage_errors_exit_2() {
    let d = temp("usage");
    let out = d.join("never");
    let png = d.join("a.png");
    image::RgbaImage::from_pixel(4, 4, image::Rgba([1, 2, 3, 255]))
        .save(&png)
        .unwrap();
    let p2 = points(&d, "p2.txt", "0.5 0.5\n");
    let p3 = points(&d, "p3.txt", "0.5 0.5 0.5\n");
    let bad2 = points(&d, "bad2.txt", "0.5 0.5\n0.5 x\n");
    let bad3 = points(&d, "bad3.txt", "1 2 3\n1 2 x\n");
    let empty = points(&d, "empty.txt", "# nothing\n");
    let file = points(&d, "file.txt", "not a folder\n");
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            vec!["mip", "procedural:nope", "--out", s(&out)],
            "unknown procedural texture \"nope\"",
        ),
        (
            vec![
                "mip",
                "procedural:nope",
                "--dims",
                "4x4x4",
                "--out",
                s(&out),
            ],
            "unknown procedural volume \"nope\"",
        ),
        (
            vec![
                "volume",
                "procedural:nope",
                "--dims",
                "4x4x4",
                "--points",
                s(&p3),
            ],
            "unknown procedural volume \"nope\"",
        ),
        (
            vec!["mip", s(&png), "--dims", "4x4", "--out", s(&out)],
            "has its own size",
        ),
        (
            vec![
                "mip",
                "procedural:checker",
                "--dims",
                "40000x4",
                "--out",
                s(&out),
            ],
            "exceeds the limit",
        ),
        // Over the device's limit (lavapipe: 16384), not the CPU's.
        (
            vec![
                "mip",
                "procedural:checker",
                "--dims",
                "20000x4",
                "--out",
                s(&out),
            ],
            "20000 exceeds the limit",
        ),
        (
            vec![
                "mip",
                "procedural:sphere",
                "--dims",
                "4097x2x2",
                "--format",
                "r8",
                "--out",
                s(&out),
            ],
            "4097 exceeds the limit",
        ),
        (
            vec![
                "volume",
                "procedural:sphere",
                "--dims",
                "4x4x4",
                "--format",
                "rgba8-srgb",
                "--points",
                s(&p3),
            ],
            "volumes have no sRGB format",
        ),
        (
            vec![
                "mip",
                "procedural:sphere",
                "--dims",
                "4x4x4",
                "--format",
                "rgba8-srgb",
                "--out",
                s(&out),
            ],
            "volumes have no sRGB format",
        ),
        (
            vec!["sample", "procedural:checker", "--mipmap", "linear"],
            "a view needs -o",
        ),
        (
            vec![
                "sample",
                "procedural:checker",
                "--mipmap",
                "linear",
                "--scale",
                "0",
                "-o",
                "/tmp/never.png",
            ],
            "--scale 0",
        ),
        (
            vec!["sample", "procedural:checker", "--points", s(&bad2)],
            "bad2.txt:2",
        ),
        (
            vec!["sample", "procedural:checker", "--points", s(&empty)],
            "no points",
        ),
        (
            vec![
                "volume",
                "procedural:sphere",
                "--dims",
                "4x4x4",
                "--points",
                s(&bad3),
            ],
            "bad3.txt:2",
        ),
        (vec!["noise", "--points", s(&bad3)], "bad3.txt:2"),
        (
            vec!["noise", "--points", s(&p3), "--z", "1"],
            "--z applies to a grid",
        ),
        (
            vec!["conformance", "--filter", "no-such-case-xyz"],
            "matches no case",
        ),
        (
            vec![
                "sample",
                "procedural:checker:8x8",
                "--filter",
                "hermite",
                "--backend",
                "driver",
                "--points",
                s(&p2),
            ],
            "hermite",
        ),
        (
            vec!["--shader-dir", "/no/such/texmap-dir", "shaders"],
            "/no/such/texmap-dir (TEXMAP_SHADER_DIR): no such folder",
        ),
        (
            vec!["--shader-dir", s(&file), "shaders"],
            "is a file, not a folder",
        ),
        (vec!["shaders", "--emit", s(&file)], "is a file"),
    ];
    for (args, needle) in &cases {
        assert_exit(&texmap(args), 2, needle);
    }
    let o = cmd(&["info"])
        .env("TEXMAP_DISABLE_FEATURES", "noSuchFeature")
        .output()
        .unwrap();
    assert_exit(&o, 2, "TEXMAP_DISABLE_FEATURES");
    assert!(stderr(&o).contains("noSuchFeature"), "{}", stderr(&o));
    // A missing expectations file: its OS error once.
    let o = texmap(&[
        "conformance",
        "--filter",
        "mip/1x1",
        "--expectations",
        "/no/such/exp.txt",
    ]);
    assert_exit(&o, 2, "/no/such/exp.txt");
    assert_eq!(
        stderr(&o).matches("No such file").count(),
        1,
        "{}",
        stderr(&o)
    );
}

/// A runtime failure is exit 1 even where the command also checks usage: a device lost at its
/// first submission that takes longer than the timeout of a microsecond (an upload, a layout
/// transition or the raster of a 512x512 sphere: each takes milliseconds on lavapipe, so the
/// loss does not depend on the machine's speed; an 8x8 frame of the edge-on plane could finish
/// in time).
#[test]
fn a_lost_device_is_a_runtime_failure() {
    let d = temp("lost");
    let o = texmap(&[
        "--timeout",
        "0.000001",
        "--fence-poll-us",
        "0",
        "render",
        "sphere",
        "--size",
        "512x512",
        "--texture",
        "procedural:checker",
        "-o",
        s(&d.join("o.png")),
    ]);
    assert_exit(&o, 1, "");
    let err = stderr(&o);
    assert!(
        err.contains("lost") || err.contains("did not finish"),
        "{err}"
    );
}

/// `--up 0,0,1e-300` is a direction, not zero nor parallel to the view.
#[test]
fn a_tiny_up_vector_is_a_direction() {
    let d = temp("up");
    let run = |up: &str, o: &str| {
        texmap(&[
            "render",
            "sphere:8",
            "--size",
            "16x16",
            "--backend",
            "cpu",
            "--up",
            up,
            "-o",
            o,
        ])
    };
    let (a, b) = (d.join("a.raw"), d.join("b.raw"));
    assert_eq!(run("0,0,1e-300", s(&a)).status.code(), Some(0));
    assert_eq!(run("0,0,1", s(&b)).status.code(), Some(0));
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
    assert_exit(&run("0,0,0", s(&a)), 2, "is zero");
    assert_exit(&run("1e-300,0,0", s(&a)), 2, "parallel");
}

/// `--compare --backend A,B` means the same in render and mip as in sample and volume: those
/// backends only (the output the first one's); an unknown name is refused (exit 2).
#[test]
fn compare_with_a_backend_list() {
    let d = temp("backends");
    let o = d.join("o.png");
    let r = texmap(&[
        "render",
        "plane",
        "--size",
        "16x16",
        "--compare",
        "--backend",
        "cpu,gpu",
        "-o",
        s(&o),
    ]);
    let out = stdout(&r);
    assert_eq!(r.status.code(), Some(0), "{out}{}", stderr(&r));
    assert!(out.contains("gpu vs cpu"), "{out}");
    assert!(!out.contains("driver"), "{out}");
    for args in [
        &["render", "plane", "--backend", "bogus", "-o", s(&o)][..],
        &[
            "render",
            "plane",
            "--compare",
            "--backend",
            "gpu,bogus",
            "-o",
            s(&o),
        ],
        &[
            "mip",
            "procedural:checker",
            "--backend",
            "bogus",
            "--out",
            s(&d),
        ],
    ] {
        assert_exit(&texmap(args), 2, "bogus");
    }
    assert_exit(
        &texmap(&[
            "render",
            "plane",
            "--compare",
            "--backend",
            "gpu",
            "-o",
            s(&o),
        ]),
        2,
        "at least two backends",
    );
    let r = texmap(&[
        "mip",
        "procedural:checker",
        "--dims",
        "8x8",
        "--compare",
        "--backend",
        "gpu,driver",
        "--out",
        s(&d),
    ]);
    let out = stdout(&r);
    assert_eq!(r.status.code(), Some(0), "{out}{}", stderr(&r));
    assert!(
        out.contains("gpu vs cpu: PASS") && out.contains("driver vs cpu: PASS"),
        "{out}"
    );
    let r = texmap(&[
        "mip",
        "procedural:checker",
        "--dims",
        "8x8",
        "--compare",
        "--backend",
        "cpu,gpu",
        "--out",
        s(&d),
    ]);
    let out = stdout(&r);
    assert_eq!(r.status.code(), Some(0), "{out}{}", stderr(&r));
    assert!(
        out.contains("gpu vs cpu: PASS") && !out.contains("driver"),
        "{out}"
    );
}

/// Flags that would change nothing are refused by name (exit 2).
#[test]
fn flags_that_change_nothing_are_refused() {
    let d = temp("ignored");
    let o = d.join("o.png");
    let p2 = points(&d, "p2.txt", "0.5 0.5\n");
    let lod2 = points(&d, "lod2.txt", "0.5 0.5 1\n");
    let p3 = points(&d, "p3.txt", "0.5 0.5 0.5\n");
    let lod3 = points(&d, "lod3.txt", "0.5 0.5 0.5 1\n");
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            vec![
                "render",
                "plane",
                "--size",
                "8x8",
                "--backend",
                "cpu",
                "--runs",
                "3",
                "-o",
                s(&o),
            ],
            "--runs 3",
        ),
        (
            vec![
                "sample",
                "procedural:checker",
                "--points",
                s(&p2),
                "--lod-bias",
                "1",
            ],
            "--lod-bias 1: changes nothing with --mipmap none",
        ),
        (
            vec![
                "sample",
                "procedural:checker",
                "--points",
                s(&p2),
                "--mipmap",
                "none",
                "--levels",
                "2",
                "--max-lod",
                "1",
            ],
            "--levels 2, --max-lod 1: change nothing with --mipmap none",
        ),
        (
            vec!["sample", "procedural:checker", "--points", s(&lod2)],
            "lod2.txt: a LOD or gradients per point change nothing",
        ),
        (
            vec![
                "volume",
                "procedural:sphere",
                "--dims",
                "4x4x4",
                "--points",
                s(&p3),
                "--mip-bits",
                "4",
            ],
            "--mip-bits 4: changes nothing",
        ),
        (
            vec![
                "volume",
                "procedural:sphere",
                "--dims",
                "4x4x4",
                "--points",
                s(&lod3),
            ],
            "lod3.txt: a LOD",
        ),
        (
            vec![
                "render",
                "plane",
                "--texture",
                "procedural:checker",
                "--size",
                "8x8",
                "--backend",
                "cpu",
                "--min-lod",
                "1",
                "-o",
                s(&o),
            ],
            "--min-lod 1: changes nothing",
        ),
        (
            vec!["noise", "--size", "8x8", "--base", "simplex", "-o", s(&o)],
            "--base: not read by --kind perlin",
        ),
        (
            vec![
                "noise",
                "--size",
                "8x8",
                "--kind",
                "simplex",
                "--octaves",
                "3",
                "--gain",
                "0.4",
                "-o",
                s(&o),
            ],
            "--octaves, --gain: not read by --kind simplex",
        ),
        (
            vec![
                "noise",
                "--size",
                "8x8",
                "--kind",
                "fbm",
                "--frequency",
                "2",
                "-o",
                s(&o),
            ],
            "--frequency: not read by --kind fbm",
        ),
        (
            vec![
                "noise",
                "--size",
                "8x8",
                "--kind",
                "marble",
                "--cloud-lo",
                "0",
                "-o",
                s(&o),
            ],
            "--cloud-lo: not read by --kind marble",
        ),
    ];
    for (args, needle) in &cases {
        assert_exit(&texmap(args), 2, needle);
    }
    // What they do where they act.
    let ok: Vec<Vec<&str>> = vec![
        vec![
            "noise",
            "--size",
            "8x8",
            "--kind",
            "fbm",
            "--base",
            "simplex",
            "--octaves",
            "3",
            "--backend",
            "cpu",
            "-o",
            s(&o),
        ],
        vec![
            "noise",
            "--size",
            "8x8",
            "--kind",
            "wood",
            "--frequency",
            "2",
            "--backend",
            "cpu",
            "-o",
            s(&o),
        ],
        vec![
            "sample",
            "procedural:checker",
            "--points",
            s(&lod2),
            "--mipmap",
            "nearest",
            "--backend",
            "cpu",
        ],
    ];
    for args in &ok {
        let r = texmap(args);
        assert_eq!(r.status.code(), Some(0), "{args:?}: {}", stderr(&r));
    }
}

/// Boolean variables take the documented words only: another value is refused naming the
/// variable and the value (exit 2), where it was taken as on.
#[test]
fn boolean_variables_take_the_documented_words() {
    for (k, v) in [
        ("TEXMAP_VALIDATION", "maybe"),
        ("TEXMAP_VALIDATION", "2"),
        ("TEXMAP_TIMESTAMPS", "maybe"),
    ] {
        let o = cmd(&["info"]).env(k, v).output().unwrap();
        assert_exit(&o, 2, &format!("{k}=\"{v}\""));
    }
    for v in ["on", "OFF", "yes", "0"] {
        let o = cmd(&["conformance", "--list", "--filter", "mip/1x1"])
            .env("TEXMAP_TIMESTAMPS", v)
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(0), "{v}: {}", stderr(&o));
    }
}

/// A JPEG (or PNG) cut short is an error naming the file, not an image with grey rows.
#[test]
fn a_truncated_image_is_an_error() {
    let d = temp("truncated");
    let mut jpeg = Vec::new();
    let img = image::RgbImage::from_fn(64, 64, |x, y| {
        image::Rgb([(x * 4) as u8, (y * 4) as u8, 90])
    });
    image::DynamicImage::ImageRgb8(img.clone())
        .write_to(
            &mut std::io::Cursor::new(&mut jpeg),
            image::ImageFormat::Jpeg,
        )
        .unwrap();
    let mut png = Vec::new();
    image::DynamicImage::ImageRgb8(img)
        .write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
        .unwrap();
    let whole = d.join("whole.jpg");
    std::fs::write(&whole, &jpeg).unwrap();
    let mut files = vec![
        ("cut.jpg", jpeg[..jpeg.len() / 2].to_vec()),
        ("cut.png", png[..png.len() / 2].to_vec()),
    ];
    // A real photograph too, where one is installed.
    if let Ok(earth) = std::fs::read("/usr/share/xplanet/images/earth.jpg") {
        files.push(("earth-cut.jpg", earth[..earth.len() * 3 / 4].to_vec()));
    }
    for (name, bytes) in files {
        let p = d.join(name);
        std::fs::write(&p, bytes).unwrap();
        let o = texmap(&["compare", s(&p), s(&whole)]);
        assert_exit(&o, 1, s(&p));
    }
    let o = texmap(&["compare", s(&whole), s(&whole)]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
}

/// Every command that writes a file creates the folder it goes into (`render` and `sample` did,
/// `noise` said "cannot write" for the same path).
#[test]
fn outputs_go_into_new_folders() {
    let d = temp("newdir");
    for (i, args) in [
        &["noise", "--kind", "perlin", "--size", "8x8", "-o"][..],
        &["sample", "procedural:checker", "--size", "8x8", "-o"][..],
        &["render", "sphere:8,8", "--size", "8x8", "-o"][..],
    ]
    .into_iter()
    .enumerate()
    {
        let out = d.join(format!("a{i}/b/out.png"));
        let mut a = args.to_vec();
        a.push(s(&out));
        let o = texmap(&a);
        assert!(o.status.success(), "{args:?}: {}", stderr(&o));
        assert!(out.is_file(), "{args:?}: no {}", out.display());
    }
}
