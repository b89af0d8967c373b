//! Filled outlines from SVG documents and font glyphs, as Bézier segments (`casteljau raster`).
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
            });
        }
        Ok(out)
    }
}

fn map_segment(s: &Segment, m: DAffine2) -> Result<Segment> {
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
struct Pen {
    m: DAffine2,
    contours: Vec<Vec<Segment>>,
    current: Vec<Segment>,
    start: DVec2,
    at: DVec2,
}

impl Pen {
    fn new(m: DAffine2) -> Self {
        Pen {
            m,
            contours: Vec::new(),
            current: Vec::new(),
            start: DVec2::ZERO,
            at: DVec2::ZERO,
        }
    }
    fn push(&mut self, s: Result<Segment>) -> Result<()> {
        self.current.push(s?);
        Ok(())
    }
    fn map(&self, p: DVec2) -> DVec2 {
        self.m.transform_point2(p)
    }
    fn move_to(&mut self, p: DVec2) -> Result<()> {
        self.close()?;
        self.start = p;
        self.at = p;
        Ok(())
    }
    fn line_to(&mut self, p: DVec2) -> Result<()> {
        if p != self.at {
            let s = BezierCurve::new_2d(&[self.map(self.at), self.map(p)]).map(Segment::Polynomial);
            self.push(s)?;
        }
        self.at = p;
        Ok(())
    }
    fn quad_to(&mut self, c: DVec2, p: DVec2) -> Result<()> {
        let s = BezierCurve::new_2d(&[self.map(self.at), self.map(c), self.map(p)])
            .map(Segment::Polynomial);
        self.push(s)?;
        self.at = p;
        Ok(())
    }
    fn cubic_to(&mut self, c1: DVec2, c2: DVec2, p: DVec2) -> Result<()> {
        let s = BezierCurve::new_2d(&[self.map(self.at), self.map(c1), self.map(c2), self.map(p)])
            .map(Segment::Polynomial);
        self.push(s)?;
        self.at = p;
        Ok(())
    }
    /// A rational quadratic given in local coordinates.
    fn conic_to(&mut self, c: DVec2, p: DVec2, w: f64) -> Result<()> {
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
    fn arc_to(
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
    fn close(&mut self) -> Result<()> {
        if !self.current.is_empty() {
            let start = self.start;
            self.line_to(start)?;
            self.contours.push(std::mem::take(&mut self.current));
        }
        self.at = self.start;
        Ok(())
    }
    fn finish(mut self) -> Result<Vec<Vec<Segment>>> {
        self.close()?;
        Ok(self.contours)
    }
}

/// Inherited style while walking the tree.
#[derive(Clone, Debug)]
struct Style {
    fill: Option<[f64; 3]>,
    fill_opacity: f64,
    opacity: f64,
    rule: FillRule,
    color: [f64; 3],
    transform: DAffine2,
}

fn svg_error(path: &str, reason: impl std::fmt::Display) -> Error {
    Error::Input {
        path: path.to_string(),
        reason: reason.to_string(),
    }
}

/// The value of a presentation property: `style` first, then the attribute.
fn property<'a>(node: roxmltree::Node<'a, 'a>, name: &str) -> Option<&'a str> {
    if let Some(style) = node.attribute("style") {
        for decl in style.split(';') {
            if let Some((k, v)) = decl.split_once(':') {
                if k.trim() == name {
                    return Some(v.trim());
                }
            }
        }
    }
    node.attribute(name).map(str::trim)
}

fn number(node: roxmltree::Node, name: &str, default: f64) -> f64 {
    node.attribute(name)
        .and_then(|v| v.parse::<svgtypes::Length>().ok())
        .map_or(default, |l| l.number)
}

fn color_of(c: svgtypes::Color) -> ([f64; 3], f64) {
    (
        [
            f64::from(c.red) / 255.0,
            f64::from(c.green) / 255.0,
            f64::from(c.blue) / 255.0,
        ],
        f64::from(c.alpha) / 255.0,
    )
}

/// Parse an SVG document. `path` names it in errors and warnings.
pub fn parse_svg(text: &str, path: &str) -> Result<Drawing> {
    let doc = roxmltree::Document::parse(text).map_err(|e| svg_error(path, e))?;
    let root = doc.root_element();
    if root.tag_name().name() != "svg" {
        return Err(svg_error(
            path,
            format!(
                "the root element is <{}>, not <svg>",
                root.tag_name().name()
            ),
        ));
    }
    let view_box = root
        .attribute("viewBox")
        .map(|v| {
            v.parse::<svgtypes::ViewBox>()
                .map_err(|e| svg_error(path, format!("viewBox: {e}")))
        })
        .transpose()?;
    let length = |name: &str, fallback: Option<f64>| -> Result<f64> {
        match root.attribute(name) {
            Some(v) => {
                let l = v
                    .parse::<svgtypes::Length>()
                    .map_err(|e| svg_error(path, format!("{name}: {e}")))?;
                Ok(match l.unit {
                    svgtypes::LengthUnit::Percent => fallback.unwrap_or(100.0) * l.number / 100.0,
                    svgtypes::LengthUnit::In => l.number * 96.0,
                    svgtypes::LengthUnit::Cm => l.number * 96.0 / 2.54,
                    svgtypes::LengthUnit::Mm => l.number * 96.0 / 25.4,
                    svgtypes::LengthUnit::Pt => l.number * 4.0 / 3.0,
                    svgtypes::LengthUnit::Pc => l.number * 16.0,
                    _ => l.number,
                })
            }
            None => Ok(fallback.unwrap_or(100.0)),
        }
    };
    let width = length("width", view_box.map(|v| v.w))?;
    let height = length("height", view_box.map(|v| v.h))?;
    if !(width.is_finite() && height.is_finite() && width > 0.0 && height > 0.0) {
        return Err(svg_error(
            path,
            format!("the canvas size {width} × {height} is not positive"),
        ));
    }
    let mut m = DAffine2::IDENTITY;
    if let Some(vb) = view_box {
        if !(vb.w > 0.0 && vb.h > 0.0) {
            return Err(svg_error(
                path,
                "viewBox: width and height must be positive",
            ));
        }
        let aspect = root
            .attribute("preserveAspectRatio")
            .and_then(|v| v.parse::<svgtypes::AspectRatio>().ok())
            .unwrap_or_default();
        m = view_box_transform(vb.x, vb.y, vb.w, vb.h, width, height, aspect);
    }
    let mut drawing = Drawing {
        width,
        height,
        ..Default::default()
    };
    let style = Style {
        fill: Some([0.0; 3]),
        fill_opacity: 1.0,
        opacity: 1.0,
        rule: FillRule::NonZero,
        color: [0.0; 3],
        transform: m,
    };
    walk(root, &style, path, &mut drawing, true)?;
    Ok(drawing)
}

/// SVG's viewBox to viewport mapping (SVG 1.1 §7.8).
fn view_box_transform(
    x: f64,
    y: f64,
    w: f64,
    h: f64,
    width: f64,
    height: f64,
    aspect: svgtypes::AspectRatio,
) -> DAffine2 {
    use svgtypes::Align;
    let (mut sx, mut sy) = (width / w, height / h);
    if aspect.align != Align::None {
        let s = if aspect.slice { sx.max(sy) } else { sx.min(sy) };
        sx = s;
        sy = s;
    }
    let (fx, fy) = match aspect.align {
        Align::None | Align::XMinYMin => (0.0, 0.0),
        Align::XMidYMin => (0.5, 0.0),
        Align::XMaxYMin => (1.0, 0.0),
        Align::XMinYMid => (0.0, 0.5),
        Align::XMidYMid => (0.5, 0.5),
        Align::XMaxYMid => (1.0, 0.5),
        Align::XMinYMax => (0.0, 1.0),
        Align::XMidYMax => (0.5, 1.0),
        Align::XMaxYMax => (1.0, 1.0),
    };
    let tx = (width - w * sx) * fx - x * sx;
    let ty = (height - h * sy) * fy - y * sy;
    DAffine2::from_cols(DVec2::new(sx, 0.0), DVec2::new(0.0, sy), DVec2::new(tx, ty))
}

fn walk(
    node: roxmltree::Node,
    parent: &Style,
    path: &str,
    out: &mut Drawing,
    is_root: bool,
) -> Result<()> {
    let name = node.tag_name().name();
    let line = node.document().text_pos_at(node.range().start).row;
    let at = || format!("{path}:{line}: <{name}>");
    if property(node, "display") == Some("none") {
        return Ok(());
    }
    let mut style = parent.clone();
    style.opacity = parent.opacity;
    if let Some(t) = node.attribute("transform") {
        let t = t
            .parse::<svgtypes::Transform>()
            .map_err(|e| svg_error(path, format!("line {line}: transform: {e}")))?;
        style.transform = parent.transform
            * DAffine2::from_cols(
                DVec2::new(t.a, t.b),
                DVec2::new(t.c, t.d),
                DVec2::new(t.e, t.f),
            );
    }
    if let Some(c) = property(node, "color").and_then(|v| v.parse::<svgtypes::Color>().ok()) {
        style.color = color_of(c).0;
    }
    if let Some(v) = property(node, "fill") {
        match svgtypes::Paint::from_str(v) {
            Ok(svgtypes::Paint::None) => style.fill = None,
            Ok(svgtypes::Paint::Color(c)) => {
                let (rgb, a) = color_of(c);
                style.fill = Some(rgb);
                style.fill_opacity = parent.fill_opacity * a;
            }
            Ok(svgtypes::Paint::CurrentColor) => style.fill = Some(style.color),
            Ok(svgtypes::Paint::Inherit) => {}
            Ok(svgtypes::Paint::FuncIRI(iri, fallback)) => {
                out.warnings.push(format!(
                    "{}: fill url(#{iri}) (gradients and patterns) is not supported; {}",
                    at(),
                    if fallback.is_some() {
                        "using the fallback colour"
                    } else {
                        "filled black"
                    }
                ));
                style.fill = match fallback {
                    Some(svgtypes::PaintFallback::Color(c)) => Some(color_of(c).0),
                    Some(svgtypes::PaintFallback::None) => None,
                    _ => Some([0.0; 3]),
                };
            }
            Ok(_) => out
                .warnings
                .push(format!("{}: fill {v:?} is not supported; inherited", at())),
            Err(e) => {
                return Err(svg_error(path, format!("line {line}: fill {v:?}: {e}")));
            }
        }
    }
    if let Some(v) = property(node, "fill-opacity") {
        let a: f64 = v
            .parse::<svgtypes::Number>()
            .map(|n| n.0)
            .map_err(|e| svg_error(path, format!("line {line}: fill-opacity: {e}")))?;
        style.fill_opacity = a.clamp(0.0, 1.0);
    }
    if let Some(v) = property(node, "opacity") {
        let a: f64 = v
            .parse::<svgtypes::Number>()
            .map(|n| n.0)
            .map_err(|e| svg_error(path, format!("line {line}: opacity: {e}")))?;
        style.opacity = parent.opacity * a.clamp(0.0, 1.0);
    }
    match property(node, "fill-rule") {
        Some("evenodd") => style.rule = FillRule::EvenOdd,
        Some("nonzero") => style.rule = FillRule::NonZero,
        _ => {}
    }
    if property(node, "stroke").is_some_and(|s| s != "none") {
        out.warnings.push(format!(
            "{}: strokes are not supported; only the fill is drawn",
            at()
        ));
    }
    let mut pen = Pen::new(style.transform);
    let wrap = |e: Error| svg_error(path, format!("line {line}: <{name}>: {e}"));
    match name {
        "svg" if is_root => {}
        "g" | "a" | "svg" => {}
        "path" => {
            let d = node.attribute("d").unwrap_or("");
            path_data(&mut pen, d).map_err(wrap)?;
        }
        "rect" => {
            let (x, y) = (number(node, "x", 0.0), number(node, "y", 0.0));
            let (w, h) = (number(node, "width", 0.0), number(node, "height", 0.0));
            let (rx, ry) = match (node.attribute("rx"), node.attribute("ry")) {
                (None, None) => (0.0, 0.0),
                (Some(_), None) => (number(node, "rx", 0.0), number(node, "rx", 0.0)),
                (None, Some(_)) => (number(node, "ry", 0.0), number(node, "ry", 0.0)),
                _ => (number(node, "rx", 0.0), number(node, "ry", 0.0)),
            };
            if w > 0.0 && h > 0.0 {
                rect(
                    &mut pen,
                    x,
                    y,
                    w,
                    h,
                    rx.clamp(0.0, w / 2.0),
                    ry.clamp(0.0, h / 2.0),
                )
                .map_err(wrap)?;
            }
        }
        "circle" | "ellipse" => {
            let c = DVec2::new(number(node, "cx", 0.0), number(node, "cy", 0.0));
            let r = if name == "circle" {
                DVec2::splat(number(node, "r", 0.0))
            } else {
                DVec2::new(number(node, "rx", 0.0), number(node, "ry", 0.0))
            };
            if r.x > 0.0 && r.y > 0.0 {
                ellipse(&mut pen, c, r).map_err(wrap)?;
            }
        }
        "polygon" | "polyline" => {
            let pts: Vec<DVec2> =
                svgtypes::PointsParser::from(node.attribute("points").unwrap_or(""))
                    .map(|(x, y)| DVec2::new(x, y))
                    .collect();
            if let Some((first, rest)) = pts.split_first() {
                pen.move_to(*first).map_err(wrap)?;
                for p in rest {
                    pen.line_to(*p).map_err(wrap)?;
                }
            }
        }
        "line" | "title" | "desc" | "metadata" | "defs" | "style" => {}
        other => {
            out.warnings
                .push(format!("{}: <{other}> is not supported; skipped", at()));
            return Ok(());
        }
    }
    let contours = pen.finish().map_err(wrap)?;
    if let (false, Some(rgb)) = (contours.is_empty(), style.fill) {
        let alpha = style.fill_opacity * style.opacity;
        if alpha > 0.0 {
            out.paths.push(FillPath {
                contours,
                color: [rgb[0], rgb[1], rgb[2], alpha],
                rule: style.rule,
            });
        }
    }
    if matches!(name, "svg" | "g" | "a") {
        for child in node.children().filter(|c| c.is_element()) {
            walk(child, &style, path, out, false)?;
        }
    }
    Ok(())
}

/// A rectangle with elliptical corners of radii (rx, ry), clockwise in SVG's y-down frame.
fn rect(pen: &mut Pen, x: f64, y: f64, w: f64, h: f64, rx: f64, ry: f64) -> Result<()> {
    let v = DVec2::new;
    if rx <= 0.0 || ry <= 0.0 {
        pen.move_to(v(x, y))?;
        pen.line_to(v(x + w, y))?;
        pen.line_to(v(x + w, y + h))?;
        pen.line_to(v(x, y + h))?;
        return pen.close();
    }
    let s = std::f64::consts::FRAC_1_SQRT_2;
    pen.move_to(v(x + rx, y))?;
    pen.line_to(v(x + w - rx, y))?;
    pen.conic_to(v(x + w, y), v(x + w, y + ry), s)?;
    pen.line_to(v(x + w, y + h - ry))?;
    pen.conic_to(v(x + w, y + h), v(x + w - rx, y + h), s)?;
    pen.line_to(v(x + rx, y + h))?;
    pen.conic_to(v(x, y + h), v(x, y + h - ry), s)?;
    pen.line_to(v(x, y + ry))?;
    pen.conic_to(v(x, y), v(x + rx, y), s)?;
    pen.close()
}

/// An axis-aligned ellipse as four exact quarter arcs (weights 1, √½, 1).
fn ellipse(pen: &mut Pen, c: DVec2, r: DVec2) -> Result<()> {
    let s = std::f64::consts::FRAC_1_SQRT_2;
    let v = |x: f64, y: f64| c + DVec2::new(x * r.x, y * r.y);
    pen.move_to(v(1.0, 0.0))?;
    pen.conic_to(v(1.0, 1.0), v(0.0, 1.0), s)?;
    pen.conic_to(v(-1.0, 1.0), v(-1.0, 0.0), s)?;
    pen.conic_to(v(-1.0, -1.0), v(0.0, -1.0), s)?;
    pen.conic_to(v(1.0, -1.0), v(1.0, 0.0), s)?;
    pen.close()
}

/// SVG path data (absolute and relative commands, smooth curves, arcs).
fn path_data(pen: &mut Pen, d: &str) -> Result<()> {
    use svgtypes::PathSegment as S;
    let mut last_ctrl: Option<(DVec2, bool)> = None; // (control point, was cubic)
    for seg in svgtypes::PathParser::from(d) {
        let seg = seg.map_err(|e| Error::InvalidArgument {
            name: "d",
            reason: e.to_string(),
        })?;
        let at = pen.at;
        let abs = |abs: bool, x: f64, y: f64| {
            if abs {
                DVec2::new(x, y)
            } else {
                at + DVec2::new(x, y)
            }
        };
        let mut ctrl = None;
        match seg {
            S::MoveTo { abs: a, x, y } => pen.move_to(abs(a, x, y))?,
            S::LineTo { abs: a, x, y } => pen.line_to(abs(a, x, y))?,
            S::HorizontalLineTo { abs: a, x } => {
                pen.line_to(DVec2::new(if a { x } else { at.x + x }, at.y))?
            }
            S::VerticalLineTo { abs: a, y } => {
                pen.line_to(DVec2::new(at.x, if a { y } else { at.y + y }))?
            }
            S::CurveTo {
                abs: a,
                x1,
                y1,
                x2,
                y2,
                x,
                y,
            } => {
                let c2 = abs(a, x2, y2);
                pen.cubic_to(abs(a, x1, y1), c2, abs(a, x, y))?;
                ctrl = Some((c2, true));
            }
            S::SmoothCurveTo {
                abs: a,
                x2,
                y2,
                x,
                y,
            } => {
                let c1 = match last_ctrl {
                    Some((c, true)) => at * 2.0 - c,
                    _ => at,
                };
                let c2 = abs(a, x2, y2);
                pen.cubic_to(c1, c2, abs(a, x, y))?;
                ctrl = Some((c2, true));
            }
            S::Quadratic {
                abs: a,
                x1,
                y1,
                x,
                y,
            } => {
                let c = abs(a, x1, y1);
                pen.quad_to(c, abs(a, x, y))?;
                ctrl = Some((c, false));
            }
            S::SmoothQuadratic { abs: a, x, y } => {
                let c = match last_ctrl {
                    Some((c, false)) => at * 2.0 - c,
                    _ => at,
                };
                pen.quad_to(c, abs(a, x, y))?;
                ctrl = Some((c, false));
            }
            S::EllipticalArc {
                abs: a,
                rx,
                ry,
                x_axis_rotation,
                large_arc,
                sweep,
                x,
                y,
            } => pen.arc_to(
                DVec2::new(rx, ry),
                x_axis_rotation,
                large_arc,
                sweep,
                abs(a, x, y),
            )?,
            S::ClosePath { .. } => pen.close()?,
        }
        last_ctrl = ctrl;
    }
    Ok(())
}

/// A font face's bytes checked for parsing; `path` names it in errors.
pub fn check_font(data: &[u8], path: &str) -> Result<()> {
    ttf_parser::Face::parse(data, 0)
        .map(|_| ())
        .map_err(|e| svg_error(path, format!("not a font this parser reads: {e}")))
}

struct GlyphPen<'a> {
    pen: &'a mut Pen,
    error: Option<Error>,
}

impl GlyphPen<'_> {
    fn run(&mut self, f: impl FnOnce(&mut Pen) -> Result<()>) {
        if self.error.is_none() {
            if let Err(e) = f(self.pen) {
                self.error = Some(e);
            }
        }
    }
}

impl ttf_parser::OutlineBuilder for GlyphPen<'_> {
    fn move_to(&mut self, x: f32, y: f32) {
        self.run(|p| p.move_to(DVec2::new(x.into(), y.into())));
    }
    fn line_to(&mut self, x: f32, y: f32) {
        self.run(|p| p.line_to(DVec2::new(x.into(), y.into())));
    }
    fn quad_to(&mut self, x1: f32, y1: f32, x: f32, y: f32) {
        self.run(|p| {
            p.quad_to(
                DVec2::new(x1.into(), y1.into()),
                DVec2::new(x.into(), y.into()),
            )
        });
    }
    fn curve_to(&mut self, x1: f32, y1: f32, x2: f32, y2: f32, x: f32, y: f32) {
        self.run(|p| {
            p.cubic_to(
                DVec2::new(x1.into(), y1.into()),
                DVec2::new(x2.into(), y2.into()),
                DVec2::new(x.into(), y.into()),
            )
        });
    }
    fn close(&mut self) {
        self.run(Pen::close);
    }
}

