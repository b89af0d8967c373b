//! Throughput of every kernel against the CPU reference and the peers (`casteljau bench`; the
//! criterion benches in `benches/throughput.rs` time a few rows on their own).
//!
//! GPU rows are timed with timestamp queries where the device has them (the work between two
//! marks; uploads and read-backs excluded) and always by wall clock (record, submit, wait). The
//! bandwidth ratio η compares a kernel's output bandwidth with that of the trivial write kernel
//! (`shaders/fill.wgsl`) writing the same number of vertices, timed in alternation with the
//! kernel, repeat by repeat: a shared machine whose load drifts during the run slows both alike.

use super::random::{random_segments, RandomSpec};
use crate::cpu::segment::{Method, Segment};
use crate::error::Num;
use crate::error::{Error, Result};
use crate::eval::{evaluate_cpu, Request};
use crate::gpu::{
    AdaptiveEngine, AdaptiveFrame, GpuContext, GpuTimer, PackedCurve, UniformEngine, UniformFrame,
};
use crate::tolerance::{flatten_cpu, greedy_chords, measured_deviation, FlattenOptions};
use crate::validate::{evaluate_cpu_parallel, AdapterReport, Versions, VERSIONS};
use crate::{Curve, Dim, Tessellation};
use glam::{DVec2, DVec3};
use rayon::prelude::*;
use serde::Serialize;
use std::time::Instant;

mod peers;
pub use peers::*;
mod strokes;
pub use strokes::*;
#[cfg(test)]
mod tests;

/// Bytes of one output vertex (`vec4<f32>` position).
pub const VERTEX_BYTES: u64 = 16;

/// Curves whose deviation is measured for the adaptive rows.
pub const DEVIATION_CHECK: usize = 200;

/// What to run.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub struct BenchOptions {
    /// Uniform samples per segment.
    pub samples: u32,
    /// Adaptive tolerance, in the curves' units.
    pub tolerance: f64,
    /// Timed repetitions per row (the median is reported).
    pub repeats: usize,
    /// Forward differencing chunk.
    pub chunk: u32,
    /// Run the GPU rows.
    pub gpu: bool,
    /// The sections of the table to run, in the table's order whatever the order here.
    pub sections: Vec<Section>,
    /// The shader variants the GPU engines may pick (all by default; turn one off to measure
    /// what it gains).
    pub variants: crate::gpu::Variants,
}

/// A section of the bench's table.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Section {
    /// Uniform kernels at a fixed sample count (and the warm-frame row), the CPU reference's
    /// de Casteljau on one and all threads.
    Uniform,
    /// Adaptive flattening to the tolerance: casteljau on the GPU and in f64, kurbo, `lyon_geom`.
    Adaptive,
    /// Stroke expansion: casteljau on the GPU and in f64, lyon's `StrokeTessellator`,
    /// `kurbo::stroke`.
    Stroke,
}

impl Section {
    /// Every section, in the table's order.
    pub const ALL: [Section; 3] = [Section::Uniform, Section::Adaptive, Section::Stroke];
}

impl Default for BenchOptions {
    fn default() -> Self {
        BenchOptions {
            samples: 64,
            tolerance: 0.25,
            repeats: 5,
            chunk: crate::eval::AUTO_CHUNK,
            gpu: true,
            sections: Section::ALL.to_vec(),
            variants: crate::gpu::Variants::ALL,
        }
    }
}

impl BenchOptions {
    /// Check the options.
    pub fn validate(&self) -> Result<()> {
        let bad = |name, reason: String| Err(Error::InvalidArgument { name, reason });
        if self.samples < 2 {
            return bad("samples", format!("need at least 2, got {}", self.samples));
        }
        if !(self.tolerance.is_finite() && self.tolerance > 0.0) {
            return bad(
                "tolerance",
                format!("need a finite value > 0, got {}", Num(self.tolerance)),
            );
        }
        if !(1..=MAX_REPEATS).contains(&self.repeats) {
            return bad(
                "repeats",
                format!("need 1 to {MAX_REPEATS}, got {}", self.repeats),
            );
        }
        if self.sections.is_empty() {
            return bad("sections", "need at least one section".into());
        }
        Ok(())
    }
}

/// Pixel-like random segments of the bench: control points in 500 ± 100, interval [0, 1].
pub fn bench_segments(
    count: usize,
    degree: usize,
    rational: f64,
    three_d: f64,
    seed: u64,
) -> Vec<Segment> {
    random_segments(&RandomSpec {
        count,
        seed,
        min_degree: degree,
        max_degree: degree,
        rational,
        three_d,
        intervals: false,
        scale: 100.0,
        offset: 500.0,
        ..Default::default()
    })
}

