//! Parameters of the rasterizer (`shaders/raster.comp`, `shaders/raster_resolve.comp`,
//! `src/reference/raster.rs`) and the triangle setup both backends share.
//!
//! # Where the numbers come from
//!
//! The host projects every vertex once, in f64 ([`setup`]): look-at camera, projection to
//! homogeneous clip space, clipping against the near and far planes and a guard band
//! ([`GUARD_PX`] pixels around the screen), the division by `w`, and the viewport. The screen
//! position is then snapped to 1/256 pixel ([`SUBPIXEL_BITS`]) by round-to-nearest-even, as
//! lavapipe does. Both backends receive the same [`RasterTri`] records, so coverage (integer
//! edge functions, the top-left rule) and the depth (a plane equation evaluated in correctly
//! rounded f32 steps) are the same integers and the same floats on both: ids, coverage and
//! depth agree bit for bit by construction. Attributes are interpolated from the same edge
//! functions in f32 on the GPU and in f64 on the CPU, and held to [`INTERP_ULPS`].
//!
//! # Framebuffer conventions
//!
//! Pixel `(px, py)`, row 0 at the top, has its centre at `(px + 0.5, py + 0.5)`; fixed-point
//! positions are `round_half_even(x * 256)`, y down. A triangle is stored with positive area
//! `(x1 - x0)(y2 - y0) - (y1 - y0)(x2 - x0) > 0` (y down); edge `a -> b` covers centre `p` when
//! `E(p) = (bx - ax)(py - ay) - (by - ay)(px - ax) > 0`, or `E(p) = 0` on a top edge
//! (`dy = 0, dx > 0`) or a left edge (`dy < 0`). Front faces are counter-clockwise as the viewer
//! sees them (negative area in y-down coordinates before the record is reoriented).

use anyhow::{bail, ensure, Context, Result};
use bytemuck::{Pod, Zeroable};

use super::noise::{NoiseKind, NoiseParams};
use super::sampler::SamplerParams;
use crate::mesh::Mesh;

/// Sub-pixel bits of the snapped positions (lavapipe's `subPixelPrecisionBits`).
pub const SUBPIXEL_BITS: u32 = 8;
/// One pixel in fixed-point units.
pub const ONE: i64 = 1 << SUBPIXEL_BITS;
/// Largest output side: with the guard band, every fixed-point position, pixel centre and
/// difference of the two stays below 2^24 in magnitude (exact in f32) and every edge function
/// below 2^50 (exact in i64 and f64).
pub const MAX_SIZE: u32 = 16384;
/// Guard band: triangles are clipped to `[-GUARD_PX, size + GUARD_PX]` pixels per axis.
pub const GUARD_PX: f64 = 16384.0;
/// Error bound of the GPU's f32 attribute interpolation, in units of `u = 2^-24` times the
/// largest magnitude of the attribute at the three vertices. Per barycentric weight: the edge
/// function and the area converted to f32 (1 rounding each) and divided (2.5 ulp = 5u in
/// Vulkan): 7u; perspective adds the product by `1/w` (1u), the sum of three positive terms
/// (2u) and the normalising division (5u): 15u per weight. The sum of three weighted values
/// adds 3u (products and sums) relative to `sum w_i |a_i| <= max |a_i|`. 18u, rounded up to 20
/// for second-order terms; a fused multiply-add only removes roundings.
pub const INTERP_ULPS: f64 = 20.0;
/// Error bound of the GPU's f32 gradient of an interpolated attribute (`sum dB_i f_i`, the
/// weights' screen-space derivatives `dB_i`), in units of `u` times `sum M_i |f_i|`, `M_i` the
/// magnitude `dB_i` rounds against (`|db_i|` affine; `(|q_i db_i| + B_i sum_j |q_j db_j|) / s`
/// perspective). `db_i = (edge coefficient * 256) / area`: the area to f32 (1u), the division
/// (2.5 ulp = 5u): 6u. Perspective: `q_i db_i` (7u), `ds = sum q_j db_j` (9u of its terms'
/// magnitude), `B_i` (15u, [`INTERP_ULPS`]), `B_i ds` (25u), the difference (26u), `s` (10u)
/// and the division (5u): 41u of `M_i`. The weighted sum adds 3u: 44u, rounded up to 64 for
/// second-order terms.
pub const GRAD_ULPS: f64 = 64.0;

/// How the camera projects.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Projection {
    /// Pinhole camera, vertical field of view in degrees.
    Perspective(f64),
    /// Orthographic, half the view's height in world units.
    Ortho(f64),
    /// Positions are the image's pixels already (`x` right, `y` down, `z` the depth in [0, 1],
    /// supersampled or not); no camera.
    Screen,
}

impl std::str::FromStr for Projection {
    type Err = anyhow::Error;
    fn from_str(s: &str) -> Result<Self> {
        let (name, arg) = match s.split_once(':') {
            Some((n, a)) => (n, Some(a)),
            None => (s, None),
        };
        let num = |def: f64| -> Result<f64> {
            match arg {
                None => Ok(def),
                Some(a) => a
                    .trim()
                    .parse::<f64>()
                    .map_err(|_| anyhow::anyhow!("--projection {s:?}: {a:?} is not a number")),
            }
        };
        let p = match name {
            "perspective" => Projection::Perspective(num(45.0)?),
            "ortho" => Projection::Ortho(num(1.5)?),
            "screen" if arg.is_none() => Projection::Screen,
            _ => bail!("--projection {s:?}: expected perspective[:FOV], ortho[:HALF] or screen"),
        };
        match p {
            Projection::Perspective(f) => ensure!(
                f.is_finite() && f > 0.0 && f < 180.0,
                "--projection {s:?}: the field of view must lie in (0, 180) degrees"
            ),
            Projection::Ortho(h) => ensure!(
                h.is_finite() && h > 0.0,
                "--projection {s:?}: the half height must be positive"
            ),
            Projection::Screen => {}
        }
        Ok(p)
    }
}

/// Which faces are dropped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Cull {
    /// None.
    None,
    /// Back faces (clockwise as the viewer sees them).
    Back,
    /// Front faces.
    Front,
}

impl std::str::FromStr for Cull {
    type Err = anyhow::Error;
    fn from_str(s: &str) -> Result<Self> {
        Ok(match s {
            "none" => Cull::None,
            "back" => Cull::Back,
            "front" => Cull::Front,
            _ => bail!("--cull {s:?}: expected none, back or front"),
        })
    }
}

/// How `(u, v)` is computed per pixel.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mapping {
    /// The mesh's interpolated texture coordinates.
    Uv = 0,
    /// The seed's sphere: `u = phi / 2pi` (phi wrapped into [0, 2pi)), `v = (pi - theta) / pi`,
    /// from the interpolated object-space position.
    Sphere = 1,
    /// Cylinder around `z`: `u = phi / 2pi`, `v = (z + 1) / 2`.
    Cylinder = 2,
    /// Planar along `z`: `u = (x + 1) / 2`, `v = (y + 1) / 2`.
    Planar = 3,
    /// Solid texturing: the object-space position times the uv scale is the texture
    /// coordinate of a 3D texture ([`SolidNoise`]); the uv output holds its `x` and `y`.
    Solid = 4,
}

impl std::str::FromStr for Mapping {
    type Err = anyhow::Error;
    fn from_str(s: &str) -> Result<Self> {
        Ok(match s {
            "uv" => Mapping::Uv,
            "sphere" => Mapping::Sphere,
            "cylinder" => Mapping::Cylinder,
            "planar" => Mapping::Planar,
            "solid" => Mapping::Solid,
            _ => bail!("--mapping {s:?}: expected uv, sphere, cylinder, planar or solid"),
        })
    }
}

/// Attribute interpolation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Interpolation {
    /// Perspective-correct: `f = sum(b_i f_i / w_i) / sum(b_i / w_i)`.
    Perspective = 0,
    /// The seed's screen-linear interpolation: `f = sum(b_i f_i)`.
    Affine = 1,
}

impl std::str::FromStr for Interpolation {
    type Err = anyhow::Error;
    fn from_str(s: &str) -> Result<Self> {
        Ok(match s {
            "perspective" => Interpolation::Perspective,
            "affine" => Interpolation::Affine,
            _ => bail!("--interpolation {s:?}: expected perspective or affine"),
        })
    }
}

/// The camera and the screen: what [`setup`] needs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Scene {
    /// Output width in pixels.
    pub width: u32,
    /// Output height in pixels.
    pub height: u32,
    /// Eye position.
    pub eye: [f64; 3],
    /// Look-at target.
    pub target: [f64; 3],
    /// Up vector.
    pub up: [f64; 3],
    /// Projection.
    pub projection: Projection,
    /// Near plane distance (perspective, ortho).
    pub near: f64,
    /// Far plane distance.
    pub far: f64,
    /// Face culling.
    pub cull: Cull,
    /// Supersampling per axis (1, 2 or 4): `width` and `height` are then the sample grid's,
    /// `supersample` times the image's, and positions are snapped to 1/256 of an image pixel
    /// (the sample grid's pixel centres are the regular grid of sample points in each pixel).
    pub supersample: u32,
}

