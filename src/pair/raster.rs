//! The rasterizer on both sides: the GLSL compute pass (`raster.comp` + `raster_resolve.comp`),
//! the driver's graphics pipeline and the CPU reference on the same setup records, and every
//! comparison of their frames with the bound that relates them; the shared step of the raster
//! cases, `texmap render`, the benchmarks and the demo.
//!
//! Tolerances (derivations in docs/tolerances.md):
//! - visibility keys, ids and depth, GLSL vs CPU: exact (the same integer coverage and the same
//!   correctly rounded f32 depth plane);
//! - uv, GLSL vs CPU: [`cpu::uv_bounds`] (`INTERP_ULPS` u of the largest vertex attribute,
//!   through the mapping); normals: [`tolerance::normal_error`]; gradients:
//!   [`cpu::grad_error`];
//! - colour: the reference sampler's bounds at the backend's own uv, times the Lambert factor
//!   of its own normal within [`tolerance::GLSL_LAMBERT_ULPS`] u (a driver: its policy's);
//! - the driver against the compute frame: [`tolerance::driver_depth_bound`] and
//!   [`tolerance::driver_uv_error`] scaled by the device's [`crate::compare::DriverPolicy`]
//!   (counts of a known implementation's f32 arithmetic, not Vulkan guarantees), see
//!   [`check_driver`].
//!
//! Every bound of the rasterizer not in `reference::raster` (uv, gradients) is in
//! [`crate::reference::tolerance`]; the per-driver numbers are `compare::DriverPolicy`'s.

use anyhow::Result;

use crate::compare::checks::CaseResult;
use crate::compare::{DriverPolicy, Field, Tolerance};
use crate::gpu::ops::raster::{self as op, RasterOutput};
use crate::gpu::Gpu;
use crate::mesh::Mesh;
use crate::params::lod::LodParams;
use crate::params::raster::{
    setup, setup_with_bits, Interpolation, Mapping, Projection, RasterParams, RasterTri, Scene,
    SUBPIXEL_BITS,
};
use crate::params::sampler::{Convention, Filter, Origin, SamplerParams, Wrap};
use crate::reference::lod::{Freedom, LodInput, LodReference};
use crate::reference::raster::{self as cpu, Frame, Shading};
use crate::reference::sampler::{Precision, Reference};
use crate::reference::tolerance::{self, driver_depth_bound, driver_uv_error};
use crate::texture::{Format, Texture2D};

const U: f64 = 1.0 / 16_777_216.0;

/// Shading parameters for a scene with `mapping`, lower-left origin (the seed's), bilinear.
pub fn params_for(scene: &Scene, mapping: Mapping, interp: Interpolation) -> RasterParams {
    let l = scene.light_dir();
    RasterParams {
        sampler: SamplerParams::new(
            Filter::Linear,
            [Wrap::Repeat; 3],
            Convention::Center,
            Origin::LowerLeft,
        ),
        width: scene.width,
        height: scene.height,
        mapping: mapping as u32,
        interpolation: interp as u32,
        background: [0.0, 0.0, 0.0, 1.0],
        light_dir: [l[0] as f32, l[1] as f32, l[2] as f32, 1.0],
        ..bytemuck::Zeroable::zeroed()
    }
}

/// A 1x1 white RGBA8 texture (untextured rendering).
pub fn white() -> Texture2D {
    Texture2D::new(1, 1, Format::Rgba8, vec![255; 4]).expect("1x1 texture")
}

/// Every GPU-vs-reference comparison of one frame: visibility keys, ids and depth bit for bit;
/// uv and normals within their per-pixel bounds; colours within the reference sampler's
/// bounds at the GPU's own uv (so a texel boundary between the two uv's cannot flip a
/// nearest sample), times the Lambert factor of the GPU's normal. Across levels
/// ([`Shading::Lod`]) also the gradients within [`cpu::grad_error`], and the colour within the
/// LOD reference's bounds at the GPU's own uv and gradients.
pub fn check_frame(
    r: &mut CaseResult,
    tris: &[RasterTri],
    params: &RasterParams,
    tex: &Texture2D,
    g: &RasterOutput,
    c: &Frame,
    vis: &[u64],
) -> Result<()> {
    check_frame_with(r, tris, params, Shading::Texture(Some(tex)), g, c, vis)
}

/// [`check_frame`] for any [`Shading`]: with solid noise, colours are held to the noise's
/// bound at the reference's position, the GPU's coordinates within the interpolation bound of
/// it ([`cpu::solid_colour`]), times the Lambert factor of the GPU's normal.
pub fn check_frame_with(
    r: &mut CaseResult,
    tris: &[RasterTri],
    params: &RasterParams,
    shading: Shading,
    g: &RasterOutput,
    c: &Frame,
    vis: &[u64],
) -> Result<()> {
    check_frame_inner(r, tris, params, shading, None, None, g, c, vis)
}

/// [`check_frame_with`] for a frame shaded with a bump or normal map: the same checks, the
/// normals (the perturbed ones) held to [`crate::reference::bump::normal_bound`] instead
/// ([`super::bump::check_normals`]); the colour, as everywhere, at the GPU's own normal.
#[allow(clippy::too_many_arguments)]
pub fn check_frame_bump(
    r: &mut CaseResult,
    tris: &[RasterTri],
    params: &RasterParams,
    shading: Shading,
    bump: &crate::params::bump::Bump,
    g: &RasterOutput,
    c: &Frame,
    vis: &[u64],
) -> Result<()> {
    check_frame_inner(r, tris, params, shading, Some(bump), None, g, c, vis)
}

/// [`check_frame_with`] (or [`check_frame_bump`] with `bump`) for a frame shaded with vertex
/// colours ([`crate::params::vertex_color`]): the same checks, the colour bound carried through
/// the product by the vertex colour, whose GPU value lies within
/// [`crate::reference::vertex_color::color_bound`] of the reference's at the pixel.
#[allow(clippy::too_many_arguments)]
pub fn check_frame_colors(
    r: &mut CaseResult,
    tris: &[RasterTri],
    params: &RasterParams,
    shading: Shading,
    bump: Option<&crate::params::bump::Bump>,
    colors: &crate::params::vertex_color::VertexColors,
    g: &RasterOutput,
    c: &Frame,
    vis: &[u64],
) -> Result<()> {
    check_frame_inner(r, tris, params, shading, bump, Some(colors), g, c, vis)
}

