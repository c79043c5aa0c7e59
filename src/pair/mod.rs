//! GPU op and CPU reference run on the same inputs, with the bound that relates them: the shared
//! step of the case registry, the command line and the demo, so none of them imports another.
//! Each feature has its file here.

pub mod bump;
pub mod lod;
pub mod mip;
pub mod noise;
pub mod procedural;
pub mod raster;
pub mod sample;