impl Scene {
    /// The defaults: eye `(-3, 0, 0)`, target the origin, up `+z`, perspective 45
    /// degrees, near 0.05, far 100, no culling.
    pub fn new(width: u32, height: u32) -> Self {
        Self {
            width,
            height,
            eye: [-3.0, 0.0, 0.0],
            target: [0.0; 3],
            up: [0.0, 0.0, 1.0],
            projection: Projection::Perspective(45.0),
            near: 0.05,
            far: 100.0,
            cull: Cull::None,
            supersample: 1,
        }
    }

    /// The camera frame `(r, u, f)`: `f = normalize(target - eye)`, `r = normalize(f x up)`,
    /// `u = r x f`.
    pub fn frame(&self) -> Result<[[f64; 3]; 3]> {
        let d = sub(self.target, self.eye);
        ensure!(
            d.iter().all(|c| c.is_finite()),
            "the eye {:?} and the target {:?} are too far apart: their difference overflows f64",
            self.eye,
            self.target
        );
        let d = pow2_rescaled(d);
        ensure!(
            norm(d) > 0.0,
            "the eye {:?} equals the target {:?}",
            self.eye,
            self.target
        );
        let f = scale(d, 1.0 / norm(d));
        let up = pow2_rescaled(self.up);
        ensure!(
            norm(up) > 0.0 && up.iter().all(|c| c.is_finite()),
            "the up vector {:?} is zero or not finite",
            self.up
        );
        let r = cross(f, up);
        ensure!(
            norm(r) > 1e-9 * norm(up),
            "the up vector {:?} is parallel to the view direction",
            self.up
        );
        let r = scale(r, 1.0 / norm(r));
        Ok([r, cross(r, f), f])
    }

    /// Checks sizes, planes and the camera.
    pub fn validate(&self) -> Result<()> {
        ensure!(
            (1..=MAX_SIZE).contains(&self.width) && (1..=MAX_SIZE).contains(&self.height),
            "--size {}x{}: each side must lie in 1..={MAX_SIZE}",
            self.width,
            self.height
        );
        ensure!(
            self.near.is_finite()
                && self.far.is_finite()
                && self.near > 0.0
                && self.far > self.near,
            "--near {} --far {}: expected 0 < near < far, both finite",
            self.near,
            self.far
        );
        if self.projection != Projection::Screen {
            self.frame()?;
        }
        ensure!(
            matches!(self.supersample, 1 | 2 | 4),
            "supersampling {} per axis: expected 1, 2 or 4 (--samples 1, 4 or 16)",
            self.supersample
        );
        Ok(())
    }

    /// The direction towards the camera in object space (the Lambert light), unit length.
    pub fn light_dir(&self) -> [f64; 3] {
        match (self.projection, self.frame()) {
            (Projection::Screen, _) | (_, Err(_)) => [0.0, 0.0, -1.0],
            (_, Ok([_, _, f])) => scale(f, -1.0),
        }
    }

    /// The matrix an application's vertex shader multiplies object-space positions by: row
    /// `i` times `(p, 1)` is [`setup`]'s clip coordinate `i` of `p`, except that `y` is negated,
    /// so that Vulkan's viewport `(0, 0, width, height)` (`y` down from `+1`) puts `p` on the
    /// pixel where the setup's viewport (`y = -h/2 * y_ndc + h/2`) puts it. Refused for the
    /// screen projection, which has no camera.
    pub fn clip_matrix(&self) -> Result<[[f64; 4]; 4]> {
        let [r, u, f] = self.frame()?;
        let (w, h) = (self.width as f64, self.height as f64);
        let aspect = w / h;
        let (n, far) = (self.near, self.far);
        let row = |a: [f64; 3], s: f64, t: f64| {
            [a[0] * s, a[1] * s, a[2] * s, (-dot(a, self.eye) + t) * s]
        };
        Ok(match self.projection {
            Projection::Screen => bail!("the screen projection has no camera matrix"),
            Projection::Perspective(fov) => {
                let t = (fov.to_radians() / 2.0).tan();
                [
                    row(r, 1.0 / (t * aspect), 0.0),
                    row(u, -1.0 / t, 0.0),
                    row(f, far / (far - n), -n),
                    row(f, 1.0, 0.0),
                ]
            }
            Projection::Ortho(half) => [
                row(r, 1.0 / (half * aspect), 0.0),
                row(u, -1.0 / half, 0.0),
                row(f, 1.0 / (far - n), -n),
                [0.0, 0.0, 0.0, 1.0],
            ],
        })
    }
}

/// Shading parameters: 128 bytes of push constants (the most every Vulkan device allows).
///
/// GLSL mirror (`shaders/raster.comp`, `shaders/raster_resolve.comp`): `SamplerDesc smp;
/// uint width, height, tri_count, mapping; uint interpolation, light, format, work_count;
/// uint tex_w, tex_h, wire_color, wire; vec4 background; vec4 light_dir;`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct RasterParams {
    /// The texture's sampler.
    pub sampler: SamplerParams,
    /// Output width.
    pub width: u32,
    /// Output height.
    pub height: u32,
    /// Number of [`RasterTri`] records.
    pub tri_count: u32,
    /// [`Mapping`] as u32.
    pub mapping: u32,
    /// [`Interpolation`] as u32.
    pub interpolation: u32,
    /// 0: no light; 1: Lambert from `light_dir`.
    pub light: u32,
    /// Texel format code.
    pub format: u32,
    /// Entries of the visibility pass's work list: (record, 64x64 tile) pairs, so that no
    /// invocation loops more than 4096 times (lavapipe ends any loop after 65535 iterations).
    pub work_count: u32,
    /// Texture width.
    pub tex_w: u32,
    /// Texture height.
    pub tex_h: u32,
    /// Wireframe colour, packed RGBA8 (red in the low byte).
    pub wire_color: u32,
    /// 1: draw every record's edges over the fill ([`wire_pixels`]).
    pub wire: u32,
    /// Colour where nothing is covered, linear RGBA.
    pub background: [f32; 4],
    /// Unit direction towards the light in `xyz`, the uv scale in `w`.
    pub light_dir: [f32; 4],
}

const _: () = assert!(std::mem::size_of::<RasterParams>() == 128);

/// A solid noise texture for [`Mapping::Solid`]: the kind of `noise` (3D, its `texmap noise`
/// parameters) at the scaled object-space position `q`, drawn through a two-colour ramp,
/// `dark + t (light - dark)` with `t = clamp((n(q) - range[0]) * range[1], 0, 1)` (f32 steps,
/// `precise`, on both sides).
///
/// GLSL mirror: the uniform block `SolidNoise` of `shaders/raster_resolve.comp` (std140: the
/// scalars come in groups of four, so it is laid out as this struct).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct SolidNoise {
    /// The noise (kind, base, octaves, gain, ...; `dims` 3; the grid fields unused).
    pub noise: NoiseParams,
    /// `[lo, 1 / (hi - lo), 0, 0]`: the kind's display range.
    pub range: [f32; 4],
    /// Colour at `t = 0` (linear RGB; `w` unused).
    pub dark: [f32; 4],
    /// Colour at `t = 1`.
    pub light: [f32; 4],
}

const _: () = assert!(std::mem::size_of::<SolidNoise>() == 144);

impl SolidNoise {
    /// `noise:KIND` (a `texmap noise --kind` name) with `texmap noise`'s defaults: 5 octaves
    /// for the fractal kinds, gain 1/2, lacunarity 2, marble frequency and amplitude 4, wood 3
    /// and 1/2; the ramp of the noise demo's colours (marble veins, wood rings, sky to cloud,
    /// black to white for the others).
    pub fn parse(spec: &str) -> Result<Self> {
        let name = spec
            .strip_prefix("noise:")
            .with_context(|| format!("texture {spec:?}: expected noise:KIND"))?;
        let kind = NoiseKind::from_name(name).with_context(|| {
            let names: Vec<&str> = NoiseKind::ALL.iter().map(|k| k.name()).collect();
            format!(
                "texture {spec:?}: unknown noise kind {name:?}: expected one of {}",
                names.join(", ")
            )
        })?;
        anyhow::ensure!(
            kind != NoiseKind::Simplex,
            "texture {spec:?}: simplex noise is defined at exact f32 coordinates and is not \
             continuous, so no bound holds it at interpolated positions; use another kind"
        );
        let wood = kind == NoiseKind::Wood;
        Ok(Self::new(NoiseParams {
            kind: kind as u32,
            dims: 3,
            octaves: if kind.is_fractal() { 5 } else { 1 },
            frequency: if wood { 3.0 } else { 4.0 },
            amplitude: if wood { 0.5 } else { 4.0 },
            ..NoiseParams::default()
        }))
    }