#[allow(clippy::too_many_arguments)]
fn check_frame_inner(
    r: &mut CaseResult,
    tris: &[RasterTri],
    params: &RasterParams,
    shading: Shading,
    bump: Option<&crate::params::bump::Bump>,
    colors: Option<&crate::params::vertex_color::VertexColors>,
    g: &RasterOutput,
    c: &Frame,
    vis: &[u64],
) -> Result<()> {
    let (w, h) = (params.width, params.height);
    let ids = |v: &[u32]| {
        Field::new(w, h, 1, v.iter().map(|&x| x as f64).collect())
            .with_range(0.0, tris.last().map_or(1.0, |t| t.id as f64 + 1.0))
    };
    // The key holds the record, so this is coverage, the depth test and its ties at once.
    let keys = |v: &[u64]| {
        Field::new(
            w,
            h,
            2,
            v.iter()
                .flat_map(|&k| [(k >> 32) as f64, (k & 0xffff_ffff) as f64])
                .collect(),
        )
    };
    r.check(
        "visibility keys depth|record: GPU atomicMin vs CPU (integer coverage, f32 depth plane: bit for bit)",
        keys(&g.vis),
        keys(vis),
        &Tolerance::Exact,
    )?;
    r.check(
        "ids k+1: GPU resolve vs CPU (integer coverage and depth test: bit for bit)",
        ids(&g.ids),
        ids(&c.ids),
        &Tolerance::Exact,
    )?;
    r.check(
        "depth: GPU vs CPU (the record's plane in the same precise f32 steps: bit for bit)",
        Field::new(w, h, 1, g.depth.iter().map(|&d| d as f64).collect()),
        Field::new(w, h, 1, c.depth.iter().map(|&d| d as f64).collect()),
        &Tolerance::Exact,
    )?;
    let (lo, hi, centre) = cpu::uv_bounds(tris, c, params, &g.uv);
    let fld = uv_field(w, h, &centre);
    r.check(
        "uv: GPU f32 vs CPU f64 (INTERP_ULPS interpolation bound through the mapping, atan at 4096 ulp)",
        fld(g.uv.iter().flat_map(|v| v.map(|x| x as f64)).collect()),
        fld(centre),
        &Tolerance::Bounds {
            lo: fld(lo),
            hi: fld(hi),
            why: "per pixel: INTERP_ULPS u times the largest vertex attribute, through the mapping".into(),
        },
    )?;
    if let Some(b) = bump {
        super::bump::check_normals(r, tris, params, b, g, c)?;
    } else {
        check_normals(r, tris, params, g, c)?;
    }
    if !c.grad.is_empty() {
        check_grads(r, tris, params, g, c)?;
    }
    let background: Vec<bool> = c.record.iter().map(|&r| r == u32::MAX).collect();
    check_colour(
        r,
        "colour: GPU vs the reference sampler at the GPU's uv (sampler bounds x Lambert factor; wireframe pixels exact)",
        tris,
        params,
        shading,
        g,
        &background,
        Some(&c.record),
        colors,
        tolerance::GLSL_LAMBERT_ULPS * U,
        |i| c.color[i],
    )
}

/// The range of the finite `values` and `init` (the range a field always spans).
fn finite_range<'v>(values: impl IntoIterator<Item = &'v f64>, init: (f64, f64)) -> (f64, f64) {
    values
        .into_iter()
        .filter(|v| v.is_finite())
        .fold(init, |(a, b), &v| (a.min(v), b.max(v)))
}

/// The fields of a uv check on a `w`x`h` frame, drawn over the finite values of `centre` and
/// [0, 1].
fn uv_field(w: u32, h: u32, centre: &[f64]) -> impl Fn(Vec<f64>) -> Field {
    let range = finite_range(centre, (0.0, 1.0));
    move |d| Field::new(w, h, 2, d).with_range(range.0, range.1)
}

/// Per-pixel bounds `v ± e` of a check over `N` channels, `at(i, rec)` giving each channel's
/// `(v, e)` at pixel `i` of record `rec`; NaN at the background (no record), where neither side
/// is judged. Lower bounds, upper bounds and the centres.
pub fn covered_bounds<const N: usize>(
    records: &[u32],
    mut at: impl FnMut(usize, u32) -> [(f64, f64); N],
) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let len = N * records.len();
    let (mut lo, mut hi, mut centre) = (
        Vec::with_capacity(len),
        Vec::with_capacity(len),
        Vec::with_capacity(len),
    );
    for (i, &rec) in records.iter().enumerate() {
        if rec == u32::MAX {
            lo.extend([f64::NAN; N]);
            hi.extend([f64::NAN; N]);
            centre.extend([f64::NAN; N]);
            continue;
        }
        for (v, e) in at(i, rec) {
            lo.push(v - e);
            hi.push(v + e);
            centre.push(v);
        }
    }
    (lo, hi, centre)
}

/// The GPU's unit normals against the reference's, per pixel within the interpolation bound.
fn check_normals(
    r: &mut CaseResult,
    tris: &[RasterTri],
    params: &RasterParams,
    g: &RasterOutput,
    c: &Frame,
) -> Result<()> {
    let (w, h) = (params.width, params.height);
    let (nlo, nhi, _) = covered_bounds(&c.record, |i, rec| {
        let t = &tris[rec as usize];
        let e = tolerance::normal_error(t, pixel_weights(t, params, i));
        c.normal[i].map(|v| (v, e))
    });
    let nf = |d: Vec<f64>| Field::new(w, h, 3, d).with_range(-1.0, 1.0);
    r.check(
        "normals: GPU f32 vs CPU f64 (interpolation bound over |n|, inversesqrt 2 ulp)",
        nf(g.normal
            .iter()
            .flat_map(|v| [v[0], v[1], v[2]].map(|x| x as f64))
            .collect()),
        nf(c.normal.iter().flatten().copied().collect()),
        &Tolerance::Bounds {
            lo: nf(nlo),
            hi: nf(nhi),
            why: "per pixel, from the interpolation bound".into(),
        },
    )
}

