//! Stroke expansion against the exact stroke (round joins and caps: every point within w/2 of the
//! centreline) and against tiny-skia's stroker (the other joins, caps and dashes).

use casteljau::stroke::{stroke_cpu, Cap, Join, StrokeOutline, StrokeStyle, Subpath};
use casteljau::tolerance::{flatten_cpu, FlattenOptions};
use casteljau::{BezierCurve, Curve, RationalBezier, Segment};
use glam::DVec2;
use resvg::tiny_skia;

fn v(x: f64, y: f64) -> DVec2 {
    DVec2::new(x, y)
}

fn poly(points: &[DVec2]) -> Segment {
    Segment::Polynomial(BezierCurve::new_2d(points).unwrap())
}

fn conic(points: &[DVec2], w: f64) -> Segment {
    Segment::Rational(RationalBezier::new_2d(points, &[1.0, w, 1.0]).unwrap())
}

/// Centrelines that are hard to stroke: cusps, loops, inflections, 180° turns, coincident control
/// points, curvature radius far below the width, corners, closed paths.
fn centrelines() -> Vec<(&'static str, Vec<Subpath>)> {
    vec![
        (
            "s-curve",
            vec![Subpath::open(vec![poly(&[
                v(0.0, 0.0),
                v(60.0, 90.0),
                v(40.0, -60.0),
                v(100.0, 20.0),
            ])])],
        ),
        (
            "cusp",
            vec![Subpath::open(vec![poly(&[
                v(0.0, 0.0),
                v(100.0, 60.0),
                v(0.0, 60.0),
                v(100.0, 0.0),
            ])])],
        ),
        (
            "loop",
            vec![Subpath::open(vec![poly(&[
                v(0.0, 50.0),
                v(140.0, 0.0),
                v(-40.0, 0.0),
                v(100.0, 50.0),
            ])])],
        ),
        (
            "tight quadratic",
            vec![Subpath::open(vec![poly(&[
                v(0.0, 0.0),
                v(50.0, 100.0),
                v(52.0, 0.0),
            ])])],
        ),
        (
            "coincident control points",
            vec![Subpath::open(vec![poly(&[
                v(10.0, 10.0),
                v(10.0, 10.0),
                v(90.0, 40.0),
                v(90.0, 40.0),
            ])])],
        ),
        (
            "turn back",
            vec![Subpath::open(vec![
                poly(&[v(0.0, 20.0), v(100.0, 20.0)]),
                poly(&[v(100.0, 20.0), v(30.0, 20.0)]),
            ])],
        ),
        (
            "closed corners and an arc",
            vec![Subpath::closed(vec![
                poly(&[v(0.0, 0.0), v(80.0, 0.0)]),
                conic(&[v(80.0, 0.0), v(80.0, 80.0), v(0.0, 80.0)], 0.2),
                poly(&[v(0.0, 80.0), v(40.0, 40.0), v(20.0, 30.0)]),
            ])],
        ),
        (
            "two subpaths and a dot",
            vec![
                Subpath::open(vec![poly(&[v(0.0, 0.0), v(30.0, 80.0), v(60.0, 0.0)])]),
                Subpath {
                    start: v(90.0, 40.0),
                    segments: vec![],
                    closed: false,
                },
            ],
        ),
    ]
}

/// The centreline densely flattened (within `eps`), for distances.
fn dense(paths: &[Subpath], eps: f64) -> Vec<(DVec2, DVec2)> {
    let mut out = Vec::new();
    for p in paths {
        if p.segments.is_empty() {
            out.push((p.start, p.start));
        }
        let f = flatten_cpu(&p.segments, &FlattenOptions::tolerance(eps).cap(1 << 20)).unwrap();
        for s in &f.tessellation.segments {
            for w in s.points.windows(2) {
                out.push((w[0].truncate(), w[1].truncate()));
            }
        }
        if let (true, Some(last)) = (p.closed, p.segments.last()) {
            out.push((last.eval(1.0).truncate(), p.start));
        }
    }
    out
}

