//! Exact-area coverage: the CPU rasterizer's anti-aliasing. Each line adds, to every pixel
//! (cell) it crosses, its signed height there and the part of the cell to its right; a prefix
//! sum along each row then gives every pixel the signed area of the shape inside it (the
//! accumulation scheme of the font rasterizers: libart, `FreeType`'s "gray" raster, `font-rs`).
//!
//! For a piece of line inside cell c with signed height d (+ downwards) and mean x m (so
//! m − c ∈ [0, 1]), the area of the cell right of it is d·(1 − (m − c)), and every cell further
//! right in the row is crossed over its full width: d. Storing d·(1 − (m − c)) at c and
//! d·(m − c) at c + 1 makes the row's prefix sum exactly Σ (signed area inside the cell) — the
//! winding number integrated over the pixel — for any set of lines. Non-zero coverage is then
//! min(|a|, 1) and even-odd folds |a| into [0, 1] (|a| mod 2, mirrored above 1); both are exact
//! where no two opposite windings share a pixel, and that is the standard rule (`FreeType`, Skia's
//! analytic AA, tiny-skia).

use super::FillRule;
use glam::DVec2;

/// Accumulation cells for a window of `width` × `rows` pixels, in window coordinates (x and y
/// from the window's top left corner, in pixels).
pub(crate) struct Accumulator {
    width: usize,
    rows: usize,
    /// Row by row, `width + 2` cells each (a line at the right edge writes one cell beyond).
    cells: Vec<f32>,
    /// Per row, the cells written since it was last taken (with repeats): a row's work is
    /// proportional to what its lines cross, not to the window's width.
    touched: Vec<Vec<u32>>,
}

impl Accumulator {
    /// Cells for `width` × `rows` pixels, all zero.
    pub(crate) fn new(width: usize, rows: usize) -> Self {
        Accumulator {
            width,
            rows,
            cells: vec![0.0; (width + 2) * rows],
            touched: vec![Vec::new(); rows],
        }
    }

    /// The same cells, reused for a window of `width` × `rows` pixels (grown as needed). Every
    /// cell is zero again once each row that lines touched has been taken, so the layout may
    /// change freely between windows.
    pub(crate) fn reshape(&mut self, width: usize, rows: usize) {
        debug_assert!(self.touched.iter().all(Vec::is_empty), "rows left untaken");
        self.width = width;
        self.rows = rows;
        let n = (width + 2) * rows;
        if self.cells.len() < n {
            self.cells.resize(n, 0.0);
        }
        if self.touched.len() < rows {
            self.touched.resize(rows, Vec::new());
        }
    }

    /// Add the line from `a` to `b` (window coordinates; anything above, below or right of the
    /// window is left out, anything left of it counts as if on its left edge, so the window's
    /// pixels see the winding of everything left of them).
    pub(crate) fn line(&mut self, a: DVec2, b: DVec2) {
        if a.y == b.y || !(a.is_finite() && b.is_finite()) {
            return;
        }
        let (dir, top, bottom) = if a.y < b.y { (1.0, a, b) } else { (-1.0, b, a) };
        let y0 = top.y.max(0.0);
        let y1 = bottom.y.min(self.rows as f64);
        if y0 >= y1 {
            return;
        }
        let dxdy = (bottom.x - top.x) / (bottom.y - top.y);
        let x_at = |y: f64| top.x + (y - top.y) * dxdy;
        // y0 ≥ 0 and lo ≥ 0 below: truncation is the floor (and needs no library call).
        let (first, last) = (y0 as usize, (y1.ceil() as usize).min(self.rows));
        let mut ya = y0;
        let mut xa = x_at(ya);
        for row in first..last {
            let yb = y1.min((row + 1) as f64);
            let xb = if yb == bottom.y { bottom.x } else { x_at(yb) };
            self.span(row, xa, xb, ((yb - ya) * dir) as f32);
            ya = yb;
            xa = xb;
        }
    }

