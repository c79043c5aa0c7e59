//! A few facts read straight from SPIR-V words, where naga's IR keeps none: the capabilities a
//! module declares (`OpCapability`), its execution modes (`OpExecutionMode`), the storage
//! classes its 64-bit atomics touch, and one edit,
//! declaring a float rounding mode on the entry point.
//!
//! Transcribed from the SPIR-V specification (unified 1.6): the physical layout (section 2.3),
//! the logical layout (section 2.4) and the enumerant values below.

/// SPIR-V's magic number, the first word of a module.
const MAGIC: u32 = 0x0723_0203;
/// Words before the first instruction: magic, version, generator, bound, schema.
const HEADER: usize = 5;

const OP_CAPABILITY: u32 = 17;
const OP_ENTRY_POINT: u32 = 15;
const OP_EXECUTION_MODE: u32 = 16;
const OP_EXECUTION_MODE_ID: u32 = 331;

/// Execution mode `RoundingModeRTE` (SPV_KHR_float_controls, core in SPIR-V 1.4).
pub const EXECUTION_MODE_ROUNDING_MODE_RTE: u32 = 4462;
/// Execution mode `RoundingModeRTZ`.
pub const EXECUTION_MODE_ROUNDING_MODE_RTZ: u32 = 4463;
/// Capability `RoundingModeRTE`.
pub const CAPABILITY_ROUNDING_MODE_RTE: u32 = 4467;

/// Names of the SPIR-V capabilities texmap knows (the Vulkan-relevant ones).
const CAPABILITY_NAMES: &[(u32, &str)] = &[
    (0, "Matrix"),
    (1, "Shader"),
    (4, "Addresses"),
    (5, "Linkage"),
    (6, "Kernel"),
    (8, "Float16Buffer"),
    (9, "Float16"),
    (10, "Float64"),
    (11, "Int64"),
    (12, "Int64Atomics"),
    (22, "Int16"),
    (25, "ImageGatherExtended"),
    (27, "StorageImageMultisample"),
    (28, "UniformBufferArrayDynamicIndexing"),
    (29, "SampledImageArrayDynamicIndexing"),
    (30, "StorageBufferArrayDynamicIndexing"),
    (31, "StorageImageArrayDynamicIndexing"),
    (34, "ImageCubeArray"),
    (37, "SampledRect"),
    (39, "Int8"),
    (40, "InputAttachment"),
    (41, "SparseResidency"),
    (42, "MinLod"),
    (43, "Sampled1D"),
    (44, "Image1D"),
    (45, "SampledCubeArray"),
    (46, "SampledBuffer"),
    (47, "ImageBuffer"),
    (49, "StorageImageExtendedFormats"),
    (50, "ImageQuery"),
    (51, "DerivativeControl"),
    (55, "StorageImageReadWithoutFormat"),
    (56, "StorageImageWriteWithoutFormat"),
    (61, "GroupNonUniform"),
    (62, "GroupNonUniformVote"),
    (63, "GroupNonUniformArithmetic"),
    (64, "GroupNonUniformBallot"),
    (65, "GroupNonUniformShuffle"),
    (66, "GroupNonUniformShuffleRelative"),
    (67, "GroupNonUniformClustered"),
    (68, "GroupNonUniformQuad"),
    (4433, "StorageBuffer16BitAccess"),
    (4434, "UniformAndStorageBuffer16BitAccess"),
    (4435, "StoragePushConstant16"),
    (4441, "VariablePointersStorageBuffer"),
    (4442, "VariablePointers"),
    (4448, "StorageBuffer8BitAccess"),
    (4449, "UniformAndStorageBuffer8BitAccess"),
    (4450, "StoragePushConstant8"),
    (4464, "DenormPreserve"),
    (4465, "DenormFlushToZero"),
    (4466, "SignedZeroInfNanPreserve"),
    (4467, "RoundingModeRTE"),
    (4468, "RoundingModeRTZ"),
    (5016, "Int64ImageEXT"),
    (5301, "ShaderNonUniform"),
    (5302, "RuntimeDescriptorArray"),
    (5345, "VulkanMemoryModel"),
    (5346, "VulkanMemoryModelDeviceScope"),
    (5347, "PhysicalStorageBufferAddresses"),
];

