//! Footprints: the region an object covers on the table (its vertical projection), as a union of
//! convex polygons, and the three analytic quantities the perception benchmark judges the
//! feasibility checks by (paper §"Logical Constraints and Tool Affordances": the bounding-box
//! test `min(w, h) ≤ 2r`, the morphological test "the disk of radius r does not fit", the
//! advanced test's narrowest graspable slice).
//!
//! - [`Footprint::short_side`]: the short side of the minimum-area enclosing rectangle (rotating
//!   calipers over the convex hull of the vertices: the minimum-area rectangle has a side on a
//!   hull edge, Freeman & Shapira 1975);
//! - [`Footprint::inscribed_radius`]: the radius of the largest disk inside the union, i.e. the
//!   maximum over interior points of the distance to the union's boundary. The boundary is
//!   sampled every [`BOUNDARY_STEP`] along each piece's edges (samples inside another piece
//!   dropped) and the distance maximised over a grid of [`GRID_STEP`], then over a finer grid
//!   around the best point. The distance is 1-Lipschitz, so the answer is within
//!   `GRID_STEP/√2 + BOUNDARY_STEP/2` ≈ 1 mm of the exact value (well inside the benchmark's
//!   12 % exclusion band around r = 42.5 mm);
//! - [`Footprint::distance`]: the gap between two footprints (0 when they touch or overlap).
//!
//! This is geometry written for the benchmark's truth, deliberately independent of the pixel code
//! of the checks (no masks, no distance transform of an image).

use std::f64::consts::PI;

/// A 2-D point or vector (m).
pub type P2 = [f64; 2];

/// Spacing of the boundary samples of [`Footprint::inscribed_radius`] (m).
pub const BOUNDARY_STEP: f64 = 0.0005;

/// Spacing of the coarse grid of [`Footprint::inscribed_radius`] (m).
pub const GRID_STEP: f64 = 0.001;

/// Vertices of the polygons that stand for disks ([`Footprint::disk`]).
pub const DISK_VERTICES: usize = 256;

/// A union of convex polygons (vertices counter-clockwise) in some frame (m).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Footprint {
    /// The convex pieces.
    pub pieces: Vec<Vec<P2>>,
}

fn sub(a: P2, b: P2) -> P2 {
    [a[0] - b[0], a[1] - b[1]]
}

fn cross(a: P2, b: P2) -> f64 {
    a[0] * b[1] - a[1] * b[0]
}

fn dot(a: P2, b: P2) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}

fn norm(a: P2) -> f64 {
    dot(a, a).sqrt()
}

