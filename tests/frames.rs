//! Renderer-style use: GPU resources reused across frames. A warm frame (no larger than an
//! earlier one) creates no buffer, bind group or pipeline, counted by the engines' own
//! statistics, and the reused buffers give the same vertices as a fresh blocking call.

mod common;

use casteljau::gpu::{
    AdaptiveEngine, AdaptiveFrame, PackedCurve, PositionFormat, UniformEngine, UniformFrame,
};
use casteljau::tolerance::FlattenOptions;
use casteljau::{BezierCurve, Request, Segment};
use glam::DVec2;

/// `count` cubics in a grid, bent by `phase` (frames repeat every 4 phases).
fn animated(count: usize, phase: usize) -> Vec<PackedCurve> {
    let a = (phase % 4) as f32 * 0.7;
    (0..count)
        .map(|i| {
            let (x, y) = ((i % 100) as f32 * 12.0, (i / 100) as f32 * 12.0);
            let bend = 6.0 * (a + i as f32 * 0.01).sin();
            PackedCurve::cubic(
                [x, y],
                [x + 3.0, y + bend],
                [x + 7.0, y - bend],
                [x + 10.0, y + 1.0],
            )
        })
        .collect()
}

fn segments(curves: &[PackedCurve]) -> Vec<Segment> {
    curves
        .iter()
        .map(|c| {
            let p: Vec<DVec2> = c
                .points
                .iter()
                .map(|p| DVec2::new(p[0].into(), p[1].into()))
                .collect();
            BezierCurve::new_2d(&p).unwrap().into()
        })
        .collect()
}

fn submit(
    ctx: &casteljau::gpu::GpuContext,
    record: impl FnOnce(&mut casteljau::wgpu::CommandEncoder),
) {
    let mut encoder = ctx.device.create_command_encoder(&Default::default());
    record(&mut encoder);
    ctx.queue.submit([encoder.finish()]);
}

#[test]
fn warm_uniform_frames_create_no_gpu_objects() {
    let Some(ctx) = common::gpu("warm_uniform_frames_create_no_gpu_objects") else {
        return;
    };
    let (device, queue) = (&ctx.device, &ctx.queue);
    let engine = UniformEngine::new(device).unwrap();
    let built = engine.stats();
    assert!(built.pipelines > 0 && built.buffers > 0);
    let request = Request::uniform(32);
    let mut frame = UniformFrame::new();
    for phase in 0..2 {
        let curves = animated(2_000, phase);
        engine
            .prepare(device, queue, &mut frame, &curves, &request)
            .unwrap();
        submit(&ctx, |e| engine.record(e, &frame));
    }
    let cold = engine.stats() - built;
    assert!(
        cold.buffers > 0 && cold.bind_groups > 0,
        "the first frame allocates: {cold:?}"
    );
    let warm = engine.stats();
    for phase in 2..12 {
        // Packed and general input, and a smaller frame, all reuse the same buffers.
        let curves = animated(if phase == 7 { 500 } else { 2_000 }, phase);
        if phase % 2 == 0 {
            engine
                .prepare(device, queue, &mut frame, &curves, &request)
                .unwrap();
        } else {
            engine
                .prepare(device, queue, &mut frame, &segments(&curves), &request)
                .unwrap();
        }
        submit(&ctx, |e| engine.record(e, &frame));
    }
    let created = engine.stats() - warm;
    assert_eq!(
        created.total(),
        0,
        "warm frames created GPU objects: {created:?}"
    );
    // The reused buffers hold this frame's vertices: the same as a fresh blocking evaluation.
    let curves = animated(2_000, 5);
    let segs = segments(&curves);
    engine
        .prepare(device, queue, &mut frame, &curves, &request)
        .unwrap();
    submit(&ctx, |e| engine.record(e, &frame));
    let reused = engine
        .read_tessellation(device, queue, &frame, &segs, &request)
        .unwrap();
    let fresh = engine.evaluate(device, queue, &segs, &request).unwrap();
    assert_eq!(reused, fresh);
    // One indirect draw per segment, matching the ranges.
    let chunk = frame.chunks().next().unwrap();
    assert_eq!(chunk.ranges.len(), 2_000);
    assert_eq!(chunk.ranges[3], (3 * 32, 32));
}

