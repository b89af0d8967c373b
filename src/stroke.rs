//! Stroke expansion to a guaranteed tolerance: the outline of a path drawn with a pen of width
//! `w`, with joins, caps and dashes as SVG specifies them, as closed polygons to fill with the
//! non-zero rule.
//!
//! ```
//! use casteljau::stroke::{stroke_cpu, Cap, Join, StrokeStyle, Subpath};
//! use casteljau::tolerance::FlattenOptions;
//! use casteljau::{BezierCurve, Segment};
//! use glam::DVec2;
//!
//! let arc = BezierCurve::new_2d(&[
//!     DVec2::new(0.0, 0.0),
//!     DVec2::new(50.0, 80.0),
//!     DVec2::new(100.0, 0.0),
//! ])?;
//! let path = Subpath::open(vec![Segment::Polynomial(arc)]);
//! let style = StrokeStyle::width(10.0).join(Join::Round).cap(Cap::Round);
//! let outline = stroke_cpu(&[path], &style, &FlattenOptions::tolerance(0.1))?;
//! // The middle of the centreline is inside, a point 6 units off the start is outside.
//! assert_ne!(outline.winding(DVec2::new(50.0, 40.0)), 0);
//! assert_eq!(outline.winding(DVec2::new(-6.0, 0.0)), 0);
//! # Ok::<(), casteljau::Error>(())
//! ```
//!
//! # The construction
//!
//! Let r = w/2 and τ the tolerance. Each subpath's centreline C is flattened adaptively
//! ([`flatten_cpu`]) to a polyline P within δ = τ/2 of it (both ways: each chord's
//! points are within δ of the curve and each curve point within δ of its chord). The outline is
//! the chain sum of simple, positively oriented pieces:
//! - one rectangle per chord, {p : 0 ≤ (p − a)·u ≤ |b − a|, |(p − a)·n| ≤ r};
//! - at each vertex where the direction turns by θ, a *join piece* on the outer side: the circular
//!   wedge of angle θ (inside a segment, where the exact stroke is the sweep of the curve's
//!   normals) or the join of the path's style (`miter`, `round`, `bevel`) between two segments.
//!   At a segment's ends the direction turns through the segment's exact end tangent (the first
//!   or last control point distinct from the end point), so joins, caps and dash ends use exact
//!   tangents, not chord directions;
//! - caps at the ends of open subpaths and dashes (`butt`: none, `square`: a rectangle r long,
//!   `round`: a half disk); a zero-length subpath or dash gets a whole disk (round) or a square
//!   (square), axis-aligned for a subpath and along the path for a dash.
//!
//! The rectangles' shared edges cancel in the sum, so the outline of an open subpath is one ring
//! (right side forward, end cap, left side backward, start cap) and a closed one two rings. On a
//! join's inner side the ring passes through the vertex itself, so that the winding number of
//! the sum at a point is the number of pieces that contain it: **the non-zero fill of the rings
//! is exactly the union of the pieces**, at cusps, 180° turns and where r exceeds the radius
//! of curvature (no evolute spikes or holes to repair). Where the two chords are long enough
//! (r·tan(θ/2) and r·sin θ at most both lengths, θ < 90°), the inner point is instead the
//! intersection X of the two offset lines: the quadrilateral (v, v + r·n₁, X, v + r·n₂) that this
//! removes once lies in both rectangles, and a point in k rectangles loses it at most k − 1 times
//! (consecutive pairs), so the union is unchanged.
//!
//! Arcs (round joins, round caps, the wedges) are inscribed polygons with sagitta
//! r(1 − cos(φ/2)) ≤ 0.499τ per edge of angle φ, or one circumscribed point at distance
//! r/cos(θ/2) when r(1/cos(θ/2) − 1) ≤ 0.499τ. Turns with r·|sin θ| ≤ τ/1000 (a chord against
//! the exact tangent it nearly equals) get no join: the sliver left out is at most τ/1000 wide.
//!
//! # The guarantee
//!
//! With round joins and round caps the exact stroke is the Minkowski sum C ⊕ B(r) (every point
//! within r of the centreline). The pieces of P contain P ⊕ B(r − τ/2) (inscribed arcs) and are
//! contained in P ⊕ B(r + τ/2) (circumscribed points), and the Hausdorff distance between P and C
//! is at most δ = τ/2, so
//!
//! C ⊕ B(r − τ) ⊆ outline ⊆ C ⊕ B(r + τ):
//!
//! every point of the outline's boundary is within r ± τ of the centreline. `tests/stroke.rs`
//! checks both inclusions on dense grids against the exact f64 distance to the curves. For miter
//! and bevel joins and butt and square caps, the same pieces are placed along exact tangents;
//! those are compared with tiny-skia's strokes.

