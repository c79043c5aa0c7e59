//! The one GPU sampling op for every image type: the GLSL sampler (`shaders/sample2d.comp`,
//! `shaders/volume.comp`, one `shaders/common/sampler.glsl` specialised by `#define DIMS`) and
//! the driver oracle (`shaders/sample2d_driver.comp`, `shaders/volume_driver.comp`, the same
//! samples through a `VkSampler`), over an image that carries its dimensionality, levels and
//! format ([`ImageInfo`]), as Vulkan's image and view types do.
//!
//! Coordinates come from a points list or an output grid (a 2D view, see
//! [`crate::params::sample2d`]; an axis-aligned 3D grid, see [`crate::params::volume`]); each
//! sample gives one linear RGBA f32 (or packed RGBA8) result. Outputs larger than one
//! storage-buffer binding are split into several dispatches. `texmap sample` and `texmap
//! volume` reach this module through their entry modules ([`super::sample2d`],
//! [`super::volume`]), which only name their coordinate types.

use std::sync::Arc;

use crate::gpu::DeviceInfo;
use ash::vk;

pub use super::chunks::Output;
use super::chunks::{results_per_dispatch, Chunk, Chunks};
use super::tiles::{self, GridAxis, TilePlan};
use super::{OpError, OpResult};
use crate::gpu::{Binding, Buffer, BufferDesc, Gpu, Image, ImageDesc, ImageDim, Kernel};
use crate::params::lod::{LodParams, Mipmap, SOURCE_EXPLICIT, SOURCE_GRADIENTS};
use crate::params::sample2d::Sample2dParams;
use crate::params::sampler::{
    predefined_border_name, Filter, SamplerParams, Wrap, CONVENTION_CENTER, ORIGIN_UPPER_LEFT,
    POSITION_LIMIT,
};
use crate::params::volume::{VolumeGrid, VolumeParams};
use crate::texture::{srgb_decode_table, Format, ImageData};

/// Sample at the coordinates of a points buffer (both shaders' `MODE`).
pub const MODE_POINTS: u32 = crate::params::sample2d::MODE_POINTS;
/// Sample over an output grid.
pub const MODE_GRID: u32 = crate::params::sample2d::MODE_GRID;
const _: () = assert!(
    MODE_POINTS == crate::params::volume::MODE_POINTS
        && MODE_GRID == crate::params::volume::MODE_GRID
);

/// Invocations per workgroup of every sampling shader.
const LOCAL_SIZE: u32 = 64;
/// Samples per invocation (the shaders' `SPI`) of the GLSL sampler: lavapipe pays a fixed cost
/// per invocation, but unrolling more samples than this spills registers in the full sampler.
pub const SAMPLES_PER_INVOCATION: u32 = 2;
/// Samples per invocation of the driver oracle's small shader.
pub const DRIVER_SAMPLES_PER_INVOCATION: u32 = 4;
/// Grid tile lengths the GLSL sampler tries, largest first (x at least 2: pairs are stored
/// together); a volume's tiles are one slice (4 rows pay with the unorm8 formats' dense sums,
/// shaders/common/sampler.glsl's TILE_DENSE: 2 spilled less with the selects).
const TILE_X_LENS: &[u32] = &[4, 2];
const TILE_Y_LENS_2D: &[u32] = &[4, 2, 1];
const TILE_Y_LENS_3D: &[u32] = &[4, 2, 1];
/// The driver oracle's grid tile: the same store path as the GLSL sampler's tiles.
pub const DRIVER_TILE: [u32; 2] = [4, 2];

/// The op's name in errors: the feature each image type had before the fold.
fn op_name(dims: usize) -> &'static str {
    if dims == 3 {
        "volume"
    } else {
        "sample2d"
    }
}

/// An image's description: what a sampler needs to know of it (Vulkan's image type, extent,
/// mip levels and format).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ImageInfo {
    /// 2 (a 2D image, depth 1) or 3 (a volume).
    pub dims: usize,
    /// Width, height, depth of level 0.
    pub extent: [u32; 3],
    /// Mip levels in the image (1: the base level only).
    pub levels: u32,
    /// Texel format.
    pub format: Format,
}

/// Where the samples are taken, for either image type.
#[derive(Clone, Copy, Debug)]
pub enum Coords<'a> {
    /// One sample per normalised (u, v) of a 2D image.
    Points2(&'a [[f32; 2]]),
    /// One sample per normalised (u, v, w) of a volume.
    Points3(&'a [[f32; 3]]),
    /// A `width` x `height` view of a 2D image: `uv = (origin + dx * (px + 0.5)) + dy * (py + 0.5)`.
    View {
        /// Output width.
        width: u32,
        /// Output height.
        height: u32,
        /// `[origin, dx, dy]` (see [`crate::params::sample2d::GridTransform::to_params`]).
        transform: [[f32; 2]; 3],
    },
    /// An axis-aligned grid through a volume.
    Grid3(VolumeGrid),
}

impl Coords<'_> {
    /// Number of samples.
    pub fn count(&self) -> usize {
        match self {
            Coords::Points2(p) => p.len(),
            Coords::Points3(p) => p.len(),
            Coords::View { width, height, .. } => *width as usize * *height as usize,
            Coords::Grid3(g) => g.count(),
        }
    }

    /// The image dimensionality these coordinates address.
    pub fn dims(&self) -> usize {
        match self {
            Coords::Points2(_) | Coords::View { .. } => 2,
            Coords::Points3(_) | Coords::Grid3(_) => 3,
        }
    }

    fn is_grid(&self) -> bool {
        matches!(self, Coords::View { .. } | Coords::Grid3(_))
    }
}

impl<'a> From<&'a [[f32; 2]]> for Coords<'a> {
    fn from(p: &'a [[f32; 2]]) -> Self {
        Coords::Points2(p)
    }
}

impl<'a> From<&'a [[f32; 3]]> for Coords<'a> {
    fn from(p: &'a [[f32; 3]]) -> Self {
        Coords::Points3(p)
    }
}

impl<'a> From<&Coords<'a>> for Coords<'a> {
    fn from(c: &Coords<'a>) -> Self {
        *c
    }
}

