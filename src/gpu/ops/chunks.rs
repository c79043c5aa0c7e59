//! Sampling runs split into dispatches that each fit one storage-buffer binding ("chunks"),
//! shared by the 2D and the volume op: dispatch them all, read the results back in order.

use std::sync::Arc;

use super::{OpError, OpResult};
use crate::gpu::{Binding, Buffer, Gpu, Kernel};

/// What the sampling shaders store per sample.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Output {
    /// Linear RGBA f32 (exact; every comparison uses it).
    F32,
    /// Packed RGBA8 unorm (`packUnorm4x8`, round to nearest): a quarter of the store traffic,
    /// for 8-bit views and the benchmark.
    Unorm8,
}

impl Output {
    /// Bytes per stored result.
    pub fn bytes(self) -> u64 {
        match self {
            Output::F32 => 16,
            Output::Unorm8 => 4,
        }
    }
}

/// Results one dispatch may hold: what one storage-buffer binding holds
/// (`maxStorageBufferRange`), at most 4 Mi (bounded buffers, and every index fits a u32).
pub(super) fn results_per_dispatch(gpu: &Gpu, output: Output) -> usize {
    ((gpu.info().max_storage_buffer_range as u64 / output.bytes()) as usize).clamp(64, 1 << 22)
}

/// One dispatch: its push constants (the bytes of its image type's params struct), points
/// (none on a grid) and results.
pub(super) struct Chunk {
    pub params: Vec<u8>,
    pub points: Option<Buffer>,
    pub results: Buffer,
    pub groups: [u32; 3],
    /// Results of this dispatch.
    pub count: usize,
    /// `(width, pitch)` where results lie in rows of `width` every `pitch` entries (grid tiles
    /// pad rows to whole tiles).
    pub rows: Option<(usize, usize)>,
}

/// The dispatches of one run, each with the same kernel.
pub(super) struct Chunks {
    pub kernel: Arc<Kernel>,
    pub list: Vec<Chunk>,
    /// Bound as the points of grid dispatches (the binding must exist).
    pub dummy_points: Option<Buffer>,
    pub output: Output,
}

impl Chunks {
    /// Dispatches every chunk once with `bindings(points, results)`; returns the summed GPU
    /// time in nanoseconds (wall time where the device has no timestamps).
    pub fn run<'a>(
        &'a self,
        gpu: &Gpu,
        bindings: impl Fn(&'a Buffer, &'a Buffer) -> Vec<Binding<'a>>,
    ) -> OpResult<f64> {
        let mut ns = 0.0;
        for c in &self.list {
            let points = c
                .points
                .as_ref()
                .or(self.dummy_points.as_ref())
                .ok_or_else(|| OpError::invalid("sampling", "a points dispatch without points"))?;
            // GpuError names the shader already.
            let stats = gpu.dispatch(
                &self.kernel,
                &bindings(points, &c.results),
                &c.params,
                c.groups,
            )?;
            ns += stats.gpu_ns.unwrap_or(stats.wall.as_secs_f64() * 1e9);
        }
        Ok(ns)
    }

    /// Every result, in sample order (unorm8 results as `t / 255`).
    pub fn read(&self, gpu: &Gpu) -> OpResult<Vec<[f32; 4]>> {
        let mut out = Vec::with_capacity(self.list.iter().map(|c| c.count).sum());
        for c in &self.list {
            read_chunk(gpu, c, self.output, &mut out)?;
        }
        Ok(out)
    }
}

impl Chunks {
    /// Every result as stored by an [`Output::Unorm8`] run, in sample order: 4 bytes a
    /// sample instead of the 16 of [`Chunks::read`] (large 8-bit views).
    pub fn read_unorm8(self, gpu: &Gpu) -> OpResult<Vec<[u8; 4]>> {
        if self.output != Output::Unorm8 {
            return Err(OpError::invalid(
                "sampling",
                "results are not stored as unorm8",
            ));
        }
        let mut out = Vec::with_capacity(self.list.iter().map(|c| c.count).sum());
        // Each dispatch's results are freed once read (the run is consumed), so the host and
        // device copies of the whole output never coexist.
        for c in self.list {
            let r: Vec<[u8; 4]> = gpu.read_buffer(&c.results)?;
            match c.rows {
                Some((w, pitch)) if pitch > w && w > 0 => {
                    for row in r.chunks(pitch).take(c.count / w) {
                        out.extend_from_slice(&row[..w]);
                    }
                }
                _ => out.extend_from_slice(&r[..c.count]),
            }
        }
        Ok(out)
    }
}

/// Appends the results of one dispatch to `out`, without the rows' padding.
fn read_chunk(gpu: &Gpu, c: &Chunk, output: Output, out: &mut Vec<[f32; 4]>) -> OpResult<()> {
    let (n, rows) = (c.count, c.rows);
    fn take<T: Copy>(r: &[T], n: usize, rows: Option<(usize, usize)>, mut put: impl FnMut(T)) {
        match rows {
            Some((w, pitch)) if pitch > w && w > 0 => {
                for row in r.chunks(pitch).take(n / w) {
                    row[..w].iter().for_each(|&t| put(t));
                }
            }
            _ => r[..n].iter().for_each(|&t| put(t)),
        }
    }
    match output {
        Output::F32 => {
            let r: Vec<[f32; 4]> = gpu.read_buffer(&c.results)?;
            take(&r, n, rows, |t| out.push(t));
        }
        Output::Unorm8 => {
            let r: Vec<[u8; 4]> = gpu.read_buffer(&c.results)?;
            take(&r, n, rows, |t| out.push(t.map(|b| b as f32 / 255.0)));
        }
    }
    Ok(())
}

/// A run of consecutive rows of a grid that one dispatch covers: `first` and `rows`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RowRun {
    /// The run's first row (of all the grid's rows, slices one after another).
    pub first: u32,
    /// Rows in the run.
    pub rows: u32,
}

/// Splits `rows` rows of `row_bytes` each into runs whose results fit one storage-buffer
/// binding of `max_bytes` and whose rows fit the workgroup-count limit `max_groups_y` (one
/// workgroup row per grid row). Refuses a single row larger than a binding.
pub fn row_runs(
    rows: u64,
    row_bytes: u64,
    max_bytes: u64,
    max_groups_y: u32,
) -> OpResult<Vec<RowRun>> {
    if row_bytes > max_bytes {
        return Err(OpError::too_large(
            "row runs",
            format!(
                "one row of {row_bytes} bytes exceeds the device's storage-buffer range of \
                 {max_bytes} bytes"
            ),
        ));
    }
    if rows > u32::MAX as u64 {
        return Err(OpError::too_large(
            "row runs",
            format!("{rows} rows are more than a run takes"),
        ));
    }
    let per = (max_bytes / row_bytes.max(1))
        .min(max_groups_y.max(1) as u64)
        .max(1);
    let mut out = Vec::new();
    let mut first = 0u64;
    while first < rows {
        let n = per.min(rows - first);
        out.push(RowRun {
            first: first as u32,
            rows: n as u32,
        });
        first += n;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn row_runs_fit_the_binding_and_the_dispatch() {
        let runs = row_runs(10, 4, 12, 65535).unwrap();
        assert_eq!(
            runs.iter().map(|r| r.rows).collect::<Vec<_>>(),
            [3, 3, 3, 1]
        );
        assert_eq!(runs[3].first, 9);
        let runs = row_runs(100_000, 4, 1 << 27, 65535).unwrap();
        assert_eq!(runs.len(), 2, "the workgroup-count limit splits too");
        assert!(row_runs(1, 16, 8, 1).is_err());
    }
}
