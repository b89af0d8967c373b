use super::*;
use crate::BezierCurve;
use glam::DVec2;

/// Lines, quadratics and cubics take `small_polynomial_piece`: the same pieces as the
/// general planner (`make_piece`), bit for bit, in f64 and rounded for f32, in the plane and in
/// space, on random intervals and at scales from 1e-30 to 1e30, and the same errors.
#[test]
fn small_polynomials_are_planned_as_any_piece() {
    use crate::validate::random::{random_segments, RandomSpec};
    let mut checked = 0;
    for (seed, (scale, offset)) in [(1.0, 0.0), (1e-30, 3e-30), (1e30, -1e30), (500.0, 500.0)]
        .into_iter()
        .enumerate()
    {
        let segs = random_segments(&RandomSpec {
            count: 400,
            seed: seed as u64 + 11,
            min_degree: 1,
            max_degree: 3,
            rational: 0.0,
            three_d: 0.5,
            scale,
            offset,
            intervals: true,
            ..Default::default()
        });
        for (i, seg) in segs.iter().enumerate() {
            assert!(matches!(seg, Segment::Polynomial(_)));
            let (t0, t1) = seg.interval();
            for round_f32 in [false, true] {
                let eps = if round_f32 { GPU_EPS } else { f64::EPSILON };
                // A tolerance some pieces cannot keep (error) and one they can.
                for tol in [scale * 1e-14, scale * 0.25] {
                    let mut fast = Vec::new();
                    let options = FlattenOptions::tolerance(tol);
                    let fast_result = plan_segment(seg, i, &options, eps, round_f32, &mut fast);
                    let c = PieceContext {
                        input: i,
                        dim: seg.dim(),
                        tolerance: tol,
                        eps,
                        round_f32,
                    };
                    let general = make_piece(&c, PiecePoints::of_segment(seg), t0, t1);
                    match (fast_result, general) {
                        (Ok(()), Ok(g)) => {
                            assert_eq!(fast, vec![g], "segment {i}");
                            checked += 1;
                        }
                        (Err(a), Err(b)) => assert_eq!(a.to_string(), b.to_string()),
                        (a, b) => panic!("segment {i}: {a:?} against {b:?}"),
                    }
                }
            }
        }
    }
    assert!(checked > 3000, "{checked}");
}

/// The threaded plan is the serial plan, piece for piece, and fails on the same segment.
#[cfg(feature = "gpu")]
#[test]
fn parallel_planning_matches_serial_planning() {
    let segs: Vec<Segment> = (0..40_000)
        .map(|i| {
            let x = f64::from(i % 997);
            let y = f64::from(i % 101);
            let pts = [
                DVec2::new(x, y),
                DVec2::new(x + 7.0, y + 13.0 * f64::from(i % 3)),
                DVec2::new(x + 11.0, y - 5.0),
                DVec2::new(x + 19.0, y + 2.0),
            ];
            let n = 2 + (i % 3) as usize;
            BezierCurve::new_2d(&pts[..n]).unwrap().into()
        })
        .collect();
    let options = FlattenOptions::tolerance(0.25);
    let serial = plan_pieces(&segs, &options, GPU_EPS, true).unwrap();
    let mut runs = Vec::new();
    let parallel = plan_pieces_parallel(
        &segs,
        &options,
        GPU_EPS,
        true,
        Default::default(),
        &mut runs,
    );
    let parallel = parallel.unwrap();
    assert_eq!(serial, parallel);
    // Planned again in the storage of the last plan and of the other runs' plans: the same
    // plan, in that storage.
    let room = parallel.pieces.as_ptr();
    let storage = |runs: &[PiecePlan]| -> Vec<*const PieceSpec> {
        let mut v: Vec<_> = runs.iter().map(|r| r.pieces.as_ptr()).collect();
        v.sort_unstable();
        v
    };
    let spare = storage(&runs);
    assert_eq!(
        runs.len(),
        par_runs(&segs, PLAN_PER_THREAD, |_, _| ()).len() - 1
    );
    let again = plan_pieces_parallel(&segs, &options, GPU_EPS, true, parallel, &mut runs).unwrap();
    assert_eq!(serial, again);
    assert_eq!(again.pieces.as_ptr(), room);
    assert_eq!(storage(&runs), spare);
    // Shorter input in a larger plan's storage: no piece of the old plan is left.
    let few = plan_pieces_parallel(&segs[..5], &options, GPU_EPS, true, again, &mut runs).unwrap();
    assert_eq!(
        few,
        plan_pieces(&segs[..5], &options, GPU_EPS, true).unwrap()
    );
    // An unplannable segment late in the input: the same error, naming the same segment.
    let mut bad = segs.clone();
    bad[31_000] = BezierCurve::new_2d(&[DVec2::new(1e30, 0.0), DVec2::new(1e30, 1.0)])
        .unwrap()
        .into();
    bad[35_000] = bad[31_000].clone();
    let a = plan_pieces(&bad, &options, GPU_EPS, true)
        .unwrap_err()
        .to_string();
    let b = plan_pieces_parallel(&bad, &options, GPU_EPS, true, Default::default(), &mut runs)
        .unwrap_err()
        .to_string();
    assert_eq!(a, b);
    assert!(a.contains("segment 31000"), "{a}");
}

