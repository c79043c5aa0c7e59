//! Buffers, images and samplers, described by plain data and placed by intent: callers say
//! what the memory is for, gpu-allocator picks the memory type.

use std::sync::Arc;

use ash::vk;
use gpu_allocator::vulkan::{Allocation, AllocationCreateDesc, AllocationScheme};
use gpu_allocator::MemoryLocation;

use super::device::DeviceShared;
use super::{conv, GpuError, VkResultExt};
use crate::budget::DeviceReservation;

/// What the memory of a buffer is for; the allocator chooses the memory type from it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum MemoryIntent {
    /// Read and written by the GPU only; filled and read through staging copies.
    GpuOnly,
    /// Written by the CPU, read by the GPU (staging uploads, uniforms).
    CpuToGpu,
    /// Written by the GPU, read by the CPU (readback).
    GpuToCpu,
}

impl MemoryIntent {
    fn location(self) -> MemoryLocation {
        match self {
            MemoryIntent::GpuOnly => MemoryLocation::GpuOnly,
            MemoryIntent::CpuToGpu => MemoryLocation::CpuToGpu,
            MemoryIntent::GpuToCpu => MemoryLocation::GpuToCpu,
        }
    }
}

/// Memory for a resource with `requirements`, placed by `intent`, held against the budget by
/// the live total ([`crate::budget::reserve_device`]) for as long as the reservation lives.
fn allocate(
    shared: &DeviceShared,
    name: &str,
    requirements: vk::MemoryRequirements,
    intent: MemoryIntent,
    linear: bool,
) -> Result<(Allocation, DeviceReservation), GpuError> {
    let reserved = crate::budget::reserve_device(
        &format!("GPU memory for {name}"),
        requirements.size,
        shared.info.memory_side(),
    )
    .map_err(|e| GpuError::OverBudget(Box::new(e)))?;
    let allocation = shared
        .allocator
        .lock()
        .unwrap()
        .allocate(&AllocationCreateDesc {
            name,
            requirements,
            location: intent.location(),
            linear,
            allocation_scheme: AllocationScheme::GpuAllocatorManaged,
        })
        .map_err(|e| GpuError::Alloc {
            name: name.to_string(),
            message: e.to_string(),
        })?;
    Ok((allocation, reserved))
}

/// A buffer, as plain data (usable as a cache key).
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct BufferDesc {
    /// Debug name, shown by the validation layer.
    pub name: String,
    /// Size in bytes (non-zero).
    pub size: u64,
    /// Usage; transfer source and destination are always added.
    pub usage: vk::BufferUsageFlags,
    /// Where its memory lives.
    pub intent: MemoryIntent,
}

impl BufferDesc {
    /// A GPU-only storage buffer of `size` bytes.
    pub fn storage(name: impl Into<String>, size: u64) -> Self {
        Self {
            name: name.into(),
            size,
            usage: vk::BufferUsageFlags::STORAGE_BUFFER,
            intent: MemoryIntent::GpuOnly,
        }
    }
}

/// A Vulkan buffer with its memory. Freed on drop (leaked once the device is lost).
pub struct Buffer {
    pub(super) raw: vk::Buffer,
    allocation: Option<Allocation>,
    /// Its bytes in the live device total (kept, not released, when the buffer is leaked).
    reserved: Option<DeviceReservation>,
    desc: BufferDesc,
    shared: Arc<DeviceShared>,
}

impl Buffer {
    pub(super) fn new(shared: &Arc<DeviceShared>, desc: &BufferDesc) -> Result<Self, GpuError> {
        if desc.size == 0 {
            return Err(GpuError::Invalid(format!("buffer {}: size 0", desc.name)));
        }
        let info = vk::BufferCreateInfo::default()
            .size(desc.size)
            .usage(
                desc.usage
                    | vk::BufferUsageFlags::TRANSFER_SRC
                    | vk::BufferUsageFlags::TRANSFER_DST,
            )
            .sharing_mode(vk::SharingMode::EXCLUSIVE);
        let dev = &shared.device;
        // SAFETY: valid create info; the buffer is destroyed in `Drop`.
        let raw = unsafe { dev.create_buffer(&info, None) }.vk("vkCreateBuffer")?;
        // SAFETY: `raw` is a live buffer of `dev`.
        let requirements = unsafe { dev.get_buffer_memory_requirements(raw) };
        let (allocation, reserved) =
            match allocate(shared, &desc.name, requirements, desc.intent, true) {
                Ok(a) => a,
                Err(e) => {
                    // SAFETY: not bound, not in use.
                    unsafe { dev.destroy_buffer(raw, None) };
                    return Err(e);
                }
            };
        // SAFETY: the allocation satisfies `requirements` and is bound once.
        unsafe { dev.bind_buffer_memory(raw, allocation.memory(), allocation.offset()) }
            .vk("vkBindBufferMemory")?;
        shared.set_name(raw, &desc.name);
        Ok(Self {
            raw,
            allocation: Some(allocation),
            reserved: Some(reserved),
            desc: desc.clone(),
            shared: shared.clone(),
        })
    }

