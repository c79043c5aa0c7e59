//! `texmap render`: rasterize a mesh with the GLSL compute rasterizer, the CPU reference or the
//! driver's graphics pipeline (the oracle), textured through the project's sampler; `--compare`
//! runs all three and prints the verdict of every pair.

use std::path::{Path, PathBuf};

use anyhow::{anyhow, bail, ensure, Context, Result};

use super::{usage, CliCtx, Outcome};
use crate::compare::checks::CaseResult;
use crate::compare::DriverPolicy;
use crate::gpu::ops::raster as op;
use crate::mesh::{Mesh, MeshPlan};
use crate::pair::raster::check_driver;
use crate::pair::raster::check_frame_with;
use crate::params::lod::{LodParams, SOURCE_GRADIENTS};
use crate::params::raster::{
    parse_vec3, setup_with_bits, Cull, Interpolation, Mapping, Projection, RasterParams, Scene,
    SolidNoise,
};
use crate::params::sampler::{
    parse_border, parse_wraps, Convention, Filter, Origin, SamplerParams, MAX_SUBTEXEL_BITS,
};
use crate::reference::raster as cpu;
use crate::texture::{parse_dims, parse_size2, write_png, Format, Texture2D, Volume};

/// Arguments of `texmap render`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// `sphere[:SEG[,RINGS]]`, `cylinder[:SEG]`, `plane`, `cube`, `torus[:SEG[,RINGS]]`, an
    /// OBJ file, or a scene file: `.gltf`, `.glb`, or an OBJ naming an MTL library (drawn with
    /// its materials, textures, samplers and camera when no --texture is given).
    pub mesh: String,
    /// Output size WxH (default 512x512; for a scene file 512 high, as wide as its camera's
    /// aspect ratio says).
    #[arg(long)]
    pub size: Option<String>,
    /// Eye position X,Y,Z (default -3,0,0; for a scene file its camera's or the automatic
    /// framing's).
    #[arg(long, allow_hyphen_values = true)]
    pub eye: Option<String>,
    /// Look-at target X,Y,Z (default 0,0,0; for a scene file its camera's).
    #[arg(long, allow_hyphen_values = true)]
    pub target: Option<String>,
    /// Up vector X,Y,Z (default 0,0,1; for a scene file its camera's, +y for the automatic
    /// framing).
    #[arg(long, allow_hyphen_values = true)]
    pub up: Option<String>,
    /// perspective[:FOV_DEG] (vertical, default 45), ortho[:HALF_HEIGHT] (default 1.5) or
    /// screen (OBJ positions are pixels, y down, z the depth). Default perspective; for a
    /// scene file its camera's.
    // The brackets are the help text's notation, not links.
    #[allow(rustdoc::broken_intra_doc_links)]
    #[arg(long)]
    pub projection: Option<String>,
    /// Near plane distance (default 0.05; for a scene file its camera's).
    #[arg(long)]
    pub near: Option<f64>,
    /// Far plane distance (default 100; for a scene file its camera's, or just beyond the
    /// scene).
    #[arg(long)]
    pub far: Option<f64>,
    /// A scene file's camera N (0 first, in the order of the default scene's nodes); default:
    /// the first, or, for a file without cameras, the automatic framing (the bounding sphere
    /// touching the frame's shorter side, seen from the direction (1, 1, 2), up +y).
    #[arg(long)]
    pub camera: Option<u32>,
    /// An image file, `procedural:checker|uv-grid|texel-grid[:WxH]`,
    /// `noise:perlin|gradient|fbm|turbulence|marble|wood|clouds` (3D noise) or, with
    /// `--mapping solid`, a volume: a raw file (`--dims`, as `texmap volume` reads it) or
    /// `procedural:checker|sphere|rgb-cube|random` (default: white).
    #[arg(long)]
    pub texture: Option<String>,
    /// uv (the mesh's), sphere, cylinder or planar (from the object-space position), or solid
    /// (the object-space position times --uv-scale into a noise texture or a volume).
    #[arg(long, default_value = "uv")]
    pub mapping: String,
    /// A solid volume's size WxHxD (default 32x32x32 for procedural volumes).
    #[arg(long)]
    pub dims: Option<String>,
    /// perspective (correct) or affine (the seed's screen-linear interpolation).
    #[arg(long, default_value = "perspective")]
    pub interpolation: String,
    /// none, back or front (every triangle). For a glTF scene `none` lets each material
    /// decide: single-sided ones (glTF's default) cull their back faces, doubleSided ones not.
    #[arg(long, default_value = "none")]
    pub cull: String,
    /// none or lambert (a directional light from the camera). Default none; for a scene file
    /// lambert (its KHR_materials_unlit materials unlit).
    #[arg(long)]
    pub light: Option<String>,
    /// Colour where nothing is covered: a name (transparent-black, opaque-black, opaque-white)
    /// or R,G,B,A (linear).
    #[arg(long, default_value = "opaque-black")]
    pub background: String,
    /// A height map (an image file; its red channel, a grey map's grey) perturbing the shading
    /// normal by its gradient, after Blinn 1978, in the tangent frame from the mesh's uv
    /// (MikkTSpace); `--mapping uv` only, not the driver backend.
    #[arg(long, value_name = "HEIGHT.png")]
    pub bump: Option<String>,
    /// The height of a height-map step of 1, in texel widths (`N' = normalize(N - S (dh/du T +
    /// dh/dv B))`, the gradient in texels).
    #[arg(long, default_value_t = 1.0, allow_hyphen_values = true)]
    pub bump_scale: f64,
    /// A tangent-space normal map (an image file, glTF's convention: `N' = normalize(T x S + B y
    /// S + N z)`, `(x, y, z) = 2 texel - 1`); `--mapping uv` only, not the driver backend.
    #[arg(long, value_name = "FILE.png")]
    pub normal_map: Option<String>,
    /// The normal map's scale `S` (glTF's normalTexture.scale).
    #[arg(long, default_value_t = 1.0, allow_hyphen_values = true)]
    pub normal_scale: f64,
    /// Multiplies the texture coordinates (tiling).
    #[arg(long, default_value_t = 1.0, allow_hyphen_values = true)]
    pub uv_scale: f64,
    /// nearest, bilinear, hermite or bicubic.
    #[arg(long, default_value = "bilinear")]
    pub filter: String,
    /// Wrap mode, one for both axes or `U,V`.
    #[arg(long, default_value = "repeat")]
    pub wrap: String,
    /// Texel convention: center (Vulkan) or corner (the seed's formula).
    #[arg(long, default_value = "center")]
    pub texel: String,
    /// uv origin: lower-left (the seed's and OBJ's, the default here: v = 1 is the image's top
    /// row) or upper-left (Vulkan's).
    #[arg(long, default_value = "lower-left")]
    pub origin: String,
    /// Border colour for clamp-to-border.
    #[arg(long, default_value = "transparent-black")]
    pub border: String,
    /// Weights in N fraction bits (0: exact float weights).
    #[arg(long, default_value_t = 0)]
    pub subtexel_bits: u32,
    /// Texel format: rgba8, rgba8-srgb, r32f, rgba32f.
    #[arg(long, default_value = "rgba8")]
    pub format: String,
    /// What to write: color, id, depth, uv or normal.
    #[arg(long = "output", default_value = "color")]
    pub what: String,
    /// Output file: `.png` (false colour for id, depth, uv, normal) or `.raw` (little endian,
    /// row 0 first: id u32, depth f32, uv 2 f32, normal 3 f32, color 4 f32).
    #[arg(short = 'o', value_name = "OUT")]
    pub out: PathBuf,
    /// `--golden FILE.png`, `--update-golden`, `--tolerance`.
    #[command(flatten)]
    pub golden: super::golden::GoldenArgs,
    /// gpu (GLSL compute), cpu (the reference) or driver (the driver's graphics pipeline on the
    /// same setup records; no --wireframe), default gpu. With --compare, a comma-separated list
    /// restricts the comparison to those backends (default: all three); the image written is
    /// the first one's.
    #[arg(long, value_enum, value_delimiter = ',')]
    pub backend: Vec<super::SamplerBackend>,
    /// Run every backend (or those of --backend) and print the verdict of every pair.
    #[arg(long)]
    pub compare: bool,
    /// Draw every triangle's edges over the fill (Bresenham), in COLOUR (a name or R,G,B,A;
    /// default opaque-white).
    #[arg(long, num_args = 0..=1, default_missing_value = "opaque-white", value_name = "COLOUR")]
    pub wireframe: Option<String>,
    /// Samples per pixel on a regular grid (1, 4 or 16), averaged in linear light to --size
    /// (the mean in f64, rounded once to f32; colour output only: ids, depth, uv and normals
    /// have no mean). The backends are compared on the sample grid.
    #[arg(long, default_value_t = 1)]
    pub samples: u32,
    /// Sampling across mip levels at the analytic gradients (image textures; not the driver).
    #[command(flatten)]
    pub lod: super::lod::LodArgs,
    /// The GPU backends (gpu, driver): render N times (1 to 1000) and print the median and
    /// minimum GPU times (refused for the cpu backend alone, which is not timed).
    #[arg(long, default_value_t = 1,
          value_parser = clap::value_parser!(u32).range(1..=super::MAX_RUNS as i64))]
    pub runs: u32,
}

