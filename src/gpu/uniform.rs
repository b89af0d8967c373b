//! Uniform sampling on the GPU: pipelines built once per device ([`UniformEngine`]), buffers owned by the
//! caller's [`UniformFrame`] and reused from frame to frame, upload ([`UniformEngine::prepare`]) apart
//! from recording ([`UniformEngine::record`]), and per-segment indirect draw arguments so a renderer
//! draws a whole chunk with one `multi_draw_indirect`.

use super::batch::{dispatch_size, plan_into, Batch, BatchItem};
use super::layout::{DrawArgs, Params, PositionFormat, VertexAttributes, MAX_POINTS};
use super::packed::sealed::Input;
use super::packed::CurveInput;
use super::resources::{Counters, GpuStats, GrowBuffer};
use super::shaders::{self, ShaderBuild};
use super::util::{self, binding_limits, kernel_layout, map_read, staging_copy};
use super::{EngineOptions, Kernel, Variants};
use crate::cpu::bernstein::stirling_table;
use crate::cpu::segment::Segment;
use crate::error::Result;
use crate::eval::{Request, SegmentSamples, Tessellation};
use glam::DVec3;
use std::ops::Range;
use std::sync::OnceLock;

/// Compute pipelines of uniform sampling on one device (every method of [`crate::Method`]).
pub struct UniformEngine {
    layout: wgpu::BindGroupLayout,
    pipelines: Vec<(Kernel, wgpu::ComputePipeline)>,
    /// The builds of de Casteljau, Horner and forward differencing for batches of degree ≤ 3
    /// ([`shaders::cubic_source`]): (kernel, vertices per invocation: 1 or one of `blocks`,
    /// anchor spacing, pipeline).
    cubic: Vec<(Kernel, u32, u32, wgpu::ComputePipeline)>,
    /// The vertices per invocation of the block builds, largest first: [`shaders::BLOCKS`], or
    /// none without [`Variants::blocks`] ([`blocks_for`]).
    blocks: &'static [u32],
    /// de Casteljau, Horner and forward differencing for batches of degree ≤ 7
    /// ([`small_builds`]: de Casteljau's in straight-line code, also in blocks of vertices;
    /// forward differencing's one vertex per invocation with private arrays of
    /// [`shaders::SMALL_POINTS`], and in blocks its walk in registers, anchored every so many
    /// vertices): (kernel, vertices per invocation, anchor spacing, pipeline).
    small: Vec<(Kernel, u32, u32, wgpu::ComputePipeline)>,
    /// Every build above in its other [`Variant`]s, by [`Variant::index`] − 1 (those above write
    /// positions only, at evenly spaced u): each made on the first frame that asks for it.
    variants: Vec<(Build, [OnceLock<wgpu::ComputePipeline>; Variant::COUNT - 1])>,
    stirling: wgpu::Buffer,
    dummy_read: wgpu::Buffer,
    dummy_write: wgpu::Buffer,
    max_binding: u64,
    /// The specialized builds this engine may pick.
    allowed: Variants,
    max_per_dim: u32,
    counters: Counters,
}

/// Which build of a kernel a chunk runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Build {
    /// The general build of the kernel.
    General(Kernel),
    /// The kernel's build for degree ≤ 3: this many vertices per invocation, an anchor every
    /// so many vertices (forward differencing; 1 for the others).
    Cubic(Kernel, u32, u32),
    /// The kernel's build for degree ≤ 7: this many vertices per invocation, an anchor every so
    /// many vertices (forward differencing's blocks; 1 for the others).
    Small(Kernel, u32, u32),
}

/// GPU buffers of one chunk, kept across frames.
struct Slot {
    params: GrowBuffer,
    records: GrowBuffer,
    points: GrowBuffer,
    explicit: GrowBuffer,
    positions: GrowBuffer,
    attributes: GrowBuffer,
    draws: GrowBuffer,
    /// The bind group and what it was built with (attributes bound, explicit u bound).
    bind: Option<(wgpu::BindGroup, bool, bool)>,
    segments: Range<usize>,
    vertex_count: u32,
    build: Build,
    groups: (u32, u32),
    has_attributes: bool,
    variant: Variant,
    ranges: Vec<(u32, u32)>,
    draw_args: Vec<DrawArgs>,
}

impl Slot {
    fn new() -> Self {
        use wgpu::BufferUsages as U;
        let out = U::VERTEX | U::STORAGE | U::COPY_SRC;
        Self {
            params: GrowBuffer::new("casteljau params", U::UNIFORM),
            records: GrowBuffer::new("casteljau segments", U::STORAGE),
            points: GrowBuffer::new("casteljau points", U::STORAGE),
            explicit: GrowBuffer::new("casteljau explicit u", U::STORAGE),
            positions: GrowBuffer::new("casteljau positions", out),
            attributes: GrowBuffer::new("casteljau attributes", out),
            draws: GrowBuffer::new("casteljau draws", U::INDIRECT | U::STORAGE | U::COPY_SRC),
            bind: None,
            segments: 0..0,
            vertex_count: 0,
            build: Build::General(Kernel::DeCasteljau),
            groups: (1, 1),
            has_attributes: false,
            variant: Variant::default(),
            ranges: Vec::new(),
            draw_args: Vec::new(),
        }
    }
}

