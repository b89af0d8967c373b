//! Every GPU kernel against the f64 reference and against its f32 CPU twin, on lavapipe or
//! whatever adapter the machine has.

mod common;

use casteljau::gpu::{plan, twin, EngineOptions, Kernel, UniformEngine, UniformFrame};
use casteljau::validate::random::{random_segments, RandomSpec};
use casteljau::{
    eval::error_scale, evaluate_cpu, AttributeSet, BezierCurve, Curve, Method, Request, Segment,
};
use glam::DVec2;

const SAMPLES: u32 = 33;

fn spec(count: usize, seed: u64) -> RandomSpec {
    let mut s = RandomSpec::default();
    s.count = count;
    s.seed = seed;
    s
}

/// Largest error of each segment relative to its error scale.
fn relative_errors(
    segs: &[Segment],
    got: &casteljau::Tessellation,
    want: &casteljau::Tessellation,
) -> Vec<f64> {
    segs.iter()
        .zip(got.segments.iter().zip(&want.segments))
        .map(|(s, (g, w))| {
            assert_eq!(g.points.len(), w.points.len());
            let e = g
                .points
                .iter()
                .zip(&w.points)
                .map(|(a, b)| (*a - *b).length())
                .fold(0.0, f64::max);
            e / error_scale(s)
        })
        .collect()
}

fn report(name: &str, segs: &[Segment], errs: &[f64]) {
    for (lo, hi) in [(1, 3), (4, 7), (8, 15), (16, 31)] {
        let worst = segs
            .iter()
            .zip(errs)
            .filter(|(s, _)| (lo..=hi).contains(&s.degree()))
            .map(|(_, e)| *e)
            .fold(0.0, f64::max);
        eprintln!("{name:>16} degree {lo:>2}-{hi:<2}: worst relative error {worst:.3e}");
    }
}

#[test]
fn kernels_match_the_f64_reference() {
    let Some(ctx) = common::gpu("kernels_match_the_f64_reference") else {
        return;
    };
    let engine = UniformEngine::new(&ctx.device).unwrap();
    let segs = random_segments(&spec(10_000, 7));
    for samples in [SAMPLES, 129] {
        check_methods(&ctx, &engine, &segs, samples);
    }
}

fn check_methods(
    ctx: &casteljau::gpu::GpuContext,
    engine: &UniformEngine,
    segs: &[Segment],
    samples: u32,
) {
    eprintln!("{} segments, {samples} samples each:", segs.len());
    let reference = evaluate_cpu(segs, &Request::uniform(samples)).unwrap();
    for method in Method::ALL {
        let request = Request::uniform(samples).method(method);
        let got = engine
            .evaluate(&ctx.device, &ctx.queue, segs, &request)
            .unwrap();
        let errs = relative_errors(segs, &got, &reference);
        report(method.name(), segs, &errs);
        let (worst, i) = errs
            .iter()
            .enumerate()
            .map(|(i, e)| (*e, i))
            .fold((0.0, 0), |a, b| if b.0 > a.0 { b } else { a });
        let bound = casteljau::eval::documented_bound(method, &segs[i], samples, request.chunk);
        for (i, (e, s)) in errs.iter().zip(segs).enumerate() {
            let bound = casteljau::eval::documented_bound(method, s, samples, request.chunk);
            assert!(
                *e <= bound,
                "{}: segment {i} (degree {}) has relative error {e:e} > bound {bound:e}",
                method.name(),
                s.degree()
            );
        }
        eprintln!(
            "{}: worst {worst:.3e} at segment {i} (its bound {bound:.3e})",
            method.name()
        );
        if method == Method::ForwardChunked {
            // Automatic chunks keep forward differencing to de Casteljau's accuracy at any
            // degree and sample count (a fixed chunk of 8 reached 2.3 × the size at 33 samples).
            assert!(
                worst <= casteljau::eval::FORWARD_TARGET,
                "forward_chunked: {worst:e} over the target"
            );
        }
    }
}

