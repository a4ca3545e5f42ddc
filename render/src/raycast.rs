//! Nearest-hit ray casting against a scene's shapes (the geometry behind the RGB-D snapshot of
//! paper §"Point Cloud representation").
//!
//! The scene is flattened once into primitives (compounds expanded), each with its world pose and
//! a world bounding sphere. A ray is first tested against the sphere (skipped when it misses or
//! when the sphere starts beyond the nearest hit so far); a ray that passes is moved to the
//! sphere's entry point and expressed in the primitive's frame. Boxes and spheres are then cast
//! with parry3d's `RayCast` (closed-form slab and quadratic tests, single precision; the shift keeps
//! the coordinates of the size of the shape, so hits are accurate to well under a micrometre).
//! Cylinders use the closed-form entry test below instead, in f64: parry's cylinder cast is a GJK
//! iteration that stops at a relative tolerance of √(10 ε_f32) ≈ 1e-3 of the distance, and
//! measured against the closed form on a 640 × 480 view of a can it was off by up to 3.5 mm and
//! disagreed about hit or miss on 286 of 40 000 rays near the rims (faceted lids).
//!
//! Cylinder (axis z, radius r, |z| ≤ h), ray o + t d with |d| = 1, solid:
//! - inside (o_x² + o_y² ≤ r², |o_z| ≤ h): t = 0;
//! - side, when o is outside radially (c = o_x² + o_y² − r² > 0) and approaching (b = o_xy · d_xy
//!   < 0): a = d_x² + d_y², Δ = b² − a c ≥ 0, t = c / (−b + √Δ) (the smaller root, written without
//!   cancellation), kept when |o_z + t d_z| ≤ h; normal (x, y, 0)/r;
//! - cap, when |o_z| > h and d_z points towards it: t = (±h − o_z)/d_z, kept when
//!   x² + y² ≤ r²; normal (0, 0, ±1).

use guider_core::vision::Pose;
use nalgebra::{Matrix3, Point3, Vector3};
use parry3d::math::Vector as PVec;
use parry3d::query::{Ray, RayCast, RayIntersection};
use parry3d::shape::{Ball, Cuboid};

use crate::scene::{Scene, Shape};

/// A primitive's geometry in its own frame.
enum Geom {
    Cuboid(Cuboid),
    /// Axis along local z.
    Cylinder {
        radius: f64,
        half_height: f64,
    },
    Ball(Ball),
}

/// One convex primitive of the flattened scene.
pub(crate) struct Primitive {
    geom: Geom,
    /// Rotation primitive frame → world, R (for normals).
    world_rotation: Matrix3<f64>,
    /// Rotation world → primitive frame, Rᵀ: p_local = Rᵀ (p_world − centre).
    local_rotation: Matrix3<f64>,
    /// The primitive frame's origin in the world, also the bounding sphere's centre.
    centre: Vector3<f64>,
    radius: f64,
    /// Index of the scene object this primitive belongs to.
    pub(crate) object: usize,
}

/// The nearest hit of a ray.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Hit {
    /// Distance along the unit ray (m).
    pub(crate) t: f64,
    /// Scene object index.
    pub(crate) object: usize,
    /// Unit surface normal in the world frame, facing the ray's origin.
    pub(crate) normal: Vector3<f64>,
}

fn pvec(v: &Vector3<f64>) -> PVec {
    PVec::new(v.x as f32, v.y as f32, v.z as f32)
}

/// Expands the scene's shapes into primitives (the scene must be valid).
pub(crate) fn primitives(scene: &Scene) -> Vec<Primitive> {
    let mut out = Vec::new();
    for (i, o) in scene.objects.iter().enumerate() {
        push(&mut out, &o.shape, &o.pose, i);
    }
    out
}

fn push(out: &mut Vec<Primitive>, shape: &Shape, pose: &Pose, object: usize) {
    let (geom, pose, radius) = match shape {
        Shape::Box { half_extents } => {
            let h = Vector3::from(*half_extents);
            (Geom::Cuboid(Cuboid::new(pvec(&h))), *pose, h.norm())
        }
        Shape::Cylinder {
            radius,
            half_height,
        } => {
            let g = Geom::Cylinder {
                radius: *radius,
                half_height: *half_height,
            };
            (
                g,
                *pose,
                (radius * radius + half_height * half_height).sqrt(),
            )
        }
        Shape::Sphere { radius } => (Geom::Ball(Ball::new(*radius as f32)), *pose, *radius),
        Shape::Compound(parts) => {
            for p in parts {
                push(out, &p.shape, &(pose * p.pose), object);
            }
            return;
        }
    };
    out.push(Primitive {
        geom,
        world_rotation: pose.rotation.to_rotation_matrix().into_inner(),
        local_rotation: pose.rotation.inverse().to_rotation_matrix().into_inner(),
        centre: pose.translation.vector,
        // A little slack so that f32 rounding never clips the shape.
        radius: radius * (1.0 + 1e-6) + 1e-6,
        object,
    });
}

