//! Planar paths: polylines with arc length, the smoothing and resampling that turn a grid
//! planner's staircase into the smooth line a human driver follows, and the arc-length queries
//! (nearest point, point at s) of the pure-pursuit follower.

use crate::clearance::ClearanceMap;

/// A polyline in the map plane with its cumulative arc length.
#[derive(Debug, Clone, PartialEq)]
pub struct Polyline {
    pts: Vec<[f64; 2]>,
    s: Vec<f64>,
}

impl Polyline {
    /// A polyline through the points (consecutive duplicates dropped). At least one point is
    /// needed for the queries to mean anything; an empty list gives an empty path of length 0.
    pub fn new(points: Vec<[f64; 2]>) -> Self {
        let mut pts: Vec<[f64; 2]> = Vec::with_capacity(points.len());
        for p in points {
            if pts
                .last()
                .is_none_or(|q| (p[0] - q[0]).hypot(p[1] - q[1]) > 1e-9)
            {
                pts.push(p);
            }
        }
        let mut s = Vec::with_capacity(pts.len());
        let mut acc = 0.0;
        for i in 0..pts.len() {
            if i > 0 {
                acc += (pts[i][0] - pts[i - 1][0]).hypot(pts[i][1] - pts[i - 1][1]);
            }
            s.push(acc);
        }
        Self { pts, s }
    }

    /// The vertices.
    pub fn points(&self) -> &[[f64; 2]] {
        &self.pts
    }

    /// Total length (m).
    pub fn length(&self) -> f64 {
        self.s.last().copied().unwrap_or(0.0)
    }

    /// The last vertex (`[0, 0]` for an empty path).
    pub fn end(&self) -> [f64; 2] {
        self.pts.last().copied().unwrap_or([0.0, 0.0])
    }

    /// Index of the segment holding arc length `s` (clamped).
    fn segment(&self, s: f64) -> usize {
        if self.pts.len() < 2 {
            return 0;
        }
        let i = self.s.partition_point(|&x| x <= s);
        i.saturating_sub(1).min(self.pts.len() - 2)
    }

    /// The point at arc length `s`; before 0 the first vertex, beyond the end the last segment
    /// produced straight on (the follower looks ahead past the goal along the final heading).
    pub fn point_at(&self, s: f64) -> [f64; 2] {
        match self.pts.len() {
            0 => [0.0, 0.0],
            1 => self.pts[0],
            _ => {
                let s = s.max(0.0);
                let i = self.segment(s);
                let (a, b) = (self.pts[i], self.pts[i + 1]);
                let len = self.s[i + 1] - self.s[i];
                let t = (s - self.s[i]) / len;
                [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]
            }
        }
    }

    /// Direction (rad from map +x) of the path at arc length `s`.
    pub fn heading_at(&self, s: f64) -> f64 {
        if self.pts.len() < 2 {
            return 0.0;
        }
        let i = self.segment(s.max(0.0));
        let (a, b) = (self.pts[i], self.pts[i + 1]);
        (b[1] - a[1]).atan2(b[0] - a[0])
    }

    /// Arc length of the point of the path nearest to `p` among arc lengths in `[s_lo, s_hi]`.
    pub fn project(&self, p: [f64; 2], s_lo: f64, s_hi: f64) -> f64 {
        if self.pts.len() < 2 {
            return 0.0;
        }
        let (lo, hi) = (s_lo.max(0.0), s_hi.min(self.length()));
        if hi <= lo {
            return lo.min(self.length());
        }
        let (i0, i1) = (self.segment(lo), self.segment(hi));
        let mut best = (f64::INFINITY, lo);
        for i in i0..=i1 {
            let (a, b) = (self.pts[i], self.pts[i + 1]);
            let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
            let len2 = dx * dx + dy * dy;
            let t = (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len2).clamp(0.0, 1.0);
            let s = (self.s[i] + t * (self.s[i + 1] - self.s[i])).clamp(lo, hi);
            let q = self.point_at(s);
            let d = (q[0] - p[0]).hypot(q[1] - p[1]);
            if d < best.0 {
                best = (d, s);
            }
        }
        best.1
    }

