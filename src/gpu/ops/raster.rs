//! GPU op for the rasterizer: `shaders/raster.comp` (visibility: per (triangle record, 64x64
//! tile) pair over its bounding box, or per 16x16 sub-tile of a large one ([`work_pairs`]),
//! `atomicMin` of depth | record into a 64-bit buffer) then
//! `shaders/raster_resolve.comp` (per pixel: barycentrics, attributes, mapping, sampling).
//! The records come from [`crate::params::raster::setup`], the same ones the CPU reference reads.
//! A texture uploaded with its mip chain ([`upload_texture_lod`]) is sampled across levels at
//! the gradients the resolve pass computes analytically per pixel. The packed colour frame
//! ([`Outputs::Rgba8`]) is binned where it can be ([`Route`], [`bin_tiles`]): one pass over
//! 8x8 tiles makes the same keys in registers and resolves them.

use super::{OpError, OpResult};
use ash::vk;

use super::noise::GpuNoiseTables;
use crate::gpu::{Binding, Buffer, BufferDesc, Gpu, Image, ImageDesc, ImageDim};
use crate::params::lod::{LodParams, SOURCE_GRADIENTS};
use crate::params::noise::BaseNoise;
use crate::params::raster::{Mapping, RasterParams, RasterTri, SolidNoise};
use crate::reference::noise::{kind_base, NoiseTables};
use crate::texture::{srgb_decode_table, Format, Texture2D, Volume};

/// Invocations per workgroup of the visibility pass.
const RASTER_LOCAL: u32 = 64;
/// Side of the visibility pass's tiles in pixels (`TILE` in `raster.comp`).
const RASTER_TILE: u32 = 64;

/// A texture as the resolve pass reads it (sRGB codes fetched as unorm and decoded in the
/// shader through the table, as `sample2d.comp` does).
pub struct RasterTexture {
    pub(super) size: [u32; 2],
    pub(super) format: Format,
    pub(super) image: Image,
    pub(super) srgb_table: Buffer,
    solid: Option<GpuSolidNoise>,
    /// The image is a volume ([`upload_solid_volume`]).
    volume: bool,
    /// Sampling across the image's levels ([`upload_texture_lod`]).
    lod: Option<LodParams>,
    /// A bump or normal map ([`attach_bump`]).
    bump: Option<GpuBump>,
    /// The records' vertex colours ([`attach_vertex_colors`]) and their count.
    vertex_colors: Option<(Buffer, usize)>,
}

/// A bump or normal map on the GPU: the map, the records' tangents and the block's contents
/// (its origin filled in from the frame's sampler by [`prepare_with`]).
struct GpuBump {
    image: Image,
    tangents: Buffer,
    /// Tangents uploaded (three a record).
    count: usize,
    block: crate::params::bump::BumpBlock,
}

/// Bindings of a bump map in `raster_resolve.comp` (`shaders/common/bump.glsl`).
const BUMP_MAP_BINDING: u32 = 13;
const BUMP_TANGENTS_BINDING: u32 = 14;
const BUMP_BLOCK_BINDING: u32 = 15;

/// Adds `bump` (its map and its records' tangents) to `tex`: the resolve pass then runs its
/// `BUMP` variant, which perturbs the shading normal. The records rendered with `tex` must be
/// those `bump.tangents` were made for ([`prepare_with`] checks the count).
pub fn attach_bump(
    gpu: &Gpu,
    tex: &mut RasterTexture,
    bump: &crate::params::bump::Bump,
) -> OpResult<()> {
    ensure_op!(
        "raster",
        !tex.volume && tex.solid.is_none(),
        "render: {} is for image textures (not a solid mapping)",
        bump.kind.flag()
    );
    let m = &bump.map;
    super::check_image_extent(
        gpu,
        "raster",
        &format!("{} map {}x{}", bump.kind.flag(), m.width, m.height),
        &[m.width, m.height],
        2,
    )?;
    let image = gpu.create_image(&ImageDesc {
        name: "raster bump map".into(),
        dim: ImageDim::D2,
        extent: [m.width, m.height, 1],
        format: super::sample2d::fetch_format(Format::Rgba8),
        mip_levels: 1,
        usage: vk::ImageUsageFlags::SAMPLED,
    })?;
    gpu.upload_image(&image, 0, &m.data)?;
    let dummy = [[0.0f32; 4]];
    let tangents = gpu.upload_buffer(
        "raster tangents",
        vk::BufferUsageFlags::STORAGE_BUFFER,
        if bump.tangents.is_empty() {
            &dummy[..]
        } else {
            &bump.tangents
        },
    )?;
    tex.bump = Some(GpuBump {
        image,
        tangents,
        count: bump.tangents.len(),
        block: bump.block(false),
    });
    Ok(())
}

/// Binding of the records' vertex colours in `raster_resolve.comp`
/// (`shaders/common/raster_shade.glsl`).
const VERTEX_COLORS_BINDING: u32 = 16;

/// Adds the records' vertex colours (glTF `COLOR_0`, three a record) to `tex`: the resolve pass
/// then runs its `VERTEX_COLOR` variant, which multiplies the sample by the interpolated
/// colour. The records rendered with `tex` must be those `colors` were made for
/// ([`prepare_with`] checks the count).
pub fn attach_vertex_colors(
    gpu: &Gpu,
    tex: &mut RasterTexture,
    colors: &crate::params::vertex_color::VertexColors,
) -> OpResult<()> {
    ensure_op!(
        "raster",
        !tex.volume && tex.solid.is_none(),
        "render: vertex colours are for image textures (not a solid mapping)"
    );
    let dummy = [[1.0f32; 4]];
    let buf = gpu.upload_buffer(
        "raster vertex colours",
        vk::BufferUsageFlags::STORAGE_BUFFER,
        if colors.colors.is_empty() {
            &dummy[..]
        } else {
            &colors.colors
        },
    )?;
    tex.vertex_colors = Some((buf, colors.colors.len()));
    Ok(())
}

impl RasterTexture {
    /// The LOD description of a texture uploaded with its chain.
    pub fn lod(&self) -> Option<&LodParams> {
        self.lod.as_ref()
    }
}

/// A solid noise on the GPU: its tables and the uniform block of its parameters.
struct GpuSolidNoise {
    base: BaseNoise,
    kind: u32,
    tables: GpuNoiseTables,
    block: Buffer,
}

/// Bindings of the solid noise in `raster_resolve.comp` (its `NOISE_*_BINDING`s and block).
const SOLID_HASH_BINDING: u32 = 9;
const SOLID_TABLE_BINDING: u32 = 10;
const SOLID_BLOCK_BINDING: u32 = 11;
/// Binding of the gradients output of a LOD resolve.
const GRADS_BINDING: u32 = 12;
/// The records image (`tri_texels`, common/raster.glsl).
const RECORD_TEXELS_BINDING: u32 = 17;
/// The packed frame's span list (`spans`, raster_resolve.comp).
const SPANS_BINDING: u32 = 18;
/// The binned frame's tiles and bins (`Tiles`, `Bins` in `raster_resolve.comp`).
const BIN_TILES_BINDING: u32 = 19;
const BIN_ENTRIES_BINDING: u32 = 20;

/// The frame's mapping, light and interpolation (`RasterParams`' codes), compiled into the
/// resolve pass as `MAPPING` (uv and solid only: [`resolve_defines`]), `LIGHT` and
/// `INTERPOLATION`, so the code of the modes not drawn is not compiled in at all.
#[derive(Clone, Copy)]
struct Shading {
    mapping: u32,
    light: u32,
    interpolation: u32,
}

impl Shading {
    /// The uv mapping, no light, perspective.
    const PLAIN: Shading = Shading {
        mapping: Mapping::Uv as u32,
        light: 0,
        interpolation: 0,
    };
    /// The solid mapping (volumes and noise), no light, perspective.
    const SOLID: Shading = Shading {
        mapping: Mapping::Solid as u32,
        ..Shading::PLAIN
    };

    fn of(params: &RasterParams) -> Self {
        Shading {
            mapping: params.mapping,
            light: params.light,
            interpolation: params.interpolation,
        }
    }
}

#[allow(clippy::too_many_arguments)]
/// The defines of `raster_resolve.comp`: the sampler's, the format, colour only or every
/// output, a volume's or a solid noise's (kind, base) solid mapping, a LOD's, and the shading
/// modes.
fn resolve_defines(
    shading: Shading,
    sampler: &crate::params::sampler::SamplerParams,
    format: Format,
    volume: bool,
    outputs: Outputs,
    lod: Option<&LodParams>,
    solid: Option<(u32, BaseNoise)>,
    bump: bool,
    vertex_color: bool,
) -> Vec<(String, String)> {
    let mut defines = sampler.defines(if volume { 3 } else { 2 });
    // Only the uv and solid mappings: a constant position mapping lets the compiler reassociate
    // its arithmetic with the uv scale's product (different bits from the branch's, where the
    // merge keeps them apart), so those stay run-time.
    if shading.mapping == Mapping::Uv as u32 || shading.mapping == Mapping::Solid as u32 {
        defines.push(("MAPPING".into(), format!("{}u", shading.mapping)));
    }
    defines.push(("LIGHT".into(), format!("{}u", shading.light)));
    defines.push((
        "INTERPOLATION".into(),
        format!("{}u", shading.interpolation),
    ));
    defines.push(("FORMAT".into(), (format as u32).to_string()));
    if outputs != Outputs::All {
        defines.push(("COLOR_ONLY".into(), "1".into()));
    }
    if outputs == Outputs::Rgba8 {
        // Its keys are not read back: the resolve clears them for the next frame.
        defines.push(("COLOR_RGBA8".into(), "1".into()));
        defines.push(("CLEAR_KEYS".into(), "1".into()));
        defines.push(("SPAN".into(), format!("{SPAN}u")));
    }
    if volume {
        defines.push(("SOLID_VOLUME".into(), "1".into()));
    }
    if let Some(lod) = lod {
        defines.extend(lod.defines());
    }
    if let Some((kind, base)) = solid {
        defines.push(("SOLID_NOISE".into(), "1".into()));
        defines.push(("KIND".into(), kind.to_string()));
        defines.push(("BASE".into(), (base as u32).to_string()));
    }
    if bump {
        defines.push(("BUMP".into(), "1".into()));
    }
    if vertex_color {
        defines.push(("VERTEX_COLOR".into(), "1".into()));
    }
    defines
}

