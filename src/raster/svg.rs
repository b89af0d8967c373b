//! The SVG front end: `usvg` resolves the document (`use`, `symbol`, CSS, `switch`, units,
//! inheritance, markers, text to glyph outlines, gradient units) into a tree of groups and paths,
//! which becomes a [`Drawing`]: paths with their paints, and [`Group`]s for what SVG composites
//! as a layer (opacity, `clip-path`, `mask`).
//!
//! Before usvg sees the document, `roxmltree` parses it once (DTDs with internal entities are
//! accepted within roxmltree's limits; external entities are refused) and a scan names, once per
//! file with its element and line, what is not drawn (filters, images, patterns) and
//! what is malformed (path data drawn up to its error, transforms ignored).
//!
//! Arcs: usvg turns elliptical arcs, circles, ellipses and rounded corners into cubics with
//! kurbo's arc approximation at an accuracy of 0.1 user units (measured by
//! `tests/raster.rs::usvg_arcs_stay_within_their_stated_deviation`: at most 2.7e-4 × the radius
//! for a whole circle, four cubics). At the default rasterizer tolerance of 0.1 px, circles of
//! radius under about 370 px on the output stay within it; bigger ones carry usvg's deviation.

use super::blend::BlendMode;
use super::outline::{clip, svg_error, Drawing, FillPath, FillRule, Group, Mask, MaskKind, Pen};
use super::outline::{Paint, Stroke};
use super::paint::{Gradient, GradientKind, GradientStop, Spread};
use crate::error::Result;
use crate::stroke::{Cap, Join, StrokeStyle};
use crate::Curve;
use glam::{DAffine2, DVec2};
use std::sync::{Arc, OnceLock};
use usvg::tiny_skia_path::PathSegment;

/// Deepest element nesting accepted: deeper documents are refused with an error rather than
/// recursing without bound (10 000 nested groups overflowed the stack).
pub const MAX_DEPTH: usize = 256;

/// Parses SVG documents with one font database (system fonts, plus any font data added), so
/// that many files share it. [`parse_svg`] uses a shared one with the system fonts.
pub struct SvgLoader {
    options: usvg::Options<'static>,
}

impl std::fmt::Debug for SvgLoader {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SvgLoader")
            .field("fonts", &self.options.fontdb.len())
            .finish()
    }
}

impl Default for SvgLoader {
    fn default() -> Self {
        Self::new()
    }
}

impl SvgLoader {
    /// A loader with the system's fonts. Images are not loaded (they are not drawn).
    pub fn new() -> Self {
        let mut db = usvg::fontdb::Database::new();
        db.load_system_fonts();
        let mut options = usvg::Options {
            image_href_resolver: usvg::ImageHrefResolver {
                resolve_data: Box::new(|_, _, _| None),
                resolve_string: Box::new(|_, _| None),
            },
            ..Default::default()
        };
        options.fontdb = Arc::new(db);
        let mut loader = SvgLoader { options };
        loader.choose_generic_families();
        loader
    }

    /// Add the fonts in `data` (TrueType, OpenType or a collection) for `<text>`.
    pub fn add_font_data(&mut self, data: Vec<u8>) {
        Arc::make_mut(&mut self.options.fontdb).load_font_data(data);
        self.choose_generic_families();
    }

