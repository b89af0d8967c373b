//! Closed-form chord bounds for lines, quadratics and cubics (polynomial, 2D or 3D) and conics
//! (rational quadratics with positive weights), and the walk that places chords with them: one
//! pass per piece, every chord certified by its own bound when it is placed, no verification
//! rounds. The f64 reference of `shaders/adaptive_walk.wgsl` (f32 twin:
//! `casteljau::gpu::twin::adaptive_walk`).
//!
//! # The bounds
//! Let the piece be x(u) and a chord join x(a) and x(b), Δ = b − a. The deviation is the largest
//! distance from x([a, b]) to the segment [x(a), x(b)].
//!
//! **Quadratics (and lines).** Over [a, b] the curve is the parabola Q with control points
//! c₀ = x(a), q = c₀ + x′(a)·Δ/2, c₂ = x(b). With D = c₀ − 2q + c₂ and the linear interpolant
//! L(s) = c₀ + s·(c₂ − c₀), the identity Q(s) − L(s) = −s(1 − s)·D gives (i) a bound that always
//! holds: deviation ≤ |D|/4, L(s) being on the segment. (ii) The exact value when the arc does not
//! overhang the chord: write e = c₂ − c₀; the projection of Q(s) − c₀ on e has derivative
//! 2(1 − s)(q − c₀)·e + 2s(c₂ − q)·e, linear in s, so it is monotone from 0 to |e|² exactly when
//! (q − c₀)·e ≥ 0 and (c₂ − q)·e ≥ 0. Then every point's nearest point on the chord's line lies on
//! the segment, and its distance to the line is s(1 − s)·|D × e|/|e|, largest at s = ½:
//! deviation = |D × e|/(4|e|) — the closed form in Δ and the speed at the middle, since
//! D = (x′(b) − x′(a))·Δ/2 = x″·Δ²/2 and e = x′((a + b)/2)·Δ for a parabola. No sampling, no hull.
//!
//! **Cubics.** Over [a, b] let c₀…c₃ be the cubic's control points (c₁ = c₀ + x′(a)Δ/3,
//! c₂ = c₃ − x′(b)Δ/3) and Q the quadratic with the same ends and middle control point
//! q = (3c₁ − c₀ + 3c₂ − c₃)/4. Elevating Q to degree 3 and subtracting, the cubic minus Q has
//! control points 0, T/6, −T/6, 0 with T = c₃ − 3c₂ + 3c₁ − c₀ = a₃Δ³ (a₃ the cubic coefficient
//! of the power form), that is (T/2)·s(1 − s)(1 − 2s); its largest magnitude is √3/36·|T|, the
//! classic error of one quadratic for a cubic. With (i) for Q, the cubic minus the interpolant is
//! exactly x(s) − L(s) = s(1 − s)·(−D + (T/2)(1 − 2s)), D = (x′(b) − x′(a))·Δ/2. Its distance to
//! the chord's line is s(1 − s)·|−D⊥ + (T⊥/2)·r| with r = 1 − 2s and ⊥ the component across e;
//! as r ranges over [−1, 1] symmetrically, the largest value is the largest over r ∈ [0, 1] of
//! (1 − r²)(A + B·r)/4 with A = |D⊥|, B = |T⊥|/2 (exact in 2D, where ⊥ parts are scalars, and an
//! upper bound in 3D), reached at r = (√(A² + 3B²) − A)/(3B): a closed form ([`cubic_peak`]).
//! The projection on e has derivative x′·e, a quadratic whose Bernstein coefficients are
//! 3(c₁ − c₀)·e, 3(c₂ − c₁)·e, 3(c₃ − c₂)·e; when all three are ≥ 0 the arc does not overhang and
//! that line distance is the deviation. Otherwise the same peak with A = |D|, B = |T|/2 bounds
//! |x(s) − L(s)|, and L(s) is on the segment. So the one-quadratic error never enters as a
//! separate term: the cubic's own chord deviation is computed, no chord straddles two quadratics
//! (kurbo#426 misses a cusp that way), and the vertices stay on the cubic.
//!
//! **Conics.** Over [a, b] a rational quadratic with homogeneous form H has control points
//! K₀ = H(a), K₁ = H(a) + H′(a)·Δ/2, K₂ = H(b), with weights w₀, w₁, w₂ > 0 on a positive piece.
//! In standard form the middle weight is ω = w₁/√(w₀w₂); the distance of the point of parameter s
//! from the chord's line is 2ωp·h/(1 + 2p(ω − 1)) with p = s(1 − s) and h the distance from c₁ to
//! that line, increasing in p, so largest at s = ½: ω/(1 + ω)·h. The arc lies in the triangle
//! c₀c₁c₂ (positive weights); when (c₁ − c₀)·e ≥ 0 and (c₂ − c₁)·e ≥ 0 the triangle projects into
//! the segment and that is the deviation; otherwise the deviation is at most the distance from c₁
//! to the segment (the distance to a segment is convex and c₀, c₂ are on it).
//!
//! # The walk
//! From u = 0, each chord tries a length (the previous chord's, or the whole piece first),
//! evaluates the bound and rescales the length by √(0.97·tol′/bound) (the bounds grow like Δ²),
//! at most [`MAX_TRIES`] times; it accepts the longest tried chord whose bound is within tol′,
//! as soon as one lies within [0.9, 1]·tol′ or reaches the piece's end. So every chord is
//! certified, and each is at least about 95 % of the longest chord its bound allows: the count
//! stays within a few per cent of the greedy one. A walk that needs more chords than the piece's
//! Wang-type uniform count, or whose chords shrink below [`MIN_STEP`], takes the uniform steps
//! instead (guaranteed, module [`crate::tolerance`]).
//!
//! # Rounding
//! The GPU evaluates the bounds in f32 on pieces scaled to an extent of about 1. Every term is a
//! sum of products of power-form coefficients (at most 8× the extent) and differences of
//! evaluated points; an absolute error of 64·ε covers their rounding, and the relative factor
//! 1 − 2⁻¹⁰ the amplification by 1/|e| on short chords (|e| ≥ 2⁻⁴ of the extent at the
//! tolerances f32 can guarantee). So a chord is accepted when its computed bound is within
//! [`walk_limit`] of the piece's limit, on both backends.

