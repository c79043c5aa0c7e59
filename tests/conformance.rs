//! `texmap conformance` as a CI job uses it: shards that partition the cases, expectations that
//! change the exit status, JUnit that parses, an HTML report whose images exist. Failures are
//! made for real: a `--shader-dir` copy of the shaders whose procedural texture is wrong.

mod common;

use std::path::{Path, PathBuf};
use std::process::Output;

use common::{copy_of_shaders, output_text as text, temp_dir as temp, texmap};

/// A shader folder whose checkerboard swaps its two colours: every checkerboard case fails.
fn broken_shaders(d: &Path) -> PathBuf {
    let dir = copy_of_shaders(&d.join("shaders"));
    let p = dir.join("procedural.comp");
    let src = std::fs::read_to_string(&p).unwrap();
    let broken = src.replace("? p.color_a : p.color_b", "? p.color_b : p.color_a");
    assert_ne!(src, broken, "the mutation applies");
    std::fs::write(&p, broken).unwrap();
    dir
}

fn lines(o: &Output) -> Vec<String> {
    String::from_utf8_lossy(&o.stdout)
        .lines()
        .map(str::to_string)
        .collect()
}

#[test]
fn shards_partition_the_matching_cases() {
    let all = lines(&texmap(&["conformance", "--list", "--filter", "sample2d"]));
    assert!(all.len() > 100, "{} cases", all.len());
    let mut union = Vec::new();
    let mut sizes = Vec::new();
    for k in 1..=3 {
        let shard = format!("{k}/3");
        let o = texmap(&[
            "conformance",
            "--list",
            "--filter",
            "sample2d",
            "--shard",
            &shard,
        ]);
        assert!(o.status.success(), "{}", text(&o));
        sizes.push(lines(&o).len());
        union.extend(lines(&o));
    }
    assert!(
        sizes.iter().max().unwrap() - sizes.iter().min().unwrap() <= 1,
        "{sizes:?}"
    );
    let mut sorted_union = union.clone();
    sorted_union.sort();
    sorted_union.dedup();
    assert_eq!(sorted_union.len(), union.len(), "no case in two shards");
    let mut sorted_all = all.clone();
    sorted_all.sort();
    assert_eq!(sorted_union, sorted_all, "the shards cover every case");
}

