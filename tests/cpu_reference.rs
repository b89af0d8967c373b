//! The f64 CPU reference: closed forms from the source documents, a peer (kurbo), property tests
//! over random curves of degree 1–31, and every bad input.

use casteljau::arc::{arc, arc_cubic, arc_quadratic, full_circle};
use casteljau::bernstein::{self as bz};
use casteljau::continuity::continuity;
use casteljau::distance::{difference_bound, hausdorff, hausdorff_directed};
use casteljau::explicit::{antiderivative, area_under, explicit_curve, explicit_rational};
use casteljau::hull::{convex_hull, hull_signed_distance};
use casteljau::{arclen::arc_length, BezierCurve, Curve, Dim, Error, GammaCubic, RationalBezier};
use glam::{DVec2, DVec3};
use proptest::prelude::*;
use std::f64::consts::{FRAC_PI_2, PI};

fn v2(x: f64, y: f64) -> DVec2 {
    DVec2::new(x, y)
}

// ---------- closed forms from the textbook ----------

#[test]
fn worked_example_curvature_is_two_over_twenty_five() {
    // Textbook §2.9.3: P0=(0,0) w=1, P1=(4,3) w=2, P2=(0,5) w=4 → κ(0) = 2/25.
    let c = RationalBezier::new_2d(&[v2(0., 0.), v2(4., 3.), v2(0., 5.)], &[1., 2., 4.]).unwrap();
    let want = 2.0 / 25.0;
    assert!(
        (c.start_curvature() - want).abs() < 1e-15,
        "eq. 2.13: {}",
        c.start_curvature()
    );
    assert!(
        (c.curvature(0.0) - want).abs() < 1e-14,
        "quotient rule: {}",
        c.curvature(0.0)
    );
    assert!((c.curvature_by_subdivision(0.0).unwrap() - want).abs() < 1e-14);
}

#[test]
fn endpoint_formulas_agree_with_quotient_rule_and_subdivision() {
    let c = RationalBezier::with_interval_from(
        vec![
            DVec3::new(0., 0., 0.),
            DVec3::new(2., 3., 1.),
            DVec3::new(5., -1., 2.),
            DVec3::new(7., 2., 0.),
        ],
        vec![1.5, 0.7, 3.0, 1.0],
        Dim::Three,
        2.0,
        5.0,
    )
    .unwrap();
    let d1 = c.deriv_at(2.0, 1);
    let d2 = c.deriv_at(2.0, 2);
    assert!(
        (c.start_derivative() - d1).length() < 1e-12 * d1.length(),
        "eq. 2.11 {} vs {d1}",
        c.start_derivative()
    );
    assert!(
        (c.start_second_derivative() - d2).length() < 1e-12 * d2.length(),
        "eq. 2.12 {} vs {d2}",
        c.start_second_derivative()
    );
    assert!((c.start_curvature() - c.curvature(2.0)).abs() < 1e-12 * c.curvature(2.0));
    for t in [2.3, 3.1, 3.9, 4.7] {
        let a = c.curvature(t);
        let b = c.curvature_by_subdivision(t).unwrap();
        assert!(
            (a - b).abs() < 1e-10 * a,
            "κ({t}): quotient rule {a}, subdivision + eq. 2.13 {b}"
        );
    }
}

#[test]
fn full_circle_degree_five_every_point_at_radius() {
    let center = v2(3.0, -2.0);
    let r = 2.5;
    let c = full_circle(center, r, 0.4).unwrap();
    assert_eq!(c.degree(), 5);
    assert_eq!(c.weights(), vec![1.0, 0.2, 0.2, 0.2, 0.2, 1.0]);
    let mut angle_sum = 0.0;
    let mut prev = c.eval(0.0).truncate() - center;
    for i in 0..=10_000 {
        let t = i as f64 / 10_000.0;
        let p = c.eval(t).truncate();
        let d = (p - center).length();
        assert!(
            (d - r).abs() < 1e-12 * r,
            "t={t}: distance {d} from the centre, radius {r}"
        );
        let q = p - center;
        angle_sum += prev.angle_to(q);
        prev = q;
    }
    assert!(
        (angle_sum - 2.0 * PI).abs() < 1e-9,
        "winds once counter-clockwise: {angle_sum}"
    );
}

