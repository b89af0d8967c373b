//! The GPU fill: adaptive tessellation kept in its vertex buffer, then stencil-then-cover with
//! MSAA (`shaders/fill_paths.wgsl`).

use super::outline::path_error;
use super::{
    background, copy_rgba, flatten_options, texture, to_image, Drawing, FillRule, RasterOptions,
};
use crate::error::{Error, Result};
use crate::gpu::batch::dispatch_size;
use crate::gpu::layout::ScanParams;
use crate::gpu::{util, AdaptiveEngine, AdaptiveFrame, DrawArgs, GpuContext, Kernel};
use crate::gpu::{StrokeEngine, StrokeFrame};
use crate::stroke::{StrokeStyle, Subpath};
use crate::Curve;
use bytemuck::{Pod, Zeroable};
use glam::DVec2;
use wgpu::util::DeviceExt;

/// Pixel → clip transform of the fill shader. WGSL twin: `View` in `shaders/fill_paths.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub(crate) struct View {
    /// Scale.
    pub scale: [f32; 2],
    /// Offset.
    pub offset: [f32; 2],
}

/// Per-path uniform of the fill shader. WGSL twin: `PathUniform` in `shaders/fill_paths.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub(crate) struct PathUniform {
    /// Straight RGBA.
    pub color: [f32; 4],
    /// Bounding box (min x, min y, max x, max y) in pixels.
    pub bounds: [f32; 4],
    /// The fan's common vertex.
    pub anchor: [f32; 2],
    /// Padding.
    pub _pad: [f32; 2],
}

/// Pipelines of the GPU fill on one device.
pub struct PathRenderer {
    /// The GPU strokes, and the adaptive engine that fills share with them.
    strokes: StrokeEngine,
    fan_layout: wgpu::BindGroupLayout,
    fan_args: wgpu::ComputePipeline,
    group0: wgpu::BindGroupLayout,
    group1: wgpu::BindGroupLayout,
    /// [non-zero, even-odd] × [fan, cover], then the stroke triangles, per MSAA count (1 and 4).
    pipelines: Vec<(u32, [[wgpu::RenderPipeline; 2]; 2], wgpu::RenderPipeline)>,
    uniform_align: u64,
    max_dim: u32,
}

const STENCIL: wgpu::TextureFormat = wgpu::TextureFormat::Depth24PlusStencil8;
const COLOR: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
/// Bytes of one [`PathUniform`].
const PATH_UNIFORM: u64 = std::mem::size_of::<PathUniform>() as u64;

fn stencil_face(
    compare: wgpu::CompareFunction,
    pass: wgpu::StencilOperation,
    fail: wgpu::StencilOperation,
) -> wgpu::StencilFaceState {
    wgpu::StencilFaceState {
        compare,
        fail_op: fail,
        depth_fail_op: wgpu::StencilOperation::Keep,
        pass_op: pass,
    }
}

/// The stencil state of a stroke's triangles: every covering triangle counts, saturating (their
/// union is the stroke; a wrapping count could return to 0 under 256 overlaps).
fn stroke_stencil() -> wgpu::StencilState {
    use wgpu::{CompareFunction as C, StencilOperation as S};
    let f = stencil_face(C::Always, S::IncrementClamp, S::Keep);
    wgpu::StencilState {
        front: f,
        back: f,
        read_mask: 0xff,
        write_mask: 0xff,
    }
}

/// The stencil state of the fan pass (winding into the stencil) or the cover pass (paint where
/// the rule says inside, and clear).
fn stencil_state(rule: FillRule, cover: bool) -> wgpu::StencilState {
    use wgpu::{CompareFunction as C, StencilOperation as S};
    let (front, back, read_mask) = match (cover, rule) {
        (false, FillRule::NonZero) => (
            stencil_face(C::Always, S::IncrementWrap, S::Keep),
            stencil_face(C::Always, S::DecrementWrap, S::Keep),
            0xff,
        ),
        (false, FillRule::EvenOdd) => {
            let f = stencil_face(C::Always, S::Invert, S::Keep);
            (f, f, 0xff)
        }
        (true, rule) => {
            let f = stencil_face(C::NotEqual, S::Zero, S::Zero);
            (
                f,
                f,
                if rule == FillRule::EvenOdd {
                    0x01
                } else {
                    0xff
                },
            )
        }
    };
    wgpu::StencilState {
        front,
        back,
        read_mask,
        write_mask: 0xff,
    }
}