fn parse<T: std::str::FromStr<Err = anyhow::Error>>(s: &str, what: &str) -> Result<T> {
    s.parse().with_context(|| what.to_string()).map_err(usage)
}

/// A frame as written: one backend's outputs.
pub(super) struct Image {
    pub(super) ids: Vec<u32>,
    pub(super) depth: Vec<f32>,
    pub(super) uv: Vec<[f32; 2]>,
    pub(super) normal: Vec<[f32; 3]>,
    pub(super) color: Vec<[f32; 4]>,
}

impl Image {
    /// The `w`x`h` sample grid of side `ss` per pixel resolved to the image (colour only: the
    /// other outputs are refused with `--samples` by scene_flags).
    pub(super) fn resolved(self, w: u32, h: u32, ss: u32) -> Self {
        if ss > 1 {
            Self {
                color: cpu::resolve_samples(&self.color, w, h, ss),
                ..self
            }
        } else {
            self
        }
    }

    /// The CPU reference's frame as written (f64 rounded to f32).
    pub(super) fn from_cpu(c: cpu::Frame) -> Self {
        Self {
            ids: c.ids,
            depth: c.depth,
            uv: c.uv.iter().map(|v| v.map(|x| x as f32)).collect(),
            normal: c.normal.iter().map(|v| v.map(|x| x as f32)).collect(),
            color: c.color.iter().map(|v| v.map(|x| x as f32)).collect(),
        }
    }
}

/// The scene the view flags describe, the image's size and the sample grid's side per pixel
/// (1, 2 or 4), checked (usage errors).
fn scene_flags(args: &Args) -> Result<(Scene, (u32, u32), u32)> {
    let size = args.size.as_deref().unwrap_or("512x512");
    let (iw, ih) = parse_size2(size).context("--size").map_err(usage)?;
    let ss = match args.samples {
        1 => 1,
        4 => 2,
        16 => 4,
        n => return Err(usage(anyhow!("--samples {n}: expected 1, 4 or 16"))),
    };
    if ss > 1 && args.what != "color" {
        return Err(usage(anyhow!(
            "--samples {}: only for --output color",
            args.samples
        )));
    }
    let (w, h) = (iw.saturating_mul(ss), ih.saturating_mul(ss));
    let max = crate::params::raster::MAX_SIZE;
    if ss > 1 && (w > max || h > max) {
        return Err(usage(anyhow!(
            "--size {iw}x{ih} --samples {}: the sample grid {w}x{h} exceeds {max} per side",
            args.samples
        )));
    }
    let mut scene = Scene::new(w, h);
    scene.supersample = ss;
    scene.eye = parse_vec3(args.eye.as_deref().unwrap_or("-3,0,0"), "--eye").map_err(usage)?;
    scene.target =
        parse_vec3(args.target.as_deref().unwrap_or("0,0,0"), "--target").map_err(usage)?;
    scene.up = parse_vec3(args.up.as_deref().unwrap_or("0,0,1"), "--up").map_err(usage)?;
    scene.projection = parse::<Projection>(
        args.projection.as_deref().unwrap_or("perspective"),
        "--projection",
    )?;
    scene.near = args.near.unwrap_or(0.05);
    scene.far = args.far.unwrap_or(100.0);
    scene.cull = parse::<Cull>(&args.cull, "--cull")?;
    scene.validate().map_err(usage)?;
    Ok((scene, (iw, ih), ss))
}

/// The texture sampler the flags ask for with `filter`.
fn sampler_flags(args: &Args, filter: Filter) -> Result<SamplerParams> {
    let conv: Convention = args.texel.parse().context("--texel")?;
    let origin: Origin = args.origin.parse().context("--origin")?;
    ensure!(
        args.subtexel_bits <= MAX_SUBTEXEL_BITS,
        "--subtexel-bits {}: expected 0 to {MAX_SUBTEXEL_BITS}",
        args.subtexel_bits
    );
    let p = SamplerParams::new(
        filter,
        parse_wraps(&args.wrap, 2).context("--wrap")?,
        conv,
        origin,
    )
    .with_subtexel_bits(args.subtexel_bits)
    .with_border(parse_border(&args.border).context("--border")?);
    p.validate(2)?;
    Ok(p)
}

/// Runs `texmap render`.
pub fn run(args: &Args, ctx: &CliCtx) -> Result<Outcome> {
    if super::render_scene::wanted(args) {
        return super::render_scene::run(args, ctx);
    }
    if let Some(n) = args.camera {
        return Err(usage(anyhow!(
            "--camera {n}: {} is not a scene file (.gltf, .glb, or an OBJ naming an MTL library \
             without --texture)",
            args.mesh
        )));
    }
    let mut job = Job::parse(args)?;
    let (w, h) = (job.scene.width, job.scene.height);
    let (gpu, mut plan, mesh) = job.plan(args, ctx)?;
    let (mesh, inputs) = Inputs::open(args, &job, mesh)?;
    let shading = inputs.shading();
    let params = job.params(args)?;
    let bump_map = job.bump_map.take();
    let (tris, bump) = records(args, ctx, gpu.as_ref(), mesh, &job, bump_map, &mut plan)?;
    let frames = Frames::render(
        ctx,
        args,
        gpu.as_ref(),
        &job,
        &tris,
        &params,
        &inputs,
        bump.as_ref(),
    )?;
    let outcome = verdicts(
        "",
        gpu.as_ref(),
        &tris,
        &params,
        &inputs.tex,
        shading,
        bump.as_ref(),
        None,
        frames.gpu.as_ref(),
        frames.cpu.as_ref(),
        frames.driver.as_ref(),
    )?;
    let (iw, ih) = job.image;
    let image = first_image(
        &job.backends,
        frames.gpu,
        frames.driver,
        frames.cpu,
        (w, h),
        job.ss,
    )?;
    let srgb = job.format == Format::Rgba8Srgb;
    write(&args.out, &job.ext, job.what, iw, ih, &image, srgb)?;
    outln!("wrote {}", args.out.display())?;
    Ok(outcome)
}

