//! The rasterizer's driver oracle: the same setup records as [`super::raster`] drawn by the
//! driver's graphics pipeline (`shaders/raster_driver.vert` + `shaders/raster_driver.frag`,
//! [`crate::gpu::graphics`]): its own snapping, top-left rule, depth interpolation and test
//! (`LESS` into a `D32_SFLOAT` attachment, so the first record drawn wins a tie, as the compute
//! path's `atomicMin` of depth | record does) and perspective interpolation, shading through
//! the project's GLSL sampler like the resolve pass. Renders into colour, id (`R32_UINT`), uv
//! and normal attachments and reads them back as a [`RasterOutput`]. [`Sampling::VkSampler`]
//! is the benchmark's lean variant: the driver's `VkSampler` and one RGBA8 colour attachment.

use ash::vk;

use super::raster::{RasterOutput, RasterTexture};
use super::{OpError, OpResult};
use crate::gpu::graphics::{Draw, GraphicsDesc, GraphicsPipeline, RenderTarget};
use crate::gpu::{Binding, Buffer, Gpu, Image, Sampler};
use crate::params::raster::{RasterParams, RasterTri};
use crate::texture::Format;

/// How the fragment stage samples the texture.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sampling {
    /// The project's GLSL sampler, as the resolve pass (the oracle): colour, id, uv and normal
    /// attachments, so every output compares with the compute frame.
    Glsl,
    /// The driver's `VkSampler` into one `R8G8B8A8_UNORM` colour attachment (the lean pipeline
    /// an application would draw with: the benchmark's anchor). Only the modes a `VkSampler`
    /// has, upper-left origin, non-sRGB formats; ids, uv and normals are not written.
    VkSampler,
}

/// The colour, id, uv and normal attachments, in the fragment shader's `location` order.
const ATTACHMENTS: [vk::Format; 4] = [
    vk::Format::R32G32B32A32_SFLOAT,
    vk::Format::R32_UINT,
    vk::Format::R32G32_SFLOAT,
    vk::Format::R32G32B32A32_SFLOAT,
];

/// The viewport's half side `S`: the smallest power of two at least the frame's larger side
/// and every record vertex's magnitude in pixels, so the viewport `[-S, S]` per axis (the clip
/// volume) holds every vertex and the driver clips nothing. A vertex outside it is clipped by
/// the driver, and the clipped polygon's new vertices, re-snapped to its 1/256 grid, move the
/// edge along the old one by a fraction of a grid step: coverage then departs from the
/// records' (the default `cylinder` at 64x64 lost 2 pixels so). The vertex shader divides
/// fixed-point positions by `256 S` (exact: a power of two) and the viewport multiplies by `S`
/// again, so the driver sees the snapped positions unrounded (`2/W` for a `W` not a power of
/// two would round). Where that `S` is over `max_half` (the device's viewport limits), `S` is
/// `max_half` or the frame's own power of two, whichever is larger, and the records past it
/// are clipped by the driver as before. `S` is at least 2: with the viewport `[-1, 1]` of a
/// 1x1 frame lavapipe draws nothing (the sphere at 1x1: the same records draw the compute
/// frame's id at `S` = 2, 4 and 8, and nothing at 1); any power of two keeps the positions
/// exact.
pub fn view_scale(width: u32, height: u32, tris: &[RasterTri], max_half: u32) -> u32 {
    let frame = width.max(height).max(2).next_power_of_two();
    let one = crate::params::raster::ONE as u32;
    let extent = tris
        .iter()
        .flat_map(|t| t.v.iter().flatten())
        .map(|c| c.unsigned_abs().div_ceil(one))
        .max()
        .unwrap_or(0);
    let all = extent.max(frame).next_power_of_two();
    if all <= max_half {
        all
    } else {
        frame.max(max_half)
    }
}

/// The largest power of two `S` whose viewport `[-S, S]` lies within the device's
/// `maxViewportDimensions` (`2S`) and `viewportBoundsRange`.
fn max_half(info: &crate::gpu::DeviceInfo) -> u32 {
    let maxv = info.max_viewport_dimensions;
    let [lo, hi] = info.viewport_bounds_range;
    let mut s = 1u32 << 30;
    while s > 1 && (2 * s as u64 > maxv[0].min(maxv[1]) as u64 || -(s as f32) < lo || s as f32 > hi)
    {
        s >>= 1;
    }
    s
}

/// Refuses what the driver path does not do: the Bresenham wireframe (the driver's lines
/// follow its own line rules, not the seed's midpoint walk).
pub fn check_supported(gpu: &Gpu, params: &RasterParams) -> OpResult<()> {
    if params.wire != 0 {
        return Err(OpError::DriverUnsupported {
            device: gpu.info().name.clone(),
            mode: "Bresenham wireframe (--wireframe) in the graphics-pipeline oracle".into(),
        });
    }
    if params.mapping == crate::params::raster::Mapping::Solid as u32 {
        return Err(OpError::DriverUnsupported {
            device: gpu.info().name.clone(),
            mode: "solid texturing (--mapping solid) in the graphics-pipeline oracle".into(),
        });
    }
    Ok(())
}