/// The caller-owned GPU buffers of uniform sampling: grow-only, refilled by
/// [`UniformEngine::prepare`] each frame, drawn from after [`UniformEngine::record`] has been submitted. A
/// frame no larger than an earlier one creates no GPU object.
#[derive(Default)]
pub struct UniformFrame {
    slots: Vec<Slot>,
    used: usize,
    batches: Vec<Batch>,
    /// How the positions are stored ([`UniformFrame::with_positions`]).
    positions: PositionFormat,
}

impl UniformFrame {
    /// An empty frame; buffers are created by the first [`UniformEngine::prepare`].
    pub fn new() -> Self {
        Self::default()
    }

    /// An empty frame storing positions as `format`: [`PositionFormat::Vec4`] (x, y, z, 1) by
    /// default, or [`PositionFormat::Vec2`] (x, y), half the bytes stored and drawn, for 2D
    /// curves only ([`UniformEngine::prepare`] refuses a 3D segment, naming it). Its chunks say
    /// which ([`UniformChunk::format`]); [`UniformEngine::read_back`] gives z = 0, w = 1.
    /// Whatever this frame held is dropped: the next prepare makes its buffers anew.
    pub fn with_positions(self, format: PositionFormat) -> Self {
        UniformFrame {
            positions: format,
            ..Self::default()
        }
    }

    /// How this frame stores positions.
    pub fn position_format(&self) -> PositionFormat {
        self.positions
    }

    /// The chunks of the last prepared input, in input order.
    pub fn chunks(&self) -> impl ExactSizeIterator<Item = UniformChunk<'_>> + '_ {
        self.slots[..self.used].iter().map(|s| UniformChunk {
            segments: s.segments.clone(),
            positions: s.positions.get(),
            format: self.positions,
            attributes: s.has_attributes.then(|| s.attributes.get()),
            draws: s.draws.get(),
            vertex_count: s.vertex_count,
            ranges: &s.ranges,
        })
    }

    /// Vertices of the last prepared input.
    pub fn vertex_count(&self) -> u64 {
        self.slots[..self.used]
            .iter()
            .map(|s| u64::from(s.vertex_count))
            .sum()
    }
}

/// One chunk of output, resident on the GPU once the recorded work is submitted.
#[derive(Clone, Debug)]
pub struct UniformChunk<'a> {
    /// Which input segments it holds.
    pub segments: Range<usize>,
    /// Positions, `vec4<f32>` (x, y, z, 1) per vertex, or `vec2<f32>` (x, y) as `format` says;
    /// usage `VERTEX | STORAGE | COPY_SRC`.
    pub positions: &'a wgpu::Buffer,
    /// How `positions` stores each vertex (its stride and vertex format).
    pub format: PositionFormat,
    /// Attributes ([`VertexAttributes`], 32 bytes per vertex) when requested.
    pub attributes: Option<&'a wgpu::Buffer>,
    /// One `DrawIndirectArgs` per segment of the chunk (its line strip): draw the chunk with
    /// `multi_draw_indirect(draws, 0, ranges.len())`. Usage `INDIRECT | STORAGE`.
    pub draws: &'a wgpu::Buffer,
    /// Vertices in this chunk.
    pub vertex_count: u32,
    /// Per segment of the chunk: first vertex and count (the same as `draws`).
    pub ranges: &'a [(u32, u32)],
}

/// Raw per-vertex output of one chunk, read back.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ChunkData {
    /// Positions per vertex.
    pub positions: Vec<[f32; 4]>,
    /// Attributes per vertex (empty when not requested).
    pub attributes: Vec<VertexAttributes>,
}

impl UniformEngine {
    /// Build the pipelines on `device` with default options.
    pub fn new(device: &wgpu::Device) -> Result<Self> {
        Self::with_options(device, EngineOptions::default())
    }

    /// Build the pipelines on `device` (blocks for the validation result).
    pub fn with_options(device: &wgpu::Device, options: EngineOptions) -> Result<Self> {
        util::scoped(device, || {
            let counters = Counters::default();
            let layout = kernel_layout(device);
            let allowed = options.variants;
            let blocks = blocks_for(allowed);
            let build = |b: Build| {
                let build = shader_build(b, Variant::default());
                util::compute_pipeline(&counters, device, &build, &[&layout])
            };
            let pipelines = Kernel::UNIFORM
                .iter()
                .map(|&k| (k, build(Build::General(k))))
                .collect();
            let cubic = shaders::cubic_builds(blocks)
                .into_iter()
                .map(|(k, b, a)| (k, b, a, build(Build::Cubic(k, b, a))))
                .collect();
            let small = small_builds(blocks)
                .into_iter()
                .map(|(k, b, a)| (k, b, a, build(Build::Small(k, b, a))))
                .collect();
            let variants = all_builds(blocks)
                .into_iter()
                .map(|b| (b, Default::default()))
                .collect();
            let table = stirling_table();
            let flat: Vec<f32> = (0..MAX_POINTS as usize)
                .flat_map(|m| (0..MAX_POINTS as usize).map(move |k| table[m][k] as f32))
                .collect();
            let stirling = counters.buffer_init(
                device,
                "casteljau stirling",
                bytemuck::cast_slice(&flat),
                wgpu::BufferUsages::STORAGE,
            );
            let (dummy_read, dummy_write) = util::unused_buffers(&counters, device);
            let (max_binding, max_per_dim) = binding_limits(device, options.max_binding_bytes);
            Ok(Self {
                layout,
                pipelines,
                cubic,
                blocks,
                small,
                variants,
                stirling,
                dummy_read,
                dummy_write,
                max_binding,
                allowed,
                max_per_dim,
                counters,
            })
        })
    }

