//! The CPU rasterizer: the f64 reference tessellates, and exact-area coverage (see
//! `coverage.rs`) anti-aliases, band by band within each path's bounding box. Groups and masks
//! are composited through layers the size of what they can paint, not of the canvas.

use super::blend::{composite_blend, BlendMode};
use super::coverage::Accumulator;
use super::outline::{path_error, Event};
use super::{
    background, flatten_options, premultiplied, Drawing, FillPath, FillRule, MaskKind, Paint,
    RasterOptions,
};
use crate::cpu::curve::Curve;
use crate::error::Result;
use crate::tolerance::flatten_cpu;
use glam::DVec2;
use std::borrow::Cow;

/// Rows rasterized at a time: the accumulation cells of one band of a path's box are all the
/// memory a path takes beyond its lines.
const BAND: usize = 16;

/// Rasterize on the CPU from the f64 reference (the `--backend cpu` path). `drawing` is in
/// pixels (see [`fit`](super::fit)). Coverage is the exact area of each pixel inside the path
/// (`samples_per_pixel` is for the GPU's multisampling; gradients are evaluated at pixel
/// centres). Groups are composited through layers: each is painted on a transparent layer the
/// size of its paths' box (within its masks' and its parent's), multiplied by its masks (each
/// rendered on a layer of the same box), then painted over the layer below with its opacity.
pub fn raster_cpu(drawing: &Drawing, options: &RasterOptions) -> Result<image::RgbaImage> {
    options.validate()?;
    let raster = Cpu {
        flatten: flatten_options(options),
        tolerance: options.tolerance,
    };
    let (w, h) = (options.width as usize, options.height as usize);
    let mut target = Layer {
        rect: Rect {
            x0: 0,
            y0: 0,
            x1: w,
            y1: h,
        },
        px: vec![to_u8(background(options)); w * h],
    };
    raster.paint(drawing, &mut target)?;
    Ok(straight_image(options.width, options.height, target.px))
}

/// The CPU rasterizer's settings for one image.
struct Cpu {
    flatten: crate::tolerance::FlattenOptions,
    tolerance: f64,
}

/// A box of pixels, half-open: columns `x0..x1`, rows `y0..y1`.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Rect {
    x0: usize,
    y0: usize,
    x1: usize,
    y1: usize,
}

impl Rect {
    /// The pixels that the box from `lo` to `hi` (drawing coordinates) touches, within `self`.
    fn clip(&self, lo: DVec2, hi: DVec2) -> Rect {
        let at = |v: f64, a: usize, b: usize| {
            if v.is_nan() {
                a
            } else {
                (v.max(a as f64).min(b as f64)) as usize
            }
        };
        let x0 = at(lo.x.floor(), self.x0, self.x1);
        let y0 = at(lo.y.floor(), self.y0, self.y1);
        Rect {
            x0,
            y0,
            x1: at(hi.x.ceil(), x0, self.x1),
            y1: at(hi.y.ceil(), y0, self.y1),
        }
    }

    fn width(&self) -> usize {
        self.x1 - self.x0
    }

    fn is_empty(&self) -> bool {
        self.x0 >= self.x1 || self.y0 >= self.y1
    }
}

/// Premultiplied RGBA8 pixels of a box, row by row: the precision of resvg's pixmaps and of the
/// GPU backend's render targets, at a quarter of f32's memory.
struct Layer {
    rect: Rect,
    px: Vec<[u8; 4]>,
}

impl Layer {
    /// A transparent layer over `rect`.
    fn transparent(rect: Rect) -> Self {
        let n = if rect.is_empty() {
            0
        } else {
            rect.width() * (rect.y1 - rect.y0)
        };
        Layer {
            rect,
            px: vec![[0; 4]; n],
        }
    }

    /// The pixels of row `y` from column `x0` to `x1` (within the layer's box).
    fn row(&mut self, y: usize, x0: usize, x1: usize) -> &mut [[u8; 4]] {
        let r = self.rect;
        let start = (y - r.y0) * r.width();
        &mut self.px[start + x0 - r.x0..start + x1 - r.x0]
    }
}