/// The variants of `raster_resolve.comp` the ops can request, made by [`resolve_defines`]:
/// every output set with a 2D texture (each format), a volume, each solid noise kind on each
/// base, and a LOD from explicit levels and from gradients; `raster.comp` in each
/// `RASTER_PASS` ([`raster_passes`]; [`super::variants`] pairs each with the 64-bit variants
/// that run it). (`raster_wire.comp` takes no defines.)
pub(super) fn variants() -> Vec<(&'static str, Vec<(String, String)>)> {
    let mut out = vec![("raster_wire", Vec::new())];
    for pass in [0u32, 1, 2] {
        out.push(("raster", vec![("RASTER_PASS".into(), pass.to_string())]));
    }
    for outputs in [Outputs::All, Outputs::Color, Outputs::Rgba8] {
        out.extend(resolve_variants(outputs));
    }
    // The packed frame's binned route too.
    let binned: Vec<_> = resolve_variants(Outputs::Rgba8)
        .into_iter()
        .map(|(s, d)| (s, binned_defines(d)))
        .collect();
    out.extend(binned);
    out
}

/// The packed frame's resolve defines ([`resolve_defines`] with [`Outputs::Rgba8`]) for the
/// binned route ([`bin_tiles`]): `BINNED` in place of the two-pass route's key clearing and
/// spans.
fn binned_defines(mut defines: Vec<(String, String)>) -> Vec<(String, String)> {
    defines.retain(|(k, _)| k != "CLEAR_KEYS" && k != "SPAN");
    defines.push(("BINNED".into(), "1".into()));
    defines
}

/// [`variants`]' `raster_resolve.comp` ones for one output set.
fn resolve_variants(outputs: Outputs) -> Vec<(&'static str, Vec<(String, String)>)> {
    use crate::params::lod::{MIPMAP_LINEAR, SOURCE_EXPLICIT};
    use crate::params::noise::NoiseKind;
    let sampler = crate::params::sampler::SamplerParams::default();
    let lod = |source: u32| {
        let mut l = <LodParams as bytemuck::Zeroable>::zeroed();
        l.mipmap = MIPMAP_LINEAR;
        l.levels = 4;
        l.source = source;
        l
    };
    let lods = [lod(SOURCE_EXPLICIT), lod(SOURCE_GRADIENTS)];
    let (plain, solid_map) = (Shading::PLAIN, Shading::SOLID);
    let mut out = Vec::new();
    let resolve = |shading, format, volume, lod, solid, bump, vc| {
        let d = resolve_defines(
            shading, &sampler, format, volume, outputs, lod, solid, bump, vc,
        );
        ("raster_resolve", d)
    };
    for format in [
        Format::Rgba8,
        Format::Rgba8Srgb,
        Format::R32f,
        Format::Rgba32f,
    ] {
        out.push(resolve(plain, format, false, None, None, false, false));
    }
    out.push(resolve(
        solid_map,
        Format::R8,
        true,
        None,
        None,
        false,
        false,
    ));
    for l in &lods {
        out.push(resolve(
            plain,
            Format::Rgba8,
            false,
            Some(l),
            None,
            false,
            false,
        ));
    }
    for kind in NoiseKind::ALL {
        for base in [BaseNoise::Improved, BaseNoise::Gradient, BaseNoise::Simplex] {
            let p = crate::params::noise::NoiseParams {
                kind: kind as u32,
                base: base as u32,
                ..Default::default()
            };
            // The base the kind really sums (Perlin is always improved noise, ...).
            if kind_base(&p).ok() == Some(base) {
                let noise = Some((kind as u32, base));
                out.push(resolve(
                    solid_map,
                    Format::R32f,
                    false,
                    None,
                    noise,
                    false,
                    false,
                ));
            }
        }
    }
    // Bump and normal maps (image textures at the base level).
    for format in [Format::Rgba8, Format::Rgba8Srgb] {
        out.push(resolve(plain, format, false, None, None, true, false));
    }
    // Vertex colours (glTF COLOR_0 on sRGB base-colour textures).
    out.push(resolve(
        plain,
        Format::Rgba8Srgb,
        false,
        None,
        None,
        false,
        true,
    ));
    // The position mappings (run-time), lit and affine.
    for mapping in [Mapping::Sphere, Mapping::Cylinder, Mapping::Planar] {
        let shading = Shading {
            mapping: mapping as u32,
            light: 1,
            interpolation: 1,
        };
        out.push(resolve(
            shading,
            Format::Rgba8,
            false,
            None,
            None,
            false,
            false,
        ));
    }
    out
}

/// Uploads a solid noise texture ([`crate::params::raster::Mapping::Solid`]) with the tables
/// of `tables`' seed (the image texture bound beside it is a white texel).
pub fn upload_solid_noise(
    gpu: &Gpu,
    solid: &SolidNoise,
    tables: &NoiseTables,
) -> OpResult<RasterTexture> {
    solid
        .noise
        .validate()
        .map_err(|e| OpError::params("raster", format!("solid noise: {e:#}")))?;
    let base = kind_base(&solid.noise)
        .map_err(|e| OpError::params("raster", format!("solid noise: {e:#}")))?;
    ensure_op!(
        "raster",
        base != BaseNoise::Simplex,
        "solid noise: the simplex base is not continuous, so no bound holds it at interpolated \
         positions; use the perlin or gradient base"
    );
    let white = Texture2D::new(1, 1, Format::Rgba8, vec![255; 4])
        .map_err(|e| OpError::invalid("raster", format!("{e:#}")))?;
    let mut tex = upload_texture(gpu, &white)?;
    tex.solid = Some(GpuSolidNoise {
        base,
        kind: solid.noise.kind,
        tables: GpuNoiseTables::upload(gpu, tables)?,
        block: gpu.upload_buffer(
            "raster solid noise",
            vk::BufferUsageFlags::UNIFORM_BUFFER,
            std::slice::from_ref(solid),
        )?,
    });
    Ok(tex)
}

/// Uploads `tex` for the resolve pass (checked against the device's 2D limit).
pub fn upload_texture(gpu: &Gpu, tex: &Texture2D) -> OpResult<RasterTexture> {
    ensure_op!(
        "raster",
        tex.format != Format::R8,
        "format r8 is for volumes only"
    );
    upload_image(
        gpu,
        [tex.width, tex.height, 1],
        tex.format,
        &[&tex.data],
        false,
    )
}

/// Uploads the mip chain `chain` (level 0 first, each of Vulkan's size for its level) for the
/// resolve pass to sample across levels with `lod` (LOD from gradients, `levels` the chain's):
/// its table buffer holds the sRGB table, the reciprocals and `lod`, as `sample2d.comp`'s LOD
/// runs read them (`shaders/common/lod.glsl`).
pub fn upload_texture_lod(
    gpu: &Gpu,
    chain: &[Texture2D],
    lod: &LodParams,
) -> OpResult<RasterTexture> {
    lod.validate()
        .map_err(|e| OpError::params("raster", format!("LOD: {e:#}")))?;
    ensure_op!(
        "raster",
        lod.source == SOURCE_GRADIENTS && lod.levels as usize == chain.len() && !chain.is_empty(),
        "LOD from gradients over the chain's {} levels (got source {}, {} levels)",
        chain.len(),
        lod.source,
        lod.levels
    );
    let base = &chain[0];
    ensure_op!(
        "raster",
        base.format != Format::R8,
        "format r8 is for volumes only"
    );
    for (k, t) in chain.iter().enumerate() {
        let want = crate::params::mip::level_size([base.width, base.height, 1], k as u32);
        ensure_op!(
            "raster",
            [t.width, t.height, 1] == want && t.format == base.format,
            "mip level {k} is {}x{} {}, not {}x{} {}",
            t.width,
            t.height,
            t.format,
            want[0],
            want[1],
            base.format
        );
    }
    let data: Vec<&[u8]> = chain.iter().map(|t| &t.data[..]).collect();
    let mut tex = upload_image(gpu, [base.width, base.height, 1], base.format, &data, false)?;
    let mut table = srgb_decode_table();
    table.extend(crate::params::lod::rcp_table());
    table.extend(bytemuck::cast_slice::<LodParams, f32>(
        std::slice::from_ref(lod),
    ));
    tex.srgb_table = gpu.upload_buffer(
        "raster lod tables",
        vk::BufferUsageFlags::STORAGE_BUFFER,
        &table,
    )?;
    tex.lod = Some(*lod);
    Ok(tex)
}

