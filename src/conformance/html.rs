//! `index.html` for a report folder: opens from disk without a server (no external scripts or
//! styles). The summary per device, every case as a row with a verdict and time column per
//! device (sortable), and for each failing case its GPU image, reference, error mask and heatmap
//! side by side with the checks.

use std::fmt::Write as _;
use std::path::Path;

use super::junit::escape;
use super::{DeviceRun, Outcome, Summary, Verdict};

/// A path to show from the report folder: relative when the file lies inside it.
fn link(report_dir: &Path, file: &Path) -> String {
    let rel = file
        .strip_prefix(report_dir)
        .map(|p| p.to_path_buf())
        .unwrap_or_else(|_| std::fs::canonicalize(file).unwrap_or_else(|_| file.to_path_buf()));
    // Forward slashes and percent-escapes for the characters that would break an attribute.
    rel.to_string_lossy()
        .replace('\\', "/")
        .replace('%', "%25")
        .replace('#', "%23")
        .replace('"', "%22")
        .replace(' ', "%20")
}

const STYLE: &str = "body{font-family:sans-serif;margin:1.5em}table{border-collapse:collapse}\
th,td{padding:2px 8px;border-bottom:1px solid #ddd;text-align:left}th{cursor:pointer;background:#eee}\
.PASS,.FLAKE,.XFAIL{color:#070}.FAIL{color:#b00;font-weight:bold}.XPASS{color:#a60}.SKIP{color:#777}\
.fail{border:1px solid #b00;margin:1em 0;padding:.5em}.fail img{image-rendering:pixelated;\
width:256px;border:1px solid #999;margin-right:6px}figure{display:inline-block;margin:0 6px 0 0}\
pre{white-space:pre-wrap;font-size:90%}";

// Sorts the table by the clicked column; a second click reverses.
const SCRIPT: &str = "function sortBy(c){const t=document.getElementById('cases'),\
r=[...t.tBodies[0].rows],d=t.dataset.col==c&&t.dataset.dir!='d';t.dataset.col=c;\
t.dataset.dir=d?'d':'a';r.sort((a,b)=>{const x=a.cells[c].dataset.v??a.cells[c].textContent,\
y=b.cells[c].dataset.v??b.cells[c].textContent,n=parseFloat(x)-parseFloat(y);\
const v=isNaN(n)?x.localeCompare(y):n;return d?-v:v});r.forEach(e=>t.tBodies[0].appendChild(e))}";

/// The page of a run over `runs` (one device or several): the summary per device, every case a
/// row with a verdict, time and tries column per device, and each failure's evidence. `title`
/// names the run (devices, filter), `report_dir` is where the page is written (links to
/// evidence are made relative to it).
pub fn page(title: &str, runs: &[DeviceRun], strict: bool, report_dir: &Path) -> String {
    let all = Summary::total(&runs.iter().map(|r| r.summary).collect::<Vec<_>>());
    let mut h = String::new();
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>{t}</title>\
         <style>{STYLE}</style><script>{SCRIPT}</script></head><body>\n<h1>{t}</h1>\n<p><b>{verdict}</b>: {line}</p>\n",
        t = escape(title),
        verdict = if all.ok(strict) { "every case met its expectation" } else { "FAILED" },
        line = escape(&all.line()),
    );
    devices(&mut h, runs);
    failures(&mut h, runs, strict, report_dir);
    case_table(&mut h, runs, strict);
    h.push_str("</body></html>\n");
    h
}

/// Whether `o` counts as a failure (an unexpected pass too, with `strict`).
fn is_failing(o: &Outcome, strict: bool) -> bool {
    o.verdict == Verdict::Fail || (strict && o.verdict == Verdict::UnexpectedPass)
}

/// The id of a failure's section: its device's label and its case name.
fn anchor(label: &str, name: &str) -> String {
    escape(&format!("{label}/{name}"))
}

/// The list of devices: each one's name, driver and summary, or why it could not run.
fn devices(h: &mut String, runs: &[DeviceRun]) {
    h.push_str("<ul class=\"devices\">\n");
    for r in runs {
        let what = match (&r.device, &r.error) {
            (_, Some(e)) => format!("could not run: {e}"),
            (Some(d), None) => format!(
                "{} (Vulkan {}, driver {} {}): {}",
                d.name,
                d.api_version,
                d.driver_name,
                d.driver_info,
                r.summary.line()
            ),
            (None, None) => r.summary.line(),
        };
        let _ = writeln!(h, "<li><b>{}</b>: {}</li>", escape(&r.label), escape(&what));
    }
    h.push_str("</ul>\n");
}

