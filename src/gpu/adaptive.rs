//! Adaptive tessellation on the GPU in one submission: the walk (each piece's chords, certified
//! as they are placed, its draw arguments and, for the closed forms, its vertices), then the
//! evaluation of the vertices the walk did not write (see `crate::tolerance` for the bounds).
//! Every piece owns the slots of its guaranteed uniform count in the vertex buffer, so nothing
//! is ever dropped and no scan is needed to place a piece: its vertices start at its first slot,
//! and its draw arguments say where and how many. (The hull builds' batches of pieces of degree
//! ≥ 4 also scan the counts, for their pass of one invocation per vertex.) The buffers live in
//! the caller's [`AdaptiveFrame`] and are reused from frame to frame.

use super::layout::*;
use super::packed::sealed::Input;
use super::packed::CurveInput;
use super::resources::{Counters, GpuStats, GrowBuffer};
use super::scan::{Scan, ScanBuffers};
use super::shaders::{self, ShaderBuild};
use super::uniform::vec3;
use super::util::{
    self, binding_limits, compute_layout, groups, kernel_layout, map_read, staging_copy,
};
use super::{EngineOptions, Kernel};
use crate::cpu::curve::Dim;
use crate::cpu::segment::Segment;
use crate::error::{Error, Result};
use crate::eval::{SegmentSamples, Tessellation};
use crate::tolerance::{self, CapPolicy, FlattenOptions, Flattening, PiecePlan, PlanInput};
use std::ops::Range;
use std::sync::OnceLock;

/// One piece read back: positions, attributes, parameters u, status.
type PieceData = (Vec<[f32; 4]>, Vec<VertexAttributes>, Vec<f64>, u32);

/// Pipelines of adaptive tessellation and of the scan on one device.
pub struct AdaptiveEngine {
    group0: wgpu::BindGroupLayout,
    group1: wgpu::BindGroupLayout,
    /// The walk (`adaptive_walk`) by [`piece_class`]: the closed forms for polynomials (lines,
    /// quadratics, cubics) and for conics, then the hull builds for at most 4
    /// ([`shaders::CUBIC_POINTS`]), 8 ([`shaders::SMALL_POINTS`]) and any number of control
    /// points.
    walk: [wgpu::ComputePipeline; 5],
    /// The evaluation passes, position-only builds ([`shaders::positions_only`]), by
    /// [`eval_build`]: `adaptive_walk_eval` (degree ≤ 3 build) for the vertices of the closed
    /// forms' batches and of hull batches of at most 4 control points, one invocation per piece;
    /// `adaptive_eval` for at most 8 and any number of control points, for the other hull
    /// batches, one invocation per vertex (lavapipe ends an invocation's loops after 65 535
    /// iterations in all, which a loop over a high-degree piece's vertices would reach).
    eval: [wgpu::ComputePipeline; 3],
    /// The same builds writing attributes, each made on the first frame that asks for them.
    eval_attributes: [OnceLock<wgpu::ComputePipeline>; 3],
    /// The polynomial walk and `adaptive_walk_eval` (positions only) for batches of plane
    /// pieces with weights of 1 (`Slot::plane`), weight and z compiled out
    /// ([`shaders::planar`], [`shaders::polynomial`]): made on the first frame that has one.
    plane: [OnceLock<wgpu::ComputePipeline>; 2],
    /// The closed forms' walks for frames made for drawing only, no parameter u written
    /// ([`shaders::without_parameters`]): `walk[0]`, `walk[1]` and `plane[0]` so built, each made
    /// on the first such frame that has a batch for it.
    drawing: [OnceLock<wgpu::ComputePipeline>; 3],
    /// `adaptive_ranges`.
    ranges: wgpu::ComputePipeline,
    scan: Scan,
    dummy_read: wgpu::Buffer,
    dummy_write: wgpu::Buffer,
    max_binding: u64,
    max_per_dim: u32,
    counters: Counters,
}

/// GPU buffers of one batch of pieces, kept across frames.
struct Slot {
    params: GrowBuffer,
    adaptive_params: GrowBuffer,
    points: GrowBuffer,
    pieces_buf: GrowBuffer,
    chord_offsets: GrowBuffer,
    counts: GrowBuffer,
    offsets: GrowBuffer,
    tables: GrowBuffer,
    status: GrowBuffer,
    draws: GrowBuffer,
    dispatch: GrowBuffer,
    dispatch_copy: GrowBuffer,
    positions: GrowBuffer,
    attributes: GrowBuffer,
    scan: ScanBuffers,
    /// Groups 0 and 1, and whether attributes were bound.
    binds: Option<(Binds, bool)>,
    pieces: Range<usize>,
    /// The last upload, kept for read-back (each piece's first slot) and for its storage.
    packed: Packed,
    count: u32,
    capacity: u32,
    /// [`piece_class`] of every piece in the batch.
    class: usize,
    /// Every piece is polynomial (class 0) with z = 0 and weights of 1: the plane builds.
    plane: bool,
    has_attributes: bool,
    piece_groups: (u32, u32),
}

struct Binds {
    group0: wgpu::BindGroup,
    group1: wgpu::BindGroup,
    /// Group 1 of the indirect `adaptive_eval` pass: the totals from a copy, as the dispatch
    /// buffer itself is that pass's indirect argument and cannot also be bound as storage.
    group1_eval: wgpu::BindGroup,
}

impl Slot {
    fn new() -> Self {
        use wgpu::BufferUsages as U;
        let out = U::STORAGE | U::COPY_SRC;
        let g = GrowBuffer::new;
        Self {
            params: g("casteljau params", U::UNIFORM),
            adaptive_params: g("casteljau adaptive params", U::UNIFORM),
            points: g("casteljau points", U::STORAGE),
            pieces_buf: g("casteljau pieces", U::STORAGE),
            chord_offsets: g("casteljau chord offsets", U::STORAGE),
            counts: g("casteljau counts", out),
            offsets: g("casteljau offsets", out),
            tables: g("casteljau tables", out),
            status: g("casteljau status", out),
            draws: g("casteljau draws", out | U::INDIRECT),
            dispatch: g("casteljau dispatch", out | U::INDIRECT),
            dispatch_copy: g("casteljau dispatch copy", U::STORAGE),
            positions: g("casteljau positions", out | U::VERTEX),
            attributes: g("casteljau attributes", out | U::VERTEX),
            scan: ScanBuffers::new(),
            binds: None,
            pieces: 0..0,
            packed: Packed::default(),
            count: 0,
            capacity: 0,
            class: 0,
            plane: false,
            has_attributes: false,
            piece_groups: (1, 1),
        }
    }
}

/// The caller-owned GPU buffers of adaptive tessellation: grow-only, refilled by
/// [`AdaptiveEngine::prepare`] each frame, drawn from after [`AdaptiveEngine::record`] has been
/// submitted. A frame no larger than an earlier one creates no GPU object.
#[derive(Default)]
pub struct AdaptiveFrame {
    slots: Vec<Slot>,
    used: usize,
    pub(crate) plan: PiecePlan,
    /// The storage of the plans of the planning threads but the first, kept for the next frame.
    plan_runs: Vec<PiecePlan>,
    options: FlattenOptions,
    /// Made by [`AdaptiveFrame::for_drawing`].
    drawing_only: bool,
}

impl AdaptiveFrame {
    /// An empty frame; buffers are created by the first [`AdaptiveEngine::prepare`]. It keeps
    /// every vertex's parameter u, so that [`AdaptiveEngine::read_back`] can return it.
    pub fn new() -> Self {
        Self::default()
    }

