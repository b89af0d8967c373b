//! The outline builder: chords into rectangles, turns into join pieces (wedges inside a
//! segment, the style's join between segments), caps, and the rings they chain into
//! (`docs/stroke.md`, "The construction").

use super::*;

/// A polyline vertex: its point and where it lies on the centreline (segment, parameter).
#[derive(Clone, Copy, Debug)]
pub(super) struct Vertex {
    pub(super) p: DVec2,
    pub(super) seg: usize,
    pub(super) t: f64,
}

/// Whether a turn is inside a segment (a wedge of the normals' sweep) or between segments (the
/// style's join).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Turn {
    Smooth,
    Styled,
}

/// A straight step of the centreline from `q` along unit `u` for `len` (0 for an exact tangent
/// at a segment's end), entered by `turn`.
#[derive(Clone, Copy, Debug)]
pub(super) struct Entry {
    pub(super) q: DVec2,
    pub(super) u: DVec2,
    pub(super) len: f64,
    pub(super) turn: Turn,
}

impl Entry {
    pub(super) fn end(&self) -> DVec2 {
        self.q + self.u * self.len
    }
    pub(super) fn reversed(&self, turn: Turn) -> Entry {
        Entry {
            q: self.end(),
            u: -self.u,
            len: self.len,
            turn,
        }
    }
}

/// Left normal.
pub(super) fn normal(u: DVec2) -> DVec2 {
    DVec2::new(-u.y, u.x)
}

/// Rotate unit `v` by `angle` radians.
pub(super) fn rotate(v: DVec2, angle: f64) -> DVec2 {
    let (s, c) = angle.sin_cos();
    rotate_by(v, s, c)
}

/// Rotate `v` by the angle whose sine and cosine are `s` and `c`.
pub(super) fn rotate_by(v: DVec2, s: f64, c: f64) -> DVec2 {
    DVec2::new(v.x * c - v.y * s, v.x * s + v.y * c)
}

/// The sines and cosines of a round cap's inner points, πi/k for i in 1..k, k = ⌈π/step⌉ (at
/// least 2): the same for every cap of a stroke, so made once.
pub(super) fn cap_turns(arc_step: f64) -> Vec<(f64, f64)> {
    let k = (std::f64::consts::PI / arc_step).ceil().max(2.0) as usize;
    (1..k)
        .map(|i| (std::f64::consts::PI * i as f64 / k as f64).sin_cos())
        .collect()
}

/// Largest angle per inscribed edge with sagitta r(1 − cos(φ/2)) ≤ `tolerance`.
pub(super) fn arc_step(r: f64, tolerance: f64) -> f64 {
    if tolerance >= r {
        std::f64::consts::PI
    } else {
        (2.0 * (1.0 - tolerance / r).acos()).max(1e-9)
    }
}

/// Exact unit tangents at a segment's start and end (direction to the first, from the last
/// control point distinct from the end point), or `None` when all its control points coincide.
pub(crate) fn end_tangents(seg: &Segment) -> Option<(DVec2, DVec2)> {
    // The control points on the stack (the planner's largest degree; above it, on the heap):
    // the GPU stroker asks this of every input segment, every frame.
    let mut points = [DVec2::ZERO; crate::MAX_DEGREE + 1];
    if seg.degree() >= points.len() {
        let cps: Vec<DVec2> = seg.control_points().iter().map(|p| p.truncate()).collect();
        return polygon_end_tangents(&cps);
    }
    let mut n = 0;
    // x/w as `control_points` projects them (exact for w = 1).
    seg.for_each_homogeneous(|h| {
        points[n] = h.truncate().truncate() / h.w;
        n += 1;
    });
    polygon_end_tangents(&points[..n])
}

/// The unit directions from a control polygon's first point to the first point distinct from
/// it, and from the last point distinct from its end to the end (a Bézier curve's exact end
/// tangents, rational ones with positive weights included); `None` when all points coincide.
pub(crate) fn polygon_end_tangents(points: &[DVec2]) -> Option<(DVec2, DVec2)> {
    let (&p0, &pn) = (points.first()?, points.last()?);
    let start = points.iter().find(|&&p| p != p0).map(|&p| p - p0)?;
    let end = points.iter().rev().find(|&&p| p != pn).map(|&p| pn - p)?;
    let (s, e) = (start.normalize_or_zero(), end.normalize_or_zero());
    (s != DVec2::ZERO && e != DVec2::ZERO).then_some((s, e))
}

