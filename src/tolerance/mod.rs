//! Adaptive tessellation to a tolerance: the policy shared by the GPU kernels
//! (`shaders/adaptive_*.wgsl`) and its f64 CPU reference [`flatten_cpu`].
//!
//! # The guarantee
//! Deviation is the largest distance from any point of the curve to the output polyline.
//! Every segment is cut into *pieces* whose weights all have one sign (mixed-sign rational
//! segments are subdivided until they do; all-negative weights are negated, the same curve), each
//! translated so that its start is the origin and divided by the power of two nearest its extent
//! (exact; the tolerance is divided alike, so every test below is scale-free and the f32 kernels
//! neither underflow nor overflow on curves of size 1e-30 or 1e30). Every piece's chords are
//! placed by **the walk** (the private module `walk`, proofs in its docs): from u = 0, each chord
//! is certified by a bound on its own deviation as it is placed, in one pass, with no
//! verification rounds. Lines, quadratics, cubics and conics take closed-form bounds (exact
//! parabola and cubic chord deviations, the conic's shoulder point); every other piece — degree
//! ≥ 4, rational of degree ≥ 3, in the plane or in space — the largest distance from the control
//! points of its part over the chord's range (de Casteljau, textbook §2.3) to the chord: those
//! points span a convex hull that contains the part (§2.5; positive weights for rational parts,
//! §2.9), and the distance to a segment is a convex function.
//!
//! **Uniform fallback (Wang-type bound).** A walk that needs more than `uniform_chords` chords,
//! or whose chords shrink below the walk's smallest step, gives way to that many uniform steps
//! h = 1/N. For the homogeneous polynomial H = (X, W) of degree n, linear interpolation between
//! step ends errs by E with |E| ≤ h²/8·max|H″| ≤ h²/8·n(n − 1)·max|Δ²Hᵢ| per component. The
//! interpolated homogeneous point projects onto the chord, and x − proj(Hₗ) = (Eₓ − xₗ·Eᵥ)/W
//! with xₗ on the chord, so the deviation is at most h²/8·n(n − 1)·(A + R·B)/wₘᵢₙ with
//! A = maxᵢ|Δ²(wᵢPᵢ)|, B = maxᵢ|Δ²wᵢ|, R = maxᵢ|Pᵢ| (points relative to the origin; xₗ lies in
//! their hull) and wₘᵢₙ = minᵢ wᵢ ≤ W. For a polynomial (w ≡ 1) this is Wang's formula.
//! N = ⌈√(n(n − 1)(A + R·B)/(8·wₘᵢₙ·tol′))⌉.
//!
//! **Rounding.** On the GPU every evaluation is f32. With positive weights each de Casteljau level
//! is a convex combination, so a computed point (or control point) is within 2n·ε·R of the exact
//! one, ε = 2⁻²⁴; the final f32 position adds ε·|x|. Every bound uses tol′ = tol − margin with
//! margin = ε·(V·R + 2(R + |origin|)) + 64·2⁻¹⁴⁹ (R in the segment's units; the last term
//! covers results in f32's subnormal range), and a segment whose margin reaches the tolerance is
//! rejected by index (its coordinates are too large for f32 at that tolerance). Translating each
//! piece to its start keeps R at the piece's size rather than its position.
//!
//! V = 8(n + 2) covers vertices by de Casteljau (both passes of a hull walk's triangles
//! included). The walk of a polynomial piece of degree n ≤ 3 (lines, quadratics, cubics; its
//! weights all equal, in f32 for the GPU, and made 1 by the planner) writes its own power-form
//! point x(u) = a₀ + a₁u + a₂u² + a₃u³ as the vertex, on both backends (`vertex_factor`). Its
//! coefficients are computed from the points xᵢ (|xᵢ| ≤ R) as a₁ = 3(x₁ − x₀),
//! a₂ = 3((x₀ − 2x₁) + x₂), a₃ = ((x₃ − 3x₂) + 3x₁) − x₀ (for n = 3), each term through at most
//! 2, 3 and 4 roundings: errors within γ₂·6R + γ₃·12R + γ₄·8R = 80·ε·R (γₖ = kε/(1 − kε)).
//! Horner's rule at |u| ≤ 1 adds γ₂ₙ·Σ|aᵢ| (Higham, *Accuracy and Stability of Numerical
//! Algorithms*, §5.1), with Σ|aᵢ| ≤ (1 + 6 + 12 + 8)·R: 162·ε·R. So
//! V = 256 for cubics; for quadratics (a₁ = 2(x₁ − x₀), a₂ = (x₀ − 2x₁) + x₂: 12·ε·R, and
//! γ₄·9R) V = 64; lines need less than the de Casteljau term (2ε·R and γ₂·3R), which stays. At
//! the bench's scale (extents of a few hundred pixels, tolerance 0.25) the cubic margin is
//! under 1 % of the tolerance. The f64 reference takes the same V with ε = 2⁻⁵². A polynomial
//! of degree ≤ 3 whose vertices' rounding would take more than a quarter of the tolerance is
//! planned for the GPU in equal parts of its parameter range (`margin_parts`), each with its own
//! smaller R.

use crate::cpu::bernstein as bz;
use crate::cpu::curve::{project, Curve, Dim};
use crate::cpu::segment::Segment;
use crate::error::Num;
use crate::error::{Error, Result};
use crate::eval::{frame, AttributeSet, SegmentSamples, Tessellation, F32_EPS};
use glam::{DVec3, DVec4};

pub(crate) mod lanes;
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
}