fn segment_distance(p: DVec2, a: DVec2, b: DVec2) -> f64 {
    let d = b - a;
    let t = if d == DVec2::ZERO {
        0.0
    } else {
        ((p - a).dot(d) / d.length_squared()).clamp(0.0, 1.0)
    };
    (p - (a + d * t)).length()
}

fn distance(p: DVec2, lines: &[(DVec2, DVec2)]) -> f64 {
    lines
        .iter()
        .map(|&(a, b)| segment_distance(p, a, b))
        .fold(f64::INFINITY, f64::min)
}

/// A deterministic generator (xorshift) for sample directions.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

#[test]
fn round_strokes_stay_within_the_tolerance_of_the_exact_stroke() {
    let mut rng = Rng(0x9e3779b97f4a7c15);
    for (name, paths) in centrelines() {
        let lines = dense(&paths, 1e-4);
        for &(width, tol) in &[(1.0, 0.25), (10.0, 0.05), (40.0, 0.25), (160.0, 0.5)] {
            let style = StrokeStyle::width(width).join(Join::Round).cap(Cap::Round);
            let o = stroke_cpu(&paths, &style, &FlattenOptions::tolerance(tol)).unwrap();
            let r = width / 2.0;
            let (mut inside, mut outside) = (0, 0);
            // Points at r − 1.05 τ and r + 1.05 τ from centreline points, in random directions.
            for &(a, b) in lines.iter().step_by((lines.len() / 300).max(1)) {
                for _ in 0..4 {
                    let c = a + (b - a) * rng.next();
                    let angle = rng.next() * std::f64::consts::TAU;
                    let dir = DVec2::new(angle.cos(), angle.sin());
                    let near = c + dir * (r - 1.05 * tol).max(0.0);
                    let d = distance(near, &lines);
                    if d + 1e-4 < r - tol {
                        inside += 1;
                        assert_ne!(
                            o.winding(near),
                            0,
                            "{name}, w {width}, tol {tol}: {near} is {d} from the centreline (< r − tol = {}) but outside the outline",
                            r - tol
                        );
                    }
                    let n = (b - a).perp().normalize_or_zero();
                    let side = if rng.next() < 0.5 { n } else { -n };
                    let jitter = (rng.next() - 0.5) * 0.2;
                    let out = if n == DVec2::ZERO {
                        dir
                    } else {
                        (side + (b - a).normalize() * jitter).normalize()
                    };
                    let far = c + out * (r + 1.05 * tol);
                    let d = distance(far, &lines);
                    if d - 1e-4 > r + tol {
                        outside += 1;
                        assert_eq!(
                            o.winding(far),
                            0,
                            "{name}, w {width}, tol {tol}: {far} is {d} from the centreline (> r + tol = {}) but inside the outline",
                            r + tol
                        );
                    }
                    assert!(
                        o.winding(far) >= 0 && o.winding(near) >= 0,
                        "negative winding"
                    );
                }
            }
            // Around the ends (the caps), in every direction.
            for p in &paths {
                let ends = match p.segments.first() {
                    Some(first) => vec![
                        first.eval(0.0).truncate(),
                        p.segments[p.segments.len() - 1].eval(1.0).truncate(),
                    ],
                    None => vec![p.start],
                };
                for e in ends {
                    for k in 0..64 {
                        let angle = f64::from(k) / 64.0 * std::f64::consts::TAU;
                        let dir = DVec2::new(angle.cos(), angle.sin());
                        for (s, want_inside) in [(r - 1.05 * tol, true), (r + 1.05 * tol, false)] {
                            let q = e + dir * s.max(0.0);
                            let d = distance(q, &lines);
                            if want_inside && d + 1e-4 < r - tol {
                                inside += 1;
                                assert_ne!(o.winding(q), 0, "{name}, w {width}: cap point {q} ({d} from the centreline) is outside");
                            }
                            if !want_inside && d - 1e-4 > r + tol {
                                outside += 1;
                                assert_eq!(o.winding(q), 0, "{name}, w {width}: point {q} ({d} from the centreline) is inside");
                            }
                        }
                    }
                }
            }
            assert!(
                inside > 100 && outside > 30,
                "{name}, w {width}: too few decisive samples ({inside} inside, {outside} outside)"
            );
        }
    }
}