use crate::tolerance::PieceSpec;
use glam::{DVec3, DVec4};

/// Largest tries per chord.
pub(crate) const MAX_TRIES: u32 = 6;
/// A chord shorter than this (in the piece's parameter) sends the piece to the uniform steps.
pub(crate) const MIN_STEP: f64 = 1.0 / (1u64 << 22) as f64;
/// Bound ÷ tol′ aimed at when a chord is rescaled.
pub(crate) const TARGET: f64 = 0.98;
/// A chord whose bound ÷ tol′ is at least this is accepted at once.
pub(crate) const LOW: f64 = 0.95;

/// The limit a computed bound is compared with, for a piece limit `limit` and unit roundoff
/// `eps` (see "Rounding" in the module docs).
pub(crate) fn walk_limit(limit: f64, eps: f64) -> f64 {
    limit * (1.0 - 1.0 / 1024.0) - 64.0 * eps
}

/// A piece the walk takes, in power form about the piece's origin.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum WalkCurve {
    /// x(u) = a₀ + a₁u + a₂u² + a₃u³ (lines, quadratics, cubics).
    Poly([DVec3; 4]),
    /// H(u) = b₀ + b₁u + b₂u², homogeneous, positive weights on [0, 1].
    Conic([DVec4; 3]),
}

/// The walk's state at a parameter: the point and the first derivative (homogeneous for conics).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct WalkPoint {
    /// The parameter in [0, 1].
    pub(crate) u: f64,
    /// Homogeneous point (w = 1 for polynomials).
    pub(crate) h: DVec4,
    /// Its derivative.
    pub(crate) d: DVec4,
}

impl WalkCurve {
    /// The walk form of a piece, when it has one: polynomial of degree ≤ 3 (all weights equal),
    /// or rational of degree ≤ 2.
    pub(crate) fn of_piece(p: &PieceSpec) -> Option<WalkCurve> {
        let h = &p.hom;
        let n = h.len() - 1;
        let polynomial = h.iter().all(|q| q.w == h[0].w);
        if polynomial && n <= 3 {
            let x = |i: usize| {
                let q = h[i.min(n)];
                q.truncate() / q.w
            };
            // Pad lower degrees by repeating the last point: the same polynomial in the basis
            // of degree n, whose higher coefficients vanish.
            let a = match n {
                1 => [x(0), x(1) - x(0), DVec3::ZERO, DVec3::ZERO],
                2 => [
                    x(0),
                    (x(1) - x(0)) * 2.0,
                    x(0) - x(1) * 2.0 + x(2),
                    DVec3::ZERO,
                ],
                _ => [
                    x(0),
                    (x(1) - x(0)) * 3.0,
                    (x(0) - x(1) * 2.0 + x(2)) * 3.0,
                    x(3) - x(2) * 3.0 + x(1) * 3.0 - x(0),
                ],
            };
            return Some(WalkCurve::Poly(a));
        }
        match n {
            1 => Some(WalkCurve::Conic([h[0], h[1] - h[0], DVec4::ZERO])),
            2 => Some(WalkCurve::Conic([
                h[0],
                (h[1] - h[0]) * 2.0,
                h[0] - h[1] * 2.0 + h[2],
            ])),
            _ => None,
        }
    }

