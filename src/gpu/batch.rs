//! Packing segments into the GPU layout, split into chunks that fit the binding limits. The
//! batches live in the caller's frame and keep their vectors' capacity from frame to frame.

use super::layout::{
    Params, SegmentRecord, FLAG_3D, FLAG_EXPLICIT_U, FLAG_UNIT_WEIGHTS, WORKGROUP_SIZE,
};
use super::packed::PackedCurve;
use crate::cpu::curve::{Curve, Dim};
use crate::cpu::segment::Segment;
use crate::error::{Error, Result};
use crate::eval::{Request, Sampling};
use std::ops::Range;

/// What the batch planner needs of one input curve.
pub(crate) trait BatchItem {
    fn degree(&self) -> usize;
    fn interval(&self) -> (f64, f64);
    fn is_3d(&self) -> bool;
    /// Append the homogeneous control points in f32, or say why the kernels cannot take them.
    fn push_points(&self, out: &mut Vec<[f32; 4]>) -> Result<()>;
    /// The automatic forward-differencing chunk at `samples` samples ([`crate::eval::auto_chunk`]).
    fn auto_chunk(&self, samples: u32) -> u32;
}

impl BatchItem for Segment {
    fn degree(&self) -> usize {
        Curve::degree(self)
    }
    fn interval(&self) -> (f64, f64) {
        Curve::interval(self)
    }
    fn is_3d(&self) -> bool {
        self.dim() == Dim::Three
    }
    /// Weights far from 1 (1e-40, 1e40) would lose their f32 precision or range: they are
    /// rescaled by a power of two (the same curve), as `tolerance::normalize_weights` does for the
    /// adaptive path. Values f32 still cannot hold are errors, not `NaN` output. No allocation
    /// unless the check fails.
    fn push_points(&self, out: &mut Vec<[f32; 4]>) -> Result<()> {
        let start = out.len();
        let mut max = 0.0f64;
        self.for_each_homogeneous(|h| max = max.max(h.w.abs()));
        let s = if self.is_rational() {
            crate::tolerance::weight_scale(max)
        } else {
            1.0
        };
        self.for_each_homogeneous(|h| out.push((h * s).as_vec4().to_array()));
        // Zero is not normal either: exact zero weights go to the precise check too.
        let suspect = out[start..]
            .iter()
            .any(|p| p.iter().any(|v| !v.is_finite()) || !p[3].is_normal());
        if suspect {
            // The precise check in f64 (a weight that is exactly 0 is allowed in mixed-sign
            // rational segments), which names the value.
            let mut hom = Vec::with_capacity(out.len() - start);
            self.for_each_homogeneous(|h| hom.push(h * s));
            crate::tolerance::check_f32(&hom)?;
        }
        Ok(())
    }
    fn auto_chunk(&self, samples: u32) -> u32 {
        crate::eval::auto_chunk(self, samples)
    }
}

impl BatchItem for PackedCurve {
    fn degree(&self) -> usize {
        usize::from(self.degree)
    }
    fn interval(&self) -> (f64, f64) {
        (0.0, 1.0)
    }
    fn is_3d(&self) -> bool {
        false
    }
    fn push_points(&self, out: &mut Vec<[f32; 4]>) -> Result<()> {
        self.validate()?;
        out.extend(self.homogeneous());
        Ok(())
    }
    fn auto_chunk(&self, samples: u32) -> u32 {
        Segment::try_from(self).map_or(1, |s| crate::eval::auto_chunk(&s, samples))
    }
}

/// The common vertex count of `records` when they all have the same one (0 otherwise).
fn equal_count(records: &[SegmentRecord]) -> u32 {
    match records.first() {
        Some(r) if records.iter().all(|q| q.out_count == r.out_count) => r.out_count,
        _ => 0,
    }
}

/// One dispatch's worth of data, ready to upload.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Batch {
    /// Which input segments this batch holds.
    pub segments: Range<usize>,
    /// Segment records (out offsets relative to this batch).
    pub records: Vec<SegmentRecord>,
    /// Homogeneous control points in f32.
    pub points: Vec<[f32; 4]>,
    /// Per-vertex unit parameters (empty unless the request gives explicit t).
    pub explicit_u: Vec<f32>,
    /// Dispatch parameters (`row_stride` set by `dispatch_size`).
    pub params: Params,
}

impl Batch {
    fn clear(&mut self, start: usize) {
        self.segments = start..start;
        self.records.clear();
        self.points.clear();
        self.explicit_u.clear();
    }
}

/// Bytes per vertex across the output buffers.
fn vertex_bytes(request: &Request) -> u64 {
    let mut b = 16;
    if request.attributes.any() {
        b += 32;
    }
    if matches!(request.sampling, Sampling::Params(_)) {
        b += 4;
    }
    b
}

