//! The Vulkan host itself: validation canary, reflection-checked bindings, buffer and image
//! round trips, and limits enforced before anything reaches the GPU.

mod common;

use ash::vk;
use texmap::gpu::{Binding, BufferDesc, ImageDesc, ImageDim};

#[test]
fn validation_layer_is_on_and_its_errors_are_collected() {
    // Its own device: the deliberate error must not reach the other tests' canaries.
    let gpu = &texmap::gpu::Gpu::new(&texmap::gpu::GpuOptions {
        validation: true,
        ..texmap::gpu::GpuOptions::from_env()
    })
    .expect("a Vulkan device (run tools/setup.sh)");
    assert!(
        gpu.validation_enabled(),
        "tests need VK_LAYER_KHRONOS_validation: run tools/setup.sh (vulkan-validationlayers)"
    );
    // maxAnisotropy above the device limit violates VUID-VkSamplerCreateInfo-anisotropyEnable-01071.
    let info = vk::SamplerCreateInfo::default()
        .anisotropy_enable(true)
        .max_anisotropy(gpu.info().max_sampler_anisotropy * 4.0);
    let _sampler = gpu.create_sampler(&info, "canary sampler").unwrap();
    let errors = gpu.take_validation_errors();
    assert!(
        errors.iter().any(|e| e.contains("01071")),
        "the canary error was not collected: {errors:?}"
    );
}

#[test]
fn buffer_round_trip_is_exact() {
    let gpu = common::gpu();
    let data: Vec<u32> = (0..10_000u32).map(|i| i.wrapping_mul(2654435761)).collect();
    let buf = gpu
        .upload_buffer("round trip", vk::BufferUsageFlags::STORAGE_BUFFER, &data)
        .unwrap();
    assert_eq!(gpu.read_buffer::<u32>(&buf).unwrap(), data);
    common::assert_no_validation_errors(gpu);
}

/// Direct host access (the buffer's own mapping, lavapipe's coherent memory) and staging
/// copies are interchangeable: every pairing of writer and reader, and a dispatch's output read
/// either way, gives the same bytes, with validation on.
#[test]
fn direct_and_staged_transfers_agree() {
    // Its own device: the switch is per device and the other tests share theirs.
    let gpu = &texmap::gpu::Gpu::new(&texmap::gpu::GpuOptions {
        validation: true,
        ..texmap::gpu::GpuOptions::from_env()
    })
    .expect("a Vulkan device (run tools/setup.sh)");
    assert!(
        gpu.direct_host_access(),
        "direct host access is the default"
    );
    let data: Vec<u32> = (0..4096u32).map(|i| i.wrapping_mul(2654435761)).collect();
    let buf = gpu
        .create_buffer(&BufferDesc::storage("direct vs staged", 4 * 4096))
        .unwrap();
    for (write_direct, read_direct) in [(true, true), (true, false), (false, true), (false, false)]
    {
        gpu.write_buffer(&buf, &vec![0u32; 4096]).unwrap();
        gpu.set_direct_host_access(write_direct);
        gpu.write_buffer(&buf, &data).unwrap();
        gpu.set_direct_host_access(read_direct);
        let back: Vec<u32> = gpu.read_buffer(&buf).unwrap();
        assert_eq!(
            back, data,
            "write direct {write_direct}, read direct {read_direct}"
        );
    }
    // A GPU write read back both ways: the fill runs on the device, not through a mapping.
    gpu.fill_buffer(&buf, 0xdead_beef).unwrap();
    for direct in [true, false] {
        gpu.set_direct_host_access(direct);
        let back: Vec<u32> = gpu.read_buffer(&buf).unwrap();
        assert!(
            back.iter().all(|&v| v == 0xdead_beef),
            "read direct {direct}"
        );
    }
    common::assert_no_validation_errors(gpu);
}

