//! Filled, anti-aliased rasterization of a [`Drawing`]: adaptive tessellation to a tolerance in
//! pixels, then per-sample winding numbers. On the GPU, the tessellation stays in its vertex
//! buffer and a stencil-then-cover render pass with MSAA fills it (`shaders/fill_paths.wgsl`);
//! on the CPU, the f64 reference tessellates and a scanline pass evaluates the same winding rule
//! at the same sample positions (`raster_cpu`). Both composite premultiplied colour "over" in
//! the order of the paths, and the result is read back once.
//!
//! Samples per pixel K ∈ {1, 4, 16, 64}: the standard 4× MSAA pattern (or the pixel centre for
//! K = 1) repeated on a √(K/4) × √(K/4) grid of sub-pixels (the GPU renders at that multiple of
//! the size and averages).

use crate::error::{Error, Result};
use crate::gpu::{dispatch_size, DrawArgs, GpuContext, Kernel, ScanParams};
use crate::outline::{Drawing, FillRule};
use crate::tolerance::{flatten_cpu, AdaptiveEngine, CapPolicy, FlattenOptions};
use crate::Curve;
use bytemuck::{Pod, Zeroable};
use glam::DVec2;
use wgpu::util::DeviceExt;

/// Largest width or height accepted.
pub const MAX_SIDE: u32 = 16_384;
/// Largest pixel count accepted (checked before any allocation).
pub const MAX_PIXELS: u64 = 1 << 26;

/// How to rasterize.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub struct RasterOptions {
    /// Output width in pixels.
    pub width: u32,
    /// Output height in pixels.
    pub height: u32,
    /// Tessellation tolerance in pixels.
    pub tolerance: f64,
    /// Samples per pixel: 1, 4, 16 or 64.
    pub samples_per_pixel: u32,
    /// Background, straight RGBA8.
    pub background: [u8; 4],
}

impl Default for RasterOptions {
    fn default() -> Self {
        RasterOptions {
            width: 256,
            height: 256,
            tolerance: 0.1,
            samples_per_pixel: 16,
            background: [255; 4],
        }
    }
}

impl RasterOptions {
    /// Check sizes and settings (before anything is allocated).
    pub fn validate(&self) -> Result<()> {
        let bad = |name, reason: String| Err(Error::InvalidArgument { name, reason });
        let (w, h) = (self.width, self.height);
        if w == 0
            || h == 0
            || w > MAX_SIDE
            || h > MAX_SIDE
            || u64::from(w) * u64::from(h) > MAX_PIXELS
        {
            return bad(
                "size",
                format!("{w} × {h} pixels: need 1 to {MAX_SIDE} per side and at most {MAX_PIXELS} pixels"),
            );
        }
        if !matches!(self.samples_per_pixel, 1 | 4 | 16 | 64) {
            return bad(
                "samples-per-pixel",
                format!("need 1, 4, 16 or 64, got {}", self.samples_per_pixel),
            );
        }
        if !(self.tolerance.is_finite() && self.tolerance > 0.0) {
            return bad(
                "tolerance",
                format!("need a finite tolerance > 0 pixels, got {}", self.tolerance),
            );
        }
        Ok(())
    }

    /// (MSAA samples, sub-pixel grid side) for the samples per pixel.
    pub fn sampling(&self) -> (u32, u32) {
        match self.samples_per_pixel {
            1 => (1, 1),
            4 => (4, 1),
            16 => (4, 2),
            _ => (4, 4),
        }
    }
}

/// The standard 4× MSAA sample positions within a pixel (Vulkan, D3D).
pub const MSAA4: [[f64; 2]; 4] = [
    [0.375, 0.125],
    [0.875, 0.375],
    [0.125, 0.625],
    [0.625, 0.875],
];

/// Sample offsets within a pixel for `options`.
pub fn sample_offsets(options: &RasterOptions) -> Vec<DVec2> {
    let (msaa, ss) = options.sampling();
    let base: Vec<[f64; 2]> = if msaa == 1 {
        vec![[0.5, 0.5]]
    } else {
        MSAA4.to_vec()
    };
    let mut out = Vec::new();
    for j in 0..ss {
        for i in 0..ss {
            for b in &base {
                out.push(DVec2::new(
                    (f64::from(i) + b[0]) / f64::from(ss),
                    (f64::from(j) + b[1]) / f64::from(ss),
                ));
            }
        }
    }
    out
}

