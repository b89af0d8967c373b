//! `casteljau eval` and `casteljau tessellate`: uniform or adaptive vertices of a segments file.

use crate::args::{Backend, Common, EvalArgs, MethodArg, TessellateArgs};
use crate::stream::{self, Evaluator, Flattener, Format, Header, Writer};
use crate::{atomic, emit_with, io, Outcome};
use casteljau::tolerance::{CapPolicy, FlattenOptions};
use casteljau::{AttributeSet, Curve, Error, Request, Sampling, Segment};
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
    } = args;
    if tolerance.is_none() && (max_vertices.is_some() || allow_capped) {
        return Err(Error::InvalidArgument {
            name: if allow_capped { "allow-capped" } else { "max-vertices" },
            reason: "applies to adaptive tessellation (--tolerance) only; --samples gives every segment exactly that many vertices".into(),
        });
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
