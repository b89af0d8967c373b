//! Twin of `shaders/stroke_write.wgsl`.

use super::*;

/// Twin of `stroke_write` in `shaders/stroke_write.wgsl`: piece `p`'s `count` triangle vertices
/// (from [`stroke_count`]), as `vec4` positions (z = 0, w = 1).
pub fn stroke_write(
    sp: &StrokeParams,
    strips: &[DrawArgs],
    positions: &[[f32; 4]],
    pieces: &[StrokePiece],
    p: usize,
    count: u32,
) -> Vec<[f32; 4]> {
    let (piece, strip) = (&pieces[p], strips[p + sp.first_piece as usize]);
    let total = count / 3;
    let mut out = Vec::with_capacity(count as usize);
    if strip.vertex_count < 2 || total == 0 {
        return out;
    }
    let s = PieceStrip::new(sp, positions, piece, strip);
    let r = piece.radius;
    let mut push = |t: [glam::Vec2; 3]| {
        for q in t {
            out.push([q.x, q.y, 0.0, 1.0]);
        }
    };
    // Unit by unit, as the kernel's three loops (unit 0, the chord units, unit n).
    let mut u = make_unit(sp, &s, 0, s.start());
    for ui in 0..=s.n {
        if ui > 0 {
            u = make_unit(sp, &s, ui, u.next);
        }
        for i in 0..u.len {
            push(unit_triangle(&u, i, r));
        }
    }
    out.truncate(count as usize);
    out
}