    /// The point and derivative at u.
    pub(crate) fn at(&self, u: f64) -> WalkPoint {
        match self {
            WalkCurve::Poly(a) => {
                let x = ((a[3] * u + a[2]) * u + a[1]) * u + a[0];
                let d = (a[3] * (3.0 * u) + a[2] * 2.0) * u + a[1];
                WalkPoint {
                    u,
                    h: x.extend(1.0),
                    d: d.extend(0.0),
                }
            }
            WalkCurve::Conic(b) => WalkPoint {
                u,
                h: (b[2] * u + b[1]) * u + b[0],
                d: b[2] * (2.0 * u) + b[1],
            },
        }
    }

    /// The chord length the curvature at u asks for, Δ = √(8·0.985·tol′/κ⊥) with
    /// κ⊥ = |x″ × x′|/|x′| (the bound's leading term is κ⊥Δ²/8); infinite for conics and where
    /// κ⊥ vanishes. Only a first guess: every chord is still certified by [`WalkCurve::bound`].
    pub(crate) fn curvature_step(&self, u: f64, limit: f64) -> f64 {
        match self {
            WalkCurve::Poly(a) => {
                let d1 = (a[3] * (3.0 * u) + a[2] * 2.0) * u + a[1];
                let d2 = a[3] * (6.0 * u) + a[2] * 2.0;
                let k = cross_len(d2, d1) / d1.length();
                (8.0 * TARGET * limit / k).sqrt()
            }
            WalkCurve::Conic(_) => f64::INFINITY,
        }
    }

    /// Bound on the deviation of the chord from `a` to `b` (module docs); infinite when a conic's
    /// sub-piece has a weight ≤ 0.
    pub(crate) fn bound(&self, a: &WalkPoint, b: &WalkPoint) -> f64 {
        let dt = b.u - a.u;
        match self {
            WalkCurve::Poly(c) => {
                let (xa, xb) = (a.h.truncate(), b.h.truncate());
                let (da, db) = (a.d.truncate() * dt, b.d.truncate() * dt);
                let e = xb - xa;
                let d = (db - da) * 0.5;
                let t = c[3] * (dt * dt * dt);
                let e2 = e.length_squared();
                let third = 1.0 / 3.0;
                let monotone = da.dot(e) >= 0.0
                    && db.dot(e) >= 0.0
                    && (e - (da + db) * third).dot(e) >= 0.0
                    && e2 > 0.0;
                if monotone {
                    let inv = 1.0 / e2.sqrt();
                    cubic_peak(cross_len(d, e) * inv, 0.5 * cross_len(t, e) * inv)
                } else {
                    cubic_peak(d.length(), 0.5 * t.length())
                }
            }
            WalkCurve::Conic(_) => {
                let k1 = a.h + a.d * (0.5 * dt);
                if !(a.h.w > 0.0 && k1.w > 0.0 && b.h.w > 0.0) {
                    return f64::INFINITY;
                }
                let c0 = a.h.truncate() / a.h.w;
                let c1 = k1.truncate() / k1.w;
                let c2 = b.h.truncate() / b.h.w;
                let e = c2 - c0;
                let f = c1 - c0;
                let e2 = e.length_squared();
                let monotone = f.dot(e) >= 0.0 && (c2 - c1).dot(e) >= 0.0 && e2 > 0.0;
                if monotone {
                    let omega = k1.w / (a.h.w * b.h.w).sqrt();
                    omega / (1.0 + omega) * cross_len(f, e) / e2.sqrt()
                } else {
                    crate::hull::segment_distance_3d(c0, c2, c1)
                }
            }
        }
    }
}