    /// An empty frame for drawing only: its chunks get their vertices and draw arguments, and
    /// the walk writes no parameter u for the pieces it places (the only output that a
    /// renderer drawing the line strips does not read; on a software rasterizer its stores
    /// cost 5–10 % of the adaptive frame). [`AdaptiveEngine::read_back`] refuses such a frame,
    /// unless it was prepared with attributes (which need the parameters and keep them).
    pub fn for_drawing() -> Self {
        AdaptiveFrame {
            drawing_only: true,
            ..Self::default()
        }
    }

    /// Whether the walk keeps every vertex's parameter u for the last prepared input: always,
    /// but in a frame for drawing prepared without attributes.
    fn keeps_parameters(&self) -> bool {
        !self.drawing_only || self.options.attributes.any()
    }

    /// The chunks of the last prepared input, in piece order.
    pub fn chunks(&self) -> impl ExactSizeIterator<Item = AdaptiveChunk<'_>> + '_ {
        self.slots[..self.used].iter().map(|s| AdaptiveChunk {
            pieces: s.pieces.clone(),
            positions: s.positions.get(),
            attributes: s.has_attributes.then(|| s.attributes.get()),
            draws: s.draws.get(),
            capacity: s.capacity,
        })
    }

    /// For each input segment of the last prepared input, its pieces (global indices: a chunk
    /// holds [`AdaptiveChunk::pieces`]).
    pub fn pieces_of_segment(&self) -> &[Range<usize>] {
        &self.plan.of_segment
    }
}

/// One batch of pieces, resident on the GPU after submission.
#[derive(Clone, Debug)]
pub struct AdaptiveChunk<'a> {
    /// Global piece indices in this chunk.
    pub pieces: Range<usize>,
    /// Positions (`vec4<f32>` per vertex), `VERTEX | STORAGE`; holds `capacity` vertices, of which
    /// the draw arguments say how many are used.
    pub positions: &'a wgpu::Buffer,
    /// Attributes when requested.
    pub attributes: Option<&'a wgpu::Buffer>,
    /// One `DrawIndirectArgs` per piece (its line strip: a piece's vertices start at its own
    /// slots, and the slots past its count hold nothing to draw): draw with
    /// `multi_draw_indirect(draws, 0, pieces.len())`. Usage `INDIRECT | STORAGE`.
    pub draws: &'a wgpu::Buffer,
    /// Vertex capacity of `positions`.
    pub capacity: u32,
}

impl AdaptiveEngine {
    /// Build the pipelines on `device` with default options.
    pub fn new(device: &wgpu::Device) -> Result<Self> {
        Self::with_options(device, EngineOptions::default())
    }

    /// Build the pipelines on `device` (blocks for the validation result). Errors: a device that
    /// cannot bind 14 storage buffers per compute stage (`wgpu::Limits::default()` allows 8),
    /// naming the limit; wgpu's validation errors.
    pub fn with_options(device: &wgpu::Device, options: EngineOptions) -> Result<Self> {
        // Group 1 (`shaders/adaptive_shared.wgsl`): pieces, counts, offsets, tables, status,
        // draws, dispatch, chord offsets.
        const GROUP1: [bool; 8] = [true, false, false, false, false, false, false, true];
        util::check_storage_buffers(
            device,
            "the adaptive engine",
            util::KERNEL_STORAGE.len() + GROUP1.len(),
        )?;
        util::scoped(device, || {
            let counters = Counters::default();
            let group0 = kernel_layout(device);
            let group1 = compute_layout(device, "casteljau adaptive", &GROUP1);
            let pipeline = |build: ShaderBuild| {
                util::compute_pipeline(&counters, device, &build, &[&group0, &group1])
            };
            let sizes = [shaders::CUBIC_POINTS, shaders::SMALL_POINTS, MAX_POINTS];
            let walk = [
                closed_walk_build(0),
                closed_walk_build(1),
                shaders::walk_build(sizes[0], true),
                shaders::walk_build(sizes[1], true),
                shaders::walk_build(sizes[2], true),
            ]
            .map(pipeline);
            let eval = [0, 1, 2].map(|b| pipeline(shaders::positions_only(eval_build_of(b))));
            let ranges = pipeline(ShaderBuild::new(Kernel::AdaptiveRanges));
            let scan = Scan::new(&counters, device);
            let (dummy_read, dummy_write) = util::unused_buffers(&counters, device);
            let (max_binding, max_per_dim) = binding_limits(device, options.max_binding_bytes);
            Ok(Self {
                group0,
                group1,
                walk,
                eval,
                eval_attributes: Default::default(),
                plane: Default::default(),
                drawing: Default::default(),
                ranges,
                scan,
                dummy_read,
                dummy_write,
                max_binding,
                max_per_dim,
                counters,
            })
        })
    }

    /// GPU objects this engine has created so far, for its pipelines and for every frame.
    pub fn stats(&self) -> GpuStats {
        self.counters.stats()
    }

    /// The counters, for layers above that create objects beside this engine's (the fill).
    #[cfg(feature = "raster")]
    pub(crate) fn counters(&self) -> &Counters {
        &self.counters
    }

    /// Plan the pieces of `curves` ([`Segment`]s or [`PackedCurve`](super::PackedCurve)s, the latter planned
    /// straight from their f32 points with no allocation per curve) and upload them into `frame`
    /// with `queue.write_buffer`, growing its buffers only when this input needs more than any
    /// before. The writes take effect at the next submission: submit the frame's last recording
    /// before preparing it again. Errors: bad options, bad curves (naming the curve), a piece
    /// that cannot fit one binding.
    pub fn prepare<C: CurveInput>(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        frame: &mut AdaptiveFrame,
        curves: &[C],
        options: &FlattenOptions,
    ) -> Result<()> {
        match C::input(curves) {
            Input::Segments(s) => self.prepare_items(device, queue, frame, s, options),
            Input::Packed(p) => self.prepare_items(device, queue, frame, p, options),
        }
    }

    /// [`AdaptiveEngine::prepare`] for any input the planner takes.
    pub(crate) fn prepare_items<T: PlanInput>(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        frame: &mut AdaptiveFrame,
        segments: &[T],
        options: &FlattenOptions,
    ) -> Result<()> {
        // A failed prepare leaves an empty frame, not the last frame's pieces; the plan is made
        // in the storage of the last one.
        frame.used = 0;
        let last = std::mem::take(&mut frame.plan);
        let mut plan = tolerance::plan_pieces_parallel(
            segments,
            options,
            tolerance::GPU_EPS,
            true,
            last,
            &mut frame.plan_runs,
        )?;
        // Cut into batches in the planned order; only where the classes are out of order (mixed
        // inputs) or a piece fails, sort and cut again (the same batches and errors as sorting
        // first, with one pass over the pieces on the common path).
        let batches = match self.batches(&plan, options, &mut frame.slots) {
            Ok((batches, true)) => batches,
            _ => {
                sort_by_class(&mut plan);
                self.batches(&plan, options, &mut frame.slots)?.0
            }
        };
        frame.plan = plan;
        frame.options = *options;
        let used = batches.len();
        if options.attributes.any() {
            for b in &batches {
                self.attribute_build(device, eval_build(b.class))?;
            }
        }
        if batches.iter().any(|b| b.plane) {
            self.plane_builds(device)?;
        }
        if !frame.keeps_parameters() {
            for b in &batches {
                self.drawing_build(device, b)?;
            }
        }
        for (b, slot) in batches.into_iter().zip(&mut frame.slots) {
            self.upload(device, queue, slot, b, options);
        }
        frame.used = used;
        Ok(())
    }

    /// Make evaluation build `b` (see [`eval_build`]) that writes attributes, unless made before.
    fn attribute_build(&self, device: &wgpu::Device, b: usize) -> Result<()> {
        util::lazy_pipeline(
            &self.eval_attributes[b],
            &self.counters,
            device,
            || eval_build_of(b),
            &[&self.group0, &self.group1],
        )
    }

