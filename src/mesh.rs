//! Triangle meshes as plain data: the built-in shapes of the seed (sphere, cylinder, plane) and
//! a few more (cube, torus), and Wavefront OBJ files through `tobj`.
//!
//! Conventions: triangle `k` is the `k`-th entry of [`Mesh::indices`] (OBJ polygons are fans
//! `v0, vi, vi+1` in file order); front faces are counter-clockwise seen from outside; texture
//! coordinates have the seed's (and OBJ's) lower-left origin: `v = 1` is the top row of the
//! image when the sampler's origin is `lower-left`.

use std::f64::consts::PI;
use std::path::Path;

use anyhow::{bail, ensure, Context, Result};

/// An indexed triangle list.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Mesh {
    /// Object-space positions.
    pub positions: Vec<[f32; 3]>,
    /// Unit normals, one per position.
    pub normals: Vec<[f32; 3]>,
    /// Texture coordinates, one per position (lower-left origin).
    pub uvs: Vec<[f32; 2]>,
    /// Triangles, three indices into the vertex arrays each.
    pub indices: Vec<[u32; 3]>,
}

/// Largest number of triangles a mesh may have (ids `k + 1` stay below 2^31).
pub const MAX_TRIANGLES: usize = 1 << 30;

impl Mesh {
    /// Number of triangles.
    pub fn triangles(&self) -> usize {
        self.indices.len()
    }

    /// Checks what the rasterizer relies on: at least one triangle, every index in range, the
    /// attribute arrays as long as the positions, every position finite.
    pub fn validate(&self) -> Result<()> {
        ensure!(!self.indices.is_empty(), "empty mesh: no triangles");
        ensure!(
            self.indices.len() <= MAX_TRIANGLES,
            "{} triangles exceed the limit of {MAX_TRIANGLES}",
            self.indices.len()
        );
        let n = self.positions.len();
        ensure!(
            self.normals.len() == n && self.uvs.len() == n,
            "mesh attribute arrays differ in length: {n} positions, {} normals, {} uvs",
            self.normals.len(),
            self.uvs.len()
        );
        for (i, p) in self.positions.iter().enumerate() {
            ensure!(
                p.iter().all(|c| c.is_finite()),
                "vertex {i}: position {p:?} is not finite"
            );
        }
        for (k, t) in self.indices.iter().enumerate() {
            for &i in t {
                ensure!(
                    (i as usize) < n,
                    "triangle {k}: index {i} out of range ({n} vertices)"
                );
            }
        }
        Ok(())
    }

    fn push(&mut self, p: [f64; 3], n: [f64; 3], uv: [f64; 2]) -> u32 {
        self.positions.push(p.map(|c| c as f32));
        self.normals.push(n.map(|c| c as f32));
        self.uvs.push(uv.map(|c| c as f32));
        (self.positions.len() - 1) as u32
    }

