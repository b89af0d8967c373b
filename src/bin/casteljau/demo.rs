//! The embedded demo scene: an airfoil designed with γ-cubics after Isacoff & Bailey (rough
//! outline with ordinary cubics vs the refined γ version, control polygons shown), exact circular
//! arcs and the degree-5 circle, a high-degree curve and a 3D curve seen from above.

/// The demo SVG (arcs, cubics, transforms, both fill rules).
pub(crate) const SVG: &str = include_str!("../../../assets/demo.svg");

/// The embedded font of the text demo (Ubuntu Light, Ubuntu Font Licence, from
/// `epaint_default_fonts`).
pub(crate) const FONT: &[u8] = epaint_default_fonts::UBUNTU_LIGHT;

/// The demo's line of text.
pub(crate) const TEXT: &str = "Bézier, de Casteljau & γ-cubics";

use crate::args::{Backend, DemoArgs};
use crate::{io, stream, Outcome};
use casteljau::arc::{arc, full_circle};
use casteljau::gpu::{GpuContext, UniformEngine, UniformFrame};
use casteljau::raster::{Drawing, FillPath, FillRule, Stroke};
use casteljau::stroke::{Cap, Join, StrokeStyle, Subpath};
use casteljau::{
    evaluate_cpu, BezierCurve, Curve, Dim, Error, GammaCubic, RationalBezier, Request, Result,
    Segment, Tessellation,
};
use glam::{DAffine2, DVec2, DVec3};
use std::path::Path;

/// A named layer of segments drawn in one colour.
pub(crate) struct Layer {
    /// What it shows.
    pub(crate) name: &'static str,
    /// RGBA colour.
    pub(crate) color: [f32; 4],
    /// Its segments.
    pub(crate) segments: Vec<Segment>,
}

fn polygon(points: &[DVec3]) -> Result<Vec<Segment>> {
    points
        .windows(2)
        .map(|w| Ok(Segment::Polynomial(BezierCurve::new(w.to_vec(), Dim::Two)?)))
        .collect()
}

/// The airfoil's control polygons: upper surface (trailing edge → leading edge) and lower
/// surface (leading edge → trailing edge), two cubics each, in chord units.
fn airfoil_polygons() -> Vec<[DVec3; 4]> {
    let p = |x: f64, y: f64| DVec3::new(x, y, 0.0);
    vec![
        [p(1.0, 0.0), p(0.75, 0.06), p(0.5, 0.13), p(0.3, 0.12)],
        [p(0.3, 0.12), p(0.1, 0.11), p(0.0, 0.07), p(0.0, 0.0)],
        [p(0.0, 0.0), p(0.0, -0.05), p(0.1, -0.06), p(0.3, -0.05)],
        [p(0.3, -0.05), p(0.5, -0.04), p(0.75, -0.02), p(1.0, 0.0)],
    ]
}

/// The γ values of the refined airfoil (γ₁, γ₂ per cubic).
const AIRFOIL_GAMMAS: [(f64, f64); 4] = [(2.2, 3.0), (3.0, 1.6), (1.6, 3.0), (3.0, 2.0)];