/// The nearest hit with t < `max_t` of the ray `origin + t · dir` (`dir` of unit length).
pub(crate) fn cast(
    prims: &[Primitive],
    origin: &Point3<f64>,
    dir: &Vector3<f64>,
    max_t: f64,
) -> Option<Hit> {
    let mut best = max_t;
    let mut hit = None;
    for p in prims {
        let oc = p.centre - origin.coords;
        let tca = oc.dot(dir);
        let d2 = oc.norm_squared() - tca * tca;
        let r2 = p.radius * p.radius;
        if d2 > r2 {
            continue;
        }
        let thc = (r2 - d2).sqrt();
        let t_exit = tca + thc;
        let t0 = (tca - thc).max(0.0);
        if t_exit < 0.0 || t0 >= best {
            continue;
        }
        let o = p.local_rotation * (origin.coords + dir * t0 - p.centre);
        let d = p.local_rotation * dir;
        let span = best.min(t_exit) - t0;
        let local = match &p.geom {
            Geom::Cuboid(g) => parry_cast(g, &o, &d, span),
            Geom::Ball(g) => parry_cast(g, &o, &d, span),
            Geom::Cylinder {
                radius,
                half_height,
            } => cylinder_cast(*radius, *half_height, &o, &d, span),
        };
        let Some((tl, n)) = local else { continue };
        let t = t0 + tl;
        if t < best {
            best = t;
            let mut n = p.world_rotation * n;
            let l = n.norm();
            n = if l.is_finite() && l > 1e-12 {
                n / l
            } else {
                -dir
            };
            if n.dot(dir) > 0.0 {
                n = -n;
            }
            hit = Some(Hit {
                t,
                object: p.object,
                normal: n,
            });
        }
    }
    hit
}

/// parry's cast of a local ray (f32), as (t, local normal).
fn parry_cast<G: RayCast>(
    g: &G,
    o: &Vector3<f64>,
    d: &Vector3<f64>,
    span: f64,
) -> Option<(f64, Vector3<f64>)> {
    let ray = Ray::new(pvec(o), pvec(d));
    let span = span as f32 * (1.0 + 1e-6) + 1e-6;
    g.cast_local_ray_and_get_normal(&ray, span, true).map(
        |RayIntersection {
             time_of_impact,
             normal: n,
             ..
         }| {
            (
                time_of_impact as f64,
                Vector3::new(n.x as f64, n.y as f64, n.z as f64),
            )
        },
    )
}

