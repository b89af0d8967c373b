//! GPU-vs-CPU validation: every GPU kernel against the f64 reference on the same segments and
//! parameters, summarized per kernel and degree range, with thresholds (`casteljau validate`).
//!
//! Errors are measured per sample as |GPU − f64| and reported three ways: absolute, relative to
//! the segment's [`error_scale`], and in f32 ULPs of the reference point's largest coordinate
//! (the rounding step of the numbers the GPU holds there). Each segment contributes its largest
//! error; the 99.9th percentile is taken over those per-segment maxima.

pub mod bench;
pub mod plot;
pub mod random;

use crate::cpu::segment::{Method, Segment};
use crate::error::Num;
use crate::error::{Error, Result};
use crate::eval::{documented_bound, error_scale, evaluate_cpu, Request, Tessellation};
use crate::gpu::{AdaptiveEngine, AdaptiveFrame, GpuContext, UniformEngine, UniformFrame};
use crate::tolerance::{measured_deviation, renumber, CapPolicy, FlattenOptions};
use crate::Curve;
use glam::DVec3;
use rayon::prelude::*;
use serde::Serialize;

/// Degree ranges the summary is split into.
pub const DEGREE_RANGES: [[usize; 2]; 4] = [[1, 3], [4, 7], [8, 15], [16, 31]];

/// Samples between consecutive vertices where the adaptive deviation is measured.
pub const DEVIATION_SAMPLES: usize = 8;

/// Segments listed per kernel among those over the threshold (the count is always complete).
pub const LISTED: usize = 20;

/// The uniform kernels validated, with their report names.
pub const KERNELS: [(Method, &str); 4] = [
    (Method::DeCasteljau, "de_casteljau"),
    (Method::Horner, "horner"),
    (Method::ForwardClassic, "forward_classic"),
    (Method::ForwardChunked, "forward_chunked"),
];

/// The default relative-error threshold of the stable uniform kernels (de Casteljau, Horner,
/// chunked forward differencing): what a user of f32 positions at the segment's scale can expect
/// (de Casteljau and Horner reach ~3e-7 on every degree).
pub const DEFAULT_THRESHOLD: f64 = 1e-5;

/// The default thresholds, in [`KERNELS`] order: [`DEFAULT_THRESHOLD`] for the stable kernels;
/// for classic forward differencing (one anchor per segment, unstable by design: its error grows
/// with the walk's length and the degree) its own a-priori bound per segment
/// ([`documented_bound`]), so that a correct device passes and a regression still fails.
pub const DEFAULT_THRESHOLDS: [Option<f64>; 4] = [
    Some(DEFAULT_THRESHOLD),
    Some(DEFAULT_THRESHOLD),
    None,
    Some(DEFAULT_THRESHOLD),
];

/// Whether the kernel of [`KERNELS`] index `kernel` is the unstable reference (classic forward
/// differencing), reported as such.
pub fn is_unstable_reference(kernel: usize) -> bool {
    KERNELS.get(kernel).map(|k| k.0) == Some(Method::ForwardClassic)
}

/// Report name of the adaptive path.
pub const ADAPTIVE: &str = "adaptive";

/// What to run.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub struct ValidateOptions {
    /// Uniform samples per segment for the uniform kernels (≥ 2).
    pub samples: u32,
    /// Forward differencing re-anchoring interval.
    pub chunk: u32,
    /// Tolerance of the adaptive path, in the curves' units (`None`: 10⁻³ × the median segment
    /// size).
    pub tolerance: Option<f64>,
    /// Relative-error threshold per uniform kernel (in [`KERNELS`] order), by default
    /// [`DEFAULT_THRESHOLDS`]; `None`: the documented bound of each segment
    /// ([`documented_bound`]).
    pub thresholds: [Option<f64>; 4],
    /// Largest allowed adaptive deviation ÷ tolerance (default 1: the guarantee).
    pub adaptive_threshold: f64,
}

impl Default for ValidateOptions {
    fn default() -> Self {
        ValidateOptions {
            samples: 129,
            chunk: crate::eval::AUTO_CHUNK,
            tolerance: None,
            thresholds: DEFAULT_THRESHOLDS,
            adaptive_threshold: 1.0,
        }
    }
}

