//! GPU noise against the CPU reference: the registry cases, plus checks that the comparisons can
//! fail (a wrong permutation, a wrong fade) and that bad input is refused before dispatch.

mod common;

use texmap::compare::compare;
use texmap::gpu::ops::noise::{noise_grid, GpuNoiseTables};
use texmap::pair::noise::{fields, run_grid, run_points, CaseRng};
use texmap::params::noise::{NoiseKind, NoiseParams, MAX_OCTAVES};
use texmap::reference::noise::{one_octave_bound, NoiseTables};

#[test]
fn registry_cases_pass() {
    texmap::cases::assert_cases_pass(common::gpu(), "noise/");
    common::assert_no_validation_errors(common::gpu());
}

fn grid(kind: NoiseKind) -> NoiseParams {
    NoiseParams {
        kind: kind as u32,
        octaves: 3,
        width: 40,
        height: 30,
        step: [0.17, 0.17, 0.0, 0.0],
        origin: [-2.0, 1.5, 0.4, 0.0],
        ..NoiseParams::default()
    }
}

/// The GPU run with one permutation entry swapped fails against the true reference.
#[test]
fn a_wrong_permutation_is_detected() {
    let gpu = common::gpu();
    let t = NoiseTables::new(0);
    let mut wrong = t.clone();
    // X = 0 and 1 are in the grid: P(0) and P(1) are read by every cell there.
    for half in 0..2 {
        wrong.perm.swap(half * 256, half * 256 + 1);
    }
    let gt = GpuNoiseTables::upload(gpu, &wrong).unwrap();
    let p = grid(NoiseKind::Perlin);
    let mut run = run_grid(gpu, &wrong, &gt, &p).unwrap();
    // Against its own (wrong) tables it agrees; against Perlin's it must not.
    let (g, r, tol) = fields(&p, &run, 40, 30);
    assert!(compare("self", &g, &r, &tol).unwrap().passed);
    let truth = run_grid(gpu, &t, &GpuNoiseTables::upload(gpu, &t).unwrap(), &p).unwrap();
    run.reference = truth.reference;
    run.bound = truth.bound;
    let (g, r, tol) = fields(&p, &run, 40, 30);
    let c = compare("wrong permutation", &g, &r, &tol).unwrap();
    assert!(!c.passed && c.over > 0, "{c}");
    common::assert_no_validation_errors(gpu);
}

/// The bound is tight enough to matter: near 1e4 the GPU uses a visible part of it, and the
/// closed form in max |x| covers every per-sample bound.
#[test]
fn the_bound_is_tight_and_grows_with_magnitude() {
    let gpu = common::gpu();
    let t = NoiseTables::new(0);
    let gt = GpuNoiseTables::upload(gpu, &t).unwrap();
    let p = grid(NoiseKind::Perlin);
    let mut rng = CaseRng::new(21);
    let mut last = 0.0;
    for m in [1.0, 1e2, 1e4] {
        let pts: Vec<[f64; 3]> = (0..4000)
            .map(|_| [0.0; 3].map(|_| rng.signed() * m))
            .collect();
        let run = run_points(gpu, &t, &gt, &p, &pts).unwrap();
        let (g, r, tol) = fields(&p, &run, pts.len() as u32, 1);
        let c = compare("points", &g, &r, &tol).unwrap();
        assert!(c.passed, "{c}");
        let closed = one_octave_bound(texmap::params::noise::BaseNoise::Improved, 3, m);
        let worst = run.bound.iter().cloned().fold(0.0, f64::max);
        assert!(worst <= closed, "closed form {closed:e} < {worst:e}");
        let ratio = run.worst_ratio();
        assert!(
            ratio > 0.05,
            "|x| <= {m}: the GPU used only {ratio} of the bound"
        );
        let max_err = c.max_abs[0];
        assert!(max_err >= last, "error should grow with magnitude");
        last = max_err;
    }
    assert!(
        last > 1e-5,
        "near 1e4 the f32 input rounding shows: {last:e}"
    );
    common::assert_no_validation_errors(gpu);
}

#[test]
fn bad_input_is_refused_before_dispatch() {
    let gpu = common::gpu();
    let t = NoiseTables::new(0);
    let gt = GpuNoiseTables::upload(gpu, &t).unwrap();
    let mut p = grid(NoiseKind::Fbm);
    p.octaves = MAX_OCTAVES + 1;
    let e = noise_grid(gpu, &gt, &p).unwrap_err();
    assert!(e.to_string().contains("octaves"), "{e}");
    let mut p = grid(NoiseKind::Perlin);
    p.width = 0;
    assert!(noise_grid(gpu, &gt, &p)
        .unwrap_err()
        .to_string()
        .contains("zero"));
    let mut p = grid(NoiseKind::Perlin);
    p.width = 1 << 15;
    p.height = 1 << 15;
    let e = noise_grid(gpu, &gt, &p).unwrap_err();
    assert!(e.to_string().contains("MiB"), "{e}");
    common::assert_no_validation_errors(gpu);
}

