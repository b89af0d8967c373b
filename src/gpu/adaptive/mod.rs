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
use super::util::{self, binding_limits, groups, map_read, staging_copy};
use super::PositionFormat;
use super::{EngineOptions, Kernel, Variants};
use crate::cpu::curve::Dim;
use crate::cpu::segment::Segment;
use crate::error::{Error, Result};
use crate::eval::{SegmentSamples, Tessellation};
use crate::tolerance::{self, CapPolicy, FlattenOptions, Flattening, PiecePlan, PlanInput};
use std::ops::Range;
use std::sync::OnceLock;

mod batches;
pub(crate) use batches::*;
#[cfg(all(test, feature = "validate"))]
mod tests;

/// One piece read back: positions, attributes, parameters u, status.
type PieceData = (Vec<[f32; 4]>, Vec<VertexAttributes>, Vec<f64>, u32);

/// Pipelines of adaptive tessellation and of the scan on one device.
pub struct AdaptiveEngine {
    /// The bind group layouts of the passes, each within WebGPU's default of 8 storage buffers.
    layouts: PassLayouts,
    /// The walk (`adaptive_walk`) by [`piece_class`]: the closed forms for polynomials (lines,
    /// quadratics, cubics) and for conics, then the hull builds for at most 4
    /// ([`shaders::CUBIC_POINTS`]), 8 ([`shaders::SMALL_POINTS`]) and any number of control
    /// points.
    walk: [wgpu::ComputePipeline; 5],
    /// The evaluation passes (writing attributes where a frame asks for them: their position-only
    /// builds gained nothing measurable, BENCHMARKS.md, "Shader builds"), by [`eval_build`]: `adaptive_walk_eval` (degree ≤ 3 build) for the vertices of the closed
    /// forms' batches and of hull batches of at most 4 control points, one invocation per piece;
    /// `adaptive_eval` for at most 8 and any number of control points, for the other hull
    /// batches, one invocation per vertex (lavapipe ends an invocation's loops after 65 535
    /// iterations in all, which a loop over a high-degree piece's vertices would reach).
    eval: [wgpu::ComputePipeline; 3],
    /// The polynomial walk and `adaptive_walk_eval` (positions only) for batches of plane
    /// pieces with weights of 1 (`Slot::plane`), weight and z compiled out
    /// ([`shaders::planar`], [`shaders::polynomial`]): made on the first frame that has one.
    plane: [OnceLock<wgpu::ComputePipeline>; 2],
    /// The closed forms' walks for frames made for drawing only, no parameter u written
    /// ([`shaders::without_parameters`]): `walk[0]`, `walk[1]` and `plane[0]` so built, each made
    /// on the first such frame that has a batch for it.
    drawing: [OnceLock<wgpu::ComputePipeline>; 3],
    /// Every build above storing positions as vec2, by [`Pipe::index`], for frames with
    /// [`PositionFormat::Vec2`]: each made on the first such frame that has a batch for it.
    vec2: [OnceLock<wgpu::ComputePipeline>; Pipe::COUNT],
    /// `adaptive_ranges` (which writes no position: the same build for both formats).
    ranges: wgpu::ComputePipeline,
    scan: Scan,
    dummy_write: wgpu::Buffer,
    max_binding: u64,
    /// The specialized builds this engine may pick.
    variants: Variants,
    max_per_dim: u32,
    counters: Counters,
}

