//! Vertex colours (glTF `COLOR_0`) for the rasterizer, shared by the resolve pass's
//! `VERTEX_COLOR` variant (`shaders/common/raster_shade.glsl`, `shaders/raster_resolve.comp`)
//! and the CPU reference (`src/reference/vertex_color.rs`).
//!
//! glTF's base colour is `baseColorFactor * baseColorTexture * COLOR_0` (linear RGBA; `COLOR_0`
//! without alpha has alpha 1). The resolve pass multiplies the sample by the pixel's vertex
//! colour before the Lambert factor; the factor is applied to the composite after it, as for
//! scenes without colours. The colour is interpolated with the pixel's weights (perspective
//! correct where the frame is) as `c0 + b1 (c1 - c0) + b2 (c2 - c0)`: three equal corners give
//! exactly `c0`, so a white `COLOR_0` multiplies by exactly 1.0, the identity in IEEE
//! arithmetic, and the frame is the one without colours bit for bit.
//!
//! The colours lie beside the records (three a record, like the tangents of
//! [`crate::params::bump`]), so [`RasterTri`](crate::params::raster::RasterTri) and every
//! render without colours stay as they are.

use std::sync::Arc;

use anyhow::{ensure, Result};

use crate::mesh::Mesh;
use crate::params::raster::RasterTri;

/// The colours of a frame's records: three per record (its vertex order), linear RGBA.
#[derive(Debug, Clone)]
pub struct VertexColors {
    /// Three colours per record, in record order.
    pub colors: Arc<[[f32; 4]]>,
}

impl VertexColors {
    /// The records' colours from one colour per vertex of `mesh` (`per_vertex`; `what` names
    /// the mesh in errors): a record vertex at a corner takes its colour, one that clipping made
    /// the colours interpolated by its barycentric coordinates in the mesh triangle
    /// ([`crate::params::corners::record_corners`], as the tangents). Non-finite colours are refused.
    pub fn for_records(
        mesh: &Mesh,
        per_vertex: &[[f32; 4]],
        tris: &[RasterTri],
        what: &str,
    ) -> Result<Self> {
        ensure!(
            per_vertex.len() == mesh.positions.len(),
            "{what}: {} vertex colours for {} vertices",
            per_vertex.len(),
            mesh.positions.len()
        );
        if let Some(i) = per_vertex
            .iter()
            .position(|c| !c.iter().all(|x| x.is_finite()))
        {
            anyhow::bail!(
                "{what}: vertex {i}: COLOR_0 {:?} is not finite",
                per_vertex[i]
            );
        }
        let corners: Vec<[[f32; 4]; 3]> = mesh
            .indices
            .iter()
            .map(|t| t.map(|i| per_vertex[i as usize]))
            .collect();
        let colors = crate::params::corners::record_corners(mesh, &corners, tris, "corner colours")
            .map_err(|e| anyhow::anyhow!("{what}: {e}"))?;
        Ok(Self {
            colors: colors.into(),
        })
    }

    /// Bytes of the records' colours (16 a vertex, three a record).
    pub fn bytes(records: u64) -> u64 {
        records.saturating_mul(48)
    }
}