#[test]
fn kernels_match_their_cpu_twins() {
    let Some(ctx) = common::gpu("kernels_match_their_cpu_twins") else {
        return;
    };
    let engine = UniformEngine::new(&ctx.device).unwrap();
    let segs = random_segments(&spec(500, 11));
    for method in Method::ALL {
        let attributes = if method.is_forward() {
            AttributeSet::NONE
        } else {
            AttributeSet::ALL
        };
        let request = Request::uniform(SAMPLES)
            .method(method)
            .attributes(attributes);
        let mut out = UniformFrame::new();
        engine
            .prepare(&ctx.device, &ctx.queue, &mut out, &segs, &request)
            .unwrap();
        let mut encoder = ctx.device.create_command_encoder(&Default::default());
        engine.record(&mut encoder, &out);
        ctx.queue.submit([encoder.finish()]);
        let data = engine.read_back(&ctx.device, &ctx.queue, &out).unwrap();
        let batches = plan(&segs, &request, engine.max_binding_bytes()).unwrap();
        assert_eq!(batches.len(), data.len());
        let mut worst = 0.0f64;
        for (b, d) in batches.iter().zip(&data) {
            let t = twin::run(Kernel::for_method(method), b);
            for (r, seg) in b.records.iter().zip(&segs[b.segments.clone()]) {
                let scale = error_scale(seg) as f32;
                for v in r.out_offset..r.out_offset + r.out_count {
                    let (g, c) = (d.positions[v as usize], t.positions[v as usize]);
                    let e = (0..3).map(|k| (g[k] - c[k]).abs()).fold(0.0, f32::max) / scale;
                    worst = worst.max(e as f64);
                }
            }
        }
        eprintln!(
            "{}: GPU vs twin worst relative difference {worst:.3e}",
            method.name()
        );
        let limit = if method.is_forward() { 1e-3 } else { 1e-5 };
        assert!(
            worst <= limit,
            "{}: GPU and CPU twin differ by {worst:e}",
            method.name()
        );
    }
}

#[test]
fn attributes_match_the_reference() {
    let Some(ctx) = common::gpu("attributes_match_the_reference") else {
        return;
    };
    let engine = UniformEngine::new(&ctx.device).unwrap();
    let mut s = spec(2000, 5);
    s.max_degree = 7;
    let segs = random_segments(&s);
    let request = Request::uniform(17).attributes(AttributeSet::ALL);
    let want = evaluate_cpu(&segs, &request).unwrap();
    for method in [Method::DeCasteljau, Method::Horner] {
        let got = engine
            .evaluate(
                &ctx.device,
                &ctx.queue,
                &segs,
                &request.clone().method(method),
            )
            .unwrap();
        let mut worst_tangent = 0.0f64;
        let mut worst_normal = 0.0f64;
        for (i, (g, w)) in got.segments.iter().zip(&want.segments).enumerate() {
            assert_eq!(g.t, w.t);
            let (gt, wt) = (g.tangent.as_ref().unwrap(), w.tangent.as_ref().unwrap());
            let speed = wt.iter().map(|v| v.length()).fold(0.0, f64::max);
            for (a, b) in gt.iter().zip(wt) {
                worst_tangent = worst_tangent.max((*a - *b).length() / speed);
            }
            let (gn, wn) = (g.normal.as_ref().unwrap(), w.normal.as_ref().unwrap());
            let (gk, wk) = (g.curvature.as_ref().unwrap(), w.curvature.as_ref().unwrap());
            for k in 0..gn.len() {
                // Normals and curvature are ill-conditioned where the speed nearly vanishes.
                if wt[k].length() > 1e-2 * speed {
                    // In 3D the principal normal is undefined where the curve is straight.
                    let straight = wk[k].abs() * error_scale(&segs[i]) < 1e-2;
                    if !(straight && segs[i].dim() == casteljau::Dim::Three) {
                        worst_normal = worst_normal.max((gn[k] - wn[k]).length());
                    }
                    let tol = 1e-2 * wk[k].abs().max(1.0 / error_scale(&segs[i]));
                    assert!(
                        (gk[k] - wk[k]).abs() <= tol,
                        "{}: segment {i} vertex {k}: curvature {} vs {}",
                        method.name(),
                        gk[k],
                        wk[k]
                    );
                }
            }
        }
        eprintln!("{}: tangent worst {worst_tangent:.3e} (relative to max speed), unit normal worst {worst_normal:.3e}", method.name());
        assert!(
            worst_tangent < 1e-3,
            "{}: tangent error {worst_tangent}",
            method.name()
        );
        assert!(
            worst_normal < 1e-2,
            "{}: normal error {worst_normal}",
            method.name()
        );
    }
}

