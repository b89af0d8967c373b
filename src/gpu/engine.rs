//! The GPU engine: pipelines built once per device, batches recorded into the caller's encoder,
//! output left in `VERTEX | STORAGE` buffers, and a blocking read-back for offline users.

use super::batch::{dispatch_size, plan, Batch};
use super::layout::{VertexAttributes, MAX_POINTS};
use super::{shaders, Kernel};
use crate::cpu::bernstein::stirling_table;
use crate::cpu::segment::{Method, Segment};
use crate::error::{Error, Result};
use crate::eval::{Request, SegmentSamples, Tessellation};
use glam::DVec3;
use std::ops::Range;
use wgpu::util::DeviceExt;

/// Options of an [`Engine`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[non_exhaustive]
pub struct EngineOptions {
    /// Cap on the bytes of any one storage binding, below the device's own limit (to force
    /// several chunks, or to leave memory to the renderer). `None`: the device limit.
    pub max_binding_bytes: Option<u64>,
}

impl EngineOptions {
    /// Set [`EngineOptions::max_binding_bytes`].
    pub fn max_binding_bytes(mut self, bytes: u64) -> Self {
        self.max_binding_bytes = Some(bytes);
        self
    }
}

/// Compute pipelines for every kernel on one device.
pub struct Engine {
    layout: wgpu::BindGroupLayout,
    pipelines: Vec<(Kernel, wgpu::ComputePipeline)>,
    /// de Casteljau for batches of degree ≤ 3 ([`shaders::CUBIC_POINTS`]).
    cubic: wgpu::ComputePipeline,
    /// The cubic builds writing [`shaders::CUBIC_BLOCKS`] vertices per invocation.
    cubic_blocks: Vec<(u32, wgpu::ComputePipeline)>,
    stirling: wgpu::Buffer,
    dummy_read: wgpu::Buffer,
    dummy_write: wgpu::Buffer,
    max_binding: u64,
    max_per_dim: u32,
}

/// Output of one batch, resident on the GPU.
pub struct GpuChunk {
    /// Which input segments it holds.
    pub segments: Range<usize>,
    /// Positions, `vec4<f32>` (x, y, z, 1) per vertex; usage `VERTEX | STORAGE | COPY_SRC`.
    pub positions: wgpu::Buffer,
    /// Attributes ([`VertexAttributes`], 32 bytes per vertex) when requested.
    pub attributes: Option<wgpu::Buffer>,
    /// Vertices in this chunk.
    pub vertex_count: u32,
    /// Per segment of the chunk: first vertex and count, for `draw(first..first + count, ..)`.
    pub ranges: Vec<(u32, u32)>,
}

/// The GPU-resident result of [`Engine::record`], valid once the encoder is submitted.
pub struct GpuTessellation {
    /// One chunk per dispatch, in input order.
    pub chunks: Vec<GpuChunk>,
}

/// Raw per-vertex output of one chunk, read back.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ChunkData {
    /// Positions per vertex.
    pub positions: Vec<[f32; 4]>,
    /// Attributes per vertex (empty when not requested).
    pub attributes: Vec<VertexAttributes>,
}

pub(crate) fn storage(binding: u32, read_only: bool) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Storage { read_only },
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

/// The group-0 layout every kernel shares (`shaders/shared.wgsl`).
pub(crate) fn kernel_layout(device: &wgpu::Device) -> wgpu::BindGroupLayout {
    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("casteljau"),
        entries: &[
            uniform_entry(0),
            storage(1, true),
            storage(2, true),
            storage(3, false),
            storage(4, false),
            storage(5, true),
            storage(6, true),
        ],
    })
}

pub(crate) fn uniform_entry(binding: u32) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Uniform,
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

/// Block until `buf` (`MAP_READ`) is mapped and return its bytes.
pub(crate) fn map_read(device: &wgpu::Device, buf: &wgpu::Buffer) -> Result<Vec<u8>> {
    let (tx, rx) = std::sync::mpsc::channel();
    buf.slice(..).map_async(wgpu::MapMode::Read, move |r| {
        let _ = tx.send(r);
    });
    device
        .poll(wgpu::PollType::wait_indefinitely())
        .map_err(|e| Error::Gpu(e.to_string()))?;
    rx.recv()
        .map_err(|e| Error::Gpu(e.to_string()))?
        .map_err(|e| Error::Gpu(e.to_string()))?;
    let bytes = buf
        .slice(..)
        .get_mapped_range()
        .map_err(|e| Error::Gpu(e.to_string()))?
        .to_vec();
    buf.unmap();
    Ok(bytes)
}

