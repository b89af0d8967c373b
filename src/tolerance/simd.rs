//! The f64 walk of plane polynomials (quadratics and cubics in 2D: what fonts, SVG and the bench
//! send) with curves side by side in SIMD lanes, and lines in closed form.
//!
//! Contract: each lane runs exactly the walk of [`super::walk::Walker`] on its own curve — the
//! same bound (`docs/walk.md`, "Cubics"), the same step rules, the same operations in the same
//! order, without fused multiply-adds — so every lane width places the same chords, bit for
//! bit, as the one-curve walk (checked by `every_lane_width_places_the_chords_of_the_lone_walk`),
//! and the guarantee of the walk holds at every width. Where a lane's walk gives way, the piece
//! takes its uniform steps as in the general driver. Curves that one chord, or two halves, hold
//! are decided first, in lanes too ([`one_or_two_chords_all`]), and skip the walk.
//!
//! The width is chosen at run time for the CPU at hand through `fearless_simd` (AVX-512: 8
//! lanes, AVX2 + FMA: 4, SSE2 or NEON: 2), or forced with [`SimdLanes`]; one lane is plain
//! scalar f64. The unsafe code of the dispatch stays inside `fearless_simd`.
//!
//! State lives in arrays of one value per lane (structure of arrays): each round loads them,
//! makes one try of every lane's chord with vector arithmetic, and stores them back; the lanes
//! that placed a chord write it out, and a lane whose curve is done takes the next curve.

use super::lanes::place_uniform;
use super::output::Sink;
use super::walk::{
    poly_bound, WalkPoint, WALK_DENSITY_CAP, WALK_LOW, WALK_MIN_STEP, WALK_TARGET, WALK_TRIES,
};
use super::{over_cap_error, small_polynomial_piece, CapPolicy, FlattenOptions, PieceContext};
use crate::cpu::curve::{Curve, Dim};
use crate::cpu::segment::Segment;
use crate::error::Error;
use crate::eval::SegmentSamples;
use fearless_simd::prelude::*;
use fearless_simd::Level;
use glam::{DVec2, DVec3};
use std::ops::{Add, Div, Mul, Sub};

/// How many curves the f64 walk of plane polynomials runs side by side.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum SimdLanes {
    /// The widest vectors of the CPU at hand (AVX-512: 8 lanes, AVX2: 4, SSE2 or NEON: 2).
    #[default]
    Widest,
    /// At most this many lanes: the widest vectors of the CPU up to it (1: scalar f64, no SIMD).
    AtMost(u8),
}

/// Fewest walks worth the lanes' set-up (some 12 KB of state): fewer take the general driver,
/// with the same chords.
pub(super) const LEAST_FOR_LANES: usize = 32;

/// Vectors each walk round makes side by side ([`Multi`]).
const GROUPS: usize = 4;

/// Most lanes of any width: 8 (AVX-512) times [`GROUPS`].
const MAX_LANES: usize = 8 * GROUPS;

/// The vector arithmetic the walk needs, for `f64` (one lane) and for `fearless_simd`'s native
/// f64 vectors. Every method is inlined into the dispatching function, which carries the target
/// features.
trait Lanes:
    Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + Div<Output = Self>
{
    /// One truth value per lane.
    type Mask: Copy;
    /// What makes vectors (the SIMD level's token).
    type Ctx: Copy;
    /// Lanes.
    const N: usize;
    fn splat(c: Self::Ctx, x: f64) -> Self;
    /// The first [`Lanes::N`] values.
    fn load(c: Self::Ctx, s: &[f64]) -> Self;
    /// Into the first [`Lanes::N`] values.
    fn store(self, s: &mut [f64]);
    fn sqrt(self) -> Self;
    fn abs(self) -> Self;
    fn lt(self, o: Self) -> Self::Mask;
    fn le(self, o: Self) -> Self::Mask;
    fn ne(self, o: Self) -> Self::Mask;
    fn select(m: Self::Mask, a: Self, b: Self) -> Self;
    fn and(a: Self::Mask, b: Self::Mask) -> Self::Mask;
    fn or(a: Self::Mask, b: Self::Mask) -> Self::Mask;
    fn not(a: Self::Mask) -> Self::Mask;
    /// Bit i set where lane i is true.
    fn bits(m: Self::Mask) -> u64;
}

impl Lanes for f64 {
    type Mask = bool;
    type Ctx = ();
    const N: usize = 1;
    #[inline(always)]
    fn splat(_: (), x: f64) -> f64 {
        x
    }
    #[inline(always)]
    fn load(_: (), s: &[f64]) -> f64 {
        s[0]
    }
    #[inline(always)]
    fn store(self, s: &mut [f64]) {
        s[0] = self;
    }
    #[inline(always)]
    fn sqrt(self) -> f64 {
        f64::sqrt(self)
    }
    #[inline(always)]
    fn abs(self) -> f64 {
        f64::abs(self)
    }
    #[inline(always)]
    fn lt(self, o: f64) -> bool {
        self < o
    }
    #[inline(always)]
    fn le(self, o: f64) -> bool {
        self <= o
    }
    #[inline(always)]
    #[allow(clippy::float_cmp)]
    fn ne(self, o: f64) -> bool {
        self != o
    }
    #[inline(always)]
    fn select(m: bool, a: f64, b: f64) -> f64 {
        if m {
            a
        } else {
            b
        }
    }
    #[inline(always)]
    fn and(a: bool, b: bool) -> bool {
        a & b
    }
    #[inline(always)]
    fn or(a: bool, b: bool) -> bool {
        a | b
    }
    #[inline(always)]
    fn not(a: bool) -> bool {
        !a
    }
    #[inline(always)]
    fn bits(m: bool) -> u64 {
        u64::from(m)
    }
}

/// A native-width f64 vector of a `fearless_simd` level.
#[derive(Clone, Copy)]
struct Wide<S: Simd>(S::f64s);

macro_rules! wide_op {
    ($tr:ident, $f:ident) => {
        impl<S: Simd> $tr for Wide<S> {
            type Output = Self;
            #[inline(always)]
            fn $f(self, o: Self) -> Self {
                Wide($tr::$f(self.0, o.0))
            }
        }
    };
}
wide_op!(Add, add);
wide_op!(Sub, sub);
wide_op!(Mul, mul);
wide_op!(Div, div);

impl<S: Simd> Lanes for Wide<S> {
    type Mask = S::mask64s;
    type Ctx = S;
    const N: usize = <S::f64s as SimdBase<S>>::LEN;
    #[inline(always)]
    fn splat(c: S, x: f64) -> Self {
        Wide(S::f64s::splat(c, x))
    }
    #[inline(always)]
    fn load(c: S, s: &[f64]) -> Self {
        Wide(S::f64s::from_slice(c, &s[..Self::N]))
    }
    #[inline(always)]
    fn store(self, s: &mut [f64]) {
        self.0.store_slice(&mut s[..Self::N]);
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        Wide(SimdFloat::sqrt(self.0))
    }
    #[inline(always)]
    fn abs(self) -> Self {
        Wide(SimdBase::abs(self.0))
    }
    #[inline(always)]
    fn lt(self, o: Self) -> S::mask64s {
        self.0.simd_lt(o.0)
    }
    #[inline(always)]
    fn le(self, o: Self) -> S::mask64s {
        self.0.simd_le(o.0)
    }
    #[inline(always)]
    fn ne(self, o: Self) -> S::mask64s {
        self.0.simd_ne(o.0)
    }
    #[inline(always)]
    fn select(m: S::mask64s, a: Self, b: Self) -> Self {
        Wide(m.select(a.0, b.0))
    }
    #[inline(always)]
    fn and(a: S::mask64s, b: S::mask64s) -> S::mask64s {
        a & b
    }
    #[inline(always)]
    fn or(a: S::mask64s, b: S::mask64s) -> S::mask64s {
        a | b
    }
    #[inline(always)]
    fn not(a: S::mask64s) -> S::mask64s {
        !a
    }
    #[inline(always)]
    fn bits(m: S::mask64s) -> u64 {
        m.to_bitmask()
    }
}