/// No outline vertex lies further than r + τ from the centreline (no spikes at cusps, turns or
/// where the width exceeds the radius of curvature).
#[test]
fn round_outlines_have_no_spikes() {
    for (name, paths) in centrelines() {
        let lines = dense(&paths, 1e-4);
        for (width, tol) in [(12.0, 0.1), (90.0, 0.3)] {
            let style = StrokeStyle::width(width).join(Join::Round).cap(Cap::Round);
            let o = stroke_cpu(&paths, &style, &FlattenOptions::tolerance(tol)).unwrap();
            let r = width / 2.0;
            for p in o.rings.iter().flatten() {
                let d = distance(*p, &lines);
                assert!(
                    d <= r + tol + 1e-4,
                    "{name}: outline point {p} is {d} from the centreline, over r + tol = {}",
                    r + tol
                );
            }
        }
    }
}

fn skia_path(paths: &[Subpath]) -> tiny_skia::Path {
    let mut b = tiny_skia::PathBuilder::new();
    for p in paths {
        b.move_to(p.start.x as f32, p.start.y as f32);
        if p.segments.is_empty() {
            b.line_to(p.start.x as f32, p.start.y as f32);
        }
        for s in &p.segments {
            let c: Vec<DVec2> = s.control_points().iter().map(|c| c.truncate()).collect();
            match (s, c.len()) {
                (Segment::Polynomial(_), 2) => b.line_to(c[1].x as f32, c[1].y as f32),
                (Segment::Polynomial(_), 3) => {
                    b.quad_to(c[1].x as f32, c[1].y as f32, c[2].x as f32, c[2].y as f32)
                }
                (Segment::Polynomial(_), 4) => b.cubic_to(
                    c[1].x as f32,
                    c[1].y as f32,
                    c[2].x as f32,
                    c[2].y as f32,
                    c[3].x as f32,
                    c[3].y as f32,
                ),
                (Segment::Rational(_), _) => {
                    // tiny-skia's conics are private: dense lines (joins between them turn by
                    // under a thousandth of a radian).
                    for k in 1..=400 {
                        let q = s.eval(f64::from(k) / 400.0);
                        b.line_to(q.x as f32, q.y as f32);
                    }
                }
                _ => panic!("unsupported in this test"),
            }
        }
        if p.closed {
            b.close();
        }
    }
    b.finish().unwrap()
}

/// Pixels (of `step` units, over `[lo, hi]`) where the non-zero fills of our outline and of
/// tiny-skia's differ, and where ours is set (both filled by tiny-skia without anti-aliasing).
fn compare_with_skia(
    o: &StrokeOutline,
    skia: &tiny_skia::Path,
    lo: DVec2,
    hi: DVec2,
    step: f64,
) -> (usize, usize) {
    let (w, h) = (
        ((hi.x - lo.x) / step).ceil() as u32,
        ((hi.y - lo.y) / step).ceil() as u32,
    );
    let mut paint = tiny_skia::Paint::default();
    paint.set_color_rgba8(0, 0, 0, 255);
    paint.anti_alias = false;
    let t = tiny_skia::Transform::from_row(
        (1.0 / step) as f32,
        0.0,
        0.0,
        (1.0 / step) as f32,
        (-lo.x / step) as f32,
        (-lo.y / step) as f32,
    );
    let fill = |path: &tiny_skia::Path| {
        let mut pixmap = tiny_skia::Pixmap::new(w, h).unwrap();
        pixmap.fill_path(path, &paint, tiny_skia::FillRule::Winding, t, None);
        pixmap
    };
    let mut b = tiny_skia::PathBuilder::new();
    for ring in &o.rings {
        b.move_to(ring[0].x as f32, ring[0].y as f32);
        for p in &ring[1..] {
            b.line_to(p.x as f32, p.y as f32);
        }
        b.close();
    }
    let (ours, theirs) = (fill(&b.finish().unwrap()), fill(skia));
    let (mut differ, mut count) = (0, 0);
    for (a, b) in ours.pixels().iter().zip(theirs.pixels()) {
        let (a, b) = (a.alpha() > 127, b.alpha() > 127);
        count += usize::from(a);
        differ += usize::from(a != b);
    }
    (differ, count)
}

