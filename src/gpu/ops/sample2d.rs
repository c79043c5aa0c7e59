//! GPU ops for 2D sampling: the GLSL sampler (`shaders/sample2d.comp`) and the driver oracle
//! (`shaders/sample2d_driver.comp`, the same samples through a `VkSampler`).
//!
//! Both take their coordinates from a points list or from an output grid (see
//! [`crate::params::sample2d`]) and return one linear RGBA f32 result per sample. Outputs larger
//! than one storage-buffer binding are split into several dispatches.

use crate::gpu::DeviceInfo;
use ash::vk;

pub use super::chunks::Output;
use super::chunks::{results_per_dispatch, Chunk, Chunks};
use super::tiles::{self, GridAxis, TilePlan};
use super::{OpError, OpResult};
use crate::gpu::{Binding, Buffer, BufferDesc, Gpu, Image, ImageDesc, ImageDim};
use crate::params::lod::{LodParams, Mipmap, SOURCE_EXPLICIT, SOURCE_GRADIENTS};
use crate::params::sample2d::{Sample2dParams, MODE_GRID, MODE_POINTS};
use crate::params::sampler::{
    predefined_border_name, Filter, SamplerParams, Wrap, CONVENTION_CENTER, ORIGIN_UPPER_LEFT,
    POSITION_LIMIT,
};
use crate::texture::{srgb_decode_table, Format, Texture2D};

/// Invocations per workgroup of both shaders.
const LOCAL_SIZE: u32 = 64;
/// Samples per invocation (the shaders' `SPI`) of the GLSL sampler: lavapipe pays a fixed cost
/// per invocation, but unrolling more samples than this spills registers in the full sampler.
pub const SAMPLES_PER_INVOCATION: u32 = 2;
/// Samples per invocation of the driver oracle's small shader.
pub const DRIVER_SAMPLES_PER_INVOCATION: u32 = 4;
/// Grid tile lengths the GLSL sampler tries, largest first (x at least 2: pairs are stored
/// together).
const TILE_X_LENS: &[u32] = &[4, 2];
const TILE_Y_LENS: &[u32] = &[4, 2, 1];
/// The driver oracle's grid tile: the same store path as the GLSL sampler's tiles.
pub const DRIVER_TILE: [u32; 2] = [4, 2];

/// Where the samples are taken.
#[derive(Clone, Copy, Debug)]
pub enum Coords<'a> {
    /// One sample per normalised (u, v).
    Points(&'a [[f32; 2]]),
    /// A `width` x `height` grid: `uv = (origin + dx * (px + 0.5)) + dy * (py + 0.5)`.
    Grid {
        /// Output width.
        width: u32,
        /// Output height.
        height: u32,
        /// `[origin, dx, dy]` (see [`crate::params::sample2d::GridTransform::to_params`]).
        transform: [[f32; 2]; 3],
    },
}

impl Coords<'_> {
    /// Number of samples.
    pub fn count(&self) -> usize {
        match self {
            Coords::Points(p) => p.len(),
            Coords::Grid { width, height, .. } => *width as usize * *height as usize,
        }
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
    /// Gradients `(du/dx, dv/dx, du/dy, dv/dy)` per point.
    Grad(&'a [[f32; 4]]),
}

/// Sampling across levels: the description and its per-sample input.
#[derive(Clone, Copy, Debug)]
pub struct Lod<'a> {
    /// The LOD description (its `levels` must be the texture's).
    pub params: LodParams,
    /// The per-sample input.
    pub points: LodPoints<'a>,
}

/// A texture on the GPU: the image the GLSL sampler fetches from and, for the driver oracle,
/// one in the texture's own format (the same image except for sRGB, which the GLSL sampler
/// reads as unorm codes and decodes itself).
pub struct GpuTexture2D {
    /// Width, height.
    pub size: [u32; 2],
    /// Texel format.
    pub format: Format,
    /// Mip levels in the images (1: the base level only).
    pub levels: u32,
    image: Image,
    srgb_image: Option<Image>,
    srgb_table: Buffer,
}