    /// GPU objects this engine has created so far, for its pipelines and for every frame.
    pub fn stats(&self) -> GpuStats {
        self.counters.stats()
    }

    /// The largest storage binding this engine fills.
    pub fn max_binding_bytes(&self) -> u64 {
        self.max_binding
    }

    /// The pipeline of `build` in `variant` (the other variants made by [`UniformEngine::upload`]).
    fn pipeline(&self, build: Build, variant: Variant) -> &wgpu::ComputePipeline {
        if let Some(cell) = self.variant_cell(build, variant) {
            return cell.get().expect("upload made this build");
        }
        match build {
            Build::Cubic(kernel, size, anchor) => {
                &self
                    .cubic
                    .iter()
                    .find(|(k, s, a, _)| *k == kernel && *s == size && *a == anchor)
                    .expect("every cubic build is built")
                    .3
            }
            Build::Small(kernel, size, anchor) => {
                &self
                    .small
                    .iter()
                    .find(|(k, s, a, _)| *k == kernel && *s == size && *a == anchor)
                    .expect("every small build is built")
                    .3
            }
            Build::General(kernel) => {
                &self
                    .pipelines
                    .iter()
                    .find(|(k, _)| *k == kernel)
                    .expect("every uniform kernel is built")
                    .1
            }
        }
    }

    /// The cell of `build` in `variant`; `None` for the default variant, built with the engine.
    fn variant_cell(
        &self,
        build: Build,
        variant: Variant,
    ) -> Option<&OnceLock<wgpu::ComputePipeline>> {
        let i = variant.index().checked_sub(1)?;
        let (_, cells) = self
            .variants
            .iter()
            .find(|(b, _)| *b == build)
            .expect("every build is listed");
        Some(&cells[i])
    }

    /// Make `build` in `variant`, unless made before.
    fn variant_build(&self, device: &wgpu::Device, build: Build, variant: Variant) -> Result<()> {
        let Some(cell) = self.variant_cell(build, variant) else {
            return Ok(());
        };
        util::lazy_pipeline(
            cell,
            &self.counters,
            device,
            || shader_build(build, variant),
            &[&self.layout],
        )
    }

    /// Check `curves` ([`Segment`]s or [`PackedCurve`](super::PackedCurve)s) against `request`, pack them and upload
    /// them into `frame` with `queue.write_buffer`, growing its buffers only when this input is
    /// larger than any before. Nothing runs until [`UniformEngine::record`]'s encoder is
    /// submitted.
    pub fn prepare<C: CurveInput>(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        frame: &mut UniformFrame,
        curves: &[C],
        request: &Request,
    ) -> Result<()> {
        match C::input(curves) {
            Input::Segments(s) => {
                if let Err(e) = frame.positions.check(s) {
                    frame.used = 0;
                    return Err(e);
                }
                self.prepare_items(device, queue, frame, s, request)
            }
            Input::Packed(p) => self.prepare_items(device, queue, frame, p, request),
        }
    }

    /// Prepare the trivial write kernel over `vertex_count` vertices (the bandwidth reference of
    /// `casteljau bench`; with the `twins` feature).
    #[cfg(any(test, feature = "twins"))]
    pub fn prepare_fill(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        frame: &mut UniformFrame,
        vertex_count: u32,
    ) {
        frame.batches.truncate(1);
        if frame.batches.is_empty() {
            frame.batches.push(Batch::default());
        }
        let b = &mut frame.batches[0];
        *b = Batch {
            segments: 0..1,
            params: Params {
                vertex_count,
                segment_count: 1,
                chunk: 1,
                ..Default::default()
            },
            records: vec![super::layout::SegmentRecord {
                out_count: vertex_count,
                ..Default::default()
            }],
            points: vec![[0.0; 4]],
            explicit_u: Vec::new(),
        };
        // The fill kernel's batch is the default variant: nothing to build, nothing to fail.
        let _ = self.upload(device, queue, frame, Kernel::Fill, 1);
    }

    fn prepare_items<T: BatchItem>(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        frame: &mut UniformFrame,
        items: &[T],
        request: &Request,
    ) -> Result<()> {
        frame.used = 0;
        let used = plan_into(items, request, self.max_binding, &mut frame.batches)?;
        self.upload(
            device,
            queue,
            frame,
            Kernel::for_method(request.method),
            used,
        )
    }

