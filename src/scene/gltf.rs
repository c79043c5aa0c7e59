//! glTF 2.0 scenes through the `gltf` crate (its import reads `.glb`, `data:` URIs and
//! external buffers and images, and validates the JSON against the schema's rules).
//!
//! What is drawn: the default scene (`scene`, else the first one), its node hierarchy
//! flattened with each node's matrix or TRS, every mesh primitive of mode `TRIANGLES`,
//! `TRIANGLE_STRIP` or `TRIANGLE_FAN` (strips and fans as the spec orders their triangles),
//! with or without indices of any component type; `POSITION`, `NORMAL` (flat normals where
//! it is absent, as the spec says), the `TEXCOORD_n` the material's base-colour texture names
//! (with `KHR_texture_transform` applied). Points and lines are refused by name, with a
//! warning; a file where every primitive is refused is an error saying so. `COLOR_0` (`VEC3`
//! or `VEC4` of `FLOAT`, normalized `UNSIGNED_BYTE` or `UNSIGNED_SHORT`, as the spec allows;
//! another type is refused by name) multiplies the base colour.

use std::path::Path;

use anyhow::{anyhow, bail, ensure, Context, Result};
use gltf::mesh::Mode;
use gltf::texture::{MagFilter, MinFilter, WrappingMode};

use super::{face_normal, Camera, Material, SceneFile};
use crate::mesh::{Mesh, MAX_TRIANGLES};
use crate::params::lod::Mipmap;
use crate::params::raster::Projection;
use crate::params::sampler::{Convention, Filter, Origin, SamplerParams, Wrap};
use crate::texture::{Format, Texture2D};

/// Loads a `.gltf` or `.glb` file; every error names the file.
pub fn load(path: &Path) -> Result<SceneFile> {
    let f = path.display().to_string();
    if path.is_dir() {
        bail!("{f}: is a directory, not a glTF file");
    }
    // The file itself first: the gltf crate reports it as it reports a missing buffer or image.
    if let Err(e) = std::fs::File::open(path) {
        bail!("{f}: cannot read it: {e}");
    }
    let (doc, buffers, images) = import(path).map_err(|e| anyhow!("{f}: {e}"))?;
    let scene = match doc.default_scene().or_else(|| doc.scenes().next()) {
        Some(s) => s,
        None => bail!("{f}: no scene: the file defines no \"scenes\", so nothing is drawn"),
    };
    let mut b = Builder {
        file: &f,
        buffers: &buffers,
        images: &images,
        out: SceneFile {
            mesh: Mesh::default(),
            material: Vec::new(),
            materials: Vec::new(),
            cameras: Vec::new(),
            tangents: Some(Vec::new()),
            colors: None,
        },
        material_slots: vec![None; doc.materials().len() + 1],
        drawn: 0,
        refused: Vec::new(),
    };
    let mut path_nodes = Vec::new();
    for node in scene.nodes() {
        b.node(&node, IDENTITY, &mut path_nodes)?;
    }
    if b.drawn == 0 {
        let name = scene_name(&scene);
        match b.refused.first() {
            Some(first) => bail!(
                "{f}: nothing to draw: every primitive of {name} is refused ({} of them; the \
                 first: {first})",
                b.refused.len()
            ),
            None => bail!("{f}: nothing to draw: {name} holds no mesh"),
        }
    }
    for r in &b.refused {
        log::warn!("{f}: {r}");
    }
    ensure!(
        b.out.mesh.indices.len() <= MAX_TRIANGLES,
        "{f}: {} triangles exceed the limit of {MAX_TRIANGLES}",
        b.out.mesh.indices.len()
    );
    Ok(b.out)
}

/// The crate's error, with the JSON path of each validation failure.
/// `gltf::import`, with a panic inside the crate turned into an error: its validator indexes
/// some arrays before checking the index (gltf-json 1.4: a primitive's attribute naming an
/// accessor the file lacks panics in `mesh.rs`), and a broken file must not abort the run. The
/// panic's message is kept; the default hook, which would print it with a backtrace as a
/// crash, is held off while the import runs.
fn import(
    path: &Path,
) -> std::result::Result<
    (
        gltf::Document,
        Vec<gltf::buffer::Data>,
        Vec<gltf::image::Data>,
    ),
    String,