/// Copy `src` into a new `MAP_READ` buffer in `encoder`.
pub(crate) fn staging_copy(
    device: &wgpu::Device,
    encoder: &mut wgpu::CommandEncoder,
    src: &wgpu::Buffer,
) -> wgpu::Buffer {
    let dst = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("casteljau read-back"),
        size: src.size(),
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    encoder.copy_buffer_to_buffer(src, 0, &dst, 0, src.size());
    dst
}

/// A compute pipeline for `kernel`'s entry point from WGSL `source`, with the given layout.
pub(crate) fn compute_pipeline(
    device: &wgpu::Device,
    kernel: Kernel,
    source: String,
    layout: &wgpu::PipelineLayout,
) -> wgpu::ComputePipeline {
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some(kernel.entry_point()),
        source: wgpu::ShaderSource::Wgsl(source.into()),
    });
    device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some(kernel.entry_point()),
        layout: Some(layout),
        module: &module,
        entry_point: Some(kernel.entry_point()),
        compilation_options: Default::default(),
        cache: None,
    })
}

/// Small storage buffers bound where a kernel declares a binding it does not use this time: one
/// for read-only bindings, one for a read-write binding (a buffer cannot be both in one dispatch).
pub(crate) fn unused_buffers(device: &wgpu::Device) -> (wgpu::Buffer, wgpu::Buffer) {
    let unused = |label| {
        device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size: 64,
            usage: wgpu::BufferUsages::STORAGE,
            mapped_at_creation: false,
        })
    };
    (
        unused("casteljau unused input"),
        unused("casteljau unused output"),
    )
}

/// The largest storage binding to fill (the device's limit, or `cap` below it) and the most
/// workgroups per dispatch dimension.
pub(crate) fn binding_limits(device: &wgpu::Device, cap: Option<u64>) -> (u64, u32) {
    let limits = device.limits();
    let device_max = limits
        .max_storage_buffer_binding_size
        .min(limits.max_buffer_size);
    (
        cap.map_or(device_max, |b| b.min(device_max)),
        limits.max_compute_workgroups_per_dimension,
    )
}

impl Engine {
    /// Build the pipelines on `device` with default options.
    pub fn new(device: &wgpu::Device) -> Result<Self> {
        Self::with_options(device, EngineOptions::default())
    }

