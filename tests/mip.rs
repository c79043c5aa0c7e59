//! Mip chain generation: the registry's mip cases (GPU against the CPU reference, the driver's
//! blit chain on power-of-two extents) with the validation layer on, the banded path, and
//! checks that a wrong result fails the comparison.

mod common;

use texmap::cases::CaseResult;
use texmap::compare::{compare, Tolerance};
use texmap::gpu::ops::mip::{generate, generate_with, MipOptions};
use texmap::pair::mip::{check_chain, level_field, random_base};
use texmap::params::mip::{full_levels, Level};
use texmap::reference::mip as reference;
use texmap::texture::Format;

#[test]
fn registry_cases_pass() {
    texmap::cases::assert_cases_pass(common::gpu(), "mip/");
    common::assert_no_validation_errors(common::gpu());
}

#[test]
fn a_wrong_unorm_level_fails() {
    let gpu = common::gpu();
    let base = random_base([37, 23, 1], Format::Rgba8).unwrap();
    let (mut got, ns) = generate(gpu, &base, 4).unwrap();
    assert!(ns > 0.0);
    let expected = reference::chain(&base, 4);
    got[2].data[5] ^= 1;
    let mut r = CaseResult::new();
    check_chain(&mut r, "gpu (one code flipped)", &got, &expected).unwrap();
    let failed: Vec<_> = r.checks.iter().filter(|c| !c.comparison.passed).collect();
    assert_eq!(failed.len(), 1, "only level 2 fails");
    assert_eq!(failed[0].comparison.over, 1);
    common::assert_no_validation_errors(gpu);
}

#[test]
fn a_wrong_float_level_fails_its_bound() {
    let gpu = common::gpu();
    let base = random_base([13, 6, 5], Format::Rgba32f).unwrap();
    let levels = full_levels(base.size);
    let (mut got, _) = generate(gpu, &base, levels).unwrap();
    let expected = reference::chain(&base, levels);
    // One ulp-scale change is allowed by the bound; 1e-4 is far outside it.
    let v = f32::from_le_bytes(got[1].data[0..4].try_into().unwrap()) + 1e-4;
    got[1].data[0..4].copy_from_slice(&v.to_le_bytes());
    let mut r = CaseResult::new();
    check_chain(&mut r, "gpu (one value moved)", &got, &expected).unwrap();
    // Level 1 fails at that one texel; level 2 is then held to the reference's step from the
    // moved level 1, so it may fail too (each level is checked against its own input).
    let c = &r.checks[0].comparison;
    assert!(!c.passed && c.over == 1, "{c}");
}

#[test]
fn a_wrong_srgb_level_fails() {
    let gpu = common::gpu();
    let base = random_base([64, 64, 1], Format::Rgba8Srgb).unwrap();
    let (mut got, _) = generate(gpu, &base, 3).unwrap();
    let expected = reference::chain(&base, 3);
    got[1].data[0] = got[1].data[0].wrapping_add(2);
    let mut r = CaseResult::new();
    check_chain(&mut r, "gpu (two codes off)", &got, &expected).unwrap();
    assert!(!r.checks[0].comparison.passed);
}

#[test]
fn banded_steps_match_whole_steps() {
    // A binding limit of 8 KiB forces every large step into bands of rows (2D) or slices (3D)
    // (on buffers: the image chain has no bands).
    let gpu = common::gpu();
    let opts = MipOptions {
        max_binding: Some(8192),
        images: false,
        ..MipOptions::default()
    };
    for (size, format) in [
        ([256, 37, 1], Format::Rgba8),
        ([61, 40, 1], Format::Rgba32f),
        ([16, 16, 21], Format::Rgba8),
        ([256, 64, 1], Format::Rgba8),
        ([32, 16, 16], Format::Rgba8),
    ] {
        let base = random_base(size, format).unwrap();
        let levels = full_levels(size);
        let (whole, _) = generate(gpu, &base, levels).unwrap();
        let (banded, _) = generate_with(gpu, &base, levels, &opts).unwrap();
        assert_eq!(whole, banded, "{size:?} {format}");
    }
    common::assert_no_validation_errors(gpu);
}

