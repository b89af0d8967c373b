//! The γ-cubic of Isacoff & Bailey, *Adapting Shape Parameters for Cubic Bézier Curves*:
//! a cubic whose end tangents are C′(0) = γ₁(p₁ − p₀) and C′(1) = γ₂(p₃ − p₂) (their eq. 9);
//! γ₁ = γ₂ = 3 is the ordinary cubic Bézier curve (their eqs. 7–8).

use super::curve::{BezierCurve, Dim};
use crate::error::Num;
use crate::error::{Error, Result};
use glam::{DVec3, DVec4};

/// A cubic with shape parameters γ₁, γ₂ over the control polygon p₀ … p₃, t ∈ [0, 1].
#[derive(Clone, Debug, PartialEq)]
pub struct GammaCubic {
    /// Control polygon p₀ … p₃ (the designer's polygon, which the γs leave in place).
    pub points: [DVec3; 4],
    /// Shape parameter at the start, γ₁.
    pub gamma1: f64,
    /// Shape parameter at the end, γ₂.
    pub gamma2: f64,
    /// Spatial dimension.
    pub dim: Dim,
}

impl GammaCubic {
    /// A γ-cubic. Errors: non-finite points or γ, a 2D polygon with non-zero z. Any finite γ is
    /// accepted; the convex-hull guarantee needs 0 < γ ≤ 3 ([`GammaCubic::hull_guaranteed`]).
    pub fn new(points: [DVec3; 4], gamma1: f64, gamma2: f64, dim: Dim) -> Result<Self> {
        // Reuse the polynomial curve's point checks.
        BezierCurve::new(points.to_vec(), dim)?;
        for (name, g) in [("gamma1", gamma1), ("gamma2", gamma2)] {
            if !g.is_finite() {
                return Err(Error::InvalidArgument {
                    name,
                    reason: format!("shape parameter must be finite, got {}", Num(g)),
                });
            }
        }
        Ok(Self {
            points,
            gamma1,
            gamma2,
            dim,
        })
    }

    /// The ψ basis (Isacoff & Bailey): ψ₀ = (1−t)²(1 + 2t − γ₁t), ψ₁ = γ₁(t − 1)²t,
    /// ψ₂ = γ₂(1 − t)t², ψ₃ = t²(γ₂t − 2t − γ₂ + 3). Σψᵢ = 1 for all t.
    pub fn psi(&self, t: f64) -> [f64; 4] {
        let (g1, g2) = (self.gamma1, self.gamma2);
        let s = 1.0 - t;
        [
            s * s * (1.0 + 2.0 * t - g1 * t),
            g1 * (t - 1.0) * (t - 1.0) * t,
            g2 * s * t * t,
            t * t * (g2 * t - 2.0 * t - g2 + 3.0),
        ]
    }

    /// The basis-change matrix Mγ, rows for t³, t², t, 1 (Isacoff & Bailey; M₃ is eq. 3's
    /// Bézier matrix).
    pub fn matrix(&self) -> [[f64; 4]; 4] {
        let (g1, g2) = (self.gamma1, self.gamma2);
        [
            [2.0 - g1, g1, -g2, g2 - 2.0],
            [2.0 * g1 - 3.0, -2.0 * g1, g2, 3.0 - g2],
            [-g1, g1, 0.0, 0.0],
            [1.0, 0.0, 0.0, 0.0],
        ]
    }

    /// C(t) = Σ ψᵢ(t) pᵢ.
    pub fn eval(&self, t: f64) -> DVec3 {
        let psi = self.psi(t);
        (0..4).map(|i| self.points[i] * psi[i]).sum()
    }

    /// C(t) = T·Mγ·P with T = [t³ t² t 1] (Isacoff & Bailey's matrix form).
    pub fn eval_matrix(&self, t: f64) -> DVec3 {
        let tv = DVec4::new(t * t * t, t * t, t, 1.0);
        let m = self.matrix();
        (0..4)
            .map(|col| self.points[col] * (0..4).map(|row| tv[row] * m[row][col]).sum::<f64>())
            .sum()
    }

    /// True when 0 < γ₁, γ₂ ≤ 3: then ψᵢ ≥ 0 on [0, 1] and the curve lies in the convex hull of
    /// p₀ … p₃ (their convex-hull condition).
    pub fn hull_guaranteed(&self) -> bool {
        self.gamma1 > 0.0 && self.gamma1 <= 3.0 && self.gamma2 > 0.0 && self.gamma2 <= 3.0
    }

    /// The ordinary cubic Bézier polygon drawing the same curve (their "step-wise refinement"):
    /// matching C(0), C(1) and the end tangents, q₀ = p₀, q₁ = p₀ + (γ₁/3)(p₁ − p₀),
    /// q₂ = p₃ − (γ₂/3)(p₃ − p₂), q₃ = p₃.
    /// Errors only when the result overflows f64.
    pub fn to_bezier(&self) -> Result<BezierCurve> {
        let p = self.points;
        let q = vec![
            p[0],
            p[0] + (p[1] - p[0]) * (self.gamma1 / 3.0),
            p[3] - (p[3] - p[2]) * (self.gamma2 / 3.0),
            p[3],
        ];
        BezierCurve::new(q, self.dim)
    }
}
