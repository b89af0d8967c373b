//! The GPU engine: WGSL compute kernels through wgpu, with f32 CPU twins.

mod batch;
mod context;
pub(crate) mod engine;
pub(crate) mod layout;
pub mod render;
pub mod shaders;
pub mod timer;
pub mod twin;

pub use batch::{attribute_bits, dispatch_size, plan, Batch};
pub use context::{GpuContext, ENV_ADAPTER, ENV_BACKEND};
pub use engine::{assemble, ChunkData, Engine, EngineOptions, GpuChunk, GpuTessellation};
pub use layout::*;
pub use timer::GpuTimer;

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
    /// `shaders/adaptive_count.wgsl`: chords per piece.
    AdaptiveCount,
    /// `shaders/adaptive_verify.wgsl`: chord bounds of one search round.
    AdaptiveVerify,
    /// `shaders/adaptive_update.wgsl`: accept or grow each piece's count.
    AdaptiveUpdate,
    /// `shaders/adaptive_ranges.wgsl`: draw arguments and the indirect dispatch.
    AdaptiveRanges,
    /// `shaders/adaptive_eval.wgsl`: vertices of adaptive tessellation.
    AdaptiveEval,
    /// `shaders/scan_block.wgsl`: exclusive scan within blocks.
    ScanBlock,
    /// `shaders/scan_add.wgsl`: adds scanned block totals.
    ScanAdd,
    /// `shaders/fan_args.wgsl`: triangle-fan draw arguments for the path fill.
    FanArgs,
}

impl Kernel {
    /// Every kernel.
    pub const ALL: [Kernel; 12] = [
        Kernel::DeCasteljau,
        Kernel::Horner,
        Kernel::ForwardDifferencing,
        Kernel::Fill,
        Kernel::AdaptiveCount,
        Kernel::AdaptiveVerify,
        Kernel::AdaptiveUpdate,
        Kernel::AdaptiveRanges,
        Kernel::AdaptiveEval,
        Kernel::ScanBlock,
        Kernel::ScanAdd,
        Kernel::FanArgs,
    ];
    /// The kernels of uniform sampling (built by [`Engine`]).
    pub const UNIFORM: [Kernel; 4] = [
        Kernel::DeCasteljau,
        Kernel::Horner,
        Kernel::ForwardDifferencing,
        Kernel::Fill,
    ];

    /// Invocations per workgroup.
    pub fn workgroup_size(self) -> u32 {
        match self {
            Kernel::ScanBlock | Kernel::ScanAdd => 256,
            _ => 64,
        }
    }

    /// The WGSL entry point, also the name of the shader file and of the CPU twin.
    pub fn entry_point(self) -> &'static str {
        match self {
            Kernel::DeCasteljau => "de_casteljau",
            Kernel::Horner => "horner",
            Kernel::ForwardDifferencing => "forward_differencing",
            Kernel::Fill => "fill",
            Kernel::AdaptiveCount => "adaptive_count",
            Kernel::AdaptiveVerify => "adaptive_verify",
            Kernel::AdaptiveUpdate => "adaptive_update",
            Kernel::AdaptiveRanges => "adaptive_ranges",
            Kernel::AdaptiveEval => "adaptive_eval",
            Kernel::ScanBlock => "scan_block",
            Kernel::ScanAdd => "scan_add",
            Kernel::FanArgs => "fan_args",
        }
    }
}