    /// The unit sphere at the origin with the seed's axes (`z` the pole, `x = sin(theta)
    /// cos(phi)`, `y = sin(theta) sin(phi)`), `segments` columns in `phi` and `rings` rows in
    /// `theta`, the seam column duplicated (`u = 0` and `u = 1`), `u = phi / 2pi`,
    /// `v = (pi - theta) / pi`. Each pole row is one triangle per column (no degenerate ones).
    pub fn sphere(segments: u32, rings: u32) -> Result<Self> {
        ensure!(
            (3..=4096).contains(&segments) && (2..=4096).contains(&rings),
            "sphere:{segments},{rings}: expected 3..=4096 segments and 2..=4096 rings"
        );
        let mut m = Mesh::default();
        let (s, r) = (segments as usize, rings as usize);
        for i in 0..=r {
            let theta = PI * i as f64 / r as f64;
            for j in 0..=s {
                let phi = 2.0 * PI * j as f64 / s as f64;
                let p = [
                    theta.sin() * phi.cos(),
                    theta.sin() * phi.sin(),
                    theta.cos(),
                ];
                m.push(p, p, [j as f64 / s as f64, (PI - theta) / PI]);
            }
        }
        let at = |i: usize, j: usize| (i * (s + 1) + j) as u32;
        for i in 0..r {
            for j in 0..s {
                // Counter-clockwise from outside: phi grows to the right, theta downwards.
                let (a, b, c, d) = (at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
                if i > 0 {
                    m.indices.push([a, b, d]);
                }
                if i + 1 < r {
                    m.indices.push([b, c, d]);
                }
            }
        }
        Ok(m)
    }

    /// The unit cylinder around `z` from `z = -1` to `1`, `segments` columns, with caps. Side:
    /// `u = phi / 2pi` (seam duplicated), `v = (z + 1) / 2`; caps: `u, v = (x + 1) / 2,
    /// (y + 1) / 2`.
    pub fn cylinder(segments: u32) -> Result<Self> {
        ensure!(
            (3..=65536).contains(&segments),
            "cylinder:{segments}: expected 3..=65536 segments"
        );
        let mut m = Mesh::default();
        let s = segments as usize;
        let base = m.positions.len() as u32;
        for j in 0..=s {
            let phi = 2.0 * PI * j as f64 / s as f64;
            let (c, sn) = (phi.cos(), phi.sin());
            let u = j as f64 / s as f64;
            m.push([c, sn, -1.0], [c, sn, 0.0], [u, 0.0]);
            m.push([c, sn, 1.0], [c, sn, 0.0], [u, 1.0]);
        }
        for j in 0..s as u32 {
            let (b0, t0, b1, t1) = (
                base + 2 * j,
                base + 2 * j + 1,
                base + 2 * j + 2,
                base + 2 * j + 3,
            );
            m.indices.push([b0, b1, t1]);
            m.indices.push([b0, t1, t0]);
        }
        for (z, nz) in [(-1.0, -1.0), (1.0, 1.0)] {
            let centre = m.push([0.0, 0.0, z], [0.0, 0.0, nz], [0.5, 0.5]);
            let rim = m.positions.len() as u32;
            for j in 0..s {
                let phi = 2.0 * PI * j as f64 / s as f64;
                let (c, sn) = (phi.cos(), phi.sin());
                m.push(
                    [c, sn, z],
                    [0.0, 0.0, nz],
                    [(c + 1.0) / 2.0, (sn + 1.0) / 2.0],
                );
            }
            for j in 0..s as u32 {
                let (a, b) = (rim + j, rim + (j + 1) % s as u32);
                m.indices.push(if nz > 0.0 {
                    [centre, a, b]
                } else {
                    [centre, b, a]
                });
            }
        }
        Ok(m)
    }

    /// The square `[-1, 1]^2` at `z = 0`, normal `+z`, `uv = ((x + 1) / 2, (y + 1) / 2)`.
    pub fn plane() -> Self {
        let mut m = Mesh::default();
        for (x, y) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
            m.push(
                [x, y, 0.0],
                [0.0, 0.0, 1.0],
                [(x + 1.0) / 2.0, (y + 1.0) / 2.0],
            );
        }
        m.indices = vec![[0, 1, 2], [0, 2, 3]];
        m
    }

