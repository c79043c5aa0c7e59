//! `texmap render FILE.gltf|FILE.glb|FILE.obj`: a scene file's meshes with their materials,
//! from the file's camera or an automatic framing ([`SceneFile::framing`]).
//!
//! Several materials in one frame: every backend draws the whole scene once per material,
//! with that material's texture, sampler and lighting, and each pixel takes its colour from
//! the pass of the material its visible record belongs to, times the material's base colour.
//! The visibility of every pass is that of all records (the depth test sees every material),
//! so a pixel is sampled from its own material's texture only: no texel of one material
//! reaches another's pixels, whatever the wraps and filters. Each pass is a complete frame,
//! compared between the backends exactly as `texmap render` compares one (ids bit for bit,
//! colours within the sampler's bounds); the composition is the same selection by id on
//! every backend, and the ids are those compared bit for bit. The cost is one raster per
//! material, against no change to the shaders.

use std::path::Path;

use anyhow::{anyhow, bail, Context, Result};

use super::render::{run_driver, write, Args, Image, RenderPlan};
use super::render::{TextureBytes, RECORD_BYTES};
use super::{usage, CliCtx, Outcome};
use crate::compare::checks::CaseResult;
use crate::gpu::ops::raster as op;
use crate::gpu::Gpu;
use crate::mesh::MeshPlan;
use crate::pair::raster::white;
use crate::params::bump::Bump;
use crate::params::lod::{LodParams, Mipmap, SOURCE_GRADIENTS};
use crate::params::raster::{
    parse_vec3, setup, setup_culled, Cull, Projection, RasterParams, RasterTri, Scene,
    SUBPIXEL_BITS,
};
use crate::params::sampler::parse_border;
use crate::params::vertex_color::VertexColors;
use crate::reference::raster as cpu;
use crate::scene::{Camera, Material, SceneFile};
use crate::texture::{parse_size2, texel_bytes_of, Format, Texture2D};

/// The frame's height when `--size` is not given (its width follows a camera's aspect).
const DEFAULT_HEIGHT: u32 = 512;

/// Whether `texmap render SPEC` takes the scene path: a glTF file always; an OBJ file that
/// names an MTL library when no `--texture` is given (with one, the mesh is drawn with it, as
/// before scene files).
pub fn wanted(args: &Args) -> bool {
    let spec = args.mesh.as_str();
    if crate::scene::is_gltf(spec) {
        return true;
    }
    if args.texture.is_some() || crate::scene::extension(Path::new(spec)) != "obj" {
        return false;
    }
    // A streaming look for an `mtllib` statement (the reader proper names the lines), which
    // allocates a line at a time: the file is sized before it is read whole.
    use std::io::BufRead;
    let Ok(f) = std::fs::File::open(spec) else {
        return false;
    };
    std::io::BufReader::new(f)
        .split(b'\n')
        .map_while(Result::ok)
        .any(|l| l.trim_ascii_start().starts_with(b"mtllib"))
}

/// The flags that a scene file replaces with its own settings, refused by name when given.
fn refuse_flags(args: &Args) -> Result<()> {
    let f = &args.mesh;
    let no = |flag: &str, why: &str| Err(usage(anyhow!("{flag} with the scene file {f}: {why}")));
    if args.texture.is_some() {
        return no("--texture", "its materials bring their own textures");
    }
    if args.mapping != "uv" {
        return no(
            "--mapping",
            "its materials map their textures by the file's uv",
        );
    }
    if args.lod.wanted() {
        return no(
            "--mipmap and the LOD flags",
            "each material's sampler (glTF's minFilter) chooses its mip filter",
        );
    }
    if args.wireframe.is_some() {
        return no(
            "--wireframe",
            "not drawn over scene files (each material's pass would tint it)",
        );
    }
    Ok(())
}

