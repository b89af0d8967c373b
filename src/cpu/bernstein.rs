//! Algorithms on Bernstein coefficient arrays over the unit parameter u ∈ [0, 1].
//!
//! Everything here is generic over [`Coord`]: `f64` (one polynomial), `DVec2`/`DVec3` (polynomial
//! curves) and `DVec4` (homogeneous rational curves, textbook §2.9). Curve types map their own
//! parameter t ∈ [t0, t1] to u = (t − t0)/(t1 − t0) (textbook §2.2, eq. 2.3) and call these.

use glam::{DVec2, DVec3, DVec4};
use std::ops::{Add, Mul, Sub};

/// A coefficient type of a Bernstein polynomial: a vector space over f64.
pub trait Coord:
    Copy + Default + Add<Output = Self> + Sub<Output = Self> + Mul<f64, Output = Self>
{
    /// Euclidean length (absolute value for scalars).
    fn norm(self) -> f64;
}

impl Coord for f64 {
    fn norm(self) -> f64 {
        self.abs()
    }
}
impl Coord for DVec2 {
    fn norm(self) -> f64 {
        self.length()
    }
}
impl Coord for DVec3 {
    fn norm(self) -> f64 {
        self.length()
    }
}
impl Coord for DVec4 {
    fn norm(self) -> f64 {
        self.length()
    }
}

/// Binomial coefficient C(n, k) in f64; exact for n ≤ 62.
pub fn binomial(n: usize, k: usize) -> f64 {
    if k > n {
        return 0.0;
    }
    let k = k.min(n - k);
    let mut c = 1.0f64;
    for i in 0..k {
        // Multiply before dividing: every intermediate c·(n−i)/(i+1) is an integer.
        c = c * (n - i) as f64 / (i + 1) as f64;
    }
    c.round()
}

/// Bernstein basis polynomial Bᵢⁿ(u) = C(n, i)(1 − u)ⁿ⁻ⁱ uⁱ (textbook §2.1).
pub fn basis(n: usize, i: usize, u: f64) -> f64 {
    if i > n {
        return 0.0;
    }
    binomial(n, i) * (1.0 - u).powi((n - i) as i32) * u.powi(i as i32)
}

/// de Casteljau evaluation (textbook §2.3, eq. 2.4): Pᵢʲ = (1 − u)Pᵢʲ⁻¹ + u Pᵢ₊₁ʲ⁻¹, result P₀ⁿ.
///
/// Numerically stable for u ∈ [0, 1]; also defined (as extrapolation) outside it.
pub fn de_casteljau<V: Coord>(p: &[V], u: f64) -> V {
    let mut work: Vec<V> = p.to_vec();
    let n = work.len();
    for j in 1..n {
        for i in 0..n - j {
            work[i] = work[i] * (1.0 - u) + work[i + 1] * u;
        }
    }
    work.first().copied().unwrap_or_default()
}

/// de Casteljau subdivision at u (textbook §2.3, Fig. 2.6 and 2.8): returns the control polygons
/// (P₀⁰, P₀¹, …, P₀ⁿ) and (P₀ⁿ, P₁ⁿ⁻¹, …, Pₙ⁰). Works for any real u; for u ∉ [0, 1] the first
/// polygon describes the extended curve over [0, u].
pub fn split<V: Coord>(p: &[V], u: f64) -> (Vec<V>, Vec<V>) {
    let n = p.len();
    let mut work = p.to_vec();
    let mut left = Vec::with_capacity(n);
    let mut right = vec![V::default(); n];
    for j in 0..n {
        left.push(work[0]);
        right[n - 1 - j] = work[n - 1 - j];
        for i in 0..n - 1 - j {
            work[i] = work[i] * (1.0 - u) + work[i + 1] * u;
        }
    }
    (left, right)
}

/// Blossom (polar form) b(u₁, …, uₙ): de Casteljau with a different parameter at each level.
pub fn blossom<V: Coord>(p: &[V], us: &[f64]) -> V {
    let mut work = p.to_vec();
    let n = work.len();
    for j in 1..n {
        let u = us[j - 1];
        for i in 0..n - j {
            work[i] = work[i] * (1.0 - u) + work[i + 1] * u;
        }
    }
    work.first().copied().unwrap_or_default()
}

