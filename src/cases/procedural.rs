//! Cases for the procedural textures: GPU and CPU must agree bit for bit, since both evaluate
//! the same integer definitions.

use super::{Case, CaseResult};
use crate::pair::procedural as pair;
use crate::params::procedural::ProceduralParams;

/// The procedural cases: both kinds over sizes from 1x1 to a non-power-of-two 1000x500.
pub fn cases() -> Vec<Case> {
    let sizes: [(u32, u32); 5] = [(1, 1), (3, 7), (64, 64), (257, 129), (1000, 500)];
    let mut cases = Vec::new();
    for (w, h) in sizes {
        let checker = ProceduralParams::checkerboard(w, h, 8.min(w).min(h));
        let mut grid = ProceduralParams::uv_grid(w, h);
        grid.cells_x = grid.cells_x.min(w / grid.line_px).max(1);
        grid.cells_y = grid.cells_y.min(h / grid.line_px).max(1);
        for p in [checker, grid] {
            let name = format!("procedural/{}/{w}x{h}", p.kind().unwrap().name());
            cases.push(Case::new(name, move |gpu| {
                let run = pair::run(gpu, &p)?;
                let mut r = CaseResult::new();
                r.check(
                    "GPU procedural.comp vs CPU reference (integer arithmetic: bit for bit)",
                    run.gpu,
                    run.reference,
                    &pair::TOLERANCE,
                )?;
                Ok(r)
            }));
        }
    }
    cases
}
