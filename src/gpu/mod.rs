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
    ATTR_TANGENT, FLAG_3D, FLAG_EXPLICIT_U, FLAG_UNIT_WEIGHTS, MAX_POINTS, STATUS_OVER_CAP,
    STATUS_PLACED, STATUS_UNIFORM,
};
pub use layout::{DrawArgs, PositionFormat, VertexAttributes};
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
    /// The specialized shader builds the engines may pick (all by default).
    pub variants: Variants,
}

impl EngineOptions {
    /// Set [`EngineOptions::max_binding_bytes`].
    pub fn max_binding_bytes(mut self, bytes: u64) -> Self {
        self.max_binding_bytes = Some(bytes);
        self
    }

    /// Set [`EngineOptions::variants`].
    pub fn variants(mut self, variants: Variants) -> Self {
        self.variants = variants;
        self
    }
}

/// The specialized shader builds an engine may pick for a batch, each for what every curve of
/// the batch has in common, with the code it does not need compiled out (software rasterizers
/// run both sides of a branch). All are on by default; one turned off makes the engine run the
/// more general build instead, with the same results, to measure what each gains on a device
/// (`casteljau bench --without NAME`; the measured gains are in BENCHMARKS.md, "Shader builds").
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub struct Variants {
    /// Uniform kernels: straight-line builds for degree ≤ 3 (`cubic`).
    pub cubic: bool,
    /// Uniform kernels for degree ≤ 7 and the adaptive hull walk for at most 4 or 8 control
    /// points: private arrays of 4 or 8 points instead of 32 (`small`).
    pub small: bool,
    /// Uniform kernels: several consecutive vertices per invocation (`blocks`).
    pub blocks: bool,
    /// Uniform kernels: builds without the attribute code, for batches that ask for none
    /// (`positions-only`).
    pub positions_only: bool,
    /// Uniform kernels: builds without explicit parameters (`evenly-spaced`).
    pub evenly_spaced: bool,
    /// Uniform kernels: builds without weights, for batches whose weights are all 1
    /// (`polynomial`).
    pub polynomial: bool,
    /// Builds without z for batches in the plane z = 0: the uniform kernels, and the adaptive
    /// engine's polynomial walk and its evaluation, weights left out too (`plane`).
    pub plane: bool,
    /// Adaptive walk: the closed forms without the conics' code, for polynomial pieces
    /// (`polynomial-walk`).
    pub polynomial_walk: bool,
    /// Adaptive walk: no parameter stored, for frames made for drawing (`drawing-walk`).
    pub drawing_walk: bool,
}

impl Variants {
    /// Every variant on (the default).
    pub const ALL: Variants = Variants {
        cubic: true,
        small: true,
        blocks: true,
        positions_only: true,
        evenly_spaced: true,
        polynomial: true,
        plane: true,
        polynomial_walk: true,
        drawing_walk: true,
    };

    /// The names [`Variants::without`] takes, in field order.
    pub const NAMES: [&'static str; 9] = [
        "cubic",
        "small",
        "blocks",
        "positions-only",
        "evenly-spaced",
        "polynomial",
        "plane",
        "polynomial-walk",
        "drawing-walk",
    ];

    /// The switch of the variant called `name` ([`Variants::NAMES`]).
    fn flag(&mut self, name: &str) -> Option<&mut bool> {
        Some(match name {
            "cubic" => &mut self.cubic,
            "small" => &mut self.small,
            "blocks" => &mut self.blocks,
            "positions-only" => &mut self.positions_only,
            "evenly-spaced" => &mut self.evenly_spaced,
            "polynomial" => &mut self.polynomial,
            "plane" => &mut self.plane,
            "polynomial-walk" => &mut self.polynomial_walk,
            "drawing-walk" => &mut self.drawing_walk,
            _ => return None,
        })
    }

    /// These variants with the one called `name` ([`Variants::NAMES`]) turned off; an error
    /// names an unknown one.
    pub fn without(mut self, name: &str) -> crate::Result<Self> {
        let Some(flag) = self.flag(name) else {
            return Err(crate::Error::InvalidArgument {
                name: "without",
                reason: format!(
                    "unknown shader variant {name:?}; use one of {}",
                    Self::NAMES.join(", ")
                ),
            });
        };
        *flag = false;
        Ok(self)
    }
}

impl Variants {
    /// The names of the variants turned off ([`Variants::NAMES`]).
    pub fn off(&self) -> Vec<&'static str> {
        let mut v = *self;
        Self::NAMES
            .into_iter()
            .filter(|n| v.flag(n).is_some_and(|on| !*on))
            .collect()
    }
}

impl Default for Variants {
    fn default() -> Self {
        Self::ALL
    }
}