    /// Upload the first `used` batches of `frame` into its slots.
    fn upload(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        frame: &mut UniformFrame,
        kernel: Kernel,
        used: usize,
    ) -> Result<()> {
        while frame.slots.len() < used {
            frame.slots.push(Slot::new());
        }
        let c = &self.counters;
        for (b, s) in frame.batches[..used].iter().zip(&mut frame.slots) {
            let vertex_count = b.params.vertex_count;
            let (build, invocations) = build_for(kernel, b, self.blocks, self.allowed);
            let (gx, gy, row_stride) = dispatch_size(invocations, self.max_per_dim);
            let params = Params {
                row_stride,
                ..b.params
            };
            let attributes = b.params.attributes != 0;
            let explicit = !b.explicit_u.is_empty();
            let v = self.allowed;
            let variant = Variant {
                attributes: attributes || !v.positions_only,
                explicit: explicit || !v.evenly_spaced,
                polynomial: v.polynomial && b.points.iter().all(|p| p[3] == 1.0),
                planar: v.plane && b.points.iter().all(|p| p[2] == 0.0),
                vec2: frame.positions == PositionFormat::Vec2,
            };
            self.variant_build(device, build, variant)?;
            s.draw_args.clear();
            s.ranges.clear();
            for r in &b.records {
                s.ranges.push((r.out_offset, r.out_count));
                s.draw_args.push(DrawArgs {
                    vertex_count: r.out_count,
                    instance_count: 1,
                    first_vertex: r.out_offset,
                    first_instance: 0,
                });
            }
            let mut grown = s
                .params
                .write(c, device, queue, bytemuck::bytes_of(&params));
            grown |= s
                .records
                .write(c, device, queue, bytemuck::cast_slice(&b.records));
            grown |= s
                .points
                .write(c, device, queue, bytemuck::cast_slice(&b.points));
            if explicit {
                grown |= s
                    .explicit
                    .write(c, device, queue, bytemuck::cast_slice(&b.explicit_u));
            }
            let stride = frame.positions.stride();
            grown |= s
                .positions
                .reserve(c, device, u64::from(vertex_count) * stride);
            if attributes {
                grown |= s
                    .attributes
                    .reserve(c, device, u64::from(vertex_count) * 32);
            }
            s.draws
                .write(c, device, queue, bytemuck::cast_slice(&s.draw_args));
            let stale = !matches!(&s.bind, Some((_, a, e)) if *a == attributes && *e == explicit);
            if grown || stale {
                s.bind = Some((
                    self.bind(device, s, attributes, explicit),
                    attributes,
                    explicit,
                ));
            }
            s.segments = b.segments.clone();
            s.vertex_count = vertex_count;
            s.build = build;
            s.groups = (gx, gy);
            s.has_attributes = attributes;
            s.variant = variant;
        }
        frame.used = used;
        Ok(())
    }

    /// The bind group of a slot (attributes and explicit u bound, or the unused buffers).
    fn bind(
        &self,
        device: &wgpu::Device,
        s: &Slot,
        attributes: bool,
        explicit: bool,
    ) -> wgpu::BindGroup {
        let attrs = if attributes {
            s.attributes.get()
        } else {
            &self.dummy_write
        };
        let explicit = if explicit {
            s.explicit.get()
        } else {
            &self.dummy_read
        };
        let buffers = [
            s.params.get(),
            s.records.get(),
            s.points.get(),
            s.positions.get(),
            attrs,
            explicit,
            &self.stirling,
        ];
        self.counters
            .bind_group(device, "casteljau", &self.layout, &buffers)
    }

    /// Record the evaluation of `frame`'s prepared input into `encoder`: one compute pass per
    /// chunk, no allocation, no blocking. The output is valid once the encoder is submitted.
    pub fn record(&self, encoder: &mut wgpu::CommandEncoder, frame: &UniformFrame) {
        for s in &frame.slots[..frame.used] {
            let Some((bind, _, _)) = &s.bind else {
                continue;
            };
            let mut pass = util::compute_pass(encoder, "casteljau uniform");
            pass.set_pipeline(self.pipeline(s.build, s.variant));
            pass.set_bind_group(0, bind, &[]);
            pass.dispatch_workgroups(s.groups.0, s.groups.1, 1);
        }
    }

    /// Block until the chunks of `frame` are read back (after its work was submitted).
    pub fn read_back(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        frame: &UniformFrame,
    ) -> Result<Vec<ChunkData>> {
        let mut encoder = device.create_command_encoder(&Default::default());
        let staging: Vec<_> = frame
            .chunks()
            .map(|c| {
                let p = staging_copy(device, &mut encoder, c.positions);
                let a = c.attributes.map(|b| staging_copy(device, &mut encoder, b));
                (p, a, c.vertex_count as usize, c.format)
            })
            .collect();
        queue.submit([encoder.finish()]);
        staging
            .iter()
            .map(|(p, a, n, format)| {
                let pb = map_read(device, p)?;
                let positions = format.read(&pb[..n * format.stride() as usize]);
                let attributes = match a {
                    Some(a) => bytemuck::cast_slice(&map_read(device, a)?[..n * 32]).to_vec(),
                    None => Vec::new(),
                };
                Ok(ChunkData {
                    positions,
                    attributes,
                })
            })
            .collect()
    }

    /// Read `frame` back as per-segment samples of `segments` (those it was prepared with).
    pub fn read_tessellation(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        frame: &UniformFrame,
        segments: &[Segment],
        request: &Request,
    ) -> Result<Tessellation> {
        let data = self.read_back(device, queue, frame)?;
        let tess = assemble(segments, request, frame, &data);
        check_finite(&tess)?;
        Ok(tess)
    }

    /// Check `segments` against `request` as [`UniformEngine::prepare`] does, without a device: the
    /// request, and every control point and weight in f32 (after the exact weight rescaling).
    /// Errors name the segment. Offline callers that stream results use it to fail before any
    /// output is written.
    pub fn check(segments: &[Segment], request: &Request) -> Result<()> {
        request.validate(segments)?;
        let mut scratch = Vec::new();
        for (i, seg) in segments.iter().enumerate() {
            scratch.clear();
            super::batch::BatchItem::push_points(seg, &mut scratch).map_err(|e| e.in_segment(i))?;
        }
        Ok(())
    }

