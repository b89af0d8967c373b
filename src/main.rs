//! The `casteljau` command-line tool: `eval`, `tessellate`, `validate`, `bench` and `demo`.

use casteljau::bench::BenchOptions;
use casteljau::gpu::{render::LineRenderer, Engine, GpuContext};
use casteljau::io;
use casteljau::tolerance::AdaptiveEngine;
use casteljau::tolerance::{flatten_cpu, CapPolicy, FlattenOptions};
use casteljau::validate::{self, ValidateOptions};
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
    /// Run every GPU kernel against the f64 reference; report errors per kernel and degree range.
    /// Exit status 0 when all thresholds hold, 1 when any is exceeded, 2 on bad input or no adapter.
    Validate {
        #[command(flatten)]
        input: InputArgs,
        /// Uniform samples per segment for the uniform kernels.
        #[arg(long, default_value_t = 129)]
        samples: u32,
        /// Forward differencing: steps between exact re-anchoring.
        #[arg(long, default_value_t = casteljau::eval::DEFAULT_CHUNK)]
        chunk: u32,
        /// Adaptive path's tolerance in the curves' units (default: 1e-3 × the median segment size).
        #[arg(long, allow_hyphen_values = true)]
        tolerance: Option<f64>,
        /// Override a threshold: KERNEL=VALUE, relative error for de-casteljau, horner,
        /// forward-classic, forward-chunked; deviation ÷ tolerance for adaptive. Repeatable.
        #[arg(long, value_name = "KERNEL=VALUE")]
        threshold: Vec<String>,
        /// Write the full report as JSON (adapter, versions, every statistic).
        #[arg(long, value_name = "FILE.json")]
        report: Option<PathBuf>,
        /// Write plots: error against degree per kernel, error along t of the worst segments,
        /// adaptive deviation against degree.
        #[arg(long, value_name = "FILE.png")]
        plot: Option<PathBuf>,
    },
    /// Measure segments/s, vertices/s, output GB/s and η for every kernel, against the CPU
    /// reference (one and all threads) and the kurbo and lyon flatteners.
    Bench {
        #[command(flatten)]
        input: InputArgs,
        /// Uniform samples per segment.
        #[arg(long, default_value_t = 64)]
        samples: u32,
        /// Adaptive tolerance in the curves' units.
        #[arg(long, default_value_t = 0.25, allow_hyphen_values = true)]
        tolerance: f64,
        /// Timed runs per row (the median is reported).
        #[arg(long, default_value_t = 5)]
        repeats: usize,
        /// Print the report as JSON on stdout instead of the table.
        #[arg(long)]
        json: bool,
        /// Skip the GPU rows (CPU reference and peers only).
        #[arg(long)]
        no_gpu: bool,
    },
    /// Fill an SVG file, or a line of text in a font, into an anti-aliased PNG: adaptive
    /// tessellation on the GPU, then a stencil-then-cover MSAA fill (or both on the CPU).
    Raster {
        /// SVG file (or use --font and --text).
        #[arg(required_unless_present = "font")]
        input: Option<PathBuf>,
        /// Output PNG.
        #[arg(short, long)]
        output: PathBuf,
        /// Output width in pixels (default: the SVG's width; with only --height, keeps the aspect).
        #[arg(long)]
        width: Option<u32>,
        /// Output height in pixels.
        #[arg(long)]
        height: Option<u32>,
        /// Output size as a multiple of the SVG's size.
        #[arg(long, conflicts_with_all = ["width", "height"], allow_hyphen_values = true)]
        scale: Option<f64>,
        /// Tessellation tolerance in pixels.
        #[arg(long, default_value_t = 0.1, allow_hyphen_values = true)]
        tolerance: f64,
        /// Samples per pixel: 1, 4, 16 or 64.
        #[arg(long, default_value_t = 16)]
        samples_per_pixel: u32,
        /// Background colour (SVG syntax: white, #rrggbb, rgba(...), transparent).
        #[arg(long, default_value = "white")]
        background: String,
        /// Where to compute.
        #[arg(long, value_enum, default_value = "gpu")]
        backend: Backend,
        /// Font file (.ttf or .otf) for --text.
        #[arg(long, conflicts_with = "input", requires = "text")]
        font: Option<PathBuf>,
        /// Text to draw in one line.
        #[arg(long, requires = "font")]
        text: Option<String>,
        /// Font size in pixels per em.
        #[arg(long, default_value_t = 48.0, allow_hyphen_values = true)]
        size: f64,
    },
    /// Render the embedded demo assets: the curves (demo.png, demo.svg), an SVG with arcs and
    /// cubics (svg.png) and a line of text (text.png).
    Demo {
        /// Output folder.
        #[arg(short, long, default_value = "casteljau-demo")]
        output: PathBuf,
        /// Where to compute (the PNG is drawn by a GPU render pipeline on the gpu backend).
        #[arg(long, value_enum, default_value = "gpu")]
        backend: Backend,
    },
}

