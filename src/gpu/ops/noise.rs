//! GPU op for `shaders/noise.comp`: upload the seed's tables once, evaluate a noise kind over a
//! grid or at points, read the values back.

use super::{OpError, OpResult};
use ash::vk;

use crate::gpu::{Binding, Buffer, BufferDesc, Gpu, Image, ImageDesc, ImageDim, SubmitStats};
use crate::params::noise::{BaseNoise, NoiseParams};
use crate::reference::noise::{grid_point_f32, kind_base, NoiseTables};

/// Grid samples each invocation computes, consecutive along x (lavapipe pays a fixed cost per
/// invocation, about 8 ns; several samples amortise it). Paired against 8: one octave 1.01x ->
/// 1.26x of `simdnoise` (improved noise), 0.79x -> 0.86x (simplex); fBm and turbulence level.
pub const SAMPLES_PER_INVOCATION: u32 = 16;
/// Points each invocation of a points dispatch evaluates (16 measured 0.88x of 8: the points'
/// loads are gathers).
pub const POINTS_PER_INVOCATION: u32 = 8;
/// Workgroup width of `noise.comp` (`local_size_x`).
const LOCAL_SIZE: u32 = 64;

/// The hash tables `common/noise.glsl` reads, derived from a seed's permutation `P` (all indices
/// mod 256, as in Perlin's doubled table). They fold Perlin's 14 lookups per 3D sample into 3
/// (lavapipe gathers buffer loads lane by lane, and they dominate the cost; the large tables go
/// up as images, whose fetches it gathers as one vector).
#[derive(Clone, Debug, PartialEq)]
pub struct PackedTables {
    /// `pairs[i] = P(i) | P(i+1) << 8`.
    pub pairs: Vec<u32>,
    /// Improved noise: `[a * 256 + z] = P(P(a)+z) | P(P(a)+z+1) << 8 | P(P(a+1)+z) << 16 |
    /// P(P(a+1)+z+1) << 24`.
    pub improved: Vec<u32>,
    /// The seed's noise: `[y * 256 + z]`, byte `2 dj + dk` = `P(y + dj + P(z + dk))`.
    pub gradient: Vec<u32>,
    /// The seed's noise: `pgrads[i] = G[P(i)]` (xyz, w = 0).
    pub pgrads: Vec<[f32; 4]>,
}

impl PackedTables {
    /// Derives the tables from `t`.
    pub fn new(t: &NoiseTables) -> PackedTables {
        let p = |i: usize| t.perm[i & 255] as u32;
        let pairs = (0..256).map(|i| p(i) | p(i + 1) << 8).collect();
        let mut improved = Vec::with_capacity(65536);
        let mut gradient = Vec::with_capacity(65536);
        for a in 0..256usize {
            for z in 0..256usize {
                let (pa, pb) = (p(a) as usize, p(a + 1) as usize);
                improved
                    .push(p(pa + z) | p(pa + z + 1) << 8 | p(pb + z) << 16 | p(pb + z + 1) << 24);
                let mut g = 0;
                for dj in 0..2 {
                    for dk in 0..2 {
                        g |= p(a + dj + p(z + dk) as usize) << (8 * (2 * dj + dk));
                    }
                }
                gradient.push(g);
            }
        }
        let pgrads = (0..256)
            .map(|i| {
                let g = t.grads[p(i) as usize];
                [g[0], g[1], g[2], 0.0]
            })
            .collect();
        PackedTables {
            pairs,
            improved,
            gradient,
            pgrads,
        }
    }
}

/// A seed's hash tables, resident on the GPU.
pub struct GpuNoiseTables {
    /// The seed.
    pub seed: u32,
    pairs: Buffer,
    improved: Image,
    gradient: Image,
    pgrads: Buffer,
}

