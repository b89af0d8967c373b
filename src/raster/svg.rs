//! The SVG front end: `roxmltree` for the tree, `svgtypes` for path data, transforms, colours,
//! lengths and view boxes (see [`super::outline`] for what is supported).

use super::outline::{clip, svg_error, Drawing, FillPath, FillRule, Pen, Stroke};
use crate::error::{Error, Result};
use crate::stroke::{Cap, Join, StrokeStyle};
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
    stroke: Option<[f64; 3]>,
    stroke_opacity: f64,
    pen: StrokeStyle,
    /// `paint-order` puts the stroke below the fill.
    stroke_first: bool,
    /// `vector-effect="non-scaling-stroke"`: the width is in the viewport's units.
    non_scaling: bool,
    /// `font-size`, for `em` and `ex` lengths.
    font_size: f64,
    /// The viewport's size in user units, for percentages.
    viewport: DVec2,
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

/// Which viewport side a percentage refers to.
#[derive(Clone, Copy)]
enum Axis {
    X,
    Y,
    /// √((w² + h²)/2), for lengths that are neither (widths of strokes, radii of circles).
    Diagonal,
}

/// A length in user units: absolute units at 96 per inch, `em`/`ex` from the font size,
/// percentages of the viewport (SVG 1.1 §7.10).
fn user_length(l: svgtypes::Length, style: &Style, axis: Axis) -> f64 {
    use svgtypes::LengthUnit as U;
    let n = l.number;
    match l.unit {
        U::None | U::Px => n,
        U::Em => n * style.font_size,
        U::Ex => n * style.font_size / 2.0,
        U::In => n * 96.0,
        U::Cm => n * 96.0 / 2.54,
        U::Mm => n * 96.0 / 25.4,
        U::Pt => n * 4.0 / 3.0,
        U::Pc => n * 16.0,
        U::Percent => {
            let v = style.viewport;
            let base = match axis {
                Axis::X => v.x,
                Axis::Y => v.y,
                Axis::Diagonal => ((v.x * v.x + v.y * v.y) / 2.0).sqrt(),
            };
            n / 100.0 * base
        }
    }
}

/// An attribute length in user units, or `None` when absent or invalid.
fn length(node: roxmltree::Node, name: &str, style: &Style, axis: Axis) -> Option<f64> {
    node.attribute(name)
        .and_then(|v| v.parse::<svgtypes::Length>().ok())
        .map(|l| user_length(l, style, axis))
        .filter(|v| v.is_finite())
}

fn number(node: roxmltree::Node, name: &str, style: &Style, axis: Axis) -> f64 {
    length(node, name, style, axis).unwrap_or(0.0)
}

