//! Filled outlines as Bézier segments: the [`Drawing`] that the SVG and font front ends produce
//! and the rasterizers fill.
//!
//! (Front ends: `svg.rs` and `font.rs`.)
//!
//! SVG: resolved by `usvg` (see `svg.rs`) into paths with solid or gradient [`Paint`]s, strokes
//! in their user space, and [`Group`]s: runs of paths composited as one layer with an opacity
//! and masks (clip paths are alpha masks of their shapes), exactly as SVG composites groups.
//!
//! Fonts: `ttf-parser` (TrueType quadratics and CFF cubics), one line laid out left to right with
//! horizontal advances and `kern` table pairs.

use super::blend::BlendMode;
use crate::cpu::curve::Curve;
use crate::cpu::curve::{BezierCurve, RationalBezier};
use crate::cpu::segment::Segment;
use crate::error::{Error, Result};
use crate::stroke::{stroke_cpu, StrokeStyle, Subpath};
use crate::tolerance::FlattenOptions;
use glam::{DAffine2, DVec2};
use std::borrow::Cow;
use std::ops::Range;

pub(super) use super::paint::Paint;

/// How a path's inside is decided.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FillRule {
    /// Non-zero winding number.
    NonZero,
    /// Odd crossing count.
    EvenOdd,
}

/// One filled path: closed contours of segments, a paint and a rule; or, with `stroke` set, the
/// stroke of a centreline.
#[derive(Clone, Debug, PartialEq)]
pub struct FillPath {
    /// Closed contours (each ends where it starts), in drawing coordinates. Empty for a stroke.
    pub contours: Vec<Vec<Segment>>,
    /// A solid colour or a gradient, opacity included.
    pub paint: Paint,
    /// Fill rule.
    pub rule: FillRule,
    /// Where it came from, for messages: `file:line: <element>` or `font: text`.
    pub source: String,
    /// When set, this item paints the stroke of its centreline (filled with the non-zero rule,
    /// whatever `rule` says) instead of `contours`.
    pub stroke: Option<Stroke>,
}

/// A stroke to paint: the centreline in its own user space, the pen, and the map from that space
/// to the drawing (SVG strokes in user space, then transforms, so a non-uniform scale makes the
/// stroke's width vary along the path).
#[derive(Clone, Debug, PartialEq)]
pub struct Stroke {
    /// The subpaths, in user space.
    pub subpaths: Vec<Subpath>,
    /// The pen, in user space.
    pub style: StrokeStyle,
    /// User space → drawing coordinates.
    pub transform: DAffine2,
}

impl Stroke {
    /// The scale of the transform when it is a similarity (rotation, uniform scale, reflection,
    /// translation), else `None`.
    pub(crate) fn similarity_scale(&self) -> Option<f64> {
        let m = self.transform.matrix2;
        let (a, b, c, d) = (m.x_axis.x, m.x_axis.y, m.y_axis.x, m.y_axis.y);
        let s = (a * d - b * c).abs().sqrt();
        let eps = 1e-9 * s;
        let similar = ((a - d).abs() <= eps && (b + c).abs() <= eps)
            || ((a + d).abs() <= eps && (b - c).abs() <= eps);
        (similar && s.is_finite() && s > 0.0).then_some(s)
    }

    /// Skia's hairline rule, which resvg follows: when the pen maps to less than a pixel across
    /// in both directions (|M·(w, 0)| and |M·(0, w)| both below 1 for the transform M to
    /// pixels), the stroke is drawn 1 px wide at the widest and its coverage scaled by the mean
    /// of the two widths, so that a 0.05-px line is a smooth faint line of the same ink rather
    /// than a sliver that coverage cannot resolve. Returns the new width (user units) and the
    /// opacity factor, or `None` for a pen of a pixel or more.
    pub fn hairline(&self) -> Option<(f64, f64)> {
        let w = self.style.width;
        let (lx, ly) = (
            (self.transform.matrix2.x_axis * w).length(),
            (self.transform.matrix2.y_axis * w).length(),
        );
        let widest = lx.max(ly);
        (widest < 1.0 && widest > 0.0 && widest.is_finite()).then(|| (w / widest, 0.5 * (lx + ly)))
    }

