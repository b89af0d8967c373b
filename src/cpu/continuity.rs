//! Continuity between consecutive segments (textbook §2.10).

use super::curve::Curve;
use glam::DVec3;

/// Default tolerance of [`continuity`]: positions in the curves' units, derivatives relative.
pub const DEFAULT_TOLERANCE: f64 = 1e-9;

/// Which continuity conditions hold at the joint of P (at its end t1) and Q (at its start s0).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Continuity {
    /// Common endpoint.
    pub c0: bool,
    /// C0 and P′(t1) = Q′(s0) (eq. 2.14 with k = 1).
    pub c1: bool,
    /// C1 and P″(t1) = Q″(s0).
    pub c2: bool,
    /// C0 and a common tangent direction, both tangents non-zero.
    pub g1: bool,
    /// G1 and the same curvature vector (same centre of curvature).
    pub g2: bool,
}

fn close(a: DVec3, b: DVec3, tol: f64) -> bool {
    (a - b).length() <= tol * a.length().max(b.length()).max(f64::MIN_POSITIVE)
}

/// Curvature vector κN = (P′ × P″) × P′ / |P′|⁴.
fn curvature_vector(d1: DVec3, d2: DVec3) -> DVec3 {
    let l2 = d1.length_squared();
    d1.cross(d2).cross(d1) / (l2 * l2)
}

/// Classify the joint of two segments. Positions agree within `tolerance` (absolute, in the curves'
/// units); derivatives, unit tangents and curvature vectors within `tolerance` relative to the
/// larger magnitude. Parametric conditions use each curve's own parameter (textbook §2.10).
pub fn continuity(p: &impl Curve, q: &impl Curve, tolerance: f64) -> Continuity {
    let t = p.interval().1;
    let s = q.interval().0;
    let c0 = (p.eval(t) - q.eval(s)).length() <= tolerance;
    let (p1, q1) = (p.deriv_at(t, 1), q.deriv_at(s, 1));
    let (p2, q2) = (p.deriv_at(t, 2), q.deriv_at(s, 2));
    let c1 = c0 && close(p1, q1, tolerance);
    let c2 = c1 && close(p2, q2, tolerance);
    let nonzero = p1.length() > 0.0 && q1.length() > 0.0;
    let g1 = c0 && nonzero && (p1.normalize() - q1.normalize()).length() <= tolerance;
    let g2 = g1 && {
        let (kp, kq) = (curvature_vector(p1, p2), curvature_vector(q1, q2));
        (kp - kq).length() <= tolerance * kp.length().max(kq.length()).max(1.0)
    };
    Continuity { c0, c1, c2, g1, g2 }
}