/// The GPU's gradients of the sampled coordinate against the reference's f64 ones
/// ([`cpu::coord_grads`]), per pixel within [`cpu::grad_error`]; background NaN on both.
fn check_grads(
    r: &mut CaseResult,
    tris: &[RasterTri],
    params: &RasterParams,
    g: &RasterOutput,
    c: &Frame,
) -> Result<()> {
    let (w, h) = (params.width, params.height);
    anyhow::ensure!(
        g.grad.len() == c.grad.len(),
        "the GPU frame has {} gradients, the reference {}",
        g.grad.len(),
        c.grad.len()
    );
    let (lo, hi, _) = covered_bounds::<4>(&c.record, |i, rec| {
        let (px, py) = ((i % w as usize) as i32, (i / w as usize) as i32);
        let e = cpu::grad_error(&tris[rec as usize], px, py, params);
        std::array::from_fn(|k| (c.grad[i][k], e[k]))
    });
    let range = finite_range(c.grad.iter().flatten(), (0.0, 0.0));
    let fld = |d: Vec<f64>| Field::new(w, h, 4, d).with_range(range.0, range.1);
    r.check(
        "uv gradients d(uv)/dx, d(uv)/dy: GPU f32 vs CPU f64 (analytic barycentric derivatives through the mapping)",
        fld(g.grad.iter().flat_map(|v| v.map(|x| x as f64)).collect()),
        fld(c.grad.iter().flatten().copied().collect()),
        &Tolerance::Bounds {
            lo: fld(lo),
            hi: fld(hi),
            why: "per pixel: GRAD_ULPS u of the weights' derivative magnitudes, through the mapping (grad_error)".into(),
        },
    )
}

/// The GPU's mip chain of `tex` for a render across levels, beside the reference's box chain
/// `cpu_chain` (the CPU's): for RGBA8 from the project's mip op on the GPU, compared with
/// `cpu_chain` bit for bit (integer arithmetic on both sides); for the other formats the mip
/// op's float rounding is `texmap mip`'s to check, and the GPU samples `cpu_chain`, so that
/// this comparison is of the sampling alone.
pub fn lod_chain(
    r: &mut CaseResult,
    gpu: &Gpu,
    tex: &Texture2D,
    cpu_chain: &[Texture2D],
) -> Result<Vec<Texture2D>> {
    if tex.format != Format::Rgba8 {
        r.note(format!(
            "{}: the GPU samples the reference's chain (the mip op's float rounding is checked by texmap mip)",
            tex.format
        ));
        return Ok(cpu_chain.to_vec());
    }
    let base = crate::params::mip::Level::from_texture(tex);
    let (levels_gpu, _) = crate::gpu::ops::mip::generate(gpu, &base, cpu_chain.len() as u32)?;
    let gpu_chain = levels_gpu
        .iter()
        .map(crate::reference::lod::level_texture)
        .collect::<Result<Vec<_>>>()?;
    let flat = |c: &[Texture2D]| -> Vec<f64> {
        c.iter()
            .flat_map(|t| t.data.iter().map(|&b| b as f64))
            .collect()
    };
    let (a, b) = (flat(&gpu_chain), flat(cpu_chain));
    r.check(
        "mip chain bytes: GPU mip op vs reference box chain (RGBA8 integer rounding: bit for bit)",
        Field::new(a.len() as u32, 1, 1, a).with_range(0.0, 255.0),
        Field::new(b.len() as u32, 1, 1, b).with_range(0.0, 255.0),
        &Tolerance::Exact,
    )?;
    Ok(gpu_chain)
}

/// [`run_scene_with`] sampling `tex`'s mip chain across levels with `lod` (gradients as the
/// source; `levels` the chain's): the GPU samples its chain ([`lod_chain`]), the reference
/// its own, and the frame is checked with the gradients ([`check_frame_with`]).
pub fn run_scene_lod(
    gpu: &Gpu,
    mesh: &Mesh,
    scene: &Scene,
    params: &RasterParams,
    tex: &Texture2D,
    lod: &LodParams,
) -> Result<(CaseResult, Vec<RasterTri>, Frame, RasterOutput)> {
    let mut r = CaseResult::new();
    let cpu_chain = crate::reference::lod::chain(tex, lod.levels)?;
    let gpu_chain = lod_chain(&mut r, gpu, tex, &cpu_chain)?;
    let tris = setup(mesh, scene)?;
    let gtex = op::upload_texture_lod(gpu, &gpu_chain, lod)?;
    let g = op::render(gpu, &tris, params, &gtex)?;
    let vis = cpu::visibility(&tris, params.width, params.height);
    let shading = Shading::Lod {
        chain: &cpu_chain,
        lod,
    };
    let c = cpu::resolve_with(&tris, &vis, params, shading)?;
    check_frame_with(&mut r, &tris, params, shading, &g, &c, &vis)?;
    r.note(format!(
        "{} records, {} levels ({}); GPU raster {:.2} ms, resolve {:.2} ms",
        tris.len(),
        lod.levels,
        lod.label(),
        g.raster_ms,
        g.resolve_ms
    ));
    Ok((r, tris, c, g))
}

