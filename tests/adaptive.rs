//! Adaptive tessellation on the GPU: the tolerance guarantee on 100 000+ random segments measured
//! against dense f64 samples of the reference curves, batching, and the blocking API. (The scan
//! and the twin comparison are unit tests in `src/gpu/`.)

mod common;

use casteljau::gpu::{AdaptiveEngine, AdaptiveFrame, EngineOptions, Tessellator};
use casteljau::tolerance::{measured_deviation, FlattenOptions};
use casteljau::validate::random::{random_segments, RandomSpec};
use casteljau::{AttributeSet, Curve, Segment};

fn pixel_segments(count: usize, seed: u64, scale: f64) -> Vec<Segment> {
    let mut s = RandomSpec::default();
    s.count = count;
    s.seed = seed;
    s.max_degree = 7;
    s.scale = scale;
    s.offset = 500.0;
    s.rational = 0.4;
    s.three_d = 0.3;
    // Unit intervals, so that the GPU's f32 t is exactly the parameter it evaluated.
    s.intervals = false;
    random_segments(&s)
}

#[test]
fn deviation_never_exceeds_the_tolerance() {
    let Some(ctx) = common::gpu("deviation_never_exceeds_the_tolerance") else {
        return;
    };
    let engine = AdaptiveEngine::new(&ctx.device).unwrap();
    let mut segs = pixel_segments(60_000, 21, 100.0);
    segs.extend(pixel_segments(40_000, 22, 15.0));
    for tol in [0.25, 0.01] {
        let options = FlattenOptions::tolerance(tol).attributes(AttributeSet {
            t: true,
            ..AttributeSet::NONE
        });
        let start = std::time::Instant::now();
        let flat = engine
            .flatten(&ctx.device, &ctx.queue, &segs, &options)
            .unwrap();
        let (tess, over) = (flat.tessellation, flat.capped);
        eprintln!(
            "tolerance {tol}: GPU flattening and read-back took {:.2?}",
            start.elapsed()
        );
        assert!(over.is_empty());
        let mut worst = (0.0f64, 0usize);
        let mut lines = 0usize;
        for (i, (seg, s)) in segs.iter().zip(&tess.segments).enumerate() {
            assert_eq!(
                (s.t[0], *s.t.last().unwrap()),
                seg.interval(),
                "segment {i} spans its interval"
            );
            lines += s.points.len() - 1;
            // Sampled between every two vertices: 16 points per chord at 0.25, 8 at 0.01.
            let d = measured_deviation(seg, s, if tol >= 0.1 { 16 } else { 8 });
            if d > worst.0 {
                worst = (d, i);
            }
        }
        eprintln!("tolerance {tol}: {} segments, {lines} lines, worst deviation {:.4} (segment {}), {:.3} of the tolerance", segs.len(), worst.0, worst.1, worst.0 / tol);
        assert!(
            worst.0 <= tol,
            "segment {} deviates {} > {tol}",
            worst.1,
            worst.0
        );
    }
}