/// Split the segments into batches whose every buffer stays within `max_binding` bytes.
/// A single segment that cannot fit is an error naming it.
#[cfg(any(test, feature = "twins"))]
pub fn plan(segments: &[Segment], request: &Request, max_binding: u64) -> Result<Vec<Batch>> {
    let mut out = Vec::new();
    let used = plan_into(segments, request, max_binding, &mut out)?;
    out.truncate(used);
    Ok(out)
}

/// [`plan`] into `out`, reusing its batches' vectors; returns how many batches are used (the
/// ones after that are stale).
pub(crate) fn plan_into<T: BatchItem>(
    items: &[T],
    request: &Request,
    max_binding: u64,
    out: &mut Vec<Batch>,
) -> Result<usize> {
    request.validate_items(items.len(), |i| (items[i].degree(), items[i].interval()))?;
    // The largest per-vertex buffer: attributes (32 bytes) when requested, else positions (16).
    let per_vertex = if request.attributes.any() { 32 } else { 16 };
    let mut used = 0;
    let next = |out: &mut Vec<Batch>, used: &mut usize, start: usize| {
        if *used == out.len() {
            out.push(Batch::default());
        }
        out[*used].clear(start);
        *used += 1;
    };
    next(out, &mut used, 0);
    let auto_chunk = request.method == crate::Method::ForwardChunked
        && request.effective_chunk() == crate::eval::AUTO_CHUNK;
    let mut vertices: u64 = 0;
    for (i, item) in items.iter().enumerate() {
        let count = request.count(i) as u64;
        let npts = item.degree() as u64 + 1;
        let current = &out[used - 1];
        let fits = (vertices + count) * per_vertex <= max_binding
            && (current.points.len() as u64 + npts) * 16 <= max_binding
            && (current.records.len() as u64 + 1) * 32 <= max_binding;
        if !fits {
            if current.records.is_empty() {
                return Err(Error::InvalidArgument {
                    name: "samples",
                    reason: format!(
                        "{count} vertices need {} bytes, over the {max_binding}-byte binding limit",
                        count * vertex_bytes(request)
                    ),
                }
                .in_segment(i));
            }
            out[used - 1].segments.end = i;
            next(out, &mut used, i);
            vertices = 0;
        }
        let current = &mut out[used - 1];
        let (t0, t1) = item.interval();
        current.records.push(SegmentRecord {
            first_point: current.points.len() as u32,
            degree: item.degree() as u32,
            out_offset: vertices as u32,
            out_count: count as u32,
            t0: t0 as f32,
            t1: t1 as f32,
            flags: if item.is_3d() { FLAG_3D } else { 0 },
            chunk: if auto_chunk {
                item.auto_chunk(count as u32)
            } else {
                0
            },
        });
        let first_point = current.points.len();
        item.push_points(&mut current.points)
            .map_err(|e| e.in_segment(i))?;
        if current.points[first_point..].iter().all(|p| p[3] == 1.0) {
            if let Some(r) = current.records.last_mut() {
                r.flags |= FLAG_UNIT_WEIGHTS;
            }
        }
        if let Sampling::Params(ts) = &request.sampling {
            current
                .explicit_u
                .extend(ts.iter().map(|t| ((t - t0) / (t1 - t0)) as f32));
        }
        vertices += count;
    }
    out[used - 1].segments.end = items.len();
    if out[used - 1].records.is_empty() {
        used -= 1;
    }
    for b in &mut out[..used] {
        b.params = Params {
            segment_count: b.records.len() as u32,
            vertex_count: b.records.last().map_or(0, |r| r.out_offset + r.out_count),
            attributes: attribute_bits(request),
            chunk: request.effective_chunk().max(1),
            row_stride: 0,
            flags: if b.explicit_u.is_empty() {
                0
            } else {
                FLAG_EXPLICIT_U
            },
            equal_count: equal_count(&b.records),
            _pad1: 0,
        };
    }
    Ok(used)
}

/// The `ATTR_*` bits of a request.
pub(crate) fn attribute_bits(request: &Request) -> u32 {
    use super::layout::*;
    let a = request.attributes;
    (a.t as u32 * ATTR_T)
        | (a.tangent as u32 * ATTR_TANGENT)
        | (a.normal as u32 * ATTR_NORMAL)
        | (a.curvature as u32 * ATTR_CURVATURE)
}

/// Workgroups (x, y) covering `invocations` with at most `max_per_dim` per dimension, and the
/// resulting row stride in invocations.
pub(crate) fn dispatch_size(invocations: u32, max_per_dim: u32) -> (u32, u32, u32) {
    let (x, y) = super::util::groups(invocations, WORKGROUP_SIZE, max_per_dim);
    (x, y, x * WORKGROUP_SIZE)
}