/// One measured row.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct BenchRow {
    /// "uniform", "frame" (a renderer's warm frame) or "adaptive".
    pub section: &'static str,
    /// What ran.
    pub name: String,
    /// "gpu" or "cpu".
    pub backend: &'static str,
    /// CPU threads used (1 for GPU rows: the recording thread).
    pub threads: usize,
    /// "gpu timestamps" or "wall".
    pub timing: &'static str,
    /// Median seconds by that timing.
    pub seconds: f64,
    /// Median wall-clock seconds (GPU rows: record + submit + wait, no read-back).
    pub wall_seconds: f64,
    /// Segments per second (by `seconds`).
    pub segments_per_s: f64,
    /// Vertices written.
    pub vertices: u64,
    /// Vertices per second (by `seconds`).
    pub vertices_per_s: f64,
    /// Output bandwidth, GB/s, counting [`VERTEX_BYTES`] per vertex (by `seconds`).
    pub output_gb_per_s: f64,
    /// Output bandwidth ÷ the trivial write kernel's, timed in alternation with this row's
    /// kernel (GPU uniform and frame rows).
    pub eta: Option<f64>,
    /// Lines per curve (adaptive rows).
    pub lines_per_curve: Option<f64>,
    /// Worst deviation ÷ tolerance measured on the first [`DEVIATION_CHECK`] curves.
    pub worst_deviation_over_tolerance: Option<f64>,
    /// Lines on the first [`DEVIATION_CHECK`] curves ÷ those of the greedy farthest-chord
    /// flattening ([`greedy_chords`], near-optimal) at the same tolerance.
    pub lines_vs_greedy: Option<f64>,
    /// Warm-frame rows: median CPU seconds of `prepare` + `record` + submit; the GPU adaptive
    /// row: of `AdaptiveEngine::prepare` (piece planning and upload); the GPU stroke row: of
    /// `StrokeEngine::prepare`.
    pub cpu_seconds: Option<f64>,
    /// Warm-frame rows: GPU objects the engine created over the timed frames (0 when reused).
    pub gpu_objects_created: Option<u64>,
}

/// The machine a run was on.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct MachineReport {
    /// CPU model (Linux `/proc/cpuinfo`; "unknown" elsewhere).
    pub cpu: String,
    /// Hardware threads available.
    pub threads: usize,
    /// Operating system.
    pub os: &'static str,
}

impl MachineReport {
    /// This machine.
    pub fn this() -> Self {
        let cpu = std::fs::read_to_string("/proc/cpuinfo")
            .ok()
            .and_then(|s| {
                s.lines()
                    .find(|l| l.starts_with("model name"))
                    .and_then(|l| l.split(':').nth(1))
                    .map(|m| m.trim().to_string())
            })
            .unwrap_or_else(|| "unknown".into());
        MachineReport {
            cpu,
            threads: rayon::current_num_threads(),
            os: std::env::consts::OS,
        }
    }
}

/// A whole bench run (`--json`).
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct BenchReport {
    /// Versions.
    pub versions: Versions,
    /// Machine.
    pub machine: MachineReport,
    /// Adapter (absent when the GPU rows were not run).
    pub adapter: Option<AdapterReport>,
    /// Input description.
    pub input: String,
    /// Segments.
    pub segments: usize,
    /// Uniform samples per segment.
    pub samples: u32,
    /// Adaptive tolerance.
    pub tolerance: f64,
    /// Repetitions per row.
    pub repeats: usize,
    /// Rows.
    pub rows: Vec<BenchRow>,
    /// Remarks (rows left out and why, timing fallbacks).
    pub notes: Vec<String>,
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Most timed runs per row.
pub const MAX_REPEATS: usize = 1000;

/// Time `f` `repeats` times after one warm-up; medians of (timed, wall) seconds, and the
/// last run's output.
fn timed<T>(
    repeats: usize,
    mut f: impl FnMut() -> Result<(Option<f64>, T)>,
) -> Result<(Option<f64>, f64, T)> {
    f()?;
    let (mut gpu, mut wall) = (Vec::new(), Vec::new());
    let mut last = None;
    for _ in 0..repeats {
        // The last run's output freed first (outside the timing): each run reuses its memory,
        // as a renderer's frames do, instead of faulting in fresh pages beside it.
        drop(last.take());
        let t = Instant::now();
        let (g, out) = f()?;
        wall.push(t.elapsed().as_secs_f64());
        if let Some(g) = g {
            gpu.push(g);
        }
        last = Some(out);
    }
    let gpu = (!gpu.is_empty()).then(|| median(gpu));
    Ok((gpu, median(wall), last.expect("repeats ≥ 1")))
}

/// Median GPU seconds (where timed) and median wall seconds.
type Times = (Option<f64>, f64);

/// [`timed`] for a GPU run `f`, with `reference` run before each of its runs: the medians of
/// both, from the same minutes of the run, the reference's first.
fn timed_against(
    repeats: usize,
    reference: &mut dyn FnMut() -> Result<Option<f64>>,
    mut f: impl FnMut() -> Result<Option<f64>>,
) -> Result<(Times, Times)> {
    reference()?;
    f()?;
    let (mut ref_gpu, mut ref_wall) = (Vec::new(), Vec::new());
    let (mut gpu, mut wall) = (Vec::new(), Vec::new());
    for _ in 0..repeats {
        let t = Instant::now();
        ref_gpu.extend(reference()?);
        ref_wall.push(t.elapsed().as_secs_f64());
        let t = Instant::now();
        gpu.extend(f()?);
        wall.push(t.elapsed().as_secs_f64());
    }
    let median_of = |v: Vec<f64>| (!v.is_empty()).then(|| median(v));
    Ok((
        (median_of(ref_gpu), median(ref_wall)),
        (median_of(gpu), median(wall)),
    ))
}

fn wait(device: &wgpu::Device) -> Result<()> {
    device
        .poll(wgpu::PollType::wait_indefinitely())
        .map(|_| ())
        .map_err(|e| Error::Gpu(e.to_string()))
}

#[allow(clippy::too_many_arguments)]
fn row(
    section: &'static str,
    name: impl Into<String>,
    backend: &'static str,
    threads: usize,
    timestamps: Option<f64>,
    wall: f64,
    segments: usize,
    vertices: u64,
) -> BenchRow {
    let (timing, seconds) = match timestamps {
        Some(s) => ("gpu timestamps", s),
        None => ("wall", wall),
    };
    let seconds = seconds.max(1e-9);
    BenchRow {
        section,
        name: name.into(),
        backend,
        threads,
        timing,
        seconds,
        wall_seconds: wall,
        segments_per_s: segments as f64 / seconds,
        vertices,
        vertices_per_s: vertices as f64 / seconds,
        output_gb_per_s: (vertices * VERTEX_BYTES) as f64 / seconds / 1e9,
        eta: None,
        lines_per_curve: None,
        worst_deviation_over_tolerance: None,
        lines_vs_greedy: None,
        cpu_seconds: None,
        gpu_objects_created: None,
    }
}

fn worst_deviation(
    segments: &[Segment],
    polylines: &[Vec<DVec3>],
    ts: Option<&Tessellation>,
    tol: f64,
) -> f64 {
    let n = DEVIATION_CHECK.min(segments.len());
    (0..n)
        .into_par_iter()
        .map(|i| match ts {
            Some(t) => measured_deviation(&segments[i], &t.segments[i], 8),
            None => polyline_deviation(&segments[i], &polylines[i]),
        })
        .reduce(|| 0.0, f64::max)
        / tol
}

/// Uniform GPU kernels measured, with their row names.
const UNIFORM_METHODS: [(Method, &str); 4] = [
    (Method::DeCasteljau, "de Casteljau"),
    (Method::Horner, "Horner"),
    (Method::ForwardChunked, "forward differencing, chunked"),
    (Method::ForwardClassic, "forward differencing, classic"),
];

/// One bench run's inputs and the rows measured so far.
struct Runner<'a> {
    segments: &'a [Segment],
    options: &'a BenchOptions,
    progress: Progress<'a>,
    step: u64,
    threads: usize,
    rows: Vec<BenchRow>,
    notes: Vec<String>,
    /// The trivial write kernel's seconds timed in alternation with each η row, by row.
    references: Vec<(String, f64)>,
}

