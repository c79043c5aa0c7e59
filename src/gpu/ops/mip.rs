//! GPU op for `shaders/mip.comp`, `shaders/mip_fused.comp` and `shaders/mip_image.comp`:
//! upload the base level, make each level from the one before (specialised on the level's taps
//! per axis and format), read back. Power-of-two RGBA8 levels take a fast path (`VEC4`: four
//! texels per access, two channels per 32-bit lane) and, where two levels in a row are even
//! with whole rows, make both levels in one dispatch (`FUSE2`; with shaderInt64 eight texels
//! per load). An RGBA8 chain whose base `FUSE2` does not take (odd or unit extents, 2D and 3D)
//! runs on storage images, one `mip_image.comp` dispatch per level: lavapipe gathers image
//! loads as vectors where buffer loads go lane by lane. For the same reason a `FUSE2` chain's
//! first step reads the base from a packed storage image (`SRC_IMAGE`) and writes its two
//! levels to buffers, as every later step does. Without the image chain, every other
//! RGBA8 pair of steps makes two levels per dispatch through shared-memory tiles
//! (`mip_fused.comp`). Each measured against the others on lavapipe (`texmap bench --filter
//! mip`; docs/performance.md has the figures) and kept where it wins; sRGB, R8 and floats go
//! level by level on buffers.
//!
//! A buffer chain keeps every level in its own storage buffer. A step whose source or
//! destination level does not fit one binding (`maxStorageBufferRange`) runs in bands of
//! destination rows (2D: y, volumes: z): the band's source rows are copied into a scratch
//! buffer that fits, dispatched, and the result copied into the level. An image chain keeps
//! every level in an R32G32B32A32_UINT image, four RGBA8 texels a texel (their bytes as they
//! are, rows padded: a gather fetches four texels a lane; images need no bands).
//! Dispatches are sized against the workgroup-count limit.

use std::sync::Arc;

use super::{OpError, OpResult};
use ash::vk;

use crate::gpu::{Binding, Buffer, BufferDesc, Gpu, GpuError, Image, ImageDesc, ImageDim, Kernel};
use crate::params::mip::{
    chain_sizes, format_code, level_size, outer_axis, tap_count, taps, texels, unorm_fits_u32,
    Level, MipParams,
};
use crate::texture::{srgb_decode_table, Format};

/// Local size of `mip.comp` along x.
const LOCAL_X: u32 = 64; // r8 only; the others read the kernel's reflected size

/// How the chain is dispatched (the benchmark compares settings).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MipOptions {
    /// Outputs per invocation along x for levels at least `tile_min_width` wide (1 below).
    pub tile_x: u32,
    /// Narrowest destination level that gets `tile_x`.
    pub tile_min_width: u32,
    /// Largest binding in bytes (the device's `maxStorageBufferRange` unless lowered to test
    /// the banded path).
    pub max_binding: Option<u64>,
    /// Use the power-of-two RGBA8 path (`VEC4`: two texels per 64-bit load and store, two
    /// channels per 32-bit lane) where it applies.
    pub vec4: bool,
    /// Groups of four outputs per invocation on the `VEC4` path.
    pub vec4_groups: u32,
    /// The same for the two-level (`FUSE2`) steps of volumes: 4 (2 in 2D). Measured on the
    /// 256^3 chain in process CPU time on lavapipe: 4: 38-41 ms, 2: 45-47, 8: 65-66; in 2D 2
    /// beats 4 (30-32 against 39-41 ms on 4096^2).
    pub vec4_groups_3d: u32,
    /// Make two power-of-two RGBA8 levels per dispatch (`FUSE2`) where they apply.
    pub fuse: bool,
    /// Make two RGBA8 levels of any extents per dispatch (`shaders/mip_fused.comp`: tiles of
    /// the first level in shared memory) where `FUSE2` does not apply.
    pub fuse_tiled: bool,
    /// Take the u64 (`WIDE`) unorm path even where u32 suffices (tests it on small levels).
    pub force_wide: bool,
    /// Make RGBA8 chains whose base `FUSE2` does not take (an odd or unit axis, rows not of
    /// whole 16-texel groups) on storage images, one dispatch per level
    /// (`shaders/mip_image.comp`), where the integer sums fit u32; else the buffer paths above.
    pub images: bool,
    /// Read the base of a chain whose first step is `FUSE2` from a packed storage image
    /// (`SRC_IMAGE`), where the device can make it; else from its buffer.
    pub image_base: bool,
}

impl Default for MipOptions {
    fn default() -> Self {
        Self {
            tile_x: 4,
            tile_min_width: 64,
            max_binding: None,
            force_wide: false,
            vec4: true,
            vec4_groups: 2,
            vec4_groups_3d: 4,
            fuse: true,
            fuse_tiled: true,
            images: true,
            image_base: true,
        }
    }
}

/// One dispatch of a step: its push constants and workgroups, and for a banded step the
/// source rows to copy in and the destination rows to copy out (byte offset, bytes).
struct Band {
    params: MipParams,
    groups: [u32; 3],
    copy_in: Option<(u64, u64)>,
    copy_out: Option<(u64, u64)>,
}

