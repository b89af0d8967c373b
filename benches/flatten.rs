//! Adaptive flattening against its peers on the same random cubics and quadratics at the same
//! tolerance: lines per curve, curves per second, and the worst measured deviation / tolerance.
//! `cargo bench --bench flatten` (add `-- N` for N curves). Prints a Markdown table; ratios are
//! measured in one run on one machine.

use casteljau::gpu::GpuContext;
use casteljau::random::{random_segments, RandomSpec};
use casteljau::tolerance::AdaptiveEngine;
use casteljau::tolerance::{flatten_cpu, greedy_chords, FlattenOptions};
use casteljau::{Curve, Segment};
use glam::DVec3;
use std::time::Instant;

fn curves(count: usize, degree: usize, seed: u64) -> Vec<Segment> {
    let mut s = RandomSpec::default();
    s.count = count;
    s.seed = seed;
    s.min_degree = degree;
    s.max_degree = degree;
    s.rational = 0.0;
    s.three_d = 0.0;
    s.intervals = false;
    s.scale = 100.0;
    s.offset = 500.0;
    random_segments(&s)
}

/// Largest distance from 256 samples of the curve to the polyline (nearest segment).
fn deviation(seg: &Segment, poly: &[DVec3]) -> f64 {
    (0..=256)
        .map(|i| {
            let p = seg.eval(i as f64 / 256.0);
            poly.windows(2)
                .map(|w| casteljau::hull::segment_distance_3d(w[0], w[1], p))
                .fold(f64::INFINITY, f64::min)
        })
        .fold(0.0, f64::max)
}

fn kurbo_flatten(seg: &Segment, tol: f64) -> Vec<DVec3> {
    let p = seg.control_points();
    let k = |q: DVec3| kurbo::Point::new(q.x, q.y);
    let mut path = kurbo::BezPath::new();
    path.move_to(k(p[0]));
    if p.len() == 4 {
        path.curve_to(k(p[1]), k(p[2]), k(p[3]));
    } else {
        path.quad_to(k(p[1]), k(p[2]));
    }
    let mut out = Vec::new();
    kurbo::flatten(path, tol, |el| match el {
        kurbo::PathEl::MoveTo(q) | kurbo::PathEl::LineTo(q) => out.push(DVec3::new(q.x, q.y, 0.0)),
        _ => {}
    });
    out
}

fn lyon_flatten(seg: &Segment, tol: f64) -> Vec<DVec3> {
    let p = seg.control_points();
    let l = |q: DVec3| lyon_geom::point(q.x, q.y);
    let mut out = vec![p[0]];
    let mut push = |s: &lyon_geom::LineSegment<f64>| out.push(DVec3::new(s.to.x, s.to.y, 0.0));
    if p.len() == 4 {
        lyon_geom::CubicBezierSegment {
            from: l(p[0]),
            ctrl1: l(p[1]),
            ctrl2: l(p[2]),
            to: l(p[3]),
        }
        .for_each_flattened(tol, &mut push);
    } else {
        lyon_geom::QuadraticBezierSegment {
            from: l(p[0]),
            ctrl: l(p[1]),
            to: l(p[2]),
        }
        .for_each_flattened(tol, &mut push);
    }
    out
}

struct Row {
    name: String,
    lines: usize,
    seconds: f64,
    worst: f64,
}

fn main() {
    let count: usize = std::env::args()
        .skip(1)
        .find_map(|a| a.parse().ok())
        .unwrap_or(20_000);
    let gpu = GpuContext::headless().ok();
    let engine = gpu
        .as_ref()
        .and_then(|c| AdaptiveEngine::new(&c.device).ok());
    let cpus = std::thread::available_parallelism().map_or(1, |n| n.get());
    println!(
        "machine: {cpus} CPU threads; adapter: {}",
        gpu.as_ref().map_or("none".into(), |c| c.describe())
    );
    println!("{count} random curves per row, control points in 500 ± 100 (pixel-like), deviation sampled on the first 500\n");
    println!("| curves | tolerance | flattener | lines/curve | vs greedy | curves/s | worst deviation / tol |");
    println!("|---|---|---|---|---|---|---|");
    for (degree, name) in [(3, "cubics"), (2, "quadratics")] {
        let segs = curves(count, degree, 7 + degree as u64);
        let check = 500.min(segs.len());
        for tol in [0.25, 0.01] {
            let greedy: usize = segs.iter().map(|s| greedy_chords(s, tol)).sum();
            let mut rows = Vec::new();
            let options = FlattenOptions::tolerance(tol);
            if let (Some(ctx), Some(engine)) = (&gpu, &engine) {
                // Warm-up (pipeline compilation), then the measured run: record, submit, read back.
                let _ = engine.flatten(&ctx.device, &ctx.queue, &segs[..check], &options);
                let t = Instant::now();
                let (tess, _) = engine
                    .flatten(&ctx.device, &ctx.queue, &segs, &options)
                    .expect("GPU flattening");
                let seconds = t.elapsed().as_secs_f64();
                let lines = tess.segments.iter().map(|s| s.points.len() - 1).sum();
                let worst = segs[..check]
                    .iter()
                    .zip(&tess.segments)
                    .map(|(s, o)| deviation(s, &o.points))
                    .fold(0.0, f64::max);
                rows.push(Row {
                    name: "casteljau GPU".into(),
                    lines,
                    seconds,
                    worst,
                });
            }
            let t = Instant::now();
            let (tess, _) = flatten_cpu(&segs, &options).expect("CPU flattening");
            let seconds = t.elapsed().as_secs_f64();
            let lines = tess.segments.iter().map(|s| s.points.len() - 1).sum();
            let worst = segs[..check]
                .iter()
                .zip(&tess.segments)
                .map(|(s, o)| deviation(s, &o.points))
                .fold(0.0, f64::max);
            rows.push(Row {
                name: "casteljau CPU (1 thread)".into(),
                lines,
                seconds,
                worst,
            });
            for (label, f) in [
                (
                    "kurbo::flatten",
                    kurbo_flatten as fn(&Segment, f64) -> Vec<DVec3>,
                ),
                ("lyon_geom", lyon_flatten),
            ] {
                let t = Instant::now();
                let out: Vec<Vec<DVec3>> = segs.iter().map(|s| f(s, tol)).collect();
                let seconds = t.elapsed().as_secs_f64();
                let lines = out.iter().map(|o| o.len() - 1).sum();
                let worst = segs[..check]
                    .iter()
                    .zip(&out)
                    .map(|(s, o)| deviation(s, o))
                    .fold(0.0, f64::max);
                rows.push(Row {
                    name: label.into(),
                    lines,
                    seconds,
                    worst,
                });
            }
            for r in &rows {
                println!(
                    "| {name} | {tol} | {} | {:.2} | {:.3}× | {:.0} | {:.3} |",
                    r.name,
                    r.lines as f64 / count as f64,
                    r.lines as f64 / greedy as f64,
                    count as f64 / r.seconds,
                    r.worst / tol
                );
            }
            println!(
                "| {name} | {tol} | greedy farthest chord (reference) | {:.2} | 1.000× | – | ≤ 1 |",
                greedy as f64 / count as f64
            );
        }
    }
}
