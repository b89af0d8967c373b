//! Chord bounds and the walk that places chords with them: the f64 reference of
//! `shaders/adaptive_walk.wgsl` (f32 twin: `casteljau::gpu::twin::adaptive_walk`).
//!
//! Contract: every chord the walk places deviates from its piece by at most the piece's limit,
//! certified by its own bound as it is placed (one pass, no verification rounds; the bound's own
//! rounding is covered by [`walk_limit`]). Bounds are closed forms for lines, quadratics and
//! cubics (polynomial, 2D or 3D) and conics (positive weights), and the control points' hull for
//! every other piece. A walk that needs more chords than the piece's Wang-type uniform count, or
//! whose chords shrink below [`WALK_MIN_STEP`], gives way to the guaranteed uniform steps. The
//! walk is a state machine ([`Walker`], one try per step) in four forms ([`Plane`], [`Space`],
//! [`Conic`], [`Hull`]), so that the f64 reference keeps several walks in flight on one core.
//!
//! The derivation of every bound, the step rules and the f32 rounding argument:
//! `docs/walk.md`.

use crate::cpu::curve::{project, Dim};
use crate::tolerance::PieceSpec;
use glam::{DVec2, DVec3, DVec4};

/// Largest tries per chord.
pub(crate) const WALK_TRIES: u32 = 6;
/// A chord shorter than this (in the piece's parameter) sends the piece to the uniform steps.
pub(crate) const WALK_MIN_STEP: f64 = 1.0 / (1u64 << 22) as f64;
/// Bound ÷ tol′ aimed at when a chord is rescaled.
pub(crate) const WALK_TARGET: f64 = 0.985;
/// A chord whose bound ÷ tol′ is at least this is accepted at once.
pub(crate) const WALK_LOW: f64 = 0.8;
/// [`WALK_LOW`] for conics: their few chords per piece make each chord's shortfall count.
pub(crate) const WALK_LOW_CONIC: f64 = 0.97;
/// The next chord's first try is the curvature's step, capped at this many times the density's
/// extrapolated step (docs/walk.md, "The walk").
pub(crate) const WALK_DENSITY_CAP: f64 = 2.0;

/// The limit a computed bound is compared with, for a piece limit `limit` and unit roundoff
/// `eps` (see "Rounding" in docs/walk.md).
pub(crate) fn walk_limit(limit: f64, eps: f64) -> f64 {
    limit * (1.0 - 1.0 / 1024.0) - 64.0 * eps
}

/// A piece the walk takes, in power form about the piece's origin.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum WalkCurve {
    /// A plane polynomial of degree ≤ 3 (lines, quadratics, cubics in 2D).
    Plane(Plane),
    /// A polynomial of degree ≤ 3 in space.
    Space(Space),
    /// A rational quadratic (conic) with positive weights on [0, 1].
    Conic(Conic),
}

/// x(u) = a₀ + a₁u + a₂u² + a₃u³.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Poly<V>(pub(crate) [V; 4]);

/// A polynomial in the plane: the common case, with two thirds of the arithmetic of [`Space`]
/// for the same chords.
pub(crate) type Plane = Poly<DVec2>;

/// A polynomial in space.
pub(crate) type Space = Poly<DVec3>;

/// H(u) = b₀ + b₁u + b₂u², homogeneous.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Conic(pub(crate) [DVec4; 3]);

/// The walk's state at a parameter: the point and the first derivative (homogeneous for conics).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct WalkPoint<V> {
    /// The parameter in [0, 1].
    pub(crate) u: f64,
    /// The point (homogeneous for conics).
    pub(crate) x: V,
    /// Its derivative.
    pub(crate) d: V,
}

/// What the walk needs of a curve: points with derivatives, the chord bound and the first
/// guess of a chord's length.
pub(crate) trait Form: Copy {
    /// Points and derivatives.
    type V: Copy;
    /// A chord whose bound ÷ tol′ is at least this is accepted at once.
    const LOW: f64 = WALK_LOW;
    /// The next chord's first try is at most this many times the density's extrapolated step
    /// ([`WALK_DENSITY_CAP`]; 1 for a form without a curvature guess).
    const DENSITY_CAP: f64 = WALK_DENSITY_CAP;

    /// The point and derivative at u.
    fn at(&self, u: f64) -> WalkPoint<Self::V>;
    /// Bound on the deviation of the chord from `a` to `b` (docs/walk.md); infinite when a
    /// conic's sub-piece has a weight ≤ 0.
    fn bound(&self, a: &WalkPoint<Self::V>, b: &WalkPoint<Self::V>) -> f64;
    /// The chord from `a` to the point at `ub`: that point and the chord's bound.
    #[inline]
    fn chord(&self, a: &WalkPoint<Self::V>, ub: f64) -> (WalkPoint<Self::V>, f64) {
        let b = self.at(ub);
        let bound = self.bound(a, &b);
        (b, bound)
    }
    /// The chord length the curvature at u asks for, Δ = √(8·0.985·tol′/κ⊥) with
    /// κ⊥ = |x″ × x′|/|x′| (the bound's leading term is κ⊥Δ²/8); infinite where
    /// κ⊥ vanishes (for conics, of the projected curve x = X/w). Only a first guess: every chord is still certified by [`Form::bound`].
    fn curvature_step(&self, u: f64, limit: f64) -> f64;
    /// The point of a walk point, in the piece's coordinates (z = 0 in the plane).
    fn point(x: &Self::V) -> DVec3;
}

/// Which walk a piece takes: a closed form ([`WalkCurve`]) or its control points' hull. A
/// piece keeps this tag, not the closed form itself (some 100 bytes of every piece, read once by
/// the f64 walk and never by the GPU's planning, whose kernels make their own power form).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum WalkForm {
    /// [`WalkCurve::Plane`].
    Plane,
    /// [`WalkCurve::Space`].
    Space,
    /// [`WalkCurve::Conic`].
    Conic,
    /// The control points' hull ([`Hull`]).
    Hull,
}