/// Record into one encoder between the timer's timestamps (where there is a timer) and submit,
/// without waiting.
fn submit_timed(
    ctx: &GpuContext,
    timer: Option<&GpuTimer>,
    record: impl FnOnce(&mut wgpu::CommandEncoder),
) {
    let mut encoder = ctx.device.create_command_encoder(&Default::default());
    if let Some(t) = timer {
        t.begin(&mut encoder);
    }
    record(&mut encoder);
    if let Some(t) = timer {
        t.end(&mut encoder);
    }
    ctx.queue.submit([encoder.finish()]);
}

/// A time for the notes: milliseconds, and how they were taken.
fn timing_note(gpu: Option<f64>, wall: f64) -> String {
    match gpu {
        Some(g) => format!("{:.3} ms (GPU timestamps)", g * 1e3),
        None => format!("{:.3} ms (wall)", wall * 1e3),
    }
}

/// Record `record` between the timer's marks, submit and wait; GPU seconds when timed.
fn run_gpu(
    ctx: &GpuContext,
    timer: Option<&GpuTimer>,
    record: impl FnOnce(&mut wgpu::CommandEncoder),
) -> Result<Option<f64>> {
    submit_timed(ctx, timer, record);
    wait(&ctx.device)?;
    timer.map(|t| t.seconds(&ctx.device)).transpose()
}

