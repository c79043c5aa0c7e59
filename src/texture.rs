//! Textures as plain data: 2D textures ([`Texture2D`]) and volumes ([`Volume`]) in the formats
//! texmap samples, loaded from image files or raw voxel files, or made procedurally.
//!
//! Texels are stored tightly packed in the byte layout of the matching `VkFormat`, rows top to
//! bottom (the first row of an image file is row 0), x fastest, then y, then z. The same bytes
//! go to the `VkImage` the GLSL sampler reads with texelFetch and the driver oracle samples
//! (sRGB: an extra unorm image, so the GLSL sampler sees the codes undecoded).

use std::fmt;
use std::path::Path;
use std::str::FromStr;

use anyhow::{bail, ensure, Context, Result};

/// Texel formats.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Format {
    /// `R8G8B8A8_UNORM`: texel `t` reads `t / 255`.
    Rgba8 = 0,
    /// `R8G8B8A8_SRGB`: colour channels decoded to linear before filtering, alpha linear.
    Rgba8Srgb = 1,
    /// `R32_SFLOAT`: reads `(r, 0, 0, 1)`.
    R32f = 2,
    /// `R32G32B32A32_SFLOAT`.
    Rgba32f = 3,
    /// `R8_UNORM` (volumes only): reads `(t / 255, 0, 0, 1)`.
    R8 = 4,
}

impl Format {
    /// All formats, in code order.
    pub const ALL: [Format; 5] = [
        Format::Rgba8,
        Format::Rgba8Srgb,
        Format::R32f,
        Format::Rgba32f,
        Format::R8,
    ];

    /// The format with this code (`Sample2dParams::format`, the GLSL `FORMAT` define).
    pub fn from_code(code: u32) -> Result<Self> {
        Self::ALL
            .get(code as usize)
            .copied()
            .ok_or_else(|| anyhow::anyhow!("unknown format code {code}"))
    }

    /// The command-line name.
    pub fn name(self) -> &'static str {
        match self {
            Format::Rgba8 => "rgba8",
            Format::Rgba8Srgb => "rgba8-srgb",
            Format::R32f => "r32f",
            Format::Rgba32f => "rgba32f",
            Format::R8 => "r8",
        }
    }

    /// Bytes per texel.
    pub fn texel_bytes(self) -> usize {
        match self {
            Format::Rgba8 | Format::Rgba8Srgb | Format::R32f => 4,
            Format::Rgba32f => 16,
            Format::R8 => 1,
        }
    }

    /// Channels stored (the rest read as Vulkan's defaults g = b = 0, a = 1).
    pub fn channels(self) -> usize {
        match self {
            Format::R32f | Format::R8 => 1,
            _ => 4,
        }
    }

    /// Whether texels are 8-bit unsigned normalised integers (exact integer filtering).
    pub fn is_unorm8(self) -> bool {
        matches!(self, Format::Rgba8 | Format::R8)
    }

    /// Whether values are 8-bit (unorm or sRGB), so one LSB is 1/255 before decoding.
    pub fn is_8bit(self) -> bool {
        matches!(self, Format::Rgba8 | Format::Rgba8Srgb | Format::R8)
    }
}