/// Map a drawing onto `width` × `height` pixels (scaling its canvas).
pub fn fit(drawing: &Drawing, width: u32, height: u32) -> Result<Drawing> {
    let (w, h) = (f64::from(width), f64::from(height));
    let m = glam::DAffine2::from_scale(DVec2::new(w / drawing.width, h / drawing.height));
    drawing.transformed(m, w, h)
}

fn flatten_options(options: &RasterOptions) -> FlattenOptions {
    FlattenOptions::tolerance(options.tolerance).on_cap(CapPolicy::Warn)
}

fn premultiplied(c: [f64; 4]) -> [f32; 4] {
    let a = c[3].clamp(0.0, 1.0);
    [
        (c[0] * a) as f32,
        (c[1] * a) as f32,
        (c[2] * a) as f32,
        a as f32,
    ]
}

fn background(options: &RasterOptions) -> [f32; 4] {
    let b = options.background.map(|v| f64::from(v) / 255.0);
    premultiplied(b)
}

/// Premultiplied f32 pixels → straight RGBA8.
fn to_image(width: u32, height: u32, px: &[[f32; 4]]) -> image::RgbaImage {
    let mut img = image::RgbaImage::new(width, height);
    for (p, c) in img.pixels_mut().zip(px) {
        let a = c[3].clamp(0.0, 1.0);
        let un = |v: f32| {
            if a > 0.0 {
                (v / a).clamp(0.0, 1.0)
            } else {
                0.0
            }
        };
        let q = |v: f32| (v * 255.0 + 0.5) as u8;
        p.0 = [q(un(c[0])), q(un(c[1])), q(un(c[2])), q(a)];
    }
    img
}

/// One edge of a flattened path.
struct Edge {
    a: DVec2,
    b: DVec2,
}

/// Rasterize on the CPU from the f64 reference (the `--backend cpu` path). `drawing` is in
/// pixels (see [`fit`]).
pub fn raster_cpu(drawing: &Drawing, options: &RasterOptions) -> Result<image::RgbaImage> {
    options.validate()?;
    let (w, h) = (options.width as usize, options.height as usize);
    let bg = background(options);
    let mut px = vec![bg; w * h];
    let offsets = sample_offsets(options);
    let k = offsets.len() as f64;
    // Distinct sample rows within a pixel, each with its x offsets.
    let mut rows: Vec<(f64, Vec<f64>)> = Vec::new();
    for o in &offsets {
        match rows.iter_mut().find(|r| r.0 == o.y) {
            Some(r) => r.1.push(o.x),
            None => rows.push((o.y, vec![o.x])),
        }
    }
    for r in &mut rows {
        r.1.sort_by(f64::total_cmp);
    }
    let flatten = flatten_options(options);
    let mut coverage = vec![0u16; w * h];
    for path in &drawing.paths {
        let mut edges = Vec::new();
        for contour in &path.contours {
            let (tess, _) = flatten_cpu(contour, &flatten)?;
            for s in &tess.segments {
                for pair in s.points.windows(2) {
                    edges.push(Edge {
                        a: pair[0].truncate(),
                        b: pair[1].truncate(),
                    });
                }
            }
        }
        if edges.is_empty() {
            continue;
        }
        let (lo, hi) = edges.iter().fold(
            (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY)),
            |(lo, hi), e| (lo.min(e.a).min(e.b), hi.max(e.a).max(e.b)),
        );
        let y0 = (lo.y.floor().max(0.0) as usize).min(h);
        let y1 = ((hi.y.ceil() + 1.0).max(0.0) as usize).min(h);
        let x0 = (lo.x.floor().max(0.0) as usize).min(w);
        let x1 = ((hi.x.ceil() + 1.0).max(0.0) as usize).min(w);
        if x0 >= x1 || y0 >= y1 {
            continue;
        }
        // Edges by the pixel rows they span.
        let mut by_row: Vec<Vec<usize>> = vec![Vec::new(); y1 - y0];
        for (i, e) in edges.iter().enumerate() {
            let (ya, yb) = (e.a.y.min(e.b.y), e.a.y.max(e.b.y));
            if ya == yb {
                continue;
            }
            let ra = (ya.floor().max(y0 as f64) as usize).max(y0);
            let rb = (yb.floor() as isize).min(y1 as isize - 1);
            for r in ra..=(rb.max(ra as isize - 1) as usize).min(y1 - 1) {
                by_row[r - y0].push(i);
            }
        }
        for c in coverage.iter_mut() {
            *c = 0;
        }
        let mut crossings: Vec<(f64, i32)> = Vec::new();
        for py in y0..y1 {
            for (oy, oxs) in &rows {
                let y = py as f64 + oy;
                crossings.clear();
                for &i in &by_row[py - y0] {
                    let e = &edges[i];
                    let (top, bottom, dir) = if e.a.y < e.b.y {
                        (e.a, e.b, 1)
                    } else {
                        (e.b, e.a, -1)
                    };
                    // Half-open in y, as rasterizers sample: top ≤ y < bottom.
                    if y >= top.y && y < bottom.y {
                        let x = top.x + (y - top.y) * (bottom.x - top.x) / (bottom.y - top.y);
                        crossings.push((x, dir));
                    }
                }
                if crossings.is_empty() {
                    continue;
                }
                crossings.sort_by(|a, b| a.0.total_cmp(&b.0));
                let mut winding = 0i32;
                let mut next = 0;
                for px_x in x0..x1 {
                    for ox in oxs {
                        let x = px_x as f64 + ox;
                        while next < crossings.len() && crossings[next].0 < x {
                            winding += crossings[next].1;
                            next += 1;
                        }
                        let inside = match path.rule {
                            FillRule::NonZero => winding != 0,
                            FillRule::EvenOdd => winding % 2 != 0,
                        };
                        if inside {
                            coverage[py * w + px_x] += 1;
                        }
                    }
                }
            }
        }
        let color = premultiplied(path.color);
        for py in y0..y1 {
            for x in x0..x1 {
                let c = coverage[py * w + x];
                if c == 0 {
                    continue;
                }
                let cov = (f64::from(c) / k) as f32;
                let d = &mut px[py * w + x];
                let keep = 1.0 - color[3] * cov;
                for ch in 0..4 {
                    d[ch] = color[ch] * cov + d[ch] * keep;
                }
            }
        }
    }
    Ok(to_image(options.width, options.height, &px))
}

