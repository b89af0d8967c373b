//! The GPU engine: WGSL compute kernels through wgpu, with f32 CPU twins.

mod batch;
mod context;
mod engine;
mod layout;
pub mod render;
pub mod shaders;
pub mod twin;

pub use batch::{attribute_bits, dispatch_size, plan, Batch};
pub use context::{GpuContext, ENV_ADAPTER, ENV_BACKEND};
pub use engine::{assemble, ChunkData, Engine, EngineOptions, GpuChunk, GpuTessellation};
pub use layout::*;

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
}

impl Kernel {
    /// Every kernel.
    pub const ALL: [Kernel; 4] = [
        Kernel::DeCasteljau,
        Kernel::Horner,
        Kernel::ForwardDifferencing,
        Kernel::Fill,
    ];

    /// The WGSL entry point, also the name of the shader file and of the CPU twin.
    pub fn entry_point(self) -> &'static str {
        match self {
            Kernel::DeCasteljau => "de_casteljau",
            Kernel::Horner => "horner",
            Kernel::ForwardDifferencing => "forward_differencing",
            Kernel::Fill => "fill",
        }
    }
}