/// A render of a mesh as its flags describe it, parsed and checked before anything is built
/// (usage errors named by flag).
struct Job<'a> {
    scene: Scene,
    /// The image's size (the sample grid's divided by `ss`).
    image: (u32, u32),
    /// The sample grid's side per pixel.
    ss: u32,
    mapping: Mapping,
    interp: Interpolation,
    light: u32,
    sampler: SamplerParams,
    background: [f32; 4],
    format: Format,
    /// The output written and the file's extension.
    what: &'a str,
    ext: String,
    backends: Vec<&'static str>,
    /// The bump or normal map, its tangents filled in after the setup ([`records`]).
    bump_map: Option<crate::params::bump::Bump>,
}

impl<'a> Job<'a> {
    /// The flags in the order they are checked (the first bad one is the error).
    fn parse(args: &'a Args) -> Result<Self> {
        let (scene, image, ss) = scene_flags(args)?;
        let mapping: Mapping = parse(&args.mapping, "--mapping")?;
        let interp: Interpolation = parse(&args.interpolation, "--interpolation")?;
        let light = light_flags(args)?;
        let filter: Filter = parse(&args.filter, "--filter")?;
        let sampler = sampler_flags(args, filter).map_err(usage)?;
        let background = parse_border(&args.background)
            .context("--background")
            .map_err(usage)?;
        let format: Format = parse(&args.format, "--format")?;
        if format == Format::R8 && mapping != Mapping::Solid {
            return Err(usage(anyhow!("--format r8 is for volumes only")));
        }
        let (what, ext) = output_flags(args)?;
        let mut backends = backend_flags(args)?;
        let bump_map = super::render_bump::flags(args, mapping, &mut backends)?;
        Ok(Self {
            scene,
            image,
            ss,
            mapping,
            interp,
            light,
            sampler,
            background,
            format,
            what,
            ext,
            backends,
            bump_map,
        })
    }

    /// The device (for the gpu and driver backends), the render's plan, checked against the
    /// device's limits and the memory budget, and the mesh where counting built it. Sized
    /// before anything is built: the mesh from its counts (an OBJ by a pre-scan), the texture
    /// from its spec or header, the frames from the size; once more with the exact records and
    /// work list after the setup.
    fn plan(
        &self,
        args: &Args,
        ctx: &CliCtx,
    ) -> Result<(Option<crate::gpu::Gpu>, RenderPlan, Option<Mesh>)> {
        let (w, h) = (self.scene.width, self.scene.height);
        let (mesh_plan, mesh) = mesh_plan(args)?;
        let gpu = if self.backends.contains(&"gpu") || self.backends.contains(&"driver") {
            Some(ctx.gpu()?)
        } else {
            None
        };
        if let Some(g) = &gpu {
            check_device_limits(args, g, &self.backends, &mesh_plan, (w, h))?;
        }
        let plan = RenderPlan::before_setup(
            args,
            mesh_plan,
            &self.backends,
            (w, h),
            self.mapping,
            self.format,
        );
        plan.check(ctx, args, gpu.as_ref())?;
        Ok((gpu, plan, mesh))
    }

    /// The rasterizer's parameters, with the wireframe's colour (a usage error if bad).
    fn params(&self, args: &Args) -> Result<RasterParams> {
        let mut params = raster_params(
            args,
            &self.scene,
            self.sampler,
            self.mapping,
            self.interp,
            self.light,
            self.background,
        );
        if let Some(c) = &args.wireframe {
            let c = parse_border(c).context("--wireframe").map_err(usage)?;
            let b = c.map(|x| (x.clamp(0.0, 1.0) * 255.0).round() as u8);
            params.wire = 1;
            params.wire_color = u32::from_le_bytes(b);
        }
        Ok(params)
    }
}

/// What a render shades with: the image texture (white for none or a solid one), the solid
/// noise or volume, and across levels the full chain's description and the reference's box
/// chain, which the CPU samples.
struct Inputs {
    solid: Option<Solid>,
    tex: Texture2D,
    lod: Option<LodParams>,
    cpu_chain: Vec<Texture2D>,
    tables: crate::reference::noise::NoiseTables,
}

impl Inputs {
    /// The mesh (`mesh` where counting built it) and the inputs, opened and checked.
    fn open(args: &Args, job: &Job, mesh: Option<Mesh>) -> Result<(Mesh, Self)> {
        let mesh = match mesh {
            Some(m) => m,
            None => Mesh::open(&args.mesh).map_err(usage)?,
        };
        let solid = solid_texture(args, job.mapping, job.format)?;
        let tex = match &args.texture {
            Some(t) if solid.is_none() => Texture2D::open(t, job.format).map_err(usage)?,
            _ => crate::pair::raster::white(),
        };
        let lod = lod_flags(args, solid.is_some(), &tex)?;
        let cpu_chain = match &lod {
            Some(l) => crate::reference::lod::chain(&tex, l.levels)?,
            None => Vec::new(),
        };
        let tables = crate::reference::noise::NoiseTables::new(0);
        let inputs = Self {
            solid,
            tex,
            lod,
            cpu_chain,
            tables,
        };
        Ok((mesh, inputs))
    }

    fn shading(&self) -> cpu::Shading<'_> {
        shading(
            &self.solid,
            &self.lod,
            &self.cpu_chain,
            &self.tex,
            &self.tables,
        )
    }
}

/// The setup records of `mesh` ([`setup_records`]) and `bump_map` with its tangents from the
/// mesh's corners (MikkTSpace) per record.
fn records(
    args: &Args,
    ctx: &CliCtx,
    gpu: Option<&crate::gpu::Gpu>,
    mesh: Mesh,
    job: &Job,
    bump_map: Option<crate::params::bump::Bump>,
    plan: &mut RenderPlan,
) -> Result<(
    Vec<crate::params::raster::RasterTri>,
    Option<crate::params::bump::Bump>,
)> {
    let corners = match &bump_map {
        Some(_) => Some(super::render_bump::corners(args, &mesh)?),
        None => None,
    };
    let bump_mesh = corners.as_ref().map(|_| mesh.clone());
    let tris = setup_records(args, ctx, gpu, mesh, &job.scene, &job.backends, plan)?;
    let bump = match (bump_map, &bump_mesh, &corners) {
        (Some(mut b), Some(m), Some(c)) => {
            b.tangents = crate::tangent::record_tangents(m, c, &tris)?.into();
            Some(b)
        }
        _ => None,
    };
    Ok((tris, bump))
}

/// The frames of the backends that ran: the GLSL compute pass's, the CPU reference's (with
/// its visibility keys) and the driver's.
struct Frames {
    gpu: Option<op::RasterOutput>,
    cpu: Option<(cpu::Frame, Vec<u64>)>,
    driver: Option<op::RasterOutput>,
}