/// `G` vectors of `V` side by side as one: each operation is made for all of them in turn, so
/// that a core overlaps their independent chains of square roots and divisions (one vector's
/// try waits on some ten of them in a row).
#[derive(Clone, Copy)]
struct Multi<V, const G: usize>([V; G]);

macro_rules! multi_op {
    ($tr:ident, $f:ident) => {
        impl<V: Lanes, const G: usize> $tr for Multi<V, G> {
            type Output = Self;
            #[inline(always)]
            fn $f(self, o: Self) -> Self {
                let mut out = self.0;
                for g in 0..G {
                    out[g] = $tr::$f(self.0[g], o.0[g]);
                }
                Multi(out)
            }
        }
    };
}
multi_op!(Add, add);
multi_op!(Sub, sub);
multi_op!(Mul, mul);
multi_op!(Div, div);

/// A comparison of [`Multi`], vector by vector.
macro_rules! multi_cmp {
    ($f:ident) => {
        #[inline(always)]
        fn $f(self, o: Self) -> Self::Mask {
            each_mask(
                #[inline(always)]
                |g| self.0[g].$f(o.0[g]),
            )
        }
    };
}

impl<V: Lanes, const G: usize> Lanes for Multi<V, G> {
    type Mask = [V::Mask; G];
    type Ctx = V::Ctx;
    const N: usize = V::N * G;
    #[inline(always)]
    fn splat(c: V::Ctx, x: f64) -> Self {
        Multi([V::splat(c, x); G])
    }
    #[inline(always)]
    fn load(c: V::Ctx, s: &[f64]) -> Self {
        let mut out = [V::splat(c, 0.0); G];
        for (g, v) in out.iter_mut().enumerate() {
            *v = V::load(c, &s[g * V::N..]);
        }
        Multi(out)
    }
    #[inline(always)]
    fn store(self, s: &mut [f64]) {
        for g in 0..G {
            self.0[g].store(&mut s[g * V::N..]);
        }
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        Multi(self.0.map(V::sqrt))
    }
    #[inline(always)]
    fn abs(self) -> Self {
        Multi(self.0.map(V::abs))
    }
    multi_cmp!(lt);
    multi_cmp!(le);
    multi_cmp!(ne);
    #[inline(always)]
    fn select(m: Self::Mask, a: Self, b: Self) -> Self {
        let mut out = a.0;
        for g in 0..G {
            out[g] = V::select(m[g], a.0[g], b.0[g]);
        }
        Multi(out)
    }
    #[inline(always)]
    fn and(a: Self::Mask, b: Self::Mask) -> Self::Mask {
        each_mask(
            #[inline(always)]
            |g| V::and(a[g], b[g]),
        )
    }
    #[inline(always)]
    fn or(a: Self::Mask, b: Self::Mask) -> Self::Mask {
        each_mask(
            #[inline(always)]
            |g| V::or(a[g], b[g]),
        )
    }
    #[inline(always)]
    fn not(a: Self::Mask) -> Self::Mask {
        a.map(V::not)
    }
    #[inline(always)]
    fn bits(m: Self::Mask) -> u64 {
        let mut b = 0;
        for (g, m) in m.into_iter().enumerate() {
            b |= V::bits(m) << (g * V::N);
        }
        b
    }
}

/// A mask of each of `G` vectors, without `array::from_fn` (whose closure may stay out of
/// line, without the dispatching function's target features).
#[inline(always)]
fn each_mask<M: Copy, const G: usize>(mut f: impl FnMut(usize) -> M) -> [M; G] {
    let first = f(0);
    let mut out = [first; G];
    for (g, m) in out.iter_mut().enumerate().skip(1) {
        *m = f(g);
    }
    out
}

/// `f64::min` lane by lane: the other value where one is NaN.
#[inline(always)]
fn fmin<V: Lanes>(a: V, b: V) -> V {
    V::select(a.lt(b), a, V::select(b.ne(b), a, b))
}

/// [`super::walk::cubic_peak_over`] lane by lane.
#[inline(always)]
fn peak_over<V: Lanes>(c: V::Ctx, a: V, b: V, over: V) -> V {
    let (a2, b2) = (a * a, b * b);
    let q = (a2 + V::splat(c, 3.0) * b2).sqrt();
    let s = q + a;
    let k = a2 + b2 + a * q;
    let den = V::splat(c, 2.0) * s * s * s * over;
    let zero = V::splat(c, 0.0);
    V::select(zero.lt(den), k * k / den, zero)
}

/// [`poly_bound`] lane by lane for the chords from `a` to `b` (u, x, y, x′, y′ each) of plane
/// polynomials with cubic coefficients `c3`: the same operations in vectors where the arc does
/// not overhang its chord, and the one-curve function itself in the few `active` lanes where it
/// does (the smaller of |x(s) − L(s)| and the line distance with the overhang beyond the ends).
#[inline(always)]
fn chord_bound<V: Lanes>(
    c: V::Ctx,
    c3: (&[f64; MAX_LANES], &[f64; MAX_LANES]),
    a: &[V; 5],
    b: &[V; 5],
    active: u64,
) -> V {
    let (zero, half) = (V::splat(c, 0.0), V::splat(c, 0.5));
    let [au, ax, ay, adx, ady] = *a;
    let [ub, bx, by, bdx, bdy] = *b;
    let dt = ub - au;
    let (dax, day, dbx, dby) = (adx * dt, ady * dt, bdx * dt, bdy * dt);
    let (ex, ey) = (bx - ax, by - ay);
    let (dx, dy) = ((dbx - dax) * half, (dby - day) * half);
    let dt3 = dt * dt * dt;
    let (tx, ty) = (V::load(c, c3.0) * dt3, V::load(c, c3.1) * dt3);
    let e2 = ex * ex + ey * ey;
    let da_e = dax * ex + day * ey;
    let db_e = dbx * ex + dby * ey;
    let third = V::splat(c, 1.0 / 3.0);
    let (mx, my) = (ex - (dax + dbx) * third, ey - (day + dby) * third);
    let m_e = mx * ex + my * ey;
    let monotone = V::and(
        V::and(zero.le(da_e), zero.le(db_e)),
        V::and(zero.le(m_e), zero.lt(e2)),
    );
    let d_e = (dx * ey - dy * ex).abs();
    let t_e = (tx * ey - ty * ex).abs();
    let mut bound = peak_over(c, d_e, half * t_e, e2.sqrt());
    let mut overhanging = V::bits(V::not(monotone)) & active;
    if overhanging != 0 {
        let mut lanes = [[0.0; MAX_LANES]; 10];
        for (l, v) in lanes
            .iter_mut()
            .zip([au, ax, ay, adx, ady, ub, bx, by, bdx, bdy])
        {
            v.store(l);
        }
        let mut bounds = [0.0; MAX_LANES];
        bound.store(&mut bounds);
        while overhanging != 0 {
            let lane = overhanging.trailing_zeros() as usize;
            overhanging &= overhanging - 1;
            let p = |j: usize| lanes[j][lane];
            let a = WalkPoint {
                u: p(0),
                x: DVec2::new(p(1), p(2)),
                d: DVec2::new(p(3), p(4)),
            };
            let b = WalkPoint {
                u: p(5),
                x: DVec2::new(p(6), p(7)),
                d: DVec2::new(p(8), p(9)),
            };
            bounds[lane] = poly_bound(DVec2::new(c3.0[lane], c3.1[lane]), &a, &b);
        }
        bound = V::load(c, &bounds);
    }
    bound
}