/// Pixel → clip transform of the fill shader. WGSL twin: `View` in `shaders/fill_paths.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct View {
    /// Scale.
    pub scale: [f32; 2],
    /// Offset.
    pub offset: [f32; 2],
}

/// Per-path uniform of the fill shader. WGSL twin: `PathUniform` in `shaders/fill_paths.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct PathUniform {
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
    adaptive: AdaptiveEngine,
    fan_layout: wgpu::BindGroupLayout,
    fan_args: wgpu::ComputePipeline,
    group0: wgpu::BindGroupLayout,
    group1: wgpu::BindGroupLayout,
    /// [non-zero, even-odd] × [fan, cover], per MSAA count (1 and 4).
    pipelines: Vec<(u32, [[wgpu::RenderPipeline; 2]; 2])>,
    uniform_align: u64,
    max_dim: u32,
}

const STENCIL: wgpu::TextureFormat = wgpu::TextureFormat::Depth24PlusStencil8;
const COLOR: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;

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

impl PathRenderer {
    /// Build the pipelines on `device`.
    pub fn new(device: &wgpu::Device) -> Result<Self> {
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let adaptive = AdaptiveEngine::new(device)?;
        let entry = |binding, visibility, ty| wgpu::BindGroupLayoutEntry {
            binding,
            visibility,
            ty,
            count: None,
        };
        let buffer = |ty, dynamic| wgpu::BindingType::Buffer {
            ty,
            has_dynamic_offset: dynamic,
            min_binding_size: None,
        };
        let storage = |read_only| wgpu::BufferBindingType::Storage { read_only };
        let cs = wgpu::ShaderStages::COMPUTE;
        let fan_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("casteljau fan args"),
            entries: &[
                entry(0, cs, buffer(wgpu::BufferBindingType::Uniform, false)),
                entry(1, cs, buffer(storage(true), false)),
                entry(2, cs, buffer(storage(false), false)),
            ],
        });
        let fan_pl = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("casteljau fan args"),
            bind_group_layouts: &[Some(&fan_layout)],
            immediate_size: 0,
        });
        let fan_args = crate::gpu::engine::compute_pipeline(
            device,
            Kernel::FanArgs,
            crate::gpu::shaders::source(Kernel::FanArgs),
            &fan_pl,
        );
        let vf = wgpu::ShaderStages::VERTEX | wgpu::ShaderStages::FRAGMENT;
        let group0 = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("casteljau fill view"),
            entries: &[
                entry(0, vf, buffer(wgpu::BufferBindingType::Uniform, false)),
                entry(1, wgpu::ShaderStages::VERTEX, buffer(storage(true), false)),
            ],
        });
        let group1 = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("casteljau fill path"),
            entries: &[entry(0, vf, buffer(wgpu::BufferBindingType::Uniform, true))],
        });
        let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("casteljau fill"),
            bind_group_layouts: &[Some(&group0), Some(&group1)],
            immediate_size: 0,
        });
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("fill_paths"),
            source: wgpu::ShaderSource::Wgsl(crate::gpu::shaders::FILL_PATHS.into()),
        });
        use wgpu::{CompareFunction as C, StencilOperation as S};
        let make = |msaa: u32, rule: FillRule, cover: bool| {
            let (front, back, read_mask) = match (cover, rule) {
                (false, FillRule::NonZero) => (
                    stencil_face(C::Always, S::IncrementWrap, S::Keep),
                    stencil_face(C::Always, S::DecrementWrap, S::Keep),
                    0xff,
                ),
                (false, FillRule::EvenOdd) => (
                    stencil_face(C::Always, S::Invert, S::Keep),
                    stencil_face(C::Always, S::Invert, S::Keep),
                    0xff,
                ),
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
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(if cover {
                    "casteljau cover"
                } else {
                    "casteljau fan"
                }),
                layout: Some(&layout),
                vertex: wgpu::VertexState {
                    module: &module,
                    entry_point: Some(if cover { "cover" } else { "fan" }),
                    compilation_options: Default::default(),
                    buffers: &[],
                },
                primitive: wgpu::PrimitiveState {
                    topology: wgpu::PrimitiveTopology::TriangleList,
                    cull_mode: None,
                    ..Default::default()
                },
                depth_stencil: Some(wgpu::DepthStencilState {
                    format: STENCIL,
                    depth_write_enabled: Some(false),
                    depth_compare: Some(C::Always),
                    stencil: wgpu::StencilState {
                        front,
                        back,
                        read_mask,
                        write_mask: 0xff,
                    },
                    bias: Default::default(),
                }),
                multisample: wgpu::MultisampleState {
                    count: msaa,
                    ..Default::default()
                },
                fragment: Some(wgpu::FragmentState {
                    module: &module,
                    entry_point: Some(if cover { "paint" } else { "stencil_only" }),
                    compilation_options: Default::default(),
                    targets: &[Some(wgpu::ColorTargetState {
                        format: COLOR,
                        blend: Some(wgpu::BlendState::PREMULTIPLIED_ALPHA_BLENDING),
                        write_mask: if cover {
                            wgpu::ColorWrites::ALL
                        } else {
                            wgpu::ColorWrites::empty()
                        },
                    })],
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        let pipelines = [1u32, 4]
            .into_iter()
            .map(|m| {
                (
                    m,
                    [
                        [
                            make(m, FillRule::NonZero, false),
                            make(m, FillRule::NonZero, true),
                        ],
                        [
                            make(m, FillRule::EvenOdd, false),
                            make(m, FillRule::EvenOdd, true),
                        ],
                    ],
                )
            })
            .collect();
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(Error::Gpu(e.to_string()));
        }
        let limits = device.limits();
        Ok(PathRenderer {
            adaptive,
            fan_layout,
            fan_args,
            group0,
            group1,
            pipelines,
            uniform_align: {
                let a = u64::from(limits.min_uniform_buffer_offset_alignment).max(1);
                48u64.div_ceil(a) * a
            },
            max_dim: limits.max_texture_dimension_2d,
        })
    }

    /// Tessellate and fill `drawing` (in pixels, see [`fit`]) and read the image back once.
    pub fn render(
        &self,
        ctx: &GpuContext,
        drawing: &Drawing,
        options: &RasterOptions,
    ) -> Result<image::RgbaImage> {
        options.validate()?;
        let (device, queue) = (&ctx.device, &ctx.queue);
        let (msaa, mut ss) = options.sampling();
        while ss > 1 && options.width.max(options.height) * ss > self.max_dim {
            ss /= 2;
        }
        if options.width.max(options.height) > self.max_dim {
            return Err(Error::InvalidArgument {
                name: "size",
                reason: format!(
                    "{} × {} exceeds the adapter's largest texture side {}",
                    options.width, options.height, self.max_dim
                ),
            });
        }
        let (tw, th) = (options.width * ss, options.height * ss);
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let oom = device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let mut encoder = device.create_command_encoder(&Default::default());
        // Tessellate every segment in one go; paths own consecutive ranges of segments.
        let segments: Vec<_> = drawing.segments().cloned().collect();
        let flat =
            self.adaptive
                .record(device, &mut encoder, &segments, &flatten_options(options))?;
        // Fan arguments per chunk, computed on the GPU from the strip arguments.
        let mut fans = Vec::new();
        let mut chunk_groups = Vec::new();
        let view = View {
            scale: [2.0 / options.width as f32, -2.0 / options.height as f32],
            offset: [-1.0, 1.0],
        };
        let view_buf = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("casteljau fill view"),
            contents: bytemuck::bytes_of(&view),
            usage: wgpu::BufferUsages::UNIFORM,
        });
        for chunk in &flat.chunks {
            let pieces = chunk.pieces.len() as u32;
            let (gx, gy, row_stride) = dispatch_size(
                pieces.max(1),
                device.limits().max_compute_workgroups_per_dimension,
            );
            let params = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("casteljau fan params"),
                contents: bytemuck::bytes_of(&ScanParams {
                    len: pieces,
                    row_stride,
                    ..Default::default()
                }),
                usage: wgpu::BufferUsages::UNIFORM,
            });
            let out = device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("casteljau fan draws"),
                size: (u64::from(pieces.max(1))) * std::mem::size_of::<DrawArgs>() as u64,
                usage: wgpu::BufferUsages::INDIRECT | wgpu::BufferUsages::STORAGE,
                mapped_at_creation: false,
            });
            let bg = device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("casteljau fan args"),
                layout: &self.fan_layout,
                entries: &[
                    wgpu::BindGroupEntry {
                        binding: 0,
                        resource: params.as_entire_binding(),
                    },
                    wgpu::BindGroupEntry {
                        binding: 1,
                        resource: chunk.draws.as_entire_binding(),
                    },
                    wgpu::BindGroupEntry {
                        binding: 2,
                        resource: out.as_entire_binding(),
                    },
                ],
            });
            {
                let mut pass = encoder.begin_compute_pass(&Default::default());
                pass.set_pipeline(&self.fan_args);
                pass.set_bind_group(0, &bg, &[]);
                pass.dispatch_workgroups(gx, gy, 1);
            }
            fans.push(out);
            chunk_groups.push(device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("casteljau fill chunk"),
                layout: &self.group0,
                entries: &[
                    wgpu::BindGroupEntry {
                        binding: 0,
                        resource: view_buf.as_entire_binding(),
                    },
                    wgpu::BindGroupEntry {
                        binding: 1,
                        resource: chunk.positions.as_entire_binding(),
                    },
                ],
            }));
        }
        // Per-path uniforms at aligned offsets (dynamic offsets are u32).
        let stride = self.uniform_align;
        if (drawing.paths.len() as u64).saturating_mul(stride) > u64::from(u32::MAX) {
            return Err(Error::InvalidArgument {
                name: "paths",
                reason: format!(
                    "{} paths exceed what one fill pass can address ({} bytes of uniforms each)",
                    drawing.paths.len(),
                    stride
                ),
            });
        }
        let mut bytes = vec![0u8; (stride as usize) * drawing.paths.len().max(1)];
        for (i, p) in drawing.paths.iter().enumerate() {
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
            let u = PathUniform {
                color: p.color.map(|c| c as f32),
                bounds: [
                    (lo.x - 1.0) as f32,
                    (lo.y - 1.0) as f32,
                    (hi.x + 1.0) as f32,
                    (hi.y + 1.0) as f32,
                ],
                anchor: [anchor.x as f32, anchor.y as f32],
                _pad: [0.0; 2],
            };
            let at = i * stride as usize;
            bytes[at..at + 48].copy_from_slice(bytemuck::bytes_of(&u));
        }
        let path_buf = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("casteljau fill paths"),
            contents: &bytes,
            usage: wgpu::BufferUsages::UNIFORM,
        });
        let path_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("casteljau fill path"),
            layout: &self.group1,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                    buffer: &path_buf,
                    offset: 0,
                    size: wgpu::BufferSize::new(48),
                }),
            }],
        });
        // Targets.
        let texture = |label, format, samples, usage| {
            device.create_texture(&wgpu::TextureDescriptor {
                label: Some(label),
                size: wgpu::Extent3d {
                    width: tw,
                    height: th,
                    depth_or_array_layers: 1,
                },
                mip_level_count: 1,
                sample_count: samples,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage,
                view_formats: &[],
            })
        };
        let target = wgpu::TextureUsages::RENDER_ATTACHMENT;
        let resolved = texture(
            "casteljau fill resolved",
            COLOR,
            1,
            target | wgpu::TextureUsages::COPY_SRC,
        );
        let color = (msaa > 1).then(|| texture("casteljau fill msaa", COLOR, msaa, target));
        let stencil = texture("casteljau fill stencil", STENCIL, msaa, target);
        let resolved_view = resolved.create_view(&Default::default());
        let color_view = color.as_ref().map(|t| t.create_view(&Default::default()));
        let stencil_view = stencil.create_view(&Default::default());
        let bg = background(options).map(f64::from);
        let pipelines = &self
            .pipelines
            .iter()
            .find(|(m, _)| *m == msaa)
            .expect("pipelines for 1 and 4 samples")
            .1;
        // Segment → its pieces → (chunk, local piece).
        let mut piece_chunk = vec![(0usize, 0u64); flat.plan.pieces.len()];
        for (c, chunk) in flat.chunks.iter().enumerate() {
            for (l, g) in chunk.pieces.clone().enumerate() {
                piece_chunk[g] = (c, l as u64);
            }
        }
        {
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("casteljau fill"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: color_view.as_ref().unwrap_or(&resolved_view),
                    depth_slice: None,
                    resolve_target: color_view.as_ref().map(|_| &resolved_view),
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
                    view: &stencil_view,
                    depth_ops: Some(wgpu::Operations {
                        load: wgpu::LoadOp::Clear(1.0),
                        store: wgpu::StoreOp::Discard,
                    }),
                    stencil_ops: Some(wgpu::Operations {
                        load: wgpu::LoadOp::Clear(0),
                        store: wgpu::StoreOp::Discard,
                    }),
                }),
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            pass.set_stencil_reference(0);
            let mut segment = 0usize;
            for (i, p) in drawing.paths.iter().enumerate() {
                let count: usize = p.contours.iter().map(Vec::len).sum();
                let rule = usize::from(p.rule == FillRule::EvenOdd);
                pass.set_bind_group(1, &path_group, &[(i as u64 * stride) as u32]);
                pass.set_pipeline(&pipelines[rule][0]);
                let mut bound = usize::MAX;
                for s in segment..segment + count {
                    for g in flat.plan.of_segment[s].clone() {
                        let (c, l) = piece_chunk[g];
                        if c != bound {
                            pass.set_bind_group(0, &chunk_groups[c], &[]);
                            bound = c;
                        }
                        pass.draw_indirect(&fans[c], l * std::mem::size_of::<DrawArgs>() as u64);
                    }
                }
                segment += count;
                if bound == usize::MAX {
                    continue;
                }
                pass.set_pipeline(&pipelines[rule][1]);
                pass.draw(0..6, 0..1);
            }
        }
        // Read back once.
        let row = (tw * 4).div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT)
            * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
        let staging = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("casteljau fill read-back"),
            size: u64::from(row) * u64::from(th),
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        encoder.copy_texture_to_buffer(
            resolved.as_image_copy(),
            wgpu::TexelCopyBufferInfo {
                buffer: &staging,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(row),
                    rows_per_image: Some(th),
                },
            },
            wgpu::Extent3d {
                width: tw,
                height: th,
                depth_or_array_layers: 1,
            },
        );
        queue.submit([encoder.finish()]);
        if let Some(e) = pollster::block_on(oom.pop()) {
            return Err(Error::Gpu(e.to_string()));
        }
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(Error::Gpu(e.to_string()));
        }
        let data = crate::gpu::engine::map_read(device, &staging)?;
        // Average the ss × ss sub-pixels (premultiplied), then un-premultiply.
        let (w, h) = (options.width as usize, options.height as usize);
        let ss = ss as usize;
        let mut px = vec![[0f32; 4]; w * h];
        let norm = 1.0 / (255.0 * (ss * ss) as f32);
        for y in 0..h * ss {
            let line = &data[y * row as usize..];
            for x in 0..w * ss {
                let p = &mut px[(y / ss) * w + x / ss];
                for c in 0..4 {
                    p[c] += f32::from(line[x * 4 + c]) * norm;
                }
            }
        }
        Ok(to_image(options.width, options.height, &px))
    }
}