use crate::cpu::curve::{Curve, Dim};
use crate::cpu::segment::Segment;
use crate::error::Num;
use crate::error::{Error, Result};
use crate::tolerance::{flatten_cpu, FlattenOptions};
use glam::DVec2;

/// SVG's default `stroke-miterlimit`.
pub const DEFAULT_MITER_LIMIT: f64 = 4.0;

/// Most outline points one call produces (a dash pattern of 10⁻⁹ on a long path would otherwise
/// allocate without bound); more is an error.
pub const MAX_STROKE_POINTS: usize = 1 << 24;

/// How two segments meet (SVG `stroke-linejoin`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Join {
    /// Extend the outer edges to their intersection, or bevel where the miter ratio
    /// 1/sin(φ/2) (φ the angle between the segments) exceeds the miter limit.
    #[default]
    Miter,
    /// A circular arc of radius w/2 around the joint.
    Round,
    /// A straight line across the outer corners.
    Bevel,
}

/// How open ends look (SVG `stroke-linecap`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Cap {
    /// Cut square at the end point.
    #[default]
    Butt,
    /// A half disk of radius w/2.
    Round,
    /// A half square extending w/2 past the end.
    Square,
}

/// A pen: width, joins, caps, dashes.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub struct StrokeStyle {
    /// Width w (> 0, finite), in the curves' units.
    pub width: f64,
    /// Join between segments.
    pub join: Join,
    /// Miter limit (≥ 1): the largest miter length ÷ width before a miter becomes a bevel.
    pub miter_limit: f64,
    /// Cap of open subpaths and dashes.
    pub cap: Cap,
    /// Dash lengths, alternately drawn and skipped (each ≥ 0; an odd count is repeated once, as
    /// SVG says). Empty, all zero, or with every gap 0, draws solid.
    pub dash: Vec<f64>,
    /// Distance into the dash pattern at each subpath's start (any sign).
    pub dash_offset: f64,
}

impl Default for StrokeStyle {
    fn default() -> Self {
        StrokeStyle {
            width: 1.0,
            join: Join::Miter,
            miter_limit: DEFAULT_MITER_LIMIT,
            cap: Cap::Butt,
            dash: Vec::new(),
            dash_offset: 0.0,
        }
    }
}

impl StrokeStyle {
    /// A solid pen of `width` with miter joins and butt caps (SVG's defaults).
    pub fn width(width: f64) -> Self {
        StrokeStyle {
            width,
            ..Default::default()
        }
    }
    /// Set the join.
    pub fn join(mut self, join: Join) -> Self {
        self.join = join;
        self
    }
    /// Set the miter limit.
    pub fn miter_limit(mut self, limit: f64) -> Self {
        self.miter_limit = limit;
        self
    }
    /// Set the cap.
    pub fn cap(mut self, cap: Cap) -> Self {
        self.cap = cap;
        self
    }
    /// Set the dash pattern and its offset.
    pub fn dash(mut self, dash: &[f64], offset: f64) -> Self {
        self.dash = dash.to_vec();
        self.dash_offset = offset;
        self
    }
    /// Check the style; errors name the field.
    pub fn validate(&self) -> Result<()> {
        let bad = |name, reason: String| Err(Error::InvalidArgument { name, reason });
        if !(self.width.is_finite() && self.width > 0.0) {
            return bad(
                "stroke-width",
                format!("need a finite width > 0, got {}", Num(self.width)),
            );
        }
        if !(self.miter_limit.is_finite() && self.miter_limit >= 1.0) {
            return bad(
                "miter-limit",
                format!("need a finite limit ≥ 1, got {}", Num(self.miter_limit)),
            );
        }
        if let Some((i, d)) = self
            .dash
            .iter()
            .enumerate()
            .find(|(_, d)| !(d.is_finite() && **d >= 0.0))
        {
            return bad(
                "dash",
                format!("entry {i} is {}: need finite lengths ≥ 0", Num(*d)),
            );
        }
        if !self.dash_offset.is_finite() {
            return bad(
                "dash-offset",
                format!("need a finite offset, got {}", Num(self.dash_offset)),
            );
        }
        Ok(())
    }
    /// Whether the pen dashes: a pattern with a positive sum and some gap (a pattern whose gaps
    /// are all 0, such as `40 0`, draws one continuous line, with its joins).
    pub(crate) fn is_dashed(&self) -> bool {
        let n = self.dash.len();
        // The gaps of the pattern repeated to an even count: odd positions of the repetition.
        let gap = (0..2 * n)
            .filter(|k| k % 2 == 1)
            .any(|k| self.dash[k % n.max(1)] > 0.0);
        n > 0 && self.dash.iter().sum::<f64>() > 0.0 && gap
    }

