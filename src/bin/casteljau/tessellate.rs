//! `casteljau eval` and `casteljau tessellate`: uniform or adaptive vertices of a segments file.

use crate::args::{Backend, CapArg, Common, EvalArgs, JoinArg, MethodArg, TessellateArgs};
use crate::stream::{self, Evaluator, Flattener, Format, Header, Writer};
use crate::{atomic, emit_with, io, Outcome};
use casteljau::stroke::{stroke_cpu, Cap, Join, StrokeOutline, StrokeStyle, Subpath};
use casteljau::tolerance::{CapPolicy, FlattenOptions};
use casteljau::{AttributeSet, Curve, Dim, Error, Request, Sampling, Segment};
use glam::DVec2;
use std::io::Write;
use std::path::Path;

/// Uniform samples on the chosen backend, streamed to `output` (standard output when `None`) in
/// `format`: the request is checked and the backend started before the output is begun.
fn stream_uniform(
    segments: &[Segment],
    request: &Request,
    backend: Backend,
    format: Format,
    output: Option<&Path>,
) -> Result<(), Error> {
    request.validate(segments)?;
    let mut evaluator = Evaluator::new(backend)?;
    evaluator.check(segments, request)?;
    let dim = |i: usize| segments[i].dim();
    let count = |i: usize| request.count(i);
    let header = Header::of_segments(format, request.attributes, segments, &dim, &count);
    emit_with(output, |w, name| {
        let mut out = Writer::begin(w, name, &header)?;
        stream::uniform(&mut evaluator, segments, request, &mut out)?;
        out.finish()
    })
}

/// Adaptive vertices on the chosen backend, streamed to `output` in `format` a batch of segments
/// at a time. The binary format lists every vertex count first, so it flattens twice: once for
/// the counts, once for the vertices.
fn stream_adaptive(
    segments: &[Segment],
    options: &FlattenOptions,
    backend: Backend,
    format: Format,
    output: Option<&Path>,
) -> Result<(), Error> {
    options.validate()?;
    let mut flattener = Flattener::new(backend)?;
    let warn = |capped: &[usize]| {
        for i in capped {
            eprintln!(
                "warning: segment {i}: capped at {} vertices; it may exceed the tolerance",
                options.cap
            );
        }
    };
    let mut counts = Vec::new();
    if format == Format::Bin {
        counts.reserve(segments.len());
        stream::adaptive(&mut flattener, segments, options, &mut |_, f| {
            warn(&f.capped);
            counts.extend(f.tessellation.segments.iter().map(|s| s.points.len()));
            Ok(())
        })?;
    }
    let dim = |i: usize| segments[i].dim();
    let count = |i: usize| counts[i];
    let header = Header::of_segments(format, options.attributes, segments, &dim, &count);
    emit_with(output, |w, name| {
        let mut out = Writer::begin(w, name, &header)?;
        stream::adaptive(&mut flattener, segments, options, &mut |start, f| {
            if format != Format::Bin {
                warn(&f.capped);
            }
            for (k, s) in f.tessellation.segments.iter().enumerate() {
                out.segment(start + k, segments[start + k].dim(), s)?;
            }
            Ok(())
        })?;
        out.finish()
    })
}

/// Check `-o` before any work: a known extension of `formats` (none: JSON), an existing folder,
/// and not the input file. Returns the lower-case extension.
fn check_output(common: &Common, formats: &[&str], hint: &str) -> Result<Option<String>, Error> {
    let Some(out) = &common.output else {
        return Ok(None);
    };
    let ext = out.extension().map(|e| e.to_string_lossy().to_lowercase());
    if let Some(e) = ext.as_deref() {
        if !formats.contains(&e) {
            let list: Vec<String> = formats.iter().map(|f| format!(".{f}")).collect();
            return Err(Error::InvalidArgument {
                name: "output",
                reason: format!(
                    "{}: unknown extension .{e}; use {}{hint}",
                    out.display(),
                    list.join(", ")
                ),
            });
        }
    }
    atomic::check_output(out)?;
    atomic::check_not_input(out, &[&common.file], "output")?;
    Ok(ext)
}

