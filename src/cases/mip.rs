//! Cases for mip chain generation: the GLSL chain (`shaders/mip.comp`) against the CPU
//! reference on 2D chains 1x1, 1x7, 3x5, 37x23, 64x64, 255x3, 256x256 and volumes 1x1x1,
//! 5x4x3, 13x6x5, 32x32x32, every format; the driver's `vkCmdBlitImage` chain against the
//! reference on power-of-two extents (within 1 LSB), and on odd extents its difference reported.
//!
//! The runs and their tolerances are the pair's ([`crate::pair::mip`]).

use super::Case;
use crate::pair::mip::{random_base, run_driver, run_glsl};
use crate::params::mip::full_levels;
use crate::texture::Format;

/// The 2D chain sizes.
pub const SIZES_2D: [[u32; 2]; 7] = [
    [1, 1],
    [1, 7],
    [3, 5],
    [37, 23],
    [64, 64],
    [255, 3],
    [256, 256],
];
/// The volume chain sizes.
pub const SIZES_3D: [[u32; 3]; 4] = [[1, 1, 1], [5, 4, 3], [13, 6, 5], [32, 32, 32]];
/// Odd-extent RGBA8 chains whose fused steps span several workgroup tiles.
pub const FUSED_SIZES: [[u32; 3]; 3] = [[301, 157, 1], [67, 67, 35], [1000, 1000, 1]];
/// 2D formats.
pub const FORMATS_2D: [Format; 4] = [
    Format::Rgba8,
    Format::Rgba8Srgb,
    Format::R32f,
    Format::Rgba32f,
];
/// Volume formats.
pub const FORMATS_3D: [Format; 4] = [Format::R8, Format::Rgba8, Format::R32f, Format::Rgba32f];

/// The chain case of `size` and `format`, named `mip/WxH/F` for a 2D base, `mip/WxHxD/F` for a
/// volume (`volume`; r8 bases are always volumes). A 1x1x1 volume runs the same one-level
/// chain as the 1x1 texture, but under its own name.
fn chain_case(size: [u32; 3], format: Format, volume: bool) -> Case {
    let dims = if !volume && size[2] == 1 && format != Format::R8 {
        format!("{}x{}", size[0], size[1])
    } else {
        format!("{}x{}x{}", size[0], size[1], size[2])
    };
    Case::new(format!("mip/{dims}/{format}"), move |gpu| {
        run_glsl(gpu, &random_base(size, format)?, full_levels(size))
    })
}

fn driver_case(size: [u32; 3], format: Format) -> Case {
    let dims = format!("{}x{}x{}", size[0], size[1], size[2]);
    Case::new(format!("mip/driver/{dims}/{format}"), move |gpu| {
        run_driver(gpu, &random_base(size, format)?, full_levels(size))
    })
}

/// The mip cases.
pub fn cases() -> Vec<Case> {
    let mut cases = Vec::new();
    for [w, h] in SIZES_2D {
        for f in FORMATS_2D {
            cases.push(chain_case([w, h, 1], f, false));
        }
    }
    for s in SIZES_3D {
        for f in FORMATS_3D {
            cases.push(chain_case(s, f, true));
        }
    }
    // Odd extents big enough for several tiles of the fused two-level step (mip_fused.comp),
    // so tiles share their odd boundary texels.
    for s in FUSED_SIZES {
        cases.push(chain_case(s, Format::Rgba8, false));
    }
    for s in [[64, 64, 1], [256, 256, 1], [37, 23, 1], [255, 3, 1]] {
        for f in FORMATS_2D {
            cases.push(driver_case(s, f));
        }
    }
    for s in [[32, 32, 32], [13, 6, 5]] {
        for f in FORMATS_3D {
            cases.push(driver_case(s, f));
        }
    }
    cases
}