#[test]
fn arcs_are_exact_and_cubic_legs_match_e() {
    for sweep in [0.3, 1.0, FRAC_PI_2, 2.5, -2.0] {
        let q = arc_quadratic(v2(1.0, 1.0), 3.0, 0.2, sweep).unwrap();
        let c = arc_cubic(v2(1.0, 1.0), 3.0, 0.2, sweep).unwrap();
        for i in 0..=100 {
            let t = i as f64 / 100.0;
            for p in [q.eval(t), c.eval(t)] {
                let d = (p.truncate() - v2(1.0, 1.0)).length();
                assert!((d - 3.0).abs() < 1e-13, "sweep {sweep}: radius {d}");
            }
        }
        let pts = c.points();
        let e = (pts[1] - pts[0]).length();
        let want = 2.0 * (sweep.abs() / 2.0).sin() / (1.0 + 2.0 * (sweep / 2.0).cos()) * 3.0;
        assert!(
            (e - want).abs() < 1e-13,
            "e = {e}, textbook §2.11 gives {want}"
        );
    }
    let pieces = arc(DVec2::ZERO, 1.0, 0.0, 1.5 * PI).unwrap();
    assert_eq!(pieces.len(), 3);
    let end = pieces.last().unwrap().eval(1.0);
    assert!((end.truncate() - v2(0.0, -1.0)).length() < 1e-15);
}

#[test]
fn interval_change_p_of_t_is_q_of_five_plus_four_t() {
    // Textbook §2.12: P over [0,1] and Q over [5,9] with the same control points: P(t) ≡ Q(5 + 4t).
    let p = BezierCurve::new_2d(&[v2(0., 0.), v2(1., 2.), v2(3., 1.), v2(4., 4.)]).unwrap();
    let q = p.with_interval(5.0, 9.0).unwrap();
    for t in [0.0, 0.25, 0.5, 0.8, 1.0] {
        assert!((p.eval(t) - q.eval(5.0 + 4.0 * t)).length() < 1e-14);
    }
    assert!((q.eval(7.0) - p.eval(0.5)).length() < 1e-15);
}

#[test]
fn rational_linear_reparametrization_keeps_the_curve() {
    let c = RationalBezier::new_2d(
        &[v2(0., 0.), v2(1., 2.), v2(3., 1.), v2(4., 4.)],
        &[1., 2., 0.5, 1.],
    )
    .unwrap();
    let b = 1.7;
    let r = c.reparametrize_rational_linear(b).unwrap();
    for (i, (w, w0)) in r.weights().iter().zip(c.weights()).enumerate() {
        assert!((w - w0 * b.powi(i as i32)).abs() < 1e-15);
    }
    for i in 0..=20 {
        let u = i as f64 / 20.0;
        let t = b * u / ((1.0 - u) + b * u);
        assert!((r.eval(u) - c.eval(t)).length() < 1e-13, "u={u}");
    }
}

#[test]
fn negative_b_gives_the_complementary_arc() {
    // Quarter circle from (1,0) to (0,1); b = −1 gives the other three quarters (Fig. 2.20).
    let q = arc_quadratic(DVec2::ZERO, 1.0, 0.0, FRAC_PI_2).unwrap();
    let rest = q.reparametrize_rational_linear(-1.0).unwrap();
    assert!(rest.weights()[1] < 0.0);
    for i in 0..=100 {
        let u = i as f64 / 100.0;
        let p = rest.eval(u).truncate();
        assert!((p.length() - 1.0).abs() < 1e-14, "on the circle");
        if i > 0 && i < 100 {
            // Inside the complementary arc: not in the first quadrant's open interior.
            assert!(
                !(p.x > 1e-9 && p.y > 1e-9),
                "u={u} gives {p}, inside the original quarter"
            );
        }
    }
    let mid = rest.eval(0.5).truncate();
    let want = v2(-FRAC_PI_2.sin() / 2f64.sqrt(), -1.0 / 2f64.sqrt());
    assert!(
        (mid - want).length() < 1e-14,
        "midpoint of the rest is at 225°: {mid}"
    );
}

#[test]
fn explicit_curves_area_and_antiderivative() {
    let ys = [1.0, 3.0, -2.0, 0.5, 4.0];
    let c = explicit_curve(&ys, 2.0, 6.0).unwrap();
    for i in 0..=10 {
        let t = 2.0 + 0.4 * i as f64;
        assert!((c.eval(t).x - t).abs() < 1e-14, "x ≡ t");
    }
    // Area = (t1 − t0)·average(yᵢ) (eq. 2.20) vs. numerical integration of y over x.
    let n = 20_000;
    let h = 4.0 / n as f64;
    let simpson: f64 = (0..=n)
        .map(|i| {
            let w = if i == 0 || i == n {
                1.0
            } else if i % 2 == 1 {
                4.0
            } else {
                2.0
            };
            w * c.eval(2.0 + i as f64 * h).y
        })
        .sum::<f64>()
        * h
        / 3.0;
    let area = area_under(&ys, 2.0, 6.0);
    assert!(
        (area - simpson).abs() < 1e-10,
        "area {area} vs Simpson {simpson}"
    );
    // Antiderivative (eqs. 2.18–2.19): q′ = p, q(t0) = 0, q(t1) = area.
    let q = antiderivative(&ys, 2.0, 6.0);
    assert_eq!(q.len(), ys.len() + 1);
    assert_eq!(q[0], 0.0);
    assert!((q.last().unwrap() - area).abs() < 1e-13);
    let qc = explicit_curve(&q, 2.0, 6.0).unwrap();
    for t in [2.5, 3.3, 5.1] {
        let d = qc.deriv_at(t, 1);
        assert!((d.y / d.x - c.eval(t).y).abs() < 1e-12);
    }
    // Rational explicit: degree n + 1 and x ≡ t.
    let r = explicit_rational(&[1.0, 2.0, 0.0], &[1.0, 3.0, 0.5], -1.0, 1.0).unwrap();
    assert_eq!(r.degree(), 3);
    for i in 0..=10 {
        let t = -1.0 + 0.2 * i as f64;
        let u = (t + 1.0) / 2.0;
        let want = (1.0 * bz::basis(2, 0, u) + 2.0 * 3.0 * bz::basis(2, 1, u))
            / (bz::basis(2, 0, u) + 3.0 * bz::basis(2, 1, u) + 0.5 * bz::basis(2, 2, u));
        let p = r.eval(t);
        assert!(
            (p.x - t).abs() < 1e-14 && (p.y - want).abs() < 1e-14,
            "t={t}: {p} vs y={want}"
        );
    }
}