/// The name of capability `id`, `None` when texmap does not know it.
pub fn capability_name(id: u32) -> Option<&'static str> {
    CAPABILITY_NAMES
        .iter()
        .find(|(n, _)| *n == id)
        .map(|(_, name)| *name)
}

/// The display name of capability `id`: its name, or `Capability(N)`.
pub fn capability_display(id: u32) -> String {
    capability_name(id)
        .map(str::to_string)
        .unwrap_or_else(|| format!("Capability({id})"))
}

/// Instructions of `words` as (opcode, operands), `None` when the module is not SPIR-V or an
/// instruction's word count runs past the end.
fn instructions(words: &[u32]) -> Option<Vec<(u32, usize, &[u32])>> {
    if words.len() < HEADER || words[0] != MAGIC {
        return None;
    }
    let mut out = Vec::new();
    let mut i = HEADER;
    while i < words.len() {
        let count = (words[i] >> 16) as usize;
        let opcode = words[i] & 0xffff;
        if count == 0 || i + count > words.len() {
            return None;
        }
        out.push((opcode, i, &words[i + 1..i + count]));
        i += count;
    }
    Some(out)
}

/// The capabilities `words` declares, in module order (empty for a module that is not SPIR-V).
pub fn capabilities(words: &[u32]) -> Vec<u32> {
    instructions(words)
        .unwrap_or_default()
        .into_iter()
        .filter(|(op, _, operands)| *op == OP_CAPABILITY && !operands.is_empty())
        .map(|(_, _, operands)| operands[0])
        .collect()
}

/// The execution modes `words` declares: (mode, its literal operands).
pub fn execution_modes(words: &[u32]) -> Vec<(u32, Vec<u32>)> {
    instructions(words)
        .unwrap_or_default()
        .into_iter()
        .filter(|(op, _, o)| {
            (*op == OP_EXECUTION_MODE || *op == OP_EXECUTION_MODE_ID) && o.len() >= 2
        })
        .map(|(_, _, o)| (o[1], o[2..].to_vec()))
        .collect()
}

/// SPIR-V storage classes (section 3.7) that matter to 64-bit atomics.
pub mod storage_class {
    /// `Uniform` (a buffer block in older SPIR-V).
    pub const UNIFORM: u32 = 2;
    /// `Workgroup` (GLSL `shared`).
    pub const WORKGROUP: u32 = 4;
    /// `Image` (an `OpImageTexelPointer`).
    pub const IMAGE: u32 = 11;
    /// `StorageBuffer` (GLSL `buffer`).
    pub const STORAGE_BUFFER: u32 = 12;
    /// `PhysicalStorageBuffer` (buffer device addresses).
    pub const PHYSICAL_STORAGE_BUFFER: u32 = 5349;

    /// The storage class's name, or `StorageClass(N)`.
    pub fn name(class: u32) -> String {
        match class {
            UNIFORM => "Uniform".into(),
            WORKGROUP => "Workgroup".into(),
            IMAGE => "Image".into(),
            STORAGE_BUFFER => "StorageBuffer".into(),
            PHYSICAL_STORAGE_BUFFER => "PhysicalStorageBuffer".into(),
            other => format!("StorageClass({other})"),
        }
    }
}

