//! The conformance runner: selects cases (filter, shard, expectations), runs them with flake
//! retries, classifies each against its expectation, and writes the reports (text, JSON, JUnit,
//! HTML). `texmap conformance` is its command line; CI jobs on lavapipe are its users, in the way
//! deqp-runner drives the Khronos CTS. One run may cover several devices in turn
//! ([`DeviceRun`]): the reports then hold every device's results side by side.

pub mod expectations;
pub mod html;
pub mod junit;

use std::path::Path;
use std::time::Duration;

use serde::Serialize;

use crate::cases::{run_case, Case, CaseReport};
use crate::gpu::{DeviceInfo, Gpu};
pub use expectations::{Expect, Expectations, ExpectationsError};

/// `--shard K/N`: the K-th (1-based) of N deterministic shares of the matching cases.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// 1-based index.
    pub index: u32,
    /// Number of shards.
    pub count: u32,
}

impl std::str::FromStr for Shard {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        let bad = || format!("shard {s:?}: expected K/N with 1 <= K <= N, e.g. 2/4");
        let (k, n) = s.split_once('/').ok_or_else(bad)?;
        let index: u32 = k.trim().parse().map_err(|_| bad())?;
        let count: u32 = n.trim().parse().map_err(|_| bad())?;
        if count == 0 || index == 0 || index > count {
            return Err(bad());
        }
        Ok(Self { index, count })
    }
}

impl Shard {
    /// Keeps the cases of this shard: case `i` of the list goes to shard `i mod N + 1`, so the N
    /// shards partition the list and their sizes differ by at most one, on any machine (the
    /// registry's order is fixed by the code, not by the device).
    pub fn select<T>(&self, list: Vec<T>) -> Vec<T> {
        list.into_iter()
            .enumerate()
            .filter(|(i, _)| (*i as u32) % self.count + 1 == self.index)
            .map(|(_, c)| c)
            .collect()
    }
}

/// How a case ended, measured against its expectation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Verdict {
    /// Passed, and nothing expected otherwise.
    Pass,
    /// Failed with no expectation: fails the run.
    Fail,
    /// Failed, and the baseline says it fails.
    ExpectedFail,
    /// Passed although the baseline says it fails (fails the run under `--strict`).
    UnexpectedPass,
    /// A known flake that passed on a retry (or failed every try: then it is `Fail`).
    Flake,
    /// Not run: the baseline skips it.
    Skip,
}

impl Verdict {
    /// The word printed for it.
    pub fn word(self) -> &'static str {
        match self {
            Verdict::Pass => "PASS",
            Verdict::Fail => "FAIL",
            Verdict::ExpectedFail => "XFAIL",
            Verdict::UnexpectedPass => "XPASS",
            Verdict::Flake => "FLAKE",
            Verdict::Skip => "SKIP",
        }
    }

    /// Whether this verdict meets its expectation (`strict`: an unexpected pass does not).
    pub fn ok(self, strict: bool) -> bool {
        match self {
            Verdict::Fail => false,
            Verdict::UnexpectedPass => !strict,
            _ => true,
        }
    }
}

/// One case's outcome: its last report (none when skipped), the tries and the verdict.
#[derive(Debug, Clone, Serialize)]
pub struct Outcome {
    /// Case name.
    pub name: String,
    /// The verdict against the expectation.
    pub verdict: Verdict,
    /// Runs made (0 when skipped; more than 1 for a retried flake).
    pub tries: u32,
    /// The expectation's reason, when a rule matched.
    pub reason: Option<String>,
    /// The report of the last try.
    pub report: Option<CaseReport>,
}

impl Outcome {
    /// Time of all tries.
    pub fn duration(&self) -> Duration {
        self.report.as_ref().map_or(Duration::ZERO, |r| r.duration)
    }

    /// The first failing check, error or validation message of the last try.
    pub fn failure_message(&self) -> Option<String> {
        let r = self.report.as_ref()?;
        if r.passed {
            return None;
        }
        r.error
            .clone()
            .or_else(|| r.failures.first().cloned())
            .or_else(|| {
                r.validation_errors
                    .first()
                    .map(|v| format!("validation: {v}"))
            })
    }