#[test]
fn the_u64_unorm_path_equals_the_exact_reference() {
    // Forced on small chains (odd, even and unit extents, every 8-bit format), and for real on
    // a step whose denominator product 257^3 takes 255 P past 2^32.
    let gpu = common::gpu();
    let wide = MipOptions {
        force_wide: true,
        ..MipOptions::default()
    };
    for (size, format) in [
        ([37, 23, 1], Format::Rgba8),
        ([37, 23, 1], Format::Rgba8Srgb),
        ([13, 6, 5], Format::R8),
        ([13, 6, 5], Format::Rgba8),
    ] {
        let base = random_base(size, format).unwrap();
        let levels = full_levels(size);
        let (got, _) = generate_with(gpu, &base, levels, &wide).unwrap();
        let (narrow, _) = generate(gpu, &base, levels).unwrap();
        assert_eq!(got, narrow, "{size:?} {format}");
    }
    let size = [257, 257, 257];
    assert!(!texmap::params::mip::unorm_fits_u32(size));
    let base = random_base(size, Format::R8).unwrap();
    let (got, _) = generate(gpu, &base, 2).unwrap();
    let expected = reference::downsample(&base);
    let c = compare(
        "r8 257^3 -> 128^3 (u64 sums) vs reference",
        &level_field(&got[1]),
        &level_field(&expected),
        &Tolerance::Exact,
    )
    .unwrap();
    assert!(c.passed, "{c}");
    common::assert_no_validation_errors(gpu);
}

#[test]
fn too_many_levels_are_refused_naming_the_maximum() {
    let gpu = common::gpu();
    let base = Level::new([4, 4, 1], Format::Rgba8, vec![0; 64]).unwrap();
    let e = generate(gpu, &base, 4).unwrap_err().to_string();
    assert!(e.contains("1..=3"), "{e}");
    assert!(generate(gpu, &base, 0).is_err());
}

#[test]
fn the_power_of_two_fast_path_equals_the_generic_path() {
    let gpu = common::gpu();
    let generic = MipOptions {
        vec4: false,
        ..MipOptions::default()
    };
    for size in [
        [64, 64, 1],
        [256, 8, 1],
        [48, 12, 1],
        [16, 4, 8],
        [32, 32, 32],
        // Rows of a partial last invocation (2 groups per invocation in 2D, 4 in volumes).
        [80, 16, 1],
        [48, 8, 8],
    ] {
        let base = random_base(size, Format::Rgba8).unwrap();
        let levels = full_levels(size);
        let (fast, _) = generate(gpu, &base, levels).unwrap();
        let chain = texmap::gpu::ops::mip::prepare(gpu, &base, levels, &MipOptions::default());
        assert!(
            chain.unwrap().base_from_image(),
            "{size:?}: FUSE2 from the packed base"
        );
        let (slow, _) = generate_with(gpu, &base, levels, &generic).unwrap();
        assert_eq!(fast, slow, "{size:?}");
        let unfused = MipOptions {
            fuse: false,
            ..MipOptions::default()
        };
        let (one_by_one, _) = generate_with(gpu, &base, levels, &unfused).unwrap();
        assert_eq!(fast, one_by_one, "{size:?} fused two levels per dispatch");
        // FUSE2's first step reads the base from a packed image by default; from its buffer
        // the same.
        let from_buffer = MipOptions {
            image_base: false,
            ..MipOptions::default()
        };
        let (buffered, _) = generate_with(gpu, &base, levels, &from_buffer).unwrap();
        assert_eq!(fast, buffered, "{size:?} FUSE2 from the base's buffer");
        assert_eq!(fast, reference::chain(&base, levels), "{size:?}");
    }
    common::assert_no_validation_errors(gpu);
}

#[test]
fn the_tiled_fused_path_equals_one_dispatch_per_level() {
    // Odd, even and unit extents, 2D and 3D: two levels per dispatch through shared memory
    // (mip_fused.comp) must give the same integers as one rounded step per level (mip.comp),
    // and as the reference. Bit for bit: both are the exact integer box.
    let gpu = common::gpu();
    let per_level = MipOptions {
        fuse: false,
        fuse_tiled: false,
        images: false,
        ..MipOptions::default()
    };
    let tiled = MipOptions {
        fuse: false,
        fuse_tiled: true,
        images: false,
        ..MipOptions::default()
    };
    for size in [
        [301, 157, 1],
        [67, 67, 35],
        [35, 67, 9],
        [64, 64, 1],
        [1, 7, 1],
        [255, 3, 1],
        [33, 1, 1],
        [16, 4, 8],
    ] {
        let base = random_base(size, Format::Rgba8).unwrap();
        let levels = full_levels(size);
        let a = texmap::gpu::ops::mip::prepare(gpu, &base, levels, &per_level).unwrap();
        let b = texmap::gpu::ops::mip::prepare(gpu, &base, levels, &tiled).unwrap();
        assert!(
            b.dispatches() < a.dispatches(),
            "{size:?}: the tiled path fuses"
        );
        a.run(gpu).unwrap();
        b.run(gpu).unwrap();
        let (one_by_one, fused) = (a.read(gpu).unwrap(), b.read(gpu).unwrap());
        assert_same_chain(&fused, &one_by_one, &format!("{size:?} fused vs per level"));
        let expected = reference::chain(&base, levels);
        assert_same_chain(&fused, &expected, &format!("{size:?} fused vs reference"));
    }
    common::assert_no_validation_errors(gpu);
}