impl ValidateOptions {
    /// Check the options.
    pub fn validate(&self) -> Result<()> {
        let bad = |name, reason: String| Err(Error::InvalidArgument { name, reason });
        if self.samples < 2 {
            return bad("samples", format!("need at least 2, got {}", self.samples));
        }
        for (t, (_, name)) in self.thresholds.iter().zip(KERNELS) {
            if let Some(t) = t {
                if !(t.is_finite() && *t > 0.0) {
                    return bad(
                        "threshold",
                        format!("{name}: need a finite value > 0, got {}", Num(*t)),
                    );
                }
            }
        }
        if !(self.adaptive_threshold.is_finite() && self.adaptive_threshold > 0.0) {
            return bad(
                "threshold",
                format!(
                    "adaptive: need a finite value > 0, got {}",
                    self.adaptive_threshold
                ),
            );
        }
        if let Some(t) = self.tolerance {
            if !(t.is_finite() && t > 0.0) {
                return bad(
                    "tolerance",
                    format!("need a finite value > 0, got {}", Num(t)),
                );
            }
        }
        Ok(())
    }
}

/// The adapter a run used.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct AdapterReport {
    /// Adapter name.
    pub name: String,
    /// Graphics backend.
    pub backend: String,
    /// Device type (discrete, integrated, CPU, …).
    pub device_type: String,
    /// Driver name.
    pub driver: String,
    /// Driver version text.
    pub driver_info: String,
    /// PCI vendor id.
    pub vendor: u32,
    /// PCI device id.
    pub device: u32,
    /// Whether the device records timestamp queries.
    pub timestamps: bool,
}

impl AdapterReport {
    /// From a context.
    pub fn of(ctx: &GpuContext) -> Self {
        AdapterReport {
            name: ctx.info.name.clone(),
            backend: format!("{:?}", ctx.info.backend),
            device_type: format!("{:?}", ctx.info.device_type),
            driver: ctx.info.driver.clone(),
            driver_info: ctx.info.driver_info.clone(),
            vendor: ctx.info.vendor,
            device: ctx.info.device,
            timestamps: ctx.timestamps,
        }
    }
}

/// Versions of what produced a report.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Versions {
    /// This crate.
    pub casteljau: &'static str,
    /// The wgpu major version it was built against.
    pub wgpu: &'static str,
}

/// The versions of this build.
pub const VERSIONS: Versions = Versions {
    casteljau: env!("CARGO_PKG_VERSION"),
    wgpu: "30",
};

/// Statistics of one kernel over one degree range.
#[derive(Clone, Debug, Default, Serialize, PartialEq)]
pub struct RangeStats {
    /// Inclusive degree range.
    pub degrees: [usize; 2],
    /// Segments in it.
    pub segments: usize,
    /// Largest absolute error.
    pub max_abs: f64,
    /// 99.9th percentile of the per-segment largest absolute errors.
    pub p999_abs: f64,
    /// Largest error relative to the segment size.
    pub max_rel: f64,
    /// 99.9th percentile of the per-segment largest relative errors.
    pub p999_rel: f64,
    /// Largest error in f32 ULPs of the coordinate magnitude.
    pub max_ulps: f64,
    /// 99.9th percentile of the per-segment largest ULP errors.
    pub p999_ulps: f64,
    /// Index (in the input) of the segment with the largest relative error.
    pub worst_segment: Option<usize>,
    /// Segments over the threshold.
    pub exceeding: usize,
    /// Largest documented relative error bound ([`documented_bound`]) of the range's segments:
    /// what the kernel's arithmetic allows, whatever the threshold.
    pub documented_bound: f64,
}

/// A segment over its threshold.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Exceedance {
    /// Input index.
    pub segment: usize,
    /// Its degree.
    pub degree: usize,
    /// Its error (relative, or deviation ÷ tolerance for the adaptive path).
    pub error: f64,
    /// The threshold it exceeded.
    pub threshold: f64,
}

/// One uniform kernel's result.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct KernelReport {
    /// Kernel name ([`KERNELS`]).
    pub kernel: &'static str,
    /// Whether this kernel is the unstable reference (classic forward differencing: one anchor
    /// per segment), shown beside the stable kernels for comparison.
    pub unstable_reference: bool,
    /// "documented bound" or the relative threshold given.
    pub threshold: String,
    /// All segments.
    pub overall: RangeStats,
    /// Per degree range (empty ranges left out).
    pub ranges: Vec<RangeStats>,
    /// Largest relative error per degree (index = degree; 0 where no segment has it).
    pub max_rel_by_degree: Vec<f64>,
    /// The worst segment's relative error at each sample, against its normalized parameter.
    pub worst_along_t: Vec<[f64; 2]>,
    /// The first [`LISTED`] segments over the threshold.
    pub exceeding: Vec<Exceedance>,
    /// Whether every segment is within its threshold.
    pub pass: bool,
}

