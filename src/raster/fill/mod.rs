//! The GPU fill: adaptive tessellation kept in its vertex buffer, then stencil-then-cover with
//! MSAA (`shaders/fill_paths.wgsl`).

use super::outline::{path_error, Event};
use super::{
    background, copy_rgba, flatten_options, texture, to_image, BlendMode, Drawing, FillPath,
    FillRule, GradientKind, MaskKind, Paint, RasterOptions, Spread,
};
use crate::error::{Error, Result};
use crate::gpu::batch::dispatch_size;
use crate::gpu::layout::ScanParams;
use crate::gpu::{util, AdaptiveEngine, AdaptiveFrame, DrawArgs, GpuContext, Kernel};
use crate::gpu::{PositionFormat, StrokeEngine, StrokeFrame};
use crate::stroke::{StrokeStyle, Subpath};
use crate::Curve;
use bytemuck::{Pod, Zeroable};
use glam::DVec2;
use wgpu::util::DeviceExt;

mod uniforms;
pub(crate) use uniforms::*;
mod pipelines;
use pipelines::*;
mod targets;
use targets::*;

/// The frames and render targets a [`PathRenderer`] reuses from one image to the next.
struct Cache {
    /// For drawing only: the fans draw the vertices and read no parameter.
    flat: AdaptiveFrame,
    strokes: StrokeFrame,
    /// Render targets per nesting level, all of `size`.
    pool: Vec<Targets>,
    /// (width, height, MSAA count) of the targets in `pool`.
    size: (u32, u32, u32),
}

impl Default for Cache {
    fn default() -> Self {
        Cache {
            // 2D vertices in vec2, as `shaders/fill_paths.wgsl` reads them: half the bytes.
            flat: AdaptiveFrame::for_drawing().with_positions(PositionFormat::Vec2),
            strokes: StrokeFrame::default().with_positions(PositionFormat::Vec2),
            pool: Vec::new(),
            size: (0, 0, 0),
        }
    }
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
    /// Group layers: the texture and parameters of a composite or mask step.
    composite_layout: wgpu::BindGroupLayout,
    /// A layer painted over the one below, per MSAA count of the target (1 and 4): "over", and
    /// with a blend mode (`composite_blend`, no blend state).
    composites: Vec<(u32, wgpu::RenderPipeline, wgpu::RenderPipeline)>,
    /// A layer multiplied by a mask (on the resolved, single-sample layer).
    apply_mask: wgpu::RenderPipeline,
    /// What one render leaves for the next: the tessellation frames and the render targets (for
    /// the last size and MSAA count), so that rendering many images allocates little.
    cache: std::sync::Mutex<Cache>,
    uniform_align: u64,
    max_dim: u32,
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
        bounds: [
            (lo.x - 1.0) as f32,
            (lo.y - 1.0) as f32,
            (hi.x + 1.0) as f32,
            (hi.y + 1.0) as f32,
        ],
        anchor: [anchor.x as f32, anchor.y as f32],
        ..Default::default()
    }
}

/// Whether the GPU expands a stroke: under a similarity transform (stroking in pixels is then
/// stroking in user space).
fn gpu_stroke(s: &super::outline::Stroke) -> bool {
    s.similarity_scale().is_some()
}

/// The cover box of a stroke in pixels: its centreline's control points, grown by the farthest a
/// miter, square cap or round join reaches (r·max(miter limit, √2)), and a pixel.
fn stroke_uniform(subpaths: &[Subpath], style: &StrokeStyle) -> PathUniform {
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
        bounds: [
            (lo.x - grow) as f32,
            (lo.y - grow) as f32,
            (hi.x + grow) as f32,
            (hi.y + grow) as f32,
        ],
        ..Default::default()
    }
}