/// An opacity: a number or a percentage, clamped to [0, 1].
fn opacity(v: &str) -> Option<f64> {
    let v = v.trim();
    let a = match v.strip_suffix('%') {
        Some(p) => p.trim().parse::<f64>().ok()? / 100.0,
        None => v.parse::<svgtypes::Number>().ok()?.0,
    };
    a.is_finite().then(|| a.clamp(0.0, 1.0))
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
        stroke: None,
        stroke_opacity: 1.0,
        pen: StrokeStyle::width(1.0),
        stroke_first: false,
        non_scaling: false,
        // usvg's default, so that documents without a font size match resvg.
        font_size: 12.0,
        viewport: view_box.map_or(DVec2::new(width, height), |v| DVec2::new(v.w, v.h)),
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
    if let Some(v) = property(node, "font-size") {
        style.font_size = match v.parse::<svgtypes::Length>() {
            Ok(l) if l.unit == svgtypes::LengthUnit::Percent => parent.font_size * l.number / 100.0,
            Ok(l) => user_length(l, parent, Axis::Diagonal),
            Err(_) => match v {
                "xx-small" => 12.0 / 1.2f64.powi(3),
                "x-small" => 12.0 / 1.2f64.powi(2),
                "small" | "smaller" => parent.font_size / 1.2,
                "large" | "larger" => parent.font_size * 1.2,
                "x-large" => 12.0 * 1.2f64.powi(2),
                "xx-large" => 12.0 * 1.2f64.powi(3),
                _ => 12.0,
            },
        };
    }
    if let Some(v) = property(node, "fill") {
        let (paint, alpha) = paint(v, "fill", &style, style.fill, &at, line, path, out)?;
        style.fill = paint;
        if let Some(a) = alpha {
            style.fill_opacity = parent.fill_opacity * a;
        }
    }
    if let Some(v) = property(node, "stroke") {
        let (paint, alpha) = paint(v, "stroke", &style, style.stroke, &at, line, path, out)?;
        style.stroke = paint;
        if let Some(a) = alpha {
            style.stroke_opacity = parent.stroke_opacity * a;
        }
    }
    stroke_properties(node, &mut style, &at, line, path, out)?;
    if let Some(v) = property(node, "fill-opacity") {
        let a = opacity(v)
            .ok_or_else(|| svg_error(path, format!("line {line}: fill-opacity: {}", clip(v))))?;
        style.fill_opacity = a;
    }
    if let Some(v) = property(node, "opacity") {
        let a = opacity(v)
            .ok_or_else(|| svg_error(path, format!("line {line}: opacity: {}", clip(v))))?;
        style.opacity = parent.opacity * a;
    }
    match property(node, "fill-rule") {
        Some("evenodd") => style.rule = FillRule::EvenOdd,
        Some("nonzero") => style.rule = FillRule::NonZero,
        _ => {}
    }
    let mut pen = Pen::new(style.transform);
    let wrap = |e: Error| svg_error(path, format!("line {line}: <{name}>: {e}"));
    match name {
        "svg" if is_root => {}
        "g" | "a" | "svg" => {}
        "path" => {
            let d = node.attribute("d").unwrap_or("");
            if let Err(e) = path_data(&mut pen, d) {
                // SVG renders a path up to its first error.
                out.warnings
                    .push(format!("{}: {e}; drawn up to the error", at()));
            }
        }
        "rect" => {
            let (x, y) = (
                number(node, "x", &style, Axis::X),
                number(node, "y", &style, Axis::Y),
            );
            let (w, h) = (
                number(node, "width", &style, Axis::X),
                number(node, "height", &style, Axis::Y),
            );
            // SVG 2: a missing or negative radius takes the other one ("auto").
            let rx = length(node, "rx", &style, Axis::X).filter(|r| *r >= 0.0);
            let ry = length(node, "ry", &style, Axis::Y).filter(|r| *r >= 0.0);
            let (rx, ry) = match (rx, ry) {
                (None, None) => (0.0, 0.0),
                (Some(r), None) | (None, Some(r)) => (r, r),
                (Some(a), Some(b)) => (a, b),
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
            let c = DVec2::new(
                number(node, "cx", &style, Axis::X),
                number(node, "cy", &style, Axis::Y),
            );
            let r = if name == "circle" {
                DVec2::splat(number(node, "r", &style, Axis::Diagonal))
            } else {
                let rx = length(node, "rx", &style, Axis::X).filter(|r| *r >= 0.0);
                let ry = length(node, "ry", &style, Axis::Y).filter(|r| *r >= 0.0);
                match (rx, ry) {
                    (None, None) => DVec2::ZERO,
                    (Some(r), None) | (None, Some(r)) => DVec2::splat(r),
                    (Some(a), Some(b)) => DVec2::new(a, b),
                }
            };
            if r.x > 0.0 && r.y > 0.0 {
                ellipse(&mut pen, c, r).map_err(wrap)?;
            }
        }
        "line" => {
            let a = DVec2::new(
                number(node, "x1", &style, Axis::X),
                number(node, "y1", &style, Axis::Y),
            );
            let b = DVec2::new(
                number(node, "x2", &style, Axis::X),
                number(node, "y2", &style, Axis::Y),
            );
            pen.move_to(a).map_err(wrap)?;
            pen.line_to(b).map_err(wrap)?;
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
                if name == "polygon" {
                    pen.close().map_err(wrap)?;
                }
            }
        }
        "title" | "desc" | "metadata" | "defs" | "style" => {}
        other => {
            out.warnings
                .push(format!("{}: <{other}> is not supported; skipped", at()));
            return Ok(());
        }
    }
    let (contours, subpaths) = pen.finish().map_err(wrap)?;
    let fill = match (contours.is_empty(), style.fill) {
        (false, Some(rgb)) if style.fill_opacity * style.opacity > 0.0 => Some(FillPath {
            contours,
            color: [rgb[0], rgb[1], rgb[2], style.fill_opacity * style.opacity],
            rule: style.rule,
            source: at(),
            stroke: None,
        }),
        _ => None,
    };
    let stroke = match (subpaths.is_empty(), style.stroke) {
        (false, Some(rgb))
            if style.stroke_opacity * style.opacity > 0.0 && style.pen.width > 0.0 =>
        {
            let (subpaths, transform) = if style.non_scaling {
                // Stroked in the viewport's units: the centreline mapped first.
                let mapped =
                    super::outline::map_subpaths(&subpaths, style.transform).map_err(wrap)?;
                (mapped, DAffine2::IDENTITY)
            } else {
                (subpaths, style.transform)
            };
            Some(FillPath {
                contours: Vec::new(),
                color: [rgb[0], rgb[1], rgb[2], style.stroke_opacity * style.opacity],
                rule: FillRule::NonZero,
                source: at(),
                stroke: Some(Stroke {
                    subpaths,
                    style: style.pen.clone(),
                    transform,
                }),
            })
        }
        _ => None,
    };
    let order = if style.stroke_first {
        [stroke, fill]
    } else {
        [fill, stroke]
    };
    out.paths.extend(order.into_iter().flatten());
    if matches!(name, "svg" | "g" | "a") {
        for child in node.children().filter(|c| c.is_element()) {
            walk(child, &style, src, out, (false, depth + 1))?;
        }
    }
    Ok(())
}

