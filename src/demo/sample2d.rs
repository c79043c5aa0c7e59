//! Demo figures of 2D sampling: the seed's Abb. 5 and 6 (a texture in the unit square, the
//! tiled uv plane), a filter sheet and a wrap-mode sheet, each GPU and CPU with the error mask.

use std::path::Path;

use anyhow::Result;

use super::{compared_panels, Figure};
use crate::compare::{compare, Field, Tolerance};
use crate::gpu::ops::sample2d::{self as op, Backend, Coords};
use crate::gpu::Gpu;
use crate::pair::sample as pair;
use crate::params::sample2d::GridTransform;
use crate::params::sampler::{Convention, Filter, Origin, SamplerParams, Wrap};
use crate::reference::sample2d::grid_points;
use crate::texture::{Format, Texture2D};

/// One tile of a sheet: a sampler and a view.
struct Tile {
    params: SamplerParams,
    view: GridTransform,
}

/// Tiles laid out `cols` across with a 4-pixel gap, GPU and CPU, compared against the CPU's
/// bounds (gaps are black on both sides).
struct Sheet {
    gpu: Field,
    cpu: Field,
    lo: Field,
    hi: Field,
    gpu_ms: f64,
}

const GAP: u32 = 4;

fn sheet(gpu: &Gpu, tex: &Texture2D, tiles: &[Tile], tw: u32, th: u32, cols: u32) -> Result<Sheet> {
    let rows = (tiles.len() as u32).div_ceil(cols);
    let (w, h) = (cols * tw + (cols - 1) * GAP, rows * th + (rows - 1) * GAP);
    let blank = || vec![0.0f64; (w * h * 4) as usize];
    let (mut g, mut c, mut lo, mut hi) = (blank(), blank(), blank(), blank());
    let gt = op::upload(gpu, tex, false)?;
    let mut gpu_ms = 0.0;
    for (k, tile) in tiles.iter().enumerate() {
        let lower_left = tile.params.origin == Origin::LowerLeft as u32;
        let t = tile.view.to_params(tw, th, lower_left);
        let coords = Coords::Grid {
            width: tw,
            height: th,
            transform: t,
        };
        let (values, ms) = op::sample(gpu, &gt, &tile.params, &coords, Backend::Glsl)?;
        gpu_ms += ms;
        let samples = pair::glsl_samples(tex, &tile.params, &grid_points(tw, th, t))?;
        let (ox, oy) = (
            (k as u32 % cols) * (tw + GAP),
            (k as u32 / cols) * (th + GAP),
        );
        for y in 0..th {
            for x in 0..tw {
                let i = (y * tw + x) as usize;
                let o = (((oy + y) * w + ox + x) * 4) as usize;
                for ch in 0..4 {
                    g[o + ch] = values[i][ch] as f64;
                    c[o + ch] = samples[i].value[ch];
                    lo[o + ch] = samples[i].lo[ch];
                    hi[o + ch] = samples[i].hi[ch];
                }
            }
        }
    }
    let f = |d| Field::new(w, h, 4, d);
    Ok(Sheet {
        gpu: f(g),
        cpu: f(c),
        lo: f(lo),
        hi: f(hi),
        gpu_ms,
    })
}

fn figure(out: &Path, id: &str, title: &str, caption: &str, s: Sheet) -> Result<Figure> {
    let cmp = compare(
        "GLSL sampler inside the CPU reference's bounds",
        &s.gpu,
        &s.cpu,
        &Tolerance::Bounds {
            lo: s.lo,
            hi: s.hi,
            why: "f32 coordinates (2 ulps), the sampler's weights, f32 filtering".into(),
        },
    )?;
    Ok(Figure {
        id: id.into(),
        title: title.into(),
        caption: caption.into(),
        panels: compared_panels(out, id, &s.gpu, &s.cpu, &cmp)?,
        comparison: Some(cmp),
        gpu_ms: Some(s.gpu_ms),
    })
}

fn params(filter: Filter, wrap: Wrap, conv: Convention, origin: Origin) -> SamplerParams {
    SamplerParams::new(filter, [wrap; 3], conv, origin).with_border([0.0, 0.0, 0.0, 1.0])
}