#[test]
fn forced_chunks_give_the_same_vertices() {
    let Some(ctx) = common::gpu("forced_chunks_give_the_same_vertices") else {
        return;
    };
    let segs = random_segments(&spec(3000, 3));
    let request = Request::uniform(20).attributes(AttributeSet::ALL);
    let whole = UniformEngine::new(&ctx.device).unwrap();
    let small = UniformEngine::with_options(
        &ctx.device,
        EngineOptions::default().max_binding_bytes(64 * 1024),
    )
    .unwrap();
    let mut out = UniformFrame::new();
    small
        .prepare(&ctx.device, &ctx.queue, &mut out, &segs, &request)
        .unwrap();
    assert!(
        out.chunks().len() > 5,
        "64 KiB bindings should split 3000 × 20 vertices, got {} chunks",
        out.chunks().len()
    );
    let a = whole
        .evaluate(&ctx.device, &ctx.queue, &segs, &request)
        .unwrap();
    let b = small
        .evaluate(&ctx.device, &ctx.queue, &segs, &request)
        .unwrap();
    assert_eq!(a, b, "chunked output differs");
    assert_eq!(b.segments.len(), segs.len());
}

/// A rational cubic whose last weight is small (a random segment of `validate` that exceeded the
/// target at 48 and 56 samples): its speed near u = 1 is hundreds of times its extent, so a
/// parameter off by one rounding there moves the vertex far. Forward differencing anchors at
/// k/steps rounded once and ends on the last control point: within the target at every step
/// count, in every build (the cubic blocks where the count allows, the one-vertex builds else).
#[test]
fn forward_differencing_keeps_the_target_where_the_last_weight_is_small() {
    let Some(ctx) = common::gpu("forward_differencing_small_end_weight") else {
        return;
    };
    use glam::DVec4;
    let hom = vec![
        DVec4::new(
            -8.182743939966283,
            -245.83613235102317,
            -213.35731284121832,
            2.549632723259698,
        ),
        DVec4::new(
            54.839927958427985,
            9.25225990911472,
            -58.60463822037403,
            0.604229594502154,
        ),
        DVec4::new(
            -771.0562586468959,
            -236.64848926310268,
            1730.508450275043,
            17.67748412718079,
        ),
        DVec4::new(
            4.55276579926,
            5.106617989597112,
            -5.100319589086631,
            0.054920423636130984,
        ),
    ];
    let seg = Segment::Rational(
        casteljau::RationalBezier::from_homogeneous(hom.clone(), casteljau::Dim::Three, 0.0, 1.0)
            .unwrap(),
    );
    let last = hom[3].truncate() / hom[3].w;
    let engine = UniformEngine::new(&ctx.device).unwrap();
    // Several copies, so that every segment of a batch has the count and the blocks apply.
    let segs = vec![seg; 4];
    let mut worst: f64 = 0.0;
    for samples in (2..=72).chain([96, 128, 129]) {
        let request = Request::uniform(samples).method(Method::ForwardChunked);
        let gpu = engine
            .evaluate(&ctx.device, &ctx.queue, &segs, &request)
            .unwrap();
        let reference = evaluate_cpu(&segs, &request).unwrap();
        let errs = relative_errors(&segs, &gpu, &reference);
        let e = errs.iter().copied().fold(0.0, f64::max);
        worst = worst.max(e);
        assert!(
            e <= casteljau::eval::FORWARD_TARGET,
            "{samples} samples: relative error {e:e}"
        );
        let end = *gpu.segments[0].points.last().unwrap();
        assert!(
            (end - last).length() <= 1e-6 * last.length(),
            "{samples} samples: last vertex {end} against {last}"
        );
    }
    eprintln!("worst relative error over the step counts: {worst:.3e}");
}

