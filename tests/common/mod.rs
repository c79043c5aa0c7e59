//! Shared test set-up: one GPU per test binary, validation on, and a canary that fails the test
//! on any validation error.

#![allow(dead_code)]

use texmap::gpu::Gpu;
#[allow(unused_imports)] // not every test binary uses all three
pub use texmap::testing::{assert_no_validation_errors, gpu, temp_dir};

/// The documented `TEXMAP_*` variables, cleared for every CLI run so the caller's environment
/// cannot change a test.
pub const TEXMAP_ENV: &[&str] = &[
    "TEXMAP_DEVICE",
    "TEXMAP_VALIDATION",
    "TEXMAP_SHADER_DIR",
    "TEXMAP_TIMEOUT",
    "TEXMAP_MEMORY_LIMIT",
    "TEXMAP_DISABLE_FEATURES",
    "TEXMAP_TIMESTAMPS",
];

/// `texmap ARGS` with `env` set (and the other `TEXMAP_*` variables cleared).
pub fn texmap_env(env: &[(&str, &str)], args: &[&str]) -> std::process::Output {
    let mut c = std::process::Command::new(env!("CARGO_BIN_EXE_texmap"));
    for k in TEXMAP_ENV {
        c.env_remove(k);
    }
    c.envs(env.iter().copied())
        .args(args)
        .output()
        .expect("texmap runs")
}

/// `texmap ARGS` with no `TEXMAP_*` variable set.
pub fn texmap(args: &[&str]) -> std::process::Output {
    texmap_env(&[], args)
}

/// Standard output and standard error, one after the other.
pub fn output_text(o: &std::process::Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// Copies the folder `from` into `to`, recursively.
pub fn copy_dir(from: &std::path::Path, to: &std::path::Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        let dst = to.join(e.file_name());
        if e.file_type().unwrap().is_dir() {
            copy_dir(&e.path(), &dst);
        } else {
            std::fs::copy(e.path(), dst).unwrap();
        }
    }
}

/// A copy of the repository's `shaders/` at `dir`, to break one file of.
pub fn copy_of_shaders(dir: &std::path::Path) -> std::path::PathBuf {
    copy_dir(
        &std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("shaders"),
        dir,
    );
    dir.to_path_buf()
}

/// The GLSL sampler on `image` (a 2D texture or a volume) at `pts`, for every filter of
/// `filters`, every wrap mode and two (origin, sub-texel bits) pairs, against the CPU
/// reference: inside its f32 bounds, and bit for bit on the integer path (unorm8 with
/// fixed-point weights) or within the f32 filter sum's error otherwise.
pub fn assert_glsl_matches_reference<T, C>(
    gpu: &Gpu,
    image: &T,
    filters: &[texmap::params::sampler::Filter],
    pts: &[C],
) where
    T: texmap::reference::sampler::TexelSource,
    C: texmap::reference::sampler::Coord + std::fmt::Debug,
    for<'a> &'a [C]: Into<texmap::gpu::ops::sample::Coords<'a>>,
{
    use texmap::gpu::ops::sample::{sample, upload_chain, Backend};
    use texmap::params::sampler::{Convention, Origin, SamplerParams, Wrap};
    use texmap::reference::sampler::{sample_with_bounds, Precision};
    use texmap::texture::Format;
    let dims = image.dims();
    let gi = upload_chain(gpu, std::slice::from_ref(image), false).unwrap();
    for &filter in filters {
        for wrap in Wrap::ALL {
            for (origin, bits) in [(Origin::UpperLeft, 8), (Origin::LowerLeft, 0)] {
                let p = SamplerParams::new(filter, [wrap; 3], Convention::Center, origin)
                    .with_subtexel_bits(bits);
                let (values, _) = sample(gpu, &gi, &p, pts, Backend::Glsl).unwrap();
                let prec = Precision::f32_sampler(&p, dims);
                let s = sample_with_bounds(image, &p, pts, &prec).unwrap();
                let format = image.format();
                let integer = format == Format::Rgba8 && bits > 0;
                for (i, (v, s)) in values.iter().zip(&s).enumerate() {
                    for (c, &vc) in v.iter().enumerate() {
                        let g = vc as f64;
                        let what = format!("{} {format:?} at {:?}", p.label(dims), pts[i]);
                        assert!(s.lo[c] <= g && g <= s.hi[c], "{what}: {g} not in {s:?}");
                        if integer {
                            assert_eq!(vc, s.value[c] as f32, "{what}");
                        } else {
                            let eps = s.sum_error(filter, dims);
                            assert!((g - s.value[c]).abs() <= eps, "{what}: {g} vs {s:?}");
                        }
                    }
                }
            }
        }
    }
}

/// Rows of RGBA values as a one-row field.
pub fn field(rows: impl Iterator<Item = [f64; 4]>) -> texmap::compare::Field {
    let data: Vec<f64> = rows.flatten().collect();
    let n = data.len() as u32 / 4;
    texmap::compare::Field::new(n, 1, 4, data)
}

/// Each sampler of `wrongs` run on `image` at `pts` falls outside the bounds of `right` at
/// more than 100 samples: the bounds are tight enough to tell the modes apart.
pub fn assert_wrong_modes_fail<T, C>(
    gpu: &Gpu,
    image: &T,
    right: &texmap::params::sampler::SamplerParams,
    wrongs: &[texmap::params::sampler::SamplerParams],
    pts: &[C],
) where
    T: texmap::reference::sampler::TexelSource,
    C: texmap::reference::sampler::Coord,
    for<'a> &'a [C]: Into<texmap::gpu::ops::sample::Coords<'a>>,
{
    use texmap::compare::{compare, Tolerance};
    use texmap::gpu::ops::sample::{sample, upload_chain, Backend};
    use texmap::reference::sampler::{sample_with_bounds, Precision};
    let dims = image.dims();
    let gi = upload_chain(gpu, std::slice::from_ref(image), false).unwrap();
    for wrong in wrongs {
        let (values, _) = sample(gpu, &gi, wrong, pts, Backend::Glsl).unwrap();
        let prec = Precision::f32_sampler(right, dims);
        let s = sample_with_bounds(image, right, pts, &prec).unwrap();
        let c = compare(
            "GLSL with a wrong mode vs the right bounds",
            &field(values.iter().map(|v| v.map(|c| c as f64))),
            &field(s.iter().map(|s| s.value)),
            &Tolerance::Bounds {
                lo: field(s.iter().map(|s| s.lo)),
                hi: field(s.iter().map(|s| s.hi)),
                why: "test".into(),
            },
        )
        .unwrap();
        assert!(
            !c.passed && c.over > 100,
            "{} undetected: {c}",
            wrong.label(dims)
        );
    }
}
