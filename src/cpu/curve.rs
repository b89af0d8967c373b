//! Polynomial and rational Bézier curves of any degree n ≥ 1, in 2D or 3D, over any parameter
//! interval [t0, t1] (textbook §2.2, eq. 2.3).

use super::bernstein as bz;
use crate::error::Num;
use crate::error::{Error, Result};
use glam::{DVec2, DVec3, DVec4};

/// The highest degree any part of casteljau accepts (the GPU kernels hold 32 control points).
pub const MAX_DEGREE: usize = 31;

/// Number of spatial dimensions of a curve.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Dim {
    /// Planar curve; the z coordinate of every point is 0.
    Two,
    /// Space curve (textbook §2.8).
    Three,
}

impl Dim {
    /// 2 or 3.
    pub fn count(self) -> usize {
        match self {
            Dim::Two => 2,
            Dim::Three => 3,
        }
    }
}

/// What every curve kind offers; generic algorithms (distance, continuity, arc length, bounding
/// boxes) are written against it.
pub trait Curve {
    /// Spatial dimension.
    fn dim(&self) -> Dim;
    /// Polynomial degree n (number of control points − 1).
    fn degree(&self) -> usize;
    /// Parameter interval [t0, t1].
    fn interval(&self) -> (f64, f64);
    /// Point at t (any real t; outside [t0, t1] it extrapolates).
    fn eval(&self, t: f64) -> DVec3;
    /// k-th derivative with respect to t at t (k = 0 is the point).
    fn deriv_at(&self, t: f64, k: usize) -> DVec3;
    /// Control points (Cartesian).
    fn control_points(&self) -> Vec<DVec3>;
    /// Points whose convex hull contains the curve piece over [a, b] ⊆ [t0, t1], or `None` when the
    /// hull property does not hold for that piece (rational pieces with weights of mixed sign).
    fn hull_of_piece(&self, a: f64, b: f64) -> Option<Vec<DVec3>>;

    /// Curvature κ(t) = |P′ × P″| / |P′|³ (textbook §2.9.3); 0 where P′ = 0.
    fn curvature(&self, t: f64) -> f64 {
        let d1 = self.deriv_at(t, 1);
        let d2 = self.deriv_at(t, 2);
        let l = d1.length();
        if l == 0.0 {
            return 0.0;
        }
        d1.cross(d2).length() / (l * l * l)
    }

    /// Signed curvature of a planar curve, (x′y″ − y′x″)/|P′|³: positive where it turns left.
    fn signed_curvature(&self, t: f64) -> f64 {
        let d1 = self.deriv_at(t, 1);
        let d2 = self.deriv_at(t, 2);
        let l = d1.truncate().length();
        if l == 0.0 {
            return 0.0;
        }
        (d1.x * d2.y - d1.y * d2.x) / (l * l * l)
    }
}

fn check_interval(t0: f64, t1: f64) -> Result<()> {
    if t0.is_finite() && t1.is_finite() && t0 < t1 {
        Ok(())
    } else {
        Err(Error::BadInterval { t0, t1 })
    }
}

fn check_points(points: &[DVec3], dim: Dim) -> Result<()> {
    if points.len() < 2 {
        return Err(Error::TooFewPoints { got: points.len() });
    }
    for (index, p) in points.iter().enumerate() {
        for value in p.to_array() {
            if !value.is_finite() {
                return Err(Error::NonFiniteCoordinate { index, value });
            }
        }
        if dim == Dim::Two && p.z != 0.0 {
            return Err(Error::DimensionMismatch {
                index,
                got: 3,
                expected: 2,
            });
        }
    }
    Ok(())
}

/// Parse coordinate lists (each `[x, y]` or `[x, y, z]`, one dimension for all) into points.
pub fn points_from_coords(coords: &[Vec<f64>]) -> Result<(Vec<DVec3>, Dim)> {
    let expected = coords.first().map_or(2, Vec::len);
    let dim = match expected {
        2 => Dim::Two,
        3 => Dim::Three,
        got => {
            return Err(Error::DimensionMismatch {
                index: 0,
                got,
                expected: 2,
            })
        }
    };
    let mut points = Vec::with_capacity(coords.len());
    for (index, c) in coords.iter().enumerate() {
        if c.len() != expected {
            return Err(Error::DimensionMismatch {
                index,
                got: c.len(),
                expected,
            });
        }
        points.push(DVec3::new(
            c[0],
            c[1],
            if expected == 3 { c[2] } else { 0.0 },
        ));
    }
    Ok((points, dim))
}