impl Default for FlattenOptions {
    fn default() -> Self {
        FlattenOptions {
            tolerance: DEFAULT_TOLERANCE,
            cap: DEFAULT_CAP,
            on_cap: CapPolicy::Error,
            attributes: AttributeSet::NONE,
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

/// A piece ready for tessellation: positive weights, translated to its start.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct PieceSpec {
    /// Index of the input segment.
    pub(crate) input: usize,
    /// Homogeneous control points relative to `origin`, divided by `scale` (w > 0).
    pub(crate) hom: PiecePoints,
    /// Translation back to the segment's coordinates.
    pub(crate) origin: DVec3,
    /// The power of two that brings the piece's extent to about 1: a point x of `hom` is
    /// `origin + scale·x` in the segment's coordinates.
    pub(crate) scale: f64,
    /// The tolerance left after the rounding margin, in the units of `hom` ((tol − margin)/scale).
    pub(crate) limit: f64,
    /// Dimension.
    pub(crate) dim: Dim,
    /// The piece's parameter interval.
    pub(crate) t0: f64,
    /// See `t0`.
    pub(crate) t1: f64,
    /// Chords of the guaranteed uniform fallback.
    pub(crate) uniform_chords: u32,
    /// Tolerance reserved for rounding.
    pub(crate) margin: f64,
    /// The walk it takes: a closed form (degree ≤ 3 polynomial or rational degree ≤ 2), made
    /// from `hom` when the walk starts ([`walk::WalkCurve::of_piece`]), or its control points'
    /// hull ([`walk::Hull`]).
    pub(crate) form: walk::WalkForm,
}

/// The control points of a piece: inline up to four (degree ≤ 3, what fonts and SVG send), so
/// that planning allocates nothing per piece; on the heap above.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum PiecePoints {
    /// The first `.0` points of `.1`.
    Inline(usize, [DVec4; 4]),
    /// Five or more points.
    Heap(Vec<DVec4>),
}

impl PiecePoints {
    /// The homogeneous control points of a segment.
    fn of_segment(seg: &Segment) -> PiecePoints {
        if seg.degree() < 4 {
            let mut points = [DVec4::ZERO; 4];
            let mut len = 0;
            seg.for_each_homogeneous(|h| {
                points[len] = h;
                len += 1;
            });
            PiecePoints::Inline(len, points)
        } else {
            PiecePoints::Heap(seg.homogeneous())
        }
    }
}

impl From<Vec<DVec4>> for PiecePoints {
    fn from(v: Vec<DVec4>) -> PiecePoints {
        match v.len() {
            len @ 0..=4 => {
                let mut points = [DVec4::ZERO; 4];
                points[..len].copy_from_slice(&v);
                PiecePoints::Inline(len, points)
            }
            _ => PiecePoints::Heap(v),
        }
    }
}

impl std::ops::Deref for PiecePoints {
    type Target = [DVec4];
    fn deref(&self) -> &[DVec4] {
        match self {
            PiecePoints::Inline(len, points) => &points[..*len],
            PiecePoints::Heap(v) => v,
        }
    }
}

impl std::ops::DerefMut for PiecePoints {
    fn deref_mut(&mut self) -> &mut [DVec4] {
        match self {
            PiecePoints::Inline(len, points) => &mut points[..*len],
            PiecePoints::Heap(v) => v,
        }
    }
}

/// Pieces of all segments, and which pieces belong to each segment.
#[cfg(any(test, feature = "gpu"))]
#[derive(Clone, Debug, Default, PartialEq)]
pub(crate) struct PiecePlan {
    /// The pieces, segment by segment.
    pub(crate) pieces: Vec<PieceSpec>,
    /// For each input segment, its pieces.
    pub(crate) of_segment: Vec<std::ops::Range<usize>>,
}

#[cfg(test)]
impl PiecePlan {
    /// An empty plan with room for `n` segments of one piece each.
    fn with_capacity(n: usize) -> PiecePlan {
        PiecePlan {
            pieces: Vec::with_capacity(n),
            of_segment: Vec::with_capacity(n),
        }
    }
}

/// Split a homogeneous polygon over [t0, t1] into pieces whose weights share one sign.
fn same_sign_pieces(
    hom: &[DVec4],
    t0: f64,
    t1: f64,
    depth: usize,
    out: &mut Vec<(Vec<DVec4>, f64, f64)>,
) -> bool {
    if hom.iter().all(|h| h.w > 0.0) {
        out.push((hom.to_vec(), t0, t1));
        return true;
    }
    if hom.iter().all(|h| h.w < 0.0) {
        out.push((hom.iter().map(|h| -*h).collect(), t0, t1));
        return true;
    }
    if depth == 0 {
        return false;
    }
    let (l, r) = bz::split(hom, 0.5);
    let tm = 0.5 * (t0 + t1);
    same_sign_pieces(&l, t0, tm, depth - 1, out) && same_sign_pieces(&r, tm, t1, depth - 1, out)
}

/// Scale homogeneous control points by the power of two that brings the largest |wᵢ| to [0.5, 2):
/// the same curve (a rational curve is unchanged when every weight is scaled alike), exact in
/// binary floating point, and it keeps tiny or huge weights inside f32's range.
pub(crate) fn normalize_weights(hom: &mut [DVec4]) {
    let max = hom.iter().fold(0.0f64, |m, h| m.max(h.w.abs()));
    let s = weight_scale(max);
    if s != 1.0 {
        hom.iter_mut().for_each(|h| *h *= s);
    }
}

/// The power of two that [`normalize_weights`] multiplies by, for a largest |wᵢ| of `max`.
pub(crate) fn weight_scale(max: f64) -> f64 {
    if max > 0.0 && max.is_finite() {
        pow2(-nearest_exponent(max).clamp(-1000, 1000))
    } else {
        1.0
    }
}

/// The integer nearest to log₂ x for a positive finite x: the binary exponent, plus one where
/// the significand is at least √2. From the bits for normal x, with no logarithm.
pub(crate) fn nearest_exponent(x: f64) -> i32 {
    if x < f64::MIN_POSITIVE {
        return x.log2().round() as i32;
    }
    let bits = x.to_bits();
    let exponent = ((bits >> 52) & 0x7ff) as i32 - 1023;
    let significand = f64::from_bits((bits & ((1 << 52) - 1)) | (1023 << 52));
    exponent + i32::from(significand >= std::f64::consts::SQRT_2)
}

/// Whether homogeneous control points survive the conversion to the GPU's f32: finite, and
/// weights that are non-zero in f64 stay normal (non-zero) in f32. Errors name the value.
pub(crate) fn check_f32(hom: &[DVec4]) -> Result<()> {
    // One comparison per coordinate on the common path: every magnitude below f32::MAX (so
    // finite in f32; NaN fails the comparison) and every weight 1 or normal in f32. The loop
    // below finds the offending value otherwise.
    let fits = hom.iter().all(|h| {
        let w = h.w.abs();
        h.to_array().iter().all(|v| v.abs() < F32_MAX)
            && (w == 1.0 || w == 0.0 || (F32_MIN_NORMAL..F32_MAX).contains(&w))
    });
    if fits {
        return Ok(());
    }
    for (index, h) in hom.iter().enumerate() {
        if let Some(v) = h.to_array().into_iter().find(|v| !(*v as f32).is_finite()) {
            return Err(Error::OutsideF32 {
                what: format!("homogeneous coordinate of control point {index}"),
                value: v,
            });
        }
        if h.w != 0.0 && !(h.w as f32).is_normal() {
            return Err(Error::OutsideF32 {
                what: format!("weight {index}"),
                value: h.w,
            });
        }
    }
    Ok(())
}

/// [`check_f32`] for the points of a polynomial (weights 1).
fn check_points_f32(points: &[DVec3]) -> Result<()> {
    if points
        .iter()
        .all(|p| p.to_array().iter().all(|v| v.abs() < F32_MAX))
    {
        return Ok(());
    }
    let mut hom = [DVec4::ZERO; 4];
    for (h, p) in hom.iter_mut().zip(points) {
        *h = p.extend(1.0);
    }
    check_f32(&hom[..points.len().min(4)])
}

/// `f32::MAX` and the least normal f32, in f64 (exact).
const F32_MAX: f64 = f32::MAX as f64;
const F32_MIN_NORMAL: f64 = f32::MIN_POSITIVE as f64;

/// Cut segments into pieces and compute their guaranteed uniform counts and rounding margins for
/// arithmetic with unit roundoff `eps` (f32 for the GPU, f64 for the CPU reference). When
/// `round_f32` is set, the control points are rounded to f32 first, as the GPU will see them.
/// (The engines plan with [`plan_pieces_parallel`] and the f64 reference one segment at a time;
/// the tests compare both with this serial plan.)
#[cfg(test)]
pub(crate) fn plan_pieces(
    segments: &[Segment],
    options: &FlattenOptions,
    eps: f64,
    round_f32: bool,
) -> Result<PiecePlan> {
    options.validate()?;
    let plan = PiecePlan::with_capacity(segments.len());
    plan_range(segments, 0, options, eps, round_f32, plan)
}

/// Least segments per thread of [`plan_pieces_parallel`]: below it a thread costs more than it
/// saves.
#[cfg(feature = "gpu")]
const PLAN_PER_THREAD: usize = 8192;

/// `f` over consecutive runs of `items` on the host's threads (scoped, at most 8, each run at
/// least `per_thread` items; one run on the calling thread when there are fewer), in order. `f`
/// gets the index of its run's first item.
#[cfg(feature = "gpu")]
pub(crate) fn par_runs<T: Sync, U: Send>(
    items: &[T],
    per_thread: usize,
    f: impl Fn(usize, &[T]) -> U + Sync,
) -> Vec<U> {
    // Asked once: on Linux the answer reads the cgroup's quota from files.
    static HOST_THREADS: std::sync::OnceLock<usize> = std::sync::OnceLock::new();
    let host =
        *HOST_THREADS.get_or_init(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let threads = host.min(8).min(items.len() / per_thread.max(1));
    if threads <= 1 {
        return vec![f(0, items)];
    }
    let per = items.len().div_ceil(threads);
    let f = &f;
    std::thread::scope(|scope| {
        // The first run on the calling thread, which would otherwise only wait: one thread
        // fewer to start (starting one took 0.3–3 ms on the 2-core development VM).
        let mut runs = items.chunks(per).enumerate();
        let first = runs.next().map(|(_, run)| run);
        let handles: Vec<_> = runs
            .map(|(k, run)| scope.spawn(move || f(k * per, run)))
            .collect();
        let mut out = Vec::with_capacity(threads);
        out.extend(first.map(|run| f(0, run)));
        out.extend(
            handles
                .into_iter()
                .map(|h| h.join().unwrap_or_else(|p| std::panic::resume_unwind(p))),
        );
        out
    })
}

/// [`plan_pieces`] on the host's threads (scoped, at most 8, each over a consecutive run of at
/// least 8192 segments), for the GPU engines, whose planning is the host's share of a frame. The
/// plan and the first error are the same as [`plan_pieces`]'s. `reuse` is the last plan and
/// `runs` the storage of the other runs' plans, kept by the caller from frame to frame: a warm
/// frame neither allocates nor faults in its plan (some 20 MB for 100 000 pieces) again. (The
/// f64 reference keeps to one thread: its benchmark row is a one-thread row.)
#[cfg(feature = "gpu")]
pub(crate) fn plan_pieces_parallel<T: PlanInput>(
    segments: &[T],
    options: &FlattenOptions,
    eps: f64,
    round_f32: bool,
    reuse: PiecePlan,
    runs: &mut Vec<PiecePlan>,
) -> Result<PiecePlan> {
    options.validate()?;
    // The first run's plan takes the others' pieces after it, in the storage of `reuse`.
    let reuse = std::sync::Mutex::new(Some(reuse));
    let spare = std::sync::Mutex::new(std::mem::take(runs));
    let parts = par_runs(segments, PLAN_PER_THREAD, |first, run| {
        let storage = if first == 0 {
            reuse.lock().ok().and_then(|mut r| r.take())
        } else {
            spare.lock().ok().and_then(|mut s| s.pop())
        };
        let mut plan = storage.unwrap_or_default();
        plan.pieces.clear();
        plan.of_segment.clear();
        // Room for all the segments' pieces in the first run's plan, for its own in the others.
        let room = if first == 0 {
            segments.len()
        } else {
            run.len()
        };
        plan.pieces.reserve(room);
        plan.of_segment.reserve(room);
        plan_range(run, first, options, eps, round_f32, plan)
    });
    *runs = spare.into_inner().unwrap_or_default();
    // The first run's plan is kept, not copied (a piece is some 200 bytes); the others' pieces
    // are moved after its own, and their storage goes back to `runs`.
    let mut parts = parts.into_iter();
    let mut plan = match parts.next() {
        Some(first) => first?,
        None => PiecePlan::default(),
    };
    for part in parts {
        let mut part = part?;
        let offset = plan.pieces.len();
        plan.pieces.append(&mut part.pieces);
        plan.of_segment.extend(
            part.of_segment
                .drain(..)
                .map(|r| r.start + offset..r.end + offset),
        );
        runs.push(part);
    }
    Ok(plan)
}

/// How the planner plans: the options and the arithmetic (unit roundoff `eps`; `round_f32`
/// for the GPU).
#[cfg(any(test, feature = "gpu"))]
#[derive(Clone, Copy)]
pub(crate) struct Planning<'a> {
    pub(crate) options: &'a FlattenOptions,
    pub(crate) eps: f64,
    pub(crate) round_f32: bool,
}

/// What the planner takes: a [`Segment`] (owned, borrowed or in a `Cow`: the GPU stroker's
/// centrelines), or (for the GPU engines) a packed curve, planned without making a segment of
/// it.
#[cfg(any(test, feature = "gpu"))]
pub(crate) trait PlanInput: Sync {
    /// Append the pieces of this input, input item `i`, to `pieces` ([`plan_segment`]).
    fn plan(&self, i: usize, how: Planning, pieces: &mut Vec<PieceSpec>) -> Result<()>;
}

#[cfg(any(test, feature = "gpu"))]
impl<S: std::borrow::Borrow<Segment> + Sync> PlanInput for S {
    fn plan(&self, i: usize, how: Planning, pieces: &mut Vec<PieceSpec>) -> Result<()> {
        plan_segment(
            self.borrow(),
            i,
            how.options,
            how.eps,
            how.round_f32,
            pieces,
        )
    }
}

/// The plan of `items`, the first of which is input item `base`, appended to `plan`.
#[cfg(any(test, feature = "gpu"))]
fn plan_range<T: PlanInput>(
    items: &[T],
    base: usize,
    options: &FlattenOptions,
    eps: f64,
    round_f32: bool,
    mut plan: PiecePlan,
) -> Result<PiecePlan> {
    let how = Planning {
        options,
        eps,
        round_f32,
    };
    for (local, item) in items.iter().enumerate() {
        let start = plan.pieces.len();
        item.plan(base + local, how, &mut plan.pieces)?;
        plan.of_segment.push(start..plan.pieces.len());
    }
    Ok(plan)
}

/// Append the pieces of `seg`, input segment `i`, to `pieces`.
pub(crate) fn plan_segment(
    seg: &Segment,
    i: usize,
    options: &FlattenOptions,
    eps: f64,
    round_f32: bool,
    pieces: &mut Vec<PieceSpec>,
) -> Result<()> {
    let n = seg.degree();
    if n > crate::MAX_DEGREE {
        return Err(Error::DegreeTooHigh {
            degree: n,
            max: crate::MAX_DEGREE,
        }
        .in_segment(i));
    }
    let (t0, t1) = seg.interval();
    let c = PieceContext::new(i, seg.dim(), options, eps, round_f32);
    if let Segment::Polynomial(curve) = seg {
        let points = curve.points();
        if (2..=4).contains(&points.len()) {
            return plan_polynomial(&c, points, (t0, t1), options.cap, pieces);
        }
    }
    let mut piece = |mut hom: PiecePoints, pa: f64, pb: f64| -> Result<()> {
        normalize_weights(&mut hom);
        if round_f32 {
            check_f32(&hom).map_err(|e| e.in_segment(i))?;
        }
        pieces.push(make_piece(&c, hom, pa, pb)?);
        Ok(())
    };
    let hom = PiecePoints::of_segment(seg);
    if hom.iter().all(|h| h.w > 0.0) {
        // The common case, with no copy: one piece, the segment itself.
        return piece(hom, t0, t1);
    }
    let mut parts = Vec::new();
    if !same_sign_pieces(&hom, t0, t1, 24, &mut parts) {
        return Err(Error::InvalidArgument {
            name: "weights",
            reason: "the denominator comes too close to zero to split into pieces of one sign"
                .into(),
        }
        .in_segment(i));
    }
    for (hom, pa, pb) in parts {
        piece(hom.into(), pa, pb)?;
    }
    Ok(())
}

/// [`plan_segment`] for a polynomial of degree 1 ..= 3 with control points `points` (finite,
/// z = 0 in the plane) over [t0, t1], `cap` the vertex cap: one piece, or equal parts where one
/// piece's vertex rounding would take over a quarter of the tolerance (f32 only).
pub(crate) fn plan_polynomial(
    c: &PieceContext,
    points: &[DVec3],
    (t0, t1): (f64, f64),
    cap: u32,
    pieces: &mut Vec<PieceSpec>,
) -> Result<()> {
    if c.round_f32 {
        check_points_f32(points).map_err(|e| e.in_segment(c.input))?;
    }
    let whole = small_polynomial_piece(c, points, t0, t1);
    // Parts only where one piece's margin takes over a quarter of the tolerance (one
    // comparison on the common path).
    let large = whole
        .as_ref()
        .map_or(true, |p| p.margin > 0.25 * c.tolerance);
    let parts = if c.round_f32 && large {
        margin_parts(c, points, cap)
    } else {
        1
    };
    if parts == 1 {
        pieces.push(whole?);
        return Ok(());
    }
    for j in 0..parts {
        let (a, b) = (j as f64 / parts as f64, (j + 1) as f64 / parts as f64);
        let sub = bz::subsegment(points, a, b);
        let pb = if j + 1 == parts {
            t1
        } else {
            t0 + (t1 - t0) * b
        };
        pieces.push(small_polynomial_piece(c, &sub, t0 + (t1 - t0) * a, pb)?);
    }
    Ok(())
}

/// Most equal parts [`margin_parts`] cuts a polynomial into.
const MOST_MARGIN_PARTS: f64 = 4096.0;

/// The equal parts of its parameter range a polynomial of degree ≤ 3 with control points
/// `points` is planned in, so that its power-form vertices' rounding (ε·V·R, module docs) takes
/// at most a quarter of the tolerance: ⌈V·ε·D ÷ (tol/4)⌉ parts with D = n·maxᵢ|Pᵢ₊₁ − Pᵢ|, as
/// the control points of the part over an interval of length h lie within h·D of its start
/// (the hodograph's control points bound x′). 1 where one piece keeps to it, and where more than
/// [`MOST_MARGIN_PARTS`] would be needed or where the whole needs more than `cap` vertices at
/// the tolerance by Wang's formula (the piece's own margin and count then decide, as for any
/// piece): the parts' vertices together are about the whole's, so parts never take a segment
/// past the cap it would not reach whole.
/// Only curves far larger than their tolerance are cut: in f32 (V = 256 for cubics), extents
/// over about 16 000 times the tolerance (4 000 units at 0.25), which a single piece could not
/// take at all beyond 65 000 times. For f32 only: the f64 reference would need tolerances
/// below 10⁻¹² of the extent, and keeps one piece per polynomial.
fn margin_parts(c: &PieceContext, points: &[DVec3], cap: u32) -> usize {
    let n = points.len() - 1;
    // Squared, with no square root on the common path (no parts).
    let r2 = points
        .iter()
        .map(|p| (*p - points[0]).length_squared())
        .fold(0.0, f64::max);
    let per_unit = vertex_factor(n, true) * c.eps;
    let budget = 0.25 * c.tolerance;
    // The points are finite: an extent that overflows is infinite, and takes the count's cap.
    if per_unit * per_unit * r2 <= budget * budget {
        return 1;
    }
    let second = points
        .windows(3)
        .map(|w| (w[2] - w[1] * 2.0 + w[0]).length())
        .fold(0.0, f64::max);
    if uniform_chords(n, second, 0.0, 1.0, c.tolerance) >= cap {
        return 1;
    }
    let d = n as f64
        * points
            .windows(2)
            .map(|w| (w[1] - w[0]).length())
            .fold(0.0, f64::max);
    let parts = (per_unit * d / budget).ceil().max(2.0);
    if parts <= MOST_MARGIN_PARTS {
        parts as usize
    } else {
        1
    }
}

/// What the pieces of one segment share: its index, dimension and tolerance, and the arithmetic
/// (unit roundoff `eps`; `round_f32` for the GPU).
pub(crate) struct PieceContext {
    input: usize,
    dim: Dim,
    tolerance: f64,
    eps: f64,
    round_f32: bool,
}

impl PieceContext {
    /// The context of input item `input`.
    pub(crate) fn new(
        input: usize,
        dim: Dim,
        options: &FlattenOptions,
        eps: f64,
        round_f32: bool,
    ) -> PieceContext {
        PieceContext {
            input,
            dim,
            tolerance: options.tolerance,
            eps,
            round_f32,
        }
    }

