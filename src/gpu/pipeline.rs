//! Compute pipelines made from reflected SPIR-V: the descriptor set layout and push-constant
//! range come from the shader's reflection, never written by hand. Bindings supplied at dispatch
//! time are checked against that reflection.

use std::sync::Arc;

use ash::vk;

use super::device::DeviceShared;
use super::memory::{Buffer, Image, Sampler};
use super::{GpuError, VkResultExt};
use crate::shader::{CompiledShader, ResourceKind};

/// A compute pipeline and its layouts.
pub struct Kernel {
    pub(super) shader: Arc<CompiledShader>,
    pub(super) set_layout: vk::DescriptorSetLayout,
    pub(super) pipeline_layout: vk::PipelineLayout,
    pub(super) pipeline: vk::Pipeline,
    /// One set's worth of descriptors, reset and refilled for every dispatch.
    pool: std::sync::Mutex<vk::DescriptorPool>,
    shared: Arc<DeviceShared>,
}

/// One resource bound at dispatch time, by binding number in set 0.
pub enum Binding<'a> {
    /// A storage or uniform buffer.
    Buffer(u32, &'a Buffer),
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
            | Binding::SampledImage(b, _)
            | Binding::StorageImage(b, _)
            | Binding::Sampler(b, _) => *b,
        }
    }
}

