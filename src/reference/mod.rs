//! The CPU reference: each feature written from the spec in f64, no `unsafe`, no GPU types.

pub mod bake;
pub mod bump;
pub mod lod;
pub mod mip;
pub mod noise;
pub mod procedural;
pub mod raster;
pub mod sample2d;
pub mod sampler;
pub mod tolerance;
pub mod vertex_color;
pub mod volume;