/// One step: one level from the one before, or two (`fused`) in one dispatch.
struct Step {
    kernel: Arc<Kernel>,
    fused: bool,
    bands: Vec<Band>,
    /// Scratch buffers of a banded step (source band, destination band).
    scratch: Option<(Buffer, Buffer)>,
}

impl Step {
    /// A step of one dispatch over the whole level (no bands).
    fn one_band(kernel: Arc<Kernel>, fused: bool, params: MipParams, groups: [u32; 3]) -> Self {
        Step {
            kernel,
            fused,
            bands: vec![Band {
                params,
                groups,
                copy_in: None,
                copy_out: None,
            }],
            scratch: None,
        }
    }
}

/// A chain on the GPU: its level buffers and the prepared steps, run as often as wanted.
pub struct GpuChain {
    /// Format of every level.
    pub format: Format,
    /// Level extents.
    pub sizes: Vec<[u32; 3]>,
    /// The level buffers of a buffer chain, from level 1 on where the base is `base_image`
    /// (empty for an image chain).
    levels: Vec<Buffer>,
    /// The packed base of a buffer chain whose first step reads it (`SRC_IMAGE`).
    base_image: Option<Image>,
    /// The level images of an image chain (empty for a buffer chain).
    images: Vec<Image>,
    steps: Vec<Step>,
    srgb_table: Option<Buffer>,
}

fn level_bytes(size: [u32; 3], format: Format) -> u64 {
    texels(size) as u64 * format.texel_bytes() as u64
}

/// Buffers hold whole 32-bit words (R8 packs four texels to a word).
fn buffer_bytes(size: [u32; 3], format: Format) -> u64 {
    level_bytes(size, format).div_ceil(4).max(1) * 4
}

/// Uploads `base` and prepares the steps of a `levels`-level chain.
pub fn prepare(gpu: &Gpu, base: &Level, levels: u32, opts: &MipOptions) -> OpResult<GpuChain> {
    let sizes =
        chain_sizes(base.size, levels).map_err(|e| OpError::params("mip", format!("{e:#}")))?;
    let format = base.format;
    let info = gpu.info();
    let dims = if base.is_2d() { 2 } else { 3 };
    super::check_image_extent(gpu, "mip", "mip base level", &base.size, dims)?;
    if takes_images(base.size, format, opts) {
        return prepare_images(gpu, base, sizes);
    }
    let range = opts
        .max_binding
        .unwrap_or(info.max_storage_buffer_range as u64)
        .min(info.max_storage_buffer_range as u64);
    let plan = Planner {
        gpu,
        format,
        range,
        opts,
    };
    let base_image = if plan.image_base(base.size, sizes.len()) {
        Some(upload_packed_base(gpu, base)?)
    } else {
        None
    };
    let mut level_bufs = Vec::new();
    if base_image.is_none() {
        let mut padded = base.data.clone();
        padded.resize(buffer_bytes(base.size, format) as usize, 0);
        level_bufs.push(gpu.upload_buffer(
            "mip level 0",
            vk::BufferUsageFlags::STORAGE_BUFFER,
            &padded,
        )?);
    }
    for (k, &s) in sizes.iter().enumerate().skip(1) {
        level_bufs.push(gpu.create_buffer(&BufferDesc::storage(
            format!("mip level {k}"),
            buffer_bytes(s, format),
        ))?);
    }
    let srgb_table = if format == Format::Rgba8Srgb {
        Some(gpu.upload_buffer(
            "mip srgb table",
            vk::BufferUsageFlags::STORAGE_BUFFER,
            &srgb_decode_table(),
        )?)
    } else {
        None
    };
    let mut steps = Vec::new();
    let mut k = 0;
    while k + 1 < sizes.len() {
        let src_image = k == 0 && base_image.is_some();
        let fused = (k + 2 < sizes.len())
            .then(|| {
                plan.fused(sizes[k], src_image)
                    .or_else(|| plan.tiled(sizes[k]))
            })
            .flatten();
        let step = match fused {
            Some(step) => step?,
            None => plan.step(sizes[k], sizes[k + 1])?,
        };
        k += if step.fused { 2 } else { 1 };
        steps.push(step);
    }
    Ok(GpuChain {
        format,
        sizes,
        levels: level_bufs,
        base_image,
        images: Vec::new(),
        steps,
        srgb_table,
    })
}

/// Whether the chain of `base` is made on storage images ([`MipOptions::images`]): RGBA8,
/// u32 sums (not `force_wide`), and a base `FUSE2` would not take.
fn takes_images(base: [u32; 3], format: Format, opts: &MipOptions) -> bool {
    opts.images
        && !opts.force_wide
        && format == Format::Rgba8
        && unorm_fits_u32(base)
        && !fuse2_fits(base)
}

/// Whether `FUSE2` takes a step from `src` by its extents: width a multiple of 16, height
/// (and a volume's depth) of 4.
fn fuse2_fits(src: [u32; 3]) -> bool {
    src[0] % 16 == 0 && src[1] % 4 == 0 && (src[2] == 1 || src[2] % 4 == 0)
}

/// Texels of a level a packed image texel holds (`mip_image.comp`): four RGBA8 words.
const PACK: u32 = 4;

