//! Rust twins of the structs in `shaders/shared.wgsl`. `src/layout_tests.rs` parses the WGSL with
//! naga and checks sizes and offsets against these.

use bytemuck::{Pod, Zeroable};

/// Bit of [`Params::attributes`]: write the parameter t.
pub const ATTR_T: u32 = 1;
/// Bit of [`Params::attributes`]: write the tangent dP/dt.
pub const ATTR_TANGENT: u32 = 2;
/// Bit of [`Params::attributes`]: write the unit normal.
pub const ATTR_NORMAL: u32 = 4;
/// Bit of [`Params::attributes`]: write the curvature.
pub const ATTR_CURVATURE: u32 = 8;
/// Bit of [`SegmentRecord::flags`]: a space curve.
pub const FLAG_3D: u32 = 1;
/// Segment flag: every weight is 1, so forward differencing takes w = 1 instead of the walked w
/// (`crate::eval::documented_bound` counts on it).
pub const FLAG_UNIT_WEIGHTS: u32 = 2;
/// Bit of [`Params::flags`]: read per-vertex unit parameters instead of uniform steps.
pub const FLAG_EXPLICIT_U: u32 = 1;
/// Control points one kernel invocation holds (degree ≤ 31).
pub const MAX_POINTS: u32 = 32;

/// How an engine stores vertex positions in its output buffer (WGSL: `shaders/positions.wgsl`
/// and `shaders/positions_vec2.wgsl`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum PositionFormat {
    /// `vec4<f32>` (x, y, z, 1): 16 bytes a vertex, for curves in the plane and in space.
    #[default]
    Vec4,
    /// `vec2<f32>` (x, y): 8 bytes a vertex, half the stores, for frames of 2D curves only.
    Vec2,
}

impl PositionFormat {
    /// Bytes per vertex in the positions buffer.
    pub fn stride(self) -> u64 {
        match self {
            PositionFormat::Vec4 => 16,
            PositionFormat::Vec2 => 8,
        }
    }

    /// The vertex format a render pipeline draws the positions buffer with.
    pub fn vertex_format(self) -> wgpu::VertexFormat {
        match self {
            PositionFormat::Vec4 => wgpu::VertexFormat::Float32x4,
            PositionFormat::Vec2 => wgpu::VertexFormat::Float32x2,
        }
    }

    /// The vertices of a positions buffer read back (whole vertices only), as (x, y, z, w): a
    /// vec2 vertex as (x, y, 0, 1).
    pub(crate) fn read(self, bytes: &[u8]) -> Vec<[f32; 4]> {
        let whole = bytes.len() / self.stride() as usize * self.stride() as usize;
        match self {
            PositionFormat::Vec4 => bytemuck::pod_collect_to_vec(&bytes[..whole]),
            PositionFormat::Vec2 => bytemuck::pod_collect_to_vec::<u8, [f32; 2]>(&bytes[..whole])
                .into_iter()
                .map(|p| [p[0], p[1], 0.0, 1.0])
                .collect(),
        }
    }

    /// Check that a frame storing positions this way takes `segments`: a vec2 frame 2D ones
    /// only (the error names the first 3D segment).
    pub(crate) fn check(self, segments: &[crate::Segment]) -> crate::Result<()> {
        use crate::cpu::curve::{Curve, Dim};
        if self == PositionFormat::Vec4 {
            return Ok(());
        }
        match segments.iter().position(|s| s.dim() != Dim::Two) {
            Some(i) => Err(crate::Error::InvalidArgument {
                name: "positions",
                reason: "the frame stores vec2 positions, for 2D curves only, and this segment is 3D (make the frame with PositionFormat::Vec4)".into(),
            }
            .in_segment(i)),
            None => Ok(()),
        }
    }
}

/// One segment of a batch. WGSL twin: `Segment` in `shaders/shared.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct SegmentRecord {
    /// Index of the first homogeneous control point in the points buffer.
    pub first_point: u32,
    /// Degree n (n + 1 control points).
    pub degree: u32,
    /// Index of the segment's first output vertex.
    pub out_offset: u32,
    /// Number of output vertices.
    pub out_count: u32,
    /// Interval start.
    pub t0: f32,
    /// Interval end.
    pub t1: f32,
    /// [`FLAG_3D`], [`FLAG_UNIT_WEIGHTS`].
    pub flags: u32,
    /// Chunked forward differencing: this segment's re-anchoring distance (0: `Params::chunk`).
    pub chunk: u32,
}