/// The colour of every pixel of `g` against the reference sampler's bounds at `g`'s own uv
/// (so a texel boundary between two backends' uv's cannot flip a nearest sample), scaled by the
/// Lambert factor of `g`'s normal within `lambert_k` (for the GLSL [`tolerance::GLSL_LAMBERT_ULPS`] `u`,
/// for a driver its policy's); `background` pixels hold the background, wireframe
/// pixels `exact(i)` (integer lines in a colour exact on both sides). A solid shading is held
/// at the reference's position of each pixel's `records` entry (its bound covers the GPU's
/// position), so it needs them; `what` names the image-texture check.
#[allow(clippy::too_many_arguments)]
fn check_colour(
    r: &mut CaseResult,
    what: &str,
    tris: &[RasterTri],
    params: &RasterParams,
    shading: Shading,
    g: &RasterOutput,
    background: &[bool],
    records: Option<&[u32]>,
    colors: Option<&crate::params::vertex_color::VertexColors>,
    lambert_k: f64,
    exact: impl Fn(usize) -> [f64; 4],
) -> Result<()> {
    let (w, h) = (params.width, params.height);
    let n = w as usize * h as usize;
    let white = white();
    let refs = ColourRefs::new(params, shading, &white)?;
    let (mut clo, mut chi, mut cref) = (Vec::new(), Vec::new(), Vec::new());
    // Wireframe pixels: integer lines in a colour exact on both sides.
    let mut wired = vec![false; n];
    if params.wire != 0 {
        cpu::wire_mask(tris, w, h, |i| wired[i] = true);
    }
    for (i, &is_wire) in wired.iter().enumerate() {
        if is_wire || background[i] {
            let e = if is_wire {
                exact(i)
            } else {
                params.background.map(|x| x as f64)
            };
            clo.extend(e);
            chi.extend(e);
            cref.extend(e);
            continue;
        }
        let s = refs.sample(i, tris, params, shading, g, records)?;
        let gn = g.normal[i];
        let l = cpu::lambert(params, [gn[0] as f64, gn[1] as f64, gn[2] as f64]);
        let dl = if params.light != 0 { lambert_k } else { 0.0 };
        let vc = match colors {
            Some(vc) => {
                let rec = records.ok_or_else(|| anyhow::anyhow!("vertex colours: no records"))?[i];
                Some(vertex_colour_at(tris, params, vc, rec, i))
            }
            None => None,
        };
        let (lo, hi, value) = pixel_bounds(&s, l, dl, vc);
        clo.extend(lo);
        chi.extend(hi);
        cref.extend(value);
    }
    let cf = |d: Vec<f64>| Field::new(w, h, 4, d);
    let (what, why) = colour_labels(what, shading, colors.is_some());
    r.check(
        what,
        cf(g.color.iter().flat_map(|v| v.map(|x| x as f64)).collect()),
        cf(cref),
        &Tolerance::Bounds {
            lo: cf(clo),
            hi: cf(chi),
            why,
        },
    )?;
    Ok(())
}

/// The references a colour check samples for a shading: the image texture's (white for any
/// other shading), the volume's and the LOD chain's where the shading has them, and the f32
/// sampler's precision.
struct ColourRefs<'a> {
    sampler: Reference<'a, Texture2D>,
    volume: Option<Reference<'a, crate::texture::Volume>>,
    lod: Option<LodReference<'a>>,
    prec: Precision,
}

impl<'a> ColourRefs<'a> {
    fn new(params: &RasterParams, shading: Shading<'a>, white: &'a Texture2D) -> Result<Self> {
        let tex = match shading {
            Shading::Texture(t) => t.unwrap_or(white),
            _ => white,
        };
        let volume = match shading {
            Shading::Volume(v) => Some(Reference::new(v, 3, &params.sampler)?),
            _ => None,
        };
        let sampler = Reference::new(tex, 2, &params.sampler)?;
        let lod = match shading {
            Shading::Lod { chain, lod } => Some(LodReference::new(chain, &params.sampler, lod)?),
            _ => None,
        };
        Ok(Self {
            sampler,
            volume,
            lod,
            prec: Precision::f32_sampler(&params.sampler, 2),
        })
    }

    /// The reference's sample and bounds at pixel `i` of `g` (a covered one): an image
    /// texture at `g`'s uv, across levels at its uv and gradients, a solid one at the
    /// reference's position of the pixel's `records` entry (its bound covers `g`'s position).
    fn sample(
        &self,
        i: usize,
        tris: &[RasterTri],
        params: &RasterParams,
        shading: Shading,
        g: &RasterOutput,
        records: Option<&[u32]>,
    ) -> Result<crate::reference::sampler::Sample> {
        let uv = g.uv[i];
        let scale = params.light_dir[3] as f64;
        // The solid coordinate at the reference's position and how far the GPU's may be.
        let solid_q = || -> Result<([f64; 3], f64)> {
            let rec = records.ok_or_else(|| anyhow::anyhow!("solid shading: no records"))?[i];
            let t = &tris[rec as usize];
            let wts = pixel_weights(t, params, i);
            let pos: [f64; 3] =
                std::array::from_fn(|k| (0..3).map(|j| wts[j] * t.pos[j][k] as f64).sum());
            let q = pos.map(|x| x * scale);
            Ok((q, cpu::solid_radius(t, scale, q)))
        };
        Ok(match shading {
            Shading::Noise { solid, tables } => {
                let (q, radius) = solid_q()?;
                let (value, lo, hi) = cpu::solid_colour(solid, tables, q, radius);
                crate::reference::sampler::Sample {
                    value,
                    lo,
                    hi,
                    tap_max_abs: 1.0,
                }
            }
            Shading::Volume(_) => {
                // The sampler's bounds at the nominal f32 coordinate, its position error
                // widened by the radius: `coord_ulps` ulps of `max(|x|, n)` are at least
                // `coord_ulps n 2^-23` texels, so `radius 2^23` more ulps cover `radius n`.
                let (q, radius) = solid_q()?;
                let nominal = q.map(|x| x as f32);
                let big = q.iter().fold(0.0f64, |m, x| m.max(x.abs()));
                let vprec = Precision {
                    coord_ulps: Precision::f32_sampler(&params.sampler, 3).coord_ulps
                        + (radius + big * U) * 8_388_608.0,
                    ..Precision::f32_sampler(&params.sampler, 3)
                };
                self.volume
                    .as_ref()
                    .ok_or_else(|| anyhow::anyhow!("solid volume: no reference"))?
                    .checked_sample(nominal, &vprec)?
            }
            Shading::Texture(_) => self
                .sampler
                .checked_sample([uv[0], uv[1], 0.0], &self.prec)?,
            Shading::Lod { .. } => {
                // At the GPU's own uv and gradients: their error is checked apart
                // (check_grads), and a level or texel boundary between the two cannot flip.
                let gg = *g.grad.get(i).ok_or_else(|| {
                    anyhow::anyhow!("the GPU frame has no gradients for a LOD shading")
                })?;
                let s = self
                    .lod
                    .as_ref()
                    .ok_or_else(|| anyhow::anyhow!("LOD shading: no reference"))?
                    .sample(
                        [uv[0], uv[1]],
                        LodInput::Grad(gg),
                        Freedom::Glsl,
                        &self.prec,
                    );
                crate::reference::sampler::Sample {
                    value: s.value.map(|c| c as f64),
                    lo: s.lo,
                    hi: s.hi,
                    tap_max_abs: 1.0,
                }
            }
        })
    }
}