    /// One line for logs: verdict, name, time, and why it failed.
    pub fn line(&self) -> String {
        let mut s = format!(
            "{} {} ({:.1} ms",
            self.verdict.word(),
            self.name,
            self.duration().as_secs_f64() * 1e3
        );
        if self.tries > 1 {
            s.push_str(&format!(", {} tries", self.tries));
        }
        s.push(')');
        if let Some(r) = &self.reason {
            s.push_str(&format!(" # {r}"));
        }
        s
    }
}

/// One device's share of a run: what it is, and its outcomes (or why it could not run).
#[derive(Debug, Clone, Serialize)]
pub struct DeviceRun {
    /// The short name in JUnit class names, HTML columns and evidence folders (`llvmpipe`,
    /// `swiftshader-driver`), unique within the run.
    pub label: String,
    /// What `--device` said for it (`#1`, `swiftshader`).
    pub spec: String,
    /// The device, when it opened.
    pub device: Option<DeviceInfo>,
    /// Why the device could not run the suite; its `cases` then hold the one failure
    /// [`DEVICE_CASE`] with this reason.
    pub error: Option<String>,
    /// Counts over `cases`.
    pub summary: Summary,
    /// The cases' outcomes, in run order.
    pub cases: Vec<Outcome>,
}

/// The name of the failure a device that cannot run gets in place of its cases.
pub const DEVICE_CASE: &str = "device/open";

impl DeviceRun {
    /// A device that ran the suite.
    pub fn ran(label: String, spec: String, device: DeviceInfo, cases: Vec<Outcome>) -> Self {
        Self {
            label,
            spec,
            device: Some(device),
            error: None,
            summary: Summary::of(&cases),
            cases,
        }
    }

    /// A device that could not run, named: one failing outcome [`DEVICE_CASE`] says why, so
    /// every report shows it as this device's failure.
    pub fn failed(label: String, spec: String, device: Option<DeviceInfo>, error: String) -> Self {
        let cases = vec![Outcome {
            name: DEVICE_CASE.into(),
            verdict: Verdict::Fail,
            tries: 1,
            reason: None,
            report: Some(CaseReport::not_run(DEVICE_CASE, error.clone())),
        }];
        Self {
            label,
            spec,
            device,
            error: Some(error),
            summary: Summary::of(&cases),
            cases,
        }
    }

    /// The device's name for titles: its Vulkan name, or the label when it never opened.
    pub fn title(&self) -> String {
        match &self.device {
            Some(d) => d.name.clone(),
            None => self.label.clone(),
        }
    }
}

/// Makes `labels` unique by appending `-2`, `-3`, ... to repeats (two identical GPUs).
pub fn unique_labels(labels: Vec<String>) -> Vec<String> {
    let mut out: Vec<String> = Vec::with_capacity(labels.len());
    for l in labels {
        let mut candidate = l.clone();
        let mut n = 1;
        while out.contains(&candidate) {
            n += 1;
            candidate = format!("{l}-{n}");
        }
        out.push(candidate);
    }
    out
}

/// What the runner is told.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// The baseline.
    pub expectations: Expectations,
    /// Extra tries for a case the baseline marks as a flake.
    pub flake_retries: u32,
}

/// The text of a panic's payload (`panic!` with a message gives a `&str` or a `String`).
fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    payload
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "a panic without a message".into())
}

