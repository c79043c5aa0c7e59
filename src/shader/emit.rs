//! `texmap shaders --emit`: each compiled shader variant (name, defines) as SPIR-V and, through
//! naga, as WGSL, MSL or HLSL, so a shader developer can read what the host runs or carry a kernel
//! to another API. A variant naga cannot translate is listed with naga's reason.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use super::CompiledShader;

/// The language written beside the SPIR-V.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum Lang {
    /// SPIR-V only.
    Spv,
    /// WGSL (WebGPU).
    Wgsl,
    /// Metal Shading Language.
    Msl,
    /// HLSL (shader model 5.1).
    Hlsl,
}

impl Lang {
    fn ext(self) -> &'static str {
        match self {
            Lang::Spv => "spv",
            Lang::Wgsl => "wgsl",
            Lang::Msl => "metal",
            Lang::Hlsl => "hlsl",
        }
    }
}

/// What was written for one variant.
#[derive(Debug, Clone)]
pub struct Emitted {
    /// Shader name (`sample2d`).
    pub name: String,
    /// Its defines, `K=V` joined by spaces.
    pub defines: String,
    /// The SPIR-V file.
    pub spv: PathBuf,
    /// The translation, or naga's reason it has none.
    pub translation: Result<Option<PathBuf>, String>,
}

/// A stable file stem: the name, plus a hash of the defines when there are any (FNV-1a, so the
/// same variant gets the same file on every run).
fn stem(shader: &CompiledShader) -> String {
    if shader.defines.is_empty() {
        return shader.name.clone();
    }
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for (k, v) in &shader.defines {
        for b in k.bytes().chain([b'=']).chain(v.bytes()).chain([0]) {
            h = (h ^ b as u64).wrapping_mul(0x0100_0000_01b3);
        }
    }
    format!("{}-{:08x}", shader.name, h as u32)
}

/// Translates one variant's SPIR-V to `lang` through naga (`Ok(None)` for [`Lang::Spv`]). A
/// panic inside a naga back end is reported as the variant's reason, not a crash.
pub fn translate(shader: &CompiledShader, lang: Lang) -> Result<Option<String>, String> {
    std::panic::catch_unwind(|| translate_inner(shader, lang)).unwrap_or_else(|p| {
        let msg = p
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| p.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "unknown".into());
        Err(format!("naga's back end panicked: {msg}"))
    })
}

fn translate_inner(shader: &CompiledShader, lang: Lang) -> Result<Option<String>, String> {
    if lang == Lang::Spv {
        return Ok(None);
    }
    let options = naga::front::spv::Options {
        adjust_coordinate_space: false,
        strict_capabilities: false,
        block_ctx_dump_prefix: None,
    };
    let module = naga::front::spv::parse_u8_slice(bytemuck::cast_slice(&shader.spirv), &options)
        .map_err(|e| format!("naga could not read the SPIR-V: {e}"))?;
    let caps = match lang {
        Lang::Msl => naga::back::msl::supported_capabilities(),
        _ => naga::valid::Capabilities::all(),
    };
    let info = naga::valid::Validator::new(naga::valid::ValidationFlags::all(), caps)
        .validate(&module)
        .map_err(|e| format!("naga's validator refuses it: {:?}", e.into_inner()))?;
    let text = match lang {
        Lang::Spv => unreachable!(),
        Lang::Wgsl => {
            naga::back::wgsl::write_string(&module, &info, naga::back::wgsl::WriterFlags::empty())
                .map_err(|e| e.to_string())?
        }
        Lang::Msl => naga::back::msl::write_string(
            &module,
            &info,
            &naga::back::msl::Options::default(),
            &naga::back::msl::PipelineOptions::default(),
        )
        .map(|(s, _)| s)
        .map_err(|e| e.to_string())?,
        Lang::Hlsl => {
            let mut s = String::new();
            // Push constants become a root-constant cbuffer; register b0 of a space of its own
            // keeps it apart from the descriptor bindings (space 0, faked from set/binding).
            let options = naga::back::hlsl::Options {
                immediates_target: Some(naga::back::hlsl::BindTarget {
                    space: 1,
                    register: 0,
                    binding_array_size: None,
                    dynamic_storage_buffer_offsets_index: None,
                    restrict_indexing: false,
                }),
                ..Default::default()
            };
            let pipeline = naga::back::hlsl::PipelineOptions::default();
            naga::back::hlsl::Writer::new(&mut s, &options, &pipeline)
                .write(&module, &info, None)
                .map_err(|e| e.to_string())?;
            s
        }
    };
    Ok(Some(text))
}

/// Writes every variant in `shaders` into `dir` (SPIR-V, plus `lang`) and an index,
/// `variants.txt`: one line per variant with its defines, files and naga's verdict.
pub fn emit(
    shaders: &[std::sync::Arc<CompiledShader>],
    dir: &Path,
    lang: Lang,
) -> std::io::Result<Vec<Emitted>> {
    std::fs::create_dir_all(dir)?;
    let mut out = Vec::new();
    let mut index = String::new();
    for s in shaders {
        let stem = stem(s);
        let spv = dir.join(format!("{stem}.spv"));
        std::fs::write(&spv, bytemuck::cast_slice::<u32, u8>(&s.spirv))?;
        let translation = match translate(s, lang) {
            Ok(None) => Ok(None),
            Ok(Some(text)) => {
                let p = dir.join(format!("{stem}.{}", lang.ext()));
                std::fs::write(&p, text)?;
                Ok(Some(p))
            }
            Err(why) => Err(why),
        };
        let defines: Vec<String> = s.defines.iter().map(|(k, v)| format!("{k}={v}")).collect();
        let defines = defines.join(" ");
        let _ = writeln!(
            index,
            "{stem}\t{}\t{}\t{}",
            s.name,
            if defines.is_empty() { "-" } else { &defines },
            match &translation {
                Ok(Some(p)) => p.file_name().unwrap().to_string_lossy().into_owned(),
                Ok(None) => "spv only".into(),
                Err(why) => format!("not translated: {}", why.replace(['\n', '\t'], " ")),
            }
        );
        out.push(Emitted {
            name: s.name.clone(),
            defines,
            spv,
            translation,
        });
    }
    std::fs::write(dir.join("variants.txt"), index)?;
    Ok(out)
}