impl Frames {
    /// Each backend of `job` on `tris`, in the order gpu, cpu, driver.
    #[allow(clippy::too_many_arguments)]
    fn render(
        ctx: &CliCtx,
        args: &Args,
        gpu: Option<&crate::gpu::Gpu>,
        job: &Job,
        tris: &[crate::params::raster::RasterTri],
        params: &RasterParams,
        inputs: &Inputs,
        bump: Option<&crate::params::bump::Bump>,
    ) -> Result<Self> {
        let shading = inputs.shading();
        let gpu_frame = match gpu {
            Some(g) if job.backends.contains(&"gpu") => Some(run_gpu(
                g,
                ctx,
                args,
                tris,
                params,
                &inputs.tex,
                inputs.lod.as_ref(),
                shading,
                &inputs.cpu_chain,
                bump,
            )?),
            _ => None,
        };
        let size = (job.scene.width, job.scene.height);
        let cpu_frame = cpu_frame(&job.backends, tris, size, params, shading, bump, None)?;
        let driver_frame = match gpu {
            Some(g) if job.backends.contains(&"driver") => run_driver(
                g,
                ctx,
                tris,
                params,
                &inputs.tex,
                inputs.lod.as_ref(),
                args.runs,
                args.compare,
            )?,
            _ => None,
        };
        Ok(Self {
            gpu: gpu_frame,
            cpu: cpu_frame,
            driver: driver_frame,
        })
    }
}

/// The mesh's counts before it is built (an OBJ by its pre-scan), and the mesh where counting
/// needed it built; refused over [`crate::mesh::MAX_TRIANGLES`].
fn mesh_plan(args: &Args) -> Result<(MeshPlan, Option<Mesh>)> {
    let (mesh_plan, mesh) = match crate::mesh::plan(&args.mesh) {
        Some(p) => (p, None),
        None => {
            // Not a mesh name, or a file that cannot be read: `open` says which.
            let m = Mesh::open(&args.mesh).map_err(usage)?;
            let p = MeshPlan {
                vertices: m.positions.len() as u64,
                triangles: m.triangles() as u64,
                load_bytes: 0,
            };
            (p, Some(m))
        }
    };
    if mesh_plan.triangles > crate::mesh::MAX_TRIANGLES as u64 {
        return Err(usage(anyhow!(
            "mesh {}: {} triangles exceed the limit of {}",
            args.mesh,
            mesh_plan.triangles,
            crate::mesh::MAX_TRIANGLES
        )));
    }
    Ok((mesh_plan, mesh))
}

/// The device's limits on a `w`x`h` frame and the mesh's records, before the budget (usage
/// errors): the GPU backend's colour buffer and records image, the one storage buffer of
/// records the driver holds.
fn check_device_limits(
    args: &Args,
    g: &crate::gpu::Gpu,
    backends: &[&str],
    mesh_plan: &MeshPlan,
    (w, h): (u32, u32),
) -> Result<()> {
    if backends.contains(&"gpu") {
        // The device's limits first (bad usage), then the budget.
        let limit = g.info().max_storage_buffer_range as u64;
        if w as u64 * h as u64 * 16 > limit {
            return Err(usage(anyhow!(
                "--size {w}x{h}: {} MiB per colour buffer exceeds {}'s maxStorageBufferRange ({} MiB)",
                (w as u64 * h as u64 * 16) >> 20,
                g.info().name,
                limit >> 20
            )));
        }
    }
    if backends.contains(&"gpu") {
        // The GPU holds the records as an image of texels (and, for a wireframe, in one
        // storage buffer): a mesh of more triangles, one record each, is refused before it is
        // built (clipping can add records, culling remove some; the exact count is checked
        // again after the setup).
        let most = op::max_records(g.info(), args.wireframe.is_some());
        if mesh_plan.triangles > most {
            return Err(usage(anyhow!(
                "mesh {}: {} triangles, over the {most} records the gpu backend holds on {}; \
                 use a smaller mesh, or --backend cpu",
                args.mesh,
                mesh_plan.triangles,
                g.info().name,
            )));
        }
    }
    if backends.contains(&"driver") {
        // The driver reads the records from one storage buffer: a mesh whose triangles
        // overflow it is refused before it is built.
        let limit = g.info().max_storage_buffer_range as u64;
        let bytes = mesh_plan.triangles.saturating_mul(RECORD_BYTES);
        if bytes > limit {
            return Err(usage(anyhow!(
                "mesh {}: {} triangles need {} of {RECORD_BYTES}-byte records, over {}'s \
                 maxStorageBufferRange ({}), one storage buffer for the driver backend; use a \
                 mesh of at most {} triangles, or --backend cpu",
                args.mesh,
                mesh_plan.triangles,
                crate::budget::mib(bytes),
                g.info().name,
                crate::budget::mib(limit),
                limit / RECORD_BYTES
            )));
        }
    }
    Ok(())
}

/// The GLSL rasterizer's frame, run `args.runs` times (timed; the last run's frame), its
/// timings printed; across levels on the GPU's own chain, checked against the CPU's.
#[allow(clippy::too_many_arguments)]
fn run_gpu(
    g: &crate::gpu::Gpu,
    ctx: &CliCtx,
    args: &Args,
    tris: &[crate::params::raster::RasterTri],
    params: &RasterParams,
    tex: &Texture2D,
    lod: Option<&LodParams>,
    shading: cpu::Shading,
    cpu_chain: &[Texture2D],
    bump: Option<&crate::params::bump::Bump>,
) -> Result<op::RasterOutput> {
    let mut gtex = match (lod, shading) {
        (Some(l), _) => {
            // The GPU's own chain from the mip op (RGBA8: checked against the CPU's).
            let mut r = CaseResult::new();
            let chain = crate::pair::raster::lod_chain(&mut r, g, tex, cpu_chain)?;
            for chk in &r.checks {
                outln!("gpu: {}", chk.comparison)?;
                if !chk.comparison.passed {
                    bail!("the GPU's mip chain differs from the reference's");
                }
            }
            op::upload_texture_lod(g, &chain, l).map_err(super::op_error)?
        }
        (None, s) => crate::pair::raster::upload_shading(g, s).map_err(super::classify)?,
    };
    if let Some(b) = bump {
        op::attach_bump(g, &mut gtex, b).map_err(super::op_error)?;
    }
    let prepared = op::prepare(g, tris, params, &gtex)?;
    let mut times = Vec::new();
    for _ in 0..args.runs.max(1) {
        times.push(prepared.run(g, &gtex)?);
    }
    let (raster_ms, resolve_ms) = times[times.len() - 1];
    let out = prepared.read(g, raster_ms, resolve_ms)?;
    ctx.check_validation(g)?;
    if times.len() > 1 {
        let stat = |f: fn(&(f64, f64)) -> f64| {
            let mut v: Vec<f64> = times.iter().map(f).collect();
            v.sort_by(f64::total_cmp);
            (v[v.len() / 2], v[0])
        };
        let (a, b) = (stat(|t| t.0), stat(|t| t.1));
        let mut tot: Vec<f64> = times.iter().map(|t| t.0 + t.1).collect();
        tot.sort_by(f64::total_cmp);
        outln!(
            "gpu: {} records, {} runs: raster median {:.2} ms (min {:.2}), resolve median {:.2} ms (min {:.2}), frame median {:.2} ms (min {:.2})",
            tris.len(), times.len(), a.0, a.1, b.0, b.1, tot[tot.len() / 2], tot[0]
        )?;
    } else {
        outln!(
            "gpu: {} records, raster {:.2} ms, resolve {:.2} ms",
            tris.len(),
            out.raster_ms,
            out.resolve_ms
        )?;
    }
    Ok(out)
}

