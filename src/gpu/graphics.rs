//! Graphics pipelines, for the driver's own rasterizer as an oracle: a render pass (Vulkan 1.0
//! core; the host opens Vulkan 1.2 without `VK_KHR_dynamic_rendering`, and one render pass per
//! pipeline costs nothing here) with colour attachments and an optional `D32_SFLOAT` depth
//! attachment (test `LESS`, cleared to 1), vertices pulled from storage buffers by
//! `gl_VertexIndex` (the oracle) or read from one interleaved vertex buffer through an index
//! buffer (the application-style pipeline a benchmark measures against), a dynamic viewport and scissor, and the descriptor
//! layout from naga's reflection of both stages merged (`pipeline::Interface`). Attachments stay in
//! `GENERAL` layout like every other image of the host, so they read back as any image does.

use std::sync::Arc;

use ash::vk;

use super::device::DeviceShared;
use super::memory::{Buffer, Image, ImageDesc, ImageDim};
use super::pipeline::{check_shader, pinned_code, Binding, Interface};
use super::{DeviceInfo, Gpu, GpuError, SubmitStats, VkResultExt};
use crate::shader::CompiledShader;

/// The depth attachment's format.
pub const DEPTH_FORMAT: vk::Format = vk::Format::D32_SFLOAT;

/// A graphics pipeline, as plain data.
#[derive(Debug, Clone, PartialEq)]
pub struct GraphicsDesc {
    /// Debug name.
    pub name: String,
    /// The vertex shader, with its extension (`raster_driver.vert`).
    pub vertex: String,
    /// The fragment shader (`raster_driver.frag`).
    pub fragment: String,
    /// `#define`s for both stages.
    pub defines: Vec<(String, String)>,
    /// One format per colour attachment, in `location` order.
    pub color_formats: Vec<vk::Format>,
    /// A [`DEPTH_FORMAT`] attachment with the depth test `LESS` and depth writes.
    pub depth: bool,
    /// Faces dropped (`NONE`, `BACK`, `FRONT`); front faces are counter-clockwise in
    /// framebuffer coordinates.
    pub cull: vk::CullModeFlags,
    /// The vertex buffer's layout, `None` where the vertex stage pulls its own data.
    pub vertex_layout: Option<VertexLayout>,
}

/// One interleaved vertex buffer (binding 0, per vertex): what the vertex stage's `in`
/// variables read.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct VertexLayout {
    /// Bytes from one vertex to the next.
    pub stride: u32,
    /// `(location, format, byte offset)` of each attribute.
    pub attributes: Vec<(u32, vk::Format, u32)>,
}

/// A graphics pipeline with its render pass and layouts.
pub struct GraphicsPipeline {
    desc: GraphicsDesc,
    iface: Interface,
    render_pass: vk::RenderPass,
    pipeline: vk::Pipeline,
    shared: Arc<DeviceShared>,
}

/// The attachments of one frame and their framebuffer.
pub struct RenderTarget {
    /// Colour attachments, in `location` order.
    pub colors: Vec<Image>,
    /// The depth attachment, if the pipeline has one.
    pub depth: Option<Image>,
    framebuffer: vk::Framebuffer,
    extent: [u32; 2],
    shared: Arc<DeviceShared>,
}

/// One draw: what [`Gpu::draw`] records inside the render pass.
pub struct Draw<'a> {
    /// Set 0, checked against both stages' reflection.
    pub bindings: &'a [Binding<'a>],
    /// Push constants (the declared size exactly).
    pub push: &'a [u8],
    /// `[x, y, width, height]` of the viewport in framebuffer pixels (it may extend past the
    /// framebuffer; the scissor is the whole framebuffer).
    pub viewport: [f32; 4],
    /// Vertices drawn as a triangle list (`gl_VertexIndex` 0..count), or indices read where
    /// `indices` is set.
    pub vertex_count: u32,
    /// The vertex buffer of a pipeline with a [`VertexLayout`].
    pub vertices: Option<&'a Buffer>,
    /// A `u32` index buffer: an indexed draw of `vertex_count` indices, each less than the
    /// vertex buffer's vertex count (the caller checks: the device does not).
    pub indices: Option<&'a Buffer>,
    /// Clear value of each colour attachment.
    pub clear: &'a [vk::ClearColorValue],
}

