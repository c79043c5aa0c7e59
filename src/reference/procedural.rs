//! CPU reference of the procedural textures, from the definitions in
//! [`ProceduralParams`].

use crate::params::procedural::{ProceduralKind, ProceduralParams};

/// Line `k` in `0..=n` whose position `k*size/n` lies in `[i, i + lp)`, if any.
fn line_covering(i: u32, n: u32, size: u32, lp: u32) -> Option<u32> {
    // Smallest k with k*size >= i*n.
    let (i, n, size, lp) = (i as u64, n as u64, size as u64, lp as u64);
    let k = (i * n).div_ceil(size);
    (k * size < (i + lp) * n).then_some(k as u32)
}

fn blend(a: u32, b: u32, t: u32, d: u32) -> u32 {
    if d == 0 {
        return a;
    }
    let (a, b) = (a.to_le_bytes(), b.to_le_bytes());
    let mut out = [0u8; 4];
    for c in 0..4 {
        out[c] = ((a[c] as u32 * (d - t) + b[c] as u32 * t) / d) as u8;
    }
    u32::from_le_bytes(out)
}

/// The texel at column `x`, row `y` (row 0 is the top row of the image file).
pub fn texel(p: &ProceduralParams, x: u32, y: u32) -> u32 {
    match p.kind() {
        Some(ProceduralKind::Checkerboard) => {
            let cx = x as u64 * p.cells_x as u64 / p.width as u64;
            let cy = y as u64 * p.cells_y as u64 / p.height as u64;
            if (cx + cy) % 2 == 0 {
                p.color_a
            } else {
                p.color_b
            }
        }
        Some(ProceduralKind::UvGrid) => {
            let meridian = line_covering(x, p.cells_x, p.width, p.line_px);
            let parallel = line_covering(y, p.cells_y, p.height, p.line_px);
            let prime = meridian.is_some_and(|k| 2 * k == p.cells_x);
            let equator = parallel.is_some_and(|k| 2 * k == p.cells_y);
            if prime || equator {
                p.color_accent
            } else if meridian.is_some() || parallel.is_some() {
                p.color_line
            } else {
                blend(p.color_a, p.color_b, y, p.height - 1)
            }
        }
        None => 0,
    }
}

/// The whole texture, packed RGBA8 (red in the low byte), row 0 first.
pub fn procedural(p: &ProceduralParams) -> Vec<u32> {
    let mut out = Vec::with_capacity(p.width as usize * p.height as usize);
    for y in 0..p.height {
        for x in 0..p.width {
            out.push(texel(p, x, y));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn checkerboard_alternates() {
        let p = ProceduralParams::checkerboard(8, 8, 4);
        let t = procedural(&p);
        assert_eq!(t[0], p.color_a);
        assert_eq!(t[2], p.color_b);
        assert_eq!(t[2 * 8], p.color_b);
        assert_eq!(t[2 * 8 + 2], p.color_a);
    }

    #[test]
    fn grid_lines_sit_where_defined() {
        // 24 meridians over 48 texels: lines at even columns (k*2), one texel wide.
        let mut p = ProceduralParams::uv_grid(48, 24);
        p.line_px = 1;
        let row = 5; // not on a parallel (parallels at multiples of 2)
        assert_eq!(line_covering(4, 24, 48, 1), Some(2));
        assert_eq!(line_covering(5, 24, 48, 1), None);
        assert_eq!(
            texel(&p, 24, row),
            p.color_accent,
            "prime meridian at u = 0.5"
        );
        assert_eq!(texel(&p, 4, 1), p.color_line);
        assert_ne!(texel(&p, 5, 1), p.color_line);
        // 3 lines over 10 texels: positions 0, 3.33, 6.67 -> texels 0, 3, 6.
        let cols: Vec<u32> = (0..10)
            .filter(|&i| line_covering(i, 3, 10, 1).is_some())
            .collect();
        assert_eq!(cols, vec![0, 3, 6]);
    }
}
