//! `texmap watch` as a shader developer uses it: one run at start, a rerun on each save that
//! shows the failure a broken shader causes, a compile error that keeps it watching, and a clean
//! exit on Ctrl-C.

mod common;

use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

#[test]
fn watch_reruns_on_save_and_stops_on_ctrl_c() {
    let d = common::temp_dir("watch");
    let shaders = common::copy_of_shaders(&d.join("shaders"));
    let mut child = Command::new(env!("CARGO_BIN_EXE_texmap"))
        .args([
            "watch",
            "--filter",
            "procedural/checkerboard/1x1",
            "--shader-dir",
        ])
        .arg(&shaders)
        .arg("--report")
        .arg(d.join("report"))
        .env_remove("TEXMAP_DEVICE")
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .expect("texmap watch starts");
    let (tx, rx) = mpsc::channel();
    let out = child.stdout.take().unwrap();
    std::thread::spawn(move || {
        for line in BufReader::new(out).lines().map_while(Result::ok) {
            let _ = tx.send(line);
        }
    });
    let mut log = Vec::new();
    // Reads lines until one contains `needle`.
    let mut wait_for = |needle: &str| {
        let deadline = Instant::now() + Duration::from_secs(120);
        while Instant::now() < deadline {
            if let Ok(line) = rx.recv_timeout(Duration::from_millis(200)) {
                let hit = line.contains(needle);
                log.push(line);
                if hit {
                    return;
                }
            }
        }
        panic!("no line with {needle:?} in:\n{}", log.join("\n"));
    };
    wait_for("1 passed, 0 failed");
    wait_for("watching");

    let comp = shaders.join("procedural.comp");
    let src = std::fs::read_to_string(&comp).unwrap();
    let swapped = src.replace("? p.color_a : p.color_b", "? p.color_b : p.color_a");
    assert_ne!(src, swapped);
    std::fs::write(&comp, &swapped).unwrap();
    wait_for("0 passed, 1 failed");
    wait_for("evidence:");
    wait_for("watching");

    std::fs::write(
        &comp,
        swapped.replace("void main() {", "void main() { garbage"),
    )
    .unwrap();
    wait_for("procedural.comp:");
    wait_for("watching");

    std::fs::write(&comp, &src).unwrap();
    wait_for("1 passed, 0 failed");
    wait_for("watching");

    let pid = child.id().to_string();
    assert!(Command::new("kill")
        .args(["-INT", &pid])
        .status()
        .unwrap()
        .success());
    wait_for("stopped");
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(0), "clean exit on Ctrl-C");
}