    /// Build the pipelines on `device`.
    pub fn with_options(device: &wgpu::Device, options: EngineOptions) -> Result<Self> {
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let layout = kernel_layout(device);
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("casteljau"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let pipelines = Kernel::UNIFORM
            .iter()
            .map(|&k| {
                (
                    k,
                    compute_pipeline(device, k, shaders::source(k), &pipeline_layout),
                )
            })
            .collect();
        let cubic = compute_pipeline(
            device,
            Kernel::DeCasteljau,
            shaders::source_with_points(Kernel::DeCasteljau, shaders::CUBIC_POINTS),
            &pipeline_layout,
        );
        let cubic_blocks = shaders::CUBIC_BLOCKS
            .iter()
            .map(|&b| {
                let source = shaders::cubic_block_source(b);
                (
                    b,
                    compute_pipeline(device, Kernel::DeCasteljau, source, &pipeline_layout),
                )
            })
            .collect();
        let table = stirling_table();
        let flat: Vec<f32> = (0..MAX_POINTS as usize)
            .flat_map(|m| (0..MAX_POINTS as usize).map(move |k| table[m][k] as f32))
            .collect();
        let stirling = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("casteljau stirling"),
            contents: bytemuck::cast_slice(&flat),
            usage: wgpu::BufferUsages::STORAGE,
        });
        let (dummy_read, dummy_write) = unused_buffers(device);
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(Error::Gpu(e.to_string()));
        }
        let (max_binding, max_per_dim) = binding_limits(device, options.max_binding_bytes);
        Ok(Self {
            layout,
            pipelines,
            cubic,
            cubic_blocks,
            stirling,
            dummy_read,
            dummy_write,
            max_binding,
            max_per_dim,
        })
    }

    fn pipeline(&self, kernel: Kernel) -> &wgpu::ComputePipeline {
        &self
            .pipelines
            .iter()
            .find(|(k, _)| *k == kernel)
            .expect("every kernel is built")
            .1
    }

    /// The largest storage binding this engine fills.
    pub fn max_binding_bytes(&self) -> u64 {
        self.max_binding
    }

    /// Upload `segments` and record the evaluation of `request` into `encoder`. The output
    /// buffers are valid once the encoder has been submitted; nothing is read back.
    pub fn record(
        &self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        segments: &[Segment],
        request: &Request,
    ) -> Result<GpuTessellation> {
        let kernel = Kernel::for_method(request.method);
        let batches = plan(segments, request, self.max_binding)?;
        let scope = device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let chunks = batches
            .iter()
            .map(|b| self.record_batch(device, encoder, kernel, b))
            .collect();
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(Error::Gpu(e.to_string()));
        }
        Ok(GpuTessellation { chunks })
    }

    /// Record the trivial write kernel over `vertex_count` vertices into a fresh positions buffer
    /// (the bandwidth reference of `casteljau bench`).
    pub fn record_fill(
        &self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        vertex_count: u32,
    ) -> GpuChunk {
        let batch = Batch {
            params: super::layout::Params {
                vertex_count,
                segment_count: 1,
                chunk: 1,
                ..Default::default()
            },
            records: vec![Default::default()],
            points: vec![[0.0; 4]],
            ..Default::default()
        };
        self.record_batch(device, encoder, Kernel::Fill, &batch)
    }

    fn record_batch(
        &self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        kernel: Kernel,
        b: &Batch,
    ) -> GpuChunk {
        let vertex_count = b.params.vertex_count;
        // The de Casteljau variants: cubic block, cubic, general.
        let cubic = kernel == Kernel::DeCasteljau
            && b.records.iter().all(|r| r.degree < shaders::CUBIC_POINTS);
        let block = self.cubic_blocks.iter().find(|(size, _)| {
            cubic
                && b.explicit_u.is_empty()
                && b.params.equal_count != 0
                && b.params.equal_count % size == 0
        });
        let (pipeline, invocations) = match (block, cubic) {
            (Some((size, p)), _) => (p, vertex_count / size),
            (None, true) => (&self.cubic, vertex_count),
            _ => (self.pipeline(kernel), vertex_count),
        };
        let (gx, gy, row_stride) = dispatch_size(invocations, self.max_per_dim);
        let mut params = b.params;
        params.row_stride = row_stride;
        let init = |label: &str, contents: &[u8], usage| {
            device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents,
                usage,
            })
        };
        let uniform = init(
            "casteljau params",
            bytemuck::bytes_of(&params),
            wgpu::BufferUsages::UNIFORM,
        );
        let records = init(
            "casteljau segments",
            bytemuck::cast_slice(&b.records),
            wgpu::BufferUsages::STORAGE,
        );
        let points = init(
            "casteljau points",
            bytemuck::cast_slice(&b.points),
            wgpu::BufferUsages::STORAGE,
        );
        let explicit = (!b.explicit_u.is_empty()).then(|| {
            init(
                "casteljau explicit u",
                bytemuck::cast_slice(&b.explicit_u),
                wgpu::BufferUsages::STORAGE,
            )
        });
        let out_usage =
            wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC;
        let positions = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("casteljau positions"),
            size: (u64::from(vertex_count) * 16).max(16),
            usage: out_usage,
            mapped_at_creation: false,
        });
        let attributes = (b.params.attributes != 0).then(|| {
            device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("casteljau attributes"),
                size: (u64::from(vertex_count) * 32).max(32),
                usage: out_usage,
                mapped_at_creation: false,
            })
        });
        let bind = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("casteljau"),
            layout: &self.layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: uniform.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: records.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: points.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 3,
                    resource: positions.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 4,
                    resource: attributes
                        .as_ref()
                        .unwrap_or(&self.dummy_write)
                        .as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 5,
                    resource: explicit
                        .as_ref()
                        .unwrap_or(&self.dummy_read)
                        .as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 6,
                    resource: self.stirling.as_entire_binding(),
                },
            ],
        });
        {
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some(kernel.entry_point()),
                timestamp_writes: None,
            });
            pass.set_pipeline(pipeline);
            pass.set_bind_group(0, &bind, &[]);
            pass.dispatch_workgroups(gx, gy, 1);
        }
        GpuChunk {
            segments: b.segments.clone(),
            positions,
            attributes,
            vertex_count,
            ranges: b
                .records
                .iter()
                .map(|r| (r.out_offset, r.out_count))
                .collect(),
        }
    }

    /// Block until the chunks' buffers are read back.
    pub fn read_back(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        out: &GpuTessellation,
    ) -> Result<Vec<ChunkData>> {
        let mut encoder = device.create_command_encoder(&Default::default());
        let staging: Vec<_> = out
            .chunks
            .iter()
            .map(|c| {
                let p = staging_copy(device, &mut encoder, &c.positions);
                let a = c
                    .attributes
                    .as_ref()
                    .map(|b| staging_copy(device, &mut encoder, b));
                (p, a, c.vertex_count as usize)
            })
            .collect();
        queue.submit([encoder.finish()]);
        staging
            .iter()
            .map(|(p, a, n)| {
                let pb = map_read(device, p)?;
                let positions: Vec<[f32; 4]> = bytemuck::cast_slice(&pb[..n * 16]).to_vec();
                let attributes = match a {
                    Some(a) => bytemuck::cast_slice(&map_read(device, a)?[..n * 32]).to_vec(),
                    None => Vec::new(),
                };
                Ok(ChunkData {
                    positions,
                    attributes,
                })
            })
            .collect()
    }

    /// Record, submit and read back: the blocking call for offline users.
    pub fn evaluate(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        segments: &[Segment],
        request: &Request,
    ) -> Result<Tessellation> {
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let mut encoder = device.create_command_encoder(&Default::default());
        let out = self.record(device, &mut encoder, segments, request);
        queue.submit([encoder.finish()]);
        let out = out?;
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(Error::Gpu(e.to_string()));
        }
        let data = self.read_back(device, queue, &out)?;
        Ok(assemble(segments, request, &out, &data))
    }
}