/// The reference's interpolation weights of record `t` at pixel `i` of the frame.
fn pixel_weights(t: &RasterTri, params: &RasterParams, i: usize) -> [f64; 3] {
    let w = params.width as usize;
    let mode = cpu::interpolation_of(params);
    cpu::weights(t, (i % w) as i32, (i / w) as i32, mode)
}

/// The reference's vertex colour of record `rec` at pixel `i` and its bound
/// ([`crate::reference::vertex_color::color_bound`]).
fn vertex_colour_at(
    tris: &[RasterTri],
    params: &RasterParams,
    vc: &crate::params::vertex_color::VertexColors,
    rec: u32,
    i: usize,
) -> ([f64; 4], [f64; 4]) {
    let wts = pixel_weights(&tris[rec as usize], params, i);
    let v = crate::reference::vertex_color::color_at(vc, rec as usize, wts);
    let e = crate::reference::vertex_color::color_bound(vc, rec as usize);
    (v, e)
}

/// The bounds and the reference value of one pixel's colour: the sample `s`'s interval times
/// the Lambert factor `l` within `dl` (RGB; alpha unlit), one rounding (`u`) of the result; with
/// a vertex colour `vc` (its value and bound), the sample's interval times the colour's, two
/// roundings (the products by the colour and by the factor): (1 + u)^2 - 1 = 2u + u^2.
fn pixel_bounds(
    s: &crate::reference::sampler::Sample,
    l: f64,
    dl: f64,
    vc: Option<([f64; 4], [f64; 4])>,
) -> ([f64; 4], [f64; 4], [f64; 4]) {
    let (mut lo, mut hi, mut value) = ([0.0; 4], [0.0; 4], [0.0; 4]);
    for k in 0..4 {
        let (f_lo, f_hi) = if k < 3 {
            ((l - dl).max(0.0), l + dl)
        } else {
            (1.0, 1.0)
        };
        let f = if k < 3 { l } else { 1.0 };
        match vc {
            Some((v, e)) => {
                let widen = 2.0 * U + U * U;
                let (v_lo, v_hi) = (v[k] - e[k], v[k] + e[k]);
                let p = [
                    s.lo[k] * v_lo,
                    s.lo[k] * v_hi,
                    s.hi[k] * v_lo,
                    s.hi[k] * v_hi,
                ];
                let (p_lo, p_hi) = (
                    p.iter().copied().fold(f64::INFINITY, f64::min),
                    p.iter().copied().fold(f64::NEG_INFINITY, f64::max),
                );
                let a = (p_lo * f_lo).min(p_lo * f_hi);
                let b = (p_hi * f_hi).max(p_hi * f_lo);
                lo[k] = a - widen * a.abs();
                hi[k] = b + widen * b.abs();
                value[k] = s.value[k] * v[k] * f;
            }
            None => {
                let a = (s.lo[k] * f_lo).min(s.lo[k] * f_hi);
                let b = (s.hi[k] * f_hi).max(s.hi[k] * f_lo);
                lo[k] = a - U * a.abs();
                hi[k] = b + U * b.abs();
                value[k] = s.value[k] * f;
            }
        }
    }
    (lo, hi, value)
}

/// The colour check's name and its tolerance's `why` for `shading` (`what` names the
/// image-texture check), with vertex colours when `colors`.
fn colour_labels<'w>(what: &'w str, shading: Shading, colors: bool) -> (&'w str, String) {
    let (what, why) = match shading {
        Shading::Texture(_) => (
            what,
            "Precision::f32_sampler bounds, Lambert factor within 6u".to_string(),
        ),
        Shading::Lod { .. } => (
            "colour: GPU vs the LOD reference at the GPU's uv and gradients (LodReference bounds, the GLSL's log2 freedom, x Lambert factor; wireframe pixels exact)",
            "LodReference::sample bounds (Freedom::Glsl) over Precision::f32_sampler per level; Lambert factor within 6u".to_string(),
        ),
        Shading::Volume(_) => (
            "colour: GPU solid volume vs the reference 3D sampler at the reference's position (sampler bounds widened by the position's interpolation bound, x Lambert factor)",
            "Precision::f32_sampler bounds in 3D, coordinate error plus the GPU's position within INTERP_ULPS of the reference's; Lambert factor within 6u".to_string(),
        ),
        Shading::Noise { .. } => (
            "colour: GPU solid noise vs the f64 noise at the reference's position (noise bound x Lambert factor; wireframe pixels exact)",
            format!(
                "{}; the GPU's position within INTERP_ULPS of the reference's; the ramp's f32 steps; Lambert factor within 6u",
                crate::pair::noise::BOUND_WHY
            ),
        ),
    };
    if colors {
        let why = format!(
            "{why}; times the vertex colour within reference::vertex_color::color_bound \
             (INTERP_ULPS u of its corners' magnitude and spread), 2u + u^2 for the two products"
        );
        return (what, why);
    }
    (what, why)
}

/// What the driver frame differs in from the compute frame.
#[derive(Debug, Clone, Copy, Default)]
pub struct DriverDiff {
    /// Pixels covered by one backend only.
    pub coverage: usize,
    /// Pixels whose ids differ.
    pub ids: usize,
    /// Of those, pixels where another record lies within the two depth bounds of the visible one
    /// (either backend may then see either).
    pub ambiguous: usize,
    /// Of the coverage differences, pixels at the far plane: the compute depth within the
    /// driver's depth bound of 1.0, which the driver's `LESS` test against its 1.0 clear may
    /// pass or fail.
    pub far: usize,
    /// Largest `|uv_driver - uv_compute|` where both show the same triangle.
    pub uv_max: f64,
    /// Largest colour difference where both show the same triangle.
    pub color_max: f64,
}