/// The passes of `shaders/fill_paths.wgsl`.
#[derive(Clone, Copy, PartialEq)]
enum Pass {
    /// A path's fans into the stencil.
    Fan,
    /// A stroke's triangles into the stencil.
    Triangles,
    /// The bounding box, painted where the stencil says inside.
    Cover,
}

/// One render pipeline of `shaders/fill_paths.wgsl`.
fn fill_pipeline(
    device: &wgpu::Device,
    layout: &wgpu::PipelineLayout,
    module: &wgpu::ShaderModule,
    msaa: u32,
    rule: FillRule,
    pass: Pass,
) -> wgpu::RenderPipeline {
    let cover = pass == Pass::Cover;
    let (label, vs, fs) = match pass {
        Pass::Cover => ("casteljau cover", "cover", "paint"),
        Pass::Fan => ("casteljau fan", "fan", "stencil_only"),
        Pass::Triangles => ("casteljau stroke", "triangles", "stencil_only"),
    };
    device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some(label),
        layout: Some(layout),
        vertex: wgpu::VertexState {
            module,
            entry_point: Some(vs),
            compilation_options: Default::default(),
            buffers: &[],
        },
        primitive: wgpu::PrimitiveState::default(),
        depth_stencil: Some(wgpu::DepthStencilState {
            format: STENCIL,
            depth_write_enabled: Some(false),
            depth_compare: Some(wgpu::CompareFunction::Always),
            stencil: match pass {
                Pass::Triangles => stroke_stencil(),
                _ => stencil_state(rule, cover),
            },
            bias: Default::default(),
        }),
        multisample: wgpu::MultisampleState {
            count: msaa,
            ..Default::default()
        },
        fragment: Some(wgpu::FragmentState {
            module,
            entry_point: Some(fs),
            compilation_options: Default::default(),
            targets: &[Some(wgpu::ColorTargetState {
                format: COLOR,
                blend: Some(wgpu::BlendState::PREMULTIPLIED_ALPHA_BLENDING),
                write_mask: match cover {
                    true => wgpu::ColorWrites::ALL,
                    false => wgpu::ColorWrites::empty(),
                },
            })],
        }),
        multiview_mask: None,
        cache: None,
    })
}

/// The render targets of one image: resolved colour (read back), MSAA colour, stencil.
struct Targets {
    resolved: wgpu::Texture,
    resolved_view: wgpu::TextureView,
    color_view: Option<wgpu::TextureView>,
    stencil_view: wgpu::TextureView,
}

impl Targets {
    fn new(device: &wgpu::Device, width: u32, height: u32, msaa: u32) -> Self {
        let size = wgpu::Extent3d {
            width,
            height,
            depth_or_array_layers: 1,
        };
        let target = wgpu::TextureUsages::RENDER_ATTACHMENT;
        let copy = target | wgpu::TextureUsages::COPY_SRC;
        let make =
            |label, format, samples, usage| texture(device, label, size, format, samples, usage);
        let resolved = make("casteljau fill resolved", COLOR, 1, copy);
        let color = (msaa > 1).then(|| make("casteljau fill msaa", COLOR, msaa, target));
        let stencil = make("casteljau fill stencil", STENCIL, msaa, target);
        let view = |t: &wgpu::Texture| t.create_view(&Default::default());
        Self {
            resolved_view: view(&resolved),
            color_view: color.as_ref().map(view),
            stencil_view: view(&stencil),
            resolved,
        }
    }

    /// The fill pass: clear to `bg`, stencil cleared, MSAA resolved into `resolved`.
    fn pass<'e>(
        &self,
        encoder: &'e mut wgpu::CommandEncoder,
        bg: [f64; 4],
    ) -> wgpu::RenderPass<'e> {
        let clear = |store| wgpu::Operations {
            load: wgpu::LoadOp::Clear(0),
            store,
        };
        encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("casteljau fill"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: self.color_view.as_ref().unwrap_or(&self.resolved_view),
                depth_slice: None,
                resolve_target: self.color_view.as_ref().map(|_| &self.resolved_view),
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color {
                        r: bg[0],
                        g: bg[1],
                        b: bg[2],
                        a: bg[3],
                    }),
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &self.stencil_view,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(1.0),
                    store: wgpu::StoreOp::Discard,
                }),
                stencil_ops: Some(clear(wgpu::StoreOp::Discard)),
            }),
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        })
    }
}