/// Uploads a volume texture for the solid mapping ([`Mapping::Solid`]: the object-space
/// position times the uv scale is its (u, v, w)), checked against the device's 3D limit.
pub fn upload_solid_volume(gpu: &Gpu, vol: &Volume) -> OpResult<RasterTexture> {
    upload_image(gpu, vol.size, vol.format, &[&vol.data], true)
}

/// The image (2D, or 3D for a `volume`; one level per entry of `levels`) in the format the
/// GLSL sampler fetches, and the sRGB decode table, checked against the device's limit for the
/// dimension.
fn upload_image(
    gpu: &Gpu,
    size: [u32; 3],
    format: Format,
    levels: &[&[u8]],
    volume: bool,
) -> OpResult<RasterTexture> {
    let (what, extent, dim) = if volume {
        (
            format!("volume {}x{}x{}", size[0], size[1], size[2]),
            &size[..],
            ImageDim::D3,
        )
    } else {
        (
            format!("texture {}x{}", size[0], size[1]),
            &size[..2],
            ImageDim::D2,
        )
    };
    super::check_image_extent(gpu, "raster", &what, extent, extent.len())?;
    let image = gpu.create_image(&ImageDesc {
        name: if volume {
            "raster volume"
        } else {
            "raster texture"
        }
        .into(),
        dim,
        extent: size,
        format: super::sample2d::fetch_format(format),
        mip_levels: levels.len() as u32,
        usage: vk::ImageUsageFlags::SAMPLED,
    })?;
    for (k, data) in levels.iter().enumerate() {
        gpu.upload_image(&image, k as u32, data)?;
    }
    let srgb_table = gpu.upload_buffer(
        "raster srgb table",
        vk::BufferUsageFlags::STORAGE_BUFFER,
        &srgb_decode_table(),
    )?;
    Ok(RasterTexture {
        size: [size[0], size[1]],
        format,
        image,
        srgb_table,
        solid: None,
        volume,
        lod: None,
        bump: None,
        vertex_colors: None,
    })
}

/// What the GPU rendered, row 0 first.
pub struct RasterOutput {
    /// `k + 1`, 0 where nothing is covered.
    pub ids: Vec<u32>,
    /// Depth, 1 where nothing is covered.
    pub depth: Vec<f32>,
    /// `(u, v)`, NaN where nothing is covered.
    pub uv: Vec<[f32; 2]>,
    /// Unit normal (w unused), NaN where nothing is covered.
    pub normal: Vec<[f32; 4]>,
    /// Linear RGBA.
    pub color: Vec<[f32; 4]>,
    /// The sampled coordinate's gradients `(du/dx, dv/dx, du/dy, dv/dy)` per pixel (NaN where
    /// nothing is covered); empty unless the texture is sampled across levels.
    pub grad: Vec<[f32; 4]>,
    /// The raw visibility keys (depth bits << 32 | record).
    pub vis: Vec<u64>,
    /// GPU time of the visibility pass, ms.
    pub raster_ms: f64,
    /// GPU time of the resolve pass, ms.
    pub resolve_ms: f64,
}

/// What the resolve pass writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outputs {
    /// Ids, depth, uv, normals and colours (every [`RasterOutput`] field).
    All,
    /// Colours alone (`COLOR_ONLY`; the normal read only for the light): what a renderer draws,
    /// the benchmark's match for the driver's lean pipeline. [`Prepared::read`] leaves ids,
    /// depth, uv and normals empty.
    Color,
    /// Colours alone as [`Outputs::Color`], each pixel one word of 8-bit codes
    /// ([`crate::texture::rgba8_word`]: what [`crate::texture::write_png`] writes without the
    /// sRGB encoding), uncovered pixels filled with the background's word before the resolve.
    /// Read with [`Prepared::read_rgba8`]; [`Prepared::read`] leaves the colours empty too, and
    /// the visibility keys, which its resolve clears for the next run.
    /// No wireframe (its pass writes float colours).
    Rgba8,
}

/// Side of the sub-tiles a large box is split into (`SUB` in `raster.comp`): one invocation
/// walks at most this squared, so the lanes of a large triangle share its pixels.
const RASTER_SUB: u32 = 16;
/// A record's box within a tile larger than this many pixels is split into sub-tiles.
const SPLIT_PIXELS: u32 = 512;
/// Bit of a work entry's record word marking a sub-tile (records stay below 2^25: 168 bytes
/// each within one storage buffer of at most 4 GiB).
const SUB_FLAG: u32 = 1 << 31;

/// Whether no pixel centre of the rectangle `[x0, x1] x [y0, y1]` is covered by `t`: some edge
/// function (bias included, the top-left rule) is at most 0 at its four corner centres, and so
/// everywhere in it (it is affine). Exact in i64, as the shader's test; only a rectangle with no
/// covered centre is skipped, so the keys are the same.
fn misses(t: &RasterTri, [x0, y0, x1, y1]: [u32; 4]) -> bool {
    use crate::params::raster::{edge, top_left, ONE};
    let v = t.v.map(|c| [c[0] as i64, c[1] as i64]);
    let centre = |x: u32, y: u32| [x as i64 * ONE + ONE / 2, y as i64 * ONE + ONE / 2];
    let corners = [
        centre(x0, y0),
        centre(x1, y0),
        centre(x0, y1),
        centre(x1, y1),
    ];
    [(1, 2), (2, 0), (0, 1)].iter().any(|&(a, b)| {
        let bias = top_left(v[a], v[b]) as i64;
        corners.iter().all(|&p| edge(v[a], v[b], p) + bias <= 0)
    })
}

/// Calls `f` with each entry of the visibility pass's work list: (record, tile y << 16 | tile
/// x), the tile's corner in `RASTER_SUB` units. Each tile of `RASTER_TILE` pixels a record's
/// bounding box touches is one entry, or, where the box within it exceeds `SPLIT_PIXELS`, its
/// sub-tiles of `RASTER_SUB` that the triangle may cover (the record word flagged `SUB_FLAG`),
/// consecutive so that neighbouring lanes walk alike. With `split` false no box is split (the
/// list of whole tiles; see [`splits`]).
fn for_each_work_with(tris: &[RasterTri], split: bool, f: impl FnMut(u32, u32)) {
    walk_work(tris.iter().enumerate(), split, f)
}

/// [`for_each_work_with`] over the records `tris` yields with their indices.
fn walk_work<'a>(
    tris: impl Iterator<Item = (usize, &'a RasterTri)>,
    split: bool,
    mut f: impl FnMut(u32, u32),
) {
    let per = RASTER_TILE / RASTER_SUB;
    for (r, t) in tris {
        let [bx0, by0, bx1, by1] = t.bbox.map(|c| c.max(0) as u32);
        if bx1 < bx0 || by1 < by0 {
            continue;
        }
        for ty in by0 / RASTER_TILE..=by1 / RASTER_TILE {
            for tx in bx0 / RASTER_TILE..=bx1 / RASTER_TILE {
                let x0 = bx0.max(tx * RASTER_TILE);
                let y0 = by0.max(ty * RASTER_TILE);
                let x1 = bx1.min(tx * RASTER_TILE + RASTER_TILE - 1);
                let y1 = by1.min(ty * RASTER_TILE + RASTER_TILE - 1);
                if !split || (x1 - x0 + 1) * (y1 - y0 + 1) <= SPLIT_PIXELS {
                    f(r as u32, ((ty * per) << 16) | (tx * per));
                    continue;
                }
                for sy in y0 / RASTER_SUB..=y1 / RASTER_SUB {
                    for sx in x0 / RASTER_SUB..=x1 / RASTER_SUB {
                        let rect = [
                            x0.max(sx * RASTER_SUB),
                            y0.max(sy * RASTER_SUB),
                            x1.min(sx * RASTER_SUB + RASTER_SUB - 1),
                            y1.min(sy * RASTER_SUB + RASTER_SUB - 1),
                        ];
                        if !misses(t, rect) {
                            f(r as u32 | SUB_FLAG, (sy << 16) | sx);
                        }
                    }
                }
            }
        }
    }
}

/// The number of entries in the visibility pass's work list ([`for_each_work_with`], split
/// where [`splits`] says so: the tiles of `RASTER_TILE` pixels each record's bounding box
/// touches, large boxes split into the sub-tiles the triangle may cover). Counted without
/// building the list (it can be far larger than the records: 100k full-screen triangles at
/// 4096x4096 make 409.6M).
pub fn work_pairs(tris: &[RasterTri]) -> u64 {
    work_pairs_with(tris, splits(tris))
}

/// [`work_pairs`] with the split decided.
fn work_pairs_with(tris: &[RasterTri], split: bool) -> u64 {
    let mut n = 0u64;
    for_each_work_with(tris, split, |_, _| n += 1);
    n
}

/// Most entries the split may add to the list of whole tiles (32 MiB of 8-byte entries): many
/// large triangles (a mesh of full-screen quads) would otherwise grow it up to 16 times, past
/// the memory budget or one storage buffer, where the whole-tile list fits.
const MAX_SPLIT_EXTRA: u64 = 1 << 22;

/// Whether the list splits large boxes into sub-tiles: where that adds at most
/// [`MAX_SPLIT_EXTRA`] entries. Either list gives the same keys (the same covered pixels).
fn splits(tris: &[RasterTri]) -> bool {
    // Only a box over SPLIT_PIXELS can have a tile over it: the other records' entries are the
    // same in both lists, so only the large ones are walked (a mesh of small triangles, none).
    let large = || {
        tris.iter().enumerate().filter(|(_, t)| {
            let [x0, y0, x1, y1] = t.bbox.map(|c| c.max(0) as u64);
            x1 >= x0 && y1 >= y0 && (x1 - x0 + 1) * (y1 - y0 + 1) > SPLIT_PIXELS as u64
        })
    };
    let (mut whole, mut split) = (0u64, 0u64);
    walk_work(large(), false, |_, _| whole += 1);
    walk_work(large(), true, |_, _| split += 1);
    split <= whole + MAX_SPLIT_EXTRA
}