/// A section per failing case of each device: its report and its evidence images.
fn failures(h: &mut String, runs: &[DeviceRun], strict: bool, report_dir: &Path) {
    let failing: Vec<(&DeviceRun, &Outcome)> = runs
        .iter()
        .flat_map(|r| {
            r.cases
                .iter()
                .filter(|o| is_failing(o, strict))
                .map(move |o| (r, o))
        })
        .collect();
    if failing.is_empty() {
        return;
    }
    let _ = writeln!(h, "<h2>Failures ({})</h2>", failing.len());
    for (run, o) in &failing {
        let _ = writeln!(
            h,
            "<div class=\"fail\" id=\"{}\"><h3>{} on {}</h3>",
            anchor(&run.label, &o.name),
            escape(&o.name),
            escape(&run.label)
        );
        if let Some(r) = &o.report {
            let _ = writeln!(h, "<pre>{}</pre>", escape(&r.text()));
            for dir in &r.evidence {
                h.push_str("<div>");
                for (f, label) in [
                    ("gpu.png", "GPU"),
                    ("reference.png", "reference"),
                    ("mask.png", "error mask"),
                    ("heatmap.png", "heatmap"),
                ] {
                    let _ = write!(
                        h,
                        "<figure><a href=\"{0}\"><img src=\"{0}\" alt=\"{1}\"></a>\
                         <figcaption>{1}</figcaption></figure>",
                        link(report_dir, &dir.join(f)),
                        label
                    );
                }
                h.push_str("</div>\n");
            }
        }
        h.push_str("</div>\n");
    }
}

/// The table of cases: a row per case name of any device (in the order first run), per
/// device its verdict (failures linked to their section), time and tries, and the notes.
fn case_table(h: &mut String, runs: &[DeviceRun], strict: bool) {
    let mut names: Vec<&str> = Vec::new();
    for r in runs {
        for o in &r.cases {
            if !names.contains(&o.name.as_str()) {
                names.push(&o.name);
            }
        }
    }
    h.push_str(
        "<h2>Cases</h2>\n<table id=\"cases\"><thead><tr><th onclick=\"sortBy(0)\">case</th>",
    );
    for (i, r) in runs.iter().enumerate() {
        let l = escape(&r.label);
        let _ = write!(
            h,
            "<th onclick=\"sortBy({})\">{l}</th><th onclick=\"sortBy({})\">{l} ms</th><th>tries</th>",
            1 + 3 * i,
            2 + 3 * i
        );
    }
    h.push_str("<th>note</th></tr></thead><tbody>\n");
    for name in names {
        let _ = write!(h, "<tr><td>{}</td>", escape(name));
        let mut notes = Vec::new();
        for r in runs {
            match r.cases.iter().find(|o| o.name == name) {
                Some(o) => {
                    let ms = o.duration().as_secs_f64() * 1e3;
                    let w = o.verdict.word();
                    let verdict = if is_failing(o, strict) {
                        format!("<a href=\"#{}\">{w}</a>", anchor(&r.label, name))
                    } else {
                        w.to_string()
                    };
                    let _ = write!(
                        h,
                        "<td class=\"{w}\" data-v=\"{w}\">{verdict}</td><td data-v=\"{ms}\">{ms:.1}</td><td>{}</td>",
                        o.tries
                    );
                    if let Some(n) = o.failure_message().or_else(|| o.reason.clone()) {
                        notes.push(if runs.len() > 1 {
                            format!("{}: {n}", r.label)
                        } else {
                            n
                        });
                    }
                }
                // Not run on this device (it could not open, or the case is the other's).
                None => h.push_str("<td data-v=\"\">-</td><td data-v=\"-1\">-</td><td>-</td>"),
            }
        }
        let _ = writeln!(h, "<td>{}</td></tr>", escape(&notes.join("; ")));
    }
    h.push_str("</tbody></table>\n");
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cases::CaseReport;

    #[test]
    fn a_column_per_device_and_a_device_that_could_not_run_is_shown() {
        let pass = |name: &str| {
            let mut r = CaseReport::not_run(name, String::new());
            r.passed = true;
            r.error = None;
            Outcome {
                name: name.into(),
                verdict: Verdict::Pass,
                tries: 1,
                reason: None,
                report: Some(r),
            }
        };
        let cases = vec![pass("mip/1x1/r8")];
        let lava = DeviceRun {
            label: "llvmpipe".into(),
            spec: "#1".into(),
            device: None,
            error: None,
            summary: Summary::of(&cases),
            cases,
        };
        let ss = DeviceRun::failed(
            "swiftshader-driver".into(),
            "#0".into(),
            None,
            "missing required features shaderInt64".into(),
        );
        let h = page("two devices", &[lava, ss], false, Path::new("/tmp"));
        assert!(h.contains("<th onclick=\"sortBy(1)\">llvmpipe</th>"), "{h}");
        assert!(
            h.contains("<th onclick=\"sortBy(4)\">swiftshader-driver</th>"),
            "{h}"
        );
        assert!(
            h.contains("could not run: missing required features shaderInt64"),
            "{h}"
        );
        assert!(h.contains("id=\"swiftshader-driver/device/open\""), "{h}");
        // The case row: PASS on lavapipe, not run on SwiftShader; the failure row the reverse.
        let row = h
            .lines()
            .find(|l| l.starts_with("<tr><td>mip/1x1/r8"))
            .unwrap();
        assert_eq!(row.matches("<td").count(), 1 + 3 + 3 + 1, "{row}");
        assert!(row.contains(">PASS<") && row.contains(">-<"), "{row}");
        assert!(h.contains("FAILED"), "the run failed");
    }
}