/// The path that holds segment `index` of the segments of `paths` in order.
fn path_of_segment<'a>(paths: &[&'a FillPath], index: usize) -> Option<&'a FillPath> {
    let mut first = 0;
    paths.iter().copied().find(|p| {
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
                &crate::gpu::shaders::ShaderBuild::new(Kernel::FanArgs),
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
                &[
                    util::entry(0, vf, uniform, true),
                    util::entry(1, wgpu::ShaderStages::FRAGMENT, storage, false),
                ],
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
            let (composite_layout, composites, apply_mask) = composite_pipelines(device);
            let limits = device.limits();
            let align = u64::from(limits.min_uniform_buffer_offset_alignment).max(1);
            Ok(PathRenderer {
                fan_layout,
                fan_args,
                group0,
                group1,
                pipelines,
                composite_layout,
                composites,
                apply_mask,
                cache: Default::default(),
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

    /// The per-path uniforms at aligned offsets (dynamic offsets are u32), the gradient stops,
    /// and their bind group. `strokes` are the GPU strokes (index into `paths`, subpaths, pen).
    fn path_uniforms(
        &self,
        device: &wgpu::Device,
        paths: &[&FillPath],
        strokes: &[(usize, Vec<Subpath>, StrokeStyle)],
        ss: u32,
    ) -> Result<wgpu::BindGroup> {
        let stride = self.uniform_align;
        if (paths.len() as u64).saturating_mul(stride) > u64::from(u32::MAX) {
            return Err(Error::InvalidArgument {
                name: "paths",
                reason: format!(
                    "{} paths exceed what one fill pass can address ({stride} bytes of uniforms each)",
                    paths.len(),
                ),
            });
        }
        let mut bytes = vec![0u8; (stride as usize) * paths.len().max(1)];
        let mut stops = Vec::new();
        let mut stroke = strokes.iter().peekable();
        for (i, p) in paths.iter().enumerate() {
            let at = i * stride as usize;
            let mut uniform = match stroke.next_if(|s| s.0 == i) {
                Some((_, subpaths, style)) => stroke_uniform(subpaths, style),
                None => path_uniform(p),
            };
            paint_uniform(&mut uniform, &p.paint, ss, &mut stops);
            bytes[at..at + PATH_UNIFORM as usize].copy_from_slice(bytemuck::bytes_of(&uniform));
        }
        if stops.is_empty() {
            stops.push(StopUniform::default());
        }
        let buf = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("casteljau fill paths"),
            contents: &bytes,
            usage: wgpu::BufferUsages::UNIFORM,
        });
        let stops = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("casteljau gradient stops"),
            contents: bytemuck::cast_slice(&stops),
            usage: wgpu::BufferUsages::STORAGE,
        });
        Ok(device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("casteljau fill path"),
            layout: &self.group1,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                        buffer: &buf,
                        offset: 0,
                        size: wgpu::BufferSize::new(PATH_UNIFORM),
                    }),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: stops.as_entire_binding(),
                },
            ],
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
    /// Groups are composited through layers of the target's size (one set of textures per
    /// nesting level, reused).
    pub fn render(
        &self,
        ctx: &GpuContext,
        drawing: &Drawing,
        options: &RasterOptions,
    ) -> Result<image::RgbaImage> {
        options.validate()?;
        let drawing = &*drawing.with_hairlines();
        // Strokes under similarity transforms are expanded on the GPU; under non-uniform
        // transforms by the f64 reference, into fills.
        let expanded =
            drawing.with_strokes_expanded_except(&flatten_options(options), &gpu_stroke)?;
        let drawing = &*expanded;
        // Every path, masks' included, in the order of `Drawing::all_paths`.
        let all = drawing.all_paths();
        let gpu_strokes: Vec<(usize, Vec<Subpath>, StrokeStyle)> = all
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
            let segments: Vec<_> = all
                .iter()
                .flat_map(|p| p.contours.iter().flatten())
                .cloned()
                .collect();
            let mut cache = self.cache.lock().unwrap_or_else(|e| e.into_inner());
            let Cache {
                flat,
                strokes,
                pool,
                size,
            } = &mut *cache;
            let target = (options.width * ss, options.height * ss, msaa);
            if *size != target {
                pool.clear();
                *size = target;
            }
            self.adaptive()
                .prepare(device, queue, flat, &segments, &flatten_options(options))
                .map_err(|e| match e {
                    Error::Segment { index, .. } => match path_of_segment(&all, index) {
                        Some(p) => path_error(p, options.tolerance, "the GPU's f32", e),
                        None => e,
                    },
                    e => e,
                })?;
            self.adaptive().record(&mut encoder, flat);
            let items: Vec<(&[Subpath], &StrokeStyle)> = gpu_strokes
                .iter()
                .map(|(_, s, style)| (s.as_slice(), style))
                .collect();
            self.strokes
                .prepare(device, queue, strokes, &items, &flatten_options(options))
                .map_err(|e| match e {
                    Error::Input { path, reason } => {
                        let at = path
                            .strip_prefix("stroke ")
                            .and_then(|i| i.parse::<usize>().ok())
                            .and_then(|i| gpu_strokes.get(i))
                            .map_or(path, |g| all[g.0].source.clone());
                        Error::Input { path: at, reason }
                    }
                    e => e,
                })?;
            self.strokes.record(&mut encoder, strokes);
            let view = View {
                scale: [2.0 / options.width as f32, -2.0 / options.height as f32],
                offset: [-1.0, 1.0],
                sub: [ss as f32, 0.0],
            };
            let view = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("casteljau fill view"),
                contents: bytemuck::bytes_of(&view),
                usage: wgpu::BufferUsages::UNIFORM,
            });
            let fans = self.fans(device, &mut encoder, flat, &view);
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
            let paths = self.path_uniforms(device, &all, &gpu_strokes, ss)?;
            // Segment → its pieces → (chunk, local piece); path → its first segment and stroke.
            let of_segment = flat.pieces_of_segment();
            let pieces = of_segment.iter().map(|r| r.end).max().unwrap_or(0);
            let mut piece_chunk = vec![(0usize, 0u64); pieces];
            for (c, chunk) in flat.chunks().enumerate() {
                for (l, g) in chunk.pieces.clone().enumerate() {
                    piece_chunk[g] = (c, l as u64);
                }
            }
            let mut first_segment = Vec::with_capacity(all.len() + 1);
            let mut stroke_of = vec![None; all.len()];
            let mut at = 0;
            for p in &all {
                first_segment.push(at);
                at += p.contours.iter().map(Vec::len).sum::<usize>();
            }
            first_segment.push(at);
            for (k, g) in gpu_strokes.iter().enumerate() {
                stroke_of[g.0] = Some(k);
            }
            let Some((_, fills, triangles)) = self.pipelines.iter().find(|(m, _, _)| *m == msaa)
            else {
                return Err(Error::InvalidArgument {
                    name: "samples-per-pixel",
                    reason: format!("no fill pipeline for {msaa} samples"),
                });
            };
            let Some((_, composite, blend)) = self.composites.iter().find(|(m, _, _)| *m == msaa)
            else {
                return Err(Error::InvalidArgument {
                    name: "samples-per-pixel",
                    reason: format!("no composite pipeline for {msaa} samples"),
                });
            };
            let frame = Frame {
                device,
                fills,
                triangles,
                composite,
                blend,
                fans: &fans,
                strokes,
                stroke_chunks: strokes.chunks().collect(),
                stroke_groups: &stroke_groups,
                paths: &paths,
                of_segment,
                piece_chunk: &piece_chunk,
                first_segment: &first_segment,
                stroke_of: &stroke_of,
                all: &all,
                size: (options.width * ss, options.height * ss),
                msaa,
            };
            let bg = background(options).map(f64::from);
            self.drawing_layer(&frame, &mut encoder, drawing, 0, 0, pool, bg)?;
            let out = copy_rgba(device, &mut encoder, &pool[0].resolved);
            queue.submit([encoder.finish()]);
            Ok(out)
        })?;
        let data = crate::gpu::util::map_read(device, &staging)?;
        let px = downsample(&data, row as usize, options.width, options.height, ss);
        Ok(to_image(options.width, options.height, &px))
    }

    /// Render `drawing` (whose paths are `base..` of the frame's paths, its masks' after them)
    /// into the targets of nesting level `depth`, cleared to `clear`.
    #[allow(clippy::too_many_arguments)]
    fn drawing_layer(
        &self,
        frame: &Frame<'_>,
        encoder: &mut wgpu::CommandEncoder,
        drawing: &Drawing,
        base: usize,
        depth: usize,
        pool: &mut Vec<Targets>,
        clear: [f64; 4],
    ) -> Result<()> {
        // Where each mask's paths start among the frame's paths (`Drawing::all_paths` order).
        let mut next = base + drawing.paths.len();
        let mask_base: Vec<Vec<usize>> = drawing
            .groups
            .iter()
            .map(|g| {
                g.masks
                    .iter()
                    .map(|m| {
                        let b = next;
                        next += m.content.all_paths().len();
                        b
                    })
                    .collect()
            })
            .collect();
        let events = drawing.events()?;
        let level = Level {
            drawing,
            base,
            mask_base: &mask_base,
        };
        self.layer(frame, encoder, &level, &events, depth, pool, clear)
    }

    /// Paint `events` of a drawing into the targets of nesting level `depth`, cleared to
    /// `clear`: paths straight into the level; each group into level `depth + 1`, its masks into
    /// `depth + 2`, then the group's layer multiplied by each mask and painted over level `depth`
    /// with its opacity.
    #[allow(clippy::too_many_arguments)]
    fn layer(
        &self,
        frame: &Frame<'_>,
        encoder: &mut wgpu::CommandEncoder,
        level: &Level<'_>,
        events: &[Event],
        depth: usize,
        pool: &mut Vec<Targets>,
        clear: [f64; 4],
    ) -> Result<()> {
        while pool.len() <= depth {
            let (w, h) = frame.size;
            pool.push(Targets::new(frame.device, w, h, frame.msaa));
        }
        let drawing = level.drawing;
        let base = level.base;
        let transparent = [0.0; 4];
        let mut pass = pool[depth].pass(encoder, Some(clear));
        let mut i = 0;
        while i < events.len() {
            match events[i] {
                Event::Path(p) => self.draw_path(&mut pass, frame, base + p),
                Event::Pop(_) => {}
                Event::Push(g) => {
                    // The group's events lie between its push and its pop.
                    let mut open = 0usize;
                    let mut end = i;
                    for (j, e) in events.iter().enumerate().skip(i) {
                        match e {
                            Event::Push(_) => open += 1,
                            Event::Pop(_) => {
                                open -= 1;
                                if open == 0 {
                                    end = j;
                                    break;
                                }
                            }
                            Event::Path(_) => {}
                        }
                    }
                    drop(pass);
                    let group = &drawing.groups[g];
                    let inner = &events[i + 1..end];
                    self.layer(frame, encoder, level, inner, depth + 1, pool, transparent)?;
                    for (m, mask) in group.masks.iter().enumerate() {
                        self.drawing_layer(
                            frame,
                            encoder,
                            &mask.content,
                            level.mask_base[g][m],
                            depth + 2,
                            pool,
                            transparent,
                        )?;
                        let kind = match mask.kind {
                            MaskKind::Alpha => 0,
                            MaskKind::Luminance => 1,
                        };
                        let bind = self.layer_bind(frame.device, &pool[depth + 2], 1.0, kind, None);
                        let mut mp = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                            label: Some("casteljau mask"),
                            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                                view: &pool[depth + 1].resolved_view,
                                depth_slice: None,
                                resolve_target: None,
                                ops: wgpu::Operations {
                                    load: wgpu::LoadOp::Load,
                                    store: wgpu::StoreOp::Store,
                                },
                            })],
                            depth_stencil_attachment: None,
                            timestamp_writes: None,
                            occlusion_query_set: None,
                            multiview_mask: None,
                        });
                        mp.set_pipeline(&self.apply_mask);
                        mp.set_bind_group(0, &bind, &[]);
                        mp.draw(0..3, 0..1);
                    }
                    let opacity = group.opacity.clamp(0.0, 1.0) as f32;
                    if group.blend == BlendMode::Normal {
                        let bind =
                            self.layer_bind(frame.device, &pool[depth + 1], opacity, 0, None);
                        pass = pool[depth].pass(encoder, None);
                        pass.set_pipeline(frame.composite);
                        pass.set_bind_group(0, &bind, &[]);
                    } else {
                        // The blend reads what lies below: a copy of this level so far.
                        let (lower, upper) = pool.split_at_mut(depth + 1);
                        let below = lower[depth].copy_backdrop(frame.device, encoder);
                        let mode = group.blend.index();
                        let bind =
                            self.layer_bind(frame.device, &upper[0], opacity, mode, Some(below));
                        pass = pool[depth].pass(encoder, None);
                        pass.set_pipeline(frame.blend);
                        pass.set_bind_group(0, &bind, &[]);
                    }
                    pass.draw(0..3, 0..1);
                    i = end;
                }
            }
            i += 1;
        }
        drop(pass);
        Ok(())
    }

    /// Stencil path `i` of the frame (its fans, or its stroke's triangles), then cover it.
    fn draw_path(&self, pass: &mut wgpu::RenderPass<'_>, frame: &Frame<'_>, i: usize) {
        let offset = (i as u64 * self.uniform_align) as u32;
        if let Some(k) = frame.stroke_of[i] {
            pass.set_bind_group(1, frame.paths, &[offset]);
            pass.set_pipeline(frame.triangles);
            let mut bound = usize::MAX;
            for &(c, local) in frame.strokes.pieces_of_stroke(k) {
                if c != bound {
                    pass.set_bind_group(0, &frame.stroke_groups[c], &[]);
                    bound = c;
                }
                let at = u64::from(local) * std::mem::size_of::<DrawArgs>() as u64;
                if let Some(chunk) = frame.stroke_chunks.get(c) {
                    pass.draw_indirect(chunk.draws, at);
                }
            }
            if bound != usize::MAX {
                pass.set_pipeline(&frame.fills[0][1]);
                pass.draw(0..6, 0..1);
            }
            return;
        }
        let p = frame.first_segment;
        let (first, last) = (p[i], p[i + 1]);
        let rule = usize::from(frame.all[i].rule == FillRule::EvenOdd);
        pass.set_bind_group(1, frame.paths, &[offset]);
        pass.set_pipeline(&frame.fills[rule][0]);
        let mut bound = usize::MAX;
        for pieces in &frame.of_segment[first..last] {
            for g in pieces.clone() {
                let (c, l) = frame.piece_chunk[g];
                if c != bound {
                    pass.set_bind_group(0, &frame.fans[c].1, &[]);
                    bound = c;
                }
                pass.draw_indirect(&frame.fans[c].0, l * std::mem::size_of::<DrawArgs>() as u64);
            }
        }
        if bound != usize::MAX {
            pass.set_pipeline(&frame.fills[rule][1]);
            pass.draw(0..6, 0..1);
        }
    }

    /// The bind group of a composite or mask step reading `targets`' resolved layer (and
    /// `backdrop` for `composite_blend`).
    fn layer_bind(
        &self,
        device: &wgpu::Device,
        targets: &Targets,
        opacity: f32,
        kind: u32,
        backdrop: Option<&wgpu::TextureView>,
    ) -> wgpu::BindGroup {
        let params = CompositeUniform {
            opacity,
            kind,
            ..Default::default()
        };
        let params = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("casteljau layer params"),
            contents: bytemuck::bytes_of(&params),
            usage: wgpu::BufferUsages::UNIFORM,
        });
        device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("casteljau layer"),
            layout: &self.composite_layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: wgpu::BindingResource::TextureView(&targets.resolved_view),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: params.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: wgpu::BindingResource::TextureView(
                        backdrop.unwrap_or(&targets.resolved_view),
                    ),
                },
            ],
        })
    }
}