#[test]
fn reference_guarantee_on_100k_segments_and_bad_options() {
    use casteljau::tolerance::{simd_lanes, SimdLanes};
    let mut segs = pixel_segments(60_000, 41, 100.0);
    segs.extend(pixel_segments(40_000, 42, 15.0));
    // Plane cubics and quadratics, what the SIMD lanes walk, a third of the input.
    let mut plane = RandomSpec::default();
    plane.count = 50_000;
    plane.seed = 43;
    plane.min_degree = 2;
    plane.max_degree = 3;
    plane.rational = 0.0;
    plane.three_d = 0.0;
    segs.extend(random_segments(&plane));
    for tol in [0.25, 0.01] {
        let options = FlattenOptions::tolerance(tol);
        let tess = casteljau::tolerance::flatten_cpu(&segs, &options)
            .unwrap()
            .tessellation;
        // The guarantee at every lane width: the scalar lanes place the same vertices as the
        // widest this CPU has, checked below.
        let scalar = casteljau::tolerance::flatten_cpu(&segs, &options.simd(SimdLanes::AtMost(1)))
            .unwrap()
            .tessellation;
        assert!(
            scalar == tess,
            "scalar and {} lanes differ",
            simd_lanes(SimdLanes::Widest)
        );
        let worst = segs
            .iter()
            .zip(&tess.segments)
            .map(|(s, o)| measured_deviation(s, o, 8))
            .fold(0.0, f64::max);
        eprintln!(
            "f64 reference, tolerance {tol}: worst deviation / tolerance {:.4}",
            worst / tol
        );
        assert!(worst <= tol, "worst deviation {worst} > {tol}");
    }
    for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let e = casteljau::tolerance::flatten_cpu(&segs[..1], &FlattenOptions::tolerance(bad))
            .unwrap_err();
        assert!(e.to_string().contains("tolerance"), "{e}");
    }
    // Over the cap: an error naming the segment, or the capped result when allowed.
    let options = FlattenOptions::tolerance(0.01).cap(3);
    let e = casteljau::tolerance::flatten_cpu(&segs[..5], &options).unwrap_err();
    assert!(
        e.to_string().contains("segment") && e.to_string().contains("3 vertices"),
        "{e}"
    );
    let capped = casteljau::tolerance::flatten_cpu(
        &segs[..5],
        &options.on_cap(casteljau::tolerance::CapPolicy::Warn),
    )
    .unwrap();
    let (tess, over) = (capped.tessellation, capped.capped);
    assert!(!over.is_empty() && tess.segments.iter().all(|s| s.points.len() <= 3 * 2));
}

#[test]
fn forced_batches_give_every_vertex() {
    let Some(ctx) = common::gpu("forced_batches_give_every_vertex") else {
        return;
    };
    let segs = pixel_segments(2000, 51, 100.0);
    let options = FlattenOptions::tolerance(0.25);
    let whole = AdaptiveEngine::new(&ctx.device).unwrap();
    let small = AdaptiveEngine::with_options(
        &ctx.device,
        EngineOptions::default().max_binding_bytes(32 * 1024),
    )
    .unwrap();
    let mut frame = AdaptiveFrame::new();
    small
        .prepare(&ctx.device, &ctx.queue, &mut frame, &segs, &options)
        .unwrap();
    assert!(
        frame.chunks().len() > 3,
        "32 KiB bindings should split the work, got {} batches",
        frame.chunks().len()
    );
    let a = whole
        .flatten(&ctx.device, &ctx.queue, &segs, &options)
        .unwrap()
        .tessellation;
    let b = small
        .flatten(&ctx.device, &ctx.queue, &segs, &options)
        .unwrap()
        .tessellation;
    assert_eq!(a.segments.len(), segs.len());
    assert_eq!(a, b, "batched output differs");
}

#[test]
fn spacing_api_samples_beside_tolerance() {
    use casteljau::tolerance::{tessellate_cpu, Spacing};
    let segs = pixel_segments(50, 61, 100.0);
    let uniform = tessellate_cpu(&segs, Spacing::Samples(9), AttributeSet::NONE).unwrap();
    assert!(uniform.segments.iter().all(|s| s.points.len() == 9));
    let adaptive = tessellate_cpu(&segs, Spacing::Tolerance(0.25), AttributeSet::NONE).unwrap();
    for (seg, s) in segs.iter().zip(&adaptive.segments) {
        assert!(measured_deviation(seg, s, 16) <= 0.25);
    }
    assert!(tessellate_cpu(&segs, Spacing::Tolerance(0.0), AttributeSet::NONE).is_err());
    let Some(ctx) = common::gpu("spacing_api_samples_beside_tolerance") else {
        return;
    };
    let t = Tessellator::new(&ctx.device).unwrap();
    let (d, q) = (&ctx.device, &ctx.queue);
    let g = t
        .tessellate(d, q, &segs, Spacing::Tolerance(0.25), AttributeSet::NONE)
        .unwrap();
    assert_eq!(g.segments.len(), segs.len());
    let g = t
        .tessellate(d, q, &segs, Spacing::Samples(9), AttributeSet::NONE)
        .unwrap();
    assert!(g.segments.iter().all(|s| s.points.len() == 9));
}