/// Segments from a file or generated (validate and bench).
#[derive(clap::Args)]
struct InputArgs {
    /// Segments file (JSON, as for `tessellate`); without it, segments are generated.
    file: Option<PathBuf>,
    /// Generate N random segments (validate: 2 000, bench: 100 000 by default).
    #[arg(long, value_name = "N", conflicts_with = "file")]
    random: Option<usize>,
    /// Generator seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Smallest degree generated (default: validate 1, bench = --max-degree).
    #[arg(long)]
    min_degree: Option<usize>,
    /// Largest degree generated (default: validate 31, bench 3).
    #[arg(long)]
    max_degree: Option<usize>,
    /// Fraction of rational segments (weights 0.05–20); `--rational` alone: all (default:
    /// validate 0.5, bench 0).
    #[arg(long, num_args = 0..=1, default_missing_value = "1")]
    rational: Option<f64>,
    /// Dimensions generated, comma-separated (default: validate 2,3, bench 2).
    #[arg(long, value_delimiter = ',')]
    dims: Option<Vec<u32>>,
    /// Control points uniform in offset ± scale per coordinate (default 100).
    #[arg(long, allow_hyphen_values = true)]
    scale: Option<f64>,
    /// Coordinate offset; large offsets are where f32 hurts (default: validate 0, bench 500).
    #[arg(long, allow_hyphen_values = true)]
    offset: Option<f64>,
    /// Fraction of cubics generated as γ-cubics (Isacoff & Bailey) (default: validate 0.25, bench 0).
    #[arg(long)]
    gamma: Option<f64>,
}

/// Per-command defaults of the generator.
struct GenDefaults {
    count: usize,
    min_degree: Option<usize>,
    max_degree: usize,
    rational: f64,
    three_d: bool,
    offset: f64,
    gamma: f64,
    intervals: bool,
}

impl InputArgs {
    /// Read or generate the segments, with a description of where they came from.
    fn load(&self, d: GenDefaults) -> Result<(Vec<Segment>, String), Error> {
        if let Some(f) = &self.file {
            return Ok((io::read_segments(f)?, f.display().to_string()));
        }
        let bad = |name, reason: String| Err(Error::InvalidArgument { name, reason });
        let count = self.random.unwrap_or(d.count);
        if count == 0 || count > 50_000_000 {
            return bad(
                "random",
                format!("need 1 to 50 000 000 segments, got {count}"),
            );
        }
        let max_degree = self.max_degree.unwrap_or(d.max_degree);
        let min_degree = self.min_degree.or(d.min_degree).unwrap_or(max_degree);
        if !(1..=casteljau::MAX_DEGREE).contains(&max_degree)
            || !(1..=max_degree).contains(&min_degree)
        {
            return bad(
                "degree",
                format!(
                    "need 1 ≤ --min-degree ≤ --max-degree ≤ {}, got {min_degree} and {max_degree}",
                    casteljau::MAX_DEGREE
                ),
            );
        }
        let fraction = |name, v: f64| {
            if (0.0..=1.0).contains(&v) {
                Ok(v)
            } else {
                Err(Error::InvalidArgument {
                    name,
                    reason: format!("need a fraction in [0, 1], got {v}"),
                })
            }
        };
        let rational = fraction("rational", self.rational.unwrap_or(d.rational))?;
        let gamma = fraction("gamma", self.gamma.unwrap_or(d.gamma))?;
        let dims = self
            .dims
            .clone()
            .unwrap_or(if d.three_d { vec![2, 3] } else { vec![2] });
        if dims.is_empty() || dims.iter().any(|d| *d != 2 && *d != 3) {
            return bad("dims", format!("need 2, 3 or 2,3, got {dims:?}"));
        }
        let three_d = match (dims.contains(&2), dims.contains(&3)) {
            (true, true) => 0.5,
            (false, true) => 1.0,
            _ => 0.0,
        };
        let scale = self.scale.unwrap_or(100.0);
        let offset = self.offset.unwrap_or(d.offset);
        if !(scale.is_finite() && scale > 0.0 && scale <= 1e30) {
            return bad("scale", format!("need 0 < scale ≤ 1e30, got {scale}"));
        }
        if !(offset.is_finite() && offset.abs() <= 1e30) {
            return bad("offset", format!("need |offset| ≤ 1e30, got {offset}"));
        }
        let mut spec = casteljau::random::RandomSpec::default();
        spec.count = count;
        spec.seed = self.seed;
        spec.min_degree = min_degree;
        spec.max_degree = max_degree;
        spec.rational = rational;
        spec.three_d = three_d;
        spec.scale = scale;
        spec.offset = offset;
        spec.gamma = gamma;
        spec.intervals = d.intervals;
        let source = format!(
            "random (seed {}, degrees {min_degree}–{max_degree}, rational {rational}, dims {dims:?}, coordinates {offset} ± {scale}, γ-cubics {gamma}{})",
            self.seed,
            if d.intervals { ", random intervals" } else { "" }
        );
        Ok((casteljau::random::random_segments(&spec), source))
    }
}