    /// Make the plane builds (see [`AdaptiveEngine`]'s `plane`), unless made before.
    fn plane_builds(&self, device: &wgpu::Device) -> Result<()> {
        let layouts = [&self.group0, &self.group1];
        util::lazy_pipeline(
            &self.plane[0],
            &self.counters,
            device,
            || closed_walk_build(2),
            &layouts,
        )?;
        util::lazy_pipeline(
            &self.plane[1],
            &self.counters,
            device,
            || {
                let build = shaders::positions_only(eval_build_of(0));
                shaders::planar(shaders::polynomial(build))
            },
            &layouts,
        )
    }

    /// The walk for frames made for drawing only that batch `b` runs (see
    /// [`AdaptiveEngine::drawing`]), unless made before; the hull builds have none.
    fn drawing_build(&self, device: &wgpu::Device, b: &BatchPlan) -> Result<()> {
        let Some(i) = drawing_index(b.class, b.plane) else {
            return Ok(());
        };
        util::lazy_pipeline(
            &self.drawing[i],
            &self.counters,
            device,
            || shaders::without_parameters(closed_walk_build(i)),
            &[&self.group0, &self.group1],
        )
    }

    /// Split the pieces into batches whose buffers fit one binding and pack each into the
    /// storage of its slot (made where there are fewer), in one pass over them, and whether
    /// their classes are in order ([`sort_by_class`] would leave them as they are).
    fn batches(
        &self,
        plan: &PiecePlan,
        options: &FlattenOptions,
        slots: &mut Vec<Slot>,
    ) -> Result<(Vec<BatchPlan>, bool)> {
        let per_vertex: u64 = if options.attributes.any() { 32 } else { 16 };
        let mut batches: Vec<BatchPlan> = Vec::new();
        let (mut start, mut verts, mut pts) = (0usize, 0u64, 0u64);
        let mut class = 0;
        let mut plane = true;
        let mut in_order = true;
        // The packed pieces of batch k go to slot k, in the storage of its last upload, with
        // room for the pieces left but no more than a batch can hold: each has at least two
        // points of 16 bytes in the points binding (so many small batches reserve no more than
        // their pieces).
        let most = usize::try_from(self.max_binding / 32).unwrap_or(usize::MAX);
        let mut packed = slot_packing(slots, 0, plan.pieces.len().min(most));
        for (i, p) in plan.pieces.iter().enumerate() {
            let (v, n) = (vertex_bound(p, options), p.hom.len() as u64);
            let pieces = (i - start + 1) as u64;
            let c = piece_class(p);
            in_order &= c >= class;
            // A batch runs one kernel build: pieces are sorted by class (`sort_by_class`), so
            // cutting where the class changes makes at most one extra batch per class.
            let fits = (i == start || c == class)
                && (verts + v) * per_vertex <= self.max_binding
                && (pts + n) * 16 <= self.max_binding
                && pieces * 4 <= self.max_binding
                && verts + v <= u64::from(u32::MAX);
            if !fits {
                if i == start {
                    return Err(Error::InvalidArgument {
                        name: "tolerance",
                        reason: format!(
                            "a piece may need {v} vertices, over the {}-byte binding limit",
                            self.max_binding
                        ),
                    }
                    .in_segment(p.input));
                }
                batches.push(BatchPlan {
                    range: start..i,
                    class,
                    plane,
                });
                packed = slot_packing(slots, batches.len(), (plan.pieces.len() - i).min(most));
                start = i;
                verts = 0;
                pts = 0;
                plane = true;
            }
            class = c;
            plane &= plane_piece(p);
            verts += v;
            pts += n;
            pack_piece(p, options.cap, packed);
        }
        if start < plan.pieces.len() {
            batches.push(BatchPlan {
                range: start..plan.pieces.len(),
                class,
                plane,
            });
        }
        Ok((batches, in_order))
    }

    /// Upload one batch of pieces into `s`, rebuilding its bind groups only when a buffer grew.
    fn upload(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        s: &mut Slot,
        batch: BatchPlan,
        options: &FlattenOptions,
    ) {
        let c = &self.counters;
        let count = batch.range.len() as u32;
        // Packed by `batches`, in the storage of the slot's last upload: a warm frame allocates
        // nothing here.
        let packed = std::mem::take(&mut s.packed);
        let Packed {
            pieces,
            points,
            chord_offsets,
            capacity,
        } = &packed;
        let capacity = *capacity;
        let (px, py) = groups(count, 64, self.max_per_dim);
        let params = Params {
            segment_count: count,
            vertex_count: count,
            row_stride: px * 64,
            attributes: adaptive_params(count, options).attributes,
            ..Default::default()
        };
        let table_floats = capacity.max(1);
        let attributes = options.attributes.any();
        let n = u64::from(count);
        let mut grown = s
            .params
            .write(c, device, queue, bytemuck::bytes_of(&params));
        let ap = adaptive_params(count, options);
        grown |= s
            .adaptive_params
            .write(c, device, queue, bytemuck::bytes_of(&ap));
        grown |= s
            .points
            .write(c, device, queue, bytemuck::cast_slice(points));
        grown |= s
            .pieces_buf
            .write(c, device, queue, bytemuck::cast_slice(pieces));
        grown |= s
            .chord_offsets
            .write(c, device, queue, bytemuck::cast_slice(chord_offsets));
        grown |= s.counts.reserve(c, device, n * 4);
        let offsets_grown = s.offsets.reserve(c, device, n * 4);
        grown |= offsets_grown;
        grown |= s.tables.reserve(c, device, table_floats * 4);
        grown |= s.status.reserve(c, device, n * 4);
        grown |= s.draws.reserve(c, device, n.max(1) * 16);
        grown |= s.dispatch.reserve(c, device, 16);
        grown |= s.dispatch_copy.reserve(c, device, 16);
        grown |= s.positions.reserve(c, device, capacity * 16);
        if attributes {
            grown |= s.attributes.reserve(c, device, capacity * 32);
        }
        self.scan.prepare(
            (c, device, queue),
            &mut s.scan,
            (s.offsets.get(), count),
            offsets_grown,
        );
        let stale = !matches!(&s.binds, Some((_, a)) if *a == attributes);
        if grown || stale {
            s.binds = Some((self.bind(device, s, attributes), attributes));
        }
        s.pieces = batch.range;
        s.packed = packed;
        s.count = count;
        s.capacity = capacity as u32;
        s.class = batch.class;
        s.plane = batch.plane;
        s.has_attributes = attributes;
        s.piece_groups = (px, py);
    }

    fn bind(&self, device: &wgpu::Device, s: &Slot, attributes: bool) -> Binds {
        let c = &self.counters;
        let group0 = c.bind_group(
            device,
            "casteljau adaptive 0",
            &self.group0,
            &[
                s.params.get(),
                &self.dummy_read,
                s.points.get(),
                s.positions.get(),
                if attributes {
                    s.attributes.get()
                } else {
                    &self.dummy_write
                },
                &self.dummy_read,
                &self.dummy_read,
            ],
        );
        let group1 = |totals: &wgpu::Buffer| {
            c.bind_group(
                device,
                "casteljau adaptive 1",
                &self.group1,
                &[
                    s.adaptive_params.get(),
                    s.pieces_buf.get(),
                    s.counts.get(),
                    s.offsets.get(),
                    s.tables.get(),
                    s.status.get(),
                    s.draws.get(),
                    totals,
                    s.chord_offsets.get(),
                ],
            )
        };
        Binds {
            group0,
            group1: group1(s.dispatch.get()),
            group1_eval: group1(s.dispatch_copy.get()),
        }
    }

