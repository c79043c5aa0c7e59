//! `texmap bench`: each measurement next to its anchor (the real alternative), measured in the
//! same run, reported as median, min and max of at least 5 runs and as a ratio. The machine is
//! shared and noisy, so only the ratio is meaningful.
//!
//! A feature adds `pub fn benches(gpu: &Gpu, opts: &BenchOpts) -> Result<Vec<BenchRow>>` in
//! `src/bench/<feature>.rs` and one line to [`run`].

pub mod int32;
pub mod mip;
pub mod noise;
pub mod raster;
pub mod sample2d;
pub mod volume;

use std::time::Instant;

use anyhow::{ensure, Result};
use serde::Serialize;

use crate::gpu::Gpu;

/// Options shared by all benchmarks.
#[derive(Debug, Clone)]
pub struct BenchOpts {
    /// Repetitions per measurement (at least 5).
    pub runs: usize,
    /// Smaller problem sizes, for a quick look.
    pub quick: bool,
    /// Only benchmarks whose name contains this.
    pub filter: Option<String>,
}

impl Default for BenchOpts {
    fn default() -> Self {
        Self {
            runs: 7,
            quick: false,
            filter: None,
        }
    }
}

impl BenchOpts {
    /// Whether the benchmark printed as `name` is selected: the filter is a case-insensitive
    /// part of the printed name (see [`names`]).
    pub fn wants(&self, name: &str) -> bool {
        self.filter
            .as_deref()
            .is_none_or(|f| name.to_lowercase().contains(&f.to_lowercase()))
    }
}

/// The machine a benchmark ran on, for the header and the JSON: ratios depend on the CPU model
/// (a CPU device such as lavapipe runs the GPU rows on the same cores as the anchors), so a
/// figure without its machine cannot be compared with another.
#[derive(Debug, Clone, Serialize)]
pub struct Machine {
    /// The host CPU's model (`model name` of /proc/cpuinfo; the architecture where there is none).
    pub cpu: String,
    /// Cores this process may use (`available_parallelism`): the CPU anchors' thread count.
    pub cores: usize,
    /// The Vulkan device's name.
    pub device: String,
    /// Threads a CPU device runs its work on (`LP_NUM_THREADS`, else one per core; lavapipe's own
    /// rule), `None` on a GPU.
    pub device_threads: Option<usize>,
}

impl Machine {
    /// Reads the host and the opened device.
    pub fn probe(gpu: &Gpu) -> Self {
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        let cpu = std::fs::read_to_string("/proc/cpuinfo")
            .ok()
            .and_then(|s| cpu_model(&s))
            .unwrap_or_else(|| std::env::consts::ARCH.to_string());
        let device_threads = (gpu.info().device_type == "CPU").then(|| {
            std::env::var("LP_NUM_THREADS")
                .ok()
                .and_then(|v| v.parse::<usize>().ok())
                .unwrap_or(cores)
                // LP_NUM_THREADS=0: llvmpipe runs the work on its queue thread.
                .max(1)
        });
        Self {
            cpu,
            cores,
            device: gpu.info().name.clone(),
            device_threads,
        }
    }

    /// One line: `CPU, N cores; device (a CPU device on M threads)`.
    pub fn text(&self) -> String {
        let plural = |n: usize, w: &str| format!("{n} {w}{}", if n == 1 { "" } else { "s" });
        let threads = match self.device_threads {
            Some(n) => format!(
                ", a CPU device: the GPU rows run on {}",
                plural(n, "thread")
            ),
            None => String::new(),
        };
        format!(
            "{} on {}, {}{threads}",
            self.device,
            self.cpu,
            plural(self.cores, "core")
        )
    }
}

/// The first `model name` of a /proc/cpuinfo text, with runs of spaces squeezed.
fn cpu_model(cpuinfo: &str) -> Option<String> {
    cpuinfo.lines().find_map(|l| {
        let (key, value) = l.split_once(':')?;
        (key.trim() == "model name" && !value.trim().is_empty())
            .then(|| value.split_whitespace().collect::<Vec<_>>().join(" "))
    })
}