impl WalkForm {
    /// The walk form of a piece with homogeneous points `h`: polynomial of degree ≤ 3 (weights
    /// 1, as the planner leaves equal weights), or rational of degree ≤ 2; the hull otherwise.
    pub(crate) fn of_points(h: &[DVec4], dim: Dim) -> WalkForm {
        let n = h.len() - 1;
        if n <= 3 && h.iter().all(|q| q.w == 1.0) {
            if dim == Dim::Two {
                WalkForm::Plane
            } else {
                WalkForm::Space
            }
        } else if n <= 2 {
            WalkForm::Conic
        } else {
            WalkForm::Hull
        }
    }
}

impl WalkCurve {
    /// The closed walk form of a piece, when its [`WalkForm`] has one.
    pub(crate) fn of_piece(p: &PieceSpec) -> Option<WalkCurve> {
        let h = &p.hom;
        let n = h.len() - 1;
        match p.form {
            WalkForm::Plane | WalkForm::Space => {
                // Weights 1 ([`WalkForm::of_points`]): the points are the coordinates. Pad lower degrees by repeating the last point: the same
                // polynomial in the basis of degree n, whose higher coefficients vanish.
                let a = power_form(std::array::from_fn(|i| h[i.min(n)].truncate()), n);
                Some(if p.form == WalkForm::Plane {
                    WalkCurve::Plane(Poly(a.map(|c| c.truncate())))
                } else {
                    WalkCurve::Space(Poly(a))
                })
            }
            WalkForm::Conic if n == 1 => {
                Some(WalkCurve::Conic(Conic([h[0], h[1] - h[0], DVec4::ZERO])))
            }
            WalkForm::Conic => Some(WalkCurve::Conic(Conic([
                h[0],
                (h[1] - h[0]) * 2.0,
                h[0] - h[1] * 2.0 + h[2],
            ]))),
            WalkForm::Hull => None,
        }
    }
}

/// The power form a₀ + a₁u + a₂u² + a₃u³ of the Bézier polynomial of degree `n` ≤ 3 with
/// control points `x` (the last repeated up to four: the same polynomial, whose higher
/// coefficients vanish).
#[inline]
pub(crate) fn power_form(x: [DVec3; 4], n: usize) -> [DVec3; 4] {
    match n {
        1 => [x[0], x[1] - x[0], DVec3::ZERO, DVec3::ZERO],
        2 => [
            x[0],
            (x[1] - x[0]) * 2.0,
            x[0] - x[1] * 2.0 + x[2],
            DVec3::ZERO,
        ],
        _ => [
            x[0],
            (x[1] - x[0]) * 3.0,
            (x[0] - x[1] * 2.0 + x[2]) * 3.0,
            x[3] - x[2] * 3.0 + x[1] * 3.0 - x[0],
        ],
    }
}

/// The vector operations of the polynomial bound, in the plane and in space.
pub(crate) trait PolyVec:
    Copy
    + std::ops::Add<Output = Self>
    + std::ops::Sub<Output = Self>
    + std::ops::Mul<f64, Output = Self>
{
    fn dot(self, other: Self) -> f64;
    /// |self × other|.
    fn cross_len(self, other: Self) -> f64;
    /// The point in space (z = 0 in the plane).
    fn point(self) -> DVec3;
}

impl PolyVec for DVec2 {
    #[inline]
    fn dot(self, other: Self) -> f64 {
        DVec2::dot(self, other)
    }
    #[inline]
    fn cross_len(self, other: Self) -> f64 {
        self.perp_dot(other).abs()
    }
    #[inline]
    fn point(self) -> DVec3 {
        self.extend(0.0)
    }
}

impl PolyVec for DVec3 {
    #[inline]
    fn dot(self, other: Self) -> f64 {
        DVec3::dot(self, other)
    }
    #[inline]
    fn cross_len(self, other: Self) -> f64 {
        self.cross(other).length()
    }
    #[inline]
    fn point(self) -> DVec3 {
        self
    }
}

/// The bound of a polynomial chord from `a` to `b` (docs/walk.md, "Cubics"), `c3` the cubic
/// coefficient of the power form.
#[inline]
pub(crate) fn poly_bound<V: PolyVec>(c3: V, a: &WalkPoint<V>, b: &WalkPoint<V>) -> f64 {
    let dt = b.u - a.u;
    let (da, db) = (a.d * dt, b.d * dt);
    let e = b.x - a.x;
    let d = (db - da) * 0.5;
    let t = c3 * (dt * dt * dt);
    let e2 = e.dot(e);
    let monotone = da.dot(e) >= 0.0
        && db.dot(e) >= 0.0
        && (e - (da + db) * (1.0 / 3.0)).dot(e) >= 0.0
        && e2 > 0.0;
    if monotone {
        // The peak is homogeneous of degree 1: divide once, at the end.
        return cubic_peak_over(d.cross_len(e), 0.5 * t.cross_len(e), e2.sqrt());
    }
    // The arc overhangs: |x(s) − L(s)| with L(s) on the segment, or the line distance and the
    // hull's overhang beyond the ends (docs/walk.md), whichever is smaller.
    let full = cubic_peak(d.dot(d).sqrt(), 0.5 * t.dot(t).sqrt());
    if e2.is_nan() || e2 <= 0.0 {
        return full;
    }
    let line = cubic_peak(d.cross_len(e), 0.5 * t.cross_len(e));
    // (cᵢ − c₀)·e for the inner control points c₁ = c₀ + da/3, c₂ = c₃ − db/3.
    let (p1, p2) = (da.dot(e) * (1.0 / 3.0), e2 - db.dot(e) * (1.0 / 3.0));
    let sq = e2.sqrt();
    // Lengths before squaring: no underflow where the chord is short and the arc is not.
    let (l, o) = (line / sq, cubic_overhang(p1, p2, e2) / sq);
    full.min((l * l + o * o).sqrt())
}