    /// Record every pass of `frame`'s prepared input into `encoder`: no allocation, no blocking.
    /// The buffers are valid once the encoder is submitted.
    pub fn record(&self, encoder: &mut wgpu::CommandEncoder, frame: &AdaptiveFrame) {
        let parameters = frame.keeps_parameters();
        for s in &frame.slots[..frame.used] {
            let Some((b, _)) = &s.binds else {
                continue;
            };
            let (px, py) = s.piece_groups;
            let pass = |encoder: &mut wgpu::CommandEncoder, name, pipeline| {
                let mut pass = util::compute_pass(encoder, name);
                pass.set_pipeline(pipeline);
                pass.set_bind_group(0, &b.group0, &[]);
                pass.set_bind_group(1, &b.group1, &[]);
                pass.dispatch_workgroups(px, py, 1);
            };
            // Made by `prepare` for every batch of plane pieces.
            let plane = |i: usize| {
                s.plane
                    .then(|| self.plane[i].get().expect("prepare made the plane builds"))
            };
            // Made by `prepare` for every batch of a frame for drawing only.
            let drawing = drawing_index(s.class, s.plane)
                .filter(|_| !parameters)
                .map(|i| {
                    self.drawing[i]
                        .get()
                        .expect("prepare made the drawing builds")
                });
            pass(
                encoder,
                "adaptive_walk",
                drawing.or(plane(0)).unwrap_or(&self.walk[s.class]),
            );
            let build = eval_build(s.class);
            let eval = match s.has_attributes {
                // Made by `prepare` for every batch that asks for attributes.
                true => self.eval_attributes[build]
                    .get()
                    .expect("prepare made this build"),
                false => plane(1).unwrap_or(&self.eval[build]),
            };
            // The walk wrote every piece's draw arguments at its slots: no scan, and the pieces
            // whose vertices it wrote too are skipped.
            if build == 0 {
                pass(encoder, "adaptive_walk_eval", eval);
                continue;
            }
            // One invocation per vertex: the scan for the search and the dispatch.
            let n = u64::from(s.count) * 4;
            encoder.copy_buffer_to_buffer(s.counts.get(), 0, s.offsets.get(), 0, n);
            self.scan.record(encoder, &s.scan, self.max_per_dim);
            pass(encoder, "adaptive_ranges", &self.ranges);
            encoder.copy_buffer_to_buffer(s.dispatch.get(), 0, s.dispatch_copy.get(), 0, 16);
            let mut pass = util::compute_pass(encoder, "adaptive_eval");
            pass.set_pipeline(eval);
            pass.set_bind_group(0, &b.group0, &[]);
            pass.set_bind_group(1, &b.group1_eval, &[]);
            pass.dispatch_workgroups_indirect(s.dispatch.get(), 4);
        }
    }

    /// Block until `frame` is read back (after its work was submitted), with the input segments
    /// clipped by the cap.
    pub fn read_back(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        frame: &AdaptiveFrame,
    ) -> Result<Flattening> {
        if !frame.keeps_parameters() {
            return Err(Error::InvalidArgument {
                name: "frame",
                reason: "it was made by AdaptiveFrame::for_drawing and keeps no parameters to read back; read back a frame made by AdaptiveFrame::new".into(),
            });
        }
        let per_piece = read_pieces(device, queue, frame)?;
        let flat = assemble(frame, &per_piece)?;
        super::uniform::check_finite(&flat.tessellation)?;
        Ok(flat)
    }

    /// Prepare, record, submit and read back: the blocking call.
    pub fn flatten(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        segments: &[Segment],
        options: &FlattenOptions,
    ) -> Result<Flattening> {
        self.flatten_in(device, queue, &mut AdaptiveFrame::new(), segments, options)
    }

    /// [`AdaptiveEngine::flatten`] in a caller's frame, for callers that flatten batch after
    /// batch: the frame's buffers are reused and grow only for a batch larger than any before.
    pub fn flatten_in(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        frame: &mut AdaptiveFrame,
        segments: &[Segment],
        options: &FlattenOptions,
    ) -> Result<Flattening> {
        util::scoped(device, || {
            self.prepare(device, queue, frame, segments, options)?;
            let mut encoder = device.create_command_encoder(&Default::default());
            self.record(&mut encoder, frame);
            queue.submit([encoder.finish()]);
            Ok(())
        })?;
        self.read_back(device, queue, frame)
    }
}

/// Read back every piece of `frame`: positions, attributes, parameters u and status.
fn read_pieces(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    frame: &AdaptiveFrame,
) -> Result<Vec<PieceData>> {
    let mut encoder = device.create_command_encoder(&Default::default());
    let staged: Vec<_> = frame.slots[..frame.used]
        .iter()
        .map(|c| {
            let s = |b: &wgpu::Buffer, e: &mut wgpu::CommandEncoder| staging_copy(device, e, b);
            (
                s(c.counts.get(), &mut encoder),
                s(c.status.get(), &mut encoder),
                s(c.tables.get(), &mut encoder),
                s(c.positions.get(), &mut encoder),
                c.has_attributes
                    .then(|| s(c.attributes.get(), &mut encoder)),
            )
        })
        .collect();
    queue.submit([encoder.finish()]);
    // Per global piece: (positions, attributes, u values).
    let mut per_piece: Vec<PieceData> = Vec::with_capacity(frame.plan.pieces.len());
    for (c, (counts, status, tables, positions, attrs)) in
        frame.slots[..frame.used].iter().zip(&staged)
    {
        let counts: Vec<u32> = bytemuck::cast_slice(&map_read(device, counts)?).to_vec();
        let status: Vec<u32> = bytemuck::cast_slice(&map_read(device, status)?).to_vec();
        let tables: Vec<f32> = bytemuck::cast_slice(&map_read(device, tables)?).to_vec();
        let pos: Vec<[f32; 4]> = bytemuck::cast_slice(&map_read(device, positions)?).to_vec();
        let att: Vec<VertexAttributes> = match attrs {
            Some(a) => bytemuck::cast_slice(&map_read(device, a)?).to_vec(),
            None => Vec::new(),
        };
        for local in 0..c.pieces.len() {
            // A piece's vertices start at its slots (its draw's first vertex).
            let o = c.packed.chord_offsets.get(local).map_or(0, |&o| o as usize);
            let n = counts[local] as usize;
            if o + n > c.capacity as usize {
                return Err(Error::Gpu(format!(
                    "piece {} wrote past the vertex capacity",
                    c.pieces.start + local
                )));
            }
            let chords = n as u32 - 1;
            let us = if status[local] & STATUS_WALK != 0 {
                let slots = c.packed.chord_offsets.get(local).and_then(|&first| {
                    let first = first as usize;
                    tables.get(first..first + n)
                });
                let slots = slots.ok_or_else(|| {
                    Error::Gpu(format!(
                        "piece {} reported more vertices than its parameter slots",
                        c.pieces.start + local
                    ))
                })?;
                slots.iter().map(|&u| f64::from(u)).collect()
            } else {
                // Uniform steps, as adaptive_walk_eval places them.
                (0..n as u32)
                    .map(|k| {
                        if k >= chords {
                            1.0
                        } else {
                            f64::from(k) / f64::from(chords)
                        }
                    })
                    .collect()
            };
            per_piece.push((
                pos[o..o + n].to_vec(),
                if att.is_empty() {
                    Vec::new()
                } else {
                    att[o..o + n].to_vec()
                },
                us,
                status[local],
            ));
        }
    }
    Ok(per_piece)
}