impl Runner<'_> {
    fn tick(&mut self, what: &str) {
        (self.progress)(what, self.step, 25);
        self.step += 1;
    }

    fn request(&self, m: Method) -> Request {
        Request::uniform(self.options.samples)
            .method(m)
            .chunk(self.options.chunk)
    }

    fn vertices(&self) -> u64 {
        self.segments.len() as u64 * u64::from(self.options.samples)
    }

    /// A row of `vertices` measured as (GPU seconds, wall seconds).
    fn row(
        &self,
        section: &'static str,
        name: &str,
        backend: &'static str,
        threads: usize,
        (g, w): (Option<f64>, f64),
        vertices: u64,
    ) -> BenchRow {
        row(
            section,
            name,
            backend,
            threads,
            g,
            w,
            self.segments.len(),
            vertices,
        )
    }

    /// The trivial write kernel, every uniform kernel and a renderer's warm frame on the GPU.
    fn gpu_uniform(&mut self, ctx: &GpuContext) -> Result<()> {
        let (device, queue) = (&ctx.device, &ctx.queue);
        let engine = UniformEngine::with_options(
            device,
            crate::gpu::EngineOptions::default().variants(self.options.variants),
        )?;
        let timer = GpuTimer::new(device, queue);
        if timer.is_none() {
            self.notes
                .push("the adapter has no timestamp queries: GPU rows are wall-clock times".into());
        }
        let (repeats, vertices) = (self.options.repeats, self.vertices());
        self.tick("GPU trivial write kernel");
        let fill_vertices = u32::try_from(vertices).map_err(|_| Error::InvalidArgument {
            name: "count",
            reason: format!("{vertices} vertices exceed one buffer of the fill kernel"),
        })?;
        let mut fill_frame = UniformFrame::new();
        let (g, w, ()) = timed(repeats, || {
            engine.prepare_fill(device, queue, &mut fill_frame, fill_vertices);
            Ok((
                run_gpu(ctx, timer.as_ref(), |e| engine.record(e, &fill_frame))?,
                (),
            ))
        })?;
        let fill = self.row(
            "uniform",
            "trivial write kernel (fill)",
            "gpu",
            1,
            (g, w),
            vertices,
        );
        let fill_seconds = fill.seconds;
        self.rows.push(BenchRow {
            eta: Some(1.0),
            ..fill
        });
        // η: each kernel against the trivial kernel run before each of its repeats, in a frame
        // of its own (the same buffers every time).
        let mut frame = UniformFrame::new();
        let mut trivial = || {
            engine.prepare_fill(device, queue, &mut fill_frame, fill_vertices);
            run_gpu(ctx, timer.as_ref(), |e| engine.record(e, &fill_frame))
        };
        for (m, name) in UNIFORM_METHODS {
            self.tick(name);
            let req = self.request(m);
            let (reference, (g, w)) = timed_against(repeats, &mut trivial, || {
                engine.prepare(device, queue, &mut frame, self.segments, &req)?;
                run_gpu(ctx, timer.as_ref(), |e| engine.record(e, &frame))
            })?;
            let r = self.row("uniform", name, "gpu", 1, (g, w), vertices);
            let fill = self.reference(name, reference, vertices);
            self.rows.push(BenchRow {
                eta: Some(r.output_gb_per_s / fill.output_gb_per_s),
                ..r
            });
        }
        self.warm_frame(ctx, (&engine, &mut frame), timer.as_ref(), &mut trivial)?;
        self.vec2_rows(ctx, &engine, timer.as_ref(), fill_vertices)?;
        let times: Vec<String> = std::mem::take(&mut self.references)
            .into_iter()
            .map(|(name, s)| format!("{name} {:.1} ms", s * 1e3))
            .collect();
        self.notes.push(format!(
            "η: the trivial write kernel timed before each repeat of each row took {} (its own row: {:.1} ms)",
            times.join(", "),
            fill_seconds * 1e3
        ));
        Ok(())
    }

    /// The uniform kernels storing positions as vec2 ([`PositionFormat::Vec2`]: 8 bytes a
    /// vertex), each timed in alternation with the trivial write kernel storing vec2, where
    /// every segment is 2D.
    fn vec2_rows(
        &mut self,
        ctx: &GpuContext,
        engine: &UniformEngine,
        timer: Option<&GpuTimer>,
        fill_vertices: u32,
    ) -> Result<()> {
        use crate::gpu::PositionFormat;
        let (device, queue) = (&ctx.device, &ctx.queue);
        if self.segments.iter().any(|s| s.dim() != crate::Dim::Two) {
            self.notes
                .push("vec2 positions rows left out: the input has 3D segments".into());
            return Ok(());
        }
        let (repeats, vertices) = (self.options.repeats, self.vertices());
        let vec2 = || UniformFrame::new().with_positions(PositionFormat::Vec2);
        let (mut fill_frame, mut frame) = (vec2(), vec2());
        let mut trivial = || {
            engine.prepare_fill(device, queue, &mut fill_frame, fill_vertices);
            run_gpu(ctx, timer, |e| engine.record(e, &fill_frame))
        };
        for (m, name) in UNIFORM_METHODS {
            let name = format!("{name}, vec2 positions");
            self.tick(&name);
            let req = self.request(m);
            let (reference, (g, w)) = timed_against(repeats, &mut trivial, || {
                engine.prepare(device, queue, &mut frame, self.segments, &req)?;
                run_gpu(ctx, timer, |e| engine.record(e, &frame))
            })?;
            let half = |r: BenchRow| BenchRow {
                output_gb_per_s: r.output_gb_per_s / 2.0,
                ..r
            };
            let r = half(self.row("uniform", &name, "gpu", 1, (g, w), vertices));
            let fill = half(self.reference(&name, reference, vertices));
            self.rows.push(BenchRow {
                eta: Some(r.output_gb_per_s / fill.output_gb_per_s),
                ..r
            });
        }
        self.notes.push(
            "vec2 positions: the same kernels storing x, y only (UniformFrame::with_positions(PositionFormat::Vec2), 8 bytes a vertex, half the stores); output GB/s counts those bytes, and η is against the trivial write kernel storing vec2 too".into(),
        );
        Ok(())
    }

    /// A renderer's warm adaptive frames for drawing, packed curves in: the host's time per
    /// curve of prepare + record + submit (issue 33's measure), on the bench's curves and on
    /// the same curves turned in turn into lines, quadratics, cubics and conics (one frame of
    /// every kind), where they pack.
    fn adaptive_host_rows(
        &mut self,
        ctx: &GpuContext,
        engine: &AdaptiveEngine,
        timer: Option<&GpuTimer>,
        flatten: &FlattenOptions,
    ) -> Result<()> {
        let (device, queue) = (&ctx.device, &ctx.queue);
        let Ok(cubics) = self
            .segments
            .iter()
            .map(PackedCurve::try_from)
            .collect::<Result<Vec<_>>>()
        else {
            self.notes
                .push("no adaptive warm-frame rows: the input does not pack".into());
            return Ok(());
        };
        // Kind by index: a line (as its midpoint quadratic), a quadratic, the cubic, a conic.
        let mixed: Vec<PackedCurve> = cubics
            .iter()
            .enumerate()
            .map(|(i, c)| {
                let [p0, p1, _, p3] = c.points;
                let mid = [(p0[0] + p3[0]) * 0.5, (p0[1] + p3[1]) * 0.5];
                match i % 4 {
                    0 => PackedCurve::quadratic(p0, mid, p3),
                    1 => PackedCurve::quadratic(p0, p1, p3),
                    2 => *c,
                    _ => PackedCurve::rational_quadratic([p0, p1, p3], [1.0, 0.7, 1.0]),
                }
            })
            .collect();
        for (input, curves) in [("packed curves", &cubics), ("mixed kinds", &mixed)] {
            let name = format!(
                "adaptive warm frame for drawing: prepare ({input}) + record, host time per curve"
            );
            self.tick(&name);
            // Vertices from a frame that keeps them, outside the timing.
            let mut kept = AdaptiveFrame::new();
            engine.prepare(device, queue, &mut kept, curves, flatten)?;
            run_gpu(ctx, None, |e| engine.record(e, &kept))?;
            let vertices: u64 = engine
                .read_back(device, queue, &kept)?
                .tessellation
                .segments
                .iter()
                .map(|s| s.points.len() as u64)
                .sum();
            drop(kept);
            let mut frame = AdaptiveFrame::for_drawing();
            engine.prepare(device, queue, &mut frame, curves, flatten)?;
            run_gpu(ctx, None, |e| engine.record(e, &frame))?;
            let before = engine.stats();
            let mut cpu = Vec::new();
            let (g, w, ()) = timed(self.options.repeats, || {
                let start = Instant::now();
                engine.prepare(device, queue, &mut frame, curves, flatten)?;
                submit_timed(ctx, timer, |e| engine.record(e, &frame));
                cpu.push(start.elapsed().as_secs_f64());
                wait(device)?;
                Ok((timer.map(|t| t.seconds(device)).transpose()?, ()))
            })?;
            let created = (engine.stats() - before).total();
            let cpu = median(cpu);
            self.notes.push(format!(
                "{name}: {:.0} ns per curve on the host ({} curves, {:.3} ms)",
                cpu / curves.len().max(1) as f64 * 1e9,
                curves.len(),
                cpu * 1e3
            ));
            let r = self.row("frame", &name, "gpu", 1, (g, w), vertices);
            self.rows.push(BenchRow {
                cpu_seconds: Some(cpu),
                gpu_objects_created: Some(created),
                ..r
            });
        }
        Ok(())
    }

    /// The trivial write kernel's row for `vertices` written in `times`, timed in alternation
    /// with the kernel of row `name` (kept for the notes).
    fn reference(&mut self, name: &str, times: Times, vertices: u64) -> BenchRow {
        let r = self.row("uniform", "trivial write kernel", "gpu", 1, times, vertices);
        self.references.push((name.to_string(), r.seconds));
        r
    }

    /// A renderer's warm frame: packed input into reused buffers, then de Casteljau; the CPU
    /// time of prepare + record + submit and the GPU objects created (0 when reused).
    fn warm_frame(
        &mut self,
        ctx: &GpuContext,
        (engine, frame): (&UniformEngine, &mut UniformFrame),
        timer: Option<&GpuTimer>,
        trivial: &mut dyn FnMut() -> Result<Option<f64>>,
    ) -> Result<()> {
        let (device, queue) = (&ctx.device, &ctx.queue);
        let curves = match self
            .segments
            .iter()
            .map(PackedCurve::try_from)
            .collect::<Result<Vec<_>>>()
        {
            Ok(c) => c,
            Err(e) => {
                self.notes
                    .push(format!("no warm-frame row: the input does not pack ({e})"));
                return Ok(());
            }
        };
        self.tick("GPU warm frame");
        let req = self.request(Method::DeCasteljau);
        // The frame of the rows above, as a renderer keeps one: warm once, then timed.
        engine.prepare(device, queue, frame, &curves, &req)?;
        let before = engine.stats();
        let mut cpu = Vec::new();
        let (reference, (g, w)) = timed_against(self.options.repeats, trivial, || {
            let start = Instant::now();
            engine.prepare(device, queue, frame, &curves, &req)?;
            submit_timed(ctx, timer, |e| engine.record(e, frame));
            cpu.push(start.elapsed().as_secs_f64());
            wait(device)?;
            timer.map(|t| t.seconds(device)).transpose()
        })?;
        let created = (engine.stats() - before).total();
        let name = "warm frame: prepare (packed curves) + record, de Casteljau";
        let r = self.row("frame", name, "gpu", 1, (g, w), self.vertices());
        let fill = self.reference("warm frame", reference, self.vertices());
        self.rows.push(BenchRow {
            eta: Some(r.output_gb_per_s / fill.output_gb_per_s),
            cpu_seconds: Some(median(cpu)),
            gpu_objects_created: Some(created),
            ..r
        });
        Ok(())
    }

    /// The f64 reference on one thread and on all.
    fn cpu_uniform(&mut self) -> Result<()> {
        let req = self.request(Method::DeCasteljau);
        let segments = self.segments;
        let repeats = self.options.repeats;
        self.tick("CPU reference, 1 thread");
        let (_, w, _) = timed(repeats, || Ok((None, evaluate_cpu(segments, &req)?)))?;
        let r = self.row(
            "uniform",
            "f64 reference, de Casteljau",
            "cpu",
            1,
            (None, w),
            self.vertices(),
        );
        self.rows.push(r);
        self.tick("CPU reference, all threads");
        let (_, w, _) = timed(repeats, || {
            Ok((None, evaluate_cpu_parallel(segments, &req)?))
        })?;
        let r = self.row(
            "uniform",
            "f64 reference, de Casteljau",
            "cpu",
            self.threads,
            (None, w),
            self.vertices(),
        );
        self.rows.push(r);
        Ok(())
    }

    /// An adaptive row with its line counts and measured deviation.
    /// `lines` per curve, `(greedy, deviation)`: the greedy count of the checked curves and the
    /// worst deviation measured on them.
    fn adaptive_row(
        &self,
        name: &str,
        backend: &'static str,
        threads: usize,
        timing: (Option<f64>, f64),
        lines: &[usize],
        (greedy, deviation): (usize, f64),
    ) -> BenchRow {
        // One entry of `lines` per segment of the row's input (the peers may take a subset).
        let n = lines.len();
        let check = DEVIATION_CHECK.min(n);
        let total: u64 = lines.iter().map(|&l| l as u64 + 1).sum();
        let mut r = self.row("adaptive", name, backend, threads, timing, total);
        r.lines_per_curve = Some((total - n as u64) as f64 / n.max(1) as f64);
        r.worst_deviation_over_tolerance = Some(deviation);
        r.lines_vs_greedy =
            Some(lines[..check].iter().sum::<usize>() as f64 / greedy.max(1) as f64);
        r
    }

    /// [`Runner::adaptive_row`] of casteljau's tessellation `t` of `segments`: its lines and
    /// its worst deviation, against the `greedy` count.
    #[allow(clippy::too_many_arguments)]
    fn tessellation_row(
        &self,
        name: &str,
        backend: &'static str,
        threads: usize,
        timing: (Option<f64>, f64),
        segments: &[Segment],
        t: &Tessellation,
        greedy: usize,
    ) -> BenchRow {
        let lines: Vec<usize> = t
            .segments
            .iter()
            .map(|s| s.points.len().saturating_sub(1))
            .collect();
        let dev = worst_deviation(segments, &[], Some(t), self.options.tolerance);
        self.adaptive_row(name, backend, threads, timing, &lines, (greedy, dev))
    }

    /// [`Runner::tessellation_row`] of a CPU row on one thread, `w` seconds by wall clock.
    fn one_thread_row(
        &self,
        name: &str,
        w: f64,
        segments: &[Segment],
        t: &Tessellation,
        greedy: usize,
    ) -> BenchRow {
        self.tessellation_row(name, "cpu", 1, (None, w), segments, t, greedy)
    }

    /// Adaptive tessellation on the GPU, in f64 (one and all threads) and by the peers.
    fn adaptive(&mut self, ctx: Option<&GpuContext>) -> Result<()> {
        let (segments, tol) = (self.segments, self.options.tolerance);
        let flatten = FlattenOptions::tolerance(tol);
        let check = DEVIATION_CHECK.min(segments.len());
        // A segment over the vertex cap fails the casteljau rows: fail before the greedy
        // reference, which would place such a segment's chords one by one (`bench --scale
        // 4294967296` took minutes before its error).
        flatten_cpu(&segments[..check], &flatten)?;
        let greedy: usize = segments[..check]
            .par_iter()
            .map(|s| greedy_chords(s, tol))
            .sum();
        let ours = |r: &Self, name, backend, threads, g, w, t: &Tessellation| {
            r.tessellation_row(name, backend, threads, (g, w), segments, t, greedy)
        };
        if let Some(ctx) = ctx {
            self.tick("GPU adaptive");
            let (device, queue) = (&ctx.device, &ctx.queue);
            let engine = AdaptiveEngine::with_options(
                device,
                crate::gpu::EngineOptions::default().variants(self.options.variants),
            )?;
            let timer = GpuTimer::new(device, queue);
            // What a renderer runs: a frame for drawing (vertices and draw arguments). The
            // lines and deviations are read back from a frame that keeps the parameters, timed
            // for a note.
            let mut frame = AdaptiveFrame::for_drawing();
            let mut kept = AdaptiveFrame::new();
            let mut prepare = Vec::new();
            let (g, w, ()) = timed(self.options.repeats, || {
                let start = Instant::now();
                engine.prepare(device, queue, &mut frame, segments, &flatten)?;
                prepare.push(start.elapsed().as_secs_f64());
                Ok((
                    run_gpu(ctx, timer.as_ref(), |e| engine.record(e, &frame))?,
                    (),
                ))
            })?;
            // What a renderer sends: the same curves packed in f32 (where they all pack),
            // planned straight from them; the host's time alone.
            let packed: Option<Vec<PackedCurve>> = segments
                .iter()
                .map(|s| PackedCurve::try_from(s).ok())
                .collect();
            if let Some(curves) = packed {
                let mut packed_prepare = Vec::new();
                for _ in 0..self.options.repeats {
                    let start = Instant::now();
                    engine.prepare(device, queue, &mut frame, &curves, &flatten)?;
                    packed_prepare.push(start.elapsed().as_secs_f64());
                    run_gpu(ctx, None, |e| engine.record(e, &frame))?;
                }
                self.notes.push(format!(
                    "casteljau adaptive, GPU: the host's prepare from the same curves as PackedCurve (prepare with packed curves, what a renderer sends; f32 points) takes {:.3} ms, from Segment (the row) {:.3} ms",
                    median(packed_prepare) * 1e3,
                    median(prepare.clone()) * 1e3
                ));
            }
            drop(frame);
            let (kept_gpu, kept_wall, ()) = timed(self.options.repeats, || {
                engine.prepare(device, queue, &mut kept, segments, &flatten)?;
                Ok((
                    run_gpu(ctx, timer.as_ref(), |e| engine.record(e, &kept))?,
                    (),
                ))
            })?;
            self.notes.push(format!(
                "casteljau adaptive, GPU: a frame that keeps every vertex's parameter (AdaptiveFrame::new, for read-back) takes {}; the row is a frame for drawing (AdaptiveFrame::for_drawing)",
                timing_note(kept_gpu, kept_wall)
            ));
            if segments.iter().all(|s| s.dim() == Dim::Two) {
                let vec2 = crate::gpu::PositionFormat::Vec2;
                let mut two = AdaptiveFrame::for_drawing().with_positions(vec2);
                let (g2, w2, ()) = timed(self.options.repeats, || {
                    engine.prepare(device, queue, &mut two, segments, &flatten)?;
                    Ok((
                        run_gpu(ctx, timer.as_ref(), |e| engine.record(e, &two))?,
                        (),
                    ))
                })?;
                self.notes.push(format!(
                    "casteljau adaptive, GPU: the frame for drawing with vec2 positions (AdaptiveFrame::with_positions(PositionFormat::Vec2), 8 bytes a vertex) takes {} against the row's {}",
                    timing_note(g2, w2),
                    timing_note(g, w)
                ));
            }
            let tess = engine.read_back(device, queue, &kept)?.tessellation;
            let r = ours(self, "casteljau adaptive", "gpu", 1, g, w, &tess);
            // The host's part: piece planning in f64 and the upload (`AdaptiveEngine::prepare`).
            self.rows.push(BenchRow {
                cpu_seconds: Some(median(prepare)),
                ..r
            });
            self.adaptive_host_rows(ctx, &engine, timer.as_ref(), &flatten)?;
        }
        let repeats = self.options.repeats;
        // The f64 rows at the widest SIMD lanes of this CPU, and one forced to scalar lanes
        // (the SIMD gain); their chords are the same, bit for bit.
        let lanes = crate::tolerance::simd_lanes(flatten.simd);
        self.notes.push(format!(
            "casteljau adaptive, f64: plane quadratics and cubics walk side by side in SIMD lanes, {} ({lanes} lane{} a vector, 4 vectors in flight){}",
            crate::tolerance::simd_name(lanes),
            if lanes == 1 { "" } else { "s" },
            if lanes > 1 {
                "; the scalar lanes row forces one lane a vector (the same chords, bit for bit)"
            } else {
                ""
            }
        ));
        let wide_name = "casteljau adaptive, f64";
        self.tick("CPU adaptive, 1 thread");
        let (_, w, tess) = timed(repeats, || {
            Ok((None, flatten_cpu(segments, &flatten)?.tessellation))
        })?;
        self.rows
            .push(ours(self, wide_name, "cpu", 1, None, w, &tess));
        if lanes > 1 {
            self.tick("CPU adaptive, 1 thread, scalar");
            let scalar = flatten.simd(crate::tolerance::SimdLanes::AtMost(1));
            let (_, w, tess) = timed(repeats, || {
                Ok((None, flatten_cpu(segments, &scalar)?.tessellation))
            })?;
            self.rows.push(ours(
                self,
                "casteljau adaptive, f64, scalar lanes",
                "cpu",
                1,
                None,
                w,
                &tess,
            ));
        }
        self.tick("CPU adaptive, all threads");
        let (_, w, tess) = timed(repeats, || {
            Ok((
                None,
                super::flatten_cpu_parallel(segments, &flatten)?.tessellation,
            ))
        })?;
        self.rows
            .push(ours(self, wide_name, "cpu", self.threads, None, w, &tess));
        self.peers(greedy)
    }

    /// `kurbo::flatten` and `lyon_geom` at the same tolerance, where they apply.
    fn peers(&mut self, greedy: usize) -> Result<()> {
        let (all, tol) = (self.segments, self.options.tolerance);
        let taken: Vec<Segment> = all
            .iter()
            .filter(|s| peer_supported(s) && s.interval() == (0.0, 1.0))
            .cloned()
            .collect();
        if taken.is_empty() {
            self.notes.push(
                "kurbo and lyon_geom rows left out: they flatten 2D polynomial quadratics and cubics on [0, 1] only".into(),
            );
            return Ok(());
        }
        let (segments, greedy) = if taken.len() == all.len() {
            (all, greedy)
        } else {
            self.notes.push(format!(
                "kurbo and lyon_geom rows: the {} of {} segments they take (2D polynomial quadratics and cubics on [0, 1]; not lines, conics or higher degrees), so their curves/s and lines are over those",
                taken.len(),
                all.len()
            ));
            let check = DEVIATION_CHECK.min(taken.len());
            let greedy = taken[..check]
                .par_iter()
                .map(|s| greedy_chords(s, tol))
                .sum();
            (&taken[..], greedy)
        };
        if taken.len() != all.len() {
            // casteljau on the same segments as the peers: the like-for-like row.
            self.tick("CPU adaptive, the peers' segments");
            let flatten = FlattenOptions::tolerance(tol);
            let (_, w, tess) = timed(self.options.repeats, || {
                Ok((None, flatten_cpu(segments, &flatten)?.tessellation))
            })?;
            let r = self.one_thread_row(
                "casteljau adaptive, f64 (the peers' segments)",
                w,
                segments,
                &tess,
                greedy,
            );
            self.rows.push(r);
        }
        type Peer = fn(&Segment, f64) -> Option<Vec<DVec3>>;
        for (name, f) in [
            ("kurbo::flatten", kurbo_flatten as Peer),
            ("lyon_geom", lyon_flatten),
        ] {
            self.tick(name);
            let (_, w, out) = timed(self.options.repeats, || {
                let polylines: Vec<_> = segments
                    .iter()
                    .map(|s| f(s, tol).unwrap_or_default())
                    .collect();
                Ok((None, polylines))
            })?;
            let lines: Vec<usize> = out.iter().map(|p| p.len().saturating_sub(1)).collect();
            let dev = worst_deviation(segments, &out, None, tol);
            let r = self.adaptive_row(name, "cpu", 1, (None, w), &lines, (greedy, dev));
            self.rows.push(r);
        }
        self.one_buffer_rows(segments, greedy)
    }

    /// casteljau and `lyon_geom` on the peers' segments, each writing every curve's vertices
    /// into one buffer kept from run to run (what a renderer or a rasterizer does: no
    /// allocation per curve).
    fn one_buffer_rows(&mut self, segments: &[Segment], greedy: usize) -> Result<()> {
        let (tol, repeats) = (self.options.tolerance, self.options.repeats);
        self.tick("CPU adaptive, into one buffer");
        let flatten = FlattenOptions::tolerance(tol);
        let mut flat = crate::tolerance::Polylines::new();
        let (_, w, ()) = timed(repeats, || {
            crate::tolerance::flatten_cpu_into(segments, &flatten, &mut flat)?;
            Ok((None, ()))
        })?;
        let tess = Tessellation {
            segments: (0..flat.len()).filter_map(|i| flat.samples(i)).collect(),
        };
        let name = "casteljau adaptive, f64, into one buffer";
        let r = self.one_thread_row(name, w, segments, &tess, greedy);
        self.rows.push(r);
        self.tick("CPU adaptive, into one buffer, all threads");
        let threads = self.threads;
        let (_, w, ()) = timed(repeats, || {
            crate::tolerance::flatten_cpu_into_parallel(segments, &flatten, threads, &mut flat)?;
            Ok((None, ()))
        })?;
        let tess = Tessellation {
            segments: (0..flat.len()).filter_map(|i| flat.samples(i)).collect(),
        };
        let name = "casteljau adaptive, f64, into one buffer, all threads";
        let r = self.tessellation_row(name, "cpu", threads, (None, w), segments, &tess, greedy);
        self.rows.push(r);
        self.tick("lyon_geom, into one buffer");
        let (mut points, mut ranges) = (Vec::new(), Vec::new());
        let (_, w, ()) = timed(repeats, || {
            lyon_flatten_into(segments, tol, &mut points, &mut ranges);
            Ok((None, ()))
        })?;
        let out: Vec<Vec<DVec3>> = ranges.iter().map(|r| points[r.clone()].to_vec()).collect();
        let lines: Vec<usize> = out.iter().map(|p| p.len().saturating_sub(1)).collect();
        let dev = worst_deviation(segments, &out, None, tol);
        let r = self.adaptive_row(
            "lyon_geom, into one buffer",
            "cpu",
            1,
            (None, w),
            &lines,
            (greedy, dev),
        );
        self.rows.push(r);
        self.notes.push(
            "into one buffer: casteljau (tolerance::flatten_cpu_into) and lyon_geom each write every curve's vertices into one buffer kept from run to run, like for like; the other rows give each curve a vector of its own (lyon_geom's grows as it pushes), which is most of lyon_geom's time there; the all-threads row is tolerance::flatten_cpu_into_parallel (threads take runs of 2048 curves; the other threads' runs, written into buffers of their own, are appended to the shared ones by the calling thread between its own runs)".into(),
        );
        Ok(())
    }
}

