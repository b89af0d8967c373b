use super::*;
use crate::gpu::context::test_gpu;
use crate::validate::random::{random_segments, RandomSpec};

#[test]
fn gpu_matches_its_twin_and_the_cpu_reference() {
    let Some(ctx) = test_gpu("gpu_matches_its_twin_and_the_cpu_reference") else {
        return;
    };
    let engine = AdaptiveEngine::new(&ctx.device).unwrap();
    let spec = RandomSpec {
        count: 400,
        seed: 31,
        max_degree: 7,
        offset: 500.0,
        rational: 0.4,
        three_d: 0.3,
        intervals: false,
        ..Default::default()
    };
    let segs = random_segments(&spec);
    let options = FlattenOptions::tolerance(0.25);
    let gpu = engine
        .flatten(&ctx.device, &ctx.queue, &segs, &options)
        .unwrap()
        .tessellation;
    let plan = tolerance::plan_pieces(&segs, &options, tolerance::GPU_EPS, true).unwrap();
    // Pieces with a closed form run the closed forms' walk, the others the hull walk.
    let (walked, hulls): (Vec<_>, Vec<_>) = plan
        .pieces
        .iter()
        .cloned()
        .partition(|p| p.form != tolerance::walk::WalkForm::Hull);
    assert!(!walked.is_empty() && !hulls.is_empty());
    let (pieces, points) = pack_pieces(&walked);
    let params = adaptive_params(pieces.len() as u32, &options);
    let walk_twin = crate::gpu::twin::flatten_walk(params, pieces, points, false);
    let (pieces, points) = pack_pieces(&hulls);
    let params = adaptive_params(pieces.len() as u32, &options);
    let twin = crate::gpu::twin::flatten_walk(params, pieces, points, true);
    let cpu = tolerance::flatten_cpu(&segs, &options)
        .unwrap()
        .tessellation;
    let gpu_lines: usize = gpu.segments.iter().map(|s| s.points.len() - 1).sum();
    let twin_lines: usize = twin
        .counts
        .iter()
        .chain(&walk_twin.counts)
        .map(|c| *c as usize - 1)
        .sum();
    let cpu_lines: usize = cpu.segments.iter().map(|s| s.points.len() - 1).sum();
    eprintln!("lines: GPU {gpu_lines}, f32 twin {twin_lines}, f64 reference {cpu_lines}");
    // f32 rounding may move a piece's count across a threshold; the totals stay within 1 %.
    assert!(
        gpu_lines.abs_diff(twin_lines) * 100 <= twin_lines,
        "GPU {gpu_lines} vs twin {twin_lines}"
    );
    assert!(
        gpu_lines.abs_diff(cpu_lines) * 100 <= cpu_lines,
        "GPU {gpu_lines} vs reference {cpu_lines}"
    );
    // Each piece's draw starts at its slots, and every vertex it draws was written (w = 1;
    // the slots start as zeros), whether by the walk or by an evaluation pass.
    for b in [&twin, &walk_twin] {
        for (i, d) in b.draws.iter().enumerate() {
            assert_eq!(
                (d.vertex_count, d.first_vertex),
                (b.counts[i], b.chord_offsets[i])
            );
            let first = d.first_vertex as usize;
            let drawn = &b.positions[first..first + d.vertex_count as usize];
            assert!(drawn.iter().all(|v| v[3] == 1.0), "piece {i}");
        }
    }
    assert!(walk_twin.status.iter().any(|s| s & STATUS_PLACED != 0));
    assert!(walk_twin.status.iter().any(|s| s & STATUS_WALK != 0));
    assert!(twin.status.iter().any(|s| s & STATUS_WALK != 0));
}

