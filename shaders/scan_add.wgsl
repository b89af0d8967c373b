// Exclusive prefix sum, second phase: adds the scanned total of all earlier blocks to every
// element of a block of 1024 (see scan_block.wgsl), sixteen per invocation.
// CPU twin: casteljau::gpu::twin::scan_add.

struct ScanParams {
    len: u32,
    row_stride: u32,
    _pad0: u32,
    _pad1: u32,
}

@group(0) @binding(0) var<uniform> sp: ScanParams;
@group(0) @binding(1) var<storage, read_write> data: array<u32>;
@group(0) @binding(2) var<storage, read_write> sums: array<u32>;

@compute @workgroup_size(64)
fn scan_add(@builtin(local_invocation_id) lid: vec3<u32>, @builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let block = wid.x + wid.y * nwg.x;
    let add = sums[block];
    for (var j = 0u; j < 16u; j++) {
        let i = block * 1024u + lid.x * 16u + j;
        if (i < sp.len) {
            data[i] += add;
        }
    }
}
