//! Filled outlines as Bézier segments: the [`Drawing`] that the SVG and font front ends produce
//! and the rasterizers fill.
//!
//! (Front ends: `svg.rs` and `font.rs`.)
//!
//! SVG: parsed with `roxmltree`, path data, transforms, colours, lengths and view boxes with
//! `svgtypes`. Elliptical arcs, circles, ellipses and rounded rectangle corners become exact
//! rational quadratics (textbook §2.11: a conic arc of sweep δ ≤ 90° is the rational quadratic
//! with middle weight cos(δ/2)), not cubic approximations. Supported: `svg`, `g`, `path`, `rect`,
//! `circle`, `ellipse`, `polygon`, `polyline`; `transform`; solid `fill` colours with
//! `fill-opacity` and `opacity` (group opacity is multiplied into each child's fill, which differs
//! from SVG where children of a translucent group overlap); `fill-rule`; `display="none"`;
//! presentation attributes and the `style` attribute. Everything else is skipped with a warning.
//!
//! Fonts: `ttf-parser` (TrueType quadratics and CFF cubics), one line laid out left to right with
//! horizontal advances and `kern` table pairs.

use crate::cpu::curve::Curve;
use crate::cpu::curve::{BezierCurve, RationalBezier};
use crate::cpu::segment::Segment;
use crate::error::{Error, Result};
use crate::stroke::{stroke_cpu, StrokeStyle, Subpath};
use crate::tolerance::FlattenOptions;
use glam::{DAffine2, DVec2};
use std::borrow::Cow;

/// How a path's inside is decided.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FillRule {
    /// Non-zero winding number.
    NonZero,
    /// Odd crossing count.
    EvenOdd,
}

/// One filled path: closed contours of segments, a colour and a rule; or, with `stroke` set, the
/// stroke of a centreline.
#[derive(Clone, Debug, PartialEq)]
pub struct FillPath {
    /// Closed contours (each ends where it starts), in drawing coordinates. Empty for a stroke.
    pub contours: Vec<Vec<Segment>>,
    /// Straight (not premultiplied) RGBA in [0, 1], opacity included.
    pub color: [f64; 4],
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

    /// The stroke's outline in drawing coordinates, within `tolerance` there: the expansion runs in
    /// user space to `tolerance`/σ, σ the transform's largest singular value (the most it
    /// stretches a distance), so that mapped errors stay within `tolerance`. Each ring becomes a
    /// closed contour of lines.
    pub fn outline(&self, options: &FlattenOptions) -> Result<Vec<Vec<Segment>>> {
        let m = self.transform.matrix2;
        let (a, b, c, d) = (m.x_axis.x, m.x_axis.y, m.y_axis.x, m.y_axis.y);
        // σ_max² is the largest eigenvalue of MᵀM.
        let (p, q, r) = (a * a + b * b, a * c + b * d, c * c + d * d);
        let sigma = (0.5 * (p + r) + (0.25 * (p - r) * (p - r) + q * q).sqrt()).sqrt();
        if !(sigma.is_finite() && sigma > 0.0) {
            return Ok(Vec::new());
        }
        let mut user = *options;
        user.tolerance = options.tolerance / sigma;
        let outline = stroke_cpu(&self.subpaths, &self.style, &user)?;
        let mut contours = Vec::with_capacity(outline.rings.len());
        for ring in &outline.rings {
            let pts: Vec<DVec2> = ring
                .iter()
                .map(|&p| self.transform.transform_point2(p))
                .collect();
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
}

/// Filled paths in painter's order on a `width` × `height` canvas.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Drawing {
    /// Canvas width in drawing units.
    pub width: f64,
    /// Canvas height in drawing units.
    pub height: f64,
    /// The paths, back to front.
    pub paths: Vec<FillPath>,
    /// What was skipped, one line each.
    pub warnings: Vec<String>,
}

impl Drawing {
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
            warnings: self.warnings.clone(),
        };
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
                color: p.color,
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

