//! wgpu descriptor helpers, written once so that a pass reads as the list of its bindings.

use super::resources::Counters;
use super::shaders::ShaderBuild;
use crate::error::{Error, Result};

/// A compute-stage storage buffer binding.
pub(crate) fn storage(binding: u32, read_only: bool) -> wgpu::BindGroupLayoutEntry {
    buffer_entry(binding, wgpu::BufferBindingType::Storage { read_only })
}

/// A compute-stage uniform buffer binding.
pub(crate) fn uniform_entry(binding: u32) -> wgpu::BindGroupLayoutEntry {
    buffer_entry(binding, wgpu::BufferBindingType::Uniform)
}

fn buffer_entry(binding: u32, ty: wgpu::BufferBindingType) -> wgpu::BindGroupLayoutEntry {
    entry(binding, wgpu::ShaderStages::COMPUTE, ty, false)
}

/// A buffer binding seen by `visibility`, with a dynamic offset when `dynamic`.
pub(crate) fn entry(
    binding: u32,
    visibility: wgpu::ShaderStages,
    ty: wgpu::BufferBindingType,
    dynamic: bool,
) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility,
        ty: wgpu::BindingType::Buffer {
            ty,
            has_dynamic_offset: dynamic,
            min_binding_size: None,
        },
        count: None,
    }
}

/// A bind group layout from its entries.
pub(crate) fn layout(
    device: &wgpu::Device,
    label: &str,
    entries: &[wgpu::BindGroupLayoutEntry],
) -> wgpu::BindGroupLayout {
    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some(label),
        entries,
    })
}

/// A compute-stage layout: a uniform at binding 0, then storage buffers (true: read-only).
pub(crate) fn compute_layout(
    device: &wgpu::Device,
    label: &str,
    read_only: &[bool],
) -> wgpu::BindGroupLayout {
    let entries: Vec<_> = std::iter::once(uniform_entry(0))
        .chain(
            read_only
                .iter()
                .enumerate()
                .map(|(i, &r)| storage(i as u32 + 1, r)),
        )
        .collect();
    layout(device, label, &entries)
}

/// The storage bindings of [`kernel_layout`] (whether each is read-only): segments, points,
/// positions, attributes, explicit u, Stirling table.
pub(crate) const KERNEL_STORAGE: [bool; 6] = [true, true, false, false, true, true];

/// The group-0 layout every kernel shares (`shaders/shared.wgsl`): params, then
/// [`KERNEL_STORAGE`].
pub(crate) fn kernel_layout(device: &wgpu::Device) -> wgpu::BindGroupLayout {
    compute_layout(device, "casteljau", &KERNEL_STORAGE)
}

/// An error naming the limit when `device` cannot bind `needed` storage buffers in one compute
/// stage, as `engine`'s pipelines do (every engine needs at most 8, WebGPU's default). wgpu's
/// own validation error would say only "GPU error" at the top.
pub(crate) fn check_storage_buffers(
    device: &wgpu::Device,
    engine: &str,
    needed: usize,
) -> Result<()> {
    let have = device.limits().max_storage_buffers_per_shader_stage;
    if u64::from(have) >= needed as u64 {
        return Ok(());
    }
    Err(Error::InvalidArgument {
        name: "device",
        reason: format!(
            "{engine} binds {needed} storage buffers in one compute stage, and this device allows \
             {have} (wgpu::Limits::max_storage_buffers_per_shader_stage): create the device with \
             at least {needed}, for example with the adapter's limits"
        ),
    })
}

/// The compute pipeline of `build` (its kernel's entry point, its source and override
/// constants) with bind group `layouts`.
pub(crate) fn compute_pipeline(
    counters: &Counters,
    device: &wgpu::Device,
    build: &ShaderBuild,
    layouts: &[&wgpu::BindGroupLayout],
) -> wgpu::ComputePipeline {
    let kernel = build.kernel;
    counters.count_pipeline();
    let layouts: Vec<Option<&wgpu::BindGroupLayout>> = layouts.iter().map(|l| Some(*l)).collect();
    let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some(kernel.entry_point()),
        bind_group_layouts: &layouts,
        immediate_size: 0,
    });
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some(kernel.entry_point()),
        source: wgpu::ShaderSource::Wgsl(build.source().into()),
    });
    device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some(kernel.entry_point()),
        layout: Some(&layout),
        module: &module,
        entry_point: Some(kernel.entry_point()),
        compilation_options: wgpu::PipelineCompilationOptions {
            constants: &build.constants,
            ..Default::default()
        },
        cache: None,
    })
}