/// A renderer's 2D frames with vec2 positions: every method, packed and general input, explicit
/// parameters and attributes read back as the vec4 frames do (z = 0, w = 1), in buffers of
/// half the size, and warm vec2 frames create nothing; a 3D segment is refused, named.
#[test]
fn vec2_uniform_frames_hold_what_vec4_frames_hold() {
    let Some(ctx) = common::gpu("vec2_uniform_frames_hold_what_vec4_frames_hold") else {
        return;
    };
    let (device, queue) = (&ctx.device, &ctx.queue);
    let engine = UniformEngine::new(device).unwrap();
    let curves = animated(1_000, 1);
    let mut segs = segments(&curves);
    // Higher degrees and rational curves beside the cubics (the general builds).
    for i in 0..50 {
        let x = i as f64 * 3.0;
        let p: Vec<DVec2> = (0..6)
            .map(|k| DVec2::new(x + k as f64, (k * k) as f64 * 0.3))
            .collect();
        segs.push(BezierCurve::new_2d(&p).unwrap().into());
        let w = [1.0, 2.5, 0.5];
        segs.push(
            casteljau::RationalBezier::new_2d(&p[..3], &w)
                .unwrap()
                .into(),
        );
    }
    let explicit = casteljau::Sampling::Params(vec![0.0, 0.1, 0.35, 0.5, 0.9, 1.0]);
    let attributes = casteljau::AttributeSet::ALL;
    let (mut four, mut two) = (
        UniformFrame::new(),
        UniformFrame::new().with_positions(PositionFormat::Vec2),
    );
    assert_eq!(two.position_format(), PositionFormat::Vec2);
    for method in casteljau::Method::ALL {
        // Forward differencing writes t only and takes no explicit parameters.
        let forward = method.is_forward();
        let attributes = match forward {
            true => casteljau::AttributeSet {
                t: true,
                ..casteljau::AttributeSet::NONE
            },
            false => attributes,
        };
        let mut requests = vec![
            Request::uniform(24).method(method),
            Request::uniform(9).method(method).attributes(attributes),
        ];
        if !forward {
            requests.push(
                Request::uniform(2)
                    .method(method)
                    .sampling(explicit.clone()),
            );
        }
        for request in requests {
            for frame in [&mut four, &mut two] {
                engine
                    .prepare(device, queue, frame, &segs, &request)
                    .unwrap();
                submit(&ctx, |e| engine.record(e, frame));
            }
            let want = engine
                .read_tessellation(device, queue, &four, &segs, &request)
                .unwrap();
            let got = engine
                .read_tessellation(device, queue, &two, &segs, &request)
                .unwrap();
            assert_eq!(got, want, "{method:?}");
            assert!(two.chunks().all(|c| c.format == PositionFormat::Vec2));
            let bytes = |f: &UniformFrame| f.chunks().map(|c| c.positions.size()).sum::<u64>();
            assert!(2 * bytes(&two) <= bytes(&four) + 512 * two.chunks().len() as u64);
        }
    }
    // Packed input, warm: nothing created.
    let request = Request::uniform(24);
    engine
        .prepare(device, queue, &mut two, &curves, &request)
        .unwrap();
    submit(&ctx, |e| engine.record(e, &two));
    let warm = engine.stats();
    for phase in 2..5 {
        let curves = animated(1_000, phase);
        engine
            .prepare(device, queue, &mut two, &curves, &request)
            .unwrap();
        submit(&ctx, |e| engine.record(e, &two));
    }
    let created = engine.stats() - warm;
    assert_eq!(created.total(), 0, "warm vec2 frames created: {created:?}");
    let segs4 = segments(&animated(1_000, 4));
    let got = engine
        .read_tessellation(device, queue, &two, &segs4, &request)
        .unwrap();
    assert_eq!(
        got,
        engine.evaluate(device, queue, &segs4, &request).unwrap()
    );
    let mut space = segs.clone();
    space[7] = BezierCurve::new_3d(&[glam::DVec3::ZERO, glam::DVec3::ONE])
        .unwrap()
        .into();
    let e = engine
        .prepare(device, queue, &mut two, &space, &request)
        .unwrap_err();
    assert!(
        e.to_string().contains("segment 7") && e.to_string().contains("vec2"),
        "{e}"
    );
    assert_eq!(two.chunks().len(), 0);
}

