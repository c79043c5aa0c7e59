//! `--device A,B --compare` on `texmap sample` and `texmap volume`: the same texture, sampler
//! and points on each device's `VkSampler`, each device judged against the reference's bounds
//! for that device, and every pair of devices held against each other, with the evidence
//! (each device's values and images, the reference, the difference masks) in one folder.
//!
//! Two drivers may both be inside the spec's freedom and still differ, so the pairs are
//! reported (where, by how much), not judged: the verdicts are each device's against the
//! reference.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};

use super::sampling::{decimal, write_point_values};
use super::{usage, CliCtx, Outcome};
use crate::compare::{compare, field_image, mask_image, Comparison, Field, Tolerance};
use crate::gpu::ops::sample as op;
use crate::pair::sample as pair;
use crate::params::sampler::SamplerParams;
use crate::reference::sampler::{Coord, TexelSource};

/// How many differing points a pair lists on standard output (the evidence lists them all).
const LISTED: usize = 5;

/// One device of a cross-device run: what opens it (`#N`) and its label in the output.
#[derive(Debug, Clone)]
pub struct Target {
    /// `#N`, as `--device` takes it.
    pub spec: String,
    /// A short unique name (the driver's, as `conformance --device all` labels it).
    pub label: String,
}

/// The devices `--device` lists (`all` or a comma list), or `None` for one device. Each item
/// must name exactly one device (bad usage otherwise, listing the devices).
pub fn targets(ctx: &CliCtx) -> Result<Option<Vec<Target>>> {
    let Some((entries, picked)) = super::conformance::picked_devices(ctx)? else {
        return Ok(None);
    };
    if picked.len() < 2 {
        return Err(usage(anyhow::anyhow!(
            "--device {:?}: names {} device(s); holding drivers against each other needs at \
             least two (e.g. --device llvmpipe,swiftshader)",
            ctx.global.device.as_deref().unwrap_or(""),
            picked.len()
        )));
    }
    let labels =
        crate::conformance::unique_labels(picked.iter().map(|&i| entries[i].slug()).collect());
    Ok(Some(
        picked
            .into_iter()
            .zip(labels)
            .map(|(i, label)| Target {
                spec: format!("#{i}"),
                label,
            })
            .collect(),
    ))
}

/// The devices of a level-0 run of `what` (`sample`, `volume`) when `--device` lists several
/// ([`targets`], the flags checked by [`check_flags`]), or `None` for one device. Across levels
/// (`levels`) takes one device; `points` names the plain points format for the message.
pub fn level0_targets(
    run: &super::sampling::RunArgs,
    what: &str,
    points: &str,
    levels: bool,
    ctx: &CliCtx,
) -> Result<Option<Vec<Target>>> {
    let across = targets(ctx)?;
    if across.is_some() {
        check_flags(run, what)?;
        if levels {
            return Err(usage(anyhow::anyhow!(
                "{what} --device with several devices samples level 0 (no --lod/--mipmap flags, \
                 {points} points); across levels give one device"
            )));
        }
    }
    Ok(across)
}

/// What a cross-device run is asked: the flags checked against a device list, before anything
/// is read. `what` names the command for messages.
pub fn check_flags(run: &super::sampling::RunArgs, what: &str) -> Result<()> {
    use super::SamplerBackend as B;
    if !run.compare {
        return Err(usage(anyhow::anyhow!(
            "{what} --device with several devices needs --compare: it holds each device's \
             VkSampler against the reference and against each other"
        )));
    }
    if run.backend.iter().any(|b| *b != B::Driver) {
        return Err(usage(anyhow::anyhow!(
            "{what} --device with several devices compares the devices' driver oracles \
             (--backend driver, the default there); the GLSL sampler and the reference are the \
             same on every device"
        )));
    }
    if run.output.is_some() || run.golden.golden.is_some() {
        return Err(usage(anyhow::anyhow!(
            "{what} --device with several devices writes each device's values into the \
             evidence folder (--evidence DIR); -o and --golden take one device"
        )));
    }
    Ok(())
}

