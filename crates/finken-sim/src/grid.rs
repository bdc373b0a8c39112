//! A uniform grid over the horizontal plane for spatial culling: items sorted by cell, so
//! that a query visits only the cells within its radius. Building sorts by (cell, index),
//! so queries visit items in the same order on every run; no hash map is involved. A dense
//! index of cell starts (when the items' extent is small enough) makes each cell a lookup.

/// Items (by index) bucketed into square cells.
#[derive(Debug, Clone, Default)]
pub struct Grid {
    cell: f32,
    entries: Vec<((i32, i32), u32)>,
    /// The cells over the items' extent, column-major from `origin`: `starts[c]` is where
    /// cell `c`'s items begin in `entries` (dense index; empty if the extent is too large).
    starts: Vec<u32>,
    origin: (i32, i32),
    dims: (i32, i32),
}

impl Grid {
    /// A grid of `cell`-metre cells over the points `p` (x, y used).
    pub fn build(cell: f32, points: impl Iterator<Item = [f32; 3]>) -> Grid {
        let keyed: Vec<((i32, i32), u32)> = points
            .enumerate()
            .map(|(i, p)| (Self::key_of(cell, p), i as u32))
            .collect();
        let mut g = Grid {
            cell,
            entries: Vec::new(),
            starts: Vec::new(),
            origin: (0, 0),
            dims: (0, 0),
        };
        let Some(((x0, y0), (nx, ny))) = Self::extent(&keyed) else {
            return g;
        };
        let n = keyed.len();
        if nx as i64 * ny as i64 > 4 * n as i64 + 4096 {
            // too sparse for a dense index of cells: sort, and find cells by bisection
            g.entries = keyed;
            g.entries.sort_unstable();
            return g;
        }
        // a counting sort by cell: items keep their order within a cell, so the result is
        // the sort by (cell, index)
        let cell_of = |(x, y): (i32, i32)| ((x - x0) * ny + (y - y0)) as usize;
        let mut starts = vec![0u32; (nx * ny) as usize + 1];
        for (k, _) in &keyed {
            starts[cell_of(*k) + 1] += 1;
        }
        for c in 1..starts.len() {
            starts[c] += starts[c - 1];
        }
        let mut next = starts.clone();
        let mut entries = vec![((0, 0), 0u32); n];
        for e in keyed {
            let slot = &mut next[cell_of(e.0)];
            entries[*slot as usize] = e;
            *slot += 1;
        }
        g.entries = entries;
        g.starts = starts;
        g.origin = (x0, y0);
        g.dims = (nx, ny);
        g
    }

    /// The lowest cell and the number of cells along x and y that the keys span (spans
    /// larger than an `i32` can hold are cut to a size that no dense index takes).
    fn extent(keyed: &[((i32, i32), u32)]) -> Option<((i32, i32), (i32, i32))> {
        let first = keyed.first()?;
        let (mut lo, mut hi) = (first.0, first.0);
        for ((x, y), _) in keyed {
            lo = (lo.0.min(*x), lo.1.min(*y));
            hi = (hi.0.max(*x), hi.1.max(*y));
        }
        let span = |a: i32, b: i32| (b as i64 - a as i64 + 1).min(i32::MAX as i64 / 2) as i32;
        Some((lo, (span(lo.0, hi.0), span(lo.1, hi.1))))
    }

    fn key_of(cell: f32, p: [f32; 3]) -> (i32, i32) {
        (cell_index(p[0], cell), cell_index(p[1], cell))
    }

    /// Number of items.
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// Whether the grid is empty.
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// The cell size, m.
    pub fn cell(&self) -> f32 {
        self.cell
    }

    /// The first and last column that hold items (empty: `(0, -1)`).
    pub fn x_span(&self) -> (i32, i32) {
        match (self.entries.first(), self.entries.last()) {
            (Some(a), Some(b)) => (a.0.0, b.0.0),
            _ => (0, -1),
        }
    }

    /// The item at position `k` of the grid's order (by cell, then index).
    pub fn item(&self, k: usize) -> u32 {
        self.entries[k].1
    }

    /// Positions in the grid's order of the items of column `x`, cells `y_lo..=y_hi`: they
    /// are contiguous, since items are sorted by (column, row).
    #[inline]
    pub fn column_range(&self, x: i32, y_lo: i32, y_hi: i32) -> core::ops::Range<usize> {
        if y_lo > y_hi || self.entries.is_empty() {
            return 0..0;
        }
        if !self.starts.is_empty() {
            let (x0, y0) = self.origin;
            let (nx, ny) = self.dims;
            if x < x0 || x >= x0 + nx {
                return 0..0;
            }
            let (lo, hi) = (y_lo.max(y0), y_hi.min(y0 + ny - 1));
            if lo > hi {
                return 0..0;
            }
            let base = ((x - x0) * ny) as usize;
            let a = self.starts[base + (lo - y0) as usize] as usize;
            let b = self.starts[base + (hi - y0) as usize + 1] as usize;
            return a..b;
        }
        let a = self.entries.partition_point(|(k, _)| *k < (x, y_lo));
        let b = self.entries.partition_point(|(k, _)| *k <= (x, y_hi));
        a..b.max(a)
    }