/// A prepared frame turned to vec2 positions is empty until prepared again: recording it draws
/// nothing (no build of the other format is looked for), and the next prepare fills it.
#[test]
fn a_frame_turned_to_vec2_is_empty_until_prepared() {
    let Some(ctx) = common::gpu("a_frame_turned_to_vec2_is_empty_until_prepared") else {
        return;
    };
    let (device, queue) = (&ctx.device, &ctx.queue);
    let curves = animated(200, 1);
    let vec2 = PositionFormat::Vec2;
    let adaptive = AdaptiveEngine::new(device).unwrap();
    let options = FlattenOptions::tolerance(0.1);
    let mut frame = AdaptiveFrame::for_drawing();
    adaptive
        .prepare(device, queue, &mut frame, &curves, &options)
        .unwrap();
    let mut frame = frame.with_positions(vec2);
    assert_eq!(frame.chunks().len(), 0);
    submit(&ctx, |e| adaptive.record(e, &frame));
    adaptive
        .prepare(device, queue, &mut frame, &curves, &options)
        .unwrap();
    submit(&ctx, |e| adaptive.record(e, &frame));
    assert!(frame.chunks().len() > 0 && frame.chunks().all(|c| c.format == vec2));
    let uniform = UniformEngine::new(device).unwrap();
    let request = Request::uniform(16);
    let mut frame = UniformFrame::new();
    uniform
        .prepare(device, queue, &mut frame, &curves, &request)
        .unwrap();
    let mut frame = frame.with_positions(vec2);
    assert_eq!((frame.chunks().len(), frame.vertex_count()), (0, 0));
    submit(&ctx, |e| uniform.record(e, &frame));
    uniform
        .prepare(device, queue, &mut frame, &curves, &request)
        .unwrap();
    submit(&ctx, |e| uniform.record(e, &frame));
    assert_eq!(frame.vertex_count(), 200 * 16);
    let strokes = casteljau::gpu::StrokeEngine::new(device).unwrap();
    let style = casteljau::stroke::StrokeStyle::width(1.0);
    let subs = subpaths(1);
    let mut frame = casteljau::gpu::StrokeFrame::new();
    strokes
        .prepare(device, queue, &mut frame, &[(&subs, &style)], &options)
        .unwrap();
    let mut frame = frame.with_positions(vec2);
    assert_eq!(frame.chunks().len(), 0);
    submit(&ctx, |e| strokes.record(e, &frame));
    assert!(strokes.read_back(device, queue, &frame).unwrap().is_empty());
    strokes
        .prepare(device, queue, &mut frame, &[(&subs, &style)], &options)
        .unwrap();
    submit(&ctx, |e| strokes.record(e, &frame));
    assert!(!strokes.read_back(device, queue, &frame).unwrap().is_empty());
}

