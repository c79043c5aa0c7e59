//! Bump and normal mapping on both sides: the GPU's `raster_resolve.comp` `BUMP` variant
//! against the CPU reference ([`crate::reference::bump`]), the frame held to the raster checks
//! of [`super::raster::check_frame_bump`] (ids, keys and depth bit for bit; uv within its
//! bound; the colour within the sampler's bounds times the Lambert factor of the GPU's own
//! normal) and the perturbed normals within [`bump::normal_bound`]; the shared step of the bump
//! cases, `texmap render --bump` and the demo.

use anyhow::Result;

use crate::compare::checks::CaseResult;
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
    let (lo, hi, centre) = super::raster::covered_bounds(&c.record, |i, rec| {
        let (px, py) = ((i % w as usize) as i32, (i / w as usize) as i32);
        let uv = g.uv[i];
        let (n, e) = bump::normal_bound(tris, params, b, inputs, rec as usize, px, py, uv);
        n.map(|v| (v, e))
    });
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
