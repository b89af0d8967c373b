//! GPU stroke expansion: the centreline flattened by the adaptive kernels, then per piece a count
//! pass (`shaders/stroke_count.wgsl`), a scan, and a write pass (`shaders/stroke_write.wgsl`) of
//! triangles into a buffer the host sized from a proved bound, so that nothing is dropped (Vello
//! drops geometry when its buffers overflow). The output is a triangle list (`vec4<f32>` per
//! vertex, counter-clockwise with y up) whose union is the stroke: draw it directly when opaque,
//! or into a stencil (increment, saturating) and cover for translucent paint. The geometry is
//! that of [`crate::stroke`] (the f64 reference, with the proofs). Dashes are cut on the host at
//! exact arc length by [`crate::stroke::dash_subpaths`] (zero-length dashes and subpaths become
//! lines 10⁻³·tol long, so that their caps draw the dots), and the kernels stroke solid subpaths.
//!
//! The tolerance's split between centreline, arcs and rounding, and the proof of the triangle
//! bound each batch is sized by: `docs/gpu-stroke.md`.

use super::adaptive::AdaptiveEngine;
use super::layout::{
    DrawArgs, StrokeParams, StrokePiece, CAP_BUTT, CAP_ROUND, CAP_SQUARE, JOIN_BEVEL, JOIN_MITER,
    JOIN_ROUND, STROKE_CAP_SHIFT, STROKE_END_CAP, STROKE_JOIN_NEXT, STROKE_JOIN_SHIFT,
    STROKE_START_CAP, STROKE_STYLED,
};
use super::resources::{Counters, GrowBuffer};
use super::scan::{Scan, ScanBuffers};
use super::shaders::ShaderBuild;
use super::util::{self, compute_layout};
use super::{AdaptiveChunk, AdaptiveFrame, GpuStats, Kernel, PositionFormat};
use crate::cpu::curve::{Curve, Dim};
use crate::cpu::segment::Segment;
use crate::error::{Error, Result};
use crate::stroke::{Cap, Join, StrokeStyle, Subpath};
use crate::tolerance::{FlattenOptions, PiecePlan};
use glam::DVec2;
use std::borrow::Cow;
use std::ops::Range;

/// Share of the tolerance for the centreline.
const CENTRELINE: f64 = 0.45;
/// Share of the tolerance for the arcs.
const ARCS: f64 = 0.45;
/// Share of the tolerance left for the f32 rounding of the offsets.
const ROUNDING: f64 = 0.1;

/// The stroke pipelines on one device, with their own adaptive engine for the centrelines.
pub struct StrokeEngine {
    adaptive: AdaptiveEngine,
    layout: wgpu::BindGroupLayout,
    count: wgpu::ComputePipeline,
    write: wgpu::ComputePipeline,
    /// `write` storing vec2 triangle vertices ([`StrokeFrame::with_positions`]), made on the
    /// first such frame.
    write_vec2: std::sync::OnceLock<wgpu::ComputePipeline>,
    scan: Scan,
    counters: Counters,
    max_per_dim: u32,
}

/// One adaptive batch's stroke buffers.
struct Slot {
    params: GrowBuffer,
    pieces: GrowBuffer,
    counts: GrowBuffer,
    offsets: GrowBuffer,
    triangles: GrowBuffer,
    draws: GrowBuffer,
    scan: ScanBuffers,
    /// The bind group and the centreline buffers it holds (the adaptive frame's, which it may
    /// make anew).
    bind: Option<(wgpu::BindGroup, wgpu::Buffer, wgpu::Buffer)>,
    /// The adaptive chunk whose pieces it strokes.
    chunk: usize,
    piece_count: u32,
    capacity: u32,
    groups: (u32, u32),
}

impl Slot {
    fn new() -> Self {
        use wgpu::BufferUsages as U;
        let out = U::STORAGE | U::COPY_SRC;
        Slot {
            params: GrowBuffer::new("casteljau stroke params", U::UNIFORM | U::COPY_SRC),
            pieces: GrowBuffer::new("casteljau stroke pieces", U::STORAGE | U::COPY_SRC),
            counts: GrowBuffer::new("casteljau stroke counts", out),
            offsets: GrowBuffer::new("casteljau stroke offsets", out),
            triangles: GrowBuffer::new("casteljau stroke triangles", out | U::VERTEX),
            draws: GrowBuffer::new("casteljau stroke draws", out | U::INDIRECT),
            scan: ScanBuffers::new(),
            bind: None,
            chunk: 0,
            piece_count: 0,
            capacity: 0,
            groups: (1, 1),
        }
    }
}

/// The caller-owned buffers of GPU strokes, reused and grown from frame to frame.
pub struct StrokeFrame {
    /// For drawing only: the stroke passes read the centreline's vertices, not its parameters.
    centreline: AdaptiveFrame,
    slots: Vec<Slot>,
    used: usize,
    /// Every stroke's (chunk, local piece) pairs, stroke after stroke: stroke `i`'s are
    /// `stroke_pieces[stroke_starts[i]..stroke_starts[i + 1]]` (kept from frame to frame, no
    /// vector per stroke).
    stroke_pieces: Vec<(usize, u32)>,
    stroke_starts: Vec<usize>,
    /// The last prepared input's piece shapes (their storage kept from frame to frame).
    shapes: PieceShapes,
    /// How the triangle vertices are stored ([`StrokeFrame::with_positions`]).
    triangles: PositionFormat,
}