pub(super) struct Builder<'a> {
    pub(super) r: f64,
    pub(super) arc_step: f64,
    pub(super) arc_tolerance: f64,
    pub(super) sliver: f64,
    pub(super) style: &'a StrokeStyle,
    /// [`cap_turns`] of `arc_step`.
    pub(super) cap_turns: Vec<(f64, f64)>,
    /// The vertices of the subpath being stroked, kept from subpath to subpath.
    pub(super) run: Vec<Vertex>,
    pub(super) out: StrokeOutline,
    pub(super) points: usize,
    /// A ring outgrew [`MAX_STROKE_POINTS`] while being built.
    pub(super) overflow: std::cell::Cell<bool>,
}

/// The subpaths' centrelines, ready to flatten in one call: their segments of non-zero length
/// (and the lines that close them), their end tangents and their indices in the input.
#[derive(Default)]
pub(super) struct Centrelines {
    /// Every subpath's segments, one after another.
    pub(super) segs: Vec<Segment>,
    pub(super) tangents: Vec<(DVec2, DVec2)>,
    /// The input index of each segment (a closing line takes its subpath's first).
    pub(super) input: Vec<usize>,
    /// Each subpath's range of `segs`, and its start.
    pub(super) subpaths: Vec<(std::ops::Range<usize>, DVec2)>,
}

impl Centrelines {
    /// Add subpath `sub`, whose first segment is input segment `first_index`; on an error
    /// nothing of it is kept.
    pub(super) fn add(&mut self, sub: &Subpath, first_index: usize) -> Result<()> {
        let begin = self.segs.len();
        let added = self.push_segments(sub, first_index);
        if added.is_err() {
            self.segs.truncate(begin);
            self.tangents.truncate(begin);
            self.input.truncate(begin);
        }
        added
    }

    fn push_segments(&mut self, sub: &Subpath, first_index: usize) -> Result<()> {
        let begin = self.segs.len();
        // Drop zero-length segments; close with a line where needed.
        for (i, s) in sub.segments.iter().enumerate() {
            if s.dim() != Dim::Two {
                return Err(Error::InvalidArgument {
                    name: "segment",
                    reason: "strokes need 2D segments".into(),
                }
                .in_segment(first_index + i));
            }
            if let Some(t) = end_tangents(s) {
                self.segs.push(s.clone());
                self.tangents.push(t);
                self.input.push(first_index + i);
            }
        }
        let start = self.segs[begin..]
            .first()
            .map_or(sub.start, |s| s.eval(s.interval().0).truncate());
        if sub.closed {
            if let Some(last) = self.segs[begin..].last() {
                let end = last.eval(last.interval().1).truncate();
                if end != start {
                    let line = crate::BezierCurve::new_2d(&[end, start])?;
                    self.segs.push(Segment::Polynomial(line));
                    self.tangents
                        .push(((start - end).normalize(), (start - end).normalize()));
                    self.input.push(first_index);
                }
            }
        }
        self.subpaths.push((begin..self.segs.len(), start));
        Ok(())
    }
}

