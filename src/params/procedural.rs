//! Parameters of the procedural textures (`shaders/procedural.comp`,
//! `reference::procedural`): integer-only definitions, so GPU and CPU agree bit for bit.

use bytemuck::{Pod, Zeroable};

/// Which procedural texture.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum ProceduralKind {
    /// `cells_x` x `cells_y` squares alternating `color_a` / `color_b`.
    Checkerboard = 0,
    /// Latitude/longitude lines like the seed's world-map texture (Abb. 7): `cells_x` meridians,
    /// `cells_y` parallels, `line_px` wide, the prime meridian and the equator in `color_accent`,
    /// over a background graded from `color_a` (top row) to `color_b` (bottom row).
    UvGrid = 1,
}

impl ProceduralKind {
    /// The name used on the command line and in `procedural:NAME`.
    pub fn name(self) -> &'static str {
        match self {
            ProceduralKind::Checkerboard => "checkerboard",
            ProceduralKind::UvGrid => "uv-grid",
        }
    }
}

/// Largest side of a procedural texture (keeps every product in the shader below 2^32).
pub const MAX_PROCEDURAL_SIZE: u32 = 16384;

/// One procedural texture, shared by the shader (push constants) and the CPU reference.
/// Colours are packed RGBA8, red in the low byte.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Pod, Zeroable)]
pub struct ProceduralParams {
    /// Width in texels.
    pub width: u32,
    /// Height in texels.
    pub height: u32,
    /// [`ProceduralKind`] as u32.
    pub kind: u32,
    /// Squares across, or meridians.
    pub cells_x: u32,
    /// Squares down, or parallels.
    pub cells_y: u32,
    /// Line width in texels (uv grid).
    pub line_px: u32,
    /// First row of this dispatch (the GPU op splits large textures into row runs that each
    /// fit one storage-buffer binding); the reference ignores it.
    pub row_base: u32,
    /// Padding to a 16-byte boundary.
    pub _pad: u32,
    /// First colour.
    pub color_a: u32,
    /// Second colour.
    pub color_b: u32,
    /// Line colour.
    pub color_line: u32,
    /// Equator / prime-meridian colour.
    pub color_accent: u32,
}

const _: () = assert!(std::mem::size_of::<ProceduralParams>() == 48);

/// Packs an RGBA8 colour, red in the low byte (the byte order of an RGBA8 texel in memory).
pub const fn rgba(r: u8, g: u8, b: u8, a: u8) -> u32 {
    r as u32 | (g as u32) << 8 | (b as u32) << 16 | (a as u32) << 24
}

impl ProceduralParams {
    /// A black and white checkerboard of `cells` x `cells` squares.
    pub fn checkerboard(width: u32, height: u32, cells: u32) -> Self {
        Self {
            width,
            height,
            kind: ProceduralKind::Checkerboard as u32,
            cells_x: cells,
            cells_y: cells,
            line_px: 1,
            row_base: 0,
            _pad: 0,
            color_a: rgba(235, 235, 235, 255),
            color_b: rgba(30, 30, 30, 255),
            color_line: 0,
            color_accent: 0,
        }
    }

    /// A latitude/longitude grid every 15 degrees (24 meridians, 12 parallels) on a sea-blue
    /// background, for the globe.
    pub fn uv_grid(width: u32, height: u32) -> Self {
        Self {
            width,
            height,
            kind: ProceduralKind::UvGrid as u32,
            cells_x: 24,
            cells_y: 12,
            line_px: (width / 512).max(1),
            row_base: 0,
            _pad: 0,
            color_a: rgba(40, 90, 160, 255),
            color_b: rgba(10, 40, 90, 255),
            color_line: rgba(250, 250, 250, 255),
            color_accent: rgba(230, 40, 40, 255),
        }
    }

    /// The kind, or `None` for an unknown value.
    pub fn kind(&self) -> Option<ProceduralKind> {
        match self.kind {
            0 => Some(ProceduralKind::Checkerboard),
            1 => Some(ProceduralKind::UvGrid),
            _ => None,
        }
    }

    /// Checks the ranges the integer definitions rely on.
    pub fn validate(&self) -> Result<(), String> {
        let (w, h) = (self.width, self.height);
        if w == 0 || h == 0 || w > MAX_PROCEDURAL_SIZE || h > MAX_PROCEDURAL_SIZE {
            return Err(format!(
                "procedural texture size {w}x{h} outside 1..={MAX_PROCEDURAL_SIZE}"
            ));
        }
        if self.kind().is_none() {
            return Err(format!("unknown procedural kind {}", self.kind));
        }
        if self.cells_x == 0 || self.cells_y == 0 || self.line_px == 0 {
            return Err("cells and line width must be at least 1".into());
        }
        if self.cells_x > w || self.cells_y > h {
            return Err(format!(
                "{}x{} cells do not fit a {w}x{h} texture",
                self.cells_x, self.cells_y
            ));
        }
        if self.kind == ProceduralKind::UvGrid as u32
            && (self.cells_x * self.line_px > w || self.cells_y * self.line_px > h)
        {
            return Err(format!(
                "{} lines {} texels wide do not fit a {w}x{h} texture",
                self.cells_x.max(self.cells_y),
                self.line_px
            ));
        }
        Ok(())
    }
}
