//! A grid whose values all decay by one factor γ at each layer update, stored lazily.
//!
//! The paper's layers decay as `B ← γB` once per update and then raise the cells that new evidence
//! touches. Done eagerly that is a pass over every cell of the map per update; here each cell keeps
//! the value it was last written with and the update number of that write, and is read as
//! `raw · γ^(n − stamp)`. An update therefore costs the cells it touches, whatever the map size.
//! The running peak is kept exactly: a uniform decay preserves the order of the cells, and writes
//! never lower a value (the layers' equations guarantee it; a lowering write falls back to a scan).
//! Ties are decided on the exact stored values: two cells whose values differ before a decay keep
//! their order even if both round to the same `f32` afterwards (the peak value is the same).
//!
//! Written by hand because no crate offers lazily decayed grids with a kept arg-max.

use std::collections::VecDeque;

use guider_core::{GridGeometry, Peak};

/// Buckets whose bound `γ^age` drops below this are forgotten by [`LazyDecayGrid::candidates_at_least`]
/// (their values stay readable); thresholds below it are raised to it.
pub const FORGET_BELOW: f64 = 1e-9;

/// Lazily decayed grid values in `[0, 1]` with a kept peak over eligible cells.
#[derive(Debug, Clone)]
pub struct LazyDecayGrid {
    geom: GridGeometry,
    gamma: f64,
    raw: Vec<f32>,
    stamp: Vec<u32>,
    eligible: Vec<bool>,
    n: u32,
    pow: Vec<f64>,
    peak: Option<Peak>,
    /// Cells written at each recent update, newest last.
    buckets: VecDeque<(u32, Vec<u32>)>,
    bucket_entries: usize,
    /// Compact when the buckets hold this many entries: twice the live entries left by the last
    /// compaction, so compaction costs amortised O(1) per write.
    compact_at: usize,
}

impl LazyDecayGrid {
    /// A zero grid; `gamma` is the per-update retention factor, `eligible[i]` whether cell `i`
    /// counts for the peak.
    pub fn new(geom: GridGeometry, gamma: f64, eligible: Vec<bool>) -> Self {
        assert_eq!(eligible.len(), geom.len());
        let mut pow = Vec::with_capacity(64);
        let mut p = 1.0f64;
        for _ in 0..64 {
            pow.push(p);
            p *= gamma;
        }
        let peak = eligible
            .iter()
            .position(|&e| e)
            .map(|cell| Peak { cell, value: 0.0 });
        Self {
            geom,
            gamma,
            raw: vec![0.0; geom.len()],
            stamp: vec![0; geom.len()],
            eligible,
            n: 1,
            pow,
            peak,
            buckets: VecDeque::new(),
            bucket_entries: 0,
            compact_at: 4096,
        }
    }

    /// The geometry.
    pub fn geometry(&self) -> &GridGeometry {
        &self.geom
    }

    /// Number of updates so far.
    pub fn updates(&self) -> u32 {
        self.n - 1
    }

    #[inline]
    fn factor(&self, age: u32) -> f64 {
        match self.pow.get(age as usize) {
            Some(&p) => p,
            None => self.gamma.powi(age.min(i32::MAX as u32) as i32),
        }
    }

    /// The current value of a cell.
    #[inline]
    pub fn value(&self, cell: usize) -> f32 {
        let r = self.raw[cell];
        if r == 0.0 {
            return 0.0;
        }
        (r as f64 * self.factor(self.n - self.stamp[cell])) as f32
    }

    /// Starts an update: every cell decays once by γ.
    pub fn begin_update(&mut self) {
        self.n += 1;
        self.buckets.push_back((self.n, Vec::new()));
        while let Some(&(u, _)) = self.buckets.front() {
            if self.factor(self.n - u) < FORGET_BELOW {
                let (_, cells) = self.buckets.pop_front().expect("front");
                self.bucket_entries -= cells.len();
            } else {
                break;
            }
        }
        if let Some(p) = self.peak {
            self.peak = Some(Peak {
                cell: p.cell,
                value: self.value(p.cell),
            });
        }
    }