#[test]
fn miters_bevels_squares_and_dashes_match_tiny_skia() {
    let joins = [
        (Join::Miter, tiny_skia::LineJoin::Miter),
        (Join::Bevel, tiny_skia::LineJoin::Bevel),
        (Join::Round, tiny_skia::LineJoin::Round),
    ];
    let caps = [
        (Cap::Butt, tiny_skia::LineCap::Butt),
        (Cap::Square, tiny_skia::LineCap::Square),
        (Cap::Round, tiny_skia::LineCap::Round),
    ];
    let zigzag = vec![Subpath::open(vec![
        poly(&[v(0.0, 0.0), v(40.0, 60.0)]),
        poly(&[v(40.0, 60.0), v(60.0, 0.0)]),
        poly(&[v(60.0, 0.0), v(100.0, 30.0), v(80.0, 80.0)]),
        poly(&[v(80.0, 80.0), v(20.0, 90.0)]),
    ])];
    let mut cases: Vec<(&str, Vec<Subpath>)> = centrelines();
    cases.push(("zigzag", zigzag));
    let step = 0.25;
    let mut compared = 0;
    for (name, paths) in &cases {
        let skia = skia_path(paths);
        for (i, &(join, skia_join)) in joins.iter().enumerate() {
            let (cap, skia_cap) = caps[i];
            for dash in [vec![], vec![17.0, 6.0, 3.0]] {
                if !dash.is_empty() && paths.iter().any(|p| p.segments.is_empty()) {
                    // tiny-skia drops zero-length subpaths when dashing; SVG caps them.
                    continue;
                }
                let width = 9.0;
                let style = StrokeStyle::width(width)
                    .join(join)
                    .cap(cap)
                    .miter_limit(6.0)
                    .dash(&dash, 4.0);
                let o = stroke_cpu(paths, &style, &FlattenOptions::tolerance(0.02)).unwrap();
                let stroke = tiny_skia::Stroke {
                    width: width as f32,
                    line_join: skia_join,
                    line_cap: skia_cap,
                    miter_limit: 6.0,
                    ..Default::default()
                };
                let dashed = if dash.is_empty() {
                    Some(skia.clone())
                } else {
                    let twice: Vec<f32> = dash.iter().chain(&dash).map(|&d| d as f32).collect();
                    tiny_skia::StrokeDash::new(twice, 4.0).and_then(|d| skia.dash(&d, 4.0))
                };
                let Some(theirs) = dashed.and_then(|p| p.stroke(&stroke, 4.0)) else {
                    continue;
                };
                let (differ, ours) =
                    compare_with_skia(&o, &theirs, v(-60.0, -60.0), v(180.0, 180.0), step);
                compared += 1;
                // Only boundary pixels may differ: well under 3 % of the covered ones.
                let share = differ as f64 / ours.max(1) as f64;
                assert!(
                    ours > 1000 && share < 0.03,
                    "{name}, {join:?} join, {cap:?} cap, dash {dash:?}: {differ} of {ours} pixels differ from tiny-skia ({:.1} %)",
                    share * 100.0
                );
            }
        }
    }
    assert!(compared >= 50, "only {compared} comparisons ran");
}

#[test]
fn zero_length_subpaths_are_dots_with_round_and_square_caps() {
    let dot = vec![Subpath {
        start: v(5.0, 5.0),
        segments: vec![poly(&[v(5.0, 5.0), v(5.0, 5.0)])],
        closed: false,
    }];
    let tol = FlattenOptions::tolerance(0.01);
    let round = stroke_cpu(&dot, &StrokeStyle::width(4.0).cap(Cap::Round), &tol).unwrap();
    assert_ne!(round.winding(v(6.9, 5.0)), 0);
    assert_eq!(round.winding(v(6.5, 6.5)), 0, "a disk, not a square");
    let square = stroke_cpu(&dot, &StrokeStyle::width(4.0).cap(Cap::Square), &tol).unwrap();
    assert_ne!(square.winding(v(6.9, 6.9)), 0);
    let butt = stroke_cpu(&dot, &StrokeStyle::width(4.0), &tol).unwrap();
    assert!(butt.rings.is_empty());
}