#[test]
fn explicit_parameters_and_segment_errors() {
    let Some(ctx) = common::gpu("explicit_parameters_and_segment_errors") else {
        return;
    };
    let engine = UniformEngine::new(&ctx.device).unwrap();
    let mut s = spec(300, 9);
    s.intervals = false;
    let segs = random_segments(&s);
    let ts = vec![0.0, 0.1, 0.25, 0.5, 0.9, 1.0];
    for method in [Method::DeCasteljau, Method::Horner] {
        let request = Request::params(ts.clone()).method(method);
        let got = engine
            .evaluate(&ctx.device, &ctx.queue, &segs, &request)
            .unwrap();
        for (seg, g) in segs.iter().zip(&got.segments) {
            for (t, p) in ts.iter().zip(&g.points) {
                let e = (*p - seg.eval(*t)).length() / error_scale(seg);
                assert!(e < 1e-5, "{}: t={t}: error {e}", method.name());
            }
        }
    }
    // Forward differencing cannot take explicit parameters; a t outside an interval names it.
    let e = engine
        .evaluate(
            &ctx.device,
            &ctx.queue,
            &segs,
            &Request::params(ts).method(Method::ForwardChunked),
        )
        .unwrap_err();
    assert!(e.to_string().contains("uniform steps"), "{e}");
    let e = engine
        .evaluate(
            &ctx.device,
            &ctx.queue,
            &segs,
            &Request::params(vec![0.5, 1.5]),
        )
        .unwrap_err();
    assert!(
        e.to_string().contains("segment 0") && e.to_string().contains("1.5"),
        "{e}"
    );
}

/// The largest difference between the GPU's vertices and those of `kernel`'s twin run over the
/// same batches, relative to each segment's error scale (every segment checked once).
fn worst_vs_twin(
    kernel: Kernel,
    batches: &[casteljau::gpu::Batch],
    gpu: &casteljau::Tessellation,
    segs: &[Segment],
) -> f64 {
    let mut worst = 0.0f64;
    let mut checked = 0;
    for b in batches {
        let t = twin::run(kernel, b);
        for (i, r) in b.records.iter().enumerate() {
            let g = &gpu.segments[b.segments.start + i];
            for (j, v) in (r.out_offset..r.out_offset + r.out_count).enumerate() {
                let c = t.positions[v as usize];
                let d = (0..3)
                    .map(|q| (g.points[j][q] - f64::from(c[q])).abs())
                    .fold(0.0, f64::max);
                worst = worst.max(d / error_scale(&segs[b.segments.start + i]));
            }
            checked += 1;
        }
    }
    assert_eq!(checked, segs.len());
    worst
}

/// Degrees 1–3 take the cubic builds of de Casteljau, Horner and forward differencing: 64 samples
/// per segment the 64-vertex block build on CPU adapters (lavapipe; the 16-vertex one on GPUs),
/// 48 the 16-vertex one, 36 the 4-vertex one, 33 the one-vertex cubic build (the general build
/// for forward differencing). All agree with the kernel's twin (the general build)
/// and the f64 reference: on mixed input, and on the inputs that take the builds for weights of 1
/// and z = 0 (2D polynomial, 3D polynomial, 2D rational), each of which makes builds of its own.
#[test]
fn cubic_builds_match_twin_and_reference() {
    let Some(ctx) = common::gpu("cubic_builds") else {
        return;
    };
    let engine = UniformEngine::new(&ctx.device).unwrap();
    for (input, rational, three_d) in [
        ("mixed", 0.5, 0.5),
        ("2D polynomial", 0.0, 0.0),
        ("3D polynomial", 0.0, 1.0),
        ("2D rational", 1.0, 0.0),
    ] {
        let mut s = spec(2000, 23);
        s.max_degree = 3;
        s.rational = rational;
        s.three_d = three_d;
        let segs = random_segments(&s);
        let before = engine.stats().pipelines;
        cubic_builds_on(&ctx, &engine, &segs, input);
        if input != "mixed" {
            assert!(
                engine.stats().pipelines > before,
                "{input}: no build of its own"
            );
        }
    }
}