/// The walk's state of every lane, one value per lane in each array.
#[derive(Clone, Copy, Default)]
struct State {
    /// Power-form coefficients a₁, a₂, a₃ (a₀ = 0: the piece starts at its origin).
    c: [[f64; MAX_LANES]; 6],
    limit: [f64; MAX_LANES],
    inv_limit: [f64; MAX_LANES],
    max_chords: [f64; MAX_LANES],
    /// The chord's start: u, x, y, x′, y′.
    a: [[f64; MAX_LANES]; 5],
    step: [f64; MAX_LANES],
    density: [f64; MAX_LANES],
    chords: [f64; MAX_LANES],
    tries: [f64; MAX_LANES],
    /// 1 where the lane has a passing try of this chord: its u, x, y, x′, y′ and √ratio.
    has_best: [f64; MAX_LANES],
    best: [[f64; MAX_LANES]; 6],
    /// 1 where the lane has a last try of this chord: its length and √ratio.
    has_last: [f64; MAX_LANES],
    last: [[f64; MAX_LANES]; 2],
}

/// Segments planned ahead, a vector's worth at a time ([`plan_batch`]): what [`Driver::start`]
/// copies into a lane, one value per segment in each array.
#[derive(Clone, Copy)]
struct Batch {
    /// Segments planned and the next to start.
    len: usize,
    next: usize,
    index: [usize; MAX_LANES],
    /// Whether the plan holds (else the segment's error is made again, serially).
    ok: [bool; MAX_LANES],
    c: [[f64; MAX_LANES]; 6],
    limit: [f64; MAX_LANES],
    inv_limit: [f64; MAX_LANES],
    max_chords: [f64; MAX_LANES],
    step: [f64; MAX_LANES],
    d: [[f64; MAX_LANES]; 2],
    origin: [[f64; MAX_LANES]; 2],
    scale: [f64; MAX_LANES],
}

impl Default for Batch {
    fn default() -> Batch {
        Batch {
            len: 0,
            next: 0,
            index: [0; MAX_LANES],
            ok: [false; MAX_LANES],
            c: [[0.0; MAX_LANES]; 6],
            limit: [0.0; MAX_LANES],
            inv_limit: [0.0; MAX_LANES],
            max_chords: [0.0; MAX_LANES],
            step: [0.0; MAX_LANES],
            d: [[0.0; MAX_LANES]; 2],
            origin: [[0.0; MAX_LANES]; 2],
            scale: [0.0; MAX_LANES],
        }
    }
}

/// Plan the plane quadratics and cubics `queue` (at most [`Lanes::N`]) into `b`, one lane
/// each: [`small_polynomial_piece`] and the first try of [`super::walk::Walker::new`], with the
/// same operations in the same order (checked with the walks: the chords are the lone walk's),
/// the powers of two and the counts lane by lane.
#[inline(always)]
fn plan_batch<V: Lanes>(
    c: V::Ctx,
    segments: &[Segment],
    queue: &[usize],
    tolerance: f64,
    b: &mut Batch,
) {
    for lane in 0..V::N {
        b.index[lane] = queue[lane.min(queue.len() - 1)];
    }
    b.len = queue.len();
    b.next = 0;
    let (zero, one, two) = (V::splat(c, 0.0), V::splat(c, 1.0), V::splat(c, 2.0));
    let Gathered {
        is_cubic,
        origin: [ox, oy],
        mut x,
    } = gather::<V>(c, segments, queue);

    let mut r2 = zero;
    for v in x {
        let l = v[0] * v[0] + v[1] * v[1] + zero;
        r2 = V::select(r2.lt(l), l, r2);
    }
    let r = r2.sqrt();
    // The powers of two lane by lane, from the bits.
    let mut rs = [0.0; MAX_LANES];
    r.store(&mut rs);
    let mut scale = [0.0; MAX_LANES];
    let mut inv_scale = [0.0; MAX_LANES];
    for lane in 0..V::N {
        scale[lane] = super::piece_scale(rs[lane]);
        inv_scale[lane] = 1.0 / scale[lane];
    }
    let (sc, inv) = (V::load(c, &scale), V::load(c, &inv_scale));
    for v in &mut x {
        *v = [v[0] * inv, v[1] * inv];
    }
    let factor = V::select(
        is_cubic,
        V::splat(c, super::vertex_factor(3, true)),
        V::splat(c, super::vertex_factor(2, true)),
    );
    let origin_length = (ox * ox + oy * oy + zero).sqrt();
    let margin = V::splat(c, f64::EPSILON) * (factor * r + two * (r + origin_length))
        + V::splat(c, 64.0 * f64::from_bits(1));
    let tol = V::splat(c, tolerance) - margin;
    let (s0, s1) = (
        second_difference(&x, 0, two, zero),
        second_difference(&x, 1, two, zero),
    );
    let a_bound = V::select(zero.lt(s0), s0, zero);
    let a_bound = V::select(V::and(is_cubic, a_bound.lt(s1)), s1, a_bound);
    let limit = tol / sc;
    let nn = V::select(is_cubic, V::splat(c, 6.0), V::splat(c, 2.0));
    let count = (nn * (a_bound.sqrt() + zero) / (V::splat(c, 8.0) * one * limit)).sqrt();
    let walk = limit * V::splat(c, 1.0 - 1.0 / 1024.0) - V::splat(c, 64.0 * f64::EPSILON);
    walk.store(&mut b.limit);
    (one / walk).store(&mut b.inv_limit);
    let mut counts = [0.0; MAX_LANES];
    count.store(&mut counts);
    let mut tols = [0.0; MAX_LANES];
    tol.store(&mut tols);
    for lane in 0..V::N {
        b.max_chords[lane] = f64::from(super::ceil_count(counts[lane]));
        b.ok[lane] = tols[lane] > 0.0;
    }
    // The power form (walk::power_form).
    let k = power_form_lanes(c, &x, is_cubic);
    for (j, v) in k.iter().enumerate() {
        v.store(&mut b.c[j]);
    }
    let guess = curvature_step(c, &k, zero, walk);
    let step = fmin(
        curvature_step(c, &k, V::splat(c, 0.5) * fmin(guess, one), walk),
        one,
    );
    step.store(&mut b.step);
    let [dx, dy, _, _] = derivatives(c, &k, zero);
    dx.store(&mut b.d[0]);
    dy.store(&mut b.d[1]);
    ox.store(&mut b.origin[0]);
    oy.store(&mut b.origin[1]);
    sc.store(&mut b.scale);
}

