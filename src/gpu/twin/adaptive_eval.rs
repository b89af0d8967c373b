//! Twin of `shaders/adaptive_eval.wgsl`.

use super::*;

/// Twin of `adaptive_eval` in `shaders/adaptive_eval.wgsl` (positions only).
pub fn adaptive_eval(b: &mut AdaptiveBuffers, v: u32) {
    if v >= b.offsets[b.params.piece_count as usize] {
        return;
    }
    let (mut lo, mut hi) = (0u32, b.params.piece_count);
    while hi - lo > 1 {
        let mid = (lo + hi) / 2;
        if b.offsets[mid as usize] <= v {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let p = lo as usize;
    let piece = b.pieces[p];
    let chords = b.offsets[p + 1] - b.offsets[p] - 1;
    let k = v - b.offsets[p];
    let out = (b.chord_offsets[p] + k) as usize;
    let walked = b.status[p] & STATUS_WALK != 0;
    let u = if walked {
        b.tables[(b.chord_offsets[p] + k.min(chords)) as usize]
    } else if k >= chords {
        1.0
    } else {
        k as f32 / chords.max(1) as f32
    };
    let (h, _, _) = b.jet(piece.first_point, piece.degree, u);
    b.positions[out] = piece_vertex(&piece, h);
}
