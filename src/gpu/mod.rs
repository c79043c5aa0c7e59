//! The thin Vulkan host: it uploads, dispatches, reads back. It knows nothing of features.
//!
//! One file per Vulkan concept: [`instance`](self) (loader, layers, messenger), `device`
//! (selection, features, limits), `memory` (buffers, images, samplers by intent), `command`
//! (one-shot submission, fence timeout, timestamps), `pipeline` (compute pipelines from
//! reflection, binding checks), [`graphics`] (render pass, attachments, graphics pipelines),
//! `debug` (validation messages collected), `conv` (Vulkan structures).
//!
//! ```no_run
//! # fn main() -> anyhow::Result<()> {
//! use texmap::gpu::{Binding, BufferDesc, Gpu, GpuOptions};
//! use texmap::params::procedural::ProceduralParams;
//! let gpu = Gpu::new(&GpuOptions::from_env())?;
//! let kernel = gpu.kernel("procedural", &[])?;
//! let params = ProceduralParams::checkerboard(64, 64, 8);
//! let out = gpu.create_buffer(&BufferDesc::storage("out", 4 * 64 * 64))?;
//! let stats = gpu.dispatch_threads(
//!     &kernel,
//!     &[Binding::Buffer(0, &out)],
//!     bytemuck::bytes_of(&params),
//!     [64, 64, 1],
//! )?;
//! let texels: Vec<u32> = gpu.read_buffer(&out)?;
//! println!("{} texels in {:?} ns", texels.len(), stats.gpu_ns);
//! # Ok(()) }
//! ```

pub mod blit;
mod command;
pub mod conv;
mod debug;
mod device;
pub mod graphics;
mod instance;
mod memory;
pub mod ops;
mod pipeline;

use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use ash::vk;
use bytemuck::Pod;

pub use command::SubmitStats;
pub use debug::DebugSink;
pub use device::{
    slug, DeviceEntry, DeviceInfo, FeatureState, FloatControls, Int64Variant, INT64_FEATURES,
    LOCAL_SIDE_2D, REQUIRED_FEATURES,
};
pub use memory::{Buffer, BufferDesc, Image, ImageDesc, ImageDim, MemoryIntent, Sampler};
pub use pipeline::{Binding, Kernel};

use crate::shader::{ShaderError, ShaderSet};
use device::DeviceShared;

/// Host-side failures. Each names what failed and, where a user can act, how.
#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    /// The Vulkan loader library could not be opened.
    #[error(
        "no Vulkan loader ({0}); install one with `tools/setup.sh` \
         (Debian: libvulkan1 and mesa-vulkan-drivers for lavapipe)"
    )]
    NoLoader(String),
    /// No usable device; the text lists every device passed over and why.
    #[error(
        "no usable Vulkan device: {0}; install lavapipe with `tools/setup.sh` \
         (Debian: mesa-vulkan-drivers), or pick another with --device"
    )]
    NoDevice(String),
    /// `--device` names one device, and texmap cannot use it; the text names it and why.
    #[error("{0}; `texmap info` lists every device and why one is unusable (docs/drivers.md)")]
    Unusable(String),
    /// `--device` (`GpuOptions::device`) names no device, or several; the text lists them.
    #[error("{0}")]
    DeviceChoice(String),
    /// A Vulkan call returned an error.
    #[error("{call} failed: {result}")]
    Vk {
        /// The Vulkan function.
        call: &'static str,
        /// Its result code.
        result: vk::Result,
    },
    /// GPU memory could not be allocated.
    #[error("GPU memory for {name}: {message}")]
    Alloc {
        /// The resource's debug name.
        name: String,
        /// The allocator's message.
        message: String,
    },
    /// An allocation the budget refuses: the live device total would pass it.
    #[error(transparent)]
    OverBudget(Box<crate::budget::OverBudget>),
    /// A submission did not finish in time.
    #[error("the GPU did not finish {what} within {timeout:?} (a hung or runaway dispatch)")]
    Timeout {
        /// What was submitted.
        what: String,
        /// The timeout.
        timeout: Duration,
    },
    /// Host bindings disagree with the shader's reflection.
    #[error("shader {shader}: {message}")]
    Binding {
        /// Shader name.
        shader: String,
        /// What disagrees (set, binding, types, sizes).
        message: String,
    },
    /// The shader did not compile or reflect.
    #[error(transparent)]
    Shader(#[from] ShaderError),
    /// A request the host refuses (sizes, limits).
    #[error("{0}")]
    Invalid(String),
    /// The device is lost: a submission timed out or Vulkan reported `VK_ERROR_DEVICE_LOST`.
    /// Nothing more is submitted, and GPU objects dropped from then on are leaked, not
    /// destroyed, because the GPU may still be using them.
    #[error(
        "the GPU is lost ({cause}); it takes no more work, and texmap leaks its objects rather \
         than free memory the GPU may still use"
    )]
    Lost {
        /// What lost it.
        cause: LostCause,
    },
    /// A shader uses a SPIR-V capability the device does not enable.
    #[error(
        "shader {shader}: SPIR-V capability {capability} needs {needs}, which {device} {reason}"
    )]
    Capability {
        /// Shader name.
        shader: String,
        /// The capability (`Float64`).
        capability: String,
        /// What it needs (`the feature shaderFloat64`).
        needs: String,
        /// The device's name.
        device: String,
        /// Why it is not there (`does not support`, `has but it was disabled ...`).
        reason: String,
    },
    /// A shader's interface exceeds a device limit (shared memory, workgroup size, push
    /// constants).
    #[error("shader {shader}: {what} is {value}, over the device's {limit_name} of {limit}")]
    Limit {
        /// Shader name.
        shader: String,
        /// What was measured (`shared memory in bytes`).
        what: String,
        /// The shader's value.
        value: String,
        /// The Vulkan limit's name (`maxComputeSharedMemorySize`).
        limit_name: &'static str,
        /// The device's value.
        limit: String,
    },
}

