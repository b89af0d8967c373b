use super::*;
use crate::BezierCurve;

fn line(a: DVec2, b: DVec2) -> Segment {
    Segment::Polynomial(BezierCurve::new_2d(&[a, b]).unwrap())
}

fn area(ring: &[DVec2]) -> f64 {
    (0..ring.len())
        .map(|i| ring[i].perp_dot(ring[(i + 1) % ring.len()]))
        .sum::<f64>()
        * 0.5
}

/// `end_tangents` reads the control points without allocating: the same tangents as the
/// projected control polygon's, for polynomial and rational segments of degrees 1 to 31,
/// with coincident end points, and above the planner's degree (the heap path).
#[cfg(feature = "validate")]
#[test]
fn end_tangents_are_those_of_the_projected_polygon() {
    use crate::validate::random::{random_segments, RandomSpec};
    let of_polygon = |seg: &Segment| {
        let cps: Vec<DVec2> = seg.control_points().iter().map(|p| p.truncate()).collect();
        polygon_end_tangents(&cps)
    };
    let mut segs = random_segments(&RandomSpec {
        count: 2000,
        seed: 31,
        max_degree: 31,
        rational: 0.5,
        ..Default::default()
    });
    let p = |x: f64, y: f64| DVec2::new(x, y);
    for pts in [
        vec![p(1.0, 1.0), p(1.0, 1.0), p(2.0, 3.0), p(2.0, 3.0)],
        vec![p(1.0, 1.0); 3],
        (0..40)
            .map(|k| p(f64::from(k), f64::from(k * k % 7)))
            .collect(),
    ] {
        segs.push(crate::BezierCurve::new_2d(&pts).unwrap().into());
    }
    let mut none = 0;
    for seg in &segs {
        let t = end_tangents(seg);
        assert_eq!(t, of_polygon(seg));
        none += usize::from(t.is_none());
    }
    assert_eq!(none, 1);
}

#[test]
fn a_butt_line_is_its_rectangle() {
    let v = DVec2::new;
    let s = Subpath::open(vec![line(v(0.0, 0.0), v(10.0, 0.0))]);
    let o = stroke_cpu(
        &[s],
        &StrokeStyle::width(2.0),
        &FlattenOptions::tolerance(0.01),
    )
    .unwrap();
    assert_eq!(o.rings.len(), 1);
    let a = area(&o.rings[0]);
    assert!((a - 20.0).abs() < 1e-9, "area {a}");
    assert_eq!(o.winding(v(5.0, 0.9)), 1);
    assert_eq!(o.winding(v(5.0, 1.1)), 0);
    assert_eq!(o.winding(v(10.1, 0.0)), 0);
}

#[test]
fn square_caps_and_miters_have_their_closed_form_areas() {
    let v = DVec2::new;
    // An L: two lines of 10 at a right angle, width 2.
    let s = Subpath::open(vec![
        line(v(0.0, 0.0), v(10.0, 0.0)),
        line(v(10.0, 0.0), v(10.0, 10.0)),
    ]);
    let tol = FlattenOptions::tolerance(0.01);
    let miter = stroke_cpu(std::slice::from_ref(&s), &StrokeStyle::width(2.0), &tol).unwrap();
    // Miter: the outer corner square is filled: 2·(10·2) − 1·1... union area = 2·20 + 1 − 1.
    let cover = |o: &StrokeOutline, step: f64| {
        let mut n = 0usize;
        let mut y = -3.0 + step / 2.0;
        while y < 13.0 {
            let mut x = -3.0 + step / 2.0;
            while x < 13.0 {
                if o.winding(v(x, y)) != 0 {
                    n += 1;
                }
                x += step;
            }
            y += step;
        }
        n as f64 * step * step
    };
    let a = cover(&miter, 0.05);
    assert!((a - 40.0).abs() < 0.3, "miter area {a}, want 40");
    let bevel = stroke_cpu(
        std::slice::from_ref(&s),
        &StrokeStyle::width(2.0).join(Join::Bevel),
        &tol,
    )
    .unwrap();
    let a = cover(&bevel, 0.05);
    assert!((a - 39.5).abs() < 0.3, "bevel area {a}, want 39.5");
    let square = stroke_cpu(&[s], &StrokeStyle::width(2.0).cap(Cap::Square), &tol).unwrap();
    let a = cover(&square, 0.05);
    assert!((a - 44.0).abs() < 0.3, "square-capped area {a}, want 44");
}

#[test]
fn the_winding_is_never_negative_at_a_reversal() {
    let v = DVec2::new;
    let s = Subpath::open(vec![
        line(v(0.0, 0.0), v(10.0, 0.0)),
        line(v(10.0, 0.0), v(2.0, 0.0)),
    ]);
    for join in [Join::Miter, Join::Round, Join::Bevel] {
        let o = stroke_cpu(
            std::slice::from_ref(&s),
            &StrokeStyle::width(3.0).join(join),
            &FlattenOptions::tolerance(0.05),
        )
        .unwrap();
        for i in 0..200 {
            for j in 0..40 {
                let p = v(-2.0 + i as f64 * 0.08, -2.0 + j as f64 * 0.1);
                assert!(o.winding(p) >= 0, "{join:?} at {p}");
            }
        }
        assert_ne!(o.winding(v(9.0, 1.4)), 0);
    }
}

#[test]
fn dashes_cut_at_their_lengths() {
    let v = DVec2::new;
    let s = Subpath::open(vec![line(v(0.0, 0.0), v(10.0, 0.0))]);
    let o = stroke_cpu(
        &[s],
        &StrokeStyle::width(1.0).dash(&[2.0, 1.0], 0.5),
        &FlattenOptions::tolerance(0.01),
    )
    .unwrap();
    // From offset 0.5: on [0, 1.5], off [1.5, 2.5], on [2.5, 4.5], …
    assert_eq!(o.rings.len(), 4);
    for (x, inside) in [
        (1.4, true),
        (1.6, false),
        (2.6, true),
        (4.4, true),
        (4.6, false),
    ] {
        assert_eq!(o.winding(v(x, 0.0)) != 0, inside, "x = {x}");
    }
}

#[test]
fn bad_styles_name_the_field() {
    let s = Subpath::open(vec![line(DVec2::ZERO, DVec2::X)]);
    let tol = FlattenOptions::tolerance(0.1);
    for (style, field) in [
        (StrokeStyle::width(0.0), "stroke-width"),
        (StrokeStyle::width(1.0).miter_limit(0.5), "miter-limit"),
        (StrokeStyle::width(1.0).dash(&[1.0, -1.0], 0.0), "dash"),
        (
            StrokeStyle::width(1.0).dash(&[1.0], f64::NAN),
            "dash-offset",
        ),
    ] {
        let e = stroke_cpu(std::slice::from_ref(&s), &style, &tol)
            .unwrap_err()
            .to_string();
        assert!(e.contains(field), "{e}");
    }
    let too_fine = StrokeStyle::width(1.0).dash(&[1e-9, 1e-9], 0.0);
    let e = stroke_cpu(&[s], &too_fine, &tol).unwrap_err().to_string();
    assert!(e.contains("more than"), "{e}");
}
