//! GPU op and CPU reference run on the same inputs, with the bound that relates them: the shared
//! step of the case registry, the command line and the demo, so none of them imports another.
//! Each feature that needs more than one op call and one reference call has a file here.

pub mod lod;
pub mod mip;
pub mod noise;
pub mod sample;
