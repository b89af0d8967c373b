//! Distance between two curves (textbook §2.6): the difference-curve bound and the Hausdorff
//! distance (eq. 2.9) to a stated accuracy.

use super::curve::{BezierCurve, Curve};
use super::hull::segment_distance_3d as segment_distance;
use crate::error::Num;
use crate::error::{Error, Result};
use glam::DVec3;
use std::cmp::Ordering;
use std::collections::BinaryHeap;

/// Default accuracy of [`hausdorff`] and [`hausdorff_directed`], in the curves' own units.
pub const DEFAULT_ACCURACY: f64 = 1e-9;

/// The difference-curve bound (textbook §2.6): D(u) = P(u) − Q(u) has control points Pᵢ − Qᵢ
/// (after elevating the lower degree), so |P(u) − Q(u)| ≤ maxᵢ |Pᵢ − Qᵢ| for every u ∈ [0, 1].
/// It compares points of equal *unit* parameter u, whatever the intervals.
pub fn difference_bound(p: &BezierCurve, q: &BezierCurve) -> f64 {
    let (mut a, mut b) = (p.clone(), q.clone());
    while a.degree() < b.degree() {
        a = a.elevate();
    }
    while b.degree() < a.degree() {
        b = b.elevate();
    }
    a.points()
        .iter()
        .zip(b.points())
        .map(|(x, y)| (*x - *y).length())
        .fold(0.0, f64::max)
}