const OP_TYPE_INT: u32 = 21;
const OP_TYPE_POINTER: u32 = 32;
/// `OpAtomicStore`: its pointer is the first operand (it has no result).
const OP_ATOMIC_STORE: u32 = 228;
/// Atomics with a result type, result id, then the pointer: `OpAtomicLoad` (227),
/// `OpAtomicExchange` .. `OpAtomicXor` (229..=242), `OpAtomicFMinEXT`/`FMaxEXT` (5614, 5615),
/// `OpAtomicFAddEXT` (6035).
fn atomic_with_result(op: u32) -> bool {
    op == 227 || (229..=242).contains(&op) || op == 5614 || op == 5615 || op == 6035
}
/// Instructions that make a pointer, with result type and result id first: `OpFunctionParameter`
/// (55), `OpVariable` (59), `OpImageTexelPointer` (60), `OpLoad` (61, variable pointers),
/// `OpAccessChain`, `OpInBoundsAccessChain`, `OpPtrAccessChain` (65..=67),
/// `OpInBoundsPtrAccessChain` (70), `OpCopyObject` (83).
fn makes_pointer(op: u32) -> bool {
    matches!(op, 55 | 59 | 60 | 61 | 65 | 66 | 67 | 70 | 83)
}

/// The storage classes of the memory that `words`' 64-bit integer atomics operate on, sorted
/// and without repeats: the pointer operand of every atomic instruction whose pointee is a
/// 64-bit `OpTypeInt`. Vulkan gates each class by its own feature (`StorageBuffer` and `Uniform`
/// by `shaderBufferInt64Atomics`, `Workgroup` by `shaderSharedInt64Atomics`; VUIDs
/// RuntimeSpirv-None-06278/06279), which the `Int64Atomics` capability alone does not say.
/// `None` in the list stands for an atomic whose pointer texmap could not follow.
pub fn int64_atomic_storage_classes(words: &[u32]) -> Vec<Option<u32>> {
    use std::collections::HashMap;
    let Some(insts) = instructions(words) else {
        return Vec::new();
    };
    let mut int_width: HashMap<u32, u32> = HashMap::new();
    // Pointer type id -> (storage class, pointee type id).
    let mut ptr_type: HashMap<u32, (u32, u32)> = HashMap::new();
    // Pointer value id -> its type id.
    let mut value_type: HashMap<u32, u32> = HashMap::new();
    for (op, _, o) in &insts {
        match *op {
            OP_TYPE_INT if o.len() >= 2 => {
                int_width.insert(o[0], o[1]);
            }
            OP_TYPE_POINTER if o.len() >= 3 => {
                ptr_type.insert(o[0], (o[1], o[2]));
            }
            op if makes_pointer(op) && o.len() >= 2 => {
                value_type.insert(o[1], o[0]);
            }
            _ => {}
        }
    }
    let mut out: Vec<Option<u32>> = Vec::new();
    for (op, _, o) in &insts {
        let pointer = match *op {
            OP_ATOMIC_STORE => o.first(),
            op if atomic_with_result(op) => o.get(2),
            _ => continue,
        };
        let Some(ty) = pointer.and_then(|p| value_type.get(p)) else {
            out.push(None);
            continue;
        };
        let Some(&(class, pointee)) = ptr_type.get(ty) else {
            out.push(None);
            continue;
        };
        if int_width.get(&pointee) == Some(&64) {
            out.push(Some(class));
        }
    }
    out.sort();
    out.dedup();
    out
}