    /// A piece's origin: its first point, rounded to f32 for the GPU.
    fn origin(&self, first: DVec3) -> DVec3 {
        if self.round_f32 {
            first.as_vec3().as_dvec3()
        } else {
            first
        }
    }
}

/// One piece over [t0, t1]: translate to its start, round if asked, and compute its margin and
/// uniform count (see the module docs for the bound).
fn make_piece(c: &PieceContext, hom: PiecePoints, t0: f64, t1: f64) -> Result<PieceSpec> {
    let n = hom.len() - 1;
    let mut hom = hom;
    // Weights equal as the evaluator sees them (rounded to f32 for the GPU, whose walk takes a
    // piece with equal f32 weights as a polynomial): the polynomial with weights 1, so that the
    // walk's power form (and the margin's V for it) starts from the points themselves, not from
    // quotients, on both backends.
    let same = |a: f64, b: f64| {
        if c.round_f32 {
            a as f32 == b as f32
        } else {
            a == b
        }
    };
    let power_form = n <= 3 && hom.iter().all(|h| same(h.w, hom[0].w));
    if power_form && hom.iter().any(|h| h.w != 1.0) {
        hom.iter_mut().for_each(|h| *h = project(*h).extend(1.0));
    }
    let origin = c.origin(project(hom[0]));
    let mut local = hom;
    local
        .iter_mut()
        .for_each(|h| *h = (h.truncate() - origin * h.w).extend(h.w));
    // The largest |xᵢ| (one square root: it is monotone and correctly rounded, so the same).
    let r = local
        .iter()
        .map(|h| project(*h).length_squared())
        .fold(0.0, f64::max)
        .sqrt();
    let scale = piece_scale(r);
    // Multiplying by 2⁻ᵏ rounds the same real number as dividing by 2ᵏ: the same result.
    let inv_scale = 1.0 / scale;
    local
        .iter_mut()
        .for_each(|h| *h = (h.truncate() * inv_scale).extend(h.w));
    if c.round_f32 {
        local.iter_mut().for_each(|h| *h = h.as_vec4().as_dvec4());
    }
    let (margin, tol) = piece_margin(c, vertex_factor(n, power_form), r, origin)?;
    let (mut a_bound, mut b_bound) = (0.0f64, 0.0f64);
    for w in local.windows(3) {
        let d = w[2] - w[1] * 2.0 + w[0];
        a_bound = a_bound.max(d.truncate().length_squared());
        b_bound = b_bound.max(d.w.abs());
    }
    let w_min = local.iter().map(|h| h.w).fold(f64::INFINITY, f64::min);
    let limit = tol / scale;
    let form = walk::WalkForm::of_points(&local, c.dim);
    Ok(PieceSpec {
        input: c.input,
        hom: local,
        origin,
        scale,
        limit,
        dim: c.dim,
        t0,
        t1,
        uniform_chords: uniform_chords(n, a_bound.sqrt(), r / scale * b_bound, w_min, limit),
        margin,
        form,
    })
}

/// [`make_piece`] for a polynomial of degree 1 ..= 3 (weights 1) from its control points: the
/// same piece (`small_polynomials_are_planned_as_any_piece` checks it, bit for bit), without
/// the passes over weights that are all 1. Lines, quadratics and cubics are what fonts and SVG
/// send, and planning was a fifth of the f64 walk's instructions.
fn small_polynomial_piece(
    c: &PieceContext,
    points: &[DVec3],
    t0: f64,
    t1: f64,
) -> Result<PieceSpec> {
    let n = points.len() - 1;
    let origin = c.origin(points[0]);
    let mut x = [DVec3::ZERO; 4];
    let mut r2 = 0.0f64;
    for (xi, p) in x.iter_mut().zip(points) {
        *xi = *p - origin;
        r2 = r2.max(xi.length_squared());
    }
    let r = r2.sqrt();
    let scale = piece_scale(r);
    let inv_scale = 1.0 / scale;
    for xi in &mut x[..=n] {
        *xi *= inv_scale;
        if c.round_f32 {
            *xi = xi.as_vec3().as_dvec3();
        }
    }
    let (margin, tol) = piece_margin(c, vertex_factor(n, true), r, origin)?;
    let mut a_bound = 0.0f64;
    for j in 0..n.saturating_sub(1) {
        a_bound = a_bound.max((x[j + 2] - x[j + 1] * 2.0 + x[j]).length_squared());
    }
    let limit = tol / scale;
    let mut hom = [DVec4::ZERO; 4];
    for (h, xi) in hom.iter_mut().zip(&x[..=n]) {
        *h = xi.extend(1.0);
    }
    let dim = c.dim;
    Ok(PieceSpec {
        input: c.input,
        hom: PiecePoints::Inline(n + 1, hom),
        origin,
        scale,
        limit,
        dim,
        t0,
        t1,
        // The weights' second differences vanish: b_bound = 0, w_min = 1.
        uniform_chords: uniform_chords(n, a_bound.sqrt(), r / scale * 0.0, 1.0, limit),
        margin,
        form: if dim == Dim::Two {
            walk::WalkForm::Plane
        } else {
            walk::WalkForm::Space
        },
    })
}

/// The power of two that brings a piece of extent `r` to an extent of about 1 (exact, the same
/// curve): squares and products in the density and hull tests neither underflow nor overflow
/// f32, and every bound is in those units with the tolerance scaled alike — the guarantee holds
/// at any scale f32 can hold. The exponent stays where f32 scales are normal.
fn piece_scale(r: f64) -> f64 {
    if r > 0.0 && r.is_finite() {
        pow2(nearest_exponent(r).clamp(-126, 126))
    } else {
        1.0
    }
}

/// V of the rounding margin (module docs, "Rounding") for a piece of degree `n`: the error of
/// its vertices in units of ε·R. `power_form` for a piece whose weights are all equal: of
/// degree ≤ 3, the walk writes its power-form points as vertices.
pub(crate) fn vertex_factor(n: usize, power_form: bool) -> f64 {
    let de_casteljau = 8.0 * (n as f64 + 2.0);
    match n {
        2 if power_form => 64.0,
        3 if power_form => 256.0,
        _ => de_casteljau,
    }
}

/// The rounding margin of a piece with vertex factor `v` ([`vertex_factor`]), extent `r` and
/// origin `origin`, and the tolerance left after it; an error naming the segment where nothing
/// is left.
fn piece_margin(c: &PieceContext, v: f64, r: f64, origin: DVec3) -> Result<(f64, f64)> {
    let (tolerance, eps, round_f32) = (c.tolerance, c.eps, c.round_f32);
    // Relative rounding as in the module docs, plus an absolute term for results that fall into
    // the subnormal range (the spacing there is the smallest subnormal, 2⁻¹⁴⁹ in f32).
    let tiny = if round_f32 {
        pow2(-149)
    } else {
        f64::from_bits(1) // 2⁻¹⁰⁷⁴
    };
    let margin = eps * (v * r + 2.0 * (r + origin.length())) + 64.0 * tiny;
    let tol = tolerance - margin;
    if tol <= 0.0 {
        return Err(Error::InvalidArgument {
            name: "tolerance",
            reason: format!(
                "{} is below what {} arithmetic can guarantee for this segment (its rounding margin is {margin:.3e}); scale the drawing or raise the tolerance",
                Num(tolerance),
                if round_f32 { "f32" } else { "f64" }
            ),
        }
        .in_segment(c.input));
    }
    Ok((margin, tol))
}

/// The uniform count of a piece of degree `n` (module docs): `a_bound` the largest second
/// difference of its points, `b_term` that of its weights times its extent, `w_min` its least
/// weight, `limit` its tolerance (all in the piece's units).
fn uniform_chords(n: usize, a_bound: f64, b_term: f64, w_min: f64, limit: f64) -> u32 {
    let nn = (n * n.saturating_sub(1)) as f64;
    ceil_count((nn * (a_bound + b_term) / (8.0 * w_min * limit)).sqrt())
}

/// ⌈x⌉ clamped to [1, `u32::MAX` / 2] (NaN gives 1), without `f64::ceil`, which baseline x86-64
/// (no SSE4.1 rounding) makes a library call on every piece.
fn ceil_count(x: f64) -> u32 {
    const MOST: u32 = u32::MAX / 2;
    if x >= f64::from(MOST) {
        return MOST;
    }
    if x.is_nan() || x <= 1.0 {
        return 1;
    }
    // 1 < x < 2³¹ − 1: the conversion truncates, exactly.
    let t = x as u32;
    if f64::from(t) < x {
        t + 1
    } else {
        t
    }
}

/// 2^k for a normal exponent k (−1022 ≤ k ≤ 1023), built from its bits: exact, as `powi` is,
/// without its loop.
fn pow2(k: i32) -> f64 {
    f64::from_bits(((k + 1023) as u64) << 52)
}

/// The uniform count of a piece within the vertex cap.
pub(crate) fn cap_count(chords: u32, cap: u32) -> PieceCount {
    let over_cap = chords + 1 > cap;
    PieceCount {
        chords: if over_cap { cap - 1 } else { chords },
        over_cap,
    }
}

/// A piece's uniform count: chords, whether capped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct PieceCount {
    /// Number of chords (vertices − 1).
    pub(crate) chords: u32,
    /// Clipped by the cap.
    pub(crate) over_cap: bool,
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
    lanes::flatten_lanes(segments, options, lanes::LANES)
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
    let d: Vec<(DVec3, DVec3)> =
        s.t.iter()
            .map(|&t| (seg.deriv_at(t, 1), seg.deriv_at(t, 2)))
            .collect();
    let f: Vec<(DVec3, f64)> = d.iter().map(|(a, b)| frame(*a, *b, seg.dim())).collect();
    s.tangent = attrs.tangent.then(|| d.iter().map(|x| x.0).collect());
    s.normal = attrs.normal.then(|| f.iter().map(|x| x.0).collect());
    s.curvature = attrs.curvature.then(|| f.iter().map(|x| x.1).collect());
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::BezierCurve;
    use glam::DVec2;

