//! Portability of the shaders without a device: no shader, in any specialisation the sampler
//! ops build, declares the `Float64` capability or a 64-bit float type (fp64 is absent on many
//! GPUs and 1/64 rate on consumer NVIDIA ones), and the scan that says so can fail.

use texmap::shader::{compile, ShaderSet};

/// SPIR-V `OpCapability` (opcode 17, two words) and its `Float64` operand (10).
const OP_CAPABILITY: u32 = 17;
const CAPABILITY_FLOAT64: u32 = 10;
/// SPIR-V `OpTypeFloat` (opcode 22, three words: result id, width).
const OP_TYPE_FLOAT: u32 = 22;

/// What in `spirv` needs fp64: `Float64` capabilities and 64-bit float types.
fn fp64_uses(spirv: &[u32]) -> Vec<String> {
    assert_eq!(spirv.first(), Some(&0x0723_0203), "not SPIR-V");
    let mut found = Vec::new();
    // The header is 5 words; then instructions, word count in the high half.
    let mut i = 5;
    while i < spirv.len() {
        let (count, op) = ((spirv[i] >> 16) as usize, spirv[i] & 0xffff);
        assert!(
            count >= 1 && i + count <= spirv.len(),
            "bad instruction at word {i}"
        );
        if op == OP_CAPABILITY && spirv[i + 1] == CAPABILITY_FLOAT64 {
            found.push("OpCapability Float64".to_string());
        }
        if op == OP_TYPE_FLOAT && spirv[i + 2] == 64 {
            found.push("OpTypeFloat 64".to_string());
        }
        i += count;
    }
    found
}

fn defs(pairs: &[(&str, String)]) -> Vec<(String, String)> {
    pairs
        .iter()
        .map(|(k, v)| (k.to_string(), v.clone()))
        .collect()
}