    /// The stroke's outline in drawing coordinates, within `tolerance` there: the expansion runs in
    /// user space to `tolerance`/σ, σ the transform's largest singular value (the most it
    /// stretches a distance), so that mapped errors stay within `tolerance`. Each ring becomes a
    /// closed contour of lines.
    pub fn outline(&self, options: &FlattenOptions) -> Result<Vec<Vec<Segment>>> {
        let mut contours = Vec::new();
        for pts in self.rings(options)? {
            let mut contour = Vec::with_capacity(pts.len());
            for (i, &a) in pts.iter().enumerate() {
                let b = pts[(i + 1) % pts.len()];
                if a != b {
                    contour.push(Segment::Polynomial(BezierCurve::new_2d(&[a, b])?));
                }
            }
            if contour.len() >= 2 {
                contours.push(contour);
            }
        }
        Ok(contours)
    }

    /// [`Stroke::outline`] as closed rings of points in drawing coordinates (each ring's last
    /// point joins its first), without building segments: what the CPU rasterizer fills.
    pub(crate) fn rings(&self, options: &FlattenOptions) -> Result<Vec<Vec<DVec2>>> {
        let sigma = self.largest_stretch();
        if !(sigma.is_finite() && sigma > 0.0) {
            return Ok(Vec::new());
        }
        let mut user = *options;
        user.tolerance = options.tolerance / sigma;
        let outline = stroke_cpu(&self.subpaths, &self.style, &user)?;
        Ok(outline
            .rings
            .into_iter()
            .map(|ring| {
                ring.into_iter()
                    .map(|p| self.transform.transform_point2(p))
                    .collect()
            })
            .collect())
    }

    /// σ, the transform's largest singular value: the most it stretches a distance.
    fn largest_stretch(&self) -> f64 {
        let m = self.transform.matrix2;
        let (a, b, c, d) = (m.x_axis.x, m.x_axis.y, m.y_axis.x, m.y_axis.y);
        // σ_max² is the largest eigenvalue of MᵀM.
        let (p, q, r) = (a * a + b * b, a * c + b * d, c * c + d * d);
        (0.5 * (p + r) + (0.25 * (p - r) * (p - r) + q * q).sqrt()).sqrt()
    }

    /// A box (drawing coordinates) that holds everything the stroke paints: its centreline's
    /// control points grown by the farthest a join or cap reaches, σ·(w/2)·max(miter limit, √2)
    /// (round and square caps and joins within w/2·√2, miters within the limit's w/2 multiple),
    /// and by a pixel for a hairline ([`Stroke::hairline`]).
    pub(crate) fn bounds(&self) -> Option<(DVec2, DVec2)> {
        let mut lo = DVec2::splat(f64::INFINITY);
        let mut hi = DVec2::splat(f64::NEG_INFINITY);
        for s in &self.subpaths {
            let start = self.transform.transform_point2(s.start);
            (lo, hi) = (lo.min(start), hi.max(start));
            for g in &s.segments {
                for p in g.control_points() {
                    let q = self.transform.transform_point2(p.truncate());
                    (lo, hi) = (lo.min(q), hi.max(q));
                }
            }
        }
        let grow = self.largest_stretch()
            * 0.5
            * self.style.width
            * self.style.miter_limit.max(std::f64::consts::SQRT_2);
        // A hairline is drawn 1 px wide, its caps half a pixel long: within a pixel.
        let grow = if self.hairline().is_some() {
            grow.max(1.0)
        } else {
            grow
        };
        (lo.x <= hi.x && grow.is_finite()).then(|| (lo - grow, hi + grow))
    }
}