/// Median, minimum and maximum of a set of measurements.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Stats {
    /// Median.
    pub median: f64,
    /// Smallest.
    pub min: f64,
    /// Largest.
    pub max: f64,
}

impl Stats {
    /// Statistics of `samples` (non-empty).
    pub fn of(samples: &[f64]) -> Self {
        let mut s = samples.to_vec();
        s.sort_by(f64::total_cmp);
        let n = s.len();
        let median = if n % 2 == 1 {
            s[n / 2]
        } else {
            (s[n / 2 - 1] + s[n / 2]) / 2.0
        };
        Self {
            median,
            min: s[0],
            max: s[n - 1],
        }
    }
}

/// Runs `f` `runs` times (after one warm-up run) and returns the statistics of what it returns.
pub fn measure(runs: usize, mut f: impl FnMut() -> Result<f64>) -> Result<Stats> {
    ensure!(runs >= 1, "at least one run");
    f()?;
    let samples = (0..runs).map(|_| f()).collect::<Result<Vec<f64>>>()?;
    Ok(Stats::of(&samples))
}

/// Runs each of `fs` once to warm up, then `runs` rounds of each in turn (so that the shared
/// machine's load swings hit all alike), and returns the statistics of each.
pub fn measure_interleaved(
    runs: usize,
    fs: &mut [&mut dyn FnMut() -> Result<f64>],
) -> Result<Vec<Stats>> {
    ensure!(runs >= 1, "at least one run");
    for f in fs.iter_mut() {
        f()?;
    }
    let mut samples = vec![Vec::with_capacity(runs); fs.len()];
    for _ in 0..runs {
        for (f, s) in fs.iter_mut().zip(&mut samples) {
            s.push(f()?);
        }
    }
    Ok(samples.iter().map(|s| Stats::of(s)).collect())
}

/// Seconds `f` takes on the host.
pub fn time_secs(f: impl FnOnce() -> Result<()>) -> Result<f64> {
    let t = Instant::now();
    f()?;
    Ok(t.elapsed().as_secs_f64())
}

/// One benchmark: a measurement against its anchor.
#[derive(Debug, Clone, Serialize)]
pub struct BenchRow {
    /// What is measured (`sample2d bilinear 2048^2 -> 4096^2`).
    pub name: String,
    /// Unit of both values (`Msamp/s`, `us`).
    pub unit: String,
    /// Whether a larger value is better (throughput) or worse (latency).
    pub higher_is_better: bool,
    /// texmap's measurement.
    pub value: Stats,
    /// What it is compared with.
    pub anchor_name: String,
    /// The anchor's measurement.
    pub anchor: Stats,
    /// The ratio the issue asks for, if any (`1.5` = 1.5x the anchor).
    pub goal: Option<f64>,
}

impl BenchRow {
    /// A throughput row in Msamples/s (higher is better) against `anchor`.
    pub fn msamp(
        name: String,
        value: Stats,
        anchor_name: &str,
        anchor: Stats,
        goal: Option<f64>,
    ) -> Self {
        Self::with_unit("Msamp/s", true, name, value, anchor_name, anchor, goal)
    }

    /// A latency row in milliseconds (lower is better) against `anchor`.
    pub fn ms(
        name: String,
        value: Stats,
        anchor_name: &str,
        anchor: Stats,
        goal: Option<f64>,
    ) -> Self {
        Self::with_unit("ms", false, name, value, anchor_name, anchor, goal)
    }

    fn with_unit(
        unit: &str,
        higher_is_better: bool,
        name: String,
        value: Stats,
        anchor_name: &str,
        anchor: Stats,
        goal: Option<f64>,
    ) -> Self {
        BenchRow {
            name,
            unit: unit.into(),
            higher_is_better,
            value,
            anchor_name: anchor_name.into(),
            anchor,
            goal,
        }
    }

