//! Wavefront OBJ scenes: the geometry from texmap's own reader ([`Mesh::load_obj_groups`]),
//! the materials from the MTL files its `mtllib` statements name (`tobj`'s MTL reader), paths
//! relative to the file that names them.
//!
//! Each `usemtl` group's triangles get that material: `Kd` (with `d` as alpha) as the base
//! colour, `map_Kd` as the texture (repeat wrap, bilinear, lower-left uv origin: OBJ has no
//! sampler; a `-clamp on` option clamps to the edge). Triangles before the first `usemtl`, and
//! groups naming a material no library defines (a warning), are white. A library that cannot
//! be read is a warning too (viewers draw such files white); a `map_Kd` image that cannot be
//! read is an error naming the MTL file and the image.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};

use super::{Material, SceneFile};
use crate::mesh::Mesh;
use crate::params::sampler::{Convention, Filter, Origin, SamplerParams, Wrap};
use crate::texture::{Format, Texture2D};

/// Loads an OBJ file and its materials; every error names the file.
pub fn load(path: &Path) -> Result<SceneFile> {
    let (mesh, groups) = Mesh::load_obj_groups(path)?;
    let dir = path.parent().unwrap_or(Path::new(""));
    let f = path.display();
    // Material name -> (MTL file, its definition); the first library defining a name wins.
    let mut defined: HashMap<String, (PathBuf, tobj::Material)> = HashMap::new();
    for lib in &groups.mtllibs {
        for file in library_files(dir, lib) {
            match tobj::load_mtl(&file) {
                Ok((mats, _)) => {
                    for m in mats {
                        defined.entry(m.name.clone()).or_insert((file.clone(), m));
                    }
                }
                Err(e) => log::warn!(
                    "{f}: mtllib {}: cannot read it ({e}): its materials are drawn white",
                    file.display()
                ),
            }
        }
    }
    let mut materials = vec![Material::default_named("(no material)", Origin::LowerLeft)];
    let mut slot: HashMap<&str, u32> = HashMap::new();
    let mut material = vec![0u32; mesh.triangles()];
    for (g, (first, name)) in groups.usemtl.iter().enumerate() {
        let end = groups
            .usemtl
            .get(g + 1)
            .map_or(mesh.triangles(), |n| n.0 as usize);
        let first = *first as usize;
        if first >= end {
            continue;
        }
        let s = match slot.get(name.as_str()) {
            Some(&s) => s,
            None => {
                let m = match defined.get(name) {
                    Some((file, m)) => material_of(file, m)?,
                    None => {
                        log::warn!("{f}: usemtl {name:?}: no mtllib defines it: drawn white");
                        Material::default_named(name, Origin::LowerLeft)
                    }
                };
                materials.push(m);
                let s = materials.len() as u32 - 1;
                slot.insert(name, s);
                s
            }
        };
        material[first..end].fill(s);
    }
    Ok(SceneFile {
        mesh,
        material,
        materials,
        cameras: Vec::new(),
        tangents: None,
        colors: None,
    })
}

/// The files an `mtllib` statement names: the whole text as one name when such a file exists
/// (names may hold spaces), else each word (the statement may list several).
fn library_files(dir: &Path, lib: &str) -> Vec<PathBuf> {
    let whole = dir.join(lib);
    if whole.is_file() {
        return vec![whole];
    }
    lib.split_whitespace().map(|w| dir.join(w)).collect()
}

/// texmap's material for an MTL definition read from `file`.
fn material_of(file: &Path, m: &tobj::Material) -> Result<Material> {
    let mut out = Material::default_named(&m.name, Origin::LowerLeft);
    let kd = m.diffuse.unwrap_or([1.0; 3]);
    out.base_color = [kd[0], kd[1], kd[2], m.dissolve.unwrap_or(1.0)];
    if let Some(spec) = &m.diffuse_texture {
        let (name, clamp) = texture_options(spec);
        let dir = file.parent().unwrap_or(Path::new(""));
        let p = dir.join(name.replace('\\', "/"));
        let tex = Texture2D::load(&p, Format::Rgba8Srgb).with_context(|| {
            format!(
                "{}: material {:?}: map_Kd {}",
                file.display(),
                m.name,
                p.display()
            )
        })?;
        out.texture = Some(tex);
        let wrap = if clamp {
            Wrap::ClampToEdge
        } else {
            Wrap::Repeat
        };
        out.sampler = SamplerParams::new(
            Filter::Linear,
            [wrap; 3],
            Convention::Center,
            Origin::LowerLeft,
        );
    }
    Ok(out)
}

/// A `map_Kd` statement's file name and whether it says `-clamp on`: options (`-name`
/// followed by their values) come first, the file name is the rest.
fn texture_options(spec: &str) -> (String, bool) {
    let words: Vec<&str> = spec.split_whitespace().collect();
    let mut i = 0;
    let mut clamp = false;
    // Values each option takes (the MTL spec's; `-o`, `-s`, `-t` take 1 to 3 numbers).
    while i < words.len() && words[i].starts_with('-') {
        let opt = words[i];
        i += 1;
        let n = match opt {
            "-clamp" => {
                clamp = words.get(i).is_some_and(|w| *w == "on");
                1
            }
            "-blendu" | "-blendv" | "-cc" | "-boost" | "-texres" | "-bm" | "-imfchan" => 1,
            "-mm" => 2,
            "-o" | "-s" | "-t" => {
                let nums = words[i..]
                    .iter()
                    .take(3)
                    .take_while(|w| w.parse::<f64>().is_ok())
                    .count();
                nums.min(words.len().saturating_sub(i + 1))
            }
            _ => 0,
        };
        i = (i + n).min(words.len());
    }
    (words[i.min(words.len())..].join(" "), clamp)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn map_kd_options() {
        assert_eq!(texture_options("a b.png"), ("a b.png".into(), false));
        assert_eq!(
            texture_options("-clamp on -s 2 2 1 t.png"),
            ("t.png".into(), true)
        );
        assert_eq!(texture_options("-o 0.5 t.png"), ("t.png".into(), false));
    }

    /// Two `usemtl` groups, a texture each, relative to the MTL file; an undefined name is
    /// white.
    #[test]
    fn groups_and_materials() {
        let dir = std::env::temp_dir().join(format!("texmap-obj-scene-{}", std::process::id()));
        std::fs::create_dir_all(dir.join("tex")).unwrap();
        let img = image::RgbaImage::from_pixel(2, 2, image::Rgba([255, 0, 0, 255]));
        img.save(dir.join("tex/red.png")).unwrap();
        std::fs::write(
            dir.join("m.mtl"),
            "newmtl red\nKd 1 1 1\nmap_Kd tex/red.png\n\nnewmtl half grey\nKd 0.5 0.5 0.5\n",
        )
        .unwrap();
        std::fs::write(
            dir.join("s.obj"),
            "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3\nusemtl red\nf 1 3 4\n\
             usemtl half grey\nf 1 2 4\nusemtl nowhere\nf 2 3 4\n",
        )
        .unwrap();
        let s = load(&dir.join("s.obj")).unwrap();
        assert_eq!(s.material, vec![0, 1, 2, 3]);
        assert!(s.materials[1].texture.is_some());
        assert_eq!(s.materials[2].name, "half grey");
        assert_eq!(s.materials[2].base_color, [0.5, 0.5, 0.5, 1.0]);
        assert!(s.materials[3].texture.is_none());
        std::fs::remove_dir_all(&dir).ok();
    }
}