#[test]
fn gamma_three_reproduces_the_ordinary_cubic() {
    let p = [
        DVec3::new(0., 0., 0.),
        DVec3::new(1., 2., 0.),
        DVec3::new(3., 2., 0.),
        DVec3::new(4., 0., 0.),
    ];
    let g = GammaCubic::new(p, 3.0, 3.0, Dim::Two).unwrap();
    let b = BezierCurve::new(p.to_vec(), Dim::Two).unwrap();
    assert_eq!(g.to_bezier().unwrap().points(), b.points());
    for i in 0..=50 {
        let t = i as f64 / 50.0;
        assert!((g.eval(t) - b.eval(t)).length() < 1e-14);
    }
    let m = g.matrix();
    let bezier_m = [
        [-1., 3., -3., 1.],
        [3., -6., 3., 0.],
        [-3., 3., 0., 0.],
        [1., 0., 0., 0.],
    ];
    assert_eq!(m, bezier_m, "M_γ at γ = 3 is eq. 3's matrix");
    // End tangents C′(0) = γ₁(p₁ − p₀), C′(1) = γ₂(p₃ − p₂) (eq. 9).
    let g = GammaCubic::new(p, 1.2, 2.4, Dim::Two).unwrap();
    let c = g.to_bezier().unwrap();
    assert!((c.deriv_at(0.0, 1) - (p[1] - p[0]) * 1.2).length() < 1e-14);
    assert!((c.deriv_at(1.0, 1) - (p[3] - p[2]) * 2.4).length() < 1e-14);
}

#[test]
fn gamma_above_three_can_leave_the_hull() {
    let p = [
        DVec3::new(0., 0., 0.),
        DVec3::new(0., 1., 0.),
        DVec3::new(1., 1., 0.),
        DVec3::new(1., 0., 0.),
    ];
    let g = GammaCubic::new(p, 12.0, 12.0, Dim::Two).unwrap();
    assert!(!g.hull_guaranteed());
    let psi_min = (0..=100)
        .flat_map(|i| g.psi(i as f64 / 100.0))
        .fold(f64::INFINITY, f64::min);
    assert!(psi_min < 0.0, "some ψ is negative for γ = 12");
}

#[test]
fn continuity_cases() {
    let p = BezierCurve::new_2d(&[v2(0., 0.), v2(1., 1.), v2(2., 1.), v2(3., 0.)]).unwrap();
    let (a, b) = p.split(0.4).unwrap();
    let c = continuity(&a, &b, 1e-9);
    assert!(
        c.c0 && c.c1 && c.c2 && c.g1 && c.g2,
        "a split joint is C2: {c:?}"
    );
    // Same direction, other speed: G1 and G2 (same curve) but not C1.
    let b2 = b.with_interval(0.4, 2.0).unwrap();
    let c = continuity(&a, &b2, 1e-9);
    assert!(c.c0 && !c.c1 && c.g1 && c.g2, "{c:?}");
    // A kink: C0 only.
    let k = BezierCurve::new_2d(&[v2(3., 0.), v2(4., 2.), v2(5., 0.)]).unwrap();
    let c = continuity(&p, &k, 1e-9);
    assert!(c.c0 && !c.c1 && !c.g1, "{c:?}");
    // A gap.
    let g = BezierCurve::new_2d(&[v2(3.1, 0.), v2(4., 2.)]).unwrap();
    assert!(!continuity(&p, &g, 1e-9).c0);
    // G1 but not G2: tangent lines match, curvatures differ.
    let q = BezierCurve::new_2d(&[v2(3., 0.), v2(4., -1.), v2(5., -1.)]).unwrap();
    let c = continuity(&p, &q, 1e-9);
    assert!(c.g1 && !c.g2, "{c:?}");
}

