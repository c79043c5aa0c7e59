//! `overview.png`: the first panel (the GPU result) of every figure, tiled four across, each
//! tile labelled with the figure's id and its verdict in 8x8 bitmap glyphs (`font8x8`).

use std::path::Path;

use anyhow::Result;
use image::{Rgba, RgbaImage};

use super::Figure;

/// Side of one tile of `overview.png`.
pub const TILE: u32 = 192;
/// Space between tiles and around the sheet.
const GAP: u32 = 4;
/// Side of a glyph in pixels (8x8 glyphs at scale 1, legible at the sheet's own size).
const GLYPH: u32 = 8;
/// Margin between the band's edge and the text.
const MARGIN: u32 = 2;
/// Characters on one label line: the tile's width less a margin each side (23).
const LINE_CHARS: usize = ((TILE - 2 * MARGIN) / GLYPH) as usize;
// The text stays inside the band: margin, characters, margin within the tile.
const _: () = assert!(MARGIN + LINE_CHARS as u32 * GLYPH + MARGIN <= TILE);
/// Height of one text line: the glyph and a margin of band above and below it.
const LINE: u32 = GLYPH + 2 * MARGIN;
/// The band behind the label: dark, so light text reads over any tile.
const BAND: Rgba<u8> = Rgba([32, 32, 32, 255]);
/// Colour of the figure's id.
const NAME: Rgba<u8> = Rgba([240, 240, 240, 255]);
/// Colour of "PASS".
const PASS: Rgba<u8> = Rgba([96, 224, 96, 255]);
/// Colour of "FAIL".
const FAIL: Rgba<u8> = Rgba([255, 96, 96, 255]);

/// One run of text in one colour.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Span {
    /// The characters (ASCII; anything else draws as `?`).
    pub text: String,
    /// Their colour.
    pub colour: Rgba<u8>,
}

/// A tile's label: the figure's id, then its verdict (`PASS`/`FAIL`, nothing when the figure
/// has no comparison), as lines that fit the tile's width. The id breaks after a `-` when it
/// is longer than a line; the verdict goes on the last line when it fits, else on its own.
pub fn label_lines(id: &str, verdict: Option<bool>) -> Vec<Vec<Span>> {
    let per_line = LINE_CHARS;
    // One byte per character from here on (anything else draws as '?' anyway).
    let id: String = id
        .chars()
        .map(|c| if c.is_ascii() { c } else { '?' })
        .collect();
    let mut lines: Vec<String> = Vec::new();
    let mut rest = id.as_str();
    while rest.len() > per_line {
        // Break after the last '-' that keeps the line within the tile, or hard at the width.
        let cut = rest[..per_line].rfind('-').map_or(per_line, |i| i + 1);
        lines.push(rest[..cut].to_string());
        rest = &rest[cut..];
    }
    lines.push(rest.to_string());
    let mut out: Vec<Vec<Span>> = lines
        .into_iter()
        .map(|text| vec![Span { text, colour: NAME }])
        .collect();
    if let Some(passed) = verdict {
        let (word, colour) = if passed {
            ("PASS", PASS)
        } else {
            ("FAIL", FAIL)
        };
        let last_len: usize = out
            .last()
            .map_or(0, |l| l.iter().map(|s| s.text.len()).sum());
        let span = Span {
            text: word.to_string(),
            colour,
        };
        if last_len + 1 + word.len() <= per_line {
            let last = out.last_mut().expect("at least one line");
            last.push(Span {
                text: " ".into(),
                colour: NAME,
            });
            last.push(span);
        } else {
            out.push(vec![span]);
        }
    }
    out
}