/// The verdicts of every pair of frames that ran, printed after `prefix`: the driver's
/// against the GPU's and the CPU's (by the device's [`DriverPolicy`]), the GPU's against the
/// CPU's.
#[allow(clippy::too_many_arguments)]
pub(super) fn verdicts(
    prefix: &str,
    gpu: Option<&crate::gpu::Gpu>,
    tris: &[crate::params::raster::RasterTri],
    params: &RasterParams,
    tex: &Texture2D,
    shading: cpu::Shading,
    bump: Option<&crate::params::bump::Bump>,
    colors: Option<&crate::params::vertex_color::VertexColors>,
    gpu_frame: Option<&op::RasterOutput>,
    cpu_frame: Option<&(cpu::Frame, Vec<u64>)>,
    driver_frame: Option<&op::RasterOutput>,
) -> Result<Outcome> {
    let mut outcome = Outcome::Success;
    if let Some(d) = driver_frame {
        let cpu_out = cpu_frame.map(|(c, vis)| cpu_output(c, vis));
        for (name, other) in [("gpu", gpu_frame), ("cpu", cpu_out.as_ref())] {
            let Some(other) = other else { continue };
            let mut r = CaseResult::new();
            let policy = DriverPolicy::for_driver(gpu.map_or(0, |g| g.info().driver_id));
            check_driver(&mut r, &policy, tris, params, tex, d, other, name)?;
            for chk in &r.checks {
                outln!("{prefix}driver vs {name}: {}", chk.comparison)?;
                if !chk.comparison.passed {
                    outcome = Outcome::Failure;
                }
            }
            for note in &r.notes {
                outln!("{prefix}driver vs {name}: {note}")?;
            }
        }
    }
    if let (Some(g), Some((c, vis))) = (gpu_frame, cpu_frame) {
        let mut r = CaseResult::new();
        match (bump, colors) {
            (b, Some(vc)) => crate::pair::raster::check_frame_colors(
                &mut r, tris, params, shading, b, vc, g, c, vis,
            )?,
            (Some(b), None) => {
                crate::pair::raster::check_frame_bump(&mut r, tris, params, shading, b, g, c, vis)?
            }
            (None, None) => check_frame_with(&mut r, tris, params, shading, g, c, vis)?,
        }
        for chk in &r.checks {
            outln!("{prefix}gpu vs cpu: {}", chk.comparison)?;
            if !chk.comparison.passed {
                outcome = Outcome::Failure;
            }
        }
    }
    Ok(outcome)
}

/// The output the flags ask for and the file's extension (`png` or `raw`), checked.
fn output_flags(args: &Args) -> Result<(&str, String)> {
    let what = args.what.as_str();
    if !matches!(what, "color" | "id" | "depth" | "uv" | "normal") {
        return Err(usage(anyhow!(
            "--output {what:?}: expected color, id, depth, uv or normal"
        )));
    }
    let ext = args
        .out
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    if !matches!(ext.as_str(), "png" | "raw") {
        return Err(usage(anyhow!(
            "-o {}: expected a .png or .raw file",
            args.out.display()
        )));
    }
    Ok((what, ext))
}

/// The backends the flags ask for, by name, in their order; `--runs` only with a GPU one.
fn backend_flags(args: &Args) -> Result<Vec<&'static str>> {
    let backends: Vec<&'static str> = super::sampler_backends(&args.backend, args.compare)?
        .into_iter()
        .map(super::SamplerBackend::name)
        .collect();
    if args.runs != 1 && backends == ["cpu"] {
        return Err(usage(anyhow!(
            "--runs {}: repeats and times the GPU backends (gpu, driver); the cpu backend \
             renders once, untimed",
            args.runs
        )));
    }
    Ok(backends)
}

/// Across levels (the LOD flags given): the full chain's description over `tex`, usage errors
/// named by flag; refused with a solid texture (`solid`).
fn lod_flags(args: &Args, solid: bool, tex: &Texture2D) -> Result<Option<LodParams>> {
    Ok(if args.lod.wanted() {
        if solid {
            return Err(usage(anyhow!(
                "--mipmap/--anisotropy and the LOD flags: sampling across levels is for image \
                 textures (not --mapping solid)"
            )));
        }
        let p = args
            .lod
            .params([tex.width, tex.height, 1], 2, SOURCE_GRADIENTS)
            .map_err(usage)?;
        Some(p)
    } else {
        None
    })
}

/// The first listed backend's frame that ran (a skipped driver gives way), as written.
pub(super) fn first_frame(
    backends: &[&str],
    mut gpu_frame: Option<op::RasterOutput>,
    mut driver_frame: Option<op::RasterOutput>,
    mut cpu_frame: Option<(cpu::Frame, Vec<u64>)>,
) -> Result<Image> {
    backends
        .iter()
        .find_map(|b| match *b {
            "gpu" => gpu_frame.take().map(gpu_image),
            "driver" => driver_frame.take().map(gpu_image),
            _ => cpu_frame.take().map(|(c, _)| Image::from_cpu(c)),
        })
        .context("no backend ran")
}

/// The image to write: [`first_frame`], its sample grid of side `ss` resolved to one pixel
/// each.
fn first_image(
    backends: &[&str],
    gpu_frame: Option<op::RasterOutput>,
    driver_frame: Option<op::RasterOutput>,
    cpu_frame: Option<(cpu::Frame, Vec<u64>)>,
    (w, h): (u32, u32),
    ss: u32,
) -> Result<Image> {
    Ok(first_frame(backends, gpu_frame, driver_frame, cpu_frame)?.resolved(w, h, ss))
}

/// What the CPU shades with: the solid texture, else the chain across levels, else the image.
fn shading<'a>(
    solid: &'a Option<Solid>,
    lod: &'a Option<LodParams>,
    cpu_chain: &'a [Texture2D],
    tex: &'a Texture2D,
    tables: &'a crate::reference::noise::NoiseTables,
) -> cpu::Shading<'a> {
    match &solid {
        Some(Solid::Noise(s)) => cpu::Shading::Noise { solid: s, tables },
        Some(Solid::Volume(v)) => cpu::Shading::Volume(v),
        None => match &lod {
            Some(lod) => cpu::Shading::Lod {
                chain: cpu_chain,
                lod,
            },
            None => cpu::Shading::Texture(Some(tex)),
        },
    }
}

impl RenderPlan {
    /// The plan before the setup: one record (and one tile) per triangle.
    fn before_setup(
        args: &Args,
        mesh_plan: MeshPlan,
        backends: &[&str],
        (w, h): (u32, u32),
        mapping: Mapping,
        format: Format,
    ) -> Self {
        RenderPlan {
            mesh: mesh_plan,
            // Before the setup: one record (and one tile) per triangle; clipping can make more,
            // culling fewer, and the second check counts them.
            records: mesh_plan.triangles,
            pairs: if backends.contains(&"gpu") {
                mesh_plan.triangles
            } else {
                0
            },
            pixels: w as u64 * h as u64,
            texture: texture_bytes(args, mapping, format),
            lod: args.lod.wanted(),
            backends: backends.iter().map(|b| b.to_string()).collect(),
            compare: args.compare,
            bump: bump_bytes(args),
            vertex_colors: false,
        }
    }
}

