//! The comparison harness: a GPU result held against the CPU reference under a stated tolerance,
//! with metrics, a per-pixel error mask, and on failure the evidence written to disk.
//!
//! Results are [`Field`]s: a grid of samples in normalised units (an RGBA8 texel `t` reads
//! `t/255`). A [`Tolerance`] says where its numbers come from: exact equality, N units in the last
//! place of the format, an absolute epsilon derived from the arithmetic, or per-sample `[lo, hi]`
//! bounds computed by the CPU reference (the way the Khronos CTS verifies texture lookups).

pub mod checks;
mod evidence;
pub mod policy;

pub use policy::DriverPolicy;

use std::fmt;

pub use evidence::{field_image, heatmap_image, mask_image, write_evidence, Evidence};

/// A grid of samples, `channels` per pixel, row 0 first, in normalised units.
#[derive(Debug, Clone, PartialEq)]
pub struct Field {
    /// Pixels across.
    pub width: u32,
    /// Pixels down (1 for a list of points).
    pub height: u32,
    /// Values per pixel (1 to 4).
    pub channels: u32,
    /// `width * height * channels` values.
    pub data: Vec<f64>,
    /// The value range mapped to black..white when the field is drawn.
    pub range: (f64, f64),
}

/// Fields that cannot be compared.
#[derive(Debug, thiserror::Error)]
pub enum CompareError {
    /// Different shapes.
    #[error("{what}: shapes differ: {a} vs {b}")]
    Shape {
        /// What was compared.
        what: String,
        /// The first shape.
        a: String,
        /// The second shape.
        b: String,
    },
    /// A tolerance that cannot judge anything (a NaN or negative epsilon): an error of the
    /// harness, never a pass.
    #[error("{what}: invalid tolerance {tolerance}: {why}")]
    InvalidTolerance {
        /// What was compared.
        what: String,
        /// The tolerance as described.
        tolerance: String,
        /// What is wrong with it.
        why: String,
    },
}

impl Field {
    /// A field of `data`, drawn over the range `[0, 1]`.
    ///
    /// # Panics
    /// If `data.len() != width * height * channels` (a programming error, not input).
    pub fn new(width: u32, height: u32, channels: u32, data: Vec<f64>) -> Self {
        assert_eq!(
            data.len(),
            width as usize * height as usize * channels as usize,
            "Field data length"
        );
        Self {
            width,
            height,
            channels,
            data,
            range: (0.0, 1.0),
        }
    }

    /// The same field drawn over `[lo, hi]`.
    pub fn with_range(mut self, lo: f64, hi: f64) -> Self {
        self.range = (lo, hi);
        self
    }

    /// From tightly packed RGBA8 bytes (value `t/255`).
    pub fn from_rgba8(width: u32, height: u32, bytes: &[u8]) -> Self {
        Self::new(
            width,
            height,
            4,
            bytes.iter().map(|&b| b as f64 / 255.0).collect(),
        )
    }

    /// From packed RGBA8 texels (red in the low byte).
    pub fn from_packed_rgba8(width: u32, height: u32, texels: &[u32]) -> Self {
        Self::from_rgba8(width, height, bytemuck::cast_slice(texels))
    }

    /// From an image file's pixels at the file's own depth: 8-bit files as `t/255`, 16-bit as
    /// `t/65535`, float files as stored (so two 16-bit files that differ never compare equal).
    pub fn from_image(img: &image::DynamicImage) -> Self {
        let (w, h) = (img.width(), img.height());
        match image_bits(img) {
            8 => {
                let rgba = img.to_rgba8();
                Self::from_rgba8(w, h, rgba.as_raw())
            }
            16 => {
                let rgba = img.to_rgba16();
                let data = rgba.as_raw().iter().map(|&t| t as f64 / 65535.0).collect();
                Self::new(w, h, 4, data)
            }
            _ => {
                let rgba = img.to_rgba32f();
                let data = rgba.as_raw().iter().map(|&t| t as f64).collect();
                Self::new(w, h, 4, data)
            }
        }
    }

    /// Number of pixels.
    pub fn pixels(&self) -> usize {
        self.width as usize * self.height as usize
    }

    /// Value of channel `c` at pixel index `i`.
    pub fn at(&self, i: usize, c: usize) -> f64 {
        self.data[i * self.channels as usize + c]
    }

    fn shape(&self) -> String {
        format!("{}x{}x{}", self.width, self.height, self.channels)
    }
}