    /// The drawing with every stroke replaced by its outline as a non-zero fill (borrowed when it
    /// has none), to `options`' tolerance in drawing units. Errors name the element.
    pub fn with_strokes_expanded(&self, options: &FlattenOptions) -> Result<Cow<'_, Drawing>> {
        self.with_strokes_expanded_except(options, |_| false)
    }

    /// [`Drawing::with_strokes_expanded`] for the strokes that `keep` does not keep.
    pub(crate) fn with_strokes_expanded_except(
        &self,
        options: &FlattenOptions,
        keep: impl Fn(&Stroke) -> bool,
    ) -> Result<Cow<'_, Drawing>> {
        if self
            .paths
            .iter()
            .all(|p| p.stroke.as_ref().is_none_or(&keep))
        {
            return Ok(Cow::Borrowed(self));
        }
        let mut out = Drawing {
            width: self.width,
            height: self.height,
            paths: Vec::with_capacity(self.paths.len()),
            warnings: self.warnings.clone(),
        };
        for p in &self.paths {
            match &p.stroke {
                None => out.paths.push(p.clone()),
                Some(s) if keep(s) => out.paths.push(p.clone()),
                Some(s) => {
                    let contours = s
                        .outline(options)
                        .map_err(|e| path_error(p, options.tolerance, "f64", e))?;
                    if !contours.is_empty() {
                        out.paths.push(FillPath {
                            contours,
                            color: p.color,
                            rule: FillRule::NonZero,
                            source: p.source.clone(),
                            stroke: None,
                        });
                    }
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
    /// A rational quadratic given in local coordinates.
    pub(super) fn conic_to(&mut self, c: DVec2, p: DVec2, w: f64) -> Result<()> {
        self.push(&[self.at, c, p], Some(&[1.0, w, 1.0]))?;
        self.at = p;
        Ok(())
    }
    /// SVG elliptical arc from the current point to `p` (SVG 1.1 appendix F.6.5 and F.6.6:
    /// endpoint to centre parameterization, radii scaled up when too small), as rational
    /// quadratics of at most 90° each.
    pub(super) fn arc_to(
        &mut self,
        radii: DVec2,
        rotation_deg: f64,
        large: bool,
        sweep: bool,
        p: DVec2,
    ) -> Result<()> {
        let p1 = self.at;
        if p1 == p {
            return Ok(());
        }
        let (mut rx, mut ry) = (radii.x.abs(), radii.y.abs());
        if rx == 0.0 || ry == 0.0 {
            return self.line_to(p);
        }
        let phi = rotation_deg.to_radians();
        let (sin, cos) = phi.sin_cos();
        let d = (p1 - p) * 0.5;
        let x1 = DVec2::new(cos * d.x + sin * d.y, -sin * d.x + cos * d.y);
        let lambda = (x1.x / rx).powi(2) + (x1.y / ry).powi(2);
        if lambda > 1.0 {
            rx *= lambda.sqrt();
            ry *= lambda.sqrt();
        }
        let num = rx * rx * ry * ry - rx * rx * x1.y * x1.y - ry * ry * x1.x * x1.x;
        let den = rx * rx * x1.y * x1.y + ry * ry * x1.x * x1.x;
        let mut k = (num / den).max(0.0).sqrt();
        if large == sweep {
            k = -k;
        }
        let c1 = DVec2::new(k * rx * x1.y / ry, -k * ry * x1.x / rx);
        let center = DVec2::new(cos * c1.x - sin * c1.y, sin * c1.x + cos * c1.y) + (p1 + p) * 0.5;
        let angle = |v: DVec2| v.y.atan2(v.x);
        let theta1 = angle(DVec2::new((x1.x - c1.x) / rx, (x1.y - c1.y) / ry));
        let theta2 = angle(DVec2::new((-x1.x - c1.x) / rx, (-x1.y - c1.y) / ry));
        let tau = std::f64::consts::TAU;
        let mut delta = (theta2 - theta1).rem_euclid(tau);
        if !sweep && delta > 0.0 {
            delta -= tau;
        }
        if !delta.is_finite() || delta == 0.0 {
            return self.line_to(p);
        }
        // The unit circle mapped onto the ellipse: x = centre + R·diag(rx, ry)·(cos θ, sin θ).
        let ellipse = DAffine2::from_cols(
            DVec2::new(rx * cos, rx * sin),
            DVec2::new(-ry * sin, ry * cos),
            center,
        );
        let pieces = (delta.abs() / std::f64::consts::FRAC_PI_2 - 1e-9)
            .ceil()
            .max(1.0) as usize;
        let step = delta / pieces as f64;
        for i in 0..pieces {
            let a = theta1 + step * i as f64;
            let mid = a + step * 0.5;
            let half = (step * 0.5).cos();
            let c = ellipse.transform_point2(DVec2::new(mid.cos(), mid.sin()) / half);
            let end = if i + 1 == pieces {
                p
            } else {
                let b = a + step;
                ellipse.transform_point2(DVec2::new(b.cos(), b.sin()))
            };
            self.conic_to(c, end, half)?;
        }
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
