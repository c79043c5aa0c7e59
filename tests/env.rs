//! Every environment variable the README documents, run as the README writes it, with the
//! values people use: `1`, `0`, `true`, `false` and empty (which means unset, as in a shell).

mod common;

use common::{output_text as text, texmap_env as texmap};

#[test]
fn texmap_validation_takes_the_usual_values() {
    for (v, on) in [
        ("1", true),
        ("0", false),
        ("true", true),
        ("false", false),
        ("", false),
        ("yes", true),
    ] {
        let o = texmap(&[("TEXMAP_VALIDATION", v)], &["info"]);
        assert!(o.status.success(), "TEXMAP_VALIDATION={v:?}: {}", text(&o));
        let want = if on {
            "validation layer     on"
        } else {
            "validation layer     off"
        };
        assert!(
            text(&o).contains(want),
            "TEXMAP_VALIDATION={v:?}: {}",
            text(&o)
        );
    }
}

#[test]
fn the_other_variables_take_values_and_empty() {
    let shaders = concat!(env!("CARGO_MANIFEST_DIR"), "/shaders");
    let ok: &[(&str, &str, &[&str])] = &[
        ("TEXMAP_DEVICE", "llvmpipe", &["info"]),
        ("TEXMAP_DEVICE", "", &["info"]),
        ("TEXMAP_SHADER_DIR", shaders, &["shaders"]),
        ("TEXMAP_SHADER_DIR", "", &["shaders"]),
        ("TEXMAP_TIMEOUT", "30", &["info"]),
        ("TEXMAP_TIMEOUT", "", &["info"]),
        ("TEXMAP_MEMORY_LIMIT", "8G", &["info"]),
        ("TEXMAP_MEMORY_LIMIT", "", &["info"]),
        ("TEXMAP_DISABLE_FEATURES", "shaderFloat64", &["info"]),
        ("TEXMAP_DISABLE_FEATURES", "", &["info"]),
        ("TEXMAP_TIMESTAMPS", "1", &["info"]),
        ("TEXMAP_TIMESTAMPS", "false", &["info"]),
        ("TEXMAP_TIMESTAMPS", "", &["info"]),
    ];
    for (k, v, args) in ok {
        let o = texmap(&[(k, v)], args);
        assert!(
            o.status.success(),
            "{k}={v:?} texmap {args:?}: {}",
            text(&o)
        );
    }
    // Values that say something wrong are refused, naming the problem.
    let o = texmap(&[("TEXMAP_TIMEOUT", "soon")], &["info"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    let o = texmap(&[("TEXMAP_DEVICE", "no-such-device")], &["info"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("no-such-device"), "{}", text(&o));
    let o = texmap(&[("TEXMAP_DISABLE_FEATURES", "shaderFloat64")], &["info"]);
    let line = text(&o)
        .lines()
        .find(|l| l.contains("shaderFloat64"))
        .unwrap_or("")
        .to_string();
    assert!(
        line.trim_start().starts_with('-'),
        "shown as disabled: {line}"
    );
}
