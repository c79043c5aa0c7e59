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
        assert_eq!(c.attribute("classname"), Some("procedural.checkerboard"));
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