    /// The dash pattern with an even count, or `None` for a solid stroke.
    fn pattern(&self) -> Option<Vec<f64>> {
        if !self.is_dashed() {
            return None;
        }
        let mut p = self.dash.clone();
        if p.len() % 2 == 1 {
            p.extend_from_slice(&self.dash);
        }
        Some(p)
    }
}

/// One subpath of a centreline: 2D segments, each starting where the previous one ends, from
/// `start`. With no segments (or only zero-length ones) it is a zero-length subpath, drawn as a
/// dot by round and square caps.
#[derive(Clone, Debug, PartialEq)]
pub struct Subpath {
    /// Where it starts (used when there are no segments).
    pub start: DVec2,
    /// The segments, in order.
    pub segments: Vec<Segment>,
    /// Closed (SVG `Z`): a line back to the start where needed, and a join there instead of caps.
    pub closed: bool,
}

impl Subpath {
    /// An open subpath of `segments` (which must not be empty; use the fields for a dot).
    pub fn open(segments: Vec<Segment>) -> Self {
        let start = segments
            .first()
            .map_or(DVec2::ZERO, |s| s.eval(s.interval().0).truncate());
        Subpath {
            start,
            segments,
            closed: false,
        }
    }
    /// A closed subpath of `segments`.
    pub fn closed(segments: Vec<Segment>) -> Self {
        Subpath {
            closed: true,
            ..Subpath::open(segments)
        }
    }
}

/// A stroke's outline: closed rings (the last point joins the first) to fill with the non-zero
/// rule. Their winding number at a point counts the pieces of the construction that contain it
/// (see the [module docs](self)), so it is never negative.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct StrokeOutline {
    /// The rings.
    pub rings: Vec<Vec<DVec2>>,
    /// Indices of the input segments (counted across subpaths) whose centreline hit the vertex
    /// cap (only with [`CapPolicy::Warn`](crate::tolerance::CapPolicy::Warn); there the
    /// tolerance may be exceeded).
    pub capped: Vec<usize>,
}

impl StrokeOutline {
    /// Number of edges (each ring is closed, so one per point).
    pub fn line_count(&self) -> usize {
        self.rings.iter().map(Vec::len).sum()
    }

    /// Winding number of the rings at `p`.
    pub fn winding(&self, p: DVec2) -> i32 {
        winding(&self.rings, p)
    }
}

/// Winding number at `p` of closed rings (each ring's last point joins its first).
pub fn winding(rings: &[Vec<DVec2>], p: DVec2) -> i32 {
    let mut w = 0;
    for ring in rings {
        for (i, &a) in ring.iter().enumerate() {
            let b = ring[(i + 1) % ring.len()];
            if a.y <= p.y {
                if b.y > p.y && (b - a).perp_dot(p - a) > 0.0 {
                    w += 1;
                }
            } else if b.y <= p.y && (b - a).perp_dot(p - a) < 0.0 {
                w -= 1;
            }
        }
    }
    w
}