    /// Calls `f` with the items of column `x`, cells `y_lo..=y_hi`, in key order.
    #[inline]
    fn column(&self, x: i32, y_lo: i32, y_hi: i32, f: &mut impl FnMut(u32)) {
        for (_, i) in &self.entries[self.column_range(x, y_lo, y_hi)] {
            f(*i);
        }
    }

    /// Calls `f` with every item in the cells that a disc of `radius` around `p` touches (a
    /// superset of the items within `radius`; column by column, only the cells the disc
    /// reaches), cell by cell in key order.
    pub fn for_each_near(&self, p: [f32; 3], radius: f32, mut f: impl FnMut(u32)) {
        if self.entries.is_empty() {
            return;
        }
        let c = self.cell;
        let cell_of = |v: f32| cell_index(v, c);
        let radius = if radius.is_finite() {
            radius.max(0.0)
        } else {
            1.0e9
        };
        let (x_lo, x_hi) = (cell_of(p[0] - radius), cell_of(p[0] + radius));
        for x in x_lo..=x_hi {
            // the disc's extent in y over this column: its half-chord at the column's edge
            // nearest the centre
            let (cx0, cx1) = (x as f32 * c, (x + 1) as f32 * c);
            let dx = if p[0] < cx0 {
                cx0 - p[0]
            } else if p[0] > cx1 {
                p[0] - cx1
            } else {
                0.0
            };
            let half = (radius * radius - dx * dx).max(0.0).sqrt();
            self.column(x, cell_of(p[1] - half), cell_of(p[1] + half), &mut f);
        }
    }

    /// Calls `f` with every item in the cells that the segment from `a` to `b`, widened by
    /// `pad` on each side, touches (a superset of the items within `pad` of it), column by
    /// column from `a`'s end towards `b`'s and cell by cell in the segment's direction
    /// within a column, so that a ray meets near items first; each item once.
    ///
    /// `f` returns how far along the segment (in metres from `a`) items are still wanted,
    /// say the nearest hit so far; the walk stops at the first cell that the widened
    /// segment enters beyond that. Every item within `pad` of the part of the segment up to
    /// the distance `f` last returned is still visited (return infinity to visit them all).
    pub fn for_each_along(
        &self,
        a: [f32; 3],
        b: [f32; 3],
        pad: f32,
        mut f: impl FnMut(u32) -> f32,
    ) {
        if self.entries.is_empty() || !(a.iter().chain(&b).all(|v| v.is_finite())) {
            return;
        }
        let c = self.cell;
        let cell_of = |v: f32| cell_index(v, c);
        let pad = if pad.is_finite() { pad.max(0.0) } else { 1.0e9 };
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let length = (dx * dx + dy * dy + (b[2] - a[2]).powi(2)).sqrt();
        // Where the segment enters the band lo..=hi of one coordinate, as a distance from
        // `a`: a lower bound of where it enters any cell in that band (the walk stops
        // there). 1 mm early, far more than the rounding of these few operations; along a
        // coordinate the segment hardly moves in, never (no stop from that coordinate).
        let scale = |d: f32| if d.abs() > 1.0e-6 { length / d } else { 0.0 };
        let (sx, sy) = (scale(dx), scale(dy));
        let entry = |lo: f32, hi: f32, a: f32, s: f32| -> f32 {
            let edge = if s > 0.0 { lo } else { hi };
            ((edge - a) * s).clamp(0.0, length) - 1.0e-3
        };
        let mut limit = f32::INFINITY;
        let (x_lo, x_hi) = (a[0].min(b[0]) - pad, a[0].max(b[0]) + pad);
        let (first, last) = (cell_of(x_lo), cell_of(x_hi));
        let columns = (last - first + 1).max(0);
        for k in 0..columns {
            let x = if dx < 0.0 { last - k } else { first + k };
            // the part of the segment over this column, widened by pad
            if entry(x as f32 * c - pad, (x + 1) as f32 * c + pad, a[0], sx) > limit {
                return; // the columns beyond begin farther still
            }
            let (cx0, cx1) = ((x as f32 * c).max(x_lo), ((x + 1) as f32 * c).min(x_hi));
            let (y0, y1) = if dx.abs() < 1e-9 {
                (a[1].min(b[1]), a[1].max(b[1]))
            } else {
                let at = |xv: f32| {
                    let t = ((xv - a[0]) / dx).clamp(0.0, 1.0);
                    a[1] + (b[1] - a[1]) * t
                };
                let (p, q) = (at(cx0 - pad), at(cx1 + pad));
                (p.min(q), p.max(q))
            };
            let (r0, r1) = (cell_of(y0 - pad), cell_of(y1 + pad));
            let rows = (r1 - r0 + 1).max(0);
            for j in 0..rows {
                let y = if dy < 0.0 { r1 - j } else { r0 + j };
                let (ry0, ry1) = (y as f32 * c, (y + 1) as f32 * c);
                if entry(ry0 - pad, ry1 + pad, a[1], sy) > limit {
                    break; // the cells beyond in this column begin farther still
                }
                for (_, i) in &self.entries[self.column_range(x, y, y)] {
                    limit = limit.min(f(*i));
                }
            }
        }
    }
}