impl Default for StrokeFrame {
    fn default() -> Self {
        StrokeFrame {
            // Centrelines are 2D: their vertices in vec2, half the bytes of the walk's stores
            // and of the stroke passes' loads.
            centreline: AdaptiveFrame::for_drawing().with_positions(PositionFormat::Vec2),
            slots: Vec::new(),
            used: 0,
            stroke_pieces: Vec::new(),
            stroke_starts: Vec::new(),
            shapes: PieceShapes::default(),
            triangles: PositionFormat::Vec4,
        }
    }
}

/// One batch of stroke triangles, resident on the GPU after submission.
pub struct StrokeChunk<'a> {
    /// Triangle vertices (`vec4<f32>`, z = 0, w = 1, or `vec2<f32>` as `format` says),
    /// `VERTEX | STORAGE`.
    pub triangles: &'a wgpu::Buffer,
    /// How `triangles` stores each vertex (its stride and vertex format).
    pub format: PositionFormat,
    /// One `DrawIndirectArgs` per piece of the batch (its triangles), then one for the whole
    /// batch. Usage `INDIRECT | STORAGE`.
    pub draws: &'a wgpu::Buffer,
    /// Pieces in the batch.
    pub pieces: u32,
    /// Vertex capacity of `triangles` (the proved bound).
    pub capacity: u32,
}

impl StrokeFrame {
    /// An empty frame.
    pub fn new() -> Self {
        Self::default()
    }

    /// An empty frame storing triangle vertices as `format`: [`PositionFormat::Vec4`]
    /// (x, y, 0, 1) by default, or [`PositionFormat::Vec2`] (x, y), half the bytes stored and
    /// drawn. Its chunks say which ([`StrokeChunk::format`]); [`StrokeEngine::read_back`]
    /// gives vec4. Whatever this frame held is dropped: the next prepare makes its buffers (and
    /// the build of that format) anew.
    pub fn with_positions(self, format: PositionFormat) -> Self {
        StrokeFrame {
            triangles: format,
            ..Self::default()
        }
    }

    /// How this frame stores triangle vertices.
    pub fn position_format(&self) -> PositionFormat {
        self.triangles
    }

    /// The batches of the last prepared input.
    pub fn chunks(&self) -> impl ExactSizeIterator<Item = StrokeChunk<'_>> + '_ {
        self.slots[..self.used].iter().map(|s| StrokeChunk {
            triangles: s.triangles.get(),
            format: self.triangles,
            draws: s.draws.get(),
            pieces: s.piece_count,
            capacity: s.capacity,
        })
    }

    /// For stroke `i` of the last prepared input, its pieces as (chunk, index of the piece's
    /// draw arguments in that chunk's `draws`).
    pub fn pieces_of_stroke(&self, i: usize) -> &[(usize, u32)] {
        match (self.stroke_starts.get(i), self.stroke_starts.get(i + 1)) {
            (Some(&a), Some(&b)) => &self.stroke_pieces[a..b],
            _ => &[],
        }
    }

    /// Strokes of the last prepared input.
    #[cfg(feature = "validate")]
    fn stroke_count(&self) -> usize {
        self.stroke_starts.len().saturating_sub(1)
    }
}

/// A batch read back: its draw arguments and its triangle vertices.
type Batch = (Vec<DrawArgs>, Vec<[f32; 4]>);

/// Each batch of `frame`, read back (one submission).
fn read_batches(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    frame: &StrokeFrame,
) -> Result<Vec<Batch>> {
    let mut encoder = device.create_command_encoder(&Default::default());
    let staged: Vec<_> = frame.slots[..frame.used]
        .iter()
        .map(|s| {
            (
                util::staging_copy(device, &mut encoder, s.draws.get()),
                util::staging_copy(device, &mut encoder, s.triangles.get()),
            )
        })
        .collect();
    queue.submit([encoder.finish()]);
    staged
        .iter()
        .map(|(draws, triangles)| {
            let triangles = frame.triangles.read(&util::map_read(device, triangles)?);
            Ok((
                bytemuck::pod_collect_to_vec(&util::map_read(device, draws)?),
                triangles,
            ))
        })
        .collect()
}

/// An upper bound of atan x for x ≥ 0 (NaN for NaN): the least of its tangent lines at the
/// points of [`ATAN_TANGENTS`] and of π/2, each above it as atan is concave there, raised by
/// 10⁻⁹ for the rounding of their constants; over by less than 0.02 (checked on a fine grid).
fn atan_above(x: f64) -> f64 {
    let line = |&(p, at, slope): &(f64, f64, f64)| at + (x - p) * slope;
    ATAN_TANGENTS
        .iter()
        .map(line)
        .fold(std::f64::consts::FRAC_PI_2, f64::min)
        + 1e-9
}

