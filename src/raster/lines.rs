//! Drawing GPU output as line strips with a render pipeline, straight from the positions
//! buffers (no read-back of the vertices), into an offscreen texture read back as an image.

use super::{copy_rgba, texture};
use crate::error::{Error, Result};
use crate::gpu::UniformFrame;
use bytemuck::{Pod, Zeroable};
use wgpu::util::DeviceExt;

/// Uniforms of `shaders/render_lines.wgsl` (`LineUniforms`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub(crate) struct LineUniforms {
    /// World → clip scale.
    pub scale: [f32; 2],
    /// World → clip offset.
    pub offset: [f32; 2],
    /// RGBA colour, linear.
    pub color: [f32; 4],
}

/// The world rectangle (min x, min y, max x, max y) shown in an image of `width × height`, kept
/// at equal aspect with a margin of 5 %; returns the clip-space transform (y up).
pub fn fit_transform(bounds: [f64; 4], width: u32, height: u32) -> ([f32; 2], [f32; 2]) {
    let [x0, y0, x1, y1] = bounds;
    let (w, h) = ((x1 - x0).max(1e-12), (y1 - y0).max(1e-12));
    let aspect = width as f64 / height as f64;
    let s = 1.9 / (w / aspect).max(h);
    let (sx, sy) = (s / aspect, s);
    let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
    (
        [sx as f32, sy as f32],
        [(-cx * sx) as f32, (-cy * sy) as f32],
    )
}

const FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
const SAMPLES: u32 = 4;

/// A render pipeline for line strips, 4× MSAA.
pub struct LineRenderer {
    pipeline: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
}

impl LineRenderer {
    /// Build the pipeline.
    pub fn new(device: &wgpu::Device) -> Self {
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("casteljau lines"),
            source: wgpu::ShaderSource::Wgsl(
                include_str!("../../shaders/render_lines.wgsl").into(),
            ),
        });
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("casteljau lines"),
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
        let pl = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("casteljau lines"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("casteljau lines"),
            layout: Some(&pl),
            vertex: wgpu::VertexState {
                module: &module,
                entry_point: Some("vs_main"),
                compilation_options: Default::default(),
                buffers: &[Some(wgpu::VertexBufferLayout {
                    array_stride: 16,
                    step_mode: wgpu::VertexStepMode::Vertex,
                    attributes: &[wgpu::VertexAttribute {
                        format: wgpu::VertexFormat::Float32x4,
                        offset: 0,
                        shader_location: 0,
                    }],
                })],
            },
            primitive: wgpu::PrimitiveState {
                topology: wgpu::PrimitiveTopology::LineStrip,
                ..Default::default()
            },
            depth_stencil: None,
            multisample: wgpu::MultisampleState {
                count: SAMPLES,
                ..Default::default()
            },
            fragment: Some(wgpu::FragmentState {
                module: &module,
                entry_point: Some("fs_main"),
                compilation_options: Default::default(),
                targets: &[Some(wgpu::ColorTargetState {
                    format: FORMAT,
                    blend: Some(wgpu::BlendState::ALPHA_BLENDING),
                    write_mask: wgpu::ColorWrites::ALL,
                })],
            }),
            multiview_mask: None,
            cache: None,
        });
        Self { pipeline, layout }
    }

    /// Draw every segment of each layer (a tessellation and its colour) as a line strip on a white
    /// background and read the image back (RGBA8, rows top to bottom).
    pub fn draw(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        layers: &[(&UniformFrame, [f32; 4])],
        bounds: [f64; 4],
        width: u32,
        height: u32,
    ) -> Result<image::RgbaImage> {
        let max = device.limits().max_texture_dimension_2d;
        if width == 0 || height == 0 || width > max || height > max {
            return Err(Error::InvalidArgument {
                name: "size",
                reason: format!("{width}×{height} is outside 1..={max} pixels per side"),
            });
        }
        let (scale, offset) = fit_transform(bounds, width, height);
        let size = wgpu::Extent3d {
            width,
            height,
            depth_or_array_layers: 1,
        };
        let attach = wgpu::TextureUsages::RENDER_ATTACHMENT;
        let make =
            |samples, usage| texture(device, "casteljau target", size, FORMAT, samples, usage);
        let msaa = make(SAMPLES, attach);
        let resolved = make(1, attach | wgpu::TextureUsages::COPY_SRC);
        let (mv, rv) = (
            msaa.create_view(&Default::default()),
            resolved.create_view(&Default::default()),
        );
        let binds: Vec<wgpu::BindGroup> = layers
            .iter()
            .map(|(_, color)| {
                let u = LineUniforms {
                    scale,
                    offset,
                    color: *color,
                };
                let buf = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("casteljau line uniforms"),
                    contents: bytemuck::bytes_of(&u),
                    usage: wgpu::BufferUsages::UNIFORM,
                });
                device.create_bind_group(&wgpu::BindGroupDescriptor {
                    label: None,
                    layout: &self.layout,
                    entries: &[wgpu::BindGroupEntry {
                        binding: 0,
                        resource: buf.as_entire_binding(),
                    }],
                })
            })
            .collect();
        let mut encoder = device.create_command_encoder(&Default::default());
        {
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("casteljau lines"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: &mv,
                    depth_slice: None,
                    resolve_target: Some(&rv),
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color::WHITE),
                        store: wgpu::StoreOp::Discard,
                    },
                })],
                depth_stencil_attachment: None,
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            pass.set_pipeline(&self.pipeline);
            for ((tess, _), bind) in layers.iter().zip(&binds) {
                pass.set_bind_group(0, bind, &[]);
                for chunk in tess.chunks() {
                    pass.set_vertex_buffer(0, chunk.positions.slice(..));
                    pass.multi_draw_indirect(chunk.draws, 0, chunk.ranges.len() as u32);
                }
            }
        }
        let (staging, row) = copy_rgba(device, &mut encoder, &resolved);
        queue.submit([encoder.finish()]);
        let data = crate::gpu::util::map_read(device, &staging)?;
        let mut pixels = Vec::with_capacity((width * height * 4) as usize);
        for y in 0..height as usize {
            // Clip space has y up and texture rows go down, which already matches an image.
            let start = y * row as usize;
            pixels.extend_from_slice(&data[start..start + (width * 4) as usize]);
        }
        image::RgbaImage::from_raw(width, height, pixels)
            .ok_or_else(|| Error::Gpu("read-back image has the wrong size".into()))
    }
}