/// |xⱼ₊₂ − 2xⱼ₊₁ + xⱼ|² (in the order of `small_polynomial_piece`).
#[inline(always)]
fn second_difference<V: Lanes>(x: &[[V; 2]; 4], j: usize, two: V, zero: V) -> V {
    let d = [
        x[j + 2][0] - x[j + 1][0] * two + x[j][0],
        x[j + 2][1] - x[j + 1][1] * two + x[j][1],
    ];
    d[0] * d[0] + d[1] * d[1] + zero
}

/// u, the point and its derivative of a plane power form at u ([`super::walk::Poly`]'s `at`).
#[inline(always)]
fn point_at<V: Lanes>(c: V::Ctx, k: &[V; 6], u: V) -> [V; 5] {
    let (zero, two) = (V::splat(c, 0.0), V::splat(c, 2.0));
    let u3 = V::splat(c, 3.0) * u;
    [
        u,
        ((k[4] * u + k[2]) * u + k[0]) * u + zero,
        ((k[5] * u + k[3]) * u + k[1]) * u + zero,
        (k[4] * u3 + k[2] * two) * u + k[0],
        (k[5] * u3 + k[3] * two) * u + k[1],
    ]
}

/// Plane quadratics and cubics in lanes: which are cubics, their first points, and their
/// control points less the first (a quadratic's last repeated: [`walk::power_form`]'s padding).
///
/// [`walk::power_form`]: super::walk::power_form
struct Gathered<V: Lanes> {
    is_cubic: V::Mask,
    origin: [V; 2],
    x: [[V; 2]; 4],
}

/// The plane quadratics and cubics `indices` (at most [`Lanes::N`]; the lanes left over repeat
/// the last) in lanes.
#[inline(always)]
fn gather<V: Lanes>(c: V::Ctx, segments: &[Segment], indices: &[usize]) -> Gathered<V> {
    let mut p = [[[0.0; MAX_LANES]; 2]; 4];
    let mut cubic = [0.0; MAX_LANES];
    for lane in 0..V::N {
        let i = indices[lane.min(indices.len() - 1)];
        if let Segment::Polynomial(curve) = &segments[i] {
            let points = curve.points();
            let n = points.len() - 1;
            for (j, q) in p.iter_mut().enumerate() {
                let point = points[j.min(n)];
                q[0][lane] = point.x;
                q[1][lane] = point.y;
            }
            cubic[lane] = if n == 3 { 1.0 } else { 0.0 };
        }
    }
    let (ox, oy) = (V::load(c, &p[0][0]), V::load(c, &p[0][1]));
    let mut x = [[V::splat(c, 0.0); 2]; 4];
    for (j, v) in x.iter_mut().enumerate() {
        *v = [V::load(c, &p[j][0]) - ox, V::load(c, &p[j][1]) - oy];
    }
    Gathered {
        is_cubic: half_lt(c, V::load(c, &cubic)),
        origin: [ox, oy],
        x,
    }
}

/// [`super::walk::power_form`] lane by lane: a₁, a₂, a₃ (x then y) of the plane quadratics and
/// cubics with control points `x` (x₀ first).
#[inline(always)]
fn power_form_lanes<V: Lanes>(c: V::Ctx, x: &[[V; 2]; 4], is_cubic: V::Mask) -> [V; 6] {
    let (zero, two, three) = (V::splat(c, 0.0), V::splat(c, 2.0), V::splat(c, 3.0));
    let mut k = [zero; 6];
    for (j, kj) in k.iter_mut().enumerate() {
        let (x0, x1, x2, x3) = (x[0][j % 2], x[1][j % 2], x[2][j % 2], x[3][j % 2]);
        *kj = match j / 2 {
            0 => V::select(is_cubic, (x1 - x0) * three, (x1 - x0) * two),
            1 => V::select(is_cubic, (x0 - x1 * two + x2) * three, x0 - x1 * two + x2),
            _ => V::select(is_cubic, x3 - x2 * three + x1 * three - x0, zero),
        };
    }
    k
}

/// Lanes where x > ½ (flags kept as 0 or 1).
#[inline(always)]
fn half_lt<V: Lanes>(c: V::Ctx, x: V) -> V::Mask {
    V::splat(c, 0.5).lt(x)
}

/// x′ and x″ of a plane power form at u (the walk's Horner order).
#[inline(always)]
fn derivatives<V: Lanes>(c: V::Ctx, k: &[V; 6], u: V) -> [V; 4] {
    let (three, two) = (V::splat(c, 3.0), V::splat(c, 2.0));
    let u3 = three * u;
    let dx = (k[4] * u3 + k[2] * two) * u + k[0];
    let dy = (k[5] * u3 + k[3] * two) * u + k[1];
    let u6 = V::splat(c, 6.0) * u;
    [dx, dy, k[4] * u6 + k[2] * two, k[5] * u6 + k[3] * two]
}

/// [`super::walk::Form::curvature_step`] of a plane polynomial, lane by lane.
#[inline(always)]
fn curvature_step<V: Lanes>(c: V::Ctx, k: &[V; 6], u: V, limit: V) -> V {
    let [dx, dy, ddx, ddy] = derivatives(c, k, u);
    let speed = (dx * dx + dy * dy).sqrt();
    let cross = (ddx * dy - ddy * dx).abs();
    (V::splat(c, 8.0 * WALK_TARGET) * limit * speed / cross).sqrt()
}

/// One lane's curve: where its samples go and how its piece maps back.
#[derive(Clone, Copy)]
struct Slot {
    index: usize,
    t0: f64,
    t1: f64,
    origin: DVec3,
    scale: f64,
}

/// Keep the failure of segment `i` if it is the first by index.
fn record(failed: &mut Option<(usize, Error)>, i: usize, e: Error) {
    if failed.as_ref().is_none_or(|(f, _)| i < *f) {
        *failed = Some((i, e));
    }
}

/// The walks in flight and what they write.
struct Driver<'a, S> {
    segments: &'a [Segment],
    options: &'a FlattenOptions,
    state: State,
    batch: Batch,
    slots: [Option<Slot>; MAX_LANES],
    samples: [SegmentSamples; MAX_LANES],
    out: &'a mut S,
    capped: &'a mut Vec<usize>,
    failed: &'a mut Option<(usize, Error)>,
}

