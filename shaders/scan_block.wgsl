// Exclusive prefix sum, first phase: each workgroup scans BLOCK = 1024 consecutive u32 of `data`
// in place — each invocation its four in registers, then the 256 invocations' totals
// (Hillis–Steele in workgroup memory) — and writes the block's total to `sums`. `scan_add` then
// adds the scanned block totals back. The host applies the two phases recursively to the block
// sums, so any length up to 2³² − 1 is scanned without leaving the GPU. Four elements per
// invocation take a quarter of the workgroups and of their barrier rounds (on lavapipe the
// adaptive frame of the bench's 100 000 cubics took 72–74 ms instead of 80 at best).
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

const PER_INVOCATION: u32 = 4u;
const BLOCK: u32 = 1024u;

var<workgroup> tile: array<u32, 256>;

// Element i of `data`, 0 past the end.
fn load(i: u32) -> u32 {
    if (i < sp.len) {
        return data[i];
    }
    return 0u;
}

// Store v as element i of `data` unless past the end.
fn store(i: u32, v: u32) {
    if (i < sp.len) {
        data[i] = v;
    }
}

@compute @workgroup_size(256)
fn scan_block(@builtin(local_invocation_id) lid: vec3<u32>, @builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let block = wid.x + wid.y * nwg.x;
    let i = block * BLOCK + lid.x * PER_INVOCATION;
    let x = vec4<u32>(load(i), load(i + 1u), load(i + 2u), load(i + 3u));
    let s1 = x.x + x.y;
    let s2 = s1 + x.z;
    let total = s2 + x.w;
    tile[lid.x] = total;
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
    let before = tile[lid.x] - total;
    store(i, before);
    store(i + 1u, before + x.x);
    store(i + 2u, before + s1);
    store(i + 3u, before + s2);
    if (lid.x == 255u) {
        sums[block] = tile[255];
    }
}
