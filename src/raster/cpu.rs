//! The CPU rasterizer: the f64 reference tessellates, a scanline pass evaluates the winding rule
//! at the same sample positions as the GPU fill.

use super::outline::path_error;
use super::{
    background, flatten_options, premultiplied, sample_offsets, to_image, Drawing, FillRule,
    RasterOptions,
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
/// pixels (see [`fit`](super::fit)).
pub fn raster_cpu(drawing: &Drawing, options: &RasterOptions) -> Result<image::RgbaImage> {
    options.validate()?;
    let expanded = drawing.with_strokes_expanded(&flatten_options(options))?;
    let drawing = &*expanded;
    let (w, h) = (options.width as usize, options.height as usize);
    let bg = background(options);
    let mut px = vec![bg; w * h];
    let offsets = sample_offsets(options);
    let k = offsets.len() as f64;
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
    let flatten = flatten_options(options);
    let mut coverage = vec![0u16; w * h];
    for path in &drawing.paths {
        let mut edges = Vec::new();
        for contour in &path.contours {
            let tess = flatten_cpu(contour, &flatten)
                .map_err(|e| path_error(path, options.tolerance, "f64", e))?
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
        if edges.is_empty() {
            continue;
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
            continue;
        }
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
        for c in coverage.iter_mut() {
            *c = 0;
        }
        let mut crossings: Vec<(f64, i32)> = Vec::new();
        for py in y0..y1 {
            for (oy, oxs) in &rows {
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
                crossings.sort_by(|a, b| a.0.total_cmp(&b.0));
                let mut winding = 0i32;
                let mut next = 0;
                for px_x in x0..x1 {
                    for ox in oxs {
                        let x = px_x as f64 + ox;
                        while next < crossings.len() && crossings[next].0 < x {
                            winding += crossings[next].1;
                            next += 1;
                        }
                        let inside = match path.rule {
                            FillRule::NonZero => winding != 0,
                            FillRule::EvenOdd => winding % 2 != 0,
                        };
                        if inside {
                            coverage[py * w + px_x] += 1;
                        }
                    }
                }
            }
        }
        let color = premultiplied(path.color);
        for py in y0..y1 {
            for x in x0..x1 {
                let c = coverage[py * w + x];
                if c == 0 {
                    continue;
                }
                let cov = (f64::from(c) / k) as f32;
                let d = &mut px[py * w + x];
                let keep = 1.0 - color[3] * cov;
                for ch in 0..4 {
                    d[ch] = color[ch] * cov + d[ch] * keep;
                }
            }
        }
    }
    Ok(to_image(options.width, options.height, &px))
}
