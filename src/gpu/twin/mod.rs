//! CPU twins of the WGSL kernels, in f32, written to be read line by line beside
//! `shaders/*.wgsl`: one file here per shader file, under the same name. Each public function
//! has the name of its kernel's entry point and computes what one invocation writes; [`run`]
//! applies a uniform kernel to a whole batch, [`flatten_walk`] the adaptive passes.

// The twins keep the kernels' index loops and argument lists so that they read line by line
// against the WGSL; clippy's iterator and argument-count advice would break that.
#![allow(
    clippy::needless_range_loop,
    clippy::too_many_arguments,
    clippy::manual_div_ceil
)]

use super::batch::Batch;
use super::layout::*;
use super::uniform::ChunkData;
use super::Kernel;
use crate::cpu::bernstein::stirling_table;
use glam::{Vec3, Vec4, Vec4Swizzles};

mod adaptive_eval;
mod adaptive_ranges;
mod adaptive_shared;
mod adaptive_walk;
mod adaptive_walk_eval;
mod de_casteljau;
mod fan_args;
mod fill;
mod forward_differencing;
mod horner;
mod scan;
mod shared;
mod stroke_count;
mod stroke_shared;
mod stroke_write;

pub use adaptive_eval::*;
pub use adaptive_ranges::*;
pub use adaptive_shared::*;
pub use adaptive_walk::*;
pub use adaptive_walk_eval::*;
pub use de_casteljau::*;
pub use fan_args::*;
pub use fill::*;
pub use forward_differencing::*;
pub use horner::*;
pub use scan::*;
pub use shared::*;
pub use stroke_count::*;
use stroke_shared::*;
pub use stroke_write::*;

/// Run a kernel's twin over every invocation of a batch.
///
/// # Panics
/// For the adaptive and scan kernels, which take other buffers: see [`flatten_walk`].
pub fn run(kernel: Kernel, batch: &Batch) -> ChunkData {
    let table = stirling_f32();
    let b = Bindings {
        params: batch.params,
        segments: &batch.records,
        points: &batch.points,
        explicit_u: &batch.explicit_u,
        stirling: &table,
    };
    let n = batch.params.vertex_count as usize;
    let mut positions = vec![[0.0f32; 4]; n];
    let mut attributes =
        vec![VertexAttributes::default(); if batch.params.attributes != 0 { n } else { 0 }];
    let mut out = Outputs {
        positions: &mut positions,
        attributes: &mut attributes,
    };
    let f = match kernel {
        Kernel::DeCasteljau => de_casteljau,
        Kernel::Horner => horner,
        Kernel::ForwardDifferencing => forward_differencing,
        Kernel::Fill => fill,
        other => panic!(
            "{} is not a uniform-sampling kernel; see twin::flatten",
            other.entry_point()
        ),
    };
    for v in 0..n as u32 {
        f(&b, &mut out, v);
    }
    ChunkData {
        positions,
        attributes,
    }
}

/// Fresh buffers of one batch, with `tables` of `table_len` floats.
fn batch_buffers(
    params: AdaptiveParams,
    pieces: Vec<Piece>,
    points: Vec<[f32; 4]>,
    chord_offsets: Vec<u32>,
    table_len: usize,
) -> AdaptiveBuffers {
    let n = pieces.len();
    AdaptiveBuffers {
        params,
        pieces,
        points,
        counts: vec![0; n],
        offsets: vec![0; n + 1],
        tables: vec![0.0; table_len],
        status: vec![0; n],
        draws: vec![DrawArgs::default(); n],
        chord_offsets,
        dispatch: [0; 4],
        positions: vec![[0.0; 4]; table_len],
    }
}

/// Each piece's first slot (exclusive prefix sum of `slots`) and the total, as the engine
/// uploads `chord_offsets`.
fn exclusive_prefix(pieces: &[Piece], slots: impl Fn(&Piece) -> u32) -> (Vec<u32>, u32) {
    let mut acc = 0u32;
    let offsets = pieces
        .iter()
        .map(|p| {
            let first = acc;
            acc = acc.saturating_add(slots(p));
            first
        })
        .collect();
    (offsets, acc)
}

/// After the counts: the scan and the ranges (`adaptive_eval`'s search and dispatch).
fn scan_and_ranges(b: &mut AdaptiveBuffers) {
    b.offsets[..b.counts.len()].copy_from_slice(&b.counts);
    let n = b.counts.len();
    scan(&mut b.offsets[..n]);
    for p in 0..b.pieces.len() as u32 {
        adaptive_ranges(b, p);
    }
}

/// Run the adaptive twins over a batch of pieces packed as for the GPU — the sequence the engine
/// records — with the closed forms' walk, or with `hull` the hull builds' (pieces with no closed
/// form). A batch with a piece of more than four control points is then scanned and evaluated
/// vertex by vertex (`adaptive_eval`), the others piece by piece (`adaptive_walk_eval`, which
/// takes only the pieces whose vertices the walk did not write); both give the same vertices,
/// each piece's from its slot `chord_offsets[p]`.
pub fn flatten_walk(
    params: AdaptiveParams,
    pieces: Vec<Piece>,
    points: Vec<[f32; 4]>,
    hull: bool,
) -> AdaptiveBuffers {
    let n = pieces.len();
    let (chord_offsets, acc) =
        exclusive_prefix(&pieces, |p| (p.uniform_chords + 1).min(params.cap));
    let mut b = batch_buffers(params, pieces, points, chord_offsets, acc.max(1) as usize);
    for p in 0..n as u32 {
        adaptive_walk(&mut b, p, hull, true);
    }
    if b.pieces.iter().any(|p| p.degree > 3) {
        scan_and_ranges(&mut b);
        for v in 0..b.dispatch[0] {
            adaptive_eval(&mut b, v);
        }
        return b;
    }
    for p in 0..n as u32 {
        adaptive_walk_eval(&mut b, p);
    }
    b
}
