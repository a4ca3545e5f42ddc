//! Scene description for the renderer: the tabletop the manipulation phase looks at (paper
//! §"Scene Acquisition" and §"Point Cloud representation": the RGB-D snapshot (I, D) of a table
//! with objects on it).
//!
//! A scene is a list of rigid objects, each a primitive shape (box, cylinder, sphere) or a compound
//! of them, placed by its pose in the world (= robot base) frame, with one flat colour and a kind
//! (the supporting table or an object that perception should find). Every type deserialises from
//! TOML so that a world file can describe a scene, for example
//!
//! ```toml
//! background_colour = [50, 50, 50]
//!
//! [[objects]]
//! name = "table"
//! kind = "table"
//! colour = [150, 120, 90]
//! pose = { translation = [1.0, 0.0, 0.73] }
//! shape = { box = { half_extents = [0.4, 0.6, 0.02] } }
//!
//! [[objects]]
//! name = "yellow_cube"
//! colour = [230, 200, 20]
//! pose = { translation = [1.0, 0.0, 0.775], rpy = [0.0, 0.0, 0.3] }
//! shape = { box = { half_extents = [0.025, 0.025, 0.025] } }
//! ```
//!
//! Shapes use the frame conventions of the brief: a box is centred on its frame; a cylinder is
//! centred on its frame with its axis along the local z axis (parry's cylinders use y; the renderer
//! converts); a sphere is centred on its frame.

use guider_core::vision::Pose;
use nalgebra::{Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

/// Thickness of the table tops built by [`SceneObject::table_top`] (m).
pub const TABLE_THICKNESS: f64 = 0.04;

/// Largest accepted half extent, radius or half height (m); larger values are refused so that the
/// renderer's single-precision ray casts stay accurate.
pub const MAX_DIMENSION: f64 = 100.0;

/// Largest accepted |coordinate| of a pose's translation (m).
pub const MAX_COORDINATE: f64 = 10_000.0;

/// Deepest accepted nesting of compound shapes.
pub const MAX_COMPOUND_DEPTH: usize = 16;

/// A rigid shape in its own frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum Shape {
    /// A box centred on its frame.
    Box {
        /// Half side lengths along the local x, y, z axes (m).
        half_extents: [f64; 3],
    },
    /// A solid cylinder centred on its frame, axis along the local z axis.
    Cylinder {
        /// Radius (m).
        radius: f64,
        /// Half of the length along the axis (m).
        half_height: f64,
    },
    /// A sphere centred on its frame.
    Sphere {
        /// Radius (m).
        radius: f64,
    },
    /// Several shapes, each placed by its pose in this shape's frame.
    Compound(Vec<CompoundPart>),
}

/// One part of a [`Shape::Compound`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CompoundPart {
    /// The part's frame in the compound's frame (identity when omitted).
    #[serde(with = "crate::pose_serde", default = "crate::pose_serde::identity")]
    pub pose: Pose,
    /// The part's shape.
    pub shape: Shape,
}

/// What an object is to perception.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ObjectKind {
    /// The supporting surface; perception must never report it as an object.
    Table,
    /// Something on the table that perception should find.
    #[default]
    Object,
}

/// One rigid object of a scene.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneObject {
    /// Name (ground truth and logs).
    pub name: String,
    /// Shape in the object frame.
    pub shape: Shape,
    /// The object frame in the world (base) frame: `p_world = pose · p_object`.
    #[serde(with = "crate::pose_serde")]
    pub pose: Pose,
    /// Flat surface colour (RGB, 0-255) before shading.
    pub colour: [u8; 3],
    /// Table or object (default: object).
    #[serde(default)]
    pub kind: ObjectKind,
}

/// Lighting model: ambient + Lambert diffuse from one directional light.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Lighting {
    /// Direction from the surface towards the light in the world frame (need not be unit length;
    /// default `[-0.3, 0.2, 1.0]`: from above, slightly behind and to the left of a robot facing the
    /// table along +x, so that the faces it sees are lit and shadows fall away from it).
    pub direction: [f64; 3],
    /// Ambient term k_a in [0, 1] (default 0.35).
    pub ambient: f64,
    /// Diffuse term k_d in [0, 1] (default 0.65); shade = k_a + k_d · max(0, n · l).
    pub diffuse: f64,
    /// Whether surfaces hidden from the light by another shape get the ambient term only (one
    /// shadow ray per pixel). Default false.
    pub cast_shadows: bool,
}

