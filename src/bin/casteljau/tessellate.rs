//! `casteljau eval` and `casteljau tessellate`: uniform or adaptive vertices of a segments file.

use crate::args::{Backend, Common, EvalArgs, MethodArg, TessellateArgs};
use crate::{atomic, emit, io, Outcome};
use casteljau::gpu::{AdaptiveEngine, Engine, GpuContext};
use casteljau::tolerance::{flatten_cpu, CapPolicy, FlattenOptions};
use casteljau::{evaluate_cpu, AttributeSet, Error, Request, Sampling, Segment, Tessellation};

/// Uniform samples on the chosen backend.
fn compute(
    segments: &[Segment],
    request: &Request,
    backend: Backend,
) -> Result<Tessellation, Error> {
    match backend {
        Backend::Cpu => evaluate_cpu(segments, request),
        Backend::Gpu => {
            request.validate(segments)?;
            let ctx = GpuContext::headless()?;
            eprintln!("adapter: {}", ctx.describe());
            let engine = Engine::new(&ctx.device)?;
            engine.evaluate(&ctx.device, &ctx.queue, segments, request)
        }
    }
}

/// Adaptive vertices on the chosen backend.
fn flatten(
    segments: &[Segment],
    options: &FlattenOptions,
    backend: Backend,
) -> Result<Tessellation, Error> {
    options.validate()?;
    let (tess, capped) = match backend {
        Backend::Cpu => {
            let f = flatten_cpu(segments, options)?;
            (f.tessellation, f.capped)
        }
        Backend::Gpu => {
            let ctx = GpuContext::headless()?;
            eprintln!("adapter: {}", ctx.describe());
            let f = AdaptiveEngine::new(&ctx.device)?.flatten(
                &ctx.device,
                &ctx.queue,
                segments,
                options,
            )?;
            (f.tessellation, f.capped)
        }
    };
    for i in capped {
        eprintln!(
            "warning: segment {i}: capped at {} vertices; it may exceed the tolerance",
            options.cap
        );
    }
    Ok(tess)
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
        .chunk(common.chunk);
    let tess = compute(&segments, &request, common.backend)?;
    emit(
        common.output.as_deref(),
        io::to_json(&segments, &tess).as_bytes(),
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
        .chunk(common.chunk)
        .attributes(attributes);
    let tess = match tolerance {
        Some(tol) => {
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
            flatten(&segments, &options, common.backend)?
        }
        None => compute(&segments, &request, common.backend)?,
    };
    let bytes = match ext.as_deref() {
        Some("csv") => io::to_csv(&tess).into_bytes(),
        Some("bin") => io::to_bin(&segments, &tess),
        Some("svg") => io::to_svg(&tess).into_bytes(),
        _ => io::to_json(&segments, &tess).into_bytes(),
    };
    emit(common.output.as_deref(), &bytes)?;
    Ok(Outcome::Ok)
}
