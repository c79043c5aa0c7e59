//! `index.html` for a report folder: opens from disk without a server (no external scripts or
//! styles). The summary, every case as a row sortable by name, verdict or time, and for each
//! failing case its GPU image, reference, error mask and heatmap side by side with the checks.

use std::fmt::Write as _;
use std::path::Path;

use super::junit::escape;
use super::{Outcome, Summary, Verdict};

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

/// The page for `outcomes`; `title` names the run (device, filter), `report_dir` is where the
/// page is written (links to evidence are made relative to it).
pub fn page(title: &str, outcomes: &[Outcome], strict: bool, report_dir: &Path) -> String {
    let sum = Summary::of(outcomes);
    let mut h = String::new();
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>{t}</title>\
         <style>{STYLE}</style><script>{SCRIPT}</script></head><body>\n<h1>{t}</h1>\n<p><b>{verdict}</b>: {line}</p>\n",
        t = escape(title),
        verdict = if sum.ok(strict) { "every case met its expectation" } else { "FAILED" },
        line = escape(&sum.line()),
    );
    let failing: Vec<&Outcome> = outcomes
        .iter()
        .filter(|o| o.verdict == Verdict::Fail || (strict && o.verdict == Verdict::UnexpectedPass))
        .collect();
    if !failing.is_empty() {
        let _ = writeln!(h, "<h2>Failures ({})</h2>", failing.len());
        for o in &failing {
            let _ = writeln!(
                h,
                "<div class=\"fail\" id=\"{0}\"><h3>{0}</h3>",
                escape(&o.name)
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
    h.push_str(
        "<h2>Cases</h2>\n<table id=\"cases\"><thead><tr><th onclick=\"sortBy(0)\">case</th>\
         <th onclick=\"sortBy(1)\">verdict</th><th onclick=\"sortBy(2)\">time (ms)</th>\
         <th>tries</th><th>note</th></tr></thead><tbody>\n",
    );
    for o in outcomes {
        let ms = o.duration().as_secs_f64() * 1e3;
        let name = if failing.iter().any(|f| f.name == o.name) {
            format!("<a href=\"#{0}\">{0}</a>", escape(&o.name))
        } else {
            escape(&o.name)
        };
        let note = o
            .failure_message()
            .or_else(|| o.reason.clone())
            .unwrap_or_default();
        let _ = writeln!(
            h,
            "<tr><td>{name}</td><td class=\"{w}\">{w}</td><td data-v=\"{ms}\">{ms:.1}</td><td>{}</td><td>{}</td></tr>",
            o.tries,
            escape(&note),
            w = o.verdict.word(),
        );
    }
    h.push_str("</tbody></table>\n</body></html>\n");
    h
}