/// The LOD input of a sampling run across levels.
#[derive(Clone, Copy, Debug)]
pub enum LodPoints<'a> {
    /// A grid view (its gradients are its steps per pixel), or points without LOD input
    /// (`--mipmap none`).
    View,
    /// An explicit LOD per point.
    Lod(&'a [f32]),
    /// Gradients `(du/dx, dv/dx, du/dy, dv/dy)` per point of a 2D image.
    Grad(&'a [[f32; 4]]),
    /// Gradients `(du/dx, dv/dx, dw/dx, du/dy, dv/dy, dw/dy)` per point of a volume.
    Grad3(&'a [[f32; 6]]),
}

/// Sampling across levels: the description and its per-sample input.
#[derive(Clone, Copy, Debug)]
pub struct Lod<'a> {
    /// The LOD description (its `levels` must be the image's).
    pub params: LodParams,
    /// The per-sample input.
    pub points: LodPoints<'a>,
}

/// An image on the GPU: the one the GLSL sampler fetches from and, for the driver oracle, one
/// in the image's own format (the same image except for sRGB, which the GLSL sampler reads as
/// unorm codes and decodes itself).
pub struct GpuImage {
    /// The image's description.
    pub info: ImageInfo,
    image: Image,
    srgb_image: Option<Image>,
    srgb_table: Buffer,
}

/// A 2D texture on the GPU (the name `texmap sample`'s code knows).
pub type GpuTexture2D = GpuImage;
/// A volume on the GPU (the name `texmap volume`'s code knows).
pub type GpuVolume = GpuImage;

impl GpuImage {
    fn driver_image(&self) -> Option<&Image> {
        match self.info.format {
            Format::Rgba8Srgb => self.srgb_image.as_ref(),
            _ => Some(&self.image),
        }
    }
}

/// The `VkFormat` of a texture format for the driver oracle.
pub fn vk_format(format: Format) -> vk::Format {
    match format {
        Format::Rgba8 => vk::Format::R8G8B8A8_UNORM,
        Format::Rgba8Srgb => vk::Format::R8G8B8A8_SRGB,
        Format::R32f => vk::Format::R32_SFLOAT,
        Format::Rgba32f => vk::Format::R32G32B32A32_SFLOAT,
        Format::R8 => vk::Format::R8_UNORM,
    }
}

/// The format the GLSL sampler fetches the same bytes through (sRGB codes as unorm).
pub fn fetch_format(format: Format) -> vk::Format {
    match format {
        Format::Rgba8Srgb => vk::Format::R8G8B8A8_UNORM,
        f => vk_format(f),
    }
}

/// Uploads a mip chain (`chain[0]` the base level, each next level of Vulkan's size: see
/// [`crate::params::mip::level_size`]) of 2D textures or volumes into one image of
/// `chain.len()` levels (with `driver`, also the sRGB image the driver oracle samples). The
/// extent is checked against the device's limit for the image type.
pub fn upload_chain<T: ImageData>(gpu: &Gpu, chain: &[T], driver: bool) -> OpResult<GpuImage> {
    ensure_op!("sample", !chain.is_empty(), "a chain of no levels");
    let base = &chain[0];
    let (dims, extent, format) = (base.dims(), base.extent(), base.format());
    let op = op_name(dims);
    match dims {
        2 => ensure_op!(op, format != Format::R8, "format r8 is for volumes only"),
        _ => ensure_op!(
            op,
            format != Format::Rgba8Srgb,
            "format rgba8-srgb is not offered for volumes"
        ),
    }
    for (k, t) in chain.iter().enumerate() {
        let want = crate::params::mip::level_size(extent, k as u32);
        let e = t.extent();
        ensure_op!(
            op,
            e == want && t.format() == format,
            "level {k} is {} {}, not {} {format}",
            extent_name(e, dims),
            t.format(),
            extent_name(want, dims)
        );
    }
    let levels = chain.len() as u32;
    let (what, dim) = match dims {
        2 => ("texture", ImageDim::D2),
        _ => ("volume", ImageDim::D3),
    };
    super::check_image_extent(
        gpu,
        op,
        &format!("{what} {}", extent_name(extent, dims)),
        &extent[..dims],
        dims,
    )?;
    let desc = |name: String, format| ImageDesc {
        name,
        dim,
        extent,
        format,
        mip_levels: levels,
        usage: vk::ImageUsageFlags::SAMPLED,
    };
    let create = |name: String, vkf| -> OpResult<Image> {
        let img = gpu.create_image(&desc(name, vkf))?;
        for (k, t) in chain.iter().enumerate() {
            gpu.upload_image(&img, k as u32, t.bytes())?;
        }
        Ok(img)
    };
    let image = create(format!("{op} texels"), fetch_format(format))?;
    let srgb_image = if driver && format == Format::Rgba8Srgb {
        Some(create(format!("{op} srgb texels"), vk_format(format))?)
    } else {
        None
    };
    let srgb_table = gpu.upload_buffer(
        "sampler srgb table",
        vk::BufferUsageFlags::STORAGE_BUFFER,
        &srgb_decode_table(),
    )?;
    Ok(GpuImage {
        info: ImageInfo {
            dims,
            extent,
            levels,
            format,
        },
        image,
        srgb_image,
        srgb_table,
    })
}

/// `WxH` or `WxHxD`.
fn extent_name(e: [u32; 3], dims: usize) -> String {
    let parts: Vec<String> = e[..dims].iter().map(|n| n.to_string()).collect();
    parts.join("x")
}

/// Why the driver's `VkSampler` cannot run `params` over `dims` axes (2D or 3D) on this device,
/// if it cannot: an [`OpError::DriverUnsupported`] naming the mode.
pub fn driver_unsupported(
    params: &SamplerParams,
    dims: usize,
    info: &DeviceInfo,
) -> Option<OpError> {
    let gap = |mode: String| {
        Some(OpError::DriverUnsupported {
            device: info.name.clone(),
            mode,
        })
    };
    let filter = params.filter().ok()?;
    if !matches!(filter, Filter::Nearest | Filter::Linear) {
        return gap(format!("{} filter", filter.name(dims)));
    }
    if params.convention != CONVENTION_CENTER {
        return gap("corner texel convention".into());
    }
    if params.origin != ORIGIN_UPPER_LEFT {
        return gap("lower-left origin".into());
    }
    let mirror_clamp = (0..dims).any(|a| params.wrap(a).ok() == Some(Wrap::MirrorClampToEdge));
    if mirror_clamp && !info.sampler_mirror_clamp_to_edge {
        return gap("mirror-clamp-to-edge (samplerMirrorClampToEdge)".into());
    }
    let uses_border = (0..dims).any(|a| params.wrap(a).ok() == Some(Wrap::ClampToBorder));
    if uses_border && predefined_border_name(params.border).is_none() {
        return gap("custom border colour (VK_EXT_custom_border_color is not enabled)".into());
    }
    None
}

fn address_mode(w: Wrap) -> vk::SamplerAddressMode {
    match w {
        Wrap::Repeat => vk::SamplerAddressMode::REPEAT,
        Wrap::MirroredRepeat => vk::SamplerAddressMode::MIRRORED_REPEAT,
        Wrap::ClampToEdge => vk::SamplerAddressMode::CLAMP_TO_EDGE,
        Wrap::ClampToBorder => vk::SamplerAddressMode::CLAMP_TO_BORDER,
        Wrap::MirrorClampToEdge => vk::SamplerAddressMode::MIRROR_CLAMP_TO_EDGE,
    }
}

/// The `VkSamplerCreateInfo` equivalent to `params` (over `dims` axes) and `lod` (mip filter, bias, LOD clamps,
/// anisotropy; `--mipmap none` clamps to level 0).
pub fn vk_sampler_info_lod(
    params: &SamplerParams,
    dims: usize,
    lod: &LodParams,
) -> OpResult<vk::SamplerCreateInfo<'static>> {
    let info = vk_sampler_info(params, dims)?;
    let mipmap = lod
        .mipmap()
        .map_err(|e| OpError::params("sampler", format!("{e:#}")))?;
    let info = match mipmap {
        Mipmap::None => info,
        Mipmap::Nearest | Mipmap::Linear => info
            .mipmap_mode(if mipmap == Mipmap::Linear {
                vk::SamplerMipmapMode::LINEAR
            } else {
                vk::SamplerMipmapMode::NEAREST
            })
            .mip_lod_bias(lod.bias)
            .min_lod(lod.min_lod)
            .max_lod(lod.max_lod),
    };
    Ok(if lod.anisotropy > 1 {
        info.anisotropy_enable(true)
            .max_anisotropy(lod.anisotropy as f32)
    } else {
        info
    })
}