/// The `RASTER_PASS` values of `raster.comp` a device runs, in order: 0 (one 64-bit atomic
/// pass) with 64-bit buffer atomics, else 1 (depth) then 2 (record).
pub fn raster_passes(v: crate::gpu::Int64Variant) -> &'static [u32] {
    if v.atomics {
        &[0]
    } else {
        &[1, 2]
    }
}

/// One dispatch of a frame ([`Prepared::passes`]).
struct Pass<'a> {
    kernel: std::sync::Arc<crate::gpu::Kernel>,
    bindings: Vec<Binding<'a>>,
    groups: [u32; 3],
    /// Timed with the resolve (else with the visibility pass).
    resolve: bool,
}

/// The buffers of one frame, reusable across runs (the benchmark).
pub struct Prepared {
    params: RasterParams,
    /// The records as a storage buffer, for the wireframe's pass alone.
    tris: Option<Buffer>,
    /// The records as RGBA32UI texels, 12 a record in two planes ([`record_texels`],
    /// common/raster.glsl `tri_texel`).
    tri_texels: Image,
    vis: Buffer,
    outs: [Buffer; 5],
    grads: Option<Buffer>,
    raster_groups: Option<[u32; 3]>,
    wire_groups: Option<[u32; 3]>,
    work: Buffer,
    /// The packed frame's spans ([`resolve_spans`]) and their grid; `None` for the other
    /// outputs, or where no record's box is on screen.
    spans: Option<(Buffer, [u32; 3])>,
    /// The packed frame's bins where it takes the binned route ([`Route`]).
    binned: Option<BinnedFrame>,
    /// Whether the frame took the binned route (with nothing on screen, no bins).
    route_binned: bool,
    defines: Vec<(String, String)>,
    outputs: Outputs,
    bump_block: Option<Buffer>,
}

/// How the packed frame ([`Outputs::Rgba8`]) finds each pixel's record.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Route {
    /// Binned ([`bin_tiles`]: visibility and resolve in one pass over 8x8 tiles, the keys in
    /// registers) where the device has shaderInt64 and the bins fit their bounds, else
    /// [`Route::TwoPass`]. The other outputs always take the two-pass route (their keys, ids and
    /// depths are read back from the buffers).
    Auto,
    /// The visibility pass's atomics into the key buffer, then the resolve over the spans.
    TwoPass,
}

/// [`prepare_with`] every output.
pub fn prepare(
    gpu: &Gpu,
    tris: &[RasterTri],
    params: &RasterParams,
    tex: &RasterTexture,
) -> OpResult<Prepared> {
    prepare_with(gpu, tris, params, tex, Outputs::All)
}

/// Refuses, naming `op`, records that one storage-buffer binding cannot hold, or more than
/// `max_records` of them (shared with the driver oracle).
pub(super) fn check_records(
    info: &crate::gpu::DeviceInfo,
    op: &'static str,
    tris: &[RasterTri],
    max_records: u64,
) -> OpResult<()> {
    let tri_bytes = std::mem::size_of_val(tris) as u64;
    ensure_op!(
        op,
        tri_bytes <= info.max_storage_buffer_range as u64 && (tris.len() as u64) < max_records,
        "render: {} triangle records ({} MiB) exceed one storage buffer on {} ({} MiB)",
        tris.len(),
        tri_bytes >> 20,
        info.name,
        info.max_storage_buffer_range >> 20
    );
    Ok(())
}

/// The most records the compute frame holds on `info`'s device: as many as its image of
/// texels ([`record_texels`]) holds, below the work entries' flag bit; with a wireframe, also
/// one storage buffer of them (its pass reads them there).
pub fn max_records(info: &crate::gpu::DeviceInfo, wire: bool) -> u64 {
    let texels = RECORD_ROW as u64 * info.max_image_dimension_2d as u64;
    let mut n = (texels / RECORD_TEXELS as u64).min(SUB_FLAG as u64 - 1);
    if wire {
        n = n.min(info.max_storage_buffer_range as u64 / std::mem::size_of::<RasterTri>() as u64);
    }
    n
}

/// The frame's checks before anything is sized: pixels, the records, a colour buffer within
/// one binding. Returns the pixel count.
fn check_frame(gpu: &Gpu, tris: &[RasterTri], params: &RasterParams) -> OpResult<u64> {
    let info = gpu.info();
    let limit = info.max_storage_buffer_range as u64;
    let pixels = params.width as u64 * params.height as u64;
    ensure_op!("raster", pixels > 0, "render: the frame has no pixels");
    if params.wire != 0 {
        check_records(info, "raster", tris, SUB_FLAG as u64)?;
    }
    let most = max_records(info, params.wire != 0);
    ensure_op!(
        "raster",
        tris.len() as u64 <= most,
        "render: {} triangle records exceed the {most} that {}'s records image holds \
         ({RECORD_TEXELS} texels a record, {RECORD_ROW} x {} of them)",
        tris.len(),
        info.name,
        info.max_image_dimension_2d
    );
    ensure_op!(
        "raster",
        pixels * 16 <= limit,
        "render: a {}x{} frame needs {} MiB per colour buffer, over {}'s storage-buffer range \
         ({} MiB)",
        params.width,
        params.height,
        (pixels * 16) >> 20,
        info.name,
        limit >> 20
    );
    Ok(pixels)
}

/// The visibility pass's work list ([`for_each_work_with`]), counted in u64 and checked
/// against one binding and the memory budget before it is built.
fn work_list(gpu: &Gpu, tris: &[RasterTri]) -> OpResult<Vec<[u32; 2]>> {
    let info = gpu.info();
    let limit = info.max_storage_buffer_range as u64;
    // Decided once for the count and the list (a pass over every record).
    let split = splits(tris);
    let pairs = work_pairs_with(tris, split);
    ensure_op!(
        "raster",
        pairs.saturating_mul(8) <= limit && pairs < u32::MAX as u64,
        "render: {pairs} (triangle, tile) pairs ({} MiB) exceed one storage buffer on {} ({} MiB)",
        pairs.saturating_mul(8) >> 20,
        info.name,
        limit >> 20
    );
    crate::budget::Estimate {
        host: pairs * 8,
        device: pairs * 8,
    }
    .check(
        &format!(
            "render: the work list of {} records ({pairs} (record, tile) pairs)",
            tris.len()
        ),
        Some(info.memory_side()),
    )
    .map_err(|e| OpError::TooLarge {
        op: "raster",
        message: e.to_string(),
    })?;
    let mut work: Vec<[u32; 2]> = Vec::with_capacity(pairs as usize);
    for_each_work_with(tris, split, |r, tile| work.push([r, tile]));
    Ok(work)
}

/// Workgroups of `RASTER_LOCAL` for `n` invocations in rows within the device's counts (`None`
/// for none).
fn groups(gpu: &Gpu, n: usize) -> OpResult<Option<[u32; 3]>> {
    if n == 0 {
        return Ok(None);
    }
    let max = gpu.info().max_compute_work_group_count;
    let total = (n as u64).div_ceil(RASTER_LOCAL as u64);
    let gx = total.min(max[0] as u64) as u32;
    let gy = total.div_ceil(gx as u64);
    ensure_op!(
        "raster",
        gy <= max[1] as u64,
        "render: {n} invocations need {gy} workgroup rows, the device allows {}",
        max[1]
    );
    Ok(Some([gx, gy as u32, 1]))
}

/// Refuses a texture's extras that do not fit the records or the mapping: vertex colours and
/// tangents three a record, a solid mapping with a volume or noise texture and only with one.
fn check_texture(tex: &RasterTexture, tris: &[RasterTri], params: &RasterParams) -> OpResult<()> {
    if let Some((_, count)) = &tex.vertex_colors {
        ensure_op!(
            "raster",
            *count == 3 * tris.len(),
            "render: {count} vertex colours for {} records (three a record)",
            tris.len()
        );
    }
    ensure_op!(
        "raster",
        (tex.volume || tex.solid.is_some()) == (params.mapping == Mapping::Solid as u32),
        "render: the solid mapping needs a volume or noise texture, and they need it"
    );
    if let Some(b) = &tex.bump {
        ensure_op!(
            "raster",
            b.count == 3 * tris.len(),
            "render: {} tangents for {} records (three a record)",
            b.count,
            tris.len()
        );
    }
    Ok(())
}

/// The bump block with the frame's origin (the map flipped with a lower-left origin).
fn bump_block(gpu: &Gpu, tex: &RasterTexture, params: &RasterParams) -> OpResult<Option<Buffer>> {
    let Some(b) = &tex.bump else {
        return Ok(None);
    };
    let flip = params.sampler.origin == crate::params::sampler::ORIGIN_LOWER_LEFT;
    let block = crate::params::bump::BumpBlock {
        flip: flip as u32,
        ..b.block
    };
    Ok(Some(gpu.upload_buffer(
        "raster bump block",
        vk::BufferUsageFlags::STORAGE_BUFFER,
        std::slice::from_ref(&block),
    )?))
}

