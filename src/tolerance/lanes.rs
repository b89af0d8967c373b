//! The f64 reference's drivers ([`crate::tolerance::flatten_cpu`]): lines take their control
//! points, plane quadratics and cubics go to [`super::simd`] (closed forms, then SIMD lanes), and
//! every other segment to the general driver ([`walk_general`]). There, segments are planned one
//! at a time and their walks run in [`LANES`] lanes that take turns, one try each, so that one core
//! overlaps the walks' independent chains of square roots and divisions. Each round makes every
//! lane's arithmetic first ([`Walker::propose`]: the chord and its bound) and then every lane's
//! decisions ([`Walker::decide`]), so that no lane's branches on its bound, mispredicted or
//! not, stand between the others' arithmetic (faster than one whole try per lane in turn). The
//! samples of each segment go to buffers the lane keeps and are copied out with their exact
//! length. Each lane's chords are exactly those of a lone walk (checked by
//! `lanes_give_the_chords_of_one_walk_at_a_time`); the output is in input order and the error
//! reported is the one of the first failing segment.

use super::output::{Samples, Sink};
use super::simd::Chords;
use super::walk::{
    self, Advance, Conic, Form, Hull, Plane, Space, WalkCurve, Walker, HULL_POINTS,
    SMALL_HULL_POINTS,
};
use super::{
    cap_count, over_cap_error, plan_segment, CapPolicy, FlattenOptions, Flattening, PieceSpec,
};
use crate::cpu::bernstein as bz;
use crate::cpu::curve::{project, Curve, Dim};
use crate::cpu::segment::Segment;
use crate::error::{Error, Result};
use crate::eval::{SegmentSamples, Tessellation};
use glam::DVec3;

/// Walks in flight on one thread: enough to hide the latency of one walk's dependent square
/// roots and divisions behind the others', few enough that their state stays in registers and
/// the first level of cache.
pub(crate) const LANES: usize = 4;

/// A walk of any form.
enum AnyWalker {
    Plane(Walker<Plane>),
    Space(Walker<Space>),
    Conic(Walker<Conic>),
    CubicHull(Box<Walker<Hull<4>>>),
    SmallHull(Box<Walker<Hull<SMALL_HULL_POINTS>>>),
    Hull(Box<Walker<Hull<HULL_POINTS>>>),
}

/// What [`AnyWalker::decide`] did: an [`Advance`] with the chord's end as (u, point).
enum Step {
    Tried,
    Chord(f64, DVec3),
    Done(u32),
    GiveUp,
}

impl AnyWalker {
    /// The walk of piece `p`: its closed form, or its control points' hull.
    fn new(p: &PieceSpec, limit: f64) -> AnyWalker {
        let max_chords = p.uniform_chords;
        match &WalkCurve::of_piece(p) {
            Some(WalkCurve::Plane(c)) => AnyWalker::Plane(Walker::new(c, limit, max_chords)),
            Some(WalkCurve::Space(c)) => AnyWalker::Space(Walker::new(c, limit, max_chords)),
            Some(WalkCurve::Conic(c)) => AnyWalker::Conic(Walker::new(c, limit, max_chords)),
            None if p.hom.len() <= 4 => {
                AnyWalker::CubicHull(Box::new(Walker::new(&Hull::new(&p.hom), limit, max_chords)))
            }
            None if p.hom.len() <= SMALL_HULL_POINTS => {
                AnyWalker::SmallHull(Box::new(Walker::new(&Hull::new(&p.hom), limit, max_chords)))
            }
            None => AnyWalker::Hull(Box::new(Walker::new(&Hull::new(&p.hom), limit, max_chords))),
        }
    }

    /// The arithmetic of the next try ([`Walker::propose`]).
    #[inline]
    fn propose(&mut self) {
        match self {
            AnyWalker::Plane(w) => w.propose(),
            AnyWalker::Space(w) => w.propose(),
            AnyWalker::Conic(w) => w.propose(),
            AnyWalker::CubicHull(w) => w.propose(),
            AnyWalker::SmallHull(w) => w.propose(),
            AnyWalker::Hull(w) => w.propose(),
        }
    }

    /// The decision of the try proposed last ([`Walker::decide`]).
    #[inline]
    fn decide(&mut self) -> Step {
        fn step<F: Form>(a: Advance<F::V>) -> Step {
            match a {
                Advance::Tried => Step::Tried,
                Advance::Chord(b) => Step::Chord(b.u, F::point(&b.x)),
                Advance::Done(n) => Step::Done(n),
                Advance::GiveUp => Step::GiveUp,
            }
        }
        match self {
            AnyWalker::Plane(w) => step::<Plane>(w.decide()),
            AnyWalker::Space(w) => step::<Space>(w.decide()),
            AnyWalker::Conic(w) => step::<Conic>(w.decide()),
            AnyWalker::CubicHull(w) => step::<Hull<4>>(w.decide()),
            AnyWalker::SmallHull(w) => step::<Hull<SMALL_HULL_POINTS>>(w.decide()),
            AnyWalker::Hull(w) => step::<Hull<HULL_POINTS>>(w.decide()),
        }
    }
}

