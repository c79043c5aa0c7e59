//! GPU operations, one per feature: upload, bind, dispatch, read back. No feature logic lives
//! here beyond what the shader needs to be driven.

pub mod bake;
mod chunks;
pub mod noise;
pub mod procedural;
pub mod raster;
pub mod sample2d;
pub mod tiles;
pub mod volume;
