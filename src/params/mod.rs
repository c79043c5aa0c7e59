//! Plain-data parameter structs, one per feature, shared by the GPU op (push constants or a
//! uniform) and the CPU reference, so the two cannot drift apart.

pub mod bump;
pub mod corners;
pub mod lod;
pub mod mip;
pub mod noise;
pub mod procedural;
pub mod raster;
pub mod sample2d;
pub mod sampler;
pub mod vertex_color;
pub mod volume;
