//! Physical-device selection (with a logged reason for every device passed over), the features
//! texmap requires, the limits it reports, and the logical device with its one compute queue.

use std::ffi::CStr;
use std::mem::ManuallyDrop;
use std::sync::{Mutex, OnceLock};

use ash::{ext::debug_utils, vk};
use gpu_allocator::vulkan::{Allocator, AllocatorCreateDesc};
use serde::Serialize;

use super::instance::InstanceShared;
use super::{GpuError, GpuOptions, LostCause, VkResultExt};

/// One device feature texmap knows: whether the device has it, whether texmap enabled it, and
/// what it is for.
#[derive(Debug, Clone, Serialize)]
pub struct FeatureState {
    /// The Vulkan name (`shaderFloat64`).
    pub name: String,
    /// The device reports it.
    pub supported: bool,
    /// texmap enabled it on the logical device (supported, and not disabled by the caller).
    pub enabled: bool,
    /// texmap refuses a device without it.
    pub required: bool,
    /// What texmap or a shader uses it for.
    pub purpose: String,
}

/// The float-controls properties (`VkPhysicalDeviceFloatControlsProperties`, Vulkan 1.2) that
/// decide whether texmap can pin the rounding mode its bit-exact claims rely on. Arrays are
/// indexed 16, 32, 64-bit.
#[derive(Debug, Clone, Default, Serialize)]
pub struct FloatControls {
    /// `roundingModeIndependence` (`ALL`, `32_BIT_ONLY`, `NONE`).
    pub rounding_mode_independence: String,
    /// `denormBehaviorIndependence`.
    pub denorm_behavior_independence: String,
    /// `shaderRoundingModeRTEFloat{16,32,64}`.
    pub rounding_mode_rte: [bool; 3],
    /// `shaderRoundingModeRTZFloat{16,32,64}`.
    pub rounding_mode_rtz: [bool; 3],
    /// `shaderDenormPreserveFloat{16,32,64}`.
    pub denorm_preserve: [bool; 3],
    /// `shaderDenormFlushToZeroFloat{16,32,64}`.
    pub denorm_flush_to_zero: [bool; 3],
    /// `shaderSignedZeroInfNanPreserveFloat{16,32,64}`.
    pub signed_zero_inf_nan_preserve: [bool; 3],
    /// texmap declares `RoundingModeRTE` for 32-bit floats on every pipeline (it does whenever
    /// `shaderRoundingModeRTEFloat32` is supported).
    pub rte_f32_declared: bool,
    /// Why f32 results round to nearest even on this device, or why texmap cannot promise it.
    pub rounding_note: String,
}

impl FloatControls {
    /// Index of a float width in the arrays (16, 32, 64).
    pub fn width_index(width: u32) -> Option<usize> {
        match width {
            16 => Some(0),
            32 => Some(1),
            64 => Some(2),
            _ => None,
        }
    }
}

/// What the device is and the limits and features that matter to texmap.
#[derive(Debug, Clone, Serialize)]
pub struct DeviceInfo {
    /// `VkPhysicalDeviceProperties::deviceName`.
    pub name: String,
    /// CPU, integrated, discrete, virtual or other.
    pub device_type: String,
    /// Why this device was chosen (its rank among the usable ones, or `--device`).
    pub rank_reason: String,
    /// Vulkan version the device supports.
    pub api_version: String,
    /// Driver name and info (VkPhysicalDeviceDriverProperties).
    pub driver: String,
    /// The driver's raw `VkDriverId` (VkPhysicalDeviceDriverProperties).
    pub driver_id: u32,
    /// `driverID` by name, without its `VK_DRIVER_ID_` prefix (`MESA_LLVMPIPE`,
    /// `GOOGLE_SWIFTSHADER`): which implementation this is, whatever the device is called.
    pub driver_id_name: String,
    /// `VkPhysicalDeviceDriverProperties::driverName` (`llvmpipe`, `SwiftShader driver`).
    pub driver_name: String,
    /// `VkPhysicalDeviceDriverProperties::driverInfo` (the driver's version text; may be empty).
    pub driver_info: String,
    /// `VkPhysicalDeviceProperties::driverVersion`, in the vendor's own encoding.
    pub driver_version: u32,
    /// Vulkan conformance version the driver claims.
    pub conformance_version: String,
    /// Fraction bits of texel weights in the driver's filtering.
    pub sub_texel_precision_bits: u32,
    /// Fraction bits of the mip-level weight.
    pub mipmap_precision_bits: u32,
    /// Fraction bits of rasterised vertex positions.
    pub sub_pixel_precision_bits: u32,
    /// Fraction bits of viewport bounds (`viewportSubPixelBits`).
    pub viewport_sub_pixel_bits: u32,
    /// Largest absolute LOD bias a sampler takes (`maxSamplerLodBias`).
    pub max_sampler_lod_bias: f32,
    /// Largest 2D image side.
    pub max_image_dimension_2d: u32,
    /// Largest 3D image side.
    pub max_image_dimension_3d: u32,
    /// Largest viewport width and height.
    pub max_viewport_dimensions: [u32; 2],
    /// The range viewport corners must lie in.
    pub viewport_bounds_range: [f32; 2],
    /// Largest framebuffer width and height.
    pub max_framebuffer_size: [u32; 2],
    /// Largest storage-buffer binding in bytes.
    pub max_storage_buffer_range: u32,
    /// Largest uniform-buffer binding in bytes.
    pub max_uniform_buffer_range: u32,
    /// Alignment of a storage-buffer binding's offset.
    pub min_storage_buffer_offset_alignment: u64,
    /// Alignment of a uniform-buffer binding's offset.
    pub min_uniform_buffer_offset_alignment: u64,
    /// Bytes of push constants.
    pub max_push_constants_size: u32,
    /// Shared (workgroup) memory in bytes.
    pub max_compute_shared_memory_size: u32,
    /// Invocations per workgroup.
    pub max_compute_work_group_invocations: u32,
    /// Workgroup size per axis (`local_size`).
    pub max_compute_work_group_size: [u32; 3],
    /// Workgroups per dispatch, per axis.
    pub max_compute_work_group_count: [u32; 3],
    /// `VK_SAMPLER_ADDRESS_MODE_MIRROR_CLAMP_TO_EDGE` (samplerMirrorClampToEdge), enabled when present.
    pub sampler_mirror_clamp_to_edge: bool,
    /// Largest sampler anisotropy (0 when anisotropic filtering is unsupported or disabled).
    pub max_sampler_anisotropy: f32,
    /// `maxSamplerAnisotropy` as the device reports it, whether or not the feature is enabled.
    pub max_sampler_anisotropy_limit: f32,
    /// Subgroup size.
    pub subgroup_size: u32,
    /// Subgroup operations available in compute shaders (`VkSubgroupFeatureFlags`, 0 when the
    /// compute stage has none).
    pub subgroup_operations: u32,
    /// Nanoseconds per timestamp tick.
    pub timestamp_period_ns: f32,
    /// Whether the compute queue has timestamps.
    pub timestamps: bool,
    /// Valid bits of the compute queue's timestamps (`timestampValidBits`; 0 for none).
    pub timestamp_valid_bits: u32,
    /// 64-bit integers in shaders (enabled when present: the `INT64=1` shader variants, else
    /// their 32-bit twins; [`DeviceInfo::int64_defines`]).
    pub shader_int64: bool,
    /// 64-bit floats in shaders (enabled when present).
    pub shader_float64: bool,
    /// 64-bit atomics on storage buffers (enabled when present).
    pub buffer_int64_atomics: bool,
    /// Storage-image reads without a format qualifier.
    pub storage_image_read_without_format: bool,
    /// Storage-image writes without a format qualifier.
    pub storage_image_write_without_format: bool,
    /// Which formats of interest work as storage images.
    pub storage_image_formats: Vec<(String, bool)>,
    /// Every feature texmap knows, supported and enabled or not.
    pub features: Vec<FeatureState>,
    /// Rounding, denormal and signed-zero controls.
    pub float_controls: FloatControls,
    /// Bytes of the largest device-local memory heap (what one run may allocate at most).
    pub device_local_heap_bytes: u64,
}

