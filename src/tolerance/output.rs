//! Where the f64 reference's drivers put each segment's vertices: one [`SegmentSamples`] per
//! segment ([`crate::tolerance::flatten_cpu`]), or every segment's in the shared buffers of one
//! [`Polylines`] ([`crate::tolerance::flatten_cpu_into`]), which a caller reuses from call to
//! call so that nothing is allocated per segment.

use super::{add_attributes, attributes_at, lanes, FlattenOptions};
use crate::cpu::segment::Segment;
use crate::error::Result;
use crate::eval::SegmentSamples;
use glam::DVec3;
use std::ops::Range;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

/// Segments a thread of [`Polylines::fill_parallel`] takes at a time: enough to fill the lanes
/// many times over, few enough that threads finish together.
const PARALLEL_CHUNK: usize = 2048;

/// Fewest segments per thread for [`Polylines::fill_parallel`] to start one (below it, starting
/// a thread costs more than it saves).
const PARALLEL_LEAST: usize = 4 * PARALLEL_CHUNK;

/// What the drivers write to: segment `index`'s vertices, once per segment, in any order of
/// segments.
pub(crate) trait Sink {
    /// Segment `index`'s parameters and points (as many of each, at least two).
    fn put(&mut self, index: usize, t: &[f64], points: &[DVec3]);
}

/// One [`SegmentSamples`] per segment, its attributes added as `options` asks.
pub(crate) struct Samples<'a> {
    pub(crate) segments: &'a [Segment],
    pub(crate) options: &'a FlattenOptions,
    pub(crate) out: &'a mut [SegmentSamples],
}

impl Sink for Samples<'_> {
    #[inline]
    fn put(&mut self, index: usize, t: &[f64], points: &[DVec3]) {
        let mut samples = SegmentSamples {
            t: t.into(),
            points: points.into(),
            ..Default::default()
        };
        add_attributes(&self.segments[index], &mut samples, self.options.attributes);
        self.out[index] = samples;
    }
}

/// The polylines of many segments in shared buffers: segment `i`'s vertices are
/// `points[ranges[i].clone()]` at the parameters `t[ranges[i].clone()]` (the same vertices as
/// [`crate::tolerance::flatten_cpu`]'s entry `i`). Segments' runs lie in the buffers in an
/// unspecified order; each is contiguous. Made by [`crate::tolerance::flatten_cpu_into`], which
/// clears and refills it, keeping its buffers' capacity: a renderer's loop or a rasterizer
/// reuses one, and once it is large enough a call allocates only the drivers' few lists of
/// segment indices.
#[derive(Clone, Debug, Default)]
pub struct Polylines {
    /// Every vertex's parameter.
    pub t: Vec<f64>,
    /// Every vertex's position (z = 0 for 2D).
    pub points: Vec<DVec3>,
    /// For each input segment, in input order, its vertices' range in `t` and `points`.
    pub ranges: Vec<Range<usize>>,
    /// Tangents dP/dt at every vertex, when requested.
    pub tangent: Option<Vec<DVec3>>,
    /// Unit normals at every vertex, when requested.
    pub normal: Option<Vec<DVec3>>,
    /// Curvatures at every vertex, when requested.
    pub curvature: Option<Vec<f64>>,
    /// Input segments whose pieces hit the vertex cap (only with
    /// [`super::CapPolicy::Warn`]; their deviation may exceed the tolerance).
    pub capped: Vec<usize>,
    /// The other threads' vertices of [`crate::tolerance::flatten_cpu_into_parallel`], kept for
    /// their capacity.
    parts: Vec<Part>,
}

/// One thread's vertices, before they join the shared buffers.
#[derive(Clone, Debug, Default)]
struct Part {
    t: Vec<f64>,
    points: Vec<DVec3>,
}

/// Append a run of vertices to `t` and `points`; its range there.
#[inline]
fn push_run(
    buf_t: &mut Vec<f64>,
    buf_points: &mut Vec<DVec3>,
    t: &[f64],
    points: &[DVec3],
) -> Range<usize> {
    let start = buf_points.len();
    // Most runs are a few vertices (glyphs' curves: two or three): pushed one by one, with
    // no call to copy them.
    if points.len() <= 4 {
        for (&u, &p) in t.iter().zip(points) {
            buf_t.push(u);
            buf_points.push(p);
        }
    } else {
        buf_t.extend_from_slice(t);
        buf_points.extend_from_slice(points);
    }
    start..buf_points.len()
}

/// A run of segments written by one thread: vertices appended to that thread's buffers, ranges
/// (relative to them) into the run's entries of the shared ranges.
struct RunSink<'a> {
    t: &'a mut Vec<f64>,
    points: &'a mut Vec<DVec3>,
    ranges: &'a mut [Range<usize>],
}