impl GpuNoiseTables {
    /// Uploads the [`PackedTables`] of `tables` (about 0.5 MiB).
    pub fn upload(gpu: &Gpu, tables: &NoiseTables) -> OpResult<GpuNoiseTables> {
        let packed = PackedTables::new(tables);
        let uniform = vk::BufferUsageFlags::UNIFORM_BUFFER;
        // A 256 x 256 table as an RGBA8 uint storage image: entry a * 256 + z is texel (z, a),
        // its bytes (little-endian) the channels. Against the unorm sampled image it replaced,
        // four alternating pairs of `texmap bench --filter noise` (Msamp/s): one octave
        // 345-463 -> 487-574, fBm 27.9-35.6 -> 33.9-38.0.
        let image = |name: &str, table: &[u32]| -> OpResult<Image> {
            let bytes: Vec<u8> = table.iter().flat_map(|w| w.to_le_bytes()).collect();
            // Created and filled in one submission.
            Ok(gpu.create_image_with_data(
                &ImageDesc {
                    name: name.to_string(),
                    dim: ImageDim::D2,
                    extent: [256, 256, 1],
                    format: vk::Format::R8G8B8A8_UINT,
                    mip_levels: 1,
                    usage: vk::ImageUsageFlags::STORAGE,
                },
                &bytes,
            )?)
        };
        Ok(GpuNoiseTables {
            seed: tables.seed,
            pairs: gpu.upload_buffer("noise pairs", uniform, &packed.pairs)?,
            improved: image("noise hash (improved)", &packed.improved)?,
            gradient: image("noise hash (gradient)", &packed.gradient)?,
            pgrads: gpu.upload_buffer("noise gradients", uniform, &packed.pgrads)?,
        })
    }

    fn bindings<'a>(&'a self, base: BaseNoise, out: &'a Buffer) -> Vec<Binding<'a>> {
        let table = match base {
            BaseNoise::Improved => 4,
            BaseNoise::Gradient | BaseNoise::Simplex => 1,
        };
        let mut b = self.table_bindings(base, 0, table);
        b.push(Binding::Buffer(2, out));
        b
    }

    /// The two tables `base` reads, bound at `hash` (the 256 x 256 hash image) and `table`
    /// (the pairs or gradients), as `common/noise.glsl`'s `NOISE_*_BINDING`s name them; none
    /// for the simplex base, which hashes without tables.
    pub fn table_bindings(&self, base: BaseNoise, hash: u32, table: u32) -> Vec<Binding<'_>> {
        match base {
            BaseNoise::Simplex => vec![],
            BaseNoise::Improved => vec![
                Binding::StorageImage(hash, &self.improved),
                Binding::Buffer(table, &self.pairs),
            ],
            BaseNoise::Gradient => vec![
                Binding::StorageImage(hash, &self.gradient),
                Binding::Buffer(table, &self.pgrads),
            ],
        }
    }
}

/// How many leading octaves of a grid `noise.comp` may evaluate with `row_noise`: those whose
/// `spi` consecutive samples along x (every invocation's, including those past the row's end)
/// span at most two lattice cells, `floor(q_last) <= floor(q_first) + 1`. The shader's
/// coordinates are `q = (origin + (i + 0.5) * step) * freq` in f32, each operation rounded and
/// monotonic, so for `step > 0` and `freq > 0` the `q` increase with `i`, and their spread is
/// below `(spi - 1) * step * freq` plus three roundings of the largest `|q|`; the bound used
/// here, `(spi - 1) * step * freq * (1 + 2^-20) + 2^-20 * max|q| < 1`, is looser still.
/// Improved noise only (the seed's gradient noise keeps the per-sample path); 0 in points mode.
pub fn fast_octaves(params: &NoiseParams, points: bool, spi: u32) -> u32 {
    let improved = matches!(kind_base(params), Ok(BaseNoise::Improved));
    let step = params.step[0] as f64;
    // A NaN step takes the per-sample path too.
    if points || !improved || step.is_nan() || step <= 0.0 {
        return 0;
    }
    let reach = params.origin[0].abs() as f64 + (params.width as f64 + spi as f64 + 1.0) * step;
    let eps = 2f64.powi(-20);
    let shared = params.shader_frequencies().into_iter().take_while(|&freq| {
        let f = freq as f64;
        let span = (spi as f64 - 1.0) * step * f * (1.0 + eps) + eps * reach * f;
        f > 0.0 && span.is_finite() && span < 1.0 && (reach * f) < 1e30
    });
    shared.count() as u32
}