impl Default for Lighting {
    fn default() -> Self {
        Self {
            direction: [-0.3, 0.2, 1.0],
            ambient: 0.35,
            diffuse: 0.65,
            cast_shadows: false,
        }
    }
}

impl Lighting {
    /// The unit direction towards the light, or an error for a zero or non-finite direction.
    pub fn unit_direction(&self) -> Result<Vector3<f64>, String> {
        let d = Vector3::from(self.direction);
        let n = d.norm();
        if n.is_finite() && n > 1e-12 {
            Ok(d / n)
        } else {
            Err(format!(
                "light direction {:?} must be finite and non-zero",
                self.direction
            ))
        }
    }

    /// Checks the direction and that `ambient` and `diffuse` lie in [0, 1].
    pub fn validate(&self) -> Result<(), String> {
        self.unit_direction()?;
        for (key, v) in [("ambient", self.ambient), ("diffuse", self.diffuse)] {
            if !guider_core::Range::UNIT.contains(v) {
                return Err(format!("lighting.{key} = {v} is outside [0, 1]"));
            }
        }
        Ok(())
    }
}

/// Default background colour (what rays that hit nothing see).
pub const DEFAULT_BACKGROUND: [u8; 3] = [50, 50, 50];

fn default_background() -> [u8; 3] {
    DEFAULT_BACKGROUND
}

/// A scene: objects, the colour seen where no object is hit, and the lighting.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// The objects; the renderer labels `objects[i]` as `i + 1`.
    pub objects: Vec<SceneObject>,
    /// Colour where no object is hit (default [`DEFAULT_BACKGROUND`]).
    #[serde(default = "default_background")]
    pub background_colour: [u8; 3],
    /// Lighting (default [`Lighting::default`]).
    #[serde(default)]
    pub lighting: Lighting,
}

impl Scene {
    /// A scene with the given objects, the default background and the default lighting.
    pub fn new(objects: Vec<SceneObject>) -> Self {
        Self {
            objects,
            background_colour: DEFAULT_BACKGROUND,
            lighting: Lighting::default(),
        }
    }

    /// Checks every object (finite pose, positive finite dimensions, bounded nesting) and the
    /// lighting; the message names the offending object.
    pub fn validate(&self) -> Result<(), String> {
        if self.objects.len() >= u16::MAX as usize {
            return Err(format!(
                "{} objects: labels are u16, at most {} objects",
                self.objects.len(),
                u16::MAX - 1
            ));
        }
        for (i, o) in self.objects.iter().enumerate() {
            pose_is_finite(&o.pose)
                .and_then(|_| o.shape.validate())
                .map_err(|e| format!("object {i} (`{}`): {e}", o.name))?;
        }
        self.lighting.validate()
    }

    /// Index of the object with this name (the first one if several share it).
    pub fn index_of(&self, name: &str) -> Option<usize> {
        self.objects.iter().position(|o| o.name == name)
    }
}

/// Checks that a pose has a translation within ±[`MAX_COORDINATE`] and a unit quaternion (NaN
/// fails).
pub(crate) fn pose_is_finite(p: &Pose) -> Result<(), String> {
    let t = p.translation.vector;
    let q = p.rotation.quaternion();
    let in_range = t.iter().all(|v| v.abs() <= MAX_COORDINATE);
    if in_range && (q.norm() - 1.0).abs() < 1e-6 {
        Ok(())
    } else {
        Err(format!(
            "pose must have a translation within ±{MAX_COORDINATE} m and a unit quaternion, found {p:?}"
        ))
    }
}

fn dimension_ok(key: &str, v: f64) -> Result<(), String> {
    if v > 0.0 && v <= MAX_DIMENSION {
        Ok(())
    } else {
        Err(format!("{key} = {v} must lie in (0, {MAX_DIMENSION}] m"))
    }
}

impl Shape {
    /// A box with the given full side lengths (m).
    pub fn cuboid(size: [f64; 3]) -> Self {
        Shape::Box {
            half_extents: [size[0] / 2.0, size[1] / 2.0, size[2] / 2.0],
        }
    }