#[test]
fn image_round_trip_is_exact_for_2d_and_3d() {
    let gpu = common::gpu();
    for (dim, extent) in [(ImageDim::D2, [13, 7, 1]), (ImageDim::D3, [5, 4, 3])] {
        let img = gpu
            .create_image(&ImageDesc {
                name: format!("{dim:?} round trip"),
                dim,
                extent,
                format: vk::Format::R8G8B8A8_UNORM,
                mip_levels: 1,
                usage: vk::ImageUsageFlags::SAMPLED,
            })
            .unwrap();
        let n = (extent[0] * extent[1] * extent[2] * 4) as usize;
        let bytes: Vec<u8> = (0..n).map(|i| (i * 7 % 251) as u8).collect();
        gpu.upload_image(&img, 0, &bytes).unwrap();
        assert_eq!(gpu.read_image(&img, 0).unwrap(), bytes);
        assert!(
            gpu.upload_image(&img, 0, &bytes[1..]).is_err(),
            "size is checked"
        );
    }
    common::assert_no_validation_errors(gpu);
}

#[test]
fn images_created_with_their_bytes_read_back_exactly() {
    let gpu = common::gpu();
    let desc = ImageDesc {
        name: "filled".into(),
        dim: ImageDim::D2,
        extent: [9, 5, 1],
        format: vk::Format::R32G32B32A32_UINT,
        mip_levels: 1,
        usage: vk::ImageUsageFlags::SAMPLED,
    };
    let bytes: Vec<u8> = (0..9 * 5 * 16).map(|i| (i * 13 % 251) as u8).collect();
    // Written into the staging buffer by the caller (the rasterizer's records), and copied.
    let filled = gpu
        .create_image_filled(&desc, |dst| {
            assert_eq!(dst.len(), bytes.len(), "the fill sees level 0's bytes");
            dst.copy_from_slice(&bytes);
            Ok(())
        })
        .unwrap();
    assert_eq!(gpu.read_image(&filled, 0).unwrap(), bytes);
    let copied = gpu.create_image_with_data(&desc, &bytes).unwrap();
    assert_eq!(gpu.read_image(&copied, 0).unwrap(), bytes);
    let e = gpu
        .create_image_with_data(&desc, &bytes[16..])
        .err()
        .expect("a short level 0 is refused");
    assert!(e.to_string().contains("704 bytes given, 720 needed"), "{e}");
    common::assert_no_validation_errors(gpu);
}

#[test]
fn images_over_the_device_limit_are_refused() {
    let gpu = common::gpu();
    let too_big = gpu.info().max_image_dimension_2d + 1;
    let e = gpu
        .create_image(&ImageDesc {
            name: "too big".into(),
            dim: ImageDim::D2,
            extent: [too_big, 1, 1],
            format: vk::Format::R8G8B8A8_UNORM,
            mip_levels: 1,
            usage: vk::ImageUsageFlags::SAMPLED,
        })
        .err()
        .expect("refused");
    assert!(e.to_string().contains("device's limit"), "{e}");
    common::assert_no_validation_errors(gpu);
}

#[test]
fn bindings_are_checked_against_reflection() {
    let gpu = common::gpu();
    let kernel = gpu.kernel("procedural", &[]).unwrap();
    let p = texmap::params::procedural::ProceduralParams::checkerboard(4, 4, 2);
    let push = bytemuck::bytes_of(&p);
    let small = gpu
        .create_buffer(&BufferDesc::storage("small", 64))
        .unwrap();
    // Missing binding.
    let e = gpu
        .dispatch(&kernel, &[], push, [1, 1, 1])
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("procedural") && e.contains("binding 0") && e.contains("not bound"),
        "{e}"
    );
    // Undeclared binding.
    let e = gpu
        .dispatch(
            &kernel,
            &[Binding::Buffer(0, &small), Binding::Buffer(3, &small)],
            push,
            [1, 1, 1],
        )
        .unwrap_err()
        .to_string();
    assert!(e.contains("binding 3") && e.contains("not declared"), "{e}");
    // Wrong push-constant size.
    let e = gpu
        .dispatch(
            &kernel,
            &[Binding::Buffer(0, &small)],
            &push[..16],
            [1, 1, 1],
        )
        .unwrap_err()
        .to_string();
    assert!(e.contains("push constants") && e.contains("48"), "{e}");
    // Wrong resource kind.
    let img = gpu
        .create_image(&ImageDesc {
            name: "not a buffer".into(),
            dim: ImageDim::D2,
            extent: [1, 1, 1],
            format: vk::Format::R8G8B8A8_UNORM,
            mip_levels: 1,
            usage: vk::ImageUsageFlags::SAMPLED,
        })
        .unwrap();
    let e = gpu
        .dispatch(&kernel, &[Binding::SampledImage(0, &img)], push, [1, 1, 1])
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("binding 0") && e.contains("sampled image"),
        "{e}"
    );
    // Too many workgroups.
    assert!(gpu
        .dispatch(
            &kernel,
            &[Binding::Buffer(0, &small)],
            push,
            [u32::MAX, 1, 1]
        )
        .is_err());
    common::assert_no_validation_errors(gpu);
}