fn cubic_builds_on(
    ctx: &casteljau::gpu::GpuContext,
    engine: &UniformEngine,
    segs: &[Segment],
    input: &str,
) {
    for method in [Method::DeCasteljau, Method::Horner, Method::ForwardChunked] {
        let kernel = Kernel::for_method(method);
        let forward = method.is_forward();
        for (samples, attributes) in [
            (64, AttributeSet::NONE),
            (64, AttributeSet::ALL),
            (48, AttributeSet::NONE),
            (36, AttributeSet::ALL),
            (33, AttributeSet::ALL),
        ] {
            let attributes = if forward {
                AttributeSet::NONE
            } else {
                attributes
            };
            let request = Request::uniform(samples)
                .method(method)
                .attributes(attributes);
            let gpu = engine
                .evaluate(&ctx.device, &ctx.queue, segs, &request)
                .unwrap();
            let reference = casteljau::evaluate_cpu(segs, &request).unwrap();
            let batches = plan(segs, &request, engine.max_binding_bytes()).unwrap();
            let worst_twin = worst_vs_twin(kernel, &batches, &gpu, segs);
            let errs = relative_errors(segs, &gpu, &reference);
            let worst = errs.iter().copied().fold(0.0, f64::max);
            let name = method.name();
            eprintln!(
                "{input}, {name}, {samples} samples: vs twin {worst_twin:.3e}, vs f64 {worst:.3e}"
            );
            // The cubic builds compute the same sums as the twins, with products for powers
            // (Horner) and anchors every 4, 8 or 16 vertices (forward differencing).
            let twin_limit = if method == Method::DeCasteljau {
                1e-6
            } else {
                2e-6
            };
            assert!(
                worst_twin <= twin_limit,
                "{input}, {name} {samples}: GPU vs twin {worst_twin:e}"
            );
            let limit = if forward {
                casteljau::eval::FORWARD_TARGET
            } else {
                1e-5
            };
            assert!(
                worst > 0.0 && worst <= limit,
                "{input}, {name} {samples}: GPU vs f64 {worst:e}"
            );
        }
    }
}

#[test]
fn validation_in_chunks_numbers_segments_across_chunks() {
    use casteljau::validate::{run, ValidateOptions, CHUNK};
    let Some(ctx) = common::gpu("validation_in_chunks_numbers_segments_across_chunks") else {
        return;
    };
    // Lines through exactly representable points are exact in f32 at 129 samples; one cubic
    // in the third chunk is not. With a de Casteljau threshold of 1e-300 only it exceeds, and every
    // report names it by its index in the whole input.
    let line = Segment::Polynomial(BezierCurve::new_2d(&[DVec2::ZERO, DVec2::ONE]).unwrap());
    let bad_index = 2 * CHUNK + 7;
    let mut segments = vec![line; 2 * CHUNK + 40];
    segments[bad_index] = Segment::Polynomial(
        BezierCurve::new_2d(&[
            DVec2::new(0.1, 0.3),
            DVec2::new(0.7, 1.9),
            DVec2::new(2.3, -0.3),
            DVec2::new(3.1, 0.9),
        ])
        .unwrap(),
    );
    let mut options = ValidateOptions::default();
    options.thresholds[0] = Some(1e-300);
    let r = run(&ctx, &segments, "chunks".into(), &options, &|_, _, _| {}).unwrap();
    let dc = &r.kernels[0];
    assert_eq!(dc.kernel, "de_casteljau");
    assert_eq!(dc.overall.segments, segments.len());
    assert_eq!(dc.overall.exceeding, 1, "{:?}", dc.exceeding);
    assert_eq!(dc.exceeding[0].segment, bad_index);
    assert_eq!(dc.overall.worst_segment, Some(bad_index));
    assert!(dc.worst_along_t.iter().any(|p| p[1] > 0.0));
    assert_eq!(r.adaptive.overall.segments, segments.len());
    assert_eq!(
        r.adaptive.overall.worst_segment.map(|w| w >= 2 * CHUNK),
        Some(true)
    );
}