impl GpuTexture2D {
    fn driver_image(&self) -> Option<&Image> {
        match self.format {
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

/// Uploads `tex` (with `driver`, also the sRGB image the driver oracle samples). Sizes are
/// checked against the device's 2D limit.
pub fn upload(gpu: &Gpu, tex: &Texture2D, driver: bool) -> OpResult<GpuTexture2D> {
    upload_chain(gpu, std::slice::from_ref(tex), driver)
}

/// Uploads a mip chain (`chain[0]` the base level, each next level of Vulkan's size: see
/// [`crate::reference::lod::chain`]) into one image of `chain.len()` levels, as [`upload`].
pub fn upload_chain(gpu: &Gpu, chain: &[Texture2D], driver: bool) -> OpResult<GpuTexture2D> {
    ensure_op!("sample2d", !chain.is_empty(), "a chain of no levels");
    let tex = &chain[0];
    ensure_op!(
        "sample2d",
        tex.format != Format::R8,
        "format r8 is for volumes only"
    );
    for (k, t) in chain.iter().enumerate() {
        let want = crate::params::mip::level_size([tex.width, tex.height, 1], k as u32);
        ensure_op!(
            "sample2d",
            [t.width, t.height] == [want[0], want[1]] && t.format == tex.format,
            "level {k} is {}x{} {}, not {}x{} {}",
            t.width,
            t.height,
            t.format,
            want[0],
            want[1],
            tex.format
        );
    }
    let levels = chain.len() as u32;
    let limit = gpu.info().max_image_dimension_2d;
    crate::texture::check_extent(
        &format!("texture {}x{}", tex.width, tex.height),
        &[tex.width, tex.height],
        limit,
    )
    .map_err(|e| OpError::too_large("sample2d", format!("{e} on {}", gpu.info().name)))?;
    let desc = |name: &str, format| ImageDesc {
        name: name.to_string(),
        dim: ImageDim::D2,
        extent: [tex.width, tex.height, 1],
        format,
        mip_levels: levels,
        usage: vk::ImageUsageFlags::SAMPLED,
    };
    let image = gpu.create_image(&desc("sample2d texture", fetch_format(tex.format)))?;
    for (k, t) in chain.iter().enumerate() {
        gpu.upload_image(&image, k as u32, &t.data)?;
    }
    let srgb_image = if driver && tex.format == Format::Rgba8Srgb {
        let img = gpu.create_image(&desc("sample2d srgb texture", vk_format(tex.format)))?;
        for (k, t) in chain.iter().enumerate() {
            gpu.upload_image(&img, k as u32, &t.data)?;
        }
        Some(img)
    } else {
        None
    };
    let srgb_table = gpu.upload_buffer(
        "sample2d srgb table",
        vk::BufferUsageFlags::STORAGE_BUFFER,
        &srgb_decode_table(),
    )?;
    Ok(GpuTexture2D {
        size: [tex.width, tex.height],
        format: tex.format,
        levels,
        image,
        srgb_image,
        srgb_table,
    })
}

/// Why the driver's `VkSampler` cannot run `params` on this device, if it cannot: an
/// [`OpError::DriverUnsupported`] naming the mode.
pub fn driver_unsupported(params: &SamplerParams, info: &DeviceInfo) -> Option<OpError> {
    driver_unsupported_dims(params, 2, info)
}

/// [`driver_unsupported`] for a sampler of `dims` axes (2D or 3D).
pub fn driver_unsupported_dims(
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

/// The `VkSamplerCreateInfo` equivalent to `params` and `lod` (mip filter, bias, LOD clamps,
/// anisotropy; `--mipmap none` clamps to level 0).
pub fn vk_sampler_info_lod(
    params: &SamplerParams,
    lod: &LodParams,
) -> OpResult<vk::SamplerCreateInfo<'static>> {
    let info = vk_sampler_info(params, 2)?;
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
    /// description, one sample at a time: the cost of the fetches alone.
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

/// One prepared sampling run: kernel, push constants and buffers, dispatchable many times
/// (the benchmark) and read back once.
pub struct Prepared<'t> {
    tex: &'t GpuTexture2D,
    /// A LOD run's table buffer (the texture's, then the LOD description), bound in its place.
    lod_table: Option<Buffer>,
    sampler: Option<crate::gpu::Sampler>,
    chunks: Chunks<Sample2dParams>,
    count: usize,
}

/// How the GLSL sampler covers an output grid.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GridPath {
    /// One sample at a time.
    PerSample,
    /// 2x2 pixels sharing a 3x3 footprint (rotated views).
    Blocks,
    /// Tiles sharing their taps per axis and one footprint ([`tiles`]; axis-aligned views).
    Tiles(TilePlan),
}

/// The path the GLSL sampler takes for `coords` on a `size` texture.
pub fn grid_path(params: &SamplerParams, size: [u32; 2], coords: &Coords) -> GridPath {
    let Coords::Grid {
        width,
        height,
        transform: [o, dx, dy],
    } = coords
    else {
        return GridPath::PerSample;
    };
    if dx[1] == 0.0 && dy[0] == 0.0 {
        let x = GridAxis {
            origin: o[0],
            step: dx[0],
            count: *width,
            texels: size[0],
        };
        let y = GridAxis {
            origin: o[1],
            step: dy[1],
            count: *height,
            texels: size[1],
        };
        if let Some(plan) = params
            .filter()
            .ok()
            .and_then(|f| tiles::plan(f, x, y, None, TILE_X_LENS, TILE_Y_LENS))
        {
            return GridPath::Tiles(plan);
        }
    }
    if grid_blocks_fit(params, size, width, height, &[*o, *dx, *dy]) {
        GridPath::Blocks
    } else {
        GridPath::PerSample
    }
}

/// Whether the GLSL sampler's grid blocks serve a `width` x `height` grid through `[o, dx, dy]`
/// on a `size` texture: 2x2 output pixels per invocation sharing a 3x3 texel footprint (a
/// third fewer texel reads per sample than separate 2x2s). They need 2-tap filters and every
/// pair of pixels in a block within one texel per axis, checked here in f64 with bounds on the
/// shader's f32 coordinate rounding.
fn grid_blocks_fit(
    params: &SamplerParams,
    size: [u32; 2],
    width: &u32,
    height: &u32,
    [o, dx, dy]: &[[f32; 2]; 3],
) -> bool {
    if !matches!(params.filter(), Ok(Filter::Linear | Filter::Hermite)) {
        return false;
    }
    // Pixel centres px + 0.5 exact in f32.
    if *width >= 1 << 22 || *height >= 1 << 22 {
        return false;
    }
    let (fx, fy) = (*width as f64 - 0.5, *height as f64 - 0.5);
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
pub fn lod_tile_path(
    params: &SamplerParams,
    lod: &LodParams,
    size: [u32; 2],
    coords: &Coords,
) -> GridPath {
    use crate::params::lod::{footprint, lambda_of, select, LOG2_ERROR};
    let Coords::Grid {
        width,
        height,
        transform: [o, dx, dy],
    } = coords
    else {
        return GridPath::PerSample;
    };
    let Ok(filter) = params.filter() else {
        return GridPath::PerSample;
    };
    if lod.anisotropy != 1 || dx[1] != 0.0 || dy[0] != 0.0 {
        return GridPath::PerSample;
    }
    let f = footprint([dx[0], dx[1], dy[0], dy[1]], size, lod);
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
        for &ty in TILE_Y_LENS {
            let mut foot = [0u32; 2];
            let ok = levels.iter().all(|&k| {
                let ls = crate::params::mip::level_size([size[0], size[1], 1], k);
                let x = GridAxis {
                    origin: o[0],
                    step: dx[0],
                    count: *width,
                    texels: ls[0],
                };
                let y = GridAxis {
                    origin: o[1],
                    step: dy[1],
                    count: *height,
                    texels: ls[1],
                };
                match tiles::plan(filter, x, y, None, &[tx], &[ty]) {
                    Some(p) => {
                        foot = [foot[0].max(p.foot[0]), foot[1].max(p.foot[1])];
                        true
                    }
                    None => false,
                }
            });
            if ok {
                return GridPath::Tiles(TilePlan {
                    tile: [tx, ty],
                    foot,
                });
            }
        }
    }
    GridPath::PerSample
}

/// Prepares sampling `tex` with `params` at `coords` on `backend`, storing `output`.
pub fn prepare<'t>(
    gpu: &Gpu,
    tex: &'t GpuTexture2D,
    params: &SamplerParams,
    coords: &Coords,
    backend: Backend,
    output: Output,
) -> OpResult<Prepared<'t>> {
    prepare_with(gpu, tex, params, coords, backend, output, true)
}