    /// Writes a cell at the current update. A write that lowers the peak cell triggers a rescan.
    pub fn set(&mut self, cell: usize, v: f32) {
        let old = self.value(cell);
        self.raw[cell] = v;
        // Stamps start at 0 and updates at 1, so "written at this update" is `stamp == n`.
        if self.stamp[cell] != self.n {
            self.stamp[cell] = self.n;
            if self.buckets.back().is_none_or(|(u, _)| *u != self.n) {
                self.buckets.push_back((self.n, Vec::new()));
            }
            self.buckets.back_mut().expect("bucket").1.push(cell as u32);
            self.bucket_entries += 1;
        }
        if self.eligible[cell] {
            let cand = Peak {
                cell,
                value: self.value(cell),
            };
            match self.peak {
                Some(p) if p.cell == cell && cand.value < old => self.rescan_peak(),
                Some(p) if !cand.beats(&p) => {}
                _ => self.peak = Some(cand),
            }
        }
        if self.bucket_entries > self.compact_at {
            self.compact();
        }
    }

    fn rescan_peak(&mut self) {
        let mut best: Option<Peak> = None;
        for cell in 0..self.geom.len() {
            if self.eligible[cell] {
                best = Peak::best(
                    best,
                    Some(Peak {
                        cell,
                        value: self.value(cell),
                    }),
                );
            }
        }
        self.peak = best;
    }

    /// Drops stale bucket entries (cells rewritten at a later update).
    fn compact(&mut self) {
        let stamp = &self.stamp;
        let mut total = 0;
        for (u, cells) in self.buckets.iter_mut() {
            cells.retain(|&c| stamp[c as usize] == *u);
            total += cells.len();
        }
        self.bucket_entries = total;
        self.compact_at = (2 * total).max(4096);
    }

    /// The kept peak over eligible cells.
    pub fn peak(&self) -> Option<Peak> {
        self.peak
    }

    /// Every cell whose value may be `>= threshold` (values never exceed 1), increasing order.
    pub fn candidates_at_least(&self, threshold: f32, out: &mut Vec<u32>) {
        let start = out.len();
        let th = threshold.max(FORGET_BELOW as f32);
        for (u, cells) in self.buckets.iter().rev() {
            // A value written at update u is at most 1·γ^(n−u), read through the same rounding
            // to f32, so the bucket can be skipped exactly when that bound rounds below `th`.
            if ((self.factor(self.n - u)) as f32) < th {
                break;
            }
            out.extend(
                cells
                    .iter()
                    .copied()
                    .filter(|&c| self.stamp[c as usize] == *u),
            );
        }
        out[start..].sort_unstable();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(w: usize, h: usize, gamma: f64) -> LazyDecayGrid {
        let g = GridGeometry {
            width: w,
            height: h,
            resolution: 0.05,
            origin: [0.0, 0.0],
        };
        LazyDecayGrid::new(g, gamma, vec![true; w * h])
    }

    #[test]
    fn decays_once_per_update() {
        let mut g = grid(4, 3, 0.5);
        g.begin_update();
        g.set(5, 0.8);
        assert_eq!(g.value(5), 0.8);
        g.begin_update();
        assert_eq!(g.value(5), 0.4);
        g.begin_update();
        assert_eq!(g.value(5), 0.2);
        assert_eq!(
            g.peak(),
            Some(Peak {
                cell: 5,
                value: 0.2
            })
        );
    }

    #[test]
    fn peak_ties_go_to_lowest_index_and_candidates_are_bounded() {
        let mut g = grid(4, 3, 0.25);
        g.begin_update();
        g.set(7, 0.5);
        g.set(3, 0.5);
        assert_eq!(g.peak().unwrap().cell, 3);
        g.begin_update();
        g.set(9, 0.01);
        let mut c = Vec::new();
        g.candidates_at_least(0.2, &mut c);
        assert_eq!(c, vec![3, 7, 9]);
        c.clear();
        g.candidates_at_least(0.3, &mut c);
        assert_eq!(c, vec![9], "bucket of update 1 is bounded by 0.25 < 0.3");
    }
}