/// Measure every row on `segments`.
pub fn run(
    ctx: Option<&GpuContext>,
    segments: &[Segment],
    input: String,
    options: &BenchOptions,
    progress: Progress,
) -> Result<BenchReport> {
    options.validate()?;
    let ctx = ctx.filter(|_| options.gpu);
    let mut runner = Runner {
        segments,
        options,
        progress,
        step: 0,
        threads: rayon::current_num_threads(),
        rows: Vec::new(),
        notes: Vec::new(),
        references: Vec::new(),
    };
    let run = |s| options.sections.contains(&s);
    if run(Section::Uniform) {
        if let Some(ctx) = ctx {
            runner.gpu_uniform(ctx)?;
        }
        runner.cpu_uniform()?;
    }
    if run(Section::Adaptive) {
        runner.adaptive(ctx)?;
    }
    if run(Section::Stroke) {
        runner.strokes(ctx)?;
    }
    runner.tick("done");
    let off = options.variants.off();
    if !off.is_empty() && ctx.is_some() {
        runner.notes.push(format!(
            "shader variants turned off (the engines ran their general builds instead): {}",
            off.join(", ")
        ));
    }
    Ok(BenchReport {
        versions: VERSIONS,
        machine: MachineReport::this(),
        adapter: ctx.map(AdapterReport::of),
        input,
        segments: segments.len(),
        samples: options.samples,
        tolerance: options.tolerance,
        repeats: options.repeats,
        rows: runner.rows,
        notes: runner.notes,
    })
}