/// The box of a path's control points (which holds its curves) or of its stroke, or `None` when
/// it has none.
fn path_box(path: &FillPath) -> Option<(DVec2, DVec2)> {
    if let Some(s) = &path.stroke {
        return s.bounds();
    }
    let mut lo = DVec2::splat(f64::INFINITY);
    let mut hi = DVec2::splat(f64::NEG_INFINITY);
    for s in path.contours.iter().flatten() {
        for p in s.control_points() {
            lo = lo.min(p.truncate());
            hi = hi.max(p.truncate());
        }
    }
    (lo.x <= hi.x && lo.y <= hi.y).then_some((lo, hi))
}

/// The box of everything a drawing paints (its masks only take away).
fn drawing_box(drawing: &Drawing, paths: std::ops::Range<usize>) -> Option<(DVec2, DVec2)> {
    drawing.paths[paths]
        .iter()
        .filter_map(path_box)
        .reduce(|(a, b), (c, d)| (a.min(c), b.max(d)))
}

impl Cpu {
    /// Paint `drawing` over `target` in order, groups through layers.
    fn paint(&self, drawing: &Drawing, target: &mut Layer) -> Result<()> {
        let mut stack: Vec<Layer> = Vec::new();
        for event in drawing.events()? {
            match event {
                Event::Path(i) => {
                    let dst = stack.last_mut().unwrap_or(&mut *target);
                    self.fill(&drawing.paths[i], dst)?;
                }
                Event::Push(g) => {
                    let parent = stack.last().map_or(target.rect, |l| l.rect);
                    let group = &drawing.groups[g];
                    let mut rect = match drawing_box(drawing, group.paths.clone()) {
                        Some((lo, hi)) => parent.clip(lo, hi),
                        None => Rect { x1: 0, ..parent },
                    };
                    for mask in &group.masks {
                        let all = 0..mask.content.paths.len();
                        rect = match drawing_box(&mask.content, all) {
                            Some((lo, hi)) => rect.clip(lo, hi),
                            None => Rect {
                                x1: rect.x0,
                                ..rect
                            },
                        };
                    }
                    stack.push(Layer::transparent(rect));
                }
                Event::Pop(g) => {
                    let group = &drawing.groups[g];
                    let Some(mut layer) = stack.pop() else {
                        continue;
                    };
                    if layer.rect.is_empty() {
                        continue;
                    }
                    for mask in &group.masks {
                        let mut values = Layer::transparent(layer.rect);
                        self.paint(&mask.content, &mut values)?;
                        for (p, m) in layer.px.iter_mut().zip(&values.px) {
                            let v = mask_value(mask.kind, m.map(|c| f32::from(c) / 255.0));
                            *p = p.map(|c| (f32::from(c) * v + 0.5) as u8);
                        }
                    }
                    let dst = stack.last_mut().unwrap_or(&mut *target);
                    let a = group.opacity.clamp(0.0, 1.0) as f32;
                    let r = layer.rect;
                    for y in r.y0..r.y1 {
                        let src = &layer.px[(y - r.y0) * r.width()..(y - r.y0 + 1) * r.width()];
                        let row = dst.row(y, r.x0, r.x1);
                        if group.blend == BlendMode::Normal {
                            for (d, s) in row.iter_mut().zip(src) {
                                if s[3] == 0 && s[..3] == [0; 3] {
                                    continue;
                                }
                                if s[3] == 255 && a == 1.0 {
                                    *d = *s;
                                    continue;
                                }
                                let keep = 1.0 - f32::from(s[3]) * a / 255.0;
                                *d = std::array::from_fn(|ch| {
                                    to_channel(f32::from(s[ch]) * a + f32::from(d[ch]) * keep)
                                });
                            }
                        } else {
                            let f = |p: [u8; 4]| p.map(|c| f32::from(c) / 255.0);
                            for (d, s) in row.iter_mut().zip(src) {
                                let s = f(*s).map(|c| c * a);
                                *d = to_u8(composite_blend(group.blend, f(*d), s));
                            }
                        }
                    }
                }
            }
        }
        Ok(())
    }

