//! wgpu drawing of the 3D view inside egui: an `egui_wgpu` paint callback.
//!
//! `prepare` renders the scene into an offscreen colour + depth target (4× MSAA, resolved)
//! with egui's command encoder; `paint` blits the result into egui's render pass at the
//! callback rectangle. The offscreen pass owns its depth buffer, so the view works whatever
//! depth setting the host render pass has (eframe's window or egui_kittest's test renderer).

use std::sync::Arc;

use bytemuck::{Pod, Zeroable};
use eframe::egui_wgpu::{self, CallbackResources, CallbackTrait, ScreenDescriptor};
use glam::{Mat4, Vec3};
use wgpu::util::DeviceExt;

/// Offscreen formats and sample count.
const COLOR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
const SAMPLES: u32 = 4;
/// Background of the 3D view (gamma-encoded sRGB, as stored in the offscreen image).
pub const BACKGROUND: [f64; 3] = [0.16, 0.17, 0.20];

#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct MeshVertex {
    pub position: [f32; 3],
    pub normal: [f32; 3],
}

#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct LineVertex {
    pub position: [f32; 3],
    pub color: [f32; 4],
}

#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
struct CameraUniform {
    clip_from_world: [[f32; 4]; 4],
    eye: [f32; 4],
    light_dir: [f32; 4],
    base_color: [f32; 4],
}

/// Geometry of one displayed frame.
pub struct FrameGeometry {
    pub vertices: Vec<MeshVertex>,
    /// Skeleton overlay, drawn on top of the mesh.
    pub overlay: Vec<LineVertex>,
}

/// The scene's static triangle list; `version` changes when a new scene is loaded.
pub struct MeshIndices {
    pub version: u64,
    pub indices: Vec<u32>,
}

/// One paint of the 3D view.
pub struct ViewCallback {
    pub frame: Arc<FrameGeometry>,
    pub indices: Arc<MeshIndices>,
    pub clip_from_world: Mat4,
    pub eye: Vec3,
    /// Size of the view in physical pixels.
    pub size_px: [u32; 2],
}

/// Ground grid on y = 0: lines every `step` metres out to `half_extent`, X axis red, Z axis blue.
pub fn ground_grid(half_extent: f32, step: f32) -> Vec<LineVertex> {
    let n = (half_extent / step).round() as i32;
    let mut out = Vec::new();
    for i in -n..=n {
        let c = i as f32 * step;
        let major = i % 2 == 0;
        let grey = if major { 0.42 } else { 0.3 };
        let (cx, cz) = if i == 0 {
            ([0.8, 0.25, 0.25, 1.0], [0.25, 0.4, 0.85, 1.0])
        } else {
            ([grey, grey, grey, 1.0], [grey, grey, grey, 1.0])
        };
        // Line parallel to X at z = c, and parallel to Z at x = c.
        out.push(LineVertex {
            position: [-half_extent, 0.0, c],
            color: cx,
        });
        out.push(LineVertex {
            position: [half_extent, 0.0, c],
            color: cx,
        });
        out.push(LineVertex {
            position: [c, 0.0, -half_extent],
            color: cz,
        });
        out.push(LineVertex {
            position: [c, 0.0, half_extent],
            color: cz,
        });
    }
    out
}

struct Targets {
    size: [u32; 2],
    msaa_view: wgpu::TextureView,
    resolve_view: wgpu::TextureView,
    depth_view: wgpu::TextureView,
    blit_bind_group: wgpu::BindGroup,
}

/// A vertex/index buffer that grows on demand.
struct GrowBuffer {
    buffer: Option<wgpu::Buffer>,
    usage: wgpu::BufferUsages,
    label: &'static str,
}

impl GrowBuffer {
    fn new(label: &'static str, usage: wgpu::BufferUsages) -> Self {
        Self {
            buffer: None,
            usage: usage | wgpu::BufferUsages::COPY_DST,
            label,
        }
    }

    fn write(&mut self, device: &wgpu::Device, queue: &wgpu::Queue, bytes: &[u8]) {
        if bytes.is_empty() {
            return;
        }
        let needed = bytes.len() as u64;
        let too_small = self.buffer.as_ref().is_none_or(|b| b.size() < needed);
        if too_small {
            self.buffer = Some(device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(self.label),
                size: needed.next_power_of_two().max(256),
                usage: self.usage,
                mapped_at_creation: false,
            }));
        }
        if let Some(b) = &self.buffer {
            queue.write_buffer(b, 0, bytes);
        }
    }
}

