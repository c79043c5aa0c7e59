//! Mip chain generation (`shaders/mip.comp`, `reference::mip`): the level-size rule, the exact
//! box filter's per-axis taps, the plain-data level, and the push constants of one
//! downsampling step, shared by the GPU op and the CPU reference.
//!
//! Rules (Vulkan's level sizes; the exact box over each output texel's area, separable per axis,
//! each level from the one before):
//! - level `k` has `max(1, floor(n / 2^k))` texels along an axis of `n`; the full chain ends at
//!   1x1(x1) and has `floor(log2(max side)) + 1` levels;
//! - along an axis of input extent `D`: `D = 1` stays 1 (one tap, weight 1); even `D` averages
//!   inputs `2x, 2x+1` (weights 1/2); odd `D = 2n+1` reads `2x, 2x+1, 2x+2` with weights
//!   `(n-x)/D, n/D, (x+1)/D` (the exact area of each input texel under output texel `x`, which
//!   covers `D/n` inputs).

use anyhow::{bail, ensure, Result};
use bytemuck::{Pod, Zeroable};

use crate::texture::{Format, Texture2D, Volume};

/// Number of levels of the full chain of `size` (down to 1x1x1).
pub fn full_levels(size: [u32; 3]) -> u32 {
    32 - size
        .iter()
        .copied()
        .max()
        .unwrap_or(1)
        .max(1)
        .leading_zeros()
}

/// Extent of level `k` of a chain based on `size`: `max(1, floor(n / 2^k))` per axis.
pub fn level_size(size: [u32; 3], k: u32) -> [u32; 3] {
    size.map(|n| n.checked_shr(k).unwrap_or(0).max(1))
}

/// The extents of levels `0..levels`, or an error naming the maximum when `levels` is 0 or more
/// than the full chain.
pub fn chain_sizes(size: [u32; 3], levels: u32) -> Result<Vec<[u32; 3]>> {
    let max = full_levels(size);
    ensure!(
        (1..=max).contains(&levels),
        "{levels} levels asked for a {}x{}x{} base: a chain has 1..={max} levels \
         (the full chain down to 1x1x1 has {max})",
        size[0],
        size[1],
        size[2]
    );
    Ok((0..levels).map(|k| level_size(size, k)).collect())
}

/// The taps of one output texel along one axis: inputs `first..first+count` with integer
/// weights `num[..count]` over the denominator `den` (the weights sum to exactly `den`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Taps {
    /// First input index.
    pub first: u32,
    /// Number of inputs (1, 2 or 3).
    pub count: u32,
    /// Weight numerators.
    pub num: [u32; 3],
    /// The common denominator: 1, 2 or the odd input extent.
    pub den: u32,
}

/// Taps of output `x` along an axis of input extent `d` (output extent `max(1, d / 2)`).
pub fn taps(x: u32, d: u32) -> Taps {
    if d <= 1 {
        Taps {
            first: 0,
            count: 1,
            num: [1, 0, 0],
            den: 1,
        }
    } else if d % 2 == 0 {
        Taps {
            first: 2 * x,
            count: 2,
            num: [1, 1, 0],
            den: 2,
        }
    } else {
        let n = d / 2;
        Taps {
            first: 2 * x,
            count: 3,
            num: [n - x, n, x + 1],
            den: d,
        }
    }
}

/// Taps per output along an axis of input extent `d` (what the shader specialises on).
pub fn tap_count(d: u32) -> u32 {
    taps(0, d).count
}

/// The product of the three axes' denominators of a step from `src`: every unorm output is
/// `round(sum / den_product)` with `sum <= 255 * den_product`.
pub fn den_product(src: [u32; 3]) -> u64 {
    src.iter().map(|&d| taps(0, d).den as u64).product()
}

/// Whether the exact integer sum of a unorm step from `src`, plus the rounding term, fits a
/// u32: `255 P + floor(P / 2) <= 2^32 - 1` with `P` = [`den_product`]. Otherwise the shader's
/// `WIDE` variant accumulates in u64.
pub fn unorm_fits_u32(src: [u32; 3]) -> bool {
    let p = den_product(src);
    255 * p + p / 2 <= u32::MAX as u64
}

/// One level: its extent and tightly packed texels in `format`'s bytes (x fastest, then y,
/// then z; the layout of [`Texture2D`] and [`Volume`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Level {
    /// Width, height, depth (1 for 2D).
    pub size: [u32; 3],
    /// Texel format.
    pub format: Format,
    /// The texels.
    pub data: Vec<u8>,
}

impl Level {
    /// Wraps texel bytes, checking their length.
    pub fn new(size: [u32; 3], format: Format, data: Vec<u8>) -> Result<Self> {
        ensure!(
            size.iter().all(|&n| n >= 1),
            "level extent {size:?} has a zero side"
        );
        let want = texels(size) * format.texel_bytes();
        ensure!(
            data.len() == want,
            "level {}x{}x{} {format}: {} bytes given, {want} expected",
            size[0],
            size[1],
            size[2],
            data.len()
        );
        Ok(Self { size, format, data })
    }

