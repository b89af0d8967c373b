//! WGSL sources and their builds. A build ([`ShaderBuild`]) is one kernel file with the shared
//! files it includes (`#include "file.wgsl"` lines, each file once), the size of its private
//! arrays (`MAX_POINTS`, which WGSL requires to be a constant expression, so it is the one line
//! the build writes), the type of its positions (the file that `positions.wgsl` stands for:
//! itself, vec4, or `positions_vec2.wgsl`, and likewise `triangles.wgsl` of the stroke passes;
//! a storage array's type cannot be an override), and
//! values for the file's `override` constants, which wgpu sets through
//! `PipelineCompilationOptions::constants`. No build edits the text of a file.
//!
//! Which builds the engines make, and the measured gain that keeps each, are listed in
//! BENCHMARKS.md ("Shader builds"). `src/layout_tests.rs` validates every build with naga, with
//! its override constants applied as wgpu applies them.

use super::Kernel;

/// The WGSL files of the compute kernels and what they include, by the names `#include` lines
/// use (a kernel's file is named for its entry point).
const FILES: [(&str, &str); 20] = [
    ("shared.wgsl", include_str!("../../shaders/shared.wgsl")),
    (
        "positions.wgsl",
        include_str!("../../shaders/positions.wgsl"),
    ),
    (
        "positions_vec2.wgsl",
        include_str!("../../shaders/positions_vec2.wgsl"),
    ),
    (
        "triangles.wgsl",
        include_str!("../../shaders/triangles.wgsl"),
    ),
    (
        "triangles_vec2.wgsl",
        include_str!("../../shaders/triangles_vec2.wgsl"),
    ),
    (
        "adaptive_shared.wgsl",
        include_str!("../../shaders/adaptive_shared.wgsl"),
    ),
    (
        "stroke_shared.wgsl",
        include_str!("../../shaders/stroke_shared.wgsl"),
    ),
    (
        "de_casteljau.wgsl",
        include_str!("../../shaders/de_casteljau.wgsl"),
    ),
    ("horner.wgsl", include_str!("../../shaders/horner.wgsl")),
    (
        "forward_differencing.wgsl",
        include_str!("../../shaders/forward_differencing.wgsl"),
    ),
    ("fill.wgsl", include_str!("../../shaders/fill.wgsl")),
    (
        "adaptive_ranges.wgsl",
        include_str!("../../shaders/adaptive_ranges.wgsl"),
    ),
    (
        "adaptive_walk.wgsl",
        include_str!("../../shaders/adaptive_walk.wgsl"),
    ),
    (
        "adaptive_walk_eval.wgsl",
        include_str!("../../shaders/adaptive_walk_eval.wgsl"),
    ),
    (
        "adaptive_eval.wgsl",
        include_str!("../../shaders/adaptive_eval.wgsl"),
    ),
    (
        "scan_block.wgsl",
        include_str!("../../shaders/scan_block.wgsl"),
    ),
    ("scan_add.wgsl", include_str!("../../shaders/scan_add.wgsl")),
    ("fan_args.wgsl", include_str!("../../shaders/fan_args.wgsl")),
    (
        "stroke_count.wgsl",
        include_str!("../../shaders/stroke_count.wgsl"),
    ),
    (
        "stroke_write.wgsl",
        include_str!("../../shaders/stroke_write.wgsl"),
    ),
];

/// The text of shader file `name` (see [`FILES`]).
pub(crate) fn file(name: &str) -> Option<&'static str> {
    FILES.iter().find(|(n, _)| *n == name).map(|(_, s)| *s)
}

/// A malformed `#include` line: a programming error in the crate's own WGSL, caught by the naga
/// test of every build.
#[derive(Debug, PartialEq, Eq)]
pub(crate) struct IncludeError {
    /// The file that holds the line.
    pub(crate) file: String,
    /// 1-based line number.
    pub(crate) line: usize,
    /// What is wrong.
    pub(crate) reason: String,
}

impl std::fmt::Display for IncludeError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}:{}: {}", self.file, self.line, self.reason)
    }
}

