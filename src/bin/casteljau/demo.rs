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
    // A degree-12 curve through a zig-zag polygon, and a 3D helix-like cubic chain from above.
    let zig: Vec<DVec3> = (0..=12)
        .map(|i| {
            DVec3::new(
                0.05 + 0.9 * i as f64 / 12.0,
                -0.35 + if i % 2 == 0 { 0.1 } else { -0.1 },
                0.0,
            )
        })
        .collect();
    let high = vec![Segment::Polynomial(BezierCurve::new(zig, Dim::Two)?)];
    let helix: Result<Vec<Segment>> = (0..4)
        .map(|k| {
            let a = k as f64 * std::f64::consts::FRAC_PI_2;
            let c = casteljau::arc::arc_cubic(
                DVec2::new(0.85, -0.05 - 0.02 * k as f64),
                0.08,
                a,
                std::f64::consts::FRAC_PI_2,
            )?;
            let pts = c
                .points()
                .iter()
                .enumerate()
                .map(|(i, p)| DVec3::new(p.x, p.y, 0.1 * (k as f64 + i as f64 / 3.0)))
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
            name: "degree-12 curve",
            color: [0.5, 0.2, 0.6, 1.0],
            segments: high,
        },
        Layer {
            name: "3D rational helix, seen from above",
            color: [0.2, 0.2, 0.2, 1.0],
            segments: helix?,
        },
    ])
}

/// A segment's plane projection (a space curve seen from above: z dropped).
fn flat(s: &Segment) -> Result<Segment> {
    let pts: Vec<DVec2> = s.control_points().iter().map(|p| p.truncate()).collect();
    Ok(match s {
        Segment::Polynomial(_) => Segment::Polynomial(BezierCurve::new_2d(&pts)?),
        Segment::Rational(r) => Segment::Rational(RationalBezier::new_2d(&pts, &r.weights())?),
    })
}

/// The layers as strokes on a white `width` × `height` canvas: the scene's `bounds` fitted with
/// a margin, y up; curves 3.5 px wide with round joins and caps, control polygons 1.5 px dashed.
fn stroked_scene(layers: &[Layer], bounds: [f64; 4], width: u32, height: u32) -> Result<Drawing> {
    let (w, h) = (f64::from(width), f64::from(height));
    let margin = 40.0;
    let size = DVec2::new(bounds[2] - bounds[0], bounds[3] - bounds[1]).max(DVec2::splat(1e-9));
    let scale = ((w - 2.0 * margin) / size.x).min((h - 2.0 * margin) / size.y);
    let centre = DVec2::new(bounds[0] + bounds[2], bounds[1] + bounds[3]) * 0.5;
    // Scene → pixels: uniform scale, y flipped, centred.
    let map = DAffine2::from_translation(DVec2::new(w, h) * 0.5)
        * DAffine2::from_scale(DVec2::new(scale, -scale))
        * DAffine2::from_translation(-centre);
    let mut drawing = Drawing {
        width: w,
        height: h,
        ..Default::default()
    };
    for l in layers {
        // Segments that join continue one subpath.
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
        drawing.paths.push(FillPath {
            contours: Vec::new(),
            paint: casteljau::raster::Paint::Solid(l.color.map(f64::from)),
            rule: FillRule::NonZero,
            source: l.name.to_string(),
            stroke: Some(Stroke {
                subpaths,
                style,
                transform: map,
            }),
        });
    }
    Ok(drawing)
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
    let bounds = stream::vertex_bounds(&Tessellation {
        segments: tessellations
            .iter()
            .flat_map(|t| t.segments.clone())
            .collect(),
    });
    let drawing = stroked_scene(&layers, bounds, width, height)?;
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
        let (w, h) =
            casteljau::raster::output_size(drawing.width, drawing.height, None, None, None)?;
        let mut options = casteljau::raster::RasterOptions::default();
        options.width = w;
        options.height = h;
        let fitted = casteljau::raster::fit(drawing, w, h)?;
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
