//! The 32-bit shader variants (shaders/common/int64.glsl): a device opened with shaderInt64 and
//! the 64-bit atomics disabled runs them (asserted from the kernels' defines and SPIR-V, so a
//! variant silently not taken fails), they pass the GPU-vs-CPU comparisons (raster ids,
//! coverage and depth bit for bit, the mip box exactly, sampling within its bounds), and they
//! write the same bytes as the 64-bit variants the shared test GPU runs.

mod common;

use std::sync::OnceLock;

use texmap::gpu::ops::raster as raster_op;
use texmap::gpu::{Gpu, Int64Variant, Kernel, INT64_FEATURES};
use texmap::shader::spirv;

/// The wide GPU: the device that runs the 64-bit variants, so that the byte comparisons compare
/// two variants. The shared test GPU where it has every 64-bit feature (lavapipe); otherwise
/// (the shared one is SwiftShader, say) lavapipe opened by name.
fn wide() -> &'static Gpu {
    static GPU: OnceLock<Gpu> = OnceLock::new();
    let shared = common::gpu();
    if shared.info().int64_variant() == Int64Variant::WIDE {
        return shared;
    }
    GPU.get_or_init(|| {
        let gpu = Gpu::new(&texmap::gpu::GpuOptions {
            device: Some("llvmpipe".into()),
            validation: true,
            ..texmap::gpu::GpuOptions::from_env()
        })
        .unwrap_or_else(|e| {
            panic!(
                "{} lacks a 64-bit feature and lavapipe does not open ({e}): the byte \
                 comparisons need a device with every 64-bit feature",
                shared.info().name
            )
        });
        assert_eq!(
            gpu.info().int64_variant(),
            Int64Variant::WIDE,
            "{}",
            gpu.info().name
        );
        gpu
    })
}

/// The wide GPU's device opened again with [`INT64_FEATURES`] disabled (validation on).
fn narrow() -> &'static Gpu {
    static GPU: OnceLock<Gpu> = OnceLock::new();
    GPU.get_or_init(|| {
        let gpu = wide()
            .reopen_without(&INT64_FEATURES)
            .expect("the test device opens without its 64-bit features");
        assert_eq!(gpu.info().int64_variant(), Int64Variant::NARROW);
        assert!(gpu
            .info()
            .features
            .iter()
            .all(|f| { !INT64_FEATURES.contains(&f.name.as_str()) || !f.enabled }));
        gpu
    })
}

/// `a == b`, element for element; a failure names the first differing index and the count, not
/// the whole frame.
fn same<T: PartialEq + std::fmt::Debug>(a: &[T], b: &[T], what: &str) {
    assert_eq!(a.len(), b.len(), "{what}: lengths");
    let diff: Vec<usize> = (0..a.len()).filter(|&i| a[i] != b[i]).collect();
    if let Some(&i) = diff.first() {
        panic!(
            "{what}: {} of {} differ, the first at {i}: {:?} vs {:?}",
            diff.len(),
            a.len(),
            a[i],
            b[i]
        );
    }
}

fn capability_names(k: &Kernel) -> Vec<String> {
    spirv::capabilities(&k.shader().spirv)
        .into_iter()
        .map(spirv::capability_display)
        .collect()
}

fn define<'a>(k: &'a Kernel, name: &str) -> Option<&'a str> {
    k.shader()
        .defines
        .iter()
        .find(|(d, _)| d == name)
        .map(|(_, v)| v.as_str())
}