/// Degrees 4–7 take the small builds of de Casteljau (straight-line code, in blocks where the
/// vertex counts allow) and forward differencing (one vertex per invocation with private arrays
/// of 8 points, or in blocks with its walk in registers): the same vertices as the twins, within
/// the f64 reference's targets.
#[test]
fn small_builds_match_twin_and_reference() {
    let Some(ctx) = common::gpu("small_builds") else {
        return;
    };
    let engine = UniformEngine::new(&ctx.device).unwrap();
    let mut s = spec(1000, 29);
    s.min_degree = 4;
    s.max_degree = 7;
    let mixed = random_segments(&s);
    // And pixel-like plane polynomial ones (500 ± 100, as the bench's), which take the builds
    // that combine x and y only, and whose chunks allow forward differencing's blocks (a unit
    // test in src/gpu/uniform.rs holds that choice).
    s.rational = 0.0;
    s.three_d = 0.0;
    s.intervals = false;
    s.offset = 500.0;
    let plane = random_segments(&s);
    // 33 samples: one vertex per invocation; 36, 48 and 64: blocks of 4 and 16 (forward
    // differencing anchored every 4, 8 or 16 vertices, within every chunk).
    let methods = [Method::DeCasteljau, Method::Horner, Method::ForwardChunked];
    for (segs, (method, samples)) in [&mixed, &plane].into_iter().flat_map(|segs| {
        methods
            .into_iter()
            .flat_map(move |m| [33, 36, 48, 64].map(move |n| (segs, (m, n))))
    }) {
        let segs = segs.as_slice();
        let request = Request::uniform(samples).method(method);
        let gpu = engine
            .evaluate(&ctx.device, &ctx.queue, segs, &request)
            .unwrap();
        let reference = casteljau::evaluate_cpu(segs, &request).unwrap();
        let batches = plan(segs, &request, engine.max_binding_bytes()).unwrap();
        let worst_twin = worst_vs_twin(Kernel::for_method(method), &batches, &gpu, segs);
        let errs = relative_errors(segs, &gpu, &reference);
        let worst = errs.iter().copied().fold(0.0, f64::max);
        let name = method.name();
        eprintln!("{name}, {samples} samples: vs twin {worst_twin:.3e}, vs f64 {worst:.3e}");
        assert!(worst_twin <= 1e-6, "{name}: GPU vs twin {worst_twin:e}");
        let limit = if method.is_forward() {
            casteljau::eval::FORWARD_TARGET
        } else {
            1e-5
        };
        assert!(
            worst > 0.0 && worst <= limit,
            "{name}: GPU vs f64 {worst:e}"
        );
    }
}

/// Every specialized build turned off in turn gives the curves its general build gives: the same
/// vertex counts and positions within f32 rounding for the uniform kernels (every method, with
/// and without attributes and explicit parameters), the same lines within the tolerance for
/// the adaptive engine, on plane polynomial cubics and on mixed degrees, weights and dimensions.
#[test]
fn every_variant_turned_off_draws_the_same_curves() {
    use casteljau::gpu::{AdaptiveEngine, Variants};
    use casteljau::tolerance::FlattenOptions;
    let Some(ctx) = common::gpu("every_variant_turned_off_draws_the_same_curves") else {
        return;
    };
    let (device, queue) = (&ctx.device, &ctx.queue);
    let mut plane = spec(300, 41);
    (plane.min_degree, plane.max_degree) = (3, 3);
    (plane.rational, plane.three_d, plane.intervals) = (0.0, 0.0, false);
    let mut mixed = spec(300, 42);
    (mixed.max_degree, mixed.intervals) = (9, false);
    let inputs = [random_segments(&plane), random_segments(&mixed)];
    let requests = [
        Request::uniform(64),
        Request::uniform(64).method(Method::Horner),
        Request::uniform(64).method(Method::ForwardChunked),
        Request::uniform(33).attributes(AttributeSet::ALL),
        Request::params(vec![0.0, 0.3, 0.7, 1.0]),
    ];
    let options = FlattenOptions::tolerance(0.25);
    let engines = |v: Variants| {
        let o = EngineOptions::default().variants(v);
        (
            UniformEngine::with_options(device, o).unwrap(),
            AdaptiveEngine::with_options(device, o).unwrap(),
        )
    };
    let (uniform, adaptive) = engines(Variants::ALL);
    for name in Variants::NAMES {
        let (u, a) = engines(Variants::ALL.without(name).unwrap());
        for segs in &inputs {
            for request in &requests {
                let want = uniform.evaluate(device, queue, segs, request).unwrap();
                let got = u.evaluate(device, queue, segs, request).unwrap();
                let worst = relative_errors(segs, &got, &want)
                    .into_iter()
                    .fold(0.0, f64::max);
                assert!(
                    worst < 1e-5,
                    "without {name}: {request:?} differs by {worst:e}"
                );
            }
            let want = adaptive.flatten(device, queue, segs, &options).unwrap();
            let got = a.flatten(device, queue, segs, &options).unwrap();
            let lines = |f: &casteljau::tolerance::Flattening| -> usize {
                f.tessellation.segments.iter().map(|s| s.points.len()).sum()
            };
            assert_eq!(lines(&got), lines(&want), "without {name}: adaptive lines");
            for (s, g) in segs.iter().zip(&got.tessellation.segments) {
                let d = casteljau::tolerance::measured_deviation(s, g, 8);
                assert!(d <= 0.25, "without {name}: deviation {d}");
            }
        }
    }
    assert!(Variants::ALL.without("wide").is_err());
}