/// Whether the simplex base may leave out its input checks (`SIMPLEX_SAFE`): every octave's
/// f32 coordinate `c * f` is finite, below 2^29 in magnitude (so `floor(c + skew)` converts
/// to i32 exactly) and 0 or normal (so flushing subnormal inputs changes nothing). Checked
/// on the coordinates themselves: a grid's per-axis values as the shader computes them
/// ([`grid_point_f32`]; `spi` samples past the row's end included), or the points' smallest
/// non-zero and largest magnitudes, the products taken with a factor 2 of margin.
pub fn simplex_safe(params: &NoiseParams, points: Option<&[[f32; 3]]>, spi: u32) -> bool {
    const LIMIT: f32 = (1u32 << 29) as f32;
    let axes = if params.dims == 2 { 2 } else { 3 };
    let ok = |q: f32| q.is_finite() && q.abs() < LIMIT && (q == 0.0 || q.is_normal());
    let freqs = params.shader_frequencies();
    match points {
        Some(pts) => {
            let (mut lo, mut hi) = (f32::INFINITY, 0.0f32);
            for p in pts {
                for &c in &p[..axes] {
                    if !c.is_finite() {
                        return false;
                    }
                    if c != 0.0 {
                        lo = lo.min(c.abs());
                    }
                    hi = hi.max(c.abs());
                }
            }
            // A factor of 2 each way covers the one rounding of the shader's product (and
            // scaling by 2 is exact).
            freqs
                .iter()
                .all(|&f| ok(hi * f * 2.0) && (lo == f32::INFINITY || (lo * f * 0.5).is_normal()))
        }
        None => {
            let coords = |n: u32, axis: usize| -> Vec<f32> {
                (0..n)
                    .map(|i| grid_point_f32(params, i, i, i)[axis])
                    .collect()
            };
            let mut all = coords(params.width + spi, 0);
            all.extend(coords(params.height, 1));
            if axes == 3 {
                all.extend(coords(params.depth, 2));
            }
            freqs.iter().all(|&f| all.iter().all(|&c| ok(c * f)))
        }
    }
}

/// Whether every invocation of `noise.comp` stores `spi` values from a multiple of 4 (its
/// `ALIGNED` vec4-only stores): grid rows (and each dispatch's points) a whole number of
/// invocations wide, `spi` a multiple of 4. Grid runs store whole rows from a row's start, and
/// the buffers hold whole rows.
pub fn aligned_stores(params: &NoiseParams, points: bool, spi: u32) -> bool {
    let n = if points { params.count } else { params.width };
    spi % 4 == 0 && n % spi == 0
}

/// The `#define` of the simplex base's hash seed (`NOISE_SEED`, a uint literal, which the
/// shader reinterprets as an int: every seed has one, `i32::MIN` included): a seed is a
/// specialisation of the simplex shader, as a table upload is of the other bases.
pub fn seed_define(tables: &GpuNoiseTables) -> (&'static str, String) {
    seed_define_of(tables.seed)
}

fn seed_define_of(seed: u32) -> (&'static str, String) {
    ("NOISE_SEED", format!("{seed}u"))
}

/// The simplex base's extra `#define`s (none for the other bases): its seed and, where
/// [`simplex_safe`] proves it, `SIMPLEX_SAFE`.
fn simplex_defines(
    params: &NoiseParams,
    tables: &GpuNoiseTables,
    points: Option<&[[f32; 3]]>,
    spi: u32,
) -> Vec<(&'static str, String)> {
    if kind_base(params).ok() != Some(BaseNoise::Simplex) {
        return Vec::new();
    }
    let mut defs = vec![seed_define(tables)];
    if simplex_safe(params, points, spi) {
        defs.push(("SIMPLEX_SAFE", "1".into()));
    }
    defs
}

/// The `#define`s that specialise `noise.comp` for `params` (with [`simplex_defines`] for the
/// simplex base).
pub fn defines(
    params: &NoiseParams,
    points: bool,
    spi: u32,
) -> OpResult<Vec<(&'static str, String)>> {
    let base = kind_base(params).map_err(|e| OpError::params("noise", format!("{e:#}")))?;
    let fast = fast_octaves(params, points, spi);
    let aligned = aligned_stores(params, points, spi);
    Ok(vec![
        ("KIND", params.kind.to_string()),
        ("BASE", (base as u32).to_string()),
        ("DIMS", params.dims.to_string()),
        ("POINTS", u32::from(points).to_string()),
        ("SPI", spi.to_string()),
        ("FAST_OCTAVES", fast.to_string()),
        (
            "SLOW",
            u32::from(fast < params.shader_frequencies().len() as u32).to_string(),
        ),
        ("ALIGNED", u32::from(aligned).to_string()),
        ("SLICE", u32::from(!points && params.depth == 1).to_string()),
    ])
}