/// How far the cubic with projections 0, p₁, p₂, e² of its control points on e (Bernstein
/// coefficients of P(s) = (x(s) − c₀)·e) goes beyond [0, e²]: max(0, max P − e², −min P), from
/// P at the roots in [0, 1] of P′/3 = A₂s² + A₁s + A₀ (docs/walk.md).
#[inline]
pub(crate) fn cubic_overhang(p1: f64, p2: f64, e2: f64) -> f64 {
    let p = |s: f64| {
        let r = 1.0 - s;
        3.0 * s * r * (p1 * r + p2 * s) + e2 * s * s * s
    };
    let (a2, a1, a0) = (3.0 * (p1 - p2) + e2, 2.0 * p2 - 4.0 * p1, p1);
    let mut over = 0.0f64;
    for s in quadratic_roots(a2, a1, a0) {
        if (0.0..=1.0).contains(&s) {
            let v = p(s);
            over = over.max(v - e2).max(-v);
        }
    }
    over
}

/// max(0, max over t ∈ [0, 1] of (n₁t + n₂t²)/W(t)), W(t) = 1 + (2ω − 2)t + (2 − 2ω)t² (the
/// weight of a conic in standard form), from the stationary points, the roots of
/// n₁ + 2n₂t + (n₂w₁ − n₁w₂)t² with w₁ = 2ω − 2, w₂ = 2 − 2ω (docs/walk.md).
#[inline]
pub(crate) fn conic_overhang(n1: f64, n2: f64, omega: f64) -> f64 {
    let (w1, w2) = (2.0 * omega - 2.0, 2.0 - 2.0 * omega);
    let g = |t: f64| (n1 * t + n2 * t * t) / (1.0 + w1 * t + w2 * t * t);
    let mut over = 0.0f64.max(g(1.0));
    for t in quadratic_roots(n2 * w1 - n1 * w2, 2.0 * n2, n1) {
        if (0.0..=1.0).contains(&t) {
            over = over.max(g(t));
        }
    }
    over
}

/// The real roots of a·x² + b·x + c (NaN where there are fewer; a linear or constant equation
/// when a = 0), without cancellation.
#[inline]
fn quadratic_roots(a: f64, b: f64, c: f64) -> [f64; 2] {
    if a == 0.0 {
        return [-c / b, f64::NAN];
    }
    let disc = b * b - 4.0 * a * c;
    if disc < 0.0 {
        return [f64::NAN; 2];
    }
    let q = -0.5 * (b + disc.sqrt().copysign(b));
    [q / a, c / q]
}

/// The chord length the curvature asks for from x′ and x″ ([`Form::curvature_step`]), with one
/// division.
#[inline]
fn poly_curvature_step<V: PolyVec>(d1: V, d2: V, limit: f64) -> f64 {
    (8.0 * WALK_TARGET * limit * d1.dot(d1).sqrt() / d2.cross_len(d1)).sqrt()
}

impl<V: PolyVec> Form for Poly<V> {
    type V = V;

    #[inline]
    fn at(&self, u: f64) -> WalkPoint<V> {
        let a = &self.0;
        WalkPoint {
            u,
            x: ((a[3] * u + a[2]) * u + a[1]) * u + a[0],
            d: (a[3] * (3.0 * u) + a[2] * 2.0) * u + a[1],
        }
    }

    #[inline]
    fn bound(&self, a: &WalkPoint<V>, b: &WalkPoint<V>) -> f64 {
        poly_bound(self.0[3], a, b)
    }

    #[inline]
    fn curvature_step(&self, u: f64, limit: f64) -> f64 {
        let a = &self.0;
        let d1 = (a[3] * (3.0 * u) + a[2] * 2.0) * u + a[1];
        poly_curvature_step(d1, a[3] * (6.0 * u) + a[2] * 2.0, limit)
    }

    #[inline]
    fn point(x: &V) -> DVec3 {
        x.point()
    }
}

impl Form for Conic {
    type V = DVec4;
    const LOW: f64 = WALK_LOW_CONIC;

    #[inline]
    fn at(&self, u: f64) -> WalkPoint<DVec4> {
        let b = &self.0;
        WalkPoint {
            u,
            x: (b[2] * u + b[1]) * u + b[0],
            d: b[2] * (2.0 * u) + b[1],
        }
    }

    fn bound(&self, a: &WalkPoint<DVec4>, b: &WalkPoint<DVec4>) -> f64 {
        let dt = b.u - a.u;
        let k1 = a.x + a.d * (0.5 * dt);
        if !(a.x.w > 0.0 && k1.w > 0.0 && b.x.w > 0.0) {
            return f64::INFINITY;
        }
        let c0 = a.x.truncate() / a.x.w;
        let c1 = k1.truncate() / k1.w;
        let c2 = b.x.truncate() / b.x.w;
        let e = c2 - c0;
        let f = c1 - c0;
        let e2 = e.length_squared();
        if e2.is_nan() || e2 <= 0.0 {
            return crate::hull::segment_distance_3d(c0, c2, c1);
        }
        // The largest distance from the line, and how far the arc goes beyond the ends: in
        // standard form (weights 1, ω, 1), (x(s) − c₂)·e and −(x(s) − c₀)·e (docs/walk.md).
        let omega = k1.w / (a.x.w * b.x.w).sqrt();
        let line = omega / (1.0 + omega) * f.cross(e).length();
        let p1 = f.dot(e);
        let over = if p1 >= 0.0 && p1 <= e2 {
            0.0
        } else {
            let beyond = 2.0 * omega * (p1 - e2);
            let before = -2.0 * omega * p1;
            conic_overhang(beyond, -(beyond + e2), omega).max(conic_overhang(
                before,
                -before - e2,
                omega,
            ))
        };
        let sq = e2.sqrt();
        let (l, o) = (line / sq, over / sq);
        (l * l + o * o).sqrt()
    }