/// Control points of the same polynomial over [a, b] (any reals, a ≠ b; a > b reverses it):
/// Qᵢ = b(a, …, a, b, …, b) with n − i arguments a and i arguments b (blossoming).
pub fn subsegment<V: Coord>(p: &[V], a: f64, b: f64) -> Vec<V> {
    if (0.0..=1.0).contains(&a) && (0.0..=1.0).contains(&b) && a < b {
        // Two de Casteljau splits, O(n²); divide by whichever of b and 1 − a is at least ½.
        return if a + b >= 1.0 {
            let (left, _) = split(p, b);
            split(&left, a / b).1
        } else {
            let (_, right) = split(p, a);
            split(&right, (b - a) / (1.0 - a)).0
        };
    }
    let n = p.len().saturating_sub(1);
    (0..=n)
        .map(|i| {
            let us: Vec<f64> = (0..n).map(|k| if k < n - i { a } else { b }).collect();
            blossom(p, &us)
        })
        .collect()
}

/// Horner evaluation in the numerically sound nested form for the Bernstein basis:
/// for u ≤ ½, B(u) = (1 − u)ⁿ Σ C(n,i) Pᵢ sⁱ with s = u/(1 − u), summed by Horner's rule;
/// for u > ½ the mirrored form uⁿ Σ C(n,i) Pᵢ sⁿ⁻ⁱ with s = (1 − u)/u. |s| ≤ 1 on [0, 1], so
/// no power of a large number is formed (textbook §2.3 mentions Horner's algorithm).
pub fn horner<V: Coord>(p: &[V], u: f64) -> V {
    let n = p.len().saturating_sub(1);
    if p.is_empty() {
        return V::default();
    }
    if u <= 0.5 {
        let s = u / (1.0 - u);
        let mut acc = p[n] * binomial(n, n);
        for i in (0..n).rev() {
            acc = acc * s + p[i] * binomial(n, i);
        }
        acc * (1.0 - u).powi(n as i32)
    } else {
        let s = (1.0 - u) / u;
        let mut acc = p[0] * binomial(n, 0);
        for (i, pi) in p.iter().enumerate().skip(1) {
            acc = acc * s + *pi * binomial(n, i);
        }
        acc * u.powi(n as i32)
    }
}

/// k!·S(m, k) for m, k ≤ 31 (S: Stirling numbers of the second kind), by
/// T(m, k) = k·(T(m − 1, k) + T(m − 1, k − 1)): the k-th forward difference at 0, step 1, of vᵐ.
pub fn stirling_table() -> [[f64; 32]; 32] {
    let mut t = [[0.0; 32]; 32];
    t[0][0] = 1.0;
    for m in 1..32 {
        for k in 1..=m {
            t[m][k] = k as f64 * (t[m - 1][k] + t[m - 1][k - 1]);
        }
    }
    t
}

/// Forward differences Δᵏf(u₀), k = 0..=kmax, with step h, without differencing nearby values:
/// from one de Casteljau triangle at u₀ take the polygon E of f over [u₀, 1] (σ = h/(1 − u₀)) or,
/// for u₀ ≥ ½, the reversed polygon over [0, u₀] (σ = −h/u₀); g(v) = f(u₀ + vh) has the Taylor
/// coefficients aₘ = C(n,m)·σᵐ·ΔᵐE₀, and Δᵏg(0) = Σₘ aₘ·k!·S(m,k).
pub fn initial_differences<V: Coord>(p: &[V], u0: f64, h: f64, kmax: usize) -> Vec<V> {
    let n = p.len().saturating_sub(1);
    let (mut e, sigma) = if u0 < 0.5 {
        (split(p, u0).1, h / (1.0 - u0))
    } else {
        let mut l = split(p, u0).0;
        l.reverse();
        (l, -h / u0)
    };
    let mut a = Vec::with_capacity(n + 1);
    for m in 0..=n {
        a.push(e[0] * (binomial(n, m) * sigma.powi(m as i32)));
        for i in 0..n - m {
            e[i] = e[i + 1] - e[i];
        }
    }
    let table = stirling_table();
    (0..=kmax.min(n))
        .map(|k| (k..=n).fold(V::default(), |acc, m| acc + a[m] * table[m][k]))
        .collect()
}

/// Forward differencing at `steps` uniform steps over [0, 1] with one anchor (classic): the
/// `steps + 1` values f(i/steps). See [`forward_differences_chunked`].
pub fn forward_differences<V: Coord>(p: &[V], steps: usize) -> Vec<V> {
    forward_differences_chunked(p, steps, usize::MAX)
}

/// Forward differencing re-anchored every `chunk` steps: at each anchor the differences come
/// from [`initial_differences`], then each step adds Δᵏ⁺¹ into Δᵏ. With fewer steps than the
/// degree every value is evaluated directly (forward differencing gains nothing there).
pub fn forward_differences_chunked<V: Coord>(p: &[V], steps: usize, chunk: usize) -> Vec<V> {
    let steps = steps.max(1);
    let chunk = chunk.max(1);
    let h = 1.0 / steps as f64;
    let n = p.len().saturating_sub(1);
    if steps < n {
        return (0..=steps).map(|i| de_casteljau(p, i as f64 * h)).collect();
    }
    let mut out = Vec::with_capacity(steps + 1);
    let mut anchor = 0;
    while anchor <= steps {
        let walk = (chunk - 1).min(steps - anchor);
        let mut d = initial_differences(p, anchor as f64 * h, h, walk);
        for _ in 0..=walk {
            out.push(d[0]);
            for k in 0..d.len() - 1 {
                d[k] = d[k] + d[k + 1];
            }
        }
        anchor += chunk;
    }
    out
}