/// What lost the device (see [`GpuError::Lost`]).
#[derive(Debug, Clone, thiserror::Error)]
pub enum LostCause {
    /// A submission did not finish within the fence timeout; it may still be running.
    #[error("{what} did not finish within {timeout:?}")]
    Timeout {
        /// What was submitted.
        what: String,
        /// The timeout.
        timeout: Duration,
    },
    /// A Vulkan call returned `VK_ERROR_DEVICE_LOST`.
    #[error("{call} returned VK_ERROR_DEVICE_LOST during {what}")]
    DeviceLost {
        /// What was submitted (or being done).
        what: String,
        /// The Vulkan function.
        call: &'static str,
    },
}

/// `.vk("vkCall")` turns an `ash` result into a [`GpuError::Vk`] naming the call.
pub(crate) trait VkResultExt<T> {
    fn vk(self, call: &'static str) -> Result<T, GpuError>;
}

impl<T> VkResultExt<T> for Result<T, vk::Result> {
    fn vk(self, call: &'static str) -> Result<T, GpuError> {
        self.map_err(|result| GpuError::Vk { call, result })
    }
}

/// How to open the GPU.
#[derive(Debug, Clone)]
pub struct GpuOptions {
    /// Enable the Khronos validation layer (when installed) and collect its messages.
    pub validation: bool,
    /// Pick the device whose name or driver name contains this (case-insensitive; an exact
    /// name wins among several), or `#N`, device N in enumeration order. None, or several,
    /// is [`GpuError::DeviceChoice`].
    pub device: Option<String>,
    /// Load shaders from this directory instead of the embedded copies.
    pub shader_dir: Option<PathBuf>,
    /// How long a submission may take before it is an error (and the device is lost).
    pub timeout: Duration,
    /// Optional device features not to enable, by Vulkan name (`shaderFloat64`), to try how
    /// texmap behaves on a device without them; `TEXMAP_DISABLE_FEATURES=a,b` adds to the list
    /// wherever a `Gpu` is opened. Required features cannot be disabled.
    pub disable_features: Vec<String>,
    /// Write timestamps around every dispatch, so [`SubmitStats::gpu_ns`] is set (off by
    /// default: on lavapipe each timestamp costs more than an empty dispatch, and host wall time
    /// is as good on a CPU device). [`Gpu::set_timestamps`] changes it later;
    /// [`Gpu::dispatch_timed`] chooses per dispatch. `TEXMAP_TIMESTAMPS=1` turns it on.
    pub timestamps: bool,
    /// How long a wait polls its fence (yielding the core between polls) before it blocks:
    /// a blocked thread's wake-up costs tens of microseconds on a shared machine, more than a
    /// small dispatch (lavapipe, 2 shared cores: an empty dispatch's round trip 92-97 us
    /// blocking, 59-64 us polling). Zero blocks at once; `TEXMAP_FENCE_POLL_US` sets it.
    pub fence_poll: Duration,
}

impl Default for GpuOptions {
    fn default() -> Self {
        Self {
            validation: false,
            device: None,
            shader_dir: None,
            timeout: Duration::from_secs(120),
            disable_features: Vec::new(),
            timestamps: false,
            fence_poll: Duration::from_micros(100),
        }
    }
}

/// A boolean environment value in the documented words (any case, surrounding blanks
/// ignored): `1`, `true`, `yes`, `on` are true; `0`, `false`, `no`, `off` and empty (unset) are
/// false; anything else is `None` (the command line refuses it, exit 2).
pub fn parse_flag(v: &str) -> Option<bool> {
    match v.trim().to_ascii_lowercase().as_str() {
        "1" | "true" | "yes" | "on" => Some(true),
        "" | "0" | "false" | "no" | "off" => Some(false),
        _ => None,
    }
}

/// The words [`parse_flag`] takes, for messages.
pub const FLAG_WORDS: &str = "1, true, yes or on (on), 0, false, no or off (off); empty is unset";

/// [`parse_flag`] of the environment variable `name`'s `value`; a value it does not know is off,
/// with a warning naming both (a library cannot refuse it as the command line does).
pub fn env_flag_of(name: &str, value: &str) -> bool {
    parse_flag(value).unwrap_or_else(|| {
        log::warn!("{name}={value:?} is not a boolean ({FLAG_WORDS}): taken as off");
        false
    })
}

impl GpuOptions {
    /// Defaults overridden by `TEXMAP_VALIDATION=1`, `TEXMAP_DEVICE`, `TEXMAP_SHADER_DIR`,
    /// `TEXMAP_TIMESTAMPS=1`, `TEXMAP_FENCE_POLL_US` (`TEXMAP_DISABLE_FEATURES` is read when the
    /// device is opened).
    pub fn from_env() -> Self {
        let env = |k: &str| std::env::var(k).ok().filter(|v| !v.is_empty());
        Self {
            validation: env("TEXMAP_VALIDATION")
                .is_some_and(|v| env_flag_of("TEXMAP_VALIDATION", &v)),
            device: env("TEXMAP_DEVICE"),
            shader_dir: env("TEXMAP_SHADER_DIR").map(PathBuf::from),
            timestamps: env("TEXMAP_TIMESTAMPS")
                .is_some_and(|v| env_flag_of("TEXMAP_TIMESTAMPS", &v)),
            // Microseconds; a value that is not a number keeps the default.
            fence_poll: env("TEXMAP_FENCE_POLL_US")
                .and_then(|v| v.trim().parse().ok())
                .map_or(Self::default().fence_poll, Duration::from_micros),
            ..Self::default()
        }
    }
}

type KernelKey = (String, Vec<(String, String)>);

/// An open device with its queue, allocator, submitter and pipeline cache. `Sync`: tests share
/// one across threads; submissions are serialised. Once a submission times out or the device
/// reports `VK_ERROR_DEVICE_LOST`, the device is lost: every call returns [`GpuError::Lost`],
/// and the `Gpu` and its objects leak on drop instead of freeing what the GPU may still use.
pub struct Gpu {
    submitter: Mutex<command::Submitter>,
    kernels: Mutex<HashMap<KernelKey, Arc<Kernel>>>,
    shaders: ShaderSet,
    timeout: Duration,
    timestamps: AtomicBool,
    direct_host: AtomicBool,
    /// What it was opened with ([`Gpu::reopen_without`]).
    opts: GpuOptions,
    shared: Arc<DeviceShared>,
}

impl Gpu {
    /// Every device the loader reports, usable or not, with its features and limits, which one
    /// a run picks by default, and which one `opts.device` picks; nothing is opened.
    pub fn list_devices(opts: &GpuOptions) -> Result<Vec<DeviceEntry>, GpuError> {
        device::list_devices(opts)
    }