    /// Prepare, record, submit and read back: the blocking call for offline users. A non-finite
    /// vertex (f32 overflow inside a kernel) is an error naming the segment.
    pub fn evaluate(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        segments: &[Segment],
        request: &Request,
    ) -> Result<Tessellation> {
        self.evaluate_in(device, queue, &mut UniformFrame::new(), segments, request)
    }

    /// [`UniformEngine::evaluate`] in a caller's frame, for callers that evaluate block after block: the
    /// frame's buffers are reused and grow only for a block larger than any before.
    pub fn evaluate_in(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        frame: &mut UniformFrame,
        segments: &[Segment],
        request: &Request,
    ) -> Result<Tessellation> {
        let tess = self.evaluate_unchecked_in(device, queue, frame, segments, request)?;
        check_finite(&tess)?;
        Ok(tess)
    }

    /// [`UniformEngine::evaluate_in`] without the finiteness check, for `validate`, which reports
    /// non-finite vertices as errors of the kernel.
    pub(crate) fn evaluate_unchecked_in(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        frame: &mut UniformFrame,
        segments: &[Segment],
        request: &Request,
    ) -> Result<Tessellation> {
        util::scoped(device, || {
            self.prepare(device, queue, frame, segments, request)?;
            let mut encoder = device.create_command_encoder(&Default::default());
            self.record(&mut encoder, frame);
            queue.submit([encoder.finish()]);
            Ok(())
        })?;
        let data = self.read_back(device, queue, frame)?;
        Ok(assemble(segments, request, frame, &data))
    }
}

/// The vertices per invocation of the block builds, largest first ([`shaders::BLOCKS`]; none
/// without [`Variants::blocks`]).
pub(crate) fn blocks_for(variants: Variants) -> &'static [u32] {
    if variants.blocks {
        &shaders::BLOCKS
    } else {
        &[]
    }
}

/// The build a batch runs and its invocations: at degree ≤ 3, the kernel's cubic block build
/// for the largest of `blocks` that divides the vertex count every segment has, else its
/// one-vertex cubic build; at degree ≤ 7 its small build where it has one (in blocks too for de
/// Casteljau and Horner); otherwise its general build. Forward differencing's block builds anchor
/// every 16, 8 or 4 vertices ([`shaders::FORWARD_ANCHORS`]): a batch takes one only if that is at
/// most every segment's chunk, so that no walk is longer than its error bound allows.
fn build_for(kernel: Kernel, b: &Batch, blocks: &[u32], variants: Variants) -> (Build, u32) {
    let vertex_count = b.params.vertex_count;
    let forward = kernel == Kernel::ForwardDifferencing;
    let classic = b.params.chunk == u32::MAX;
    // Forward differencing keeps its walk: its cubic builds run in blocks only (re-anchoring at
    // least every block), and never for the classic single anchor.
    let cubic = variants.cubic
        && shaders::CUBIC_KERNELS.contains(&kernel)
        && b.records.iter().all(|r| r.degree < shaders::CUBIC_POINTS)
        && !(forward && classic);
    let small = variants.small
        && SMALL_KERNELS.contains(&kernel)
        && b.records.iter().all(|r| r.degree < shaders::SMALL_POINTS);
    // de Casteljau's and Horner's small builds run in blocks too; forward differencing's too,
    // anchored within every chunk, for segments with at least as many steps as their degree
    // (steps = max(vertices, 2) − 1: its block build evaluates no vertex directly), never for
    // the classic single anchor.
    let small_blocks = if forward {
        !classic && b.records.iter().all(|r| r.out_count.max(2) > r.degree)
    } else {
        SMALL_BLOCK_KERNELS.contains(&kernel)
    };
    let block = pick_block(b, blocks, forward, cubic);
    let small_block = pick_block(b, blocks, forward, small && small_blocks);
    match (block, cubic, small) {
        (Some((size, anchor)), _, _) => (Build::Cubic(kernel, size, anchor), vertex_count / size),
        (None, true, _) if !forward => (Build::Cubic(kernel, 1, 1), vertex_count),
        (None, _, true) => {
            let (size, anchor) = small_block.unwrap_or((1, 1));
            (Build::Small(kernel, size, anchor), vertex_count / size)
        }
        _ => (Build::General(kernel), vertex_count),
    }
}

/// The largest of `blocks` that divides every segment's vertex count (evenly spaced parameters
/// only), and its anchor spacing: for forward differencing the widest of
/// [`shaders::forward_anchors`] within every chunk (a block size without one is passed over),
/// else 1. `None` when `allowed` is false or no block fits.
fn pick_block(b: &Batch, blocks: &[u32], forward: bool, allowed: bool) -> Option<(u32, u32)> {
    if !allowed || !b.explicit_u.is_empty() || b.params.equal_count == 0 {
        return None;
    }
    let shortest = shortest_chunk(b);
    blocks
        .iter()
        .copied()
        .filter(|&size| b.params.equal_count % size == 0)
        .find_map(|size| {
            if !forward {
                return Some((size, 1));
            }
            let anchor = shaders::forward_anchors(size)
                .iter()
                .copied()
                .find(|&a| a <= shortest)?;
            Some((size, anchor))
        })
}