/// Filled paths in painter's order on a `width` × `height` canvas, some of them composited in
/// groups.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Drawing {
    /// Canvas width in drawing units.
    pub width: f64,
    /// Canvas height in drawing units.
    pub height: f64,
    /// The paths, back to front.
    pub paths: Vec<FillPath>,
    /// Runs of `paths` composited as one layer each; their ranges nest or are disjoint, and of
    /// groups with the same range the later one encloses the earlier (groups are listed as they
    /// close).
    pub groups: Vec<Group>,
    /// What was skipped, one line each.
    pub warnings: Vec<String>,
}

/// A run of paths composited as one layer, as SVG composites a group with `opacity`,
/// `clip-path`, `mask`, `mix-blend-mode` or `isolation`: the paths are painted onto a
/// transparent layer, the layer is multiplied by each mask's value at every pixel, then painted
/// over what lies below with `opacity` and its blend mode.
#[derive(Clone, Debug, PartialEq)]
pub struct Group {
    /// Its paths: a range of [`Drawing::paths`].
    pub paths: Range<usize>,
    /// Multiplies the whole layer, in [0, 1].
    pub opacity: f64,
    /// Multiply the layer, one after the other (a clip path is an alpha mask of its shapes).
    pub masks: Vec<Mask>,
    /// How the layer mixes with what lies below it (`mix-blend-mode`).
    pub blend: BlendMode,
    /// Where it came from, for messages.
    pub source: String,
}

/// How a mask's drawing turns into a value per pixel.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MaskKind {
    /// The drawing's alpha (clip paths, `mask-type="alpha"`).
    Alpha,
    /// Luminance × alpha, with the sRGB coefficients 0.2125, 0.7154, 0.0721 (SVG masks).
    Luminance,
}

/// A mask: a drawing on the same canvas, rendered on its own transparent layer.
#[derive(Clone, Debug, PartialEq)]
pub struct Mask {
    /// Alpha or luminance.
    pub kind: MaskKind,
    /// What is drawn into the mask (its canvas size is the drawing's).
    pub content: Drawing,
}

/// One step of painting a [`Drawing`] in order: a path, or the start or end of a group's layer.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Event {
    /// Paint path `i`.
    Path(usize),
    /// Start a transparent layer for group `i`.
    Push(usize),
    /// Apply group `i`'s masks and opacity and paint its layer onto the one below.
    Pop(usize),
}

impl Drawing {
    /// The painting steps in order, with each group's layer opened before its first path and
    /// closed after its last (empty groups paint nothing and are left out). Errors when group
    /// ranges overlap without nesting or reach past the paths.
    pub(crate) fn events(&self) -> Result<Vec<Event>> {
        let n = self.paths.len();
        let mut order: Vec<usize> = (0..self.groups.len())
            .filter(|&i| !self.groups[i].paths.is_empty())
            .collect();
        // Outer groups first; of groups with the same paths, the later one encloses the earlier
        // (groups are listed as they close, inner before outer), which matters once a blend mode
        // is among them.
        let key = |i: &usize| {
            let r = &self.groups[*i].paths;
            (r.start, std::cmp::Reverse(r.end), std::cmp::Reverse(*i))
        };
        order.sort_by_key(key);
        let bad = |g: &Group, why: String| Error::InvalidArgument {
            name: "groups",
            reason: format!("{} (paths {:?}): {why}", g.source, g.paths),
        };
        let mut out = Vec::with_capacity(n + 2 * order.len());
        let mut stack: Vec<usize> = Vec::new();
        let mut next = order.iter().copied().peekable();
        for i in 0..n {
            while let Some(&top) = stack.last() {
                if self.groups[top].paths.end > i {
                    break;
                }
                out.push(Event::Pop(top));
                stack.pop();
            }
            while let Some(gi) = next.next_if(|&g| self.groups[g].paths.start == i) {
                let g = &self.groups[gi];
                if g.paths.end > n {
                    return Err(bad(g, format!("the drawing has {n} paths")));
                }
                if let Some(&top) = stack.last() {
                    let top = &self.groups[top];
                    if g.paths.end > top.paths.end {
                        return Err(bad(g, format!("overlaps {} without nesting", top.source)));
                    }
                }
                out.push(Event::Push(gi));
                stack.push(gi);
            }
            out.push(Event::Path(i));
        }
        if let Some(g) = next.next() {
            return Err(bad(&self.groups[g], format!("the drawing has {n} paths")));
        }
        while let Some(top) = stack.pop() {
            out.push(Event::Pop(top));
        }
        Ok(out)
    }