/// Every kernel of the narrow device is the 32-bit variant: `INT64=0 INT64_ATOMICS=0` appended
/// by `Gpu::kernel`, and no 64-bit capability in its SPIR-V; the wide device's have them.
#[test]
fn the_kernels_carry_the_devices_variant_and_the_32_bit_spirv_has_no_int64() {
    let passes = [("RASTER_PASS", "1".to_string())];
    for (shader, defines) in [
        ("raster", &passes[..]),
        ("raster_resolve", &[][..]),
        ("mip_fused", &[][..]),
        (
            "mip",
            &[("WIDE", "1".to_string()), ("FORMAT", "0".into())][..],
        ),
        (
            "mip",
            &[("WIDE", "1".to_string()), ("FORMAT", "4".into())][..],
        ),
    ] {
        let k = narrow().kernel(shader, defines).unwrap();
        check_narrow(&k, shader);
    }
    // The grid tiles' RGBA8 pixel pairs (shaders/common/results.glsl), as an op requests them.
    let tiles = texmap::gpu::ops::variants()
        .into_iter()
        .find(|v| {
            let has = |d: &str| v.defines.iter().any(|(k, _)| k == d);
            v.shader == "sample2d" && has("GRID_TILES") && has("OUT_UNORM8")
        })
        .expect("an RGBA8 grid-tile variant");
    let defines: Vec<(&str, String)> = tiles
        .defines
        .iter()
        .filter(|(k, _)| !Int64Variant::DEFINE_NAMES.contains(&k.as_str()))
        .map(|(k, v)| (k.as_str(), v.clone()))
        .collect();
    check_narrow(&narrow().kernel("sample2d", &defines).unwrap(), "sample2d");
    let k = wide().kernel("sample2d", &defines).unwrap();
    assert!(
        capability_names(&k).iter().any(|c| c == "Int64"),
        "the 64-bit pixel pairs"
    );
    fn check_narrow(k: &Kernel, shader: &str) {
        assert_eq!(define(k, "INT64"), Some("0"), "{shader}");
        assert_eq!(define(k, "INT64_ATOMICS"), Some("0"), "{shader}");
        let caps = capability_names(k);
        assert!(
            !caps.iter().any(|c| c.starts_with("Int64")),
            "{shader}: {caps:?}"
        );
    }
    // The same shaders on the wide device use the 64-bit types and atomics.
    let k = wide()
        .kernel("raster", &[("RASTER_PASS", "0".into())])
        .unwrap();
    assert_eq!(define(&k, "INT64"), Some("1"));
    let caps = capability_names(&k);
    assert!(caps.iter().any(|c| c == "Int64Atomics"), "{caps:?}");
    let k = wide()
        .kernel("mip", &[("WIDE", "1".into()), ("FORMAT", "0".into())])
        .unwrap();
    assert!(capability_names(&k).iter().any(|c| c == "Int64"));
    // The 64-bit-atomic pass does not exist without the atomics: refused at compile time.
    let e = narrow()
        .kernel("raster", &[("RASTER_PASS", "0".into())])
        .err()
        .expect("refused");
    assert!(e.to_string().contains("RASTER_PASS 0"), "{e}");
    assert_eq!(
        raster_op::raster_passes(narrow().info().int64_variant()),
        &[1, 2]
    );
    assert_eq!(
        raster_op::raster_passes(wide().info().int64_variant()),
        &[0]
    );
    common::assert_no_validation_errors(narrow());
}

/// Every variant the ops request compiles; every 32-bit one without 64-bit capabilities.
#[test]
fn every_32_bit_variant_compiles_without_int64_capabilities() {
    let variants = texmap::gpu::ops::variants();
    let narrow_variants: Vec<_> = variants
        .iter()
        .filter(|v| v.int64() == Int64Variant::NARROW)
        .collect();
    // Each op variant appears in both 64-bit variants, but for the rasterizer's passes (1 and
    // 2 narrow, 0 wide) and the binned packed frame (64-bit only: ops::raster::Route).
    let binned =
        |v: &&texmap::gpu::ops::ShaderVariant| v.defines.iter().any(|(k, _)| k == "BINNED");
    let wide: Vec<_> = variants
        .iter()
        .filter(|v| v.int64() == Int64Variant::WIDE)
        .collect();
    let wide_binned = wide.iter().filter(|v| binned(v)).count();
    assert!(wide_binned > 0);
    assert!(!narrow_variants.iter().any(binned));
    assert_eq!(
        narrow_variants.len(),
        wide.len() - wide_binned + 1,
        "raster: passes 1, 2 vs 0; the binned frames 64-bit only"
    );
    for v in narrow_variants {
        let c =
            texmap::shader::compile(&texmap::shader::ShaderSet::Embedded, &v.shader, &v.defines)
                .unwrap_or_else(|e| panic!("{} {:?}: {e}", v.shader, v.defines));
        let caps: Vec<String> = spirv::capabilities(&c.spirv)
            .into_iter()
            .map(spirv::capability_display)
            .collect();
        assert!(
            !caps.iter().any(|c| c.starts_with("Int64")),
            "{} {:?}: {caps:?}",
            v.shader,
            v.defines
        );
        narrow().check_shader(&c).unwrap();
    }
}

