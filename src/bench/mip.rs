//! Benchmarks of mip chain generation, each against its alternatives in the same run, for a
//! 4096x4096 (power-of-two), a 4095x3071 (odd) and a 256^3 volume RGBA8 full chain: the kept
//! GLSL chain (two levels per dispatch where `FUSE2` fuses; the odd chain on storage images,
//! one dispatch per level) against the driver's `vkCmdBlitImage` chain (one submission), a
//! multithreaded CPU box on all cores, and one GLSL dispatch per level on buffers; probes show
//! the tiled fused step alone on buffers (`mip_fused.comp`, without `FUSE2`: the odd chain's
//! path before the image chain). Every
//! figure of merit is host wall time, from the first submission to the last fence on the GPU
//! sides; the GPU timestamps of the same runs (summed over the GLSL chain's dispatches) are a
//! row of their own.
//!
//! The CPU box is a fair competitor, not the reference: power-of-two steps sum the 2x2(x2)
//! texels of all four channels at once in a u64 (16 bits per channel: at most 8 * 255 + 4
//! fits), split by output rows over `std::thread::scope` threads; other steps fall back to the
//! reference. Its results are checked equal to the reference (`tests/mip.rs`).

use anyhow::Result;

use super::{measure_interleaved, time_secs, BenchOpts, BenchRow};
use crate::gpu::ops::mip::{self as op, MipOptions};
use crate::gpu::ops::sample2d::vk_format;
use crate::gpu::Gpu;
use crate::pair::mip::random_base;
use crate::params::mip::{full_levels, level_size, Level};
use crate::texture::Format;

/// Threads the CPU box uses: every core.
pub fn cpu_threads() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// RGBA8 texel spread to 16 bits per channel.
fn spread(v: u32) -> u64 {
    let v = v as u64;
    (v & 0xFF) | (v & 0xFF00) << 8 | (v & 0xFF_0000) << 16 | (v & 0xFF00_0000) << 24
}

/// Inverse of [`spread`] after the sum was divided (each lane below 256).
fn pack(s: u64) -> u32 {
    ((s & 0xFF) | (s >> 8) & 0xFF00 | (s >> 16) & 0xFF_0000 | (s >> 24) & 0xFF00_0000) as u32
}

/// One power-of-two RGBA8 step on `threads` threads (exact: `(sum + P/2) / P` per channel,
/// P = 4 or 8 a shift, the same integers as the reference).
fn box_step_pot(src: &[u32], size: [u32; 3], out: &mut [u32], threads: usize) {
    let dst = level_size(size, 1);
    let [sw, sh, _] = size.map(|n| n as usize);
    let [dw, dh, dd] = dst.map(|n| n as usize);
    let (tx, ty, tz) = (size[0] > 1, size[1] > 1, size[2] > 1);
    let shift = tx as u32 + ty as u32 + tz as u32;
    let half = if shift == 0 { 0 } else { 1u64 << (shift - 1) };
    let half = half * 0x0001_0001_0001_0001;
    let mask = 0x00FF_00FF_00FF_00FFu64;
    debug_assert_eq!(out.len(), dw * dh * dd);
    let rows = dh * dd;
    // Small levels on one thread: spawning costs more than they do.
    let threads = if out.len() < 1 << 16 {
        1
    } else {
        threads.max(1)
    };
    let per = rows.div_ceil(threads).max(1);
    std::thread::scope(|s| {
        for (chunk, block) in out.chunks_mut(per * dw).enumerate() {
            s.spawn(move || {
                for (r, row) in block.chunks_mut(dw).enumerate() {
                    let row_index = chunk * per + r;
                    let (y, z) = (row_index % dh, row_index / dh);
                    let (y0, z0) = (if ty { 2 * y } else { y }, if tz { 2 * z } else { z });
                    let line =
                        |yy: usize, zz: usize| &src[(zz * sh + yy) * sw..(zz * sh + yy + 1) * sw];
                    let mut lines = [line(y0, z0); 4];
                    let mut n = 1;
                    if ty {
                        lines[n] = line(y0 + 1, z0);
                        n += 1;
                    }
                    if tz {
                        lines[n] = line(y0, z0 + 1);
                        n += 1;
                        if ty {
                            lines[n] = line(y0 + 1, z0 + 1);
                            n += 1;
                        }
                    }
                    for (x, o) in row.iter_mut().enumerate() {
                        let mut acc = half;
                        for l in &lines[..n] {
                            if tx {
                                acc += spread(l[2 * x]) + spread(l[2 * x + 1]);
                            } else {
                                acc += spread(l[x]);
                            }
                        }
                        *o = pack((acc >> shift) & mask);
                    }
                }
            });
        }
    });
}