/// The texels of `--bump` or `--normal-map`'s map (RGBA8) from its spec or header; `None`
/// without either flag.
pub(super) fn bump_bytes(args: &Args) -> Option<u64> {
    let spec = args.bump.as_deref().or(args.normal_map.as_deref())?;
    Some(Texture2D::planned_size(spec).map_or(0, |(w, h)| {
        crate::texture::texel_bytes_of(&[w, h], Format::Rgba8)
    }))
}

/// The `--light` model (0 none, 1 Lambert), with `--uv-scale` checked beside it.
fn light_flags(args: &Args) -> Result<u32> {
    let light = match args.light.as_deref().unwrap_or("none") {
        "none" => 0,
        "lambert" => 1,
        l => return Err(usage(anyhow!("--light {l:?}: expected none or lambert"))),
    };
    if !(args.uv_scale.is_finite() && args.uv_scale != 0.0) {
        return Err(usage(anyhow!(
            "--uv-scale {}: must be finite and non-zero",
            args.uv_scale
        )));
    }
    Ok(light)
}

/// The shading parameters of the `w`x`h` frame (the wireframe set apart: its flag is read
/// after the mesh).
#[allow(clippy::too_many_arguments)]
fn raster_params(
    args: &Args,
    scene: &Scene,
    sampler: SamplerParams,
    mapping: Mapping,
    interp: Interpolation,
    light: u32,
    background: [f32; 4],
) -> RasterParams {
    let (w, h) = (scene.width, scene.height);
    let l = scene.light_dir();
    RasterParams {
        sampler,
        width: w,
        height: h,
        mapping: mapping as u32,
        interpolation: interp as u32,
        light,
        background,
        light_dir: [l[0] as f32, l[1] as f32, l[2] as f32, args.uv_scale as f32],
        ..bytemuck::Zeroable::zeroed()
    }
}

/// The mesh's records after clipping and culling, and the plan checked once more with their
/// exact count and work list.
fn setup_records(
    args: &Args,
    ctx: &CliCtx,
    gpu: Option<&crate::gpu::Gpu>,
    mesh: Mesh,
    scene: &Scene,
    backends: &[&str],
    plan: &mut RenderPlan,
) -> Result<Vec<crate::params::raster::RasterTri>> {
    // The setup's refusals (non-finite attributes by vertex, coordinates it cannot resolve by
    // triangle) name the mesh too: the OBJ parser keeps no line per vertex.
    // With the driver's pipeline in the run, every backend takes the records snapped to the
    // device's sub-pixel grid (SwiftShader's 1/16 pixel), so the frames stay comparable
    // pixel for pixel; lavapipe's 8 bits are texmap's own.
    let bits = match gpu {
        Some(g) if backends.contains(&"driver") => crate::pair::raster::oracle_sub_pixel_bits(g),
        _ => crate::params::raster::SUBPIXEL_BITS,
    };
    if bits < crate::params::raster::SUBPIXEL_BITS {
        log::info!(
            "vertices snapped to 1/{} pixel, the driver's subPixelPrecisionBits",
            1u32 << bits
        );
    }
    let tris = setup_with_bits(&mesh, scene, bits)
        .with_context(|| format!("mesh {}", args.mesh))
        .map_err(usage)?;
    log::info!(
        "{} triangles, {} records after clipping and culling",
        mesh.triangles(),
        tris.len()
    );
    drop(mesh);
    plan.records = tris.len() as u64;
    plan.pairs = if backends.contains(&"gpu") {
        op::work_pairs(&tris)
    } else {
        0
    };
    plan.check(ctx, args, gpu)?;
    Ok(tris)
}

/// A GPU backend's frame as written.
pub(super) fn gpu_image(g: op::RasterOutput) -> Image {
    Image {
        ids: g.ids,
        depth: g.depth,
        uv: g.uv,
        normal: g.normal.iter().map(|n| [n[0], n[1], n[2]]).collect(),
        color: g.color,
    }
}

/// What `texmap render` builds, counted before it is built ([`RenderPlan::estimate`]).
pub(super) struct RenderPlan {
    pub(super) mesh: MeshPlan,
    pub(super) records: u64,
    /// (record, tile) pairs of the GPU's work list (0 without the GPU backend).
    pub(super) pairs: u64,
    pub(super) pixels: u64,
    /// The texture's bytes ([`texture_bytes`]).
    pub(super) texture: TextureBytes,
    pub(super) lod: bool,
    pub(super) backends: Vec<String>,
    pub(super) compare: bool,
    /// The bump or normal map's texels (RGBA8), `None` without one ([`bump_bytes`]).
    pub(super) bump: Option<u64>,
    /// Vertex colours (a scene file's `COLOR_0`): whether the frame draws them.
    pub(super) vertex_colors: bool,
}

/// Bytes per record ([`RasterTri`](crate::params::raster::RasterTri)).
pub(super) const RECORD_BYTES: u64 = std::mem::size_of::<crate::params::raster::RasterTri>() as u64;