/// The driver's frame `d` against the compute (or CPU: `other` names it) frame `g` on the same
/// records: coverage
/// (`id != 0`) bit for bit (both snap the same vertices to the same 1/256 grid and apply the
/// top-left rule) except at the far plane (a covering record's compute depth within its
/// [`driver_depth_bound`] of 1.0: depth 1.0 is not drawn on either side, and the driver's own
/// depth may fall on either side of it); ids bit for bit except where the depth test is
/// ambiguous (a second record's compute depth within both records' [`driver_depth_bound`]s of
/// the visible one: the driver may pick it) or at the far plane; depth within the visible
/// record's bound; colour within the reference sampler's
/// bounds at the driver's own uv; uv within [`driver_uv_error`] of the reference's f64 uv
/// where both show the same triangle. uv and colour against the compute
/// frame are reported besides. The depth, uv and Lambert bounds are `policy`'s.
#[allow(clippy::too_many_arguments)]
pub fn check_driver(
    r: &mut CaseResult,
    policy: &DriverPolicy,
    tris: &[RasterTri],
    params: &RasterParams,
    tex: &Texture2D,
    d: &RasterOutput,
    g: &RasterOutput,
    other: &str,
) -> Result<DriverDiff> {
    let (w, h) = (params.width, params.height);
    let n = w as usize * h as usize;
    anyhow::ensure!(
        d.ids.len() == n && g.ids.len() == n && g.vis.len() == n,
        "driver and compute frames must both be {w}x{h}"
    );
    let leeway = DriverLeeway::new(policy, tris, params, d, g);
    check_driver_visibility(r, tris, params, d, g, &leeway, other)?;
    let background: Vec<bool> = d.ids.iter().map(|&i| i == 0).collect();
    check_colour(
        r,
        "colour: driver vs the reference sampler at the driver's uv (sampler bounds x Lambert factor)",
        tris,
        params,
        Shading::Texture(Some(tex)),
        d,
        &background,
        None,
        None,
        policy.lambert_k(),
        |_| [f64::NAN; 4],
    )?;
    check_driver_uv(r, policy, tris, params, d, g)?;
    let diff = DriverDiff::measure(d, g, &leeway);
    r.note(format!(
        "driver vs {other}: {} pixels differ in coverage ({} at the far plane), {} in id ({} of \
         them depth-ambiguous); where both show the same triangle, max |uv| difference {:.3e}, \
         max colour difference {:.3e} (the driver's interpolation, reported)",
        diff.coverage, diff.far, diff.ids, diff.ambiguous, diff.uv_max, diff.color_max
    ));
    Ok(diff)
}

/// What the driver may show differently from the compute frame, per pixel: another id where
/// the depth test is ambiguous or at the far plane (`allowed`), nothing at the far plane
/// (`far`), and the depth bound there (`eps`: the visible record's, grown by each record the
/// driver may show instead).
struct DriverLeeway {
    allowed: Vec<bool>,
    ambiguous: Vec<bool>,
    far: Vec<bool>,
    eps: Vec<f64>,
}

impl DriverLeeway {
    /// The leeway of the driver frame `d` against `g` on `tris` under `policy`.
    fn new(
        policy: &DriverPolicy,
        tris: &[RasterTri],
        params: &RasterParams,
        d: &RasterOutput,
        g: &RasterOutput,
    ) -> Self {
        let (w, h) = (params.width, params.height);
        let n = w as usize * h as usize;
        // The records within the depth bounds of each pixel's visible one: the ids the driver
        // may show there.
        let visible =
            |i: usize| (g.vis[i] != cpu::EMPTY).then(|| (g.vis[i] & 0xffff_ffff) as usize);
        let mut allowed: Vec<bool> = (0..n).map(|i| d.ids[i] == g.ids[i]).collect();
        let mut ambiguous = vec![false; n];
        // Pixels where the driver may draw or not: at the far plane.
        let mut far = vec![false; n];
        let mut eps: Vec<f64> = (0..n)
            .map(|i| visible(i).map_or(0.0, |v| driver_depth_bound(&tris[v], policy.depth_k())))
            .collect();
        for i in 0..n {
            // The visible record's depth within its bound of 1.0: the driver may draw nothing.
            let best = f32::from_bits((g.vis[i] >> 32) as u32) as f64;
            if visible(i).is_some() && best + eps[i] >= 1.0 {
                far[i] = true;
                allowed[i] |= d.ids[i] == 0;
            }
        }
        for (rec, t) in tris.iter().enumerate() {
            let bound = driver_depth_bound(t, policy.depth_k());
            let [x0, y0, x1, y1] = t.bbox;
            for py in y0.max(0)..=y1.min(h as i32 - 1) {
                for px in x0.max(0)..=x1.min(w as i32 - 1) {
                    let i = (py as u32 * w + px as u32) as usize;
                    let Some(v) = visible(i) else {
                        // Nothing drawn here: a covering record lies at the far plane (depth
                        // 1.0), below which the driver's depth may fall.
                        if t.covers(px, py) && t.depth(px, py) as f64 + bound >= 1.0 {
                            far[i] = true;
                            if d.ids[i] == t.id + 1 {
                                allowed[i] = true;
                                eps[i] = eps[i].max(bound);
                            }
                        }
                        continue;
                    };
                    if v == rec || !t.covers(px, py) {
                        continue;
                    }
                    let best = f32::from_bits((g.vis[i] >> 32) as u32) as f64;
                    if (t.depth(px, py) as f64) <= best + bound + eps[i] {
                        ambiguous[i] = true;
                        if d.ids[i] == t.id + 1 {
                            allowed[i] = true;
                            eps[i] += bound;
                        }
                    }
                }
            }
        }
        Self {
            allowed,
            ambiguous,
            far,
            eps,
        }
    }
}

/// The driver's coverage, ids and depth against `g`'s, within `leeway`.
fn check_driver_visibility(
    r: &mut CaseResult,
    tris: &[RasterTri],
    params: &RasterParams,
    d: &RasterOutput,
    g: &RasterOutput,
    leeway: &DriverLeeway,
    other: &str,
) -> Result<()> {
    let (w, h) = (params.width, params.height);
    let n = w as usize * h as usize;
    let cov = |v: Vec<bool>| Field::new(w, h, 1, v.iter().map(|&x| x as u8 as f64).collect());
    let drawn = |i: usize| d.ids[i] != 0;
    r.check(
        &format!("coverage id != 0: driver graphics pipeline vs {other} (same snapped vertices, both top-left rules: bit for bit; at the far plane, within the depth bound of 1.0, either)"),
        cov((0..n).map(drawn).collect()),
        cov((0..n)
            .map(|i| if leeway.far[i] { drawn(i) } else { g.ids[i] != 0 })
            .collect()),
        &Tolerance::Exact,
    )?;
    let expected: Vec<f64> = (0..n)
        .map(|i| {
            if leeway.allowed[i] {
                d.ids[i] as f64
            } else {
                g.ids[i] as f64
            }
        })
        .collect();
    let top = tris.last().map_or(1.0, |t| t.id as f64 + 1.0);
    r.check(
        &format!("ids k+1: driver vs {other} (bit for bit; where another record's depth lies within both depth bounds, either id)"),
        Field::new(w, h, 1, d.ids.iter().map(|&x| x as f64).collect()).with_range(0.0, top),
        Field::new(w, h, 1, expected).with_range(0.0, top),
        &Tolerance::Exact,
    )?;
    let (lo, hi): (Vec<f64>, Vec<f64>) = g
        .depth
        .iter()
        .zip(&leeway.eps)
        .map(|(&z, e)| (z as f64 - e, z as f64 + e))
        .unzip();
    let df = |v: Vec<f64>| Field::new(w, h, 1, v);
    r.check(
        &format!("depth: driver D32 attachment vs the {other} plane (DRIVER_DEPTH_ULPS u times the plane's magnitude over the record)"),
        df(d.depth.iter().map(|&x| x as f64).collect()),
        df(g.depth.iter().map(|&x| x as f64).collect()),
        &Tolerance::Bounds {
            lo: df(lo),
            hi: df(hi),
            why: "f32 plane evaluations on both sides, the driver's setup from vertex depths".into(),
        },
    )
}

