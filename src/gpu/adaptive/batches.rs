//! Batches of the adaptive engine: piece classes (which walk and evaluation builds a piece
//! takes), the sort by class, the packing of pieces into a slot's uploads, and each class's
//! shader builds.

use super::*;

/// Vertices a piece may need: its guaranteed uniform count, within the cap.
pub(super) fn vertex_bound(p: &tolerance::PieceSpec, options: &FlattenOptions) -> u64 {
    vertex_slots(p, options.cap)
}

/// [`vertex_bound`] for a cap `cap`: the slots a piece owns in `tables` and `positions`.
pub(super) fn vertex_slots(p: &tolerance::PieceSpec, cap: u32) -> u64 {
    u64::from(p.uniform_chords.saturating_add(1).min(cap))
}

/// The batch class of a piece: 0 for the closed walk forms of polynomials, 1 for those of conics
/// (pieces whose [`tolerance::walk::WalkForm`] is a closed form), else (the hull walk) 2 + [`size_class`].
pub(crate) fn piece_class(p: &tolerance::PieceSpec) -> usize {
    use tolerance::walk::WalkForm;
    match p.form {
        WalkForm::Plane | WalkForm::Space => 0,
        WalkForm::Conic => 1,
        WalkForm::Hull => 2 + size_class(p),
    }
}

/// Whether a piece may take the plane builds (a batch takes them when all its pieces may):
/// polynomial (class 0), every control point with z = 0 and weight 1 (in f64, so also in f32).
pub(super) fn plane_piece(p: &tolerance::PieceSpec) -> bool {
    piece_class(p) == 0 && p.hom.iter().all(|h| h.z == 0.0 && h.w == 1.0)
}

/// One batch of [`AdaptiveEngine::prepare`]: its pieces, their [`piece_class`], and whether
/// every one of them may take the plane builds ([`plane_piece`]).
pub(super) struct BatchPlan {
    pub(super) range: Range<usize>,
    pub(super) class: usize,
    pub(super) plane: bool,
}

/// The evaluation build of a batch of [`piece_class`] `class`: 0 `adaptive_walk_eval` (the
/// closed forms and hull pieces of at most 4 control points), 1 and 2 `adaptive_eval` for at
/// most 8 and any number of control points.
pub(super) fn eval_build(class: usize) -> usize {
    class.saturating_sub(2)
}

/// The walk builds the engine makes with it, by [`piece_class`]: the closed forms for
/// polynomials and for conics, then the hull builds for at most 4, 8 and any number of points.
pub(crate) fn walk_builds() -> [ShaderBuild; 5] {
    [
        closed_walk_build(0),
        closed_walk_build(1),
        shaders::walk_build(shaders::CUBIC_POINTS, true),
        shaders::walk_build(shaders::SMALL_POINTS, true),
        shaders::walk_build(MAX_POINTS, true),
    ]
}

/// `adaptive_walk_eval` for plane batches with weights of 1 (`plane[1]` of the engine).
pub(crate) fn plane_eval_build() -> ShaderBuild {
    shaders::planar(shaders::polynomial(eval_build_of(0)))
}

/// A pipeline of the adaptive engine, by the build it runs (see [`AdaptiveEngine`]'s fields).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Pipe {
    /// `walk[i]`, by [`piece_class`].
    Walk(usize),
    /// `plane[0]`: the polynomial walk of plane pieces.
    PlaneWalk,
    /// `drawing[i]`: a closed forms' walk writing no parameter u ([`drawing_index`]).
    Drawing(usize),
    /// `eval[i]`, by [`eval_build`].
    Eval(usize),
    /// `plane[1]`: `adaptive_walk_eval` of plane pieces, positions only.
    PlaneEval,
}