impl fmt::Display for Format {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Format {
    type Err = anyhow::Error;
    fn from_str(s: &str) -> Result<Self> {
        Self::ALL
            .iter()
            .copied()
            .find(|f| f.name() == s)
            .ok_or_else(|| {
                anyhow::anyhow!(
                    "unknown format {s:?}: expected rgba8, rgba8-srgb, r32f, rgba32f or r8"
                )
            })
    }
}

/// sRGB decode (IEC 61966-2-1), `c` in [0, 1].
pub fn srgb_to_linear(c: f64) -> f64 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// sRGB encode, the inverse of [`srgb_to_linear`]; `l` is clamped to [0, 1].
pub fn linear_to_srgb(l: f64) -> f64 {
    let l = l.clamp(0.0, 1.0);
    if l <= 0.0031308 {
        12.92 * l
    } else {
        1.055 * l.powf(1.0 / 2.4) - 0.055
    }
}

/// The decoded value of every 8-bit sRGB code, rounded to f32: the table the GLSL sampler reads.
pub fn srgb_decode_table() -> Vec<f32> {
    (0..256)
        .map(|t| srgb_to_linear(t as f64 / 255.0) as f32)
        .collect()
}

/// Reads texel `index` of `data` (in `format`) as linear normalised RGBA, missing channels as
/// Vulkan defines them (g = b = 0, a = 1).
fn texel_linear(format: Format, data: &[u8], index: usize) -> [f64; 4] {
    let o = index * format.texel_bytes();
    let f32_at = |k: usize| f32::from_le_bytes(data[o + 4 * k..o + 4 * k + 4].try_into().unwrap());
    match format {
        Format::Rgba8 => [0, 1, 2, 3].map(|c| data[o + c] as f64 / 255.0),
        Format::Rgba8Srgb => [
            srgb_to_linear(data[o] as f64 / 255.0),
            srgb_to_linear(data[o + 1] as f64 / 255.0),
            srgb_to_linear(data[o + 2] as f64 / 255.0),
            data[o + 3] as f64 / 255.0,
        ],
        Format::R32f => [f32_at(0) as f64, 0.0, 0.0, 1.0],
        Format::Rgba32f => [0, 1, 2, 3].map(|k| f32_at(k) as f64),
        Format::R8 => [data[o] as f64 / 255.0, 0.0, 0.0, 1.0],
    }
}

/// Reads an 8-bit unorm texel as integers 0..=255 (missing channels: g = b = 0, a = 255).
fn texel_unorm8(format: Format, data: &[u8], index: usize) -> Option<[u32; 4]> {
    let o = index * format.texel_bytes();
    match format {
        Format::Rgba8 => Some([0, 1, 2, 3].map(|c| data[o + c] as u32)),
        Format::R8 => Some([data[o] as u32, 0, 0, 255]),
        _ => None,
    }
}

/// Encodes linear RGBA values into `format`'s bytes (8-bit formats round to nearest, sRGB
/// encodes the colour channels; channels a format lacks are dropped).
fn encode_texel(format: Format, rgba: [f64; 4], out: &mut Vec<u8>) {
    let unorm = unorm8_of;
    match format {
        Format::Rgba8 => out.extend(rgba.map(unorm)),
        Format::Rgba8Srgb => {
            for c in &rgba[..3] {
                out.push(unorm(linear_to_srgb(*c)));
            }
            out.push(unorm(rgba[3]));
        }
        Format::R32f => out.extend((rgba[0] as f32).to_le_bytes()),
        Format::Rgba32f => {
            for c in rgba {
                out.extend((c as f32).to_le_bytes());
            }
        }
        Format::R8 => out.push(unorm(rgba[0])),
    }
}

/// A small deterministic generator (SplitMix64) for procedural content and test coordinates.
#[derive(Clone, Debug)]
pub struct Rng(u64);

impl Rng {
    /// A generator from a seed.
    pub fn new(seed: u64) -> Self {
        Self(seed ^ 0x5DEE_CE66_D1CE_4E5B)
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1) with 53 random bits.
    pub fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in [lo, hi).
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }
}

/// Checks a texture extent: every side at least 1 and at most `limit`.
pub fn check_extent(what: &str, size: &[u32], limit: u32) -> Result<()> {
    for (axis, &n) in ["width", "height", "depth"].iter().zip(size) {
        ensure!(
            n >= 1,
            "{what}: {axis} is 0; a texture needs at least one texel"
        );
        ensure!(
            n <= limit,
            "{what}: {axis} {n} exceeds the limit of {limit} texels per side"
        );
    }
    Ok(())
}

/// Sides above this are refused even on the CPU (the largest Vulkan 2D limit in practice).
pub const CPU_MAX_2D: u32 = 32768;
/// Volume sides above this are refused even on the CPU.
pub const CPU_MAX_3D: u32 = 4096;

/// Bytes of `size` texels of `format`, in u64 (a 4096^3 rgba32f volume is 1 TiB).
pub fn texel_bytes_of(size: &[u32], format: Format) -> u64 {
    size.iter().fold(format.texel_bytes() as u64, |n, &s| {
        n.saturating_mul(s as u64)
    })
}

/// Refuses, before anything is allocated, `size` texels of `format` that the host memory
/// budget cannot hold ([`crate::budget`]); `what` names them.
pub fn check_texels(what: &str, size: &[u32], format: Format) -> Result<()> {
    let dims: Vec<String> = size.iter().map(u32::to_string).collect();
    crate::budget::Estimate::host(texel_bytes_of(size, format))
        .check(&format!("{what} {} {format}", dims.join("x")), None)?;
    Ok(())
}

