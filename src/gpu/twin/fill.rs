//! Twin of `shaders/fill.wgsl`.

use super::*;

/// Twin of `fill` in `shaders/fill.wgsl`.
pub fn fill(b: &Bindings, out: &mut Outputs, v: u32) {
    if v >= b.params.vertex_count {
        return;
    }
    out.positions[v as usize] = [v as f32, 0.0, 0.0, 1.0];
}
