//! Adaptive tessellation to a tolerance: the policy shared by the GPU kernels
//! (`shaders/adaptive_*.wgsl`) and its f64 CPU reference [`flatten_cpu`].
//!
//! Contract: the largest distance from any point of a segment to its output polyline is at most
//! the tolerance, on both backends, f32 rounding included. Each segment is cut into pieces whose
//! weights have one sign, each moved to its start and scaled by a power of two (exact; the f32
//! kernels neither underflow nor overflow at any scale). Each piece's chords are placed by the
//! walk (module `walk`), or where it would need more chords than the Wang-type uniform count, by
//! that many uniform steps. Every bound uses the tolerance less a rounding margin; a segment
//! whose margin reaches the tolerance is an error naming it (its coordinates are too large for
//! the arithmetic at that tolerance).
//!
//! The proof (pieces, the uniform fallback, the rounding margin of every vertex kind):
//! `docs/tolerance.md`.

use crate::cpu::bernstein as bz;
use crate::cpu::curve::{project, Curve, Dim};
use crate::cpu::segment::Segment;
use crate::error::Num;
use crate::error::{Error, Result};
use crate::eval::{frame, AttributeSet, SegmentSamples, Tessellation, F32_EPS};
use glam::{DVec3, DVec4};

mod plan;
pub(crate) use plan::*;
#[cfg(test)]
mod tests;

pub(crate) mod lanes;
pub(crate) mod output;
pub use output::Polylines;
mod simd;
pub use simd::{simd_lanes, simd_name, SimdLanes};
pub(crate) mod walk;

/// Default tolerance: a quarter of a pixel.
pub const DEFAULT_TOLERANCE: f64 = 0.25;
/// Default most vertices per segment piece.
pub const DEFAULT_CAP: u32 = 1 << 16;

/// What to do when a piece needs more vertices than the cap.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum CapPolicy {
    /// Fail, naming the segment.
    #[default]
    Error,
    /// Return the capped result (which may exceed the tolerance) and list the segment.
    Warn,
}

/// Options of adaptive tessellation.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub struct FlattenOptions {
    /// Largest allowed deviation, in the curves' units (> 0).
    pub tolerance: f64,
    /// Most vertices per piece (≥ 2).
    pub cap: u32,
    /// What to do over the cap.
    pub on_cap: CapPolicy,
    /// Attributes besides positions.
    pub attributes: AttributeSet,
    /// How many plane curves the f64 reference walks side by side in SIMD lanes (the GPU
    /// engines ignore it).
    pub simd: SimdLanes,
}

impl Default for FlattenOptions {
    fn default() -> Self {
        FlattenOptions {
            tolerance: DEFAULT_TOLERANCE,
            cap: DEFAULT_CAP,
            on_cap: CapPolicy::Error,
            attributes: AttributeSet::NONE,
            simd: SimdLanes::Widest,
        }
    }
}

impl FlattenOptions {
    /// Options with a tolerance.
    pub fn tolerance(tolerance: f64) -> Self {
        FlattenOptions {
            tolerance,
            ..Default::default()
        }
    }
    /// Set the cap.
    pub fn cap(mut self, cap: u32) -> Self {
        self.cap = cap;
        self
    }
    /// Set the cap policy.
    pub fn on_cap(mut self, on_cap: CapPolicy) -> Self {
        self.on_cap = on_cap;
        self
    }
    /// Set the attributes.
    pub fn attributes(mut self, attributes: AttributeSet) -> Self {
        self.attributes = attributes;
        self
    }
    /// Set the SIMD lanes of the f64 reference.
    pub fn simd(mut self, simd: SimdLanes) -> Self {
        self.simd = simd;
        self
    }
    /// Check the options.
    pub fn validate(&self) -> Result<()> {
        if !(self.tolerance.is_finite() && self.tolerance > 0.0) {
            return Err(Error::InvalidArgument {
                name: "tolerance",
                reason: format!("need a finite tolerance > 0, got {}", Num(self.tolerance)),
            });
        }
        if self.cap < 2 {
            return Err(Error::InvalidArgument {
                name: "cap",
                reason: format!("need a cap of at least 2 vertices, got {}", self.cap),
            });
        }
        Ok(())
    }
}