    /// The cube `[-1, 1]^3`, each face its own four vertices with `uv` over `[0, 1]^2`.
    pub fn cube() -> Self {
        let mut m = Mesh::default();
        // Normal, and two axes spanning the face with (a x b) = normal.
        let faces: [([f64; 3], [f64; 3], [f64; 3]); 6] = [
            ([1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]),
            ([-1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, 1.0]),
            ([0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]),
            ([0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]),
            ([0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]),
            ([0.0, 0.0, -1.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0]),
        ];
        for (n, a, b) in faces {
            let base = m.positions.len() as u32;
            for (s, t) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
                let p = [0, 1, 2].map(|i| n[i] + s * a[i] + t * b[i]);
                m.push(p, n, [(s + 1.0) / 2.0, (t + 1.0) / 2.0]);
            }
            m.indices.push([base, base + 1, base + 2]);
            m.indices.push([base, base + 2, base + 3]);
        }
        m
    }

    /// A torus around `z`: major radius 1, minor radius 0.4, `segments` x `rings`, both seams
    /// duplicated, `u` around the axis, `v` around the tube.
    pub fn torus(segments: u32, rings: u32) -> Result<Self> {
        ensure!(
            (3..=4096).contains(&segments) && (3..=4096).contains(&rings),
            "torus:{segments},{rings}: expected 3..=4096 segments and rings"
        );
        let (big, small) = (1.0, 0.4);
        let mut m = Mesh::default();
        let (s, r) = (segments as usize, rings as usize);
        for i in 0..=r {
            let b = 2.0 * PI * i as f64 / r as f64;
            for j in 0..=s {
                let a = 2.0 * PI * j as f64 / s as f64;
                let n = [b.cos() * a.cos(), b.cos() * a.sin(), b.sin()];
                let p = [
                    (big + small * b.cos()) * a.cos(),
                    (big + small * b.cos()) * a.sin(),
                    small * b.sin(),
                ];
                m.push(p, n, [j as f64 / s as f64, i as f64 / r as f64]);
            }
        }
        let at = |i: usize, j: usize| (i * (s + 1) + j) as u32;
        for i in 0..r {
            for j in 0..s {
                let (a, b, c, d) = (at(i, j), at(i, j + 1), at(i + 1, j + 1), at(i + 1, j));
                m.indices.push([a, b, c]);
                m.indices.push([a, c, d]);
            }
        }
        Ok(m)
    }

    /// A mesh by name: `sphere[:SEG[,RINGS]]` (default 64, 32), `cylinder[:SEG]` (64),
    /// `plane`, `cube`, `torus[:SEG[,RINGS]]` (48, 24), or an OBJ file path.
    pub fn open(spec: &str) -> Result<Self> {
        let (name, args) = match spec.split_once(':') {
            Some((n, a)) => (n, Some(a)),
            None => (spec, None),
        };
        let nums = |def: &[u32]| -> Result<Vec<u32>> {
            let Some(a) = args else {
                return Ok(def.to_vec());
            };
            let v: Vec<u32> = a
                .split(',')
                .map(|s| s.trim().parse::<u32>())
                .collect::<Result<_, _>>()
                .map_err(|_| anyhow::anyhow!("mesh {spec:?}: expected integers after ':'"))?;
            ensure!(
                !v.is_empty() && v.len() <= def.len(),
                "mesh {spec:?}: expected at most {} numbers",
                def.len()
            );
            Ok(v.iter()
                .copied()
                .chain(def[v.len()..].iter().copied())
                .collect())
        };
        let m = match name {
            "sphere" => {
                let v = nums(&[64, 32])?;
                Self::sphere(v[0], v[1])?
            }
            "cylinder" => Self::cylinder(nums(&[64])?[0])?,
            "torus" => {
                let v = nums(&[48, 24])?;
                Self::torus(v[0], v[1])?
            }
            "plane" if args.is_none() => Self::plane(),
            "cube" if args.is_none() => Self::cube(),
            _ if Path::new(spec)
                .extension()
                .is_some_and(|e| e.eq_ignore_ascii_case("obj")) =>
            {
                Self::load_obj(Path::new(spec))?
            }
            _ => bail!(
                "unknown mesh {spec:?}: expected sphere[:SEG[,RINGS]], cylinder[:SEG], plane, \
                 cube, torus[:SEG[,RINGS]] or a .obj file"
            ),
        };
        m.validate().with_context(|| format!("mesh {spec}"))?;
        Ok(m)
    }

    /// Loads a Wavefront OBJ file (every object in it, in file order).
    pub fn load_obj(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("cannot read {}", path.display()))?;
        Self::parse_obj(&text).with_context(|| format!("{}", path.display()))
    }

    /// Parses OBJ text. Lines are checked first (so an error names its line: a number that
    /// does not parse, a non-finite position, an index out of range), then `tobj` loads it.
    /// Missing normals become the face normal, missing texture coordinates `(0, 0)`.
    pub fn parse_obj(text: &str) -> Result<Self> {
        check_obj_lines(text)?;
        let opts = tobj::LoadOptions {
            single_index: true,
            triangulate: false,
            ignore_points: true,
            ignore_lines: true,
        };
        let mut reader = std::io::BufReader::new(text.as_bytes());
        let (models, _) =
            tobj::load_obj_buf(&mut reader, &opts, |_| Err(tobj::LoadError::OpenFileFailed))
                .map_err(|e| anyhow::anyhow!("OBJ does not parse: {e}"))?;
        let mut m = Mesh::default();
        for model in &models {
            let mesh = &model.mesh;
            let base = m.positions.len() as u32;
            let n = mesh.positions.len() / 3;
            for i in 0..n {
                m.positions
                    .push([0, 1, 2].map(|c| mesh.positions[3 * i + c]));
                m.normals.push(if mesh.normals.len() >= 3 * n {
                    [0, 1, 2].map(|c| mesh.normals[3 * i + c])
                } else {
                    [f32::NAN; 3]
                });
                m.uvs.push(if mesh.texcoords.len() >= 2 * n {
                    [mesh.texcoords[2 * i], mesh.texcoords[2 * i + 1]]
                } else {
                    [0.0, 0.0]
                });
            }
            let arities: Vec<u32> = if mesh.face_arities.is_empty() {
                vec![3; mesh.indices.len() / 3]
            } else {
                mesh.face_arities.clone()
            };
            let mut at = 0usize;
            for a in arities {
                let a = a as usize;
                ensure!(
                    at + a <= mesh.indices.len(),
                    "OBJ object {:?}: face arities exceed the indices",
                    model.name
                );
                let f = &mesh.indices[at..at + a];
                for i in 1..a.saturating_sub(1) {
                    m.indices.push([f[0] + base, f[i] + base, f[i + 1] + base]);
                }
                at += a;
            }
        }
        // Face normals where the file has none (the vertex is shared by its faces only when
        // its v/vt/vn triple is, so a vertex takes the normal of the first face using it).
        for t in m.indices.clone() {
            let p = t.map(|i| m.positions.get(i as usize).copied().unwrap_or([0.0; 3]));
            let e1 = [0, 1, 2].map(|c| p[1][c] as f64 - p[0][c] as f64);
            let e2 = [0, 1, 2].map(|c| p[2][c] as f64 - p[0][c] as f64);
            let n = cross(e1, e2);
            let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
            let n = if len > 0.0 {
                n.map(|c| c / len)
            } else {
                [0.0, 0.0, 1.0]
            };
            for i in t {
                if let Some(v) = m.normals.get_mut(i as usize) {
                    if v[0].is_nan() {
                        *v = n.map(|c| c as f32);
                    }
                }
            }
        }
        for v in &mut m.normals {
            if v[0].is_nan() {
                *v = [0.0, 0.0, 1.0];
            }
        }
        m.validate()?;
        Ok(m)
    }
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// What a mesh will hold, counted before it is built so a request can be sized first.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MeshPlan {
    /// Vertices the mesh will have (for OBJ an upper bound: one per face corner).
    pub vertices: u64,
    /// Triangles it will have (OBJ polygons of `n` corners are `n - 2`).
    pub triangles: u64,
    /// Bytes that loading needs besides the mesh itself: the OBJ text and the parser's copies
    /// (0 for the built-in shapes).
    pub load_bytes: u64,
}

