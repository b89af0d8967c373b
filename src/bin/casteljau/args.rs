//! Command-line arguments (clap): one `Args` struct per command.

use crate::io;
use casteljau::{Error, Method, Segment};
use clap::{Parser, Subcommand, ValueEnum};
use std::path::PathBuf;

#[derive(Parser)]
#[command(
    name = "casteljau",
    version,
    about = "GPU compute tessellation of Bézier curves, checked against an f64 reference"
)]
pub(crate) struct Cli {
    #[command(subcommand)]
    pub(crate) command: Command,
}

#[derive(Clone, Copy, ValueEnum, PartialEq, Eq)]
pub(crate) enum MethodArg {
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
pub(crate) enum Backend {
    /// WGSL compute kernels through wgpu.
    Gpu,
    /// The f64 CPU reference.
    Cpu,
}

#[derive(clap::Args)]
pub(crate) struct Common {
    /// Segments file (JSON: {"segments": [{"points": [[x,y],...], "weights"?, "interval"?, "gamma"?}]}).
    pub(crate) file: PathBuf,
    /// Evaluation algorithm.
    #[arg(long, value_enum, default_value = "decasteljau")]
    pub(crate) method: MethodArg,
    /// Where to compute.
    #[arg(long, value_enum, default_value = "gpu")]
    pub(crate) backend: Backend,
    /// Forward differencing: steps between exact re-anchoring (default: per segment, the longest
    /// whose f32 error bound is within 1e-5 relative).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..))]
    pub(crate) chunk: Option<u32>,
    /// Output file (default: standard output).
    #[arg(short, long)]
    pub(crate) output: Option<PathBuf>,
}

#[derive(Subcommand)]
pub(crate) enum Command {
    /// Evaluate every segment at N uniform parameters or at given t values; JSON output.
    Eval(EvalArgs),
    /// Tessellate every segment into N vertices; output by extension: .json, .csv, .bin, .svg.
    Tessellate(TessellateArgs),
    /// Run every GPU kernel against the f64 reference; report errors per kernel and degree range.
    /// Exit status 0 when all thresholds hold, 1 when any is exceeded, 2 on bad input or no adapter.
    Validate(ValidateArgs),
    /// Measure segments/s, vertices/s, output GB/s and η for every kernel, against the CPU
    /// reference (one and all threads) and the kurbo and lyon flatteners.
    Bench(BenchArgs),
    /// Fill an SVG file, or a line of text in a font, into an anti-aliased PNG: adaptive
    /// tessellation on the GPU, then a stencil-then-cover MSAA fill (or both on the CPU).
    Raster(RasterArgs),
    /// Render the embedded demo assets: the curves (demo.png, demo.svg), an SVG with arcs and
    /// cubics (svg.png) and a line of text (text.png).
    Demo(DemoArgs),
}

/// Options of `casteljau eval`.
#[derive(clap::Args)]
#[group(id = "sampling", required = true, multiple = false, args = ["samples", "t"])]
pub(crate) struct EvalArgs {
    #[command(flatten)]
    pub(crate) common: Common,
    /// N parameters evenly spaced over each segment's interval, both ends included.
    #[arg(long, group = "sampling")]
    pub(crate) samples: Option<u32>,
    /// Comma-separated parameter values, each inside every segment's interval.
    #[arg(
        long,
        value_delimiter = ',',
        allow_hyphen_values = true,
        group = "sampling"
    )]
    pub(crate) t: Option<Vec<f64>>,
}