#[test]
fn space_curves_are_refused_naming_the_segment() {
    let flat = poly(&[v(0.0, 0.0), v(1.0, 0.0)]);
    let space = Segment::Polynomial(
        BezierCurve::new_3d(&[glam::DVec3::ZERO, glam::DVec3::new(1.0, 1.0, 1.0)]).unwrap(),
    );
    let paths = [
        Subpath::open(vec![flat.clone()]),
        Subpath::open(vec![flat, space]),
    ];
    let e = stroke_cpu(
        &paths,
        &StrokeStyle::width(1.0),
        &FlattenOptions::tolerance(0.1),
    )
    .unwrap_err();
    assert!(e.to_string().contains("segment 2"), "{e}");
    assert!(e.report().contains("2D"), "{}", e.report());
}

#[test]
fn a_refused_subpath_keeps_nothing_of_it_for_the_flattening() {
    // Its first segment would exceed the cap, its second is in space: the refusal names the
    // space curve, as when each subpath was flattened on its own.
    let big = poly(&[
        v(0.0, 0.0),
        v(3000.0, 4000.0),
        v(6000.0, -4000.0),
        v(9000.0, 0.0),
    ]);
    let space = Segment::Polynomial(
        BezierCurve::new_3d(&[glam::DVec3::ZERO, glam::DVec3::new(1.0, 1.0, 1.0)]).unwrap(),
    );
    let paths = [Subpath::open(vec![big, space])];
    let e = stroke_cpu(
        &paths,
        &StrokeStyle::width(1.0),
        &FlattenOptions::tolerance(0.01).cap(4),
    )
    .unwrap_err();
    assert!(e.to_string().contains("segment 1"), "{e}");
    assert!(e.report().contains("2D"), "{}", e.report());
}

mod common;

/// Whether `p` lies in one of the triangles (vertex triples).
fn in_triangles(tris: &[[f32; 4]], p: DVec2) -> bool {
    tris.chunks_exact(3).any(|t| {
        let q = |i: usize| DVec2::new(f64::from(t[i][0]), f64::from(t[i][1]));
        let (a, b, c) = (q(0), q(1), q(2));
        let s = |u: DVec2, w: DVec2| (w - u).perp_dot(p - u);
        let (x, y, z) = (s(a, b), s(b, c), s(c, a));
        (x >= 0.0 && y >= 0.0 && z >= 0.0) || (x <= 0.0 && y <= 0.0 && z <= 0.0)
    })
}