impl RenderPlan {
    /// Host and device bytes, from the buffers the code allocates per record, pair and pixel:
    /// - the mesh and its loading ([`MeshPlan::bytes`]), the records (host; device for the GPU
    ///   and the driver), the GPU's records image (192 bytes a record, host and device), the
    ///   work list (8 bytes a pair, host and device);
    /// - the texture on the host (and an image file's decoding, 32 bytes a pixel) and on the
    ///   device per GPU backend; across levels the CPU's and the GPU's chains (under 4/3 of
    ///   the base each, counted as 2);
    /// - GPU frame: visibility 8, ids 4, depth 4, uv 8, normal 16, colour 16 (and gradients
    ///   16 across levels) bytes a pixel on the device, the same read back;
    /// - CPU frame: visibility 8, ids 4, depth 4, uv 16, normal 24, colour 32, record 4 (and
    ///   gradients 32);
    /// - driver frame: attachments 48 bytes a pixel (colour 16, id 4, uv 8, normal 16, depth 4),
    ///   read back;
    /// - `--compare`: the CPU frame as the driver's comparisons take it (72), and one pair's
    ///   comparison at a time: 11 channels of f64 in two fields, bounds, masks (320);
    /// - writing: the image converted (36) and the PNG's samples and bytes (20);
    /// - a bump or normal map: its texels (host; device for the GPU), the mesh's copy and its
    ///   corner tangents (48 bytes a triangle) while the records are set up, and the records'
    ///   tangents (48 bytes a record: host; device for the GPU);
    /// - vertex colours: the corner colours (48 bytes a triangle) while the records' are made,
    ///   and the records' (48 bytes a record: host; device for the GPU).
    fn estimate(&self) -> crate::budget::Estimate {
        let has = |b: &str| self.backends.iter().any(|x| x == b);
        let (gpu, cpu, driver) = (has("gpu"), has("cpu"), has("driver"));
        let mul = |a: u64, b: u64| a.saturating_mul(b);
        let gpu_backends = gpu as u64 + driver as u64;
        let records = mul(self.records, RECORD_BYTES);
        let t = &self.texture;
        let tex_copies = if self.lod { 3 } else { 1 };
        let mut host = [
            self.mesh.bytes(),
            records,
            mul(self.pairs, 8),
            mul(t.texels, tex_copies),
            t.decode,
        ]
        .iter()
        .fold(0u64, |a, &b| a.saturating_add(b));
        // The GPU's records again as texels (RECORD_TEXELS of 16 bytes each), written into a
        // staging buffer in host memory, then the image.
        let texels = mul(self.records, op::RECORD_TEXELS as u64 * 16);
        if gpu {
            host = host.saturating_add(texels);
        }
        let mut device = mul(records, gpu_backends)
            .saturating_add(if gpu { texels } else { 0 })
            .saturating_add(mul(self.pairs, 8))
            .saturating_add(mul(
                mul(t.texels, gpu_backends),
                if self.lod { 2 } else { 1 },
            ));
        let mut per_pixel_host = 36 + 20;
        let mut per_pixel_device = 0;
        if gpu {
            let px = 56 + if self.lod { 16 } else { 0 };
            per_pixel_device += px;
            per_pixel_host += px;
        }
        if cpu {
            per_pixel_host += 92 + if self.lod { 32 } else { 0 };
        }
        if driver {
            per_pixel_device += 48;
            per_pixel_host += 48;
        }
        if self.compare {
            per_pixel_host += 72 + 320;
        }
        host = host.saturating_add(mul(self.pixels, per_pixel_host));
        device = device.saturating_add(mul(self.pixels, per_pixel_device));
        if let Some(map) = self.bump {
            let tangents = mul(self.records, 48);
            host = [
                map,
                self.mesh.bytes(),
                mul(self.mesh.triangles, 48),
                tangents,
            ]
            .iter()
            .fold(host, |a, &b| a.saturating_add(b));
            if gpu {
                device = device.saturating_add(map).saturating_add(tangents);
            }
        }
        if self.vertex_colors {
            let colors = crate::params::vertex_color::VertexColors::bytes(self.records);
            host = host
                .saturating_add(mul(self.mesh.triangles, 48))
                .saturating_add(colors);
            if gpu {
                device = device.saturating_add(colors);
            }
        }
        crate::budget::Estimate { host, device }
    }

    /// Checks the estimate against the host budget and the device's heap, naming the numbers.
    pub(super) fn check(
        &self,
        ctx: &CliCtx,
        args: &Args,
        gpu: Option<&crate::gpu::Gpu>,
    ) -> Result<()> {
        let what = format!(
            "render of {} ({} triangles, {} records, {} (record, tile) pairs, {} pixels, {})",
            args.mesh,
            self.mesh.triangles,
            self.records,
            self.pairs,
            self.pixels,
            self.backends.join("+")
        );
        ctx.check_memory(&what, self.estimate(), gpu)
    }
}

/// A texture's bytes before it is built.
#[derive(Clone, Copy, Default)]
pub(super) struct TextureBytes {
    /// Its texels (a 2D texture or a solid volume).
    pub(super) texels: u64,
    /// Decoding an image file: 32 bytes a pixel ([`crate::texture::open_image`]).
    pub(super) decode: u64,
}

/// The texture's bytes from its spec, an image file's header or `--dims`; 0 where the spec
/// does not parse ([`solid_texture`] and [`Texture2D::open`] then say why).
fn texture_bytes(args: &Args, mapping: Mapping, format: Format) -> TextureBytes {
    use crate::texture::texel_bytes_of;
    let Some(t) = args.texture.as_deref() else {
        return TextureBytes::default();
    };
    if t.starts_with("noise:") {
        return TextureBytes::default();
    }
    if mapping == Mapping::Solid {
        let dims = match &args.dims {
            Some(d) => parse_dims(d, 3).ok(),
            None => Some(vec![32, 32, 32]),
        };
        return TextureBytes {
            texels: dims.map_or(0, |d| texel_bytes_of(&d, format)),
            decode: 0,
        };
    }
    match Texture2D::planned_size(t) {
        Ok((w, h)) => TextureBytes {
            texels: texel_bytes_of(&[w, h], format),
            decode: if t.starts_with("procedural:") {
                0
            } else {
                texel_bytes_of(&[w, h], Format::R8).saturating_mul(32)
            },
        },
        Err(_) => TextureBytes::default(),
    }
}

/// The driver's frame (`--backend driver`, or `--compare` where the driver has the mode: else
/// `None`, the reason printed). The oracle samples the base level only: LOD modes are refused.
#[allow(clippy::too_many_arguments)]
pub(super) fn run_driver(
    g: &crate::gpu::Gpu,
    ctx: &CliCtx,
    tris: &[crate::params::raster::RasterTri],
    params: &RasterParams,
    tex: &Texture2D,
    lod: Option<&LodParams>,
    runs: u32,
    compare: bool,
) -> Result<Option<op::RasterOutput>> {
    use crate::gpu::ops::{raster_driver, OpError};
    let supported = match lod {
        Some(l) => Err(raster_driver::lod_unsupported(g, l)),
        None => raster_driver::check_supported(g, params),
    };
    match supported {
        Err(e @ OpError::DriverUnsupported { .. }) if compare => {
            outln!("driver: skipped ({e})")?;
            return Ok(None);
        }
        r => r.map_err(super::op_error)?,
    }
    let gtex = op::upload_texture(g, tex).map_err(super::op_error)?;
    let prepared = raster_driver::prepare(g, tris, params, &gtex)?;
    let mut times = (0..runs.max(1))
        .map(|_| prepared.run(g, &gtex))
        .collect::<Result<Vec<f64>, _>>()?;
    let out = prepared.read(g, times[times.len() - 1])?;
    ctx.check_validation(g)?;
    times.sort_by(f64::total_cmp);
    outln!(
        "driver: {} records, {} runs: draw median {:.2} ms (min {:.2})",
        tris.len(),
        times.len(),
        times[times.len() / 2],
        times[0]
    )?;
    Ok(Some(out))
}

/// The CPU reference's frame and visibility keys where `backends` holds the CPU's.
pub(super) fn cpu_frame(
    backends: &[&str],
    tris: &[crate::params::raster::RasterTri],
    (w, h): (u32, u32),
    params: &RasterParams,
    shading: cpu::Shading,
    bump: Option<&crate::params::bump::Bump>,
    colors: Option<&crate::params::vertex_color::VertexColors>,
) -> Result<Option<(cpu::Frame, Vec<u64>)>> {
    if !backends.contains(&"cpu") {
        return Ok(None);
    }
    let vis = cpu::visibility(tris, w, h);
    let f = match (bump, colors) {
        (b, Some(vc)) => {
            crate::reference::vertex_color::resolve(tris, &vis, params, shading, b, vc)?
        }
        (Some(b), None) => crate::reference::bump::resolve(tris, &vis, params, shading, b)?,
        (None, None) => cpu::resolve_with(tris, &vis, params, shading)?,
    };
    Ok(Some((f, vis)))
}