/// The render pass of `desc`: every attachment cleared, stored, and in `GENERAL` before and
/// after; whatever ran before (uploads, clears, readbacks) happens before the pass, and the
/// pass's writes before whatever follows (the readback copies). The caller destroys it.
fn create_render_pass(dev: &ash::Device, desc: &GraphicsDesc) -> Result<vk::RenderPass, GpuError> {
    let general = vk::ImageLayout::GENERAL;
    let attachment = |format| {
        vk::AttachmentDescription::default()
            .format(format)
            .samples(vk::SampleCountFlags::TYPE_1)
            .load_op(vk::AttachmentLoadOp::CLEAR)
            .store_op(vk::AttachmentStoreOp::STORE)
            .stencil_load_op(vk::AttachmentLoadOp::DONT_CARE)
            .stencil_store_op(vk::AttachmentStoreOp::DONT_CARE)
            .initial_layout(general)
            .final_layout(general)
    };
    let attachments: Vec<vk::AttachmentDescription> = desc
        .color_formats
        .iter()
        .copied()
        .chain(desc.depth.then_some(DEPTH_FORMAT))
        .map(attachment)
        .collect();
    let color_refs: Vec<vk::AttachmentReference> = (0..desc.color_formats.len() as u32)
        .map(|i| vk::AttachmentReference {
            attachment: i,
            layout: general,
        })
        .collect();
    let depth_ref = vk::AttachmentReference {
        attachment: desc.color_formats.len() as u32,
        layout: general,
    };
    let mut subpass = vk::SubpassDescription::default()
        .pipeline_bind_point(vk::PipelineBindPoint::GRAPHICS)
        .color_attachments(&color_refs);
    if desc.depth {
        subpass = subpass.depth_stencil_attachment(&depth_ref);
    }
    let subpasses = [subpass];
    let memory = vk::AccessFlags::MEMORY_READ | vk::AccessFlags::MEMORY_WRITE;
    let dependencies = [
        vk::SubpassDependency::default()
            .src_subpass(vk::SUBPASS_EXTERNAL)
            .dst_subpass(0)
            .src_stage_mask(vk::PipelineStageFlags::ALL_COMMANDS)
            .dst_stage_mask(vk::PipelineStageFlags::ALL_GRAPHICS)
            .src_access_mask(vk::AccessFlags::MEMORY_WRITE)
            .dst_access_mask(memory),
        vk::SubpassDependency::default()
            .src_subpass(0)
            .dst_subpass(vk::SUBPASS_EXTERNAL)
            .src_stage_mask(vk::PipelineStageFlags::ALL_GRAPHICS)
            .dst_stage_mask(vk::PipelineStageFlags::ALL_COMMANDS)
            .src_access_mask(vk::AccessFlags::MEMORY_WRITE)
            .dst_access_mask(memory),
    ];
    // SAFETY: the create info references locals alive for the call.
    unsafe {
        dev.create_render_pass(
            &vk::RenderPassCreateInfo::default()
                .attachments(&attachments)
                .subpasses(&subpasses)
                .dependencies(&dependencies),
            None,
        )
    }
    .vk("vkCreateRenderPass")
}

/// The vertex input bindings and attributes of `layout` (none where the vertex stage pulls
/// its own data).
fn vertex_input(
    layout: Option<&VertexLayout>,
) -> (
    Vec<vk::VertexInputBindingDescription>,
    Vec<vk::VertexInputAttributeDescription>,
) {
    let Some(l) = layout else {
        return (Vec::new(), Vec::new());
    };
    let binding = vk::VertexInputBindingDescription {
        binding: 0,
        stride: l.stride,
        input_rate: vk::VertexInputRate::VERTEX,
    };
    let attributes = l
        .attributes
        .iter()
        .map(
            |&(location, format, offset)| vk::VertexInputAttributeDescription {
                location,
                binding: 0,
                format,
                offset,
            },
        )
        .collect();
    (vec![binding], attributes)
}