/// Opens an image file within the host memory budget ([`crate::budget`]): a directory or a
/// missing file is named as such, the decoded size is estimated from the header and refused
/// with the numbers when it does not fit, and the decoder's own limit is the same budget.
pub fn open_image(path: &Path) -> Result<image::DynamicImage> {
    if path.is_dir() {
        bail!("{}: is a directory, not an image file", path.display());
    }
    let reader = image::ImageReader::open(path)
        .with_context(|| format!("cannot open {}", path.display()))?
        .with_guessed_format()
        .with_context(|| format!("cannot read {}", path.display()))?;
    let budget = crate::budget::host_limit();
    let (w, h) = reader
        .into_dimensions()
        .with_context(|| format!("{}: not a readable image (PNG, JPEG, ...)", path.display()))?;
    // The decoded pixels (up to 16 bytes each, RGBA f32) and one converted copy of them.
    let est = crate::budget::Estimate::host(w as u64 * h as u64 * 32);
    est.check(&format!("decoding {} ({w}x{h})", path.display()), None)?;
    let mut reader = image::ImageReader::open(path)
        .with_context(|| format!("cannot open {}", path.display()))?
        .with_guessed_format()
        .with_context(|| format!("cannot read {}", path.display()))?;
    let jpeg = reader.format() == Some(image::ImageFormat::Jpeg);
    let mut limits = image::Limits::default();
    limits.max_alloc = Some(budget);
    reader.limits(limits);
    let img = reader.decode().map_err(|e| match e {
        image::ImageError::Limits(l) => anyhow::anyhow!(
            "{}: decoding it exceeds the memory limit of {} ({l}); raise --memory-limit \
             (TEXMAP_MEMORY_LIMIT)",
            path.display(),
            crate::budget::mib(budget)
        ),
        e => anyhow::Error::new(e).context(format!(
            "{}: not a readable image (PNG, JPEG, ...)",
            path.display()
        )),
    })?;
    if jpeg {
        let bytes =
            std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
        ensure!(
            jpeg_is_complete(&bytes),
            "{}: the JPEG is truncated (its last scan has no end-of-image marker): its missing \
             rows would decode as grey",
            path.display()
        );
    }
    Ok(img)
}

/// Whether a JPEG's last scan (the last SOS marker, `FF DA`) is followed by the end-of-image
/// marker (`FF D9`). The decoder pads a file cut short with grey rather than failing; inside
/// entropy-coded data `FF` is only ever followed by `00` or a restart marker, so neither marker
/// can appear there by chance, and anything after the EOI (trailing bytes) is allowed.
fn jpeg_is_complete(bytes: &[u8]) -> bool {
    let find_last = |m: u8| bytes.windows(2).rposition(|w| w == [0xFF, m]);
    match (find_last(0xDA), find_last(0xD9)) {
        (Some(sos), Some(eoi)) => eoi > sos,
        _ => false,
    }
}

/// A 2D texture.
#[derive(Clone, Debug, PartialEq)]
pub struct Texture2D {
    /// Width in texels.
    pub width: u32,
    /// Height in texels.
    pub height: u32,
    /// Texel format.
    pub format: Format,
    /// Tightly packed texels, row 0 first.
    pub data: Vec<u8>,
}

impl Texture2D {
    /// Wraps texel bytes, checking the size matches.
    pub fn new(width: u32, height: u32, format: Format, data: Vec<u8>) -> Result<Self> {
        ensure!(format != Format::R8, "format r8 is for volumes only");
        check_extent("texture", &[width, height], CPU_MAX_2D)?;
        let want = width as usize * height as usize * format.texel_bytes();
        ensure!(
            data.len() == want,
            "texture {width}x{height} {format}: {} bytes given, {want} expected",
            data.len()
        );
        Ok(Self {
            width,
            height,
            format,
            data,
        })
    }

    /// Builds a texture from a function of the texel position giving linear RGBA.
    pub fn from_fn(
        width: u32,
        height: u32,
        format: Format,
        mut f: impl FnMut(u32, u32) -> [f64; 4],
    ) -> Result<Self> {
        check_extent("texture", &[width, height], CPU_MAX_2D)?;
        check_texels("texture", &[width, height], format)?;
        let mut data = Vec::with_capacity(width as usize * height as usize * format.texel_bytes());
        for y in 0..height {
            for x in 0..width {
                encode_texel(format, f(x, y), &mut data);
            }
        }
        Self::new(width, height, format, data)
    }

    /// Loads an image file (anything the `image` crate reads: PNG, JPEG). 8-bit formats keep
    /// the file's 8-bit values as stored (`rgba8-srgb` reinterprets them as sRGB codes); float
    /// formats take the file's values scaled to [0, 1] (r32f: the red channel).
    pub fn load(path: &Path, format: Format) -> Result<Self> {
        let img = open_image(path)?;
        let (width, height) = (img.width(), img.height());
        check_extent(&path.display().to_string(), &[width, height], CPU_MAX_2D)?;
        let data = match format {
            Format::Rgba8 | Format::Rgba8Srgb => img.to_rgba8().into_raw(),
            Format::R32f | Format::Rgba32f => {
                let px = img.to_rgba32f().into_raw();
                let mut out = Vec::with_capacity(px.len() * 4);
                for texel in px.chunks_exact(4) {
                    let take = if format == Format::R32f { 1 } else { 4 };
                    for c in &texel[..take] {
                        out.extend(c.to_le_bytes());
                    }
                }
                out
            }
            Format::R8 => bail!("format r8 is for volumes only"),
        };
        Self::new(width, height, format, data)
            .with_context(|| format!("loading {}", path.display()))
    }

    /// Loads `procedural:NAME[:WxH]` or an image file.
    pub fn open(spec: &str, format: Format) -> Result<Self> {
        match spec.strip_prefix("procedural:") {
            Some(rest) => Self::procedural(rest, format),
            None => Self::load(Path::new(spec), format),
        }
    }

