//! The CPU rasterizer: the f64 reference tessellates, a scanline pass evaluates the winding rule
//! at the same sample positions as the GPU fill.

use super::blend::{composite_blend, BlendMode};
use super::outline::{path_error, Event};
use super::{
    background, flatten_options, premultiplied, sample_offsets, to_image, Drawing, FillPath,
    FillRule, MaskKind, Paint, RasterOptions,
};
use crate::error::Result;
use crate::tolerance::flatten_cpu;
use glam::DVec2;

/// One edge of a flattened path.
struct Edge {
    a: DVec2,
    b: DVec2,
}

/// Rasterize on the CPU from the f64 reference (the `--backend cpu` path). `drawing` is in
/// pixels (see [`fit`](super::fit)). Groups are composited through layers: each is painted on
/// a transparent layer, multiplied by its masks (each rendered on a layer of its own), then
/// painted over the layer below with its opacity.
pub fn raster_cpu(drawing: &Drawing, options: &RasterOptions) -> Result<image::RgbaImage> {
    options.validate()?;
    let expanded = drawing.with_strokes_expanded(&flatten_options(options))?;
    let offsets = sample_offsets(options);
    // Distinct sample rows within a pixel, each with its x offsets.
    let mut rows: Vec<(f64, Vec<f64>)> = Vec::new();
    for o in &offsets {
        match rows.iter_mut().find(|r| r.0 == o.y) {
            Some(r) => r.1.push(o.x),
            None => rows.push((o.y, vec![o.x])),
        }
    }
    for r in &mut rows {
        r.1.sort_by(f64::total_cmp);
    }
    let raster = Cpu {
        w: options.width as usize,
        h: options.height as usize,
        k: offsets.len() as f64,
        rows,
        flatten: flatten_options(options),
        tolerance: options.tolerance,
        ss: options.sampling().1,
    };
    let mut px = vec![background(options); raster.w * raster.h];
    raster.paint(&expanded, &mut px)?;
    Ok(to_image(options.width, options.height, &px))
}

/// The CPU rasterizer's settings for one image.
struct Cpu {
    w: usize,
    h: usize,
    /// Samples per pixel.
    k: f64,
    /// Sample rows within a pixel: (y offset, x offsets).
    rows: Vec<(f64, Vec<f64>)>,
    flatten: crate::tolerance::FlattenOptions,
    tolerance: f64,
    /// Sub-pixel grid side: gradients are evaluated at each sub-pixel's centre and averaged, as
    /// the GPU's fragment shader runs once per sub-pixel.
    ss: u32,
}