/// The common path of `check_f32` (one comparison per value) accepts only what the
/// rounding itself accepts, and where it declines, the rounding decides: the same result as
/// rounding every value, at the edges of f32's range.
#[test]
fn the_f32_check_agrees_with_rounding_every_value() {
    let by_rounding = |hom: &[DVec4]| {
        hom.iter().all(|h| {
            h.to_array().iter().all(|v| (*v as f32).is_finite())
                && (h.w == 0.0 || (h.w as f32).is_normal())
        })
    };
    let max = f64::from(f32::MAX);
    let normal = f64::from(f32::MIN_POSITIVE);
    // Just above f32::MAX values still round to it; at 2¹²⁸ − 2¹⁰³ they round to infinity.
    let edge = 2f64.powi(128) - 2f64.powi(103);
    let values = [
        0.0,
        1.0,
        -3.5,
        max,
        -max,
        max * (1.0 + 1e-9),
        edge,
        -edge,
        edge * (1.0 - 1e-16),
        1e39,
        f64::INFINITY,
        f64::NAN,
        normal,
        normal * 0.999,
        normal * 0.5,
        1e-50,
        -normal,
    ];
    let mut checked = 0;
    for &x in &values {
        for &w in &values {
            for hom in [
                vec![DVec4::new(x, 1.0, 0.0, 1.0), DVec4::new(2.0, 3.0, 4.0, w)],
                vec![DVec4::new(1.0, 2.0, x, w)],
            ] {
                assert_eq!(
                    check_f32(&hom).is_ok(),
                    by_rounding(&hom),
                    "x = {x:e}, w = {w:e}"
                );
                checked += 1;
            }
            let points = [DVec3::new(0.0, 1.0, 2.0), DVec3::new(x, w, 0.0)];
            let hom = points.map(|p| p.extend(1.0));
            assert_eq!(check_points_f32(&points).is_ok(), by_rounding(&hom));
        }
    }
    assert_eq!(checked, 2 * values.len() * values.len());
    // The error still names the point and the value.
    let e = check_f32(&[DVec4::ONE, DVec4::new(1.0, 1e39, 0.0, 1.0)]).unwrap_err();
    assert!(e.to_string().contains("control point 1"), "{e}");
}

/// `ceil_count` is ⌈x⌉ within [1, `u32::MAX` / 2], NaN giving 1.
#[test]
fn counts_round_up_as_ceil_does() {
    let most = f64::from(u32::MAX / 2);
    let reference = |x: f64| x.ceil().max(1.0).min(most) as u32;
    let mut values = vec![
        f64::NAN,
        f64::NEG_INFINITY,
        -1.0,
        0.0,
        1e-300,
        0.5,
        1.0,
        1.0 + f64::EPSILON,
        2.0,
        2.5,
        most - 1.0,
        most - 0.5,
        most,
        most + 0.5,
        1e300,
        f64::INFINITY,
    ];
    let mut rng = crate::validate::random::Rng::new(3);
    values.extend((0..10_000).map(|_| 2f64.powf(rng.range(-4.0, 33.0))));
    values.extend((1..1000).map(f64::from));
    for x in values {
        assert_eq!(ceil_count(x), reference(x), "{x:e}");
    }
}