    /// Lines, quadratics and cubics take `small_polynomial_piece`: the same pieces as the
    /// general planner (`make_piece`), bit for bit, in f64 and rounded for f32, in the plane and in
    /// space, on random intervals and at scales from 1e-30 to 1e30, and the same errors.
    #[test]
    fn small_polynomials_are_planned_as_any_piece() {
        use crate::validate::random::{random_segments, RandomSpec};
        let mut checked = 0;
        for (seed, (scale, offset)) in [(1.0, 0.0), (1e-30, 3e-30), (1e30, -1e30), (500.0, 500.0)]
            .into_iter()
            .enumerate()
        {
            let segs = random_segments(&RandomSpec {
                count: 400,
                seed: seed as u64 + 11,
                min_degree: 1,
                max_degree: 3,
                rational: 0.0,
                three_d: 0.5,
                scale,
                offset,
                intervals: true,
                ..Default::default()
            });
            for (i, seg) in segs.iter().enumerate() {
                assert!(matches!(seg, Segment::Polynomial(_)));
                let (t0, t1) = seg.interval();
                for round_f32 in [false, true] {
                    let eps = if round_f32 { GPU_EPS } else { f64::EPSILON };
                    // A tolerance some pieces cannot keep (error) and one they can.
                    for tol in [scale * 1e-14, scale * 0.25] {
                        let mut fast = Vec::new();
                        let options = FlattenOptions::tolerance(tol);
                        let fast_result = plan_segment(seg, i, &options, eps, round_f32, &mut fast);
                        let c = PieceContext {
                            input: i,
                            dim: seg.dim(),
                            tolerance: tol,
                            eps,
                            round_f32,
                        };
                        let general = make_piece(&c, PiecePoints::of_segment(seg), t0, t1);
                        match (fast_result, general) {
                            (Ok(()), Ok(g)) => {
                                assert_eq!(fast, vec![g], "segment {i}");
                                checked += 1;
                            }
                            (Err(a), Err(b)) => assert_eq!(a.to_string(), b.to_string()),
                            (a, b) => panic!("segment {i}: {a:?} against {b:?}"),
                        }
                    }
                }
            }
        }
        assert!(checked > 3000, "{checked}");
    }