    /// The index in `entries` of the one device `filter` names, as `--device` matches it
    /// (usable or not); none, or several, is [`GpuError::DeviceChoice`] listing them.
    pub fn match_device(entries: &[DeviceEntry], filter: &str) -> Result<usize, GpuError> {
        device::match_device(entries, filter)
    }

    /// Opens the loader, the instance (with validation if asked) and the chosen device.
    pub fn new(opts: &GpuOptions) -> Result<Self, GpuError> {
        let shared = Arc::new(DeviceShared::new(opts)?);
        let submitter = command::Submitter::new(&shared, opts.fence_poll)?;
        Ok(Self {
            submitter: Mutex::new(submitter),
            kernels: Mutex::default(),
            shaders: ShaderSet::from_option(opts.shader_dir.as_deref()),
            timeout: opts.timeout,
            timestamps: AtomicBool::new(opts.timestamps),
            direct_host: AtomicBool::new(true),
            opts: opts.clone(),
            shared,
        })
    }

    /// The same device opened a second time with the options this one was opened with and
    /// `features` disabled as well ([`GpuOptions::disable_features`]): e.g. with
    /// [`INT64_FEATURES`] to run the 32-bit shader variants beside the 64-bit ones.
    pub fn reopen_without(&self, features: &[&str]) -> Result<Gpu, GpuError> {
        let mut opts = self.opts.clone();
        opts.device = Some(self.shared.info.name.clone());
        opts.disable_features
            .extend(features.iter().map(|f| f.to_string()));
        Gpu::new(&opts)
    }

    /// Whether [`dispatch`](Self::dispatch) writes timestamps (see [`GpuOptions::timestamps`]).
    pub fn timestamps(&self) -> bool {
        self.timestamps.load(Ordering::Relaxed)
    }

    /// Sets how long later waits poll their fence before blocking ([`GpuOptions::fence_poll`]).
    pub fn set_fence_poll(&self, poll: Duration) {
        self.submitter.lock().unwrap().poll = poll;
    }

    /// How long waits poll their fence before blocking.
    pub fn fence_poll(&self) -> Duration {
        self.submitter.lock().unwrap().poll
    }

    /// Turns the timestamps of later [`dispatch`](Self::dispatch)es on or off (a benchmark that
    /// reports GPU time turns them on).
    pub fn set_timestamps(&self, on: bool) {
        self.timestamps.store(on, Ordering::Relaxed);
    }

    /// Whether [`write_buffer`](Self::write_buffer) and [`read_buffer`](Self::read_buffer) use a
    /// buffer's own mapping where its memory is host-visible and coherent (on by default: on a
    /// unified-memory device a staging copy is a submission and a copy for nothing).
    pub fn direct_host_access(&self) -> bool {
        self.direct_host.load(Ordering::Relaxed)
    }

    /// Turns the direct host access of [`direct_host_access`](Self::direct_host_access) on or
    /// off (the benchmark measures both; off, every transfer goes through a staging buffer).
    pub fn set_direct_host_access(&self, on: bool) {
        self.direct_host.store(on, Ordering::Relaxed);
    }

    /// The device's identity, limits and features.
    pub fn info(&self) -> &DeviceInfo {
        &self.shared.info
    }

