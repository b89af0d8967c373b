//! Explicit (non-parametric) Bézier curves y = f(x) and integration of Bernstein polynomials
//! (textbook §2.14–2.15).

use super::bernstein as bz;
use super::curve::{BezierCurve, Dim, RationalBezier};
use crate::error::Result;
use glam::{DVec3, DVec4};

/// The explicit polynomial curve y = f(x) over [t0, t1] with Bernstein ordinates yᵢ: control points
/// Pᵢ = ((t0(n − i) + t1 i)/n, yᵢ) (textbook §2.14), so x ≡ t.
pub fn explicit_curve(ys: &[f64], t0: f64, t1: f64) -> Result<BezierCurve> {
    let n = ys.len().saturating_sub(1).max(1) as f64;
    let points = ys
        .iter()
        .enumerate()
        .map(|(i, &y)| DVec3::new((t0 * (n - i as f64) + t1 * i as f64) / n, y, 0.0))
        .collect();
    BezierCurve::with_interval_from(points, Dim::Two, t0, t1)
}

/// The explicit rational function y = ΣwᵢyᵢBᵢⁿ/ΣwᵢBᵢⁿ over [t0, t1] as a rational Bézier curve with
/// x ≡ t. x = t·W(t)/W(t) has degree n + 1, so y's numerator and W are elevated once (§2.14).
pub fn explicit_rational(ys: &[f64], weights: &[f64], t0: f64, t1: f64) -> Result<RationalBezier> {
    // Validate inputs through the ordinary constructor first (counts, finiteness, denominator).
    let probe_points = ys.iter().map(|&y| DVec3::new(0.0, y, 0.0)).collect();
    RationalBezier::with_interval_from(probe_points, weights.to_vec(), Dim::Two, t0, t1)?;
    let n = ys.len() - 1;
    // Homogeneous Y and W in degree n + 1.
    let yw: Vec<f64> = ys.iter().zip(weights).map(|(y, w)| y * w).collect();
    let y_up = bz::elevate(&yw);
    let w_up = bz::elevate(weights);
    // X(t) = t·W(t): in Bernstein form over the unit parameter, t = t0(1 − u) + t1 u has the
    // degree-1 coefficients (t0, t1); multiply.
    let x_up = bz::multiply(&[t0, t1], weights);
    let hom = (0..=n + 1)
        .map(|i| DVec4::new(x_up[i], y_up[i], 0.0, w_up[i]))
        .collect();
    RationalBezier::from_homogeneous(hom, Dim::Two, t0, t1)
}

/// Antiderivative q of a Bernstein polynomial p over [t0, t1] (eqs. 2.18–2.19 scaled by the
/// interval length): q has degree n + 1, q(t0) = 0 and q′ = p.
pub fn antiderivative(p: &[f64], t0: f64, t1: f64) -> Vec<f64> {
    bz::antiderivative(p)
        .into_iter()
        .map(|q| q * (t1 - t0))
        .collect()
}

/// Area under an explicit polynomial curve between x = t0 and x = t1: (t1 − t0) times the average
/// of the ordinates yᵢ (textbook eq. 2.20).
pub fn area_under(ys: &[f64], t0: f64, t1: f64) -> f64 {
    (t1 - t0) * ys.iter().sum::<f64>() / ys.len() as f64
}