#[test]
fn dispatch_reports_gpu_time() {
    let gpu = common::gpu();
    let kernel = gpu.kernel("spin", &[]).unwrap();
    let out = gpu
        .create_buffer(&BufferDesc::storage("spin out", 64))
        .unwrap();
    // Real work (64 invocations of 10000 steps), so the GPU time is measurable; it is spent
    // between recording and the fence, so it cannot exceed the host's wall time of the submit.
    let stats = gpu
        .dispatch_timed(
            &kernel,
            &[Binding::Buffer(0, &out)],
            &10_000u32.to_ne_bytes(),
            [1, 1, 1],
            true,
        )
        .unwrap();
    let ns = stats
        .gpu_ns
        .expect("lavapipe's compute queue has timestamps");
    let wall = stats.wall.as_nanos() as f64;
    assert!(ns > 0.0 && ns <= wall, "GPU {ns} ns, wall {wall} ns");
    assert!(gpu.fence_round_trip().is_ok());
    common::assert_no_validation_errors(gpu);
}

#[test]
fn dropped_resources_leave_no_allocation_behind() {
    // Its own device, so other tests' allocations do not count.
    let gpu = texmap::gpu::Gpu::new(&texmap::gpu::GpuOptions {
        validation: true,
        ..texmap::gpu::GpuOptions::from_env()
    })
    .expect("a Vulkan device (run tools/setup.sh)");
    assert_eq!(gpu.live_allocations().0, 0);
    {
        let buf = gpu
            .upload_buffer(
                "leak check",
                vk::BufferUsageFlags::STORAGE_BUFFER,
                &[1u32; 256],
            )
            .unwrap();
        let img = gpu
            .create_image(&ImageDesc {
                name: "leak check".into(),
                dim: ImageDim::D2,
                extent: [8, 8, 1],
                format: vk::Format::R32_SFLOAT,
                mip_levels: 1,
                usage: vk::ImageUsageFlags::SAMPLED,
            })
            .unwrap();
        assert_eq!(gpu.read_buffer::<u32>(&buf).unwrap().len(), 256);
        let _ = gpu.read_image(&img, 0).unwrap();
        assert_eq!(
            gpu.live_allocations().0,
            2,
            "staging buffers are freed after each copy"
        );
    }
    assert_eq!(gpu.live_allocations(), (0, 0));
    assert!(gpu.take_validation_errors().is_empty());
}

/// A shader directory holding the given `(file, source)` pairs, removed when dropped.
struct TempShaders(std::path::PathBuf);