    /// The threaded plan is the serial plan, piece for piece, and fails on the same segment.
    #[cfg(feature = "gpu")]
    #[test]
    fn parallel_planning_matches_serial_planning() {
        let segs: Vec<Segment> = (0..40_000)
            .map(|i| {
                let x = f64::from(i % 997);
                let y = f64::from(i % 101);
                let pts = [
                    DVec2::new(x, y),
                    DVec2::new(x + 7.0, y + 13.0 * f64::from(i % 3)),
                    DVec2::new(x + 11.0, y - 5.0),
                    DVec2::new(x + 19.0, y + 2.0),
                ];
                let n = 2 + (i % 3) as usize;
                BezierCurve::new_2d(&pts[..n]).unwrap().into()
            })
            .collect();
        let options = FlattenOptions::tolerance(0.25);
        let serial = plan_pieces(&segs, &options, GPU_EPS, true).unwrap();
        let mut runs = Vec::new();
        let parallel = plan_pieces_parallel(
            &segs,
            &options,
            GPU_EPS,
            true,
            Default::default(),
            &mut runs,
        );
        let parallel = parallel.unwrap();
        assert_eq!(serial, parallel);
        // Planned again in the storage of the last plan and of the other runs' plans: the same
        // plan, in that storage.
        let room = parallel.pieces.as_ptr();
        let storage = |runs: &[PiecePlan]| -> Vec<*const PieceSpec> {
            let mut v: Vec<_> = runs.iter().map(|r| r.pieces.as_ptr()).collect();
            v.sort_unstable();
            v
        };
        let spare = storage(&runs);
        assert_eq!(
            runs.len(),
            par_runs(&segs, PLAN_PER_THREAD, |_, _| ()).len() - 1
        );
        let again =
            plan_pieces_parallel(&segs, &options, GPU_EPS, true, parallel, &mut runs).unwrap();
        assert_eq!(serial, again);
        assert_eq!(again.pieces.as_ptr(), room);
        assert_eq!(storage(&runs), spare);
        // Shorter input in a larger plan's storage: no piece of the old plan is left.
        let few =
            plan_pieces_parallel(&segs[..5], &options, GPU_EPS, true, again, &mut runs).unwrap();
        assert_eq!(
            few,
            plan_pieces(&segs[..5], &options, GPU_EPS, true).unwrap()
        );
        // An unplannable segment late in the input: the same error, naming the same segment.
        let mut bad = segs.clone();
        bad[31_000] = BezierCurve::new_2d(&[DVec2::new(1e30, 0.0), DVec2::new(1e30, 1.0)])
            .unwrap()
            .into();
        bad[35_000] = bad[31_000].clone();
        let a = plan_pieces(&bad, &options, GPU_EPS, true)
            .unwrap_err()
            .to_string();
        let b = plan_pieces_parallel(&bad, &options, GPU_EPS, true, Default::default(), &mut runs)
            .unwrap_err()
            .to_string();
        assert_eq!(a, b);
        assert!(a.contains("segment 31000"), "{a}");
    }