    /// The texture of `noise` (made 3D) with its kind's range and ramp.
    pub fn new(noise: NoiseParams) -> Self {
        let noise = NoiseParams { dims: 3, ..noise };
        let (lo, hi) = noise.display_range();
        let (dark, light) = match NoiseKind::from_u32(noise.kind) {
            Some(NoiseKind::Marble) => ([0.22, 0.18, 0.30], [0.96, 0.94, 0.90]),
            Some(NoiseKind::Wood) => ([0.86, 0.64, 0.38], [0.52, 0.30, 0.13]),
            Some(NoiseKind::Clouds) => ([0.30, 0.50, 0.90], [1.0, 1.0, 1.0]),
            _ => ([0.0; 3], [1.0; 3]),
        };
        let c = |v: [f32; 3]| [v[0], v[1], v[2], 1.0];
        Self {
            noise,
            range: [lo as f32, (1.0 / (hi - lo)) as f32, 0.0, 0.0],
            dark: c(dark),
            light: c(light),
        }
    }
}

/// One triangle after setup, shared by both backends: 42 words (std430, scalars only).
///
/// GLSL mirror: `int v[6]; int bbox[4]; float zplane[3]; uint id; float q[3]; float uv[6];
/// float normal[9]; float pos[9]; uint edges;`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct RasterTri {
    /// Snapped vertices, fixed point (1/256 pixel), y down, positive area.
    pub v: [[i32; 2]; 3],
    /// Pixel bounding box `[x0, y0, x1, y1]`, inclusive, within the screen.
    pub bbox: [i32; 4],
    /// Depth plane in fixed-point units from vertex 0: `z = (z0 + dzdx * dx) + dzdy * dy`,
    /// evaluated in f32 in that order, then clamped to [0, 1].
    pub zplane: [f32; 3],
    /// The mesh triangle `k` it came from (near-plane clipping can make several records).
    pub id: u32,
    /// `1 / w` per vertex (1 for ortho and screen).
    pub q: [f32; 3],
    /// Texture coordinates per vertex.
    pub uv: [[f32; 2]; 3],
    /// Normals per vertex.
    pub normal: [[f32; 3]; 3],
    /// Object-space positions per vertex.
    pub pos: [[f32; 3]; 3],
    /// Bit `e` set: edge `v[e] -> v[(e + 1) % 3]` lies on an edge of the mesh triangle, so the
    /// wireframe draws it; clear for the edges clipping adds (along a clip plane, and the
    /// diagonals of the fan a clipped polygon is cut into).
    pub edges: u32,
}

const _: () = assert!(std::mem::size_of::<RasterTri>() == 42 * 4);

impl RasterTri {
    /// Twice the signed area in fixed-point units squared (positive for every stored record).
    pub fn area(&self) -> i64 {
        area(self.v)
    }

    /// The edge functions `(e0, e1, e2)` at pixel `(px, py)`'s centre, `e_i` opposite vertex
    /// `i` (so `e_i / area` is vertex `i`'s barycentric weight).
    pub fn edges(&self, px: i32, py: i32) -> [i64; 3] {
        let p = [px as i64 * ONE + ONE / 2, py as i64 * ONE + ONE / 2];
        let v = self.v.map(|c| [c[0] as i64, c[1] as i64]);
        [
            edge(v[1], v[2], p),
            edge(v[2], v[0], p),
            edge(v[0], v[1], p),
        ]
    }

    /// Whether pixel `(px, py)`'s centre is covered (the top-left rule).
    pub fn covers(&self, px: i32, py: i32) -> bool {
        let e = self.edges(px, py);
        let v = self.v.map(|c| [c[0] as i64, c[1] as i64]);
        let tl = [
            top_left(v[1], v[2]),
            top_left(v[2], v[0]),
            top_left(v[0], v[1]),
        ];
        (0..3).all(|i| e[i] > 0 || (e[i] == 0 && tl[i]))
    }

    /// The depth at pixel `(px, py)`'s centre: the plane in f32 steps, as the shader does,
    /// clamped to [0, 1] ([`RasterTri::drawn_depth`] applies the far plane).
    pub fn depth(&self, px: i32, py: i32) -> f32 {
        let dx = (px as i64 * ONE + ONE / 2 - self.v[0][0] as i64) as f32;
        let dy = (py as i64 * ONE + ONE / 2 - self.v[0][1] as i64) as f32;
        let [z0, a, b] = self.zplane;
        let z = (z0 + a * dx) + b * dy;
        // Also maps NaN and -0.0 to +0.0, so the key's bits order as the depths do.
        if z > 0.0 {
            z.min(1.0)
        } else {
            0.0
        }
    }

    /// The depth at pixel `(px, py)`'s centre where the depth test passes, `None` at the far
    /// plane: depth 1.0 (a plane reaching 1 or beyond) is not drawn, on both backends as in
    /// the driver, whose depth attachment is cleared to 1.0 and tested with `LESS`.
    pub fn drawn_depth(&self, px: i32, py: i32) -> Option<f32> {
        let z = self.depth(px, py);
        (z < 1.0).then_some(z)
    }
}

/// `E(p)` of edge `a -> b`.
pub fn edge(a: [i64; 2], b: [i64; 2], p: [i64; 2]) -> i64 {
    (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0])
}

/// A top edge (horizontal, interior below in y-down coordinates) or a left edge, for a
/// positively oriented triangle.
pub fn top_left(a: [i64; 2], b: [i64; 2]) -> bool {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    (dy == 0 && dx > 0) || dy < 0
}

fn area(v: [[i32; 2]; 3]) -> i64 {
    let v = v.map(|c| [c[0] as i64, c[1] as i64]);
    edge(v[0], v[1], v[2])
}

/// `x * 256` rounded half to even (the snapping).
pub fn snap(x: f64) -> i64 {
    (x * ONE as f64).round_ties_even() as i64
}

/// `x` (in pixels of a grid `ss` times finer than the image) snapped to 1/256 of an image
/// pixel, in the fine grid's fixed-point units: `snap(x / ss) * ss` (exact for ss = 1, 2, 4).
pub fn snap_scaled(x: f64, ss: u32) -> i64 {
    snap_scaled_bits(x, ss, SUBPIXEL_BITS)
}

/// [`snap_scaled`] to `2^-bits` of an image pixel (`bits` at most [`SUBPIXEL_BITS`]), still in
/// 1/256 units: a device with fewer `subPixelPrecisionBits` snaps to its coarser grid, round
/// half to even as SwiftShader's `RoundInt` does, and a position already on that grid passes
/// its snapping unchanged.
pub fn snap_scaled_bits(x: f64, ss: u32, bits: u32) -> i64 {
    let coarse = SUBPIXEL_BITS - bits.min(SUBPIXEL_BITS);
    let step = (1i64 << coarse) as f64;
    (x / ss as f64 * ONE as f64 / step).round_ties_even() as i64 * (1i64 << coarse) * ss as i64
}

/// A vertex in homogeneous clip space with its attributes (uv 2, normal 3, position 3).
#[derive(Clone, Copy, Debug)]
struct ClipVertex {
    c: [f64; 4],
    a: [f64; 8],
    /// The polygon's edge from this vertex to the next lies on an edge of the mesh triangle.
    edge: bool,
    /// Bound on the absolute error of every component of `c` (f64 roundings so far).
    err: f64,
}

/// Unit roundoff of f64.
const EPS64: f64 = f64::EPSILON / 2.0;

fn lerp_vertex(p: &ClipVertex, q: &ClipVertex, t: f64) -> ClipVertex {
    let mut r = *p;
    for i in 0..4 {
        r.c[i] = p.c[i] + t * (q.c[i] - p.c[i]);
    }
    for i in 0..8 {
        r.a[i] = p.a[i] + t * (q.a[i] - p.a[i]);
    }
    r
}

fn max_abs(c: &[f64; 4]) -> f64 {
    c.iter().fold(0.0f64, |m, x| m.max(x.abs()))
}

/// The viewport `X = ax * x / w + bx` (and likewise `Y`) for a scene. Screen positions are
/// the image's pixels, so a supersampled grid scales them.
fn viewport(scene: &Scene) -> [f64; 4] {
    let (w, h) = (scene.width as f64, scene.height as f64);
    match scene.projection {
        Projection::Screen => {
            let ss = scene.supersample as f64;
            [ss, 0.0, ss, 0.0]
        }
        _ => [w / 2.0, w / 2.0, -h / 2.0, h / 2.0],
    }
}