/// A cross-device run: one image, its sampler, the points (every sample's coordinate) and the
/// coordinates as the GPU takes them, drawn `width` x `height` (a list of points: `n` x 1).
pub struct Across<'a, T, C> {
    /// A 2D texture or a volume.
    pub image: &'a T,
    /// The sampler description.
    pub params: SamplerParams,
    /// The coordinates as the driver op takes them.
    pub coords: op::Coords<'a>,
    /// Every sample's coordinate.
    pub points: &'a [C],
    /// The layout of the values: a view's or slice's size, or `n` x 1 for points.
    pub width: u32,
    /// See [`Self::width`].
    pub height: u32,
    /// Whether the samples are a points file (values written as text too).
    pub is_points: bool,
    /// Where the evidence goes.
    pub evidence: &'a Path,
}

/// One device's run: its values and its verdict against the reference.
struct DeviceRun {
    label: String,
    name: String,
    values: Vec<[f32; 4]>,
    verdict: Comparison,
}

/// Where and by how much two devices' values differ.
#[derive(Debug, Clone, PartialEq)]
pub struct PairDiff {
    /// Samples compared (those with finite coordinates).
    pub compared: usize,
    /// The samples (indices into the points) where any channel differs.
    pub differing: Vec<usize>,
    /// The largest `|a - b|` over every channel and sample.
    pub max_abs: f64,
}

/// Compares `a` and `b` at the samples `kept`, exactly: any difference is counted.
pub fn pair_diff(a: &[[f32; 4]], b: &[[f32; 4]], kept: &[usize]) -> PairDiff {
    let mut differing = Vec::new();
    let mut max_abs: f64 = 0.0;
    for &i in kept {
        let d = (0..4)
            .map(|c| {
                let (x, y) = (a[i][c], b[i][c]);
                if x.to_bits() == y.to_bits() || x == y {
                    0.0
                } else if x.is_nan() || y.is_nan() {
                    f64::INFINITY
                } else {
                    (x as f64 - y as f64).abs()
                }
            })
            .fold(0.0, f64::max);
        if d > 0.0 {
            differing.push(i);
            max_abs = max_abs.max(d);
        }
    }
    PairDiff {
        compared: kept.len(),
        differing,
        max_abs,
    }
}

fn to_field(w: u32, h: u32, rows: impl Iterator<Item = [f64; 4]>) -> Field {
    Field::new(w, h, 4, rows.flatten().collect())
}

fn values(v: &[f32; 4]) -> String {
    let c: Vec<String> = v.iter().map(|&x| decimal(x)).collect();
    c.join(" ")
}

fn coord<C: Coord>(p: C, dims: usize) -> String {
    let c: Vec<String> = p.uvw()[..dims].iter().map(|x| x.to_string()).collect();
    c.join(", ")
}

/// What a cross-device run prints: each line to standard output and to the evidence's
/// `summary.txt`.
struct Summary(String);

impl Summary {
    fn say(&mut self, line: String) -> Result<()> {
        outln!("{line}")?;
        self.0.push_str(&line);
        self.0.push('\n');
        Ok(())
    }
}

