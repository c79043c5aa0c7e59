//! One-shot submission: record, submit, wait on a fence with a timeout (a hung dispatch is an
//! error, not a hang), and read the GPU time from timestamp queries.

use std::sync::Arc;
use std::time::{Duration, Instant};

use ash::vk;

use super::device::DeviceShared;
use super::{conv, GpuError, LostCause, VkResultExt};

/// Ticks between two timestamps of a queue whose timestamps have `valid_bits` bits: the bits
/// above are undefined (masked off), and the counter may wrap once between the two.
pub(crate) fn timestamp_ticks(start: u64, end: u64, valid_bits: u32) -> u64 {
    let mask = if valid_bits >= 64 {
        u64::MAX
    } else {
        (1u64 << valid_bits) - 1
    };
    (end & mask).wrapping_sub(start & mask) & mask
}

/// What a submission cost.
#[derive(Debug, Clone, Copy, Default)]
pub struct SubmitStats {
    /// GPU time between the first and the last command, in nanoseconds (None without timestamps).
    pub gpu_ns: Option<f64>,
    /// Host time from the start of recording to the fence signalling.
    pub wall: Duration,
}

/// The command pool, buffer, fence and query pool of the one queue, used one submission at a time.
pub(super) struct Submitter {
    pool: vk::CommandPool,
    cmd: vk::CommandBuffer,
    fence: vk::Fence,
    queries: vk::QueryPool,
    shared: Arc<DeviceShared>,
    /// How long a wait polls the fence before blocking (`GpuOptions::fence_poll`).
    pub poll: Duration,
}

impl Submitter {
    pub fn new(shared: &Arc<DeviceShared>, poll: Duration) -> Result<Self, GpuError> {
        let dev = &shared.device;
        let pool_info = vk::CommandPoolCreateInfo::default()
            .queue_family_index(shared.queue_family)
            .flags(vk::CommandPoolCreateFlags::RESET_COMMAND_BUFFER);
        // SAFETY: valid create infos; everything is destroyed in `Drop`.
        unsafe {
            let pool = dev
                .create_command_pool(&pool_info, None)
                .vk("vkCreateCommandPool")?;
            let alloc = vk::CommandBufferAllocateInfo::default()
                .command_pool(pool)
                .level(vk::CommandBufferLevel::PRIMARY)
                .command_buffer_count(1);
            let cmd = dev
                .allocate_command_buffers(&alloc)
                .vk("vkAllocateCommandBuffers")?[0];
            let fence = dev
                .create_fence(&vk::FenceCreateInfo::default(), None)
                .vk("vkCreateFence")?;
            let queries = dev
                .create_query_pool(
                    &vk::QueryPoolCreateInfo::default()
                        .query_type(vk::QueryType::TIMESTAMP)
                        .query_count(2),
                    None,
                )
                .vk("vkCreateQueryPool")?;
            shared.set_name(pool, "texmap command pool");
            shared.set_name(cmd, "texmap one-shot commands");
            shared.set_name(fence, "texmap submit fence");
            shared.set_name(queries, "texmap timestamps");
            Ok(Self {
                pool,
                cmd,
                fence,
                queries,
                shared: shared.clone(),
                poll,
            })
        }
    }

