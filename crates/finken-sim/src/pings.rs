//! The pings in the air, indexed for the listening windows: a copy of the emission log
//! sorted by grid cell (so a query reads them in order from one array), and queries over
//! the part of a disc that a receiver can hear from.
//!
//! A foreign path longer than the "behind" reach (1.42 m with the defaults) is heard only if
//! it enters the receiving piston from the front (model section 1: a baffled piston's
//! directivity is at its -40 dB floor behind it; [`crate::channel::Reach`]). For a receiver
//! tilted by a little, the front is a half-plane of the floor plan, moved back by how much
//! the tilt lets a path that climbs or falls come in from the front. A window therefore
//! visits the cells of that half-disc and of the small disc around it, not the whole disc:
//! about half the pings. Every ping visited is still judged by the exact path functions,
//! so the result is the same as visiting all of them; the tests check that.

use crate::channel::Emission;
use crate::grid::Grid;

/// Added to every bound of a query region, m: the regions are computed differently from the
/// exact tests (in a reflected frame, at cell edges), so they keep a margin against rounding.
const MARGIN: f32 = 0.01;

/// The recent emissions of all copters, sorted by cell.
#[derive(Debug, Clone, Default)]
pub struct PingIndex {
    grid: Grid,
    sorted: Vec<Emission>,
    /// What the time test reads of each emission, in the same order, packed (a window
    /// visits hundreds and keeps a few): x, y, and the firing time as a distance sound
    /// travels, `(t - epoch) c`, m.
    hot: Vec<[f32; 3]>,
    epoch_us: f64,
    speed: f64,
    z_range: (f32, f32),
}

/// When a listening window hears, for [`PingIndex::for_each_heard`]: the ping at `t_us`
/// opens it, it hears arrivals from `blank_us` to `horizon_us` after that (the horizon may
/// come closer as the search finds earlier arrivals), and a path's height difference is at
/// most `dz`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hearing {
    /// The window's ping, world time, us.
    pub t_us: f64,
    /// The earliest arrival it hears, us after the ping.
    pub blank_us: f64,
    /// The latest arrival still of interest, us after the ping.
    pub horizon_us: f64,
    /// The largest height difference of any path searched, m.
    pub dz: f32,
}

/// A part of the floor plan to visit: the disc of `radius` around `centre`, cut to the
/// half-plane `normal . (p - centre) >= -offset`, plus the whole disc of `near` around the
/// centre. `normal` need not be a unit vector; a zero or non-finite one cuts nothing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Region {
    /// The centre, x and y, m.
    pub centre: [f32; 2],
    /// The radius of the disc, m.
    pub radius: f32,
    /// The half-plane's normal and offset.
    pub cut: ([f32; 2], f32),
    /// The radius around the centre that is visited whatever the cut, m.
    pub near: f32,
}