#[test]
fn tolerance_below_f32_resolution_is_rejected_by_index() {
    let c = |x: f64| -> Segment {
        BezierCurve::new_2d(&[
            DVec2::new(x, 500.0),
            DVec2::new(x + 10.0, 520.0),
            DVec2::new(x + 20.0, 500.0),
        ])
        .unwrap()
        .into()
    };
    let segs = [c(500.0), c(510.0), c(520.0)];
    // f32 cannot guarantee 1e-9 at coordinates near 500; f64 can.
    let e = plan_pieces(&segs, &FlattenOptions::tolerance(1e-9), GPU_EPS, true).unwrap_err();
    assert!(
        e.to_string().contains("segment 0") && e.to_string().contains("f32"),
        "{e}"
    );
    assert!(plan_pieces(&segs, &FlattenOptions::tolerance(1e-9), f64::EPSILON, false).is_ok());
    let plan = plan_pieces(&segs, &FlattenOptions::tolerance(0.25), GPU_EPS, true).unwrap();
    assert_eq!(plan.of_segment, vec![0..1, 1..2, 2..3]);
}

/// The walk's power-form vertex in f32, as `closed_vertex` in `shaders/adaptive_walk.wgsl`
/// computes it: coefficients from the piece's f32 points, Horner's rule, then the piece's
/// scale and origin.
fn f32_power_vertex(p: &PieceSpec, u: f32) -> DVec3 {
    use glam::Vec3;
    let x: Vec<Vec3> = p.hom.iter().map(|h| project(*h).as_vec3()).collect();
    let z = Vec3::ZERO;
    let [c0, c1, c2, c3] = match x.len() {
        2 => [x[0], x[1] - x[0], z, z],
        3 => [x[0], 2.0 * (x[1] - x[0]), x[0] - 2.0 * x[1] + x[2], z],
        _ => [
            x[0],
            3.0 * (x[1] - x[0]),
            3.0 * (x[0] - 2.0 * x[1] + x[2]),
            x[3] - 3.0 * x[2] + 3.0 * x[1] - x[0],
        ],
    };
    let v = ((c3 * u + c2) * u + c1) * u + c0;
    (v * p.scale as f32 + p.origin.as_vec3()).as_dvec3()
}