    /// A 2D texture's texels as a base level.
    pub fn from_texture(t: &Texture2D) -> Self {
        Self {
            size: [t.width, t.height, 1],
            format: t.format,
            data: t.data.clone(),
        }
    }

    /// A volume's voxels as a base level.
    pub fn from_volume(v: &Volume) -> Self {
        Self {
            size: v.size,
            format: v.format,
            data: v.data.clone(),
        }
    }

    /// Number of texels.
    pub fn texels(&self) -> usize {
        texels(self.size)
    }

    /// Whether it is 2D (depth 1; a volume's chain keeps depth above 1 until its last levels,
    /// and a 2D chain keeps depth 1 throughout).
    pub fn is_2d(&self) -> bool {
        self.size[2] == 1
    }

    /// The texels as one value per stored channel (8-bit formats: the codes as integers; float
    /// formats: the f32 values), texel by texel.
    pub fn channels(&self) -> Vec<f64> {
        match self.format {
            Format::Rgba8 | Format::Rgba8Srgb | Format::R8 => {
                self.data.iter().map(|&b| b as f64).collect()
            }
            Format::R32f | Format::Rgba32f => self
                .data
                .chunks_exact(4)
                .map(|c| f32::from_le_bytes(c.try_into().unwrap()) as f64)
                .collect(),
        }
    }
}

/// Texels of an extent.
pub fn texels(size: [u32; 3]) -> usize {
    size.iter().map(|&n| n as usize).product()
}

/// Shader format codes (the GLSL `FORMAT` define), as [`Format`]'s codes.
pub fn format_code(f: Format) -> u32 {
    f as u32
}

/// Push constants of one downsampling dispatch (`shaders/mip.comp`): from a source level of
/// extent `src` to the next level `dst`, over the band of destination rows (2D: y; volumes: z)
/// `band_first..band_first + band_count`, whose source and destination texels start at
/// `src_offset` and `dst_offset` texels into the bound buffers (0 unless the level is split into
/// bands to fit `maxStorageBufferRange`).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct MipParams {
    /// Source extent, and the [`format_code`] in the fourth word.
    pub src: [u32; 4],
    /// Destination extent, and the band's first destination row (outer axis) in the fourth.
    pub dst: [u32; 4],
    /// The f32 reciprocal of each axis's denominator (1, 1/2 or 1/D, correctly rounded); the
    /// fourth is unused.
    pub rcp: [f32; 4],
    /// Texel offsets into the bound source and destination buffers, the band's row count, and
    /// the outer axis (1 for 2D, 2 for volumes).
    pub band: [u32; 4],
}

const _: () = assert!(std::mem::size_of::<MipParams>() == 64);

impl MipParams {
    /// One whole step from `src` (no bands).
    pub fn step(src: [u32; 3], format: Format) -> Self {
        let dst = level_size(src, 1);
        let outer = outer_axis(src);
        let rcp = src.map(|d| 1.0 / taps(0, d).den as f32);
        Self {
            src: [src[0], src[1], src[2], format_code(format)],
            dst: [dst[0], dst[1], dst[2], 0],
            rcp: [rcp[0], rcp[1], rcp[2], 0.0],
            band: [0, 0, dst[outer], outer as u32],
        }
    }

    /// A two-level step from `src` (`shaders/mip_fused.comp`): [`step`](Self::step), with
    /// `band` (no bands on this path) holding the [`Divider`]s of both steps' denominator
    /// products: multiplier, shifts of the first step, then of the second.
    pub fn fused(src: [u32; 3], format: Format) -> Self {
        let mut p = Self::step(src, format);
        let d1 = Divider::new(den_product(src) as u32);
        let d2 = Divider::new(den_product(level_size(src, 1)) as u32);
        p.band = [d1.m, d1.shifts(), d2.m, d2.shifts()];
        p
    }

    /// Source extent.
    pub fn src_size(&self) -> [u32; 3] {
        [self.src[0], self.src[1], self.src[2]]
    }

    /// Destination extent.
    pub fn dst_size(&self) -> [u32; 3] {
        [self.dst[0], self.dst[1], self.dst[2]]
    }

    /// Checks the extents against each other and the format code.
    pub fn validate(&self) -> Result<()> {
        let src = self.src_size();
        ensure!(
            src.iter().all(|&n| n >= 1),
            "mip step from {src:?}: a zero side"
        );
        ensure!(
            self.dst_size() == level_size(src, 1),
            "mip step from {src:?} to {:?}: not the next level",
            self.dst_size()
        );
        if self.src[3] as usize >= Format::ALL.len() {
            bail!("unknown format code {}", self.src[3]);
        }
        Ok(())
    }
}