/// The camera: `--camera N`, else the file's first, else the automatic framing; then the
/// explicit `--eye`, `--target`, `--up`, `--projection`, `--near` and `--far` override its
/// own.
fn camera(args: &Args, file: &SceneFile, aspect: f64) -> Result<Camera> {
    let f = &args.mesh;
    let mut cam = match (args.camera, file.cameras.len()) {
        (Some(n), 0) => {
            return Err(usage(anyhow!(
                "--camera {n}: {f} has no camera (the automatic framing is the default)"
            )))
        }
        (Some(n), c) if n as usize >= c => {
            return Err(usage(anyhow!(
                "--camera {n}: {f} has {c} camera{} (0 to {})",
                if c == 1 { "" } else { "s" },
                c - 1
            )))
        }
        (Some(n), _) => file.cameras[n as usize].clone(),
        (None, 0) => file.framing(aspect),
        (None, _) => file.cameras[0].clone(),
    };
    if let Some(e) = &args.eye {
        cam.eye = parse_vec3(e, "--eye").map_err(usage)?;
    }
    if let Some(t) = &args.target {
        cam.target = parse_vec3(t, "--target").map_err(usage)?;
    }
    if let Some(u) = &args.up {
        cam.up = parse_vec3(u, "--up").map_err(usage)?;
    }
    if let Some(p) = &args.projection {
        cam.projection = p
            .parse::<Projection>()
            .context("--projection")
            .map_err(usage)?;
        if cam.projection == Projection::Screen {
            return Err(usage(anyhow!(
                "--projection screen with the scene file {f}: a scene has a camera"
            )));
        }
    }
    let automatic = args.camera.is_none() && file.cameras.is_empty();
    if automatic && (args.eye.is_some() || args.target.is_some()) {
        // The framing's planes hug the sphere from its own eye: from another eye they follow
        // the new distance (an eye inside the sphere gets a near plane of r/1000).
        let (c, r) = file.bounds();
        let d = (0..3)
            .map(|i| (cam.eye[i] - c[i]).powi(2))
            .sum::<f64>()
            .sqrt();
        cam.near = if d > r {
            (d - r) * 0.5
        } else {
            r.max(1e-6) * 1e-3
        };
        cam.far = Some((d + r) * 1.5);
    }
    if let Some(n) = args.near {
        cam.near = n;
    }
    if let Some(fa) = args.far {
        cam.far = Some(fa);
    }
    if cam.far.is_none() {
        // glTF's infinite perspective: just beyond the scene's bounding sphere.
        let (c, r) = file.bounds();
        let d = (0..3)
            .map(|i| (cam.eye[i] - c[i]).powi(2))
            .sum::<f64>()
            .sqrt();
        cam.far = Some(((d + r) * 1.5).max(cam.near * 10.0));
    }
    Ok(cam)
}

/// Runs `texmap render` on a scene file.
pub fn run(args: &Args, ctx: &CliCtx) -> Result<Outcome> {
    refuse_flags(args)?;
    let path = Path::new(&args.mesh);
    // A file's problems are its own (exit 1); the flags' are usage (exit 2).
    ctx.check_memory(
        &format!("loading {}", args.mesh),
        crate::budget::Estimate::host(load_bytes(path)),
        None,
    )?;
    let file = SceneFile::load(path)?;
    let frame = frame(args, &file)?;
    let (gpu, mut backends) = devices(args, ctx, &frame)?;
    let tris = records(args, ctx, &file, &frame, gpu.as_ref(), &backends)?;
    // Bump and normal maps: --bump/--normal-map for every material, else each material's own
    // normalTexture; tangents from the file's TANGENT or MikkTSpace.
    let bumps = super::render_bump::scene_bumps(args, &file, &tris, &mut backends)?;
    let colors = scene_colors(args, &file, &tris, &mut backends)?;
    let run = Passes {
        args,
        ctx,
        file: &file,
        frame: &frame,
        gpu: gpu.as_ref(),
        backends: &backends,
        tris: &tris,
        bumps: &bumps,
        colors: colors.as_ref(),
    };
    let (composite, passes, outcome) = run.all()?;
    let (w, h, ss) = (frame.w, frame.h, frame.ss);
    let image = composite.context("no pass ran")?.resolved(w, h, ss);
    outln!(
        "{}: {} triangles, {} materials ({} drawn), camera {:?}",
        args.mesh,
        file.mesh.triangles(),
        file.materials.len(),
        passes,
        frame.cam.name
    )?;
    // The textures are sRGB, so is the written image.
    let (iw, ih) = (frame.iw, frame.ih);
    write(&args.out, &frame.ext, &args.what, iw, ih, &image, true)?;
    outln!("wrote {}", args.out.display())?;
    Ok(outcome)
}

