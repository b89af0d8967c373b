//! Seeded random segments for tests, `casteljau validate` and `casteljau bench`.

use crate::cpu::curve::{BezierCurve, Dim, RationalBezier};
use crate::cpu::gamma::GammaCubic;
use crate::cpu::segment::Segment;
use glam::DVec3;

/// `SplitMix64`: a small, fast, seedable generator (the same stream on every platform).
#[derive(Clone, Debug)]
pub struct Rng(u64);

impl Rng {
    /// A generator from a seed.
    pub fn new(seed: u64) -> Self {
        Rng(seed)
    }
    /// Next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    pub fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Uniform in [a, b).
    pub fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.unit()
    }
    /// Uniform integer in [a, b].
    pub fn int(&mut self, a: usize, b: usize) -> usize {
        a + (self.next_u64() % (b - a + 1) as u64) as usize
    }
}

/// What to generate.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub struct RandomSpec {
    /// Number of segments.
    pub count: usize,
    /// Seed.
    pub seed: u64,
    /// Degrees are uniform in `min_degree..=max_degree`.
    pub min_degree: usize,
    /// Largest degree (≤ 31).
    pub max_degree: usize,
    /// Fraction of rational segments (weights log-uniform in [0.05, 20]).
    pub rational: f64,
    /// Fraction of 3D segments.
    pub three_d: f64,
    /// Control points uniform in offset ± scale per coordinate.
    pub scale: f64,
    /// See `scale`.
    pub offset: f64,
    /// Fraction of cubics given as γ-cubics (Isacoff & Bailey), converted to Bézier form.
    pub gamma: f64,
    /// Random intervals [t0, t0 + len] with t0 ∈ [−10, 10], len ∈ [0.1, 10] (else [0, 1]).
    pub intervals: bool,
}

impl Default for RandomSpec {
    fn default() -> Self {
        RandomSpec {
            count: 1000,
            seed: 1,
            min_degree: 1,
            max_degree: 31,
            rational: 0.5,
            three_d: 0.5,
            scale: 100.0,
            offset: 0.0,
            gamma: 0.0,
            intervals: true,
        }
    }
}

/// Generate segments; always valid (positive weights, finite points).
///
/// # Panics
/// When `scale` or `offset` are so large that coordinates overflow f64 (not finite).
pub fn random_segments(spec: &RandomSpec) -> Vec<Segment> {
    let mut rng = Rng::new(spec.seed);
    (0..spec.count)
        .map(|_| {
            let n = rng.int(
                spec.min_degree.max(1),
                spec.max_degree.clamp(spec.min_degree.max(1), 31),
            );
            let dim = if rng.unit() < spec.three_d {
                Dim::Three
            } else {
                Dim::Two
            };
            let point = |rng: &mut Rng| {
                let mut c = || spec.offset + rng.range(-spec.scale, spec.scale);
                let (x, y, z) = (c(), c(), c());
                DVec3::new(x, y, if dim == Dim::Three { z } else { 0.0 })
            };
            let mut points: Vec<DVec3> = (0..=n).map(|_| point(&mut rng)).collect();
            let (t0, t1) = if spec.intervals {
                let t0 = rng.range(-10.0, 10.0);
                (t0, t0 + rng.range(0.1, 10.0))
            } else {
                (0.0, 1.0)
            };
            if n == 3 && rng.unit() < spec.gamma {
                let (g1, g2) = (rng.range(0.2, 3.0), rng.range(0.2, 3.0));
                let g = GammaCubic::new([points[0], points[1], points[2], points[3]], g1, g2, dim)
                    .expect("generated points are finite");
                points = g.to_bezier().expect("finite").points().to_vec();
            }
            if rng.unit() < spec.rational {
                let w = (0..=n)
                    .map(|_| (rng.range(0.05f64.ln(), 20f64.ln())).exp())
                    .collect();
                Segment::Rational(
                    RationalBezier::with_interval_from(points, w, dim, t0, t1)
                        .expect("positive weights are valid"),
                )
            } else {
                Segment::Polynomial(
                    BezierCurve::with_interval_from(points, dim, t0, t1)
                        .expect("finite points are valid"),
                )
            }
        })
        .collect()
}