/// Runs `job` on every device of `targets`: prints each device's verdict against the reference
/// (its own sub-texel bits) and each pair's differences, and writes the evidence. Exit 1 when a
/// device fails its bounds or cannot run the mode.
pub fn run<T, C>(job: &Across<T, C>, targets: &[Target], ctx: &CliCtx) -> Result<Outcome>
where
    T: TexelSource,
    C: Coord + std::fmt::Debug,
{
    let dims = job.image.dims();
    std::fs::create_dir_all(job.evidence)
        .with_context(|| format!("cannot create evidence folder {}", job.evidence.display()))?;
    // The driver's result at a NaN or infinite coordinate is undefined (the spec): such points
    // are left out of every verdict and pair, and counted.
    let finite = |p: &C| p.uvw()[..dims].iter().all(|c| c.is_finite());
    let kept: Vec<usize> = (0..job.points.len())
        .filter(|&i| finite(&job.points[i]))
        .collect();
    let mut summary = Summary(String::new());
    if kept.len() < job.points.len() {
        summary.say(format!(
            "{} of {} points have NaN or infinite coordinates, where VkSampler's result is \
             undefined: left out of every verdict and pair",
            job.points.len() - kept.len(),
            job.points.len()
        ))?;
    }
    let reference = {
        let s = pair::glsl_samples(job.image, &job.params, job.points)?;
        to_field(job.width, job.height, s.iter().map(|s| s.value))
    };
    crate::texture::save_image(&field_image(&reference), &job.file("reference.png"))?;
    let (runs, mut outcome) = device_runs(job, targets, &kept, ctx, &mut summary)?;
    for r in &runs {
        if !report_device(job, r, &mut summary)? {
            outcome = Outcome::Failure;
        }
    }
    for (i, a) in runs.iter().enumerate() {
        for b in &runs[i + 1..] {
            report_pair(job, a, b, &kept, &mut summary)?;
        }
    }
    summary.say(format!("evidence: {}", job.evidence.display()))?;
    let file = job.file("summary.txt");
    std::fs::write(&file, &summary.0)
        .with_context(|| format!("cannot write {}", file.display()))?;
    Ok(outcome)
}

impl<T, C> Across<'_, T, C> {
    /// The evidence file `name`.
    fn file(&self, name: &str) -> PathBuf {
        self.evidence.join(name)
    }
}

/// Each device of `targets` that opens and has the mode, its driver's values judged against the
/// reference at the points `kept` ([`pair::on_device`]); a device that cannot is that
/// device's failure (said in `summary`, the outcome a failure), and the others still run.
fn device_runs<T: TexelSource, C: Coord>(
    job: &Across<T, C>,
    targets: &[Target],
    kept: &[usize],
    ctx: &CliCtx,
    summary: &mut Summary,
) -> Result<(Vec<DeviceRun>, Outcome)> {
    let params = &job.params;
    let mut outcome = Outcome::Success;
    let mut runs: Vec<DeviceRun> = Vec::new();
    for t in targets {
        let gpu = match ctx.gpu_on(Some(&t.spec)) {
            Ok(g) => g,
            Err(e) => {
                summary.say(format!(
                    "{}: FAIL: cannot run on this device: {e:#}",
                    t.label
                ))?;
                outcome = Outcome::Failure;
                continue;
            }
        };
        let info = gpu.info();
        if let Some(why) = op::driver_unsupported(params, job.image.dims(), info) {
            summary.say(format!("{}: FAIL: cannot run this mode: {why}", t.label))?;
            outcome = Outcome::Failure;
            continue;
        }
        // Judged at the device's own subTexelPrecisionBits: the spec's freedom on it.
        let (vals, ds, bound) = pair::on_device(&gpu, job.image, params, job.coords, job.points)?;
        ctx.check_validation(&gpu)?;
        let pick = |rows: Vec<[f64; 4]>| {
            to_field(kept.len() as u32, 1, kept.iter().map(move |&i| rows[i]))
        };
        let got = pick(vals.iter().map(|v| v.map(|c| c as f64)).collect());
        let verdict = compare(
            &format!("{} driver vs cpu (bounds)", t.label),
            &got,
            &pick(ds.iter().map(|s| s.value).collect()),
            &Tolerance::Bounds {
                lo: pick(ds.iter().map(|s| s.lo).collect()),
                hi: pick(ds.iter().map(|s| s.hi).collect()),
                why: bound.why,
            },
        )?;
        runs.push(DeviceRun {
            label: t.label.clone(),
            name: info.name.clone(),
            values: vals,
            verdict,
        });
    }
    Ok((runs, outcome))
}