/// The rounding margin covers the vertices the walk writes on the GPU, its power-form points
/// (docs/tolerance.md, "Rounding"): over random lines, quadratics and cubics at several scales and
/// offsets and over adversarial ones (control points alternating between extremes, far from
/// the origin), the f32 vertex at 257 parameters is within the margin of the exact point.
#[test]
fn the_margin_covers_the_power_form_vertices_in_f32() {
    use crate::validate::random::{random_segments, RandomSpec};
    let mut segs = Vec::new();
    for (seed, (scale, offset)) in [(1.0, 0.0), (1e-20, 3e-20), (1e20, -1e20), (100.0, 5e3)]
        .into_iter()
        .enumerate()
    {
        segs.extend(random_segments(&RandomSpec {
            count: 300,
            seed: seed as u64 + 31,
            min_degree: 1,
            max_degree: 3,
            rational: 0.0,
            three_d: 0.3,
            scale,
            offset,
            ..Default::default()
        }));
    }
    for (r, o) in [(1.0, 0.0), (300.0, 4000.0), (1e-3, 7.0), (5e4, -3e5)] {
        let q = |x: f64, y: f64| DVec2::new(o + r * x, o - r * y);
        for pts in [
            vec![q(0.0, 0.0), q(1.0, 1.0), q(-1.0, -1.0), q(1.0, -1.0)],
            vec![q(0.0, 0.0), q(-1.0, 1.0), q(1.0, 1.0), q(-1.0, 0.0)],
            vec![q(0.0, 0.0), q(1.0, -1.0), q(-1.0, 1.0)],
            vec![q(0.0, 0.0), q(0.3, 0.9)],
        ] {
            segs.push(BezierCurve::new_2d(&pts).unwrap().into());
            // Equal weights: the same polynomial, planned with weights 1; and weights equal
            // only in f32, which the GPU's walk takes as a polynomial.
            let w = vec![1.3; pts.len()];
            let rational = crate::RationalBezier::new_2d(&pts, &w).unwrap();
            segs.push(Segment::Rational(rational));
            let near: Vec<f64> = (0..pts.len())
                .map(|i| 1.0 + [0.0, 2e-9, -1e-9, 0.0][i])
                .collect();
            let rational = crate::RationalBezier::new_2d(&pts, &near).unwrap();
            segs.push(Segment::Rational(rational));
        }
    }
    let mut worst = 0.0f64;
    for (i, seg) in segs.iter().enumerate() {
        let mut pieces = Vec::new();
        let options = FlattenOptions::tolerance(1.0);
        if plan_segment(seg, i, &options, GPU_EPS, true, &mut pieces).is_err() {
            continue;
        }
        for p in &pieces {
            assert!(p.hom.iter().all(|h| h.w == 1.0), "segment {i}");
            // R of the margin, in the segment's units.
            let r = p
                .hom
                .iter()
                .map(|h| project(*h).length() * p.scale)
                .fold(0.0, f64::max);
            for k in 0..=256 {
                let u = k as f32 / 256.0;
                let exact = seg.eval(p.t0 + (p.t1 - p.t0) * f64::from(u));
                let err = (f32_power_vertex(p, u) - exact).length();
                assert!(
                    err <= p.margin,
                    "segment {i} at u = {u}: {err:e} over the margin {:e}",
                    p.margin
                );
                worst = worst.max(err / (GPU_EPS * r.max(1e-300)));
            }
        }
    }
    // The vertices do err by more than ε·R: the check is not idle.
    assert!(worst > 1.0, "{worst}");
}

/// A cubic far larger than its tolerance is planned for f32 in equal parts of its range that
/// keep the margin within half the tolerance, contiguous, each the curve over its interval;
/// not where its uniform count is over the cap; in f64 it stays one piece.
#[test]
fn curves_far_larger_than_the_tolerance_are_planned_in_parts_for_f32() {
    let r = 200_000.0;
    let pts = [
        DVec2::new(1000.0, 0.0),
        DVec2::new(1000.0 + r, r),
        DVec2::new(1000.0 - r, r),
        DVec2::new(1000.0 + r, 0.0),
    ];
    let seg: Segment = BezierCurve::new_2d(&pts)
        .unwrap()
        .with_interval(0.5, 2.0)
        .unwrap()
        .into();
    let tol = 0.25;
    let options = FlattenOptions::tolerance(tol);
    let mut pieces = Vec::new();
    plan_segment(&seg, 0, &options, GPU_EPS, true, &mut pieces).unwrap();
    assert!(pieces.len() > 10, "{}", pieces.len());
    assert_eq!((pieces[0].t0, pieces.last().unwrap().t1), (0.5, 2.0));
    for (k, p) in pieces.iter().enumerate() {
        assert!(p.margin <= 0.5 * tol, "piece {k}: margin {}", p.margin);
        if k > 0 {
            assert_eq!(p.t0, pieces[k - 1].t1);
        }
        for u in [0.0, 0.3, 1.0] {
            let x = p.origin + project(bz::de_casteljau(&p.hom, u)) * p.scale;
            let exact = seg.eval(p.t0 + (p.t1 - p.t0) * u);
            assert!(
                (x - exact).length() < 0.01,
                "piece {k} at {u}: {x} vs {exact}"
            );
        }
    }
    // One piece could not keep it in f32 at all; f64 needs no parts.
    let whole = small_polynomial_piece(
        &PieceContext {
            input: 0,
            dim: Dim::Two,
            tolerance: tol,
            eps: GPU_EPS,
            round_f32: true,
        },
        &pts.map(|p| p.extend(0.0)),
        0.5,
        2.0,
    );
    assert!(whole.is_err());
    // Parts never take a segment past the vertex cap it would not reach whole: under a cap
    // below its uniform count it stays one piece (and fails as one).
    let capped = FlattenOptions::tolerance(tol).cap(1000);
    let mut none = Vec::new();
    assert!(plan_segment(&seg, 0, &capped, GPU_EPS, true, &mut none).is_err());
    assert!(none.is_empty());
    let mut f64_pieces = Vec::new();
    plan_segment(&seg, 0, &options, f64::EPSILON, false, &mut f64_pieces).unwrap();
    assert_eq!(f64_pieces.len(), 1);
}