    /// Records `record` between full barriers (and timestamps, when `timed`), submits, and waits
    /// up to `timeout`.
    pub fn submit(
        &mut self,
        what: &str,
        timeout: Duration,
        timed: bool,
        record: impl FnOnce(&ash::Device, vk::CommandBuffer),
    ) -> Result<SubmitStats, GpuError> {
        let start = Instant::now();
        // A lost device may still run the previous submission: its command buffer must not be
        // reset.
        self.shared.check_alive()?;
        let dev = &self.shared.device;
        let timed = timed && self.shared.info.timestamps;
        let cmd = self.cmd;
        let shared = &self.shared;
        let lost = |call: &'static str| move |r: vk::Result| lost_error(shared, what, call, r);
        // SAFETY: the command buffer is not in use (the previous submission was waited on, and
        // the device is not lost); all handles belong to this device; the queue is externally
        // synchronised by its mutex.
        unsafe {
            dev.reset_command_buffer(cmd, vk::CommandBufferResetFlags::empty())
                .vk("vkResetCommandBuffer")?;
            dev.begin_command_buffer(
                cmd,
                &vk::CommandBufferBeginInfo::default()
                    .flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT),
            )
            .vk("vkBeginCommandBuffer")?;
            let barrier = [conv::full_barrier()];
            dev.cmd_pipeline_barrier(
                cmd,
                vk::PipelineStageFlags::ALL_COMMANDS | vk::PipelineStageFlags::HOST,
                vk::PipelineStageFlags::ALL_COMMANDS,
                vk::DependencyFlags::empty(),
                &barrier,
                &[],
                &[],
            );
            if timed {
                dev.cmd_reset_query_pool(cmd, self.queries, 0, 2);
                dev.cmd_write_timestamp(cmd, vk::PipelineStageFlags::TOP_OF_PIPE, self.queries, 0);
            }
            record(dev, cmd);
            if timed {
                dev.cmd_write_timestamp(
                    cmd,
                    vk::PipelineStageFlags::BOTTOM_OF_PIPE,
                    self.queries,
                    1,
                );
            }
            let to_host = [vk::MemoryBarrier::default()
                .src_access_mask(vk::AccessFlags::MEMORY_WRITE)
                .dst_access_mask(vk::AccessFlags::HOST_READ)];
            dev.cmd_pipeline_barrier(
                cmd,
                vk::PipelineStageFlags::ALL_COMMANDS,
                vk::PipelineStageFlags::HOST,
                vk::DependencyFlags::empty(),
                &to_host,
                &[],
                &[],
            );
            dev.end_command_buffer(cmd).vk("vkEndCommandBuffer")?;
            self.submit_and_wait(cmd, what, timeout)?;
            let gpu_ns = if timed {
                let mut ticks = [0u64; 2];
                dev.get_query_pool_results(
                    self.queries,
                    0,
                    &mut ticks,
                    vk::QueryResultFlags::TYPE_64 | vk::QueryResultFlags::WAIT,
                )
                .map_err(lost("vkGetQueryPoolResults"))?;
                let bits = self.shared.info.timestamp_valid_bits;
                Some(
                    timestamp_ticks(ticks[0], ticks[1], bits) as f64
                        * self.shared.info.timestamp_period_ns as f64,
                )
            } else {
                None
            };
            Ok(SubmitStats {
                gpu_ns,
                wall: start.elapsed(),
            })
        }
    }

    /// Submits an empty command buffer and waits: the bare fence round trip.
    pub fn fence_round_trip(&mut self, timeout: Duration) -> Result<Duration, GpuError> {
        let start = Instant::now();
        self.shared.check_alive()?;
        let what = "empty submission";
        let dev = &self.shared.device;
        // SAFETY: as in `submit`.
        unsafe {
            dev.reset_command_buffer(self.cmd, vk::CommandBufferResetFlags::empty())
                .vk("vkResetCommandBuffer")?;
            dev.begin_command_buffer(self.cmd, &vk::CommandBufferBeginInfo::default())
                .vk("vkBeginCommandBuffer")?;
            dev.end_command_buffer(self.cmd).vk("vkEndCommandBuffer")?;
            self.submit_and_wait(self.cmd, what, timeout)?;
        }
        Ok(start.elapsed())
    }

    /// Submits the recorded `cmd` on the queue with the fence and waits up to `timeout`: a
    /// device lost is marked lost ([`lost_error`]), and so is a timeout, since the submission
    /// may still run and everything it references must outlive it (every drop leaks from here).
    ///
    /// # Safety
    /// `cmd` is a recorded command buffer of this device, not in use, and the fence's previous
    /// submission was waited on.
    unsafe fn submit_and_wait(
        &self,
        cmd: vk::CommandBuffer,
        what: &str,
        timeout: Duration,
    ) -> Result<(), GpuError> {
        let dev = &self.shared.device;
        // SAFETY: the caller's command buffer and this device's fence and queue; the queue is
        // externally synchronised by its mutex.
        unsafe {
            dev.reset_fences(&[self.fence]).vk("vkResetFences")?;
            let cmds = [cmd];
            let submit = [vk::SubmitInfo::default().command_buffers(&cmds)];
            {
                let queue = self.shared.queue.lock().unwrap();
                dev.queue_submit(*queue, &submit, self.fence)
                    .map_err(|r| lost_error(&self.shared, what, "vkQueueSubmit", r))?;
            }
            match wait_fence(dev, self.fence, self.poll, timeout) {
                Ok(()) => Ok(()),
                Err(vk::Result::TIMEOUT) => {
                    self.shared.mark_lost(LostCause::Timeout {
                        what: what.to_string(),
                        timeout,
                    });
                    Err(GpuError::Timeout {
                        what: what.to_string(),
                        timeout,
                    })
                }
                Err(r) => Err(lost_error(&self.shared, what, "vkWaitForFences", r)),
            }
        }
    }
}