/// Plane polynomial input (z = 0, weights 1: lines, quadratics and cubics in 2D) takes the
/// plane builds, made on its first frame; the GPU walks as its twin does and keeps the
/// tolerance.
#[test]
fn plane_batches_take_the_plane_builds_and_match_the_twin() {
    let Some(ctx) = test_gpu("plane_batches_take_the_plane_builds_and_match_the_twin") else {
        return;
    };
    let engine = AdaptiveEngine::new(&ctx.device).unwrap();
    let segs = random_segments(&RandomSpec {
        count: 400,
        seed: 5,
        min_degree: 1,
        max_degree: 3,
        offset: 500.0,
        rational: 0.0,
        three_d: 0.0,
        intervals: false,
        ..Default::default()
    });
    let options = FlattenOptions::tolerance(0.25);
    let before = engine.stats().pipelines;
    let gpu = engine
        .flatten(&ctx.device, &ctx.queue, &segs, &options)
        .unwrap()
        .tessellation;
    assert_eq!(engine.stats().pipelines, before + 2, "the plane builds");
    let plan = tolerance::plan_pieces(&segs, &options, tolerance::GPU_EPS, true).unwrap();
    assert!(plan.pieces.iter().all(plane_piece));
    let (pieces, points) = pack_pieces(&plan.pieces);
    let params = adaptive_params(pieces.len() as u32, &options);
    let twin = crate::gpu::twin::flatten_walk(params, pieces, points, false);
    let gpu_lines: usize = gpu.segments.iter().map(|s| s.points.len() - 1).sum();
    let twin_lines: usize = twin.counts.iter().map(|c| *c as usize - 1).sum();
    eprintln!("plane lines: GPU {gpu_lines}, f32 twin {twin_lines}");
    assert!(
        gpu_lines.abs_diff(twin_lines) * 100 <= twin_lines,
        "GPU {gpu_lines} vs twin {twin_lines}"
    );
    let worst = segs
        .iter()
        .zip(&gpu.segments)
        .map(|(s, o)| tolerance::measured_deviation(s, o, 16))
        .fold(0.0, f64::max);
    assert!(worst <= 0.25, "worst deviation {worst}");
    // A second frame makes nothing.
    engine
        .flatten(&ctx.device, &ctx.queue, &segs, &options)
        .unwrap();
    assert_eq!(engine.stats().pipelines, before + 2);
}

/// Each chunk's draw arguments and the vertices they draw, read from the GPU buffers.
fn drawn(ctx: &crate::gpu::GpuContext, frame: &AdaptiveFrame) -> Vec<(DrawArgs, Vec<[f32; 4]>)> {
    let (device, queue) = (&ctx.device, &ctx.queue);
    let mut out = Vec::new();
    for c in frame.chunks() {
        let mut encoder = device.create_command_encoder(&Default::default());
        let draws = util::staging_copy(device, &mut encoder, c.draws);
        let positions = util::staging_copy(device, &mut encoder, c.positions);
        queue.submit([encoder.finish()]);
        let draws: Vec<DrawArgs> =
            bytemuck::cast_slice(&util::map_read(device, &draws).unwrap()).to_vec();
        let positions = c.format.read(&util::map_read(device, &positions).unwrap());
        for d in &draws[..c.pieces.len()] {
            let first = d.first_vertex as usize;
            out.push((
                *d,
                positions[first..first + d.vertex_count as usize].to_vec(),
            ));
        }
    }
    out
}