/// `name`'s text with its `#include "other.wgsl"` lines replaced by those files (recursively),
/// each file pulled in at its first include only; `files` resolves names. Any other line
/// starting with `#` is an error, so that no directive is silently passed to naga.
pub(crate) fn expand(
    name: &str,
    files: &dyn Fn(&str) -> Option<&'static str>,
) -> Result<String, IncludeError> {
    fn walk(
        name: &str,
        files: &dyn Fn(&str) -> Option<&'static str>,
        seen: &mut Vec<String>,
        out: &mut String,
    ) -> Result<(), IncludeError> {
        seen.push(name.to_string());
        let text = files(name).ok_or_else(|| IncludeError {
            file: name.to_string(),
            line: 0,
            reason: "no such shader file".into(),
        })?;
        for (i, line) in text.lines().enumerate() {
            let trimmed = line.trim();
            if !trimmed.starts_with('#') {
                out.push_str(line);
                out.push('\n');
                continue;
            }
            let bad = |reason: String| IncludeError {
                file: name.to_string(),
                line: i + 1,
                reason,
            };
            let target = trimmed
                .strip_prefix("#include")
                .map(str::trim)
                .and_then(|t| t.strip_prefix('"'))
                .and_then(|t| t.strip_suffix('"'))
                .ok_or_else(|| bad(format!("`{trimmed}`: expected `#include \"file.wgsl\"`")))?;
            if files(target).is_none() {
                return Err(bad(format!(
                    "includes `{target}`, which is not a shader file"
                )));
            }
            if !seen.iter().any(|s| s == target) {
                walk(target, files, seen, out)?;
            }
        }
        Ok(())
    }
    let mut out = String::new();
    walk(name, files, &mut Vec::new(), &mut out)?;
    Ok(out)
}

/// One build of a kernel: its file (named for its entry point) with what it includes, the size
/// of its private arrays and values for its `override` constants.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct ShaderBuild {
    /// The kernel, whose entry point the pipeline runs.
    pub(crate) kernel: Kernel,
    /// `MAX_POINTS`: control points the private arrays hold (4, 8 or 32), for the kernels that
    /// include `shared.wgsl`.
    pub(crate) points: u32,
    /// `override` constants and their values.
    pub(crate) constants: Vec<(&'static str, f64)>,
    /// Positions as vec2 (`positions_vec2.wgsl` for `positions.wgsl`, and for the stroke
    /// passes `triangles_vec2.wgsl` for `triangles.wgsl`).
    pub(crate) vec2_positions: bool,
}

impl ShaderBuild {
    /// The default build of `kernel`: arrays of [`super::layout::MAX_POINTS`] points, every override at
    /// its default.
    pub(crate) fn new(kernel: Kernel) -> Self {
        Self {
            kernel,
            points: super::layout::MAX_POINTS,
            constants: Vec::new(),
            vec2_positions: false,
        }
    }

    /// The build storing positions as vec2 (x, y), for frames of 2D curves that ask for it.
    pub(crate) fn vec2_positions(mut self) -> Self {
        self.vec2_positions = true;
        self
    }

    /// The build with arrays of `points` control points.
    pub(crate) fn points(mut self, points: u32) -> Self {
        self.points = points;
        self
    }

    /// The build with override `name` set to `value` (replacing an earlier value).
    pub(crate) fn set(mut self, name: &'static str, value: impl Into<f64>) -> Self {
        self.constants.retain(|(n, _)| *n != name);
        self.constants.push((name, value.into()));
        self
    }

    /// The value this build gives override `name`, if it sets one.
    #[cfg(test)]
    pub(crate) fn get(&self, name: &str) -> Option<f64> {
        self.constants
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(_, v)| *v)
    }

    /// The WGSL text of the build: `MAX_POINTS`, then the kernel's file with its includes.
    pub(crate) fn source(&self) -> String {
        let name = format!("{}.wgsl", self.kernel.entry_point());
        let files = |n: &str| match n {
            "positions.wgsl" if self.vec2_positions => file("positions_vec2.wgsl"),
            "triangles.wgsl" if self.vec2_positions => file("triangles_vec2.wgsl"),
            _ => file(n),
        };
        let body =
            expand(&name, &files).unwrap_or_else(|e| panic!("the crate's WGSL is malformed: {e}"));
        format!(
            "const MAX_POINTS: u32 = {}u;\n{body}",
            self.points.clamp(1, super::layout::MAX_POINTS)
        )
    }
}

/// Control points the small variant of the adaptive kernels holds (degree ≤ 7). Their private
/// arrays are a quarter of the size, which matters on software rasterizers (lavapipe keeps them in
/// scratch memory and zero-fills them on every call).
pub(crate) const SMALL_POINTS: u32 = 8;

/// Control points of the cubic builds (degree ≤ 3): de Casteljau's `jet` folds to straight-line
/// code with no private array.
pub(crate) const CUBIC_POINTS: u32 = 4;