    /// Whether the validation layer is active.
    pub fn validation_enabled(&self) -> bool {
        self.shared.instance.validation
    }

    /// Takes (and clears) the validation errors reported so far.
    pub fn take_validation_errors(&self) -> Vec<String> {
        self.shared.instance.sink.take_errors()
    }

    /// Takes (and clears) the validation warnings reported so far.
    pub fn take_validation_warnings(&self) -> Vec<String> {
        self.shared.instance.sink.take_warnings()
    }

    /// The sink the validation layer writes into. It outlives the `Gpu`, so a caller can also
    /// collect what the layer reports while the `Gpu` and its objects are destroyed.
    pub fn validation_sink(&self) -> Arc<DebugSink> {
        self.shared.instance.sink.clone()
    }

    /// Why the device is lost, `None` while it is usable.
    pub fn lost(&self) -> Option<LostCause> {
        self.shared.check_alive().err().and_then(|e| match e {
            GpuError::Lost { cause } => Some(cause),
            _ => None,
        })
    }

    /// Checks a compiled shader against this device without making a pipeline: its SPIR-V
    /// capabilities against the enabled features, its workgroup size, shared memory and push
    /// constants against the limits. [`kernel`](Self::kernel) runs the same checks.
    pub fn check_shader(&self, shader: &crate::shader::CompiledShader) -> Result<(), GpuError> {
        pipeline::check_shader(&self.shared.info, shader)
    }

    /// Live GPU allocations and their bytes (the allocator's report; 0 once everything is dropped).
    pub fn live_allocations(&self) -> (usize, u64) {
        let report = self.shared.allocator.lock().unwrap().generate_report();
        (report.allocations.len(), report.total_allocated_bytes)
    }

    /// Where this GPU's shaders come from.
    pub fn shaders(&self) -> &ShaderSet {
        &self.shaders
    }

    /// The pipeline of `shaders/<name>.comp` compiled with `defines`, built once and cached.
    /// The device's 64-bit variant ([`DeviceInfo::int64_defines`]: `INT64`, `INT64_ATOMICS`) is
    /// appended unless `defines` names it, so no op picks it itself.
    pub fn kernel(&self, name: &str, defines: &[(&str, String)]) -> Result<Arc<Kernel>, GpuError> {
        let mut defines: Vec<(String, String)> = defines
            .iter()
            .map(|(k, v)| (k.to_string(), v.clone()))
            .collect();
        let info = &self.shared.info;
        for (k, v) in info
            .int64_defines()
            .into_iter()
            .chain(info.workgroup_defines())
        {
            if !defines.iter().any(|(d, _)| *d == k) {
                defines.push((k, v));
            }
        }
        let key = (name.to_string(), defines);
        if let Some(k) = self.kernels.lock().unwrap().get(&key) {
            return Ok(k.clone());
        }
        self.shared.check_alive()?;
        let compiled = crate::shader::compile(&self.shaders, name, &key.1)?;
        let kernel = Arc::new(self.note_loss(name, Kernel::new(&self.shared, compiled))?);
        self.kernels.lock().unwrap().insert(key, kernel.clone());
        Ok(kernel)
    }

    /// Creates a buffer as described.
    pub fn create_buffer(&self, desc: &BufferDesc) -> Result<Buffer, GpuError> {
        self.shared.check_alive()?;
        self.note_loss(&desc.name, Buffer::new(&self.shared, desc))
    }

    /// A GPU-only buffer with `usage` holding `data` (copied through a staging buffer).
    pub fn upload_buffer<T: Pod>(
        &self,
        name: &str,
        usage: vk::BufferUsageFlags,
        data: &[T],
    ) -> Result<Buffer, GpuError> {
        let bytes: &[u8] = bytemuck::cast_slice(data);
        let buf = self.create_buffer(&BufferDesc {
            name: name.to_string(),
            size: bytes.len().max(4) as u64,
            usage,
            intent: MemoryIntent::GpuOnly,
        })?;
        self.write_buffer(&buf, data)?;
        Ok(buf)
    }

    /// A host-visible `TRANSFER_SRC` buffer of `len` bytes named after `target`, for one upload.
    fn staging(&self, target: &str, len: usize) -> Result<Buffer, GpuError> {
        self.create_buffer(&BufferDesc {
            name: format!("{target} upload"),
            size: len as u64,
            usage: vk::BufferUsageFlags::TRANSFER_SRC,
            intent: MemoryIntent::CpuToGpu,
        })
    }

    /// [`staging`](Self::staging) holding `bytes`.
    fn staging_with(&self, target: &str, bytes: &[u8]) -> Result<Buffer, GpuError> {
        let mut staging = self.staging(target, bytes.len())?;
        staging_bytes(&mut staging)?.copy_from_slice(bytes);
        Ok(staging)
    }