    /// A cordless drill standing on its battery, in a frame whose origin is the centre of the
    /// battery's underside, x pointing from the handle to the chuck, z up. Parts (m): battery box
    /// 0.11 × 0.08 × 0.05; handle box 0.04 × 0.05 × 0.11 above it; body cylinder radius 0.032,
    /// length 0.17 along x, its axis at z = 0.192, spanning x ∈ [−0.045, 0.125]; chuck cylinder
    /// radius 0.018, length 0.05, in front of the body (x ∈ [0.125, 0.175]). Overall about
    /// 0.22 m long and 0.224 m tall.
    pub fn drill() -> Self {
        // Rotating the local z axis onto x: R_y(+90°) · (0, 0, 1) = (1, 0, 0).
        let along_x = UnitQuaternion::from_euler_angles(0.0, std::f64::consts::FRAC_PI_2, 0.0);
        let at = |x: f64, z: f64, r: UnitQuaternion<f64>| {
            Pose::from_parts(Translation3::new(x, 0.0, z), r)
        };
        let id = UnitQuaternion::identity();
        Shape::Compound(vec![
            CompoundPart {
                pose: at(0.0, 0.025, id),
                shape: Shape::cuboid([0.11, 0.08, 0.05]),
            },
            CompoundPart {
                pose: at(0.0, 0.105, id),
                shape: Shape::cuboid([0.04, 0.05, 0.11]),
            },
            CompoundPart {
                pose: at(0.04, 0.192, along_x),
                shape: Shape::Cylinder {
                    radius: 0.032,
                    half_height: 0.085,
                },
            },
            CompoundPart {
                pose: at(0.15, 0.192, along_x),
                shape: Shape::Cylinder {
                    radius: 0.018,
                    half_height: 0.025,
                },
            },
        ])
    }

    /// Checks that every dimension lies in (0, [`MAX_DIMENSION`]], every part pose is finite and
    /// compounds nest at most [`MAX_COMPOUND_DEPTH`] deep.
    pub fn validate(&self) -> Result<(), String> {
        self.validate_at(0)
    }

    fn validate_at(&self, depth: usize) -> Result<(), String> {
        match self {
            Shape::Box { half_extents } => {
                for (axis, &h) in ["x", "y", "z"].iter().zip(half_extents) {
                    dimension_ok(&format!("box half_extents.{axis}"), h)?;
                }
                Ok(())
            }
            Shape::Cylinder {
                radius,
                half_height,
            } => {
                dimension_ok("cylinder radius", *radius)?;
                dimension_ok("cylinder half_height", *half_height)
            }
            Shape::Sphere { radius } => dimension_ok("sphere radius", *radius),
            Shape::Compound(parts) => {
                if depth >= MAX_COMPOUND_DEPTH {
                    return Err(format!("compounds nest deeper than {MAX_COMPOUND_DEPTH}"));
                }
                for (k, p) in parts.iter().enumerate() {
                    pose_is_finite(&p.pose)
                        .and_then(|_| p.shape.validate_at(depth + 1))
                        .map_err(|e| format!("compound part {k}: {e}"))?;
                }
                Ok(())
            }
        }
    }
}

/// The pose of an object whose bottom-centre rests at `base` (its frame origin `lift` above it).
fn resting(base: [f64; 3], lift: f64) -> Pose {
    Pose::translation(base[0], base[1], base[2] + lift)
}

impl SceneObject {
    /// An object of kind [`ObjectKind::Object`].
    pub fn new(name: impl Into<String>, shape: Shape, pose: Pose, colour: [u8; 3]) -> Self {
        Self {
            name: name.into(),
            shape,
            pose,
            colour,
            kind: ObjectKind::Object,
        }
    }

    /// A table top: a box of `size = [x, y]` (m) and thickness [`TABLE_THICKNESS`], its top face at
    /// height `height` (m) and centred at `centre = [x, y]`; kind [`ObjectKind::Table`].
    pub fn table_top(
        name: impl Into<String>,
        centre: [f64; 2],
        size: [f64; 2],
        height: f64,
        colour: [u8; 3],
    ) -> Self {
        Self {
            name: name.into(),
            shape: Shape::cuboid([size[0], size[1], TABLE_THICKNESS]),
            pose: Pose::translation(centre[0], centre[1], height - TABLE_THICKNESS / 2.0),
            colour,
            kind: ObjectKind::Table,
        }
    }

    /// A cube of side `side` (m) resting with its bottom-face centre at `base = [x, y, z_table]`,
    /// faces aligned with the world axes (frame origin at the cube's centre).
    pub fn cube(name: impl Into<String>, side: f64, base: [f64; 3], colour: [u8; 3]) -> Self {
        Self::new(
            name,
            Shape::cuboid([side; 3]),
            resting(base, side / 2.0),
            colour,
        )
    }