/// Vertices per invocation of the block builds of the uniform kernels, largest first. (Blocks of
/// 64 on CPU adapters gained nothing on llvmpipe: BENCHMARKS.md, "Shader builds".)
pub(crate) const BLOCKS: [u32; 2] = [16, 4];

/// The uniform kernels with builds for degree ≤ 3 ([`cubic_build`]).
pub(crate) const CUBIC_KERNELS: [Kernel; 3] = [
    Kernel::DeCasteljau,
    Kernel::Horner,
    Kernel::ForwardDifferencing,
];

/// The anchor spacings of forward differencing's cubic builds for each block, largest first: a
/// batch takes the largest that divides its block and is at most every segment's chunk.
pub(crate) const FORWARD_ANCHORS: [(u32, &[u32]); 2] = [(16, &[16, 8, 4]), (4, &[4])];

/// The anchor spacings of forward differencing's builds in blocks of `block` vertices.
pub(crate) fn forward_anchors(block: u32) -> &'static [u32] {
    FORWARD_ANCHORS
        .iter()
        .find(|(b, _)| *b == block)
        .map_or(&[], |(_, anchors)| anchors)
}

/// The cubic builds made for blocks of `blocks` vertices ([`BLOCKS`], or none):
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
/// in straight-line code (`SMALL_DEGREE`; de Casteljau's `jet` with [`CUBIC_POINTS`]), `block`
/// consecutive vertices per invocation from control points loaded once (more than one only for
/// dispatches whose segments all have the same vertex count, a multiple of `block`); forward
/// differencing anchors at every `anchor`-th vertex (a divisor of `block`), so that its loops
/// have constant trip counts.
pub(crate) fn cubic_build(kernel: Kernel, block: u32, anchor: u32) -> ShaderBuild {
    let b = ShaderBuild::new(kernel).set("VERTICES_PER_INVOCATION", block);
    match kernel {
        Kernel::DeCasteljau => b.points(CUBIC_POINTS),
        Kernel::Horner => b.set("SMALL_DEGREE", true),
        _ => b.set("SMALL_DEGREE", true).set("ANCHOR_EVERY", anchor),
    }
}

/// A build of a uniform kernel for degree ≤ 7 ([`SMALL_POINTS`]), `block` consecutive vertices
/// per invocation (de Casteljau and Horner: block loops that load the points once,
/// `shaders/de_casteljau.wgsl`, `horner_eight` in `shaders/horner.wgsl`; forward differencing:
/// `forward_eight`, its walk in registers with an anchor every `anchor` vertices).
pub(crate) fn small_build(kernel: Kernel, block: u32, anchor: u32) -> ShaderBuild {
    let b = ShaderBuild::new(kernel).points(SMALL_POINTS);
    match (block, kernel) {
        (1, _) => b,
        (_, Kernel::ForwardDifferencing) => b
            .set("VERTICES_PER_INVOCATION", block)
            .set("ANCHOR_EVERY", anchor),
        _ => b.set("VERTICES_PER_INVOCATION", block),
    }
}

/// A build of the walk (`adaptive_walk`) for pieces of at most `points` control points: the
/// closed forms' build (`hull` false: lines, quadratics, cubics and conics, [`CUBIC_POINTS`]),
/// or a hull build for every other piece (`WALK_HULL`; `HULL_STRIDE` 4 above [`SMALL_POINTS`],
/// within lavapipe's loop budget at degree 31).
pub(crate) fn walk_build(points: u32, hull: bool) -> ShaderBuild {
    let b = ShaderBuild::new(Kernel::AdaptiveWalk).points(points);
    match (hull, points > SMALL_POINTS) {
        (false, _) => b,
        (true, false) => b.set("WALK_HULL", true),
        (true, true) => b.set("WALK_HULL", true).set("HULL_STRIDE", 4),
    }
}

/// The closed forms' walk for polynomial pieces only (lines, quadratics and cubics with equal
/// weights): `WALK_POLYNOMIAL`, the conics' code compiled out.
pub(crate) fn polynomial_walk_build() -> ShaderBuild {
    walk_build(CUBIC_POINTS, false).set("WALK_POLYNOMIAL", true)
}

/// `build` writing positions only: `ATTRIBUTES` false in `shaders/shared.wgsl`, so the
/// attribute code is compiled out rather than skipped by a branch on `params.attributes`
/// (software rasterizers run both sides of such a branch).
pub(crate) fn positions_only(build: ShaderBuild) -> ShaderBuild {
    build.set("ATTRIBUTES", false)
}