> {
    let hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    let result = std::panic::catch_unwind(|| gltf::import(path));
    std::panic::set_hook(hook);
    match result {
        Ok(r) => r.map_err(|e| describe(&e)),
        Err(payload) => {
            let why = payload
                .downcast_ref::<String>()
                .map(String::as_str)
                .or_else(|| payload.downcast_ref::<&str>().copied())
                .unwrap_or("no message");
            Err(format!(
                "not valid glTF: the gltf crate's validator failed on it ({why}); an index in \
                 the file likely names an element that does not exist"
            ))
        }
    }
}

fn describe(e: &gltf::Error) -> String {
    match e {
        gltf::Error::Validation(v) => {
            let list: Vec<String> = v
                .iter()
                .take(5)
                .map(|(path, err)| format!("{}: {err}", path))
                .collect();
            format!(
                "invalid glTF ({} problem{}): {}",
                v.len(),
                if v.len() == 1 { "" } else { "s" },
                list.join("; ")
            )
        }
        gltf::Error::Io(io) => format!("cannot read a file it refers to: {io}"),
        gltf::Error::Deserialize(j) => format!("not valid glTF JSON: {j}"),
        gltf::Error::Binary(b) => {
            format!("not a valid binary glTF (.glb): {b} (a truncated file reads so)")
        }
        other => other.to_string(),
    }
}

fn scene_name(s: &gltf::Scene) -> String {
    match s.name() {
        Some(n) => format!("scene {} ({n:?})", s.index()),
        None => format!("scene {}", s.index()),
    }
}

type Mat4 = [[f64; 4]; 4];

/// Column-major, as glTF stores matrices.
const IDENTITY: Mat4 = [
    [1.0, 0.0, 0.0, 0.0],
    [0.0, 1.0, 0.0, 0.0],
    [0.0, 0.0, 1.0, 0.0],
    [0.0, 0.0, 0.0, 1.0],
];

fn mul(a: &Mat4, b: &Mat4) -> Mat4 {
    let mut m = [[0.0; 4]; 4];
    for (c, col) in m.iter_mut().enumerate() {
        for (r, v) in col.iter_mut().enumerate() {
            *v = (0..4).map(|k| a[k][r] * b[c][k]).sum();
        }
    }
    m
}

fn transform_point(m: &Mat4, p: [f64; 3]) -> [f64; 3] {
    [0, 1, 2].map(|r| m[0][r] * p[0] + m[1][r] * p[1] + m[2][r] * p[2] + m[3][r])
}

fn transform_dir(m: &Mat4, d: [f64; 3]) -> [f64; 3] {
    [0, 1, 2].map(|r| m[0][r] * d[0] + m[1][r] * d[1] + m[2][r] * d[2])
}

/// The upper 3x3's cofactor matrix (the inverse transpose times the determinant: it maps
/// normals, whose length is renormalised anyway) and the determinant.
fn normal_matrix(m: &Mat4) -> ([[f64; 3]; 3], f64) {
    let a = |r: usize, c: usize| m[c][r];
    let mut co = [[0.0; 3]; 3];
    for (r, row) in co.iter_mut().enumerate() {
        for (c, v) in row.iter_mut().enumerate() {
            let (r1, r2) = ((r + 1) % 3, (r + 2) % 3);
            let (c1, c2) = ((c + 1) % 3, (c + 2) % 3);
            *v = a(r1, c1) * a(r2, c2) - a(r1, c2) * a(r2, c1);
        }
    }
    let det = (0..3).map(|c| a(0, c) * co[0][c]).sum();
    (co, det)
}

fn normalize(v: [f64; 3]) -> Option<[f64; 3]> {
    let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    (l > 0.0 && l.is_finite()).then(|| v.map(|c| c / l))
}

struct Builder<'a> {
    file: &'a str,
    buffers: &'a [gltf::buffer::Data],
    images: &'a [gltf::image::Data],
    out: SceneFile,
    /// glTF material index (the default material last) to texmap's, filled on first use.
    material_slots: Vec<Option<u32>>,
    /// Primitives drawn.
    drawn: usize,
    /// One line per refused primitive.
    refused: Vec<String>,
}