// --- GPU against the CPU reference on the 32-bit variants ---------------------------------

#[test]
fn raster_cases_pass_on_the_32_bit_variant() {
    // Every compute-rasterizer case (the driver oracle's draw no shader variant touches).
    for filter in [
        "raster/plane/",
        "raster/sphere/",
        "raster/tiling/",
        "raster/mesh/",
        "raster/screen/",
        "raster/far/",
        "raster/solid/",
        "raster/lod/",
        "raster/setup/",
    ] {
        texmap::cases::assert_cases_pass(narrow(), filter);
    }
    common::assert_no_validation_errors(narrow());
}

#[test]
fn mip_cases_pass_on_the_32_bit_variant() {
    // Odd and even sides, 2D and volumes, every format (sRGB included): the GLSL chain against
    // the exact reference.
    for filter in [
        "mip/1x7/",
        "mip/3x5/",
        "mip/37x23/",
        "mip/255x3/",
        "mip/256x256/",
        "mip/5x4x3/",
        "mip/13x6x5/",
        "mip/301x157/",
        "mip/67x67x35/",
    ] {
        texmap::cases::assert_cases_pass(narrow(), filter);
    }
    common::assert_no_validation_errors(narrow());
}

#[test]
fn sampling_cases_pass_on_the_32_bit_variant() {
    // The specialised grids store through shaders/common/results.glsl's 32-bit pixel pairs.
    texmap::cases::assert_cases_pass(narrow(), "sample2d/specialised/");
    texmap::cases::assert_cases_pass(narrow(), "volume/specialised/");
    texmap::cases::assert_cases_pass(narrow(), "lod/37x23/rgba8/bilinear/");
    common::assert_no_validation_errors(narrow());
}

/// The u64 sums of `mip.comp` (forced on small chains, and for real past 2^32) against the
/// exact reference on the 32-bit words.
#[test]
fn the_wide_mip_sums_in_32_bit_words_equal_the_reference() {
    use texmap::gpu::ops::mip::{generate, generate_with, MipOptions};
    use texmap::pair::mip::random_base;
    use texmap::params::mip::full_levels;
    use texmap::reference::mip as reference;
    use texmap::texture::Format;
    let gpu = narrow();
    let forced = MipOptions {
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
        let (got, _) = generate_with(gpu, &base, levels, &forced).unwrap();
        if format != Format::Rgba8Srgb {
            // Integers only: exact.
            assert_eq!(got, reference::chain(&base, levels), "{size:?} {format}");
        }
        let (w64, _) = generate_with(wide(), &base, levels, &forced).unwrap();
        assert_eq!(got, w64, "{size:?} {format}: 32-bit vs 64-bit sums");
    }
    let size = [257, 257, 257];
    assert!(!texmap::params::mip::unorm_fits_u32(size));
    let base = random_base(size, Format::R8).unwrap();
    let (got, _) = generate(gpu, &base, 2).unwrap();
    assert_eq!(
        got[1],
        reference::downsample(&base),
        "r8 257^3 (sums past 2^32)"
    );
    common::assert_no_validation_errors(gpu);
}

