//! Two drivers on one machine: lavapipe and SwiftShader (tools/setup.sh installs both). Device
//! listing, `--device` selection, and one conformance report over every device. These tests
//! need SwiftShader and fail, saying how to install it, where it is absent.

mod common;

use common::{output_text, temp_dir, texmap, texmap_env};
use serde_json::Value;

const SETUP_HINT: &str =
    "SwiftShader is not installed: run tools/setup.sh (as root or with sudo); \
     it extracts libvk_swiftshader.so from Debian's chromium-common and registers it with the \
     Vulkan loader (/etc/vulkan/icd.d/texmap_swiftshader_icd.json)";

/// `texmap info --json`'s device list, with SwiftShader and lavapipe in it (else the test fails
/// with how to install SwiftShader).
fn devices() -> Vec<Value> {
    let o = texmap(&["--validation", "info", "--json"]);
    assert_eq!(o.status.code(), Some(0), "{}", output_text(&o));
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    let list = v["devices"].as_array().expect("a device list").clone();
    let has = |id: &str| list.iter().any(|d| d["driver_id_name"] == id);
    assert!(
        has("GOOGLE_SWIFTSHADER"),
        "{SETUP_HINT}; devices: {list:#?}"
    );
    assert!(
        has("MESA_LLVMPIPE"),
        "lavapipe is missing: run tools/setup.sh (mesa-vulkan-drivers)"
    );
    list
}

fn by_driver<'a>(list: &'a [Value], id: &str) -> &'a Value {
    list.iter().find(|d| d["driver_id_name"] == id).unwrap()
}

#[test]
fn info_lists_both_drivers_with_their_limits_and_lavapipe_is_the_default() {
    let list = devices();
    let ss = by_driver(&list, "GOOGLE_SWIFTSHADER");
    let lvp = by_driver(&list, "MESA_LLVMPIPE");
    assert_eq!(lvp["default"], true, "{lvp:#}");
    assert_eq!(lvp["selected"], true);
    assert_eq!(ss["default"], false);
    for (d, sub_pixel) in [(ss, 4), (lvp, 8)] {
        let info = &d["info"];
        assert_eq!(info["sub_pixel_precision_bits"], sub_pixel, "{}", d["name"]);
        for limit in [
            "sub_texel_precision_bits",
            "mipmap_precision_bits",
            "viewport_sub_pixel_bits",
            "max_image_dimension_3d",
            "max_sampler_lod_bias",
            "max_sampler_anisotropy_limit",
        ] {
            assert!(info[limit].is_number(), "{}: {limit}", d["name"]);
        }
        assert!(
            info["features"].as_array().is_some_and(|f| f.len() > 10),
            "{}: every known feature",
            d["name"]
        );
        assert!(!info["conformance_version"].as_str().unwrap().is_empty());
    }
    // The raw VkDriverId, which the per-driver tolerance policy keys on.
    assert_eq!(ss["driver_id"], 10, "VK_DRIVER_ID_GOOGLE_SWIFTSHADER");
    assert_eq!(lvp["driver_id"], 13, "VK_DRIVER_ID_MESA_LLVMPIPE");
    assert_eq!(ss["info"]["driver_id"], 10);
    assert_eq!(lvp["info"]["driver_id"], 13);
    assert_eq!(ss["info"]["max_compute_work_group_invocations"], 256);
    assert_eq!(ss["driver_name"], "SwiftShader driver");
    // Listed whether usable or not; when refused, with why.
    let refused = ss["refused"].as_str();
    if let Some(why) = refused {
        assert!(why.contains("shaderInt64"), "{why}");
    }

    let o = texmap(&["info"]);
    assert_eq!(o.status.code(), Some(0), "{}", output_text(&o));
    let text = String::from_utf8_lossy(&o.stdout);
    let line = |needle: &str| {
        text.lines()
            .find(|l| l.trim_start().starts_with('#') && l.contains(needle))
            .unwrap_or_else(|| panic!("a device line with {needle}: {text}"))
            .to_string()
    };
    let ss_line = line("SwiftShader Device");
    let lvp_line = line("llvmpipe");
    assert!(lvp_line.contains("*>"), "default and picked: {lvp_line}");
    assert!(!ss_line.contains('*'), "{ss_line}");
    assert!(ss_line.contains("GOOGLE_SWIFTSHADER"), "{ss_line}");
    if let Some(why) = refused {
        assert!(ss_line.contains(&format!("unusable: {why}")), "{ss_line}");
    }
}