/// One segment in flight.
#[derive(Default)]
struct Lane {
    /// Its input index, while it has one.
    index: Option<usize>,
    pieces: Vec<PieceSpec>,
    /// The piece being placed.
    piece: usize,
    /// Its walk, while it runs, and the length of the samples when it began.
    walker: Option<(AnyWalker, usize)>,
    /// The samples of the segment in flight, in buffers kept from segment to segment.
    samples: SegmentSamples,
    capped: bool,
}

impl Lane {
    /// Take segment `index`: plan it and start its first walk (or place all of it when none of
    /// its pieces walks).
    fn start(&mut self, seg: &Segment, index: usize, options: &FlattenOptions) -> Result<()> {
        self.pieces.clear();
        plan_segment(seg, index, options, f64::EPSILON, false, &mut self.pieces)?;
        // The samples go to buffers the lane keeps, copied out at the end with their exact
        // length: two allocations per segment, none that grows (a guess of the count made two
        // in five segments grow once).
        self.samples.t.clear();
        self.samples.points.clear();
        self.index = Some(index);
        self.piece = 0;
        self.walker = None;
        self.capped = false;
        self.settle();
        Ok(())
    }

    /// Start the walk of the current piece; leaves no walker when the segment is done.
    fn settle(&mut self) {
        if self.walker.is_none() && self.piece < self.pieces.len() {
            let p = &self.pieces[self.piece];
            let start = self.samples.points.len();
            if self.piece == 0 {
                self.samples.t.push(p.t0);
                self.samples
                    .points
                    .push(p.origin + project(p.hom[0]) * p.scale);
            }
            let limit = walk::walk_limit(p.limit, f64::EPSILON);
            self.walker = Some((AnyWalker::new(p, limit), start));
        }
    }

    /// One try of the running walk.
    fn advance(&mut self, options: &FlattenOptions) {
        let Some((walker, start)) = &mut self.walker else {
            return;
        };
        let p = &self.pieces[self.piece];
        let walked = match walker.decide() {
            Step::Tried => return,
            Step::Chord(u, x) => {
                // A conic's vertex by de Casteljau, a polynomial's the walk's power-form point
                // (the margin covers both: `vertex_factor`).
                let x = if matches!(walker, AnyWalker::Conic(_)) {
                    project(bz::de_casteljau(&p.hom, u))
                } else {
                    x
                };
                self.samples.t.push(p.t0 + (p.t1 - p.t0) * u);
                self.samples.points.push(p.origin + x * p.scale);
                return;
            }
            Step::Done(chords) => chords < options.cap,
            Step::GiveUp => false,
        };
        if !walked {
            // Uniform steps (or the cap) instead: drop what the walk emitted.
            self.samples.t.truncate(*start);
            self.samples.points.truncate(*start);
            self.capped |= place_uniform(p, self.piece > 0, options, &mut self.samples);
        }
        self.walker = None;
        self.piece += 1;
        self.settle();
    }
}

/// Place a piece whose walk gave way by its guaranteed uniform steps, without its first point
/// when `skip_first`; whether it hit the cap.
pub(super) fn place_uniform(
    p: &PieceSpec,
    skip_first: bool,
    options: &FlattenOptions,
    s: &mut SegmentSamples,
) -> bool {
    let c = cap_count(p.uniform_chords, options.cap);
    for k in u32::from(skip_first)..=c.chords {
        let u = if k >= c.chords {
            1.0
        } else {
            f64::from(k) / f64::from(c.chords)
        };
        s.t.push(p.t0 + (p.t1 - p.t0) * u);
        s.points
            .push(project(bz::de_casteljau(&p.hom, u)) * p.scale + p.origin);
    }
    c.over_cap
}

/// [`crate::tolerance::flatten_cpu`]: lines in closed form (their two control points), plane
/// quadratics and cubics in SIMD lanes ([`super::simd`], `options.simd`), every other segment
/// by the general driver ([`walk_general`]).
pub(crate) fn flatten_f64(segments: &[Segment], options: &FlattenOptions) -> Result<Flattening> {
    options.validate()?;
    let mut out: Vec<SegmentSamples> = Vec::with_capacity(segments.len());
    out.resize_with(segments.len(), SegmentSamples::default);
    let capped = flatten_into_samples(segments, options, &mut out)?;
    Ok(Flattening {
        tessellation: Tessellation { segments: out },
        capped,
    })
}

