//! GPU ops for volume sampling: the GLSL sampler (`shaders/volume.comp`) and the driver oracle
//! (`shaders/volume_driver.comp`, the same samples through a 3D `VkSampler`). Points or an
//! axis-aligned grid in, one linear RGBA f32 (or packed RGBA8) result per sample out.

use std::sync::Arc;

use anyhow::{bail, ensure, Context, Result};
use ash::vk;

use super::sample2d::{read_chunk, vk_format, vk_sampler_info, Output};
use crate::gpu::{Binding, Buffer, BufferDesc, Gpu, Image, ImageDesc, ImageDim, Kernel, Sampler};
use crate::params::sampler::{Filter, SamplerParams, POSITION_LIMIT};
use crate::params::volume::{VolumeGrid, VolumeParams, MODE_GRID, MODE_POINTS};
use crate::texture::{Format, Volume};

const LOCAL_SIZE: u32 = 64;
/// Samples per invocation of the GLSL sampler (more spills registers).
pub const SAMPLES_PER_INVOCATION: u32 = 2;
/// Samples per invocation of the driver oracle.
pub const DRIVER_SAMPLES_PER_INVOCATION: u32 = 4;

/// Where the samples are taken.
#[derive(Clone, Copy, Debug)]
pub enum Coords<'a> {
    /// One sample per normalised (u, v, w).
    Points(&'a [[f32; 3]]),
    /// An axis-aligned grid.
    Grid(VolumeGrid),
}

impl Coords<'_> {
    /// Number of samples.
    pub fn count(&self) -> usize {
        match self {
            Coords::Points(p) => p.len(),
            Coords::Grid(g) => g.count(),
        }
    }
}

/// Which backend runs the samples.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Backend {
    /// The GLSL sampler, specialised to the whole sampler description.
    Glsl,
    /// The GLSL sampler with only filter, format and mode fixed (see the 2D op).
    GlslGeneric,
    /// The driver's 3D `VkSampler`.
    Driver,
}

/// A volume on the GPU: one 3D image in its own format, read by both backends.
pub struct GpuVolume {
    /// Size in voxels.
    pub size: [u32; 3],
    /// Voxel format.
    pub format: Format,
    image: Image,
}

/// Uploads `vol` as a 3D image, checking its size against the device's 3D limit.
pub fn upload(gpu: &Gpu, vol: &Volume) -> Result<GpuVolume> {
    let limit = gpu.info().max_image_dimension_3d;
    crate::texture::check_extent(
        &format!("volume {}x{}x{}", vol.size[0], vol.size[1], vol.size[2]),
        &vol.size,
        limit,
    )
    .map_err(|e| anyhow::anyhow!("{e} on {}", gpu.info().name))?;
    ensure!(
        vol.format != Format::Rgba8Srgb,
        "format rgba8-srgb is not offered for volumes"
    );
    let image = gpu.create_image(&ImageDesc {
        name: "volume texels".into(),
        dim: ImageDim::D3,
        extent: vol.size,
        format: vk_format(vol.format),
        mip_levels: 1,
        usage: vk::ImageUsageFlags::SAMPLED,
    })?;
    gpu.upload_image(&image, 0, &vol.data)?;
    Ok(GpuVolume {
        size: vol.size,
        format: vol.format,
        image,
    })
}

/// Why the driver's 3D `VkSampler` cannot run `params`, if it cannot.
pub fn driver_unsupported(params: &SamplerParams, info: &crate::gpu::DeviceInfo) -> Option<String> {
    super::sample2d::driver_unsupported_dims(params, 3, info)
}

struct Chunk {
    params: VolumeParams,
    points: Option<Buffer>,
    results: Buffer,
    groups: [u32; 3],
}

/// One prepared sampling run, dispatchable many times and read back once.
pub struct Prepared<'v> {
    kernel: Arc<Kernel>,
    vol: &'v GpuVolume,
    sampler: Option<Sampler>,
    chunks: Vec<Chunk>,
    dummy_points: Option<Buffer>,
    count: usize,
    output: Output,
}

fn out_bytes(output: Output) -> u64 {
    match output {
        Output::F32 => 16,
        Output::Unorm8 => 4,
    }
}

/// Whether the GLSL sampler's grid blocks serve `coords` on a `size` volume: 2x2x2 output
/// voxels per invocation sharing a 3x3x3 texel footprint (27 reads for 8 samples instead of
/// 64). They need 2-tap filters and neighbouring voxels within one texel per axis.
pub fn grid_blocks_fit(params: &SamplerParams, size: [u32; 3], coords: &Coords) -> bool {
    let Coords::Grid(g) = coords else {
        return false;
    };
    matches!(params.filter(), Ok(Filter::Linear | Filter::Hermite))
        && (0..3).all(|a| axis_fits(g.origin[a], g.step[a], g.size[a], size[a]))
}

