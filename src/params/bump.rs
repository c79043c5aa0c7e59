//! Bump mapping (Blinn 1978) and tangent-space normal maps for the rasterizer, shared by the
//! resolve pass's `BUMP` variant (`shaders/common/bump.glsl`) and the CPU reference
//! (`src/reference/bump.rs`).
//!
//! Both read the map at the sampled coordinate (the mesh's uv times the uv scale) on the
//! colour sampler's texel grid: texel centres, the colour sampler's origin (lower-left flips
//! rows), repeat wrap on both axes, bilinear weights. The texel-space position is computed in
//! the same f32 steps on both sides (the sampler's: the normalised coordinate's fraction times
//! the size, flipped, less 1/2), so the two read the same texels at the same fractions.
//! A non-finite coordinate reads no map and leaves the normal as it is.
//!
//! - **Height map** ([`BumpKind::Height`]): `h` is the red channel (`t / 255` for RGBA8). Its
//!   gradient in texel units is the central difference of the bilinear height one texel either
//!   side, `g_x = (H(x + 1, y) - H(x - 1, y)) / 2` (and `g_y` likewise, negated under the
//!   lower-left origin so that it runs along +v). With the tangent frame `T` (Gram-Schmidt of
//!   the interpolated tangent against the unit normal `N`) and `B = sign cross(N, T)`, the
//!   shading normal is `N' = normalize(N - S (g_x T + g_y B))`: a height step of 1 stands `S`
//!   texel widths high. A zero gradient (a constant map) leaves `N` as it is, bit for bit.
//! - **Normal map** ([`BumpKind::Normal`]): `c` the bilinear RGB, `(x, y, z) = 2 c - 1`,
//!   `N' = normalize(T x S + B y S + N z)`: glTF's `normalTexture` with its `scale`.

use bytemuck::{Pod, Zeroable};

use crate::texture::{Format, Texture2D};

/// Which perturbation the map gives.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum BumpKind {
    /// A height map (`--bump`).
    Height = 1,
    /// A tangent-space normal map (`--normal-map`, glTF `normalTexture`).
    Normal = 2,
}

impl BumpKind {
    /// The flag that asks for it.
    pub fn flag(self) -> &'static str {
        match self {
            BumpKind::Height => "--bump",
            BumpKind::Normal => "--normal-map",
        }
    }
}

/// The `BumpBlock` storage buffer of `shaders/common/bump.glsl` (std430).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct BumpBlock {
    /// [`BumpKind`] as u32.
    pub kind: u32,
    /// The map's width.
    pub width: u32,
    /// The map's height.
    pub height: u32,
    /// 1: lower-left origin (rows flipped), as the colour sampler's.
    pub flip: u32,
    /// `S`: the bump scale or the normal scale.
    pub scale: f32,
    /// Unused (16-byte size).
    pub pad: [u32; 3],
}

/// A bump or normal map ready for both backends: the map, its kind and scale, and the
/// tangents of the frame's records ([`crate::tangent::record_tangents`], three a record).
#[derive(Debug, Clone)]
pub struct Bump {
    /// Height or normal map.
    pub kind: BumpKind,
    /// `S` (finite).
    pub scale: f32,
    /// The map, RGBA8 (linear data: neither heights nor normals are colours); shared, not
    /// copied, by the materials of a scene that draw with it.
    pub map: std::sync::Arc<Texture2D>,
    /// Three tangents (`xyz`, sign `w` = +-1) per record, in record order; shared by the
    /// materials of a scene.
    pub tangents: std::sync::Arc<[[f32; 4]]>,
}

impl Bump {
    /// Checks the parts and makes the map RGBA8; `what` names the map in errors.
    pub fn new(kind: BumpKind, scale: f64, map: Texture2D, what: &str) -> anyhow::Result<Self> {
        anyhow::ensure!(
            scale.is_finite() && (scale as f32).is_finite(),
            "{} {what}: scale {scale} is not finite",
            kind.flag()
        );
        anyhow::ensure!(
            map.format == Format::Rgba8,
            "{} {what}: the map is {}, expected rgba8 (load it as linear data)",
            kind.flag(),
            map.format
        );
        Ok(Self {
            kind,
            scale: scale as f32,
            map: std::sync::Arc::new(map),
            tangents: std::sync::Arc::from(Vec::new()),
        })
    }

    /// The GPU block with the colour sampler's origin (`flip`: lower-left).
    pub fn block(&self, flip: bool) -> BumpBlock {
        BumpBlock {
            kind: self.kind as u32,
            width: self.map.width,
            height: self.map.height,
            flip: flip as u32,
            scale: self.scale,
            pad: [0; 3],
        }
    }

    /// Channel `c` of texel `(x, y)` (row 0 first) as the shader reads it: `t / 255` in f32.
    pub fn texel(&self, x: u32, y: u32, c: usize) -> f32 {
        let i = (y as usize * self.map.width as usize + x as usize) * 4 + c;
        self.map.data[i] as f32 / 255.0
    }
}