impl Sink for RunSink<'_> {
    #[inline]
    fn put(&mut self, index: usize, t: &[f64], points: &[DVec3]) {
        self.ranges[index] = push_run(self.t, self.points, t, points);
    }
}

/// `m` locked; a panic elsewhere while it was held does not matter to its plain data (and is
/// raised again when its thread is joined).
fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

/// A helper thread's run of [`Polylines::fill_parallel`], handed back: its entries of the
/// shared ranges (relative to its buffer) and the buffer.
type Finished<'a> = (&'a mut [Range<usize>], Part);

/// What one thread of [`Polylines::fill_parallel`] found: the capped segments of the runs it
/// took, its first failure by index.
#[derive(Default)]
struct Done {
    capped: Vec<usize>,
    failed: Option<(usize, crate::error::Error)>,
}

impl Polylines {
    /// Empty; its buffers grow on the first call that fills it.
    pub fn new() -> Self {
        Self::default()
    }

    /// Segments held.
    pub fn len(&self) -> usize {
        self.ranges.len()
    }

    /// Whether it holds no segment.
    pub fn is_empty(&self) -> bool {
        self.ranges.is_empty()
    }

    /// Segment `i`'s points (empty past the last segment).
    pub fn points_of(&self, i: usize) -> &[DVec3] {
        self.ranges.get(i).map_or(&[], |r| &self.points[r.clone()])
    }

    /// Segment `i`'s parameters (empty past the last segment).
    pub fn t_of(&self, i: usize) -> &[f64] {
        self.ranges.get(i).map_or(&[], |r| &self.t[r.clone()])
    }

    /// Segment `i`'s vertices and attributes as [`crate::tolerance::flatten_cpu`] gives them
    /// (`None` past the last segment).
    pub fn samples(&self, i: usize) -> Option<SegmentSamples> {
        let r = self.ranges.get(i)?.clone();
        Some(SegmentSamples {
            t: self.t[r.clone()].to_vec(),
            points: self.points[r.clone()].to_vec(),
            tangent: self.tangent.as_ref().map(|v| v[r.clone()].to_vec()),
            normal: self.normal.as_ref().map(|v| v[r.clone()].to_vec()),
            curvature: self.curvature.as_ref().map(|v| v[r].to_vec()),
        })
    }

    /// Empty, keeping the buffers' capacity.
    pub fn clear(&mut self) {
        self.t.clear();
        self.points.clear();
        self.ranges.clear();
        self.capped.clear();
        for v in [&mut self.tangent, &mut self.normal].into_iter().flatten() {
            v.clear();
        }
        if let Some(c) = &mut self.curvature {
            c.clear();
        }
    }

    /// Fill with `segments` flattened by `options` (see [`crate::tolerance::flatten_cpu_into`]).
    pub(crate) fn fill(&mut self, segments: &[Segment], options: &FlattenOptions) -> Result<()> {
        self.clear();
        options.validate()?;
        self.ranges.resize(segments.len(), 0..0);
        match lanes::flatten_into(segments, options, self) {
            Ok(capped) => self.capped = capped,
            Err(e) => {
                self.clear();
                return Err(e);
            }
        }
        self.add_attributes(segments, options);
        Ok(())
    }

    /// [`Polylines::fill`] on up to `threads` threads (see
    /// [`crate::tolerance::flatten_cpu_into_parallel`]).
    pub(crate) fn fill_parallel(
        &mut self,
        segments: &[Segment],
        options: &FlattenOptions,
        threads: usize,
    ) -> Result<()> {
        self.fill_in_runs(segments, options, threads, PARALLEL_CHUNK, PARALLEL_LEAST)
    }