/// Per-dispatch parameters. WGSL twin: `Params` in `shaders/shared.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct Params {
    /// Segments in this dispatch.
    pub segment_count: u32,
    /// Output vertices in this dispatch.
    pub vertex_count: u32,
    /// `ATTR_*` bits.
    pub attributes: u32,
    /// Forward differencing: steps between exact re-anchoring.
    pub chunk: u32,
    /// Invocations per row of the 2D dispatch (workgroups in x · 64).
    pub row_stride: u32,
    /// [`FLAG_EXPLICIT_U`].
    pub flags: u32,
    /// When non-zero, every segment of the dispatch has this many vertices, so the segment of
    /// vertex v is v / `equal_count` (no search).
    pub equal_count: u32,
    /// Padding.
    pub _pad1: u32,
}

/// Per-vertex attributes. WGSL twin: `Attributes` in `shaders/shared.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct VertexAttributes {
    /// Tangent dP/dt (xyz) and the parameter t (w).
    pub tangent_t: [f32; 4],
    /// Unit normal (xyz) and curvature (w; signed in 2D).
    pub normal_curvature: [f32; 4],
}

/// Workgroup size of every kernel.
pub const WORKGROUP_SIZE: u32 = 64;

/// Piece status bit: the vertex cap clipped the count (the tolerance may not hold).
pub const STATUS_OVER_CAP: u32 = 1;
/// Piece status bit: the walk gave way to the uniform steps of the guaranteed count.
// Read by the twin and the tests only (the kernels set it in WGSL).
#[cfg_attr(not(any(test, feature = "twins")), allow(dead_code))]
pub const STATUS_UNIFORM: u32 = 2;
/// Per-piece status: placed by the walk (`adaptive_walk`); the parameters are in `tables`.
pub const STATUS_WALK: u32 = 8;
/// Per-piece status bit: the walk also wrote the vertices (the closed forms' builds), so the
/// evaluation pass skips the piece unless it writes attributes.
// Read by the twin and the tests only (the kernels set it in WGSL).
#[cfg_attr(not(any(test, feature = "twins")), allow(dead_code))]
pub const STATUS_PLACED: u32 = 16;

/// One piece of adaptive tessellation. WGSL twin: `Piece` in `shaders/adaptive_shared.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct Piece {
    /// Index of the first homogeneous control point (translated by −origin, divided by the scale).
    pub first_point: u32,
    /// Degree n.
    pub degree: u32,
    /// Chords of the guaranteed uniform fallback (the Wang-type bound).
    pub uniform_chords: u32,
    /// [`FLAG_3D`].
    pub flags: u32,
    /// Parameter interval start of the piece.
    pub t0: f32,
    /// Parameter interval end of the piece.
    pub t1: f32,
    /// The tolerance left after the f32 rounding margin, in the piece's scaled units.
    pub limit: f32,
    /// Padding.
    pub _pad: u32,
    /// Translation added back to every output vertex (xyz), after multiplying it by the piece's
    /// scale (w, a power of two).
    pub origin: [f32; 4],
}

/// Parameters of the adaptive kernels. WGSL twin: `AdaptiveParams`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct AdaptiveParams {
    /// Pieces in this batch.
    pub piece_count: u32,
    /// Most vertices per piece.
    pub cap: u32,
    /// `ATTR_*` bits.
    pub attributes: u32,
    /// Padding.
    pub _pad0: u32,
    /// Tolerance in the curves' units.
    pub tolerance: f32,
    /// Padding.
    pub _pad1: u32,
    /// Padding.
    pub _pad2: u32,
    /// Padding.
    pub _pad3: u32,
}

/// Indirect draw arguments (the layout of `wgpu::util::DrawIndirectArgs`). WGSL twin: `DrawArgs`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Pod, Zeroable)]
pub struct DrawArgs {
    /// Vertices to draw.
    pub vertex_count: u32,
    /// Instances (1).
    pub instance_count: u32,
    /// First vertex.
    pub first_vertex: u32,
    /// First instance (0).
    pub first_instance: u32,
}