    /// The usvg options this loader parses with: its font database, generic families and default
    /// family (and images left unloaded), so that a usvg-based renderer (resvg, a comparison)
    /// draws the same documents with the same fonts.
    pub fn usvg_options(&self) -> &usvg::Options<'static> {
        &self.options
    }

    /// How many font faces `<text>` can use.
    pub fn font_count(&self) -> usize {
        self.options.fontdb.len()
    }

    /// Point the generic families (`serif`, `sans-serif`, `monospace`) and the default family at
    /// faces that exist, so that text without a known family still draws.
    fn choose_generic_families(&mut self) {
        let db = Arc::make_mut(&mut self.options.fontdb);
        let families: Vec<String> = db
            .faces()
            .filter_map(|f| f.families.first().map(|(name, _)| name.clone()))
            .collect();
        let pick = |wanted: &[&str]| {
            wanted
                .iter()
                .find_map(|w| families.iter().find(|f| f.contains(w)))
                .or(families.first())
                .cloned()
        };
        if let Some(serif) = pick(&["Times", "Termes", "DejaVu Serif", "Liberation Serif"]) {
            db.set_serif_family(serif.clone());
            self.options.font_family = serif;
        }
        if let Some(sans) = pick(&["Arial", "Heros", "DejaVu Sans", "Ubuntu", "Liberation Sans"]) {
            db.set_sans_serif_family(sans);
        }
        if let Some(mono) = pick(&["Courier", "Cursor", "DejaVu Sans Mono", "Hack"]) {
            db.set_monospace_family(mono);
        }
    }

    /// Parse an SVG document. `path` names it in errors and warnings.
    pub fn load(&self, text: &str, path: &str) -> Result<Drawing> {
        let (tree, lines, warnings) = self.parse(text, path)?;
        let budget = std::cell::Cell::new(MAX_PATHS);
        convert(&tree, path, &lines, &budget, warnings, None)
    }

    /// Parse an SVG document and hand its drawing on in parts as it is converted, so that the
    /// whole drawing never exists at once (the CPU backend paints each part and drops it; memory
    /// is then the usvg tree's and one part's). `size` gets the canvas width and height first
    /// and makes the state that every `part` then gets, in painting order: each a [`Drawing`]
    /// of whole top-level paths and groups (a group that is a layer arrives in one part with
    /// everything in it), with the canvas size and no warnings. Returns the state and the
    /// document's warnings. The parts painted in order over one canvas give the picture of
    /// [`SvgLoader::load`]'s drawing.
    pub fn load_streaming<T>(
        &self,
        text: &str,
        path: &str,
        size: impl FnOnce(f64, f64) -> Result<T>,
        mut part: impl FnMut(&mut T, Drawing) -> Result<()>,
    ) -> Result<(T, Vec<String>)> {
        let (tree, lines, warnings) = self.parse(text, path)?;
        let s = tree.size();
        let mut state = size(f64::from(s.width()), f64::from(s.height()))?;
        let mut sink = |d: Drawing| part(&mut state, d);
        let budget = std::cell::Cell::new(MAX_PATHS);
        let last = convert(&tree, path, &lines, &budget, warnings, Some(&mut sink))?;
        Ok((state, last.warnings))
    }

    /// The usvg tree of a document, where its elements stood ([`Lines`]), and the warnings of
    /// [`scan`]; the XML is freed before the tree is returned.
    fn parse(&self, text: &str, path: &str) -> Result<(usvg::Tree, Lines, Vec<String>)> {
        let xml = roxmltree::ParsingOptions {
            allow_dtd: true,
            ..Default::default()
        };
        let doc =
            roxmltree::Document::parse_with_options(text, xml).map_err(|e| svg_error(path, e))?;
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
        let source = Source::new(path, text);
        let warnings = scan(&doc, &source)?;
        let lines = Lines {
            by_id: doc
                .descendants()
                .filter_map(|n| {
                    Some((n.attribute("id")?.to_string(), source.line(n.range().start)))
                })
                .collect(),
            dashes: doc
                .descendants()
                .filter(|n| n.is_element())
                .filter_map(|n| {
                    let pattern = dash_pattern(n)?;
                    Some((
                        source.line(n.range().start),
                        n.tag_name().name().to_string(),
                        pattern,
                    ))
                })
                .collect(),
        };
        let tree = usvg::Tree::from_xmltree(&doc, &self.options).map_err(|e| match e {
            usvg::Error::InvalidSize => svg_error(
                path,
                "the SVG has no valid size: width, height and viewBox are missing, zero or negative",
            ),
            e => svg_error(path, e),
        })?;
        Ok((tree, lines, warnings))
    }
}

/// The drawing of the tree (with `sink`, what is left after the last part: no paths, the
/// warnings).
fn convert<'a>(
    tree: &usvg::Tree,
    path: &'a str,
    lines: &'a Lines,
    budget: &'a std::cell::Cell<usize>,
    warnings: Vec<String>,
    sink: Option<Sink<'a>>,
) -> Result<Drawing> {
    let size = tree.size();
    let mut c = Converter {
        budget,
        path,
        lines,
        drawing: Drawing {
            width: f64::from(size.width()),
            height: f64::from(size.height()),
            warnings,
            ..Default::default()
        },
        warned: Vec::new(),
        clip: false,
        count: 0,
        layers_open: 0,
        sink,
        pending: 0,
    };
    c.group_children(tree.root(), DAffine2::IDENTITY)?;
    c.flush(true)?;
    Ok(c.drawing)
}

/// Parse an SVG document with the system's fonts (one [`SvgLoader`] shared by every call).
/// `path` names it in errors and warnings.
pub fn parse_svg(text: &str, path: &str) -> Result<Drawing> {
    static LOADER: OnceLock<SvgLoader> = OnceLock::new();
    LOADER.get_or_init(SvgLoader::new).load(text, path)
}

/// Where the elements usvg resolves stood in the document.
struct Lines {
    /// The line of each element with an `id`.
    by_id: std::collections::HashMap<String, usize>,
    /// Each element that sets a `stroke-dasharray` of plain numbers (attribute or `style`): its
    /// line, its name and the pattern as usvg keeps it (an odd list repeated), to name the
    /// element behind a stroke without an id.
    dashes: Vec<(usize, String, Vec<f64>)>,
}