/// `seg` with every control point multiplied by `f` (weights and interval kept).
fn scaled(seg: &Segment, f: f64) -> Segment {
    let (t0, t1) = seg.interval();
    match seg {
        Segment::Polynomial(c) => Segment::Polynomial(
            casteljau::BezierCurve::with_interval_from(
                c.points().iter().map(|p| *p * f).collect(),
                c.dim(),
                t0,
                t1,
            )
            .unwrap(),
        ),
        Segment::Rational(c) => Segment::Rational(
            casteljau::RationalBezier::with_interval_from(
                c.points().iter().map(|p| *p * f).collect(),
                c.weights(),
                c.dim(),
                t0,
                t1,
            )
            .unwrap(),
        ),
    }
}

#[test]
fn guarantee_is_scale_invariant_from_1e_minus_30_to_1e30() {
    use casteljau::tolerance::flatten_cpu;
    let Some(ctx) = common::gpu("guarantee_is_scale_invariant_from_1e_minus_30_to_1e30") else {
        return;
    };
    let engine = AdaptiveEngine::new(&ctx.device).unwrap();
    // Each piece is scaled to an extent of about 1 (a power of two) with the tolerance: the same
    // drawing at 1e-30 or 1e30 of its size keeps the guarantee on the GPU and about its line count.
    let base = pixel_segments(300, 41, 50.0);
    let tol = 0.05;
    let lines = |t: &casteljau::Tessellation| -> usize {
        t.segments.iter().map(|s| s.points.len() - 1).sum()
    };
    let unit = engine
        .flatten(
            &ctx.device,
            &ctx.queue,
            &base,
            &FlattenOptions::tolerance(tol),
        )
        .unwrap();
    let unit_lines = lines(&unit.tessellation);
    for f in [1e-30, 1e-20, 1e-10, 1e10, 1e20, 1e30] {
        let segs: Vec<Segment> = base.iter().map(|s| scaled(s, f)).collect();
        let options = FlattenOptions::tolerance(tol * f);
        let gpu = engine
            .flatten(&ctx.device, &ctx.queue, &segs, &options)
            .unwrap();
        let cpu = flatten_cpu(&segs, &options).unwrap();
        for (name, t) in [("GPU", &gpu.tessellation), ("CPU", &cpu.tessellation)] {
            let worst = segs
                .iter()
                .zip(&t.segments)
                .map(|(seg, s)| measured_deviation(seg, s, 8) / (tol * f))
                .fold(0.0, f64::max);
            let ratio = lines(t) as f64 / unit_lines as f64;
            eprintln!("scale {f:e}: {name} worst deviation {worst:.3} × tolerance, lines {ratio:.3} × scale 1");
            assert!(
                worst <= 1.0,
                "scale {f:e}: {name} deviates {worst} × the tolerance"
            );
            assert!(
                (0.9..=1.1).contains(&ratio),
                "scale {f:e}: {name} needs {ratio} × the lines of scale 1"
            );
        }
    }
}

