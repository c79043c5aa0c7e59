//! CPU reference of mip chain generation (`shaders/mip.comp`): the exact box of
//! `params::mip`, one level from the one before.
//!
//! - RGBA8 and R8 unorm: exact integers. An output is `round(S / P)`, rounding half up, with
//!   `S = sum of wx*wy*wz*v` over the taps (integer numerators) and `P = Dx*Dy*Dz` the product of
//!   the axes' denominators; computed in u64 here, so it is the correctly rounded exact box of
//!   the previous level's codes. The shader computes the same integers (u32 where they fit).
//! - RGBA8 sRGB: colour codes decoded to linear (f64), averaged with the exact weights, encoded,
//!   rounded to nearest; alpha as unorm (exact integers).
//! - R32F / RGBA32F: the weighted sum in f64, rounded once to f32. [`float_magnitude`] gives
//!   the sum of `|w v|` the GPU's f32 error bound is proportional to.

use crate::params::mip::{level_size, taps, texels, Level, MipParams, Taps};
use crate::texture::{linear_to_srgb, srgb_to_linear, Format};

/// The taps of output `(x, y, z)` of a step from `src`, one per axis.
fn taps3(src: [u32; 3], x: u32, y: u32, z: u32) -> [Taps; 3] {
    [taps(x, src[0]), taps(y, src[1]), taps(z, src[2])]
}

/// Calls `f(index, weight numerator)` for every input texel under output `(x, y, z)`.
fn for_each_tap(src: [u32; 3], t: &[Taps; 3], mut f: impl FnMut(usize, u64)) {
    let [w, h, _] = src.map(|n| n as usize);
    for k in 0..t[2].count {
        for j in 0..t[1].count {
            for i in 0..t[0].count {
                let (xi, yj, zk) = (
                    (t[0].first + i) as usize,
                    (t[1].first + j) as usize,
                    (t[2].first + k) as usize,
                );
                let wgt = t[0].num[i as usize] as u64
                    * t[1].num[j as usize] as u64
                    * t[2].num[k as usize] as u64;
                f((zk * h + yj) * w + xi, wgt);
            }
        }
    }
}

/// `round(s / p)`, half up, exact.
pub fn round_div(s: u64, p: u64) -> u64 {
    (s + p / 2) / p
}

/// The next level of `src` (its extent is [`level_size`]`(src.size, 1)`), from the same
/// [`MipParams`] the GPU step gets as push constants.
pub fn downsample(src: &Level) -> Level {
    let params = MipParams::step(src.size, src.format);
    let dst_size = params.dst_size();
    let n = texels(dst_size);
    let fmt = src.format;
    let bytes = fmt.texel_bytes();
    let ch = fmt.channels();
    let mut data = Vec::with_capacity(n * bytes);
    let p = crate::params::mip::den_product(src.size);
    let pf = p as f64;
    let f32_at = |i: usize, c: usize| {
        let o = i * bytes + 4 * c;
        f32::from_le_bytes(src.data[o..o + 4].try_into().unwrap()) as f64
    };
    for z in 0..dst_size[2] {
        for y in 0..dst_size[1] {
            for x in 0..dst_size[0] {
                let t = taps3(src.size, x, y, z);
                match fmt {
                    Format::Rgba8 | Format::R8 => {
                        let mut s = [0u64; 4];
                        for_each_tap(src.size, &t, |i, w| {
                            for (c, acc) in s.iter_mut().enumerate().take(ch) {
                                *acc += w * src.data[i * bytes + c] as u64;
                            }
                        });
                        data.extend(s[..ch].iter().map(|&v| round_div(v, p) as u8));
                    }
                    Format::Rgba8Srgb => {
                        let mut lin = [0f64; 3];
                        let mut alpha = 0u64;
                        for_each_tap(src.size, &t, |i, w| {
                            for (c, acc) in lin.iter_mut().enumerate() {
                                *acc +=
                                    w as f64 * srgb_to_linear(src.data[i * 4 + c] as f64 / 255.0);
                            }
                            alpha += w * src.data[i * 4 + 3] as u64;
                        });
                        for l in lin {
                            data.push(encode_srgb8(l / pf));
                        }
                        data.push(round_div(alpha, p) as u8);
                    }
                    Format::R32f | Format::Rgba32f => {
                        let mut s = [0f64; 4];
                        for_each_tap(src.size, &t, |i, w| {
                            for (c, acc) in s.iter_mut().enumerate().take(ch) {
                                *acc += w as f64 * f32_at(i, c);
                            }
                        });
                        for v in &s[..ch] {
                            data.extend(((v / pf) as f32).to_le_bytes());
                        }
                    }
                }
            }
        }
    }
    Level {
        size: dst_size,
        format: fmt,
        data,
    }
}

/// A linear value encoded to an 8-bit sRGB code, rounded to nearest.
pub fn encode_srgb8(l: f64) -> u8 {
    (linear_to_srgb(l) * 255.0).round() as u8
}

/// The chain of `levels` levels from `base` (level 0 is `base` itself).
pub fn chain(base: &Level, levels: u32) -> Vec<Level> {
    let mut out = vec![base.clone()];
    for _ in 1..levels {
        let next = downsample(out.last().unwrap());
        out.push(next);
    }
    out
}

