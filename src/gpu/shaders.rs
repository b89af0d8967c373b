//! WGSL sources: each kernel file is compiled with `shaders/shared.wgsl` prepended.

use super::Kernel;

/// The shared layout and helpers.
pub(crate) const SHARED: &str = include_str!("../../shaders/shared.wgsl");

/// The shared layout of the adaptive kernels, prepended after [`SHARED`].
pub(crate) const ADAPTIVE_SHARED: &str = include_str!("../../shaders/adaptive_shared.wgsl");

/// The shared layout and geometry of the stroke kernels (they stand alone otherwise).
pub(crate) const STROKE_SHARED: &str = include_str!("../../shaders/stroke_shared.wgsl");

/// Control points the small variant of the adaptive kernels holds (degree ≤ 7). Their private
/// arrays are a quarter of the size, which matters on software rasterizers (lavapipe keeps them in
/// scratch memory and zero-fills them on every call).
pub(crate) const SMALL_POINTS: u32 = 8;

/// Control points of the cubic variant of the de Casteljau kernel (degree ≤ 3): `jet` folds to
/// straight-line code with no private array, about 3× faster on lavapipe (`casteljau bench`).
pub(crate) const CUBIC_POINTS: u32 = 4;

/// Vertices per invocation of the block builds of the uniform kernels on GPUs, largest first.
pub(crate) const CUBIC_BLOCKS: [u32; 2] = [16, 4];

/// The same on CPU adapters (lavapipe, other software rasterizers), where a lane's loads cost
/// far more than its arithmetic: each load of a storage buffer is a loop over the SIMD group's
/// lanes, one scalar read at a time into a vector kept in memory. Blocks of 64 vertices load a
/// segment's record and points once for 64 vertices instead of 16: on lavapipe they took de
/// Casteljau, Horner and forward differencing on the bench's cubics (64 samples) from about
/// 43, 45 and 41 ms to 22, 25 and 22 ms, η from about 0.5 to 0.85–0.99 (BENCHMARKS.md). On a GPU
/// they would leave a quarter of the invocations to hide memory latency with, unmeasured here.
pub(crate) const CPU_BLOCKS: [u32; 3] = [64, 16, 4];

/// The uniform kernels with builds for degree ≤ 3 ([`cubic_source`]).
pub(crate) const CUBIC_KERNELS: [Kernel; 3] = [
    Kernel::DeCasteljau,
    Kernel::Horner,
    Kernel::ForwardDifferencing,
];

/// The anchor spacings of forward differencing's cubic builds for each block, largest first: a
/// batch takes the largest that divides its block and is at most every segment's chunk.
pub(crate) const FORWARD_ANCHORS: [(u32, &[u32]); 3] =
    [(64, &[16, 8, 4]), (16, &[16, 8, 4]), (4, &[4])];

/// The anchor spacings of forward differencing's builds in blocks of `block` vertices.
pub(crate) fn forward_anchors(block: u32) -> &'static [u32] {
    FORWARD_ANCHORS
        .iter()
        .find(|(b, _)| *b == block)
        .map_or(&[], |(_, anchors)| anchors)
}

/// The cubic builds made for blocks of `blocks` vertices ([`CUBIC_BLOCKS`] or [`CPU_BLOCKS`]):
/// (kernel, vertices per invocation, anchor spacing). Forward differencing has block builds
/// only (a one-vertex build would anchor at every vertex: direct evaluation, not a walk), one per
/// anchor spacing of [`FORWARD_ANCHORS`]; the others anchor nothing (spacing 1).
pub(crate) fn cubic_builds(blocks: &[u32]) -> Vec<(Kernel, u32, u32)> {
    CUBIC_KERNELS
        .iter()
        .flat_map(|&k| -> Vec<(Kernel, u32, u32)> {
            if k == Kernel::ForwardDifferencing {
                blocks
                    .iter()
                    .flat_map(|&b| forward_anchors(b).iter().map(move |&a| (k, b, a)))
                    .collect()
            } else {
                [1].into_iter()
                    .chain(blocks.iter().copied())
                    .map(|b| (k, b, 1))
                    .collect()
            }
        })
        .collect()
}