/// One grid axis, `s = origin + step * (p + 0.5)` in f32 on `n` texels: whether neighbouring
/// samples' texel positions lie within one texel, checked in f64 with bounds on the f32
/// rounding (none where every value lies exactly on the grid of the step's lowest bit).
fn axis_fits(origin: f32, step: f32, count: u32, n: u32) -> bool {
    if count >= 1 << 22 || !origin.is_finite() || !step.is_finite() {
        return false;
    }
    if step == 0.0 || count == 1 {
        return true;
    }
    let (o, st, n) = (origin as f64, step as f64, n as f64);
    let mag = o.abs() + st.abs() * (count as f64 - 0.5);
    if mag * n >= POSITION_LIMIT / 4.0 {
        return false;
    }
    // Lowest set bit of |step| (normal numbers), halved: p + 0.5 is a multiple of 0.5.
    let bits = step.to_bits();
    let e = ((bits >> 23) & 0xff) as i32;
    let exact = e > 0 && {
        let m = (bits & 0x7f_ffff) | 0x80_0000;
        let q = 2f64.powi(e - 150 + m.trailing_zeros() as i32 - 1);
        // Every product, the origin and the sum multiples of q below 2^24 q: exact in f32;
        // positions (f64) multiples of q below 2^52 q: exact too.
        q <= 0.5
            && (o / q).fract() == 0.0
            && mag < 16_777_216.0 * q
            && (mag + 1.0) * n < 2f64.powi(52) * q
    };
    if exact {
        return st.abs() * n <= 1.0;
    }
    let err = 3.0 * mag * (f32::EPSILON as f64 / 2.0);
    let spread = st.abs() * n + 2.0 * err * n + 4.0 * mag * n * f64::EPSILON;
    spread * (1.0 + 1e-9) + 1e-9 <= 1.0
}

/// Prepares sampling `vol` with `params` at `coords` on `backend`, storing `output`.
pub fn prepare<'v>(
    gpu: &Gpu,
    vol: &'v GpuVolume,
    params: &SamplerParams,
    coords: &Coords,
    backend: Backend,
    output: Output,
) -> Result<Prepared<'v>> {
    prepare_with(gpu, vol, params, coords, backend, output, true)
}

/// [`prepare`], with the GLSL sampler's grid blocks ([`grid_blocks_fit`]) allowed or not
/// (tests compare both paths).
pub fn prepare_with<'v>(
    gpu: &Gpu,
    vol: &'v GpuVolume,
    params: &SamplerParams,
    coords: &Coords,
    backend: Backend,
    output: Output,
    allow_blocks: bool,
) -> Result<Prepared<'v>> {
    params.validate(3)?;
    let per_chunk = ((gpu.info().max_storage_buffer_range as u64 / out_bytes(output)) as usize)
        .min(1 << 22)
        .max(LOCAL_SIZE as usize);
    // Grid blocks need two whole slices per dispatch.
    let two_slices = match coords {
        Coords::Grid(g) => per_chunk / (g.size[0] as usize * g.size[1] as usize).max(1) >= 2,
        Coords::Points(_) => false,
    };
    let blocks = two_slices
        && allow_blocks
        && matches!(backend, Backend::Glsl | Backend::GlslGeneric)
        && grid_blocks_fit(params, vol.size, coords);
    let count = coords.count();
    ensure!(count > 0, "nothing to sample: no points");
    ensure!(
        count <= u32::MAX as usize / 2,
        "{count} samples are more than one run takes"
    );
    let spi = match backend {
        Backend::Driver => DRIVER_SAMPLES_PER_INVOCATION,
        _ => SAMPLES_PER_INVOCATION,
    };
    let mode = match coords {
        Coords::Points(_) => MODE_POINTS,
        Coords::Grid(_) => MODE_GRID,
    };
    let mut defines: Vec<(&str, String)> =
        vec![("MODE", mode.to_string()), ("SPI", spi.to_string())];
    if output == Output::Unorm8 {
        defines.push(("OUT_UNORM8", "1".to_string()));
    }
    if blocks {
        defines.push(("GRID_BLOCKS", "1".to_string()));
    }
    let sampler_defines = params.defines(3);
    let (kernel, sampler) = match backend {
        Backend::Glsl | Backend::GlslGeneric => {
            for (k, v) in &sampler_defines {
                if backend == Backend::Glsl || k == "FILTER" {
                    defines.push((k.as_str(), v.clone()));
                }
            }
            defines.push(("FORMAT", (vol.format as u32).to_string()));
            (gpu.kernel("volume", &defines)?, None)
        }
        Backend::Driver => {
            if let Some(why) = driver_unsupported(params, gpu.info()) {
                bail!("{why}");
            }
            let info = vk_sampler_info(params, 3)?;
            let smp = gpu.create_sampler(&info, &format!("volume {}", params.label(3)))?;
            (gpu.kernel("volume_driver", &defines)?, Some(smp))
        }
    };
    let per_group = (LOCAL_SIZE * spi) as usize;
    let max_groups = gpu.info().max_compute_work_group_count;
    let base = VolumeParams {
        sampler: *params,
        size: vol.size,
        format: vol.format as u32,
        mode,
        ..bytemuck::Zeroable::zeroed()
    };
    let results = |n: u64| {
        gpu.create_buffer(&BufferDesc::storage(
            "volume results",
            n * out_bytes(output),
        ))
    };
    let mut chunks = Vec::new();
    match coords {
        Coords::Points(pts) => {
            let mut start = 0usize;
            while start < count {
                let n = per_chunk.min(count - start);
                let padded: Vec<[f32; 4]> = pts[start..start + n]
                    .iter()
                    .map(|p| [p[0], p[1], p[2], 0.0])
                    .collect();
                let points = gpu.upload_buffer(
                    "volume points",
                    vk::BufferUsageFlags::STORAGE_BUFFER,
                    &padded,
                )?;
                let total = n.div_ceil(per_group).max(1) as u32;
                let gx = total.min(max_groups[0].max(1));
                chunks.push(Chunk {
                    params: VolumeParams {
                        count: n as u32,
                        ..base
                    },
                    points: Some(points),
                    results: results(n as u64)?,
                    groups: [gx, total.div_ceil(gx), 1],
                });
                start += n;
            }
        }
        Coords::Grid(g) => {
            let plane = g.size[0] as usize * g.size[1] as usize;
            // Grid blocks: 2x2x2 voxels per invocation, so whole slice pairs per dispatch.
            let (per_group, step) = if blocks {
                (LOCAL_SIZE as usize * 2, 2)
            } else {
                (per_group, 1)
            };
            let gx = (g.size[0] as usize).div_ceil(per_group) as u32;
            ensure!(
                gx <= max_groups[0] && g.size[1] <= max_groups[1],
                "grid {:?} needs {gx}x{} workgroups, the device allows {:?}",
                g.size,
                g.size[1],
                max_groups
            );
            let slices_per_chunk = (per_chunk / plane.max(1))
                .max(1)
                .min(max_groups[2].max(1) as usize * step as usize)
                as u32;
            let slices_per_chunk = if blocks {
                slices_per_chunk & !1
            } else {
                slices_per_chunk
            };
            let mut z = 0u32;
            while z < g.size[2] {
                let slices = slices_per_chunk.min(g.size[2] - z);
                let n = plane as u64 * slices as u64;
                chunks.push(Chunk {
                    params: VolumeParams {
                        count: n as u32,
                        grid_base: z,
                        grid_slices: slices,
                        grid_size: g.size,
                        grid_origin: g.origin,
                        grid_step: g.step,
                        ..base
                    },
                    points: None,
                    results: results(n)?,
                    groups: [gx, g.size[1].div_ceil(step), slices.div_ceil(step)],
                });
                z += slices;
            }
        }
    }
    let dummy_points = match coords {
        Coords::Grid(_) => Some(gpu.upload_buffer(
            "volume no points",
            vk::BufferUsageFlags::STORAGE_BUFFER,
            &[[0f32; 4]],
        )?),
        Coords::Points(_) => None,
    };
    Ok(Prepared {
        kernel,
        vol,
        sampler,
        chunks,
        dummy_points,
        count,
        output,
    })
}