/// The `stroke-dasharray` an element sets, in plain numbers (user units), an odd list repeated
/// as usvg repeats it; `None` where it sets none, or one with other units, `none` or an error.
fn dash_pattern(node: roxmltree::Node) -> Option<Vec<f64>> {
    let from_style = || {
        node.attribute("style")?.split(';').find_map(|decl| {
            let (key, value) = decl.split_once(':')?;
            (key.trim() == "stroke-dasharray").then_some(value)
        })
    };
    let text = from_style().or_else(|| node.attribute("stroke-dasharray"))?;
    let mut pattern = Vec::new();
    for length in svgtypes::LengthListParser::from(text) {
        let length = length.ok()?;
        if !matches!(
            length.unit,
            svgtypes::LengthUnit::None | svgtypes::LengthUnit::Px
        ) {
            return None;
        }
        pattern.push(length.number);
    }
    if pattern.is_empty() {
        return None;
    }
    if pattern.len() % 2 == 1 {
        pattern.extend_from_within(..);
    }
    Some(pattern)
}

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

    /// `file:line: <name>` of an element.
    fn at(&self, node: roxmltree::Node) -> String {
        format!(
            "{}:{}: <{}>",
            self.path,
            self.line(node.range().start),
            node.tag_name().name()
        )
    }
}

/// The document checked before usvg resolves it: nesting depth (an error naming the line), and
/// one warning per kind of thing that is not drawn or is malformed, naming its first element.
fn scan(doc: &roxmltree::Document, source: &Source) -> Result<Vec<String>> {
    let mut warnings = Vec::new();
    let mut seen: Vec<&str> = Vec::new();
    let mut warn = |kind: &'static str, message: String| {
        if !seen.contains(&kind) {
            seen.push(kind);
            warnings.push(message);
        }
    };
    // Depth first with an explicit stack: (node, depth).
    let mut stack = vec![(doc.root_element(), 0usize)];
    while let Some((node, depth)) = stack.pop() {
        if depth > MAX_DEPTH {
            return Err(svg_error(
                source.path,
                format!(
                    "line {}: <{}> is nested deeper than {MAX_DEPTH} elements",
                    source.line(node.range().start),
                    node.tag_name().name()
                ),
            ));
        }
        let name = node.tag_name().name();
        match name {
            "image" => warn(
                "image",
                format!("{}: images are not drawn", source.at(node)),
            ),
            "foreignObject" => warn(
                "foreignObject",
                format!("{}: foreign objects are not drawn", source.at(node)),
            ),
            _ => {}
        }
        let style = node.attribute("style").unwrap_or("");
        if node.attribute("filter").is_some_and(|v| v.trim() != "none") || style.contains("filter:")
        {
            warn(
                "filter",
                format!("{}: filters are not applied", source.at(node)),
            );
        }
        if let Some(v) = node.attribute("vector-effect") {
            if v.trim() == "non-scaling-stroke" {
                warn(
                    "vector-effect",
                    format!(
                        "{}: vector-effect=\"non-scaling-stroke\" is ignored (the stroke scales)",
                        source.at(node)
                    ),
                );
            }
        }
        if let Some(v) = node.attribute("viewBox") {
            if v.parse::<svgtypes::ViewBox>().is_err() {
                warn(
                    "viewBox",
                    format!(
                        "{}: viewBox {} is invalid or empty; the element is not drawn",
                        source.at(node),
                        clip(v)
                    ),
                );
            }
        }
        if let Some(v) = node.attribute("transform") {
            match v.parse::<svgtypes::Transform>() {
                Err(_) => warn(
                    "transform",
                    format!(
                        "{}: transform {} is invalid; ignored",
                        source.at(node),
                        clip(v)
                    ),
                ),
                Ok(t)
                    if [t.a, t.b, t.c, t.d, t.e, t.f]
                        .iter()
                        .any(|&x| !(x as f32).is_finite()) =>
                {
                    warn(
                        "transform",
                        format!(
                            "{}: transform {} is outside f32; the element is not drawn",
                            source.at(node),
                            clip(v)
                        ),
                    )
                }
                Ok(_) => {}
            }
        }
        for attr in ["fill", "stroke"] {
            if let Some(v) = node.attribute(attr) {
                if svgtypes::Paint::from_str(v).is_err() {
                    let instead = if attr == "fill" { "black" } else { "none" };
                    warn(
                        "paint",
                        format!(
                            "{}: {attr} {} is invalid; drawn as {instead}",
                            source.at(node),
                            clip(v)
                        ),
                    );
                }
            }
        }
        if name == "path" {
            if let Some(d) = node.attribute("d") {
                if let Some(Err(e)) = svgtypes::PathParser::from(d).find(|s| s.is_err()) {
                    warn(
                        "path data",
                        format!("{}: path data drawn up to its error: {e}", source.at(node)),
                    );
                }
            }
        }
        for child in node
            .children()
            .filter(|c| c.is_element())
            .collect::<Vec<_>>()
            .into_iter()
            .rev()
        {
            stack.push((child, depth + 1));
        }
    }
    Ok(warnings)
}