impl<S: Sink> Driver<'_, S> {
    /// Start the next planned segment in `lane`; false where its plan fails (recorded).
    #[inline(always)]
    fn start(&mut self, lane: usize) -> bool {
        let b = &mut self.batch;
        let k = b.next;
        b.next += 1;
        let i = b.index[k];
        let seg = &self.segments[i];
        let (t0, t1) = seg.interval();
        if !b.ok[k] {
            // The serial plan makes the error that names the segment.
            if let Segment::Polynomial(curve) = seg {
                let ctx = PieceContext::new(i, Dim::Two, self.options, f64::EPSILON, false);
                if let Err(e) = small_polynomial_piece(&ctx, curve.points(), t0, t1) {
                    record(self.failed, i, e);
                }
            }
            return false;
        }
        let s = &mut self.state;
        for j in 0..6 {
            s.c[j][lane] = b.c[j][k];
        }
        s.limit[lane] = b.limit[k];
        s.inv_limit[lane] = b.inv_limit[k];
        s.max_chords[lane] = b.max_chords[k];
        s.step[lane] = b.step[k];
        for (j, v) in [0.0, 0.0, 0.0, b.d[0][k], b.d[1][k]]
            .into_iter()
            .enumerate()
        {
            s.a[j][lane] = v;
        }
        s.density[lane] = -1.0;
        s.chords[lane] = 0.0;
        s.tries[lane] = 0.0;
        s.has_best[lane] = 0.0;
        s.has_last[lane] = 0.0;
        let origin = DVec3::new(b.origin[0][k], b.origin[1][k], 0.0);
        let scale = b.scale[k];
        let out = &mut self.samples[lane];
        out.t.clear();
        out.points.clear();
        out.t.push(t0);
        out.points.push(origin + DVec3::ZERO * scale);
        self.slots[lane] = Some(Slot {
            index: i,
            t0,
            t1,
            origin,
            scale,
        });
        true
    }

    /// Copy out the samples of `lane`'s segment (placed by its walk, or by uniform steps where
    /// `walked` is false).
    fn finish(&mut self, lane: usize, walked: bool) {
        let Some(slot) = self.slots[lane].take() else {
            return;
        };
        let (i, options) = (slot.index, self.options);
        let samples = &mut self.samples[lane];
        if !walked {
            samples.t.clear();
            samples.points.clear();
            let Segment::Polynomial(curve) = &self.segments[i] else {
                return;
            };
            // The plan succeeded when the walk started: the same plan again.
            let ctx = PieceContext::new(i, Dim::Two, options, f64::EPSILON, false);
            let Ok(p) = small_polynomial_piece(&ctx, curve.points(), slot.t0, slot.t1) else {
                return;
            };
            if place_uniform(&p, false, options, samples) {
                if options.on_cap == CapPolicy::Error {
                    record(self.failed, i, over_cap_error(i, options.cap));
                } else {
                    self.capped.push(i);
                }
            }
        }
        self.out.put(i, &samples.t, &samples.points);
    }

    /// Walk the segments of `queue` (plane polynomials of degree 2 or 3, by increasing index)
    /// in lanes of `V`.
    #[inline(always)]
    fn run<V: Lanes>(&mut self, c: V::Ctx, queue: &[usize]) {
        let n = V::N;
        let mut next = 0;
        let mut active = 0u64;
        loop {
            // Fill the idle lanes (none once a segment has failed).
            for lane in 0..n {
                while active & (1 << lane) == 0 && self.failed.is_none() {
                    if self.batch.next == self.batch.len {
                        if next == queue.len() {
                            break;
                        }
                        let batch = &queue[next..queue.len().min(next + n)];
                        next += batch.len();
                        plan_batch::<V>(
                            c,
                            self.segments,
                            batch,
                            self.options.tolerance,
                            &mut self.batch,
                        );
                    }
                    if self.start(lane) {
                        active |= 1 << lane;
                    }
                }
            }
            if active == 0 {
                break;
            }
            let (placed, finished, walked) = self.try_chords::<V>(c, active);
            let mut emit = placed;
            while emit != 0 {
                let lane = emit.trailing_zeros() as usize;
                emit &= emit - 1;
                if let Some(slot) = &self.slots[lane] {
                    let s = &self.state;
                    let u = s.a[0][lane];
                    let x = DVec3::new(s.a[1][lane], s.a[2][lane], 0.0);
                    let out = &mut self.samples[lane];
                    out.t.push(slot.t0 + (slot.t1 - slot.t0) * u);
                    out.points.push(slot.origin + x * slot.scale);
                }
            }
            let mut end = finished;
            while end != 0 {
                let lane = end.trailing_zeros() as usize;
                end &= end - 1;
                self.finish(lane, walked & (1 << lane) != 0);
                active &= !(1 << lane);
            }
        }
    }

    /// One try of every active lane's chord ([`super::walk::Walker::propose`] and
    /// [`super::walk::Walker::decide`], lane by lane): the lanes that placed a chord (its end
    /// is then the lane's new start), the lanes whose walk ended, and of those the ones whose
    /// walk placed every chord (the others take the uniform steps).
    #[inline(always)]
    fn try_chords<V: Lanes>(&mut self, c: V::Ctx, active: u64) -> (u64, u64, u64) {
        let s = &mut self.state;
        let k = [
            V::load(c, &s.c[0]),
            V::load(c, &s.c[1]),
            V::load(c, &s.c[2]),
            V::load(c, &s.c[3]),
            V::load(c, &s.c[4]),
            V::load(c, &s.c[5]),
        ];
        let [au, ax, ay, adx, ady] = [
            V::load(c, &s.a[0]),
            V::load(c, &s.a[1]),
            V::load(c, &s.a[2]),
            V::load(c, &s.a[3]),
            V::load(c, &s.a[4]),
        ];
        let (zero, one, half, two) = (
            V::splat(c, 0.0),
            V::splat(c, 1.0),
            V::splat(c, 0.5),
            V::splat(c, 2.0),
        );
        let step = V::load(c, &s.step);
        let ub = fmin(au + step, one);
        // The chord's end (Poly::at).
        let [_, bx, by, bdx, bdy] = point_at(c, &k, ub);
        let bound = chord_bound(
            c,
            (&s.c[4], &s.c[5]),
            &[au, ax, ay, adx, ady],
            &[ub, bx, by, bdx, bdy],
            active,
        );
        // decide.
        let ratio = bound * V::load(c, &s.inv_limit);
        let h = ub - au;
        let root_target = V::splat(c, WALK_TARGET.sqrt());
        // rescaling(root, h, last).
        let root = ratio.sqrt();
        let f = root_target / root;
        let (h0, s0) = (V::load(c, &s.last[0]), V::load(c, &s.last[1]));
        let has_last = half.lt(V::load(c, &s.has_last));
        let secant = V::and(
            V::and(has_last, zero.lt(s0)),
            V::and(zero.lt(root), h0.ne(h)),
        );
        let g = one + (root_target - root) * (h - h0) / (h * (root - s0));
        let rescale = V::select(V::and(secant, V::and(zero.lt(g), root.ne(s0))), g, f);
        let pass = ratio.le(one);
        let has_best = half.lt(V::load(c, &s.has_best));
        let tries = V::load(c, &s.tries);
        let accept = V::or(
            V::or(one.le(ub), V::splat(c, WALK_LOW).le(ratio)),
            V::splat(c, f64::from(WALK_TRIES)).le(tries),
        );
        let placed_pass = V::and(pass, accept);
        let step_pass = h * fmin(rescale, V::splat(c, 4.0));
        let sixteenth = V::splat(c, 1.0 / 16.0);
        let step_fail = h * V::select(
            sixteenth.le(rescale),
            fmin(rescale, V::splat(c, 0.9)),
            sixteenth,
        );
        let placed = V::or(placed_pass, V::and(V::not(pass), has_best));
        let tiny = V::and(
            V::and(V::not(pass), V::not(has_best)),
            step_fail.lt(V::splat(c, WALK_MIN_STEP)),
        );
        // The chord placed: this try where it passed, else the best earlier one.
        let b = [bx, by, bdx, bdy, root];
        let nb_u = V::select(pass, ub, V::load(c, &s.best[0]));
        let mut nb = b;
        for (j, v) in nb.iter_mut().enumerate() {
            *v = V::select(pass, b[j], V::load(c, &s.best[j + 1]));
        }
        let chords = V::load(c, &s.chords) + one;
        let over = V::and(placed, V::load(c, &s.max_chords).lt(chords));
        let density = V::load(c, &s.density);
        let cstep = nb_u - au;
        let g = nb[4] / cstep;
        let x = two * g - density;
        let (lo, hi) = (half * g, two * g);
        let x = V::select(x.lt(lo), lo, x);
        let predicted = V::select(hi.lt(x), hi, x);
        let nstep = V::select(zero.le(density), root_target / predicted, cstep);
        let cu = nb_u + half * (nb_u - au);
        let curv = curvature_step(c, &k, cu, V::load(c, &s.limit));
        let next_step = fmin(nstep * V::splat(c, WALK_DENSITY_CAP), curv);
        // The new state: placed lanes start their next chord at its end; the others try again.
        V::select(placed, nb_u, au).store(&mut s.a[0]);
        for (j, old) in [ax, ay, adx, ady].into_iter().enumerate() {
            V::select(placed, nb[j], old).store(&mut s.a[j + 1]);
        }
        V::select(placed, next_step, V::select(pass, step_pass, step_fail)).store(&mut s.step);
        V::select(placed, g, density).store(&mut s.density);
        V::select(placed, chords, V::load(c, &s.chords)).store(&mut s.chords);
        V::select(placed, zero, tries + one).store(&mut s.tries);
        V::select(
            placed,
            zero,
            V::select(pass, one, V::select(has_best, one, zero)),
        )
        .store(&mut s.has_best);
        nb_u.store(&mut s.best[0]);
        for (j, v) in nb.into_iter().enumerate() {
            v.store(&mut s.best[j + 1]);
        }
        V::select(placed, zero, one).store(&mut s.has_last);
        h.store(&mut s.last[0]);
        root.store(&mut s.last[1]);
        let placed_ok = V::bits(V::and(placed, V::not(over))) & active;
        let done = V::bits(one.le(nb_u)) & placed_ok;
        let gave_up = (V::bits(over) | V::bits(tiny)) & active;
        // A walk of `cap` or more chords takes the uniform steps (which the cap then clips).
        let cap = f64::from(self.options.cap);
        let mut walked = done;
        let mut d = done;
        while d != 0 {
            let lane = d.trailing_zeros() as usize;
            d &= d - 1;
            if s.chords[lane] >= cap {
                walked &= !(1 << lane);
            }
        }
        (placed_ok, done | gave_up, walked)
    }
}