/// The multithreaded CPU box of an RGBA8 chain, its levels allocated (and touched) once, as
/// the GPU's are, so a run measures the filtering and not the page faults of fresh memory.
pub struct CpuBox {
    sizes: Vec<[u32; 3]>,
    levels: Vec<Vec<u32>>,
    threads: usize,
}

impl CpuBox {
    /// The chain of `levels` levels of an RGBA8 `base` on `threads` threads.
    pub fn new(base: &Level, levels: u32, threads: usize) -> Result<Self> {
        anyhow::ensure!(
            base.format == Format::Rgba8,
            "the CPU box benchmark is RGBA8 only"
        );
        let sizes = crate::params::mip::chain_sizes(base.size, levels)?;
        let mut bufs: Vec<Vec<u32>> = sizes
            .iter()
            .map(|&s| vec![1u32; crate::params::mip::texels(s)])
            .collect();
        bufs[0] = bytemuck::pod_collect_to_vec(&base.data);
        Ok(Self {
            sizes,
            levels: bufs,
            threads,
        })
    }

    /// Makes every level from the one before: power-of-two steps on the threads, others
    /// through the reference.
    pub fn run(&mut self) {
        for k in 1..self.sizes.len() {
            let size = self.sizes[k - 1];
            let (done, rest) = self.levels.split_at_mut(k);
            let (src, dst) = (&done[k - 1], &mut rest[0]);
            if size.iter().all(|&n| n == 1 || n % 2 == 0) {
                box_step_pot(src, size, dst, self.threads);
            } else {
                let prev = Level {
                    size,
                    format: Format::Rgba8,
                    data: bytemuck::cast_slice(src).to_vec(),
                };
                let next = crate::reference::mip::downsample(&prev);
                dst.copy_from_slice(&bytemuck::pod_collect_to_vec::<u8, u32>(&next.data));
            }
        }
    }

    /// The levels.
    #[cfg_attr(not(test), allow(dead_code))] // the test against the reference reads them
    pub fn levels(&self) -> Vec<Level> {
        self.sizes
            .iter()
            .zip(&self.levels)
            .map(|(&size, l)| Level {
                size,
                format: Format::Rgba8,
                data: bytemuck::cast_slice(l).to_vec(),
            })
            .collect()
    }
}

/// The multithreaded CPU box chain of an RGBA8 base (see [`CpuBox`]).
#[cfg_attr(not(test), allow(dead_code))] // the test against the reference runs it
pub fn cpu_box_chain(base: &Level, levels: u32, threads: usize) -> Result<Vec<Level>> {
    let mut b = CpuBox::new(base, levels, threads)?;
    b.run();
    Ok(b.levels())
}

/// One dispatch per level on buffers (the fused paths and the image chain off).
fn per_level() -> MipOptions {
    MipOptions {
        fuse: false,
        fuse_tiled: false,
        images: false,
        ..MipOptions::default()
    }
}

/// The prepared sides of one RGBA8 chain: the kept GLSL chain (`MipOptions::default`), the
/// alternatives it was chosen over (one dispatch per level; the tiled fused step everywhere,
/// without `FUSE2`; the generic path; `FUSE2` from the base's buffer), the driver's blit chain
/// and the CPU box.
struct Sides {
    glsl: op::GpuChain,
    one_by_one: op::GpuChain,
    tiled: op::GpuChain,
    generic: op::GpuChain,
    buffered: op::GpuChain,
    blit: crate::gpu::blit::BlitChain,
    cpu: CpuBox,
}

