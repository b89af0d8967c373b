//! WGSL sources: each kernel file is compiled with `shaders/shared.wgsl` prepended.

use super::Kernel;

/// The shared layout and helpers.
pub const SHARED: &str = include_str!("../../shaders/shared.wgsl");

/// The WGSL source of a kernel, shared part included.
pub fn source(kernel: Kernel) -> String {
    let body = match kernel {
        Kernel::DeCasteljau => include_str!("../../shaders/de_casteljau.wgsl"),
        Kernel::Horner => include_str!("../../shaders/horner.wgsl"),
        Kernel::ForwardDifferencing => include_str!("../../shaders/forward_differencing.wgsl"),
        Kernel::Fill => include_str!("../../shaders/fill.wgsl"),
    };
    format!("{SHARED}\n{body}")
}