/// Expand the stroke of `subpaths` with `style`, to `options.tolerance` (split evenly between the
/// centreline's flattening and the arcs; see the module docs for the guarantee). The cap and its
/// policy apply to the centreline as in [`flatten_cpu`]. Errors name the segment (counted across
/// subpaths) or the style's field; 3D segments are refused.
pub fn stroke_cpu(
    subpaths: &[Subpath],
    style: &StrokeStyle,
    options: &FlattenOptions,
) -> Result<StrokeOutline> {
    options.validate()?;
    style.validate()?;
    let half = options.tolerance * 0.5;
    let arc_tolerance = options.tolerance * 0.499;
    let flatten = FlattenOptions::tolerance(half)
        .cap(options.cap)
        .on_cap(options.on_cap);
    let mut b = Builder {
        r: style.width * 0.5,
        arc_step: arc_step(style.width * 0.5, arc_tolerance),
        arc_tolerance,
        sliver: options.tolerance * 1e-3,
        style,
        out: StrokeOutline::default(),
        points: 0,
        overflow: std::cell::Cell::new(false),
    };
    // One arc of a round join or cap must fit the budget (a width of 1e300 at a tolerance of 1e-3
    // would ask for 10¹⁵ points per cap).
    if std::f64::consts::TAU / b.arc_step > MAX_STROKE_POINTS as f64 {
        b.points = MAX_STROKE_POINTS + 1;
        return b.check().map(|()| StrokeOutline::default());
    }
    let pattern = style.pattern();
    let mut first_index = 0;
    for sub in subpaths {
        let count = sub.segments.len();
        b.subpath(sub, first_index, &flatten, pattern.as_deref())?;
        first_index += count;
    }
    Ok(b.out)
}

/// Arc length along one segment: cumulative lengths at 32 equal parameter steps (16-point
/// Gauss–Legendre per step), inverted by Newton's method on s′(t) = |P′(t)|.
struct Measured<'a> {
    seg: &'a Segment,
    knots: Vec<f64>,
    cum: Vec<f64>,
    rule: &'a [(f64, f64)],
}

impl<'a> Measured<'a> {
    const STEPS: usize = 32;

    fn new(seg: &'a Segment, rule: &'a [(f64, f64)]) -> Self {
        let (t0, t1) = seg.interval();
        let knots: Vec<f64> = (0..=Self::STEPS)
            .map(|i| t0 + (t1 - t0) * i as f64 / Self::STEPS as f64)
            .collect();
        let mut cum = vec![0.0];
        for w in knots.windows(2) {
            let last = cum[cum.len() - 1];
            cum.push(last + Self::gl(seg, rule, w[0], w[1]));
        }
        Measured {
            seg,
            knots,
            cum,
            rule,
        }
    }

    fn gl(seg: &Segment, rule: &[(f64, f64)], a: f64, b: f64) -> f64 {
        let (c, h) = (0.5 * (a + b), 0.5 * (b - a));
        rule.iter()
            .map(|(x, w)| w * seg.deriv_at(c + h * x, 1).truncate().length())
            .sum::<f64>()
            * h
    }

    fn length(&self) -> f64 {
        self.cum[self.cum.len() - 1]
    }

    /// The parameter at arc length `s` from the start (clamped to the segment).
    fn param(&self, s: f64) -> f64 {
        let s = s.clamp(0.0, self.length());
        let i = self.cum.partition_point(|&c| c <= s).clamp(1, Self::STEPS) - 1;
        let (ta, tb) = (self.knots[i], self.knots[i + 1]);
        let (ca, cb) = (self.cum[i], self.cum[i + 1]);
        if cb <= ca {
            return ta;
        }
        let (mut lo, mut hi) = (ta, tb);
        let mut t = ta + (tb - ta) * (s - ca) / (cb - ca);
        for _ in 0..8 {
            let f = ca + Self::gl(self.seg, self.rule, ta, t) - s;
            if f > 0.0 {
                hi = t;
            } else {
                lo = t;
            }
            if f == 0.0 {
                break;
            }
            let speed = self.seg.deriv_at(t, 1).truncate().length();
            let next = t - f / speed;
            // Newton inside the bracket, else bisection.
            t = if speed > 0.0 && next >= lo && next <= hi {
                next
            } else {
                0.5 * (lo + hi)
            };
        }
        t
    }