#[test]
fn bad_shards_and_expectations_are_usage_errors() {
    for bad in ["0/3", "4/3", "a/b"] {
        let o = texmap(&["conformance", "--list", "--shard", bad]);
        assert_eq!(o.status.code(), Some(2), "--shard {bad}: {}", text(&o));
    }
    let d = temp("badexp");
    let exp = d.join("baseline.txt");
    std::fs::write(
        &exp,
        "procedural/* skip\nprocedural/uv-grid/1x1 broken # no\n",
    )
    .unwrap();
    let o = texmap(&[
        "conformance",
        "--list",
        "--expectations",
        exp.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        text(&o).contains("baseline.txt:2:"),
        "names the line: {}",
        text(&o)
    );
}

#[test]
fn failures_junit_html_and_expectations() {
    let d = temp("run");
    let shaders = broken_shaders(&d);
    let sd = shaders.to_str().unwrap();
    let report = d.join("report");
    let junit = d.join("junit.xml");
    let run = |extra: &[&str]| {
        let mut args = vec![
            "conformance",
            "--filter",
            "procedural/",
            "--shader-dir",
            sd,
            "--report",
            report.to_str().unwrap(),
            "--junit",
            junit.to_str().unwrap(),
        ];
        args.extend_from_slice(extra);
        texmap(&args)
    };

    // No baseline: the checkerboard cases fail the run, JUnit says so and names the evidence.
    let o = run(&["--html"]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let xml = std::fs::read_to_string(&junit).unwrap();
    let doc = roxmltree::Document::parse(&xml).expect("JUnit parses");
    let cases: Vec<_> = doc
        .descendants()
        .filter(|n| n.has_tag_name("testcase"))
        .collect();
    let failed: Vec<_> = cases
        .iter()
        .filter(|c| c.children().any(|n| n.has_tag_name("failure")))
        .collect();
    assert_eq!(cases.len(), 10, "{xml}");
    assert_eq!(failed.len(), 5, "the five checkerboards fail: {xml}");
    for c in &failed {
        // The device's label, then the case's folders.
        assert_eq!(
            c.attribute("classname"),
            Some("llvmpipe.procedural.checkerboard")
        );
        let f = c.children().find(|n| n.has_tag_name("failure")).unwrap();
        assert!(
            f.attribute("message").unwrap().contains("FAIL"),
            "the failing check"
        );
        let files: Vec<&str> = f.text().unwrap_or("").lines().collect();
        assert!(
            files.iter().any(|l| l.ends_with("mask.png")),
            "names the evidence"
        );
        for file in files {
            assert!(Path::new(file).exists(), "{file} exists");
        }
    }
    let suite = doc
        .descendants()
        .find(|n| n.has_tag_name("testsuite"))
        .unwrap();
    assert_eq!(suite.attribute("failures"), Some("5"));
    let html = std::fs::read_to_string(report.join("index.html")).unwrap();
    let imgs: Vec<&str> = html
        .split("<img src=\"")
        .skip(1)
        .map(|s| s.split('"').next().unwrap())
        .collect();
    assert_eq!(
        imgs.len(),
        5 * 4,
        "GPU, reference, mask and heatmap per failure"
    );
    for img in imgs {
        assert!(report.join(img).exists(), "{img} exists beside index.html");
    }

    // The baseline expects them to fail: the run is green, and says so.
    let exp = d.join("baseline.txt");
    std::fs::write(
        &exp,
        "procedural/checkerboard/* fail # swapped colours\nprocedural/uv-grid/1000x500 skip\n",
    )
    .unwrap();
    let e = exp.to_str().unwrap();
    let o = run(&["--expectations", e]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    assert!(
        text(&o).contains("4 passed, 0 failed, 1 skipped (5 expected failures"),
        "{}",
        text(&o)
    );

    // A flake that fails every try is a failure, after 1 + retries tries.
    std::fs::write(&exp, "procedural/checkerboard/1x1 flake\n").unwrap();
    let o = texmap(&[
        "conformance",
        "--filter",
        "procedural/checkerboard/1x1",
        "--shader-dir",
        sd,
        "--report",
        report.to_str().unwrap(),
        "--expectations",
        e,
        "--flake-retries",
        "2",
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(text(&o).contains("3 tries"), "{}", text(&o));

    // With the real shaders an expected failure passes: fine, unless --strict.
    std::fs::write(&exp, "procedural/checkerboard/1x1 fail\n").unwrap();
    let args = [
        "conformance",
        "--filter",
        "procedural/checkerboard/1x1",
        "--report",
        report.to_str().unwrap(),
        "--expectations",
        e,
    ];
    let o = texmap(&args);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    assert!(text(&o).contains("XPASS"), "{}", text(&o));
    let mut strict = args.to_vec();
    strict.push("--strict");
    let o = texmap(&strict);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
}

/// A case that loses the device and a case that panics each fail with their reason, and the
/// cases after them run on a fresh device and pass.
#[test]
fn a_lost_device_or_a_panic_fails_only_its_own_case() {
    use texmap::cases::{Case, CaseResult};
    use texmap::conformance::{self, RunOptions, Verdict};
    use texmap::gpu::{Binding, BufferDesc, Gpu, GpuOptions};

    let opts = GpuOptions {
        validation: true,
        ..GpuOptions::from_env()
    };
    // 100 ms: the spin below runs seconds on lavapipe.
    let mut gpu = Gpu::new(&GpuOptions {
        timeout: std::time::Duration::from_millis(100),
        ..opts.clone()
    })
    .expect("a Vulkan device (run tools/setup.sh)");
    let mut reopened = 0;
    let mut reopen = || {
        reopened += 1;
        Ok(Gpu::new(&opts)?)
    };
    let spin = Case::new("lost/spin", |gpu: &Gpu| {
        let kernel = gpu.kernel("spin", &[])?;
        let out = gpu.create_buffer(&BufferDesc::storage("spin out", 64))?;
        // 16384 x 64 invocations of 60000 dependent steps (6e10): seconds on lavapipe, a few
        // on a CPU as fast as two of these cores, well over 100 ms anywhere texmap runs.
        gpu.dispatch(
            &kernel,
            &[Binding::Buffer(0, &out)],
            &60_000u32.to_ne_bytes(),
            [16_384, 1, 1],
        )?;
        Ok(CaseResult::new())
    });
    let panics = Case::new("lost/panic", |_: &Gpu| -> anyhow::Result<CaseResult> {
        panic!("boom {}", 42)
    });
    let mut list = vec![spin, panics];
    list.extend(texmap::cases::matching("procedural/checkerboard/1x1"));
    list.extend(texmap::cases::matching("mip/1x1/r32f"));
    assert_eq!(list.len(), 4);
    let d = temp("lost-device");
    let outcomes = conformance::run(
        &mut gpu,
        &mut reopen,
        &list,
        &RunOptions::default(),
        &d,
        |_| {},
    );
    let error = |i: usize| {
        outcomes[i]
            .report
            .as_ref()
            .and_then(|r| r.error.clone())
            .unwrap_or_default()
    };
    assert_eq!(outcomes[0].verdict, Verdict::Fail);
    assert!(
        error(0).contains("spin") && error(0).contains("did not finish"),
        "{}",
        error(0)
    );
    let notes = outcomes[0].report.as_ref().unwrap().notes.join("\n");
    assert!(notes.contains("lost during this case"), "{notes}");
    assert_eq!(outcomes[1].verdict, Verdict::Fail);
    assert!(error(1).contains("panicked: boom 42"), "{}", error(1));
    for o in &outcomes[2..] {
        assert_eq!(
            o.verdict,
            Verdict::Pass,
            "{}",
            o.report.as_ref().unwrap().text()
        );
    }
    assert_eq!(
        reopened, 2,
        "a fresh device after the loss and after the panic"
    );
    assert!(gpu.lost().is_none());
    std::fs::remove_dir_all(d).ok();
}

/// `--timeout` far below any submission: each case fails with its own timeout, not with the
/// loss of the one before it.
#[test]
fn each_case_after_a_lost_device_runs_on_a_fresh_one() {
    let d = temp("lost-cli");
    let report = d.join("report");
    let o = texmap(&[
        "--timeout",
        "0.000001",
        "conformance",
        "--filter",
        "procedural/checkerboard",
        "--report",
        report.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(report.join("report.json")).unwrap())
            .unwrap();
    let cases = json["cases"].as_array().unwrap();
    assert!(cases.len() >= 2, "{}", text(&o));
    for c in cases {
        let err = c["report"]["error"].as_str().unwrap_or("");
        // Before, every case after the first said "the GPU is lost (... did not finish ...)".
        assert!(
            err.starts_with("the GPU did not finish") || c["verdict"] == "pass",
            "{}: {err}",
            c["name"]
        );
    }
    std::fs::remove_dir_all(d).ok();
}

/// A rule that matches no case (misspelt or stale) is a warning, and under `--strict` an error.
#[test]
fn an_expectations_rule_matching_no_case_is_reported() {
    let d = temp("unmatched-rule");
    let path = d.join("baseline.txt");
    std::fs::write(
        &path,
        "procedural/checkerboard/1x1 fail  # kept\nprocedual/* skip  # misspelt\n",
    )
    .unwrap();
    let args = |strict: bool| {
        let mut a = vec![
            "conformance",
            "--list",
            "--filter",
            "procedural/checkerboard/1x1",
            "--expectations",
            path.to_str().unwrap(),
        ];
        if strict {
            a.push("--strict");
        }
        texmap(&a.iter().map(|s| &**s).collect::<Vec<&str>>())
    };
    let o = args(false);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let want = format!(
        "{}:2: rule \"procedual/*\" (skip) matches no case",
        path.display()
    );
    assert!(err.contains(&format!("warning: {want}")), "{err}");
    assert!(
        !err.contains(":1:"),
        "the matching rule is not reported: {err}"
    );
    let o = args(true);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(err.contains(&format!("error: {want}")), "{err}");
    std::fs::remove_dir_all(d).ok();
}