/// `casteljau eval`.
pub(crate) fn eval(args: EvalArgs) -> Result<Outcome, Error> {
    let EvalArgs { common, samples, t } = args;
    check_output(
        &common,
        &["json"],
        " (eval writes JSON; tessellate writes .csv, .bin and .svg)",
    )?;
    let segments = io::read_segments(&common.file)?;
    let sampling = match (samples, t) {
        (Some(n), _) => Sampling::Uniform(n),
        (None, Some(t)) => Sampling::Params(t),
        (None, None) => unreachable!("clap requires --samples or --t"),
    };
    let request = Request::uniform(2)
        .sampling(sampling)
        .method(common.method.into())
        .chunk(common.chunk.unwrap_or(casteljau::eval::AUTO_CHUNK));
    stream_uniform(
        &segments,
        &request,
        common.backend,
        Format::Json,
        common.output.as_deref(),
    )?;
    Ok(Outcome::Ok)
}

/// `casteljau tessellate`.
pub(crate) fn run(args: TessellateArgs) -> Result<Outcome, Error> {
    let TessellateArgs {
        common,
        samples,
        tolerance,
        max_vertices,
        allow_capped,
        attributes,
        stroke_width,
        join,
        miter_limit,
        cap,
        dash,
        dash_offset,
    } = args;
    if let Some(m) = max_vertices.filter(|&m| m < 2) {
        return Err(Error::InvalidArgument {
            name: "max-vertices",
            reason: format!("need at least 2 (both ends of a piece), got {m}"),
        });
    }
    let stroke_options = [
        ("join", join.is_some()),
        ("miter-limit", miter_limit.is_some()),
        ("cap", cap.is_some()),
        ("dash", !dash.is_empty()),
        ("dash-offset", dash_offset.is_some()),
    ];
    if let (None, Some((name, _))) = (
        stroke_width,
        stroke_options.iter().find(|(_, given)| *given),
    ) {
        return Err(Error::InvalidArgument {
            name,
            reason: "applies to strokes: give --stroke-width (and --tolerance)".into(),
        });
    }
    if tolerance.is_none() && (max_vertices.is_some() || allow_capped) {
        return Err(Error::InvalidArgument {
            name: if allow_capped { "allow-capped" } else { "max-vertices" },
            reason: "applies to adaptive tessellation (--tolerance) only; --samples gives every segment exactly that many vertices".into(),
        });
    }
    if let Some(width) = stroke_width {
        let ext = check_output(
            &common,
            &["json", "csv", "svg"],
            " (stroke outlines are polygons, not vertex lists)",
        )?;
        if !attributes.is_empty() {
            return Err(Error::InvalidArgument {
                name: "attributes",
                reason: "stroke outlines have positions only".into(),
            });
        }
        let segments = io::read_segments(&common.file)?;
        let style = StrokeStyle::width(width)
            .join(match join.unwrap_or(JoinArg::Miter) {
                JoinArg::Miter => Join::Miter,
                JoinArg::Round => Join::Round,
                JoinArg::Bevel => Join::Bevel,
            })
            .cap(match cap.unwrap_or(CapArg::Butt) {
                CapArg::Butt => Cap::Butt,
                CapArg::Round => Cap::Round,
                CapArg::Square => Cap::Square,
            })
            .miter_limit(miter_limit.unwrap_or(casteljau::stroke::DEFAULT_MITER_LIMIT))
            .dash(&dash, dash_offset.unwrap_or(0.0));
        let options = FlattenOptions::tolerance(tolerance.unwrap_or(f64::NAN))
            .cap(max_vertices.unwrap_or(casteljau::tolerance::DEFAULT_CAP))
            .on_cap(if allow_capped {
                CapPolicy::Warn
            } else {
                CapPolicy::Error
            });
        let outline = stroke_cpu(&subpaths(&segments)?, &style, &options)?;
        for i in &outline.capped {
            eprintln!(
                "warning: segment {i}: capped at {} vertices; the stroke may exceed the tolerance",
                options.cap
            );
        }
        emit_with(common.output.as_deref(), |w, name| {
            write_outline(w, ext.as_deref(), &outline).map_err(|e| io::io_error(Path::new(name), e))
        })?;
        return Ok(Outcome::Ok);
    }
    let ext = check_output(&common, &["json", "csv", "bin", "svg"], "")?;
    let segments = io::read_segments(&common.file)?;
    let attributes = AttributeSet::parse(&attributes)?;
    let request = Request::uniform(samples.unwrap_or(2))
        .method(common.method.into())
        .chunk(common.chunk.unwrap_or(casteljau::eval::AUTO_CHUNK))
        .attributes(attributes);
    let format = Format::from_extension(ext.as_deref());
    let output = common.output.as_deref();
    let Some(tol) = tolerance else {
        return stream_uniform(&segments, &request, common.backend, format, output)
            .map(|()| Outcome::Ok);
    };
    if common.method != MethodArg::Decasteljau {
        return Err(Error::InvalidArgument {
            name: "method",
            reason: "adaptive tessellation (--tolerance) evaluates by de Casteljau".into(),
        });
    }
    let options = FlattenOptions::tolerance(tol)
        .cap(max_vertices.unwrap_or(casteljau::tolerance::DEFAULT_CAP))
        .on_cap(if allow_capped {
            CapPolicy::Warn
        } else {
            CapPolicy::Error
        })
        .attributes(attributes);
    stream_adaptive(&segments, &options, common.backend, format, output)?;
    Ok(Outcome::Ok)
}