#[test]
fn device_picks_by_name_or_driver_name_and_refuses_what_is_not_one_device() {
    let list = devices();
    let ss = by_driver(&list, "GOOGLE_SWIFTSHADER");
    // Any case, device or driver name.
    for f in ["LLVMPIPE", "llvmpipe (LLVM"] {
        let o = texmap(&["info", "--json", "--device", f]);
        assert_eq!(o.status.code(), Some(0), "{f}: {}", output_text(&o));
        let v: Value = serde_json::from_slice(&o.stdout).unwrap();
        assert_eq!(v["device"]["driver_id_name"], "MESA_LLVMPIPE", "{f}");
    }
    for f in ["swiftshader", "SwiftShader driver", "subzero"] {
        let o = texmap_env(&[("TEXMAP_DEVICE", f)], &["info", "--json"]);
        match ss["refused"].as_str() {
            // Until shaderInt64 is optional: a runtime refusal naming the device and why.
            Some(why) => {
                assert_eq!(o.status.code(), Some(1), "{f}: {}", output_text(&o));
                let err = output_text(&o);
                assert!(
                    err.contains("SwiftShader") && err.contains(why),
                    "{f}: {err}"
                );
            }
            None => {
                assert_eq!(o.status.code(), Some(0), "{f}: {}", output_text(&o));
                let v: Value = serde_json::from_slice(&o.stdout).unwrap();
                assert_eq!(v["device"]["driver_id_name"], "GOOGLE_SWIFTSHADER", "{f}");
            }
        }
    }
    // No device, or two: bad usage that lists the devices.
    for (f, want) in [
        ("no-such-gpu-xyz", "matches no Vulkan device"),
        ("e", "matches 2 devices"),
        ("all", "matches no Vulkan device"),
    ] {
        let o = texmap(&["info", "--device", f]);
        let err = output_text(&o);
        assert_eq!(o.status.code(), Some(2), "{f}: {err}");
        assert!(err.contains(want), "{f}: {err}");
        assert!(
            err.contains("SwiftShader Device") && err.contains("llvmpipe"),
            "{f}: lists the devices: {err}"
        );
        assert!(!err.contains("panicked"), "{err}");
        if f == "all" {
            assert!(err.contains("for `texmap conformance`"), "{err}");
        }
    }
}