/// The lanes [`SimdLanes`] gives on this CPU.
pub fn simd_lanes(choice: SimdLanes) -> usize {
    let most = match choice {
        SimdLanes::Widest => MAX_LANES,
        SimdLanes::AtMost(n) => usize::from(n.max(1)),
    };
    let level = Level::new();
    widths(level).into_iter().find(|&w| w <= most).unwrap_or(1)
}

/// The SIMD name of a lane count on this CPU, for reports.
pub fn simd_name(lanes: usize) -> &'static str {
    match lanes {
        8 => "AVX-512",
        4 => "AVX2+FMA",
        2 if cfg!(target_arch = "aarch64") => "NEON",
        2 => "SSE2",
        _ => "scalar",
    }
}

/// The lane widths this CPU offers, widest first.
fn widths(level: Level) -> Vec<usize> {
    let mut w = Vec::new();
    #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
    {
        if level.as_avx512().is_some() {
            w.push(8);
        }
        if level.as_avx2().is_some() {
            w.push(4);
        }
        if level.as_sse2().is_some() {
            w.push(2);
        }
    }
    #[cfg(target_arch = "aarch64")]
    if level.as_neon().is_some() {
        w.push(2);
    }
    let _ = level;
    w.push(1);
    w
}

/// Work run with the lane type of the SIMD level [`dispatch`] picks.
trait Kernel {
    fn run<V: Lanes>(&mut self, c: V::Ctx);
}

/// Run `k` in vectors of at most `lanes` lanes of this CPU ([`simd_lanes`]), inside the level's
/// target features.
fn dispatch(lanes: usize, k: &mut impl Kernel) {
    let level = Level::new();
    #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
    {
        if lanes >= 8 {
            if let Some(simd) = level.as_avx512() {
                return simd.vectorize(
                    #[inline(always)]
                    || k.run::<Multi<Wide<_>, GROUPS>>(simd),
                );
            }
        }
        if lanes >= 4 {
            if let Some(simd) = level.as_avx2() {
                return simd.vectorize(
                    #[inline(always)]
                    || k.run::<Multi<Wide<_>, GROUPS>>(simd),
                );
            }
        }
        if lanes >= 2 {
            if let Some(simd) = level.as_sse2() {
                return simd.vectorize(
                    #[inline(always)]
                    || k.run::<Multi<Wide<_>, GROUPS>>(simd),
                );
            }
        }
    }
    #[cfg(target_arch = "aarch64")]
    if lanes >= 2 {
        if let Some(simd) = level.as_neon() {
            return simd.vectorize(
                #[inline(always)]
                || k.run::<Multi<Wide<_>, GROUPS>>(simd),
            );
        }
    }
    let _ = level;
    k.run::<Multi<f64, GROUPS>>(());
}

/// Place the segments of `queue` (plane polynomials of degree 2 or 3, by increasing index) in
/// `lanes` lanes ([`simd_lanes`]), into `out` by input index.
pub(super) fn walk_plane(
    segments: &[Segment],
    queue: &[usize],
    options: &FlattenOptions,
    lanes: usize,
    out: &mut impl Sink,
    capped: &mut Vec<usize>,
    failed: &mut Option<(usize, Error)>,
) {
    struct Walk<'a, 'q, S> {
        driver: Driver<'a, S>,
        queue: &'q [usize],
    }
    impl<S: Sink> Kernel for Walk<'_, '_, S> {
        #[inline(always)]
        fn run<V: Lanes>(&mut self, c: V::Ctx) {
            self.driver.run::<V>(c, self.queue);
        }
    }
    let driver = Driver {
        segments,
        options,
        state: State::default(),
        batch: Batch::default(),
        slots: [None; MAX_LANES],
        samples: Default::default(),
        out,
        capped,
        failed,
    };
    dispatch(lanes, &mut Walk { driver, queue });
}

/// What [`one_or_two`] decided for a curve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Chords {
    /// One chord, its ends the end control points.
    One,
    /// Two chords meeting at u = ½, at this point.
    Two(DVec3),
    /// The walk places its chords.
    Walk,
}

/// [`one_or_two`] for the plane quadratics and cubics `candidates` (input indices), in vectors
/// of at most `lanes` lanes: `f(i, chords)` for each, in order.
pub(super) fn one_or_two_chords_all(
    segments: &[Segment],
    candidates: &[usize],
    tolerance: f64,
    lanes: usize,
    f: impl FnMut(usize, Chords),
) {
    struct Closed<'a, F> {
        segments: &'a [Segment],
        candidates: &'a [usize],
        tolerance: f64,
        f: F,
    }
    impl<F: FnMut(usize, Chords)> Kernel for Closed<'_, F> {
        #[inline(always)]
        fn run<V: Lanes>(&mut self, c: V::Ctx) {
            let mut decided = [Chords::Walk; MAX_LANES];
            for chunk in self.candidates.chunks(V::N) {
                one_or_two::<V>(c, self.segments, chunk, self.tolerance, &mut decided);
                for (&i, &d) in chunk.iter().zip(&decided) {
                    (self.f)(i, d);
                }
            }
        }
    }
    let mut k = Closed {
        segments,
        candidates,
        tolerance,
        f,
    };
    if candidates.len() < 8 {
        // A path's or a stroke's few curves: one at a time, the same arithmetic, no vectors
        // to fill.
        k.run::<f64>(());
    } else {
        dispatch(lanes, &mut k);
    }
}