/// A progress bar on stderr; indicatif draws nothing when stderr is not a terminal.
fn progress_bar() -> indicatif::ProgressBar {
    let bar =
        indicatif::ProgressBar::with_draw_target(Some(0), indicatif::ProgressDrawTarget::stderr());
    if let Ok(style) = indicatif::ProgressStyle::with_template(
        "{spinner} [{elapsed_precise}] [{bar:30}] {pos}/{len} {msg}",
    ) {
        bar.set_style(style.progress_chars("=> "));
    }
    bar.enable_steady_tick(std::time::Duration::from_millis(120));
    bar
}

/// Check an output path's extension before any work.
fn require_extension(path: &Path, ext: &str, name: &'static str) -> Result<(), Error> {
    let ok = path
        .extension()
        .is_some_and(|e| e.to_string_lossy().eq_ignore_ascii_case(ext));
    if ok {
        Ok(())
    } else {
        Err(Error::InvalidArgument {
            name,
            reason: format!("{}: expected a .{ext} file", path.display()),
        })
    }
}

/// Parse `KERNEL=VALUE` thresholds into the options.
fn apply_thresholds(list: &[String], options: &mut ValidateOptions) -> Result<(), Error> {
    for item in list {
        let bad = |reason: String| Error::InvalidArgument {
            name: "threshold",
            reason: format!("{item:?}: {reason}"),
        };
        let (kernel, value) = item
            .split_once('=')
            .ok_or_else(|| bad("expected KERNEL=VALUE".into()))?;
        let value: f64 = value
            .trim()
            .parse()
            .map_err(|_| bad("the value is not a number".into()))?;
        let key = kernel.trim().to_lowercase().replace('_', "-");
        let slot = match key.as_str() {
            "de-casteljau" | "decasteljau" => 0,
            "horner" => 1,
            "forward-classic" => 2,
            "forward-chunked" | "forward" => 3,
            "adaptive" => {
                options.adaptive_threshold = value;
                continue;
            }
            _ => return Err(bad(
                "unknown kernel; use de-casteljau, horner, forward-classic, forward-chunked or adaptive".into(),
            )),
        };
        options.thresholds[slot] = Some(value);
    }
    options.validate()
}