#[test]
fn the_image_chain_equals_the_buffer_chain() {
    // RGBA8 chains FUSE2 does not take run on storage images (mip_image.comp), one dispatch
    // per level: odd, even and unit extents, 2D and 3D, rows whose width is no multiple of the
    // outputs per invocation. The same integers as the buffer steps (mip.comp, one per level)
    // and the reference, bit for bit: both are the exact integer box.
    let gpu = common::gpu();
    let buffers = MipOptions {
        fuse: false,
        fuse_tiled: false,
        images: false,
        ..MipOptions::default()
    };
    for size in [
        [301, 157, 1],
        [4095, 3, 1],
        [67, 67, 35],
        [35, 67, 9],
        [1, 7, 1],
        [255, 3, 1],
        [33, 1, 1],
        [17, 16, 1],
        [6, 10, 1],
        [16, 4, 7],
    ] {
        let base = random_base(size, Format::Rgba8).unwrap();
        let levels = full_levels(size);
        let (images, _) = generate_with(gpu, &base, levels, &MipOptions::default()).unwrap();
        let (per_level, _) = generate_with(gpu, &base, levels, &buffers).unwrap();
        assert_same_chain(&images, &per_level, &format!("{size:?} images vs buffers"));
        let expected = reference::chain(&base, levels);
        assert_same_chain(&images, &expected, &format!("{size:?} images vs reference"));
    }
    common::assert_no_validation_errors(gpu);
}

/// Bit-for-bit equality of two chains, naming the first differing level and byte (not the
/// whole chain: levels are large).
fn assert_same_chain(got: &[Level], want: &[Level], what: &str) {
    assert_eq!(got.len(), want.len(), "{what}: level count");
    for (k, (g, w)) in got.iter().zip(want).enumerate() {
        assert_eq!(g.size, w.size, "{what}: level {k} extent");
        if let Some(i) = g.data.iter().zip(&w.data).position(|(a, b)| a != b) {
            panic!(
                "{what}: level {k} {:?} differs first at byte {i} (texel {}): {} vs {}",
                g.size,
                i / 4,
                g.data[i],
                w.data[i]
            );
        }
    }
}

fn texmap_mip(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_texmap"))
        .arg("mip")
        .args(args)
        .arg("--validation")
        .env_remove("TEXMAP_DEVICE")
        .env_remove("TEXMAP_SHADER_DIR")
        .output()
        .expect("texmap runs")
}

#[test]
fn the_mip_command_writes_levels_and_verdicts() {
    let dir = std::env::temp_dir().join(format!("texmap-mip-cli-{}", std::process::id()));
    let d = dir.to_str().unwrap();
    let o = texmap_mip(&[
        "procedural:checker",
        "--dims",
        "37x23",
        "--out",
        d,
        "--compare",
    ]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{out}\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(out.starts_with("level 0 37x23\nlevel 1 18x11\n"), "{out}");
    assert!(
        out.contains("level 5 1x1\n") && out.contains("gpu vs cpu: PASS"),
        "{out}"
    );
    assert!(out.contains("driver vs cpu: PASS"), "{out}");
    for f in ["level-0.png", "level-5.png", "chain.png"] {
        assert!(dir.join(f).exists(), "{f}");
    }
    // A volume writes raw levels in the input's layout.
    let o = texmap_mip(&[
        "procedural:sphere",
        "--dims",
        "5x4x3",
        "--format",
        "r8",
        "--out",
        d,
        "--backend",
        "cpu",
    ]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert_eq!(
        String::from_utf8_lossy(&o.stdout),
        "level 0 5x4x3\nlevel 1 2x2x1\nlevel 2 1x1x1\n"
    );
    assert_eq!(std::fs::metadata(dir.join("level-1.raw")).unwrap().len(), 4);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_levels_exit_2_naming_the_maximum() {
    let d = std::env::temp_dir().join(format!("texmap-mip-bad-{}", std::process::id()));
    let d = d.to_str().unwrap();
    for levels in ["0", "8"] {
        let o = texmap_mip(&["procedural:checker", "--levels", levels, "--out", d]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert!(err.contains("1..=7"), "{err}");
    }
    let o = texmap_mip(&["procedural:sphere", "--format", "r8", "--out", d]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--dims"));
}
