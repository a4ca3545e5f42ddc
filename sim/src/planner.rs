//! Route choice of a simulated operator: A* (Hart, Nilsson & Raphael 1968) over the 8-connected
//! occupancy grid inflated by the robot's footprint, with a style-dependent cost (paper
//! §"Experimental Evaluation": participants drove around the warehouse's shelves by their own
//! routes; the issue asks for "path choice around shelves (a planner on the grid, then a human-like
//! follower)").
//!
//! A cell is passable when its clearance (lower bound, [`ClearanceMap::cell_clearance`]) is at
//! least the robot radius r. Entering cell b over a step of length ℓ costs
//!
//! ℓ · (1 + w_c · max(0, (c* − c_b)/c*)² + K · max(0, (r + m − c_b)/m) + ρ(b))
//!
//! with c_b the cell's clearance, w_c the style's clearance weight and c* its preferred clearance
//! (people who keep to the middle of aisles have w_c large), m the planner margin beyond r with a
//! fixed steep weight K = 10 (nobody drives along a shelf at a hand's width), and ρ ≥ 0 a smooth
//! random "route preference" field of the participant (a few Gaussian bumps), which makes two
//! operators of the same style choose different aisles. The heuristic is the octile distance,
//! admissible because every factor is ≥ 1. Ties in the open list break by cell index, so the
//! result is deterministic.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use guider_core::grid::GridGeometry;

use crate::clearance::ClearanceMap;
use crate::seed::Draw;

/// Weight of the margin band beside the inflated obstacles.
const MARGIN_WEIGHT: f64 = 10.0;

/// The cost parameters of one planning query.
#[derive(Debug, Clone, Copy)]
pub struct PathCost<'a> {
    /// Robot radius r (m): cells nearer than this to an obstacle are impassable.
    pub robot_radius: f64,
    /// Margin m beyond r (m) in which the cost rises steeply.
    pub margin: f64,
    /// w_c (1): weight of the clearance preference.
    pub clearance_weight: f64,
    /// c* (m): clearance above which no preference cost is paid.
    pub preferred_clearance: f64,
    /// ρ: the participant's route-preference field, if any.
    pub route: Option<&'a RouteField>,
}

/// A smooth non-negative random field over the map, sampled on a coarse grid: the sum of
/// Gaussian bumps of random centres, widths (2-5 m) and heights (up to `amplitude`).
#[derive(Debug, Clone, PartialEq)]
pub struct RouteField {
    origin: [f64; 2],
    cell: f64,
    width: usize,
    height: usize,
    values: Vec<f64>,
}

impl RouteField {
    /// Coarse cell size (m).
    pub const CELL: f64 = 0.5;

    /// A field over the grid's extent with one bump per 40 m² (at least 4), heights uniform in
    /// [0, amplitude].
    pub fn random(g: &GridGeometry, amplitude: f64, draw: &mut Draw) -> Self {
        let (wx, wy) = (
            g.width as f64 * g.resolution,
            g.height as f64 * g.resolution,
        );
        let width = (wx / Self::CELL).ceil() as usize + 1;
        let height = (wy / Self::CELL).ceil() as usize + 1;
        let n = ((wx * wy / 40.0).round() as usize).max(4);
        let bumps: Vec<[f64; 4]> = (0..n)
            .map(|_| {
                [
                    g.origin[0] + draw.uniform() * wx,
                    g.origin[1] + draw.uniform() * wy,
                    draw.range(2.0, 5.0),
                    amplitude * draw.uniform(),
                ]
            })
            .collect();
        let mut values = vec![0.0; width * height];
        for r in 0..height {
            for c in 0..width {
                let x = g.origin[0] + c as f64 * Self::CELL;
                let y = g.origin[1] + r as f64 * Self::CELL;
                values[r * width + c] = bumps
                    .iter()
                    .map(|[bx, by, s, a]| {
                        a * (-((x - bx).powi(2) + (y - by).powi(2)) / (2.0 * s * s)).exp()
                    })
                    .sum();
            }
        }
        Self {
            origin: g.origin,
            cell: Self::CELL,
            width,
            height,
            values,
        }
    }