#[test]
fn warm_adaptive_frames_create_no_gpu_objects() {
    let Some(ctx) = common::gpu("warm_adaptive_frames_create_no_gpu_objects") else {
        return;
    };
    let (device, queue) = (&ctx.device, &ctx.queue);
    let engine = AdaptiveEngine::new(device).unwrap();
    let options = FlattenOptions::tolerance(0.1);
    // Positions as vec4, and as vec2 in a frame for drawing (their builds made on first use).
    let vec2 = AdaptiveFrame::for_drawing().with_positions(PositionFormat::Vec2);
    for mut frame in [AdaptiveFrame::new(), vec2] {
        // Warm-up: one period of the animation.
        for phase in 0..4 {
            engine
                .prepare(device, queue, &mut frame, &animated(1_000, phase), &options)
                .unwrap();
            submit(&ctx, |e| engine.record(e, &frame));
        }
        let warm = engine.stats();
        for phase in 4..16 {
            engine
                .prepare(device, queue, &mut frame, &animated(1_000, phase), &options)
                .unwrap();
            submit(&ctx, |e| engine.record(e, &frame));
        }
        let created = engine.stats() - warm;
        assert_eq!(
            created.total(),
            0,
            "warm {:?} frames created GPU objects: {created:?}",
            frame.position_format()
        );
    }
    let mut frame = AdaptiveFrame::new();
    let segs = segments(&animated(1_000, 2));
    engine
        .prepare(device, queue, &mut frame, &segs, &options)
        .unwrap();
    submit(&ctx, |e| engine.record(e, &frame));
    let reused = engine.read_back(device, queue, &frame).unwrap();
    let fresh = engine.flatten(device, queue, &segs, &options).unwrap();
    assert_eq!(
        reused, fresh,
        "reused buffers give other vertices than a fresh flatten"
    );
}

#[test]
fn blocking_calls_in_a_callers_frame_reuse_it() {
    let Some(ctx) = common::gpu("blocking_calls_in_a_callers_frame_reuse_it") else {
        return;
    };
    let (device, queue) = (&ctx.device, &ctx.queue);
    // Block after block, as `casteljau eval` and `tessellate` stream: once the frame has seen
    // one period of the animation, `evaluate_in` and `flatten_in` create no GPU object, and they
    // give what the fresh blocking calls give.
    let engine = UniformEngine::new(device).unwrap();
    let adaptive = AdaptiveEngine::new(device).unwrap();
    let request = Request::uniform(33);
    let options = FlattenOptions::tolerance(0.1);
    let (mut frame, mut aframe) = (UniformFrame::new(), AdaptiveFrame::new());
    for phase in 0..4 {
        let segs = segments(&animated(500, phase));
        engine
            .evaluate_in(device, queue, &mut frame, &segs, &request)
            .unwrap();
        adaptive
            .flatten_in(device, queue, &mut aframe, &segs, &options)
            .unwrap();
    }
    let (warm, awarm) = (engine.stats(), adaptive.stats());
    let reused: Vec<_> = (4..8)
        .map(|phase| {
            let segs = segments(&animated(500, phase));
            let u = engine.evaluate_in(device, queue, &mut frame, &segs, &request);
            let a = adaptive.flatten_in(device, queue, &mut aframe, &segs, &options);
            (segs, u.unwrap(), a.unwrap())
        })
        .collect();
    let (created, acreated) = (engine.stats() - warm, adaptive.stats() - awarm);
    assert_eq!(
        created.total(),
        0,
        "evaluate_in created GPU objects: {created:?}"
    );
    assert_eq!(
        acreated.total(),
        0,
        "flatten_in created GPU objects: {acreated:?}"
    );
    for (segs, u, a) in reused {
        assert_eq!(u, engine.evaluate(device, queue, &segs, &request).unwrap());
        assert_eq!(a, adaptive.flatten(device, queue, &segs, &options).unwrap());
    }
}

