//! JUnit XML, the format CI test tabs read: one `testsuite` per device, one `testcase` per case
//! with its time and the device's label first in its `classname`
//! (`llvmpipe.procedural.checkerboard`), so the same case on two devices is two test cases; a
//! failure gets a `failure` element (message: the failing check; text: the evidence files), a
//! skip a `skipped` element. Expected failures are reported as passing test cases with
//! the expectation in `system-out`, since they do not fail the run.

use std::fmt::Write as _;

use super::{DeviceRun, Outcome, Summary, Verdict};

/// Escapes text for XML attributes and content (control characters other than tab, newline and
/// carriage return are not allowed in XML 1.0 and are replaced).
pub fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            '\t' | '\n' | '\r' => out.push(c),
            c if (c as u32) < 0x20 => out.push('\u{FFFD}'),
            c => out.push(c),
        }
    }
    out
}

/// The evidence files of an outcome's failed checks, one path a line.
fn evidence_text(o: &Outcome) -> String {
    let Some(r) = &o.report else {
        return String::new();
    };
    let mut s = String::new();
    for dir in &r.evidence {
        for f in [
            "gpu.png",
            "reference.png",
            "mask.png",
            "heatmap.png",
            "comparison.txt",
        ] {
            let _ = writeln!(s, "{}", dir.join(f).display());
        }
    }
    s
}

/// The JUnit document of a run over `runs` (one device or several), each device a
/// `testsuite` named `texmap conformance on <device>`; `suffix` is added to each suite's name
/// (the filter and shard); with `strict`, an unexpected pass is a failure, as it is for the
/// exit status.
pub fn document(runs: &[DeviceRun], suffix: &str, strict: bool) -> String {
    let failures_of = |sum: &Summary| sum.failed + if strict { sum.unexpected_passes } else { 0 };
    let all = Summary::total(&runs.iter().map(|r| r.summary).collect::<Vec<_>>());
    let seconds =
        |cases: &[Outcome]| -> f64 { cases.iter().map(|o| o.duration().as_secs_f64()).sum() };
    let total: f64 = runs.iter().map(|r| seconds(&r.cases)).sum();
    let tests: usize = runs.iter().map(|r| r.cases.len()).sum();
    let mut x = String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    let _ = writeln!(
        x,
        "<testsuites name=\"texmap\" tests=\"{tests}\" failures=\"{}\" skipped=\"{}\" time=\"{total:.3}\">",
        failures_of(&all),
        all.skipped
    );
    for run in runs {
        let suite = format!("texmap conformance on {}{suffix}", run.title());
        let _ = writeln!(
            x,
            "  <testsuite name=\"{}\" tests=\"{}\" failures=\"{}\" errors=\"0\" skipped=\"{}\" time=\"{:.3}\">",
            escape(&suite),
            run.cases.len(),
            failures_of(&run.summary),
            run.summary.skipped,
            seconds(&run.cases)
        );
        for o in &run.cases {
            testcase(&mut x, &run.label, o, strict);
        }
        x.push_str("  </testsuite>\n");
    }
    x.push_str("</testsuites>\n");
    x
}

/// One `testcase` element; the class is the device's label, then the case's folders.
fn testcase(x: &mut String, label: &str, o: &Outcome, strict: bool) {
    let (class, name) = o.name.rsplit_once('/').unwrap_or(("texmap", &o.name));
    let _ = write!(
        x,
        "    <testcase classname=\"{}\" name=\"{}\" time=\"{:.3}\"",
        escape(&format!(
            "{}.{}",
            label.replace('.', "-"),
            class.replace('/', ".")
        )),
        escape(name),
        o.duration().as_secs_f64()
    );
    let body = match o.verdict {
        Verdict::Pass => None,
        Verdict::Fail => Some(format!(
            "      <failure message=\"{}\">{}</failure>\n",
            escape(&o.failure_message().unwrap_or_else(|| "failed".into())),
            escape(&evidence_text(o))
        )),
        Verdict::UnexpectedPass if strict => Some(format!(
            "      <failure message=\"passed, but the expectations say it fails: {}\"/>\n",
            escape(o.reason.as_deref().unwrap_or(""))
        )),
        Verdict::Skip => Some(format!(
            "      <skipped message=\"{}\"/>\n",
            escape(o.reason.as_deref().unwrap_or("skipped by the expectations"))
        )),
        Verdict::ExpectedFail | Verdict::UnexpectedPass | Verdict::Flake => Some(format!(
            "      <system-out>{}: {}{}</system-out>\n",
            o.verdict.word(),
            escape(o.reason.as_deref().unwrap_or("")),
            o.failure_message()
                .map(|m| format!("\n{}", escape(&m)))
                .unwrap_or_default()
        )),
    };
    match body {
        None => x.push_str("/>\n"),
        Some(b) => {
            x.push_str(">\n");
            x.push_str(&b);
            x.push_str("    </testcase>\n");
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cases::CaseReport;

    fn outcome(name: &str, verdict: Verdict) -> Outcome {
        let mut r = CaseReport::not_run(name, "it broke".into());
        r.passed = verdict == Verdict::Pass;
        if r.passed {
            r.error = None;
        }
        Outcome {
            name: name.into(),
            verdict,
            tries: 1,
            reason: None,
            report: Some(r),
        }
    }

    #[test]
    fn every_testcase_names_its_device_and_each_device_is_a_suite() {
        let lava = DeviceRun {
            label: "llvmpipe".into(),
            spec: "#1".into(),
            device: None,
            error: None,
            summary: Summary::default(),
            cases: vec![
                outcome("mip/1x1/r8", Verdict::Pass),
                outcome("mip/2x2/r8", Verdict::Fail),
            ],
        };
        let lava = DeviceRun {
            summary: Summary::of(&lava.cases),
            ..lava
        };
        let ss = DeviceRun::failed(
            "swiftshader-driver".into(),
            "#0".into(),
            None,
            "missing required features shaderInt64".into(),
        );
        let xml = document(&[lava, ss], ", filter \"mip/\"", false);
        let doc = roxmltree::Document::parse(&xml).expect("parses");
        let suites: Vec<_> = doc
            .descendants()
            .filter(|n| n.has_tag_name("testsuite"))
            .collect();
        assert_eq!(suites.len(), 2, "{xml}");
        assert_eq!(
            suites[1].attribute("name"),
            Some("texmap conformance on swiftshader-driver, filter \"mip/\"")
        );
        let classes: Vec<&str> = doc
            .descendants()
            .filter(|n| n.has_tag_name("testcase"))
            .map(|n| n.attribute("classname").unwrap())
            .collect();
        assert_eq!(
            classes,
            [
                "llvmpipe.mip.1x1",
                "llvmpipe.mip.2x2",
                "swiftshader-driver.device"
            ]
        );
        let top = doc.root_element();
        assert_eq!(top.attribute("tests"), Some("3"));
        assert_eq!(top.attribute("failures"), Some("2"));
        let open = doc
            .descendants()
            .find(|n| n.attribute("name") == Some("open"))
            .unwrap();
        let f = open.children().find(|n| n.has_tag_name("failure")).unwrap();
        assert!(
            f.attribute("message").unwrap().contains("shaderInt64"),
            "{xml}"
        );
    }

    #[test]
    fn escapes_markup_and_control_characters() {
        assert_eq!(
            escape("a<b & \"c\"\u{1}"),
            "a&lt;b &amp; &quot;c&quot;\u{FFFD}"
        );
    }
}
