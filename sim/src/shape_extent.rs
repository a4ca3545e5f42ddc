//! Extents of the renderer's rigid shapes in the map frame: the interval a shape covers along a
//! direction, its bottom and top, its axis-aligned box, and its smallest horizontal width, which
//! decides whether a parallel-jaw gripper can close around it (paper §"Logical Constraints and
//! Tool Affordances": an object is graspable when min(w, h) ≤ 2r, the jaw opening).
//!
//! For a unit direction d, the support interval of a primitive with centre c and rotation R:
//! box with half extents h: c·d ± Σ_i h_i |(R e_i)·d|; sphere of radius r: c·d ± r; cylinder of
//! radius r and half height h with axis a = R e_z: c·d ± (r √(1 − (a·d)²) + h |a·d|). A compound
//! covers the union of its parts' intervals.

use guider_core::vision::Pose;
use guider_render::{SceneObject, Shape};
use nalgebra::Vector3;

/// Number of horizontal directions sampled over [0, π) by [`min_horizontal_width`] before the
/// refinement (2° apart).
const WIDTH_DIRECTIONS: usize = 90;

/// The interval `[min, max]` of `d · p` over the points p of `shape` placed by `pose` (d unit).
pub fn interval_along(shape: &Shape, pose: &Pose, d: &Vector3<f64>) -> [f64; 2] {
    let c = pose.translation.vector.dot(d);
    let r = pose.rotation;
    let half = match shape {
        Shape::Box { half_extents } => (0..3)
            .map(|i| half_extents[i] * (r * Vector3::ith(i, 1.0)).dot(d).abs())
            .sum(),
        Shape::Sphere { radius } => *radius,
        Shape::Cylinder {
            radius,
            half_height,
        } => {
            let a = (r * Vector3::z()).dot(d);
            radius * (1.0 - a * a).max(0.0).sqrt() + half_height * a.abs()
        }
        Shape::Compound(parts) => {
            return parts
                .iter()
                .map(|p| interval_along(&p.shape, &(pose * p.pose), d))
                .fold([f64::INFINITY, f64::NEG_INFINITY], |a, b| {
                    [a[0].min(b[0]), a[1].max(b[1])]
                });
        }
    };
    [c - half, c + half]
}

/// The object's lowest and highest z (m, map frame).
pub fn vertical_extent(o: &SceneObject) -> [f64; 2] {
    interval_along(&o.shape, &o.pose, &Vector3::z())
}

/// The object's axis-aligned bounding box `[[x_min, y_min, z_min], [x_max, y_max, z_max]]`.
pub fn aabb(o: &SceneObject) -> [[f64; 3]; 2] {
    let mut lo = [0.0; 3];
    let mut hi = [0.0; 3];
    for i in 0..3 {
        let [a, b] = interval_along(&o.shape, &o.pose, &Vector3::ith(i, 1.0));
        lo[i] = a;
        hi[i] = b;
    }
    [lo, hi]
}

/// The width of the object's horizontal projection along the direction at angle θ from +x.
fn width_at(o: &SceneObject, theta: f64) -> f64 {
    let d = Vector3::new(theta.cos(), theta.sin(), 0.0);
    let [a, b] = interval_along(&o.shape, &o.pose, &d);
    b - a
}