    /// A piece of line within one row, from x = `xa` to `xb`, of signed height `d`.
    fn span(&mut self, row: usize, xa: f64, xb: f64, d: f32) {
        let w = self.width as f64;
        let (l, r) = if xa <= xb { (xa, xb) } else { (xb, xa) };
        if l >= w {
            return;
        }
        let touched = &mut self.touched[row];
        let cells = &mut self.cells[row * (self.width + 2)..(row + 1) * (self.width + 2)];
        if r <= 0.0 {
            cells[0] += d;
            touched.push(0);
            return;
        }
        // The parts left of the window (on its left edge) and right of it (unseen).
        let (mut lo, mut hi, mut d) = (l, r, d);
        if l < 0.0 || r > w {
            let run = r - l;
            if l < 0.0 {
                let left = (d as f64 * (-l / run)) as f32;
                cells[0] += left;
                touched.push(0);
                lo = 0.0;
            }
            hi = r.min(w);
            d = (d as f64 * ((hi - lo) / run)) as f32;
        }
        let c0 = (lo as usize) as f64;
        if hi <= c0 + 1.0 {
            let c = (c0 as usize).min(self.width);
            let m = (0.5 * (lo + hi) - c0) as f32;
            cells[c] += d * (1.0 - m);
            cells[c + 1] += d * m;
            touched.extend([c as u32, c as u32 + 1]);
            return;
        }
        // Across several cells: each takes its share of the height by its share of the run.
        let per = d as f64 / (hi - lo);
        let mut u0 = lo;
        let mut c = c0 as usize;
        while u0 < hi {
            let u1 = ((c + 1) as f64).min(hi);
            let dp = (per * (u1 - u0)) as f32;
            let m = (0.5 * (u0 + u1) - c as f64) as f32;
            cells[c] += dp * (1.0 - m);
            cells[c + 1] += dp * m;
            touched.push(c as u32);
            u0 = u1;
            c += 1;
        }
        touched.push(c as u32);
    }

