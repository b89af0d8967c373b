// Exclusive prefix sum, first phase: each workgroup scans 256 consecutive u32 of `data` in place
// (Hillis–Steele in workgroup memory) and writes its total to `sums`. `scan_add` then adds the
// scanned block totals back. The host applies the two phases recursively to the block sums, so
// any length up to 2³² − 1 is scanned without leaving the GPU.
// CPU twin: casteljau::gpu::twin::scan_block.

struct ScanParams {
    len: u32,
    row_stride: u32,
    _pad0: u32,
    _pad1: u32,
}

@group(0) @binding(0) var<uniform> sp: ScanParams;
@group(0) @binding(1) var<storage, read_write> data: array<u32>;
@group(0) @binding(2) var<storage, read_write> sums: array<u32>;

var<workgroup> tile: array<u32, 256>;

@compute @workgroup_size(256)
fn scan_block(@builtin(local_invocation_id) lid: vec3<u32>, @builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let block = wid.x + wid.y * nwg.x;
    let i = block * 256u + lid.x;
    var x = 0u;
    if (i < sp.len) {
        x = data[i];
    }
    tile[lid.x] = x;
    workgroupBarrier();
    for (var offset = 1u; offset < 256u; offset *= 2u) {
        var add = 0u;
        if (lid.x >= offset) {
            add = tile[lid.x - offset];
        }
        workgroupBarrier();
        tile[lid.x] += add;
        workgroupBarrier();
    }
    if (i < sp.len) {
        data[i] = tile[lid.x] - x;
    }
    if (lid.x == 255u) {
        sums[block] = tile[255];
    }
}