#[test]
fn packed_curves_are_checked_and_convert_from_peers() {
    let bad = PackedCurve::cubic([0.0, 0.0], [f32::NAN, 1.0], [2.0, 1.0], [3.0, 0.0]);
    let e = Segment::try_from(&bad).unwrap_err();
    assert!(e.to_string().contains("control point 1"), "{e}");
    let w = PackedCurve::rational_quadratic([[0.0, 0.0], [1.0, 1.0], [2.0, 0.0]], [1.0, 0.0, 1.0]);
    assert!(w.validate().unwrap_err().to_string().contains("weight 1"));
    let k: PackedCurve =
        kurbo::CubicBez::new((0.0, 0.0), (1.0, 2.0), (3.0, 2.0), (4.0, 0.0)).into();
    let l: PackedCurve = lyon_geom::CubicBezierSegment {
        from: lyon_geom::point(0.0f32, 0.0),
        ctrl1: lyon_geom::point(1.0, 2.0),
        ctrl2: lyon_geom::point(3.0, 2.0),
        to: lyon_geom::point(4.0, 0.0),
    }
    .into();
    assert_eq!(k, l);
    let q: PackedCurve = kurbo::QuadBez::new((0.0, 0.0), (1.0, 2.0), (2.0, 0.0)).into();
    let s = Segment::try_from(&q).unwrap();
    use casteljau::Curve;
    assert!((s.eval(0.5) - glam::DVec3::new(1.0, 1.0, 0.0)).length() < 1e-12);
    // A GPU frame rejects the bad curve by index.
    let Some(ctx) = common::gpu("packed_curves_are_checked_and_convert_from_peers") else {
        return;
    };
    let engine = UniformEngine::new(&ctx.device).unwrap();
    let mut frame = UniformFrame::new();
    let e = engine
        .prepare(
            &ctx.device,
            &ctx.queue,
            &mut frame,
            &[k, k, bad],
            &Request::uniform(8),
        )
        .unwrap_err();
    assert!(e.to_string().starts_with("segment 2:"), "{e}");
}

/// A renderer's frame may have nothing to draw: every engine takes an empty input, gives an
/// empty result, and the next frame with curves is right.
#[test]
fn empty_frames_are_empty_and_the_next_frame_is_right() {
    let Some(ctx) = common::gpu("empty_frames_are_empty_and_the_next_frame_is_right") else {
        return;
    };
    let (device, queue) = (&ctx.device, &ctx.queue);
    let request = Request::uniform(16);
    let options = FlattenOptions::tolerance(0.1);
    let uniform = UniformEngine::new(device).unwrap();
    let adaptive = AdaptiveEngine::new(device).unwrap();
    let stroke = casteljau::gpu::StrokeEngine::new(device).unwrap();
    let none: &[Segment] = &[];
    let t = uniform.evaluate(device, queue, none, &request).unwrap();
    assert!(t.segments.is_empty());
    let f = adaptive.flatten(device, queue, none, &options).unwrap();
    assert!(f.tessellation.segments.is_empty() && f.capped.is_empty());
    let style = casteljau::stroke::StrokeStyle::width(2.0);
    let tris = stroke.stroke(device, queue, &[], &style, &options).unwrap();
    assert!(tris.is_empty());
    // Empty frames in reused frames, then a frame with curves.
    let mut uf = UniformFrame::new();
    let mut af = AdaptiveFrame::new();
    uniform
        .prepare(device, queue, &mut uf, none, &request)
        .unwrap();
    submit(&ctx, |e| uniform.record(e, &uf));
    adaptive
        .prepare(device, queue, &mut af, none, &options)
        .unwrap();
    submit(&ctx, |e| adaptive.record(e, &af));
    let segs = segments(&animated(300, 1));
    uniform
        .prepare(device, queue, &mut uf, &segs, &request)
        .unwrap();
    submit(&ctx, |e| uniform.record(e, &uf));
    let reused = uniform
        .read_tessellation(device, queue, &uf, &segs, &request)
        .unwrap();
    assert_eq!(
        reused,
        uniform.evaluate(device, queue, &segs, &request).unwrap()
    );
    adaptive
        .prepare(device, queue, &mut af, &segs, &options)
        .unwrap();
    submit(&ctx, |e| adaptive.record(e, &af));
    let walked = adaptive.read_back(device, queue, &af).unwrap();
    assert_eq!(
        walked,
        adaptive.flatten(device, queue, &segs, &options).unwrap()
    );
    assert_eq!(walked.tessellation.segments.len(), 300);
}