/// Adaptive statistics over one degree range.
#[derive(Clone, Debug, Default, Serialize, PartialEq)]
pub struct AdaptiveRange {
    /// Inclusive degree range.
    pub degrees: [usize; 2],
    /// Segments in it.
    pub segments: usize,
    /// Lines the GPU produced.
    pub lines_gpu: usize,
    /// Lines the f64 reference produced.
    pub lines_cpu: usize,
    /// Largest measured deviation ÷ tolerance.
    pub max_deviation_over_tolerance: f64,
    /// Its segment.
    pub worst_segment: Option<usize>,
    /// Segments over the threshold.
    pub exceeding: usize,
}

/// The adaptive path's result.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct AdaptiveReport {
    /// Tolerance used.
    pub tolerance: f64,
    /// Deviation ÷ tolerance allowed.
    pub threshold: f64,
    /// All segments.
    pub overall: AdaptiveRange,
    /// Per degree range.
    pub ranges: Vec<AdaptiveRange>,
    /// Largest deviation ÷ tolerance per degree.
    pub max_by_degree: Vec<f64>,
    /// Segments clipped by the vertex cap (not held to the tolerance, listed here).
    pub capped: Vec<usize>,
    /// The first [`LISTED`] segments over the threshold.
    pub exceeding: Vec<Exceedance>,
    /// Why the path did not run (e.g. a tolerance below f32 resolution), if it did not.
    pub not_run: Option<String>,
    /// Whether every segment that ran is within the threshold.
    pub pass: bool,
}

/// Where the segments came from.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct InputReport {
    /// File path or the generator's settings.
    pub source: String,
    /// Segment count.
    pub segments: usize,
    /// Smallest and largest degree.
    pub degrees: [usize; 2],
    /// Rational segments.
    pub rational: usize,
    /// 3D segments.
    pub three_d: usize,
    /// Largest coordinate magnitude of any control point.
    pub max_coordinate: f64,
}

impl InputReport {
    /// Describe `segments`.
    pub fn of(source: String, segments: &[Segment]) -> Self {
        let degrees = segments.iter().map(|s| s.degree());
        InputReport {
            source,
            segments: segments.len(),
            degrees: [
                degrees.clone().min().unwrap_or(0),
                degrees.max().unwrap_or(0),
            ],
            rational: segments
                .iter()
                .filter(|s| matches!(s, Segment::Rational(_)))
                .count(),
            three_d: segments
                .iter()
                .filter(|s| s.dim() == crate::Dim::Three)
                .count(),
            max_coordinate: segments
                .iter()
                .flat_map(|s| s.control_points())
                .map(|p| p.abs().max_element())
                .fold(0.0, f64::max),
        }
    }
}

/// A whole validation run (the `--report` JSON).
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct ValidationReport {
    /// Versions.
    pub versions: Versions,
    /// Adapter.
    pub adapter: AdapterReport,
    /// Input.
    pub input: InputReport,
    /// Uniform samples per segment.
    pub samples: u32,
    /// Forward differencing chunk.
    pub chunk: u32,
    /// Uniform kernels.
    pub kernels: Vec<KernelReport>,
    /// Adaptive path.
    pub adaptive: AdaptiveReport,
    /// One line per failed check.
    pub failures: Vec<String>,
    /// Whether every check held.
    pub pass: bool,
    /// Wall time of the run, seconds.
    pub seconds: f64,
}

/// Progress callback: (what is running, done, total). Called from the running thread.
pub type Progress<'a> = &'a (dyn Fn(&str, u64, u64) + Sync);

/// The size of an f32 ULP at magnitude `m`.
pub fn f32_ulp(m: f64) -> f64 {
    let m = m.abs();
    if m < f64::from(f32::MIN_POSITIVE) {
        return 2f64.powi(-149);
    }
    2f64.powi(m.log2().floor() as i32 - 23)
}

/// The `q` quantile (0…1) of `v` (nearest rank); 0 for an empty slice.
pub(crate) fn quantile(v: &mut [f64], q: f64) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    let k = ((q * v.len() as f64).ceil() as usize).clamp(1, v.len()) - 1;
    *v.select_nth_unstable_by(k, f64::total_cmp).1
}

/// Per segment: largest absolute, relative and ULP error, and the per-sample relative errors.
struct SegmentError {
    abs: f64,
    rel: f64,
    ulps: f64,
}