/// Most samples one grid run takes (1 GiB of f32 values, as the procedural textures' 16384^2).
pub const MAX_GRID_SAMPLES: u64 = 1 << 28;

/// Bytes of a buffer of `samples` f32 values: padded to 16, as `noise.comp` stores vec4s and
/// reaches only whole ones (`values4.length()`).
pub fn padded_bytes(samples: u64) -> u64 {
    (samples * 4).next_multiple_of(16)
}

/// Checks that `samples` f32 values fit one storage-buffer binding of this device.
fn check_output_size(gpu: &Gpu, samples: u64, what: &str) -> OpResult<u64> {
    let bytes = padded_bytes(samples);
    let limit = gpu.info().max_storage_buffer_range as u64;
    ensure_op!(
        "noise",
        bytes <= limit,
        "{what}: {samples} samples need {} MiB, more than one storage buffer of this device \
         holds ({} MiB); ask for fewer samples",
        bytes >> 20,
        limit >> 20
    );
    Ok(bytes)
}

/// Sums the stats of several dispatches of one run.
pub fn add_stats(a: SubmitStats, b: SubmitStats) -> SubmitStats {
    SubmitStats {
        gpu_ns: a.gpu_ns.zip(b.gpu_ns).map(|(x, y)| x + y),
        wall: a.wall + b.wall,
    }
}

/// Adds one dispatch's `stats` to the `total` of the run's dispatches so far.
pub(super) fn accumulate(total: &mut Option<SubmitStats>, stats: SubmitStats) {
    *total = Some(match *total {
        None => stats,
        Some(t) => add_stats(t, stats),
    });
}

/// A points run made of several dispatches (each chunk's inputs and outputs within one
/// binding): the values read back so far and the dispatches' summed stats.
pub(super) struct PointRun {
    values: Vec<f32>,
    total: Option<SubmitStats>,
}

impl PointRun {
    /// A run over `points` points.
    pub(super) fn new(points: usize) -> Self {
        PointRun {
            values: Vec::with_capacity(points),
            total: None,
        }
    }

    /// One chunk's buffers, named after `what`: its points as vec4s (w = 0), and `out_bytes`
    /// for its values.
    pub(super) fn buffers(
        gpu: &Gpu,
        what: &str,
        chunk: &[[f32; 3]],
        out_bytes: u64,
    ) -> OpResult<(Buffer, Buffer)> {
        let coords: Vec<[f32; 4]> = chunk.iter().map(|c| [c[0], c[1], c[2], 0.0]).collect();
        let input = gpu.upload_buffer(
            &format!("{what} points"),
            vk::BufferUsageFlags::STORAGE_BUFFER,
            &coords,
        )?;
        let out = gpu.create_buffer(&BufferDesc::storage(
            format!("{what} point values"),
            out_bytes,
        ))?;
        Ok((input, out))
    }

    /// A dispatch's first `n` values, read from `out`, and its `stats`.
    pub(super) fn add(
        &mut self,
        gpu: &Gpu,
        out: &Buffer,
        n: usize,
        stats: SubmitStats,
    ) -> OpResult<()> {
        let mut v: Vec<f32> = gpu.read_buffer(out)?;
        v.truncate(n);
        self.values.extend(v);
        accumulate(&mut self.total, stats);
        Ok(())
    }

    /// The values and the summed stats (op `op`: a run without dispatches is an error).
    pub(super) fn finish(self, op: &'static str) -> OpResult<(Vec<f32>, SubmitStats)> {
        Ok((
            self.values,
            self.total
                .ok_or_else(|| OpError::invalid(op, "no points"))?,
        ))
    }
}

/// Workgroup counts covering `invocations` in a 1D dispatch folded into x and y (each at most
/// the device's limit); the shader linearises `gid.y * groups_x * 64 + gid.x`.
pub fn linear_groups(gpu: &Gpu, invocations: u64) -> OpResult<[u32; 3]> {
    let max = gpu.info().max_compute_work_group_count;
    let groups = invocations.div_ceil(LOCAL_SIZE as u64).max(1);
    let gx = groups.min(max[0] as u64);
    let gy = groups.div_ceil(gx);
    ensure_op!(
        "noise",
        gy <= max[1] as u64,
        "{invocations} invocations exceed the device's workgroup counts"
    );
    Ok([gx as u32, gy as u32, 1])
}