/// The `VkSamplerCreateInfo` equivalent to `params` (axes beyond `dims` repeat), for modes
/// [`driver_unsupported`] accepts.
pub fn vk_sampler_info(
    params: &SamplerParams,
    dims: usize,
) -> OpResult<vk::SamplerCreateInfo<'static>> {
    let filter = match params
        .filter()
        .map_err(|e| OpError::params("sampler", format!("{e:#}")))?
    {
        Filter::Nearest => vk::Filter::NEAREST,
        Filter::Linear => vk::Filter::LINEAR,
        f => {
            return Err(OpError::DriverUnsupported {
                device: "any device".into(),
                mode: format!("{} filter", f.name(dims)),
            })
        }
    };
    let mut modes = [vk::SamplerAddressMode::REPEAT; 3];
    for (a, m) in modes.iter_mut().enumerate().take(dims) {
        *m = address_mode(
            params
                .wrap(a)
                .map_err(|e| OpError::params("sampler", format!("{e:#}")))?,
        );
    }
    let border = match predefined_border_name(params.border) {
        Some("opaque-black") => vk::BorderColor::FLOAT_OPAQUE_BLACK,
        Some("opaque-white") => vk::BorderColor::FLOAT_OPAQUE_WHITE,
        _ => vk::BorderColor::FLOAT_TRANSPARENT_BLACK,
    };
    Ok(vk::SamplerCreateInfo::default()
        .mag_filter(filter)
        .min_filter(filter)
        .mipmap_mode(vk::SamplerMipmapMode::NEAREST)
        .address_mode_u(modes[0])
        .address_mode_v(modes[1])
        .address_mode_w(modes[2])
        .mip_lod_bias(0.0)
        .anisotropy_enable(false)
        .compare_enable(false)
        .min_lod(0.0)
        .max_lod(0.0)
        .border_color(border)
        .unnormalized_coordinates(false))
}

/// Which backend runs the samples.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Backend {
    /// The GLSL sampler, specialised to the whole sampler description by `#define`s.
    Glsl,
    /// The GLSL sampler with only filter, format and mode fixed at compile time; wrap,
    /// convention, origin and sub-texel bits are read from the push constants at run time
    /// (one pipeline serves many modes: the conformance matrix uses it to bound JIT time).
    GlslGeneric,
    /// The driver's `VkSampler`.
    Driver,
}

/// A benchmark probe: a shader in the samplers' harness that is no sampler, to show what a
/// part of the harness costs alone ([`prepare_probe`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Probe {
    /// A plain f32 four-texelFetch bilinear (repeat by `fract`) with none of the sampler
    /// description, one sample at a time: the cost of the fetches alone (2D RGBA8 only).
    PlainTexelFetch,
    /// The GLSL sampler's grid tiles storing their coordinates, no sampling: the ceiling of any
    /// sampler with that store path.
    StoreFloor,
}

/// What a prepared run dispatches: a [`Backend`] or a [`Probe`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Variant {
    Glsl,
    GlslGeneric,
    Driver,
    PlainProbe,
    StoreFloor,
}

impl From<Backend> for Variant {
    fn from(b: Backend) -> Self {
        match b {
            Backend::Glsl => Variant::Glsl,
            Backend::GlslGeneric => Variant::GlslGeneric,
            Backend::Driver => Variant::Driver,
        }
    }
}

impl From<Probe> for Variant {
    fn from(p: Probe) -> Self {
        match p {
            Probe::PlainTexelFetch => Variant::PlainProbe,
            Probe::StoreFloor => Variant::StoreFloor,
        }
    }
}

/// Everything that selects one specialisation of the sampling shaders (`sample2d`, `volume`
/// and their `_driver` twins): what [`kernel_defines`] turns into the shader and its defines,
/// for the runs and for the list of variants `texmap shaders` compiles ([`variants`]).
#[derive(Clone, Copy, Debug)]
struct KernelChoice {
    dims: usize,
    backend: Variant,
    mode: u32,
    spi: u32,
    path: GridPath,
    output: Output,
    params: SamplerParams,
    /// The LOD description of a mipmapped run.
    lod: Option<LodParams>,
    format: Format,
}

/// The shader and `#define`s of a sampling run: the one place they are made.
fn kernel_defines(k: &KernelChoice) -> (&'static str, Vec<(String, String)>) {
    let d = |key: &str, v: String| (key.to_string(), v);
    let mut defines = vec![d("MODE", k.mode.to_string()), d("SPI", k.spi.to_string())];
    match k.path {
        GridPath::Blocks => defines.push(d("GRID_BLOCKS", "1".into())),
        GridPath::Tiles(plan) => defines.extend(plan.defines().into_iter().map(|(k, v)| d(k, v))),
        GridPath::PerSample => {}
    }
    if k.output == Output::Unorm8 {
        defines.push(d("OUT_UNORM8", "1".into()));
    }
    let (glsl, driver) = match k.dims {
        2 => ("sample2d", "sample2d_driver"),
        _ => ("volume", "volume_driver"),
    };
    let lod_defines = k.lod.map(|l| l.defines()).unwrap_or_default();
    let format = d("FORMAT", (k.format as u32).to_string());
    match k.backend {
        Variant::Glsl | Variant::GlslGeneric | Variant::StoreFloor => {
            if k.backend == Variant::StoreFloor {
                defines.push(d("STORE_FLOOR", "1".into()));
            }
            defines.extend(
                k.params
                    .defines(k.dims)
                    .into_iter()
                    .filter(|(key, _)| k.backend != Variant::GlslGeneric || key == "FILTER"),
            );
            defines.extend(lod_defines);
            defines.push(format);
            (glsl, defines)
        }
        Variant::PlainProbe => {
            defines.push(d("PLAIN_PROBE", "1".into()));
            defines.push(format);
            (glsl, defines)
        }
        Variant::Driver => {
            defines.extend(
                lod_defines
                    .into_iter()
                    .filter(|(key, _)| key == "LOD" || key == "LOD_SOURCE"),
            );
            (driver, defines)
        }
    }
}

/// One prepared sampling run: kernel, push constants and buffers, dispatchable many times
/// (the benchmark) and read back once.
pub struct Prepared<'t> {
    img: &'t GpuImage,
    /// A LOD run's table buffer (the image's, then the LOD description), bound in its place.
    lod_table: Option<Buffer>,
    sampler: Option<crate::gpu::Sampler>,
    chunks: Chunks,
    count: usize,
}

/// How the GLSL sampler covers an output grid.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GridPath {
    /// One sample at a time.
    PerSample,
    /// 2x2 pixels sharing a 3x3 footprint (rotated 2D views).
    Blocks,
    /// Tiles sharing their taps per axis and one footprint ([`tiles`]; axis-aligned grids; a
    /// volume's lie in one slice).
    Tiles(TilePlan),
}

/// The path the GLSL sampler takes for `coords` on an `extent` image.
pub fn grid_path<'c>(
    params: &SamplerParams,
    extent: [u32; 3],
    coords: impl Into<Coords<'c>>,
) -> GridPath {
    let Ok(filter) = params.filter() else {
        return GridPath::PerSample;
    };
    match coords.into() {
        Coords::View {
            width,
            height,
            transform: [o, dx, dy],
        } => {
            if dx[1] == 0.0 && dy[0] == 0.0 {
                let [x, y] = view_axes(o, [dx[0], dy[1]], [width, height], [extent[0], extent[1]]);
                if let Some(plan) = tiles::plan(filter, x, y, None, TILE_X_LENS, TILE_Y_LENS_2D) {
                    let flip = params.origin == crate::params::sampler::Origin::LowerLeft as u32;
                    return GridPath::Tiles(plan.with_reach(x, y, flip, filter.taps() as u32));
                }
            }
            if grid_blocks_fit(params, [extent[0], extent[1]], width, height, &[o, dx, dy]) {
                GridPath::Blocks
            } else {
                GridPath::PerSample
            }
        }
        Coords::Grid3(g) => {
            let axis = |a: usize| GridAxis {
                origin: g.origin[a],
                step: g.step[a],
                count: g.size[a],
                texels: extent[a],
            };
            let flip = params.origin == crate::params::sampler::Origin::LowerLeft as u32;
            tiles::plan(
                filter,
                axis(0),
                axis(1),
                Some(axis(2)),
                TILE_X_LENS,
                TILE_Y_LENS_3D,
            )
            .map_or(GridPath::PerSample, |p| {
                GridPath::Tiles(p.with_reach(axis(0), axis(1), flip, filter.taps() as u32))
            })
        }
        Coords::Points2(_) | Coords::Points3(_) => GridPath::PerSample,
    }
}