/// A cubic build of a uniform kernel (de Casteljau, Horner or forward differencing): degree ≤ 3
/// in straight-line code (`jet` folds with [`CUBIC_POINTS`]; Horner's and forward differencing's
/// own small-degree paths), `block` consecutive vertices per invocation from control points loaded
/// once (more than one only for dispatches whose segments all have the same vertex count, a
/// multiple of `block`). On lavapipe 16 vertices per invocation run about twice as fast as one,
/// and 64 twice as fast as 16 ([`CPU_BLOCKS`]; `casteljau bench`). Forward differencing anchors
/// at every `anchor`-th vertex (a divisor of `block`), so that its loops have constant trip
/// counts: on the bench's cubics (chunk 6) anchors every 4 took it from 1.5× to about 1× de
/// Casteljau's time.
pub(crate) fn cubic_source(kernel: Kernel, block: u32, anchor: u32) -> String {
    let base = match kernel {
        // `jet` folds to straight-line code with four points.
        Kernel::DeCasteljau => source_with_points(kernel, CUBIC_POINTS),
        // The others have small-degree paths of their own (the general paths keep their layout).
        _ => source(kernel),
    };
    base.replace(
        "const VERTICES_PER_INVOCATION: u32 = 1u;",
        &format!("const VERTICES_PER_INVOCATION: u32 = {block}u;"),
    )
    .replace(
        "const SMALL_DEGREE: bool = false;",
        "const SMALL_DEGREE: bool = true;",
    )
    .replace(
        "const ANCHOR_EVERY: u32 = 1u;",
        &format!("const ANCHOR_EVERY: u32 = {anchor}u;"),
    )
}

/// A build of a uniform kernel for degree ≤ 7 ([`SMALL_POINTS`]), `block` consecutive vertices
/// per invocation (more than one for de Casteljau and Horner only, whose block loops load the
/// points once: `shaders/de_casteljau.wgsl`, `horner_eight` in `shaders/horner.wgsl`).
pub(crate) fn small_source(kernel: Kernel, block: u32) -> String {
    source_with_points(kernel, SMALL_POINTS).replace(
        "const VERTICES_PER_INVOCATION: u32 = 1u;",
        &format!("const VERTICES_PER_INVOCATION: u32 = {block}u;"),
    )
}

/// A build of the walk (`adaptive_walk`) for pieces of at most `points` control points: the
/// closed forms' build (`hull` false: lines, quadratics, cubics and conics, [`CUBIC_POINTS`]),
/// or a hull build for every other piece (`shaders/adaptive_walk.wgsl`, `WALK_HULL`).
pub(crate) fn walk_source(points: u32, hull: bool) -> String {
    let s = source_with_points(Kernel::AdaptiveWalk, points);
    if !hull {
        return s;
    }
    let s = s.replace(
        "const WALK_HULL: bool = false;",
        "const WALK_HULL: bool = true;",
    );
    // Within lavapipe's loop budget at degree 31 (`HULL_STRIDE` in adaptive_shared.wgsl).
    if points > SMALL_POINTS {
        s.replace(
            "const HULL_STRIDE: u32 = 1u;",
            "const HULL_STRIDE: u32 = 4u;",
        )
    } else {
        s
    }
}

/// `source` as a position-only build: `ATTRIBUTES` false in `shaders/shared.wgsl`, so the
/// attribute code is compiled out rather than skipped by a branch on `params.attributes`.
/// Software rasterizers run both sides of such a branch: on lavapipe the attribute code cost the
/// adaptive frame a fifth of its time and de Casteljau's cubic build 40 % with no attribute
/// requested (`casteljau bench`).
pub(crate) fn positions_only(source: String) -> String {
    source.replace(
        "const ATTRIBUTES: bool = true;",
        "const ATTRIBUTES: bool = false;",
    )
}

/// `source` without explicit parameters: `EXPLICIT_U` false in `shaders/shared.wgsl`, so every
/// vertex takes its evenly spaced u without a branch on `params.flags` (on lavapipe the branch
/// and its masked load cost de Casteljau's cubic build about a tenth of its time).
pub(crate) fn evenly_spaced(source: String) -> String {
    source.replace(
        "const EXPLICIT_U: bool = true;",
        "const EXPLICIT_U: bool = false;",
    )
}

/// `source` for batches whose control points all have weight 1: `POLYNOMIAL` true in
/// `shaders/shared.wgsl`, so the weights' arithmetic and the homogeneous division are compiled
/// out. With [`planar`], on lavapipe this took de Casteljau's cubic build on the bench's cubics
/// about a sixth faster (`casteljau bench`).
pub(crate) fn polynomial(source: String) -> String {
    source.replace(
        "const POLYNOMIAL: bool = false;",
        "const POLYNOMIAL: bool = true;",
    )
}

/// The closed forms' walk `source` for frames made for drawing only
/// ([`crate::gpu::AdaptiveFrame::for_drawing`]): `WALK_PARAMETERS` false, no parameter u
/// written (on lavapipe those stores took 5–10 % of the walk on the bench's cubics).
pub(crate) fn without_parameters(source: String) -> String {
    source.replace(
        "const WALK_PARAMETERS: bool = true;",
        "const WALK_PARAMETERS: bool = false;",
    )
}