/// Walks the usvg tree into a drawing.
struct Converter<'a> {
    path: &'a str,
    /// Where elements stood, to name them in warnings and errors (usvg keeps the ids, not
    /// where they stood).
    lines: &'a Lines,
    drawing: Drawing,
    /// Kinds of things warned about once.
    warned: Vec<&'static str>,
    /// Inside a clip path: shapes are painted opaque, strokes and paints ignored.
    clip: bool,
    /// Paths seen, for naming those without an id.
    count: usize,
    /// Paths the whole document may still produce (shared with the nested converters).
    budget: &'a std::cell::Cell<usize>,
    /// Groups and patterns being converted that become layers: while any is open, their paths
    /// stay (a layer is painted as a whole).
    layers_open: usize,
    /// Where finished top-level paths go as they are made ([`SvgLoader::load_streaming`]);
    /// `None` keeps them all in `drawing`.
    sink: Option<Sink<'a>>,
    /// Segments in `drawing.paths` (centrelines' included), for handing parts on by size.
    pending: usize,
}

/// Where [`Converter`] hands finished parts.
type Sink<'a> = &'a mut (dyn FnMut(Drawing) -> Result<()> + 'a);

/// Paths, and segments, handed on at a time by [`SvgLoader::load_streaming`] (whichever comes
/// first: a `<text>` may be one path of thousands of glyphs).
const CHUNK: usize = 256;
const CHUNK_SEGMENTS: usize = 4096;

/// Most paths one document may expand to (`use`, markers, text and pattern tiles included),
/// checked as they are made: nested patterns multiply their tiles.
pub const MAX_PATHS: usize = 1_000_000;

/// A usvg transform as an f64 affine map.
fn affine(t: usvg::Transform) -> DAffine2 {
    let f = |v: f32| f64::from(v);
    DAffine2::from_cols(
        DVec2::new(f(t.sx), f(t.ky)),
        DVec2::new(f(t.kx), f(t.sy)),
        DVec2::new(f(t.tx), f(t.ty)),
    )
}

impl Converter<'_> {
    fn warn_once(&mut self, kind: &'static str, message: String) {
        if !self.warned.contains(&kind) {
            self.warned.push(kind);
            self.drawing.warnings.push(message);
        }
    }

    /// A path without an id named by the elements that set its dash pattern `d` (the same
    /// numbers, as usvg keeps them in f32): the first one's line and name, and how many others
    /// set it; `None` where no element does.
    fn dash_source(&self, d: &[f32]) -> Option<String> {
        let same = |p: &[f64]| {
            p.len() == d.len()
                && p.iter().zip(d).all(|(&a, &b)| {
                    (a - f64::from(b)).abs() <= 1e-6 * a.abs().max(f64::from(b).abs()).max(1e-30)
                })
        };
        let mut matching = self.lines.dashes.iter().filter(|(_, _, p)| same(p));
        let (line, name, _) = matching.next()?;
        let others = matching.count();
        Some(match others {
            0 => format!("{}:{line}: <{name}>", self.path),
            n => format!(
                "{}:{line}: <{name}> (or one of {n} other elements with the same stroke-dasharray)",
                self.path
            ),
        })
    }

    /// `file:line: kind "id"` of the element with `id` (without the line where none has it).
    fn named(&self, kind: &str, id: &str) -> String {
        match self.lines.by_id.get(id) {
            Some(line) => format!("{}:{line}: {kind} {id:?}", self.path),
            None => format!("{}: {kind} {id:?}", self.path),
        }
    }

    /// A converter for a mask's or clip path's drawing on the same canvas.
    fn nested(&self, clip: bool) -> Converter<'_> {
        Converter {
            budget: self.budget,
            path: self.path,
            lines: self.lines,
            drawing: Drawing {
                width: self.drawing.width,
                height: self.drawing.height,
                ..Default::default()
            },
            warned: Vec::new(),
            clip,
            count: 0,
            layers_open: 0,
            sink: None,
            pending: 0,
        }
    }

    /// Hand the finished paths (and the groups among them) to the sink, when there is one, no
    /// layer is open and there are enough of them (or any, with `force`).
    fn flush(&mut self, force: bool) -> Result<()> {
        let Some(sink) = &mut self.sink else {
            return Ok(());
        };
        let n = self.drawing.paths.len();
        if self.layers_open > 0 || n == 0 || (n < CHUNK && self.pending < CHUNK_SEGMENTS && !force)
        {
            return Ok(());
        }
        self.pending = 0;
        let chunk = Drawing {
            width: self.drawing.width,
            height: self.drawing.height,
            paths: std::mem::take(&mut self.drawing.paths),
            groups: std::mem::take(&mut self.drawing.groups),
            warnings: Vec::new(),
        };
        sink(chunk)
    }

    fn group_children(&mut self, group: &usvg::Group, m: DAffine2) -> Result<()> {
        for node in group.children() {
            match node {
                usvg::Node::Group(g) => self.group(g, m)?,
                usvg::Node::Path(p) => self.path(p, m)?,
                usvg::Node::Text(t) => self.group(t.flattened(), m)?,
                usvg::Node::Image(_) => {}
            }
        }
        Ok(())
    }

    /// A group: its children, in a layer when SVG composites it as one.
    fn group(&mut self, g: &usvg::Group, parent: DAffine2) -> Result<()> {
        let m = parent * affine(g.transform());
        let opacity = if self.clip {
            1.0
        } else {
            f64::from(g.opacity().get())
        };
        let blend = if self.clip {
            BlendMode::Normal
        } else {
            blend_mode(g.blend_mode())
        };
        // `isolation: isolate` (and any blend mode) makes the group a layer of its own, so that
        // what blends inside it blends with its layer only.
        let isolated = !self.clip && g.isolate();
        let masked = g.clip_path().is_some() || (!self.clip && g.mask().is_some());
        let layer = opacity < 1.0 || masked || blend != BlendMode::Normal || isolated;
        self.layers_open += usize::from(layer);
        let start = self.drawing.paths.len();
        self.group_children(g, m)?;
        let mut masks = Vec::new();
        let mut clip = g.clip_path();
        while let Some(c) = clip {
            masks.push(self.clip_mask(c, m)?);
            clip = c.clip_path();
        }
        if !self.clip {
            let mut mask = g.mask();
            while let Some(k) = mask {
                masks.push(self.mask(k, m)?);
                mask = k.mask();
            }
        }
        if layer {
            let id = g.id();
            self.drawing.groups.push(Group {
                paths: start..self.drawing.paths.len(),
                opacity,
                masks,
                blend,
                source: if id.is_empty() {
                    format!("{}: a group", self.path)
                } else {
                    self.named("group", id)
                },
            });
            self.layers_open -= 1;
        }
        self.flush(false)
    }

    /// A clip path as an alpha mask of its shapes, painted opaque with their clip rules, in the
    /// user space of the element it clips (`m`) after its own transform.
    fn clip_mask(&self, c: &usvg::ClipPath, m: DAffine2) -> Result<Mask> {
        let mut inner = self.nested(true);
        inner.group_children(c.root(), m * affine(c.transform()))?;
        Ok(Mask {
            kind: MaskKind::Alpha,
            content: inner.drawing,
        })
    }

    /// A mask: its content restricted to its rectangle (an alpha mask of the rectangle on a
    /// group of everything in it).
    fn mask(&self, k: &usvg::Mask, m: DAffine2) -> Result<Mask> {
        let mut inner = self.nested(false);
        inner.group_children(k.root(), m)?;
        let r = k.rect();
        let source = self.named("mask", k.id());
        let lo = DVec2::new(f64::from(r.left()), f64::from(r.top()));
        let hi = DVec2::new(f64::from(r.right()), f64::from(r.bottom()));
        let n = inner.drawing.paths.len();
        inner.drawing.groups.push(Group {
            paths: 0..n,
            opacity: 1.0,
            masks: vec![self.rect_mask(m, lo, hi, &source)?],
            blend: BlendMode::Normal,
            source,
        });
        Ok(Mask {
            kind: match k.kind() {
                usvg::MaskType::Luminance => MaskKind::Luminance,
                usvg::MaskType::Alpha => MaskKind::Alpha,
            },
            content: inner.drawing,
        })
    }

    /// An alpha mask of the rectangle `lo`..`hi` in user space `m`.
    fn rect_mask(&self, m: DAffine2, lo: DVec2, hi: DVec2, source: &str) -> Result<Mask> {
        let mut rect = self.nested(true);
        let mut pen = Pen::new(m);
        pen.move_to(lo)?;
        pen.line_to(DVec2::new(hi.x, lo.y))?;
        pen.line_to(hi)?;
        pen.line_to(DVec2::new(lo.x, hi.y))?;
        pen.close()?;
        let (contours, _) = pen.finish()?;
        rect.drawing.paths.push(FillPath {
            contours,
            paint: Paint::Solid([0.0, 0.0, 0.0, 1.0]),
            rule: FillRule::NonZero,
            source: source.to_string(),
            stroke: None,
        });
        Ok(Mask {
            kind: MaskKind::Alpha,
            content: rect.drawing,
        })
    }

    /// A pattern paint on `shape` (painted opaque: it becomes the alpha mask of the tiles), as
    /// geometry: the pattern's content drawn once per tile that meets `bounds` (the shape's box in
    /// drawing coordinates), each tile clipped to its rectangle when the content overflows it,
    /// all in one group masked by the shape, with the paint's opacity. `m` is the user space of
    /// the element painted.
    fn pattern(
        &mut self,
        pattern: &usvg::Pattern,
        opacity: f64,
        shape: FillPath,
        bounds: (DVec2, DVec2),
        m: DAffine2,
    ) -> Result<()> {
        let r = pattern.rect();
        let (x, y) = (f64::from(r.x()), f64::from(r.y()));
        let (w, h) = (f64::from(r.width()), f64::from(r.height()));
        let space = m * affine(pattern.transform());
        let det = space.matrix2.determinant();
        let Some(content) = pattern.root().stroke_bounding_box() else {
            return Ok(());
        };
        if !(det.is_finite() && det != 0.0 && w > 0.0 && h > 0.0) {
            return Ok(());
        }
        // The tiles that meet the shape's box, in pattern space.
        let inv = space.inverse();
        let (lo, hi) = bounds;
        if !(lo.is_finite() && hi.is_finite()) {
            return Ok(());
        }
        let corners = [lo, DVec2::new(hi.x, lo.y), hi, DVec2::new(lo.x, hi.y)]
            .map(|c| inv.transform_point2(c));
        let qlo = corners.iter().fold(DVec2::INFINITY, |a, &c| a.min(c));
        let qhi = corners.iter().fold(DVec2::NEG_INFINITY, |a, &c| a.max(c));
        let (i0, i1) = (((qlo.x - x) / w).floor(), ((qhi.x - x) / w).ceil());
        let (j0, j1) = (((qlo.y - y) / h).floor(), ((qhi.y - y) / h).ceil());
        let tiles = (i1 - i0) * (j1 - j0);
        if !(tiles.is_finite() && tiles <= MAX_PATTERN_TILES as f64) {
            self.warn_once(
                "pattern tiles",
                format!(
                    "{}: a pattern needs {} tiles (at most {MAX_PATTERN_TILES} are drawn); left unpainted",
                    shape.source,
                    crate::error::Num(tiles)
                ),
            );
            return Ok(());
        }
        let eps = 1e-4 * w.max(h);
        let overflows = f64::from(content.left()) < -eps
            || f64::from(content.top()) < -eps
            || f64::from(content.right()) > w + eps
            || f64::from(content.bottom()) > h + eps;
        let source = self.named("pattern", pattern.id());
        self.layers_open += 1;
        let start = self.drawing.paths.len();
        for j in (j0 as i64)..(j1 as i64) {
            for i in (i0 as i64)..(i1 as i64) {
                let origin = DVec2::new(x + i as f64 * w, y + j as f64 * h);
                let tile = space * DAffine2::from_translation(origin);
                let first = self.drawing.paths.len();
                self.group_children(pattern.root(), tile)?;
                if overflows && self.drawing.paths.len() > first {
                    let clip = self.rect_mask(tile, DVec2::ZERO, DVec2::new(w, h), &source)?;
                    self.drawing.groups.push(Group {
                        paths: first..self.drawing.paths.len(),
                        opacity: 1.0,
                        masks: vec![clip],
                        blend: BlendMode::Normal,
                        source: source.clone(),
                    });
                }
            }
        }
        let mut mask = self.nested(true);
        mask.drawing.paths.push(shape);
        self.drawing.groups.push(Group {
            paths: start..self.drawing.paths.len(),
            opacity,
            masks: vec![Mask {
                kind: MaskKind::Alpha,
                content: mask.drawing,
            }],
            blend: BlendMode::Normal,
            source,
        });
        self.layers_open -= 1;
        Ok(())
    }

    /// A usvg paint with an opacity, in the user space `m` (`None` for a pattern).
    fn paint(&mut self, paint: &usvg::Paint, opacity: f32, m: DAffine2) -> Option<Paint> {
        let opacity = f64::from(opacity);
        let stops = |g: &usvg::BaseGradient| -> Vec<GradientStop> {
            g.stops()
                .iter()
                .map(|s| {
                    let c = s.color();
                    GradientStop {
                        offset: f64::from(s.offset().get()),
                        color: [
                            f64::from(c.red) / 255.0,
                            f64::from(c.green) / 255.0,
                            f64::from(c.blue) / 255.0,
                            f64::from(s.opacity().get()) * opacity,
                        ],
                    }
                })
                .collect()
        };
        let spread = |g: &usvg::BaseGradient| match g.spread_method() {
            usvg::SpreadMethod::Pad => Spread::Pad,
            usvg::SpreadMethod::Reflect => Spread::Reflect,
            usvg::SpreadMethod::Repeat => Spread::Repeat,
        };
        let f = |v: f32| f64::from(v);
        Some(match paint {
            usvg::Paint::Color(c) => Paint::Solid([
                f(c.red.into()) / 255.0,
                f(c.green.into()) / 255.0,
                f(c.blue.into()) / 255.0,
                opacity,
            ]),
            usvg::Paint::LinearGradient(g) => Paint::Gradient(Box::new(Gradient {
                kind: GradientKind::Linear {
                    start: DVec2::new(f(g.x1()), f(g.y1())),
                    end: DVec2::new(f(g.x2()), f(g.y2())),
                },
                transform: m * affine(g.transform()),
                spread: spread(g),
                stops: stops(g),
            })),
            usvg::Paint::RadialGradient(g) => Paint::Gradient(Box::new(Gradient {
                kind: GradientKind::Radial {
                    center: DVec2::new(f(g.cx()), f(g.cy())),
                    radius: f(g.r().get()),
                    focus: DVec2::new(f(g.fx()), f(g.fy())),
                    focal_radius: f(g.fr().get()),
                },
                transform: m * affine(g.transform()),
                spread: spread(g),
                stops: stops(g),
            })),
            usvg::Paint::Pattern(_) => return None,
        })
    }

    fn path(&mut self, p: &usvg::Path, m: DAffine2) -> Result<()> {
        self.count += 1;
        match self.budget.get().checked_sub(1) {
            Some(left) => self.budget.set(left),
            None => {
                return Err(svg_error(
                    self.path,
                    format!("the document expands to more than {MAX_PATHS} paths (use, markers, text or pattern tiles)"),
                ))
            }
        }
        if !p.is_visible() {
            return Ok(());
        }
        let source = if p.id().is_empty() {
            format!("{}: path {}", self.path, self.count)
        } else {
            self.named("path", p.id())
        };
        let mut pen = Pen::new(m);
        for s in p.data().segments() {
            let v = |q: usvg::tiny_skia_path::Point| DVec2::new(f64::from(q.x), f64::from(q.y));
            match s {
                PathSegment::MoveTo(q) => pen.move_to(v(q))?,
                PathSegment::LineTo(q) => pen.line_to(v(q))?,
                PathSegment::QuadTo(c, q) => pen.quad_to(v(c), v(q))?,
                PathSegment::CubicTo(c1, c2, q) => pen.cubic_to(v(c1), v(c2), v(q))?,
                PathSegment::Close => pen.close()?,
            }
        }
        let (contours, subpaths) = pen.finish()?;
        let black = Paint::Solid([0.0, 0.0, 0.0, 1.0]);
        // (what to paint, and the pattern that paints it instead of its own paint).
        type Item<'p> = (FillPath, Option<(&'p usvg::Pattern, f64)>);
        let fill: Option<Item> = p.fill().and_then(|f| {
            let rule = match f.rule() {
                usvg::FillRule::NonZero => FillRule::NonZero,
                usvg::FillRule::EvenOdd => FillRule::EvenOdd,
            };
            let (paint, pattern) = match (self.clip, f.paint()) {
                (true, _) => (Some(black.clone()), None),
                (false, usvg::Paint::Pattern(pat)) => (
                    Some(black.clone()),
                    Some((&**pat, f64::from(f.opacity().get()))),
                ),
                (false, paint) => (self.paint(paint, f.opacity().get(), m), None),
            };
            paint.map(|paint| {
                let path = FillPath {
                    contours,
                    paint,
                    rule,
                    source: source.clone(),
                    stroke: None,
                };
                (path, pattern)
            })
        });
        let stroke: Option<Item> = match (p.stroke(), self.clip) {
            (Some(s), false) => {
                let (paint, pattern) = match s.paint() {
                    usvg::Paint::Pattern(pat) => (
                        Some(black.clone()),
                        Some((&**pat, f64::from(s.opacity().get()))),
                    ),
                    paint => (self.paint(paint, s.opacity().get(), m), None),
                };
                paint.map(|paint| {
                    let f = |v: f32| f64::from(v);
                    let mut style = StrokeStyle::width(f(s.width().get()))
                        .join(match s.linejoin() {
                            usvg::LineJoin::Round => Join::Round,
                            usvg::LineJoin::Bevel => Join::Bevel,
                            _ => Join::Miter,
                        })
                        .miter_limit(f(s.miterlimit().get()).max(1.0))
                        .cap(match s.linecap() {
                            usvg::LineCap::Butt => Cap::Butt,
                            usvg::LineCap::Round => Cap::Round,
                            usvg::LineCap::Square => Cap::Square,
                        });
                    if let Some(d) = s.dasharray() {
                        let d: Vec<f64> = d.iter().map(|&x| f(x)).collect();
                        style = style.dash(&d, f(s.dashoffset()));
                    }
                    let path = FillPath {
                        contours: Vec::new(),
                        paint,
                        rule: FillRule::NonZero,
                        source: source.clone(),
                        stroke: Some(Stroke {
                            subpaths,
                            style,
                            transform: m,
                        }),
                    };
                    (path, pattern)
                })
            }
            _ => None,
        };
        // A dash pattern too fine to cut within the dash limit: that stroke is left out with a
        // warning (as resvg does), the rest of the file is drawn.
        let stroke = match stroke {
            Some((path, _))
                if path
                    .stroke
                    .as_ref()
                    .is_some_and(|st| crate::stroke::too_many_dashes(&st.subpaths, &st.style)) =>
            {
                let source = match (p.id().is_empty(), p.stroke().and_then(|s| s.dasharray())) {
                    (true, Some(d)) => self.dash_source(d).unwrap_or_else(|| path.source.clone()),
                    _ => path.source.clone(),
                };
                self.warn_once(
                    "dash limit",
                    format!(
                        "{source}: the dash pattern makes more than {} dashes; the stroke is left unpainted",
                        crate::stroke::MAX_DASHES
                    ),
                );
                None
            }
            stroke => stroke,
        };
        let (first, second) = match p.paint_order() {
            usvg::PaintOrder::FillAndStroke => (fill, stroke),
            usvg::PaintOrder::StrokeAndFill => (stroke, fill),
        };
        for (path, pattern) in first.into_iter().chain(second) {
            self.pending += path.contours.iter().map(Vec::len).sum::<usize>()
                + path.stroke.as_ref().map_or(0, |s| {
                    s.subpaths.iter().map(|p| p.segments.len()).sum::<usize>()
                });
            match pattern {
                None => self.drawing.paths.push(path),
                Some((pattern, opacity)) => {
                    let bounds = drawing_bounds(&path, m);
                    self.pattern(pattern, opacity, path, bounds, m)?;
                }
            }
        }
        self.flush(false)
    }
}

