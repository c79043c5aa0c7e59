//! Triangle meshes as plain data: the built-in shapes of the seed (sphere, cylinder, plane) and
//! a few more (cube, torus), and Wavefront OBJ files (a line-oriented reader of the subset
//! texmap draws, every error and warning naming its line; see [`Mesh::parse_obj`]).
//!
//! Conventions: triangle `k` is the `k`-th entry of [`Mesh::indices`] (OBJ polygons are fans
//! `v0, vi, vi+1` in file order); front faces are counter-clockwise seen from outside; texture
//! coordinates have the seed's (and OBJ's) lower-left origin: `v = 1` is the top row of the
//! image when the sampler's origin is `lower-left`.

use std::borrow::Cow;
use std::collections::HashMap;
use std::f64::consts::PI;
use std::path::Path;

use anyhow::{anyhow, bail, ensure, Context, Result};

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
        let (name, args) = split_spec(spec);
        let nums = |def: &[u32]| segments(spec, args, def);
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
            _ if Path::new(spec).is_dir() => {
                bail!("mesh {spec}: is a directory, not an OBJ file")
            }
            _ => bail!(
                "unknown mesh {spec:?}: expected sphere[:SEG[,RINGS]], cylinder[:SEG], plane, \
                 cube, torus[:SEG[,RINGS]] or a .obj file"
            ),
        };
        m.validate().with_context(|| format!("mesh {spec}"))?;
        Ok(m)
    }

    /// Loads a Wavefront OBJ file (every object in it, in file order) as [`Mesh::parse_obj`]
    /// reads it; errors and warnings name `FILE:LINE`.
    pub fn load_obj(path: &Path) -> Result<Self> {
        if path.is_dir() {
            bail!("{}: is a directory, not an OBJ file", path.display());
        }
        let bytes =
            std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
        Self::from_obj_bytes(&bytes, Some(&path.display().to_string()))
    }

    /// Parses OBJ text; errors and warnings name `line N`. What is read:
    ///
    /// - `v x y z` and `v x y z w` (x, y, z divided by w, as `tobj` and assimp do; `w = 0` is
    ///   an error), `v x y z r g b` (the colour ignored); other counts are errors;
    /// - `vt u [v [w]]` (`v = 0` when absent, `w` ignored) and `vn x y z`;
    /// - `f` with 3 or more corners `v`, `v/vt`, `v/vt/vn` or `v//vn`, each index 1-based or
    ///   negative (counted back from the last element defined before the line); a polygon is
    ///   the fan `v0, vi, vi+1` in file order;
    /// - `o` and `g` start a new object (a vertex is shared by faces of one object only, as
    ///   in `tobj`); `s` is ignored, `usemtl` and `mtllib` do not change the geometry (the scene
    ///   loader reads them through [`Mesh::load_obj_groups`]);
    /// - `l` (lines, polylines), `p` (points) and every other statement are ignored with a
    ///   warning naming the first such line and the count;
    /// - `#` starts a comment anywhere on a line, a `\` ending a line continues the statement
    ///   on the next one (the statement is named by its first line), a UTF-8 byte-order mark
    ///   is skipped, bytes that are not UTF-8 read as U+FFFD (harmless in comments and names).
    ///
    /// A corner without `vt` gets uv `(0, 0)`, as a file without any `vt` does, and the other
    /// corners keep theirs (a warning names the first face lacking them when the mesh has
    /// some); a corner without `vn` gets the normal of the first triangle using its vertex.
    pub fn parse_obj(text: &str) -> Result<Self> {
        Self::from_obj_bytes(text.as_bytes(), None)
    }

    /// [`parse_obj_bytes`], its warnings logged, the mesh validated.
    fn from_obj_bytes(bytes: &[u8], file: Option<&str>) -> Result<Self> {
        let (m, notes) = parse_obj_bytes(bytes, file)?;
        notes.iter().for_each(|n| log::warn!("{n}"));
        match file {
            Some(f) => m.validate().map_err(|e| anyhow!("{f}: {e}"))?,
            None => m.validate()?,
        }
        Ok(m)
    }
}

/// What the statements of an OBJ file count to, without building the mesh or checking
/// indices, so a load can be sized before it allocates: [`plan`]'s streaming pre-scan, the one
/// OBJ counter, over the reader's own [`Statements`] (continuations, comments and a
/// byte-order mark as the reader takes them).
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq)]
struct ObjCounts {
    /// `v`, `vt` and `vn` statements.
    attributes: u64,
    /// Face corners.
    corners: u64,
    /// `f` statements.
    faces: u64,
    /// Triangles the faces make (`n - 2` for `n` corners).
    triangles: u64,
}

impl ObjCounts {
    /// Counts one statement (as [`Statements`] yields it).
    fn add(&mut self, stmt: &str) {
        let mut words = stmt.split_whitespace();
        match words.next() {
            Some("v" | "vt" | "vn") => self.attributes += 1,
            Some("f") => {
                let n = words.count() as u64;
                self.corners += n;
                self.faces += 1;
                self.triangles += n.saturating_sub(2);
            }
            _ => {}
        }
    }

    /// The counts of a whole OBJ text in memory (the tests' view of [`Self::scan`]).
    #[cfg(test)]
    fn of(bytes: &[u8]) -> Self {
        Self::scan(bytes, bytes.len()).expect("a slice reads without error")
    }

