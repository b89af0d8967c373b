//! A renderer's loop through the public API: 10 000 animated cubics flattened every frame, both
//! uniformly (32 vertices each) and adaptively (tolerance 0.25 px), drawn from the engines' own
//! vertex buffers with `multi_draw_indirect` into an offscreen texture. Buffers live in two
//! caller-owned frames and are reused, so after one period of the animation no GPU object is
//! created; the loop prints per-frame CPU time, GPU time (timestamps where the adapter has them)
//! and the objects created after warm-up, and fails if that is not 0.
//!
//! `cargo run --release --example renderer_loop -- [--frames 300] [--curves 10000] [--png out.png]`

use casteljau::gpu::UniformFrame;
use casteljau::gpu::{
    AdaptiveEngine, AdaptiveFrame, GpuContext, GpuTimer, PackedCurve, UniformEngine,
};
use casteljau::tolerance::FlattenOptions;
use casteljau::{wgpu, Request};
use std::time::Instant;
use wgpu::util::DeviceExt;

/// Frames per period of the animation (and of the warm-up).
const PERIOD: usize = 60;
const SIZE: u32 = 1024;
const FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;

struct Args {
    frames: usize,
    curves: usize,
    png: Option<String>,
}

fn args() -> Result<Args, String> {
    let mut a = Args {
        frames: 300,
        curves: 10_000,
        png: None,
    };
    let mut it = std::env::args().skip(1);
    while let Some(flag) = it.next() {
        let mut value = || it.next().ok_or(format!("{flag} needs a value"));
        match flag.as_str() {
            "--frames" => a.frames = value()?.parse().map_err(|e| format!("--frames: {e}"))?,
            "--curves" => a.curves = value()?.parse().map_err(|e| format!("--curves: {e}"))?,
            "--png" => a.png = Some(value()?),
            other => return Err(format!("unknown argument {other:?}")),
        }
    }
    if a.frames <= PERIOD || a.curves == 0 {
        return Err(format!(
            "need more than {PERIOD} frames and at least 1 curve"
        ));
    }
    Ok(a)
}

/// The curves at `frame`: a square grid of cubics in a 1000 × 1000 world, bent by a wave that
/// repeats every [`PERIOD`] frames.
fn animate(curves: &mut Vec<PackedCurve>, count: usize, frame: usize) {
    curves.clear();
    let phase = std::f32::consts::TAU * (frame % PERIOD) as f32 / PERIOD as f32;
    let cols = (count as f64).sqrt().ceil() as usize;
    let cell = 1000.0 / cols as f32;
    for i in 0..count {
        let (x, y) = ((i % cols) as f32 * cell, (i / cols % cols) as f32 * cell);
        let bend = 0.45 * cell * (phase + i as f32 * 0.05).sin();
        curves.push(PackedCurve::cubic(
            [x + 0.05 * cell, y + 0.5 * cell],
            [x + 0.35 * cell, y + 0.5 * cell + bend],
            [x + 0.65 * cell, y + 0.5 * cell - bend],
            [x + 0.95 * cell, y + 0.5 * cell],
        ));
    }
}

/// `LineUniforms` of `shaders/render_lines.wgsl`: world → clip scale and offset, colour.
fn line_uniforms(x0: f32, color: [f32; 4]) -> [f32; 8] {
    // World x ∈ [0, 1000] → clip [x0, x0 + 1]; y ∈ [0, 1000] → [1, −1] (rows go down).
    let s = 1.0 / 1000.0;
    [s, -2.0 * s, x0, 1.0, color[0], color[1], color[2], color[3]]
}

fn median_p95(mut v: Vec<f64>) -> (f64, f64) {
    v.sort_by(f64::total_cmp);
    let at = |q: f64| v[((v.len() - 1) as f64 * q).round() as usize];
    (at(0.5), at(0.95))
}

