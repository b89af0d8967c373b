//! Exclusive prefix sum of u32 on the GPU, in place (`shaders/scan_block.wgsl`,
//! `shaders/scan_add.wgsl`): blocks of 1024 (sixteen per invocation) are scanned, their totals
//! scanned recursively, and added back. The level buffers and bind groups are kept in [`ScanBuffers`] and reused.

use super::layout::ScanParams;
use super::resources::{Counters, GrowBuffer};
use super::shaders::ShaderBuild;
use super::util::{self, compute_layout, groups};
use super::Kernel;

/// Elements each scan workgroup handles (`BLOCK` in `shaders/scan_block.wgsl`).
const BLOCK: u32 = 1024;

/// The scan pipelines.
pub(crate) struct Scan {
    layout: wgpu::BindGroupLayout,
    block: wgpu::ComputePipeline,
    add: wgpu::ComputePipeline,
}

/// Per level: its parameters and the block sums; the bind groups of the levels.
pub(crate) struct ScanBuffers {
    params: Vec<GrowBuffer>,
    sums: Vec<GrowBuffer>,
    lens: Vec<u32>,
    binds: Vec<wgpu::BindGroup>,
}

impl ScanBuffers {
    pub(crate) fn new() -> Self {
        Self {
            params: Vec::new(),
            sums: Vec::new(),
            lens: Vec::new(),
            binds: Vec::new(),
        }
    }
}

impl Scan {
    pub(crate) fn new(counters: &Counters, device: &wgpu::Device) -> Self {
        let layout = compute_layout(device, "casteljau scan", &[false, false]);
        let build =
            |k: Kernel| util::compute_pipeline(counters, device, &ShaderBuild::new(k), &[&layout]);
        Self {
            block: build(Kernel::ScanBlock),
            add: build(Kernel::ScanAdd),
            layout,
        }
    }

    /// Upload the level parameters of a scan of the first `len` u32 of `data` (`target`); rebuild
    /// the bind groups when `rebind` (the caller recreated `data`) or a level buffer grew.
    pub(crate) fn prepare(
        &self,
        (counters, device, queue): (&Counters, &wgpu::Device, &wgpu::Queue),
        bufs: &mut ScanBuffers,
        (data, len): (&wgpu::Buffer, u32),
        mut rebind: bool,
    ) {
        let mut lens = vec![len];
        loop {
            let blocks = lens.last().copied().unwrap_or(1).div_ceil(BLOCK).max(1);
            if blocks <= 1 {
                break;
            }
            lens.push(blocks);
        }
        rebind |= lens.len() != bufs.lens.len();
        while bufs.sums.len() < lens.len() {
            use wgpu::BufferUsages as U;
            bufs.sums
                .push(GrowBuffer::new("casteljau scan sums", U::STORAGE));
            bufs.params
                .push(GrowBuffer::new("casteljau scan params", U::UNIFORM));
        }
        for (i, &l) in lens.iter().enumerate() {
            let p = ScanParams {
                len: l,
                ..Default::default()
            };
            rebind |= bufs.params[i].write(counters, device, queue, bytemuck::bytes_of(&p));
            rebind |= bufs.sums[i].reserve(counters, device, u64::from(l.div_ceil(BLOCK)) * 4);
        }
        if rebind || bufs.binds.len() != lens.len() {
            bufs.binds = (0..lens.len())
                .map(|i| {
                    let level = if i == 0 { data } else { bufs.sums[i - 1].get() };
                    counters.bind_group(
                        device,
                        "casteljau scan",
                        &self.layout,
                        &[bufs.params[i].get(), level, bufs.sums[i].get()],
                    )
                })
                .collect();
        }
        bufs.lens = lens;
    }

    /// Record the prepared scan into `encoder`.
    pub(crate) fn record(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        bufs: &ScanBuffers,
        max_per_dim: u32,
    ) {
        let mut pass = util::compute_pass(encoder, "casteljau scan");
        for (i, b) in bufs.binds.iter().enumerate() {
            pass.set_pipeline(&self.block);
            pass.set_bind_group(0, b, &[]);
            let (x, y) = groups(bufs.lens[i], BLOCK, max_per_dim);
            pass.dispatch_workgroups(x, y, 1);
        }
        for i in (0..bufs.lens.len().saturating_sub(1)).rev() {
            pass.set_pipeline(&self.add);
            pass.set_bind_group(0, &bufs.binds[i], &[]);
            let (x, y) = groups(bufs.lens[i], BLOCK, max_per_dim);
            pass.dispatch_workgroups(x, y, 1);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gpu::context::test_gpu;

    /// Scan `values` on the GPU through a fresh set of level buffers.
    fn scan_on_gpu(ctx: &crate::gpu::GpuContext, values: &[u32]) -> Vec<u32> {
        let (device, queue) = (&ctx.device, &ctx.queue);
        let counters = Counters::default();
        let scan = Scan::new(&counters, device);
        use wgpu::BufferUsages as U;
        let data = counters.buffer_init(
            device,
            "scan test",
            bytemuck::cast_slice(values),
            U::STORAGE | U::COPY_SRC,
        );
        let mut bufs = ScanBuffers::new();
        let len = values.len() as u32;
        scan.prepare((&counters, device, queue), &mut bufs, (&data, len), true);
        let mut encoder = device.create_command_encoder(&Default::default());
        let max = device.limits().max_compute_workgroups_per_dimension;
        scan.record(&mut encoder, &bufs, max);
        let staging = util::staging_copy(device, &mut encoder, &data);
        queue.submit([encoder.finish()]);
        let bytes = util::map_read(device, &staging).unwrap();
        bytemuck::cast_slice(&bytes[..values.len() * 4]).to_vec()
    }

    #[test]
    fn gpu_scan_matches_cpu_scan() {
        let Some(ctx) = test_gpu("gpu_scan_matches_cpu_scan") else {
            return;
        };
        let mut state = 5u64;
        let mut next = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((state >> 33) % 1000) as u32
        };
        for len in [
            1usize,
            2,
            15,
            16,
            17,
            63,
            64,
            65,
            255,
            256,
            257,
            511,
            512,
            513,
            1023,
            1024,
            1025,
            4095,
            4096,
            4097,
            65_535,
            65_536,
            65_537,
            256 * 256 + 1,
            1024 * 1024 - 1,
            1024 * 1024 + 1,
            3_000_000,
        ] {
            let values: Vec<u32> = (0..len).map(|_| next()).collect();
            let mut want = Vec::with_capacity(len);
            let mut acc = 0u32;
            for v in &values {
                want.push(acc);
                acc += v;
            }
            let got = scan_on_gpu(&ctx, &values);
            if let Some(i) = (0..len).find(|&i| got[i] != want[i]) {
                panic!(
                    "length {len}: element {i} is {} on the GPU, {} on the CPU",
                    got[i], want[i]
                );
            }
        }
    }
}