    #[inline]
    fn curvature_step(&self, u: f64, limit: f64) -> f64 {
        // x = X/w: x′ = (X′ − x·w′)/w and x″ = (X″ − 2x′·w′ − x·w″)/w.
        let b = &self.0;
        let h = (b[2] * u + b[1]) * u + b[0];
        let d = b[2] * (2.0 * u) + b[1];
        let dd = b[2] * 2.0;
        let inv = 1.0 / h.w;
        let x = h.truncate() * inv;
        let d1 = (d.truncate() - x * d.w) * inv;
        let d2 = (dd.truncate() - d1 * (2.0 * d.w) - x * dd.w) * inv;
        poly_curvature_step(d1, d2, limit)
    }

    #[inline]
    fn point(x: &DVec4) -> DVec3 {
        x.truncate() / x.w
    }
}

/// Control points a [`Hull`] of any degree the crate takes holds.
pub(crate) const HULL_POINTS: usize = crate::MAX_DEGREE + 1;

/// Control points of the small [`Hull`] (degree ≤ 7), whose triangles copy a quarter of the
/// points.
pub(crate) const SMALL_HULL_POINTS: usize = 8;

/// A piece the closed forms do not take — a polynomial of degree ≥ 4 or a rational piece of
/// degree ≥ 3 (positive weights), in the plane or in space — by its homogeneous control points
/// (docs/walk.md, "Any degree"), at most `N` of them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Hull<const N: usize> {
    /// The degree.
    n: usize,
    /// The first n + 1 are the piece's homogeneous control points.
    p: [DVec4; N],
}

impl<const N: usize> Hull<N> {
    /// The hull form of homogeneous control points (at most `N`; more are cut).
    pub(crate) fn new(hom: &[DVec4]) -> Hull<N> {
        let len = hom.len().clamp(1, N);
        let mut p = [DVec4::ZERO; N];
        p[..len].copy_from_slice(&hom[..len]);
        Hull { n: len - 1, p }
    }

    /// The control points, copied for an in-place triangle.
    #[inline]
    fn work(&self) -> [DVec4; N] {
        self.p
    }

    /// One level of the in-place de Casteljau triangle at u over the first m + 1 points.
    #[inline]
    fn level(w: &mut [DVec4; N], m: usize, u: f64) {
        for i in 0..m {
            w[i] = w[i] * (1.0 - u) + w[i + 1] * u;
        }
    }

    /// The control points of the piece over [ua, ub] (the first n + 1): the triangle at ua
    /// leaves wᵢ = Pᵢⁿ⁻ⁱ, the polygon over [ua, 1]; the same triangle run from the right at
    /// τ = (ub − ua)/(1 − ua) leaves the polygon over [ua, ub].
    #[inline]
    fn part(&self, ua: f64, ub: f64) -> [DVec4; N] {
        let n = self.n;
        let mut w = self.work();
        for m in (1..=n).rev() {
            Self::level(&mut w, m, ua);
        }
        let tau = if ua < 1.0 {
            (ub - ua) / (1.0 - ua)
        } else {
            1.0
        };
        for j in 1..=n {
            for i in (j..=n).rev() {
                w[i] = w[i - 1] * (1.0 - tau) + w[i] * tau;
            }
        }
        w
    }

    /// The bound of the chord a–b from the homogeneous control points `w` of the piece over its
    /// range (docs/walk.md, "Any degree"): the smaller of their largest distance to the segment
    /// and the line bound with the hull's overhang; infinite where a weight is ≤ 0 (no hull
    /// property).
    #[inline]
    fn hull_distance(w: &[DVec4], a: DVec3, b: DVec3) -> f64 {
        let n = w.len() - 1;
        let e = b - a;
        let e2 = e.length_squared();
        if e2.is_nan() || e2 <= 0.0 {
            // An empty chord: the distance to its point.
            let mut worst = 0.0f64;
            for h in w {
                if h.w <= 0.0 || h.w.is_nan() {
                    return f64::INFINITY;
                }
                worst = worst.max((project(*h) - a).length());
            }
            return worst;
        }
        let inv_e2 = 1.0 / e2;
        let nn = (n * (n - 1)) as f64;
        // Squared lengths, one square root each at the end: the distance to the segment, the
        // line bound's largest term, how far a projection goes beyond an end (times |e|).
        let (mut segment2, mut line2, mut ends, mut beyond) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
        let mut w_min = f64::INFINITY;
        for (i, h) in w.iter().enumerate() {
            if h.w <= 0.0 || h.w.is_nan() {
                return f64::INFINITY;
            }
            w_min = w_min.min(h.w);
            let q = project(*h) - a;
            let along = q.dot(e);
            let r = q - e * (along * inv_e2);
            let r2 = r.dot(r);
            let past = (along - e2).max(-along).max(0.0);
            segment2 = segment2.max(r2 + past * past * inv_e2);
            beyond = beyond.max(past);
            if i == 0 || i == n {
                ends += r2.sqrt();
            } else {
                let f = nn / (i * (n - i)) as f64 * h.w;
                line2 = line2.max(f * f * r2);
            }
        }
        // The line bound and the overhang (docs/walk.md), where smaller than the distance to the
        // segment (and a number).
        let segment = segment2.sqrt();
        let l = ends + 0.25 * line2.sqrt() / w_min;
        let o = beyond * inv_e2.sqrt();
        let tight = (l * l + o * o).sqrt();
        if tight < segment {
            tight
        } else {
            segment
        }
    }
}

impl<const N: usize> Form for Hull<N> {
    type V = DVec3;
    /// No curvature guess: the density's step itself.
    const DENSITY_CAP: f64 = 1.0;

