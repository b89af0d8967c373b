//! Twin of `shaders/adaptive_walk_eval.wgsl`.

use super::*;

/// Twin of `adaptive_walk_eval` in `shaders/adaptive_walk_eval.wgsl` (positions only).
pub fn adaptive_walk_eval(b: &mut AdaptiveBuffers, p: u32) {
    if p >= b.params.piece_count {
        return;
    }
    let i = p as usize;
    let piece = b.pieces[i];
    let count = b.counts[i];
    let chords = count - 1;
    let base = b.chord_offsets[i];
    let walked = b.status[i] & STATUS_WALK != 0;
    // Positions only: the walk wrote a placed piece's vertices.
    if b.status[i] & STATUS_PLACED != 0 {
        return;
    }
    for k in 0..count {
        let uniform_u = if k >= chords {
            1.0
        } else {
            k as f32 / chords.max(1) as f32
        };
        let u = if walked {
            b.tables[(base + k.min(chords)) as usize]
        } else {
            uniform_u
        };
        let (h, _, _) = b.jet(piece.first_point, piece.degree, u);
        b.positions[(base + k) as usize] = piece_vertex(&piece, h);
    }
}