/// The demo's layers, in drawing order.
pub(crate) fn scene() -> Result<Vec<Layer>> {
    let offset = DVec3::new(0.0, 0.55, 0.0);
    let polys = airfoil_polygons();
    let mut control = Vec::new();
    let mut rough = Vec::new();
    let mut refined = Vec::new();
    for (poly, (g1, g2)) in polys.iter().zip(AIRFOIL_GAMMAS) {
        let shifted = poly.map(|p| p + offset);
        control.extend(polygon(&shifted)?);
        rough.push(Segment::Polynomial(
            GammaCubic::new(shifted, 3.0, 3.0, Dim::Two)?.to_bezier()?,
        ));
        refined.push(Segment::Polynomial(
            GammaCubic::new(shifted, g1, g2, Dim::Two)?.to_bezier()?,
        ));
    }
    let mut arcs: Vec<Segment> =
        full_circle(DVec2::new(0.2, 0.0), 0.15, 0.0).map(|c| vec![c.into()])?;
    for (i, sweep) in [0.8, 2.0, 4.5].iter().enumerate() {
        let center = DVec2::new(0.55 + 0.22 * i as f64, 0.0);
        arcs.extend(
            arc(center, 0.09, 0.3, *sweep)?
                .into_iter()
                .map(Segment::from),
        );
    }
    // A degree-12 curve through a zig-zag polygon, and three turns of a 3D helix of rational
    // cubics (exact quarter circles lifted in z).
    let zig: Vec<DVec3> = (0..=12)
        .map(|i| {
            DVec3::new(
                0.05 + 0.9 * i as f64 / 12.0,
                -0.35 + if i % 2 == 0 { 0.1 } else { -0.1 },
                0.0,
            )
        })
        .collect();
    let zig_polygon = polygon(&zig)?;
    let high = vec![Segment::Polynomial(BezierCurve::new(zig, Dim::Two)?)];
    let helix: Result<Vec<Segment>> = (0..12)
        .map(|k| {
            let a = k as f64 * std::f64::consts::FRAC_PI_2;
            let c = casteljau::arc::arc_cubic(
                DVec2::new(0.85, -0.05),
                0.08,
                a,
                std::f64::consts::FRAC_PI_2,
            )?;
            let pts = c
                .points()
                .iter()
                .enumerate()
                .map(|(i, p)| DVec3::new(p.x, p.y, 0.02 * (k as f64 + i as f64 / 3.0)))
                .collect();
            Ok(Segment::Rational(casteljau::RationalBezier::new(
                pts,
                c.weights(),
                Dim::Three,
            )?))
        })
        .collect();
    Ok(vec![
        Layer {
            name: "airfoil control polygons",
            color: [0.7, 0.7, 0.7, 1.0],
            segments: control,
        },
        Layer {
            name: "rough airfoil (γ = 3, ordinary cubics)",
            color: [0.85, 0.35, 0.2, 1.0],
            segments: rough,
        },
        Layer {
            name: "refined airfoil (γ-cubics)",
            color: [0.1, 0.3, 0.75, 1.0],
            segments: refined,
        },
        Layer {
            name: "exact arcs and the degree-5 circle",
            color: [0.1, 0.55, 0.3, 1.0],
            segments: arcs,
        },
        Layer {
            name: "degree-12 control polygon",
            color: [0.7, 0.7, 0.7, 1.0],
            segments: zig_polygon,
        },
        Layer {
            name: "degree-12 curve",
            color: [0.5, 0.2, 0.6, 1.0],
            segments: high,
        },
        Layer {
            name: "3D rational helix, in oblique view",
            color: [0.2, 0.2, 0.2, 1.0],
            segments: helix?,
        },
    ])
}

/// Where `flat` draws a unit of z.
const OBLIQUE: DVec2 = DVec2::new(0.5, 1.0);

/// A segment's plane projection: a space curve in an oblique view (z drawn up and to the right;
/// a projection of the control points is the projection of the curve, rational ones included).
fn flat(s: &Segment) -> Result<Segment> {
    let pts: Vec<DVec2> = s
        .control_points()
        .iter()
        .map(|p| p.truncate() + OBLIQUE * p.z)
        .collect();
    Ok(match s {
        Segment::Polynomial(_) => Segment::Polynomial(BezierCurve::new_2d(&pts)?),
        Segment::Rational(r) => Segment::Rational(RationalBezier::new_2d(&pts, &r.weights())?),
    })
}

/// A panel of `demo.png`: some of the scene's layers, fitted into one cell of the grid, with a
/// caption of what it shows and of the kernels that drew it (the same on both backends: the f64
/// reference runs the walk the GPU kernel runs, bound for bound).
struct Panel {
    /// Indices of its layers in [`scene`]'s order.
    layers: std::ops::Range<usize>,
    /// What it shows.
    title: &'static str,
    /// Which walk build flattened it before the stroke expansion.
    kernel: &'static str,
}

/// The panels of `demo.png`, row by row in a 2 × 2 grid.
const PANELS: [Panel; 4] = [
    Panel {
        layers: 0..3,
        title: "Airfoil: rough cubics (orange), refined γ-cubics (blue)",
        kernel: "adaptive walk: closed-form cubic bound (plane build)",
    },
    Panel {
        layers: 3..4,
        title: "Exact rational arcs and the degree-5 circle",
        kernel: "adaptive walk: conic bound; hull of 6 points (8-point build)",
    },
    Panel {
        layers: 4..6,
        title: "A degree-12 curve and its zig-zag control polygon",
        kernel: "adaptive walk: hull of 13 points (32-point build)",
    },
    Panel {
        layers: 6..7,
        title: "Three turns of a 3D rational helix, oblique view",
        kernel: "adaptive walk: hull of rational cubics (4-point build)",
    },
];

/// Height of a panel's caption band, in pixels.
const CAPTION: f64 = 64.0;

