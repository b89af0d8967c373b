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
use crate::cpu::segment::Segment;
use crate::error::Result;
use crate::tolerance::{flatten_cpu_into, Polylines};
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
    let mut canvas = CpuCanvas::new(options)?;
    canvas.paint(drawing)?;
    Ok(canvas.finish())
}

/// A CPU canvas that drawings are painted onto one after another, as [`raster_cpu`] paints one:
/// painting the parts of [`SvgLoader::load_streaming`](super::SvgLoader::load_streaming) in
/// order gives the image of the whole drawing, and only one part need exist at a time.
pub struct CpuCanvas {
    raster: Cpu,
    width: u32,
    height: u32,
    target: Layer,
}

impl std::fmt::Debug for CpuCanvas {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CpuCanvas")
            .field("width", &self.width)
            .field("height", &self.height)
            .finish()
    }
}

impl CpuCanvas {
    /// A canvas of `options`' size filled with its background (sizes checked first).
    pub fn new(options: &RasterOptions) -> Result<Self> {
        options.validate()?;
        let (w, h) = (options.width as usize, options.height as usize);
        Ok(CpuCanvas {
            raster: Cpu {
                flatten: flatten_options(options),
                tolerance: options.tolerance,
                scratch: std::cell::RefCell::new(Scratch {
                    lines: Polylines::new(),
                    edges: Vec::new(),
                    by_band: Vec::new(),
                    cells: Accumulator::new(0, BAND),
                }),
            },
            width: options.width,
            height: options.height,
            target: Layer {
                rect: Rect {
                    x0: 0,
                    y0: 0,
                    x1: w,
                    y1: h,
                },
                px: vec![to_u8(background(options)); w * h],
            },
        })
    }

    /// Paint `drawing` (in pixels) over what is there.
    pub fn paint(&mut self, drawing: &Drawing) -> Result<()> {
        self.raster.paint(drawing, &mut self.target)
    }

    /// The image, straight RGBA8.
    pub fn finish(self) -> image::RgbaImage {
        straight_image(self.width, self.height, self.target.px)
    }
}

/// The CPU rasterizer's settings for one image, and buffers reused from path to path.
struct Cpu {
    flatten: crate::tolerance::FlattenOptions,
    tolerance: f64,
    scratch: std::cell::RefCell<Scratch>,
}