impl Builder<'_> {
    /// Visits `node` under the parent transform `parent`; `path` holds the ancestors' indices
    /// (a node reached again below itself is a cycle, which the spec forbids).
    fn node(&mut self, node: &gltf::Node, parent: Mat4, path: &mut Vec<usize>) -> Result<()> {
        let f = self.file;
        if path.contains(&node.index()) {
            bail!(
                "{f}: node {} is its own descendant (the hierarchy {} -> {} has a cycle; glTF's \
                 nodes form a forest)",
                node.index(),
                path.iter()
                    .map(|i| i.to_string())
                    .collect::<Vec<_>>()
                    .join(" -> "),
                node.index()
            );
        }
        let local = node.transform().matrix().map(|c| c.map(|x| x as f64));
        let m = mul(&parent, &local);
        let what = || match node.name() {
            Some(n) => format!("node {} ({n:?})", node.index()),
            None => format!("node {}", node.index()),
        };
        ensure!(
            m.iter().flatten().all(|x| x.is_finite()),
            "{f}: {}: its transform is not finite",
            what()
        );
        if let Some(cam) = node.camera() {
            self.camera(&cam, &m)
                .with_context(|| format!("{f}: {}", what()))?;
        }
        if let Some(mesh) = node.mesh() {
            for prim in mesh.primitives() {
                let name = match mesh.name() {
                    Some(n) => format!("mesh {} ({n:?}) primitive {}", mesh.index(), prim.index()),
                    None => format!("mesh {} primitive {}", mesh.index(), prim.index()),
                };
                self.primitive(&prim, &m, &name)
                    .with_context(|| format!("{f}: {}: {name}", what()))?;
            }
        }
        path.push(node.index());
        for child in node.children() {
            self.node(&child, m, path)?;
        }
        path.pop();
        Ok(())
    }

    fn camera(&mut self, cam: &gltf::Camera, m: &Mat4) -> Result<()> {
        let name = cam
            .name()
            .map_or_else(|| format!("camera {}", cam.index()), str::to_string);
        let eye = transform_point(m, [0.0; 3]);
        let fwd = normalize(transform_dir(m, [0.0, 0.0, -1.0]))
            .ok_or_else(|| anyhow!("{name}: its transform collapses the view direction"))?;
        let up = normalize(transform_dir(m, [0.0, 1.0, 0.0]))
            .ok_or_else(|| anyhow!("{name}: its transform collapses the up vector"))?;
        let target = [0, 1, 2].map(|i| eye[i] + fwd[i]);
        let (projection, near, far, aspect) = match cam.projection() {
            gltf::camera::Projection::Perspective(p) => {
                let fov = (p.yfov() as f64).to_degrees();
                ensure!(
                    fov.is_finite() && fov > 0.0 && fov < 180.0,
                    "{name}: yfov {} radians: expected (0, pi)",
                    p.yfov()
                );
                (
                    Projection::Perspective(fov),
                    p.znear() as f64,
                    p.zfar().map(|z| z as f64),
                    p.aspect_ratio().map(|a| a as f64),
                )
            }
            gltf::camera::Projection::Orthographic(o) => {
                let (x, y) = (o.xmag() as f64, o.ymag() as f64);
                ensure!(
                    y.is_finite() && y != 0.0 && x.is_finite() && x != 0.0,
                    "{name}: xmag {x}, ymag {y}: expected finite and non-zero"
                );
                (
                    Projection::Ortho(y.abs()),
                    o.znear() as f64,
                    Some(o.zfar() as f64),
                    Some((x / y).abs()),
                )
            }
        };
        ensure!(
            near.is_finite() && near >= 0.0,
            "{name}: znear {near}: expected finite and not negative"
        );
        if let Some(fa) = far {
            ensure!(
                fa.is_finite() && fa > near,
                "{name}: zfar {fa}: expected finite and beyond znear {near}"
            );
        }
        if let Some(a) = aspect {
            ensure!(
                a.is_finite() && a > 0.0,
                "{name}: aspect ratio {a}: expected positive"
            );
        }
        self.out.cameras.push(Camera {
            name,
            eye,
            target,
            up,
            projection,
            // An orthographic znear of 0 is valid glTF; texmap's planes need 0 < near.
            near: if near > 0.0 {
                near
            } else {
                far.unwrap_or(1.0) * 1e-6
            },
            far,
            aspect,
        });
        Ok(())
    }

    fn primitive(&mut self, prim: &gltf::Primitive, m: &Mat4, name: &str) -> Result<()> {
        let mode = prim.mode();
        if let Some(why) = refused_mode(mode, name) {
            self.refused.push(why);
            return Ok(());
        }
        let reader = prim.reader(|b| self.buffers.get(b.index()).map(|d| &d.0[..]));
        let present = |sem: gltf::Semantic| prim.get(&sem);
        let pos: Vec<[f32; 3]> = match (reader.read_positions(), present(gltf::Semantic::Positions))
        {
            (Some(r), _) => r.collect(),
            (None, Some(a)) => return Err(unreadable("POSITION", &a)),
            (None, None) => bail!("no POSITION attribute"),
        };
        let n = pos.len();
        let normals = optional(
            reader.read_normals().map(|r| r.collect()),
            present(gltf::Semantic::Normals),
            "NORMAL",
            n,
        )?;
        let tangents = optional(
            reader.read_tangents().map(|r| r.collect()),
            present(gltf::Semantic::Tangents),
            "TANGENT",
            n,
        )?;
        if tangents.is_none() {
            // One primitive without: MikkTSpace for the whole mesh.
            self.out.tangents = None;
        }
        let slot = self.material(prim)?;
        let (set, transform, textured) = self.uv_set(prim, name);
        let uvs = optional(
            reader.read_tex_coords(set).map(|r| r.into_f32().collect()),
            present(gltf::Semantic::TexCoords(set)),
            &format!("TEXCOORD_{set}"),
            n,
        )?;
        if uvs.is_none() && textured {
            bail!("its material's base-colour texture reads TEXCOORD_{set}, which it lacks");
        }
        let colors = match prim.get(&gltf::Semantic::Colors(0)) {
            Some(a) => Some(colors_0(&reader, &a, n)?),
            None => None,
        };
        if colors.is_some() && self.out.colors.is_none() {
            // The vertices of the primitives before this one are white (the identity).
            self.out.colors = Some(vec![[1.0; 4]; self.out.mesh.positions.len()]);
        }
        let indices = indices(&reader, prim, n)?;
        let tris = assemble(mode, &indices);
        for (i, p) in pos.iter().enumerate() {
            ensure!(
                p.iter().all(|c| c.is_finite()),
                "vertex {i}: POSITION {p:?} is not finite"
            );
        }
        let v = Vertices {
            pos,
            normals,
            tangents,
            uvs,
            colors,
        };
        self.append(&v, &tris, m, transform, slot)?;
        self.drawn += 1;
        Ok(())
    }

    /// The texture-coordinate set the primitive is drawn with (the base-colour texture's, or
    /// its `KHR_texture_transform`'s override; 0 without a texture), that transform as
    /// (offset, rotation, scale), and whether the material has a base-colour texture. A normal
    /// texture reading another set is drawn with this one, with a warning.
    fn uv_set(&self, prim: &gltf::Primitive, name: &str) -> (u32, Option<UvTransform>, bool) {
        let mat = prim.material();
        let info = mat.pbr_metallic_roughness().base_color_texture();
        let transform = info.as_ref().and_then(|i| i.texture_transform());
        let set = transform
            .as_ref()
            .and_then(|t| t.tex_coord())
            .or_else(|| info.as_ref().map(|i| i.tex_coord()))
            .unwrap_or(0);
        if let Some(nt) = mat.normal_texture() {
            if nt.tex_coord() != set {
                log::warn!(
                    "{}: {name}: normalTexture reads TEXCOORD_{}, drawn with the base colour's \
                     TEXCOORD_{set}",
                    self.file,
                    nt.tex_coord()
                );
            }
        }
        let transform = transform.map(|t| (t.offset(), t.rotation() as f64, t.scale()));
        (set, transform, info.is_some())
    }

    /// The primitive's triangles `tris` (indices into `v`) appended to the mesh in world space
    /// (`m`): positions, normals by the cofactor matrix, tangents by the upper 3x3, uv through
    /// `transform` (`KHR_texture_transform`'s offset, rotation, scale), colours, and
    /// material `slot` per triangle.
    fn append(
        &mut self,
        v: &Vertices,
        tris: &[[u32; 3]],
        m: &Mat4,
        transform: Option<UvTransform>,
        slot: u32,
    ) -> Result<()> {
        let (nm, det) = normal_matrix(m);
        // The cofactors are the inverse transpose times det: its sign keeps normals outward.
        let sign = if det < 0.0 { -1.0 } else { 1.0 };
        // A mirroring transform reverses the winding (the spec's rule for negative
        // determinants), so front faces stay counter-clockwise.
        let flip = det < 0.0;
        // KHR_texture_transform: uv' = T R S uv.
        let tt = transform.map(|(o, r, s)| {
            let (sin, cos) = r.sin_cos();
            move |uv: [f32; 2]| {
                let (u, v) = (uv[0] as f64 * s[0] as f64, uv[1] as f64 * s[1] as f64);
                [
                    (cos * u + sin * v + o[0] as f64) as f32,
                    (-sin * u + cos * v + o[1] as f64) as f32,
                ]
            }
        });
        let mesh = &mut self.out.mesh;
        for &t in tris {
            let t = if flip { [t[0], t[2], t[1]] } else { t };
            let wp = t.map(|i| transform_point(m, v.pos[i as usize].map(|c| c as f64)));
            ensure!(
                wp.iter().flatten().all(|c| c.is_finite()),
                "a vertex of triangle {t:?} is not finite once transformed"
            );
            let flat = face_normal(wp).unwrap_or([0.0, 0.0, 1.0]);
            let base = mesh.positions.len() as u32;
            for (c, &i) in t.iter().enumerate() {
                let i = i as usize;
                mesh.positions.push(wp[c].map(|x| x as f32));
                let nrm = match &v.normals {
                    Some(ns) => {
                        let a = ns[i].map(|x| x as f64);
                        let w =
                            [0, 1, 2].map(|r| sign * (0..3).map(|k| nm[r][k] * a[k]).sum::<f64>());
                        normalize(w).unwrap_or(flat)
                    }
                    None => flat,
                };
                mesh.normals.push(nrm.map(|x| x as f32));
                if let (Some(out), Some(ts)) = (self.out.tangents.as_mut(), &v.tangents) {
                    // xyz as a direction (the upper 3x3), w mirrored with the transform (the
                    // bitangent w cross(N, T) flips with the cofactor-transformed normal).
                    let t = ts[i];
                    let d = transform_dir(m, [t[0], t[1], t[2]].map(|x| x as f64));
                    let d = normalize(d).unwrap_or([1.0, 0.0, 0.0]);
                    out.push([d[0] as f32, d[1] as f32, d[2] as f32, t[3] * sign as f32]);
                }
                if let Some(out) = self.out.colors.as_mut() {
                    out.push(v.colors.as_ref().map_or([1.0; 4], |c| c[i]));
                }
                let uv = v.uvs.as_ref().map_or([0.0; 2], |u| u[i]);
                mesh.uvs.push(tt.as_ref().map_or(uv, |f| f(uv)));
            }
            mesh.indices.push([base, base + 1, base + 2]);
            self.out.material.push(slot);
            ensure!(
                mesh.indices.len() <= MAX_TRIANGLES,
                "more than {MAX_TRIANGLES} triangles"
            );
        }
        Ok(())
    }

    /// texmap's material for the primitive's (built on first use).
    fn material(&mut self, prim: &gltf::Primitive) -> Result<u32> {
        let mat = prim.material();
        let key = mat.index().unwrap_or(self.material_slots.len() - 1);
        if let Some(s) = self.material_slots[key] {
            return Ok(s);
        }
        let name = match (mat.index(), mat.name()) {
            (None, _) => "the default material".to_string(),
            (Some(_), Some(n)) => n.to_string(),
            (Some(i), None) => format!("glTF material {i}"),
        };
        let pbr = mat.pbr_metallic_roughness();
        let factor = pbr.base_color_factor();
        ensure!(
            factor.iter().all(|c| c.is_finite()),
            "{name}: baseColorFactor {factor:?} is not finite"
        );
        let mut out = Material::default_named(&name, Origin::UpperLeft);
        out.base_color = factor;
        out.unlit = mat.unlit();
        out.double_sided = mat.double_sided();
        if let Some(info) = pbr.base_color_texture() {
            let tex = info.texture();
            let img = tex.source();
            let data = self
                .images
                .get(img.index())
                .ok_or_else(|| anyhow!("{name}: image {} was not loaded", img.index()))?;
            out.texture =
                Some(rgba8(data).with_context(|| format!("{name}: image {}", img.index()))?);
            let (filter, mipmap, wraps) = sampler(&tex.sampler());
            out.sampler = SamplerParams::new(filter, wraps, Convention::Center, Origin::UpperLeft);
            out.mipmap = mipmap;
        }
        if let Some(nt) = mat.normal_texture() {
            let img = nt.texture().source();
            let data = self
                .images
                .get(img.index())
                .ok_or_else(|| anyhow!("{name}: image {} was not loaded", img.index()))?;
            // Linear data: the same bytes as RGBA8 (not sRGB).
            let t = rgba8(data)
                .with_context(|| format!("{name}: normalTexture image {}", img.index()))?;
            let t = Texture2D::new(t.width, t.height, Format::Rgba8, t.data)?;
            ensure!(
                nt.scale().is_finite(),
                "{name}: normalTexture.scale {} is not finite",
                nt.scale()
            );
            out.normal_texture = Some((t, nt.scale()));
        }
        let slot = self.out.materials.len() as u32;
        self.out.materials.push(out);
        self.material_slots[key] = Some(slot);
        Ok(slot)
    }
}