    /// The common path of `check_f32` (one comparison per value) accepts only what the
    /// rounding itself accepts, and where it declines, the rounding decides: the same result as
    /// rounding every value, at the edges of f32's range.
    #[test]
    fn the_f32_check_agrees_with_rounding_every_value() {
        let by_rounding = |hom: &[DVec4]| {
            hom.iter().all(|h| {
                h.to_array().iter().all(|v| (*v as f32).is_finite())
                    && (h.w == 0.0 || (h.w as f32).is_normal())
            })
        };
        let max = f64::from(f32::MAX);
        let normal = f64::from(f32::MIN_POSITIVE);
        // Just above f32::MAX values still round to it; at 2¹²⁸ − 2¹⁰³ they round to infinity.
        let edge = 2f64.powi(128) - 2f64.powi(103);
        let values = [
            0.0,
            1.0,
            -3.5,
            max,
            -max,
            max * (1.0 + 1e-9),
            edge,
            -edge,
            edge * (1.0 - 1e-16),
            1e39,
            f64::INFINITY,
            f64::NAN,
            normal,
            normal * 0.999,
            normal * 0.5,
            1e-50,
            -normal,
        ];
        let mut checked = 0;
        for &x in &values {
            for &w in &values {
                for hom in [
                    vec![DVec4::new(x, 1.0, 0.0, 1.0), DVec4::new(2.0, 3.0, 4.0, w)],
                    vec![DVec4::new(1.0, 2.0, x, w)],
                ] {
                    assert_eq!(
                        check_f32(&hom).is_ok(),
                        by_rounding(&hom),
                        "x = {x:e}, w = {w:e}"
                    );
                    checked += 1;
                }
                let points = [DVec3::new(0.0, 1.0, 2.0), DVec3::new(x, w, 0.0)];
                let hom = points.map(|p| p.extend(1.0));
                assert_eq!(check_points_f32(&points).is_ok(), by_rounding(&hom));
            }
        }
        assert_eq!(checked, 2 * values.len() * values.len());
        // The error still names the point and the value.
        let e = check_f32(&[DVec4::ONE, DVec4::new(1.0, 1e39, 0.0, 1.0)]).unwrap_err();
        assert!(e.to_string().contains("control point 1"), "{e}");
    }