/// Per-segment samples from the pieces read back; the cap policy applies here.
fn assemble(frame: &AdaptiveFrame, per_piece: &[PieceData]) -> Result<Flattening> {
    let a = frame.options.attributes;
    let mut over = Vec::new();
    let mut segs = Vec::with_capacity(frame.plan.of_segment.len());
    for (i, range) in frame.plan.of_segment.iter().enumerate() {
        let mut s = SegmentSamples::default();
        let (mut tan, mut nor, mut cur) = (Vec::new(), Vec::new(), Vec::new());
        let mut capped = false;
        for (j, pi) in range.clone().enumerate() {
            let spec = &frame.plan.pieces[pi];
            let (pos, att, us, st) = &per_piece[pi];
            capped |= st & STATUS_OVER_CAP != 0;
            let first = usize::from(j > 0);
            for k in first..pos.len() {
                let p = pos[k];
                s.points.push(vec3(p));
                if a.t && !att.is_empty() {
                    s.t.push(att[k].tangent_t[3].into());
                } else {
                    s.t.push(spec.t0 + (spec.t1 - spec.t0) * us[k]);
                }
                if a.needs_derivatives() {
                    tan.push(vec3(att[k].tangent_t));
                    nor.push(vec3(att[k].normal_curvature));
                    cur.push(att[k].normal_curvature[3].into());
                }
            }
        }
        if a.needs_derivatives() {
            s.tangent = a.tangent.then_some(tan);
            s.normal = a.normal.then_some(nor);
            s.curvature = a.curvature.then_some(cur);
        }
        if capped {
            if frame.options.on_cap == CapPolicy::Error {
                return Err(tolerance::over_cap_error(i, frame.options.cap));
            }
            over.push(i);
        }
        segs.push(s);
    }
    Ok(Flattening {
        tessellation: Tessellation { segments: segs },
        capped: over,
    })
}

/// Vertices a piece may need: its guaranteed uniform count, within the cap.
fn vertex_bound(p: &tolerance::PieceSpec, options: &FlattenOptions) -> u64 {
    vertex_slots(p, options.cap)
}

/// [`vertex_bound`] for a cap `cap`: the slots a piece owns in `tables` and `positions`.
fn vertex_slots(p: &tolerance::PieceSpec, cap: u32) -> u64 {
    u64::from(p.uniform_chords.saturating_add(1).min(cap))
}

/// The batch class of a piece: 0 for the closed walk forms of polynomials, 1 for those of conics
/// (pieces whose [`tolerance::walk::WalkForm`] is a closed form), else (the hull walk) 2 + [`size_class`].
pub(crate) fn piece_class(p: &tolerance::PieceSpec) -> usize {
    use tolerance::walk::WalkForm;
    match p.form {
        WalkForm::Plane | WalkForm::Space => 0,
        WalkForm::Conic => 1,
        WalkForm::Hull => 2 + size_class(p),
    }
}

/// Whether a piece may take the plane builds (a batch takes them when all its pieces may):
/// polynomial (class 0), every control point with z = 0 and weight 1 (in f64, so also in f32).
fn plane_piece(p: &tolerance::PieceSpec) -> bool {
    piece_class(p) == 0 && p.hom.iter().all(|h| h.z == 0.0 && h.w == 1.0)
}

/// One batch of [`AdaptiveEngine::prepare`]: its pieces, their [`piece_class`], and whether
/// every one of them may take the plane builds ([`plane_piece`]).
struct BatchPlan {
    range: Range<usize>,
    class: usize,
    plane: bool,
}

/// The evaluation build of a batch of [`piece_class`] `class`: 0 `adaptive_walk_eval` (the
/// closed forms and hull pieces of at most 4 control points), 1 and 2 `adaptive_eval` for at
/// most 8 and any number of control points.
fn eval_build(class: usize) -> usize {
    class.saturating_sub(2)
}

/// Every shader build the engine may make (for the naga test of each).
#[cfg(test)]
pub(crate) fn every_build() -> Vec<ShaderBuild> {
    let sizes = [shaders::CUBIC_POINTS, shaders::SMALL_POINTS, MAX_POINTS];
    let mut all: Vec<ShaderBuild> = (0..2).map(closed_walk_build).collect();
    all.extend(sizes.map(|p| shaders::walk_build(p, true)));
    for b in 0..3 {
        all.push(eval_build_of(b));
        all.push(shaders::positions_only(eval_build_of(b)));
    }
    all.push(closed_walk_build(2));
    let plane_eval = shaders::positions_only(eval_build_of(0));
    all.push(shaders::planar(shaders::polynomial(plane_eval)));
    all.extend((0..3).map(|i| shaders::without_parameters(closed_walk_build(i))));
    all.push(ShaderBuild::new(Kernel::AdaptiveRanges));
    all
}

/// Evaluation build `b` (see [`eval_build`]), attributes included.
pub(crate) fn eval_build_of(b: usize) -> ShaderBuild {
    match b {
        0 => ShaderBuild::new(Kernel::AdaptiveWalkEval).points(shaders::CUBIC_POINTS),
        1 => ShaderBuild::new(Kernel::AdaptiveEval).points(shaders::SMALL_POINTS),
        _ => ShaderBuild::new(Kernel::AdaptiveEval),
    }
}

/// Order the pieces by [`piece_class`] (stable), so that a few high-degree pieces do not put every
/// piece of their batch on the slow build. A segment's pieces share one class, so each segment's
/// pieces stay contiguous; `of_segment` follows them.
pub(crate) fn sort_by_class(plan: &mut PiecePlan) {
    let classes: Vec<usize> = plan
        .of_segment
        .iter()
        .map(|r| plan.pieces.get(r.start).map_or(0, piece_class))
        .collect();
    if classes.windows(2).all(|w| w[0] <= w[1]) {
        return;
    }
    let mut order: Vec<usize> = (0..plan.of_segment.len()).collect();
    order.sort_by_key(|&i| classes[i]);
    let mut old: Vec<Option<tolerance::PieceSpec>> = std::mem::take(&mut plan.pieces)
        .into_iter()
        .map(Some)
        .collect();
    let mut of_segment = vec![0..0; plan.of_segment.len()];
    for i in order {
        let start = plan.pieces.len();
        for j in plan.of_segment[i].clone() {
            if let Some(p) = old[j].take() {
                plan.pieces.push(p);
            }
        }
        of_segment[i] = start..plan.pieces.len();
    }
    plan.of_segment = of_segment;
}

/// Which kernel build a piece needs: 0 for degree ≤ 3, 1 for degree ≤ 7, 2 otherwise (the
/// builds' private arrays hold 4, 8 and 32 points; lavapipe keeps them in memory).
pub(crate) fn size_class(p: &tolerance::PieceSpec) -> usize {
    let points = p.hom.len() as u32;
    if points <= shaders::CUBIC_POINTS {
        0
    } else if points <= shaders::SMALL_POINTS {
        1
    } else {
        2
    }
}

/// The GPU records and f32 control points of pieces.
#[cfg(test)]
pub(crate) fn pack_pieces(specs: &[tolerance::PieceSpec]) -> (Vec<Piece>, Vec<[f32; 4]>) {
    let mut p = Packed::default();
    for spec in specs {
        pack_piece(spec, u32::MAX, &mut p);
    }
    (p.pieces, p.points)
}

/// A batch's uploads, made in the pass that cuts the batches (`AdaptiveEngine::batches`).
#[derive(Default)]
struct Packed {
    pieces: Vec<Piece>,
    points: Vec<[f32; 4]>,
    /// Each piece's first slot in `tables` and `positions`: the exclusive prefix of its vertex
    /// bound (within `cap`).
    chord_offsets: Vec<u32>,
    /// The vertex slots of all pieces.
    capacity: u64,
}

