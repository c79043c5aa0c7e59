//! Tangent frames for bump and normal mapping ([`crate::params::bump`]): per-corner tangents of
//! a [`Mesh`] from its uv by MikkTSpace (the `mikktspace` crate, the tangent basis glTF and the
//! common bakers assume), or given ones (a glTF `TANGENT` attribute), and the per-record
//! tangents the resolve pass reads (three a record, beside the records rather than inside
//! them, so [`RasterTri`] and everything sized by it stays as it is).

use anyhow::{bail, ensure, Result};

use crate::mesh::Mesh;
use crate::params::raster::RasterTri;

/// One tangent per corner of each mesh triangle: `xyz` (unit, in the surface along +u) and the
/// bitangent sign `w` (`B = w cross(N, T)` runs along +v), as MikkTSpace and glTF define them.
pub type CornerTangents = Vec<[[f32; 4]; 3]>;

struct Geometry<'a> {
    mesh: &'a Mesh,
    out: &'a mut CornerTangents,
}

impl mikktspace::Geometry for Geometry<'_> {
    fn num_faces(&self) -> usize {
        self.mesh.indices.len()
    }
    fn num_vertices_of_face(&self, _face: usize) -> usize {
        3
    }
    fn position(&self, face: usize, vert: usize) -> [f32; 3] {
        self.mesh.positions[self.mesh.indices[face][vert] as usize]
    }
    fn normal(&self, face: usize, vert: usize) -> [f32; 3] {
        self.mesh.normals[self.mesh.indices[face][vert] as usize]
    }
    fn tex_coord(&self, face: usize, vert: usize) -> [f32; 2] {
        self.mesh.uvs[self.mesh.indices[face][vert] as usize]
    }
    fn set_tangent_encoded(&mut self, tangent: [f32; 4], face: usize, vert: usize) {
        self.out[face][vert] = tangent;
    }
}

/// Twice the uv area of triangle `t` of `mesh` (f64, signed).
fn uv_area(mesh: &Mesh, t: [u32; 3]) -> f64 {
    let uv = t.map(|i| mesh.uvs[i as usize].map(f64::from));
    (uv[1][0] - uv[0][0]) * (uv[2][1] - uv[0][1]) - (uv[2][0] - uv[0][0]) * (uv[1][1] - uv[0][1])
}

/// MikkTSpace tangents of `mesh` (named `what` in errors), one per triangle corner. Refused
/// when no triangle has a uv area (a mesh without texture coordinates: an OBJ without `vt`
/// reads as all zeros), since then no tangent exists anywhere; triangles whose own uv area is
/// 0 get MikkTSpace's fallback.
pub fn mikktspace(mesh: &Mesh, what: &str) -> Result<CornerTangents> {
    ensure!(
        mesh.indices.iter().any(|&t| uv_area(mesh, t) != 0.0),
        "{what}: the mesh has no texture coordinates (every triangle's uv area is 0), and bump \
         and normal maps take their tangents from the uv"
    );
    let mut out = vec![[[1.0, 0.0, 0.0, 1.0]; 3]; mesh.indices.len()];
    let ok = mikktspace::generate_tangents(&mut Geometry {
        mesh,
        out: &mut out,
    });
    ensure!(
        ok,
        "{what}: MikkTSpace could not compute the mesh's tangents"
    );
    for (k, c) in out.iter_mut().enumerate() {
        for t in c.iter_mut() {
            ensure!(
                t.iter().all(|x| x.is_finite()),
                "{what}: triangle {k}: MikkTSpace gave a non-finite tangent {t:?}"
            );
            // The sign exactly +-1 (both backends read it as given).
            t[3] = if t[3] < 0.0 { -1.0 } else { 1.0 };
        }
    }
    Ok(out)
}

/// Per-vertex tangents (`xyz`, sign `w`: a glTF `TANGENT` attribute) as corner tangents of
/// `mesh`, checked finite with `w` = +-1 (glTF's rule).
pub fn from_vertices(mesh: &Mesh, tangents: &[[f32; 4]], what: &str) -> Result<CornerTangents> {
    ensure!(
        tangents.len() == mesh.positions.len(),
        "{what}: {} tangents for {} vertices",
        tangents.len(),
        mesh.positions.len()
    );
    for (i, t) in tangents.iter().enumerate() {
        if !t.iter().all(|x| x.is_finite()) || (t[3] != 1.0 && t[3] != -1.0) {
            bail!("{what}: vertex {i}: TANGENT {t:?} is not finite with w = 1 or -1");
        }
    }
    Ok(mesh
        .indices
        .iter()
        .map(|t| t.map(|i| tangents[i as usize]))
        .collect())
}

/// The tangents of every record (three each, in the record's vertex order), from the corner
/// tangents of the mesh triangle it came from ([`crate::params::corners::record_corners`]). The sign `w` is one per mesh
/// triangle (that of the sum of its corners' signs), so the two backends never meet a sign
/// change inside a triangle.
pub fn record_tangents(
    mesh: &Mesh,
    corners: &CornerTangents,
    tris: &[RasterTri],
) -> Result<Vec<[f32; 4]>> {
    let mut out = crate::params::corners::record_corners(mesh, corners, tris, "corner tangents")?;
    for (r, chunk) in tris.iter().zip(out.chunks_exact_mut(3)) {
        let c = corners[r.id as usize];
        let sign = if c[0][3] + c[1][3] + c[2][3] < 0.0 {
            -1.0
        } else {
            1.0
        };
        for t in chunk {
            t[3] = sign;
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_uv_aligned_quad_has_tangent_plus_x() {
        let mesh = Mesh {
            positions: vec![
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [1.0, 1.0, 0.0],
                [0.0, 1.0, 0.0],
            ],
            normals: vec![[0.0, 0.0, 1.0]; 4],
            uvs: vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]],
            indices: vec![[0, 1, 2], [0, 2, 3]],
        };
        let t = mikktspace(&mesh, "quad").unwrap();
        for c in t.iter().flatten() {
            assert!((c[0] - 1.0).abs() < 1e-6 && c[1].abs() < 1e-6 && c[2].abs() < 1e-6);
            assert_eq!(c[3], 1.0, "B = cross(N, T) = +y = +v");
        }
    }

    #[test]
    fn no_uv_is_refused_by_name() {
        let mesh = Mesh {
            positions: vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0]],
            normals: vec![[0.0, 0.0, 1.0]; 3],
            uvs: vec![[0.0, 0.0]; 3],
            indices: vec![[0, 1, 2]],
        };
        let e = mikktspace(&mesh, "mesh flat.obj").unwrap_err().to_string();
        assert!(
            e.contains("flat.obj") && e.contains("no texture coordinates"),
            "{e}"
        );
    }
}
