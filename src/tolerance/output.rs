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
        let start = self.points.len();
        // Most runs are a few vertices (glyphs' curves: two or three): pushed one by one, with
        // no call to copy them.
        if points.len() <= 4 {
            for (&u, &p) in t.iter().zip(points) {
                self.t.push(u);
                self.points.push(p);
            }
        } else {
            self.t.extend_from_slice(t);
            self.points.extend_from_slice(points);
        }
        self.ranges[index] = start..self.points.len();
    }
}
