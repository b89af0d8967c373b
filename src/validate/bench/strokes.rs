//! The stroke section: casteljau's GPU and f64 strokes against lyon's `StrokeTessellator` and
//! `kurbo::stroke`, each outline checked against the exact stroke.

use super::*;

/// Stroke width of the stroke rows, in the curves' units (pixel-like for the default input).
pub const STROKE_WIDTH: f64 = 4.0;

/// How well a stroke output keeps the tolerance on a curve, for round joins and caps (exact
/// stroke: every point within r of the curve): the largest overshoot of an output vertex beyond
/// r, ÷ tol, or at least 1.0001 when a point at r − 1.0001·tol from the curve (along its normal,
/// 64 per curve) is not covered.
pub(super) fn stroke_deviation(
    seg: &Segment,
    r: f64,
    tol: f64,
    vertices: &[DVec2],
    covers: &dyn Fn(DVec2) -> bool,
) -> f64 {
    let dense: Vec<DVec2> = (0..=256)
        .map(|i| seg.eval(i as f64 / 256.0).truncate())
        .collect();
    let dist = |p: DVec2| {
        dense
            .windows(2)
            .map(|w| crate::hull::segment_distance(w[0], w[1], p))
            .fold(f64::INFINITY, f64::min)
    };
    let mut worst = vertices
        .iter()
        .map(|&p| (dist(p) - r).max(0.0))
        .fold(0.0, f64::max)
        / tol;
    for i in 0..64 {
        let t = (i as f64 + 0.5) / 64.0;
        let c = seg.eval(t).truncate();
        let n = seg.deriv_at(t, 1).truncate().perp().normalize_or_zero();
        for side in [1.0, -1.0] {
            let p = c + n * side * (r - 1.0001 * tol).max(0.0);
            if n != DVec2::ZERO && !covers(p) {
                worst = worst.max(1.0001);
            }
        }
    }
    worst
}

/// Whether `p` is in one of the triangles.
pub(super) fn in_triangles(tris: &[DVec2], p: DVec2) -> bool {
    tris.chunks_exact(3).any(|t| {
        let s = |a: DVec2, b: DVec2| (b - a).perp_dot(p - a);
        let (x, y, z) = (s(t[0], t[1]), s(t[1], t[2]), s(t[2], t[0]));
        (x >= 0.0 && y >= 0.0 && z >= 0.0) || (x <= 0.0 && y <= 0.0 && z <= 0.0)
    })
}

/// lyon's `StrokeTessellator` on one curve: triangle vertices (three per triangle).
pub fn lyon_stroke(seg: &Segment, width: f64, tol: f64) -> Option<Vec<DVec2>> {
    peer_points(seg, false)?;
    // A path, a tessellator and buffers of its own.
    let path = lyon_path_of_all(std::slice::from_ref(seg));
    let mut out = lyon_tessellation::VertexBuffers::new();
    let mut tessellator = lyon_tessellation::StrokeTessellator::new();
    lyon_stroke_all(&path, width, tol, &mut tessellator, &mut out)?;
    Some(
        out.indices
            .iter()
            .map(|&i| out.vertices[i as usize])
            .collect(),
    )
}

/// Every curve of `segments` that lyon strokes as one subpath of one lyon path (built once, as
/// casteljau's stroke row gets its subpaths made).
pub fn lyon_path_of_all(segments: &[Segment]) -> lyon_tessellation::path::Path {
    use lyon_tessellation::math::point;
    let mut b = lyon_tessellation::path::Path::builder();
    for c in segments.iter().filter_map(|s| peer_points(s, false)) {
        let p = |i: usize| point(c[i].x as f32, c[i].y as f32);
        b.begin(p(0));
        if c.len() == 3 {
            b.quadratic_bezier_to(p(1), p(2));
        } else {
            b.cubic_bezier_to(p(1), p(2), p(3));
        }
        b.end(false);
    }
    b.build()
}