/// The CPU frame as the GPU ops return theirs (for the driver's comparisons).
fn cpu_output(c: &cpu::Frame, vis: &[u64]) -> op::RasterOutput {
    let f = |v: &[f64]| -> Vec<f32> { v.iter().map(|&x| x as f32).collect() };
    op::RasterOutput {
        ids: c.ids.clone(),
        depth: c.depth.clone(),
        uv: c.uv.iter().map(|v| [v[0] as f32, v[1] as f32]).collect(),
        normal: c
            .normal
            .iter()
            .map(|n| {
                let v = f(n);
                [v[0], v[1], v[2], 0.0]
            })
            .collect(),
        color: c.color.iter().map(|v| v.map(|x| x as f32)).collect(),
        grad: c.grad.iter().map(|v| v.map(|x| x as f32)).collect(),
        vis: vis.to_vec(),
        raster_ms: 0.0,
        resolve_ms: 0.0,
    }
}

/// The 3D texture of `--mapping solid`.
enum Solid {
    Noise(SolidNoise),
    Volume(Volume),
}

/// The solid texture of `--texture noise:KIND` (which needs `--mapping solid`) or, with
/// `--mapping solid`, of a volume (`--dims`); `None` for image textures.
fn solid_texture(args: &Args, mapping: Mapping, format: Format) -> Result<Option<Solid>> {
    let texture = args.texture.as_deref();
    let noise = texture.filter(|t| t.starts_with("noise:"));
    let solid = mapping == Mapping::Solid;
    if args.dims.is_some() && !(solid && noise.is_none()) {
        return Err(usage(anyhow!(
            "--dims: only for a volume texture with --mapping solid"
        )));
    }
    match (texture, noise, solid) {
        (_, Some(t), true) => Ok(Some(Solid::Noise(
            SolidNoise::parse(t)
                .with_context(|| "--texture")
                .map_err(usage)?,
        ))),
        (_, Some(t), false) => Err(usage(anyhow!(
            "--texture {t}: a noise texture is 3D: it needs --mapping solid"
        ))),
        (Some(t), None, true) => {
            let dims = match (&args.dims, t.starts_with("procedural:")) {
                (Some(d), _) => parse_dims(d, 3).context("--dims").map_err(usage)?,
                (None, true) => vec![32, 32, 32],
                (None, false) => {
                    return Err(usage(anyhow!(
                        "--texture {t}: a raw volume needs --dims WxHxD"
                    )))
                }
            };
            let size = [dims[0], dims[1], dims[2]];
            crate::texture::check_extent("--dims", &size, crate::texture::CPU_MAX_3D)
                .map_err(usage)?;
            let vol = Volume::open(t, size, format)
                .with_context(|| format!("--texture {t}"))
                .map_err(usage)?;
            Ok(Some(Solid::Volume(vol)))
        }
        (None, _, true) => Err(usage(anyhow!(
            "--mapping solid: needs a 3D texture, --texture noise:KIND or a volume"
        ))),
        (_, None, false) => Ok(None),
    }
}

/// Writes `img`'s `what` output as `.raw` or `.png` (false colour for all but colour, which
/// is sRGB-encoded when `srgb`).
pub(super) fn write(
    path: &Path,
    ext: &str,
    what: &str,
    w: u32,
    h: u32,
    img: &Image,
    srgb: bool,
) -> Result<()> {
    if ext == "raw" {
        let bytes: Vec<u8> = match what {
            "id" => bytemuck::cast_slice(&img.ids).to_vec(),
            "depth" => bytemuck::cast_slice(&img.depth).to_vec(),
            "uv" => bytemuck::cast_slice(&img.uv).to_vec(),
            "normal" => bytemuck::cast_slice(&img.normal).to_vec(),
            _ => bytemuck::cast_slice(&img.color).to_vec(),
        };
        return std::fs::write(path, bytes)
            .with_context(|| format!("cannot write {}", path.display()));
    }
    let px: Vec<[f32; 4]> = match what {
        "id" => img
            .ids
            .iter()
            .map(|&id| {
                if id == 0 {
                    return [0.0, 0.0, 0.0, 1.0];
                }
                // A hash of the id: neighbouring triangles get unrelated colours.
                let x = id.wrapping_mul(0x9e37_79b9);
                [
                    (x >> 24) as f32 / 255.0,
                    ((x >> 16) & 255) as f32 / 255.0,
                    ((x >> 8) & 255) as f32 / 255.0,
                    1.0,
                ]
            })
            .collect(),
        "depth" => {
            let (lo, hi) = img
                .depth
                .iter()
                .zip(&img.ids)
                .filter(|(_, &id)| id != 0)
                .fold((1.0f32, 0.0f32), |(a, b), (&d, _)| (a.min(d), b.max(d)));
            img.depth
                .iter()
                .zip(&img.ids)
                .map(|(&d, &id)| {
                    let g = if id == 0 || hi <= lo {
                        0.0
                    } else {
                        1.0 - 0.9 * (d - lo) / (hi - lo)
                    };
                    [g, g, g, 1.0]
                })
                .collect()
        }
        "uv" => img
            .uv
            .iter()
            .map(|v| {
                if v[0].is_nan() {
                    [0.0, 0.0, 0.0, 1.0]
                } else {
                    [v[0].rem_euclid(1.0), v[1].rem_euclid(1.0), 0.0, 1.0]
                }
            })
            .collect(),
        "normal" => img
            .normal
            .iter()
            .map(|n| {
                if n[0].is_nan() {
                    [0.0, 0.0, 0.0, 1.0]
                } else {
                    [n[0] * 0.5 + 0.5, n[1] * 0.5 + 0.5, n[2] * 0.5 + 0.5, 1.0]
                }
            })
            .collect(),
        _ => img.color.clone(),
    };
    write_png(path, w, h, &px, srgb && what == "color")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plan(bump: Option<u64>, backends: &[&str]) -> RenderPlan {
        RenderPlan {
            mesh: MeshPlan {
                vertices: 1000,
                triangles: 2000,
                load_bytes: 0,
            },
            records: 1900,
            pairs: 2100,
            pixels: 64 * 64,
            texture: TextureBytes::default(),
            lod: false,
            backends: backends.iter().map(|b| b.to_string()).collect(),
            compare: false,
            bump,
            vertex_colors: false,
        }
    }

    /// A bump map is counted: its texels, the mesh's copy and corner tangents while the records
    /// are set up, the records' tangents; on the device only for the GPU backend.
    #[test]
    fn the_estimate_counts_the_bump_map_and_the_tangents() {
        let map = 256 * 256 * 4;
        let (plain, bumped) = (plan(None, &["gpu"]), plan(Some(map), &["gpu"]));
        let (a, b) = (plain.estimate(), bumped.estimate());
        let mesh = plain.mesh.bytes();
        assert_eq!(b.host - a.host, map + mesh + 2000 * 48 + 1900 * 48);
        assert_eq!(b.device - a.device, map + 1900 * 48);
        let (a, b) = (
            plan(None, &["cpu"]).estimate(),
            plan(Some(map), &["cpu"]).estimate(),
        );
        assert_eq!(b.device, a.device);
        assert!(b.host > a.host);
    }

    /// Vertex colours are counted: the corner colours while the records' are made, the
    /// records' colours (host; device for the GPU backend).
    #[test]
    fn the_estimate_counts_the_vertex_colours() {
        let plain = plan(None, &["gpu"]);
        let coloured = RenderPlan {
            vertex_colors: true,
            ..plan(None, &["gpu"])
        };
        let (a, b) = (plain.estimate(), coloured.estimate());
        assert_eq!(b.host - a.host, 2000 * 48 + 1900 * 48);
        assert_eq!(b.device - a.device, 1900 * 48);
    }
}
