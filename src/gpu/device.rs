//! Physical-device selection (with a logged reason for every device passed over), the features
//! texmap requires, the limits it reports, and the logical device with its one compute queue.

use std::ffi::CStr;
use std::mem::ManuallyDrop;
use std::sync::Mutex;

use ash::{ext::debug_utils, vk};
use gpu_allocator::vulkan::{Allocator, AllocatorCreateDesc};
use serde::Serialize;

use super::instance::InstanceShared;
use super::{GpuError, VkResultExt};

/// What the device is and the limits and features that matter to texmap.
#[derive(Debug, Clone, Serialize)]
pub struct DeviceInfo {
    /// `VkPhysicalDeviceProperties::deviceName`.
    pub name: String,
    /// CPU, integrated, discrete, virtual or other.
    pub device_type: String,
    /// Vulkan version the device supports.
    pub api_version: String,
    /// Driver name and info (VkPhysicalDeviceDriverProperties).
    pub driver: String,
    /// Vulkan conformance version the driver claims.
    pub conformance_version: String,
    /// Fraction bits of texel weights in the driver's filtering.
    pub sub_texel_precision_bits: u32,
    /// Fraction bits of the mip-level weight.
    pub mipmap_precision_bits: u32,
    /// Fraction bits of rasterised vertex positions.
    pub sub_pixel_precision_bits: u32,
    /// Largest 2D image side.
    pub max_image_dimension_2d: u32,
    /// Largest 3D image side.
    pub max_image_dimension_3d: u32,
    /// Largest storage-buffer binding in bytes.
    pub max_storage_buffer_range: u32,
    /// Bytes of push constants.
    pub max_push_constants_size: u32,
    /// Shared (workgroup) memory in bytes.
    pub max_compute_shared_memory_size: u32,
    /// Invocations per workgroup.
    pub max_compute_work_group_invocations: u32,
    /// Workgroups per dispatch, per axis.
    pub max_compute_work_group_count: [u32; 3],
    /// `VK_SAMPLER_ADDRESS_MODE_MIRROR_CLAMP_TO_EDGE` (samplerMirrorClampToEdge), enabled when present.
    pub sampler_mirror_clamp_to_edge: bool,
    /// Largest sampler anisotropy (0 when anisotropic filtering is unsupported).
    pub max_sampler_anisotropy: f32,
    /// Subgroup size.
    pub subgroup_size: u32,
    /// Nanoseconds per timestamp tick.
    pub timestamp_period_ns: f32,
    /// Whether the compute queue has timestamps.
    pub timestamps: bool,
    /// 64-bit integers in shaders.
    pub shader_int64: bool,
    /// 64-bit floats in shaders.
    pub shader_float64: bool,
    /// 64-bit atomics on storage buffers.
    pub buffer_int64_atomics: bool,
    /// Storage-image reads without a format qualifier.
    pub storage_image_read_without_format: bool,
    /// Storage-image writes without a format qualifier.
    pub storage_image_write_without_format: bool,
    /// Which formats of interest work as storage images.
    pub storage_image_formats: Vec<(String, bool)>,
    /// Bytes of the largest device-local memory heap (what one run may allocate at most).
    pub device_local_heap_bytes: u64,
}

/// Features texmap needs from every device, by their Vulkan names.
const REQUIRED: &[&str] = &["shaderInt64", "shaderBufferInt64Atomics"];

struct Candidate {
    physical: vk::PhysicalDevice,
    queue_family: u32,
    info: DeviceInfo,
}

fn vk_version(v: u32) -> String {
    format!(
        "{}.{}.{}",
        vk::api_version_major(v),
        vk::api_version_minor(v),
        vk::api_version_patch(v)
    )
}

const FORMATS_OF_INTEREST: &[(&str, vk::Format)] = &[
    ("R8G8B8A8_UNORM", vk::Format::R8G8B8A8_UNORM),
    ("R8G8B8A8_SRGB", vk::Format::R8G8B8A8_SRGB),
    ("R32_SFLOAT", vk::Format::R32_SFLOAT),
    ("R32G32B32A32_SFLOAT", vk::Format::R32G32B32A32_SFLOAT),
    ("R32_UINT", vk::Format::R32_UINT),
];

