//! GPU op for baking noise into a volume (`noise.comp` over a 3D grid, the voxels staying on the
//! GPU) and sampling it back with `shaders/bake.comp`'s trilinear fetch.

use anyhow::{ensure, Context, Result};
use ash::vk;

use super::noise::{grid_buffer, linear_groups, noise_grid_into, GpuNoiseTables};
use crate::gpu::{Binding, Buffer, BufferDesc, Gpu, SubmitStats};
use crate::params::noise::{BakeParams, NoiseParams};

/// Samples per invocation of `bake.comp`.
pub const SAMPLES_PER_INVOCATION: u32 = 4;

/// A noise volume resident on the GPU: `f32` voxels, x fastest.
pub struct BakedVolume {
    /// The grid it was baked on.
    pub params: NoiseParams,
    /// The voxels.
    pub voxels: Buffer,
    /// What the bake dispatch cost.
    pub stats: SubmitStats,
}

impl BakedVolume {
    /// Bytes the voxels occupy.
    pub fn bytes(&self) -> u64 {
        self.params.sample_count() * 4
    }
}

/// Evaluates `volume` (a 3D grid) into a GPU volume.
pub fn bake(gpu: &Gpu, tables: &GpuNoiseTables, volume: &NoiseParams) -> Result<BakedVolume> {
    volume.validate()?;
    ensure!(
        volume.dims == 3 && volume.count == 0,
        "bake: the volume must be a 3D grid"
    );
    let max3d = gpu.info().max_image_dimension_3d;
    for (name, v) in [
        ("width", volume.width),
        ("height", volume.height),
        ("depth", volume.depth),
    ] {
        ensure!(
            v <= max3d,
            "bake: volume {name} {v} exceeds the device's 3D limit {max3d}"
        );
    }
    let voxels = grid_buffer(gpu, volume, "baked noise volume")?;
    let stats = noise_grid_into(
        gpu,
        tables,
        volume,
        &voxels,
        super::noise::SAMPLES_PER_INVOCATION,
    )
    .context("baking the noise volume")?;
    Ok(BakedVolume {
        params: *volume,
        voxels,
        stats,
    })
}

/// Checks `params` against the baked volume.
fn check(vol: &BakedVolume, params: &BakeParams) -> Result<()> {
    params.validate()?;
    let v = &vol.params;
    ensure!(
        params.vol_size[..3] == [v.width, v.height, v.depth],
        "bake sampling: params describe a {:?} volume, the baked one is {}x{}x{}",
        &params.vol_size[..3],
        v.width,
        v.height,
        v.depth
    );
    Ok(())
}

/// Samples the volume over the output grid of `params` into `out` (no readback).
pub fn sample_grid_into(
    gpu: &Gpu,
    vol: &BakedVolume,
    params: &BakeParams,
    out: &Buffer,
) -> Result<SubmitStats> {
    check(vol, params)?;
    ensure!(
        params.out_size[3] == 0,
        "bake sampling: params are in points mode"
    );
    ensure!(
        out.size() >= params.sample_count() * 4,
        "bake sampling: output buffer too small"
    );
    let spi = SAMPLES_PER_INVOCATION;
    let kernel = gpu.kernel("bake", &[("POINTS", "0".into()), ("SPI", spi.to_string())])?;
    let s = params.out_size;
    let groups = super::noise::grid_groups(gpu, [s[0], s[1], s[2]], spi)?;
    let stats = gpu
        .dispatch(
            &kernel,
            &[Binding::Buffer(0, &vol.voxels), Binding::Buffer(1, out)],
            bytemuck::bytes_of(params),
            groups,
        )
        .context("bake sampling dispatch")?;
    Ok(stats)
}

/// A GPU buffer for the output grid of `params`.
pub fn out_buffer(gpu: &Gpu, params: &BakeParams) -> Result<Buffer> {
    let grid = NoiseParams {
        width: params.out_size[0],
        height: params.out_size[1],
        depth: params.out_size[2],
        ..NoiseParams::default()
    };
    grid_buffer(gpu, &grid, "baked samples")
}

/// Samples the volume over the output grid of `params` and reads the values back.
pub fn sample_grid(
    gpu: &Gpu,
    vol: &BakedVolume,
    params: &BakeParams,
) -> Result<(Vec<f32>, SubmitStats)> {
    check(vol, params)?;
    let out = out_buffer(gpu, params)?;
    let stats = sample_grid_into(gpu, vol, params, &out)?;
    let mut v: Vec<f32> = gpu.read_buffer(&out)?;
    v.truncate(params.sample_count() as usize);
    Ok((v, stats))
}

/// Samples the volume at `points` (noise coordinates).
pub fn sample_points(
    gpu: &Gpu,
    vol: &BakedVolume,
    params: &BakeParams,
    points: &[[f32; 3]],
) -> Result<(Vec<f32>, SubmitStats)> {
    ensure!(!points.is_empty(), "bake sampling: no points given");
    let mut p = *params;
    p.out_size[3] = u32::try_from(points.len()).context("bake sampling: too many points")?;
    check(vol, &p)?;
    let limit = gpu.info().max_storage_buffer_range as u64;
    ensure!(
        points.len() as u64 * 16 <= limit,
        "bake sampling: {} points exceed one storage buffer ({} MiB)",
        points.len(),
        limit >> 20
    );
    let coords: Vec<[f32; 4]> = points.iter().map(|c| [c[0], c[1], c[2], 0.0]).collect();
    let input = gpu.upload_buffer("bake points", vk::BufferUsageFlags::STORAGE_BUFFER, &coords)?;
    let out = gpu.create_buffer(&BufferDesc::storage(
        "bake point values",
        points.len() as u64 * 4,
    ))?;
    let spi = SAMPLES_PER_INVOCATION;
    let kernel = gpu.kernel("bake", &[("POINTS", "1".into()), ("SPI", spi.to_string())])?;
    let groups = linear_groups(gpu, (points.len() as u64).div_ceil(spi as u64))?;
    let stats = gpu
        .dispatch(
            &kernel,
            &[
                Binding::Buffer(0, &vol.voxels),
                Binding::Buffer(1, &out),
                Binding::Buffer(2, &input),
            ],
            bytemuck::bytes_of(&p),
            groups,
        )
        .context("bake points dispatch")?;
    let mut v: Vec<f32> = gpu.read_buffer(&out)?;
    v.truncate(points.len());
    Ok((v, stats))
}

/// Reads the baked voxels back.
pub fn read_voxels(gpu: &Gpu, vol: &BakedVolume) -> Result<Vec<f32>> {
    let mut v: Vec<f32> = gpu.read_buffer(&vol.voxels)?;
    v.truncate(vol.params.sample_count() as usize);
    Ok(v)
}
