//! Stroke expansion to a guaranteed tolerance: the outline of a path drawn with a pen of width
//! `w`, with joins, caps and dashes as SVG specifies them, as closed polygons to fill with the
//! non-zero rule.
//!
//! Contract: with round joins and round caps every point of the outline's boundary is within
//! r ± τ of the centreline (r half the width, τ the tolerance); miter and bevel joins and butt
//! and square caps are placed along the curves' exact end tangents. The construction and the
//! proof: `docs/stroke.md`.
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

use crate::cpu::curve::{Curve, Dim};
use crate::cpu::segment::Segment;
use crate::error::Num;
use crate::error::{Error, Result};
use crate::tolerance::{flatten_cpu_into, FlattenOptions, Polylines};
use glam::DVec2;

mod dash;
pub use dash::*;
mod builder;
pub(crate) use builder::*;
#[cfg(test)]
mod tests;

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
/// (`docs/stroke.md`), so it is never negative.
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

/// Expand the stroke of `subpaths` with `style`, to `options.tolerance` (split evenly between
/// the centreline's flattening and the arcs; the guarantee in the module docs, its proof in
/// `docs/stroke.md`). The cap and its policy apply to the centreline as in
/// [`crate::tolerance::flatten_cpu`]. Errors name the segment (counted across subpaths) or the
/// style's field; 3D segments are refused.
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
        cap_turns: Vec::new(),
        run: Vec::new(),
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
    if style.cap == Cap::Round {
        b.cap_turns = builder::cap_turns(b.arc_step);
    }
    let pattern = style.pattern();
    // Every subpath's centreline flattened in one call (the f64 walk's SIMD lanes take many
    // curves at once), up to the first subpath that cannot be stroked; the first error by
    // input index is reported.
    let mut c = builder::Centrelines::default();
    let mut first_index = 0;
    let mut refused = None;
    for sub in subpaths {
        if let Err(e) = c.add(sub, first_index) {
            refused = Some(e);
            break;
        }
        first_index += sub.segments.len();
    }
    // Into one set of buffers: no allocation per segment.
    let mut flat = Polylines::new();
    flatten_cpu_into(&c.segs, &flatten, &mut flat).map_err(|e| match e {
        Error::Segment { index, source } => Error::Segment {
            index: c.input[index],
            source,
        },
        other => other,
    })?;
    b.out.capped.extend(flat.capped.iter().map(|&j| c.input[j]));
    for (k, sub) in subpaths.iter().take(c.subpaths.len()).enumerate() {
        b.subpath(&c, k, sub, &flat, pattern.as_deref())?;
    }
    if let Some(e) = refused {
        return Err(e);
    }
    Ok(b.out)
}
