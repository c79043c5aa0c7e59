//! Bump and normal mapping cases, GPU (`raster_resolve.comp`'s `BUMP` variant) against the CPU
//! reference through the pair ([`crate::pair::bump`]): the raster checks of
//! [`crate::pair::raster::check_frame_bump`] and the perturbed normals within
//! [`crate::reference::bump::normal_bound`]; and the constant height map, bit for bit the
//! unbumped frame.

use anyhow::Result;

use crate::compare::{Field, Tolerance};
use crate::gpu::ops::raster as op;
use crate::mesh::Mesh;
use crate::pair::bump::{run_bump, setup_bump};
use crate::params::bump::Bump;
use crate::params::raster::{RasterParams, Scene};
use crate::texture::Texture2D;

/// A 64x32 RGBA8 map of smooth bumps (`sin` across, `cos` down, grey), or (`normal`) the
/// tangent-space normal map of the same relief, encoded `(n + 1) / 2`.
pub fn synthetic_map(normal: bool) -> Result<Texture2D> {
    use std::f64::consts::TAU;
    let (w, h) = (64u32, 32u32);
    let height =
        |x: f64, y: f64| 0.5 + 0.4 * (TAU * 4.0 * x / w as f64).sin() * (TAU * y / h as f64).cos();
    let mut data = Vec::with_capacity((w * h * 4) as usize);
    for y in 0..h {
        for x in 0..w {
            let (xf, yf) = (x as f64 + 0.5, y as f64 + 0.5);
            let px = if normal {
                let gx = (height(xf + 0.5, yf) - height(xf - 0.5, yf)) * 4.0;
                let gy = -(height(xf, yf + 0.5) - height(xf, yf - 0.5)) * 4.0;
                let l = (gx * gx + gy * gy + 1.0).sqrt();
                [-gx / l, -gy / l, 1.0 / l].map(|c| ((c + 1.0) * 0.5 * 255.0).round() as u8)
            } else {
                [(height(xf, yf) * 255.0).round() as u8; 3]
            };
            data.extend([px[0], px[1], px[2], 255]);
        }
    }
    Texture2D::new(w, h, crate::texture::Format::Rgba8, data)
}

/// The bump cases: a lit, checker-textured sphere with the synthetic height map and with its
/// normal map (both within bounds), and a constant height map, whose every output must be
/// the unbumped frame's bit for bit on the GPU.
pub fn cases() -> Vec<super::Case> {
    use super::Case;
    use crate::params::bump::BumpKind;
    use crate::params::raster::{Interpolation, Mapping};
    let sphere = || -> Result<(Mesh, Scene, RasterParams, crate::tangent::CornerTangents)> {
        let mesh = Mesh::sphere(48, 24)?;
        let mut scene = Scene::new(80, 64);
        scene.eye = [-2.2, -1.0, 1.2];
        let mut p =
            crate::pair::raster::params_for(&scene, Mapping::Uv, Interpolation::Perspective);
        p.light = 1;
        let corners = crate::tangent::mikktspace(&mesh, "sphere")?;
        Ok((mesh, scene, p, corners))
    };
    let checker = || Texture2D::procedural("checker:32x32", crate::texture::Format::Rgba8);
    let mut cases = Vec::new();
    for (name, kind, scale) in [
        ("height-sphere", BumpKind::Height, 6.0),
        ("normal-sphere", BumpKind::Normal, 1.0),
    ] {
        cases.push(Case::new(format!("raster/bump/{name}"), move |gpu| {
            let (mesh, scene, p, corners) = sphere()?;
            let map = synthetic_map(kind == BumpKind::Normal)?;
            let mut b = Bump::new(kind, scale, map, name)?;
            let tris = setup_bump(&mesh, &scene, &corners, &mut b)?;
            Ok(run_bump(gpu, &tris, &p, &checker()?, &b, &b)?.0)
        }));
    }
    cases.push(Case::new("raster/bump/constant-height", move |gpu| {
        let (mesh, scene, p, corners) = sphere()?;
        let map = Texture2D::new(4, 4, crate::texture::Format::Rgba8, [90, 90, 90, 255].repeat(16))?;
        let mut b = Bump::new(BumpKind::Height, 6.0, map, "constant")?;
        let tris = setup_bump(&mesh, &scene, &corners, &mut b)?;
        let tex = checker()?;
        let (mut r, _, g) = run_bump(gpu, &tris, &p, &tex, &b, &b)?;
        let plain = op::render(gpu, &tris, &p, &op::upload_texture(gpu, &tex)?)?;
        let (w, h) = (p.width, p.height);
        let bits = |v: &[[f32; 4]]| -> Vec<f64> {
            v.iter().flat_map(|c| c.map(|x| x.to_bits() as f64)).collect()
        };
        for (what, a, b) in [
            ("normals", &g.normal, &plain.normal),
            ("colours", &g.color, &plain.color),
        ] {
            r.check(
                &format!("{what} (f32 bits): GPU with a constant height map vs without (a zero gradient is the unperturbed path: bit for bit)"),
                Field::new(w, h, 4, bits(a)),
                Field::new(w, h, 4, bits(b)),
                &Tolerance::Exact,
            )?;
        }
        Ok(r)
    }));
    cases
}