fn segment_error(seg: &Segment, gpu: &[DVec3], reference: &[DVec3]) -> (SegmentError, Vec<f64>) {
    let scale = error_scale(seg);
    let mut e = SegmentError {
        abs: 0.0,
        rel: 0.0,
        ulps: 0.0,
    };
    let mut along = Vec::with_capacity(reference.len());
    for (g, r) in gpu.iter().zip(reference) {
        let d = (*g - *r).length();
        let d = if d.is_finite() { d } else { f64::INFINITY };
        e.abs = e.abs.max(d);
        e.rel = e.rel.max(d / scale);
        e.ulps = e.ulps.max(d / f32_ulp(r.abs().max_element()));
        along.push(d / scale);
    }
    (e, along)
}

/// Whether `value` is over `bound` (a NaN error counts as over).
fn exceeds(value: f64, bound: f64) -> bool {
    !matches!(
        value.partial_cmp(&bound),
        Some(std::cmp::Ordering::Less | std::cmp::Ordering::Equal)
    )
}

fn in_range(range: [usize; 2], degree: usize) -> bool {
    degree >= range[0] && degree <= range[1]
}

fn range_stats(range: [usize; 2], errors: &[(usize, &SegmentError, bool, f64)]) -> RangeStats {
    let mut abs: Vec<f64> = errors.iter().map(|e| e.1.abs).collect();
    let mut rel: Vec<f64> = errors.iter().map(|e| e.1.rel).collect();
    let mut ulps: Vec<f64> = errors.iter().map(|e| e.1.ulps).collect();
    let max = |v: &[f64]| v.iter().copied().fold(0.0, f64::max);
    RangeStats {
        degrees: range,
        segments: errors.len(),
        max_abs: max(&abs),
        max_rel: max(&rel),
        max_ulps: max(&ulps),
        p999_abs: quantile(&mut abs, 0.999),
        p999_rel: quantile(&mut rel, 0.999),
        p999_ulps: quantile(&mut ulps, 0.999),
        worst_segment: errors
            .iter()
            .max_by(|a, b| a.1.rel.total_cmp(&b.1.rel))
            .map(|e| e.0),
        exceeding: errors.iter().filter(|e| e.2).count(),
        documented_bound: errors.iter().map(|e| e.3).fold(0.0, f64::max),
    }
}

/// Segments validated at a time: the f64 reference, the GPU results and the adaptive vertices of
/// one chunk are held, and only per-segment scalars of the whole input — so memory grows with the
/// segment count by a few hundred bytes per segment, whatever the sample count.
pub const CHUNK: usize = 2048;

/// One uniform kernel's per-segment results, gathered chunk by chunk.
#[derive(Default)]
struct KernelAcc {
    /// Per segment: its errors, the threshold it is held to, and its documented bound.
    per: Vec<(SegmentError, f64, f64)>,
    /// The worst segment so far by relative error, with its errors along t.
    worst: Option<(usize, f64, Vec<f64>)>,
}

impl KernelAcc {
    /// Validate one uniform kernel on a chunk starting at segment `offset`: GPU vs `reference`
    /// (the f64 evaluation at the same parameters), in `frame` (reused chunk after chunk).
    #[allow(clippy::too_many_arguments)]
    fn add(
        &mut self,
        ctx: &GpuContext,
        engine: &UniformEngine,
        frame: &mut UniformFrame,
        chunk: &[Segment],
        offset: usize,
        reference: &Tessellation,
        kernel: usize,
        options: &ValidateOptions,
    ) -> Result<()> {
        let method = KERNELS[kernel].0;
        let request = Request::uniform(options.samples)
            .method(method)
            .chunk(options.chunk);
        let gpu = engine
            .evaluate_unchecked_in(&ctx.device, &ctx.queue, frame, chunk, &request)
            .map_err(|e| renumber(e, offset))?;
        let per: Vec<(SegmentError, f64, f64, Vec<f64>)> = chunk
            .par_iter()
            .zip(&gpu.segments)
            .zip(&reference.segments)
            .map(|((seg, g), r)| {
                let (e, along) = segment_error(seg, &g.points, &r.points);
                let documented = documented_bound(method, seg, options.samples, options.chunk);
                let bound = options.thresholds[kernel].unwrap_or(documented);
                (e, bound, documented, along)
            })
            .collect();
        for (k, (e, bound, documented, along)) in per.into_iter().enumerate() {
            // The last of equal maxima, as `Iterator::max_by` picks.
            let better = self
                .worst
                .as_ref()
                .is_none_or(|w| e.rel.total_cmp(&w.1) != std::cmp::Ordering::Less);
            if better {
                self.worst = Some((offset + k, e.rel, along));
            }
            self.per.push((e, bound, documented));
        }
        Ok(())
    }

