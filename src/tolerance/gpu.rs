//! Adaptive tessellation on the GPU in one submission: count pass, exclusive scan, ranges and
//! indirect arguments, then an indirectly dispatched evaluation pass (see `crate::tolerance` for
//! the bound). Vertex buffers are sized by the guaranteed uniform count of every piece, so nothing
//! is ever dropped; the exact totals are in the draw arguments.

use crate::cpu::curve::Dim;
use crate::cpu::segment::Segment;
use crate::error::{Error, Result};
use crate::eval::{SegmentSamples, Tessellation};
use crate::gpu::engine::{
    binding_limits, compute_pipeline, kernel_layout, map_read, staging_copy, storage,
    uniform_entry, unused_buffers,
};
use crate::gpu::layout::*;
use crate::gpu::{shaders, Kernel};
use crate::tolerance::{self, CapPolicy, FlattenOptions, PiecePlan, ROUNDS, TABLE_K as K};
use glam::DVec3;
use std::ops::Range;
use wgpu::util::DeviceExt;

/// One piece read back: positions, attributes, parameters u, status.
type PieceData = (Vec<[f32; 4]>, Vec<VertexAttributes>, Vec<f64>, u32);

/// Pipelines of adaptive tessellation and of the scan.
pub struct AdaptiveEngine {
    group0: wgpu::BindGroupLayout,
    group1: wgpu::BindGroupLayout,
    scan_layout: wgpu::BindGroupLayout,
    /// Count, verify, update, ranges, eval: for degree ≤ 3 ([`shaders::CUBIC_POINTS`]), degree
    /// ≤ 7 ([`shaders::SMALL_POINTS`]) and any degree (by [`size_class`]).
    variants: [[wgpu::ComputePipeline; 5]; 3],
    scan_block: wgpu::ComputePipeline,
    scan_add: wgpu::ComputePipeline,
    dummy_read: wgpu::Buffer,
    dummy_write: wgpu::Buffer,
    max_binding: u64,
    max_per_dim: u32,
}

/// One batch of pieces, resident on the GPU after submission.
pub struct AdaptiveChunk {
    /// Global piece indices in this chunk.
    pub pieces: Range<usize>,
    /// Positions (`vec4<f32>` per vertex), `VERTEX | STORAGE`; holds `capacity` vertices, of which
    /// the draw arguments say how many are used.
    pub positions: wgpu::Buffer,
    /// Attributes when requested.
    pub attributes: Option<wgpu::Buffer>,
    /// Per piece [`DrawArgs`] (line strip of each piece), then one for the whole chunk;
    /// `INDIRECT | STORAGE`.
    pub draws: wgpu::Buffer,
    /// Vertices per piece.
    pub counts: wgpu::Buffer,
    /// First vertex of each piece (the exclusive scan of `counts`).
    pub offsets: wgpu::Buffer,
    /// Per piece status bits (`STATUS_*`).
    pub status: wgpu::Buffer,
    /// Per piece density tables.
    pub tables: wgpu::Buffer,
    /// [total, x, y, z]: the total and the indirect dispatch of the evaluation pass.
    pub dispatch: wgpu::Buffer,
    /// Vertex capacity of `positions`.
    pub capacity: u32,
}

/// The GPU-resident result of [`AdaptiveEngine::record`].
pub struct GpuFlattening {
    /// The batches, in piece order.
    pub chunks: Vec<AdaptiveChunk>,
    /// The pieces of every input segment.
    pub plan: PiecePlan,
    /// The options used.
    pub options: FlattenOptions,
}

fn storage_init(
    device: &wgpu::Device,
    label: &str,
    bytes: &[u8],
    usage: wgpu::BufferUsages,
) -> wgpu::Buffer {
    device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some(label),
        contents: bytes,
        usage,
    })
}

fn buffer(
    device: &wgpu::Device,
    label: &str,
    size: u64,
    usage: wgpu::BufferUsages,
) -> wgpu::Buffer {
    device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size: size.max(16),
        usage,
        mapped_at_creation: false,
    })
}

impl AdaptiveEngine {
    /// Build the pipelines on `device`.
    pub fn new(device: &wgpu::Device) -> Result<Self> {
        Self::with_max_binding(device, None)
    }