    /// The same path resampled every `step` m (the end point kept).
    pub fn resampled(&self, step: f64) -> Self {
        let len = self.length();
        if self.pts.len() < 2 || step.is_nan() || step <= 0.0 {
            return self.clone();
        }
        let n = (len / step).ceil().max(1.0) as usize;
        let pts = (0..=n)
            .map(|k| self.point_at(len * k as f64 / n as f64))
            .collect();
        Self::new(pts)
    }

    /// Laplacian smoothing with fixed end points: each pass moves every inner vertex a fraction
    /// `gain` of the way to the midpoint of its neighbours, unless that would bring it nearer than
    /// `min_clearance` to an obstacle (then it stays). `passes` passes, Jacobi order.
    pub fn smoothed(
        &self,
        clearance: &ClearanceMap,
        min_clearance: f64,
        gain: f64,
        passes: usize,
    ) -> Self {
        let mut pts = self.pts.clone();
        if pts.len() < 3 {
            return self.clone();
        }
        for _ in 0..passes {
            let prev = pts.clone();
            for i in 1..pts.len() - 1 {
                let m = [
                    (prev[i - 1][0] + prev[i + 1][0]) / 2.0,
                    (prev[i - 1][1] + prev[i + 1][1]) / 2.0,
                ];
                let q = [
                    prev[i][0] + gain * (m[0] - prev[i][0]),
                    prev[i][1] + gain * (m[1] - prev[i][1]),
                ];
                if clearance.clearance(q[0], q[1]) >= min_clearance {
                    pts[i] = q;
                }
            }
        }
        Self::new(pts)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use guider_core::grid::{GridGeometry, OccupancyGrid};

    #[test]
    fn arc_length_queries() {
        let p = Polyline::new(vec![[0.0, 0.0], [1.0, 0.0], [1.0, 0.0], [1.0, 2.0]]);
        assert_eq!(p.points().len(), 3);
        assert!((p.length() - 3.0).abs() < 1e-12);
        assert_eq!(p.point_at(0.5), [0.5, 0.0]);
        assert_eq!(p.point_at(2.0), [1.0, 1.0]);
        // Beyond the end the last segment goes on.
        assert_eq!(p.point_at(3.5), [1.0, 2.5]);
        assert!((p.heading_at(2.5) - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        assert!((p.project([1.3, 1.2], 0.0, 3.0) - 2.2).abs() < 1e-12);
        // Restricted to the first metre, the nearest point is its end.
        assert!((p.project([1.3, 1.2], 0.0, 1.0) - 1.0).abs() < 1e-12);
        let r = p.resampled(0.25);
        assert_eq!(r.points().len(), 13);
        assert!((r.length() - 3.0).abs() < 1e-12);
    }

    #[test]
    fn smoothing_rounds_corners_and_keeps_clear() {
        let g = GridGeometry {
            width: 60,
            height: 60,
            resolution: 0.05,
            origin: [0.0, 0.0],
        };
        let mut occ = vec![0i8; g.len()];
        // An obstacle inside the corner of the L.
        occ[45 * 60 + 15] = 1;
        let grid = OccupancyGrid { geometry: g, occ };
        let cmap = ClearanceMap::new(&grid);
        let l = Polyline::new(vec![[0.5, 0.5], [0.5, 2.5], [2.5, 2.5]]).resampled(0.05);
        let s = l.smoothed(&cmap, 0.2, 0.5, 200);
        assert!(
            s.length() < l.length() - 0.1,
            "{} vs {}",
            s.length(),
            l.length()
        );
        assert_eq!(s.points()[0], [0.5, 0.5]);
        assert_eq!(s.end(), [2.5, 2.5]);
        for q in s.points() {
            assert!(cmap.clearance(q[0], q[1]) >= 0.2 || l.points().contains(q));
        }
    }
}
