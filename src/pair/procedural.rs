//! Procedural textures on both sides: `shaders/procedural.comp` and the CPU reference
//! ([`crate::reference::procedural`]) from the same parameters, the shared step of the
//! procedural cases and the demo's figures.
//!
//! Tolerance: exact. Both sides evaluate the same integer definition of every texel (no float
//! arithmetic), so the GPU's packed RGBA8 words equal the reference's bit for bit.

use anyhow::Result;

use crate::compare::{Field, Tolerance};
use crate::gpu::{Gpu, SubmitStats};
use crate::params::procedural::ProceduralParams;

/// Both sides' texels as fields, with the GPU submission's stats.
pub struct Run {
    /// `procedural.comp`'s texels.
    pub gpu: Field,
    /// The CPU reference's texels.
    pub reference: Field,
    /// The GPU dispatch's statistics (its time, where timestamps are on).
    pub stats: SubmitStats,
}

/// The bound that relates the two: exact (see the module's doc).
pub const TOLERANCE: Tolerance = Tolerance::Exact;

/// Run `p` on the GPU and on the CPU.
pub fn run(gpu: &Gpu, p: &ProceduralParams) -> Result<Run> {
    let (texels, stats) = crate::gpu::ops::procedural::procedural(gpu, p)?;
    let expected = crate::reference::procedural::procedural(p);
    Ok(Run {
        gpu: Field::from_packed_rgba8(p.width, p.height, &texels),
        reference: Field::from_packed_rgba8(p.width, p.height, &expected),
        stats,
    })
}