impl DeviceInfo {
    /// The device side of a memory check ([`crate::budget::Estimate::check`]): the largest
    /// device-local heap (unbounded when the driver reports none), and whether device memory is
    /// host memory (a CPU device such as lavapipe).
    pub fn memory_side(&self) -> (u64, bool) {
        let heap = if self.device_local_heap_bytes == 0 {
            u64::MAX
        } else {
            self.device_local_heap_bytes
        };
        (heap, self.device_type.eq_ignore_ascii_case("cpu"))
    }
}

impl DeviceInfo {
    /// Whether feature `name` (Vulkan spelling) is enabled on the device.
    pub fn feature_enabled(&self, name: &str) -> bool {
        self.features.iter().any(|f| f.name == name && f.enabled)
    }

    /// The state of feature `name`, if texmap knows it.
    pub fn feature(&self, name: &str) -> Option<&FeatureState> {
        self.features.iter().find(|f| f.name == name)
    }

    /// Which 64-bit integer variant of the shaders runs here: `INT64` with `shaderInt64`
    /// enabled, `INT64_ATOMICS` with `shaderBufferInt64Atomics` as well.
    pub fn int64_variant(&self) -> Int64Variant {
        let int64 = self.shader_int64;
        Int64Variant {
            int64,
            atomics: int64 && self.buffer_int64_atomics,
        }
    }

    /// The defines [`crate::gpu::Gpu::kernel`] adds to every compute shader
    /// (shaders/common/int64.glsl): [`Int64Variant::defines`] of [`Self::int64_variant`].
    pub fn int64_defines(&self) -> Vec<(String, String)> {
        self.int64_variant().defines()
    }

    /// The side of the square 2D workgroups (`LOCAL_SIDE_2D`, procedural.comp) on this device:
    /// 16 (256 invocations) where that fits `maxComputeWorkGroupInvocations` and
    /// `maxComputeWorkGroupSize`, else the largest power of two that does (8 at Vulkan's
    /// minimum of 128). Each invocation computes its own texel, so the side changes no result.
    pub fn local_side_2d(&self) -> u32 {
        let fits = |s: u32| {
            s * s <= self.max_compute_work_group_invocations
                && s <= self.max_compute_work_group_size[0]
                && s <= self.max_compute_work_group_size[1]
        };
        [16, 8, 4, 2, 1].into_iter().find(|&s| fits(s)).unwrap_or(1)
    }

    /// The workgroup defines [`crate::gpu::Gpu::kernel`] adds to every compute shader, chosen
    /// from this device's limits: `LOCAL_SIDE_2D` ([`Self::local_side_2d`]).
    pub fn workgroup_defines(&self) -> Vec<(String, String)> {
        vec![(LOCAL_SIDE_2D.to_string(), self.local_side_2d().to_string())]
    }
}

/// The define naming the side of the square 2D workgroups ([`DeviceInfo::local_side_2d`]).
pub const LOCAL_SIDE_2D: &str = "LOCAL_SIDE_2D";

/// The 64-bit integer variant of the shaders (shaders/common/int64.glsl). Every variant gives the
/// same results, bit for bit; the 64-bit ones are the default where the device has the features
/// (faster on lavapipe).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct Int64Variant {
    /// `INT64=1`: `int64_t`/`uint64_t` in shaders (needs `shaderInt64`); else pairs of 32-bit
    /// words.
    pub int64: bool,
    /// `INT64_ATOMICS=1`: 64-bit buffer atomics (needs `shaderInt64` and
    /// `shaderBufferInt64Atomics`); else the rasterizer's two 32-bit atomic passes.
    pub atomics: bool,
}