/// The error of Vulkan `call` failing with `result` during `what`: a lost device is marked lost
/// on `shared` (every later call refuses at once), anything else is a plain Vulkan error.
fn lost_error(
    shared: &DeviceShared,
    what: &str,
    call: &'static str,
    result: vk::Result,
) -> GpuError {
    if result == vk::Result::ERROR_DEVICE_LOST {
        let cause = LostCause::DeviceLost {
            what: what.to_string(),
            call,
        };
        shared.mark_lost(cause.clone());
        GpuError::Lost { cause }
    } else {
        GpuError::Vk { call, result }
    }
}

/// Waits for `fence`: polls it for up to `poll`, yielding the core between polls (lavapipe's
/// workers may need it), then blocks for the rest of `timeout`.
///
/// # Safety
/// `fence` belongs to `dev` and is not destroyed meanwhile.
unsafe fn wait_fence(
    dev: &ash::Device,
    fence: vk::Fence,
    poll: Duration,
    timeout: Duration,
) -> Result<(), vk::Result> {
    let t0 = Instant::now();
    while t0.elapsed() < poll.min(timeout) {
        // SAFETY: the caller's fence, on its device.
        if unsafe { dev.get_fence_status(fence)? } {
            return Ok(());
        }
        std::thread::yield_now();
    }
    let left = timeout.saturating_sub(t0.elapsed());
    // SAFETY: as above.
    unsafe { dev.wait_for_fences(&[fence], true, left.as_nanos() as u64) }
}

impl Drop for Submitter {
    fn drop(&mut self) {
        if self.shared.is_lost() {
            // A lost submission may still run the command buffer, signal the fence and write
            // the timestamps: leak them.
            return;
        }
        // SAFETY: every submission was waited on (the device is not lost); objects belong to
        // this device.
        unsafe {
            let dev = &self.shared.device;
            let _ = dev.device_wait_idle();
            dev.destroy_query_pool(self.queries, None);
            dev.destroy_fence(self.fence, None);
            dev.destroy_command_pool(self.pool, None);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::timestamp_ticks;

    #[test]
    fn timestamps_are_masked_and_may_wrap() {
        assert_eq!(timestamp_ticks(100, 350, 64), 250);
        // Undefined bits above timestampValidBits are ignored.
        assert_eq!(
            timestamp_ticks(0xdead_0000_0000_0010, 0xbeef_0000_0000_0030, 36),
            0x20
        );
        // A 36-bit counter that wrapped between the two.
        let top = (1u64 << 36) - 5;
        assert_eq!(timestamp_ticks(top, 10, 36), 15);
        // Old code: saturating_sub gave 0 here.
        assert_eq!(timestamp_ticks(u64::MAX - 1, 3, 64), 5);
    }
}
