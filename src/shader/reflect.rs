//! Shader interface from naga's reading of the SPIR-V: the one place bindings, push constants and
//! the workgroup size are known. The host builds its layouts from this and nothing else.

use naga::{AddressSpace, ArraySize, ImageClass, ImageDimension, TypeInner};
use serde::Serialize;

use super::ShaderError;

/// What a binding holds.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub enum ResourceKind {
    /// `buffer` block; `min_size` is the fixed part (plus one element of a trailing runtime array).
    StorageBuffer {
        /// Declared `readonly`.
        read_only: bool,
        /// Smallest buffer size, in bytes, the declaration can address.
        min_size: u64,
    },
    /// `uniform` block of `size` bytes.
    UniformBuffer {
        /// Block size in bytes.
        size: u64,
    },
    /// `texture1D/2D/3D` (sampled image, separate from its sampler).
    SampledImage {
        /// 1, 2 or 3.
        dims: u32,
    },
    /// `image2D`/`image3D` with a format qualifier.
    StorageImage {
        /// 1, 2 or 3.
        dims: u32,
        /// naga's name of the declared format.
        format: String,
    },
    /// `sampler`.
    Sampler,
}

impl ResourceKind {
    /// Vulkan descriptor type for this kind.
    pub fn descriptor_type(&self) -> ash::vk::DescriptorType {
        use ash::vk::DescriptorType as D;
        match self {
            ResourceKind::StorageBuffer { .. } => D::STORAGE_BUFFER,
            ResourceKind::UniformBuffer { .. } => D::UNIFORM_BUFFER,
            ResourceKind::SampledImage { .. } => D::SAMPLED_IMAGE,
            ResourceKind::StorageImage { .. } => D::STORAGE_IMAGE,
            ResourceKind::Sampler => D::SAMPLER,
        }
    }
}

/// One binding of the shader.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct BindingInfo {
    /// Descriptor set.
    pub set: u32,
    /// Binding number in the set.
    pub binding: u32,
    /// GLSL variable (or block instance) name, where the SPIR-V kept it.
    pub name: Option<String>,
    /// What it holds.
    pub kind: ResourceKind,
}

/// A shader's whole interface (one entry point: compute, vertex or fragment).
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Reflection {
    /// All resource bindings, sorted by (set, binding).
    pub bindings: Vec<BindingInfo>,
    /// The entry point's stage: `compute`, `vertex` or `fragment`.
    pub stage: &'static str,
    /// Size of the push-constant block in bytes (0 when there is none).
    pub push_constant_size: u32,
    /// `local_size_x/y/z` (zero for the graphics stages).
    pub workgroup_size: [u32; 3],
    /// Bytes of `shared` (workgroup) variables, summed (checked against
    /// `maxComputeSharedMemorySize`).
    pub shared_memory_bytes: u64,
    /// The SPIR-V capabilities the module declares (`OpCapability`), by name, checked against
    /// the device's enabled features before a pipeline is made.
    pub capabilities: Vec<String>,
    /// What naga's validator objected to, if anything (informational: see [`reflect`]).
    pub naga_validation: Option<String>,
}

fn dims(dim: ImageDimension) -> u32 {
    match dim {
        ImageDimension::D1 => 1,
        ImageDimension::D2 | ImageDimension::Cube => 2,
        ImageDimension::D3 => 3,
    }
}

/// Parses and validates `spirv` with naga and extracts its interface.
pub fn reflect(shader: &str, spirv: &[u32]) -> Result<Reflection, ShaderError> {
    let (module, validation) = parse(shader, spirv)?;
    let mut layouter = naga::proc::Layouter::default();
    layouter
        .update(module.to_ctx())
        .map_err(|e| ShaderError::Naga {
            shader: shader.to_string(),
            stage: "layout",
            message: e.to_string(),
        })?;
    let mut bindings = Vec::new();
    let mut push_constant_size = 0u32;
    let mut shared_memory_bytes = 0u64;
    for (_, var) in module.global_variables.iter() {
        if var.space == AddressSpace::Immediate {
            push_constant_size = layouter[var.ty].size;
            continue;
        }
        if var.space == AddressSpace::WorkGroup {
            shared_memory_bytes += layouter[var.ty].size as u64;
            continue;
        }
        let Some(rb) = &var.binding else { continue };
        bindings.push(BindingInfo {
            set: rb.group,
            binding: rb.binding,
            name: var.name.clone(),
            kind: resource_kind(shader, &module, &layouter, var, rb)?,
        });
    }
    bindings.sort_by_key(|b| (b.set, b.binding));
    let entry = module
        .entry_points
        .first()
        .ok_or_else(|| ShaderError::Interface {
            shader: shader.to_string(),
            message: "no entry point".into(),
        })?;
    let stage = match entry.stage {
        naga::ShaderStage::Compute => "compute",
        naga::ShaderStage::Vertex => "vertex",
        naga::ShaderStage::Fragment => "fragment",
        other => {
            return Err(ShaderError::Interface {
                shader: shader.to_string(),
                message: format!("unsupported entry point stage {other:?}"),
            })
        }
    };
    Ok(Reflection {
        bindings,
        stage,
        push_constant_size,
        workgroup_size: entry.workgroup_size,
        shared_memory_bytes,
        capabilities: super::spirv::capabilities(spirv)
            .into_iter()
            .map(super::spirv::capability_display)
            .collect(),
        naga_validation: validation,
    })
}