/// The two axes of an axis-aligned 2D view through origin `o` with per-pixel `step`s, `count`
/// pixels on a texture (or level) of `texels`.
fn view_axes(o: [f32; 2], step: [f32; 2], count: [u32; 2], texels: [u32; 2]) -> [GridAxis; 2] {
    [0, 1].map(|a| GridAxis {
        origin: o[a],
        step: step[a],
        count: count[a],
        texels: texels[a],
    })
}

/// Whether the GLSL sampler's grid blocks serve a `width` x `height` grid through `[o, dx, dy]`
/// on a `size` texture: 2x2 output pixels per invocation sharing a 3x3 texel footprint (a
/// third fewer texel reads per sample than separate 2x2s). They need 2-tap filters and every
/// pair of pixels in a block within one texel per axis, checked here in f64 with bounds on the
/// shader's f32 coordinate rounding.
fn grid_blocks_fit(
    params: &SamplerParams,
    size: [u32; 2],
    width: u32,
    height: u32,
    [o, dx, dy]: &[[f32; 2]; 3],
) -> bool {
    if !matches!(params.filter(), Ok(Filter::Linear | Filter::Hermite)) {
        return false;
    }
    // Pixel centres px + 0.5 exact in f32.
    if width >= 1 << 22 || height >= 1 << 22 {
        return false;
    }
    let (fx, fy) = (width as f64 - 0.5, height as f64 - 0.5);
    (0..2).all(|a| {
        let n = size[a] as f64;
        let (o, dx, dy) = (o[a] as f64, dx[a] as f64, dy[a] as f64);
        // |uv| bound and the error of its three f32 roundings (2^-24 relative each).
        let mag = o.abs() + dx.abs() * fx + dy.abs() * fy;
        let err = 4.0 * mag * (f32::EPSILON as f64 / 2.0);
        // Spread of a block's texel positions (its pixels differ by dx, dy, dx +- dy), plus
        // both ends' rounding and the f32 position arithmetic (four roundings of values at
        // most n per sample: src/gpu/ops/tiles.rs); positions below POSITION_LIMIT keep the
        // shader's integer first taps exact.
        let u = f32::EPSILON as f64 / 2.0;
        let spread = (dx.abs() + dy.abs()) * n + 2.0 * err * n + 2.0 * 4.0 * n * u;
        mag.is_finite() && mag * n < POSITION_LIMIT && spread * (1.0 + 1e-9) + 1e-9 <= 1.0
    })
}

/// The GLSL sampler's path for a view sampled across levels: grid tiles where the view is
/// axis aligned and isotropic filtering reads the same levels for every sample (a view's
/// gradients are uniform), with a tile plan proven at every level the LOD can select
/// (lambda within the GLSL's log2 error, [`crate::params::lod::LOG2_ERROR`]); else per sample.
pub fn lod_tile_path<'c>(
    params: &SamplerParams,
    lod: &LodParams,
    extent: [u32; 3],
    coords: impl Into<Coords<'c>>,
) -> GridPath {
    use crate::params::lod::{footprint, lambda_of, select, LOG2_ERROR};
    let Coords::View {
        width,
        height,
        transform: [o, dx, dy],
    } = coords.into()
    else {
        return GridPath::PerSample;
    };
    let Ok(filter) = params.filter() else {
        return GridPath::PerSample;
    };
    if lod.anisotropy != 1 || dx[1] != 0.0 || dy[0] != 0.0 {
        return GridPath::PerSample;
    }
    let size = [extent[0], extent[1], 1];
    let f = footprint([dx[0], dx[1], 0.0], [dy[0], dy[1], 0.0], size, 2, lod);
    let l = lambda_of(f.q);
    if !l.is_finite() {
        return GridPath::PerSample;
    }
    let mut levels: Vec<u32> = Vec::new();
    for lam in [l - LOG2_ERROR, l, l + LOG2_ERROR] {
        for lf in [
            lam as f32,
            f32::from_bits((lam as f32).to_bits().wrapping_add(1)),
            f32::from_bits((lam as f32).to_bits().wrapping_sub(1)),
        ] {
            let s = select(lf, lod);
            for k in [s.level, s.next] {
                if !levels.contains(&k) {
                    levels.push(k);
                }
            }
        }
    }
    for &tx in TILE_X_LENS {
        for &ty in TILE_Y_LENS_2D {
            let mut foot = [0u32; 2];
            let ok = levels.iter().all(|&k| {
                let ls = crate::params::mip::level_size([size[0], size[1], 1], k);
                let [x, y] = view_axes(o, [dx[0], dy[1]], [width, height], [ls[0], ls[1]]);
                match tiles::plan(filter, x, y, None, &[tx], &[ty]) {
                    Some(p) => {
                        foot = [foot[0].max(p.foot[0]), foot[1].max(p.foot[1])];
                        true
                    }
                    None => false,
                }
            });
            if ok {
                // Each level's reach differs: every sample sums the whole footprint.
                return GridPath::Tiles(TilePlan {
                    tile: [tx, ty],
                    foot,
                    reach: [[foot[0]; 4], [foot[1]; 4]],
                });
            }
        }
    }
    GridPath::PerSample
}

/// Prepares sampling `img` with `params` at `coords` on `backend`, storing `output`.
pub fn prepare<'t, 'c>(
    gpu: &Gpu,
    img: &'t GpuImage,
    params: &SamplerParams,
    coords: impl Into<Coords<'c>>,
    backend: Backend,
    output: Output,
) -> OpResult<Prepared<'t>> {
    prepare_with(gpu, img, params, coords, backend, output, true)
}

/// [`prepare`], with the GLSL sampler's shared-footprint paths ([`grid_path`]) allowed or not
/// (tests compare them with the per-sample path).
pub fn prepare_with<'t, 'c>(
    gpu: &Gpu,
    img: &'t GpuImage,
    params: &SamplerParams,
    coords: impl Into<Coords<'c>>,
    backend: Backend,
    output: Output,
    allow_blocks: bool,
) -> OpResult<Prepared<'t>> {
    prepare_lod(
        gpu,
        img,
        params,
        None,
        coords,
        backend,
        output,
        allow_blocks,
    )
}

/// [`prepare_with`] sampling across levels with `lod` (`None`: the base level, as before).
/// The GLSL sampler takes its per-sample path or, on an axis-aligned view, tiles proven at
/// every level ([`lod_tile_path`]); the driver oracle keeps its grid tiles.
#[allow(clippy::too_many_arguments)]
pub fn prepare_lod<'t, 'c>(
    gpu: &Gpu,
    img: &'t GpuImage,
    params: &SamplerParams,
    lod: Option<&Lod>,
    coords: impl Into<Coords<'c>>,
    backend: Backend,
    output: Output,
    allow_blocks: bool,
) -> OpResult<Prepared<'t>> {
    let how = How {
        lod,
        backend: backend.into(),
        output,
        allow_blocks,
    };
    prepare_variant(gpu, img, params, &coords.into(), how)
}

/// A benchmark [`Probe`] in the samplers' harness, prepared as [`prepare_with`] prepares a
/// sampler.
pub fn prepare_probe<'t, 'c>(
    gpu: &Gpu,
    img: &'t GpuImage,
    params: &SamplerParams,
    coords: impl Into<Coords<'c>>,
    probe: Probe,
    output: Output,
    allow_blocks: bool,
) -> OpResult<Prepared<'t>> {
    let how = How {
        lod: None,
        backend: probe.into(),
        output,
        allow_blocks,
    };
    prepare_variant(gpu, img, params, &coords.into(), how)
}