    /// Copies `data` into the start of `buf` through a staging buffer.
    pub fn write_buffer<T: Pod>(&self, buf: &Buffer, data: &[T]) -> Result<(), GpuError> {
        let bytes: &[u8] = bytemuck::cast_slice(data);
        if bytes.is_empty() {
            return Ok(());
        }
        if bytes.len() as u64 > buf.size() {
            return Err(GpuError::Invalid(format!(
                "write of {} bytes into buffer {} of {}",
                bytes.len(),
                buf.desc().name,
                buf.size()
            )));
        }
        if let Some(ptr) = self.direct(buf, false)? {
            // SAFETY: `ptr` maps the whole buffer (at least `bytes.len()` bytes, checked above)
            // in host-coherent memory; every submission is waited on before its call returns,
            // so no GPU work uses the buffer now, and the next submission's leading barrier
            // (from the host stage) orders this write before it. The crate holds no host view
            // of a device buffer across calls, so nothing else aliases these bytes.
            unsafe { std::ptr::copy_nonoverlapping(bytes.as_ptr(), ptr.as_ptr(), bytes.len()) };
            return Ok(());
        }
        let staging = self.staging_with(&buf.desc().name, bytes)?;
        let region = [vk::BufferCopy {
            src_offset: 0,
            dst_offset: 0,
            size: bytes.len() as u64,
        }];
        self.submit("buffer upload", false, |dev, cmd| {
            // SAFETY: both buffers are live and large enough for `region`.
            unsafe { dev.cmd_copy_buffer(cmd, staging.raw, buf.raw, &region) }
        })?;
        Ok(())
    }

    /// Fills `buf` with the 32-bit `value` (`vkCmdFillBuffer`, no staging copy), its whole size
    /// rounded down to 4 bytes; the GPU time when [`timestamps`](Self::timestamps) is on.
    pub fn fill_buffer(&self, buf: &Buffer, value: u32) -> Result<SubmitStats, GpuError> {
        self.fill_buffers(&[(buf, value)])
    }

    /// Fills each buffer with its 32-bit value as [`fill_buffer`](Self::fill_buffer), all in
    /// one submission (one fence wait, not one each).
    pub fn fill_buffers(&self, fills: &[(&Buffer, u32)]) -> Result<SubmitStats, GpuError> {
        self.record_steps("buffer fill", fills, &[], self.timestamps())
    }

    /// Reads the whole of `buf` back as `T`s (its size must be a multiple of `size_of::<T>()`).
    pub fn read_buffer<T: Pod>(&self, buf: &Buffer) -> Result<Vec<T>, GpuError> {
        let size = buf.size();
        if let Some(ptr) = self.direct(buf, true)? {
            // SAFETY: `ptr` maps the whole buffer (`size` bytes) in host-coherent memory; the
            // submission that wrote it was waited on and ended with a barrier to the host
            // stage, and no GPU work runs now, so the bytes are stable while they are copied.
            let bytes = unsafe { std::slice::from_raw_parts(ptr.as_ptr(), size as usize) };
            return Self::pod_vec(buf, bytes);
        }
        let staging = self.create_buffer(&BufferDesc {
            name: format!("{} readback", buf.desc().name),
            size,
            usage: vk::BufferUsageFlags::TRANSFER_DST,
            intent: MemoryIntent::GpuToCpu,
        })?;
        let region = [vk::BufferCopy {
            src_offset: 0,
            dst_offset: 0,
            size,
        }];
        self.submit("buffer readback", false, |dev, cmd| {
            // SAFETY: both buffers are live and `size` bytes long.
            unsafe { dev.cmd_copy_buffer(cmd, buf.raw, staging.raw, &region) }
        })?;
        let bytes = staging
            .mapped()
            .ok_or_else(|| GpuError::Invalid("readback buffer is not host-visible".into()))?;
        Self::pod_vec(buf, bytes)
    }

    /// The mapping of `buf` for a direct host transfer, if direct access is on and its memory
    /// allows it (`cached`: for reads); `None` means a staging copy.
    fn direct(
        &self,
        buf: &Buffer,
        cached: bool,
    ) -> Result<Option<std::ptr::NonNull<u8>>, GpuError> {
        self.shared.check_alive()?;
        Ok(if self.direct_host_access() {
            buf.coherent_ptr(cached)
        } else {
            None
        })
    }

    /// `bytes` of `buf` as `T`s (a whole number of them).
    fn pod_vec<T: Pod>(buf: &Buffer, bytes: &[u8]) -> Result<Vec<T>, GpuError> {
        let elem = std::mem::size_of::<T>();
        if bytes.len() % elem != 0 {
            return Err(GpuError::Invalid(format!(
                "buffer {} of {} bytes is not a whole number of {elem}-byte elements",
                buf.desc().name,
                bytes.len()
            )));
        }
        // pod_collect_to_vec copes with the mapped pointer's alignment.
        Ok(bytemuck::pod_collect_to_vec(bytes))
    }

    /// Creates an image as described and moves it to `GENERAL` layout.
    pub fn create_image(&self, desc: &ImageDesc) -> Result<Image, GpuError> {
        self.create_image_inner(desc, None::<fn(&mut [u8]) -> Result<(), GpuError>>)
    }

    /// [`create_image`](Self::create_image) with level 0 filled from `bytes` (tightly packed),
    /// the layout transition and the copy in one submission (one round trip, not two).
    pub fn create_image_with_data(
        &self,
        desc: &ImageDesc,
        bytes: &[u8],
    ) -> Result<Image, GpuError> {
        self.create_image_filled(desc, |dst| {
            if bytes.len() != dst.len() {
                return Err(GpuError::Invalid(format!(
                    "image {}: {} bytes given, {} needed",
                    desc.name,
                    bytes.len(),
                    dst.len()
                )));
            }
            dst.copy_from_slice(bytes);
            Ok(())
        })
    }