#[test]
fn hausdorff_of_concentric_circles_and_bound() {
    let a = full_circle(DVec2::ZERO, 1.0, 0.0).unwrap();
    let b = full_circle(DVec2::ZERO, 2.0, 1.0).unwrap();
    let d = hausdorff(&a, &b, 1e-5).unwrap();
    assert!((d - 1.0).abs() <= 1e-5, "Hausdorff of radii 1 and 2: {d}");
    // A segment and its half: directed distances differ.
    let full = BezierCurve::new_2d(&[v2(0., 0.), v2(4., 0.)]).unwrap();
    let half = BezierCurve::new_2d(&[v2(0., 0.), v2(2., 0.)]).unwrap();
    assert!(hausdorff_directed(&half, &full, 1e-9).unwrap() < 1e-9);
    assert!((hausdorff_directed(&full, &half, 1e-9).unwrap() - 2.0).abs() < 1e-9);
    // Difference bound ≥ Hausdorff (§2.6); here a cubic vs its degree-elevated shifted copy.
    let p = BezierCurve::new_2d(&[v2(0., 0.), v2(1., 2.), v2(3., 2.), v2(4., 0.)]).unwrap();
    let q = BezierCurve::new_2d(&[v2(0., 0.1), v2(1., 2.3), v2(3., 2.0), v2(4., 0.2)]).unwrap();
    let bound = difference_bound(&p, &q);
    assert!((bound - 0.3).abs() < 1e-12, "bound {bound}");
    // Elevating both (done inside for unequal degrees) can only tighten it.
    let elevated = difference_bound(&p, &q.elevate());
    assert!(
        elevated <= bound && (elevated - 0.25).abs() < 1e-12,
        "elevated bound {elevated}"
    );
    let h = hausdorff(&p, &q, 1e-9).unwrap();
    assert!(
        h <= bound + 1e-9 && h > 0.05,
        "Hausdorff {h}, bound {bound}"
    );
    // A rational quarter circle vs its own polynomial approximation: close but not equal.
    let arc = arc_quadratic(DVec2::ZERO, 1.0, 0.0, FRAC_PI_2).unwrap();
    let k = 0.5522847498307936;
    let cubic = BezierCurve::new_2d(&[v2(1., 0.), v2(1., k), v2(k, 1.), v2(0., 1.)]).unwrap();
    let h = hausdorff(&arc, &cubic, 1e-8).unwrap();
    // The classic error of the k = 0.5523 cubic: max |radius − 1| ≈ 2.7253e-4 (it bulges outward).
    let radial = (0..=20_000)
        .map(|i| (cubic.eval(i as f64 / 20_000.0).length() - 1.0).abs())
        .fold(0.0, f64::max);
    assert!(
        (h - radial).abs() < 2e-8,
        "Hausdorff {h} vs largest radial error {radial}"
    );
    assert!(
        (h - 2.7253e-4).abs() < 1e-7,
        "the classic cubic circle error: {h}"
    );
}

#[test]
fn bounding_boxes_are_tight() {
    let c = full_circle(v2(1.0, 2.0), 3.0, 0.3).unwrap();
    let (lo, hi) = c.bounding_box();
    assert!((lo.truncate() - v2(-2.0, -1.0)).length() < 1e-12, "{lo}");
    assert!((hi.truncate() - v2(4.0, 5.0)).length() < 1e-12, "{hi}");
}

#[test]
fn arc_length_of_circles_and_lines() {
    let c = full_circle(DVec2::ZERO, 2.0, 0.0).unwrap();
    let l = arc_length(&c, 1e-11).unwrap();
    assert!((l - 4.0 * PI).abs() < 1e-10, "circumference {l}");
    let q = arc_quadratic(DVec2::ZERO, 1.0, 0.0, 1.0).unwrap();
    assert!((arc_length(&q, 1e-12).unwrap() - 1.0).abs() < 1e-11);
    let line = BezierCurve::new_3d(&[DVec3::ZERO, DVec3::new(1., 1., 1.), DVec3::new(2., 2., 2.)])
        .unwrap();
    assert!((arc_length(&line, 1e-12).unwrap() - 12f64.sqrt()).abs() < 1e-12);
}

#[test]
fn subdivision_outside_the_interval_extrapolates() {
    // Fig. 2.8: a quadratic "subdivided" at τ = 2.
    let c = BezierCurve::new_2d(&[v2(0., 0.), v2(1., 2.), v2(2., 0.)]).unwrap();
    let (left, right) = c.split(2.0).unwrap();
    assert_eq!(left.interval(), (0.0, 2.0));
    assert_eq!(right.interval(), (1.0, 2.0));
    for t in [0.0, 0.7, 1.5, 2.0] {
        assert!((left.eval(t) - c.eval(t)).length() < 1e-13);
    }
    for t in [1.0, 1.5, 2.0] {
        assert!((right.eval(t) - c.eval(t)).length() < 1e-13);
    }
    let (l, r) = bz::split(&[0.0, 1.0, 0.0], 2.0);
    assert_eq!(l, vec![0.0, 2.0, -4.0]);
    assert_eq!(r, vec![-4.0, -1.0, 0.0]);
}