impl TempShaders {
    fn new(tag: &str, files: &[(&str, String)]) -> Self {
        let dir = std::env::temp_dir().join(format!("texmap-host-{tag}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        for (name, text) in files {
            std::fs::write(dir.join(name), text).unwrap();
        }
        Self(dir)
    }

    fn gpu(&self, disable: &[&str]) -> texmap::gpu::Gpu {
        texmap::gpu::Gpu::new(&texmap::gpu::GpuOptions {
            validation: true,
            shader_dir: Some(self.0.clone()),
            disable_features: disable.iter().map(|s| s.to_string()).collect(),
            ..texmap::gpu::GpuOptions::from_env()
        })
        .expect("a Vulkan device (run tools/setup.sh)")
    }
}

impl Drop for TempShaders {
    fn drop(&mut self) {
        std::fs::remove_dir_all(&self.0).ok();
    }
}

/// A shader whose arithmetic is in `double` (SPIR-V capability Float64).
const F64_SHADER: &str = "#version 460
layout(local_size_x = 1) in;
layout(set = 0, binding = 0) buffer Out { double v[]; } o;
void main() { o.v[0] = double(gl_GlobalInvocationID.x) * 1.5lf; }
";

#[test]
fn a_shader_needing_a_disabled_feature_is_refused_with_the_capability_named() {
    let dir = TempShaders::new("f64", &[("f64.comp", F64_SHADER.to_string())]);
    let gpu = dir.gpu(&["shaderFloat64"]);
    assert!(!gpu.info().shader_float64, "disabled on request");
    assert!(
        gpu.info()
            .feature("shaderFloat64")
            .is_some_and(|f| !f.enabled),
        "{:?}",
        gpu.info().feature("shaderFloat64")
    );
    let e = gpu.kernel("f64", &[]).err().expect("refused");
    assert!(matches!(e, texmap::gpu::GpuError::Capability { .. }), "{e}");
    let text = e.to_string();
    assert!(
        text.contains("f64") && text.contains("Float64") && text.contains("shaderFloat64"),
        "{text}"
    );
    // Refused before any pipeline existed: the layer saw nothing to object to.
    let errors = gpu.take_validation_errors();
    assert!(errors.is_empty(), "{errors:?}");
}

#[test]
fn no_feature_is_required() {
    assert!(texmap::gpu::REQUIRED_FEATURES.is_empty());
    let gpu = common::gpu();
    assert!(
        gpu.info().rank_reason.contains("highest-ranked"),
        "{}",
        gpu.info().rank_reason
    );
    // The rounding mode is declared exactly where the device lets a shader declare it.
    let fc = &gpu.info().float_controls;
    assert_eq!(fc.rte_f32_declared, fc.rounding_mode_rte[1]);
    assert!(gpu.info().features.iter().all(|f| !f.required));
    // The same double shader runs where fp64 is enabled (lavapipe has it).
    if gpu.info().shader_float64 {
        let dir = TempShaders::new("f64-on", &[("f64.comp", F64_SHADER.to_string())]);
        let gpu = dir.gpu(&[]);
        let out = gpu
            .create_buffer(&BufferDesc::storage("f64 out", 8))
            .unwrap();
        gpu.dispatch(
            &gpu.kernel("f64", &[]).unwrap(),
            &[Binding::Buffer(0, &out)],
            &[],
            [1, 1, 1],
        )
        .unwrap();
        assert_eq!(gpu.read_buffer::<f64>(&out).unwrap(), vec![0.0]);
        assert!(gpu.take_validation_errors().is_empty());
    }
    // An unknown feature cannot be disabled.
    let bad = "shaderFloat65";
    let e = texmap::gpu::Gpu::new(&texmap::gpu::GpuOptions {
        disable_features: vec![bad.to_string()],
        ..texmap::gpu::GpuOptions::from_env()
    })
    .err()
    .expect("refused");
    assert!(e.to_string().contains(bad), "{e}");
    common::assert_no_validation_errors(gpu);
}

#[test]
fn shaders_over_the_device_limits_are_refused_at_kernel_creation() {
    let info = common::gpu().info().clone();
    let shared_words = info.max_compute_shared_memory_size / 4 + 1;
    let push_words = info.max_push_constants_size / 4 + 1;
    let files = [
        (
            "shared.comp",
            format!(
                "#version 460\nlayout(local_size_x = 64) in;\nshared uint big[{shared_words}];\n\
                 layout(set = 0, binding = 0) buffer Out {{ uint v[]; }} o;\n\
                 void main() {{ big[gl_LocalInvocationID.x] = 1u; barrier(); \
                 o.v[gl_LocalInvocationID.x] = big[{} - gl_LocalInvocationID.x]; }}\n",
                shared_words - 1
            ),
        ),
        (
            "push.comp",
            format!(
                "#version 460\nlayout(local_size_x = 1) in;\n\
                 layout(push_constant) uniform P {{ uint w[{push_words}]; }} p;\n\
                 layout(set = 0, binding = 0) buffer Out {{ uint v[]; }} o;\n\
                 void main() {{ o.v[0] = p.w[{}]; }}\n",
                push_words - 1
            ),
        ),
        (
            // Each side within glslang's own limits, the product over the device's.
            "wide.comp",
            format!(
                "#version 460\nlayout(local_size_x = 32, local_size_y = 32, local_size_z = {}) in;\n\
                 void main() {{}}\n",
                info.max_compute_work_group_invocations / 1024 + 1
            ),
        ),
    ];
    let dir = TempShaders::new("limits", &files);
    let gpu = dir.gpu(&[]);
    for (shader, limit) in [
        ("shared", "maxComputeSharedMemorySize"),
        ("push", "maxPushConstantsSize"),
        ("wide", "maxComputeWorkGroup"),
    ] {
        let e = match gpu.kernel(shader, &[]) {
            Ok(_) => panic!("{shader}: a pipeline was made"),
            Err(e) => e.to_string(),
        };
        assert!(e.contains(shader) && e.contains(limit), "{shader}: {e}");
    }
    let errors = gpu.take_validation_errors();
    assert!(
        errors.is_empty(),
        "refused before Vulkan saw them: {errors:?}"
    );
}

#[test]
fn a_buffer_over_max_storage_buffer_range_is_refused_and_ranges_are_checked() {
    let gpu = common::gpu();
    let info = gpu.info();
    let limit = info.max_storage_buffer_range as u64;
    let kernel = gpu.kernel("spin", &[]).unwrap();
    // Creating a buffer over the range limit is legal; binding all of it is not.
    let big = gpu
        .create_buffer(&BufferDesc::storage("over the range", limit + (1 << 20)))
        .unwrap();
    let e = gpu
        .dispatch(
            &kernel,
            &[Binding::Buffer(0, &big)],
            &1u32.to_ne_bytes(),
            [1, 1, 1],
        )
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("maxStorageBufferRange") && e.contains(&limit.to_string()),
        "{e}"
    );
    // A range of it within the limit, at an aligned offset, is fine.
    let align = info.min_storage_buffer_offset_alignment.max(1);
    gpu.dispatch(
        &kernel,
        &[Binding::BufferRange(0, &big, 4 * align, limit)],
        &1u32.to_ne_bytes(),
        [1, 1, 1],
    )
    .unwrap();
    // A range over the limit, past the end, or misaligned is refused with the numbers.
    for (offset, size, expect) in [
        (0, limit + 4, "maxStorageBufferRange"),
        (limit, 2 << 20, "past its end"),
        (align + 1, 64, "minStorageBufferOffsetAlignment"),
    ] {
        let e = gpu
            .dispatch(
                &kernel,
                &[Binding::BufferRange(0, &big, offset, size)],
                &1u32.to_ne_bytes(),
                [1, 1, 1],
            )
            .unwrap_err()
            .to_string();
        assert!(e.contains(expect), "{offset}+{size}: {e}");
    }
    common::assert_no_validation_errors(gpu);
}