    /// The counts of the OBJ text `reader` yields, read in blocks of `block` bytes: each
    /// block's whole statements (up to the last line that does not continue) go through
    /// [`Statements`], the rest waits for the next block, so the count is exact and the
    /// memory one block plus the longest continued statement.
    fn scan(mut reader: impl std::io::Read, block: usize) -> std::io::Result<Self> {
        let mut c = Self::default();
        let (mut buf, mut chunk) = (Vec::new(), vec![0u8; block.max(1)]);
        let (mut line, mut first) = (0, true);
        loop {
            let n = match reader.read(&mut chunk) {
                Ok(n) => n,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                Err(e) => return Err(e),
            };
            buf.extend_from_slice(&chunk[..n]);
            let end = if n == 0 {
                buf.len()
            } else {
                match whole_statements_end(&buf) {
                    Some(e) => e,
                    None => continue,
                }
            };
            let mut st = Statements::resume(&buf[..end], line, first);
            for (_, s) in &mut st {
                c.add(&s);
            }
            (line, first) = (st.line, false);
            buf.drain(..end);
            if n == 0 {
                return Ok(c);
            }
        }
    }
}

/// The end of the last whole statement in `buf`: just past the last newline whose line does
/// not continue (does not end in `\` once its comment is removed and its end trimmed).
fn whole_statements_end(buf: &[u8]) -> Option<usize> {
    let mut end = buf.len();
    while let Some(i) = buf[..end].iter().rposition(|&b| b == b'\n') {
        let start = buf[..i]
            .iter()
            .rposition(|&b| b == b'\n')
            .map_or(0, |j| j + 1);
        if !clean_line(&buf[start..i]).ends_with(b"\\") {
            return Some(i + 1);
        }
        end = i;
    }
    None
}

/// A physical line with its comment (`#` to the end) removed and its end trimmed.
fn clean_line(line: &[u8]) -> &[u8] {
    // `#` is ASCII, so it never falls inside a multi-byte UTF-8 sequence.
    let line = match line.iter().position(|&b| b == b'#') {
        Some(i) => &line[..i],
        None => line,
    };
    line.trim_ascii_end()
}

/// The statements of an OBJ file as `(first line number, text)`: a byte-order mark skipped,
/// comments (`#` to the end of the line) removed, a line ending in `\` joined with the next
/// (by a space), blank statements skipped.
struct Statements<'a> {
    rest: &'a [u8],
    line: usize,
}

impl<'a> Statements<'a> {
    fn new(bytes: &'a [u8]) -> Self {
        Self::resume(bytes, 0, true)
    }

    /// The statements of `bytes` taken as the text after `line` physical lines of a file
    /// (`first`: its start, where a byte-order mark is skipped).
    fn resume(bytes: &'a [u8], line: usize, first: bool) -> Self {
        let rest = match first {
            true => bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes),
            false => bytes,
        };
        Self { rest, line }
    }

    /// The next physical line, its comment removed and its end trimmed.
    fn next_line(&mut self) -> Option<&'a [u8]> {
        if self.rest.is_empty() {
            return None;
        }
        let (line, rest) = match self.rest.iter().position(|&b| b == b'\n') {
            Some(i) => (&self.rest[..i], &self.rest[i + 1..]),
            None => (self.rest, &self.rest[self.rest.len()..]),
        };
        self.rest = rest;
        self.line += 1;
        Some(clean_line(line))
    }
}

impl<'a> Iterator for Statements<'a> {
    type Item = (usize, Cow<'a, str>);

    fn next(&mut self) -> Option<Self::Item> {
        loop {
            let line = self.next_line()?;
            let first = self.line;
            let Some(head) = line.strip_suffix(b"\\") else {
                if line.trim_ascii_start().is_empty() {
                    continue;
                }
                return Some((first, String::from_utf8_lossy(line)));
            };
            let mut joined = String::from_utf8_lossy(head).into_owned();
            while let Some(line) = self.next_line() {
                joined.push(' ');
                match line.strip_suffix(b"\\") {
                    Some(head) => joined.push_str(&String::from_utf8_lossy(head)),
                    None => {
                        joined.push_str(&String::from_utf8_lossy(line));
                        break;
                    }
                }
            }
            if !joined.trim().is_empty() {
                return Some((first, Cow::Owned(joined)));
            }
        }
    }
}

/// A face corner's missing `vt` or `vn`.
const NONE: u32 = u32::MAX;

/// Distinct kinds of unknown statement warned about by name; the rest share one warning (a
/// binary file read as OBJ would otherwise print one per garbage word).
const NAMED_UNKNOWN: usize = 8;

/// Warnings of one kind, reported once: the message, the first line, how many lines.
#[derive(Default)]
struct Notes(Vec<(String, String, usize, usize)>);

impl Notes {
    fn add(&mut self, key: &str, line: usize, message: impl FnOnce() -> String) {
        match self.0.iter_mut().find(|n| n.0 == key) {
            Some(n) => n.3 += 1,
            None => self.0.push((key.to_string(), message(), line, 1)),
        }
    }
}

/// `s` shortened for a message.
fn shown(s: &str) -> String {
    let s = s.trim();
    match s.char_indices().nth(60) {
        Some((i, _)) => format!("{:?}...", &s[..i]),
        None => format!("{s:?}"),
    }
}

/// Parses every word as `f32` into `buf` (as many as fit; the count goes on); the error is the
/// first word that is not a number.
fn numbers<'w>(words: impl Iterator<Item = &'w str>, buf: &mut [f32; 8]) -> Result<usize, &'w str> {
    let mut n = 0;
    for w in words {
        let x: f32 = w.parse().map_err(|_| w)?;
        if let Some(slot) = buf.get_mut(n) {
            *slot = x;
        }
        n += 1;
    }
    Ok(n)
}