/// What one render needs to draw any of its paths (indices are into `Drawing::all_paths`).
struct Frame<'a> {
    device: &'a wgpu::Device,
    /// [non-zero, even-odd] × [fan, cover] at the frame's MSAA count.
    fills: &'a [[wgpu::RenderPipeline; 2]; 2],
    triangles: &'a wgpu::RenderPipeline,
    composite: &'a wgpu::RenderPipeline,
    /// `composite_blend` at the frame's MSAA count.
    blend: &'a wgpu::RenderPipeline,
    fans: &'a [(wgpu::Buffer, wgpu::BindGroup)],
    strokes: &'a StrokeFrame,
    stroke_chunks: Vec<crate::gpu::StrokeChunk<'a>>,
    stroke_groups: &'a [wgpu::BindGroup],
    /// The path uniforms (dynamic offsets) and gradient stops.
    paths: &'a wgpu::BindGroup,
    of_segment: &'a [std::ops::Range<usize>],
    piece_chunk: &'a [(usize, u64)],
    /// Path i's segments are `first_segment[i]..first_segment[i + 1]`.
    first_segment: &'a [usize],
    /// Path i's GPU stroke, if it is one.
    stroke_of: &'a [Option<usize>],
    /// Every path, in the order of `Drawing::all_paths`.
    all: &'a [&'a FillPath],
    /// Render-target size (the image × the sub-pixel grid side).
    size: (u32, u32),
    msaa: u32,
}

/// A drawing being painted: its first path among the frame's, and where each of its groups'
/// masks start.
struct Level<'a> {
    drawing: &'a Drawing,
    base: usize,
    mask_base: &'a [Vec<usize>],
}