/// The shortest chunk (anchor spacing the error bound allows) of a batch's segments.
fn shortest_chunk(b: &Batch) -> u32 {
    b.records
        .iter()
        .map(|r| {
            if r.chunk != 0 {
                r.chunk
            } else {
                b.params.chunk
            }
        })
        .min()
        .unwrap_or(b.params.chunk)
}

/// Every build the engine makes with blocks of `blocks` vertices: the general build of every
/// uniform kernel, the cubic builds, the small builds.
fn all_builds(blocks: &[u32]) -> Vec<Build> {
    let general = Kernel::UNIFORM.iter().map(|&k| Build::General(k));
    let cubic = shaders::cubic_builds(blocks)
        .into_iter()
        .map(|(k, b, a)| Build::Cubic(k, b, a));
    let small = small_builds(blocks)
        .into_iter()
        .map(|(k, b, a)| Build::Small(k, b, a));
    general.chain(cubic).chain(small).collect()
}

/// The kernels whose builds for degree ≤ 7 also come in blocks: their block loops load the
/// points once (`jet_eight_of` in `shaders/shared.wgsl`, `horner_eight` in
/// `shaders/horner.wgsl`).
const SMALL_BLOCK_KERNELS: [Kernel; 2] = [Kernel::DeCasteljau, Kernel::Horner];

/// The builds for degree ≤ 7 made: (kernel, vertices per invocation, anchor spacing). de
/// Casteljau's and Horner's also in blocks of `blocks` vertices, forward differencing's in blocks
/// with each anchor spacing of [`shaders::forward_anchors`] (for dispatches whose segments all
/// have the same vertex count, a multiple of the block).
fn small_builds(blocks: &[u32]) -> Vec<(Kernel, u32, u32)> {
    SMALL_KERNELS
        .iter()
        .flat_map(|&k| -> Vec<(Kernel, u32, u32)> {
            let blocked: Vec<(u32, u32)> = if SMALL_BLOCK_KERNELS.contains(&k) {
                blocks.iter().map(|&b| (b, 1)).collect()
            } else {
                blocks
                    .iter()
                    .flat_map(|&b| shaders::forward_anchors(b).iter().map(move |&a| (b, a)))
                    .collect()
            };
            std::iter::once((k, 1, 1))
                .chain(blocked.into_iter().map(|(b, a)| (k, b, a)))
                .collect()
        })
        .collect()
}

/// What a build reads and writes beyond positions at evenly spaced u. Software rasterizers run
/// both sides of a branch, so each combination is a build of its own, the code it does not need
/// compiled out ([`shaders::positions_only`], [`shaders::evenly_spaced`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(crate) struct Variant {
    /// Writes the requested attributes.
    attributes: bool,
    /// Reads explicit parameters.
    explicit: bool,
    /// Every control point has weight 1 ([`shaders::polynomial`]).
    polynomial: bool,
    /// Every control point has z = 0 ([`shaders::planar`]).
    planar: bool,
    /// Positions stored as vec2 ([`ShaderBuild::vec2_positions`]).
    vec2: bool,
}

impl Variant {
    /// How many variants there are.
    const COUNT: usize = 32;

    /// 0 for the default (vec4 positions at evenly spaced u, any weights and z), 1 … 31 for
    /// the others.
    fn index(self) -> usize {
        usize::from(self.attributes)
            + 2 * usize::from(self.explicit)
            + 4 * usize::from(self.polynomial)
            + 8 * usize::from(self.planar)
            + 16 * usize::from(self.vec2)
    }
}

/// Every shader build the engine may make with blocks of `blocks` vertices: every build in
/// every variant (for the naga test of each).
#[cfg(test)]
pub(crate) fn every_build(blocks: &[u32]) -> Vec<ShaderBuild> {
    all_builds(blocks)
        .into_iter()
        .flat_map(|b| {
            (0..Variant::COUNT).map(move |i| {
                let bit = |k: usize| i & (1 << k) != 0;
                let v = Variant {
                    attributes: bit(0),
                    explicit: bit(1),
                    polynomial: bit(2),
                    planar: bit(3),
                    vec2: bit(4),
                };
                debug_assert_eq!(v.index(), i);
                shader_build(b, v)
            })
        })
        .collect()
}

/// The shader build of `build` in `variant`.
pub(crate) fn shader_build(build: Build, variant: Variant) -> ShaderBuild {
    let source = match build {
        Build::General(k) => ShaderBuild::new(k),
        Build::Cubic(k, b, a) => shaders::cubic_build(k, b, a),
        Build::Small(k, b, a) => shaders::small_build(k, b, a),
    };
    let source = if variant.attributes {
        source
    } else {
        shaders::positions_only(source)
    };
    let source = if variant.explicit {
        source
    } else {
        shaders::evenly_spaced(source)
    };
    let source = if variant.polynomial {
        shaders::polynomial(source)
    } else {
        source
    };
    let source = if variant.planar {
        shaders::planar(source)
    } else {
        source
    };
    if variant.vec2 {
        source.vec2_positions()
    } else {
        source
    }
}

/// The kernels with a build for degree ≤ 7: those with private arrays of control points, and
/// Horner, whose 8-point build sums from registers (`horner_eight`).
const SMALL_KERNELS: [Kernel; 3] = [
    Kernel::DeCasteljau,
    Kernel::Horner,
    Kernel::ForwardDifferencing,
];

