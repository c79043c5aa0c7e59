//! Per-corner mesh attributes carried to the setup's records: a record keeps its mesh
//! triangle's corner values where its vertices are the triangle's, and gets them by barycentric
//! interpolation where clipping made the vertex. The tangents ([`crate::tangent`]) and the
//! vertex colours ([`crate::params::vertex_color`]) both ride beside the records this way.

use anyhow::{ensure, Result};

use crate::mesh::Mesh;
use crate::params::raster::RasterTri;

/// A per-corner attribute (`corners`, one value per corner of each mesh triangle; `what` names
/// it in errors) at every record's vertices (three a record, in its vertex order). A record
/// vertex at a corner's position takes that corner's value; one that clipping made (inside an
/// edge) the values interpolated by its barycentric coordinates in the mesh triangle, solved
/// from the positions in f64 (the setup interpolated the position with the same weights).
/// Shared by the tangents ([`crate::tangent`]) and the vertex colours
/// ([`crate::params::vertex_color::VertexColors`]).
pub fn record_corners<const N: usize>(
    mesh: &Mesh,
    corners: &[[[f32; N]; 3]],
    tris: &[RasterTri],
    what: &str,
) -> Result<Vec<[f32; N]>> {
    ensure!(
        corners.len() == mesh.indices.len(),
        "{} {what} for {} triangles",
        corners.len(),
        mesh.indices.len()
    );
    let mut out = Vec::with_capacity(3 * tris.len());
    for r in tris {
        let k = r.id as usize;
        ensure!(
            k < mesh.indices.len(),
            "record of triangle {k}: no such triangle"
        );
        let p = mesh.indices[k].map(|i| mesh.positions[i as usize]);
        let c = corners[k];
        for v in r.pos {
            let t = match (0..3).find(|&j| p[j] == v) {
                Some(j) => c[j],
                None => {
                    let b = barycentric(p, v);
                    std::array::from_fn(|a| {
                        (b[0] * c[0][a] as f64 + b[1] * c[1][a] as f64 + b[2] * c[2][a] as f64)
                            as f32
                    })
                }
            };
            out.push(t);
        }
    }
    Ok(out)
}

/// The barycentric coordinates of `v` in triangle `p` (least squares in its plane; a
/// degenerate triangle gives vertex 0's).
fn barycentric(p: [[f32; 3]; 3], v: [f32; 3]) -> [f64; 3] {
    let d = |a: [f32; 3], b: [f32; 3]| -> [f64; 3] {
        std::array::from_fn(|i| a[i] as f64 - b[i] as f64)
    };
    let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let (e1, e2, e) = (d(p[1], p[0]), d(p[2], p[0]), d(v, p[0]));
    let (a, b, c) = (dot(e1, e1), dot(e1, e2), dot(e2, e2));
    let det = a * c - b * b;
    if det <= 0.0 || !det.is_finite() {
        return [1.0, 0.0, 0.0];
    }
    let (r1, r2) = (dot(e, e1), dot(e, e2));
    let b1 = (c * r1 - b * r2) / det;
    let b2 = (a * r2 - b * r1) / det;
    [1.0 - b1 - b2, b1, b2]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn barycentric_recovers_an_edge_point() {
        let p = [[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [0.0, 2.0, 1.0]];
        let b = barycentric(p, [1.0, 0.0, 0.0]);
        assert!((b[0] - 0.5).abs() < 1e-12 && (b[1] - 0.5).abs() < 1e-12 && b[2].abs() < 1e-12);
    }
}