/// Points p of the tangent lines of [`atan_above`], with atan p and 1 ÷ (1 + p²).
const ATAN_TANGENTS: [(f64, f64, f64); 10] = [
    (0.0, 0.0, 1.0),
    (0.5, 0.463_647_609_000_806_1, 0.8),
    (1.0, std::f64::consts::FRAC_PI_4, 0.5),
    (1.5, 0.982_793_723_247_329, 1.0 / 3.25),
    (2.0, 1.107_148_717_794_090_4, 0.2),
    (3.0, 1.249_045_772_398_254_4, 0.1),
    (4.0, 1.325_817_663_668_032_6, 1.0 / 17.0),
    (8.0, 1.446_441_332_248_135, 1.0 / 65.0),
    (16.0, 1.508_377_516_798_939_3, 1.0 / 257.0),
    (32.0, 1.539_556_493_364_628_4, 1.0 / 1025.0),
];

/// An upper bound of the total turning of a polygon's edge directions: each turn θ under 90°
/// between edges d₁ and d₂ is 2·atan(|d₁ × d₂| ÷ (|d₁||d₂| + d₁·d₂)), taken through
/// [`atan_above`] (`docs/gpu-stroke.md`: no arctangent, over by less than 0.04 a turn); a
/// sharper turn by atan2.
fn polygon_turning(points: &[DVec2]) -> f64 {
    let mut total = 0.0;
    let mut last: Option<DVec2> = None;
    for w in points.windows(2) {
        let d = w[1] - w[0];
        if d == DVec2::ZERO {
            continue;
        }
        if let Some(l) = last {
            let (dot, cross) = (l.dot(d), l.perp_dot(d).abs());
            // Turns under 90° (the common ones) through the half-angle form, whose x ≤ 1 is
            // well conditioned there (its denominator is at least |d₁||d₂|); sharper ones,
            // where it is not, by atan2.
            let turn = if dot > 0.0 {
                let den = (l.length_squared() * d.length_squared()).sqrt() + dot;
                2.0 * atan_above(cross / den)
            } else {
                cross.atan2(dot)
            };
            // Past π, or a NaN, counts as π.
            total += if turn < std::f64::consts::PI {
                turn
            } else {
                std::f64::consts::PI
            };
        }
        last = Some(d);
    }
    total
}

/// What the count and write passes need of one flattened segment.
struct SegmentInfo {
    stroke: usize,
    /// Index of the next segment of its subpath (wrapping for closed ones), if any.
    next: Option<usize>,
    /// First of an open subpath (start cap) / last of an open subpath (end cap).
    first_open: bool,
    last_open: bool,
}

/// A stroke with a solid pen: its subpaths (its dashes, for a dashed pen) and the pen.
type SolidStroke<'a> = (Cow<'a, [Subpath]>, Cow<'a, StrokeStyle>);

/// The strokes with their dashes cut on the host at exact arc length (dots become lines ε
/// long, see `stroke::dash_subpaths`), so the kernels see solid subpaths only; solid pens are
/// borrowed as they are.
fn solid_strokes<'a>(
    strokes: &'a [(&'a [Subpath], &'a StrokeStyle)],
    options: &FlattenOptions,
) -> Result<Vec<SolidStroke<'a>>> {
    let epsilon = options.tolerance * 1e-3;
    let mut solid = Vec::with_capacity(strokes.len());
    for (si, (subpaths, style)) in strokes.iter().enumerate() {
        let in_stroke = |e: Error| Error::Input {
            path: format!("stroke {si}"),
            reason: e.report(),
        };
        style.validate().map_err(in_stroke)?;
        // A solid pen with nothing to dot strokes its subpaths as they are.
        let dots = style.cap != Cap::Butt
            && subpaths.iter().any(|sub| {
                sub.segments
                    .iter()
                    .all(|g| crate::stroke::end_tangents(g).is_none())
            });
        if !style.is_dashed() && !dots {
            solid.push((Cow::Borrowed(*subpaths), Cow::Borrowed(*style)));
            continue;
        }
        let subs = crate::stroke::dash_subpaths(subpaths, style, epsilon).map_err(in_stroke)?;
        let mut plain = (*style).clone();
        plain.dash.clear();
        solid.push((Cow::Owned(subs), Cow::Owned(plain)));
    }
    Ok(solid)
}

/// The centrelines of solid strokes: the input's own segments (borrowed, not copied every
/// frame), zero-length ones left out, and the lines that close subpaths.
struct Centrelines<'a> {
    segs: Vec<Cow<'a, Segment>>,
    /// Per centreline segment: its place in its subpath.
    info: Vec<SegmentInfo>,
    /// Per centreline segment: its stroke and its index among that stroke's input segments.
    origin: Vec<(usize, usize)>,
}