/// A face corner's 0-based `[v, vt, vn]` (`NONE` where absent), given how many of each are
/// defined before its line.
fn corner_indices(word: &str, counts: [usize; 3]) -> Result<[u32; 3], String> {
    if word.bytes().filter(|&b| b == b'/').count() > 2 {
        return Err(format!(
            "face corner {word:?} has more than 3 parts: expected v, v/vt, v/vt/vn or v//vn"
        ));
    }
    let mut out = [NONE; 3];
    let mut parts = word.split('/');
    for (slot, what) in ["vertex", "texture coordinate", "normal"]
        .into_iter()
        .enumerate()
    {
        let Some(part) = parts.next() else { break };
        if part.is_empty() && slot > 0 {
            continue;
        }
        let i: i64 = part.parse().map_err(|_| {
            format!("face corner {word:?} is not v, v/vt, v/vt/vn or v//vn with integer indices")
        })?;
        let n = counts[slot] as i64;
        let at = if i > 0 && i <= n {
            i - 1
        } else if i < 0 && i >= -n {
            n + i
        } else if i == 0 {
            return Err(format!(
                "face corner {word:?}: {what} index 0 (OBJ indices start at 1, negative ones \
                 count back from the last)"
            ));
        } else {
            return Err(format!(
                "{what} index {i} out of range ({n} defined before this line)"
            ));
        };
        out[slot] = at as u32;
    }
    Ok(out)
}

/// The OBJ reader behind [`Mesh::parse_obj`]: the mesh (not yet validated) and the warnings,
/// each naming `FILE:LINE` (`line N` without a file name).
fn parse_obj_bytes(bytes: &[u8], file: Option<&str>) -> Result<(Mesh, Vec<String>)> {
    parse_obj_groups(bytes, file).map(|(m, notes, _)| (m, notes))
}

/// An OBJ file's material statements, for the scene loader ([`crate::scene`]): the `mtllib`
/// files named and the `usemtl` groups, each from its first triangle on (triangles before the
/// first `usemtl` have none).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ObjGroups {
    /// Each `mtllib` statement's text after the keyword, trimmed, in file order.
    pub mtllibs: Vec<String>,
    /// `(first triangle, material name)` per `usemtl`, in file order (the name is the
    /// statement's text after the keyword, trimmed: names may hold spaces).
    pub usemtl: Vec<(u32, String)>,
}

impl Mesh {
    /// Loads an OBJ file as [`Mesh::load_obj`] does, with its `mtllib` and `usemtl` statements.
    pub fn load_obj_groups(path: &Path) -> Result<(Self, ObjGroups)> {
        if path.is_dir() {
            bail!("{}: is a directory, not an OBJ file", path.display());
        }
        let bytes =
            std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
        let f = path.display().to_string();
        let (m, notes, groups) = parse_obj_groups(&bytes, Some(&f))?;
        notes.iter().for_each(|n| log::warn!("{n}"));
        m.validate().map_err(|e| anyhow!("{f}: {e}"))?;
        Ok((m, groups))
    }
}

/// [`parse_obj_bytes`] with the material statements.
fn parse_obj_groups(bytes: &[u8], file: Option<&str>) -> Result<(Mesh, Vec<String>, ObjGroups)> {
    let mut o = ObjParser {
        file,
        ..ObjParser::default()
    };
    // UTF-16 (and binary files) hold NUL bytes, which no OBJ text does.
    if let Some(i) = bytes.iter().position(|&b| b == 0) {
        let line = 1 + bytes[..i].iter().filter(|&&b| b == b'\n').count();
        let utf16 = bytes.starts_with(b"\xFE\xFF") || bytes.starts_with(b"\xFF\xFE");
        bail!(
            "{}: a NUL byte: {}",
            o.at(line),
            if utf16 {
                "this is UTF-16 text; OBJ is read as UTF-8 (or ASCII)"
            } else {
                "not a text file"
            }
        );
    }
    for (line, stmt) in Statements::new(bytes) {
        o.statement(line, &stmt)?;
    }
    Ok(o.finish())
}

/// The state of one OBJ read: the file's vertex data, the mesh so far, the notes.
#[derive(Default)]
struct ObjParser<'f> {
    /// The file's name for messages (`None`: `line N`).
    file: Option<&'f str>,
    pos: Vec<[f32; 3]>,
    tex: Vec<[f32; 2]>,
    nrm: Vec<[f32; 3]>,
    m: Mesh,
    groups: ObjGroups,
    /// This object's vertices by their `[v, vt, vn]`, cleared by `o` and `g`.
    shared: HashMap<[u32; 3], u32>,
    notes: Notes,
    /// Unknown statement kinds named so far.
    unknown: usize,
    /// Corners with `vt` seen.
    uv_seen: bool,
    /// The first face with a corner lacking `vt`, and how many such faces.
    uv_lacking: Option<(usize, usize)>,
    corners: Vec<u32>,
    buf: [f32; 8],
}

