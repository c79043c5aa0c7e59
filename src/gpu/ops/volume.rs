//! GPU ops for volume sampling: the GLSL sampler (`shaders/volume.comp`) and the driver oracle
//! (`shaders/volume_driver.comp`, the same samples through a 3D `VkSampler`). Points or an
//! axis-aligned grid in, one linear RGBA f32 (or packed RGBA8) result per sample out.

use ash::vk;

pub use super::chunks::Output;
use super::chunks::{results_per_dispatch, Chunk, Chunks};
use super::sample2d::{vk_format, vk_sampler_info};
use super::tiles::{self, GridAxis, TilePlan};
use super::{OpError, OpResult};
use crate::gpu::{Binding, BufferDesc, Gpu, Image, ImageDesc, ImageDim, Sampler};
use crate::params::sampler::SamplerParams;
use crate::params::volume::{VolumeGrid, VolumeParams, MODE_GRID, MODE_POINTS};
use crate::texture::{Format, Volume};

const LOCAL_SIZE: u32 = 64;
/// Samples per invocation of the GLSL sampler (more spills registers).
pub const SAMPLES_PER_INVOCATION: u32 = 2;
/// Samples per invocation of the driver oracle.
pub const DRIVER_SAMPLES_PER_INVOCATION: u32 = 4;
/// Grid tile lengths the GLSL sampler tries, largest first (x at least 2: pairs are stored
/// together).
const TILE_X_LENS: &[u32] = &[4, 2];
const TILE_Y_LENS: &[u32] = &[2, 1];
/// The driver oracle's grid tile: the same store path as the GLSL sampler's tiles.
pub const DRIVER_TILE: [u32; 2] = [4, 2];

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

/// The volume sampler's backends: the 2D sampler's, one set for every image type.
pub use super::sample2d::Backend;

/// A benchmark probe in the volume sampler's harness ([`prepare_probe`]): no sampler.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Probe {
    /// The grid tiles storing their coordinates, no sampling (see the 2D op).
    StoreFloor,
}

/// What a prepared run dispatches: a [`Backend`] or a [`Probe`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Variant {
    Glsl,
    GlslGeneric,
    Driver,
    StoreFloor,
}

impl From<Backend> for Variant {
    fn from(b: Backend) -> Self {
        match b {
            Backend::Glsl => Variant::Glsl,
            Backend::GlslGeneric => Variant::GlslGeneric,
            Backend::Driver => Variant::Driver,
        }
    }
}

impl From<Probe> for Variant {
    fn from(p: Probe) -> Self {
        match p {
            Probe::StoreFloor => Variant::StoreFloor,
        }
    }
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
pub fn upload(gpu: &Gpu, vol: &Volume) -> OpResult<GpuVolume> {
    let limit = gpu.info().max_image_dimension_3d;
    crate::texture::check_extent(
        &format!("volume {}x{}x{}", vol.size[0], vol.size[1], vol.size[2]),
        &vol.size,
        limit,
    )
    .map_err(|e| OpError::too_large("volume", format!("{e} on {}", gpu.info().name)))?;
    ensure_op!(
        "volume",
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
pub fn driver_unsupported(
    params: &SamplerParams,
    info: &crate::gpu::DeviceInfo,
) -> Option<OpError> {
    super::sample2d::driver_unsupported_dims(params, 3, info)
}

/// One prepared sampling run, dispatchable many times and read back once.
pub struct Prepared<'v> {
    vol: &'v GpuVolume,
    sampler: Option<Sampler>,
    chunks: Chunks<VolumeParams>,
    count: usize,
}

/// The GLSL sampler's grid tiles for `coords` on a `size` volume ([`tiles`]), if they serve:
/// TILE_X x TILE_Y voxels of one slice per invocation sharing their taps and one footprint.
pub fn grid_tiles(params: &SamplerParams, size: [u32; 3], coords: &Coords) -> Option<TilePlan> {
    let Coords::Grid(g) = coords else {
        return None;
    };
    let axis = |a: usize| GridAxis {
        origin: g.origin[a],
        step: g.step[a],
        count: g.size[a],
        texels: size[a],
    };
    let filter = params.filter().ok()?;
    tiles::plan(
        filter,
        axis(0),
        axis(1),
        Some(axis(2)),
        TILE_X_LENS,
        TILE_Y_LENS,
    )
}

/// Prepares sampling `vol` with `params` at `coords` on `backend`, storing `output`.
pub fn prepare<'v>(
    gpu: &Gpu,
    vol: &'v GpuVolume,
    params: &SamplerParams,
    coords: &Coords,
    backend: Backend,
    output: Output,
) -> OpResult<Prepared<'v>> {
    prepare_with(gpu, vol, params, coords, backend, output, true)
}