fn describe(instance: &ash::Instance, physical: vk::PhysicalDevice) -> Result<Candidate, String> {
    let mut driver = vk::PhysicalDeviceDriverProperties::default();
    let mut subgroup = vk::PhysicalDeviceSubgroupProperties::default();
    let mut props2 = vk::PhysicalDeviceProperties2::default()
        .push_next(&mut driver)
        .push_next(&mut subgroup);
    let mut f12 = vk::PhysicalDeviceVulkan12Features::default();
    let mut feats2 = vk::PhysicalDeviceFeatures2::default().push_next(&mut f12);
    // SAFETY: `physical` came from this instance; the out-structs are properly chained.
    let families = unsafe {
        instance.get_physical_device_properties2(physical, &mut props2);
        instance.get_physical_device_features2(physical, &mut feats2);
        instance.get_physical_device_queue_family_properties(physical)
    };
    let props = props2.properties;
    let feats = feats2.features;
    let name = props
        .device_name_as_c_str()
        .map(|c| c.to_string_lossy().into_owned())
        .unwrap_or_default();
    if props.api_version < vk::API_VERSION_1_2 {
        return Err(format!(
            "{name}: Vulkan {} < 1.2",
            vk_version(props.api_version)
        ));
    }
    let Some(queue_family) = families
        .iter()
        .position(|f| f.queue_flags.contains(vk::QueueFlags::COMPUTE))
    else {
        return Err(format!("{name}: no compute queue"));
    };
    let mut missing = Vec::new();
    if feats.shader_int64 == 0 {
        missing.push(REQUIRED[0]);
    }
    if f12.shader_buffer_int64_atomics == 0 {
        missing.push(REQUIRED[1]);
    }
    if !missing.is_empty() {
        return Err(format!(
            "{name}: missing required features {}",
            missing.join(", ")
        ));
    }
    let storage_image_formats = FORMATS_OF_INTEREST
        .iter()
        .map(|(n, f)| {
            let mut fp = vk::FormatProperties2::default();
            // SAFETY: valid physical device and out-struct.
            unsafe { instance.get_physical_device_format_properties2(physical, *f, &mut fp) };
            let ok = fp
                .format_properties
                .optimal_tiling_features
                .contains(vk::FormatFeatureFlags::STORAGE_IMAGE);
            (n.to_string(), ok)
        })
        .collect();
    let c = |s: &[std::ffi::c_char]| -> String {
        // SAFETY: Vulkan returns NUL-terminated fixed-size strings.
        unsafe { CStr::from_ptr(s.as_ptr()) }
            .to_string_lossy()
            .into_owned()
    };
    let cv = driver.conformance_version;
    let limits = props.limits;
    // SAFETY: valid physical device of this instance.
    let mem = unsafe { instance.get_physical_device_memory_properties(physical) };
    let device_local_heap_bytes = mem.memory_heaps[..mem.memory_heap_count as usize]
        .iter()
        .filter(|h| h.flags.contains(vk::MemoryHeapFlags::DEVICE_LOCAL))
        .map(|h| h.size)
        .max()
        .unwrap_or(0);
    let info = DeviceInfo {
        name,
        device_type: format!("{:?}", props.device_type),
        api_version: vk_version(props.api_version),
        driver: format!("{} ({})", c(&driver.driver_name), c(&driver.driver_info)),
        conformance_version: format!("{}.{}.{}.{}", cv.major, cv.minor, cv.subminor, cv.patch),
        sub_texel_precision_bits: limits.sub_texel_precision_bits,
        mipmap_precision_bits: limits.mipmap_precision_bits,
        sub_pixel_precision_bits: limits.sub_pixel_precision_bits,
        max_image_dimension_2d: limits.max_image_dimension2_d,
        max_image_dimension_3d: limits.max_image_dimension3_d,
        max_storage_buffer_range: limits.max_storage_buffer_range,
        max_push_constants_size: limits.max_push_constants_size,
        max_compute_shared_memory_size: limits.max_compute_shared_memory_size,
        max_compute_work_group_invocations: limits.max_compute_work_group_invocations,
        max_compute_work_group_count: limits.max_compute_work_group_count,
        max_sampler_anisotropy: if feats.sampler_anisotropy != 0 {
            limits.max_sampler_anisotropy
        } else {
            0.0
        },
        sampler_mirror_clamp_to_edge: f12.sampler_mirror_clamp_to_edge != 0,
        subgroup_size: subgroup.subgroup_size,
        timestamp_period_ns: limits.timestamp_period,
        timestamps: families[queue_family].timestamp_valid_bits > 0,
        shader_int64: feats.shader_int64 != 0,
        shader_float64: feats.shader_float64 != 0,
        buffer_int64_atomics: f12.shader_buffer_int64_atomics != 0,
        storage_image_read_without_format: feats.shader_storage_image_read_without_format != 0,
        storage_image_write_without_format: feats.shader_storage_image_write_without_format != 0,
        storage_image_formats,
        device_local_heap_bytes,
    };
    Ok(Candidate {
        physical,
        queue_family: queue_family as u32,
        info,
    })
}

/// Device-level state. Every GPU object holds an `Arc` of it, so it is destroyed last:
/// the allocator (leak report) first, then the device, then the instance.
pub(crate) struct DeviceShared {
    pub device: ash::Device,
    #[allow(dead_code)]
    pub physical: vk::PhysicalDevice,
    pub queue: Mutex<vk::Queue>,
    pub queue_family: u32,
    pub info: DeviceInfo,
    pub allocator: ManuallyDrop<Mutex<Allocator>>,
    pub debug_utils: Option<debug_utils::Device>,
    /// Dropped last (field order does not matter: `Drop` below is explicit).
    pub instance: ManuallyDrop<InstanceShared>,
}