impl ObjParser<'_> {
    /// Where `line` is, for messages.
    fn at(&self, line: usize) -> String {
        match self.file {
            Some(f) => format!("{f}:{line}"),
            None => format!("line {line}"),
        }
    }

    /// Reads the statement `stmt` of `line`.
    fn statement(&mut self, line: usize, stmt: &str) -> Result<()> {
        let mut words = stmt.split_whitespace();
        let Some(tag) = words.next() else {
            return Ok(());
        };
        match tag {
            "v" | "vt" | "vn" => {
                let n = numbers(words, &mut self.buf).map_err(|w| {
                    anyhow!(
                        "{}: {tag:?} with a value that is not a number ({}): {}",
                        self.at(line),
                        shown(w),
                        shown(stmt)
                    )
                })?;
                match tag {
                    "v" => self.vertex(line, stmt, n)?,
                    "vt" => self.tex_coord(line, stmt, n)?,
                    _ => self.normal(line, stmt, n)?,
                }
            }
            "f" => self.face(line, stmt, words)?,
            "o" | "g" => self.shared.clear(),
            "s" => {}
            "mtllib" => {
                let rest = stmt.trim_start()[tag.len()..].trim();
                if !rest.is_empty() {
                    self.groups.mtllibs.push(rest.to_string());
                }
            }
            "usemtl" => {
                let rest = stmt.trim_start()[tag.len()..].trim();
                if rest.is_empty() {
                    self.notes.add("usemtl", line, || {
                        "\"usemtl\" without a material name: ignored".into()
                    });
                } else {
                    let first = self.m.indices.len() as u32;
                    self.groups.usemtl.push((first, rest.to_string()));
                }
            }
            "l" => self.notes.add("l", line, || {
                "lines and polylines (\"l\") are not drawn (texmap draws faces, \"f\"): ignored"
                    .into()
            }),
            "p" => self.notes.add("p", line, || {
                "points (\"p\") are not drawn (texmap draws faces, \"f\"): ignored".into()
            }),
            _ => self.unknown_statement(line, tag),
        }
        Ok(())
    }

    /// A `v` of `n` numbers (in `buf`): x y z, x y z w (divided by w) or x y z r g b.
    fn vertex(&mut self, line: usize, stmt: &str, n: usize) -> Result<()> {
        let buf = self.buf;
        let p = match n {
            3 | 6 => [buf[0], buf[1], buf[2]],
            4 => {
                let w = buf[3];
                ensure!(
                    w.is_finite() && w != 0.0,
                    "{}: vertex weight w = {w} (x, y, z are divided by it): expected a \
                     finite non-zero number: {}",
                    self.at(line),
                    shown(stmt)
                );
                [buf[0] / w, buf[1] / w, buf[2] / w]
            }
            _ => bail!(
                "{}: \"v\" takes 3 numbers (x y z), 4 (x y z w) or 6 (x y z r g b), not \
                 {n}: {}",
                self.at(line),
                shown(stmt)
            ),
        };
        ensure!(
            p.iter().all(|c| c.is_finite()),
            "{}: position is not finite: {}",
            self.at(line),
            shown(stmt)
        );
        ensure!(
            self.pos.len() < NONE as usize,
            "{}: more than {NONE} vertices",
            self.at(line)
        );
        self.pos.push(p);
        Ok(())
    }

    /// A `vt` of `n` numbers: u [v [w]] (w ignored).
    fn tex_coord(&mut self, line: usize, stmt: &str, n: usize) -> Result<()> {
        ensure!(
            n >= 1,
            "{}: \"vt\" needs 1 to 3 numbers (u [v [w]]): {}",
            self.at(line),
            shown(stmt)
        );
        if n > 3 {
            self.notes.add("vt>3", line, || {
                "\"vt\" with more than 3 numbers: the extra ones ignored".into()
            });
        }
        let buf = self.buf;
        self.tex.push([buf[0], if n >= 2 { buf[1] } else { 0.0 }]);
        Ok(())
    }

    /// A `vn` of `n` numbers: x y z.
    fn normal(&mut self, line: usize, stmt: &str, n: usize) -> Result<()> {
        ensure!(
            n >= 3,
            "{}: \"vn\" needs 3 numbers (x y z): {}",
            self.at(line),
            shown(stmt)
        );
        if n > 3 {
            self.notes.add("vn>3", line, || {
                "\"vn\" with more than 3 numbers: the extra ones ignored".into()
            });
        }
        let buf = self.buf;
        self.nrm.push([buf[0], buf[1], buf[2]]);
        Ok(())
    }

    /// An `f` of the corners `words`, fanned into triangles; a corner's vertex is shared
    /// within the object where its `v/vt/vn` triple is.
    fn face<'w>(
        &mut self,
        line: usize,
        stmt: &str,
        words: impl Iterator<Item = &'w str> + Clone,
    ) -> Result<()> {
        ensure!(
            words.clone().count() >= 3,
            "{}: a face needs 3 corners: {}",
            self.at(line),
            shown(stmt)
        );
        self.corners.clear();
        let mut lacks_uv = false;
        for word in words {
            let key = corner_indices(word, [self.pos.len(), self.tex.len(), self.nrm.len()])
                .map_err(|e| anyhow!("{}: {e}", self.at(line)))?;
            if key[1] == NONE {
                lacks_uv = true;
            } else {
                self.uv_seen = true;
            }
            let (m, pos, tex, nrm) = (&mut self.m, &self.pos, &self.tex, &self.nrm);
            let next = m.positions.len() as u32;
            let i = *self.shared.entry(key).or_insert_with(|| {
                m.positions.push(pos[key[0] as usize]);
                m.normals.push(match key[2] {
                    NONE => [f32::NAN; 3],
                    k => nrm[k as usize],
                });
                m.uvs.push(match key[1] {
                    NONE => [0.0; 2],
                    k => tex[k as usize],
                });
                next
            });
            self.corners.push(i);
        }
        if lacks_uv {
            let l = self.uv_lacking.get_or_insert((line, 0));
            l.1 += 1;
        }
        let c = &self.corners;
        for i in 1..c.len() - 1 {
            self.m.indices.push([c[0], c[i], c[i + 1]]);
        }
        Ok(())
    }

    /// An unknown statement: the first [`NAMED_UNKNOWN`] kinds noted by name, the rest
    /// together.
    fn unknown_statement(&mut self, line: usize, tag: &str) {
        let named = self.notes.0.iter().any(|n| n.0 == tag);
        if named || self.unknown < NAMED_UNKNOWN {
            if !named {
                self.unknown += 1;
            }
            self.notes.add(tag, line, || {
                format!("unknown statement {}: ignored", shown(tag))
            });
        } else {
            self.notes
                .add("", line, || "other unknown statements: ignored".into());
        }
    }

    /// The mesh with its normals completed, the notes as messages, the material groups.
    fn finish(self) -> (Mesh, Vec<String>, ObjGroups) {
        let at = |line| self.at(line);
        let mut out: Vec<String> = self
            .notes
            .0
            .iter()
            .map(|(_, message, line, count)| match count {
                1 => format!("{}: {message}", at(*line)),
                n => format!("{}: {message} ({n} lines, the first here)", at(*line)),
            })
            .collect();
        if let (true, Some((line, count))) = (self.uv_seen, self.uv_lacking) {
            out.push(format!(
                "{}: a face with corners lacking texture coordinates (vt) among faces with \
                 them: those corners get uv (0, 0) ({count} such faces, the first here)",
                at(line)
            ));
        }
        let mut m = self.m;
        // Face normals where the file has none (the vertex is shared by its faces only when
        // its v/vt/vn triple is, so a vertex takes the normal of the first face using it).
        for k in 0..m.indices.len() {
            let t = m.indices[k];
            let n = face_normal(t.map(|i| m.positions[i as usize]));
            for i in t {
                let v = &mut m.normals[i as usize];
                if v[0].is_nan() {
                    *v = n.map(|c| c as f32);
                }
            }
        }
        for v in &mut m.normals {
            if v[0].is_nan() {
                *v = [0.0, 0.0, 1.0];
            }
        }
        (m, out, self.groups)
    }
}