impl Prepared<'_> {
    /// Dispatches every chunk once; returns the summed GPU time in nanoseconds.
    pub fn run(&self, gpu: &Gpu) -> Result<f64> {
        let mut ns = 0.0;
        for c in &self.chunks {
            let points = c
                .points
                .as_ref()
                .or(self.dummy_points.as_ref())
                .expect("points or dummy");
            let stats = match &self.sampler {
                None => gpu.dispatch(
                    &self.kernel,
                    &[
                        Binding::SampledImage(0, &self.vol.image),
                        Binding::Buffer(1, points),
                        Binding::Buffer(2, &c.results),
                    ],
                    bytemuck::bytes_of(&c.params),
                    c.groups,
                ),
                Some(smp) => gpu.dispatch(
                    &self.kernel,
                    &[
                        Binding::SampledImage(0, &self.vol.image),
                        Binding::Sampler(1, smp),
                        Binding::Buffer(2, points),
                        Binding::Buffer(3, &c.results),
                    ],
                    bytemuck::bytes_of(&c.params),
                    c.groups,
                ),
            }
            .with_context(|| format!("{} dispatch", self.kernel.name()))?;
            ns += stats.gpu_ns.unwrap_or(stats.wall.as_secs_f64() * 1e9);
        }
        Ok(ns)
    }

    /// Number of samples.
    pub fn count(&self) -> usize {
        self.count
    }

    /// Reads every result back, in sample order (unorm8 results as `t / 255`).
    pub fn read(&self, gpu: &Gpu) -> Result<Vec<[f32; 4]>> {
        let mut out = Vec::with_capacity(self.count);
        for c in &self.chunks {
            read_chunk(
                gpu,
                &c.results,
                c.params.count as usize,
                self.output,
                &mut out,
            )?;
        }
        Ok(out)
    }
}

/// Samples `vol` once: f32 results and GPU milliseconds.
pub fn sample(
    gpu: &Gpu,
    vol: &GpuVolume,
    params: &SamplerParams,
    coords: &Coords,
    backend: Backend,
) -> Result<(Vec<[f32; 4]>, f64)> {
    let prepared = prepare(gpu, vol, params, coords, backend, Output::F32)?;
    let ns = prepared.run(gpu)?;
    Ok((prepared.read(gpu)?, ns * 1e-6))
}