    /// The segment between arc lengths `a` < `b`, or `None` when it is empty.
    fn piece(&self, a: f64, b: f64) -> Option<Segment> {
        let (t0, t1) = self.seg.interval();
        let (ta, tb) = (
            if a <= 0.0 { t0 } else { self.param(a) },
            if b >= self.length() {
                t1
            } else {
                self.param(b)
            },
        );
        if tb.partial_cmp(&ta) != Some(std::cmp::Ordering::Greater) {
            return None;
        }
        if (ta, tb) == (t0, t1) {
            return Some(self.seg.clone());
        }
        match self.seg {
            Segment::Polynomial(c) => c.subsegment(ta, tb).ok().map(Segment::Polynomial),
            Segment::Rational(c) => c.subsegment(ta, tb).ok().map(Segment::Rational),
        }
    }

    /// The point and unit tangent at arc length `s`.
    fn frame(&self, s: f64) -> (DVec2, DVec2) {
        let t = self.param(s);
        let d = self.seg.deriv_at(t, 1).truncate().normalize_or_zero();
        let d = if d == DVec2::ZERO || !d.is_finite() {
            end_tangents(self.seg).map_or(DVec2::X, |e| e.0)
        } else {
            d
        };
        (self.seg.eval(t).truncate(), d)
    }
}

/// Most dashes one call cuts (before anything is allocated for them).
pub(crate) const MAX_DASHES: usize = MAX_STROKE_POINTS / 16;

/// About how many dash entries `pattern` runs through over `length` (NaN for a bad length).
fn dash_count(pattern: &[f64], length: f64) -> f64 {
    let period: f64 = pattern.iter().sum();
    (length / period + 1.0) * pattern.len() as f64
}

/// The segments of a subpath that have a direction (the others stroke to nothing).
fn directed_segments(sub: &Subpath) -> Vec<Segment> {
    sub.segments
        .iter()
        .filter(|s| end_tangents(s).is_some())
        .cloned()
        .collect()
}

/// Append the closing line of a closed subpath whose ends differ to its directed segments.
fn close_dash_line(sub: &Subpath, segs: &mut Vec<Segment>) -> Result<()> {
    if sub.closed && !segs.is_empty() {
        let (a, b) = (&segs[0], &segs[segs.len() - 1]);
        let (start, end) = (
            a.eval(a.interval().0).truncate(),
            b.eval(b.interval().1).truncate(),
        );
        if start != end {
            segs.push(Segment::Polynomial(crate::BezierCurve::new_2d(&[
                end, start,
            ])?));
        }
    }
    Ok(())
}

/// Whether dashing `subpaths` with `style` would cut more than the dash limit
/// ([`dash_subpaths`] refuses such a pattern): the rasterizer leaves such a stroke out with a
/// warning, as resvg does, instead of failing the whole file.
#[cfg(feature = "raster")]
pub(crate) fn too_many_dashes(subpaths: &[Subpath], style: &StrokeStyle) -> bool {
    let Some(pattern) = style.pattern() else {
        return false;
    };
    let rule = crate::cpu::arclen::gauss_legendre(16);
    let mut budget = 0.0f64;
    for sub in subpaths {
        let mut segs = directed_segments(sub);
        if close_dash_line(sub, &mut segs).is_err() {
            return false;
        }
        let length: f64 = segs.iter().map(|s| Measured::new(s, &rule).length()).sum();
        budget += dash_count(&pattern, length);
    }
    budget.is_nan() || budget > MAX_DASHES as f64
}

/// Where a subpath starts in `pattern` (even count, positive sum) at `offset`: the entry, and
/// the length left of it.
fn dash_start(pattern: &[f64], offset: f64) -> (usize, f64) {
    let period: f64 = pattern.iter().sum();
    let mut phase = offset.rem_euclid(period);
    let mut i = 0;
    while phase >= pattern[i] && phase > 0.0 {
        phase -= pattern[i];
        i = (i + 1) % pattern.len();
    }
    (i, pattern[i] - phase)
}