/// The reader gives nothing for an attribute whose accessor does not fit its buffer view: an
/// error, not an absent attribute (which would draw silently otherwise).
fn unreadable(what: &str, a: &gltf::Accessor) -> anyhow::Error {
    anyhow!(
        "{what}: accessor {} ({} elements) reaches beyond its buffer view or buffer",
        a.index(),
        a.count()
    )
}

/// Every attribute of a primitive has one element per vertex: `len` of `what` against
/// POSITION's `n`.
fn check_len(what: &str, len: usize, n: usize) -> Result<()> {
    ensure!(
        len == n,
        "{what} has {len} elements, POSITION {n}: every attribute of a primitive has \
         one element per vertex"
    );
    Ok(())
}

/// An optional attribute `what` as `read` (the reader's), with its `accessor` when the
/// primitive names one: absent is `None`, named but unreadable an error, and so is a count
/// other than POSITION's `n`.
fn optional<T>(
    read: Option<Vec<T>>,
    accessor: Option<gltf::Accessor>,
    what: &str,
    n: usize,
) -> Result<Option<Vec<T>>> {
    if let (None, Some(a)) = (&read, accessor) {
        return Err(unreadable(what, &a));
    }
    if let Some(v) = &read {
        check_len(what, v.len(), n)?;
    }
    Ok(read)
}