/// A polynomial Bézier curve P(t) = Σ Bᵢⁿ(u) Pᵢ, u = (t − t0)/(t1 − t0) (textbook eqs. 2.2–2.3).
#[derive(Clone, Debug, PartialEq)]
pub struct BezierCurve {
    points: Vec<DVec3>,
    dim: Dim,
    t0: f64,
    t1: f64,
}

impl BezierCurve {
    /// A curve from control points over [0, 1]. Errors: fewer than 2 points, non-finite
    /// coordinates, a 2D curve with a non-zero z.
    pub fn new(points: Vec<DVec3>, dim: Dim) -> Result<Self> {
        Self::with_interval_from(points, dim, 0.0, 1.0)
    }

    /// A planar curve from 2D points over [0, 1].
    pub fn new_2d(points: &[DVec2]) -> Result<Self> {
        Self::new(points.iter().map(|p| p.extend(0.0)).collect(), Dim::Two)
    }

    /// A space curve from 3D points over [0, 1].
    pub fn new_3d(points: &[DVec3]) -> Result<Self> {
        Self::new(points.to_vec(), Dim::Three)
    }

    /// A curve over [t0, t1]; also rejects t0 ≥ t1 and non-finite ends.
    pub fn with_interval_from(points: Vec<DVec3>, dim: Dim, t0: f64, t1: f64) -> Result<Self> {
        check_points(&points, dim)?;
        check_interval(t0, t1)?;
        Ok(Self {
            points,
            dim,
            t0,
            t1,
        })
    }

    /// Control points P₀ … Pₙ.
    pub fn points(&self) -> &[DVec3] {
        &self.points
    }

    fn u(&self, t: f64) -> f64 {
        (t - self.t0) / (self.t1 - self.t0)
    }

    fn build(&self, points: Vec<DVec3>, t0: f64, t1: f64) -> Self {
        Self {
            points,
            dim: self.dim,
            t0,
            t1,
        }
    }

    /// Point by de Casteljau (textbook §2.3).
    pub fn eval_de_casteljau(&self, t: f64) -> DVec3 {
        bz::de_casteljau(&self.points, self.u(t))
    }

    /// Point by the stable nested Horner form (see [`bz::horner`]).
    pub fn eval_horner(&self, t: f64) -> DVec3 {
        bz::horner(&self.points, self.u(t))
    }

    /// Points at `steps + 1` uniform parameters t0 + i(t1 − t0)/steps by forward differencing,
    /// re-anchored every `chunk` steps (`usize::MAX` for classic forward differencing).
    pub fn eval_forward(&self, steps: usize, chunk: usize) -> Vec<DVec3> {
        bz::forward_differences_chunked(&self.points, steps, chunk)
    }

    /// The same control points over a new interval [s0, s1]: Q(s) = P(t(s)) with the linear map
    /// t = (t0 s1 − s0 t1)/(s1 − s0) + (t1 − t0)/(s1 − s0)·s (textbook §2.12).
    pub fn with_interval(&self, s0: f64, s1: f64) -> Result<Self> {
        check_interval(s0, s1)?;
        Ok(self.build(self.points.clone(), s0, s1))
    }

    /// Split at t (any real t ≠ t0, t1): the pieces over [t0, t] and [t, t1], each interval sorted
    /// (for t > t1 the second is [t1, t]; for t < t0 the first is [t, t0]). de Casteljau
    /// subdivision, textbook §2.3 and Fig. 2.8.
    pub fn split(&self, t: f64) -> Result<(Self, Self)> {
        let (t0, t1) = (self.t0, self.t1);
        Ok((
            self.subsegment(t0.min(t), t0.max(t))?,
            self.subsegment(t.min(t1), t.max(t1))?,
        ))
    }

    /// The same polynomial restricted to [a, b] (any finite a < b), by blossoming.
    pub fn subsegment(&self, a: f64, b: f64) -> Result<Self> {
        check_interval(a, b)?;
        Ok(self.build(bz::subsegment(&self.points, self.u(a), self.u(b)), a, b))
    }

    /// Degree elevation by one (textbook §2.4, eq. 2.8); the curve is unchanged.
    pub fn elevate(&self) -> Self {
        self.build(bz::elevate(&self.points), self.t0, self.t1)
    }

    /// Degree elevation k times.
    pub fn elevate_by(&self, k: usize) -> Self {
        (0..k).fold(self.clone(), |c, _| c.elevate())
    }