/// The LOD description `lod` asks for, checked against the image and the coordinates.
fn lod_params(op: &'static str, img: &GpuImage, lod: &Lod, coords: &Coords) -> OpResult<LodParams> {
    lod.params
        .validate()
        .map_err(|e| OpError::params(op, format!("{e:#}")))?;
    ensure_op!(
        op,
        lod.params.levels == img.info.levels,
        "LOD description for {} levels, the image has {}",
        lod.params.levels,
        img.info.levels
    );
    let (source, n) = match (lod.points, coords) {
        (LodPoints::View, Coords::View { .. }) => (SOURCE_GRADIENTS, None),
        (LodPoints::Lod(v), Coords::Points2(_)) => (SOURCE_EXPLICIT, Some(v.len())),
        (LodPoints::Grad(v), Coords::Points2(_)) => (SOURCE_GRADIENTS, Some(v.len())),
        (LodPoints::Lod(v), Coords::Points3(_)) => (SOURCE_EXPLICIT, Some(v.len())),
        (LodPoints::Grad3(v), Coords::Points3(_)) => (SOURCE_GRADIENTS, Some(v.len())),
        (_, Coords::Grid3(_)) => {
            return Err(OpError::invalid(
                op,
                "a volume grid has no gradients: sample a volume across levels at points \
                 (an explicit LOD or gradients each)",
            ))
        }
        _ => {
            return Err(OpError::invalid(
                op,
                "LOD input: a view takes its gradients from the grid, points a LOD or \
                 gradients each",
            ))
        }
    };
    ensure_op!(
        op,
        lod.params.source == source,
        "LOD source code does not match the input"
    );
    if let Some(n) = n {
        ensure_op!(
            op,
            n == coords.count(),
            "{n} LOD inputs for {} points",
            coords.count()
        );
    }
    Ok(lod.params)
}

/// The path a run takes: the LOD tiles or per-sample path across levels, the shared-footprint
/// paths on the base level ([`grid_path`]), the driver oracle's grid tiles, else per sample;
/// a shared path whose whole rows (or slice) do not fit one dispatch falls back to per sample.
fn choose_path(
    backend: Variant,
    lod: Option<&LodParams>,
    allow_blocks: bool,
    params: &SamplerParams,
    extent: [u32; 3],
    coords: &Coords,
    per_chunk: usize,
) -> GridPath {
    let path = match (backend, lod) {
        (Variant::Glsl | Variant::GlslGeneric, Some(l)) if allow_blocks => {
            lod_tile_path(params, l, extent, coords)
        }
        (_, Some(_)) if backend != Variant::Driver => GridPath::PerSample,
        (Variant::Glsl | Variant::GlslGeneric | Variant::StoreFloor, _) if allow_blocks => {
            grid_path(params, extent, coords)
        }
        (Variant::Driver, _) if allow_blocks && coords.is_grid() => {
            GridPath::Tiles(TilePlan::grouping(DRIVER_TILE))
        }
        _ => GridPath::PerSample,
    };
    match grid_layout(path, coords) {
        (_, _, whole) if path != GridPath::PerSample && whole > per_chunk => GridPath::PerSample,
        _ => path,
    }
}

/// Row pitch of the results, rows per invocation, and the results one dispatch must hold
/// whole (shared paths: a 2D view's rows of tiles or blocks; a volume's slice).
fn grid_layout(path: GridPath, coords: &Coords) -> (u32, u32, usize) {
    let (pitch, rows) = match (path, coords) {
        (GridPath::Tiles(t), Coords::View { width, .. }) => {
            (width.next_multiple_of(t.tile[0]), t.tile[1])
        }
        (GridPath::Tiles(t), Coords::Grid3(g)) => (g.size[0].next_multiple_of(t.tile[0]), 1),
        (GridPath::Blocks, Coords::View { width, .. }) => (*width, 2),
        (_, Coords::View { width, .. }) => (*width, 1),
        (_, Coords::Grid3(g)) => (g.size[0], 1),
        _ => (0, 1),
    };
    let whole = match coords {
        Coords::Grid3(g) => pitch as usize * g.size[1] as usize,
        _ => pitch as usize * rows as usize,
    };
    (pitch, rows, whole)
}

/// The kernel of `shader` with `defines`, and for the driver oracle its `VkSampler` (the
/// modes it lacks refused by name).
#[allow(clippy::too_many_arguments)]
fn kernel_and_sampler(
    gpu: &Gpu,
    op: &'static str,
    img: &GpuImage,
    params: &SamplerParams,
    backend: Variant,
    lod: Option<&LodParams>,
    shader: &str,
    defines: &[(String, String)],
) -> OpResult<(Arc<Kernel>, Option<crate::gpu::Sampler>)> {
    let (dims, format) = (img.info.dims, img.info.format);
    let defines: Vec<(&str, String)> = defines
        .iter()
        .map(|(k, v)| (k.as_str(), v.clone()))
        .collect();
    match backend {
        Variant::Glsl | Variant::GlslGeneric | Variant::StoreFloor => {}
        Variant::PlainProbe => ensure_op!(
            op,
            dims == 2 && format == Format::Rgba8,
            "the plain probe reads 2D RGBA8 textures only"
        ),
        Variant::Driver => {
            if let Some(e) = driver_unsupported(params, dims, gpu.info()) {
                return Err(e);
            }
            ensure_op!(
                op,
                img.driver_image().is_some(),
                "texture was uploaded without its driver image"
            );
            let vk_info = match lod {
                Some(l) => {
                    if l.anisotropy > 1 && gpu.info().max_sampler_anisotropy == 0.0 {
                        return Err(OpError::DriverUnsupported {
                            device: gpu.info().name.clone(),
                            mode: "anisotropic filtering (samplerAnisotropy)".into(),
                        });
                    }
                    vk_sampler_info_lod(params, dims, l)?
                }
                None => vk_sampler_info(params, dims)?,
            };
            let smp = gpu.create_sampler(&vk_info, &format!("{op} {}", params.label(dims)))?;
            return Ok((gpu.kernel(shader, &defines)?, Some(smp)));
        }
    }
    Ok((gpu.kernel(shader, &defines)?, None))
}

/// The table buffer of a GLSL run across levels: the image's sRGB decode table, the
/// reciprocal table, then the LOD description.
fn lod_table(gpu: &Gpu, lod: &LodParams) -> OpResult<Buffer> {
    let mut table = srgb_decode_table();
    table.extend(crate::params::lod::rcp_table());
    table.extend(bytemuck::cast_slice::<LodParams, f32>(
        std::slice::from_ref(lod),
    ));
    Ok(gpu.upload_buffer(
        "sampler lod tables",
        vk::BufferUsageFlags::STORAGE_BUFFER,
        &table,
    )?)
}

/// What every dispatch of one run shares: the device, the image, the sampler description,
/// the coordinates, the output and the limits a dispatch lives within.
struct ChunkPlan<'a, 'c> {
    gpu: &'a Gpu,
    op: &'static str,
    info: ImageInfo,
    params: &'a SamplerParams,
    coords: &'a Coords<'c>,
    output: Output,
    /// Results one dispatch holds (one storage-buffer binding).
    per_chunk: usize,
    max_groups: [u32; 3],
}

impl ChunkPlan<'_, '_> {
    /// Push constants: each image type's shaders read their own struct (the 128 bytes of a
    /// volume's are full), filled here from one set of values.
    fn push(
        &self,
        count: usize,
        mode: u32,
        grid: &dyn Fn(&mut Sample2dParams, &mut VolumeParams),
    ) -> Vec<u8> {
        let info = self.info;
        let mut p2 = Sample2dParams {
            sampler: *self.params,
            size: [info.extent[0], info.extent[1]],
            format: info.format as u32,
            count: count as u32,
            mode,
            ..bytemuck::Zeroable::zeroed()
        };
        let mut p3 = VolumeParams {
            sampler: *self.params,
            size: info.extent,
            format: info.format as u32,
            count: count as u32,
            mode,
            ..bytemuck::Zeroable::zeroed()
        };
        grid(&mut p2, &mut p3);
        match info.dims {
            2 => bytemuck::bytes_of(&p2).to_vec(),
            _ => bytemuck::bytes_of(&p3).to_vec(),
        }
    }

