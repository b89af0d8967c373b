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
use glam::{DAffine2, DVec2};

/// How a path's inside is decided.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FillRule {
    /// Non-zero winding number.
    NonZero,
    /// Odd crossing count.
    EvenOdd,
}

/// One filled path: closed contours of segments, a colour and a rule.
#[derive(Clone, Debug, PartialEq)]
pub struct FillPath {
    /// Closed contours (each ends where it starts), in drawing coordinates.
    pub contours: Vec<Vec<Segment>>,
    /// Straight (not premultiplied) RGBA in [0, 1], opacity included.
    pub color: [f64; 4],
    /// Fill rule.
    pub rule: FillRule,
    /// Where it came from, for messages: `file:line: <element>` or `font: text`.
    pub source: String,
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
            });
        }
        Ok(out)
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

/// Builds closed contours from pen moves, in drawing coordinates after `m`.
pub(super) struct Pen {
    m: DAffine2,
    contours: Vec<Vec<Segment>>,
    current: Vec<Segment>,
    start: DVec2,
    pub(super) at: DVec2,
}

impl Pen {
    pub(super) fn new(m: DAffine2) -> Self {
        Pen {
            m,
            contours: Vec::new(),
            current: Vec::new(),
            start: DVec2::ZERO,
            at: DVec2::ZERO,
        }
    }
    pub(super) fn push(&mut self, s: Result<Segment>) -> Result<()> {
        self.current.push(s?);
        Ok(())
    }
    pub(super) fn map(&self, p: DVec2) -> DVec2 {
        self.m.transform_point2(p)
    }
    pub(super) fn move_to(&mut self, p: DVec2) -> Result<()> {
        self.close()?;
        self.start = p;
        self.at = p;
        Ok(())
    }
    pub(super) fn line_to(&mut self, p: DVec2) -> Result<()> {
        if p != self.at {
            let s = BezierCurve::new_2d(&[self.map(self.at), self.map(p)]).map(Segment::Polynomial);
            self.push(s)?;
        }
        self.at = p;
        Ok(())
    }
    pub(super) fn quad_to(&mut self, c: DVec2, p: DVec2) -> Result<()> {
        let s = BezierCurve::new_2d(&[self.map(self.at), self.map(c), self.map(p)])
            .map(Segment::Polynomial);
        self.push(s)?;
        self.at = p;
        Ok(())
    }
    pub(super) fn cubic_to(&mut self, c1: DVec2, c2: DVec2, p: DVec2) -> Result<()> {
        let s = BezierCurve::new_2d(&[self.map(self.at), self.map(c1), self.map(c2), self.map(p)])
            .map(Segment::Polynomial);
        self.push(s)?;
        self.at = p;
        Ok(())
    }
    /// A rational quadratic given in local coordinates.
    pub(super) fn conic_to(&mut self, c: DVec2, p: DVec2, w: f64) -> Result<()> {
        let s = RationalBezier::new_2d(
            &[self.map(self.at), self.map(c), self.map(p)],
            &[1.0, w, 1.0],
        )
        .map(Segment::Rational);
        self.push(s)?;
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
    /// Close the open contour (a line back to its start when needed).
    pub(super) fn close(&mut self) -> Result<()> {
        if !self.current.is_empty() {
            let start = self.start;
            self.line_to(start)?;
            self.contours.push(std::mem::take(&mut self.current));
        }
        self.at = self.start;
        Ok(())
    }
    pub(super) fn finish(mut self) -> Result<Vec<Vec<Segment>>> {
        self.close()?;
        Ok(self.contours)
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
