//! GPU objects reused from frame to frame: grow-only buffers filled with `queue.write_buffer`, and
//! the engines' creation counters that prove a warm frame creates nothing (like vello's
//! `ResourcePool`, but owned by the caller's frame).

use std::sync::atomic::{AtomicU64, Ordering};

/// How many GPU objects an engine has created since it was built (pipelines included).
///
/// Take one before a frame and one after: a warm frame of the same size or smaller creates no
/// buffer, bind group or pipeline, so the difference is zero.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct GpuStats {
    /// Buffers created.
    pub buffers: u64,
    /// Bind groups created.
    pub bind_groups: u64,
    /// Compute and render pipelines created.
    pub pipelines: u64,
}

impl GpuStats {
    /// Objects of every kind.
    pub fn total(&self) -> u64 {
        self.buffers + self.bind_groups + self.pipelines
    }
}

impl std::ops::Add for GpuStats {
    type Output = GpuStats;
    fn add(self, other: GpuStats) -> GpuStats {
        GpuStats {
            buffers: self.buffers + other.buffers,
            bind_groups: self.bind_groups + other.bind_groups,
            pipelines: self.pipelines + other.pipelines,
        }
    }
}

impl std::ops::Sub for GpuStats {
    type Output = GpuStats;
    fn sub(self, earlier: GpuStats) -> GpuStats {
        GpuStats {
            buffers: self.buffers - earlier.buffers,
            bind_groups: self.bind_groups - earlier.bind_groups,
            pipelines: self.pipelines - earlier.pipelines,
        }
    }
}

/// Every GPU object an engine creates goes through one of these, so that it is counted.
#[derive(Debug, Default)]
pub(crate) struct Counters {
    buffers: AtomicU64,
    bind_groups: AtomicU64,
    pipelines: AtomicU64,
}

impl Counters {
    pub(crate) fn stats(&self) -> GpuStats {
        GpuStats {
            buffers: self.buffers.load(Ordering::Relaxed),
            bind_groups: self.bind_groups.load(Ordering::Relaxed),
            pipelines: self.pipelines.load(Ordering::Relaxed),
        }
    }

    /// A zero-filled buffer of at least 16 bytes.
    pub(crate) fn buffer(
        &self,
        device: &wgpu::Device,
        label: &str,
        size: u64,
        usage: wgpu::BufferUsages,
    ) -> wgpu::Buffer {
        self.buffers.fetch_add(1, Ordering::Relaxed);
        device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size: size.max(16).next_multiple_of(wgpu::COPY_BUFFER_ALIGNMENT),
            usage,
            mapped_at_creation: false,
        })
    }

    /// A buffer holding `bytes` (at least 16 bytes).
    pub(crate) fn buffer_init(
        &self,
        device: &wgpu::Device,
        label: &str,
        bytes: &[u8],
        usage: wgpu::BufferUsages,
    ) -> wgpu::Buffer {
        use wgpu::util::DeviceExt;
        self.buffers.fetch_add(1, Ordering::Relaxed);
        let mut padded;
        let contents = if bytes.len() < 16 {
            padded = bytes.to_vec();
            padded.resize(16, 0);
            &padded[..]
        } else {
            bytes
        };
        device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some(label),
            contents,
            usage,
        })
    }

    /// A bind group whose binding i is the whole of `buffers[i]`.
    pub(crate) fn bind_group(
        &self,
        device: &wgpu::Device,
        label: &str,
        layout: &wgpu::BindGroupLayout,
        buffers: &[&wgpu::Buffer],
    ) -> wgpu::BindGroup {
        let numbered: Vec<(u32, &wgpu::Buffer)> = buffers
            .iter()
            .enumerate()
            .map(|(i, b)| (i as u32, *b))
            .collect();
        self.bind_group_at(device, label, layout, &numbered)
    }

    /// A bind group of whole buffers at the given binding numbers (a layout whose bindings skip
    /// some numbers of the WGSL group it serves).
    pub(crate) fn bind_group_at(
        &self,
        device: &wgpu::Device,
        label: &str,
        layout: &wgpu::BindGroupLayout,
        buffers: &[(u32, &wgpu::Buffer)],
    ) -> wgpu::BindGroup {
        self.bind_groups.fetch_add(1, Ordering::Relaxed);
        let entries: Vec<wgpu::BindGroupEntry<'_>> = buffers
            .iter()
            .map(|&(binding, b)| wgpu::BindGroupEntry {
                binding,
                resource: b.as_entire_binding(),
            })
            .collect();
        device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some(label),
            layout,
            entries: &entries,
        })
    }

    /// Count a pipeline created elsewhere (render pipelines of the rasterizer).
    pub(crate) fn count_pipeline(&self) {
        self.pipelines.fetch_add(1, Ordering::Relaxed);
    }
}

/// A buffer that only grows: recreated (larger by at least half) when a frame needs more, else
/// refilled in place with `queue.write_buffer`.
#[derive(Debug)]
pub(crate) struct GrowBuffer {
    label: &'static str,
    usage: wgpu::BufferUsages,
    buffer: Option<wgpu::Buffer>,
}

impl GrowBuffer {
    pub(crate) fn new(label: &'static str, usage: wgpu::BufferUsages) -> Self {
        Self {
            label,
            usage: usage | wgpu::BufferUsages::COPY_DST,
            buffer: None,
        }
    }

    /// Make room for `size` bytes; true when the buffer was (re)created, so bind groups that
    /// hold it must be rebuilt.
    pub(crate) fn reserve(
        &mut self,
        counters: &Counters,
        device: &wgpu::Device,
        size: u64,
    ) -> bool {
        let size = size.max(16);
        match &self.buffer {
            Some(b) if b.size() >= size => false,
            old => {
                let grown = old.as_ref().map_or(0, |b| b.size() + b.size() / 2);
                // Grown buffers stay bindable whole: within the binding limits of their usage.
                let limits = device.limits();
                let mut max = limits.max_buffer_size;
                if self.usage.contains(wgpu::BufferUsages::STORAGE) {
                    max = max.min(limits.max_storage_buffer_binding_size);
                }
                if self.usage.contains(wgpu::BufferUsages::UNIFORM) {
                    max = max.min(limits.max_uniform_buffer_binding_size);
                }
                let max = (max / 256 * 256).max(size);
                let size = size.max(grown).next_multiple_of(256).min(max);
                self.buffer = Some(counters.buffer(device, self.label, size, self.usage));
                true
            }
        }
    }

    /// Make room for `bytes` and upload them at offset 0; true when the buffer was recreated.
    pub(crate) fn write(
        &mut self,
        counters: &Counters,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        bytes: &[u8],
    ) -> bool {
        let grown = self.reserve(counters, device, bytes.len() as u64);
        if !bytes.is_empty() {
            queue.write_buffer(self.get(), 0, bytes);
        }
        grown
    }

    /// The buffer; reserve first.
    pub(crate) fn get(&self) -> &wgpu::Buffer {
        self.buffer
            .as_ref()
            .expect("GrowBuffer::reserve runs before get")
    }
}
