//! The SVG front end: `roxmltree` for the tree, `svgtypes` for path data, transforms, colours,
//! lengths and view boxes (see [`super::outline`] for what is supported).

use super::outline::{clip, svg_error, Drawing, FillPath, FillRule, Pen};
use crate::error::{Error, Result};
use glam::{DAffine2, DVec2};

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
    walk(
        root,
        &style,
        &Source::new(path, text),
        &mut drawing,
        (true, 0),
    )?;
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

/// Deepest element nesting accepted: deeper documents are refused with an error rather than
/// recursing without bound (10 000 nested groups overflowed the stack).
pub const MAX_DEPTH: usize = 256;

/// The document's name and where its lines start, for line numbers in O(log n) (roxmltree's
/// `text_pos_at` scans from the start of the text: quadratic over a document's elements).
struct Source<'a> {
    path: &'a str,
    line_starts: Vec<usize>,
}

impl<'a> Source<'a> {
    fn new(path: &'a str, text: &str) -> Self {
        let line_starts = std::iter::once(0)
            .chain(text.match_indices('\n').map(|(i, _)| i + 1))
            .collect();
        Self { path, line_starts }
    }

    /// 1-based line of byte offset `at`.
    fn line(&self, at: usize) -> usize {
        self.line_starts.partition_point(|&s| s <= at)
    }
}

fn walk(
    node: roxmltree::Node,
    parent: &Style,
    src: &Source,
    out: &mut Drawing,
    (is_root, depth): (bool, usize),
) -> Result<()> {
    let path = src.path;
    let name = node.tag_name().name();
    let line = src.line(node.range().start);
    if depth > MAX_DEPTH {
        return Err(svg_error(
            path,
            format!("line {line}: <{name}> is nested deeper than {MAX_DEPTH} elements"),
        ));
    }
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
            Ok(_) => out.warnings.push(format!(
                "{}: fill {} is not supported; inherited",
                at(),
                clip(v)
            )),
            Err(e) => {
                return Err(svg_error(
                    path,
                    format!("line {line}: fill {}: {e}", clip(v)),
                ));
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
                source: at(),
            });
        }
    }
    if matches!(name, "svg" | "g" | "a") {
        for child in node.children().filter(|c| c.is_element()) {
            walk(child, &style, src, out, (false, depth + 1))?;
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