    /// Hodograph (textbook §2.7): Dᵢ = n/(t1 − t0)·(Pᵢ₊₁ − Pᵢ), degree n − 1, same interval.
    /// The derivative of a line is constant and is returned as a degree-1 curve with equal points.
    pub fn deriv(&self) -> Self {
        let s = 1.0 / (self.t1 - self.t0);
        let mut d: Vec<DVec3> = bz::hodograph(&self.points)
            .into_iter()
            .map(|v| v * s)
            .collect();
        if d.len() == 1 {
            d.push(d[0]);
        }
        self.build(d, self.t0, self.t1)
    }

    /// k-th derivative curve (k hodographs).
    pub fn deriv_n(&self, k: usize) -> Self {
        (0..k).fold(self.clone(), |c, _| c.deriv())
    }

    /// Reverse the direction: points in reverse order, same interval.
    pub fn reverse(&self) -> Self {
        let mut p = self.points.clone();
        p.reverse();
        self.build(p, self.t0, self.t1)
    }

    /// The same curve as a rational one with all weights 1.
    pub fn to_rational(&self) -> RationalBezier {
        RationalBezier {
            hom: self.points.iter().map(|p| p.extend(1.0)).collect(),
            dim: self.dim,
            t0: self.t0,
            t1: self.t1,
        }
    }

    /// Tight axis-aligned bounding box (min, max): endpoints and the roots of each coordinate of
    /// the hodograph (textbook §2.7).
    pub fn bounding_box(&self) -> (DVec3, DVec3) {
        let mut params = vec![self.t0, self.t1];
        let d = bz::hodograph(&self.points);
        for axis in 0..self.dim.count() {
            let c: Vec<f64> = d.iter().map(|v| v[axis]).collect();
            params.extend(
                bz::roots(&c)
                    .into_iter()
                    .map(|u| self.t0 + u * (self.t1 - self.t0)),
            );
        }
        bbox_of(params.into_iter().map(|t| self.eval(t)))
    }
}