/// Options of `casteljau tessellate`.
#[derive(clap::Args)]
pub(crate) struct TessellateArgs {
    #[command(flatten)]
    pub(crate) common: Common,
    /// Vertices per segment, both ends included.
    #[arg(
        long,
        conflicts_with = "tolerance",
        required_unless_present = "tolerance"
    )]
    pub(crate) samples: Option<u32>,
    /// Adaptive tessellation: largest distance from the curve to the polyline, in the curves'
    /// units (guaranteed; methods decasteljau only).
    #[arg(long, allow_hyphen_values = true)]
    pub(crate) tolerance: Option<f64>,
    /// With --tolerance: most vertices per segment piece (default 65536).
    #[arg(long)]
    pub(crate) max_vertices: Option<u32>,
    /// With --tolerance: return capped segments (listed on stderr) instead of failing.
    #[arg(long)]
    pub(crate) allow_capped: bool,
    /// Per-vertex attributes: comma-separated t, tangent, normal, curvature.
    #[arg(long, default_value = "")]
    pub(crate) attributes: String,
    /// Stroke instead: write the outline polygons of the segments drawn with a pen this wide
    /// (needs --tolerance; .json, .csv or .svg). Segments that join form a subpath, closed when
    /// it ends where it starts.
    #[arg(
        long,
        requires = "tolerance",
        conflicts_with = "samples",
        allow_hyphen_values = true
    )]
    pub(crate) stroke_width: Option<f64>,
    // The stroke options below are checked against --stroke-width in `tessellate::run`: clap
    // drops a `requires` whose target conflicts with an argument given (--samples here), so
    // `--samples 3 --dash 1,1` passed and the dashes were ignored.
    /// With --stroke-width: the join between segments [default: miter].
    #[arg(long, value_enum)]
    pub(crate) join: Option<JoinArg>,
    /// With --stroke-width: miter length ÷ width beyond which a miter becomes a bevel (≥ 1)
    /// [default: 4].
    #[arg(long)]
    pub(crate) miter_limit: Option<f64>,
    /// With --stroke-width: the cap of open ends and dashes [default: butt].
    #[arg(long, value_enum)]
    pub(crate) cap: Option<CapArg>,
    /// With --stroke-width: dash lengths, alternately drawn and skipped (comma-separated).
    #[arg(long, value_delimiter = ',')]
    pub(crate) dash: Vec<f64>,
    /// With --stroke-width: distance into the dash pattern at each subpath's start [default: 0].
    #[arg(long, allow_hyphen_values = true)]
    pub(crate) dash_offset: Option<f64>,
}

/// Stroke joins.
#[derive(Clone, Copy, ValueEnum, PartialEq, Eq)]
pub(crate) enum JoinArg {
    /// Outer edges extended to a point (a bevel past the miter limit).
    Miter,
    /// A circular arc.
    Round,
    /// A straight cut.
    Bevel,
}

/// Stroke caps.
#[derive(Clone, Copy, ValueEnum, PartialEq, Eq)]
pub(crate) enum CapArg {
    /// Cut at the end point.
    Butt,
    /// A half disk.
    Round,
    /// A half square.
    Square,
}

/// Sections of `casteljau bench`.
#[derive(Clone, Copy, ValueEnum, PartialEq, Eq, Debug)]
pub(crate) enum SectionArg {
    /// Uniform kernels, the warm frame and the CPU reference at a fixed sample count.
    Uniform,
    /// Adaptive flattening against the kurbo and lyon flatteners.
    Adaptive,
    /// Stroke expansion against lyon and kurbo.
    Stroke,
}

impl std::fmt::Display for SectionArg {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            SectionArg::Uniform => "uniform",
            SectionArg::Adaptive => "adaptive",
            SectionArg::Stroke => "stroke",
        })
    }
}

/// Options of `casteljau validate`.
#[derive(clap::Args)]
pub(crate) struct ValidateArgs {
    #[command(flatten)]
    pub(crate) input: InputArgs,
    /// Uniform samples per segment for the uniform kernels.
    #[arg(long, default_value_t = 129)]
    pub(crate) samples: u32,
    /// Forward differencing: steps between exact re-anchoring (default: per segment, the longest
    /// whose f32 error bound is within 1e-5 relative).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..))]
    pub(crate) chunk: Option<u32>,
    /// Adaptive path's tolerance in the curves' units (default: 1e-3 × the median segment size).
    #[arg(long, allow_hyphen_values = true)]
    pub(crate) tolerance: Option<f64>,
    /// Override a threshold: KERNEL=VALUE, relative error for de-casteljau, horner,
    /// forward-chunked (default 1e-5 each) and forward-classic (default `bound`: each segment's
    /// documented error bound, as it is the unstable reference); deviation ÷ tolerance for
    /// adaptive (default 1). Repeatable.
    #[arg(long, value_name = "KERNEL=VALUE")]
    pub(crate) threshold: Vec<String>,
    /// Write the full report as JSON (adapter, versions, every statistic).
    #[arg(long, value_name = "FILE.json")]
    pub(crate) report: Option<PathBuf>,
    /// Write plots: error against degree per kernel, error along t of the worst segments,
    /// adaptive deviation against degree.
    #[arg(long, value_name = "FILE.png")]
    pub(crate) plot: Option<PathBuf>,
    /// A long soak: K generated chunks of --random N segments each (seeds --seed, --seed + 1,
    /// …), validated one after the other in the memory of one chunk; one line per chunk, the
    /// worst over all at the end, exit 1 if any chunk fails.
    #[arg(long, value_name = "K", conflicts_with_all = ["file", "report", "plot"])]
    pub(crate) soak: Option<u64>,
}