/// Weights equal only once rounded to f32 make a polynomial piece (weights 1) for the GPU,
/// whose walk would take them as one, with the power form's margin; the f64 reference keeps
/// the conic.
#[test]
fn weights_equal_only_in_f32_make_a_polynomial_for_the_gpu_alone() {
    let pts = [
        DVec2::new(10.0, 0.0),
        DVec2::new(60.0, 90.0),
        DVec2::new(110.0, 0.0),
    ];
    let seg =
        Segment::Rational(crate::RationalBezier::new_2d(&pts, &[1.0, 1.0 + 2e-9, 1.0]).unwrap());
    let options = FlattenOptions::tolerance(0.25);
    let (mut gpu, mut cpu) = (Vec::new(), Vec::new());
    plan_segment(&seg, 0, &options, GPU_EPS, true, &mut gpu).unwrap();
    plan_segment(&seg, 0, &options, f64::EPSILON, false, &mut cpu).unwrap();
    assert!(gpu[0].hom.iter().all(|h| h.w == 1.0));
    assert_eq!(gpu[0].form, walk::WalkForm::Plane);
    assert_eq!(cpu[0].form, walk::WalkForm::Conic);
    // The margin takes the power form's V = 64, not de Casteljau's 32.
    let r = pts
        .iter()
        .map(|p| (*p - pts[0]).length())
        .fold(0.0, f64::max);
    assert!(
        gpu[0].margin >= GPU_EPS * 64.0 * r * 0.99,
        "{}",
        gpu[0].margin
    );
}

/// `flatten_cpu_into` gives `flatten_cpu`'s vertices and attributes segment by segment, at the
/// widest lanes and at one lane, on lines, plane and space curves of any degree, rational ones
/// and random intervals; a reused `Polylines` holds only the last call's segments; capped
/// segments are listed; an error names the first failing segment and leaves it empty.
#[test]
fn polylines_hold_the_vertices_of_flatten_cpu() {
    use crate::validate::random::{random_segments, RandomSpec};
    let segs = random_segments(&RandomSpec {
        count: 500,
        seed: 41,
        min_degree: 1,
        max_degree: 6,
        rational: 0.3,
        three_d: 0.3,
        intervals: true,
        ..Default::default()
    });
    let mut out = Polylines::new();
    for attributes in [AttributeSet::NONE, AttributeSet::ALL] {
        for simd in [SimdLanes::Widest, SimdLanes::AtMost(1)] {
            let options = FlattenOptions::tolerance(0.05)
                .attributes(attributes)
                .simd(simd);
            let want = flatten_cpu(&segs, &options).unwrap();
            flatten_cpu_into(&segs, &options, &mut out).unwrap();
            assert_eq!(out.len(), segs.len());
            assert!(out.capped.is_empty());
            for (i, s) in want.tessellation.segments.iter().enumerate() {
                assert_eq!(out.samples(i).as_ref(), Some(s), "segment {i}");
                assert_eq!((out.points_of(i), out.t_of(i)), (&s.points[..], &s.t[..]));
            }
            // Every vertex belongs to one segment.
            let held: usize = out.ranges.iter().map(|r| r.len()).sum();
            assert_eq!(held, out.points.len());
            assert_eq!(out.t.len(), out.points.len());
        }
    }
    assert!(out.tangent.is_some() && out.curvature.is_some());
    // Reused for fewer segments, without attributes: nothing of the last call is left.
    let options = FlattenOptions::tolerance(0.05);
    flatten_cpu_into(&segs[..7], &options, &mut out).unwrap();
    assert_eq!(out.len(), 7);
    assert!(out.tangent.is_none() && out.normal.is_none() && out.curvature.is_none());
    let want = flatten_cpu(&segs[..7], &options).unwrap();
    let held: usize = want
        .tessellation
        .segments
        .iter()
        .map(|s| s.points.len())
        .sum();
    assert_eq!(out.points.len(), held);
    assert_eq!(out.samples(7), None);
    // Capped segments listed (the policy to warn), and an error leaves nothing.
    let mut some: Vec<Segment> = (0..40).map(|_| wave_cubic(1.0)).collect();
    some[12] = wave_cubic(1e4);
    some[30] = wave_cubic(1e4);
    let capped = FlattenOptions::tolerance(0.05).cap(8);
    flatten_cpu_into(&some, &capped.on_cap(CapPolicy::Warn), &mut out).unwrap();
    assert_eq!(out.capped, vec![12, 30]);
    let e = flatten_cpu_into(&some, &capped, &mut out).unwrap_err();
    assert!(e.to_string().contains("segment 12"), "{e}");
    assert!(out.is_empty() && out.points.is_empty() && out.capped.is_empty());
    let e = flatten_cpu_into(&some, &FlattenOptions::tolerance(-1.0), &mut out).unwrap_err();
    assert!(e.to_string().contains("tolerance"), "{e}");
}