/// The plane walk stores x and y only: a slot's positions get z = 0 and w = 1 when made,
/// and again when a batch of another kind (cubics in space, whose passes write z) had them.
/// Through plane, space, plane and plane input in one frame, every frame draws what a fresh
/// frame draws, and every vertex of a plane batch ends in z = 0, w = 1.
/// `batches` packs each batch into its slot as it cuts them: on mixed input that comes out
/// of class order (the sorted retry) and in small bindings (many batches), every used
/// slot's packing is that of its pieces in the sorted plan, packed alone.
#[test]
fn each_batch_is_packed_as_its_pieces_of_the_sorted_plan() {
    let Some(ctx) = test_gpu("each_batch_is_packed_as_its_pieces_of_the_sorted_plan") else {
        return;
    };
    let (device, queue) = (&ctx.device, &ctx.queue);
    let engine = AdaptiveEngine::with_options(
        device,
        EngineOptions::default().max_binding_bytes(32 * 1024),
    )
    .unwrap();
    let segs = random_segments(&RandomSpec {
        count: 3000,
        seed: 23,
        max_degree: 7,
        rational: 0.3,
        three_d: 0.3,
        ..Default::default()
    });
    let options = FlattenOptions::tolerance(0.05);
    let classes = |pieces: &[tolerance::PieceSpec]| -> Vec<usize> {
        pieces.iter().map(piece_class).collect()
    };
    let planned = tolerance::plan_pieces(&segs, &options, tolerance::GPU_EPS, true).unwrap();
    assert!(
        !classes(&planned.pieces).is_sorted(),
        "the input should mix classes"
    );
    let mut frame = AdaptiveFrame::new();
    // Twice: the second in the storage of the first.
    for _ in 0..2 {
        engine
            .prepare(device, queue, &mut frame, &segs, &options)
            .unwrap();
        assert!(classes(&frame.plan.pieces).is_sorted());
        assert!(frame.used > 3, "{} batches", frame.used);
        let mut covered = 0;
        for s in &frame.slots[..frame.used] {
            let specs = &frame.plan.pieces[s.pieces.clone()];
            assert_eq!(s.pieces.start, covered);
            covered = s.pieces.end;
            let (pieces, points) = pack_pieces(specs);
            assert_eq!(s.packed.pieces, pieces);
            assert_eq!(s.packed.points, points);
            let mut first = 0;
            for (p, &o) in specs.iter().zip(&s.packed.chord_offsets) {
                assert_eq!(u64::from(o), first);
                first += vertex_slots(p, options.cap);
            }
            assert_eq!(s.packed.capacity, first);
            // Room reserved for no more pieces than a 32 KiB batch can hold.
            assert!(s.packed.pieces.capacity() <= 32 * 1024 / 32);
        }
        assert_eq!(covered, frame.plan.pieces.len());
    }
}

#[test]
fn plane_slots_keep_z_0_and_w_1_after_batches_of_other_kinds() {
    let Some(ctx) = test_gpu("plane_slots_keep_z_0_and_w_1_after_batches_of_other_kinds") else {
        return;
    };
    let (device, queue) = (&ctx.device, &ctx.queue);
    let engine = AdaptiveEngine::new(device).unwrap();
    let spec = |seed, three_d| RandomSpec {
        count: 400,
        seed,
        min_degree: 3,
        max_degree: 3,
        rational: 0.0,
        three_d,
        offset: 50.0,
        intervals: false,
        ..Default::default()
    };
    let (plane, space) = (
        random_segments(&spec(11, 0.0)),
        random_segments(&spec(12, 1.0)),
    );
    let options = FlattenOptions::tolerance(0.1);
    let run = |frame: &mut AdaptiveFrame, segs: &[Segment]| {
        engine
            .prepare(device, queue, frame, segs, &options)
            .unwrap();
        let mut encoder = device.create_command_encoder(&Default::default());
        engine.record(&mut encoder, frame);
        queue.submit([encoder.finish()]);
        drawn(&ctx, frame)
    };
    let mut frame = AdaptiveFrame::for_drawing();
    for (segs, is_plane) in [
        (&plane, true),
        (&space, false),
        (&plane, true),
        (&plane, true),
    ] {
        let got = run(&mut frame, segs);
        assert_eq!(frame.used, 1);
        assert_eq!(frame.slots[0].plane, is_plane);
        assert_eq!(got, run(&mut AdaptiveFrame::for_drawing(), segs));
        let mut vertices = got.iter().flat_map(|(_, v)| v);
        if is_plane {
            assert!(vertices.all(|p| p[2] == 0.0 && p[3] == 1.0));
        } else {
            assert!(vertices.any(|p| p[2] != 0.0));
        }
    }
}

