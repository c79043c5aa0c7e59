//! Parameters of the noise feature (`texmap noise`, `shaders/noise.comp`, `shaders/bake.comp`),
//! shared by the GPU ops (push constants) and the CPU reference.
//!
//! The GLSL mirrors are `NoiseParams` in `shaders/noise.comp` and `BakeParams` in
//! `shaders/bake.comp`: only `u32`/`i32`/`f32` in 16-byte groups, so std430 and `#[repr(C)]`
//! lay them out the same way.

use bytemuck::{Pod, Zeroable};

/// Largest octave count a fractal kind accepts. 16 octaves of lacunarity 2 already reach
/// features 2^15 times finer than the first octave, far below a pixel at any useful scale.
pub const MAX_OCTAVES: u32 = 16;

/// What the noise feature computes. The discriminant is the value stored in
/// [`NoiseParams::kind`] and the `KIND` define of `shaders/noise.comp`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[repr(u32)]
pub enum NoiseKind {
    /// Perlin's improved noise (2002), one octave.
    Perlin = 0,
    /// The seed's gradient-noise sum (Shirley's solid noise), one octave.
    Gradient = 1,
    /// fBm: `sum_{i<N} gain^i * n(lacunarity^i * p)`.
    Fbm = 2,
    /// Turbulence: `sum_{i<N} gain^i * |n(lacunarity^i * p)|` (defaults: `|n(2^i p)| / 2^i`).
    Turbulence = 3,
    /// Marble: `sin(frequency * p.x + amplitude * turbulence(p))`.
    Marble = 4,
    /// Wood: `frac(frequency * length(p.xy) + amplitude * turbulence(p))`.
    Wood = 5,
    /// Clouds: fBm through a soft threshold, `smoothstep(cloud_lo, cloud_hi, fbm(p))`.
    Clouds = 6,
    /// Simplex noise with a table-free integer hash, one octave ([`BaseNoise::Simplex`]).
    Simplex = 7,
}

impl NoiseKind {
    /// The bases the kind runs on: a single-octave kind is its own base, a fractal sum takes
    /// any of the three.
    pub fn bases(self) -> &'static [BaseNoise] {
        match self {
            NoiseKind::Perlin => &[BaseNoise::Improved],
            NoiseKind::Gradient => &[BaseNoise::Gradient],
            NoiseKind::Simplex => &[BaseNoise::Simplex],
            _ => &[BaseNoise::Improved, BaseNoise::Gradient, BaseNoise::Simplex],
        }
    }

    /// Every kind, in discriminant order.
    pub const ALL: [NoiseKind; 8] = [
        NoiseKind::Perlin,
        NoiseKind::Gradient,
        NoiseKind::Fbm,
        NoiseKind::Turbulence,
        NoiseKind::Marble,
        NoiseKind::Wood,
        NoiseKind::Clouds,
        NoiseKind::Simplex,
    ];

    /// The name used on the command line and in case names.
    pub fn name(self) -> &'static str {
        match self {
            NoiseKind::Perlin => "perlin",
            NoiseKind::Gradient => "gradient",
            NoiseKind::Fbm => "fbm",
            NoiseKind::Turbulence => "turbulence",
            NoiseKind::Marble => "marble",
            NoiseKind::Wood => "wood",
            NoiseKind::Clouds => "clouds",
            NoiseKind::Simplex => "simplex",
        }
    }

    /// Parses a command-line name.
    pub fn from_name(name: &str) -> Option<NoiseKind> {
        NoiseKind::ALL.into_iter().find(|k| k.name() == name)
    }

    /// The kind stored in a params struct, if it is a known one.
    pub fn from_u32(v: u32) -> Option<NoiseKind> {
        NoiseKind::ALL.get(v as usize).copied()
    }

    /// Whether the kind sums octaves (and so reads `octaves`, `gain`, `lacunarity`, `base`).
    pub fn is_fractal(self) -> bool {
        !matches!(
            self,
            NoiseKind::Perlin | NoiseKind::Gradient | NoiseKind::Simplex
        )
    }
}

