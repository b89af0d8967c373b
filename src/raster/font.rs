//! The font front end: `ttf-parser` glyph outlines (TrueType quadratics and CFF cubics), one line
//! laid out left to right with horizontal advances and `kern` pairs.

use super::outline::{svg_error, Drawing, FillPath, FillRule, Pen};
use crate::error::{Error, Result};
use glam::{DAffine2, DVec2};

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
    // Characters the font maps to a glyph (whitespace aside): none means a font that does not
    // cover the text, not a broken one.
    let mut covered = 0usize;
    for ch in text.chars() {
        let id = match face.glyph_index(ch) {
            Some(id) => {
                covered += usize::from(!ch.is_whitespace());
                id
            }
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
        let outlined = face.outline_glyph(id, &mut builder).is_some();
        if let Some(e) = builder.error {
            return Err(svg_error(path, format!("glyph for {ch:?}: {e}")));
        }
        if !outlined && !ch.is_whitespace() {
            drawing.warnings.push(format!(
                "{path}: the glyph for {ch:?} has no outline (empty, or unreadable in this font)"
            ));
        }
        contours.extend(pen.finish()?.0);
        x += f64::from(face.glyph_hor_advance(id).unwrap_or(0)) * scale;
        prev = Some(id);
    }
    if contours.is_empty() && text.chars().any(|c| !c.is_whitespace()) {
        let shown = text.chars().take(40).collect::<String>();
        let why = if covered == 0 {
            "the font has a glyph for none of its characters (and an empty .notdef): use a font that covers them"
        } else {
            "the font's outlines are missing or corrupt"
        };
        return Err(svg_error(
            path,
            format!("none of the glyphs of {shown:?} could be drawn: {why}"),
        ));
    }
    drawing.width = (x + margin).ceil().max(1.0);
    drawing.height = (ascent - descent + 2.0 * margin).ceil().max(1.0);
    if !contours.is_empty() {
        drawing.paths.push(FillPath {
            contours,
            paint: super::Paint::Solid([0.0, 0.0, 0.0, 1.0]),
            rule: FillRule::NonZero,
            source: format!("{path}: {:?}", text.chars().take(40).collect::<String>()),
            stroke: None,
        });
    }
    Ok(drawing)
}