/// A `fill` or `stroke` paint: the colour (`None` for `none`) and the opacity it carries, or the
/// current value where it is not supported (with a warning).
#[allow(clippy::too_many_arguments)]
fn paint(
    v: &str,
    name: &str,
    style: &Style,
    current: Option<[f64; 3]>,
    at: &dyn Fn() -> String,
    line: usize,
    path: &str,
    out: &mut Drawing,
) -> Result<(Option<[f64; 3]>, Option<f64>)> {
    Ok(match svgtypes::Paint::from_str(v) {
        Ok(svgtypes::Paint::None) => (None, None),
        Ok(svgtypes::Paint::Color(c)) => {
            let (rgb, a) = color_of(c);
            (Some(rgb), Some(a))
        }
        Ok(svgtypes::Paint::CurrentColor) => (Some(style.color), None),
        Ok(svgtypes::Paint::Inherit) => (current, None),
        Ok(svgtypes::Paint::FuncIRI(iri, fallback)) => {
            out.warnings.push(format!(
                "{}: {name} url(#{iri}) (gradients and patterns) is not supported; {}",
                at(),
                if fallback.is_some() {
                    "using the fallback colour"
                } else if name == "fill" {
                    "filled black"
                } else {
                    "not stroked"
                }
            ));
            let paint = match fallback {
                Some(svgtypes::PaintFallback::Color(c)) => Some(color_of(c).0),
                Some(svgtypes::PaintFallback::None) => None,
                Some(svgtypes::PaintFallback::CurrentColor) => Some(style.color),
                None if name == "fill" => Some([0.0; 3]),
                None => None,
            };
            (paint, None)
        }
        Ok(_) => {
            out.warnings.push(format!(
                "{}: {name} {} is not supported; inherited",
                at(),
                clip(v)
            ));
            (current, None)
        }
        Err(e) => {
            return Err(svg_error(
                path,
                format!("line {line}: {name} {}: {e}", clip(v)),
            ));
        }
    })
}

