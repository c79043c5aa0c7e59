//! The shader toolchain: GLSL sources (embedded in the binary, or read from `--shader-dir`),
//! compute (`.comp`), vertex (`.vert`) and fragment (`.frag`) stages by file extension,
//! compiled to SPIR-V by glslang for Vulkan 1.2 / SPIR-V 1.5, then parsed and validated by naga,
//! whose reflection gives the descriptor layout, push-constant size and workgroup size.
//!
//! A process compiles each (source set, shader, defines) once: results are cached.

#[cfg(feature = "cli")]
pub mod emit;
pub mod reflect;
pub mod spirv;

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, OnceLock};

use glslang::include::{IncludeHandler, IncludeResult, IncludeType};
use glslang::{
    Compiler, CompilerOptions, ShaderInput, ShaderMessage, ShaderSource, ShaderStage,
    SourceLanguage, SpirvVersion, Target, VulkanVersion,
};

pub use reflect::{BindingInfo, Reflection, ResourceKind};

mod embedded {
    include!(concat!(env!("OUT_DIR"), "/embedded_shaders.rs"));
}

/// What can go wrong turning a GLSL file into a reflected SPIR-V module.
#[derive(Debug, thiserror::Error)]
pub enum ShaderError {
    /// The named shader or include does not exist in the source set.
    #[error("shader {name} not found in {origin}")]
    NotFound {
        /// Shader path relative to the shader root.
        name: String,
        /// Where it was looked for.
        origin: String,
    },
    /// glslang rejected the source; `location` is `file:line` where glslang gave one.
    #[error("{location}: {message}")]
    Compile {
        /// `file:line` of the first error.
        location: String,
        /// glslang's messages, errors only.
        message: String,
    },
    /// naga could not parse or validate the SPIR-V glslang produced.
    #[error("shader {shader}: naga {stage}: {message}")]
    Naga {
        /// Shader name.
        shader: String,
        /// "parse" or "validation".
        stage: &'static str,
        /// naga's message.
        message: String,
    },
    /// The shader's interface is outside what the host supports.
    #[error("shader {shader}: {message}")]
    Interface {
        /// Shader name.
        shader: String,
        /// What is unsupported.
        message: String,
    },
    /// glslang could not be initialised.
    #[error("glslang could not be initialised")]
    NoCompiler,
}

/// Where shader sources come from.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub enum ShaderSet {
    /// The sources built into the binary.
    Embedded,
    /// A directory on disk, laid out like `shaders/` (for editing GLSL without rebuilding).
    Dir(PathBuf),
}

impl ShaderSet {
    /// `Dir` when `dir` is given, else `Embedded`.
    pub fn from_option(dir: Option<&Path>) -> Self {
        match dir {
            Some(d) => ShaderSet::Dir(d.to_path_buf()),
            None => ShaderSet::Embedded,
        }
    }

    /// The path a source file is shown under in messages: `shaders/<file>` for the embedded
    /// copies (their place in the repository), `<dir>/<file>` for a shader directory.
    pub fn display_path(&self, file: &str) -> String {
        match self {
            ShaderSet::Embedded => format!("shaders/{file}"),
            ShaderSet::Dir(d) => d.join(file).display().to_string(),
        }
    }

    fn origin(&self) -> String {
        match self {
            ShaderSet::Embedded => "the embedded shaders".to_string(),
            ShaderSet::Dir(d) => d.display().to_string(),
        }
    }

    /// Reads one source file (`sample2d.comp`, `common/sampler.glsl`).
    pub fn source(&self, name: &str) -> Result<String, ShaderError> {
        let not_found = || ShaderError::NotFound {
            name: name.to_string(),
            origin: self.origin(),
        };
        match self {
            ShaderSet::Embedded => embedded::EMBEDDED
                .iter()
                .find(|(n, _)| *n == name)
                .map(|(_, text)| text.to_string())
                .ok_or_else(not_found),
            ShaderSet::Dir(dir) => {
                if name.contains("..") {
                    return Err(not_found());
                }
                std::fs::read_to_string(dir.join(name)).map_err(|_| not_found())
            }
        }
    }

    /// The compute shaders (`*.comp`) in this set, sorted, without extension.
    pub fn compute_shaders(&self) -> Result<Vec<String>, ShaderError> {
        let mut names: Vec<String> = match self {
            ShaderSet::Embedded => embedded::EMBEDDED
                .iter()
                .filter_map(|(n, _)| n.strip_suffix(".comp"))
                .map(str::to_string)
                .collect(),
            ShaderSet::Dir(dir) => std::fs::read_dir(dir)
                .map_err(|_| ShaderError::NotFound {
                    name: "*.comp".into(),
                    origin: self.origin(),
                })?
                .filter_map(|e| e.ok())
                .filter_map(|e| {
                    let name = e.file_name().to_string_lossy().to_string();
                    name.strip_suffix(".comp").map(str::to_string)
                })
                .collect(),
        };
        names.sort();
        Ok(names)
    }
}

