//! GPU op for `shaders/noise.comp`: upload the seed's tables once, evaluate a noise kind over a
//! grid or at points, read the values back.

use anyhow::{bail, ensure, Context, Result};
use ash::vk;

use crate::gpu::{Binding, Buffer, BufferDesc, Gpu, SubmitStats};
use crate::params::noise::{BaseNoise, NoiseParams};
use crate::reference::noise::{kind_base, NoiseTables};

/// Samples each invocation computes, consecutive along x (lavapipe pays a fixed cost per
/// invocation, about 8 ns; several samples amortise it).
pub const SAMPLES_PER_INVOCATION: u32 = 4;
/// Workgroup width of `noise.comp` (`local_size_x`).
const LOCAL_SIZE: u32 = 64;

/// A seed's permutation and gradients, resident on the GPU.
pub struct GpuNoiseTables {
    /// The seed.
    pub seed: u32,
    perm: Buffer,
    grads: Buffer,
}

impl GpuNoiseTables {
    /// Uploads `tables` (512 permutation entries, 256 gradients).
    pub fn upload(gpu: &Gpu, tables: &NoiseTables) -> Result<GpuNoiseTables> {
        let usage = vk::BufferUsageFlags::STORAGE_BUFFER;
        Ok(GpuNoiseTables {
            seed: tables.seed,
            perm: gpu.upload_buffer(
                "noise permutation",
                usage | vk::BufferUsageFlags::UNIFORM_BUFFER,
                &tables.perm_u32(),
            )?,
            grads: gpu.upload_buffer("noise gradients", usage, &tables.grads_vec4())?,
        })
    }

    fn bindings<'a>(&'a self, base: BaseNoise, out: &'a Buffer) -> Vec<Binding<'a>> {
        let mut b = vec![Binding::Buffer(0, &self.perm), Binding::Buffer(2, out)];
        if base == BaseNoise::Gradient {
            b.push(Binding::Buffer(1, &self.grads));
        }
        b
    }
}

/// The `#define`s that specialise `noise.comp` for `params`.
pub fn defines(
    params: &NoiseParams,
    points: bool,
    spi: u32,
) -> Result<Vec<(&'static str, String)>> {
    let base = kind_base(params)?;
    Ok(vec![
        ("KIND", params.kind.to_string()),
        ("BASE", (base as u32).to_string()),
        ("DIMS", params.dims.to_string()),
        ("POINTS", u32::from(points).to_string()),
        ("SPI", spi.to_string()),
    ])
}

/// Checks that `samples` f32 values fit one storage-buffer binding of this device.
fn check_output_size(gpu: &Gpu, samples: u64, what: &str) -> Result<u64> {
    let bytes = samples * 4;
    let limit = gpu.info().max_storage_buffer_range as u64;
    ensure!(
        bytes <= limit,
        "{what}: {samples} samples need {} MiB, more than one storage buffer of this device \
         holds ({} MiB); ask for fewer samples",
        bytes >> 20,
        limit >> 20
    );
    Ok(bytes)
}

/// Workgroup counts covering `invocations` in a 1D dispatch folded into x and y (each at most
/// the device's limit); the shader linearises `gid.y * groups_x * 64 + gid.x`.
pub fn linear_groups(gpu: &Gpu, invocations: u64) -> Result<[u32; 3]> {
    let max = gpu.info().max_compute_work_group_count;
    let groups = invocations.div_ceil(LOCAL_SIZE as u64).max(1);
    let gx = groups.min(max[0] as u64);
    let gy = groups.div_ceil(gx);
    ensure!(
        gy <= max[1] as u64,
        "{invocations} invocations exceed the device's workgroup counts"
    );
    Ok([gx as u32, gy as u32, 1])
}

/// Workgroup counts of a grid dispatch: x covers `width / spi` invocations, y rows, z slices.
pub fn grid_groups(gpu: &Gpu, size: [u32; 3], spi: u32) -> Result<[u32; 3]> {
    let max = gpu.info().max_compute_work_group_count;
    let g = [size[0].div_ceil(spi).div_ceil(LOCAL_SIZE), size[1], size[2]];
    if (0..3).any(|i| g[i] > max[i] || g[i] == 0) {
        bail!(
            "grid {}x{}x{} needs {g:?} workgroups, the device allows {max:?}",
            size[0],
            size[1],
            size[2]
        );
    }
    Ok(g)
}