impl MeshPlan {
    /// Bytes of the loaded [`Mesh`] and of its loading: 32 per vertex (position, normal, uv),
    /// 12 per triangle, and [`MeshPlan::load_bytes`].
    pub fn bytes(&self) -> u64 {
        self.vertices
            .saturating_mul(32)
            .saturating_add(self.triangles.saturating_mul(12))
            .saturating_add(self.load_bytes)
    }
}

/// Counts what [`Mesh::open`] would build from `spec` without building it: the built-in shapes
/// from their segment counts, an OBJ file by a streaming pre-scan of its `v`, `vt`, `vn` and
/// `f` lines. `None` where `spec` does not name a mesh or the file cannot be read:
/// [`Mesh::open`] then says why.
pub fn plan(spec: &str) -> Option<MeshPlan> {
    let (name, args) = match spec.split_once(':') {
        Some((n, a)) => (n, Some(a)),
        None => (spec, None),
    };
    let nums = |def: &[u64]| -> Option<Vec<u64>> {
        let Some(a) = args else {
            return Some(def.to_vec());
        };
        let v: Vec<u64> = a
            .split(',')
            .map(|s| s.trim().parse::<u32>().ok().map(u64::from))
            .collect::<Option<_>>()?;
        (!v.is_empty() && v.len() <= def.len()).then(|| {
            v.iter()
                .copied()
                .chain(def[v.len()..].iter().copied())
                .collect()
        })
    };
    let built_in = |vertices: u64, triangles: u64| {
        Some(MeshPlan {
            vertices,
            triangles,
            load_bytes: 0,
        })
    };
    match name {
        // The counts of `Mesh::sphere`, `cylinder`, `torus`, `plane` and `cube`.
        "sphere" => {
            let v = nums(&[64, 32])?;
            let (s, r) = (v[0], v[1]);
            built_in((r + 1) * (s + 1), 2 * s * r.saturating_sub(1))
        }
        "cylinder" => {
            let s = nums(&[64])?[0];
            built_in(4 * s + 4, 4 * s)
        }
        "torus" => {
            let v = nums(&[48, 24])?;
            let (s, r) = (v[0], v[1]);
            built_in((r + 1) * (s + 1), 2 * s * r)
        }
        "plane" if args.is_none() => built_in(4, 2),
        "cube" if args.is_none() => built_in(24, 12),
        _ if Path::new(spec)
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("obj")) =>
        {
            plan_obj(Path::new(spec))
        }
        _ => None,
    }
}