/// The renderer's own line pipeline (`shaders/render_lines.wgsl`) into an offscreen target,
/// and one uniform bind group per layer: all created once.
struct Lines {
    target: wgpu::Texture,
    view: wgpu::TextureView,
    pipeline: wgpu::RenderPipeline,
    /// Uniform on the left half in blue, adaptive on the right half in red.
    layers: [wgpu::BindGroup; 2],
}

impl Lines {
    fn new(device: &wgpu::Device) -> Self {
        let target = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("renderer target"),
            size: wgpu::Extent3d {
                width: SIZE,
                height: SIZE,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        });
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("line uniforms"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX | wgpu::ShaderStages::FRAGMENT,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            }],
        });
        let layer = |x0, color| {
            let buf = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("line uniforms"),
                contents: bytemuck::cast_slice(&line_uniforms(x0, color)),
                usage: wgpu::BufferUsages::UNIFORM,
            });
            device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("line uniforms"),
                layout: &layout,
                entries: &[wgpu::BindGroupEntry {
                    binding: 0,
                    resource: buf.as_entire_binding(),
                }],
            })
        };
        let layers = [
            layer(-1.0, [0.1, 0.2, 0.7, 1.0]),
            layer(0.0, [0.8, 0.1, 0.1, 1.0]),
        ];
        Self {
            view: target.create_view(&Default::default()),
            pipeline: line_pipeline(device, &layout),
            target,
            layers,
        }
    }

    /// Draw both frames' chunks straight from the engines' buffers, one
    /// `multi_draw_indirect` per chunk.
    fn draw(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        uniform: &UniformFrame,
        adaptive: &AdaptiveFrame,
    ) {
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("curves"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: &self.view,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color::WHITE),
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: None,
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, &self.layers[0], &[]);
        for chunk in uniform.chunks() {
            pass.set_vertex_buffer(0, chunk.positions.slice(..));
            pass.multi_draw_indirect(chunk.draws, 0, chunk.ranges.len() as u32);
        }
        pass.set_bind_group(0, &self.layers[1], &[]);
        for chunk in adaptive.chunks() {
            pass.set_vertex_buffer(0, chunk.positions.slice(..));
            pass.multi_draw_indirect(chunk.draws, 0, chunk.pieces.len() as u32);
        }
    }
}