    /// This drawing's paths, then those of its masks' drawings (depth first, group by group):
    /// the order in which the GPU tessellates them all in one go.
    pub(crate) fn all_paths(&self) -> Vec<&FillPath> {
        let mut out: Vec<&FillPath> = self.paths.iter().collect();
        for g in &self.groups {
            for m in &g.masks {
                out.extend(m.content.all_paths());
            }
        }
        out
    }

    /// Every segment of every path, in order.
    pub fn segments(&self) -> impl Iterator<Item = &Segment> {
        self.paths.iter().flat_map(|p| p.contours.iter().flatten())
    }

    /// The drawing mapped by `m` (control points and canvas scale; rational Béziers are affine
    /// invariant, so the curves map exactly).
    pub fn transformed(&self, m: DAffine2, width: f64, height: f64) -> Result<Drawing> {
        let mut out = Drawing {
            width,
            height,
            paths: Vec::with_capacity(self.paths.len()),
            groups: Vec::with_capacity(self.groups.len()),
            warnings: self.warnings.clone(),
        };
        for g in &self.groups {
            out.groups.push(Group {
                masks: g
                    .masks
                    .iter()
                    .map(|k| {
                        Ok(Mask {
                            kind: k.kind,
                            content: k.content.transformed(m, width, height)?,
                        })
                    })
                    .collect::<Result<_>>()?,
                ..g.clone()
            });
        }
        for p in &self.paths {
            let contours = p
                .contours
                .iter()
                .map(|c| {
                    c.iter()
                        .map(|s| map_segment(s, m))
                        .collect::<Result<Vec<_>>>()
                })
                .collect::<Result<Vec<_>>>()?;
            out.paths.push(FillPath {
                contours,
                paint: p.paint.transformed(m),
                rule: p.rule,
                source: p.source.clone(),
                stroke: p.stroke.as_ref().map(|s| Stroke {
                    transform: m * s.transform,
                    ..s.clone()
                }),
            });
        }
        Ok(out)
    }

    /// The drawing with [`Stroke::hairline`]'s rule applied to every stroke thinner than a pixel
    /// (borrowed when none is); both backends draw through it, so that they agree on such lines.
    pub fn with_hairlines(&self) -> Cow<'_, Drawing> {
        if self
            .all_paths()
            .iter()
            .all(|p| p.stroke.as_ref().is_none_or(|s| s.hairline().is_none()))
        {
            return Cow::Borrowed(self);
        }
        let mut out = self.clone();
        out.widen_hairlines();
        Cow::Owned(out)
    }

    fn widen_hairlines(&mut self) {
        for p in &mut self.paths {
            if let Some((width, coverage)) = p.stroke.as_ref().and_then(Stroke::hairline) {
                if let Some(s) = &mut p.stroke {
                    s.style.width = width;
                }
                p.paint = p.paint.clone().with_opacity(coverage);
            }
        }
        for g in &mut self.groups {
            for m in &mut g.masks {
                m.content.widen_hairlines();
            }
        }
    }

    /// The drawing with every stroke replaced by its outline as a non-zero fill (borrowed when it
    /// has none), to `options`' tolerance in drawing units. Errors name the element.
    pub fn with_strokes_expanded(&self, options: &FlattenOptions) -> Result<Cow<'_, Drawing>> {
        self.with_strokes_expanded_except(options, &|_| false)
    }

    /// [`Drawing::with_strokes_expanded`] for the strokes that `keep` does not keep.
    pub(crate) fn with_strokes_expanded_except(
        &self,
        options: &FlattenOptions,
        keep: &dyn Fn(&Stroke) -> bool,
    ) -> Result<Cow<'_, Drawing>> {
        if self
            .all_paths()
            .iter()
            .all(|p| p.stroke.as_ref().is_none_or(keep))
        {
            return Ok(Cow::Borrowed(self));
        }
        let mut out = Drawing {
            width: self.width,
            height: self.height,
            paths: Vec::with_capacity(self.paths.len()),
            groups: Vec::with_capacity(self.groups.len()),
            warnings: self.warnings.clone(),
        };
        for g in &self.groups {
            let masks = g
                .masks
                .iter()
                .map(|m| {
                    let content = m
                        .content
                        .with_strokes_expanded_except(options, keep)?
                        .into_owned();
                    Ok(Mask {
                        kind: m.kind,
                        content,
                    })
                })
                .collect::<Result<_>>()?;
            out.groups.push(Group { masks, ..g.clone() });
        }
        // One path for each (an empty outline stays, so that group ranges keep their meaning).
        for p in &self.paths {
            match &p.stroke {
                None => out.paths.push(p.clone()),
                Some(s) if keep(s) => out.paths.push(p.clone()),
                Some(s) => {
                    let contours = s
                        .outline(options)
                        .map_err(|e| path_error(p, options.tolerance, "f64", e))?;
                    out.paths.push(FillPath {
                        contours,
                        paint: p.paint.clone(),
                        rule: FillRule::NonZero,
                        source: p.source.clone(),
                        stroke: None,
                    });
                }
            }
        }
        Ok(Cow::Owned(out))
    }
}