/// [`flatten_into`] with one [`SegmentSamples`] per segment: `out[i]` is segment `i`'s.
pub(crate) fn flatten_into_samples(
    segments: &[Segment],
    options: &FlattenOptions,
    out: &mut [SegmentSamples],
) -> Result<Vec<usize>> {
    let sink = &mut Samples {
        segments,
        options,
        out,
    };
    flatten_into(segments, options, sink)
}

/// [`flatten_f64`] into the sink `out` (each segment's vertices once, by input index; the
/// options checked): the capped segments, in order, or the error of the first failing segment.
/// Threads each take a run of segments and a sink of their own, with no lock.
pub(crate) fn flatten_into(
    segments: &[Segment],
    options: &FlattenOptions,
    out: &mut impl Sink,
) -> Result<Vec<usize>> {
    let (mut candidates, mut general) = (Vec::new(), Vec::new());
    for (i, seg) in segments.iter().enumerate() {
        match seg {
            Segment::Polynomial(curve) if curve.points().len() == 2 => {
                // x(t₀) and x(t₁) are the control points: no rounding, no walk.
                let (t0, t1) = seg.interval();
                out.put(i, &[t0, t1], curve.points());
            }
            Segment::Polynomial(curve)
                if seg.dim() == Dim::Two && matches!(curve.points().len(), 3 | 4) =>
            {
                candidates.push(i);
            }
            _ => general.push(i),
        }
    }
    // Plane quadratics and cubics in one or two chords, in vectors; the others are walked.
    let lanes = super::simd::simd_lanes(options.simd);
    let mut plane = Vec::new();
    super::simd::one_or_two_chords_all(segments, &candidates, options.tolerance, lanes, |i, d| {
        let seg = &segments[i];
        let Segment::Polynomial(curve) = seg else {
            return;
        };
        let (points, (t0, t1)) = (curve.points(), seg.interval());
        let (first, last) = (points[0], points[points.len() - 1]);
        match d {
            Chords::One => out.put(i, &[t0, t1], &[first, last]),
            Chords::Two(mid) => out.put(i, &[t0, t0 + (t1 - t0) * 0.5, t1], &[first, mid, last]),
            Chords::Walk => plane.push(i),
        }
    });
    if plane.len() < super::simd::LEAST_FOR_LANES {
        // Too few to fill the lanes (a stroke's or a glyph's curves, one call each): the
        // one-curve walks, whose chords are the same, without setting up the lanes.
        general.append(&mut plane);
        general.sort_unstable();
    }
    let mut over = Vec::new();
    // Each driver stops at its own first failure; the first of both by index is reported.
    let (mut failed, mut failed_general) = (None, None);
    // (Only where they have work: the lanes' state is some kilobytes to clear, which was a
    // fiftieth of a rasterizer's time, called once per run of a path's curves.)
    if !plane.is_empty() {
        super::simd::walk_plane(
            segments,
            &plane,
            options,
            lanes,
            out,
            &mut over,
            &mut failed,
        );
    }
    if !general.is_empty() {
        walk_general(
            segments,
            &general,
            options,
            LANES,
            out,
            &mut over,
            &mut failed_general,
        );
    }
    let first = match (failed, failed_general) {
        (Some(a), Some(b)) => Some(if b.0 < a.0 { b } else { a }),
        (a, b) => a.or(b),
    };
    if let Some((_, e)) = first {
        return Err(e);
    }
    over.sort_unstable();
    Ok(over)
}

/// [`crate::tolerance::flatten_cpu`] with `lanes` walks in flight (1 ..= [`LANES`]) for every
/// segment, none in SIMD lanes: the general driver alone.
#[cfg(test)]
pub(crate) fn flatten_lanes(
    segments: &[Segment],
    options: &FlattenOptions,
    lanes: usize,
) -> Result<Flattening> {
    options.validate()?;
    let mut out: Vec<SegmentSamples> = Vec::with_capacity(segments.len());
    out.resize_with(segments.len(), SegmentSamples::default);
    let mut over = Vec::new();
    let mut failed = None;
    let queue: Vec<usize> = (0..segments.len()).collect();
    let sink = &mut Samples {
        segments,
        options,
        out: &mut out,
    };
    walk_general(
        segments,
        &queue,
        options,
        lanes,
        sink,
        &mut over,
        &mut failed,
    );
    if let Some((_, e)) = failed {
        return Err(e);
    }
    over.sort_unstable();
    Ok(Flattening {
        tessellation: Tessellation { segments: out },
        capped: over,
    })
}

