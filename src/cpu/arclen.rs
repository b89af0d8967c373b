//! Arc length to a requested accuracy.

use super::curve::Curve;
use crate::error::Num;
use crate::error::{Error, Result};

/// Default accuracy of [`arc_length`], absolute, in the curve's units.
pub const DEFAULT_ACCURACY: f64 = 1e-10;

/// Gauss–Legendre nodes and weights on [−1, 1], by Newton's method on Pₙ.
pub(crate) fn gauss_legendre(n: usize) -> Vec<(f64, f64)> {
    (0..n)
        .map(|i| {
            let mut x = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
            let mut dp = 1.0;
            for _ in 0..100 {
                let (mut p0, mut p1) = (1.0, x);
                for k in 2..=n {
                    let p2 = ((2 * k - 1) as f64 * x * p1 - (k - 1) as f64 * p0) / k as f64;
                    p0 = p1;
                    p1 = p2;
                }
                dp = n as f64 * (x * p1 - p0) / (x * x - 1.0);
                let dx = p1 / dp;
                x -= dx;
                if dx.abs() < 1e-16 {
                    break;
                }
            }
            (x, 2.0 / ((1.0 - x * x) * dp * dp))
        })
        .collect()
}

/// Arc length ∫ |P′(t)| dt over [t0, t1], to within `accuracy` (absolute).
///
/// Adaptive 16-point Gauss–Legendre: a piece is accepted when the rule on it and the sum of the rule
/// on its halves differ by less than its share of the accuracy (the halves' sum, accurate to
/// O(h³²) for smooth speed, is kept). Pieces stop halving below 1e-12 of the interval (cusps, where
/// the speed is not smooth). Errors: accuracy ≤ 0 or not finite.
pub fn arc_length(curve: &impl Curve, accuracy: f64) -> Result<f64> {
    if !(accuracy.is_finite() && accuracy > 0.0) {
        return Err(Error::InvalidArgument {
            name: "accuracy",
            reason: format!("need a finite accuracy > 0, got {}", Num(accuracy)),
        });
    }
    let rule = gauss_legendre(16);
    let gl = |a: f64, b: f64| -> f64 {
        let (c, h) = (0.5 * (a + b), 0.5 * (b - a));
        rule.iter()
            .map(|(x, w)| w * curve.deriv_at(c + h * x, 1).length())
            .sum::<f64>()
            * h
    };
    let (t0, t1) = curve.interval();
    let total = t1 - t0;
    let mut sum = 0.0;
    let mut stack = vec![(t0, t1, gl(t0, t1))];
    while let Some((a, b, whole)) = stack.pop() {
        let m = 0.5 * (a + b);
        let (l, r) = (gl(a, m), gl(m, b));
        let share = accuracy * (b - a) / total;
        if (l + r - whole).abs() <= share || (b - a) < total * 1e-12 {
            sum += l + r;
        } else {
            stack.push((a, m, l));
            stack.push((m, b, r));
        }
    }
    Ok(sum)
}