/// Sutherland-Hodgman against `d(v) >= 0`, `d` linear in clip coordinates. A new vertex's
/// edge to the next is part of the crossing edge where the polygon enters the half space, the
/// clip plane's where it leaves. Its error bound off the crossing edge: the end points' (the
/// interpolation is convex) and the three roundings of `p + t (q - p)` relative to
/// `|p| + |q|`. An error of `t` moves the vertex along the mesh edge, so the piece stays
/// within the triangle: it only shifts where the cut falls, and draws nothing spurious.
fn clip_polygon(poly: Vec<ClipVertex>, d: impl Fn(&[f64; 4]) -> f64) -> Vec<ClipVertex> {
    let mut out = Vec::with_capacity(poly.len() + 1);
    for i in 0..poly.len() {
        let (p, q) = (&poly[i], &poly[(i + 1) % poly.len()]);
        let (dp, dq) = (d(&p.c), d(&q.c));
        if dp >= 0.0 {
            out.push(*p);
        }
        if (dp >= 0.0) != (dq >= 0.0) {
            let mut x = lerp_vertex(p, q, dp / (dp - dq));
            x.edge = dp < 0.0 && p.edge;
            x.err = p.err.max(q.err) + 3.0 * EPS64 * (max_abs(&p.c) + max_abs(&q.c));
            out.push(x);
        }
    }
    out
}

/// How far the setup's f64 arithmetic may move a vertex with clip coordinates `c` (each within
/// `err`) in the grid's pixels, per axis: `X = ax c0 / c3 + bx` moves by at most
/// `|ax| err (1 + |c0 / c3|) / |c3|` to first order, over `1 - err / |c3|` for the second;
/// infinite where `err` reaches `|c3|` (the sign of `w` unresolved).
fn screen_uncertainty(c: &[f64; 4], err: f64, ax: f64, ay: f64) -> f64 {
    let w = c[3].abs();
    if err == 0.0 {
        return 0.0;
    }
    // Also where either is NaN: the sign of w unresolved.
    if err.partial_cmp(&w) != Some(std::cmp::Ordering::Less) {
        return f64::INFINITY;
    }
    let k = err / w / (1.0 - err / w);
    let dx = ax.abs() * k * (1.0 + (c[0] / c[3]).abs());
    let dy = ay.abs() * k * (1.0 + (c[1] / c[3]).abs());
    dx.max(dy)
}

/// The projection's per-scene constants, computed once per setup. Each is the value the
/// per-vertex expression computed before it was hoisted (`t * aspect`, `f / (f - n)`: the
/// same operations on the same operands), so the clip coordinates are the same bits.
#[derive(Clone, Copy)]
struct Projector {
    projection: Projection,
    eye: [f64; 3],
    frame: [[f64; 3]; 3],
    near: f64,
    /// `x` divisor: `t * aspect` (perspective, `t = tan(fov / 2)`) or `half * aspect`.
    sx: f64,
    /// `y` divisor: `t` or `half`.
    sy: f64,
    /// Perspective: `far / (far - near)`, the factor of `ze - near`; ortho: `far - near`, its
    /// divisor.
    sz: f64,
    /// [`Projector::err`]'s coefficient `s`.
    err_s: f64,
    /// The eye's largest magnitude.
    eye_big: f64,
}

fn max_abs3(v: [f64; 3]) -> f64 {
    v.iter().fold(0.0f64, |m, x| m.max(x.abs()))
}

impl Projector {
    fn new(scene: &Scene, frame: [[f64; 3]; 3]) -> Self {
        let (w, h) = (scene.width as f64, scene.height as f64);
        let aspect = w / h;
        let (n, f) = (scene.near, scene.far);
        let (sx, sy, sz, err_s) = match scene.projection {
            Projection::Screen => (1.0, 1.0, 1.0, 0.0),
            Projection::Perspective(fov) => {
                let t = (fov.to_radians() / 2.0).tan();
                let s = (1.0 / (t * aspect)).max(1.0 / t).max(f / (f - n)).max(1.0);
                (t * aspect, t, f / (f - n), s)
            }
            Projection::Ortho(half) => {
                let s = (1.0 / (half * aspect)).max(1.0 / half).max(1.0 / (f - n));
                (half * aspect, half, f - n, s)
            }
        };
        Self {
            projection: scene.projection,
            eye: scene.eye,
            frame,
            near: n,
            sx,
            sy,
            sz,
            err_s,
            eye_big: max_abs3(scene.eye),
        }
    }

    /// Clip-space position of an object-space point.
    fn clip(&self, p: [f64; 3]) -> [f64; 4] {
        let n = self.near;
        let eye_space = || {
            let e = sub(p, self.eye);
            (
                dot(e, self.frame[0]),
                dot(e, self.frame[1]),
                dot(e, self.frame[2]),
            )
        };
        match self.projection {
            Projection::Screen => [p[0], p[1], p[2], 1.0],
            Projection::Perspective(_) => {
                let (xe, ye, ze) = eye_space();
                [xe / self.sx, ye / self.sy, self.sz * (ze - n), ze]
            }
            Projection::Ortho(_) => {
                let (xe, ye, ze) = eye_space();
                [xe / self.sx, ye / self.sy, (ze - n) / self.sz, 1.0]
            }
        }
    }

    /// Bound on the absolute error of [`Projector::clip`]'s components for a point `p`: the
    /// difference `p - eye` (1 rounding of at most `R = |p| + |eye|` per component), the dot
    /// products with the unit frame (3 products and 2 sums of terms summing to at most
    /// `sqrt(3) R`), and the projection's scaling (at most 3 roundings, coefficient `s`):
    /// `16 u s (2 R + near)`.
    fn err(&self, p: [f64; 3]) -> f64 {
        if self.projection == Projection::Screen {
            return 0.0;
        }
        let r = max_abs3(p) + self.eye_big;
        16.0 * EPS64 * self.err_s * (2.0 * r + self.near)
    }
}

/// The clip planes, in the order they are applied: near and far first (`w > 0` after them),
/// then the guard band. Plane `j` keeps `d(j, c) >= 0`.
#[derive(Clone, Copy)]
struct Planes {
    ax: f64,
    bx: f64,
    ay: f64,
    by: f64,
    w: f64,
    h: f64,
}

impl Planes {
    fn d(&self, j: usize, c: &[f64; 4]) -> f64 {
        let Planes {
            ax,
            bx,
            ay,
            by,
            w,
            h,
        } = *self;
        match j {
            0 => c[2],
            1 => c[3] - c[2],
            2 => ax * c[0] + bx * c[3] + GUARD_PX * c[3],
            3 => (w + GUARD_PX) * c[3] - (ax * c[0] + bx * c[3]),
            4 => ay * c[1] + by * c[3] + GUARD_PX * c[3],
            _ => (h + GUARD_PX) * c[3] - (ay * c[1] + by * c[3]),
        }
    }

    /// Inside every plane: a triangle of three such vertices passes the clipping unchanged.
    fn inside(&self, c: &[f64; 4]) -> bool {
        (0..6).all(|j| self.d(j, c) >= 0.0)
    }
}

/// What a setup needs of the scene, computed once.
#[derive(Clone, Copy)]
struct SetupCtx<'a> {
    mesh: &'a Mesh,
    scene: &'a Scene,
    proj: Projector,
    planes: Planes,
    ss: u32,
    bits: u32,
    /// Per mesh triangle, its culling ([`setup_culled`]); `None`: the scene's for every one.
    cull_of: Option<&'a [Cull]>,
}

/// One mesh vertex projected once (a vertex is shared by about six triangles of a closed
/// mesh): whether it lies inside every clip plane and, for a triangle of such vertices (no
/// clipping), its snapped screen position, depth, `1 / w` and its screen uncertainty.
#[derive(Clone, Copy, Default)]
struct Projected {
    inside: bool,
    xy: [i32; 2],
    z: f64,
    q: f32,
    moved: f64,
}