impl<'a> Centrelines<'a> {
    /// The centrelines of `solid`; an error names the stroke and segment that is not 2D, or
    /// says the tolerance is too small for f32 offsets at the strokes' coordinates.
    fn of(solid: &'a [SolidStroke<'a>], options: &FlattenOptions) -> Result<Self> {
        let mut out = Centrelines {
            segs: Vec::new(),
            info: Vec::new(),
            origin: Vec::new(),
        };
        let mut extent = 0.0f64;
        for (si, (subpaths, style)) in solid.iter().enumerate() {
            let mut index = 0;
            for sub in subpaths.iter() {
                extent = extent.max(out.push_subpath(si, sub, &mut index)?);
            }
            extent = extent.max(style.width);
        }
        let rounding = 8.0 * f64::from(f32::EPSILON) * 0.5 * (extent + 1.0);
        if rounding > ROUNDING * options.tolerance {
            return Err(Error::InvalidArgument {
                name: "tolerance",
                reason: format!(
                    "{} is too small for f32 offsets at coordinates up to {extent:e} (need at least {:e})",
                    options.tolerance,
                    rounding / ROUNDING
                ),
            });
        }
        Ok(out)
    }

    /// Append subpath `sub` of stroke `si` (whose input segments so far number `index`), and
    /// the largest coordinate of its segments.
    fn push_subpath(&mut self, si: usize, sub: &'a Subpath, index: &mut usize) -> Result<f64> {
        let first = self.segs.len();
        let mut extent = 0.0f64;
        for s in &sub.segments {
            if s.dim() != Dim::Two {
                return Err(Error::Input {
                    path: format!("stroke {si}"),
                    reason: Error::InvalidArgument {
                        name: "segment",
                        reason: "strokes need 2D segments".into(),
                    }
                    .in_segment(*index)
                    .report(),
                });
            }
            *index += 1;
            // Skip zero-length segments (all control points equal); no allocation.
            let (mut first_point, mut distinct, mut big) = (None, false, 0.0f64);
            s.for_each_homogeneous(|h| {
                let q = h.truncate().truncate() / h.w;
                big = big.max(q.abs().max_element());
                match first_point {
                    None => first_point = Some(q),
                    Some(f) => distinct |= q != f,
                }
            });
            if !distinct {
                continue;
            }
            extent = extent.max(big);
            self.segs.push(Cow::Borrowed(s));
            self.origin.push((si, *index - 1));
        }
        if sub.closed {
            if let (Some(a), Some(b)) = (self.segs.get(first), self.segs.last()) {
                let (start, end) = (
                    a.eval(a.interval().0).truncate(),
                    b.eval(b.interval().1).truncate(),
                );
                if start != end && self.segs.len() > first {
                    let line = crate::BezierCurve::new_2d(&[end, start])?;
                    self.segs.push(Cow::Owned(Segment::Polynomial(line)));
                    self.origin.push((si, index.saturating_sub(1)));
                }
            }
        }
        let count = self.segs.len() - first;
        for k in 0..count {
            let last = k + 1 == count;
            self.info.push(SegmentInfo {
                stroke: si,
                next: match (last, sub.closed) {
                    (false, _) => Some(first + k + 1),
                    (true, true) => Some(first),
                    (true, false) => None,
                },
                first_open: k == 0 && !sub.closed,
                last_open: last && !sub.closed,
            });
        }
        Ok(extent)
    }

    /// An error of the centreline's flattening, renamed to the stroke and segment it came from.
    fn in_stroke(&self, e: Error) -> Error {
        match e {
            Error::Segment { index, source } => {
                let (si, k) = self.origin.get(index).copied().unwrap_or((0, index));
                Error::Input {
                    path: format!("stroke {si}"),
                    reason: Error::Segment { index: k, source }.report(),
                }
            }
            e => e,
        }
    }
}

/// Per centreline piece: what the stroke kernels read of it, the bound on its triangle vertices
/// and its stroke.
#[derive(Default)]
struct PieceShapes {
    meta: Vec<StrokePiece>,
    bound: Vec<u64>,
    stroke: Vec<usize>,
}