/// The OBJ pre-scan of [`plan`]: reads the file line by line (never all of it at once).
fn plan_obj(path: &Path) -> Option<MeshPlan> {
    use std::io::BufRead;
    let file = std::fs::File::open(path).ok()?;
    let text_bytes = file.metadata().ok()?.len();
    let (mut attributes, mut corners, mut faces, mut triangles) = (0u64, 0u64, 0u64, 0u64);
    let mut line = Vec::new();
    let mut reader = std::io::BufReader::new(file);
    loop {
        line.clear();
        if reader.read_until(b'\n', &mut line).ok()? == 0 {
            break;
        }
        let mut words = line
            .split(|b| b.is_ascii_whitespace())
            .filter(|w| !w.is_empty());
        match words.next() {
            Some(b"v" | b"vt" | b"vn") => attributes += 1,
            Some(b"f") => {
                let n = words.take_while(|w| w[0] != b'#').count() as u64;
                corners += n;
                faces += 1;
                triangles += n.saturating_sub(2);
            }
            _ => {}
        }
    }
    // The text (read whole), the parser's attribute arrays (up to 4 f32 each) and, per
    // corner, its index triple, its vertex's 32 bytes and the de-duplicating map's entry
    // (about 48 bytes), and the face arities.
    let load_bytes = text_bytes
        .saturating_add(attributes.saturating_mul(16))
        .saturating_add(corners.saturating_mul(12 + 32 + 48))
        .saturating_add(faces.saturating_mul(4));
    Some(MeshPlan {
        vertices: corners,
        triangles,
        load_bytes,
    })
}