/// Most tiles a pattern paint is drawn with.
const MAX_PATTERN_TILES: usize = 10_000;

/// A box around what `path` covers, in drawing coordinates: its control points (for a stroke, its
/// centreline's, grown by the farthest a miter or square cap reaches, then mapped by `m`).
fn drawing_bounds(path: &FillPath, m: DAffine2) -> (DVec2, DVec2) {
    let fold = |pts: &mut dyn Iterator<Item = DVec2>| {
        pts.fold((DVec2::INFINITY, DVec2::NEG_INFINITY), |(lo, hi), q| {
            (lo.min(q), hi.max(q))
        })
    };
    match &path.stroke {
        None => fold(
            &mut path
                .contours
                .iter()
                .flatten()
                .flat_map(|s| s.control_points())
                .map(|q| q.truncate()),
        ),
        Some(s) => {
            let (lo, hi) = fold(&mut s.subpaths.iter().flat_map(|sub| {
                std::iter::once(sub.start).chain(
                    sub.segments
                        .iter()
                        .flat_map(|g| g.control_points())
                        .map(|q| q.truncate()),
                )
            }));
            let grow = DVec2::splat(0.5 * s.style.width * s.style.miter_limit.max(2.0));
            let (lo, hi) = (lo - grow, hi + grow);
            fold(
                &mut [lo, DVec2::new(hi.x, lo.y), hi, DVec2::new(lo.x, hi.y)]
                    .into_iter()
                    .map(|c| m.transform_point2(c)),
            )
        }
    }
}

/// The crate's blend mode for usvg's.
fn blend_mode(m: usvg::BlendMode) -> BlendMode {
    use usvg::BlendMode as U;
    match m {
        U::Normal => BlendMode::Normal,
        U::Multiply => BlendMode::Multiply,
        U::Screen => BlendMode::Screen,
        U::Overlay => BlendMode::Overlay,
        U::Darken => BlendMode::Darken,
        U::Lighten => BlendMode::Lighten,
        U::ColorDodge => BlendMode::ColorDodge,
        U::ColorBurn => BlendMode::ColorBurn,
        U::HardLight => BlendMode::HardLight,
        U::SoftLight => BlendMode::SoftLight,
        U::Difference => BlendMode::Difference,
        U::Exclusion => BlendMode::Exclusion,
        U::Hue => BlendMode::Hue,
        U::Saturation => BlendMode::Saturation,
        U::Color => BlendMode::Color,
        U::Luminosity => BlendMode::Luminosity,
        U::PlusLighter => BlendMode::PlusLighter,
    }
}