/// The pipeline of `desc` over the vertex and fragment `modules`, in `render_pass`'s subpass
/// 0 with `layout`: triangle lists, fill, `desc`'s culling (counter-clockwise front faces),
/// one sample, `desc`'s depth test, every colour channel written, viewport and scissor
/// dynamic.
fn create_pipeline(
    dev: &ash::Device,
    desc: &GraphicsDesc,
    layout: vk::PipelineLayout,
    render_pass: vk::RenderPass,
    [vmod, fmod]: [vk::ShaderModule; 2],
) -> Result<vk::Pipeline, GpuError> {
    let stages = [
        vk::PipelineShaderStageCreateInfo::default()
            .stage(vk::ShaderStageFlags::VERTEX)
            .module(vmod)
            .name(c"main"),
        vk::PipelineShaderStageCreateInfo::default()
            .stage(vk::ShaderStageFlags::FRAGMENT)
            .module(fmod)
            .name(c"main"),
    ];
    let (vbindings, vattrs) = vertex_input(desc.vertex_layout.as_ref());
    let vertex_input = vk::PipelineVertexInputStateCreateInfo::default()
        .vertex_binding_descriptions(&vbindings)
        .vertex_attribute_descriptions(&vattrs);
    let assembly = vk::PipelineInputAssemblyStateCreateInfo::default()
        .topology(vk::PrimitiveTopology::TRIANGLE_LIST);
    let viewport = vk::PipelineViewportStateCreateInfo::default()
        .viewport_count(1)
        .scissor_count(1);
    let raster = vk::PipelineRasterizationStateCreateInfo::default()
        .polygon_mode(vk::PolygonMode::FILL)
        .cull_mode(desc.cull)
        .front_face(vk::FrontFace::COUNTER_CLOCKWISE)
        .line_width(1.0);
    let multisample = vk::PipelineMultisampleStateCreateInfo::default()
        .rasterization_samples(vk::SampleCountFlags::TYPE_1);
    let depth = vk::PipelineDepthStencilStateCreateInfo::default()
        .depth_test_enable(desc.depth)
        .depth_write_enable(desc.depth)
        .depth_compare_op(vk::CompareOp::LESS);
    let blend_attachments: Vec<_> = desc
        .color_formats
        .iter()
        .map(|_| {
            vk::PipelineColorBlendAttachmentState::default()
                .color_write_mask(vk::ColorComponentFlags::RGBA)
        })
        .collect();
    let blend = vk::PipelineColorBlendStateCreateInfo::default().attachments(&blend_attachments);
    let dynamic_states = [vk::DynamicState::VIEWPORT, vk::DynamicState::SCISSOR];
    let dynamic = vk::PipelineDynamicStateCreateInfo::default().dynamic_states(&dynamic_states);
    let info = [vk::GraphicsPipelineCreateInfo::default()
        .stages(&stages)
        .vertex_input_state(&vertex_input)
        .input_assembly_state(&assembly)
        .viewport_state(&viewport)
        .rasterization_state(&raster)
        .multisample_state(&multisample)
        .depth_stencil_state(&depth)
        .color_blend_state(&blend)
        .dynamic_state(&dynamic)
        .layout(layout)
        .render_pass(render_pass)
        .subpass(0)];
    // SAFETY: the create info references locals alive for the call, and the caller's live
    // modules, layout and render pass; the caller destroys the pipeline (in Drop).
    match unsafe { dev.create_graphics_pipelines(vk::PipelineCache::null(), &info, None) } {
        Ok(p) => Ok(p[0]),
        Err((_, e)) => Err(GpuError::Vk {
            call: "vkCreateGraphicsPipelines",
            result: e,
        }),
    }
}