impl Pipe {
    /// Every pipe, in the order of [`Pipe::index`].
    pub(crate) const ALL: [Pipe; 13] = [
        Pipe::Walk(0),
        Pipe::Walk(1),
        Pipe::Walk(2),
        Pipe::Walk(3),
        Pipe::Walk(4),
        Pipe::PlaneWalk,
        Pipe::Drawing(0),
        Pipe::Drawing(1),
        Pipe::Drawing(2),
        Pipe::Eval(0),
        Pipe::Eval(1),
        Pipe::Eval(2),
        Pipe::PlaneEval,
    ];
    pub(super) const COUNT: usize = Pipe::ALL.len();

    /// Its place in [`Pipe::ALL`].
    pub(super) fn index(self) -> usize {
        match self {
            Pipe::Walk(i) => i,
            Pipe::PlaneWalk => 5,
            Pipe::Drawing(i) => 6 + i,
            Pipe::Eval(i) => 9 + i,
            Pipe::PlaneEval => 12,
        }
    }

    /// The build it runs (positions as vec4).
    pub(crate) fn build(self) -> ShaderBuild {
        match self {
            Pipe::Walk(i) => walk_builds()[i].clone(),
            Pipe::PlaneWalk => closed_walk_build(2),
            Pipe::Drawing(i) => shaders::without_parameters(closed_walk_build(i)),
            Pipe::Eval(i) => eval_build_of(i),
            Pipe::PlaneEval => plane_eval_build(),
        }
    }
}

/// Every shader build the engine may make (for the naga test of each): every [`Pipe`]'s, with
/// positions as vec4 and as vec2, and the ranges.
#[cfg(test)]
pub(crate) fn every_build() -> Vec<ShaderBuild> {
    let mut all: Vec<ShaderBuild> = Pipe::ALL.iter().map(|p| p.build()).collect();
    all.extend(Pipe::ALL.iter().map(|p| p.build().vec2_positions()));
    all.push(ShaderBuild::new(Kernel::AdaptiveRanges));
    all
}

/// Evaluation build `b` (see [`eval_build`]), attributes included.
pub(crate) fn eval_build_of(b: usize) -> ShaderBuild {
    match b {
        0 => ShaderBuild::new(Kernel::AdaptiveWalkEval).points(shaders::CUBIC_POINTS),
        1 => ShaderBuild::new(Kernel::AdaptiveEval).points(shaders::SMALL_POINTS),
        _ => ShaderBuild::new(Kernel::AdaptiveEval),
    }
}

/// Order the pieces by [`piece_class`] (stable), so that a few high-degree pieces do not put every
/// piece of their batch on the slow build. A segment's pieces share one class, so each segment's
/// pieces stay contiguous; `of_segment` follows them.
pub(crate) fn sort_by_class(plan: &mut PiecePlan) {
    let classes: Vec<usize> = plan
        .of_segment
        .iter()
        .map(|r| plan.pieces.get(r.start).map_or(0, piece_class))
        .collect();
    if classes.windows(2).all(|w| w[0] <= w[1]) {
        return;
    }
    let mut order: Vec<usize> = (0..plan.of_segment.len()).collect();
    order.sort_by_key(|&i| classes[i]);
    let mut old: Vec<Option<tolerance::PieceSpec>> = std::mem::take(&mut plan.pieces)
        .into_iter()
        .map(Some)
        .collect();
    let mut of_segment = vec![0..0; plan.of_segment.len()];
    for i in order {
        let start = plan.pieces.len();
        for j in plan.of_segment[i].clone() {
            if let Some(p) = old[j].take() {
                plan.pieces.push(p);
            }
        }
        of_segment[i] = start..plan.pieces.len();
    }
    plan.of_segment = of_segment;
}

/// Which kernel build a piece needs: 0 for degree ≤ 3, 1 for degree ≤ 7, 2 otherwise (the
/// builds' private arrays hold 4, 8 and 32 points; lavapipe keeps them in memory).
pub(crate) fn size_class(p: &tolerance::PieceSpec) -> usize {
    let points = p.hom.len() as u32;
    if points <= shaders::CUBIC_POINTS {
        0
    } else if points <= shaders::SMALL_POINTS {
        1
    } else {
        2
    }
}

