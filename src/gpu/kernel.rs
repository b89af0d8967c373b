//! The compute kernels by name: each one WGSL entry point, file and CPU twin.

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
    #[cfg_attr(
        not(any(test, feature = "raster", feature = "twins")),
        allow(dead_code)
    )]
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
    #[cfg_attr(not(any(test, feature = "twins")), allow(dead_code))]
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
    /// The kernels of uniform sampling (built by [`super::UniformEngine`]).
    pub const UNIFORM: [Kernel; 4] = [
        Kernel::DeCasteljau,
        Kernel::Horner,
        Kernel::ForwardDifferencing,
        Kernel::Fill,
    ];

    /// Invocations per workgroup (64 for every kernel).
    #[cfg_attr(not(any(test, feature = "twins")), allow(dead_code))]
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