/// Bits per channel of an image file's samples: 8, 16 or 32 (float).
pub fn image_bits(img: &image::DynamicImage) -> u32 {
    use image::ColorType as C;
    match img.color() {
        C::L16 | C::La16 | C::Rgb16 | C::Rgba16 => 16,
        C::Rgb32F | C::Rgba32F => 32,
        _ => 8,
    }
}

/// How close the GPU result must be to the reference, and why.
#[derive(Debug, Clone)]
pub enum Tolerance {
    /// Equal values (integer and fixed-point arithmetic: bit for bit). NaN equals NaN.
    Exact,
    /// At most `units` steps of `quantum` (e.g. 1 LSB of unorm8: `quantum = 1/255`).
    Lsb {
        /// Number of steps.
        units: f64,
        /// Size of one step.
        quantum: f64,
        /// Where the number comes from.
        why: String,
    },
    /// At most `eps` apart.
    Abs {
        /// The bound.
        eps: f64,
        /// The arithmetic it is derived from.
        why: String,
    },
    /// Each value inside the reference's own `[lo, hi]` interval, inclusive.
    Bounds {
        /// Lower bounds, shaped like the fields.
        lo: Field,
        /// Upper bounds.
        hi: Field,
        /// What the bounds account for.
        why: String,
    },
}

impl Tolerance {
    /// One line saying what the tolerance is and why.
    pub fn describe(&self) -> String {
        match self {
            Tolerance::Exact => "exact (bit for bit)".to_string(),
            Tolerance::Lsb {
                units,
                quantum,
                why,
            } => format!("{units} LSB of {quantum:e}: {why}"),
            Tolerance::Abs { eps, why } => format!("|d| <= {eps:e}: {why}"),
            Tolerance::Bounds { why, .. } => format!("per-sample [lo, hi] bounds: {why}"),
        }
    }

    /// Why this tolerance cannot judge anything, if it cannot: a NaN or negative allowance.
    pub fn invalid(&self) -> Option<String> {
        let bad = |name: &str, x: f64| {
            (x.is_nan() || x < 0.0).then(|| format!("{name} is {x}; it must be a number >= 0"))
        };
        match self {
            Tolerance::Exact | Tolerance::Bounds { .. } => None,
            Tolerance::Lsb { units, quantum, .. } => {
                bad("the LSB count", *units).or_else(|| bad("the LSB size", *quantum))
            }
            Tolerance::Abs { eps, .. } => bad("the epsilon", *eps),
        }
    }

    /// Allowed deviation and the (signed) excess of `v` over it; `excess <= 0` passes.
    /// A NaN bound fails every sample but a NaN one (it says "NaN expected"), never passes it.
    fn excess(&self, i: usize, v: f64, r: f64) -> f64 {
        let outside = |d: f64, lim: f64| {
            if v.is_nan() || r.is_nan() {
                if v.is_nan() && r.is_nan() {
                    -1.0
                } else {
                    f64::INFINITY
                }
            } else if v == r {
                -1.0 // also equal infinities
            } else {
                d - lim
            }
        };
        match self {
            Tolerance::Exact => outside((v - r).abs(), 0.0),
            Tolerance::Lsb { units, quantum, .. } => outside((v - r).abs(), units * quantum),
            Tolerance::Abs { eps, .. } => outside((v - r).abs(), *eps),
            Tolerance::Bounds { lo, hi, .. } => {
                let (l, h) = (lo.data[i], hi.data[i]);
                if v.is_nan() {
                    if l.is_nan() && h.is_nan() {
                        -1.0
                    } else {
                        f64::INFINITY
                    }
                } else if l.is_nan() || h.is_nan() {
                    // A NaN bound is no bound: the sample fails rather than passing unchecked.
                    f64::INFINITY
                } else if v >= l && v <= h {
                    -1.0
                } else if v < l {
                    l - v
                } else {
                    v - h
                }
            }
        }
    }
}

/// The verdict on one GPU result against its reference.
#[derive(Debug, Clone)]
pub struct Comparison {
    /// What was compared (and against what).
    pub what: String,
    /// [`Tolerance::describe`] of the tolerance used.
    pub tolerance: String,
    /// Every sample within tolerance.
    pub passed: bool,
    /// Pixels compared.
    pub pixels: usize,
    /// Pixels with at least one channel over tolerance.
    pub over: usize,
    /// Largest `|gpu - reference|` per channel (NaN-vs-number counts as infinite).
    pub max_abs: Vec<f64>,
    /// Root mean square difference over finite samples.
    pub rmse: f64,
    /// PSNR against the field's range span, in dB (infinite when identical).
    pub psnr: f64,
    /// Per pixel: `true` where some channel is over tolerance.
    pub mask: Vec<bool>,
    /// Per pixel: the largest amount by which a channel exceeds its tolerance (0 within it).
    pub excess: Vec<f64>,
    /// Width of the compared fields.
    pub width: u32,
    /// Height of the compared fields.
    pub height: u32,
    /// The first failing sample: pixel index, channel, GPU value, reference value.
    pub first_failure: Option<(usize, usize, f64, f64)>,
}