// ---------- bad inputs ----------

fn msg(e: &Error) -> String {
    e.to_string()
}

#[test]
fn bad_inputs_are_rejected_with_named_errors() {
    let e = BezierCurve::new_2d(&[v2(0., 0.)]).unwrap_err();
    assert!(
        matches!(e, Error::TooFewPoints { got: 1 }) && msg(&e).contains("at least 2"),
        "{e}"
    );

    let e = BezierCurve::new_2d(&[v2(0., 0.), v2(f64::NAN, 1.)]).unwrap_err();
    assert!(
        matches!(e, Error::NonFiniteCoordinate { index: 1, .. })
            && msg(&e).contains("control point 1"),
        "{e}"
    );

    let e = casteljau::points_from_coords(&[vec![0., 0.], vec![1., 2., 3.]]).unwrap_err();
    assert!(
        matches!(
            e,
            Error::DimensionMismatch {
                index: 1,
                got: 3,
                expected: 2
            }
        ),
        "{e}"
    );
    assert!(msg(&e).contains("control point 1 has 3 coordinates"), "{e}");
    let e = casteljau::points_from_coords(&[vec![0.], vec![1.]]).unwrap_err();
    assert!(matches!(e, Error::DimensionMismatch { got: 1, .. }), "{e}");

    let e = BezierCurve::new(vec![DVec3::new(0., 0., 1.), DVec3::ZERO], Dim::Two).unwrap_err();
    assert!(
        matches!(e, Error::DimensionMismatch { index: 0, .. }),
        "{e}"
    );

    let pts = vec![DVec3::ZERO, DVec3::X];
    let e = BezierCurve::with_interval_from(pts.clone(), Dim::Two, 1.0, 1.0).unwrap_err();
    assert!(
        matches!(e, Error::BadInterval { .. }) && msg(&e).contains("t0 < t1"),
        "{e}"
    );
    let e = BezierCurve::with_interval_from(pts.clone(), Dim::Two, 0.0, f64::INFINITY).unwrap_err();
    assert!(matches!(e, Error::BadInterval { .. }), "{e}");

    let e = RationalBezier::new(pts.clone(), vec![1.0], Dim::Two).unwrap_err();
    assert!(
        matches!(
            e,
            Error::WeightCount {
                weights: 1,
                points: 2
            }
        ) && msg(&e).contains("1 weights given for 2"),
        "{e}"
    );
    let e = RationalBezier::new(pts.clone(), vec![1.0, f64::NAN], Dim::Two).unwrap_err();
    assert!(
        matches!(e, Error::NonFiniteWeight { index: 1, .. }) && msg(&e).contains("weight 1"),
        "{e}"
    );

    // Weights 1, −1 on a line: w(u) = 1 − 2u vanishes at u = ½, reported at t = 2 on [1, 3].
    let e = RationalBezier::with_interval_from(pts.clone(), vec![1.0, -1.0], Dim::Two, 1.0, 3.0)
        .unwrap_err();
    match e {
        Error::DenominatorRoot { t, .. } => assert!((t - 2.0).abs() < 1e-12, "root at {t}"),
        other => panic!("wanted DenominatorRoot, got {other}"),
    }
    let e = RationalBezier::new(pts.clone(), vec![0.0, 1.0], Dim::Two).unwrap_err();
    assert!(msg(&e).contains("vanishes at t ≈ 0"), "{e}");
    // Mixed signs with a positive denominator are fine (§2.12).
    let q = arc_quadratic(DVec2::ZERO, 1.0, 0.0, FRAC_PI_2).unwrap();
    assert!(q.reparametrize_rational_linear(-1.0).is_ok());
    let e = q.reparametrize_rational_linear(0.0).unwrap_err();
    assert!(matches!(e, Error::InvalidArgument { name: "b", .. }), "{e}");

    let g = GammaCubic::new([DVec3::ZERO; 4], f64::INFINITY, 1.0, Dim::Two).unwrap_err();
    assert!(
        matches!(g, Error::InvalidArgument { name: "gamma1", .. }),
        "{g}"
    );
    let e = arc_quadratic(DVec2::ZERO, 1.0, 0.0, PI).unwrap_err();
    assert!(msg(&e).contains("sweep"), "{e}");
    let e = full_circle(DVec2::ZERO, -1.0, 0.0).unwrap_err();
    assert!(msg(&e).contains("radius"), "{e}");
    let line = BezierCurve::new(pts, Dim::Two).unwrap();
    let e = arc_length(&line, 0.0).unwrap_err();
    assert!(
        matches!(
            e,
            Error::InvalidArgument {
                name: "accuracy",
                ..
            }
        ),
        "{e}"
    );
    let e = hausdorff(&line, &line, f64::NAN).unwrap_err();
    assert!(
        matches!(
            e,
            Error::InvalidArgument {
                name: "accuracy",
                ..
            }
        ),
        "{e}"
    );
}