#[test]
fn frames_for_drawing_draw_what_frames_that_keep_parameters_draw() {
    let Some(ctx) = test_gpu("frames_for_drawing_draw_what_frames_that_keep_parameters_draw")
    else {
        return;
    };
    let (device, queue) = (&ctx.device, &ctx.queue);
    let engine = AdaptiveEngine::new(device).unwrap();
    // Plane cubics (the plane build), then lines to degree 7 in the plane and in space,
    // rational or not (the closed forms' builds for polynomials and conics, and the hulls).
    let mut segs = random_segments(&RandomSpec {
        count: 300,
        seed: 8,
        min_degree: 3,
        max_degree: 3,
        rational: 0.0,
        three_d: 0.0,
        offset: 500.0,
        intervals: false,
        ..Default::default()
    });
    let plane_only = segs.clone();
    segs.extend(random_segments(&RandomSpec {
        count: 300,
        seed: 9,
        max_degree: 7,
        rational: 0.4,
        three_d: 0.3,
        intervals: false,
        ..Default::default()
    }));
    let options = FlattenOptions::tolerance(0.1);
    let (mut kept, mut drawing) = (AdaptiveFrame::new(), AdaptiveFrame::for_drawing());
    for segs in [&plane_only, &segs] {
        for frame in [&mut kept, &mut drawing] {
            engine
                .prepare(device, queue, frame, segs, &options)
                .unwrap();
            let mut encoder = device.create_command_encoder(&Default::default());
            engine.record(&mut encoder, frame);
            queue.submit([encoder.finish()]);
        }
        let (a, b) = (drawn(&ctx, &kept), drawn(&ctx, &drawing));
        let pieces = kept.plan.pieces.len();
        assert_eq!(a.len(), pieces);
        assert!(a.iter().all(|(d, v)| d.vertex_count >= 2 && v.len() >= 2));
        assert_eq!(a, b, "{} segments", segs.len());
        if segs.len() == plane_only.len() {
            assert!(drawing.used == 1 && drawing.slots[0].plane);
            // Fresh buffers (zeros): the frame for drawing writes no parameter, the frame
            // that keeps them a 1.0 at each piece's end.
            let tables = |f: &AdaptiveFrame| -> Vec<f32> {
                let mut all = Vec::new();
                for s in &f.slots[..f.used] {
                    let mut encoder = device.create_command_encoder(&Default::default());
                    let b = util::staging_copy(device, &mut encoder, s.tables.get());
                    queue.submit([encoder.finish()]);
                    all.extend(bytemuck::cast_slice::<u8, f32>(
                        &util::map_read(device, &b).unwrap(),
                    ));
                }
                all
            };
            assert!(tables(&drawing).iter().all(|&u| u == 0.0));
            let ends = tables(&kept).iter().filter(|&&u| u == 1.0).count();
            assert_eq!(ends, plane_only.len());
        }
    }
    assert!(drawing.chunks().len() > 1, "one build only");
    assert!(engine.drawing.iter().all(|p| p.get().is_some()));
    // Its parameters are not kept: read-back names the constructor to use.
    let e = engine.read_back(device, queue, &drawing).unwrap_err();
    assert!(e.to_string().contains("AdaptiveFrame::new"), "{e}");
    // Attributes need the parameters, so such a frame keeps them and reads back.
    let with_t = options.attributes(crate::eval::AttributeSet {
        t: true,
        ..crate::eval::AttributeSet::NONE
    });
    engine
        .prepare(device, queue, &mut drawing, &segs, &with_t)
        .unwrap();
    let mut encoder = device.create_command_encoder(&Default::default());
    engine.record(&mut encoder, &drawing);
    queue.submit([encoder.finish()]);
    let back = engine.read_back(device, queue, &drawing).unwrap();
    let fresh = engine.flatten(device, queue, &segs, &with_t).unwrap();
    assert_eq!(back, fresh);
}