/// The packed image extent of a level of `size`: rows of whole packed texels.
fn packed_extent(size: [u32; 3]) -> [u32; 3] {
    [size[0].div_ceil(PACK), size[1], size[2]]
}

/// Writes the RGBA8 bytes `data` of a level of `size` into `out` as its packed image's rows,
/// each padded with zero texels (every byte of `out` written: it is the staging buffer).
fn pack_rows(size: [u32; 3], data: &[u8], out: &mut [u8]) -> Result<(), GpuError> {
    let row = size[0] as usize * 4;
    let padded = packed_extent(size)[0] as usize * PACK as usize * 4;
    let rows = size[1] as usize * size[2] as usize;
    if data.len() != row * rows || out.len() != padded * rows {
        return Err(GpuError::Invalid(format!(
            "mip level {size:?}: {} bytes to pack into {}, {} and {} expected",
            data.len(),
            out.len(),
            row * rows,
            padded * rows
        )));
    }
    for (dst, src) in out.chunks_exact_mut(padded).zip(data.chunks_exact(row)) {
        dst[..row].copy_from_slice(src);
        dst[row..].fill(0);
    }
    Ok(())
}

/// The inverse of [`pack_rows`]: the level's RGBA8 bytes, the padding dropped.
fn unpack_rows(size: [u32; 3], packed: &[u8]) -> Vec<u8> {
    let row = size[0] as usize * 4;
    let padded = packed_extent(size)[0] as usize * PACK as usize * 4;
    packed
        .chunks_exact(padded)
        .flat_map(|r| &r[..row])
        .copied()
        .collect()
}

/// The packed storage image of level `k` of a chain whose base is `dim` (a volume's levels stay
/// 3D down to one texel): R32G32B32A32_UINT, four RGBA8 texels a texel ([`pack_rows`]).
fn packed_desc(k: usize, dim: ImageDim, size: [u32; 3]) -> ImageDesc {
    ImageDesc {
        name: format!("mip level {k}"),
        dim,
        extent: packed_extent(size),
        format: vk::Format::R32G32B32A32_UINT,
        mip_levels: 1,
        usage: vk::ImageUsageFlags::STORAGE,
    }
}

/// The dimension of a chain's images from its base.
fn chain_dim(base: &Level) -> ImageDim {
    if base.is_2d() {
        ImageDim::D2
    } else {
        ImageDim::D3
    }
}

/// `base` as its packed image, its rows padded straight into the staging buffer (no host copy
/// of the level).
fn upload_packed_base(gpu: &Gpu, base: &Level) -> OpResult<Image> {
    let desc = packed_desc(0, chain_dim(base), base.size);
    Ok(gpu.create_image_filled(&desc, |out| pack_rows(base.size, &base.data, out))?)
}

/// An image chain: every level an R32G32B32A32_UINT storage image of packed texels, four
/// RGBA8 texels each (their bytes as they are, rows padded: [`pack_rows`]), the base uploaded,
/// one `mip_image.comp` dispatch per level, four outputs an invocation.
fn prepare_images(gpu: &Gpu, base: &Level, sizes: Vec<[u32; 3]>) -> OpResult<GpuChain> {
    let dim = chain_dim(base);
    let mut images = vec![upload_packed_base(gpu, base)?];
    for (k, &size) in sizes.iter().enumerate().skip(1) {
        images.push(gpu.create_image(&packed_desc(k, dim, size))?);
    }
    let mut steps = Vec::new();
    for w in sizes.windows(2) {
        let (src, dst) = (w[0], w[1]);
        let kernel = gpu.kernel("mip_image", &image_defines(dim, src))?;
        let wg = kernel.workgroup_size();
        let groups = [
            packed_extent(dst)[0].div_ceil(wg[0]),
            dst[1].div_ceil(wg[1]),
            dst[2].div_ceil(wg[2]),
        ];
        let params = MipParams::fused(src, Format::Rgba8);
        steps.push(whole_step(gpu, kernel, false, params, groups)?);
    }
    Ok(GpuChain {
        format: Format::Rgba8,
        sizes,
        levels: Vec::new(),
        base_image: None,
        images,
        steps,
        srgb_table: None,
    })
}

/// The defines of one `mip_image.comp` step from `src`.
fn image_defines(dim: ImageDim, src: [u32; 3]) -> [(&'static str, String); 4] {
    let d = if dim == ImageDim::D3 { 3 } else { 2 };
    [
        ("DIM", d.to_string()),
        ("TAPS_X", tap_count(src[0]).to_string()),
        ("TAPS_Y", tap_count(src[1]).to_string()),
        ("TAPS_Z", tap_count(src[2]).to_string()),
    ]
}

/// What the steps of a buffer chain are planned from: the device, the format, the largest
/// binding and the options.
#[derive(Clone, Copy)]
struct Planner<'a> {
    gpu: &'a Gpu,
    format: Format,
    range: u64,
    opts: &'a MipOptions,
}