impl Int64Variant {
    /// Every feature on (the default of a shader compiled without defines).
    pub const WIDE: Int64Variant = Int64Variant {
        int64: true,
        atomics: true,
    };
    /// No 64-bit feature needed.
    pub const NARROW: Int64Variant = Int64Variant {
        int64: false,
        atomics: false,
    };
    /// The names of the defines this variant sets.
    pub const DEFINE_NAMES: [&'static str; 2] = ["INT64", "INT64_ATOMICS"];

    /// `INT64=0/1`, `INT64_ATOMICS=0/1`.
    pub fn defines(self) -> Vec<(String, String)> {
        let b = |on: bool| if on { "1" } else { "0" }.to_string();
        vec![
            ("INT64".into(), b(self.int64)),
            ("INT64_ATOMICS".into(), b(self.atomics)),
        ]
    }

    /// Whether a device whose shaders run `device` can run this variant too (a 32-bit one runs
    /// anywhere).
    pub fn runs_on(self, device: Int64Variant) -> bool {
        (!self.int64 || device.int64) && (!self.atomics || device.atomics)
    }
}

/// Features texmap needs from every device, by their Vulkan names: none. Where the shaders use
/// 64-bit integers (`shaderInt64`, `shaderBufferInt64Atomics`) a 32-bit variant gives the same
/// results on a device without them ([`Int64Variant`]).
pub const REQUIRED_FEATURES: &[&str] = &[];

/// The features of 64-bit integers in shaders: a device without them (or with them disabled,
/// `TEXMAP_DISABLE_FEATURES=shaderInt64,shaderBufferInt64Atomics,shaderSharedInt64Atomics`)
/// runs the 32-bit variants ([`Int64Variant::NARROW`]).
pub const INT64_FEATURES: [&str; 3] = [
    "shaderInt64",
    "shaderBufferInt64Atomics",
    "shaderSharedInt64Atomics",
];

/// Every feature texmap knows (and enables when present and not disabled), with its purpose.
const KNOWN_FEATURES: &[(&str, &str)] = &[
    (
        "shaderInt64",
        "uint64_t in shaders (the INT64=1 variants: packed RGBA8 pixel pairs, the rasterizer's \
         edge functions, wide mip sums; else 32-bit words, the same results)",
    ),
    (
        "shaderFloat64",
        "double in shaders (SPIR-V Float64); no hot path needs it",
    ),
    ("shaderInt16", "int16_t in shaders (SPIR-V Int16)"),
    ("shaderInt8", "int8_t in shaders (SPIR-V Int8)"),
    ("shaderFloat16", "float16_t in shaders (SPIR-V Float16)"),
    (
        "shaderBufferInt64Atomics",
        "64-bit atomics on storage buffers (the rasterizer's one-pass depth | record key; else \
         two 32-bit atomic passes, the same results)",
    ),
    (
        "shaderSharedInt64Atomics",
        "64-bit atomics on shared memory",
    ),
    (
        "samplerAnisotropy",
        "anisotropic filtering in the driver's VkSampler",
    ),
    (
        "samplerMirrorClampToEdge",
        "MIRROR_CLAMP_TO_EDGE in the driver's VkSampler",
    ),
    (
        "shaderStorageImageReadWithoutFormat",
        "storage-image reads without a format qualifier",
    ),
    (
        "shaderStorageImageWriteWithoutFormat",
        "storage-image writes without a format qualifier",
    ),
    (
        "shaderStorageImageExtendedFormats",
        "storage images of the extended formats",
    ),
    (
        "shaderImageGatherExtended",
        "textureGatherOffset and its kin",
    ),
    (
        "shaderStorageImageMultisample",
        "multisampled storage images",
    ),
    ("imageCubeArray", "cube-map arrays"),
    ("shaderResourceMinLod", "textureClamp (SPIR-V MinLod)"),
    ("shaderResourceResidency", "sparse residency queries"),
    (
        "shaderUniformBufferArrayDynamicIndexing",
        "dynamically indexed uniform-buffer arrays",
    ),
    (
        "shaderSampledImageArrayDynamicIndexing",
        "dynamically indexed sampled-image arrays",
    ),
    (
        "shaderStorageBufferArrayDynamicIndexing",
        "dynamically indexed storage-buffer arrays",
    ),
    (
        "shaderStorageImageArrayDynamicIndexing",
        "dynamically indexed storage-image arrays",
    ),
    (
        "storageBuffer16BitAccess",
        "16-bit values in storage buffers",
    ),
    (
        "uniformAndStorageBuffer16BitAccess",
        "16-bit values in uniform buffers",
    ),
    ("storagePushConstant16", "16-bit push constants"),
    ("storageBuffer8BitAccess", "8-bit values in storage buffers"),
    (
        "uniformAndStorageBuffer8BitAccess",
        "8-bit values in uniform buffers",
    ),
    ("storagePushConstant8", "8-bit push constants"),
    (
        "variablePointersStorageBuffer",
        "variable pointers to storage buffers",
    ),
    ("variablePointers", "variable pointers"),
    ("runtimeDescriptorArray", "unsized descriptor arrays"),
    ("vulkanMemoryModel", "the Vulkan memory model"),
    (
        "vulkanMemoryModelDeviceScope",
        "device-scope memory-model operations",
    ),
];

/// The three feature structures texmap queries and enables, unchained (their `p_next` is only
/// set for the duration of a call).
#[derive(Clone, Copy, Default)]
struct FeatureBits {
    core: vk::PhysicalDeviceFeatures,
    v11: vk::PhysicalDeviceVulkan11Features<'static>,
    v12: vk::PhysicalDeviceVulkan12Features<'static>,
}

impl FeatureBits {
    /// The flag of feature `name`, `None` for a name texmap does not know.
    fn flag(&mut self, name: &str) -> Option<&mut vk::Bool32> {
        let (c, v11, v12) = (&mut self.core, &mut self.v11, &mut self.v12);
        Some(match name {
            "shaderInt64" => &mut c.shader_int64,
            "shaderFloat64" => &mut c.shader_float64,
            "shaderInt16" => &mut c.shader_int16,
            "samplerAnisotropy" => &mut c.sampler_anisotropy,
            "shaderStorageImageReadWithoutFormat" => {
                &mut c.shader_storage_image_read_without_format
            }
            "shaderStorageImageWriteWithoutFormat" => {
                &mut c.shader_storage_image_write_without_format
            }
            "shaderStorageImageExtendedFormats" => &mut c.shader_storage_image_extended_formats,
            "shaderImageGatherExtended" => &mut c.shader_image_gather_extended,
            "shaderStorageImageMultisample" => &mut c.shader_storage_image_multisample,
            "imageCubeArray" => &mut c.image_cube_array,
            "shaderResourceMinLod" => &mut c.shader_resource_min_lod,
            "shaderResourceResidency" => &mut c.shader_resource_residency,
            "shaderUniformBufferArrayDynamicIndexing" => {
                &mut c.shader_uniform_buffer_array_dynamic_indexing
            }
            "shaderSampledImageArrayDynamicIndexing" => {
                &mut c.shader_sampled_image_array_dynamic_indexing
            }
            "shaderStorageBufferArrayDynamicIndexing" => {
                &mut c.shader_storage_buffer_array_dynamic_indexing
            }
            "shaderStorageImageArrayDynamicIndexing" => {
                &mut c.shader_storage_image_array_dynamic_indexing
            }
            "storageBuffer16BitAccess" => &mut v11.storage_buffer16_bit_access,
            "uniformAndStorageBuffer16BitAccess" => {
                &mut v11.uniform_and_storage_buffer16_bit_access
            }
            "storagePushConstant16" => &mut v11.storage_push_constant16,
            "variablePointersStorageBuffer" => &mut v11.variable_pointers_storage_buffer,
            "variablePointers" => &mut v11.variable_pointers,
            "shaderInt8" => &mut v12.shader_int8,
            "shaderFloat16" => &mut v12.shader_float16,
            "shaderBufferInt64Atomics" => &mut v12.shader_buffer_int64_atomics,
            "shaderSharedInt64Atomics" => &mut v12.shader_shared_int64_atomics,
            "samplerMirrorClampToEdge" => &mut v12.sampler_mirror_clamp_to_edge,
            "storageBuffer8BitAccess" => &mut v12.storage_buffer8_bit_access,
            "uniformAndStorageBuffer8BitAccess" => &mut v12.uniform_and_storage_buffer8_bit_access,
            "storagePushConstant8" => &mut v12.storage_push_constant8,
            "runtimeDescriptorArray" => &mut v12.runtime_descriptor_array,
            "vulkanMemoryModel" => &mut v12.vulkan_memory_model,
            "vulkanMemoryModelDeviceScope" => &mut v12.vulkan_memory_model_device_scope,
            _ => return None,
        })
    }

    fn has(&self, name: &str) -> bool {
        let mut copy = *self;
        copy.flag(name).is_some_and(|f| *f != 0)
    }
}

/// Checks the caller's list of features to disable: each must be known and optional.
pub(super) fn check_disabled(names: &[String]) -> Result<(), GpuError> {
    for n in names {
        if REQUIRED_FEATURES.contains(&n.as_str()) {
            return Err(GpuError::Invalid(format!(
                "feature {n} cannot be disabled: texmap requires it"
            )));
        }
        if !KNOWN_FEATURES.iter().any(|(k, _)| k == n) {
            let known: Vec<&str> = KNOWN_FEATURES.iter().map(|(k, _)| *k).collect();
            return Err(GpuError::Invalid(format!(
                "unknown feature {n:?} to disable; known features: {}",
                known.join(", ")
            )));
        }
    }
    Ok(())
}

/// Rank of a device type: the higher, the more preferred (discrete > integrated > virtual >
/// CPU > other).
pub(crate) fn type_rank(t: vk::PhysicalDeviceType) -> u32 {
    match t {
        vk::PhysicalDeviceType::DISCRETE_GPU => 4,
        vk::PhysicalDeviceType::INTEGRATED_GPU => 3,
        vk::PhysicalDeviceType::VIRTUAL_GPU => 2,
        vk::PhysicalDeviceType::CPU => 1,
        _ => 0,
    }
}

fn type_name(t: vk::PhysicalDeviceType) -> &'static str {
    match t {
        vk::PhysicalDeviceType::DISCRETE_GPU => "discrete GPU",
        vk::PhysicalDeviceType::INTEGRATED_GPU => "integrated GPU",
        vk::PhysicalDeviceType::VIRTUAL_GPU => "virtual GPU",
        vk::PhysicalDeviceType::CPU => "CPU",
        _ => "other device",
    }
}

/// What selection knows of one enumerated device.
#[derive(Debug, Clone)]
pub(crate) struct DeviceKey {
    /// `deviceName`.
    pub name: String,
    /// `driverName` (empty when unknown).
    pub driver_name: String,
    /// The raw `driverID` (0 when unknown).
    pub driver_id: u32,
    /// `driverID` without its prefix (`MESA_LLVMPIPE`; empty when unknown).
    pub driver_id_name: String,
    /// The device type.
    pub device_type: vk::PhysicalDeviceType,
    /// Why texmap cannot use it; `None` for a usable device.
    pub refused: Option<String>,
}

/// The device a run uses: its index in enumeration order, why, and why each other usable
/// device was passed over.
#[derive(Debug, Clone)]
pub(crate) struct Choice {
    pub index: usize,
    pub reason: String,
    pub passed: Vec<String>,
}

/// Rank of a driver among devices of one type: lavapipe first, since texmap's baselines
/// (tools/lavapipe-expectations.txt) and tolerances were measured on it, so a second CPU
/// driver (SwiftShader) never becomes the default by enumeration order.
fn driver_rank(driver_id_name: &str) -> u32 {
    u32::from(driver_id_name == "MESA_LLVMPIPE")
}

/// One device of a listing, for messages: `#0 llvmpipe (LLVM 15.0.6, 256 bits) [llvmpipe]`,
/// with why it is unusable.
pub(crate) fn key_line(i: usize, k: &DeviceKey) -> String {
    let mut s = format!("#{i} {}", k.name);
    if !k.driver_name.is_empty() {
        s.push_str(&format!(" [driver {}]", k.driver_name));
    }
    if let Some(why) = &k.refused {
        s.push_str(&format!(" (unusable: {why})"));
    }
    s
}