/// A line `epsilon` long from `p` along `u`: a dot that round and square caps draw.
fn dot_line(p: DVec2, u: DVec2, epsilon: f64) -> Result<Subpath> {
    let line = crate::BezierCurve::new_2d(&[p, p + u * epsilon])?;
    Ok(Subpath::open(vec![Segment::Polynomial(line)]))
}

/// `subpaths` drawn with `style` as solid subpaths, for strokers that take no dashes (the GPU
/// stroke): each dash becomes an open subpath of sub-curves, cut at exact arc length (16-point
/// Gauss–Legendre, inverted by Newton's method, not the flattened polyline's length that
/// [`stroke_cpu`] uses, so cuts may differ by the flattening's length error). Zero-length dashes
/// and subpaths become lines `epsilon` long along the path (subpaths: along x, as SVG says), so
/// that round and square caps draw their dots (nothing with butt caps). A closed subpath whose
/// pattern is on at its start and end joins its last dash to its first.
pub fn dash_subpaths(
    subpaths: &[Subpath],
    style: &StrokeStyle,
    epsilon: f64,
) -> Result<Vec<Subpath>> {
    style.validate()?;
    let rule = crate::cpu::arclen::gauss_legendre(16);
    let pattern = style.pattern();
    let dots = style.cap != Cap::Butt;
    let mut out = Vec::new();
    let mut budget = 0.0f64;
    for sub in subpaths {
        let mut segs = directed_segments(sub);
        if segs.is_empty() {
            if dots {
                out.push(dot_line(sub.start, DVec2::X, epsilon)?);
            }
            continue;
        }
        let Some(pattern) = &pattern else {
            out.push(Subpath {
                segments: segs,
                ..sub.clone()
            });
            continue;
        };
        close_dash_line(sub, &mut segs)?;
        let measured: Vec<Measured> = segs.iter().map(|s| Measured::new(s, &rule)).collect();
        let length: f64 = measured.iter().map(Measured::length).sum();
        budget += dash_count(pattern, length);
        if budget.is_nan() || budget > MAX_DASHES as f64 {
            return Err(Error::InvalidArgument {
                name: "dash",
                reason: format!("the pattern makes more than {MAX_DASHES} dashes on these paths"),
            });
        }
        let (mut i, mut left) = dash_start(pattern, style.dash_offset);
        let mut on = i % 2 == 0;
        let starts_on = on;
        let mut dashes: Vec<Subpath> = Vec::new();
        let mut cur: Vec<Segment> = Vec::new();
        for m in &measured {
            let len = m.length();
            let mut pos = 0.0;
            while len - pos > left {
                let cut = pos + left;
                if on {
                    cur.extend(m.piece(pos, cut));
                    if cur.is_empty() {
                        if dots {
                            let (p, u) = m.frame(cut);
                            dashes.push(dot_line(p, u, epsilon)?);
                        }
                    } else {
                        dashes.push(Subpath::open(std::mem::take(&mut cur)));
                    }
                }
                pos = cut;
                on = !on;
                i = (i + 1) % pattern.len();
                left = pattern[i];
            }
            left -= len - pos;
            if on {
                cur.extend(m.piece(pos, len));
            }
        }
        let ends_on = on && !cur.is_empty();
        if ends_on {
            dashes.push(Subpath::open(cur));
        }
        if sub.closed && starts_on && ends_on {
            if dashes.len() == 1 {
                out.push(Subpath {
                    start: sub.start,
                    segments: segs,
                    closed: true,
                });
                continue;
            }
            let first = dashes.remove(0);
            if let Some(last) = dashes.last_mut() {
                last.segments.extend(first.segments);
            }
        }
        out.extend(dashes);
    }
    Ok(out)
}

/// A polyline vertex: its point and where it lies on the centreline (segment, parameter).
#[derive(Clone, Copy, Debug)]
struct Vertex {
    p: DVec2,
    seg: usize,
    t: f64,
}