pub(super) fn map_segment(s: &Segment, m: DAffine2) -> Result<Segment> {
    let pts: Vec<DVec2> = s
        .control_points()
        .iter()
        .map(|p| m.transform_point2(p.truncate()))
        .collect();
    Ok(match s {
        Segment::Polynomial(_) => Segment::Polynomial(BezierCurve::new_2d(&pts)?),
        Segment::Rational(r) => Segment::Rational(RationalBezier::new_2d(&pts, &r.weights())?),
    })
}

/// `subpaths` mapped by `m` (exact: Bézier curves are affine invariant).
pub(crate) fn map_subpaths(subpaths: &[Subpath], m: DAffine2) -> Result<Vec<Subpath>> {
    subpaths
        .iter()
        .map(|s| {
            Ok(Subpath {
                start: m.transform_point2(s.start),
                segments: s
                    .segments
                    .iter()
                    .map(|g| map_segment(g, m))
                    .collect::<Result<_>>()?,
                closed: s.closed,
            })
        })
        .collect()
}

/// Builds closed contours from pen moves, in drawing coordinates after `m`, and the same moves as
/// subpaths in local coordinates for strokes (open or closed, zero-length ones kept).
pub(super) struct Pen {
    m: DAffine2,
    contours: Vec<Vec<Segment>>,
    current: Vec<Segment>,
    start: DVec2,
    pub(super) at: DVec2,
    subpaths: Vec<Subpath>,
    /// The subpath being drawn, once a command after its move has drawn something.
    local: Option<Subpath>,
}