/// The frame a scene is drawn into, from the flags and the file's cameras.
struct Frame {
    /// The supersampling factor per axis (1, 2 or 4 for `--samples` 1, 4 or 16).
    ss: u32,
    /// The written file's extension (`png` or `raw`).
    ext: String,
    /// The written image's size.
    iw: u32,
    ih: u32,
    /// The drawn (supersampled) frame's size.
    w: u32,
    h: u32,
    cam: Camera,
    scene: Scene,
    /// `RasterParams::light` for lit materials.
    light: u32,
    background: [f32; 4],
}

/// The flag checks and the camera, in the order `texmap render` reports them.
fn frame(args: &Args, file: &SceneFile) -> Result<Frame> {
    let ss = match args.samples {
        1 => 1,
        4 => 2,
        16 => 4,
        n => return Err(usage(anyhow!("--samples {n}: expected 1, 4 or 16"))),
    };
    let what = args.what.as_str();
    if !matches!(what, "color" | "id" | "depth" | "uv" | "normal") {
        return Err(usage(anyhow!(
            "--output {what:?}: expected color, id, depth, uv or normal"
        )));
    }
    if ss > 1 && what != "color" {
        return Err(usage(anyhow!(
            "--samples {}: only for --output color",
            args.samples
        )));
    }
    let ext = crate::scene::extension(&args.out);
    if !matches!(ext.as_str(), "png" | "raw") {
        return Err(usage(anyhow!(
            "-o {}: expected a .png or .raw file",
            args.out.display()
        )));
    }
    // The frame: --size, else 512 high and as wide as the chosen camera's aspect says.
    let pick = args.camera.map_or(0, |n| n as usize);
    let (iw, ih) = match &args.size {
        Some(s) => parse_size2(s).context("--size").map_err(usage)?,
        None => {
            let a = file.cameras.get(pick).and_then(|c| c.aspect).unwrap_or(1.0);
            let w = (DEFAULT_HEIGHT as f64 * a).round().clamp(1.0, 4096.0) as u32;
            (w, DEFAULT_HEIGHT)
        }
    };
    let (w, h) = (iw.saturating_mul(ss), ih.saturating_mul(ss));
    let cam = camera(args, file, iw as f64 / ih as f64)?;
    log::info!(
        "{}: camera {:?}: eye {:?}, target {:?}, up {:?}, {:?}, near {}, far {:?}",
        args.mesh,
        cam.name,
        cam.eye,
        cam.target,
        cam.up,
        cam.projection,
        cam.near,
        cam.far
    );
    let mut scene = cam.scene(w, h);
    scene.supersample = ss;
    scene.cull = args.cull.parse::<Cull>().context("--cull").map_err(usage)?;
    scene
        .validate()
        .with_context(|| format!("the camera {:?} of {}", cam.name, args.mesh))
        .map_err(usage)?;
    let light = match args.light.as_deref().unwrap_or("lambert") {
        "none" => 0,
        "lambert" => 1,
        l => return Err(usage(anyhow!("--light {l:?}: expected none or lambert"))),
    };
    let background = parse_border(&args.background)
        .context("--background")
        .map_err(usage)?;
    Ok(Frame {
        ss,
        ext,
        iw,
        ih,
        w,
        h,
        cam,
        scene,
        light,
        background,
    })
}