#[test]
fn gpu_round_strokes_stay_within_the_tolerance_of_the_exact_stroke() {
    let Some(ctx) = common::gpu("gpu_round_strokes") else {
        return;
    };
    let engine = casteljau::gpu::StrokeEngine::new(&ctx.device).unwrap();
    let mut rng = Rng(0x2545f4914f6cdd1d);
    for (name, paths) in centrelines() {
        if paths.iter().any(|p| p.segments.is_empty()) {
            continue;
        }
        let lines = dense(&paths, 1e-4);
        for &(width, tol) in &[(1.0, 0.25), (10.0, 0.05), (40.0, 0.25), (160.0, 0.5)] {
            let style = StrokeStyle::width(width).join(Join::Round).cap(Cap::Round);
            let tris = engine
                .stroke(
                    &ctx.device,
                    &ctx.queue,
                    &paths,
                    &style,
                    &FlattenOptions::tolerance(tol),
                )
                .unwrap();
            assert!(tris.len() % 3 == 0 && !tris.is_empty());
            // Every triangle counter-clockwise (or degenerate).
            for t in tris.chunks_exact(3) {
                let area = (t[1][0] - t[0][0]) * (t[2][1] - t[0][1])
                    - (t[1][1] - t[0][1]) * (t[2][0] - t[0][0]);
                assert!(
                    area >= -1e-3 * width as f32,
                    "{name}: a clockwise triangle {t:?}"
                );
            }
            let r = width / 2.0;
            let (mut inside, mut outside) = (0, 0);
            for _ in 0..600 {
                let (a, b) =
                    lines[((rng.next() * lines.len() as f64) as usize).min(lines.len() - 1)];
                {
                    let c = a + (b - a) * rng.next();
                    let angle = rng.next() * std::f64::consts::TAU;
                    let dir = DVec2::new(angle.cos(), angle.sin());
                    let near = c + dir * (r - 1.05 * tol).max(0.0);
                    if distance(near, &lines) + 1e-4 < r - tol {
                        inside += 1;
                        assert!(
                            in_triangles(&tris, near),
                            "{name}, w {width}, tol {tol}: {near} is inside the exact stroke by more than the tolerance but not covered"
                        );
                    }
                    let n = (b - a).perp().normalize_or_zero();
                    let out = if n == DVec2::ZERO {
                        dir
                    } else {
                        n * if rng.next() < 0.5 { 1.0 } else { -1.0 }
                    };
                    let far = c + out * (r + 1.05 * tol);
                    if distance(far, &lines) - 1e-4 > r + tol {
                        outside += 1;
                        assert!(
                            !in_triangles(&tris, far),
                            "{name}, w {width}, tol {tol}: {far} is outside the exact stroke by more than the tolerance but covered"
                        );
                    }
                }
            }
            assert!(
                inside > 50 && outside > 10,
                "{name}: {inside} inside, {outside} outside"
            );
        }
    }
}

#[test]
fn gpu_strokes_cover_what_the_f64_strokes_cover() {
    // Miter, bevel and square caps: the GPU triangles against the f64 outline at the pixel
    // centres of a fine grid (only pixels within the tolerance of either boundary may differ).
    let Some(ctx) = common::gpu("gpu_strokes_cover") else {
        return;
    };
    let engine = casteljau::gpu::StrokeEngine::new(&ctx.device).unwrap();
    for (name, paths) in centrelines() {
        for (join, cap, dash) in [
            (Join::Miter, Cap::Butt, vec![]),
            (Join::Bevel, Cap::Square, vec![]),
            (Join::Round, Cap::Round, vec![]),
            (Join::Miter, Cap::Square, vec![17.0, 6.0, 0.0, 6.0]),
            (Join::Round, Cap::Round, vec![11.0, 5.0, 3.0]),
        ] {
            let style = StrokeStyle::width(9.0)
                .join(join)
                .cap(cap)
                .miter_limit(6.0)
                .dash(&dash, 2.5);
            let options = FlattenOptions::tolerance(0.05);
            let tris = engine
                .stroke(&ctx.device, &ctx.queue, &paths, &style, &options)
                .unwrap();
            let cpu = stroke_cpu(&paths, &style, &options).unwrap();
            let (mut differ, mut covered) = (0, 0);
            for i in 0..120 {
                for j in 0..120 {
                    let p = DVec2::new(-20.0 + i as f64 * 1.17, -20.0 + j as f64 * 1.17);
                    let (a, b) = (cpu.winding(p) != 0, in_triangles(&tris, p));
                    covered += usize::from(a);
                    differ += usize::from(a != b);
                }
            }
            assert!(
                covered > 300 && differ * 100 <= covered,
                "{name}, {join:?}, {cap:?}, dash {dash:?}: {differ} of {covered} grid points differ between the GPU and f64 strokes"
            );
        }
    }
}