/// What [`Cpu::fill`] reuses: a run of curves' polylines, a path's lines, its lines by band,
/// the accumulation cells.
struct Scratch {
    lines: Polylines,
    edges: Vec<(DVec2, DVec2)>,
    by_band: Vec<Vec<u32>>,
    cells: Accumulator,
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
                            // Outside the mask, and where the layer is empty or the mask full,
                            // the same bytes without the arithmetic (v = 0, c = 0, v = 1).
                            if *m == [0; 4] {
                                *p = [0; 4];
                                continue;
                            }
                            if *p == [0; 4] {
                                continue;
                            }
                            let v = mask_value(mask.kind, m.map(|c| f32::from(c) / 255.0));
                            if v != 1.0 {
                                *p = p.map(|c| (f32::from(c) * v + 0.5) as u8);
                            }
                        }
                    }
                    let dst = stack.last_mut().unwrap_or(&mut *target);
                    let a = group.opacity.clamp(0.0, 1.0) as f32;
                    let r = layer.rect;
                    for y in r.y0..r.y1 {
                        let src = &layer.px[(y - r.y0) * r.width()..(y - r.y0 + 1) * r.width()];
                        let row = dst.row(y, r.x0, r.x1);
                        if group.blend == BlendMode::Normal {
                            over_layer_row(row, src, a);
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

    /// A hairline's edges ([`Stroke::hairline`]: drawn 1 px wide), as Skia and resvg draw
    /// hairlines: each chord of its centreline, flattened in pixels to the tolerance, a quad 1 px
    /// across, extended half a pixel at the ends of open subpaths for round and square caps (a
    /// pixel square for a dot), without joins (a join is below a pixel). Overlaps add up to full
    /// coverage at most (non-zero). Far fewer edges than the outline of a polyline of many short
    /// segments (traced art: thousands of 0.25-px lines) with a join at each.
    fn hairline_edges(
        &self,
        path: &FillPath,
        stroke: &super::Stroke,
        lines: &mut Polylines,
        edges: &mut Vec<(DVec2, DVec2)>,
    ) -> Result<()> {
        let err = |e| path_error(path, self.tolerance, "f64", e);
        let style = &stroke.style;
        let solid = style.dash.iter().all(|&d| d == 0.0)
            || style.dash.iter().skip(1).step_by(2).all(|&g| g == 0.0);
        let dashed;
        let subpaths = if solid {
            &stroke.subpaths
        } else {
            dashed = crate::stroke::dash_subpaths(&stroke.subpaths, style, 1e-9).map_err(err)?;
            &dashed
        };
        let capped = style.cap != crate::stroke::Cap::Butt;
        let mut pts: Vec<DVec2> = Vec::new();
        for sub in super::outline::map_subpaths(subpaths, stroke.transform).map_err(err)? {
            pts.clear();
            pts.push(sub.start);
            for s in &sub.segments {
                match s {
                    Segment::Polynomial(c) if c.degree() == 1 => {
                        pts.push(c.eval(c.interval().1).truncate());
                    }
                    _ => {
                        flatten_cpu_into(std::slice::from_ref(s), &self.flatten, lines)
                            .map_err(err)?;
                        pts.extend(lines.points_of(0).iter().skip(1).map(|p| p.truncate()));
                    }
                }
            }
            if sub.closed {
                pts.push(sub.start);
            }
            pts.dedup();
            if pts.len() == 1 {
                if capped {
                    let (lo, hi) = (pts[0] - 0.5, pts[0] + 0.5);
                    let q = [lo, DVec2::new(hi.x, lo.y), hi, DVec2::new(lo.x, hi.y)];
                    edges.extend((0..4).map(|i| (q[i], q[(i + 1) % 4])));
                }
                continue;
            }
            let last = pts.len() - 2;
            for (i, pair) in pts.windows(2).enumerate() {
                let (mut a, mut b) = (pair[0], pair[1]);
                let d = (b - a).normalize_or_zero();
                if capped && !sub.closed {
                    if i == 0 {
                        a -= 0.5 * d;
                    }
                    if i == last {
                        b += 0.5 * d;
                    }
                }
                let n = 0.5 * d.perp();
                let q = [a - n, b - n, b + n, a + n];
                edges.extend((0..4).map(|i| (q[i], q[(i + 1) % 4])));
            }
        }
        Ok(())
    }

    /// The chords of `segments` (flattened in f64 to the tolerance, through `lines`) appended
    /// to `edges`.
    fn flatten_into(
        &self,
        path: &FillPath,
        segments: &[Segment],
        lines: &mut Polylines,
        edges: &mut Vec<(DVec2, DVec2)>,
    ) -> Result<()> {
        if segments.is_empty() {
            return Ok(());
        }
        flatten_cpu_into(segments, &self.flatten, lines)
            .map_err(|e| path_error(path, self.tolerance, "f64", e))?;
        for r in &lines.ranges {
            for pair in lines.points[r.clone()].windows(2) {
                edges.push((pair[0].truncate(), pair[1].truncate()));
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
        let mut scratch = self.scratch.borrow_mut();
        let Scratch {
            lines,
            edges,
            by_band,
            cells,
        } = &mut *scratch;
        edges.clear();
        let mut paint = Cow::Borrowed(&path.paint);
        let mut rule = path.rule;
        if let Some(stroke) = &path.stroke {
            if let Some((_, coverage)) = stroke.hairline() {
                paint = Cow::Owned(path.paint.clone().with_opacity(coverage));
                self.hairline_edges(path, stroke, lines, edges)?;
            } else {
                let rings = stroke
                    .rings(&self.flatten)
                    .map_err(|e| path_error(path, self.tolerance, "f64", e))?;
                for ring in &rings {
                    for (i, &a) in ring.iter().enumerate() {
                        edges.push((a, ring[(i + 1) % ring.len()]));
                    }
                }
            }
            rule = FillRule::NonZero;
        }
        // Lines are their own edges; runs of curves between them go to the f64 flattening
        // (edges may come in any order: coverage only sums them).
        for contour in &path.contours {
            let mut curves = 0..0;
            for (i, s) in contour.iter().enumerate() {
                match s {
                    Segment::Polynomial(c) if c.degree() == 1 => {
                        let (t0, t1) = c.interval();
                        edges.push((c.eval(t0).truncate(), c.eval(t1).truncate()));
                        self.flatten_into(path, &contour[curves], lines, edges)?;
                        curves = i + 1..i + 1;
                    }
                    _ => curves.end = i + 1,
                }
            }
            self.flatten_into(path, &contour[curves], lines, edges)?;
        }
        if edges.is_empty() {
            return Ok(());
        }
        let (lo, hi) = edges.iter().fold(
            (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY)),
            |(lo, hi), e| (lo.min(e.0).min(e.1), hi.max(e.0).max(e.1)),
        );
        // Lines skip the f64 flattening's rounding check, so the same guarantee is checked here
        // for every edge: coordinates whose f64 spacing (a few units in the last place) reaches
        // the tolerance cannot be placed to it (a skew of 90° puts a unit square at 10¹⁶).
        let reach = lo.abs().max(hi.abs()).max_element();
        // (Written so that a NaN or infinite reach is refused too.)
        let placed = 4.0 * f64::EPSILON * reach < self.tolerance;
        if !placed {
            let e = crate::Error::InvalidArgument {
                name: "tolerance",
                reason: format!(
                    "{} px is below what f64 arithmetic can guarantee at coordinates of {reach:.3e}",
                    crate::error::Num(self.tolerance)
                ),
            };
            return Err(path_error(path, self.tolerance, "f64", e));
        }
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
        by_band.iter_mut().for_each(Vec::clear);
        if by_band.len() < bands {
            by_band.resize(bands, Vec::new());
        }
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
        // The solid colour premultiplied in 0..=255, and whether it is opaque (then full
        // coverage stores it as it is).
        let solid255 = solid.map(|c| c * 255.0);
        let opaque = to_u8(solid);
        let is_opaque = gradient.is_none() && opaque[3] == 255;
        for (b, lines) in by_band[..bands].iter().enumerate() {
            if lines.is_empty() {
                continue;
            }
            let top = win.y0 + b * BAND;
            // The last band may be short: lines are cut to the rows that are taken.
            cells.reshape(width, BAND.min(win.y1 - top));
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
                    let full = c > 1.0 - 1e-6;
                    match &gradient {
                        None if full && is_opaque => run.fill(opaque),
                        None => over_run(run, solid255.map(|v| v * c), 1.0 - solid[3] * c),
                        Some(ramp) => {
                            let x = (win.x0 + x0) as f64 + 0.5;
                            ramp.paint_run(run, x, y as f64 + 0.5, if full { 1.0 } else { c });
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
    /// The table as RGBA8, when every stop is opaque (full coverage then stores its entries).
    opaque: Option<Vec<[u8; 4]>>,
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
        let opaque = table
            .as_ref()
            .filter(|_| gradient.stops.iter().all(|s| s.color[3] >= 1.0))
            .map(|t: &Vec<[f32; 4]>| t.iter().map(|c| c.map(|v| (v + 0.5) as u8)).collect());
        Ramp {
            gradient,
            inverse,
            linear,
            table,
            opaque,
        }
    }

    /// Paint `run` (pixels from centre (x, y) rightwards) at coverage `c`.
    fn paint_run(&self, run: &mut [[u8; 4]], x: f64, y: f64, c: f32) {
        // The offset at each pixel: linear, t advances by a per pixel; radial, the point in
        // gradient space advances by the inverse's x axis.
        let q0 = self.inverse.transform_point2(DVec2::new(x, y));
        let dq = self.inverse.matrix2.x_axis;
        let offset = |i: usize| -> Option<f64> {
            match self.linear {
                Some([a, b, k]) => Some(a * (x + i as f64) + b * y + k),
                None => self.gradient.offset_at(q0 + dq * i as f64),
            }
        };
        let spread = self.gradient.spread;
        let scale = (RAMP - 1) as f64;
        if let (Some(opaque), true) = (&self.opaque, c == 1.0) {
            // An opaque gradient inside the shape: the table's entries as they are.
            for (i, d) in run.iter_mut().enumerate() {
                if let Some(t) = offset(i) {
                    let t = super::paint::spread(t, spread);
                    *d = opaque[((t * scale + 0.5) as usize).min(RAMP - 1)];
                }
            }
            return;
        }
        for (i, d) in run.iter_mut().enumerate() {
            let Some(t) = offset(i) else {
                continue;
            };
            let color = self.color_of(super::paint::spread(t, spread));
            let keep = 1.0 - color[3] * (c / 255.0);
            *d = std::array::from_fn(|ch| to_channel(color[ch] * c + f32::from(d[ch]) * keep));
        }
    }

    /// The premultiplied colour (channels in 0..=255) at offset `t` in [0, 1].
    fn color_of(&self, t: f64) -> [f32; 4] {
        match &self.table {
            Some(table) => table[((t * (RAMP - 1) as f64 + 0.5) as usize).min(RAMP - 1)],
            None => premultiplied(self.gradient.color_of_offset(t)).map(|v| v * 255.0),
        }
    }
}

/// `src + d·keep` on every channel of every pixel of `run` (premultiplied "over" with one colour
/// and coverage: `src` the colour × coverage in 0..=255, `keep` 1 − its alpha), rounded; written
/// over the run's bytes in blocks of four pixels so that it compiles to vector arithmetic.
fn over_run(run: &mut [[u8; 4]], src: [f32; 4], keep: f32) {
    let bytes: &mut [u8] = bytemuck::cast_slice_mut(run);
    let src16: [f32; 16] = std::array::from_fn(|i| src[i % 4] + 0.5);
    let mut blocks = bytes.chunks_exact_mut(16);
    for block in &mut blocks {
        for (b, s) in block.iter_mut().zip(&src16) {
            *b = (s + f32::from(*b) * keep) as u8;
        }
    }
    for (b, s) in blocks.into_remainder().iter_mut().zip(&src16) {
        *b = (s + f32::from(*b) * keep) as u8;
    }
}

/// A group's layer row `src` (premultiplied) painted "over" `row` at opacity `a`: on every
/// channel `s·a + d·(1 − sₐ·a/255)`, rounded. Without branches, in blocks of four pixels, so that
/// it compiles to vector arithmetic; a transparent source pixel (keep = 1) and an opaque one at
/// full opacity (keep = 0) give back the destination and the source exactly.
fn over_layer_row(row: &mut [[u8; 4]], src: &[[u8; 4]], a: f32) {
    #[inline(always)]
    fn pixels(d: &mut [u8], s: &[u8], a: f32) {
        for (d, s) in d.chunks_exact_mut(4).zip(s.chunks_exact(4)) {
            let keep = 1.0 - f32::from(s[3]) * a / 255.0;
            for (d, &s) in d.iter_mut().zip(s) {
                *d = to_channel(f32::from(s) * a + f32::from(*d) * keep);
            }
        }
    }
    let (d, s): (&mut [u8], &[u8]) = (bytemuck::cast_slice_mut(row), bytemuck::cast_slice(src));
    let mut blocks = d.chunks_exact_mut(16);
    let mut sources = s.chunks_exact(16);
    for (d, s) in (&mut blocks).zip(&mut sources) {
        pixels(d, s, a);
    }
    pixels(blocks.into_remainder(), sources.remainder(), a);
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
    // Opaque and empty blocks (most of most images) need nothing.
    for block in px.chunks_mut(16) {
        let (all, any) = block.iter().fold((u32::MAX, 0), |(a, o), p| {
            let w = u32::from_le_bytes(*p);
            (a & w, o | w)
        });
        if all >> 24 == 255 || any == 0 {
            continue;
        }
        straighten(block);
    }
    let raw: Vec<u8> = bytemuck::cast_vec(px);
    image::RgbaImage::from_raw(width, height, raw).expect("width × height pixels")
}

fn straighten(px: &mut [[u8; 4]]) {
    for p in px {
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