    /// The size `spec` (`procedural:NAME[:WxH]` or an image file) will have, read from the
    /// spec or the file's header without decoding it, so a request can be sized first.
    pub fn planned_size(spec: &str) -> Result<(u32, u32)> {
        match spec.strip_prefix("procedural:") {
            Some(rest) => {
                let (name, size) = match rest.split_once(':') {
                    Some((n, s)) => (n, Some(parse_size2(s)?)),
                    None => (rest, None),
                };
                Ok(size.unwrap_or(match name {
                    "uv-grid" => (256, 128),
                    "texel-grid" => (8, 8),
                    _ => (64, 64),
                }))
            }
            None => {
                let path = Path::new(spec);
                if path.is_dir() {
                    bail!("{spec}: is a directory, not an image file");
                }
                image::ImageReader::open(path)
                    .with_context(|| format!("cannot open {spec}"))?
                    .with_guessed_format()
                    .with_context(|| format!("cannot read {spec}"))?
                    .into_dimensions()
                    .with_context(|| format!("{spec}: not a readable image (PNG, JPEG, ...)"))
            }
        }
    }

    /// A procedural texture `NAME[:WxH]`: `checker` (8x8 cells, default 64x64), `uv-grid`
    /// (u in red, v in green, lines every 1/8, latitude/longitude lines every 30 degrees,
    /// default 256x128), `texel-grid` (alternating texels of two colours, default 8x8).
    pub fn procedural(spec: &str, format: Format) -> Result<Self> {
        let (name, size) = match spec.split_once(':') {
            Some((n, s)) => (n, Some(parse_size2(s)?)),
            None => (spec, None),
        };
        if let (true, Some((w, h))) = (
            matches!(name, "checker" | "checkerboard" | "uv-grid" | "texel-grid"),
            size,
        ) {
            // Named by the spec, before any texel is made.
            check_extent(&format!("procedural:{spec}"), &[w, h], CPU_MAX_2D)?;
            check_texels(&format!("procedural:{name}"), &[w, h], format)?;
        }
        match name {
            "checker" | "checkerboard" => {
                let (w, h) = size.unwrap_or((64, 64));
                let cell = (w.max(h) / 8).max(1);
                Self::from_fn(w, h, format, |x, y| {
                    if (x / cell + y / cell) % 2 == 0 {
                        [0.9, 0.9, 0.85, 1.0]
                    } else {
                        [0.1, 0.15, 0.4, 1.0]
                    }
                })
            }
            "uv-grid" => {
                let (w, h) = size.unwrap_or((256, 128));
                Self::from_fn(w, h, format, |x, y| uv_grid_texel(x, y, w, h))
            }
            "texel-grid" => {
                let (w, h) = size.unwrap_or((8, 8));
                Self::from_fn(w, h, format, |x, y| {
                    if (x + y) % 2 == 0 {
                        [1.0, 0.55, 0.0, 1.0]
                    } else {
                        [0.0, 0.2, 0.6, 1.0]
                    }
                })
            }
            _ => bail!(
                "unknown procedural texture {name:?}: expected checker, uv-grid or texel-grid"
            ),
        }
    }

    /// Random texels (seeded): 8-bit formats get every code 0..=255, float formats values in
    /// [-0.5, 1.5] so filtering is exercised beyond the unit range.
    pub fn random(width: u32, height: u32, format: Format, seed: u64) -> Result<Self> {
        check_extent("texture", &[width, height], CPU_MAX_2D)?;
        check_texels("random texture", &[width, height], format)?;
        let mut rng = Rng::new(seed);
        let n = width as usize * height as usize;
        let data = random_bytes(format, n, &mut rng);
        Self::new(width, height, format, data)
    }

    /// Texel (x, y) as linear normalised RGBA.
    pub fn texel(&self, x: u32, y: u32) -> [f64; 4] {
        texel_linear(self.format, &self.data, (y * self.width + x) as usize)
    }

    /// Texel (x, y) as 8-bit integers, for unorm8 formats.
    pub fn texel_unorm8(&self, x: u32, y: u32) -> Option<[u32; 4]> {
        texel_unorm8(self.format, &self.data, (y * self.width + x) as usize)
    }

    /// The same texels in another format (8-bit to float divides by 255; float to 8-bit
    /// rounds; sRGB and unorm share codes, so switching between them keeps the bytes).
    pub fn convert(&self, format: Format) -> Result<Self> {
        if format == self.format
            || (self.format.is_8bit() && format.is_8bit() && format != Format::R8)
        {
            return Self::new(self.width, self.height, format, self.data.clone());
        }
        let raw = |x: u32, y: u32| -> [f64; 4] {
            match self.texel_unorm8(x, y) {
                Some(t) => t.map(|c| c as f64 / 255.0),
                None if self.format == Format::Rgba8Srgb => {
                    let o = ((y * self.width + x) * 4) as usize;
                    [0, 1, 2, 3].map(|c| self.data[o + c] as f64 / 255.0)
                }
                None => self.texel(x, y),
            }
        };
        Self::from_fn(self.width, self.height, format, raw)
    }