impl GraphicsPipeline {
    fn new(
        shared: &Arc<DeviceShared>,
        desc: &GraphicsDesc,
        vert: &CompiledShader,
        frag: &CompiledShader,
    ) -> Result<Self, GpuError> {
        for (s, want) in [(vert, "vertex"), (frag, "fragment")] {
            if s.reflection.stage != want {
                return Err(GpuError::Invalid(format!(
                    "shader {} is a {} shader, not a {want} shader",
                    s.name, s.reflection.stage
                )));
            }
            check_shader(&shared.info, s)?;
        }
        let name = format!("{}+{}", vert.name, frag.name);
        let iface = Interface::new(
            shared,
            &name,
            &[
                (vk::ShaderStageFlags::VERTEX, &vert.reflection),
                (vk::ShaderStageFlags::FRAGMENT, &frag.reflection),
            ],
        )?;
        let dev = &shared.device;
        let render_pass = create_render_pass(dev, desc)?;
        let vcode = pinned_code(shared, vert);
        let fcode = pinned_code(shared, frag);
        let module = |code: &[u32]| {
            // SAFETY: the create info references `code`, alive for the call; the module is
            // destroyed below, right after the pipeline is made (or on failure).
            unsafe {
                dev.create_shader_module(&vk::ShaderModuleCreateInfo::default().code(code), None)
            }
            .vk("vkCreateShaderModule")
        };
        let modules = module(&vcode).and_then(|v| match module(&fcode) {
            Ok(f) => Ok([v, f]),
            Err(e) => {
                // SAFETY: `v` was made above and nothing uses it.
                unsafe { dev.destroy_shader_module(v, None) };
                Err(e)
            }
        });
        let pipeline = modules.and_then(|m| {
            let result = create_pipeline(dev, desc, iface.pipeline_layout, render_pass, m);
            for module in m {
                // SAFETY: a pipeline keeps what it needs of its modules; nothing else uses them.
                unsafe { dev.destroy_shader_module(module, None) };
            }
            result
        });
        let pipeline = match pipeline {
            Ok(p) => p,
            Err(e) => {
                // SAFETY: the render pass was made above and no pipeline uses it.
                unsafe { dev.destroy_render_pass(render_pass, None) };
                return Err(e);
            }
        };
        shared.set_name(pipeline, &desc.name);
        shared.set_name(render_pass, &format!("{} render pass", desc.name));
        Ok(Self {
            desc: desc.clone(),
            iface,
            render_pass,
            pipeline,
            shared: shared.clone(),
        })
    }

    /// Checks `draw` against this pipeline and the device `info`: the viewport within the
    /// device's limits, a vertex buffer exactly where the pipeline has a layout, the index count
    /// within the index buffer, a clear value per colour attachment.
    fn check_draw(&self, info: &DeviceInfo, draw: &Draw<'_>) -> Result<(), GpuError> {
        let name = &self.desc.name;
        let [x, y, w, h] = draw.viewport;
        let [lo, hi] = info.viewport_bounds_range;
        let maxv = info.max_viewport_dimensions;
        if !(w > 0.0 && h > 0.0 && w <= maxv[0] as f32 && h <= maxv[1] as f32)
            || x < lo
            || y < lo
            || x + w > hi
            || y + h > hi
        {
            return Err(GpuError::Invalid(format!(
                "{name}: viewport {x},{y} {w}x{h} outside the device's maxViewportDimensions \
                 {maxv:?} or viewportBoundsRange [{lo}, {hi}]"
            )));
        }
        if draw.vertices.is_some() != self.desc.vertex_layout.is_some() {
            return Err(GpuError::Invalid(format!(
                "{name}: a vertex buffer is needed exactly where the pipeline has a vertex layout"
            )));
        }
        if let Some(ib) = draw.indices {
            if (draw.vertex_count as u64) * 4 > ib.size() {
                return Err(GpuError::Invalid(format!(
                    "{name}: {} indices read past a {}-byte index buffer",
                    draw.vertex_count,
                    ib.size()
                )));
            }
        }
        if draw.clear.len() != self.desc.color_formats.len() {
            return Err(GpuError::Invalid(format!(
                "{name}: {} clear values for {} colour attachments",
                draw.clear.len(),
                self.desc.color_formats.len()
            )));
        }
        Ok(())
    }