/// Waits that poll the fence first (the default), block at once, or poll past the work's end
/// all return the finished work: the same values (a deterministic noise grid, small and
/// large), and the fence round trip completes.
#[test]
fn polled_and_blocking_fence_waits_return_the_same_work() {
    use std::time::Duration;
    use texmap::gpu::ops::noise::{noise_grid, GpuNoiseTables};
    use texmap::params::noise::{NoiseKind, NoiseParams};
    let gpu = common::gpu();
    let t = texmap::reference::noise::NoiseTables::new(0);
    let gt = GpuNoiseTables::upload(gpu, &t).unwrap();
    let before = gpu.fence_poll();
    assert_eq!(before, texmap::gpu::GpuOptions::default().fence_poll);
    let grid = |n: u32| NoiseParams {
        kind: NoiseKind::Fbm as u32,
        octaves: 6,
        width: n,
        height: n,
        step: [0.05, 0.05, 0.0, 0.0],
        ..NoiseParams::default()
    };
    let mut results = Vec::new();
    for poll in [
        Duration::ZERO,
        Duration::from_micros(100),
        Duration::from_secs(2),
    ] {
        gpu.set_fence_poll(poll);
        for n in [4u32, 512] {
            let (v, _) = noise_grid(gpu, &gt, &grid(n)).unwrap();
            results.push((poll, n, v));
        }
        assert!(gpu.fence_round_trip().is_ok());
    }
    gpu.set_fence_poll(before);
    for (poll, n, v) in &results {
        let first = results.iter().find(|r| r.1 == *n).unwrap();
        let same = v
            .iter()
            .zip(&first.2)
            .all(|(a, b)| a.to_bits() == b.to_bits());
        assert!(
            same && v.len() == (n * n) as usize,
            "{n}^2 grid with a {poll:?} poll"
        );
        assert!(v.iter().any(|&x| x != 0.0), "{n}^2: no work written");
    }
    common::assert_no_validation_errors(gpu);
}