#[test]
fn conformance_on_every_device_writes_one_report() {
    let list = devices();
    let ss_refused = by_driver(&list, "GOOGLE_SWIFTSHADER")["refused"]
        .as_str()
        .map(str::to_string);
    let d = temp_dir("drivers-conformance");
    let report = d.join("report");
    let junit = d.join("junit.xml");
    let o = texmap(&[
        "--validation",
        "conformance",
        "--device",
        "all",
        "--filter",
        "procedural/checkerboard/1x1",
        "--report",
        report.to_str().unwrap(),
        "--junit",
        junit.to_str().unwrap(),
        "--html",
    ]);
    let text = output_text(&o);
    assert!(!text.contains("panicked"), "{text}");
    let json: Value =
        serde_json::from_str(&std::fs::read_to_string(report.join("report.json")).unwrap())
            .unwrap();
    let runs = json["devices"].as_array().expect("per-device results");
    assert_eq!(runs.len(), list.len(), "{json:#}");
    let run = |label: &str| {
        runs.iter()
            .find(|r| r["label"] == label)
            .unwrap_or_else(|| panic!("a run labelled {label}: {json:#}"))
    };
    let lvp = run("llvmpipe");
    let ss = run("swiftshader-driver");
    assert_eq!(lvp["summary"]["passed"], 1, "{lvp:#}");
    assert_eq!(lvp["device"]["driver_id_name"], "MESA_LLVMPIPE");
    match &ss_refused {
        // A device that cannot run is its own named failure, and the run fails.
        Some(why) => {
            assert!(
                ss["error"].as_str().unwrap().contains(why.as_str()),
                "{ss:#}"
            );
            assert_eq!(ss["cases"][0]["name"], "device/open");
            assert_eq!(ss["cases"][0]["verdict"], "fail");
            assert_eq!(o.status.code(), Some(1), "{text}");
            assert!(text.contains("FAIL swiftshader-driver"), "{text}");
        }
        None => {
            assert!(ss["error"].is_null(), "{ss:#}");
            assert_eq!(ss["cases"][0]["name"], "procedural/checkerboard/1x1");
        }
    }

    // JUnit: a suite per device, the device's label first in every class name.
    let xml = std::fs::read_to_string(&junit).unwrap();
    let doc = roxmltree::Document::parse(&xml).expect("JUnit parses");
    let suites = doc
        .descendants()
        .filter(|n| n.has_tag_name("testsuite"))
        .count();
    assert_eq!(suites, runs.len(), "{xml}");
    let classes: Vec<&str> = doc
        .descendants()
        .filter(|n| n.has_tag_name("testcase"))
        .map(|n| n.attribute("classname").unwrap())
        .collect();
    assert!(
        classes.contains(&"llvmpipe.procedural.checkerboard"),
        "{xml}"
    );
    assert!(
        classes.iter().any(|c| c.starts_with("swiftshader-driver.")),
        "{xml}"
    );

    // HTML: a verdict column per device.
    let html = std::fs::read_to_string(report.join("index.html")).unwrap();
    for label in ["llvmpipe", "swiftshader-driver"] {
        assert!(html.contains(&format!(">{label}</th>")), "{label}: {html}");
    }

    // A list names the same devices; an item that names none is bad usage before anything runs.
    let o = texmap(&[
        "conformance",
        "--device",
        "llvmpipe,swiftshader",
        "--filter",
        "procedural/checkerboard/1x1",
        "--report",
        report.to_str().unwrap(),
    ]);
    let json: Value =
        serde_json::from_str(&std::fs::read_to_string(report.join("report.json")).unwrap())
            .unwrap();
    let labels: Vec<&str> = json["devices"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["label"].as_str().unwrap())
        .collect();
    assert_eq!(
        labels,
        ["llvmpipe", "swiftshader-driver"],
        "{}",
        output_text(&o)
    );
    let o = texmap(&[
        "conformance",
        "--device",
        "llvmpipe,no-such-gpu",
        "--filter",
        "procedural/checkerboard/1x1",
        "--report",
        report.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", output_text(&o));
    assert!(
        output_text(&o).contains("\"no-such-gpu\""),
        "{}",
        output_text(&o)
    );
    std::fs::remove_dir_all(d).ok();
}

/// tools/setup.sh run again on a set-up machine changes nothing, and `--check` says all is
/// there. (The install itself is not run by a test: it downloads 32 MB.)
#[test]
fn setup_is_idempotent_once_everything_is_installed() {
    devices();
    let lib = std::path::Path::new("/usr/local/lib/texmap/swiftshader/libvk_swiftshader.so");
    let manifest = std::path::Path::new("/etc/vulkan/icd.d/texmap_swiftshader_icd.json");
    let stamp = |p: &std::path::Path| {
        std::fs::metadata(p)
            .and_then(|m| m.modified())
            .unwrap_or_else(|e| panic!("{}: {e}; {SETUP_HINT}", p.display()))
    };
    let before = (stamp(lib), stamp(manifest));
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/tools/setup.sh");
    for args in [&[][..], &[][..], &["--check"][..]] {
        let o = std::process::Command::new(script)
            .args(args)
            .output()
            .unwrap();
        let text = output_text(&o);
        assert_eq!(o.status.code(), Some(0), "setup.sh {args:?}: {text}");
        assert!(text.contains("SwiftShader registered"), "{text}");
        assert!(
            !text.contains("installing") && !text.contains("fetching"),
            "{text}"
        );
    }
    assert_eq!((stamp(lib), stamp(manifest)), before, "nothing rewritten");
    let o = std::process::Command::new(script)
        .arg("--frobnicate")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", output_text(&o));
    let manifest_text = std::fs::read_to_string(manifest).unwrap();
    // chromium-common's own manifest, its relative library_path made absolute.
    let manifest: Value = serde_json::from_str(&manifest_text).expect("the manifest parses");
    assert_eq!(
        manifest["ICD"]["library_path"],
        lib.display().to_string(),
        "{manifest_text}"
    );
    assert!(
        manifest["ICD"]["api_version"].is_string(),
        "{manifest_text}"
    );
}

/// SwiftShader snaps vertices to 1/16 pixel (`subPixelPrecisionBits` 4), texmap to 1/256. For
/// the driver-oracle comparison every backend then takes records snapped to the device's 1/16
/// grid, which its rasterizer keeps as given: coverage and ids agree exactly again (on
/// unsnapped records 34 of `render --compare`'s 2304 ids differed). lavapipe's 8 bits are
/// texmap's own, so nothing changes there.
#[test]
fn the_raster_oracle_snaps_to_the_devices_sub_pixel_bits() {
    let list = devices();
    let ss = by_driver(&list, "GOOGLE_SWIFTSHADER");
    assert_eq!(ss["info"]["sub_pixel_precision_bits"], 4, "{ss:#}");
    for device in ["swiftshader", "llvmpipe"] {
        let o = texmap(&[
            "--device",
            device,
            "render",
            "sphere:32,16",
            "--size",
            "64x36",
            "--texture",
            "procedural:uv-grid",
            "--mapping",
            "sphere",
            "--backend",
            "gpu,cpu,driver",
            "--compare",
            "-o",
            temp_dir("drivers-snap").join("f.png").to_str().unwrap(),
        ]);
        let text = output_text(&o);
        assert_eq!(o.status.code(), Some(0), "{device}: {text}");
        assert!(!text.contains("FAIL"), "{device}: {text}");
        assert!(text.contains("driver vs cpu:"), "{device}: {text}");
    }
    // The registry's driver raster cases, the slivers and huge triangles among them, on
    // SwiftShader's grid: ids exact, said in the notes.
    let d = temp_dir("drivers-snap-conf");
    let o = texmap(&[
        "--device",
        "swiftshader",
        "conformance",
        "--filter",
        "raster/driver/screen/*",
        "--report",
        d.to_str().unwrap(),
    ]);
    let text = output_text(&o);
    assert_eq!(o.status.code(), Some(0), "{text}");
    // `--device` picks the one device the suite runs on (it once ran on the default).
    let head = std::fs::read_to_string(d.join("report.txt")).unwrap();
    assert!(
        head.lines().next().unwrap().contains("SwiftShader"),
        "{head}"
    );
    let json = std::fs::read_to_string(d.join("report.json")).unwrap();
    assert!(
        json.contains("vertices snapped to 1/16 pixel, the device's subPixelPrecisionBits (4)"),
        "{json}"
    );
}

/// `texmap info --json` names the 64-bit integer shader variant of every usable device and of
/// the opened one: SwiftShader lacks `shaderInt64`, so it runs the 32-bit words; lavapipe the
/// 64-bit variant, or the 32-bit one with those features disabled.
#[test]
fn info_json_names_each_devices_shader_variant() {
    let list = devices();
    let ss = by_driver(&list, "GOOGLE_SWIFTSHADER");
    let lvp = by_driver(&list, "MESA_LLVMPIPE");
    assert_eq!(ss["shader_variant"]["INT64"], 0, "{ss:#}");
    assert_eq!(ss["shader_variant"]["INT64_ATOMICS"], 0);
    assert_eq!(lvp["shader_variant"]["INT64"], 1, "{lvp:#}");
    assert_eq!(lvp["shader_variant"]["INT64_ATOMICS"], 1);
    for (device, int64) in [("swiftshader", 0), ("llvmpipe", 1)] {
        let o = texmap(&["--device", device, "info", "--json"]);
        assert_eq!(o.status.code(), Some(0), "{}", output_text(&o));
        let v: Value = serde_json::from_slice(&o.stdout).unwrap();
        assert_eq!(v["device"]["shader_variant"]["INT64"], int64, "{device}");
    }
    let o = texmap_env(
        &[(
            "TEXMAP_DISABLE_FEATURES",
            "shaderInt64,shaderBufferInt64Atomics,shaderSharedInt64Atomics",
        )],
        &["--device", "llvmpipe", "info", "--json"],
    );
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["device"]["shader_variant"]["INT64"], 0, "{v:#}");
    assert!(v["device"]["shader_variant"]["name"]
        .as_str()
        .unwrap()
        .contains("32-bit"));
}

/// Writes `text` as a points file in a fresh folder named for `what`.
fn points_file(what: &str, text: &str) -> (std::path::PathBuf, std::path::PathBuf) {
    let d = temp_dir(what);
    let p = d.join("points.txt");
    std::fs::write(&p, text).unwrap();
    (d, p)
}

/// `sample --compare --device llvmpipe,swiftshader` holds both drivers' VkSamplers against the
/// reference and each other at the same points, and finds a real difference: SwiftShader's
/// 16-bit path truncates `u = 0.1574857` on 127 texels (position 20.00068) to texel 19, where
/// lavapipe and the reference read 20 (tools/swiftshader-expectations.txt). The pair's listing
/// names the point and both values, and the evidence holds each device's values and the masks.
#[test]
fn sample_across_devices_finds_swiftshaders_npot_truncation() {
    devices();
    let (d, pts) = points_file(
        "drivers-across-sample",
        "# the boundary point, then two far from any boundary\n0.1574857 0.5\n0.25 0.25\n0.6 0.3\n",
    );
    let ev = d.join("evidence");
    let o = texmap(&[
        "--validation",
        "--device",
        "llvmpipe,swiftshader",
        "sample",
        "procedural:texel-grid:127x9",
        "--filter",
        "nearest",
        "--points",
        pts.to_str().unwrap(),
        "--compare",
        "--evidence",
        ev.to_str().unwrap(),
    ]);
    let text = output_text(&o);
    // SwiftShader fails its bounds there: the run fails, naming which device.
    assert_eq!(o.status.code(), Some(1), "{text}");
    assert!(
        text.contains("llvmpipe driver vs cpu (bounds): PASS"),
        "{text}"
    );
    assert!(
        text.contains("swiftshader-driver driver vs cpu (bounds): FAIL"),
        "{text}"
    );
    assert!(
        text.contains("llvmpipe vs swiftshader-driver: 1 of 3 samples differ"),
        "{text}"
    );
    assert!(text.contains("#0 (0.1574857, 0.5)"), "{text}");
    // Texel 20's and texel 19's red channels (the texel grid's x ramp) are not the same.
    let listing = std::fs::read_to_string(ev.join("llvmpipe-vs-swiftshader-driver.txt")).unwrap();
    assert_eq!(listing.lines().count(), 1, "{listing}");
    for f in [
        "reference.png",
        "llvmpipe.png",
        "llvmpipe.txt",
        "swiftshader-driver.txt",
        "swiftshader-driver-vs-reference-mask.png",
        "llvmpipe-vs-swiftshader-driver-mask.png",
        "summary.txt",
    ] {
        assert!(ev.join(f).is_file(), "{f} in {}", ev.display());
    }
    let lvp = std::fs::read_to_string(ev.join("llvmpipe.txt")).unwrap();
    let ss = std::fs::read_to_string(ev.join("swiftshader-driver.txt")).unwrap();
    assert_ne!(lvp.lines().next(), ss.lines().next());
    assert_eq!(
        lvp.lines().nth(1),
        ss.lines().nth(1),
        "agree off the boundary"
    );

    // Off every boundary and with a border (SwiftShader's f32 path) they agree exactly.
    let o = texmap(&[
        "--device",
        "llvmpipe,swiftshader",
        "sample",
        "procedural:texel-grid:127x9",
        "--filter",
        "nearest",
        "--wrap",
        "clamp-to-border",
        "--points",
        pts.to_str().unwrap(),
        "--compare",
        "--evidence",
        ev.to_str().unwrap(),
    ]);
    let text = output_text(&o);
    assert_eq!(o.status.code(), Some(0), "{text}");
    assert!(text.contains("0 of 3 samples differ"), "{text}");
    std::fs::remove_dir_all(d).ok();
}

/// `volume --compare` over every device: a trilinear slice through an RGBA8 volume, each
/// device within its bounds, the pair's differences counted; and the flags a cross-device run
/// cannot take are bad usage naming why.
#[test]
fn volume_across_devices_and_what_a_device_list_refuses() {
    devices();
    let d = temp_dir("drivers-across-volume");
    let ev = d.join("evidence");
    let o = texmap(&[
        "--device",
        "all",
        "volume",
        "procedural:rgb-cube",
        "--dims",
        "17x9x5",
        "--format",
        "rgba8",
        "--slice",
        "z=2",
        "--compare",
        "--evidence",
        ev.to_str().unwrap(),
    ]);
    let text = output_text(&o);
    assert_eq!(o.status.code(), Some(0), "{text}");
    assert!(
        text.contains("swiftshader-driver driver vs cpu (bounds): PASS"),
        "{text}"
    );
    assert!(
        text.contains("llvmpipe driver vs cpu (bounds): PASS"),
        "{text}"
    );
    assert!(text.contains("samples differ"), "{text}");
    assert!(ev.join("swiftshader-driver.png").is_file());
    for (args, want) in [
        (
            &[
                "--device",
                "llvmpipe,swiftshader",
                "sample",
                "procedural:checker",
                "--size",
                "8x8",
                "-o",
                "x.png",
            ][..],
            "needs --compare",
        ),
        (
            &[
                "--device",
                "llvmpipe,swiftshader",
                "sample",
                "procedural:checker",
                "--compare",
                "--backend",
                "gpu,driver",
            ][..],
            "driver oracles",
        ),
        (
            &[
                "--device",
                "llvmpipe,swiftshader",
                "sample",
                "procedural:checker",
                "--compare",
                "-o",
                "x.png",
            ][..],
            "-o and --golden take one device",
        ),
        (
            &[
                "--device",
                "llvmpipe,llvmpipe",
                "sample",
                "procedural:checker",
                "--compare",
            ][..],
            "at least two",
        ),
        (
            &[
                "--device",
                "llvmpipe,swiftshader",
                "sample",
                "procedural:checker",
                "--compare",
                "--mipmap",
                "linear",
            ][..],
            "across levels give one device",
        ),
        (
            &[
                "--device",
                "llvmpipe,no-such-gpu",
                "volume",
                "procedural:checker",
                "--dims",
                "4x4x4",
                "--slice",
                "z=1",
                "--compare",
            ][..],
            "\"no-such-gpu\"",
        ),
    ] {
        let o = texmap(args);
        let text = output_text(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {text}");
        assert!(text.contains(want), "{args:?}: {text}");
    }
    std::fs::remove_dir_all(d).ok();
}

/// A device at Vulkan's minimum `maxComputeWorkGroupInvocations` (128), simulated with
/// `TEXMAP_MAX_WORKGROUP_INVOCATIONS`: `procedural.comp`'s 16 x 16 workgroups become 8 x 8
/// (`LOCAL_SIDE_2D`) and the fused mip step's tiles shrink, so every shader passes
/// `texmap shaders` and the cases give the same bit-exact results, on both drivers.
#[test]
fn a_128_invocation_device_specialises_the_256_invocation_shaders() {
    devices();
    let env = [("TEXMAP_MAX_WORKGROUP_INVOCATIONS", "128")];
    for device in ["llvmpipe", "swiftshader"] {
        let o = texmap_env(&env, &["--device", device, "info", "--json"]);
        assert_eq!(o.status.code(), Some(0), "{}", output_text(&o));
        let v: Value = serde_json::from_slice(&o.stdout).unwrap();
        assert_eq!(v["device"]["max_compute_work_group_invocations"], 128);
        let o = texmap_env(&env, &["--validation", "--device", device, "shaders"]);
        assert_eq!(o.status.code(), Some(0), "{device}: {}", output_text(&o));
        let d = temp_dir("drivers-wg128");
        let o = texmap_env(
            &env,
            &[
                "--validation",
                "--device",
                device,
                "conformance",
                "--filter",
                "procedural/*",
                "--report",
                d.to_str().unwrap(),
            ],
        );
        let text = output_text(&o);
        assert_eq!(o.status.code(), Some(0), "{device}: {text}");
        assert!(text.contains("0 failed"), "{device}: {text}");
        // Without the variable the device's own 256 (SwiftShader) or 1024 (lavapipe) stays.
        let o = texmap(&["--device", device, "info", "--json"]);
        let v: Value = serde_json::from_slice(&o.stdout).unwrap();
        assert!(
            v["device"]["max_compute_work_group_invocations"]
                .as_u64()
                .unwrap()
                >= 256
        );
        std::fs::remove_dir_all(d).ok();
    }
    let o = texmap_env(&[("TEXMAP_MAX_WORKGROUP_INVOCATIONS", "lots")], &["info"]);
    let text = output_text(&o);
    assert_eq!(o.status.code(), Some(2), "{text}");
    assert!(
        text.contains("TEXMAP_MAX_WORKGROUP_INVOCATIONS=\"lots\"") && !text.contains("panicked"),
        "{text}"
    );
}

/// The probes behind the README's Drivers table, on both drivers: the mip lerp weight's grid
/// (lavapipe's 8-bit blend on rgba8, SwiftShader's truncated 16-bit weights), the anisotropic
/// distances reported, and SwiftShader's large-coordinate overflow an expected failure only
/// where its expectations say so.
#[test]
fn the_probes_measure_each_drivers_freedom() {
    devices();
    for (device, expectations, lerp) in [
        (
            "llvmpipe",
            "tools/lavapipe-expectations.txt",
            "8 bits (step 3.921568e-3)",
        ),
        (
            "swiftshader",
            "tools/swiftshader-expectations.txt",
            "16 bits (step 1.531839e-5), truncated",
        ),
    ] {
        let d = temp_dir("drivers-probes");
        let exp = concat!(env!("CARGO_MANIFEST_DIR"), "/").to_string() + expectations;
        let o = texmap(&[
            "--validation",
            "--device",
            device,
            "conformance",
            "--filter",
            "probes/",
            "--expectations",
            &exp,
            "--strict",
            "--report",
            d.to_str().unwrap(),
        ]);
        let text = output_text(&o);
        assert_eq!(o.status.code(), Some(0), "{device}: {text}");
        let report = std::fs::read_to_string(d.join("report.txt")).unwrap();
        assert!(report.contains(lerp), "{device}: {report}");
        assert!(
            report.contains("ratio 8: anisotropic max"),
            "{device}: {report}"
        );
        let expected = if device == "swiftshader" { 2 } else { 0 };
        assert!(
            text.contains(&format!("({expected} expected failures")),
            "{device}: {text}"
        );
        std::fs::remove_dir_all(d).ok();
    }
}
