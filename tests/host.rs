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
    let kernel = gpu.kernel("empty", &[]).unwrap();
    let stats = gpu.dispatch(&kernel, &[], &[], [1, 1, 1]).unwrap();
    assert!(stats.gpu_ns.is_some_and(|ns| ns >= 0.0));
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