/// A step of one dispatch of `groups` workgroups over the whole level, the counts checked
/// against the device's limit.
fn whole_step(
    gpu: &Gpu,
    kernel: Arc<Kernel>,
    fused: bool,
    params: MipParams,
    groups: [u32; 3],
) -> OpResult<Step> {
    let src = params.src_size();
    let max = gpu.info().max_compute_work_group_count;
    ensure_op!(
        "mip",
        (0..3).all(|a| groups[a] <= max[a]),
        "mip step from {src:?}: {groups:?} workgroups exceed the device's limit {max:?}"
    );
    Ok(Step::one_band(kernel, fused, params, groups))
}

impl Planner<'_> {
    /// Whether two power-of-two RGBA8 levels from `src` go in one dispatch (`FUSE2`): the
    /// source width a multiple of 16, height (and a volume's depth) of 4 (both levels even, rows
    /// of whole elements), and all three levels within one binding.
    fn fuses(&self, src: [u32; 3]) -> bool {
        let opts = self.opts;
        opts.fuse
            && opts.vec4
            && self.format == Format::Rgba8
            && fuse2_fits(src)
            && buffer_bytes(src, self.format) <= self.range
    }

    /// Whether a chain of `levels` levels from `base` reads its base from a packed image
    /// ([`MipOptions::image_base`]): its first step is `FUSE2` and the device can make the
    /// image.
    fn image_base(&self, base: [u32; 3], levels: usize) -> bool {
        let dims = if base[2] > 1 { 3 } else { 2 };
        self.opts.image_base
            && levels > 2
            && self.fuses(base)
            && super::check_image_extent(self.gpu, "mip", "", &packed_extent(base), dims).is_ok()
    }

    /// The `FUSE2` step from `src` where it applies ([`fuses`](Self::fuses)), its source the
    /// packed base image where `src_image`.
    fn fused(&self, src: [u32; 3], src_image: bool) -> Option<OpResult<Step>> {
        let (gpu, format, opts) = (self.gpu, self.format, self.opts);
        if !self.fuses(src) {
            return None;
        }
        let dst = level_size(src, 1);
        let groups = if src[2] > 1 {
            opts.vec4_groups_3d
        } else {
            opts.vec4_groups
        };
        let vg = (groups.max(2) / 2) * 2;
        let defines = fused2_defines(
            format,
            tap_count(src[2]),
            vg,
            (dst[0] / 4).div_ceil(vg) < 64,
            src_image,
        );
        Some((|| {
            let kernel = gpu.kernel("mip", &defines)?;
            let wg = kernel.workgroup_size();
            let gx = (dst[0] / 4).div_ceil(vg).div_ceil(wg[0]);
            let gy = (dst[1] / 2).div_ceil(wg[1]);
            let gz = (dst[2] / 2).max(1);
            let params = MipParams::step(src, format);
            whole_step(gpu, kernel, true, params, [gx, gy, gz])
        })())
    }

    /// Two RGBA8 levels of any extents in one dispatch (`shaders/mip_fused.comp`), where they
    /// apply: `fuse_tiled`, u32 sums suffice (as `mip.comp`'s u32 path), and the source level fits
    /// one binding (the two after it are smaller). Tiles of the second level: 16 x 16 in 2D (and
    /// volumes whose second level is one slice), 8 x 8 x 4 in volumes.
    fn tiled(&self, src: [u32; 3]) -> Option<OpResult<Step>> {
        let (gpu, format, range, opts) = (self.gpu, self.format, self.range, self.opts);
        let applies = opts.fuse_tiled
            && format == Format::Rgba8
            && unorm_fits_u32(src)
            && buffer_bytes(src, format) <= range;
        if !applies {
            return None;
        }
        let mid = level_size(src, 1);
        let last = level_size(src, 2);
        let info = gpu.info();
        let tile = fused_tile(
            last[2] > 1,
            info.max_compute_work_group_size,
            info.max_compute_work_group_invocations,
        );
        let defines = tiled_defines(src, mid, tile);
        Some((|| {
            let kernel = gpu.kernel("mip_fused", &defines)?;
            let groups = [0, 1, 2].map(|a| last[a].div_ceil(tile[a]));
            whole_step(gpu, kernel, true, MipParams::fused(src, format), groups)
        })())
    }

    /// A plain (unfused) step from `src` to `dst`: r8 in one dispatch; else one dispatch over
    /// the whole level where it fits one binding and the workgroup counts, or bands of rows.
    fn step(&self, src: [u32; 3], dst: [u32; 3]) -> OpResult<Step> {
        let (gpu, format, range, opts) = (self.gpu, self.format, self.range, self.opts);
        let (kernel, tx) = step_kernel(gpu, src, dst, format, opts)?;
        let max_groups = gpu.info().max_compute_work_group_count;
        let whole = MipParams::step(src, format);
        if format == Format::R8 {
            return plan_r8(kernel, src, dst, range, max_groups, whole);
        }
        let outer = outer_axis(src);
        let wg = kernel.workgroup_size();
        let gx = dst[0].div_ceil(tx).div_ceil(wg[0]);
        let rows_limit = max_groups[outer] as u64 * wg[outer] as u64;
        let groups = |rows: u32| -> [u32; 3] {
            if outer == 1 {
                [gx, rows.div_ceil(wg[1]), 1]
            } else {
                [gx, dst[1].div_ceil(wg[1]), rows.div_ceil(wg[2])]
            }
        };
        ensure_op!(
            "mip",
            gx <= max_groups[0] && (outer == 1 || dst[1].div_ceil(wg[1]) <= max_groups[1]),
            "mip step from {src:?}: more workgroups across than the device allows ({max_groups:?})"
        );
        let (src_bytes, dst_bytes) = (buffer_bytes(src, format), buffer_bytes(dst, format));
        if src_bytes <= range && dst_bytes <= range && (dst[outer] as u64) <= rows_limit {
            return Ok(Step::one_band(kernel, false, whole, groups(dst[outer])));
        }
        plan_bands(gpu, kernel, [src, dst], format, range, rows_limit, &groups)
    }
}

