//! Demo figure of volume sampling: slices through a small volume magnified 16x with nearest,
//! trilinear and Hermite filtering, GPU and CPU with the error mask.

use std::path::Path;

use anyhow::Result;

use super::{compared_panels, Figure};
use crate::compare::{compare, Field, Tolerance};
use crate::gpu::ops::volume::{self as op, Backend, Coords};
use crate::gpu::Gpu;
use crate::pair::sample as pair;
use crate::params::sampler::{Convention, Filter, Origin, SamplerParams, Wrap};
use crate::params::volume::VolumeGrid;
use crate::reference::sampler::Reference;
use crate::texture::{Format, Rng, Volume};

const GAP: u32 = 4;

/// The volume figures.
pub fn figures(gpu: &Gpu, out: &Path) -> Result<Vec<Figure>> {
    let n = 6u32;
    let mut rng = Rng::new(0x5_11CE);
    let vol = Volume::from_fn([n; 3], Format::Rgba8, |_, _, _| {
        [rng.unit(), rng.unit(), rng.unit(), 1.0]
    })?;
    let gv = op::upload(gpu, &vol)?;
    let filters = [Filter::Nearest, Filter::Linear, Filter::Hermite];
    // Slices at voxel layer 1 (a voxel centre), 1.25, 1.5 (between layers) and 2.
    let layers = [1.0f64, 1.25, 1.5, 2.0];
    let tile = 96u32;
    let cols = layers.len() as u32;
    let rows = filters.len() as u32;
    let (w, h) = (
        cols * tile + (cols - 1) * GAP,
        rows * tile + (rows - 1) * GAP,
    );
    let blank = || vec![0.0f64; (w * h * 4) as usize];
    let (mut g, mut c, mut lo, mut hi) = (blank(), blank(), blank(), blank());
    let mut gpu_ms = 0.0;
    for (r, &filter) in filters.iter().enumerate() {
        let params = SamplerParams::new(
            filter,
            [Wrap::ClampToEdge; 3],
            Convention::Center,
            Origin::UpperLeft,
        );
        let reference = Reference::new(&vol, 3, &params)?;
        let prec = pair::glsl_precision(&params, 3);
        for (k, &layer) in layers.iter().enumerate() {
            let at = ((layer + 0.5) / n as f64) as f32;
            let (grid, _) = VolumeGrid::slice(2, at, tile, tile);
            let (values, ms) = op::sample(gpu, &gv, &params, &Coords::Grid(grid), Backend::Glsl)?;
            gpu_ms += ms;
            let pts = grid.points();
            let (ox, oy) = (k as u32 * (tile + GAP), r as u32 * (tile + GAP));
            for (i, p) in pts.iter().enumerate() {
                let s = reference.sample(*p, &prec);
                let (x, y) = (i as u32 % tile, i as u32 / tile);
                let o = (((oy + y) * w + ox + x) * 4) as usize;
                for ch in 0..4 {
                    g[o + ch] = values[i][ch] as f64;
                    c[o + ch] = s.value[ch];
                    lo[o + ch] = s.lo[ch];
                    hi[o + ch] = s.hi[ch];
                }
            }
        }
    }
    let f = |d| Field::new(w, h, 4, d);
    let (gf, cf) = (f(g), f(c));
    let cmp = compare(
        "GLSL volume sampler inside the CPU reference's bounds",
        &gf,
        &cf,
        &Tolerance::Bounds {
            lo: f(lo),
            hi: f(hi),
            why: "f32 coordinates (2 ulps), exact weights, f32 filtering".into(),
        },
    )?;
    let id = "volume-magnified-slices";
    Ok(vec![Figure {
        id: id.into(),
        title: "Slices through a 6x6x6 volume magnified 16x: nearest, trilinear, Hermite".into(),
        caption: "A random opaque RGBA8 volume, clamp-to-edge, sliced at voxel layers 1, 1.25, \
                  1.5 and 2 (left to right); rows nearest, trilinear (the seed's 8-voxel \
                  formula in the centre convention), Hermite. Between layers trilinear blends \
                  the two neighbouring layers; nearest jumps."
            .into(),
        panels: compared_panels(out, id, &gf, &cf, &cmp)?,
        comparison: Some(cmp),
        gpu_ms: Some(gpu_ms),
    }])
}