impl SetupCtx<'_> {
    fn clip_vertex(&self, i: usize) -> ClipVertex {
        let p = self.mesh.positions[i].map(|c| c as f64);
        let (n, uv) = (self.mesh.normals[i], self.mesh.uvs[i]);
        ClipVertex {
            c: self.proj.clip(p),
            edge: true,
            err: self.proj.err(p),
            a: [
                uv[0] as f64,
                uv[1] as f64,
                n[0] as f64,
                n[1] as f64,
                n[2] as f64,
                p[0],
                p[1],
                p[2],
            ],
        }
    }

    /// The snapped screen position, depth and `1 / w` of clip coordinates `c`.
    fn screen(&self, c: &[f64; 4]) -> ([i32; 2], f64, f64) {
        let Planes {
            ax,
            bx,
            ay,
            by,
            w,
            h,
        } = self.planes;
        let lo = -GUARD_PX * ONE as f64;
        let iw = 1.0 / c[3];
        let x = snap_scaled_bits(ax * c[0] * iw + bx, self.ss, self.bits)
            .clamp(lo as i64, ((w + GUARD_PX) * ONE as f64) as i64);
        let y = snap_scaled_bits(ay * c[1] * iw + by, self.ss, self.bits)
            .clamp(lo as i64, ((h + GUARD_PX) * ONE as f64) as i64);
        ([x as i32, y as i32], (c[2] * iw).clamp(0.0, 1.0), iw)
    }

    fn project(&self, i: usize) -> Projected {
        let p = self.mesh.positions[i].map(|c| c as f64);
        let c = self.proj.clip(p);
        if !self.planes.inside(&c) {
            return Projected::default();
        }
        let (xy, z, iw) = self.screen(&c);
        Projected {
            inside: true,
            xy,
            z,
            q: iw as f32,
            moved: screen_uncertainty(&c, self.proj.err(p), self.planes.ax, self.planes.ay),
        }
    }

    /// The refusal of triangle `k`, whose screen vertex is uncertain by `moved` pixels: names
    /// its largest coordinate.
    fn too_large(&self, k: usize, t: &[u32; 3], moved: f64) -> anyhow::Error {
        let (i, axis, value) = t
            .iter()
            .flat_map(|&i| {
                let p = self.mesh.positions[i as usize];
                (0..3).map(move |a| (i, a, p[a]))
            })
            .fold(
                (0, 0, 0.0f32),
                |m, x| if x.2.abs() > m.2.abs() { x } else { m },
            );
        anyhow::anyhow!(
            "triangle {k} (vertices {}, {}, {}): its coordinates are too large for the \
             setup's f64 clipping and projection: vertex {i}'s {} = {value:e} leaves a \
             screen vertex uncertain by {moved:.3e} pixels, more than the 1/256-pixel \
             snapping step; scale the mesh down or bring it nearer the origin",
            t[0],
            t[1],
            t[2],
            ["x", "y", "z"][axis],
        )
    }

    /// Whether a snapped record of mesh triangle `k` with twice the signed area `a` (non-zero)
    /// is culled.
    fn culled(&self, k: usize, a: i64) -> bool {
        let front = a < 0;
        match self.cull_of.map_or(self.scene.cull, |c| c[k]) {
            Cull::Back => !front,
            Cull::Front => front,
            Cull::None => false,
        }
    }

    /// Triangle `k`, none of whose vertices is clipped: at most one record, from the
    /// vertices projected once.
    fn unclipped(
        &self,
        k: usize,
        t: &[u32; 3],
        pv: [&Projected; 3],
        out: &mut Vec<RasterTri>,
    ) -> Result<()> {
        for v in pv {
            if v.moved > self.ss as f64 / ONE as f64 {
                return Err(self.too_large(k, t, v.moved));
            }
        }
        let mut order = [0, 1, 2];
        let a = area([pv[0].xy, pv[1].xy, pv[2].xy]);
        if a == 0 || self.culled(k, a) {
            return Ok(());
        }
        if a < 0 {
            order.swap(1, 2);
        }
        let v = order.map(|j| pv[j].xy);
        if let Some(mut r) = record(v, order.map(|j| pv[j].z), k as u32, self.scene) {
            let mesh = self.mesh;
            let vi = order.map(|j| t[j] as usize);
            // f32 -> f64 -> f32 is exact: the mesh's own attributes.
            r.q = order.map(|j| pv[j].q);
            r.uv = vi.map(|i| mesh.uvs[i]);
            r.normal = vi.map(|i| mesh.normals[i]);
            r.pos = vi.map(|i| mesh.positions[i]);
            // Every edge of an unclipped triangle is the mesh's.
            r.edges = 0b111;
            out.push(r);
        }
        Ok(())
    }

    /// Triangle `k`, which some clip plane cuts: Sutherland-Hodgman against each plane, the
    /// polygon cut into a fan.
    fn clipped(&self, k: usize, t: &[u32; 3], out: &mut Vec<RasterTri>) -> Result<()> {
        let mut poly: Vec<ClipVertex> = t.iter().map(|&i| self.clip_vertex(i as usize)).collect();
        for j in 0..6 {
            poly = clip_polygon(poly, |c| self.planes.d(j, c));
        }
        if poly.len() < 3 {
            return Ok(());
        }
        for v in &poly {
            let moved = screen_uncertainty(&v.c, v.err, self.planes.ax, self.planes.ay);
            if moved > self.ss as f64 / ONE as f64 {
                return Err(self.too_large(k, t, moved));
            }
        }
        let screen: Vec<([i32; 2], f64, f64, [f64; 8])> = poly
            .iter()
            .map(|v| {
                let (xy, z, iw) = self.screen(&v.c);
                (xy, z, iw, v.a)
            })
            .collect();
        // Which edges of each fan triangle (0, i, i + 1) are the polygon's own.
        let m = screen.len();
        for i in 1..m - 1 {
            let mut tri = [screen[0], screen[i], screen[i + 1]];
            let mut edges = [
                i == 1 && poly[0].edge,
                poly[i].edge,
                i + 1 == m - 1 && poly[m - 1].edge,
            ];
            let a = area([tri[0].0, tri[1].0, tri[2].0]);
            if a == 0 || self.culled(k, a) {
                continue;
            }
            if a < 0 {
                // (0, 2, 1): edges 0 -> 2, 2 -> 1, 1 -> 0.
                tri.swap(1, 2);
                edges = [edges[2], edges[1], edges[0]];
            }
            let v = tri.map(|t| t.0);
            if let Some(mut r) = record(v, tri.map(|t| t.1), k as u32, self.scene) {
                let f = |x: f64| x as f32;
                r.q = tri.map(|t| f(t.2));
                r.uv = tri.map(|t| [f(t.3[0]), f(t.3[1])]);
                r.normal = tri.map(|t| [f(t.3[2]), f(t.3[3]), f(t.3[4])]);
                r.pos = tri.map(|t| [f(t.3[5]), f(t.3[6]), f(t.3[7])]);
                r.edges = edges
                    .iter()
                    .enumerate()
                    .map(|(e, &on)| u32::from(on) << e)
                    .sum();
                out.push(r);
            }
        }
        Ok(())
    }

    /// The records of triangles `first..first + tris.len()`, in order; the first refusal
    /// among them.
    fn triangles(
        &self,
        first: usize,
        tris: &[[u32; 3]],
        pv: &[Projected],
    ) -> Result<Vec<RasterTri>> {
        // At most one record per unclipped triangle, the common case.
        let mut out = Vec::with_capacity(tris.len());
        for (j, t) in tris.iter().enumerate() {
            let k = first + j;
            let v = t.map(|i| &pv[i as usize]);
            if v.iter().all(|v| v.inside) {
                self.unclipped(k, t, v, &mut out)?;
            } else {
                self.clipped(k, t, &mut out)?;
            }
        }
        Ok(out)
    }
}

/// Fewest triangles (or vertices) a setup thread is given: below this a thread costs more to
/// start (tens of microseconds) than its share of the work.
const MIN_PER_THREAD: usize = 8192;

/// Projects, clips, snaps and culls `mesh` for `scene`: the records both backends rasterize,
/// in triangle order (pieces of one clipped triangle consecutive). Triangles wholly off
/// screen, degenerate after snapping, or culled produce none. A triangle whose coordinates are
/// so large that the f64 clipping cannot place one of its screen vertices to the 1/256-pixel
/// snapping step ([`clip_polygon`]'s error bound through the division by `w`: at 1e20 the
/// near plane's vertices are off by thousands of pixels) is refused, by triangle and
/// coordinate (the first such triangle in mesh order).
///
/// Each mesh vertex is projected once; a triangle none of whose vertices any clip plane cuts
/// (nearly all) is set up from those, and only the rest go through the clipper. The work is
/// split over the available cores in contiguous runs of triangles, concatenated in order: the
/// records are the same, bit for bit and in the same order, on any number of threads.
pub fn setup(mesh: &Mesh, scene: &Scene) -> Result<Vec<RasterTri>> {
    setup_with_bits(mesh, scene, SUBPIXEL_BITS)
}

/// [`setup`] with the screen positions snapped to `2^-bits` pixel (a device's
/// `subPixelPrecisionBits`, capped at [`SUBPIXEL_BITS`]) instead of 1/256, still stored in
/// 1/256 units: the records a driver that snaps to that grid rasterizes exactly as given, so
/// its coverage and ids can be held to the reference's bit for bit (SwiftShader has 4 bits).
/// At 8 bits this is [`setup`].
pub fn setup_with_bits(mesh: &Mesh, scene: &Scene, bits: u32) -> Result<Vec<RasterTri>> {
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    setup_threads(mesh, scene, bits, threads, MIN_PER_THREAD, None)
}