/// The unit normal of the triangle `p` (counter-clockwise), in f64; +z for a degenerate one.
fn face_normal(p: [[f32; 3]; 3]) -> [f64; 3] {
    let e1 = [0, 1, 2].map(|c| p[1][c] as f64 - p[0][c] as f64);
    let e2 = [0, 1, 2].map(|c| p[2][c] as f64 - p[0][c] as f64);
    let n = cross(e1, e2);
    let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
    if len > 0.0 {
        n.map(|c| c / len)
    } else {
        [0.0, 0.0, 1.0]
    }
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// A mesh spec's name and the numbers after its `:` (`sphere:32,16` gives `sphere`, `32,16`).
fn split_spec(spec: &str) -> (&str, Option<&str>) {
    match spec.split_once(':') {
        Some((n, a)) => (n, Some(a)),
        None => (spec, None),
    }
}

/// A built-in shape's segment counts: `args` (comma-separated integers, at most as many as
/// `def`), the rest from `def`; one parser for [`Mesh::open`] and [`plan`].
fn segments(spec: &str, args: Option<&str>, def: &[u32]) -> Result<Vec<u32>> {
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
    let (name, args) = split_spec(spec);
    let nums = |def: &[u32]| -> Option<Vec<u64>> {
        Some(
            segments(spec, args, def)
                .ok()?
                .into_iter()
                .map(u64::from)
                .collect(),
        )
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

/// The OBJ pre-scan of [`plan`]: [`ObjCounts::scan`] of the file in 1 MiB blocks (never all
/// of it at once), exact as the reader counts.
fn plan_obj(path: &Path) -> Option<MeshPlan> {
    let file = std::fs::File::open(path).ok()?;
    let text_bytes = file.metadata().ok()?.len();
    let ObjCounts {
        attributes,
        corners,
        faces,
        triangles,
    } = ObjCounts::scan(file, 1 << 20).ok()?;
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

    /// The plan's pre-scan and the reader count alike, to the triangle, on what the old
    /// line-based pre-scan miscounted (continued face lines, a byte-order mark before `f`,
    /// comments, `fo`), whatever block the stream splits at.
    #[test]
    fn the_pre_scan_counts_exactly_as_the_reader() {
        let tri = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\n";
        let texts = [
            format!("\u{feff}f 1 2 3\n{tri}f 1 2 3 4 \\\n\n# f 1 2 3\nfo 1 2 3\n"),
            format!("{tri}f 1 \\\r\n 2 \\\n 3 # c \\\nf 1 2 3 4 # 5 6\nf 4 3 2"),
            format!("\u{feff}{tri}f 1 2 3\nf 2 3 4\n"),
        ];
        for text in &texts {
            let exact = ObjCounts::of(text.as_bytes()).triangles;
            for block in [1, 2, 3, 7, 64, 1 << 20] {
                let c = ObjCounts::scan(text.as_bytes(), block).unwrap();
                assert_eq!(c.triangles, exact, "block {block}: {text:?}");
                assert_eq!(c.attributes, 4, "block {block}: {text:?}");
            }
        }
        assert_eq!(
            texts
                .iter()
                .map(|t| ObjCounts::of(t.as_bytes()).triangles)
                .collect::<Vec<_>>(),
            [3, 4, 2]
        );
        let d = std::env::temp_dir().join(format!("texmap-mesh-scan-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        let obj = d.join("bom.obj");
        std::fs::write(&obj, &texts[2]).unwrap();
        let m = Mesh::open(obj.to_str().unwrap()).unwrap();
        assert_eq!(
            plan(obj.to_str().unwrap()).unwrap().triangles,
            m.triangles() as u64
        );
        std::fs::remove_dir_all(&d).unwrap();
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

    /// `m`'s arrays as bits (so `-0.0` and `0.0` differ): positions, normals, uvs, indices.
    fn bits(m: &Mesh) -> [Vec<u32>; 4] {
        [
            m.positions.iter().flatten().map(|c| c.to_bits()).collect(),
            m.normals.iter().flatten().map(|c| c.to_bits()).collect(),
            m.uvs.iter().flatten().map(|c| c.to_bits()).collect(),
            m.indices.iter().flatten().copied().collect(),
        ]
    }

    /// The warnings `text` gives (and its mesh).
    fn notes(text: &str) -> (Mesh, Vec<String>) {
        parse_obj_bytes(text.as_bytes(), Some("t.obj")).unwrap()
    }

    /// A valid OBJ file in the subset both readers take, from `seed`: objects and groups,
    /// repeated corners, every corner form (one per object: the old reader kept uvs and
    /// normals only for objects whose every corner had them), negative indices, polygons, `v`
    /// with a weight or a colour, `vt` with `w`, `s`/`usemtl`/`mtllib`, comments, blank lines.
    fn generated_obj(seed: u64) -> String {
        let mut x = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
        let mut r = |n: u64| {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (x >> 33) % n
        };
        let mut s = String::from("# generated\nmtllib a.mtl\n\n");
        let (mut nv, mut nt, mut nn) = (0i64, 0i64, 0i64);
        // Colours on every vertex or on none (tobj refused a face on a vertex without one).
        let coloured = r(4) == 0;
        for o in 0..1 + r(3) {
            if o > 0 || r(2) == 0 {
                s += &format!("{} part{o}\n", ["o", "g"][r(2) as usize]);
            }
            let form = r(4);
            for _ in 0..3 + r(6) {
                let c = [0; 3].map(|_| (r(2001) as f32 - 1000.0) / 250.0);
                s += &match if coloured { 1 } else { r(4) } {
                    0 => format!(
                        "v {} {} {} {}\n",
                        c[0],
                        c[1],
                        c[2],
                        [1.0, 2.0, 0.5, -4.0][r(4) as usize]
                    ),
                    1 if coloured => format!("v {} {} {} 0.5 0.25 1\n", c[0], c[1], c[2]),
                    1 | 2 => format!("v {:e} {:e} {:e}\n", c[0], c[1], c[2]),
                    _ => format!("v {} {} {}\n", c[0], c[1], c[2]),
                };
                nv += 1;
            }
            for _ in 0..1 + r(4) {
                let (u, v) = (r(1001) as f32 / 1000.0, r(1001) as f32 / 1000.0);
                s += &if r(3) == 0 {
                    format!("vt {u} {v} 0\n")
                } else {
                    format!("vt {u} {v}\n")
                };
                nt += 1;
            }
            for _ in 0..1 + r(4) {
                s += &format!("vn {} {} 1\n", r(3) as f32 - 1.0, r(3) as f32 - 1.0);
                nn += 1;
            }
            if r(2) == 0 {
                s += "usemtl stone\n";
            }
            if r(3) == 0 {
                s += "s 1\n\n";
            }
            // Small index ranges, so corners repeat within and across faces.
            let idx = |r: &mut dyn FnMut(u64) -> u64, n: i64| {
                let i = 1 + r(n.min(6) as u64) as i64;
                if r(3) == 0 {
                    (i - n - 1).to_string()
                } else {
                    i.to_string()
                }
            };
            for _ in 0..1 + r(6) {
                s += "f";
                for _ in 0..3 + r(4) {
                    let v = idx(&mut r, nv);
                    s += &match form {
                        0 => format!(" {v}"),
                        1 => format!(" {v}/{}", idx(&mut r, nt)),
                        2 => format!(" {v}/{}/{}", idx(&mut r, nt), idx(&mut r, nn)),
                        _ => format!(" {v}//{}", idx(&mut r, nn)),
                    };
                }
                s += if r(4) == 0 { "\n# a comment\n" } else { "\n" };
            }
        }
        s
    }

    #[test]
    fn obj_reads_as_tobj_did_on_generated_files() {
        let mut forms = 0;
        for seed in 0..400 {
            let text = generated_obj(seed);
            let old = tobj_reference::parse(&text).unwrap_or_else(|e| panic!("{e}\n{text}"));
            let new = Mesh::parse_obj(&text).unwrap();
            assert_eq!(bits(&new), bits(&old), "seed {seed}:\n{text}");
            assert_eq!(
                ObjCounts::of(text.as_bytes()).triangles,
                new.triangles() as u64
            );
            forms += text.contains("//") as usize;
        }
        // The generator reaches the forms the comparison is for.
        assert!(forms > 50, "{forms}");
    }

    /// Every `.obj` under `TEXMAP_OBJ_CORPUS` (default: assimp's test models, `apt-get install
    /// assimp-testmodels`) that the old reader loads loads identically, its polylines left out
    /// of the old reader's input (it filled them); prints what each reader made of each file.
    #[test]
    #[ignore = "needs an OBJ corpus on disk"]
    fn obj_reads_as_tobj_did_on_a_corpus() {
        let root = std::env::var("TEXMAP_OBJ_CORPUS")
            .unwrap_or_else(|_| "/usr/share/assimp/models".to_string());
        let mut files = Vec::new();
        let mut dirs = vec![std::path::PathBuf::from(&root)];
        while let Some(d) = dirs.pop() {
            for e in std::fs::read_dir(&d).unwrap() {
                let p = e.unwrap().path();
                if p.is_dir() {
                    dirs.push(p);
                } else if p.extension().is_some_and(|e| e.eq_ignore_ascii_case("obj")) {
                    files.push(p);
                }
            }
        }
        files.sort();
        assert!(!files.is_empty(), "no .obj files under {root}");
        let mut same = 0;
        for p in &files {
            let bytes = std::fs::read(p).unwrap();
            let new = parse_obj_bytes(&bytes, Some(&p.display().to_string()))
                .and_then(|(m, n)| m.validate().map(|_| (m, n)));
            let old = std::str::from_utf8(&bytes)
                .map_err(anyhow::Error::new)
                .and_then(|t| {
                    let kept: Vec<&str> = t
                        .lines()
                        .filter(|l| l.split_whitespace().next() != Some("l"))
                        .collect();
                    tobj_reference::parse(&kept.join("\n"))
                });
            let verdict = match (&old, &new) {
                (Ok(o), Ok((n, _))) => {
                    assert_eq!(bits(n), bits(o), "{}", p.display());
                    same += 1;
                    format!("same, {} triangles", n.triangles())
                }
                (Ok(_), Err(e)) => {
                    panic!("{}: the old reader loads it, the new one: {e}", p.display())
                }
                (Err(o), Ok((n, _))) => format!("new only ({} triangles); old: {o}", n.triangles()),
                (Err(o), Err(n)) => format!("neither; old: {o}; new: {n}"),
            };
            println!("{}: {verdict}", p.display());
            if let Ok((_, notes)) = &new {
                notes.iter().for_each(|n| println!("    warning: {n}"));
            }
        }
        println!("{same} of {} files identical", files.len());
        assert!(same > 0);
    }

    #[test]
    fn obj_polylines_and_points_are_ignored_with_a_warning() {
        let text = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nl 1 2 3 4\nl 1 2\np 1 2\nf 1 2 3\n";
        let (m, n) = notes(text);
        assert_eq!(m.indices, vec![[0, 1, 2]]);
        assert!(
            n.iter()
                .any(|n| n.starts_with("t.obj:5: lines") && n.contains("(2 lines")),
            "{n:?}"
        );
        assert!(n.iter().any(|n| n.starts_with("t.obj:7: points")), "{n:?}");
        // The old reader filled the polyline.
        assert_eq!(tobj_reference::parse(text).unwrap().triangles(), 3);
        let e = Mesh::parse_obj("v 0 0 0\nv 1 0 0\nv 1 1 0\nl 1 2 3\n").unwrap_err();
        assert!(e.to_string().contains("empty mesh"), "{e}");
    }

    #[test]
    fn obj_corners_keep_their_own_uvs() {
        let text = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0.25 0.5\nvt 0.75 0.5\nvt 0.75 1\n\
                    f 1/1 2/2 3/3\nf 1 3 4\nf 1/1 3 4/3\n";
        let (m, n) = notes(text);
        let uv = |k: usize| m.indices[k].map(|i| m.uvs[i as usize]);
        assert_eq!(uv(0), [[0.25, 0.5], [0.75, 0.5], [0.75, 1.0]]);
        assert_eq!(uv(1), [[0.0, 0.0]; 3]);
        assert_eq!(uv(2), [[0.25, 0.5], [0.0, 0.0], [0.75, 1.0]]);
        assert!(
            n.iter()
                .any(|n| n.starts_with("t.obj:9: a face") && n.contains("2 such faces")),
            "{n:?}"
        );
        // The old reader set every uv to (0, 0).
        assert!(tobj_reference::parse(text)
            .unwrap()
            .uvs
            .iter()
            .all(|uv| *uv == [0.0, 0.0]));
        // Without any vt: (0, 0) and no warning.
        let (m, n) = notes("v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 3\n");
        assert!(
            m.uvs.iter().all(|uv| *uv == [0.0, 0.0]) && n.is_empty(),
            "{n:?}"
        );
        // Normals likewise: a corner's own, or its first triangle's.
        let (m, _) = notes("v 0 0 0\nv 1 0 0\nv 1 1 0\nvn 1 0 0\nf 1//1 2 3\n");
        assert_eq!(
            m.normals,
            vec![[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, 1.0]]
        );
    }

    #[test]
    fn obj_unknown_statements_are_warned_by_line() {
        let (m, n) = notes(
            "v 0 0 0\nv 1 0 0\nv 1 1 0\nvp 0.5\ncstype bezier\nvp 1\nf 1 2 3\ns off\nusemtl\n",
        );
        assert_eq!(m.triangles(), 1);
        assert_eq!(
            n,
            [
                "t.obj:4: unknown statement \"vp\": ignored (2 lines, the first here)",
                "t.obj:5: unknown statement \"cstype\": ignored",
                "t.obj:9: \"usemtl\" without a material name: ignored",
            ]
        );
        // Past NAMED_UNKNOWN kinds they share one warning.
        let text: String = (0..20).map(|i| format!("junk{i}\n")).collect();
        let (_, n) = notes(&(text + "v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 3\n"));
        assert_eq!(n.len(), NAMED_UNKNOWN + 1, "{n:?}");
        assert!(
            n[NAMED_UNKNOWN].starts_with("t.obj:9: other unknown")
                && n[NAMED_UNKNOWN].contains("(12 lines")
        );
    }

    #[test]
    fn every_obj_error_names_file_and_line() {
        let tri = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";
        for (text, want) in [
            (
                format!("{tri}f 1/1/1/1 2 3\n"),
                "t.obj:4: face corner \"1/1/1/1\" has more than 3",
            ),
            ("vt\n".into(), "t.obj:1: \"vt\" needs 1 to 3"),
            (
                "\n\nvt 0.5 x\n".into(),
                "t.obj:3: \"vt\" with a value that is not a number (\"x\")",
            ),
            (
                "v 1 2 3 4 5\n".into(),
                "t.obj:1: \"v\" takes 3 numbers (x y z), 4 (x y z w) or 6 (x y z r g b), not 5",
            ),
            ("v 1 2 3 4 5 6 7\n".into(), "not 7"),
            ("v 1 2 3 0\n".into(), "t.obj:1: vertex weight w = 0"),
            (
                "v 1e30 0 0 1e-30\n".into(),
                "t.obj:1: position is not finite",
            ),
            ("v 1 2 inf\n".into(), "t.obj:1: position is not finite"),
            ("vn 1 2\n".into(), "t.obj:1: \"vn\" needs 3"),
            (format!("{tri}f 1 2\n"), "t.obj:4: a face needs 3 corners"),
            (
                format!("{tri}f 0 1 2\n"),
                "t.obj:4: face corner \"0\": vertex index 0",
            ),
            (
                format!("{tri}f 1 2 -4\n"),
                "t.obj:4: vertex index -4 out of range (3 defined",
            ),
            (
                format!("{tri}f 1/1 2/1 3/1\n"),
                "t.obj:4: texture coordinate index 1 out of range (0",
            ),
            (
                format!("{tri}f 1//x 2 3\n"),
                "t.obj:4: face corner \"1//x\" is not v, v/vt",
            ),
            (
                format!("{tri}f 1 2 99999999999999999999\n"),
                "t.obj:4: face corner",
            ),
            // A continued statement is named by its first line.
            (
                format!("{tri}f 1 \\\n 2 \\\n 4\n"),
                "t.obj:4: vertex index 4",
            ),
            (
                format!("{tri}f 1 \\\n 2 \\\n 3\nf 1 2 7\n"),
                "t.obj:7: vertex index 7",
            ),
            ("\n".into(), "t.obj: empty mesh"),
        ] {
            let e = Mesh::from_obj_bytes(text.as_bytes(), Some("t.obj"))
                .unwrap_err()
                .to_string();
            assert!(e.contains(want), "{text:?}: {e}");
        }
        // Legal forms the old reader refused: a trailing comment, `vt u`.
        let m = Mesh::parse_obj(&format!("{tri}vt 0.5 # u only\nf 1/1 2/1 3/1 # face\n")).unwrap();
        assert_eq!(m.uvs, vec![[0.5, 0.0]; 3]);
        let m = Mesh::parse_obj("v 0 0 0 # origin\nv 2 0 0 2\nv 0 1 0 1 0 0\nf 1 2 3\n").unwrap();
        assert_eq!(
            m.positions,
            vec![[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]
        );
    }

    #[test]
    fn obj_byte_order_mark_continuations_and_foreign_bytes() {
        let tri = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
        let bom = format!("\u{feff}{tri}");
        assert_eq!(
            Mesh::parse_obj(&bom).unwrap(),
            Mesh::parse_obj(tri).unwrap()
        );
        // The old reader took "\u{feff}v" for an unknown statement.
        assert!(tobj_reference::parse(&bom).is_err());
        let m = Mesh::parse_obj("v 0 0 \\\n 0\nv 1 0 0\r\nv 0 1 0\nf 1 \\\r\n2 3\n").unwrap();
        assert_eq!(m.triangles(), 1);
        let mut latin1 = b"# caf\xe9\no W\xfcrfel\n".to_vec();
        latin1.extend_from_slice(tri.as_bytes());
        let (m, n) = parse_obj_bytes(&latin1, None).unwrap();
        assert_eq!((m.triangles(), n.len()), (1, 0));
        for (bytes, want) in [
            (
                &b"\xFE\xFF\0v\0 \x001"[..],
                "line 1: a NUL byte: this is UTF-16",
            ),
            (b"v 0 0 0\nv 1\0", "line 2: a NUL byte: not a text file"),
        ] {
            let e = Mesh::from_obj_bytes(bytes, None).unwrap_err().to_string();
            assert!(e.contains(want), "{e}");
        }
        assert_eq!(
            ObjCounts::of(b"f 1 2 3\nf 1 2 3 4 \\\n 5\n# f 1 2 3\nfo 1 2 3\n").triangles,
            4
        );
    }

    #[test]
    fn a_directory_is_not_a_mesh() {
        let d = std::env::temp_dir().join(format!("texmap-mesh-dir-{}", std::process::id()));
        let obj = d.join("d.obj");
        std::fs::create_dir_all(&obj).unwrap();
        for p in [&obj, &d] {
            let e = Mesh::open(p.to_str().unwrap()).unwrap_err().to_string();
            assert!(e.contains("is a directory, not an OBJ file"), "{e}");
        }
        std::fs::remove_dir_all(&d).unwrap();
    }

    /// The OBJ reader texmap had before its own: `check_obj_lines` then `tobj` (kept here to
    /// hold the new reader to it on every file both read).
    mod tobj_reference {
        use super::super::{face_normal, Mesh};
        use anyhow::{ensure, Result};

        pub fn parse(text: &str) -> Result<Mesh> {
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
                let n = face_normal(
                    t.map(|i| m.positions.get(i as usize).copied().unwrap_or([0.0; 3])),
                );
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
                                    anyhow::anyhow!(
                                        "line {ln}: face corner {corner:?} is not an index"
                                    )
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
    }
}
