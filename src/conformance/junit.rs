//! JUnit XML, the format CI test tabs read: one `testsuite`, one `testcase` per case with its
//! time; a failure gets a `failure` element (message: the failing check; text: the evidence
//! files), a skip a `skipped` element. Expected failures are reported as passing test cases with
//! the expectation in `system-out`, since they do not fail the run.

use std::fmt::Write as _;

use super::{Outcome, Summary, Verdict};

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

/// The JUnit document for `outcomes`, suite `suite` (e.g. `"texmap conformance on <device>"`);
/// with `strict`, an unexpected pass is a failure, as it is for the exit status.
pub fn document(suite: &str, outcomes: &[Outcome], strict: bool) -> String {
    let sum = Summary::of(outcomes);
    let failures = sum.failed + if strict { sum.unexpected_passes } else { 0 };
    let total: f64 = outcomes.iter().map(|o| o.duration().as_secs_f64()).sum();
    let mut x = String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    let _ = writeln!(
        x,
        "<testsuites name=\"texmap\" tests=\"{}\" failures=\"{}\" skipped=\"{}\" time=\"{total:.3}\">",
        outcomes.len(),
        failures,
        sum.skipped
    );
    let _ = writeln!(
        x,
        "  <testsuite name=\"{}\" tests=\"{}\" failures=\"{}\" errors=\"0\" skipped=\"{}\" time=\"{total:.3}\">",
        escape(suite),
        outcomes.len(),
        failures,
        sum.skipped
    );
    for o in outcomes {
        let (class, name) = o.name.rsplit_once('/').unwrap_or(("texmap", &o.name));
        let _ = write!(
            x,
            "    <testcase classname=\"{}\" name=\"{}\" time=\"{:.3}\"",
            escape(&class.replace('/', ".")),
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
    x.push_str("  </testsuite>\n</testsuites>\n");
    x
}

#[cfg(test)]
mod tests {
    use super::escape;

    #[test]
    fn escapes_markup_and_control_characters() {
        assert_eq!(
            escape("a<b & \"c\"\u{1}"),
            "a&lt;b &amp; &quot;c&quot;\u{FFFD}"
        );
    }
}