/// Exact unsigned division by a runtime constant `d` without a divide instruction (lavapipe has
/// no vector integer division and runs one per lane): `n / d == (t + ((n - t) >> s1)) >> s2`
/// with `t = mulhi(n, m)`, for every u32 `n` (the 33-bit multiplier `2^32 + m` of
/// Granlund-Montgomery, "round-up" variant, as libdivide).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Divider {
    /// The low 32 bits of the multiplier.
    pub m: u32,
    /// First shift (0 for `d = 1`, else 1).
    pub s1: u32,
    /// Second shift (`ceil(log2 d) - 1`, 0 for `d = 1`).
    pub s2: u32,
}

impl Divider {
    /// The divider for `d >= 1`.
    pub fn new(d: u32) -> Self {
        assert!(d >= 1, "division by zero");
        let l = 32 - (d - 1).leading_zeros();
        let m = (((1u64 << 32) * ((1u64 << l) - d as u64)) / d as u64 + 1) as u32;
        Self {
            m,
            s1: l.min(1),
            s2: l.saturating_sub(1),
        }
    }

    /// `n / d`, as the shader computes it.
    pub fn div(&self, n: u32) -> u32 {
        let t = ((n as u64 * self.m as u64) >> 32) as u32;
        (t + ((n - t) >> self.s1)) >> self.s2
    }

    /// The shifts packed for a push constant: `s1 | s2 << 8`.
    pub fn shifts(&self) -> u32 {
        self.s1 | self.s2 << 8
    }
}

/// The outer axis a step is split along into bands: z for volumes, y for 2D.
pub fn outer_axis(src: [u32; 3]) -> usize {
    if src[2] > 1 {
        2
    } else {
        1
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn level_sizes_follow_vulkan() {
        assert_eq!(full_levels([1, 1, 1]), 1);
        assert_eq!(full_levels([1, 7, 1]), 3);
        assert_eq!(full_levels([256, 256, 1]), 9);
        assert_eq!(full_levels([255, 3, 1]), 8);
        assert_eq!(level_size([37, 23, 1], 1), [18, 11, 1]);
        assert_eq!(level_size([37, 23, 1], 5), [1, 1, 1]);
        assert_eq!(level_size([13, 6, 5], 2), [3, 1, 1]);
        assert_eq!(
            chain_sizes([3, 5, 1], 3).unwrap(),
            vec![[3, 5, 1], [1, 2, 1], [1, 1, 1]]
        );
        let e = chain_sizes([64, 64, 1], 8).unwrap_err().to_string();
        assert!(e.contains("1..=7"), "{e}");
        assert!(chain_sizes([64, 64, 1], 0).is_err());
    }

    #[test]
    fn odd_weights_are_the_box_and_sum_to_one() {
        for d in 1..200u32 {
            let out = (d / 2).max(1);
            // Every input texel is covered exactly once in total: the weights of each input over
            // all outputs sum to den / n (the box's scale), and each output's weights sum to den.
            let mut cover = vec![0u64; d as usize];
            for x in 0..out {
                let t = taps(x, d);
                assert_eq!(
                    t.num[..t.count as usize].iter().sum::<u32>(),
                    t.den,
                    "d={d} x={x}"
                );
                assert!(t.first + t.count <= d, "d={d} x={x}");
                for i in 0..t.count {
                    cover[(t.first + i) as usize] += t.num[i as usize] as u64;
                }
            }
            let per = cover[0];
            assert!(cover.iter().all(|&c| c == per), "d={d}: {cover:?}");
        }
        assert_eq!(taps(0, 7).num, [3, 3, 1]);
        assert_eq!(taps(2, 7).num, [1, 3, 3]);
    }

    #[test]
    fn the_divider_is_exact() {
        let mut ds: Vec<u32> = (1..300).collect();
        ds.extend([
            4095,
            4096,
            4097,
            4095 * 4095,
            255 * 255 * 255,
            65537,
            1 << 24,
            3 << 20,
        ]);
        for d in ds {
            let div = Divider::new(d);
            let mut ns: Vec<u32> = (0..2000).collect();
            ns.extend([u32::MAX, u32::MAX - 1, 255 * d + d / 2, d - 1, d, d + 1]);
            for k in 1..64u64 {
                ns.push((k * d as u64).min(u32::MAX as u64) as u32);
                ns.push(((k * d as u64).min(u32::MAX as u64) as u32).wrapping_sub(1));
                ns.push((0x9E37_79B9u64.wrapping_mul(k * d as u64) >> 32) as u32);
            }
            for n in ns {
                assert_eq!(div.div(n), n / d, "{n} / {d}");
            }
        }
    }

    #[test]
    fn u32_accumulators_cover_2d_up_to_4096() {
        assert!(unorm_fits_u32([4095, 4095, 1]));
        assert!(unorm_fits_u32([255, 255, 255]));
        assert!(!unorm_fits_u32([257, 257, 257]));
        assert!(unorm_fits_u32([4099, 4099, 1]));
        assert!(!unorm_fits_u32([4101, 4101, 1]));
    }
}