    /// Row `row`'s coverage by `rule` as runs: `emit(x0, x1, coverage)` for each run of pixels
    /// `x0..x1` of one coverage in [0, 1], left to right (runs of zero coverage included, pixels
    /// the row's lines leave alone left out), and its cells reset to zero for the next band.
    /// Where no line ends inside a pixel its cell is zero and the coverage that of the pixel
    /// before, so the interior of a shape is one run; past the last cell a line touched the
    /// winding stays, to the window's right edge when it is not zero.
    pub(crate) fn take_row(
        &mut self,
        row: usize,
        rule: FillRule,
        mut emit: impl FnMut(usize, usize, f32),
    ) {
        let touched = &mut self.touched[row];
        if touched.is_empty() {
            return;
        }
        touched.sort_unstable();
        touched.dedup();
        let stride = self.width + 2;
        let cells = &mut self.cells[row * stride..(row + 1) * stride];
        let map = |a: f32| match rule {
            FillRule::NonZero => a.abs().min(1.0),
            FillRule::EvenOdd => {
                // |a| mod 2, mirrored above 1 (a ≥ 0, so truncation is the floor).
                let a = a.abs();
                let m = a - 2.0 * ((0.5 * a) as u32 as f32);
                if m > 1.0 {
                    2.0 - m
                } else {
                    m
                }
            }
        };
        let mut sum = 0f32;
        let mut run = (touched[0] as usize, 0f32);
        for &x in touched.iter() {
            let x = x as usize;
            let c = std::mem::take(&mut cells[x]);
            if x >= self.width {
                // Beyond the last pixel (a line on the right edge): nothing to paint.
                continue;
            }
            sum += c;
            if x > run.0 {
                emit(run.0, x, run.1);
            }
            run = (x, map(sum));
        }
        touched.clear();
        // Past the last cell the winding stays: zero for a shape inside the window, else
        // whatever reaches past its right edge.
        let tail = if sum.abs() > 1e-4 {
            self.width
        } else {
            (run.0 + 1).min(self.width)
        };
        if tail > run.0 {
            emit(run.0, tail, run.1);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The coverage of a closed polygon over a `w` × `h` window.
    fn cover(points: &[DVec2], w: usize, h: usize, rule: FillRule) -> Vec<Vec<f32>> {
        let mut acc = Accumulator::new(w, h);
        for i in 0..points.len() {
            acc.line(points[i], points[(i + 1) % points.len()]);
        }
        (0..h)
            .map(|y| {
                let mut row = vec![0.0; w];
                acc.take_row(y, rule, |a, b, v| row[a..b].iter_mut().for_each(|o| *o = v));
                row
            })
            .collect()
    }

    fn total(rows: &[Vec<f32>]) -> f64 {
        rows.iter().flatten().map(|&v| f64::from(v)).sum()
    }

    #[test]
    fn a_rectangle_with_fractional_edges_covers_its_exact_area_per_pixel() {
        let r = [
            DVec2::new(1.25, 0.5),
            DVec2::new(3.75, 0.5),
            DVec2::new(3.75, 2.0),
            DVec2::new(1.25, 2.0),
        ];
        for pts in [r.to_vec(), r.iter().rev().copied().collect()] {
            let rows = cover(&pts, 5, 3, FillRule::NonZero);
            let want = [
                [0.0, 0.375, 0.5, 0.375, 0.0],
                [0.0, 0.75, 1.0, 0.75, 0.0],
                [0.0; 5],
            ];
            for (y, row) in rows.iter().enumerate() {
                for (x, &v) in row.iter().enumerate() {
                    assert!(
                        (v - want[y][x]).abs() < 1e-6,
                        "({x}, {y}): {v}, want {}",
                        want[y][x]
                    );
                }
            }
        }
    }

    #[test]
    fn a_triangle_and_a_circle_cover_their_areas() {
        // A triangle crossing many cells at several slopes: the sum is its area (shoelace).
        let t = [
            DVec2::new(0.3, 0.2),
            DVec2::new(9.7, 3.1),
            DVec2::new(4.4, 7.9),
        ];
        let area = 0.5
            * ((t[1].x - t[0].x) * (t[2].y - t[0].y) - (t[2].x - t[0].x) * (t[1].y - t[0].y)).abs();
        let got = total(&cover(&t, 10, 8, FillRule::NonZero));
        assert!((got - area).abs() < 1e-4, "{got} vs {area}");
        // A 512-gon of radius 6.3: the polygon's area, and each pixel within [0, 1].
        let n = 512;
        let c = DVec2::new(7.1, 6.6);
        let poly: Vec<DVec2> = (0..n)
            .map(|i| {
                let a = std::f64::consts::TAU * i as f64 / n as f64;
                c + 6.3 * DVec2::new(a.cos(), a.sin())
            })
            .collect();
        let want = 0.5 * n as f64 * 6.3 * 6.3 * (std::f64::consts::TAU / n as f64).sin();
        let rows = cover(&poly, 15, 14, FillRule::EvenOdd);
        assert!(
            (total(&rows) - want).abs() < 1e-3,
            "{} vs {want}",
            total(&rows)
        );
        assert!(rows
            .iter()
            .flatten()
            .all(|&v| (0.0..=1.0 + 1e-6).contains(&v)));
    }

    #[test]
    fn parts_left_of_the_window_count_and_parts_right_of_it_do_not() {
        // A square from x = −3 to 2.5 seen through a window from x = 0: pixels 0 and 1 full,
        // pixel 2 half.
        let sq = [
            DVec2::new(-3.0, 0.0),
            DVec2::new(2.5, 0.0),
            DVec2::new(2.5, 1.0),
            DVec2::new(-3.0, 1.0),
        ];
        let rows = cover(&sq, 4, 1, FillRule::NonZero);
        assert_eq!(rows[0], vec![1.0, 1.0, 0.5, 0.0]);
        // A slanted edge entering from the left: the diamond's area within the window.
        let tri = [
            DVec2::new(-2.0, 0.0),
            DVec2::new(2.0, 1.0),
            DVec2::new(-2.0, 1.0),
        ];
        let rows = cover(&tri, 3, 1, FillRule::NonZero);
        // x ∈ [0, 2]: the part below the line y = (x + 2)/4 is 1 − (x + 2)/4.
        let want = [1.0 - 2.5 / 4.0, 1.0 - 3.5 / 4.0, 0.0];
        for (v, w) in rows[0].iter().zip(want) {
            assert!(
                (f64::from(*v) - w).abs() < 1e-6,
                "{:?} vs {want:?}",
                rows[0]
            );
        }
        // Entirely right of the window: nothing.
        let far = [
            DVec2::new(5.0, 0.0),
            DVec2::new(7.0, 0.0),
            DVec2::new(6.0, 1.0),
        ];
        assert_eq!(cover(&far, 3, 1, FillRule::NonZero)[0], vec![0.0; 3]);
    }

    #[test]
    fn overlapping_squares_follow_each_rule() {
        let square = |x: f64| {
            vec![
                DVec2::new(x, 0.0),
                DVec2::new(x + 2.0, 0.0),
                DVec2::new(x + 2.0, 1.0),
                DVec2::new(x, 1.0),
            ]
        };
        let mut acc = Accumulator::new(4, 1);
        for s in [square(0.0), square(1.0)] {
            for i in 0..4 {
                acc.line(s[i], s[(i + 1) % 4]);
            }
        }
        let mut row = vec![0.0; 4];
        let mut again = Accumulator::new(4, 1);
        std::mem::swap(&mut again, &mut acc);
        again.take_row(0, FillRule::NonZero, |a, b, v| row[a..b].fill(v));
        assert_eq!(row, vec![1.0, 1.0, 1.0, 0.0]);
        for s in [square(0.0), square(1.0)] {
            for i in 0..4 {
                again.line(s[i], s[(i + 1) % 4]);
            }
        }
        again.take_row(0, FillRule::EvenOdd, |a, b, v| row[a..b].fill(v));
        assert_eq!(row, vec![1.0, 0.0, 1.0, 0.0]);
    }
}