// --- the two variants write the same bytes --------------------------------------------------

/// Raster frames (spheres, cubes with small and large faces, perspective and affine, every
/// output) and their raw visibility keys: the same bytes from both variants and the reference.
#[test]
fn raster_frames_are_the_same_bytes_in_both_variants() {
    use texmap::mesh::Mesh;
    use texmap::pair::raster::params_for;
    use texmap::params::raster::{setup, Interpolation, Mapping, Scene};
    use texmap::texture::{Format, Texture2D};
    let tex = Texture2D::procedural("uv-grid:64x32", Format::Rgba8).unwrap();
    for (mesh, side, interp) in [
        (
            Mesh::sphere(32, 17).unwrap(),
            96,
            Interpolation::Perspective,
        ),
        (Mesh::cube(), 80, Interpolation::Affine),
        (
            Mesh::sphere(64, 33).unwrap(),
            200,
            Interpolation::Perspective,
        ),
        // Faces wider than 128 pixels: the 32-bit variant's word-pair edge functions (smaller
        // records take its int ones, shaders/raster.comp).
        (Mesh::cube(), 400, Interpolation::Perspective),
    ] {
        let scene = Scene::new(side, side);
        let params = params_for(&scene, Mapping::Uv, interp);
        let tris = setup(&mesh, &scene).unwrap();
        let frame = |gpu: &Gpu| {
            let t = raster_op::upload_texture(gpu, &tex).unwrap();
            raster_op::render(gpu, &tris, &params, &t).unwrap()
        };
        let (a, b) = (frame(wide()), frame(narrow()));
        let what = format!("{side}^2 {interp:?}");
        assert!(a.ids.iter().any(|&i| i != 0), "{what}: something is drawn");
        same(&a.vis, &b.vis, &format!("{what}: visibility keys"));
        same(&a.ids, &b.ids, &format!("{what}: ids"));
        let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        same(&bits(&a.depth), &bits(&b.depth), &format!("{what}: depth"));
        let flat2 = |v: &[[f32; 2]]| bits(&v.concat());
        let flat4 = |v: &[[f32; 4]]| bits(&v.concat());
        same(&flat2(&a.uv), &flat2(&b.uv), &format!("{what}: uv"));
        same(
            &flat4(&a.normal),
            &flat4(&b.normal),
            &format!("{what}: normals"),
        );
        same(
            &flat4(&a.color),
            &flat4(&b.color),
            &format!("{what}: colours"),
        );
        // And the CPU reference's keys.
        let keys = texmap::reference::raster::visibility(&tris, side, side);
        same(&b.vis, &keys, &format!("{what}: 32-bit keys vs reference"));
    }
    common::assert_no_validation_errors(narrow());
}

/// Ties at equal depth: every record drawn twice (a second copy, in reverse order, with other
/// ids), so each covered pixel has two fragments of the same depth bits. The 64-bit key's
/// minimum takes the lower record; the two 32-bit passes must take the same one, as the
/// reference does.
#[test]
fn depth_ties_go_to_the_lower_record_in_both_variants() {
    use texmap::mesh::Mesh;
    use texmap::pair::raster::params_for;
    use texmap::params::raster::{setup, Interpolation, Mapping, Scene};
    use texmap::texture::{Format, Texture2D};
    let tex = Texture2D::procedural("uv-grid:64x32", Format::Rgba8).unwrap();
    let side = 72;
    let scene = Scene::new(side, side);
    let params = params_for(&scene, Mapping::Uv, Interpolation::Perspective);
    let mut tris = setup(&Mesh::sphere(24, 13).unwrap(), &scene).unwrap();
    let n = tris.len() as u32;
    let copies: Vec<_> = tris
        .iter()
        .rev()
        .map(|t| {
            let mut c = *t;
            c.id += n;
            c
        })
        .collect();
    // The copies first: the originals, at the higher records, lose every tie.
    tris.splice(0..0, copies);
    let keys = texmap::reference::raster::visibility(&tris, side, side);
    let drawn: Vec<u32> = keys
        .iter()
        .filter(|&&k| k != u64::MAX)
        .map(|&k| k as u32)
        .collect();
    assert!(
        !drawn.is_empty() && drawn.iter().all(|&r| r < n),
        "the copies win every tie"
    );
    let frame = |gpu: &Gpu| {
        let t = raster_op::upload_texture(gpu, &tex).unwrap();
        raster_op::render(gpu, &tris, &params, &t).unwrap()
    };
    let (a, b) = (frame(wide()), frame(narrow()));
    same(&a.vis, &keys, "64-bit keys vs reference");
    same(&b.vis, &keys, "32-bit keys vs reference");
    same(&a.ids, &b.ids, "ids");
    assert!(
        b.ids.iter().all(|&i| i == 0 || i > n),
        "ids of the copies only"
    );
    common::assert_no_validation_errors(narrow());
}