    /// Fill one path over `layer` with its paint, by exact-area coverage, band by band over the
    /// pixels its lines' box shares with the layer.
    fn fill(&self, path: &FillPath, layer: &mut Layer) -> Result<()> {
        if path.paint.is_invisible() || layer.rect.is_empty() {
            return Ok(());
        }
        // Strokes are outlined here, one at a time (never the whole drawing at once), by Skia's
        // hairline rule when thinner than a pixel, and filled by the non-zero rule.
        let mut edges: Vec<(DVec2, DVec2)> = Vec::new();
        let mut paint = Cow::Borrowed(&path.paint);
        let mut rule = path.rule;
        if let Some(stroke) = &path.stroke {
            let mut stroke = Cow::Borrowed(stroke);
            if let Some((width, coverage)) = stroke.hairline() {
                stroke.to_mut().style.width = width;
                paint = Cow::Owned(path.paint.clone().with_opacity(coverage));
            }
            let rings = stroke
                .rings(&self.flatten)
                .map_err(|e| path_error(path, self.tolerance, "f64", e))?;
            for ring in &rings {
                for (i, &a) in ring.iter().enumerate() {
                    edges.push((a, ring[(i + 1) % ring.len()]));
                }
            }
            rule = FillRule::NonZero;
        }
        for contour in &path.contours {
            let tess = flatten_cpu(contour, &self.flatten)
                .map_err(|e| path_error(path, self.tolerance, "f64", e))?
                .tessellation;
            for s in &tess.segments {
                for pair in s.points.windows(2) {
                    edges.push((pair[0].truncate(), pair[1].truncate()));
                }
            }
        }
        if edges.is_empty() {
            return Ok(());
        }
        let (lo, hi) = edges.iter().fold(
            (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY)),
            |(lo, hi), e| (lo.min(e.0).min(e.1), hi.max(e.0).max(e.1)),
        );
        // Left of the box counts (winding from the left), so the box starts at the layer's
        // left edge when the path reaches past it.
        let win = layer.rect.clip(lo, hi);
        if win.is_empty() {
            return Ok(());
        }
        // A solid colour, or a gradient with its inverse transform (found once per path).
        let (solid, gradient) = match &*paint {
            Paint::Solid(c) => (premultiplied(*c), None),
            Paint::Gradient(g) => match g.inverse() {
                Some(inv) => {
                    let pixels = win.width() * (win.y1 - win.y0);
                    ([0.0; 4], Some(Ramp::new(g, inv, pixels)))
                }
                None => return Ok(()),
            },
        };
        // Lines by the bands of rows they reach.
        let bands = (win.y1 - win.y0).div_ceil(BAND);
        let mut by_band: Vec<Vec<u32>> = vec![Vec::new(); bands];
        for (i, e) in edges.iter().enumerate() {
            let (ya, yb) = (e.0.y.min(e.1.y), e.0.y.max(e.1.y));
            if ya == yb || yb <= win.y0 as f64 || ya >= win.y1 as f64 {
                continue;
            }
            let band = |y: f64| ((y - win.y0 as f64).max(0.0) as usize / BAND).min(bands - 1);
            for lines in &mut by_band[band(ya)..=band(yb)] {
                lines.push(i as u32);
            }
        }
        let width = win.width();
        let mut cells = Accumulator::new(width, BAND);
        // The solid colour premultiplied in 0..=255, and whether it is opaque (then full
        // coverage stores it as it is).
        let solid255 = solid.map(|c| c * 255.0);
        let opaque = to_u8(solid);
        let is_opaque = gradient.is_none() && opaque[3] == 255;
        for (b, lines) in by_band.iter().enumerate() {
            if lines.is_empty() {
                continue;
            }
            let top = win.y0 + b * BAND;
            let origin = DVec2::new(win.x0 as f64, top as f64);
            for &i in lines {
                let (a, c) = edges[i as usize];
                cells.line(a - origin, c - origin);
            }
            for r in 0..BAND.min(win.y1 - top) {
                let y = top + r;
                let row = layer.row(y, win.x0, win.x1);
                cells.take_row(r, rule, |x0, x1, c| {
                    if c < 1e-6 {
                        return;
                    }
                    let run = &mut row[x0..x1];
                    match &gradient {
                        None if c > 1.0 - 1e-6 && is_opaque => run.fill(opaque),
                        None => {
                            let src = solid255.map(|v| v * c);
                            let keep = 1.0 - solid[3] * c;
                            for d in run {
                                *d = std::array::from_fn(|ch| {
                                    to_channel(src[ch] + f32::from(d[ch]) * keep)
                                });
                            }
                        }
                        Some(ramp) => {
                            for (x, d) in (win.x0 + x0..).zip(run) {
                                let color = ramp.color(x as f64 + 0.5, y as f64 + 0.5);
                                let keep = 1.0 - color[3] * (c / 255.0);
                                *d = std::array::from_fn(|ch| {
                                    to_channel(color[ch] * c + f32::from(d[ch]) * keep)
                                });
                            }
                        }
                    }
                });
            }
        }
        Ok(())
    }
}