/// Begin a compute pass without timestamps.
pub(crate) fn compute_pass<'e>(
    encoder: &'e mut wgpu::CommandEncoder,
    label: &str,
) -> wgpu::ComputePass<'e> {
    encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
        label: Some(label),
        timestamp_writes: None,
    })
}

/// Small storage buffers bound where a kernel declares a binding it does not use this time: one
/// for read-only bindings, one for a read-write binding (a buffer cannot be both in one dispatch).
pub(crate) fn unused_buffers(
    counters: &Counters,
    device: &wgpu::Device,
) -> (wgpu::Buffer, wgpu::Buffer) {
    let usage = wgpu::BufferUsages::STORAGE;
    (
        counters.buffer(device, "casteljau unused input", 64, usage),
        counters.buffer(device, "casteljau unused output", 64, usage),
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

/// Workgroups (x, y) covering `invocations` in groups of `size`, at most `max_per_dim` per
/// dimension.
pub(crate) fn groups(invocations: u32, size: u32, max_per_dim: u32) -> (u32, u32) {
    let groups = invocations.div_ceil(size).max(1);
    let x = groups.min(max_per_dim.max(1));
    (x, groups.div_ceil(x))
}

/// Block until `buf` (`MAP_READ`) is mapped and return its bytes.
pub(crate) fn map_read(device: &wgpu::Device, buf: &wgpu::Buffer) -> Result<Vec<u8>> {
    let (tx, rx) = std::sync::mpsc::channel();
    buf.slice(..).map_async(wgpu::MapMode::Read, move |r| {
        let _ = tx.send(r);
    });
    device.poll(wgpu::PollType::wait_indefinitely())?;
    rx.recv()
        .map_err(|_| Error::Gpu("the read-back was dropped before it finished".into()))?
        .map_err(Error::from)?;
    let bytes = buf.slice(..).get_mapped_range()?.to_vec();
    buf.unmap();
    Ok(bytes)
}

/// Copy `src` into a new `MAP_READ` buffer in `encoder` (read-back only: blocking paths).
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

/// Make the pipeline of the build `build` gives into `cell`, unless it holds one: the builds
/// an engine makes on the first frame that asks for them. Errors are those of [`scoped`].
pub(crate) fn lazy_pipeline(
    cell: &std::sync::OnceLock<wgpu::ComputePipeline>,
    counters: &Counters,
    device: &wgpu::Device,
    build: impl FnOnce() -> ShaderBuild,
    layouts: &[&wgpu::BindGroupLayout],
) -> Result<()> {
    if cell.get().is_none() {
        let build = build();
        let made = scoped(device, || {
            Ok(compute_pipeline(counters, device, &build, layouts))
        })?;
        // Another thread's build of the same source may have landed first: either serves.
        let _ = cell.set(made);
    }
    Ok(())
}

/// Run `f` inside a validation and out-of-memory error scope and block for the result: for the
/// blocking calls (pipeline builds, `evaluate`, `flatten`), never inside `record`.
pub(crate) fn scoped<T>(device: &wgpu::Device, f: impl FnOnce() -> Result<T>) -> Result<T> {
    let oom = device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
    let validation = device.push_error_scope(wgpu::ErrorFilter::Validation);
    let out = f();
    let v = pollster::block_on(validation.pop());
    let o = pollster::block_on(oom.pop());
    if let Some(e) = v.or(o) {
        return Err(Error::from(e));
    }
    out
}

/// `items` mapped by `f` on the host's threads (see [`crate::tolerance::par_runs`]), in order:
/// the host's share of a GPU frame.
pub(crate) fn par_map<T: Sync, U: Send>(
    items: &[T],
    per_thread: usize,
    f: impl Fn(&T) -> U + Sync,
) -> Vec<U> {
    crate::tolerance::par_runs(items, per_thread, |_, run| {
        run.iter().map(&f).collect::<Vec<U>>()
    })
    .into_iter()
    .flatten()
    .collect()
}