/// Frames that store positions as vec2 draw and read back what vec4 frames do, in half the
/// bytes, through every build a 2D frame takes (plane cubics alone, then lines to degree 7,
/// rational or not: the plane, closed forms', drawing and hull builds), for drawing and keeping
/// parameters, with attributes too; a 3D segment is refused, named.
#[test]
fn vec2_frames_draw_and_read_back_what_vec4_frames_do() {
    let Some(ctx) = test_gpu("vec2_frames_draw_and_read_back_what_vec4_frames_do") else {
        return;
    };
    let (device, queue) = (&ctx.device, &ctx.queue);
    let engine = AdaptiveEngine::new(device).unwrap();
    let spec = RandomSpec {
        count: 300,
        seed: 12,
        min_degree: 3,
        max_degree: 3,
        rational: 0.0,
        three_d: 0.0,
        offset: 500.0,
        intervals: false,
        ..Default::default()
    };
    let plane = random_segments(&spec);
    let mut mixed = plane.clone();
    mixed.extend(random_segments(&RandomSpec {
        seed: 13,
        min_degree: 1,
        max_degree: 7,
        rational: 0.4,
        intervals: true,
        ..spec
    }));
    let options = FlattenOptions::tolerance(0.1);
    let run = |frame: &mut AdaptiveFrame, segs: &[Segment], options: &FlattenOptions| {
        engine.prepare(device, queue, frame, segs, options).unwrap();
        let mut encoder = device.create_command_encoder(&Default::default());
        engine.record(&mut encoder, frame);
        queue.submit([encoder.finish()]);
    };
    let bytes = |f: &AdaptiveFrame| f.chunks().map(|c| c.positions.size()).sum::<u64>();
    for drawing in [false, true] {
        let make = || match drawing {
            true => AdaptiveFrame::for_drawing(),
            false => AdaptiveFrame::new(),
        };
        let (mut four, mut two) = (make(), make().with_positions(PositionFormat::Vec2));
        assert_eq!(two.position_format(), PositionFormat::Vec2);
        for segs in [&plane, &mixed] {
            run(&mut four, segs, &options);
            run(&mut two, segs, &options);
            let drawn4 = drawn(&ctx, &four);
            assert_eq!(drawn4.len(), four.plan.pieces.len());
            assert_eq!(drawn(&ctx, &two), drawn4, "{} segments", segs.len());
            assert!(two.chunks().all(|c| c.format == PositionFormat::Vec2));
            assert!(four.chunks().all(|c| c.format == PositionFormat::Vec4));
            if !drawing {
                let back = engine.read_back(device, queue, &two).unwrap();
                assert_eq!(back, engine.read_back(device, queue, &four).unwrap());
            }
        }
        assert!(two.chunks().len() > 1, "one build only");
        // Buffers made for the larger input: half the bytes, give or take the rounding.
        assert!(2 * bytes(&two) <= bytes(&four) + 512 * two.chunks().len() as u64);
    }
    // With attributes (positions as before, attributes beside them).
    let all = options.attributes(crate::eval::AttributeSet::ALL);
    let mut two = AdaptiveFrame::new().with_positions(PositionFormat::Vec2);
    run(&mut two, &mixed, &all);
    let back = engine.read_back(device, queue, &two).unwrap();
    assert_eq!(back, engine.flatten(device, queue, &mixed, &all).unwrap());
    // Packed curves, and a 3D segment refused by index (the frame left empty).
    let packed: Vec<crate::gpu::PackedCurve> = plane
        .iter()
        .map(|s| crate::gpu::PackedCurve::try_from(s).unwrap())
        .collect();
    let mut four = AdaptiveFrame::new();
    for frame in [&mut two, &mut four] {
        engine
            .prepare(device, queue, frame, &packed, &options)
            .unwrap();
        let mut encoder = device.create_command_encoder(&Default::default());
        engine.record(&mut encoder, frame);
        queue.submit([encoder.finish()]);
    }
    assert_eq!(drawn(&ctx, &two), drawn(&ctx, &four));
    let mut space = plane.clone();
    space[17] = random_segments(&RandomSpec {
        count: 1,
        three_d: 1.0,
        ..spec
    })
    .remove(0);
    let e = engine
        .prepare(device, queue, &mut two, &space, &options)
        .unwrap_err();
    assert!(
        e.to_string().contains("segment 17") && e.to_string().contains("vec2"),
        "{e}"
    );
    assert_eq!(two.chunks().len(), 0);
}