fn key_list(keys: &[DeviceKey]) -> String {
    if keys.is_empty() {
        return "none".into();
    }
    keys.iter()
        .enumerate()
        .map(|(i, k)| key_line(i, k))
        .collect::<Vec<_>>()
        .join("; ")
}

/// Picks the device a run uses among every enumerated one. Without `filter`, the best usable
/// device by [`choose_device`]'s ranking. With one, the device whose name or driver name
/// contains it (case-insensitive), the one whose name or driver name equals it when several
/// contain it, or device `#N` of the enumeration: no such device, or several, is
/// [`GpuError::DeviceChoice`] (bad usage) listing every device; a match texmap cannot use is
/// [`GpuError::Unusable`] with why.
pub(crate) fn select_device(keys: &[DeviceKey], filter: Option<&str>) -> Result<Choice, GpuError> {
    let Some(f) = filter else {
        return select_default(keys);
    };
    let lower = f.to_lowercase();
    let (matched, how) = matching(keys, f, &lower);
    match matched.as_slice() {
        [] => Err(GpuError::DeviceChoice(format!(
            "--device {f:?} (TEXMAP_DEVICE) matches no Vulkan device{}; the devices: {}",
            // `all` and lists name several devices, which only a conformance run takes.
            if lower.trim() == "all" || f.contains(',') {
                " (`all` and comma lists are for `texmap conformance`, which runs on each)"
            } else {
                ""
            },
            key_list(keys)
        ))),
        [i] => {
            let k = &keys[*i];
            if let Some(why) = &k.refused {
                return Err(GpuError::Unusable(format!(
                    "--device {f:?} picks {}, which texmap cannot use: {why}",
                    k.name
                )));
            }
            Ok(Choice {
                index: *i,
                reason: format!("--device {f:?} {how}"),
                passed: (0..keys.len())
                    .filter(|j| j != i)
                    .map(|j| format!("{}: not the device --device {f:?} names", keys[j].name))
                    .collect(),
            })
        }
        several => Err(GpuError::DeviceChoice(format!(
            "--device {f:?} (TEXMAP_DEVICE) matches {} devices: {}; give more of the name, the \
             driver name, or #N for device N of `texmap info`",
            several.len(),
            several
                .iter()
                .map(|&i| key_line(i, &keys[i]))
                .collect::<Vec<_>>()
                .join("; ")
        ))),
    }
}

/// [`select_device`] without a filter: the best usable device by [`choose_device`]'s ranking,
/// every refused one passed over with why.
fn select_default(keys: &[DeviceKey]) -> Result<Choice, GpuError> {
    let usable: Vec<usize> = (0..keys.len())
        .filter(|&i| keys[i].refused.is_none())
        .collect();
    let ranked: Vec<(String, vk::PhysicalDeviceType, String)> = usable
        .iter()
        .map(|&i| {
            (
                keys[i].name.clone(),
                keys[i].device_type,
                keys[i].driver_id_name.clone(),
            )
        })
        .collect();
    let Some((best, reason, passed)) = choose_device(&ranked, None) else {
        return Err(GpuError::NoDevice(if keys.is_empty() {
            "the loader reports no Vulkan device".into()
        } else {
            key_list(keys)
        }));
    };
    let mut passed = passed;
    passed.extend(
        keys.iter()
            .filter_map(|k| k.refused.as_ref().map(|w| format!("{}: {w}", k.name))),
    );
    Ok(Choice {
        index: usable[best],
        reason,
        passed,
    })
}

/// The devices `--device f` names (`lower` is `f` in lower case) and how: device `#N`, else
/// every device whose name or driver name contains it, narrowed to the one that equals it when
/// several contain it.
fn matching(keys: &[DeviceKey], f: &str, lower: &str) -> (Vec<usize>, &'static str) {
    let index = f
        .strip_prefix('#')
        .and_then(|n| n.trim().parse::<usize>().ok());
    if let Some(n) = index {
        (
            (n < keys.len()).then_some(n).into_iter().collect(),
            "is its index",
        )
    } else {
        let contains: Vec<usize> = (0..keys.len())
            .filter(|&i| {
                keys[i].name.to_lowercase().contains(lower)
                    || keys[i].driver_name.to_lowercase().contains(lower)
            })
            .collect();
        let exact: Vec<usize> = contains
            .iter()
            .copied()
            .filter(|&i| {
                keys[i].name.eq_ignore_ascii_case(f) || keys[i].driver_name.eq_ignore_ascii_case(f)
            })
            .collect();
        if contains.len() > 1 && exact.len() == 1 {
            (exact, "is its whole name or driver name")
        } else {
            (contains, "is part of its name or driver name")
        }
    }
}

/// Picks among usable devices `(name, type, driver ID)` in enumeration order: the
/// highest-ranked type wins, then lavapipe among devices of one type, then the first
/// enumerated. Returns the index, why it was chosen, and a reason for every device passed
/// over. `filtered` says the list was already narrowed by `--device`.
pub(crate) fn choose_device(
    devices: &[(String, vk::PhysicalDeviceType, String)],
    filtered: Option<&str>,
) -> Option<(usize, String, Vec<String>)> {
    let best = (0..devices.len()).max_by_key(|&i| {
        (
            type_rank(devices[i].1),
            driver_rank(&devices[i].2),
            std::cmp::Reverse(i),
        )
    })?;
    let (best_name, best_type, best_driver) = &devices[best];
    let passed = devices
        .iter()
        .enumerate()
        .filter(|(i, _)| *i != best)
        .map(|(_, (name, t, driver))| {
            if type_rank(*t) < type_rank(*best_type) {
                format!(
                    "{name}: a {} ranks below the {} {best_name}",
                    type_name(*t),
                    type_name(*best_type)
                )
            } else if driver_rank(driver) < driver_rank(best_driver) {
                format!(
                    "{name}: a {} like {best_name}, which is lavapipe, the driver texmap's \
                     baselines are measured on",
                    type_name(*t)
                )
            } else {
                format!(
                    "{name}: a {} like {best_name}, which was enumerated first",
                    type_name(*t)
                )
            }
        })
        .collect();
    let mut reason = format!(
        "the highest-ranked of {} usable device(s): a {} (discrete > integrated > virtual > CPU > \
         other; lavapipe first among equals)",
        devices.len(),
        type_name(*best_type)
    );
    if let Some(f) = filtered {
        reason = format!("--device {f:?} matched it; {reason}");
    }
    Some((best, reason, passed))
}

/// One enumerated device as `texmap info` lists it: what it is, whether texmap can use it, and
/// whether a run picks it.
#[derive(Debug, Clone, Serialize)]
pub struct DeviceEntry {
    /// Position in the loader's enumeration (`--device '#N'` picks it).
    pub index: usize,
    /// `deviceName`.
    pub name: String,
    /// CPU, integrated, discrete, virtual or other.
    pub device_type: String,
    /// Vulkan version the device supports.
    pub api_version: String,
    /// The raw `VkDriverId` (0 when the device is older than Vulkan 1.2).
    pub driver_id: u32,
    /// `driverID` without its prefix (empty when the device is older than Vulkan 1.2).
    pub driver_id_name: String,
    /// `driverName` (empty when the device is older than Vulkan 1.2).
    pub driver_name: String,
    /// Why texmap cannot use it; `None` when it can.
    pub refused: Option<String>,
    /// A run without `--device` picks it.
    pub default: bool,
    /// The run's `--device` (or, without one, the default) picks it.
    pub selected: bool,
    /// Its features and limits (`None` only for a device older than Vulkan 1.2, whose 1.2
    /// properties cannot be asked).
    pub info: Option<DeviceInfo>,
}