/// max over r ∈ [0, 1] of (1 − r²)(A + B·r)/4: the largest of s(1 − s)·(A + B·|1 − 2s|), at
/// r = (√(A² + 3B²) − A)/(3B) (module docs, cubics).
pub(crate) fn cubic_peak(a: f64, b: f64) -> f64 {
    let r = if b > 0.0 {
        (((a * a + 3.0 * b * b).sqrt() - a) / (3.0 * b)).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (1.0 - r * r) * (a + b * r) * 0.25
}

/// |a × b|, without a square root in the plane (z = 0).
fn cross_len(a: DVec3, b: DVec3) -> f64 {
    if a.z == 0.0 && b.z == 0.0 {
        (a.x * b.y - a.y * b.x).abs()
    } else {
        a.cross(b).length()
    }
}

/// x^(1/p), a square root in the common case.
fn root(x: f64, p: f64) -> f64 {
    if p == 2.0 {
        x.sqrt()
    } else {
        x.powf(1.0 / p)
    }
}

/// Place the chords of one piece with the walk (module docs): `emit` gets the end of each chord,
/// the last one at u = 1. `None` when the walk gives way to the uniform steps (more than
/// `max_chords` chords, or a chord shorter than [`MIN_STEP`]); `emit` may have been called.
pub(crate) fn walk(
    curve: &WalkCurve,
    limit: f64,
    max_chords: u32,
    mut emit: impl FnMut(&WalkPoint),
) -> Option<u32> {
    let mut a = curve.at(0.0);
    let mut step = 1.0f64;
    let mut chords = 0u32;
    // √(bound ÷ tol′) per unit of parameter of the last chord: the chord density, which the
    // next chord's first try extrapolates linearly.
    let mut density = -1.0;
    while a.u < 1.0 {
        let mut best: Option<(WalkPoint, f64)> = None;
        let mut last: Option<(f64, f64)> = None;
        let mut tries = 0;
        // The first try: the extrapolated density's step, or shorter where the curvature at
        // the middle of the curvature's own step asks for it.
        let guess = curve.curvature_step(a.u, limit);
        let guess = curve.curvature_step(a.u + 0.5 * guess.min(1.0), limit);
        step = step.min(guess);
        loop {
            let ub = (a.u + step).min(1.0);
            let b = curve.at(ub);
            let ratio = curve.bound(&a, &b) / limit;
            let h = ub - a.u;
            // The bound grows like Δ^p: p = 2 for the first rescaling, then the exponent the
            // last two tries show (3 near inflections, where the cubic term leads).
            let p = match last {
                Some((h0, r0)) if r0 > 0.0 && ratio > 0.0 && h0 != h => {
                    ((ratio / r0).ln() / (h / h0).ln()).clamp(1.5, 4.0)
                }
                _ => 2.0,
            };
            last = Some((h, ratio));
            if ratio <= 1.0 {
                best = Some((b, ratio));
                if ub == 1.0 || ratio >= LOW || tries >= MAX_TRIES {
                    break;
                }
                step = h * root(TARGET / ratio, p).min(4.0);
            } else {
                if best.is_some() {
                    break;
                }
                // Infinite or NaN ratios shrink by the most.
                let f = root(TARGET / ratio, p);
                step = h * if f >= 1.0 / 16.0 {
                    f.min(0.9)
                } else {
                    1.0 / 16.0
                };
                if step < MIN_STEP {
                    return None;
                }
            }
            tries += 1;
        }
        let (b, ratio) = best?;
        chords += 1;
        if chords > max_chords {
            return None;
        }
        step = b.u - a.u;
        let g = ratio.sqrt() / step;
        if density >= 0.0 {
            let predicted = (2.0 * g - density).clamp(0.5 * g, 2.0 * g);
            step = TARGET.sqrt() / predicted;
        }
        density = g;
        emit(&b);
        a = b;
    }
    Some(chords)
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec3;

    /// Largest distance from the exact curve (dense samples) to the chord.
    fn measured(curve: &WalkCurve, a: f64, b: f64) -> f64 {
        let p = |u: f64| {
            let h = curve.at(u).h;
            h.truncate() / h.w
        };
        let (pa, pb) = (p(a), p(b));
        (0..=2000)
            .map(|j| {
                let u = a + (b - a) * j as f64 / 2000.0;
                crate::hull::segment_distance_3d(pa, pb, p(u))
            })
            .fold(0.0, f64::max)
    }

    fn cubic(p: [[f64; 3]; 4]) -> WalkCurve {
        let x = p.map(DVec3::from_array);
        WalkCurve::Poly([
            x[0],
            (x[1] - x[0]) * 3.0,
            (x[0] - x[1] * 2.0 + x[2]) * 3.0,
            x[3] - x[2] * 3.0 + x[1] * 3.0 - x[0],
        ])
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
        let WalkCurve::Poly(a) = c else {
            unreachable!()
        };
        assert!(a[3].length() < 1e-12);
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
        let mut curves: Vec<WalkCurve> = cubics.iter().map(|p| cubic(*p)).collect();
        for w in [1e-3, 0.1, 0.7, 1.0, 3.0, 1e3] {
            let h = [
                DVec4::new(0.0, 0.0, 0.0, 1.0),
                DVec4::new(w, w, 0.0, w),
                DVec4::new(1.0, 0.0, 0.0, 1.0),
            ];
            curves.push(WalkCurve::Conic([
                h[0],
                (h[1] - h[0]) * 2.0,
                h[0] - h[1] * 2.0 + h[2],
            ]));
        }
        let mut checked = 0;
        for c in &curves {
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
        }
        assert_eq!(checked, 60);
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
