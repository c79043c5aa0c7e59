//! Compute pipelines made from reflected SPIR-V: the descriptor set layout and push-constant
//! range come from the shader's reflection, never written by hand. Bindings supplied at dispatch
//! time are checked against that reflection.

use std::sync::Arc;

use ash::vk;

use super::device::{DeviceInfo, DeviceShared, FloatControls};
use super::memory::{Buffer, Image, Sampler};
use super::{GpuError, VkResultExt};
use crate::shader::spirv;
use crate::shader::{BindingInfo, CompiledShader, Reflection, ResourceKind};

/// What a SPIR-V capability needs from a Vulkan device (Vulkan spec, appendix "Vulkan
/// Environment for SPIR-V", table of capabilities).
enum Need {
    /// Every Vulkan 1.2 device supports it.
    Core,
    /// Any one of these features, enabled.
    Feature(&'static [&'static str]),
    /// These subgroup operations in the compute stage.
    Subgroup(vk::SubgroupFeatureFlags, &'static str),
    /// A float-controls property, for some float width.
    FloatControl(FloatProperty, &'static str),
    /// Not allowed in Vulkan, or needs something texmap never enables.
    Never(&'static str),
}

fn capability_need(id: u32) -> Option<Need> {
    use vk::SubgroupFeatureFlags as S;
    Some(match spirv::capability_name(id)? {
        "Matrix" | "Shader" | "InputAttachment" | "Sampled1D" | "Image1D" | "SampledBuffer"
        | "ImageBuffer" | "ImageQuery" | "DerivativeControl" | "ShaderNonUniform" => Need::Core,
        "Float64" => Need::Feature(&["shaderFloat64"]),
        "Int64" => Need::Feature(&["shaderInt64"]),
        "Int16" => Need::Feature(&["shaderInt16"]),
        "Int8" => Need::Feature(&["shaderInt8"]),
        "Float16" => Need::Feature(&["shaderFloat16"]),
        // The capability needs either feature; which one each atomic needs is read from its
        // pointer's storage class (`check_int64_atomics`).
        "Int64Atomics" => Need::Feature(&["shaderBufferInt64Atomics", "shaderSharedInt64Atomics"]),
        "StorageImageReadWithoutFormat" => Need::Feature(&["shaderStorageImageReadWithoutFormat"]),
        "StorageImageWriteWithoutFormat" => {
            Need::Feature(&["shaderStorageImageWriteWithoutFormat"])
        }
        "StorageImageExtendedFormats" => Need::Feature(&["shaderStorageImageExtendedFormats"]),
        "ImageGatherExtended" => Need::Feature(&["shaderImageGatherExtended"]),
        "StorageImageMultisample" => Need::Feature(&["shaderStorageImageMultisample"]),
        "ImageCubeArray" | "SampledCubeArray" => Need::Feature(&["imageCubeArray"]),
        "MinLod" => Need::Feature(&["shaderResourceMinLod"]),
        "SparseResidency" => Need::Feature(&["shaderResourceResidency"]),
        "UniformBufferArrayDynamicIndexing" => {
            Need::Feature(&["shaderUniformBufferArrayDynamicIndexing"])
        }
        "SampledImageArrayDynamicIndexing" => {
            Need::Feature(&["shaderSampledImageArrayDynamicIndexing"])
        }
        "StorageBufferArrayDynamicIndexing" => {
            Need::Feature(&["shaderStorageBufferArrayDynamicIndexing"])
        }
        "StorageImageArrayDynamicIndexing" => {
            Need::Feature(&["shaderStorageImageArrayDynamicIndexing"])
        }
        "StorageBuffer16BitAccess" => Need::Feature(&["storageBuffer16BitAccess"]),
        "UniformAndStorageBuffer16BitAccess" => {
            Need::Feature(&["uniformAndStorageBuffer16BitAccess"])
        }
        "StoragePushConstant16" => Need::Feature(&["storagePushConstant16"]),
        "StorageBuffer8BitAccess" => Need::Feature(&["storageBuffer8BitAccess"]),
        "UniformAndStorageBuffer8BitAccess" => {
            Need::Feature(&["uniformAndStorageBuffer8BitAccess"])
        }
        "StoragePushConstant8" => Need::Feature(&["storagePushConstant8"]),
        "VariablePointersStorageBuffer" => Need::Feature(&["variablePointersStorageBuffer"]),
        "VariablePointers" => Need::Feature(&["variablePointers"]),
        "RuntimeDescriptorArray" => Need::Feature(&["runtimeDescriptorArray"]),
        "VulkanMemoryModel" => Need::Feature(&["vulkanMemoryModel"]),
        "VulkanMemoryModelDeviceScope" => Need::Feature(&["vulkanMemoryModelDeviceScope"]),
        "GroupNonUniform" => Need::Subgroup(S::BASIC, "BASIC"),
        "GroupNonUniformVote" => Need::Subgroup(S::VOTE, "VOTE"),
        "GroupNonUniformArithmetic" => Need::Subgroup(S::ARITHMETIC, "ARITHMETIC"),
        "GroupNonUniformBallot" => Need::Subgroup(S::BALLOT, "BALLOT"),
        "GroupNonUniformShuffle" => Need::Subgroup(S::SHUFFLE, "SHUFFLE"),
        "GroupNonUniformShuffleRelative" => Need::Subgroup(S::SHUFFLE_RELATIVE, "SHUFFLE_RELATIVE"),
        "GroupNonUniformClustered" => Need::Subgroup(S::CLUSTERED, "CLUSTERED"),
        "GroupNonUniformQuad" => Need::Subgroup(S::QUAD, "QUAD"),
        "DenormPreserve" => Need::FloatControl(|f| f.denorm_preserve, "shaderDenormPreserveFloat"),
        "DenormFlushToZero" => {
            Need::FloatControl(|f| f.denorm_flush_to_zero, "shaderDenormFlushToZeroFloat")
        }
        "SignedZeroInfNanPreserve" => Need::FloatControl(
            |f| f.signed_zero_inf_nan_preserve,
            "shaderSignedZeroInfNanPreserveFloat",
        ),
        "RoundingModeRTE" => {
            Need::FloatControl(|f| f.rounding_mode_rte, "shaderRoundingModeRTEFloat")
        }
        "RoundingModeRTZ" => {
            Need::FloatControl(|f| f.rounding_mode_rtz, "shaderRoundingModeRTZFloat")
        }
        "Addresses" | "Linkage" | "Kernel" | "Float16Buffer" => {
            Need::Never("is an OpenCL capability Vulkan does not allow")
        }
        "Int64ImageEXT" => {
            Need::Never("needs VK_EXT_shader_image_atomic_int64, which texmap does not enable")
        }
        "PhysicalStorageBufferAddresses" => {
            Need::Never("needs bufferDeviceAddress, which texmap does not enable")
        }
        _ => return None,
    })
}

/// Reads one float-controls property for 16, 32 and 64-bit floats.
type FloatProperty = fn(&FloatControls) -> [bool; 3];

/// The feature-dependent part of [`check_shader`]: every capability the module declares, and
/// every float-controls execution mode for its width, must be enabled on the device.
fn check_capabilities(info: &DeviceInfo, shader: &CompiledShader) -> Result<(), GpuError> {
    let err = |capability: String, needs: String, reason: String| GpuError::Capability {
        shader: shader.name.clone(),
        capability,
        needs,
        device: info.name.clone(),
        reason,
    };
    for id in spirv::capabilities(&shader.spirv) {
        let name = spirv::capability_display(id);
        let Some(need) = capability_need(id) else {
            return Err(err(
                name,
                "a device check texmap does not know".into(),
                "cannot be confirmed (add the capability to src/gpu/pipeline.rs)".into(),
            ));
        };
        match need {
            Need::Core => {}
            Need::Feature(any) => {
                if !any.iter().any(|f| info.feature_enabled(f)) {
                    let supported = any
                        .iter()
                        .any(|f| info.feature(f).is_some_and(|s| s.supported));
                    let reason = if supported {
                        "supports, but it was disabled (GpuOptions::disable_features or \
                         TEXMAP_DISABLE_FEATURES)"
                    } else {
                        "does not support"
                    };
                    return Err(err(
                        name,
                        format!("the device feature {}", any.join(" or ")),
                        reason.into(),
                    ));
                }
            }
            Need::Subgroup(flag, flag_name) => {
                if info.subgroup_operations & flag.as_raw() != flag.as_raw() {
                    return Err(err(
                        name,
                        format!("subgroup operations {flag_name} in compute shaders"),
                        "does not support".into(),
                    ));
                }
            }
            Need::FloatControl(get, prop) => {
                if !get(&info.float_controls).iter().any(|b| *b) {
                    return Err(err(
                        name,
                        format!("{prop}16, 32 or 64"),
                        "does not support".into(),
                    ));
                }
            }
            Need::Never(why) => return Err(err(name, "nothing".into(), why.into())),
        }
    }
    check_int64_atomics(info, shader, &err)?;
    // Float-controls execution modes name their width: that width must be supported.
    let modes: [(u32, &str, FloatProperty); 5] = [
        (4459, "DenormPreserve", |f| f.denorm_preserve),
        (4460, "DenormFlushToZero", |f| f.denorm_flush_to_zero),
        (4461, "SignedZeroInfNanPreserve", |f| {
            f.signed_zero_inf_nan_preserve
        }),
        (
            spirv::EXECUTION_MODE_ROUNDING_MODE_RTE,
            "RoundingModeRTE",
            |f| f.rounding_mode_rte,
        ),
        (
            spirv::EXECUTION_MODE_ROUNDING_MODE_RTZ,
            "RoundingModeRTZ",
            |f| f.rounding_mode_rtz,
        ),
    ];
    for (mode, operands) in spirv::execution_modes(&shader.spirv) {
        let Some((_, mode_name, get)) = modes.iter().find(|(m, ..)| *m == mode) else {
            continue;
        };
        let width = operands.first().copied().unwrap_or(0);
        let ok = FloatControls::width_index(width).is_some_and(|i| get(&info.float_controls)[i]);
        if !ok {
            return Err(err(
                format!("{mode_name} (execution mode, {width}-bit)"),
                format!("the float-controls property for {width}-bit floats"),
                "does not support".into(),
            ));
        }
    }
    Ok(())
}

/// The feature each 64-bit integer atomic needs, by the storage class of the memory it touches
/// (VUID-RuntimeSpirv-None-06278 and -06279): `Int64Atomics` is allowed by either
/// feature, but an atomic on a buffer needs `shaderBufferInt64Atomics` and one on shared memory
/// `shaderSharedInt64Atomics`, whichever the device has.
fn check_int64_atomics(
    info: &DeviceInfo,
    shader: &CompiledShader,
    err: &dyn Fn(String, String, String) -> GpuError,
) -> Result<(), GpuError> {
    use spirv::storage_class as sc;
    for class in spirv::int64_atomic_storage_classes(&shader.spirv) {
        let what = |c: &str| format!("Int64Atomics (a 64-bit atomic on {c} memory)");
        let feature = match class {
            None => {
                return Err(err(
                    "Int64Atomics (a 64-bit atomic whose pointer texmap cannot follow)".into(),
                    "a device check texmap cannot make".into(),
                    "cannot be confirmed (see spirv::int64_atomic_storage_classes)".into(),
                ))
            }
            Some(sc::STORAGE_BUFFER | sc::UNIFORM | sc::PHYSICAL_STORAGE_BUFFER) => {
                "shaderBufferInt64Atomics"
            }
            Some(sc::WORKGROUP) => "shaderSharedInt64Atomics",
            // Image atomics also declare Int64ImageEXT, refused above.
            Some(sc::IMAGE) => continue,
            Some(other) => {
                return Err(err(
                    what(&sc::name(other)),
                    "nothing".into(),
                    "allows no atomics on that storage class".into(),
                ))
            }
        };
        if !info.feature_enabled(feature) {
            let reason = if info.feature(feature).is_some_and(|s| s.supported) {
                "supports, but it was disabled (GpuOptions::disable_features or \
                 TEXMAP_DISABLE_FEATURES)"
            } else {
                "does not support"
            };
            return Err(err(
                what(&sc::name(class.unwrap_or_default())),
                format!("the device feature {feature}"),
                reason.into(),
            ));
        }
    }
    Ok(())
}

/// Checks a shader against a device before any pipeline is made: its capabilities against the
/// enabled features, its workgroup size against `maxComputeWorkGroupSize` and
/// `maxComputeWorkGroupInvocations`, its shared memory against `maxComputeSharedMemorySize`,
/// its push constants against `maxPushConstantsSize`, and its bindings to set 0.
pub(super) fn check_shader(info: &DeviceInfo, shader: &CompiledShader) -> Result<(), GpuError> {
    let refl = &shader.reflection;
    let name = &shader.name;
    if let Some(b) = refl.bindings.iter().find(|b| b.set != 0) {
        return Err(GpuError::Binding {
            shader: name.clone(),
            message: format!(
                "set {} binding {}: only set 0 is supported",
                b.set, b.binding
            ),
        });
    }
    let limit =
        |what: &str, value: String, limit_name: &'static str, limit: String| GpuError::Limit {
            shader: name.clone(),
            what: what.into(),
            value,
            limit_name,
            limit,
        };
    if refl.push_constant_size > info.max_push_constants_size {
        return Err(limit(
            "the push-constant block in bytes",
            refl.push_constant_size.to_string(),
            "maxPushConstantsSize",
            info.max_push_constants_size.to_string(),
        ));
    }
    if refl.shared_memory_bytes > info.max_compute_shared_memory_size as u64 {
        return Err(limit(
            "shared (workgroup) memory in bytes",
            refl.shared_memory_bytes.to_string(),
            "maxComputeSharedMemorySize",
            info.max_compute_shared_memory_size.to_string(),
        ));
    }
    let wg = refl.workgroup_size;
    let max = info.max_compute_work_group_size;
    if (0..3).any(|i| wg[i] > max[i]) {
        return Err(limit(
            "the workgroup size (local_size)",
            format!("{wg:?}"),
            "maxComputeWorkGroupSize",
            format!("{max:?}"),
        ));
    }
    let invocations = wg.iter().map(|&x| x as u64).product::<u64>();
    if invocations > info.max_compute_work_group_invocations as u64 {
        return Err(limit(
            "invocations per workgroup",
            invocations.to_string(),
            "maxComputeWorkGroupInvocations",
            info.max_compute_work_group_invocations.to_string(),
        ));
    }
    check_capabilities(info, shader)
}

/// A compute pipeline and its layouts.
pub struct Kernel {
    pub(super) shader: Arc<CompiledShader>,
    pub(super) iface: Interface,
    pub(super) pipeline: vk::Pipeline,
    shared: Arc<DeviceShared>,
}

/// The descriptor interface of one pipeline, built from the reflection of its stages (a compute
/// shader, or a vertex and a fragment shader): the set 0 layout, the push-constant range, the
/// pipeline layout and a pool of one set. Bindings are checked against it before they are
/// written.
pub(super) struct Interface {
    /// Shown in errors (`raster`, `raster_driver.vert+raster_driver.frag`).
    name: String,
    /// Every binding of set 0, the stages' declarations merged.
    bindings: Vec<BindingInfo>,
    /// The push-constant block's size (the largest any stage declares).
    push_constant_size: u32,
    /// The stages that see the push constants.
    pub(super) push_stages: vk::ShaderStageFlags,
    set_layout: vk::DescriptorSetLayout,
    pub(super) pipeline_layout: vk::PipelineLayout,
    /// One set's worth of descriptors, reset and refilled for every dispatch or draw.
    pool: std::sync::Mutex<vk::DescriptorPool>,
    shared: Arc<DeviceShared>,
}

/// One resource bound at dispatch time, by binding number in set 0.
pub enum Binding<'a> {
    /// A storage or uniform buffer, whole. Its size must be within the device's
    /// `maxStorageBufferRange` / `maxUniformBufferRange`.
    Buffer(u32, &'a Buffer),
    /// `size` bytes of a storage or uniform buffer from byte `offset`, for work split into
    /// chunks that each fit the range limits: `offset` must be a multiple of
    /// `minStorageBufferOffsetAlignment` (`minUniformBufferOffsetAlignment` for a uniform
    /// buffer), and the range must lie within the buffer and the limits.
    BufferRange(u32, &'a Buffer, u64, u64),
    /// A sampled image (`texture2D` / `texture3D`).
    SampledImage(u32, &'a Image),
    /// A storage image (`image2D` / `image3D`).
    StorageImage(u32, &'a Image),
    /// A `sampler`.
    Sampler(u32, &'a Sampler),
}

impl Binding<'_> {
    fn number(&self) -> u32 {
        match self {
            Binding::Buffer(b, _)
            | Binding::BufferRange(b, ..)
            | Binding::SampledImage(b, _)
            | Binding::StorageImage(b, _)
            | Binding::Sampler(b, _) => *b,
        }
    }
}

/// The module's words with f32 rounding pinned to nearest even where the device lets a shader
/// declare it (the bit-exact f32 claims rely on it; see DeviceInfo::float_controls).
pub(super) fn pinned_code(shared: &DeviceShared, shader: &CompiledShader) -> Vec<u32> {
    if shared.info.float_controls.rte_f32_declared {
        spirv::with_rounding_mode_rte(&shader.spirv, 32)
    } else {
        shader.spirv.clone()
    }
}

impl Kernel {
    pub(super) fn new(
        shared: &Arc<DeviceShared>,
        shader: Arc<CompiledShader>,
    ) -> Result<Self, GpuError> {
        let refl = &shader.reflection;
        let name = &shader.name;
        if refl.stage != "compute" {
            return Err(GpuError::Invalid(format!(
                "shader {name} is a {} shader, not a compute shader",
                refl.stage
            )));
        }
        // Refuse what the device cannot run before any Vulkan object exists.
        check_shader(&shared.info, &shader)?;
        let code = pinned_code(shared, &shader);
        let iface = Interface::new(shared, name, &[(vk::ShaderStageFlags::COMPUTE, refl)])?;
        let dev = &shared.device;
        // SAFETY: create infos reference locals alive for the calls; the module is destroyed
        // right after, the pipeline in Drop.
        unsafe {
            let module = dev
                .create_shader_module(&vk::ShaderModuleCreateInfo::default().code(&code), None)
                .vk("vkCreateShaderModule")?;
            let stage = vk::PipelineShaderStageCreateInfo::default()
                .stage(vk::ShaderStageFlags::COMPUTE)
                .module(module)
                .name(c"main");
            let info = [vk::ComputePipelineCreateInfo::default()
                .stage(stage)
                .layout(iface.pipeline_layout)];
            let result = dev.create_compute_pipelines(vk::PipelineCache::null(), &info, None);
            dev.destroy_shader_module(module, None);
            let pipeline = result.map_err(|(_, e)| GpuError::Vk {
                call: "vkCreateComputePipelines",
                result: e,
            })?[0];
            shared.set_name(pipeline, name);
            Ok(Self {
                shader,
                iface,
                pipeline,
                shared: shared.clone(),
            })
        }
    }

    /// The shader's name.
    pub fn name(&self) -> &str {
        &self.shader.name
    }

    /// `local_size` of the shader.
    pub fn workgroup_size(&self) -> [u32; 3] {
        self.shader.reflection.workgroup_size
    }

    /// The workgroups that cover `threads` invocations (the shader bounds-checks its id).
    pub fn groups_for(&self, threads: [u32; 3]) -> [u32; 3] {
        let wg = self.workgroup_size();
        [0, 1, 2].map(|i| threads[i].div_ceil(wg[i].max(1)))
    }

    /// The compiled shader with its reflection.
    pub fn shader(&self) -> &CompiledShader {
        &self.shader
    }

    /// Checks `bindings` and `push` against the reflection (see [`Interface::check`]).
    pub(super) fn check(&self, bindings: &[Binding<'_>], push: &[u8]) -> Result<(), GpuError> {
        self.iface.check(bindings, push)
    }

    /// See [`Interface::with_sets`].
    pub(super) fn with_sets<R>(
        &self,
        each: &[&[Binding<'_>]],
        f: impl FnOnce(&[vk::DescriptorSet]) -> Result<R, GpuError>,
    ) -> Result<R, GpuError> {
        self.iface.with_sets(each, f)
    }
}

/// Merges the stages' bindings: one binding seen by several stages must have one kind there
/// (a storage buffer is read-only only where every stage declares it so, and its minimum size
/// is the largest).
fn merge_bindings(
    name: &str,
    stages: &[(vk::ShaderStageFlags, &Reflection)],
) -> Result<(Vec<BindingInfo>, Vec<vk::ShaderStageFlags>), GpuError> {
    let mut merged: Vec<(BindingInfo, vk::ShaderStageFlags)> = Vec::new();
    for (flags, refl) in stages {
        for b in &refl.bindings {
            match merged
                .iter_mut()
                .find(|(m, _)| (m.set, m.binding) == (b.set, b.binding))
            {
                None => merged.push((b.clone(), *flags)),
                Some((m, f)) => {
                    *f |= *flags;
                    m.kind = match (&m.kind, &b.kind) {
                        (
                            ResourceKind::StorageBuffer {
                                read_only: ra,
                                min_size: sa,
                            },
                            ResourceKind::StorageBuffer {
                                read_only: rb,
                                min_size: sb,
                            },
                        ) => ResourceKind::StorageBuffer {
                            read_only: *ra && *rb,
                            min_size: (*sa).max(*sb),
                        },
                        (a, b) if a == b => a.clone(),
                        (a, b) => {
                            return Err(GpuError::Binding {
                                shader: name.to_string(),
                                message: format!(
                                    "set {} binding {}: the stages declare {a:?} and {b:?}",
                                    m.set, m.binding
                                ),
                            })
                        }
                    };
                }
            }
        }
    }
    merged.sort_by_key(|(b, _)| (b.set, b.binding));
    Ok(merged.into_iter().unzip())
}

impl Interface {
    /// The layouts and pool for `stages` (each stage's flag and reflection).
    pub(super) fn new(
        shared: &Arc<DeviceShared>,
        name: &str,
        stages: &[(vk::ShaderStageFlags, &Reflection)],
    ) -> Result<Self, GpuError> {
        let (bindings, flags) = merge_bindings(name, stages)?;
        let push_constant_size = stages
            .iter()
            .map(|(_, r)| r.push_constant_size)
            .max()
            .unwrap_or(0);
        let push_stages = stages
            .iter()
            .filter(|(_, r)| r.push_constant_size > 0)
            .fold(vk::ShaderStageFlags::empty(), |a, (f, _)| a | *f);
        let layout_bindings: Vec<_> = bindings
            .iter()
            .zip(&flags)
            .map(|(b, f)| {
                vk::DescriptorSetLayoutBinding::default()
                    .binding(b.binding)
                    .descriptor_type(b.kind.descriptor_type())
                    .descriptor_count(1)
                    .stage_flags(*f)
            })
            .collect();
        let dev = &shared.device;
        // SAFETY: create infos reference locals alive for the calls; objects destroyed in Drop
        // (or right here when a later creation fails).
        unsafe {
            let set_layout = dev
                .create_descriptor_set_layout(
                    &vk::DescriptorSetLayoutCreateInfo::default().bindings(&layout_bindings),
                    None,
                )
                .vk("vkCreateDescriptorSetLayout")?;
            let ranges = [vk::PushConstantRange::default()
                .stage_flags(push_stages)
                .offset(0)
                .size(push_constant_size)];
            let set_layouts = [set_layout];
            let mut pl_info = vk::PipelineLayoutCreateInfo::default().set_layouts(&set_layouts);
            if push_constant_size > 0 {
                pl_info = pl_info.push_constant_ranges(&ranges);
            }
            let pipeline_layout = match dev.create_pipeline_layout(&pl_info, None) {
                Ok(l) => l,
                Err(e) => {
                    dev.destroy_descriptor_set_layout(set_layout, None);
                    return Err(GpuError::Vk {
                        call: "vkCreatePipelineLayout",
                        result: e,
                    });
                }
            };
            let sizes = Self::pool_sizes(&bindings);
            let pool = match dev.create_descriptor_pool(
                &vk::DescriptorPoolCreateInfo::default()
                    .max_sets(MAX_SETS)
                    .pool_sizes(&sizes),
                None,
            ) {
                Ok(p) => p,
                Err(e) => {
                    dev.destroy_pipeline_layout(pipeline_layout, None);
                    dev.destroy_descriptor_set_layout(set_layout, None);
                    return Err(GpuError::Vk {
                        call: "vkCreateDescriptorPool",
                        result: e,
                    });
                }
            };
            shared.set_name(pool, &format!("{name} descriptors"));
            shared.set_name(pipeline_layout, &format!("{name} layout"));
            shared.set_name(set_layout, &format!("{name} set 0"));
            Ok(Self {
                name: name.to_string(),
                bindings,
                push_constant_size,
                push_stages,
                set_layout,
                pipeline_layout,
                pool: std::sync::Mutex::new(pool),
                shared: shared.clone(),
            })
        }
    }

    /// Checks `bindings` and `push` against the reflection: every declared binding supplied once
    /// with a resource of the declared kind and large enough, each buffer range within the
    /// buffer, aligned, and within `maxStorageBufferRange` / `maxUniformBufferRange`, nothing
    /// undeclared, and the push constants of exactly the declared size. Runs before any
    /// descriptor is written.
    pub(super) fn check(&self, bindings: &[Binding<'_>], push: &[u8]) -> Result<(), GpuError> {
        let err = |message: String| GpuError::Binding {
            shader: self.name.clone(),
            message,
        };
        if push.len() as u32 != self.push_constant_size {
            return Err(err(format!(
                "push constants: host gives {} bytes, shader declares {}",
                push.len(),
                self.push_constant_size
            )));
        }
        for b in bindings {
            let n = b.number();
            let Some(decl) = self.bindings.iter().find(|d| d.binding == n) else {
                return Err(err(format!(
                    "set 0 binding {n}: bound by the host but not declared"
                )));
            };
            if bindings.iter().filter(|o| o.number() == n).count() > 1 {
                return Err(err(format!("set 0 binding {n}: bound twice")));
            }
            let what = decl.name.as_deref().unwrap_or("?");
            let mismatch = |host: &str| {
                err(format!(
                    "set 0 binding {n} ({what}): host binds {host}, shader declares {:?}",
                    decl.kind
                ))
            };
            let buffer = match b {
                Binding::Buffer(_, buf) => Some((*buf, 0, buf.size())),
                Binding::BufferRange(_, buf, offset, size) => Some((*buf, *offset, *size)),
                _ => None,
            };
            match (b, buffer, &decl.kind) {
                (_, Some((buf, offset, range)), ResourceKind::StorageBuffer { min_size, .. })
                | (_, Some((buf, offset, range)), ResourceKind::UniformBuffer { size: min_size }) => {
                    self.check_buffer(decl, buf, offset, range, *min_size)?
                }
                (Binding::SampledImage(_, img), _, ResourceKind::SampledImage { dims })
                | (Binding::StorageImage(_, img), _, ResourceKind::StorageImage { dims, .. }) => {
                    let img_dims = match img.desc().dim {
                        super::ImageDim::D2 => 2,
                        super::ImageDim::D3 => 3,
                    };
                    if img_dims != *dims {
                        return Err(mismatch(&format!("{img_dims}D image {}", img.desc().name)));
                    }
                }
                (Binding::Sampler(..), _, ResourceKind::Sampler) => {}
                (_, Some((buf, ..)), _) => {
                    return Err(mismatch(&format!("buffer {}", buf.desc().name)))
                }
                (Binding::SampledImage(_, i), ..) => {
                    return Err(mismatch(&format!("sampled image {}", i.desc().name)))
                }
                (Binding::StorageImage(_, i), ..) => {
                    return Err(mismatch(&format!("storage image {}", i.desc().name)))
                }
                (Binding::Sampler(..), ..) => return Err(mismatch("a sampler")),
                (Binding::Buffer(..) | Binding::BufferRange(..), None, _) => {
                    unreachable!("buffer bindings always carry a range")
                }
            }
        }
        for decl in &self.bindings {
            if !bindings.iter().any(|b| b.number() == decl.binding) {
                return Err(err(format!(
                    "set 0 binding {} ({}): declared by the shader but not bound",
                    decl.binding,
                    decl.name.as_deref().unwrap_or("?")
                )));
            }
        }
        Ok(())
    }

    /// Checks bytes `offset..+range` of `buf` bound at `decl` (a storage or uniform buffer of
    /// at least `min_size` bytes): within the buffer, aligned and within the device's limits for
    /// the kind, large enough, and made with the kind's usage.
    fn check_buffer(
        &self,
        decl: &BindingInfo,
        buf: &Buffer,
        offset: u64,
        range: u64,
        min_size: u64,
    ) -> Result<(), GpuError> {
        let info = &self.shared.info;
        let err = |message: String| GpuError::Binding {
            shader: self.name.clone(),
            message,
        };
        let (n, what) = (decl.binding, decl.name.as_deref().unwrap_or("?"));
        let mismatch = |host: &str| {
            err(format!(
                "set 0 binding {n} ({what}): host binds {host}, shader declares {:?}",
                decl.kind
            ))
        };
        let uniform = matches!(decl.kind, ResourceKind::UniformBuffer { .. });
        let (limit, limit_name, align, align_name) = if uniform {
            (
                info.max_uniform_buffer_range,
                "maxUniformBufferRange",
                info.min_uniform_buffer_offset_alignment,
                "minUniformBufferOffsetAlignment",
            )
        } else {
            (
                info.max_storage_buffer_range,
                "maxStorageBufferRange",
                info.min_storage_buffer_offset_alignment,
                "minStorageBufferOffsetAlignment",
            )
        };
        let bname = &buf.desc().name;
        if range == 0 || offset.checked_add(range).is_none_or(|end| end > buf.size()) {
            return Err(err(format!(
                "set 0 binding {n} ({what}): bytes {offset}..+{range} of buffer {bname} \
                 ({} bytes) is empty or runs past its end",
                buf.size()
            )));
        }
        if offset % align.max(1) != 0 {
            return Err(err(format!(
                "set 0 binding {n} ({what}): offset {offset} into buffer {bname} is not \
                 a multiple of the device's {align_name} of {align}"
            )));
        }
        if range > limit as u64 {
            return Err(err(format!(
                "set 0 binding {n} ({what}): {range} bytes of buffer {bname} exceed the \
                 device's {limit_name} of {limit} bytes; bind it in chunks \
                 (Binding::BufferRange)"
            )));
        }
        if range < min_size {
            return Err(err(format!(
                "set 0 binding {n} ({what}): buffer {bname} binds {range} bytes, shader needs at least {min_size}",
            )));
        }
        let need = if uniform {
            vk::BufferUsageFlags::UNIFORM_BUFFER
        } else {
            vk::BufferUsageFlags::STORAGE_BUFFER
        };
        if !buf.desc().usage.contains(need) {
            return Err(mismatch(&format!(
                "buffer {} without {need:?} usage",
                buf.desc().name
            )));
        }

        Ok(())
    }

    /// Pool sizes with room for [`MAX_SETS`] sets of `bindings`.
    fn pool_sizes(bindings: &[BindingInfo]) -> Vec<vk::DescriptorPoolSize> {
        let mut sizes: Vec<vk::DescriptorPoolSize> = Vec::new();
        for b in bindings {
            let ty = b.kind.descriptor_type();
            match sizes.iter_mut().find(|s| s.ty == ty) {
                Some(s) => s.descriptor_count += MAX_SETS,
                None => sizes.push(vk::DescriptorPoolSize {
                    ty,
                    descriptor_count: MAX_SETS,
                }),
            }
        }
        if sizes.is_empty() {
            // A pool needs at least one size; an empty set still needs allocating.
            sizes.push(vk::DescriptorPoolSize {
                ty: vk::DescriptorType::STORAGE_BUFFER,
                descriptor_count: MAX_SETS,
            });
        }
        sizes
    }

    /// Resets the pool, writes `bindings` into a fresh set and runs `f` with it. The
    /// pool stays locked until `f` returns, so the set cannot be recycled while a submission
    /// that uses it is in flight.
    pub(super) fn with_set<R>(
        &self,
        bindings: &[Binding<'_>],
        f: impl FnOnce(vk::DescriptorSet) -> Result<R, GpuError>,
    ) -> Result<R, GpuError> {
        self.with_sets(&[bindings], |sets| f(sets[0]))
    }

    /// One set for each entry of `each` (at most [`MAX_SETS`]), written, held (the pool
    /// locked) while `f` records and waits for the submission that uses them.
    pub(super) fn with_sets<R>(
        &self,
        each: &[&[Binding<'_>]],
        f: impl FnOnce(&[vk::DescriptorSet]) -> Result<R, GpuError>,
    ) -> Result<R, GpuError> {
        if each.is_empty() || each.len() > MAX_SETS as usize {
            return Err(GpuError::Invalid(format!(
                "shader {}: {} descriptor sets in one submission, 1..={MAX_SETS} allowed",
                self.name,
                each.len()
            )));
        }
        let dev = &self.shared.device;
        let pool = self.pool.lock().unwrap();
        // After a loss the previous sets may still be in use by the lost submission.
        self.shared.check_alive()?;
        // SAFETY: the pool's previous sets are no longer in use (their submission was waited
        // on while this lock was held, and the device is not lost).
        let sets = unsafe {
            dev.reset_descriptor_pool(*pool, vk::DescriptorPoolResetFlags::empty())
                .vk("vkResetDescriptorPool")?;
            let layouts = vec![self.set_layout; each.len()];
            dev.allocate_descriptor_sets(
                &vk::DescriptorSetAllocateInfo::default()
                    .descriptor_pool(*pool)
                    .set_layouts(&layouts),
            )
            .vk("vkAllocateDescriptorSets")?
        };
        for (set, bindings) in sets.iter().zip(each) {
            self.write_set(*set, bindings);
        }
        f(&sets)
    }

    /// Writes `bindings` (checked against the reflection) into `set`.
    fn write_set(&self, set: vk::DescriptorSet, bindings: &[Binding<'_>]) {
        let dev = &self.shared.device;
        // SAFETY: the set is live and not in use by any submission; the write infos reference
        // locals alive for the update call.
        unsafe {
            let mut buffer_infos = Vec::new();
            let mut image_infos = Vec::new();
            for b in bindings {
                match b {
                    Binding::Buffer(_, buf) => buffer_infos.push([vk::DescriptorBufferInfo {
                        buffer: buf.raw,
                        offset: 0,
                        range: vk::WHOLE_SIZE,
                    }]),
                    Binding::BufferRange(_, buf, offset, size) => {
                        buffer_infos.push([vk::DescriptorBufferInfo {
                            buffer: buf.raw,
                            offset: *offset,
                            range: *size,
                        }])
                    }
                    Binding::SampledImage(_, img) | Binding::StorageImage(_, img) => image_infos
                        .push([vk::DescriptorImageInfo {
                            sampler: vk::Sampler::null(),
                            image_view: img.view,
                            image_layout: vk::ImageLayout::GENERAL,
                        }]),
                    Binding::Sampler(_, s) => image_infos.push([vk::DescriptorImageInfo {
                        sampler: s.raw,
                        image_view: vk::ImageView::null(),
                        image_layout: vk::ImageLayout::UNDEFINED,
                    }]),
                }
            }
            let (mut bi, mut ii) = (0, 0);
            let mut writes = Vec::new();
            for b in bindings {
                let n = b.number();
                let decl = self.bindings.iter().find(|d| d.binding == n).unwrap();
                let w = vk::WriteDescriptorSet::default()
                    .dst_set(set)
                    .dst_binding(n)
                    .descriptor_type(decl.kind.descriptor_type());
                let w = match b {
                    Binding::Buffer(..) | Binding::BufferRange(..) => {
                        bi += 1;
                        w.buffer_info(&buffer_infos[bi - 1])
                    }
                    _ => {
                        ii += 1;
                        w.image_info(&image_infos[ii - 1])
                    }
                };
                writes.push(w);
            }
            dev.update_descriptor_sets(&writes, &[]);
        }
    }
}

/// Descriptor sets one kernel may hold in one submission ([`Interface::with_sets`]).
pub(super) const MAX_SETS: u32 = 32;

impl Drop for Interface {
    fn drop(&mut self) {
        if self.shared.is_lost() {
            // A lost submission may still use a set from the pool: leak it all.
            return;
        }
        // SAFETY: no submission using these objects is in flight (all are waited on, none lost);
        // the pipelines made with the layout are destroyed before it (their owners' Drop runs
        // before this field's).
        unsafe {
            let dev = &self.shared.device;
            dev.destroy_descriptor_pool(*self.pool.get_mut().unwrap(), None);
            dev.destroy_pipeline_layout(self.pipeline_layout, None);
            dev.destroy_descriptor_set_layout(self.set_layout, None);
        }
    }
}

impl Drop for Kernel {
    fn drop(&mut self) {
        if self.shared.is_lost() {
            // A lost submission may still run the pipeline: leak it.
            return;
        }
        // SAFETY: no submission using the pipeline is in flight (all are waited on, none lost).
        unsafe { self.shared.device.destroy_pipeline(self.pipeline, None) };
    }
}
