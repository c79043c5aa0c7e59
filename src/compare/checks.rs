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
        let comparison = compare(what, &gpu, &reference, tol)?;
        self.checks.push(Check {
            comparison,
            gpu,
            reference,
        });
        Ok(())
    }

    /// Adds a note.
    pub fn note(&mut self, note: impl Into<String>) {
        self.notes.push(note.into());
    }
}