impl Sides {
    /// Every side of the chain of `levels` levels of `base`, the CPU box on `threads`.
    fn prepare(gpu: &Gpu, base: &Level, levels: u32, threads: usize) -> Result<Self> {
        let with = |o: MipOptions| op::prepare(gpu, base, levels, &o);
        Ok(Self {
            glsl: with(MipOptions::default())?,
            one_by_one: with(per_level())?,
            tiled: with(MipOptions {
                fuse: false,
                images: false,
                ..MipOptions::default()
            })?,
            generic: with(MipOptions {
                tile_x: 1,
                vec4: false,
                fuse_tiled: false,
                images: false,
                ..MipOptions::default()
            })?,
            buffered: with(MipOptions {
                image_base: false,
                ..MipOptions::default()
            })?,
            blit: gpu.blit_chain(vk_format(Format::Rgba8), base.size, levels, &base.data)?,
            cpu: CpuBox::new(base, levels, threads)?,
        })
    }

    /// Every side in host wall time from its first submission to its last fence (the GLSL
    /// chain's several submissions, the blit's one), which is what a caller waits for, in
    /// one interleaved sitting of `runs`; and the GPU timestamps of the GLSL and blit runs
    /// kept beside (warm-up dropped), since on lavapipe they need not bracket the work. The
    /// generic path only where `generic_probe` (0 else).
    fn measure(
        &mut self,
        gpu: &Gpu,
        runs: usize,
        generic_probe: bool,
    ) -> Result<(Vec<super::Stats>, [super::Stats; 2])> {
        let mut stamps: [Vec<f64>; 2] = [Vec::new(), Vec::new()];
        let wall = |f: &mut dyn FnMut() -> Result<f64>, stamps: &mut Vec<f64>| -> Result<f64> {
            let t = std::time::Instant::now();
            let ns = f()?;
            let ms = t.elapsed().as_secs_f64() * 1e3;
            stamps.push(ns * 1e-6);
            Ok(ms)
        };
        let [glsl_stamps, blit_stamps] = &mut stamps;
        let Self {
            glsl,
            one_by_one,
            tiled,
            generic,
            buffered,
            blit,
            cpu,
        } = self;
        let s = measure_interleaved(
            runs,
            &mut [
                &mut || wall(&mut || Ok(glsl.run(gpu)?), glsl_stamps),
                &mut || wall(&mut || Ok(blit.run(gpu)?), blit_stamps),
                &mut || {
                    Ok(time_secs(|| {
                        cpu.run();
                        Ok(())
                    })? * 1e3)
                },
                &mut || wall(&mut || Ok(one_by_one.run(gpu)?), &mut Vec::new()),
                &mut || wall(&mut || Ok(tiled.run(gpu)?), &mut Vec::new()),
                &mut || {
                    Ok(if generic_probe {
                        wall(&mut || Ok(generic.run(gpu)?), &mut Vec::new())?
                    } else {
                        0.0
                    })
                },
                &mut || wall(&mut || Ok(buffered.run(gpu)?), &mut Vec::new()),
            ],
        )?;
        // The warm-up run is not among the measurements.
        let stamp = |v: &[f64]| super::Stats::of(&v[1..]);
        Ok((s, [stamp(&stamps[0]), stamp(&stamps[1])]))
    }
}