impl BenchReport {
    /// The Markdown table.
    pub fn table(&self) -> String {
        use std::fmt::Write;
        let mut s = String::new();
        let _ = writeln!(
            s,
            "machine: {} ({} threads, {}); adapter: {}\ninput: {} — {} segments; uniform: {} samples per segment; adaptive: tolerance {}; median of {} runs\n",
            self.machine.cpu,
            self.machine.threads,
            self.machine.os,
            self.adapter.as_ref().map_or("none (GPU rows not run)".to_string(), |a| format!("{} ({}, {} {})", a.name, a.backend, a.driver, a.driver_info)),
            self.input,
            self.segments,
            self.samples,
            self.tolerance,
            self.repeats
        );
        let _ = writeln!(s, "| section | kernel | backend | threads | timing | ms | wall ms | segments/s | vertices/s | output GB/s | η | lines/curve | vs greedy | worst dev / tol |");
        let _ = writeln!(
            s,
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
        );
        let opt = |v: Option<f64>, p: usize| v.map_or("–".into(), |v| format!("{v:.p$}"));
        for r in &self.rows {
            let name = match (r.cpu_seconds, r.gpu_objects_created) {
                (Some(c), Some(n)) => {
                    format!(
                        "{} ({:.3} ms CPU, {n} GPU objects created)",
                        r.name,
                        c * 1e3
                    )
                }
                (Some(c), None) => format!("{} ({:.3} ms CPU in prepare)", r.name, c * 1e3),
                _ => r.name.clone(),
            };
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {} | {:.3} | {:.3} | {:.3e} | {:.3e} | {:.3} | {} | {} | {} | {} |",
                r.section,
                name,
                r.backend,
                r.threads,
                r.timing,
                r.seconds * 1e3,
                r.wall_seconds * 1e3,
                r.segments_per_s,
                r.vertices_per_s,
                r.output_gb_per_s,
                opt(r.eta, 2),
                opt(r.lines_per_curve, 2),
                opt(r.lines_vs_greedy, 3),
                opt(r.worst_deviation_over_tolerance, 3)
            );
        }
        for n in &self.notes {
            let _ = writeln!(s, "\nnote: {n}");
        }
        s
    }
}