/// Says device run `r`'s verdict and writes its evidence (values image, mask, values as text
/// for points). Whether it passed.
fn report_device<T, C>(job: &Across<T, C>, r: &DeviceRun, summary: &mut Summary) -> Result<bool> {
    summary.say(format!("{}: {}", r.label, r.name))?;
    summary.say(format!("{}", r.verdict))?;
    let field = to_field(
        job.width,
        job.height,
        r.values.iter().map(|v| v.map(|c| c as f64)),
    );
    crate::texture::save_image(&field_image(&field), &job.file(&format!("{}.png", r.label)))?;
    crate::texture::save_image(
        &mask_image(&r.verdict),
        &job.file(&format!("{}-vs-reference-mask.png", r.label)),
    )?;
    if job.is_points {
        write_point_values(
            Some(&job.file(&format!("{}.txt", r.label))),
            true,
            &r.values,
        )?;
    }
    Ok(r.verdict.passed)
}

/// Says where and by how much devices `a` and `b` differ at the points `kept` (the first
/// [`LISTED`] differences listed), and writes the pair's listing and difference mask.
fn report_pair<T: TexelSource, C: Coord>(
    job: &Across<T, C>,
    a: &DeviceRun,
    b: &DeviceRun,
    kept: &[usize],
    summary: &mut Summary,
) -> Result<()> {
    let dims = job.image.dims();
    let d = pair_diff(&a.values, &b.values, kept);
    let name = format!("{}-vs-{}", a.label, b.label);
    let mut line = format!(
        "{} vs {}: {} of {} samples differ, max|d| {:.3e} (reported, not judged: each \
         driver is judged against the reference above; two may differ within the spec)",
        a.label,
        b.label,
        d.differing.len(),
        d.compared,
        d.max_abs
    );
    let mut listing = String::new();
    for &k in &d.differing {
        let _ = writeln!(
            listing,
            "#{k} ({}): {} {} | {} {}",
            coord(job.points[k], dims),
            a.label,
            values(&a.values[k]),
            b.label,
            values(&b.values[k])
        );
    }
    for l in listing.lines().take(LISTED) {
        line.push_str("\n    ");
        line.push_str(l);
    }
    if d.differing.len() > LISTED {
        let _ = write!(
            line,
            "\n    ... {} more in {}",
            d.differing.len() - LISTED,
            job.file(&format!("{name}.txt")).display()
        );
    }
    summary.say(line)?;
    std::fs::write(job.file(&format!("{name}.txt")), &listing)
        .with_context(|| format!("cannot write {}", job.file(&name).display()))?;
    crate::texture::save_image(
        &difference_mask(job.width, job.height, &d),
        &job.file(&format!("{name}-mask.png")),
    )?;
    Ok(())
}

/// A pair's difference mask: red where the two devices differ, green where they agree, laid
/// out as the values are drawn.
fn difference_mask(w: u32, h: u32, d: &PairDiff) -> image::RgbaImage {
    let n = w as usize * h as usize;
    let mut mask = vec![false; n];
    for &i in &d.differing {
        mask[i] = true;
    }
    let cmp = Comparison {
        what: String::new(),
        tolerance: String::new(),
        passed: d.differing.is_empty(),
        pixels: n,
        over: d.differing.len(),
        max_abs: vec![d.max_abs],
        rmse: 0.0,
        psnr: f64::INFINITY,
        excess: mask.iter().map(|&m| if m { 1.0 } else { 0.0 }).collect(),
        mask,
        width: w,
        height: h,
        first_failure: None,
    };
    mask_image(&cmp)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_pair_counts_every_differing_sample_and_its_largest_difference() {
        let a = [[0.0, 0.5, 1.0, 1.0], [0.25; 4], [f32::NAN; 4], [1.0; 4]];
        let mut b = a;
        b[1][2] = 0.5;
        b[3][0] = 0.0;
        // Sample 2 (NaN in both, bit for bit) agrees; 3 is left out.
        let d = pair_diff(&a, &b, &[0, 1, 2]);
        assert_eq!(d.differing, vec![1]);
        assert_eq!(d.max_abs, 0.25);
        assert_eq!(d.compared, 3);
        let d = pair_diff(&a, &b, &[0, 1, 2, 3]);
        assert_eq!((d.differing, d.max_abs), (vec![1, 3], 1.0));
    }
}