/// The rows of one RGBA8 chain: the kept GLSL chain against the driver's blit chain and the
/// CPU box, and probes of the alternatives it was chosen over, all in one sitting
/// ([`Sides`]).
fn chain_rows(
    gpu: &Gpu,
    opts: &BenchOpts,
    size: [u32; 3],
    name: String,
    blit_goal: Option<f64>,
    generic_probe: bool,
    rows: &mut Vec<BenchRow>,
) -> Result<()> {
    let threads = cpu_threads();
    let profile = if cfg!(debug_assertions) {
        "dev profile"
    } else {
        "release"
    };
    let cpu_name = format!("CPU box, {threads} threads ({profile})");
    let blit_name = if size[2] > 1 {
        "vkCmdBlitImage 3D chain (linear)"
    } else {
        "vkCmdBlitImage chain (linear)"
    };
    let base = random_base(size, Format::Rgba8)?;
    let levels = full_levels(base.size);
    let mut sides = Sides::prepare(gpu, &base, levels, threads)?;
    let (s, [glsl_ts, blit_ts]) = sides.measure(gpu, opts.runs.max(5), generic_probe)?;
    let (glsl, one_by_one) = (&sides.glsl, &sides.one_by_one);
    let brackets = |ts: &super::Stats, wall: &super::Stats| {
        if gpu.timestamps() && ts.median <= wall.median {
            format!("{:.0}% of the wall time", 100.0 * ts.median / wall.median)
        } else {
            "no timestamps: wall time".to_string()
        }
    };
    let per: Vec<String> = glsl
        .run_steps(gpu)?
        .iter()
        .map(|ns| format!("{:.2}", ns * 1e-6))
        .collect();
    log::info!(
        "{name}: {} dispatches (one per level: {}), per dispatch (ms): {}",
        glsl.dispatches(),
        one_by_one.dispatches(),
        per.join(" ")
    );
    let gpu_row = format!(
        "  GPU timestamps of the same runs (GLSL: {}; blit: {})",
        brackets(&glsl_ts, &s[0]),
        brackets(&blit_ts, &s[1])
    );
    let per_level_name = format!(
        "GLSL one dispatch per level ({} dispatches)",
        one_by_one.dispatches()
    );
    rows.push(BenchRow::ms(name, s[0], blit_name, s[1], blit_goal));
    rows.push(BenchRow::ms(gpu_row, glsl_ts, blit_name, blit_ts, None));
    rows.push(BenchRow::ms(
        "  the same".into(),
        s[0],
        &cpu_name,
        s[2],
        Some(1.0),
    ));
    rows.push(BenchRow::ms(
        format!("  the same ({} dispatches)", glsl.dispatches()),
        s[0],
        &per_level_name,
        s[3],
        None,
    ));
    if glsl.base_from_image() {
        rows.push(BenchRow::ms(
            "  the same (FUSE2's first step from the packed base image)".into(),
            s[0],
            "the same, from the base's buffer",
            s[6],
            None,
        ));
    }
    rows.push(BenchRow::ms(
        "  probe: tiled fused steps only (mip_fused.comp, no FUSE2)".into(),
        s[4],
        &per_level_name,
        s[3],
        None,
    ));
    if generic_probe {
        rows.push(BenchRow::ms(
            "  probe: GLSL generic path (no SWAR, no fusing), 1 output/invocation".into(),
            s[5],
            blit_name,
            s[1],
            None,
        ));
    }
    Ok(())
}

/// The odd 2D chain's base extent.
pub(super) fn odd_size(opts: &BenchOpts) -> [u32; 2] {
    if opts.quick {
        [1023, 767]
    } else {
        [4095, 3071]
    }
}

/// The benchmarked chains: base extent, row name.
fn chains(opts: &BenchOpts) -> [([u32; 3], String); 3] {
    let side = if opts.quick { 1024 } else { 4096 };
    let odd = odd_size(opts);
    let vside = if opts.quick { 64 } else { 256 };
    [
        ([side, side, 1], format!("mip chain RGBA8 {side}^2, GLSL")),
        (
            [odd[0], odd[1], 1],
            format!("mip chain RGBA8 {}x{} (odd), GLSL", odd[0], odd[1]),
        ),
        (
            [vside; 3],
            format!("mip chain RGBA8 volume {vside}^3, GLSL"),
        ),
    ]
}

/// The names `--filter` matches.
pub fn names(opts: &BenchOpts) -> Vec<String> {
    chains(opts).into_iter().map(|(_, n)| n).collect()
}

/// The mip benchmarks.
pub fn benches(gpu: &Gpu, opts: &BenchOpts) -> Result<Vec<BenchRow>> {
    let mut rows = Vec::new();
    for (i, (size, name)) in chains(opts).into_iter().enumerate() {
        if opts.wants(&name) {
            // The power-of-two 2D chain carries the 3x goal against the blit, and the
            // generic-path probe.
            let pot2d = i == 0;
            chain_rows(
                gpu,
                opts,
                size,
                name,
                pot2d.then_some(3.0),
                pot2d,
                &mut rows,
            )?;
        }
    }
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;
    use texmap::pair::mip::random_base;
    use texmap::reference::mip as reference;
    use texmap::texture::Format;

    #[test]
    fn the_benchmark_cpu_box_equals_the_reference() {
        for (size, levels) in [
            ([64, 32, 1], 7),
            ([16, 8, 4], 5),
            ([12, 10, 1], 4),
            ([8, 8, 8], 4),
        ] {
            let base = random_base(size, Format::Rgba8).unwrap();
            let fast = cpu_box_chain(&base, levels, 3).unwrap();
            assert_eq!(fast, reference::chain(&base, levels), "{size:?}");
        }
    }
}