/// Every define set the 2D and volume sampler ops (GLSL, driver, probes) compile with, and
/// more: each filter, format, wrap, convention, origin and sub-texel precision, points and
/// grid modes, per-sample, grid blocks and tiles of each footprint size, both outputs.
fn sampler_define_sets() -> Vec<(&'static str, Vec<(String, String)>)> {
    let mut sets = Vec::new();
    let tiles: [(u32, u32, u32, u32); 4] = [(2, 1, 0, 0), (4, 4, 4, 5), (4, 2, 7, 3), (2, 4, 8, 8)];
    for (shader, dims, formats) in [
        ("sample2d", 2, &[0u32, 1, 2, 3][..]),
        ("volume", 3, &[0, 2, 3, 4][..]),
    ] {
        let filters: &[u32] = if dims == 2 { &[0, 1, 2, 3] } else { &[0, 1, 2] };
        for &filter in filters {
            for &format in formats {
                for out in [false, true] {
                    // Generic (all but the filter read at run time), and specialised.
                    let mut variants = vec![vec![("FILTER", filter.to_string())]];
                    let modes = [(0u32, 0u32, 0u32), (1, 1, 8), (0, 1, 4)];
                    for wrap in 0..5u32 {
                        {
                            let (conv, origin, bits) = modes[wrap as usize % 3];
                            let mut d = vec![
                                ("FILTER", filter.to_string()),
                                ("CONVENTION", conv.to_string()),
                                ("ORIGIN", origin.to_string()),
                                ("SUBTEXEL_BITS", bits.to_string()),
                                ("WRAP_U", wrap.to_string()),
                                ("WRAP_V", ((wrap + 1) % 5).to_string()),
                            ];
                            if dims == 3 {
                                d.push(("WRAP_W", ((wrap + 2) % 5).to_string()));
                            }
                            variants.push(d);
                        }
                    }
                    for v in variants {
                        let mut base = v.clone();
                        base.push(("FORMAT", format.to_string()));
                        base.push(("SPI", "2".into()));
                        if out {
                            base.push(("OUT_UNORM8", "1".into()));
                        }
                        for mode in [0u32, 1] {
                            let mut d = base.clone();
                            d.push(("MODE", mode.to_string()));
                            sets.push((shader, defs(&d)));
                        }
                        if dims == 2 && matches!(filter, 1 | 2) {
                            let mut d = base.clone();
                            d.push(("MODE", "1".into()));
                            d.push(("GRID_BLOCKS", "1".into()));
                            sets.push((shader, defs(&d)));
                        }
                        let taps = [1u32, 2, 2, 4][filter as usize];
                        for (tx, ty, fx, fy) in tiles {
                            let (fx, fy) = (fx.max(taps), fy.max(taps));
                            let mut d = base.clone();
                            d.push(("MODE", "1".into()));
                            d.push(("GRID_TILES", "1".into()));
                            d.push(("TILE_X", tx.to_string()));
                            d.push(("TILE_Y", ty.to_string()));
                            d.push(("FOOT_X", fx.to_string()));
                            d.push(("FOOT_Y", fy.to_string()));
                            sets.push((shader, defs(&d)));
                            if out {
                                d.push(("STORE_FLOOR", "1".into()));
                                sets.push((shader, defs(&d)));
                            }
                        }
                    }
                }
            }
        }
        // The driver oracles: points, grid, footprint-free tiles, both outputs.
        let driver = if dims == 2 {
            "sample2d_driver"
        } else {
            "volume_driver"
        };
        for out in [false, true] {
            let mut base = vec![("SPI", "4".to_string())];
            if out {
                base.push(("OUT_UNORM8", "1".into()));
            }
            for mode in [0u32, 1] {
                let mut d = base.clone();
                d.push(("MODE", mode.to_string()));
                sets.push((driver, defs(&d)));
            }
            let mut d = base.clone();
            d.extend([
                ("MODE", "1".to_string()),
                ("GRID_TILES", "1".into()),
                ("TILE_X", "4".into()),
                ("TILE_Y", "2".into()),
            ]);
            sets.push((driver, defs(&d)));
        }
    }
    // Across levels: each mip mode and LOD source, anisotropic, points, grid and grid tiles,
    // and the driver oracle's textureLod / textureGrad.
    for mipmap in 0..3u32 {
        for source in 0..2u32 {
            for aniso in [None, Some(4u32)] {
                if aniso.is_some() && source == 0 {
                    continue;
                }
                let mut base = vec![
                    ("FILTER", "1".to_string()),
                    ("FORMAT", "0".into()),
                    ("SPI", "2".into()),
                    ("LOD", "1".into()),
                    ("MIPMAP", mipmap.to_string()),
                    ("LOD_SOURCE", source.to_string()),
                    ("MIP_BITS", "4".into()),
                ];
                if let Some(n) = aniso {
                    base.push(("ANISO", n.to_string()));
                }
                for mode in [0u32, 1] {
                    let mut d = base.clone();
                    d.push(("MODE", mode.to_string()));
                    sets.push(("sample2d", defs(&d)));
                }
                if source == 1 && aniso.is_none() {
                    let mut d = base.clone();
                    d.extend([
                        ("MODE", "1".to_string()),
                        ("GRID_TILES", "1".into()),
                        ("TILE_X", "4".into()),
                        ("TILE_Y", "2".into()),
                        ("FOOT_X", "5".into()),
                        ("FOOT_Y", "3".into()),
                    ]);
                    sets.push(("sample2d", defs(&d)));
                }
            }
        }
    }
    for source in 0..2u32 {
        let d = [
            ("SPI", "4".to_string()),
            ("MODE", "0".into()),
            ("LOD", "1".into()),
            ("LOD_SOURCE", source.to_string()),
        ];
        sets.push(("sample2d_driver", defs(&d)));
        sets.push(("volume_driver", defs(&d)));
        // Volumes across levels: points only, each mip mode (the 3D rho from gradients).
        for mipmap in 0..3u32 {
            let d = [
                ("FILTER", "1".to_string()),
                ("FORMAT", "0".into()),
                ("SPI", "2".into()),
                ("MODE", "0".into()),
                ("LOD", "1".into()),
                ("MIPMAP", mipmap.to_string()),
                ("LOD_SOURCE", source.to_string()),
                ("MIP_BITS", "4".into()),
            ];
            sets.push(("volume", defs(&d)));
        }
    }
    // The plain texelFetch probe.
    sets.push((
        "sample2d",
        defs(&[
            ("MODE", "1".into()),
            ("SPI", "4".into()),
            ("PLAIN_PROBE", "1".into()),
            ("FORMAT", "0".into()),
        ]),
    ));
    sets
}

