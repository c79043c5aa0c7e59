//! The rasterizer written as an application would write it, the benchmark's fair anchor
//! (`shaders/raster_app.vert` + `.frag`): the mesh's unique vertices in one interleaved vertex
//! buffer (position, uv), an indexed draw, one clip matrix in push constants
//! ([`Scene::clip_matrix`]), uv the only varying, the driver's `VkSampler`, one RGBA8 colour
//! attachment and `D32_SFLOAT` depth, and the scene's culling in the pipeline. The driver does
//! its own transform, clipping and snapping: its frame matches the compute frame up to the
//! pixels whose centres lie within the two snappings' difference of an edge ([`coverage_bound`]).

use ash::vk;

use super::raster::RasterTexture;
use super::{OpError, OpResult};
use crate::gpu::graphics::{Draw, GraphicsDesc, GraphicsPipeline, RenderTarget, VertexLayout};
use crate::gpu::{Binding, Buffer, Gpu, Sampler};
use crate::mesh::Mesh;
use crate::params::raster::{Cull, RasterTri, Scene};
use crate::params::sampler::SamplerParams;
use crate::texture::Format;

/// The interleaved vertex: position then uv, 20 bytes.
const VERTEX_FLOATS: usize = 5;

/// The pipeline, its attachments and the mesh's buffers, reusable across frames.
pub struct AppPipeline {
    pipeline: GraphicsPipeline,
    target: RenderTarget,
    sampler: Sampler,
    index_count: u32,
    clip: [f32; 16],
    background: [f32; 4],
    vertices: Option<(Buffer, Buffer)>,
}

/// Builds the pipeline for `scene` (its culling included) and the attachments, checking what
/// the driver path does not do: a screen projection (no camera), supersampling, sRGB (the
/// unorm view is sampled), sampler modes a `VkSampler` lacks, frames over the framebuffer
/// limit. The mesh's buffers come with [`AppPipeline::upload`].
pub fn prepare(
    gpu: &Gpu,
    scene: &Scene,
    sampler: &SamplerParams,
    tex: &RasterTexture,
    background: [f32; 4],
) -> OpResult<AppPipeline> {
    let unsupported = |mode: &str| OpError::DriverUnsupported {
        device: gpu.info().name.clone(),
        mode: format!("{mode} in the application-style pipeline"),
    };
    if scene.supersample != 1 {
        return Err(unsupported("supersampling"));
    }
    if tex.format == Format::Rgba8Srgb {
        return Err(unsupported("sRGB decoding"));
    }
    if tex.lod().is_some() {
        return Err(unsupported("sampling across mip levels"));
    }
    if let Some(e) = super::sample2d::driver_unsupported(sampler, gpu.info()) {
        return Err(e);
    }
    let m = scene
        .clip_matrix()
        .map_err(|e| OpError::invalid("raster app", format!("render: {e}")))?;
    // Column-major for GLSL's mat4.
    let mut clip = [0f32; 16];
    for (c, col) in clip.chunks_mut(4).enumerate() {
        for (r, v) in col.iter_mut().enumerate() {
            *v = m[r][c] as f32;
        }
    }
    let info = super::sample2d::vk_sampler_info(sampler, 2)?;
    let sampler = gpu.create_sampler(&info, "raster app sampler")?;
    let cull = match scene.cull {
        Cull::None => vk::CullModeFlags::NONE,
        Cull::Back => vk::CullModeFlags::BACK,
        Cull::Front => vk::CullModeFlags::FRONT,
    };
    let pipeline = gpu.graphics(&GraphicsDesc {
        name: "raster app".into(),
        vertex: "raster_app.vert".into(),
        fragment: "raster_app.frag".into(),
        defines: Vec::new(),
        color_formats: vec![vk::Format::R8G8B8A8_UNORM],
        depth: true,
        // The setup's front faces have a negative edge-function area in y-down pixels, which
        // is Vulkan's positive area, counter-clockwise (the pipeline's front face).
        cull,
        vertex_layout: Some(VertexLayout {
            stride: (VERTEX_FLOATS * 4) as u32,
            attributes: vec![
                (0, vk::Format::R32G32B32_SFLOAT, 0),
                (1, vk::Format::R32G32_SFLOAT, 12),
            ],
        }),
    })?;
    let target = gpu.render_target(&pipeline, [scene.width, scene.height])?;
    Ok(AppPipeline {
        pipeline,
        target,
        sampler,
        index_count: 0,
        clip,
        background,
        vertices: None,
    })
}

impl AppPipeline {
    /// Uploads `mesh`'s vertices (interleaved position and uv) and indices, replacing any
    /// earlier mesh: what an application does once per mesh. Checked first: every index
    /// within the vertices (the device reads them unchecked) and the count within a draw.
    pub fn upload(&mut self, gpu: &Gpu, mesh: &Mesh) -> OpResult<()> {
        mesh.validate()
            .map_err(|e| OpError::invalid("raster app", e.to_string()))?;
        let count = mesh.indices.len() as u64 * 3;
        ensure_op!(
            "raster app",
            count <= u32::MAX as u64,
            "render: {} triangles are over one draw's u32 index count",
            mesh.indices.len()
        );
        if count == 0 {
            self.vertices = None;
            self.index_count = 0;
            return Ok(());
        }
        let mut v = Vec::with_capacity(mesh.positions.len() * VERTEX_FLOATS);
        for (p, uv) in mesh.positions.iter().zip(&mesh.uvs) {
            v.extend_from_slice(&[p[0], p[1], p[2], uv[0], uv[1]]);
        }
        let vb = gpu.upload_buffer(
            "raster app vertices",
            vk::BufferUsageFlags::VERTEX_BUFFER,
            &v,
        )?;
        let ib = gpu.upload_buffer(
            "raster app indices",
            vk::BufferUsageFlags::INDEX_BUFFER,
            &mesh.indices,
        )?;
        self.vertices = Some((vb, ib));
        self.index_count = count as u32;
        Ok(())
    }