/// Place the segments of `queue` (by increasing index) with `lanes` walks in flight (1 ..=
/// [`LANES`]), into `out` by input index; segments over the cap go to `over` (or fail), and the
/// first failure by index to `failed`, after which no segment starts (the lanes in flight, all
/// of lower index, finish, as they might fail first).
pub(super) fn walk_general(
    segments: &[Segment],
    queue: &[usize],
    options: &FlattenOptions,
    lanes: usize,
    out: &mut impl Sink,
    over: &mut Vec<usize>,
    failed: &mut Option<(usize, Error)>,
) {
    let mut slots: [Lane; LANES] = Default::default();
    let mut next = 0;
    let slots = &mut slots[..lanes.clamp(1, LANES)];
    loop {
        let mut running = 0;
        for lane in slots.iter_mut() {
            while lane.walker.is_none() {
                if let Some(i) = lane.index.take() {
                    // Its last piece is placed.
                    if lane.capped {
                        if options.on_cap == CapPolicy::Error {
                            if failed.as_ref().is_none_or(|(f, _)| i < *f) {
                                *failed = Some((i, over_cap_error(i, options.cap)));
                            }
                        } else {
                            over.push(i);
                        }
                    }
                    out.put(i, &lane.samples.t, &lane.samples.points);
                }
                if failed.is_some() || next >= queue.len() {
                    break;
                }
                let i = queue[next];
                if let Err(e) = lane.start(&segments[i], i, options) {
                    lane.index = None;
                    if failed.as_ref().is_none_or(|(f, _)| i < *f) {
                        *failed = Some((i, e));
                    }
                }
                next += 1;
            }
            if let Some((w, _)) = &mut lane.walker {
                w.propose();
                running += 1;
            }
        }
        if running == 0 {
            break;
        }
        // Every lane's arithmetic first, then every lane's decisions (see `Walker::propose`).
        for lane in slots.iter_mut() {
            lane.advance(options);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cpu::curve::RationalBezier;
    use crate::validate::random::{random_segments, RandomSpec};
    use glam::DVec2;

    /// Lines to degree 7, 2D and 3D, rational (positive weights) and not, random intervals, and
    /// a segment whose weights change sign (several pieces).
    fn mixed() -> Vec<Segment> {
        let mut segs = random_segments(&RandomSpec {
            count: 300,
            seed: 5,
            max_degree: 7,
            rational: 0.4,
            three_d: 0.3,
            ..Default::default()
        });
        let mixed_sign = RationalBezier::new_2d(
            &[
                DVec2::new(0.0, 0.0),
                DVec2::new(5.0, -10.0),
                DVec2::new(10.0, 0.0),
            ],
            &[1.0, -0.2, 1.0],
        )
        .unwrap();
        segs.insert(17, Segment::Rational(mixed_sign));
        segs
    }

    #[test]
    fn lanes_give_the_chords_of_one_walk_at_a_time() {
        let segs = mixed();
        let options = FlattenOptions::tolerance(0.05);
        let together = flatten_lanes(&segs, &options, LANES).unwrap();
        // Each segment alone, in one lane: nothing to interleave with.
        let alone: Vec<SegmentSamples> = segs
            .iter()
            .map(|s| {
                flatten_lanes(std::slice::from_ref(s), &options, 1)
                    .unwrap()
                    .tessellation
                    .segments
                    .remove(0)
            })
            .collect();
        assert_eq!(together.tessellation.segments, alone);
        assert!(together.capped.is_empty());
        let pieces = plan_pieces_of(&segs[17]);
        assert!(pieces > 1, "{pieces}");
    }

    fn plan_pieces_of(seg: &Segment) -> usize {
        let mut pieces = Vec::new();
        let options = FlattenOptions::tolerance(0.05);
        plan_segment(seg, 0, &options, f64::EPSILON, false, &mut pieces).unwrap();
        pieces.len()
    }

    #[test]
    fn the_first_failing_segment_is_reported_and_capped_ones_listed_in_order() {
        // Small cubics that need few chords, and large ones that need many.
        let cubic = crate::tolerance::tests::wave_cubic;
        let mut segs: Vec<Segment> = (0..40).map(|_| cubic(1.0)).collect();
        for i in [9, 23, 31] {
            segs[i] = cubic(1e4);
        }
        let options = FlattenOptions::tolerance(0.1).cap(16);
        let e = flatten_lanes(&segs, &options, LANES).unwrap_err();
        assert!(e.to_string().contains("segment 9"), "{e}");
        let warn = options.on_cap(CapPolicy::Warn);
        let f = flatten_lanes(&segs, &warn, LANES).unwrap();
        assert_eq!(f.capped, vec![9, 23, 31]);
        // A segment that fails planning (its rounding margin exceeds the tolerance) after a
        // capped one: the capped one is first; alone, it is reported.
        segs[35] = cubic(1e300);
        let e = flatten_lanes(&segs, &options, LANES).unwrap_err();
        assert!(e.to_string().contains("segment 9"), "{e}");
        let e = flatten_lanes(&segs, &warn, LANES).unwrap_err();
        assert!(e.to_string().contains("segment 35"), "{e}");
    }
}