/// [`prepare`], with the GLSL sampler's grid tiles ([`grid_tiles`]) allowed or not (tests
/// compare them with the per-sample path).
pub fn prepare_with<'v>(
    gpu: &Gpu,
    vol: &'v GpuVolume,
    params: &SamplerParams,
    coords: &Coords,
    backend: Backend,
    output: Output,
    allow_blocks: bool,
) -> OpResult<Prepared<'v>> {
    prepare_variant(
        gpu,
        vol,
        params,
        coords,
        backend.into(),
        output,
        allow_blocks,
    )
}

/// A benchmark [`Probe`] in the volume sampler's harness, prepared as [`prepare_with`] prepares
/// a sampler.
pub fn prepare_probe<'v>(
    gpu: &Gpu,
    vol: &'v GpuVolume,
    params: &SamplerParams,
    coords: &Coords,
    probe: Probe,
    output: Output,
    allow_blocks: bool,
) -> OpResult<Prepared<'v>> {
    prepare_variant(gpu, vol, params, coords, probe.into(), output, allow_blocks)
}

fn prepare_variant<'v>(
    gpu: &Gpu,
    vol: &'v GpuVolume,
    params: &SamplerParams,
    coords: &Coords,
    backend: Variant,
    output: Output,
    allow_blocks: bool,
) -> OpResult<Prepared<'v>> {
    params
        .validate(3)
        .map_err(|e| OpError::params("volume", format!("{e:#}")))?;
    let per_chunk = results_per_dispatch(gpu, output);
    let tiles = match (backend, coords) {
        (Variant::Glsl | Variant::GlslGeneric | Variant::StoreFloor, _) if allow_blocks => {
            grid_tiles(params, vol.size, coords)
        }
        (Variant::Driver, Coords::Grid(_)) if allow_blocks => Some(TilePlan::grouping(DRIVER_TILE)),
        _ => None,
    };
    // Tiles need a whole slice (rows padded to the pitch) per dispatch.
    let tiles = tiles.filter(|t| match coords {
        Coords::Grid(g) => {
            g.size[0].next_multiple_of(t.tile[0]) as usize * g.size[1] as usize <= per_chunk
        }
        Coords::Points(_) => false,
    });
    ensure_op!(
        "volume",
        backend != Variant::StoreFloor || tiles.is_some(),
        "the store-floor probe needs grid tiles"
    );
    let count = coords.count();
    ensure_op!("volume", count > 0, "nothing to sample: no points");
    ensure_op!(
        "volume",
        count <= u32::MAX as usize / 2,
        "{count} samples are more than one run takes"
    );
    let spi = match backend {
        Variant::Driver => DRIVER_SAMPLES_PER_INVOCATION,
        _ => SAMPLES_PER_INVOCATION,
    };
    let max_groups = gpu.info().max_compute_work_group_count;
    // The shaders split a grid by whole slices only: a grid one slice of which exceeds one
    // binding (or the workgroup counts) runs as points instead, its coordinates made chunk by
    // chunk with the shaders' own f32 arithmetic (`VolumeGrid::uvw`), so the values are the same.
    let grid_as_points = match coords {
        Coords::Grid(g) if tiles.is_none() => {
            let gx = (g.size[0] as usize).div_ceil((LOCAL_SIZE * spi) as usize);
            g.size[0] as usize * g.size[1] as usize > per_chunk
                || gx > max_groups[0] as usize
                || g.size[1] > max_groups[1]
        }
        _ => false,
    };
    ensure_op!(
        "volume",
        !(grid_as_points && backend == Variant::StoreFloor),
        "the store-floor probe needs grid tiles"
    );
    let mode = match coords {
        Coords::Grid(_) if !grid_as_points => MODE_GRID,
        _ => MODE_POINTS,
    };
    let mut defines: Vec<(&str, String)> =
        vec![("MODE", mode.to_string()), ("SPI", spi.to_string())];
    if output == Output::Unorm8 {
        defines.push(("OUT_UNORM8", "1".to_string()));
    }
    if let Some(plan) = tiles {
        defines.extend(plan.defines());
    }
    let sampler_defines = params.defines(3);
    let (kernel, sampler) = match backend {
        Variant::Glsl | Variant::GlslGeneric | Variant::StoreFloor => {
            if backend == Variant::StoreFloor {
                defines.push(("STORE_FLOOR", "1".to_string()));
            }
            for (k, v) in &sampler_defines {
                if backend != Variant::GlslGeneric || k == "FILTER" {
                    defines.push((k.as_str(), v.clone()));
                }
            }
            defines.push(("FORMAT", (vol.format as u32).to_string()));
            (gpu.kernel("volume", &defines)?, None)
        }
        Variant::Driver => {
            if let Some(e) = driver_unsupported(params, gpu.info()) {
                return Err(e);
            }
            let info = vk_sampler_info(params, 3)?;
            let smp = gpu.create_sampler(&info, &format!("volume {}", params.label(3)))?;
            (gpu.kernel("volume_driver", &defines)?, Some(smp))
        }
    };
    let per_group = (LOCAL_SIZE * spi) as usize;
    let base = VolumeParams {
        sampler: *params,
        size: vol.size,
        format: vol.format as u32,
        mode,
        ..bytemuck::Zeroable::zeroed()
    };
    let results =
        |n: u64| gpu.create_buffer(&BufferDesc::storage("volume results", n * output.bytes()));
    let mut chunks = Vec::new();
    // Sample i's coordinates in points mode.
    let point = |i: usize| -> [f32; 4] {
        let p = match coords {
            Coords::Points(pts) => pts[i],
            Coords::Grid(g) => {
                let (w, h) = (g.size[0] as usize, g.size[1] as usize);
                g.uvw([(i % w) as u32, (i / w % h) as u32, (i / (w * h)) as u32])
            }
        };
        [p[0], p[1], p[2], 0.0]
    };
    match coords {
        _ if mode == MODE_POINTS => {
            let mut start = 0usize;
            while start < count {
                let n = per_chunk.min(count - start);
                let padded: Vec<[f32; 4]> = (start..start + n).map(point).collect();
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
                    count: n,
                    rows: None,
                });
                start += n;
            }
        }
        Coords::Grid(g) => {
            // Tiles: TILE_X x TILE_Y voxels per invocation, rows padded to the pitch.
            let (pitch, per_group, tile_rows) = match tiles {
                Some(t) => (
                    g.size[0].next_multiple_of(t.tile[0]),
                    LOCAL_SIZE as usize * t.tile[0] as usize,
                    t.tile[1],
                ),
                None => (g.size[0], per_group, 1),
            };
            let plane = pitch as usize * g.size[1] as usize;
            let gx = (pitch as usize).div_ceil(per_group) as u32;
            let gy = g.size[1].div_ceil(tile_rows);
            ensure_op!(
                "volume",
                gx <= max_groups[0] && gy <= max_groups[1],
                "grid {:?} needs {gx}x{gy} workgroups, the device allows {:?}",
                g.size,
                max_groups
            );
            let slices_per_chunk = (per_chunk / plane.max(1))
                .max(1)
                .min(max_groups[2].max(1) as usize) as u32;
            let mut z = 0u32;
            while z < g.size[2] {
                let slices = slices_per_chunk.min(g.size[2] - z);
                let n = g.size[0] as u64 * g.size[1] as u64 * slices as u64;
                chunks.push(Chunk {
                    params: VolumeParams {
                        count: n as u32,
                        grid_pitch: pitch,
                        grid_base: z,
                        grid_slices: slices,
                        grid_size: g.size,
                        grid_origin: g.origin,
                        grid_step: g.step,
                        ..base
                    },
                    points: None,
                    results: results(plane as u64 * slices as u64)?,
                    groups: [gx, gy, slices],
                    count: n as usize,
                    rows: Some((g.size[0] as usize, pitch as usize)),
                });
                z += slices;
            }
        }
        // Points always run in points mode (above).
        Coords::Points(_) => return Err(OpError::invalid("volume", "points in grid mode")),
    }
    let dummy_points = match coords {
        Coords::Grid(_) if mode == MODE_GRID => Some(gpu.upload_buffer(
            "volume no points",
            vk::BufferUsageFlags::STORAGE_BUFFER,
            &[[0f32; 4]],
        )?),
        _ => None,
    };
    Ok(Prepared {
        vol,
        sampler,
        chunks: Chunks {
            kernel,
            list: chunks,
            dummy_points,
            output,
        },
        count,
    })
}