    /// A results buffer for `n` results.
    fn results(&self, n: u64) -> OpResult<Buffer> {
        Ok(self.gpu.create_buffer(&BufferDesc::storage(
            "sampler results",
            n * self.output.bytes(),
        ))?)
    }

    /// Points mode: each dispatch uploads its share of the points (`per_group` samples a
    /// workgroup).
    fn point_chunks(&self, lod: Option<&Lod>, per_group: usize) -> OpResult<Vec<Chunk>> {
        let count = self.coords.count();
        let lod_points = lod.map(|l| l.points);
        let mut chunks = Vec::new();
        let mut start = 0usize;
        while start < count {
            let n = self.per_chunk.min(count - start);
            let mut words = Vec::new();
            for i in start..start + n {
                point_words(self.coords, lod_points, i, &mut words);
            }
            let points = self.gpu.upload_buffer(
                "sampler points",
                vk::BufferUsageFlags::STORAGE_BUFFER,
                &words,
            )?;
            let total = n.div_ceil(per_group).max(1) as u32;
            let gx = total.min(self.max_groups[0].max(1));
            chunks.push(Chunk {
                params: self.push(n, MODE_POINTS, &|_, _| {}),
                points: Some(points),
                results: self.results(n as u64)?,
                groups: [gx, total.div_ceil(gx), 1],
                count: n,
                rows: None,
            });
            start += n;
        }
        Ok(chunks)
    }

    /// Grid mode: whole rows (2D) or slices (3D) per dispatch, one workgroup row per output
    /// row, or per row of blocks or tiles (so dispatches hold whole ones); `per_group` samples
    /// a workgroup on the per-sample path.
    fn grid_chunks(&self, path: GridPath, per_group: usize) -> OpResult<Vec<Chunk>> {
        let (pitch, tile_rows, _) = grid_layout(path, self.coords);
        let per_group = match path {
            GridPath::Tiles(t) => LOCAL_SIZE as usize * t.tile[0] as usize,
            GridPath::Blocks => LOCAL_SIZE as usize * 2,
            GridPath::PerSample => per_group,
        };
        let gx = (pitch as usize).div_ceil(per_group) as u32;
        match *self.coords {
            Coords::View {
                width,
                height,
                transform,
            } => self.view_chunks([width, height], transform, [pitch, tile_rows, gx]),
            Coords::Grid3(g) => self.slice_chunks(&g, path, pitch, gx),
            Coords::Points2(_) | Coords::Points3(_) => {
                Err(OpError::invalid(self.op, "points in grid mode"))
            }
        }
    }

    /// A 2D view's dispatches: whole rows of tiles each, `gx` workgroups across.
    fn view_chunks(
        &self,
        [width, height]: [u32; 2],
        transform: [[f32; 2]; 3],
        [pitch, tile_rows, gx]: [u32; 3],
    ) -> OpResult<Vec<Chunk>> {
        let max_groups = self.max_groups;
        ensure_op!(
            self.op,
            gx <= max_groups[0],
            "grid width {width} needs {gx} workgroups across, the device allows {}",
            max_groups[0]
        );
        let rows_per_chunk = (self.per_chunk / pitch as usize)
            .max(1)
            .min(max_groups[1].max(1) as usize * tile_rows as usize)
            as u32;
        let rows_per_chunk = (rows_per_chunk / tile_rows * tile_rows).max(tile_rows);
        let mut chunks = Vec::new();
        let mut row = 0u32;
        while row < height {
            let rows = rows_per_chunk.min(height - row);
            let n = rows as u64 * width as u64;
            chunks.push(Chunk {
                params: self.push(n as usize, MODE_GRID, &|p, _| {
                    p.grid_width = width;
                    p.grid_base = row;
                    p.grid_rows = rows;
                    p.grid_origin = transform[0];
                    p.grid_dx = transform[1];
                    p.grid_dy = transform[2];
                    p.grid_pitch = pitch;
                }),
                points: None,
                results: self.results(rows as u64 * pitch as u64)?,
                groups: [gx, rows.div_ceil(tile_rows), 1],
                count: n as usize,
                rows: Some((width as usize, pitch as usize)),
            });
            row += rows;
        }
        Ok(chunks)
    }

    /// A volume grid's dispatches: whole slices each, `gx` workgroups across.
    fn slice_chunks(
        &self,
        g: &VolumeGrid,
        path: GridPath,
        pitch: u32,
        gx: u32,
    ) -> OpResult<Vec<Chunk>> {
        let max_groups = self.max_groups;
        let tile_rows = match path {
            GridPath::Tiles(t) => t.tile[1],
            _ => 1,
        };
        let plane = pitch as usize * g.size[1] as usize;
        let gy = g.size[1].div_ceil(tile_rows);
        ensure_op!(
            self.op,
            gx <= max_groups[0] && gy <= max_groups[1],
            "grid {:?} needs {gx}x{gy} workgroups, the device allows {:?}",
            g.size,
            max_groups
        );
        let slices_per_chunk = (self.per_chunk / plane.max(1))
            .max(1)
            .min(max_groups[2].max(1) as usize) as u32;
        let mut chunks = Vec::new();
        let mut z = 0u32;
        while z < g.size[2] {
            let slices = slices_per_chunk.min(g.size[2] - z);
            let n = g.size[0] as u64 * g.size[1] as u64 * slices as u64;
            chunks.push(Chunk {
                params: self.push(n as usize, MODE_GRID, &|_, p| {
                    p.grid_pitch = pitch;
                    p.grid_base = z;
                    p.grid_slices = slices;
                    p.grid_size = g.size;
                    p.grid_origin = g.origin;
                    p.grid_step = g.step;
                }),
                points: None,
                results: self.results(plane as u64 * slices as u64)?,
                groups: [gx, gy, slices],
                count: n as usize,
                rows: Some((g.size[0] as usize, pitch as usize)),
            });
            z += slices;
        }
        Ok(chunks)
    }
}

/// Sample `i`'s words in the points buffer: 2D (u, v), then (lod, 0) or the two gradient
/// pairs; 3D (u, v, w, lod), or (u, v, w, 0) and the two gradient triples (each padded to 4);
/// a volume grid run as points, its coordinate made with the shaders' own f32 arithmetic.
fn point_words(coords: &Coords, lod_points: Option<LodPoints>, i: usize, out: &mut Vec<f32>) {
    match *coords {
        Coords::Points2(p) => {
            out.extend_from_slice(&p[i]);
            match lod_points {
                Some(LodPoints::Lod(v)) => out.extend_from_slice(&[v[i], 0.0]),
                Some(LodPoints::Grad(v)) => out.extend_from_slice(&v[i]),
                _ => {}
            }
        }
        Coords::Points3(p) => {
            let [u, v, w] = p[i];
            match lod_points {
                Some(LodPoints::Lod(l)) => out.extend_from_slice(&[u, v, w, l[i]]),
                Some(LodPoints::Grad3(g)) => {
                    let g = g[i];
                    out.extend_from_slice(&[u, v, w, 0.0, g[0], g[1], g[2], 0.0]);
                    out.extend_from_slice(&[g[3], g[4], g[5], 0.0]);
                }
                _ => out.extend_from_slice(&[u, v, w, 0.0]),
            }
        }
        Coords::Grid3(g) => {
            let (w, h) = (g.size[0] as usize, g.size[1] as usize);
            let p = g.uvw([(i % w) as u32, (i / w % h) as u32, (i / (w * h)) as u32]);
            out.extend_from_slice(&[p[0], p[1], p[2], 0.0]);
        }
        Coords::View { .. } => {}
    }
}