impl Builder<'_> {
    /// Stroke subpath `k` of `c` from the flattening of all of them (`flat`, one range per
    /// segment of `c`).
    pub(super) fn subpath(
        &mut self,
        c: &Centrelines,
        k: usize,
        sub: &Subpath,
        flat: &crate::tolerance::Polylines,
        pattern: Option<&[f64]>,
    ) -> Result<()> {
        let (range, start) = (c.subpaths[k].0.clone(), c.subpaths[k].1);
        if range.is_empty() {
            // A zero-length subpath: SVG caps it along the x axis.
            self.dot(start, DVec2::X);
            return self.check();
        }
        let mut run = std::mem::take(&mut self.run);
        run.clear();
        for (j, i) in range.clone().enumerate() {
            for (p, &t) in flat.points_of(i).iter().zip(flat.t_of(i)) {
                run.push(Vertex {
                    p: p.truncate(),
                    seg: j,
                    t,
                });
            }
        }
        let ctx = Centreline {
            segs: &c.segs[range.clone()],
            tangents: &c.tangents[range],
        };
        match pattern {
            None if sub.closed => self.closed_run(&ctx, &run),
            None => self.open_run(&ctx, &run),
            Some(pattern) => self.dashes(&ctx, &run, sub.closed, pattern)?,
        }
        self.run = run;
        self.check()
    }

    pub(super) fn check(&self) -> Result<()> {
        if self.points > MAX_STROKE_POINTS || self.overflow.get() {
            return Err(Error::InvalidArgument {
                name: "stroke",
                reason: format!(
                    "the outline needs more than {MAX_STROKE_POINTS} points (a dash pattern too fine for the path's length, or a tolerance too small for the width)"
                ),
            });
        }
        Ok(())
    }

    pub(super) fn push_ring(&mut self, ring: Vec<DVec2>) {
        if ring.len() >= 3 {
            self.points += ring.len();
            self.out.rings.push(ring);
        }
    }

    /// A zero-length subpath or dash at `p`, caps along `u`.
    pub(super) fn dot(&mut self, p: DVec2, u: DVec2) {
        let r = self.r;
        let n = normal(u);
        match self.style.cap {
            Cap::Butt => {}
            Cap::Square => self.push_ring(vec![
                p + (u - n) * r,
                p + (u + n) * r,
                p + (n - u) * r,
                p - (u + n) * r,
            ]),
            Cap::Round => {
                let k = (std::f64::consts::TAU / self.arc_step).ceil().max(4.0) as usize;
                let ring = (0..k)
                    .map(|i| p + rotate(u, std::f64::consts::TAU * i as f64 / k as f64) * r)
                    .collect();
                self.push_ring(ring);
            }
        }
    }

    pub(super) fn open_run(&mut self, c: &Centreline, run: &[Vertex]) {
        let entries = c.entries(run);
        if !entries.iter().any(|e| e.len > 0.0) {
            let u = entries.first().map_or(DVec2::X, |e| e.u);
            self.dot(run[0].p, u);
            return;
        }
        let reversed = reverse(&entries);
        // Room for both sides and caps (a joint's arcs aside): the ring rarely grows.
        let mut ring = Vec::with_capacity(2 * (entries.len() + self.cap_turns.len()) + 4);
        self.side(&mut ring, &entries, false);
        let last = entries[entries.len() - 1];
        self.cap(&mut ring, last.end(), last.u);
        self.side(&mut ring, &reversed, false);
        self.cap(&mut ring, entries[0].q, -entries[0].u);
        self.push_ring(ring);
    }

    pub(super) fn closed_run(&mut self, c: &Centreline, run: &[Vertex]) {
        let mut entries = c.entries(run);
        if !entries.iter().any(|e| e.len > 0.0) {
            let u = entries.first().map_or(DVec2::X, |e| e.u);
            self.dot(run[0].p, u);
            return;
        }
        entries[0].turn = Turn::Styled;
        let mut reversed = reverse(&entries);
        reversed[0].turn = Turn::Styled;
        for e in [&entries, &reversed] {
            let mut ring = Vec::with_capacity(e.len() + 4);
            self.side(&mut ring, e, true);
            self.push_ring(ring);
        }
    }

    /// The right-hand offset of `entries` (with the joins), appended to `ring`; `closed` adds the
    /// join from the last entry back to the first.
    pub(super) fn side(&self, ring: &mut Vec<DVec2>, entries: &[Entry], closed: bool) {
        let r = self.r;
        ring.push(entries[0].q - normal(entries[0].u) * r);
        for (k, e) in entries.iter().enumerate() {
            if ring.len() + self.points > MAX_STROKE_POINTS {
                self.overflow.set(true);
                return;
            }
            let end = e.end();
            if e.len > 0.0 {
                ring.push(end - normal(e.u) * r);
            }
            let next = if k + 1 < entries.len() {
                entries[k + 1]
            } else if closed {
                entries[0]
            } else {
                break;
            };
            self.join(ring, end, e, &next);
        }
        if closed {
            // The wrap join ended where the ring starts.
            if ring.len() > 1 && ring.last() == ring.first() {
                ring.pop();
            }
        }
    }

    /// The right-hand side of the turn at `v` from `a` into `b` (the last point pushed is
    /// v − r·n(a)).
    pub(super) fn join(&self, ring: &mut Vec<DVec2>, v: DVec2, a: &Entry, b: &Entry) {
        let (cross, dot) = (a.u.perp_dot(b.u), a.u.dot(b.u));
        let r = self.r;
        // A turn this small leaves a sliver at most r·|sin θ| ≤ τ/1000 wide: none.
        if dot > 0.0 && r * cross.abs() <= self.sliver {
            return;
        }
        // Unit directions: cos θ = dot and sin θ = |cross| for the turn θ ∈ [0, π]; the angle
        // itself only where a round join needs arcs (docs/stroke.md, "Joins without angles").
        let sin = cross.abs();
        let (oa, ob) = (-normal(a.u), -normal(b.u));
        let left_turn = cross > 0.0 || (cross == 0.0 && dot < 0.0);
        if !left_turn {
            // Inner side: through the intersection of the offset lines where both rectangles
            // contain the cut-off quadrilateral, else through the vertex (θ < π/2, with
            // tan(θ/2) = sin θ/(1 + cos θ)).
            let shortest = a.len.min(b.len);
            if dot > 0.0 && r * sin / (1.0 + dot) <= shortest && r * sin <= shortest {
                ring.pop();
                ring.push(v + (oa + ob) * (r / (1.0 + oa.dot(ob))));
            } else {
                ring.push(v);
                ring.push(v + ob * r);
            }
            return;
        }
        let join = match b.turn {
            Turn::Styled => self.style.join,
            Turn::Smooth => Join::Round,
        };
        let cos_half = (0.5 * (1.0 + dot)).max(0.0).sqrt();
        // The two offset lines' intersection: it lies on both offset edges, so the edge ends
        // v + r·oa and v + r·ob between it and the edges' far ends are not needed.
        let tip = |ring: &mut Vec<DVec2>| {
            if a.len > 0.0 {
                ring.pop();
            }
            ring.push(v + (oa + ob) * (r / (1.0 + oa.dot(ob))));
            if b.len <= 0.0 {
                ring.push(v + ob * r);
            }
        };
        match join {
            Join::Miter if cos_half > 0.0 && 1.0 / cos_half <= self.style.miter_limit => {
                return tip(ring);
            }
            Join::Miter | Join::Bevel => {}
            Join::Round => {
                if cos_half > 0.5 && r * (1.0 / cos_half - 1.0) <= self.arc_tolerance {
                    return tip(ring);
                } else {
                    let theta = cross.atan2(dot).abs();
                    let k = (theta / self.arc_step).ceil().max(1.0) as usize;
                    for i in 1..k {
                        ring.push(v + rotate(oa, theta * i as f64 / k as f64) * r);
                    }
                }
            }
        }
        ring.push(v + ob * r);
    }

    /// The cap at end point `v` of direction `u`, from v − r·n(u) (pushed) to v + r·n(u) (pushed
    /// by the next side).
    pub(super) fn cap(&self, ring: &mut Vec<DVec2>, v: DVec2, u: DVec2) {
        let r = self.r;
        let n = normal(u);
        match self.style.cap {
            Cap::Butt => {}
            Cap::Square => {
                ring.push(v + (u - n) * r);
                ring.push(v + (u + n) * r);
            }
            Cap::Round => {
                for &(s, c) in &self.cap_turns {
                    ring.push(v + rotate_by(-n, s, c) * r);
                }
            }
        }
    }

    /// Cut `run` by the dash pattern and stroke each dash as an open run (a closed subpath's last
    /// and first dashes join at its start when both reach it).
    pub(super) fn dashes(
        &mut self,
        c: &Centreline,
        run: &[Vertex],
        closed: bool,
        pattern: &[f64],
    ) -> Result<()> {
        // Refuse before cutting a pattern that would make more dashes than the budget allows.
        let length: f64 = run.windows(2).map(|w| (w[1].p - w[0].p).length()).sum();
        let dashes = dash_count(pattern, length);
        if dashes.is_nan() || dashes > MAX_DASHES as f64 {
            self.points = MAX_STROKE_POINTS + 1;
            return self.check();
        }
        let (mut i, mut left) = dash_start(pattern, self.style.dash_offset);
        let mut on = i % 2 == 0;
        let starts_on = on;
        let mut dashes: Vec<Vec<Vertex>> = Vec::new();
        let mut cur: Vec<Vertex> = if on { vec![run[0]] } else { Vec::new() };
        for w in run.windows(2) {
            let (a, b) = (w[0], w[1]);
            let len = (b.p - a.p).length();
            let mut pos = 0.0;
            while len - pos > left {
                pos += left;
                let f = pos / len;
                let v = Vertex {
                    p: a.p + (b.p - a.p) * f,
                    seg: a.seg,
                    t: if a.seg == b.seg {
                        a.t + (b.t - a.t) * f
                    } else {
                        a.t
                    },
                };
                if on {
                    cur.push(v);
                    dashes.push(std::mem::take(&mut cur));
                    if dashes.len() > MAX_STROKE_POINTS / 4 {
                        self.points = MAX_STROKE_POINTS + 1;
                        return self.check();
                    }
                } else {
                    cur = vec![v];
                }
                on = !on;
                i = (i + 1) % pattern.len();
                left = pattern[i];
            }
            left -= len - pos;
            if on {
                cur.push(b);
            }
        }
        let ends_on = on && !cur.is_empty();
        if ends_on {
            dashes.push(cur);
        }
        if closed && starts_on && ends_on {
            if dashes.len() == 1 {
                // Never off: the whole closed subpath.
                self.closed_run(c, run);
                return Ok(());
            }
            // The last dash continues into the first through the start's join.
            let first = dashes.remove(0);
            let n = c.segs.len();
            if let Some(last) = dashes.last_mut() {
                last.extend(first.iter().map(|v| Vertex {
                    seg: v.seg + n,
                    ..*v
                }));
            }
        }
        for d in &dashes {
            self.open_run(c, d);
            self.check()?;
        }
        Ok(())
    }
}