/// Premultiplied RGBA pixels, row by row.
type Layer = Vec<[f32; 4]>;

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
                Event::Push(_) => stack.push(vec![[0.0; 4]; self.w * self.h]),
                Event::Pop(g) => {
                    let group = &drawing.groups[g];
                    let Some(mut layer) = stack.pop() else {
                        continue;
                    };
                    for mask in &group.masks {
                        let mut values = vec![[0.0; 4]; self.w * self.h];
                        self.paint(&mask.content, &mut values)?;
                        for (p, m) in layer.iter_mut().zip(&values) {
                            let v = mask_value(mask.kind, *m);
                            p.iter_mut().for_each(|c| *c *= v);
                        }
                    }
                    let dst = stack.last_mut().unwrap_or(&mut *target);
                    let a = group.opacity.clamp(0.0, 1.0) as f32;
                    if group.blend == BlendMode::Normal {
                        for (d, s) in dst.iter_mut().zip(&layer) {
                            let keep = 1.0 - s[3] * a;
                            for ch in 0..4 {
                                d[ch] = s[ch] * a + d[ch] * keep;
                            }
                        }
                    } else {
                        for (d, s) in dst.iter_mut().zip(&layer) {
                            *d = composite_blend(group.blend, *d, s.map(|c| c * a));
                        }
                    }
                }
            }
        }
        Ok(())
    }

    /// Fill one path over `px` with its paint, by per-sample winding numbers.
    fn fill(&self, path: &FillPath, px: &mut Layer) -> Result<()> {
        let (w, h, k) = (self.w, self.h, self.k);
        let mut edges = Vec::new();
        for contour in &path.contours {
            let tess = flatten_cpu(contour, &self.flatten)
                .map_err(|e| path_error(path, self.tolerance, "f64", e))?
                .tessellation;
            for s in &tess.segments {
                for pair in s.points.windows(2) {
                    edges.push(Edge {
                        a: pair[0].truncate(),
                        b: pair[1].truncate(),
                    });
                }
            }
        }
        if edges.is_empty() || path.paint.is_invisible() {
            return Ok(());
        }
        let (lo, hi) = edges.iter().fold(
            (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY)),
            |(lo, hi), e| (lo.min(e.a).min(e.b), hi.max(e.a).max(e.b)),
        );
        let y0 = (lo.y.floor().max(0.0) as usize).min(h);
        let y1 = ((hi.y.ceil() + 1.0).max(0.0) as usize).min(h);
        let x0 = (lo.x.floor().max(0.0) as usize).min(w);
        let x1 = ((hi.x.ceil() + 1.0).max(0.0) as usize).min(w);
        if x0 >= x1 || y0 >= y1 {
            return Ok(());
        }
        let bw = x1 - x0;
        // Edges by the pixel rows they span.
        let mut by_row: Vec<Vec<usize>> = vec![Vec::new(); y1 - y0];
        for (i, e) in edges.iter().enumerate() {
            let (ya, yb) = (e.a.y.min(e.b.y), e.a.y.max(e.b.y));
            if ya == yb {
                continue;
            }
            let ra = (ya.floor().max(y0 as f64) as usize).max(y0);
            let rb = (yb.floor() as isize).min(y1 as isize - 1);
            for r in ra..=(rb.max(ra as isize - 1) as usize).min(y1 - 1) {
                by_row[r - y0].push(i);
            }
        }
        // Covered samples per pixel of the bounding box.
        // Covered samples per pixel of the bounding box. Along each sample row the winding is
        // constant between crossings, so each inside span adds its samples to a difference array
        // (a sample at x counts the crossings left of it: x − ox in (a, b] for a span (a, b]),
        // summed once per pixel row.
        let mut coverage = vec![0u16; bw * (y1 - y0)];
        let mut diff = vec![0i32; bw + 1];
        let mut crossings: Vec<(f64, i32)> = Vec::new();
        let (first, last) = (x0 as i64, x1 as i64 - 1);
        for py in y0..y1 {
            diff.iter_mut().for_each(|d| *d = 0);
            let mut any = false;
            for (oy, oxs) in &self.rows {
                let y = py as f64 + oy;
                crossings.clear();
                for &i in &by_row[py - y0] {
                    let e = &edges[i];
                    let (top, bottom, dir) = if e.a.y < e.b.y {
                        (e.a, e.b, 1)
                    } else {
                        (e.b, e.a, -1)
                    };
                    // Half-open in y, as rasterizers sample: top ≤ y < bottom.
                    if y >= top.y && y < bottom.y {
                        let x = top.x + (y - top.y) * (bottom.x - top.x) / (bottom.y - top.y);
                        crossings.push((x, dir));
                    }
                }
                if crossings.is_empty() {
                    continue;
                }
                any = true;
                crossings.sort_by(|a, b| a.0.total_cmp(&b.0));
                let mut winding = 0i32;
                let mut a = f64::NEG_INFINITY;
                for i in 0..=crossings.len() {
                    let b = crossings.get(i).map_or(f64::INFINITY, |c| c.0);
                    let inside = match path.rule {
                        FillRule::NonZero => winding != 0,
                        FillRule::EvenOdd => winding % 2 != 0,
                    };
                    if inside && b > a {
                        for ox in oxs {
                            let lo = (a - ox).floor() as i64 + 1;
                            let hi = (b - ox).floor() as i64;
                            let (lo, hi) = (lo.max(first), hi.min(last));
                            if lo <= hi {
                                diff[(lo - first) as usize] += 1;
                                diff[(hi + 1 - first) as usize] -= 1;
                            }
                        }
                    }
                    if let Some(c) = crossings.get(i) {
                        winding += c.1;
                    }
                    a = b;
                }
            }
            if any {
                let row = &mut coverage[(py - y0) * bw..(py - y0 + 1) * bw];
                let mut acc = 0i32;
                for (c, d) in row.iter_mut().zip(&diff) {
                    acc += d;
                    *c = acc as u16;
                }
            }
        }
        // A solid colour, or a gradient with its inverse transform (found once per path).
        let (solid, gradient) = match &path.paint {
            Paint::Solid(c) => (premultiplied(*c), None),
            Paint::Gradient(g) => match g.inverse() {
                Some(inv) => ([0.0; 4], Some((&**g, inv))),
                None => return Ok(()),
            },
        };
        for py in y0..y1 {
            for x in x0..x1 {
                let c = coverage[(py - y0) * bw + x - x0];
                if c == 0 {
                    continue;
                }
                let color = match gradient {
                    None => solid,
                    Some((g, inv)) => {
                        let ss = f64::from(self.ss);
                        let mut sum = [0f32; 4];
                        for j in 0..self.ss {
                            for i in 0..self.ss {
                                let at = DVec2::new(
                                    x as f64 + (f64::from(i) + 0.5) / ss,
                                    py as f64 + (f64::from(j) + 0.5) / ss,
                                );
                                let c = premultiplied(
                                    g.color_at_gradient_point(inv.transform_point2(at)),
                                );
                                (0..4).for_each(|ch| sum[ch] += c[ch]);
                            }
                        }
                        sum.map(|v| v / (ss * ss) as f32)
                    }
                };
                let cov = (f64::from(c) / k) as f32;
                let d = &mut px[py * w + x];
                let keep = 1.0 - color[3] * cov;
                for ch in 0..4 {
                    d[ch] = color[ch] * cov + d[ch] * keep;
                }
            }
        }
        Ok(())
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