/// The bounding box (with a pixel of margin) and the fan anchor of each path.
fn path_uniform(p: &super::FillPath) -> PathUniform {
    let pts = p
        .contours
        .iter()
        .flatten()
        .flat_map(|s| s.control_points())
        .map(|q| q.truncate());
    let (lo, hi) = pts.fold(
        (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY)),
        |(lo, hi), q| (lo.min(q), hi.max(q)),
    );
    let anchor = p
        .contours
        .first()
        .and_then(|c| c.first())
        .map_or(DVec2::ZERO, |s| s.eval(s.interval().0).truncate());
    PathUniform {
        color: p.color.map(|c| c as f32),
        bounds: [
            (lo.x - 1.0) as f32,
            (lo.y - 1.0) as f32,
            (hi.x + 1.0) as f32,
            (hi.y + 1.0) as f32,
        ],
        anchor: [anchor.x as f32, anchor.y as f32],
        _pad: [0.0; 2],
    }
}

/// Whether the GPU expands a stroke: under a similarity transform (stroking in pixels is then
/// stroking in user space).
fn gpu_stroke(s: &super::outline::Stroke) -> bool {
    s.similarity_scale().is_some()
}

/// The cover box of a stroke in pixels: its centreline's control points, grown by the farthest a
/// miter, square cap or round join reaches (r·max(miter limit, √2)), and a pixel.
fn stroke_uniform(p: &super::FillPath, subpaths: &[Subpath], style: &StrokeStyle) -> PathUniform {
    let (lo, hi) = subpaths
        .iter()
        .flat_map(|s| s.segments.iter().flat_map(|g| g.control_points()))
        .map(|q| q.truncate())
        .fold(
            (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY)),
            |(lo, hi), q| (lo.min(q), hi.max(q)),
        );
    let grow = 0.5 * style.width * style.miter_limit.max(std::f64::consts::SQRT_2) + 1.0;
    PathUniform {
        color: p.color.map(|c| c as f32),
        bounds: [
            (lo.x - grow) as f32,
            (lo.y - grow) as f32,
            (hi.x + grow) as f32,
            (hi.y + grow) as f32,
        ],
        anchor: [0.0; 2],
        _pad: [0.0; 2],
    }
}

/// The path that holds segment `index` of `drawing.segments()`.
fn path_of_segment(drawing: &Drawing, index: usize) -> Option<&super::FillPath> {
    let mut first = 0;
    drawing.paths.iter().find(|p| {
        let count: usize = p.contours.iter().map(Vec::len).sum();
        first += count;
        index < first
    })
}

/// Average `ss` × `ss` sub-pixels of the read-back rows (premultiplied) into pixels.
fn downsample(data: &[u8], row: usize, width: u32, height: u32, ss: u32) -> Vec<[f32; 4]> {
    let (w, h, ss) = (width as usize, height as usize, ss as usize);
    let mut px = vec![[0f32; 4]; w * h];
    let norm = 1.0 / (255.0 * (ss * ss) as f32);
    for y in 0..h * ss {
        let line = &data[y * row..];
        for x in 0..w * ss {
            let p = &mut px[(y / ss) * w + x / ss];
            for c in 0..4 {
                p[c] += f32::from(line[x * 4 + c]) * norm;
            }
        }
    }
    px
}