/// The frame's device buffers: `keys` visibility keys (one where the binned frame keeps them in
/// registers), the five outputs (those not written one element each, the binding's least
/// size) and a LOD frame's gradients.
fn frame_buffers(
    gpu: &Gpu,
    pixels: u64,
    keys: u64,
    outputs: Outputs,
    lod: bool,
) -> OpResult<(Buffer, [Buffer; 5], Option<Buffer>)> {
    let vis = gpu.create_buffer(&BufferDesc::storage("raster visibility", keys * 8))?;
    let n = if outputs == Outputs::All { pixels } else { 1 };
    let out = |name: &str, bytes: u64| gpu.create_buffer(&BufferDesc::storage(name, n * bytes));
    let outs = [
        out("raster ids", 4)?,
        out("raster depth", 4)?,
        out("raster uv", 8)?,
        out("raster normals", 16)?,
        gpu.create_buffer(&BufferDesc::storage(
            "raster colours",
            pixels * if outputs == Outputs::Rgba8 { 4 } else { 16 },
        ))?,
    ];
    let mut grads = None;
    if lod && outputs == Outputs::All {
        grads = Some(gpu.create_buffer(&BufferDesc::storage("raster gradients", pixels * 16))?);
    }
    Ok((vis, outs, grads))
}

/// Pixels of one resolve span (`SPAN` in `raster_resolve.comp`), one SIMD vector of lavapipe's
/// (8 lanes): a vector wholly outside every record's box runs nothing. A workgroup of 64
/// resolves `64 / SPAN` spans.
const SPAN: u32 = 8;
/// The grid's padding in the span list (`SPAN_NONE` in the shader).
const SPAN_NONE: u32 = u32::MAX;

/// The `width` x `height` frame's spans of [`SPAN`] pixels (`y << 16 | x / SPAN`) that some
/// record's box touches, in row order: the packed frame's resolve runs only these, since
/// lavapipe runs every instruction of a vector of lanes even where none is covered, and the
/// other pixels keep the background word the fill wrote. The boxes hold every covered pixel,
/// so the frame is the one the whole grid resolves.
pub fn resolve_spans(tris: &[RasterTri], width: u32, height: u32) -> Vec<u32> {
    let per_row = width.div_ceil(SPAN) as usize;
    let mut touched = vec![false; per_row * height as usize];
    for t in tris {
        let [x0, y0, x1, y1] = t.bbox;
        let (x0, y0) = (x0.max(0) as u32, y0.max(0) as u32);
        let (x1, y1) = (x1.min(width as i32 - 1), y1.min(height as i32 - 1));
        if x1 < x0 as i32 || y1 < y0 as i32 {
            continue;
        }
        let (s0, s1) = ((x0 / SPAN) as usize, (x1 as u32 / SPAN) as usize);
        for y in y0 as usize..=y1 as usize {
            touched[y * per_row + s0..=y * per_row + s1].fill(true);
        }
    }
    (0..touched.len())
        .filter(|&i| touched[i])
        .map(|i| (((i / per_row) as u32) << 16) | (i % per_row) as u32)
        .collect()
}

/// The span list padded with [`SPAN_NONE`] to the grid that runs it, `RASTER_LOCAL / SPAN`
/// spans a workgroup.
fn span_buffer(gpu: &Gpu, spans: &[u32]) -> OpResult<Option<(Buffer, [u32; 3])>> {
    let Some(grid) = groups(gpu, spans.len() * SPAN as usize)? else {
        return Ok(None);
    };
    let mut list = spans.to_vec();
    list.resize(
        (grid[0] * grid[1] * (RASTER_LOCAL / SPAN)) as usize,
        SPAN_NONE,
    );
    let buf = gpu.upload_buffer("raster spans", vk::BufferUsageFlags::STORAGE_BUFFER, &list)?;
    Ok(Some((buf, grid)))
}

/// Side of the binned frame's tiles in pixels (`BIN_TILE` in `raster_resolve.comp`): one
/// SIMD vector of lavapipe's (8 lanes) a tile, each lane a column of 8 pixels.
pub const BIN_TILE: u32 = 8;
/// Most records one tile's bin holds: its vector loops once a record, and lavapipe ends a loop
/// after 65535 iterations. A frame with a fuller tile takes the two-pass route.
pub const MAX_BIN: u32 = 1 << 15;
/// Most (tile, record) entries of the binned frame (128 MiB of them); a frame with more (many
/// large triangles) takes the two-pass route, whose work list splits large boxes.
pub const MAX_BIN_ENTRIES: u64 = 1 << 25;
/// Most entries a tile's bin holds on average for the frame to take the binned route. Each
/// entry costs its tile's vector three record fetches and eight rows of edge tests, which the
/// two-pass route spends only on the pixels of the record's box: on lavapipe (machine C,
/// docs/performance.md) the binned frame ran 1.3-1.8x faster at 8.7 entries a tile (the
/// 131k sphere culled), the same at 26.6 (unculled), about 1.1x slower at 35 (the 1M sphere
/// culled) and 1.5x slower at 113 (unculled).
pub const MAX_MEAN_BIN: u64 = 32;
/// A padding tile of the binned frame's grid (`BIN_NONE` in the shader).
const BIN_NONE: u32 = u32::MAX;

/// The binned frame's bins ([`bin_tiles`]).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Bins {
    /// Each tile that some record may cover, in row order: (tile y << 16 | tile x, its first
    /// entry in `entries`); a tile's entries end where the next tile's begin, or at the end.
    pub tiles: Vec<[u32; 2]>,
    /// The records of each tile in turn, each tile's in record order.
    pub entries: Vec<u32>,
}

/// The `width` x `height` frame's tiles of [`BIN_TILE`] pixels and the records each may be
/// covered by: every tile a record's box touches, except (where the box touches more than two
/// tiles) those in which no pixel centre is covered ([`misses`], exact). `None` where a tile
/// holds more than [`MAX_BIN`] records, the bins more than [`MAX_BIN_ENTRIES`] entries or more
/// than `max_mean` a tile on average (the route's [`MAX_MEAN_BIN`]), found by the count before
/// any entry is written: the frame then takes the two-pass route. Every covered pixel's records
/// are in its tile's bin, so the keys are the visibility pass's.
pub fn bin_tiles(tris: &[RasterTri], width: u32, height: u32, max_mean: u64) -> Option<Bins> {
    let (tw, th) = (width.div_ceil(BIN_TILE), height.div_ceil(BIN_TILE));
    // The tiles of record t that may hold a covered centre, by tile index.
    let walk = |t: &RasterTri, f: &mut dyn FnMut(usize)| {
        let [x0, y0, x1, y1] = t.bbox;
        let (x0, y0) = (x0.max(0) as u32, y0.max(0) as u32);
        let (x1, y1) = (x1.min(width as i32 - 1), y1.min(height as i32 - 1));
        if x1 < x0 as i32 || y1 < y0 as i32 {
            return;
        }
        let (x1, y1) = (x1 as u32, y1 as u32);
        let (tx0, ty0, tx1, ty1) = (x0 / BIN_TILE, y0 / BIN_TILE, x1 / BIN_TILE, y1 / BIN_TILE);
        let test = (tx1 - tx0 + 1) * (ty1 - ty0 + 1) > 2;
        for ty in ty0..=ty1 {
            for tx in tx0..=tx1 {
                let rect = [
                    x0.max(tx * BIN_TILE),
                    y0.max(ty * BIN_TILE),
                    x1.min(tx * BIN_TILE + BIN_TILE - 1),
                    y1.min(ty * BIN_TILE + BIN_TILE - 1),
                ];
                if !test || !misses(t, rect) {
                    f((ty * tw + tx) as usize);
                }
            }
        }
    };
    let mut counts = vec![0u32; tw as usize * th as usize];
    let mut total = 0u64;
    for t in tris {
        walk(t, &mut |i| {
            counts[i] = counts[i].saturating_add(1);
            total += 1;
        });
        if total > MAX_BIN_ENTRIES {
            return None;
        }
    }
    let tiles_used = counts.iter().filter(|&&c| c > 0).count() as u64;
    if counts.iter().any(|&c| c > MAX_BIN) || total > max_mean.saturating_mul(tiles_used) {
        return None;
    }
    // Each tile's first entry (counts become the fill cursors).
    let mut tiles = Vec::new();
    let mut next = 0u32;
    for (i, c) in counts.iter_mut().enumerate() {
        let first = next;
        next += *c;
        if *c > 0 {
            let (tx, ty) = (i as u32 % tw, i as u32 / tw);
            tiles.push([(ty << 16) | tx, first]);
        }
        *c = first;
    }
    let mut entries = vec![0u32; total as usize];
    for (r, t) in tris.iter().enumerate() {
        walk(t, &mut |i| {
            entries[counts[i] as usize] = r as u32;
            counts[i] += 1;
        });
    }
    Some(Bins { tiles, entries })
}

/// The binned frame's device lists and grid, `64 / BIN_TILE` tiles a workgroup.
struct BinnedFrame {
    tiles: Buffer,
    entries: Buffer,
    groups: [u32; 3],
}