#[test]
fn no_shader_needs_fp64() {
    // TEXMAP_SHADER_DIR scans another tree (e.g. one that still uses fp64, to see this fail).
    let dir = std::env::var_os("TEXMAP_SHADER_DIR").map(std::path::PathBuf::from);
    let set = ShaderSet::from_option(dir.as_deref());
    let mut bad = Vec::new();
    let mut count = 0;
    // Every shader as it stands (generic, the graphics stages too), then every sampler
    // specialisation.
    let graphics = set.graphics_shaders().unwrap();
    for name in set.compute_shaders().unwrap().into_iter().chain(graphics) {
        let c = compile(&set, &name, &[]).unwrap_or_else(|e| panic!("{name}: {e}"));
        count += 1;
        for f in fp64_uses(&c.spirv) {
            bad.push(format!("{name} (no defines): {f}"));
        }
    }
    for (name, d) in sampler_define_sets() {
        let c = compile(&set, name, &d).unwrap_or_else(|e| panic!("{name} {d:?}: {e}"));
        count += 1;
        for f in fp64_uses(&c.spirv) {
            bad.push(format!("{name} {d:?}: {f}"));
        }
    }
    assert!(count > 500, "only {count} modules compiled");
    assert!(
        bad.is_empty(),
        "{} modules need fp64:\n{}",
        bad.len(),
        bad.join("\n")
    );
}

#[test]
fn the_scan_sees_fp64() {
    // A shader with one double: the scan must report it, or the test above proves nothing.
    let dir = std::env::temp_dir().join(format!("texmap-fp64-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(
        dir.join("uses_double.comp"),
        "#version 460\nlayout(local_size_x = 1) in;\n\
         layout(set = 0, binding = 0, std430) buffer B { float v[]; };\n\
         void main() { double d = double(v[0]) * 3.0lf; v[0] = float(d); }\n",
    )
    .unwrap();
    let c = compile(&ShaderSet::Dir(dir.clone()), "uses_double", &[]).unwrap();
    let found = fp64_uses(&c.spirv);
    std::fs::remove_dir_all(dir).ok();
    assert!(
        found.contains(&"OpCapability Float64".to_string()),
        "{found:?}"
    );
    assert!(found.contains(&"OpTypeFloat 64".to_string()), "{found:?}");
}

/// The samplers run, and hold their bounds, on a device without `shaderFloat64`: lavapipe with
/// that feature disabled refuses any pipeline declaring `Float64` (the host's capability check),
/// so this fails if an fp64 use creeps back into a sampler variant.
#[test]
fn the_samplers_run_without_shader_float64() {
    let gpu = texmap::gpu::Gpu::new(&texmap::gpu::GpuOptions {
        validation: true,
        disable_features: vec!["shaderFloat64".into()],
        ..texmap::gpu::GpuOptions::from_env()
    })
    .expect("a Vulkan device (run tools/setup.sh)");
    for filter in [
        "sample2d/specialised",
        "sample2d/view",
        "volume/specialised",
        "lod/37x23/rgba8/bilinear",
    ] {
        texmap::cases::assert_cases_pass(&gpu, filter);
    }
    let errors = gpu.take_validation_errors();
    assert!(
        errors.is_empty(),
        "validation errors:\n{}",
        errors.join("\n")
    );
}
