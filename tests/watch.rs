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

/// A running `texmap watch` whose stdout lines are read as they come.
struct Watching {
    child: std::process::Child,
    rx: mpsc::Receiver<String>,
    log: Vec<String>,
}

impl Watching {
    fn start(shaders: &std::path::Path, report: &std::path::Path, filter: &str) -> Self {
        let mut child = Command::new(env!("CARGO_BIN_EXE_texmap"))
            .args(["watch", "--filter", filter, "--shader-dir"])
            .arg(shaders)
            .arg("--report")
            .arg(report)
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
        Self {
            child,
            rx,
            log: Vec::new(),
        }
    }

    /// Reads lines until one contains `needle`.
    fn wait_for(&mut self, needle: &str) {
        let deadline = Instant::now() + Duration::from_secs(120);
        while Instant::now() < deadline {
            if let Ok(line) = self.rx.recv_timeout(Duration::from_millis(200)) {
                let hit = line.contains(needle);
                self.log.push(line);
                if hit {
                    return;
                }
            }
        }
        panic!("no line with {needle:?} in:\n{}", self.log.join("\n"));
    }

    fn stop(mut self) {
        let pid = self.child.id().to_string();
        assert!(Command::new("kill")
            .args(["-INT", &pid])
            .status()
            .unwrap()
            .success());
        self.wait_for("stopped");
        assert_eq!(self.child.wait().unwrap().code(), Some(0));
    }
}

/// Saves of vertex and fragment shaders are seen, and a deleted shader stops the reruns (its
/// cases would only fail for it) with its name.
#[test]
fn watch_sees_vert_and_frag_saves_and_names_a_missing_shader() {
    let d = common::temp_dir("watch-stages");
    let shaders = common::copy_of_shaders(&d.join("shaders"));
    let mut w = Watching::start(&shaders, &d.join("report"), "procedural/checkerboard/1x1");
    w.wait_for("1 passed, 0 failed");
    w.wait_for("watching");

    let frag = shaders.join("raster_driver.frag");
    let src = std::fs::read_to_string(&frag).unwrap();
    std::fs::write(&frag, src.replace("void main() {", "void main() { garbage")).unwrap();
    w.wait_for("changed: raster_driver.frag");
    w.wait_for("raster_driver.frag:");
    w.wait_for("not run");
    std::fs::write(&frag, &src).unwrap();
    w.wait_for("1 passed, 0 failed");

    std::fs::remove_file(shaders.join("procedural.comp")).unwrap();
    w.wait_for("procedural.comp: missing");
    w.wait_for("not run");
    w.wait_for("watching");
    w.stop();
    std::fs::remove_dir_all(d).ok();
}

/// A folder without a single shader is refused at once, by name, as bad usage.
#[test]
fn watch_refuses_a_folder_without_shaders() {
    let d = common::temp_dir("watch-empty");
    let out = Command::new(env!("CARGO_BIN_EXE_texmap"))
        .args(["watch", "--shader-dir"])
        .arg(&d)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains(&d.display().to_string()) && err.contains("has no shaders"),
        "{err}"
    );
    std::fs::remove_dir_all(d).ok();
}
