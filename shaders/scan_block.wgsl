// Exclusive prefix sum, first phase: each workgroup scans BLOCK = 1024 consecutive u32 of `data`
// in place — each of its 64 invocations its sixteen in registers, then the invocations' totals
// (Hillis–Steele in workgroup memory) — and writes the block's total to `sums`. `scan_add` then
// adds the scanned block totals back. The host applies the two phases recursively to the block
// sums, so any length up to 2³² − 1 is scanned without leaving the GPU. Few invocations with many
// elements each keep the barrier rounds few and cheap: software rasterizers run a workgroup as
// SIMD chunks that take turns at every barrier (BENCHMARKS.md, "Measured design choices").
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

const PER_INVOCATION: u32 = 16u;
const BLOCK: u32 = 1024u;
const LANES: u32 = 64u;

var<workgroup> tile: array<u32, LANES>;

// Element i of `data`, 0 past the end.
fn load(i: u32) -> u32 {
    if (i < sp.len) {
        return data[i];
    }
    return 0u;
}

fn load4(i: u32) -> vec4<u32> {
    return vec4<u32>(load(i), load(i + 1u), load(i + 2u), load(i + 3u));
}

// Store v as element i of `data` unless past the end.
fn store(i: u32, v: u32) {
    if (i < sp.len) {
        data[i] = v;
    }
}

// Store the exclusive prefix sums of x, plus `before`, as elements i … i + 3.
fn store4(i: u32, x: vec4<u32>, before: u32) {
    store(i, before);
    store(i + 1u, before + x.x);
    store(i + 2u, before + x.x + x.y);
    store(i + 3u, before + x.x + x.y + x.z);
}

fn sum4(x: vec4<u32>) -> u32 {
    return x.x + x.y + x.z + x.w;
}

@compute @workgroup_size(64)
fn scan_block(@builtin(local_invocation_id) lid: vec3<u32>, @builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let block = wid.x + wid.y * nwg.x;
    let i = block * BLOCK + lid.x * PER_INVOCATION;
    let a = load4(i);
    let b = load4(i + 4u);
    let c = load4(i + 8u);
    let d = load4(i + 12u);
    let ta = sum4(a);
    let tab = ta + sum4(b);
    let tabc = tab + sum4(c);
    let total = tabc + sum4(d);
    tile[lid.x] = total;
    workgroupBarrier();
    for (var offset = 1u; offset < LANES; offset *= 2u) {
        var add = 0u;
        if (lid.x >= offset) {
            add = tile[lid.x - offset];
        }
        workgroupBarrier();
        tile[lid.x] += add;
        workgroupBarrier();
    }
    let before = tile[lid.x] - total;
    store4(i, a, before);
    store4(i + 4u, b, before + ta);
    store4(i + 8u, c, before + tab);
    store4(i + 12u, d, before + tabc);
    if (lid.x == LANES - 1u) {
        sums[block] = tile[LANES - 1u];
    }
}
