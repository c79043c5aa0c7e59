//! The registry of named conformance cases. The Rust tests and `texmap conformance` run the same
//! cases; each case runs a GPU op and its CPU reference and returns comparisons, and every failed
//! comparison leaves its evidence (GPU image, reference, mask, heatmap) under a known folder.
//!
//! A feature adds `pub fn cases() -> Vec<Case>` in `src/cases/<feature>.rs` and one line to
//! [`all`]. Case names are `<feature>/<what>`.

pub mod bump;
pub mod lod;
pub mod mip;
pub mod noise;
pub mod probes;
pub mod procedural;
pub mod raster;
pub mod sample2d;
mod sampler;
pub mod volume;

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::Result;
use serde::Serialize;

pub use crate::compare::checks::{CaseResult, Check};
use crate::compare::write_evidence;
use crate::gpu::Gpu;

type CaseFn = Box<dyn Fn(&Gpu) -> Result<CaseResult> + Send + Sync>;

/// A named case: runs the GPU and the reference on the same inputs and compares.
pub struct Case {
    /// `<feature>/<what>`.
    pub name: String,
    run: CaseFn,
}

impl Case {
    /// A case named `name` running `f`.
    pub fn new(
        name: impl Into<String>,
        f: impl Fn(&Gpu) -> Result<CaseResult> + Send + Sync + 'static,
    ) -> Self {
        Self {
            name: name.into(),
            run: Box::new(f),
        }
    }
}

/// Every registered case.
pub fn all() -> Vec<Case> {
    let mut cases = Vec::new();
    cases.extend(procedural::cases());
    cases.extend(sample2d::cases());
    cases.extend(volume::cases());
    cases.extend(noise::cases());
    cases.extend(mip::cases());
    cases.extend(raster::cases());
    cases.extend(bump::cases());
    cases.extend(lod::cases());
    cases.extend(probes::cases());
    assert_unique(&cases);
    cases
}

/// Panics naming every case name registered more than once: a name is how filters,
/// expectations, reports and evidence folders find a case, so two cases must not share one.
pub fn assert_unique(cases: &[Case]) {
    let mut seen = std::collections::HashSet::new();
    let mut twice: Vec<&str> = cases
        .iter()
        .filter(|c| !seen.insert(c.name.as_str()))
        .map(|c| c.name.as_str())
        .collect();
    twice.sort_unstable();
    twice.dedup();
    assert!(
        twice.is_empty(),
        "case names registered more than once: {}",
        twice.join(", ")
    );
}

/// Cases whose name contains `filter` (`*` matches any run of characters).
pub fn matching(filter: &str) -> Vec<Case> {
    all()
        .into_iter()
        .filter(|c| glob_match(filter, &c.name))
        .collect()
}

/// Whether `pattern` matches the whole of `name`, `*` standing for any run of characters (the
/// expectations' patterns; `--filter` instead matches a part of the name).
pub fn glob_full(pattern: &str, name: &str) -> bool {
    let parts: Vec<&str> = pattern.split('*').collect();
    let (first, last) = (parts[0], parts[parts.len() - 1]);
    if parts.len() == 1 {
        return pattern == name;
    }
    if !name.starts_with(first) || name.len() < first.len() + last.len() || !name.ends_with(last) {
        return false;
    }
    // Greedy left to right over the middle parts, between the fixed prefix and suffix.
    let mut rest = &name[first.len()..name.len() - last.len()];
    for part in &parts[1..parts.len() - 1] {
        match rest.find(part) {
            Some(pos) => rest = &rest[pos + part.len()..],
            None => return false,
        }
    }
    true
}

fn glob_match(pattern: &str, name: &str) -> bool {
    if !pattern.contains('*') {
        return name.contains(pattern);
    }
    let parts: Vec<&str> = pattern.split('*').collect();
    let mut rest = name;
    for (i, part) in parts.iter().enumerate() {
        if part.is_empty() {
            continue;
        }
        match rest.find(part) {
            Some(pos) if i > 0 || pos == 0 => rest = &rest[pos + part.len()..],
            _ => return false,
        }
    }
    parts.last().is_none_or(|l| l.is_empty() || rest.is_empty())
}

/// The outcome of one case, as reported.
#[derive(Debug, Clone, Serialize)]
pub struct CaseReport {
    /// Case name.
    pub name: String,
    /// All checks passed, no error, no validation message.
    pub passed: bool,
    /// The error, when the case could not run.
    pub error: Option<String>,
    /// One line per comparison.
    pub checks: Vec<String>,
    /// The lines of the comparisons that failed.
    pub failures: Vec<String>,
    /// Where the evidence of failed comparisons went.
    pub evidence: Vec<PathBuf>,
    /// The case's notes.
    pub notes: Vec<String>,
    /// Validation-layer errors raised while it ran.
    pub validation_errors: Vec<String>,
    /// Run time.
    #[serde(serialize_with = "ser_ms")]
    pub duration: Duration,
}

fn ser_ms<S: serde::Serializer>(d: &Duration, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_f64(d.as_secs_f64() * 1e3)
}

/// Where tests put evidence: `$TEXMAP_EVIDENCE_DIR`, else `target/texmap-evidence`.
pub fn default_evidence_root() -> PathBuf {
    std::env::var_os("TEXMAP_EVIDENCE_DIR")
        .filter(|v| !v.is_empty())
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("target/texmap-evidence"))
}

