//! Scene files as plain data: glTF 2.0 (`.gltf`, `.glb`; [`gltf`]) and Wavefront
//! OBJ with its MTL materials ([`obj`]), flattened into one world-space [`Mesh`] with a
//! material index per triangle, the materials (a base colour, a texture and its sampler), and
//! the file's cameras.
//!
//! What `texmap render FILE` does with it: every material's triangles are drawn with that
//! material's texture and sampler (the visibility pass once over all records, the resolve once
//! per material; see `src/cli/render_scene.rs`), from the file's camera or, when it has none,
//! from [`SceneFile::framing`].

pub mod gltf;
pub mod obj;

use std::path::Path;

use anyhow::{bail, ensure, Result};

use crate::mesh::Mesh;
use crate::params::lod::Mipmap;
use crate::params::raster::Projection;
use crate::params::sampler::{Convention, Filter, Origin, SamplerParams, Wrap};
use crate::texture::Texture2D;

/// A scene file's drawable content.
#[derive(Debug, Clone)]
pub struct SceneFile {
    /// Every drawn triangle, in world space (node transforms applied), three vertices of its
    /// own each (glTF's flat normals need unshared vertices; the OBJ reader's sharing is kept).
    pub mesh: Mesh,
    /// The material of each triangle of [`SceneFile::mesh`], an index into
    /// [`SceneFile::materials`].
    pub material: Vec<u32>,
    /// The materials, at least one.
    pub materials: Vec<Material>,
    /// The file's cameras in world space, in the order of the nodes holding them (depth first
    /// through the default scene); empty for OBJ and for a glTF file without one.
    pub cameras: Vec<Camera>,
    /// One tangent per vertex of [`SceneFile::mesh`] (`xyz`, sign `w`) where every drawn glTF
    /// primitive has a `TANGENT` attribute (by the node's upper 3x3, a surface direction; `w` times the sign of its determinant); `None` otherwise
    /// (bump and normal maps then take MikkTSpace tangents from the uv).
    pub tangents: Option<Vec<[f32; 4]>>,
    /// One linear RGBA colour per vertex of [`SceneFile::mesh`] (glTF `COLOR_0`, alpha 1 for
    /// `VEC3`) where any drawn primitive has one, white for the vertices of those without (the
    /// identity: glTF's base colour is `baseColorFactor * baseColorTexture * COLOR_0`); `None`
    /// otherwise ([`crate::params::vertex_color`]).
    pub colors: Option<Vec<[f32; 4]>>,
}

/// A material as texmap draws it: `base_color` times the texture's sample (white without one).
#[derive(Debug, Clone)]
pub struct Material {
    /// The file's name for it (or `material N`).
    pub name: String,
    /// Linear RGBA factor (glTF `baseColorFactor`, OBJ `Kd` with alpha `d`).
    pub base_color: [f32; 4],
    /// The base-colour texture (glTF `baseColorTexture`, OBJ `map_Kd`), `rgba8-srgb` texels
    /// (both formats store colour textures in sRGB).
    pub texture: Option<Texture2D>,
    /// How the texture is sampled: the file's filter and wraps, texel centres (Vulkan's and
    /// glTF's convention), glTF's upper-left uv origin or OBJ's lower-left one.
    pub sampler: SamplerParams,
    /// The mip filter from glTF's `minFilter` ([`Mipmap::None`] for OBJ).
    pub mipmap: Mipmap,
    /// `KHR_materials_unlit`: not lit by `--light lambert`.
    pub unlit: bool,
    /// glTF's `normalTexture` (RGBA8, linear data) and its `scale`: a tangent-space normal
    /// map perturbing the shading normal ([`crate::params::bump`]).
    pub normal_texture: Option<(Texture2D, f32)>,
    /// Both faces drawn (glTF `doubleSided`, false by default there: back faces are culled);
    /// OBJ has no such flag and draws both.
    pub double_sided: bool,
}

impl Material {
    /// A white, untextured material (glTF's default material, OBJ triangles without one).
    pub fn default_named(name: &str, origin: Origin) -> Self {
        Self {
            name: name.to_string(),
            base_color: [1.0; 4],
            texture: None,
            sampler: SamplerParams::new(
                Filter::Linear,
                [Wrap::Repeat; 3],
                Convention::Center,
                origin,
            ),
            mipmap: Mipmap::None,
            unlit: false,
            normal_texture: None,
            double_sided: true,
        }
    }
}

/// A camera in world space.
#[derive(Debug, Clone, PartialEq)]
pub struct Camera {
    /// The file's name for it (or `camera N`).
    pub name: String,
    /// Its position.
    pub eye: [f64; 3],
    /// A point it looks at (one unit along its view direction, glTF's `-z`).
    pub target: [f64; 3],
    /// Its up vector (glTF's `+y`).
    pub up: [f64; 3],
    /// Perspective (vertical field of view in degrees) or orthographic (half height, glTF's
    /// `ymag`).
    pub projection: Projection,
    /// Near plane distance.
    pub near: f64,
    /// Far plane distance; `None` for glTF's infinite perspective (the render then places it
    /// beyond the scene's bounding sphere).
    pub far: Option<f64>,
    /// Width over height, where the file gives one (the render's default size follows it).
    pub aspect: Option<f64>,
}

impl Camera {
    /// The rasterizer's scene of a `width`x`height` frame seen from this camera (an infinite
    /// far plane at 100, the scene's default).
    pub fn scene(&self, width: u32, height: u32) -> crate::params::raster::Scene {
        let mut scene = crate::params::raster::Scene::new(width, height);
        scene.eye = self.eye;
        scene.target = self.target;
        scene.up = self.up;
        scene.projection = self.projection;
        scene.near = self.near;
        scene.far = self.far.unwrap_or(100.0);
        scene
    }
}