/// Lay out `text` in one line at `size` pixels per em, black on a canvas that fits it with a
/// margin of a quarter em; glyphs missing from the font are warned about and drawn as `.notdef`.
pub fn text_drawing(data: &[u8], path: &str, text: &str, size: f64) -> Result<Drawing> {
    if !(size.is_finite() && size > 0.0 && size <= 4096.0) {
        return Err(Error::InvalidArgument {
            name: "size",
            reason: format!("need a size in (0, 4096] pixels, got {size}"),
        });
    }
    let face = ttf_parser::Face::parse(data, 0)
        .map_err(|e| svg_error(path, format!("not a font this parser reads: {e}")))?;
    let scale = size / f64::from(face.units_per_em());
    let margin = size * 0.25;
    let ascent = f64::from(face.ascender()) * scale;
    let descent = f64::from(face.descender()) * scale;
    let kern = face.tables().kern.and_then(|k| {
        k.subtables
            .into_iter()
            .find(|s| s.horizontal && !s.variable)
    });
    let mut drawing = Drawing::default();
    let mut x = margin;
    let mut prev: Option<ttf_parser::GlyphId> = None;
    let mut contours = Vec::new();
    for ch in text.chars() {
        let id = match face.glyph_index(ch) {
            Some(id) => id,
            None => {
                drawing
                    .warnings
                    .push(format!("{path}: no glyph for {ch:?}; drawn as .notdef"));
                ttf_parser::GlyphId(0)
            }
        };
        if let (Some(k), Some(p)) = (&kern, prev) {
            x += f64::from(k.glyphs_kerning(p, id).unwrap_or(0)) * scale;
        }
        let m = DAffine2::from_cols(
            DVec2::new(scale, 0.0),
            DVec2::new(0.0, -scale),
            DVec2::new(x, margin + ascent),
        );
        let mut pen = Pen::new(m);
        let mut builder = GlyphPen {
            pen: &mut pen,
            error: None,
        };
        face.outline_glyph(id, &mut builder);
        if let Some(e) = builder.error {
            return Err(svg_error(path, format!("glyph for {ch:?}: {e}")));
        }
        contours.extend(pen.finish()?);
        x += f64::from(face.glyph_hor_advance(id).unwrap_or(0)) * scale;
        prev = Some(id);
    }
    drawing.width = (x + margin).ceil().max(1.0);
    drawing.height = (ascent - descent + 2.0 * margin).ceil().max(1.0);
    if !contours.is_empty() {
        drawing.paths.push(FillPath {
            contours,
            color: [0.0, 0.0, 0.0, 1.0],
            rule: FillRule::NonZero,
        });
    }
    Ok(drawing)
}