/// Curves the closed-form walk must get right: cusps, loops, inflections, collinear turn-backs,
/// coincident control points, near-lines, conics with weights 1e-3 … 1e3 and a half circle.
fn adversarial() -> Vec<Segment> {
    use casteljau::{BezierCurve, RationalBezier};
    use glam::DVec2;
    let v = |p: &[[f64; 2]]| -> Vec<DVec2> { p.iter().map(|q| DVec2::from_array(*q)).collect() };
    let mut out: Vec<Segment> = Vec::new();
    let cubics: [&[[f64; 2]]; 9] = [
        &[[0.0, 0.0], [100.0, 100.0], [0.0, 100.0], [100.0, 0.0]],
        &[[0.0, 0.0], [200.0, 200.0], [-100.0, 200.0], [100.0, 0.0]],
        &[[0.0, 0.0], [100.0, 100.0], [200.0, -100.0], [300.0, 0.0]],
        &[[0.0, 0.0], [300.0, 0.0], [-100.0, 0.0], [100.0, 0.0]],
        &[[0.0, 0.0], [0.0, 0.0], [100.0, 100.0], [100.0, 100.0]],
        &[[0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [100.0, 1.0]],
        &[[0.0, 0.0], [50.0, 1e-9], [100.0, -1e-9], [150.0, 0.0]],
        &[[0.0, 0.0], [100.0, 0.0], [100.0, 0.0], [100.0, 100.0]],
        &[[10.0, 10.0], [10.0, 10.0], [10.0, 10.0], [10.0, 10.0]],
    ];
    for c in cubics {
        out.push(BezierCurve::new_2d(&v(c)).unwrap().into());
    }
    let quads: [&[[f64; 2]]; 4] = [
        &[[0.0, 0.0], [1000.0, 1000.0], [2000.0, 0.0]],
        &[[0.0, 0.0], [200.0, 0.0], [100.0, 0.0]],
        &[[0.0, 0.0], [0.0, 0.0], [50.0, 50.0]],
        &[[0.0, 0.0], [1e3, 1.0], [0.0, 2.0]],
    ];
    for q in quads {
        out.push(BezierCurve::new_2d(&v(q)).unwrap().into());
    }
    for w in [1e-3, 0.01, 0.3, 1.0, 3.0, 100.0, 1e3] {
        let p = v(&[[0.0, 0.0], [200.0, 300.0], [400.0, 0.0]]);
        out.push(RationalBezier::new_2d(&p, &[1.0, w, 1.0]).unwrap().into());
        let p = v(&[[0.0, 0.0], [400.0, 10.0], [0.0, 20.0]]);
        out.push(RationalBezier::new_2d(&p, &[2.0, w, 0.5]).unwrap().into());
    }
    out.push(
        casteljau::arc::arc_quadratic(DVec2::new(500.0, 500.0), 300.0, 0.0, 3.0)
            .unwrap()
            .into(),
    );
    out
}

#[test]
fn the_walk_keeps_the_tolerance_on_adversarial_curves_on_both_backends() {
    let segs = adversarial();
    let gpu = common::gpu("the_walk_keeps_the_tolerance_on_adversarial_curves");
    let engine = gpu
        .as_ref()
        .map(|c| AdaptiveEngine::new(&c.device).unwrap());
    for tol in [1.0, 0.25, 0.05] {
        let options = FlattenOptions::tolerance(tol);
        let mut results = vec![(
            "cpu",
            casteljau::tolerance::flatten_cpu(&segs, &options)
                .unwrap()
                .tessellation,
        )];
        if let (Some(ctx), Some(engine)) = (&gpu, &engine) {
            let flat = engine
                .flatten(&ctx.device, &ctx.queue, &segs, &options)
                .unwrap();
            results.push(("gpu", flat.tessellation));
        }
        for (backend, tess) in &results {
            for (i, (seg, s)) in segs.iter().zip(&tess.segments).enumerate() {
                let d = measured_deviation(seg, s, 256);
                assert!(
                    d <= tol,
                    "{backend}, tolerance {tol}: segment {i} deviates {d}"
                );
                assert_eq!(s.points.len(), s.t.len());
            }
        }
        // Near-greedy counts even here (where overhanging chords take the looser bound |D|/4);
        // the bench measures the ratio on random and real curves.
        let ours: usize = results[0]
            .1
            .segments
            .iter()
            .map(|s| s.points.len() - 1)
            .sum();
        let greedy: usize = segs
            .iter()
            .map(|s| casteljau::tolerance::greedy_chords(s, tol))
            .sum();
        eprintln!("tolerance {tol}: {ours} lines, greedy {greedy}");
        assert!(
            ours * 100 <= greedy * 130,
            "{ours} lines vs greedy {greedy}"
        );
    }
}

/// Cubics tens of thousands of units across at tolerance 0.25, beyond what one f32 piece can
/// guarantee (the walk's power-form vertices round by up to 256·ε·R), are planned in parts and
/// keep the tolerance on the GPU, measured against the f64 curve.
#[test]
fn curves_far_larger_than_the_tolerance_keep_it_on_the_gpu() {
    let Some(ctx) = common::gpu("curves_far_larger_than_the_tolerance_keep_it_on_the_gpu") else {
        return;
    };
    let engine = AdaptiveEngine::new(&ctx.device).unwrap();
    let tol = 0.25;
    let segs: Vec<Segment> = [20_000.0, 70_000.0, 200_000.0]
        .into_iter()
        .map(|r: f64| {
            let p = |x: f64, y: f64| glam::DVec2::new(3000.0 + r * x, -2000.0 + r * y);
            casteljau::BezierCurve::new_2d(&[p(0.0, 0.0), p(1.0, 1.0), p(-1.0, 1.0), p(1.0, 0.0)])
                .unwrap()
                .into()
        })
        .collect();
    let options = FlattenOptions::tolerance(tol).attributes(AttributeSet {
        t: true,
        ..AttributeSet::NONE
    });
    let flat = engine
        .flatten(&ctx.device, &ctx.queue, &segs, &options)
        .unwrap();
    for (i, (seg, s)) in segs.iter().zip(&flat.tessellation.segments).enumerate() {
        assert_eq!(
            (s.t[0], *s.t.last().unwrap()),
            seg.interval(),
            "segment {i}"
        );
        let d = measured_deviation(seg, s, 16);
        assert!(d <= tol, "segment {i} deviates {d}");
    }
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig { cases: 64, .. Default::default() })]

    /// Plane quadratics and cubics, about one or two chords long at the tolerance up to many:
    /// the f64 reference (closed forms and SIMD lanes) within the tolerance of a dense sampling
    /// of the curve, and the scalar lanes giving the same vertices.
    #[test]
    fn plane_curves_hold_the_tolerance_at_every_lane_width(
        coords in proptest::collection::vec(-1.0f64..1.0, 8 * 96),
        scale in 0.5f64..400.0,
        cubic in proptest::collection::vec(proptest::bool::ANY, 96),
        tol in 0.01f64..1.0,
    ) {
        use casteljau::tolerance::SimdLanes;
        let segs: Vec<Segment> = (0..96)
            .map(|i| {
                let n = if cubic[i] { 4 } else { 3 };
                let p: Vec<glam::DVec2> = (0..n)
                    .map(|j| glam::DVec2::new(coords[8 * i + 2 * j], coords[8 * i + 2 * j + 1]) * scale)
                    .collect();
                Segment::Polynomial(casteljau::BezierCurve::new_2d(&p).unwrap())
            })
            .collect();
        let options = FlattenOptions::tolerance(tol);
        let wide = casteljau::tolerance::flatten_cpu(&segs, &options).unwrap().tessellation;
        let scalar = casteljau::tolerance::flatten_cpu(&segs, &options.simd(SimdLanes::AtMost(1)))
            .unwrap()
            .tessellation;
        proptest::prop_assert!(wide == scalar);
        for (seg, s) in segs.iter().zip(&wide.segments) {
            let dev = measured_deviation(seg, s, 32);
            proptest::prop_assert!(dev <= tol, "{seg:?}: {dev} > {tol}");
        }
    }
}