/// The packing of slot `k` (made where `slots` has fewer), cleared, with room for `pieces`.
fn slot_packing(slots: &mut Vec<Slot>, k: usize, pieces: usize) -> &mut Packed {
    while slots.len() <= k {
        slots.push(Slot::new());
    }
    let packed = &mut slots[k].packed;
    packed.clear(pieces);
    packed
}

impl Packed {
    /// Empty, with room for `pieces` pieces of up to four points.
    fn clear(&mut self, pieces: usize) {
        self.pieces.clear();
        self.points.clear();
        self.chord_offsets.clear();
        self.capacity = 0;
        self.pieces.reserve(pieces);
        self.points.reserve(pieces * 4);
        self.chord_offsets.reserve(pieces);
    }
}

/// Append piece `p` to `out` (vertex slots within `cap`).
fn pack_piece(p: &tolerance::PieceSpec, cap: u32, out: &mut Packed) {
    let first = out.points.len() as u32;
    out.points
        .extend(p.hom.iter().map(|h| h.as_vec4().to_array()));
    out.pieces.push(Piece {
        first_point: first,
        degree: (p.hom.len() - 1) as u32,
        uniform_chords: p.uniform_chords,
        flags: if p.dim == Dim::Three { FLAG_3D } else { 0 },
        t0: p.t0 as f32,
        t1: p.t1 as f32,
        limit: p.limit as f32,
        _pad: 0,
        origin: p.origin.as_vec3().extend(p.scale as f32).to_array(),
    });
    // `batches` keeps the total within u32.
    out.chord_offsets.push(out.capacity as u32);
    out.capacity += vertex_slots(p, cap);
}

/// A closed forms' walk by the index of [`drawing_index`]: the polynomial build (`walk[0]`),
/// the build that also takes conics (`walk[1]`), the plane build (`plane[0]`).
pub(crate) fn closed_walk_build(i: usize) -> ShaderBuild {
    match i {
        0 => shaders::polynomial_walk_build(),
        1 => shaders::walk_build(shaders::CUBIC_POINTS, false),
        _ => shaders::planar(shaders::polynomial(shaders::polynomial_walk_build())),
    }
}

/// The index in [`AdaptiveEngine::drawing`] of the walk for drawing only of a batch of
/// [`piece_class`] `class` (`plane`: the plane build); none for the hull builds.
fn drawing_index(class: usize, plane: bool) -> Option<usize> {
    match (class, plane) {
        (0, true) => Some(2),
        (0 | 1, _) => Some(class),
        _ => None,
    }
}

/// The adaptive kernels' parameters for `count` pieces.
pub(crate) fn adaptive_params(count: u32, options: &FlattenOptions) -> AdaptiveParams {
    let a = options.attributes;
    AdaptiveParams {
        piece_count: count,
        cap: options.cap,
        attributes: (a.t as u32 * ATTR_T)
            | (a.tangent as u32 * ATTR_TANGENT)
            | (a.normal as u32 * ATTR_NORMAL)
            | (a.curvature as u32 * ATTR_CURVATURE),
        tolerance: options.tolerance as f32,
        ..Default::default()
    }
}

#[cfg(all(test, feature = "validate"))]
mod tests {
    use super::*;
    use crate::gpu::context::test_gpu;
    use crate::validate::random::{random_segments, RandomSpec};

    #[test]
    fn gpu_matches_its_twin_and_the_cpu_reference() {
        let Some(ctx) = test_gpu("gpu_matches_its_twin_and_the_cpu_reference") else {
            return;
        };
        let engine = AdaptiveEngine::new(&ctx.device).unwrap();
        let spec = RandomSpec {
            count: 400,
            seed: 31,
            max_degree: 7,
            offset: 500.0,
            rational: 0.4,
            three_d: 0.3,
            intervals: false,
            ..Default::default()
        };
        let segs = random_segments(&spec);
        let options = FlattenOptions::tolerance(0.25);
        let gpu = engine
            .flatten(&ctx.device, &ctx.queue, &segs, &options)
            .unwrap()
            .tessellation;
        let plan = tolerance::plan_pieces(&segs, &options, tolerance::GPU_EPS, true).unwrap();
        // Pieces with a closed form run the closed forms' walk, the others the hull walk.
        let (walked, hulls): (Vec<_>, Vec<_>) = plan
            .pieces
            .iter()
            .cloned()
            .partition(|p| p.form != tolerance::walk::WalkForm::Hull);
        assert!(!walked.is_empty() && !hulls.is_empty());
        let (pieces, points) = pack_pieces(&walked);
        let params = adaptive_params(pieces.len() as u32, &options);
        let walk_twin = crate::gpu::twin::flatten_walk(params, pieces, points, false);
        let (pieces, points) = pack_pieces(&hulls);
        let params = adaptive_params(pieces.len() as u32, &options);
        let twin = crate::gpu::twin::flatten_walk(params, pieces, points, true);
        let cpu = tolerance::flatten_cpu(&segs, &options)
            .unwrap()
            .tessellation;
        let gpu_lines: usize = gpu.segments.iter().map(|s| s.points.len() - 1).sum();
        let twin_lines: usize = twin
            .counts
            .iter()
            .chain(&walk_twin.counts)
            .map(|c| *c as usize - 1)
            .sum();
        let cpu_lines: usize = cpu.segments.iter().map(|s| s.points.len() - 1).sum();
        eprintln!("lines: GPU {gpu_lines}, f32 twin {twin_lines}, f64 reference {cpu_lines}");
        // f32 rounding may move a piece's count across a threshold; the totals stay within 1 %.
        assert!(
            gpu_lines.abs_diff(twin_lines) * 100 <= twin_lines,
            "GPU {gpu_lines} vs twin {twin_lines}"
        );
        assert!(
            gpu_lines.abs_diff(cpu_lines) * 100 <= cpu_lines,
            "GPU {gpu_lines} vs reference {cpu_lines}"
        );
        // Each piece's draw starts at its slots, and every vertex it draws was written (w = 1;
        // the slots start as zeros), whether by the walk or by an evaluation pass.
        for b in [&twin, &walk_twin] {
            for (i, d) in b.draws.iter().enumerate() {
                assert_eq!(
                    (d.vertex_count, d.first_vertex),
                    (b.counts[i], b.chord_offsets[i])
                );
                let first = d.first_vertex as usize;
                let drawn = &b.positions[first..first + d.vertex_count as usize];
                assert!(drawn.iter().all(|v| v[3] == 1.0), "piece {i}");
            }
        }
        assert!(walk_twin.status.iter().any(|s| s & STATUS_PLACED != 0));
        assert!(walk_twin.status.iter().any(|s| s & STATUS_WALK != 0));
        assert!(twin.status.iter().any(|s| s & STATUS_WALK != 0));
    }

