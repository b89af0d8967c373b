//! Twin of `shaders/scan_block.wgsl` and `shaders/scan_add.wgsl`.

/// Twin of `scan_block` and `scan_add` together: the exclusive prefix sum of `data`.
pub fn scan(data: &mut [u32]) {
    let mut acc = 0u32;
    for x in data.iter_mut() {
        let v = *x;
        *x = acc;
        acc = acc.wrapping_add(v);
    }
}