    #[inline]
    fn at(&self, u: f64) -> WalkPoint<DVec3> {
        let mut w = self.work();
        for m in (1..=self.n).rev() {
            Self::level(&mut w, m, u);
        }
        WalkPoint {
            u,
            x: project(w[0]),
            d: DVec3::ZERO,
        }
    }

    fn bound(&self, a: &WalkPoint<DVec3>, b: &WalkPoint<DVec3>) -> f64 {
        let w = self.part(a.u, b.u);
        Self::hull_distance(&w[..=self.n], a.x, b.x)
    }

    /// The point at ub is the last control point of the part over [a.u, ub]: one set of
    /// triangles gives both.
    #[inline]
    fn chord(&self, a: &WalkPoint<DVec3>, ub: f64) -> (WalkPoint<DVec3>, f64) {
        let w = self.part(a.u, ub);
        let b = WalkPoint {
            u: ub,
            x: project(w[self.n]),
            d: DVec3::ZERO,
        };
        let bound = Self::hull_distance(&w[..=self.n], a.x, b.x);
        (b, bound)
    }

    /// No guess: the rest of the piece, and the walk rescales from the bound. On random pieces
    /// of degrees 5–7 a curvature guess (from the jet, two triangles per chord) cost more than
    /// the tries it saved (BENCHMARKS.md, "Measured design choices").
    #[inline]
    fn curvature_step(&self, _u: f64, _limit: f64) -> f64 {
        1.0
    }

    #[inline]
    fn point(x: &DVec3) -> DVec3 {
        *x
    }
}

/// max over r ∈ [0, 1] of (1 − r²)(A + B·r)/4: the largest of s(1 − s)·(A + B·|1 − 2s|), at
/// r = (√(A² + 3B²) − A)/(3B) (docs/walk.md, "Cubics").
#[inline]
pub(crate) fn cubic_peak(a: f64, b: f64) -> f64 {
    cubic_peak_over(a, b, 1.0)
}

/// [`cubic_peak`]`(a, b) / c` for c > 0, with one division. With q = √(A² + 3B²) and
/// S = q + A, the peak's r is (q − A)/(3B) = B/S (no cancellation, no division by B), so
/// 1 − r² = (S² − B²)/S² and A + B·r = (A·S + B²)/S; both numerators are multiples of
/// K = A² + B² + A·q (S² − B² = 2K, A·S + B² = K), and the peak is K²/(2S³). 0 when A = B = 0.
#[inline]
pub(crate) fn cubic_peak_over(a: f64, b: f64, c: f64) -> f64 {
    let (a2, b2) = (a * a, b * b);
    let q = (a2 + 3.0 * b2).sqrt();
    let s = q + a;
    let k = a2 + b2 + a * q;
    let den = 2.0 * s * s * s * c;
    if den > 0.0 {
        k * k / den
    } else {
        0.0
    }
}

/// The factor by which a try of length `h` and √(bound ÷ tol′) `root` rescales the next length:
/// (T/ratio)^(1/2) = √T/root, or, after a try of length h₀ and root s₀ of the same chord, the
/// secant through (h₀, s₀) and (h, root) to √T, 1 + (√T − s)(h − h₀)/(h(s − s₀)) (docs/walk.md,
/// "The walk"): one square root per try (the root, kept for the next try and the density) and
/// two divisions. Infinite or NaN ratios give 0 or NaN, which the walk shrinks by the most.
fn rescaling(root: f64, h: f64, last: Option<(f64, f64)>) -> f64 {
    let f = WALK_TARGET.sqrt() / root;
    match last {
        Some((h0, s0)) if s0 > 0.0 && root > 0.0 && h0 != h => {
            let g = 1.0 + (WALK_TARGET.sqrt() - root) * (h - h0) / (h * (root - s0));
            if g > 0.0 && root != s0 {
                g
            } else {
                f
            }
        }
        _ => f,
    }
}

/// Place the chords of one piece with the walk (docs/walk.md): `emit` gets the end of each chord,
/// the last one at u = 1. `None` when the walk gives way to the uniform steps (more than
/// `max_chords` chords, or a chord shorter than [`WALK_MIN_STEP`]); `emit` may have been called.
#[cfg(test)]
pub(crate) fn walk<F: Form>(
    curve: &F,
    limit: f64,
    max_chords: u32,
    mut emit: impl FnMut(&WalkPoint<F::V>),
) -> Option<u32> {
    let mut w = Walker::new(curve, limit, max_chords);
    loop {
        match w.advance() {
            Advance::Tried => {}
            Advance::Chord(b) => emit(&b),
            Advance::Done(chords) => return Some(chords),
            Advance::GiveUp => return None,
        }
    }
}

/// What one try of a [`Walker`] did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Advance<V> {
    /// A chord length was tried and the chord is not placed yet.
    Tried,
    /// A chord was placed; its end.
    Chord(WalkPoint<V>),
    /// The piece is done, with this many chords (the last [`Advance::Chord`] was at u = 1).
    Done(u32),
    /// The walk gives way to the uniform steps.
    GiveUp,
}

/// The walk of one piece as a state machine, one try per [`Walker::propose`] and
/// [`Walker::decide`]: the same chords as a loop, but several walkers can take turns, so that a
/// core overlaps their independent chains of square roots and divisions.
#[derive(Clone, Debug)]
pub(crate) struct Walker<F: Form> {
    curve: F,
    limit: f64,
    inv_limit: f64,
    max_chords: u32,
    /// The chord's start.
    a: WalkPoint<F::V>,
    /// The next length to try.
    step: f64,
    /// √(bound ÷ tol′) per unit of parameter of the last chord: the chord density, which the
    /// next chord's first try extrapolates linearly.
    density: f64,
    chords: u32,
    /// The longest passing try of this chord, with √ratio.
    best: Option<(WalkPoint<F::V>, f64)>,
    /// The last try's length and √ratio.
    last: Option<(f64, f64)>,
    tries: u32,
    done: bool,
    /// The try made by [`Walker::propose`]: the end's parameter, the end and the bound.
    trial: (f64, WalkPoint<F::V>, f64),
}