/// GPU state of the 3D view, kept in egui-wgpu's `CallbackResources`.
pub struct ViewRenderer {
    mesh_pipeline: wgpu::RenderPipeline,
    grid_pipeline: wgpu::RenderPipeline,
    overlay_pipeline: wgpu::RenderPipeline,
    blit_pipeline: wgpu::RenderPipeline,
    camera_buffer: wgpu::Buffer,
    camera_bind_group: wgpu::BindGroup,
    blit_layout: wgpu::BindGroupLayout,
    sampler: wgpu::Sampler,
    grid: wgpu::Buffer,
    grid_count: u32,
    vertices: GrowBuffer,
    indices: GrowBuffer,
    index_count: u32,
    index_version: Option<u64>,
    overlay: GrowBuffer,
    overlay_count: u32,
    targets: Option<Targets>,
}

impl ViewRenderer {
    /// Pipelines for a host render pass of `target_format` (single-sampled, as egui's).
    pub fn new(device: &wgpu::Device, target_format: wgpu::TextureFormat) -> Self {
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("viewer scene.wgsl"),
            source: wgpu::ShaderSource::Wgsl(include_str!("scene.wgsl").into()),
        });
        let camera_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("viewer camera"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            }],
        });
        let camera_buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("viewer camera"),
            size: std::mem::size_of::<CameraUniform>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let camera_bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("viewer camera"),
            layout: &camera_layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: camera_buffer.as_entire_binding(),
            }],
        });
        let scene_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("viewer scene"),
            bind_group_layouts: &[Some(&camera_layout)],
            immediate_size: 0,
        });

        let mesh_attrs = wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3];
        let line_attrs = wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x4];
        let depth = |write: bool, compare: wgpu::CompareFunction| wgpu::DepthStencilState {
            format: DEPTH_FORMAT,
            depth_write_enabled: Some(write),
            depth_compare: Some(compare),
            stencil: wgpu::StencilState::default(),
            bias: wgpu::DepthBiasState::default(),
        };
        let scene_pipeline = |label: &str,
                              vs: &str,
                              fs: &str,
                              stride: usize,
                              attrs: &[wgpu::VertexAttribute],
                              topology: wgpu::PrimitiveTopology,
                              depth_state: wgpu::DepthStencilState| {
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(label),
                layout: Some(&scene_layout),
                vertex: wgpu::VertexState {
                    module: &module,
                    entry_point: Some(vs),
                    compilation_options: Default::default(),
                    buffers: &[Some(wgpu::VertexBufferLayout {
                        array_stride: stride as u64,
                        step_mode: wgpu::VertexStepMode::Vertex,
                        attributes: attrs,
                    })],
                },
                fragment: Some(wgpu::FragmentState {
                    module: &module,
                    entry_point: Some(fs),
                    compilation_options: Default::default(),
                    targets: &[Some(wgpu::ColorTargetState {
                        format: COLOR_FORMAT,
                        blend: Some(wgpu::BlendState::ALPHA_BLENDING),
                        write_mask: wgpu::ColorWrites::ALL,
                    })],
                }),
                primitive: wgpu::PrimitiveState {
                    topology,
                    cull_mode: None,
                    ..Default::default()
                },
                depth_stencil: Some(depth_state),
                multisample: wgpu::MultisampleState {
                    count: SAMPLES,
                    ..Default::default()
                },
                multiview_mask: None,
                cache: None,
            })
        };
        let mesh_pipeline = scene_pipeline(
            "viewer mesh",
            "vs_mesh",
            "fs_mesh",
            std::mem::size_of::<MeshVertex>(),
            &mesh_attrs,
            wgpu::PrimitiveTopology::TriangleList,
            depth(true, wgpu::CompareFunction::Less),
        );
        let grid_pipeline = scene_pipeline(
            "viewer grid",
            "vs_line",
            "fs_line",
            std::mem::size_of::<LineVertex>(),
            &line_attrs,
            wgpu::PrimitiveTopology::LineList,
            depth(true, wgpu::CompareFunction::LessEqual),
        );
        let overlay_pipeline = scene_pipeline(
            "viewer skeleton overlay",
            "vs_line",
            "fs_line",
            std::mem::size_of::<LineVertex>(),
            &line_attrs,
            wgpu::PrimitiveTopology::LineList,
            depth(false, wgpu::CompareFunction::Always),
        );

        let blit_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("viewer blit"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Float { filterable: true },
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
                    count: None,
                },
            ],
        });
        let blit_pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("viewer blit"),
            bind_group_layouts: &[Some(&blit_layout)],
            immediate_size: 0,
        });
        // The offscreen image holds gamma-encoded values; an sRGB host target expects linear.
        let blit_fs = if target_format.is_srgb() {
            "fs_blit_linear_target"
        } else {
            "fs_blit_gamma_target"
        };
        let blit_pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("viewer blit"),
            layout: Some(&blit_pipeline_layout),
            vertex: wgpu::VertexState {
                module: &module,
                entry_point: Some("vs_blit"),
                compilation_options: Default::default(),
                buffers: &[],
            },
            fragment: Some(wgpu::FragmentState {
                module: &module,
                entry_point: Some(blit_fs),
                compilation_options: Default::default(),
                targets: &[Some(wgpu::ColorTargetState {
                    format: target_format,
                    blend: None,
                    write_mask: wgpu::ColorWrites::ALL,
                })],
            }),
            primitive: wgpu::PrimitiveState::default(),
            depth_stencil: None,
            multisample: wgpu::MultisampleState::default(),
            multiview_mask: None,
            cache: None,
        });
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("viewer blit"),
            mag_filter: wgpu::FilterMode::Nearest,
            min_filter: wgpu::FilterMode::Nearest,
            ..Default::default()
        });
        let grid_lines = ground_grid(5.0, 0.5);
        let grid = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("viewer grid"),
            contents: bytemuck::cast_slice(&grid_lines),
            usage: wgpu::BufferUsages::VERTEX,
        });
        Self {
            mesh_pipeline,
            grid_pipeline,
            overlay_pipeline,
            blit_pipeline,
            camera_buffer,
            camera_bind_group,
            blit_layout,
            sampler,
            grid,
            grid_count: grid_lines.len() as u32,
            vertices: GrowBuffer::new("viewer vertices", wgpu::BufferUsages::VERTEX),
            indices: GrowBuffer::new("viewer indices", wgpu::BufferUsages::INDEX),
            index_count: 0,
            index_version: None,
            overlay: GrowBuffer::new("viewer overlay", wgpu::BufferUsages::VERTEX),
            overlay_count: 0,
            targets: None,
        }
    }

    /// Installs the renderer into an egui-wgpu render state (eframe or egui_kittest).
    pub fn install(render_state: &egui_wgpu::RenderState) {
        let renderer = Self::new(&render_state.device, render_state.target_format);
        render_state
            .renderer
            .write()
            .callback_resources
            .insert(renderer);
    }

    fn ensure_targets(&mut self, device: &wgpu::Device, size: [u32; 2]) {
        if self.targets.as_ref().is_some_and(|t| t.size == size) {
            return;
        }
        let extent = wgpu::Extent3d {
            width: size[0],
            height: size[1],
            depth_or_array_layers: 1,
        };
        let texture = |label, format, samples, usage| {
            device
                .create_texture(&wgpu::TextureDescriptor {
                    label: Some(label),
                    size: extent,
                    mip_level_count: 1,
                    sample_count: samples,
                    dimension: wgpu::TextureDimension::D2,
                    format,
                    usage,
                    view_formats: &[],
                })
                .create_view(&wgpu::TextureViewDescriptor::default())
        };
        let msaa_view = texture(
            "viewer colour (msaa)",
            COLOR_FORMAT,
            SAMPLES,
            wgpu::TextureUsages::RENDER_ATTACHMENT,
        );
        let resolve_view = texture(
            "viewer colour",
            COLOR_FORMAT,
            1,
            wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
        );
        let depth_view = texture(
            "viewer depth",
            DEPTH_FORMAT,
            SAMPLES,
            wgpu::TextureUsages::RENDER_ATTACHMENT,
        );
        let blit_bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("viewer blit"),
            layout: &self.blit_layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: wgpu::BindingResource::TextureView(&resolve_view),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::Sampler(&self.sampler),
                },
            ],
        });
        self.targets = Some(Targets {
            size,
            msaa_view,
            resolve_view,
            depth_view,
            blit_bind_group,
        });
    }

    fn draw_offscreen(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        cb: &ViewCallback,
    ) {
        let [w, h] = cb.size_px;
        if w == 0 || h == 0 {
            return;
        }
        let max = device.limits().max_texture_dimension_2d;
        let size = [w.min(max), h.min(max)];
        self.ensure_targets(device, size);

        let camera = CameraUniform {
            clip_from_world: cb.clip_from_world.to_cols_array_2d(),
            eye: cb.eye.extend(1.0).to_array(),
            light_dir: Vec3::new(0.4, 0.9, 0.6).normalize().extend(0.0).to_array(),
            base_color: [0.78, 0.62, 0.50, 1.0],
        };
        queue.write_buffer(&self.camera_buffer, 0, bytemuck::bytes_of(&camera));
        self.vertices
            .write(device, queue, bytemuck::cast_slice(&cb.frame.vertices));
        if self.index_version != Some(cb.indices.version) {
            self.indices
                .write(device, queue, bytemuck::cast_slice(&cb.indices.indices));
            self.index_count = cb.indices.indices.len() as u32;
            self.index_version = Some(cb.indices.version);
        }
        self.overlay
            .write(device, queue, bytemuck::cast_slice(&cb.frame.overlay));
        self.overlay_count = cb.frame.overlay.len() as u32;

        let Some(targets) = &self.targets else {
            return;
        };
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("viewer 3D"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: &targets.msaa_view,
                resolve_target: Some(&targets.resolve_view),
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color {
                        r: BACKGROUND[0],
                        g: BACKGROUND[1],
                        b: BACKGROUND[2],
                        a: 1.0,
                    }),
                    store: wgpu::StoreOp::Discard,
                },
                depth_slice: None,
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &targets.depth_view,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(1.0),
                    store: wgpu::StoreOp::Discard,
                }),
                stencil_ops: None,
            }),
            ..Default::default()
        });
        pass.set_bind_group(0, &self.camera_bind_group, &[]);

        pass.set_pipeline(&self.grid_pipeline);
        pass.set_vertex_buffer(0, self.grid.slice(..));
        pass.draw(0..self.grid_count, 0..1);

        let vertex_count = cb.frame.vertices.len();
        if let (Some(vb), Some(ib)) = (&self.vertices.buffer, &self.indices.buffer)
            && vertex_count > 0
            && self.index_count > 0
        {
            pass.set_pipeline(&self.mesh_pipeline);
            pass.set_vertex_buffer(0, vb.slice(..));
            pass.set_index_buffer(ib.slice(..), wgpu::IndexFormat::Uint32);
            pass.draw_indexed(0..self.index_count, 0, 0..1);
        }

        if let Some(ob) = &self.overlay.buffer
            && self.overlay_count > 0
        {
            pass.set_pipeline(&self.overlay_pipeline);
            pass.set_vertex_buffer(0, ob.slice(..));
            pass.draw(0..self.overlay_count, 0..1);
        }
    }
}