    /// The kernel's report over every segment.
    fn finish(
        self,
        segments: &[Segment],
        kernel: usize,
        options: &ValidateOptions,
    ) -> KernelReport {
        let name = KERNELS[kernel].1;
        let per = self.per;
        let flagged: Vec<(usize, &SegmentError, bool, f64)> = per
            .iter()
            .enumerate()
            .map(|(i, (e, bound, documented))| (i, e, exceeds(e.rel, *bound), *documented))
            .collect();
        let ranges: Vec<RangeStats> = DEGREE_RANGES
            .iter()
            .map(|&r| {
                let sub: Vec<_> = flagged
                    .iter()
                    .filter(|e| in_range(r, segments[e.0].degree()))
                    .copied()
                    .collect();
                range_stats(r, &sub)
            })
            .filter(|s| s.segments > 0)
            .collect();
        let lo = segments.iter().map(|s| s.degree()).min().unwrap_or(0);
        let hi = segments.iter().map(|s| s.degree()).max().unwrap_or(0);
        let overall = range_stats([lo, hi], &flagged);
        let mut by_degree = vec![0.0f64; crate::MAX_DEGREE + 1];
        for (seg, (e, _, _)) in segments.iter().zip(&per) {
            let d = seg.degree().min(crate::MAX_DEGREE);
            by_degree[d] = by_degree[d].max(e.rel);
        }
        let worst_along_t = self
            .worst
            .map(|(_, _, along)| {
                let n = along.len().max(2) - 1;
                along
                    .iter()
                    .enumerate()
                    .map(|(k, e)| [k as f64 / n as f64, *e])
                    .collect()
            })
            .unwrap_or_default();
        let exceeding: Vec<Exceedance> = flagged
            .iter()
            .filter(|e| e.2)
            .take(LISTED)
            .map(|e| Exceedance {
                segment: e.0,
                degree: segments[e.0].degree(),
                error: e.1.rel,
                threshold: per[e.0].1,
            })
            .collect();
        KernelReport {
            kernel: name,
            unstable_reference: is_unstable_reference(kernel),
            threshold: options.thresholds[kernel]
                .map_or_else(|| "documented bound".to_string(), |t| format!("{t:e}")),
            pass: overall.exceeding == 0,
            overall,
            ranges,
            max_rel_by_degree: by_degree,
            worst_along_t,
            exceeding,
        }
    }
}