/// Whether a turn is inside a segment (a wedge of the normals' sweep) or between segments (the
/// style's join).
#[derive(Clone, Copy, Debug, PartialEq)]
enum Turn {
    Smooth,
    Styled,
}

/// A straight step of the centreline from `q` along unit `u` for `len` (0 for an exact tangent
/// at a segment's end), entered by `turn`.
#[derive(Clone, Copy, Debug)]
struct Entry {
    q: DVec2,
    u: DVec2,
    len: f64,
    turn: Turn,
}

impl Entry {
    fn end(&self) -> DVec2 {
        self.q + self.u * self.len
    }
    fn reversed(&self, turn: Turn) -> Entry {
        Entry {
            q: self.end(),
            u: -self.u,
            len: self.len,
            turn,
        }
    }
}

/// Left normal.
fn normal(u: DVec2) -> DVec2 {
    DVec2::new(-u.y, u.x)
}

/// Rotate unit `v` by `angle` radians.
fn rotate(v: DVec2, angle: f64) -> DVec2 {
    let (s, c) = angle.sin_cos();
    DVec2::new(v.x * c - v.y * s, v.x * s + v.y * c)
}

/// Largest angle per inscribed edge with sagitta r(1 − cos(φ/2)) ≤ `tolerance`.
fn arc_step(r: f64, tolerance: f64) -> f64 {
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

struct Builder<'a> {
    r: f64,
    arc_step: f64,
    arc_tolerance: f64,
    sliver: f64,
    style: &'a StrokeStyle,
    out: StrokeOutline,
    points: usize,
    /// A ring outgrew [`MAX_STROKE_POINTS`] while being built.
    overflow: std::cell::Cell<bool>,
}