/// The backends that run and the device when one of them needs it, with the device's limit
/// on a colour buffer checked.
fn devices(args: &Args, ctx: &CliCtx, f: &Frame) -> Result<(Option<Gpu>, Vec<&'static str>)> {
    let backends: Vec<&str> = super::sampler_backends(&args.backend, args.compare)?
        .into_iter()
        .map(super::SamplerBackend::name)
        .collect();
    if args.runs != 1 {
        return Err(usage(anyhow!(
            "--runs {}: timing is for single-texture renders (a scene renders once per \
             material)",
            args.runs
        )));
    }
    let gpu = if backends.contains(&"gpu") || backends.contains(&"driver") {
        Some(ctx.gpu()?)
    } else {
        None
    };
    if let (Some(g), true) = (&gpu, backends.contains(&"gpu")) {
        // The device's limits first (bad usage), then the budget, as `texmap render`.
        let (w, h) = (f.w, f.h);
        let limit = g.info().max_storage_buffer_range as u64;
        let bytes = w as u64 * h as u64 * 16;
        if bytes > limit {
            return Err(usage(anyhow!(
                "--size {w}x{h}: {} MiB per colour buffer exceeds {}'s maxStorageBufferRange \
                 ({} MiB)",
                bytes >> 20,
                g.info().name,
                limit >> 20
            )));
        }
    }
    Ok((gpu, backends))
}

/// The setup's records, then the memory plan checked against the budget and the device's
/// limit on the record buffer.
fn records(
    args: &Args,
    ctx: &CliCtx,
    file: &SceneFile,
    f: &Frame,
    gpu: Option<&Gpu>,
    backends: &[&str],
) -> Result<Vec<RasterTri>> {
    let tris = scene_setup(file, &f.scene, args)
        .with_context(|| format!("mesh {}", args.mesh))
        .map_err(usage)?;
    log::info!(
        "{}: {} triangles, {} materials, {} records after clipping and culling",
        args.mesh,
        file.mesh.triangles(),
        file.materials.len(),
        tris.len()
    );
    // Sized as one pass at a time (the composite is one more frame) with the largest texture
    // of any material, twice for the GPU's and the CPU's mip chains.
    let texels = file
        .materials
        .iter()
        .filter_map(|m| m.texture.as_ref())
        .map(|t| texel_bytes_of(&[t.width, t.height], Format::Rgba8Srgb))
        .max()
        .unwrap_or(0);
    let plan = RenderPlan {
        mesh: MeshPlan {
            vertices: file.mesh.positions.len() as u64,
            triangles: file.mesh.triangles() as u64,
            load_bytes: 0,
        },
        records: tris.len() as u64,
        pairs: if backends.contains(&"gpu") {
            op::work_pairs(&tris)
        } else {
            0
        },
        pixels: f.w as u64 * f.h as u64 * 2,
        texture: TextureBytes { texels, decode: 0 },
        lod: file.materials.iter().any(|m| m.mipmap != Mipmap::None),
        backends: backends.iter().map(|b| b.to_string()).collect(),
        compare: args.compare,
        // The flags' map, else every material's normalTexture (all are held at once; they
        // share one set of tangents).
        bump: super::render::bump_bytes(args).or_else(|| {
            let normal = file
                .materials
                .iter()
                .filter_map(|m| m.normal_texture.as_ref());
            normal
                .map(|(t, _)| texel_bytes_of(&[t.width, t.height], Format::Rgba8))
                .reduce(u64::saturating_add)
        }),
        vertex_colors: file.colors.is_some(),
    };
    plan.check(ctx, args, gpu)?;
    if let Some(g) = gpu {
        let limit = g.info().max_storage_buffer_range as u64;
        let bytes = (tris.len() as u64).saturating_mul(RECORD_BYTES);
        if bytes > limit {
            return Err(usage(anyhow!(
                "{}: {} records need {} bytes, over {}'s maxStorageBufferRange ({limit}); use \
                 --backend cpu",
                args.mesh,
                tris.len(),
                bytes,
                g.info().name
            )));
        }
    }
    Ok(tris)
}