/// The default adaptive tolerance: 10⁻³ × the median segment size ([`error_scale`]).
pub fn default_tolerance(segments: &[Segment]) -> f64 {
    let mut sizes: Vec<f64> = segments
        .iter()
        .map(|s| {
            let p = s.control_points();
            let (lo, hi) = p.iter().fold(
                (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
                |(lo, hi), q| (lo.min(*q), hi.max(*q)),
            );
            (hi - lo).length()
        })
        .collect();
    let m = quantile(&mut sizes, 0.5);
    if m > 0.0 && m.is_finite() {
        1e-3 * m
    } else {
        1e-3
    }
}

/// The adaptive path's per-segment results, gathered chunk by chunk.
struct AdaptiveAcc {
    report: AdaptiveReport,
    engine: AdaptiveEngine,
    /// Reused chunk after chunk.
    frame: AdaptiveFrame,
    /// Per segment: GPU lines, f64 reference lines, deviation ÷ tolerance.
    lines_gpu: Vec<usize>,
    lines_cpu: Vec<usize>,
    dev: Vec<f64>,
}

impl AdaptiveAcc {
    fn new(ctx: &GpuContext, tolerance: f64, options: &ValidateOptions) -> Result<Self> {
        Ok(AdaptiveAcc {
            report: AdaptiveReport {
                tolerance,
                threshold: options.adaptive_threshold,
                overall: AdaptiveRange::default(),
                ranges: Vec::new(),
                max_by_degree: vec![0.0; crate::MAX_DEGREE + 1],
                capped: Vec::new(),
                exceeding: Vec::new(),
                not_run: None,
                pass: true,
            },
            engine: AdaptiveEngine::new(&ctx.device)?,
            frame: AdaptiveFrame::new(),
            lines_gpu: Vec::new(),
            lines_cpu: Vec::new(),
            dev: Vec::new(),
        })
    }

    /// Flatten a chunk starting at segment `offset` on the GPU and with the f64 reference.
    fn add(&mut self, ctx: &GpuContext, chunk: &[Segment], offset: usize) -> Result<()> {
        if self.report.not_run.is_some() {
            return Ok(());
        }
        let tolerance = self.report.tolerance;
        let flatten = FlattenOptions::tolerance(tolerance).on_cap(CapPolicy::Warn);
        let flat =
            self.engine
                .flatten_in(&ctx.device, &ctx.queue, &mut self.frame, chunk, &flatten);
        let gpu = match flat {
            Ok(r) => {
                let capped = r.capped.iter().map(|i| i + offset);
                self.report.capped.extend(capped);
                r.tessellation
            }
            // A tolerance the f32 margins cannot meet is a finding about the input, not a failure.
            Err(e @ Error::Segment { .. }) => {
                self.report.not_run = Some(renumber(e, offset).to_string());
                return Ok(());
            }
            Err(e) => return Err(e),
        };
        // The f64 reference's line counts, in parallel blocks (each block is independent).
        let cpu_lines: Vec<usize> = flatten_cpu_parallel(chunk, &flatten)
            .map_err(|e| renumber(e, offset))?
            .tessellation
            .segments
            .iter()
            .map(|s| s.points.len().saturating_sub(1))
            .collect();
        self.lines_cpu.extend(cpu_lines);
        self.lines_gpu.extend(
            gpu.segments
                .iter()
                .map(|s| s.points.len().saturating_sub(1)),
        );
        let dev: Vec<f64> = chunk
            .par_iter()
            .zip(&gpu.segments)
            .map(|(seg, s)| measured_deviation(seg, s, DEVIATION_SAMPLES) / tolerance)
            .collect();
        self.dev.extend(dev);
        Ok(())
    }

    /// The adaptive report over every segment (empty, with the reason, when it could not run).
    fn finish(self, segments: &[Segment]) -> AdaptiveReport {
        let mut report = self.report;
        if report.not_run.is_some() {
            report.capped.clear();
            return report;
        }
        let (dev, gpu, cpu) = (&self.dev, &self.lines_gpu, &self.lines_cpu);
        let capped = &report.capped;
        let threshold = report.threshold;
        let is_capped = |i: usize| capped.binary_search(&i).is_ok();
        let over = |i: usize| !is_capped(i) && exceeds(dev[i], threshold);
        let stats = |range: [usize; 2]| {
            let idx: Vec<usize> = (0..segments.len())
                .filter(|&i| in_range(range, segments[i].degree()))
                .collect();
            AdaptiveRange {
                degrees: range,
                segments: idx.len(),
                lines_gpu: idx.iter().map(|&i| gpu[i]).sum(),
                lines_cpu: idx.iter().map(|&i| cpu[i]).sum(),
                max_deviation_over_tolerance: idx.iter().map(|&i| dev[i]).fold(0.0, f64::max),
                worst_segment: idx
                    .iter()
                    .copied()
                    .max_by(|&a, &b| dev[a].total_cmp(&dev[b])),
                exceeding: idx.iter().filter(|&&i| over(i)).count(),
            }
        };
        let ranges: Vec<AdaptiveRange> = DEGREE_RANGES
            .iter()
            .map(|&r| stats(r))
            .filter(|s| s.segments > 0)
            .collect();
        let mut overall = stats([0, usize::MAX]);
        let lo = segments.iter().map(|s| s.degree()).min().unwrap_or(0);
        let hi = segments.iter().map(|s| s.degree()).max().unwrap_or(0);
        overall.degrees = [lo, hi];
        let mut max_by_degree = report.max_by_degree.clone();
        for (seg, d) in segments.iter().zip(dev) {
            let k = seg.degree().min(crate::MAX_DEGREE);
            max_by_degree[k] = max_by_degree[k].max(*d);
        }
        let exceeding = (0..segments.len())
            .filter(|&i| over(i))
            .take(LISTED)
            .map(|i| Exceedance {
                segment: i,
                degree: segments[i].degree(),
                error: dev[i],
                threshold,
            })
            .collect();
        report.pass = overall.exceeding == 0;
        report.ranges = ranges;
        report.overall = overall;
        report.max_by_degree = max_by_degree;
        report.exceeding = exceeding;
        report
    }
}

/// Run every kernel on `segments` and compare with the f64 reference.
pub fn run(
    ctx: &GpuContext,
    segments: &[Segment],
    source: String,
    options: &ValidateOptions,
    progress: Progress,
) -> Result<ValidationReport> {
    options.validate()?;
    let start = std::time::Instant::now();
    let chunks = segments.len().div_ceil(CHUNK).max(1) as u64;
    let steps = KERNELS.len() as u64 + 2;
    let total = chunks * steps;
    let engine = UniformEngine::new(&ctx.device)?;
    let tolerance = options
        .tolerance
        .unwrap_or_else(|| default_tolerance(segments));
    let mut adaptive = AdaptiveAcc::new(ctx, tolerance, options)?;
    let mut kernels: Vec<KernelAcc> = KERNELS.iter().map(|_| KernelAcc::default()).collect();
    let mut frame = UniformFrame::new();
    for (c, chunk) in segments.chunks(CHUNK).enumerate() {
        let (offset, at) = (c * CHUNK, c as u64 * steps);
        progress("f64 reference", at, total);
        let reference = evaluate_cpu_parallel(chunk, &Request::uniform(options.samples))
            .map_err(|e| renumber(e, offset))?;
        for (k, acc) in kernels.iter_mut().enumerate() {
            progress(KERNELS[k].1, at + 1 + k as u64, total);
            acc.add(
                ctx, &engine, &mut frame, chunk, offset, &reference, k, options,
            )?;
        }
        drop(reference);
        progress(ADAPTIVE, at + steps - 1, total);
        adaptive.add(ctx, chunk, offset)?;
    }
    progress("done", total, total);
    let kernels: Vec<KernelReport> = kernels
        .into_iter()
        .enumerate()
        .map(|(k, acc)| acc.finish(segments, k, options))
        .collect();
    let adaptive = adaptive.finish(segments);
    let mut failures = Vec::new();
    for k in &kernels {
        if !k.pass {
            let w = k.overall.worst_segment.unwrap_or(0);
            failures.push(format!(
                "{}: {} of {} segments exceed {} (worst: segment {w}, degree {}, relative error {:.3e})",
                k.kernel,
                k.overall.exceeding,
                k.overall.segments,
                if k.threshold == "documented bound" {
                    "the documented bound".to_string()
                } else {
                    format!("the threshold {}", k.threshold)
                },
                segments.get(w).map_or(0, |s| s.degree()),
                k.overall.max_rel
            ));
        }
    }
    if !adaptive.pass {
        failures.push(format!(
            "adaptive: {} of {} segments deviate more than {} × the tolerance {} (worst: segment {}, {:.4} × tolerance)",
            adaptive.overall.exceeding,
            adaptive.overall.segments,
            adaptive.threshold,
            adaptive.tolerance,
            adaptive.overall.worst_segment.unwrap_or(0),
            adaptive.overall.max_deviation_over_tolerance
        ));
    }
    Ok(ValidationReport {
        versions: VERSIONS,
        adapter: AdapterReport::of(ctx),
        input: InputReport::of(source, segments),
        samples: options.samples,
        chunk: options.chunk,
        pass: failures.is_empty(),
        kernels,
        adaptive,
        failures,
        seconds: start.elapsed().as_secs_f64(),
    })
}

/// [`evaluate_cpu`] over blocks of segments on all cores (each segment is independent).
pub fn evaluate_cpu_parallel(segments: &[Segment], request: &Request) -> Result<Tessellation> {
    request.validate(segments)?;
    let parts = segments
        .par_chunks(PARALLEL_BLOCK)
        .enumerate()
        .map(|(b, c)| {
            let offset = b * PARALLEL_BLOCK;
            let sub = match &request.sampling {
                crate::eval::Sampling::PerSegment(v) => request.clone().sampling(
                    crate::eval::Sampling::PerSegment(v[offset..offset + c.len()].to_vec()),
                ),
                _ => request.clone(),
            };
            evaluate_cpu(c, &sub).map_err(|e| renumber(e, offset))
        })
        .collect::<Vec<_>>()
        .into_iter()
        .collect::<Result<Vec<_>>>()?;
    Ok(Tessellation {
        segments: parts.into_iter().flat_map(|t| t.segments).collect(),
    })
}

/// Segments per parallel block of the CPU reference.
const PARALLEL_BLOCK: usize = 256;

/// [`flatten_cpu`](crate::tolerance::flatten_cpu) on all cores: the same result, capped segments and
/// errors numbered in the whole input (the error of the first failing segment, as serially).
pub fn flatten_cpu_parallel(
    segments: &[Segment],
    options: &FlattenOptions,
) -> Result<crate::tolerance::Flattening> {
    options.validate()?;
    // Runs of consecutive segments, each written straight into its own run of the output (no
    // lock, no copy): sixteen runs per thread, for balance, of at least a block each.
    // The entries made on the threads too: 120 bytes a segment, faulted in where written.
    let mut out = Vec::new();
    (0..segments.len())
        .into_par_iter()
        .map(|_| crate::eval::SegmentSamples::default())
        .collect_into_vec(&mut out);
    let run = segments
        .len()
        .div_ceil(16 * rayon::current_num_threads())
        .max(PARALLEL_BLOCK);
    let parts = out
        .par_chunks_mut(run)
        .zip(segments.par_chunks(run))
        .enumerate()
        .map(|(k, (out, segs))| {
            let offset = k * run;
            crate::tolerance::lanes::flatten_into_samples(segs, options, out)
                .map(|capped| capped.into_iter().map(|i| i + offset).collect::<Vec<_>>())
                .map_err(|e| renumber(e, offset))
        })
        .collect::<Vec<_>>();
    let mut capped = Vec::new();
    for part in parts {
        capped.extend(part?);
    }
    Ok(crate::tolerance::Flattening {
        tessellation: Tessellation { segments: out },
        capped,
    })
}

fn ulps(u: f64) -> String {
    if u < 1e5 {
        format!("{u:.1}")
    } else {
        format!("{u:.2e}")
    }
}

impl ValidationReport {
    /// The human-readable summary table.
    pub fn table(&self) -> String {
        use std::fmt::Write;
        let mut s = String::new();
        let _ = writeln!(
            s,
            "adapter: {} ({}, {} {})\ninput: {} — {} segments, degrees {}–{}, {} rational, {} 3D, |coordinates| ≤ {:.3e}\n{} samples per segment (forward chunk {})\n",
            self.adapter.name,
            self.adapter.backend,
            self.adapter.driver,
            self.adapter.driver_info,
            self.input.source,
            self.input.segments,
            self.input.degrees[0],
            self.input.degrees[1],
            self.input.rational,
            self.input.three_d,
            self.input.max_coordinate,
            self.samples,
            if self.chunk == crate::eval::AUTO_CHUNK {
                "automatic, from the error bound".to_string()
            } else {
                self.chunk.to_string()
            }
        );
        let _ = writeln!(
            s,
            "| kernel | degrees | segments | max abs | p99.9 abs | max rel | p99.9 rel | max ULPs | p99.9 ULPs | documented bound (rel) | threshold | worst segment | over threshold |"
        );
        let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|---|---|---|");
        for k in &self.kernels {
            for r in k.ranges.iter().chain(std::iter::once(&k.overall)) {
                let _ =
                    writeln!(
                    s,
                    "| {}{} | {}–{}{} | {} | {:.2e} | {:.2e} | {:.2e} | {:.2e} | {} | {} | {:.2e} | {} | {} | {} |",
                    k.kernel,
                    if k.unstable_reference { " (unstable reference)" } else { "" },
                    r.degrees[0],
                    r.degrees[1],
                    if std::ptr::eq(r, &k.overall) { " (all)" } else { "" },
                    r.segments,
                    r.max_abs,
                    r.p999_abs,
                    r.max_rel,
                    r.p999_rel,
                    ulps(r.max_ulps),
                    ulps(r.p999_ulps),
                    r.documented_bound,
                    k.threshold,
                    r.worst_segment.map_or("–".into(), |w| w.to_string()),
                    r.exceeding
                );
            }
        }
        let a = &self.adaptive;
        let _ = writeln!(s, "\nadaptive, tolerance {:.4e}:", a.tolerance);
        if let Some(why) = &a.not_run {
            let _ = writeln!(s, "  not run: {why}");
        } else {
            let _ = writeln!(
                s,
                "| degrees | segments | lines GPU | lines f64 | GPU / f64 | max deviation / tol | worst segment | over threshold |"
            );
            let _ = writeln!(s, "|---|---|---|---|---|---|---|---|");
            for r in a.ranges.iter().chain(std::iter::once(&a.overall)) {
                let _ = writeln!(
                    s,
                    "| {}–{}{} | {} | {} | {} | {:.3} | {:.4} | {} | {} |",
                    r.degrees[0],
                    r.degrees[1],
                    if std::ptr::eq(r, &a.overall) {
                        " (all)"
                    } else {
                        ""
                    },
                    r.segments,
                    r.lines_gpu,
                    r.lines_cpu,
                    r.lines_gpu as f64 / r.lines_cpu.max(1) as f64,
                    r.max_deviation_over_tolerance,
                    r.worst_segment.map_or("–".into(), |w| w.to_string()),
                    r.exceeding
                );
            }
            if !a.capped.is_empty() {
                let _ = writeln!(
                    s,
                    "  {} segments capped (not held to the tolerance): {:?}",
                    a.capped.len(),
                    &a.capped[..a.capped.len().min(LISTED)]
                );
            }
        }
        if self.pass {
            let _ = writeln!(s, "\nPASS: every kernel within its threshold");
        } else {
            let _ = writeln!(s, "\nFAIL:");
            for f in &self.failures {
                let _ = writeln!(s, "  {f}");
            }
        }
        s
    }
}