    /// `ceil_count` is ⌈x⌉ within [1, `u32::MAX` / 2], NaN giving 1.
    #[test]
    fn counts_round_up_as_ceil_does() {
        let most = f64::from(u32::MAX / 2);
        let reference = |x: f64| x.ceil().max(1.0).min(most) as u32;
        let mut values = vec![
            f64::NAN,
            f64::NEG_INFINITY,
            -1.0,
            0.0,
            1e-300,
            0.5,
            1.0,
            1.0 + f64::EPSILON,
            2.0,
            2.5,
            most - 1.0,
            most - 0.5,
            most,
            most + 0.5,
            1e300,
            f64::INFINITY,
        ];
        let mut rng = crate::validate::random::Rng::new(3);
        values.extend((0..10_000).map(|_| 2f64.powf(rng.range(-4.0, 33.0))));
        values.extend((1..1000).map(f64::from));
        for x in values {
            assert_eq!(ceil_count(x), reference(x), "{x:e}");
        }
    }

    #[test]
    fn tolerance_below_f32_resolution_is_rejected_by_index() {
        let c = |x: f64| -> Segment {
            BezierCurve::new_2d(&[
                DVec2::new(x, 500.0),
                DVec2::new(x + 10.0, 520.0),
                DVec2::new(x + 20.0, 500.0),
            ])
            .unwrap()
            .into()
        };
        let segs = [c(500.0), c(510.0), c(520.0)];
        // f32 cannot guarantee 1e-9 at coordinates near 500; f64 can.
        let e = plan_pieces(&segs, &FlattenOptions::tolerance(1e-9), GPU_EPS, true).unwrap_err();
        assert!(
            e.to_string().contains("segment 0") && e.to_string().contains("f32"),
            "{e}"
        );
        assert!(plan_pieces(&segs, &FlattenOptions::tolerance(1e-9), f64::EPSILON, false).is_ok());
        let plan = plan_pieces(&segs, &FlattenOptions::tolerance(0.25), GPU_EPS, true).unwrap();
        assert_eq!(plan.of_segment, vec![0..1, 1..2, 2..3]);
    }

    /// The walk's power-form vertex in f32, as `closed_vertex` in `shaders/adaptive_walk.wgsl`
    /// computes it: coefficients from the piece's f32 points, Horner's rule, then the piece's
    /// scale and origin.
    fn f32_power_vertex(p: &PieceSpec, u: f32) -> DVec3 {
        use glam::Vec3;
        let x: Vec<Vec3> = p.hom.iter().map(|h| project(*h).as_vec3()).collect();
        let z = Vec3::ZERO;
        let [c0, c1, c2, c3] = match x.len() {
            2 => [x[0], x[1] - x[0], z, z],
            3 => [x[0], 2.0 * (x[1] - x[0]), x[0] - 2.0 * x[1] + x[2], z],
            _ => [
                x[0],
                3.0 * (x[1] - x[0]),
                3.0 * (x[0] - 2.0 * x[1] + x[2]),
                x[3] - 3.0 * x[2] + 3.0 * x[1] - x[0],
            ],
        };
        let v = ((c3 * u + c2) * u + c1) * u + c0;
        (v * p.scale as f32 + p.origin.as_vec3()).as_dvec3()
    }