impl PathRenderer {
    /// Build the pipelines on `device`.
    pub fn new(device: &wgpu::Device) -> Result<Self> {
        let strokes = StrokeEngine::new(device)?;
        util::scoped(device, || {
            let adaptive = strokes.adaptive();
            let fan_layout = util::compute_layout(device, "casteljau fan args", &[true, false]);
            let fan_args = util::compute_pipeline(
                adaptive.counters(),
                device,
                Kernel::FanArgs,
                crate::gpu::shaders::source(Kernel::FanArgs),
                &[&fan_layout],
            );
            let vf = wgpu::ShaderStages::VERTEX | wgpu::ShaderStages::FRAGMENT;
            let uniform = wgpu::BufferBindingType::Uniform;
            let storage = wgpu::BufferBindingType::Storage { read_only: true };
            let group0 = util::layout(
                device,
                "casteljau fill view",
                &[
                    util::entry(0, vf, uniform, false),
                    util::entry(1, wgpu::ShaderStages::VERTEX, storage, false),
                ],
            );
            let group1 = util::layout(
                device,
                "casteljau fill path",
                &[util::entry(0, vf, uniform, true)],
            );
            let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: Some("casteljau fill"),
                bind_group_layouts: &[Some(&group0), Some(&group1)],
                immediate_size: 0,
            });
            let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some("fill_paths"),
                source: wgpu::ShaderSource::Wgsl(crate::gpu::shaders::FILL_PATHS.into()),
            });
            let make = |m, rule| {
                [Pass::Fan, Pass::Cover]
                    .map(|pass| fill_pipeline(device, &layout, &module, m, rule, pass))
            };
            let pipelines = [1u32, 4]
                .into_iter()
                .map(|m| {
                    (
                        m,
                        [make(m, FillRule::NonZero), make(m, FillRule::EvenOdd)],
                        fill_pipeline(
                            device,
                            &layout,
                            &module,
                            m,
                            FillRule::NonZero,
                            Pass::Triangles,
                        ),
                    )
                })
                .collect();
            let limits = device.limits();
            let align = u64::from(limits.min_uniform_buffer_offset_alignment).max(1);
            Ok(PathRenderer {
                fan_layout,
                fan_args,
                group0,
                group1,
                pipelines,
                uniform_align: PATH_UNIFORM.next_multiple_of(align),
                max_dim: limits.max_texture_dimension_2d,
                strokes,
            })
        })
    }

    /// The adaptive engine of the fills (the strokes' own).
    fn adaptive(&self) -> &AdaptiveEngine {
        self.strokes.adaptive()
    }

    /// Fan draw arguments of each chunk, computed on the GPU from its strip arguments, and the
    /// bind group that gives the fill shader the chunk's positions.
    fn fans(
        &self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        flat: &AdaptiveFrame,
        view: &wgpu::Buffer,
    ) -> Vec<(wgpu::Buffer, wgpu::BindGroup)> {
        let max_per_dim = device.limits().max_compute_workgroups_per_dimension;
        let c = self.adaptive().counters();
        flat.chunks()
            .map(|chunk| {
                let pieces = chunk.pieces.len() as u32;
                let (gx, gy, row_stride) = dispatch_size(pieces.max(1), max_per_dim);
                let params = ScanParams {
                    len: pieces,
                    row_stride,
                    ..Default::default()
                };
                let usage = wgpu::BufferUsages::UNIFORM;
                let params = c.buffer_init(
                    device,
                    "casteljau fan params",
                    bytemuck::bytes_of(&params),
                    usage,
                );
                let usage = wgpu::BufferUsages::INDIRECT | wgpu::BufferUsages::STORAGE;
                let size = u64::from(pieces.max(1)) * std::mem::size_of::<DrawArgs>() as u64;
                let out = c.buffer(device, "casteljau fan draws", size, usage);
                let bind = c.bind_group(
                    device,
                    "casteljau fan args",
                    &self.fan_layout,
                    &[&params, chunk.draws, &out],
                );
                let mut pass = util::compute_pass(encoder, "fan_args");
                pass.set_pipeline(&self.fan_args);
                pass.set_bind_group(0, &bind, &[]);
                pass.dispatch_workgroups(gx, gy, 1);
                drop(pass);
                let group = c.bind_group(
                    device,
                    "casteljau fill chunk",
                    &self.group0,
                    &[view, chunk.positions],
                );
                (out, group)
            })
            .collect()
    }

    /// The per-path uniforms at aligned offsets (dynamic offsets are u32) and their bind group.
    fn path_uniforms(
        &self,
        device: &wgpu::Device,
        drawing: &Drawing,
        strokes: &[(usize, Vec<Subpath>, StrokeStyle)],
    ) -> Result<wgpu::BindGroup> {
        let stride = self.uniform_align;
        if (drawing.paths.len() as u64).saturating_mul(stride) > u64::from(u32::MAX) {
            return Err(Error::InvalidArgument {
                name: "paths",
                reason: format!(
                    "{} paths exceed what one fill pass can address ({stride} bytes of uniforms each)",
                    drawing.paths.len(),
                ),
            });
        }
        let mut bytes = vec![0u8; (stride as usize) * drawing.paths.len().max(1)];
        let mut stroke = strokes.iter();
        for (i, p) in drawing.paths.iter().enumerate() {
            let at = i * stride as usize;
            let uniform = match (&p.stroke, p.stroke.as_ref().and_then(|_| stroke.next())) {
                (Some(_), Some((_, subpaths, style))) => stroke_uniform(p, subpaths, style),
                _ => path_uniform(p),
            };
            bytes[at..at + PATH_UNIFORM as usize].copy_from_slice(bytemuck::bytes_of(&uniform));
        }
        let buf = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("casteljau fill paths"),
            contents: &bytes,
            usage: wgpu::BufferUsages::UNIFORM,
        });
        Ok(device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("casteljau fill path"),
            layout: &self.group1,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                    buffer: &buf,
                    offset: 0,
                    size: wgpu::BufferSize::new(PATH_UNIFORM),
                }),
            }],
        }))
    }

    /// The MSAA count and the sub-pixel grid side for `options` on this adapter.
    fn sampling(&self, options: &RasterOptions) -> Result<(u32, u32)> {
        let (msaa, mut ss) = options.sampling();
        if options.width.max(options.height) > self.max_dim {
            return Err(Error::InvalidArgument {
                name: "size",
                reason: format!(
                    "{} × {} exceeds the adapter's largest texture side {}",
                    options.width, options.height, self.max_dim
                ),
            });
        }
        while ss > 1 && options.width.max(options.height) * ss > self.max_dim {
            ss /= 2;
        }
        Ok((msaa, ss))
    }

    /// Tessellate and fill `drawing` (in pixels, see [`super::fit`]) and read the image back once.
    pub fn render(
        &self,
        ctx: &GpuContext,
        drawing: &Drawing,
        options: &RasterOptions,
    ) -> Result<image::RgbaImage> {
        options.validate()?;
        // Strokes under similarity transforms are expanded on the GPU; under non-uniform
        // transforms by the f64 reference, into fills.
        let expanded =
            drawing.with_strokes_expanded_except(&flatten_options(options), gpu_stroke)?;
        let drawing = &*expanded;
        let gpu_strokes: Vec<(usize, Vec<Subpath>, StrokeStyle)> = drawing
            .paths
            .iter()
            .enumerate()
            .filter_map(|(i, p)| p.stroke.as_ref().map(|s| (i, s)))
            .map(|(i, s)| {
                let scale = s.similarity_scale().unwrap_or(1.0);
                let subpaths = super::outline::map_subpaths(&s.subpaths, s.transform)?;
                let mut style = s.style.clone();
                style.width *= scale;
                style.dash_offset *= scale;
                style.dash.iter_mut().for_each(|d| *d *= scale);
                Ok((i, subpaths, style))
            })
            .collect::<Result<_>>()?;
        let (device, queue) = (&ctx.device, &ctx.queue);
        let (msaa, ss) = self.sampling(options)?;
        let (staging, row) = util::scoped(device, || {
            let mut encoder = device.create_command_encoder(&Default::default());
            // Tessellate every segment in one go; paths own consecutive ranges of segments.
            let segments: Vec<_> = drawing.segments().cloned().collect();
            let mut flat = AdaptiveFrame::new();
            self.adaptive()
                .prepare(
                    device,
                    queue,
                    &mut flat,
                    &segments,
                    &flatten_options(options),
                )
                .map_err(|e| match e {
                    Error::Segment { index, .. } => match path_of_segment(drawing, index) {
                        Some(p) => path_error(p, options.tolerance, "the GPU's f32", e),
                        None => e,
                    },
                    e => e,
                })?;
            self.adaptive().record(&mut encoder, &flat);
            let mut strokes = StrokeFrame::new();
            let items: Vec<(&[Subpath], &StrokeStyle)> = gpu_strokes
                .iter()
                .map(|(_, s, style)| (s.as_slice(), style))
                .collect();
            self.strokes
                .prepare(
                    device,
                    queue,
                    &mut strokes,
                    &items,
                    &flatten_options(options),
                )
                .map_err(|e| match e {
                    Error::Input { path, reason } => {
                        let at = path
                            .strip_prefix("stroke ")
                            .and_then(|i| i.parse::<usize>().ok())
                            .and_then(|i| gpu_strokes.get(i))
                            .map_or(path, |g| drawing.paths[g.0].source.clone());
                        Error::Input { path: at, reason }
                    }
                    e => e,
                })?;
            self.strokes.record(&mut encoder, &strokes);
            let view = View {
                scale: [2.0 / options.width as f32, -2.0 / options.height as f32],
                offset: [-1.0, 1.0],
            };
            let view = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("casteljau fill view"),
                contents: bytemuck::bytes_of(&view),
                usage: wgpu::BufferUsages::UNIFORM,
            });
            let fans = self.fans(device, &mut encoder, &flat, &view);
            let stroke_groups: Vec<wgpu::BindGroup> = strokes
                .chunks()
                .map(|c| {
                    self.adaptive().counters().bind_group(
                        device,
                        "casteljau stroke chunk",
                        &self.group0,
                        &[&view, c.triangles],
                    )
                })
                .collect();
            let paths = self.path_uniforms(device, drawing, &gpu_strokes)?;
            let targets = Targets::new(device, options.width * ss, options.height * ss, msaa);
            let bg = background(options).map(f64::from);
            self.draw(
                &mut targets.pass(&mut encoder, bg),
                drawing,
                (&flat, &fans),
                (&strokes, &stroke_groups),
                &paths,
                msaa,
            );
            let out = copy_rgba(device, &mut encoder, &targets.resolved);
            queue.submit([encoder.finish()]);
            Ok(out)
        })?;
        let data = crate::gpu::util::map_read(device, &staging)?;
        let px = downsample(&data, row as usize, options.width, options.height, ss);
        Ok(to_image(options.width, options.height, &px))
    }

    /// Stencil each path's fans (or a stroke's triangles), then cover it, in painter's order.
    fn draw(
        &self,
        pass: &mut wgpu::RenderPass<'_>,
        drawing: &Drawing,
        (flat, fans): (&AdaptiveFrame, &[(wgpu::Buffer, wgpu::BindGroup)]),
        (strokes, stroke_groups): (&StrokeFrame, &[wgpu::BindGroup]),
        paths: &wgpu::BindGroup,
        msaa: u32,
    ) {
        let Some((_, pipelines, triangles)) = self.pipelines.iter().find(|(m, _, _)| *m == msaa)
        else {
            return;
        };
        let mut stroke = 0usize;
        let stroke_chunks: Vec<_> = strokes.chunks().collect();
        // Segment → its pieces → (chunk, local piece).
        let of_segment = flat.pieces_of_segment();
        let pieces = of_segment.iter().map(|r| r.end).max().unwrap_or(0);
        let mut piece_chunk = vec![(0usize, 0u64); pieces];
        for (c, chunk) in flat.chunks().enumerate() {
            for (l, g) in chunk.pieces.clone().enumerate() {
                piece_chunk[g] = (c, l as u64);
            }
        }
        pass.set_stencil_reference(0);
        let mut segment = 0usize;
        for (i, p) in drawing.paths.iter().enumerate() {
            if p.stroke.is_some() {
                pass.set_bind_group(1, paths, &[(i as u64 * self.uniform_align) as u32]);
                pass.set_pipeline(triangles);
                let mut bound = usize::MAX;
                for &(c, local) in strokes.pieces_of_stroke(stroke) {
                    if c != bound {
                        pass.set_bind_group(0, &stroke_groups[c], &[]);
                        bound = c;
                    }
                    let at = u64::from(local) * std::mem::size_of::<DrawArgs>() as u64;
                    if let Some(chunk) = stroke_chunks.get(c) {
                        pass.draw_indirect(chunk.draws, at);
                    }
                }
                stroke += 1;
                if bound != usize::MAX {
                    pass.set_pipeline(&pipelines[0][1]);
                    pass.draw(0..6, 0..1);
                }
                continue;
            }
            let count: usize = p.contours.iter().map(Vec::len).sum();
            let rule = usize::from(p.rule == FillRule::EvenOdd);
            pass.set_bind_group(1, paths, &[(i as u64 * self.uniform_align) as u32]);
            pass.set_pipeline(&pipelines[rule][0]);
            let mut bound = usize::MAX;
            for pieces in &of_segment[segment..segment + count] {
                for g in pieces.clone() {
                    let (c, l) = piece_chunk[g];
                    if c != bound {
                        pass.set_bind_group(0, &fans[c].1, &[]);
                        bound = c;
                    }
                    pass.draw_indirect(&fans[c].0, l * std::mem::size_of::<DrawArgs>() as u64);
                }
            }
            segment += count;
            if bound != usize::MAX {
                pass.set_pipeline(&pipelines[rule][1]);
                pass.draw(0..6, 0..1);
            }
        }
    }
}
