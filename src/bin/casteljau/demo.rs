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
use casteljau::gpu::{Engine, GpuContext, UniformFrame};
use casteljau::raster::LineRenderer;
use casteljau::{
    evaluate_cpu, BezierCurve, Curve, Dim, Error, GammaCubic, Request, Result, Segment,
    Tessellation,
};
use glam::{DVec2, DVec3};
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

/// `casteljau demo`.
pub(crate) fn run(args: DemoArgs) -> Result<Outcome> {
    render(&args.output, args.backend)?;
    Ok(Outcome::Ok)
}

fn render(dir: &Path, backend: Backend) -> Result<(), Error> {
    let start = std::time::Instant::now();
    let layers = scene()?;
    let request = Request::uniform(129);
    std::fs::create_dir_all(dir).map_err(|e| io::io_error(dir, e))?;
    let (width, height) = (1200, 900);
    let all: Vec<Segment> = layers.iter().flat_map(|l| l.segments.clone()).collect();
    let (png, tessellations) = match backend {
        Backend::Gpu => {
            let ctx = GpuContext::headless()?;
            println!("adapter: {}", ctx.describe());
            let engine = Engine::new(&ctx.device)?;
            let renderer = LineRenderer::new(&ctx.device);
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
            let tess: Vec<Tessellation> = layers
                .iter()
                .zip(&gpu)
                .map(|(l, g)| engine.read_tessellation(device, queue, g, &l.segments, &request))
                .collect::<Result<_, Error>>()?;
            let bounds = stream::vertex_bounds(&Tessellation {
                segments: tess.iter().flat_map(|t| t.segments.clone()).collect(),
            });
            let draw: Vec<_> = gpu.iter().zip(&layers).map(|(g, l)| (g, l.color)).collect();
            (
                renderer.draw(&ctx.device, &ctx.queue, &draw, bounds, width, height)?,
                tess,
            )
        }
        Backend::Cpu => {
            let tess: Vec<Tessellation> = layers
                .iter()
                .map(|l| evaluate_cpu(&l.segments, &request))
                .collect::<Result<_, _>>()?;
            let bounds = stream::vertex_bounds(&Tessellation {
                segments: tess.iter().flat_map(|t| t.segments.clone()).collect(),
            });
            let draw: Vec<_> = tess
                .iter()
                .zip(&layers)
                .map(|(t, l)| (t, l.color))
                .collect();
            (io::draw_polylines_cpu(&draw, bounds, width, height), tess)
        }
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
    let ctx = match backend {
        Backend::Gpu => Some(GpuContext::headless()?),
        Backend::Cpu => None,
    };
    let svg = casteljau::raster::parse_svg(SVG, "assets/demo.svg")?;
    let text = casteljau::raster::text_drawing(FONT, "Ubuntu Light (embedded)", TEXT, 64.0)?;
    // One set of fill pipelines for both images (building them dominates on lavapipe).
    let renderer = ctx
        .as_ref()
        .map(|c| casteljau::raster::PathRenderer::new(&c.device))
        .transpose()?;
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