    /// The rounding margin covers the vertices the walk writes on the GPU, its power-form points
    /// (module docs, "Rounding"): over random lines, quadratics and cubics at several scales and
    /// offsets and over adversarial ones (control points alternating between extremes, far from
    /// the origin), the f32 vertex at 257 parameters is within the margin of the exact point.
    #[test]
    fn the_margin_covers_the_power_form_vertices_in_f32() {
        use crate::validate::random::{random_segments, RandomSpec};
        let mut segs = Vec::new();
        for (seed, (scale, offset)) in [(1.0, 0.0), (1e-20, 3e-20), (1e20, -1e20), (100.0, 5e3)]
            .into_iter()
            .enumerate()
        {
            segs.extend(random_segments(&RandomSpec {
                count: 300,
                seed: seed as u64 + 31,
                min_degree: 1,
                max_degree: 3,
                rational: 0.0,
                three_d: 0.3,
                scale,
                offset,
                ..Default::default()
            }));
        }
        for (r, o) in [(1.0, 0.0), (300.0, 4000.0), (1e-3, 7.0), (5e4, -3e5)] {
            let q = |x: f64, y: f64| DVec2::new(o + r * x, o - r * y);
            for pts in [
                vec![q(0.0, 0.0), q(1.0, 1.0), q(-1.0, -1.0), q(1.0, -1.0)],
                vec![q(0.0, 0.0), q(-1.0, 1.0), q(1.0, 1.0), q(-1.0, 0.0)],
                vec![q(0.0, 0.0), q(1.0, -1.0), q(-1.0, 1.0)],
                vec![q(0.0, 0.0), q(0.3, 0.9)],
            ] {
                segs.push(BezierCurve::new_2d(&pts).unwrap().into());
                // Equal weights: the same polynomial, planned with weights 1; and weights equal
                // only in f32, which the GPU's walk takes as a polynomial.
                let w = vec![1.3; pts.len()];
                let rational = crate::RationalBezier::new_2d(&pts, &w).unwrap();
                segs.push(Segment::Rational(rational));
                let near: Vec<f64> = (0..pts.len())
                    .map(|i| 1.0 + [0.0, 2e-9, -1e-9, 0.0][i])
                    .collect();
                let rational = crate::RationalBezier::new_2d(&pts, &near).unwrap();
                segs.push(Segment::Rational(rational));
            }
        }
        let mut worst = 0.0f64;
        for (i, seg) in segs.iter().enumerate() {
            let mut pieces = Vec::new();
            let options = FlattenOptions::tolerance(1.0);
            if plan_segment(seg, i, &options, GPU_EPS, true, &mut pieces).is_err() {
                continue;
            }
            for p in &pieces {
                assert!(p.hom.iter().all(|h| h.w == 1.0), "segment {i}");
                // R of the margin, in the segment's units.
                let r = p
                    .hom
                    .iter()
                    .map(|h| project(*h).length() * p.scale)
                    .fold(0.0, f64::max);
                for k in 0..=256 {
                    let u = k as f32 / 256.0;
                    let exact = seg.eval(p.t0 + (p.t1 - p.t0) * f64::from(u));
                    let err = (f32_power_vertex(p, u) - exact).length();
                    assert!(
                        err <= p.margin,
                        "segment {i} at u = {u}: {err:e} over the margin {:e}",
                        p.margin
                    );
                    worst = worst.max(err / (GPU_EPS * r.max(1e-300)));
                }
            }
        }
        // The vertices do err by more than ε·R: the check is not idle.
        assert!(worst > 1.0, "{worst}");
    }

    /// A cubic far larger than its tolerance is planned for f32 in equal parts of its range that
    /// keep the margin within half the tolerance, contiguous, each the curve over its interval;
    /// not where its uniform count is over the cap; in f64 it stays one piece.
    #[test]
    fn curves_far_larger_than_the_tolerance_are_planned_in_parts_for_f32() {
        let r = 200_000.0;
        let pts = [
            DVec2::new(1000.0, 0.0),
            DVec2::new(1000.0 + r, r),
            DVec2::new(1000.0 - r, r),
            DVec2::new(1000.0 + r, 0.0),
        ];
        let seg: Segment = BezierCurve::new_2d(&pts)
            .unwrap()
            .with_interval(0.5, 2.0)
            .unwrap()
            .into();
        let tol = 0.25;
        let options = FlattenOptions::tolerance(tol);
        let mut pieces = Vec::new();
        plan_segment(&seg, 0, &options, GPU_EPS, true, &mut pieces).unwrap();
        assert!(pieces.len() > 10, "{}", pieces.len());
        assert_eq!((pieces[0].t0, pieces.last().unwrap().t1), (0.5, 2.0));
        for (k, p) in pieces.iter().enumerate() {
            assert!(p.margin <= 0.5 * tol, "piece {k}: margin {}", p.margin);
            if k > 0 {
                assert_eq!(p.t0, pieces[k - 1].t1);
            }
            for u in [0.0, 0.3, 1.0] {
                let x = p.origin + project(bz::de_casteljau(&p.hom, u)) * p.scale;
                let exact = seg.eval(p.t0 + (p.t1 - p.t0) * u);
                assert!(
                    (x - exact).length() < 0.01,
                    "piece {k} at {u}: {x} vs {exact}"
                );
            }
        }
        // One piece could not keep it in f32 at all; f64 needs no parts.
        let whole = small_polynomial_piece(
            &PieceContext {
                input: 0,
                dim: Dim::Two,
                tolerance: tol,
                eps: GPU_EPS,
                round_f32: true,
            },
            &pts.map(|p| p.extend(0.0)),
            0.5,
            2.0,
        );
        assert!(whole.is_err());
        // Parts never take a segment past the vertex cap it would not reach whole: under a cap
        // below its uniform count it stays one piece (and fails as one).
        let capped = FlattenOptions::tolerance(tol).cap(1000);
        let mut none = Vec::new();
        assert!(plan_segment(&seg, 0, &capped, GPU_EPS, true, &mut none).is_err());
        assert!(none.is_empty());
        let mut f64_pieces = Vec::new();
        plan_segment(&seg, 0, &options, f64::EPSILON, false, &mut f64_pieces).unwrap();
        assert_eq!(f64_pieces.len(), 1);
    }

    /// Weights equal only once rounded to f32 make a polynomial piece (weights 1) for the GPU,
    /// whose walk would take them as one, with the power form's margin; the f64 reference keeps
    /// the conic.
    #[test]
    fn weights_equal_only_in_f32_make_a_polynomial_for_the_gpu_alone() {
        let pts = [
            DVec2::new(10.0, 0.0),
            DVec2::new(60.0, 90.0),
            DVec2::new(110.0, 0.0),
        ];
        let seg = Segment::Rational(
            crate::RationalBezier::new_2d(&pts, &[1.0, 1.0 + 2e-9, 1.0]).unwrap(),
        );
        let options = FlattenOptions::tolerance(0.25);
        let (mut gpu, mut cpu) = (Vec::new(), Vec::new());
        plan_segment(&seg, 0, &options, GPU_EPS, true, &mut gpu).unwrap();
        plan_segment(&seg, 0, &options, f64::EPSILON, false, &mut cpu).unwrap();
        assert!(gpu[0].hom.iter().all(|h| h.w == 1.0));
        assert_eq!(gpu[0].form, walk::WalkForm::Plane);
        assert_eq!(cpu[0].form, walk::WalkForm::Conic);
        // The margin takes the power form's V = 64, not de Casteljau's 32.
        let r = pts
            .iter()
            .map(|p| (*p - pts[0]).length())
            .fold(0.0, f64::max);
        assert!(
            gpu[0].margin >= GPU_EPS * 64.0 * r * 0.99,
            "{}",
            gpu[0].margin
        );
    }
}