/// The centreline's exact tangents, for the entries of a run.
pub(super) struct Centreline<'a> {
    pub(super) segs: &'a [Segment],
    pub(super) tangents: &'a [(DVec2, DVec2)],
}

impl Centreline<'_> {
    /// The unit tangent at a vertex (exact at segment ends; `None` where the derivative
    /// vanishes inside a segment).
    pub(super) fn tangent(&self, v: &Vertex) -> Option<DVec2> {
        let j = v.seg % self.segs.len();
        let (t0, t1) = self.segs[j].interval();
        if v.t <= t0 {
            return Some(self.tangents[j].0);
        }
        if v.t >= t1 {
            return Some(self.tangents[j].1);
        }
        let d = self.segs[j].deriv_at(v.t, 1).truncate().normalize_or_zero();
        (d != DVec2::ZERO && d.is_finite()).then_some(d)
    }

    /// The steps of a run: chords, and the exact tangents at its ends and at segment boundaries
    /// (zero-length entries), with the styled turn between segments.
    pub(super) fn entries(&self, run: &[Vertex]) -> Vec<Entry> {
        let mut out: Vec<Entry> = Vec::with_capacity(run.len() + 4);
        let mut styled = false;
        let push = |out: &mut Vec<Entry>, q: DVec2, u: DVec2, len: f64, styled: &mut bool| {
            let turn = if std::mem::take(styled) {
                Turn::Styled
            } else {
                Turn::Smooth
            };
            out.push(Entry { q, u, len, turn });
        };
        if let Some(t) = self.tangent(&run[0]) {
            push(&mut out, run[0].p, t, 0.0, &mut styled);
        }
        for w in run.windows(2) {
            let (a, b) = (&w[0], &w[1]);
            if a.seg != b.seg {
                if let Some(t) = self.tangent(a) {
                    push(&mut out, a.p, t, 0.0, &mut styled);
                }
                styled = true;
            }
            let d = b.p - a.p;
            let len = d.length();
            if len > 0.0 && len.is_finite() {
                push(&mut out, a.p, d / len, len, &mut styled);
            }
            if a.seg != b.seg {
                if let Some(t) = self.tangent(b) {
                    push(&mut out, b.p, t, 0.0, &mut styled);
                }
            }
        }
        if let Some(last) = run.last() {
            if let Some(t) = self.tangent(last) {
                push(&mut out, last.p, t, 0.0, &mut styled);
            }
        }
        if out.is_empty() {
            out.push(Entry {
                q: run[0].p,
                u: DVec2::X,
                len: 0.0,
                turn: Turn::Smooth,
            });
        }
        out
    }
}

/// The entries walked backward (the left side as a right side), each entered by the turn that
/// left it going forward.
pub(super) fn reverse(entries: &[Entry]) -> Vec<Entry> {
    let m = entries.len();
    (0..m)
        .map(|i| {
            let turn = if i == 0 {
                Turn::Smooth
            } else {
                entries[m - i].turn
            };
            entries[m - 1 - i].reversed(turn)
        })
        .collect()
}
