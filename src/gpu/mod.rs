//! The GPU engine: WGSL compute kernels through wgpu, with f32 CPU twins.

pub(crate) mod adaptive;
// `Batch` and `plan` are public with the `twins` feature.
#[allow(unreachable_pub)]
pub(crate) mod batch;
mod context;
// Public through the re-exports below (all of them with the `twins` feature).
#[allow(unreachable_pub)]
pub(crate) mod layout;
mod packed;
mod resources;
mod scan;
pub(crate) mod shaders;
mod stroke;
mod tessellator;
mod timer;
#[cfg(any(test, feature = "twins"))]
pub mod twin;
pub(crate) mod uniform;
pub(crate) mod util;

pub use adaptive::{AdaptiveChunk, AdaptiveEngine, AdaptiveFrame};
#[cfg(any(test, feature = "twins"))]
pub use batch::{plan, Batch};
pub use context::{GpuContext, ENV_ADAPTER, ENV_BACKEND};
#[cfg(any(test, feature = "twins"))]
pub use layout::{
    AdaptiveParams, Params, Piece, ScanParams, SegmentRecord, ATTR_CURVATURE, ATTR_NORMAL, ATTR_T,
    ATTR_TANGENT, FLAG_3D, FLAG_EXPLICIT_U, MAX_POINTS, STATUS_OVER_CAP, STATUS_PLACED,
    STATUS_UNIFORM,
};
pub use layout::{
    DrawArgs, StrokeParams, StrokePiece, VertexAttributes, STROKE_CAP_SHIFT, STROKE_END_CAP,
    STROKE_JOIN_NEXT, STROKE_JOIN_SHIFT, STROKE_START_CAP, STROKE_STYLED,
};
pub use packed::PackedCurve;
pub use resources::GpuStats;
pub use stroke::{StrokeChunk, StrokeEngine, StrokeFrame};
pub use tessellator::Tessellator;
pub use timer::GpuTimer;
pub use uniform::{ChunkData, Engine, GpuChunk, UniformFrame};

/// Options of an [`Engine`] or an [`AdaptiveEngine`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[non_exhaustive]
pub struct EngineOptions {
    /// Cap on the bytes of any one storage binding, below the device's own limit (to force
    /// several chunks, or to leave memory to the renderer). `None`: the device limit.
    pub max_binding_bytes: Option<u64>,
}

impl EngineOptions {
    /// Set [`EngineOptions::max_binding_bytes`].
    pub fn max_binding_bytes(mut self, bytes: u64) -> Self {
        self.max_binding_bytes = Some(bytes);
        self
    }
}

/// The compute kernels, one WGSL entry point (and file) each.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Kernel {
    /// `shaders/de_casteljau.wgsl`.
    DeCasteljau,
    /// `shaders/horner.wgsl`.
    Horner,
    /// `shaders/forward_differencing.wgsl`.
    ForwardDifferencing,
    /// `shaders/fill.wgsl`: the trivial write kernel.
    Fill,
    /// `shaders/adaptive_ranges.wgsl`: draw arguments and the batch's vertex total.
    AdaptiveRanges,
    /// `shaders/adaptive_walk.wgsl`: the chords of each piece, each certified by a bound on its
    /// own deviation as it is placed, in one pass (closed forms for lines, quadratics, cubics and
    /// conics; the control points' hull for any other degree).
    AdaptiveWalk,
    /// `shaders/adaptive_walk_eval.wgsl`: the vertices of each piece, one invocation per piece.
    AdaptiveWalkEval,
    /// `shaders/adaptive_eval.wgsl`: the vertices of pieces of more than four control points,
    /// one invocation per vertex.
    AdaptiveEval,
    /// `shaders/scan_block.wgsl`: exclusive scan within blocks.
    ScanBlock,
    /// `shaders/scan_add.wgsl`: adds scanned block totals.
    ScanAdd,
    /// `shaders/fan_args.wgsl`: triangle-fan draw arguments for the path fill.
    FanArgs,
    /// `shaders/stroke_count.wgsl`: triangle vertices of each piece of a stroke.
    StrokeCount,
    /// `shaders/stroke_write.wgsl`: the triangles of each piece of a stroke.
    StrokeWrite,
}

impl Kernel {
    /// The kernel that implements a method.
    pub fn for_method(method: crate::Method) -> Kernel {
        match method {
            crate::Method::DeCasteljau => Kernel::DeCasteljau,
            crate::Method::Horner => Kernel::Horner,
            crate::Method::ForwardClassic | crate::Method::ForwardChunked => {
                Kernel::ForwardDifferencing
            }
        }
    }

    /// Every kernel.
    pub const ALL: [Kernel; 13] = [
        Kernel::DeCasteljau,
        Kernel::Horner,
        Kernel::ForwardDifferencing,
        Kernel::Fill,
        Kernel::AdaptiveRanges,
        Kernel::AdaptiveWalk,
        Kernel::AdaptiveWalkEval,
        Kernel::AdaptiveEval,
        Kernel::ScanBlock,
        Kernel::ScanAdd,
        Kernel::FanArgs,
        Kernel::StrokeCount,
        Kernel::StrokeWrite,
    ];
    /// The kernels of uniform sampling (built by [`Engine`]).
    pub const UNIFORM: [Kernel; 4] = [
        Kernel::DeCasteljau,
        Kernel::Horner,
        Kernel::ForwardDifferencing,
        Kernel::Fill,
    ];

    /// Invocations per workgroup (64 for every kernel).
    pub fn workgroup_size(self) -> u32 {
        64
    }

    /// The WGSL entry point, also the name of the shader file and of the CPU twin.
    pub fn entry_point(self) -> &'static str {
        match self {
            Kernel::DeCasteljau => "de_casteljau",
            Kernel::Horner => "horner",
            Kernel::ForwardDifferencing => "forward_differencing",
            Kernel::Fill => "fill",
            Kernel::AdaptiveRanges => "adaptive_ranges",
            Kernel::AdaptiveWalk => "adaptive_walk",
            Kernel::AdaptiveWalkEval => "adaptive_walk_eval",
            Kernel::AdaptiveEval => "adaptive_eval",
            Kernel::ScanBlock => "scan_block",
            Kernel::ScanAdd => "scan_add",
            Kernel::FanArgs => "fan_args",
            Kernel::StrokeCount => "stroke_count",
            Kernel::StrokeWrite => "stroke_write",
        }
    }
}
