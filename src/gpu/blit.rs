//! Transfers the mip op needs beyond the host's uploads and readbacks: a buffer-to-buffer copy
//! of a byte range (the banded steps of `ops::mip`), and the driver oracle, a mip chain made
//! level by level with `vkCmdBlitImage` and a linear filter.

use ash::vk;

use super::Buffer;
use super::{conv, Gpu, GpuError, Image, ImageDesc, ImageDim};

/// A chain of blitted levels in one image, ready to be re-run (the benchmark) and read back.
pub struct BlitChain {
    image: Image,
    levels: u32,
}

impl Gpu {
    /// Copies `size` bytes of `src` at `src_offset` to `dst` at `dst_offset`; returns the GPU
    /// time in nanoseconds (wall time without timestamps).
    pub fn copy_buffer_region(
        &self,
        src: &Buffer,
        src_offset: u64,
        dst: &Buffer,
        dst_offset: u64,
        size: u64,
    ) -> Result<f64, GpuError> {
        if src_offset + size > src.size() || dst_offset + size > dst.size() || size == 0 {
            return Err(GpuError::Invalid(format!(
                "copy of {size} bytes from {} at {src_offset} (of {}) to {} at {dst_offset} (of {})",
                src.desc().name,
                src.size(),
                dst.desc().name,
                dst.size()
            )));
        }
        let region = [vk::BufferCopy {
            src_offset,
            dst_offset,
            size,
        }];
        let stats = self.submit("buffer copy", true, |dev, cmd| {
            // SAFETY: both buffers are live; the region lies within both (checked above).
            unsafe { dev.cmd_copy_buffer(cmd, src.raw, dst.raw, &region) }
        })?;
        Ok(stats.gpu_ns.unwrap_or(stats.wall.as_secs_f64() * 1e9))
    }

    /// An image of `format` with `levels` levels whose level 0 holds `base` (tightly packed),
    /// for [`BlitChain::run`]. The format must support linear-filtered blits.
    pub fn blit_chain(
        &self,
        format: vk::Format,
        extent: [u32; 3],
        levels: u32,
        base: &[u8],
    ) -> Result<BlitChain, GpuError> {
        // SAFETY: valid physical device of this instance; an out-struct.
        let props = unsafe {
            self.shared
                .instance
                .instance
                .get_physical_device_format_properties(self.shared.physical, format)
        };
        let need = vk::FormatFeatureFlags::BLIT_SRC
            | vk::FormatFeatureFlags::BLIT_DST
            | vk::FormatFeatureFlags::SAMPLED_IMAGE_FILTER_LINEAR;
        if !props.optimal_tiling_features.contains(need) {
            return Err(GpuError::Invalid(format!(
                "{format:?} on {}: no linear-filtered blits (features {:?})",
                self.info().name,
                props.optimal_tiling_features
            )));
        }
        let image = self.create_image(&ImageDesc {
            name: "mip blit chain".into(),
            dim: if extent[2] > 1 {
                ImageDim::D3
            } else {
                ImageDim::D2
            },
            extent,
            format,
            mip_levels: levels,
            usage: vk::ImageUsageFlags::SAMPLED,
        })?;
        self.upload_image(&image, 0, base)?;
        Ok(BlitChain { image, levels })
    }
}

impl BlitChain {
    /// Blits level k-1 to level k for every level, in one submission with a barrier between
    /// levels; returns the GPU time in nanoseconds (wall time without timestamps).
    pub fn run(&self, gpu: &Gpu) -> Result<f64, GpuError> {
        let img = &self.image;
        let stats = gpu.submit("mip blit chain", true, |dev, cmd| {
            for k in 1..self.levels {
                let a = img.level_extent(k - 1);
                let b = img.level_extent(k);
                let corner = |e: [u32; 3]| vk::Offset3D {
                    x: e[0] as i32,
                    y: e[1] as i32,
                    z: e[2] as i32,
                };
                let layers = |level| vk::ImageSubresourceLayers {
                    aspect_mask: vk::ImageAspectFlags::COLOR,
                    mip_level: level,
                    base_array_layer: 0,
                    layer_count: 1,
                };
                let region = [vk::ImageBlit {
                    src_subresource: layers(k - 1),
                    src_offsets: [vk::Offset3D::default(), corner(a)],
                    dst_subresource: layers(k),
                    dst_offsets: [vk::Offset3D::default(), corner(b)],
                }];
                // Level k-1 was written by the previous blit (or the upload): make it readable.
                let mut range = conv::color_range(1);
                range.base_mip_level = k - 1;
                let barrier = [vk::ImageMemoryBarrier::default()
                    .old_layout(vk::ImageLayout::GENERAL)
                    .new_layout(vk::ImageLayout::GENERAL)
                    .src_access_mask(vk::AccessFlags::TRANSFER_WRITE)
                    .dst_access_mask(vk::AccessFlags::TRANSFER_READ)
                    .src_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
                    .dst_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
                    .image(img.raw)
                    .subresource_range(range)];
                // SAFETY: the image is live, in GENERAL layout (valid for blits), has these
                // levels, and source and destination are different levels.
                unsafe {
                    dev.cmd_pipeline_barrier(
                        cmd,
                        vk::PipelineStageFlags::TRANSFER,
                        vk::PipelineStageFlags::TRANSFER,
                        vk::DependencyFlags::empty(),
                        &[],
                        &[],
                        &barrier,
                    );
                    dev.cmd_blit_image(
                        cmd,
                        img.raw,
                        vk::ImageLayout::GENERAL,
                        img.raw,
                        vk::ImageLayout::GENERAL,
                        &region,
                        vk::Filter::LINEAR,
                    );
                }
            }
        })?;
        Ok(stats.gpu_ns.unwrap_or(stats.wall.as_secs_f64() * 1e9))
    }

    /// Reads level `k` back, tightly packed.
    pub fn read(&self, gpu: &Gpu, k: u32) -> Result<Vec<u8>, GpuError> {
        gpu.read_image(&self.image, k)
    }

    /// Number of levels.
    pub fn levels(&self) -> u32 {
        self.levels
    }
}