impl DeviceEntry {
    /// A short name for reports: the driver's name (the device's when it has none), lower case,
    /// other characters than letters and digits made `-` (`llvmpipe`, `swiftshader-driver`).
    pub fn slug(&self) -> String {
        let base = if self.driver_name.is_empty() {
            &self.name
        } else {
            &self.driver_name
        };
        slug(base)
    }
}

/// `s` in lower case with runs of other characters than ASCII letters and digits made one `-`.
pub fn slug(s: &str) -> String {
    let mut out = String::new();
    for c in s.chars() {
        if c.is_ascii_alphanumeric() {
            out.push(c.to_ascii_lowercase());
        } else if !out.is_empty() && !out.ends_with('-') {
            out.push('-');
        }
    }
    while out.ends_with('-') {
        out.pop();
    }
    if out.is_empty() {
        out.push_str("device");
    }
    out
}

/// A device `describe` refuses, with what it could read of it.
struct Refused {
    key: DeviceKey,
    api_version: String,
    info: Option<DeviceInfo>,
}

/// Describes every device the loader enumerates, in its order.
fn enumerate(
    instance: &ash::Instance,
    disabled: &[String],
) -> Result<Vec<Result<Candidate, Box<Refused>>>, GpuError> {
    // SAFETY: a plain query on a live instance.
    let physicals =
        unsafe { instance.enumerate_physical_devices() }.vk("vkEnumeratePhysicalDevices")?;
    Ok(physicals
        .into_iter()
        .map(|p| describe(instance, p, disabled))
        .collect())
}

fn key_of(r: &Result<Candidate, Box<Refused>>) -> DeviceKey {
    match r {
        Ok(c) => DeviceKey {
            name: c.info.name.clone(),
            driver_name: c.info.driver_name.clone(),
            driver_id: c.info.driver_id,
            driver_id_name: c.info.driver_id_name.clone(),
            device_type: c.device_type,
            refused: None,
        },
        Err(r) => r.key.clone(),
    }
}

/// The features not to enable: the caller's, and `TEXMAP_DISABLE_FEATURES`'s, checked.
fn disabled_features(opts: &GpuOptions) -> Result<Vec<String>, GpuError> {
    let mut disabled = opts.disable_features.clone();
    if let Ok(env) = std::env::var("TEXMAP_DISABLE_FEATURES") {
        disabled.extend(
            env.split(',')
                .map(str::trim)
                .filter(|s| !s.is_empty())
                .map(str::to_string),
        );
    }
    check_disabled(&disabled)?;
    // Checked here, where every open and listing starts; `describe` reads it again.
    workgroup_limit_env()?;
    Ok(disabled)
}

/// `TEXMAP_MAX_WORKGROUP_INVOCATIONS=N`: report at most `N` for `maxComputeWorkGroupInvocations`
/// and each axis of `maxComputeWorkGroupSize`, to try what a device at Vulkan's minimum (128)
/// would do, as `TEXMAP_DISABLE_FEATURES` does for features. Unset or empty: the device's own.
pub fn workgroup_limit_env() -> Result<Option<u32>, GpuError> {
    const VAR: &str = "TEXMAP_MAX_WORKGROUP_INVOCATIONS";
    let Ok(v) = std::env::var(VAR) else {
        return Ok(None);
    };
    if v.trim().is_empty() {
        return Ok(None);
    }
    match v.trim().parse::<u32>() {
        Ok(n) if n >= 1 => Ok(Some(n)),
        _ => Err(GpuError::Invalid(format!(
            "{VAR}={v:?}: expected a number of invocations of at least 1 (e.g. 128, Vulkan's \
             minimum maxComputeWorkGroupInvocations)"
        ))),
    }
}

/// Every device the loader reports, usable or not, with the default and the one `opts.device`
/// picks marked. Opens an instance of its own (without validation: it only asks properties).
pub(super) fn list_devices(opts: &GpuOptions) -> Result<Vec<DeviceEntry>, GpuError> {
    let disabled = disabled_features(opts)?;
    let inst = InstanceShared::new(false)?;
    let described = enumerate(&inst.instance, &disabled)?;
    let keys: Vec<DeviceKey> = described.iter().map(key_of).collect();
    let default = select_device(&keys, None).ok().map(|c| c.index);
    let selected = match opts.device.as_deref() {
        None => default,
        f => select_device(&keys, f).ok().map(|c| c.index),
    };
    Ok(described
        .into_iter()
        .zip(keys)
        .enumerate()
        .map(|(index, (d, key))| {
            let (api_version, info) = match d {
                Ok(c) => (c.info.api_version.clone(), Some(c.info)),
                Err(r) => (r.api_version, r.info),
            };
            DeviceEntry {
                index,
                name: key.name,
                device_type: type_name(key.device_type).to_string(),
                api_version,
                driver_id: key.driver_id,
                driver_id_name: key.driver_id_name,
                driver_name: key.driver_name,
                refused: key.refused,
                default: default == Some(index),
                selected: selected == Some(index),
                info,
            }
        })
        .collect())
}

/// A fixed-size NUL-terminated Vulkan string as text.
fn c_text(s: &[std::ffi::c_char]) -> String {
    // SAFETY: Vulkan fills these arrays with NUL-terminated strings (zeroed when unset).
    unsafe { CStr::from_ptr(s.as_ptr()) }
        .to_string_lossy()
        .into_owned()
}

/// The index of the one device of `entries` that `filter` names (as `--device` matches),
/// usable or not; no such device, or several, is [`GpuError::DeviceChoice`].
pub(super) fn match_device(entries: &[DeviceEntry], filter: &str) -> Result<usize, GpuError> {
    let keys: Vec<DeviceKey> = entries
        .iter()
        .map(|e| DeviceKey {
            name: e.name.clone(),
            driver_name: e.driver_name.clone(),
            driver_id: e.driver_id,
            driver_id_name: e.driver_id_name.clone(),
            device_type: vk::PhysicalDeviceType::OTHER,
            // Matched whether usable or not: the caller reports an unusable one.
            refused: None,
        })
        .collect();
    select_device(&keys, Some(filter)).map(|c| c.index)
}

fn driver_id_name(id: vk::DriverId) -> String {
    // ash prints a known ID by its name without the `VK_DRIVER_ID_` prefix.
    format!("{id:?}")
}