impl Kernel {
    pub(super) fn new(
        shared: &Arc<DeviceShared>,
        shader: Arc<CompiledShader>,
    ) -> Result<Self, GpuError> {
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
        let limit = shared.info.max_push_constants_size;
        if refl.push_constant_size > limit {
            return Err(GpuError::Binding {
                shader: name.clone(),
                message: format!(
                    "push constants of {} bytes exceed the device's {limit}",
                    refl.push_constant_size
                ),
            });
        }
        let layout_bindings: Vec<_> = refl
            .bindings
            .iter()
            .map(|b| {
                vk::DescriptorSetLayoutBinding::default()
                    .binding(b.binding)
                    .descriptor_type(b.kind.descriptor_type())
                    .descriptor_count(1)
                    .stage_flags(vk::ShaderStageFlags::COMPUTE)
            })
            .collect();
        let dev = &shared.device;
        // SAFETY: create infos reference locals alive for the calls; objects destroyed in Drop.
        unsafe {
            let set_layout = dev
                .create_descriptor_set_layout(
                    &vk::DescriptorSetLayoutCreateInfo::default().bindings(&layout_bindings),
                    None,
                )
                .vk("vkCreateDescriptorSetLayout")?;
            let ranges = [vk::PushConstantRange::default()
                .stage_flags(vk::ShaderStageFlags::COMPUTE)
                .offset(0)
                .size(refl.push_constant_size)];
            let set_layouts = [set_layout];
            let mut pl_info = vk::PipelineLayoutCreateInfo::default().set_layouts(&set_layouts);
            if refl.push_constant_size > 0 {
                pl_info = pl_info.push_constant_ranges(&ranges);
            }
            let pipeline_layout = dev
                .create_pipeline_layout(&pl_info, None)
                .vk("vkCreatePipelineLayout")?;
            let module = dev
                .create_shader_module(
                    &vk::ShaderModuleCreateInfo::default().code(&shader.spirv),
                    None,
                )
                .vk("vkCreateShaderModule")?;
            let stage = vk::PipelineShaderStageCreateInfo::default()
                .stage(vk::ShaderStageFlags::COMPUTE)
                .module(module)
                .name(c"main");
            let info = [vk::ComputePipelineCreateInfo::default()
                .stage(stage)
                .layout(pipeline_layout)];
            let result = dev.create_compute_pipelines(vk::PipelineCache::null(), &info, None);
            dev.destroy_shader_module(module, None);
            let pipeline = result.map_err(|(_, e)| GpuError::Vk {
                call: "vkCreateComputePipelines",
                result: e,
            })?[0];
            let sizes = Self::pool_sizes(refl);
            let pool = dev
                .create_descriptor_pool(
                    &vk::DescriptorPoolCreateInfo::default()
                        .max_sets(1)
                        .pool_sizes(&sizes),
                    None,
                )
                .vk("vkCreateDescriptorPool")?;
            shared.set_name(pool, &format!("{name} descriptors"));
            shared.set_name(pipeline, name);
            shared.set_name(pipeline_layout, &format!("{name} layout"));
            shared.set_name(set_layout, &format!("{name} set 0"));
            Ok(Self {
                shader,
                set_layout,
                pipeline_layout,
                pipeline,
                pool: std::sync::Mutex::new(pool),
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

    /// The compiled shader with its reflection.
    pub fn shader(&self) -> &CompiledShader {
        &self.shader
    }

    /// Checks `bindings` and `push` against the reflection: every declared binding supplied once
    /// with a resource of the declared kind and large enough, nothing undeclared, and the push
    /// constants of exactly the declared size.
    pub(super) fn check(&self, bindings: &[Binding<'_>], push: &[u8]) -> Result<(), GpuError> {
        let refl = &self.shader.reflection;
        let err = |message: String| GpuError::Binding {
            shader: self.shader.name.clone(),
            message,
        };
        if push.len() as u32 != refl.push_constant_size {
            return Err(err(format!(
                "push constants: host gives {} bytes, shader declares {}",
                push.len(),
                refl.push_constant_size
            )));
        }
        for b in bindings {
            let n = b.number();
            let Some(decl) = refl.bindings.iter().find(|d| d.binding == n) else {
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
            match (b, &decl.kind) {
                (Binding::Buffer(_, buf), ResourceKind::StorageBuffer { min_size, .. })
                | (Binding::Buffer(_, buf), ResourceKind::UniformBuffer { size: min_size }) => {
                    if buf.size() < *min_size {
                        return Err(err(format!(
                            "set 0 binding {n} ({what}): buffer {} has {} bytes, shader needs at least {min_size}",
                            buf.desc().name,
                            buf.size()
                        )));
                    }
                    let need = if matches!(decl.kind, ResourceKind::UniformBuffer { .. }) {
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
                }
                (Binding::SampledImage(_, img), ResourceKind::SampledImage { dims })
                | (Binding::StorageImage(_, img), ResourceKind::StorageImage { dims, .. }) => {
                    let img_dims = match img.desc().dim {
                        super::ImageDim::D2 => 2,
                        super::ImageDim::D3 => 3,
                    };
                    if img_dims != *dims {
                        return Err(mismatch(&format!("{img_dims}D image {}", img.desc().name)));
                    }
                }
                (Binding::Sampler(..), ResourceKind::Sampler) => {}
                (Binding::Buffer(_, buf), _) => {
                    return Err(mismatch(&format!("buffer {}", buf.desc().name)))
                }
                (Binding::SampledImage(_, i), _) => {
                    return Err(mismatch(&format!("sampled image {}", i.desc().name)))
                }
                (Binding::StorageImage(_, i), _) => {
                    return Err(mismatch(&format!("storage image {}", i.desc().name)))
                }
                (Binding::Sampler(..), _) => return Err(mismatch("a sampler")),
            }
        }
        for decl in &refl.bindings {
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

    /// Pool sizes for one set of this shader's bindings.
    fn pool_sizes(refl: &crate::shader::Reflection) -> Vec<vk::DescriptorPoolSize> {
        let mut sizes: Vec<vk::DescriptorPoolSize> = Vec::new();
        for b in &refl.bindings {
            let ty = b.kind.descriptor_type();
            match sizes.iter_mut().find(|s| s.ty == ty) {
                Some(s) => s.descriptor_count += 1,
                None => sizes.push(vk::DescriptorPoolSize {
                    ty,
                    descriptor_count: 1,
                }),
            }
        }
        if sizes.is_empty() {
            // A pool needs at least one size; an empty set still needs allocating.
            sizes.push(vk::DescriptorPoolSize {
                ty: vk::DescriptorType::STORAGE_BUFFER,
                descriptor_count: 1,
            });
        }
        sizes
    }

    /// Resets the kernel's pool, writes `bindings` into a fresh set and runs `f` with it. The
    /// pool stays locked until `f` returns, so the set cannot be recycled while a submission
    /// that uses it is in flight.
    pub(super) fn with_set<R>(
        &self,
        bindings: &[Binding<'_>],
        f: impl FnOnce(vk::DescriptorSet) -> Result<R, GpuError>,
    ) -> Result<R, GpuError> {
        let dev = &self.shared.device;
        let refl = &self.shader.reflection;
        let pool = self.pool.lock().unwrap();
        // SAFETY: the pool's previous set is no longer in use (its submission was waited on
        // while this lock was held); write infos reference locals alive for the update call.
        let set = unsafe {
            dev.reset_descriptor_pool(*pool, vk::DescriptorPoolResetFlags::empty())
                .vk("vkResetDescriptorPool")?;
            let layouts = [self.set_layout];
            let set = dev
                .allocate_descriptor_sets(
                    &vk::DescriptorSetAllocateInfo::default()
                        .descriptor_pool(*pool)
                        .set_layouts(&layouts),
                )
                .vk("vkAllocateDescriptorSets")?[0];
            let mut buffer_infos = Vec::new();
            let mut image_infos = Vec::new();
            for b in bindings {
                match b {
                    Binding::Buffer(_, buf) => buffer_infos.push([vk::DescriptorBufferInfo {
                        buffer: buf.raw,
                        offset: 0,
                        range: vk::WHOLE_SIZE,
                    }]),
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
                let decl = refl.bindings.iter().find(|d| d.binding == n).unwrap();
                let w = vk::WriteDescriptorSet::default()
                    .dst_set(set)
                    .dst_binding(n)
                    .descriptor_type(decl.kind.descriptor_type());
                let w = match b {
                    Binding::Buffer(..) => {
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
            set
        };
        f(set)
    }
}

impl Drop for Kernel {
    fn drop(&mut self) {
        // SAFETY: no submission using the pipeline is in flight (all are waited on).
        unsafe {
            let dev = &self.shared.device;
            dev.destroy_descriptor_pool(*self.pool.get_mut().unwrap(), None);
            dev.destroy_pipeline(self.pipeline, None);
            dev.destroy_pipeline_layout(self.pipeline_layout, None);
            dev.destroy_descriptor_set_layout(self.set_layout, None);
        }
    }
}