/// [`setup_with_bits`] with each mesh triangle's own culling, `cull_of[k]` for triangle `k`
/// (`scene.cull` is not used): a glTF scene culls the back faces of its single-sided
/// materials only. The records are those [`setup_with_bits`] makes under each triangle's
/// mode, in the same order.
pub fn setup_culled(
    mesh: &Mesh,
    scene: &Scene,
    bits: u32,
    cull_of: &[Cull],
) -> Result<Vec<RasterTri>> {
    anyhow::ensure!(
        cull_of.len() == mesh.indices.len(),
        "{} culling modes for {} triangles",
        cull_of.len(),
        mesh.indices.len()
    );
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    setup_threads(mesh, scene, bits, threads, MIN_PER_THREAD, Some(cull_of))
}

/// [`setup_with_bits`] on at most `threads` threads, each given at least `min_per_thread`
/// triangles (and vertices).
fn setup_threads(
    mesh: &Mesh,
    scene: &Scene,
    bits: u32,
    threads: usize,
    min_per_thread: usize,
    cull_of: Option<&[Cull]>,
) -> Result<Vec<RasterTri>> {
    mesh.validate()?;
    check_attributes(mesh)?;
    scene.validate()?;
    let frame = if scene.projection == Projection::Screen {
        [[0.0; 3]; 3]
    } else {
        scene.frame()?
    };
    let [ax, bx, ay, by] = viewport(scene);
    let ctx = SetupCtx {
        mesh,
        scene,
        proj: Projector::new(scene, frame),
        planes: Planes {
            ax,
            bx,
            ay,
            by,
            w: scene.width as f64,
            h: scene.height as f64,
        },
        ss: scene.supersample,
        bits,
        cull_of,
    };
    let split = |n: usize| {
        let t = threads.min(n / min_per_thread.max(1)).max(1);
        n.div_ceil(t).max(1)
    };
    let nv = mesh.positions.len();
    let mut pv = vec![Projected::default(); nv];
    let chunk = split(nv);
    let project = |c: usize, part: &mut [Projected]| {
        for (j, p) in part.iter_mut().enumerate() {
            *p = ctx.project(c * chunk + j);
        }
    };
    if chunk >= nv {
        project(0, &mut pv);
    } else {
        std::thread::scope(|s| {
            for (c, part) in pv.chunks_mut(chunk).enumerate() {
                s.spawn(move || project(c, part));
            }
        });
    }
    let chunk = split(mesh.indices.len());
    if chunk >= mesh.indices.len() {
        return ctx.triangles(0, &mesh.indices, &pv);
    }
    let parts: Vec<Result<Vec<RasterTri>>> = std::thread::scope(|s| {
        let handles: Vec<_> = mesh
            .indices
            .chunks(chunk)
            .enumerate()
            .map(|(c, tris)| {
                let (ctx, pv) = (&ctx, &pv);
                s.spawn(move || ctx.triangles(c * chunk, tris, pv))
            })
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().unwrap_or_else(|e| std::panic::resume_unwind(e)))
            .collect()
    });
    // Runs in mesh order: the first refusal is the first triangle's.
    let mut parts = parts.into_iter();
    let mut out = parts.next().transpose()?.unwrap_or_default();
    let rest: Vec<Vec<RasterTri>> = parts.collect::<Result<_>>()?;
    out.reserve_exact(rest.iter().map(Vec::len).sum());
    for p in rest {
        out.extend_from_slice(&p);
    }
    Ok(out)
}

/// Refuses a non-finite texture coordinate or normal (an OBJ `vt inf 0`): interpolated, it
/// makes every covered pixel's attribute inf or NaN on both sides (`inf - inf`), which no
/// bound can judge. Positions are checked by [`Mesh::validate`].
pub fn check_attributes(mesh: &Mesh) -> Result<()> {
    for (i, (uv, n)) in mesh.uvs.iter().zip(&mesh.normals).enumerate() {
        ensure!(
            uv.iter().all(|c| c.is_finite()),
            "vertex {i}: texture coordinate {uv:?} is not finite (as f32)"
        );
        ensure!(
            n.iter().all(|c| c.is_finite()),
            "vertex {i}: normal {n:?} is not finite (as f32)"
        );
    }
    Ok(())
}

/// The geometry of one positively oriented snapped triangle (vertices `v`, depths `z`): its
/// bounding box and depth plane, attributes zero and edges all set; `None` when its bounding
/// box misses the screen.
fn record(v: [[i32; 2]; 3], z: [f64; 3], k: u32, scene: &Scene) -> Option<RasterTri> {
    // Pixels whose centre px * 256 + 128 lies in [min, max].
    let lo = |m: i32| {
        (m as i64 - ONE / 2).div_euclid(ONE) + i64::from((m as i64 - ONE / 2).rem_euclid(ONE) != 0)
    };
    let hi = |m: i32| (m as i64 - ONE / 2).div_euclid(ONE);
    let xs = v.map(|c| c[0]);
    let ys = v.map(|c| c[1]);
    let x0 = lo(*xs.iter().min()?).max(0);
    let y0 = lo(*ys.iter().min()?).max(0);
    let x1 = hi(*xs.iter().max()?).min(scene.width as i64 - 1);
    let y1 = hi(*ys.iter().max()?).min(scene.height as i64 - 1);
    if x0 > x1 || y0 > y1 {
        return None;
    }
    let a = area(v) as f64;
    let (dx1, dy1) = ((v[1][0] - v[0][0]) as f64, (v[1][1] - v[0][1]) as f64);
    let (dx2, dy2) = ((v[2][0] - v[0][0]) as f64, (v[2][1] - v[0][1]) as f64);
    let (dz1, dz2) = (z[1] - z[0], z[2] - z[0]);
    let zdx = (dz1 * dy2 - dz2 * dy1) / a;
    let zdy = (dz2 * dx1 - dz1 * dx2) / a;
    let f = |x: f64| x as f32;
    Some(RasterTri {
        v,
        bbox: [x0 as i32, y0 as i32, x1 as i32, y1 as i32],
        zplane: [f(z[0]), f(zdx), f(zdy)],
        id: k,
        q: [0.0; 3],
        uv: [[0.0; 2]; 3],
        normal: [[0.0; 3]; 3],
        pos: [[0.0; 3]; 3],
        edges: 0b111,
    })
}

/// The pixels of the wireframe edge from `a` to `b` (snapped fixed-point end points): the
/// seed's Bresenham / midpoint line from the pixel holding one end to the pixel holding the
/// other, 8-connected, one pixel per step along the major axis, both ends included. The edge
/// is always walked from its lexicographically smaller end, so an edge shared by two triangles
/// gives the same pixels from either. `plot` gets every pixel, on screen or not.
pub fn wire_pixels(a: [i32; 2], b: [i32; 2], mut plot: impl FnMut(i32, i32)) {
    let (a, b) = if (a[0], a[1]) <= (b[0], b[1]) {
        (a, b)
    } else {
        (b, a)
    };
    let (mut x, mut y) = (a[0] >> SUBPIXEL_BITS, a[1] >> SUBPIXEL_BITS);
    let (x1, y1) = (b[0] >> SUBPIXEL_BITS, b[1] >> SUBPIXEL_BITS);
    let (dx, dy) = ((x1 - x).abs(), -(y1 - y).abs());
    let (sx, sy) = (if x < x1 { 1 } else { -1 }, if y < y1 { 1 } else { -1 });
    let mut err = dx + dy;
    loop {
        plot(x, y);
        if x == x1 && y == y1 {
            break;
        }
        let e2 = 2 * err;
        if e2 >= dy {
            err += dy;
            x += sx;
        }
        if e2 <= dx {
            err += dx;
            y += sy;
        }
    }
}

