//! Exact circular arcs as rational Bézier curves (textbook §2.11).

use super::curve::{Dim, RationalBezier};
use crate::error::Num;
use crate::error::{Error, Result};
use glam::{DVec2, DVec3};
use std::f64::consts::PI;

fn check_circle(center: DVec2, radius: f64) -> Result<()> {
    if !(radius.is_finite() && radius > 0.0) {
        return Err(Error::InvalidArgument {
            name: "radius",
            reason: format!("need a finite radius > 0, got {}", Num(radius)),
        });
    }
    if !center.is_finite() {
        return Err(Error::InvalidArgument {
            name: "center",
            reason: format!("need finite coordinates, got {center}"),
        });
    }
    Ok(())
}

fn on_circle(center: DVec2, radius: f64, angle: f64) -> DVec3 {
    (center + DVec2::from_angle(angle) * radius).extend(0.0)
}

/// A circular arc of sweep θ (|θ| < 180°, sign = direction) from angle `start` as a rational
/// quadratic: P₀, P₂ on the circle, P₁ where the end tangents meet at distance r/cos(θ/2) from the
/// centre, weights (1, cos(θ/2), 1).
pub fn arc_quadratic(center: DVec2, radius: f64, start: f64, sweep: f64) -> Result<RationalBezier> {
    check_circle(center, radius)?;
    if !(sweep.is_finite() && sweep != 0.0 && sweep.abs() < PI) {
        return Err(Error::InvalidArgument {
            name: "sweep",
            reason: format!("a rational quadratic arc needs 0 < |sweep| < π, got {sweep}"),
        });
    }
    let half = 0.5 * sweep;
    let w1 = half.cos();
    let p0 = on_circle(center, radius, start);
    let p2 = on_circle(center, radius, start + sweep);
    let p1 = (center + DVec2::from_angle(start + half) * (radius / w1)).extend(0.0);
    RationalBezier::new(vec![p0, p1, p2], vec![1.0, w1, 1.0], Dim::Two)
}

/// The same arc as a rational cubic: the degree elevation of [`arc_quadratic`] (textbook §2.11);
/// its inner legs have length e = 2 sin(θ/2)/(1 + 2 cos(θ/2))·r.
pub fn arc_cubic(center: DVec2, radius: f64, start: f64, sweep: f64) -> Result<RationalBezier> {
    Ok(arc_quadratic(center, radius, start, sweep)?.elevate())
}

/// Any arc (0 < |sweep| ≤ 2π) as rational quadratics, split into ⌈|θ|/90°⌉ equal pieces so
/// that every middle weight is at least cos 45°.
pub fn arc(center: DVec2, radius: f64, start: f64, sweep: f64) -> Result<Vec<RationalBezier>> {
    if !(sweep.is_finite() && sweep != 0.0 && sweep.abs() <= 2.0 * PI + 1e-12) {
        return Err(Error::InvalidArgument {
            name: "sweep",
            reason: format!("need 0 < |sweep| ≤ 2π, got {sweep}"),
        });
    }
    let pieces = (sweep.abs() / (0.5 * PI) - 1e-9).ceil().max(1.0) as usize;
    let step = sweep / pieces as f64;
    (0..pieces)
        .map(|i| arc_quadratic(center, radius, start + i as f64 * step, step))
        .collect()
}

/// The full circle as one degree-5 rational curve with weights 1, 1/5, 1/5, 1/5, 1/5, 1
/// (textbook §2.11, Fig. 2.19), counter-clockwise from angle `start`.
///
/// Derivation: with a = 2u − 1 and b = 2u(1 − u), the Pythagorean triple X = a² − b², Y = 2ab,
/// W = a² + b² satisfies X² + Y² = W², and the angle 2·atan2(b, a) runs once around the circle as u
/// goes from 0 to 1. W = (u² + (1 − u)²)² = 1 − 4u + 8u² − 8u³ + 4u⁴ has the degree-5 Bernstein
/// coefficients (1, 1/5, 1/5, 1/5, 1/5, 1) — the figure's weights — and X, Y give the control points
/// of the unit circle (1, 0), (1, 4), (−3, 2), (−3, −2), (1, −4), (1, 0) (taking Y = −2ab for the
/// counter-clockwise sense), then rotated by `start`, scaled by r and moved to the centre.
pub fn full_circle(center: DVec2, radius: f64, start: f64) -> Result<RationalBezier> {
    check_circle(center, radius)?;
    let unit = [
        DVec2::new(1.0, 0.0),
        DVec2::new(1.0, 4.0),
        DVec2::new(-3.0, 2.0),
        DVec2::new(-3.0, -2.0),
        DVec2::new(1.0, -4.0),
        DVec2::new(1.0, 0.0),
    ];
    let rot = DVec2::from_angle(start);
    let points = unit
        .iter()
        .map(|p| (center + rot.rotate(*p) * radius).extend(0.0))
        .collect();
    RationalBezier::new(points, vec![1.0, 0.2, 0.2, 0.2, 0.2, 1.0], Dim::Two)
}
