//! Rust twins of the structs in `shaders/shared.wgsl`. `tests/shaders.rs` parses the WGSL with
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
/// Bit of [`Params::flags`]: read per-vertex unit parameters instead of uniform steps.
pub const FLAG_EXPLICIT_U: u32 = 1;
/// Control points one kernel invocation holds (degree ≤ 31).
pub const MAX_POINTS: u32 = 32;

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
    /// [`FLAG_3D`].
    pub flags: u32,
    /// Padding to 32 bytes.
    pub _pad: u32,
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
    /// Padding.
    pub _pad0: u32,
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