impl DriverDiff {
    /// What `d` differs in from `g`, the far plane and the ambiguous pixels from `leeway`.
    fn measure(d: &RasterOutput, g: &RasterOutput, leeway: &DriverLeeway) -> Self {
        let n = d.ids.len();
        let mut diff = DriverDiff {
            coverage: (0..n)
                .filter(|&i| (d.ids[i] != 0) != (g.ids[i] != 0))
                .count(),
            far: (0..n)
                .filter(|&i| leeway.far[i] && (d.ids[i] != 0) != (g.ids[i] != 0))
                .count(),
            ids: (0..n).filter(|&i| d.ids[i] != g.ids[i]).count(),
            ambiguous: (0..n)
                .filter(|&i| d.ids[i] != g.ids[i] && leeway.ambiguous[i])
                .count(),
            ..Default::default()
        };
        for i in 0..n {
            if d.ids[i] == 0 || d.ids[i] != g.ids[i] {
                continue;
            }
            for k in 0..2 {
                diff.uv_max = diff.uv_max.max((d.uv[i][k] - g.uv[i][k]).abs() as f64);
            }
            for k in 0..4 {
                diff.color_max = diff
                    .color_max
                    .max((d.color[i][k] - g.color[i][k]).abs() as f64);
            }
        }
        diff
    }
}

/// The driver's uv against the reference's f64 uv (perspective-correct or affine, as the
/// params ask) where the driver shows the same triangle as `g` (the visible record of `g`'s
/// keys), within [`driver_uv_error`] through the mapping, scaled as [`cpu::uv_bounds`] scales
/// (the scale's rounding and [`cpu::flush_error`]); `u` of the periodic mappings compared on
/// the circle. Other pixels are not judged (NaN on both).
fn check_driver_uv(
    r: &mut CaseResult,
    policy: &DriverPolicy,
    tris: &[RasterTri],
    params: &RasterParams,
    d: &RasterOutput,
    g: &RasterOutput,
) -> Result<()> {
    let (w, h) = (params.width, params.height);
    let n = w as usize * h as usize;
    anyhow::ensure!(d.uv.len() == n, "the driver frame has no uv");
    let mapping = cpu::mapping_of(params);
    let mode = cpu::interpolation_of(params);
    let scale = params.light_dir[3] as f64;
    let periodic = matches!(mapping, Mapping::Sphere | Mapping::Cylinder);
    let (mut got, mut centre, mut lo, mut hi) = (
        Vec::with_capacity(2 * n),
        Vec::with_capacity(2 * n),
        Vec::with_capacity(2 * n),
        Vec::with_capacity(2 * n),
    );
    for i in 0..n {
        if d.ids[i] == 0 || d.ids[i] != g.ids[i] || g.vis[i] == cpu::EMPTY {
            for v in [&mut got, &mut centre, &mut lo, &mut hi] {
                v.extend([f64::NAN; 2]);
            }
            continue;
        }
        let t = &tris[(g.vis[i] & 0xffff_ffff) as usize];
        let (px, py) = ((i % w as usize) as i32, (i / w as usize) as i32);
        let (err, pos) = driver_uv_error(policy.uv_k(), t, px, py, mode, mapping);
        let wts = cpu::weights(t, px, py, mode);
        let uv: [f64; 2] =
            std::array::from_fn(|c| (0..3).map(|j| wts[j] * t.uv[j][c] as f64).sum());
        let m = cpu::map_uv(mapping, uv, pos);
        for c in 0..2 {
            let dv = d.uv[i][c] as f64;
            let mut v = m[c] * scale;
            if c == 0 && periodic {
                if dv - v > 0.5 * scale.abs() {
                    v += scale;
                } else if v - dv > 0.5 * scale.abs() {
                    v -= scale;
                }
            }
            let e = err[c] * scale.abs() + 2.0 * U * v.abs() + cpu::flush_error(t, mode, scale, v);
            got.push(dv);
            centre.push(v);
            lo.push(v - e);
            hi.push(v + e);
        }
    }
    let fld = uv_field(w, h, &centre);
    r.check(
        "uv: driver vs the reference's f64 uv where both show the same triangle (DRIVER_UV_ULPS u of each attribute plane's magnitude, through the mapping)",
        fld(got),
        fld(centre),
        &Tolerance::Bounds {
            lo: fld(lo),
            hi: fld(hi),
            why: "the f32 arithmetic of the driver's planes P = sum b f q, Q = sum b q and P/Q (not a Vulkan guarantee)".into(),
        },
    )?;
    Ok(())
}

/// The sub-pixel bits the driver-oracle records are snapped to on `gpu`: its
/// `subPixelPrecisionBits`, capped at texmap's [`SUBPIXEL_BITS`] (lavapipe's 8: unchanged
/// there). A driver snapping to a coarser grid than the records' would move their vertices and
/// so its coverage; on its own grid it moves none.
pub fn oracle_sub_pixel_bits(gpu: &Gpu) -> u32 {
    gpu.info().sub_pixel_precision_bits.min(SUBPIXEL_BITS)
}