// ---------- the peer: kurbo ----------

fn kp(p: DVec3) -> kurbo::Point {
    kurbo::Point::new(p.x, p.y)
}

fn rel_close(a: f64, b: f64, scale: f64) -> bool {
    (a - b).abs() <= 1e-9 * scale.max(1e-300)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, .. ProptestConfig::default() })]

    #[test]
    fn agrees_with_kurbo_on_cubics_and_quadratics(
        coords in prop::collection::vec(-100.0f64..100.0, 8),
        t in 0.0f64..1.0,
        range in (0.0f64..0.5, 0.5f64..1.0),
    ) {
        use kurbo::{ParamCurve, ParamCurveArclen, ParamCurveDeriv, Shape};
        let pts: Vec<DVec2> = coords.chunks(2).map(|c| v2(c[0], c[1])).collect();
        let ours = BezierCurve::new_2d(&pts).unwrap();
        let k = kurbo::CubicBez::new((pts[0].x, pts[0].y), (pts[1].x, pts[1].y), (pts[2].x, pts[2].y), (pts[3].x, pts[3].y));
        let scale = pts.iter().map(|p| p.length()).fold(1.0, f64::max);
        let (a, b) = (ours.eval(t), k.eval(t));
        prop_assert!(rel_close(a.x, b.x, scale) && rel_close(a.y, b.y, scale), "eval {a} vs {b:?}");
        let (a, b) = (ours.deriv_at(t, 1), k.deriv().eval(t));
        prop_assert!(rel_close(a.x, b.x, scale) && rel_close(a.y, b.y, scale), "deriv {a} vs {b:?}");
        let sub = ours.subsegment(range.0, range.1).unwrap();
        let ks = k.subsegment(range.0..range.1);
        for (p, q) in sub.points().iter().zip([ks.p0, ks.p1, ks.p2, ks.p3]) {
            prop_assert!(rel_close(p.x, q.x, scale) && rel_close(p.y, q.y, scale), "subsegment {p} vs {q:?}");
        }
        let (lo, hi) = ours.bounding_box();
        let r = k.bounding_box();
        prop_assert!(rel_close(lo.x, r.x0, scale) && rel_close(lo.y, r.y0, scale), "bbox lo {lo} vs {r:?}");
        prop_assert!(rel_close(hi.x, r.x1, scale) && rel_close(hi.y, r.y1, scale), "bbox hi {hi} vs {r:?}");
        let len = arc_length(&ours, 1e-12 * scale).unwrap();
        let klen = k.arclen(1e-12 * scale);
        prop_assert!(rel_close(len, klen, len), "arc length {len} vs kurbo {klen}");

        let q = BezierCurve::new_2d(&pts[..3]).unwrap();
        let kq = kurbo::QuadBez::new(kp(q.points()[0]), kp(q.points()[1]), kp(q.points()[2]));
        let (a, b) = (q.eval(t), kq.eval(t));
        prop_assert!(rel_close(a.x, b.x, scale) && rel_close(a.y, b.y, scale), "quad eval {a} vs {b:?}");
        let (a, b) = (q.deriv_at(t, 1), kq.deriv().eval(t));
        prop_assert!(rel_close(a.x, b.x, scale) && rel_close(a.y, b.y, scale), "quad deriv {a} vs {b:?}");
        let (lo, hi) = q.bounding_box();
        let r = kq.bounding_box();
        prop_assert!(rel_close(lo.x, r.x0, scale) && rel_close(hi.y, r.y1, scale), "quad bbox {lo} {hi} vs {r:?}");
        let len = arc_length(&q, 1e-12 * scale).unwrap();
        let klen = kq.arclen(1e-12 * scale);
        prop_assert!(rel_close(len, klen, len), "quad arc length {len} vs kurbo {klen}");
    }
}

// ---------- properties over random curves, degree 1–31 ----------

#[derive(Clone, Debug)]
struct Spec {
    points: Vec<DVec3>,
    weights: Option<Vec<f64>>,
    dim: Dim,
    t0: f64,
    t1: f64,
}

impl Spec {
    fn poly(&self) -> BezierCurve {
        BezierCurve::with_interval_from(self.points.clone(), self.dim, self.t0, self.t1).unwrap()
    }
    fn rational(&self) -> RationalBezier {
        let w = self
            .weights
            .clone()
            .unwrap_or_else(|| vec![1.0; self.points.len()]);
        RationalBezier::with_interval_from(self.points.clone(), w, self.dim, self.t0, self.t1)
            .unwrap()
    }
    fn scale(&self) -> f64 {
        self.points.iter().map(|p| p.length()).fold(1.0, f64::max)
    }
}