/// The [`PieceShapes`] of the pieces of `plan` (the centrelines of `solid`, placed by `info`),
/// in the storage of `out`.
fn piece_shapes(
    plan: &PiecePlan,
    info: &[SegmentInfo],
    solid: &[SolidStroke<'_>],
    options: &FlattenOptions,
    out: &mut PieceShapes,
) {
    let arc_tolerance = options.tolerance * ARCS;
    let n = plan.pieces.len();
    out.meta.clear();
    out.meta.resize(n, StrokePiece::default());
    out.bound.clear();
    out.bound.resize(n, 0);
    out.stroke.clear();
    out.stroke.resize(n, 0);
    // Per piece: its exact end tangents and its control polygon's turning (no allocation:
    // a piece has at most MAX_DEGREE + 1 points).
    let shape: Vec<((DVec2, DVec2), f64)> = crate::gpu::util::par_map(&plan.pieces, 8192, |p| {
        let mut pts = [DVec2::ZERO; crate::MAX_DEGREE + 1];
        let n = p.hom.len().min(pts.len());
        for (q, h) in pts.iter_mut().zip(p.hom.iter()) {
            *q = h.truncate().truncate() / h.w;
        }
        let pts = &pts[..n];
        let polynomial = p.hom.iter().all(|h| h.w == p.hom[0].w);
        let turning = if polynomial {
            polygon_turning(pts)
        } else {
            (2.0 * (n as f64 - 1.0) - 2.0).max(1.0) * std::f64::consts::PI
        };
        (
            crate::stroke::polygon_end_tangents(pts).unwrap_or((DVec2::X, DVec2::X)),
            turning,
        )
    });
    // Per stroke: the angle of one fan step of its pen (an arccosine, once per stroke).
    let steps: Vec<f64> = solid
        .iter()
        .map(|(_, style)| {
            let r = style.width * 0.5;
            let step = if arc_tolerance >= r {
                std::f64::consts::PI
            } else {
                (2.0 * (1.0 - arc_tolerance / r).acos()).max(1e-6)
            };
            step * 0.99
        })
        .collect();
    for (s, range) in plan.of_segment.iter().enumerate() {
        let si = &info[s];
        let style = &solid[si.stroke].1;
        let step = steps[si.stroke];
        let cap = match style.cap {
            Cap::Butt => CAP_BUTT,
            Cap::Round => CAP_ROUND,
            Cap::Square => CAP_SQUARE,
        };
        let join = match style.join {
            Join::Miter => JOIN_MITER,
            Join::Round => JOIN_ROUND,
            Join::Bevel => JOIN_BEVEL,
        };
        for g in range.clone() {
            let p = &plan.pieces[g];
            let last_piece = g + 1 == range.end;
            let (t_next, styled) = if !last_piece {
                (Some(shape[g + 1].0 .0), false)
            } else {
                (
                    si.next
                        .and_then(|n| plan.of_segment[n].clone().next())
                        .map(|h| shape[h].0 .0),
                    true,
                )
            };
            let mut flags = (cap << STROKE_CAP_SHIFT) | (join << STROKE_JOIN_SHIFT);
            if g == range.start && si.first_open {
                flags |= STROKE_START_CAP;
            }
            if last_piece && si.last_open {
                flags |= STROKE_END_CAP;
            }
            if t_next.is_some() {
                flags |= STROKE_JOIN_NEXT;
            }
            if styled {
                flags |= STROKE_STYLED;
            }
            let f2 = |v: DVec2| [v.x as f32, v.y as f32];
            out.meta[g] = StrokePiece {
                t_start: f2(shape[g].0 .0),
                t_end: f2(shape[g].0 .1),
                t_next: f2(t_next.unwrap_or(DVec2::X)),
                radius: (style.width * 0.5) as f32,
                miter_limit: style.miter_limit as f32,
                flags,
                ..Default::default()
            };
            let turning = shape[g].1;
            let chords = f64::from(p.uniform_chords.saturating_add(1).min(options.cap)) + 1.0;
            let fans = ((turning * 1.01 + 4.0 * std::f64::consts::PI) / step).ceil();
            // In f64 and clamped: a huge width over a small tolerance is an error in
            // `stroke_batches`, not an overflow.
            out.bound[g] = (3.0 * (3.0 * chords + fans + 12.0)).min(1e18) as u64;
            out.stroke[g] = si.stroke;
        }
    }
}

/// One batch of stroke pieces: a run of one centreline chunk's pieces whose bounds fit one
/// binding together.
struct StrokeBatch {
    chunk: usize,
    pieces: Range<usize>,
    /// Their bounds' sum: the triangle vertices the batch may write.
    capacity: u64,
}

/// Cut the pieces of each centreline chunk into batches of at most `max_vertices` bounded
/// vertices; a single piece over that is an error naming its stroke.
fn stroke_batches(
    chunks: &[Range<usize>],
    pieces: &PieceShapes,
    max_vertices: u64,
) -> Result<Vec<StrokeBatch>> {
    let mut batches = Vec::new();
    for (c, range) in chunks.iter().enumerate() {
        let mut start = range.start;
        let mut sum = 0u64;
        for g in range.clone() {
            let bound = pieces.bound[g];
            if bound > max_vertices {
                return Err(Error::InvalidArgument {
                    name: "stroke",
                    reason: format!(
                        "a piece of stroke {} may need {bound} vertices, over the {max_vertices} one buffer binds (a tolerance too small for the width?)",
                        pieces.stroke[g]
                    ),
                });
            }
            if sum.saturating_add(bound) > max_vertices {
                batches.push(StrokeBatch {
                    chunk: c,
                    pieces: start..g,
                    capacity: sum,
                });
                start = g;
                sum = 0;
            }
            sum += bound;
        }
        batches.push(StrokeBatch {
            chunk: c,
            pieces: start..range.end,
            capacity: sum,
        });
    }
    Ok(batches)
}

impl StrokeEngine {
    /// Build the pipelines on `device`.
    pub fn new(device: &wgpu::Device) -> Result<Self> {
        let adaptive = AdaptiveEngine::new(device)?;
        util::scoped(device, || {
            let counters = Counters::default();
            let layout = compute_layout(
                device,
                "casteljau stroke",
                &[true, true, true, false, false, false, false],
            );
            let build = |k: Kernel| {
                util::compute_pipeline(&counters, device, &ShaderBuild::new(k), &[&layout])
            };
            Ok(StrokeEngine {
                count: build(Kernel::StrokeCount),
                write: build(Kernel::StrokeWrite),
                write_vec2: Default::default(),
                scan: Scan::new(&counters, device),
                layout,
                counters,
                max_per_dim: device.limits().max_compute_workgroups_per_dimension,
                adaptive,
            })
        })
    }

    /// GPU objects this engine has created so far (its centrelines' adaptive engine included),
    /// for its pipelines and for every frame.
    pub fn stats(&self) -> GpuStats {
        self.counters.stats() + self.adaptive.stats()
    }

    /// The adaptive engine that flattens the centrelines: fills can share it (as the rasterizer
    /// does) instead of building a second one.
    pub fn adaptive(&self) -> &AdaptiveEngine {
        &self.adaptive
    }

    /// Upload `strokes` (each subpaths with a pen, all in one coordinate space) to `frame`, to
    /// `options.tolerance` in those units. Errors name the stroke and segment (of its dashes, for
    /// a dashed pen). A frame no larger than an earlier one creates no GPU object.
    pub fn prepare(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        frame: &mut StrokeFrame,
        strokes: &[(&[Subpath], &StrokeStyle)],
        options: &FlattenOptions,
    ) -> Result<()> {
        frame.used = 0;
        frame.stroke_pieces.clear();
        frame.stroke_starts.clear();
        options.validate()?;
        let solid = solid_strokes(strokes, options)?;
        let lines = Centrelines::of(&solid, options)?;
        let centreline = FlattenOptions::tolerance(options.tolerance * CENTRELINE)
            .cap(options.cap)
            .on_cap(options.on_cap);
        self.adaptive
            .prepare_items(
                device,
                queue,
                &mut frame.centreline,
                &lines.segs,
                &centreline,
            )
            .map_err(|e| lines.in_stroke(e))?;
        piece_shapes(
            &frame.centreline.plan,
            &lines.info,
            &solid,
            options,
            &mut frame.shapes,
        );
        let pieces = &frame.shapes;
        let chunks: Vec<Range<usize>> = frame.centreline.chunks().map(|c| c.pieces).collect();
        let max_vertices = device.limits().max_storage_buffer_binding_size / 16;
        let batches = stroke_batches(&chunks, pieces, max_vertices)?;
        while frame.slots.len() < batches.len() {
            frame.slots.push(Slot::new());
        }
        if frame.triangles == PositionFormat::Vec2 {
            util::lazy_pipeline(
                &self.write_vec2,
                &self.counters,
                device,
                || ShaderBuild::new(Kernel::StrokeWrite).vec2_positions(),
                &[&self.layout],
            )?;
        }
        let stride = frame.triangles.stride();
        for (batch, slot) in batches.iter().zip(&mut frame.slots) {
            let chunk = frame.centreline.chunks().nth(batch.chunk).ok_or_else(|| {
                Error::Gpu("the centreline's batches changed while preparing".into())
            })?;
            let first_piece = (batch.pieces.start - chunks[batch.chunk].start) as u32;
            self.upload(
                device,
                queue,
                slot,
                batch,
                first_piece,
                pieces,
                chunk,
                options,
                stride,
            );
        }
        // Each stroke's pieces, in batch order: counted, placed with each stroke's start as
        // its cursor (which leaves it at the next stroke's start), then the starts moved back.
        let (starts, placed) = (&mut frame.stroke_starts, &mut frame.stroke_pieces);
        starts.resize(strokes.len() + 1, 0);
        for batch in &batches {
            for g in batch.pieces.clone() {
                starts[pieces.stroke[g] + 1] += 1;
            }
        }
        for i in 1..starts.len() {
            starts[i] += starts[i - 1];
        }
        placed.resize(starts[strokes.len()], (0, 0));
        for (b, batch) in batches.iter().enumerate() {
            for (local, g) in batch.pieces.clone().enumerate() {
                let at = &mut starts[pieces.stroke[g]];
                placed[*at] = (b, local as u32);
                *at += 1;
            }
        }
        starts.copy_within(..strokes.len(), 1);
        starts[0] = 0;
        frame.used = batches.len();
        Ok(())
    }

    /// Upload stroke batch `batch` (of centreline chunk `chunk`, its pieces from `first_piece`
    /// of that chunk) into `slot`, rebinding only when one of the bound buffers is new.
    #[allow(clippy::too_many_arguments)]
    fn upload(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        slot: &mut Slot,
        batch: &StrokeBatch,
        first_piece: u32,
        pieces: &PieceShapes,
        chunk: AdaptiveChunk<'_>,
        options: &FlattenOptions,
        stride: u64,
    ) {
        let n = batch.pieces.len() as u32;
        let capacity = batch.capacity.max(3);
        let (gx, gy, row_stride) = super::batch::dispatch_size(n.max(1), self.max_per_dim);
        let params = StrokeParams {
            piece_count: n,
            row_stride,
            arc_tolerance: (options.tolerance * ARCS) as f32,
            sliver: (options.tolerance * 1e-3) as f32,
            capacity: capacity as u32,
            first_piece,
            ..Default::default()
        };
        let k = &self.counters;
        let mut grown = slot
            .params
            .write(k, device, queue, bytemuck::bytes_of(&params));
        grown |= slot.pieces.write(
            k,
            device,
            queue,
            bytemuck::cast_slice(&pieces.meta[batch.pieces.clone()]),
        );
        grown |= slot.counts.reserve(k, device, u64::from(n) * 4);
        let offsets_grown = slot.offsets.reserve(k, device, u64::from(n) * 4);
        grown |= offsets_grown;
        grown |= slot.triangles.reserve(k, device, capacity * stride);
        grown |= slot.draws.reserve(
            k,
            device,
            (u64::from(n) + 1) * std::mem::size_of::<DrawArgs>() as u64,
        );
        // The centreline's buffers are bound too: rebind when the adaptive frame made them anew.
        let same_centreline = matches!(
            &slot.bind,
            Some((_, draws, positions)) if draws == chunk.draws && positions == chunk.positions
        );
        if grown || !same_centreline {
            let group = k.bind_group(
                device,
                "casteljau stroke",
                &self.layout,
                &[
                    slot.params.get(),
                    chunk.draws,
                    chunk.positions,
                    slot.pieces.get(),
                    slot.counts.get(),
                    slot.offsets.get(),
                    slot.triangles.get(),
                    slot.draws.get(),
                ],
            );
            slot.bind = Some((group, chunk.draws.clone(), chunk.positions.clone()));
        }
        self.scan.prepare(
            (k, device, queue),
            &mut slot.scan,
            (slot.offsets.get(), n),
            offsets_grown,
        );
        slot.chunk = batch.chunk;
        slot.piece_count = n;
        slot.capacity = capacity as u32;
        slot.groups = (gx, gy);
    }

    /// Record the centreline and the stroke passes of `frame` into `encoder`.
    pub fn record(&self, encoder: &mut wgpu::CommandEncoder, frame: &StrokeFrame) {
        self.adaptive.record(encoder, &frame.centreline);
        for s in &frame.slots[..frame.used] {
            let Some((bind, _, _)) = &s.bind else {
                continue;
            };
            let (gx, gy) = s.groups;
            {
                let mut pass = util::compute_pass(encoder, "stroke_count");
                pass.set_pipeline(&self.count);
                pass.set_bind_group(0, bind, &[]);
                pass.dispatch_workgroups(gx, gy, 1);
            }
            self.scan.record(encoder, &s.scan, self.max_per_dim);
            let mut pass = util::compute_pass(encoder, "stroke_write");
            pass.set_pipeline(match frame.triangles {
                PositionFormat::Vec4 => &self.write,
                PositionFormat::Vec2 => self.write_vec2.get().expect("prepare made it"),
            });
            pass.set_bind_group(0, bind, &[]);
            pass.dispatch_workgroups(gx, gy, 1);
        }
    }

    /// Block until `frame` is read back (after its work was submitted): every triangle vertex,
    /// batch after batch. Errors when a batch's count exceeds its capacity (a broken bound).
    pub fn read_back(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        frame: &StrokeFrame,
    ) -> Result<Vec<[f32; 4]>> {
        let mut out = Vec::new();
        for (s, (draws, tri)) in frame.slots.iter().zip(read_batches(device, queue, frame)?) {
            let total = draws
                .get(s.piece_count as usize)
                .map_or(0, |d| d.vertex_count);
            if total > s.capacity {
                return Err(Error::Gpu(format!(
                    "a stroke batch wrote {total} vertices past its capacity {}",
                    s.capacity
                )));
            }
            out.extend_from_slice(&tri[..total as usize]);
        }
        Ok(out)
    }

    /// The triangle vertices of each stroke of the last prepared input (after submission), from
    /// its pieces' draw arguments: what a renderer drawing stroke by stroke draws.
    #[cfg(feature = "validate")]
    pub(crate) fn read_back_strokes(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        frame: &StrokeFrame,
    ) -> Result<Vec<Vec<[f32; 4]>>> {
        let batches = read_batches(device, queue, frame)?;
        (0..frame.stroke_count())
            .map(|i| {
                let mut out = Vec::new();
                for &(chunk, piece) in frame.pieces_of_stroke(i) {
                    let (draws, tri) = &batches[chunk];
                    let d = draws[piece as usize];
                    let range = d.first_vertex as usize..(d.first_vertex + d.vertex_count) as usize;
                    let got = tri.get(range).ok_or_else(|| {
                        Error::Gpu(format!("stroke {i}: a piece's draw is outside its batch"))
                    })?;
                    out.extend_from_slice(got);
                }
                Ok(out)
            })
            .collect()
    }

    /// Prepare, record, submit and read back: the triangles of `subpaths` stroked with `style`.
    pub fn stroke(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        subpaths: &[Subpath],
        style: &StrokeStyle,
        options: &FlattenOptions,
    ) -> Result<Vec<[f32; 4]>> {
        util::scoped(device, || {
            let mut frame = StrokeFrame::new();
            self.prepare(device, queue, &mut frame, &[(subpaths, style)], options)?;
            let mut encoder = device.create_command_encoder(&Default::default());
            self.record(&mut encoder, &frame);
            queue.submit([encoder.finish()]);
            self.read_back(device, queue, &frame)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gpu::context::test_gpu;
    use crate::gpu::twin;
    use crate::BezierCurve;

    fn read<T: bytemuck::Pod>(ctx: &crate::gpu::GpuContext, b: &wgpu::Buffer) -> Vec<T> {
        let mut e = ctx.device.create_command_encoder(&Default::default());
        let s = util::staging_copy(&ctx.device, &mut e, b);
        ctx.queue.submit([e.finish()]);
        let bytes = util::map_read(&ctx.device, &s).unwrap();
        let whole = bytes.len() / std::mem::size_of::<T>() * std::mem::size_of::<T>();
        bytemuck::pod_collect_to_vec(&bytes[..whole])
    }

    /// The arctangent's bound holds and stays close on a fine grid and far out, and the
    /// polygon's turning bound holds against atan2 on every turn from 0 to π (a reversal
    /// included).
    #[test]
    fn turning_bounds_hold_without_an_arctangent() {
        let mut worst = 0.0f64;
        for i in 0..=400_000 {
            let x = f64::from(i) * 1e-4;
            for x in [x, x * 1e3, x * 1e9] {
                let (got, want) = (atan_above(x), x.atan());
                assert!(got >= want, "atan {x}: {got} < {want}");
                worst = worst.max(got - want);
            }
        }
        assert!(worst < 0.02, "{worst}");
        assert!(atan_above(f64::INFINITY) >= std::f64::consts::FRAC_PI_2);
        let mut total = (0.0, 0.0);
        let near = [1e-6, 1e-10, 1e-14].map(|d| std::f64::consts::PI - d);
        let angles = (0..=720).map(|k| std::f64::consts::PI * f64::from(k) / 720.0);
        for a in angles.chain(near) {
            let pts = [
                DVec2::ZERO,
                DVec2::X * 2.0,
                DVec2::X * 2.0 + DVec2::from_angle(a) * 3.0,
            ];
            let exact = a.min(std::f64::consts::PI);
            let got = polygon_turning(&pts);
            assert!(got >= exact - 1e-12 && got < exact + 0.04, "{a}: {got}");
            total = (total.0 + got, total.1 + exact);
        }
        // Repeated points are skipped; turns add up.
        let zigzag = [
            DVec2::ZERO,
            DVec2::X,
            DVec2::X,
            DVec2::ONE,
            DVec2::new(2.0, 1.0),
        ];
        assert!(polygon_turning(&zigzag) >= std::f64::consts::PI - 1e-12);
        assert!(total.0 >= total.1);
    }

    /// The kernels against their twins, piece by piece, on the same flattened centreline.
    #[test]
    fn stroke_kernels_match_their_twins() {
        let Some(ctx) = test_gpu("stroke_kernels_match_their_twins") else {
            return;
        };
        let v = DVec2::new;
        let poly = |p: &[DVec2]| Segment::Polynomial(BezierCurve::new_2d(p).unwrap());
        let paths = [
            Subpath::open(vec![
                poly(&[v(0.0, 0.0), v(60.0, 90.0), v(40.0, -60.0), v(100.0, 20.0)]),
                poly(&[v(100.0, 20.0), v(120.0, 80.0)]),
            ]),
            Subpath::closed(vec![
                poly(&[v(0.0, 100.0), v(50.0, 200.0), v(100.0, 100.0)]),
                poly(&[v(100.0, 100.0), v(0.0, 150.0)]),
            ]),
        ];
        let engine = StrokeEngine::new(&ctx.device).unwrap();
        for (join, cap) in [
            (Join::Miter, Cap::Square),
            (Join::Round, Cap::Round),
            (Join::Bevel, Cap::Butt),
        ] {
            let style = StrokeStyle::width(12.0).join(join).cap(cap);
            let mut frame = StrokeFrame::new();
            engine
                .prepare(
                    &ctx.device,
                    &ctx.queue,
                    &mut frame,
                    &[(&paths, &style)],
                    &FlattenOptions::tolerance(0.05),
                )
                .unwrap();
            let mut encoder = ctx.device.create_command_encoder(&Default::default());
            engine.record(&mut encoder, &frame);
            ctx.queue.submit([encoder.finish()]);
            let (mut pieces, mut same) = (0, 0);
            for slot in &frame.slots[..frame.used] {
                let chunk = frame.centreline.chunks().nth(slot.chunk).unwrap();
                let strips: Vec<DrawArgs> = read(&ctx, chunk.draws);
                let positions = chunk.format.read(&read::<u8>(&ctx, chunk.positions));
                let meta: Vec<StrokePiece> = read(&ctx, slot.pieces.get());
                let params: Vec<StrokeParams> = read(&ctx, slot.params.get());
                let counts: Vec<u32> = read(&ctx, slot.counts.get());
                let draws: Vec<DrawArgs> = read(&ctx, slot.draws.get());
                let tris: Vec<[f32; 4]> = read(&ctx, slot.triangles.get());
                let sp = params[0];
                for p in 0..slot.piece_count as usize {
                    pieces += 1;
                    let count = twin::stroke_count(&sp, &strips, &positions, &meta, p);
                    if count != counts[p] {
                        // f32 acos/atan2 differ by an ulp between the GPU and the CPU: a fan
                        // may get one more or one fewer edge.
                        assert!(
                            count.abs_diff(counts[p]) <= 6,
                            "piece {p}: {count} vs {}",
                            counts[p]
                        );
                        continue;
                    }
                    same += 1;
                    let ours = twin::stroke_write(&sp, &strips, &positions, &meta, p, count);
                    let d = draws[p];
                    assert_eq!(d.vertex_count, count);
                    let gpu = &tris[d.first_vertex as usize..(d.first_vertex + count) as usize];
                    for (k, (a, b)) in ours.iter().zip(gpu).enumerate() {
                        let e = (a[0] - b[0]).abs().max((a[1] - b[1]).abs());
                        assert!(e <= 1e-3, "piece {p} vertex {k}: twin {a:?}, GPU {b:?}");
                    }
                }
                let total = draws[slot.piece_count as usize].vertex_count;
                assert_eq!(
                    total,
                    counts.iter().take(slot.piece_count as usize).sum::<u32>()
                );
                assert!(
                    total <= slot.capacity,
                    "{total} vertices over the bound {}",
                    slot.capacity
                );
            }
            assert!(
                pieces >= 4 && same * 10 >= pieces * 9,
                "{same} of {pieces} pieces agree"
            );
        }
    }
}