/// Turn read-back chunks into per-segment samples (t values from the request, in f64).
fn assemble(
    segments: &[Segment],
    request: &Request,
    frame: &UniformFrame,
    data: &[ChunkData],
) -> Tessellation {
    let a = request.attributes;
    let mut result = Vec::with_capacity(segments.len());
    for (chunk, d) in frame.chunks().zip(data) {
        for (local, i) in chunk.segments.clone().enumerate() {
            let (first, count) = chunk.ranges[local];
            let range = first as usize..(first + count) as usize;
            let mut s = SegmentSamples {
                t: request.params_of(i, &segments[i]),
                points: d.positions[range.clone()]
                    .iter()
                    .map(|p| vec3(*p))
                    .collect(),
                ..Default::default()
            };
            if a.needs_derivatives() {
                let attrs = &d.attributes[range];
                s.tangent = a
                    .tangent
                    .then(|| attrs.iter().map(|a| vec3(a.tangent_t)).collect());
                s.normal = a
                    .normal
                    .then(|| attrs.iter().map(|a| vec3(a.normal_curvature)).collect());
                s.curvature = a
                    .curvature
                    .then(|| attrs.iter().map(|a| a.normal_curvature[3].into()).collect());
            }
            result.push(s);
        }
    }
    Tessellation { segments: result }
}

/// Read-back results must be finite: a NaN or infinity from f32 overflow inside a kernel is an
/// error naming the segment and vertex, never `null` in the output.
pub(crate) fn check_finite(tess: &Tessellation) -> Result<()> {
    for (i, s) in tess.segments.iter().enumerate() {
        let attrs = s.tangent.iter().chain(&s.normal).flatten();
        for (vertex, p) in s.points.iter().enumerate().chain(attrs.enumerate()) {
            if let Some(&value) = p.to_array().iter().find(|v| !v.is_finite()) {
                return Err(crate::Error::NonFiniteResult { vertex, value }.in_segment(i));
            }
        }
        if let Some((vertex, &value)) = s
            .curvature
            .iter()
            .flatten()
            .enumerate()
            .find(|(_, c)| c.is_nan())
        {
            return Err(crate::Error::NonFiniteResult { vertex, value }.in_segment(i));
        }
    }
    Ok(())
}