/// The oracle samples the base level only: a texture sampled across levels (`--mipmap`,
/// `--anisotropy`) is refused by name. Its fragment stage has implicit derivatives, but
/// those are the driver's finite differences over a 2x2 quad, not the compute path's
/// analytic gradients, so the two would differ in the LOD by design, not by a fault.
pub fn lod_unsupported(gpu: &Gpu, lod: &crate::params::lod::LodParams) -> OpError {
    OpError::DriverUnsupported {
        device: gpu.info().name.clone(),
        mode: format!(
            "sampling across mip levels ({}) in the graphics-pipeline oracle",
            lod.label()
        ),
    }
}

/// A frame's pipeline, attachments and records, reusable across runs (the benchmark).
pub struct Prepared {
    params: RasterParams,
    pipeline: GraphicsPipeline,
    target: RenderTarget,
    tris: Buffer,
    scale: u32,
    sampler: Option<Sampler>,
}

/// [`prepare_with`] the oracle's [`Sampling::Glsl`].
pub fn prepare(
    gpu: &Gpu,
    tris: &[RasterTri],
    params: &RasterParams,
    tex: &RasterTexture,
) -> OpResult<Prepared> {
    prepare_with(gpu, tris, params, tex, Sampling::Glsl)
}

/// Checks the mode and the sizes (the exact viewport `2S` against `maxViewportDimensions` and
/// `viewportBoundsRange`), builds the pipeline and the attachments and uploads the records.
pub fn prepare_with(
    gpu: &Gpu,
    tris: &[RasterTri],
    params: &RasterParams,
    tex: &RasterTexture,
    sampling: Sampling,
) -> OpResult<Prepared> {
    check_supported(gpu, params)?;
    if let Some(lod) = tex.lod() {
        return Err(lod_unsupported(gpu, lod));
    }
    let sampler = match sampling {
        Sampling::Glsl => None,
        Sampling::VkSampler => {
            if let Some(e) = super::sample2d::driver_unsupported(&params.sampler, gpu.info()) {
                return Err(e);
            }
            if tex.format == Format::Rgba8Srgb {
                return Err(OpError::DriverUnsupported {
                    device: gpu.info().name.clone(),
                    mode: "sRGB decoding in the lean pipeline (it samples the unorm view)".into(),
                });
            }
            let info = super::sample2d::vk_sampler_info(&params.sampler, 2)?;
            Some(gpu.create_sampler(&info, "raster driver sampler")?)
        }
    };
    let info = gpu.info();
    let (w, h) = (params.width, params.height);
    ensure_op!(
        "raster driver",
        w > 0 && h > 0,
        "render: the frame has no pixels"
    );
    let scale = view_scale(w, h, tris, max_half(info));
    let maxv = info.max_viewport_dimensions;
    let [lo, hi] = info.viewport_bounds_range;
    let side = 2 * scale as u64;
    if side > maxv[0].min(maxv[1]) as u64 || -(scale as f32) < lo || scale as f32 > hi {
        return Err(OpError::too_large(
            "raster driver",
            format!(
                "render: a {w}x{h} frame needs a {side}x{side} viewport from -{scale} (the \
                 positions unrounded), over {}'s maxViewportDimensions {maxv:?} or \
                 viewportBoundsRange [{lo}, {hi}]",
                info.name
            ),
        ));
    }
    // Three vertices a record in one u32 vertex count.
    super::raster::check_records(info, "raster driver", tris, (u32::MAX / 3) as u64)?;
    let mut p = *params;
    p.tri_count = tris.len() as u32;
    p.tex_w = tex.size[0];
    p.tex_h = tex.size[1];
    p.format = tex.format as u32;
    let defines = driver_defines(&params.sampler, tex.format, sampling, scale);
    let color_formats = match sampling {
        Sampling::Glsl => ATTACHMENTS.to_vec(),
        Sampling::VkSampler => vec![vk::Format::R8G8B8A8_UNORM],
    };
    let pipeline = gpu.graphics(&GraphicsDesc {
        name: "raster driver".into(),
        vertex: "raster_driver.vert".into(),
        fragment: "raster_driver.frag".into(),
        defines,
        color_formats,
        depth: true,
        // The setup culled already and stored every record with positive area.
        cull: vk::CullModeFlags::NONE,
        vertex_layout: None,
    })?;
    let target = gpu.render_target(&pipeline, [w, h])?;
    let dummy = [<RasterTri as bytemuck::Zeroable>::zeroed()];
    let tris_buf = gpu.upload_buffer(
        "raster driver triangles",
        vk::BufferUsageFlags::STORAGE_BUFFER,
        if tris.is_empty() { &dummy[..] } else { tris },
    )?;
    Ok(Prepared {
        params: p,
        pipeline,
        target,
        tris: tris_buf,
        scale,
        sampler,
    })
}