/// [`prepare`], with the GLSL sampler's shared-footprint paths ([`grid_path`]) allowed or not
/// (tests compare them with the per-sample path).
pub fn prepare_with<'t>(
    gpu: &Gpu,
    tex: &'t GpuTexture2D,
    params: &SamplerParams,
    coords: &Coords,
    backend: Backend,
    output: Output,
    allow_blocks: bool,
) -> OpResult<Prepared<'t>> {
    prepare_lod(
        gpu,
        tex,
        params,
        None,
        coords,
        backend,
        output,
        allow_blocks,
    )
}

/// [`prepare_with`] sampling across levels with `lod` (`None`: the base level, as before).
/// The GLSL sampler takes its per-sample path; the driver oracle keeps its grid tiles.
#[allow(clippy::too_many_arguments)]
pub fn prepare_lod<'t>(
    gpu: &Gpu,
    tex: &'t GpuTexture2D,
    params: &SamplerParams,
    lod: Option<&Lod>,
    coords: &Coords,
    backend: Backend,
    output: Output,
    allow_blocks: bool,
) -> OpResult<Prepared<'t>> {
    prepare_variant(
        gpu,
        tex,
        params,
        lod,
        coords,
        backend.into(),
        output,
        allow_blocks,
    )
}

/// A benchmark [`Probe`] in the samplers' harness, prepared as [`prepare_with`] prepares a
/// sampler.
pub fn prepare_probe<'t>(
    gpu: &Gpu,
    tex: &'t GpuTexture2D,
    params: &SamplerParams,
    coords: &Coords,
    probe: Probe,
    output: Output,
    allow_blocks: bool,
) -> OpResult<Prepared<'t>> {
    prepare_variant(
        gpu,
        tex,
        params,
        None,
        coords,
        probe.into(),
        output,
        allow_blocks,
    )
}