/// The threaded fill gives every segment the vertices, capped list and error of the serial one,
/// whichever thread takes which run (runs of 7 segments, up to 3 threads), and reuses its
/// buffers.
#[test]
fn threads_fill_polylines_as_one_thread_does() {
    use crate::validate::random::{random_segments, RandomSpec};
    let segs = random_segments(&RandomSpec {
        count: 400,
        seed: 43,
        min_degree: 1,
        max_degree: 5,
        rational: 0.2,
        three_d: 0.2,
        intervals: true,
        ..Default::default()
    });
    let (mut serial, mut threaded) = (Polylines::new(), Polylines::new());
    for attributes in [AttributeSet::NONE, AttributeSet::ALL] {
        for threads in [1, 2, 3] {
            let options = FlattenOptions::tolerance(0.05).attributes(attributes);
            flatten_cpu_into(&segs, &options, &mut serial).unwrap();
            threaded
                .fill_in_runs(&segs, &options, threads, 7, 20)
                .unwrap();
            assert_eq!(threaded.len(), segs.len());
            for i in 0..segs.len() {
                assert_eq!(threaded.samples(i), serial.samples(i), "segment {i}");
            }
            assert_eq!(threaded.points.len(), serial.points.len());
            assert_eq!(threaded.t.len(), threaded.points.len());
        }
    }
    // Capped segments in order, and the first failing segment's error, in any thread's run.
    let mut some: Vec<Segment> = (0..200).map(|_| wave_cubic(1.0)).collect();
    for i in [150, 12, 95] {
        some[i] = wave_cubic(1e4);
    }
    let capped = FlattenOptions::tolerance(0.05).cap(8);
    let warn = capped.on_cap(CapPolicy::Warn);
    threaded.fill_in_runs(&some, &warn, 3, 5, 10).unwrap();
    assert_eq!(threaded.capped, vec![12, 95, 150]);
    let e = threaded.fill_in_runs(&some, &capped, 3, 5, 10).unwrap_err();
    assert!(e.to_string().contains("segment 12"), "{e}");
    assert!(threaded.is_empty() && threaded.points.is_empty() && threaded.capped.is_empty());
    // The public call (too few segments for a second thread here) and bad options.
    flatten_cpu_into_parallel(&some, &warn, 2, &mut threaded).unwrap();
    assert_eq!(threaded.capped, vec![12, 95, 150]);
    let bad = FlattenOptions::tolerance(f64::NAN);
    let e = threaded.fill_in_runs(&some, &bad, 3, 5, 10).unwrap_err();
    assert!(e.to_string().contains("tolerance"), "{e}");
}

/// A plane cubic wave three times `r` long: few chords at r = 1, many at r = 10⁴.
pub(super) fn wave_cubic(r: f64) -> Segment {
    Segment::Polynomial(
        BezierCurve::new_2d(&[
            DVec2::ZERO,
            DVec2::new(r, r),
            DVec2::new(2.0 * r, -r),
            DVec2::new(3.0 * r, 0.0),
        ])
        .unwrap(),
    )
}