impl Prepared {
    /// Clears the attachments and draws every record once: GPU ms (host wall time without
    /// timestamps).
    pub fn run(&self, gpu: &Gpu, tex: &RasterTexture) -> OpResult<f64> {
        let s = self.scale as f32;
        let b = self.params.background;
        let nan = [f32::NAN; 4];
        let clear = [
            vk::ClearColorValue { float32: b },
            vk::ClearColorValue { uint32: [0; 4] },
            vk::ClearColorValue { float32: nan },
            vk::ClearColorValue { float32: nan },
        ];
        let mut bindings = vec![
            Binding::Buffer(0, &self.tris),
            Binding::SampledImage(2, &tex.image),
            Binding::Buffer(3, &tex.srgb_table),
        ];
        if let Some(smp) = &self.sampler {
            bindings.push(Binding::Sampler(4, smp));
        }
        let stats = gpu.draw(
            &self.pipeline,
            &self.target,
            &Draw {
                bindings: &bindings,
                push: bytemuck::bytes_of(&self.params),
                viewport: [-s, -s, 2.0 * s, 2.0 * s],
                vertex_count: 3 * self.params.tri_count,
                vertices: None,
                indices: None,
                clear: &clear[..self.target.colors.len()],
            },
        )?;
        Ok(stats
            .gpu_ns
            .map_or(stats.wall.as_secs_f64() * 1e3, |n| n * 1e-6))
    }

    /// The lean variant's RGBA8 colour attachment, row 0 first (`None` for the oracle).
    pub fn read_unorm8(&self, gpu: &Gpu) -> OpResult<Option<Vec<[u8; 4]>>> {
        match self.sampler {
            None => Ok(None),
            Some(_) => Ok(Some(bytemuck::pod_collect_to_vec(
                &gpu.read_image(&self.target.colors[0], 0)?,
            ))),
        }
    }

    /// Reads the attachments back (`vis` stays empty: the driver keeps no visibility keys).
    pub fn read(&self, gpu: &Gpu, ms: f64) -> OpResult<RasterOutput> {
        fn read<T: bytemuck::Pod>(gpu: &Gpu, image: &Image) -> OpResult<Vec<T>> {
            Ok(bytemuck::pod_collect_to_vec(&gpu.read_image(image, 0)?))
        }
        let c = &self.target.colors;
        ensure_op!(
            "raster driver",
            self.sampler.is_none(),
            "the lean pipeline (VkSampler) writes colour alone: read_unorm8"
        );
        let depth = self
            .target
            .depth
            .as_ref()
            .ok_or_else(|| OpError::invalid("raster driver", "no depth attachment"))?;
        Ok(RasterOutput {
            color: read(gpu, &c[0])?,
            ids: read(gpu, &c[1])?,
            uv: read(gpu, &c[2])?,
            normal: read(gpu, &c[3])?,
            depth: read(gpu, depth)?,
            grad: Vec::new(),
            vis: Vec::new(),
            raster_ms: ms,
            resolve_ms: 0.0,
        })
    }
}

/// Draws `tris` with `params` and `tex` once and reads the frame back.
pub fn render(
    gpu: &Gpu,
    tris: &[RasterTri],
    params: &RasterParams,
    tex: &RasterTexture,
) -> OpResult<RasterOutput> {
    let prepared = prepare(gpu, tris, params, tex)?;
    let ms = prepared.run(gpu, tex)?;
    prepared.read(gpu, ms)
}

/// The defines of `raster_driver.vert` and `.frag`: the GLSL sampler's, the format, the
/// viewport's half side `VIEW_SCALE` ([`view_scale`]), and `VK_SAMPLER` where the driver's
/// sampler shades.
fn driver_defines(
    sampler: &crate::params::sampler::SamplerParams,
    format: Format,
    sampling: Sampling,
    scale: u32,
) -> Vec<(String, String)> {
    let mut defines = sampler.defines(2);
    defines.push(("FORMAT".into(), (format as u32).to_string()));
    defines.push(("VIEW_SCALE".into(), format!("{scale}u")));
    if sampling == Sampling::VkSampler {
        defines.push(("VK_SAMPLER".into(), "1".into()));
    }
    defines
}

/// The variants of the driver oracle's two stages the op can request, made by
/// [`driver_defines`]: each 2D format, sampled by the GLSL sampler and by a `VkSampler`.
pub(super) fn variants() -> Vec<(&'static str, Vec<(String, String)>)> {
    let sampler = crate::params::sampler::SamplerParams::default();
    let mut out = Vec::new();
    for sampling in [Sampling::Glsl, Sampling::VkSampler] {
        for format in [
            Format::Rgba8,
            Format::Rgba8Srgb,
            Format::R32f,
            Format::Rgba32f,
        ] {
            let d = driver_defines(&sampler, format, sampling, 1);
            out.push(("raster_driver.vert", d.clone()));
            out.push(("raster_driver.frag", d));
        }
    }
    out
}