/// A bound on the error of [`forward_differences_chunked`] relative to the largest homogeneous
/// control-point magnitude M, for unit roundoff `eps` (f64: 2⁻⁵³, f32: 2⁻²⁴):
/// the triangle and differencing leave Δᵐ E₀ within 2ᵐ(n + 1)·ε·M, |σ| ≤ 2h, so Δᵏ is within
/// eₖ = (n + 1)·ε·M·Σₘ C(n,m)(4h)ᵐ·k!S(m,k), and after j ≤ w steps the value within Σₖ C(w,k)·eₖ;
/// plus w·ε·M for the rounding of the walk's additions; a factor 4 covers the sums' rounding.
pub fn forward_error_bound(degree: usize, steps: usize, chunk: usize, eps: f64) -> f64 {
    let steps = steps.max(1);
    if steps < degree {
        return 4.0 * (degree as f64 + 1.0) * eps;
    }
    let h = 1.0 / steps as f64;
    let w = (chunk.max(1) - 1).min(steps);
    let table = stirling_table();
    let mut total = 0.0;
    for k in 0..=degree.min(w) {
        let ek: f64 = table
            .iter()
            .enumerate()
            .take(degree + 1)
            .skip(k)
            .map(|(m, row)| binomial(degree, m) * (4.0 * h).powi(m as i32) * row[k])
            .sum();
        total += binomial(w, k) * ek;
    }
    // Each of the w steps rounds its additions: a term w.
    4.0 * (degree as f64 + 1.0) * eps * (total + w as f64)
}

/// Degree elevation by one (textbook §2.4, eq. 2.8): Pᵢ* = αᵢPᵢ₋₁ + (1 − αᵢ)Pᵢ, αᵢ = i/(n + 1).
pub fn elevate<V: Coord>(p: &[V]) -> Vec<V> {
    let n = p.len().saturating_sub(1);
    let m = n + 1;
    (0..=m)
        .map(|i| {
            let a = i as f64 / m as f64;
            let prev = if i > 0 { p[i - 1] * a } else { V::default() };
            let cur = if i <= n {
                p[i] * (1.0 - a)
            } else {
                V::default()
            };
            prev + cur
        })
        .collect()
}

/// Hodograph with respect to u (textbook §2.7): Dᵢ = n(Pᵢ₊₁ − Pᵢ), degree n − 1.
/// A constant (degree 0) yields the single zero coefficient.
pub fn hodograph<V: Coord>(p: &[V]) -> Vec<V> {
    let n = p.len().saturating_sub(1);
    if n == 0 {
        return vec![V::default()];
    }
    p.windows(2).map(|w| (w[1] - w[0]) * n as f64).collect()
}

/// k-th derivative with respect to u at u, by k hodographs then de Casteljau.
pub fn derivative_at<V: Coord>(p: &[V], u: f64, k: usize) -> V {
    let mut c = p.to_vec();
    for _ in 0..k {
        if c.len() <= 1 {
            return V::default();
        }
        c = hodograph(&c);
    }
    de_casteljau(&c, u)
}

/// Antiderivative in Bernstein form (textbook §2.15, eqs. 2.18–2.19): q₀ = 0,
/// qᵢ = (Σⱼ₌₀ⁱ⁻¹ pⱼ)/(n + 1), degree n + 1, with q′ = p on the unit interval.
pub fn antiderivative<V: Coord>(p: &[V]) -> Vec<V> {
    let n = p.len().saturating_sub(1);
    let mut q = Vec::with_capacity(n + 2);
    let mut acc = V::default();
    q.push(acc);
    for pj in p {
        acc = acc + *pj;
        q.push(acc * (1.0 / (n + 1) as f64));
    }
    q
}

/// Product of two scalar Bernstein polynomials of degrees p and q, in degree p + q:
/// cₖ = Σ_{i+j=k} C(p,i)C(q,j)/C(p+q,k) aᵢbⱼ.
pub fn multiply(a: &[f64], b: &[f64]) -> Vec<f64> {
    let p = a.len() - 1;
    let q = b.len() - 1;
    let mut c = vec![0.0; p + q + 1];
    for (i, ai) in a.iter().enumerate() {
        for (j, bj) in b.iter().enumerate() {
            c[i + j] += binomial(p, i) * binomial(q, j) / binomial(p + q, i + j) * ai * bj;
        }
    }
    c
}