/// Uploads `bins` with its grid: the tile list padded with empty [`BIN_NONE`] tiles to whole
/// workgroups, then one more whose first entry is the end. `None` where no tile has a record.
fn binned_frame(gpu: &Gpu, bins: &Bins) -> OpResult<Option<BinnedFrame>> {
    let per_group = RASTER_LOCAL / BIN_TILE;
    let Some(groups) = groups(gpu, bins.tiles.len() * BIN_TILE as usize)? else {
        return Ok(None);
    };
    let end = bins.entries.len() as u32;
    let mut tiles = bins.tiles.clone();
    tiles.resize(
        (groups[0] * groups[1] * per_group) as usize + 1,
        [BIN_NONE, end],
    );
    let usage = vk::BufferUsageFlags::STORAGE_BUFFER;
    Ok(Some(BinnedFrame {
        tiles: gpu.upload_buffer("raster bin tiles", usage, &tiles)?,
        entries: gpu.upload_buffer("raster bin entries", usage, &bins.entries)?,
        groups,
    }))
}

/// Texels of 16 bytes a record takes in [`record_texels`]: its 42 words and 6 of padding, 4 in
/// the first plane (one 64-byte line) and 8 in the second.
pub const RECORD_TEXELS: u32 = 12;

/// The record's words (as [`RasterTri`]'s, by index) in the order of its texels: what the
/// resolve reads (vertices, `q`, uv, the id) in texels 0-3, the first plane; the box in
/// texel 4; the depth plane and the edges in 5; the normals and positions in 6-10 (`None`:
/// padding). `tri_texel` and its accessors in `shaders/common/raster.glsl` read this order.
pub const TEXEL_WORDS: [Option<u8>; 48] = {
    let order: [u8; 42] = [
        0, 1, 2, 3, 4, 5, 14, 15, 16, 17, 18, 19, 20, 21, 22, 13, 6, 7, 8, 9, 10, 11, 12, 41, 23,
        24, 25, 26, 27, 28, 29, 30, 31, 32, 33, 34, 35, 36, 37, 38, 39, 40,
    ];
    let mut out = [None; 48];
    let mut i = 0;
    while i < 42 {
        out[i] = Some(order[i]);
        i += 1;
    }
    out
};
/// The records image's width in texels (`tri_texel`'s shift).
const RECORD_ROW: u32 = 16384;

/// The records as an RGBA32UI storage image, [`RECORD_TEXELS`] texels a record in rows of
/// [`RECORD_ROW`]: lavapipe fetches a texel's 16 bytes per lane at once, where a storage
/// buffer's per-invocation load loops over the lanes for every word (and `texelFetch` of an
/// integer sampled image gathers from its level tables lane by lane). Two planes: every
/// record's texels 0-3 (what the resolve reads, 64 bytes a record, neighbours' lines
/// adjacent), then every record's texels 4-11 (texel `4 n + 8 r + j - 4` of record `r` of
/// `n`): the resolve 3-8 % faster (the lowest of 200 frames, four alternating pairs).
fn record_texels(gpu: &Gpu, tris: &[RasterTri]) -> OpResult<Image> {
    let texels = tris.len() as u64 * RECORD_TEXELS as u64;
    let width = texels.min(RECORD_ROW as u64) as u32;
    let height = texels.div_ceil(RECORD_ROW as u64) as u32;
    let desc = ImageDesc {
        name: "raster record texels".into(),
        dim: ImageDim::D2,
        extent: [width, height, 1],
        format: vk::Format::R32G32B32A32_UINT,
        mip_levels: 1,
        usage: vk::ImageUsageFlags::STORAGE,
    };
    // Written straight into the staging buffer (a 1M-triangle mesh's records are 170 MB): each
    // record's 48 words (padding zero), its first 16 in the first plane and the rest in the
    // second, then zeros to the end of the last row.
    let fill = |bytes: &mut [u8]| {
        let (first, rest) = bytes.split_at_mut(tris.len() * FIRST_BYTES);
        let (second, rest) = rest.split_at_mut(tris.len() * (RECORD_BYTES - FIRST_BYTES));
        let pairs = first
            .chunks_exact_mut(FIRST_BYTES)
            .zip(second.chunks_exact_mut(RECORD_BYTES - FIRST_BYTES));
        for ((a, b), t) in pairs.zip(tris) {
            let src: &[u32; 42] = bytemuck::cast_ref(t);
            let words = TEXEL_WORDS.map(|w| w.map_or(0, |w| src[w as usize]));
            let bytes = bytemuck::bytes_of(&words);
            a.copy_from_slice(&bytes[..FIRST_BYTES]);
            b.copy_from_slice(&bytes[FIRST_BYTES..]);
        }
        rest.fill(0);
        Ok(())
    };
    Ok(gpu.create_image_filled(&desc, fill)?)
}

/// Bytes of one record in [`record_texels`].
const RECORD_BYTES: usize = RECORD_TEXELS as usize * 16;
/// Bytes of a record's texels in the first plane (0-3: what the resolve reads).
const FIRST_BYTES: usize = 4 * 16;

/// Sizes every request and allocates the frame's buffers; refuses, with the numbers, a mesh or
/// a frame that one storage-buffer binding cannot hold. The packed frame takes [`Route::Auto`].
pub fn prepare_with(
    gpu: &Gpu,
    tris: &[RasterTri],
    params: &RasterParams,
    tex: &RasterTexture,
    outputs: Outputs,
) -> OpResult<Prepared> {
    prepare_routed(gpu, tris, params, tex, outputs, Route::Auto)
}

/// The bins of a packed frame that takes the binned route (`route`, the device's 64-bit
/// integers, the bins' bounds and [`MAX_MEAN_BIN`], the memory budget), else `None`.
fn route_bins(
    gpu: &Gpu,
    tris: &[RasterTri],
    p: &RasterParams,
    outputs: Outputs,
    route: Route,
) -> Option<Bins> {
    if outputs != Outputs::Rgba8 || route != Route::Auto || !gpu.info().int64_variant().int64 {
        return None;
    }
    let bins = bin_tiles(tris, p.width, p.height, MAX_MEAN_BIN)?;
    let bytes = (bins.entries.len() as u64 + 2 * bins.tiles.len() as u64) * 4;
    let fits = crate::budget::Estimate {
        host: bytes,
        device: bytes,
    }
    .check(
        "render: the binned frame's bins",
        Some(gpu.info().memory_side()),
    )
    .is_ok();
    fits.then_some(bins)
}

/// [`prepare_with`] with the packed frame's route chosen (the other outputs ignore it).
pub fn prepare_routed(
    gpu: &Gpu,
    tris: &[RasterTri],
    params: &RasterParams,
    tex: &RasterTexture,
    outputs: Outputs,
    route: Route,
) -> OpResult<Prepared> {
    let pixels = check_frame(gpu, tris, params)?;
    if outputs == Outputs::Rgba8 && params.wire != 0 {
        return Err(OpError::params(
            "raster",
            "the packed RGBA8 output takes no wireframe (its pass writes float colours); \
             render the float colours (Outputs::Color)",
        ));
    }
    let mut p = *params;
    p.tri_count = tris.len() as u32;
    p.tex_w = tex.size[0];
    p.tex_h = tex.size[1];
    p.format = tex.format as u32;
    let bins = route_bins(gpu, tris, &p, outputs, route);
    // The binned frame has no visibility pass: no work list.
    let work = match bins {
        Some(_) => Vec::new(),
        None => work_list(gpu, tris)?,
    };
    p.work_count = work.len() as u32;
    let raster_groups = groups(gpu, work.len())?;
    let wire_groups = groups(gpu, tris.len())?;
    check_texture(tex, tris, params)?;
    let work_buf = gpu.upload_buffer(
        "raster work list",
        vk::BufferUsageFlags::STORAGE_BUFFER,
        if work.is_empty() {
            &[[0u32; 2]][..]
        } else {
            &work
        },
    )?;
    drop(work);
    let dummy = [RasterTri::zeroed_record()];
    let tris_buf = match params.wire {
        0 => None,
        _ => Some(gpu.upload_buffer(
            "raster triangles",
            vk::BufferUsageFlags::STORAGE_BUFFER,
            if tris.is_empty() { &dummy[..] } else { tris },
        )?),
    };
    let tri_texels = record_texels(gpu, if tris.is_empty() { &dummy[..] } else { tris })?;
    let keys = if bins.is_some() { 1 } else { pixels };
    let (vis, outs, grads) = frame_buffers(gpu, pixels, keys, outputs, tex.lod.is_some())?;
    let spans = match (outputs, &bins) {
        (Outputs::Rgba8, None) => span_buffer(gpu, &resolve_spans(tris, p.width, p.height))?,
        _ => None,
    };
    let binned = match &bins {
        Some(b) => binned_frame(gpu, b)?,
        None => None,
    };
    let route_binned = bins.is_some();
    drop(bins);
    let mut defines = resolve_defines(
        Shading::of(params),
        &params.sampler,
        tex.format,
        tex.volume,
        outputs,
        tex.lod.as_ref(),
        tex.solid.as_ref().map(|s| (s.kind, s.base)),
        tex.bump.is_some(),
        tex.vertex_colors.is_some(),
    );
    if route_binned {
        defines = binned_defines(defines);
    }
    let prepared = Prepared {
        params: p,
        tris: tris_buf,
        tri_texels,
        vis,
        outs,
        grads,
        raster_groups,
        wire_groups,
        work: work_buf,
        spans,
        binned,
        route_binned,
        bump_block: bump_block(gpu, tex, params)?,
        defines,
        outputs,
    };
    let fills = prepared.prepare_fills();
    if !fills.is_empty() {
        gpu.fill_buffers(&fills)?;
    }
    Ok(prepared)
}

impl RasterTri {
    fn zeroed_record() -> Self {
        bytemuck::Zeroable::zeroed()
    }
}