/// A device with fewer storage buffers per stage than a pass binds gets an error that names the
/// limit and what the engine needs, not wgpu's bare "GPU error". (WebGPU's default of 8 serves:
/// `tests/frames.rs` draws through every engine on such a device.)
#[test]
fn a_device_with_too_few_storage_buffers_gets_an_error_naming_the_limit() {
    if test_gpu("a_device_with_too_few_storage_buffers_gets_an_error_naming_the_limit").is_none() {
        return;
    }
    let limits = wgpu::Limits {
        max_storage_buffers_per_shader_stage: 4,
        ..wgpu::Limits::downlevel_defaults()
    };
    let ctx = crate::gpu::GpuContext::headless_with_limits(limits).unwrap();
    let Err(e) = AdaptiveEngine::new(&ctx.device) else {
        panic!("an engine on a device with 4 storage buffers per stage");
    };
    let message = e.to_string();
    assert!(
        message.contains("max_storage_buffers_per_shader_stage")
            && message.contains("binds 8 storage buffers")
            && message.contains("allows 4"),
        "{message}"
    );
}

/// The hull walk to degree 31, one degree per batch and all degrees in one batch: the GPU
/// walks every piece as its twin does (lavapipe cuts the loops of an invocation after 65 535
/// iterations in all; the hull builds stay within that) and keeps the tolerance.
#[test]
fn the_hull_walk_matches_its_twin_and_keeps_the_tolerance_to_degree_31() {
    let Some(ctx) = test_gpu("the_hull_walk_matches_its_twin_and_keeps_the_tolerance_to_degree_31")
    else {
        return;
    };
    let engine = AdaptiveEngine::new(&ctx.device).unwrap();
    let options = FlattenOptions::tolerance(0.25);
    let degrees = |min_degree, max_degree| {
        random_segments(&RandomSpec {
            count: 40,
            seed: 3,
            min_degree,
            max_degree,
            rational: 0.3,
            three_d: 0.3,
            intervals: false,
            ..Default::default()
        })
    };
    for segs in [
        degrees(8, 8),
        degrees(16, 16),
        degrees(31, 31),
        degrees(4, 31),
    ] {
        let mut frame = AdaptiveFrame::new();
        engine
            .prepare(&ctx.device, &ctx.queue, &mut frame, &segs, &options)
            .unwrap();
        let mut encoder = ctx.device.create_command_encoder(&Default::default());
        engine.record(&mut encoder, &frame);
        ctx.queue.submit([encoder.finish()]);
        let gpu = read_pieces(&ctx.device, &ctx.queue, &frame).unwrap();
        let flat = engine.read_back(&ctx.device, &ctx.queue, &frame).unwrap();
        let hulls: Vec<_> = frame
            .plan
            .pieces
            .iter()
            .filter(|p| p.form == tolerance::walk::WalkForm::Hull)
            .cloned()
            .collect();
        let (pieces, points) = pack_pieces(&hulls);
        let params = adaptive_params(pieces.len() as u32, &options);
        let twin = crate::gpu::twin::flatten_walk(params, pieces, points, true);
        let gpu_walked = gpu.iter().filter(|p| p.3 & STATUS_WALK != 0).count();
        let twin_walked = twin
            .status
            .iter()
            .filter(|s| **s & STATUS_WALK != 0)
            .count();
        let gpu_vertices: usize = gpu.iter().map(|p| p.0.len()).sum();
        let twin_vertices: usize = twin.counts.iter().map(|c| *c as usize).sum();
        let worst = segs
            .iter()
            .zip(&flat.tessellation.segments)
            .map(|(s, o)| tolerance::measured_deviation(s, o, 16))
            .fold(0.0, f64::max);
        let n = crate::cpu::curve::Curve::degree(&segs[0]);
        eprintln!("from degree {n}: walked GPU {gpu_walked}, twin {twin_walked} of {}; vertices GPU {gpu_vertices}, twin {twin_vertices}; worst / tol {:.3}", gpu.len(), worst / 0.25);
        assert_eq!(gpu.len(), hulls.len());
        assert!(
            gpu_walked + 1 >= twin_walked,
            "from degree {n}: {gpu_walked} walked, twin {twin_walked}"
        );
        assert!(
            gpu_vertices.abs_diff(twin_vertices) * 100 <= twin_vertices,
            "from degree {n}"
        );
        assert!(worst <= 0.25, "from degree {n}: {worst}");
    }
}