/// The single-octave noise a kind is built from. Stored in [`NoiseParams::base`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[repr(u32)]
pub enum BaseNoise {
    /// Perlin's improved noise (2002).
    Improved = 0,
    /// The seed's gradient-noise sum with random unit gradients (Shirley).
    Gradient = 1,
    /// 3D simplex noise (Perlin 2001, Gustavson's skewed lattice, kernel `(0.6 - r^2)^4`) with
    /// an integer hash of the lattice point instead of a permutation table: `simdnoise` 3's
    /// "gradient" noise (FastNoise SIMD's), times 32, bit for bit. It is defined by its f32
    /// operations at the f32 coordinates (its kernels reach past their simplices, so it is not
    /// continuous and no f64 evaluation bounds it): `reference::noise::simplex` mirrors them.
    Simplex = 2,
}

impl BaseNoise {
    /// The name used by `--base`.
    pub fn name(self) -> &'static str {
        match self {
            BaseNoise::Improved => "perlin",
            BaseNoise::Gradient => "gradient",
            BaseNoise::Simplex => "simplex",
        }
    }

    /// The base stored in a params struct, if known.
    pub fn from_u32(v: u32) -> Option<BaseNoise> {
        match v {
            0 => Some(BaseNoise::Improved),
            1 => Some(BaseNoise::Gradient),
            2 => Some(BaseNoise::Simplex),
            _ => None,
        }
    }
}

/// Everything `shaders/noise.comp` and `reference::noise` need to evaluate one noise field.
///
/// Sample positions: in grid mode (`count == 0`) sample `(i, j, k)` of a `width x height x depth`
/// grid sits at `p = origin + (index + 0.5) * step` per axis (a slice at `z = Z` is `depth = 1`,
/// `step[2] = 0`, `origin[2] = Z`); in points mode (`count > 0`) the coordinates come from a
/// buffer. `dims == 2` evaluates the plane `z = 0` of the 3D function with four lattice corners.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct NoiseParams {
    /// A [`NoiseKind`] discriminant.
    pub kind: u32,
    /// A [`BaseNoise`] discriminant (fractal kinds only).
    pub base: u32,
    /// 2 or 3.
    pub dims: u32,
    /// Octaves summed by the fractal kinds, `1..=MAX_OCTAVES`.
    pub octaves: u32,

    /// Grid width in samples.
    pub width: u32,
    /// Grid height in samples.
    pub height: u32,
    /// Grid depth in samples (1 for an image).
    pub depth: u32,
    /// Number of points in points mode, 0 in grid mode.
    pub count: u32,

    /// Grid origin `(x, y, z, unused)` in noise units.
    pub origin: [f32; 4],
    /// Grid spacing `(x, y, z, unused)` in noise units.
    pub step: [f32; 4],

    /// Amplitude ratio between octaves (fBm, turbulence, clouds).
    pub gain: f32,
    /// Frequency ratio between octaves.
    pub lacunarity: f32,
    /// Marble's and wood's stripe / ring frequency `k`.
    pub frequency: f32,
    /// Marble's and wood's turbulence amplitude `a`.
    pub amplitude: f32,

    /// Clouds: fBm values at or below this are clear sky (0).
    pub cloud_lo: f32,
    /// Clouds: fBm values at or above this are full cloud (1).
    pub cloud_hi: f32,
    /// Grid mode, set by the GPU op per dispatch: the first grid row (of all rows, slices one
    /// after another) this dispatch evaluates. The reference ignores it.
    pub row_base: u32,
    /// Grid mode, per dispatch: the grid row stored at the start of the output buffer
    /// (`row_base` when each dispatch has its own buffer, 0 when they share one).
    pub store_base: u32,
}

const _: () = assert!(std::mem::size_of::<NoiseParams>() == 96);

impl Default for NoiseParams {
    fn default() -> Self {
        NoiseParams {
            kind: NoiseKind::Perlin as u32,
            base: BaseNoise::Improved as u32,
            dims: 3,
            octaves: 1,
            width: 1,
            height: 1,
            depth: 1,
            count: 0,
            origin: [0.0; 4],
            step: [1.0, 1.0, 0.0, 0.0],
            gain: 0.5,
            lacunarity: 2.0,
            frequency: 4.0,
            amplitude: 4.0,
            cloud_lo: -0.1,
            cloud_hi: 0.5,
            row_base: 0,
            store_base: 0,
        }
    }
}