    /// An upright can (cylinder, axis vertical) of `radius` and `height` (m) standing at
    /// `base = [x, y, z_table]` (frame origin at the can's centre).
    pub fn upright_can(
        name: impl Into<String>,
        radius: f64,
        height: f64,
        base: [f64; 3],
        colour: [u8; 3],
    ) -> Self {
        let shape = Shape::Cylinder {
            radius,
            half_height: height / 2.0,
        };
        Self::new(name, shape, resting(base, height / 2.0), colour)
    }

    /// A sphere of `radius` (m) resting on the table at `base = [x, y, z_table]` (a fruit, a ball).
    pub fn sphere(name: impl Into<String>, radius: f64, base: [f64; 3], colour: [u8; 3]) -> Self {
        Self::new(
            name,
            Shape::Sphere { radius },
            resting(base, radius),
            colour,
        )
    }

    /// A drill ([`Shape::drill`]) standing at `base = [x, y, z_table]`, its chuck pointing along
    /// the world direction at angle `yaw` (rad) from +x.
    pub fn drill(name: impl Into<String>, base: [f64; 3], yaw: f64, colour: [u8; 3]) -> Self {
        Self::new(name, Shape::drill(), resting(base, 0.0), colour).yawed(yaw)
    }

    /// The same object turned by `yaw` (rad) about the world vertical through its frame origin.
    pub fn yawed(mut self, yaw: f64) -> Self {
        self.pose.rotation = UnitQuaternion::from_euler_angles(0.0, 0.0, yaw) * self.pose.rotation;
        self
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constructors_rest_on_the_table() {
        let h = 0.75;
        let t = SceneObject::table_top("t", [1.0, 0.0], [0.8, 1.2], h, [1, 2, 3]);
        // Top face: centre z + half thickness = (0.75 − 0.02) + 0.02 = 0.75.
        assert!((t.pose.translation.z + TABLE_THICKNESS / 2.0 - h).abs() < 1e-12);
        assert_eq!(t.kind, ObjectKind::Table);
        let c = SceneObject::cube("c", 0.05, [1.0, 0.1, h], [0; 3]);
        assert!((c.pose.translation.z - 0.775).abs() < 1e-12);
        assert_eq!(
            c.shape,
            Shape::Box {
                half_extents: [0.025; 3]
            }
        );
        let can = SceneObject::upright_can("can", 0.06, 0.16, [1.0, -0.1, h], [0; 3]);
        assert!((can.pose.translation.z - 0.83).abs() < 1e-12);
        let d = SceneObject::drill("d", [1.0, 0.0, h], std::f64::consts::FRAC_PI_2, [0; 3]);
        // The chuck tip (0.175, 0, 0.192) turned by 90° about z lands at (1, 0.175, 0.942).
        let tip = d.pose * nalgebra::Point3::new(0.175, 0.0, 0.192);
        assert!(
            (tip.x - 1.0).abs() < 1e-12 && (tip.y - 0.175).abs() < 1e-12,
            "{tip:?}"
        );
        assert!((tip.z - 0.942).abs() < 1e-12);
        let scene = Scene::new(vec![t, c, can, d]);
        assert!(scene.validate().is_ok());
        assert_eq!(scene.index_of("can"), Some(2));
    }

    #[test]
    fn invalid_shapes_are_named() {
        let bad = SceneObject::cube("tiny", -0.05, [0.0; 3], [0; 3]);
        let e = Scene::new(vec![bad]).validate().unwrap_err();
        assert!(e.contains("`tiny`") && e.contains("half_extents.x"), "{e}");
        let nan = SceneObject::sphere("nan", f64::NAN, [0.0; 3], [0; 3]);
        assert!(Scene::new(vec![nan]).validate().is_err());
        let mut s = Shape::Sphere { radius: 0.1 };
        for _ in 0..=MAX_COMPOUND_DEPTH {
            s = Shape::Compound(vec![CompoundPart {
                pose: Pose::identity(),
                shape: s,
            }]);
        }
        assert!(s.validate().unwrap_err().contains("nest"));
        let mut scene = Scene::new(vec![]);
        scene.lighting.ambient = f64::NAN;
        assert!(scene.validate().is_err());
        scene.lighting = Lighting {
            direction: [0.0; 3],
            ..Lighting::default()
        };
        assert!(scene.validate().is_err());
    }
}