    /// Build the pipelines, capping every storage binding at `max_binding_bytes` (to force
    /// several chunks in tests); `None`: the device limit.
    pub fn with_max_binding(device: &wgpu::Device, max_binding_bytes: Option<u64>) -> Result<Self> {
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let group0 = kernel_layout(device);
        let group1 = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("casteljau adaptive"),
            entries: &[
                uniform_entry(0),
                storage(1, true),
                storage(2, false),
                storage(3, false),
                storage(4, false),
                storage(5, false),
                storage(6, false),
                storage(7, false),
                storage(8, false),
                storage(9, true),
            ],
        });
        let scan_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("casteljau scan"),
            entries: &[uniform_entry(0), storage(1, false), storage(2, false)],
        });
        let make = |kernel: Kernel, layouts: &[Option<&wgpu::BindGroupLayout>], points: u32| {
            let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: Some(kernel.entry_point()),
                bind_group_layouts: layouts,
                immediate_size: 0,
            });
            compute_pipeline(
                device,
                kernel,
                shaders::source_with_points(kernel, points),
                &layout,
            )
        };
        let two = [Some(&group0), Some(&group1)];
        let variant = |points| {
            [
                Kernel::AdaptiveCount,
                Kernel::AdaptiveVerify,
                Kernel::AdaptiveUpdate,
                Kernel::AdaptiveRanges,
                Kernel::AdaptiveEval,
            ]
            .map(|k| make(k, &two, points))
        };
        let variants = [
            variant(shaders::CUBIC_POINTS),
            variant(shaders::SMALL_POINTS),
            variant(MAX_POINTS),
        ];
        let scan_block = make(Kernel::ScanBlock, &[Some(&scan_layout)], MAX_POINTS);
        let scan_add = make(Kernel::ScanAdd, &[Some(&scan_layout)], MAX_POINTS);
        let (dummy_read, dummy_write) = unused_buffers(device);
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(Error::Gpu(e.to_string()));
        }
        let (max_binding, max_per_dim) = binding_limits(device, max_binding_bytes);
        Ok(Self {
            group0,
            group1,
            scan_layout,
            variants,
            scan_block,
            scan_add,
            dummy_read,
            dummy_write,
            max_binding,
            max_per_dim,
        })
    }

    fn groups(&self, invocations: u32, size: u32) -> (u32, u32) {
        let groups = invocations.div_ceil(size).max(1);
        let x = groups.min(self.max_per_dim);
        (x, groups.div_ceil(x))
    }

    /// Record an exclusive prefix sum of the first `len` u32 of `data`, in place, into `encoder`:
    /// blocks of 256 are scanned, their totals scanned recursively, and added back.
    pub fn record_scan(
        &self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        data: &wgpu::Buffer,
        len: u32,
    ) {
        let usage = wgpu::BufferUsages::STORAGE;
        let mut lens = vec![len];
        let mut sums: Vec<wgpu::Buffer> = Vec::new();
        loop {
            let blocks = lens.last().expect("non-empty").div_ceil(256).max(1);
            sums.push(buffer(
                device,
                "casteljau scan sums",
                u64::from(blocks) * 4,
                usage,
            ));
            if blocks <= 1 {
                break;
            }
            lens.push(blocks);
        }
        let level_data = |i: usize| if i == 0 { data } else { &sums[i - 1] };
        let bind = |i: usize| {
            let params = ScanParams {
                len: lens[i],
                ..Default::default()
            };
            let u = storage_init(
                device,
                "casteljau scan params",
                bytemuck::bytes_of(&params),
                wgpu::BufferUsages::UNIFORM,
            );
            device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("casteljau scan"),
                layout: &self.scan_layout,
                entries: &[
                    wgpu::BindGroupEntry {
                        binding: 0,
                        resource: u.as_entire_binding(),
                    },
                    wgpu::BindGroupEntry {
                        binding: 1,
                        resource: level_data(i).as_entire_binding(),
                    },
                    wgpu::BindGroupEntry {
                        binding: 2,
                        resource: sums[i].as_entire_binding(),
                    },
                ],
            })
        };
        let binds: Vec<wgpu::BindGroup> = (0..lens.len()).map(bind).collect();
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("casteljau scan"),
            timestamp_writes: None,
        });
        for (i, b) in binds.iter().enumerate() {
            pass.set_pipeline(&self.scan_block);
            pass.set_bind_group(0, b, &[]);
            let (x, y) = self.groups(lens[i], 256);
            pass.dispatch_workgroups(x, y, 1);
        }
        for i in (0..lens.len().saturating_sub(1)).rev() {
            pass.set_pipeline(&self.scan_add);
            pass.set_bind_group(0, &binds[i], &[]);
            let (x, y) = self.groups(lens[i], 256);
            pass.dispatch_workgroups(x, y, 1);
        }
    }

    /// Plan the pieces and record every pass into `encoder`; the buffers are valid once it is
    /// submitted. Errors: bad options, bad segments, a piece that cannot fit one binding.
    pub fn record(
        &self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        segments: &[Segment],
        options: &FlattenOptions,
    ) -> Result<GpuFlattening> {
        let plan = tolerance::plan_pieces(segments, options, tolerance::GPU_EPS, true)?;
        let per_vertex: u64 = if options.attributes.any() { 32 } else { 16 };
        let bound = |p: &tolerance::PieceSpec| {
            u64::from(p.uniform_chords.saturating_add(1).min(options.cap))
        };
        // Split into batches whose buffers fit one binding.
        let mut batches: Vec<Range<usize>> = Vec::new();
        let (mut start, mut verts, mut pts) = (0usize, 0u64, 0u64);
        for (i, p) in plan.pieces.iter().enumerate() {
            let (v, n) = (bound(p), p.hom.len() as u64);
            let pieces = (i - start + 1) as u64;
            // A batch runs the kernel build of its largest piece (`size_class`); batches are cut
            // by size only, since cutting at every change of class would make one batch per run
            // of pieces in mixed-degree input.
            let fits = (verts + v) * per_vertex <= self.max_binding
                && (pts + n) * 16 <= self.max_binding
                && pieces * u64::from(TABLE_STRIDE) * 4 <= self.max_binding
                && verts + v <= u64::from(u32::MAX);
            if !fits {
                if i == start {
                    return Err(Error::InvalidArgument {
                        name: "tolerance",
                        reason: format!(
                            "a piece may need {v} vertices, over the {}-byte binding limit",
                            self.max_binding
                        ),
                    }
                    .in_segment(p.input));
                }
                batches.push(start..i);
                start = i;
                verts = 0;
                pts = 0;
            }
            verts += v;
            pts += n;
        }
        if start < plan.pieces.len() {
            batches.push(start..plan.pieces.len());
        }
        let scope = device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let chunks = batches
            .into_iter()
            .map(|r| {
                let capacity: u64 = plan.pieces[r.clone()].iter().map(bound).sum();
                self.record_batch(device, encoder, &plan, r, capacity as u32, options)
            })
            .collect();
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(Error::Gpu(e.to_string()));
        }
        Ok(GpuFlattening {
            chunks,
            plan,
            options: *options,
        })
    }

    fn record_batch(
        &self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        plan: &PiecePlan,
        range: Range<usize>,
        capacity: u32,
        options: &FlattenOptions,
    ) -> AdaptiveChunk {
        let specs = &plan.pieces[range.clone()];
        let count = specs.len() as u32;
        let (pieces, points) = pack_pieces(specs);
        let class = specs.iter().map(size_class).max().unwrap_or(0);
        let [count_k, verify_k, update_k, ranges_k, eval_k] = &self.variants[class];
        let a = options.attributes;
        let (px, py) = self.groups(count, 64);
        let params = Params {
            segment_count: count,
            vertex_count: count,
            row_stride: px * 64,
            attributes: adaptive_params(count, options).attributes,
            ..Default::default()
        };
        let verify_total: u64 = specs.iter().map(|p| u64::from(p.uniform_chords)).sum();
        let verify_total = verify_total.min(u64::from(u32::MAX)) as u32;
        let mut chord_offsets = Vec::with_capacity(specs.len());
        let mut acc = 0u32;
        for p in specs {
            chord_offsets.push(acc);
            acc = acc.saturating_add(p.uniform_chords);
        }
        use wgpu::BufferUsages as U;
        let out = U::STORAGE | U::COPY_SRC;
        let params_buf = storage_init(
            device,
            "casteljau params",
            bytemuck::bytes_of(&params),
            U::UNIFORM,
        );
        // One parameter block per update round (the last one finalizes), the verify pass uses
        // the first one's layout.
        let (vx, vy) = self.groups(verify_total, 64);
        let verify_params = Params {
            row_stride: vx * 64,
            ..params
        };
        let verify_params_buf = storage_init(
            device,
            "casteljau verify params",
            bytemuck::bytes_of(&verify_params),
            U::UNIFORM,
        );
        let ap_bufs: Vec<wgpu::Buffer> = (0..ROUNDS)
            .map(|r| {
                let mut ap = adaptive_params(count, options);
                ap.verify_total = verify_total;
                ap.finalize = u32::from(r + 1 == ROUNDS);
                storage_init(
                    device,
                    "casteljau adaptive params",
                    bytemuck::bytes_of(&ap),
                    U::UNIFORM,
                )
            })
            .collect();
        let points_buf = storage_init(
            device,
            "casteljau points",
            bytemuck::cast_slice(&points),
            U::STORAGE,
        );
        let pieces_buf = storage_init(
            device,
            "casteljau pieces",
            bytemuck::cast_slice(&pieces),
            U::STORAGE,
        );
        let offsets_buf = storage_init(
            device,
            "casteljau chord offsets",
            bytemuck::cast_slice(&chord_offsets),
            U::STORAGE,
        );
        let n = u64::from(count);
        let counts = buffer(device, "casteljau counts", n * 4, out);
        let offsets = buffer(device, "casteljau offsets", n * 4, out | U::COPY_DST);
        let tables = buffer(
            device,
            "casteljau tables",
            n * u64::from(TABLE_STRIDE) * 4,
            out,
        );
        let status = buffer(device, "casteljau status", n * 4, out);
        let bounds = buffer(device, "casteljau bounds", n * 4, U::STORAGE);
        let draws = buffer(device, "casteljau draws", (n + 1) * 16, out | U::INDIRECT);
        let dispatch = buffer(device, "casteljau dispatch", 16, out | U::INDIRECT);
        let positions = buffer(
            device,
            "casteljau positions",
            u64::from(capacity) * 16,
            out | U::VERTEX,
        );
        let attrs = a.any().then(|| {
            buffer(
                device,
                "casteljau attributes",
                u64::from(capacity) * 32,
                out | U::VERTEX,
            )
        });
        fn entry(binding: u32, b: &wgpu::Buffer) -> wgpu::BindGroupEntry<'_> {
            wgpu::BindGroupEntry {
                binding,
                resource: b.as_entire_binding(),
            }
        }
        let group0 = |params: &wgpu::Buffer| {
            device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("casteljau adaptive 0"),
                layout: &self.group0,
                entries: &[
                    entry(0, params),
                    entry(1, &self.dummy_read),
                    entry(2, &points_buf),
                    entry(3, &positions),
                    entry(4, attrs.as_ref().unwrap_or(&self.dummy_write)),
                    entry(5, &self.dummy_read),
                    entry(6, &self.dummy_read),
                ],
            })
        };
        let bind0 = group0(&params_buf);
        let bind0_verify = group0(&verify_params_buf);
        // The evaluation pass reads the totals from a copy: the dispatch buffer itself is its
        // indirect argument and cannot also be bound as storage there.
        let dispatch_copy = buffer(
            device,
            "casteljau dispatch copy",
            16,
            U::STORAGE | U::COPY_DST,
        );
        let group1 = |ap: &wgpu::Buffer, last: &wgpu::Buffer| {
            device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("casteljau adaptive 1"),
                layout: &self.group1,
                entries: &[
                    entry(0, ap),
                    entry(1, &pieces_buf),
                    entry(2, &counts),
                    entry(3, &offsets),
                    entry(4, &tables),
                    entry(5, &status),
                    entry(6, &draws),
                    entry(7, last),
                    entry(8, &bounds),
                    entry(9, &offsets_buf),
                ],
            })
        };
        let rounds: Vec<wgpu::BindGroup> = ap_bufs.iter().map(|b| group1(b, &dispatch)).collect();
        let bind1 = &rounds[ROUNDS as usize - 1];
        let bind1_eval = group1(&ap_bufs[0], &dispatch_copy);
        {
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("adaptive_count"),
                timestamp_writes: None,
            });
            pass.set_pipeline(count_k);
            pass.set_bind_group(0, &bind0, &[]);
            pass.set_bind_group(1, bind1, &[]);
            pass.dispatch_workgroups(px, py, 1);
            for round in &rounds {
                pass.set_pipeline(verify_k);
                pass.set_bind_group(0, &bind0_verify, &[]);
                pass.set_bind_group(1, round, &[]);
                pass.dispatch_workgroups(vx, vy, 1);
                pass.set_pipeline(update_k);
                pass.set_bind_group(0, &bind0, &[]);
                pass.dispatch_workgroups(px, py, 1);
            }
        }
        encoder.copy_buffer_to_buffer(&counts, 0, &offsets, 0, n * 4);
        self.record_scan(device, encoder, &offsets, count);
        {
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("adaptive_ranges"),
                timestamp_writes: None,
            });
            pass.set_pipeline(ranges_k);
            pass.set_bind_group(0, &bind0, &[]);
            pass.set_bind_group(1, bind1, &[]);
            pass.dispatch_workgroups(px, py, 1);
        }
        encoder.copy_buffer_to_buffer(&dispatch, 0, &dispatch_copy, 0, 16);
        {
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("adaptive_eval"),
                timestamp_writes: None,
            });
            pass.set_pipeline(eval_k);
            pass.set_bind_group(0, &bind0, &[]);
            pass.set_bind_group(1, &bind1_eval, &[]);
            pass.dispatch_workgroups_indirect(&dispatch, 4);
        }
        AdaptiveChunk {
            pieces: range,
            positions,
            attributes: attrs,
            draws,
            counts,
            offsets,
            status,
            tables,
            dispatch,
            capacity,
        }
    }

    /// Block until the result is read back; also returns the input segments clipped by the cap.
    pub fn read_back(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        out: &GpuFlattening,
    ) -> Result<(Tessellation, Vec<usize>)> {
        let mut encoder = device.create_command_encoder(&Default::default());
        let staged: Vec<_> = out
            .chunks
            .iter()
            .map(|c| {
                let s = |b: &wgpu::Buffer, e: &mut wgpu::CommandEncoder| staging_copy(device, e, b);
                (
                    s(&c.counts, &mut encoder),
                    s(&c.offsets, &mut encoder),
                    s(&c.status, &mut encoder),
                    s(&c.tables, &mut encoder),
                    s(&c.positions, &mut encoder),
                    c.attributes.as_ref().map(|b| s(b, &mut encoder)),
                )
            })
            .collect();
        queue.submit([encoder.finish()]);
        // Per global piece: (positions, attributes, u values).
        let mut per_piece: Vec<PieceData> = Vec::with_capacity(out.plan.pieces.len());
        for (c, (counts, offsets, status, tables, positions, attrs)) in
            out.chunks.iter().zip(&staged)
        {
            let counts: Vec<u32> = bytemuck::cast_slice(&map_read(device, counts)?).to_vec();
            let offsets: Vec<u32> = bytemuck::cast_slice(&map_read(device, offsets)?).to_vec();
            let status: Vec<u32> = bytemuck::cast_slice(&map_read(device, status)?).to_vec();
            let tables: Vec<f32> = bytemuck::cast_slice(&map_read(device, tables)?).to_vec();
            let pos: Vec<[f32; 4]> = bytemuck::cast_slice(&map_read(device, positions)?).to_vec();
            let att: Vec<VertexAttributes> = match attrs {
                Some(a) => bytemuck::cast_slice(&map_read(device, a)?).to_vec(),
                None => Vec::new(),
            };
            for local in 0..c.pieces.len() {
                let (o, n) = (offsets[local] as usize, counts[local] as usize);
                if o + n > c.capacity as usize {
                    return Err(Error::Gpu(format!(
                        "piece {} wrote past the vertex capacity",
                        c.pieces.start + local
                    )));
                }
                let base = local * TABLE_STRIDE as usize;
                let mut table = [0.0f64; K + 1];
                for (j, t) in table.iter_mut().enumerate() {
                    *t = f64::from(tables[base + j]);
                }
                let uniform = status[local] & STATUS_UNIFORM != 0;
                let chords = n as u32 - 1;
                let us = (0..n as u32)
                    .map(|k| tolerance::placement(&table, uniform, chords, k))
                    .collect();
                per_piece.push((
                    pos[o..o + n].to_vec(),
                    if att.is_empty() {
                        Vec::new()
                    } else {
                        att[o..o + n].to_vec()
                    },
                    us,
                    status[local],
                ));
            }
        }
        let a = out.options.attributes;
        let mut over = Vec::new();
        let mut segs = Vec::with_capacity(out.plan.of_segment.len());
        for (i, range) in out.plan.of_segment.iter().enumerate() {
            let mut s = SegmentSamples::default();
            let (mut tan, mut nor, mut cur) = (Vec::new(), Vec::new(), Vec::new());
            let mut capped = false;
            for (j, pi) in range.clone().enumerate() {
                let spec = &out.plan.pieces[pi];
                let (pos, att, us, st) = &per_piece[pi];
                capped |= st & STATUS_OVER_CAP != 0;
                let first = usize::from(j > 0);
                for k in first..pos.len() {
                    let p = pos[k];
                    s.points
                        .push(DVec3::new(p[0].into(), p[1].into(), p[2].into()));
                    if a.t && !att.is_empty() {
                        s.t.push(att[k].tangent_t[3].into());
                    } else {
                        s.t.push(spec.t0 + (spec.t1 - spec.t0) * us[k]);
                    }
                    if a.needs_derivatives() {
                        let v = |q: [f32; 4]| DVec3::new(q[0].into(), q[1].into(), q[2].into());
                        tan.push(v(att[k].tangent_t));
                        nor.push(v(att[k].normal_curvature));
                        cur.push(att[k].normal_curvature[3].into());
                    }
                }
            }
            if a.needs_derivatives() {
                s.tangent = a.tangent.then_some(tan);
                s.normal = a.normal.then_some(nor);
                s.curvature = a.curvature.then_some(cur);
            }
            if capped {
                if out.options.on_cap == CapPolicy::Error {
                    return Err(tolerance::over_cap_error(i, out.options.cap));
                }
                over.push(i);
            }
            segs.push(s);
        }
        Ok((Tessellation { segments: segs }, over))
    }

    /// Record, submit, read back: the blocking call.
    pub fn flatten(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        segments: &[Segment],
        options: &FlattenOptions,
    ) -> Result<(Tessellation, Vec<usize>)> {
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let mut encoder = device.create_command_encoder(&Default::default());
        let out = self.record(device, &mut encoder, segments, options);
        queue.submit([encoder.finish()]);
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(Error::Gpu(e.to_string()));
        }
        self.read_back(device, queue, &out?)
    }
}