impl<F: Form> Walker<F> {
    /// A walker at u = 0, with its first length to try: the curvature's step at the middle of
    /// the curvature's own step at 0.
    pub(crate) fn new(curve: &F, limit: f64, max_chords: u32) -> Walker<F> {
        let guess = curve.curvature_step(0.0, limit);
        let step = curve.curvature_step(0.5 * guess.min(1.0), limit).min(1.0);
        let a = curve.at(0.0);
        Walker {
            curve: *curve,
            limit,
            inv_limit: 1.0 / limit,
            max_chords,
            a,
            step,
            density: -1.0,
            chords: 0,
            best: None,
            last: None,
            tries: 0,
            done: false,
            trial: (0.0, a, 0.0),
        }
    }

    /// One try (the drivers make it in two halves, [`Walker::propose`] and [`Walker::decide`]).
    #[cfg(test)]
    pub(crate) fn advance(&mut self) -> Advance<F::V> {
        self.propose();
        self.decide()
    }

    /// The arithmetic of one try: the chord of the next length to try and its bound, kept for
    /// [`Walker::decide`]. Several walkers' proposals made before any of them decides overlap
    /// on one core: no walker's branches on its bound stand between them.
    #[inline]
    pub(crate) fn propose(&mut self) {
        if !self.done {
            let ub = (self.a.u + self.step).min(1.0);
            let (b, bound) = self.curve.chord(&self.a, ub);
            self.trial = (ub, b, bound);
        }
    }