/// Entry of the ray o + t d (|d| = 1) into the solid cylinder of axis z, radius `r`, half height
/// `h`, with t ≤ `span`, as (t, outward normal); see the module doc for the formulas.
pub(crate) fn cylinder_cast(
    r: f64,
    h: f64,
    o: &Vector3<f64>,
    d: &Vector3<f64>,
    span: f64,
) -> Option<(f64, Vector3<f64>)> {
    let c = o.x * o.x + o.y * o.y - r * r;
    if c <= 0.0 && o.z.abs() <= h {
        return Some((0.0, -d));
    }
    let mut best: Option<(f64, Vector3<f64>)> = None;
    let mut keep = |t: f64, n: Vector3<f64>| {
        if t >= 0.0 && t <= span && best.is_none_or(|(b, _)| t < b) {
            best = Some((t, n));
        }
    };
    let a = d.x * d.x + d.y * d.y;
    let b = o.x * d.x + o.y * d.y;
    if c > 0.0 && b < 0.0 {
        let disc = b * b - a * c;
        if disc >= 0.0 {
            let t = c / (-b + disc.sqrt());
            let z = o.z + t * d.z;
            if z.abs() <= h {
                keep(
                    t,
                    Vector3::new((o.x + t * d.x) / r, (o.y + t * d.y) / r, 0.0),
                );
            }
        }
    }
    if o.z.abs() > h && d.z != 0.0 && d.z * o.z < 0.0 {
        let cap = h.copysign(o.z);
        let t = (cap - o.z) / d.z;
        let (x, y) = (o.x + t * d.x, o.y + t * d.y);
        if x * x + y * y <= r * r {
            keep(t, Vector3::new(0.0, 0.0, cap.signum()));
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::SceneObject;
    use nalgebra::UnitQuaternion;
    use proptest::prelude::*;

    fn down() -> Vector3<f64> {
        Vector3::new(0.0, 0.0, -1.0)
    }

    #[test]
    fn nearest_of_stacked_shapes_wins() {
        // Table top at z = 0.75, a 5 cm cube on it, a ball of radius 3 cm above the cube's corner.
        let scene = Scene::new(vec![
            SceneObject::table_top("t", [0.0, 0.0], [1.0, 1.0], 0.75, [0; 3]),
            SceneObject::cube("c", 0.05, [0.0, 0.0, 0.75], [0; 3]),
            SceneObject::sphere("b", 0.03, [0.3, 0.0, 0.75], [0; 3]),
        ]);
        let prims = primitives(&scene);
        assert_eq!(prims.len(), 3);
        let o = Point3::new(0.0, 0.0, 2.0);
        let h = cast(&prims, &o, &down(), 100.0).unwrap();
        // Cube top at 0.8 m: t = 2.0 − 0.8 = 1.2.
        assert_eq!(h.object, 1);
        assert!((h.t - 1.2).abs() < 1e-6, "{}", h.t);
        assert!((h.normal - Vector3::z()).norm() < 1e-6);
        let h = cast(&prims, &Point3::new(0.3, 0.0, 2.0), &down(), 100.0).unwrap();
        // Ball top at 0.75 + 0.06 = 0.81 m: t = 1.19.
        assert_eq!(h.object, 2);
        assert!((h.t - 1.19).abs() < 1e-6, "{}", h.t);
        let h = cast(&prims, &Point3::new(0.2, 0.2, 2.0), &down(), 100.0).unwrap();
        assert_eq!(h.object, 0);
        assert!((h.t - 1.25).abs() < 1e-6);
        assert!(cast(&prims, &Point3::new(0.8, 0.0, 2.0), &down(), 100.0).is_none());
        assert!(
            cast(&prims, &o, &down(), 1.0).is_none(),
            "max_t cuts the ray"
        );
        assert!(
            cast(&prims, &o, &-down(), 100.0).is_none(),
            "nothing behind the origin"
        );
    }

    /// Max-form distance of a local point to the shape's boundary: < 0 inside, 0 on the surface,
    /// > 0 outside (exact on the surface, a lower bound elsewhere).
    fn boundary_distance(shape: &Shape, p: &Vector3<f64>) -> f64 {
        match shape {
            Shape::Box { half_extents: h } => {
                (0..3).map(|i| p[i].abs() - h[i]).fold(f64::MIN, f64::max)
            }
            Shape::Cylinder {
                radius,
                half_height,
            } => (p.x.hypot(p.y) - radius).max(p.z.abs() - half_height),
            Shape::Sphere { radius } => p.norm() - radius,
            Shape::Compound(_) => unreachable!(),
        }
    }

    fn shape_strategy() -> impl Strategy<Value = Shape> {
        let d = || 0.01f64..0.3;
        prop_oneof![
            (d(), d(), d()).prop_map(|(x, y, z)| Shape::Box {
                half_extents: [x, y, z]
            }),
            (d(), d()).prop_map(|(radius, half_height)| Shape::Cylinder {
                radius,
                half_height
            }),
            d().prop_map(|radius| Shape::Sphere { radius }),
        ]
    }

    proptest! {
        // Many cheap cases, so that rays near edges and rims come up often.
        #![proptest_config(ProptestConfig { cases: 4096, ..ProptestConfig::default() })]

        /// A reported hit lies on the surface with nothing of the shape before it on the ray, and a
        /// reported miss has no point of the shape along the ray (sampled every 2.5 mm).
        #[test]
        fn hits_are_first_surface_points(
            shape in shape_strategy(),
            rpy in prop::array::uniform3(-3.2f64..3.2),
            eye in prop::array::uniform3(-1.0f64..1.0),
            aim in prop::array::uniform3(-1.2f64..1.2),
        ) {
            let pose = Pose::from_parts(
                nalgebra::Translation3::new(0.1, -0.2, 0.3),
                UnitQuaternion::from_euler_angles(rpy[0], rpy[1], rpy[2]),
            );
            let eye = Vector3::from(eye) * 1.5;
            // Aim at a point of the shape's local bounding box grown by 20 %, so that many rays
            // pass near edges and rims.
            let extent = match &shape {
                Shape::Box { half_extents } => Vector3::from(*half_extents),
                Shape::Cylinder { radius, half_height } => Vector3::new(*radius, *radius, *half_height),
                Shape::Sphere { radius } => Vector3::repeat(*radius),
                Shape::Compound(_) => unreachable!(),
            };
            let aim = (pose * Point3::from(Vector3::from(aim).component_mul(&extent))).coords;
            prop_assume!((aim - eye).norm() > 1e-3);
            let dir = (aim - eye).normalize();
            let scene = Scene::new(vec![SceneObject::new("s", shape.clone(), pose, [0; 3])]);
            let prims = primitives(&scene);
            let local = |t: f64| pose.inverse() * Point3::from(eye + dir * t);
            let inside_at = |t: f64| boundary_distance(&shape, &local(t).coords);
            let hit = cast(&prims, &Point3::from(eye), &dir, 10.0);
            if let Some(h) = hit {
                if h.t > 0.0 {
                    prop_assert!(inside_at(h.t).abs() < 2e-6, "not on the surface: {}", inside_at(h.t));
                    for k in 0..200 {
                        let t = h.t * k as f64 / 200.0;
                        prop_assert!(inside_at(t) > -2e-6, "inside before the hit at t = {t}");
                    }
                    // The normal is a unit vector facing the ray.
                    prop_assert!((h.normal.norm() - 1.0).abs() < 1e-9 && h.normal.dot(&dir) <= 0.0);
                } else {
                    prop_assert!(inside_at(0.0) <= 2e-6);
                }
            } else {
                for k in 0..2000 {
                    let t = 5.0 * k as f64 / 2000.0;
                    prop_assert!(inside_at(t) > -2e-6, "missed a point inside at t = {t}");
                }
            }
        }
    }

    #[test]
    fn cylinder_axis_is_local_z() {
        // An upright can of radius 0.06 and height 0.2 standing at the origin: seen from the side
        // along −x it is hit at x = 0.06; from above at z = 0.2.
        let scene = Scene::new(vec![SceneObject::upright_can(
            "can", 0.06, 0.2, [0.0; 3], [0; 3],
        )]);
        let prims = primitives(&scene);
        let side = cast(
            &prims,
            &Point3::new(1.0, 0.0, 0.1),
            &Vector3::new(-1.0, 0.0, 0.0),
            10.0,
        )
        .unwrap();
        assert!((side.t - 0.94).abs() < 1e-5, "{}", side.t);
        assert!(
            (side.normal - Vector3::x()).norm() < 1e-3,
            "{}",
            side.normal
        );
        let top = cast(&prims, &Point3::new(0.0, 0.05, 1.0), &down(), 10.0).unwrap();
        assert!((top.t - 0.8).abs() < 1e-5, "{}", top.t);
        // 7 cm off the axis passes beside a 6 cm radius.
        assert!(cast(
            &prims,
            &Point3::new(1.0, 0.07, 0.1),
            &Vector3::new(-1.0, 0.0, 0.0),
            10.0
        )
        .is_none());
        // Rims, hand-checked: radius 0.06, half height 0.1 (the can's frame, centre at z = 0.1).
        let (r, h) = (0.06, 0.1);
        let side = |z: f64| {
            cylinder_cast(
                r,
                h,
                &Vector3::new(1.0, 0.0, z),
                &Vector3::new(-1.0, 0.0, 0.0),
                10.0,
            )
        };
        assert!(side(h + 1e-4).is_none(), "grazing just above the lid");
        let (t, n) = side(h - 1e-4).unwrap();
        assert!((t - 0.94).abs() < 1e-12 && (n - Vector3::x()).norm() < 1e-12);
        let lid = |x: f64| {
            cylinder_cast(
                r,
                h,
                &Vector3::new(x, 0.0, 1.0),
                &Vector3::new(0.0, 0.0, -1.0),
                10.0,
            )
        };
        let (t, n) = lid(0.0599).unwrap();
        assert!((t - 0.9).abs() < 1e-12 && n == Vector3::z());
        assert!(lid(0.0601).is_none(), "just outside the rim");
        // A shallow ray from (1, 0, 0.11) towards (0.05, 0, 0.1) crosses the lid plane at x = 0.05
        // (inside the rim) after entering the infinite cylinder above it: the hit is on the lid.
        let d = Vector3::new(-0.95, 0.0, -0.01).normalize();
        let (t, n) = cylinder_cast(r, h, &Vector3::new(1.0, 0.0, 0.11), &d, 10.0).unwrap();
        assert!(
            (t - (0.95f64.powi(2) + 0.01f64.powi(2)).sqrt()).abs() < 1e-12 && n == Vector3::z()
        );
        // From inside: t = 0; beyond `span`: nothing.
        assert_eq!(
            cylinder_cast(r, h, &Vector3::new(0.0, 0.01, -0.095), &d, 10.0)
                .unwrap()
                .0,
            0.0
        );
        assert!(cylinder_cast(
            r,
            h,
            &Vector3::new(1.0, 0.0, 0.0),
            &Vector3::new(-1.0, 0.0, 0.0),
            0.9
        )
        .is_none());
    }
}