struct Candidate {
    physical: vk::PhysicalDevice,
    queue_family: u32,
    device_type: vk::PhysicalDeviceType,
    bits: FeatureBits,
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

fn independence(i: vk::ShaderFloatControlsIndependence) -> String {
    match i {
        vk::ShaderFloatControlsIndependence::TYPE_32_ONLY => "32_BIT_ONLY".into(),
        vk::ShaderFloatControlsIndependence::ALL => "ALL".into(),
        vk::ShaderFloatControlsIndependence::NONE => "NONE".into(),
        other => format!("{other:?}"),
    }
}

fn float_controls(fc: &vk::PhysicalDeviceFloatControlsProperties<'_>) -> FloatControls {
    let b = |x: vk::Bool32| x != 0;
    let rte32 = b(fc.shader_rounding_mode_rte_float32);
    FloatControls {
        rounding_mode_independence: independence(fc.rounding_mode_independence),
        denorm_behavior_independence: independence(fc.denorm_behavior_independence),
        rounding_mode_rte: [
            b(fc.shader_rounding_mode_rte_float16),
            rte32,
            b(fc.shader_rounding_mode_rte_float64),
        ],
        rounding_mode_rtz: [
            b(fc.shader_rounding_mode_rtz_float16),
            b(fc.shader_rounding_mode_rtz_float32),
            b(fc.shader_rounding_mode_rtz_float64),
        ],
        denorm_preserve: [
            b(fc.shader_denorm_preserve_float16),
            b(fc.shader_denorm_preserve_float32),
            b(fc.shader_denorm_preserve_float64),
        ],
        denorm_flush_to_zero: [
            b(fc.shader_denorm_flush_to_zero_float16),
            b(fc.shader_denorm_flush_to_zero_float32),
            b(fc.shader_denorm_flush_to_zero_float64),
        ],
        signed_zero_inf_nan_preserve: [
            b(fc.shader_signed_zero_inf_nan_preserve_float16),
            b(fc.shader_signed_zero_inf_nan_preserve_float32),
            b(fc.shader_signed_zero_inf_nan_preserve_float64),
        ],
        rte_f32_declared: rte32,
        rounding_note: if rte32 {
            "every pipeline declares RoundingModeRTE for 32-bit floats (shaderRoundingModeRTEFloat32), \
             so f32 add, sub and mul are correctly rounded to nearest even"
                .into()
        } else {
            "shaderRoundingModeRTEFloat32 is not supported: Vulkan requires f32 add, sub and mul to \
             be correctly rounded but leaves the mode to the implementation; bit-exact f32 claims \
             assume the round-to-nearest-even every known GPU and CPU driver uses"
                .into()
        },
    }
}

/// Every known feature the device has enabled, minus the caller's `disabled` list: the bits
/// to enable and each feature's state as `texmap info` lists it.
fn enable_features(
    supported: &FeatureBits,
    disabled: &[String],
) -> (FeatureBits, Vec<FeatureState>) {
    let mut enabled = FeatureBits::default();
    let features = KNOWN_FEATURES
        .iter()
        .map(|(f, purpose)| {
            let has = supported.has(f);
            let on = has && !disabled.iter().any(|d| d == f);
            if on {
                *enabled.flag(f).expect("every known feature has a flag") = vk::TRUE;
            }
            FeatureState {
                name: f.to_string(),
                supported: has,
                enabled: on,
                required: REQUIRED_FEATURES.contains(f),
                purpose: purpose.to_string(),
            }
        })
        .collect();
    (enabled, features)
}

/// Whether each of [`FORMATS_OF_INTEREST`] is a storage image with optimal tiling.
fn storage_image_formats(
    instance: &ash::Instance,
    physical: vk::PhysicalDevice,
) -> Vec<(String, bool)> {
    FORMATS_OF_INTEREST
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
        .collect()
}

/// The largest device-local heap's size (0 where none is marked device-local).
fn device_local_heap_bytes(instance: &ash::Instance, physical: vk::PhysicalDevice) -> u64 {
    // SAFETY: valid physical device of this instance.
    let mem = unsafe { instance.get_physical_device_memory_properties(physical) };
    mem.memory_heaps[..mem.memory_heap_count as usize]
        .iter()
        .filter(|h| h.flags.contains(vk::MemoryHeapFlags::DEVICE_LOCAL))
        .map(|h| h.size)
        .max()
        .unwrap_or(0)
}

/// What [`describe`] reads of a Vulkan 1.2 device in one chained query each: the 1.2 driver,
/// subgroup and float-control properties, the 1.0 properties, the 1.0-1.2 features and the
/// queue families. The chains are cut (`p_next` null) in what is returned: their pointers named
/// this function's locals.
struct Queried {
    driver: vk::PhysicalDeviceDriverProperties<'static>,
    subgroup: vk::PhysicalDeviceSubgroupProperties<'static>,
    fc: vk::PhysicalDeviceFloatControlsProperties<'static>,
    props: vk::PhysicalDeviceProperties,
    supported: FeatureBits,
    families: Vec<vk::QueueFamilyProperties>,
}

fn query(instance: &ash::Instance, physical: vk::PhysicalDevice) -> Queried {
    let mut driver = vk::PhysicalDeviceDriverProperties::default();
    let mut subgroup = vk::PhysicalDeviceSubgroupProperties::default();
    let mut fc = vk::PhysicalDeviceFloatControlsProperties::default();
    let mut props2 = vk::PhysicalDeviceProperties2::default()
        .push_next(&mut driver)
        .push_next(&mut subgroup)
        .push_next(&mut fc);
    let mut f11 = vk::PhysicalDeviceVulkan11Features::default();
    let mut f12 = vk::PhysicalDeviceVulkan12Features::default();
    let mut feats2 = vk::PhysicalDeviceFeatures2::default()
        .push_next(&mut f11)
        .push_next(&mut f12);
    // SAFETY: `physical` came from this instance; the out-structs are properly chained.
    let families = unsafe {
        instance.get_physical_device_properties2(physical, &mut props2);
        instance.get_physical_device_features2(physical, &mut feats2);
        instance.get_physical_device_queue_family_properties(physical)
    };
    let props = props2.properties;
    let mut supported = FeatureBits {
        core: feats2.features,
        v11: f11,
        v12: f12,
    };
    // Unchain: the copies outlive the locals their p_next pointed to.
    supported.v11.p_next = std::ptr::null_mut();
    supported.v12.p_next = std::ptr::null_mut();
    driver.p_next = std::ptr::null_mut();
    subgroup.p_next = std::ptr::null_mut();
    fc.p_next = std::ptr::null_mut();
    Queried {
        driver,
        subgroup,
        fc,
        props,
        supported,
        families,
    }
}

/// One physical device as texmap sees it: a usable candidate with the features it enables, or
/// refused with the reason and whatever of it could be read (so `texmap info` lists it).
fn describe(
    instance: &ash::Instance,
    physical: vk::PhysicalDevice,
    disabled: &[String],
) -> Result<Candidate, Box<Refused>> {
    // SAFETY: `physical` came from this instance. Vulkan 1.0 properties first: the 1.2
    // structures below may only be asked of a 1.2 device.
    let props10 = unsafe { instance.get_physical_device_properties(physical) };
    let name = props10
        .device_name_as_c_str()
        .map(|c| c.to_string_lossy().into_owned())
        .unwrap_or_default();
    if props10.api_version < vk::API_VERSION_1_2 {
        return Err(refusal(
            &name,
            &props10,
            &vk::PhysicalDeviceDriverProperties::default(),
            format!("Vulkan {} < 1.2", vk_version(props10.api_version)),
            None,
        ));
    }
    let q = query(instance, physical);
    let Some(queue_family) = q
        .families
        .iter()
        .position(|f| f.queue_flags.contains(vk::QueueFlags::COMPUTE))
    else {
        return Err(refusal(
            &name,
            &props10,
            &q.driver,
            "no compute queue".into(),
            None,
        ));
    };
    let missing: Vec<&str> = REQUIRED_FEATURES
        .iter()
        .copied()
        .filter(|f| !q.supported.has(f))
        .collect();
    // Refused after its features and limits are read, so that `texmap info` can list them.
    let refused =
        (!missing.is_empty()).then(|| format!("missing required features {}", missing.join(", ")));
    let (enabled, features) = enable_features(&q.supported, disabled);
    let info = device_info(
        instance,
        physical,
        &name,
        &q,
        queue_family,
        &enabled,
        features,
    );
    if let Some(why) = refused {
        return Err(refusal(&name, &props10, &q.driver, why, Some(info)));
    }
    Ok(Candidate {
        physical,
        queue_family: queue_family as u32,
        device_type: q.props.device_type,
        bits: enabled,
        info,
    })
}

/// Device `name` (1.0 properties `props10`, 1.2 driver properties `driver`: the defaults for a
/// device older than 1.2) refused for `why`, with what could be read of it.
fn refusal(
    name: &str,
    props10: &vk::PhysicalDeviceProperties,
    driver: &vk::PhysicalDeviceDriverProperties,
    why: String,
    info: Option<DeviceInfo>,
) -> Box<Refused> {
    // Boxed: a refusal carries the whole DeviceInfo, many times a Candidate's handle.
    Box::new(Refused {
        key: DeviceKey {
            name: name.to_string(),
            driver_name: c_text(&driver.driver_name),
            driver_id: driver.driver_id.as_raw() as u32,
            driver_id_name: if driver.driver_id.as_raw() == 0 {
                String::new()
            } else {
                driver_id_name(driver.driver_id)
            },
            device_type: props10.device_type,
            refused: Some(why),
        },
        api_version: vk_version(props10.api_version),
        info,
    })
}

/// What `texmap info` lists of device `name`, from its query `q`: the driver, the limits (the
/// workgroup ones capped by `TEXMAP_MAX_WORKGROUP_INVOCATIONS`), the `enabled` features and
/// every known feature's state (`features`), the storage-image formats and the largest
/// device-local heap. `queue_family` is the compute queue's.
fn device_info(
    instance: &ash::Instance,
    physical: vk::PhysicalDevice,
    name: &str,
    q: &Queried,
    queue_family: usize,
    enabled: &FeatureBits,
    features: Vec<FeatureState>,
) -> DeviceInfo {
    let storage_image_formats = storage_image_formats(instance, physical);
    let c = c_text;
    let (driver, props, subgroup) = (&q.driver, &q.props, &q.subgroup);
    let cv = driver.conformance_version;
    let limits = props.limits;
    let on = |f: &str| enabled.has(f);
    // Validated before any device is described (`disabled_features`).
    let wg_limit = workgroup_limit_env().ok().flatten();
    let wg_cap = |x: u32| wg_limit.map_or(x, |n| x.min(n));
    let subgroup_operations = if subgroup
        .supported_stages
        .contains(vk::ShaderStageFlags::COMPUTE)
    {
        subgroup.supported_operations.as_raw()
    } else {
        0
    };
    let device_local_heap_bytes = device_local_heap_bytes(instance, physical);
    let family = &q.families[queue_family];
    DeviceInfo {
        name: name.to_string(),
        device_type: format!("{:?}", props.device_type),
        rank_reason: String::new(),
        api_version: vk_version(props.api_version),
        driver: format!("{} ({})", c(&driver.driver_name), c(&driver.driver_info)),
        driver_id: driver.driver_id.as_raw() as u32,
        driver_id_name: driver_id_name(driver.driver_id),
        driver_name: c(&driver.driver_name),
        driver_info: c(&driver.driver_info),
        driver_version: props.driver_version,
        conformance_version: format!("{}.{}.{}.{}", cv.major, cv.minor, cv.subminor, cv.patch),
        sub_texel_precision_bits: limits.sub_texel_precision_bits,
        mipmap_precision_bits: limits.mipmap_precision_bits,
        sub_pixel_precision_bits: limits.sub_pixel_precision_bits,
        viewport_sub_pixel_bits: limits.viewport_sub_pixel_bits,
        max_sampler_lod_bias: limits.max_sampler_lod_bias,
        max_sampler_anisotropy_limit: limits.max_sampler_anisotropy,
        max_image_dimension_2d: limits.max_image_dimension2_d,
        max_image_dimension_3d: limits.max_image_dimension3_d,
        max_viewport_dimensions: limits.max_viewport_dimensions,
        viewport_bounds_range: limits.viewport_bounds_range,
        max_framebuffer_size: [limits.max_framebuffer_width, limits.max_framebuffer_height],
        max_storage_buffer_range: limits.max_storage_buffer_range,
        max_uniform_buffer_range: limits.max_uniform_buffer_range,
        min_storage_buffer_offset_alignment: limits.min_storage_buffer_offset_alignment,
        min_uniform_buffer_offset_alignment: limits.min_uniform_buffer_offset_alignment,
        max_push_constants_size: limits.max_push_constants_size,
        max_compute_shared_memory_size: limits.max_compute_shared_memory_size,
        max_compute_work_group_invocations: wg_cap(limits.max_compute_work_group_invocations),
        max_compute_work_group_size: limits.max_compute_work_group_size.map(wg_cap),
        max_compute_work_group_count: limits.max_compute_work_group_count,
        max_sampler_anisotropy: if on("samplerAnisotropy") {
            limits.max_sampler_anisotropy
        } else {
            0.0
        },
        sampler_mirror_clamp_to_edge: on("samplerMirrorClampToEdge"),
        subgroup_size: subgroup.subgroup_size,
        subgroup_operations,
        timestamp_period_ns: limits.timestamp_period,
        timestamps: family.timestamp_valid_bits > 0,
        timestamp_valid_bits: family.timestamp_valid_bits,
        shader_int64: on("shaderInt64"),
        shader_float64: on("shaderFloat64"),
        buffer_int64_atomics: on("shaderBufferInt64Atomics"),
        storage_image_read_without_format: on("shaderStorageImageReadWithoutFormat"),
        storage_image_write_without_format: on("shaderStorageImageWriteWithoutFormat"),
        storage_image_formats,
        features,
        float_controls: float_controls(&q.fc),
        device_local_heap_bytes,
    }
}

/// Device-level state. Every GPU object holds an `Arc` of it, so it is destroyed last:
/// the allocator (leak report) first, then the device, then the instance. Once the device is
/// lost (a fence timeout or `VK_ERROR_DEVICE_LOST`), nothing is destroyed any more.
pub(crate) struct DeviceShared {
    pub device: ash::Device,
    #[allow(dead_code)]
    pub physical: vk::PhysicalDevice,
    pub queue: Mutex<vk::Queue>,
    pub queue_family: u32,
    pub info: DeviceInfo,
    pub allocator: ManuallyDrop<Mutex<Allocator>>,
    pub debug_utils: Option<debug_utils::Device>,
    /// Set once, when a submission times out or the device reports `VK_ERROR_DEVICE_LOST`:
    /// from then on no work is submitted, no per-dispatch state is reset, and every drop of a
    /// GPU object leaks it (the GPU may still be using it), as wgpu-hal does on device loss.
    lost: OnceLock<LostCause>,
    /// Dropped last (field order does not matter: `Drop` below is explicit).
    pub instance: ManuallyDrop<InstanceShared>,
}

impl DeviceShared {
    pub fn new(opts: &GpuOptions) -> Result<Self, GpuError> {
        let disabled = disabled_features(opts)?;
        let device_filter = opts.device.as_deref();
        let inst = InstanceShared::new(opts.validation)?;
        let mut described = enumerate(&inst.instance, &disabled)?;
        let keys: Vec<DeviceKey> = described.iter().map(key_of).collect();
        let choice = select_device(&keys, device_filter)?;
        for why in &choice.passed {
            log::info!("device passed over: {why}");
        }
        let Ok(mut cand) = described.swap_remove(choice.index) else {
            unreachable!("select_device picks only usable devices");
        };
        cand.info.rank_reason = choice.reason;
        log::info!(
            "device: {} ({}): {}",
            cand.info.name,
            cand.info.driver,
            cand.info.rank_reason
        );

        let priorities = [1.0f32];
        let queue_info = [vk::DeviceQueueCreateInfo::default()
            .queue_family_index(cand.queue_family)
            .queue_priorities(&priorities)];
        let FeatureBits {
            core,
            mut v11,
            mut v12,
        } = cand.bits;
        let info = vk::DeviceCreateInfo::default()
            .queue_create_infos(&queue_info)
            .enabled_features(&core)
            .push_next(&mut v11)
            .push_next(&mut v12);
        // SAFETY: only features `describe` saw reported as supported are enabled.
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
            lost: OnceLock::new(),
            instance: ManuallyDrop::new(inst),
        })
    }

    /// Marks the device lost (the first cause is kept). From now on every GPU object leaks.
    pub fn mark_lost(&self, cause: LostCause) {
        if self.lost.set(cause).is_ok() {
            log::error!(
                "{}: the device is lost ({}); GPU objects are leaked from now on",
                self.info.name,
                self.lost.get().unwrap()
            );
        }
    }

    /// Whether the device is lost; a `Drop` that sees `true` must not call Vulkan.
    pub fn is_lost(&self) -> bool {
        self.lost.get().is_some()
    }

    /// `Err(GpuError::Lost)` once the device is lost: called before anything touches state a
    /// lost submission may still use (command buffers, descriptor pools).
    pub fn check_alive(&self) -> Result<(), GpuError> {
        match self.lost.get() {
            Some(cause) => Err(GpuError::Lost {
                cause: cause.clone(),
            }),
            None => Ok(()),
        }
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
        if !self.is_lost() {
            // SAFETY: the device is live; waiting has no other effect.
            if let Err(vk::Result::ERROR_DEVICE_LOST) = unsafe { self.device.device_wait_idle() } {
                self.mark_lost(LostCause::DeviceLost {
                    what: "shutdown".into(),
                    call: "vkDeviceWaitIdle",
                });
            }
        }
        if self.is_lost() {
            // The GPU may still run a lost submission: leak the allocator's memory blocks, the
            // device and the instance (with the messenger and its sink) rather than free them.
            return;
        }
        // SAFETY: every object that held an `Arc<DeviceShared>` is gone, so nothing uses the
        // device; the allocator is dropped (freeing its blocks) before the device it came from.
        unsafe {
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

#[cfg(test)]
mod tests {
    use super::*;
    use vk::PhysicalDeviceType as T;

    fn devices(list: &[(&str, T)]) -> Vec<(String, T, String)> {
        list.iter()
            .map(|(n, t)| (n.to_string(), *t, String::new()))
            .collect()
    }

    #[test]
    fn discrete_beats_integrated_beats_virtual_beats_cpu() {
        let d = devices(&[
            ("llvmpipe", T::CPU),
            ("virtio", T::VIRTUAL_GPU),
            ("Intel UHD", T::INTEGRATED_GPU),
            ("GeForce", T::DISCRETE_GPU),
            ("odd", T::OTHER),
        ]);
        let (best, reason, passed) = choose_device(&d, None).unwrap();
        assert_eq!(d[best].0, "GeForce");
        assert!(
            reason.contains("discrete GPU") && reason.contains("5 usable"),
            "{reason}"
        );
        assert_eq!(passed.len(), 4);
        assert!(
            passed.iter().all(|p| p.contains("ranks below")),
            "{passed:?}"
        );
        // Without the discrete one, the integrated wins; then the virtual; then the CPU.
        let (best, ..) = choose_device(&d[..3], None).unwrap();
        assert_eq!(d[best].0, "Intel UHD");
        let (best, ..) = choose_device(&d[..2], None).unwrap();
        assert_eq!(d[best].0, "virtio");
        let (best, ..) = choose_device(&[d[4].clone(), d[0].clone()], None).unwrap();
        assert_eq!(best, 1, "a CPU beats an 'other' device");
    }

    #[test]
    fn equal_ranks_keep_enumeration_order_and_the_filter_is_named() {
        let d = devices(&[("first", T::CPU), ("second", T::CPU)]);
        let (best, reason, passed) = choose_device(&d, Some("f")).unwrap();
        assert_eq!(best, 0);
        assert!(reason.starts_with("--device \"f\""), "{reason}");
        assert!(passed[0].contains("enumerated first"), "{passed:?}");
        assert!(choose_device(&[], None).is_none());
    }

    /// The two CPU drivers of this machine as the loader enumerates them (SwiftShader first).
    fn two_cpus(swiftshader_refused: bool) -> Vec<DeviceKey> {
        vec![
            DeviceKey {
                name: "SwiftShader Device (Subzero)".into(),
                driver_name: "SwiftShader driver".into(),
                driver_id: vk::DriverId::GOOGLE_SWIFTSHADER.as_raw() as u32,
                driver_id_name: "GOOGLE_SWIFTSHADER".into(),
                device_type: T::CPU,
                refused: swiftshader_refused
                    .then(|| "missing required features shaderInt64".into()),
            },
            DeviceKey {
                name: "llvmpipe (LLVM 15.0.6, 256 bits)".into(),
                driver_name: "llvmpipe".into(),
                driver_id: vk::DriverId::MESA_LLVMPIPE.as_raw() as u32,
                driver_id_name: "MESA_LLVMPIPE".into(),
                device_type: T::CPU,
                refused: None,
            },
        ]
    }

    #[test]
    fn lavapipe_stays_the_default_beside_a_usable_swiftshader_enumerated_first() {
        for refused in [false, true] {
            let keys = two_cpus(refused);
            let c = select_device(&keys, None).unwrap();
            assert_eq!(c.index, 1, "lavapipe, SwiftShader refused: {refused}");
            assert_eq!(c.passed.len(), 1, "{:?}", c.passed);
            let why = &c.passed[0];
            assert!(
                why.contains("SwiftShader")
                    && why.contains(if refused { "shaderInt64" } else { "lavapipe" }),
                "{why}"
            );
        }
    }

    #[test]
    fn device_filter_matches_name_or_driver_name_case_insensitively() {
        let keys = two_cpus(false);
        for (f, want) in [
            ("swiftshader", 0),
            ("SUBZERO", 0),
            ("llvmpipe", 1),
            ("LLVM 15", 1),
            ("#0", 0),
            ("#1", 1),
        ] {
            let c = select_device(&keys, Some(f)).unwrap();
            assert_eq!(c.index, want, "{f}");
            assert!(c.reason.contains(f), "{}", c.reason);
        }
        // Refused: the one match is named with why, and it is not a usage error.
        let keys = two_cpus(true);
        let e = select_device(&keys, Some("swiftshader")).unwrap_err();
        assert!(matches!(e, GpuError::Unusable(_)), "{e}");
        assert!(e.to_string().contains("shaderInt64"), "{e}");
        assert!(!e.to_string().contains("install lavapipe"), "{e}");
    }

    #[test]
    fn an_unmatched_or_ambiguous_filter_is_a_usage_error_listing_the_devices() {
        let keys = two_cpus(true);
        for (f, want) in [
            ("no-such-gpu", "matches no Vulkan device"),
            ("#2", "matches no Vulkan device"),
            ("e", "matches 2 devices"),
        ] {
            let e = select_device(&keys, Some(f)).unwrap_err();
            let text = e.to_string();
            assert!(matches!(e, GpuError::DeviceChoice(_)), "{f}: {text}");
            assert!(text.contains(want), "{f}: {text}");
            for name in ["#0 SwiftShader Device (Subzero)", "#1 llvmpipe"] {
                assert!(text.contains(name), "{f}: lists {name}: {text}");
            }
            if want.contains("no Vulkan") {
                assert!(
                    text.contains("unusable: missing required features shaderInt64"),
                    "{text}"
                );
            }
        }
    }

    #[test]
    fn a_whole_name_wins_over_names_that_contain_it() {
        let mut keys = two_cpus(false);
        keys[0].name = "llvmpipe-next".into();
        keys[0].driver_name = "llvmpipe-next".into();
        assert_eq!(select_device(&keys, Some("LLVMPIPE")).unwrap().index, 1);
        assert_eq!(select_device(&keys, Some("llvmpipe-n")).unwrap().index, 0);
    }

    #[test]
    fn no_usable_device_lists_every_refusal() {
        let mut keys = two_cpus(true);
        keys[1].refused = Some("Vulkan 1.1.0 < 1.2".into());
        let e = select_device(&keys, None).unwrap_err().to_string();
        assert!(
            e.contains("shaderInt64") && e.contains("1.1.0 < 1.2"),
            "{e}"
        );
        let e = select_device(&[], None).unwrap_err().to_string();
        assert!(e.contains("no Vulkan device"), "{e}");
    }

    #[test]
    fn slugs_are_short_and_safe() {
        assert_eq!(slug("SwiftShader driver"), "swiftshader-driver");
        assert_eq!(
            slug("llvmpipe (LLVM 15.0.6, 256 bits)"),
            "llvmpipe-llvm-15-0-6-256-bits"
        );
        assert_eq!(slug("..."), "device");
    }

    #[test]
    fn only_optional_known_features_can_be_disabled() {
        assert!(check_disabled(&["shaderFloat64".into()]).is_ok());
        // Nothing is required any more: the 64-bit features have 32-bit shader variants.
        assert!(check_disabled(&[
            "shaderInt64".into(),
            "shaderBufferInt64Atomics".into(),
            "shaderSharedInt64Atomics".into()
        ])
        .is_ok());
        let e = check_disabled(&["shaderFloat65".into()])
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("unknown feature") && e.contains("shaderFloat64"),
            "{e}"
        );
    }
}