/// The inherited stroke properties (`stroke-width`, `-linecap`, `-linejoin`, `-miterlimit`,
/// `-dasharray`, `-dashoffset`, `-opacity`, `paint-order`, `vector-effect`). Invalid values are
/// ignored with a warning, as SVG says (an invalid dash array draws solid).
fn stroke_properties(
    node: roxmltree::Node,
    style: &mut Style,
    at: &dyn Fn() -> String,
    line: usize,
    path: &str,
    out: &mut Drawing,
) -> Result<()> {
    let mut warn = |what: String| {
        out.warnings
            .push(format!("{}: {what} is invalid; ignored", at()));
    };
    if let Some(v) = property(node, "stroke-opacity") {
        let a = opacity(v)
            .ok_or_else(|| svg_error(path, format!("line {line}: stroke-opacity: {}", clip(v))))?;
        style.stroke_opacity = a;
    }
    if let Some(v) = property(node, "stroke-width") {
        match v.parse::<svgtypes::Length>() {
            Ok(l) if l.number.is_finite() => {
                // A negative width draws nothing (as resvg).
                style.pen.width = user_length(l, style, Axis::Diagonal).max(0.0);
            }
            _ => warn(format!("stroke-width {}", clip(v))),
        }
    }
    match property(node, "stroke-linecap") {
        Some("butt") => style.pen.cap = Cap::Butt,
        Some("round") => style.pen.cap = Cap::Round,
        Some("square") => style.pen.cap = Cap::Square,
        Some("inherit") | None => {}
        Some(v) => warn(format!("stroke-linecap {}", clip(v))),
    }
    match property(node, "stroke-linejoin") {
        Some("miter" | "miter-clip" | "arcs") => style.pen.join = Join::Miter,
        Some("round") => style.pen.join = Join::Round,
        Some("bevel") => style.pen.join = Join::Bevel,
        Some("inherit") | None => {}
        Some(v) => warn(format!("stroke-linejoin {}", clip(v))),
    }
    if let Some(v) = property(node, "stroke-miterlimit") {
        match v.parse::<svgtypes::Number>() {
            Ok(n) if n.0 >= 1.0 && n.0.is_finite() => style.pen.miter_limit = n.0,
            _ => warn(format!("stroke-miterlimit {}", clip(v))),
        }
    }
    if let Some(v) = property(node, "stroke-dasharray") {
        if v == "none" {
            style.pen.dash.clear();
        } else if v != "inherit" {
            let parsed: std::result::Result<Vec<f64>, _> = v
                .split(|c: char| c == ',' || c.is_whitespace())
                .filter(|t| !t.is_empty())
                .map(|t| {
                    t.parse::<svgtypes::Length>()
                        .map(|l| user_length(l, style, Axis::Diagonal))
                })
                .collect();
            match parsed {
                Ok(d) if d.iter().all(|x| x.is_finite() && *x >= 0.0) => style.pen.dash = d,
                _ => {
                    warn(format!("stroke-dasharray {}", clip(v)));
                    style.pen.dash.clear();
                }
            }
        }
    }
    if let Some(v) = property(node, "stroke-dashoffset") {
        match v.parse::<svgtypes::Length>() {
            Ok(l) if l.number.is_finite() => {
                style.pen.dash_offset = user_length(l, style, Axis::Diagonal)
            }
            _ => warn(format!("stroke-dashoffset {}", clip(v))),
        }
    }
    if let Some(v) = property(node, "paint-order") {
        let tokens: Vec<&str> = v.split_whitespace().collect();
        let pos = |t: &str| tokens.iter().position(|&x| x == t);
        style.stroke_first = match (pos("stroke"), pos("fill")) {
            (Some(s), Some(f)) => s < f,
            (Some(_), None) => true,
            _ => false,
        };
    }
    if let Some(v) = node.attribute("vector-effect") {
        style.non_scaling = v.trim() == "non-scaling-stroke";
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