    /// Largest absolute value over all channels as read (including missing-channel defaults).
    pub fn max_abs(&self) -> f64 {
        let mut m: f64 = 0.0;
        for y in 0..self.height {
            for x in 0..self.width {
                for c in self.texel(x, y) {
                    m = m.max(c.abs());
                }
            }
        }
        m
    }
}

fn random_bytes(format: Format, n: usize, rng: &mut Rng) -> Vec<u8> {
    let bytes = n * format.texel_bytes();
    let mut data = Vec::with_capacity(bytes);
    while data.len() < bytes {
        match format {
            Format::R32f | Format::Rgba32f => {
                let v = rng.range(-0.5, 1.5) as f32;
                data.extend(v.to_le_bytes());
            }
            _ => data.push((rng.next_u64() >> 56) as u8),
        }
    }
    data
}

/// The uv-grid pattern: a u/v colour ramp, fine lines every 1/8, and latitude/longitude lines
/// every 30 degrees (the equator and prime meridian thicker), as the seed's world-map figure.
fn uv_grid_texel(x: u32, y: u32, w: u32, h: u32) -> [f64; 4] {
    let u = (x as f64 + 0.5) / w as f64;
    let v = (y as f64 + 0.5) / h as f64;
    let near = |t: f64, step: f64, n: u32, width: f64| {
        let k = (t / step).round() * step;
        ((t - k) * n as f64).abs() < width
    };
    // Longitude lines every 30 degrees (1/12 of u), latitude every 30 degrees (1/6 of v).
    let meridian = near(u, 1.0 / 12.0, w, 0.75);
    let parallel = near(v, 1.0 / 6.0, h, 0.75);
    let major = near(u, 0.5, w, 1.5) || near(v, 0.5, h, 1.5);
    let fine = near(u, 1.0 / 8.0, w, 0.5) || near(v, 1.0 / 8.0, h, 0.5);
    if major {
        [1.0, 1.0, 1.0, 1.0]
    } else if meridian || parallel {
        [0.05, 0.05, 0.05, 1.0]
    } else if fine {
        [0.5, 0.5, 0.5, 1.0]
    } else {
        [0.2 + 0.7 * u, 0.2 + 0.7 * (1.0 - v), 0.45, 1.0]
    }
}

/// Parses `WxH`.
pub fn parse_size2(s: &str) -> Result<(u32, u32)> {
    let v = parse_dims(s, 2)?;
    Ok((v[0], v[1]))
}

/// Parses `WxH` (n = 2) or `WxHxD` (n = 3); every side at least 1.
pub fn parse_dims(s: &str, n: usize) -> Result<Vec<u32>> {
    let parts: Vec<&str> = s.split('x').collect();
    ensure!(
        parts.len() == n,
        "size {s:?}: expected {} numbers separated by 'x'",
        n
    );
    parts
        .iter()
        .map(|p| {
            let v: u32 = p
                .trim()
                .parse()
                .map_err(|_| anyhow::anyhow!("size {s:?}: {p:?} is not a whole number"))?;
            ensure!(v >= 1, "size {s:?}: every side must be at least 1");
            Ok(v)
        })
        .collect()
}

/// A volume (3D) texture.
#[derive(Clone, Debug, PartialEq)]
pub struct Volume {
    /// Size in voxels, x, y, z.
    pub size: [u32; 3],
    /// Voxel format.
    pub format: Format,
    /// Tightly packed voxels, x fastest, then y, then z.
    pub data: Vec<u8>,
}

impl Volume {
    /// Wraps voxel bytes, checking the size matches.
    pub fn new(size: [u32; 3], format: Format, data: Vec<u8>) -> Result<Self> {
        ensure!(
            format != Format::Rgba8Srgb,
            "format rgba8-srgb is not offered for volumes (r8, rgba8, r32f, rgba32f)"
        );
        check_extent("volume", &size, CPU_MAX_3D)?;
        let want = size.iter().map(|&s| s as usize).product::<usize>() * format.texel_bytes();
        ensure!(
            data.len() == want,
            "volume {}x{}x{} {format}: {} bytes given, {want} expected",
            size[0],
            size[1],
            size[2],
            data.len()
        );
        Ok(Self { size, format, data })
    }