/// The sampling figures.
pub fn figures(gpu: &Gpu, out: &Path) -> Result<Vec<Figure>> {
    let mut figs = Vec::new();
    let grid = Texture2D::procedural("uv-grid:256x128", Format::Rgba8)?;
    let unit = Tile {
        params: params(
            Filter::Linear,
            Wrap::Repeat,
            Convention::Center,
            Origin::LowerLeft,
        ),
        view: GridTransform::default(),
    };
    figs.push(figure(
        out,
        "sample2d-abb5-unit-square",
        "Abb. 5: a texture in the unit square",
        "The uv-grid texture (256x128) over (u, v) in [0, 1]^2 with the seed's lower-left \
         origin, bilinear, 512x256 output.",
        sheet(gpu, &grid, &[unit], 512, 256, 1)?,
    )?);
    let tiled = Tile {
        params: params(
            Filter::Linear,
            Wrap::Repeat,
            Convention::Center,
            Origin::LowerLeft,
        ),
        view: GridTransform {
            scale: 4.0,
            offset: [0.0, 0.0],
            rotate_deg: 0.0,
        },
    };
    figs.push(figure(
        out,
        "sample2d-abb6-tiled-plane",
        "Abb. 6: the tiled uv plane",
        "The same texture over uv in [-1.5, 2.5]^2: outside [0, 1] only the fractional part \
         counts (repeat), so the plane is tiled.",
        sheet(gpu, &grid, &[tiled], 512, 512, 1)?,
    )?);
    // Filter sheet: a 6x6 texture magnified 8x; rows centre and corner convention.
    let mut rng = crate::texture::Rng::new(0xF17);
    let small = Texture2D::from_fn(6, 6, Format::Rgba8, |_, _| {
        [rng.unit(), rng.unit(), rng.unit(), 1.0]
    })?;
    let mut tiles = Vec::new();
    for conv in [Convention::Center, Convention::Corner] {
        for filter in Filter::ALL {
            tiles.push(Tile {
                params: params(filter, Wrap::Repeat, conv, Origin::UpperLeft),
                view: GridTransform::default(),
            });
        }
    }
    figs.push(figure(
        out,
        "sample2d-filter-sheet",
        "Filter sheet: nearest, bilinear, hermite, bicubic; texel centre (top) vs corner (bottom)",
        "A random opaque 6x6 RGBA8 texture magnified 8x (48x48 per tile), repeat. The corner convention \
         (the seed's bilinear formula) shifts every filter by half a texel; nearest is the same \
         in both. Hermite keeps texel values flat near texel centres; Catmull-Rom overshoots.",
        sheet(gpu, &small, &tiles, 48, 48, 4)?,
    )?);
    // Wrap sheet: the five modes over uv [-1, 2].
    // An 8x8 ramp (red along u, green along v) with a dark first texel: mirroring shows.
    let tex = Texture2D::from_fn(8, 8, Format::Rgba8, |x, y| {
        if x == 0 && y == 0 {
            [0.05, 0.05, 0.05, 1.0]
        } else {
            [x as f64 / 7.0, y as f64 / 7.0, 0.6, 1.0]
        }
    })?;
    let tiles: Vec<Tile> = Wrap::ALL
        .iter()
        .map(|&w| Tile {
            params: params(Filter::Nearest, w, Convention::Center, Origin::UpperLeft),
            view: GridTransform {
                scale: 3.0,
                offset: [0.0, 0.0],
                rotate_deg: 0.0,
            },
        })
        .collect();
    figs.push(figure(
        out,
        "sample2d-wrap-sheet",
        "Wrap modes over uv in [-1, 2]: repeat, mirrored-repeat, clamp-to-edge, clamp-to-border \
         (opaque black), mirror-clamp-to-edge",
        "An 8x8 ramp (red along u, green along v, texel (0, 0) dark), nearest, 96x96 per tile; \
         the unit square is the middle ninth of each tile.",
        sheet(gpu, &tex, &tiles, 96, 96, 5)?,
    )?);
    Ok(figs)
}