    /// The description it was made from.
    pub fn desc(&self) -> &BufferDesc {
        &self.desc
    }

    /// Size in bytes.
    pub fn size(&self) -> u64 {
        self.desc.size
    }

    /// Host view of a mapped (CpuToGpu / GpuToCpu) buffer.
    pub(super) fn mapped(&self) -> Option<&[u8]> {
        self.allocation
            .as_ref()
            .and_then(|a| a.mapped_slice())
            .map(|s| &s[..self.desc.size as usize])
    }

    /// The buffer's mapped bytes where its memory is host-visible and host-coherent whatever
    /// the intent (a unified-memory device such as lavapipe maps every memory type), so the
    /// host can write and read it between submissions without a staging copy; `cached` also
    /// asks for `HOST_CACHED` (reads from uncached memory are slow).
    pub(super) fn coherent_ptr(&self, cached: bool) -> Option<std::ptr::NonNull<u8>> {
        let a = self.allocation.as_ref()?;
        let mut need =
            vk::MemoryPropertyFlags::HOST_VISIBLE | vk::MemoryPropertyFlags::HOST_COHERENT;
        if cached {
            need |= vk::MemoryPropertyFlags::HOST_CACHED;
        }
        if !a.memory_properties().contains(need) {
            return None;
        }
        a.mapped_ptr().map(|p| p.cast())
    }

    /// Mutable host view of a mapped buffer.
    pub(super) fn mapped_mut(&mut self) -> Option<&mut [u8]> {
        let size = self.desc.size as usize;
        self.allocation
            .as_mut()
            .and_then(|a| a.mapped_slice_mut())
            .map(|s| &mut s[..size])
    }
}

impl Drop for Buffer {
    fn drop(&mut self) {
        if self.shared.is_lost() {
            // A lost submission may still read or write it: leak the buffer and its memory,
            // which stays in the live total.
            std::mem::forget(self.allocation.take());
            std::mem::forget(self.reserved.take());
            return;
        }
        // SAFETY: submissions are waited on before returning, and the device is not lost, so
        // the GPU no longer uses it.
        unsafe { self.shared.device.destroy_buffer(self.raw, None) };
        if let Some(a) = self.allocation.take() {
            let _ = self.shared.allocator.lock().unwrap().free(a);
        }
    }
}

/// Dimensionality of an image.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ImageDim {
    /// 2D image.
    D2,
    /// 3D (volume) image.
    D3,
}

/// An image, as plain data.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct ImageDesc {
    /// Debug name.
    pub name: String,
    /// 2D or 3D.
    pub dim: ImageDim,
    /// Width, height, depth (depth 1 for 2D).
    pub extent: [u32; 3],
    /// Texel format.
    pub format: vk::Format,
    /// Mip levels (1 for none).
    pub mip_levels: u32,
    /// Usage (SAMPLED, STORAGE); transfer source and destination are always added.
    pub usage: vk::ImageUsageFlags,
}

/// A GPU-only image with a view of all its levels, kept in `GENERAL` layout for its whole life
/// (valid for sampling, storage and transfers alike, and the only layout a compute-only host needs).
pub struct Image {
    pub(super) raw: vk::Image,
    pub(super) view: vk::ImageView,
    allocation: Option<Allocation>,
    /// Its bytes in the live device total (kept, not released, when the image is leaked).
    reserved: Option<DeviceReservation>,
    desc: ImageDesc,
    shared: Arc<DeviceShared>,
}