impl ShaderSet {
    /// The vertex and fragment shaders (`*.vert`, `*.frag`) in this set, sorted, with their
    /// extension (the name [`compile`] takes for them).
    pub fn graphics_shaders(&self) -> Result<Vec<String>, ShaderError> {
        let graphics = |n: &str| n.ends_with(".vert") || n.ends_with(".frag");
        let mut names: Vec<String> = match self {
            ShaderSet::Embedded => embedded::EMBEDDED
                .iter()
                .map(|(n, _)| n.to_string())
                .filter(|n| graphics(n) && !n.contains('/'))
                .collect(),
            ShaderSet::Dir(dir) => std::fs::read_dir(dir)
                .map_err(|_| ShaderError::NotFound {
                    name: "*.vert, *.frag".into(),
                    origin: self.origin(),
                })?
                .filter_map(|e| e.ok())
                .map(|e| e.file_name().to_string_lossy().to_string())
                .filter(|n| graphics(n))
                .collect(),
        };
        names.sort();
        Ok(names)
    }

    /// The embedded shaders this set lacks (empty for the embedded set; compute shaders by
    /// name, vertex and fragment shaders with their extension): a `--shader-dir`
    /// replaces the embedded sources wholesale, so every shader texmap runs must be there.
    pub fn missing_shaders(&self) -> Result<Vec<String>, ShaderError> {
        if *self == ShaderSet::Embedded {
            return Ok(Vec::new());
        }
        let mut have = self.compute_shaders()?;
        // A directory without graphics shaders only lacks them (not every --shader-dir has them).
        have.extend(self.graphics_shaders().unwrap_or_default());
        let mut want = ShaderSet::Embedded.compute_shaders()?;
        want.extend(ShaderSet::Embedded.graphics_shaders()?);
        Ok(want.into_iter().filter(|n| !have.contains(n)).collect())
    }
}

/// A compiled, validated and reflected shader (compute, vertex or fragment).
#[derive(Debug)]
pub struct CompiledShader {
    /// Shader name: without extension for compute (`sample2d`), with it for the graphics
    /// stages (`raster_driver.vert`).
    pub name: String,
    /// The `#define`s it was compiled with.
    pub defines: Vec<(String, String)>,
    /// SPIR-V words.
    pub spirv: Vec<u32>,
    /// Interface as naga sees it.
    pub reflection: Reflection,
}

type CacheKey = (ShaderSet, String, Vec<(String, String)>);

fn cache() -> &'static Mutex<HashMap<CacheKey, Arc<CompiledShader>>> {
    static CACHE: OnceLock<Mutex<HashMap<CacheKey, Arc<CompiledShader>>>> = OnceLock::new();
    CACHE.get_or_init(Default::default)
}

/// Forgets every compiled shader, so the next [`compile`] reads the sources again (`texmap
/// watch` after a save; a `Gpu` caches its pipelines separately, so open a new one too).
pub fn forget_compiled() {
    cache().lock().unwrap().clear();
}

/// Every variant compiled so far in this process, sorted by name and defines.
pub fn compiled_variants() -> Vec<Arc<CompiledShader>> {
    let mut v: Vec<_> = cache().lock().unwrap().values().cloned().collect();
    v.sort_by(|a, b| (&a.name, &a.defines).cmp(&(&b.name, &b.defines)));
    v
}

/// The file and glslang stage of shader `name`: `<name>.comp` (compute) unless `name` ends in
/// `.vert` (vertex), `.frag` (fragment) or `.comp`.
pub fn stage_of(name: &str) -> (String, ShaderStage) {
    match name.rsplit_once('.') {
        Some((_, "vert")) => (name.to_string(), ShaderStage::Vertex),
        Some((_, "frag")) => (name.to_string(), ShaderStage::Fragment),
        Some((_, "comp")) => (name.to_string(), ShaderStage::Compute),
        _ => (format!("{name}.comp"), ShaderStage::Compute),
    }
}

/// Compiles shader `name` (see [`stage_of`]: `shaders/<name>.comp`, or a `.vert` / `.frag`
/// file named with its extension) with `defines`, once per process.
pub fn compile(
    set: &ShaderSet,
    name: &str,
    defines: &[(String, String)],
) -> Result<Arc<CompiledShader>, ShaderError> {
    let key = (set.clone(), name.to_string(), defines.to_vec());
    if let Some(hit) = cache().lock().unwrap().get(&key) {
        return Ok(hit.clone());
    }
    let compiled = Arc::new(compile_uncached(set, name, defines)?);
    cache().lock().unwrap().insert(key, compiled.clone());
    Ok(compiled)
}

struct Includer<'a> {
    set: &'a ShaderSet,
    missing: Option<String>,
}

impl IncludeHandler for Includer<'_> {
    fn include(
        &mut self,
        _ty: IncludeType,
        header: &str,
        _includer: &str,
        _depth: usize,
    ) -> Option<IncludeResult> {
        match self.set.source(header) {
            Ok(data) => Some(IncludeResult {
                name: header.to_string(),
                data,
            }),
            Err(_) => {
                self.missing = Some(header.to_string());
                None
            }
        }
    }
}