/// Distance from `p` to the segment `a`–`b`.
pub fn point_segment_distance(p: P2, a: P2, b: P2) -> f64 {
    let ab = sub(b, a);
    let l2 = dot(ab, ab);
    let t = if l2 > 0.0 {
        (dot(sub(p, a), ab) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    norm(sub(p, [a[0] + t * ab[0], a[1] + t * ab[1]]))
}

/// Whether `p` lies inside the convex counter-clockwise polygon (boundary included within `eps`).
fn in_convex(poly: &[P2], p: P2, eps: f64) -> bool {
    let n = poly.len();
    (0..n).all(|i| {
        let (a, b) = (poly[i], poly[(i + 1) % n]);
        let e = sub(b, a);
        cross(e, sub(p, a)) >= -eps * norm(e)
    })
}

/// Whether `p` lies strictly inside the convex polygon (farther than `eps` from every edge).
fn strictly_in_convex(poly: &[P2], p: P2, eps: f64) -> bool {
    let n = poly.len();
    (0..n).all(|i| {
        let (a, b) = (poly[i], poly[(i + 1) % n]);
        let e = sub(b, a);
        cross(e, sub(p, a)) > eps * norm(e)
    })
}

/// Convex hull (counter-clockwise, no collinear vertices) by Andrew's monotone chain.
pub fn convex_hull(points: &[P2]) -> Vec<P2> {
    let mut p: Vec<P2> = points.to_vec();
    p.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    p.dedup();
    if p.len() < 3 {
        return p;
    }
    let mut lower: Vec<P2> = Vec::new();
    for &q in &p {
        while lower.len() >= 2
            && cross(
                sub(lower[lower.len() - 1], lower[lower.len() - 2]),
                sub(q, lower[lower.len() - 2]),
            ) <= 0.0
        {
            lower.pop();
        }
        lower.push(q);
    }
    let mut upper: Vec<P2> = Vec::new();
    for &q in p.iter().rev() {
        while upper.len() >= 2
            && cross(
                sub(upper[upper.len() - 1], upper[upper.len() - 2]),
                sub(q, upper[upper.len() - 2]),
            ) <= 0.0
        {
            upper.pop();
        }
        upper.push(q);
    }
    lower.pop();
    upper.pop();
    lower.extend(upper);
    lower
}

/// Short and long side of the minimum-area rectangle enclosing `points` (rotating calipers: one
/// side on a hull edge). `None` for fewer than two distinct points.
pub fn min_area_rect_sides(points: &[P2]) -> Option<(f64, f64)> {
    let hull = convex_hull(points);
    if hull.len() < 2 {
        return None;
    }
    let n = hull.len();
    let mut best: Option<(f64, f64, f64)> = None;
    for i in 0..n {
        let e = sub(hull[(i + 1) % n], hull[i]);
        let l = norm(e);
        if l == 0.0 {
            continue;
        }
        let (ux, uy) = (e[0] / l, e[1] / l);
        let (mut a0, mut a1, mut b0, mut b1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        for &q in &hull {
            let a = q[0] * ux + q[1] * uy;
            let b = -q[0] * uy + q[1] * ux;
            (a0, a1, b0, b1) = (a0.min(a), a1.max(a), b0.min(b), b1.max(b));
        }
        let (w, h) = (a1 - a0, b1 - b0);
        let area = w * h;
        if best.is_none_or(|(ba, _, _)| area < ba) {
            best = Some((area, w.min(h), w.max(h)));
        }
    }
    best.map(|(_, s, l)| (s, l))
}

impl Footprint {
    /// An axis-aligned rectangle `[x0, x1] × [y0, y1]`.
    pub fn rect(x0: f64, x1: f64, y0: f64, y1: f64) -> Vec<P2> {
        vec![[x0, y0], [x1, y0], [x1, y1], [x0, y1]]
    }

    /// A rectangle centred at `c`, half extents `h`, turned by `angle` (rad).
    pub fn rotated_rect(c: P2, h: P2, angle: f64) -> Vec<P2> {
        let (s, co) = angle.sin_cos();
        [[-h[0], -h[1]], [h[0], -h[1]], [h[0], h[1]], [-h[0], h[1]]]
            .iter()
            .map(|q| [c[0] + co * q[0] - s * q[1], c[1] + s * q[0] + co * q[1]])
            .collect()
    }

    /// A disk of radius `r` at `c`, as a regular [`DISK_VERTICES`]-gon inscribed in it (its
    /// width and inscribed radius are `r cos(π/256)` = 0.99992 r).
    pub fn disk(c: P2, r: f64) -> Vec<P2> {
        (0..DISK_VERTICES)
            .map(|k| {
                let a = 2.0 * PI * k as f64 / DISK_VERTICES as f64;
                [c[0] + r * a.cos(), c[1] + r * a.sin()]
            })
            .collect()
    }

    /// Every vertex of every piece.
    pub fn vertices(&self) -> impl Iterator<Item = P2> + '_ {
        self.pieces.iter().flatten().copied()
    }

    /// The footprint moved by the planar rigid motion: turn by `yaw` (rad), then shift by `t`.
    pub fn transformed(&self, t: P2, yaw: f64) -> Footprint {
        let (s, c) = yaw.sin_cos();
        Footprint {
            pieces: self
                .pieces
                .iter()
                .map(|p| {
                    p.iter()
                        .map(|q| [t[0] + c * q[0] - s * q[1], t[1] + s * q[0] + c * q[1]])
                        .collect()
                })
                .collect(),
        }
    }

    /// Whether `p` lies in the union (boundary included, within 1e-12 m).
    pub fn contains(&self, p: P2) -> bool {
        self.pieces.iter().any(|poly| in_convex(poly, p, 1e-12))
    }

    /// Largest distance of a vertex from `c` (the radius of a disk about `c` holding the union).
    pub fn bounding_radius(&self, c: P2) -> f64 {
        self.vertices().map(|q| norm(sub(q, c))).fold(0.0, f64::max)
    }

    /// Axis-aligned bounds `[x0, y0, x1, y1]`.
    pub fn bounds(&self) -> [f64; 4] {
        self.vertices().fold(
            [f64::MAX, f64::MAX, f64::MIN, f64::MIN],
            |[x0, y0, x1, y1], q| [x0.min(q[0]), y0.min(q[1]), x1.max(q[0]), y1.max(q[1])],
        )
    }

    /// Short side of the minimum-area rectangle enclosing the footprint (m).
    pub fn short_side(&self) -> f64 {
        let v: Vec<P2> = self.vertices().collect();
        min_area_rect_sides(&v).map_or(0.0, |(s, _)| s)
    }

    /// The union's boundary, sampled: points of every piece's edges every `step` (m) that lie
    /// strictly inside no other piece.
    fn boundary_samples(&self, step: f64) -> Vec<P2> {
        let mut out = Vec::new();
        for (i, poly) in self.pieces.iter().enumerate() {
            let n = poly.len();
            for k in 0..n {
                let (a, b) = (poly[k], poly[(k + 1) % n]);
                let m = (norm(sub(b, a)) / step).ceil().max(1.0) as usize;
                for j in 0..m {
                    let t = j as f64 / m as f64;
                    let q = [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])];
                    let covered = self
                        .pieces
                        .iter()
                        .enumerate()
                        .any(|(o, other)| o != i && strictly_in_convex(other, q, 1e-9));
                    if !covered {
                        out.push(q);
                    }
                }
            }
        }
        out
    }

    /// Radius of the largest disk inside the union (m), within about 1 mm (see the module doc).
    pub fn inscribed_radius(&self) -> f64 {
        let boundary = self.boundary_samples(BOUNDARY_STEP);
        let dist = |p: P2| -> f64 {
            boundary
                .iter()
                .map(|q| (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2))
                .fold(f64::MAX, f64::min)
                .sqrt()
        };
        let [x0, y0, x1, y1] = self.bounds();
        let search = |cx0: f64, cy0: f64, cx1: f64, cy1: f64, h: f64| -> (f64, P2) {
            let (nx, ny) = (
                ((cx1 - cx0) / h).ceil() as usize,
                ((cy1 - cy0) / h).ceil() as usize,
            );
            let mut best = (0.0, [cx0, cy0]);
            for j in 0..=ny {
                for i in 0..=nx {
                    let p = [cx0 + i as f64 * h, cy0 + j as f64 * h];
                    if !self.contains(p) {
                        continue;
                    }
                    let d = dist(p);
                    if d > best.0 {
                        best = (d, p);
                    }
                }
            }
            best
        };
        let (d, p) = search(x0, y0, x1, y1, GRID_STEP);
        let fine = GRID_STEP / 10.0;
        let (d2, _) = search(
            p[0] - GRID_STEP,
            p[1] - GRID_STEP,
            p[0] + GRID_STEP,
            p[1] + GRID_STEP,
            fine,
        );
        d.max(d2)
    }

    /// The gap between two footprints (m): the least distance between their pieces, 0 when
    /// any two pieces touch or overlap.
    pub fn distance(&self, other: &Footprint) -> f64 {
        let mut best = f64::MAX;
        for a in &self.pieces {
            for b in &other.pieces {
                best = best.min(convex_distance(a, b));
            }
        }
        best
    }
}