    /// [`create_image_with_data`](Self::create_image_with_data) with level 0's bytes (tightly
    /// packed) written by `fill`, every byte of them, straight into the staging buffer: no host
    /// copy of a large image (the rasterizer's records).
    pub fn create_image_filled(
        &self,
        desc: &ImageDesc,
        fill: impl FnOnce(&mut [u8]) -> Result<(), GpuError>,
    ) -> Result<Image, GpuError> {
        self.create_image_inner(desc, Some(fill))
    }

    fn create_image_inner(
        &self,
        desc: &ImageDesc,
        fill: Option<impl FnOnce(&mut [u8]) -> Result<(), GpuError>>,
    ) -> Result<Image, GpuError> {
        self.shared.check_alive()?;
        let image = self.note_loss(&desc.name, Image::new(&self.shared, desc))?;
        let staging = match fill {
            Some(fill) => {
                let (len, e) = self.level_bytes(&image, 0)?;
                let mut staging = self.staging(&desc.name, len)?;
                fill(staging_bytes(&mut staging)?)?;
                Some((staging, Self::image_copy(&image, 0, e)))
            }
            None => None,
        };
        let barrier = [vk::ImageMemoryBarrier::default()
            .old_layout(vk::ImageLayout::UNDEFINED)
            .new_layout(vk::ImageLayout::GENERAL)
            .src_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
            .dst_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
            .image(image.raw)
            .subresource_range(conv::range(desc.format, desc.mip_levels.max(1)))
            .dst_access_mask(vk::AccessFlags::MEMORY_READ | vk::AccessFlags::MEMORY_WRITE)];
        self.submit("image layout", false, |dev, cmd| {
            // SAFETY: the image is live; the transition covers all its levels; the copy (after
            // the transition, within level 0) reads a live staging buffer of the level's size.
            unsafe {
                dev.cmd_pipeline_barrier(
                    cmd,
                    vk::PipelineStageFlags::TOP_OF_PIPE,
                    vk::PipelineStageFlags::ALL_COMMANDS,
                    vk::DependencyFlags::empty(),
                    &[],
                    &[],
                    &barrier,
                );
                if let Some((staging, region)) = &staging {
                    dev.cmd_copy_buffer_to_image(
                        cmd,
                        staging.raw,
                        image.raw,
                        vk::ImageLayout::GENERAL,
                        region,
                    );
                }
            }
        })?;
        Ok(image)
    }

    fn level_bytes(&self, image: &Image, level: u32) -> Result<(usize, [u32; 3]), GpuError> {
        let desc = image.desc();
        if level >= desc.mip_levels.max(1) {
            return Err(GpuError::Invalid(format!(
                "image {}: level {level} of {}",
                desc.name,
                desc.mip_levels.max(1)
            )));
        }
        let e = image.level_extent(level);
        let texel = conv::texel_size(desc.format).unwrap_or(4);
        Ok((texel * e[0] as usize * e[1] as usize * e[2] as usize, e))
    }

    fn image_copy(image: &Image, level: u32, e: [u32; 3]) -> [vk::BufferImageCopy; 1] {
        [vk::BufferImageCopy {
            buffer_offset: 0,
            buffer_row_length: 0,
            buffer_image_height: 0,
            image_subresource: vk::ImageSubresourceLayers {
                aspect_mask: conv::aspect(image.desc().format),
                mip_level: level,
                base_array_layer: 0,
                layer_count: 1,
            },
            image_offset: vk::Offset3D::default(),
            image_extent: vk::Extent3D {
                width: e[0],
                height: e[1],
                depth: e[2],
            },
        }]
    }

    /// Fills mip `level` of `image` with tightly packed texels (x fastest, then y, then z).
    pub fn upload_image(&self, image: &Image, level: u32, bytes: &[u8]) -> Result<(), GpuError> {
        let (len, e) = self.level_bytes(image, level)?;
        if bytes.len() != len {
            return Err(GpuError::Invalid(format!(
                "image {} level {level}: {} bytes given, {len} needed",
                image.desc().name,
                bytes.len()
            )));
        }
        let staging = self.staging_with(&image.desc().name, bytes)?;
        let region = Self::image_copy(image, level, e);
        self.submit("image upload", false, |dev, cmd| {
            // SAFETY: image in GENERAL layout; region within the level.
            unsafe {
                dev.cmd_copy_buffer_to_image(
                    cmd,
                    staging.raw,
                    image.raw,
                    vk::ImageLayout::GENERAL,
                    &region,
                )
            }
        })?;
        Ok(())
    }

    /// Reads mip `level` of `image` back, tightly packed.
    pub fn read_image(&self, image: &Image, level: u32) -> Result<Vec<u8>, GpuError> {
        let (len, e) = self.level_bytes(image, level)?;
        let staging = self.create_buffer(&BufferDesc {
            name: format!("{} readback", image.desc().name),
            size: len as u64,
            usage: vk::BufferUsageFlags::TRANSFER_DST,
            intent: MemoryIntent::GpuToCpu,
        })?;
        let region = Self::image_copy(image, level, e);
        self.submit("image readback", false, |dev, cmd| {
            // SAFETY: image in GENERAL layout; region within the level.
            unsafe {
                dev.cmd_copy_image_to_buffer(
                    cmd,
                    image.raw,
                    vk::ImageLayout::GENERAL,
                    staging.raw,
                    &region,
                )
            }
        })?;
        Ok(staging.mapped().unwrap().to_vec())
    }