    /// How many times better than the anchor (medians).
    pub fn ratio(&self) -> f64 {
        if self.higher_is_better {
            self.value.median / self.anchor.median
        } else {
            self.anchor.median / self.value.median
        }
    }

    /// One line for the report.
    pub fn text(&self) -> String {
        let goal = match self.goal {
            Some(g) => format!(
                " (goal {g}x: {})",
                if self.ratio() >= g { "met" } else { "not met" }
            ),
            None => String::new(),
        };
        format!(
            "{:<44} {:>10.2} {} [{:.2}..{:.2}]  vs {:<34} {:>10.2} [{:.2}..{:.2}]  ratio {:.2}x{goal}",
            self.name,
            self.value.median,
            self.unit,
            self.value.min,
            self.value.max,
            self.anchor_name,
            self.anchor.median,
            self.anchor.min,
            self.anchor.max,
            self.ratio()
        )
    }
}

/// The host's own benchmark: an empty dispatch's record + submit + wait round trip against a
/// bare fence round trip (an empty command buffer), interleaved; untimed (the default, as a
/// user's dispatch) and, for context, with the timestamps a benchmark turns on.
pub fn dispatch_round_trip(gpu: &Gpu, opts: &BenchOpts) -> Result<Vec<BenchRow>> {
    if !opts.wants(DISPATCH_NAME) {
        return Ok(Vec::new());
    }
    let kernel = gpu.kernel("empty", &[])?;
    let reps = 200;
    let per_call_us = |f: &dyn Fn() -> Result<()>| -> Result<f64> {
        let t = Instant::now();
        for _ in 0..reps {
            f()?;
        }
        Ok(t.elapsed().as_secs_f64() * 1e6 / reps as f64)
    };
    let dispatch_us = |timed: bool| {
        per_call_us(&|| {
            gpu.dispatch_timed(&kernel, &[], &[], [1, 1, 1], timed)?;
            Ok(())
        })
    };
    let fence_us = || {
        per_call_us(&|| {
            gpu.fence_round_trip()?;
            Ok(())
        })
    };
    // The untimed dispatch and the fence again with waits that block at once (no fence
    // polling), for context.
    let poll = gpu.fence_poll();
    let blocking = |f: &dyn Fn() -> Result<f64>| -> Result<f64> {
        gpu.set_fence_poll(std::time::Duration::ZERO);
        let r = f();
        gpu.set_fence_poll(poll);
        r
    };
    let mut plain = || dispatch_us(false);
    let mut timed = || dispatch_us(true);
    let mut fence = fence_us;
    let mut plain_block = || blocking(&|| dispatch_us(false));
    let mut fence_block = || blocking(&fence_us);
    let s = measure_interleaved(
        opts.runs,
        &mut [
            &mut plain,
            &mut timed,
            &mut fence,
            &mut plain_block,
            &mut fence_block,
        ],
    )?;
    let row = |name: &str, value: Stats, anchor_name: &str, anchor: Stats, goal| BenchRow {
        name: name.into(),
        unit: "us".into(),
        higher_is_better: false,
        value,
        anchor_name: anchor_name.into(),
        anchor,
        goal,
    };
    // Goal 1.3x the fence: the ratio of a latency row is anchor / value, so 1/1.3.
    Ok(vec![
        row(
            DISPATCH_NAME,
            s[0],
            "bare fence round trip",
            s[2],
            Some(0.77),
        ),
        row(
            "  the same with timestamps (GpuOptions::timestamps)",
            s[1],
            "bare fence round trip",
            s[2],
            None,
        ),
        row(
            "  the same, waits blocking at once (fence_poll 0)",
            s[3],
            "bare fence round trip, blocking",
            s[4],
            None,
        ),
        row(
            "  bare fence round trip, blocking (fence_poll 0)",
            s[4],
            "bare fence round trip, polling first",
            s[2],
            None,
        ),
    ])
}