impl Pen {
    pub(super) fn new(m: DAffine2) -> Self {
        Pen {
            m,
            contours: Vec::new(),
            current: Vec::new(),
            start: DVec2::ZERO,
            at: DVec2::ZERO,
            subpaths: Vec::new(),
            local: None,
        }
    }
    /// Add a segment given by its local control points (and weights for a rational one).
    fn push(&mut self, points: &[DVec2], weights: Option<&[f64]>) -> Result<()> {
        let mapped: Vec<DVec2> = points.iter().map(|&p| self.m.transform_point2(p)).collect();
        let make = |pts: &[DVec2]| match weights {
            None => BezierCurve::new_2d(pts).map(Segment::Polynomial),
            Some(w) => RationalBezier::new_2d(pts, w).map(Segment::Rational),
        };
        let local = make(points)?;
        if points.iter().any(|&p| p != points[0]) {
            self.current.push(make(&mapped)?);
        }
        let start = self.start;
        self.local
            .get_or_insert_with(|| Subpath {
                start,
                segments: Vec::new(),
                closed: false,
            })
            .segments
            .push(local);
        Ok(())
    }
    /// End the stroke subpath being drawn.
    fn end_subpath(&mut self, closed: bool) {
        if let Some(mut sub) = self.local.take() {
            sub.closed = closed;
            self.subpaths.push(sub);
        }
    }
    pub(super) fn move_to(&mut self, p: DVec2) -> Result<()> {
        self.close_fill()?;
        self.end_subpath(false);
        self.start = p;
        self.at = p;
        Ok(())
    }
    pub(super) fn line_to(&mut self, p: DVec2) -> Result<()> {
        self.push(&[self.at, p], None)?;
        self.at = p;
        Ok(())
    }
    pub(super) fn quad_to(&mut self, c: DVec2, p: DVec2) -> Result<()> {
        self.push(&[self.at, c, p], None)?;
        self.at = p;
        Ok(())
    }
    pub(super) fn cubic_to(&mut self, c1: DVec2, c2: DVec2, p: DVec2) -> Result<()> {
        self.push(&[self.at, c1, c2, p], None)?;
        self.at = p;
        Ok(())
    }
    /// Close the fill contour (a line back to its start when needed).
    fn close_fill(&mut self) -> Result<()> {
        if !self.current.is_empty() {
            let (a, b) = (
                self.m.transform_point2(self.at),
                self.m.transform_point2(self.start),
            );
            if a != b {
                self.current
                    .push(Segment::Polynomial(BezierCurve::new_2d(&[a, b])?));
            }
            self.contours.push(std::mem::take(&mut self.current));
        }
        Ok(())
    }
    /// SVG `Z`: close the contour and the stroke subpath (a zero-length one if nothing was
    /// drawn since the move), and go back to its start.
    pub(super) fn close(&mut self) -> Result<()> {
        self.close_fill()?;
        let start = self.start;
        self.local.get_or_insert_with(|| Subpath {
            start,
            segments: Vec::new(),
            closed: true,
        });
        self.end_subpath(true);
        self.at = self.start;
        Ok(())
    }
    /// The fill contours (drawing coordinates) and the stroke subpaths (local coordinates).
    pub(super) fn finish(mut self) -> Result<(Vec<Vec<Segment>>, Vec<Subpath>)> {
        self.close_fill()?;
        self.end_subpath(false);
        Ok((self.contours, self.subpaths))
    }
}

/// An error of the tessellation of `path`'s outline, restated for the element it came from: the
/// segment index of the tessellator means nothing to someone with an SVG file, and the tolerance is
/// the rasterizer's own (in pixels), which the user may not have set.
/// `arithmetic` names the backend's ("the GPU's f32", "f64").
pub(crate) fn path_error(path: &FillPath, tolerance: f64, arithmetic: &str, e: Error) -> Error {
    let inner = match e {
        Error::Segment { source, .. } => *source,
        other => other,
    };
    let reason = match &inner {
        Error::InvalidArgument { name: "tolerance", .. } => format!(
            "its coordinates are too large for {arithmetic} to guarantee the rasterizer's tolerance of {tolerance} px (a huge coordinate or transform, or an extreme skew) ({inner})"
        ),
        _ => inner.to_string(),
    };
    Error::Input {
        path: path.source.clone(),
        reason,
    }
}

/// An error in the input document `path`.
pub(super) fn svg_error(path: &str, reason: impl std::fmt::Display) -> Error {
    Error::Input {
        path: path.to_string(),
        reason: reason.to_string(),
    }
}

/// A value quoted in a message, cut to 60 characters (a 5 MB attribute is not echoed whole).
pub(crate) fn clip(value: &str) -> String {
    const MAX: usize = 60;
    match value.char_indices().nth(MAX) {
        None => format!("{value:?}"),
        Some((end, _)) => format!("{:?}… ({} bytes)", &value[..end], value.len()),
    }
}
