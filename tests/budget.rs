//! Every job is sized before it allocates: requests over `--memory-limit` or the device's
//! limits are refused at once, naming the input and the numbers (needed vs allowed); sizes
//! that are not sizes and counts without a bound are usage errors (exit 2).
//!
//! Exit codes: a request over the memory budget is a runtime refusal, exit 1 (as `sample`,
//! `noise` and `volume` have it); an extent over the CPU's or the device's limits and a count
//! over its documented maximum are bad usage, exit 2. Every child runs under an address-space
//! limit (`ulimit -v`) far below the jobs refused here, so "refused before it allocates" is
//! what is tested, not how long the refusal took.

mod common;

use std::process::{Command, Output};

use texmap::gpu::BufferDesc;

/// The address space of every child on a CPU device (`ulimit -v`, KiB): 1 GiB. `texmap info`
/// on lavapipe needs 384-448 MiB of it and a 64x64 `render --compare` under 512 MiB (measured
/// with [`CHILD_ENV`]'s one malloc arena and two lavapipe threads, which keep the figure the
/// same on any core count: each further arena reserves 64 MiB, each thread its stack); the
/// smallest job refused here, 10M faces of a sphere, took 1.7 GB before it was sized first. A
/// job that allocated before its check dies of "memory allocation failed" (SIGABRT) or fails
/// to allocate, instead of being refused.
const ADDRESS_SPACE_KIB: u64 = 1 << 20;

/// The environment that keeps the children's address space independent of the machine.
const CHILD_ENV: [(&str, &str); 2] = [("MALLOC_ARENA_MAX", "1"), ("LP_NUM_THREADS", "2")];

/// Whether the children run under [`ADDRESS_SPACE_KIB`]: on a CPU device only. A discrete
/// GPU's driver reserves address space for the device's memory (tens of GiB on some), so a
/// limit there measures the driver, not the job.
fn address_limited() -> bool {
    static LIMITED: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *LIMITED.get_or_init(|| {
        let o = Command::new(env!("CARGO_BIN_EXE_texmap"))
            .args(["info", "--json"])
            .env_remove("TEXMAP_DEVICE")
            .output()
            .expect("texmap runs");
        let info: serde_json::Value = serde_json::from_slice(&o.stdout).expect("info --json");
        let cpu = info["device"]["device_type"]
            .as_str()
            .is_some_and(|t| t.eq_ignore_ascii_case("cpu"));
        if !cpu {
            eprintln!("no address-space limit: the device is not a CPU device");
        }
        cpu
    })
}