impl CallbackTrait for ViewCallback {
    fn prepare(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        _screen: &ScreenDescriptor,
        egui_encoder: &mut wgpu::CommandEncoder,
        resources: &mut CallbackResources,
    ) -> Vec<wgpu::CommandBuffer> {
        if let Some(renderer) = resources.get_mut::<ViewRenderer>() {
            renderer.draw_offscreen(device, queue, egui_encoder, self);
        }
        Vec::new()
    }

    fn paint(
        &self,
        _info: egui::PaintCallbackInfo,
        render_pass: &mut wgpu::RenderPass<'static>,
        resources: &CallbackResources,
    ) {
        let Some(renderer) = resources.get::<ViewRenderer>() else {
            return;
        };
        let Some(targets) = &renderer.targets else {
            return;
        };
        render_pass.set_pipeline(&renderer.blit_pipeline);
        render_pass.set_bind_group(0, &targets.blit_bind_group, &[]);
        render_pass.draw(0..3, 0..1);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_has_two_lines_per_step_and_lies_on_the_ground() {
        let g = ground_grid(5.0, 0.5);
        // 21 positions per direction, 2 directions, 2 vertices per line.
        assert_eq!(g.len(), 21 * 2 * 2);
        assert!(g.iter().all(|v| v.position[1] == 0.0));
        assert!(
            g.iter()
                .all(|v| v.position[0].abs() <= 5.0 && v.position[2].abs() <= 5.0)
        );
    }
}