fn spec() -> impl Strategy<Value = Spec> {
    (
        1usize..=31,
        any::<bool>(),
        any::<bool>(),
        -10.0f64..10.0,
        0.1f64..10.0,
    )
        .prop_flat_map(|(n, three, rational, t0, len)| {
            let dim = if three { Dim::Three } else { Dim::Two };
            (
                prop::collection::vec(
                    (-100.0f64..100.0, -100.0f64..100.0, -100.0f64..100.0),
                    n + 1,
                ),
                prop::collection::vec(0.05f64..20.0, n + 1),
            )
                .prop_map(move |(pts, w)| Spec {
                    points: pts
                        .into_iter()
                        .map(|(x, y, z)| DVec3::new(x, y, if three { z } else { 0.0 }))
                        .collect(),
                    weights: rational.then_some(w),
                    dim,
                    t0,
                    t1: t0 + len,
                })
        })
}

fn assert_close(a: DVec3, b: DVec3, tol: f64, what: &str) -> Result<(), TestCaseError> {
    prop_assert!(
        (a - b).length() <= tol,
        "{what}: {a} vs {b} (|Δ| = {:e}, tol {tol:e})",
        (a - b).length()
    );
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, .. ProptestConfig::default() })]

    #[test]
    fn partition_of_unity(n in 1usize..=31, u in 0.0f64..1.0) {
        let s: f64 = (0..=n).map(|i| bz::basis(n, i, u)).sum();
        prop_assert!((s - 1.0).abs() < 1e-13, "Σ B = {s}");
    }

    #[test]
    fn endpoint_interpolation(s in spec()) {
        let c = s.rational();
        let tol = 1e-12 * s.scale();
        assert_close(c.eval(s.t0), s.points[0], tol, "start")?;
        assert_close(c.eval(s.t1), *s.points.last().unwrap(), tol, "end")?;
    }

    #[test]
    fn subdivision_reproduces_the_curve(s in spec(), tau in 0.05f64..0.95, probe in 0.0f64..1.0) {
        let c = s.rational();
        let t = s.t0 + tau * (s.t1 - s.t0);
        let (l, r) = c.split(t).unwrap();
        let tol = 1e-10 * s.scale();
        let tl = s.t0 + probe * (t - s.t0);
        let tr = t + probe * (s.t1 - t);
        assert_close(l.eval(tl), c.eval(tl), tol, "left piece")?;
        assert_close(r.eval(tr), c.eval(tr), tol, "right piece")?;
        let p = s.poly();
        let (l, r) = p.split(t).unwrap();
        assert_close(l.eval(tl), p.eval(tl), tol, "polynomial left")?;
        assert_close(r.eval(tr), p.eval(tr), tol, "polynomial right")?;
    }

    #[test]
    fn elevation_leaves_the_curve_unchanged(s in spec(), k in 1usize..4, probe in 0.0f64..1.0) {
        let t = s.t0 + probe * (s.t1 - s.t0);
        let tol = 1e-11 * s.scale();
        let c = s.rational();
        let e = c.elevate_by(k);
        prop_assert_eq!(e.degree(), c.degree() + k);
        assert_close(e.eval(t), c.eval(t), tol, "rational elevation")?;
        let p = s.poly();
        assert_close(p.elevate_by(k).eval(t), p.eval(t), tol, "polynomial elevation")?;
    }

    #[test]
    fn three_evaluation_methods_agree(s in spec(), probe in 0.0f64..1.0, steps in 1usize..64) {
        let t = s.t0 + probe * (s.t1 - s.t0);
        let p = s.poly();
        let c = s.rational();
        let tol = 1e-11 * s.scale();
        assert_close(p.eval_horner(t), p.eval_de_casteljau(t), tol, "horner vs de Casteljau")?;
        assert_close(c.eval_horner(t), c.eval_de_casteljau(t), tol * 100.0, "rational horner")?;
        // Forward differencing, chunked every 8 steps: asserted at its documented bound.
        let chunk = 8;
        let fwd = p.eval_forward(steps, chunk);
        let bound = bz::forward_error_bound(p.degree(), steps, chunk, f64::EPSILON) * s.scale();
        // Against de Casteljau at the same unit parameter u = i/steps: going through
        // t = t0 + (t1 − t0)·u and back rounds u by ~ε·|t0|/(t1 − t0), which at degree 31 moved
        // the reference by more than the bound (regression seed in cpu_reference.proptest-regressions).
        for (i, f) in fwd.iter().enumerate() {
            let u = i as f64 / steps as f64;
            assert_close(*f, bz::de_casteljau(&s.points, u), bound, "forward differencing")?;
        }
    }

    #[test]
    fn derivatives_match_finite_differences(s in spec(), probe in 0.1f64..0.9) {
        let c = s.rational();
        let len = s.t1 - s.t0;
        let t = s.t0 + probe * len;
        let h = 1e-4 * len;
        // Fourth-order central differences of the point and of the first derivative.
        let fd = |f: &dyn Fn(f64) -> DVec3| (f(t - 2.0 * h) - f(t - h) * 8.0 + f(t + h) * 8.0 - f(t + 2.0 * h)) / (12.0 * h);
        let d1 = c.deriv_at(t, 1);
        let n1 = fd(&|x| c.eval(x));
        let d2 = c.deriv_at(t, 2);
        let n2 = fd(&|x| c.deriv_at(x, 1));
        prop_assert!((d1 - n1).length() <= 1e-5 * (d1.length() + s.scale() / len), "P′ {d1} vs {n1}");
        prop_assert!((d2 - n2).length() <= 1e-5 * (d2.length() + d1.length() / len + s.scale() / (len * len)), "P″ {d2} vs {n2}");
        let p = s.poly();
        let dp = p.deriv_at(t, 1);
        let np = fd(&|x| p.eval(x));
        prop_assert!((dp - np).length() <= 1e-5 * (dp.length() + s.scale() / len), "polynomial P′ {dp} vs {np}");
        // The hodograph curve gives the same derivative.
        assert_close(p.deriv().eval(t), dp, 1e-9 * (dp.length() + s.scale() / len), "hodograph")?;
    }

    #[test]
    fn hull_contains_the_curve(s in spec(), probe in 0.0f64..1.0) {
        let c = s.rational();
        let t = s.t0 + probe * (s.t1 - s.t0);
        let pts: Vec<DVec2> = s.points.iter().map(|p| p.truncate()).collect();
        let hull = convex_hull(&pts);
        let p = c.eval(t).truncate();
        let d = hull_signed_distance(&hull, p);
        prop_assert!(d <= 1e-10 * s.scale(), "point {p} is {d} outside the hull");
        let (lo, hi) = c.bounding_box();
        let eps = 1e-9 * s.scale();
        let q = c.eval(t);
        prop_assert!(q.cmpge(lo - eps).all() && q.cmple(hi + eps).all(), "{q} outside the box {lo}..{hi}");
    }

    #[test]
    fn gamma_psi_sums_to_one_and_conversion_matches(
        g1 in 0.01f64..6.0, g2 in 0.01f64..6.0, t in 0.0f64..1.0,
        coords in prop::collection::vec(-100.0f64..100.0, 8)
    ) {
        let p: Vec<DVec3> = coords.chunks(2).map(|c| DVec3::new(c[0], c[1], 0.0)).collect();
        let g = GammaCubic::new([p[0], p[1], p[2], p[3]], g1, g2, Dim::Two).unwrap();
        let psi = g.psi(t);
        prop_assert!((psi.iter().sum::<f64>() - 1.0).abs() < 1e-13);
        if g.hull_guaranteed() {
            prop_assert!(psi.iter().all(|&x| x >= -1e-15), "ψ {psi:?} for γ ({g1}, {g2})");
        }
        let b = g.to_bezier().unwrap();
        assert_close(b.eval(t), g.eval(t), 1e-12 * 100.0, "γ conversion")?;
        assert_close(g.eval_matrix(t), g.eval(t), 1e-12 * 100.0, "T M_γ P")?;
    }
}