/// COLOR_0 through accessor `a`, read and checked: one finite colour per vertex (`n`).
fn colors_0<'a, 's, F>(
    reader: &gltf::mesh::Reader<'a, 's, F>,
    a: &gltf::Accessor,
    n: usize,
) -> Result<Vec<[f32; 4]>>
where
    F: Clone + Fn(gltf::Buffer<'a>) -> Option<&'s [u8]>,
{
    let v = read_color_0(reader, a)?.ok_or_else(|| unreadable("COLOR_0", a))?;
    check_len("COLOR_0", v.len(), n)?;
    if let Some(i) = v.iter().position(|c| !c.iter().all(|x| x.is_finite())) {
        bail!("vertex {i}: COLOR_0 {:?} is not finite", v[i]);
    }
    Ok(v)
}

/// The primitive's indices (0..n without an accessor), each checked against the `n` vertices.
fn indices<'a, 's, F>(
    reader: &gltf::mesh::Reader<'a, 's, F>,
    prim: &gltf::Primitive,
    n: usize,
) -> Result<Vec<u32>>
where
    F: Clone + Fn(gltf::Buffer<'a>) -> Option<&'s [u8]>,
{
    let indices: Vec<u32> = match (reader.read_indices(), prim.indices()) {
        (Some(r), _) => r.into_u32().collect(),
        (None, Some(a)) => return Err(unreadable("indices", &a)),
        (None, None) => (0..n as u32).collect(),
    };
    if let Some(k) = indices.iter().position(|&i| i as usize >= n) {
        bail!(
            "indices[{k}] = {} is out of range for {n} vertices (POSITION's count)",
            indices[k]
        );
    }
    Ok(indices)
}

/// A primitive's `COLOR_0` (accessor `a`) as linear RGBA, after checking its type against the
/// spec's (the crate's reader panics on others): `VEC3` or `VEC4` of `FLOAT`, or of normalized
/// `UNSIGNED_BYTE` or `UNSIGNED_SHORT` (`t / 255` and `t / 65535`, correctly rounded; the
/// crate's own conversion multiplies by a rounded reciprocal); alpha 1 for `VEC3`. `None`:
/// the accessor's data cannot be read.
fn read_color_0<'a, 's, F>(
    reader: &gltf::mesh::Reader<'a, 's, F>,
    a: &gltf::Accessor,
) -> Result<Option<Vec<[f32; 4]>>>
where
    F: Clone + Fn(gltf::Buffer<'a>) -> Option<&'s [u8]>,
{
    use gltf::accessor::{DataType as D, Dimensions as V};
    use gltf::mesh::util::ReadColors as R;
    let ok_type = match a.data_type() {
        D::F32 => true,
        D::U8 | D::U16 => a.normalized(),
        _ => false,
    };
    if !(ok_type && matches!(a.dimensions(), V::Vec3 | V::Vec4)) {
        bail!(
            "COLOR_0: accessor {} is {:?} of {:?}{}: glTF allows VEC3 or VEC4 of FLOAT, \
             normalized UNSIGNED_BYTE or normalized UNSIGNED_SHORT",
            a.index(),
            a.dimensions(),
            a.data_type(),
            if a.normalized() { " (normalized)" } else { "" }
        );
    }
    let b = |t: u8| t as f32 / 255.0;
    let s = |t: u16| t as f32 / 65535.0;
    Ok(reader.read_colors(0).map(|r| match r {
        R::RgbU8(i) => i.map(|c| [b(c[0]), b(c[1]), b(c[2]), 1.0]).collect(),
        R::RgbU16(i) => i.map(|c| [s(c[0]), s(c[1]), s(c[2]), 1.0]).collect(),
        R::RgbF32(i) => i.map(|c| [c[0], c[1], c[2], 1.0]).collect(),
        R::RgbaU8(i) => i.map(|c| c.map(b)).collect(),
        R::RgbaU16(i) => i.map(|c| c.map(s)).collect(),
        R::RgbaF32(i) => i.collect(),
    }))
}

/// The triangles of a primitive's index list, in the spec's order: `TRIANGLES` by threes
/// (a trailing incomplete triangle dropped), `TRIANGLE_STRIP` with every odd triangle's last
/// two vertices swapped so all keep the strip's winding, `TRIANGLE_FAN` around the first.
pub fn assemble(mode: Mode, idx: &[u32]) -> Vec<[u32; 3]> {
    match mode {
        Mode::Triangles => idx.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect(),
        Mode::TriangleStrip => (0..idx.len().saturating_sub(2))
            .map(|i| {
                if i % 2 == 0 {
                    [idx[i], idx[i + 1], idx[i + 2]]
                } else {
                    [idx[i], idx[i + 2], idx[i + 1]]
                }
            })
            .collect(),
        Mode::TriangleFan => (1..idx.len().saturating_sub(1))
            .map(|i| [idx[i], idx[i + 1], idx[0]])
            .collect(),
        _ => Vec::new(),
    }
}

/// A glTF sampler as texmap's filter, mip filter and wraps. texmap filters one way within a
/// level: `minFilter`'s level filter where it is set (the frames texmap renders mostly minify),
/// else `magFilter`'s; the mip filter is `minFilter`'s. Absent fields take the defaults the
/// spec leaves to the client, chosen as most viewers do: `LINEAR` magnification and
/// `LINEAR_MIPMAP_LINEAR` minification. Wraps: 33071 clamp-to-edge, 33648 mirrored-repeat,
/// 10497 repeat (the default).
pub fn sampler(s: &gltf::texture::Sampler) -> (Filter, Mipmap, [Wrap; 3]) {
    let wrap = |w: WrappingMode| match w {
        WrappingMode::ClampToEdge => Wrap::ClampToEdge,
        WrappingMode::MirroredRepeat => Wrap::MirroredRepeat,
        WrappingMode::Repeat => Wrap::Repeat,
    };
    let mag = match s.mag_filter() {
        Some(MagFilter::Nearest) => Filter::Nearest,
        Some(MagFilter::Linear) | None => Filter::Linear,
    };
    let (filter, mipmap) = match s.min_filter() {
        Some(MinFilter::Nearest) => (Filter::Nearest, Mipmap::None),
        Some(MinFilter::Linear) => (Filter::Linear, Mipmap::None),
        Some(MinFilter::NearestMipmapNearest) => (Filter::Nearest, Mipmap::Nearest),
        Some(MinFilter::LinearMipmapNearest) => (Filter::Linear, Mipmap::Nearest),
        Some(MinFilter::NearestMipmapLinear) => (Filter::Nearest, Mipmap::Linear),
        Some(MinFilter::LinearMipmapLinear) => (Filter::Linear, Mipmap::Linear),
        None => (mag, Mipmap::Linear),
    };
    let (u, v) = (wrap(s.wrap_s()), wrap(s.wrap_t()));
    (filter, mipmap, [u, v, v])
}

/// A decoded glTF image as `rgba8-srgb` texels (glTF's base colour is sRGB-encoded).
fn rgba8(d: &gltf::image::Data) -> Result<Texture2D> {
    use gltf::image::Format as F;
    let px = (d.width as usize) * (d.height as usize);
    let mut out = Vec::with_capacity(px * 4);
    let chunk = |n: usize| d.pixels.chunks_exact(n);
    match d.format {
        F::R8G8B8A8 => out.extend_from_slice(&d.pixels),
        F::R8G8B8 => chunk(3).for_each(|c| out.extend([c[0], c[1], c[2], 255])),
        F::R8G8 => chunk(2).for_each(|c| out.extend([c[0], c[0], c[0], c[1]])),
        F::R8 => chunk(1).for_each(|c| out.extend([c[0], c[0], c[0], 255])),
        other => bail!("pixel format {other:?}: texmap reads 8-bit images (PNG, JPEG)"),
    }
    Texture2D::new(d.width, d.height, Format::Rgba8Srgb, out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The spec's orders: a strip keeps its winding, a fan turns around its first vertex.
    #[test]
    fn strips_and_fans() {
        let i = [0, 1, 2, 3, 4];
        assert_eq!(
            assemble(Mode::TriangleStrip, &i),
            vec![[0, 1, 2], [1, 3, 2], [2, 3, 4]]
        );
        assert_eq!(
            assemble(Mode::TriangleFan, &i),
            vec![[1, 2, 0], [2, 3, 0], [3, 4, 0]]
        );
        assert_eq!(assemble(Mode::Triangles, &i), vec![[0, 1, 2]]);
        assert!(assemble(Mode::TriangleStrip, &i[..2]).is_empty());
    }

    /// Column-major products, and the normal matrix of a mirror.
    #[test]
    fn matrices() {
        let mut t = IDENTITY;
        t[3] = [1.0, 2.0, 3.0, 1.0];
        let mut s = IDENTITY;
        s[0][0] = -2.0;
        let m = mul(&t, &s);
        assert_eq!(transform_point(&m, [1.0, 1.0, 1.0]), [-1.0, 3.0, 4.0]);
        let (nm, det) = normal_matrix(&m);
        assert_eq!(det, -2.0);
        assert_eq!(nm[0][0], 1.0);
        assert_eq!(nm[1][1], -2.0);
    }
}

#[cfg(test)]
mod sampler_tests {
    use super::*;

    /// Every wrap code and filter enum onto texmap's, and the defaults of absent fields.
    #[test]
    fn samplers_map_onto_texmap() {
        let json = r#"{"asset": {"version": "2.0"}, "samplers": [
            {"wrapS": 33071, "wrapT": 33648, "magFilter": 9728, "minFilter": 9728},
            {"wrapS": 10497, "wrapT": 33071, "magFilter": 9729, "minFilter": 9985},
            {"minFilter": 9984},
            {"minFilter": 9986},
            {"magFilter": 9728, "minFilter": 9729},
            {"magFilter": 9728}
        ]}"#;
        let doc = gltf::Gltf::from_slice(json.as_bytes()).unwrap();
        let got: Vec<_> = doc.samplers().map(|s| sampler(&s)).collect();
        use Filter::{Linear as L, Nearest as N};
        use Wrap::{ClampToEdge as C, MirroredRepeat as M, Repeat as R};
        assert_eq!(
            got,
            vec![
                (N, Mipmap::None, [C, M, M]),
                (L, Mipmap::Nearest, [R, C, C]),
                (N, Mipmap::Nearest, [R, R, R]),
                (N, Mipmap::Linear, [R, R, R]),
                (L, Mipmap::None, [R, R, R]),
                (N, Mipmap::Linear, [R, R, R]),
            ]
        );
    }
}

/// `KHR_texture_transform`'s offset, rotation (radians) and scale.
type UvTransform = ([f32; 2], f64, [f32; 2]);

/// A primitive's vertex attributes as read and checked: one element per vertex each.
struct Vertices {
    pos: Vec<[f32; 3]>,
    normals: Option<Vec<[f32; 3]>>,
    tangents: Option<Vec<[f32; 4]>>,
    uvs: Option<Vec<[f32; 2]>>,
    colors: Option<Vec<[f32; 4]>>,
}

/// Why a primitive of `mode` is not drawn (`None`: a triangle mode texmap draws).
fn refused_mode(mode: Mode, name: &str) -> Option<String> {
    if matches!(
        mode,
        Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan
    ) {
        return None;
    }
    let mode_name = match mode {
        Mode::Points => "POINTS",
        Mode::Lines => "LINES",
        Mode::LineLoop => "LINE_LOOP",
        Mode::LineStrip => "LINE_STRIP",
        _ => "?",
    };
    Some(format!(
        "{name}: mode {mode_name} is not drawn (texmap draws triangles: TRIANGLES, \
         TRIANGLE_STRIP, TRIANGLE_FAN): refused"
    ))
}