impl Prepared {
    /// Rasterizes and resolves once ([`Prepared::frame_fills`]: the keys cleared first, or by
    /// the previous run's resolve), each pass its own submission: GPU ms of the visibility and the
    /// resolve passes (a clear counted with the first).
    pub fn run(&self, gpu: &Gpu, tex: &RasterTexture) -> OpResult<(f64, f64)> {
        let ms =
            |s: crate::gpu::SubmitStats| s.gpu_ns.map_or(s.wall.as_secs_f64() * 1e3, |n| n * 1e-6);
        let passes = self.passes(gpu, tex)?;
        let fills = self.frame_fills();
        let mut raster_ms = if fills.is_empty() {
            0.0
        } else {
            ms(gpu.fill_buffers(&fills)?)
        };
        let mut resolve_ms = 0.0;
        for p in &passes {
            let t = ms(gpu.dispatch(&p.kernel, &p.bindings, self.push(), p.groups)?);
            if p.resolve {
                resolve_ms += t;
            } else {
                raster_ms += t;
            }
        }
        Ok((raster_ms, resolve_ms))
    }

    /// [`run`](Self::run) in one submission (the passes apart by barriers, one fence wait):
    /// the frame's GPU ms, what a renderer pays.
    pub fn run_frame(&self, gpu: &Gpu, tex: &RasterTexture) -> OpResult<f64> {
        let passes = self.passes(gpu, tex)?;
        let steps: Vec<_> = passes
            .iter()
            .map(|p| crate::gpu::DispatchStep {
                kernel: &p.kernel,
                bindings: &p.bindings,
                push: self.push(),
                groups: p.groups,
            })
            .collect();
        let s = gpu.dispatch_steps("raster frame", &self.frame_fills(), &steps)?;
        Ok(s.gpu_ns.map_or(s.wall.as_secs_f64() * 1e3, |n| n * 1e-6))
    }

    fn push(&self) -> &[u8] {
        bytemuck::bytes_of(&self.params)
    }

    /// The fills of every run: the frames whose keys are read back (every output, colours as
    /// floats) start from every key u64::MAX (EMPTY) each time. The packed frame has none: its
    /// resolve writes EMPTY back to each key it reads (`CLEAR_KEYS`: the visibility pass
    /// writes only within the records' boxes, which its spans cover).
    fn frame_fills(&self) -> Vec<(&Buffer, u32)> {
        match self.outputs {
            Outputs::Rgba8 => Vec::new(),
            _ => vec![(&self.vis, u32::MAX)],
        }
    }

    /// The packed frame's state, written once when it is prepared: every key EMPTY, every
    /// colour the background's word, which no pass writes at an uncovered pixel (the records,
    /// and so the covered pixels, are the same every run). The other frames fill at each run
    /// ([`frame_fills`](Self::frame_fills)).
    /// The binned frame keeps its keys in registers: only the colours.
    fn prepare_fills(&self) -> Vec<(&Buffer, u32)> {
        let background = (
            &self.outs[4],
            crate::texture::rgba8_word(self.params.background),
        );
        match (self.outputs, self.route_binned) {
            (Outputs::Rgba8, true) => vec![background],
            (Outputs::Rgba8, false) => vec![(&self.vis, u32::MAX), background],
            _ => Vec::new(),
        }
    }

    /// Whether the frame takes the binned route ([`Route`]).
    pub fn binned(&self) -> bool {
        self.route_binned
    }

    /// The frame's dispatches in order: the visibility pass (one 64-bit atomic pass, or
    /// without 64-bit buffer atomics the depth pass then the record pass: the same keys,
    /// shaders/raster.comp), the resolve, the wireframe.
    fn passes<'a>(&'a self, gpu: &Gpu, tex: &'a RasterTexture) -> OpResult<Vec<Pass<'a>>> {
        let mut passes = Vec::new();
        if let Some(groups) = self.raster_groups {
            for pass in raster_passes(gpu.info().int64_variant()) {
                passes.push(Pass {
                    kernel: gpu.kernel("raster", &[("RASTER_PASS", pass.to_string())])?,
                    bindings: vec![
                        Binding::StorageImage(RECORD_TEXELS_BINDING, &self.tri_texels),
                        Binding::Buffer(1, &self.vis),
                        Binding::Buffer(2, &self.work),
                    ],
                    groups,
                    resolve: false,
                });
            }
        }
        let defines: Vec<(&str, String)> = self
            .defines
            .iter()
            .map(|(k, v)| (k.as_str(), v.clone()))
            .collect();
        let kernel = gpu.kernel("raster_resolve", &defines)?;
        let mut bindings = vec![
            Binding::StorageImage(RECORD_TEXELS_BINDING, &self.tri_texels),
            Binding::SampledImage(2, &tex.image),
            Binding::Buffer(3, &tex.srgb_table),
        ];
        // The binned frame reads its bins, not keys.
        if !self.route_binned {
            bindings.push(Binding::Buffer(1, &self.vis));
        }
        for (i, b) in self.outs.iter().enumerate() {
            bindings.push(Binding::Buffer(4 + i as u32, b));
        }
        if let Some(g) = &self.grads {
            bindings.push(Binding::Buffer(GRADS_BINDING, g));
        }
        if let Some(s) = &tex.solid {
            bindings.extend(s.tables.table_bindings(
                s.base,
                SOLID_HASH_BINDING,
                SOLID_TABLE_BINDING,
            ));
            bindings.push(Binding::Buffer(SOLID_BLOCK_BINDING, &s.block));
        }
        if let (Some(b), Some(block)) = (&tex.bump, &self.bump_block) {
            bindings.push(Binding::SampledImage(BUMP_MAP_BINDING, &b.image));
            bindings.push(Binding::Buffer(BUMP_TANGENTS_BINDING, &b.tangents));
            bindings.push(Binding::Buffer(BUMP_BLOCK_BINDING, block));
        }
        if let Some((b, _)) = &tex.vertex_colors {
            bindings.push(Binding::Buffer(VERTEX_COLORS_BINDING, b));
        }
        // The packed frame runs its spans (none on screen: nothing to resolve); the others
        // every pixel, 64 a workgroup row.
        let grid = match (&self.spans, self.outputs) {
            _ if self.route_binned => self.binned.as_ref().map(|b| {
                bindings.push(Binding::Buffer(BIN_TILES_BINDING, &b.tiles));
                bindings.push(Binding::Buffer(BIN_ENTRIES_BINDING, &b.entries));
                b.groups
            }),
            (Some((list, grid)), _) => {
                bindings.push(Binding::Buffer(SPANS_BINDING, list));
                Some(*grid)
            }
            (None, Outputs::Rgba8) => None,
            (None, _) => Some(kernel.groups_for([self.params.width, self.params.height, 1])),
        };
        if let Some(groups) = grid {
            passes.push(Pass {
                kernel,
                bindings,
                groups,
                resolve: true,
            });
        }
        if let (Some(groups), Some(tris)) = (self.wire_groups, &self.tris) {
            passes.push(Pass {
                kernel: gpu.kernel("raster_wire", &[])?,
                bindings: vec![Binding::Buffer(0, tris), Binding::Buffer(1, &self.outs[4])],
                groups,
                // The wireframe is part of the shading.
                resolve: true,
            });
        }
        Ok(passes)
    }

    /// Reads the frame back.
    pub fn read(&self, gpu: &Gpu, raster_ms: f64, resolve_ms: f64) -> OpResult<RasterOutput> {
        let n = self.params.width as usize * self.params.height as usize;
        fn written<T: bytemuck::Pod>(gpu: &Gpu, b: &Buffer, all: bool) -> OpResult<Vec<T>> {
            Ok(if all { gpu.read_buffer(b)? } else { Vec::new() })
        }
        let all = self.outputs == Outputs::All;
        let mut ids: Vec<u32> = written(gpu, &self.outs[0], all)?;
        let mut depth: Vec<f32> = written(gpu, &self.outs[1], all)?;
        let mut uv: Vec<[f32; 2]> = written(gpu, &self.outs[2], all)?;
        let mut normal: Vec<[f32; 4]> = written(gpu, &self.outs[3], all)?;
        let mut color: Vec<[f32; 4]> = if self.outputs == Outputs::Rgba8 {
            Vec::new()
        } else {
            gpu.read_buffer(&self.outs[4])?
        };
        // A packed frame's resolve clears its keys (CLEAR_KEYS): none to read.
        let mut vis: Vec<u64> = if self.outputs == Outputs::Rgba8 {
            Vec::new()
        } else {
            gpu.read_buffer(&self.vis)?
        };
        let mut grad: Vec<[f32; 4]> = match &self.grads {
            Some(g) => gpu.read_buffer(g)?,
            None => Vec::new(),
        };
        grad.truncate(n);
        ids.truncate(n);
        depth.truncate(n);
        uv.truncate(n);
        normal.truncate(n);
        color.truncate(n);
        vis.truncate(n);
        Ok(RasterOutput {
            ids,
            depth,
            uv,
            normal,
            color,
            grad,
            vis,
            raster_ms,
            resolve_ms,
        })
    }

    /// Reads an [`Outputs::Rgba8`] frame's packed colours back, one word per pixel (red in the
    /// low byte); refuses another frame's.
    pub fn read_rgba8(&self, gpu: &Gpu) -> OpResult<Vec<u32>> {
        if self.outputs != Outputs::Rgba8 {
            return Err(OpError::params(
                "raster",
                format!(
                    "read_rgba8 of a frame prepared with {:?} outputs, not Rgba8",
                    self.outputs
                ),
            ));
        }
        let n = self.params.width as usize * self.params.height as usize;
        let mut words: Vec<u32> = gpu.read_buffer(&self.outs[4])?;
        words.truncate(n);
        Ok(words)
    }
}