/// The smallest width of the object's horizontal projection over all horizontal directions (m):
/// the narrowest span a parallel jaw closing horizontally would have to straddle.
///
/// The width w(θ) (period π) is sampled every 2°; around every sampled local minimum (± one step)
/// it is refined by ternary search (60 rounds) and the smallest result is taken. w is convex near
/// each minimum (a kink where an edge of a box's footprint is perpendicular to θ, smooth for round
/// shapes), so each search converges to its minimum to rounding error, and refining every local
/// minimum keeps a nearly-as-narrow second minimum (a rectangle with a ≈ b) from hiding the true one.
pub fn min_horizontal_width(o: &SceneObject) -> f64 {
    let n = WIDTH_DIRECTIONS;
    let step = std::f64::consts::PI / n as f64;
    let w: Vec<f64> = (0..n).map(|k| width_at(o, step * k as f64)).collect();
    let mut best = w.iter().copied().fold(f64::INFINITY, f64::min);
    for k in 0..n {
        let (prev, next) = (w[(k + n - 1) % n], w[(k + 1) % n]);
        if !(w[k] <= prev && w[k] <= next) {
            continue;
        }
        let (mut lo, mut hi) = (step * (k as f64 - 1.0), step * (k as f64 + 1.0));
        for _ in 0..60 {
            let (m1, m2) = (lo + (hi - lo) / 3.0, hi - (hi - lo) / 3.0);
            if width_at(o, m1) <= width_at(o, m2) {
                hi = m2;
            } else {
                lo = m1;
            }
        }
        best = best.min(width_at(o, (lo + hi) / 2.0));
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use guider_render::SceneObject;

    #[test]
    fn extents_of_primitives_are_exact() {
        let h = 0.72;
        let cube = SceneObject::cube("c", 0.05, [1.0, 2.0, h], [0; 3]).yawed(0.3);
        assert!((vertical_extent(&cube)[0] - h).abs() < 1e-12);
        assert!((vertical_extent(&cube)[1] - (h + 0.05)).abs() < 1e-12);
        // A yawed square's narrowest width is its side.
        assert!((min_horizontal_width(&cube) - 0.05).abs() < 1e-9);
        let can = SceneObject::upright_can("can", 0.06, 0.16, [0.0, 0.0, h], [0; 3]);
        assert!((min_horizontal_width(&can) - 0.12).abs() < 1e-12);
        let b = aabb(&can);
        assert!((b[0][0] + 0.06).abs() < 1e-12 && (b[1][2] - (h + 0.16)).abs() < 1e-12);
        // A can lying along y (axis turned by 90° about x): 2r wide along x, 2h + ... along y.
        let mut lying = SceneObject::upright_can("l", 0.02, 0.2, [0.0, 0.0, 0.0], [0; 3]);
        lying.pose = Pose::from_parts(
            nalgebra::Translation3::new(0.0, 0.0, 0.02),
            nalgebra::UnitQuaternion::from_euler_angles(std::f64::consts::FRAC_PI_2, 0.0, 0.0),
        );
        let b = aabb(&lying);
        assert!((b[1][1] - b[0][1] - 0.2).abs() < 1e-12, "{b:?}");
        assert!((b[1][2] - b[0][2] - 0.04).abs() < 1e-12, "{b:?}");
        assert!((min_horizontal_width(&lying) - 0.04).abs() < 1e-6);
        let ball = SceneObject::sphere("s", 0.035, [0.0, 0.0, h], [0; 3]);
        assert!((min_horizontal_width(&ball) - 0.07).abs() < 1e-12);
    }

    #[test]
    fn the_drill_is_as_wide_as_its_battery() {
        // Battery 0.11 × 0.08: narrowest across y (0.08); the body (r = 0.032) is narrower.
        let d = SceneObject::drill("d", [0.0, 0.0, 0.6], 0.7, [0; 3]);
        assert!((min_horizontal_width(&d) - 0.08).abs() < 1e-9);
        let [lo, hi] = vertical_extent(&d);
        assert!((lo - 0.6).abs() < 1e-12 && (hi - (0.6 + 0.224)).abs() < 1e-12);
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(256))]
        #[test]
        fn a_yawed_box_is_as_narrow_as_its_shorter_side(
            a in 0.01f64..0.4,
            db in -0.004f64..0.3,
            h in 0.01f64..0.3,
            yaw in -4.0f64..4.0,
        ) {
            // Nearly square boxes included: two minima 90° apart, nearly as deep.
            let b = (a + db).max(0.005);
            let o = SceneObject::new(
                "b",
                guider_render::Shape::cuboid([a, b, h]),
                Pose::translation(1.0, -2.0, h / 2.0),
                [0; 3],
            )
            .yawed(yaw);
            let w = min_horizontal_width(&o);
            proptest::prop_assert!((w - a.min(b)).abs() < 1e-9, "{} vs {}", w, a.min(b));
        }
    }
}