/// `layers` as strokes on a white `width` × `height` canvas, in the 2 × 2 grid of [`PANELS`]:
/// each panel's layers fitted into its cell above its caption (`bounds` per panel, y up), the
/// caption set in the embedded font by the crate's own text outlines; curves 3.5 px wide with
/// round joins and caps, control polygons 1.5 px dashed.
fn stroked_scene(
    layers: &[Layer],
    bounds: &[[f64; 4]],
    (width, height): (u32, u32),
) -> Result<Drawing> {
    let (w, h) = (f64::from(width), f64::from(height));
    let mut drawing = Drawing {
        width: w,
        height: h,
        ..Default::default()
    };
    let (cell_w, cell_h) = (w / 2.0, h / 2.0);
    for (k, (panel, b)) in PANELS.iter().zip(bounds).enumerate() {
        let origin = DVec2::new((k % 2) as f64 * cell_w, (k / 2) as f64 * cell_h);
        let margin = 30.0;
        let area = DVec2::new(cell_w - 2.0 * margin, cell_h - CAPTION - 2.0 * margin);
        let size = DVec2::new(b[2] - b[0], b[3] - b[1]).max(DVec2::splat(1e-9));
        let scale = (area.x / size.x).min(area.y / size.y);
        let centre = DVec2::new(b[0] + b[2], b[1] + b[3]) * 0.5;
        // The drawing and its caption below it, as one block centred in the cell.
        let drawn = size.y * scale;
        let top = origin.y + (cell_h - drawn - CAPTION) * 0.5;
        // Scene → pixels: uniform scale, y flipped, centred in the block's drawing area.
        let middle = DVec2::new(origin.x + cell_w * 0.5, top + drawn * 0.5);
        let map = DAffine2::from_translation(middle)
            * DAffine2::from_scale(DVec2::new(scale, -scale))
            * DAffine2::from_translation(-centre);
        for l in &layers[panel.layers.clone()] {
            drawing.paths.push(stroke_path(l, scale, map)?);
        }
        let top = top + drawn + 16.0;
        for (text, px, grey) in [(panel.title, 20.0, 0.1), (panel.kernel, 16.0, 0.4)] {
            let caption = casteljau::raster::text_drawing(FONT, "the embedded font", text, px)?;
            // Centred in the cell; the second line below the first.
            let y = if px > 18.0 { top } else { top + 28.0 };
            let x = origin.x + ((cell_w - caption.width) * 0.5).max(0.0);
            let placed = caption.transformed(DAffine2::from_translation(DVec2::new(x, y)), w, h)?;
            for mut p in placed.paths {
                p.paint = casteljau::raster::Paint::Solid([grey, grey, grey, 1.0]);
                drawing.paths.push(p);
            }
        }
    }
    Ok(drawing)
}

/// Layer `l` as a stroke through `map` (scene → pixels, `scale` pixels per unit): joined
/// segments continue one subpath; control polygons dashed.
fn stroke_path(l: &Layer, scale: f64, map: DAffine2) -> Result<FillPath> {
    let mut subpaths: Vec<Subpath> = Vec::new();
    for s in &l.segments {
        let s = flat(s)?;
        let start = s.eval(s.interval().0).truncate();
        match subpaths.last_mut() {
            Some(sub)
                if sub.segments.last().is_some_and(|p| {
                    (p.eval(p.interval().1).truncate() - start).length() < 1e-9
                }) =>
            {
                sub.segments.push(s)
            }
            _ => subpaths.push(Subpath::open(vec![s])),
        }
    }
    let polygon = l.name.contains("control");
    let px = if polygon { 1.5 } else { 3.5 };
    let style = StrokeStyle::width(px / scale)
        .join(Join::Round)
        .cap(Cap::Round);
    let style = if polygon {
        style.dash(&[6.0 / scale, 4.0 / scale], 0.0)
    } else {
        style
    };
    Ok(FillPath {
        contours: Vec::new(),
        paint: casteljau::raster::Paint::Solid(l.color.map(f64::from)),
        rule: FillRule::NonZero,
        source: l.name.to_string(),
        stroke: Some(Stroke {
            subpaths,
            style,
            transform: map,
        }),
    })
}

/// `casteljau demo`.
pub(crate) fn run(args: DemoArgs) -> Result<Outcome> {
    render(&args.output, args.backend)?;
    Ok(Outcome::Ok)
}