/// Mip chains of every kind (power-of-two fused, odd tiled fused with its magic division,
/// volumes, R8, forced wide sums): the same levels from both variants.
#[test]
fn mip_chains_are_the_same_bytes_in_both_variants() {
    use texmap::gpu::ops::mip::{generate_with, MipOptions};
    use texmap::pair::mip::random_base;
    use texmap::params::mip::full_levels;
    use texmap::texture::Format;
    let forced = MipOptions {
        force_wide: true,
        ..MipOptions::default()
    };
    for (size, format, opts) in [
        ([256, 64, 1], Format::Rgba8, MipOptions::default()),
        ([1023, 767, 1], Format::Rgba8, MipOptions::default()),
        ([67, 67, 35], Format::Rgba8, MipOptions::default()),
        ([33, 17, 9], Format::R8, MipOptions::default()),
        ([61, 40, 1], Format::Rgba8Srgb, MipOptions::default()),
        ([61, 40, 3], Format::Rgba8, forced),
        ([61, 40, 1], Format::Rgba8Srgb, forced),
    ] {
        let base = random_base(size, format).unwrap();
        let levels = full_levels(size);
        let (a, _) = generate_with(wide(), &base, levels, &opts).unwrap();
        let (b, _) = generate_with(narrow(), &base, levels, &opts).unwrap();
        assert_eq!(a, b, "{size:?} {format}");
    }
    common::assert_no_validation_errors(narrow());
}

/// Unorm8 grid tiles (the pixel pairs of shaders/common/results.glsl: one 64-bit store, or two
/// 32-bit ones) and f32 results, 2D and 3D, GLSL and driver: the same bytes from both variants.
#[test]
fn sampling_results_are_the_same_bytes_in_both_variants() {
    use texmap::gpu::ops::sample2d::{self, Output};
    use texmap::gpu::ops::volume;
    use texmap::params::sample2d::GridTransform;
    use texmap::params::sampler::{Convention, Filter, Origin, SamplerParams, Wrap};
    use texmap::params::volume::VolumeGrid;
    use texmap::texture::{Format, Texture2D, Volume};
    let params = SamplerParams::new(
        Filter::Linear,
        [Wrap::Repeat; 3],
        Convention::Center,
        Origin::UpperLeft,
    );
    let tex = Texture2D::random(61, 37, Format::Rgba8, 5).unwrap();
    let (w, h) = (130u32, 66u32);
    let coords = sample2d::Coords::Grid {
        width: w,
        height: h,
        transform: GridTransform::default().to_params(w, h, false),
    };
    assert!(matches!(
        sample2d::grid_path(&params, [61, 37], &coords),
        sample2d::GridPath::Tiles(_)
    ));
    let vol = Volume::random([19, 13, 11], Format::Rgba8, 6).unwrap();
    let vcoords = volume::Coords::Grid(VolumeGrid::unit([34, 22, 9]));
    assert!(volume::grid_tiles(&params, [19, 13, 11], &vcoords).is_some());
    for backend in [sample2d::Backend::Glsl, sample2d::Backend::Driver] {
        for output in [Output::Unorm8, Output::F32] {
            let run2 = |gpu: &Gpu| {
                let gt = sample2d::upload(gpu, &tex, false).unwrap();
                let p = sample2d::prepare_with(gpu, &gt, &params, &coords, backend, output, true)
                    .unwrap();
                p.run(gpu).unwrap();
                p.read(gpu).unwrap()
            };
            let run3 = |gpu: &Gpu| {
                let gv = volume::upload(gpu, &vol).unwrap();
                let p = volume::prepare_with(gpu, &gv, &params, &vcoords, backend, output, true)
                    .unwrap();
                p.run(gpu).unwrap();
                p.read(gpu).unwrap()
            };
            let bits =
                |v: Vec<[f32; 4]>| v.concat().iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            let what = format!("{backend:?} {output:?}");
            same(
                &bits(run2(wide())),
                &bits(run2(narrow())),
                &format!("2D {what}"),
            );
            same(
                &bits(run3(wide())),
                &bits(run3(narrow())),
                &format!("3D {what}"),
            );
        }
    }
    common::assert_no_validation_errors(narrow());
}