#[derive(PartialEq)]
struct Item {
    key: f64,
    a: f64,
    b: f64,
}
impl Eq for Item {}
impl PartialOrd for Item {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Item {
    fn cmp(&self, other: &Self) -> Ordering {
        self.key.total_cmp(&other.key)
    }
}

fn check_accuracy(accuracy: f64) -> Result<()> {
    if accuracy.is_finite() && accuracy > 0.0 {
        Ok(())
    } else {
        Err(Error::InvalidArgument {
            name: "accuracy",
            reason: format!("need a finite accuracy > 0, got {}", Num(accuracy)),
        })
    }
}

/// Most pieces either branch and bound keeps before it gives up on the accuracy.
const MAX_PIECES: usize = 2_000_000;

fn too_fine(accuracy: f64) -> Error {
    Error::InvalidArgument {
        name: "accuracy",
        reason: format!("{accuracy:e} not reached within {MAX_PIECES} subdivisions"),
    }
}

/// Chords of Q such that every point of Q is within `tol` of a chord and every chord point
/// within `tol` of Q. A piece is accepted when its control points (whose hull holds the piece,
/// §2.5) are within `tol` of its chord; the second property follows because a continuous arc
/// from A to B projects onto all of the chord AB.
fn chords(q: &impl Curve, tol: f64) -> Result<Vec<(DVec3, DVec3)>> {
    let (t0, t1) = q.interval();
    let min_width = (t1 - t0) * 1e-12;
    let mut out = Vec::new();
    let mut stack = vec![(t0, t1)];
    while let Some((a, b)) = stack.pop() {
        let (pa, pb) = (q.eval(a), q.eval(b));
        let err = q.hull_of_piece(a, b).map(|h| {
            h.iter()
                .map(|c| segment_distance(pa, pb, *c))
                .fold(0.0, f64::max)
        });
        if err.is_some_and(|e| e <= tol) {
            out.push((pa, pb));
        } else if b - a <= min_width || out.len() + stack.len() > MAX_PIECES {
            return Err(too_fine(tol));
        } else {
            let m = 0.5 * (a + b);
            stack.push((m, b));
            stack.push((a, m));
        }
    }
    Ok(out)
}

/// Chords grouped in blocks of consecutive chords with bounding boxes, for nearest-chord queries
/// that skip blocks farther than the best distance found so far.
struct Polyline {
    chords: Vec<(DVec3, DVec3)>,
    blocks: Vec<(DVec3, DVec3)>,
}

const BLOCK: usize = 32;

impl Polyline {
    fn new(chords: Vec<(DVec3, DVec3)>) -> Self {
        let blocks = chords
            .chunks(BLOCK)
            .map(|c| {
                c.iter().fold(
                    (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
                    |(lo, hi), (a, b)| (lo.min(a.min(*b)), hi.max(a.max(*b))),
                )
            })
            .collect();
        Self { chords, blocks }
    }

    /// Index of the nearest chord to `x` and the distance to it.
    fn nearest(&self, x: DVec3) -> (usize, f64) {
        let mut order: Vec<(f64, usize)> = self
            .blocks
            .iter()
            .enumerate()
            .map(|(i, (lo, hi))| ((*lo - x).max(x - *hi).max(DVec3::ZERO).length(), i))
            .collect();
        order.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut best = (0, f64::INFINITY);
        for (d, block) in order {
            if d >= best.1 {
                break;
            }
            let first = block * BLOCK;
            for (k, (a, b)) in self.chords[first..(first + BLOCK).min(self.chords.len())]
                .iter()
                .enumerate()
            {
                let d = segment_distance(*a, *b, x);
                if d < best.1 {
                    best = (first + k, d);
                }
            }
        }
        best
    }
}

/// min over t of |x − Q(t)|, within `accuracy` of the true minimum.
pub fn point_distance(q: &impl Curve, x: DVec3, accuracy: f64) -> Result<f64> {
    check_accuracy(accuracy)?;
    Ok(Polyline::new(chords(q, accuracy)?).nearest(x).1)
}

/// Directed Hausdorff distance max_{s} min_{t} |P(s) − Q(t)| (textbook eq. 2.9), within
/// `accuracy` of the true value.
///
/// Q is replaced by chords within accuracy/4 of it in both directions (so distances to Q and to
/// the chords differ by at most accuracy/4). Then branch and bound over P: the distance to one
/// chord is a convex function, so on a piece of P, whose points lie in the hull of its control
/// points Cᵢ, max d(P(s), chords) ≤ min over chords of maxᵢ d(Cᵢ, chord); evaluated points give
/// the lower bound. Pieces are refined until the bounds meet within accuracy/2.
/// Errors: accuracy ≤ 0 or not finite, or not reached within a fixed number of subdivisions.
pub fn hausdorff_directed(p: &impl Curve, q: &impl Curve, accuracy: f64) -> Result<f64> {
    check_accuracy(accuracy)?;
    let qc = Polyline::new(chords(q, 0.25 * accuracy)?);
    let f = |s: f64| qc.nearest(p.eval(s)).1;
    let upper = |a: f64, b: f64| -> f64 {
        let Some(h) = p.hull_of_piece(a, b) else {
            return f64::INFINITY;
        };
        // Any one chord gives a valid bound; try the chord nearest to the piece's midpoint and
        // its neighbours along Q.
        let nearest = qc.nearest(p.eval(0.5 * (a + b))).0;
        let lo = nearest.saturating_sub(2);
        let hi = (nearest + 3).min(qc.chords.len());
        qc.chords[lo..hi]
            .iter()
            .map(|(ca, cb)| {
                h.iter()
                    .map(|c| segment_distance(*ca, *cb, *c))
                    .fold(0.0, f64::max)
            })
            .fold(f64::INFINITY, f64::min)
    };
    let (s0, s1) = p.interval();
    let mut lower = f(s0).max(f(s1)).max(f(0.5 * (s0 + s1)));
    let mut heap = BinaryHeap::new();
    heap.push(Item {
        key: upper(s0, s1),
        a: s0,
        b: s1,
    });
    let min_width = (s1 - s0) * 1e-12;
    let mut pieces = 0usize;
    while let Some(item) = heap.pop() {
        if item.key <= lower + 0.5 * accuracy {
            return Ok(0.5 * (lower + item.key.max(lower)));
        }
        pieces += 1;
        if pieces > MAX_PIECES || item.b - item.a <= min_width {
            return Err(too_fine(accuracy));
        }
        let mid = 0.5 * (item.a + item.b);
        for (a, b) in [(item.a, mid), (mid, item.b)] {
            lower = lower.max(f(0.5 * (a + b)));
            let key = upper(a, b);
            if key > lower + 0.5 * accuracy {
                heap.push(Item { key, a, b });
            }
        }
    }
    Ok(lower)
}

/// Symmetric Hausdorff distance max(d(P, Q), d(Q, P)), within `accuracy`.
pub fn hausdorff(p: &impl Curve, q: &impl Curve, accuracy: f64) -> Result<f64> {
    Ok(hausdorff_directed(p, q, accuracy)?.max(hausdorff_directed(q, p, accuracy)?))
}