    /// Builds a volume from a function of the voxel position giving linear RGBA.
    pub fn from_fn(
        size: [u32; 3],
        format: Format,
        mut f: impl FnMut(u32, u32, u32) -> [f64; 4],
    ) -> Result<Self> {
        check_extent("volume", &size, CPU_MAX_3D)?;
        check_texels("volume", &size, format)?;
        let mut data = Vec::with_capacity(texel_bytes_of(&size, format) as usize);
        for z in 0..size[2] {
            for y in 0..size[1] {
                for x in 0..size[0] {
                    encode_texel(format, f(x, y, z), &mut data);
                }
            }
        }
        Self::new(size, format, data)
    }

    /// Reads a raw voxel file: `size` voxels of `format`, x fastest; the file size must match.
    pub fn load_raw(path: &Path, size: [u32; 3], format: Format) -> Result<Self> {
        check_extent(&path.display().to_string(), &size, CPU_MAX_3D)?;
        check_texels(&format!("raw volume {}", path.display()), &size, format)?;
        let want = size.iter().map(|&s| s as u64).product::<u64>() * format.texel_bytes() as u64;
        if path.is_dir() {
            bail!("{}: is a directory, not a raw volume file", path.display());
        }
        let meta = std::fs::metadata(path)
            .with_context(|| format!("cannot read raw volume {}", path.display()))?;
        ensure!(
            meta.len() == want,
            "{}: file is {} bytes, but {}x{}x{} {format} needs exactly {want}",
            path.display(),
            meta.len(),
            size[0],
            size[1],
            size[2]
        );
        let data = std::fs::read(path)
            .with_context(|| format!("cannot read raw volume {}", path.display()))?;
        Self::new(size, format, data).with_context(|| format!("loading {}", path.display()))
    }

    /// Loads `procedural:NAME` (sized by `size`) or a raw file of `size` voxels.
    pub fn open(spec: &str, size: [u32; 3], format: Format) -> Result<Self> {
        match spec.strip_prefix("procedural:") {
            Some(name) => Self::procedural(name, size, format),
            None => Self::load_raw(Path::new(spec), size, format),
        }
    }

    /// A procedural volume: `checker` (2x2x2 blocks of alternating colour), `sphere` (a
    /// smooth ball, bright inside), `rgb-cube` (r, g, b ramps along x, y, z), `random`.
    pub fn procedural(name: &str, size: [u32; 3], format: Format) -> Result<Self> {
        if matches!(name, "checker" | "sphere" | "rgb-cube" | "random") {
            // Named by the spec, before any voxel is made.
            check_extent(&format!("procedural:{name}"), &size, CPU_MAX_3D)?;
            check_texels(&format!("procedural:{name}"), &size, format)?;
        }
        let centre = |i: u32, n: u32| (i as f64 + 0.5) / n as f64;
        match name {
            "checker" => Self::from_fn(size, format, |x, y, z| {
                let cell = |i: u32, n: u32| (i * 4 / n.max(1)) % 2;
                if (cell(x, size[0]) + cell(y, size[1]) + cell(z, size[2])) % 2 == 0 {
                    [0.95, 0.8, 0.2, 1.0]
                } else {
                    [0.1, 0.2, 0.7, 1.0]
                }
            }),
            "sphere" => Self::from_fn(size, format, |x, y, z| {
                let d = ((centre(x, size[0]) - 0.5).powi(2)
                    + (centre(y, size[1]) - 0.5).powi(2)
                    + (centre(z, size[2]) - 0.5).powi(2))
                .sqrt();
                let v = (1.0 - d / 0.45).clamp(0.0, 1.0);
                [v, v * v, 0.3 + 0.4 * v, 1.0]
            }),
            "rgb-cube" => Self::from_fn(size, format, |x, y, z| {
                [
                    centre(x, size[0]),
                    centre(y, size[1]),
                    centre(z, size[2]),
                    1.0,
                ]
            }),
            "random" => {
                check_extent("volume", &size, CPU_MAX_3D)?;
                let n = size.iter().map(|&s| s as usize).product();
                let data = random_bytes(format, n, &mut Rng::new(0x0107));
                Self::new(size, format, data)
            }
            _ => bail!(
                "unknown procedural volume {name:?}: expected checker, sphere, rgb-cube or random"
            ),
        }
    }

    /// Random voxels (seeded), as [`Texture2D::random`].
    pub fn random(size: [u32; 3], format: Format, seed: u64) -> Result<Self> {
        check_extent("volume", &size, CPU_MAX_3D)?;
        check_texels("random volume", &size, format)?;
        let n = size.iter().map(|&s| s as usize).product();
        let data = random_bytes(format, n, &mut Rng::new(seed));
        Self::new(size, format, data)
    }

    fn index(&self, x: u32, y: u32, z: u32) -> usize {
        ((z as usize * self.size[1] as usize) + y as usize) * self.size[0] as usize + x as usize
    }

    /// Voxel (x, y, z) as linear normalised RGBA.
    pub fn texel(&self, x: u32, y: u32, z: u32) -> [f64; 4] {
        texel_linear(self.format, &self.data, self.index(x, y, z))
    }