// --- limits ---------------------------------------------------------------------------------

/// The tiled fused mip step's tile fits any device's workgroup limits.
#[test]
fn the_fused_mip_tile_fits_the_workgroup_limits() {
    use texmap::gpu::ops::mip::fused_tile;
    assert_eq!(fused_tile(false, [1024, 1024, 64], 1024), [16, 16, 1]);
    assert_eq!(fused_tile(true, [1024, 1024, 64], 1024), [8, 8, 4]);
    // SwiftShader: 256 invocations.
    assert_eq!(fused_tile(true, [256, 256, 64], 256), [8, 8, 4]);
    // Vulkan's minimum limits: 128 invocations, (128, 128, 64).
    assert_eq!(fused_tile(false, [128, 128, 64], 128), [8, 16, 1]);
    assert_eq!(fused_tile(true, [128, 128, 64], 128), [4, 8, 4]);
    assert_eq!(fused_tile(true, [128, 128, 2], 128), [8, 8, 2]);
    for max in [1u32, 2, 3, 64, 100, 255] {
        let t = fused_tile(true, [max, max, max], max);
        assert!(
            t.iter().product::<u32>() <= max && t.iter().all(|&a| a <= max),
            "{max}: {t:?}"
        );
    }
}

// --- the environment variable and the command line ----------------------------------------

/// `texmap args` with the 64-bit features disabled on the wide GPU's device (where the driver
/// oracle's bounds are lavapipe's: `render --compare` holds it too).
fn texmap(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_texmap"))
        .args(args)
        .env_remove("TEXMAP_SHADER_DIR")
        .env("TEXMAP_DEVICE", &wide().info().name)
        .env("TEXMAP_DISABLE_FEATURES", INT64_FEATURES.join(","))
        .output()
        .expect("texmap runs")
}