fn compile_uncached(
    set: &ShaderSet,
    name: &str,
    defines: &[(String, String)],
) -> Result<CompiledShader, ShaderError> {
    let (file, stage) = stage_of(name);
    let text = set.source(&file)?;
    let compiler = Compiler::acquire().ok_or(ShaderError::NoCompiler)?;
    let source = ShaderSource::from(text);
    let options = CompilerOptions {
        source_language: SourceLanguage::GLSL,
        target: Target::Vulkan {
            version: VulkanVersion::Vulkan1_2,
            spirv_version: SpirvVersion::SPIRV1_5,
        },
        // No debug info: naga is handed plain SPIR-V.
        messages: ShaderMessage::DEFAULT
            | ShaderMessage::VULKAN_RULES
            | ShaderMessage::SPV_RULES
            | ShaderMessage::CASCADING_ERRORS,
        version_profile: None,
    };
    let macro_defs: Vec<(&str, Option<&str>)> = defines
        .iter()
        .map(|(k, v)| (k.as_str(), Some(v.as_str())))
        .collect();
    let mut includer = Includer { set, missing: None };
    let to_compile_error = |log: String, missing: &Option<String>| {
        if let Some(m) = missing {
            return ShaderError::NotFound {
                name: m.clone(),
                origin: set.origin(),
            };
        }
        compile_error(set, &file, &log)
    };
    let input = ShaderInput::new(
        &source,
        stage,
        &options,
        Some(&macro_defs[..]),
        Some(&mut includer),
    )
    .map_err(|e| compile_error(set, &file, &e.to_string()))?;
    let shader = compiler
        .create_shader(input)
        .map_err(|e| to_compile_error(glslang_log(&e), &None))?;
    let mut program = compiler.create_program();
    program.add_shader(&shader);
    let spirv = program
        .compile(stage)
        .map_err(|e| to_compile_error(glslang_log(&e), &None))?;
    let reflection = reflect::reflect(name, &spirv)?;
    Ok(CompiledShader {
        name: name.to_string(),
        defines: defines.to_vec(),
        spirv,
        reflection,
    })
}

fn glslang_log(e: &glslang::error::GlslangError) -> String {
    use glslang::error::GlslangError as G;
    match e {
        G::PreprocessError(l) | G::ParseError(l) | G::MapIoError(l) | G::LinkError(l) => {
            l.log.clone()
        }
        other => other.to_string(),
    }
}

/// Turns glslang's log (`ERROR: 0:12: 'x' : undeclared identifier`, or
/// `ERROR: common/a.glsl:3: ...` inside an include) into `file:line: message`, the file shown
/// where it lives (`shaders/...` embedded, the directory's path for `--shader-dir`).
fn compile_error(set: &ShaderSet, file: &str, log: &str) -> ShaderError {
    let errors: Vec<&str> = log
        .lines()
        .filter(|l| {
            l.starts_with("ERROR:")
                && !l.contains("compilation terminated")
                && !l.contains("compilation errors")
        })
        .collect();
    let first = errors.first().copied().unwrap_or(log.trim());
    let rest = first.trim_start_matches("ERROR:").trim();
    let mut parts = rest.splitn(3, ':');
    let (src, line, msg) = (parts.next(), parts.next(), parts.next());
    let location = match (src, line.and_then(|l| l.trim().parse::<u32>().ok())) {
        (Some(s), Some(n)) => {
            let s = s.trim();
            let shown = if s == "0" || s.is_empty() {
                set.display_path(file)
            } else {
                set.display_path(s)
            };
            format!("{shown}:{n}")
        }
        _ => set.display_path(file),
    };
    let message = match msg {
        Some(m) if location.contains(':') => m.trim().to_string(),
        _ => rest.to_string(),
    };
    let more = if errors.len() > 1 {
        format!(" (+{} more errors)", errors.len() - 1)
    } else {
        String::new()
    };
    ShaderError::Compile {
        location,
        message: format!("{message}{more}"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn error_location_names_file_and_line() {
        let e = compile_error(
            &ShaderSet::Embedded,
            "x.comp",
            "ERROR: 0:7: 'foo' : undeclared identifier\nERROR: 1 compilation errors.  No code generated.\n",
        );
        assert_eq!(
            e.to_string(),
            "shaders/x.comp:7: 'foo' : undeclared identifier"
        );
        let e = compile_error(
            &ShaderSet::Embedded,
            "x.comp",
            "ERROR: common/a.glsl:3: 'bar' : syntax error\n",
        );
        assert!(e.to_string().starts_with("shaders/common/a.glsl:3:"), "{e}");
        // A --shader-dir source is named where it is on disk, not where the embedded copy is.
        let dir = ShaderSet::Dir(PathBuf::from("/tmp/mine"));
        let e = compile_error(
            &dir,
            "x.comp",
            "ERROR: 0:7: 'foo' : undeclared identifier\n",
        );
        assert!(e.to_string().starts_with("/tmp/mine/x.comp:7:"), "{e}");
    }
}
