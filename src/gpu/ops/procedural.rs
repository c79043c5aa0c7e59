//! GPU op for `shaders/procedural.comp`: one texel per invocation, in row runs that each fit one
//! storage-buffer binding and one dispatch.

use super::chunks::row_runs;
use super::{OpError, OpResult};
use crate::gpu::{Binding, BufferDesc, Gpu, SubmitStats};
use crate::params::procedural::ProceduralParams;

/// The variants of `procedural.comp`: its workgroup side for 256 invocations and for Vulkan's
/// minimum of 128 (`DeviceInfo::local_side_2d`; `Gpu::kernel` picks the device's).
pub fn variants() -> Vec<(&'static str, Vec<(String, String)>)> {
    [16, 8]
        .map(|s| {
            (
                "procedural",
                vec![(crate::gpu::LOCAL_SIDE_2D.to_string(), s.to_string())],
            )
        })
        .to_vec()
}

/// Generates the texture on the GPU: packed RGBA8 (red in the low byte), row 0 first. Stats are
/// summed over the dispatches.
pub fn procedural(gpu: &Gpu, p: &ProceduralParams) -> OpResult<(Vec<u32>, SubmitStats)> {
    p.validate().map_err(|e| OpError::params("procedural", e))?;
    let kernel = gpu.kernel("procedural", &[])?;
    let info = gpu.info();
    let row_bytes = p.width as u64 * 4;
    let runs = row_runs(
        p.height as u64,
        row_bytes,
        info.max_storage_buffer_range as u64,
        info.max_compute_work_group_count[1].saturating_mul(info.local_side_2d()),
    )?;
    let mut texels = Vec::with_capacity(p.width as usize * p.height as usize);
    let mut total: Option<SubmitStats> = None;
    for run in runs {
        let out = gpu.create_buffer(&BufferDesc::storage(
            "procedural texels",
            run.rows as u64 * row_bytes,
        ))?;
        let q = ProceduralParams {
            row_base: run.first,
            ..*p
        };
        let stats = gpu.dispatch_threads(
            &kernel,
            &[Binding::Buffer(0, &out)],
            bytemuck::bytes_of(&q),
            [p.width, run.rows, 1],
        )?;
        texels.extend(gpu.read_buffer::<u32>(&out)?);
        total = Some(match total {
            None => stats,
            Some(t) => super::noise::add_stats(t, stats),
        });
    }
    Ok((
        texels,
        total.ok_or_else(|| OpError::invalid("procedural", "no rows"))?,
    ))
}