const DISPATCH_NAME: &str = "empty dispatch round trip (record+submit+wait)";
const TRANSFER_NAME: &str = "64 KiB buffer write + read back, direct host access";

/// The host's transfers: a 64 KiB buffer written and read back through the buffer's own
/// mapping (where its memory is host-visible and coherent, as on lavapipe) against the same
/// through staging buffers (a copy submission each way), interleaved.
pub fn host_transfer(gpu: &Gpu, opts: &BenchOpts) -> Result<Vec<BenchRow>> {
    if !opts.wants(TRANSFER_NAME) {
        return Ok(Vec::new());
    }
    let data: Vec<u32> = (0..16384u32).collect();
    let buf = gpu.create_buffer(&crate::gpu::BufferDesc::storage("bench transfer", 65536))?;
    let reps = 50;
    let was = gpu.direct_host_access();
    let round_trip = |direct: bool| -> Result<f64> {
        gpu.set_direct_host_access(direct);
        let t = Instant::now();
        for _ in 0..reps {
            gpu.write_buffer(&buf, &data)?;
            let back: Vec<u32> = gpu.read_buffer(&buf)?;
            ensure!(
                back == data,
                "transfer: the read-back bytes differ from the written ones"
            );
        }
        Ok(t.elapsed().as_secs_f64() * 1e6 / reps as f64)
    };
    let s = measure_interleaved(
        opts.runs,
        &mut [&mut || round_trip(true), &mut || round_trip(false)],
    );
    gpu.set_direct_host_access(was);
    let s = s?;
    Ok(vec![BenchRow {
        name: TRANSFER_NAME.into(),
        unit: "us".into(),
        higher_is_better: false,
        value: s[0],
        anchor_name: "the same through staging buffers".into(),
        anchor: s[1],
        goal: None,
    }])
}

/// The printed name of every benchmark at these options' sizes, in run order: what
/// `--filter` matches.
pub fn names(opts: &BenchOpts) -> Vec<String> {
    let mut v = vec![DISPATCH_NAME.to_string(), TRANSFER_NAME.to_string()];
    v.push(sample2d::name(opts));
    v.push(sample2d::trilinear_name(opts));
    v.push(volume::name(opts));
    v.extend(noise::names(opts));
    v.extend(mip::names(opts));
    v.push(raster::name(opts));
    v.extend(int32::names(opts));
    v
}

/// Runs every selected benchmark; `on_row` gets each row as it is measured (its error stops
/// the run).
pub fn run(
    gpu: &Gpu,
    opts: &BenchOpts,
    mut on_row: impl FnMut(&BenchRow) -> Result<()>,
) -> Result<Vec<BenchRow>> {
    let mut rows = Vec::new();
    // GPU figures are timestamp intervals (the round trip chooses per dispatch).
    gpu.set_timestamps(true);
    type BenchFn = fn(&Gpu, &BenchOpts) -> Result<Vec<BenchRow>>;
    let groups: &[BenchFn] = &[
        dispatch_round_trip,
        host_transfer,
        sample2d::benches,
        sample2d::trilinear_benches,
        volume::benches,
        noise::benches,
        mip::benches,
        raster::benches,
        int32::benches,
    ];
    for g in groups {
        for row in g(gpu, opts)? {
            on_row(&row)?;
            rows.push(row);
        }
    }
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::cpu_model;

    #[test]
    fn the_cpu_model_is_the_first_model_name_squeezed() {
        let text = "processor\t: 0\nvendor_id\t: AuthenticAMD\nmodel name\t: AMD EPYC  7B13 64-Core Processor\n\nprocessor\t: 1\nmodel name\t: other\n";
        assert_eq!(
            cpu_model(text).as_deref(),
            Some("AMD EPYC 7B13 64-Core Processor")
        );
        // An arm64 /proc/cpuinfo has no model name: the caller falls back to the architecture.
        assert_eq!(cpu_model("processor\t: 0\nBogoMIPS\t: 50.00\n"), None);
        assert_eq!(cpu_model("model name\t:   \n"), None);
    }
}
