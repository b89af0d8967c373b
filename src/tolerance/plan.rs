//! Piece planning: each segment cut into same-sign pieces, each moved to its start and scaled by
//! a power of two, with its rounding margin, its walk form and its Wang-type uniform count
//! (`docs/tolerance.md`); in parallel runs for the GPU engines.

use super::*;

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
    pub(super) fn of_segment(seg: &Segment) -> PiecePoints {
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
    pub(super) fn with_capacity(n: usize) -> PiecePlan {
        PiecePlan {
            pieces: Vec::with_capacity(n),
            of_segment: Vec::with_capacity(n),
        }
    }
}

/// Split a homogeneous polygon over [t0, t1] into pieces whose weights share one sign.
pub(super) fn same_sign_pieces(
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
pub(super) fn check_points_f32(points: &[DVec3]) -> Result<()> {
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
pub(super) const F32_MAX: f64 = f32::MAX as f64;
pub(super) const F32_MIN_NORMAL: f64 = f32::MIN_POSITIVE as f64;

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
pub(super) const PLAN_PER_THREAD: usize = 8192;

/// `f` over consecutive runs of `items` on the host's threads (scoped, at most 8, each run at
/// least `per_thread` items; one run on the calling thread when there are fewer), in order. `f`
/// gets the index of its run's first item.
#[cfg(feature = "gpu")]
pub(crate) fn par_runs<T: Sync, U: Send>(
    items: &[T],
    per_thread: usize,
    f: impl Fn(usize, &[T]) -> U + Sync,
) -> Vec<U> {
    let threads = super::host_threads()
        .min(8)
        .min(items.len() / per_thread.max(1));
    if threads <= 1 {
        return vec![f(0, items)];
    }
    let per = items.len().div_ceil(threads);
    let f = &f;
    std::thread::scope(|scope| {
        // The first run on the calling thread, which would otherwise only wait: one thread
        // fewer to start (starting one costs more than a small run).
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
pub(super) fn plan_range<T: PlanInput>(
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
pub(super) const MOST_MARGIN_PARTS: f64 = 4096.0;

/// The equal parts of its parameter range a polynomial of degree ≤ 3 with control points
/// `points` is planned in, so that its power-form vertices' rounding (ε·V·R, docs/tolerance.md) takes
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
pub(super) fn margin_parts(c: &PieceContext, points: &[DVec3], cap: u32) -> usize {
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
    pub(super) input: usize,
    pub(super) dim: Dim,
    pub(super) tolerance: f64,
    pub(super) eps: f64,
    pub(super) round_f32: bool,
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
    pub(super) fn origin(&self, first: DVec3) -> DVec3 {
        if self.round_f32 {
            first.as_vec3().as_dvec3()
        } else {
            first
        }
    }
}

/// One piece over [t0, t1]: translate to its start, round if asked, and compute its margin and
/// uniform count (docs/tolerance.md, "Uniform fallback").
pub(super) fn make_piece(
    c: &PieceContext,
    hom: PiecePoints,
    t0: f64,
    t1: f64,
) -> Result<PieceSpec> {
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
pub(super) fn small_polynomial_piece(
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
pub(super) fn piece_scale(r: f64) -> f64 {
    if r > 0.0 && r.is_finite() {
        pow2(nearest_exponent(r).clamp(-126, 126))
    } else {
        1.0
    }
}

/// V of the rounding margin (docs/tolerance.md, "Rounding") for a piece of degree `n`: the error of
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
pub(super) fn piece_margin(c: &PieceContext, v: f64, r: f64, origin: DVec3) -> Result<(f64, f64)> {
    let (tolerance, eps, round_f32) = (c.tolerance, c.eps, c.round_f32);
    // Relative rounding as in docs/tolerance.md, plus an absolute term for results that fall into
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

/// The uniform count of a piece of degree `n` (docs/tolerance.md): `a_bound` the largest second
/// difference of its points, `b_term` that of its weights times its extent, `w_min` its least
/// weight, `limit` its tolerance (all in the piece's units).
pub(super) fn uniform_chords(n: usize, a_bound: f64, b_term: f64, w_min: f64, limit: f64) -> u32 {
    let nn = (n * n.saturating_sub(1)) as f64;
    ceil_count((nn * (a_bound + b_term) / (8.0 * w_min * limit)).sqrt())
}

/// ⌈x⌉ clamped to [1, `u32::MAX` / 2] (NaN gives 1), without `f64::ceil`, which baseline x86-64
/// (no SSE4.1 rounding) makes a library call on every piece.
pub(super) fn ceil_count(x: f64) -> u32 {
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
pub(super) fn pow2(k: i32) -> f64 {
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