/// The index of the cell of `cell` metres that holds the coordinate `v`: `floor(v / cell)`,
/// clamped to +-1e9 (NaN gives 0). Without SSE4.1 `f32::floor` is a library call; this is
/// the same number from two conversions.
#[inline]
pub fn cell_index(v: f32, cell: f32) -> i32 {
    let t = (v / cell).clamp(-1.0e9, 1.0e9);
    // |t| <= 1e9 < 2^31, and every f32 of magnitude >= 2^23 is an integer, so the
    // truncation is exact where it matters and one below for negative non-integers
    let i = t as i32;
    i - ((i as f32) > t) as i32
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_every_point_within_the_radius() {
        let pts: Vec<[f32; 3]> = (0..400)
            .map(|i| {
                [
                    (i % 20) as f32 * 0.7 - 3.0,
                    (i / 20) as f32 * 0.9 - 2.0,
                    0.0,
                ]
            })
            .collect();
        let g = Grid::build(2.0, pts.iter().copied());
        for q in [[0.0, 0.0, 0.0], [5.3, 7.1, 0.0], [-3.5, 14.0, 0.0]] {
            let mut near = Vec::new();
            g.for_each_near(q, 3.0, |i| near.push(i));
            for (i, p) in pts.iter().enumerate() {
                let d = ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt();
                if d <= 3.0 {
                    assert!(near.contains(&(i as u32)), "missed {i} at {d}");
                }
            }
            assert!(near.len() < pts.len());
        }
    }

    #[test]
    fn finds_every_point_near_a_segment_once() {
        let pts: Vec<[f32; 3]> = (0..900)
            .map(|i| {
                [
                    (i % 30) as f32 * 0.5 - 5.0,
                    (i / 30) as f32 * 0.5 - 5.0,
                    0.0,
                ]
            })
            .collect();
        let g = Grid::build(2.0, pts.iter().copied());
        let segs = [
            ([0.0, 0.0, 0.0], [7.0, 3.0, 0.0]),
            ([6.0, -4.0, 0.0], [-3.0, 8.0, 0.0]),
            ([1.0, -5.0, 0.0], [1.0, 9.0, 0.0]),
            ([2.0, 2.0, 0.0], [2.0, 2.0, 0.0]),
        ];
        for (a, b) in segs {
            let mut seen = Vec::new();
            g.for_each_along(a, b, 0.4, |i| {
                seen.push(i);
                f32::INFINITY
            });
            let mut unique = seen.clone();
            unique.sort();
            unique.dedup();
            assert_eq!(unique.len(), seen.len(), "an item visited twice");
            for (i, p) in pts.iter().enumerate() {
                // distance from p to the segment
                let (vx, vy) = (b[0] - a[0], b[1] - a[1]);
                let l2 = vx * vx + vy * vy;
                let t = if l2 > 0.0 {
                    (((p[0] - a[0]) * vx + (p[1] - a[1]) * vy) / l2).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                let d = ((a[0] + vx * t - p[0]).powi(2) + (a[1] + vy * t - p[1]).powi(2)).sqrt();
                if d <= 0.4 {
                    assert!(
                        seen.contains(&(i as u32)),
                        "missed {i} at {d} from {a:?}-{b:?}"
                    );
                }
            }
            assert!(seen.len() < pts.len() / 2);
        }
    }
}

#[cfg(test)]
mod disc_tests {
    use super::*;

    #[test]
    fn every_point_within_the_radius_is_visited_anywhere() {
        let mut state = 12345u64;
        let mut rnd = || {
            state = finken_core::rng::splitmix64(state);
            (state >> 40) as f32 / (1u64 << 24) as f32
        };
        let pts: Vec<[f32; 3]> = (0..2000)
            .map(|_| [rnd() * 60.0, rnd() * 60.0, rnd()])
            .collect();
        for cell in [1.0f32, 4.0] {
            let g = Grid::build(cell, pts.iter().copied());
            for _ in 0..300 {
                let q = [rnd() * 70.0 - 5.0, rnd() * 70.0 - 5.0, 0.0];
                let r = rnd() * 16.0;
                let mut seen = vec![false; pts.len()];
                g.for_each_near(q, r, |i| seen[i as usize] = true);
                for (i, p) in pts.iter().enumerate() {
                    let d = ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt();
                    assert!(
                        d > r || seen[i],
                        "cell {cell}: missed {p:?} at {d} <= {r} from {q:?}"
                    );
                }
            }
        }
    }
}