/// What every material's pass shares: the flags, the frame, the backends and the records
/// with their attachments.
struct Passes<'a> {
    args: &'a Args,
    ctx: &'a CliCtx,
    file: &'a SceneFile,
    frame: &'a Frame,
    gpu: Option<&'a Gpu>,
    backends: &'a [&'static str],
    tris: &'a [RasterTri],
    /// Each material's bump or normal map (indexed by material; shorter when none has one).
    bumps: &'a [Option<Bump>],
    colors: Option<&'a VertexColors>,
}

impl Passes<'_> {
    /// One pass per material that a record has, composed by record id: the composite (not
    /// yet resolved), the number of passes drawn and the verdicts' outcome.
    fn all(&self) -> Result<(Option<Image>, usize, Outcome)> {
        let file = self.file;
        // The material of each record's pixels: record ids are mesh triangles + 1.
        let material_of_id = |id: u32| file.material[(id - 1) as usize] as usize;
        let used: Vec<bool> = {
            let mut u = vec![false; file.materials.len()];
            for t in self.tris {
                u[file.material[t.id as usize] as usize] = true;
            }
            u
        };
        let mut composite: Option<Image> = None;
        let mut outcome = Outcome::Success;
        let mut passes = 0;
        let any = used.iter().any(|&u| u);
        for (mi, mat) in file.materials.iter().enumerate() {
            // A material no record has draws no pixel (material 0 still runs when none is
            // used: the background).
            if !used[mi] && (any || mi > 0) {
                continue;
            }
            passes += 1;
            let (pass, image) = self.one(mi, mat)?;
            if pass == Outcome::Failure {
                outcome = Outcome::Failure;
            }
            let target = composite.get_or_insert_with(|| Image {
                ids: image.ids.clone(),
                depth: image.depth.clone(),
                uv: image.uv.clone(),
                normal: image.normal.clone(),
                color: image.color.clone(),
            });
            // This material's pixels, times its base colour (the others keep theirs).
            let k = mat.base_color;
            for (i, &id) in image.ids.iter().enumerate() {
                if id != 0 && material_of_id(id) == mi {
                    let c = image.color[i];
                    target.color[i] = [c[0] * k[0], c[1] * k[1], c[2] * k[2], c[3] * k[3]];
                }
            }
        }
        Ok((composite, passes, outcome))
    }

    /// Material `mi`'s pass on every backend with its verdicts, and the frame of the first
    /// listed backend that ran, as `texmap render` writes.
    fn one(&self, mi: usize, mat: &Material) -> Result<(Outcome, Image)> {
        let (args, f, backends, tris) = (self.args, self.frame, self.backends, self.tris);
        let label = format!("material {mi} ({})", mat.name);
        let white_tex = white();
        let tex = mat.texture.as_ref().unwrap_or(&white_tex);
        let l = f.scene.light_dir();
        let params = RasterParams {
            sampler: mat.sampler,
            width: f.w,
            height: f.h,
            mapping: crate::params::raster::Mapping::Uv as u32,
            interpolation: crate::params::raster::Interpolation::Perspective as u32,
            light: if mat.unlit { 0 } else { f.light },
            background: f.background,
            light_dir: [l[0] as f32, l[1] as f32, l[2] as f32, 1.0],
            ..bytemuck::Zeroable::zeroed()
        };
        let lod = (mat.mipmap != Mipmap::None && mat.texture.is_some()).then(|| {
            let levels = 32 - tex.width.max(tex.height).leading_zeros();
            LodParams::new(mat.mipmap, levels, SOURCE_GRADIENTS)
        });
        let cpu_chain = match &lod {
            Some(l) => crate::reference::lod::chain(tex, l.levels)?,
            None => Vec::new(),
        };
        let shading = match &lod {
            Some(lod) => cpu::Shading::Lod {
                chain: &cpu_chain,
                lod,
            },
            None => cpu::Shading::Texture(Some(tex)),
        };
        let bump = self.bumps.get(mi).and_then(|b| b.as_ref());
        let gpu_frame = match self.gpu {
            Some(g) if backends.contains(&"gpu") => Some(self.gpu_pass(
                g,
                &label,
                &params,
                tex,
                lod.as_ref(),
                &cpu_chain,
                shading,
                bump,
            )?),
            _ => None,
        };
        let cpu_frame = super::render::cpu_frame(
            backends,
            tris,
            (f.w, f.h),
            &params,
            shading,
            bump,
            self.colors,
        )?;
        let driver_frame = match self.gpu {
            Some(g) if backends.contains(&"driver") => {
                outln!("{label}:")?;
                run_driver(
                    g,
                    self.ctx,
                    tris,
                    &params,
                    tex,
                    lod.as_ref(),
                    1,
                    args.compare,
                )?
            }
            _ => None,
        };
        let pass = super::render::verdicts(
            &format!("{label}: "),
            self.gpu,
            tris,
            &params,
            tex,
            shading,
            bump,
            self.colors,
            gpu_frame.as_ref(),
            cpu_frame.as_ref(),
            driver_frame.as_ref(),
        )?;
        // The first listed backend's frame that ran, as `texmap render` writes.
        let image = super::render::first_frame(backends, gpu_frame, driver_frame, cpu_frame)?;
        Ok((pass, image))
    }

    /// The GPU's frame of one material: its texture (with the mip chain checked against the
    /// reference's first) and the records' attachments uploaded, drawn and read back.
    #[allow(clippy::too_many_arguments)]
    fn gpu_pass(
        &self,
        g: &Gpu,
        label: &str,
        params: &RasterParams,
        tex: &Texture2D,
        lod: Option<&LodParams>,
        cpu_chain: &[Texture2D],
        shading: cpu::Shading,
        bump: Option<&Bump>,
    ) -> Result<op::RasterOutput> {
        let tris = self.tris;
        let mut gtex = match lod {
            Some(l) => {
                let mut r = CaseResult::new();
                let chain = crate::pair::raster::lod_chain(&mut r, g, tex, cpu_chain)?;
                for chk in &r.checks {
                    outln!("{label}: gpu: {}", chk.comparison)?;
                    if !chk.comparison.passed {
                        bail!("{label}: the GPU's mip chain differs from the reference's");
                    }
                }
                op::upload_texture_lod(g, &chain, l).map_err(super::op_error)?
            }
            None => crate::pair::raster::upload_shading(g, shading).map_err(super::classify)?,
        };
        if let Some(b) = bump {
            op::attach_bump(g, &mut gtex, b).map_err(super::op_error)?;
        }
        if let Some(vc) = self.colors {
            op::attach_vertex_colors(g, &mut gtex, vc).map_err(super::op_error)?;
        }
        let prepared = op::prepare(g, tris, params, &gtex)?;
        let (raster_ms, resolve_ms) = prepared.run(g, &gtex)?;
        let out = prepared.read(g, raster_ms, resolve_ms)?;
        self.ctx.check_validation(g)?;
        outln!(
            "{label}: gpu: {} records, raster {:.2} ms, resolve {:.2} ms",
            tris.len(),
            out.raster_ms,
            out.resolve_ms
        )?;
        Ok(out)
    }
}