/// Options of `casteljau bench`.
#[derive(clap::Args)]
pub(crate) struct BenchArgs {
    #[command(flatten)]
    pub(crate) input: InputArgs,
    /// Uniform samples per segment.
    #[arg(long, default_value_t = 64)]
    pub(crate) samples: u32,
    /// Adaptive tolerance in the curves' units.
    #[arg(long, default_value_t = 0.25, allow_hyphen_values = true)]
    pub(crate) tolerance: f64,
    /// Timed runs per row (the median is reported).
    #[arg(long, default_value_t = 5)]
    pub(crate) repeats: usize,
    /// Print the report as JSON on stdout instead of the table.
    #[arg(long)]
    pub(crate) json: bool,
    /// Skip the GPU rows (CPU reference and peers only).
    #[arg(long)]
    pub(crate) no_gpu: bool,
    /// The sections to run, comma-separated (default: all).
    #[arg(long, value_delimiter = ',', default_values_t = [SectionArg::Uniform, SectionArg::Adaptive, SectionArg::Stroke])]
    pub(crate) sections: Vec<SectionArg>,
    /// Real outlines instead of segments, comma-separated: fonts (.ttf, .otf: every glyph of
    /// the font's character map at 64 px per em), SVG files, folders of SVG files (recursively),
    /// or `embedded` (the font the binary embeds).
    #[arg(long, value_delimiter = ',', conflicts_with_all = ["file", "random"])]
    pub(crate) outlines: Vec<PathBuf>,
    /// Shader variants the GPU engines may not pick, comma-separated (cubic, small, blocks,
    /// positions-only, evenly-spaced, polynomial, plane, polynomial-walk, drawing-walk): the
    /// engines run their more general builds instead, to measure what each variant gains on
    /// this device.
    #[arg(long, value_delimiter = ',', value_name = "VARIANT")]
    pub(crate) without: Vec<String>,
}

/// Options of `casteljau raster`.
#[derive(clap::Args)]
pub(crate) struct RasterArgs {
    /// SVG files or folders of them (or use --font and --text). Several inputs, a folder, or an
    /// output ending in `/` render in batch into the output folder, one PNG per SVG.
    #[arg(required_unless_present = "font")]
    pub(crate) input: Vec<PathBuf>,
    /// Output PNG, or the output folder of a batch.
    #[arg(short, long)]
    pub(crate) output: PathBuf,
    /// Output width in pixels (default: the SVG's width, one unit a pixel, rounded and never
    /// stretched; with only --height, keeps the aspect).
    #[arg(long)]
    pub(crate) width: Option<u32>,
    /// Output height in pixels.
    #[arg(long)]
    pub(crate) height: Option<u32>,
    /// Output size as a multiple of the SVG's size.
    #[arg(long, conflicts_with_all = ["width", "height"], allow_hyphen_values = true)]
    pub(crate) scale: Option<f64>,
    /// Tessellation tolerance in pixels.
    #[arg(long, default_value_t = 0.1, allow_hyphen_values = true)]
    pub(crate) tolerance: f64,
    /// Samples per pixel: 1, 4, 16 or 64.
    #[arg(long, default_value_t = 16)]
    pub(crate) samples_per_pixel: u32,
    /// Background colour (SVG syntax: white, #rrggbb, rgba(...), transparent).
    #[arg(long, default_value = "white")]
    pub(crate) background: String,
    /// Where to compute.
    #[arg(long, value_enum, default_value = "gpu")]
    pub(crate) backend: Backend,
    /// Font file (.ttf or .otf) for --text.
    #[arg(long, conflicts_with = "input", requires = "text")]
    pub(crate) font: Option<PathBuf>,
    /// Text to draw in one line.
    #[arg(long, requires = "font", conflicts_with = "input")]
    pub(crate) text: Option<String>,
    /// Font size in pixels per em, for --text [default: 48].
    #[arg(long, allow_hyphen_values = true)]
    pub(crate) size: Option<f64>,
}