#[allow(clippy::too_many_arguments)]
fn prepare_variant<'t>(
    gpu: &Gpu,
    tex: &'t GpuTexture2D,
    params: &SamplerParams,
    lod: Option<&Lod>,
    coords: &Coords,
    backend: Variant,
    output: Output,
    allow_blocks: bool,
) -> OpResult<Prepared<'t>> {
    let per_chunk = results_per_dispatch(gpu, output);
    params
        .validate(2)
        .map_err(|e| OpError::params("sample2d", format!("{e:#}")))?;
    // Per point in the points buffer: (u, v), then (lod, 0) or the two gradient pairs.
    let lod_params = match lod {
        None => <LodParams as bytemuck::Zeroable>::zeroed(),
        Some(l) => {
            l.params
                .validate()
                .map_err(|e| OpError::params("sample2d", format!("{e:#}")))?;
            ensure_op!(
                "sample2d",
                l.params.levels == tex.levels,
                "LOD description for {} levels, the texture has {}",
                l.params.levels,
                tex.levels
            );
            let (source, n) = match (l.points, coords) {
                (LodPoints::View, Coords::Grid { .. }) => (SOURCE_GRADIENTS, None),
                (LodPoints::Lod(v), Coords::Points(_)) => (SOURCE_EXPLICIT, Some(v.len())),
                (LodPoints::Grad(v), Coords::Points(_)) => (SOURCE_GRADIENTS, Some(v.len())),
                _ => {
                    return Err(OpError::invalid(
                        "sample2d",
                        "LOD input: a view takes its gradients from the grid, points a LOD or \
                         gradients each",
                    ))
                }
            };
            ensure_op!(
                "sample2d",
                l.params.source == source,
                "LOD source code does not match the input"
            );
            if let (Some(n), Coords::Points(p)) = (n, coords) {
                ensure_op!(
                    "sample2d",
                    n == p.len(),
                    "{n} LOD inputs for {} points",
                    p.len()
                );
            }
            l.params
        }
    };
    let lod_on = lod.is_some();
    let path = match backend {
        Variant::Glsl | Variant::GlslGeneric if lod_on && allow_blocks => {
            lod_tile_path(params, &lod_params, tex.size, coords)
        }
        _ if lod_on && backend != Variant::Driver => GridPath::PerSample,
        Variant::Glsl | Variant::GlslGeneric | Variant::StoreFloor if allow_blocks => {
            grid_path(params, tex.size, coords)
        }
        Variant::Driver if allow_blocks && matches!(coords, Coords::Grid { .. }) => {
            GridPath::Tiles(TilePlan::grouping(DRIVER_TILE))
        }
        _ => GridPath::PerSample,
    };
    // Row pitch of the results and rows per invocation.
    let layout = |path: GridPath| match (path, coords) {
        (GridPath::Tiles(t), Coords::Grid { width, .. }) => {
            (width.next_multiple_of(t.tile[0]), t.tile[1])
        }
        (GridPath::Blocks, Coords::Grid { width, .. }) => (*width, 2),
        (_, Coords::Grid { width, .. }) => (*width, 1),
        (_, Coords::Points(_)) => (0, 1),
    };
    // Shared paths need their rows whole within one dispatch; else per sample.
    let (pitch, tile_rows) = layout(path);
    let path = if pitch as usize * tile_rows as usize > per_chunk {
        GridPath::PerSample
    } else {
        path
    };
    let (pitch, tile_rows) = layout(path);
    let count = coords.count();
    ensure_op!("sample2d", count > 0, "nothing to sample: no points");
    ensure_op!(
        "sample2d",
        count <= u32::MAX as usize / 2,
        "{count} samples are more than one run takes"
    );
    let mut defines: Vec<(&str, String)> = vec![(
        "MODE",
        match coords {
            Coords::Points(_) => MODE_POINTS,
            Coords::Grid { .. } => MODE_GRID,
        }
        .to_string(),
    )];
    ensure_op!(
        "sample2d",
        backend != Variant::StoreFloor || matches!(path, GridPath::Tiles(_)),
        "the store-floor probe needs grid tiles"
    );
    let spi = match backend {
        Variant::Driver | Variant::PlainProbe => DRIVER_SAMPLES_PER_INVOCATION,
        _ => SAMPLES_PER_INVOCATION,
    };
    defines.push(("SPI", spi.to_string()));
    match path {
        GridPath::Blocks => defines.push(("GRID_BLOCKS", "1".to_string())),
        GridPath::Tiles(plan) => defines.extend(plan.defines()),
        GridPath::PerSample => {}
    }
    if output == Output::Unorm8 {
        defines.push(("OUT_UNORM8", "1".to_string()));
    }

    let sampler_defines = params.defines(2);
    let lod_defines = lod_params.defines();
    let (kernel, sampler) = match backend {
        Variant::Glsl | Variant::GlslGeneric | Variant::StoreFloor => {
            if backend == Variant::StoreFloor {
                defines.push(("STORE_FLOOR", "1".to_string()));
            }
            for (k, v) in &sampler_defines {
                if backend != Variant::GlslGeneric || k == "FILTER" {
                    defines.push((k.as_str(), v.clone()));
                }
            }
            if lod_on {
                for (k, v) in &lod_defines {
                    defines.push((k.as_str(), v.clone()));
                }
            }
            defines.push(("FORMAT", (tex.format as u32).to_string()));
            (gpu.kernel("sample2d", &defines)?, None)
        }
        Variant::PlainProbe => {
            ensure_op!(
                "sample2d",
                tex.format == Format::Rgba8,
                "the plain probe reads RGBA8 textures only"
            );
            defines.push(("PLAIN_PROBE", "1".to_string()));
            defines.push(("FORMAT", (tex.format as u32).to_string()));
            (gpu.kernel("sample2d", &defines)?, None)
        }
        Variant::Driver => {
            if let Some(e) = driver_unsupported(params, gpu.info()) {
                return Err(e);
            }
            ensure_op!(
                "sample2d",
                tex.driver_image().is_some(),
                "texture was uploaded without its driver image"
            );
            let info = if lod_on {
                if lod_params.anisotropy > 1 && gpu.info().max_sampler_anisotropy == 0.0 {
                    return Err(OpError::DriverUnsupported {
                        device: gpu.info().name.clone(),
                        mode: "anisotropic filtering (samplerAnisotropy)".into(),
                    });
                }
                for (k, v) in &lod_defines {
                    if k == "LOD" || k == "LOD_SOURCE" {
                        defines.push((k.as_str(), v.clone()));
                    }
                }
                vk_sampler_info_lod(params, &lod_params)?
            } else {
                vk_sampler_info(params, 2)?
            };
            let smp = gpu.create_sampler(&info, &format!("sample2d {}", params.label(2)))?;
            (gpu.kernel("sample2d_driver", &defines)?, Some(smp))
        }
    };
    let per_group = (LOCAL_SIZE * spi) as usize;
    let max_groups = gpu.info().max_compute_work_group_count;
    let mut chunks = Vec::new();
    match coords {
        Coords::Points(pts) => {
            let mut start = 0usize;
            while start < count {
                let n = per_chunk.min(count - start);
                let p = Sample2dParams {
                    sampler: *params,
                    size: tex.size,
                    format: tex.format as u32,
                    count: n as u32,
                    mode: MODE_POINTS,
                    ..bytemuck::Zeroable::zeroed()
                };
                let range = start..start + n;
                let points = match lod.map(|l| l.points) {
                    Some(LodPoints::Lod(v)) => {
                        let inter: Vec<[f32; 2]> = pts[range.clone()]
                            .iter()
                            .zip(&v[range])
                            .flat_map(|(p, &l)| [*p, [l, 0.0]])
                            .collect();
                        gpu.upload_buffer(
                            "sample2d points",
                            vk::BufferUsageFlags::STORAGE_BUFFER,
                            &inter,
                        )?
                    }
                    Some(LodPoints::Grad(v)) => {
                        let inter: Vec<[f32; 2]> = pts[range.clone()]
                            .iter()
                            .zip(&v[range])
                            .flat_map(|(p, g)| [*p, [g[0], g[1]], [g[2], g[3]]])
                            .collect();
                        gpu.upload_buffer(
                            "sample2d points",
                            vk::BufferUsageFlags::STORAGE_BUFFER,
                            &inter,
                        )?
                    }
                    _ => gpu.upload_buffer(
                        "sample2d points",
                        vk::BufferUsageFlags::STORAGE_BUFFER,
                        &pts[range],
                    )?,
                };
                let total = n.div_ceil(per_group).max(1) as u32;
                let gx = total.min(max_groups[0].max(1));
                chunks.push(Chunk {
                    params: p,
                    points: Some(points),
                    results: gpu.create_buffer(&BufferDesc::storage(
                        "sample2d results",
                        n as u64 * output.bytes(),
                    ))?,
                    groups: [gx, total.div_ceil(gx), 1],
                    count: n,
                    rows: None,
                });
                start += n;
            }
        }
        Coords::Grid {
            width,
            height,
            transform,
        } => {
            // Whole rows per dispatch: one workgroup row per output row, or per row of
            // blocks or tiles (so dispatches hold whole ones).
            let per_group = match path {
                GridPath::Tiles(t) => LOCAL_SIZE as usize * t.tile[0] as usize,
                GridPath::Blocks => LOCAL_SIZE as usize * 2,
                GridPath::PerSample => per_group,
            };
            let rows_per_chunk = (per_chunk / pitch as usize)
                .max(1)
                .min(max_groups[1].max(1) as usize * tile_rows as usize)
                as u32;
            let rows_per_chunk = (rows_per_chunk / tile_rows * tile_rows).max(tile_rows);
            let gx = (pitch as usize).div_ceil(per_group) as u32;
            ensure_op!(
                "sample2d",
                gx <= max_groups[0],
                "grid width {width} needs {gx} workgroups across, the device allows {}",
                max_groups[0]
            );
            let mut row = 0u32;
            while row < *height {
                let rows = rows_per_chunk.min(*height - row);
                let n = rows as u64 * *width as u64;
                let stored = rows as u64 * pitch as u64;
                let p = Sample2dParams {
                    sampler: *params,
                    size: tex.size,
                    format: tex.format as u32,
                    count: n as u32,
                    mode: MODE_GRID,
                    grid_width: *width,
                    grid_base: row,
                    grid_rows: rows,
                    grid_origin: transform[0],
                    grid_dx: transform[1],
                    grid_dy: transform[2],
                    grid_pitch: pitch,
                    ..bytemuck::Zeroable::zeroed()
                };
                chunks.push(Chunk {
                    params: p,
                    points: None,
                    results: gpu.create_buffer(&BufferDesc::storage(
                        "sample2d results",
                        stored * output.bytes(),
                    ))?,
                    groups: [gx, rows.div_ceil(tile_rows), 1],
                    count: n as usize,
                    rows: Some((*width as usize, pitch as usize)),
                });
                row += rows;
            }
        }
    }
    let dummy_points = if matches!(coords, Coords::Grid { .. }) {
        Some(gpu.upload_buffer(
            "sample2d no points",
            vk::BufferUsageFlags::STORAGE_BUFFER,
            &[[0f32; 2]],
        )?)
    } else {
        None
    };
    let lod_table = if lod_on && backend != Variant::Driver {
        let mut table = srgb_decode_table();
        table.extend(crate::params::lod::rcp_table());
        table.extend(bytemuck::cast_slice::<LodParams, f32>(
            std::slice::from_ref(&lod_params),
        ));
        Some(gpu.upload_buffer(
            "sample2d lod tables",
            vk::BufferUsageFlags::STORAGE_BUFFER,
            &table,
        )?)
    } else {
        None
    };
    Ok(Prepared {
        tex,
        lod_table,
        sampler,
        chunks: Chunks {
            kernel,
            list: chunks,
            dummy_points,
            output,
        },
        count,
    })
}