/// Points one points dispatch takes: its vec4 inputs (16 bytes each) within one binding, and
/// its invocations within the workgroup counts.
pub fn points_per_dispatch(gpu: &Gpu, spi: u32) -> usize {
    let info = gpu.info();
    let by_binding = info.max_storage_buffer_range as u64 / 16;
    let max = info.max_compute_work_group_count;
    let by_groups = max[0] as u64 * max[1] as u64 * LOCAL_SIZE as u64 * spi as u64;
    by_binding.min(by_groups).min(u32::MAX as u64 / 2).max(1) as usize
}

/// Workgroups across one grid row of `width` samples, `spi` per invocation.
fn groups_x(gpu: &Gpu, width: u32, spi: u32) -> OpResult<u32> {
    let max = gpu.info().max_compute_work_group_count;
    let gx = width.div_ceil(spi).div_ceil(LOCAL_SIZE);
    ensure_op!(
        "noise",
        gx >= 1 && gx <= max[0],
        "a grid row of {width} samples needs {gx} workgroups across, the device allows {}",
        max[0]
    );
    Ok(gx)
}

/// One dispatch of a grid run: rows `[first, first + rows)` of all the grid's rows (slices one
/// after another), stored into `buffer` from row `store_base` on.
#[derive(Clone, Copy, Debug)]
struct GridRun {
    first: u32,
    rows: u32,
    buffer: usize,
    store_base: u32,
}

/// Where a grid's f32 values go on the GPU: buffers, and the row runs dispatched into them, so
/// that no binding exceeds `maxStorageBufferRange` and no dispatch the workgroup counts.
pub struct GridOut {
    buffers: Vec<Buffer>,
    /// The values each buffer holds (without its padding).
    lens: Vec<u64>,
    runs: Vec<GridRun>,
    width: u32,
    samples: u64,
}

impl GridOut {
    fn check_grid(size: [u32; 3], what: &str) -> OpResult<u64> {
        ensure_op!(
            "noise",
            size.iter().all(|&s| s >= 1),
            "{what}: grid {}x{}x{} has a zero side",
            size[0],
            size[1],
            size[2]
        );
        let samples = size.iter().map(|&s| s as u64).product::<u64>();
        ensure_op!(
            "noise",
            samples <= MAX_GRID_SAMPLES,
            "{what}: grid {}x{}x{} has {samples} samples ({} MiB of f32), more than one run \
             takes ({} MiB); ask for fewer samples",
            size[0],
            size[1],
            size[2],
            (samples * 4) >> 20,
            (MAX_GRID_SAMPLES * 4) >> 20
        );
        Ok(samples)
    }

    /// A `size` grid split into row runs, each in its own buffer within one binding.
    pub fn chunked(gpu: &Gpu, size: [u32; 3], name: &str) -> OpResult<GridOut> {
        let samples = Self::check_grid(size, name)?;
        let info = gpu.info();
        // 16 bytes less than the range: room for the padding.
        let runs = super::chunks::row_runs(
            size[1] as u64 * size[2] as u64,
            size[0] as u64 * 4,
            (info.max_storage_buffer_range as u64).saturating_sub(16),
            info.max_compute_work_group_count[1],
        )?;
        let mut buffers = Vec::with_capacity(runs.len());
        let mut lens = Vec::with_capacity(runs.len());
        let mut out = Vec::with_capacity(runs.len());
        for (i, r) in runs.iter().enumerate() {
            let values = r.rows as u64 * size[0] as u64;
            buffers.push(gpu.create_buffer(&BufferDesc::storage(name, padded_bytes(values)))?);
            lens.push(values);
            out.push(GridRun {
                first: r.first,
                rows: r.rows,
                buffer: i,
                store_base: r.first,
            });
        }
        Ok(GridOut {
            buffers,
            lens,
            runs: out,
            width: size[0],
            samples,
        })
    }

    /// A `size` grid in one buffer (it must fit one binding: a baked volume is read whole),
    /// dispatched in row runs within the workgroup counts.
    pub fn whole(gpu: &Gpu, size: [u32; 3], name: &str) -> OpResult<GridOut> {
        let samples = Self::check_grid(size, name)?;
        let bytes = check_output_size(gpu, samples, name)?;
        let runs = super::chunks::row_runs(
            size[1] as u64 * size[2] as u64,
            size[0] as u64 * 4,
            u64::MAX,
            gpu.info().max_compute_work_group_count[1],
        )?;
        Ok(GridOut {
            buffers: vec![gpu.create_buffer(&BufferDesc::storage(name, bytes))?],
            lens: vec![samples],
            runs: runs
                .iter()
                .map(|r| GridRun {
                    first: r.first,
                    rows: r.rows,
                    buffer: 0,
                    store_base: 0,
                })
                .collect(),
            width: size[0],
            samples,
        })
    }