/// Whether two segments cross or touch.
fn segments_meet(a: P2, b: P2, c: P2, d: P2) -> bool {
    let o = |p: P2, q: P2, r: P2| cross(sub(q, p), sub(r, p));
    let (d1, d2, d3, d4) = (o(c, d, a), o(c, d, b), o(a, b, c), o(a, b, d));
    if ((d1 > 0.0 && d2 < 0.0) || (d1 < 0.0 && d2 > 0.0))
        && ((d3 > 0.0 && d4 < 0.0) || (d3 < 0.0 && d4 > 0.0))
    {
        return true;
    }
    [
        point_segment_distance(a, c, d),
        point_segment_distance(b, c, d),
        point_segment_distance(c, a, b),
        point_segment_distance(d, a, b),
    ]
    .contains(&0.0)
}

/// Distance between two convex polygons: 0 when one holds a vertex of the other or edges cross,
/// else the least vertex-to-edge distance.
fn convex_distance(a: &[P2], b: &[P2]) -> f64 {
    if a.iter().any(|&p| in_convex(b, p, 0.0)) || b.iter().any(|&p| in_convex(a, p, 0.0)) {
        return 0.0;
    }
    let (na, nb) = (a.len(), b.len());
    let mut best = f64::MAX;
    for i in 0..na {
        let (p, q) = (a[i], a[(i + 1) % na]);
        for j in 0..nb {
            let (r, s) = (b[j], b[(j + 1) % nb]);
            if segments_meet(p, q, r, s) {
                return 0.0;
            }
            best = best
                .min(point_segment_distance(p, r, s))
                .min(point_segment_distance(r, p, q));
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_rectangle_has_its_short_side_and_half_of_it_inscribed() {
        // 0.12 × 0.05: short side 0.05, inscribed radius 0.025 (both exact here: the grid holds
        // the centre line).
        let f = Footprint {
            pieces: vec![Footprint::rotated_rect([0.3, -0.2], [0.06, 0.025], 0.7)],
        };
        assert!((f.short_side() - 0.05).abs() < 1e-12);
        assert!((f.inscribed_radius() - 0.025).abs() < 1e-3);
    }

    #[test]
    fn a_disk_gives_its_diameter_and_radius() {
        let f = Footprint {
            pieces: vec![Footprint::disk([0.0, 0.0], 0.04)],
        };
        // The 256-gon: width 2 r cos(π/256) (an even polygon's width is between opposite
        // edges) = 0.0799940.
        assert!((f.short_side() - 0.08 * (PI / 256.0).cos()).abs() < 1e-9);
        assert!((f.inscribed_radius() - 0.04).abs() < 1e-3);
    }

    #[test]
    fn an_l_fits_a_larger_disk_at_its_corner() {
        // Two arms of width w = 0.03 meeting at a square corner: the largest disk touches the two
        // outer edges and the re-entrant corner (w, w): centre (ρ, ρ), √2 (w − ρ) = ρ, so
        // ρ = √2 w / (1 + √2) = 0.5858 w = 0.017574 m, more than w/2 = 0.015.
        let w = 0.03;
        let f = Footprint {
            pieces: vec![
                Footprint::rect(0.0, 0.15, 0.0, w),
                Footprint::rect(0.0, w, 0.0, 0.10),
            ],
        };
        let rho = 2f64.sqrt() * w / (1.0 + 2f64.sqrt());
        let got = f.inscribed_radius();
        assert!((got - rho).abs() < 1e-3, "{got} vs {rho}");
        // Its minimum-area rectangle is the 0.15 × 0.10 box (the hull's diagonal edge gives a
        // larger one).
        assert!((f.short_side() - 0.10).abs() < 1e-12);
    }

    #[test]
    fn gaps_between_footprints() {
        let a = Footprint {
            pieces: vec![Footprint::rect(0.0, 0.1, 0.0, 0.1)],
        };
        let b = a.transformed([0.115, 0.0], 0.0);
        assert!((a.distance(&b) - 0.015).abs() < 1e-12);
        let c = Footprint {
            pieces: vec![Footprint::disk([0.0, 0.0], 0.05)],
        }
        .transformed([0.05 + 0.1 + 0.02, 0.05], 0.0);
        // The disk's leftmost vertex is at x = 0.12, 0.02 from the square's right edge.
        assert!((a.distance(&c) - 0.02).abs() < 1e-12);
        let d = a.transformed([0.05, 0.05], 0.3);
        assert_eq!(a.distance(&d), 0.0);
        // A thin bar crossing the square without any vertex inside either: edges cross.
        let bar = Footprint {
            pieces: vec![Footprint::rect(-0.1, 0.2, 0.04, 0.06)],
        };
        assert_eq!(a.distance(&bar), 0.0);
    }

    #[test]
    fn the_union_boundary_drops_shared_edges() {
        // Two squares side by side: the shared edge is inside neither strictly, but the union's
        // inscribed radius is that of the 0.2 × 0.1 rectangle, 0.05.
        let f = Footprint {
            pieces: vec![
                Footprint::rect(0.0, 0.1, 0.0, 0.1),
                Footprint::rect(0.099, 0.2, 0.0, 0.1),
            ],
        };
        assert!((f.inscribed_radius() - 0.05).abs() < 1e-3);
    }
}