/// Number of sign changes in a coefficient sequence, zeros skipped.
fn sign_changes(c: &[f64]) -> usize {
    let mut last = 0.0f64;
    let mut count = 0;
    for &x in c {
        if x != 0.0 {
            if last != 0.0 && (x > 0.0) != (last > 0.0) {
                count += 1;
            }
            last = x;
        }
    }
    count
}

/// Real roots on [0, 1] of a scalar Bernstein polynomial, ascending, each to about 1e-14.
///
/// Root isolation by the variation-diminishing property (no sign change in the coefficients ⇒ no
/// root; exactly one ⇒ exactly one root, refined by bisection), with de Casteljau subdivision
/// otherwise. Roots of even multiplicity are found where the subdivision reaches `1e-10`.
/// An identically zero polynomial has no isolated roots and yields none.
pub fn roots(c: &[f64]) -> Vec<f64> {
    let scale = c.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let mut out = Vec::new();
    if scale == 0.0 || c.len() < 2 {
        return out;
    }
    let normalized: Vec<f64> = c.iter().map(|x| x / scale).collect();
    isolate(&normalized, 0.0, 1.0, 0, &mut out);
    out.sort_by(f64::total_cmp);
    out.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
    out
}

fn isolate(c: &[f64], lo: f64, hi: f64, depth: usize, out: &mut Vec<f64>) {
    let n = c.len() - 1;
    if c[0] == 0.0 {
        out.push(lo);
    }
    let changes = sign_changes(c);
    if changes == 0 {
        // A touching (even) root gives no sign change: detect a near-zero minimum on small intervals.
        if depth > 30 && c.iter().all(|x| x.abs() < 1e-12) {
            out.push(0.5 * (lo + hi));
        } else if c.iter().fold(f64::INFINITY, |m, x| m.min(x.abs())) < 1e-9 && depth < 34 {
            let (l, r) = split(c, 0.5);
            let mid = 0.5 * (lo + hi);
            isolate(&l, lo, mid, depth + 1, out);
            isolate(&r, mid, hi, depth + 1, out);
        }
        return;
    }
    if changes == 1 && c[0] != 0.0 && c[n] != 0.0 && (c[0] > 0.0) != (c[n] > 0.0) {
        // Exactly one root in (lo, hi): bisection on the local polynomial.
        let (mut a, mut b) = (0.0f64, 1.0f64);
        let fa_pos = c[0] > 0.0;
        for _ in 0..60 {
            let m = 0.5 * (a + b);
            let fm = de_casteljau(c, m);
            if fm == 0.0 {
                a = m;
                b = m;
                break;
            }
            if (fm > 0.0) == fa_pos {
                a = m;
            } else {
                b = m;
            }
        }
        out.push(lo + (hi - lo) * 0.5 * (a + b));
        return;
    }
    if depth >= 60 || hi - lo < 1e-15 {
        out.push(0.5 * (lo + hi));
        return;
    }
    let (l, r) = split(c, 0.5);
    let mid = 0.5 * (lo + hi);
    isolate(&l, lo, mid, depth + 1, out);
    isolate(&r, mid, hi, depth + 1, out);
}

/// Convert power-basis coefficients a₀ + a₁u + … + aₙuⁿ to Bernstein coefficients of degree n:
/// bᵢ = Σ_{k≤i} C(i,k)/C(n,k) aₖ.
pub fn from_power(a: &[f64]) -> Vec<f64> {
    let n = a.len() - 1;
    (0..=n)
        .map(|i| {
            (0..=i)
                .map(|k| binomial(i, k) / binomial(n, k) * a[k])
                .sum()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn binomials_are_exact() {
        assert_eq!(binomial(31, 15), 300_540_195.0);
        assert_eq!(binomial(5, 2), 10.0);
        assert_eq!(binomial(3, 4), 0.0);
    }

    #[test]
    fn roots_of_a_product_of_linear_factors() {
        // (u − 0.2)(u − 0.7) = u² − 0.9u + 0.14
        let c = from_power(&[0.14, -0.9, 1.0]);
        let r = roots(&c);
        assert_eq!(r.len(), 2, "{r:?}");
        assert!(
            (r[0] - 0.2).abs() < 1e-12 && (r[1] - 0.7).abs() < 1e-12,
            "{r:?}"
        );
    }

    #[test]
    fn antiderivative_differentiates_back() {
        let p = [1.0, -2.0, 4.0, 0.5];
        let q = antiderivative(&p);
        let d = hodograph(&q);
        for (a, b) in d.iter().zip(p.iter()) {
            assert!((a - b).abs() < 1e-14);
        }
    }
}