/// lyon's `StrokeTessellator` on `path` in one call, with the tessellator and the buffers kept
/// from call to call (cleared first): what a caller who strokes many curves at once runs. The
/// triangle count, or `None` where lyon fails.
pub fn lyon_stroke_all(
    path: &lyon_tessellation::path::Path,
    width: f64,
    tol: f64,
    tessellator: &mut lyon_tessellation::StrokeTessellator,
    out: &mut lyon_tessellation::VertexBuffers<DVec2, u32>,
) -> Option<usize> {
    use lyon_tessellation::{BuffersBuilder, LineCap, LineJoin, StrokeOptions, StrokeVertex};
    out.vertices.clear();
    out.indices.clear();
    let options = StrokeOptions::tolerance(tol as f32)
        .with_line_width(width as f32)
        .with_line_join(LineJoin::Round)
        .with_line_cap(LineCap::Round);
    tessellator
        .tessellate_path(
            path,
            &options,
            &mut BuffersBuilder::new(out, |v: StrokeVertex| {
                let q = v.position();
                DVec2::new(f64::from(q.x), f64::from(q.y))
            }),
        )
        .ok()?;
    Some(out.indices.len() / 3)
}

/// `kurbo::stroke` on one curve (at half the tolerance), flattened by `kurbo::flatten` (the other
/// half): closed rings.
pub fn kurbo_stroke(seg: &Segment, width: f64, tol: f64) -> Option<Vec<Vec<DVec2>>> {
    use kurbo::{BezPath, PathEl, Point};
    let c = peer_points(seg, false)?;
    let p = |i: usize| Point::new(c[i].x, c[i].y);
    let mut path = BezPath::new();
    path.move_to(p(0));
    match c.len() {
        2 => path.line_to(p(1)),
        3 => path.quad_to(p(1), p(2)),
        _ => path.curve_to(p(1), p(2), p(3)),
    }
    let style = kurbo::Stroke::new(width)
        .with_join(kurbo::Join::Round)
        .with_caps(kurbo::Cap::Round);
    let outline = kurbo::stroke(path, &style, &kurbo::StrokeOpts::default(), tol * 0.5);
    let mut rings: Vec<Vec<DVec2>> = Vec::new();
    kurbo::flatten(outline, tol * 0.5, |el| match el {
        PathEl::MoveTo(q) => rings.push(vec![DVec2::new(q.x, q.y)]),
        PathEl::LineTo(q) => {
            if let Some(r) = rings.last_mut() {
                r.push(DVec2::new(q.x, q.y));
            }
        }
        _ => {}
    });
    Some(rings)
}