    /// Plane polynomial input (z = 0, weights 1: lines, quadratics and cubics in 2D) takes the
    /// plane builds, made on its first frame; the GPU walks as its twin does and keeps the
    /// tolerance.
    #[test]
    fn plane_batches_take_the_plane_builds_and_match_the_twin() {
        let Some(ctx) = test_gpu("plane_batches_take_the_plane_builds_and_match_the_twin") else {
            return;
        };
        let engine = AdaptiveEngine::new(&ctx.device).unwrap();
        let segs = random_segments(&RandomSpec {
            count: 400,
            seed: 5,
            min_degree: 1,
            max_degree: 3,
            offset: 500.0,
            rational: 0.0,
            three_d: 0.0,
            intervals: false,
            ..Default::default()
        });
        let options = FlattenOptions::tolerance(0.25);
        let before = engine.stats().pipelines;
        let gpu = engine
            .flatten(&ctx.device, &ctx.queue, &segs, &options)
            .unwrap()
            .tessellation;
        assert_eq!(engine.stats().pipelines, before + 2, "the plane builds");
        let plan = tolerance::plan_pieces(&segs, &options, tolerance::GPU_EPS, true).unwrap();
        assert!(plan.pieces.iter().all(plane_piece));
        let (pieces, points) = pack_pieces(&plan.pieces);
        let params = adaptive_params(pieces.len() as u32, &options);
        let twin = crate::gpu::twin::flatten_walk(params, pieces, points, false);
        let gpu_lines: usize = gpu.segments.iter().map(|s| s.points.len() - 1).sum();
        let twin_lines: usize = twin.counts.iter().map(|c| *c as usize - 1).sum();
        eprintln!("plane lines: GPU {gpu_lines}, f32 twin {twin_lines}");
        assert!(
            gpu_lines.abs_diff(twin_lines) * 100 <= twin_lines,
            "GPU {gpu_lines} vs twin {twin_lines}"
        );
        let worst = segs
            .iter()
            .zip(&gpu.segments)
            .map(|(s, o)| tolerance::measured_deviation(s, o, 16))
            .fold(0.0, f64::max);
        assert!(worst <= 0.25, "worst deviation {worst}");
        // A second frame makes nothing.
        engine
            .flatten(&ctx.device, &ctx.queue, &segs, &options)
            .unwrap();
        assert_eq!(engine.stats().pipelines, before + 2);
    }

    /// Each chunk's draw arguments and the vertices they draw, read from the GPU buffers.
    fn drawn(
        ctx: &crate::gpu::GpuContext,
        frame: &AdaptiveFrame,
    ) -> Vec<(DrawArgs, Vec<[f32; 4]>)> {
        let (device, queue) = (&ctx.device, &ctx.queue);
        let mut out = Vec::new();
        for c in frame.chunks() {
            let mut encoder = device.create_command_encoder(&Default::default());
            let draws = util::staging_copy(device, &mut encoder, c.draws);
            let positions = util::staging_copy(device, &mut encoder, c.positions);
            queue.submit([encoder.finish()]);
            let draws: Vec<DrawArgs> =
                bytemuck::cast_slice(&util::map_read(device, &draws).unwrap()).to_vec();
            let positions: Vec<[f32; 4]> =
                bytemuck::cast_slice(&util::map_read(device, &positions).unwrap()).to_vec();
            for d in &draws[..c.pieces.len()] {
                let first = d.first_vertex as usize;
                out.push((
                    *d,
                    positions[first..first + d.vertex_count as usize].to_vec(),
                ));
            }
        }
        out
    }

    /// The plane walk stores x and y only: a slot's positions get z = 0 and w = 1 when made,
    /// and again when a batch of another kind (cubics in space, whose passes write z) had them.
    /// Through plane, space, plane and plane input in one frame, every frame draws what a fresh
    /// frame draws, and every vertex of a plane batch ends in z = 0, w = 1.
    /// `batches` packs each batch into its slot as it cuts them: on mixed input that comes out
    /// of class order (the sorted retry) and in small bindings (many batches), every used
    /// slot's packing is that of its pieces in the sorted plan, packed alone.
    #[test]
    fn each_batch_is_packed_as_its_pieces_of_the_sorted_plan() {
        let Some(ctx) = test_gpu("each_batch_is_packed_as_its_pieces_of_the_sorted_plan") else {
            return;
        };
        let (device, queue) = (&ctx.device, &ctx.queue);
        let engine = AdaptiveEngine::with_options(
            device,
            EngineOptions::default().max_binding_bytes(32 * 1024),
        )
        .unwrap();
        let segs = random_segments(&RandomSpec {
            count: 3000,
            seed: 23,
            max_degree: 7,
            rational: 0.3,
            three_d: 0.3,
            ..Default::default()
        });
        let options = FlattenOptions::tolerance(0.05);
        let classes = |pieces: &[tolerance::PieceSpec]| -> Vec<usize> {
            pieces.iter().map(piece_class).collect()
        };
        let planned = tolerance::plan_pieces(&segs, &options, tolerance::GPU_EPS, true).unwrap();
        assert!(
            !classes(&planned.pieces).is_sorted(),
            "the input should mix classes"
        );
        let mut frame = AdaptiveFrame::new();
        // Twice: the second in the storage of the first.
        for _ in 0..2 {
            engine
                .prepare(device, queue, &mut frame, &segs, &options)
                .unwrap();
            assert!(classes(&frame.plan.pieces).is_sorted());
            assert!(frame.used > 3, "{} batches", frame.used);
            let mut covered = 0;
            for s in &frame.slots[..frame.used] {
                let specs = &frame.plan.pieces[s.pieces.clone()];
                assert_eq!(s.pieces.start, covered);
                covered = s.pieces.end;
                let (pieces, points) = pack_pieces(specs);
                assert_eq!(s.packed.pieces, pieces);
                assert_eq!(s.packed.points, points);
                let mut first = 0;
                for (p, &o) in specs.iter().zip(&s.packed.chord_offsets) {
                    assert_eq!(u64::from(o), first);
                    first += vertex_slots(p, options.cap);
                }
                assert_eq!(s.packed.capacity, first);
                // Room reserved for no more pieces than a 32 KiB batch can hold.
                assert!(s.packed.pieces.capacity() <= 32 * 1024 / 32);
            }
            assert_eq!(covered, frame.plan.pieces.len());
        }
    }

    #[test]
    fn plane_slots_keep_z_0_and_w_1_after_batches_of_other_kinds() {
        let Some(ctx) = test_gpu("plane_slots_keep_z_0_and_w_1_after_batches_of_other_kinds")
        else {
            return;
        };
        let (device, queue) = (&ctx.device, &ctx.queue);
        let engine = AdaptiveEngine::new(device).unwrap();
        let spec = |seed, three_d| RandomSpec {
            count: 400,
            seed,
            min_degree: 3,
            max_degree: 3,
            rational: 0.0,
            three_d,
            offset: 50.0,
            intervals: false,
            ..Default::default()
        };
        let (plane, space) = (
            random_segments(&spec(11, 0.0)),
            random_segments(&spec(12, 1.0)),
        );
        let options = FlattenOptions::tolerance(0.1);
        let run = |frame: &mut AdaptiveFrame, segs: &[Segment]| {
            engine
                .prepare(device, queue, frame, segs, &options)
                .unwrap();
            let mut encoder = device.create_command_encoder(&Default::default());
            engine.record(&mut encoder, frame);
            queue.submit([encoder.finish()]);
            drawn(&ctx, frame)
        };
        let mut frame = AdaptiveFrame::for_drawing();
        for (segs, is_plane) in [
            (&plane, true),
            (&space, false),
            (&plane, true),
            (&plane, true),
        ] {
            let got = run(&mut frame, segs);
            assert_eq!(frame.used, 1);
            assert_eq!(frame.slots[0].plane, is_plane);
            assert_eq!(got, run(&mut AdaptiveFrame::for_drawing(), segs));
            let mut vertices = got.iter().flat_map(|(_, v)| v);
            if is_plane {
                assert!(vertices.all(|p| p[2] == 0.0 && p[3] == 1.0));
            } else {
                assert!(vertices.any(|p| p[2] != 0.0));
            }
        }
    }