    /// The one buffer of a [`GridOut::whole`] grid.
    pub fn single(&self) -> Option<&Buffer> {
        match self.buffers.as_slice() {
            [b] => Some(b),
            _ => None,
        }
    }

    /// Samples in the grid.
    pub fn samples(&self) -> u64 {
        self.samples
    }

    /// Every value, x fastest, then y, then z.
    pub fn read(&self, gpu: &Gpu) -> OpResult<Vec<f32>> {
        let mut out = Vec::with_capacity(self.samples as usize);
        for (b, &len) in self.buffers.iter().zip(&self.lens) {
            let mut v = gpu.read_buffer::<f32>(b)?;
            v.truncate(len as usize);
            out.extend(v);
        }
        out.truncate(self.samples as usize);
        Ok(out)
    }

    /// Whether every run stores from the start of its own buffer.
    pub(super) fn runs_own_buffers(&self) -> bool {
        self.runs.iter().all(|r| r.store_base == r.first)
    }

    /// Dispatches `kernel` once per run with `bindings(buffer)` and `push(first, store_base)`.
    pub(super) fn dispatch<'a, P: bytemuck::Pod>(
        &'a self,
        gpu: &Gpu,
        kernel: &crate::gpu::Kernel,
        spi: u32,
        bindings: impl Fn(&'a Buffer) -> Vec<Binding<'a>>,
        push: impl Fn(u32, u32) -> P,
        what: &str,
    ) -> OpResult<SubmitStats> {
        let gx = groups_x(gpu, self.width, spi)?;
        let mut total: Option<SubmitStats> = None;
        for r in &self.runs {
            let p = push(r.first, r.store_base);
            let s = gpu.dispatch(
                kernel,
                &bindings(&self.buffers[r.buffer]),
                bytemuck::bytes_of(&p),
                [gx, r.rows, 1],
            )?;
            accumulate(&mut total, s);
        }
        total.ok_or_else(|| OpError::invalid("noise", format!("{what}: an empty grid")))
    }
}

/// Evaluates `params` (grid mode) into `out` on the GPU, without reading back; stats summed
/// over the dispatches.
pub fn noise_grid_into(
    gpu: &Gpu,
    tables: &GpuNoiseTables,
    params: &NoiseParams,
    out: &GridOut,
    spi: u32,
) -> OpResult<SubmitStats> {
    params
        .validate()
        .map_err(|e| OpError::params("noise", format!("{e:#}")))?;
    ensure_op!(
        "noise",
        params.count == 0,
        "noise grid: params are in points mode"
    );
    ensure_op!(
        "noise",
        out.samples == params.sample_count() && out.width == params.width,
        "noise grid: output laid out for another grid"
    );
    if params.depth > 1 {
        let max3d = gpu.info().max_image_dimension_3d;
        let sides = [params.width, params.height, params.depth];
        ensure_op!(
            "noise",
            sides.iter().all(|&s| s <= max3d),
            "noise volume {}x{}x{}: a side exceeds the device's maxImageDimension3D of {max3d}",
            sides[0],
            sides[1],
            sides[2]
        );
    }
    let base = kind_base(params).map_err(|e| OpError::params("noise", format!("{e:#}")))?;
    let mut defs = defines(params, false, spi)?;
    defs.extend(simplex_defines(params, tables, None, spi));
    let kernel = gpu.kernel("noise", &defs)?;
    out.dispatch(
        gpu,
        &kernel,
        spi,
        |b| tables.bindings(base, b),
        |first, store_base| NoiseParams {
            row_base: first,
            store_base,
            ..*params
        },
        "noise",
    )
}

/// GPU buffers for the grid of `params`, split into runs that fit one binding each.
pub fn grid_buffer(gpu: &Gpu, params: &NoiseParams, name: &str) -> OpResult<GridOut> {
    params
        .validate()
        .map_err(|e| OpError::params("noise", format!("{e:#}")))?;
    GridOut::chunked(gpu, [params.width, params.height, params.depth], name)
}