fn render(dir: &Path, backend: Backend) -> Result<(), Error> {
    if dir.exists() && !dir.is_dir() {
        return Err(io::io_error(
            dir,
            "is a file: demo writes several images into a folder, give a folder (new or existing)",
        ));
    }
    let start = std::time::Instant::now();
    let layers = scene()?;
    let request = Request::uniform(129);
    std::fs::create_dir_all(dir).map_err(|e| io::io_error(dir, e))?;
    let (width, height) = (1200, 900);
    let all: Vec<Segment> = layers.iter().flat_map(|l| l.segments.clone()).collect();
    // demo.svg: the vertex buffers of the uniform kernels (or the f64 reference), as polylines.
    let ctx = match backend {
        Backend::Gpu => {
            let ctx = GpuContext::headless()?;
            println!("adapter: {}", ctx.describe());
            Some(ctx)
        }
        Backend::Cpu => None,
    };
    let tessellations: Vec<Tessellation> = match &ctx {
        Some(ctx) => {
            let engine = UniformEngine::new(&ctx.device)?;
            let (device, queue) = (&ctx.device, &ctx.queue);
            let mut encoder = device.create_command_encoder(&Default::default());
            let mut gpu: Vec<UniformFrame> = Vec::new();
            for l in &layers {
                let mut frame = UniformFrame::new();
                engine.prepare(device, queue, &mut frame, &l.segments, &request)?;
                engine.record(&mut encoder, &frame);
                gpu.push(frame);
            }
            queue.submit([encoder.finish()]);
            layers
                .iter()
                .zip(&gpu)
                .map(|(l, g)| engine.read_tessellation(device, queue, g, &l.segments, &request))
                .collect::<Result<_, Error>>()?
        }
        None => layers
            .iter()
            .map(|l| evaluate_cpu(&l.segments, &request))
            .collect::<Result<_, _>>()?,
    };
    // demo.png: the curves stroked through the raster path (adaptive tessellation, strokes to
    // the tolerance, anti-aliased), control polygons dashed.
    // Each panel's box: its drawn vertices, in the view `flat` draws them in.
    let bounds: Vec<[f64; 4]> = PANELS
        .iter()
        .map(|p| {
            let mut b = [f64::INFINITY, f64::INFINITY, -f64::INFINITY, -f64::INFINITY];
            for t in &tessellations[p.layers.clone()] {
                for q in t.segments.iter().flat_map(|s| &s.points) {
                    let v = q.truncate() + OBLIQUE * q.z;
                    b = [b[0].min(v.x), b[1].min(v.y), b[2].max(v.x), b[3].max(v.y)];
                }
            }
            b
        })
        .collect();
    let drawing = stroked_scene(&layers, &bounds, (width, height))?;
    // One set of fill pipelines for every image (building them dominates on lavapipe).
    let renderer = ctx
        .as_ref()
        .map(|c| casteljau::raster::PathRenderer::new(&c.device))
        .transpose()?;
    let mut options = casteljau::raster::RasterOptions::default();
    options.width = width;
    options.height = height;
    options.tolerance = 0.05;
    let png = match (&ctx, &renderer) {
        (Some(c), Some(r)) => r.render(c, &drawing, &options)?,
        _ => casteljau::raster::raster_cpu(&drawing, &options)?,
    };
    let png_path = dir.join("demo.png");
    io::write_atomic(&png_path, &io::png_bytes(&png)?)?;
    let merged = Tessellation {
        segments: tessellations.into_iter().flat_map(|t| t.segments).collect(),
    };
    let svg_path = dir.join("demo.svg");
    let dims: Vec<Dim> = layers
        .iter()
        .flat_map(|l| l.segments.iter().map(Curve::dim))
        .collect();
    let name = svg_path.display().to_string();
    io::write_atomic_with(&svg_path, |w| {
        let (format, attributes) = (stream::Format::Svg, casteljau::AttributeSet::NONE);
        stream::write_held(w, &name, format, attributes, &|i| dims[i], &merged)
    })?;
    for l in &layers {
        println!("  {:>2} segments  {}", l.segments.len(), l.name);
    }
    // The raster assets: an SVG with arcs and cubics, and a line of text in the embedded font.
    let svg = casteljau::raster::parse_svg(SVG, "assets/demo.svg")?;
    let text = casteljau::raster::text_drawing(FONT, "Ubuntu Light (embedded)", TEXT, 64.0)?;
    for (drawing, name) in [(&svg, "svg.png"), (&text, "text.png")] {
        let t = std::time::Instant::now();
        let fit = casteljau::raster::output_fit(drawing.width, drawing.height, None, None, None)?;
        let (w, h) = (fit.width, fit.height);
        let mut options = casteljau::raster::RasterOptions::default();
        options.width = w;
        options.height = h;
        let fitted = casteljau::raster::fit_to(drawing, &fit)?;
        let img = match (&ctx, &renderer) {
            (Some(c), Some(r)) => r.render(c, &fitted, &options)?,
            _ => casteljau::raster::raster_cpu(&fitted, &options)?,
        };
        let path = dir.join(name);
        io::write_atomic(&path, &io::png_bytes(&img)?)?;
        println!(
            "wrote {} ({w}×{h}, {} segments filled, 16 samples per pixel) in {:.2?}",
            path.display(),
            drawing.segments().count(),
            t.elapsed()
        );
    }
    println!(
        "wrote {} ({width}×{height}) and {} — {} segments × {} vertices in {:.2?}",
        png_path.display(),
        svg_path.display(),
        all.len(),
        129,
        start.elapsed()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_layer_is_in_one_panel() {
        let n = scene().unwrap().len();
        let mut seen = vec![0; n];
        for p in &PANELS {
            for i in p.layers.clone() {
                seen[i] += 1;
            }
        }
        assert!(seen.iter().all(|&k| k == 1), "{seen:?}");
    }
}
