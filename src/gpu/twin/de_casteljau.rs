//! Twin of `shaders/de_casteljau.wgsl`.

use super::*;

/// Twin of `de_casteljau` in `shaders/de_casteljau.wgsl`.
pub fn de_casteljau(b: &Bindings, out: &mut Outputs, v: u32) {
    if v >= b.params.vertex_count {
        return;
    }
    let seg = b.segments[b.find_segment(v) as usize];
    let u = b.vertex_u(v, v - seg.out_offset, seg.out_count);
    let (h, h1, h2) = jet(b.points, seg.first_point, seg.degree, u);
    write_vertex(b, out, v, &seg, u, h, h1, h2);
}
