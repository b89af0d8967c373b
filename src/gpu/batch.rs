//! Packing segments into the GPU layout, split into chunks that fit the binding limits.

use super::layout::{Params, SegmentRecord, FLAG_3D, FLAG_EXPLICIT_U, WORKGROUP_SIZE};
use crate::cpu::curve::{Curve, Dim};
use crate::cpu::segment::Segment;
use crate::error::{Error, Result};
use crate::eval::{Request, Sampling};
use std::ops::Range;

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
    /// Dispatch parameters (`row_stride` set by [`dispatch_size`]).
    pub params: Params,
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
pub fn plan(segments: &[Segment], request: &Request, max_binding: u64) -> Result<Vec<Batch>> {
    request.validate(segments)?;
    // The largest per-vertex buffer: attributes (32 bytes) when requested, else positions (16).
    let per_vertex = if request.attributes.any() { 32 } else { 16 };
    let mut batches = Vec::new();
    let mut current = Batch::default();
    let mut vertices: u64 = 0;
    for (i, seg) in segments.iter().enumerate() {
        let count = request.count(i) as u64;
        let npts = seg.degree() as u64 + 1;
        let fits = |b: &Batch, v: u64| {
            (v + count) * per_vertex <= max_binding
                && (b.points.len() as u64 + npts) * 16 <= max_binding
                && (b.records.len() as u64 + 1) * 32 <= max_binding
        };
        if !fits(&current, vertices) {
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
            current.segments.end = i;
            batches.push(std::mem::take(&mut current));
            current.segments = i..i;
            vertices = 0;
        }
        let (t0, t1) = seg.interval();
        current.records.push(SegmentRecord {
            first_point: current.points.len() as u32,
            degree: seg.degree() as u32,
            out_offset: vertices as u32,
            out_count: count as u32,
            t0: t0 as f32,
            t1: t1 as f32,
            flags: if seg.dim() == Dim::Three { FLAG_3D } else { 0 },
            _pad: 0,
        });
        current
            .points
            .extend(seg.homogeneous().iter().map(|h| h.as_vec4().to_array()));
        if let Sampling::Params(ts) = &request.sampling {
            current
                .explicit_u
                .extend(ts.iter().map(|t| ((t - t0) / (t1 - t0)) as f32));
        }
        vertices += count;
    }
    current.segments.end = segments.len();
    if !current.records.is_empty() {
        batches.push(current);
    }
    for b in &mut batches {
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
    Ok(batches)
}

/// The `ATTR_*` bits of a request.
pub fn attribute_bits(request: &Request) -> u32 {
    use super::layout::*;
    let a = request.attributes;
    (a.t as u32 * ATTR_T)
        | (a.tangent as u32 * ATTR_TANGENT)
        | (a.normal as u32 * ATTR_NORMAL)
        | (a.curvature as u32 * ATTR_CURVATURE)
}

/// Workgroups (x, y) covering `invocations` with at most `max_per_dim` per dimension, and the
/// resulting row stride in invocations.
pub fn dispatch_size(invocations: u32, max_per_dim: u32) -> (u32, u32, u32) {
    let groups = invocations.div_ceil(WORKGROUP_SIZE).max(1);
    let x = groups.min(max_per_dim.max(1));
    let y = groups.div_ceil(x);
    (x, y, x * WORKGROUP_SIZE)
}