    /// The field at a map point (bilinear; 0 outside).
    pub fn at(&self, x: f64, y: f64) -> f64 {
        let fx = (x - self.origin[0]) / self.cell;
        let fy = (y - self.origin[1]) / self.cell;
        if !(fx >= 0.0 && fy >= 0.0) {
            return 0.0;
        }
        let (c, r) = (fx.floor() as usize, fy.floor() as usize);
        if c + 1 >= self.width || r + 1 >= self.height {
            return 0.0;
        }
        let (tx, ty) = (fx - c as f64, fy - r as f64);
        let v = |rr: usize, cc: usize| self.values[rr * self.width + cc];
        (1.0 - ty) * ((1.0 - tx) * v(r, c) + tx * v(r, c + 1))
            + ty * ((1.0 - tx) * v(r + 1, c) + tx * v(r + 1, c + 1))
    }
}

#[derive(Debug, Clone, Copy)]
struct Open {
    f: f64,
    cell: u32,
}

impl PartialEq for Open {
    fn eq(&self, o: &Self) -> bool {
        self.cmp(o) == Ordering::Equal
    }
}
impl Eq for Open {}
impl PartialOrd for Open {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Open {
    /// Reversed (smallest f first in a max-heap), ties by smaller cell index first.
    fn cmp(&self, o: &Self) -> Ordering {
        o.f.total_cmp(&self.f).then(o.cell.cmp(&self.cell))
    }
}

/// Plans a path from `start` to `goal` (map points). Returns the path as points (cell centres
/// between the exact start and goal), or `None` when the goal cell is impassable or unreachable.
/// The start cell is allowed even when impassable (the robot is already there).
pub fn plan(
    clearance: &ClearanceMap,
    cost: &PathCost,
    start: [f64; 2],
    goal: [f64; 2],
) -> Option<Vec<[f64; 2]>> {
    let g = *clearance.geometry();
    let s = g.cell_at(start[0], start[1])?;
    let t = g.cell_at(goal[0], goal[1])?;
    let passable = |c: usize| clearance.cell_clearance(c) >= cost.robot_radius;
    if !passable(t) {
        return None;
    }
    let factor = |c: usize| {
        let cl = clearance.cell_clearance(c);
        let pref = if cost.preferred_clearance > 0.0 {
            ((cost.preferred_clearance - cl) / cost.preferred_clearance).max(0.0)
        } else {
            0.0
        };
        let band = if cost.margin > 0.0 {
            ((cost.robot_radius + cost.margin - cl) / cost.margin).max(0.0)
        } else {
            0.0
        };
        let [x, y] = g.centre(c);
        let rho = cost.route.map_or(0.0, |r| r.at(x, y));
        1.0 + cost.clearance_weight * pref * pref + MARGIN_WEIGHT * band + rho
    };
    let (tr, tc) = ((t / g.width) as i64, (t % g.width) as i64);
    let h = |c: usize| {
        let (r, cc) = ((c / g.width) as i64, (c % g.width) as i64);
        let (dr, dc) = ((r - tr).abs() as f64, (cc - tc).abs() as f64);
        g.resolution * (dr.max(dc) + (std::f64::consts::SQRT_2 - 1.0) * dr.min(dc))
    };
    let n = g.len();
    let mut best = vec![f64::INFINITY; n];
    let mut parent = vec![u32::MAX; n];
    let mut closed = vec![false; n];
    let mut open = BinaryHeap::new();
    best[s] = 0.0;
    open.push(Open {
        f: h(s),
        cell: s as u32,
    });
    const STEPS: [(i64, i64); 8] = [
        (-1, 0),
        (1, 0),
        (0, -1),
        (0, 1),
        (-1, -1),
        (-1, 1),
        (1, -1),
        (1, 1),
    ];
    while let Some(Open { cell, .. }) = open.pop() {
        let c = cell as usize;
        if closed[c] {
            continue;
        }
        closed[c] = true;
        if c == t {
            break;
        }
        let (r, cc) = ((c / g.width) as i64, (c % g.width) as i64);
        for (dr, dc) in STEPS {
            let (nr, nc) = (r + dr, cc + dc);
            if nr < 0 || nc < 0 || nr >= g.height as i64 || nc >= g.width as i64 {
                continue;
            }
            let nb = nr as usize * g.width + nc as usize;
            if closed[nb] || !passable(nb) {
                continue;
            }
            let diagonal = dr != 0 && dc != 0;
            if diagonal {
                // No corner cutting: both orthogonal neighbours must be passable too.
                let a = r as usize * g.width + nc as usize;
                let b = nr as usize * g.width + cc as usize;
                if !(passable(a) && passable(b)) {
                    continue;
                }
            }
            let len = if diagonal {
                g.resolution * std::f64::consts::SQRT_2
            } else {
                g.resolution
            };
            let cand = best[c] + len * factor(nb);
            if cand < best[nb] {
                best[nb] = cand;
                parent[nb] = c as u32;
                open.push(Open {
                    f: cand + h(nb),
                    cell: nb as u32,
                });
            }
        }
    }
    if !closed[t] {
        return None;
    }
    let mut cells = vec![t];
    let mut c = t;
    while c != s {
        c = parent[c] as usize;
        cells.push(c);
    }
    cells.reverse();
    let mut pts: Vec<[f64; 2]> = cells.iter().map(|&c| g.centre(c)).collect();
    pts[0] = start;
    if let Some(last) = pts.last_mut() {
        *last = goal;
    }
    if pts.len() == 1 {
        pts.push(goal);
    }
    Some(pts)
}

#[cfg(test)]
mod tests {
    use super::*;
    use guider_core::grid::OccupancyGrid;