/// Parses `X,Y,Z` (finite numbers).
pub fn parse_vec3(s: &str, what: &str) -> Result<[f64; 3]> {
    let v: Vec<f64> = s
        .split(',')
        .map(|p| p.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .with_context(|| format!("{what} {s:?}: expected X,Y,Z"))?;
    ensure!(
        v.len() == 3 && v.iter().all(|c| c.is_finite()),
        "{what} {s:?}: expected three finite numbers X,Y,Z"
    );
    Ok([v[0], v[1], v[2]])
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
/// `a` times a power of two (exact: the direction's bits are kept) that brings its largest
/// component into [2^-500, 2^500], so a tiny or huge vector's norm neither underflows nor
/// overflows (`--up 0,0,1e-300` is a direction, not zero).
fn pow2_rescaled(mut a: [f64; 3]) -> [f64; 3] {
    let big = 2f64.powi(500);
    let m = |a: &[f64; 3]| a.iter().fold(0.0f64, |m, c| m.max(c.abs()));
    while m(&a) > 0.0 && m(&a) < 1.0 / big {
        a = scale(a, big);
    }
    while m(&a).is_finite() && m(&a) > big {
        a = scale(a, 1.0 / big);
    }
    a
}

fn norm(a: [f64; 3]) -> f64 {
    dot(a, a).sqrt()
}
fn scale(a: [f64; 3], s: f64) -> [f64; 3] {
    a.map(|c| c * s)
}
fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

#[cfg(test)]
#[path = "raster_setup_ref.rs"]
mod setup_ref;

#[cfg(test)]
mod tests {
    #[test]
    fn the_clip_matrix_is_the_setups_projection_with_y_negated() {
        let mut scene = Scene::new(640, 360);
        scene.eye = [-2.5, 1.25, 0.75];
        scene.target = [0.25, -0.5, 0.125];
        for projection in [Projection::Perspective(50.0), Projection::Ortho(1.5)] {
            scene.projection = projection;
            let m = scene.clip_matrix().unwrap();
            let frame = scene.frame().unwrap();
            for p in [[0.0, 0.0, 0.0], [0.5, -0.25, 1.0], [-1.0, 0.75, -0.5]] {
                let want = setup_ref::to_clip(&scene, &frame, p);
                for (i, row) in m.iter().enumerate() {
                    let got = row[0] * p[0] + row[1] * p[1] + row[2] * p[2] + row[3];
                    let want = if i == 1 { -want[i] } else { want[i] };
                    // The same products summed in another order: a few f64 roundings of
                    // terms of magnitude about 10.
                    assert!(
                        (got - want).abs() <= 1e-12,
                        "{projection:?} {p:?} row {i}: {got} vs {want}"
                    );
                }
            }
        }
        scene.projection = Projection::Screen;
        assert!(scene.clip_matrix().is_err());
    }

    use super::*;

    #[test]
    fn wire_lines_are_8_connected_with_both_ends() {
        let mut px = Vec::new();
        wire_pixels(
            [10 * 256 + 3, 2 * 256],
            [2 * 256 + 255, 5 * 256 + 1],
            |x, y| px.push((x, y)),
        );
        assert_eq!(px.first(), Some(&(2, 5)));
        assert_eq!(px.last(), Some(&(10, 2)));
        assert_eq!(
            px.len(),
            9,
            "one pixel per step along the major axis: {px:?}"
        );
        assert!(px
            .windows(2)
            .all(|w| (w[0].0 - w[1].0).abs() <= 1 && (w[0].1 - w[1].1).abs() <= 1));
        let mut back = Vec::new();
        wire_pixels(
            [2 * 256 + 255, 5 * 256 + 1],
            [10 * 256 + 3, 2 * 256],
            |x, y| back.push((x, y)),
        );
        assert_eq!(px, back, "either direction draws the same pixels");
    }

    #[test]
    fn snapping_to_fewer_bits_lands_on_the_coarser_grid_in_the_same_units() {
        // At texmap's 8 bits it is the 1/256 snapping, supersampled or not.
        for x in [0.3, 1.5 / 256.0, 2.5 / 256.0, -7.123, 66.99] {
            for ss in [1, 2, 4] {
                assert_eq!(snap_scaled_bits(x, ss, 8), snap_scaled(x, ss));
            }
        }
        // At 4 bits (SwiftShader): multiples of 16, ties to even at 1/32.
        assert_eq!(snap_scaled_bits(0.5 / 16.0, 1, 4), 0);
        assert_eq!(snap_scaled_bits(1.5 / 16.0, 1, 4), 32);
        assert_eq!(snap_scaled_bits(2.5 / 16.0, 1, 4), 32);
        assert_eq!(snap_scaled_bits(10.0 + 7.0 / 256.0, 1, 4), 10 * 256);
        assert_eq!(snap_scaled_bits(10.0 + 9.0 / 256.0, 1, 4), 10 * 256 + 16);
        assert_eq!(snap_scaled_bits(-36.0 / 256.0, 2, 4), -32);
        // A position on the 1/16 grid is kept: the driver's own snapping moves nothing.
        for k in -40..40 {
            let x = k as f64 / 16.0;
            assert_eq!(snap_scaled_bits(x, 1, 4), snap_scaled(x, 1));
        }
        // Every record's vertices lie on the coarse grid.
        let s = Scene::new(64, 64);
        let m = Mesh::sphere(16, 8).unwrap();
        let tris = setup_with_bits(&m, &s, 4).unwrap();
        assert!(!tris.is_empty());
        assert!(tris
            .iter()
            .all(|t| t.v.iter().flatten().all(|c| c % 16 == 0)));
        let fine = setup(&m, &s).unwrap();
        assert_eq!(setup_with_bits(&m, &s, 8).unwrap(), fine);
        assert!(fine.iter().flat_map(|t| t.v).flatten().any(|c| c % 16 != 0));
    }

    #[test]
    fn snapping_rounds_half_to_even() {
        assert_eq!(snap(0.5 / 256.0), 0);
        assert_eq!(snap(1.5 / 256.0), 2);
        assert_eq!(snap(2.5 / 256.0), 2);
        assert_eq!(snap(-0.5 / 256.0), 0);
    }

    #[test]
    fn the_default_camera_looks_at_phi_pi_with_north_up() {
        let s = Scene::new(64, 64);
        let [r, u, f] = s.frame().unwrap();
        assert_eq!(f, [1.0, 0.0, 0.0]);
        assert_eq!(u, [0.0, 0.0, 1.0]);
        assert_eq!(r, [0.0, -1.0, 0.0]);
        let mut bad = s;
        bad.up = [1.0, 0.0, 0.0];
        assert!(bad.validate().is_err());
        bad = s;
        bad.eye = [0.0; 3];
        assert!(bad.validate().is_err());
        assert!("perspective:180".parse::<Projection>().is_err());
        assert!("perspective:0".parse::<Projection>().is_err());
    }

    #[test]
    fn non_finite_uvs_and_normals_are_refused_by_vertex() {
        let s = Scene::new(8, 8);
        let mut m = Mesh::plane();
        m.uvs[1] = [f32::INFINITY, 0.0];
        let e = setup(&m, &s).unwrap_err().to_string();
        assert!(
            e.contains("vertex 1") && e.contains("texture coordinate"),
            "{e}"
        );
        let mut m = Mesh::plane();
        m.normals[2][0] = f32::NAN;
        let e = setup(&m, &s).unwrap_err().to_string();
        assert!(e.contains("vertex 2") && e.contains("normal"), "{e}");
        assert!(setup(&Mesh::plane(), &s).is_ok());
    }

    #[test]
    fn near_plane_crossings_are_clipped_not_dropped() {
        // A big plane through the eye's near plane: it still covers the lower half.
        let mut m = Mesh::plane();
        for p in &mut m.positions {
            p[0] *= 10.0;
            p[1] *= 10.0;
            p[2] = -0.5;
        }
        let mut s = Scene::new(32, 32);
        s.eye = [-2.0, 0.0, 0.0];
        let tris = setup(&m, &s).unwrap();
        assert!(tris.len() >= 2, "{}", tris.len());
        assert!(tris.iter().all(|t| t.area() > 0));
    }

    fn one_triangle(p: [[f32; 3]; 3]) -> Mesh {
        Mesh {
            positions: p.to_vec(),
            normals: vec![[0.0, 0.0, 1.0]; 3],
            uvs: vec![[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]],
            indices: vec![[0, 1, 2]],
        }
    }

    #[test]
    fn a_clipped_fan_marks_only_the_mesh_edges() {
        // One triangle with a vertex behind the near plane: clipped to a quadrilateral (the
        // edge the near plane adds, and the parts of two mesh edges), cut into two records
        // that share an added diagonal.
        let m = one_triangle([[-10.0, 0.0, -0.5], [3.0, -3.0, -0.5], [3.0, 3.0, -0.5]]);
        let s = Scene::new(48, 48);
        let tris = setup(&m, &s).unwrap();
        assert_eq!(tris.len(), 2);
        let marked: u32 = tris.iter().map(|t| t.edges.count_ones()).sum();
        assert_eq!(
            marked,
            3,
            "{:?}",
            tris.iter().map(|t| t.edges).collect::<Vec<_>>()
        );
        // The diagonal: the one edge the two records share, marked in neither.
        let ends = |t: &RasterTri, e: usize| {
            let (a, b) = (t.v[e], t.v[(e + 1) % 3]);
            if a <= b {
                (a, b)
            } else {
                (b, a)
            }
        };
        let mut shared = 0;
        for e in 0..3 {
            for f in 0..3 {
                if ends(&tris[0], e) == ends(&tris[1], f) {
                    shared += 1;
                    assert_eq!(
                        (tris[0].edges >> e) & 1,
                        0,
                        "the diagonal is not a mesh edge"
                    );
                    assert_eq!(
                        (tris[1].edges >> f) & 1,
                        0,
                        "the diagonal is not a mesh edge"
                    );
                }
            }
        }
        assert_eq!(shared, 1);
        // Unclipped, all three edges are the mesh's.
        let t = setup(&Mesh::plane(), &s).unwrap();
        assert!(t.iter().all(|t| t.edges == 0b111));
    }

    #[test]
    fn huge_coordinates_are_refused_by_triangle_and_coordinate() {
        for big in [1e20f32, 3.4e38] {
            let mut m = one_triangle([
                [-big, -big, 0.3 * big],
                [big, big, -0.2 * big],
                [0.0, 0.0, 0.0],
            ]);
            let e = setup(&m, &Scene::new(64, 64)).unwrap_err().to_string();
            assert!(
                e.contains("triangle 0") && e.contains(&format!("{big:e}")),
                "{e}"
            );
            // The same shape at a size the f64 setup resolves.
            for p in &mut m.positions {
                *p = p.map(|c| c / big * 10.0);
            }
            setup(&m, &Scene::new(64, 64)).unwrap();
        }
    }

    /// The fast setup against the one it replaced (`setup_ref`, kept verbatim): every record
    /// bit for bit and in order, or the same refusal, on 1 to 7 threads with chunks small
    /// enough that every scene is split (so the runs' concatenation is what is tested).
    fn assert_same_as_before(mesh: &Mesh, scene: &Scene, what: &str) -> usize {
        let mut n = 0;
        for bits in [SUBPIXEL_BITS, 4] {
            let want = setup_ref::setup_with_bits(mesh, scene, bits);
            for (threads, min) in [(1, 1), (2, 1), (3, 5), (7, 1), (16, 1000)] {
                let got = setup_threads(mesh, scene, bits, threads, min, None);
                match (&want, &got) {
                    (Ok(w), Ok(g)) => {
                        assert_eq!(w.len(), g.len(), "{what}, {bits} bits, {threads} threads");
                        let differ = w
                            .iter()
                            .zip(g)
                            .position(|(a, b)| bytemuck::bytes_of(a) != bytemuck::bytes_of(b));
                        assert_eq!(
                            differ, None,
                            "{what}, {bits} bits, {threads} threads: the first record that differs"
                        );
                        n = w.len();
                    }
                    (Err(w), Err(g)) => assert_eq!(w.to_string(), g.to_string(), "{what}"),
                    _ => panic!(
                        "{what}, {bits} bits, {threads} threads: before {:?}, now {:?}",
                        want.as_ref().map(Vec::len).map_err(|e| e.to_string()),
                        got.as_ref().map(Vec::len).map_err(|e| e.to_string())
                    ),
                }
            }
        }
        n
    }

    /// A torus written as an OBJ file (positions, uvs and normals indexed separately, so the
    /// reader splits vertices at the seams), read back by texmap's OBJ reader.
    fn obj_torus() -> Mesh {
        let (segs, rings) = (40, 17);
        let mut text = String::new();
        for i in 0..segs {
            for j in 0..rings {
                let (a, b) = (
                    i as f64 / segs as f64 * std::f64::consts::TAU,
                    j as f64 / rings as f64 * std::f64::consts::TAU,
                );
                let r = 1.0 + 0.35 * b.cos();
                text += &format!(
                    "v {} {} {}\nvn {} {} {}\n",
                    r * a.cos(),
                    r * a.sin(),
                    0.35 * b.sin(),
                    b.cos() * a.cos(),
                    b.cos() * a.sin(),
                    b.sin()
                );
            }
        }
        for i in 0..=segs {
            for j in 0..=rings {
                text += &format!(
                    "vt {} {}\n",
                    i as f64 / segs as f64,
                    j as f64 / rings as f64
                );
            }
        }
        let v = |i: usize, j: usize| (i % segs) * rings + (j % rings) + 1;
        let vt = |i: usize, j: usize| i * (rings + 1) + j + 1;
        for i in 0..segs {
            for j in 0..rings {
                let c = [(i, j), (i + 1, j), (i + 1, j + 1), (i, j + 1)]
                    .map(|(a, b)| format!("{}/{}/{}", v(a, b), vt(a, b), v(a, b)));
                text += &format!("f {} {} {} {}\n", c[0], c[1], c[2], c[3]);
            }
        }
        Mesh::parse_obj(&text).unwrap()
    }

    /// Per-triangle culling gives, triangle by triangle, the records the scene-wide mode of
    /// that triangle gives, in the same order; a mode list of the wrong length is refused.
    #[test]
    fn per_triangle_culling_is_each_triangles_own_mode() {
        let sphere = Mesh::sphere(48, 25).unwrap();
        let mut scene = Scene::new(128, 96);
        scene.eye = [-2.0, 1.1, 0.7];
        let modes = [Cull::None, Cull::Back, Cull::Front];
        let cull_of: Vec<Cull> = (0..sphere.indices.len()).map(|k| modes[k % 3]).collect();
        let by_mode: Vec<Vec<RasterTri>> = modes
            .iter()
            .map(|&c| {
                scene.cull = c;
                setup(&sphere, &scene).unwrap()
            })
            .collect();
        let mut want: Vec<RasterTri> = by_mode
            .iter()
            .enumerate()
            .flat_map(|(m, r)| r.iter().filter(move |t| t.id as usize % 3 == m).copied())
            .collect();
        want.sort_by_key(|t| t.id); // stable: a triangle's records keep their order
        scene.cull = Cull::None;
        let got = setup_culled(&sphere, &scene, SUBPIXEL_BITS, &cull_of).unwrap();
        assert!(got.len() < by_mode[0].len() && got.len() > by_mode[1].len());
        assert_eq!(
            bytemuck::cast_slice::<_, u8>(&got),
            bytemuck::cast_slice::<_, u8>(&want)
        );
        let e = setup_culled(&sphere, &scene, SUBPIXEL_BITS, &cull_of[1..]).unwrap_err();
        assert!(e.to_string().contains("culling modes"), "{e}");
    }

    #[test]
    fn the_fast_setup_is_the_old_one_bit_for_bit() {
        let sphere = Mesh::sphere(96, 49).unwrap();
        let mut scene = Scene::new(256, 192);
        for cull in [Cull::None, Cull::Back, Cull::Front] {
            scene.cull = cull;
            assert!(assert_same_as_before(&sphere, &scene, &format!("sphere, {cull:?}")) > 0);
        }
        scene.cull = Cull::None;
        let cylinder = Mesh::cylinder(200).unwrap();
        let mut oblique = scene;
        oblique.eye = [-2.0, 1.1, 0.7];
        assert!(assert_same_as_before(&cylinder, &oblique, "cylinder") > 0);
        let torus = obj_torus();
        assert!(assert_same_as_before(&torus, &oblique, "OBJ torus") > 0);
        let pyramid = Mesh::load_obj(std::path::Path::new(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/docs/examples/pyramid.obj"
        )))
        .unwrap();
        assert!(assert_same_as_before(&pyramid, &oblique, "pyramid.obj") > 0);
        // The eye inside the torus's ring and close to the tube, looking along it: the near
        // plane cuts triangles, and some reach past the guard band.
        let mut inside = scene;
        inside.eye = [1.0, 0.0, 0.0];
        inside.target = [1.0, 1.0, 0.05];
        inside.near = 0.2;
        let mut near_cut = 0;
        for projection in [
            Projection::Perspective(100.0),
            Projection::Perspective(30.0),
        ] {
            inside.projection = projection;
            assert!(assert_same_as_before(&torus, &inside, "torus, near plane") > 0);
            let t = setup(&torus, &inside).unwrap();
            near_cut += t.iter().filter(|t| t.edges != 0b111).count();
        }
        assert!(near_cut > 0, "no triangle was clipped");
        // Orthographic, supersampled, and screen-space positions.
        let mut ortho = oblique;
        ortho.projection = Projection::Ortho(1.2);
        ortho.supersample = 4;
        ortho.cull = Cull::Back;
        assert!(assert_same_as_before(&sphere, &ortho, "ortho, 4x4 samples") > 0);
        let mut screen = Scene::new(64, 48);
        screen.projection = Projection::Screen;
        let mut flat = torus.clone();
        for p in &mut flat.positions {
            *p = [p[0] * 40.0 + 32.0, p[1] * 40.0 + 24.0, p[2] * 0.5 + 0.5];
        }
        assert!(assert_same_as_before(&flat, &screen, "screen") > 0);
        // A far plane through the mesh.
        let mut far = oblique;
        far.far = 2.5;
        assert!(assert_same_as_before(&sphere, &far, "far plane") > 0);
    }

    #[test]
    fn the_fast_setup_refuses_as_the_old_one_did() {
        // The first too-large triangle in mesh order is the one named, whichever thread
        // reached it first.
        let mut m = Mesh::sphere(64, 33).unwrap();
        let n = m.positions.len();
        for i in [n / 2, n / 3] {
            m.positions[i] = [1e20, -1e20, 3e19];
        }
        assert_same_as_before(&m, &Scene::new(64, 64), "huge vertices");
        let e = setup_threads(&m, &Scene::new(64, 64), 8, 7, 1, None)
            .unwrap_err()
            .to_string();
        assert!(e.contains("too large"), "{e}");
    }
}