fn texmap(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_texmap"))
        .args(args)
        .env("RUST_LOG", "error")
        .output()
        .expect("texmap runs")
}

/// `texmap noise --points`: 17 significant digits on the CPU (Perlin's value round-trips), 9 on
/// the GPU; `-o OUT.raw` is little-endian f32; a malformed line is an error naming it.
#[test]
fn the_command_line_writes_points_and_raw() {
    let dir = std::env::temp_dir().join(format!("texmap-noise-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let pts = dir.join("pts.txt");
    std::fs::write(&pts, "# x y z\n3.14 42 7\n-4.2 10 6\n").unwrap();
    let p = pts.to_str().unwrap();
    let cpu = texmap(&["noise", "--points", p, "--backend", "cpu"]);
    assert!(cpu.status.success(), "{cpu:?}");
    let text = String::from_utf8(cpu.stdout).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines, ["1.3691995878400012e-1", "1.4208000000000043e-1"]);
    assert_eq!(lines[0].parse::<f64>().unwrap(), 0.13691995878400012);
    let gpu = texmap(&["noise", "--points", p, "--backend", "gpu"]);
    assert!(gpu.status.success(), "{gpu:?}");
    let text = String::from_utf8(gpu.stdout).unwrap();
    let v: Vec<f64> = text.lines().map(|l| l.parse().unwrap()).collect();
    assert!((v[0] - 0.13691995878400012).abs() < 1e-5, "{v:?}");
    assert!(text
        .lines()
        .all(|l| l.split('e').next().unwrap().len() >= 10));
    let raw = dir.join("n.raw");
    let out = texmap(&[
        "noise",
        "--kind",
        "fbm",
        "--size",
        "32x16",
        "-o",
        raw.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{out:?}");
    let bytes = std::fs::read(&raw).unwrap();
    assert_eq!(bytes.len(), 32 * 16 * 4);
    std::fs::write(&pts, "1 2 3\n1 2 x\n").unwrap();
    let bad = texmap(&["noise", "--points", p]);
    assert!(!bad.status.success());
    let err = String::from_utf8(bad.stderr).unwrap();
    assert!(err.contains("pts.txt:2"), "{err}");
    std::fs::remove_dir_all(dir).ok();
}

/// GPU values at the sampled indices `idx` within the reference's per-sample bound.
fn assert_within_bound(p: &NoiseParams, t: &NoiseTables, values: &[f32], idx: &[usize]) {
    use texmap::reference::noise::{gpu_error_bound, grid_point, grid_point_f32};
    let (w, h) = (p.width as usize, p.height as usize);
    for &i in idx {
        let (x, y, z) = ((i % w) as u32, (i / w % h) as u32, (i / (w * h)) as u32);
        let (r, b) = gpu_error_bound(p, t, grid_point(p, x, y, z), grid_point_f32(p, x, y, z));
        let g = values[i] as f64;
        assert!(
            (g - r).abs() <= b,
            "sample {i} ({x}, {y}, {z}): gpu {g} vs {r} +- {b}"
        );
    }
}

/// Grids past one binding (5794^2 f32 > 128 MiB) or past the workgroup counts (1 x 100000
/// rows > 65535) run in row runs; points past one binding (8.4 M vec4 inputs) in chunks;
/// baked samples past one binding too. No validation errors; values within their bounds.
#[test]
fn largest_grids_and_point_lists_are_split() {
    let gpu = common::gpu();
    let t = NoiseTables::new(0);
    let gt = GpuNoiseTables::upload(gpu, &t).unwrap();
    let range = gpu.info().max_storage_buffer_range as u64;
    for (w, h) in [(5794u32, 5794u32), (1, 100_000)] {
        let p = NoiseParams {
            width: w,
            height: h,
            step: [0.013, 0.017, 0.0, 0.0],
            origin: [-3.0, 2.0, 0.4, 0.0],
            ..NoiseParams::default()
        };
        let (v, _) = noise_grid(gpu, &gt, &p).unwrap();
        common::assert_no_validation_errors(gpu);
        assert_eq!(v.len() as u64, p.sample_count());
        let idx: Vec<usize> = (0..v.len())
            .step_by(v.len() / 3000 + 1)
            .chain([v.len() - 1])
            .collect();
        assert_within_bound(&p, &t, &v, &idx);
    }
    assert!(5794u64 * 5794 * 4 > range);
    // Points: more vec4 inputs than one binding holds.
    let n = (range / 16 + 4097) as usize;
    let mut rng = CaseRng::new(11);
    let pts: Vec<[f32; 3]> = (0..n)
        .map(|_| [0.0; 3].map(|_| (rng.signed() * 40.0) as f32))
        .collect();
    let p = NoiseParams::default();
    let (v, _) = texmap::gpu::ops::noise::noise_points(gpu, &gt, &p, &pts).unwrap();
    common::assert_no_validation_errors(gpu);
    assert_eq!(v.len(), n);
    for i in (0..n).step_by(n / 2000).chain([n - 1]) {
        let q = pts[i];
        let (r, b) = texmap::reference::noise::gpu_error_bound(&p, &t, q.map(|c| c as f64), q);
        assert!(
            (v[i] as f64 - r).abs() <= b,
            "point {i}: {} vs {r} +- {b}",
            v[i]
        );
    }
    // Bake: a small volume sampled over a grid whose values exceed one binding.
    let vp = texmap::pair::noise::bake_volume_params(16, 16, 8, NoiseKind::Perlin);
    let vol = texmap::gpu::ops::bake::bake(gpu, &gt, &vp).unwrap();
    let s = 4.0 / 5800.0;
    let bp = texmap::reference::bake::bake_params(
        &vp,
        [5800, 5800, 1, 0],
        [vp.origin[0], vp.origin[1], vp.origin[2] + 0.3],
        [s, s, 0.0],
    );
    assert!(bp.sample_count() * 4 > range);
    let (v, _) = texmap::gpu::ops::bake::sample_grid(gpu, &vol, &bp).unwrap();
    common::assert_no_validation_errors(gpu);
    let vox: Vec<f64> = texmap::gpu::ops::bake::read_voxels(gpu, &vol)
        .unwrap()
        .iter()
        .map(|&x| x as f64)
        .collect();
    for i in (0..v.len()).step_by(v.len() / 2000).chain([v.len() - 1]) {
        let (x, y) = ((i % 5800) as u32, (i / 5800) as u32);
        let (e, f) = texmap::reference::bake::out_point(&bp, x, y, 0);
        let lip = texmap::reference::bake::lipschitz([16, 16, 8], &vox);
        let (r, b) = texmap::reference::bake::gpu_error_bound(&bp, &vox, &|_| 0.0, lip, e, f);
        assert!(
            (v[i] as f64 - r).abs() <= b,
            "baked sample {i}: {} vs {r} +- {b}",
            v[i]
        );
    }
}

/// Grid rows that share their lattice work (`row_noise`, the leading octaves `fast_octaves`
/// allows) give the very bits of the per-sample path, which points mode always takes, at the
/// same f32 coordinates: improved noise and its fractal kinds, 2D and 3D, near the origin and
/// far from it, rows across lattice cells and across the 256-cell wrap.
#[test]
fn shared_rows_match_the_per_sample_path_bit_for_bit() {
    use texmap::gpu::ops::noise::{fast_octaves, noise_points, SAMPLES_PER_INVOCATION};
    let gpu = common::gpu();
    let t = NoiseTables::new(3);
    let gt = GpuNoiseTables::upload(gpu, &t).unwrap();
    let kinds = [
        (NoiseKind::Perlin, 1),
        (NoiseKind::Fbm, 8),
        (NoiseKind::Turbulence, 8),
        (NoiseKind::Marble, 6),
        (NoiseKind::Clouds, 5),
    ];
    for (kind, octaves) in kinds {
        for dims in [2, 3] {
            for (origin, step) in [(-3.7f32, 1.0 / 256.0), (250.3, 0.043), (1.0e4, 0.02)] {
                let p = NoiseParams {
                    kind: kind as u32,
                    octaves,
                    dims,
                    width: 203,
                    height: 3,
                    origin: [origin, -1.3, 0.37, 0.0],
                    step: [step, 0.7, 0.0, 0.0],
                    ..NoiseParams::default()
                };
                let fast = fast_octaves(&p, false, SAMPLES_PER_INVOCATION);
                assert!(fast >= 1, "{kind:?} {origin}: no shared octave");
                let (grid, _) = noise_grid(gpu, &gt, &p).unwrap();
                // The grid's own f32 coordinates, each operation rounded as the shader's.
                let mut pts = Vec::new();
                for j in 0..p.height {
                    for i in 0..p.width {
                        let x = p.origin[0] + (i as f32 + 0.5) * p.step[0];
                        let y = p.origin[1] + (j as f32 + 0.5) * p.step[1];
                        pts.push([x, y, if dims == 2 { 0.0 } else { p.origin[2] }]);
                    }
                }
                let (each, _) = noise_points(gpu, &gt, &p, &pts).unwrap();
                for (k, (a, b)) in grid.iter().zip(&each).enumerate() {
                    assert_eq!(
                        a.to_bits(),
                        b.to_bits(),
                        "{kind:?} {dims}D origin {origin} step {step} ({fast} shared octaves): \
                         sample {k} at {:?}: grid {a} vs per-sample {b}",
                        pts[k]
                    );
                }
            }
        }
    }
    common::assert_no_validation_errors(gpu);
}