    /// Clears the attachments and draws the uploaded mesh once: GPU ms (host wall time from
    /// recording to the fence without timestamps).
    pub fn run(&self, gpu: &Gpu, tex: &RasterTexture) -> OpResult<f64> {
        let (w, h) = (self.target.extent()[0], self.target.extent()[1]);
        let bindings = [
            Binding::SampledImage(0, &tex.image),
            Binding::Sampler(1, &self.sampler),
        ];
        let stats = gpu.draw(
            &self.pipeline,
            &self.target,
            &Draw {
                bindings: &bindings,
                push: bytemuck::bytes_of(&self.clip),
                viewport: [0.0, 0.0, w as f32, h as f32],
                vertex_count: self.index_count,
                vertices: self.vertices.as_ref().map(|(v, _)| v),
                indices: self.vertices.as_ref().map(|(_, i)| i),
                clear: &[vk::ClearColorValue {
                    float32: self.background,
                }],
            },
        )?;
        Ok(stats
            .gpu_ns
            .map_or(stats.wall.as_secs_f64() * 1e3, |n| n * 1e-6))
    }

    /// The RGBA8 frame, row 0 first.
    pub fn read(&self, gpu: &Gpu) -> OpResult<Vec<[u8; 4]>> {
        Ok(bytemuck::pod_collect_to_vec(
            &gpu.read_image(&self.target.colors[0], 0)?,
        ))
    }

    /// The depth attachment (1 where nothing was drawn), row 0 first.
    pub fn read_depth(&self, gpu: &Gpu) -> OpResult<Vec<f32>> {
        let depth = self
            .target
            .depth
            .as_ref()
            .ok_or_else(|| OpError::invalid("raster app", "no depth attachment"))?;
        Ok(bytemuck::pod_collect_to_vec(&gpu.read_image(depth, 0)?))
    }
}

/// How many pixels' coverage the snapping alone is expected to change between this pipeline
/// and the compute frame of the same mesh and scene, and the most a sound setup may show: a
/// check that the anchor draws the same picture, not a conformance bound. A pixel centre changes
/// sides of an edge only where it lies within the two vertex positions' difference `e` of it:
/// the setup snaps f64 positions to 1/256 pixel (off by at most 1/512 per axis), the driver
/// transforms in f32 (under 1/1024 pixel on frames up to 8192 wide) and snaps to its
/// `subPixelPrecisionBits` (half its step). Pixel centres fall anywhere relative to a mesh's
/// edges, so the expected count is the bands' area, `2e` times the edges' total length in
/// pixels; a count of many independent rare events spreads by about its square root, so four
/// times that plus 16 is far outside a sound setup's range, while a wrong y flip, winding or
/// cull changes a large share of the covered pixels. The lengths are those of `tris`' edges;
/// `sub_pixel_bits` is the device's. Returns `(expected, limit)`.
pub fn coverage_differences(tris: &[RasterTri], sub_pixel_bits: u32) -> (f64, u64) {
    let e = 1.0 / 512.0 + 1.0 / 1024.0 + 0.5 / (1u64 << sub_pixel_bits.min(16)) as f64;
    let one = crate::params::raster::ONE as f64;
    let expected: f64 = tris
        .iter()
        .flat_map(|t| {
            (0..3).map(move |k| {
                let (p, q) = (t.v[k], t.v[(k + 1) % 3]);
                ((q[0] - p[0]) as f64).hypot((q[1] - p[1]) as f64) / one
            })
        })
        .map(|len| 2.0 * e * len)
        .sum();
    (expected, (4.0 * expected).ceil() as u64 + 16)
}

/// The pixels where the anchor's frame departs from the compute frame's: covered on one side
/// only (the compute frame's `ids` non-zero, the anchor's `depth` below its clear value 1), or
/// covered on both with depths more than 1e-4 apart. A wrong cull or winding shows the far
/// side: a unit sphere's front and back lie about 1e-2 apart in depth at the default camera,
/// while the two interpolations of one triangle's depth differ by about 1e-6.
pub fn differences(ids: &[u32], compute_depth: &[f32], depth: &[f32]) -> usize {
    ids.iter()
        .zip(compute_depth)
        .zip(depth)
        .filter(|((&id, &gz), &z)| (id != 0) != (z < 1.0) || (id != 0 && (gz - z).abs() > 1e-4))
        .count()
}

/// The two stages, which no define specialises.
pub(super) fn variants() -> Vec<(&'static str, Vec<(String, String)>)> {
    vec![
        ("raster_app.vert", Vec::new()),
        ("raster_app.frag", Vec::new()),
    ]
}