/// Bit of [`StrokePiece::flags`]: the piece starts an open subpath (start cap).
pub const STROKE_START_CAP: u32 = 1;
/// Bit of [`StrokePiece::flags`]: the piece ends an open subpath (end cap).
pub const STROKE_END_CAP: u32 = 2;
/// Bit of [`StrokePiece::flags`]: a join at the piece's end to `t_next`.
pub const STROKE_JOIN_NEXT: u32 = 4;
/// Bit of [`StrokePiece::flags`]: that join is between segments (the style's join; else round).
pub const STROKE_STYLED: u32 = 8;
/// Shift of the cap kind ([`CAP_BUTT`], [`CAP_ROUND`], [`CAP_SQUARE`]) in
/// [`StrokePiece::flags`].
pub const STROKE_CAP_SHIFT: u32 = 4;
/// Shift of the join kind ([`JOIN_MITER`], [`JOIN_ROUND`], [`JOIN_BEVEL`]) in
/// [`StrokePiece::flags`].
pub const STROKE_JOIN_SHIFT: u32 = 6;
/// Cap kind of [`StrokePiece::flags`]: butt.
pub const CAP_BUTT: u32 = 0;
/// Cap kind: round.
pub const CAP_ROUND: u32 = 1;
/// Cap kind: square.
pub const CAP_SQUARE: u32 = 2;
/// Join kind of [`StrokePiece::flags`]: miter (a bevel past the miter limit).
pub const JOIN_MITER: u32 = 0;
/// Join kind: round.
pub const JOIN_ROUND: u32 = 1;
/// Join kind: bevel.
pub const JOIN_BEVEL: u32 = 2;
// The fans of the stroke kernels' joins and caps (`Fan::kind` in `shaders/stroke_shared.wgsl`).
/// No fan.
#[cfg(any(test, feature = "twins"))]
pub(crate) const FAN_NONE: u32 = 0;
/// A round arc.
#[cfg(any(test, feature = "twins"))]
pub(crate) const FAN_ARC: u32 = 1;
/// A miter's tip.
#[cfg(any(test, feature = "twins"))]
pub(crate) const FAN_TIP: u32 = 2;
/// A bevel.
#[cfg(any(test, feature = "twins"))]
pub(crate) const FAN_BEVEL: u32 = 3;
/// A square cap.
#[cfg(any(test, feature = "twins"))]
pub(crate) const FAN_SQUARE: u32 = 4;

/// Parameters of the stroke kernels. WGSL twin: `StrokeParams` in `shaders/stroke_shared.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct StrokeParams {
    /// Pieces in the batch.
    pub piece_count: u32,
    /// Invocations per row of a 2D dispatch.
    pub row_stride: u32,
    /// Largest sagitta of an arc edge.
    pub arc_tolerance: f32,
    /// Turns with r·|sin θ| at most this get no join.
    pub sliver: f32,
    /// Vertices the batch's triangle buffer holds.
    pub capacity: u32,
    /// Index in the strips of the batch's first piece (a batch is part of an adaptive chunk).
    pub first_piece: u32,
    /// Padding.
    pub _pad1: u32,
    /// Padding.
    pub _pad2: u32,
}

/// One piece of a stroke's centreline. WGSL twin: `StrokePiece` in `shaders/stroke_shared.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct StrokePiece {
    /// Exact unit tangent at the piece's first vertex.
    pub t_start: [f32; 2],
    /// Exact unit tangent at its last vertex.
    pub t_end: [f32; 2],
    /// Exact unit tangent at the next piece's first vertex (with [`STROKE_JOIN_NEXT`]).
    pub t_next: [f32; 2],
    /// Half the stroke width.
    pub radius: f32,
    /// Miter limit.
    pub miter_limit: f32,
    /// [`STROKE_START_CAP`], [`STROKE_END_CAP`], [`STROKE_JOIN_NEXT`], [`STROKE_STYLED`], cap and
    /// join kinds.
    pub flags: u32,
    /// Padding.
    pub _pad0: u32,
    /// Padding.
    pub _pad1: u32,
    /// Padding.
    pub _pad2: u32,
}

/// Parameters of the scan kernels. WGSL twin: `ScanParams` in `shaders/scan_*.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct ScanParams {
    /// Elements to scan.
    pub len: u32,
    /// Unused (kept for 16-byte size).
    pub row_stride: u32,
    /// Padding.
    pub _pad0: u32,
    /// Padding.
    pub _pad1: u32,
}
