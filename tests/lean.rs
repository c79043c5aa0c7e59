//! The library without its default `cli` feature is the host, the ops, the references and the
//! harness: a crate that uses texmap in its own tests must not compile clap, env_logger or the
//! benchmark anchors (`noise`, `simdnoise`, `fastnoise-lite`). `.ci/run` also builds that
//! configuration (`cargo check --lib --no-default-features`).

use std::process::Command;

/// The normal (non-dev, non-build) dependency tree for the given feature flags.
fn tree(args: &[&str]) -> String {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let out = Command::new(cargo)
        .args([
            "tree",
            "--locked",
            "--offline",
            "-e",
            "normal",
            "--prefix",
            "none",
        ])
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("cargo tree runs");
    assert!(
        out.status.success(),
        "cargo tree failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

fn has(tree: &str, krate: &str) -> bool {
    tree.lines()
        .any(|l| l.split_whitespace().next() == Some(krate))
}

#[test]
fn the_library_without_default_features_has_no_cli_dependencies() {
    let full = tree(&[]);
    let lean = tree(&["--no-default-features"]);
    for krate in ["clap", "env_logger", "noise", "simdnoise", "fastnoise-lite"] {
        // The full tree has them: the check below would be vacuous otherwise.
        assert!(
            has(&full, krate),
            "{krate} missing from the default tree:\n{full}"
        );
        assert!(
            !has(&lean, krate),
            "{krate} in the lean library's tree:\n{lean}"
        );
    }
    for krate in ["ash", "naga", "glslang", "gpu-allocator", "image", "glam"] {
        assert!(has(&lean, krate), "{krate} missing from the lean tree");
    }
}
