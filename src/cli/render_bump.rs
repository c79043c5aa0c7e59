//! `texmap render --bump HEIGHT.png` and `--normal-map FILE.png`: the flags checked and the
//! map loaded ([`flags`]), the mesh's MikkTSpace tangents ([`corners`]); `render.rs` and
//! `render_scene.rs` pass the result to the GPU op ([`crate::gpu::ops::raster::attach_bump`]),
//! the CPU reference ([`crate::reference::bump::resolve`]) and the checks
//! ([`crate::pair::raster::check_frame_bump`]).

use anyhow::{anyhow, Context, Result};

use super::render::Args;
use super::usage;
use crate::mesh::Mesh;
use crate::params::bump::{Bump, BumpKind};
use crate::params::raster::{Mapping, RasterTri};
use crate::scene::SceneFile;
use crate::texture::{Format, Texture2D};

/// The map the flags ask for (`None` without `--bump` or `--normal-map`), loaded as RGBA8
/// linear data, its scale checked (usage errors naming the flag and the file). The driver
/// oracle has no bump mapping: asked for by `--backend` it is refused by name; under
/// `--compare` without `--backend` it is skipped, and says so.
pub fn flags(
    args: &Args,
    mapping: Mapping,
    backends: &mut Vec<&'static str>,
) -> Result<Option<Bump>> {
    let (kind, path, scale) = match (&args.bump, &args.normal_map) {
        (None, None) => return Ok(None),
        (Some(_), Some(_)) => {
            return Err(usage(anyhow!(
                "--bump and --normal-map: one perturbation at a time (a normal map already \
                 holds the shape a height map would give)"
            )))
        }
        (Some(p), None) => (BumpKind::Height, p, args.bump_scale),
        (None, Some(p)) => (BumpKind::Normal, p, args.normal_scale),
    };
    let flag = kind.flag();
    if !(scale.is_finite() && (scale as f32).is_finite()) {
        let which = if kind == BumpKind::Height {
            "--bump-scale"
        } else {
            "--normal-scale"
        };
        return Err(usage(anyhow!("{which} {scale}: must be finite")));
    }
    if mapping != Mapping::Uv {
        return Err(usage(anyhow!(
            "{flag} {path}: needs --mapping uv (the tangent frame comes from the mesh's uv)"
        )));
    }
    no_driver(args, &format!("{flag} {path}"), backends)?;
    let map = Texture2D::open(path, Format::Rgba8)
        .with_context(|| format!("{flag} {path}"))
        .map_err(usage)?;
    let b = Bump::new(kind, scale, map, path).map_err(usage)?;
    Ok(Some(b))
}

/// The driver oracle has no bump mapping: asked for by `--backend` it is refused, naming
/// `what`; under `--compare` without `--backend` it is skipped, and says so.
fn no_driver(args: &Args, what: &str, backends: &mut Vec<&'static str>) -> Result<()> {
    if backends.contains(&"driver") {
        let why = "the driver oracle does not implement bump or normal maps";
        if args.compare && args.backend.is_empty() {
            outln!("driver: skipped ({what}: {why})")?;
            backends.retain(|b| *b != "driver");
        } else {
            return Err(usage(anyhow!(
                "{what} with --backend driver: {why}; use gpu or cpu"
            )));
        }
    }
    Ok(())
}

/// Per material of `file`, the map its passes draw with (`None`: none): `--bump` or
/// `--normal-map` for every material, else the material's glTF `normalTexture` with its
/// scale; each with the tangents of `tris` from the file's `TANGENT` attribute where every
/// primitive has one, else MikkTSpace's from the uv (a file without uv is refused by name).
pub fn scene_bumps(
    args: &Args,
    file: &SceneFile,
    tris: &[RasterTri],
    backends: &mut Vec<&'static str>,
) -> Result<Vec<Option<Bump>>> {
    let cli = flags(args, Mapping::Uv, backends)?;
    let mut out: Vec<Option<Bump>> = match &cli {
        Some(b) => vec![Some(b.clone()); file.materials.len()],
        None => file
            .materials
            .iter()
            .map(|m| {
                m.normal_texture
                    .as_ref()
                    .map(|(t, s)| {
                        let what = format!("{}: material {:?}'s normalTexture", args.mesh, m.name);
                        Bump::new(BumpKind::Normal, *s as f64, t.clone(), &what)
                    })
                    .transpose()
            })
            .collect::<Result<_>>()?,
    };
    if out.iter().all(Option::is_none) {
        return Ok(out);
    }
    if cli.is_none() {
        no_driver(args, &format!("{}: its normalTexture", args.mesh), backends)?;
    }
    let what = format!("mesh {}", args.mesh);
    log::info!(
        "{}: tangents {}",
        args.mesh,
        if file.tangents.is_some() {
            "from the file's TANGENT"
        } else {
            "by MikkTSpace from the uv"
        }
    );
    let corners = match &file.tangents {
        Some(t) => crate::tangent::from_vertices(&file.mesh, t, &what)?,
        None => crate::tangent::mikktspace(&file.mesh, &what)?,
    };
    let tangents: std::sync::Arc<[[f32; 4]]> =
        crate::tangent::record_tangents(&file.mesh, &corners, tris)?.into();
    for b in out.iter_mut().flatten() {
        b.tangents = tangents.clone();
    }
    Ok(out)
}

/// The MikkTSpace tangents of the mesh `args.mesh` names (refused, naming it, without uv).
pub fn corners(args: &Args, mesh: &Mesh) -> Result<crate::tangent::CornerTangents> {
    crate::tangent::mikktspace(mesh, &format!("mesh {}", args.mesh)).map_err(usage)
}
