//! Twin of `shaders/adaptive_ranges.wgsl`.

use super::*;

/// Twin of `adaptive_ranges` in `shaders/adaptive_ranges.wgsl`.
pub fn adaptive_ranges(b: &mut AdaptiveBuffers, p: u32) {
    if p + 1 != b.params.piece_count {
        return;
    }
    let i = p as usize;
    let total = b.offsets[i] + b.counts[i];
    b.offsets[i + 1] = total;
    let groups = 1u32.max(total.div_ceil(64));
    let x = groups.min(65535);
    b.dispatch = [total, x, groups.div_ceil(x), 1];
}
