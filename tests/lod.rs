//! Sampling across mip levels: the registry's LOD matrix (GLSL vs CPU values and bounds, the
//! driver's `VkSampler` vs the spec's bounds), and checks that the comparisons can fail.

mod common;

use texmap::cases::lod::{matrix, run_case};
use texmap::gpu::ops::sample2d::Backend;

#[test]
fn registry_cases_pass() {
    texmap::cases::assert_cases_pass(common::gpu(), "lod/");
}

/// The same matrix on the generic GLSL pipeline's run-time-read sampler description is not
/// needed (LOD specialises by define); instead, one case per mip mode also runs generic.
#[test]
fn generic_pipeline_agrees() {
    let gpu = common::gpu();
    for c in matrix().iter().take(6) {
        let r = run_case(gpu, c, Backend::GlslGeneric, false).unwrap();
        for ch in &r.checks {
            assert!(ch.comparison.passed, "{}: {}", c.name(), ch.comparison);
        }
    }
    common::assert_no_validation_errors(gpu);
}

/// A copy of `shaders/` with `from` replaced by `to` in `file`, removed when dropped.
struct Mutant(std::path::PathBuf);

impl Mutant {
    fn new(tag: &str, file: &str, from: &str, to: &str) -> Self {
        let src = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("shaders");
        let dir = std::env::temp_dir().join(format!("texmap-lod-{tag}-{}", std::process::id()));
        std::fs::create_dir_all(dir.join("common")).unwrap();
        for sub in ["", "common"] {
            for e in std::fs::read_dir(src.join(sub)).unwrap() {
                let p = e.unwrap().path();
                if p.is_file() {
                    std::fs::copy(&p, dir.join(sub).join(p.file_name().unwrap())).unwrap();
                }
            }
        }
        let f = dir.join(file);
        let text = std::fs::read_to_string(&f).unwrap();
        assert!(text.contains(from), "mutation site {from:?} not found");
        std::fs::write(&f, text.replacen(from, to, 1)).unwrap();
        Self(dir)
    }

    fn gpu(&self) -> texmap::gpu::Gpu {
        texmap::gpu::Gpu::new(&texmap::gpu::GpuOptions {
            validation: true,
            shader_dir: Some(self.0.clone()),
            ..texmap::gpu::GpuOptions::from_env()
        })
        .expect("a Vulkan device (run tools/setup.sh)")
    }
}

impl Drop for Mutant {
    fn drop(&mut self) {
        std::fs::remove_dir_all(&self.0).ok();
    }
}

/// The failed checks of a case result, as text.
fn failures(r: &texmap::cases::CaseResult) -> Vec<String> {
    r.checks
        .iter()
        .filter(|ch| !ch.comparison.passed)
        .map(|ch| ch.comparison.to_string())
        .collect()
}

/// Shader mutants that pick the wrong level or weight fail the checks: mip nearest rounding
/// down instead of to nearest, mip linear without its second level's weight, and lambda from
/// the sum of the axes' P instead of their maximum (rho off by up to sqrt(2)).
#[test]
fn a_wrong_level_fails() {
    let glsl = "common/lod.glsl";
    let driver = "sample2d_driver.comp";
    let mutants = [
        (
            "round",
            glsl,
            "precise float h = d + 0.5;",
            "precise float h = d;",
            "mip-nearest/lod",
        ),
        (
            "delta",
            glsl,
            "s.delta = delta;",
            "s.delta = 0.0;",
            "mip-linear/lod",
        ),
        (
            "rho",
            glsl,
            "float q = max(p.x, p.y);",
            "float q = p.x + p.y;",
            "mip-nearest/grad",
        ),
        // The driver oracle's check: its lookup one level off.
        (
            "driver",
            driver,
            "uv, (lodin).x)",
            "uv, (lodin).x + 1.0)",
            "exact/mip-linear/lod",
        ),
    ];
    let cases = matrix();
    for (tag, file, from, to, which) in mutants {
        let m = Mutant::new(tag, file, from, to);
        let gpu = m.gpu();
        let c = cases
            .iter()
            .find(|c| c.name().ends_with(which) || c.name().contains(&format!("{which}/")))
            .unwrap();
        let failed = failures(&run_case(&gpu, c, Backend::Glsl, file == driver).unwrap());
        assert!(!failed.is_empty(), "mutant {tag} passed {}", c.name());
        eprintln!("mutant {tag} on {}: {}", c.name(), failed.join(" / "));
    }
}