/// Line by line checks of an OBJ file before `tobj` reads it: `v` lines carry 3 (or 4)
/// finite numbers, `vt` and `vn` numbers, `f` lines at least 3 corners whose indices
/// (1-based, or negative: relative) name elements defined before the line.
fn check_obj_lines(text: &str) -> Result<()> {
    let (mut nv, mut nt, mut nn) = (0i64, 0i64, 0i64);
    for (ln, line) in text.lines().enumerate() {
        let ln = ln + 1;
        let line = line.split('#').next().unwrap_or("").trim();
        let mut words = line.split_whitespace();
        let Some(tag) = words.next() else { continue };
        let rest: Vec<&str> = words.collect();
        let numbers = |min: usize| -> Result<Vec<f64>> {
            let v: Vec<f64> = rest
                .iter()
                .map(|w| w.parse::<f64>())
                .collect::<Result<_, _>>()
                .map_err(|_| {
                    anyhow::anyhow!(
                        "line {ln}: {tag:?} with a value that is not a number: {line:?}"
                    )
                })?;
            ensure!(
                v.len() >= min,
                "line {ln}: {tag:?} needs {min} numbers: {line:?}"
            );
            Ok(v)
        };
        match tag {
            "v" => {
                let v = numbers(3)?;
                ensure!(
                    v[..3]
                        .iter()
                        .all(|c| c.is_finite() && c.abs() <= f32::MAX as f64),
                    "line {ln}: position is not finite: {line:?}"
                );
                nv += 1;
            }
            "vt" => {
                numbers(1)?;
                nt += 1;
            }
            "vn" => {
                numbers(3)?;
                nn += 1;
            }
            "f" => {
                ensure!(
                    rest.len() >= 3,
                    "line {ln}: a face needs 3 corners: {line:?}"
                );
                for corner in &rest {
                    for (slot, (part, count, what)) in corner
                        .split('/')
                        .zip([(nv, "vertex"), (nt, "texture coordinate"), (nn, "normal")])
                        .map(|(p, (c, w))| (p, c, w))
                        .enumerate()
                    {
                        if part.is_empty() && slot > 0 {
                            continue;
                        }
                        let i: i64 = part.parse().map_err(|_| {
                            anyhow::anyhow!("line {ln}: face corner {corner:?} is not an index")
                        })?;
                        let ok = if i > 0 {
                            i <= count
                        } else {
                            i < 0 && -i <= count
                        };
                        ensure!(
                            ok,
                            "line {ln}: {what} index {i} out of range ({count} defined before \
                             this line)"
                        );
                    }
                }
            }
            _ => {}
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plans_count_what_open_builds() {
        for spec in [
            "sphere",
            "sphere:5,3",
            "cylinder:7",
            "torus",
            "torus:9,4",
            "plane",
            "cube",
        ] {
            let m = Mesh::open(spec).unwrap();
            let p = plan(spec).unwrap();
            assert_eq!(p.vertices, m.positions.len() as u64, "{spec}");
            assert_eq!(p.triangles, m.triangles() as u64, "{spec}");
        }
        let d = std::env::temp_dir().join(format!("texmap-mesh-plan-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        let obj = d.join("quad.obj");
        std::fs::write(
            &obj,
            "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\nf 1 2 3\n",
        )
        .unwrap();
        let p = plan(obj.to_str().unwrap()).unwrap();
        let m = Mesh::open(obj.to_str().unwrap()).unwrap();
        assert_eq!(p.triangles, m.triangles() as u64);
        assert!(p.vertices >= m.positions.len() as u64);
        assert!(plan("nonsense").is_none() && plan("/no/such.obj").is_none());
    }

    #[test]
    fn built_ins_are_valid_and_counted() {
        let s = Mesh::sphere(256, 256).unwrap();
        assert_eq!(s.triangles(), 256 * 2 * 255);
        s.validate().unwrap();
        for m in [
            Mesh::cylinder(16).unwrap(),
            Mesh::plane(),
            Mesh::cube(),
            Mesh::torus(8, 6).unwrap(),
        ] {
            m.validate().unwrap();
        }
        assert_eq!(Mesh::cube().triangles(), 12);
        // The seam is duplicated: u = 0 and u = 1 both exist at phi = 0.
        let s = Mesh::sphere(8, 4).unwrap();
        assert!(s.uvs.iter().any(|uv| uv[0] == 1.0) && s.uvs.iter().any(|uv| uv[0] == 0.0));
    }

    #[test]
    fn obj_polygons_are_fans_in_file_order() {
        let m =
            Mesh::parse_obj("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\nf 1 3 4\n").unwrap();
        assert_eq!(m.triangles(), 3);
        let p = |t: [u32; 3]| t.map(|i| m.positions[i as usize]);
        assert_eq!(
            p(m.indices[0]),
            [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0]]
        );
        assert_eq!(
            p(m.indices[1]),
            [[0.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]]
        );
    }

    #[test]
    fn bad_obj_errors_name_the_line() {
        let e = Mesh::parse_obj("v 0 0 0\nv 1 0 0\nf 1 2 3\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 3") && e.contains("out of range"), "{e}");
        let e = Mesh::parse_obj("v 0 0 0\nv nan 0 0\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 2") && e.contains("not finite"), "{e}");
        let e = Mesh::parse_obj("v 0 x 0\n").unwrap_err().to_string();
        assert!(e.contains("line 1"), "{e}");
        let e = Mesh::parse_obj("v 0 0 0\n").unwrap_err().to_string();
        assert!(e.contains("empty mesh"), "{e}");
        assert!(Mesh::open("sphere:2").is_err());
        assert!(Mesh::open("teapot").is_err());
    }
}
