//! Twin of `shaders/fan_args.wgsl`.

use super::*;

/// Twin of `fan_args` in `shaders/fan_args.wgsl`: triangle-fan draw arguments per piece.
pub fn fan_args(strips: &[DrawArgs]) -> Vec<DrawArgs> {
    strips
        .iter()
        .map(|s| DrawArgs {
            vertex_count: 3 * s.vertex_count.saturating_sub(1),
            instance_count: s.instance_count,
            first_vertex: 3 * s.first_vertex,
            first_instance: 0,
        })
        .collect()
}