    /// The clear values of `draw`'s colour attachments, then the depth attachment's 1.
    fn clear_values(&self, draw: &Draw<'_>) -> Vec<vk::ClearValue> {
        let mut clears: Vec<vk::ClearValue> = draw
            .clear
            .iter()
            .map(|&color| vk::ClearValue { color })
            .collect();
        if self.desc.depth {
            clears.push(vk::ClearValue {
                depth_stencil: vk::ClearDepthStencilValue {
                    depth: 1.0,
                    stencil: 0,
                },
            });
        }
        clears
    }

    /// The description it was made from.
    pub fn desc(&self) -> &GraphicsDesc {
        &self.desc
    }
}

impl Drop for GraphicsPipeline {
    fn drop(&mut self) {
        if self.shared.is_lost() {
            return; // a lost submission may still use them
        }
        // SAFETY: no submission using them is in flight (all are waited on, none lost); the
        // framebuffers made with the render pass may outlive it (Vulkan allows it).
        unsafe {
            self.shared.device.destroy_pipeline(self.pipeline, None);
            self.shared
                .device
                .destroy_render_pass(self.render_pass, None);
        }
    }
}

impl Drop for RenderTarget {
    fn drop(&mut self) {
        if self.shared.is_lost() {
            return;
        }
        // SAFETY: no submission using it is in flight; the images outlive it (fields drop
        // after this).
        unsafe {
            self.shared
                .device
                .destroy_framebuffer(self.framebuffer, None)
        };
    }
}

impl RenderTarget {
    /// Width and height.
    pub fn extent(&self) -> [u32; 2] {
        self.extent
    }
}

impl Gpu {
    /// Compiles both stages of `desc` and makes the pipeline (checked against the device as
    /// compute shaders are, the layout from both stages' reflection).
    pub fn graphics(&self, desc: &GraphicsDesc) -> Result<GraphicsPipeline, GpuError> {
        self.shared.check_alive()?;
        let vert = crate::shader::compile(&self.shaders, &desc.vertex, &desc.defines)?;
        let frag = crate::shader::compile(&self.shaders, &desc.fragment, &desc.defines)?;
        let p = GraphicsPipeline::new(&self.shared, desc, &vert, &frag);
        self.note_loss(&desc.name, p)
    }

    /// Attachments of `extent` for `pipeline` (colour images with `COLOR_ATTACHMENT` usage, the
    /// depth image) and their framebuffer, checked against `maxFramebufferWidth/Height`.
    pub fn render_target(
        &self,
        pipeline: &GraphicsPipeline,
        extent: [u32; 2],
    ) -> Result<RenderTarget, GpuError> {
        let max = self.info().max_framebuffer_size;
        if extent[0] == 0 || extent[1] == 0 || extent[0] > max[0] || extent[1] > max[1] {
            return Err(GpuError::Invalid(format!(
                "render target {}x{}: outside 1..={}x{} (maxFramebufferWidth/Height of {})",
                extent[0],
                extent[1],
                max[0],
                max[1],
                self.info().name
            )));
        }
        let desc = &pipeline.desc;
        let image = |name: String, format, usage| {
            self.create_image(&ImageDesc {
                name,
                dim: ImageDim::D2,
                extent: [extent[0], extent[1], 1],
                format,
                mip_levels: 1,
                usage,
            })
        };
        let colors = desc
            .color_formats
            .iter()
            .enumerate()
            .map(|(i, &f)| {
                image(
                    format!("{} colour {i}", desc.name),
                    f,
                    vk::ImageUsageFlags::COLOR_ATTACHMENT,
                )
            })
            .collect::<Result<Vec<_>, _>>()?;
        let depth = if desc.depth {
            Some(image(
                format!("{} depth", desc.name),
                DEPTH_FORMAT,
                vk::ImageUsageFlags::DEPTH_STENCIL_ATTACHMENT,
            )?)
        } else {
            None
        };
        let views: Vec<vk::ImageView> = colors.iter().chain(&depth).map(|i| i.view).collect();
        // SAFETY: the views are live and match the render pass's attachments in number, format
        // and sample count; the framebuffer is destroyed in Drop before the images.
        let framebuffer = unsafe {
            self.shared.device.create_framebuffer(
                &vk::FramebufferCreateInfo::default()
                    .render_pass(pipeline.render_pass)
                    .attachments(&views)
                    .width(extent[0])
                    .height(extent[1])
                    .layers(1),
                None,
            )
        }
        .vk("vkCreateFramebuffer");
        let framebuffer = self.note_loss(&desc.name, framebuffer)?;
        self.shared
            .set_name(framebuffer, &format!("{} framebuffer", desc.name));
        Ok(RenderTarget {
            colors,
            depth,
            framebuffer,
            extent,
            shared: self.shared.clone(),
        })
    }