/// Options of `casteljau demo`.
#[derive(clap::Args)]
pub(crate) struct DemoArgs {
    /// Output folder.
    #[arg(short, long, default_value = "casteljau-demo")]
    pub(crate) output: PathBuf,
    /// Where to compute (the PNG is drawn by a GPU render pipeline on the gpu backend).
    #[arg(long, value_enum, default_value = "gpu")]
    pub(crate) backend: Backend,
}

/// Segments from a file or generated (validate and bench).
#[derive(clap::Args)]
pub(crate) struct InputArgs {
    /// Segments file (JSON, as for `tessellate`); without it, segments are generated.
    pub(crate) file: Option<PathBuf>,
    /// Generate N random segments (validate: 2 000, bench: 100 000 by default; at most 1 000 000).
    #[arg(long, value_name = "N", conflicts_with = "file")]
    pub(crate) random: Option<usize>,
    /// Generator seed.
    #[arg(long, default_value_t = 1)]
    pub(crate) seed: u64,
    /// Smallest degree generated (default: validate 1, bench = --max-degree).
    #[arg(long)]
    pub(crate) min_degree: Option<usize>,
    /// Largest degree generated (default: validate 31, bench 3).
    #[arg(long)]
    pub(crate) max_degree: Option<usize>,
    /// Fraction of rational segments (weights 0.05–20); `--rational` alone: all (default:
    /// validate 0.5, bench 0).
    #[arg(long, num_args = 0..=1, default_missing_value = "1")]
    pub(crate) rational: Option<f64>,
    /// Dimensions generated, comma-separated (default: validate 2,3, bench 2).
    #[arg(long, value_delimiter = ',')]
    pub(crate) dims: Option<Vec<u32>>,
    /// Control points uniform in offset ± scale per coordinate (default 100).
    #[arg(long, allow_hyphen_values = true)]
    pub(crate) scale: Option<f64>,
    /// Coordinate offset; large offsets are where f32 hurts (default: validate 0, bench 500).
    #[arg(long, allow_hyphen_values = true)]
    pub(crate) offset: Option<f64>,
    /// Fraction of cubics generated as γ-cubics (Isacoff & Bailey) (default: validate 0.25, bench 0).
    #[arg(long)]
    pub(crate) gamma: Option<f64>,
}

/// Per-command defaults of the generator.
pub(crate) struct GenDefaults {
    pub(crate) count: usize,
    /// The most `--random` segments the command holds in this machine's memory, and what to do
    /// instead beyond it.
    pub(crate) max_count: (usize, &'static str),
    pub(crate) min_degree: Option<usize>,
    pub(crate) max_degree: usize,
    pub(crate) rational: f64,
    pub(crate) three_d: bool,
    pub(crate) offset: f64,
    pub(crate) gamma: f64,
    pub(crate) intervals: bool,
}

impl InputArgs {
    /// Read or generate the segments, with a description of where they came from.
    pub(crate) fn load(&self, d: GenDefaults) -> Result<(Vec<Segment>, String), Error> {
        if let Some(f) = &self.file {
            return Ok((io::read_segments(f)?, f.display().to_string()));
        }
        let bad = |name, reason: String| Err(Error::InvalidArgument { name, reason });
        let count = self.random.unwrap_or(d.count);
        let (max, instead) = d.max_count;
        if count == 0 || count > max {
            return bad(
                "random",
                format!("need 1 to {max} segments, got {count}{instead}"),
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
        // Out-of-range values in exponent form where long (1e308, not 309 digits).
        let short = |x: f64| {
            if x.abs() < 1e7 {
                x.to_string()
            } else {
                format!("{x:e}")
            }
        };
        if !(scale.is_finite() && scale > 0.0 && scale <= 1e30) {
            return bad(
                "scale",
                format!("need 0 < scale ≤ 1e30, got {}", short(scale)),
            );
        }
        if !(offset.is_finite() && offset.abs() <= 1e30) {
            return bad(
                "offset",
                format!("need |offset| ≤ 1e30, got {}", short(offset)),
            );
        }
        let mut spec = casteljau::validate::random::RandomSpec::default();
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
        Ok((casteljau::validate::random::random_segments(&spec), source))
    }
}