/// [`run_scene`] plus the driver's graphics pipeline on the same records, held to the compute
/// frame by [`check_driver`]: all three backends in one case.
pub fn run_scene_driver(
    gpu: &Gpu,
    mesh: &Mesh,
    scene: &Scene,
    params: &RasterParams,
    tex: &Texture2D,
) -> Result<(CaseResult, DriverDiff)> {
    // On a device with fewer sub-pixel bits than texmap's 8, all three backends take the
    // records snapped to the device's grid, which its rasterizer then keeps as given.
    let bits = oracle_sub_pixel_bits(gpu);
    let tris = setup_with_bits(mesh, scene, bits)?;
    let gtex = op::upload_texture(gpu, tex)?;
    let g = op::render(gpu, &tris, params, &gtex)?;
    let d = crate::gpu::ops::raster_driver::render(gpu, &tris, params, &gtex)?;
    let vis = cpu::visibility(&tris, params.width, params.height);
    let c = cpu::resolve(&tris, &vis, params, Some(tex))?;
    let mut r = CaseResult::new();
    check_frame(&mut r, &tris, params, tex, &g, &c, &vis)?;
    let policy = DriverPolicy::for_driver(gpu.info().driver_id);
    let diff = check_driver(&mut r, &policy, &tris, params, tex, &d, &g, "compute")?;
    if bits < SUBPIXEL_BITS {
        r.note(format!(
            "vertices snapped to 1/{} pixel, the device's subPixelPrecisionBits ({bits}), for \
             every backend",
            1u32 << bits
        ));
    }
    r.note(format!(
        "{} records; compute {:.2} ms, driver {:.2} ms",
        tris.len(),
        g.raster_ms + g.resolve_ms,
        d.raster_ms
    ));
    Ok((r, diff))
}

/// Runs both backends on `mesh` in `scene` and compares everything: the comparisons, the
/// records, the reference frame and the GPU milliseconds of both passes.
pub fn run_scene(
    gpu: &Gpu,
    mesh: &Mesh,
    scene: &Scene,
    params: &RasterParams,
    tex: &Texture2D,
) -> Result<(CaseResult, Vec<RasterTri>, Frame, f64)> {
    run_scene_with(gpu, mesh, scene, params, Shading::Texture(Some(tex)))
}

/// [`run_scene`] with any [`Shading`] (a noise texture with the solid mapping).
pub fn run_scene_with(
    gpu: &Gpu,
    mesh: &Mesh,
    scene: &Scene,
    params: &RasterParams,
    shading: Shading,
) -> Result<(CaseResult, Vec<RasterTri>, Frame, f64)> {
    let tris = setup(mesh, scene)?;
    let gtex = upload_shading(gpu, shading)?;
    let g = op::render(gpu, &tris, params, &gtex)?;
    let vis = cpu::visibility(&tris, params.width, params.height);
    let c = cpu::resolve_with(&tris, &vis, params, shading)?;
    let mut r = CaseResult::new();
    check_frame_with(&mut r, &tris, params, shading, &g, &c, &vis)?;
    r.note(format!(
        "{} records; GPU raster {:.2} ms, resolve {:.2} ms; {} pixels covered only at depth 1 \
         (the far plane: not drawn)",
        tris.len(),
        g.raster_ms,
        g.resolve_ms,
        far_plane_pixels(&tris, &vis, params.width, params.height)
    ));
    Ok((r, tris, c, g.raster_ms + g.resolve_ms))
}

/// Pixels whose centre some record covers while `vis` shows none: each covering record is at
/// depth 1.0 there, which the depth test does not draw ([`RasterTri::drawn_depth`]).
pub fn far_plane_pixels(tris: &[RasterTri], vis: &[u64], width: u32, height: u32) -> usize {
    let mut covered = vec![false; vis.len()];
    for t in tris {
        let [x0, y0, x1, y1] = t.bbox;
        for py in y0.max(0)..=y1.min(height as i32 - 1) {
            for px in x0.max(0)..=x1.min(width as i32 - 1) {
                if t.covers(px, py) {
                    covered[py as usize * width as usize + px as usize] = true;
                }
            }
        }
    }
    (0..vis.len())
        .filter(|&i| covered[i] && vis[i] == cpu::EMPTY)
        .count()
}

/// Uploads what `shading` needs on the GPU (a white texel for no texture).
pub fn upload_shading(gpu: &Gpu, shading: Shading) -> Result<op::RasterTexture> {
    Ok(match shading {
        Shading::Texture(t) => op::upload_texture(gpu, t.unwrap_or(&white()))?,
        Shading::Noise { solid, tables } => op::upload_solid_noise(gpu, solid, tables)?,
        Shading::Volume(v) => op::upload_solid_volume(gpu, v)?,
        Shading::Lod { chain, lod } => op::upload_texture_lod(gpu, chain, lod)?,
    })
}

/// The receding checkerboard plane of the LOD figure: the plane 16 units wide, 8 checker
/// tiles per side (uv scale 8), seen from 0.35 above it looking 16 degrees down, the horizon
/// near the top of the frame, so that one pixel
/// spans from a fraction of a texel near the camera to whole tiles far away.
pub fn receding_plane(w: u32, h: u32) -> (Mesh, Scene, RasterParams) {
    let mut mesh = Mesh::plane();
    for v in &mut mesh.positions {
        v[0] *= 8.0;
        v[1] *= 8.0;
    }
    let mut scene = Scene::new(w, h);
    scene.eye = [0.0, -7.5, 0.35];
    scene.target = [0.0, 0.0, -2.2];
    scene.projection = Projection::Perspective(50.0);
    let mut p = params_for(&scene, Mapping::Uv, Interpolation::Perspective);
    p.light_dir[3] = 8.0;
    (mesh, scene, p)
}

/// The LOD description of a render across the full chain of a `size` texture with `mipmap`
/// and anisotropy `aniso`, the LOD from the analytic gradients.
pub fn render_lod(size: [u32; 2], mipmap: crate::params::lod::Mipmap, aniso: u32) -> LodParams {
    let levels = crate::params::mip::full_levels([size[0], size[1], 1]);
    let mut lod =
        LodParams::new(mipmap, levels, crate::params::lod::SOURCE_GRADIENTS).with_anisotropy(aniso);
    lod.max_lod = (levels - 1) as f32;
    lod
}
