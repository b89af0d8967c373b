//! `casteljau eval` and `casteljau tessellate`: uniform or adaptive vertices of a segments file.

use crate::args::{Backend, EvalArgs, MethodArg, TessellateArgs};
use crate::{emit, io, Outcome};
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

/// `casteljau eval`.
pub(crate) fn eval(args: EvalArgs) -> Result<Outcome, Error> {
    let EvalArgs { common, samples, t } = args;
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
    let segments = io::read_segments(&common.file)?;
    let attributes = AttributeSet::parse(&attributes)?;
    let request = Request::uniform(samples.unwrap_or(2))
        .method(common.method.into())
        .chunk(common.chunk)
        .attributes(attributes);
    let ext = common
        .output
        .as_ref()
        .and_then(|p| p.extension())
        .map(|e| e.to_string_lossy().to_lowercase());
    if let Some(e) = ext.as_deref() {
        if !["json", "csv", "bin", "svg"].contains(&e) {
            return Err(Error::InvalidArgument {
                name: "output",
                reason: format!("unknown extension .{e}; use .json, .csv, .bin or .svg"),
            });
        }
    }
    let tess = match tolerance {
        Some(tol) => {
            if common.method != MethodArg::Decasteljau {
                return Err(Error::InvalidArgument {
                    name: "method",
                    reason: "adaptive tessellation (--tolerance) evaluates by de Casteljau".into(),
                });
            }
            let options = FlattenOptions::tolerance(tol)
                .cap(max_vertices)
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