/// Evaluates `params` (grid mode) into `out` on the GPU, without reading back.
pub fn noise_grid_into(
    gpu: &Gpu,
    tables: &GpuNoiseTables,
    params: &NoiseParams,
    out: &Buffer,
    spi: u32,
) -> Result<SubmitStats> {
    params.validate()?;
    ensure!(params.count == 0, "noise grid: params are in points mode");
    ensure!(
        out.size() >= params.sample_count() * 4,
        "noise grid: output buffer too small"
    );
    let base = kind_base(params)?;
    let kernel = gpu.kernel("noise", &defines(params, false, spi)?)?;
    let groups = grid_groups(gpu, [params.width, params.height, params.depth], spi)?;
    let stats = gpu
        .dispatch(
            &kernel,
            &tables.bindings(base, out),
            bytemuck::bytes_of(params),
            groups,
        )
        .context("noise dispatch")?;
    Ok(stats)
}

/// A GPU buffer sized for the grid of `params`.
pub fn grid_buffer(gpu: &Gpu, params: &NoiseParams, name: &str) -> Result<Buffer> {
    let bytes = check_output_size(gpu, params.sample_count(), name)?;
    Ok(gpu.create_buffer(&BufferDesc::storage(name, bytes))?)
}

/// Evaluates `params` over its grid on the GPU: values x fastest, then y, then z.
pub fn noise_grid(
    gpu: &Gpu,
    tables: &GpuNoiseTables,
    params: &NoiseParams,
) -> Result<(Vec<f32>, SubmitStats)> {
    params.validate()?;
    let out = grid_buffer(gpu, params, "noise values")?;
    let stats = noise_grid_into(gpu, tables, params, &out, SAMPLES_PER_INVOCATION)?;
    let mut values: Vec<f32> = gpu.read_buffer(&out)?;
    values.truncate(params.sample_count() as usize);
    Ok((values, stats))
}

/// Evaluates `params`' kind at `points` (noise coordinates, already scaled; z = 0 in 2D).
/// `params.count` is set from the points.
pub fn noise_points(
    gpu: &Gpu,
    tables: &GpuNoiseTables,
    params: &NoiseParams,
    points: &[[f32; 3]],
) -> Result<(Vec<f32>, SubmitStats)> {
    ensure!(!points.is_empty(), "noise points: no points given");
    ensure!(
        points.len() <= u32::MAX as usize,
        "noise points: too many points"
    );
    let mut p = *params;
    p.count = points.len() as u32;
    p.validate()?;
    let bytes = check_output_size(gpu, points.len() as u64, "noise points")?;
    // The input holds a vec4 per point: four times the output.
    check_output_size(gpu, points.len() as u64 * 4, "noise points input")?;
    let coords: Vec<[f32; 4]> = points.iter().map(|c| [c[0], c[1], c[2], 0.0]).collect();
    let input = gpu.upload_buffer(
        "noise points",
        vk::BufferUsageFlags::STORAGE_BUFFER,
        &coords,
    )?;
    let out = gpu.create_buffer(&BufferDesc::storage("noise point values", bytes))?;
    let spi = SAMPLES_PER_INVOCATION;
    let kernel = gpu.kernel("noise", &defines(&p, true, spi)?)?;
    let mut bindings = tables.bindings(kind_base(&p)?, &out);
    bindings.push(Binding::Buffer(3, &input));
    let groups = linear_groups(gpu, (points.len() as u64).div_ceil(spi as u64))?;
    let stats = gpu
        .dispatch(&kernel, &bindings, bytemuck::bytes_of(&p), groups)
        .context("noise points dispatch")?;
    let mut values: Vec<f32> = gpu.read_buffer(&out)?;
    values.truncate(points.len());
    Ok((values, stats))
}