/// Line strips of `vec4<f32>` positions (the engines' output layout).
fn line_pipeline(device: &wgpu::Device, layout: &wgpu::BindGroupLayout) -> wgpu::RenderPipeline {
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("render_lines"),
        source: wgpu::ShaderSource::Wgsl(include_str!("../shaders/render_lines.wgsl").into()),
    });
    let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some("lines"),
        bind_group_layouts: &[Some(layout)],
        immediate_size: 0,
    });
    device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some("lines"),
        layout: Some(&pipeline_layout),
        vertex: wgpu::VertexState {
            module: &module,
            entry_point: Some("vs_main"),
            compilation_options: Default::default(),
            buffers: &[Some(wgpu::VertexBufferLayout {
                array_stride: 16,
                step_mode: wgpu::VertexStepMode::Vertex,
                attributes: &wgpu::vertex_attr_array![0 => Float32x4],
            })],
        },
        primitive: wgpu::PrimitiveState {
            topology: wgpu::PrimitiveTopology::LineStrip,
            ..Default::default()
        },
        depth_stencil: None,
        multisample: Default::default(),
        fragment: Some(wgpu::FragmentState {
            module: &module,
            entry_point: Some("fs_main"),
            compilation_options: Default::default(),
            targets: &[Some(FORMAT.into())],
        }),
        multiview_mask: None,
        cache: None,
    })
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args = args()?;
    // Stands in for the renderer's own device and queue.
    let ctx = GpuContext::headless()?;
    let (device, queue) = (&ctx.device, &ctx.queue);
    let uniform = UniformEngine::new(device)?;
    let adaptive = AdaptiveEngine::new(device)?;
    let timer = GpuTimer::new(device, queue);
    let lines = Lines::new(device);
    let request = Request::uniform(32);
    let options = FlattenOptions::tolerance(0.25);
    let mut uniform_frame = UniformFrame::new();
    let mut adaptive_frame = AdaptiveFrame::for_drawing();
    let mut curves = Vec::with_capacity(args.curves);
    let (mut cpu_ms, mut gpu_ms) = (Vec::new(), Vec::new());
    let mut warm = None;
    println!(
        "adapter: {}; {} curves, {} frames ({PERIOD} of warm-up)",
        ctx.describe(),
        args.curves,
        args.frames
    );
    for frame in 0..args.frames {
        if frame == PERIOD {
            warm = Some((uniform.stats(), adaptive.stats()));
        }
        let start = Instant::now();
        animate(&mut curves, args.curves, frame);
        uniform.prepare(device, queue, &mut uniform_frame, &curves, &request)?;
        adaptive.prepare(device, queue, &mut adaptive_frame, &curves, &options)?;
        let mut encoder = device.create_command_encoder(&Default::default());
        if let Some(t) = &timer {
            t.begin(&mut encoder);
        }
        uniform.record(&mut encoder, &uniform_frame);
        adaptive.record(&mut encoder, &adaptive_frame);
        lines.draw(&mut encoder, &uniform_frame, &adaptive_frame);
        if let Some(t) = &timer {
            t.end(&mut encoder);
        }
        queue.submit([encoder.finish()]);
        let cpu = start.elapsed().as_secs_f64();
        device.poll(wgpu::PollType::wait_indefinitely())?;
        let gpu = timer.as_ref().map(|t| t.seconds(device)).transpose()?;
        if frame >= PERIOD {
            cpu_ms.push(cpu * 1e3);
            gpu_ms.extend(gpu.map(|g| g * 1e3));
        }
        if frame % PERIOD == 0 || frame + 1 == args.frames {
            let g = gpu.map_or("–".to_string(), |g| format!("{:.2}", g * 1e3));
            println!("frame {frame:>4}: CPU {:.2} ms, GPU {g} ms", cpu * 1e3);
        }
    }
    let (u0, a0) = warm.expect("more frames than the warm-up");
    let (u, a) = (uniform.stats() - u0, adaptive.stats() - a0);
    let (cm, cp) = median_p95(cpu_ms);
    println!("after warm-up, per frame: CPU (animate + prepare + record + submit) median {cm:.2} ms, p95 {cp:.2} ms");
    if gpu_ms.is_empty() {
        println!("after warm-up, per frame: GPU time unavailable (no timestamp queries)");
    } else {
        let (gm, gp) = median_p95(gpu_ms);
        println!("after warm-up, per frame: GPU (uniform + adaptive + draw) median {gm:.2} ms, p95 {gp:.2} ms");
    }
    println!(
        "GPU objects created after warm-up: {} (uniform engine {u:?}; adaptive engine {a:?})",
        u.total() + a.total()
    );
    if let Some(path) = &args.png {
        save_png(device, queue, &lines.target, path)?;
        println!("wrote {path}");
    }
    if u.total() + a.total() != 0 {
        return Err("warm frames created GPU objects".into());
    }
    Ok(())
}

/// Read the target back and save it (once, after the loop).
fn save_png(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    target: &wgpu::Texture,
    path: &str,
) -> Result<(), Box<dyn std::error::Error>> {
    let row = SIZE * 4;
    let staging = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("read-back"),
        size: u64::from(row * SIZE),
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    let mut encoder = device.create_command_encoder(&Default::default());
    encoder.copy_texture_to_buffer(
        target.as_image_copy(),
        wgpu::TexelCopyBufferInfo {
            buffer: &staging,
            layout: wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(row),
                rows_per_image: Some(SIZE),
            },
        },
        target.size(),
    );
    queue.submit([encoder.finish()]);
    staging.slice(..).map_async(wgpu::MapMode::Read, |_| {});
    device.poll(wgpu::PollType::wait_indefinitely())?;
    let bytes = staging.slice(..).get_mapped_range()?.to_vec();
    let img = image::RgbaImage::from_raw(SIZE, SIZE, bytes).ok_or("image size")?;
    img.save(path)?;
    Ok(())
}
