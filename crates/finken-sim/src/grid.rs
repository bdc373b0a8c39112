//! A uniform grid over the horizontal plane for spatial culling: items sorted by cell, so
//! that a query visits only the cells within its radius. Building sorts by (cell, index),
//! so queries visit items in the same order on every run; no hash map is involved.

/// Items (by index) bucketed into square cells.
#[derive(Debug, Clone, Default)]
pub struct Grid {
    cell: f32,
    entries: Vec<((i32, i32), u32)>,
}

impl Grid {
    /// A grid of `cell`-metre cells over the points `p` (x, y used).
    pub fn build(cell: f32, points: impl Iterator<Item = [f32; 3]>) -> Grid {
        let mut entries: Vec<((i32, i32), u32)> = points
            .enumerate()
            .map(|(i, p)| (Self::key_of(cell, p), i as u32))
            .collect();
        entries.sort_unstable();
        Grid { cell, entries }
    }

    fn key_of(cell: f32, p: [f32; 3]) -> (i32, i32) {
        let k = |v: f32| (v / cell).floor().clamp(-1.0e9, 1.0e9) as i32;
        (k(p[0]), k(p[1]))
    }

    /// Number of items.
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// Whether the grid is empty.
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// Calls `f` with every item in the cells that a disc of `radius` around `p` touches (a
    /// superset of the items within `radius`), cell by cell in key order.
    pub fn for_each_near(&self, p: [f32; 3], radius: f32, mut f: impl FnMut(u32)) {
        if self.entries.is_empty() {
            return;
        }
        let (cx, cy) = Self::key_of(self.cell, p);
        let r = (radius / self.cell).ceil() as i32;
        for x in cx.saturating_sub(r)..=cx.saturating_add(r) {
            let lo = (x, cy.saturating_sub(r));
            let hi = (x, cy.saturating_add(r));
            let start = self.entries.partition_point(|(k, _)| *k < lo);
            for (k, i) in &self.entries[start..] {
                if *k > hi {
                    break;
                }
                f(*i);
            }
        }
    }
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
}