impl Prepared<'_> {
    /// Dispatches every chunk once; returns the summed GPU time in nanoseconds (wall time
    /// where the device has no timestamps).
    pub fn run(&self, gpu: &Gpu) -> OpResult<f64> {
        let tex = self.tex;
        self.chunks.run(gpu, |points, results| match &self.sampler {
            None => vec![
                Binding::SampledImage(0, &tex.image),
                Binding::Buffer(1, self.lod_table.as_ref().unwrap_or(&tex.srgb_table)),
                Binding::Buffer(2, points),
                Binding::Buffer(3, results),
            ],
            Some(smp) => vec![
                // prepare() checked that the driver image exists.
                Binding::SampledImage(0, tex.driver_image().unwrap_or(&tex.image)),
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

/// Samples `tex` with `params` at `coords` on `backend` once: results and GPU milliseconds.
pub fn sample(
    gpu: &Gpu,
    tex: &GpuTexture2D,
    params: &SamplerParams,
    coords: &Coords,
    backend: Backend,
) -> OpResult<(Vec<[f32; 4]>, f64)> {
    let prepared = prepare(gpu, tex, params, coords, backend, Output::F32)?;
    let ns = prepared.run(gpu)?;
    Ok((prepared.read(gpu)?, ns * 1e-6))
}

/// Samples `tex` (a chain of `lod.params.levels` levels) across levels once: results and GPU
/// milliseconds.
pub fn sample_lod(
    gpu: &Gpu,
    tex: &GpuTexture2D,
    params: &SamplerParams,
    lod: &Lod,
    coords: &Coords,
    backend: Backend,
) -> OpResult<(Vec<[f32; 4]>, f64)> {
    let prepared = prepare_lod(
        gpu,
        tex,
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