/// An adaptive tessellation, with the input segments the vertex cap clipped.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Flattening {
    /// The vertices of every input segment.
    pub tessellation: Tessellation,
    /// Input segments whose pieces hit the vertex cap (only with [`CapPolicy::Warn`]; their
    /// deviation may exceed the tolerance).
    pub capped: Vec<usize>,
}

/// Adaptive tessellation with the f64 reference (the `--backend cpu` path): the same pieces,
/// walks and fallback as the GPU kernels, in f64.
pub fn flatten_cpu(segments: &[Segment], options: &FlattenOptions) -> Result<Flattening> {
    lanes::flatten_f64(segments, options)
}

/// [`flatten_cpu`] into the shared buffers of `out` (cleared first, its capacity kept): the same
/// vertices and attributes, segment `i`'s at `out.ranges[i]`, with no allocation per segment
/// (once `out` is large enough, a call allocates only its drivers' few lists of segment indices).
/// On an error (the first failing segment's, as [`flatten_cpu`]'s) `out` is left empty.
pub fn flatten_cpu_into(
    segments: &[Segment],
    options: &FlattenOptions,
    out: &mut Polylines,
) -> Result<()> {
    out.fill(segments, options)
}

/// [`flatten_cpu_into`] on up to `threads` threads (scoped, started per call; one where there
/// are fewer than 8192 segments per thread): the same vertices of every segment, the same capped
/// segments and the same error (the first failing segment's). Each thread takes runs of 2048
/// consecutive segments in turn; the calling thread writes its runs straight into `out`, the
/// others each run into a buffer of their own, handed back to the calling thread, which appends
/// it between its own runs (no lock on the output; the buffers are kept in `out` for the next
/// call). Attributes, when asked for, are added on the calling thread.
pub fn flatten_cpu_into_parallel(
    segments: &[Segment],
    options: &FlattenOptions,
    threads: usize,
    out: &mut Polylines,
) -> Result<()> {
    out.fill_parallel(segments, options, threads)
}

