//! Oriented rectangles in the map plane: the footprints of walls, shelf rows, pallets and tables
//! that the world file lists and the occupancy grid rasterises (paper §"Experimental Evaluation":
//! the warehouse's shelves, tables and pallets).

use serde::Deserialize;

/// A rectangle in the map frame: centre, side lengths along its own axes, and the yaw of its
/// first axis from map +x.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Rect {
    /// Centre `[x, y]` (m, map frame). Required; finite.
    pub centre: [f64; 2],
    /// Side lengths `[along the rectangle's x, along its y]` (m). Required; each in (0, 1000].
    pub size: [f64; 2],
    /// Rotation of the rectangle's x axis from map +x (rad, counter-clockwise). Default 0 (axis
    /// aligned); any finite value.
    #[serde(default)]
    pub yaw: f64,
}

impl Rect {
    /// An axis-aligned rectangle.
    pub fn axis_aligned(centre: [f64; 2], size: [f64; 2]) -> Self {
        Self {
            centre,
            size,
            yaw: 0.0,
        }
    }

    /// The point expressed in the rectangle's frame (origin at its centre, axes along its sides).
    #[inline]
    pub fn to_local(&self, x: f64, y: f64) -> [f64; 2] {
        let (s, c) = self.yaw.sin_cos();
        let (dx, dy) = (x - self.centre[0], y - self.centre[1]);
        [c * dx + s * dy, -s * dx + c * dy]
    }

    /// Whether a map point lies inside (edges included).
    #[inline]
    pub fn contains(&self, x: f64, y: f64) -> bool {
        let [lx, ly] = self.to_local(x, y);
        lx.abs() <= self.size[0] / 2.0 && ly.abs() <= self.size[1] / 2.0
    }

    /// The four corners in the map frame, counter-clockwise from (−, −).
    pub fn corners(&self) -> [[f64; 2]; 4] {
        let (s, c) = self.yaw.sin_cos();
        let (hx, hy) = (self.size[0] / 2.0, self.size[1] / 2.0);
        [(-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy)].map(|(a, b)| {
            [
                self.centre[0] + c * a - s * b,
                self.centre[1] + s * a + c * b,
            ]
        })
    }

    /// The axis-aligned bounding box `[x_min, y_min, x_max, y_max]`.
    pub fn bounds(&self) -> [f64; 4] {
        self.corners().iter().fold(
            [
                f64::INFINITY,
                f64::INFINITY,
                f64::NEG_INFINITY,
                f64::NEG_INFINITY,
            ],
            |b, p| {
                [
                    b[0].min(p[0]),
                    b[1].min(p[1]),
                    b[2].max(p[0]),
                    b[3].max(p[1]),
                ]
            },
        )
    }

    /// Checks that the centre and yaw are finite and both sides lie in (0, 1000] m; the message
    /// names the sub-key.
    pub fn validate(&self) -> Result<(), (String, String)> {
        if !self.centre.iter().all(|v| v.is_finite()) {
            return Err(("centre".into(), format!("{:?} must be finite", self.centre)));
        }
        if !self.yaw.is_finite() {
            return Err(("yaw".into(), format!("{} must be finite", self.yaw)));
        }
        for (i, &s) in self.size.iter().enumerate() {
            if !(s > 0.0 && s <= 1000.0) {
                return Err((format!("size[{i}]"), format!("{s} must lie in (0, 1000] m")));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn yawed_rectangle_contains_its_rotated_points() {
        let r = Rect {
            centre: [1.0, 2.0],
            size: [2.0, 0.5],
            yaw: std::f64::consts::FRAC_PI_2,
        };
        // Turned by 90°, the 2 m side runs along map y.
        assert!(r.contains(1.0, 2.99) && r.contains(1.24, 2.0));
        assert!(!r.contains(1.3, 2.0) && !r.contains(1.0, 3.01));
        let b = r.bounds();
        for (got, want) in b.iter().zip([0.75, 1.0, 1.25, 3.0]) {
            assert!((got - want).abs() < 1e-12, "{b:?}");
        }
        assert_eq!(r.validate(), Ok(()));
        let bad = Rect {
            size: [0.0, 1.0],
            ..r
        };
        assert_eq!(bad.validate().unwrap_err().0, "size[0]");
    }
}
