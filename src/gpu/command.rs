//! One-shot submission: record, submit, wait on a fence with a timeout (a hung dispatch is an
//! error, not a hang), and read the GPU time from timestamp queries.

use std::sync::Arc;
use std::time::{Duration, Instant};

use ash::vk;

use super::device::DeviceShared;
use super::{conv, GpuError, VkResultExt};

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
}

impl Submitter {
    pub fn new(shared: &Arc<DeviceShared>) -> Result<Self, GpuError> {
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
        let dev = &self.shared.device;
        let timed = timed && self.shared.info.timestamps;
        let cmd = self.cmd;
        // SAFETY: the command buffer is not in use (the previous submission was waited on); all
        // handles belong to this device; the queue is externally synchronised by its mutex.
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
            dev.reset_fences(&[self.fence]).vk("vkResetFences")?;
            let cmds = [cmd];
            let submit = [vk::SubmitInfo::default().command_buffers(&cmds)];
            {
                let queue = self.shared.queue.lock().unwrap();
                dev.queue_submit(*queue, &submit, self.fence)
                    .vk("vkQueueSubmit")?;
            }
            match dev.wait_for_fences(&[self.fence], true, timeout.as_nanos() as u64) {
                Ok(()) => {}
                Err(vk::Result::TIMEOUT) => {
                    return Err(GpuError::Timeout {
                        what: what.to_string(),
                        timeout,
                    })
                }
                Err(e) => return Err(e).vk("vkWaitForFences"),
            }
            let gpu_ns = if timed {
                let mut ticks = [0u64; 2];
                dev.get_query_pool_results(
                    self.queries,
                    0,
                    &mut ticks,
                    vk::QueryResultFlags::TYPE_64 | vk::QueryResultFlags::WAIT,
                )
                .vk("vkGetQueryPoolResults")?;
                Some(
                    ticks[1].saturating_sub(ticks[0]) as f64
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
        let dev = &self.shared.device;
        // SAFETY: as in `submit`.
        unsafe {
            dev.reset_command_buffer(self.cmd, vk::CommandBufferResetFlags::empty())
                .vk("vkResetCommandBuffer")?;
            dev.begin_command_buffer(self.cmd, &vk::CommandBufferBeginInfo::default())
                .vk("vkBeginCommandBuffer")?;
            dev.end_command_buffer(self.cmd).vk("vkEndCommandBuffer")?;
            dev.reset_fences(&[self.fence]).vk("vkResetFences")?;
            let cmds = [self.cmd];
            let submit = [vk::SubmitInfo::default().command_buffers(&cmds)];
            {
                let queue = self.shared.queue.lock().unwrap();
                dev.queue_submit(*queue, &submit, self.fence)
                    .vk("vkQueueSubmit")?;
            }
            dev.wait_for_fences(&[self.fence], true, timeout.as_nanos() as u64)
                .map_err(|e| match e {
                    vk::Result::TIMEOUT => GpuError::Timeout {
                        what: "empty submission".into(),
                        timeout,
                    },
                    e => GpuError::Vk {
                        call: "vkWaitForFences",
                        result: e,
                    },
                })?;
        }
        Ok(start.elapsed())
    }
}

impl Drop for Submitter {
    fn drop(&mut self) {
        // SAFETY: every submission was waited on; objects belong to this device.
        unsafe {
            let dev = &self.shared.device;
            let _ = dev.device_wait_idle();
            dev.destroy_query_pool(self.queries, None);
            dev.destroy_fence(self.fence, None);
            dev.destroy_command_pool(self.pool, None);
        }
    }
}