    /// Clears `target` (colours to `draw.clear`, depth to 1), draws `draw.vertex_count`
    /// vertices as a triangle list with `pipeline`, and waits. Bindings and push constants are
    /// checked against the reflection, the viewport against `maxViewportDimensions` and
    /// `viewportBoundsRange`. Timed (GPU time in the stats) when
    /// [`timestamps`](Self::timestamps) is on.
    pub fn draw(
        &self,
        pipeline: &GraphicsPipeline,
        target: &RenderTarget,
        draw: &Draw<'_>,
    ) -> Result<SubmitStats, GpuError> {
        self.shared.check_alive()?;
        pipeline.iface.check(draw.bindings, draw.push)?;
        pipeline.check_draw(self.info(), draw)?;
        let clears = pipeline.clear_values(draw);
        let [x, y, w, h] = draw.viewport;
        let area = vk::Rect2D {
            offset: vk::Offset2D { x: 0, y: 0 },
            extent: vk::Extent2D {
                width: target.extent[0],
                height: target.extent[1],
            },
        };
        let viewport = vk::Viewport {
            x,
            y,
            width: w,
            height: h,
            min_depth: 0.0,
            max_depth: 1.0,
        };
        let iface = &pipeline.iface;
        let result = iface.with_set(draw.bindings, |set| {
            self.submit(&pipeline.desc.name, self.timestamps(), |dev, cmd| {
                // SAFETY: pipeline, render pass, framebuffer, layout and set belong to this
                // device and match each other (checked above); push size equals the declared
                // range; the viewport is within the limits; the index count fits the index buffer
                // (checked above) and the caller's indices lie within its vertex buffer
                // (`Draw::indices`).
                unsafe {
                    dev.cmd_begin_render_pass(
                        cmd,
                        &vk::RenderPassBeginInfo::default()
                            .render_pass(pipeline.render_pass)
                            .framebuffer(target.framebuffer)
                            .render_area(area)
                            .clear_values(&clears),
                        vk::SubpassContents::INLINE,
                    );
                    dev.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::GRAPHICS, pipeline.pipeline);
                    dev.cmd_bind_descriptor_sets(
                        cmd,
                        vk::PipelineBindPoint::GRAPHICS,
                        iface.pipeline_layout,
                        0,
                        &[set],
                        &[],
                    );
                    if !draw.push.is_empty() {
                        dev.cmd_push_constants(
                            cmd,
                            iface.pipeline_layout,
                            iface.push_stages,
                            0,
                            draw.push,
                        );
                    }
                    dev.cmd_set_viewport(cmd, 0, &[viewport]);
                    dev.cmd_set_scissor(cmd, 0, &[area]);
                    if let Some(vb) = draw.vertices {
                        dev.cmd_bind_vertex_buffers(cmd, 0, &[vb.raw], &[0]);
                    }
                    match draw.indices {
                        Some(ib) if draw.vertex_count > 0 => {
                            dev.cmd_bind_index_buffer(cmd, ib.raw, 0, vk::IndexType::UINT32);
                            dev.cmd_draw_indexed(cmd, draw.vertex_count, 1, 0, 0, 0);
                        }
                        None if draw.vertex_count > 0 => {
                            dev.cmd_draw(cmd, draw.vertex_count, 1, 0, 0)
                        }
                        _ => {}
                    }
                    dev.cmd_end_render_pass(cmd);
                }
            })
        });
        self.note_loss(&pipeline.desc.name, result)
    }
}