/// `TEXMAP_DISABLE_FEATURES` with the 64-bit features reaches the variant selection: `info`
/// names the 32-bit variant, `shaders` checks every variant it can run, and a compared render
/// passes.
#[test]
fn the_environment_selects_the_32_bit_variant_on_the_command_line() {
    let out = texmap(&["info"]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains("INT64=0 INT64_ATOMICS=0"), "{stdout}");
    let out = texmap(&["shaders", "--validation"]);
    let (stdout, stderr) = (
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr),
    );
    assert!(out.status.success(), "{stderr}");
    assert!(stdout.contains("INT64=0 INT64_ATOMICS=0"), "{stdout}");
    let d = common::temp_dir("int32-render");
    let png = d.join("r.png");
    let out = texmap(&[
        "--validation",
        "render",
        "sphere",
        "--size",
        "48x48",
        "--compare",
        "-o",
        png.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    std::fs::remove_dir_all(d).ok();
}

/// A conformance slice (raster, odd and volume mips, sRGB, RGBA8 grid tiles) on the command
/// line with the 64-bit features disabled: every case passes its usual bounds.
#[test]
fn a_conformance_slice_passes_with_the_64_bit_features_disabled() {
    for filter in [
        "raster/tiling/",
        "raster/mesh/cube",
        "mip/37x23/",
        "mip/13x6x5/",
        "sample2d/specialised/bilinear/repeat,repeat/",
    ] {
        let out = texmap(&["--validation", "conformance", "--filter", filter]);
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert!(
            out.status.success(),
            "{filter}: {stdout}{}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(stdout.contains(" 0 failed"), "{filter}: {stdout}");
    }
}

/// A volume one texel over the device's `maxImageDimension3D` is refused before any
/// allocation, naming the limit, the side and the device: the volume upload and the mip chain's
/// base. Lavapipe's limit (4096) is the host's own cap (`texture::CPU_MAX_3D`), so the device's
/// refusal is reached only on a device below it: SwiftShader (2048), where tools/setup.sh
/// installed it; elsewhere the test says so and passes.
#[test]
fn a_volume_over_the_3d_limit_is_refused_by_name() {
    use texmap::gpu::ops::{mip, volume};
    use texmap::pair::mip::random_base;
    use texmap::texture::{Format, Volume};
    let Some(gpu) = swiftshader() else {
        eprintln!("no SwiftShader device: the device's 3D refusal is not reached here");
        return;
    };
    let info = gpu.info();
    assert_eq!(
        info.int64_variant(),
        Int64Variant::NARROW,
        "SwiftShader lacks shaderInt64"
    );
    let over = info.max_image_dimension_3d + 1;
    let vol = Volume::random([over, 1, 2], Format::R8, 3).unwrap();
    let e = volume::upload(gpu, &vol)
        .err()
        .expect("refused")
        .to_string();
    assert!(
        e.contains("maxImageDimension3D")
            && e.contains(&over.to_string())
            && e.contains(&info.name),
        "{e}"
    );
    let base = random_base([1, over, 2], Format::R8).unwrap();
    let e = mip::generate(gpu, &base, 2)
        .expect_err("refused")
        .to_string();
    assert!(
        e.contains("maxImageDimension3D") && e.contains(&over.to_string()),
        "{e}"
    );
    common::assert_no_validation_errors(gpu);
}

/// SwiftShader (no `shaderInt64`, no 64-bit atomics), where tools/setup.sh installed it; `None`
/// elsewhere.
fn swiftshader() -> Option<&'static Gpu> {
    static GPU: OnceLock<Option<Gpu>> = OnceLock::new();
    GPU.get_or_init(|| {
        Gpu::new(&texmap::gpu::GpuOptions {
            device: Some("swiftshader".into()),
            validation: true,
            ..texmap::gpu::GpuOptions::from_env()
        })
        .ok()
    })
    .as_ref()
}

/// On a real device without the 64-bit features (SwiftShader, where installed), the 32-bit
/// variant is what runs, and the GLSL-against-reference cases pass unchanged: raster ids,
/// coverage and depth bit for bit, odd and volume mips exactly, RGBA8 grid tiles.
#[test]
fn the_32_bit_variant_passes_the_reference_cases_on_swiftshader() {
    let Some(gpu) = swiftshader() else {
        eprintln!("no SwiftShader device: the 32-bit variant ran on lavapipe only");
        return;
    };
    assert_eq!(gpu.info().int64_variant(), Int64Variant::NARROW);
    for filter in [
        "raster/tiling/",
        "raster/mesh/",
        "raster/plane/",
        "mip/37x23/",
        "mip/13x6x5/",
        "mip/301x157/",
        "sample2d/specialised/bilinear/",
        "volume/specialised/trilinear/",
    ] {
        texmap::cases::assert_cases_pass(gpu, filter);
    }
    common::assert_no_validation_errors(gpu);
}