/// Which kernel build a piece needs: 0 for degree ≤ 3, 1 for degree ≤ 7, 2 otherwise (the
/// builds' private arrays hold 4, 8 and 32 points; lavapipe keeps them in memory).
pub fn size_class(p: &tolerance::PieceSpec) -> usize {
    let points = p.hom.len() as u32;
    if points <= shaders::CUBIC_POINTS {
        0
    } else if points <= shaders::SMALL_POINTS {
        1
    } else {
        2
    }
}

/// The GPU records and f32 control points of pieces.
pub fn pack_pieces(specs: &[tolerance::PieceSpec]) -> (Vec<Piece>, Vec<[f32; 4]>) {
    let mut points: Vec<[f32; 4]> = Vec::new();
    let pieces = specs
        .iter()
        .map(|p| {
            let first = points.len() as u32;
            points.extend(p.hom.iter().map(|h| h.as_vec4().to_array()));
            Piece {
                first_point: first,
                degree: (p.hom.len() - 1) as u32,
                uniform_chords: p.uniform_chords,
                flags: if p.dim == Dim::Three { FLAG_3D } else { 0 },
                t0: p.t0 as f32,
                t1: p.t1 as f32,
                margin: p.margin as f32,
                _pad: 0,
                origin: p.origin.as_vec3().extend(0.0).to_array(),
            }
        })
        .collect();
    (pieces, points)
}

/// The adaptive kernels' parameters for `count` pieces.
pub fn adaptive_params(count: u32, options: &FlattenOptions) -> AdaptiveParams {
    let a = options.attributes;
    AdaptiveParams {
        piece_count: count,
        cap: options.cap,
        attributes: (a.t as u32 * ATTR_T)
            | (a.tangent as u32 * ATTR_TANGENT)
            | (a.normal as u32 * ATTR_NORMAL)
            | (a.curvature as u32 * ATTR_CURVATURE),
        finalize: 0,
        tolerance: options.tolerance as f32,
        verify_total: 0,
        ..Default::default()
    }
}