fn bbox_of(points: impl Iterator<Item = DVec3>) -> (DVec3, DVec3) {
    points.fold(
        (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
        |(lo, hi), p| (lo.min(p), hi.max(p)),
    )
}

impl Curve for BezierCurve {
    fn dim(&self) -> Dim {
        self.dim
    }
    fn degree(&self) -> usize {
        self.points.len() - 1
    }
    fn interval(&self) -> (f64, f64) {
        (self.t0, self.t1)
    }
    fn eval(&self, t: f64) -> DVec3 {
        self.eval_de_casteljau(t)
    }
    fn deriv_at(&self, t: f64, k: usize) -> DVec3 {
        bz::derivative_at(&self.points, self.u(t), k) / (self.t1 - self.t0).powi(k as i32)
    }
    fn control_points(&self) -> Vec<DVec3> {
        self.points.clone()
    }
    fn hull_of_piece(&self, a: f64, b: f64) -> Option<Vec<DVec3>> {
        Some(bz::subsegment(&self.points, self.u(a), self.u(b)))
    }
}

/// A rational Bézier curve Σ wᵢBᵢⁿ(u)Pᵢ / Σ wᵢBᵢⁿ(u) (textbook §2.9), stored in homogeneous form
/// (wᵢxᵢ, wᵢyᵢ, wᵢzᵢ, wᵢ) so that de Casteljau, subdivision and elevation act on a polynomial
/// curve in one more dimension (§2.9.1).
#[derive(Clone, Debug, PartialEq)]
pub struct RationalBezier {
    hom: Vec<DVec4>,
    dim: Dim,
    t0: f64,
    t1: f64,
}

impl RationalBezier {
    /// A rational curve over [0, 1]. Errors: see [`RationalBezier::with_interval_from`].
    pub fn new(points: Vec<DVec3>, weights: Vec<f64>, dim: Dim) -> Result<Self> {
        Self::with_interval_from(points, weights, dim, 0.0, 1.0)
    }

    /// A planar rational curve over [0, 1].
    pub fn new_2d(points: &[DVec2], weights: &[f64]) -> Result<Self> {
        Self::new(
            points.iter().map(|p| p.extend(0.0)).collect(),
            weights.to_vec(),
            Dim::Two,
        )
    }

    /// A rational space curve over [0, 1].
    pub fn new_3d(points: &[DVec3], weights: &[f64]) -> Result<Self> {
        Self::new(points.to_vec(), weights.to_vec(), Dim::Three)
    }

    /// A rational curve over [t0, t1]. Rejects what [`BezierCurve`] rejects, a weight count that
    /// differs from the point count, non-finite weights, and a denominator w(t) = Σ wᵢBᵢⁿ(u) with a
    /// root on [t0, t1] (the error gives the parameter). Weights of mixed sign are accepted when
    /// w keeps its sign (textbook §2.12, negative weights).
    pub fn with_interval_from(
        points: Vec<DVec3>,
        weights: Vec<f64>,
        dim: Dim,
        t0: f64,
        t1: f64,
    ) -> Result<Self> {
        check_points(&points, dim)?;
        if weights.len() != points.len() {
            return Err(Error::WeightCount {
                weights: weights.len(),
                points: points.len(),
            });
        }
        for (index, &value) in weights.iter().enumerate() {
            if !value.is_finite() {
                return Err(Error::NonFiniteWeight { index, value });
            }
        }
        check_interval(t0, t1)?;
        let hom = points
            .iter()
            .zip(&weights)
            .map(|(p, &w)| (*p * w).extend(w))
            .collect();
        Self::from_homogeneous(hom, dim, t0, t1)
    }

    /// A rational curve from homogeneous control points (wx, wy, wz, w); checks the denominator.
    pub fn from_homogeneous(hom: Vec<DVec4>, dim: Dim, t0: f64, t1: f64) -> Result<Self> {
        check_interval(t0, t1)?;
        if hom.len() < 2 {
            return Err(Error::TooFewPoints { got: hom.len() });
        }
        let w: Vec<f64> = hom.iter().map(|h| h.w).collect();
        // Zero (or subnormal) weights everywhere: w(t) ≡ 0, no point is defined.
        if w.iter().all(|x| x.abs() < f64::MIN_POSITIVE) {
            return Err(Error::ZeroDenominator);
        }
        let all_pos = w.iter().all(|&x| x > 0.0);
        let all_neg = w.iter().all(|&x| x < 0.0);
        if !all_pos && !all_neg {
            if let Some(&u) = bz::roots(&w).first() {
                return Err(Error::DenominatorRoot {
                    t: t0 + u * (t1 - t0),
                    t0,
                    t1,
                });
            }
        }
        for (index, h) in hom.iter().enumerate() {
            for value in h.to_array() {
                if !value.is_finite() {
                    return Err(Error::NonFiniteCoordinate { index, value });
                }
            }
        }
        Ok(Self { hom, dim, t0, t1 })
    }

    /// Homogeneous control points (wᵢPᵢ, wᵢ).
    pub fn homogeneous(&self) -> &[DVec4] {
        &self.hom
    }

    /// Weights wᵢ.
    pub fn weights(&self) -> Vec<f64> {
        self.hom.iter().map(|h| h.w).collect()
    }

    /// Cartesian control points Pᵢ = (wᵢPᵢ)/wᵢ. A sub-curve can have a zero weight (a point at
    /// infinity); its Pᵢ is then non-finite, and only [`RationalBezier::homogeneous`] is meaningful.
    pub fn points(&self) -> Vec<DVec3> {
        self.hom.iter().map(|h| h.truncate() / h.w).collect()
    }

    fn u(&self, t: f64) -> f64 {
        (t - self.t0) / (self.t1 - self.t0)
    }

    fn build(&self, hom: Vec<DVec4>, t0: f64, t1: f64) -> Self {
        Self {
            hom,
            dim: self.dim,
            t0,
            t1,
        }
    }

    /// Homogeneous point (X, Y, Z, W) at t by de Casteljau.
    pub fn eval_homogeneous(&self, t: f64) -> DVec4 {
        bz::de_casteljau(&self.hom, self.u(t))
    }

    /// Point by de Casteljau on the homogeneous form, then projection (textbook §2.9).
    pub fn eval_de_casteljau(&self, t: f64) -> DVec3 {
        project(self.eval_homogeneous(t))
    }

    /// Point by the nested Horner form on the homogeneous form.
    pub fn eval_horner(&self, t: f64) -> DVec3 {
        project(bz::horner(&self.hom, self.u(t)))
    }

    /// Points at `steps + 1` uniform parameters by forward differencing of the homogeneous form,
    /// re-anchored every `chunk` steps.
    pub fn eval_forward(&self, steps: usize, chunk: usize) -> Vec<DVec3> {
        bz::forward_differences_chunked(&self.hom, steps, chunk)
            .into_iter()
            .map(project)
            .collect()
    }

    /// Same control points and weights over a new interval (textbook §2.12).
    pub fn with_interval(&self, s0: f64, s1: f64) -> Result<Self> {
        check_interval(s0, s1)?;
        Ok(self.build(self.hom.clone(), s0, s1))
    }

    /// Split at t (see [`BezierCurve::split`]); pieces outside [t0, t1] are checked for a vanishing
    /// denominator.
    pub fn split(&self, t: f64) -> Result<(Self, Self)> {
        let (t0, t1) = (self.t0, self.t1);
        Ok((
            self.subsegment(t0.min(t), t0.max(t))?,
            self.subsegment(t.min(t1), t.max(t1))?,
        ))
    }

    /// The same curve restricted to [a, b] (homogeneous blossoming, §2.9.1).
    pub fn subsegment(&self, a: f64, b: f64) -> Result<Self> {
        check_interval(a, b)?;
        let hom = bz::subsegment(&self.hom, self.u(a), self.u(b));
        if a >= self.t0 && b <= self.t1 {
            // Inside the validated interval w keeps its sign: no check needed.
            Ok(self.build(hom, a, b))
        } else {
            Self::from_homogeneous(hom, self.dim, a, b)
        }
    }

    /// Degree elevation of the homogeneous form (textbook §2.9.1 with eq. 2.8).
    pub fn elevate(&self) -> Self {
        self.build(bz::elevate(&self.hom), self.t0, self.t1)
    }

    /// Degree elevation k times.
    pub fn elevate_by(&self, k: usize) -> Self {
        (0..k).fold(self.clone(), |c, _| c.elevate())
    }

    /// Reverse the direction.
    pub fn reverse(&self) -> Self {
        let mut h = self.hom.clone();
        h.reverse();
        self.build(h, self.t0, self.t1)
    }

    /// Rational-linear reparametrization t = bu/((1 − u) + bu) (textbook §2.12): weight i is
    /// scaled by bⁱ, the points stay, the curve's endpoints stay. b > 0 keeps the same arc with a
    /// new speed; b < 0 gives the complementary arc (t ∈ (−∞, 0] ∪ [1, ∞)), e.g. a quarter circle
    /// becomes the other three quarters. Errors when b is 0 or not finite, or when the new
    /// denominator vanishes on the interval.
    pub fn reparametrize_rational_linear(&self, b: f64) -> Result<Self> {
        if !b.is_finite() || b == 0.0 {
            return Err(Error::InvalidArgument {
                name: "b",
                reason: format!(
                    "rational-linear reparametrization needs finite b ≠ 0, got {}",
                    Num(b)
                ),
            });
        }
        let hom = self
            .hom
            .iter()
            .enumerate()
            .map(|(i, h)| *h * b.powi(i as i32))
            .collect();
        Self::from_homogeneous(hom, self.dim, self.t0, self.t1)
    }

    /// P′(t0) = (w₁/w₀)·n/(t1 − t0)·(P₁ − P₀) (textbook eq. 2.11; eq. 2.10 on [0, 1]).
    pub fn start_derivative(&self) -> DVec3 {
        let p = self.points();
        let w = self.weights();
        let n = self.degree() as f64;
        (p[1] - p[0]) * (w[1] / w[0] * n / (self.t1 - self.t0))
    }

    /// P″(t0) = n(n−1)/(t1−t0)²·(w₂/w₀)(P₂ − P₀) − 2n/(t1−t0)²·(w₁/w₀)·((n w₁ − w₀)/w₀)(P₁ − P₀)
    /// (textbook eq. 2.12). Needs degree ≥ 2; for a degree-1 curve P₂ is taken as P₁ with w₂ = 0
    /// (the elevated-free form of the same quotient-rule expression).
    pub fn start_second_derivative(&self) -> DVec3 {
        let p = self.points();
        let w = self.weights();
        let n = self.degree() as f64;
        let h2 = (self.t1 - self.t0).powi(2);
        let (p2, w2) = if p.len() > 2 {
            (p[2], w[2])
        } else {
            (p[1], 0.0)
        };
        (p2 - p[0]) * (n * (n - 1.0) / h2 * w2 / w[0])
            - (p[1] - p[0]) * (2.0 * n / h2 * w[1] / w[0] * (n * w[1] - w[0]) / w[0])
    }

    /// Endpoint curvature κ(t0) = (w₀w₂/w₁²)·((n − 1)/n)·h/a² (textbook eq. 2.13), a = |P₁ − P₀|,
    /// h the distance from P₂ to the line P₀P₁; independent of [t0, t1]. 0 for degree 1.
    pub fn start_curvature(&self) -> f64 {
        if self.degree() < 2 {
            return 0.0;
        }
        let p = self.points();
        let w = self.weights();
        let n = self.degree() as f64;
        let leg = p[1] - p[0];
        let a = leg.length();
        let h = leg.cross(p[2] - p[0]).length() / a;
        (w[0] * w[2] / (w[1] * w[1])) * ((n - 1.0) / n) * h / (a * a)
    }

    /// Curvature at any t by the textbook's recipe (§2.9.3): subdivide so that t is an endpoint,
    /// then apply eq. 2.13 to the piece that starts there.
    pub fn curvature_by_subdivision(&self, t: f64) -> Result<f64> {
        if t <= 0.5 * (self.t0 + self.t1) {
            Ok(self.subsegment(t, self.t1)?.start_curvature())
        } else {
            Ok(self.subsegment(self.t0, t)?.reverse().start_curvature())
        }
    }

    /// Tight bounding box: endpoints and roots of the numerators X′W − XW′ (degree 2n − 1 Bernstein
    /// products) of each coordinate's derivative.
    pub fn bounding_box(&self) -> (DVec3, DVec3) {
        let mut params = vec![self.t0, self.t1];
        let w: Vec<f64> = self.hom.iter().map(|h| h.w).collect();
        let dw = bz::hodograph(&w);
        for axis in 0..self.dim.count() {
            let x: Vec<f64> = self.hom.iter().map(|h| h[axis]).collect();
            let dx = bz::hodograph(&x);
            let a = bz::multiply(&dx, &w);
            let b = bz::multiply(&x, &dw);
            let num: Vec<f64> = a.iter().zip(&b).map(|(p, q)| p - q).collect();
            params.extend(
                bz::roots(&num)
                    .into_iter()
                    .map(|u| self.t0 + u * (self.t1 - self.t0)),
            );
        }
        bbox_of(params.into_iter().map(|t| self.eval(t)))
    }
}

/// Cartesian point of a homogeneous one: (X, Y, Z)/W (no division where W = 1, every
/// polynomial: the same result).
#[inline]
pub fn project(h: DVec4) -> DVec3 {
    if h.w == 1.0 {
        h.truncate()
    } else {
        h.truncate() / h.w
    }
}

impl Curve for RationalBezier {
    fn dim(&self) -> Dim {
        self.dim
    }
    fn degree(&self) -> usize {
        self.hom.len() - 1
    }
    fn interval(&self) -> (f64, f64) {
        (self.t0, self.t1)
    }
    fn eval(&self, t: f64) -> DVec3 {
        self.eval_de_casteljau(t)
    }
    /// Quotient rule of any order by Leibniz: with X = x·w, X⁽ᵏ⁾ = Σⱼ C(k,j) x⁽ʲ⁾ w⁽ᵏ⁻ʲ⁾, so
    /// x⁽ᵏ⁾ = (X⁽ᵏ⁾ − Σ_{j<k} C(k,j) x⁽ʲ⁾ w⁽ᵏ⁻ʲ⁾)/w.
    fn deriv_at(&self, t: f64, k: usize) -> DVec3 {
        let u = self.u(t);
        let s = 1.0 / (self.t1 - self.t0);
        let hd: Vec<DVec4> = (0..=k)
            .map(|j| bz::derivative_at(&self.hom, u, j) * s.powi(j as i32))
            .collect();
        let w0 = hd[0].w;
        let mut x: Vec<DVec3> = Vec::with_capacity(k + 1);
        for m in 0..=k {
            let mut acc = hd[m].truncate();
            for (j, xj) in x.iter().enumerate() {
                acc -= *xj * (bz::binomial(m, j) * hd[m - j].w);
            }
            x.push(acc / w0);
        }
        x[k]
    }
    fn control_points(&self) -> Vec<DVec3> {
        self.points()
    }
    fn hull_of_piece(&self, a: f64, b: f64) -> Option<Vec<DVec3>> {
        let h = bz::subsegment(&self.hom, self.u(a), self.u(b));
        let pos = h.iter().all(|p| p.w > 0.0);
        let neg = h.iter().all(|p| p.w < 0.0);
        (pos || neg).then(|| h.into_iter().map(project).collect())
    }
}