impl Comparison {
    /// A verdict from its per-pixel `mask` and `excess` over a `width`x`height` field: `over`
    /// the masked pixels, passed when there are none; no error statistics (`max_abs` empty,
    /// `rmse` 0, `psnr` infinite, no first failure) for the caller to fill in.
    pub fn from_mask(
        what: String,
        tolerance: String,
        mask: Vec<bool>,
        excess: Vec<f64>,
        (width, height): (u32, u32),
    ) -> Self {
        let over = mask.iter().filter(|&&m| m).count();
        Comparison {
            what,
            tolerance,
            passed: over == 0,
            pixels: mask.len(),
            over,
            max_abs: Vec::new(),
            rmse: 0.0,
            psnr: f64::INFINITY,
            mask,
            excess,
            width,
            height,
            first_failure: None,
        }
    }
}

impl fmt::Display for Comparison {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let max: Vec<String> = self.max_abs.iter().map(|m| format!("{m:.3e}")).collect();
        write!(
            f,
            "{}: {} | max|d| [{}] | {} of {} pixels over | rmse {:.3e} | psnr {:.1} dB | tolerance {}",
            self.what,
            if self.passed { "PASS" } else { "FAIL" },
            max.join(", "),
            self.over,
            self.pixels,
            self.rmse,
            self.psnr,
            self.tolerance
        )?;
        if let Some((i, c, g, r)) = self.first_failure {
            let (x, y) = (i % self.width as usize, i / self.width as usize);
            write!(
                f,
                " | first failure at ({x}, {y}) channel {c}: gpu {g:.9} vs reference {r:.9}"
            )?;
        }
        Ok(())
    }
}