/// Whether each plane quadratic or cubic of `chunk` (at most [`Lanes::N`] input indices) takes
/// one chord, or two chords meeting at u = ½, to the tolerance; the others are walked. The
/// chords are certified by the walk's own bound ([`poly_bound`], `docs/walk.md`, "Cubics"): one
/// chord is the fewest there are, and two where one does not hold. In the curve's own units (no
/// scaling): taken only where the extent lies in [2⁻¹⁰⁰, 2¹⁰⁰], so that no product of the
/// bound underflows or overflows, with the walk's rounding allowance at that extent and the
/// rounding margin of the midpoint (`docs/walk.md`, "Closed forms").
#[inline(always)]
fn one_or_two<V: Lanes>(
    c: V::Ctx,
    segments: &[Segment],
    chunk: &[usize],
    tolerance: f64,
    decided: &mut [Chords; MAX_LANES],
) {
    const LEAST: f64 = 1.0 / (1u128 << 100) as f64;
    const MOST: f64 = (1u128 << 100) as f64;
    let active = (1u64 << chunk.len()) - 1;
    let (zero, one, two, three) = (
        V::splat(c, 0.0),
        V::splat(c, 1.0),
        V::splat(c, 2.0),
        V::splat(c, 3.0),
    );
    let Gathered {
        is_cubic,
        origin: [ox, oy],
        x,
    } = gather::<V>(c, segments, chunk);
    // An upper bound of the extent max |xᵢ| and of |x₀|, with no square root.
    let mut r = zero;
    for v in &x {
        let l1 = v[0].abs() + v[1].abs();
        r = V::select(r.lt(l1), l1, r);
    }
    let in_range = V::and(V::splat(c, LEAST).le(r), r.le(V::splat(c, MOST)));
    let factor = V::select(
        is_cubic,
        V::splat(c, super::vertex_factor(3, true)),
        V::splat(c, super::vertex_factor(2, true)),
    );
    let origin = ox.abs() + oy.abs();
    let margin = V::splat(c, f64::EPSILON) * (factor * r + two * (r + origin));
    let limit = (V::splat(c, tolerance) - margin) * V::splat(c, 1.0 - 1.0 / 1024.0)
        - V::splat(c, 64.0 * f64::EPSILON) * r;
    // The middle point's distance from the chord's line is at most the deviation: far beyond 8
    // × the limit (see below), no bound to evaluate. Squared, no square root.
    let e = x[3];
    let (eighth, quarter) = (V::splat(c, 0.125), V::splat(c, 0.25));
    let mut middle = [zero; 2];
    for (j, m) in middle.iter_mut().enumerate() {
        *m = V::select(
            is_cubic,
            (x[1][j] * three + x[2][j] * three + x[3][j]) * eighth,
            (x[1][j] * two + x[2][j]) * quarter,
        );
    }
    let across = middle[0] * e[1] - middle[1] * e[0];
    let near =
        (across * across).le(V::splat(c, 100.0) * limit * limit * (e[0] * e[0] + e[1] * e[1]));
    let candidate = V::and(V::and(in_range, zero.lt(limit)), near);
    let mut live = V::bits(candidate) & active;
    decided[..V::N].fill(Chords::Walk);
    if live == 0 {
        return;
    }
    // The power form (walk::power_form) and its points (Poly::at).
    let k = power_form_lanes(c, &x, is_cubic);
    let (start, end) = (point_at(c, &k, zero), point_at(c, &k, one));
    let (mut c3x, mut c3y) = ([0.0; MAX_LANES], [0.0; MAX_LANES]);
    k[4].store(&mut c3x);
    k[5].store(&mut c3y);
    let c3 = (&c3x, &c3y);
    let whole = chord_bound(c, c3, &start, &end, live);
    let single = V::bits(whole.le(limit)) & live;
    for (lane, d) in decided.iter_mut().enumerate().take(V::N) {
        if single & (1 << lane) != 0 {
            *d = Chords::One;
        }
    }
    // Halving a chord divides its bound by about 4 (8 for the cubic term): past 8 × the limit,
    // two chords cannot do.
    live &= !single & V::bits(whole.le(V::splat(c, 8.0) * limit));
    if live == 0 {
        return;
    }
    let mid = point_at(c, &k, V::splat(c, 0.5));
    let first = chord_bound(c, c3, &start, &mid, live);
    let second = chord_bound(c, c3, &mid, &end, live);
    let pair = V::bits(V::and(first.le(limit), second.le(limit))) & live;
    let (mut mx, mut my) = ([0.0; MAX_LANES], [0.0; MAX_LANES]);
    mid[1].store(&mut mx);
    mid[2].store(&mut my);
    let (mut px, mut py) = ([0.0; MAX_LANES], [0.0; MAX_LANES]);
    ox.store(&mut px);
    oy.store(&mut py);
    for lane in 0..V::N {
        if pair & (1 << lane) != 0 {
            let p0 = DVec3::new(px[lane], py[lane], 0.0);
            decided[lane] = Chords::Two(p0 + DVec2::new(mx[lane], my[lane]).extend(0.0));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cpu::curve::BezierCurve;
    use crate::tolerance::lanes::{flatten_lanes, walk_general, LANES};
    use crate::tolerance::output::Samples;
    use crate::tolerance::{flatten_cpu, measured_deviation, Flattening};
    use crate::validate::random::{random_segments, RandomSpec};
    use glam::DVec2;

    fn poly(p: &[[f64; 2]]) -> Segment {
        let p: Vec<DVec2> = p.iter().map(|&[x, y]| DVec2::new(x, y)).collect();
        Segment::Polynomial(BezierCurve::new_2d(&p).unwrap())
    }

    /// Random plane quadratics and cubics on random intervals, and hard ones: a cusp, a loop,
    /// control points beyond the ends (overhang), a point, straight ones, tiny and huge ones.
    fn plane_curves() -> Vec<Segment> {
        let mut segs = random_segments(&RandomSpec {
            count: 600,
            seed: 11,
            min_degree: 2,
            max_degree: 3,
            rational: 0.0,
            three_d: 0.0,
            ..Default::default()
        });
        segs.extend([
            poly(&[[0.0, 0.0], [30.0, 40.0], [0.0, 40.0], [30.0, 0.0]]),
            poly(&[[0.0, 0.0], [60.0, 40.0], [-30.0, 40.0], [30.0, 0.0]]),
            poly(&[[0.0, 0.0], [-40.0, 0.0], [90.0, 0.1], [50.0, 0.0]]),
            poly(&[[5.0, 5.0], [5.0, 5.0], [5.0, 5.0]]),
            poly(&[[0.0, 0.0], [10.0, 10.0], [20.0, 20.0], [30.0, 30.0]]),
            poly(&[[0.0, 0.0], [1e-9, 3e-9], [2e-9, 0.0]]),
            poly(&[
                [1e12, 0.0],
                [1e12 + 5e3, 9e3],
                [1e12 + 9e3, -4e3],
                [1e12 + 1e4, 0.0],
            ]),
        ]);
        segs
    }

    fn walked(segs: &[Segment], options: &FlattenOptions, lanes: Option<usize>) -> Flattening {
        let mut out = vec![SegmentSamples::default(); segs.len()];
        let (mut over, mut failed) = (Vec::new(), None);
        let queue: Vec<usize> = (0..segs.len()).collect();
        let sink = &mut Samples {
            segments: segs,
            options,
            out: &mut out,
        };
        match lanes {
            Some(w) => walk_plane(segs, &queue, options, w, sink, &mut over, &mut failed),
            None => walk_general(segs, &queue, options, LANES, sink, &mut over, &mut failed),
        }
        assert!(failed.is_none());
        Flattening {
            tessellation: crate::eval::Tessellation { segments: out },
            capped: over,
        }
    }

    #[test]
    fn every_lane_width_places_the_chords_of_the_lone_walk() {
        let segs = plane_curves();
        let widths = widths(Level::new());
        assert!(widths.contains(&1));
        for tol in [0.25, 0.01] {
            let options = FlattenOptions::tolerance(tol);
            let lone = walked(&segs, &options, None);
            for &w in &widths {
                let lanes = walked(&segs, &options, Some(w));
                assert!(lanes == lone, "{w} lanes, tolerance {tol}");
            }
        }
        // Widest first, scalar last: the widest this CPU has is among them.
        assert_eq!(widths[0], simd_lanes(SimdLanes::Widest));
        assert_eq!(simd_lanes(SimdLanes::AtMost(1)), 1);
    }

    #[test]
    fn lanes_fall_back_to_uniform_steps_and_the_cap_as_the_lone_walk() {
        // A cap below the walk's count: the uniform steps, clipped and listed, in every width.
        let segs = plane_curves();
        let options = FlattenOptions::tolerance(0.01)
            .cap(6)
            .on_cap(CapPolicy::Warn);
        let mut lone = walked(&segs, &options, None);
        lone.capped.sort_unstable();
        assert!(lone.capped.len() > 100, "{}", lone.capped.len());
        for w in widths(Level::new()) {
            let mut lanes = walked(&segs, &options, Some(w));
            lanes.capped.sort_unstable();
            assert!(lanes == lone, "{w} lanes");
        }
    }

    #[test]
    fn one_or_two_chords_hold_the_tolerance_and_lines_keep_their_points() {
        let mut segs = random_segments(&RandomSpec {
            count: 4000,
            seed: 12,
            min_degree: 2,
            max_degree: 3,
            rational: 0.0,
            three_d: 0.0,
            scale: 2.0,
            ..Default::default()
        });
        segs.extend(plane_curves());
        let (mut one, mut two) = (0, 0);
        for tol in [0.25, 0.05] {
            for seg in &segs {
                let Segment::Polynomial(c) = seg else {
                    unreachable!()
                };
                let mut decided = None;
                one_or_two_chords_all(std::slice::from_ref(seg), &[0], tol, 1, |_, d| {
                    decided = Some(d)
                });
                let (first, last) = (c.points()[0], *c.points().last().unwrap());
                let (t0, t1) = seg.interval();
                let s = match decided.unwrap() {
                    Chords::One => SegmentSamples {
                        t: vec![t0, t1],
                        points: vec![first, last],
                        ..Default::default()
                    },
                    Chords::Two(m) => SegmentSamples {
                        t: vec![t0, 0.5 * (t0 + t1), t1],
                        points: vec![first, m, last],
                        ..Default::default()
                    },
                    Chords::Walk => continue,
                };
                // The same decision at every width.
                for w in widths(Level::new()) {
                    let mut wide = None;
                    one_or_two_chords_all(std::slice::from_ref(seg), &[0], tol, w, |_, d| {
                        wide = Some(d)
                    });
                    assert_eq!(wide, decided);
                }
                let dev = measured_deviation(seg, &s, 256);
                assert!(dev <= tol, "{seg:?}: {dev} > {tol}");
                // The ends are the end control points, the middle on the curve.
                assert_eq!(s.points[0], c.points()[0]);
                assert_eq!(*s.points.last().unwrap(), *c.points().last().unwrap());
                if s.points.len() == 3 {
                    let (t0, t1) = seg.interval();
                    let m = seg.eval(0.5 * (t0 + t1));
                    assert!((s.points[1] - m).length() <= 1e-9 * (1.0 + m.length()));
                    two += 1;
                } else {
                    one += 1;
                }
                // Never more chords than the walk.
                let walk = walked(
                    std::slice::from_ref(seg),
                    &FlattenOptions::tolerance(tol),
                    None,
                );
                assert!(s.points.len() <= walk.tessellation.segments[0].points.len());
            }
        }
        assert!(one > 100 && two > 100, "{one} single chords, {two} pairs");
        // Lines: their two control points, on any interval, at any size.
        for p in [[[0.0, 0.0], [3.0, 4.0]], [[1e300, -1e300], [-1e300, 1e300]]] {
            let seg = poly(&p);
            let f =
                flatten_cpu(std::slice::from_ref(&seg), &FlattenOptions::tolerance(0.1)).unwrap();
            let s = &f.tessellation.segments[0];
            assert_eq!(s.t, vec![0.0, 1.0]);
            assert_eq!(s.points, seg.control_points());
        }
    }

    #[test]
    fn scalar_and_widest_lanes_flatten_alike() {
        // Everything the f64 reference takes, plane curves among 3D, rational and high degrees.
        let mut segs = random_segments(&RandomSpec {
            count: 800,
            seed: 13,
            max_degree: 9,
            rational: 0.3,
            three_d: 0.3,
            ..Default::default()
        });
        segs.extend(plane_curves());
        let widest = FlattenOptions::tolerance(0.05);
        let scalar = widest.simd(SimdLanes::AtMost(1));
        assert_eq!(
            flatten_cpu(&segs, &widest).unwrap(),
            flatten_cpu(&segs, &scalar).unwrap()
        );
        // The first failing segment is reported, whichever driver takes it: a 3D cubic over
        // the cap before a plane one.
        let big = |z: f64| {
            Segment::Polynomial(
                BezierCurve::new_3d(&[
                    DVec3::ZERO,
                    DVec3::new(900.0, 900.0, z),
                    DVec3::new(1800.0, -900.0, z),
                    DVec3::new(2700.0, 0.0, 0.0),
                ])
                .unwrap(),
            )
        };
        let mut failing = vec![poly(&[[0.0, 0.0], [1.0, 1.0]]); 10];
        failing[6] = Segment::Polynomial(
            BezierCurve::new_2d(
                &big(0.0)
                    .control_points()
                    .iter()
                    .map(|p| p.truncate())
                    .collect::<Vec<_>>(),
            )
            .unwrap(),
        );
        failing[3] = big(5.0);
        let capped = FlattenOptions::tolerance(0.01).cap(8);
        for simd in [SimdLanes::Widest, SimdLanes::AtMost(1)] {
            let e = flatten_cpu(&failing, &capped.simd(simd))
                .unwrap_err()
                .to_string();
            assert!(e.contains("segment 3"), "{e}");
        }
        // Every plane curve's chords are the lone walk's, or fewer where one or two do.
        let all = flatten_cpu(&segs, &widest).unwrap();
        let lone = flatten_lanes(&segs, &widest, LANES).unwrap();
        for (i, (a, b)) in all
            .tessellation
            .segments
            .iter()
            .zip(&lone.tessellation.segments)
            .enumerate()
        {
            assert!(a.points.len() <= b.points.len(), "segment {i}");
            assert!(measured_deviation(&segs[i], a, 16) <= 0.05, "segment {i}");
        }
    }
}