impl PingIndex {
    /// The index of `emissions`, in cells of `cell` metres, for sound at `speed` m/us
    /// (times are kept relative to `epoch_us`, which should be near the emissions' times).
    pub fn build<'a>(
        cell: f32,
        speed: f64,
        epoch_us: f64,
        emissions: impl Iterator<Item = &'a Emission> + Clone,
    ) -> Self {
        let grid = Grid::build(cell, emissions.clone().map(|e| e.pos));
        let all: Vec<&Emission> = emissions.collect();
        let sorted: Vec<Emission> = (0..grid.len())
            .map(|k| *all[grid.item(k) as usize])
            .collect();
        let z_range = sorted
            .iter()
            .fold((f32::INFINITY, f32::NEG_INFINITY), |r, e| {
                (r.0.min(e.pos[2]), r.1.max(e.pos[2]))
            });
        let hot = sorted
            .iter()
            .map(|e| [e.pos[0], e.pos[1], ((e.t_us - epoch_us) * speed) as f32])
            .collect();
        PingIndex {
            grid,
            sorted,
            hot,
            epoch_us,
            speed,
            z_range,
        }
    }

    /// Number of emissions.
    pub fn len(&self) -> usize {
        self.sorted.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.sorted.is_empty()
    }

    /// The lowest and highest emitter heights, m (infinite if there are none).
    pub fn z_range(&self) -> (f32, f32) {
        self.z_range
    }

    /// Calls `f` with every emission in the cells that `region` touches (a superset of the
    /// emissions inside it), each once: the region walk of [`PingIndex::for_each_heard`]
    /// without its time test, for the tests of the walk.
    #[cfg(test)]
    pub fn for_each_in(&self, region: &Region, mut f: impl FnMut(&Emission)) {
        self.for_each_run(region, |run| self.sorted[run].iter().for_each(&mut f));
    }

    /// Calls `f` with every emission in the cells that `region` touches whose sound can
    /// arrive in the window `when` (from its centre), each once; `f` returns the window's
    /// horizon from then on. The time test is necessary, not sufficient: a path of length L
    /// from a ping fired dt after the window's arrives at dt + L / c, which must lie between
    /// the blanking time and the horizon; L is at least the horizontal distance h and at
    /// most sqrt(h^2 + dz^2). It runs on packed copies of the positions and times, with
    /// 1 cm to spare against their rounding.
    pub fn for_each_heard(
        &self,
        region: &Region,
        when: &Hearing,
        mut f: impl FnMut(&Emission) -> f64,
    ) {
        let speed = self.speed;
        let at = ((when.t_us - self.epoch_us) * speed) as f32;
        // longest = (horizon - dt) c + 1 cm and shortest = (blank - dt) c - 1 cm, with
        // dt c = u - at: each is a constant of the window minus the emission's u
        let longest_of = |horizon_us: f64| (horizon_us * speed) as f32 + at + 0.01;
        let mut longest_k = longest_of(when.horizon_us);
        let shortest_k = (when.blank_us * speed) as f32 + at - 0.01;
        let [cx, cy] = region.centre;
        let dz2 = when.dz * when.dz;
        self.for_each_run(region, |run| {
            for k in run {
                let [x, y, u] = self.hot[k];
                let longest = longest_k - u;
                let (vx, vy) = (x - cx, y - cy);
                let h2 = vx * vx + vy * vy;
                if longest < 0.0 || h2 > longest * longest {
                    continue;
                }
                let shortest = shortest_k - u;
                if shortest > 0.0 && h2 + dz2 < shortest * shortest {
                    continue;
                }
                longest_k = longest_of(f(&self.sorted[k]));
            }
        });
    }

    /// Calls `f` with the ranges of positions in `sorted` of the cells that `region`
    /// touches, each cell once.
    fn for_each_run(&self, region: &Region, mut f: impl FnMut(core::ops::Range<usize>)) {
        if self.sorted.is_empty() {
            return;
        }
        let c = self.grid.cell();
        let cell_of = |v: f32| crate::grid::cell_index(v, c);
        let [px, py] = region.centre;
        let radius = sanitize(region.radius) + MARGIN;
        let near = sanitize(region.near) + MARGIN;
        let ([nx, ny], offset) = region.cut;
        let cut =
            (nx.is_finite() && ny.is_finite() && offset.is_finite() && (nx, ny) != (0.0, 0.0))
                .then(|| {
                    let len = (nx * nx + ny * ny).sqrt();
                    (nx, ny, offset + MARGIN * len)
                });
        if !(px.is_finite() && py.is_finite()) {
            return;
        }
        let (first, last) = self.grid.x_span();
        let (x_lo, x_hi) = (
            cell_of(px - radius.max(near)).max(first),
            cell_of(px + radius.max(near)).min(last),
        );
        for x in x_lo..=x_hi {
            let (cx0, cx1) = (x as f32 * c, (x + 1) as f32 * c);
            let dx = if px < cx0 {
                cx0 - px
            } else if px > cx1 {
                px - cx1
            } else {
                0.0
            };
            let (mut lo, mut hi) = if dx <= radius {
                let half = (radius * radius - dx * dx).max(0.0).sqrt();
                (py - half, py + half)
            } else {
                (0.0, -1.0) // the column is outside the disc
            };
            if let Some((nx, ny, o)) = cut {
                // nx (x - px) + ny (y - py) >= -o for some x of the column: with
                // g(x) = -o - nx (x - px), ny (y - py) >= min g over the column's edges
                let g = (-o - nx * (cx0 - px)).min(-o - nx * (cx1 - px));
                if ny > 0.0 {
                    lo = lo.max(py + g / ny);
                } else if ny < 0.0 {
                    hi = hi.min(py + g / ny);
                } else if g > 0.0 {
                    hi = lo - 1.0; // the whole column is behind
                }
            }
            let mut runs = [(0, -1), (0, -1)];
            if lo <= hi {
                runs[0] = (cell_of(lo), cell_of(hi));
            }
            if dx <= near {
                let h = (near * near - dx * dx).max(0.0).sqrt();
                let n = (cell_of(py - h), cell_of(py + h));
                if runs[0].0 > runs[0].1 {
                    runs[0] = n;
                } else if n.0 <= runs[0].1 + 1 && runs[0].0 <= n.1 + 1 {
                    runs[0] = (runs[0].0.min(n.0), runs[0].1.max(n.1));
                } else {
                    runs[1] = n;
                }
            }
            for (a, b) in runs {
                f(self.grid.column_range(x, a, b));
            }
        }
    }
}

