//! The GPU engine: WGSL compute kernels through wgpu, with f32 CPU twins.

pub(crate) mod adaptive;
// `Batch` and `plan` are public with the `twins` feature.
#[allow(unreachable_pub)]
pub(crate) mod batch;
mod context;
// Public with the `twins` feature (the kernels' names, for the twins and the bench).
#[allow(unreachable_pub)]
pub(crate) mod kernel;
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
pub use kernel::Kernel;
#[cfg(not(any(test, feature = "twins")))]
pub(crate) use kernel::Kernel;
#[cfg(any(test, feature = "twins"))]
pub use layout::{
    AdaptiveParams, Params, Piece, ScanParams, SegmentRecord, ATTR_CURVATURE, ATTR_NORMAL, ATTR_T,
    ATTR_TANGENT, FLAG_3D, FLAG_EXPLICIT_U, MAX_POINTS, STATUS_OVER_CAP, STATUS_PLACED,
    STATUS_UNIFORM,
};
pub use layout::{DrawArgs, VertexAttributes};
#[cfg(any(test, feature = "twins"))]
pub use layout::{
    StrokeParams, StrokePiece, CAP_BUTT, CAP_ROUND, CAP_SQUARE, JOIN_BEVEL, JOIN_MITER, JOIN_ROUND,
    STROKE_CAP_SHIFT, STROKE_END_CAP, STROKE_JOIN_NEXT, STROKE_JOIN_SHIFT, STROKE_START_CAP,
    STROKE_STYLED,
};
pub use packed::{CurveInput, PackedCurve};
pub use resources::GpuStats;
pub use stroke::{StrokeChunk, StrokeEngine, StrokeFrame};
pub use tessellator::Tessellator;
pub use timer::GpuTimer;
pub use uniform::{ChunkData, UniformChunk, UniformEngine, UniformFrame};

/// The uniform engine's former name.
#[deprecated(note = "renamed `UniformEngine`, beside `AdaptiveEngine` and `StrokeEngine`")]
pub type Engine = UniformEngine;
/// The uniform engine's chunk's former name.
#[deprecated(note = "renamed `UniformChunk`, beside `AdaptiveChunk` and `StrokeChunk`")]
pub type GpuChunk<'a> = UniformChunk<'a>;

/// Options of an [`UniformEngine`] or an [`AdaptiveEngine`].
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
