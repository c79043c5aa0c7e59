//! A list of comparisons with notes: what one run of a GPU op against its reference produced.
//! The case registry, the command line and the demo all record their checks in it.

use crate::compare::{compare, Comparison, Field, Tolerance};

/// One comparison, with the fields it compared (kept for the evidence).
pub struct Check {
    /// The verdict.
    pub comparison: Comparison,
    /// GPU result.
    pub gpu: Field,
    /// CPU reference.
    pub reference: Field,
}

/// What a run produced: its comparisons and notes (e.g. "driver: no hermite filter").
#[derive(Default)]
pub struct CaseResult {
    /// The comparisons, in order.
    pub checks: Vec<Check>,
    /// Remarks shown in the report.
    pub notes: Vec<String>,
    /// Keep the verdicts only: each check's fields and per-pixel mask are dropped as it is
    /// recorded (what a command that prints verdicts needs; evidence needs them all).
    pub lean: bool,
}

impl CaseResult {
    /// An empty result.
    pub fn new() -> Self {
        Self::default()
    }

    /// Compares `gpu` with `reference` under `tol` and records it.
    pub fn check(
        &mut self,
        what: &str,
        gpu: Field,
        reference: Field,
        tol: &Tolerance,
    ) -> anyhow::Result<()> {
        let mut comparison = compare(what, &gpu, &reference, tol)?;
        let (gpu, reference) = if self.lean {
            comparison.mask = Vec::new();
            comparison.excess = Vec::new();
            let empty = |f: &Field| {
                Field::new(0, 0, f.channels, Vec::new()).with_range(f.range.0, f.range.1)
            };
            (empty(&gpu), empty(&reference))
        } else {
            (gpu, reference)
        };
        self.checks.push(Check {
            comparison,
            gpu,
            reference,
        });
        Ok(())
    }

    /// An empty result that keeps verdicts only ([`CaseResult::lean`]).
    pub fn lean() -> Self {
        Self {
            lean: true,
            ..Self::default()
        }
    }

    /// Adds a note.
    pub fn note(&mut self, note: impl Into<String>) {
        self.notes.push(note.into());
    }
}
