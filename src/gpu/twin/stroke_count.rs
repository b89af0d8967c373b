//! Twin of `shaders/stroke_count.wgsl`.

use super::*;

/// Twin of `stroke_count` in `shaders/stroke_count.wgsl`: the triangle vertices of piece `p`
/// (its line strip `strips[p]` in `positions`).
pub fn stroke_count(
    sp: &StrokeParams,
    strips: &[DrawArgs],
    positions: &[[f32; 4]],
    pieces: &[StrokePiece],
    p: usize,
) -> u32 {
    let (piece, strip) = (&pieces[p], strips[p + sp.first_piece as usize]);
    if strip.vertex_count < 2 {
        return 0;
    }
    let s = PieceStrip::new(sp, positions, piece, strip);
    let mut u = make_unit(sp, &s, 0, s.start());
    let mut total = u.len;
    for ui in 1..=s.n {
        u = make_unit(sp, &s, ui, u.next);
        total += u.len;
    }
    3 * total
}