/// Renders `tris` with `params` and `tex` once and reads the frame back.
pub fn render(
    gpu: &Gpu,
    tris: &[RasterTri],
    params: &RasterParams,
    tex: &RasterTexture,
) -> OpResult<RasterOutput> {
    let prepared = prepare(gpu, tris, params, tex)?;
    let (a, b) = prepared.run(gpu, tex)?;
    prepared.read(gpu, a, b)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::Mesh;
    use crate::params::raster::{setup, Scene};

    /// The pixels entry (`word`, `tile`) walks: its tile or sub-tile within the record's box.
    fn region(t: &RasterTri, word: u32, tile: u32) -> [u32; 4] {
        let span = if word & SUB_FLAG != 0 {
            RASTER_SUB
        } else {
            RASTER_TILE
        };
        let (tx, ty) = ((tile & 0xffff) * RASTER_SUB, (tile >> 16) * RASTER_SUB);
        let [bx0, by0, bx1, by1] = t.bbox.map(|c| c.max(0) as u32);
        [
            bx0.max(tx),
            by0.max(ty),
            bx1.min(tx + span - 1),
            by1.min(ty + span - 1),
        ]
    }

    /// The work-list and bin tests' scenes at these frame sizes: the cube's and the plane's
    /// large triangles seen obliquely, and a small sphere's.
    fn list_scenes(cube: [u32; 2], plane: [u32; 2], sphere: [u32; 2]) -> [(Mesh, Scene); 3] {
        let mut c = Scene::new(cube[0], cube[1]);
        c.eye = [-3.0, 1.2, 0.9];
        let mut p = Scene::new(plane[0], plane[1]);
        p.eye = [-0.5, -0.4, 2.0];
        [
            (Mesh::cube(), c),
            (Mesh::plane(), p),
            (
                Mesh::sphere(48, 24).unwrap(),
                Scene::new(sphere[0], sphere[1]),
            ),
        ]
    }

    /// Every covered pixel centre of every record lies in exactly one of its entries' regions,
    /// no region walks more than a tile, a sub-tile entry no more than a sub-tile, and the
    /// cube's large triangles are split: the keys the visibility pass makes are those of the
    /// whole boxes.
    #[test]
    fn the_work_list_covers_every_covered_pixel_once() {
        for (mesh, scene) in &list_scenes([1024, 1024], [700, 500], [300, 200]) {
            let tris = setup(mesh, scene).unwrap();
            let mut entries = vec![Vec::new(); tris.len()];
            for_each_work_with(&tris, splits(&tris), |word, tile| {
                entries[(word & !SUB_FLAG) as usize].push((word, tile))
            });
            assert_eq!(
                work_pairs(&tris),
                entries.iter().map(|e| e.len() as u64).sum::<u64>()
            );
            let mut split = 0;
            for (r, t) in tris.iter().enumerate() {
                let regions: Vec<[u32; 4]> = entries[r]
                    .iter()
                    .map(|&(w, tile)| {
                        let g = region(t, w, tile);
                        let n = (g[2] - g[0] + 1) * (g[3] - g[1] + 1);
                        let most = if w & SUB_FLAG != 0 {
                            split += 1;
                            RASTER_SUB * RASTER_SUB
                        } else {
                            SPLIT_PIXELS
                        };
                        assert!(g[0] <= g[2] && g[1] <= g[3] && n <= most, "{g:?}");
                        g
                    })
                    .collect();
                let [x0, y0, x1, y1] = t.bbox;
                for py in y0.max(0)..=y1 {
                    for px in x0.max(0)..=x1 {
                        let inside = regions
                            .iter()
                            .filter(|g| {
                                (g[0]..=g[2]).contains(&(px as u32))
                                    && (g[1]..=g[3]).contains(&(py as u32))
                            })
                            .count();
                        if t.covers(px, py) {
                            assert_eq!(inside, 1, "record {r} pixel ({px}, {py})");
                        }
                        assert!(inside <= 1);
                    }
                }
            }
            if tris.len() < 20 {
                assert!(split > 0, "large triangles split into sub-tiles");
            }
        }
    }

    /// Every record covering a pixel centre is in the bin of that pixel's tile, every entry's
    /// box touches its tile, each bin is in record order and the tiles in row order: the binned
    /// frame's keys are the visibility pass's. The plane's and the cube's large triangles lose
    /// the tiles they miss; a frame of partial tiles bins its edges.
    #[test]
    fn the_bins_hold_every_covering_record() {
        for (mesh, scene) in &list_scenes([300, 260], [203, 141], [301, 197]) {
            let tris = setup(mesh, scene).unwrap();
            let (w, h) = (scene.width, scene.height);
            let bins = bin_tiles(&tris, w, h, u64::MAX).expect("within the bounds");
            let tw = w.div_ceil(BIN_TILE);
            let mut bin = std::collections::HashMap::new();
            for (i, &[tile, first]) in bins.tiles.iter().enumerate() {
                let end = bins
                    .tiles
                    .get(i + 1)
                    .map_or(bins.entries.len(), |t| t[1] as usize);
                let entries = &bins.entries[first as usize..end];
                assert!(!entries.is_empty() && entries.windows(2).all(|e| e[0] < e[1]));
                let (tx, ty) = (tile & 0xffff, tile >> 16);
                assert!(tx < tw && ty < h.div_ceil(BIN_TILE));
                for &r in entries {
                    let [x0, y0, x1, y1] = tris[r as usize].bbox;
                    let (lo_x, lo_y) = ((tx * BIN_TILE) as i32, (ty * BIN_TILE) as i32);
                    assert!(x0 < lo_x + BIN_TILE as i32 && x1 >= lo_x);
                    assert!(y0 < lo_y + BIN_TILE as i32 && y1 >= lo_y);
                }
                bin.insert(ty * tw + tx, entries);
            }
            assert!(bins.tiles.windows(2).all(|t| {
                let key = |w: u32| ((w >> 16) * tw) + (w & 0xffff);
                key(t[0][0]) < key(t[1][0])
            }));
            let mut pruned = 0u64;
            for (r, t) in tris.iter().enumerate() {
                let [x0, y0, x1, y1] = t.bbox;
                let mut touched = std::collections::HashSet::new();
                for py in y0.max(0)..=y1.min(h as i32 - 1) {
                    for px in x0.max(0)..=x1.min(w as i32 - 1) {
                        let tile = (py as u32 / BIN_TILE) * tw + px as u32 / BIN_TILE;
                        touched.insert(tile);
                        if t.covers(px, py) {
                            let holds = bin.get(&tile).is_some_and(|e| e.contains(&(r as u32)));
                            assert!(holds, "record {r} covers ({px}, {py}), not in its bin");
                        }
                    }
                }
                let held = touched
                    .iter()
                    .filter(|tile| bin.get(tile).is_some_and(|e| e.contains(&(r as u32))))
                    .count();
                pruned += (touched.len() - held) as u64;
            }
            if tris.len() < 20 {
                assert!(pruned > 0, "no tile a large triangle misses was left out");
            }
        }
    }

    /// A tile of more than `MAX_BIN` records takes the two-pass route; at `MAX_BIN` it is
    /// binned. Bins heavier than the mean bound on average take it too. No record on screen:
    /// no tiles.
    #[test]
    fn a_full_tile_takes_the_two_pass_route() {
        let mut t = RasterTri::zeroed_record();
        t.bbox = [1, 1, 2, 2];
        let full = vec![t; MAX_BIN as usize];
        let bins = bin_tiles(&full, 64, 64, u64::MAX).expect("at the bound");
        assert_eq!(bins.tiles, vec![[0, 0]]);
        assert_eq!(bins.entries.len(), MAX_BIN as usize);
        let over = vec![t; MAX_BIN as usize + 1];
        assert_eq!(bin_tiles(&over, 64, 64, u64::MAX), None);
        // One tile of 4 records, one of 2: a mean of 3.
        let mut far = t;
        far.bbox = [9, 1, 10, 2];
        let mixed = [t, t, t, t, far, far];
        assert_eq!(
            bin_tiles(&mixed, 64, 64, 3).map(|b| b.entries.len()),
            Some(6)
        );
        assert_eq!(bin_tiles(&mixed, 64, 64, 2), None);
        t.bbox = [70, 1, 72, 2];
        let off = bin_tiles(&[t], 64, 64, u64::MAX).unwrap();
        assert!(off.tiles.is_empty() && off.entries.is_empty());
    }

    /// Many large triangles are not split (the split would add more than `MAX_SPLIT_EXTRA`
    /// entries), a few are; either way the list counts what it holds.
    #[test]
    fn many_large_triangles_keep_whole_tiles() {
        let mut scene = Scene::new(1024, 1024);
        scene.eye = [-0.5, -0.4, 2.0];
        let plane = setup(&Mesh::plane(), &scene).unwrap();
        assert!(splits(&plane), "a plane's two triangles are split");
        let many: Vec<RasterTri> = plane.iter().cycle().take(4000).copied().collect();
        assert!(!splits(&many), "4000 large triangles keep whole tiles");
        let mut whole = 0u64;
        for_each_work_with(&many, false, |_, _| whole += 1);
        assert_eq!(work_pairs(&many), whole);
    }
}