/// The number of samples of `coords`, refused when there are none, more than one run takes,
/// or (the store-floor probe) when `path` has no grid tiles.
fn checked_count(
    op: &'static str,
    coords: &Coords,
    backend: Variant,
    path: GridPath,
) -> OpResult<usize> {
    let count = coords.count();
    ensure_op!(op, count > 0, "nothing to sample: no points");
    ensure_op!(
        op,
        count <= u32::MAX as usize / 2,
        "{count} samples are more than one run takes"
    );
    ensure_op!(
        op,
        backend != Variant::StoreFloor || matches!(path, GridPath::Tiles(_)),
        "the store-floor probe needs grid tiles"
    );
    Ok(count)
}

/// The points buffer grid dispatches bind (the binding must exist; nothing reads it).
fn no_points(gpu: &Gpu) -> OpResult<Buffer> {
    Ok(gpu.upload_buffer(
        "sampler no points",
        vk::BufferUsageFlags::STORAGE_BUFFER,
        &[[0f32; 4]],
    )?)
}

/// The shaders' `MODE` of a run: grid, or points for point lists and for a volume grid run as
/// points. A volume's shaders split a grid by whole slices only: a grid one slice of which
/// exceeds one binding (or the workgroup counts) runs as points instead, its coordinates made
/// chunk by chunk with the shaders' own f32 arithmetic (`VolumeGrid::uvw`), so the values are
/// the same.
fn run_mode(
    coords: &Coords,
    path: GridPath,
    spi: u32,
    per_chunk: usize,
    max_groups: [u32; 3],
) -> u32 {
    let grid_as_points = match coords {
        Coords::Grid3(g) if path == GridPath::PerSample => {
            let gx = (g.size[0] as usize).div_ceil((LOCAL_SIZE * spi) as usize);
            g.size[0] as usize * g.size[1] as usize > per_chunk
                || gx > max_groups[0] as usize
                || g.size[1] > max_groups[1]
        }
        _ => false,
    };
    if coords.is_grid() && !grid_as_points {
        MODE_GRID
    } else {
        MODE_POINTS
    }
}

/// How one run samples: across levels with `lod` (`None`: the base level), as `backend`, into
/// `output`, with the shared-footprint paths allowed or not.
#[derive(Clone, Copy)]
struct How<'l, 'a> {
    lod: Option<&'l Lod<'a>>,
    backend: Variant,
    output: Output,
    allow_blocks: bool,
}

/// The checked inputs of one run and the way it takes: the op's name, the results one
/// dispatch holds, the LOD description, the path, the sample count, the samples per
/// invocation, the device's workgroup counts and the shaders' `MODE`.
struct Route {
    op: &'static str,
    per_chunk: usize,
    lod_params: Option<LodParams>,
    path: GridPath,
    count: usize,
    spi: u32,
    max_groups: [u32; 3],
    mode: u32,
}

/// Checks the inputs of sampling `img` with `params` at `coords` as `how` says, and chooses
/// the path and the mode.
fn route(
    gpu: &Gpu,
    img: &GpuImage,
    params: &SamplerParams,
    coords: &Coords,
    how: How<'_, '_>,
) -> OpResult<Route> {
    let info = img.info;
    let dims = info.dims;
    let op = op_name(dims);
    ensure_op!(
        op,
        coords.dims() == dims,
        "{}D coordinates for a {dims}D image",
        coords.dims()
    );
    let per_chunk = results_per_dispatch(gpu, how.output);
    params
        .validate(dims)
        .map_err(|e| OpError::params(op, format!("{e:#}")))?;
    let lod_params = match how.lod {
        None => None,
        Some(l) => Some(lod_params(op, img, l, coords)?),
    };
    let path = choose_path(
        how.backend,
        lod_params.as_ref(),
        how.allow_blocks,
        params,
        info.extent,
        coords,
        per_chunk,
    );
    let count = checked_count(op, coords, how.backend, path)?;
    let spi = match how.backend {
        Variant::Driver | Variant::PlainProbe => DRIVER_SAMPLES_PER_INVOCATION,
        _ => SAMPLES_PER_INVOCATION,
    };
    let max_groups = gpu.info().max_compute_work_group_count;
    let mode = run_mode(coords, path, spi, per_chunk, max_groups);
    Ok(Route {
        op,
        per_chunk,
        lod_params,
        path,
        count,
        spi,
        max_groups,
        mode,
    })
}

/// Prepares one run: checks the inputs, chooses the path, the mode ([`route`]) and the kernel,
/// and makes every dispatch's push constants and buffers.
fn prepare_variant<'t>(
    gpu: &Gpu,
    img: &'t GpuImage,
    params: &SamplerParams,
    coords: &Coords,
    how: How<'_, '_>,
) -> OpResult<Prepared<'t>> {
    let r = route(gpu, img, params, coords, how)?;
    let (info, backend, output) = (img.info, how.backend, how.output);
    let (shader, defines) = kernel_defines(&KernelChoice {
        dims: info.dims,
        backend,
        mode: r.mode,
        spi: r.spi,
        path: r.path,
        output,
        params: *params,
        lod: r.lod_params,
        format: info.format,
    });
    let (kernel, sampler) = kernel_and_sampler(
        gpu,
        r.op,
        img,
        params,
        backend,
        r.lod_params.as_ref(),
        shader,
        &defines,
    )?;
    let plan = ChunkPlan {
        gpu,
        op: r.op,
        info,
        params,
        coords,
        output,
        per_chunk: r.per_chunk,
        max_groups: r.max_groups,
    };
    let per_group = (LOCAL_SIZE * r.spi) as usize;
    let chunks = if r.mode == MODE_POINTS {
        plan.point_chunks(how.lod, per_group)?
    } else {
        plan.grid_chunks(r.path, per_group)?
    };
    // Grid dispatches still bind a points buffer (the binding must exist).
    let dummy_points = match r.mode {
        MODE_GRID => Some(no_points(gpu)?),
        _ => None,
    };
    let lod_table = match r.lod_params {
        Some(l) if backend != Variant::Driver => Some(lod_table(gpu, &l)?),
        _ => None,
    };
    Ok(Prepared {
        img,
        lod_table,
        sampler,
        chunks: Chunks {
            kernel,
            list: chunks,
            dummy_points,
            output,
        },
        count: r.count,
    })
}

impl Prepared<'_> {
    /// Dispatches every chunk once; returns the summed GPU time in nanoseconds (wall time
    /// where the device has no timestamps).
    pub fn run(&self, gpu: &Gpu) -> OpResult<f64> {
        let img = self.img;
        self.chunks.run(gpu, |points, results| match &self.sampler {
            None => vec![
                Binding::SampledImage(0, &img.image),
                Binding::Buffer(1, self.lod_table.as_ref().unwrap_or(&img.srgb_table)),
                Binding::Buffer(2, points),
                Binding::Buffer(3, results),
            ],
            Some(smp) => vec![
                // prepare() checked that the driver image exists.
                Binding::SampledImage(0, img.driver_image().unwrap_or(&img.image)),
                Binding::Sampler(1, smp),
                Binding::Buffer(2, points),
                Binding::Buffer(3, results),
            ],
        })
    }

    /// Number of samples.
    pub fn count(&self) -> usize {
        self.count
    }

    /// Reads every result back, in sample order (unorm8 results as `t / 255`).
    pub fn read(&self, gpu: &Gpu) -> OpResult<Vec<[f32; 4]>> {
        self.chunks.read(gpu)
    }

    /// Reads the results of an [`Output::Unorm8`] run back as bytes (a quarter of the host
    /// memory of [`Prepared::read`]), freeing each dispatch's results once read.
    pub fn read_unorm8(self, gpu: &Gpu) -> OpResult<Vec<[u8; 4]>> {
        self.chunks.read_unorm8(gpu)
    }
}