/// xyz of a GPU `vec4<f32>` in f64.
pub(crate) fn vec3(p: [f32; 4]) -> DVec3 {
    DVec3::new(p[0].into(), p[1].into(), p[2].into())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{BezierCurve, Method, Segment};
    use glam::DVec2;

    /// Forward differencing's cubic builds anchor no farther apart than the shortest chunk of
    /// the batch, and batches with a chunk under 4 take the small build.
    #[test]
    fn forward_blocks_anchor_within_every_chunk() {
        // Three cubics (their chunks are set below, whatever the error bound would choose).
        let segs: Vec<Segment> = (0..3)
            .map(|i| {
                let p: Vec<DVec2> = (0..4)
                    .map(|k| DVec2::new(k as f64, f64::from((k * 5 + i) % 3)))
                    .collect();
                Segment::Polynomial(BezierCurve::new_2d(&p).unwrap())
            })
            .collect();
        let fd = Kernel::ForwardDifferencing;
        forward_cases(&segs, &shaders::BLOCKS);
        // The classic single anchor never takes a block build.
        let request = Request::uniform(64).method(Method::ForwardClassic);
        let batches = crate::gpu::plan(&segs, &request, 1 << 27).unwrap();
        assert_eq!(
            build_for(fd, &batches[0], &shaders::BLOCKS, Variants::ALL).0,
            Build::Small(fd, 1, 1)
        );
    }

    fn forward_cases(segs: &[Segment], blocks: &[u32]) {
        let fd = Kernel::ForwardDifferencing;
        let large = blocks[0];
        for (samples, cases) in [
            (
                64,
                &[
                    (64, Some((large, 16))),
                    (16, Some((large, 16))),
                    (15, Some((large, 8))),
                    (8, Some((large, 8))),
                    (7, Some((large, 4))),
                    (4, Some((large, 4))),
                    (3, None),
                    (1, None),
                ][..],
            ),
            (
                48,
                &[(64, Some((16, 16))), (9, Some((16, 8))), (3, None)][..],
            ),
            (36, &[(64, Some((4, 4))), (4, Some((4, 4))), (3, None)][..]),
        ] {
            let request = Request::uniform(samples).method(Method::ForwardChunked);
            let mut batches = crate::gpu::plan(segs, &request, 1 << 27).unwrap();
            let b = &mut batches[0];
            for r in &mut b.records {
                r.chunk = 64;
            }
            for &(chunk, want) in cases {
                b.records[1].chunk = chunk;
                let (build, invocations) = build_for(fd, b, blocks, Variants::ALL);
                let want = match want {
                    Some((size, anchor)) => (Build::Cubic(fd, size, anchor), 3 * samples / size),
                    None => (Build::Small(fd, 1, 1), 3 * samples),
                };
                assert_eq!(
                    (build, invocations),
                    want,
                    "blocks {blocks:?}, {samples} samples, chunk {chunk}"
                );
            }
        }
    }

    /// Forward differencing at degree 4–7 takes its block build where every segment's vertex
    /// count is a multiple of the block, every chunk allows the anchor spacing and no segment has
    /// fewer steps than its degree; else its one-vertex small build.
    #[test]
    fn forward_blocks_at_degree_seven() {
        let points: Vec<DVec2> = (0..8)
            .map(|k| DVec2::new(k as f64, (k % 3) as f64))
            .collect();
        let septic = Segment::Polynomial(BezierCurve::new_2d(&points).unwrap());
        let segs = vec![septic; 3];
        let fd = Kernel::ForwardDifferencing;
        for (samples, chunk, want) in [
            (64, 64, (16, 16)),
            (64, 9, (16, 8)),
            (64, 5, (16, 4)),
            (36, 64, (4, 4)),
            (64, 3, (1, 1)),
            (33, 64, (1, 1)),
            // 4 vertices: 3 steps, fewer than the degree.
            (4, 64, (1, 1)),
        ] {
            let request = Request::uniform(samples).method(Method::ForwardChunked);
            let mut batches = crate::gpu::plan(&segs, &request, 1 << 27).unwrap();
            let b = &mut batches[0];
            for r in &mut b.records {
                r.chunk = chunk;
            }
            let (build, invocations) = build_for(fd, b, &shaders::BLOCKS, Variants::ALL);
            assert_eq!(
                (build, invocations),
                (Build::Small(fd, want.0, want.1), 3 * samples / want.0),
                "{samples} samples, chunk {chunk}"
            );
            assert!(all_builds(&shaders::BLOCKS).contains(&build), "{build:?}");
        }
        let request = Request::uniform(64).method(Method::ForwardClassic);
        let batches = crate::gpu::plan(&segs, &request, 1 << 27).unwrap();
        assert_eq!(
            build_for(fd, &batches[0], &shaders::BLOCKS, Variants::ALL).0,
            Build::Small(fd, 1, 1)
        );
    }

    /// Pixel-like plane polynomial curves of one degree from 4 to 7 (the bench's input), 64
    /// samples: every chunk allows forward differencing's block build.
    #[test]
    fn pixel_like_curves_of_degree_four_to_seven_take_forward_blocks() {
        for degree in 4..=7 {
            // Control points uniform in 500 ± 100 (a small xorshift, as the bench's generator).
            let mut state = 0x9e37_79b9_7f4a_7c15u64 ^ degree as u64;
            let mut next = move || {
                state ^= state << 13;
                state ^= state >> 7;
                state ^= state << 17;
                400.0 + 200.0 * ((state >> 11) as f64 / (1u64 << 53) as f64)
            };
            let segs: Vec<Segment> = (0..500)
                .map(|_| {
                    let p: Vec<DVec2> = (0..=degree).map(|_| DVec2::new(next(), next())).collect();
                    Segment::Polynomial(BezierCurve::new_2d(&p).unwrap())
                })
                .collect();
            let request = Request::uniform(64).method(Method::ForwardChunked);
            let batches = crate::gpu::plan(&segs, &request, 1 << 27).unwrap();
            let fd = Kernel::ForwardDifferencing;
            let (build, _) = build_for(fd, &batches[0], &shaders::BLOCKS, Variants::ALL);
            assert!(
                matches!(build, Build::Small(_, 16, 4..)),
                "degree {degree}: {build:?} (shortest chunk {})",
                shortest_chunk(&batches[0])
            );
        }
    }

    /// de Casteljau and Horner take the largest block that divides every segment's vertex
    /// count, at degree ≤ 3 and ≤ 7 (none without block builds).
    #[test]
    fn batches_take_the_largest_block_that_divides_their_counts() {
        let cubic = Segment::Polynomial(
            BezierCurve::new_2d(&[DVec2::ZERO, DVec2::X, DVec2::ONE, DVec2::Y]).unwrap(),
        );
        let points: Vec<DVec2> = (0..6)
            .map(|k| DVec2::new(k as f64, (k % 2) as f64))
            .collect();
        let quintic = Segment::Polynomial(BezierCurve::new_2d(&points).unwrap());
        for (blocks, samples, want) in [
            (&shaders::BLOCKS[..], 128, 16),
            (&shaders::BLOCKS, 64, 16),
            (&shaders::BLOCKS, 36, 4),
            (&shaders::BLOCKS, 33, 1),
            (&[][..], 64, 1),
        ] {
            for kernel in [Kernel::DeCasteljau, Kernel::Horner] {
                let method = if kernel == Kernel::Horner {
                    Method::Horner
                } else {
                    Method::DeCasteljau
                };
                let request = Request::uniform(samples).method(method);
                for (seg, small) in [(&cubic, false), (&quintic, true)] {
                    let segs = vec![seg.clone(); 3];
                    let batches = crate::gpu::plan(&segs, &request, 1 << 27).unwrap();
                    let (build, invocations) =
                        build_for(kernel, &batches[0], blocks, Variants::ALL);
                    let expected = if small {
                        Build::Small(kernel, want, 1)
                    } else {
                        Build::Cubic(kernel, want, 1)
                    };
                    assert_eq!(build, expected, "{blocks:?}, {samples} samples");
                    assert_eq!(invocations, 3 * samples / want);
                    // Every build chosen is one the engine makes for those blocks.
                    assert!(all_builds(blocks).contains(&build), "{build:?}");
                }
            }
        }
    }
}