impl DeviceShared {
    pub fn new(want_validation: bool, device_filter: Option<&str>) -> Result<Self, GpuError> {
        let inst = InstanceShared::new(want_validation)?;
        // SAFETY: a plain query on a live instance.
        let physicals = unsafe { inst.instance.enumerate_physical_devices() }
            .vk("vkEnumeratePhysicalDevices")?;
        let mut rejected = Vec::new();
        let mut chosen = None;
        for p in physicals {
            match describe(&inst.instance, p) {
                Ok(c) => {
                    if let Some(f) = device_filter {
                        if !c.info.name.to_lowercase().contains(&f.to_lowercase()) {
                            let why = format!("{}: name does not contain {f:?}", c.info.name);
                            log::info!("device passed over: {why}");
                            rejected.push(why);
                            continue;
                        }
                    }
                    if chosen.is_none() {
                        chosen = Some(c);
                    } else {
                        log::info!(
                            "device passed over: {}: a device was already chosen",
                            c.info.name
                        );
                    }
                }
                Err(why) => {
                    log::info!("device passed over: {why}");
                    rejected.push(why);
                }
            }
        }
        let Some(cand) = chosen else {
            return Err(GpuError::NoDevice(if rejected.is_empty() {
                "the loader reports no Vulkan device".into()
            } else {
                rejected.join("; ")
            }));
        };
        log::info!("device: {} ({})", cand.info.name, cand.info.driver);

        let priorities = [1.0f32];
        let queue_info = [vk::DeviceQueueCreateInfo::default()
            .queue_family_index(cand.queue_family)
            .queue_priorities(&priorities)];
        let features = vk::PhysicalDeviceFeatures::default()
            .shader_int64(true)
            .shader_float64(cand.info.shader_float64)
            .sampler_anisotropy(cand.info.max_sampler_anisotropy > 0.0)
            .shader_storage_image_write_without_format(
                cand.info.storage_image_write_without_format,
            );
        let mut f12 = vk::PhysicalDeviceVulkan12Features::default()
            .shader_buffer_int64_atomics(true)
            .sampler_mirror_clamp_to_edge(cand.info.sampler_mirror_clamp_to_edge)
            .host_query_reset(false);
        let info = vk::DeviceCreateInfo::default()
            .queue_create_infos(&queue_info)
            .enabled_features(&features)
            .push_next(&mut f12);
        // SAFETY: the features enabled were all reported as supported by `describe`.
        let device = unsafe { inst.instance.create_device(cand.physical, &info, None) }
            .vk("vkCreateDevice")?;
        // SAFETY: family and index 0 were requested above.
        let queue = unsafe { device.get_device_queue(cand.queue_family, 0) };
        let allocator = Allocator::new(&AllocatorCreateDesc {
            instance: inst.instance.clone(),
            device: device.clone(),
            physical_device: cand.physical,
            debug_settings: Default::default(),
            buffer_device_address: false,
            allocation_sizes: Default::default(),
        })
        .map_err(|e| GpuError::Alloc {
            name: "allocator".into(),
            message: e.to_string(),
        })?;
        let debug_utils = inst
            .debug_utils
            .as_ref()
            .map(|_| debug_utils::Device::new(&inst.instance, &device));
        Ok(Self {
            device,
            physical: cand.physical,
            queue: Mutex::new(queue),
            queue_family: cand.queue_family,
            info: cand.info,
            allocator: ManuallyDrop::new(Mutex::new(allocator)),
            debug_utils,
            instance: ManuallyDrop::new(inst),
        })
    }

    /// Gives a Vulkan object a debug name (shown in validation messages and tools).
    pub fn set_name<H: vk::Handle>(&self, handle: H, name: &str) {
        let Some(du) = &self.debug_utils else { return };
        let Ok(cname) = std::ffi::CString::new(name) else {
            return;
        };
        let info = vk::DebugUtilsObjectNameInfoEXT::default()
            .object_handle(handle)
            .object_name(&cname);
        // SAFETY: `handle` is a live object of this device; the name outlives the call.
        let _ = unsafe { du.set_debug_utils_object_name(&info) };
    }
}

impl Drop for DeviceShared {
    fn drop(&mut self) {
        // SAFETY: every object that held an `Arc<DeviceShared>` is gone, so nothing uses the
        // device; the allocator is dropped (freeing its blocks) before the device it came from.
        unsafe {
            let _ = self.device.device_wait_idle();
            let allocator = ManuallyDrop::take(&mut self.allocator)
                .into_inner()
                .unwrap();
            let report = allocator.generate_report();
            if !report.allocations.is_empty() {
                log::error!(
                    "GPU memory leak: {} allocations ({} bytes) still live at shutdown",
                    report.allocations.len(),
                    report.total_allocated_bytes
                );
            }
            drop(allocator);
            self.device.destroy_device(None);
            ManuallyDrop::drop(&mut self.instance);
        }
    }
}