/// Where one of the engine's pipelines is ([`AdaptiveEngine::built`]).
enum Built<'a> {
    /// Made with the engine.
    Made(&'a wgpu::ComputePipeline),
    /// Made by the first `prepare` that has a batch for it.
    Lazy(&'a OnceLock<wgpu::ComputePipeline>),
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

/// The bind groups of one slot, one per layout of [`PassLayouts`].
struct Binds {
    positions: wgpu::BindGroup,
    with_attributes: wgpu::BindGroup,
    walk: wgpu::BindGroup,
    walk_eval: wgpu::BindGroup,
    eval: wgpu::BindGroup,
    ranges: wgpu::BindGroup,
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
    /// How the positions are stored ([`AdaptiveFrame::with_positions`]).
    positions: PositionFormat,
}

impl AdaptiveFrame {
    /// An empty frame; buffers are created by the first [`AdaptiveEngine::prepare`]. It keeps
    /// every vertex's parameter u, so that [`AdaptiveEngine::read_back`] can return it.
    pub fn new() -> Self {
        Self::default()
    }

    /// An empty frame for drawing only: its chunks get their vertices and draw arguments, and
    /// the walk writes no parameter u for the pieces it places (the only output that a
    /// renderer drawing the line strips does not read; on a software rasterizer its stores cost
    /// about a tenth of the adaptive frame: BENCHMARKS.md, "Shader builds").
    /// [`AdaptiveEngine::read_back`] refuses such a frame, unless it was prepared with
    /// attributes (which need the parameters and keep them).
    pub fn for_drawing() -> Self {
        AdaptiveFrame {
            drawing_only: true,
            ..Self::default()
        }
    }

    /// An empty frame of the same kind (for drawing or not) storing positions as `format`:
    /// [`PositionFormat::Vec4`] (x, y, z, 1) by default, or [`PositionFormat::Vec2`] (x, y),
    /// half the bytes stored and drawn, for 2D curves only ([`AdaptiveEngine::prepare`]
    /// refuses a 3D segment, naming it). Its chunks say which ([`AdaptiveChunk::format`]);
    /// [`AdaptiveEngine::read_back`] gives z = 0. Whatever this frame held is dropped: the next
    /// prepare makes its buffers (and the builds of that format) anew.
    pub fn with_positions(self, format: PositionFormat) -> Self {
        AdaptiveFrame {
            drawing_only: self.drawing_only,
            positions: format,
            ..Self::default()
        }
    }

    /// How this frame stores positions.
    pub fn position_format(&self) -> PositionFormat {
        self.positions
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
            format: self.positions,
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
    /// Positions (`vec4<f32>` per vertex, or `vec2<f32>` as `format` says), `VERTEX | STORAGE`;
    /// holds `capacity` vertices, of which the draw arguments say how many are used.
    pub positions: &'a wgpu::Buffer,
    /// How `positions` stores each vertex (its stride and vertex format).
    pub format: PositionFormat,
    /// Attributes when requested.
    pub attributes: Option<&'a wgpu::Buffer>,
    /// One `DrawIndirectArgs` per piece (its line strip: a piece's vertices start at its own
    /// slots, and the slots past its count hold nothing to draw): draw with
    /// `multi_draw_indirect(draws, 0, pieces.len())`. Usage `INDIRECT | STORAGE`.
    pub draws: &'a wgpu::Buffer,
    /// Vertex capacity of `positions`.
    pub capacity: u32,
}

/// The bind group layouts of the adaptive passes (`shaders/adaptive_shared.wgsl` declares every
/// binding; each layout holds those its passes use, so that no pass binds more than
/// [`PassLayouts::MOST_STORAGE`] storage buffers).
struct PassLayouts {
    /// Group 0 of the walk and the ranges: params, points, positions.
    positions: wgpu::BindGroupLayout,
    /// Group 0 of the evaluation passes: the same and attributes.
    with_attributes: wgpu::BindGroupLayout,
    /// Group 1 of `adaptive_walk`: pieces, counts, tables, status, draws, chord offsets.
    walk: wgpu::BindGroupLayout,
    /// Group 1 of `adaptive_walk_eval`: pieces, counts, tables, status, chord offsets.
    walk_eval: wgpu::BindGroupLayout,
    /// Group 1 of `adaptive_eval`: pieces, offsets (with their total), tables, status, chord
    /// offsets.
    eval: wgpu::BindGroupLayout,
    /// Group 1 of `adaptive_ranges`: counts, offsets, dispatch.
    ranges: wgpu::BindGroupLayout,
}

impl PassLayouts {
    /// The most storage buffers one pass binds (WebGPU's default limit).
    const MOST_STORAGE: usize = 8;

    fn new(device: &wgpu::Device) -> Self {
        use util::{storage, uniform_entry};
        let l = |name, entries: &[wgpu::BindGroupLayoutEntry]| util::layout(device, name, entries);
        // Access as the WGSL declares it: points, pieces and chord offsets read-only.
        let (points, positions, attributes) =
            (storage(2, true), storage(3, false), storage(4, false));
        let (pieces, counts, offsets) = (storage(1, true), storage(2, false), storage(3, false));
        let (tables, status, draws) = (storage(4, false), storage(5, false), storage(6, false));
        let (dispatch, chord_offsets) = (storage(7, false), storage(8, true));
        let u = uniform_entry(0);
        PassLayouts {
            positions: l("casteljau adaptive 0", &[u, points, positions]),
            with_attributes: l(
                "casteljau adaptive 0 (attributes)",
                &[u, points, positions, attributes],
            ),
            walk: l(
                "casteljau adaptive walk",
                &[u, pieces, counts, tables, status, draws, chord_offsets],
            ),
            walk_eval: l(
                "casteljau adaptive walk eval",
                &[u, pieces, counts, tables, status, chord_offsets],
            ),
            eval: l(
                "casteljau adaptive eval",
                &[u, pieces, offsets, tables, status, chord_offsets],
            ),
            ranges: l("casteljau adaptive ranges", &[u, counts, offsets, dispatch]),
        }
    }

    /// Groups 0 and 1 of `kernel`'s pipelines.
    fn of(&self, kernel: Kernel) -> [&wgpu::BindGroupLayout; 2] {
        match kernel {
            Kernel::AdaptiveWalkEval => [&self.with_attributes, &self.walk_eval],
            Kernel::AdaptiveEval => [&self.with_attributes, &self.eval],
            Kernel::AdaptiveRanges => [&self.positions, &self.ranges],
            _ => [&self.positions, &self.walk],
        }
    }
}

impl AdaptiveEngine {
    /// Build the pipelines on `device` with default options.
    pub fn new(device: &wgpu::Device) -> Result<Self> {
        Self::with_options(device, EngineOptions::default())
    }

    /// Build the pipelines on `device` (blocks for the validation result). Every pass binds at
    /// most 8 storage buffers, so a device made with `wgpu::Limits::default()` (WebGPU's
    /// baseline) serves. Errors: a device that allows fewer, naming the limit; wgpu's
    /// validation errors.
    pub fn with_options(device: &wgpu::Device, options: EngineOptions) -> Result<Self> {
        util::check_storage_buffers(device, "the adaptive engine", PassLayouts::MOST_STORAGE)?;
        util::scoped(device, || {
            let counters = Counters::default();
            let layouts = PassLayouts::new(device);
            let pipeline = |build: ShaderBuild| {
                let pair = layouts.of(build.kernel);
                util::compute_pipeline(&counters, device, &build, &pair)
            };
            let walk = walk_builds().map(pipeline);
            let eval = [0, 1, 2].map(|b| pipeline(eval_build_of(b)));
            let ranges = pipeline(ShaderBuild::new(Kernel::AdaptiveRanges));
            let scan = Scan::new(&counters, device);
            // Bound where a frame asks for no attributes.
            let dummy_write = counters.buffer(
                device,
                "casteljau unused output",
                64,
                wgpu::BufferUsages::STORAGE,
            );
            let (max_binding, max_per_dim) = binding_limits(device, options.max_binding_bytes);
            Ok(Self {
                layouts,
                walk,
                eval,
                plane: Default::default(),
                drawing: Default::default(),
                vec2: Default::default(),
                ranges,
                scan,
                dummy_write,
                max_binding,
                variants: options.variants,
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
            Input::Segments(s) => {
                if let Err(e) = frame.positions.check(s) {
                    frame.used = 0;
                    return Err(e);
                }
                self.prepare_items(device, queue, frame, s, options)
            }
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
        // The builds the batches run that are made on first use.
        let (parameters, format) = (frame.keeps_parameters(), frame.positions);
        for b in &batches {
            let (walk, eval) = self.pipes(b.class, b.plane, options.attributes.any(), parameters);
            for pipe in [walk, eval] {
                if let Built::Lazy(cell) = self.built(pipe, format) {
                    let build = match format {
                        PositionFormat::Vec4 => pipe.build(),
                        PositionFormat::Vec2 => pipe.build().vec2_positions(),
                    };
                    let layouts = self.layouts.of(build.kernel);
                    util::lazy_pipeline(cell, &self.counters, device, || build, &layouts)?;
                }
            }
        }
        let stride = frame.positions.stride();
        for (b, slot) in batches.into_iter().zip(&mut frame.slots) {
            self.upload(device, queue, slot, b, options, stride);
        }
        frame.used = used;
        Ok(())
    }

    /// The batch class of piece `p` ([`piece_class`]), the hull's small classes merged into the
    /// general one without [`Variants::small`].
    fn class_of(&self, p: &tolerance::PieceSpec) -> usize {
        match piece_class(p) {
            2 | 3 if !self.variants.small => 4,
            c => c,
        }
    }

    /// The walk build of a batch of class `class`: its own, or without
    /// [`Variants::polynomial_walk`] the closed forms' build with conics for polynomials too.
    fn walk_class(&self, class: usize) -> usize {
        if class == 0 && !self.variants.polynomial_walk {
            1
        } else {
            class
        }
    }

    /// The walk's and the evaluation's pipelines of a batch of `class` (plane pieces, with
    /// attributes, in a frame that keeps the parameters u or not), as [`AdaptiveEngine::record`]
    /// runs them.
    fn pipes(&self, class: usize, plane: bool, attributes: bool, parameters: bool) -> (Pipe, Pipe) {
        let walk = self.walk_class(class);
        let walk = match drawing_index(walk, plane) {
            Some(i) if !parameters && self.variants.drawing_walk => Pipe::Drawing(i),
            _ if plane => Pipe::PlaneWalk,
            _ => Pipe::Walk(walk),
        };
        let build = eval_build(class);
        let eval = if plane && !attributes {
            Pipe::PlaneEval
        } else {
            Pipe::Eval(build)
        };
        (walk, eval)
    }

    /// Where the pipeline of `pipe` storing positions as `format` is: made with the engine (the
    /// walk and evaluation builds, vec4), or in a cell that `prepare` fills on first use.
    fn built(&self, pipe: Pipe, format: PositionFormat) -> Built<'_> {
        match (format, pipe) {
            (PositionFormat::Vec2, _) => Built::Lazy(&self.vec2[pipe.index()]),
            (_, Pipe::Walk(i)) => Built::Made(&self.walk[i]),
            (_, Pipe::Eval(i)) => Built::Made(&self.eval[i]),
            (_, Pipe::PlaneWalk) => Built::Lazy(&self.plane[0]),
            (_, Pipe::PlaneEval) => Built::Lazy(&self.plane[1]),
            (_, Pipe::Drawing(i)) => Built::Lazy(&self.drawing[i]),
        }
    }

    /// The pipeline of `pipe` storing positions as `format`: made by `prepare` for every batch
    /// that runs it.
    fn pipeline(&self, pipe: Pipe, format: PositionFormat) -> &wgpu::ComputePipeline {
        match self.built(pipe, format) {
            Built::Made(p) => p,
            Built::Lazy(cell) => cell.get().expect("prepare made the builds of every batch"),
        }
    }

    /// Split the pieces into batches whose buffers fit one binding and pack each into the
    /// storage of its slot (made where there are fewer), in one pass over them, and whether
    /// their classes are in order ([`sort_by_class`] would leave them as they are); at the first
    /// piece out of order it stops there (the batches so far are then not used).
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
        // The packed pieces of batch k go to slot k, in the storage of its last upload, with
        // room for the pieces left but no more than a batch can hold: each has at least two
        // points of 16 bytes in the points binding (so many small batches reserve no more than
        // their pieces).
        let most = usize::try_from(self.max_binding / 32).unwrap_or(usize::MAX);
        let mut packed = slot_packing(slots, 0, plan.pieces.len().min(most));
        for (i, p) in plan.pieces.iter().enumerate() {
            let (v, n) = (vertex_bound(p, options), p.hom.len() as u64);
            let pieces = (i - start + 1) as u64;
            let c = self.class_of(p);
            if c < class {
                // Out of order (mixed input): the caller sorts and cuts again, so stop here
                // rather than pack the rest into a batch per change of class.
                return Ok((batches, false));
            }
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
            plane &= self.variants.plane && plane_piece(p);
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
        Ok((batches, true))
    }

    /// Upload one batch of pieces into `s`, rebuilding its bind groups only when a buffer grew.
    fn upload(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        s: &mut Slot,
        batch: BatchPlan,
        options: &FlattenOptions,
        position_stride: u64,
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
        // The scanned counts, and their total after them (`adaptive_ranges`).
        let offsets_grown = s.offsets.reserve(c, device, (n + 1) * 4);
        grown |= offsets_grown;
        grown |= s.tables.reserve(c, device, table_floats * 4);
        grown |= s.status.reserve(c, device, n * 4);
        grown |= s.draws.reserve(c, device, n.max(1) * 16);
        grown |= s.dispatch.reserve(c, device, 16);
        grown |= s.positions.reserve(c, device, capacity * position_stride);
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
        let l = &self.layouts;
        let group = |name, layout, buffers: &[(u32, &wgpu::Buffer)]| {
            c.bind_group_at(device, name, layout, buffers)
        };
        let attributes = if attributes {
            s.attributes.get()
        } else {
            &self.dummy_write
        };
        let (params, points, positions) = (s.params.get(), s.points.get(), s.positions.get());
        let (ap, pieces, counts) = (s.adaptive_params.get(), s.pieces_buf.get(), s.counts.get());
        let (offsets, tables, status) = (s.offsets.get(), s.tables.get(), s.status.get());
        let chord_offsets = s.chord_offsets.get();
        Binds {
            positions: group(
                "casteljau adaptive 0",
                &l.positions,
                &[(0, params), (2, points), (3, positions)],
            ),
            with_attributes: group(
                "casteljau adaptive 0 (attributes)",
                &l.with_attributes,
                &[(0, params), (2, points), (3, positions), (4, attributes)],
            ),
            walk: group(
                "casteljau adaptive walk",
                &l.walk,
                &[
                    (0, ap),
                    (1, pieces),
                    (2, counts),
                    (4, tables),
                    (5, status),
                    (6, s.draws.get()),
                    (8, chord_offsets),
                ],
            ),
            walk_eval: group(
                "casteljau adaptive walk eval",
                &l.walk_eval,
                &[
                    (0, ap),
                    (1, pieces),
                    (2, counts),
                    (4, tables),
                    (5, status),
                    (8, chord_offsets),
                ],
            ),
            eval: group(
                "casteljau adaptive eval",
                &l.eval,
                &[
                    (0, ap),
                    (1, pieces),
                    (3, offsets),
                    (4, tables),
                    (5, status),
                    (8, chord_offsets),
                ],
            ),
            ranges: group(
                "casteljau adaptive ranges",
                &l.ranges,
                &[(0, ap), (2, counts), (3, offsets), (7, s.dispatch.get())],
            ),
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
            // One invocation per piece, with the pass's groups 0 and 1 (see `PassLayouts`).
            let pass =
                |encoder: &mut wgpu::CommandEncoder,
                 name,
                 pipeline,
                 (group0, group1): (&wgpu::BindGroup, &wgpu::BindGroup)| {
                    let mut pass = util::compute_pass(encoder, name);
                    pass.set_pipeline(pipeline);
                    pass.set_bind_group(0, group0, &[]);
                    pass.set_bind_group(1, group1, &[]);
                    pass.dispatch_workgroups(px, py, 1);
                };
            // Made by `prepare` for every batch that runs them.
            let (walk, eval) = self.pipes(s.class, s.plane, s.has_attributes, parameters);
            let (walk, eval) = (
                self.pipeline(walk, frame.positions),
                self.pipeline(eval, frame.positions),
            );
            pass(encoder, "adaptive_walk", walk, (&b.positions, &b.walk));
            let build = eval_build(s.class);
            // The walk wrote every piece's draw arguments at its slots: no scan, and the pieces
            // whose vertices it wrote too are skipped.
            if build == 0 {
                let groups = (&b.with_attributes, &b.walk_eval);
                pass(encoder, "adaptive_walk_eval", eval, groups);
                continue;
            }
            // One invocation per vertex: the scan for the search and the dispatch.
            let n = u64::from(s.count) * 4;
            encoder.copy_buffer_to_buffer(s.counts.get(), 0, s.offsets.get(), 0, n);
            self.scan.record(encoder, &s.scan, self.max_per_dim);
            let groups = (&b.positions, &b.ranges);
            pass(encoder, "adaptive_ranges", &self.ranges, groups);
            let mut pass = util::compute_pass(encoder, "adaptive_eval");
            pass.set_pipeline(eval);
            pass.set_bind_group(0, &b.with_attributes, &[]);
            pass.set_bind_group(1, &b.eval, &[]);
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
        let pos = frame.positions.read(&map_read(device, positions)?);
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