/// Evaluates `params` over its grid on the GPU: values x fastest, then y, then z.
pub fn noise_grid(
    gpu: &Gpu,
    tables: &GpuNoiseTables,
    params: &NoiseParams,
) -> OpResult<(Vec<f32>, SubmitStats)> {
    let out = grid_buffer(gpu, params, "noise values")?;
    let stats = noise_grid_into(gpu, tables, params, &out, SAMPLES_PER_INVOCATION)?;
    Ok((out.read(gpu)?, stats))
}

/// Evaluates `params`' kind at `points` (noise coordinates, already scaled; z = 0 in 2D), in
/// dispatches whose inputs and outputs each fit one binding. `params.count` is set per
/// dispatch from its points.
pub fn noise_points(
    gpu: &Gpu,
    tables: &GpuNoiseTables,
    params: &NoiseParams,
    points: &[[f32; 3]],
) -> OpResult<(Vec<f32>, SubmitStats)> {
    ensure_op!("noise", !points.is_empty(), "noise points: no points given");
    let spi = POINTS_PER_INVOCATION;
    let mut run = PointRun::new(points.len());
    for chunk in points.chunks(points_per_dispatch(gpu, spi)) {
        let mut p = *params;
        p.count = chunk.len() as u32;
        p.validate()
            .map_err(|e| OpError::params("noise", format!("{e:#}")))?;
        let (input, out) =
            PointRun::buffers(gpu, "noise", chunk, padded_bytes(chunk.len() as u64))?;
        let mut defs = defines(&p, true, spi)?;
        defs.extend(simplex_defines(&p, tables, Some(chunk), spi));
        let kernel = gpu.kernel("noise", &defs)?;
        let mut bindings = tables.bindings(
            kind_base(&p).map_err(|e| OpError::params("noise", format!("{e:#}")))?,
            &out,
        );
        bindings.push(Binding::Buffer(3, &input));
        let groups = linear_groups(gpu, (chunk.len() as u64).div_ceil(spi as u64))?;
        let stats = gpu.dispatch(&kernel, &bindings, bytemuck::bytes_of(&p), groups)?;
        run.add(gpu, &out, chunk.len(), stats)?;
    }
    run.finish("noise")
}