/// The records' vertex colours where the file has `COLOR_0` (`None` otherwise). The driver
/// oracle does not draw them: asked for by `--backend driver` it is refused by name; under
/// `--compare` without `--backend` it is skipped, and says so.
fn scene_colors(
    args: &Args,
    file: &SceneFile,
    tris: &[crate::params::raster::RasterTri],
    backends: &mut Vec<&'static str>,
) -> Result<Option<crate::params::vertex_color::VertexColors>> {
    let Some(per_vertex) = &file.colors else {
        return Ok(None);
    };
    if backends.contains(&"driver") {
        let why = "the driver oracle does not implement vertex colours";
        if args.compare && args.backend.is_empty() {
            outln!("driver: skipped ({}: its COLOR_0: {why})", args.mesh)?;
            backends.retain(|b| *b != "driver");
        } else {
            return Err(usage(anyhow!(
                "{}: its COLOR_0 with --backend driver: {why}; use gpu or cpu",
                args.mesh
            )));
        }
    }
    let what = format!("mesh {}", args.mesh);
    crate::params::vertex_color::VertexColors::for_records(&file.mesh, per_vertex, tris, &what)
        .map(Some)
}

/// The host bytes loading `path` takes, counted from sizes on disk and image headers before
/// anything is decoded, so that a file is refused before it is read: an OBJ as `texmap render`
/// counts one ([`crate::mesh::plan`]); a glTF file, its buffers and its external images three
/// times (the file, the crate's copies, the mesh built from them) and each external image's
/// texels three times (decoded, converted, uploaded). Images inside a `.glb` or a `data:` URI
/// are counted at their encoded size only (their headers are inside the buffers).
fn load_bytes(path: &Path) -> u64 {
    let on_disk = |p: &Path| std::fs::metadata(p).map_or(0, |m| m.len());
    let ext = crate::scene::extension(path);
    if ext == "obj" {
        return crate::mesh::plan(&path.display().to_string()).map_or(on_disk(path), |p| p.bytes());
    }
    let mut bytes = on_disk(path);
    if ext == "gltf" {
        // The JSON is read once here to name its external files (it is a fraction of the load).
        let dir = path.parent().unwrap_or(Path::new(""));
        let json: Option<serde_json::Value> = std::fs::read(path)
            .ok()
            .and_then(|b| serde_json::from_slice(&b).ok());
        let uris = |key: &str| -> Vec<std::path::PathBuf> {
            json.as_ref()
                .and_then(|j| j.get(key))
                .and_then(|v| v.as_array())
                .map(|a| {
                    a.iter()
                        .filter_map(|e| e.get("uri").and_then(|u| u.as_str()))
                        .filter(|u| !u.starts_with("data:"))
                        .map(|u| dir.join(u))
                        .collect()
                })
                .unwrap_or_default()
        };
        for b in uris("buffers") {
            bytes = bytes.saturating_add(on_disk(&b));
        }
        for i in uris("images") {
            let texels = crate::texture::Texture2D::planned_size(&i.display().to_string())
                .map_or(0, |(w, h)| texel_bytes_of(&[w, h], Format::Rgba8Srgb));
            bytes = bytes
                .saturating_add(on_disk(&i))
                .saturating_add(texels.saturating_mul(3));
        }
    }
    bytes.saturating_mul(3)
}

/// The records of `file` under `scene`: with `--cull none` (the default) each triangle's
/// material decides, as glTF says (a single-sided material's back faces are culled, a
/// `doubleSided` one's and OBJ's are drawn); `--cull back` or `front` applies to every
/// triangle.
fn scene_setup(file: &SceneFile, scene: &Scene, args: &Args) -> Result<Vec<RasterTri>> {
    let single = |m: &u32| !file.materials[*m as usize].double_sided;
    if scene.cull != Cull::None || !file.material.iter().any(single) {
        return setup(&file.mesh, scene);
    }
    let cull_of: Vec<Cull> = file
        .material
        .iter()
        .map(|m| if single(m) { Cull::Back } else { Cull::None })
        .collect();
    log::info!(
        "{}: back faces of single-sided materials culled ({} of {} triangles)",
        args.mesh,
        cull_of.iter().filter(|c| **c == Cull::Back).count(),
        cull_of.len()
    );
    setup_culled(&file.mesh, scene, SUBPIXEL_BITS, &cull_of)
}