#[test]
fn absurd_pens_are_errors_not_panics() {
    let paths = vec![Subpath::open(vec![poly(&[
        v(0.0, 0.0),
        v(50.0, 80.0),
        v(100.0, 0.0),
    ])])];
    let tol = FlattenOptions::tolerance(1e-3);
    let huge = StrokeStyle::width(1e300).join(Join::Round).cap(Cap::Round);
    let e = stroke_cpu(&paths, &huge, &tol).unwrap_err().to_string();
    assert!(e.contains("more than"), "{e}");
    if let Some(ctx) = common::gpu("absurd_pens") {
        let engine = casteljau::gpu::StrokeEngine::new(&ctx.device).unwrap();
        let e = engine
            .stroke(&ctx.device, &ctx.queue, &paths, &huge, &tol)
            .unwrap_err()
            .to_string();
        assert!(e.contains("stroke") || e.contains("tolerance"), "{e}");
        let fine = StrokeStyle::width(2.0).dash(&[1e-9, 1e-9], 0.0);
        let e = engine
            .stroke(&ctx.device, &ctx.queue, &paths, &fine, &tol)
            .unwrap_err()
            .report();
        assert!(e.contains("dash"), "{e}");
    }
}

#[test]
fn dashes_for_the_gpu_are_cut_at_exact_arc_length() {
    // A quarter circle of radius 10 (an exact conic, length 5π) and a line, dashed 2 on, 1 off:
    // every whole dash is 2 long along the curve, and the dashes cover 2/3 of the path.
    let quarter = conic(
        &[v(10.0, 0.0), v(10.0, 10.0), v(0.0, 10.0)],
        std::f64::consts::FRAC_1_SQRT_2,
    );
    let paths = vec![Subpath::open(vec![
        quarter,
        poly(&[v(0.0, 10.0), v(-20.0, 10.0)]),
    ])];
    let style = StrokeStyle::width(1.0)
        .cap(Cap::Round)
        .dash(&[2.0, 1.0], 0.0);
    let dashes = casteljau::stroke::dash_subpaths(&paths, &style, 1e-6).unwrap();
    let total = 5.0 * std::f64::consts::PI + 20.0;
    let lengths: Vec<f64> = dashes
        .iter()
        .map(|d| {
            d.segments
                .iter()
                .map(|s| casteljau::arclen::arc_length(s, 1e-9).unwrap())
                .sum()
        })
        .collect();
    let whole = (total / 3.0).floor() as usize;
    assert!(dashes.len() >= whole, "{} dashes", dashes.len());
    for (k, l) in lengths.iter().enumerate().take(whole) {
        assert!((l - 2.0).abs() < 1e-6, "dash {k} is {l} long");
    }
    // A zero-length dash is a dot: round caps draw it, butt caps drop it.
    let dots = StrokeStyle::width(1.0)
        .cap(Cap::Round)
        .dash(&[0.0, 3.0], 0.0);
    let d = casteljau::stroke::dash_subpaths(&paths, &dots, 1e-6).unwrap();
    assert!(d.len() as f64 >= (total / 3.0).floor(), "{} dots", d.len());
    let butt = StrokeStyle::width(1.0).dash(&[0.0, 3.0], 0.0);
    assert!(casteljau::stroke::dash_subpaths(&paths, &butt, 1e-6)
        .unwrap()
        .is_empty());
}

#[test]
fn a_pattern_without_gaps_draws_solid_with_joins() {
    // "40 0": dashes that touch end to end are one continuous line, so the corners get their
    // miter joins (as resvg draws `painting/stroke-dasharray/n-0.svg`).
    let square = vec![Subpath::closed(vec![
        poly(&[v(0.0, 0.0), v(100.0, 0.0)]),
        poly(&[v(100.0, 0.0), v(100.0, 100.0)]),
        poly(&[v(100.0, 100.0), v(0.0, 100.0)]),
        poly(&[v(0.0, 100.0), v(0.0, 0.0)]),
    ])];
    let tol = FlattenOptions::tolerance(0.01);
    let gapless = stroke_cpu(
        &square,
        &StrokeStyle::width(20.0).dash(&[40.0, 0.0], 0.0),
        &tol,
    )
    .unwrap();
    let solid = stroke_cpu(&square, &StrokeStyle::width(20.0), &tol).unwrap();
    assert_eq!(gapless, solid);
    // The outer corner of the miter is covered.
    assert_ne!(gapless.winding(v(-9.0, -9.0)), 0);
}