/// Samples `img` with `params` at `coords` on `backend` once: results and GPU milliseconds.
pub fn sample<'c>(
    gpu: &Gpu,
    img: &GpuImage,
    params: &SamplerParams,
    coords: impl Into<Coords<'c>>,
    backend: Backend,
) -> OpResult<(Vec<[f32; 4]>, f64)> {
    let prepared = prepare(gpu, img, params, coords, backend, Output::F32)?;
    let ns = prepared.run(gpu)?;
    Ok((prepared.read(gpu)?, ns * 1e-6))
}

/// Samples `img` (a chain of `lod.params.levels` levels) across levels once: results and GPU
/// milliseconds.
pub fn sample_lod<'c>(
    gpu: &Gpu,
    img: &GpuImage,
    params: &SamplerParams,
    lod: &Lod,
    coords: impl Into<Coords<'c>>,
    backend: Backend,
) -> OpResult<(Vec<[f32; 4]>, f64)> {
    let prepared = prepare_lod(
        gpu,
        img,
        params,
        Some(lod),
        coords,
        backend,
        Output::F32,
        true,
    )?;
    let ns = prepared.run(gpu)?;
    Ok((prepared.read(gpu)?, ns * 1e-6))
}

/// The variants of the sampling shaders the ops can request, each made by [`kernel_defines`]
/// as a run makes it: every value of every switch the defines carry (filter, wrap, convention,
/// origin, sub-texel weights, mode, grid path, output, format, backend, probe, mipmap, LOD
/// source, anisotropy) at least once, the others at a run's usual values. The numbers that
/// only size loops or tables (SPI, tile and footprint extents, MIP_BITS) take one value each.
pub(super) fn variants() -> Vec<(&'static str, Vec<(String, String)>)> {
    let mut out = Vec::new();
    for dims in [2usize, 3] {
        let base = KernelChoice {
            dims,
            backend: Variant::Glsl,
            mode: MODE_GRID,
            spi: SAMPLES_PER_INVOCATION,
            path: GridPath::PerSample,
            output: Output::F32,
            params: SamplerParams::default(),
            lod: None,
            format: Format::Rgba8,
        };
        let mut choices = vec![base];
        choices.extend(glsl_choices(base));
        choices.extend(lod_choices(base));
        choices.extend(driver_choices(base));
        out.extend(choices.iter().map(kernel_defines));
    }
    out
}

/// `base` with `f` applied.
fn with(base: KernelChoice, f: &dyn Fn(&mut KernelChoice)) -> KernelChoice {
    let mut c = base;
    f(&mut c);
    c
}

/// Tiles with a footprint (reaches shorter than it, so REACH_* too).
const FOOTPRINT_TILES: GridPath = GridPath::Tiles(TilePlan {
    tile: [4, 2],
    foot: [3, 3],
    reach: [[2, 2, 3, 3], [2, 3, 0, 0]],
});

/// The GLSL sampler's variants on the base level: each filter (per sample and on tiles), wrap,
/// convention, origin, sub-texel bits, mode, output, path, probe and format of `base`'s image
/// type, the generic pipeline and the store-floor probe.
fn glsl_choices(base: KernelChoice) -> Vec<KernelChoice> {
    use crate::params::sampler as sp;
    let dims = base.dims;
    let mut choices = Vec::new();
    // Bicubic is 2D only; volumes have R8 where images have sRGB.
    let (filters, formats): (&[u32], &[Format]) = if dims == 2 {
        (
            &[
                sp::FILTER_NEAREST,
                sp::FILTER_LINEAR,
                sp::FILTER_HERMITE,
                sp::FILTER_BICUBIC,
            ],
            &[
                Format::Rgba8,
                Format::Rgba8Srgb,
                Format::R32f,
                Format::Rgba32f,
            ],
        )
    } else {
        (
            &[sp::FILTER_NEAREST, sp::FILTER_LINEAR, sp::FILTER_HERMITE],
            &[Format::R8, Format::Rgba8, Format::R32f, Format::Rgba32f],
        )
    };
    for &filter in filters {
        choices.push(with(base, &|c| c.params.filter = filter));
        choices.push(with(base, &|c| {
            c.params.filter = filter;
            c.path = FOOTPRINT_TILES;
        }));
    }
    for wrap in 0..=sp::WRAP_MIRROR_CLAMP_TO_EDGE {
        choices.push(with(base, &|c| c.params.wrap = [wrap; 4]));
    }
    choices.push(with(base, &|c| c.params.convention = sp::CONVENTION_CORNER));
    choices.push(with(base, &|c| c.params.origin = sp::ORIGIN_LOWER_LEFT));
    choices.push(with(base, &|c| {
        c.params.subtexel_bits = sp::MAX_SUBTEXEL_BITS
    }));
    choices.push(with(base, &|c| c.mode = MODE_POINTS));
    choices.push(with(base, &|c| c.output = Output::Unorm8));
    // The tiles' RGBA8 pixel pairs: one 64-bit store, or two 32-bit ones without
    // shaderInt64 (shaders/common/results.glsl).
    choices.push(with(base, &|c| {
        c.output = Output::Unorm8;
        c.path = FOOTPRINT_TILES;
    }));
    if dims == 2 {
        choices.push(with(base, &|c| c.path = GridPath::Blocks));
        choices.push(with(base, &|c| c.backend = Variant::PlainProbe));
    }
    for &format in formats {
        choices.push(with(base, &|c| c.format = format));
    }
    choices.push(with(base, &|c| c.backend = Variant::GlslGeneric));
    // The store-floor probe runs on the GLSL sampler's own tiles.
    choices.push(with(base, &|c| {
        c.backend = Variant::StoreFloor;
        c.path = FOOTPRINT_TILES;
    }));
    choices
}

/// A LOD description of 4 levels with 4-bit `delta` for the variant list.
fn variant_lod(mipmap: u32, source: u32, anisotropy: u32) -> LodParams {
    let mut l = <LodParams as bytemuck::Zeroable>::zeroed();
    l.mipmap = mipmap;
    l.levels = 4;
    l.source = source;
    l.mip_bits = 4;
    l.anisotropy = anisotropy;
    l
}

/// The GLSL sampler across levels: every mip mode with every LOD source, and anisotropy.
fn lod_choices(base: KernelChoice) -> Vec<KernelChoice> {
    use crate::params::lod::{MIPMAP_LINEAR, MIPMAP_NEAREST, MIPMAP_NONE};
    let mut lods = Vec::new();
    for mipmap in [MIPMAP_NONE, MIPMAP_NEAREST, MIPMAP_LINEAR] {
        for source in [SOURCE_EXPLICIT, SOURCE_GRADIENTS] {
            lods.push(variant_lod(mipmap, source, 1));
        }
    }
    lods.push(variant_lod(MIPMAP_LINEAR, SOURCE_GRADIENTS, 4));
    lods.into_iter()
        .map(|l| with(base, &|c| c.lod = Some(l)))
        .collect()
}

/// The driver oracle: its own shader, grid (grouping tiles) and points, with and without a
/// LOD.
fn driver_choices(base: KernelChoice) -> Vec<KernelChoice> {
    use crate::params::lod::MIPMAP_LINEAR;
    let driver = with(base, &|c| {
        c.backend = Variant::Driver;
        c.spi = DRIVER_SAMPLES_PER_INVOCATION;
    });
    let mut choices = vec![
        driver,
        KernelChoice {
            path: GridPath::Tiles(TilePlan::grouping(DRIVER_TILE)),
            ..driver
        },
        KernelChoice {
            path: GridPath::Tiles(TilePlan::grouping(DRIVER_TILE)),
            output: Output::Unorm8,
            ..driver
        },
        KernelChoice {
            mode: MODE_POINTS,
            ..driver
        },
    ];
    for source in [SOURCE_EXPLICIT, SOURCE_GRADIENTS] {
        choices.push(KernelChoice {
            lod: Some(variant_lod(MIPMAP_LINEAR, source, 1)),
            ..driver
        });
    }
    choices
}