impl Runner<'_> {
    /// Stroke expansion: each curve stroked on its own (width [`STROKE_WIDTH`], round joins and
    /// caps) at the bench's tolerance, on the GPU (triangles), in f64 (rings of lines), by lyon's
    /// `StrokeTessellator` (triangles) and by `kurbo::stroke` (rings, after `kurbo::flatten`).
    pub(super) fn strokes(&mut self, ctx: Option<&GpuContext>) -> Result<()> {
        use crate::stroke::{stroke_cpu, Cap, Join, StrokeStyle, Subpath};
        let (tol, width) = (self.options.tolerance, STROKE_WIDTH);
        let r = width * 0.5;
        let segments: Vec<Segment> = self
            .segments
            .iter()
            .filter(|s| s.dim() == crate::Dim::Two && s.interval() == (0.0, 1.0))
            .cloned()
            .collect();
        if segments.is_empty() {
            self.notes
                .push("stroke rows left out: strokes take 2D segments on [0, 1]".into());
            return Ok(());
        }
        let subpaths: Vec<Subpath> = segments
            .iter()
            .map(|s| Subpath::open(vec![s.clone()]))
            .collect();
        let style = StrokeStyle::width(width).join(Join::Round).cap(Cap::Round);
        let options = FlattenOptions::tolerance(tol);
        let check = DEVIATION_CHECK.min(segments.len());
        let n = segments.len();
        if let Some(ctx) = ctx {
            self.tick("GPU strokes");
            let (device, queue) = (&ctx.device, &ctx.queue);
            let engine = crate::gpu::StrokeEngine::new(device)?;
            let timer = GpuTimer::new(device, queue);
            let mut frame = crate::gpu::StrokeFrame::new();
            let mut prepare = Vec::new();
            let (g, w, ()) = timed(self.options.repeats, || {
                let start = Instant::now();
                engine.prepare(device, queue, &mut frame, &[(&subpaths, &style)], &options)?;
                prepare.push(start.elapsed().as_secs_f64());
                Ok((
                    run_gpu(ctx, timer.as_ref(), |e| engine.record(e, &frame))?,
                    (),
                ))
            })?;
            let tris: Vec<DVec2> = engine
                .read_back(device, queue, &frame)?
                .iter()
                .map(|v| DVec2::new(f64::from(v[0]), f64::from(v[1])))
                .collect();
            // The check: the first curves again, each its own stroke, so that each curve's
            // triangles are known (its pieces' draws): every vertex within r + tol of the curve
            // and the band r − tol around it covered.
            let strokes: Vec<(&[Subpath], &StrokeStyle)> = subpaths[..check]
                .iter()
                .map(|s| (std::slice::from_ref(s), &style))
                .collect();
            let mut checked = crate::gpu::StrokeFrame::new();
            engine.prepare(device, queue, &mut checked, &strokes, &options)?;
            let mut encoder = device.create_command_encoder(&Default::default());
            engine.record(&mut encoder, &checked);
            queue.submit([encoder.finish()]);
            let per_curve = engine.read_back_strokes(device, queue, &checked)?;
            let dev = per_curve
                .par_iter()
                .enumerate()
                .map(|(i, v)| {
                    let mine: Vec<DVec2> = v
                        .iter()
                        .map(|v| DVec2::new(f64::from(v[0]), f64::from(v[1])))
                        .collect();
                    stroke_deviation(&segments[i], r, tol, &mine, &|p| in_triangles(&mine, p))
                })
                .reduce(|| 0.0, f64::max);
            let count = tris.len() as u64 / 3;
            let r = stroke_row(
                "casteljau stroke (triangles)",
                "gpu",
                (g, w),
                (n, count),
                dev,
            );
            // The host's part: centreline planning, piece metadata and the upload.
            self.rows.push(BenchRow {
                cpu_seconds: Some(median(prepare)),
                ..r
            });
            // The same with the triangles stored as vec2.
            let vec2 = crate::gpu::PositionFormat::Vec2;
            let mut two = crate::gpu::StrokeFrame::new().with_positions(vec2);
            let (g2, w2, ()) = timed(self.options.repeats, || {
                engine.prepare(device, queue, &mut two, &[(&subpaths, &style)], &options)?;
                Ok((
                    run_gpu(ctx, timer.as_ref(), |e| engine.record(e, &two))?,
                    (),
                ))
            })?;
            self.notes.push(format!(
                "casteljau stroke, GPU: the centrelines are flattened with vec2 positions; with the triangles stored as vec2 too (StrokeFrame::with_positions(PositionFormat::Vec2)) the frame takes {} against the row's {}",
                timing_note(g2, w2),
                timing_note(g, w)
            ));
        }
        self.tick("CPU strokes");
        let (_, w, outline) = timed(self.options.repeats.min(3), || {
            Ok((None, stroke_cpu(&subpaths, &style, &options)?))
        })?;
        let lines = outline.line_count() as u64;
        // One ring per open curve, in order.
        let dev = (0..check.min(outline.rings.len()))
            .into_par_iter()
            .map(|i| {
                let ring = std::slice::from_ref(&outline.rings[i]);
                stroke_deviation(&segments[i], r, tol, &outline.rings[i], &|p| {
                    crate::stroke::winding(ring, p) != 0
                })
            })
            .reduce(|| 0.0, f64::max);
        self.rows.push(stroke_row(
            "casteljau stroke, f64 (lines)",
            "cpu",
            (None, w),
            (n, lines),
            dev,
        ));
        let taken: Vec<Segment> = segments
            .iter()
            .filter(|s| peer_supported(s))
            .cloned()
            .collect();
        if taken.is_empty() {
            self.notes.push(
                "lyon and kurbo stroke rows left out: they stroke polynomial quadratics and cubics only"
                    .into(),
            );
            return Ok(());
        }
        if taken.len() < segments.len() {
            self.notes.push(format!(
                "lyon and kurbo stroke rows: the {} of {} curves they take (polynomial quadratics and cubics)",
                taken.len(),
                segments.len()
            ));
        }
        let m = taken.len().max(1);
        let check = check.min(taken.len());
        self.tick("lyon StrokeTessellator");
        let (_, w, out) = timed(self.options.repeats.min(3), || {
            Ok((
                None,
                taken
                    .iter()
                    .map(|s| lyon_stroke(s, width, tol).unwrap_or_default())
                    .collect::<Vec<_>>(),
            ))
        })?;
        let count: u64 = out.iter().map(|t| t.len() as u64 / 3).sum();
        let dev = (0..check)
            .into_par_iter()
            .map(|i| stroke_deviation(&taken[i], r, tol, &out[i], &|p| in_triangles(&out[i], p)))
            .reduce(|| 0.0, f64::max);
        self.rows.push(stroke_row(
            "lyon StrokeTessellator (triangles)",
            "cpu",
            (None, w),
            (m, count),
            dev,
        ));
        // Like for like with casteljau's row (one call for every curve): one lyon path of every
        // curve, one tessellator and one set of buffers kept across runs. The same tessellator
        // and options as the row above, so its deviation is that row's.
        self.tick("lyon StrokeTessellator, all curves at once");
        let path = lyon_path_of_all(&taken);
        let mut tessellator = lyon_tessellation::StrokeTessellator::new();
        let mut buffers = lyon_tessellation::VertexBuffers::new();
        let (_, w, all) = timed(self.options.repeats.min(3), || {
            Ok((
                None,
                lyon_stroke_all(&path, width, tol, &mut tessellator, &mut buffers),
            ))
        })?;
        if let Some(all) = all {
            self.rows.push(stroke_row(
                "lyon StrokeTessellator, all curves at once (triangles)",
                "cpu",
                (None, w),
                (m, all as u64),
                dev,
            ));
            self.notes.push("lyon StrokeTessellator, all curves at once: one lyon path of every curve (built outside the timing, as casteljau's subpaths are), one tessellator and one set of buffers kept across runs, like for like with casteljau's f64 row (one stroke_cpu call for every curve); the per-curve lyon row builds a path, a tessellator and buffers for each curve; its deviation is the per-curve row's (the same tessellator and options)".into());
        }
        self.tick("kurbo::stroke");
        let (_, w, out) = timed(self.options.repeats.min(3), || {
            Ok((
                None,
                taken
                    .iter()
                    .map(|s| kurbo_stroke(s, width, tol).unwrap_or_default())
                    .collect::<Vec<_>>(),
            ))
        })?;
        let count: u64 = out
            .iter()
            .map(|rings| rings.iter().map(|r| r.len() as u64).sum::<u64>())
            .sum();
        let dev = (0..check)
            .into_par_iter()
            .map(|i| {
                let verts: Vec<DVec2> = out[i].iter().flatten().copied().collect();
                stroke_deviation(&taken[i], r, tol, &verts, &|p| {
                    crate::stroke::winding(&out[i], p) != 0
                })
            })
            .reduce(|| 0.0, f64::max);
        self.rows.push(stroke_row(
            "kurbo::stroke + flatten (lines)",
            "cpu",
            (None, w),
            (m, count),
            dev,
        ));
        Ok(())
    }
}

/// A stroke row: `outputs` (triangles or lines) over `curves` curves, one thread.
pub(super) fn stroke_row(
    name: &str,
    backend: &'static str,
    (gpu, wall): (Option<f64>, f64),
    (curves, outputs): (usize, u64),
    deviation: f64,
) -> BenchRow {
    let mut r = row("stroke", name, backend, 1, gpu, wall, curves, outputs);
    r.lines_per_curve = Some(outputs as f64 / curves.max(1) as f64);
    r.worst_deviation_over_tolerance = Some(deviation);
    r
}