    /// [`Polylines::fill_parallel`] in runs of `chunk` segments, on at most one thread per
    /// `least` segments.
    pub(crate) fn fill_in_runs(
        &mut self,
        segments: &[Segment],
        options: &FlattenOptions,
        threads: usize,
        chunk: usize,
        least: usize,
    ) -> Result<()> {
        let threads = threads.min(segments.len() / least.max(1));
        if threads <= 1 {
            return self.fill(segments, options);
        }
        self.clear();
        options.validate()?;
        self.ranges.resize(segments.len(), 0..0);
        let chunk = chunk.max(1);
        // Runs of consecutive segments handed out in order. The calling thread writes the runs
        // it takes straight into the output; the others write each run into a buffer of its
        // own (from a pool kept in `parts`) and hand it back with the run's ranges, which the
        // calling thread appends between its own runs: the copies are spread over the work,
        // which the queue balances. A run starting past a failure found already is skipped: the
        // first failure by index is still found, as the serial fill finds it.
        let queue = Mutex::new(self.ranges.chunks_mut(chunk).enumerate());
        let pool = Mutex::new(std::mem::take(&mut self.parts));
        let finished: Mutex<Vec<Finished>> = Mutex::new(Vec::new());
        let first_failure = AtomicUsize::new(usize::MAX);
        // One run of segments from `base` into `t`/`points` (ranges relative to them).
        let run = |done: &mut Done,
                   base: usize,
                   ranges: &mut [Range<usize>],
                   t: &mut Vec<f64>,
                   points: &mut Vec<DVec3>| {
            let segs = &segments[base..base + ranges.len()];
            let sink = &mut RunSink { t, points, ranges };
            match lanes::flatten_into(segs, options, sink) {
                Ok(capped) => done.capped.extend(capped.into_iter().map(|i| i + base)),
                Err(e) => {
                    let e = super::renumber(e, base);
                    let at = super::segment_of(&e).unwrap_or(base);
                    first_failure.fetch_min(at, Ordering::Relaxed);
                    if done.failed.as_ref().is_none_or(|(f, _)| at < *f) {
                        done.failed = Some((at, e));
                    }
                }
            }
        };
        let next = || loop {
            let (k, ranges) = lock(&queue).next()?;
            let base = k * chunk;
            if base <= first_failure.load(Ordering::Relaxed) {
                return Some((base, ranges));
            }
        };
        let helper = || {
            let mut done = Done::default();
            while let Some((base, ranges)) = next() {
                let mut part = lock(&pool).pop().unwrap_or_default();
                part.t.clear();
                part.points.clear();
                run(&mut done, base, ranges, &mut part.t, &mut part.points);
                lock(&finished).push((ranges, part));
            }
            done
        };
        // The helpers' finished runs appended to the output, their ranges moved with them.
        let append = |t: &mut Vec<f64>, points: &mut Vec<DVec3>| {
            let runs = std::mem::take(&mut *lock(&finished));
            for (ranges, part) in runs {
                let offset = points.len();
                for r in ranges.iter_mut() {
                    *r = r.start + offset..r.end + offset;
                }
                t.extend_from_slice(&part.t);
                points.extend_from_slice(&part.points);
                lock(&pool).push(part);
            }
        };
        let (t, points) = (&mut self.t, &mut self.points);
        let mut dones: Vec<Done> = std::thread::scope(|scope| {
            let handles: Vec<_> = (1..threads).map(|_| scope.spawn(helper)).collect();
            let mut done = Done::default();
            while let Some((base, ranges)) = next() {
                run(&mut done, base, ranges, t, points);
                append(t, points);
            }
            let mut dones = vec![done];
            dones.extend(
                handles
                    .into_iter()
                    .map(|h| h.join().unwrap_or_else(|p| std::panic::resume_unwind(p))),
            );
            append(t, points);
            dones
        });
        self.parts = pool.into_inner().unwrap_or_else(|e| e.into_inner());
        let failure = dones
            .iter_mut()
            .filter_map(|d| d.failed.take())
            .min_by_key(|(at, _)| *at);
        if let Some((_, e)) = failure {
            self.clear();
            return Err(e);
        }
        self.capped = dones.into_iter().flat_map(|d| d.capped).collect();
        self.capped.sort_unstable();
        self.add_attributes(segments, options);
        Ok(())
    }

    /// Tangents, normals and curvatures at every vertex from the f64 reference, as `options`
    /// asks (the buffers of those not asked for are dropped).
    fn add_attributes(&mut self, segments: &[Segment], options: &FlattenOptions) {
        let a = options.attributes;
        let mut tangent = self.tangent.take().unwrap_or_default();
        let mut normal = self.normal.take().unwrap_or_default();
        let mut curvature = self.curvature.take().unwrap_or_default();
        if a.needs_derivatives() {
            let n = self.t.len();
            tangent.resize(n, DVec3::ZERO);
            normal.resize(n, DVec3::ZERO);
            curvature.resize(n, 0.0);
            for (seg, r) in segments.iter().zip(&self.ranges) {
                for j in r.clone() {
                    (tangent[j], normal[j], curvature[j]) = attributes_at(seg, self.t[j]);
                }
            }
        }
        self.tangent = a.tangent.then_some(tangent);
        self.normal = a.normal.then_some(normal);
        self.curvature = a.curvature.then_some(curvature);
    }
}

impl Sink for Polylines {
    #[inline]
    fn put(&mut self, index: usize, t: &[f64], points: &[DVec3]) {
        self.ranges[index] = push_run(&mut self.t, &mut self.points, t, points);
    }
}