/// The closed forms' walk `source` storing x and y of each vertex only (`store_position` in
/// `shaders/adaptive_walk.wgsl`, through a `vec2` view of the same binding), for slots whose
/// every vertex holds z = 0 and w = 1 already: the plane builds (`Slot::zw` in
/// `src/gpu/adaptive.rs`).
pub(crate) fn xy_stores(source: String) -> String {
    const STORE: &str = "fn store_position(i: u32, v: vec4<f32>) {\n    positions[i] = v;\n}";
    debug_assert!(source.contains(STORE));
    source.replace(
        STORE,
        "@group(0) @binding(3) var<storage, read_write> positions_xy: array<vec2<f32>>;\n\
         fn store_position(i: u32, v: vec4<f32>) {\n    positions_xy[2u * i] = v.xy;\n}",
    )
}

/// `source` for batches whose control points all have z = 0: `PLANE` true in
/// `shaders/shared.wgsl`, so z is neither loaded nor computed.
pub(crate) fn planar(source: String) -> String {
    source.replace("const PLANE: bool = false;", "const PLANE: bool = true;")
}

/// The closed forms' walk for polynomial pieces only (lines, quadratics and cubics with equal
/// weights): `WALK_POLYNOMIAL` true, the conics' code compiled out. On lavapipe, where both sides
/// of a branch on the piece run, this took the walk pass on the bench's cubics from ~45 to ~30 ms.
pub(crate) fn polynomial_walk_source() -> String {
    walk_source(CUBIC_POINTS, false).replace(
        "const WALK_POLYNOMIAL: bool = false;",
        "const WALK_POLYNOMIAL: bool = true;",
    )
}

/// The source of a kernel for segments or pieces of degree < `points` (4, 8 or 32).
pub(crate) fn source_with_points(kernel: Kernel, points: u32) -> String {
    source(kernel).replace(
        "const MAX_POINTS: u32 = 32u;",
        &format!("const MAX_POINTS: u32 = {points}u;"),
    )
}

/// The stencil-then-cover render shader of the path fill (vertex and fragment stages).
#[cfg(feature = "raster")]
pub(crate) const FILL_PATHS: &str = include_str!("../../shaders/fill_paths.wgsl");
/// Group layers of the rasterizer: composite and mask passes.
#[cfg(feature = "raster")]
pub(crate) const COMPOSITE: &str = include_str!("../../shaders/composite.wgsl");

/// The WGSL source of a kernel, shared parts included.
pub(crate) fn source(kernel: Kernel) -> String {
    let body = match kernel {
        Kernel::DeCasteljau => include_str!("../../shaders/de_casteljau.wgsl"),
        Kernel::Horner => include_str!("../../shaders/horner.wgsl"),
        Kernel::ForwardDifferencing => include_str!("../../shaders/forward_differencing.wgsl"),
        Kernel::Fill => include_str!("../../shaders/fill.wgsl"),
        Kernel::AdaptiveRanges => include_str!("../../shaders/adaptive_ranges.wgsl"),
        Kernel::AdaptiveWalk => include_str!("../../shaders/adaptive_walk.wgsl"),
        Kernel::AdaptiveWalkEval => include_str!("../../shaders/adaptive_walk_eval.wgsl"),
        Kernel::AdaptiveEval => include_str!("../../shaders/adaptive_eval.wgsl"),
        // The scan kernels stand alone.
        Kernel::ScanBlock => return include_str!("../../shaders/scan_block.wgsl").to_string(),
        Kernel::ScanAdd => return include_str!("../../shaders/scan_add.wgsl").to_string(),
        Kernel::FanArgs => return include_str!("../../shaders/fan_args.wgsl").to_string(),
        Kernel::StrokeCount => {
            return format!(
                "{STROKE_SHARED}\n{}",
                include_str!("../../shaders/stroke_count.wgsl")
            )
        }
        Kernel::StrokeWrite => {
            return format!(
                "{STROKE_SHARED}\n{}",
                include_str!("../../shaders/stroke_write.wgsl")
            )
        }
    };
    match kernel {
        Kernel::AdaptiveRanges
        | Kernel::AdaptiveWalk
        | Kernel::AdaptiveWalkEval
        | Kernel::AdaptiveEval => {
            format!("{SHARED}\n{ADAPTIVE_SHARED}\n{body}")
        }
        _ => format!("{SHARED}\n{body}"),
    }
}