fn sanitize(r: f32) -> f32 {
    if r.is_finite() { r.max(0.0) } else { 1.0e9 }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn emissions(n: usize, seed: u64) -> Vec<Emission> {
        let mut state = seed;
        let mut rnd = || {
            state = finken_core::rng::splitmix64(state);
            (state >> 40) as f32 / (1u64 << 24) as f32
        };
        (0..n)
            .map(|i| Emission {
                t_us: i as f64,
                copter: i as u32,
                sonar: 0,
                pos: [rnd() * 60.0, rnd() * 60.0, rnd() * 3.0],
                axis: [1.0, 0.0, 0.0],
                ka: 1.0,
            })
            .collect()
    }

    #[test]
    fn visits_every_emission_of_the_region_once() {
        let es = emissions(3000, 7);
        let mut state = 99u64;
        let mut rnd = || {
            state = finken_core::rng::splitmix64(state);
            (state >> 40) as f32 / (1u64 << 24) as f32
        };
        for cell in [1.0f32, 2.0, 4.0] {
            let idx = PingIndex::build(cell, 343.0e-6, 0.0, es.iter());
            assert_eq!(idx.len(), es.len());
            let mut total = 0usize;
            for k in 0..400 {
                let angle = rnd() * std::f32::consts::TAU;
                let n = if k % 7 == 0 {
                    [0.0, 1.0] // axis-aligned normals too
                } else if k % 11 == 0 {
                    [-2.0, 0.0]
                } else {
                    [angle.cos(), angle.sin()]
                };
                let region = Region {
                    centre: [rnd() * 70.0 - 5.0, rnd() * 70.0 - 5.0],
                    radius: rnd() * 16.0,
                    cut: (n, rnd() * 0.5),
                    near: rnd() * 2.0,
                };
                let mut seen = vec![0u8; es.len()];
                idx.for_each_in(&region, |e| seen[e.copter as usize] += 1);
                for (i, e) in es.iter().enumerate() {
                    let (vx, vy) = (e.pos[0] - region.centre[0], e.pos[1] - region.centre[1]);
                    let d = (vx * vx + vy * vy).sqrt();
                    let front = n[0] * vx + n[1] * vy >= -region.cut.1;
                    let inside = d <= region.near || (d <= region.radius && front);
                    assert!(seen[i] <= 1, "visited twice");
                    assert!(
                        !inside || seen[i] == 1,
                        "cell {cell}: missed {i} of {region:?}"
                    );
                }
                total += seen.iter().map(|&s| s as usize).sum::<usize>();
            }
            // and the cut saves work: a half-disc holds about half of a disc's emissions
            let mut full = 0usize;
            let mut state = 99u64;
            let mut rnd = || {
                state = finken_core::rng::splitmix64(state);
                (state >> 40) as f32 / (1u64 << 24) as f32
            };
            for _ in 0..400 {
                let _ = rnd();
                let centre = [rnd() * 70.0 - 5.0, rnd() * 70.0 - 5.0];
                let radius = rnd() * 16.0;
                let _ = (rnd(), rnd());
                let region = Region {
                    centre,
                    radius,
                    cut: ([0.0, 0.0], 0.0),
                    near: 0.0,
                };
                idx.for_each_in(&region, |_| full += 1);
            }
            assert!(total < full * 3 / 4, "cell {cell}: {total} of {full}");
        }
    }

    #[test]
    fn the_time_test_keeps_every_ping_that_can_arrive_in_the_window() {
        // emissions fired over 110 ms; windows at random times, horizons and heights
        let speed = 343.2e-6; // m/us
        let mut es = emissions(3000, 11);
        for (i, e) in es.iter_mut().enumerate() {
            e.t_us = 1.0e6 + (i as f64 * 37.0) % 110_000.0;
        }
        let epoch = 1.0e6 + 110_000.0;
        let idx = PingIndex::build(4.0, speed, epoch, es.iter());
        let mut state = 5u64;
        let mut rnd = || {
            state = finken_core::rng::splitmix64(state);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let (mut kept, mut all) = (0usize, 0usize);
        for _ in 0..300 {
            let region = Region {
                centre: [(rnd() * 60.0) as f32, (rnd() * 60.0) as f32],
                radius: 15.3,
                cut: ([0.0, 0.0], 0.0),
                near: 0.0,
            };
            let when = Hearing {
                t_us: 1.0e6 + rnd() * 60_000.0,
                blank_us: 1166.0,
                horizon_us: 1166.0 + rnd() * 43_000.0,
                dz: (rnd() * 3.0) as f32,
            };
            let mut seen = vec![false; es.len()];
            idx.for_each_heard(&region, &when, |e| {
                seen[e.copter as usize] = true;
                when.horizon_us
            });
            idx.for_each_in(&region, |_| all += 1);
            for (i, e) in es.iter().enumerate() {
                let (vx, vy) = (
                    (e.pos[0] - region.centre[0]) as f64,
                    (e.pos[1] - region.centre[1]) as f64,
                );
                let h = (vx * vx + vy * vy).sqrt();
                let longest = (h * h + (when.dz as f64).powi(2)).sqrt();
                let dt = e.t_us - when.t_us;
                // some path length in [h, longest] arrives in [blank, horizon]
                let can = h <= 15.3
                    && dt + h / speed <= when.horizon_us
                    && dt + longest / speed >= when.blank_us;
                assert!(!can || seen[i], "dropped {i}: h {h}, dt {dt}, {when:?}");
                kept += seen[i] as usize;
            }
        }
        // and it drops most of what the region holds
        assert!(kept * 2 < all, "{kept} of {all}");
    }

    #[test]
    fn odd_regions_visit_nothing_or_everything_without_panicking() {
        let es = emissions(200, 3);
        let idx = PingIndex::build(2.0, 343.0e-6, 0.0, es.iter());
        let mut n = 0;
        let nan = Region {
            centre: [f32::NAN, 1.0],
            radius: 5.0,
            cut: ([1.0, 0.0], 0.0),
            near: 1.0,
        };
        idx.for_each_in(&nan, |_| n += 1);
        assert_eq!(n, 0);
        let huge = Region {
            centre: [30.0, 30.0],
            radius: f32::INFINITY,
            cut: ([f32::NAN, 0.0], 0.0),
            near: f32::NAN,
        };
        idx.for_each_in(&huge, |_| n += 1);
        assert_eq!(n, es.len());
    }
}