/// The segments of a file as stroke subpaths: a segment that starts where the previous one ends
/// (within 10⁻⁹ of the coordinates' size) continues its subpath, which is closed when it ends
/// where it starts. 3D segments are refused, naming the segment.
fn subpaths(segments: &[Segment]) -> Result<Vec<Subpath>, Error> {
    let mut out: Vec<Subpath> = Vec::new();
    let mut end: Option<DVec2> = None;
    for (i, s) in segments.iter().enumerate() {
        if s.dim() != Dim::Two {
            return Err(Error::InvalidArgument {
                name: "segment",
                reason: "strokes need 2D segments".into(),
            }
            .in_segment(i));
        }
        let a = s.eval(s.interval().0).truncate();
        let b = s.eval(s.interval().1).truncate();
        let close = |p: DVec2, q: DVec2| {
            (p - q).length() <= 1e-9 * p.abs().max(q.abs()).max_element().max(1.0)
        };
        match (end, out.last_mut()) {
            (Some(e), Some(sub)) if close(e, a) => sub.segments.push(s.clone()),
            _ => out.push(Subpath::open(vec![s.clone()])),
        }
        end = Some(b);
    }
    for sub in &mut out {
        let (a, b) = (&sub.segments[0], &sub.segments[sub.segments.len() - 1]);
        let first = a.eval(a.interval().0).truncate();
        let last = b.eval(b.interval().1).truncate();
        sub.closed = sub.segments.len() > 1 && first == last;
    }
    Ok(out)
}

/// Write stroke outline rings: JSON `{"fill_rule": "nonzero", "rings": [[[x, y], …], …]}`, CSV
/// `ring,vertex,x,y`, or an SVG path filled with the non-zero rule.
fn write_outline(
    w: &mut dyn Write,
    ext: Option<&str>,
    outline: &StrokeOutline,
) -> std::io::Result<()> {
    let mut w = std::io::BufWriter::new(w);
    match ext {
        Some("csv") => {
            writeln!(w, "ring,vertex,x,y")?;
            for (r, ring) in outline.rings.iter().enumerate() {
                for (k, p) in ring.iter().enumerate() {
                    writeln!(w, "{r},{k},{},{}", p.x, p.y)?;
                }
            }
        }
        Some("svg") => {
            let (lo, hi) = outline.rings.iter().flatten().fold(
                (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY)),
                |(lo, hi), p| (lo.min(*p), hi.max(*p)),
            );
            let (lo, size) = if lo.x <= hi.x {
                (lo, (hi - lo).max(DVec2::splat(1e-9)))
            } else {
                (DVec2::ZERO, DVec2::ONE)
            };
            writeln!(
                w,
                r#"<svg xmlns="http://www.w3.org/2000/svg" viewBox="{} {} {} {}">"#,
                lo.x, lo.y, size.x, size.y
            )?;
            write!(w, r#"<path fill-rule="nonzero" d=""#)?;
            for ring in &outline.rings {
                for (k, p) in ring.iter().enumerate() {
                    write!(w, "{}{} {} ", if k == 0 { "M" } else { "L" }, p.x, p.y)?;
                }
                write!(w, "Z ")?;
            }
            writeln!(w, r#""/>"#)?;
            writeln!(w, "</svg>")?;
        }
        _ => {
            write!(w, r#"{{"fill_rule": "nonzero", "rings": ["#)?;
            for (r, ring) in outline.rings.iter().enumerate() {
                write!(w, "{}[", if r == 0 { "" } else { ", " })?;
                for (k, p) in ring.iter().enumerate() {
                    write!(w, "{}[{}, {}]", if k == 0 { "" } else { ", " }, p.x, p.y)?;
                }
                write!(w, "]")?;
            }
            writeln!(w, "]}}")?;
        }
    }
    w.flush()
}