/// Entries of a gradient's colour table.
const RAMP: usize = 1024;

/// A gradient as the CPU paints it, at pixel centres: a linear gradient's offset as an affine
/// function of the pixel (found once per path), a radial one's through
/// [`Gradient::offset_at`]; colours from a table of `RAMP` premultiplied entries (offset i/(RAMP −
/// 1), nearest; built once per path when it covers more pixels than the table has, so that a
/// gradient of 200 000 stops costs its stops once, not per pixel), else from the stops.
struct Ramp<'a> {
    gradient: &'a super::Gradient,
    inverse: glam::DAffine2,
    /// Linear: t(x, y) = a·x + b·y + c.
    linear: Option<[f64; 3]>,
    table: Option<Vec<[f32; 4]>>,
}

impl<'a> Ramp<'a> {
    fn new(gradient: &'a super::Gradient, inverse: glam::DAffine2, pixels: usize) -> Self {
        let linear = match gradient.kind {
            super::GradientKind::Linear { start, end } => {
                let d = end - start;
                let len2 = d.length_squared();
                let k = if len2 > 0.0 { d / len2 } else { DVec2::ZERO };
                let m = inverse.matrix2;
                Some([
                    m.x_axis.dot(k),
                    m.y_axis.dot(k),
                    (inverse.translation - start).dot(k),
                ])
            }
            super::GradientKind::Radial { .. } => None,
        };
        let table = (pixels > RAMP).then(|| {
            (0..RAMP)
                .map(|i| {
                    let t = i as f64 / (RAMP - 1) as f64;
                    premultiplied(gradient.color_of_offset(t)).map(|v| v * 255.0)
                })
                .collect()
        });
        Ramp {
            gradient,
            inverse,
            linear,
            table,
        }
    }

    /// The premultiplied colour (channels in 0..=255) at drawing point (x, y).
    fn color(&self, x: f64, y: f64) -> [f32; 4] {
        let t = match self.linear {
            Some([a, b, c]) => a * x + b * y + c,
            None => match self
                .gradient
                .offset_at(self.inverse.transform_point2(DVec2::new(x, y)))
            {
                Some(t) => t,
                None => return [0.0; 4],
            },
        };
        let t = super::paint::spread(t, self.gradient.spread);
        match &self.table {
            Some(table) => {
                let i = (t * (RAMP - 1) as f64 + 0.5) as usize;
                table[i.min(RAMP - 1)]
            }
            None => premultiplied(self.gradient.color_of_offset(t)).map(|v| v * 255.0),
        }
    }
}

/// A channel in 0..=255 (f32) rounded to the nearest u8 (`as` saturates).
#[inline]
fn to_channel(v: f32) -> u8 {
    (v + 0.5) as u8
}

/// Premultiplied RGBA in [0, 1] as RGBA8.
fn to_u8(c: [f32; 4]) -> [u8; 4] {
    c.map(|v| to_channel(v * 255.0))
}

/// Premultiplied RGBA8 pixels → the straight RGBA8 image (in place).
fn straight_image(width: u32, height: u32, mut px: Vec<[u8; 4]>) -> image::RgbaImage {
    for p in &mut px {
        let a = p[3];
        if a != 255 && a != 0 {
            let k = 255.0 / f32::from(a);
            for c in &mut p[..3] {
                *c = to_channel(f32::from(*c) * k);
            }
        } else if a == 0 {
            *p = [0; 4];
        }
    }
    let raw: Vec<u8> = bytemuck::cast_vec(px);
    image::RgbaImage::from_raw(width, height, raw).expect("width × height pixels")
}

/// A mask's value at a premultiplied pixel: its alpha, or its luminance × alpha (the sRGB
/// coefficients that resvg uses; on premultiplied channels this is luminance × alpha).
pub(crate) fn mask_value(kind: MaskKind, p: [f32; 4]) -> f32 {
    match kind {
        MaskKind::Alpha => p[3],
        MaskKind::Luminance => 0.2125 * p[0] + 0.7154 * p[1] + 0.0721 * p[2],
    }
    .clamp(0.0, 1.0)
}