/// `texmap ARGS` under [`ADDRESS_SPACE_KIB`] (on a CPU device), with `env` set.
fn texmap(args: &[&str], env: &[(&str, &str)]) -> Output {
    let limit = match address_limited() {
        true => format!("ulimit -v {ADDRESS_SPACE_KIB} && "),
        false => String::new(),
    };
    let mut c = Command::new("sh");
    c.arg("-c")
        .arg(format!("{limit}exec \"$0\" \"$@\""))
        .arg(env!("CARGO_BIN_EXE_texmap"))
        .args(args)
        .env_remove("TEXMAP_DEVICE")
        .env_remove("TEXMAP_SHADER_DIR")
        .env_remove("TEXMAP_MEMORY_LIMIT");
    for (k, v) in CHILD_ENV.iter().chain(env) {
        c.env(k, v);
    }
    c.output().expect("texmap runs")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Exit `code`, every needle in stderr, no panic, within the address space (refused before
/// it allocates).
fn assert_refused(args: &[&str], env: &[(&str, &str)], code: i32, needles: &[&str]) {
    let o = texmap(args, env);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(code), "{args:?}: {err}");
    for n in needles {
        assert!(err.contains(n), "{args:?}: expected {n:?} in: {err}");
    }
    assert!(!err.contains("panicked"), "{args:?}: {err}");
    assert!(!err.contains("memory allocation"), "{args:?}: {err}");
}

fn temp(tag: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("texmap-budget-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Sizes that round to no bytes, overflow or are fractions of a byte are refused by value
/// (the flag and the variable alike); small budgets print in bytes and KiB, not "0.0 MiB".
#[test]
fn memory_limits_parse_by_value_and_print_small_sizes() {
    for (flag, why) in [
        ("0.1", "less than one byte"),
        ("1e400G", "64-bit"),
        ("100.5", "fraction of a byte"),
        ("-1G", "positive"),
    ] {
        assert_refused(
            &[&format!("--memory-limit={flag}"), "info"],
            &[],
            2,
            &[&format!("{flag:?}"), why],
        );
    }
    assert_refused(
        &["info"],
        &[("TEXMAP_MEMORY_LIMIT", "0.1")],
        2,
        &["\"0.1\"", "less than one byte"],
    );
    let d = temp("small");
    let out = d.join("o.png");
    assert_refused(
        &[
            "--memory-limit",
            "512",
            "sample",
            "procedural:checker",
            "--backend",
            "cpu",
            "-o",
            out.to_str().unwrap(),
        ],
        &[],
        1,
        &["needs about", "budget of 512 bytes"],
    );
    assert_refused(
        &[
            "--memory-limit",
            "1.5K",
            "sample",
            "procedural:checker",
            "--backend",
            "cpu",
            "-o",
            out.to_str().unwrap(),
        ],
        &[],
        1,
        &["budget of 1.5 KiB"],
    );
}

/// Procedural textures and volumes are sized (the device's extent limit, the budget) before a
/// texel is made: a 32768^2 checker for `mip` ran 37 s and aborted, a 4096^3 solid volume for
/// `render` tried 256 GiB.
#[test]
fn procedural_inputs_are_sized_before_they_are_built() {
    let d = temp("procedural");
    let out = d.join("chain");
    let out = out.to_str().unwrap();
    let png = d.join("o.png");
    let png = png.to_str().unwrap();
    // Over the device's maxImageDimension2D (16384 on lavapipe, at most 32768 anywhere the
    // CPU accepts): bad usage.
    assert_refused(
        &[
            "mip",
            "procedural:checker",
            "--dims",
            "32769x16",
            "--out",
            out,
        ],
        &[],
        2,
        &["--dims", "32769"],
    );
    let o = texmap(&["info", "--json"], &[]);
    let info: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let max2d = info["device"]["max_image_dimension_2d"].as_u64().unwrap();
    if max2d < 32768 {
        assert_refused(
            &[
                "mip",
                "procedural:checker",
                "--dims",
                "32768x32768",
                "--out",
                out,
            ],
            &[],
            2,
            &["procedural:checker", "maxImageDimension2D", "32768"],
        );
    }
    // Over the budget, on every backend and with --compare.
    for backend in [
        &["--backend", "cpu"][..],
        &["--backend", "gpu"],
        &["--compare"],
    ] {
        let mut args = vec![
            "--memory-limit",
            "16M",
            "mip",
            "procedural:checker",
            "--dims",
            "2048x2048",
            "--out",
            out,
        ];
        args.extend_from_slice(backend);
        assert_refused(
            &args,
            &[],
            1,
            &["mip procedural:checker", "needs about", "16.0 MiB"],
        );
    }
    assert_refused(
        &[
            "--memory-limit",
            "64M",
            "mip",
            "procedural:random",
            "--dims",
            "512x512x512",
            "--format",
            "r8",
            "--backend",
            "cpu",
            "--out",
            out,
        ],
        &[],
        1,
        &["512x512x512", "needs about", "64.0 MiB"],
    );
    // 256 GiB of rgba8 voxels: over any budget.
    assert_refused(
        &[
            "render",
            "plane",
            "--mapping",
            "solid",
            "--texture",
            "procedural:random",
            "--dims",
            "4096x4096x4096",
            "--backend",
            "cpu",
            "-o",
            png,
        ],
        &[],
        1,
        &["render of plane", "needs about 256.0 GiB"],
    );
    assert!(!std::path::Path::new(png).exists(), "nothing written");
    // A job that fits runs under a small budget, --compare included.
    let o = texmap(
        &[
            "--memory-limit",
            "16M",
            "mip",
            "procedural:checker",
            "--dims",
            "64x64",
            "--compare",
            "--out",
            out,
        ],
        &[],
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
}

/// An OBJ of `n` copies of one triangle covering a 512x512 screen (screen projection: pixels,
/// y down).
fn full_screen_obj(path: &std::path::Path, n: usize) {
    let mut text = String::from("v 0 0 0.5\nv 2000 0 0.5\nv 0 2000 0.5\n");
    text.push_str(&"f 1 2 3\n".repeat(n));
    std::fs::write(path, text).unwrap();
}

/// `render` sizes its mesh, records, work list and frames: 100k full-screen triangles under a
/// 64M budget reached 896 MB; the work list's pairs are counted (in u64) before the list is
/// built; 10M faces were refused only after 9.9 s and 1.7 GB.
#[test]
fn render_is_sized_before_it_allocates() {
    let d = temp("render");
    let png = d.join("o.png");
    let png = png.to_str().unwrap();
    let obj = d.join("full.obj");
    full_screen_obj(&obj, 100_000);
    let obj = obj.to_str().unwrap();
    let screen = ["--projection", "screen", "--size", "512x512"];
    for (limit, needles) in [
        // Refused by the first estimate (mesh, records, frames), before the mesh is built.
        ("64M", &["100000 triangles", "needs about", "64.0 MiB"][..]),
        // Passes that, refused by the exact work list after the setup: 64 tiles a record (not
        // split into sub-tiles: that would add 96M entries, over what a split may add).
        (
            "192M",
            &["6400000 (record, tile) pairs", "needs about", "192.0 MiB"],
        ),
    ] {
        let mut args = vec!["--memory-limit", limit, "render", obj, "-o", png];
        args.extend_from_slice(&screen);
        assert_refused(&args, &[], 1, needles);
    }
    // Within the limit a render of the same kind runs (fewer triangles: 100k full-screen
    // ones take minutes on a CPU device).
    let small = d.join("small.obj");
    full_screen_obj(&small, 100);
    let mut args = vec![
        "--memory-limit",
        "64M",
        "render",
        small.to_str().unwrap(),
        "-o",
        png,
    ];
    args.extend_from_slice(&screen);
    let o = texmap(&args, &[]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    // 10M faces of a built-in mesh, and 2M of an OBJ, counted before either is built: over
    // one storage buffer of 168-byte records for the driver (lavapipe's holds 128 MiB), over
    // the budget for the CPU; 50M over the GPU's records image.
    let o = texmap(&["info", "--json"], &[]);
    let info: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let range = info["device"]["max_storage_buffer_range"].as_u64().unwrap();
    if 10_002_432 * 168 > range {
        assert_refused(
            &[
                "render",
                "sphere:4096,1222",
                "--backend",
                "driver",
                "-o",
                png,
            ],
            &[],
            2,
            &[
                "sphere:4096,1222",
                "10002432 triangles",
                "maxStorageBufferRange",
            ],
        );
    }
    // The GPU's records image holds 16384 rows of 16384 texels on lavapipe, 12 a record.
    let most = 16384 * info["device"]["max_image_dimension_2d"].as_u64().unwrap() / 12;
    if 50_020_352 > most {
        assert_refused(
            &["render", "sphere:8192,3054", "-o", png],
            &[],
            2,
            &[
                "sphere:8192,3054",
                "50020352 triangles",
                "records the gpu backend holds",
            ],
        );
    }
    assert_refused(
        &[
            "--memory-limit",
            "1G",
            "render",
            "sphere:4096,1222",
            "--backend",
            "cpu",
            "-o",
            png,
        ],
        &[],
        1,
        &["10002432 triangles", "needs about"],
    );
    let big = d.join("big.obj");
    full_screen_obj(&big, 2_000_000);
    assert_refused(
        &[
            "--memory-limit",
            "128M",
            "render",
            big.to_str().unwrap(),
            "--backend",
            "cpu",
            "-o",
            png,
        ],
        &[],
        1,
        &["2000000 triangles", "needs about", "128.0 MiB"],
    );
}

/// Counts that repeat work have documented maxima: `--runs 4294967295` rendered until killed,
/// `--flake-retries 4294967295` wrapped to one try.
#[test]
fn repeat_counts_are_bounded() {
    let d = temp("counts");
    let png = d.join("o.png");
    let png = png.to_str().unwrap();
    assert_refused(
        &["render", "plane", "--runs", "4294967295", "-o", png],
        &[],
        2,
        &["--runs", "1..=1000"],
    );
    assert_refused(
        &["render", "plane", "--runs", "0", "-o", png],
        &[],
        2,
        &["--runs"],
    );
    assert_refused(
        &["bench", "--runs", "1001"],
        &[],
        2,
        &["--runs", "5..=1000"],
    );
    assert_refused(
        &[
            "conformance",
            "--filter",
            "mip/1x1/rgba8",
            "--flake-retries",
            "4294967295",
        ],
        &[],
        2,
        &["--flake-retries", "0..=100"],
    );
    assert_refused(
        &["render", "sphere:4097,8", "-o", png],
        &[],
        2,
        &["sphere:4097,8"],
    );
}

/// Conformance cases build their textures, volumes and work lists through the same checks: a
/// case over the budget fails with the numbers, and the run goes on to report it.
#[test]
fn conformance_cases_honour_the_memory_limit() {
    let d = temp("conformance");
    let o = texmap(
        &[
            "--memory-limit",
            "64K",
            "conformance",
            "--filter",
            "mip/256x256/rgba8",
            "--report",
            d.to_str().unwrap(),
        ],
        &[],
    );
    let text = format!("{}{}", String::from_utf8_lossy(&o.stdout), stderr(&o));
    assert_eq!(o.status.code(), Some(1), "{text}");
    assert!(
        text.contains("needs about") && text.contains("64.0 KiB"),
        "{text}"
    );
    assert!(!text.contains("panicked"), "{text}");
    assert!(!text.contains("memory allocation"), "{text}");
}

/// GPU memory is held against the budget by the live total, not per request: three 24 MiB
/// buffers each fit a 64 MiB budget alone, the third does not fit beside the first two, and
/// fits again once one is freed. (This test binary's own budget: the other tests here run
/// the CLI in child processes with their own.)
#[test]
fn device_memory_is_refused_by_the_live_total() {
    texmap::budget::set_host_limit(64 << 20);
    let gpu = common::gpu();
    if !gpu.info().memory_side().1 {
        // A discrete device's memory is held against its heap, which three buffers of 24 MiB
        // do not fill.
        eprintln!("skipped: {} is not a CPU device", gpu.info().name);
        return;
    }
    let base = texmap::budget::device_live();
    assert!(base < 16 << 20, "{base} bytes live before the test");
    let desc = |n: &str| BufferDesc::storage(n, 24 << 20);
    let a = gpu.create_buffer(&desc("a")).unwrap();
    let b = gpu.create_buffer(&desc("b")).unwrap();
    assert!(texmap::budget::device_live() >= base + (48 << 20));
    let e = gpu
        .create_buffer(&desc("c"))
        .err()
        .expect("refused")
        .to_string();
    assert!(
        e.contains("GPU memory for c") && e.contains("in use") && e.contains("64.0 MiB"),
        "{e}"
    );
    drop(a);
    let c = gpu.create_buffer(&desc("c")).unwrap();
    drop((b, c));
    assert_eq!(texmap::budget::device_live(), base);
    assert!(gpu.lost().is_none());
}