/// The threads the host offers (asked once: on Linux the answer reads the cgroup's quota from
/// files).
pub fn host_threads() -> usize {
    static HOST_THREADS: std::sync::OnceLock<usize> = std::sync::OnceLock::new();
    *HOST_THREADS.get_or_init(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
}

/// `e` of a run of segments starting at `offset`, renumbered to the whole input.
pub(crate) fn renumber(e: Error, offset: usize) -> Error {
    match e {
        Error::Segment { index, source } => Error::Segment {
            index: index + offset,
            source,
        },
        other => other,
    }
}

/// The segment an error names, if any.
pub(crate) fn segment_of(e: &Error) -> Option<usize> {
    match e {
        Error::Segment { index, .. } => Some(*index),
        _ => None,
    }
}

/// The error for a segment over the vertex cap.
pub(crate) fn over_cap_error(index: usize, cap: u32) -> Error {
    Error::InvalidArgument {
        name: "cap",
        reason: format!("needs more than {cap} vertices for the tolerance (raise the cap, or allow capped output)"),
    }
    .in_segment(index)
}

/// Fill tangents, normals and curvatures at the samples' parameters from the f64 reference.
pub(crate) fn add_attributes(seg: &Segment, s: &mut SegmentSamples, attrs: AttributeSet) {
    if !attrs.needs_derivatives() {
        return;
    }
    let a: Vec<(DVec3, DVec3, f64)> = s.t.iter().map(|&t| attributes_at(seg, t)).collect();
    s.tangent = attrs.tangent.then(|| a.iter().map(|x| x.0).collect());
    s.normal = attrs.normal.then(|| a.iter().map(|x| x.1).collect());
    s.curvature = attrs.curvature.then(|| a.iter().map(|x| x.2).collect());
}

/// The tangent dP/dt, unit normal and curvature of `seg` at `t` (the f64 reference).
pub(crate) fn attributes_at(seg: &Segment, t: f64) -> (DVec3, DVec3, f64) {
    let d1 = seg.deriv_at(t, 1);
    let (normal, curvature) = frame(d1, seg.deriv_at(t, 2), seg.dim());
    (d1, normal, curvature)
}

/// Largest distance from the f64 curve to a polyline, measured on `per_chord` samples between the
/// parameters of consecutive vertices (an upper bound on the distance to the whole polyline).
pub fn measured_deviation(seg: &Segment, s: &SegmentSamples, per_chord: usize) -> f64 {
    let mut worst = 0.0f64;
    for k in 0..s.points.len().saturating_sub(1) {
        let (a, b) = (s.points[k], s.points[k + 1]);
        let (ta, tb) = (s.t[k], s.t[k + 1]);
        for j in 0..=per_chord {
            let t = ta + (tb - ta) * j as f64 / per_chord as f64;
            worst = worst.max(crate::hull::segment_distance_3d(a, b, seg.eval(t)));
        }
    }
    worst
}

/// F32 unit roundoff, re-exported for the GPU planner.
#[cfg_attr(not(feature = "gpu"), allow(dead_code))]
pub(crate) const GPU_EPS: f64 = F32_EPS;

/// Chords of the greedy "farthest chord within tolerance" flattening: from each vertex, the
/// farthest parameter whose chord keeps the curve (sampled at 64 points) within `tolerance`,
/// found by bisection to 1e-7 in u. The near-optimal count adaptive results are compared with.
pub fn greedy_chords(seg: &Segment, tolerance: f64) -> usize {
    let (t0, t1) = seg.interval();
    let dev = |a: f64, b: f64| {
        let (pa, pb) = (seg.eval(a), seg.eval(b));
        (1..64)
            .map(|j| {
                crate::hull::segment_distance_3d(pa, pb, seg.eval(a + (b - a) * j as f64 / 64.0))
            })
            .fold(0.0, f64::max)
    };
    let mut a = t0;
    let mut chords = 0;
    while a < t1 {
        chords += 1;
        if dev(a, t1) <= tolerance {
            break;
        }
        let (mut lo, mut hi) = (a, t1);
        while hi - lo > 1e-7 * (t1 - t0) {
            let m = 0.5 * (lo + hi);
            if dev(a, m) <= tolerance {
                lo = m;
            } else {
                hi = m;
            }
        }
        a = lo.max(a + 1e-7 * (t1 - t0));
    }
    chords
}

/// How to place the vertices of a tessellation: `Samples(n)` uniform parameters per segment, or
/// adaptively so that no point of a curve is farther than `Tolerance(tol)` from its polyline.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Spacing {
    /// n parameters evenly spaced over each segment's interval, both ends included (n ≥ 2).
    Samples(u32),
    /// Adaptive, with a guaranteed largest deviation (default cap, errors over it).
    Tolerance(f64),
}

/// Tessellate with the f64 reference, uniformly or to a tolerance (de Casteljau).
pub fn tessellate_cpu(
    segments: &[Segment],
    spacing: Spacing,
    attributes: AttributeSet,
) -> Result<Tessellation> {
    match spacing {
        Spacing::Samples(n) => crate::eval::evaluate_cpu(
            segments,
            &crate::eval::Request::uniform(n).attributes(attributes),
        ),
        Spacing::Tolerance(tol) => Ok(flatten_cpu(
            segments,
            &FlattenOptions::tolerance(tol).attributes(attributes),
        )?
        .tessellation),
    }
}