impl Builder<'_> {
    fn subpath(
        &mut self,
        sub: &Subpath,
        first_index: usize,
        flatten: &FlattenOptions,
        pattern: Option<&[f64]>,
    ) -> Result<()> {
        // Drop zero-length segments; close with a line where needed.
        let mut segs: Vec<Segment> = Vec::with_capacity(sub.segments.len() + 1);
        let mut tangents = Vec::with_capacity(sub.segments.len() + 1);
        for (i, s) in sub.segments.iter().enumerate() {
            if s.dim() != Dim::Two {
                return Err(Error::InvalidArgument {
                    name: "segment",
                    reason: "strokes need 2D segments".into(),
                }
                .in_segment(first_index + i));
            }
            if let Some(t) = end_tangents(s) {
                segs.push(s.clone());
                tangents.push(t);
            }
        }
        let start = segs
            .first()
            .map_or(sub.start, |s| s.eval(s.interval().0).truncate());
        if sub.closed {
            if let Some(last) = segs.last() {
                let end = last.eval(last.interval().1).truncate();
                if end != start {
                    let line = crate::BezierCurve::new_2d(&[end, start])?;
                    segs.push(Segment::Polynomial(line));
                    tangents.push(((start - end).normalize(), (start - end).normalize()));
                }
            }
        }
        if segs.is_empty() {
            // A zero-length subpath: SVG caps it along the x axis.
            self.dot(start, DVec2::X);
            return self.check();
        }
        // Indices of the kept segments in the input, for errors and caps.
        let kept: Vec<usize> = sub
            .segments
            .iter()
            .enumerate()
            .filter(|(_, s)| end_tangents(s).is_some())
            .map(|(i, _)| first_index + i)
            .collect();
        let input_index = |j: usize| kept.get(j).copied().unwrap_or(first_index);
        let flat = flatten_cpu(&segs, flatten).map_err(|e| match e {
            Error::Segment { index, source } => Error::Segment {
                index: input_index(index),
                source,
            },
            other => other,
        })?;
        self.out
            .capped
            .extend(flat.capped.iter().map(|&j| input_index(j)));
        let mut run = Vec::new();
        for (j, s) in flat.tessellation.segments.iter().enumerate() {
            for (p, &t) in s.points.iter().zip(&s.t) {
                run.push(Vertex {
                    p: p.truncate(),
                    seg: j,
                    t,
                });
            }
        }
        let ctx = Centreline {
            segs: &segs,
            tangents: &tangents,
        };
        match pattern {
            None if sub.closed => self.closed_run(&ctx, &run),
            None => self.open_run(&ctx, &run),
            Some(pattern) => self.dashes(&ctx, &run, sub.closed, pattern)?,
        }
        self.check()
    }

    fn check(&self) -> Result<()> {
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

    fn push_ring(&mut self, ring: Vec<DVec2>) {
        if ring.len() >= 3 {
            self.points += ring.len();
            self.out.rings.push(ring);
        }
    }

    /// A zero-length subpath or dash at `p`, caps along `u`.
    fn dot(&mut self, p: DVec2, u: DVec2) {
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

    fn open_run(&mut self, c: &Centreline, run: &[Vertex]) {
        let entries = c.entries(run);
        if !entries.iter().any(|e| e.len > 0.0) {
            let u = entries.first().map_or(DVec2::X, |e| e.u);
            self.dot(run[0].p, u);
            return;
        }
        let reversed = reverse(&entries);
        let mut ring = Vec::new();
        self.side(&mut ring, &entries, false);
        let last = entries[entries.len() - 1];
        self.cap(&mut ring, last.end(), last.u);
        self.side(&mut ring, &reversed, false);
        self.cap(&mut ring, entries[0].q, -entries[0].u);
        self.push_ring(ring);
    }

    fn closed_run(&mut self, c: &Centreline, run: &[Vertex]) {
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
            let mut ring = Vec::new();
            self.side(&mut ring, e, true);
            self.push_ring(ring);
        }
    }

    /// The right-hand offset of `entries` (with the joins), appended to `ring`; `closed` adds the
    /// join from the last entry back to the first.
    fn side(&self, ring: &mut Vec<DVec2>, entries: &[Entry], closed: bool) {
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
    fn join(&self, ring: &mut Vec<DVec2>, v: DVec2, a: &Entry, b: &Entry) {
        let (cross, dot) = (a.u.perp_dot(b.u), a.u.dot(b.u));
        let r = self.r;
        // A turn this small leaves a sliver at most r·|sin θ| ≤ τ/1000 wide: none.
        if dot > 0.0 && r * cross.abs() <= self.sliver {
            return;
        }
        let theta = cross.atan2(dot).abs();
        let (oa, ob) = (-normal(a.u), -normal(b.u));
        let left_turn = cross > 0.0 || (cross == 0.0 && dot < 0.0);
        if !left_turn {
            // Inner side: through the intersection of the offset lines where both rectangles
            // contain the cut-off quadrilateral, else through the vertex.
            let half = 0.5 * theta;
            let shortest = a.len.min(b.len);
            if theta < std::f64::consts::FRAC_PI_2
                && r * half.tan() <= shortest
                && r * theta.sin() <= shortest
            {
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
        let cos_half = (0.5 * theta).cos();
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
    fn cap(&self, ring: &mut Vec<DVec2>, v: DVec2, u: DVec2) {
        let r = self.r;
        let n = normal(u);
        match self.style.cap {
            Cap::Butt => {}
            Cap::Square => {
                ring.push(v + (u - n) * r);
                ring.push(v + (u + n) * r);
            }
            Cap::Round => {
                let k = (std::f64::consts::PI / self.arc_step).ceil().max(2.0) as usize;
                for i in 1..k {
                    ring.push(v + rotate(-n, std::f64::consts::PI * i as f64 / k as f64) * r);
                }
            }
        }
    }

    /// Cut `run` by the dash pattern and stroke each dash as an open run (a closed subpath's last
    /// and first dashes join at its start when both reach it).
    fn dashes(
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
struct Centreline<'a> {
    segs: &'a [Segment],
    tangents: &'a [(DVec2, DVec2)],
}

impl Centreline<'_> {
    /// The unit tangent at a vertex (exact at segment ends; `None` where the derivative
    /// vanishes inside a segment).
    fn tangent(&self, v: &Vertex) -> Option<DVec2> {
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
    fn entries(&self, run: &[Vertex]) -> Vec<Entry> {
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
fn reverse(entries: &[Entry]) -> Vec<Entry> {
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

#[cfg(test)]
mod tests {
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
}
