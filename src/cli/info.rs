//! `texmap info`: every Vulkan device (usable or not, and which one a run picks), the opened
//! device in detail, and every shader's interface.

use anyhow::Result;

use super::{CliCtx, Outcome};
use crate::shader;

/// Arguments of `texmap info`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Print JSON instead of text: every device with its features, limits and the 64-bit shader
    /// variant it runs (`devices`, `shader_variant`), the opened one (`device`), and the shaders.
    #[arg(long)]
    pub json: bool,
}

/// Runs `texmap info`.
pub fn run(args: &Args, ctx: &CliCtx) -> Result<Outcome> {
    let devices = crate::gpu::Gpu::list_devices(&ctx.gpu_options()).map_err(|e| match e {
        e @ crate::gpu::GpuError::Invalid(_) => super::env_error(e),
        e => anyhow::Error::new(e).context("cannot list the Vulkan devices"),
    })?;
    if !args.json {
        // First, so that a device that cannot be opened is still listed with why.
        print_devices(&devices)?;
        outln!()?;
    }
    let gpu = ctx.gpu()?;
    let set = ctx.shader_set();
    let mut shaders = Vec::new();
    let graphics = set.graphics_shaders()?;
    for name in set.compute_shaders()?.into_iter().chain(graphics) {
        let compiled = shader::compile(&set, &name, &[])?;
        // Whether this device would run it (capabilities, limits); `texmap shaders` fails on it.
        let refused = gpu.check_shader(&compiled).err().map(|e| e.to_string());
        shaders.push((name, compiled.reflection.clone(), refused));
    }
    let info = gpu.info();
    if args.json {
        print_json(&devices, &gpu, &shaders)?;
    } else {
        print_limits(info)?;
        print_features(info, gpu.validation_enabled())?;
        outln!()?;
        for (name, r, refused) in &shaders {
            super::shaders::print_reflection(name, r)?;
            if let Some(why) = refused {
                outln!("    refused on this device: {why}")?;
            }
        }
    }
    ctx.check_validation(&gpu)?;
    Ok(Outcome::Success)
}

/// A shader as `texmap info` lists it: name, reflection, and why this device refuses it.
type ShaderRow = (String, crate::shader::Reflection, Option<String>);

/// `--json`: every device (each usable one with its 64-bit shader variant), the opened device,
/// the validation layer and the shaders.
fn print_json(
    devices: &[crate::gpu::DeviceEntry],
    gpu: &crate::gpu::Gpu,
    shaders: &[ShaderRow],
) -> Result<()> {
    let info = gpu.info();
    // Each usable device's 64-bit integer shader variant, as the text output names it.
    let mut listed = serde_json::to_value(devices)?;
    for (d, e) in listed.as_array_mut().into_iter().flatten().zip(devices) {
        let variant = e
            .info
            .as_ref()
            .filter(|_| e.refused.is_none())
            .map(|i| variant_json(i.int64_variant()));
        d["shader_variant"] = variant.unwrap_or(serde_json::Value::Null);
    }
    let mut device = serde_json::to_value(info)?;
    device["shader_variant"] = variant_json(info.int64_variant());
    let v = serde_json::json!({
        "devices": listed,
        "device": device,
        "validation": gpu.validation_enabled(),
        "shaders": shaders.iter().map(|(n, r, refused)| serde_json::json!({"name": n, "reflection": r, "refused": refused})).collect::<Vec<_>>(),
    });
    outln!("{}", serde_json::to_string_pretty(&v)?)?;
    Ok(())
}

/// The opened device's identity and limits, one per line.
fn print_limits(info: &crate::gpu::DeviceInfo) -> Result<()> {
    let i = info;
    // Names padded to 20 (the longer two run one space past).
    let rows = [
        ("device", format!("{} ({})", i.name, i.device_type)),
        ("chosen as", i.rank_reason.clone()),
        ("driver", i.driver.clone()),
        (
            "driver ID",
            format!("{} ({})", i.driver_id_name, i.driver_id),
        ),
        ("api version", i.api_version.clone()),
        ("conformance version", i.conformance_version.clone()),
        (
            "subTexelPrecisionBits",
            i.sub_texel_precision_bits.to_string(),
        ),
        ("mipmapPrecisionBits", i.mipmap_precision_bits.to_string()),
        (
            "subPixelPrecisionBits",
            i.sub_pixel_precision_bits.to_string(),
        ),
        (
            "viewportSubPixelBits",
            i.viewport_sub_pixel_bits.to_string(),
        ),
        ("maxSamplerLodBias", i.max_sampler_lod_bias.to_string()),
        (
            "max image 2D / 3D",
            format!(
                "{} / {}",
                i.max_image_dimension_2d, i.max_image_dimension_3d
            ),
        ),
        (
            "max storage buffer",
            format!(
                "{} bytes (offset alignment {})",
                i.max_storage_buffer_range, i.min_storage_buffer_offset_alignment
            ),
        ),
        (
            "max uniform buffer",
            format!(
                "{} bytes (offset alignment {})",
                i.max_uniform_buffer_range, i.min_uniform_buffer_offset_alignment
            ),
        ),
        (
            "push constants",
            format!("{} bytes", i.max_push_constants_size),
        ),
        (
            "shared memory",
            format!("{} bytes", i.max_compute_shared_memory_size),
        ),
        (
            "workgroup",
            format!(
                "{} invocations, size {:?}, {:?} groups",
                i.max_compute_work_group_invocations,
                i.max_compute_work_group_size,
                i.max_compute_work_group_count
            ),
        ),
        ("subgroup size", i.subgroup_size.to_string()),
        (
            "max anisotropy",
            format!(
                "{} (device limit {})",
                i.max_sampler_anisotropy, i.max_sampler_anisotropy_limit
            ),
        ),
        (
            "timestamps",
            format!(
                "{} ({} ns/tick, {} valid bits)",
                i.timestamps, i.timestamp_period_ns, i.timestamp_valid_bits
            ),
        ),
    ];
    for (name, value) in rows {
        outln!("{name:<20} {value}")?;
    }
    Ok(())
}

