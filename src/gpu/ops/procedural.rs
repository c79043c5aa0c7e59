//! GPU op for `shaders/procedural.comp`: one dispatch, one texel per invocation.

use anyhow::{anyhow, Context, Result};

use crate::gpu::{Binding, BufferDesc, Gpu, SubmitStats};
use crate::params::procedural::ProceduralParams;

/// Generates the texture on the GPU: packed RGBA8 (red in the low byte), row 0 first.
pub fn procedural(gpu: &Gpu, p: &ProceduralParams) -> Result<(Vec<u32>, SubmitStats)> {
    p.validate().map_err(|e| anyhow!(e))?;
    let kernel = gpu.kernel("procedural", &[])?;
    let texels = p.width as u64 * p.height as u64;
    let out = gpu.create_buffer(&BufferDesc::storage("procedural texels", texels * 4))?;
    let stats = gpu
        .dispatch_threads(
            &kernel,
            &[Binding::Buffer(0, &out)],
            bytemuck::bytes_of(p),
            [p.width, p.height, 1],
        )
        .context("procedural dispatch")?;
    Ok((gpu.read_buffer(&out)?, stats))
}