/// The defines of `mip.comp`'s fused two-level RGBA8 step (`FUSE2`, on the vec4 path).
fn fused2_defines(
    format: Format,
    taps_z: u32,
    vg: u32,
    narrow: bool,
    src_image: bool,
) -> [(&'static str, String); 9] {
    [
        ("FORMAT", format_code(format).to_string()),
        ("TAPS_X", "2".to_string()),
        ("TAPS_Y", "2".to_string()),
        ("TAPS_Z", taps_z.to_string()),
        ("VEC4", "1".to_string()),
        ("VG", vg.to_string()),
        ("FUSE2", "1".to_string()),
        ("NARROW", (narrow as u32).to_string()),
        ("SRC_IMAGE", (src_image as u32).to_string()),
    ]
}

/// The tile (local size) of `mip_fused.comp`: 16 x 16 in 2D, 8 x 8 x 4 in volumes, an axis
/// halved (one over `maxComputeWorkGroupSize`, else the largest) until the tile fits the
/// device's `maxComputeWorkGroupSize` and `maxComputeWorkGroupInvocations`. Any tile gives the
/// same texels.
pub fn fused_tile(volume: bool, max_size: [u32; 3], max_invocations: u32) -> [u32; 3] {
    let mut t: [u32; 3] = if volume { [8, 8, 4] } else { [16, 16, 1] };
    let fits = |t: &[u32; 3]| {
        (0..3).all(|a| t[a] <= max_size[a]) && t.iter().product::<u32>() <= max_invocations
    };
    while !fits(&t) && t.iter().product::<u32>() > 1 {
        let largest = (0..3).rev().max_by_key(|&a| t[a]).unwrap_or(0);
        let a = (0..3).find(|&a| t[a] > max_size[a]).unwrap_or(largest);
        t[a] = (t[a] / 2).max(1);
    }
    t
}

/// The defines of `mip_fused.comp` for the step from `src` through `mid`, in `tile`s.
fn tiled_defines(src: [u32; 3], mid: [u32; 3], tile: [u32; 3]) -> Vec<(&'static str, String)> {
    let mut defines = Vec::new();
    let t1 = ["TAPS1_X", "TAPS1_Y", "TAPS1_Z"];
    let t2 = ["TAPS2_X", "TAPS2_Y", "TAPS2_Z"];
    let tn = ["TILE_X", "TILE_Y", "TILE_Z"];
    for a in 0..3 {
        defines.push((t1[a], tap_count(src[a]).to_string()));
        defines.push((t2[a], tap_count(mid[a]).to_string()));
        defines.push((tn[a], tile[a].to_string()));
    }
    defines
}

/// The defines of one `mip.comp` step.
fn step_defines(
    format: Format,
    taps: [u32; 3],
    wide: bool,
    tx: u32,
    vec4: bool,
    vg: u32,
    narrow: bool,
) -> [(&'static str, String); 9] {
    [
        ("FORMAT", format_code(format).to_string()),
        ("TAPS_X", taps[0].to_string()),
        ("TAPS_Y", taps[1].to_string()),
        ("TAPS_Z", taps[2].to_string()),
        ("WIDE", (wide as u32).to_string()),
        ("TX", tx.to_string()),
        ("VEC4", (vec4 as u32).to_string()),
        ("VG", vg.to_string()),
        ("NARROW", (narrow as u32).to_string()),
    ]
}

/// The variants of `mip.comp` and `mip_fused.comp` the ops can request, made by the builders
/// the steps use: every format with 1, 2 and 3 taps per axis, the wide sums of 8-bit formats,
/// the RGBA8 vec4 path (narrow or not), its fused two-level step (2D and volume, from a buffer
/// and from the packed base image), and the tiled two-level step in 2D and volume tiles.
pub(super) fn variants() -> Vec<(&'static str, Vec<(String, String)>)> {
    let own = |v: &[(&'static str, String)]| -> Vec<(String, String)> {
        v.iter().map(|(k, v)| (k.to_string(), v.clone())).collect()
    };
    let opts = MipOptions::default();
    let mut out = Vec::new();
    for format in Format::ALL {
        let tx = if format == Format::R8 { 1 } else { opts.tile_x };
        for taps in [[2, 1, 1], [2, 2, 2], [3, 3, 3], [1, 3, 2]] {
            out.push((
                "mip",
                own(&step_defines(format, taps, false, tx, false, 1, false)),
            ));
        }
        if format.is_8bit() {
            out.push((
                "mip",
                own(&step_defines(format, [3, 3, 3], true, tx, false, 1, false)),
            ));
        }
    }
    let vg = opts.vec4_groups;
    for narrow in [false, true] {
        for taps_z in [1, 2] {
            let taps = [2, 2, taps_z];
            let step = step_defines(Format::Rgba8, taps, false, 4 * vg, true, vg, narrow);
            out.push(("mip", own(&step)));
            let fvg = if taps_z == 2 { opts.vec4_groups_3d } else { vg };
            for src_image in [false, true] {
                out.push((
                    "mip",
                    own(&fused2_defines(
                        Format::Rgba8,
                        taps_z,
                        fvg,
                        narrow,
                        src_image,
                    )),
                ));
            }
        }
    }
    out.push((
        "mip_fused",
        own(&tiled_defines([37, 23, 1], [18, 11, 1], [16, 16, 1])),
    ));
    out.push((
        "mip_fused",
        own(&tiled_defines([67, 67, 35], [33, 33, 17], [8, 8, 4])),
    ));
    for src in [[37, 23, 1], [1, 7, 1], [64, 1, 1]] {
        out.push(("mip_image", own(&image_defines(ImageDim::D2, src))));
    }
    for src in [[13, 6, 5], [8, 8, 8]] {
        out.push(("mip_image", own(&image_defines(ImageDim::D3, src))));
    }
    out
}

/// The kernel of a plain (unfused) step and its texels per invocation along x: the
/// power-of-two RGBA8 fast path (every axis 1 or even, rows of whole 8-texel groups) where it
/// applies, else `opts`' tile (one texel for r8 and narrow levels); u64 sums where u32 ones
/// could overflow.
fn step_kernel(
    gpu: &Gpu,
    src: [u32; 3],
    dst: [u32; 3],
    format: Format,
    opts: &MipOptions,
) -> OpResult<(Arc<Kernel>, u32)> {
    let wide = format.is_8bit() && (opts.force_wide || !unorm_fits_u32(src));
    let vec4 = opts.vec4
        && format == Format::Rgba8
        && tap_count(src[0]) == 2
        && src.iter().all(|&d| tap_count(d) < 3)
        && src[0] % 8 == 0;
    let vg = opts.vec4_groups.max(1);
    let tx = if vec4 {
        4 * vg
    } else if format == Format::R8 || dst[0] < opts.tile_min_width {
        1
    } else {
        opts.tile_x.max(1)
    };
    let defines = step_defines(
        format,
        src.map(tap_count),
        wide,
        tx,
        vec4,
        vg,
        vec4 && dst[0].div_ceil(tx) < 64,
    );
    Ok((gpu.kernel("mip", &defines)?, tx))
}

/// An r8 step: one dispatch of a word (4 texels) per invocation over the whole level, which
/// must fit one binding (r8 levels are not split into bands).
fn plan_r8(
    kernel: Arc<Kernel>,
    src: [u32; 3],
    dst: [u32; 3],
    range: u64,
    max_groups: [u32; 3],
    whole: MipParams,
) -> OpResult<Step> {
    let src_bytes = buffer_bytes(src, Format::R8);
    ensure_op!(
        "mip",
        src_bytes <= range,
        "mip step from {src:?} r8: {src_bytes} bytes exceed one storage binding \
         ({range} bytes, maxStorageBufferRange); r8 levels are not split into bands"
    );
    let words = (texels(dst) as u64).div_ceil(4);
    let groups = words.div_ceil(LOCAL_X as u64);
    let gx = groups.min(max_groups[0] as u64) as u32;
    let gy = groups.div_ceil(gx as u64);
    ensure_op!(
        "mip",
        gy <= max_groups[1] as u64,
        "mip step from {src:?}: {groups} workgroups exceed the device's limit"
    );
    Ok(Step::one_band(kernel, false, whole, [gx, gy as u32, 1]))
}

/// A step larger than one binding (or than the workgroup counts along the outer axis), in
/// bands of destination rows (2D) or slices (volumes), each copied through scratch buffers:
/// at most 2 r + 1 source rows for r destination rows, at most `rows_limit` rows; `groups`
/// gives a band's workgroups.
fn plan_bands(
    gpu: &Gpu,
    kernel: Arc<Kernel>,
    [src, dst]: [[u32; 3]; 2],
    format: Format,
    range: u64,
    rows_limit: u64,
    groups: &dyn Fn(u32) -> [u32; 3],
) -> OpResult<Step> {
    let outer = outer_axis(src);
    let texel = format.texel_bytes() as u64;
    // Bytes per row (2D) or slice (volume) along the outer axis.
    let row_bytes = |e: [u32; 3]| {
        texel
            * if outer == 1 {
                e[0] as u64
            } else {
                e[0] as u64 * e[1] as u64
            }
    };
    let (src_row, dst_row) = (row_bytes(src), row_bytes(dst));
    let by_src = (range / src_row).saturating_sub(1) / 2;
    let by_dst = range / dst_row;
    let rows = by_src.min(by_dst).min(rows_limit) as u32;
    if rows == 0 {
        return Err(OpError::too_large(
            "mip",
            format!(
                "step from {}x{}x{} {format}: one row of the level ({src_row} bytes) needs \
                 more than one storage binding ({range} bytes, maxStorageBufferRange)",
                src[0], src[1], src[2]
            ),
        ));
    }
    let scratch_src = gpu.create_buffer(&BufferDesc::storage(
        "mip band source",
        (2 * rows as u64 + 1) * src_row,
    ))?;
    let scratch_dst = gpu.create_buffer(&BufferDesc::storage(
        "mip band destination",
        rows as u64 * dst_row,
    ))?;
    let whole = MipParams::step(src, format);
    let mut bands = Vec::new();
    let mut a = 0;
    while a < dst[outer] {
        let b = (a + rows).min(dst[outer]);
        let t_first = taps(a, src[outer]);
        let t_last = taps(b - 1, src[outer]);
        let (s0, s1) = (t_first.first, t_last.first + t_last.count);
        let mut params = whole;
        params.dst[3] = a;
        let src_plane = src_row / texel;
        let dst_plane = dst_row / texel;
        params.band = [
            (s0 as u64 * src_plane) as u32,
            (a as u64 * dst_plane) as u32,
            b - a,
            outer as u32,
        ];
        bands.push(Band {
            params,
            groups: groups(b - a),
            copy_in: Some((s0 as u64 * src_row, (s1 - s0) as u64 * src_row)),
            copy_out: Some((a as u64 * dst_row, (b - a) as u64 * dst_row)),
        });
        a = b;
    }
    Ok(Step {
        kernel,
        fused: false,
        bands,
        scratch: Some((scratch_src, scratch_dst)),
    })
}

impl GpuChain {
    /// Runs every step once; returns the GPU time in nanoseconds (wall time where the device
    /// has no timestamps). Every dispatch in one submission (`Gpu::dispatch_steps`: one fence
    /// wait, not one a level), unless a step goes through scratch buffers, whose copies are
    /// submissions of their own ([`run_steps`](Self::run_steps)).
    pub fn run(&self, gpu: &Gpu) -> OpResult<f64> {
        // (A kernel holds at most MAX_SETS descriptor sets in one submission.)
        let max_sets = crate::gpu::pipeline::MAX_SETS as usize;
        if self.steps.iter().any(|s| s.scratch.is_some()) || self.dispatches() > max_sets {
            return Ok(self.run_steps(gpu)?.iter().sum());
        }
        let mut bindings = Vec::new();
        let mut k = 0;
        for (i, step) in self.steps.iter().enumerate() {
            for _ in &step.bands {
                bindings.push(if self.images.is_empty() {
                    self.band_bindings(k, None, step.fused)?
                } else {
                    vec![
                        Binding::StorageImage(0, &self.images[i]),
                        Binding::StorageImage(1, &self.images[i + 1]),
                    ]
                });
            }
            k += if step.fused { 2 } else { 1 };
        }
        let bands = self
            .steps
            .iter()
            .flat_map(|s| s.bands.iter().map(move |b| (s, b)));
        let steps: Vec<_> = bands
            .zip(&bindings)
            .map(|((s, b), bindings)| crate::gpu::DispatchStep {
                kernel: &s.kernel,
                bindings,
                push: bytemuck::bytes_of(&b.params),
                groups: b.groups,
            })
            .collect();
        let stats = gpu.dispatch_steps("mip chain", &[], &steps)?;
        Ok(stats.gpu_ns.unwrap_or(stats.wall.as_secs_f64() * 1e9))
    }

    /// Level `k`'s buffer (none for a base kept as `base_image`).
    fn buffer(&self, k: usize) -> OpResult<&Buffer> {
        k.checked_sub(self.base_image.is_some() as usize)
            .and_then(|i| self.levels.get(i))
            .ok_or_else(|| OpError::invalid("mip", format!("level {k} has no buffer")))
    }

    /// The bindings of a band of the buffer step from level `k`: source (the packed base image
    /// for the first step of a chain that has one), destination, and the sRGB table or (fused)
    /// the second level; `scratch` the band's own source and destination buffers.
    fn band_bindings<'a>(
        &'a self,
        k: usize,
        scratch: Option<&'a (Buffer, Buffer)>,
        fused: bool,
    ) -> OpResult<Vec<Binding<'a>>> {
        let mut bindings = match (scratch, &self.base_image) {
            (Some((s, d)), _) => vec![Binding::Buffer(0, s), Binding::Buffer(1, d)],
            (None, Some(img)) if k == 0 => {
                vec![
                    Binding::StorageImage(0, img),
                    Binding::Buffer(1, self.buffer(1)?),
                ]
            }
            (None, _) => vec![
                Binding::Buffer(0, self.buffer(k)?),
                Binding::Buffer(1, self.buffer(k + 1)?),
            ],
        };
        if let Some(t) = &self.srgb_table {
            bindings.push(Binding::Buffer(2, t));
        }
        if fused {
            bindings.push(Binding::Buffer(2, self.buffer(k + 2)?));
        }
        Ok(bindings)
    }

    /// Runs every step once; returns each step's GPU time in nanoseconds (a fused step makes
    /// two levels).
    pub fn run_steps(&self, gpu: &Gpu) -> OpResult<Vec<f64>> {
        if !self.images.is_empty() {
            return self.run_image_steps(gpu);
        }
        let mut per = Vec::new();
        let mut k = 0;
        for step in &self.steps {
            let mut ns = 0.0;
            for band in &step.bands {
                if let (Some((off, len)), Some((s, _))) = (band.copy_in, &step.scratch) {
                    ns += gpu.copy_buffer_region(self.buffer(k)?, off, s, 0, len)?;
                }
                let bindings = self.band_bindings(k, step.scratch.as_ref(), step.fused)?;
                let stats = gpu.dispatch(
                    &step.kernel,
                    &bindings,
                    bytemuck::bytes_of(&band.params),
                    band.groups,
                )?;
                ns += stats.gpu_ns.unwrap_or(stats.wall.as_secs_f64() * 1e9);
                if let (Some((off, len)), Some((_, d))) = (band.copy_out, &step.scratch) {
                    ns += gpu.copy_buffer_region(d, 0, self.buffer(k + 1)?, off, len)?;
                }
            }
            per.push(ns);
            k += if step.fused { 2 } else { 1 };
        }
        Ok(per)
    }

    /// [`run_steps`](Self::run_steps) of an image chain: one dispatch per level.
    fn run_image_steps(&self, gpu: &Gpu) -> OpResult<Vec<f64>> {
        let mut per = Vec::new();
        for (k, step) in self.steps.iter().enumerate() {
            let band = &step.bands[0];
            let bindings = [
                Binding::StorageImage(0, &self.images[k]),
                Binding::StorageImage(1, &self.images[k + 1]),
            ];
            let stats = gpu.dispatch(
                &step.kernel,
                &bindings,
                bytemuck::bytes_of(&band.params),
                band.groups,
            )?;
            per.push(stats.gpu_ns.unwrap_or(stats.wall.as_secs_f64() * 1e9));
        }
        Ok(per)
    }

    /// Whether the first step reads the base from a packed image ([`MipOptions::image_base`]).
    pub fn base_from_image(&self) -> bool {
        self.base_image.is_some()
    }

    /// Number of dispatches one run makes (fused steps make two levels in one).
    pub fn dispatches(&self) -> usize {
        self.steps.iter().map(|s| s.bands.len()).sum()
    }

    /// Reads every level back.
    pub fn read(&self, gpu: &Gpu) -> OpResult<Vec<Level>> {
        let level = |s: [u32; 3], bytes: Vec<u8>| {
            Level::new(s, self.format, bytes).map_err(|e| OpError::params("mip", format!("{e:#}")))
        };
        if !self.images.is_empty() {
            return self
                .sizes
                .iter()
                .zip(&self.images)
                .map(|(&s, img)| level(s, unpack_rows(s, &gpu.read_image(img, 0)?)))
                .collect();
        }
        self.sizes
            .iter()
            .enumerate()
            .map(|(k, &s)| {
                if let (0, Some(img)) = (k, &self.base_image) {
                    return level(s, unpack_rows(s, &gpu.read_image(img, 0)?));
                }
                let mut bytes: Vec<u8> = gpu.read_buffer(self.buffer(k)?)?;
                bytes.truncate(level_bytes(s, self.format) as usize);
                level(s, bytes)
            })
            .collect()
    }
}

/// The chain of `levels` levels of `base` on the GPU, and its GPU time in nanoseconds.
pub fn generate(gpu: &Gpu, base: &Level, levels: u32) -> OpResult<(Vec<Level>, f64)> {
    generate_with(gpu, base, levels, &MipOptions::default())
}

/// [`generate`] with explicit options.
pub fn generate_with(
    gpu: &Gpu,
    base: &Level,
    levels: u32,
    opts: &MipOptions,
) -> OpResult<(Vec<Level>, f64)> {
    let chain = prepare(gpu, base, levels, opts)?;
    let ns = chain.run(gpu)?;
    Ok((chain.read(gpu)?, ns))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn packed_rows_keep_every_texel_and_pad_with_zeros() {
        // Widths below, at and past a packed texel's four, volumes' rows too: the padding is
        // zero and dropping it gives the level back.
        for size in [[1, 3, 1], [3, 2, 1], [4, 1, 1], [5, 2, 3], [9, 1, 2]] {
            let n = (size[0] * size[1] * size[2]) as usize * 4;
            let data: Vec<u8> = (0..n).map(|i| (i % 251) as u8 + 1).collect();
            let row = packed_extent(size)[0] as usize * 16;
            // Filled with garbage first: the padding is written, not left as found.
            let mut packed = vec![0xa5u8; row * (size[1] * size[2]) as usize];
            pack_rows(size, &data, &mut packed).unwrap();
            for (r, chunk) in packed.chunks_exact(row).enumerate() {
                let w = size[0] as usize * 4;
                assert_eq!(&chunk[..w], &data[r * w..(r + 1) * w], "{size:?} row {r}");
                assert!(
                    chunk[w..].iter().all(|&b| b == 0),
                    "{size:?} row {r} padding"
                );
            }
            assert_eq!(unpack_rows(size, &packed), data, "{size:?}");
        }
    }
}