    #[test]
    fn frames_for_drawing_draw_what_frames_that_keep_parameters_draw() {
        let Some(ctx) = test_gpu("frames_for_drawing_draw_what_frames_that_keep_parameters_draw")
        else {
            return;
        };
        let (device, queue) = (&ctx.device, &ctx.queue);
        let engine = AdaptiveEngine::new(device).unwrap();
        // Plane cubics (the plane build), then lines to degree 7 in the plane and in space,
        // rational or not (the closed forms' builds for polynomials and conics, and the hulls).
        let mut segs = random_segments(&RandomSpec {
            count: 300,
            seed: 8,
            min_degree: 3,
            max_degree: 3,
            rational: 0.0,
            three_d: 0.0,
            offset: 500.0,
            intervals: false,
            ..Default::default()
        });
        let plane_only = segs.clone();
        segs.extend(random_segments(&RandomSpec {
            count: 300,
            seed: 9,
            max_degree: 7,
            rational: 0.4,
            three_d: 0.3,
            intervals: false,
            ..Default::default()
        }));
        let options = FlattenOptions::tolerance(0.1);
        let (mut kept, mut drawing) = (AdaptiveFrame::new(), AdaptiveFrame::for_drawing());
        for segs in [&plane_only, &segs] {
            for frame in [&mut kept, &mut drawing] {
                engine
                    .prepare(device, queue, frame, segs, &options)
                    .unwrap();
                let mut encoder = device.create_command_encoder(&Default::default());
                engine.record(&mut encoder, frame);
                queue.submit([encoder.finish()]);
            }
            let (a, b) = (drawn(&ctx, &kept), drawn(&ctx, &drawing));
            let pieces = kept.plan.pieces.len();
            assert_eq!(a.len(), pieces);
            assert!(a.iter().all(|(d, v)| d.vertex_count >= 2 && v.len() >= 2));
            assert_eq!(a, b, "{} segments", segs.len());
            if segs.len() == plane_only.len() {
                assert!(drawing.used == 1 && drawing.slots[0].plane);
                // Fresh buffers (zeros): the frame for drawing writes no parameter, the frame
                // that keeps them a 1.0 at each piece's end.
                let tables = |f: &AdaptiveFrame| -> Vec<f32> {
                    let mut all = Vec::new();
                    for s in &f.slots[..f.used] {
                        let mut encoder = device.create_command_encoder(&Default::default());
                        let b = util::staging_copy(device, &mut encoder, s.tables.get());
                        queue.submit([encoder.finish()]);
                        all.extend(bytemuck::cast_slice::<u8, f32>(
                            &util::map_read(device, &b).unwrap(),
                        ));
                    }
                    all
                };
                assert!(tables(&drawing).iter().all(|&u| u == 0.0));
                let ends = tables(&kept).iter().filter(|&&u| u == 1.0).count();
                assert_eq!(ends, plane_only.len());
            }
        }
        assert!(drawing.chunks().len() > 1, "one build only");
        assert!(engine.drawing.iter().all(|p| p.get().is_some()));
        // Its parameters are not kept: read-back names the constructor to use.
        let e = engine.read_back(device, queue, &drawing).unwrap_err();
        assert!(e.to_string().contains("AdaptiveFrame::new"), "{e}");
        // Attributes need the parameters, so such a frame keeps them and reads back.
        let with_t = options.attributes(crate::eval::AttributeSet {
            t: true,
            ..crate::eval::AttributeSet::NONE
        });
        engine
            .prepare(device, queue, &mut drawing, &segs, &with_t)
            .unwrap();
        let mut encoder = device.create_command_encoder(&Default::default());
        engine.record(&mut encoder, &drawing);
        queue.submit([encoder.finish()]);
        let back = engine.read_back(device, queue, &drawing).unwrap();
        let fresh = engine.flatten(device, queue, &segs, &with_t).unwrap();
        assert_eq!(back, fresh);
    }

    /// A renderer's device with wgpu's default limits (8 storage buffers per stage) gets an error
    /// that names the limit and what the engine needs, not wgpu's bare "GPU error".
    #[test]
    fn a_device_with_too_few_storage_buffers_gets_an_error_naming_the_limit() {
        if test_gpu("a_device_with_too_few_storage_buffers_gets_an_error_naming_the_limit")
            .is_none()
        {
            return;
        }
        let ctx = crate::gpu::GpuContext::headless_with_limits(wgpu::Limits::default()).unwrap();
        let Err(e) = AdaptiveEngine::new(&ctx.device) else {
            panic!("an engine on a device with 8 storage buffers per stage");
        };
        let message = e.to_string();
        assert!(
            message.contains("max_storage_buffers_per_shader_stage")
                && message.contains("binds 14 storage buffers")
                && message.contains("allows 8"),
            "{message}"
        );
    }

    /// The hull walk to degree 31, one degree per batch and all degrees in one batch: the GPU
    /// walks every piece as its twin does (lavapipe cuts the loops of an invocation after 65 535
    /// iterations in all; the hull builds stay within that) and keeps the tolerance.
    #[test]
    fn the_hull_walk_matches_its_twin_and_keeps_the_tolerance_to_degree_31() {
        let Some(ctx) =
            test_gpu("the_hull_walk_matches_its_twin_and_keeps_the_tolerance_to_degree_31")
        else {
            return;
        };
        let engine = AdaptiveEngine::new(&ctx.device).unwrap();
        let options = FlattenOptions::tolerance(0.25);
        let degrees = |min_degree, max_degree| {
            random_segments(&RandomSpec {
                count: 40,
                seed: 3,
                min_degree,
                max_degree,
                rational: 0.3,
                three_d: 0.3,
                intervals: false,
                ..Default::default()
            })
        };
        for segs in [
            degrees(8, 8),
            degrees(16, 16),
            degrees(31, 31),
            degrees(4, 31),
        ] {
            let mut frame = AdaptiveFrame::new();
            engine
                .prepare(&ctx.device, &ctx.queue, &mut frame, &segs, &options)
                .unwrap();
            let mut encoder = ctx.device.create_command_encoder(&Default::default());
            engine.record(&mut encoder, &frame);
            ctx.queue.submit([encoder.finish()]);
            let gpu = read_pieces(&ctx.device, &ctx.queue, &frame).unwrap();
            let flat = engine.read_back(&ctx.device, &ctx.queue, &frame).unwrap();
            let hulls: Vec<_> = frame
                .plan
                .pieces
                .iter()
                .filter(|p| p.form == tolerance::walk::WalkForm::Hull)
                .cloned()
                .collect();
            let (pieces, points) = pack_pieces(&hulls);
            let params = adaptive_params(pieces.len() as u32, &options);
            let twin = crate::gpu::twin::flatten_walk(params, pieces, points, true);
            let gpu_walked = gpu.iter().filter(|p| p.3 & STATUS_WALK != 0).count();
            let twin_walked = twin
                .status
                .iter()
                .filter(|s| **s & STATUS_WALK != 0)
                .count();
            let gpu_vertices: usize = gpu.iter().map(|p| p.0.len()).sum();
            let twin_vertices: usize = twin.counts.iter().map(|c| *c as usize).sum();
            let worst = segs
                .iter()
                .zip(&flat.tessellation.segments)
                .map(|(s, o)| tolerance::measured_deviation(s, o, 16))
                .fold(0.0, f64::max);
            let n = crate::cpu::curve::Curve::degree(&segs[0]);
            eprintln!("from degree {n}: walked GPU {gpu_walked}, twin {twin_walked} of {}; vertices GPU {gpu_vertices}, twin {twin_vertices}; worst / tol {:.3}", gpu.len(), worst / 0.25);
            assert_eq!(gpu.len(), hulls.len());
            assert!(
                gpu_walked + 1 >= twin_walked,
                "from degree {n}: {gpu_walked} walked, twin {twin_walked}"
            );
            assert!(
                gpu_vertices.abs_diff(twin_vertices) * 100 <= twin_vertices,
                "from degree {n}"
            );
            assert!(worst <= 0.25, "from degree {n}: {worst}");
        }
    }
}