    /// Creates a `VkSampler` from `info`.
    pub fn create_sampler(
        &self,
        info: &vk::SamplerCreateInfo<'_>,
        name: &str,
    ) -> Result<Sampler, GpuError> {
        if info.anisotropy_enable != 0 && self.info().max_sampler_anisotropy == 0.0 {
            return Err(GpuError::Invalid(format!(
                "sampler {name}: anisotropy is not supported by {}",
                self.info().name
            )));
        }
        self.shared.check_alive()?;
        self.note_loss(name, Sampler::new(&self.shared, info, name))
    }

    /// Runs `kernel` over `groups` workgroups with `bindings` (set 0) and `push` constants, and
    /// waits. Bindings and push size are checked against the shader's reflection first. Timed
    /// (GPU time in the stats) when [`timestamps`](Self::timestamps) is on.
    pub fn dispatch(
        &self,
        kernel: &Kernel,
        bindings: &[Binding<'_>],
        push: &[u8],
        groups: [u32; 3],
    ) -> Result<SubmitStats, GpuError> {
        self.dispatch_timed(kernel, bindings, push, groups, self.timestamps())
    }

    /// [`dispatch`](Self::dispatch) with timestamps written around it when `timed` (and the
    /// queue has them), whatever the `Gpu`'s setting.
    pub fn dispatch_timed(
        &self,
        kernel: &Kernel,
        bindings: &[Binding<'_>],
        push: &[u8],
        groups: [u32; 3],
        timed: bool,
    ) -> Result<SubmitStats, GpuError> {
        let step = DispatchStep {
            kernel,
            bindings,
            push,
            groups,
        };
        self.record_steps(kernel.name(), &[], &[step], timed)
    }

    /// Marks the device lost when `result` is a `VK_ERROR_DEVICE_LOST` from any call (the
    /// submitter catches its own; this catches the rest), so later drops leak.
    fn note_loss<T>(&self, what: &str, result: Result<T, GpuError>) -> Result<T, GpuError> {
        match result {
            Err(GpuError::Vk {
                call,
                result: vk::Result::ERROR_DEVICE_LOST,
            }) => {
                let cause = LostCause::DeviceLost {
                    what: what.to_string(),
                    call,
                };
                self.shared.mark_lost(cause.clone());
                Err(GpuError::Lost { cause })
            }
            other => other,
        }
    }

    /// [`dispatch`](Self::dispatch) with enough workgroups to cover `threads` invocations;
    /// the shader must bounds-check its invocation id.
    pub fn dispatch_threads(
        &self,
        kernel: &Kernel,
        bindings: &[Binding<'_>],
        push: &[u8],
        threads: [u32; 3],
    ) -> Result<SubmitStats, GpuError> {
        self.dispatch(kernel, bindings, push, kernel.groups_for(threads))
    }

    /// Checks a dispatch's bindings and push constants against the kernel's reflection and its
    /// grid against the device's limits.
    fn check_dispatch(
        &self,
        kernel: &Kernel,
        bindings: &[Binding<'_>],
        push: &[u8],
        groups: [u32; 3],
    ) -> Result<(), GpuError> {
        kernel.check(bindings, push)?;
        let max = self.info().max_compute_work_group_count;
        if (0..3).any(|i| groups[i] > max[i]) || groups.contains(&0) {
            return Err(GpuError::Invalid(format!(
                "shader {}: {groups:?} workgroups, the device allows 1..={max:?}",
                kernel.name()
            )));
        }
        Ok(())
    }

    /// The `fills` ([`fill_buffers`](Self::fill_buffers)), then each step's dispatch in order,
    /// a full barrier between any two, in one submission (one fence wait, where a dispatch
    /// each waits as many times): a frame of several passes, a chain of levels. A kernel may
    /// appear up to 32 times (its descriptor sets are held for the submission). Timed as
    /// [`dispatch`](Self::dispatch).
    pub fn dispatch_steps(
        &self,
        what: &str,
        fills: &[(&Buffer, u32)],
        steps: &[DispatchStep<'_>],
    ) -> Result<SubmitStats, GpuError> {
        self.record_steps(what, fills, steps, self.timestamps())
    }

    /// The one recording of fills and dispatches behind [`fill_buffers`](Self::fill_buffers),
    /// [`dispatch_timed`](Self::dispatch_timed) and [`dispatch_steps`](Self::dispatch_steps),
    /// timestamps around it where `timed`.
    fn record_steps(
        &self,
        what: &str,
        fills: &[(&Buffer, u32)],
        steps: &[DispatchStep<'_>],
        timed: bool,
    ) -> Result<SubmitStats, GpuError> {
        // Before anything else: after a loss a kernel's descriptor pool may still be in use.
        self.shared.check_alive()?;
        for s in steps {
            self.check_dispatch(s.kernel, s.bindings, s.push, s.groups)?;
        }
        let mut sets = vec![vk::DescriptorSet::null(); steps.len()];
        let result = with_sets(steps, &mut sets, 0, &mut |sets| {
            self.submit(what, timed, |dev, cmd| {
                let barrier = [conv::full_barrier()];
                // SAFETY: each buffer is live, has TRANSFER_DST usage (every buffer does) and the
                // fill's size, rounded down to 4 bytes, lies within it; the fills' buffers are
                // distinct regions written by transfers alone; each step's pipeline, layout and
                // set belong to this device and match (checked above), its push size equals the
                // declared range; the barriers order every pass's writes before the next one's
                // reads.
                unsafe {
                    for (buf, value) in fills {
                        dev.cmd_fill_buffer(cmd, buf.raw, 0, buf.size() & !3, *value);
                    }
                    for (i, (s, set)) in steps.iter().zip(sets).enumerate() {
                        if i > 0 || !fills.is_empty() {
                            dev.cmd_pipeline_barrier(
                                cmd,
                                vk::PipelineStageFlags::ALL_COMMANDS,
                                vk::PipelineStageFlags::ALL_COMMANDS,
                                vk::DependencyFlags::empty(),
                                &barrier,
                                &[],
                                &[],
                            );
                        }
                        let layout = s.kernel.iface.pipeline_layout;
                        dev.cmd_bind_pipeline(
                            cmd,
                            vk::PipelineBindPoint::COMPUTE,
                            s.kernel.pipeline,
                        );
                        dev.cmd_bind_descriptor_sets(
                            cmd,
                            vk::PipelineBindPoint::COMPUTE,
                            layout,
                            0,
                            &[*set],
                            &[],
                        );
                        if !s.push.is_empty() {
                            dev.cmd_push_constants(
                                cmd,
                                layout,
                                vk::ShaderStageFlags::COMPUTE,
                                0,
                                s.push,
                            );
                        }
                        dev.cmd_dispatch(cmd, s.groups[0], s.groups[1], s.groups[2]);
                    }
                }
            })
        });
        self.note_loss(what, result)
    }

    /// Submits and waits for an empty command buffer: the bare fence round trip.
    pub fn fence_round_trip(&self) -> Result<Duration, GpuError> {
        self.shared.check_alive()?;
        self.submitter
            .lock()
            .unwrap()
            .fence_round_trip(self.timeout)
    }

    fn submit(
        &self,
        what: &str,
        timed: bool,
        record: impl FnOnce(&ash::Device, vk::CommandBuffer),
    ) -> Result<SubmitStats, GpuError> {
        // The submitter checks for a lost device before it resets its command buffer, and
        // marks the device lost on a timeout or VK_ERROR_DEVICE_LOST.
        self.submitter
            .lock()
            .unwrap()
            .submit(what, self.timeout, timed, record)
    }
}

/// One dispatch of [`Gpu::dispatch_steps`]: as [`Gpu::dispatch`]'s arguments.
pub struct DispatchStep<'a> {
    /// The kernel.
    pub kernel: &'a Kernel,
    /// Set 0's bindings.
    pub bindings: &'a [Binding<'a>],
    /// The push constants.
    pub push: &'a [u8],
    /// The workgroups.
    pub groups: [u32; 3],
}

/// A staging buffer's mapped bytes.
fn staging_bytes(staging: &mut Buffer) -> Result<&mut [u8], GpuError> {
    staging
        .mapped_mut()
        .ok_or_else(|| GpuError::Invalid("upload buffer is not host-visible".into()))
}

/// Runs `f` with every step's descriptor set (`sets[i]` step i's), the sets of each kernel
/// from its first step at or after `from` on written together and held (its pool locked)
/// until `f` returns: one lock per kernel, taken once.
fn with_sets<R>(
    steps: &[DispatchStep<'_>],
    sets: &mut [vk::DescriptorSet],
    from: usize,
    f: &mut dyn FnMut(&[vk::DescriptorSet]) -> Result<R, GpuError>,
) -> Result<R, GpuError> {
    let same = |a: &DispatchStep<'_>, b: &DispatchStep<'_>| std::ptr::eq(a.kernel, b.kernel);
    // The next kernel not yet given its sets: the first step whose kernel no earlier step has.
    let next = (from..steps.len()).find(|&i| !steps[..i].iter().any(|t| same(t, &steps[i])));
    let Some(i) = next else {
        return f(sets);
    };
    let mine: Vec<usize> = (i..steps.len())
        .filter(|&j| same(&steps[j], &steps[i]))
        .collect();
    let each: Vec<&[Binding<'_>]> = mine.iter().map(|&j| steps[j].bindings).collect();
    steps[i].kernel.with_sets(&each, |got| {
        for (&j, &set) in mine.iter().zip(got) {
            sets[j] = set;
        }
        with_sets(steps, sets, i + 1, f)
    })
}

#[cfg(test)]
mod env_tests {
    use super::parse_flag;

    #[test]
    fn boolean_environment_values() {
        for v in ["1", "true", "YES", " on "] {
            assert_eq!(parse_flag(v), Some(true), "{v}");
        }
        for v in ["0", "false", "No", "OFF", ""] {
            assert_eq!(parse_flag(v), Some(false), "{v}");
        }
        for v in ["2", "maybe", "n", "f", "enabled"] {
            assert_eq!(parse_flag(v), None, "{v}");
        }
    }
}