/// One try of `case`, so that neither a lost device nor a panic sinks the cases after it: a
/// panic becomes the case's failure with its message, and after a loss (or a panic, which may
/// leave the device's locks poisoned) `reopen` gives the next case a fresh device. The lost
/// `Gpu` is dropped, which leaks its objects rather than free what the GPU may still use.
fn try_case(
    gpu: &mut Gpu,
    reopen: &mut dyn FnMut() -> anyhow::Result<Gpu>,
    case: &Case,
    evidence: &Path,
) -> CaseReport {
    if let Some(cause) = gpu.lost() {
        // Lost by an earlier case whose reopening failed: try again, or say why it did not run.
        match reopen() {
            // A lost device leaks its objects on drop.
            Ok(fresh) => *gpu = fresh,
            Err(e) => {
                return CaseReport::not_run(
                    &case.name,
                    format!("not run: the GPU was lost ({cause}) and could not be reopened: {e:#}"),
                )
            }
        }
    }
    let start = std::time::Instant::now();
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        run_case(gpu, case, evidence)
    }));
    let panicked = result.is_err();
    let mut report = result.unwrap_or_else(|payload| {
        let mut r = CaseReport::not_run(
            &case.name,
            format!("the case panicked: {}", panic_message(payload.as_ref())),
        );
        r.validation_errors = gpu.take_validation_errors();
        r.duration = start.elapsed();
        r
    });
    let lost = gpu.lost();
    if let Some(cause) = &lost {
        report.passed = false;
        let what = format!(
            "the GPU was lost during this case ({cause}); the cases after it run on a fresh device"
        );
        match &report.error {
            None => report.error = Some(what),
            Some(e) if !e.contains("lost") => report.notes.push(what),
            Some(_) => {}
        }
    }
    if lost.is_some() || panicked {
        // What the layer says while the old device is dropped belongs to this case.
        let sink = gpu.validation_sink();
        match reopen() {
            Ok(fresh) => {
                let old = std::mem::replace(gpu, fresh);
                // Dropping a device a panic left half-used may panic on a poisoned lock: that
                // leaks what is left of it, and the run goes on.
                let dropped =
                    std::panic::catch_unwind(std::panic::AssertUnwindSafe(move || drop(old)));
                if dropped.is_err() {
                    report
                        .notes
                        .push("the old device could not be closed cleanly (leaked)".into());
                }
                report.validation_errors.extend(sink.take_errors());
            }
            Err(e) => report
                .notes
                .push(format!("a fresh device could not be opened: {e:#}")),
        }
        report.passed &= report.validation_errors.is_empty();
    }
    report
}

/// Runs `cases` in order, calling `progress` after each with the outcome; failed comparisons leave
/// their evidence under `evidence`. A case that loses the device or panics fails with the reason,
/// and the device is replaced by `reopen()` for the cases after it.
pub fn run(
    gpu: &mut Gpu,
    reopen: &mut dyn FnMut() -> anyhow::Result<Gpu>,
    cases: &[Case],
    opts: &RunOptions,
    evidence: &Path,
    mut progress: impl FnMut(&Outcome),
) -> Vec<Outcome> {
    let mut out = Vec::with_capacity(cases.len());
    for case in cases {
        let rule = opts.expectations.rule_for(&case.name);
        let expect = rule.map(|r| r.expect);
        let reason = rule
            .filter(|r| !r.reason.is_empty())
            .map(|r| r.reason.clone());
        let outcome = if expect == Some(Expect::Skip) {
            Outcome {
                name: case.name.clone(),
                verdict: Verdict::Skip,
                tries: 0,
                reason,
                report: None,
            }
        } else {
            let max_tries = if expect == Some(Expect::Flake) {
                opts.flake_retries.saturating_add(1)
            } else {
                1
            };
            let mut tries = 0;
            let mut total = Duration::ZERO;
            let mut report = loop {
                tries += 1;
                let r = try_case(gpu, reopen, case, evidence);
                total += r.duration;
                if r.passed || tries >= max_tries {
                    break r;
                }
            };
            report.duration = total;
            let verdict = match (expect, report.passed) {
                (None, true) => Verdict::Pass,
                (None, false) | (Some(Expect::Flake), false) => Verdict::Fail,
                (Some(Expect::Flake), true) => Verdict::Flake,
                (Some(Expect::Fail), false) => Verdict::ExpectedFail,
                (Some(Expect::Fail), true) => Verdict::UnexpectedPass,
                (Some(Expect::Skip), _) => unreachable!("skips are not run"),
            };
            Outcome {
                name: case.name.clone(),
                verdict,
                tries,
                reason,
                report: Some(report),
            }
        };
        progress(&outcome);
        out.push(outcome);
    }
    out
}