/// A volume's footprint without its w term (the 2D rho on a 3D gradient) fails the GLSL's
/// checks on a volume gradient case whose gradients leave the z = 0 plane.
#[test]
fn a_volume_footprint_without_w_fails() {
    let m = Mutant::new(
        "rho3",
        "common/lod.glsl",
        "precise float px3 = px + mx.z * mx.z;",
        "precise float px3 = px;",
    );
    let gpu = m.gpu();
    let c = matrix()
        .into_iter()
        .find(|c| c.dims == 3 && c.name().contains("r32f") && c.name().ends_with("grad"))
        .unwrap();
    let r = run_case(&gpu, &c, Backend::Glsl, false).unwrap();
    assert!(
        r.checks.iter().any(|ch| !ch.comparison.passed),
        "mutant rho3 passed {}",
        c.name()
    );
}

/// Volume anisotropy follows the 2D model over the 3D footprint: mutants that drop the w
/// component from the probes' offsets along the major axis, or cap the probe count one short
/// of N, fail the GLSL's checks on the 13x6x5 anisotropy-4 case (the integer path, bit exact;
/// its gradients tilt out of z = 0 and reach 32:1, past the cap).
#[test]
fn volume_anisotropy_mutants_fail() {
    let c = matrix()
        .into_iter()
        .find(|c| c.dims == 3 && c.name().starts_with("lod/13x6x5/") && c.lod.anisotropy == 4)
        .unwrap();
    // The unmutated case passes first (the mutants' failures are theirs).
    let r = run_case(common::gpu(), &c, Backend::Glsl, false).unwrap();
    for ch in &r.checks {
        assert!(ch.comparison.passed, "{}: {}", c.name(), ch.comparison);
    }
    for (tag, from, to) in [
        (
            "major-w",
            "precise LCOORD c = uv + major * t;",
            "precise LCOORD c = uv + major * LCOORD(vec3(1.0, 1.0, 0.0)) * t;",
        ),
        (
            "probes",
            "for (uint k = 1u; k < uint(ANISO); ++k) {",
            "for (uint k = 1u; k + 1u < uint(ANISO); ++k) {",
        ),
    ] {
        let m = Mutant::new(tag, "common/lod.glsl", from, to);
        let gpu = m.gpu();
        let failed = failures(&run_case(&gpu, &c, Backend::Glsl, false).unwrap());
        assert!(!failed.is_empty(), "mutant {tag} passed {}", c.name());
        eprintln!("mutant {tag} on {}: {}", c.name(), failed.join(" / "));
    }
}

/// A minified axis-aligned view takes grid tiles across levels: bit for bit the per-sample
/// path's results, and inside the reference's bounds.
#[test]
fn lod_tiles_match_per_sample_bit_for_bit() {
    use texmap::gpu::ops::sample2d::{self as op, Coords, GridPath, Lod, LodPoints, Output};
    use texmap::params::lod::{LodParams, Mipmap, SOURCE_GRADIENTS};
    use texmap::params::sample2d::GridTransform;
    use texmap::params::sampler::{Convention, Filter, Origin, SamplerParams, Wrap};
    use texmap::texture::{Format, Texture2D};
    let gpu = common::gpu();
    let tex = Texture2D::random(200, 120, Format::Rgba8, 9).unwrap();
    let levels = texmap::reference::lod::chain(&tex, 8).unwrap();
    let gt = op::upload_chain(gpu, &levels, false).unwrap();
    for (filter, bits, mipmap, scale) in [
        (Filter::Linear, 0, Mipmap::Linear, 2.9),
        (Filter::Linear, 8, Mipmap::Linear, 1.7),
        (Filter::Nearest, 0, Mipmap::Nearest, 3.3),
    ] {
        let params = SamplerParams::new(
            filter,
            [Wrap::Repeat; 3],
            Convention::Center,
            Origin::UpperLeft,
        )
        .with_subtexel_bits(bits);
        let t = GridTransform {
            scale,
            offset: [0.1, -0.2],
            rotate_deg: 0.0,
        }
        .to_params(64, 48, false);
        let coords = Coords::Grid {
            width: 64,
            height: 48,
            transform: t,
        };
        let lod = Lod {
            params: LodParams::new(mipmap, 8, SOURCE_GRADIENTS),
            points: LodPoints::View,
        };
        assert!(matches!(
            op::lod_tile_path(&params, &lod.params, [200, 120], &coords),
            GridPath::Tiles(_)
        ));
        let run = |tiles| {
            let p = op::prepare_lod(
                gpu,
                &gt,
                &params,
                Some(&lod),
                &coords,
                Backend::Glsl,
                Output::F32,
                tiles,
            )
            .unwrap();
            p.run(gpu).unwrap();
            p.read(gpu).unwrap()
        };
        let (a, b) = (run(true), run(false));
        assert!(
            a == b,
            "{filter:?} {mipmap:?}: tiles differ from per-sample"
        );
    }
    common::assert_no_validation_errors(gpu);
}

