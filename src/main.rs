//! The `casteljau` command-line tool: `eval`, `tessellate` and `demo`.

use casteljau::gpu::{render::LineRenderer, Engine, GpuContext};
use casteljau::io;
use casteljau::tolerance::AdaptiveEngine;
use casteljau::tolerance::{flatten_cpu, CapPolicy, FlattenOptions};
use casteljau::{
    evaluate_cpu, AttributeSet, Error, Method, Request, Sampling, Segment, Tessellation,
};
use clap::{Parser, Subcommand, ValueEnum};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "casteljau",
    version,
    about = "GPU compute tessellation of Bézier curves, checked against an f64 reference"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Clone, Copy, ValueEnum, PartialEq, Eq)]
enum MethodArg {
    /// de Casteljau's algorithm.
    Decasteljau,
    /// Nested Horner form.
    Horner,
    /// Forward differencing, re-anchored every --chunk steps.
    Forward,
    /// Forward differencing with a single anchor per segment.
    ForwardClassic,
}

impl From<MethodArg> for Method {
    fn from(m: MethodArg) -> Self {
        match m {
            MethodArg::Decasteljau => Method::DeCasteljau,
            MethodArg::Horner => Method::Horner,
            MethodArg::Forward => Method::ForwardChunked,
            MethodArg::ForwardClassic => Method::ForwardClassic,
        }
    }
}

#[derive(Clone, Copy, ValueEnum, PartialEq, Eq)]
enum Backend {
    /// WGSL compute kernels through wgpu.
    Gpu,
    /// The f64 CPU reference.
    Cpu,
}

#[derive(clap::Args)]
struct Common {
    /// Segments file (JSON: {"segments": [{"points": [[x,y],...], "weights"?, "interval"?, "gamma"?}]}).
    file: PathBuf,
    /// Evaluation algorithm.
    #[arg(long, value_enum, default_value = "decasteljau")]
    method: MethodArg,
    /// Where to compute.
    #[arg(long, value_enum, default_value = "gpu")]
    backend: Backend,
    /// Forward differencing: steps between exact re-anchoring.
    #[arg(long, default_value_t = casteljau::eval::DEFAULT_CHUNK)]
    chunk: u32,
    /// Output file (default: standard output).
    #[arg(short, long)]
    output: Option<PathBuf>,
}

#[derive(Subcommand)]
enum Command {
    /// Evaluate every segment at N uniform parameters or at given t values; JSON output.
    Eval {
        #[command(flatten)]
        common: Common,
        /// N parameters evenly spaced over each segment's interval, both ends included.
        #[arg(long, conflicts_with = "t", required_unless_present = "t")]
        samples: Option<u32>,
        /// Comma-separated parameter values, each inside every segment's interval.
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
        t: Option<Vec<f64>>,
    },
    /// Tessellate every segment into N vertices; output by extension: .json, .csv, .bin, .svg.
    Tessellate {
        #[command(flatten)]
        common: Common,
        /// Vertices per segment, both ends included.
        #[arg(
            long,
            conflicts_with = "tolerance",
            required_unless_present = "tolerance"
        )]
        samples: Option<u32>,
        /// Adaptive tessellation: largest distance from the curve to the polyline, in the curves'
        /// units (guaranteed; methods decasteljau only).
        #[arg(long, allow_hyphen_values = true)]
        tolerance: Option<f64>,
        /// With --tolerance: most vertices per segment piece.
        #[arg(long, default_value_t = casteljau::tolerance::DEFAULT_CAP)]
        max_vertices: u32,
        /// With --tolerance: return capped segments (listed on stderr) instead of failing.
        #[arg(long)]
        allow_capped: bool,
        /// Per-vertex attributes: comma-separated t, tangent, normal, curvature.
        #[arg(long, default_value = "")]
        attributes: String,
    },
    /// Tessellate the embedded demo curves and write demo.png and demo.svg.
    Demo {
        /// Output folder.
        #[arg(short, long, default_value = "casteljau-demo")]
        output: PathBuf,
        /// Where to compute (the PNG is drawn by a GPU render pipeline on the gpu backend).
        #[arg(long, value_enum, default_value = "gpu")]
        backend: Backend,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}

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

fn flatten(
    segments: &[Segment],
    options: &FlattenOptions,
    backend: Backend,
) -> Result<Tessellation, Error> {
    options.validate()?;
    let (tess, capped) = match backend {
        Backend::Cpu => flatten_cpu(segments, options)?,
        Backend::Gpu => {
            let ctx = GpuContext::headless()?;
            eprintln!("adapter: {}", ctx.describe());
            AdaptiveEngine::new(&ctx.device)?.flatten(&ctx.device, &ctx.queue, segments, options)?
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

fn emit(output: Option<&Path>, bytes: &[u8]) -> Result<(), Error> {
    match output {
        Some(p) => io::write_atomic(p, bytes),
        None => {
            use std::io::Write;
            std::io::stdout()
                .write_all(bytes)
                .map_err(|e| io::io_error(Path::new("<stdout>"), e))
        }
    }
}

fn run(cli: Cli) -> Result<(), Error> {
    match cli.command {
        Command::Eval { common, samples, t } => {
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
            )
        }
        Command::Tessellate {
            common,
            samples,
            tolerance,
            max_vertices,
            allow_capped,
            attributes,
        } => {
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
                            reason: "adaptive tessellation (--tolerance) evaluates by de Casteljau"
                                .into(),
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
            emit(common.output.as_deref(), &bytes)
        }
        Command::Demo { output, backend } => demo(&output, backend),
    }
}

fn demo(dir: &Path, backend: Backend) -> Result<(), Error> {
    let start = std::time::Instant::now();
    let layers = casteljau::demo::scene()?;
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
            let mut encoder = ctx.device.create_command_encoder(&Default::default());
            let gpu: Vec<_> = layers
                .iter()
                .map(|l| engine.record(&ctx.device, &mut encoder, &l.segments, &request))
                .collect::<Result<_, _>>()?;
            ctx.queue.submit([encoder.finish()]);
            let tess: Vec<Tessellation> = layers
                .iter()
                .zip(&gpu)
                .map(|(l, g)| {
                    let data = engine.read_back(&ctx.device, &ctx.queue, g)?;
                    Ok(casteljau::gpu::assemble(&l.segments, &request, g, &data))
                })
                .collect::<Result<_, Error>>()?;
            let bounds = io::bounds(&Tessellation {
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
            let bounds = io::bounds(&Tessellation {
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
    io::write_atomic(&svg_path, io::to_svg(&merged).as_bytes())?;
    for l in &layers {
        println!("  {:>2} segments  {}", l.segments.len(), l.name);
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