    /// Voxel (x, y, z) as 8-bit integers, for unorm8 formats.
    pub fn texel_unorm8(&self, x: u32, y: u32, z: u32) -> Option<[u32; 4]> {
        texel_unorm8(self.format, &self.data, self.index(x, y, z))
    }

    /// Largest absolute value over all channels as read.
    pub fn max_abs(&self) -> f64 {
        let n = self.data.len() / self.format.texel_bytes();
        (0..n)
            .flat_map(|i| texel_linear(self.format, &self.data, i))
            .fold(0.0, |m, c| m.max(c.abs()))
    }
}

/// Writes linear RGBA samples (row-major, `width * height`) as an 8-bit PNG; `srgb_encode`
/// encodes colour channels to sRGB first (for results of sRGB textures, which are linear).
pub fn write_png(
    path: &Path,
    width: u32,
    height: u32,
    rgba: &[[f32; 4]],
    srgb_encode: bool,
) -> Result<()> {
    ensure!(
        rgba.len() == width as usize * height as usize,
        "write_png: {} samples for a {width}x{height} image",
        rgba.len()
    );
    let mut bytes = Vec::with_capacity(rgba.len() * 4);
    for px in rgba {
        for (c, &v) in px.iter().enumerate() {
            bytes.push(if srgb_encode && c < 3 {
                let v = if v.is_nan() { 0.0 } else { v as f64 };
                unorm8_of(linear_to_srgb(v))
            } else {
                unorm8_code(v)
            });
        }
    }
    write_rgba8(path, width, height, bytes)
}

/// The 8-bit code [`write_png`] writes for the channel value `v` without the sRGB encoding:
/// `round(clamp(v, 0, 1) * 255)` in f64 (ties away from zero), NaN as 0.
pub fn unorm8_code(v: f32) -> u8 {
    unorm8_of(if v.is_nan() { 0.0 } else { v as f64 })
}

/// `round(clamp(v, 0, 1) * 255)`, ties away from zero.
fn unorm8_of(v: f64) -> u8 {
    (v.clamp(0.0, 1.0) * 255.0).round() as u8
}

/// One pixel's four [`unorm8_code`]s as the little-endian word of [`write_png`]'s RGBA bytes
/// (red in the low byte): the packed colour of `ops::raster::Outputs::Rgba8`.
pub fn rgba8_word(px: [f32; 4]) -> u32 {
    u32::from_le_bytes(px.map(unorm8_code))
}

/// The pixels where the packed frame `words` is not [`rgba8_word`] of the float frame
/// `colours`, a pixel one of them lacks counted as differing: 0 where they agree exactly.
pub fn rgba8_mismatches(words: &[u32], colours: &[[f32; 4]]) -> usize {
    let differ = words
        .iter()
        .zip(colours)
        .filter(|(&w, &c)| w != rgba8_word(c))
        .count();
    differ + words.len().abs_diff(colours.len())
}

/// The image file types texmap writes, by extension: `png` (RGBA) or `jpg`/`jpeg` (RGB: JPEG
/// has no alpha, so it is dropped). Checked before any work, so no empty file is left behind.
pub fn check_image_output(path: &Path) -> Result<()> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    ensure!(
        matches!(ext.as_str(), "png" | "jpg" | "jpeg"),
        "-o {}: expected a .png (or .jpg, without alpha) file",
        path.display()
    );
    if path.is_dir() {
        bail!("-o {}: is a directory", path.display());
    }
    Ok(())
}

/// Creates the folder an output file goes into, as every command that writes a file does.
pub fn create_parent(path: &Path) -> Result<()> {
    if let Some(dir) = path.parent() {
        if !dir.as_os_str().is_empty() {
            std::fs::create_dir_all(dir)
                .with_context(|| format!("cannot create directory {}", dir.display()))?;
        }
    }
    Ok(())
}

/// Writes tightly packed RGBA8 pixels as PNG, or as JPEG without the alpha channel.
pub fn write_rgba8(path: &Path, width: u32, height: u32, bytes: Vec<u8>) -> Result<()> {
    check_image_output(path)?;
    let img = image::RgbaImage::from_raw(width, height, bytes)
        .context("write_png: buffer size mismatch")?;
    create_parent(path)?;
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("");
    if ext.eq_ignore_ascii_case("png") {
        save_image(&img, path)
    } else {
        save_image(&image::DynamicImage::ImageRgba8(img).to_rgb8(), path)
    }
}

/// Writes `img` to `path` in the format of its extension (PNG, JPEG). Unlike
/// `ImageBuffer::save`, whose buffered writer is dropped unflushed (a full disk then passes in
/// silence), the writer is flushed and every error is returned, naming the file.
pub fn save_image<P, C>(img: &image::ImageBuffer<P, C>, path: &Path) -> Result<()>
where
    P: image::Pixel + image::PixelWithColorType,
    [P::Subpixel]: image::EncodableLayout,
    C: std::ops::Deref<Target = [P::Subpixel]>,
{
    use std::io::Write;
    let cannot = || format!("cannot write {}", path.display());
    let format = image::ImageFormat::from_path(path).with_context(cannot)?;
    let file = std::fs::File::create(path).with_context(cannot)?;
    let mut w = std::io::BufWriter::new(file);
    img.write_to(&mut w, format).with_context(cannot)?;
    w.flush().with_context(cannot)?;
    Ok(())
}