#[test]
fn parallel_cpu_paths_equal_the_serial_ones_and_number_segments_globally() {
    use casteljau::eval::Sampling;
    use casteljau::tolerance::{flatten_cpu, CapPolicy, FlattenOptions};
    use casteljau::validate::random::{random_segments, RandomSpec};
    use casteljau::validate::{evaluate_cpu_parallel, flatten_cpu_parallel};
    let mut spec = RandomSpec::default();
    spec.count = 700;
    spec.max_degree = 5;
    let segs = random_segments(&spec);
    // Per-segment counts: each block must take its own slice of them.
    let counts: Vec<u32> = (0..segs.len() as u32).map(|i| 2 + i % 7).collect();
    let request = casteljau::Request::uniform(2).sampling(Sampling::PerSegment(counts.clone()));
    let par = evaluate_cpu_parallel(&segs, &request).unwrap();
    assert_eq!(par, casteljau::evaluate_cpu(&segs, &request).unwrap());
    for (s, n) in par.segments.iter().zip(&counts) {
        assert_eq!(s.points.len(), *n as usize);
    }
    let options = FlattenOptions::tolerance(0.05)
        .cap(8)
        .on_cap(CapPolicy::Warn);
    let (p, s) = (
        flatten_cpu_parallel(&segs, &options).unwrap(),
        flatten_cpu(&segs, &options).unwrap(),
    );
    assert_eq!(p.tessellation, s.tessellation);
    assert_eq!(p.capped, s.capped);
    assert!(
        p.capped.iter().any(|&i| i >= 256),
        "capped segments past the first block"
    );
    // An error in a later block names the segment by its index in the whole input.
    let e = flatten_cpu_parallel(&segs, &FlattenOptions::tolerance(0.05).cap(8)).unwrap_err();
    let first = s.capped[0];
    assert!(
        e.to_string().starts_with(&format!("segment {first}:")),
        "{e}"
    );
}