/// `build` without explicit parameters: `EXPLICIT_U` false in `shaders/shared.wgsl`, so every
/// vertex takes its evenly spaced u without a branch on `params.flags`.
pub(crate) fn evenly_spaced(build: ShaderBuild) -> ShaderBuild {
    build.set("EXPLICIT_U", false)
}

/// `build` for batches whose control points all have weight 1: `POLYNOMIAL` true in
/// `shaders/shared.wgsl`, so the weights' arithmetic and the homogeneous division are compiled
/// out.
pub(crate) fn polynomial(build: ShaderBuild) -> ShaderBuild {
    build.set("POLYNOMIAL", true)
}

/// `build` for batches whose control points all have z = 0: `PLANE` true in
/// `shaders/shared.wgsl`, so z is neither loaded nor computed.
pub(crate) fn planar(build: ShaderBuild) -> ShaderBuild {
    build.set("PLANE", true)
}

/// The closed forms' walk `build` for frames made for drawing only
/// ([`crate::gpu::AdaptiveFrame::for_drawing`]): `WALK_PARAMETERS` false, no parameter u
/// written.
pub(crate) fn without_parameters(build: ShaderBuild) -> ShaderBuild {
    build.set("WALK_PARAMETERS", false)
}

/// The WGSL text of a kernel's default build.
#[cfg(test)]
pub(crate) fn source(kernel: Kernel) -> String {
    ShaderBuild::new(kernel).source()
}

/// The stencil-then-cover render shader of the path fill (vertex and fragment stages).
#[cfg(feature = "raster")]
pub(crate) const FILL_PATHS: &str = include_str!("../../shaders/fill_paths.wgsl");
/// Group layers of the rasterizer: composite and mask passes.
#[cfg(feature = "raster")]
pub(crate) const COMPOSITE: &str = include_str!("../../shaders/composite.wgsl");

#[cfg(test)]
mod tests {
    use super::*;

    fn table(name: &str) -> Option<&'static str> {
        match name {
            "a.wgsl" => Some("#include \"b.wgsl\"\n#include \"c.wgsl\"\nfn a() {}"),
            "b.wgsl" => Some("#include \"c.wgsl\"\nfn b() {}"),
            "c.wgsl" => Some("  #include \"a.wgsl\"\nfn c() {}"),
            "bad.wgsl" => Some("fn x() {}\n#define X 1"),
            "missing.wgsl" => Some("\n\n#include \"nowhere.wgsl\""),
            "unquoted.wgsl" => Some("#include c.wgsl"),
            _ => None,
        }
    }

    #[test]
    fn includes_pull_each_file_in_once_before_its_first_user() {
        let got = expand("a.wgsl", &table).unwrap();
        assert_eq!(got, "fn c() {}\nfn b() {}\nfn a() {}\n");
        // A file including itself through a cycle is not pulled in twice.
        assert_eq!(
            expand("c.wgsl", &table).unwrap(),
            "fn b() {}\nfn a() {}\nfn c() {}\n"
        );
    }

    #[test]
    fn a_bad_directive_names_its_file_and_line() {
        let e = expand("bad.wgsl", &table).unwrap_err();
        assert_eq!((e.file.as_str(), e.line), ("bad.wgsl", 2));
        assert!(e.reason.contains("#define X 1"), "{e}");
        let e = expand("missing.wgsl", &table).unwrap_err();
        assert_eq!((e.file.as_str(), e.line), ("missing.wgsl", 3));
        assert!(e.reason.contains("nowhere.wgsl"), "{e}");
        let e = expand("unquoted.wgsl", &table).unwrap_err();
        assert_eq!(e.line, 1);
        assert!(expand("none.wgsl", &table).is_err());
    }

    #[test]
    fn every_kernel_file_expands() {
        for k in Kernel::ALL {
            let src = ShaderBuild::new(k).source();
            assert!(!src.lines().any(|l| l.trim_start().starts_with('#')));
            assert!(src.contains(&format!("fn {}(", k.entry_point())));
        }
        assert!(source(Kernel::AdaptiveWalk).starts_with("const MAX_POINTS: u32 = 32u;\n"));
        let b = walk_build(CUBIC_POINTS, false);
        assert!(b.source().starts_with("const MAX_POINTS: u32 = 4u;\n"));
        assert_eq!(b.clone().set("A", 1).set("A", 2).get("A"), Some(2.0));
    }
}