impl Prepared<'_> {
    /// Dispatches every chunk once; returns the summed GPU time in nanoseconds.
    pub fn run(&self, gpu: &Gpu) -> OpResult<f64> {
        let image = &self.vol.image;
        self.chunks.run(gpu, |points, results| match &self.sampler {
            None => vec![
                Binding::SampledImage(0, image),
                Binding::Buffer(1, points),
                Binding::Buffer(2, results),
            ],
            Some(smp) => vec![
                Binding::SampledImage(0, image),
                Binding::Sampler(1, smp),
                Binding::Buffer(2, points),
                Binding::Buffer(3, results),
            ],
        })
    }

    /// Number of samples.
    pub fn count(&self) -> usize {
        self.count
    }

    /// Reads every result back, in sample order (unorm8 results as `t / 255`).
    pub fn read(&self, gpu: &Gpu) -> OpResult<Vec<[f32; 4]>> {
        self.chunks.read(gpu)
    }
}

/// Samples `vol` once: f32 results and GPU milliseconds.
pub fn sample(
    gpu: &Gpu,
    vol: &GpuVolume,
    params: &SamplerParams,
    coords: &Coords,
    backend: Backend,
) -> OpResult<(Vec<[f32; 4]>, f64)> {
    let prepared = prepare(gpu, vol, params, coords, backend, Output::F32)?;
    let ns = prepared.run(gpu)?;
    Ok((prepared.read(gpu)?, ns * 1e-6))
}