impl Image {
    pub(super) fn new(shared: &Arc<DeviceShared>, desc: &ImageDesc) -> Result<Self, GpuError> {
        let [w, h, d] = desc.extent;
        let limit = match desc.dim {
            ImageDim::D2 => shared.info.max_image_dimension_2d,
            ImageDim::D3 => shared.info.max_image_dimension_3d,
        };
        if w == 0 || h == 0 || d == 0 || w > limit || h > limit || d > limit {
            return Err(GpuError::Invalid(format!(
                "image {}: extent {w}x{h}x{d} outside 1..={limit} (the device's limit for {:?})",
                desc.name, desc.dim
            )));
        }
        if desc.dim == ImageDim::D2 && d != 1 {
            return Err(GpuError::Invalid(format!(
                "image {}: 2D with depth {d}",
                desc.name
            )));
        }
        conv::texel_size(desc.format).ok_or_else(|| {
            GpuError::Invalid(format!(
                "image {}: unsupported format {:?}",
                desc.name, desc.format
            ))
        })?;
        let info = vk::ImageCreateInfo::default()
            .image_type(match desc.dim {
                ImageDim::D2 => vk::ImageType::TYPE_2D,
                ImageDim::D3 => vk::ImageType::TYPE_3D,
            })
            .format(desc.format)
            .extent(vk::Extent3D {
                width: w,
                height: h,
                depth: d,
            })
            .mip_levels(desc.mip_levels.max(1))
            .array_layers(1)
            .samples(vk::SampleCountFlags::TYPE_1)
            .tiling(vk::ImageTiling::OPTIMAL)
            .usage(
                desc.usage | vk::ImageUsageFlags::TRANSFER_SRC | vk::ImageUsageFlags::TRANSFER_DST,
            )
            .sharing_mode(vk::SharingMode::EXCLUSIVE)
            .initial_layout(vk::ImageLayout::UNDEFINED);
        let dev = &shared.device;
        // SAFETY: valid create info; destroyed in `Drop`.
        let raw = unsafe { dev.create_image(&info, None) }.map_err(|e| {
            GpuError::Invalid(format!(
                "image {}: {:?} {w}x{h}x{d} not creatable: {e}",
                desc.name, desc.format
            ))
        })?;
        // SAFETY: live image of `dev`.
        let requirements = unsafe { dev.get_image_memory_requirements(raw) };
        let (allocation, reserved) = match allocate(
            shared,
            &desc.name,
            requirements,
            MemoryIntent::GpuOnly,
            false,
        ) {
            Ok(a) => a,
            Err(e) => {
                // SAFETY: not bound, not in use.
                unsafe { dev.destroy_image(raw, None) };
                return Err(e);
            }
        };
        // SAFETY: allocation satisfies the requirements; bound once.
        unsafe { dev.bind_image_memory(raw, allocation.memory(), allocation.offset()) }
            .vk("vkBindImageMemory")?;
        let view_info = vk::ImageViewCreateInfo::default()
            .image(raw)
            .view_type(match desc.dim {
                ImageDim::D2 => vk::ImageViewType::TYPE_2D,
                ImageDim::D3 => vk::ImageViewType::TYPE_3D,
            })
            .format(desc.format)
            .subresource_range(conv::range(desc.format, desc.mip_levels.max(1)));
        // SAFETY: `raw` is bound to memory; the view is destroyed before the image.
        let view = unsafe { dev.create_image_view(&view_info, None) }.vk("vkCreateImageView")?;
        shared.set_name(raw, &desc.name);
        shared.set_name(view, &format!("{} view", desc.name));
        Ok(Self {
            raw,
            view,
            allocation: Some(allocation),
            reserved: Some(reserved),
            desc: desc.clone(),
            shared: shared.clone(),
        })
    }

    /// The description it was made from.
    pub fn desc(&self) -> &ImageDesc {
        &self.desc
    }

    /// Extent of mip level `level`: `max(1, size >> level)` per axis.
    pub fn level_extent(&self, level: u32) -> [u32; 3] {
        self.desc.extent.map(|s| (s >> level).max(1))
    }
}

impl Drop for Image {
    fn drop(&mut self) {
        if self.shared.is_lost() {
            // A lost submission may still use it: leak the image, its view and its memory,
            // which stays in the live total.
            std::mem::forget(self.allocation.take());
            std::mem::forget(self.reserved.take());
            return;
        }
        // SAFETY: the GPU no longer uses it (every submission is waited on; none was lost).
        unsafe {
            self.shared.device.destroy_image_view(self.view, None);
            self.shared.device.destroy_image(self.raw, None);
        }
        if let Some(a) = self.allocation.take() {
            let _ = self.shared.allocator.lock().unwrap().free(a);
        }
    }
}

/// A `VkSampler` (for the driver oracle). Destroyed on drop.
pub struct Sampler {
    pub(super) raw: vk::Sampler,
    shared: Arc<DeviceShared>,
}

impl Sampler {
    pub(super) fn new(
        shared: &Arc<DeviceShared>,
        info: &vk::SamplerCreateInfo<'_>,
        name: &str,
    ) -> Result<Self, GpuError> {
        // SAFETY: the caller's create info; anisotropy is only valid when enabled, which
        // validation reports.
        let raw = unsafe { shared.device.create_sampler(info, None) }.vk("vkCreateSampler")?;
        shared.set_name(raw, name);
        Ok(Self {
            raw,
            shared: shared.clone(),
        })
    }
}

impl Drop for Sampler {
    fn drop(&mut self) {
        if self.shared.is_lost() {
            return; // a lost submission may still sample with it
        }
        // SAFETY: no submission in flight uses it (none was lost).
        unsafe { self.shared.device.destroy_sampler(self.raw, None) };
    }
}