/// The module of `spirv` as naga reads it, and naga's validator's findings. The validator
/// enforces WGSL's rules too (it refuses `writeonly` buffers, for one), so its findings are
/// reported, not fatal: the SPIR-V itself is checked by glslang and, at pipeline creation, by
/// the validation layer.
fn parse(shader: &str, spirv: &[u32]) -> Result<(naga::Module, Option<String>), ShaderError> {
    let options = naga::front::spv::Options {
        adjust_coordinate_space: false,
        strict_capabilities: false,
        block_ctx_dump_prefix: None,
    };
    let bytes: &[u8] = bytemuck::cast_slice(spirv);
    let module =
        naga::front::spv::parse_u8_slice(bytes, &options).map_err(|e| ShaderError::Naga {
            shader: shader.to_string(),
            stage: "parse",
            message: e.to_string(),
        })?;
    let validation = naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::all(),
    )
    .validate(&module)
    .err()
    .map(|e| format!("{:?}", e.into_inner()));
    if let Some(v) = &validation {
        log::debug!("shader {shader}: naga validation: {v}");
    }
    Ok((module, validation))
}

/// Fixed size of a block: a trailing runtime array counts one element.
fn min_size(
    module: &naga::Module,
    layouter: &naga::proc::Layouter,
    ty: naga::Handle<naga::Type>,
) -> u64 {
    match &module.types[ty].inner {
        TypeInner::Struct { members, span } => match members.last() {
            Some(last) => match module.types[last.ty].inner {
                TypeInner::Array {
                    size: ArraySize::Dynamic,
                    stride,
                    ..
                } => last.offset as u64 + stride as u64,
                _ => *span as u64,
            },
            None => *span as u64,
        },
        TypeInner::Array {
            size: ArraySize::Dynamic,
            stride,
            ..
        } => *stride as u64,
        _ => layouter[ty].size as u64,
    }
}

/// What the bound variable `var` (at `rb`) is: a storage or uniform buffer, a sampler, a
/// sampled or storage image; other handle types and address spaces are refused by name.
fn resource_kind(
    shader: &str,
    module: &naga::Module,
    layouter: &naga::proc::Layouter,
    var: &naga::GlobalVariable,
    rb: &naga::ResourceBinding,
) -> Result<ResourceKind, ShaderError> {
    let interface_err = |message: String| ShaderError::Interface {
        shader: shader.to_string(),
        message,
    };
    Ok(match var.space {
        AddressSpace::Storage { access } => ResourceKind::StorageBuffer {
            read_only: !access.contains(naga::StorageAccess::STORE),
            min_size: min_size(module, layouter, var.ty),
        },
        AddressSpace::Uniform => ResourceKind::UniformBuffer {
            size: layouter[var.ty].size as u64,
        },
        AddressSpace::Handle => match &module.types[var.ty].inner {
            TypeInner::Sampler { .. } => ResourceKind::Sampler,
            TypeInner::Image {
                dim,
                arrayed: false,
                class: ImageClass::Sampled { .. },
            } => ResourceKind::SampledImage { dims: dims(*dim) },
            TypeInner::Image {
                dim,
                arrayed: false,
                class: ImageClass::Storage { format, .. },
            } => ResourceKind::StorageImage {
                dims: dims(*dim),
                format: format!("{format:?}"),
            },
            other => {
                return Err(interface_err(format!(
                    "set {} binding {}: unsupported handle type {other:?}",
                    rb.group, rb.binding
                )))
            }
        },
        other => {
            return Err(interface_err(format!(
                "set {} binding {}: unsupported address space {other:?}",
                rb.group, rb.binding
            )))
        }
    })
}