/// `words` with `OpCapability RoundingModeRTE` and `OpExecutionMode RoundingModeRTE width` on
/// every entry point, so the driver rounds `width`-bit float results to nearest even. The module
/// must be SPIR-V 1.4 or later (float controls are core there; earlier ones would need
/// `OpExtension "SPV_KHR_float_controls"`). Unchanged when the module already declares a rounding
/// mode for `width`, or is not SPIR-V of at least 1.4.
pub fn with_rounding_mode_rte(words: &[u32], width: u32) -> Vec<u32> {
    let Some(insts) = instructions(words) else {
        return words.to_vec();
    };
    let (major, minor) = ((words[1] >> 16) & 0xff, (words[1] >> 8) & 0xff);
    let already = execution_modes(words).iter().any(|(mode, o)| {
        (*mode == EXECUTION_MODE_ROUNDING_MODE_RTE || *mode == EXECUTION_MODE_ROUNDING_MODE_RTZ)
            && o.first() == Some(&width)
    });
    if (major, minor) < (1, 4) || already {
        return words.to_vec();
    }
    let has_cap = capabilities(words).contains(&CAPABILITY_ROUNDING_MODE_RTE);
    let last_cap = insts
        .iter()
        .filter(|(op, ..)| *op == OP_CAPABILITY)
        .map(|(_, at, o)| at + 1 + o.len())
        .next_back();
    // Execution modes follow the entry points (logical layout, section 2.4).
    let entries: Vec<u32> = insts
        .iter()
        .filter(|(op, _, o)| *op == OP_ENTRY_POINT && o.len() >= 2)
        .map(|(_, _, o)| o[1])
        .collect();
    let after_entries = insts
        .iter()
        .filter(|(op, ..)| *op == OP_ENTRY_POINT)
        .map(|(_, at, o)| at + 1 + o.len())
        .next_back();
    let (Some(last_cap), Some(after_entries)) = (last_cap, after_entries) else {
        return words.to_vec();
    };
    let mut out = Vec::with_capacity(words.len() + 2 + 4 * entries.len());
    out.extend_from_slice(&words[..last_cap]);
    if !has_cap {
        out.extend_from_slice(&[(2 << 16) | OP_CAPABILITY, CAPABILITY_ROUNDING_MODE_RTE]);
    }
    out.extend_from_slice(&words[last_cap..after_entries]);
    for id in entries {
        out.extend_from_slice(&[
            (4 << 16) | OP_EXECUTION_MODE,
            id,
            EXECUTION_MODE_ROUNDING_MODE_RTE,
            width,
        ]);
    }
    out.extend_from_slice(&words[after_entries..]);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A minimal module: header, two capabilities, a memory model, an entry point, one mode.
    fn module() -> Vec<u32> {
        vec![
            MAGIC,
            0x0001_0500,
            0,
            10,
            0,
            (2 << 16) | OP_CAPABILITY,
            1,
            (2 << 16) | OP_CAPABILITY,
            10,
            (3 << 16) | 14, // OpMemoryModel Logical GLSL450
            0,
            1,
            (4 << 16) | OP_ENTRY_POINT, // GLCompute %5 "" (empty name, one word)
            5,
            5,
            0,
            (6 << 16) | OP_EXECUTION_MODE, // %5 LocalSize 1 1 1
            5,
            17,
            1,
            1,
            1,
        ]
    }

    #[test]
    fn capabilities_and_modes_are_read() {
        let m = module();
        assert_eq!(capabilities(&m), vec![1, 10]);
        assert_eq!(capability_display(10), "Float64");
        assert_eq!(capability_display(9999), "Capability(9999)");
        assert_eq!(execution_modes(&m), vec![(17, vec![1, 1, 1])]);
        assert!(capabilities(&[1, 2, 3]).is_empty(), "not SPIR-V");
    }

    #[test]
    fn rte_is_declared_once() {
        let m = with_rounding_mode_rte(&module(), 32);
        assert_eq!(capabilities(&m), vec![1, 10, CAPABILITY_ROUNDING_MODE_RTE]);
        let modes = execution_modes(&m);
        assert!(
            modes.contains(&(EXECUTION_MODE_ROUNDING_MODE_RTE, vec![32])),
            "{modes:?}"
        );
        assert_eq!(with_rounding_mode_rte(&m, 32), m, "idempotent");
        let mut old = module();
        old[1] = 0x0001_0300;
        assert_eq!(
            with_rounding_mode_rte(&old, 32),
            old,
            "SPIR-V 1.3 is left alone"
        );
    }
}