impl NoiseParams {
    /// The kind, or an error naming the bad value.
    pub fn noise_kind(&self) -> anyhow::Result<NoiseKind> {
        NoiseKind::from_u32(self.kind)
            .ok_or_else(|| anyhow::anyhow!("noise params: unknown kind {}", self.kind))
    }

    /// The base noise, or an error naming the bad value.
    pub fn base_noise(&self) -> anyhow::Result<BaseNoise> {
        BaseNoise::from_u32(self.base)
            .ok_or_else(|| anyhow::anyhow!("noise params: unknown base noise {}", self.base))
    }

    /// The octave count actually summed (1 for the single-octave kinds).
    pub fn effective_octaves(&self) -> u32 {
        match NoiseKind::from_u32(self.kind) {
            Some(k) if k.is_fractal() => self.octaves,
            _ => 1,
        }
    }

    /// Each octave's frequency as the shaders compute it: `lacunarity^i` by repeated f32
    /// products (the first is 1), for the octaves they sum (at most [`MAX_OCTAVES`], as they
    /// cap them).
    pub fn shader_frequencies(&self) -> Vec<f32> {
        std::iter::successors(Some(1.0f32), |f| Some(f * self.lacunarity))
            .take(self.effective_octaves().min(MAX_OCTAVES) as usize)
            .collect()
    }

    /// The value range the kind is drawn over (and its PNG mapping): `[-1, 1]` for the single
    /// octaves, `[-A, A]` for fBm and `[0, A]` for turbulence with `A = sum gain^i`, `[-1, 1]`
    /// for marble, `[0, 1]` for wood and clouds.
    pub fn display_range(&self) -> (f64, f64) {
        let amp: f64 = (0..self.effective_octaves())
            .map(|i| (self.gain as f64).abs().powi(i as i32))
            .sum();
        match NoiseKind::from_u32(self.kind) {
            Some(NoiseKind::Fbm) => (-amp, amp),
            Some(NoiseKind::Turbulence) => (0.0, amp),
            Some(NoiseKind::Wood) | Some(NoiseKind::Clouds) => (0.0, 1.0),
            _ => (-1.0, 1.0),
        }
    }

    /// Samples in the grid (grid mode) or points (points mode).
    pub fn sample_count(&self) -> u64 {
        if self.count > 0 {
            self.count as u64
        } else {
            self.width as u64 * self.height as u64 * self.depth as u64
        }
    }

    /// Checks every field a shader or the reference relies on; errors name the field.
    pub fn validate(&self) -> anyhow::Result<()> {
        use anyhow::bail;
        let kind = self.noise_kind()?;
        self.base_noise()?;
        if self.dims != 2 && self.dims != 3 {
            bail!("noise params: dims must be 2 or 3, got {}", self.dims);
        }
        if kind.is_fractal() && (self.octaves == 0 || self.octaves > MAX_OCTAVES) {
            bail!(
                "noise params: octaves must be 1..={MAX_OCTAVES}, got {}",
                self.octaves
            );
        }
        if self.count == 0 && (self.width == 0 || self.height == 0 || self.depth == 0) {
            bail!(
                "noise params: grid size {}x{}x{} has a zero side",
                self.width,
                self.height,
                self.depth
            );
        }
        if self.dims == 2 && self.depth != 1 {
            bail!("noise params: a 2D noise has depth 1, got {}", self.depth);
        }
        let floats = [
            ("origin.x", self.origin[0]),
            ("origin.y", self.origin[1]),
            ("origin.z", self.origin[2]),
            ("step.x", self.step[0]),
            ("step.y", self.step[1]),
            ("step.z", self.step[2]),
            ("gain", self.gain),
            ("lacunarity", self.lacunarity),
            ("frequency", self.frequency),
            ("amplitude", self.amplitude),
            ("cloud_lo", self.cloud_lo),
            ("cloud_hi", self.cloud_hi),
        ];
        for (name, v) in floats {
            if !v.is_finite() {
                bail!("noise params: {name} must be finite, got {v}");
            }
        }
        if kind.is_fractal() {
            if self.lacunarity <= 0.0 || self.lacunarity > 16.0 {
                bail!(
                    "noise params: lacunarity must be in (0, 16], got {}",
                    self.lacunarity
                );
            }
            if self.gain.abs() > 4.0 {
                bail!("noise params: gain must be in [-4, 4], got {}", self.gain);
            }
        }
        if kind == NoiseKind::Clouds && self.cloud_lo >= self.cloud_hi {
            bail!(
                "noise params: cloud_lo ({}) must be below cloud_hi ({})",
                self.cloud_lo,
                self.cloud_hi
            );
        }
        Ok(())
    }
}

