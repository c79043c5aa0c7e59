//! texmap: texture mapping in GLSL compute shaders on Vulkan, held pixel by pixel against a CPU
//! reference in Rust.
//!
//! Layout: [`gpu`] is the thin Vulkan host, [`shader`] the GLSL toolchain (glslang + naga
//! reflection), `shaders/` (embedded) the GPU implementation, [`reference`](mod@reference) the CPU reference,
//! [`compare`] the comparison harness, [`cases`] the registry of named conformance cases shared by
//! the tests and `texmap conformance`. Each feature carries one name through all of them.
//!
//! The command line, the demo figures and the benchmarks belong to the `texmap` binary
//! (`src/main.rs` with its modules `cli`, `demo` and `bench`), not to this library. The default
//! feature `cli` only brings the binary's dependencies (clap, the benchmark anchors) and naga's
//! shader-language writers for `texmap shaders --emit`; `default-features = false` leaves the host,
//! the ops, the references, the harness, the cases and the runner.

pub mod budget;
pub mod cases;
pub mod compare;
pub mod conformance;
pub mod gpu;
pub mod mesh;
pub mod pair;
pub mod params;
pub mod points;
pub mod reference;
pub mod scene;
pub mod shader;
pub mod tangent;
pub mod testing;
pub mod texture;