/// The GPU records and f32 control points of pieces.
#[cfg(test)]
pub(crate) fn pack_pieces(specs: &[tolerance::PieceSpec]) -> (Vec<Piece>, Vec<[f32; 4]>) {
    let mut p = Packed::default();
    for spec in specs {
        pack_piece(spec, u32::MAX, &mut p);
    }
    (p.pieces, p.points)
}

/// A batch's uploads, made in the pass that cuts the batches (`AdaptiveEngine::batches`).
#[derive(Default)]
pub(super) struct Packed {
    pub(super) pieces: Vec<Piece>,
    pub(super) points: Vec<[f32; 4]>,
    /// Each piece's first slot in `tables` and `positions`: the exclusive prefix of its vertex
    /// bound (within `cap`).
    pub(super) chord_offsets: Vec<u32>,
    /// The vertex slots of all pieces.
    pub(super) capacity: u64,
}

/// The packing of slot `k` (made where `slots` has fewer), cleared, with room for `pieces`.
pub(super) fn slot_packing(slots: &mut Vec<Slot>, k: usize, pieces: usize) -> &mut Packed {
    while slots.len() <= k {
        slots.push(Slot::new());
    }
    let packed = &mut slots[k].packed;
    packed.clear(pieces);
    packed
}

impl Packed {
    /// Empty, with room for `pieces` pieces of up to four points.
    pub(super) fn clear(&mut self, pieces: usize) {
        self.pieces.clear();
        self.points.clear();
        self.chord_offsets.clear();
        self.capacity = 0;
        self.pieces.reserve(pieces);
        self.points.reserve(pieces * 4);
        self.chord_offsets.reserve(pieces);
    }
}

/// Append piece `p` to `out` (vertex slots within `cap`).
pub(super) fn pack_piece(p: &tolerance::PieceSpec, cap: u32, out: &mut Packed) {
    let first = out.points.len() as u32;
    out.points
        .extend(p.hom.iter().map(|h| h.as_vec4().to_array()));
    out.pieces.push(Piece {
        first_point: first,
        degree: (p.hom.len() - 1) as u32,
        uniform_chords: p.uniform_chords,
        flags: if p.dim == Dim::Three { FLAG_3D } else { 0 },
        t0: p.t0 as f32,
        t1: p.t1 as f32,
        limit: p.limit as f32,
        _pad: 0,
        origin: p.origin.as_vec3().extend(p.scale as f32).to_array(),
    });
    // `batches` keeps the total within u32.
    out.chord_offsets.push(out.capacity as u32);
    out.capacity += vertex_slots(p, cap);
}

/// A closed forms' walk by the index of [`drawing_index`]: the polynomial build (`walk[0]`),
/// the build that also takes conics (`walk[1]`), the plane build (`plane[0]`).
pub(crate) fn closed_walk_build(i: usize) -> ShaderBuild {
    match i {
        0 => shaders::polynomial_walk_build(),
        1 => shaders::walk_build(shaders::CUBIC_POINTS, false),
        _ => shaders::planar(shaders::polynomial(shaders::polynomial_walk_build())),
    }
}

/// The index in [`AdaptiveEngine::drawing`] of the walk for drawing only of a batch of
/// [`piece_class`] `class` (`plane`: the plane build); none for the hull builds.
pub(super) fn drawing_index(class: usize, plane: bool) -> Option<usize> {
    match (class, plane) {
        (0, true) => Some(2),
        (0 | 1, _) => Some(class),
        _ => None,
    }
}

/// The adaptive kernels' parameters for `count` pieces.
pub(crate) fn adaptive_params(count: u32, options: &FlattenOptions) -> AdaptiveParams {
    let a = options.attributes;
    AdaptiveParams {
        piece_count: count,
        cap: options.cap,
        attributes: (a.t as u32 * ATTR_T)
            | (a.tangent as u32 * ATTR_TANGENT)
            | (a.normal as u32 * ATTR_NORMAL)
            | (a.curvature as u32 * ATTR_CURVATURE),
        tolerance: options.tolerance as f32,
        ..Default::default()
    }
}