/// Draws `text` with its top-left corner at (`x`, `y`), one 8x8 glyph per character, clipped
/// to the image. Returns the x after the last glyph.
pub fn draw_text(img: &mut RgbaImage, x: u32, y: u32, text: &str, colour: Rgba<u8>) -> u32 {
    let mut cx = x;
    for ch in text.chars() {
        let code = if ch.is_ascii() {
            ch as usize
        } else {
            '?' as usize
        };
        let glyph = font8x8::legacy::BASIC_LEGACY[code];
        for (row, bits) in glyph.iter().enumerate() {
            for col in 0..GLYPH {
                // font8x8 rows: bit 0 is the leftmost pixel.
                if bits & (1 << col) != 0 {
                    let (px, py) = (cx + col, y + row as u32);
                    if px < img.width() && py < img.height() {
                        img.put_pixel(px, py, colour);
                    }
                }
            }
        }
        cx += GLYPH;
    }
    cx
}

/// A figure's image scaled to fit a `TILE` square (nearest when enlarging, so pixel art stays
/// sharp; a triangle filter when shrinking).
fn fit_tile(img: &RgbaImage) -> RgbaImage {
    let scale = TILE as f64 / img.width().max(img.height()) as f64;
    let w = ((img.width() as f64 * scale).round() as u32).clamp(1, TILE);
    let h = ((img.height() as f64 * scale).round() as u32).clamp(1, TILE);
    let filter = if scale >= 1.0 {
        image::imageops::FilterType::Nearest
    } else {
        image::imageops::FilterType::Triangle
    };
    image::imageops::resize(img, w, h, filter)
}

/// The sheet: tiles four across, each centred in its `TILE` square with its label on a dark
/// band below it. Every band has the height of the longest label, so the grid stays regular.
pub fn sheet(tiles: &[(RgbaImage, Vec<Vec<Span>>)]) -> Option<RgbaImage> {
    if tiles.is_empty() {
        return None;
    }
    let band = tiles.iter().map(|(_, l)| l.len() as u32).max().unwrap_or(0) * LINE;
    let cell_h = TILE + band;
    let cols = tiles.len().min(4) as u32;
    let rows = (tiles.len() as u32).div_ceil(cols);
    let mut sheet = RgbaImage::from_pixel(
        cols * (TILE + GAP) + GAP,
        rows * (cell_h + GAP) + GAP,
        Rgba([255, 255, 255, 255]),
    );
    for (i, (t, label)) in tiles.iter().enumerate() {
        let (c, r) = (i as u32 % cols, i as u32 / cols);
        let (x0, y0) = (GAP + c * (TILE + GAP), GAP + r * (cell_h + GAP));
        let x = x0 + (TILE - t.width()) / 2;
        let y = y0 + (TILE - t.height()) / 2;
        image::imageops::overlay(&mut sheet, t, x as i64, y as i64);
        for by in y0 + TILE..y0 + cell_h {
            for bx in x0..x0 + TILE {
                sheet.put_pixel(bx, by, BAND);
            }
        }
        for (k, line) in label.iter().enumerate() {
            let mut lx = x0 + MARGIN;
            let ly = y0 + TILE + k as u32 * LINE + MARGIN;
            for span in line {
                lx = draw_text(&mut sheet, lx, ly, &span.text, span.colour);
            }
        }
    }
    Some(sheet)
}