/// On an anisotropic view (4:1, rotated), 16x anisotropic filtering lands closer to the
/// footprint's exact box integral than trilinear does, on the GPU as in the reference.
#[test]
fn anisotropic_gets_closer_to_the_box_integral_than_trilinear() {
    use texmap::gpu::ops::sample2d::{self as op, Coords, Lod, LodPoints};
    use texmap::params::lod::{LodParams, Mipmap, SOURCE_GRADIENTS};
    use texmap::params::sampler::{Convention, Filter, Origin, SamplerParams, Wrap};
    use texmap::reference::lod::{grad_pair, Freedom, LodInput, LodReference};
    use texmap::reference::sampler::Precision;
    use texmap::texture::{Format, Texture2D};
    let gpu = common::gpu();
    let tex = Texture2D::procedural("checker:64x64", Format::Rgba8).unwrap();
    let levels = texmap::reference::lod::chain(&tex, 7).unwrap();
    let gt = op::upload_chain(gpu, &levels, false).unwrap();
    let params = SamplerParams::new(
        Filter::Linear,
        [Wrap::Repeat; 3],
        Convention::Center,
        Origin::UpperLeft,
    );
    // 4:1 footprints at 20 degrees, 8 texels across along the major axis.
    let (s, c) = 20f32.to_radians().sin_cos();
    let g = [
        8.0 * c / 64.0,
        8.0 * s / 64.0,
        -2.0 * s / 64.0,
        2.0 * c / 64.0,
    ];
    let pts: Vec<[f32; 2]> = (0..256)
        .map(|i| {
            [
                (i % 16) as f32 / 16.0 + 0.013,
                (i / 16) as f32 / 16.0 + 0.029,
            ]
        })
        .collect();
    let grads = vec![g; pts.len()];
    let prec = Precision::f32_sampler(&params, 2);
    let mut rms = Vec::new();
    for n in [1, 16] {
        let lp = LodParams::new(Mipmap::Linear, 7, SOURCE_GRADIENTS).with_anisotropy(n);
        let lod = Lod {
            params: lp,
            points: LodPoints::Grad(&grads),
        };
        let (v, _) = op::sample_lod(
            gpu,
            &gt,
            &params,
            &lod,
            &Coords::Points(&pts),
            Backend::Glsl,
        )
        .unwrap();
        let r = LodReference::new(&levels, &params, &lp).unwrap();
        let (mut e, mut e_cpu) = (0.0, 0.0);
        for (p, got) in pts.iter().zip(&v) {
            let b = r.box_integral(*p, grad_pair(g));
            let cpu = r.sample(*p, LodInput::Grad(g), Freedom::Glsl, &prec).value;
            for ch in 0..3 {
                e += (got[ch] as f64 - b[ch]).powi(2);
                e_cpu += (cpu[ch] as f64 - b[ch]).powi(2);
            }
        }
        let k = (3 * pts.len()) as f64;
        rms.push(((e / k).sqrt(), (e_cpu / k).sqrt()));
    }
    eprintln!(
        "rms to the box integral: trilinear gpu {:.4} cpu {:.4}, 16x gpu {:.4} cpu {:.4}",
        rms[0].0, rms[0].1, rms[1].0, rms[1].1
    );
    assert!(rms[1].0 < 0.5 * rms[0].0, "{rms:?}");
    assert!(
        (rms[1].0 - rms[1].1).abs() < 1e-6 && (rms[0].0 - rms[0].1).abs() < 1e-6,
        "{rms:?}"
    );
}