/// Texel bytes of one image level as the GPU uploads them: its dimensionality (2: a 2D texture,
/// 3: a volume), extent (2D: depth 1), format and tightly packed bytes.
pub trait ImageData {
    /// 2 or 3.
    fn dims(&self) -> usize;
    /// Width, height, depth.
    fn extent(&self) -> [u32; 3];
    /// Texel format.
    fn format(&self) -> Format;
    /// Tightly packed texels, x fastest.
    fn bytes(&self) -> &[u8];
}

impl ImageData for Texture2D {
    fn dims(&self) -> usize {
        2
    }
    fn extent(&self) -> [u32; 3] {
        [self.width, self.height, 1]
    }
    fn format(&self) -> Format {
        self.format
    }
    fn bytes(&self) -> &[u8] {
        &self.data
    }
}

impl ImageData for Volume {
    fn dims(&self) -> usize {
        3
    }
    fn extent(&self) -> [u32; 3] {
        self.size
    }
    fn format(&self) -> Format {
        self.format
    }
    fn bytes(&self) -> &[u8] {
        &self.data
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn srgb_round_trips_every_code() {
        for t in 0..=255u32 {
            let c = t as f64 / 255.0;
            assert!((linear_to_srgb(srgb_to_linear(c)) - c).abs() < 1e-12, "{t}");
        }
        assert_eq!(srgb_to_linear(1.0), 1.0);
        assert_eq!(srgb_decode_table()[255], 1.0);
    }

    #[test]
    fn formats_read_with_vulkan_defaults() {
        let t = Texture2D::from_fn(2, 1, Format::R32f, |x, _| [x as f64 + 0.25, 9.0, 9.0, 9.0])
            .unwrap();
        assert_eq!(t.texel(1, 0), [1.25, 0.0, 0.0, 1.0]);
        let t = Texture2D::new(1, 1, Format::Rgba8, vec![0, 51, 255, 128]).unwrap();
        assert_eq!(t.texel(0, 0)[1], 0.2);
        assert_eq!(t.texel_unorm8(0, 0), Some([0, 51, 255, 128]));
        let s = t.convert(Format::Rgba8Srgb).unwrap();
        assert_eq!(s.data, t.data);
        assert_eq!(s.texel(0, 0)[3], 128.0 / 255.0);
        let f = t.convert(Format::Rgba32f).unwrap();
        assert_eq!(f.texel(0, 0)[2], 1.0);
    }

    #[test]
    fn bad_sizes_are_clear_errors() {
        assert!(Texture2D::new(0, 4, Format::Rgba8, vec![])
            .unwrap_err()
            .to_string()
            .contains("width is 0"));
        assert!(Texture2D::new(2, 2, Format::Rgba8, vec![0; 15]).is_err());
        assert!(Texture2D::procedural("stripes", Format::Rgba8).is_err());
        assert!(parse_dims("4x0", 2).is_err());
        assert!(parse_dims("4x4", 3).is_err());
        assert_eq!(
            Texture2D::procedural("checker:3x7", Format::Rgba8)
                .unwrap()
                .height,
            7
        );
    }

    #[test]
    fn raw_volume_size_must_match() {
        let dir = std::env::temp_dir().join(format!("texmap-tex-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("v.raw");
        std::fs::write(&p, vec![7u8; 2 * 3 * 4]).unwrap();
        let v = Volume::load_raw(&p, [2, 3, 4], Format::R8).unwrap();
        assert_eq!(v.texel(1, 2, 3), [7.0 / 255.0, 0.0, 0.0, 1.0]);
        let err = Volume::load_raw(&p, [2, 3, 5], Format::R8).unwrap_err();
        assert!(err.to_string().contains("needs exactly 30"), "{err}");
        // A directory is named as one, not as a file of the wrong size.
        let err = Volume::load_raw(&dir, [2, 3, 4], Format::R8).unwrap_err();
        assert!(err.to_string().contains("is a directory"), "{err}");
        let err = Texture2D::load(&dir, Format::Rgba8).unwrap_err();
        assert!(err.to_string().contains("is a directory"), "{err}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn not_an_image_is_named() {
        let dir = std::env::temp_dir().join(format!("texmap-img-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("x.png");
        std::fs::write(&p, b"hello").unwrap();
        let err = Texture2D::load(&p, Format::Rgba8).unwrap_err();
        assert!(format!("{err:#}").contains("x.png"), "{err:#}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
