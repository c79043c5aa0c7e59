//! GPU op for baking noise into a volume (`noise.comp` over a 3D grid, the voxels staying on the
//! GPU) and sampling it back with `shaders/bake.comp`'s trilinear fetch.

use super::noise::{
    linear_groups, noise_grid_into, points_per_dispatch, GpuNoiseTables, GridOut, PointRun,
};
use super::{OpError, OpResult};
use crate::gpu::{Binding, Gpu, SubmitStats};
use crate::params::noise::{BakeParams, NoiseParams};

/// Samples per invocation of `bake.comp`.
pub const SAMPLES_PER_INVOCATION: u32 = 4;

/// A noise volume resident on the GPU: `f32` voxels, x fastest.
pub struct BakedVolume {
    /// The grid it was baked on.
    pub params: NoiseParams,
    /// The voxels, in one buffer (bake.comp binds them whole).
    pub voxels: GridOut,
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
pub fn bake(gpu: &Gpu, tables: &GpuNoiseTables, volume: &NoiseParams) -> OpResult<BakedVolume> {
    volume
        .validate()
        .map_err(|e| OpError::params("bake", format!("{e:#}")))?;
    ensure_op!(
        "bake",
        volume.dims == 3 && volume.count == 0,
        "bake: the volume must be a 3D grid"
    );
    super::check_image_extent(
        gpu,
        "bake",
        &format!("volume {}x{}x{}", volume.width, volume.height, volume.depth),
        &[volume.width, volume.height, volume.depth],
        3,
    )?;
    let voxels = GridOut::whole(
        gpu,
        [volume.width, volume.height, volume.depth],
        "baked noise volume",
    )?;
    let stats = noise_grid_into(
        gpu,
        tables,
        volume,
        &voxels,
        super::noise::SAMPLES_PER_INVOCATION,
    )?;
    Ok(BakedVolume {
        params: *volume,
        voxels,
        stats,
    })
}

/// Checks `params` against the baked volume.
fn check(vol: &BakedVolume, params: &BakeParams) -> OpResult<()> {
    params
        .validate()
        .map_err(|e| OpError::params("bake", format!("{e:#}")))?;
    let v = &vol.params;
    ensure_op!(
        "bake",
        params.vol_size[..3] == [v.width, v.height, v.depth],
        "bake sampling: params describe a {:?} volume, the baked one is {}x{}x{}",
        &params.vol_size[..3],
        v.width,
        v.height,
        v.depth
    );
    Ok(())
}

/// Samples the volume over the output grid of `params` into `out` (from [`out_buffer`]; no
/// readback), one dispatch per run of output rows.
pub fn sample_grid_into(
    gpu: &Gpu,
    vol: &BakedVolume,
    params: &BakeParams,
    out: &GridOut,
) -> OpResult<SubmitStats> {
    check(vol, params)?;
    ensure_op!(
        "bake",
        params.out_size[3] == 0,
        "bake sampling: params are in points mode"
    );
    ensure_op!(
        "bake",
        out.samples() == params.sample_count() && out.runs_own_buffers(),
        "bake sampling: output laid out for another grid"
    );
    let voxels = vol
        .voxels
        .single()
        .ok_or_else(|| OpError::invalid("bake", "voxels in several buffers"))?;
    let spi = SAMPLES_PER_INVOCATION;
    let kernel = gpu.kernel("bake", &bake_defines(false, spi))?;
    out.dispatch(
        gpu,
        &kernel,
        spi,
        |b| vec![Binding::Buffer(0, voxels), Binding::Buffer(1, b)],
        |first, _| {
            let mut p = *params;
            p.vol_size[3] = first;
            p
        },
        "bake sampling",
    )
}

/// GPU buffers for the output grid of `params`, split into runs that fit one binding each.
pub fn out_buffer(gpu: &Gpu, params: &BakeParams) -> OpResult<GridOut> {
    let s = params.out_size;
    GridOut::chunked(gpu, [s[0], s[1], s[2]], "baked samples")
}

/// Samples the volume over the output grid of `params` and reads the values back.
pub fn sample_grid(
    gpu: &Gpu,
    vol: &BakedVolume,
    params: &BakeParams,
) -> OpResult<(Vec<f32>, SubmitStats)> {
    check(vol, params)?;
    let out = out_buffer(gpu, params)?;
    let stats = sample_grid_into(gpu, vol, params, &out)?;
    Ok((out.read(gpu)?, stats))
}

/// Samples the volume at `points` (noise coordinates), in dispatches whose inputs and outputs
/// each fit one binding.
pub fn sample_points(
    gpu: &Gpu,
    vol: &BakedVolume,
    params: &BakeParams,
    points: &[[f32; 3]],
) -> OpResult<(Vec<f32>, SubmitStats)> {
    ensure_op!("bake", !points.is_empty(), "bake sampling: no points given");
    let voxels = vol
        .voxels
        .single()
        .ok_or_else(|| OpError::invalid("bake", "voxels in several buffers"))?;
    let spi = SAMPLES_PER_INVOCATION;
    let kernel = gpu.kernel("bake", &bake_defines(true, spi))?;
    let mut run = PointRun::new(points.len());
    for chunk in points.chunks(points_per_dispatch(gpu, spi)) {
        let mut p = *params;
        p.out_size[3] = chunk.len() as u32;
        check(vol, &p)?;
        let (input, out) = PointRun::buffers(gpu, "bake", chunk, chunk.len() as u64 * 4)?;
        let groups = linear_groups(gpu, (chunk.len() as u64).div_ceil(spi as u64))?;
        let stats = gpu.dispatch(
            &kernel,
            &[
                Binding::Buffer(0, voxels),
                Binding::Buffer(1, &out),
                Binding::Buffer(2, &input),
            ],
            bytemuck::bytes_of(&p),
            groups,
        )?;
        run.add(gpu, &out, chunk.len(), stats)?;
    }
    run.finish("bake")
}

/// Reads the baked voxels back.
pub fn read_voxels(gpu: &Gpu, vol: &BakedVolume) -> OpResult<Vec<f32>> {
    vol.voxels.read(gpu)
}

/// The defines of `bake.comp`: a grid or points, `spi` samples per invocation.
fn bake_defines(points: bool, spi: u32) -> [(&'static str, String); 2] {
    [
        ("POINTS", u32::from(points).to_string()),
        ("SPI", spi.to_string()),
    ]
}

/// The variants of `bake.comp` the op requests: a grid and points.
pub(super) fn variants() -> Vec<(&'static str, Vec<(String, String)>)> {
    [false, true]
        .map(|points| {
            let d = bake_defines(points, SAMPLES_PER_INVOCATION);
            ("bake", d.map(|(k, v)| (k.to_string(), v)).to_vec())
        })
        .to_vec()
}