/// Per output value of a float step from `src`: `sum |w v|` over its taps (exact weights),
/// the magnitude the f32 error bound of the GPU's weighted sum scales with.
pub fn float_magnitude(src: &Level) -> Vec<f64> {
    let dst_size = level_size(src.size, 1);
    let ch = src.format.channels();
    let bytes = src.format.texel_bytes();
    let p = crate::params::mip::den_product(src.size) as f64;
    let mut out = Vec::with_capacity(texels(dst_size) * ch);
    for z in 0..dst_size[2] {
        for y in 0..dst_size[1] {
            for x in 0..dst_size[0] {
                let t = taps3(src.size, x, y, z);
                let mut s = [0f64; 4];
                for_each_tap(src.size, &t, |i, w| {
                    for (c, acc) in s.iter_mut().enumerate().take(ch) {
                        let o = i * bytes + 4 * c;
                        let v = f32::from_le_bytes(src.data[o..o + 4].try_into().unwrap());
                        *acc += w as f64 * (v as f64).abs();
                    }
                });
                out.extend(s[..ch].iter().map(|v| v / p));
            }
        }
    }
    out
}

/// The number `m` of f32 roundings along a term's path through a float step from `src`: per
/// axis with extent above 1, one for the weight `num * rcp` (the reciprocal itself comes
/// correctly rounded from the host: a second), and `taps` for the sum of `taps` products. The
/// GPU's result then lies within `gamma_m * sum|w v|` of the exact weighted sum (Higham,
/// Accuracy and Stability, lemma 3.1 and eq. 3.5; the nested axes multiply their
/// `(1 + theta)` factors, which adds their counts).
pub fn f32_roundings(src: [u32; 3]) -> u32 {
    src.iter()
        .map(|&d| {
            let t = taps(0, d).count;
            if t == 1 {
                0
            } else {
                t + 2
            }
        })
        .sum()
}

/// `gamma_m = m u / (1 - m u)` for f32 (`u = 2^-24`).
pub fn gamma_f32(m: u32) -> f64 {
    let mu = m as f64 * (2f64).powi(-24);
    mu / (1.0 - mu)
}

/// The levels of a 2D RGBA8 chain side by side, top-aligned, 2 transparent pixels apart (the
/// picture `texmap mip` writes as `chain.png` and the demo shows).
pub fn chain_image(levels: &[Level]) -> image::RgbaImage {
    let gap = 2;
    let width: u32 = levels.iter().map(|l| l.size[0] + gap).sum::<u32>() - gap;
    let mut img = image::RgbaImage::new(width, levels[0].size[1]);
    let mut x0 = 0;
    for l in levels {
        for y in 0..l.size[1] {
            for x in 0..l.size[0] {
                let o = ((y * l.size[0] + x) * 4) as usize;
                img.put_pixel(x0 + x, y, image::Rgba(l.data[o..o + 4].try_into().unwrap()));
            }
        }
        x0 += l.size[0] + gap;
    }
    img
}

#[cfg(test)]
mod tests {
    use super::*;

    fn level(size: [u32; 3], format: Format, f: impl Fn(usize) -> u8) -> Level {
        let n = texels(size) * format.texel_bytes();
        Level::new(size, format, (0..n).map(f).collect()).unwrap()
    }

    #[test]
    fn a_constant_image_stays_constant() {
        for size in [[37, 23, 1], [3, 5, 1], [13, 6, 5], [1, 7, 1]] {
            for fmt in [Format::Rgba8, Format::Rgba8Srgb, Format::R8] {
                if fmt == Format::R8 && size[2] == 1 || fmt == Format::Rgba8Srgb && size[2] > 1 {
                    continue;
                }
                let base = level(size, fmt, |i| {
                    if fmt == Format::R8 {
                        200
                    } else {
                        [200, 17, 99, 255][i % 4]
                    }
                });
                for l in chain(&base, crate::params::mip::full_levels(size)) {
                    for (i, &b) in l.data.iter().enumerate() {
                        let want = if fmt == Format::R8 {
                            200
                        } else {
                            [200, 17, 99, 255][i % 4]
                        };
                        assert_eq!(b, want, "{size:?} {fmt} level {:?}", l.size);
                    }
                }
            }
            let v = 0.3f32;
            let base = Level::new(
                size,
                Format::R32f,
                (0..texels(size)).flat_map(|_| v.to_le_bytes()).collect(),
            )
            .unwrap();
            for l in chain(&base, crate::params::mip::full_levels(size)) {
                assert!(l.channels().iter().all(|&c| c == v as f64), "{size:?}");
            }
        }
    }

    #[test]
    fn odd_rows_weigh_by_area() {
        // 1x7 -> 1x3: output 0 covers inputs 0, 1 and a third of 2: (3*a + 3*b + 1*c) / 7.
        let base = level(
            [1, 7, 1],
            Format::Rgba8,
            |i| if i / 4 == 2 { 70 } else { 0 },
        );
        let l1 = downsample(&base);
        assert_eq!(l1.size, [1, 3, 1]);
        assert_eq!(l1.data[0], 10); // 70 * 1 / 7
        assert_eq!(l1.data[4], 20); // output 1 reads inputs 2, 3, 4 with weights 2, 3, 2
        assert_eq!(l1.data[8], 0);
        // Rounding is half up: (1 + 2) / 2 = 1.5 -> 2.
        let even = level([2, 1, 1], Format::R8, |i| [1, 2][i]);
        // R8 is a volume format, but a step does not care.
        assert_eq!(downsample(&even).data, vec![2]);
    }

    #[test]
    fn srgb_averages_in_linear_light() {
        // Black and white average to linear 0.5: code 188, not the naive 128.
        let base = level(
            [2, 1, 1],
            Format::Rgba8Srgb,
            |i| if i < 4 { 0 } else { 255 },
        );
        let l = downsample(&base);
        assert_eq!(&l.data[..3], &[188, 188, 188]);
        assert_eq!(l.data[3], 128); // alpha is linear: (0 + 255) / 2 = 127.5 -> 128
    }
}