    /// The rest of the try proposed last: place the chord or choose the next length.
    #[inline]
    pub(crate) fn decide(&mut self) -> Advance<F::V> {
        if self.done {
            return Advance::Done(self.chords);
        }
        let (curve, a) = (&self.curve, self.a);
        let (ub, b, bound) = self.trial;
        let ratio = bound * self.inv_limit;
        let h = ub - a.u;
        // The factor of the next length: (T/ratio)^(1/2) for a chord's first rescaling (the
        // bound grows like Δ²), then the secant through the last two tries' √ratio against the
        // length. Only a rescaling takes it.
        let root = ratio.sqrt();
        let last = self.last.replace((h, root));
        let rescale = || rescaling(root, h, last);
        let placed = if ratio <= 1.0 {
            self.best = Some((b, root));
            if ub >= 1.0 || ratio >= F::LOW || self.tries >= WALK_TRIES {
                true
            } else {
                self.step = h * rescale().min(4.0);
                false
            }
        } else if self.best.is_some() {
            true
        } else {
            // Infinite or NaN ratios shrink by the most.
            let f = rescale();
            self.step = h * if f >= 1.0 / 16.0 {
                f.min(0.9)
            } else {
                1.0 / 16.0
            };
            if self.step < WALK_MIN_STEP {
                return Advance::GiveUp;
            }
            false
        };
        if !placed {
            self.tries += 1;
            return Advance::Tried;
        }
        let Some((b, root)) = self.best.take() else {
            return Advance::GiveUp;
        };
        self.chords += 1;
        if self.chords > self.max_chords {
            return Advance::GiveUp;
        }
        let mut step = b.u - a.u;
        let g = root / step;
        if self.density >= 0.0 {
            let predicted = (2.0 * g - self.density).clamp(0.5 * g, 2.0 * g);
            step = WALK_TARGET.sqrt() / predicted;
        }
        self.density = g;
        self.a = b;
        self.last = None;
        self.tries = 0;
        self.done = b.u >= 1.0;
        if self.done {
            return Advance::Chord(b);
        }
        // The next chord's first try: the step the curvature half a chord ahead (the one just
        // placed) asks for, capped at twice the extrapolated density's step (docs/walk.md). Not
        // at the middle of the curvature's own step: that guess would wait on another (10 %
        // slower in f64).
        self.step =
            (step * F::DENSITY_CAP).min(curve.curvature_step(b.u + 0.5 * (b.u - a.u), self.limit));
        Advance::Chord(b)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec3;

    /// Largest distance from the exact curve (dense samples) to the chord.
    fn measured<F: Form>(curve: &F, a: f64, b: f64) -> f64 {
        let p = |u: f64| F::point(&curve.at(u).x);
        let (pa, pb) = (p(a), p(b));
        (0..=2000)
            .map(|j| {
                let u = a + (b - a) * j as f64 / 2000.0;
                crate::hull::segment_distance_3d(pa, pb, p(u))
            })
            .fold(0.0, f64::max)
    }

    fn cubic(p: [[f64; 3]; 4]) -> Space {
        let x = p.map(DVec3::from_array);
        Poly([
            x[0],
            (x[1] - x[0]) * 3.0,
            (x[0] - x[1] * 2.0 + x[2]) * 3.0,
            x[3] - x[2] * 3.0 + x[1] * 3.0 - x[0],
        ])
    }

    fn plane(c: Space) -> Plane {
        Poly(c.0.map(|v| v.truncate()))
    }

    #[test]
    fn the_peak_is_the_one_quadratic_error_for_a_pure_cubic_term() {
        // A = 0: √3/36·|T| with B = |T|/2; B = 0: A/4; and the closed form is the maximum.
        let t = 5.0;
        assert!((cubic_peak(0.0, t / 2.0) - 3f64.sqrt() / 36.0 * t).abs() < 1e-15);
        assert_eq!(cubic_peak(2.0, 0.0), 0.5);
        for (a, b) in [(1.0, 1.0), (0.1, 3.0), (4.0, 0.2)] {
            let dense = (0..=100_000)
                .map(|j| {
                    let r = j as f64 / 100_000.0;
                    (1.0 - r * r) * (a + b * r) / 4.0
                })
                .fold(0.0, f64::max);
            let p = cubic_peak(a, b);
            assert!(p >= dense && p - dense < 1e-9, "{a} {b}: {p} vs {dense}");
        }
    }

    #[test]
    fn the_parabola_bound_is_exact_without_overhang() {
        // A parabola's chord deviation: the bound equals the dense measurement.
        let c = cubic([
            [0.0, 0.0, 0.0],
            [1.0, 2.0, 0.0],
            [2.0, 2.0, 0.0],
            [3.0, 0.0, 0.0],
        ]);
        // Degree-elevated quadratic (0,0), (1.5, 3), (3, 0): a₃ = 0.
        assert!(c.0[3].length() < 1e-12);
        for (ua, ub) in [(0.0, 1.0), (0.1, 0.4), (0.3, 0.9)] {
            let b = c.bound(&c.at(ua), &c.at(ub));
            let m = measured(&c, ua, ub);
            assert!(
                (b - m).abs() <= 1e-6 * m.max(1e-12),
                "{ua}..{ub}: {b} vs {m}"
            );
        }
    }

    #[test]
    fn bounds_hold_on_hard_cubics_and_conics() {
        let cubics = [
            // Cusp, loop, inflection, collinear with a turn-back, coincident points.
            [
                [0.0, 0.0, 0.0],
                [1.0, 1.0, 0.0],
                [0.0, 1.0, 0.0],
                [1.0, 0.0, 0.0],
            ],
            [
                [0.0, 0.0, 0.0],
                [2.0, 2.0, 0.0],
                [-1.0, 2.0, 0.0],
                [1.0, 0.0, 0.0],
            ],
            [
                [0.0, 0.0, 0.0],
                [1.0, 1.0, 0.0],
                [2.0, -1.0, 0.0],
                [3.0, 0.0, 0.0],
            ],
            [
                [0.0, 0.0, 0.0],
                [3.0, 0.0, 0.0],
                [-1.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
            ],
            [
                [0.0, 0.0, 0.0],
                [0.0, 0.0, 0.0],
                [1.0, 1.0, 0.0],
                [1.0, 1.0, 0.0],
            ],
            [
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 1.0],
                [0.0, 1.0, -1.0],
                [1.0, 1.0, 0.0],
            ],
        ];
        fn check<F: Form + std::fmt::Debug>(c: &F) -> usize {
            let mut checked = 0;
            for (ua, ub) in [
                (0.0, 1.0),
                (0.0, 0.5),
                (0.45, 0.55),
                (0.2, 0.9),
                (0.49, 0.51),
            ] {
                let b = c.bound(&c.at(ua), &c.at(ub));
                let m = measured(c, ua, ub);
                assert!(
                    m <= b * (1.0 + 1e-9) + 1e-12,
                    "{c:?} {ua}..{ub}: measured {m} > bound {b}"
                );
                checked += 1;
            }
            checked
        }
        let mut checked = 0;
        for p in &cubics {
            let c = cubic(*p);
            checked += check(&c);
            if c.0.iter().all(|v| v.z == 0.0) {
                checked += check(&plane(c));
            }
        }
        for w in [1e-3, 0.1, 0.7, 1.0, 3.0, 1e3] {
            checked += check(&conic(w));
        }
        assert_eq!(checked, 5 * (6 + 5 + 6));
    }

    /// The conic from (0, 0) to (1, 0) with middle point (1, 1) and middle weight w.
    fn conic(w: f64) -> Conic {
        let h = [
            DVec4::new(0.0, 0.0, 0.0, 1.0),
            DVec4::new(w, w, 0.0, w),
            DVec4::new(1.0, 0.0, 0.0, 1.0),
        ];
        Conic([h[0], (h[1] - h[0]) * 2.0, h[0] - h[1] * 2.0 + h[2]])
    }

    #[test]
    fn overhangs_are_the_exact_excursions_beyond_the_ends() {
        // Dense maxima of the projections beyond [0, e²] against the closed forms.
        let mut state = 3u64;
        let mut range = |a: f64, b: f64| {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            a + (b - a) * (state >> 11) as f64 / (1u64 << 53) as f64
        };
        for _ in 0..2000 {
            let (p1, p2, e2) = (range(-3.0, 4.0), range(-3.0, 4.0), range(0.1, 2.0));
            let omega = (range(-3.0, 3.0) * std::f64::consts::LN_10).exp();
            let (mut cubic, mut conic) = (0.0f64, 0.0f64);
            for j in 0..=4000 {
                let s = j as f64 / 4000.0;
                let r = 1.0 - s;
                let v = 3.0 * s * r * r * p1 + 3.0 * s * s * r * p2 + s * s * s * e2;
                cubic = cubic.max(v - e2).max(-v);
                let w = r * r + 2.0 * omega * s * r + s * s;
                let v = (2.0 * omega * s * r * p1 + s * s * e2) / w;
                conic = conic.max(v - e2).max(-v);
            }
            let c = cubic_overhang(p1, p2, e2);
            assert!(
                c >= cubic - 1e-12 && c <= cubic + 1e-6,
                "{p1} {p2} {e2}: {c} vs {cubic}"
            );
            let beyond = 2.0 * omega * (p1 - e2);
            let before = -2.0 * omega * p1;
            let k = conic_overhang(beyond, -(beyond + e2), omega).max(conic_overhang(
                before,
                -before - e2,
                omega,
            ));
            assert!(
                k >= conic - 1e-12 && k <= conic + 1e-6,
                "{p1} {e2} {omega}: {k} vs {conic}"
            );
        }
    }

    #[test]
    fn an_overhanging_flat_conic_gets_a_tight_bound() {
        // Middle point beyond the end on the chord's line, small ω: the arc barely overshoots,
        // where the middle point's distance (the old bound) is 11.
        let w = 0.01;
        let h = [
            DVec4::new(0.0, 0.0, 0.0, 1.0),
            DVec4::new(12.0 * w, 0.1 * w, 0.0, w),
            DVec4::new(1.0, 0.0, 0.0, 1.0),
        ];
        let c = Conic([h[0], (h[1] - h[0]) * 2.0, h[0] - h[1] * 2.0 + h[2]]);
        let b = c.bound(&c.at(0.0), &c.at(1.0));
        let m = measured(&c, 0.0, 1.0);
        assert!(m <= b && b <= 1.5 * m, "bound {b}, measured {m}");
    }

    #[test]
    fn the_conic_curvature_step_is_that_of_the_projected_curve() {
        // κ⊥ of x = X/w from central differences of the projected points.
        let limit = 1e-3;
        for w in [0.05, 0.7, 1.0, 20.0] {
            let c = conic(w);
            for u in [0.1, 0.5, 0.83] {
                let x = |u: f64| Conic::point(&c.at(u).x);
                let h = 1e-4;
                let d1 = (x(u + h) - x(u - h)) / (2.0 * h);
                let d2 = (x(u + h) - x(u) * 2.0 + x(u - h)) / (h * h);
                let k = d2.cross(d1).length() / d1.length();
                let expected = (8.0 * WALK_TARGET * limit / k).sqrt();
                let step = c.curvature_step(u, limit);
                assert!(
                    (step - expected).abs() <= 1e-4 * expected,
                    "w {w} u {u}: {step} vs {expected}"
                );
            }
        }
    }

    #[test]
    fn the_plane_and_space_forms_walk_alike() {
        let c = cubic([
            [0.0, 0.0, 0.0],
            [3.0, 5.0, 0.0],
            [-2.0, 5.0, 0.0],
            [1.0, 0.1, 0.0],
        ]);
        let (mut a, mut b) = (Vec::new(), Vec::new());
        let na = walk(&c, 1e-3, 10_000, |p| a.push((p.u, p.x.truncate())));
        let nb = walk(&plane(c), 1e-3, 10_000, |p| b.push((p.u, p.x)));
        assert_eq!(na, nb);
        assert!(a.len() > 10);
        assert_eq!(a, b);
    }

    #[test]
    fn hull_bounds_hold_and_are_tight_on_short_chords_at_every_degree() {
        use crate::validate::random::{random_segments, RandomSpec};
        let segs = random_segments(&RandomSpec {
            count: 120,
            seed: 9,
            min_degree: 4,
            max_degree: 31,
            rational: 0.5,
            three_d: 0.4,
            intervals: false,
            ..Default::default()
        });
        let mut rng = 0x2545_f491_4f6c_dd1du64;
        let mut unit = move || {
            rng ^= rng << 13;
            rng ^= rng >> 7;
            rng ^= rng << 17;
            (rng >> 11) as f64 / (1u64 << 53) as f64
        };
        for (i, seg) in segs.iter().enumerate() {
            let hom = seg.homogeneous();
            let (small, large) = (
                Hull::<SMALL_HULL_POINTS>::new(&hom),
                Hull::<HULL_POINTS>::new(&hom),
            );
            for _ in 0..20 {
                let ua = unit();
                let len = if unit() < 0.5 { 0.01 } else { unit() };
                let ub = (ua + len).min(1.0);
                let (a, b) = (large.at(ua), large.at(ub));
                let bound = large.bound(&a, &b);
                let (b2, chord) = large.chord(&a, ub);
                // The chord's end from the part's last control point is the point at ub.
                assert!((b2.x - b.x).length() <= 1e-9 * (1.0 + b.x.length()), "{i}");
                assert!((chord - bound).abs() <= 1e-9 * (1.0 + bound), "{i}");
                if hom.len() <= SMALL_HULL_POINTS {
                    assert_eq!(small.bound(&small.at(ua), &small.at(ub)), bound, "{i}");
                }
                let m = measured(&large, ua, ub);
                assert!(
                    bound >= m * (1.0 - 1e-9),
                    "segment {i} [{ua}, {ub}]: {bound} < {m}"
                );
                // Short chords: nearly a parabola, whose line bound is its deviation.
                if ub - ua <= 0.01 && m > 1e-9 * (1.0 + a.x.length()) {
                    assert!(
                        bound <= 1.25 * m,
                        "segment {i} [{ua}, {ub}]: {bound} vs {m}"
                    );
                }
            }
            // The walk certifies every chord.
            let limit = 0.25;
            let mut ends = vec![0.0];
            let chords = walk(&large, limit, 100_000, |p| ends.push(p.u));
            assert_eq!(chords, Some(ends.len() as u32 - 1), "segment {i} walks");
            for w in ends.windows(2) {
                let d = measured(&large, w[0], w[1]);
                assert!(d <= limit, "segment {i} [{}, {}]: {d}", w[0], w[1]);
            }
        }
    }

    #[test]
    fn the_walk_certifies_every_chord() {
        let c = cubic([
            [0.0, 0.0, 0.0],
            [300.0, 500.0, 0.0],
            [-200.0, 500.0, 0.0],
            [100.0, 0.0, 0.0],
        ]);
        let limit = 0.25;
        let mut ends = vec![0.0];
        let n = walk(&c, limit, 10_000, |p| ends.push(p.u)).unwrap();
        assert_eq!(n as usize, ends.len() - 1);
        assert_eq!(*ends.last().unwrap(), 1.0);
        let worst = ends
            .windows(2)
            .map(|w| measured(&c, w[0], w[1]))
            .fold(0.0, f64::max);
        assert!(worst <= limit, "{worst}");
        // Near-greedy: the chords use most of the tolerance.
        assert!(worst >= 0.8 * limit, "{worst}");
    }
}