impl SceneFile {
    /// Loads `path` by its extension: `.gltf`, `.glb` or `.obj`. Errors name the file.
    pub fn load(path: &Path) -> Result<Self> {
        let scene = match extension(path).as_str() {
            "gltf" | "glb" => gltf::load(path)?,
            "obj" => obj::load(path)?,
            e => bail!(
                "{}: unknown scene file type {e:?}: expected .gltf, .glb or .obj",
                path.display()
            ),
        };
        scene.validate(path)?;
        Ok(scene)
    }

    /// What the renderer relies on: a valid mesh, one material index per triangle, each in
    /// range.
    fn validate(&self, path: &Path) -> Result<()> {
        let f = path.display();
        self.mesh
            .validate()
            .map_err(|e| anyhow::anyhow!("{f}: {e}"))?;
        ensure!(
            self.material.len() == self.mesh.triangles(),
            "{f}: {} material indices for {} triangles",
            self.material.len(),
            self.mesh.triangles()
        );
        let n = self.materials.len() as u32;
        if let Some(k) = self.material.iter().position(|&m| m >= n) {
            bail!("{f}: triangle {k}: material {} of {n}", self.material[k]);
        }
        Ok(())
    }

    /// The bounding sphere `(centre, radius)`: the centre of the positions' bounding box and
    /// the largest distance from it (radius 0 for a single point).
    pub fn bounds(&self) -> ([f64; 3], f64) {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for p in &self.mesh.positions {
            for c in 0..3 {
                lo[c] = lo[c].min(p[c] as f64);
                hi[c] = hi[c].max(p[c] as f64);
            }
        }
        let centre = [0, 1, 2].map(|c| (lo[c] + hi[c]) / 2.0);
        let r = self
            .mesh
            .positions
            .iter()
            .map(|p| {
                let d = [0, 1, 2].map(|c| p[c] as f64 - centre[c]);
                (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt()
            })
            .fold(0.0, f64::max);
        (centre, r)
    }

    /// The automatic camera for a file without one: perspective, 45 degrees vertically, up
    /// `+y` (glTF's, and most OBJ exporters'), looking at the bounding sphere's centre from
    /// the direction `(1, 1, 2)` (in front, `+z`, a little right and above), as far away as
    /// makes the sphere touch the frame's shorter side; the near and far planes just outside
    /// the sphere. `aspect` is the frame's width over its height.
    pub fn framing(&self, aspect: f64) -> Camera {
        let (c, r) = self.bounds();
        // A point or a vanishing model still gets a camera one unit away.
        let r = if r > 0.0 { r } else { 0.5 };
        let fov: f64 = 45.0;
        let half_v = (fov.to_radians() / 2.0).tan();
        // The sphere fits the narrower half-angle (horizontal when the frame is taller).
        let half = half_v * aspect.min(1.0);
        let dist = r * (1.0 + half * half).sqrt() / half;
        let d = [1.0, 1.0, 2.0].map(|x: f64| x / 6f64.sqrt());
        let eye = [0, 1, 2].map(|i| c[i] + d[i] * dist);
        Camera {
            name: "automatic framing".into(),
            eye,
            target: c,
            up: [0.0, 1.0, 0.0],
            projection: Projection::Perspective(fov),
            near: (dist - r) * 0.5,
            far: Some((dist + r) * 1.5),
            aspect: None,
        }
    }
}

/// `path`'s extension, lower case (empty when it has none).
pub fn extension(path: &Path) -> String {
    path.extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase()
}

/// Whether `spec` names a glTF file (`.gltf`, `.glb`), which only the scene path draws.
pub fn is_gltf(spec: &str) -> bool {
    matches!(extension(Path::new(spec)).as_str(), "gltf" | "glb")
}

/// The unit normal of the counter-clockwise triangle `p`, in f64; `None` for a degenerate
/// one.
pub(crate) fn face_normal(p: [[f64; 3]; 3]) -> Option<[f64; 3]> {
    let e1 = [0, 1, 2].map(|c| p[1][c] - p[0][c]);
    let e2 = [0, 1, 2].map(|c| p[2][c] - p[0][c]);
    let n = [
        e1[1] * e2[2] - e1[2] * e2[1],
        e1[2] * e2[0] - e1[0] * e2[2],
        e1[0] * e2[1] - e1[1] * e2[0],
    ];
    let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
    (len > 0.0 && len.is_finite()).then(|| n.map(|c| c / len))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn quad() -> SceneFile {
        SceneFile {
            mesh: Mesh::plane(),
            material: vec![0; 2],
            materials: vec![Material::default_named("m", Origin::UpperLeft)],
            cameras: Vec::new(),
            tangents: None,
            colors: None,
        }
    }

    /// The framing's sphere touches the frame: the angle from the view axis to the sphere's
    /// tangent is the half field of view.
    #[test]
    fn framing_fills_the_frame() {
        let s = quad();
        let (c, r) = s.bounds();
        for aspect in [1.0, 2.0, 0.5] {
            let cam = s.framing(aspect);
            let d = [0, 1, 2].map(|i| cam.eye[i] - c[i]);
            let dist = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            let half = (22.5f64.to_radians().tan() * f64::min(aspect, 1.0)).atan();
            assert!(((r / dist).asin() - half).abs() < 1e-12, "aspect {aspect}");
            assert!(cam.near > 0.0 && cam.near < dist - r);
            assert!(cam.far.unwrap() > dist + r);
        }
    }
}