/// The variants of `noise.comp` the ops can request, each made by [`defines`] (and the simplex
/// base's seed and `SIMPLEX_SAFE`, as [`simplex_defines`] adds them): every kind on every base
/// it can take as a volume, and fBm on every base in 2D and 3D, as a slice and as points, with
/// one octave and with more than the fast path unrolls (`SLOW`).
pub(super) fn variants() -> Vec<(&'static str, Vec<(String, String)>)> {
    use crate::params::noise::NoiseKind;
    let mut out = Vec::new();
    let own = |v: Vec<(&'static str, String)>| -> Vec<(String, String)> {
        v.into_iter().map(|(k, v)| (k.to_string(), v)).collect()
    };
    for kind in NoiseKind::ALL {
        let bases = kind.bases();
        for &base in bases {
            // (dims, points, depth, octaves): a volume for every kind and base; the other
            // shapes (whose defines do not depend on the kind) with fBm on every base.
            let shapes: &[(u32, bool, u32, u32)] = if kind == NoiseKind::Fbm {
                &[
                    (3, false, 4, 1),
                    (3, false, 1, 1),
                    (2, false, 1, 1),
                    (3, true, 1, 1),
                    (2, true, 1, 1),
                    (3, false, 4, 12),
                    (3, true, 1, 12),
                ]
            } else {
                &[(3, false, 4, 1)]
            };
            for &(dims, points, depth, octaves) in shapes {
                {
                    let params = NoiseParams {
                        kind: kind as u32,
                        base: base as u32,
                        dims,
                        octaves,
                        width: 64,
                        height: 64,
                        depth,
                        count: u32::from(points),
                        ..NoiseParams::default()
                    };
                    let spi = if points {
                        POINTS_PER_INVOCATION
                    } else {
                        SAMPLES_PER_INVOCATION
                    };
                    let Ok(defs) = defines(&params, points, spi) else {
                        continue;
                    };
                    if base == BaseNoise::Simplex {
                        let mut d = defs.clone();
                        d.push(seed_define_of(0));
                        out.push(("noise", own(d.clone())));
                        d.push(("SIMPLEX_SAFE", "1".into()));
                        out.push(("noise", own(d)));
                    } else {
                        out.push(("noise", own(defs)));
                    }
                }
            }
        }
    }
    out.sort();
    out.dedup();
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The simplex checks are left out only where they are no-ops.
    #[test]
    fn simplex_safe_only_where_the_checks_are_no_ops() {
        let grid = NoiseParams {
            kind: crate::params::noise::NoiseKind::Fbm as u32,
            base: BaseNoise::Simplex as u32,
            octaves: 8,
            width: 64,
            height: 32,
            origin: [-3.3, -2.1, 0.7, 0.0],
            step: [0.1, 0.1, 0.0, 0.0],
            ..NoiseParams::default()
        };
        assert!(simplex_safe(&grid, None, 8));
        // A column at x = 0 exactly is fine; one at a subnormal x is not.
        let zero = NoiseParams {
            origin: [-0.05, -2.1, 0.7, 0.0],
            ..grid
        };
        assert_eq!(grid_point_f32(&zero, 0, 0, 0)[0], 0.0);
        assert!(simplex_safe(&zero, None, 8));
        let tiny = NoiseParams {
            origin: [1.0e-39, -2.1, 0.7, 0.0],
            step: [1.0e-45, 0.1, 0.0, 0.0],
            ..grid
        };
        assert!(!simplex_safe(&tiny, None, 8));
        // Past 2^29 within 8 octaves.
        let far = NoiseParams {
            origin: [5.0e6, -2.1, 0.7, 0.0],
            ..grid
        };
        assert!(!simplex_safe(&far, None, 8));
        let one = NoiseParams { octaves: 1, ..far };
        assert!(simplex_safe(&one, None, 8));
        let pts = [[0.5, -1.0, 2.0], [0.0, 0.25, -3.0]];
        assert!(simplex_safe(&grid, Some(&pts), 8));
        assert!(!simplex_safe(&grid, Some(&[[f32::NAN, 0.0, 0.0]]), 8));
        assert!(!simplex_safe(&grid, Some(&[[1.0e-39, 0.0, 0.0]]), 8));
        // A 2D noise does not read z.
        let flat = NoiseParams { dims: 2, ..grid };
        assert!(simplex_safe(&flat, Some(&[[0.5, 0.5, f32::NAN]]), 8));
    }

    /// The packed tables give the very hashes of Perlin's 14 lookups (and of the seed's
    /// gradient chain), for every lattice cell the shader can meet.
    #[test]
    fn packed_tables_reproduce_the_reference_hashing() {
        for seed in [0, 5] {
            let t = NoiseTables::new(seed);
            let k = PackedTables::new(&t);
            let p = |i: usize| t.perm[i] as u32;
            for x in 0..256usize {
                for (y, z) in [
                    (0usize, 0usize),
                    (x, 255 - x),
                    ((x * 7) % 256, (x * 13) % 256),
                ] {
                    let px = k.pairs[x];
                    let (a, b) = ((px & 255) as usize + y, (px >> 8) as usize + y);
                    let (ha, hb) = (
                        k.improved[(a & 255) * 256 + z],
                        k.improved[(b & 255) * 256 + z],
                    );
                    let lo = [ha & 255, hb & 255, (ha >> 16) & 255, (hb >> 16) & 255];
                    let hi = [(ha >> 8) & 255, (hb >> 8) & 255, ha >> 24, hb >> 24];
                    let ra = p(x) as usize + y;
                    let rb = p(x + 1) as usize + y;
                    let (aa, ab) = (p(ra) as usize + z, p(ra + 1) as usize + z);
                    let (ba, bb) = (p(rb) as usize + z, p(rb + 1) as usize + z);
                    assert_eq!(
                        lo,
                        [p(aa), p(ba), p(ab), p(bb)],
                        "seed {seed} cell {x},{y},{z}"
                    );
                    assert_eq!(hi, [p(aa + 1), p(ba + 1), p(ab + 1), p(bb + 1)]);
                    let hy = k.gradient[y * 256 + z];
                    for di in 0..2 {
                        for dj in 0..2 {
                            for dk in 0..2 {
                                let byte = (hy >> (8 * (2 * dj + dk))) & 255;
                                let g = k.pgrads[(x + di + byte as usize) & 255];
                                let h = p(x + di + p(y + dj + p(z + dk) as usize) as usize);
                                let want = t.grads[h as usize];
                                assert_eq!([g[0], g[1], g[2]], want);
                            }
                        }
                    }
                }
            }
        }
    }
}
