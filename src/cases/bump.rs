//! Bump and normal mapping, GPU (`raster_resolve.comp`'s `BUMP` variant) against the CPU
//! reference ([`crate::reference::bump`]): the raster checks of
//! [`super::raster::check_frame_bump`] (ids, keys and depth bit for bit; uv within its bound;
//! the colour within the sampler's bounds times the Lambert factor of the GPU's own normal),
//! and the perturbed normals within [`bump::normal_bound`].

use anyhow::Result;

use super::CaseResult;
use crate::compare::{Field, Tolerance};
use crate::gpu::ops::raster::{self as op, RasterOutput};
use crate::gpu::Gpu;
use crate::mesh::Mesh;
use crate::params::bump::Bump;
use crate::params::raster::{setup, RasterParams, RasterTri, Scene};
use crate::reference::bump;
use crate::reference::raster::{self as cpu, Frame, Shading};
use crate::texture::Texture2D;

/// The GPU's shading normals against the reference's at the GPU's own uv (the uv's own error
/// is checked apart, and the map's texels and fractions are then the same on both sides), per
/// pixel within [`bump::normal_bound`]; background NaN on both.
pub fn check_normals(
    r: &mut CaseResult,
    tris: &[RasterTri],
    params: &RasterParams,
    b: &Bump,
    g: &RasterOutput,
    c: &Frame,
) -> Result<()> {
    let (w, h) = (params.width, params.height);
    let inputs = bump::BoundInputs::new(b);
    let (mut lo, mut hi, mut centre) = (Vec::new(), Vec::new(), Vec::new());
    for (i, &rec) in c.record.iter().enumerate() {
        if rec == u32::MAX {
            lo.extend([f64::NAN; 3]);
            hi.extend([f64::NAN; 3]);
            centre.extend([f64::NAN; 3]);
            continue;
        }
        let (px, py) = ((i % w as usize) as i32, (i / w as usize) as i32);
        let uv = g.uv[i];
        let (n, e) = bump::normal_bound(tris, params, b, inputs, rec as usize, px, py, uv);
        for v in n {
            lo.push(v - e);
            hi.push(v + e);
            centre.push(v);
        }
    }
    let nf = |d: Vec<f64>| Field::new(w, h, 3, d).with_range(-1.0, 1.0);
    r.check(
        &format!(
            "normals ({} {}): GPU f32 vs CPU f64 at the GPU's uv (the interpolation bound carried through the tangent frame and the perturbation)",
            b.kind.flag(),
            b.scale
        ),
        nf(g.normal
            .iter()
            .flat_map(|v| [v[0], v[1], v[2]].map(|x| x as f64))
            .collect()),
        nf(centre),
        &Tolerance::Bounds {
            lo: nf(lo),
            hi: nf(hi),
            why: "per pixel: bump::normal_bound (unit normal and tangent within INTERP_ULPS, the f32 steps of the frame, heights and perturbation)".into(),
        },
    )
}

/// The mesh's records with `bump`'s tangents filled in from `corners`
/// ([`crate::tangent::record_tangents`]).
pub fn setup_bump(
    mesh: &Mesh,
    scene: &Scene,
    corners: &crate::tangent::CornerTangents,
    bump: &mut Bump,
) -> Result<Vec<RasterTri>> {
    let tris = setup(mesh, scene)?;
    bump.tangents = crate::tangent::record_tangents(mesh, corners, &tris)?.into();
    Ok(tris)
}

/// Renders `tris` textured with `tex` and `gpu_bump` on the GPU and `cpu_bump` on the CPU (the
/// same map normally; a test gives them different scales to show the bound fails), and
/// checks the frame ([`super::raster::check_frame_bump`] against `cpu_bump`).
pub fn run_bump(
    gpu: &Gpu,
    tris: &[RasterTri],
    params: &RasterParams,
    tex: &Texture2D,
    gpu_bump: &Bump,
    cpu_bump: &Bump,
) -> Result<(CaseResult, Frame, RasterOutput)> {
    let mut r = CaseResult::new();
    let mut gtex = op::upload_texture(gpu, tex)?;
    op::attach_bump(gpu, &mut gtex, gpu_bump)?;
    let g = op::render(gpu, tris, params, &gtex)?;
    let vis = cpu::visibility(tris, params.width, params.height);
    let shading = Shading::Texture(Some(tex));
    let c = bump::resolve(tris, &vis, params, shading, cpu_bump)?;
    super::raster::check_frame_bump(&mut r, tris, params, shading, cpu_bump, &g, &c, &vis)?;
    r.note(format!(
        "{} records, {} {}x{} scale {}; GPU raster {:.2} ms, resolve {:.2} ms",
        tris.len(),
        gpu_bump.kind.flag(),
        gpu_bump.map.width,
        gpu_bump.map.height,
        gpu_bump.scale,
        g.raster_ms,
        g.resolve_ms
    ));
    Ok((r, c, g))
}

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
        let mut p = super::raster::params_for(&scene, Mapping::Uv, Interpolation::Perspective);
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