/// Float controls, features, the shader variant, storage-image support and the validation
/// layer.
fn print_features(info: &crate::gpu::DeviceInfo, validation: bool) -> Result<()> {
    let fc = &info.float_controls;
    let widths = |b: &[bool; 3]| {
        [16, 32, 64]
            .iter()
            .zip(b)
            .filter(|(_, on)| **on)
            .map(|(w, _)| w.to_string())
            .collect::<Vec<_>>()
            .join(",")
    };
    outln!(
        "float controls       RTE {{{}}} RTZ {{{}}} denorm-preserve {{{}}} flush-to-zero {{{}}} \
         signed-zero-inf-nan {{{}}}; rounding independence {}, denorm independence {}",
        widths(&fc.rounding_mode_rte),
        widths(&fc.rounding_mode_rtz),
        widths(&fc.denorm_preserve),
        widths(&fc.denorm_flush_to_zero),
        widths(&fc.signed_zero_inf_nan_preserve),
        fc.rounding_mode_independence,
        fc.denorm_behavior_independence
    )?;
    outln!("f32 rounding         {}", fc.rounding_note)?;
    outln!("features (+ enabled, - supported but disabled, . absent; * required):")?;
    for f in &info.features {
        let mark = match (f.enabled, f.supported) {
            (true, _) => '+',
            (false, true) => '-',
            (false, false) => '.',
        };
        outln!(
            "  {mark}{} {:<40} {}",
            if f.required { '*' } else { ' ' },
            f.name,
            f.purpose
        )?;
    }
    let v = info.int64_variant();
    outln!(
        "shader variant       INT64={} INT64_ATOMICS={} (64-bit integers and atomics where \
         enabled, else 32-bit words: the same results)",
        u8::from(v.int64),
        u8::from(v.atomics)
    )?;
    outln!(
        "storage image read/write without format: {} / {}",
        info.storage_image_read_without_format,
        info.storage_image_write_without_format
    )?;
    let fmts: Vec<String> = info
        .storage_image_formats
        .iter()
        .map(|(f, ok)| format!("{f}:{}", if *ok { "yes" } else { "no" }))
        .collect();
    outln!("storage-image formats {}", fmts.join(" "))?;
    outln!(
        "validation layer     {}",
        if validation { "on" } else { "off" }
    )?;
    Ok(())
}

/// A shader variant as JSON: its defines (`INT64`, `INT64_ATOMICS`, 0 or 1) and in words.
fn variant_json(v: crate::gpu::Int64Variant) -> serde_json::Value {
    serde_json::json!({
        "INT64": u8::from(v.int64),
        "INT64_ATOMICS": u8::from(v.atomics),
        "name": match (v.int64, v.atomics) {
            (true, true) => "64-bit integers and 64-bit atomics",
            (true, false) => "64-bit integers, 32-bit atomics",
            _ => "32-bit words (no shaderInt64)",
        },
    })
}

/// The device table: index, marks, name, type, Vulkan version, driver, and why a device is
/// unusable.
fn print_devices(devices: &[crate::gpu::DeviceEntry]) -> Result<()> {
    outln!(
        "devices ({}; * default, > picked by this run, #N for --device):",
        devices.len()
    )?;
    for d in devices {
        let driver = match (d.driver_name.as_str(), d.driver_id_name.as_str()) {
            ("", _) => String::new(),
            (n, "") => format!(", driver {n}"),
            (n, id) => format!(", driver {n} ({id})"),
        };
        outln!(
            "  #{:<2} {}{} {} ({}, Vulkan {}{driver}){}",
            d.index,
            if d.default { '*' } else { ' ' },
            if d.selected { '>' } else { ' ' },
            d.name,
            d.device_type,
            d.api_version,
            match &d.refused {
                Some(why) => format!(": unusable: {why}"),
                None => String::new(),
            }
        )?;
    }
    Ok(())
}
