//! Conversions between texmap's plain data and Vulkan's structures.

use ash::vk;

/// Bytes per texel of the formats texmap uses, `None` for others.
pub fn texel_size(format: vk::Format) -> Option<usize> {
    Some(match format {
        vk::Format::R8_UNORM | vk::Format::R8_UINT => 1,
        vk::Format::R8G8B8A8_UNORM
        | vk::Format::R8G8B8A8_SRGB
        | vk::Format::R8G8B8A8_UINT
        | vk::Format::R32_SFLOAT
        | vk::Format::R32_UINT
        | vk::Format::D32_SFLOAT => 4,
        vk::Format::R32G32_SFLOAT => 8,
        vk::Format::R32G32B32A32_SFLOAT | vk::Format::R32G32B32A32_UINT => 16,
        _ => return None,
    })
}

/// The aspect of a format's texels: depth for the depth format texmap uses (the graphics
/// pipeline's depth attachment), colour otherwise.
pub fn aspect(format: vk::Format) -> vk::ImageAspectFlags {
    match format {
        vk::Format::D32_SFLOAT => vk::ImageAspectFlags::DEPTH,
        _ => vk::ImageAspectFlags::COLOR,
    }
}

/// All colour mip levels of a single-layer image.
pub fn color_range(levels: u32) -> vk::ImageSubresourceRange {
    range(vk::Format::UNDEFINED, levels)
}

/// All mip levels of a single-layer image of `format`, in its [`aspect`].
pub fn range(format: vk::Format, levels: u32) -> vk::ImageSubresourceRange {
    vk::ImageSubresourceRange {
        aspect_mask: aspect(format),
        base_mip_level: 0,
        level_count: levels,
        base_array_layer: 0,
        layer_count: 1,
    }
}

/// A full memory barrier between everything before and everything after (compute, transfer and
/// host). One-shot submissions begin and end with it, which makes each submission's writes
/// visible to the next submission and to the host after its fence.
pub fn full_barrier<'a>() -> vk::MemoryBarrier<'a> {
    vk::MemoryBarrier::default()
        .src_access_mask(vk::AccessFlags::MEMORY_WRITE)
        .dst_access_mask(vk::AccessFlags::MEMORY_READ | vk::AccessFlags::MEMORY_WRITE)
}