/// 100 subpaths of ten joined cubics, bent by `phase` as in `animated`, every other one closed.
fn subpaths(phase: usize) -> Vec<casteljau::stroke::Subpath> {
    let a = (phase % 4) as f64 * 0.7;
    (0..100)
        .map(|i| {
            let start = DVec2::new(0.0, i as f64 * 12.0);
            let mut at = start;
            let segments = (0..10)
                .map(|k| {
                    let bend = 6.0 * (a + (i * 10 + k) as f64 * 0.01).sin();
                    let p = [
                        at,
                        at + DVec2::new(3.0, bend),
                        at + DVec2::new(7.0, -bend),
                        at + DVec2::new(10.0, 1.0),
                    ];
                    at = p[3];
                    BezierCurve::new_2d(&p).unwrap().into()
                })
                .collect();
            casteljau::stroke::Subpath {
                start,
                segments,
                closed: i % 2 == 1,
            }
        })
        .collect()
}

#[test]
fn warm_stroke_frames_create_no_gpu_objects() {
    let Some(ctx) = common::gpu("warm_stroke_frames_create_no_gpu_objects") else {
        return;
    };
    let (device, queue) = (&ctx.device, &ctx.queue);
    let engine = casteljau::gpu::StrokeEngine::new(device).unwrap();
    let built = engine.stats();
    assert!(built.pipelines > 0);
    let options = FlattenOptions::tolerance(0.05);
    let round = casteljau::stroke::StrokeStyle::width(2.0)
        .join(casteljau::stroke::Join::Round)
        .cap(casteljau::stroke::Cap::Round);
    let miter = casteljau::stroke::StrokeStyle::width(1.0);
    let mut frame = casteljau::gpu::StrokeFrame::new();
    let draw = |frame: &mut casteljau::gpu::StrokeFrame, subs: &[casteljau::stroke::Subpath]| {
        let (a, b) = subs.split_at(subs.len() / 2);
        engine
            .prepare(device, queue, frame, &[(a, &round), (b, &miter)], &options)
            .unwrap();
        submit(&ctx, |e| engine.record(e, frame));
    };
    for phase in 0..4 {
        draw(&mut frame, &subpaths(phase));
    }
    let cold = engine.stats() - built;
    assert!(cold.buffers > 0 && cold.bind_groups > 0, "{cold:?}");
    let warm = engine.stats();
    for phase in 4..8 {
        draw(&mut frame, &subpaths(phase));
    }
    let created = engine.stats() - warm;
    assert_eq!(
        created.total(),
        0,
        "warm stroke frames created GPU objects: {created:?}"
    );
    // The reused frame draws what a fresh frame draws.
    let subs = subpaths(5);
    draw(&mut frame, &subs);
    let reused = engine.read_back(device, queue, &frame).unwrap();
    let mut fresh = casteljau::gpu::StrokeFrame::new();
    draw(&mut fresh, &subs);
    assert_eq!(reused, engine.read_back(device, queue, &fresh).unwrap());
    assert!(!reused.is_empty());
    // Triangles as vec2: the same vertices in half the bytes; warm frames create nothing.
    let mut two = casteljau::gpu::StrokeFrame::new().with_positions(PositionFormat::Vec2);
    for phase in 0..4 {
        draw(&mut two, &subpaths(phase));
    }
    let warm = engine.stats();
    for phase in 4..8 {
        draw(&mut two, &subpaths(phase));
    }
    let created = engine.stats() - warm;
    assert_eq!(
        created.total(),
        0,
        "warm vec2 stroke frames created: {created:?}"
    );
    draw(&mut two, &subs);
    assert_eq!(engine.read_back(device, queue, &two).unwrap(), reused);
    assert!(two.chunks().all(|c| c.format == PositionFormat::Vec2));
    let bytes =
        |f: &casteljau::gpu::StrokeFrame| f.chunks().map(|c| c.triangles.size()).sum::<u64>();
    let mut fresh2 = casteljau::gpu::StrokeFrame::new().with_positions(PositionFormat::Vec2);
    draw(&mut fresh2, &subs);
    assert!(2 * bytes(&fresh2) <= bytes(&fresh) + 512 * fresh2.chunks().len() as u64);
}