/// Compares `gpu` against `reference` under `tol`.
pub fn compare(
    what: &str,
    gpu: &Field,
    reference: &Field,
    tol: &Tolerance,
) -> Result<Comparison, CompareError> {
    let same = |a: &Field, b: &Field| {
        a.width == b.width && a.height == b.height && a.channels == b.channels
    };
    let shape_err = |b: &Field| CompareError::Shape {
        what: what.to_string(),
        a: gpu.shape(),
        b: b.shape(),
    };
    if !same(gpu, reference) {
        return Err(shape_err(reference));
    }
    if let Some(why) = tol.invalid() {
        return Err(CompareError::InvalidTolerance {
            what: what.to_string(),
            tolerance: tol.describe(),
            why,
        });
    }
    if let Tolerance::Bounds { lo, hi, .. } = tol {
        for b in [lo, hi] {
            if !same(gpu, b) {
                return Err(shape_err(b));
            }
        }
    }
    let ch = gpu.channels as usize;
    let n = gpu.pixels();
    let mut max_abs = vec![0.0f64; ch];
    let mut mask = vec![false; n];
    let mut excess = vec![0.0f64; n];
    let (mut sum_sq, mut finite) = (0.0f64, 0usize);
    let mut first_failure = None;
    for p in 0..n {
        for (c, max_c) in max_abs.iter_mut().enumerate() {
            let i = p * ch + c;
            let (v, r) = (gpu.data[i], reference.data[i]);
            let d = if v == r || (v.is_nan() && r.is_nan()) {
                0.0
            } else {
                (v - r).abs()
            };
            let d = if d.is_nan() { f64::INFINITY } else { d };
            if d.is_finite() {
                sum_sq += d * d;
                finite += 1;
            }
            *max_c = max_c.max(d);
            let e = tol.excess(i, v, r);
            if e > 0.0 {
                if !mask[p] && first_failure.is_none() {
                    first_failure = Some((p, c, v, r));
                }
                mask[p] = true;
                excess[p] = excess[p].max(e);
            }
        }
    }
    let rmse = if finite > 0 {
        (sum_sq / finite as f64).sqrt()
    } else {
        0.0
    };
    let span = (reference.range.1 - reference.range.0)
        .abs()
        .max(f64::MIN_POSITIVE);
    let psnr = if rmse == 0.0 {
        f64::INFINITY
    } else {
        20.0 * (span / rmse).log10()
    };
    Ok(Comparison {
        max_abs,
        rmse,
        psnr,
        first_failure,
        ..Comparison::from_mask(
            what.to_string(),
            tol.describe(),
            mask,
            excess,
            (gpu.width, gpu.height),
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rgba(px: &[[u8; 4]]) -> Field {
        let bytes: Vec<u8> = px.iter().flatten().copied().collect();
        Field::from_rgba8(px.len() as u32, 1, &bytes)
    }

    #[test]
    fn mask_marks_exactly_the_differing_pixels() {
        let a = rgba(&[
            [0, 0, 0, 255],
            [10, 20, 30, 255],
            [1, 1, 1, 1],
            [9, 9, 9, 9],
        ]);
        let mut b = a.clone();
        b.data[4 + 2] += 5.0 / 255.0; // pixel 1, channel b
        b.data[12] -= 1.0 / 255.0; // pixel 3, channel r
        let c = compare("t", &a, &b, &Tolerance::Exact).unwrap();
        assert_eq!(c.mask, vec![false, true, false, true]);
        assert_eq!(c.over, 2);
        assert!(!c.passed);
        assert_eq!(c.first_failure.map(|f| (f.0, f.1)), Some((1, 2)));
    }

    #[test]
    fn zero_tolerance_fails_on_one_lsb_and_one_lsb_passes_it() {
        let a = rgba(&[[100, 100, 100, 100]]);
        let b = rgba(&[[101, 100, 100, 100]]);
        assert!(!compare("t", &a, &b, &Tolerance::Exact).unwrap().passed);
        let lsb = |units| Tolerance::Lsb {
            units,
            quantum: 1.0 / 255.0,
            why: "test".into(),
        };
        // 1/255 computed as 101/255 - 100/255 may round either side of 1/255: allow the rounding.
        let one = compare("t", &a, &b, &lsb(1.0 + 1e-9)).unwrap();
        assert!(one.passed, "{one}");
        let c = rgba(&[[102, 100, 100, 100]]);
        assert!(!compare("t", &a, &c, &lsb(1.0 + 1e-9)).unwrap().passed);
    }

    #[test]
    fn bounds_are_inclusive() {
        let v = Field::new(3, 1, 1, vec![0.25, 0.5, 0.75]);
        let lo = Field::new(3, 1, 1, vec![0.25, 0.4, 0.76]);
        let hi = Field::new(3, 1, 1, vec![0.3, 0.5, 0.8]);
        let tol = Tolerance::Bounds {
            lo,
            hi,
            why: "test".into(),
        };
        let c = compare("t", &v, &v.clone(), &tol).unwrap();
        assert_eq!(c.mask, vec![false, false, true], "{c}");
        assert!((c.excess[2] - 0.01).abs() < 1e-12);
    }

    #[test]
    fn nan_matches_only_nan() {
        let a = Field::new(2, 1, 1, vec![f64::NAN, 1.0]);
        let b = Field::new(2, 1, 1, vec![f64::NAN, f64::NAN]);
        let c = compare("t", &a, &b, &Tolerance::Exact).unwrap();
        assert_eq!(c.mask, vec![false, true]);
    }

    #[test]
    fn a_nan_bound_fails_the_sample() {
        let v = Field::new(3, 1, 1, vec![0.5, 0.5, f64::NAN]);
        let lo = Field::new(3, 1, 1, vec![f64::NAN, 0.0, f64::NAN]);
        let hi = Field::new(3, 1, 1, vec![1.0, f64::NAN, f64::NAN]);
        let tol = Tolerance::Bounds {
            lo,
            hi,
            why: "test".into(),
        };
        let c = compare("t", &v, &v.clone(), &tol).unwrap();
        assert_eq!(c.mask, vec![true, true, false], "{c}");
    }

    #[test]
    fn a_nan_or_negative_tolerance_is_an_error() {
        let a = Field::new(1, 1, 1, vec![0.0]);
        let b = Field::new(1, 1, 1, vec![5.0]);
        for eps in [f64::NAN, -1.0] {
            let tol = Tolerance::Abs {
                eps,
                why: "test".into(),
            };
            let e = compare("t", &a, &b, &tol).unwrap_err();
            assert!(e.to_string().contains("invalid tolerance"), "{e}");
        }
        let tol = Tolerance::Lsb {
            units: f64::NAN,
            quantum: 1.0 / 255.0,
            why: "test".into(),
        };
        assert!(compare("t", &a, &a, &tol).is_err());
    }

    #[test]
    fn shapes_must_agree() {
        let a = Field::new(2, 1, 1, vec![0.0, 0.0]);
        let b = Field::new(1, 2, 1, vec![0.0, 0.0]);
        assert!(compare("t", &a, &b, &Tolerance::Exact).is_err());
    }
}