    fn corridor_world() -> ClearanceMap {
        // 6 m × 4 m, a wall across x = 3 m with a narrow gap near y = 0.5 and a wide one near
        // y = 3.
        let g = GridGeometry {
            width: 120,
            height: 80,
            resolution: 0.05,
            origin: [0.0, 0.0],
        };
        let mut occ = vec![0i8; g.len()];
        for r in 0..80 {
            let y = (r as f64 + 0.5) * 0.05;
            let gap = (0.2..=0.9).contains(&y) || (2.5..=3.8).contains(&y);
            if !gap {
                for c in 58..62 {
                    occ[r * 120 + c] = 1;
                }
            }
        }
        ClearanceMap::new(&OccupancyGrid { geometry: g, occ })
    }

    #[test]
    fn clearance_weight_chooses_the_wide_gap() {
        let m = corridor_world();
        let base = PathCost {
            robot_radius: 0.2,
            margin: 0.05,
            clearance_weight: 0.0,
            preferred_clearance: 1.0,
            route: None,
        };
        let short = plan(&m, &base, [1.0, 0.6], [5.0, 0.6]).unwrap();
        let max_y = |p: &[[f64; 2]]| p.iter().map(|q| q[1]).fold(f64::MIN, f64::max);
        // Through the narrow gap: the path stays low.
        assert!(max_y(&short) < 1.0, "{}", max_y(&short));
        let careful = PathCost {
            clearance_weight: 20.0,
            ..base
        };
        let wide = plan(&m, &careful, [1.0, 0.6], [5.0, 0.6]).unwrap();
        assert!(max_y(&wide) > 2.5, "{}", max_y(&wide));
        // Every point of both paths keeps the robot radius.
        for p in short.iter().chain(&wide) {
            let c = m.geometry().cell_at(p[0], p[1]).unwrap();
            assert!(m.cell_clearance(c) >= 0.2);
        }
        // A goal inside the wall is refused.
        assert!(plan(&m, &base, [1.0, 0.6], [3.0, 2.0]).is_none());
    }

    #[test]
    fn the_plan_is_optimal_on_an_empty_grid() {
        let g = GridGeometry {
            width: 40,
            height: 40,
            resolution: 0.05,
            origin: [0.0, 0.0],
        };
        let m = ClearanceMap::new(&OccupancyGrid {
            geometry: g,
            occ: vec![0; g.len()],
        });
        let cost = PathCost {
            robot_radius: 0.0,
            margin: 0.0,
            clearance_weight: 0.0,
            preferred_clearance: 0.0,
            route: None,
        };
        let p = plan(&m, &cost, [0.025, 0.025], [0.525, 0.275]).unwrap();
        // 10 columns and 5 rows apart: 5 diagonal and 5 straight steps.
        assert_eq!(p.len(), 11);
        let len: f64 = p
            .windows(2)
            .map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
            .sum();
        assert!(
            (len - 0.05 * (5.0 * 2f64.sqrt() + 5.0)).abs() < 1e-9,
            "{len}"
        );
    }

    #[test]
    fn route_field_is_smooth_and_bounded() {
        let g = GridGeometry {
            width: 200,
            height: 100,
            resolution: 0.05,
            origin: [-5.0, -2.5],
        };
        let f = RouteField::random(&g, 1.5, &mut Draw::new(4));
        let mut prev = f.at(-5.0, 0.0);
        for k in 1..200 {
            let v = f.at(-5.0 + 0.05 * k as f64, 0.0);
            assert!(v >= 0.0);
            // Four bumps at most, each at least 2 m wide and 1.5 high: slope ≤ 4 · 1.5/2 · e^{-1/2} per metre.
            assert!((v - prev).abs() < 0.1, "{v} {prev}");
            prev = v;
        }
        assert_eq!(f, RouteField::random(&g, 1.5, &mut Draw::new(4)));
    }
}