/// Every engine runs on a device made with `wgpu::Limits::default()` — what most renderers and
/// every browser's WebGPU give (8 storage buffers per stage, 128 MiB bindings) — and draws there
/// what it draws on a device with the adapter's limits: uniform kernels, adaptive flattening
/// with attributes at every degree (its evaluation pass per vertex included), strokes, the
/// SVG fill.
#[test]
fn every_engine_runs_on_a_device_with_default_limits() {
    use casteljau::gpu::{GpuContext, StrokeEngine};
    use casteljau::validate::random::{random_segments, RandomSpec};
    let Some(full) = common::gpu("every_engine_runs_on_a_device_with_default_limits") else {
        return;
    };
    let small = GpuContext::headless_with_limits(casteljau::wgpu::Limits::default()).unwrap();
    assert_eq!(
        small.device.limits().max_storage_buffers_per_shader_stage,
        8
    );
    let mut spec = RandomSpec::default();
    (spec.count, spec.seed, spec.intervals) = (400, 7, false);
    let segs = random_segments(&spec);
    let request = Request::uniform(17).attributes(casteljau::AttributeSet::ALL);
    let uniform = |ctx: &GpuContext| {
        let e = UniformEngine::new(&ctx.device).unwrap();
        e.evaluate(&ctx.device, &ctx.queue, &segs, &request)
            .unwrap()
    };
    assert_eq!(uniform(&small), uniform(&full));
    let options = FlattenOptions::tolerance(0.1).attributes(casteljau::AttributeSet::ALL);
    let adaptive = |ctx: &GpuContext| {
        let e = AdaptiveEngine::new(&ctx.device).unwrap();
        e.flatten(&ctx.device, &ctx.queue, &segs, &options).unwrap()
    };
    let flat = adaptive(&small);
    assert_eq!(flat, adaptive(&full));
    // And those are right: every segment within the tolerance, spanning its interval.
    for (seg, s) in segs.iter().zip(&flat.tessellation.segments) {
        assert_eq!(
            (s.t[0], *s.t.last().unwrap()),
            casteljau::Curve::interval(seg)
        );
        assert!(casteljau::tolerance::measured_deviation(seg, s, 8) <= 0.1);
    }
    assert!(
        segs.iter().any(|s| casteljau::Curve::degree(s) > 7),
        "the per-vertex pass runs"
    );
    let plane: Vec<Segment> = segments(&animated(200, 1));
    let subpaths = [casteljau::stroke::Subpath::open(plane)];
    let style = casteljau::stroke::StrokeStyle::width(3.0);
    let stroke = |ctx: &GpuContext| {
        let e = StrokeEngine::new(&ctx.device).unwrap();
        let o = FlattenOptions::tolerance(0.05);
        e.stroke(&ctx.device, &ctx.queue, &subpaths, &style, &o)
            .unwrap()
    };
    let tris = stroke(&small);
    assert!(!tris.is_empty());
    assert_eq!(tris, stroke(&full));
    let svg = r#"<svg xmlns="http://www.w3.org/2000/svg" width="64" height="48"><circle cx="30" cy="24" r="18" fill="teal" stroke="navy" stroke-width="3" stroke-dasharray="5 2"/><rect x="4" y="4" width="20" height="12" fill="orange" opacity="0.5"/></svg>"#;
    let drawing = casteljau::raster::parse_svg(svg, "limits.svg").unwrap();
    let mut o = casteljau::raster::RasterOptions::default();
    (o.width, o.height) = (64, 48);
    let fitted = casteljau::raster::fit(&drawing, 64, 48).unwrap();
    let render = |ctx: &GpuContext| {
        let r = casteljau::raster::PathRenderer::new(&ctx.device).unwrap();
        r.render(ctx, &fitted, &o).unwrap()
    };
    assert_eq!(render(&small), render(&full));
}
