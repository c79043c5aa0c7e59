//! texmap: texture mapping in GLSL compute shaders on Vulkan, held pixel by pixel against a CPU
//! reference in Rust.
//!
//! Layout: [`gpu`] is the thin Vulkan host, [`shader`] the GLSL toolchain (glslang + naga
//! reflection), `shaders/` (embedded) the GPU implementation, [`reference`](mod@reference) the CPU reference,
//! [`compare`] the comparison harness, [`cases`] the registry of named conformance cases shared by
//! the tests and `texmap conformance`. Each feature carries one name through all of them.
//!
//! The default feature `cli` adds the command line (`cli`), the demo figures (`demo`) and the
//! benchmarks (`bench`); `default-features = false` leaves the host, the ops, the references, the
//! harness and the cases, without clap or the benchmark anchors.

#[cfg(feature = "cli")]
pub mod bench;
pub mod budget;
pub mod cases;
#[cfg(feature = "cli")]
pub mod cli;
pub mod compare;
pub mod conformance;
#[cfg(feature = "cli")]
pub mod demo;
pub mod gpu;
pub mod mesh;
pub mod pair;
pub mod params;
pub mod points;
pub mod reference;
pub mod shader;
pub mod texture;