/// Outcome of a command: success, or checks that failed (exit 1).
enum Outcome {
    Ok,
    Failed,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(Outcome::Ok) => ExitCode::SUCCESS,
        Ok(Outcome::Failed) => ExitCode::from(1),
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

fn run(cli: Cli) -> Result<Outcome, Error> {
    match cli.command {
        Command::Validate {
            input,
            samples,
            chunk,
            tolerance,
            threshold,
            report,
            plot,
        } => {
            let mut options = ValidateOptions::default();
            options.samples = samples;
            options.chunk = chunk;
            options.tolerance = tolerance;
            apply_thresholds(&threshold, &mut options)?;
            if let Some(p) = &report {
                require_extension(p, "json", "report")?;
            }
            if let Some(p) = &plot {
                require_extension(p, "png", "plot")?;
            }
            let (segments, source) = input.load(GenDefaults {
                count: 2_000,
                min_degree: Some(1),
                max_degree: 31,
                rational: 0.5,
                three_d: true,
                offset: 0.0,
                gamma: 0.25,
                intervals: true,
            })?;
            let ctx = GpuContext::headless()?;
            let bar = progress_bar();
            let result = validate::run(&ctx, &segments, source, &options, &|what, done, total| {
                bar.set_length(total);
                bar.set_position(done);
                bar.set_message(what.to_string());
            });
            bar.finish_and_clear();
            let result = result?;
            print!("{}", result.table());
            if let Some(p) = &report {
                let json = serde_json::to_string_pretty(&result).map_err(|e| io::io_error(p, e))?;
                io::write_atomic(p, json.as_bytes())?;
                eprintln!("wrote {}", p.display());
            }
            if let Some(p) = &plot {
                io::write_atomic(p, &casteljau::plot::validation_png(&result)?)?;
                eprintln!("wrote {}", p.display());
            }
            Ok(if result.pass {
                Outcome::Ok
            } else {
                Outcome::Failed
            })
        }
        Command::Bench {
            input,
            samples,
            tolerance,
            repeats,
            json,
            no_gpu,
        } => {
            let mut options = BenchOptions::default();
            options.samples = samples;
            options.tolerance = tolerance;
            options.repeats = repeats;
            options.gpu = !no_gpu;
            options.validate()?;
            let (segments, source) = input.load(GenDefaults {
                count: 100_000,
                min_degree: None,
                max_degree: 3,
                rational: 0.0,
                three_d: false,
                offset: 500.0,
                gamma: 0.0,
                intervals: false,
            })?;
            let ctx = if no_gpu {
                None
            } else {
                Some(GpuContext::headless()?)
            };
            let bar = progress_bar();
            let result = casteljau::bench::run(
                ctx.as_ref(),
                &segments,
                source,
                &options,
                &|what, done, total| {
                    bar.set_length(total);
                    bar.set_position(done);
                    bar.set_message(what.to_string());
                },
            );
            bar.finish_and_clear();
            let result = result?;
            if json {
                let text = serde_json::to_string_pretty(&result)
                    .map_err(|e| io::io_error(Path::new("<stdout>"), e))?;
                emit(None, format!("{text}\n").as_bytes())?;
            } else {
                print!("{}", result.table());
            }
            Ok(Outcome::Ok)
        }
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
            )?;
            Ok(Outcome::Ok)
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
            emit(common.output.as_deref(), &bytes)?;
            Ok(Outcome::Ok)
        }
        Command::Raster {
            input,
            output,
            width,
            height,
            scale,
            tolerance,
            samples_per_pixel,
            background,
            backend,
            font,
            text,
            size,
        } => {
            require_extension(&output, "png", "output")?;
            let background = casteljau::raster::parse_color(&background)?;
            let drawing = match (&input, &font) {
                (Some(svg), _) => {
                    let text = std::fs::read_to_string(svg).map_err(|e| io::io_error(svg, e))?;
                    casteljau::outline::parse_svg(&text, &svg.display().to_string())?
                }
                (None, Some(f)) => {
                    let data = std::fs::read(f).map_err(|e| io::io_error(f, e))?;
                    casteljau::outline::text_drawing(
                        &data,
                        &f.display().to_string(),
                        text.as_deref().unwrap_or(""),
                        size,
                    )?
                }
                (None, None) => unreachable!("clap requires an input or --font"),
            };
            for w in &drawing.warnings {
                eprintln!("warning: {w}");
            }
            let (w, h) = casteljau::raster::output_size(
                drawing.width,
                drawing.height,
                width,
                height,
                scale,
            )?;
            let mut options = casteljau::raster::RasterOptions::default();
            options.width = w;
            options.height = h;
            options.tolerance = tolerance;
            options.samples_per_pixel = samples_per_pixel;
            options.background = background;
            options.validate()?;
            let start = std::time::Instant::now();
            let ctx = match backend {
                Backend::Gpu => Some(GpuContext::headless()?),
                Backend::Cpu => None,
            };
            let img = casteljau::raster::rasterize(ctx.as_ref(), &drawing, &options)?;
            io::write_atomic(&output, &io::png_bytes(&img)?)?;
            eprintln!(
                "wrote {} ({w}×{h}, {} paths, {} segments) in {:.2?}",
                output.display(),
                drawing.paths.len(),
                drawing.segments().count(),
                start.elapsed()
            );
            Ok(Outcome::Ok)
        }
        Command::Demo { output, backend } => demo(&output, backend).map(|()| Outcome::Ok),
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
    // The raster assets: an SVG with arcs and cubics, and a line of text in the embedded font.
    let ctx = match backend {
        Backend::Gpu => Some(GpuContext::headless()?),
        Backend::Cpu => None,
    };
    let svg = casteljau::outline::parse_svg(casteljau::demo::SVG, "assets/demo.svg")?;
    let text = casteljau::outline::text_drawing(
        casteljau::demo::FONT,
        "Ubuntu Light (embedded)",
        casteljau::demo::TEXT,
        64.0,
    )?;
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