/// Parameters of `shaders/bake.comp`: trilinear sampling of a baked `f32` voxel volume.
///
/// The volume holds `vol_size` voxels, voxel `(i, j, k)` centred at
/// `vol_origin + (index + 0.5) * vol_step` in noise units (the grid the noise was baked on).
/// A sample at noise position `p` reads voxel coordinate `u = (p - vol_origin) * vol_inv_step`
/// (unnormalised, texel centres at `index + 0.5`) with clamp-to-edge. Sample positions come from
/// a grid (`count == 0`: `out_origin + (index + 0.5) * out_step`, `out_size` samples) or a
/// points buffer (`count > 0`).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct BakeParams {
    /// Volume size in voxels `(w, h, d, row_base)`; grid mode: `row_base` is the first output
    /// row (of all rows, slices one after another) of this dispatch, stored at the start of
    /// its buffer (set by the GPU op; the reference ignores it).
    pub vol_size: [u32; 4],
    /// Volume origin in noise units `(x, y, z, unused)`.
    pub vol_origin: [f32; 4],
    /// Reciprocal voxel spacing `(1/sx, 1/sy, 1/sz, unused)`.
    pub vol_inv_step: [f32; 4],
    /// Output grid size `(w, h, d, count)`; `count > 0` selects points mode.
    pub out_size: [u32; 4],
    /// Output grid origin in noise units.
    pub out_origin: [f32; 4],
    /// Output grid spacing in noise units.
    pub out_step: [f32; 4],
}

const _: () = assert!(std::mem::size_of::<BakeParams>() == 96);

impl BakeParams {
    /// Samples produced (grid or points).
    pub fn sample_count(&self) -> u64 {
        if self.out_size[3] > 0 {
            self.out_size[3] as u64
        } else {
            self.out_size[0] as u64 * self.out_size[1] as u64 * self.out_size[2] as u64
        }
    }

    /// Voxels in the volume.
    pub fn voxel_count(&self) -> u64 {
        self.vol_size[0] as u64 * self.vol_size[1] as u64 * self.vol_size[2] as u64
    }

    /// Checks sizes and coordinates; errors name the field.
    pub fn validate(&self) -> anyhow::Result<()> {
        use anyhow::bail;
        if self.vol_size[..3].contains(&0) {
            bail!(
                "bake params: volume size {}x{}x{} has a zero side",
                self.vol_size[0],
                self.vol_size[1],
                self.vol_size[2]
            );
        }
        if self.out_size[3] == 0 && self.out_size[..3].contains(&0) {
            bail!(
                "bake params: output size {}x{}x{} has a zero side",
                self.out_size[0],
                self.out_size[1],
                self.out_size[2]
            );
        }
        for (name, v) in [
            ("vol_origin", &self.vol_origin),
            ("vol_inv_step", &self.vol_inv_step),
            ("out_origin", &self.out_origin),
            ("out_step", &self.out_step),
        ] {
            if v[..3].iter().any(|x| !x.is_finite()) {
                bail!("bake params: {name} must be finite, got {v:?}");
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kind_names_round_trip() {
        for k in NoiseKind::ALL {
            assert_eq!(NoiseKind::from_name(k.name()), Some(k));
            assert_eq!(NoiseKind::from_u32(k as u32), Some(k));
        }
        assert_eq!(NoiseKind::from_name("worley"), None);
    }

    #[test]
    fn validate_names_the_bad_field() {
        let ok = NoiseParams::default();
        ok.validate().unwrap();
        let p = NoiseParams {
            kind: NoiseKind::Fbm as u32,
            octaves: MAX_OCTAVES + 1,
            ..ok
        };
        assert!(p.validate().unwrap_err().to_string().contains("octaves"));
        let p = NoiseParams {
            step: [f32::NAN, 1.0, 0.0, 0.0],
            ..ok
        };
        assert!(p.validate().unwrap_err().to_string().contains("step.x"));
        let p = NoiseParams { dims: 4, ..ok };
        assert!(p.validate().unwrap_err().to_string().contains("dims"));
    }
}