fn slug(s: &str) -> String {
    s.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '.' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// Runs one case; failed comparisons leave evidence under `evidence_root/<case>/<n>-<what>/`.
pub fn run_case(gpu: &Gpu, case: &Case, evidence_root: &Path) -> CaseReport {
    let start = Instant::now();
    let outcome = (case.run)(gpu);
    let validation_errors = gpu.take_validation_errors();
    let mut report = CaseReport {
        name: case.name.clone(),
        passed: false,
        error: None,
        checks: Vec::new(),
        failures: Vec::new(),
        evidence: Vec::new(),
        notes: Vec::new(),
        validation_errors,
        duration: Duration::ZERO,
    };
    match outcome {
        Err(e) => report.error = Some(format!("{e:#}")),
        Ok(result) => {
            if result.checks.is_empty() {
                report.error = Some("the case made no comparison".into());
            }
            for (n, check) in result.checks.iter().enumerate() {
                report.checks.push(check.comparison.to_string());
                if !check.comparison.passed {
                    report.failures.push(check.comparison.to_string());
                    let dir = evidence_root
                        .join(slug(&case.name))
                        .join(format!("{n}-{}", slug(&check.comparison.what)));
                    match write_evidence(&dir, &check.comparison, &check.gpu, &check.reference) {
                        Ok(ev) => report.evidence.push(ev.dir),
                        Err(e) => report.notes.push(format!("evidence not written: {e:#}")),
                    }
                }
            }
            report.notes.extend(result.notes);
            report.passed = report.error.is_none()
                && report.validation_errors.is_empty()
                && result.checks.iter().all(|c| c.comparison.passed);
        }
    }
    report.duration = start.elapsed();
    report
}

impl CaseReport {
    /// A failed report of case `name` that ran nothing, with `error` as its reason.
    pub fn not_run(name: &str, error: String) -> Self {
        Self {
            name: name.to_string(),
            passed: false,
            error: Some(error),
            checks: Vec::new(),
            failures: Vec::new(),
            evidence: Vec::new(),
            notes: Vec::new(),
            validation_errors: Vec::new(),
            duration: Duration::ZERO,
        }
    }

    /// The report as text: a verdict line, then one indented line per check, note, error.
    pub fn text(&self) -> String {
        let mut s = format!(
            "{} {} ({:.1} ms)",
            if self.passed { "PASS" } else { "FAIL" },
            self.name,
            self.duration.as_secs_f64() * 1e3
        );
        for c in &self.checks {
            s.push_str(&format!("\n    {c}"));
        }
        for n in &self.notes {
            s.push_str(&format!("\n    note: {n}"));
        }
        if let Some(e) = &self.error {
            s.push_str(&format!("\n    error: {e}"));
        }
        for v in &self.validation_errors {
            s.push_str(&format!("\n    validation: {v}"));
        }
        for e in &self.evidence {
            s.push_str(&format!("\n    evidence: {}", e.display()));
        }
        s
    }
}

/// Runs the cases matching `filter` and panics with every failure's report and evidence path.
/// For `tests/<feature>.rs`.
pub fn assert_cases_pass(gpu: &Gpu, filter: &str) {
    let cases = matching(filter);
    assert!(!cases.is_empty(), "no case matches {filter:?}");
    let root = default_evidence_root();
    let failures: Vec<String> = cases
        .iter()
        .map(|c| run_case(gpu, c, &root))
        .filter(|r| !r.passed)
        .map(|r| r.text())
        .collect();
    assert!(
        failures.is_empty(),
        "{} of {} cases matching {filter:?} failed:\n{}",
        failures.len(),
        cases.len(),
        failures.join("\n")
    );
}

#[cfg(test)]
mod tests {
    use super::glob_match;

    #[test]
    fn filters() {
        assert!(glob_match("sample2d", "sample2d/bilinear"));
        assert!(glob_match("sample2d/*/repeat", "sample2d/bilinear/repeat"));
        assert!(!glob_match("sample2d/*/clamp", "sample2d/bilinear/repeat"));
        assert!(glob_match("*", "anything"));
    }

    #[test]
    fn every_registered_name_is_unique() {
        // all() asserts it; the count says the mip volume 1x1x1 cases are there under their own
        // names.
        let cases = super::all();
        let names: std::collections::HashSet<&str> =
            cases.iter().map(|c| c.name.as_str()).collect();
        assert_eq!(names.len(), cases.len());
        for n in [
            "mip/1x1/rgba8",
            "mip/1x1x1/rgba8",
            "mip/1x1x1/r32f",
            "mip/1x1x1/r8",
        ] {
            assert!(names.contains(n), "{n}");
        }
    }

    #[test]
    #[should_panic(expected = "registered more than once: a/b")]
    fn a_repeated_name_is_refused() {
        use super::{assert_unique, Case, CaseResult};
        let case = |n: &str| Case::new(n, |_| Ok(CaseResult::new()));
        assert_unique(&[case("a/b"), case("a/c"), case("a/b")]);
    }

    #[test]
    fn whole_name_globs() {
        use super::glob_full;
        assert!(glob_full("noise/*", "noise/fbm"));
        assert!(glob_full("*/fbm", "noise/fbm"));
        assert!(glob_full("a*b*c", "a-b-c"));
        assert!(glob_full("a*a", "aa"));
        assert!(!glob_full("a*a", "a"));
        assert!(!glob_full("noise", "noise/fbm"));
        assert!(!glob_full("a*b*c", "a-c-b"));
        assert!(glob_full("exact/name", "exact/name"));
    }
}