/// Counts per verdict, in the order the summary prints them.
#[derive(Debug, Clone, Copy, Default, Serialize)]
pub struct Summary {
    /// [`Verdict::Pass`].
    pub passed: usize,
    /// [`Verdict::Fail`].
    pub failed: usize,
    /// [`Verdict::ExpectedFail`].
    pub expected_failures: usize,
    /// [`Verdict::UnexpectedPass`].
    pub unexpected_passes: usize,
    /// [`Verdict::Flake`].
    pub flakes: usize,
    /// [`Verdict::Skip`].
    pub skipped: usize,
}

impl Summary {
    /// The sum of `parts` (the whole of a run over several devices).
    pub fn total(parts: &[Summary]) -> Self {
        let mut s = Self::default();
        for p in parts {
            s.passed += p.passed;
            s.failed += p.failed;
            s.expected_failures += p.expected_failures;
            s.unexpected_passes += p.unexpected_passes;
            s.flakes += p.flakes;
            s.skipped += p.skipped;
        }
        s
    }

    /// Counts `outcomes`.
    pub fn of(outcomes: &[Outcome]) -> Self {
        let mut s = Self::default();
        for o in outcomes {
            *match o.verdict {
                Verdict::Pass => &mut s.passed,
                Verdict::Fail => &mut s.failed,
                Verdict::ExpectedFail => &mut s.expected_failures,
                Verdict::UnexpectedPass => &mut s.unexpected_passes,
                Verdict::Flake => &mut s.flakes,
                Verdict::Skip => &mut s.skipped,
            } += 1;
        }
        s
    }

    /// Every case met its expectation.
    pub fn ok(&self, strict: bool) -> bool {
        self.failed == 0 && (!strict || self.unexpected_passes == 0)
    }

    /// `N passed, N failed` first (the line CI tools read), then the other classes.
    pub fn line(&self) -> String {
        format!(
            "{} passed, {} failed, {} skipped ({} expected failures, {} unexpected passes, {} flakes)",
            self.passed + self.flakes,
            self.failed,
            self.skipped,
            self.expected_failures,
            self.unexpected_passes,
            self.flakes
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_partition_the_list_in_near_equal_parts() {
        let list: Vec<u32> = (0..103).collect();
        for n in 1..=9u32 {
            let mut seen = vec![0u32; list.len()];
            let mut sizes = Vec::new();
            for k in 1..=n {
                let part = Shard { index: k, count: n }.select(list.clone());
                sizes.push(part.len());
                for i in part {
                    seen[i as usize] += 1;
                }
            }
            assert!(
                seen.iter().all(|&c| c == 1),
                "{n} shards: each case in exactly one"
            );
            let (lo, hi) = (sizes.iter().min().unwrap(), sizes.iter().max().unwrap());
            assert!(hi - lo <= 1, "{n} shards: sizes {sizes:?}");
        }
    }

    #[test]
    fn shard_syntax() {
        assert_eq!("2/3".parse::<Shard>(), Ok(Shard { index: 2, count: 3 }));
        for bad in ["0/3", "4/3", "a/b", "3", "1/0", "-1/2", ""] {
            assert!(bad.parse::<Shard>().is_err(), "{bad}");
        }
    }

    #[test]
    fn a_device_that_cannot_run_is_one_named_failure() {
        let r = DeviceRun::failed(
            "swiftshader-driver".into(),
            "#0".into(),
            None,
            "missing required features shaderInt64".into(),
        );
        assert_eq!(r.summary.failed, 1);
        assert!(!r.summary.ok(false));
        assert_eq!(r.cases[0].name, DEVICE_CASE);
        assert_eq!(
            r.cases[0].failure_message().as_deref(),
            Some("missing required features shaderInt64")
        );
        assert_eq!(r.title(), "swiftshader-driver");
        let total = Summary::total(&[r.summary, Summary::default()]);
        assert_eq!(total.failed, 1);
    }

    #[test]
    fn repeated_labels_get_a_number() {
        let l = unique_labels(vec!["a".into(), "b".into(), "a".into(), "a".into()]);
        assert_eq!(l, ["a", "b", "a-2", "a-3"]);
    }

    #[test]
    fn verdicts_and_strictness() {
        assert!(!Verdict::Fail.ok(false));
        assert!(Verdict::ExpectedFail.ok(true));
        assert!(Verdict::UnexpectedPass.ok(false));
        assert!(!Verdict::UnexpectedPass.ok(true));
    }
}