/// Writes `out/overview.png` from the figures' first panels (already written into `out`).
/// A figure whose first panel cannot be read is left out of the sheet.
pub fn write(out: &Path, figures: &[Figure]) -> Result<()> {
    let tiles: Vec<(RgbaImage, Vec<Vec<Span>>)> = figures
        .iter()
        .filter_map(|f| {
            let panel = f.panels.first()?;
            let img = image::open(out.join(&panel.file)).ok()?.to_rgba8();
            let verdict = f.comparison.as_ref().map(|c| c.passed);
            Some((fit_tile(&img), label_lines(&f.id, verdict)))
        })
        .collect();
    let Some(img) = sheet(&tiles) else {
        return Ok(());
    };
    let path = out.join("overview.png");
    crate::texture::save_image(&img, &path)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn text(lines: &[Vec<Span>]) -> Vec<String> {
        lines
            .iter()
            .map(|l| l.iter().map(|s| s.text.as_str()).collect())
            .collect()
    }

    #[test]
    fn a_glyph_draws_its_font_bits() {
        let mut img = RgbaImage::from_pixel(16, 8, Rgba([0, 0, 0, 255]));
        let end = draw_text(&mut img, 0, 0, "Ag", NAME);
        assert_eq!(end, 16);
        // 'A' in font8x8: rows 0x0C 0x1E 0x33 0x33 0x3F 0x33 0x33 0x00, bit 0 leftmost.
        let a = [0x0Cu8, 0x1E, 0x33, 0x33, 0x3F, 0x33, 0x33, 0x00];
        for (y, bits) in a.iter().enumerate() {
            for x in 0..8 {
                let lit = img.get_pixel(x, y as u32) == &NAME;
                assert_eq!(lit, bits & (1 << x) != 0, "pixel ({x}, {y}) of 'A'");
            }
        }
        // 'g' follows at x = 8 with its own bits, not a copy of 'A'.
        let g = font8x8::legacy::BASIC_LEGACY['g' as usize];
        for (y, bits) in g.iter().enumerate() {
            for x in 0..8 {
                let lit = img.get_pixel(8 + x, y as u32) == &NAME;
                assert_eq!(lit, bits & (1 << x) != 0, "pixel ({x}, {y}) of 'g'");
            }
        }
    }

    #[test]
    fn labels_fit_the_tile_and_keep_the_whole_id() {
        let per_line = LINE_CHARS;
        assert_eq!(
            text(&label_lines("raster-globe", Some(true))),
            ["raster-globe PASS"]
        );
        assert_eq!(text(&label_lines("mip-pyramid", None)), ["mip-pyramid"]);
        let long = label_lines("noise-abb11-perlin-function", Some(false));
        assert_eq!(text(&long), ["noise-abb11-perlin-", "function FAIL"]);
        assert_eq!(long[1][2].colour, FAIL);
        for l in text(&long) {
            assert!(l.len() <= per_line, "{l:?} is wider than a tile");
        }
        assert_eq!(
            text(&label_lines("sample2d-wrap-sheet", Some(true))),
            ["sample2d-wrap-sheet", "PASS"]
        );
        // An id that fills the line puts the verdict on its own line.
        let full = "x".repeat(per_line);
        assert_eq!(
            text(&label_lines(&full, Some(true))),
            [full.as_str(), "PASS"]
        );
    }

    #[test]
    fn the_overview_draws_each_label_on_a_dark_band_under_its_tile() {
        let tile = RgbaImage::from_pixel(TILE, TILE, Rgba([0, 0, 255, 255]));
        let unlabelled = sheet(&[(tile.clone(), Vec::new())]).unwrap();
        let labelled = sheet(&[(tile, label_lines("raster-globe", Some(true)))]).unwrap();
        // The band adds one line below the tile; the tile itself is untouched.
        assert_eq!(labelled.height(), unlabelled.height() + LINE);
        for y in 0..unlabelled.height() - GAP {
            for x in 0..unlabelled.width() {
                assert_eq!(labelled.get_pixel(x, y), unlabelled.get_pixel(x, y));
            }
        }
        // The band is dark where no glyph is, and 'r' of "raster" is drawn at its start.
        let (bx, by) = (GAP + MARGIN, GAP + TILE + MARGIN);
        assert_eq!(labelled.get_pixel(GAP, GAP + TILE), &BAND);
        let r = font8x8::legacy::BASIC_LEGACY['r' as usize];
        for (y, bits) in r.iter().enumerate() {
            for x in 0..8 {
                let want = if bits & (1 << x) != 0 { NAME } else { BAND };
                assert_eq!(labelled.get_pixel(bx + x, by + y as u32), &want);
            }
        }
        // "PASS" is drawn in green after "raster-globe ".
        let px = bx + 13 * GLYPH;
        let green = (0..GLYPH * 4)
            .flat_map(|x| (0..GLYPH).map(move |y| (px + x, by + y)))
            .filter(|&(x, y)| labelled.get_pixel(x, y) == &PASS)
            .count();
        assert!(green > 20, "PASS drew only {green} green pixels");
    }
}