/// Turn read-back chunks into per-segment samples (t values from the request, in f64).
pub fn assemble(
    segments: &[Segment],
    request: &Request,
    out: &GpuTessellation,
    data: &[ChunkData],
) -> Tessellation {
    let a = request.attributes;
    let mut result = Vec::with_capacity(segments.len());
    for (chunk, d) in out.chunks.iter().zip(data) {
        for (local, i) in chunk.segments.clone().enumerate() {
            let (first, count) = chunk.ranges[local];
            let range = first as usize..(first + count) as usize;
            let v = |p: [f32; 4]| DVec3::new(p[0].into(), p[1].into(), p[2].into());
            let mut s = SegmentSamples {
                t: request.params_of(i, &segments[i]),
                points: d.positions[range.clone()].iter().map(|p| v(*p)).collect(),
                ..Default::default()
            };
            if a.needs_derivatives() {
                let attrs = &d.attributes[range];
                let (tan, nor, cur) = frame_from_gpu(attrs);
                s.tangent = a.tangent.then_some(tan);
                s.normal = a.normal.then_some(nor);
                s.curvature = a.curvature.then_some(cur);
            }
            result.push(s);
        }
    }
    Tessellation { segments: result }
}

impl Kernel {
    /// The kernel that implements a method.
    pub fn for_method(method: Method) -> Kernel {
        match method {
            Method::DeCasteljau => Kernel::DeCasteljau,
            Method::Horner => Kernel::Horner,
            Method::ForwardClassic | Method::ForwardChunked => Kernel::ForwardDifferencing,
        }
    }
}

/// Split GPU attribute records into tangents, normals and curvatures.
fn frame_from_gpu(attrs: &[VertexAttributes]) -> (Vec<DVec3>, Vec<DVec3>, Vec<f64>) {
    let v = |p: [f32; 4]| DVec3::new(p[0].into(), p[1].into(), p[2].into());
    (
        attrs.iter().map(|a| v(a.tangent_t)).collect(),
        attrs.iter().map(|a| v(a.normal_curvature)).collect(),
        attrs.iter().map(|a| a.normal_curvature[3].into()).collect(),
    )
}