/// Mean absolute difference of two images in 8-bit gray (luma of the colours composited on
/// white), in units of 1/255; `None` when the sizes differ.
pub fn mean_gray_difference(a: &image::RgbaImage, b: &image::RgbaImage) -> Option<f64> {
    if a.dimensions() != b.dimensions() {
        return None;
    }
    let gray = |p: &image::Rgba<u8>| {
        let alpha = f64::from(p.0[3]) / 255.0;
        let on_white = |c: u8| f64::from(c) * alpha + 255.0 * (1.0 - alpha);
        0.299 * on_white(p.0[0]) + 0.587 * on_white(p.0[1]) + 0.114 * on_white(p.0[2])
    };
    let total: f64 = a
        .pixels()
        .zip(b.pixels())
        .map(|(p, q)| (gray(p) - gray(q)).abs())
        .sum();
    Some(total / (f64::from(a.width()) * f64::from(a.height())).max(1.0))
}

/// The output size for a canvas of `w` × `h` units: both of `width`/`height`, one of them
/// (keeping the aspect ratio), `scale` × the canvas, or the canvas rounded up. Checked against
/// [`MAX_SIDE`] and [`MAX_PIXELS`] before anything is allocated.
pub fn output_size(
    w: f64,
    h: f64,
    width: Option<u32>,
    height: Option<u32>,
    scale: Option<f64>,
) -> Result<(u32, u32)> {
    if let Some(s) = scale {
        if !(s.is_finite() && s > 0.0) {
            return Err(Error::InvalidArgument {
                name: "scale",
                reason: format!("need a finite scale > 0, got {s}"),
            });
        }
    }
    let (fw, fh) = match (width, height, scale) {
        (Some(a), Some(b), _) => (f64::from(a), f64::from(b)),
        (Some(a), None, _) => (f64::from(a), (f64::from(a) * h / w).round()),
        (None, Some(b), _) => ((f64::from(b) * w / h).round(), f64::from(b)),
        (None, None, Some(s)) => ((w * s).ceil(), (h * s).ceil()),
        (None, None, None) => (w.ceil(), h.ceil()),
    };
    let side = f64::from(MAX_SIDE);
    if !(fw >= 1.0 && fh >= 1.0 && fw <= side && fh <= side && fw * fh <= MAX_PIXELS as f64) {
        return Err(Error::InvalidArgument {
            name: "size",
            reason: format!(
                "{fw} × {fh} pixels: need 1 to {MAX_SIDE} per side and at most {MAX_PIXELS} pixels"
            ),
        });
    }
    Ok((fw as u32, fh as u32))
}

/// Parse a background colour (any SVG colour: `white`, `#rrggbb`, `rgba(…)`, `transparent`).
pub fn parse_color(text: &str) -> Result<[u8; 4]> {
    if text.trim().eq_ignore_ascii_case("transparent") {
        return Ok([0; 4]);
    }
    text.parse::<svgtypes::Color>()
        .map(|c| [c.red, c.green, c.blue, c.alpha])
        .map_err(|e| Error::InvalidArgument {
            name: "background",
            reason: format!("{text:?}: {e}"),
        })
}

/// Rasterize `drawing` (in its own units) at `options`' size on the GPU of `ctx`, or on the CPU
/// when `ctx` is `None`. Builds the fill pipelines on each call; to render several drawings, keep
/// one [`PathRenderer`] and call [`PathRenderer::render`] with [`fit`] drawings.
pub fn rasterize(
    ctx: Option<&GpuContext>,
    drawing: &Drawing,
    options: &RasterOptions,
) -> Result<image::RgbaImage> {
    options.validate()?;
    let fitted = fit(drawing, options.width, options.height)?;
    match ctx {
        Some(ctx) => PathRenderer::new(&ctx.device)?.render(ctx, &fitted, options),
        None => raster_cpu(&fitted, options),
    }
}
